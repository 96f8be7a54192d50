"""One Phong equation for both models: hand-computed cases, fast == reference, white-light
agreement, model differences, linearity and energy conservation of the physical flavour,
whose ambient term is the albedo kd + ks."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from conftest import random_unit_vectors

import spectral as sp
from spectral import (
    DEFAULT_GRID,
    SpectralError,
    SurfacePoints,
    WavelengthGrid,
    delta_e,
    geometric_factors,
    rgb_tables,
    scene_from_dict,
    shade,
    shade_spectra,
    spectral_tables,
)
from spectral.rgbmodel import prepare
from spectral.spectra.library import colorchecker_names

ONE_NM = WavelengthGrid(400, 700, 1)
GRIDS = pytest.mark.parametrize("grid", ["400:700:5", "400:700:1"], ids=["5nm", "1nm"])


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def points(normals, positions=None, material=None, view=None):
    normals = np.atleast_2d(np.asarray(normals, dtype=float))
    n = len(normals)
    positions = np.zeros((n, 3)) if positions is None else np.atleast_2d(positions)
    material = np.zeros(n, dtype=np.intp) if material is None else np.asarray(material)
    return SurfacePoints(positions.astype(float), normals, material.astype(np.intp), view)


# --- hand-computed classic Phong -----------------------------------------------------------


def test_classic_rgb_directional_by_hand():
    kd, ks, ka, p = (
        np.array([0.6, 0.3, 0.1]),
        np.array([0.2, 0.2, 0.2]),
        np.array([0.1, 0.2, 0.3]),
        10,
    )
    light_rgb, ambient_rgb = np.array([1.0, 0.9, 0.8]), np.array([0.2, 0.2, 0.25])
    scene = scene_from_dict(
        {
            "lights": [
                {"kind": "directional", "spectrum": list(light_rgb), "direction": [1, 1, 2]},
                {"kind": "ambient", "spectrum": list(ambient_rgb), "intensity": 0.5},
            ],
            "materials": [
                {
                    "name": "m",
                    "diffuse": list(kd),
                    "specular": list(ks),
                    "ambient": list(ka),
                    "exponent": p,
                }
            ],
        }
    )
    normals = np.array([unit([0.2, 0.3, 1.0]), unit([0.4, 0.4, 0.8]), unit([-1, 0, 0.1])])
    got = shade(points(normals), scene, "rgb")
    to_l, e = unit([1, 1, 2]), np.array([0.0, 0.0, 1.0])
    for i, n in enumerate(normals):
        n_l = n @ to_l
        r = 2 * n_l * n - to_l
        spec = max(0.0, e @ r) ** p if n_l > 0 else 0.0
        expected = ka * 0.5 * ambient_rgb + light_rgb * (kd * max(0.0, n_l) + ks * spec)
        np.testing.assert_allclose(got[i], expected, rtol=1e-12, err_msg=f"normal {i}")
    # the third normal faces away from the light: ambient only
    np.testing.assert_allclose(got[2], ka * 0.5 * ambient_rgb, rtol=1e-12)
    # normal halfway between to_l and e: the mirror direction is e, the lobe is at its peak
    half = unit(to_l + e)
    peak = shade(points([half]), scene, "rgb")[0]
    expected = ka * 0.5 * ambient_rgb + light_rgb * (kd * (half @ to_l) + ks * 1.0)
    np.testing.assert_allclose(peak, expected, rtol=1e-12)


def test_classic_rgb_point_light_attenuation_by_hand():
    a, b, c = 1.0, 0.5, 0.25
    scene = scene_from_dict(
        {
            "lights": [
                {
                    "kind": "point",
                    "spectrum": [1, 1, 1],
                    "position": [3, 0, 4],
                    "intensity": 2.0,
                    "attenuation": [a, b, c],
                }
            ],
            "materials": [
                {
                    "name": "m",
                    "diffuse": [0.5, 0.4, 0.3],
                    "specular": [0.1, 0.1, 0.1],
                    "exponent": 5,
                }
            ],
        }
    )
    n = np.array([0.0, 0.0, 1.0])
    got = shade(points([n], positions=[[0, 0, 0]]), scene, "rgb")[0]
    r_dist = 5.0
    to_l = np.array([3.0, 0.0, 4.0]) / r_dist
    att = 1.0 / (a + b * r_dist + c * r_dist**2)  # 1 / (1 + 2.5 + 6.25)
    assert att == pytest.approx(1 / 9.75)
    refl = 2 * (n @ to_l) * n - to_l
    e_r = max(0.0, refl[2])
    expected = 2.0 * att * (np.array([0.5, 0.4, 0.3]) * (n @ to_l) + 0.1 * e_r**5)
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    # moved twice as far along the same line: attenuation follows 1/(a + b r + c r²)
    far = shade(points([n], positions=[[-3, 0, -4]]), scene, "rgb")[0]
    att_far = 1.0 / (a + b * 10 + c * 100)
    np.testing.assert_allclose(far, expected * att_far / att, rtol=1e-12)


@pytest.mark.parametrize("p", [3, 4])
def test_specular_lobe_is_clamped_where_the_viewer_is_past_the_mirror_direction(p):
    """e·r < 0 with the light in front (n·l > 0): the lobe is max(0, e·r)^p = 0, for odd and
    even exponents alike; a viewer on the mirror direction sees the full lobe; a light
    behind the surface gives neither term."""
    scene = scene_from_dict(
        {
            "lights": [
                {"kind": "directional", "spectrum": [1, 1, 1], "direction": [1, 0, 1]},
                # behind the surface (n·l < 0): no diffuse and no highlight, even where
                # e·r = 2(n·l)(n·e) − l·e with n·l clamped to 0 would be positive
                {"kind": "directional", "spectrum": [1, 1, 1], "direction": [1, 0, -1]},
            ],
            "materials": [
                {
                    "name": "m",
                    "diffuse": [0.5, 0.4, 0.3],
                    "specular": [0.2, 0.2, 0.2],
                    "exponent": p,
                }
            ],
        }
    )
    n = np.array([0.0, 0.0, 1.0])
    to_l = unit([1, 0, 1])
    r = 2 * (n @ to_l) * n - to_l  # (−1/√2, 0, 1/√2)
    views = np.array([unit([1, 0, 0.2]), to_l, r, unit([-1, 0, 3])])
    e_dot_r = views @ r
    assert e_dot_r[0] < 0 and e_dot_r[1] == pytest.approx(0, abs=1e-15)
    assert e_dot_r[2] == pytest.approx(1, rel=1e-15)
    pts = points([n] * 4, view=views)
    factors = geometric_factors(pts, scene)
    expected_lobe = np.array([0.0, 0.0, 1.0, e_dot_r[3] ** p])
    np.testing.assert_allclose(factors.specular[0], expected_lobe, rtol=1e-12, atol=1e-30)
    np.testing.assert_allclose(factors.diffuse[0], 1 / np.sqrt(2), rtol=1e-12)
    assert -(views[2] @ unit([1, 0, -1])) == pytest.approx(1)
    np.testing.assert_array_equal(factors.diffuse[1], 0.0)
    np.testing.assert_array_equal(factors.specular[1], 0.0)
    got = shade(pts, scene, "rgb")
    kd, ks = np.array([0.5, 0.4, 0.3]), 0.2
    expected = kd[None, :] / np.sqrt(2) + ks * expected_lobe[:, None]
    np.testing.assert_allclose(got, expected, rtol=1e-12)


def test_default_attenuation_is_none_in_classic():
    scene = scene_from_dict(
        {
            "lights": [{"kind": "point", "spectrum": [1, 1, 1], "position": [0, 0, 100]}],
            "materials": [{"name": "m", "diffuse": [0.5, 0.5, 0.5], "specular": 0}],
        }
    )
    assert scene.lights[0].attenuation == (1.0, 0.0, 0.0)
    np.testing.assert_allclose(shade(points([[0, 0, 1]]), scene, "rgb")[0], 0.5, rtol=1e-12)


def test_classic_spectral_single_wavelength_by_hand():
    """With flat reflectances the spectral result is the light's colour times the factor."""
    scene = scene_from_dict(
        {
            "lights": [{"kind": "directional", "spectrum": "cie:A", "direction": [0, 1, 1]}],
            "materials": [{"name": "m", "diffuse": 0.5, "specular": 0.25, "exponent": 3}],
        }
    )
    n = unit([0, 0.2, 1])
    to_l = unit([0, 1, 1])
    e = np.array([0, 0, 1.0])
    r = 2 * (n @ to_l) * n - to_l
    factor = 0.5 * (n @ to_l) + 0.25 * max(0, e @ r) ** 3
    spectra = shade_spectra(points([n]), scene)[0]
    np.testing.assert_allclose(spectra, factor * scene.lights[0].spectrum.values, rtol=1e-12)
    # the light is scaled to luminance Y = 1: a white diffuser lit head-on has Y = 1
    y = scene.projection("xyz")(scene.lights[0].spectrum)[1]
    assert y == pytest.approx(1.0, rel=1e-12)


