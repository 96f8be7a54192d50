"""Rough conductors (``roughness = α`` on a conductor: GGX microfacets, the one Fresnel of
spectral.optics per band): the loader's checks, and the path integrator's physics."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import errors_towards_ideal, run_cli

import spectral as sp
from spectral.errors import SpectralError

# --- the scene file -------------------------------------------------------------------------


def test_roughness_is_read_on_a_conductor():
    scene = sp.scene_from_dict(
        {"materials": [{"name": "g", "kind": "conductor", "ior": "Au", "roughness": 0.2},
                       {"name": "s", "kind": "conductor", "ior": "Ag"}]}
    )  # fmt: skip
    assert [m.roughness for m in scene.materials] == [0.2, 0.0]


GOLD = 'kind = "conductor"\nior = "Au"\n'
ROUGHNESS_ERRORS = [
    (GOLD + "roughness = 1.5", "key 'roughness': expected a number <= 1"),
    (GOLD + "roughness = -0.1", "key 'roughness': expected a number >= 0"),
    (GOLD + "roughness = nan", "key 'roughness': expected a finite number"),
    (GOLD + "roughness = inf", "key 'roughness': expected a finite number"),
    (GOLD + 'roughness = "rough"', "key 'roughness': expected a number, found 'rough'"),
    ('kind = "mirror"\nroughness = 0.2',
     "key 'roughness': only a conductor or a dielectric takes a roughness (GGX α), not a "
     "mirror"),
    ('kind = "thin_film"\nfilm = { thickness_nm = 300, ior = 1.33 }\nroughness = 0.2',
     "key 'roughness': only a conductor or a dielectric takes a roughness (GGX α), not a "
     "thin_film"),
    ('diffuse = 0.5\nroughness = 0.2',
     "key 'roughness': only a conductor or a dielectric takes a roughness (GGX α), not a "
     "phong; a Phong material's lobe width is its exponent"),
]  # fmt: skip


@pytest.mark.parametrize(
    ("keys", "message"), ROUGHNESS_ERRORS, ids=[m for _, m in ROUGHNESS_ERRORS]
)
def test_roughness_errors_name_the_file_material_and_key_and_exit_2(tmp_path, keys, message):
    scene = tmp_path / "bad.toml"
    scene.write_text(
        '[camera]\nresolution = [4, 3]\n[[lights]]\nkind = "directional"\ndirection = [0, 1, 0]\n'
        f'[[materials]]\nname = "m"\n{keys}\n'
    )
    out = tmp_path / "out"
    out.mkdir()
    done = run_cli("render", scene, "--out", out / "img.exr")
    assert done.returncode == 2
    assert f"{scene}: [[materials]] #1 ('m'): {message}" in done.stderr
    assert list(out.iterdir()) == []


def test_roughness_on_a_checker_material_is_refused():
    with pytest.raises(SpectralError, match=r"\[\[materials\]\] #1 \('c'\): key 'roughness'"):
        sp.scene_from_dict(
            {"materials": [{"name": "c", "roughness": 0.1,
                            "diffuse": {"checker": ["constant:0.9", "constant:0.1"]}}]}
        )  # fmt: skip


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


def metal_csv(tmp_path, name: str, n: float, k: float) -> str:
    """A conductor's index table with one n + ik at every wavelength (a grey metal)."""
    file = tmp_path / f"{name}.csv"
    file.write_text(f"wavelength_nm,n,k\n300,{n},{k}\n900,{n},{k}\n", encoding="utf-8")
    return str(file)


def sphere_in_environment(ior, roughness, samples, resolution=24, grid="400:700:20"):
    """A conductor sphere of radius 1 seen head-on by an orthographic camera 2.2 wide, in a
    uniform environment of radiance 1 per nm (an ambient light, which camera rays that
    miss see too)."""
    return sp.scene_from_dict(
        {
            "settings": {"shading": "physical", "integrator": "path", "grid": grid,
                         "max_depth": 4},
            "lights": [{"kind": "ambient", "spectrum": "constant:1"}],
            "camera": {"kind": "orthographic", "position": [0, 0, 5], "look_at": [0, 0, 0],
                       "width": 2.2, "resolution": [resolution, resolution],
                       "samples": samples, "seed": 7},
            "materials": [{"name": "metal", "kind": "conductor", "ior": ior,
                           "roughness": roughness}],
            "objects": [{"kind": "sphere", "center": [0, 0, 0], "radius": 1.0,
                         "material": "metal"}],
        }
    )  # fmt: skip


