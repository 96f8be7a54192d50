"""The command line's contract under generated and mutated input (hypothesis).

For every command: exit 0 with complete outputs, or exit 2 with a ``spectral: error:``
message and nothing new on disk (no output, no temporary file); never a traceback, never
a hang. Scene files, CSV spectra and vertex files are generated valid, then mutated at the
byte level (numbers swapped for extreme values, lines dropped or added, junk and
non-UTF-8 bytes inserted, truncation).

The suite runs a small, derandomised number of examples per input kind;
``SPECTRAL_FUZZ_EXAMPLES=500`` runs more, with fresh random draws.
"""

from __future__ import annotations

import contextlib
import functools
import os
import signal
import tempfile
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

LONG_RUN = "SPECTRAL_FUZZ_EXAMPLES" in os.environ
EXAMPLES = int(os.environ.get("SPECTRAL_FUZZ_EXAMPLES", "12"))
HANG_SECONDS = 60  # one command on a tiny input; more means it hangs

FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=not LONG_RUN,  # the suite sees the same examples every run
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

# --- valid inputs ---------------------------------------------------------------------------

LIGHT_SPECTRA = [
    '"cie:D65"',
    '"cie:A"',
    '"cie:F11"',
    '"led:450"',
    '"blackbody:3000"',
    "[1, 0.5, 0.2]",
]
REFLECTANCES = ['"colorchecker:red"', '"colorchecker:cyan"', '"constant:0.5"', "[0.2, 0.4, 0.6]"]


@st.composite
def scene_texts(draw) -> str:
    """A small valid scene: one or two lights, materials and objects, a tiny camera."""
    step = draw(st.sampled_from([10, 20, 50]))
    shading = draw(st.sampled_from(["classic", "physical"]))
    shadows = draw(st.booleans())
    lines = [
        "[settings]",
        f'grid = "400:700:{step}"',
        f'shading = "{shading}"',
        f"shadows = {'true' if shadows else 'false'}",
        "",
        "[camera]",
        f"position = [0, {draw(st.integers(1, 4))}, 6]",
        "look_at = [0, 0, 0]",
        f"fov = {draw(st.integers(20, 70))}",
        "resolution = [8, 6]",
    ]
    amount = {"classic": "intensity", "physical": "irradiance"}[shading]
    for i in range(draw(st.integers(1, 2))):
        kind = draw(st.sampled_from(["directional", "point", "spot", "ambient"]))
        lines += ["", "[[lights]]", f'kind = "{kind}"']
        lines.append(f"spectrum = {draw(st.sampled_from(LIGHT_SPECTRA))}")
        if kind == "directional":
            lines += [f"direction = [1, {i + 1}, 2]", f"{amount} = 1.0"]
        elif kind in ("point", "spot"):
            key = "intensity" if shading == "classic" else "power"
            lines += [f"position = [0, 3, {i + 2}]", f"{key} = 2.0"]
            if kind == "spot":
                cone = draw(st.integers(1, 180))
                lines += ["look_at = [0, 0, 0]", f"cone_angle = {cone}"]
                lines.append(f"falloff_start = {draw(st.integers(0, cone))}")
        else:
            key = "intensity" if shading == "classic" else "radiance"
            lines.append(f"{key} = 0.1")
    names = []
    for i in range(draw(st.integers(1, 2))):
        names.append(f"m{i}")
        lines += [
            "",
            "[[materials]]",
            f'name = "m{i}"',
            f"diffuse = {draw(st.sampled_from(REFLECTANCES))}",
            "specular = 0.05",
            f"exponent = {draw(st.integers(1, 50))}",
        ]
    lines += ["", "[[objects]]", 'kind = "sphere"', "center = [0, 1, 0]", "radius = 1.0"]
    lines.append(f'material = "{names[0]}"')
    if draw(st.booleans()):
        lines += ["", "[[objects]]", 'kind = "plane"', "point = [0, 0, 0]", "normal = [0, 1, 0]"]
        lines.append(f'material = "{names[-1]}"')
    if draw(st.booleans()):
        lines += ["", "[[objects]]", 'kind = "box"', "min = [1, 0, -1]", "max = [2, 1, 0]"]
        lines.append(f'material = "{names[-1]}"')
    return "\n".join(lines) + "\n"


