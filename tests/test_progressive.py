"""Progressive path renders: passes split any way give the same image, on one
process or a Dask cluster; the noise estimate falls and tracks the measured error; --time,
--target-noise and Ctrl-C stop after a whole pass and leave a complete set; bad input."""

from __future__ import annotations

import itertools
import signal

import numpy as np
import pytest
from conftest import run_cli

import spectral.renderer.progressive as progressive
from spectral.io.exr import read_exr
from spectral.renderer.progressive import (
    FilmSums,
    pixel_standard_error,
    relative_noise,
    render_progressive,
)
from spectral.scene.loader import scene_from_dict

SCENE = """
[settings]
shading = "physical"
integrator = "path"
grid = "400:700:50"
max_depth = 4
[camera]
position = [0, 1, 5]
look_at = [0, 0, 0]
fov = 30
resolution = [16, 12]
[[lights]]
kind = "point"
position = [2, 3, 2]
power = 400
[[materials]]
name = "red"
diffuse = "colorchecker:red"
specular = 0.1
exponent = 30
[[materials]]
name = "floor"
diffuse = 0.6
[[objects]]
kind = "sphere"
center = [0, 0, 0]
radius = 0.7
material = "red"
[[objects]]
kind = "rectangle"
center = [0, -0.7, 0]
normal = [0, 1, 0]
up = [0, 0, -1]
size = [6, 6]
material = "floor"
"""


def scene(samples=8, seed=0):
    import tomllib

    data = tomllib.loads(SCENE)
    data["camera"].update(samples=samples, seed=seed)
    return scene_from_dict(data, "test.toml")


def passes(sc, models=("spectral", "rgb"), keep=False, **options):
    return render_progressive(sc, models, None, keep, sc.camera, False, **options)