def in_environment(scene, result) -> tuple[np.ndarray, np.ndarray]:
    """The render's spectra (H, W, Nλ) and RGB-model image (H, W, 3) over the environment's
    radiance (each model's own): the share of it each pixel returns."""
    from spectral.renderer.path import path_tables

    spectral = path_tables(scene, "spectral", scene.projection()).environment
    rgb = path_tables(scene, "rgb", scene.projection()).environment
    return result.spectra / spectral, result.images["rgb"] / rgb


def pixel_cosines(resolution: int, width: float = 2.2) -> np.ndarray:
    """cos θo = n·ωo at each pixel centre of :func:`sphere_in_environment`'s view (NaN off
    the sphere)."""
    x = (np.arange(resolution) + 0.5) / resolution * width - width / 2
    xx, yy = np.meshgrid(x, -x)
    r2 = xx * xx + yy * yy
    with np.errstate(invalid="ignore"):
        return np.where(r2 < 1.0, np.sqrt(1.0 - r2), np.nan)


def directional_albedo(mu, alpha, fresnel=None, n_theta=800, n_phi=256):
    """∫ F(ωo·h) D(h) G₂(ωi, ωo) / (4 cos θo) dωi over the upper hemisphere (the albedo of
    the rough lobe seen at cos θo = ``mu``), by midpoint quadrature over the sphere in
    (cos θ, φ) about the mirror direction, fine near it (cos θ = 1 − s², s in (0, √2)), the
    directions below the surface left out; ``fresnel(cos)`` (N,) → (N, B), or 1. Returns
    (B,) (or a number)."""
    from spectral.renderer import microfacet as mf

    ds = np.sqrt(2.0) / n_theta
    s = (np.arange(n_theta) + 0.5) * ds
    cos_t, dmu = 1 - s * s, 2 * s * ds
    phi = (np.arange(n_phi) + 0.5) / n_phi * 2 * np.pi
    # about the mirror direction: the lobe's peak sits at the quadrature's fine pole
    c, p = np.meshgrid(cos_t, phi, indexing="ij")
    sin = np.sqrt(1 - c * c)
    local = np.stack([sin * np.cos(p), sin * np.sin(p), c], axis=-1).reshape(-1, 3)
    dw = (dmu[:, None] * np.full(n_phi, 2 * np.pi / n_phi)).reshape(-1)
    wo = np.array([np.sqrt(1 - mu * mu), 0.0, mu])
    mirror = np.array([-wo[0], 0.0, wo[2]])
    # a frame about the mirror direction (t, b, mirror)
    t = np.array([mirror[2], 0.0, -mirror[0]])
    b = np.cross(mirror, t)
    wi = local[:, :1] * t + local[:, 1:2] * b + local[:, 2:] * mirror
    up = wi[:, 2] > 0
    wi, dw = wi[up], dw[up]
    lobe = mf.reflection_lobe(wi, wo, alpha, alpha) * wi[:, 2] * dw
    if fresnel is None:
        return float(lobe.sum())
    h = mf.half_vector(wi, wo)
    return (lobe[:, None] * fresnel((h @ wo)[:, None])).sum(axis=0)


def albedo_at(mu: np.ndarray, albedo) -> np.ndarray:
    """``albedo(μ)`` (a number, or (B,)) at each of ``mu`` (P,) in [0.3, 1], interpolated
    linearly between 36 nodes (the albedo is smooth in μ there): (P,) or (P, B)."""
    nodes = np.linspace(0.3, 1.0, 36)
    table = np.array([albedo(m) for m in nodes])
    if table.ndim == 1:
        return np.interp(mu, nodes, table)
    return np.stack([np.interp(mu, nodes, table[:, b]) for b in range(table.shape[1])], axis=-1)


def test_the_quadrature_integrates_the_lobe():
    """The albedo quadrature against the sampler's own estimate E[G₂/G₁] (independent
    arithmetic), at a sharp and a broad lobe, near normal and grazing views."""
    from spectral.renderer import microfacet as mf

    rng = np.random.default_rng(8)
    for alpha in (0.05, 0.6):
        for mu in (0.95, 0.3):
            wo = np.array([np.sqrt(1 - mu * mu), 0.0, mu])
            m = mf.sample_visible_normal(wo, rng.random(400_000), rng.random(400_000), alpha,
                                         alpha)  # fmt: skip
            wi = mf.reflect_about(wo, m)
            estimate = mf.reflection_weight(wi, wo, alpha, alpha).mean()
            assert directional_albedo(mu, alpha) == pytest.approx(estimate, abs=2e-3)


