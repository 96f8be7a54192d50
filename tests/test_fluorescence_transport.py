"""Fluorescence in the whitted and path integrators.

Whitted: a fluorescent surface's local term is its matrix applied to the light (D @ E),
seen directly, in a mirror and through dispersive glass whose band groups each carry only
part of the bands. Path: past a fluorescent bounce each camera band's importance goes
through the matrix transposed (β_in = β_out @ D; the integrator applies D to the light
arriving there): the closed emitting sphere's radiance is (I − D)⁻¹ Le at the 1/√N
rate, a line below the emission band lights the floor only at longer wavelengths, a
diagonal matrix is the plain reflectance, and the compiled kernel is the numpy integrator
to 1e-9.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

import spectral as sp
from spectral.renderer import whitted
from spectral.renderer.raycast import scene_epsilon
from spectral.rgbmodel.inputs import prepare
from spectral.spectra.spectrum import Quantity, Spectrum


def unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def write_diagonal_matrix(folder, wavelengths, reflectance):
    """A CSV matrix whose only entries are its diagonal, ``reflectance`` (and the plain
    reflectance as a spectrum CSV beside it): (matrix path, spectrum path)."""
    rows = [
        f"{x},{o},{reflectance[i] if x == o else 0.0}"
        for i, x in enumerate(wavelengths)
        for o in wavelengths
    ]
    matrix = folder / "diagonal.csv"
    matrix.write_text("excitation_nm,emission_nm,value\n" + "\n".join(rows) + "\n")
    plain = folder / "plain.csv"
    samples = "".join(f"{w},{r}\n" for w, r in zip(wavelengths, reflectance, strict=True))
    plain.write_text("wavelength_nm,reflectance\n" + samples)
    return str(matrix), str(plain)


# --- whitted --------------------------------------------------------------------------------


def whitted_scene(floor, extra_materials=(), extra_objects=(), **settings):
    """A fluorescent floor (z = 0) under a head-on directional D65 light, no shadows."""
    return sp.scene_from_dict(
        {
            "settings": {"grid": "380:780:10", "shading": "physical", "integrator": "whitted",
                         "shadows": False, "max_depth": 6, **settings},
            "lights": [{"kind": "directional", "spectrum": "cie:D65", "direction": [0, 0, 1],
                        "irradiance": 2.0}],
            "materials": [{"name": "floor", "specular": 0.0, **floor}, *extra_materials],
            "camera": {"position": [0, -3, 3], "look_at": [0, 0, 0], "resolution": [8, 8]},
            "objects": [{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1],
                         "material": "floor"}, *extra_objects],
        }
    )  # fmt: skip


def whitted_spectra(scene, o, d):
    """Whitted's radiance (n, Nλ) of rays ``o``, ``d``, float64 (W·sr⁻¹·m⁻²·nm⁻¹)."""
    scene = prepare(scene)
    channels = whitted.model_channels(scene, "spectral", scene.projection())
    eps = scene_epsilon(scene, scene.camera)
    return whitted.trace_paths(scene, np.atleast_2d(o), unit(np.atleast_2d(d)), channels, eps)


def test_whitted_shows_a_fluorescent_floor_directly_and_in_a_mirror_as_d_applied_to_e():
    mirror = {"name": "mirror", "kind": "mirror", "mirror": 1.0}
    wall = {"kind": "plane", "point": [1, 0, 0], "normal": [-1, 0, 0], "material": "mirror"}
    scene = whitted_scene({"fluorescence": "postit_yellow"}, [mirror], [wall])
    material = scene.materials[0]
    irradiance = scene.lights[0].spectrum.values  # W·m⁻²·nm⁻¹, head-on
    expected = material.fluorescence.apply(irradiance) / math.pi  # Lambert: D @ E / π
    # straight down onto (0.2, 0.1, 0), and via the mirror x = 1 onto the origin
    o = np.array([[0.2, 0.1, 2.0], [0.0, 0.0, 2.0]])
    d = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, -1.0]])
    got = whitted_spectra(scene, o, d)
    np.testing.assert_allclose(got[0], expected, rtol=1e-10)
    np.testing.assert_allclose(got[1], expected, rtol=1e-10)
    # the reradiated part is there: more than the diagonal returns at the yellow's emission
    plain = material.fluorescence.diagonal * irradiance / math.pi
    assert (got[0] - plain).max() > 0.1 * plain.max()