@pytest.fixture
def scene_file(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(SCENE)
    return path


# --- the same image however the passes are split ------------------------------------------


def test_passes_split_differently_give_the_same_image():
    sc = scene(samples=7, seed=3)
    whole = passes(sc, keep=True, pass_samples=7)
    split = passes(sc, keep=True, pass_samples=3)
    ones = passes(sc, keep=True, pass_samples=1)
    assert (whole.passes, split.passes, ones.passes) == (1, 3, 7)
    assert split.pass_sizes == [3, 3, 1]
    for other in (split, ones):
        assert other.sums.samples == 7
        # Only the order of float64 additions differs; float32 images may differ by the last
        # bit where a sum lands on a rounding boundary (2**-23 ≈ 1.2e-7 relative).
        for model in ("spectral", "rgb"):
            np.testing.assert_allclose(
                other.result.images[model], whole.result.images[model], rtol=1e-6, atol=0
            )
        np.testing.assert_allclose(other.result.spectra, whole.result.spectra, rtol=1e-6)
        np.testing.assert_allclose(other.sums.y2, whole.sums.y2, rtol=1e-12)
    assert whole.result.images["spectral"].max() > 0
    # A different seed is a different image (the test could fail).
    other_seed = passes(scene(samples=7, seed=4), pass_samples=7)
    assert not np.allclose(other_seed.result.images["spectral"], whole.result.images["spectral"])


def test_merging_weights_passes_by_their_sample_count():
    sc = scene(samples=6, seed=1)
    three = passes(sc, pass_samples=3)
    # The mean of 6 samples is the samples-weighted mean of a 2-sample and a 4-sample part.
    a = progressive.render_samples(*_pass_args(sc), 0, 2)
    b = progressive.render_samples(*_pass_args(sc), 2, 6)
    mean = (a.colour["rgb"] + b.colour["rgb"]) / 6
    np.testing.assert_allclose(
        three.result.images["rgb"].reshape(-1, 3), mean.astype(np.float32), rtol=1e-6
    )
    zeros = {m: np.zeros_like(mean) for m in ("spectral", "rgb")}
    sums = FilmSums(0, zeros, None, np.zeros(len(mean)), np.zeros(len(mean)))
    sums.add(a)
    sums.add(b)
    assert sums.samples == 6
    np.testing.assert_allclose(sums.colour["rgb"] / 6, mean, rtol=1e-12)


def _pass_args(sc, models=("spectral", "rgb")):
    from spectral.renderer.path import path_setup

    return path_setup(sc, models, None, False, sc.camera), sc.camera, models, False


def test_a_local_dask_cluster_gives_the_single_process_image(dask_scheduler):
    sc = scene(samples=6, seed=5)
    local = passes(sc, keep=True, pass_samples=6)
    cluster = passes(sc, keep=True, pass_samples=2, scheduler=dask_scheduler)
    assert cluster.passes == 3 and cluster.sums.samples == 6
    for model in ("spectral", "rgb"):
        np.testing.assert_allclose(
            cluster.result.images[model], local.result.images[model], rtol=1e-6, atol=0
        )
    np.testing.assert_allclose(cluster.result.spectra, local.result.spectra, rtol=1e-6)


def test_the_command_line_on_a_cluster_writes_the_single_process_image(
    scene_file, tmp_path, dask_scheduler
):
    one = run_cli("render", scene_file, "--out", tmp_path / "one.exr", "--samples", "4",
                  "--pass-samples", "4", cwd=tmp_path)  # fmt: skip
    many = run_cli("render", scene_file, "--out", tmp_path / "many.exr", "--samples", "4",
                   "--pass-samples", "1", "--scheduler", dask_scheduler, cwd=tmp_path)  # fmt: skip
    assert one.returncode == 0, one.stderr
    assert many.returncode == 0, many.stderr
    assert "4 samples per pixel in 4 passes" in many.stdout
    a, b = read_exr(tmp_path / "one.exr"), read_exr(tmp_path / "many.exr")
    np.testing.assert_allclose(b.rgb, a.rgb, rtol=1e-6, atol=0)


# --- convergence --------------------------------------------------------------------------


def test_the_noise_estimate_falls_and_tracks_the_measured_error():
    short = passes(scene(samples=16, seed=1), models=("spectral",), pass_samples=16)
    long = passes(scene(samples=256, seed=2), models=("spectral",), pass_samples=128)
    assert long.noise < short.noise / 2.5  # 1/√N: 16 → 256 samples is 4x less
    ids = short.result.object_id.reshape(-1) >= 0
    y_short = short.sums.y / short.sums.samples
    y_long = long.sums.y / long.sums.samples
    se = np.hypot(pixel_standard_error(short.sums), pixel_standard_error(long.sums))
    ok = ids & (se > 0)
    z = (y_short - y_long)[ok] / se[ok]
    # Independent seeds: z is a standard normal where the standard errors are right; its
    # median |z| is 0.674. Path samples are skewed (a few bright paths), so a 16-sample
    # variance is low in some pixels (measured 0.76-0.86 over three seed pairs, RMS z
    # 1.29-1.40): allow a factor 1.5 either way.
    assert 0.674 / 1.5 < np.median(np.abs(z)) < 0.674 * 1.5
    assert np.sqrt(np.mean(z**2)) < 2.0


def test_relative_noise_of_known_samples():
    # Two pixels: Y samples (1, 3) and (2, 2): se of the first is 1/√2 · √2 / √2 = 1; the
    # second has none. The 90th percentile of (0.5, 0) is 0.45.
    sums = FilmSums(2, {}, None, np.array([4.0, 4.0]), np.array([10.0, 8.0]))
    np.testing.assert_allclose(pixel_standard_error(sums), [1.0, 0.0])
    assert relative_noise(sums, np.array([0, 1])) == pytest.approx(0.45)
    assert relative_noise(sums, np.array([0, -1])) == pytest.approx(0.5)
    assert relative_noise(FilmSums(1, {}, None, np.ones(2), np.ones(2)), np.zeros(2)) == np.inf


def test_target_noise_stops_at_a_lower_estimate(scene_file, tmp_path):
    first = passes(scene(samples=2), models=("spectral",), pass_samples=2)
    target = first.noise / 2
    done = passes(scene(samples=1024), models=("spectral",), pass_samples=2,
                  target_noise=target)  # fmt: skip
    assert done.stopped == "noise"
    assert done.noise <= target < first.noise
    assert done.sums.samples < 1024
    # A pass fewer was not yet there: the render stopped at the first pass that reached it.
    fewer = passes(scene(samples=done.sums.samples - 2), models=("spectral",), pass_samples=2)
    assert fewer.noise > target
    cli = run_cli("render", scene_file, "--out", tmp_path / "x.exr", "--pass-samples", "2",
                  "--target-noise", f"{target:.6f}", cwd=tmp_path)  # fmt: skip
    assert cli.returncode == 0, cli.stderr
    assert f"{done.sums.samples} samples per pixel" in cli.stdout
    assert "stopped by --target-noise" in cli.stdout


def test_time_stops_after_the_pass_that_crosses_it(monkeypatch, scene_file, tmp_path):
    clock = itertools.count()  # each reading of the clock 1 s later
    monkeypatch.setattr(progressive, "_clock", lambda: float(next(clock)))
    done = passes(scene(samples=1024), models=("spectral",), pass_samples=1, seconds=4.5)
    assert done.stopped == "time"
    assert done.result.seconds >= 4.5
    assert done.sums.samples < 1024
    ticks = itertools.count()  # each reading 2 ms later: the passes' sizes do not hang on load
    monkeypatch.setattr(progressive, "_clock", lambda: 0.002 * next(ticks))
    cli = run_cli("render", scene_file, "--out", tmp_path / "x.exr", "--time", "0.01",
                  cwd=tmp_path)  # fmt: skip
    assert cli.returncode == 0, cli.stderr
    # Automatic passes: one sample, then as many as the time left allows (at least one).
    assert "stopped by --time" in cli.stdout
    spp = int(cli.stdout.split(" samples per pixel")[0].rsplit(" ", 1)[1])
    assert spp < 30
    assert read_exr(tmp_path / "x.exr").rgb.shape == (12, 16, 3)


# --- Ctrl-C -------------------------------------------------------------------------------


def interrupt_during(monkeypatch, pass_number, signals=1):
    """Deliver ``signals`` SIGINTs while pass ``pass_number`` (from 1) is being rendered."""
    real = progressive.render_samples
    count = {"n": 0}

    def render_samples(*args):
        count["n"] += 1
        if count["n"] == pass_number:
            for _ in range(signals):
                signal.raise_signal(signal.SIGINT)
        return real(*args)

    monkeypatch.setattr(progressive, "render_samples", render_samples)


def outputs_of(tmp_path, name):
    files = [tmp_path / f"{name}.spectral-model.exr", tmp_path / f"{name}.rgb-model.exr",
             tmp_path / f"{name}.spectrum.exr", tmp_path / f"{name}.png"]  # fmt: skip
    return files


def render_both(scene_file, tmp_path, name, *options):
    return run_cli("render", scene_file, "--out", tmp_path / f"{name}.exr", "--model", "both",
                   "--spectral-exr", tmp_path / f"{name}.spectrum.exr", "--png",
                   tmp_path / f"{name}.png", "--samples", "8", "--pass-samples", "2", *options,
                   cwd=tmp_path)  # fmt: skip


def test_ctrl_c_finishes_the_pass_writes_it_and_exits_130(monkeypatch, scene_file, tmp_path):
    expected = render_both(scene_file, tmp_path, "four", "--samples", "4")
    assert expected.returncode == 0, expected.stderr
    interrupt_during(monkeypatch, 2)
    done = render_both(scene_file, tmp_path, "x")
    assert done.returncode == 130, done.stderr
    assert "finishing the current pass" in done.stderr
    assert "wrote the estimate of pass 2 (4 samples per pixel)" in done.stderr
    for got, want in zip(outputs_of(tmp_path, "x"), outputs_of(tmp_path, "four"), strict=True):
        assert got.is_file()
        if got.suffix == ".exr":
            a, b = read_exr(got), read_exr(want)
            np.testing.assert_allclose(a.rgb, b.rgb, rtol=1e-6)
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []


def test_a_second_ctrl_c_aborts_keeping_the_last_written_pass(monkeypatch, scene_file, tmp_path):
    expected = render_both(scene_file, tmp_path, "four", "--samples", "4")
    interrupt_during(monkeypatch, 3, signals=2)
    done = render_both(scene_file, tmp_path, "x", "--write-passes")
    assert done.returncode == 130
    # Pass 3 never ended: the files are pass 2's, complete and consistent, no temporaries.
    for got, want in zip(outputs_of(tmp_path, "x"), outputs_of(tmp_path, "four"), strict=True):
        assert got.is_file()
        if got.suffix == ".exr":
            np.testing.assert_allclose(read_exr(got).rgb, read_exr(want).rgb, rtol=1e-6)
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []
    assert expected.returncode == 0


def test_a_disk_that_fills_in_a_later_pass_keeps_and_names_the_earlier_pass(
    monkeypatch, scene_file, tmp_path
):
    """--write-passes: pass 1's four files are in place when writing pass 2's fails (the
    disk is full): exit 2, pass 1's files stay complete, and the message says whose they
    are; no temporaries."""
    import errno

    from spectral.io import exr

    expected = render_both(scene_file, tmp_path, "two", "--samples", "2")
    real, calls = exr._write, []

    def write(target, *args, **kwargs):
        calls.append(target)
        if len(calls) > 3:  # pass 1 wrote its two model EXRs and its spectral EXR
            raise OSError(errno.ENOSPC, "No space left on device", str(target))
        real(target, *args, **kwargs)

    monkeypatch.setattr(exr, "_write", write)
    done = render_both(scene_file, tmp_path, "x", "--write-passes")
    assert done.returncode == 2, done.stderr
    assert "No space left on device" in done.stderr
    assert "; the files of pass 1 (2 samples per pixel) are kept, complete: " in done.stderr
    assert str(tmp_path / "x.spectral-model.exr") in done.stderr
    for got, want in zip(outputs_of(tmp_path, "x"), outputs_of(tmp_path, "two"), strict=True):
        assert got.is_file()
        if got.suffix == ".exr":
            np.testing.assert_allclose(read_exr(got).rgb, read_exr(want).rgb, rtol=1e-6)
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []
    assert expected.returncode == 0


def test_a_second_ctrl_c_names_the_pass_it_keeps(monkeypatch, scene_file, tmp_path):
    interrupt_during(monkeypatch, 3, signals=2)
    done = render_both(scene_file, tmp_path, "x", "--write-passes")
    assert done.returncode == 130
    assert "spectral: interrupted; the files of pass 2 (4 samples per pixel) are kept" in (
        done.stderr
    )


def test_a_second_ctrl_c_without_write_passes_leaves_nothing(monkeypatch, scene_file, tmp_path):
    interrupt_during(monkeypatch, 2, signals=2)
    done = render_both(scene_file, tmp_path, "x")
    assert done.returncode == 130
    assert "no partial output left" in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.toml"]


def test_ctrl_c_while_a_pass_is_written_stops_before_the_next_pass():
    seen = []

    def on_pass(state, last):
        seen.append((state.passes, last))
        if state.passes == 1:
            signal.raise_signal(signal.SIGINT)  # as if it came during the pass's write

    done = passes(scene(samples=8), models=("spectral",), pass_samples=2, on_pass=on_pass)
    assert done.stopped == "interrupted"
    assert (done.passes, done.sums.samples) == (1, 2)
    assert seen == [(1, False)]


# --- bad input ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "options, message",
    [
        (["--time", "0"], "--time 0: expected a wall time in seconds, a number above 0"),
        (["--time", "-2"], "--time -2: expected a wall time"),
        (["--time", "nan"], "--time nan: expected"),
        (["--time", "soon"], "--time soon: expected"),
        (["--target-noise", "0"], "--target-noise 0: expected a relative standard error"),
        (["--target-noise", "1.5"], "up to 1"),
        (["--pass-samples", "0"], "--pass-samples 0: expected a whole number"),
        (["--pass-samples", "2.5"], "--pass-samples 2.5: expected"),
    ],
)
def test_bad_pass_options_are_located_and_write_nothing(scene_file, tmp_path, options, message):
    done = run_cli("render", scene_file, "--out", tmp_path / "x.exr", *options, cwd=tmp_path)
    assert done.returncode == 2
    assert message in done.stderr
    assert "Traceback" not in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.toml"]


