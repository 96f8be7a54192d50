"""The dispersion experiment: its analytic slit columns against the SCHOTT
reference deviations and an independent 2-D trace by angles; its rendered part where the
whitted integrator is there."""

from __future__ import annotations

import importlib
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import spectral as sp
from spectral.optics import D_LINE_NM, parse_ior

SCRIPTS = Path(__file__).resolve().parent.parent / "scripts"


def script(name: str):
    if str(SCRIPTS) not in sys.path:
        sys.path.insert(0, str(SCRIPTS))
    return importlib.import_module(name)


@pytest.fixture(scope="module")
def exp():
    return script("exp_dispersion")


def test_the_camera_meets_the_prism_at_the_d_lines_minimum_deviation(exp):
    """The N-BK7 figures: incidence 49.323°, deviation 38.647° at 587.56 nm, and
    through the same geometry 39.896° at 400 nm and 38.319° at 700 nm."""
    geometry = exp.prism_geometry("N-BK7")
    assert geometry["incidence_deg"] == pytest.approx(49.323, abs=5e-4)
    assert geometry["deviation_d_deg"] == pytest.approx(38.647, abs=5e-4)
    deviations = exp.deviations_deg(geometry, [400.0, 587.56, 700.0])
    np.testing.assert_allclose(deviations, [39.896, 38.647, 38.319], atol=5e-4)
    # N-SF11 (n_d = 1.78472): minimum deviation 2·asin(n_d/2) − 60°.
    sf11 = exp.prism_geometry("N-SF11")
    assert sf11["n_d"] == pytest.approx(1.78472, abs=1e-5)
    expected = 2 * math.degrees(math.asin(sf11["n_d"] / 2)) - 60
    assert sf11["deviation_d_deg"] == pytest.approx(expected, abs=1e-9)


def _columns_by_angles(exp, geometry, wavelength_nm: float) -> float:
    """The slit's column at one wavelength, traced in the prism's 2-D cross-section by
    angles (scalar Snell's law, line intersections), independently of the vector code."""
    glass = parse_ior(geometry["glass"])
    n = float(glass.n(wavelength_nm))
    w = geometry["resolution"][0]
    fx, fy = geometry["camera_forward"][:2]
    right = np.array([fy, -fx])  # forward × up with up = +z
    position = np.array(geometry["camera_position"][:2])
    heading = math.atan2(fy, fx)
    root3 = math.sqrt(3.0)
    apex = np.array([0.0, root3])
    # Entry face: from (−1, 0) up to the apex, its outward normal at 150°; exit face at 30°.
    entry_normal, exit_normal = math.radians(150.0), math.radians(30.0)

    def meet(point, angle, face_point, face_normal):
        d = np.array([math.cos(angle), math.sin(angle)])
        nrm = np.array([math.cos(face_normal), math.sin(face_normal)])
        t = ((face_point - point) @ nrm) / (d @ nrm)
        return point + t * d

    def snell(angle, face_normal, n1, n2):
        # Angles from the normal on the side the ray goes to: n1 sin θ1 = n2 sin θ2.
        ahead = face_normal if math.cos(angle - face_normal) > 0 else face_normal + math.pi
        incidence = math.atan2(math.sin(angle - ahead), math.cos(angle - ahead))
        return ahead + math.asin(n1 / n2 * math.sin(incidence))

    centre = np.array(geometry["slit_centre"][:2])
    ex, ey = geometry["exit_direction"][:2]
    axis = np.array([ey, -ex]) * -1.0  # z × exit direction
    offsets = []
    for col in (0.25 * w, 0.75 * w):  # two columns: the landing point is affine in them
        u = (2.0 * (col + 0.5) / w - 1.0) * exp.VIEW_WIDTH / 2.0
        start = position + u * right
        p1 = meet(start, heading, apex, entry_normal)
        a1 = snell(heading, entry_normal, 1.0, n)
        p2 = meet(p1, a1, apex, exit_normal)
        a2 = snell(a1, exit_normal, n, 1.0)
        p3 = meet(p2, a2, centre, math.atan2(ey, ex))
        offsets.append((p3 - centre) @ axis)
    s0, s1 = offsets
    return 0.25 * w + (0.5 * w) * s0 / (s0 - s1)


@pytest.mark.parametrize("glass", ["N-BK7", "N-SF11"])
def test_analytic_columns_agree_with_a_trace_by_angles(exp, glass):
    geometry = exp.prism_geometry(glass)
    wavelengths = [400.0, 486.13, D_LINE_NM, 656.27, 700.0]
    columns = exp.analytic_columns(geometry, wavelengths)
    by_angles = [_columns_by_angles(exp, geometry, wl) for wl in wavelengths]
    np.testing.assert_allclose(columns, by_angles, atol=1e-6)
    # The d line lands on the middle of the image (the camera aims its central ray there),
    # and shorter wavelengths, deviated more, land further to the left.
    assert columns[2] == pytest.approx((geometry["resolution"][0] - 1) / 2, abs=1e-6)
    assert np.all(np.diff(columns) > 0)