def test_physical_point_light_by_hand():
    power = 100.0
    scene = scene_from_dict(
        {
            "settings": {"shading": "physical"},
            "lights": [
                {"kind": "point", "spectrum": "constant:1", "position": [0, 0, 2], "power": power}
            ],
            "materials": [{"name": "m", "diffuse": 0.5, "specular": 0.3, "exponent": 10}],
        }
    )
    n = np.array([0.0, 0.0, 1.0])
    spectra = shade_spectra(points([n]), scene)[0]
    intensity = power / (4 * np.pi) / (DEFAULT_GRID.count * DEFAULT_GRID.step)  # W/sr/nm
    irradiance = intensity / 2.0**2  # head-on at 2 m
    # viewer along the normal = mirror direction: lobe at its peak (p+2)/(2π)
    expected = irradiance * (0.5 / np.pi + 0.3 * (10 + 2) / (2 * np.pi))
    np.testing.assert_allclose(spectra, expected, rtol=1e-12)


def test_physical_directional_irradiance_and_ambient_radiance():
    scene = scene_from_dict(
        {
            "settings": {"shading": "physical"},
            "lights": [
                {
                    "kind": "directional",
                    "spectrum": "constant:1",
                    "direction": [0, 0, 1],
                    "irradiance": 610.0,
                },
                {"kind": "ambient", "spectrum": "constant:1", "radiance": 30.5},
            ],
            "materials": [{"name": "m", "diffuse": 0.4, "specular": 0.0, "ambient": 0.2}],
        }
    )
    spectra = shade_spectra(points([[0, 0, 1.0]]), scene)[0]
    e_per_nm, l_per_nm = 610.0 / 305.0, 30.5 / 305.0
    np.testing.assert_allclose(spectra, 0.4 / np.pi * e_per_nm + 0.2 * l_per_nm, rtol=1e-12)


