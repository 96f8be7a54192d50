"""The renderer against analytic Phong results, and its properties; the shadow-ray offset
(a convex mesh never shadows itself) and the cameras' ray geometry."""

from __future__ import annotations

import math
import tracemalloc

import numpy as np
import pytest

import spectral as sp
from spectral.colorimetry.difference import delta_e
from spectral.demo import example_scene_names, example_scene_path
from spectral.errors import SpectralError
from spectral.renderer.render import render
from spectral.scene.loader import load_scene, scene_from_dict


def ortho_scene(
    lights,
    materials,
    objects,
    settings=None,
    resolution=(101, 101),
    width=2.2,
    base_dir=None,
    position=(0, 0, 5),
):
    """A scene seen by an orthographic camera at ``position`` looking at the origin."""
    data = {
        "settings": settings or {},
        "camera": {
            "kind": "orthographic",
            "position": list(position),
            "look_at": [0, 0, 0],
            "width": width,
            "resolution": list(resolution),
        },
        "lights": lights,
        "materials": materials,
        "objects": objects,
    }
    return scene_from_dict(data, "<test>", base_dir=base_dir)


WHITE = [{"name": "w", "diffuse": [0.8, 0.8, 0.8], "specular": 0.0}]
SPHERE = [{"kind": "sphere", "center": [0, 0, 0], "radius": 1.0, "material": "w"}]


def pixel_x(col: int, n: int, width: float) -> float:
    return (2 * (col + 0.5) / n - 1) * width / 2


def test_brightest_pixel_is_kd_where_the_normal_faces_the_light():
    light = [{"kind": "directional", "spectrum": "cie:D65", "direction": [0, 0, 1]}]
    scene = ortho_scene(light, WHITE, SPHERE)
    image = render(scene, ("rgb",), progress=False).images["rgb"]
    # Classic Phong, light along the view: the centre pixel's normal is (0, 0, 1), so the
    # colour is kd · light RGB = 0.8 · (D65's colour, Y = 1); the RGB model uses [r,g,b] as given.
    centre = image[50, 50]
    light_rgb = scene.projection()(scene.lights[0].spectrum)
    np.testing.assert_allclose(centre, 0.8 * light_rgb, rtol=1e-6)
    assert np.all(image.max(axis=(0, 1)) <= centre + 1e-6)