def test_the_spread_is_larger_for_the_dense_flint_and_at_minimum_deviation_pixels_keep_size(
    exp,
):
    bk7, sf11 = exp.prism_geometry("N-BK7"), exp.prism_geometry("N-SF11")
    spread_bk7, spread_sf11 = exp.lateral_spread(bk7), exp.lateral_spread(sf11)
    assert 15 < spread_bk7 < 25 and 140 < spread_sf11 < 180
    # Angular spreads 1.577° (N-BK7) and about 10.7° (N-SF11).
    bk7_angles = exp.deviations_deg(bk7, [400.0, 700.0])
    assert bk7_angles[0] - bk7_angles[1] == pytest.approx(1.577, abs=1e-3)
    # At minimum deviation the beam keeps its width: one column moves the d-line landing
    # point by one pixel's width on the slit's plane.
    offsets = exp.slit_offsets(bk7, [587.56])[:, 0]
    middle = offsets[150:250]
    np.testing.assert_allclose(-np.diff(middle), bk7["pixel"], rtol=1e-6)
    # Twice the slit distance: the wavelength-dependent part of the spread doubles.
    near, far = (exp.lateral_spread(exp.prism_geometry("N-BK7", distance=d)) for d in (1.0, 2.0))
    assert far - spread_bk7 == pytest.approx(spread_bk7 - near, rel=1e-3)


def test_the_rendered_slit_lands_where_the_analytic_columns_say(exp, tmp_path):
    """The reduced run (200×4 pixels, 4 samples, 20 nm): the whitted integrator's slit
    image per band against the analytic column, for both glasses; the RGB model (one index,
    n_d) draws the slit once, where the d line lands."""
    summary = exp.run(tmp_path, small=True, workers=1, progress=False)
    for name in ("dispersion.png", "dispersion.csv", "dispersion.json"):
        assert (tmp_path / name).stat().st_size > 0
    glasses = summary["glasses"]
    for glass, entry in glasses.items():
        assert entry["max_error_px"] < 0.2, glass
        assert entry["spread_rendered_px"] == pytest.approx(entry["spread_analytic_px"], abs=0.2)
        assert len(entry["wavelengths_nm"]) == 16
    assert glasses["N-SF11"]["spread_analytic_px"] > 7 * glasses["N-BK7"]["spread_analytic_px"]
    # Dispersion is what the RGB model misses: the flint differs more.
    flint, crown = (glasses[g]["delta_e_prism"]["mean"] for g in ("N-SF11", "N-BK7"))
    assert flint > crown > 1


def test_the_rgb_model_draws_the_slit_at_the_d_line(exp):
    geometry = exp.prism_geometry("N-BK7", (120, 2))
    scenes = sp.example_scene_path("colorchecker").parent
    scene = exp.scene_dict(geometry, 4, "400:700:50")
    task = {"glass": "N-BK7", "scene": scene, "source": "<test>", "base_dir": scenes}
    result = exp.render_glass(task)
    green = result["rgb"][..., 1].astype(np.float64).sum(axis=0)
    centroid = (np.arange(green.size) @ green) / green.sum()
    assert centroid == pytest.approx(exp.analytic_columns(geometry, [D_LINE_NM])[0], abs=0.15)
    # The spectral model's bands spread out on both sides of it.
    columns = exp.measured_columns(result["column_spectra"])
    assert columns[0] < centroid - 3 < centroid + 1 < columns[-1]


@pytest.mark.parametrize("glass", ["N-BK7", "N-SF11"])
def test_analytic_landing_points_agree_with_trace_ray(exp, glass):
    """The whitted integrator's single-ray API through the experiment's own scene: the
    path refracts into and out of the prism and lands where the analytic trace says."""
    geometry = exp.prism_geometry(glass)
    scene = sp.scene_from_dict(exp.scene_dict(geometry, 1, "400:700:50"), "<test>",
                               sp.example_scene_path("prism").parent)  # fmt: skip
    camera = scene.camera
    row = camera.height_px // 2
    origins, directions = camera.rays(row, row + 1)
    wavelengths = [400.0, 550.0, 700.0]
    offsets = exp.slit_offsets(geometry, wavelengths)
    centre, facing = np.array(geometry["slit_centre"]), np.array(geometry["exit_direction"])
    for column in (120, 200, 260):
        for i, wl in enumerate(wavelengths):
            path = sp.trace_ray(scene, origins[column], directions[column], wl)
            assert [e.event for e in path.events[:2]] == ["refract", "refract"]
            start, heading = path.vertices[1], path.directions[2]
            t = ((centre - start) @ facing) / (heading @ facing)
            landing = (start + t * heading - centre) @ exp.slit_axis(geometry)
            # Within the integrator's self-intersection offsets (1e-5 units: 0.004 px).
            assert landing == pytest.approx(offsets[column, i], abs=1e-5)