def test_small_roughness_tends_to_the_ideal_conductor(tmp_path, compiled):
    """A gold sphere and a copper floor lit by an area light and an environment (no point
    lights: an ideal conductor never shows them, a rough one shows a highlight of their
    full power however small α): the image's mean absolute difference from the ideal
    conductors' image, on the same random numbers, falls with α, to 1 % of the image's
    mean at α = 0.0003 in both models (what is left is the reflected panel's edges, 2·10⁴
    times the image's mean, which a sample crosses with a probability that falls as α);
    α below MIN_ROUGHNESS is the ideal conductor exactly."""
    materials = lambda alpha: [  # noqa: E731
        {"name": "gold", "kind": "conductor", "ior": "Au", "roughness": alpha},
        {"name": "copper", "kind": "conductor", "ior": "Cu", "roughness": alpha},
    ]
    objects = [
        {"kind": "sphere", "center": [0, 0, 0], "radius": 0.8, "material": "gold"},
        {"kind": "plane", "point": [0, -0.8, 0], "normal": [0, 1, 0], "material": "copper"},
    ]
    errors, rgb_error, exact = errors_towards_ideal(materials, objects, max_depth=4)
    assert errors == sorted(errors, reverse=True), errors
    assert errors[0] > 0.1 and errors[-2] < 0.03 and errors[-1] < 0.01, errors
    assert rgb_error < 0.01
    assert exact


ALPHAS = (0.05, 0.2, 0.5, 1.0)


@pytest.mark.parametrize("alpha", ALPHAS)
def test_a_perfect_rough_reflector_in_a_white_furnace_loses_only_single_scattering(
    tmp_path, alpha, compiled
):
    """F = 1 (n + ik = 0.001 + 1000i: R > 1 − 1e-6 at every angle) in a uniform
    environment of radiance 1: each sample returns G₂/G₁ ≤ 1 of it, so no pixel exceeds 1
    in any band or model; the mean over the sphere's inside is the lobe's albedo (the
    quadrature at each pixel's view angle), near 1 at α = 0.05 and below it as α grows,
    the light that GGX's single-scattering lobe loses (multiple scattering between
    microfacets is not modelled: Kulla & Conty 2017 find GGX losing up to 60 % at α = 1;
    here more than half of it, over these view angles)."""
    ior = metal_csv(tmp_path, "perfect", 0.001, 1000.0)
    resolution = 24
    scene = sphere_in_environment(ior, alpha, samples=64, resolution=resolution)
    result = sp.render(scene, ("spectral", "rgb"), keep_spectra=True, progress=False)
    spectra, rgb = in_environment(scene, result)
    assert spectra.max() <= 1.0 + 1e-6 and rgb.max() <= 1.0 + 1e-6  # float32 images
    mu = pixel_cosines(resolution)
    inside = mu > 0.3
    seen = spectra[inside].mean(axis=1)
    want = albedo_at(mu[inside], lambda m: directional_albedo(m, alpha))
    assert float(seen.mean()) == pytest.approx(float(want.mean()), abs=3e-3)
    if alpha == 0.05:
        assert float(seen.mean()) > 0.99
    if alpha == 1.0:
        assert 0.3 < float(seen.mean()) < 0.5
    np.testing.assert_allclose(spectra[inside], seen[:, None] + 0 * spectra[inside], rtol=1e-6)
    np.testing.assert_allclose(rgb[inside], seen[:, None] + 0 * rgb[inside], rtol=1e-6)


def test_a_rough_gold_sphere_returns_its_directional_albedo_per_band(compiled):
    """Rough gold (α = 0.3) in a uniform environment: each band's radiance over the sphere
    is gold's directional albedo ∫ F(ωo·h) D G₂ / (4 cos θo) dωi with F the Fresnel
    reflectance of Au's n + ik at that band, integrated numerically here at each pixel's
    view angle; and the RGB model's channels the same with F at the channels'
    wavelengths."""
    from spectral import optics
    from spectral.rgbmodel.specular import channel_wavelengths

    resolution, alpha = 16, 0.3
    scene = sphere_in_environment("Au", alpha, samples=256, resolution=resolution)
    result = sp.render(scene, ("spectral", "rgb"), keep_spectra=True, progress=False)
    gold = scene.materials[0].ior
    wl = scene.grid.wavelengths
    n, k = gold.nk(wl)
    mu = pixel_cosines(resolution)
    inside = mu > 0.3

    def gold_albedo(n, k):
        def fresnel(c):
            return optics.fresnel_conductor(c, n, k)

        return lambda m: directional_albedo(m, alpha, fresnel, n_theta=400, n_phi=128)

    want = albedo_at(mu[inside], gold_albedo(n, k))
    spectra, rgb = in_environment(scene, result)
    np.testing.assert_allclose(spectra[inside].mean(axis=0), want.mean(axis=0), rtol=5e-3)
    assert np.ptp(want.mean(axis=0)) > 0.4  # gold: dark blue, bright red
    # the RGB model: F at its three wavelengths, projected as the model does
    at = channel_wavelengths(scene.projection())
    n3, k3 = gold.nk(at)
    rgb_want = albedo_at(mu[inside], gold_albedo(n3, k3))
    np.testing.assert_allclose(rgb[inside].mean(axis=0), rgb_want.mean(axis=0), rtol=5e-3)


