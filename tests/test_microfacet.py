"""The GGX microfacet model (spectral.renderer.microfacet): the distribution's
normalisation, the weak white furnace, a χ² test of the visible-normal sampler against its
pdf (as pbrt-v4 and Mitsuba 3 test their BSDFs), reciprocity, the sampler's weight, the
mirror limit and energy that never exceeds 1."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from spectral.renderer import microfacet as mf

ROUGHNESS = [(0.05, 0.05), (0.2, 0.2), (0.5, 0.5), (1.0, 1.0), (0.1, 0.6)]


def hemisphere_grid(n_theta: int = 800, n_phi: int = 800):
    """Midpoint quadrature over the upper hemisphere in (cos θ, φ): directions (N, 3) and
    their solid angles (N,), sr."""
    mu = (np.arange(n_theta) + 0.5) / n_theta  # cos θ, uniform: dω = dμ dφ
    phi = (np.arange(n_phi) + 0.5) / n_phi * 2 * np.pi
    mu, phi = np.meshgrid(mu, phi, indexing="ij")
    sin = np.sqrt(1 - mu * mu)
    w = np.stack([sin * np.cos(phi), sin * np.sin(phi), mu], axis=-1).reshape(-1, 3)
    return w, np.full(len(w), (1.0 / n_theta) * (2 * np.pi / n_phi))


def unit(theta_deg: float, phi_deg: float = 30.0) -> np.ndarray:
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    return np.array([math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)])


def mu_grid(n: int = 4000, n_phi: int = 256):
    """A quadrature fine near the pole (cos θ = 1 − s², s uniform), for sharp lobes."""
    s = (np.arange(n) + 0.5) / n
    mu = 1 - s * s
    dmu = 2 * s / n
    phi = (np.arange(n_phi) + 0.5) / n_phi * 2 * np.pi
    mu, phi = np.meshgrid(mu, phi, indexing="ij")
    sin = np.sqrt(1 - mu * mu)
    w = np.stack([sin * np.cos(phi), sin * np.sin(phi), mu], axis=-1).reshape(-1, 3)
    return w, (dmu[:, None] * np.full(n_phi, 2 * np.pi / n_phi)).reshape(-1)


@pytest.mark.parametrize(("ax", "ay"), ROUGHNESS)
def test_the_distribution_is_normalised(ax, ay):
    m, dw = mu_grid()
    assert np.sum(mf.distribution(m, ax, ay) * m[:, 2] * dw) == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize(("ax", "ay"), ROUGHNESS)
@pytest.mark.parametrize("theta", [0.0, 30.0, 60.0, 80.0, 89.0])
def test_weak_white_furnace(ax, ay, theta):
    """∫ D(m) G₁(ωo) |ωo·m| / |ωo·n| dω_m = 1: the visible normals' pdf integrates to 1."""
    m, dw = mu_grid()
    wo = unit(theta)
    assert np.sum(mf.visible_normal_pdf(wo, m, ax, ay) * dw) == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize(("ax", "ay", "theta"), [(0.3, 0.3, 20.0), (0.7, 0.7, 70.0),
                                                 (0.15, 0.5, 45.0)])  # fmt: skip
def test_visible_normal_sampler_matches_its_pdf(ax, ay, theta):
    """χ² of 200 000 sampled normals binned in (cos θ, φ) against the pdf's integral over
    each bin (bins with too few expected counts pooled), at the 1e-3 level."""
    rng = np.random.default_rng(20261224)
    wo = unit(theta)
    count = 200_000
    m = mf.sample_visible_normal(wo, rng.random(count), rng.random(count), ax, ay)
    assert np.allclose(np.linalg.norm(m, axis=-1), 1.0) and np.all(m[:, 2] >= 0)
    n_mu, n_phi = 20, 24
    mu_edges, phi_edges = np.linspace(0, 1, n_mu + 1), np.linspace(-np.pi, np.pi, n_phi + 1)
    seen, _, _ = np.histogram2d(m[:, 2], np.arctan2(m[:, 1], m[:, 0]), [mu_edges, phi_edges])
    # expected: the pdf integrated over each bin on a finer midpoint grid (dω = dμ dφ)
    sub = 16
    mu = (np.arange(n_mu * sub) + 0.5) / (n_mu * sub)
    phi = -np.pi + (np.arange(n_phi * sub) + 0.5) / (n_phi * sub) * 2 * np.pi
    mu_g, phi_g = np.meshgrid(mu, phi, indexing="ij")
    sin = np.sqrt(1 - mu_g**2)
    grid = np.stack([sin * np.cos(phi_g), sin * np.sin(phi_g), mu_g], axis=-1)
    pdf = mf.visible_normal_pdf(wo, grid, ax, ay) * (1 / (n_mu * sub)) * (2 * np.pi / (n_phi * sub))
    expected = pdf.reshape(n_mu, sub, n_phi, sub).sum(axis=(1, 3)) * count
    assert expected.sum() == pytest.approx(count, rel=2e-3)
    big = expected > 5
    observed = np.append(seen[big], seen[~big].sum())
    wanted = np.append(expected[big], expected[~big].sum())
    wanted *= observed.sum() / wanted.sum()
    chi2 = np.sum((observed - wanted) ** 2 / wanted)
    assert stats.chi2.sf(chi2, len(observed) - 1) > 1e-3, chi2