# --- fast path == reference path ---------------------------------------------------------


def rich_scene(grid: str, shading: str = "classic"):
    amount = "intensity" if shading == "classic" else None
    lights = [
        {"kind": "directional", "spectrum": "cie:D65", "direction": [1, 1, 2]},
        {
            "kind": "point",
            "spectrum": "cie:A",
            "position": [2, -1, 3],
            "attenuation": [1, 0.1, 0.05],
        },
        {"kind": "directional", "spectrum": "cie:F11", "direction": [-1, 0.5, 1]},
        {"kind": "ambient", "spectrum": "cie:F2"},
    ]
    if shading == "physical":
        lights[0]["irradiance"] = 5.0
        lights[1]["power"] = 40.0
        lights[1]["attenuation"] = [0, 0, 1]
        lights[2]["irradiance"] = 2.0
        lights[3]["radiance"] = 0.3
    else:
        lights[0][amount] = 0.8
        lights[3][amount] = 0.1
    return scene_from_dict(
        {
            "settings": {"grid": grid, "shading": shading},
            "lights": lights,
            "materials": [
                {"name": "red", "diffuse": "colorchecker:red", "specular": 0.2, "exponent": 20},
                {"name": "gold", "diffuse": "gold", "specular": "metal", "exponent": 50},
                {"name": "rgb", "diffuse": [0.2, 0.5, 0.7], "specular": 0.1, "exponent": 5},
                {
                    "name": "cyan",
                    "diffuse": "colorchecker:cyan",
                    "specular": "constant:0.3",
                    "ambient": 0.05,
                    "exponent": 80,
                },
            ],
        }
    )


@GRIDS
@pytest.mark.parametrize("shading", ["classic", "physical"])
def test_fast_path_equals_reference_path(grid, shading):
    scene = rich_scene(grid, shading)
    rng = np.random.default_rng(7)
    n = 5000
    pts = SurfacePoints(
        rng.uniform(-1, 1, size=(n, 3)),
        random_unit_vectors(rng, n),
        rng.integers(0, 4, size=n),
    )
    fast = shade(pts, scene, "spectral", "fast")
    reference = shade(pts, scene, "spectral", "reference")
    assert np.abs(fast).max() > 0
    np.testing.assert_allclose(fast, reference, rtol=1e-10, atol=1e-13 * np.abs(reference).max())
    # the reference path is the projection of the full per-wavelength result
    spectra = shade_spectra(pts, scene)
    np.testing.assert_allclose(
        reference, scene.projection()(spectra), rtol=1e-10, atol=1e-13 * np.abs(reference).max()
    )
    # and a per-viewer view (a camera at a finite distance) too
    view = random_unit_vectors(rng, n)
    pts_view = SurfacePoints(pts.position, pts.normal, pts.material, view)
    np.testing.assert_allclose(
        shade(pts_view, scene, "spectral", "fast"),
        shade(pts_view, scene, "spectral", "reference"),
        rtol=1e-10,
        atol=1e-13 * np.abs(reference).max(),
    )