@st.composite
def csv_texts(draw) -> str:
    """A valid emission CSV on 380–780 nm (a light for `light`, a colour for `spectra show`)."""
    step = draw(st.sampled_from([1, 5, 10, 20]))
    header = draw(st.sampled_from(["wavelength_nm,relative", "wavelength_nm,energy"]))
    values = draw(
        st.lists(
            st.floats(0.01, 1, allow_nan=False),
            min_size=len(range(380, 781, step)),
            max_size=len(range(380, 781, step)),
        )
    )
    rows = [f"{w},{v:.6g}" for w, v in zip(range(380, 781, step), values, strict=True)]
    comment = draw(st.sampled_from(["", "# measured\n"]))
    return comment + header + "\n" + "\n".join(rows) + "\n"


@st.composite
def vertex_texts(draw) -> str:
    """A valid 'x y z nx ny nz' vertex list."""
    count = draw(st.integers(1, 30))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    points = rng.uniform(-2, 2, (count, 3))
    normals = rng.normal(size=(count, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    rows = [" ".join(f"{v:.6g}" for v in (*p, *n)) for p, n in zip(points, normals, strict=True)]
    return "# x y z nx ny nz\n" + "\n".join(rows) + "\n"


# --- mutations -------------------------------------------------------------------------------

EXTREMES = [
    b"1e308",
    b"-1e308",
    b"1e400",
    b"-1",
    b"0",
    b"-0",
    b"nan",
    b"inf",
    b"1e-300",
    b"1_000",
    b'"x"',
    b"[]",
    b"[1e200, 1e200, 1e200]",
    b"16384",
    b"1e-9",
    b"",
]
JUNK_LINES = [
    b"[[[[",
    b"key =",
    b"\xe9t\xe9",
    b"\x00\x01\x02",
    b'grid = "400:700:1e-9"',
    b'space = "srgb"',
    b'space = "nonesuch"',
    b"[" * 200,
    b"a = " + b"{x = " * 50,
    b"\xff\xfe",
    b"\xef\xbb\xbf",
    b"wavelength_nm;value",
    b"lambda,R",
    b"500\t50%",
    b"1e308,1e308",
    b"nan,nan",
    b"700,0.5",
    b"-5,1",
]
NUMBER = rb"-?\d+(\.\d+)?([eE][-+]?\d+)?"


@st.composite
def mutated(draw, base: st.SearchStrategy[str]) -> bytes:
    """A valid text, then one to three byte-level mutations."""
    import re

    data = draw(base).encode("utf-8")
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["number", "drop", "insert", "truncate", "bytes", "dup"]))
        lines = data.split(b"\n")
        if op == "number":
            spans = [m.span() for m in re.finditer(NUMBER, data)]
            if spans:
                a, b = draw(st.sampled_from(spans))
                data = data[:a] + draw(st.sampled_from(EXTREMES)) + data[b:]
        elif op == "drop" and len(lines) > 1:
            del lines[draw(st.integers(0, len(lines) - 1))]
            data = b"\n".join(lines)
        elif op == "insert":
            lines.insert(draw(st.integers(0, len(lines))), draw(st.sampled_from(JUNK_LINES)))
            data = b"\n".join(lines)
        elif op == "truncate" and data:
            data = data[: draw(st.integers(0, len(data) - 1))]
        elif op == "bytes":
            at = draw(st.integers(0, len(data)))
            data = data[:at] + draw(st.binary(min_size=1, max_size=8)) + data[at:]
        elif op == "dup" and lines:
            i = draw(st.integers(0, len(lines) - 1))
            lines.insert(i, lines[i])
            data = b"\n".join(lines)
    return data


# --- the contract ----------------------------------------------------------------------------


