"""Outputs: checked before any is written, written together or not at all, never in place
of an input or of another output (shade, render and spectra show refuse to replace a file
they read); temporaries removed on errors and signals, renames undone on a signal."""

from __future__ import annotations

import errno
import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO, _env, run_cli, write_text

import spectral as sp
from spectral.errors import SpectralError
from spectral.files import OutputSet, Terminated, atomic_output, signals_raise
from spectral.io.naming import model_outputs

SMALL = ("--resolution", "16x12", "--grid", "400:700:20", "--quiet")


def listing(folder: Path) -> list[str]:
    """Every name under ``folder`` (hidden temporaries too), relative, sorted."""
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def failed(done: subprocess.CompletedProcess, *fragments: str) -> str:
    assert done.returncode == 2, (done.stdout, done.stderr)
    assert done.stderr.startswith("spectral: error: "), done.stderr
    assert "Traceback" not in done.stderr
    for fragment in fragments:
        assert fragment in done.stderr, done.stderr
    return done.stderr


def render(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    return run_cli("render", "colorchecker", *args, *SMALL, cwd=tmp_path)


# --- every output checked before any is written ----------------------------------------------


def test_a_png_named_jpg_fails_before_the_exr_is_written(tmp_path):
    """Regression: `--out x.exr --png p.jpg` wrote x.exr, then failed on the PNG's name."""
    failed(render(tmp_path, "--out", "x.exr", "--png", "p.jpg"), "p.jpg: --png", ".png")
    assert listing(tmp_path) == []


@pytest.mark.parametrize(
    "args",
    [
        ["--out", "x.exr", "--spectral-exr", "x.exr"],
        ["--out", "x.exr", "--spectral-exr", "./sub/../x.exr"],
        ["--out", "x.exr", "--model", "both", "--spectral-exr", "RGB-OUTPUT"],
        ["--out", "x.exr", "--model", "both", "--spectral-exr", "SPECTRAL-OUTPUT"],
    ],
)
def test_two_outputs_on_one_path_are_refused(tmp_path, args):
    """Regression: one output silently replaced the other (exit 0)."""
    (tmp_path / "sub").mkdir()
    names = model_outputs(Path("x.exr"), ("spectral", "rgb"))
    args = [
        {"RGB-OUTPUT": str(names["rgb"]), "SPECTRAL-OUTPUT": str(names["spectral"])}.get(a, a)
        for a in args
    ]
    failed(render(tmp_path, *args), "--spectral-exr and --out", "name the same file")
    assert listing(tmp_path) == ["sub"]


def test_a_link_to_another_output_is_the_same_file(tmp_path):
    (tmp_path / "x.exr").write_bytes(b"old")
    (tmp_path / "link.exr").symlink_to("x.exr")
    failed(render(tmp_path, "--out", "x.exr", "--spectral-exr", "link.exr"), "same file")
    assert (tmp_path / "x.exr").read_bytes() == b"old"


def test_shade_refuses_to_replace_its_own_input_and_keeps_its_mode(tmp_path):
    """Regression: `shade v.txt --out v.txt` replaced its input and turned 0444 into 0644."""
    vertices = write_text(tmp_path / "v.txt", "0 0 0 0 0 1\n")
    vertices.chmod(0o444)
    for out in ("v.txt", "./v.txt", str(vertices)):
        failed(run_cli("shade", "v.txt", "--out", out, cwd=tmp_path), "would replace the vertex")
    assert vertices.read_text() == "0 0 0 0 0 1\n"
    assert stat.S_IMODE(vertices.stat().st_mode) == 0o444
    scene = write_text(tmp_path / "s.toml", '[[lights]]\nkind = "ambient"\n')
    done = run_cli("shade", "v.txt", "--scene", "s.toml", "--out", "s.toml", cwd=tmp_path)
    failed(done, "s.toml")  # not a vertex format, and the scene besides
    assert scene.read_text() == '[[lights]]\nkind = "ambient"\n'


def test_a_read_only_output_is_refused_and_a_replaced_one_keeps_its_mode(tmp_path):
    write_text(tmp_path / "v.txt", "0 0 0 0 0 1\n")
    locked = write_text(tmp_path / "locked.txt", "keep\n")
    locked.chmod(0o444)
    failed(run_cli("shade", "v.txt", "--out", "locked.txt", cwd=tmp_path), "read-only")
    assert locked.read_text() == "keep\n"
    private = write_text(tmp_path / "private.txt", "old\n")
    private.chmod(0o600)
    assert run_cli("shade", "v.txt", "--out", "private.txt", cwd=tmp_path).returncode == 0
    assert private.read_text() != "old\n"
    assert stat.S_IMODE(private.stat().st_mode) == 0o600


def _two_renders(folder: Path) -> None:
    space = sp.colour_space("srgb-linear")
    image = np.full((4, 6, 3), 0.5, dtype=np.float32)
    sp.write_rgb_exr(folder / "a.exr", image, space)
    sp.write_rgb_exr(folder / "b.exr", image * 0.9, space)


def test_compare_refuses_to_overwrite_its_mask_or_inputs(tmp_path):
    """Regression: `compare --mask out/difference.png --out out` overwrote the mask."""
    _two_renders(tmp_path)
    (tmp_path / "out").mkdir()
    from PIL import Image

    Image.fromarray(np.ones((4, 6), dtype=np.uint8)).save(tmp_path / "out" / "difference.png")
    mask = (tmp_path / "out" / "difference.png").read_bytes()
    before = listing(tmp_path)
    done = run_cli(
        "compare", "a.exr", "b.exr", "--mask", "out/difference.png", "--out", "out", cwd=tmp_path
    )
    failed(done, "would replace the --mask")
    assert (tmp_path / "out" / "difference.png").read_bytes() == mask
    assert listing(tmp_path) == before
    # A render that sits where the report goes is refused too.
    (tmp_path / "a.exr").rename(tmp_path / "out" / "stats.json")
    done = run_cli("compare", "out/stats.json", "b.exr", "--out", "out", cwd=tmp_path)
    failed(done, "would replace the first render")


def test_compare_writes_its_three_files_into_a_new_folder(tmp_path):
    _two_renders(tmp_path)
    done = run_cli("compare", "a.exr", "b.exr", "--out", "new/report", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert listing(tmp_path / "new" / "report") == [
        "difference.png",
        "side_by_side.png",
        "stats.json",
    ]


# --- outputs appear together ------------------------------------------------------------------


def test_a_failing_png_leaves_no_exr(tmp_path, monkeypatch):
    """The EXRs are complete before the PNG is written; a failure there (here a full disk)
    must not leave them, and the message names the file."""
    import spectral.io.png

    def full_disk(path, *args, **kwargs):
        with atomic_output(path) as tmp:
            tmp.write_bytes(b"\x89PNG partial")
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(spectral.outputs, "write_png", full_disk)
    monkeypatch.setattr(spectral.io.png, "write_png", full_disk)
    done = render(tmp_path, "--out", "x.exr", "--spectral-exr", "c.exr", "--png", "p.png")
    failed(done, "p.png: cannot write (No space left on device)")
    assert listing(tmp_path) == []


def test_an_interrupt_between_outputs_leaves_none(tmp_path, monkeypatch):
    """Regression: SIGINT after the RGB EXR left it without its spectral EXR."""
    import spectral.outputs

    def interrupted(path, *args, **kwargs):
        with atomic_output(path) as tmp:
            tmp.write_bytes(b"partial")
            raise KeyboardInterrupt

    monkeypatch.setattr(spectral.outputs, "write_spectral_exr", interrupted)
    done = render(tmp_path, "--out", "x.exr", "--spectral-exr", "c.exr")
    assert done.returncode == 130 and "interrupted" in done.stderr
    assert listing(tmp_path) == []


def test_sigterm_in_process_cleans_up_and_restores_the_handler(tmp_path, monkeypatch):
    """SIGTERM raises Terminated while a command runs (so temporaries are removed); the
    handler it replaced is back when main() returns."""
    import spectral.outputs

    seen = []

    def killed(path, *args, **kwargs):
        seen.append(signal.getsignal(signal.SIGTERM))
        with atomic_output(path) as tmp:
            tmp.write_bytes(b"partial")
            raise Terminated(signal.SIGTERM)

    before = signal.getsignal(signal.SIGTERM)
    monkeypatch.setattr(spectral.outputs, "write_spectral_exr", killed)
    done = render(tmp_path, "--out", "x.exr", "--spectral-exr", "c.exr")
    assert done.returncode == 128 + signal.SIGTERM and "SIGTERM" in done.stderr
    assert listing(tmp_path) == []
    assert seen and seen[0] not in (signal.SIG_DFL, before)
    assert signal.getsignal(signal.SIGTERM) is before


def test_signals_raise_leaves_ignored_signals_alone():
    previous = signal.signal(signal.SIGHUP, signal.SIG_IGN)
    try:
        with signals_raise():
            assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
            assert signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    finally:
        signal.signal(signal.SIGHUP, previous)


def test_sigterm_during_the_spectral_exr_write_leaves_nothing(tmp_path):
    """A real process: SIGTERM while the spectral EXR's temporary is being written. Before,
    the `.NAME.XXXX.exr` temporaries stayed behind (and the RGB EXR of the set)."""
    cmd = [sys.executable, "-m", "spectral", "render", "colorchecker", "--out", "x.exr"]
    cmd += ["--spectral-exr", "cube.exr", "--grid", "400:700:1", "--resolution", "200x150"]
    env = dict(_env(), PYTHONPATH=str(REPO))
    proc = subprocess.Popen(
        [*cmd, "--quiet"], cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    deadline = time.monotonic() + 120
    try:
        while not list(tmp_path.glob(".cube.exr.*")):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the spectral EXR write never started"
            time.sleep(0.002)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert b"SIGTERM" in err and b"Traceback" not in err
    assert listing(tmp_path) == [], err


def test_a_failing_demo_leaves_no_folder(tmp_path, monkeypatch):
    """Regression: a demo that failed part-way left its (empty or partial) output folder."""
    import spectral.io.vertices

    calls = []
    real = spectral.io.vertices._write_ply

    def fail_third(*args):
        calls.append(1)
        if len(calls) == 3:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real(*args)

    monkeypatch.setattr(spectral.io.vertices, "_write_ply", fail_third)
    done = run_cli("demo", "--out", "demo/out", "--vertices", "3", cwd=tmp_path)
    failed(done, "No space left on device", ".ply")
    assert listing(tmp_path) == []
    monkeypatch.setattr(spectral.io.vertices, "_write_ply", real)
    done = run_cli("demo", "--out", "demo/out", "--vertices", "3", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert len(list((tmp_path / "demo" / "out").glob("*.ply"))) == 6


# --- messages name the file -------------------------------------------------------------------


def test_a_full_disk_in_shade_names_the_output(tmp_path, monkeypatch):
    """Regression: ENOSPC in shade printed '[Errno 28] No space left on device' only."""
    import spectral.io.vertices

    def full_disk(tmp, *args):
        Path(tmp).write_text("0 0 0")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(spectral.io.vertices, "_write_text", full_disk)
    write_text(tmp_path / "v.txt", "0 0 0 0 0 1\n")
    done = run_cli("shade", "v.txt", "--out", "o.txt", cwd=tmp_path)
    failed(done, "o.txt: cannot write (No space left on device)")
    assert listing(tmp_path) == ["v.txt"]


def test_a_full_disk_in_a_plot_names_the_figure(tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    def full_disk(self, *args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(Figure, "savefig", full_disk)
    done = run_cli("spectra", "show", "gold", "--plot", "gold.svg", cwd=tmp_path)
    failed(done, "gold.svg: cannot write (No space left on device)")
    assert listing(tmp_path) == []


# --- the output set itself --------------------------------------------------------------------


def test_a_rename_failing_part_way_restores_the_files_replaced(tmp_path, monkeypatch):
    old = write_text(tmp_path / "a.txt", "old a\n")
    renames = []
    real_replace = os.replace

    def replace(src, dst):
        renames.append(Path(dst).name)
        if Path(dst).name == "b.txt":
            raise OSError(errno.EIO, os.strerror(errno.EIO))
        real_replace(src, dst)

    with pytest.raises(SpectralError, match=r"b\.txt: cannot write .*no output was written"):
        with OutputSet() as outputs:
            for name in ("a.txt", "b.txt"):
                outputs.file(tmp_path / name)
            monkeypatch.setattr(os, "replace", replace)
            for name in ("a.txt", "b.txt"):
                with atomic_output(tmp_path / name) as tmp:
                    tmp.write_text(f"new {name}\n")
    assert renames[:2] == ["a.txt", "b.txt"]
    assert old.read_text() == "old a\n"
    assert listing(tmp_path) == ["a.txt"]


def test_a_file_written_twice_in_one_set_is_an_error(tmp_path):
    with pytest.raises(SpectralError, match="written twice"):
        with OutputSet():
            for _ in range(2):
                with atomic_output(tmp_path / "a.txt") as tmp:
                    tmp.write_text("x")
    assert listing(tmp_path) == []


def test_nothing_appears_before_the_set_is_done(tmp_path):
    with OutputSet() as outputs:
        outputs.folder(tmp_path / "new", "--out")
        with atomic_output(tmp_path / "new" / "a.txt") as tmp:
            tmp.write_text("a")
        assert listing(tmp_path / "new") != ["a.txt"]
        assert not (tmp_path / "new" / "a.txt").exists()
    assert (tmp_path / "new" / "a.txt").read_text() == "a"
    assert listing(tmp_path / "new") == ["a.txt"]


def test_a_worker_thread_does_not_join_the_main_threads_set(tmp_path):
    import threading

    def write():
        with atomic_output(tmp_path / "worker.txt") as tmp:
            tmp.write_text("w")

    with OutputSet():
        worker = threading.Thread(target=write)
        worker.start()
        worker.join()
        assert (tmp_path / "worker.txt").read_text() == "w"  # renamed at once, its own file


# --- memory: stated before allocating, refused when it cannot fit -----------------------------


def test_a_render_that_cannot_fit_is_refused_before_it_starts(tmp_path, monkeypatch):
    """Regression: a 3840x2160, 1 nm render with --spectral-exr ran until numpy's
    _ArrayMemoryError inside the finite-values check."""
    import spectral.memory

    monkeypatch.setattr(spectral.memory, "available_bytes", lambda: 256 << 20)
    started = time.perf_counter()
    done = run_cli(
        "render", "colorchecker", "--out", "x.exr", "--spectral-exr", "c.exr",
        "--resolution", "3840x2160", "--grid", "400:700:1", cwd=tmp_path,
    )  # fmt: skip
    message = failed(done, "--resolution 3840x2160", "--spectral-exr (301 bands)")
    assert (
        "a coarser --grid step or no --spectral-exr" in message
        and "0.25 GiB is available" in message
    )
    assert time.perf_counter() - started < 10  # refused, not rendered
    assert listing(tmp_path) == []


def test_the_library_render_refuses_too(monkeypatch):
    import spectral.memory

    monkeypatch.setattr(spectral.memory, "available_bytes", lambda: 1 << 20)
    scene = sp.load_scene("colorchecker")
    camera = scene.camera.with_resolution(640, 480)
    with pytest.raises(SpectralError, match=r"640x480 render .*smaller resolution"):
        sp.render(scene, ("spectral",), keep_spectra=True, camera=camera)


def test_a_large_render_states_its_memory_first(tmp_path, monkeypatch):
    import spectral.memory

    monkeypatch.setattr(spectral.memory, "NOTE_BYTES", 0)
    done = render(tmp_path, "--out", "x.exr")
    assert done.returncode == 0, done.stderr  # --quiet: no note
    assert "needs about" not in done.stderr
    done = run_cli(
        "render", "colorchecker", "--out", "x.exr", "--resolution", "16x12", cwd=tmp_path
    )
    assert "note: --resolution 16x12 with --model spectral needs about" in done.stderr


def test_render_memory_counts_the_arrays_a_render_holds():
    from spectral.renderer.render import render_memory

    uhd = render_memory(3840, 2160, 301, ("spectral",), keep_spectra=True)
    cube = 3840 * 2160 * 301 * 4
    assert uhd.arrays == cube + 3840 * 2160 * (12 + 4)  # cube, image, object ids
    assert uhd.peak > cube and uhd.rendering > 0
    big = render_memory(16384, 16384, 61, ("spectral", "rgb"), png=True)
    assert big.arrays == 16384**2 * (2 * 12 + 4)
    assert big.saving >= 16384**2 * 8  # at least the float64 ΔE map
    half = render_memory(64, 48, 61, ("spectral",), keep_spectra=True, half=True)
    assert half.saving >= 64 * 48 * 61 * 2  # the float16 copies of the bands


def test_a_vertex_demo_that_cannot_fit_is_refused(tmp_path):
    """Regression: `demo --vertices 100000000` ended in a memory traceback."""
    done = run_cli("demo", "--out", "d", "--vertices", "100000000", cwd=tmp_path)
    failed(done, "--vertices 100000000", "use fewer --vertices", "GiB")
    assert listing(tmp_path) == []


def test_checking_values_needs_no_full_size_temporaries():
    import tracemalloc

    from spectral.io.exr import check_values

    huge = np.broadcast_to(np.float32(1.0), (4096, 2048, 32))  # 1 GiB seen, none held
    tracemalloc.start()
    try:
        check_values(huge, "cube", half=True)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 48 << 20  # a full-size boolean mask would be 256 MiB
    bad = np.zeros((6, 8, 3), dtype=np.float32)
    bad[3, 5, 1] = np.nan
    bad[4, 0, 0] = np.inf
    with pytest.raises(SpectralError, match=r"2 NaN or infinite values \(first at row 3, column 5"):
        check_values(bad, "x.exr: RGB image", half=False)


def test_the_spectral_exr_is_written_from_the_render_without_copies(tmp_path):
    """The render keeps its cube band by band, so the writer passes each band on as it is
    (before, it made contiguous copies of every band: a second cube in memory)."""
    import tracemalloc

    scene = sp.load_scene("colorchecker")
    result = sp.render(
        scene, ("spectral",), keep_spectra=True, camera=scene.camera.with_resolution(256, 192)
    )
    assert all(result.spectra[..., i].flags.c_contiguous for i in range(3))
    tracemalloc.start()
    try:
        sp.save_render(result, tmp_path / "x.exr", spectral_exr=tmp_path / "c.exr")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    # Per-band copies would be a second cube; what is left are checks in blocks and the
    # R, G, B and object-id planes.
    assert peak < result.spectra.nbytes / 2, (peak, result.spectra.nbytes)
    back = sp.read_exr(tmp_path / "c.exr")
    np.testing.assert_array_equal(back.spectra, result.spectra)


# --- vertex outputs ---------------------------------------------------------------------------


def test_a_ply_keeps_coordinates_beyond_float32(tmp_path):
    """Regression: a 1e308 coordinate became inf in the PLY (its float32 fields)."""
    from plyfile import PlyData

    from spectral.io.vertices import write_vertices

    positions = np.array([[1e308, -2.5e300, 0.0], [1.0, 2.0, 3.0]])
    colours = np.array([[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]])
    write_vertices(tmp_path / "far.ply", positions, colours, {"delta_e2000": np.array([1.0, 2.0])})
    vertex = PlyData.read(str(tmp_path / "far.ply"))["vertex"]
    assert vertex["x"][0] == 1e308 and vertex["y"][0] == -2.5e300
    assert vertex.data.dtype["x"] == np.dtype("<f8")
    assert vertex.data.dtype["red"] == np.dtype("<f4")  # columns that fit stay float32
    write_vertices(tmp_path / "near.ply", positions[1:], colours[1:])
    assert PlyData.read(str(tmp_path / "near.ply"))["vertex"].data.dtype["x"] == np.dtype("<f4")


@pytest.mark.parametrize("column", ["positions", "colours", "extra"])
def test_non_finite_vertex_values_are_refused_before_writing(tmp_path, column):
    from spectral.io.vertices import write_vertices

    values = {
        "positions": np.zeros((3, 3)),
        "colours": np.full((3, 3), 0.5),
        "extra": np.ones(3),
    }
    values[column][1] = np.inf if column == "positions" else np.nan
    name = {"positions": "position", "colours": "colour", "extra": "delta_e2000"}[column]
    for out, eight_bit in (("o.ply", True), ("o.txt", False)):
        with pytest.raises(SpectralError, match=rf"{out}: vertex 1: {name} is NaN or infinite"):
            write_vertices(
                tmp_path / out,
                values["positions"],
                values["colours"],
                {"delta_e2000": values["extra"]},
                eight_bit,
            )
    assert listing(tmp_path) == []


def test_shading_more_vertices_than_fit_is_refused(tmp_path, monkeypatch):
    import spectral.memory

    write_text(tmp_path / "v.txt", "0 0 0 0 0 1\n" * 100)
    monkeypatch.setattr(spectral.memory, "available_bytes", lambda: 1000)
    done = run_cli("shade", "v.txt", "--out", "o.txt", cwd=tmp_path)
    failed(done, "v.txt: shading 100 vertices needs about", "split the file")
    assert listing(tmp_path) == ["v.txt"]


# --- a signal during the final renames ------------------------------------------------------


def test_termination_inside_the_renames_undoes_them(tmp_path, monkeypatch):
    """A Terminated raised by the second rename (a SIGTERM handled meanwhile): the first
    output gets its old contents back, the second never appears, no temporary is left."""
    import os

    from spectral import files
    from spectral.files import OutputSet, Terminated

    old = tmp_path / "a.txt"
    old.write_text("old contents")
    new = tmp_path / "b.txt"
    real_replace = os.replace
    calls = []

    def replace(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise Terminated(15)
        real_replace(src, dst)

    monkeypatch.setattr(files.os, "replace", replace)
    with pytest.raises(Terminated), OutputSet() as outputs:
        for target in (old, new):
            outputs.file(target)
            with outputs.writing(target) as tmp:
                tmp.write_text("new contents")
    assert old.read_text() == "old contents"
    assert not new.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]


def test_a_signal_in_a_critical_section_is_raised_when_it_ends():
    import signal

    from spectral.files import Terminated, _raise_terminated, _signals_held, signals_raise

    reached = []
    with pytest.raises(Terminated) as stopped, signals_raise():  # as the command line runs
        with _signals_held():
            _raise_terminated(signal.SIGTERM, None)  # the handler, while a section is open
            reached.append("after the handler")
    assert reached == ["after the handler"] and stopped.value.signum == signal.SIGTERM
    # Real signals to the process: SIGTERM under signals_raise, SIGINT's own handler.
    with pytest.raises(Terminated), signals_raise():
        with _signals_held():
            signal.raise_signal(signal.SIGTERM)
            reached.append("after SIGTERM")
    with pytest.raises(KeyboardInterrupt):
        with _signals_held():
            signal.raise_signal(signal.SIGINT)
            reached.append("after SIGINT")
    assert reached[1:] == ["after SIGTERM", "after SIGINT"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    with pytest.raises(Terminated), signals_raise():
        _raise_terminated(signal.SIGTERM, None)  # no section open: raised at once


# --- no command replaces a file it reads ----------------------------------------------------


REFLECTANCE = "wavelength_nm,value\n400,0.5\n700,0.5\n"


SCENE = """
[settings]
grid = {{start = 400, stop = 700, step = 20}}
[camera]
position = [0, 0, 5]
look_at = [0, 0, 0]
fov = 40
resolution = [8, 6]
[[lights]]
kind = "directional"
spectrum = "cie:D65"
direction = [0, 0, 1]
[[materials]]
name = "grey"
diffuse = "refl.csv"
[[objects]]
kind = "{kind}"
{geometry}
material = "grey"
"""


TRIANGLE_PLY = """ply
format ascii 1.0
element vertex 3
property float x
property float y
property float z
element face 1
property list uchar int vertex_indices
end_header
0 0 0
1 0 0
0 1 0
3 0 1 2
"""


def _unchanged(folder, files):
    """Every file in ``folder`` is one of ``files`` (name → text) with that text."""
    assert {p.name: p.read_text() for p in folder.iterdir()} == files


def test_shade_refuses_to_replace_its_material_csv(tmp_path):
    (tmp_path / "v.txt").write_text("0 0 0 0 0 1\n")
    (tmp_path / "refl.csv").write_text(REFLECTANCE)
    done = run_cli("shade", "v.txt", "--material", "refl.csv", "--out", "refl.csv", cwd=tmp_path)
    assert done.returncode == 2
    assert "refl.csv: --out would replace the spectrum CSV the command reads" in done.stderr
    assert "not a reflectance spectrum" not in done.stderr
    _unchanged(tmp_path, {"v.txt": "0 0 0 0 0 1\n", "refl.csv": REFLECTANCE})


@pytest.mark.parametrize(
    ("kind", "geometry", "out"),
    [
        ("sphere", "center = [0, 0, 0]\nradius = 1", "refl.csv"),  # a material's CSV
        ("mesh", 'file = "m.ply"', "m.ply"),  # a mesh the scene names
    ],
)
def test_shade_refuses_to_replace_a_file_its_scene_reads(tmp_path, kind, geometry, out):
    files = {
        "v.txt": "0 0 0 0 0 1\n",
        "refl.csv": REFLECTANCE,
        "m.ply": TRIANGLE_PLY,
        "s.toml": SCENE.format(kind=kind, geometry=geometry),
    }
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    done = run_cli("shade", "v.txt", "--scene", "s.toml", "--out", out, cwd=tmp_path)
    assert done.returncode == 2
    assert f"{out}: --out would replace the " in done.stderr and "the command reads" in done.stderr
    _unchanged(tmp_path, files)
    # The same scene with another output is fine.
    done = run_cli("shade", "v.txt", "--scene", "s.toml", "--out", "o.txt", cwd=tmp_path)
    assert done.returncode == 0, done.stderr


def test_render_refuses_to_replace_a_file_its_scene_reads(tmp_path):
    """The scene's CSV is a link to the file --png names: the same file, resolved."""
    (tmp_path / "data.png").write_text(REFLECTANCE)
    (tmp_path / "refl.csv").symlink_to("data.png")
    scene = SCENE.format(kind="sphere", geometry="center = [0, 0, 0]\nradius = 1")
    (tmp_path / "s.toml").write_text(scene)
    done = run_cli("render", "s.toml", "--out", "x.exr", "--png", "data.png", cwd=tmp_path)
    assert done.returncode == 2
    assert "data.png: --png would replace the spectrum CSV the command reads" in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data.png", "refl.csv", "s.toml"]
    assert (tmp_path / "data.png").read_text() == REFLECTANCE


def test_reading_outside_an_output_set_is_unaffected(tmp_path):
    from spectral.files import SPECTRUM_MAX_BYTES, OutputSet, read_text

    path = tmp_path / "refl.csv"
    path.write_text(REFLECTANCE)
    assert read_text(path, "spectrum CSV", SPECTRUM_MAX_BYTES) == REFLECTANCE
    outputs = OutputSet()
    outputs.file(path, "--out")  # declared but not active: reads are not checked
    assert read_text(path, "spectrum CSV", SPECTRUM_MAX_BYTES) == REFLECTANCE
    with outputs, pytest.raises(Exception, match="--out would replace the spectrum CSV"):
        read_text(path, "spectrum CSV", SPECTRUM_MAX_BYTES)
    assert path.read_text() == REFLECTANCE


def test_spectra_show_refuses_a_plot_over_the_spectrum_it_reads(tmp_path):
    (tmp_path / "fig.png").write_text(REFLECTANCE)
    (tmp_path / "spec.csv").symlink_to("fig.png")
    done = run_cli("spectra", "show", "spec.csv", "--plot", "fig.png", cwd=tmp_path)
    assert done.returncode == 2
    assert "fig.png: --plot would replace the spectrum CSV the command reads" in done.stderr
    assert (tmp_path / "fig.png").read_text() == REFLECTANCE
    done = run_cli("spectra", "show", "spec.csv", "--plot", "other.png", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "other.png").read_bytes().startswith(b"\x89PNG")
