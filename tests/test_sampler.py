"""The path integrator's samplers (spectral.renderer.sampler): padded Owen-scrambled Sobol
points are (0,k,2)-nets per pixel and pair for N = 2**k, stay stratified for other N, are
uniform and decorrelated across pixels, dimensions and depths, and the compiled form draws
the numpy form's numbers bit for bit; the setting and the command-line option."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import run_cli
from numba import njit

from spectral.renderer import sampler as S
from spectral.renderer import sampler_kernel as K
from spectral.scene.camera import pass_sample_ids
from spectral.scene.loader import scene_from_dict

SEED = 12345
EMITTERS = 2  # pairs (1, 2), (8, 9), (11, 12); 1-D: 0, 3, 4, 5, 6, 7, 10, 13
DIMS = 8 + 3 * EMITTERS


def numbers(pixels, start, stop, depth=0, sampler="sobol", seed=SEED):
    """(len(pixels), stop − start, DIMS) numbers of the samples [start, stop) of pixels."""
    pixels = np.atleast_1d(pixels)
    ids = pass_sample_ids(pixels, start, stop).ravel()
    u = S.vertex_numbers(sampler, seed, ids, depth, DIMS, EMITTERS)
    return u.reshape(len(pixels), stop - start, DIMS)


def elementary_counts(points: np.ndarray, k: int) -> list[np.ndarray]:
    """Points per elementary interval of area 2**−k, for every shape 2**a × 2**(k−a)."""
    out = []
    for a in range(k + 1):
        cx = np.floor(points[:, 0] * 2**a).astype(int)
        cy = np.floor(points[:, 1] * 2 ** (k - a)).astype(int)
        out.append(np.bincount(cx * 2 ** (k - a) + cy, minlength=2**k))
    return out


@pytest.mark.parametrize("pair", [1, 8, 11])
@pytest.mark.parametrize("depth", [0, 3])
def test_a_pixels_first_two_to_the_k_points_of_a_pair_are_a_net(pair, depth):
    u = numbers([0, 777, 65535], 0, 1024, depth)
    for p in range(3):
        for k in range(11):
            points = u[p, : 2**k, pair : pair + 2]
            for counts in elementary_counts(points, k):
                assert (counts == 1).all(), (p, k)


@pytest.mark.parametrize("dim", [0, 3, 7, 10])
def test_a_one_dimensional_dimension_is_stratified(dim):
    u = numbers([5, 4096], 0, 1024, depth=2)
    for p in range(2):
        for k in range(11):
            cells = np.floor(u[p, : 2**k, dim] * 2**k).astype(int)
            assert (np.bincount(cells, minlength=2**k) == 1).all()


@pytest.mark.parametrize("n", [3, 37, 100, 600, 1000])
def test_other_sample_counts_keep_the_net_of_the_largest_power_of_two(n):
    k = n.bit_length() - 1  # 2**k <= n < 2**(k + 1)
    u = numbers([9, 31337], 0, n, depth=1)
    for p in range(2):
        points = u[p, :, 1:3]
        for counts in elementary_counts(points, k):  # columns, rows and every box between
            assert counts.min() >= 1 and counts.max() <= 2
        cells = np.floor(u[p, :, 0] * 2**k).astype(int)
        counts = np.bincount(cells, minlength=2**k)
        assert counts.min() >= 1 and counts.max() <= 2


def test_numbers_are_uniform_over_many_pixels():
    u = numbers(np.arange(4096), 0, 16, depth=1)  # 65 536 samples per dimension
    n = u.shape[0] * u.shape[1]
    assert u.min() >= 0.0 and u.max() < 1.0
    for d in range(DIMS):
        x = u[:, :, d].ravel()
        # stratified: the means are closer than plain Monte Carlo's σ = √(1/12/n); allow it
        assert x.mean() == pytest.approx(0.5, abs=4 * np.sqrt(1 / 12 / n))
        assert x.var() == pytest.approx(1 / 12, abs=4 * np.sqrt(1 / 180 / n))
        hist = np.bincount(np.floor(x * 64).astype(int), minlength=64)
        # a pixel's 16 samples fill the 16 strata once, each in one of its 4 bins: a bin's
        # count is binomial(4096 pixels, 1/4), σ = 27.7; 5σ over 14 · 64 bins (±10 %, 3.7σ,
        # failed about one seed in five)
        sigma = np.sqrt(u.shape[0] * 0.25 * 0.75)
        assert np.abs(hist - n / 64).max() < 5 * sigma


def correlation(a, b) -> float:
    return float(np.corrcoef(a.ravel(), b.ravel())[0, 1])


def test_pixels_dimensions_and_depths_are_uncorrelated():
    pixels = np.arange(2048)
    a = numbers(pixels, 0, 16, depth=0)
    b = numbers(pixels, 0, 16, depth=1)
    n = a[..., 0].size
    bound = 5 / np.sqrt(n)  # 5σ of the sample correlation of independent numbers
    pairs = [(a[..., 0], a[..., 7]), (a[..., 1], a[..., 8]), (a[..., 2], a[..., 9]),
             (a[..., 1], a[..., 2]), (a[..., 8], a[..., 11]), (a[..., 1], b[..., 1]),
             (a[..., 8], b[..., 8]), (a[:-1, :, 1], a[1:, :, 1]),
             (a[:-1, :, 0], a[1:, :, 0])]  # fmt: skip
    for x, y in pairs:
        assert abs(correlation(x, y)) < bound
    # Not one pattern repeated: the same sample index differs from pixel to pixel.
    assert np.unique(a[:, 0, 1]).size == len(pixels)


def test_the_seed_changes_every_number():
    a = numbers(np.arange(64), 0, 16)
    b = numbers(np.arange(64), 0, 16, seed=SEED + 1)
    assert not (a == b).any()
    assert abs(correlation(a, b)) < 5 / np.sqrt(a.size)


def test_a_samples_numbers_do_not_depend_on_how_passes_split_the_samples():
    pixels = np.arange(100, 140)
    whole = numbers(pixels, 0, 50, depth=2)
    parts = np.concatenate([numbers(pixels, s, e, depth=2) for s, e in ((0, 7), (7, 32),
                            (32, 50))], axis=1)  # fmt: skip
    np.testing.assert_array_equal(parts, whole)


def test_the_independent_sampler_is_the_counter_hash():
    from spectral.scene.camera import _uniform

    ids = pass_sample_ids(np.array([3, 70000]), 5, 9).ravel()
    u = S.vertex_numbers("independent", SEED, ids, 4, DIMS, EMITTERS)
    # 2⁶³ + sample id << 23 | depth << 12 | dimension
    counters = ids.astype(np.uint64) << np.uint64(23) | np.uint64(4 << 12) | np.uint64(1 << 63)
    expected = _uniform(SEED, counters[:, None] + np.arange(DIMS, dtype=np.uint64))
    np.testing.assert_array_equal(u, expected)


def test_owen_scrambling_is_a_permutation_that_keeps_leading_digits_nested():
    x = np.arange(1 << 12, dtype=np.uint64) << np.uint64(20)  # every 12-digit prefix
    y = S.owen(x, np.uint64(0xDEADBEEF))
    assert np.unique(y).size == x.size  # a bijection
    # the first j digits of the output depend on the first j digits of the input alone
    for j in (1, 4, 8):
        shift = np.uint64(32 - j)
        prefix = x >> shift
        out = y >> shift
        for p in np.unique(prefix)[:16]:
            assert np.unique(out[prefix == p]).size == 1
    assert np.array_equal(S.reverse_bits(S.reverse_bits(y)), y)


@njit
def _compiled(code, key, ids, depth, emitters):
    """The compiled sampler's numbers (len(ids), 8 + 3·emitters), as the path kernel draws
    them: pairs (1, 2) and (8 + 3i, 9 + 3i), every other dimension 1-D."""
    out = np.empty((len(ids), 8 + 3 * emitters))
    for r in range(len(ids)):
        for d in (0, 3, 4, 5, 6, 7):
            out[r, d] = K.sample_1d(code, key, ids[r], depth, d)
        out[r, 1], out[r, 2] = K.sample_2d(code, key, ids[r], depth, 1)
        for i in range(emitters):
            d = 8 + 3 * i
            out[r, d], out[r, d + 1] = K.sample_2d(code, key, ids[r], depth, d)
            out[r, d + 2] = K.sample_1d(code, key, ids[r], depth, d + 2)
    return out


@pytest.mark.parametrize("sampler", S.SAMPLERS)
def test_the_compiled_sampler_draws_the_same_numbers(sampler):
    ids = pass_sample_ids(np.array([0, 1, 4095, 16384**2 - 1]), 0, 1024).ravel()
    for depth in (0, 1, 15, 999):
        expected = S.vertex_numbers(sampler, SEED, ids, depth, DIMS, EMITTERS)
        got = _compiled(S.sampler_code(sampler), S.seed_key(SEED), ids, depth, EMITTERS)
        np.testing.assert_array_equal(got, expected)


MANY = 20  # area lights: 8 + 3·20 = 68 dimensions a vertex, past the old 64 per depth


@pytest.mark.parametrize("sampler", S.SAMPLERS)
def test_twenty_area_lights_draw_numbers_apart_from_the_next_depths(sampler):
    # Regression: with 64 dimensions per depth in the counter, light 18's triangle number
    # (dimension 64) at depth d was depth d + 1's lobe choice, and light 19's point its
    # BSDF direction pair. Every column of one depth now differs from every column of the
    # next, and the compiled form draws the same numbers.
    dims = S.vertex_dimensions(MANY)
    ids = pass_sample_ids(np.array([0, 77, 16384**2 - 1]), 0, 64).ravel()
    key, code = S.seed_key(SEED), S.sampler_code(sampler)
    for depth in (0, 1, 7, 998):
        a = S.vertex_numbers(sampler, SEED, ids, depth, dims, MANY)
        b = S.vertex_numbers(sampler, SEED, ids, depth + 1, dims, MANY)
        same = (a[:, :, None] == b[:, None, :]).mean(axis=0)  # (dims, dims) fractions
        assert same.max() < 0.05, np.unravel_index(same.argmax(), same.shape)
        # the old collisions, by name, are uncorrelated now (5σ of 192 independent pairs)
        for x, y in ((64, 0), (65, 1), (66, 2)):
            assert abs(correlation(a[:, x], b[:, y])) < 5 / np.sqrt(len(ids))
        np.testing.assert_array_equal(_compiled(code, key, ids, depth, MANY), a)
        np.testing.assert_array_equal(_compiled(code, key, ids, depth + 1, MANY), b)


def test_the_counter_fields_and_the_area_light_bound():
    from spectral.errors import SpectralError
    from spectral.scene.camera import MAX_PIXELS, MAX_SAMPLES
    from spectral.scene.loader import MAX_DEPTH_LIMIT

    assert S.MAX_AREA_LIGHTS == 1362 and S.vertex_dimensions(1362) == 4094
    assert MAX_DEPTH_LIMIT <= S.MAX_VERTEX_DEPTH
    top = (MAX_PIXELS**2 * MAX_SAMPLES) << S.VERTEX_BITS  # the largest sample id's field
    assert top <= 1 << 61  # below the sobol stream's 2⁶¹ bit: the two never meet
    with pytest.raises(SpectralError, match=r"s\.toml: 1363 area lights.* at most 1362"):
        S.vertex_dimensions(1363, "s.toml")
    with pytest.raises(ValueError, match="dimension"):
        S.vertex_numbers("sobol", SEED, np.array([0]), 0, 4097, 1363)
    with pytest.raises(ValueError, match="depth 2048"):
        S.vertex_numbers("independent", SEED, np.array([0]), 2048, 8, 0)


def test_an_unknown_sampler_name_is_refused():
    with pytest.raises(ValueError, match="unknown sampler 'halton'"):
        S.vertex_numbers("halton", SEED, np.array([0, 1]), 0, DIMS, EMITTERS)


# --- the setting and the option -----------------------------------------------------------


def path_scene(**settings):
    data = {"settings": {"shading": "physical", "integrator": "path", **settings},
            "camera": {"resolution": [4, 4]}}  # fmt: skip
    return scene_from_dict(data, "s.toml")


def test_the_setting_defaults_to_sobol_and_takes_independent():
    assert path_scene().settings.sampler == "sobol"
    assert path_scene(sampler="independent").settings.sampler == "independent"


@pytest.mark.parametrize(
    "settings, message",
    [
        ({"sampler": "halton"}, "expected one of sobol, independent, found 'halton'"),
        ({"sampler": "sobol", "integrator": "direct"}, 'is a setting of integrator = "path"'),
    ],
)
def test_a_bad_setting_is_located(settings, message):
    from spectral.errors import SpectralError

    with pytest.raises(SpectralError, match=r"s\.toml: \[settings\]") as info:
        path_scene(**settings)
    assert message in str(info.value) and "sampler" in str(info.value)


def small_path_scene(tmp_path):
    """A 6×4 path-traced sphere under a point light, 4 samples per pixel, as a file."""
    scene = tmp_path / "scene.toml"
    scene.write_text(
        '[settings]\nshading = "physical"\nintegrator = "path"\ngrid = "400:700:100"\n'
        "[camera]\nresolution = [6, 4]\nsamples = 4\n"
        '[[lights]]\nkind = "point"\nposition = [0, 2, 3]\npower = 10\n'
        '[[materials]]\nname = "m"\ndiffuse = 0.5\n'
        '[[objects]]\nkind = "sphere"\nradius = 1\nmaterial = "m"\n'
    )
    return scene


def test_the_command_line_option(tmp_path):
    scene = small_path_scene(tmp_path)
    out = tmp_path / "x.exr"
    done = run_cli("render", scene, "--out", out, "--sampler", "independent", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "4 samples per pixel, seed 0, independent sampler" in done.stdout
    out.unlink()
    bad = run_cli("render", scene, "--out", out, "--sampler", "sobl", cwd=tmp_path)
    assert bad.returncode == 2
    assert "--sampler 'sobl': expected one of sobol, independent" in bad.stderr
    assert "sobol" in bad.stderr.split("independent", 1)[1]  # the suggestion
    assert "Traceback" not in bad.stderr and not out.exists()


def test_the_roulette_depth_option(tmp_path):
    scene = small_path_scene(tmp_path)
    out = tmp_path / "x.exr"
    done = run_cli("render", scene, "--out", out, "--roulette-depth", "2", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "max_depth 16, roulette from hit 2" in done.stdout
    out.unlink()
    for value in ("0", "two", "1001"):
        bad = run_cli("render", scene, "--out", out, "--roulette-depth", value, cwd=tmp_path)
        assert bad.returncode == 2
        assert f"--roulette-depth {value!r}: expected a whole number from 1 to 1000" in bad.stderr
        assert "Traceback" not in bad.stderr and not out.exists()
    direct = tmp_path / "direct.toml"
    direct.write_text(scene.read_text().replace('integrator = "path"', 'integrator = "direct"'))
    bad = run_cli("render", direct, "--out", out, "--roulette-depth", "3", cwd=tmp_path)
    assert bad.returncode == 2 and 'the scene\'s integrator is "direct"' in bad.stderr


def test_a_scene_with_more_area_lights_than_a_vertex_holds_is_refused(tmp_path):
    lights = "".join(
        f'[[objects]]\nkind = "sphere"\ncenter = [{i % 40}, {i // 40}, -5]\nradius = 0.1\n'
        'material = "lamp"\n'
        for i in range(S.MAX_AREA_LIGHTS + 1)
    )
    scene = tmp_path / "lamps.toml"
    scene.write_text(
        '[settings]\nshading = "physical"\nintegrator = "path"\ngrid = "400:700:100"\n'
        "[camera]\nresolution = [2, 2]\nsamples = 1\n"
        '[[materials]]\nname = "lamp"\ndiffuse = 0\nemission = "cie:D65"\nradiance = 1\n' + lights
    )
    out = tmp_path / "x.exr"
    bad = run_cli("render", scene, "--out", out, cwd=tmp_path)
    assert bad.returncode == 2, bad.stderr
    assert "lamps.toml: [[objects]]: 1363 area lights" in bad.stderr
    assert "at most 1362" in bad.stderr
    assert "Traceback" not in bad.stderr and not out.exists()