def equivalent_plain(scene):
    """``scene`` with its fluorescent floor replaced by the plain reflectance that returns
    the same light under its one directional light: (D @ E)/E per band."""
    material = scene.materials[0]
    e = scene.lights[0].spectrum.values
    kd = material.fluorescence.apply(e) / e
    plain = replace(
        material, fluorescence=None,
        diffuse=Spectrum(scene.grid, kd, Quantity.REFLECTANCE, "(D @ E)/E"),
    )  # fmt: skip
    return replace(scene, materials=(plain, *scene.materials[1:]))


@pytest.mark.parametrize("tolerance", [0.05, 0.0])
def test_whitted_through_dispersive_glass_shades_each_band_group_with_d_applied_to_e(tolerance):
    """Band groups that carry only part of the bands meet the floor: each takes, at its own
    bands, the local term made from every band of the light (D @ E), the same numbers as
    a plain floor that returns that light, whatever the groups."""
    glass = {"name": "flint", "kind": "dielectric", "ior": "N-SF11"}
    ball = {"kind": "sphere", "center": [0, 0, 1.0], "radius": 0.7, "material": "flint"}
    scene = whitted_scene({"fluorescence": "postit_pink"}, [glass], [ball],
                          split_tolerance=tolerance)  # fmt: skip
    rng = np.random.default_rng(3)
    o = np.tile([0.0, -1.0, 3.0], (200, 1))
    d = unit(np.array([0.0, 0.0, 1.0]) + rng.uniform(-0.6, 0.6, (200, 3)) - o)  # at the ball
    got = whitted_spectra(scene, o, d)
    want = whitted_spectra(equivalent_plain(scene), o, d)
    assert np.count_nonzero(got.max(axis=1) > 0) > 150
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12 * want.max())
    # not the diagonal alone: the pink's reradiated red is in the rays through the glass
    diagonal = replace(scene.materials[0], fluorescence=None)
    alone = whitted_spectra(replace(scene, materials=(diagonal, *scene.materials[1:])), o, d)
    assert got.sum() > 1.1 * alone.sum()


def test_whitted_renders_a_diagonal_matrix_as_the_plain_reflectance(tmp_path):
    wl = np.arange(380, 781, 10)
    reflectance = 0.2 + 0.6 * np.exp(-(((wl - 600) / 60) ** 2))
    matrix, plain = write_diagonal_matrix(tmp_path, wl, reflectance)
    mirror = {"name": "chrome", "kind": "mirror", "mirror": 0.9}
    ball = {"kind": "sphere", "center": [0.4, 0, 0.5], "radius": 0.5, "material": "chrome"}
    images = []
    for floor in ({"fluorescence": matrix}, {"diffuse": plain}):
        scene = whitted_scene(floor, [mirror], [ball], shadows=True)
        images.append(sp.render(scene, keep_spectra=True, progress=False))
    fluorescent, reference = images
    assert (fluorescent.object_id == 1).sum() > 4  # the mirror ball shows the floor
    for model in ("spectral", "rgb"):
        np.testing.assert_array_equal(fluorescent.images[model], reference.images[model])
    np.testing.assert_array_equal(fluorescent.spectra, reference.spectra)


# --- path: the closed emitting sphere -------------------------------------------------------

GRID = "400:700:100"  # 4 bands of 100 nm, as tests/test_path.py's furnaces
BANDS, STEP = 4, 100.0
EXCITATION = [0.5, 0.3, 0.0, 0.0]  # absorbed fraction at 400, 500, 600, 700 nm
EMISSION = [0.0, 0.2, 1.0, 0.6]  # the emission's shape
QUANTUM_YIELD, REFLECTANCE = 0.8, 0.3