def test_passes_need_the_path_integrator(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(SCENE.replace('integrator = "path"', 'integrator = "direct"'))
    done = run_cli("render", path, "--out", tmp_path / "x.exr", "--time", "5", cwd=tmp_path)
    assert done.returncode == 2
    assert 'integrator is "direct" (set integrator = "path"' in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.toml"]


def test_an_unreachable_scheduler_writes_nothing(monkeypatch, scene_file, tmp_path):
    pytest.importorskip("distributed")
    monkeypatch.setenv("SPECTRAL_DASK_TIMEOUT", "0.2")  # nothing listens on 9
    done = run_cli("render", scene_file, "--out", tmp_path / "x.exr", "--scheduler",
                   "tcp://127.0.0.1:9", cwd=tmp_path)  # fmt: skip
    assert done.returncode == 2
    assert (
        "--scheduler tcp://127.0.0.1:9: cannot reach a Dask scheduler within 0.2 s: "
        "Connection refused; nothing was written\n"
    ) in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.toml"]


def test_a_scheduler_without_workers_is_an_error_not_a_hang(monkeypatch, scene_file, tmp_path):
    distributed = pytest.importorskip("distributed")
    monkeypatch.setenv("SPECTRAL_DASK_TIMEOUT", "0.5")
    with distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=":0") as cluster:
        address = cluster.scheduler_address
        done = run_cli("render", scene_file, "--out", tmp_path / "x.exr", "--scheduler",
                       address, cwd=tmp_path)  # fmt: skip
    assert done.returncode == 2
    assert f"--scheduler {address}: no Dask worker joined within 0.5 s" in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.toml"]


def test_the_spectra_films_memory_is_stated_first(scene_file, tmp_path):
    done = run_cli("render", scene_file, "--out", tmp_path / "x.exr", "--samples", "2",
                   "--pass-samples", "1", "--spectral-exr", tmp_path / "x.spectrum.exr",
                   cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    # the film's sums and a pass's: 2 × 16 × 12 pixels × (3 + 2 + 7 bands) float64
    assert "every pixel's spectrum (7 bands, float64) needs 36.0 KiB" in done.stderr
    assert read_exr(tmp_path / "x.spectrum.exr").spectra.shape == (12, 16, 7)