def test_reference_path_crosses_chunk_boundaries():
    from spectral.renderer import phong as shading

    scene = rich_scene("400:700:5")
    rng = np.random.default_rng(3)
    n = shading.CHUNK * 2 + 17
    pts = SurfacePoints(np.zeros((n, 3)), random_unit_vectors(rng, n), rng.integers(0, 4, n))
    fast, ref = shade(pts, scene), shade(pts, scene, path="reference")
    np.testing.assert_allclose(fast, ref, rtol=1e-10, atol=1e-14)


# --- the two models -----------------------------------------------------------------------


def colorchecker_scene(illuminant: str, grid="400:700:5", space="srgb-linear", specular=0.0):
    materials = [
        {"name": n, "diffuse": f"colorchecker:{i + 1}", "specular": specular, "exponent": 15}
        for i, n in enumerate(colorchecker_names())
    ]
    return scene_from_dict(
        {
            "settings": {"grid": grid, "space": space},
            "lights": [
                {"kind": "directional", "spectrum": illuminant, "direction": [1, 1, 2]},
                {"kind": "ambient", "spectrum": illuminant, "intensity": 0.2},
            ],
            "materials": materials,
        }
    )


def patches(k=50, seed=0):
    rng = np.random.default_rng(seed)
    normals = random_unit_vectors(rng, 24 * k)
    normals[:, 2] = np.abs(normals[:, 2])
    return SurfacePoints(np.zeros((24 * k, 3)), normals, np.repeat(np.arange(24), k))


@GRIDS
@pytest.mark.parametrize("space", ["srgb-linear", "ACEScg", "ITU-R BT.2020"])
def test_white_light_gives_the_same_colour_in_both_models(grid, space, tmp_path):
    """A light whose spectrum is the space's white (D65 for sRGB; for ACEScg a D-series
    daylight at the ACES white point, written to a CSV) on diffuse + neutral-specular
    surfaces: both models agree exactly, for every ColorChecker patch."""
    from spectral.colorimetry.spaces import colour_space, white_spectrum

    white = white_spectrum(colour_space(space), WavelengthGrid.parse(grid))
    csv = tmp_path / "white.csv"
    rows = "\n".join(
        f"{w!r},{v!r}" for w, v in zip(white.grid.wavelengths, white.values, strict=True)
    )
    csv.write_text("wavelength_nm,relative\n" + rows + "\n")
    name = "cie:D65" if space == "srgb-linear" else str(csv)
    scene = colorchecker_scene(name, grid, space, specular=0.1)
    pts = patches(20)
    spectral = shade(pts, scene, "spectral")
    rgb = shade(pts, scene, "rgb")
    assert spectral.max() > 0.1
    np.testing.assert_allclose(spectral, rgb, rtol=1e-10, atol=1e-14)


def test_models_differ_under_a_and_f11_for_saturated_patches():
    names = colorchecker_names()
    saturated = [12, 13, 14, 15, 16, 17]  # blue, green, red, yellow, magenta, cyan
    neutral = [18, 19, 20, 21, 22, 23]
    pts = SurfacePoints(np.zeros((24, 3)), np.tile([0.0, 0.0, 1.0], (24, 1)), np.arange(24))
    for illuminant in ("cie:D65", "cie:A", "cie:F11"):
        scene = colorchecker_scene(illuminant)
        de = delta_e(shade(pts, scene, "spectral"), shade(pts, scene, "rgb"))
        # The figures, in the message of a failure (not printed into the test run).
        line = f"{illuminant:8} ΔE00 spectral vs RGB: mean {de.mean():.2f}, saturated " + ", ".join(
            f"{names[k]} {de[k]:.2f}" for k in saturated
        )
        if illuminant == "cie:D65":
            assert de.max() < 1e-6, line
            continue
        assert de[saturated].min() > 2.0, line
        assert de[saturated].mean() > 4.0, line
        assert de[neutral].max() < 0.5, line  # near-flat reflectances barely differ


