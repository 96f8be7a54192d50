"""The direct integrator's compiled tile shading (spectral.renderer.direct_kernel) against
its numpy reference (direct.shade_tile_numpy): the same tiles, the same tables, equal to
~1e-12 relative, on scenes with every light kind (spots with a smooth and a hard edge),
attenuation, checker textures, shadows, ambient light, several materials and exponents,
transformed shapes, meshes (flat and smooth) and both flavours, for both models and the
kept spectra."""

from __future__ import annotations

import numpy as np
import pytest

import spectral as sp
from spectral.renderer import direct, film
from spectral.renderer.direct import shade_tile_numpy, tile_shader
from spectral.renderer.phong import model_tables
from spectral.renderer.raycast import scene_epsilon
from spectral.renderer.tables import (
    background_colours,
    camera_background,
    projected_tables,
    spectral_tables,
)
from spectral.rgbmodel.inputs import prepare

pytest.importorskip("numba")
from spectral.renderer.direct_kernel import CompiledTileShader
from spectral.renderer.tables import direct_light_record


@pytest.fixture(autouse=True)
def compiled_tiles(monkeypatch):
    """The compiled tile kernels even for these small renders on an empty numba cache."""
    monkeypatch.setenv("SPECTRAL_BACKEND", "compiled")


# An octahedron: a closed mesh with slanted faces, smooth normals differ from flat ones.
OCTAHEDRON = """v 1 0 0
v -1 0 0
v 0 1 0
v 0 -1 0
v 0 0 1
v 0 0 -1
f 1 3 5
f 3 2 5
f 2 4 5
f 4 1 5
f 3 1 6
f 2 3 6
f 4 2 6
f 1 4 6
"""


SPOTS = (
    {"kind": "spot", "spectrum": "led:590", "position": [0.6, 3.5, 2.5],
     "look_at": [0.2, 0.0, 0.4], "cone_angle": 25, "falloff_start": 12, "intensity": 1.5,
     "attenuation": [1.0, 0.0, 0.08]},
    {"kind": "spot", "spectrum": "cie:F11", "position": [-1.5, 2.5, -1.0],
     "axis": [0.3, -1.0, 0.2], "cone_angle": 20, "falloff_start": 20, "intensity": 0.6},
)  # fmt: skip
"""A spot with a smooth fall-off on the floor by the cyan sphere, and a hard-edged one."""


def scene_data(shading: str, shadows: bool = True) -> dict:
    """Every light kind, attenuation, a checker floor and wall, several materials and
    exponents, transformed analytic shapes and two meshes (flat, smooth)."""
    plastic = 0.25 if shading == "physical" else 0.4
    ambient = "radiance" if shading == "physical" else "intensity"
    sun = "irradiance" if shading == "physical" else "intensity"
    return {
        "settings": {
            "grid": {"start": 400, "stop": 700, "step": 10},
            "shading": shading,
            "shadows": shadows,
            "background": "constant:0.05",
        },
        "camera": {"position": [0.3, 2.2, 6.5], "look_at": [0, 0.6, 0], "fov": 45},
        "lights": [
            {
                "kind": "point",
                "spectrum": "led:460",
                "position": [-2.5, 3.0, 2.0],
                "intensity": 2.0,
                "attenuation": [1.0, 0.2, 0.05],
            },
            {"kind": "directional", "spectrum": "cie:A", "direction": [1, 0.9, 0.5], sun: 0.8},
            {"kind": "point", "spectrum": "cie:D65", "position": [1.5, 1.2, 1.5]},
            {"kind": "ambient", "spectrum": "cie:D65", ambient: 0.1},
            SPOTS[0],
            SPOTS[1],
        ],
        "materials": [
            {"name": "red", "diffuse": "colorchecker:red", "specular": plastic, "exponent": 7},
            {"name": "cyan", "diffuse": "colorchecker:cyan", "specular": plastic},
            {"name": "green", "diffuse": "colorchecker:green", "specular": 0.1, "exponent": 60},
            {
                "name": "checker",
                "diffuse": {"checker": ["constant:0.7", "colorchecker:blue"], "scale": 0.5},
                "specular": 0.05,
            },
            {"name": "gold", "diffuse": "colorchecker:yellow", "specular": 0.2, "exponent": 3},
        ],
        "objects": [
            {
                "kind": "sphere",
                "center": [0, 0, 0],
                "radius": 0.6,
                "material": "red",
                "transform": {"scale": [1.4, 0.8, 1.0], "translate": [-1.4, 0.5, 0]},
            },
            {"kind": "sphere", "center": [0.2, 0.55, 0.6], "radius": 0.55, "material": "cyan"},
            {
                "kind": "box",
                "min": [-0.4, 0, -0.4],
                "max": [0.4, 0.9, 0.4],
                "material": "green",
                "transform": {"rotate": [10, 35, 0], "translate": [1.5, 0.1, -0.6]},
            },
            {"kind": "plane", "point": [0, 0, 0], "normal": [0, 1, 0], "material": "checker"},
            {
                "kind": "rectangle",
                "center": [0, 1.5, -2.5],
                "normal": [0, 0.2, 1],
                "up": [0, 1, 0],
                "size": [6, 3],
                "material": "checker",
            },
            {
                "kind": "mesh",
                "file": "octa.obj",
                "material": "gold",
                "smooth": True,  # across its 109.5° edges, which a crease angle keeps sharp
                "transform": {"scale": 0.4, "translate": [-0.3, 1.7, -0.5]},
            },
            {
                "kind": "mesh",
                "file": "octa.obj",
                "material": "red",
                "flat": True,
                "transform": {"scale": 0.35, "rotate": [0, 30, 0], "translate": [0.9, 1.6, 0.4]},
            },
        ],
    }