def test_reciprocity():
    rng = np.random.default_rng(1)
    wi = mf.sample_visible_normal(np.array([0, 0, 1.0]), rng.random(500), rng.random(500), 1, 1)
    wo = mf.sample_visible_normal(np.array([0, 0, 1.0]), rng.random(500), rng.random(500), 1, 1)
    for ax, ay in ROUGHNESS:
        np.testing.assert_allclose(
            mf.reflection_lobe(wi, wo, ax, ay), mf.reflection_lobe(wo, wi, ax, ay), rtol=1e-12
        )


@pytest.mark.parametrize(("ax", "ay"), ROUGHNESS)
def test_the_samplers_weight_is_f_cos_over_pdf(ax, ay):
    """For a reflected sample, f(ωi, ωo) ωi_z / pdf(ωi) = F G₂ / G₁(ωo): the weight the
    integrators use, never above F."""
    rng = np.random.default_rng(2)
    wo = unit(50.0)
    m = mf.sample_visible_normal(wo, rng.random(2000), rng.random(2000), ax, ay)
    wi = mf.reflect_about(wo, m)
    up = wi[:, 2] > 0
    f = mf.reflection_lobe(wi[up], wo, ax, ay)
    pdf = mf.reflection_pdf(wi[up], wo, ax, ay)
    weight = mf.masking_shadowing(wi[up], wo, ax, ay) / mf.masking(wo, ax, ay)
    np.testing.assert_allclose(f * wi[up, 2] / pdf, weight, rtol=1e-9)
    np.testing.assert_allclose(mf.reflection_weight(wi[up], wo, ax, ay), weight, rtol=1e-12)
    assert np.all(weight <= 1.0 + 1e-12)
    assert np.all(mf.reflection_weight(wi[~up], wo, ax, ay) == 0.0)  # below: no light


@pytest.mark.parametrize(("ax", "ay"), ROUGHNESS)
@pytest.mark.parametrize("theta", [0.0, 45.0, 75.0])
def test_energy_never_exceeds_one(ax, ay, theta):
    """The albedo ∫ f cos θi dωi at F = 1, integrated on a grid, at most 1 (single
    scattering loses the rest), and the sampler's estimate of it agrees."""
    wi, dw = mu_grid(2000, 256)
    wo = unit(theta)
    albedo = np.sum(mf.reflection_lobe(wi, wo, ax, ay) * wi[:, 2] * dw)
    assert albedo <= 1.0 + 1e-3
    rng = np.random.default_rng(3)
    m = mf.sample_visible_normal(wo, rng.random(100_000), rng.random(100_000), ax, ay)
    wi_s = mf.reflect_about(wo, m)
    up = wi_s[:, 2] > 0
    estimate = np.sum(mf.masking_shadowing(wi_s[up], wo, ax, ay) / mf.masking(wo, ax, ay))
    assert estimate / len(m) == pytest.approx(albedo, abs=5e-3)


def test_small_roughness_tends_to_the_mirror():
    """As α → 0 the reflected directions gather about the mirror direction (their median
    angle to it shrinks as α: about 100·α degrees) and the albedo at F = 1 tends to 1."""
    wo = unit(40.0)
    mirror = mf.reflect_about(wo, np.array([0.0, 0.0, 1.0]))
    rng = np.random.default_rng(4)
    for alpha in (0.1, 0.01, 0.001):
        m = mf.sample_visible_normal(wo, rng.random(50_000), rng.random(50_000), alpha, alpha)
        wi = mf.reflect_about(wo, m)
        angle = np.degrees(np.arccos(np.clip(wi @ mirror, -1.0, 1.0)))
        assert np.median(angle) == pytest.approx(101 * alpha, rel=0.05)
        up = wi[:, 2] > 0
        weights = mf.masking_shadowing(wi[up], wo, alpha, alpha) / mf.masking(wo, alpha, alpha)
        albedo = np.sum(weights) / len(m)
        assert 0.0 < 1.0 - albedo < 0.2 * alpha