def test_user_rgb_material_is_upsampled_consistently():
    scene = scene_from_dict(
        {
            "lights": [{"kind": "directional", "spectrum": "cie:D65", "direction": [0, 0, 1]}],
            "materials": [{"name": "m", "diffuse": [0.7, 0.3, 0.2], "specular": 0}],
        }
    )
    assert scene.materials[0].diffuse_rgb is not None
    pts = points([[0, 0, 1.0]])
    rgb = shade(pts, scene, "rgb")[0]
    light = rgb_tables(scene, scene.projection()).diffuse[0, 0] / np.array([0.7, 0.3, 0.2])
    np.testing.assert_allclose(rgb, np.array([0.7, 0.3, 0.2]) * light, rtol=1e-12)
    np.testing.assert_allclose(shade(pts, scene, "spectral")[0], rgb, atol=2e-3)


def test_metal_specular_follows_the_surface_colour():
    scene = rich_scene("400:700:5")
    gold = scene.materials[1]
    assert gold.metal
    np.testing.assert_array_equal(gold.specular.values, gold.diffuse.values)
    tables = spectral_tables(scene)
    np.testing.assert_allclose(tables.specular[1], tables.diffuse[1])
    # plastic: the specular is neutral
    np.testing.assert_allclose(
        tables.specular[0],
        0.2 * np.array([li.spectrum.values for li in scene.lights if li.kind != "ambient"]),
    )
    physical = rich_scene("400:700:5", "physical")
    assert np.all(physical.materials[1].diffuse.values == 0)  # a metal has no body term


def test_metal_given_as_rgb_keeps_that_rgb_as_its_specular():
    """A metal's ks is its kd: with kd given as RGB the RGB model uses that very RGB for ks,
    not the colour of its upsampled reflectance (which differs by the round trip)."""
    kd = [0.9, 0.6, 0.2]
    scene = scene_from_dict(
        {
            "lights": [{"kind": "directional", "spectrum": "cie:D65", "direction": [0, 0, 1]}],
            "materials": [{"name": "brass", "diffuse": kd, "specular": "metal", "exponent": 30}],
        }
    )
    brass = scene.materials[0]
    assert brass.metal
    np.testing.assert_array_equal(brass.specular_rgb, kd)
    tables = rgb_tables(scene, scene.projection())
    light = scene.projection()(scene.lights[0].spectrum)
    np.testing.assert_array_equal(tables.specular[0, 0], np.array(kd) * light)
    np.testing.assert_array_equal(tables.diffuse[0, 0], np.array(kd) * light)


# --- linearity ----------------------------------------------------------------------------


