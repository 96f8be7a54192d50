"""Shadow rays through free-standing thin films: a floor under a soap film receives the
light times the film's transmittance 1 − R(λ, θ) per channel (Airy's R, straight from
:func:`spectral.optics.thin_film.thin_film_reflectance`), the product of both crossings
under a bubble, in the whitted and path integrators, numpy and compiled; an area light
seen through a film is estimated without bias by next-event estimation and BSDF sampling
weighted by MIS (against a quadrature over the light); and the shadow walk's compiled
twin equals its numpy reference."""

from __future__ import annotations

import numpy as np
import pytest

import spectral as sp
from spectral.optics.thin_film import thin_film_reflectance
from spectral.renderer import path, whitted
from spectral.renderer.path_compiled import trace_samples_compiled
from spectral.renderer.raycast import scene_epsilon
from spectral.renderer.shadows import has_films
from spectral.rgbmodel.specular import channel_wavelengths
from spectral.scene.camera import pass_sample_ids

N_FILM = 1.33
LIGHT = np.array([0.3, 3.0, 0.2])  # the point light (world units)


@pytest.fixture(autouse=True)
def compiled_engine(monkeypatch):
    """Both path backends trace through the compiled engine's hits (as in
    tests/test_path_kernel.py), so that they meet the same films."""
    monkeypatch.setenv("SPECTRAL_BACKEND", "compiled")


def film_scene(objects, lights, integrator="whitted", max_depth=2, materials=()):
    """A white Lambertian floor (kd 0.8) and ``objects`` of the soap film (n = 1.33) under
    ``lights``, physical shading, 400–700 nm in 20 nm bands."""
    return sp.scene_from_dict(
        {
            "settings": {"shading": "physical", "integrator": integrator, "grid": "400:700:20",
                         "shadows": True, "max_depth": max_depth},
            "camera": {"position": [0, 0.5, 4], "look_at": [0, 0, 0], "resolution": [4, 4],
                       "samples": 1},
            "lights": lights,
            "materials": [
                {"name": "floor", "diffuse": 0.8, "specular": 0.0},
                {"name": "soap", "kind": "thin_film",
                 "film": {"thickness_nm": {"gradient": [200, 800], "from": [0, 2, 0],
                                           "to": [0, 1, 0]}, "ior": N_FILM}},
                {"name": "flat soap", "kind": "thin_film",
                 "film": {"thickness_nm": 400, "ior": N_FILM}},
                *materials,
            ],
            "objects": list(objects),
        }
    )  # fmt: skip


POINT_LIGHT = [{"kind": "point", "position": LIGHT.tolist(), "spectrum": "cie:D65",
                "intensity": 10}]  # fmt: skip
FLOOR = {"kind": "plane", "point": [0, 0, 0], "normal": [0, 1, 0], "material": "floor"}
SHEET = {"kind": "rectangle", "center": [0, 1.5, 0], "normal": [0, 1, 0], "up": [0, 0, 1],
         "size": [6, 6], "material": "flat soap"}  # fmt: skip
BUBBLE = {"kind": "sphere", "center": [0, 1.5, 0], "radius": 0.5, "material": "soap"}
POINTS = np.array([[0.0, 0.0, 0.0], [0.12, 0.0, -0.08], [-0.15, 0.0, 0.1], [0.05, 0.0, 0.15]])


def patches(points, size=0.02):
    """Tiny floor squares at ``points``: light the bubble reflects down misses them, so a
    path's light at them is their next-event estimation alone, exactly."""
    return [{"kind": "rectangle", "center": p.tolist(), "normal": [0, 1, 0], "up": [0, 0, 1],
             "size": [size, size], "material": "floor"} for p in points]  # fmt: skip


def down_at(points):
    """Rays from just above each floor point straight down onto it (below any film)."""
    o = points + np.array([0.0, 0.5, 0.0])
    return o, np.tile([0.0, -1.0, 0.0], (len(points), 1))


def whitted_radiance(scene, points):
    """{model: radiance (n, C)} of the rays :func:`down_at` ``points`` by whitted."""
    o, d = down_at(points)
    eps = scene_epsilon(scene, scene.camera)
    projection = scene.projection()
    out = {}
    for model in ("spectral", "rgb"):
        channels = whitted.model_channels(scene, model, projection)
        out[model] = whitted.trace_paths(scene, o, d, channels, eps)
    return out


