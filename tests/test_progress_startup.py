"""Start-up cost, colour-science's warnings, progress output and memory of long work."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import warnings

from conftest import REPO


def run_python(code: str, **extra: str) -> subprocess.CompletedProcess:
    """``python -c CODE`` in a fresh interpreter whose environment does not silence
    colour-science (the test session's conftest does), with ``extra`` variables."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("COLOUR_SCIENCE__")}
    env.update(extra)
    env.pop("PYTHONWARNINGS", None)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
    return subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120
    )


# --- start-up -----------------------------------------------------------------------------

STARTUP = """
import json, sys
from spectral.cli import main
try:
    main(["--help"])
except SystemExit:
    pass
after_help = {m: m in sys.modules for m in ("colour", "matplotlib")}
import spectral as sp
scene = sp.load_scene(sp.example_scene_path("colorchecker"))
sp.render(scene, ("spectral",), camera=scene.camera.with_resolution(8, 6), progress=False)
after_render = {m: m in sys.modules for m in ("colour", "matplotlib")}
import colour.plotting
plotting = callable(colour.plotting.plot_single_sd) and "matplotlib.pyplot" in sys.modules
print(json.dumps([after_help, after_render, plotting]))
"""


def test_help_imports_no_colour_science_and_a_render_no_matplotlib(tmp_path):
    """`spectral --help` needs neither; a render needs colour-science's tables, which the
    first process exports to the table cache (importing it), and later ones read from there
    without importing it; nor does it need matplotlib. colour.plotting, loaded lazily by
    the package's import of colour-science, still loads fully when someone asks for it."""
    cache = str(tmp_path / "cache")
    first = run_python(STARTUP, SPECTRAL_CACHE_DIR=cache)
    assert first.returncode == 0, first.stderr
    after_help, after_render, plotting = json.loads(first.stdout.splitlines()[-1])
    assert after_help == {"colour": False, "matplotlib": False}
    assert after_render == {"colour": True, "matplotlib": False}  # the export
    assert plotting is True
    again = run_python(STARTUP, SPECTRAL_CACHE_DIR=cache)
    assert again.returncode == 0, again.stderr
    after_help, after_render, _ = json.loads(again.stdout.splitlines()[-1])
    assert after_render == {"colour": False, "matplotlib": False}  # read from the cache


# --- colour-science's warnings ------------------------------------------------------------

WARNINGS = """
import spectral as sp
from spectral.colour_science import colour, quiet
sp.spectrum_to_xyz(sp.resolve("colorchecker:1"))  # the package's own calls, quietly
colour.utilities.usage_warning("probe outside")
with quiet():
    colour.utilities.usage_warning("probe inside")
"""


def test_importing_spectral_leaves_colour_sciences_warnings_on_for_others():
    """Regression: importing spectral silenced colour-science's usage warnings for the whole
    process (a global filter), so a user's own colour-science calls never warned."""
    done = run_python(WARNINGS)
    assert done.returncode == 0, done.stderr
    assert "probe outside" in done.stderr
    assert "probe inside" not in done.stderr


def test_quiet_silences_only_colour_sciences_warnings_and_only_inside():
    from spectral.colour_science import colour, quiet

    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        with quiet():
            colour.utilities.usage_warning("usage")
            colour.utilities.runtime_warning("runtime")
            warnings.warn("someone else's", UserWarning, stacklevel=1)
        colour.utilities.usage_warning("after")
    assert [str(w.message) for w in seen] == ["someone else's", "after"]


# --- ΔE in bounded memory -----------------------------------------------------------------


