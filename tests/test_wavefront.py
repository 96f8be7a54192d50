"""The path kernel's fast path for diffuse scenes (spectral.renderer.wave_kernel): the same
paths as the per-path kernel, in waves of lanes, so the same images to rounding, on every
kind of scene it takes; the scenes it refuses; and scripts/exp_wavefront.py, which times
the two forms side by side."""

from __future__ import annotations

import contextlib
import io
import re
import sys
from pathlib import Path

import numpy as np
import pytest

import spectral as sp
from spectral.rays import kernels as K
from spectral.renderer import path_compiled as PC
from spectral.scene.loader import example_scenes_dir, scene_from_dict
from spectral.spectra.spectrum import WavelengthGrid

SCRIPTS = Path(__file__).resolve().parent.parent / "scripts"
sys.path.insert(0, str(SCRIPTS))

import exp_wavefront as exp  # noqa: E402

GRID = {"start": 400, "stop": 700, "step": 50}


def scene(settings=None, **tables):
    data = {"settings": {"shading": "physical", "integrator": "path", "grid": GRID,
                         "max_depth": 6, **(settings or {})}}  # fmt: skip
    data.update(tables)
    return scene_from_dict(data, "test.toml", example_scenes_dir())


CAMERA = {"position": [0, 0.2, 4], "look_at": [0, 0, 0], "fov": 50, "resolution": [12, 10],
          "samples": 4}  # fmt: skip
WALLS = [
    {"kind": "rectangle", "center": [0, -1, 0], "normal": [0, 1, 0], "up": [0, 0, -1],
     "size": [6, 6], "material": "floor"},
    {"kind": "sphere", "center": [-0.5, -0.4, 0], "radius": 0.6, "material": "red"},
    {"kind": "box", "min": [0.5, -1.0, 0.0], "max": [1.1, -0.2, 0.6], "material": "white",
     "transform": {"rotate": [0, 25, 0]}},
    {"kind": "rectangle", "center": [0, 0, -1.5], "normal": [0, 0, 1], "up": [0, 1, 0],
     "size": [1.2, 1.2], "material": "black"},
]  # fmt: skip
MATERIALS = [
    {"name": "floor", "diffuse": {"checker": ["constant:0.7", "constant:0.1"], "scale": 0.5},
     "specular": 0.0},
    {"name": "red", "diffuse": "colorchecker:red", "specular": 0.0},
    {"name": "white", "diffuse": 0.8, "specular": 0.0},
    {"name": "black", "diffuse": 0.0, "specular": 0.0},
    {"name": "lamp", "diffuse": 0.5, "specular": 0.0, "emission": "blackbody:3000",
     "radiance": 40},
    {"name": "two-sided lamp", "diffuse": 0.0, "specular": 0.0, "emission": "cie:D65",
     "radiance": 20, "two_sided": True},
]  # fmt: skip
LIGHTS = {
    "a rectangle": [{"kind": "rectangle", "center": [0, 1.5, 0], "normal": [0, -1, 0],
                     "up": [0, 0, 1], "size": [1, 0.6], "material": "lamp"}],
    "a sphere and a turned two-sided rectangle": [
        {"kind": "sphere", "center": [1.2, 1.0, -0.5], "radius": 0.25, "material": "lamp"},
        {"kind": "rectangle", "center": [-1.2, 0.8, -0.4], "normal": [0, -1, 0], "up": [0, 0, 1],
         "size": [0.5, 0.5], "material": "two-sided lamp", "transform": {"rotate": [30, 0, 10]}},
    ],
}  # fmt: skip


def both_forms(s, y_weights=None, n=960, per_pixel=4, forward=(0, 0, -1.0), spread=0.35):
    """(the per-path form's, the wave form's) (object ids, float64 radiance rows, Y sums) of
    ``n`` rays from the camera's position in random directions about ``forward`` (``spread``
    across), runs of ``per_pixel`` summed."""
    from spectral.renderer.path import path_setup

    rng = np.random.default_rng(0)
    o = np.tile(np.asarray(s.camera.position, dtype=float), (n, 1))
    d = rng.normal(size=(n, 3)) * [spread, spread, 0.0] + forward
    d /= np.linalg.norm(d, axis=1)[:, None]
    out = []
    for wave in (False, True):
        fits = PC.wave_fits
        PC.wave_fits = (lambda _: False) if not wave else fits
        try:  # a setup each: a setup's form is decided once (path_compiled.setup_form)
            setup = path_setup(s, ("spectral",), None, False, s.camera, backend="compiled")
            assert PC.setup_form(setup)[2] is wave
            y = None if y_weights is None else y_weights(setup.tables.background.shape[-1])
            out.append(PC.trace_pixel_sums_compiled(setup, o, d, np.arange(n), per_pixel, y))
        finally:
            PC.wave_fits = fits
    return out


@pytest.fixture(autouse=True)
def compiled(monkeypatch):
    monkeypatch.setenv("SPECTRAL_BACKEND", "compiled")


@pytest.fixture(params=["in lanes", "through the BVH"])
def walk(request, monkeypatch):
    """The wave form's rays tested against every primitive in lanes (a small scene's), or
    walked through the BVH a ray at a time (a larger scene's)."""
    if request.param == "through the BVH":
        monkeypatch.setattr(K, "LANE_PRIMS", -1)
    return request.param