@pytest.fixture(scope="module")
def mesh_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("tile_kernel")
    (folder / "octa.obj").write_text(OCTAHEDRON)
    return folder


def both_shaders(scene, models=("spectral", "rgb"), keep_spectra=True, sensor=None):
    """The compiled and the numpy shading of the same render's tiles (with ``sensor``, a
    film.SensorExit: the camera's channel too)."""
    scene = prepare(scene)
    projection = scene.projection()
    camera = scene.camera
    eps = scene_epsilon(scene, camera)
    tables = {m: model_tables(scene, m, "fast", projection) for m in models}
    spectral_ref = spectral_tables(scene) if keep_spectra else None
    background = background_colours(scene, projection, models)
    if sensor is not None:
        tables[film.CAMERA] = projected_tables(spectral_tables(scene), sensor)
        background[film.CAMERA] = camera_background(scene, sensor)
    compiled = tile_shader(scene, "fast", projection, tables, spectral_ref, background, eps)
    assert isinstance(compiled, CompiledTileShader)

    def numpy_path(o, d):
        args = (scene, "fast", projection, tables, spectral_ref, background, eps)
        return shade_tile_numpy(*args, o, d)

    return camera, compiled, numpy_path


def assert_close(a, b):
    """Equal to 1e-12 relative (of the tile's largest value, for values near zero)."""
    scale = float(np.abs(b).max())
    assert scale > 0
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * scale)


@pytest.mark.parametrize("shading", ["classic", "physical"])
@pytest.mark.parametrize("shadows", [True, False])
def test_compiled_tile_equals_the_numpy_path(mesh_dir, shading, shadows):
    scene = sp.scene_from_dict(scene_data(shading, shadows), "tile kernel", mesh_dir)
    camera = scene.camera.with_resolution(96, 72)
    scene_camera, compiled, numpy_path = both_shaders(scene)
    assert compiled.lobes
    o, d = camera.sample_rays(0, 96 * 72)
    fast, ref = compiled(o, d), numpy_path(o, d)
    np.testing.assert_array_equal(fast.object, ref.object)
    # every kind of object is seen, lit and shadowed, and both checker colours show
    assert set(np.unique(ref.object)) == set(range(-1, len(scene.objects)))
    for model in ("spectral", "rgb"):
        assert_close(fast.colours[model], ref.colours[model])
    assert_close(fast.spectra, ref.spectra)
    # the RGB model differs from the spectral one: the test compares real colour
    differ = np.abs(ref.colours["rgb"] - ref.colours["spectral"]).max()
    assert differ > 1e-3 * np.abs(ref.colours["spectral"]).max()
    del scene_camera