def test_both_models_ride_the_same_paths_on_a_neutral_scene(tmp_path, path_backend):
    """Grey rough metals (one n + ik at every wavelength), a grey floor, flat light
    spectra: F and every reflectance the same in each channel, so the RGB model's image is
    the spectral model's projected, pixel for pixel to rounding, only if both follow the
    same directions and weights (a noisy difference would be a path of their own)."""
    grey = metal_csv(tmp_path, "grey", 0.8, 3.0)
    scene = sp.scene_from_dict(
        {
            "settings": {"shading": "physical", "integrator": "path", "grid": "400:700:20",
                         "max_depth": 5},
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
                {"name": "rough", "kind": "conductor", "ior": grey, "roughness": 0.3},
                {"name": "glossy", "kind": "conductor", "ior": grey, "roughness": 0.08},
                {"name": "panel", "diffuse": 0.0, "specular": 0.0, "emission": "constant:1",
                 "radiance": 5},
                {"name": "floor", "diffuse": 0.5, "specular": 0.1, "exponent": 10},
            ],
            "objects": [
                {"kind": "sphere", "center": [-0.6, 0, 0], "radius": 0.6, "material": "rough"},
                {"kind": "sphere", "center": [0.7, 0, 0.2], "radius": 0.5, "material": "glossy"},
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


# --- whitted: the highlights of the delta lights ------------------------------------------


def plane_under_a_directional_light(alpha, integrator="whitted", shading="physical",
                                    ior="Au", **settings):  # fmt: skip
    """A rough conductor plane (normal +z) seen straight down by an orthographic camera,
    lit by one directional light 40° from the normal, against black: every pixel the same
    highlight (the view and the light are the same at every point)."""
    return sp.scene_from_dict(
        {
            "settings": {"shading": shading, "integrator": integrator, "grid": "400:700:20",
                         "max_depth": 1, **settings},
            "lights": [{"kind": "directional", "spectrum": "cie:D65",
                        "direction": [np.sin(np.radians(40)), 0, np.cos(np.radians(40))]}],
            "camera": {"kind": "orthographic", "position": [0, 0, 5], "look_at": [0, 0, 0],
                       "width": 2.0, "resolution": [4, 4]},
            "materials": [{"name": "metal", "kind": "conductor", "ior": ior,
                           "roughness": alpha}],
            "objects": [{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1],
                         "material": "metal"}],
        }
    )  # fmt: skip


def highlight_by_hand(scene, alpha, wavelengths):
    """E · F(ωo·h) · D(h) G₂ / (4 cos θo) at ``wavelengths``, from the microfacet module's
    local-frame functions and the one Fresnel: the plane's radiance per band."""
    from spectral import optics
    from spectral.renderer import microfacet as mf
    from spectral.rgbmodel.inputs import prepare

    scene = prepare(scene)
    wi = scene.lights[0].direction
    wo = np.array([0.0, 0.0, 1.0])
    h = mf.half_vector(wi, wo)
    n, k = scene.materials[0].ior.nk(wavelengths)
    fresnel = optics.fresnel_conductor(float(h @ wo), n, k)
    return float(mf.reflection_lobe(wi, wo, alpha, alpha) * wi[2]) * fresnel


@pytest.mark.parametrize("alpha", [0.05, 0.2, 0.6])
def test_whitted_shows_a_rough_conductors_highlight_of_a_directional_light(alpha):
    from spectral.rgbmodel.specular import channel_wavelengths

    scene = plane_under_a_directional_light(alpha)
    result = sp.render(scene, ("spectral", "rgb"), keep_spectra=True, progress=False)
    e = scene.lights[0].spectrum.values
    want = e * highlight_by_hand(scene, alpha, scene.grid.wavelengths)
    np.testing.assert_allclose(result.spectra[1, 2], want, rtol=1e-6)  # float32 spectra
    assert np.ptp(result.spectra.reshape(-1, scene.grid.count), axis=0).max() == 0
    projection = scene.projection()
    at = channel_wavelengths(projection)
    from spectral.renderer.tables import channel_tables

    e_rgb = channel_tables(scene, "rgb", projection).light[0]
    np.testing.assert_allclose(
        result.images["rgb"][1, 2], e_rgb * highlight_by_hand(scene, alpha, at), rtol=1e-6
    )


def test_the_path_integrators_highlight_is_whitteds(path_backend):
    """One bounce, a black environment: the path integrator's next-event estimation of
    the directional light is the whole image, the same BRDF as whitted's, to rounding."""
    whitted = sp.render(plane_under_a_directional_light(0.2), ("spectral", "rgb"),
                        keep_spectra=True, progress=False)  # fmt: skip
    path = sp.render(plane_under_a_directional_light(0.2, "path"), ("spectral", "rgb"),
                     keep_spectra=True, progress=False)  # fmt: skip
    np.testing.assert_allclose(path.spectra, whitted.spectra, rtol=1e-6)
    np.testing.assert_allclose(path.images["rgb"], whitted.images["rgb"], rtol=1e-6)


def test_whitteds_classic_flavour_keeps_a_rough_metals_brightness():
    """The classic flavour's Lambert term is cos θ (π times the physical kd/π·cos θ): its
    rough conductor is π times the physical one per unit of the light (whose amount each
    flavour normalises its own way)."""
    seen = {}
    for shading in ("physical", "classic"):
        scene = plane_under_a_directional_light(0.3, shading=shading)
        result = sp.render(scene, ("spectral",), keep_spectra=True, progress=False)
        seen[shading] = result.spectra / scene.lights[0].spectrum.values
    np.testing.assert_allclose(seen["classic"], np.pi * seen["physical"], rtol=1e-6)


def test_whitted_reflects_the_scene_sharp_from_a_rough_conductor():
    """Whitted's documented approximation: a rough conductor sends on the mirror ray with
    the smooth conductor's Fresnel weight, so without delta lights its image is the ideal
    conductor's exactly; under a point light it adds the highlight, and only that."""

    def render(alpha, lights):
        scene = sp.scene_from_dict(
            {
                "settings": {"shading": "physical", "integrator": "whitted", "max_depth": 3,
                             "grid": "400:700:20", "background": "constant:0.5"},
                "lights": lights,
                "camera": {"position": [0, 0.5, 4], "look_at": [0, 0, 0], "fov": 40,
                           "resolution": [16, 12]},
                "materials": [
                    {"name": "gold", "kind": "conductor", "ior": "Au", "roughness": alpha},
                    {"name": "floor", "diffuse": {"checker": ["constant:0.8", "constant:0.1"],
                                                  "scale": 0.5}, "specular": 0.0},
                ],
                "objects": [
                    {"kind": "sphere", "center": [0, 0, 0], "radius": 0.8, "material": "gold"},
                    {"kind": "plane", "point": [0, -0.8, 0], "normal": [0, 1, 0],
                     "material": "floor"},
                ],
            }
        )  # fmt: skip
        return sp.render(scene, ("spectral",), keep_spectra=True, progress=False).spectra

    ambient = [{"kind": "ambient", "spectrum": "cie:D65", "radiance": 0.3}]
    np.testing.assert_array_equal(render(0.3, ambient), render(0.0, ambient))
    lit = [*ambient, {"kind": "point", "spectrum": "cie:A", "position": [1, 2, 3],
                      "intensity": 300}]  # fmt: skip
    rough, smooth = render(0.3, lit), render(0.0, lit)
    assert np.all(rough >= smooth - 1e-7)
    assert float((rough - smooth).max()) > 0.1 * float(smooth.max())  # a visible highlight


# --- scripts/bench_rough.py ---------------------------------------------------------------


def test_bench_rough_runs_small_and_counts_the_rough_hits(capsys):
    import sys
    from pathlib import Path

    scripts = str(Path(__file__).resolve().parent.parent / "scripts")
    if scripts not in sys.path:
        sys.path.insert(0, scripts)
    import bench_rough

    found = bench_rough.scenes((16, 10), 1)
    assert {m.roughness for m in found["smooth"].materials} == {0.0}
    assert {m.roughness for m in found["rough"].materials} == {0.0, 0.05, 0.2, 0.5}
    hits, conductors, rough = bench_rough.counts(found["rough"])
    assert 0 < rough == conductors < hits
    assert bench_rough.counts(found["smooth"])[2] == 0
    assert bench_rough.main(["--resolution", "16x10", "--spp", "1", "--repeat", "1"]) == 0
    out = capsys.readouterr().out
    assert "time per sample rough / smooth: wall" in out and "extra time per rough" in out
