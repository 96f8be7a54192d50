"""Rough dielectrics (``roughness = α`` on a dielectric: GGX microfacets, Walter et al.
2007; the one Fresnel and refract of spectral.optics): the loader, the BTDF's sampler
against its pdf (χ²), its weight and reciprocity, and the path integrator's physics (the
ideal glass's limit, a white furnace, both models on the same paths)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import errors_towards_ideal
from scipy import stats

import spectral as sp
from spectral.errors import SpectralError
from spectral.optics import fresnel_dielectric, reflect, refract
from spectral.renderer import bsdf
from spectral.renderer import microfacet as mf

# --- the scene file -------------------------------------------------------------------------


def test_roughness_is_read_on_a_dielectric():
    scene = sp.scene_from_dict(
        {"materials": [{"name": "g", "kind": "dielectric", "ior": "BK7", "roughness": 0.2},
                       {"name": "c", "kind": "dielectric", "ior": 1.5}]}
    )  # fmt: skip
    assert [m.roughness for m in scene.materials] == [0.2, 0.0]


@pytest.mark.parametrize(
    ("value", "message"),
    [(1.5, "expected a number <= 1"), (-0.1, "expected a number >= 0"),
     (math.nan, "expected a finite number")],
)  # fmt: skip
def test_a_dielectrics_roughness_errors_are_located(value, message):
    with pytest.raises(SpectralError, match=r"\[\[materials\]\] #1 \('g'\): key 'roughness': "
                       + message):  # fmt: skip
        sp.scene_from_dict(
            {"materials": [{"name": "g", "kind": "dielectric", "ior": 1.5, "roughness": value}]}
        )


def test_a_rough_coated_glass_is_refused_where_it_is_written():
    with pytest.raises(
        SpectralError,
        match=r"\[\[materials\]\] #1 \('g'\): key 'roughness': a rough dielectric takes no film",
    ):
        sp.scene_from_dict(
            {"materials": [{"name": "g", "kind": "dielectric", "ior": 1.5, "roughness": 0.1,
                            "film": {"thickness_nm": 100, "ior": 1.38}}]}
        )  # fmt: skip


# --- the BTDF ---------------------------------------------------------------------------------


def unit(theta_deg: float, phi_deg: float = 30.0) -> np.ndarray:
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    return np.array([math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)])


def sample_glass(wo, alpha, eta, count, seed=20261224):
    """``count`` directions sampled as the path integrator samples a rough glass seen from
    ``wo`` (local frame, normal +z): a visible normal, reflection with the Fresnel
    probability at ωo·m, else refraction through m. Returns (wi, reflected, weight G₂/G₁,
    pdf per unit branch probability)."""
    rng = np.random.default_rng(seed)
    n = np.broadcast_to([0.0, 0.0, 1.0], (count, 3))
    wo = np.broadcast_to(wo, (count, 3))
    a = np.full(count, alpha)
    m, cos_om = bsdf.sample_rough_glass(n, wo, a, rng.random(count), rng.random(count))
    reflected = rng.random(count) < fresnel_dielectric(cos_om, eta)
    t, _ = refract(-wo, m, np.full(count, eta))
    wi = np.where(reflected[:, None], reflect(-wo, m), t)
    weight, pdf = bsdf.rough_glass_weight(n, wo, wi, a, np.full(count, eta), reflected)
    return wi, reflected, weight, pdf


def glass_density(wi, wo, alpha, eta):
    """The density (sr⁻¹) of :func:`sample_glass`'s directions: F·pdf_r above the surface,
    (1 − F)·pdf_t below, F at the half vector's and the generalised half vector's cosine."""
    cos_r = np.sum(wo * mf.half_vector(wi, wo), axis=-1)
    cos_t = np.sum(wo * mf.refraction_half_vector(wi, wo, eta), axis=-1)
    with np.errstate(invalid="ignore"):
        up = fresnel_dielectric(cos_r, eta) * mf.reflection_pdf(wi, wo, alpha, alpha)
        down = (1.0 - fresnel_dielectric(cos_t, eta)) * mf.transmission_pdf(
            wi, wo, alpha, alpha, eta
        )
    return np.where(wi[..., 2] > 0, np.nan_to_num(up), np.nan_to_num(down))


CASES = [(0.3, 1 / 1.5, 20.0), (0.6, 1 / 1.5, 70.0), (0.2, 1.5, 30.0), (0.5, 1.5, 60.0),
         (0.1, 1 / 1.33, 45.0)]  # fmt: skip


@pytest.mark.parametrize(("alpha", "eta", "theta"), CASES)
def test_the_sampled_directions_match_their_pdf(alpha, eta, theta):
    """χ² of 200 000 directions sampled over the whole sphere (reflections above, refractions
    below; from outside glass, η = 1/1.5, and from inside, η = 1.5, past the critical
    angle too) binned in (cos θ, φ) against the density F·pdf_r + (1 − F)·pdf_t integrated
    over each bin, the samples lost off their lobe (a reflection below the surface, a
    refraction above it) in a bin of their own, at the 1e-3 level."""
    wo = unit(theta)
    count = 200_000
    wi, _, _, pdf = sample_glass(wo, alpha, eta, count)
    kept = pdf > 0
    n_mu, n_phi = 40, 24
    mu_edges, phi_edges = np.linspace(-1, 1, n_mu + 1), np.linspace(-np.pi, np.pi, n_phi + 1)
    seen, _, _ = np.histogram2d(
        wi[kept, 2], np.arctan2(wi[kept, 1], wi[kept, 0]), [mu_edges, phi_edges]
    )
    sub = 16
    mu = -1 + (np.arange(n_mu * sub) + 0.5) / (n_mu * sub) * 2
    phi = -np.pi + (np.arange(n_phi * sub) + 0.5) / (n_phi * sub) * 2 * np.pi
    mu_g, phi_g = np.meshgrid(mu, phi, indexing="ij")
    sin = np.sqrt(1 - mu_g**2)
    grid = np.stack([sin * np.cos(phi_g), sin * np.sin(phi_g), mu_g], axis=-1)
    dw = (2 / (n_mu * sub)) * (2 * np.pi / (n_phi * sub))
    density = glass_density(grid, np.broadcast_to(wo, grid.shape), alpha, eta) * dw
    expected = density.reshape(n_mu, sub, n_phi, sub).sum(axis=(1, 3)) * count
    lost = count - expected.sum()
    assert lost >= -2e-3 * count  # the density integrates to at most 1
    big = expected > 5
    observed = np.concatenate([seen[big], [seen[~big].sum(), count - kept.sum()]])
    wanted = np.concatenate([expected[big], [expected[~big].sum(), max(lost, 1e-9)]])
    wanted *= observed.sum() / wanted.sum()
    chi2 = np.sum((observed - wanted) ** 2 / wanted)
    assert stats.chi2.sf(chi2, len(observed) - 1) > 1e-3, chi2


@pytest.mark.parametrize(("alpha", "eta", "theta"), CASES)
def test_the_refracted_samples_weight_is_f_cos_over_pdf(alpha, eta, theta):
    """For a refracted sample, f_t |ωi_z| / pdf_t = G₂/G₁(ωo) ≤ 1 (the weight the path
    integrator gives per unit (1 − F)/(1 − P)), and the same for a reflected one."""
    wo = unit(theta)
    wi, reflected, weight, pdf = sample_glass(wo, alpha, eta, 4000)
    t = ~reflected & (pdf > 0)
    assert t.sum() > 100
    f = mf.transmission_lobe(wi[t], wo, alpha, alpha, eta)
    np.testing.assert_allclose(f * np.abs(wi[t, 2]) / pdf[t], weight[t], rtol=1e-9)
    np.testing.assert_allclose(pdf[t], mf.transmission_pdf(wi[t], wo, alpha, alpha, eta))
    r = reflected & (pdf > 0)
    f_r = mf.reflection_lobe(wi[r], wo, alpha, alpha)
    np.testing.assert_allclose(f_r * wi[r, 2] / pdf[r], weight[r], rtol=1e-9)
    assert np.all(weight <= 1.0 + 1e-12) and np.all(weight[pdf == 0] == 0)


def test_the_btdf_is_reciprocal_up_to_the_indices():
    """Walter et al.'s f_t(ωi, ωo)/n_o² = f_t(ωo, ωi)/n_i², carried without the η² factor
    (importance, as the ideal glass): f(ωi → ωo; η) η² = f(ωo → ωi; 1/η), the pair seen from
    the other side."""
    rng = np.random.default_rng(4)
    flip = np.array([1.0, 1.0, -1.0])
    wo = mf.sample_visible_normal(np.array([0, 0, 1.0]), rng.random(500), rng.random(500), 1, 1)
    wi = mf.sample_visible_normal(np.array([0, 0, 1.0]), rng.random(500), rng.random(500), 1, 1)
    wi = wi * flip
    for alpha, eta in ((0.1, 1 / 1.5), (0.5, 1.5), (1.0, 1 / 2.4)):
        f = mf.transmission_lobe(wi, wo, alpha, alpha, eta)
        back = mf.transmission_lobe(wo * flip, wi * flip, alpha, alpha, 1 / eta)
        assert np.count_nonzero(f) > 100
        np.testing.assert_allclose(f * eta**2, back, rtol=1e-9, atol=1e-300)


# --- the path integrator ----------------------------------------------------------------------


@pytest.fixture(params=["numpy", "compiled"])
def path_backend(request, monkeypatch):
    """The path integrator on each backend (the compiled kernel even for tiny renders)."""
    monkeypatch.setenv("SPECTRAL_BACKEND", request.param)
    return request.param


@pytest.fixture
def compiled(monkeypatch):
    """The compiled path kernel even for small renders (the many-sample tests)."""
    monkeypatch.setenv("SPECTRAL_BACKEND", "compiled")


def glass_in_environment(ior, roughness, samples, resolution=20, max_depth=40):
    """A glass sphere of radius 1 seen head-on by an orthographic camera 2.2 wide, in a
    uniform environment of radiance 1 per nm."""
    return sp.scene_from_dict(
        {
            "settings": {"shading": "physical", "integrator": "path", "grid": "400:700:20",
                         "max_depth": max_depth},
            "lights": [{"kind": "ambient", "spectrum": "constant:1"}],
            "camera": {"kind": "orthographic", "position": [0, 0, 5], "look_at": [0, 0, 0],
                       "width": 2.2, "resolution": [resolution, resolution],
                       "samples": samples, "seed": 7},
            "materials": [{"name": "glass", "kind": "dielectric", "ior": ior,
                           "roughness": roughness}],
            "objects": [{"kind": "sphere", "center": [0, 0, 0], "radius": 1.0,
                         "material": "glass"}],
        }
    )  # fmt: skip


def on_sphere(resolution: int, width: float = 2.2, inside: float = 0.9) -> np.ndarray:
    x = (np.arange(resolution) + 0.5) / resolution * width - width / 2
    xx, yy = np.meshgrid(x, -x)
    return xx * xx + yy * yy < inside**2


@pytest.mark.parametrize("ior", [1.5, "SF11"])
def test_a_rough_glass_sphere_in_a_white_furnace_returns_at_most_the_environment(ior, compiled):
    """Non-absorbing glass in a uniform environment of radiance 1: an ideal sphere returns
    it exactly; a rough one no more of it in any band or model, and all of it but GGX's
    single-scattering loss (no light between microfacets), near 1 at α = 0.02 and less as
    α grows (each path meets the surface at least twice, from outside and from inside, where
    the loss is the larger: a single interface's albedo from inside at α = 0.7 is 0.58–0.74
    over view angles, from outside 0.78–0.94; measured on the sphere, clear glass: 0.996 at
    α = 0.02, 0.961 at 0.1, 0.770 at 0.3, 0.524 at 0.6, the same at max_depth 200: not
    the paths' end). Dispersive SF11 (a hero band at every micro-normal): its mean the
    same within the hero's colour noise."""
    from spectral.renderer.path import path_tables

    resolution = 20
    mask = on_sphere(resolution)
    dispersive = ior == "SF11"
    means = []
    for alpha in (0.0, 0.02, 0.1, 0.3, 0.6):
        scene = glass_in_environment(ior, alpha, samples=64, resolution=resolution)
        result = sp.render(scene, ("spectral", "rgb"), keep_spectra=True, progress=False)
        env = path_tables(scene, "spectral", scene.projection()).environment
        env_rgb = path_tables(scene, "rgb", scene.projection()).environment
        spectra, rgb = result.spectra / env, result.images["rgb"] / env_rgb
        if not dispersive:  # (a hero band's weight Nλ/agreeing exceeds 1: colour noise)
            assert spectra.max() <= 1.0 + 1e-6 and rgb.max() <= 1.0 + 1e-6  # float32 images
        means.append(float(spectra[mask].mean()))
        if alpha == 0.0 and not dispersive:
            np.testing.assert_allclose(spectra[mask], 1.0, rtol=1e-6)
    if dispersive:  # measured: 1.006, 0.996, 0.938, 0.709, 0.433 (n ≈ 1.78: more loss)
        assert means[0] == pytest.approx(1.0, abs=0.02) and means[1] > 0.97, means
    else:
        assert means[0] > 0.999 and means[1] > 0.99, means
    assert means == sorted(means, reverse=True), means
    assert means[-1] > 0.35, means  # measured (clear): 0.77 at α = 0.3, 0.52 at α = 0.6


def test_small_roughness_tends_to_the_ideal_glass(compiled):
    """A clear and a dispersive glass sphere over a checker-like floor lit by an area light
    and an environment (no point lights: ideal glass never shows them): the image's mean
    absolute difference from the ideal glasses' image, on the same random numbers, falls
    with α (measured: 19 %, 9.1 %, 4.4 %, 0.18 %, 0.06 % of the image's mean at α = 0.1,
    0.03, 0.01, 0.001, 0.0003), below 0.5 % at α = 0.0003 in both models (the RGB model
    within 2 %); α below MIN_ROUGHNESS is ideal glass exactly."""
    materials = lambda alpha: [  # noqa: E731
        {"name": "glass", "kind": "dielectric", "ior": 1.5, "roughness": alpha},
        {"name": "flint", "kind": "dielectric", "ior": "SF11", "roughness": alpha},
        {"name": "floor", "diffuse": "colorchecker:blue", "specular": 0.0},
    ]
    objects = [
        {"kind": "sphere", "center": [-0.5, 0, 0], "radius": 0.6, "material": "glass"},
        {"kind": "sphere", "center": [0.7, 0, 0.2], "radius": 0.5, "material": "flint"},
        {"kind": "plane", "point": [0, -0.6, 0], "normal": [0, 1, 0], "material": "floor"},
    ]
    errors, rgb_error, exact = errors_towards_ideal(materials, objects, max_depth=8)
    assert errors == sorted(errors, reverse=True), errors
    assert errors[0] > 0.1 and errors[-2] < 0.01 and errors[-1] < 0.005, errors
    assert rgb_error < 0.02
    assert exact


def test_both_models_ride_the_same_paths_on_a_neutral_scene(path_backend):
    """Rough glass of one index at every wavelength, a grey floor, flat light spectra: F
    and every reflectance the same in each channel, so the RGB model's image is the
    spectral model's projected, pixel for pixel to rounding, only if both follow the same
    directions and weights."""
    scene = sp.scene_from_dict(
        {
            "settings": {"shading": "physical", "integrator": "path", "grid": "400:700:20",
                         "max_depth": 6},
            "lights": [
                {"kind": "point", "position": [1, 3, 2], "spectrum": "constant:1",
                 "intensity": 5},
                {"kind": "directional", "direction": [-1, 1, 1], "spectrum": "constant:1",
                 "irradiance": 1},
                {"kind": "ambient", "spectrum": "constant:1", "radiance": 0.2},
            ],
            "camera": {"position": [0, 1.0, 4], "look_at": [0, 0, 0], "fov": 40,
                       "resolution": [16, 12], "samples": 4, "seed": 5},
            "materials": [
                {"name": "frosted", "kind": "dielectric", "ior": 1.5, "roughness": 0.3},
                {"name": "satin", "kind": "dielectric", "ior": 1.5, "roughness": 0.05,
                 "transmittance": 0.8},
                {"name": "panel", "diffuse": 0.0, "specular": 0.0, "emission": "constant:1",
                 "radiance": 5},
                {"name": "floor", "diffuse": 0.5, "specular": 0.1, "exponent": 10},
            ],
            "objects": [
                {"kind": "sphere", "center": [-0.6, 0, 0], "radius": 0.6,
                 "material": "frosted"},
                {"kind": "sphere", "center": [0.7, 0, 0.2], "radius": 0.5, "material": "satin"},
                {"kind": "rectangle", "center": [0, 2.0, 0], "normal": [0, -1, 0],
                 "up": [0, 0, 1], "size": [1, 1], "material": "panel"},
                {"kind": "plane", "point": [0, -0.6, 0], "normal": [0, 1, 0],
                 "material": "floor"},
            ],
        }
    )  # fmt: skip
    result = sp.render(scene, ("spectral", "rgb"), progress=False)
    spectral, rgb = result.images["spectral"], result.images["rgb"]
    assert float(spectral.mean()) > 0
    np.testing.assert_allclose(rgb, spectral, rtol=1e-9, atol=1e-12 * float(spectral.max()))


def test_an_emitting_sky_is_the_ambient_furnace_through_next_event_estimation(compiled):
    """The white furnace again with the environment an emitting sphere (radius 20,
    two-sided, radiance 1) instead of an ambient light: its light reaches the glass by
    next-event estimation through the reflection lobe and, from inside, the transmission
    lobe, combined with BSDF sampling by MIS, where the ambient furnace finds it by BSDF
    sampling alone; both estimate the same share (measured at 256 samples: 0.9602 against
    0.9594 at α = 0.1, 0.7669 against 0.7669 at 0.3, 0.5217 against 0.5220 at 0.6)."""
    from spectral.renderer.path import path_tables

    resolution = 20
    mask = on_sphere(resolution)
    for alpha in (0.1, 0.3, 0.6):
        sky = sp.scene_from_dict(
            {
                "settings": {"shading": "physical", "integrator": "path",
                             "grid": "400:700:20", "max_depth": 40},
                "camera": {"kind": "orthographic", "position": [0, 0, 5],
                           "look_at": [0, 0, 0], "width": 2.2,
                           "resolution": [resolution, resolution], "samples": 128, "seed": 7},
                "materials": [
                    {"name": "glass", "kind": "dielectric", "ior": 1.5, "roughness": alpha},
                    {"name": "sky", "diffuse": 0.0, "specular": 0.0, "emission": "constant:1",
                     "radiance": 1, "two_sided": True},
                ],
                "objects": [
                    {"kind": "sphere", "center": [0, 0, 0], "radius": 1.0, "material": "glass"},
                    {"kind": "sphere", "center": [0, 0, 0], "radius": 20.0, "material": "sky"},
                ],
            }
        )  # fmt: skip
        seen = sp.render(sky, ("spectral",), keep_spectra=True, progress=False).spectra
        seen = seen / seen[0, 0].mean()  # a corner sees the sky itself
        ambient = glass_in_environment(1.5, alpha, samples=128, resolution=resolution)
        want = sp.render(ambient, ("spectral",), keep_spectra=True, progress=False).spectra
        want = want / path_tables(ambient, "spectral", ambient.projection()).environment
        assert float(seen[mask].mean()) == pytest.approx(float(want[mask].mean()), abs=5e-3)


@pytest.mark.parametrize("alpha", [0.1, 0.3])
def test_a_point_light_shines_through_rough_glass_as_a_tiny_area_light(alpha, compiled):
    """A point light behind a rough glass sphere reaches the camera only by next-event
    estimation through the transmission lobe from inside the glass (no direction sampled
    finds it); a spherical area light of radius 0.01 and the same power in its place,
    found both ways, gives the same image's mean (measured: 0.13 % and 0.59 % apart)."""

    def render(kind, samples):
        data = {
            "settings": {"shading": "physical", "integrator": "path", "grid": "400:700:20",
                         "max_depth": 12},
            "camera": {"position": [0, 0, 4], "look_at": [0, 0, 0], "fov": 35,
                       "resolution": [24, 24], "samples": samples, "seed": 3},
            "materials": [{"name": "glass", "kind": "dielectric", "ior": 1.5,
                           "roughness": alpha}],
            "objects": [{"kind": "sphere", "center": [0, 0, 0], "radius": 1.0,
                         "material": "glass"}],
        }  # fmt: skip
        at = [0.3, 0.2, -2.0]
        if kind == "point":
            data["lights"] = [{"kind": "point", "position": at, "spectrum": "constant:1",
                               "power": 10}]  # fmt: skip
        else:
            data["materials"].append({"name": "bulb", "diffuse": 0.0, "specular": 0.0,
                                      "emission": "constant:1", "power": 10})  # fmt: skip
            data["objects"].append({"kind": "sphere", "center": at, "radius": 0.01,
                                    "material": "bulb"})  # fmt: skip
        scene = sp.scene_from_dict(data)
        return sp.render(scene, ("spectral",), keep_spectra=True, progress=False).spectra

    point, bulb = render("point", 64), render("area", 1024)
    assert float(point.mean()) > 0
    assert float(point.mean()) == pytest.approx(float(bulb.mean()), rel=0.02)


@pytest.mark.parametrize("integrator", ["whitted", "direct"])
def test_whitted_and_direct_render_rough_glass_as_ideal_glass(integrator):
    """Rough glass is the path integrator's: whitted follows the ideal glass's two rays
    (one ray cannot blur) and direct shows glass black, rough or not; both images are the
    ideal glass's exactly (documented in physics.md)."""

    def render(alpha):
        scene = sp.scene_from_dict(
            {
                "settings": {"shading": "physical", "integrator": integrator,
                             "grid": "400:700:20"},
                "lights": [{"kind": "point", "position": [1, 3, 2], "spectrum": "constant:1",
                            "intensity": 5},
                           {"kind": "ambient", "spectrum": "constant:1", "radiance": 0.2}],
                "camera": {"position": [0, 1, 4], "look_at": [0, 0, 0], "resolution": [16, 12]},
                "materials": [{"name": "g", "kind": "dielectric", "ior": "BK7",
                               "roughness": alpha}, {"name": "f", "diffuse": 0.5}],
                "objects": [{"kind": "sphere", "center": [0, 0, 0], "radius": 0.6,
                             "material": "g"},
                            {"kind": "plane", "point": [0, -0.6, 0], "normal": [0, 1, 0],
                             "material": "f"}],
            }
        )  # fmt: skip
        return sp.render(scene, ("spectral", "rgb"), progress=False).images

    rough, ideal = render(0.3), render(0.0)
    for model in ("spectral", "rgb"):
        np.testing.assert_array_equal(rough[model], ideal[model])


def test_an_index_matched_rough_glass_is_the_ideal_glass(path_backend):
    """n = 1: every micro-normal passes the view straight on (a delta the microfacet pdf
    cannot carry), so a rough glass of index 1 renders as ideal glass, exactly, and is
    invisible but for its absorption (as pbrt-v4's DielectricBxDF treats η = 1)."""

    def render(alpha):
        scene = sp.scene_from_dict(
            {
                "settings": {"shading": "physical", "integrator": "path", "grid": "400:700:20",
                             "max_depth": 6},
                "lights": [{"kind": "ambient", "spectrum": "constant:1", "radiance": 0.5}],
                "camera": {"position": [0, 1, 4], "look_at": [0, 0, 0], "resolution": [12, 8],
                           "samples": 2, "seed": 1},
                "materials": [{"name": "g", "kind": "dielectric", "ior": 1.0,
                               "roughness": alpha, "transmittance": 0.5},
                              {"name": "f", "diffuse": 0.5}],
                "objects": [{"kind": "sphere", "center": [0, 0, 0], "radius": 0.6,
                             "material": "g"},
                            {"kind": "plane", "point": [0, -0.6, 0], "normal": [0, 1, 0],
                             "material": "f"}],
            }
        )  # fmt: skip
        return sp.render(scene, ("spectral", "rgb"), progress=False).images

    rough, ideal = render(0.4), render(0.0)
    assert float(ideal["spectral"].mean()) > 0
    for model in ("spectral", "rgb"):
        np.testing.assert_array_equal(rough[model], ideal[model])


def test_bench_rough_measures_rough_glass(capsys):
    import sys
    from pathlib import Path

    scripts = str(Path(__file__).resolve().parent.parent / "scripts")
    if scripts not in sys.path:
        sys.path.insert(0, scripts)
    import bench_rough

    found = bench_rough.scenes((16, 10), 1, "rough_glass")
    assert {m.roughness for m in found["smooth"].materials} == {0.0}
    assert {m.roughness for m in found["rough"].materials} == {0.0, 0.02, 0.1, 0.3}
    hits, glass, rough = bench_rough.counts(found["rough"])
    assert 0 < rough == glass < hits
    assert bench_rough.counts(found["smooth"])[2] == 0
    argv = ["--scene", "rough_glass", "--resolution", "16x10", "--spp", "1", "--repeat", "1"]
    assert bench_rough.main(argv) == 0
    out = capsys.readouterr().out
    assert "rough_glass at 16x10" in out and "time per sample rough / smooth" in out