@contextlib.contextmanager
def hang_guard(seconds: int):
    """Fail (instead of waiting forever) when a command runs longer than ``seconds``."""

    def alarm(signum, frame):
        raise AssertionError(f"the command did not finish within {seconds} s (a hang)")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def files_in(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def check_contract(folder: Path, args: list[str], outputs: list[str], valid: bool) -> None:
    """Run ``spectral ARGS`` in ``folder`` and hold it to the contract. ``outputs``: the
    files a success must leave; ``valid``: the inputs are unmutated, so it must succeed."""
    before = files_in(folder)
    with hang_guard(HANG_SECONDS):
        done = run_cli(*args, cwd=folder)  # an exception other than exit 2 fails the test
    new = files_in(folder) - before
    said = f"spectral {' '.join(args)} → exit {done.returncode}\n{done.stdout}\n{done.stderr}"
    assert "Traceback" not in done.stderr, said
    assert done.returncode in (0, 2), said
    if done.returncode == 2:
        assert not valid, f"a valid input was refused: {said}"
        assert done.stderr.strip(), f"exit 2 without a message: {said}"
        assert "spectral: error:" in done.stderr or "usage:" in done.stderr, said
        assert not new, f"exit 2 left {sorted(new)} behind: {said}"
    else:
        assert set(outputs) <= new, f"exit 0 without {sorted(set(outputs) - new)}: {said}"
        hidden = [n for n in new if Path(n).name.startswith(".")]
        assert not hidden, f"temporary files left: {hidden}: {said}"
        assert new <= set(outputs), f"unexpected files {sorted(new - set(outputs))}: {said}"


def with_input(data: bytes, name: str):
    """A fresh folder holding ``data`` as ``name``; yields the folder."""
    holder = tempfile.TemporaryDirectory(prefix="spectral-fuzz-")
    folder = Path(holder.name)
    (folder / name).write_bytes(data)
    return holder, folder


SPECTRUM_COMMANDS = [
    (["spectra", "show", "s.csv"], []),
    (["spectra", "show", "s.csv", "--plot", "s.png"], ["s.png"]),
    (["light", "s.csv", "--power", "2", "--json"], []),
]
VERTEX_COMMANDS = [
    (["shade", "v.txt", "--out", "o.txt"], ["o.txt"]),
    (["shade", "v.txt", "--out", "o.ply", "--compare"], ["o.ply"]),
]
SCENE_COMMANDS = [
    (["render", "s.toml", "--out", "o.exr"], ["o.exr"]),
    (
        [
            *("render", "s.toml", "--out", "o.exr", "--model", "both", "--png", "o.png"),
            *("--spectral-exr", "o.spectrum.exr", "--half", "--auto-exposure", "--quiet"),
        ],
        ["o.spectral-model.exr", "o.rgb-model.exr", "o.png", "o.spectrum.exr"],
    ),
    (["shade", "v.txt", "--scene", "s.toml", "--out", "o.txt"], ["o.txt"]),
]
VALID_VERTICES = "0 0 0 0 0 1\n1 0 0 0 1 0\n0 1 1 1 0 0\n"


def run_all(
    data: bytes, name: str, commands, valid: bool, companions: dict[str, bytes] | None = None
) -> None:
    """Each command in a fresh folder holding ``data`` as ``name`` (and ``companions``, valid
    files the command also reads)."""
    companions = {"v.txt": VALID_VERTICES.encode(), **(companions or {})}
    for args, outputs in commands:
        holder, folder = with_input(data, name)
        with holder:
            for other, content in companions.items():
                if other != name and other in " ".join(args) + MESH_SCENE:
                    (folder / other).write_bytes(content)
            check_contract(folder, args, outputs, valid)


@FUZZ
@given(
    data=st.one_of(
        csv_texts().map(lambda t: (t.encode(), True)),
        mutated(csv_texts()).map(lambda b: (b, False)),
    )
)
def test_csv_spectra_keep_the_contract(data):
    run_all(data[0], "s.csv", SPECTRUM_COMMANDS, data[1])


@FUZZ
@given(
    data=st.one_of(
        vertex_texts().map(lambda t: (t.encode(), True)),
        mutated(vertex_texts()).map(lambda b: (b, False)),
    )
)
def test_vertex_files_keep_the_contract(data):
    run_all(data[0], "v.txt", VERTEX_COMMANDS, data[1])


@FUZZ
@given(
    data=st.one_of(
        scene_texts().map(lambda t: (t.encode(), True)),
        mutated(scene_texts()).map(lambda b: (b, False)),
    )
)
def test_scene_files_keep_the_contract(data):
    run_all(data[0], "s.toml", SCENE_COMMANDS, data[1])


# --- meshes, EXRs and masks --------------------------------------------------------------------

MESH_SCENE = """
[camera]
position = [0, 1, 5]
look_at = [0, 0, 0]
resolution = [8, 6]

[[lights]]
kind = "directional"
direction = [1, 1, 2]

[[materials]]
name = "m"
diffuse = "colorchecker:red"

[[objects]]
kind = "mesh"
file = "m.obj"
material = "m"
"""
MESH_COMMANDS = [
    (["shade", "m.obj", "--out", "o.ply"], ["o.ply"]),
    (["render", "ms.toml", "--out", "o.exr"], ["o.exr"]),
]


@st.composite
def obj_texts(draw) -> str:
    """A tetrahedron (a closed mesh) with jittered corners, with or without vertex normals."""
    seed = draw(st.integers(0, 2**32 - 1))
    corners = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], dtype=float)
    corners += np.random.default_rng(seed).uniform(-0.2, 0.2, corners.shape)
    lines = ["# tetrahedron"] + [f"v {x:.6g} {y:.6g} {z:.6g}" for x, y, z in corners]
    faces = [(1, 2, 3), (1, 4, 2), (1, 3, 4), (2, 4, 3)]
    if draw(st.booleans()):
        lines += [f"vn {x:.6g} {y:.6g} {z:.6g}" for x, y, z in corners / np.sqrt(3)]
        lines += [f"f {a}//{a} {b}//{b} {c}//{c}" for a, b, c in faces]
    else:
        lines += [f"f {a} {b} {c}" for a, b, c in faces]
    return "\n".join(lines) + "\n"