def test_delta_e_in_chunks_is_colour_sciences_delta_e_of_the_whole(monkeypatch):
    import numpy as np

    import spectral.colorimetry.difference as difference
    from spectral.colorimetry.spaces import colour_space
    from spectral.colour_science import colour

    rng = np.random.default_rng(7)
    a = rng.uniform(0, 1, (37, 29, 3))
    b = rng.uniform(0, 1, (37, 29, 3))
    b[::3] = a[::3]  # equal colours (skipped, 0) among different ones
    space = colour_space("srgb-linear")
    to_xyz = space.matrix_to_xyz.T
    lab = [colour.XYZ_to_Lab(x @ to_xyz, np.array(space.white_xy)) for x in (a, b)]
    expected = colour.delta_E(lab[0], lab[1], method="CIE 2000")
    monkeypatch.setattr(difference, "DELTA_E_CHUNK", 100)  # 1073 samples: 11 chunks, one short
    np.testing.assert_allclose(difference.delta_e(a, b), expected, rtol=1e-12, atol=1e-12)
    assert np.all(expected[::3] == 0) and np.all(expected[1::3] > 0)
    nan = a.copy()
    nan[0, 0, 1] = np.nan  # a NaN equals nothing, itself included: its ΔE stays NaN
    assert np.isnan(difference.delta_e(nan, nan)[0, 0]) and difference.delta_e(nan, nan)[0, 1] == 0
    # broadcasting against one colour, and one colour alone
    grey = np.array([0.18, 0.18, 0.18])
    np.testing.assert_allclose(
        difference.delta_e(a, grey), difference.delta_e(a, np.broadcast_to(grey, a.shape))
    )
    one = difference.delta_e(a[0, 0], b[0, 0])
    assert one.shape == () and float(one) == float(expected[0, 0])


def test_delta_e_of_a_large_image_holds_no_whole_image_temporaries():
    """Regression: `--model both` at 1920x1080 peaked at 940 MB (one model: 210 MB) because
    colour-science's ΔE 2000 made ~40 float64 copies of the whole image at once."""
    import tracemalloc

    import numpy as np

    from spectral import delta_e

    rng = np.random.default_rng(3)
    a = rng.uniform(0, 1, (512, 512, 3)).astype(np.float32)
    b = (a * rng.uniform(0.9, 1.1, a.shape)).astype(np.float32)
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        de = delta_e(a, b)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert de.shape == (512, 512) and 0 < float(de.mean()) < 10
    # The result is 2 MB; in chunks the peak is ~13 MiB, in one piece it was ~88 MiB.
    assert peak < 24 * 2**20, f"peak {peak / 2**20:.0f} MiB"


# --- progress bars ------------------------------------------------------------------------


def test_bars_show_only_when_asked_or_on_a_terminal(capsys):
    from spectral.progress import Stages, bar

    list(bar(range(3), True, "shown"))
    list(bar(range(3), False, "hidden"))
    list(bar(range(3), None, "auto"))  # stderr is captured here: not a terminal
    with Stages(["reading", "writing"], True, "stages") as stages:
        stages.next()
    err = capsys.readouterr().err
    assert "shown" in err and "/3" in err
    assert "hidden" not in err and "auto" not in err
    assert "stages" in err and "reading" in err and "writing" in err


def _render_with_stderr_on(terminal: bool, size: tuple[int, int] | None, folder) -> str:
    """What ``spectral render`` (320x240, numpy backend) writes to stderr (and stdout): on
    a pseudo-terminal of ``size`` (columns, lines; None: never sized, as script(1) opens
    one when it is not run from a terminal), or with ``terminal`` False on a pipe."""
    import fcntl
    import pty
    import select
    import struct
    import termios
    import time

    env = {k: v for k, v in os.environ.items() if k not in ("COLUMNS", "LINES")}
    env |= {"SPECTRAL_BACKEND": "numpy", "COLOUR_SCIENCE__FILTER_USAGE_WARNINGS": "1"}
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
    args = [sys.executable, "-m", "spectral", "render", "colorchecker"]
    args += ["--resolution", "320x240", "--out", str(folder / "x.exr")]
    if not terminal:
        done = subprocess.run(args, env=env, capture_output=True, text=True, timeout=60)
        assert done.returncode == 0, done.stderr
        return done.stdout + done.stderr
    master, slave = pty.openpty()
    if size is not None:
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", size[1], size[0], 0, 0))
    child = subprocess.Popen(args, env=env, stdin=slave, stdout=slave, stderr=slave)
    os.close(slave)
    chunks, deadline = [], time.monotonic() + 60
    try:
        while time.monotonic() < deadline:
            if not select.select([master], [], [], 1)[0]:
                if child.poll() is not None:
                    break
                continue
            try:
                data = os.read(master, 65536)
            except OSError:  # EIO: the child closed its end
                break
            if not data:
                break
            chunks.append(data)
    finally:
        os.close(master)
        assert child.wait(timeout=60) == 0
    (folder / "x.exr").unlink()
    return b"".join(chunks).decode("utf-8", "replace")


