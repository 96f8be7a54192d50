"""Thin-film interference (spectral.optics.thin_film): the published and hand-computed
reflectances of single films, colour-science's transfer-matrix solver, an independent
characteristic-matrix solution for films on metals at oblique incidence, the bare
substrate at zero thickness, and energy conservation."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from spectral import optics
from spectral.optics.thin_film import (
    thin_film_reflectance,
    thin_film_reflectance_sp,
    thin_film_transmittance,
)

COS_45 = math.cos(math.radians(45.0))


def test_colour_sciences_doctest_value():
    """n = 1.5, d = 250 nm, 555 nm, normal incidence (colour.phenomena.thin_film_tmm)."""
    rs, rp = thin_film_reflectance_sp(1.0, 555.0, 250.0, 1.5)
    assert float(rs) == pytest.approx(0.1215919, abs=5e-8) and float(rp) == float(rs)


SOAP = {400: 0.00002, 450: 0.03445, 500: 0.07079, 532: 0.07711, 550: 0.07543, 600: 0.05830,
        650: 0.03469, 700: 0.01492}  # fmt: skip


@pytest.mark.parametrize(("wavelength", "expected"), SOAP.items())
def test_soap_film_at_normal_incidence(wavelength, expected):
    """n = 1.33, d = 300 nm in air: peaks at λ = 4nd/3 = 532 nm with 4r²/(1 + r²)²
    (r = 0.33/2.33) and vanishes at 2nd/2 = 399 nm."""
    assert float(thin_film_reflectance(1.0, wavelength, 300.0, 1.33)) == pytest.approx(
        expected, abs=5e-6
    )


def test_soap_film_peak_and_null_by_hand():
    r = 0.33 / 2.33
    peak = thin_film_reflectance(1.0, 4 * 1.33 * 300.0 / 3, 300.0, 1.33)
    assert float(peak) == pytest.approx(4 * r * r / (1 + r * r) ** 2, rel=1e-12)
    assert float(thin_film_reflectance(1.0, 1.33 * 300.0, 300.0, 1.33)) < 1e-28


@pytest.mark.parametrize(
    ("wavelength", "r", "rs", "rp"),
    [(450, 0.0999, 0.1889, 0.0109), (532, 0.0612, 0.1161, 0.0062), (650, 0.0019, 0.0036, 0.0002)],
)
def test_soap_film_at_45_degrees(wavelength, r, rs, rp):
    s, p = thin_film_reflectance_sp(COS_45, wavelength, 300.0, 1.33)
    assert (float(s), float(p)) == pytest.approx((rs, rp), abs=5e-5)
    assert float(thin_film_reflectance(COS_45, wavelength, 300.0, 1.33)) == pytest.approx(
        r, abs=5e-5
    )


def test_quarter_wave_magnesium_fluoride_on_glass():
    """MgF₂ (n = 1.38, d = λ/4n = 99.64 nm) on glass n = 1.52 at 550 nm against bare glass."""
    coated = thin_film_reflectance(1.0, 550.0, 99.64, 1.38, 1.52)
    bare = thin_film_reflectance(1.0, 550.0, 0.0, 1.38, 1.52)
    assert float(coated) == pytest.approx(0.01260, abs=5e-6)
    assert float(bare) == pytest.approx(0.04258, abs=5e-6)
    ideal = ((1.0 * 1.52 - 1.38**2) / (1.0 * 1.52 + 1.38**2)) ** 2  # the quarter-wave formula
    assert float(thin_film_reflectance(1.0, 550.0, 550.0 / (4 * 1.38), 1.38, 1.52)) == (
        pytest.approx(ideal, rel=1e-12)
    )


def test_zero_thickness_is_the_bare_substrate():
    rng = np.random.default_rng(7)
    cos_i = rng.uniform(0.0, 1.0, 500)
    n, k = rng.uniform(0.05, 4.0, 500), rng.uniform(0.0, 8.0, 500)
    film = rng.uniform(1.0, 3.0, 500)
    np.testing.assert_allclose(
        thin_film_reflectance(cos_i, 500.0, 0.0, film, n, k),
        optics.fresnel_conductor(cos_i, n, k),
        rtol=1e-12,
        atol=1e-15,
    )
    glass = rng.uniform(1.2, 2.0, 500)
    np.testing.assert_allclose(
        thin_film_reflectance(cos_i, 500.0, 0.0, film, glass),
        optics.fresnel_dielectric(cos_i, 1.0 / glass),
        rtol=1e-12,
        atol=1e-15,
    )


def test_against_colour_sciences_transfer_matrix_on_dielectrics():
    """Random films on dielectric substrates at any angle: colour.phenomena.thin_film_tmm's
    Rs, Rp and its R + T = 1 for these lossless stacks."""
    from colour.phenomena import thin_film_tmm

    rng = np.random.default_rng(3)
    for _ in range(100):
        n1, n2 = rng.uniform(1.1, 2.5), rng.uniform(1.0, 2.0)
        d, wavelength, theta = rng.uniform(0, 1500), rng.uniform(380, 780), rng.uniform(0, 89)
        reflected, transmitted = thin_film_tmm([1.0, n1, n2], d, wavelength, theta)
        rs, rp = thin_film_reflectance_sp(math.cos(math.radians(theta)), wavelength, d, n1, n2)
        assert (float(rs), float(rp)) == pytest.approx(tuple(reflected[0, 0, 0]), abs=1e-12)
        np.testing.assert_allclose(reflected + transmitted, 1.0, atol=1e-12)


def test_against_colour_sciences_transfer_matrix_on_metals_at_normal_incidence():
    """colour-science's multilayer solver takes complex substrates at normal incidence (its
    angles are real, so oblique incidence on a metal is beyond it: the next test)."""
    from colour.phenomena import multilayer_tmm

    rng = np.random.default_rng(5)
    for _ in range(100):
        n1, d, wavelength = rng.uniform(1.1, 2.5), rng.uniform(0, 800), rng.uniform(380, 780)
        n2, k2 = rng.uniform(0.1, 3.0), rng.uniform(0.0, 5.0)
        reflected, _ = multilayer_tmm([1.0, n1, complex(n2, k2)], [d], wavelength, 0.0)
        rs, rp = thin_film_reflectance_sp(1.0, wavelength, d, n1, n2, k2)
        assert (float(rs), float(rp)) == pytest.approx(tuple(np.squeeze(reflected)), abs=1e-12)


def characteristic_matrix_reflectance(cos_0, wavelength, d, n0, n1, n2):
    """(Rs, Rp) by the film's characteristic matrix (Macleod, *Thin-Film Optical Filters*,
    ch. 2), written apart from the module's Airy sum and in Macleod's convention N = n − ik
    (fields e^{i(ωt − kz)}; the tilted admittances' imaginary parts ≤ 0): η = N cos θ (s)
    and N / cos θ (p), δ = 2π N₁ d cos θ₁ / λ, M = [[cos δ, i sin δ / η₁], [i η₁ sin δ,
    cos δ]], [B, C] = M [1, η₂], r = (η₀ B − C)/(η₀ B + C). ``n2`` is given as n + ik."""
    sin_0 = math.sqrt(1 - cos_0 * cos_0)
    indices = [np.conj(complex(n)) for n in (n0, n1, n2)]  # n + ik → N = n − ik
    cos_j = [np.conj(np.sqrt(1 - (n0 * sin_0 / np.conj(n)) ** 2 + 0j)) for n in indices]
    delta = 2 * math.pi * indices[1] * d * cos_j[1] / wavelength
    found = []
    for admittance in (lambda n, c: n * c, lambda n, c: n / c):
        eta = [admittance(n, c) for n, c in zip(indices, cos_j, strict=True)]
        b = np.cos(delta) + 1j * np.sin(delta) / eta[1] * eta[2]
        c = 1j * eta[1] * np.sin(delta) + np.cos(delta) * eta[2]
        found.append(abs((eta[0] * b - c) / (eta[0] * b + c)) ** 2)
    return tuple(found)


def test_films_on_metals_at_oblique_incidence_against_the_characteristic_matrix():
    rng = np.random.default_rng(11)
    for _ in range(200):
        cos_0 = rng.uniform(0.05, 1.0)
        n1, d, wavelength = rng.uniform(1.1, 2.5), rng.uniform(0, 800), rng.uniform(380, 780)
        n2 = complex(rng.uniform(0.05, 3.0), rng.uniform(0.0, 6.0))
        want = characteristic_matrix_reflectance(cos_0, wavelength, d, 1.0, n1, n2)
        got = thin_film_reflectance_sp(cos_0, wavelength, d, n1, n2.real, n2.imag)
        assert tuple(map(float, got)) == pytest.approx(want, rel=1e-10, abs=1e-13)


def test_reflectance_stays_in_zero_one_and_is_full_at_grazing():
    rng = np.random.default_rng(13)
    args = (
        rng.uniform(-1, 1, 2000), rng.uniform(300, 1000, 2000), rng.uniform(0, 3000, 2000),
        rng.uniform(1, 3, 2000), rng.uniform(0.05, 4, 2000), rng.uniform(0, 8, 2000),
    )  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning reaches the user
        r = thin_film_reflectance(*args)
        grazing = thin_film_reflectance(0.0, 500.0, 300.0, 1.33, 1.0)
    assert np.all((r >= 0) & (r <= 1 + 1e-12))
    assert float(grazing) == 1.0


def test_a_free_standing_film_transmits_the_rest():
    wavelengths = np.linspace(380, 780, 41)
    r = thin_film_reflectance(COS_45, wavelengths, 300.0, 1.33)
    np.testing.assert_allclose(thin_film_transmittance(COS_45, wavelengths, 300.0, 1.33), 1 - r)


# --- films in scenes: the loader, the whitted integrator, both models ----------------------


def film_scene(material: dict, backdrop: str = "black", integrator: str = "whitted",
               samples: int = 1):  # fmt: skip
    """A film material on a rectangle over the right half of an orthographic view, seen
    head-on against a uniform background (radiance 1 per nm above; ``backdrop`` below),
    which is also the path integrator's environment (an ambient light of it)."""
    import spectral as sp

    return sp.scene_from_dict(
        {
            "lights": [{"kind": "ambient", "spectrum": "constant:1"}],
            "settings": {"shading": "physical", "integrator": integrator, "max_depth": 8,
                         "background": "constant:1"},
            "camera": {"kind": "orthographic", "position": [0, 0, 5], "look_at": [0, 0, 0],
                       "width": 2.0, "resolution": [8, 4], "samples": samples},
            "materials": [{"name": "f", **material}, {"name": "black", "diffuse": 0.0,
                                                     "specular": 0.0}],
            "objects": [
                {"kind": "rectangle", "center": [0.5, 0, 0], "normal": [0, 0, 1],
                 "up": [0, 1, 0], "size": [1, 4], "material": "f"},
                {"kind": "rectangle", "center": [0, 0, -1], "normal": [0, 0, 1],
                 "up": [0, 1, 0], "size": [4, 4], "material": backdrop},
            ],
        }
    )  # fmt: skip


def seen_over_bare_sky(material: dict) -> tuple[np.ndarray, np.ndarray, object]:
    """The film pixel's spectrum and RGB-model colour over a mirror's (what the sky gives
    at normal incidence), and the scene."""
    import spectral as sp

    scene = film_scene(material)
    mirror = film_scene({"kind": "mirror"})
    film = sp.render(scene, ("spectral", "rgb"), keep_spectra=True, progress=False)
    sky = sp.render(mirror, ("spectral", "rgb"), keep_spectra=True, progress=False)
    return (
        film.spectra[2, 6] / sky.spectra[2, 6],
        film.images["rgb"][2, 6] / sky.images["rgb"][2, 6],
        scene,
    )


def test_a_soap_film_in_air_reflects_airys_r_per_band_and_the_rgb_model_three_samples():
    spectrum, rgb, scene = seen_over_bare_sky(
        {"kind": "thin_film", "film": {"thickness_nm": 300, "ior": 1.33}}
    )
    wavelengths = scene.grid.wavelengths
    np.testing.assert_allclose(spectrum, thin_film_reflectance(1.0, wavelengths, 300, 1.33),
                               atol=2e-7)  # fmt: skip
    from spectral.rgbmodel.specular import channel_wavelengths

    at = channel_wavelengths(scene.projection())
    np.testing.assert_allclose(rgb, thin_film_reflectance(1.0, at, 300, 1.33), rtol=1e-6)


def test_a_film_in_air_passes_the_rest_straight_on():
    """Two films, one over the other, between the sky above and the sky below: R + T = 1
    in every band, and a ray passes both in its own direction."""
    import spectral as sp

    films = film_scene({"kind": "thin_film", "film": {"thickness_nm": 300, "ior": 1.33}},
                       backdrop="f")  # fmt: skip
    result = sp.render(films, ("spectral",), keep_spectra=True, progress=False)
    np.testing.assert_allclose(result.spectra[2, 6] / result.spectra[2, 1], 1.0, atol=1e-6)
    path = sp.trace_ray(films, [0.5, 0.0, 3.0], [0.0, 0.0, -1.0], 500.0)
    assert [e.event for e in path.events] == ["pass", "pass", "miss"]
    np.testing.assert_allclose(path.directions[-1], [0.0, 0.0, -1.0])


def test_a_coated_metal_reflects_the_films_r_over_its_n_ik():
    from spectral.optics import parse_ior

    spectrum, _, scene = seen_over_bare_sky(
        {"kind": "conductor", "ior": "Au", "film": {"thickness_nm": 120, "ior": 1.45}}
    )
    gold = parse_ior("Au", "Au", None, "error", scene.grid.wavelengths)
    n, k = gold.nk(scene.grid.wavelengths)
    want = thin_film_reflectance(1.0, scene.grid.wavelengths, 120, 1.45, n, k)
    np.testing.assert_allclose(spectrum, want, atol=2e-7)
    bare, _, _ = seen_over_bare_sky(
        {"kind": "conductor", "ior": "Au", "film": {"thickness_nm": 0, "ior": 1.45}}
    )
    np.testing.assert_allclose(bare, optics.fresnel_conductor(1.0, n, k), atol=2e-7)


def test_a_quarter_wave_coating_on_absorbing_glass():
    """MgF₂ at λ/4n for 550 nm on glass whose body absorbs all it lets in: what returns is
    the coated face's reflectance, 0.0126 at 550 nm against 0.0426 bare."""
    coated, _, scene = seen_over_bare_sky(
        {"kind": "dielectric", "ior": 1.52, "transmittance": 0.0,
         "film": {"thickness_nm": 99.64, "ior": 1.38}}
    )  # fmt: skip
    bare, _, _ = seen_over_bare_sky({"kind": "dielectric", "ior": 1.52, "transmittance": 0.0})
    at = int(np.argmin(np.abs(scene.grid.wavelengths - 550.0)))
    assert coated[at] == pytest.approx(0.01260, abs=2e-5)
    assert bare[at] == pytest.approx(0.04258, abs=2e-5)


@pytest.mark.parametrize(
    ("material", "words"),
    [
        ({"diffuse": 0.5, "film": {"thickness_nm": 100, "ior": 1.4}}, ["film"]),
        ({"kind": "mirror", "film": {"thickness_nm": 100, "ior": 1.4}}, ["'film'", "mirror"]),
        ({"kind": "thin_film"}, ["'film'", "is required"]),
        ({"kind": "thin_film", "film": {"ior": 1.4}}, ["'thickness_nm'", "required"]),
        ({"kind": "thin_film", "film": {"thickness_nm": -5, "ior": 1.4}},
         ["'thickness_nm'", ">= 0"]),
        ({"kind": "thin_film", "film": {"thickness_nm": float("nan"), "ior": 1.4}},
         ["'thickness_nm'", "finite"]),
        ({"kind": "thin_film", "film": {"thickness_nm": 100}}, ["'ior'", "required"]),
        ({"kind": "thin_film", "film": {"thickness_nm": 100, "ior": "Au"}}, ["'ior'", "absorbs"]),
        ({"kind": "thin_film", "film": {"thickness_nm": 100, "ior": 0.5}}, ["'ior'"]),
        ({"kind": "thin_film", "film": {"thickness_nm": 100, "ior": 1.4, "colour": 1}},
         ["unknown key 'colour'"]),
    ],
)  # fmt: skip
def test_bad_films_are_located_errors(material, words):
    from spectral.errors import SpectralError

    with pytest.raises(SpectralError) as error:
        film_scene(material)
    for word in words:
        assert word in str(error.value)
    assert "[[materials]] #1" in str(error.value)


def test_an_integrator_without_films_refuses_them_located():
    from spectral.errors import SpectralError
    from spectral.scene.materials import FILM_INTEGRATORS, refuse_films

    assert set(FILM_INTEGRATORS) == {"direct", "whitted", "path"}
    scene = film_scene({"kind": "thin_film", "film": {"thickness_nm": 300, "ior": 1.33}})
    with pytest.raises(SpectralError, match=r"\[\[materials\]\] #1.*not yet supported by the "
                       "other integrator"):  # fmt: skip
        refuse_films(scene.materials, scene.objects, "other")


# --- films in the path integrator ----------------------------------------------------------


def over_a_mirror(material: dict, integrator: str, samples: int = 1):
    """The film pixel's spectrum and RGB-model colour over a mirror's in ``integrator``."""
    import spectral as sp

    film = sp.render(film_scene(material, integrator=integrator, samples=samples),
                     ("spectral", "rgb"), keep_spectra=True, progress=False)  # fmt: skip
    sky = sp.render(film_scene({"kind": "mirror"}, integrator=integrator, samples=samples),
                    ("spectral", "rgb"), keep_spectra=True, progress=False)  # fmt: skip
    rgb = film.images["rgb"][2, 6] / sky.images["rgb"][2, 6]
    return film.spectra[2, 6] / sky.spectra[2, 6], rgb


@pytest.fixture(params=["numpy", "compiled"])
def path_backend(request, monkeypatch):
    """The path integrator on each backend (the compiled kernel even for tiny renders)."""
    monkeypatch.setenv("SPECTRAL_BACKEND", request.param)
    return request.param


def test_a_coated_gold_plane_in_the_path_integrator_is_whitteds_exactly(path_backend):
    """A conductor is deterministic in the path integrator (one delta lobe): the film's R
    over gold per band, and the RGB model's three samples, as whitted's to rounding."""
    from spectral.optics import parse_ior

    gold_film = {"kind": "conductor", "ior": "Au", "film": {"thickness_nm": 120, "ior": 1.45}}
    spectrum, rgb = over_a_mirror(gold_film, "path")
    scene = film_scene(gold_film)
    wavelengths = scene.grid.wavelengths
    n, k = parse_ior("Au", "Au", None, "error", wavelengths).nk(wavelengths)
    np.testing.assert_allclose(spectrum, thin_film_reflectance(1.0, wavelengths, 120, 1.45, n, k),
                               atol=2e-7)  # fmt: skip
    _, rgb_whitted = over_a_mirror(gold_film, "whitted")
    np.testing.assert_allclose(rgb, rgb_whitted, rtol=1e-6)
    assert np.ptp(spectrum) > 0.3  # gold's colour through the film: not a flat answer


@pytest.mark.parametrize(
    "material",
    [
        {"kind": "thin_film", "film": {"thickness_nm": 300, "ior": 1.33}},
        {"kind": "dielectric", "ior": 1.52, "transmittance": 0.0,
         "film": {"thickness_nm": 99.64, "ior": 1.38}},
    ],
    ids=["soap film", "coated absorbing glass"],
)  # fmt: skip
def test_a_film_in_the_path_integrator_reflects_whitteds_r_within_noise(material, path_backend):
    """The branch is random here (reflect with P = the film's mean R, else go on): the
    reflected light per band converges to Airy's R, which whitted returns exactly."""
    spectrum, rgb = over_a_mirror(material, "path", samples=256)
    exact, rgb_exact = over_a_mirror(material, "whitted")
    assert np.abs(spectrum - exact).max() < 0.1 * exact.max()
    np.testing.assert_allclose(rgb, rgb_exact, rtol=0.1)


def test_two_soap_films_in_a_uniform_environment_vanish(path_backend):
    """R + T = 1 at every film: whatever branch each path takes, it ends in the uniform
    environment, so every pixel (one film, or two) is the environment to within the
    branch weights' noise, the same in every band, the mean over pixels to 1 %."""
    import spectral as sp
    from spectral.renderer.path import path_tables

    films = film_scene({"kind": "thin_film", "film": {"thickness_nm": 300, "ior": 1.33}},
                       backdrop="f", integrator="path", samples=64)  # fmt: skip
    result = sp.render(films, ("spectral",), keep_spectra=True, progress=False)
    environment = path_tables(films, "spectral", films.projection()).environment
    seen = result.spectra / environment
    assert np.abs(seen - 1.0).max() < 0.06
    assert float(seen.mean()) == pytest.approx(1.0, abs=0.01)