def test_compiled_tile_carries_the_camera_channel(mesh_dir):
    """With a sensor the camera's channel (photo-electrons r, g, b and photons: 4 columns)
    is shaded in the same pass, equal to the numpy path's."""
    scene = sp.scene_from_dict(scene_data("physical"), "tile kernel", mesh_dir)
    rng = np.random.default_rng(1)
    sensor = film.SensorExit(rng.uniform(0.0, 5.0, (scene.grid.count, 4)))
    camera = scene.camera.with_resolution(48, 36)
    _, compiled, numpy_path = both_shaders(scene, ("rgb",), keep_spectra=False, sensor=sensor)
    o, d = camera.sample_rays(0, 48 * 36)
    fast, ref = compiled(o, d), numpy_path(o, d)
    assert set(fast.colours) == {"rgb", film.CAMERA} and fast.spectra is None
    assert fast.colours[film.CAMERA].shape == (48 * 36, 4)
    for channel in ("rgb", film.CAMERA):
        assert_close(fast.colours[channel], ref.colours[channel])


@pytest.mark.parametrize("shading", ["classic", "physical"])
def test_diffuse_only_scene_skips_no_light(mesh_dir, shading):
    """Without specular terms the kernels leave the lobes out (they would add 0): the
    result is still the numpy path's, which evaluates them."""
    data = scene_data(shading)
    for material in data["materials"]:
        material["specular"] = 0.0
    scene = sp.scene_from_dict(data, "tile kernel, diffuse", mesh_dir)
    camera = scene.camera.with_resolution(64, 48)
    _, compiled, numpy_path = both_shaders(scene)
    assert not compiled.lobes
    o, d = camera.sample_rays(0, 64 * 48)
    fast, ref = compiled(o, d), numpy_path(o, d)
    for model in ("spectral", "rgb"):
        assert_close(fast.colours[model], ref.colours[model])
    assert_close(fast.spectra, ref.spectra)


def test_scene_exercises_shadows_and_both_checker_cells(mesh_dir):
    """The test scene is not trivial: shadows darken some points and the checker's twin
    material is shaded (a compiled path that ignored either would fail above)."""
    scene = sp.scene_from_dict(scene_data("classic"), "tile kernel", mesh_dir)
    unshadowed = sp.scene_from_dict(scene_data("classic", False), "tile kernel", mesh_dir)
    camera = scene.camera.with_resolution(96, 72)
    a = sp.render(scene, ("spectral",), camera=camera, progress=False)
    b = sp.render(unshadowed, ("spectral",), camera=camera, progress=False)
    darker = (a.images["spectral"] < b.images["spectral"] - 1e-4).all(axis=-1)
    assert darker.mean() > 0.05
    floor = a.object_id == 3
    luminance = a.images["spectral"][floor].sum(axis=-1)
    assert np.ptp(luminance) > 0.1  # white and blue cells


def test_light_record_fields(mesh_dir):
    scene = sp.scene_from_dict(scene_data("classic"), "tile kernel", mesh_dir)
    lights = direct_light_record(scene)
    assert lights.kind.tolist() == [1, 0, 1, 2, 2]  # the ambient light is not a direct light
    np.testing.assert_array_equal(lights.vector[0], [-2.5, 3, 2])
    np.testing.assert_array_equal(lights.attenuation[0], [1, 0.2, 0.05])
    np.testing.assert_allclose(lights.vector[1], np.array([1, 0.9, 0.5]) / np.sqrt(2.06))
    # the spots: position, attenuation, the unit axis towards look_at, the cosines
    np.testing.assert_array_equal(lights.vector[3], [0.6, 3.5, 2.5])
    np.testing.assert_array_equal(lights.attenuation[3], [1.0, 0.0, 0.08])
    np.testing.assert_allclose(lights.axis[3], np.array([-0.4, -3.5, -2.1]) / np.sqrt(16.82))
    np.testing.assert_allclose(lights.cone[3], np.cos(np.radians([25, 12])), rtol=1e-15)
    np.testing.assert_allclose(lights.axis[4], np.array([0.3, -1, 0.2]) / np.sqrt(1.13))
    assert lights.cone[4, 0] == lights.cone[4, 1] == np.cos(np.radians(20))
    assert not lights.axis[:3].any() and not lights.cone[:3].any()  # zeros for the others