def test_a_render_shows_its_bar_on_a_terminal_and_none_in_a_pipe(tmp_path):
    """On a pseudo-terminal, sized or not (script(1) run from no terminal gives a 0 × 0
    one, which tqdm took as −1 columns and drew nothing), the tile bar shows on stderr; on
    a pipe (a CI log) there is none."""
    for size in (None, (100, 30)):
        shown = _render_with_stderr_on(True, size, tmp_path)
        bars = [line for line in shown.split("\r") if "render:" in line and "%|" in line]
        assert bars and "tile/s" in shown, (size, shown)
        assert all(len(line) < (size or (80,))[0] for line in bars)  # within the width
        assert "rendered 320x240" in shown
    piped = _render_with_stderr_on(False, None, tmp_path)
    assert "rendered 320x240" in piped
    assert "%|" not in piped and "tile/s" not in piped and "\r" not in piped


def test_an_unsized_terminal_is_taken_as_columns_and_lines_or_80_by_24(monkeypatch):
    import fcntl
    import io
    import pty
    import struct
    import termios

    from spectral.progress import unsized_terminal_shape

    master, slave = pty.openpty()
    try:
        stream = os.fdopen(os.dup(slave), "w")
        monkeypatch.delenv("COLUMNS", raising=False)
        monkeypatch.delenv("LINES", raising=False)
        assert unsized_terminal_shape(stream) == {"ncols": 79, "nrows": 23}  # tqdm's n − 1
        monkeypatch.setenv("COLUMNS", "120")
        monkeypatch.setenv("LINES", "junk")
        assert unsized_terminal_shape(stream) == {"ncols": 119, "nrows": 23}
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 30, 100, 0, 0))
        assert unsized_terminal_shape(stream) == {}  # a sized terminal: tqdm asks it
        stream.close()
    finally:
        os.close(master)
        os.close(slave)
    assert unsized_terminal_shape(io.StringIO()) == {}  # not a terminal


def test_spectral_exr_written_through_the_byte_counter_is_the_same_file(tmp_path, capsys):
    import numpy as np

    from spectral.io.exr import read_exr, write_spectral_exr

    rng = np.random.default_rng(5)
    cube = rng.uniform(0, 2, (12, 20, 7)).astype(np.float32)
    wavelengths = np.arange(400.0, 701.0, 50.0)
    write_spectral_exr(tmp_path / "plain.exr", cube, wavelengths, cube[..., :3])
    assert capsys.readouterr().err == ""
    write_spectral_exr(tmp_path / "bar.exr", cube, wavelengths, cube[..., :3], progress=True)
    err = capsys.readouterr().err
    assert "writing bar.exr" in err and "B" in err
    assert (tmp_path / "bar.exr").read_bytes() == (tmp_path / "plain.exr").read_bytes()
    np.testing.assert_array_equal(read_exr(tmp_path / "bar.exr").spectra, cube)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bar.exr", "plain.exr"]


def test_save_render_shows_delta_e_and_exr_bars_when_asked(tmp_path, capsys, monkeypatch):
    import spectral as sp
    import spectral.colorimetry.difference

    monkeypatch.setattr(spectral.colorimetry.difference, "DELTA_E_CHUNK", 256)  # 48x32: 6 chunks
    scene = sp.load_scene(sp.example_scene_path("two_lights"))
    result = sp.render(
        scene, keep_spectra=True, camera=scene.camera.with_resolution(48, 32), progress=False
    )
    sp.save_render(result, tmp_path / "a.exr", spectral_exr=tmp_path / "a.cube.exr")
    assert capsys.readouterr().err == ""  # the API is quiet unless asked
    sp.save_render(result, tmp_path / "b.exr", spectral_exr=tmp_path / "b.cube.exr", progress=True)
    err = capsys.readouterr().err
    assert "ΔE 2000" in err and "/6 " in err  # a bar over the six chunks
    assert "writing b.cube.exr" in err