@pytest.mark.parametrize("model", ["spectral", "rgb"])
def test_linearity_in_light_intensity(model):
    def scene(i1, i2, which=(0, 1)):
        lights = [
            {"kind": "directional", "spectrum": "cie:A", "direction": [1, 0, 1], "intensity": i1},
            {
                "kind": "point",
                "spectrum": "cie:F11",
                "position": [0, 2, 2],
                "intensity": i2,
                "attenuation": [1, 0.2, 0.1],
            },
        ]
        return scene_from_dict(
            {
                "lights": [lights[k] for k in which],
                "materials": [{"name": "m", "diffuse": "colorchecker:7", "specular": 0.3}],
            }
        )

    rng = np.random.default_rng(11)
    pts = SurfacePoints(
        rng.normal(size=(500, 3)), random_unit_vectors(rng, 500), np.zeros(500, dtype=np.intp)
    )
    one = shade(pts, scene(1.0, 1.0), model)
    two = shade(pts, scene(2.0, 2.0), model)
    np.testing.assert_allclose(two, 2 * one, rtol=1e-12, atol=1e-15)
    first = shade(pts, scene(1.0, 1.0, (0,)), model)
    second = shade(pts, scene(1.0, 1.0, (1,)), model)
    assert np.abs(first).max() > 0 and np.abs(second).max() > 0
    np.testing.assert_allclose(one, first + second, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(
        shade(pts, scene(3.0, 0.5), model), 3 * first + 0.5 * second, rtol=1e-12, atol=1e-15
    )


# --- physical flavour: energy is never created ----------------------------------------------


@functools.cache
def gauss_legendre(nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """numpy's Gauss–Legendre nodes and weights on [-1, 1], made once per node count:
    leggauss solves a nodes × nodes eigenproblem, which cost more than the albedo itself."""
    x, w = np.polynomial.legendre.leggauss(nodes)
    x.flags.writeable = w.flags.writeable = False  # shared between calls
    return x, w


def hemisphere_albedo(scene, theta_i, exponent_nodes=400, azimuths=720):
    """∫ (kd D + ks S)(e) cos θe dω / cos θi over the upper hemisphere, from the code's own
    geometric factors, by Gauss–Legendre in cos α about the mirror direction (the lobe is
    narrow there) times a uniform azimuth rule."""
    normal = np.array([0.0, 0.0, 1.0])
    to_light = np.array([np.sin(theta_i), 0.0, np.cos(theta_i)])
    mirror = 2 * (normal @ to_light) * normal - to_light
    u = unit(np.cross(mirror, [0.0, 1.0, 0.0]) if abs(mirror[1]) < 0.9 else [1.0, 0, 0])
    v = np.cross(mirror, u)
    x, w = gauss_legendre(exponent_nodes)
    # cos α over [-1, 1] in two halves, the upper half where the lobe lives
    mu = np.concatenate([(x + 1) / 2, (x - 1) / 2])
    wmu = np.concatenate([w / 2, w / 2])
    beta = (np.arange(azimuths) + 0.5) * 2 * np.pi / azimuths
    sin_a = np.sqrt(1 - mu**2)
    e = (
        mu[:, None, None] * mirror
        + (sin_a[:, None] * np.cos(beta))[..., None] * u
        + (sin_a[:, None] * np.sin(beta))[..., None] * v
    ).reshape(-1, 3)
    weights = (wmu[:, None] * np.full(azimuths, 2 * np.pi / azimuths)).ravel()
    cos_e = e @ normal
    upper = cos_e > 0
    light = scene_from_dict(
        scene
        | {
            "lights": [
                {
                    "kind": "directional",
                    "spectrum": "constant:1",
                    "direction": list(to_light),
                    "irradiance": 1.0,
                }
            ]
        }
    )
    pts = SurfacePoints(
        np.zeros((upper.sum(), 3)),
        np.tile(normal, (upper.sum(), 1)),
        np.zeros(upper.sum(), dtype=np.intp),
        e[upper],
    )
    f = geometric_factors(pts, light)
    m = light.materials[0]
    kd, ks = m.diffuse.values[0], m.specular.values[0]
    radiance = kd * f.diffuse[0] + ks * f.specular[0]
    return float(np.sum(radiance * cos_e[upper] * weights[upper]) / np.cos(theta_i))


@pytest.mark.parametrize("exponent", [1, 5, 20, 100, 500])
def test_normalised_phong_lobe_albedo(exponent):
    base = {
        "settings": {"shading": "physical"},
        "materials": [{"name": "m", "diffuse": 0.0, "specular": 1.0, "exponent": exponent}],
    }
    normal = hemisphere_albedo(base, 0.0)
    assert normal == pytest.approx(1.0, abs=1e-6)  # at normal incidence the lobe's albedo is ks
    for degrees in (10, 30, 45, 60, 75, 85):
        albedo = hemisphere_albedo(base, np.radians(degrees))
        assert 0 < albedo <= 1.0 + 1e-6, (exponent, degrees, albedo)


@pytest.mark.parametrize(("kd", "ks", "p"), [(0.8, 0.2, 20), (0.5, 0.5, 5), (0.0, 1.0, 200)])
def test_physical_material_albedo_at_most_one(kd, ks, p):
    base = {
        "settings": {"shading": "physical"},
        "materials": [{"name": "m", "diffuse": kd, "specular": ks, "exponent": p}],
    }
    albedos = [hemisphere_albedo(base, np.radians(t)) for t in (0, 20, 40, 60, 80)]
    assert albedos[0] == pytest.approx(kd + ks, abs=1e-6)
    assert max(albedos) <= 1.0 + 1e-6


def test_lambert_albedo_is_kd():
    base = {
        "settings": {"shading": "physical"},
        "materials": [{"name": "m", "diffuse": 0.7, "specular": 0.0}],
    }
    for t in (0, 30, 60, 80):
        assert hemisphere_albedo(base, np.radians(t)) == pytest.approx(0.7, abs=2e-4)


# --- API edges ----------------------------------------------------------------------------


def test_visibility_masks_lights():
    scene = rich_scene("400:700:5")
    pts = patches(2)
    pts = SurfacePoints(pts.position, pts.normal, pts.material % 4)
    hidden = np.zeros((3, len(pts)), dtype=bool)
    f = geometric_factors(pts, scene, visibility=hidden)
    assert np.all(f.diffuse == 0) and np.all(f.specular == 0)
    ambient_only = shade(pts, scene, factors=f)
    assert np.all(ambient_only >= 0) and ambient_only.max() > 0


def test_shade_errors():
    scene = rich_scene("400:700:5")
    pts = points([[0, 0, 1.0]])
    with pytest.raises(SpectralError, match="unknown model"):
        shade(pts, scene, "cmyk")
    with pytest.raises(SpectralError, match="unknown path"):
        shade(pts, scene, "spectral", "slow")
    other = rich_scene("400:700:1").projection()
    with pytest.raises(SpectralError, match="differs"):
        shade(pts, scene, projection=other)
    empty = scene_from_dict({"lights": []})
    with pytest.raises(SpectralError, match="no materials"):
        shade(pts, empty)


@pytest.mark.parametrize("rgb", [[1, 0, 0], [0.2, 0.5, 0.9], [3, 2, 1]])
def test_rgb_light_has_the_same_brightness_in_both_models(rgb):
    """Regression: an [r, g, b] light was scaled to Y = intensity in the spectral model but
    used as rgb × intensity in the RGB model (a pure red light came out 4.7 × too bright)."""
    scene = scene_from_dict(
        {
            "lights": [
                {"kind": "directional", "spectrum": rgb, "direction": [0, 0, 1], "intensity": 1.5}
            ],
            "materials": [{"name": "m", "diffuse": 0.5, "specular": 0.0}],
        }
    )
    pts = points([[0, 0, 1.0]])
    expected = 0.5 * 1.5 * np.array(rgb, dtype=float)
    np.testing.assert_allclose(shade(pts, scene, "rgb")[0], expected, rtol=1e-12)
    np.testing.assert_allclose(shade(pts, scene, "spectral")[0], expected, rtol=5e-3, atol=1e-4)


@pytest.mark.parametrize("path", ["fast", "reference"])
@pytest.mark.parametrize(
    "lights", [[], [{"kind": "ambient", "intensity": 0.2}]], ids=["no lights", "ambient only"]
)
def test_scene_without_direct_lights(lights, path):
    """Regression: the spectral tables were reshaped to (M, 0, -1), which numpy refuses, so a
    scene lit only by an ambient light (or by none) crashed the spectral model."""
    scene = scene_from_dict({"lights": lights, "materials": [{"name": "m", "diffuse": 0.5}]})
    pts = points([[0, 0, 1.0], [0, 1.0, 0]])
    assert spectral_tables(scene).diffuse.shape == (1, 0, scene.grid.count)
    spectral = shade(pts, scene, "spectral", path)
    rgb = shade(pts, scene, "rgb", path)
    expected = 0.5 * 0.2 if lights else 0.0
    assert spectral.shape == rgb.shape == (2, 3)
    np.testing.assert_allclose(spectral, rgb, atol=1e-3)
    np.testing.assert_allclose(spectral, expected, atol=1e-3)


@pytest.mark.parametrize("shading", ["classic", "physical"])
def test_point_light_at_the_sample_contributes_nothing(shading):
    """Regression: in the physical flavour (attenuation 1/r²) a point light exactly at a
    sample gave 1/0 · 0 = NaN there, which then failed the whole EXR write."""
    scene = scene_from_dict(
        {
            "settings": {"shading": shading},
            "lights": [{"kind": "point", "spectrum": "constant:1", "position": [0, 0, 0]}],
            "materials": [{"name": "m", "diffuse": 0.5, "specular": 0.2}],
        }
    )
    pts = points([[0, 0, 1.0], [0, 0, 1.0]], positions=[[0, 0, 0], [0, 0, -1.0]])
    with np.errstate(all="raise"):
        f = geometric_factors(pts, scene)
    assert np.all(np.isfinite(f.diffuse)) and np.all(np.isfinite(f.specular))
    assert f.diffuse[0, 0] == 0 and f.specular[0, 0] == 0
    assert f.diffuse[0, 1] > 0  # one unit below the light, facing it: lit as usual
    for model in ("spectral", "rgb"):
        assert np.all(np.isfinite(shade(pts, scene, model)))


@pytest.mark.parametrize("rgb", [[1, 1, 1], [0.2, 0.5, 0.9], [1.0, 0.8, 0.3]])
def test_rgb_light_has_its_colour_in_the_spectral_model(rgb):
    """Regression: an [r, g, b] light's spectrum was the space's white times a reflectance
    of colour rgb, whose projection is rgb ⊙ P(W)/Y(W), not rgb: on 400–700 nm the truncated
    D65 projects to (0.997, 1.001, 0.998), so a white light lit a white surface ΔE 0.33 off
    the RGB model, which uses the given RGB."""
    scene = scene_from_dict(
        {
            "settings": {"background": [0.1, 0.3, 0.6]},
            "lights": [{"kind": "directional", "spectrum": rgb, "direction": [0, 0, 1]}],
            "materials": [{"name": "m", "diffuse": 1.0, "specular": 0.0}],
        }
    )
    pts = points([[0, 0, 1.0]])
    spectral, rgb_model = shade(pts, scene, "spectral"), shade(pts, scene, "rgb")
    np.testing.assert_allclose(rgb_model[0], rgb, rtol=1e-12)
    assert delta_e(spectral, rgb_model)[0] < 0.05
    np.testing.assert_allclose(spectral[0], rgb, atol=1.5e-3)
    background = scene.projection()(prepare(scene).background)  # made at set-up
    np.testing.assert_allclose(background, [0.1, 0.3, 0.6], atol=1e-3)


def test_one_table_type_for_every_column_group():
    """channel_tables gives every group the same fields: the spectral model per band, the
    RGB models in 3 channels, the projected fast path's Phong products through the exit;
    join_tables and take_channels put groups side by side and take them apart again."""
    from spectral.renderer.tables import channel_tables, direct_lights, join_tables, take_channels

    scene = prepare(rich_scene("400:700:20"))
    projection = scene.projection()
    spectral = channel_tables(scene, "spectral")
    rgb = channel_tables(scene, "rgb", projection)
    projected = channel_tables(scene, "projected", projection)
    bands = scene.grid.count
    assert spectral.channels == bands and rgb.channels == 3 and projected.channels == 3
    np.testing.assert_allclose(projected.phong.diffuse, projection(spectral.phong.diffuse))
    first_light = direct_lights(scene)[0].spectrum.values  # the products are kd · E_i
    np.testing.assert_array_equal(spectral.phong.diffuse[:, 0], spectral.diffuse * first_light)
    both = join_tables([spectral, rgb])
    assert both.channels == bands + 3
    back = take_channels(both, slice(bands, bands + 3))
    for name in ("diffuse", "specular", "mirror", "n", "k", "transmittance", "emission"):
        np.testing.assert_array_equal(getattr(back, name), getattr(rgb, name))
    with pytest.raises(SpectralError, match="unknown column group"):
        channel_tables(scene, "cmyk", projection)


# --- the physical flavour's ambient term ------------------------------------------------------


def _ambient_only(material: dict, grid="400:700:10"):
    scene = sp.scene_from_dict(
        {
            "settings": {"shading": "physical", "grid": grid},
            "lights": [{"kind": "ambient", "spectrum": "constant:1", "radiance": 30.0}],
            "materials": [{"name": "m", "exponent": 30, **material}],
        }
    )
    point = sp.SurfacePoints(np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]), np.zeros(1, int))
    radiance = 30.0 / (31 * 10)  # W·sr⁻¹·m⁻²·nm⁻¹: the flat shape carries 30 W·sr⁻¹·m⁻²
    return scene, sp.shade_spectra(point, scene)[0] / radiance


