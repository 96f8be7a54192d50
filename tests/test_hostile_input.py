"""Hostile input on the camera's surface: extreme but finite optics and sensor values,
outputs float32 cannot hold, fits that cannot be made. Each is refused as a located error
(the file, table and key, or the option), exit status 2, with nothing written — before the
render where the input is known before it — or renders correctly."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import sensor_scene_file

from spectral.io.exr import read_exr_channels


def small_sensor_scene(tmp_path, name="scene", replace=(), **options):
    """A 6 × 4 sensor scene (a Luther camera, no CFA) with each ``(old, new)`` of
    ``replace`` applied to its text."""
    options.setdefault("resolution", (6, 4))
    path = sensor_scene_file(tmp_path, name=name, **options)
    text = path.read_text(encoding="utf-8")
    for old, new in replace:
        assert old in text
        text = text.replace(old, new)
    path.write_text(text, encoding="utf-8")
    return path


def refused(cli, tmp_path, path, *options):
    """Render ``path`` with ``options``: exit 2, nothing written; the error line."""
    before = {p.name for p in tmp_path.iterdir()}
    done = cli("render", path, "--out", tmp_path / "out.exr", "--quiet", *options)
    assert done.returncode == 2, done.stderr
    assert {p.name for p in tmp_path.iterdir()} == before
    assert "Traceback" not in done.stderr
    return done.stderr


# --- extreme optics and sensor values -------------------------------------------------------


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("f_number = 8", "f_number = 1e160", "[camera]: key 'f_number': expected an f-number "
         "from 0.5 to 10000, found 1e+160"),
        ("f_number = 8", "f_number = 0.3", "key 'f_number': expected an f-number from 0.5"),
        ("adc_bits = 32", "adc_bits = 32\npixel_pitch_um = 1e-200", "[sensor]: key "
         "'pixel_pitch_um': expected a pitch from 0.01 to 1000 µm, found 1e-200"),
    ],
)  # fmt: skip
def test_optics_and_pixels_out_of_range_are_refused_at_load(tmp_path, cli, old, new, message):
    path = small_sensor_scene(tmp_path, replace=[(old, new)])
    said = refused(cli, tmp_path, path)
    assert f"{path}: " in said and message in said, said


def test_an_f_number_option_out_of_range_names_the_option(tmp_path, cli):
    path = small_sensor_scene(tmp_path)
    said = refused(cli, tmp_path, path, "--f-number", "1e300")
    assert "--f-number 1e300: expected an f-number from 0.5 to 10000, found 1e+300" in said


def test_the_extreme_f_numbers_allowed_render_their_inverse_square(tmp_path, cli):
    """f/0.5 and f/10 000 render: the photons per pixel are f/8's times (8 / N)²."""
    totals = {}
    for n in (0.5, 8, 1e4):
        path = small_sensor_scene(tmp_path, name=f"f{n:g}")
        out = tmp_path / f"f{n:g}.exr"
        done = cli("render", path, "--out", out, "--quiet", "--noise", "off", "--f-number", n)
        assert done.returncode == 0, done.stderr
        channels, _ = read_exr_channels(out.with_suffix(".photons.exr"))
        totals[n] = channels["photons.total"].astype(np.float64)
        assert np.all(np.isfinite(totals[n])) and totals[n].max() > 0
    for n in (0.5, 1e4):
        np.testing.assert_allclose(totals[n], totals[8] * (8 / n) ** 2, rtol=1e-6)