@st.composite
def binary_mutated(draw, base: bytes) -> bytes:
    """``base`` with one to eight bytes changed, and maybe cut short."""
    data = bytearray(base)
    for _ in range(draw(st.integers(1, 8))):
        data[draw(st.integers(0, len(data) - 1))] = draw(st.integers(0, 255))
    if draw(st.booleans()):
        data = data[: draw(st.integers(0, len(data) - 1))]
    return bytes(data)


@functools.cache
def rendered_pair() -> dict[str, bytes]:
    """Two small renders of one scene (both models) and a mask of their size, as bytes."""
    from PIL import Image

    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        done = run_cli(
            *("render", "two_lights", "--out", "a.exr", "--model", "both"),
            *("--resolution", "16x12", "--quiet"),
            cwd=folder,
        )
        assert done.returncode == 0, done.stderr
        labels = np.zeros((12, 16), dtype=np.uint8)
        labels[2:6, 2:8], labels[6:10, 8:14] = 1, 2
        Image.fromarray(labels).save(folder / "k.png")
        return {
            "a.exr": (folder / "a.spectral-model.exr").read_bytes(),
            "b.exr": (folder / "a.rgb-model.exr").read_bytes(),
            "k.png": (folder / "k.png").read_bytes(),
        }


COMPARE_OUTPUTS = ["cmp", "cmp/difference.png", "cmp/side_by_side.png", "cmp/stats.json"]


@FUZZ
@given(
    data=st.one_of(
        obj_texts().map(lambda t: (t.encode(), True)),
        mutated(obj_texts()).map(lambda b: (b, False)),
    )
)
def test_mesh_files_keep_the_contract(data):
    run_all(data[0], "m.obj", MESH_COMMANDS, data[1], {"ms.toml": MESH_SCENE.encode()})


@FUZZ
@given(data=st.data())
def test_exr_files_keep_the_contract(data):
    files = rendered_pair()
    exr = data.draw(st.one_of(st.just(files["a.exr"]), binary_mutated(files["a.exr"])))
    valid = exr == files["a.exr"]
    commands = [
        (["compare", "m.exr", "b.exr", "--json"], []),
        (["compare", "m.exr", "b.exr", "--out", "cmp"], COMPARE_OUTPUTS),
    ]
    run_all(exr, "m.exr", commands, valid, files)


@FUZZ
@given(data=st.data())
def test_mask_images_keep_the_contract(data):
    files = rendered_pair()
    mask = data.draw(st.one_of(st.just(files["k.png"]), binary_mutated(files["k.png"])))
    valid = mask == files["k.png"]
    commands = [(["compare", "a.exr", "b.exr", "--mask", "m.png", "--out", "cmp"], COMPARE_OUTPUTS)]
    run_all(mask, "m.png", commands, valid, files)
