"""Fluorescence in the whitted and path integrators.

Whitted: a fluorescent surface's local term is its matrix applied to the light (D @ E),
seen directly, in a mirror and through dispersive glass whose band groups each carry only
part of the bands. Path: the camera path's throughput goes through the matrix transposed
(β_in = β_out @ D): the closed emitting sphere's radiance is (I − D)⁻¹ Le at the 1/√N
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