def write_spectrum(path, values):
    rows = "".join(f"{w},{v}\n" for w, v in zip((400, 500, 600, 700), values, strict=True))
    path.write_text("wavelength_nm,value\n" + rows)
    return str(path)


def inside_camera(samples, seed=0):
    return {"position": [0.0, 0.0, 0.0], "look_at": [0.0, 0.0, -1.0], "fov": 60,
            "resolution": [8, 8], "samples": samples, "seed": seed}  # fmt: skip


def fluorescent_furnace(folder, samples, sampler="independent", seed=0):
    """Inside a closed sphere that emits Le = 1 W·sr⁻¹·m⁻²·nm⁻¹ inwards and whose wall
    has one fluorescent matrix D: L = Le + D L, so L = (I − D)⁻¹ Le."""
    fluorophore = {
        "excitation": write_spectrum(folder / "excitation.csv", EXCITATION),
        "emission": write_spectrum(folder / "emission.csv", EMISSION),
        "quantum_yield": QUANTUM_YIELD,
    }
    return sp.scene_from_dict(
        {
            "settings": {"shading": "physical", "integrator": "path", "grid": GRID,
                         "max_depth": 60, "sampler": sampler},
            "camera": inside_camera(samples, seed),
            "materials": [{"name": "glow", "diffuse": REFLECTANCE, "specular": 0.0,
                           "fluorescence": fluorophore, "emission": "constant:1",
                           "radiance": BANDS * STEP, "two_sided": True}],
            "objects": [{"kind": "sphere", "radius": 1.0, "material": "glow"}],
        },
        "furnace.toml",
    )  # fmt: skip


def furnace_solution(scene):
    """(I − D)⁻¹ Le, solved directly, and the wrong way round, (I − Dᵀ)⁻¹ Le."""
    d = scene.materials[0].fluorescence.matrix
    le = scene.materials[0].emission.values
    eye = np.eye(len(le))
    return np.linalg.solve(eye - d, le), np.linalg.solve(eye - d.T, le)


def furnace_radiance(scene):
    """Per-pixel spectral radiance (64, Nλ), W·sr⁻¹·m⁻²·nm⁻¹, by the numpy integrator."""
    result = sp.render(scene, ("spectral",), keep_spectra=True, progress=False)
    return result.spectra.reshape(-1, scene.grid.count).astype(np.float64)


@pytest.fixture
def numpy_backend(monkeypatch):
    monkeypatch.setenv("SPECTRAL_BACKEND", "numpy")


def test_the_closed_fluorescent_sphere_converges_to_i_minus_d_inverse_le(tmp_path, numpy_backend):
    scene = fluorescent_furnace(tmp_path, 64)
    d = scene.materials[0].fluorescence.matrix
    assert np.count_nonzero(np.tril(d, -1)) == 5  # 400 → 500, 600, 700; 500 → 600, 700
    expected, transposed = furnace_solution(scene)
    values = furnace_radiance(scene)
    mean = values.mean(axis=0)
    standard_error = values.std(axis=0, ddof=1) / math.sqrt(len(values))
    assert np.all(standard_error > 0)
    assert np.all(np.abs(mean - expected) < 4 * standard_error), (mean, expected)
    np.testing.assert_allclose(mean, expected, rtol=0.01)
    # the light moves to longer wavelengths: the 600 nm band gets more than Le/(1 − R)
    assert expected[2] > 1.2 / (1 - REFLECTANCE)
    # the matrix applied the wrong way round gives another answer, far outside the noise
    assert np.abs(mean - transposed).max() > 20 * standard_error.max()


def test_the_closed_fluorescent_sphere_converges_at_the_monte_carlo_rate(tmp_path, numpy_backend):
    expected, _ = furnace_solution(fluorescent_furnace(tmp_path, 1))
    errors = {}
    for samples in (4, 64):
        values = furnace_radiance(fluorescent_furnace(tmp_path, samples))
        errors[samples] = float(np.sqrt(np.mean((values - expected) ** 2)))
    assert errors[4] / errors[64] == pytest.approx(4.0, rel=0.35)  # √(64/4)


