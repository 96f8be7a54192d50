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


# --- what the camera cannot develop, refused before the render --------------------------------


@pytest.fixture
def no_render(monkeypatch):
    """Fail the test if any tile is rendered: the error must come before the render."""
    from spectral.renderer import render

    def render_tiles(*args, **kwargs):
        raise AssertionError("the render started")

    monkeypatch.setattr(render, "render_tiles", render_tiles)


def blind_csv(folder):
    """A camera whose b channel sees only 400–500 nm (r from 550 nm, g everywhere)."""
    rows = "\n".join(f"{w},{float(w >= 550)},1,{float(w <= 500)}" for w in range(400, 701, 10))
    path = folder / "blind.csv"
    path.write_text("# Source: a test camera\nwavelength_nm,r,g,b\n" + rows + "\n", "utf-8")
    return path.name


SENSOR_REFUSALS = [
    pytest.param([("adc_bits = 32", 'adc_bits = 32\nmatrix_fit = "white-preserving"\n'
                   'matrix_light = "mono:550"')], (),
                 ["[sensor] matrix_fit = 'white-preserving' under [sensor] matrix_light = "
                  "'mono:550'", "spans 1 of 3 dimensions", "no 3 × 3 matrix can be fitted"],
                 id="white-preserving fit under a line"),
    pytest.param([("adc_bits = 32", 'adc_bits = 32\nmatrix_light = "mono:550"')], (),
                 ["[sensor] matrix_fit = 'least-squares' under", "spans 1 of 3"],
                 id="least-squares fit under a line"),
    pytest.param([("exposure_s = 1.0", "exposure_s = 1e-300")], (),
                 ["the camera image, on the observer render's scale, would reach",
                  "beyond the float32 the camera's EXR holds (3.40282e+38",
                  "[camera] exposure_s = 1e-300 (--exposure-time)"],
                 id="exposure 1e-300"),
    pytest.param([("adc_bits = 32", "adc_bits = 32\nquantum_efficiency = 1e-300")], (),
                 ["would reach", "[sensor] quantum_efficiency = 1e-300"],
                 id="quantum efficiency 1e-300"),
    pytest.param([], ("--exposure-time", "1e300"),
                 ["a white under the scene's light would bring", "photons to a pixel, beyond "
                  "the largest float32", "[camera] exposure_s = 1e+300 (--exposure-time)"],
                 id="exposure 1e300"),
    pytest.param([("exposure_s = 1.0", "exposure_s = 1e-320")], (),
                 ["the camera's r channel collects 0 photo-electrons per pixel from a white "
                  "under the scene's light (the count underflows)", "exposure_s = 1e-320"],
                 id="exposure 1e-320"),
    pytest.param([("exposure_s = 1.0", 'exposure_s = 1.0\nlens_transmittance = "constant:0"')],
                 (), ["[camera] lens_transmittance = 'constant:0': the lens lets none of the "
                      "scene's light through to the camera's r channel"],
                 id="an opaque lens"),
    pytest.param([('"cie1931.csv"', '"blind.csv"'), ('"cie:D65"', '"mono:600"')], (),
                 ["[sensor] sensitivities = 'blind.csv' (--sensor): the camera's b channel "
                  "sees none of the scene's light"],
                 id="a channel blind to the light"),
    pytest.param([('cfa = "none"', 'cfa = "RGGB"')], ("--resolution", "8x1"),
                 ["[sensor] cfa = 'RGGB': a Bayer mosaic needs an image of at least 2 × 2 "
                  "pixels; [camera] resolution (--resolution) gives 8 × 1"],
                 id="a Bayer mosaic one pixel high"),
    pytest.param([("adc_bits = 32", "adc_bits = 32\nwhite_balance = [1e300, 1, 1]")], (),
                 ["[sensor] white_balance = [1e+300, 1.0, 1.0]: the camera image would reach",
                  "expected multipliers nearer 1"],
                 id="a huge white balance"),
    pytest.param([("adc_bits = 32", "adc_bits = 32\niso = 1e-310")], (),
                 ["[sensor]: key 'iso': 1e-310 makes the gain inf e⁻/DN"],
                 id="an ISO whose gain overflows"),
]  # fmt: skip