def test_physical_ambient_is_the_albedo_so_a_metal_keeps_its_reflectance():
    # Uniform radiance L on a surface whose normalised lobe integrates to ks: kd + ks of L.
    scene, ratio = _ambient_only({"diffuse": 0.6, "specular": 0.3})
    np.testing.assert_allclose(ratio, 0.9, rtol=1e-12)  # not 0.6: the lobe's share counts
    # A white furnace: kd + ks = 1 reflects the ambient radiance exactly.
    np.testing.assert_allclose(_ambient_only({"diffuse": 0.7, "specular": 0.3})[1], 1.0)
    # A metal has no body (diffuse) term, but reflects uniform light by its reflectance.
    scene, ratio = _ambient_only({"diffuse": "gold", "specular": "metal"})
    gold = sp.resolve("gold", scene.grid, "reflectance").values
    np.testing.assert_allclose(ratio, gold, rtol=1e-12)
    assert not scene.materials[0].diffuse.values.any()
    # An explicit ambient is kept; RGB inputs give the RGB model the same albedo.
    np.testing.assert_allclose(_ambient_only({"diffuse": 0.6, "ambient": 0.1})[1], 0.1)
    scene, _ = _ambient_only({"diffuse": [0.5, 0.3, 0.1], "specular": 0.2})
    ambient_rgb = prepare(scene).materials[0].ambient_rgb  # made at set-up
    np.testing.assert_allclose(ambient_rgb, [0.7, 0.5, 0.3], rtol=1e-12)
