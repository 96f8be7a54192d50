"""The camera pipeline's choices as [sensor] keys: white_balance (scene-light, grey-patch
with white_patch, or multipliers), matrix_light, matrix_fit and demosaic."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import sensor_grid, sensor_scene_file, sensor_shot

from spectral.colorimetry.spaces import colour_space
from spectral.errors import SpectralError
from spectral.sensor.characterisation import camera_response

SENSOR_GRID = sensor_grid()


def camera_rgb(got, space="srgb-linear"):
    """The balanced camera RGB behind a capture's processed image (the matrix undone)."""
    to_space = colour_space(space).matrix_from_xyz @ got.colour_matrix
    return (got.processed / got.scale) @ np.linalg.inv(to_space).T


def test_given_multipliers_are_applied_exactly(tmp_path):
    base = "full_well_e = 1e9\nadc_bits = 32\n"
    _, default = sensor_shot(sensor_scene_file(tmp_path, sensor_extra=base, name="a"))
    given = (1.5, 1.0, 0.7)
    path = sensor_scene_file(
        tmp_path, sensor_extra=base + "white_balance = [1.5, 1, 0.7]", name="b"
    )
    _, got = sensor_shot(path)
    assert got.white_balance.tolist() == list(given)
    np.testing.assert_array_equal(got.raw_dn, default.raw_dn)  # the raw is not touched
    lit = default.processed[..., 1] > 0.01 * default.processed[..., 1].max()
    ratio = camera_rgb(got)[lit] / camera_rgb(default)[lit]
    np.testing.assert_allclose(ratio, np.broadcast_to(np.divide(given, default.white_balance),
                                                      ratio.shape), rtol=1e-9)  # fmt: skip


def test_matrix_light_the_scene_light_is_todays_image_bit_for_bit(tmp_path):
    kw = {"sensitivities": "Nikon D810", "sensor_extra": ""}
    _, default = sensor_shot(sensor_scene_file(tmp_path, name="a", **kw))
    same = sensor_scene_file(tmp_path, sensitivities="Nikon D810", name="b",
                      sensor_extra='matrix_light = "cie:D65"')  # fmt: skip
    _, got = sensor_shot(same)
    np.testing.assert_array_equal(got.colour_matrix, default.colour_matrix)
    np.testing.assert_array_equal(got.processed, default.processed)
    other = sensor_scene_file(tmp_path, sensitivities="Nikon D810", name="c",
                       sensor_extra='matrix_light = "cie:A"')  # fmt: skip
    result, under_a = sensor_shot(other)
    # Fitted under A with the targets adapted to the scene's D65: another matrix, but
    # the white still maps to the scene light's white (to the least-squares fit's own 1 %
    # error on white; A's own white, z/y 0.36, would be 0.7 off).
    assert np.abs(under_a.colour_matrix - default.colour_matrix).max() > 1e-3
    from spectral.colorimetry.observer import cmfs
    from spectral.sensor.development import scene_light

    light = scene_light(result.scene).values @ cmfs(result.scene.grid, "cie1931")
    mapped = under_a.colour_matrix @ np.ones(3)
    np.testing.assert_allclose(mapped / mapped[1], light / light[1], atol=0.02)


def test_matrix_fit_reaches_the_processed_image_and_its_header(tmp_path, cli):
    from spectral.io.exr import read_exr_channels

    extra = 'matrix_fit = "white-preserving"\nmatrix_light = "cie:A"'
    path = sensor_scene_file(
        tmp_path, sensitivities="Nikon D810", exposure_s=0.05, sensor_extra=extra
    )
    done = cli("render", path, "--out", tmp_path / "w.exr", "--quiet", "--noise", "off")
    assert done.returncode == 0, done.stderr
    _, header = read_exr_channels(tmp_path / "w.camera.exr")
    assert header["cameraColourMatrixFit"] == "white-preserving, ColorChecker under 'cie:A'"
    assert header["cameraMatrixLight"] == "'cie:A'"
    assert header["cameraWhiteBalanceMode"] == "scene-light"
    assert header["cameraDemosaic"] == "none (three-channel sensor)"
    matrix = np.array(header["cameraColourMatrix"].split(), dtype=float).reshape(3, 3)
    # White-preserving: (1, 1, 1) goes to the reference white (the scene light's) exactly.
    from spectral.colorimetry.observer import cmfs
    from spectral.scene.loader import load_scene
    from spectral.sensor.development import scene_light

    scene = load_scene(path)
    white = scene_light(scene).values @ cmfs(scene.grid, "cie1931")
    np.testing.assert_allclose(matrix @ np.ones(3), white / white[1], rtol=1e-9)