@pytest.mark.parametrize(("replace", "options", "messages"), SENSOR_REFUSALS)
def test_what_the_camera_cannot_develop_is_refused_before_the_render(
    tmp_path, cli, no_render, replace, options, messages
):
    blind_csv(tmp_path)
    path = small_sensor_scene(tmp_path, replace=replace)
    said = refused(cli, tmp_path, path, *options)
    assert said.startswith(f"spectral: error: {path}: "), said
    for message in messages:
        assert message in said, said
    assert "Warning" not in said


def test_the_api_render_refuses_before_the_first_tile(tmp_path, no_render):
    from spectral.errors import SpectralError
    from spectral.renderer.render import render
    from spectral.scene.loader import load_scene

    path = small_sensor_scene(tmp_path, replace=[("exposure_s = 1.0", "exposure_s = 1e-300")])
    with pytest.raises(SpectralError, match=r"\[camera\] exposure_s = 1e-300"):
        render(load_scene(path), ("spectral",), progress=False)


def test_film_counts_beyond_float32_name_the_exposure(tmp_path):
    """A surface far brighter than a white under the scene's light can still overflow the
    film's float32 counts: the capture names the exposure instead of failing in expose."""
    from dataclasses import replace

    from spectral.errors import SpectralError
    from spectral.renderer.render import render
    from spectral.scene.loader import load_scene
    from spectral.sensor.capture import capture

    scene = load_scene(small_sensor_scene(tmp_path))
    result = render(scene, ("spectral",), progress=False)
    photons = result.photons.copy()
    photons[1, 2, 0] = np.inf
    with pytest.raises(SpectralError) as err:
        capture(replace(result, photons=photons))
    assert "1 of the film's photo-electron and photon counts overflow float32" in str(err.value)
    assert "[camera] exposure_s = 1.0 (--exposure-time)" in str(err.value)


def test_the_fit_refuses_a_chart_flattened_by_its_light():
    """Under one line the chart's white-balanced camera RGB is the grey axis (span 1),
    under two lines a plane (span 2); under daylight it spans 3 and fits."""
    from spectral.errors import SpectralError
    from spectral.sensor.characterisation import fit_colour_matrix, reference_white_xyz
    from spectral.sensor.sensitivities import load_sensitivities
    from spectral.spectra.library import resolve
    from spectral.spectra.spectrum import WavelengthGrid

    grid = WavelengthGrid(400, 700, 10)
    curves = load_sensitivities("Nikon_D850", grid, "test").values
    for light, span in (("mono:550", 1), ("mono:555", 2)):  # 555 nm: shared by 550 and 560
        for method in ("least-squares", "white-preserving", "idt"):
            with pytest.raises(SpectralError, match=f"spans {span} of 3 dimensions"):
                fit_colour_matrix(curves, grid, resolve(light, grid), method)
    matrix = fit_colour_matrix(curves, grid, resolve("cie:D65", grid), "white-preserving")
    d65 = resolve("cie:D65", grid)
    np.testing.assert_allclose(matrix @ np.ones(3), reference_white_xyz(grid, d65), rtol=1e-9)


# --- an address-space limit (ulimit -v) -------------------------------------------------------


