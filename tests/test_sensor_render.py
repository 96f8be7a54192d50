"""The sensor as the film's exit: the camera's channel in every integrator, its
outputs and the command line."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import SENSOR_SCENE_BODY

from spectral.colorimetry.observer import xyz_weights
from spectral.renderer import film
from spectral.renderer.progressive import render_progressive
from spectral.renderer.render import render
from spectral.scene.loader import load_scene

# (scene, integrator it renders with, resolution, samples per pixel)
SCENES = {
    "direct": ("colorchecker", (40, 30), 1),
    "whitted": ("metals", (40, 30), 1),
    "path": ("cornell_box", (16, 16), 2),
}


def _scene(kind: str):
    name, (w, h), spp = SCENES[kind]
    scene = load_scene(name)
    assert scene.settings.integrator == kind
    return scene, scene.camera.with_resolution(w, h).with_samples(spp)


GAINS = np.array([2.0, 3.0, 5.0, 7.0])
"""The test exit's scale per column (so that it is no projection the film has already)."""


def _xyz_exit(scene) -> film.SensorExit:
    """An exit whose 'electrons' are the observer's X, Y, Z and whose photons are Y, each
    times its :data:`GAINS`."""
    m = xyz_weights(scene.grid, scene.settings.observer)
    return film.SensorExit(np.column_stack([m, m[:, 1]]) * GAINS)


@pytest.fixture
def xyz_sensor(monkeypatch):
    """Every render's exit is the CIE 1931 XYZ projection times :data:`GAINS` (the film's
    plumbing alone)."""
    monkeypatch.setattr(film, "sensor_exit", lambda scene, camera=None: _xyz_exit(scene))


@pytest.mark.parametrize("kind", sorted(SCENES))
def test_a_sensor_leaves_the_models_images_bit_for_bit(kind, monkeypatch):
    scene, camera = _scene(kind)
    plain = render(scene, ("spectral", "rgb"), camera=camera, progress=False)
    assert plain.photons is None
    monkeypatch.setattr(film, "sensor_exit", lambda scene, camera=None: _xyz_exit(scene))
    for models in (("spectral", "rgb"), ("rgb",)):
        seen = render(scene, models, camera=camera, progress=False)
        assert seen.photons.shape == (*camera.resolution[::-1], 4)
        assert tuple(seen.images) == models
        for model in models:
            assert np.array_equal(seen.images[model], plain.images[model]), (kind, model)
        assert np.array_equal(seen.object_id, plain.object_id)


@pytest.mark.parametrize("kind", sorted(SCENES))
def test_the_camera_channel_is_the_spectral_values_through_the_sensor(kind, xyz_sensor):
    scene, camera = _scene(kind)
    for models in (("spectral",), ("rgb",)):
        result = render(scene, models, "fast", "srgb-linear", keep_spectra=True,
                        camera=camera, progress=False)  # fmt: skip
        # The exit is a linear map of each pixel's spectrum (box filter and projection
        # commute): the photons are the kept spectra through the matrix.
        expected = np.asarray(result.spectra, dtype=np.float64) @ _xyz_exit(scene).matrix
        assert np.allclose(result.photons, expected, rtol=2e-6, atol=1e-9 * expected.max())
    # Without kept spectra (the fast paths): the observer's XYZ image itself.
    result = render(scene, ("spectral",), "fast", "xyz", camera=camera, progress=False)
    xyz = result.images["spectral"][..., [0, 1, 2, 1]] * GAINS
    assert np.allclose(result.photons, xyz, rtol=1e-6, atol=1e-7 * xyz.max())


def test_progressive_passes_carry_the_camera_channel(xyz_sensor):
    scene, camera = _scene("path")
    state = render_progressive(scene, ("spectral", "rgb"), "xyz", False, camera.with_samples(4),
                               False, pass_samples=2)  # fmt: skip
    result = state.result
    assert state.passes == 2 and tuple(result.images) == ("spectral", "rgb")
    xyz = result.images["spectral"][..., [0, 1, 2, 1]] * GAINS
    assert xyz.max() > 0
    assert np.allclose(result.photons, xyz, rtol=1e-6, atol=1e-7 * xyz.max())