def test_bilinear_differs_from_malvar_at_edges_not_inside(tmp_path):
    kw = {"sensitivities": "Nikon D810", "cfa": "RGGB"}
    result, malvar = sensor_shot(sensor_scene_file(tmp_path, name="a", **kw))
    path_b = sensor_scene_file(tmp_path, name="b", sensor_extra='demosaic = "bilinear"', **kw)
    _, bilinear = sensor_shot(path_b)
    ids = result.object_id
    edge = np.zeros(ids.shape, dtype=bool)
    edge[1:] |= ids[1:] != ids[:-1]
    edge[:-1] |= ids[1:] != ids[:-1]
    edge[:, 1:] |= ids[:, 1:] != ids[:, :-1]
    edge[:, :-1] |= ids[:, 1:] != ids[:, :-1]
    diff = np.abs(bilinear.processed - malvar.processed).max(axis=-1)
    level = malvar.processed.max()
    assert diff[edge].mean() > 1e-3 * level
    assert diff[edge].mean() > 3 * diff[~edge].mean()


def test_grey_patch_balances_on_the_patchs_own_colour(tmp_path):
    sensor = 'full_well_e = 1e9\nadc_bits = 32\nwhite_balance = "grey-patch"\nwhite_patch = "red"'
    path = sensor_scene_file(tmp_path, sensitivities="Nikon D810", sensor_extra=sensor)
    result, got = sensor_shot(path)
    scene = result.scene
    # Every red-sphere pixel's spectrum is red × D65 × a factor: its camera RGB ratios
    # are those of the reflectance's response under the light (curves as the capture's).
    from spectral.sensor.development import scene_light
    from spectral.sensor.optics import electron_matrix

    red = next(m for m in scene.materials if m.name == "red").diffuse.values
    electrons = electron_matrix(scene.grid, result.camera.optics, scene.sensor)
    rgb = camera_response(red * scene_light(scene).values, electrons, scene.grid, "energy")
    # (to the raw's rounding to whole DN: 0.23 e⁻ steps on a few hundred e⁻ per pixel)
    np.testing.assert_allclose(got.white_balance, rgb[1] / rgb, rtol=5e-4)
    assert np.abs(got.white_balance - rgb[1] / rgb).max() < 1e-3 * np.ptp(rgb[1] / rgb)
    # So the red sphere comes out neutral.
    sphere = np.isin(result.object_id, [0])
    balanced = camera_rgb(got)[sphere]
    balanced = balanced[balanced[:, 1] > 0.05 * balanced[:, 1].max()]  # its lit side
    assert len(balanced) > 10
    np.testing.assert_allclose(balanced / balanced[:, 1:2], 1.0, atol=2e-3)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ('white_balance = "gray-patch"', "key 'white_balance': expected \"scene-light\""),
        ("white_balance = [1.2, 0.9, 1.0]", "expected green's multiplier 1"),
        ("white_balance = [1.2, 1, -1]", "expected three multipliers > 0"),
        ('white_balance = "grey-patch"', "key 'white_patch': white_balance = \"grey-patch\""),
        ('white_balance = "grey-patch"\nwhite_patch = "whte"', "no material 'whte'"),
        ('white_patch = "white"', 'is for white_balance = "grey-patch" only'),
        ('matrix_light = "cie:D99"', "key 'matrix_light'"),
        ('matrix_fit = "lsq"', "key 'matrix_fit': expected one of least-squares"),
        ('demosaic = "malvar"', "key 'demosaic': expected one of malvar2004"),
        ('demosiac = "bilinear"', "unknown key 'demosiac'"),
    ],
)
def test_bad_pipeline_keys_exit_2_with_nothing_written(tmp_path, cli, extra, message):
    path = sensor_scene_file(tmp_path, sensor_extra=extra)
    before = set(tmp_path.iterdir())
    done = cli("render", path, "--out", tmp_path / "bad.exr", "--quiet")
    assert done.returncode == 2, done.stderr
    assert message in done.stderr and "[sensor]" in done.stderr
    assert set(tmp_path.iterdir()) == before