def test_command_line_progress_is_silent_off_a_terminal_and_with_quiet(tmp_path, cli):
    """Bars go to stderr only on a terminal: in a pipe (here) and with --quiet, stderr stays
    empty, for render and shade alike."""
    vertices = tmp_path / "v.txt"
    vertices.write_text("0 0 0 0 0 1\n1 0 0 0 1 1\n")
    for args in (
        ["render", "two_lights", "--out", "r.exr", "--resolution", "16x10", "--model", "both"],
        ["shade", "v.txt", "--out", "s.txt", "--compare"],
        ["shade", "v.txt", "--out", "q.txt", "--compare", "--quiet"],
    ):
        done = cli(*args, cwd=tmp_path)
        assert done.returncode == 0, done.stderr
        assert done.stderr == "", args
    assert (tmp_path / "q.txt").read_text() == (tmp_path / "s.txt").read_text()


def test_vertex_text_written_in_chunks_is_one_table(tmp_path, capsys, monkeypatch):
    import numpy as np

    import spectral.io.vertices as vertices

    monkeypatch.setattr(vertices, "TEXT_ROWS_PER_CHUNK", 7)
    rng = np.random.default_rng(11)
    positions, colours = rng.normal(size=(50, 3)), rng.uniform(0, 1, (50, 3))
    extra = {"delta_e2000": rng.uniform(0, 5, 50)}
    for suffix, delimiter, header in (
        (".csv", ",", "x,y,z,r,g,b,delta_e2000\n"),
        (".xyz", None, ""),
    ):
        out = tmp_path / f"v{suffix}"
        vertices.write_vertices(out, positions, colours, extra, progress=True)
        text = out.read_text()
        assert text.startswith(header) and text.count("\n") == 50 + bool(header)
        table = np.loadtxt(out, delimiter=delimiter, skiprows=int(bool(header)))
        np.testing.assert_allclose(table[:, :3], positions, rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(table[:, 6], extra["delta_e2000"], atol=1e-4)
    assert "writing" in capsys.readouterr().err


def test_loading_a_mesh_shows_a_line_when_the_command_line_asks(tmp_path, capsys):
    """Mesh files load in one trimesh call deep inside scene parsing: a line with the
    elapsed time, following the command line's default (the API stays quiet)."""
    import spectral as sp
    from spectral.progress import activity, default

    (tmp_path / "tetra.obj").write_text(
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"
    )
    scene = {
        "camera": {"position": [0, 0, 5], "resolution": [8, 6]},
        "lights": [{"kind": "directional", "direction": [0, 0, 1]}],
        "materials": [{"name": "m", "diffuse": 0.5}],
        "objects": [{"kind": "mesh", "file": "tetra.obj", "material": "m"}],
    }
    sp.scene_from_dict(scene, "s.toml", tmp_path)
    assert capsys.readouterr().err == ""
    with default(True):
        loaded = sp.scene_from_dict(scene, "s.toml", tmp_path)
    assert "loading tetra.obj" in capsys.readouterr().err
    assert len(loaded.objects) == 1
    with default(True), activity("waiting", progress=False):
        pass
    assert capsys.readouterr().err == ""


def test_exr_compression_runs_on_every_core(tmp_path):
    """OpenEXR's thread pool is empty by default (one thread compresses every block); the
    writer sizes it to the usable cores, unless the caller has sized it."""
    import numpy as np
    import OpenEXR

    import spectral as sp
    from spectral.backend import usable_cores

    image = np.zeros((4, 6, 3), dtype=np.float32)
    sp.write_rgb_exr(tmp_path / "a.exr", image, sp.colour_space("srgb-linear"))
    assert OpenEXR.global_thread_count() == usable_cores()


def test_compare_shows_its_delta_e_bar_when_the_command_line_asks(tmp_path, capsys, monkeypatch):
    import numpy as np

    import spectral as sp
    import spectral.colorimetry.difference
    from spectral.analysis.compare import compare_renders
    from spectral.progress import default

    monkeypatch.setattr(spectral.colorimetry.difference, "DELTA_E_CHUNK", 64)
    rng = np.random.default_rng(2)
    space = sp.colour_space("srgb-linear")
    for name in ("a", "b"):
        sp.write_rgb_exr(tmp_path / f"{name}.exr", rng.uniform(0, 1, (16, 24, 3)), space)
    quiet = compare_renders(tmp_path / "a.exr", tmp_path / "b.exr")
    assert capsys.readouterr().err == ""
    with default(True):
        shown = compare_renders(tmp_path / "a.exr", tmp_path / "b.exr")
    assert "ΔE 2000" in capsys.readouterr().err
    assert shown["stats"] == quiet["stats"]