def _run_limited(tmp_path, extra_bytes, *args):
    """``python -m spectral ARGS`` in ``tmp_path`` under an address-space limit of its
    virtual size after the imports plus ``extra_bytes``."""
    import os
    import resource
    import subprocess
    import sys

    from conftest import REPO

    env = dict(os.environ, PYTHONPATH=str(REPO), PYTHONWARNINGS="ignore")
    probe = subprocess.run(
        [sys.executable, "-c", "import spectral.cli, spectral.renderer.render\n"
         "print(open('/proc/self/status').read().split('VmSize:')[1].split()[0])"],
        capture_output=True, text=True, env=env, check=True,
    )  # fmt: skip
    limit = int(probe.stdout) * 1024 + extra_bytes

    def limited():
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    return subprocess.run([sys.executable, "-m", "spectral", *map(str, args)], cwd=tmp_path,
                          capture_output=True, text=True, env=env, preexec_fn=limited,
                          timeout=300)  # fmt: skip


@pytest.mark.skipif(not __import__("os").path.exists("/proc/self/status"), reason="no /proc")
def test_the_memory_estimate_reads_the_address_space_limit(tmp_path):
    """Under ``ulimit -v`` (300 MiB above the imports) a 3000 × 2000 render is refused by
    the estimate, naming the options, instead of failing in numpy's allocation."""
    done = _run_limited(tmp_path, 300 << 20, "render", "colorchecker", "--out", "big.exr",
                        "--resolution", "3000x2000", "--model", "both")  # fmt: skip
    assert done.returncode == 2, done.stderr
    assert "spectral: error: --resolution 3000x2000 with --model both needs about" in done.stderr
    assert "use a smaller --resolution" in done.stderr and "Traceback" not in done.stderr
    assert list(tmp_path.iterdir()) == []


def test_the_limit_is_counted_in_what_is_available(monkeypatch):
    import resource

    from spectral import memory

    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    assert memory.address_space_limit() == (None if soft == resource.RLIM_INFINITY else soft)
    monkeypatch.setattr(resource, "getrlimit", lambda which: (1 << 40, hard))
    with open("/proc/self/status", encoding="ascii") as status:
        size = next(int(line.split()[1]) * 1024 for line in status if line.startswith("VmSize"))
    left = memory.available_bytes()
    assert left is not None and left <= (1 << 40) - size + (64 << 20)  # the size moves a bit


@pytest.mark.parametrize("error", [MemoryError("Unable to allocate 3.00 GiB for an array"),
                                   RuntimeError("can't start new thread")])  # fmt: skip
def test_an_allocation_nothing_foresaw_is_exit_2_with_nothing_left(tmp_path, cli, monkeypatch,
                                                                   error):  # fmt: skip
    """A MemoryError (or a thread that cannot start) while the second output is being
    written is a located exit 2 at the top, and the first output's file is not left."""
    from spectral.io import exr

    real, calls = exr._write, []

    def write(*args, **kwargs):
        calls.append(args[0])
        if len(calls) > 1:
            raise error
        real(*args, **kwargs)

    monkeypatch.setattr(exr, "_write", write)
    done = cli("render", "colorchecker", "--out", tmp_path / "x.exr", "--resolution", "8x6",
               "--model", "both", "--quiet")  # fmt: skip
    assert done.returncode == 2, done.stderr
    assert done.stderr.startswith(f"spectral: error: spectral render: out of memory ({error})")
    assert "no partial output left" in done.stderr
    assert len(calls) == 2 and list(tmp_path.iterdir()) == []


# --- quiet numbers and the right words --------------------------------------------------------


def glass_scene_text(ior: str, kind: str = "dielectric", extra: str = "") -> str:
    return (
        '[settings]\nintegrator = "whitted"\ngrid = "400:700:50"\n'
        "[camera]\nposition = [0, 0, 4]\nlook_at = [0, 0, 0]\nresolution = [8, 6]\n"
        '[[lights]]\nkind = "directional"\ndirection = [0, 1, 1]\n'
        f'[[materials]]\nname = "glass"\nkind = "{kind}"\nior = {ior}\n{extra}'
        '[[objects]]\nkind = "sphere"\nradius = 1\nmaterial = "glass"\n'
    )