def test_the_film_applies_the_fall_off_per_pixel(monkeypatch):
    scene, camera = _scene("direct")
    w, h = camera.resolution
    falloff = np.linspace(0.5, 1.0, w * h).reshape(h, w)
    on_axis = _xyz_exit(scene)
    off_axis = film.SensorExit(on_axis.matrix, falloff)
    monkeypatch.setattr(film, "sensor_exit", lambda scene, camera=None: on_axis)
    a = render(scene, ("spectral",), camera=camera, progress=False)
    monkeypatch.setattr(film, "sensor_exit", lambda scene, camera=None: off_axis)
    b = render(scene, ("spectral",), camera=camera, progress=False)
    assert np.allclose(b.photons, a.photons * falloff[..., None], rtol=1e-6)


# --- through a real [sensor] ---------------------------------------------------------------

H_PLANCK, C_LIGHT = 6.62607015e-34, 299792458.0

SCENE = (
    """
[settings]
grid = {{start = 400, stop = 700, step = 10}}
shading = "physical"
integrator = "{integrator}"
shadows = true
background = "black"
{extra_settings}

[camera]
position = [0.0, 1.2, 5.0]
look_at = [0.0, 0.5, 0.0]
fov = 40
resolution = [32, 20]
f_number = 8
exposure_s = {exposure_s}

[sensor]
sensitivities = "{sensitivities}"
cfa = "{cfa}"
full_well_e = 1e9
adc_bits = 32
"""
    + SENSOR_SCENE_BODY
)


def cie_csv(tmp_path, grid):
    """A sensitivities CSV whose photon-basis curves are x̄/λ, ȳ/λ, z̄/λ: a camera that
    counts photons with the CIE 1931 observer's energy weights (the Luther condition)."""
    from spectral.colorimetry.observer import cmfs

    bars = cmfs(grid, "cie1931")
    wl = grid.wavelengths
    rows = "\n".join(
        f"{w:g},{x / w!r},{y / w!r},{z / w!r}" for w, (x, y, z) in zip(wl, bars, strict=True)
    )
    path = tmp_path / "cie1931.csv"
    path.write_text("# Source: CIE 1931 x̄ȳz̄ over λ (a test camera)\nwavelength_nm,r,g,b\n"
                    + rows + "\n", encoding="utf-8")  # fmt: skip
    return path


def sensor_scene(tmp_path, integrator="direct", sensitivities=None, cfa="none",
                 exposure_s=0.01, extra_settings=""):  # fmt: skip
    from spectral.spectra.spectrum import WavelengthGrid

    if sensitivities is None:
        sensitivities = cie_csv(tmp_path, WavelengthGrid(400, 700, 10)).name
    path = tmp_path / f"{integrator}.toml"
    path.write_text(SCENE.format(integrator=integrator, sensitivities=sensitivities, cfa=cfa,
                                 exposure_s=exposure_s, extra_settings=extra_settings),
                    encoding="utf-8")  # fmt: skip
    return path


def photons_per_unit_radiance(grid, f_number, exposure_s, pitch_um, qe):
    """Photons per pixel per band per W·sr⁻¹·m⁻²·nm⁻¹, computed here from the definitions:
    E = π L / (4 N²), n = E · A · t · Δλ · λ / (h c), times the QE."""
    area = (pitch_um * 1e-6) ** 2
    wl_m = grid.wavelengths * 1e-9
    energy_j = np.pi / (4 * f_number**2) * area * exposure_s * grid.step
    return energy_j * wl_m / (H_PLANCK * C_LIGHT) * qe