def test_terminator_and_highlight_positions_match_analytic_phong():
    n, width = 201, 2.2
    l_dir = np.array([1.0, 0.0, 1.0]) / math.sqrt(2)  # 45° from the view, to the right
    light = [{"kind": "directional", "spectrum": "cie:D65", "direction": l_dir.tolist()}]
    xs = np.array([pixel_x(c, n, width) for c in range(n)])

    def middle_row(diffuse, specular):
        materials = [{"name": "w", "diffuse": diffuse, "specular": specular, "exponent": 200}]
        scene = ortho_scene(light, materials, SPHERE, resolution=(n, n), width=width)
        light_g = scene.projection()(scene.lights[0].spectrum)[1]
        row = render(scene, ("spectral",), progress=False).images["spectral"][n // 2, :, 1]
        return row / light_g

    # Terminator: n·l = 0 on the equator where x·lx + z·lz = 0, z = sqrt(1 - x²) → x = -1/√2.
    diffuse = middle_row("constant:0.5", 0.0)
    first_lit = xs[np.argmax(diffuse > 1e-12)]
    assert abs(first_lit - (-1 / math.sqrt(2))) <= width / n
    # Highlight: r = e where n bisects l and e = (0, 0, 1): n = normalise(l + e), x = n_x;
    # there e·r = 1, so the value is ks (up to the pixel's offset from the exact peak).
    specular = middle_row("constant:0", 0.5)
    half = l_dir + np.array([0.0, 0.0, 1.0])
    half /= np.linalg.norm(half)
    assert abs(xs[np.argmax(specular)] - half[0]) <= width / n
    assert specular.max() == pytest.approx(0.5, rel=0.02)


def test_physical_lambert_plane_under_point_light_gives_rho_over_pi_i_over_r2():
    intensity, height = 3.0, 2.0  # W/sr, m
    light = [
        {"kind": "point", "spectrum": "cie:A", "position": [0, 0, height], "intensity": intensity}
    ]
    materials = [{"name": "grey", "diffuse": "colorchecker:neutral 5", "specular": 0.0}]
    objects = [{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "material": "grey"}]
    scene = ortho_scene(light, materials, objects, {"shading": "physical"}, (11, 11), 0.01)
    result = render(scene, ("spectral",), keep_spectra=True, progress=False)
    centre = result.spectra[5, 5].astype(np.float64)
    rho = scene.materials[0].diffuse.values
    i_lambda = scene.lights[0].spectrum.values  # W·sr⁻¹·nm⁻¹, sums to `intensity` over the grid
    assert i_lambda.sum() * scene.grid.step == pytest.approx(intensity)
    expected = rho / math.pi * i_lambda / height**2 * 1.0  # cos θ = 1 at the centre
    np.testing.assert_allclose(centre, expected, rtol=1e-5)
    np.testing.assert_allclose(
        result.images["spectral"][5, 5], scene.projection()(expected), rtol=1e-5
    )


@pytest.mark.parametrize("name", example_scene_names())
def test_fast_path_equals_reference_path_on_every_example_scene(name):
    scene = load_scene(example_scene_path(name))
    if scene.settings.integrator != "direct":
        # render's path is the direct integrator's; test_whitted holds whitted's first-hit
        # fast path to its per-band path.
        pytest.skip("a whitted scene: no fast and reference paths to compare")
    camera = scene.camera.with_resolution(64, 48)
    fast = render(scene, ("spectral",), "fast", camera=camera, progress=False)
    ref = render(scene, ("spectral",), "reference", camera=camera, progress=False)
    np.testing.assert_allclose(
        fast.images["spectral"], ref.images["spectral"], rtol=1e-5, atol=1e-7
    )


def test_models_agree_under_the_spaces_white_and_differ_under_f11():
    objects = [{"kind": "sphere", "center": [0, 0, 0], "radius": 1.0, "material": "cyan"}]
    materials = [{"name": "cyan", "diffuse": "colorchecker:cyan", "specular": 0.0}]
    for illuminant, lo, hi in (("cie:D65", 0.0, 1e-6), ("cie:F11", 3.0, 100.0)):
        light = [{"kind": "directional", "spectrum": illuminant, "direction": [0, 0, 1]}]
        scene = ortho_scene(light, materials, objects, resolution=(41, 41))
        result = render(scene, progress=False)
        lit = result.object_id >= 0
        de = delta_e(result.images["spectral"][lit], result.images["rgb"][lit], result.space)
        print(f"{illuminant}: mean ΔE 2000 spectral vs RGB on cyan = {de.mean():.3f}")
        assert lo <= de.mean() <= hi


def test_shadow_rays_leave_only_ambient_in_the_shadow():
    light = [
        {"kind": "directional", "spectrum": "cie:D65", "direction": [0, 0, 1]},
        {"kind": "ambient", "spectrum": "cie:D65", "intensity": 0.1},
    ]
    materials = [{"name": "w", "diffuse": "constant:0.5", "specular": 0.0}]
    objects = [
        {"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "material": "w"},
        {
            "kind": "rectangle",
            "center": [0, 0, 1],
            "normal": [0, 0, -1],
            "size": [0.5, 0.5],
            "material": "w",
        },
    ]
    # The camera looks along −z at the plane; the small rectangle floats between: shoot from
    # an angle so the shadow is visible next to it.
    data_camera = {
        "kind": "orthographic",
        "position": [0.0, -3.0, 3.0],
        "look_at": [0, 0, 0],
        "width": 3.0,
        "resolution": [60, 60],
    }
    for shadows in (False, True):
        scene = scene_from_dict(
            {
                "settings": {"shadows": shadows},
                "camera": data_camera,
                "lights": light,
                "materials": materials,
                "objects": objects,
            }
        )
        result = render(scene, ("rgb",), progress=False)
        image = result.images["rgb"][..., 1]
        plane = result.object_id == 0
        values = np.unique(np.round(image[plane], 6))
        if shadows:
            # Lit plane: 0.5 · (1 + 0.1); in the shadow: only the ambient 0.5 · 0.1.
            assert np.isclose(
                values.min(),
                0.05 * scene.projection()(scene.lights[0].spectrum)[1] / 1.0,
                rtol=1e-3,
            )
            assert (np.isclose(image[plane], values.min(), rtol=1e-3)).sum() > 10
        else:
            assert values.min() > 0.5


def test_mesh_sphere_matches_analytic_sphere(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    mesh = trimesh.creation.icosphere(subdivisions=5, radius=1.0)
    mesh.export(tmp_path / "ball.obj", include_normals=True)
    light = [{"kind": "directional", "spectrum": "cie:D65", "direction": [0.3, 0.4, 1]}]
    common = dict(lights=light, materials=WHITE, resolution=(61, 61))
    analytic = render(ortho_scene(objects=SPHERE, **common), ("rgb",), progress=False)
    meshed_scene = ortho_scene(
        objects=[{"kind": "mesh", "file": "ball.obj", "material": "w"}],
        base_dir=tmp_path,
        **common,
    )
    meshed = render(meshed_scene, ("rgb",), progress=False)
    both = (analytic.object_id >= 0) & (meshed.object_id >= 0)
    assert (analytic.object_id >= 0).sum() == pytest.approx((meshed.object_id >= 0).sum(), rel=0.03)
    np.testing.assert_allclose(meshed.images["rgb"][both], analytic.images["rgb"][both], atol=0.02)


def test_transformed_sphere_is_an_ellipsoid():
    light = [{"kind": "directional", "spectrum": "cie:D65", "direction": [0, 0, 1]}]
    objects = [
        {
            "kind": "sphere",
            "center": [0, 0, 0],
            "radius": 0.5,
            "material": "w",
            "transform": {"scale": [2, 1, 1], "translate": [0, 0.2, 0]},
        }
    ]
    result = render(
        ortho_scene(light, WHITE, objects, resolution=(110, 110)), ("rgb",), progress=False
    )
    hit = result.object_id >= 0
    cols, rows = hit.any(axis=0).sum(), hit.any(axis=1).sum()
    assert cols == pytest.approx(2 * rows, rel=0.05)  # twice as wide as tall


def test_memory_is_bounded_without_a_spectral_cube():
    scene = load_scene(example_scene_path("metal_plastic"), grid=None)
    from spectral.spectra.spectrum import WavelengthGrid

    scene = load_scene(example_scene_path("metal_plastic"), grid=WavelengthGrid(400, 700, 1))
    camera = scene.camera.with_resolution(480, 320)
    tracemalloc.start()
    render(scene, ("spectral",), camera=camera, progress=False)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    cube = 480 * 320 * 301 * 4
    assert peak < cube / 2, f"peak {peak / 1e6:.0f} MB vs cube {cube / 1e6:.0f} MB"


@pytest.mark.parametrize(
    ("objects", "message"),
    [
        ([{"kind": "sphere", "center": [0, 0, 0], "radius": 0, "material": "w"}], "radius"),
        ([{"kind": "sphere", "radius": 1, "material": "nope"}], "unknown material 'nope'"),
        ([{"kind": "cone", "material": "w"}], "kind"),
        ([{"kind": "sphere", "radius": 1, "material": "w", "colour": 1}], "unknown key 'colour'"),
        ([{"kind": "plane", "normal": [0, 0, 0], "material": "w"}], "zero vector"),
        ([{"kind": "box", "min": [0, 0, 0], "max": [1, 0, 1], "material": "w"}], "max > min"),
        ([{"kind": "mesh", "file": "missing.obj", "material": "w"}], "does not exist"),
    ],
)
def test_bad_objects_are_named(objects, message):
    with pytest.raises(SpectralError, match=message) as info:
        ortho_scene([], WHITE, objects)
    assert "[[objects]] #1" in str(info.value)


def test_bad_camera_is_named():
    data = {"camera": {"resolution": [0, 10]}, "materials": WHITE}
    with pytest.raises(SpectralError, match=r"\[camera\].*resolution"):
        scene_from_dict(data)
    with pytest.raises(SpectralError, match=r"\[camera\].*unknown key 'fovy'"):
        scene_from_dict({"camera": {"fovy": 30}})


def test_unreadable_mesh_is_named(tmp_path):
    (tmp_path / "bad.obj").write_text("this is not a mesh\n")
    with pytest.raises(SpectralError, match=r"bad\.obj"):
        scene_from_dict(
            {"materials": WHITE, "objects": [{"kind": "mesh", "file": "bad.obj", "material": "w"}]},
            base_dir=tmp_path,
        )


@pytest.mark.parametrize("space", ["xyz", "acescg", "ITU-R BT.2020"])
def test_user_rgb_keeps_its_colour_in_another_output_space(space):
    """Regression: RGB written in a scene (in its [settings] space, sRGB here) was upsampled
    for the spectral model in that space but used as-is by the RGB model in the output
    space, so `--space xyz` showed ΔE ≈ 29 between the models under D65 on a diffuse
    surface, where they agree (ΔE 0.01) in the scene's own space."""
    scene = scene_from_dict(
        {
            "settings": {"background": [0.1, 0.3, 0.6]},
            "camera": {"position": [0, 0, 5], "resolution": [12, 10], "fov": 40},
            "lights": [{"kind": "directional", "spectrum": "cie:D65", "direction": [0, 0, 1]}],
            "materials": [{"name": "m", "diffuse": [0.2, 0.5, 0.8], "specular": 0.0}],
            "objects": [{"kind": "sphere", "radius": 1, "material": "m"}],
        }
    )
    own = render(scene, ("spectral", "rgb"), progress=False)
    other = render(scene, ("spectral", "rgb"), space=space, progress=False)
    for result, limit in ((own, 0.1), (other, 0.5)):
        de = delta_e(result.images["spectral"], result.images["rgb"], result.space)
        assert de.max() < limit, (result.space.name, de.max())


def test_a_mesh_with_flat_true_is_shaded_flat(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    ball = trimesh.creation.icosphere(subdivisions=1, radius=1.0)
    ball.export(tmp_path / "flat.obj", include_normals=False)
    assert "vn " not in (tmp_path / "flat.obj").read_text()
    light = [{"kind": "directional", "spectrum": "cie:D65", "direction": [0.3, 0.4, 1]}]
    objects = [{"kind": "mesh", "file": "flat.obj", "material": "w", "flat": True}]
    scene = ortho_scene(light, WHITE, objects, resolution=(81, 81), base_dir=tmp_path)
    assert not scene.objects[0].smooth
    result = render(scene, ("rgb",), progress=False)
    image, hit = result.images["rgb"][..., 1], result.object_id >= 0
    # 80 faces, each one flat colour: far fewer distinct values than lit pixels.
    assert len(np.unique(np.round(image[hit], 6))) <= 80 < hit.sum() / 10


def test_a_convex_object_does_not_shadow_its_own_lit_side():
    """Shadow rays start just off the surface: a sphere and a rotated box that cannot shadow
    each other look exactly the same with shadows on and off (no self-shadowing acne)."""

    def scene(shadows):
        return scene_from_dict(
            {
                "settings": {"shadows": shadows},
                "camera": {
                    "position": [0.5, -1.0, 6],
                    "look_at": [0, 0, 0],
                    "fov": 40,
                    "resolution": [80, 60],
                },
                "lights": [
                    {"kind": "directional", "spectrum": "cie:D65", "direction": [0.3, 0.5, 1]},
                    {"kind": "point", "spectrum": "cie:D65", "position": [0, 0.5, 4]},
                ],
                "materials": [{"name": "w", "diffuse": [0.8, 0.8, 0.8], "specular": 0.3}],
                "objects": [
                    {"kind": "sphere", "center": [1.2, 0, 0], "radius": 0.8, "material": "w"},
                    {
                        "kind": "box",
                        "min": [-0.5, -0.5, -0.5],
                        "max": [0.5, 0.5, 0.5],
                        "material": "w",
                        "transform": {"rotate": [10, 20, 30], "translate": [-1.2, 0, 0]},
                    },
                ],
            },
            "<acne test>",
        )

    plain = render(scene(False), ("rgb",), progress=False)
    shadowed = render(scene(True), ("rgb",), progress=False)
    np.testing.assert_array_equal(shadowed.object_id, plain.object_id)
    assert (plain.object_id == 0).sum() > 300 and (plain.object_id == 1).sum() > 200
    np.testing.assert_array_equal(shadowed.images["rgb"], plain.images["rgb"])


def test_point_light_shadow_rays_stop_at_the_light():
    """An occluder beyond a point light casts no shadow; one between the light and the
    surface does."""
    from spectral.renderer.raycast import visibility

    scene = scene_from_dict(
        {
            "settings": {"shadows": True},
            "lights": [{"kind": "point", "spectrum": "cie:D65", "position": [0, 0, 2]}],
            "materials": WHITE,
            "objects": [
                # a ceiling above the light
                {
                    "kind": "rectangle",
                    "center": [0, 0, 3],
                    "normal": [0, 0, -1],
                    "size": [10, 10],
                    "material": "w",
                },
                # a small tile halfway between the light and the floor point (1, 0, 0)
                {
                    "kind": "rectangle",
                    "center": [0.5, 0, 1],
                    "normal": [0, 0, 1],
                    "size": [0.2, 0.2],
                    "material": "w",
                },
            ],
        }
    )
    floor = np.array([[0.0, 0, 0], [1.0, 0, 0], [-1.0, 0.5, 0], [3.0, 3.0, 0]])
    up = np.tile([0.0, 0, 1], (4, 1))
    np.testing.assert_array_equal(visibility(scene, floor, up, 1e-6), [[True, False, True, True]])


def _objects(*objects):
    return scene_from_dict({"materials": WHITE, "objects": list(objects)}).objects


def test_box_slabs_for_rays_of_every_sign_and_from_inside():
    (box,) = _objects({"kind": "box", "min": [-1, -1, -1], "max": [1, 2, 3], "material": "w"})
    s = 1 / math.sqrt(2)
    o = np.array([[5.0, 0.2, 0.3], [0, -4, 0], [3, 3.5, 0.1], [0, 0, 0], [0, 0, 0], [5, 5, 5]])
    d = np.array([[-1.0, 0, 0], [0, 1, 0], [-s, -s, 0], [0, 0, 1], [0, 0, -1], [1, 0, 0]])
    t, _ = box.intersect(o, d, 1e-9)
    # by hand: x = 1 at t 4; y = −1 at t 3; x = 1 at 2√2 (y 1.5 then, inside);
    # from the centre: the exit faces z = 3 and z = −1; the last ray misses
    np.testing.assert_allclose(t, [4, 3, 2 * math.sqrt(2), 3, 1, np.inf], rtol=1e-12)
    normals = box.normals(o[:5], d[:5], t[:5])
    expected = [[1, 0, 0], [0, -1, 0], [1, 0, 0], [0, 0, 1], [0, 0, -1]]
    np.testing.assert_allclose(normals, expected, atol=1e-12)


def test_rectangle_extent_is_its_size():
    (rect,) = _objects(
        {"kind": "rectangle", "normal": [0, 0, 1], "up": [0, 1, 0], "size": [2, 1], "material": "w"}
    )
    # |x| <= 1 and |y| <= 0.5 are inside: a ray down −z from z = 4 hits at t = 4
    xy = np.array([[0.9, 0.4], [-0.9, -0.45], [1.1, 0], [0, 0.6], [0.5, -0.7]])
    o = np.column_stack([xy, np.full(len(xy), 4.0)])
    d = np.tile([0.0, 0, -1], (len(xy), 1))
    t, _ = rect.intersect(o, d, 1e-9)
    np.testing.assert_array_equal(t, [4, 4, np.inf, np.inf, np.inf])


def test_scaled_sphere_normals_use_the_inverse_transpose():
    """A unit sphere scaled by (2, 1, 1) is the ellipsoid x²/4 + y² + z² = 1, whose normal at
    (x, y, z) is along its gradient (x/4, y, z); a ray down −z at (1, 0.5) meets it at
    z = √0.5."""
    (ball,) = _objects(
        {"kind": "sphere", "radius": 1, "material": "w", "transform": {"scale": [2, 1, 1]}}
    )
    o, d = np.array([[1.0, 0.5, 5.0]]), np.array([[0.0, 0, -1]])
    t, _ = ball.intersect(o, d, 1e-9)
    z = math.sqrt(0.5)
    np.testing.assert_allclose(t, [5 - z], rtol=1e-12)
    gradient = np.array([1 / 4, 0.5, z])
    np.testing.assert_allclose(
        ball.normals(o, d, t)[0], gradient / np.linalg.norm(gradient), rtol=1e-12
    )


def test_transformed_mesh_sphere_matches_the_transformed_analytic_sphere(tmp_path):
    """Vertex normals of a mesh go through the inverse transpose too: under a non-uniform
    scale (and a rotation) the smooth mesh shades like the analytic ellipsoid."""
    trimesh = pytest.importorskip("trimesh")
    mesh = trimesh.creation.icosphere(subdivisions=5, radius=1.0)
    mesh.export(tmp_path / "ball.obj", include_normals=True)
    transform = {"scale": [2, 1, 1], "rotate": [0, 0, 30]}
    light = [{"kind": "directional", "spectrum": "cie:D65", "direction": [0.3, 0.4, 1]}]

    def shot(obj):
        objects = [{**obj, "material": "w", "transform": transform}]
        scene = ortho_scene(
            light, WHITE, objects, resolution=(81, 61), width=4.4, base_dir=tmp_path
        )
        return render(scene, ("rgb",), progress=False)

    analytic = shot({"kind": "sphere", "radius": 1})
    meshed = shot({"kind": "mesh", "file": "ball.obj"})
    both = (analytic.object_id >= 0) & (meshed.object_id >= 0)
    assert both.sum() > 2000
    np.testing.assert_allclose(meshed.images["rgb"][both], analytic.images["rgb"][both], atol=0.02)


def test_surfaces_are_two_sided_the_normal_faces_the_ray():
    """A plane seen from below, lit from below, is lit as from above: the renderer turns the
    normal towards the camera (kd · light at every pixel); inside a sphere the normals point
    to the centre."""
    from spectral.renderer.raycast import trace

    light = [{"kind": "directional", "spectrum": "cie:D65", "direction": [0, 0, -1]}]
    plane = [{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "material": "w"}]
    scene = ortho_scene(light, WHITE, plane, resolution=(8, 6), width=2.0, position=(0, 0, -5))
    image = render(scene, ("rgb",), progress=False).images["rgb"]
    light_rgb = scene.projection()(scene.lights[0].spectrum)
    np.testing.assert_allclose(image.reshape(-1, 3), np.tile(0.8 * light_rgb, (48, 1)), rtol=1e-6)

    ball = scene_from_dict({"materials": WHITE, "objects": SPHERE})
    o = np.zeros((3, 3))
    d = np.array([[1.0, 0, 0], [0, -1, 0], [0, 0.6, 0.8]])
    hits = trace(ball, o, d, 1e-9)
    np.testing.assert_allclose(hits.t, 1.0, rtol=1e-12)
    np.testing.assert_allclose(hits.normal, -d, atol=1e-12)


def test_tiles_rendered_on_threads_equal_one_thread(monkeypatch):
    """Tiles are independent: rendering them side by side gives the serial image bit for
    bit (images, spectra and object ids), with shadows, sub-pixel samples and both models."""
    scene = load_scene(example_scene_path("colorchecker"))
    camera = scene.camera.with_resolution(160, 120)
    runs = {}
    for threads in ("1", "3"):
        monkeypatch.setenv("SPECTRAL_TILE_THREADS", threads)
        monkeypatch.setattr("spectral.renderer.film.TILE_PIXELS", 2048)  # ten tiles
        runs[threads] = render(scene, ("spectral", "rgb"), keep_spectra=True, camera=camera)
    one, many = runs["1"], runs["3"]
    for model in ("spectral", "rgb"):
        np.testing.assert_array_equal(one.images[model], many.images[model])
    np.testing.assert_array_equal(one.spectra, many.spectra)
    np.testing.assert_array_equal(one.object_id, many.object_id)


@pytest.mark.parametrize("value", ["0", "-2", "two"])
def test_a_bad_tile_thread_count_is_a_named_error(monkeypatch, value):
    monkeypatch.setenv("SPECTRAL_TILE_THREADS", value)
    scene = load_scene(example_scene_path("two_lights"))
    with pytest.raises(SpectralError, match="SPECTRAL_TILE_THREADS"):
        render(scene, ("rgb",), camera=scene.camera.with_resolution(8, 6))


def test_an_interrupt_in_a_threaded_render_starts_no_more_tiles(monkeypatch):
    """Ctrl-C (or an error) in one tile stops the render: tiles not yet started never start."""
    import spectral.renderer.film as direct

    monkeypatch.setenv("SPECTRAL_TILE_THREADS", "2")
    monkeypatch.setattr("spectral.renderer.film.TILE_PIXELS", 256)  # 75 tiles
    calls = []
    real_add = direct.Film.add_object_ids  # every tile stores its ids, whichever shader ran

    def add_object_ids(*args):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real_add(*args)

    monkeypatch.setattr(direct.Film, "add_object_ids", add_object_ids)
    scene = load_scene(example_scene_path("two_lights"))
    with pytest.raises(KeyboardInterrupt):
        render(scene, ("rgb",), camera=scene.camera.with_resolution(160, 120))
    assert len(calls) < 40  # of 75: the rest were cancelled, not rendered


# --- the shadow-ray offset and the camera's geometry ------------------------------------------


def _lit_mesh_scene(tmp_path, shadows: bool):
    trimesh = pytest.importorskip("trimesh")
    ball = tmp_path / "ball.obj"
    if not ball.exists():
        # A convex mesh of flat triangles: no point of it can shadow another lit point.
        trimesh.creation.icosphere(subdivisions=3, radius=1.0).export(ball, include_normals=False)
    return sp.scene_from_dict(
        {
            "settings": {"shadows": shadows},
            "camera": {
                "kind": "orthographic",
                "position": [0.3, 0.4, 5],
                "look_at": [0, 0, 0],
                "width": 2.4,
                "resolution": [96, 96],
            },
            "lights": [
                {"kind": "directional", "spectrum": "cie:D65", "direction": [0.4, 0.6, 1]},
                {"kind": "point", "spectrum": "cie:D65", "position": [-1.5, 1.0, 3.0]},
            ],
            "materials": [{"name": "w", "diffuse": [0.8, 0.8, 0.8], "specular": 0.0}],
            # Flat facets: a smooth normal near the terminator may face a light its own
            # face does not, and then the face shadows it (rightly).
            "objects": [{"kind": "mesh", "file": "ball.obj", "material": "w", "flat": True}],
        },
        "<mesh acne>",
        base_dir=tmp_path,
    )


def test_a_lit_convex_mesh_never_shadows_itself(tmp_path):
    """Shadow rays start off the surface by the scene's offset: on a convex mesh every pixel
    facing a light is lit by it, so shadows on and off give the same image, pixel for pixel
    (without the offset about one mesh pixel in seven self-shadowed)."""
    plain = sp.render(_lit_mesh_scene(tmp_path, False), ("rgb",), progress=False)
    shadowed = sp.render(_lit_mesh_scene(tmp_path, True), ("rgb",), progress=False)
    mesh = plain.object_id == 0
    assert mesh.sum() > 5000
    assert np.array_equal(shadowed.object_id, plain.object_id)
    darker = np.any(shadowed.images["rgb"] != plain.images["rgb"], axis=-1)
    assert int(darker[mesh].sum()) == 0


@pytest.mark.parametrize("resolution", [(64, 48), (48, 64), (33, 17)])
def test_perspective_rays_make_the_field_of_view_with_square_pixels(resolution):
    w, h = resolution
    fov = 50.0
    camera = sp.Camera("perspective", np.array([1.0, 2.0, 7.0]), np.array([1.0, 2.0, 0.0]),
                       fov_deg=fov, resolution=resolution)  # fmt: skip
    origins, d = camera.rays(0, h)
    np.testing.assert_allclose(origins, np.broadcast_to([1.0, 2.0, 7.0], origins.shape))
    # On the image plane one unit in front of the camera (forward is -z, right +x, up +y):
    plane = d[:, :2] / -d[:, 2:3]
    x, y = plane[:, 0].reshape(h, w), plane[:, 1].reshape(h, w)
    half = np.tan(np.radians(fov) / 2)
    pitch = 2 * half / h  # the vertical pixel size
    # Pixel centres: the top row sits half a pixel below the top edge, which makes fov/2.
    np.testing.assert_allclose(y[0], half - pitch / 2)
    np.testing.assert_allclose(y[-1], -(half - pitch / 2))
    np.testing.assert_allclose(np.arctan(y[0, 0] + pitch / 2), np.radians(fov) / 2)
    # Horizontally the same pixel size (square pixels): the width spans aspect × the height.
    np.testing.assert_allclose(np.diff(x, axis=1), pitch)
    np.testing.assert_allclose(-np.diff(y, axis=0), pitch)
    np.testing.assert_allclose(x[:, -1] + pitch / 2, half * w / h)
    np.testing.assert_allclose(x[:, 0] - pitch / 2, -half * w / h)


@pytest.mark.parametrize("resolution", [(64, 48), (20, 40)])
def test_orthographic_rays_span_the_width_with_square_pixels(resolution):
    w, h = resolution
    camera = sp.Camera("orthographic", np.array([0.0, 0.0, 5.0]), np.zeros(3), width=3.0,
                       resolution=resolution)  # fmt: skip
    origins, d = camera.rays(0, h)
    np.testing.assert_allclose(d, np.broadcast_to([0.0, 0.0, -1.0], d.shape))
    x, y = origins[:, 0].reshape(h, w), origins[:, 1].reshape(h, w)
    pitch = 3.0 / w
    np.testing.assert_allclose(np.diff(x, axis=1), pitch)
    np.testing.assert_allclose(-np.diff(y, axis=0), pitch)
    np.testing.assert_allclose([x[0, 0] - pitch / 2, x[0, -1] + pitch / 2], [-1.5, 1.5])
    np.testing.assert_allclose(y[0, 0] + pitch / 2, 1.5 * h / w)  # the top row is +up
    # Tiles of rows give the same rays as the whole image.
    tile_o, _ = camera.rays(3, 7)
    np.testing.assert_allclose(tile_o, origins[3 * w : 7 * w])


def test_the_tile_loop_gives_blas_one_thread_and_the_rest_back():
    """While tiles render, BLAS has one thread (the kernels already keep every core busy,
    and idle OpenBLAS threads spin beside them); after the loop, the caller's setting."""
    from threadpoolctl import threadpool_info, threadpool_limits

    from spectral.renderer.render import run_tiles

    np.ones((4, 4)) @ np.ones((4, 4))  # numpy's BLAS loaded

    def blas_threads():
        return [pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"]

    class Transport:
        threads = 2

        def __call__(self, o, d, sample):
            return blas_threads()

    seen = {}

    def store(p0, p1, threads):
        seen[p0] = threads

    with threadpool_limits(2, user_api="blas"):
        before = blas_threads()
        if not before or max(before) < 2:
            pytest.skip("this BLAS takes fewer than 2 threads here")
        spans = [(0, 1), (1, 2), (2, 3)]
        run_tiles(spans, 3, lambda p0, p1: (p0, p1, None), store, Transport(), False)
        assert blas_threads() == before
    assert sorted(seen) == [0, 1, 2]
    assert all(threads == [1] * len(before) for threads in seen.values())


@pytest.mark.parametrize("tile_threads, cores, want", [(2, 2, 1), (2, 8, 4), (1, 4, 4), (3, 2, 1)])
def test_a_tiles_kernels_take_their_share_of_the_cores(monkeypatch, tile_threads, cores, want):
    """On the tile loop's threads the ray and path kernels split over the cores the other
    tiles leave them (kernel_threads: numba's threads over the tile threads, at least
    one), not over every core again, their pieces in the one pool of every core's
    threads; outside the loop, every core."""
    import numba

    from spectral.backend import kernel_pool, kernel_threads
    from spectral.renderer.render import run_tiles

    monkeypatch.setattr(numba.config, "NUMBA_NUM_THREADS", cores)

    class Transport:
        threads = tile_threads

        def __call__(self, o, d, sample):
            assert kernel_pool()._max_workers == cores  # one pool for every tile's pieces
            return kernel_threads()

    seen = {}
    spans = [(k, k + 1) for k in range(4)]
    store = lambda p0, p1, threads: seen.__setitem__(p0, threads)  # noqa: E731
    run_tiles(spans, 4, lambda p0, p1: (p0, p1, None), store, Transport(), False)
    assert seen == {k: want for k in range(4)}
    assert kernel_threads() == cores  # this thread is no tile thread