@pytest.mark.parametrize("lights", sorted(LIGHTS))
@pytest.mark.parametrize("sampler", ["sobol", "independent"])
def test_the_wave_form_traces_the_per_path_forms_paths(lights, sampler, walk):
    """Rectangles, spheres, a turned two-sided light, a checker, a turned box, a black
    material, both samplers, the rays in lanes or through the BVH: the same radiance per
    pixel (float64) to rounding."""
    s = scene({"sampler": sampler}, camera=CAMERA, materials=MATERIALS,
              objects=WALLS + LIGHTS[lights])  # fmt: skip
    assert PC.wave_fits(s)
    (ids_a, rad_a, _), (ids_b, rad_b, _) = both_forms(s)
    np.testing.assert_array_equal(ids_a, ids_b)
    assert rad_a.max() > 0 and (rad_a.max(axis=1) == 0).sum() < len(rad_a) // 2
    np.testing.assert_allclose(rad_b, rad_a, rtol=1e-12, atol=1e-12 * rad_a.max())


def test_the_cornell_boxs_meshes_in_lanes_and_through_the_bvh(walk):
    """The measured Cornell box (OBJ meshes, a rectangle light): the same radiance per pixel
    through the wave form, its rays in lanes or through the BVH, as through the per-path
    form."""
    s = sp.load_scene(sp.example_scene_path("cornell_box"), grid=WavelengthGrid(400, 700, 50))
    assert PC.wave_fits(s)
    (ids_a, rad_a, _), (ids_b, rad_b, _) = both_forms(s, forward=(0, 0, 1.0), spread=0.12)
    np.testing.assert_array_equal(ids_a, ids_b)
    assert (ids_a >= 0).mean() > 0.9 and rad_a.max() > 0
    np.testing.assert_allclose(rad_b, rad_a, rtol=1e-12, atol=1e-12 * rad_a.max())


def test_a_render_through_the_wave_form_is_the_per_path_forms_image():
    s = scene(camera=CAMERA, materials=MATERIALS, objects=WALLS + LIGHTS["a rectangle"])
    images = []
    for wave in (False, True):
        fits = PC.wave_fits
        PC.wave_fits = (lambda _: False) if not wave else fits
        try:
            images.append(sp.render(s, ("spectral", "rgb"), progress=False).images)
        finally:
            PC.wave_fits = fits
    for model in ("spectral", "rgb"):
        np.testing.assert_allclose(images[1][model], images[0][model], rtol=1e-6, atol=1e-9)


def test_a_progressive_pass_sums_the_same_y(walk):
    """A noise-estimating pass (each path's Y and Y², summed per pixel) through either form."""
    s = scene(camera=CAMERA, materials=MATERIALS, objects=WALLS + LIGHTS["a rectangle"])
    (ids_a, rad_a, y_a), (ids_b, rad_b, y_b) = both_forms(s, lambda c: np.linspace(0.1, 1, c))
    np.testing.assert_array_equal(ids_a, ids_b)
    np.testing.assert_allclose(rad_b, rad_a, rtol=1e-12, atol=1e-12 * rad_a.max())
    np.testing.assert_allclose(y_b, y_a, rtol=1e-12, atol=1e-12 * y_a.max())
    assert y_a[:, 0].max() > 0


@pytest.mark.parametrize(
    "change",
    [
        {"lights": [{"kind": "point", "position": [0, 1, 1], "spectrum": "cie:D65",
                     "power": 10}]},
        {"lights": [{"kind": "directional", "direction": [0, 1, 1], "spectrum": "cie:D65",
                     "irradiance": 1}]},
        {"lights": [{"kind": "spot", "position": [0, 2, 0], "look_at": [0, 0, 0],
                     "spectrum": "cie:D65", "power": 10, "cone_angle": 30}]},
        {"materials": [{**MATERIALS[1], "specular": 0.1, "exponent": 20}]},
        {"materials": [{**MATERIALS[1], "specular": "metal"}]},
        {"materials": [{"name": "red", "kind": "mirror", "mirror": 0.9}]},
        {"objects": [{"kind": "mesh", "file": "cornell_box_short_block.obj", "flat": True,
                      "material": "lamp"}]},
    ],
    ids=["a point light", "a directional light", "a spot light", "a lobe", "a metal's lobe",
         "a mirror", "a mesh light"],
)  # fmt: skip
def test_the_scenes_the_wave_form_refuses(change):
    materials = {m["name"]: m for m in MATERIALS}
    for m in change.get("materials", []):
        materials[m["name"]] = m
    objects = WALLS + LIGHTS["a rectangle"] + change.get("objects", [])
    s = scene(camera=CAMERA, materials=list(materials.values()), objects=objects,
              lights=change.get("lights", []))  # fmt: skip
    assert not PC.wave_fits(s)


def test_the_script_prints_its_agreement_and_times():
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        status = exp.main(["--resolution", "8x8", "--samples", "2", "--rounds", "1",
                           "--lanes", "32", "--max-depth", "4"])  # fmt: skip
    text = out.getvalue()
    assert status == 0, text
    diff = float(re.search(r"wave against per-path form: (\S+) ", text)[1])
    assert diff < 1e-12
    assert re.search(r"1 thread: per-path form [\d.]+ ms .* wave [\d.]+ ms: [\d.]+x", text)
    assert re.search(r"2 threads: per-path form [\d.]+ ms .* wave [\d.]+ ms: [\d.]+x", text)