def path_radiance(scene, points, backend, samples=1):
    """{model: mean radiance (n, C)} of ``samples`` paths per ray :func:`down_at`
    ``points`` on ``backend`` ("numpy" or "compiled")."""
    setup = path.path_setup(scene, ("spectral", "rgb"), None, False, scene.camera)
    o, d = down_at(points)
    o, d = np.repeat(o, samples, axis=0), np.repeat(d, samples, axis=0)
    per = min(samples, 1024)  # a pixel's most samples: more as further "pixels" of a point
    sample = pass_sample_ids(np.arange(len(points) * (samples // per)), 0, per).ravel()
    trace = path.trace_samples_numpy if backend == "numpy" else trace_samples_compiled
    _, radiance = trace(setup, o, d, sample)
    radiance = radiance.reshape(len(points), samples, -1).mean(axis=1)
    return {model: radiance[:, columns] for model, columns in setup.columns.items()}


def wavelengths(scene):
    """Each model's channel wavelengths (nm): the bands, and the RGB model's three."""
    return {"spectral": scene.grid.wavelengths, "rgb": channel_wavelengths(scene.projection())}


def crossings(scene, start, end, film):
    """The cosines and film thicknesses (nm) where the segment start → end crosses the
    bubble ``film`` (a sphere: centre, radius) or the horizontal sheet at y = 1.5."""
    d = (end - start) / np.linalg.norm(end - start)
    if film == "sheet":
        return [(abs(d[1]), 400.0)]
    centre, radius = np.array(BUBBLE["center"]), BUBBLE["radius"]
    b = d @ (start - centre)
    c = (start - centre) @ (start - centre) - radius**2
    root = np.sqrt(b * b - c)
    material = next(m for m in scene.materials if m.name == "soap")
    out = []
    for t in (-b - root, -b + root):
        p = start + t * d
        normal = (p - centre) / radius
        out.append((abs(d @ normal), float(material.film.thickness_at(p[None])[0])))
    return out


def expected_transmittance(scene, points, film):
    """{model: Π over the crossings of 1 − R(λ_c, cos θ, thickness) (n, C)} of the shadow
    rays from ``points`` (lifted as the integrators lift them) to the point light."""
    lift = np.array([0.0, 10 * scene_epsilon(scene, scene.camera), 0.0])
    out = {}
    for model, at in wavelengths(scene).items():
        rows = []
        for p in points:
            t = np.ones(len(at))
            for cos, thickness in crossings(scene, p + lift, LIGHT, film):
                t = t * (1.0 - thin_film_reflectance(cos, at, thickness, N_FILM))
            rows.append(t)
        out[model] = np.array(rows)
    return out


def render_both(points, film_objects, floor, integrator, backend, max_depth):
    """(with the films, without them) radiance per model of the rays onto ``points``."""
    scenes = [film_scene([*floor, *objects], POINT_LIGHT, integrator, max_depth)
              for objects in (film_objects, [])]  # fmt: skip
    assert has_films(scenes[0]) and not has_films(scenes[1])
    if integrator == "whitted":
        return scenes[0], [whitted_radiance(s, points) for s in scenes]
    return scenes[0], [path_radiance(s, points, backend) for s in scenes]


CASES = [("whitted", "numpy"), ("path", "numpy"), ("path", "compiled")]


@pytest.mark.parametrize(("integrator", "backend"), CASES)
def test_a_floor_under_a_film_sheet_gets_the_light_times_one_minus_r(integrator, backend):
    """A point light above a horizontal film over a white floor: the floor's radiance is
    the unshadowed radiance times 1 − R(λ, θ) per band and per RGB channel."""
    points = np.array([[0.0, 0.0, 0.0], [0.9, 0.0, -0.4], [-1.2, 0.0, 0.7], [0.3, 0.0, 1.9]])
    scene, (film, bare) = render_both(points, [SHEET], [FLOOR], integrator, backend, 2)
    want = expected_transmittance(scene, points, "sheet")
    for model in ("spectral", "rgb"):
        assert np.all(bare[model] > 0)
        np.testing.assert_allclose(film[model] / bare[model], want[model], rtol=1e-9)
        assert np.ptp(want[model]) > 0.02  # the film's colours, not a flat factor


@pytest.mark.parametrize(("integrator", "backend"), CASES)
def test_a_bubbles_shadow_is_the_product_of_both_crossings(integrator, backend):
    """A film sphere (thickness graded from 200 nm at its top to 800 at its bottom) between
    the light and the floor: the light passes it twice, at two angles and thicknesses."""
    scene, (film, bare) = render_both(POINTS, [BUBBLE], patches(POINTS), integrator, backend, 3)
    want = expected_transmittance(scene, POINTS, "bubble")
    for model in ("spectral", "rgb"):
        np.testing.assert_allclose(film[model] / bare[model], want[model], rtol=1e-9)
        assert want[model].min() < 0.9  # two crossings: visibly filtered


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_paths_pass_no_more_films_than_max_depth_lets_them(backend):
    """A path of max_depth hits passes at most max_depth − 1 − (its vertex's depth) films
    on its way to a light, as BSDF sampling would: at max_depth 1 the floor under the
    sheet is dark, and at 2 under the bubble (two crossings needed), lit at 3."""
    sheet = film_scene([FLOOR, SHEET], POINT_LIGHT, "path", max_depth=1)
    assert not path_radiance(sheet, POINTS, backend)["spectral"].any()
    bubble = film_scene([*patches(POINTS), BUBBLE], POINT_LIGHT, "path", max_depth=2)
    assert not path_radiance(bubble, POINTS, backend)["spectral"].any()
    bubble = film_scene([*patches(POINTS), BUBBLE], POINT_LIGHT, "path", max_depth=3)
    assert path_radiance(bubble, POINTS, backend)["spectral"].min() > 0


def test_a_directional_light_through_the_sheet():
    """A directional light (no sampled path ever finds it: only shadow rays carry it)
    straight down through the sheet: 1 − R at normal incidence, whitted and path alike."""
    light = [{"kind": "directional", "direction": [0, 1, 0], "spectrum": "cie:D65",
              "irradiance": 2}]  # fmt: skip
    points = POINTS[:2]
    want = 1.0 - thin_film_reflectance(1.0, wavelengths(film_scene([], light))["spectral"],
                                       400.0, N_FILM)  # fmt: skip
    for integrator in ("whitted", "path"):
        seen = []
        for objects in ([FLOOR, SHEET], [FLOOR]):
            scene = film_scene(objects, light, integrator)
            if integrator == "whitted":
                seen.append(whitted_radiance(scene, points)["spectral"])
            else:
                seen.append(path_radiance(scene, points, "compiled")["spectral"])
        np.testing.assert_allclose(seen[0] / seen[1], np.tile(want, (2, 1)), rtol=1e-9)


# --- an area light through a film: MIS without bias -----------------------------------------

PANEL = {"name": "panel", "diffuse": 0.0, "specular": 0.0, "emission": "cie:D65",
         "radiance": 4}  # fmt: skip
PANEL_OBJECT = {"kind": "rectangle", "center": [0, 3, 0], "normal": [0, -1, 0], "up": [0, 0, 1],
                "size": [1.2, 0.8], "material": "panel"}  # fmt: skip


def quadrature(scene, point, setup, n=240):
    """The floor's radiance (C,) at ``point`` under the panel seen through the sheet, by the
    midpoint rule over the panel: kd/π ∫ Le (1 − R(λ, θ)) cos θ_p cos θ_l / r² dA."""
    w, h = PANEL_OBJECT["size"]
    x = (np.arange(n) + 0.5) / n * w - w / 2
    z = (np.arange(n) + 0.5) / n * h - h / 2
    gx, gz = np.meshgrid(x, z)
    y = np.stack([gx.ravel(), np.full(gx.size, 3.0), gz.ravel()], axis=1)
    to = y - point
    r = np.linalg.norm(to, axis=1)
    cos = to[:, 1] / r  # at the floor, at the panel and at the (horizontal) sheet alike
    g = cos * cos / r**2 * (w * h / n**2)
    t = 1.0 - thin_film_reflectance(cos[:, None], setup.tables.wavelength, 400.0, N_FILM)
    m_floor = next(i for i, m in enumerate(scene.materials) if m.name == "floor")
    m_panel = next(i for i, m in enumerate(scene.materials) if m.name == "panel")
    le = setup.tables.emission[m_panel]
    return setup.tables.diffuse[m_floor] / np.pi * le * (g[:, None] * t).sum(axis=0)


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_an_area_light_through_a_film_is_estimated_without_bias(backend):
    """An area light above the sheet: next-event estimation passes the film, BSDF sampling
    passes it straight on and finds the light, the two weighted by the power heuristic with
    the floor's pdf (the film a null interface for MIS). Their sum equals the quadrature
    over the light of Le·(1 − R)·G per band and RGB channel, to within noise (2e-3; it
    lands within 1e-4). Were the pass a delta event (MIS weight 1 for BSDF sampling beside
    a passing shadow ray) the light would be counted about twice; were the light's pdf
    taken from the film's crossing rather than the floor, 1.2–1.6 % too much."""
    scene = film_scene([FLOOR, SHEET, PANEL_OBJECT], [], "path", 2, materials=[PANEL])
    points = np.array([[0.0, 0.0, 0.0], [0.7, 0.0, -0.5]])
    setup = path.path_setup(scene, ("spectral", "rgb"), None, False, scene.camera)
    want = np.array([quadrature(scene, p, setup) for p in points])
    got = path_radiance(scene, points, backend, samples=4096)
    for model, columns in setup.columns.items():
        ratio = got[model] / want[:, columns]
        assert np.abs(ratio - 1.0).max() < 2e-3, (model, ratio.min(), ratio.max())