# --- path: which way the matrix goes ----------------------------------------------------------


def floor_lit_by_a_wall(floor, light="mono:450", shading_samples=8, more_lights=()):
    """A floor (y = 0) seen by the camera, lit only by the light a white wall (z = −1)
    sends it: a narrow spot of ``light`` aims at the wall and misses the floor, so every
    camera path that finds light on the floor's pixels has bounced off the floor (unless
    ``more_lights`` light it)."""
    return sp.scene_from_dict(
        {
            "settings": {"grid": "380:780:10", "shading": "physical", "integrator": "path",
                         "max_depth": 4},
            "lights": [{"kind": "spot", "spectrum": light, "position": [0, 1.5, 1.0],
                        "look_at": [0, 1.5, -1.0], "power": 30, "cone_angle": 20,
                        "falloff_start": 15}, *more_lights],
            "materials": [{"name": "floor", "specular": 0.0, **floor},
                          {"name": "white", "diffuse": 0.8, "specular": 0.0}],
            "camera": {"position": [0, 0.8, 1.5], "look_at": [0, 0, -0.5], "fov": 30,
                       "resolution": [12, 8], "samples": shading_samples, "seed": 2},
            "objects": [{"kind": "plane", "point": [0, 0, 0], "normal": [0, 1, 0],
                         "material": "floor"},
                        {"kind": "plane", "point": [0, 0, -1], "normal": [0, 0, 1],
                         "material": "white"}],
        }
    )  # fmt: skip


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_light_below_the_emission_band_reaches_the_camera_only_at_longer_wavelengths(
    monkeypatch, backend
):
    """The light-side check of the matrix's direction on camera paths: the floor receives
    only 450 nm light (from the wall), so it returns light at 450 nm and longer. With the
    throughput mapped the other way round the camera would see it at 450 nm and shorter."""
    monkeypatch.setenv("SPECTRAL_BACKEND", backend)
    scene = floor_lit_by_a_wall({"fluorescence": "postit_pink"})
    result = sp.render(scene, keep_spectra=True, progress=False)
    floor = result.object_id == 0
    assert floor.sum() > 40
    spectra = result.spectra[floor].astype(np.float64)
    wl = scene.grid.wavelengths
    assert spectra.sum() > 0
    assert not spectra[:, wl < 450].any()  # nothing at shorter wavelengths
    total = spectra.sum(axis=0)
    assert wl[np.argmax(np.where(wl > 450, total, 0.0))] == 610  # the pink's emission peak
    assert total[wl > 450].sum() > 0.1 * total[wl == 450].sum()
    # the floor's direct light is none: it is all bounced (the spot misses the floor)
    direct = replace(scene, settings=replace(scene.settings, max_depth=1))
    assert not sp.render(direct, keep_spectra=True, progress=False).spectra[floor].any()
    # the RGB model has no way to move the light: its floor is the blue line's colour
    # times the diagonal's, without the reradiated red the spectral model shows
    rgb = result.images["rgb"][floor].astype(np.float64).sum(axis=0)
    spectral = result.images["spectral"][floor].astype(np.float64).sum(axis=0)
    assert rgb[2] > 5 * rgb[0] and spectral[0] > 1.5 * rgb[0]


def traced(scene, models=("spectral", "rgb")):
    """The numpy integrator's and the compiled kernel's radiance (n, C), float64, of every
    camera sample of ``scene``."""
    from spectral.renderer.path import path_setup, trace_samples_numpy
    from spectral.renderer.path_compiled import trace_samples_compiled
    from spectral.scene.camera import pass_sample_ids

    camera = scene.camera
    setup = path_setup(scene, models, None, False, camera, "compiled")
    pixels = camera.resolution[0] * camera.resolution[1]
    o, d = camera.sample_rays(0, pixels)
    sample = pass_sample_ids(np.arange(pixels), 0, camera.samples).ravel()
    return trace_samples_numpy(setup, o, d, sample)[1], trace_samples_compiled(setup, o, d, sample)[
        1
    ]


