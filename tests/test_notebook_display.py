"""Jupyter display: a render's _repr_png_ is the preview save_render writes, a spectrum's is
the plot of `spectra show --plot`, an EXR's is its RGB preview; RenderResult.probe gives the
numbers the comparison page holds for the pixel."""

from __future__ import annotations

import base64
import html
import io
import json
import re
import zlib

import numpy as np
import pytest
from PIL import Image

import spectral as sp
from spectral import SpectralError
from spectral.analysis.plots import spectrum_swatch
from spectral.cli import main as cli_main
from spectral.io.png import read_preview, to_display_srgb
from spectral.outputs import render_display


def pixels(data: bytes | str) -> np.ndarray:
    with Image.open(io.BytesIO(data) if isinstance(data, bytes) else data) as image:
        return np.asarray(image.convert("RGB"))


@pytest.fixture(scope="module")
def two_lights():
    scene = sp.load_scene(sp.example_scene_path("two_lights"))
    camera = scene.camera.with_resolution(16, 12)
    return sp.render(scene, camera=camera, keep_spectra=True, progress=False)


def test_a_render_shows_as_the_comparison_figure_save_render_writes(two_lights, tmp_path):
    shown = two_lights._repr_png_()
    assert shown[:8] == b"\x89PNG\r\n\x1a\n"
    sp.save_render(two_lights, tmp_path / "r.exr", png=tmp_path / "r.png")
    written = pixels(str(tmp_path / "r.png"))
    np.testing.assert_array_equal(pixels(shown), written)
    assert written.shape[1] > 3 * 16  # three panels (spectral | RGB | ΔE), enlarged


def test_a_one_model_render_shows_as_its_preview(tmp_path):
    scene = sp.load_scene(sp.example_scene_path("colorchecker"))
    result = sp.render(scene, ("rgb",), camera=scene.camera.with_resolution(12, 8), progress=False)
    sp.save_render(result, tmp_path / "r.exr", png=tmp_path / "r.png")
    data = result._repr_png_()
    np.testing.assert_array_equal(pixels(data), pixels(str(tmp_path / "r.png")))
    # the image itself, one for one below the title band, as the scene's [display] shows it
    (tmp_path / "shown.png").write_bytes(data)
    look = render_display(result)
    image = to_display_srgb(result.images["rgb"], result.space, look.exposure_ev, look.tone,
                            look.adaptation)  # fmt: skip
    np.testing.assert_array_equal(read_preview(tmp_path / "shown.png"), image)


def test_a_spectrum_shows_as_its_plot_with_its_swatch(tmp_path, capsys):
    grid = sp.WavelengthGrid(400, 700, 5)
    cyan = sp.resolve("colorchecker:cyan", grid)
    shown = pixels(cyan._repr_png_())
    plot = str(tmp_path / "c.png")
    assert cli_main(["spectra", "show", "colorchecker:cyan", "--plot", plot]) == 0
    hex_printed = re.search(r"#[0-9a-f]{6}", capsys.readouterr().out).group(0)
    np.testing.assert_array_equal(shown, pixels(str(tmp_path / "c.png")))
    swatch = spectrum_swatch(cyan)
    assert swatch.hex == hex_printed
    colour = np.array([int(hex_printed[i : i + 2], 16) for i in (1, 3, 5)])
    assert (np.all(shown == colour, axis=-1)).sum() > 100  # the swatch is painted in it


def test_an_emission_swatch_is_its_own_colour_and_a_stack_has_no_picture():
    grid = sp.WavelengthGrid(400, 700, 5)
    d65 = sp.resolve("cie:D65", grid)
    # D65 is the sRGB white: its swatch is white (relative, Y = 1)
    assert spectrum_swatch(d65).hex == "#ffffff"
    assert sp.Spectrum(grid, np.ones((2, grid.count)), "reflectance")._repr_png_() is None