def test_scene_lights_the_spots_cones_and_edges(mesh_dir):
    """The spots reach the objects the camera sees on both sides of their cones' edges:
    inside the fall-off start, within the smooth spot's fall-off band, and beyond."""
    from spectral.renderer.raycast import trace

    scene = sp.scene_from_dict(scene_data("classic"), "tile kernel", mesh_dir)
    o, d = scene.camera.with_resolution(96, 72).sample_rays(0, 96 * 72)
    hits = trace(scene, o, d, 1e-7)
    seen = o[hits.object >= 0] + hits.t[hits.object >= 0, None] * d[hits.object >= 0]
    smooth, hard = [light for light in scene.lights if light.kind == "spot"]
    for spot, band in ((smooth, True), (hard, False)):
        point = sp.Light("point", None, position=spot.position, attenuation=spot.attenuation)
        share = spot.geometry(seen).falloff / point.geometry(seen).falloff
        assert (share == 1).mean() > 0.01 and (share == 0).mean() > 0.3
        assert ((share > 0.05) & (share < 0.95)).mean() > (0.005 if band else -1)
        assert band or set(np.unique(share)) == {0.0, 1.0}


def test_render_uses_the_compiled_shader_and_equals_the_numpy_engine(mesh_dir, monkeypatch):
    """A whole render through the compiled shader equals the oracle render (the numpy ray
    engine, which shades through numpy) to float32 rounding, multi-sampled, with spectra."""
    scene = sp.scene_from_dict(scene_data("physical"), "tile kernel", mesh_dir)
    camera = scene.camera.with_resolution(40, 30).with_samples(4)
    fast = sp.render(scene, ("spectral", "rgb"), camera=camera, keep_spectra=True, progress=False)
    monkeypatch.setenv("SPECTRAL_BACKEND", "numpy")
    chosen = []
    real = direct.shade_tile_numpy

    def spy(*args):
        chosen.append(True)
        return real(*args)

    monkeypatch.setattr(direct, "shade_tile_numpy", spy)
    oracle = sp.render(scene, ("spectral", "rgb"), camera=camera, keep_spectra=True, progress=False)
    assert chosen  # the oracle engine shades through numpy
    np.testing.assert_array_equal(fast.object_id, oracle.object_id)
    for model in ("spectral", "rgb"):
        a, b = fast.images[model], oracle.images[model]
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6 * float(b.max()))
    np.testing.assert_allclose(fast.spectra, oracle.spectra, rtol=1e-5, atol=1e-7)


def test_reference_path_shades_through_numpy(mesh_dir):
    scene = prepare(sp.scene_from_dict(scene_data("classic"), "tile kernel", mesh_dir))
    projection = scene.projection()
    tables = {"spectral": model_tables(scene, "spectral", "reference", projection)}
    background = background_colours(scene, projection, ("spectral",))
    args = (scene, "reference", projection, tables, None, background, 1e-7)
    assert not isinstance(tile_shader(*args), CompiledTileShader)


def test_the_numpy_backend_shades_through_numpy_and_the_compiled_one_compiles(mesh_dir):
    scene = prepare(sp.scene_from_dict(scene_data("classic"), "tile kernel", mesh_dir))
    projection = scene.projection()
    tables = {"rgb": model_tables(scene, "rgb", "fast", projection)}
    background = background_colours(scene, projection, ("rgb",))
    args = (scene, "fast", projection, tables, None, background, 1e-7)
    assert not isinstance(tile_shader(*args, "numpy"), CompiledTileShader)
    assert isinstance(tile_shader(*args, "compiled"), CompiledTileShader)


def test_the_tile_kernels_are_at_hand_after_a_call():
    from spectral.backend import compiled_or_cached
    from spectral.renderer.direct_kernel import kernels

    assert compiled_or_cached(*kernels())  # the tests above called both kernels here