def test_path_renders_a_diagonal_matrix_as_the_plain_reflectance(tmp_path):
    wl = np.arange(380, 781, 10)
    reflectance = 0.2 + 0.6 * np.exp(-(((wl - 600) / 60) ** 2))
    matrix, plain = write_diagonal_matrix(tmp_path, wl, reflectance)
    lights = [{"kind": "point", "spectrum": "cie:A", "position": [0.5, 1, 0.5], "power": 5},
              {"kind": "ambient", "spectrum": "cie:D65", "radiance": 0.1}]  # fmt: skip
    results = [traced(floor_lit_by_a_wall(floor, "cie:D65", 2, lights))
               for floor in ({"fluorescence": matrix}, {"diffuse": plain})]  # fmt: skip
    (numpy_f, compiled_f), (numpy_p, compiled_p) = results
    assert np.count_nonzero(numpy_p) > 0.5 * numpy_p.size
    scale = numpy_p.max()
    np.testing.assert_allclose(numpy_f, numpy_p, rtol=1e-12, atol=1e-12 * scale)
    np.testing.assert_allclose(compiled_f, compiled_p, rtol=1e-12, atol=1e-12 * scale)


def test_the_kernel_follows_the_numpy_integrator_through_nested_fluorescent_bounces():
    """Two fluorescent walls facing each other and a fluorophore ball, an area light and a
    point light, every model (the reduced RGB matrices mix channels at each bounce): paths
    bounce between the matrices many times."""
    scene = sp.scene_from_dict(
        {
            "settings": {"grid": "300:780:20", "shading": "physical", "integrator": "path",
                         "max_depth": 9, "extrapolate": "hold"},
            "lights": [{"kind": "point", "spectrum": "led:365", "position": [0, 1.5, 0.5],
                        "power": 20},
                       {"kind": "ambient", "spectrum": "cie:D65", "radiance": 0.05}],
            "materials": [
                {"name": "pink", "fluorescence": "postit_pink", "specular": 0.03},
                {"name": "yellow", "fluorescence": "postit_yellow", "specular": 0.0,
                 "keep_noise": True},
                {"name": "brightener", "diffuse": 0.6, "specular": 0.1, "exponent": 12,
                 "fluorescence": {"excitation": "0.3*led:350:30", "emission": "led:440:40",
                                  "quantum_yield": 0.8}},
                {"name": "lamp", "diffuse": 0.0, "specular": 0.0, "emission": "cie:F11",
                 "radiance": 4},
            ],
            "camera": {"position": [0, 0.5, 3], "look_at": [0, 0.3, 0], "fov": 50,
                       "resolution": [12, 10], "samples": 2, "seed": 7},
            "objects": [
                {"kind": "plane", "point": [-1, 0, 0], "normal": [1, 0, 0], "material": "pink"},
                {"kind": "plane", "point": [1, 0, 0], "normal": [-1, 0, 0], "material": "yellow"},
                {"kind": "plane", "point": [0, -0.5, 0], "normal": [0, 1, 0],
                 "material": "brightener"},
                {"kind": "sphere", "center": [0.2, 0.1, 0], "radius": 0.35, "material": "pink"},
                {"kind": "rectangle", "center": [0, 2, 0], "normal": [0, -1, 0], "up": [0, 0, 1],
                 "size": [0.8, 0.8], "material": "lamp"},
            ],
        }
    )  # fmt: skip
    numpy_result, compiled_result = traced(
        scene, ("spectral", "rgb", "rgb-d65", "rgb-reduced", "prefiltered")
    )
    assert np.count_nonzero(numpy_result) > 0.5 * numpy_result.size
    scale = np.abs(numpy_result).max(axis=1, keepdims=True)
    worst = float((np.abs(compiled_result - numpy_result) / np.maximum(scale, 1e-300)).max())
    assert worst < 1e-9