@pytest.mark.parametrize(
    ("ior", "extra", "message"),
    [
        ('"tiny.csv"', "", "tiny.csv' gives n = 1e-300 at 400 nm; a dielectric needs n ≥ 1 "
         "there (no glass has n < 1)"),
        ("0.5", "", "key 'ior': expected n ≥ 1, a finite number (no glass has n < 1), found 0.5"),
        ("1.5", "ior_rgb = 0.5\n", "key 'ior_rgb': expected a number >= 1, found 0.5"),
    ],
)  # fmt: skip
def test_a_dielectric_below_1_is_refused_alike_from_a_table(tmp_path, cli, ior, extra, message):
    (tmp_path / "tiny.csv").write_text("wavelength_nm,n\n400,1e-300\n700,1e-300\n", "utf-8")
    path = tmp_path / "s.toml"
    path.write_text(glass_scene_text(ior, extra=extra), encoding="utf-8")
    said = refused(cli, tmp_path, path)
    assert f"{path}: [[materials]] #1 ('glass'): key 'ior" in said and message in said, said


def test_a_conductor_of_vanishing_index_reflects_everything_quietly(tmp_path, cli):
    import warnings

    from spectral.optics import fresnel_conductor

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = fresnel_conductor([1.0, 0.5, 0.0], 1e-300, 1e-300)
    np.testing.assert_array_equal(got, 1.0)  # |η| → 0: rs, rp → ±1
    np.testing.assert_allclose(fresnel_conductor(1.0, 0.2, 3.0), (0.64 + 9) / (1.44 + 9))
    (tmp_path / "tiny.csv").write_text("wavelength_nm,n,k\n400,1e-300,1e-300\n700,1e-300,1e-300\n",
                                       "utf-8")  # fmt: skip
    path = tmp_path / "s.toml"
    path.write_text(glass_scene_text('"tiny.csv"', "conductor"), encoding="utf-8")
    done = cli("render", path, "--out", tmp_path / "x.exr", "--quiet")
    assert done.returncode == 0 and done.stderr == "", done.stderr


def test_delta_e_of_colours_no_image_holds_is_nan_without_warnings():
    import warnings

    import spectral as sp

    a = np.full((2, 2, 3), 0.3)
    b = a.copy()
    b[0, 0, 0], b[0, 1, 1], b[1, 1, 2] = np.inf, 1e300, 0.35
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = sp.delta_e(a, b)
    assert np.isnan(got[0]).all() and got[1, 0] == 0.0
    assert got[1, 1] == pytest.approx(float(sp.delta_e(a[1, 1], b[1, 1])), rel=1e-12)
    assert got[1, 1] > 1


@pytest.mark.skipif(not __import__("os").path.exists("/dev/zero"), reason="no /dev/zero")
def test_a_device_as_sensitivities_is_named_for_what_it_is(tmp_path, cli):
    path = small_sensor_scene(tmp_path, replace=[('"cie1931.csv"', '"/dev/zero"')])
    said = refused(cli, tmp_path, path)
    assert "[sensor]: key 'sensitivities': /dev/zero: cannot read sensitivity CSV: it is a " in said
    assert "expected a regular file" in said and "does not exist" not in said


def test_a_material_named_as_a_checkers_second_colour_is_refused():
    from spectral.errors import SpectralError
    from spectral.scene.loader import scene_from_dict

    data = {
        "materials": [
            {"name": "floor", "diffuse": {"checker": ["constant:0.9", "constant:0.1"]}},
            {"name": "floor (checker)", "diffuse": 0.5},
        ],
        "objects": [{"kind": "plane", "material": "floor (checker)"}],
    }
    with pytest.raises(SpectralError) as err:
        scene_from_dict(data, "s.toml")
    assert str(err.value) == (
        "s.toml: [[materials]] #2: material name 'floor (checker)' is the name of the second "
        "colour of material 'floor''s checker; expected another name"
    )