def test_an_exr_shows_its_rgb_channels(tmp_path):
    space = sp.colour_space("srgb-linear")
    image = np.full((6, 8, 3), 0.18, dtype=np.float32)
    image[:, 4:] = (0.5, 0.2, 0.1)
    sp.write_rgb_exr(tmp_path / "b.exr", image, space)
    exr = sp.read_exr(tmp_path / "b.exr")
    np.testing.assert_array_equal(pixels(exr._repr_png_()), to_display_srgb(image, space))


# --- the probe ----------------------------------------------------------------------------


def unpack(about: dict, text: str) -> np.ndarray:
    """An array of the page as its script reads it: base64, inflate, join byte planes."""
    planes = np.frombuffer(zlib.decompress(base64.b64decode(text)), dtype=np.uint8)
    size = about["planes"]
    joined = planes.reshape(size, -1).T.copy() if size > 1 else planes
    return np.frombuffer(joined.tobytes(), dtype=about["dtype"]).reshape(about["shape"])


def page_arrays(path) -> tuple[dict, dict[str, np.ndarray]]:
    text = path.read_text(encoding="utf-8")
    data = json.loads(re.search(r'id="view-data">(.*?)</script>', text, re.S).group(1))
    blobs = dict(re.findall(r'type="application/octet-stream" id="(b\d+)">([^<]*)<', text))
    return data, {key: unpack(data["blobs"][key], value) for key, value in blobs.items()}


@pytest.mark.parametrize("x, y", [(5, 6), (0, 0), (15, 11), (8, 3)])
def test_the_probe_gives_the_numbers_of_the_result_and_of_the_page(two_lights, tmp_path, x, y):
    result = two_lights
    probe = result.probe(x, y)
    for model in ("spectral", "rgb"):
        np.testing.assert_array_equal(probe.rgb[model], result.images[model][y, x])
        xyz = result.space.matrix_to_xyz @ result.images[model][y, x].astype(np.float64)
        np.testing.assert_allclose(probe.xy[model], xyz[:2] / xyz.sum(), rtol=1e-12)
    np.testing.assert_array_equal(probe.spectrum, result.spectra[y, x])
    np.testing.assert_array_equal(probe.wavelengths_nm, result.scene.grid.wavelengths)
    index = result.object_id[y, x]
    assert probe.object == (result.scene.objects[index].label if index >= 0 else
                            "background (no object)")  # fmt: skip

    saved = sp.save_render(result, tmp_path / "r.exr", spectral_exr=tmp_path / "r.spectrum.exr",
                           view=tmp_path / "page.html")  # fmt: skip
    assert probe.delta_e["rgb"] == pytest.approx(saved.delta_e[y, x], rel=1e-6)
    data, arrays = page_arrays(tmp_path / "page.html")
    for image in data["images"]:
        assert probe.rgb[image["model"]] == tuple(arrays[image["blob"]][y, x].tolist())
    (difference,) = data["differences"]
    assert probe.delta_e["rgb"] == float(arrays[difference["blob"]][y, x])
    cube = data["renders"][0]["cube"]
    np.testing.assert_array_equal(probe.spectrum, arrays[cube["blob"]][y, x])
    ids = arrays[data["renders"][0]["ids"]]
    assert ids[y, x] == index
    assert str(probe).startswith(f"pixel x {x}, y {y} · object: {probe.object}")


def test_a_probe_outside_the_image_is_refused(two_lights):
    with pytest.raises(SpectralError, match=r"probe \(16, 0\): outside the 16x12 image"):
        two_lights.probe(16, 0)
    with pytest.raises(SpectralError, match="outside"):
        two_lights.probe(0, -1)


# --- the comparison page in a notebook ----------------------------------------------------


def srcdoc(shown: str) -> str:
    """The page an iframe of ``_repr_html_`` holds."""
    found = re.fullmatch(
        r'<iframe srcdoc="([^"]*)" sandbox="allow-scripts" title="[^"]*" style="[^"]*">'
        r"</iframe>",
        shown,
    )
    assert found, shown[:200]
    return html.unescape(found.group(1))


def page_of(text: str) -> tuple[dict, dict[str, np.ndarray]]:
    data = json.loads(
        re.search(r'id="view-data">(.*?)</script>', text, re.S).group(1).replace("<\\/", "</")
    )
    blobs = dict(re.findall(r'type="application/octet-stream" id="(b\d+)">([^<]*)<', text))
    return data, {key: unpack(data["blobs"][key], value) for key, value in blobs.items()}