@pytest.mark.parametrize("integrator", ["direct", "path"])
def test_a_cie_1931_sensor_reproduces_the_xyz_render_up_to_the_stated_scale(tmp_path, integrator):
    from spectral.colorimetry.observer import cmfs

    extra = "samples = 2\nmax_depth = 2" if integrator == "path" else ""
    scene = load_scene(sensor_scene(tmp_path, integrator, extra_settings=extra))
    result = render(scene, ("spectral",), "fast", "xyz", camera=scene.camera, progress=False)
    xyz = result.images["spectral"].astype(np.float64)
    assert xyz[..., 1].max() > 0
    grid = scene.grid
    sensor = scene.sensor
    bars = cmfs(grid, "cie1931")
    # The loader divides the curves by their largest sample: s_c = (cmf_c / λ) / peak.
    peak = (bars / grid.wavelengths[:, None]).max()
    k = photons_per_unit_radiance(grid, 8.0, 0.01, sensor.pixel_pitch_um, sensor.quantum_efficiency)
    # electrons_c = Σ L · k(λ) · cmf_c / (λ peak) and k(λ) ∝ λ: = K · Σ L cmf_c, and the
    # render's XYZ = Σ L cmf_c / Σ ȳ, so electrons = XYZ · K · Σ ȳ.
    scale = (k / grid.wavelengths)[0] / peak * bars[:, 1].sum()
    assert np.allclose(k / grid.wavelengths, (k / grid.wavelengths)[0], rtol=1e-12)
    electrons = result.photons[..., :3]
    assert np.allclose(electrons, xyz * scale, rtol=2e-6, atol=1e-6 * scale * xyz.max())


def test_render_writes_the_camera_files_with_the_sensor_in_their_headers(tmp_path, cli):
    from spectral.io.camera import sensor_attributes
    from spectral.io.exr import read_exr, read_exr_channels
    from spectral.sensor.optics import electron_matrix, incident_photon_weights

    path = sensor_scene(tmp_path, cfa="RGGB")
    out = tmp_path / "shot.exr"
    done = cli("render", path, "--out", out, "--spectral-exr", tmp_path / "shot.spectrum.exr",
               "--seed", "7", "--quiet")  # fmt: skip
    assert done.returncode == 0, done.stderr
    scene = load_scene(path)
    raw, attributes = read_exr_channels(tmp_path / "shot.raw.exr")
    assert set(raw) == {"RGGB", "objectId"}
    assert raw["RGGB"].shape == (20, 32)
    # Every sensor attribute round-trips exactly (numbers as their repr).
    from spectral.sensor.capture import Capture

    stub = Capture(*[None] * 4, seed=7, noise=True, white_balance=None, colour_matrix=None,
                   fit="", scale=1.0)  # fmt: skip
    stub_result = type("R", (), {"scene": scene, "camera": scene.camera})()
    expected = sensor_attributes(stub_result, stub)
    assert {k: attributes[k] for k in expected} == expected
    assert attributes["sensorCfa"] == "RGGB" and attributes["sensorNoise"] == "on"
    assert float(attributes["cameraFNumber"]) == 8.0 and attributes["sensorSeed"] == "7"
    # photons.R/G/B are the radiance through the electron matrix, photons.total the
    # incident photons, of the same pixels.
    photons, p_attributes = read_exr_channels(tmp_path / "shot.photons.exr")
    assert "expected photo-electrons" in p_attributes["spectralUnits"]
    cube = read_exr(tmp_path / "shot.spectrum.exr").spectra.astype(np.float64)
    m = electron_matrix(scene.grid, scene.camera.optics, scene.sensor)
    for i, c in enumerate("RGB"):
        want = cube @ m[:, i]
        assert np.allclose(photons[f"photons.{c}"], want, rtol=1e-5, atol=1e-6 * want.max())
    total = cube @ incident_photon_weights(scene.grid, scene.camera.optics, scene.sensor)
    assert np.allclose(photons["photons.total"], total, rtol=1e-5, atol=1e-6 * total.max())
    assert (photons["photons.total"] >= photons["photons.G"]).all()  # QE ≤ 1, curves ≤ 1
    camera = read_exr(tmp_path / "shot.camera.exr")
    assert camera.rgb.shape == (20, 32, 3) and camera.attributes["spectralModel"] == "camera"