def test_a_white_patch_out_of_view_is_refused_with_nothing_written(tmp_path, cli):
    # A material no object uses: the loader knows the name, the image has no pixel of it.
    extra = ('white_balance = "grey-patch"\nwhite_patch = "grey"\n\n[[materials]]\n'
             'name = "grey"\ndiffuse = "colorchecker:neutral 5"\nspecular = 0.0')  # fmt: skip
    path = sensor_scene_file(tmp_path, sensor_extra=extra)
    before = set(tmp_path.iterdir())
    done = cli("render", path, "--out", tmp_path / "bad.exr", "--quiet", "--noise", "off")
    assert done.returncode == 2, done.stderr
    assert "key 'white_patch': no pixel of the image shows the material 'grey'" in done.stderr
    assert set(tmp_path.iterdir()) == before


# --- the curves' basis, decided in one place -------------------------------------------


def bars_csv(tmp_path):
    """Curves x̄, ȳ, z̄ themselves: on the energy basis, a camera that meets the Luther
    condition (on the photon basis that is x̄/λ, …)."""
    from spectral.colorimetry.observer import cmfs

    pairs = zip(SENSOR_GRID.wavelengths, cmfs(SENSOR_GRID), strict=True)
    rows = "\n".join(f"{w:g},{x!r},{y!r},{z!r}" for w, (x, y, z) in pairs)
    path = tmp_path / "bars.csv"
    path.write_text("# Source: CIE 1931 (a test camera)\nwavelength_nm,r,g,b\n" + rows + "\n",
                    encoding="utf-8")  # fmt: skip
    return path


def test_flipping_the_curve_basis_moves_the_electrons_and_the_fit_together(tmp_path, monkeypatch):
    from spectral.colorimetry.difference import delta_e
    from spectral.colorimetry.observer import cmfs
    from spectral.scene.loader import load_scene
    from spectral.sensor import sensitivities
    from spectral.sensor.characterisation import fit_colour_matrix, patch_delta_e
    from spectral.sensor.optics import electron_matrix
    from spectral.spectra.library import resolve

    path = sensor_scene_file(tmp_path, sensitivities=bars_csv(tmp_path).name)
    bars, d65 = cmfs(SENSOR_GRID), resolve("cie:D65", SENSOR_GRID)
    seen = bars > 1e-3 * bars.max(axis=0)  # per channel: z̄ is 0 in the red

    def electrons_over_bars():
        scene = load_scene(path)
        electrons = electron_matrix(scene.grid, scene.camera.optics, scene.sensor)
        ratio = electrons[seen] / bars[seen]
        return ratio / ratio.max()

    def chart_delta_e():
        return patch_delta_e(
            bars, SENSOR_GRID, d65, fit_colour_matrix(bars, SENSOR_GRID, d65), reference_white=d65
        )

    # Photon basis (the project's): x̄ as a photon-basis curve counts Σ L·λ·x̄ — not the eye.
    assert np.ptp(electrons_over_bars()) > 0.3
    assert chart_delta_e().mean() > 0.1
    monkeypatch.setattr(sensitivities, "CURVE_BASIS", "energy")
    # Energy basis: the electrons are Σ L·x̄ (one factor for every band and channel) and
    # the fit is exact, so the rendered camera sees what the eye sees.
    np.testing.assert_allclose(electrons_over_bars(), 1.0, rtol=1e-9)
    assert chart_delta_e().max() < 1e-6
    result, got = sensor_shot(path, space="xyz")
    eye = result.images["spectral"].astype(np.float64)
    lit = eye[..., 1] > 0.01 * eye[..., 1].max()
    assert delta_e(eye, got.processed, result.space)[lit].mean() < 0.05


def test_the_default_choices_are_the_modules_own():
    from spectral.sensor.capture import DEFAULT_FIT
    from spectral.sensor.characterisation import FIT_METHODS
    from spectral.sensor.pipeline import DEMOSAIC_METHODS
    from spectral.sensor.processing import Processing

    defaults = Processing()
    assert defaults.matrix_fit == DEFAULT_FIT == FIT_METHODS[0]
    assert defaults.demosaic == DEMOSAIC_METHODS[0]
    with pytest.raises(SpectralError, match="sensor: demosaic: expected one of malvar2004"):
        Processing(demosaic="malvar")
