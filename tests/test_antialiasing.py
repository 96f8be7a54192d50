"""Anti-aliasing: stratified camera samples, the film's box filter, samples = 1
as before, both models on the same samples, and the ``samples`` inputs."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from conftest import run_cli

import spectral as sp
from spectral.renderer import film as film_module
from spectral.renderer.film import TILE_PIXELS, Film, box_filter, majority_ids
from spectral.scene.camera import MAX_SAMPLES

# --- sample positions ---------------------------------------------------------------------


def _camera(samples: int, kind: str = "perspective", resolution=(37, 23), seed: int = 0):
    return sp.Camera(kind, np.array([0.3, 1.0, 6.0]), np.array([0.0, 0.2, 0.0]), fov_deg=38.0,
                     width=3.3, resolution=resolution, samples=samples, seed=seed)  # fmt: skip


@pytest.mark.parametrize("samples", [4, 16, 64])
def test_square_counts_put_one_jittered_sample_in_each_cell_of_the_grid(samples):
    m = math.isqrt(samples)
    offsets = _camera(samples).sample_offsets(np.arange(200))
    assert offsets.shape == (200, samples, 2)
    assert offsets.min() >= 0.0 and offsets.max() < 1.0
    cells = np.floor(offsets * m).astype(int)
    index = cells[..., 1] * m + cells[..., 0]
    assert all(sorted(row) == list(range(samples)) for row in index)
    # Jittered within the cells, not at their centres, and differently in every pixel.
    within = offsets * m - cells
    assert 0.4 < within.mean() < 0.6 and within.std() > 0.25
    assert not np.allclose(offsets[0], offsets[1])


@pytest.mark.parametrize("samples", [2, 3, 8, 12])
def test_other_counts_are_n_rooks_one_sample_per_column_and_per_row_stratum(samples):
    offsets = _camera(samples).sample_offsets(np.arange(100))
    assert offsets.min() >= 0.0 and offsets.max() < 1.0
    for axis in (0, 1):
        strata = np.sort(np.floor(offsets[..., axis] * samples).astype(int), axis=1)
        assert np.array_equal(strata, np.broadcast_to(np.arange(samples), strata.shape))
    # The rows' order differs between pixels (else every pixel had the same pattern).
    rows = np.floor(offsets[..., 1] * samples).astype(int)
    assert len({tuple(r) for r in rows}) >= min(50, math.factorial(samples))


def test_samples_are_deterministic_per_seed_and_independent_of_the_tiles():
    camera = _camera(16)
    o, d = camera.sample_rays(0, 300)
    o2, d2 = camera.sample_rays(0, 300)
    assert np.array_equal(o, o2) and np.array_equal(d, d2)
    # Tiles that start and end inside rows give the same rays as one batch.
    parts = [camera.sample_rays(a, b) for a, b in ((0, 50), (50, 51), (51, 300))]
    assert np.array_equal(np.concatenate([p[1] for p in parts]), d)
    assert d.shape == (300 * 16, 3)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0)
    other = _camera(16, seed=7).sample_rays(0, 300)[1]
    assert not np.allclose(other, d)


@pytest.mark.parametrize("kind", ["perspective", "orthographic"])
def test_one_sample_is_the_pixel_centre_ray_bit_for_bit(kind):
    camera = _camera(1, kind)
    w, h = camera.resolution
    o, d = camera.rays(0, h)
    assert np.array_equal(camera.sample_offsets(np.arange(5)), np.full((5, 1, 2), 0.5))
    for start, stop in ((0, w * h), (3 * w, 7 * w), (5, 100), (w + 1, 2 * w - 1)):
        so, sd = camera.sample_rays(start, stop)
        assert np.array_equal(so, o[start:stop]) and np.array_equal(sd, d[start:stop])


@pytest.mark.parametrize("kind", ["perspective", "orthographic"])
def test_sample_rays_pass_through_their_sub_pixel_positions(kind):
    """Each sample's ray meets the image plane at pixel corner + offset (pixel units)."""
    camera = _camera(9, kind, resolution=(20, 10))
    w, h = camera.resolution
    pixels = np.arange(45, 65)
    offsets = camera.sample_offsets(pixels)
    o, d = camera.sample_rays(45, 65)
    forward, right, up = camera.basis()
    if kind == "perspective":
        plane = d / (d @ forward)[:, None]  # one unit in front of the camera
        half = math.tan(math.radians(camera.fov_deg) / 2)
        u, v = plane @ right / (half * w / h), plane @ up / half
    else:
        rel = o - camera.position
        u, v = rel @ right / (camera.width / 2), rel @ up / (camera.width / 2 * h / w)
    px = (u + 1) / 2 * w - (pixels % w)[:, None].repeat(9, 1).ravel()
    py = (1 - v) / 2 * h - (pixels // w)[:, None].repeat(9, 1).ravel()
    np.testing.assert_allclose(px, offsets[..., 0].ravel(), atol=1e-9)
    np.testing.assert_allclose(py, offsets[..., 1].ravel(), atol=1e-9)


# --- the film -----------------------------------------------------------------------------


def test_box_filter_is_the_mean_of_each_pixels_consecutive_samples():
    values = np.arange(24, dtype=np.float64).reshape(8, 3)
    np.testing.assert_array_equal(box_filter(values, 4), [[4.5, 5.5, 6.5], [16.5, 17.5, 18.5]])
    assert box_filter(values, 1) is values


def test_a_pixels_object_is_the_one_most_of_its_samples_hit():
    ids = np.array([[3, -1, 3, 2], [-1, -1, 5, 5], [7, 7, 7, 7], [2, 9, -1, 4]])
    assert majority_ids(ids.ravel(), 4).tolist() == [3, -1, 7, -1]
    assert majority_ids(np.array([4, -1, 0]), 1).tolist() == [4, -1, 0]


@pytest.mark.parametrize("objects", [3, 40, 5000])
def test_majority_ids_by_counting_and_by_sorting_agree(objects):
    """Few objects (a count per pixel and id) and many (the rows sorted): the same id per
    pixel, ties to the lowest."""
    from spectral.renderer.film import _majority_by_sorting

    rng = np.random.default_rng(objects)
    ids = rng.integers(-1, objects, (300, 16))
    ids[::3, :8] = ids[::3, 8:]  # ties: two ids with 8 samples each
    expected = _majority_by_sorting(ids)
    np.testing.assert_array_equal(majority_ids(ids.ravel(), 16), expected)
    brute = [min(set(r), key=lambda k: (-list(r).count(k), k)) for r in ids.tolist()]
    np.testing.assert_array_equal(expected, brute)


@pytest.mark.parametrize("samples", [1, 3, 16, 256, MAX_SAMPLES])
def test_tiles_hold_at_most_a_tiles_rays_and_cover_every_pixel_once(samples):
    camera = _camera(samples, resolution=(640, 480))
    film = Film(camera, ("rgb",))
    tiles = list(film.tiles())
    assert len(tiles) == film.tile_count()
    assert tiles[0][0] == 0 and tiles[-1][1] == 640 * 480
    assert all(a[1] == b[0] for a, b in itertools.pairwise(tiles))
    assert max((b - a) * samples for a, b in tiles) <= TILE_PIXELS
    if samples == 1:  # whole rows, as the renderer always tiled
        assert all(a % 640 == 0 for a, _ in tiles) and len(tiles) == math.ceil(480 / 102)


# --- rendering ----------------------------------------------------------------------------


def _clip_area(square: np.ndarray, point: np.ndarray, normal: np.ndarray) -> float:
    """Area of the polygon ``square`` on the side (q − point)·normal < 0 (Sutherland–Hodgman
    against one half-plane, then the shoelace formula)."""
    kept = []
    for a, b in zip(square, np.roll(square, -1, axis=0), strict=True):
        fa, fb = (a - point) @ normal, (b - point) @ normal
        if fa < 0:
            kept.append(a)
        if (fa < 0) != (fb < 0):
            kept.append(a + (b - a) * fa / (fa - fb))
    if len(kept) < 3:
        return 0.0
    x, y = np.array(kept).T
    return 0.5 * abs(x @ np.roll(y, -1) - y @ np.roll(x, -1))


def _half_plane_scene(samples: int, point, angle_deg: float, size: int = 16):
    """An orthographic view, one world unit per pixel, of a flat-lit rectangle whose edge
    is the line through ``point`` at ``angle_deg`` from the vertical, covering the side to
    its left; returns (scene, exact covered fraction per pixel)."""
    a = math.radians(angle_deg)
    along = np.array([math.sin(a), math.cos(a), 0.0])
    across = np.array([math.cos(a), -math.sin(a), 0.0])  # away from the covered side
    point = np.array([*point, 0.0])
    scene = sp.scene_from_dict(
        {
            "settings": {"grid": "400:700:20"},
            "camera": {"kind": "orthographic", "position": [0, 0, 5], "look_at": [0, 0, 0],
                       "width": size, "resolution": [size, size], "samples": samples},
            "lights": [{"kind": "ambient", "spectrum": "cie:D65", "intensity": 1.0}],
            "materials": [{"name": "flat", "diffuse": "constant:0.5", "specular": 0.0}],
            "objects": [{"kind": "rectangle", "center": list(point - 50 * across),
                         "normal": [0, 0, 1], "up": list(along), "size": [100, 100],
                         "material": "flat"}],
        }
    )  # fmt: skip
    half = size / 2
    coverage = np.empty((size, size))
    for row in range(size):
        for col in range(size):
            x0, y1 = col - half, half - row
            square = np.array([[x0, y1 - 1], [x0 + 1, y1 - 1], [x0 + 1, y1], [x0, y1]])
            coverage[row, col] = _clip_area(square, point[:2], across[:2])
    return scene, coverage


def test_an_edge_covering_part_of_a_pixel_converges_to_the_covered_fraction():
    errors = {}
    for samples in (1, 4, 16, 64, 256, 8):
        scene, coverage = _half_plane_scene(samples, (0.31, 0.17), 23.0)
        result = sp.render(scene, ("spectral",), progress=False)
        y = result.images["spectral"][..., 1].astype(np.float64)
        full = y[coverage == 1.0]
        np.testing.assert_allclose(full, full[0], rtol=1e-6)  # the flat colour inside
        assert np.all(y[coverage == 0.0] == 0.0)  # black background outside
        edge = (coverage > 0) & (coverage < 1)
        assert edge.sum() >= 16
        errors[samples] = np.abs(y[edge] / full[0] - coverage[edge])
    # One sample per pixel: all or nothing (errors up to the covered share itself).
    assert errors[1].mean() > 0.15
    # Stratified samples: the mean error falls with N (about N^-3/4 for an edge); 8 samples
    # (N-rooks) land between 4 and 64.
    means = [errors[n].mean() for n in (4, 16, 64, 256)]
    assert all(b < a for a, b in itertools.pairwise(means)), means
    assert means[-1] < 0.01 and errors[256].max() < 0.04
    assert means[0] > errors[8].mean() > means[2]


def test_one_sample_per_pixel_is_the_render_before_anti_aliasing(monkeypatch):
    """Pixel values of the two_lights scene at 64×48 recorded before camera samples existed
    (the pixel-centre render), and the same image again through tiles cut inside rows."""
    scene = sp.load_scene("two_lights")
    camera = scene.camera.with_resolution(64, 48)
    assert camera.samples == 1
    result = sp.render(scene, ("spectral", "rgb"), camera=camera, progress=False)
    recorded = {
        (15, 29): (4, [0.43389296531677246, 0.20829379558563232, 0.14724208414554596],
                   [0.4350467324256897, 0.20808129012584686, 0.14692775905132294]),
        (24, 32): (1, [0.019258670508861542, 0.06530926376581192, 0.1856667846441269],
                   [-0.020458828657865524, 0.07138458639383316, 0.17887549102306366]),
    }  # fmt: skip
    for (row, col), (obj, spectral, rgb) in recorded.items():
        assert result.object_id[row, col] == obj
        np.testing.assert_allclose(result.images["spectral"][row, col], spectral, rtol=1e-6)
        np.testing.assert_allclose(result.images["rgb"][row, col], rgb, rtol=1e-6)
    assert result.images["spectral"].astype(np.float64).sum() == pytest.approx(2648.81637, 1e-7)
    assert np.bincount(result.object_id.ravel() + 1).tolist() == [128, 124, 136, 124, 42, 2518]
    monkeypatch.setattr(film_module, "TILE_PIXELS", 50)  # tiles of 50 pixels, inside rows
    again = sp.render(scene, ("spectral", "rgb"), camera=camera, progress=False)
    for model in ("spectral", "rgb"):
        assert np.array_equal(again.images[model], result.images[model])
    assert np.array_equal(again.object_id, result.object_id)


def _neutral_scene(samples: int):
    """Neutral surfaces under D65 in linear sRGB (white D65): the two models agree."""
    return sp.scene_from_dict(
        {
            "settings": {"grid": "400:700:20", "shadows": True},
            "camera": {"position": [0, 1.5, 5], "look_at": [0, 0.5, 0],
                       "resolution": [64, 48], "samples": samples},
            "lights": [{"kind": "directional", "spectrum": "cie:D65", "direction": [1, 2, 1]},
                       {"kind": "ambient", "spectrum": "cie:D65", "intensity": 0.1}],
            "materials": [{"name": "grey", "diffuse": "constant:0.6", "specular": 0.3},
                          {"name": "dark", "diffuse": "constant:0.1", "specular": 0.0}],
            "objects": [{"kind": "sphere", "center": [0, 0.8, 0], "radius": 0.8,
                         "material": "grey"},
                        {"kind": "plane", "point": [0, 0, 0], "normal": [0, 1, 0],
                         "material": "dark"}],
        }
    )  # fmt: skip


def test_both_models_see_the_same_samples():
    one = sp.render(_neutral_scene(1), progress=False)
    many = sp.render(_neutral_scene(16), progress=False)
    np.testing.assert_allclose(many.images["spectral"], many.images["rgb"], rtol=1e-5, atol=1e-7)
    # The samples did change the image: the sphere's silhouette and shadow edge are smooth.
    changed = np.abs(many.images["rgb"] - one.images["rgb"]).max(axis=-1) > 1e-3
    assert changed.sum() > 40
    # Object ids stay per pixel: the majority keeps the sphere's area within its rim.
    sphere_one, sphere_many = (one.object_id == 0).sum(), (many.object_id == 0).sum()
    assert abs(int(sphere_many) - int(sphere_one)) < 0.1 * sphere_one


def test_kept_spectra_are_box_filtered_like_the_images():
    scene = _neutral_scene(4)
    result = sp.render(scene, ("spectral",), keep_spectra=True, progress=False)
    projected = scene.projection()(result.spectra.astype(np.float64))
    np.testing.assert_allclose(projected, result.images["spectral"], rtol=1e-5, atol=1e-7)


# --- inputs -------------------------------------------------------------------------------


def test_samples_on_the_command_line_and_in_the_scene(tmp_path):
    # 48×30: the scene's 16:10, so --resolution and the scene's resolution frame alike
    plain = run_cli("render", "two_lights", "--out", tmp_path / "a.exr", "--resolution",
                    "48x30", "--quiet", cwd=tmp_path)  # fmt: skip
    assert plain.returncode == 0, plain.stderr
    done = run_cli("render", "two_lights", "--out", tmp_path / "b.exr", "--resolution", "48x30",
                   "--samples", "4", "--quiet", cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    a, b = sp.read_exr(tmp_path / "a.exr"), sp.read_exr(tmp_path / "b.exr")
    scene = sp.load_scene("two_lights")
    direct = sp.render(scene, ("spectral",), camera=scene.camera.with_resolution(48, 30).
                       with_samples(4), progress=False)  # fmt: skip
    np.testing.assert_allclose(b.rgb, direct.images["spectral"], rtol=1e-6)
    assert np.abs(a.rgb - b.rgb).max() > 0.01
    toml = (sp.example_scene_path("two_lights").read_text()
            .replace("resolution = [640, 400]", "resolution = [48, 30]\nsamples = 4"))  # fmt: skip
    (tmp_path / "s.toml").write_text(toml)
    assert sp.load_scene(tmp_path / "s.toml").camera.samples == 4
    done = run_cli("render", tmp_path / "s.toml", "--out", tmp_path / "c.exr", "--quiet")
    assert done.returncode == 0, done.stderr
    np.testing.assert_array_equal(sp.read_exr(tmp_path / "c.exr").rgb, b.rgb)


@pytest.mark.parametrize("value", ["0", "-3", "2.5", "1e3", "abc", str(MAX_SAMPLES + 1), "10**9"])
def test_bad_samples_on_the_command_line_are_named_errors(tmp_path, value):
    done = run_cli("render", "two_lights", "--out", tmp_path / "x.exr", "--samples", value,
                   cwd=tmp_path)  # fmt: skip
    assert done.returncode == 2
    assert "--samples" in done.stderr and "whole number" in done.stderr
    assert "Traceback" not in done.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("value", ["0", "2.5", '"4"', "true", "100000", "nan", "[2, 2]"])
def test_bad_samples_in_a_scene_are_located_errors(tmp_path, value):
    toml = sp.example_scene_path("two_lights").read_text()
    path = tmp_path / "bad.toml"
    path.write_text(toml.replace("fov = 35", f"fov = 35\nsamples = {value}"))
    with pytest.raises(sp.SpectralError, match=r"bad\.toml: \[camera\]: key 'samples'"):
        sp.load_scene(path)
    done = run_cli("render", path, "--out", tmp_path / "x.exr", cwd=tmp_path)
    assert done.returncode == 2 and "samples" in done.stderr
    assert not (tmp_path / "x.exr").exists()


@pytest.mark.parametrize("value", ["-1", "1.5", '"a"', str(2**63)])
def test_bad_seeds_in_a_scene_are_located_errors(tmp_path, value):
    toml = sp.example_scene_path("two_lights").read_text()
    path = tmp_path / "bad.toml"
    path.write_text(toml.replace("fov = 35", f"fov = 35\nseed = {value}"))
    with pytest.raises(sp.SpectralError, match=r"bad\.toml: \[camera\]: key 'seed'"):
        sp.load_scene(path)
