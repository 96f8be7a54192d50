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