def test_the_same_seed_gives_the_same_raw_and_another_seed_another(tmp_path):
    from spectral.sensor.capture import capture

    scene = load_scene(sensor_scene(tmp_path, cfa="RGGB"))
    result = render(scene, ("spectral",), camera=scene.camera, progress=False)
    a, b = capture(result, seed=3), capture(result, seed=3)
    c = capture(result, seed=4)
    quiet = capture(result, noise=False)
    assert np.array_equal(a.raw_dn, b.raw_dn)
    assert not np.array_equal(a.raw_dn, c.raw_dn)
    # Shot noise is a few electrons on these counts: the noisy raws scatter about the
    # noise-free one, which the seed does not change.
    assert np.array_equal(quiet.raw_dn, capture(result, noise=False, seed=9).raw_dn)
    assert 0 < np.abs(a.raw_dn - quiet.raw_dn).mean() < 0.2 * quiet.raw_dn.mean()


def test_a_luther_camera_sees_what_the_eye_sees_and_compare_says_so(tmp_path, cli):
    path = sensor_scene(tmp_path, cfa="none", exposure_s=1.0)  # ~10⁴ e: fine quantisation
    out = tmp_path / "eye.exr"
    done = cli("render", path, "--out", out, "--model", "both", "--noise", "off")
    assert done.returncode == 0, done.stderr
    assert "ΔE 2000 camera vs eye (spectral model) over" in done.stdout
    compared = cli("compare", tmp_path / "eye.spectral-model.exr", tmp_path / "eye.camera.exr",
                   "--json")  # fmt: skip
    assert compared.returncode == 0, compared.stderr
    import json

    report = json.loads(compared.stdout)
    assert report["regions"] and report["stats"]["count"] > 0
    # x̄ȳz̄ curves fit XYZ exactly (a least-squares matrix of a Luther camera is exact):
    # only the rounding to whole DN remains (10³–10⁴ e on these objects).
    assert report["stats"]["mean"] < 0.05 and report["stats"]["max"] < 0.25


def test_a_real_camera_differs_from_the_eye(tmp_path, cli):
    path = sensor_scene(tmp_path, sensitivities="Nikon D810", cfa="none", exposure_s=1.0)
    done = cli("render", path, "--out", tmp_path / "d810.exr", "--noise", "off")
    assert done.returncode == 0, done.stderr
    compared = cli("compare", tmp_path / "d810.exr", tmp_path / "d810.camera.exr", "--json")
    import json

    stats = json.loads(compared.stdout)["stats"]
    assert 0.1 < stats["mean"] < 10  # metameric error of a real camera: not zero, not wild


def test_sensor_shortcut_and_its_bad_input_end_to_end(tmp_path, cli):
    path = sensor_scene(tmp_path)
    out = tmp_path / "x.exr"
    bad = cli("render", path, "--out", out, "--sensor", "Nikn D810")
    assert bad.returncode == 2
    assert "--sensor: unknown camera 'Nikn D810'" in bad.stderr and "Nikon D810" in bad.stderr
    for option, value in (("--f-number", "0"), ("--exposure-time", "-1")):
        bad = cli("render", path, "--out", out, option, value)
        assert bad.returncode == 2 and option in bad.stderr, bad.stderr
    plain = (
        sensor_scene(tmp_path).read_text().split("[sensor]")[0] + (SCENE.split("adc_bits = 32")[1])
    )
    no_sensor = tmp_path / "plain.toml"
    no_sensor.write_text(plain.replace("f_number = 8\n", ""), encoding="utf-8")
    bad = cli("render", no_sensor, "--out", out, "--noise", "off")
    assert bad.returncode == 2 and "--noise" in bad.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["cie1931.csv", "direct.toml", "plain.toml"]
    )
    good = cli("render", no_sensor, "--out", out, "--sensor", "Nikon D810", "--quiet")
    assert good.returncode == 0, good.stderr
    assert {"x.exr", "x.raw.exr", "x.photons.exr", "x.camera.exr"} <= {
        p.name for p in tmp_path.iterdir()
    }
