"""``spectral view`` without a browser: what the page holds (the EXRs' values, compare's
statistics, a reduced cube above the size limit), how a render's files are found, and bad
input (located errors, exit status 2, nothing written). tests/test_view_page.py drives the
page in a real browser."""

from __future__ import annotations

import base64
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
import zlib

import numpy as np
import pytest
from conftest import REPO, run_cli

import spectral as sp
from spectral.analysis.compare import compare_renders
from spectral.analysis.page import PageOptions, page_data
from spectral.analysis.view_inputs import load_view
from spectral.io.exr import parse_band_name


def render(folder, name="tl", *options, scene="two_lights", size="16x12"):
    """Render ``scene`` with both models and its spectral EXR as ``folder/name``."""
    done = run_cli(
        "render", scene, "--resolution", size, "--model", "both", "--quiet",
        "--spectral-exr", folder / f"{name}.spectrum.exr", "--out", folder / f"{name}.exr",
        *options,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    return folder / name


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    folder = tmp_path_factory.mktemp("view")
    stem = render(folder, "tl", "--view", folder / "rendered.html")
    return folder, stem


def unpack(about: dict, text: str) -> np.ndarray:
    """An array of the page as its script reads it: base64, inflate, join byte planes."""
    planes = np.frombuffer(zlib.decompress(base64.b64decode(text)), dtype=np.uint8)
    size = about["planes"]
    joined = planes.reshape(size, -1).T.copy() if size > 1 else planes
    return np.frombuffer(joined.tobytes(), dtype=about["dtype"]).reshape(about["shape"])


def listing(folder):
    return sorted(p.name for p in folder.iterdir())


def page_parts(path) -> tuple[dict, dict[str, str]]:
    """(description, arrays as base64 text by id) of a page file, as its script finds them."""
    text = path.read_text(encoding="utf-8")
    data = json.loads(
        re.search(r'<script type="application/json" id="view-data">(.*?)</script>', text, re.S)
        .group(1).replace("<\\/", "</")
    )  # fmt: skip
    blobs = dict(re.findall(r'<script type="application/octet-stream" id="(b\d+)">(.*?)</script>',
                            text))  # fmt: skip
    return data, blobs


def without_relighting(path) -> dict:
    """A page's description with every array in place of its id and the relighting (its
    panel's data and the note about it) left out: what a page of the files holds too."""
    data, blobs = page_parts(path)
    about = data.pop("blobs")

    def resolved(value):
        if isinstance(value, str) and value in about:
            array = unpack(about[value], blobs[value])
            return (array.dtype.name, array.shape, array.tobytes())
        if isinstance(value, dict):
            return {k: resolved(v) for k, v in value.items()}
        if isinstance(value, list):
            return [resolved(v) for v in value]
        return value

    for render in data["renders"]:
        render.pop("relighting"), render.pop("relight")
    return resolved(data)


# --- what the page holds --------------------------------------------------------------------


def test_render_view_writes_the_page_of_its_files(rendered, tmp_path):
    folder, stem = rendered
    done = run_cli("view", stem, "--out", tmp_path / "page.html")
    assert done.returncode == 0, done.stderr
    assert "wrote" in done.stdout and "MB)" in done.stdout
    # Made from the render in memory, the page of the files it wrote, value for value, and
    # its relighting (the files do not hold the render's factors).
    assert without_relighting(tmp_path / "page.html") == without_relighting(
        folder / "rendered.html"
    )
    rendered, _ = page_parts(folder / "rendered.html")
    files, _ = page_parts(tmp_path / "page.html")
    assert rendered["renders"][0]["relighting"] is not None
    assert files["renders"][0]["relighting"] is None
    assert "not from these files" in files["renders"][0]["relight"]
    assert "render … --view" in files["renders"][0]["relight"]


def test_the_page_holds_the_exr_values_and_the_object_ids(rendered):
    folder, stem = rendered
    data, blobs = page_data(load_view([stem]), PageOptions())
    spectral = sp.read_exr(folder / "tl.spectral-model.exr")
    rgb = sp.read_exr(folder / "tl.rgb-model.exr")
    cube = sp.read_exr(folder / "tl.spectrum.exr")
    images = {image["model"]: unpack(data["blobs"][image["blob"]], blobs[image["blob"]])
              for image in data["images"]}  # fmt: skip
    np.testing.assert_array_equal(images["spectral"], spectral.rgb)
    np.testing.assert_array_equal(images["rgb"], rgb.rgb)
    (described,) = data["renders"]
    ids = unpack(data["blobs"][described["ids"]], blobs[described["ids"]])
    np.testing.assert_array_equal(ids, spectral.object_id)
    assert described["objectNames"] == list(spectral.object_names)
    kept = described["cube"]
    assert kept["stride"] == 1 and kept["wavelengths"] == cube.wavelengths_nm.tolist()
    np.testing.assert_array_equal(unpack(data["blobs"][kept["blob"]], blobs[kept["blob"]]),
                                  cube.spectra)  # fmt: skip
    # The ΔE map is delta_e's, per pixel (float32 in the page).
    (difference,) = data["differences"]
    de = sp.delta_e(spectral.rgb.astype(np.float64), rgb.rgb.astype(np.float64))
    np.testing.assert_array_equal(
        unpack(data["blobs"][difference["blob"]], blobs[difference["blob"]]), de.astype(np.float32)
    )
    assert described["integrator"] == "direct" and "not from these files" in described["relight"]


def test_the_page_statistics_are_those_of_compare(rendered):
    folder, stem = rendered
    data, _ = page_data(load_view([stem]), PageOptions())
    report = compare_renders(folder / "tl.spectral-model.exr", folder / "tl.rgb-model.exr")
    (difference,) = data["differences"]
    assert difference["stats"] == report["stats"]
    assert difference["regions"] == report["regions"]
    assert difference["statisticsOver"] == report["statistics_over"]
    assert sum(difference["histogram"]["counts"]) == report["stats"]["count"]
    # The headline leaves the floor out, as compare does; --objects chooses, as compare's.
    chosen, _ = page_data(load_view([stem]), PageOptions(objects=["cyan"]))
    only = compare_renders(folder / "tl.spectral-model.exr", folder / "tl.rgb-model.exr",
                           objects=["cyan"])  # fmt: skip
    assert chosen["differences"][0]["stats"] == only["stats"] != report["stats"]


def test_physical_renders_are_scaled_as_compare_scales_them(tmp_path):
    scene = sp.scene_from_dict(
        {
            "settings": {"shading": "physical"},
            "camera": {"position": [0, 0, 4], "look_at": [0, 0, 0], "resolution": [16, 12]},
            "lights": [{"kind": "point", "spectrum": "led:460", "position": [1, 1, 3],
                        "intensity": 0.02}],
            "materials": [{"name": "cyan", "diffuse": "colorchecker:cyan", "specular": 0.1}],
            "objects": [{"kind": "sphere", "center": [0, 0, 0], "radius": 1, "material": "cyan"}],
        }
    )  # fmt: skip
    result = sp.render(scene, keep_spectra=True, progress=False)
    sp.save_render(result, tmp_path / "p.exr", spectral_exr=tmp_path / "p.spectrum.exr")
    data, _ = page_data(load_view([tmp_path / "p"]), PageOptions())
    report = compare_renders(tmp_path / "p.spectral-model.exr", tmp_path / "p.rgb-model.exr")
    assert report["delta_e_scale"] > 1e3  # radiance far below 1: the scale matters
    assert data["differences"][0]["stats"] == report["stats"]
    assert data["differences"][0]["scaleRule"] == report["delta_e_scale_rule"]
    # It opens at the auto exposure of the spectral image's objects, said on the page.
    assert data["display"]["ev"] > 5 and "auto exposure" in data["display"]["note"]


def test_files_named_one_by_one_give_the_page_of_the_stem(rendered, tmp_path):
    folder, _stem = rendered
    files = [folder / f"tl.{n}.exr" for n in ("rgb-model", "spectrum", "spectral-model")]
    assert run_cli("view", *files, "--out", tmp_path / "files.html").returncode == 0
    assert run_cli("view", folder / "tl.exr", "--out", tmp_path / "stem.html").returncode == 0
    assert (tmp_path / "files.html").read_bytes() == (tmp_path / "stem.html").read_bytes()
    # A spectral EXR alone: the spectral model is its projection, as compare reads it.
    data, _ = page_data(load_view([folder / "tl.spectrum.exr"]), PageOptions())
    assert [i["label"] for i in data["images"]] == [
        "spectral model (projected from tl.spectrum.exr)"
    ]
    assert data["differences"] == [] and data["renders"][0]["cube"]["stride"] == 1


def test_a_large_cube_is_reduced_to_every_kth_pixel_and_said(rendered):
    folder, stem = rendered
    small = PageOptions(max_bytes=60_000)
    data, blobs = page_data(load_view([stem]), small)
    cube = data["renders"][0]["cube"]
    k = cube["stride"]
    assert k > 1
    full = sp.read_exr(folder / "tl.spectrum.exr").spectra
    np.testing.assert_array_equal(unpack(data["blobs"][cube["blob"]], blobs[cube["blob"]]),
                                  full[::k, ::k])  # fmt: skip
    assert any(f"every {k}th pixel's spectrum" in note for note in data["notes"])
    # The images stay whole: only the cube is reduced.
    assert data["blobs"][data["images"][0]["blob"]]["shape"] == [12, 16, 3]


def test_the_page_is_self_contained(rendered):
    folder, _ = rendered
    text = (folder / "rendered.html").read_text(encoding="utf-8")
    assert not re.search(r"<link|<iframe|<img|@import|url\(|\bsrc\s*=|\bhref\s*=", text)
    # The only address is the SVG namespace (a name, never fetched); the policy allows none.
    assert set(re.findall(r"https?://[^\s\"'`]+", text)) == {"http://www.w3.org/2000/svg"}
    assert "default-src 'none'" in text


def test_a_stats_json_of_the_pair_is_taken_and_checked(rendered, tmp_path):
    folder, stem = rendered
    pair = [folder / "tl.spectral-model.exr", folder / "tl.rgb-model.exr"]
    assert (
        run_cli("compare", *pair, "--objects", "cyan,orange", "--out", tmp_path / "cmp").returncode
        == 0
    )
    data, _ = page_data(load_view([stem, tmp_path / "cmp"]), PageOptions())
    report = json.loads((tmp_path / "cmp" / "stats.json").read_text())
    (difference,) = data["differences"]
    assert difference["stats"] == report["stats"] and difference["statsFile"].endswith("stats.json")
    # A report whose numbers are not those of the images is refused, located.
    report["stats"]["mean"] += 0.5
    edited = tmp_path / "edited.json"
    edited.write_text(json.dumps(report))
    done = run_cli("view", stem, edited, "--out", tmp_path / "page.html")
    assert done.returncode == 2
    assert f"{edited}: its ΔE mean is" in done.stderr and "the images give" in done.stderr
    assert not (tmp_path / "page.html").exists()


def test_the_camera_is_set_against_the_spectral_model_as_compare_does(tmp_path):
    done = run_cli(
        "render", "colorchecker_camera", "--resolution", "16x12", "--model", "both", "--quiet",
        "--out", tmp_path / "cam.exr", "--view", tmp_path / "cam.html",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    data, _ = page_data(load_view([tmp_path / "cam"]), PageOptions())
    assert [i["model"] for i in data["images"]] == ["spectral", "rgb", "camera"]
    eye = tmp_path / "cam.spectral-model.exr"
    for difference, other in zip(data["differences"], ("rgb-model", "camera"), strict=True):
        report = compare_renders(eye, tmp_path / f"cam.{other}.exr")
        assert difference["stats"] == report["stats"] and difference["regions"] == report["regions"]
    # The page of the files is the one the render wrote, but for its relighting.
    assert run_cli("view", tmp_path / "cam", "--out", tmp_path / "again.html").returncode == 0
    assert without_relighting(tmp_path / "again.html") == without_relighting(tmp_path / "cam.html")


def test_render_view_of_one_model_has_no_difference_map(tmp_path):
    done = run_cli("render", "two_lights", "--resolution", "8x6", "--quiet", "--out",
                   tmp_path / "one.exr", "--view", tmp_path / "one.html")  # fmt: skip
    assert done.returncode == 0, done.stderr
    data, _ = page_data(load_view([tmp_path / "one.exr"]), PageOptions())
    assert [i["model"] for i in data["images"]] == ["spectral"] and data["differences"] == []
    assert any("No spectral EXR" in note for note in data["notes"])


# --- bad input: located errors, exit 2, nothing written -------------------------------------


def refused(folder, *arguments, says: str):
    before = listing(folder)
    done = run_cli("view", *arguments, "--out", folder / "page.html")
    assert done.returncode == 2, (done.stdout, done.stderr)
    assert says in done.stderr, done.stderr
    assert listing(folder) == before  # no page, no temporary file
    return done.stderr


def test_images_of_other_sizes_are_refused(rendered, tmp_path):
    folder, _ = rendered
    other = render(tmp_path, "wide", size="20x12")
    said = refused(tmp_path, folder / "tl.spectral-model.exr", f"{other}.rgb-model.exr",
                   says="is 20x12 but")  # fmt: skip
    assert "tl.spectral-model.exr is 16x12" in said and "expected images of the same size" in said


@pytest.mark.parametrize(
    ("options", "scene", "says"),
    [
        (("--grid", "400:700:10"), "two_lights", "grid '400:700:10' (spectralGrid), but"),
        ((), "metal_plastic", "scene 'metal_plastic' (spectralScene), but"),
        (("--resolution", "20x12"), "two_lights", "tl.spectrum.exr is 20x12 but"),
        (("--samples", "4"), "two_lights", "its object ids differ from"),
    ],
    ids=["another grid", "another scene", "another size", "other samples"],
)
def test_a_spectral_exr_of_another_render_is_refused(rendered, tmp_path, options, scene, says):
    folder, _ = rendered
    page = tmp_path / "page"
    page.mkdir()
    for name in ("tl.spectral-model.exr", "tl.rgb-model.exr"):
        shutil.copy(folder / name, page / name)
    # Another render's spectral EXR, left under this render's name.
    other = render(tmp_path, "other", *options, scene=scene)
    shutil.copy(f"{other}.spectrum.exr", page / "tl.spectrum.exr")
    said = refused(page, page / "tl", says=says)
    assert "expected the spectral EXR of the same render" in said


def test_a_spectral_exr_of_a_brighter_light_is_refused_by_its_preview(rendered, tmp_path):
    folder, _ = rendered
    for name in ("tl.spectral-model.exr", "tl.rgb-model.exr"):
        shutil.copy(folder / name, tmp_path / name)
    cube = sp.read_exr(folder / "tl.spectrum.exr")
    model = sp.read_exr(folder / "tl.spectral-model.exr")
    own = {
        k: v
        for k, v in cube.attributes.items()
        if k.startswith("spectral") and k != "spectralLayoutVersion"
    }
    sp.write_spectral_exr(
        tmp_path / "tl.spectrum.exr", cube.spectra * 1.1, cube.wavelengths_nm, model.rgb * 1.1,
        own, space=sp.colour_space(), object_id=cube.object_id, object_names=cube.object_names,
        emissive_units=None,
    )  # fmt: skip
    said = refused(tmp_path, tmp_path / "tl", says="its RGB preview at x=")
    assert "same camera, lights and samples" in said


def test_non_finite_pixels_are_refused_and_located(rendered, tmp_path):
    import OpenEXR

    folder, _ = rendered
    rgb = sp.read_exr(folder / "tl.rgb-model.exr").rgb.copy()
    rgb[3, 5, 1] = np.nan  # another tool's file: EXRs may hold NaN
    channels = {c: np.ascontiguousarray(rgb[..., i]) for i, c in enumerate("RGB")}
    OpenEXR.File({"type": OpenEXR.scanlineimage}, channels).write(
        str(tmp_path / "tl.rgb-model.exr")
    )
    shutil.copy(folder / "tl.spectral-model.exr", tmp_path / "tl.spectral-model.exr")
    said = refused(tmp_path, tmp_path / "tl", says="1 pixel(s) hold NaN or infinite values")
    assert "tl.rgb-model.exr" in said and "the first at x=5, y=3 (G = nan)" in said


def test_non_finite_bands_and_infinite_pixels_are_refused_and_located(rendered, tmp_path):
    import OpenEXR

    folder, _ = rendered
    for name in ("tl.spectral-model.exr", "tl.rgb-model.exr"):
        shutil.copy(folder / name, tmp_path / name)
    # Another tool's spectral EXR may hold them: one band's value made infinite.
    source = OpenEXR.File(str(folder / "tl.spectrum.exr"), separate_channels=True)
    channels = {name: np.array(c.pixels) for name, c in source.channels().items()}
    (band,) = [n for n in channels if (parse_band_name(n) or (None, None))[1] == 450.0]
    channels[band][7, 2] = np.inf
    header = {k: v for k, v in source.header().items() if k in ("type", "compression")}
    header.update({k: v for k, v in source.header().items() if k.startswith("spectral")})
    OpenEXR.File(header, channels).write(str(tmp_path / "tl.spectrum.exr"))
    said = refused(tmp_path, tmp_path / "tl", says="1 pixel(s) hold NaN or infinite values")
    assert "tl.spectrum.exr" in said and "the first at x=2, y=7 (450 nm = inf)" in said
    (tmp_path / "tl.spectrum.exr").unlink()
    rgb = sp.read_exr(folder / "tl.spectral-model.exr").rgb.copy()
    rgb[0, 0, 2] = -np.inf
    rgb[4, 9, 0] = np.nan
    channels = {c: np.ascontiguousarray(rgb[..., i]) for i, c in enumerate("RGB")}
    OpenEXR.File({"type": OpenEXR.scanlineimage}, channels).write(
        str(tmp_path / "tl.spectral-model.exr")
    )
    said = refused(tmp_path, tmp_path / "tl", says="2 pixel(s) hold NaN or infinite values")
    assert "the first at x=0, y=0 (B = -inf)" in said


def test_a_missing_stats_json_is_named(rendered, tmp_path):
    _folder, stem = rendered
    said = refused(tmp_path, stem, tmp_path / "cmp" / "stats.json", says="stats.json: no such file")
    assert "expected the stats.json of spectral compare --out" in said
    assert "the page computes compare's statistics itself" in said
    (tmp_path / "cmp").mkdir()
    refused(tmp_path, stem, tmp_path / "cmp", says="cmp: a folder without stats.json")
    (tmp_path / "cmp" / "stats.json").write_text("{not json", encoding="utf-8")
    refused(tmp_path, stem, tmp_path / "cmp", says="stats.json: not JSON")
    # Without one the page has compare's numbers anyway (test_the_page_statistics_are_...).


def test_a_missing_render_and_a_bad_page_name_are_refused(tmp_path, rendered):
    _folder, stem = rendered
    said = refused(tmp_path, tmp_path / "nothing", says="no such file, and no render of that name")
    assert "nothing.spectral-model.exr" in said
    done = run_cli("view", stem, "--out", tmp_path / "page.png")
    assert done.returncode == 2 and "expected a file name ending in .html" in done.stderr
    unrelated = tmp_path / "other.json"
    unrelated.write_text(json.dumps({"a": "x.exr", "b": "y.exr", "metric": "de2000", "stats": {}}))
    refused(tmp_path, stem, unrelated, says="compares x.exr and y.exr, not a pair the page shows")


# --- spectral view --serve ------------------------------------------------------------------


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def start_server(*arguments) -> subprocess.Popen:
    """``python -m spectral view ARGUMENTS --serve`` in its own process, once it serves."""
    env = dict(os.environ, PYTHONWARNINGS="ignore", COLOUR_SCIENCE__FILTER_USAGE_WARNINGS="1")
    server = subprocess.Popen(
        [sys.executable, "-m", "spectral", "view", *map(str, arguments), "--serve"],
        cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    start = time.perf_counter()
    line = ""
    while not line.startswith("serving the page at"):
        line = server.stdout.readline()
        if not line and server.poll() is not None:
            raise AssertionError(f"the server stopped: {server.stderr.read()}")
        assert time.perf_counter() - start < 120, "the server did not start"
    return server


def test_serve_serves_the_page_until_ctrl_c(rendered, tmp_path):
    folder, stem = rendered
    assert run_cli("view", stem, "--out", tmp_path / "page.html").returncode == 0
    before = listing(folder)
    port = free_port()
    server = start_server(stem, "--port", port)
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=30) as answer:
            assert answer.status == 200
            assert answer.headers["Content-Type"] == "text/html; charset=utf-8"
            page = answer.read()
        assert page == (tmp_path / "page.html").read_bytes()  # the page view --out writes
        with pytest.raises(urllib.error.HTTPError) as missing:
            urllib.request.urlopen(f"http://127.0.0.1:{port}/data.bin", timeout=30)
        assert missing.value.code == 404
        server.send_signal(signal.SIGINT)  # Ctrl-C
        _out, err = server.communicate(timeout=60)
    finally:
        if server.poll() is None:
            server.kill()
            server.communicate()
    assert server.returncode == 130, err
    assert f"stopped serving http://127.0.0.1:{port}/" in err and "Traceback" not in err
    assert listing(folder) == before  # nothing written, no temporary file left
    with pytest.raises(OSError):  # the port is free again: nothing listens
        socket.create_connection(("127.0.0.1", port), timeout=5).close()


def test_serve_listens_on_this_machine_only(rendered):
    from spectral.cli.view import page_server

    server = page_server(0)
    try:
        assert server.server_address[0] == "127.0.0.1"
    finally:
        server.server_close()


def test_a_port_in_use_is_a_located_error(rendered, tmp_path):
    _folder, stem = rendered
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        done = run_cli("view", stem, "--serve", "--port", port, "--out", tmp_path / "p.html")
    assert done.returncode == 2
    assert f"--port {port}: 127.0.0.1:{port} is in use" in done.stderr
    assert "choose another --port (0 picks a free one)" in done.stderr
    assert listing(tmp_path) == []  # the port is checked before anything is made
    for arguments, says in (
        (("--port", "8000", "--out", tmp_path / "p.html"), "--port 8000: applies to --serve"),
        ((), "give --out NAME.html (the page to write), or --serve"),
        (("--serve", "--port", "70000"), "70000: expected a port number 0-65535"),
    ):
        done = run_cli("view", stem, *arguments)
        assert done.returncode == 2 and says in done.stderr, done.stderr
    assert listing(tmp_path) == []