def test_a_render_shows_its_comparison_page_in_an_iframe(two_lights, tmp_path):
    from spectral.notebook import HTML_MAX_BYTES

    shown = two_lights._repr_html_()
    page = srcdoc(shown)
    assert len(page.encode()) <= HTML_MAX_BYTES
    data, arrays = page_of(page)
    sp.save_render(two_lights, tmp_path / "r.exr", spectral_exr=tmp_path / "r.spectrum.exr",
                   view=tmp_path / "page.html")  # fmt: skip
    written, written_arrays = page_of((tmp_path / "page.html").read_text(encoding="utf-8"))
    # The page render --view writes: the same images, ΔE map, spectra and relighting.
    for ours, theirs in zip(data["images"], written["images"], strict=True):
        np.testing.assert_array_equal(arrays[ours["blob"]], written_arrays[theirs["blob"]])
    (ours,), (theirs,) = data["differences"], written["differences"]
    assert ours["stats"] == theirs["stats"]
    (render,), (render_written,) = data["renders"], written["renders"]
    np.testing.assert_array_equal(arrays[render["cube"]["blob"]],
                                  written_arrays[render_written["cube"]["blob"]])  # fmt: skip
    relit, relit_written = render["relighting"], render_written["relighting"]
    assert relit["names"] == relit_written["names"]
    np.testing.assert_array_equal(arrays[relit["factors"]["diffuse"]],
                                  written_arrays[relit_written["factors"]["diffuse"]])  # fmt: skip
    assert data["display"] == written["display"]  # the scene's [display]


def test_a_page_too_large_for_a_notebook_drops_relighting_then_spectra_then_shows_the_png(
    two_lights, monkeypatch
):
    import spectral.notebook as notebook

    full = len(srcdoc(notebook.render_html(two_lights)).encode())
    fits = srcdoc(notebook.render_html(two_lights, max_bytes=full))
    assert page_of(fits)[0]["renders"][0]["relighting"] is not None
    smaller = srcdoc(notebook.render_html(two_lights, max_bytes=full - 1))
    (render,) = page_of(smaller)[0]["renders"]
    assert render["relighting"] is None and render["cube"] is not None
    assert "Relighting: left out of this page" in render["relight"]
    assert "spectral render … --view writes the page whole" in render["relight"]
    without = len(smaller.encode())
    least = srcdoc(notebook.render_html(two_lights, max_bytes=without - 1))
    assert page_of(least)[0]["renders"][0]["cube"] is None or len(least.encode()) < without
    # Nothing fits: no HTML, and Jupyter shows the PNG.
    monkeypatch.setattr(notebook, "HTML_MAX_BYTES", 20_000)
    assert two_lights._repr_html_() is None
    assert two_lights._repr_png_()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_path_traced_render_shows_its_page_without_relighting():
    scene = sp.load_scene(sp.example_scene_path("cornell_box"))
    camera = scene.camera.with_resolution(12, 12).with_samples(2)
    result = sp.render(scene, camera=camera, progress=False)
    (render,) = page_of(srcdoc(result._repr_html_()))[0]["renders"]
    assert render["relighting"] is None
    assert (
        render["relight"] == "Relighting: not possible (path integrator: light bounces "
        "between surfaces, so the image is no sum over lights of per-pixel factors times "
        "per-material products)."
    )


def test_a_hook_registered_before_the_first_call_keeps_its_function():
    code = (
        "from spectral import display_hooks as h\n"
        "h.register_hook('exr_png', lambda image: b'mine')\n"
        "try:\n"
        "    h.call_hook('render_probe', None, 0, 0)  # registers the package's hooks\n"
        "except AttributeError:\n"
        "    pass  # no render to probe\n"
        "print(h.call_hook('exr_png', None), callable(h._HOOKS['render_png']))\n"
    )
    import subprocess
    import sys

    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["b'mine'", "True"]
