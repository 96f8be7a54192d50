"""The page of ``spectral view`` in a real browser: headless Chromium (Debian's
``chromium`` and ``chromium-driver``) driven by Selenium, on small renders with known
values. What the page shows is read back from its DOM and, for pixels, from its canvases
(``getImageData``). Screenshots go to the module's temporary folder (``view-page*/``, its
path printed with ``-s``). Skipped, saying why, where no browser or driver is installed."""

from __future__ import annotations

import json
import shutil
import time

import numpy as np
import pytest
from conftest import run_cli

import spectral as sp
from spectral.demo import scene_under

pytest.importorskip("selenium", reason="the page tests need selenium (the test extra)")

from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.common.actions.wheel_input import ScrollOrigin
from selenium.webdriver.common.by import By
from selenium.webdriver.common.keys import Keys
from selenium.webdriver.support.ui import Select

BROWSERS = ("chromium", "chromium-browser", "google-chrome")
DRIVERS = ("chromedriver",)
OPEN_TIMEOUT_S = 30.0


def _found(names):
    return next((p for p in map(shutil.which, names) if p), None)


@pytest.fixture(scope="module")
def browser():
    """One headless Chromium for the module (1400×1000, device pixel ratio 1)."""
    binary, driver_path = _found(BROWSERS), _found(DRIVERS)
    if binary is None or driver_path is None:
        pytest.skip(
            "no Chromium and chromedriver installed (apt-get install chromium chromium-driver); "
            "the page tests need a real browser"
        )
    options = webdriver.ChromeOptions()
    options.binary_location = binary
    for argument in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                     "--window-size=1400,1000", "--force-device-scale-factor=1",
                     "--disable-extensions"):  # fmt: skip
        options.add_argument(argument)
    try:
        driver = webdriver.Chrome(options=options, service=Service(driver_path))
    except Exception as exc:  # a browser that cannot start here (sandbox, libraries)
        pytest.skip(f"Chromium did not start: {str(exc).splitlines()[0]}")
    yield driver
    driver.quit()


@pytest.fixture(scope="module")
def shots(tmp_path_factory):
    folder = tmp_path_factory.mktemp("view-page")
    print(f"\nscreenshots of the page: {folder}")
    return folder


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    """A 32×24 two_lights render (both models, spectral EXR), compare's stats.json of it and
    the page of both; (folder, page path)."""
    folder = tmp_path_factory.mktemp("view-render")
    done = run_cli(
        "render", "two_lights", "--resolution", "32x24", "--model", "both", "--quiet",
        "--spectral-exr", folder / "tl.spectrum.exr", "--out", folder / "tl.exr",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    pair = [folder / "tl.spectral-model.exr", folder / "tl.rgb-model.exr"]
    assert run_cli("compare", *pair, "--out", folder / "cmp").returncode == 0
    assert run_cli("view", folder / "tl", "--out", folder / "tl.html").returncode == 0
    return folder, folder / "tl.html"


def open_page(driver, path):
    """Load the page and wait until it has drawn; (seconds from load to ready, timings)."""
    start = time.perf_counter()
    driver.get(path.as_uri())
    while True:
        ready = driver.execute_script("return document.body.dataset.ready || ''")
        if ready:
            break
        assert time.perf_counter() - start < OPEN_TIMEOUT_S, "the page did not open"
        time.sleep(0.02)
    seconds = time.perf_counter() - start
    assert ready == "true", driver.execute_script("return spectralView.error")
    return seconds, driver.execute_script("return spectralView.timings")


@pytest.fixture
def opened(browser, page):
    folder, path = page
    open_page(browser, path)
    return browser, folder


def exr(folder, name):
    return sp.read_exr(folder / name)


def cell_texts(driver, selector):
    return [e.get_attribute("textContent") for e in driver.find_elements(By.CSS_SELECTOR, selector)]


def hover(driver, x, y):
    """Move the mouse over image pixel (x, y) of the viewer."""
    canvas = driver.find_element(By.ID, "viewer")
    cx, cy = driver.execute_script(
        "return spectralView.imageToCanvas(arguments[0], arguments[1])", x, y
    )
    size = canvas.size
    ActionChains(driver).move_to_element_with_offset(
        canvas, cx - size["width"] // 2, cy - size["height"] // 2
    ).perform()


# --- the probe ----------------------------------------------------------------------------


def test_the_probe_shows_the_exr_values_of_the_pixel(opened, shots):
    driver, folder = opened
    spectral, rgb = exr(folder, "tl.spectral-model.exr"), exr(folder, "tl.rgb-model.exr")
    cube = exr(folder, "tl.spectrum.exr")
    de = sp.delta_e(spectral.rgb.astype(np.float64), rgb.rgb.astype(np.float64))
    names = spectral.object_names
    cyan = np.argwhere(spectral.object_id == names.index("patch 18 (cyan)"))[0]
    pixels = [(int(cyan[1]), int(cyan[0])), (20, 12), (0, 0), (31, 23)]
    for n, (x, y) in enumerate(pixels):
        if n == 0:
            hover(driver, x, y)  # a real pointer over the pixel
        else:
            driver.execute_script("spectralView.probe(arguments[0], arguments[1])", x, y)
        assert driver.find_element(By.ID, "probe-pixel").text == f"x {x}, y {y}"
        for key, image in (("i0", spectral), ("i1", rgb)):
            shown = cell_texts(driver, f"#probe-values tr[data-key={key}] td.value")
            np.testing.assert_array_equal(np.float32(shown), image.rgb[y, x])
        bands = cell_texts(driver, "#probe-spectrum-table-0 td.value")
        np.testing.assert_array_equal(np.float32(bands), cube.spectra[y, x])
        wavelengths = cell_texts(driver, "#probe-spectrum-table-0 td.wavelength")
        np.testing.assert_array_equal(np.float64(wavelengths), cube.wavelengths_nm)
        (difference,) = cell_texts(driver, "#probe-delta-e td.value")
        assert np.float32(difference) == np.float32(de[y, x])
        ident = spectral.object_id[y, x]
        said = driver.find_element(By.ID, "probe-object").text
        assert said == (names[ident] if ident >= 0 else "background (no object)")
        if n == 0:
            assert said == "patch 18 (cyan)" and de[y, x] > 1
            driver.save_screenshot(str(shots / "probe-cyan.png"))
    # Its chromaticity diagram marks both models' colours.
    marks = driver.find_elements(By.CSS_SELECTOR, "#chromaticity title")
    assert len(marks) == 2


def test_the_page_says_nan_and_inf_as_such(opened):
    driver, _ = opened
    said = driver.execute_script(
        "return [NaN, Infinity, -Infinity, 0.1].map(spectralView.formatValue)"
    )
    assert said[0] == "NaN (not a number)"
    assert said[1] == "+inf (infinite)" and said[2] == "−inf (infinite)"
    assert np.float32(said[3]) == np.float32(0.1)


# --- the ΔE statistics --------------------------------------------------------------------


def test_the_statistics_are_compares(opened):
    driver, folder = opened
    report = json.loads((folder / "cmp" / "stats.json").read_text())
    for key, value in report["stats"].items():
        cell = driver.find_element(By.CSS_SELECTOR, f"#stats-d0 td[data-stat={key}]")
        assert float(cell.get_attribute("data-value")) == value
        if key in ("mean", "median", "p95", "max"):
            assert cell.text == f"{value:.3f}"
    rows = driver.find_elements(By.CSS_SELECTOR, "#regions-d0 tbody tr")
    assert len(rows) == len(report["regions"])
    for row, expected in zip(rows, report["regions"], strict=True):
        assert row.find_element(By.CSS_SELECTOR, "th").text.startswith(expected["name"])
        mean = row.find_element(By.CSS_SELECTOR, "td[data-stat=mean]")
        assert float(mean.get_attribute("data-value")) == expected["mean"]
    bars = driver.find_elements(By.CSS_SELECTOR, "#histogram-d0 rect")
    assert len(bars) > 2  # the frame and the bins that hold pixels


# --- what is drawn ------------------------------------------------------------------------


def displayed(driver, key):
    """The display bytes (H, W, 3) of an image, read through its canvas."""
    shape = driver.execute_script("return [spectralView.data.height, spectralView.data.width]")
    values = driver.execute_script(f"return spectralView.imageBytes('{key}')")
    return np.array(values, dtype=np.uint8).reshape(*shape, 3)


def drawn(driver):
    """What the viewer shows at the centre of every image pixel (H, W, 3)."""
    values = driver.execute_script(
        """const v = spectralView, d = v.data, out = [];
        const ctx = document.getElementById('viewer').getContext('2d');
        const all = ctx.getImageData(0, 0, ctx.canvas.width, ctx.canvas.height);
        for (let y = 0; y < d.height; y++) for (let x = 0; x < d.width; x++) {
          const [cx, cy] = v.imageToCanvas(x, y), o = 4 * (cy * all.width + cx);
          out.push(all.data[o], all.data[o + 1], all.data[o + 2]);
        }
        return out;"""
    )
    h, w = driver.execute_script("return [spectralView.data.height, spectralView.data.width]")
    return np.array(values, dtype=np.uint8).reshape(h, w, 3)


def set_exposure_and_tone(driver, ev, tone):
    box = driver.find_element(By.ID, "ev-number")
    box.clear()
    box.send_keys(str(ev), Keys.ENTER)
    box.send_keys(Keys.TAB)  # the change event
    Select(driver.find_element(By.ID, "tone")).select_by_value(tone)


@pytest.mark.parametrize(("ev", "tone"), [(0.0, "clip"), (1.0, "reinhard"), (-1.5, "clip"),
                                          (2.3, "reinhard"), (4.0, "clip")])  # fmt: skip
def test_the_pixels_shown_are_to_display_srgb(opened, ev, tone):
    driver, folder = opened
    set_exposure_and_tone(driver, ev, tone)
    assert driver.execute_script("return [spectralView.state.ev, spectralView.state.tone]") == [
        ev, tone]  # fmt: skip
    space = sp.colour_space("srgb-linear")
    for key, name in (("i0", "tl.spectral-model.exr"), ("i1", "tl.rgb-model.exr")):
        expected = sp.to_display_srgb(exr(folder, name).rgb, space, ev, tone)
        np.testing.assert_array_equal(displayed(driver, key), expected)
    # The viewer (zoomed, nearest neighbour) shows those bytes: A alone.
    driver.execute_script("spectralView.setMode('a')")
    linear = exr(folder, "tl.spectral-model.exr").rgb
    expected = sp.to_display_srgb(linear, space, ev, tone)
    np.testing.assert_array_equal(drawn(driver), expected)
    # False colour: the luminance 2^EV·Y on viridis over 2^-10 … 2^2, brighter is further on.
    box = driver.find_element(By.ID, "false-colour")
    box.click()
    false = displayed(driver, "i0").reshape(-1, 3)
    box.click()
    table = np.array(driver.execute_script("return spectralView.data.colourMaps.viridis"))
    y = (linear.astype(np.float64) @ space.matrix_to_xyz[1]).ravel() * 2.0**ev
    index = np.clip(np.floor((np.log2(y) + 10) / 12 * 256), 0, 255).astype(int)
    np.testing.assert_array_equal(false, table.reshape(256, 3)[index])


def test_the_wipe_and_the_flip_change_what_is_drawn(opened, shots):
    driver, _folder = opened
    Select(driver.find_element(By.ID, "b-select")).select_by_value("d0")  # B: the ΔE map
    a, b = displayed(driver, "i0"), displayed(driver, "d0")
    assert not np.array_equal(a, b)
    view = drawn(driver)
    x0 = driver.execute_script("return spectralView.dividerX()")
    centres = np.array([driver.execute_script(f"return spectralView.imageToCanvas({x}, 0)")[0]
                        for x in range(a.shape[1])])  # fmt: skip
    left, right = centres < x0, centres >= x0
    np.testing.assert_array_equal(view[:, left], a[:, left])  # A left of the divider
    np.testing.assert_array_equal(view[:, right], b[:, right])  # B right of it
    driver.save_screenshot(str(shots / "wipe-before.png"))
    # Dragging the divider 150 px right moves those columns over to A.
    divider = driver.find_element(By.ID, "divider")
    ActionChains(driver).click_and_hold(divider).move_by_offset(150, 0).release().perform()
    x1 = driver.execute_script("return spectralView.dividerX()")
    assert x1 - x0 == pytest.approx(150, abs=2)
    moved = (centres >= x0) & (centres < x1)
    assert moved.sum() >= 3
    after = drawn(driver)
    np.testing.assert_array_equal(after[:, moved], a[:, moved])
    np.testing.assert_array_equal(after[:, centres >= x1], b[:, centres >= x1])
    driver.save_screenshot(str(shots / "wipe-after.png"))
    # Space flips: A alone, then B alone, then A; W wipes again.
    body = driver.find_element(By.TAG_NAME, "body")
    for expected, mode in ((a, "a"), (b, "b"), (a, "a")):
        body.send_keys(Keys.SPACE)
        assert driver.execute_script("return spectralView.state.mode") == mode
        assert driver.find_element(By.ID, f"mode-{mode}").is_selected()
        np.testing.assert_array_equal(drawn(driver), expected)
    body.send_keys("w")
    assert driver.execute_script("return spectralView.state.mode") == "wipe"


def test_the_wheel_zooms_pixel_exact(opened):
    driver, _folder = opened
    driver.execute_script("spectralView.setMode('a')")
    before = driver.execute_script("return spectralView.state.scale")
    canvas = driver.find_element(By.ID, "viewer")
    cx, cy = driver.execute_script("return spectralView.imageToCanvas(10, 10)")
    size = canvas.size
    at = ScrollOrigin.from_element(canvas, cx - size["width"] // 2, cy - size["height"] // 2)
    ActionChains(driver).scroll_from_origin(at, 0, -100).perform()  # the wheel, away
    after = driver.execute_script("return spectralView.state.scale")
    assert after > before
    # Every pixel still one colour block: its centre shows the image's byte.
    zoomed = driver.execute_script(
        """const v = spectralView, ctx = document.getElementById('viewer').getContext('2d');
        const [cx, cy] = v.imageToCanvas(10, 10), s = v.state.scale;
        const px = ctx.getImageData(Math.ceil(cx - s / 2 + 1), Math.ceil(cy - s / 2 + 1),
                                    Math.floor(s) - 2, Math.floor(s) - 2).data, seen = new Set();
        for (let i = 0; i < px.length; i += 4) seen.add(px[i] + ',' + px[i + 1] + ',' + px[i + 2]);
        return [...seen];"""
    )
    expected = displayed(driver, "i0")[10, 10]
    assert zoomed == [",".join(map(str, expected))]


# --- relighting ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def relit(tmp_path_factory):
    """The ColorChecker scene (lit by CIE D65: a directional and an ambient light) at 32×24,
    its page made by render --view (which carries the factors), and the same render under
    CIE A (render --light cie:A) with compare's stats.json of it; the folder."""
    folder = tmp_path_factory.mktemp("view-relight")
    for name, extra in (("cc", ("--view", folder / "cc.html", "--spectral-exr",
                                folder / "cc.spectrum.exr")),
                        ("ccA", ("--light", "cie:A"))):  # fmt: skip
        done = run_cli("render", "colorchecker", "--resolution", "32x24", "--model", "both",
                       "--quiet", "--out", folder / f"{name}.exr", *extra)  # fmt: skip
        assert done.returncode == 0, done.stderr
    for name in ("cc", "ccA"):
        pair = [folder / f"{name}.spectral-model.exr", folder / f"{name}.rgb-model.exr"]
        assert run_cli("compare", *pair, "--out", folder / f"cmp-{name}").returncode == 0
    return folder


def choose_lights(driver, names, render=0):
    """Pick each light's spectrum in the page's relight selects (by its option's text), as
    a user does, and wait until the page has relit."""
    lights = driver.execute_script(
        f"return spectralView.data.renders[{render}].relighting.lights.length"
    )
    assert lights == len(names)
    for i, name in enumerate(names):
        select = Select(driver.find_element(By.ID, f"relight-{render}-{i}"))
        matching = [o.text for o in select.options if o.text.split(" (")[0] == name]
        select.select_by_visible_text(matching[0])
    wait_relit(driver)


def wait_relit(driver):
    start = time.perf_counter()
    while driver.execute_script("return document.body.dataset.relight || ''") != "done":
        assert time.perf_counter() - start < OPEN_TIMEOUT_S, "the page did not relight"
        time.sleep(0.02)
    driver.execute_script("document.body.dataset.relight = ''")  # the next change waits again


def linear(driver, key):
    """The linear values (H, W, 3) the page holds for image ``key`` now (float32)."""
    h, w = driver.execute_script("return [spectralView.data.height, spectralView.data.width]")
    values = driver.execute_script(f"return spectralView.values('{key}')")
    return np.array(values, dtype=np.float32).reshape(h, w, 3)


def near(got, expected, rtol=1e-5):
    """``got`` within ``rtol`` of ``expected`` (and of 1e-6 of its peak: channels near 0)."""
    expected = np.asarray(expected, dtype=np.float64)
    scale = np.abs(expected) + 1e-6 * np.abs(expected).max()
    worst = float(np.max(np.abs(np.asarray(got, dtype=np.float64) - expected) / scale))
    assert worst < rtol, worst


def stat_cells(driver, key="d0"):
    """The ΔE statistics the page shows for map ``key``, by name (their data-value)."""
    cells = driver.find_elements(By.CSS_SELECTOR, f"#stats-{key} td[data-stat]")
    return {c.get_attribute("data-stat"): float(c.get_attribute("data-value")) for c in cells}


def test_relighting_to_d65_leaves_the_images_unchanged(browser, relit):
    open_page(browser, relit / "cc.html")
    rendered = json.loads((relit / "cmp-cc" / "stats.json").read_text())["stats"]
    choose_lights(browser, ["cie:A", "cie:A"])  # away, then back to the render's own D65
    choose_lights(browser, ["cie:D65", "cie:D65"])
    assert browser.find_element(By.ID, "relight-status-0").text == "as rendered"
    space = sp.colour_space("srgb-linear")
    for key, name in (("i0", "cc.spectral-model.exr"), ("i1", "cc.rgb-model.exr")):
        image = exr(relit, name).rgb
        np.testing.assert_array_equal(linear(browser, key), image)  # bit for bit
        np.testing.assert_array_equal(displayed(browser, key), sp.to_display_srgb(image, space))
    de = sp.delta_e(exr(relit, "cc.spectral-model.exr").rgb.astype(np.float64),
                    exr(relit, "cc.rgb-model.exr").rgb.astype(np.float64))  # fmt: skip
    values = browser.execute_script("return spectralView.values('d0')")
    np.testing.assert_array_equal(np.float32(values).reshape(de.shape), np.float32(de))
    assert stat_cells(browser) == rendered  # compare's numbers of the render, exactly
    assert "relit" not in browser.find_element(By.ID, "label-a").text


def test_relighting_to_cie_a_matches_a_render_under_a(browser, relit, shots):
    open_page(browser, relit / "cc.html")
    choose_lights(browser, ["cie:A", "cie:A"])
    status = browser.find_element(By.ID, "relight-status-0").text
    assert status.startswith("relit: [[lights]] #1 → cie:A; [[lights]] #2 → cie:A")
    under_a = {key: exr(relit, f"ccA.{name}.exr") for key, name in
               (("i0", "spectral-model"), ("i1", "rgb-model"))}  # fmt: skip
    for key, image in under_a.items():
        near(linear(browser, key), image.rgb)
    # The probe reads the relit values, and says the spectrum is the rendered one.
    spectral, rgb = under_a["i0"], under_a["i1"]
    names = spectral.object_names
    y, x = np.argwhere(spectral.object_id == names.index("patch 18 (cyan)"))[0]
    browser.execute_script("spectralView.probe(arguments[0], arguments[1])", int(x), int(y))
    for key, image in under_a.items():
        shown = np.float32(cell_texts(browser, f"#probe-values tr[data-key={key}] td.value"))
        near(shown, image.rgb[y, x])
    heading = browser.find_element(By.CSS_SELECTOR, "#probe .spectrum h3").text
    assert "the spectrum is not relit" in heading
    # The ΔE map and compare's statistics of the render under A.
    de = sp.delta_e(spectral.rgb.astype(np.float64), rgb.rgb.astype(np.float64))
    values = np.array(browser.execute_script("return spectralView.values('d0')")).reshape(de.shape)
    np.testing.assert_allclose(values, de, rtol=0, atol=2e-4)
    (probed,) = cell_texts(browser, "#probe-delta-e td.value")
    assert abs(float(probed) - de[y, x]) < 2e-4
    report = json.loads((relit / "cmp-ccA" / "stats.json").read_text())
    shown = stat_cells(browser)
    assert shown["count"] == report["stats"]["count"]
    for key, value in report["stats"].items():
        assert shown[key] == pytest.approx(value, rel=1e-4, abs=1e-6), key
    rows = browser.find_elements(By.CSS_SELECTOR, "#regions-d0 tbody tr")
    assert len(rows) == len(report["regions"])
    for row, expected in zip(rows, report["regions"], strict=True):
        mean = row.find_element(By.CSS_SELECTOR, "td[data-stat=mean]").get_attribute("data-value")
        assert float(mean) == pytest.approx(expected["mean"], rel=1e-4, abs=1e-6)
    assert browser.find_element(By.ID, "label-a").text == "A: spectral model · relit"
    browser.save_screenshot(str(shots / "relit-cie-a.png"))
    # "as rendered" puts every value back.
    browser.find_element(By.ID, "relight-reset-0").click()
    wait_relit(browser)
    np.testing.assert_array_equal(linear(browser, "i0"), exr(relit, "cc.spectral-model.exr").rgb)


def test_a_physical_render_is_relit_on_compares_scale(browser, tmp_path):
    scene = tmp_path / "lamp.toml"
    scene.write_text(
        '[settings]\nshading = "physical"\n'
        "[camera]\nposition = [0, 0.5, 4]\nlook_at = [0, 0.3, 0]\nresolution = [24, 16]\n"
        '[[lights]]\nkind = "point"\nspectrum = "cie:D65"\nposition = [1, 2, 3]\npower = 40\n'
        '[[materials]]\nname = "cyan"\ndiffuse = "colorchecker:cyan"\nspecular = 0.2\n'
        '[[materials]]\nname = "floor"\ndiffuse = "colorchecker:neutral 5"\nspecular = 0\n'
        '[[objects]]\nkind = "sphere"\ncenter = [0, 0.6, 0]\nradius = 0.6\nmaterial = "cyan"\n'
        '[[objects]]\nkind = "plane"\npoint = [0, 0, 0]\nnormal = [0, 1, 0]\nmaterial = "floor"\n'
        '[[objects]]\nkind = "sphere"\ncenter = [-1.3, 0.4, 0]\nradius = 0.4\n'
        'material = "floor"\n',
        encoding="utf-8",
    )
    for name, extra in (("lamp", ("--view", tmp_path / "lamp.html")),
                        ("lampA", ("--light", "led:590"))):  # fmt: skip
        done = run_cli("render", scene, "--model", "both", "--quiet", "--out",
                       tmp_path / f"{name}.exr", *extra)  # fmt: skip
        assert done.returncode == 0, done.stderr
    open_page(browser, tmp_path / "lamp.html")
    choose_lights(browser, ["led:590"])
    for key, name in (("i0", "spectral-model"), ("i1", "rgb-model")):
        near(linear(browser, key), exr(tmp_path, f"lampA.{name}.exr").rgb)
    pair = [tmp_path / "lampA.spectral-model.exr", tmp_path / "lampA.rgb-model.exr"]
    assert run_cli("compare", *pair, "--out", tmp_path / "cmp").returncode == 0
    report = json.loads((tmp_path / "cmp" / "stats.json").read_text())
    (difference,) = browser.execute_script("return spectralView.differences()")
    assert difference["scale"] == pytest.approx(report["delta_e_scale"], rel=1e-5)
    assert report["delta_e_scale"] > 10  # radiance far below 1: the scale is compare's own
    for key, value in report["stats"].items():
        assert difference["stats"][key] == pytest.approx(value, rel=1e-4, abs=1e-6), key
    assert difference["scaleRule"].startswith("ΔE on the scale where the 99th percentile")


def test_the_camera_stays_as_rendered_when_the_models_are_relit(browser, tmp_path):
    done = run_cli("render", "colorchecker_camera", "--resolution", "16x12", "--model", "both",
                   "--quiet", "--out", tmp_path / "cam.exr", "--view",
                   tmp_path / "cam.html")  # fmt: skip
    assert done.returncode == 0, done.stderr
    open_page(browser, tmp_path / "cam.html")
    keys = browser.execute_script("return spectralView.data.images.map((i) => i.model)")
    assert keys == ["spectral", "rgb", "camera"]
    camera_map = browser.execute_script("return spectralView.values('d1')")
    choose_lights(browser, ["cie:A"] * browser.execute_script(
        "return spectralView.data.renders[0].relighting.lights.length"))  # fmt: skip
    np.testing.assert_array_equal(linear(browser, "i2"), exr(tmp_path, "cam.camera.exr").rgb)
    assert browser.execute_script("return spectralView.values('d1')") == camera_map
    labels = {o.get_attribute("value"): o.text for o in
              browser.find_elements(By.CSS_SELECTOR, "#a-select option")}  # fmt: skip
    assert labels["i0"].endswith("· relit") and labels["d0"].endswith("· relit")
    assert labels["i2"].endswith("(as rendered, not relit)")
    assert labels["d1"].endswith("(as rendered, not relit)")
    note = browser.find_element(By.CSS_SELECTOR, "#notes li.relight").text
    assert "The camera's image and its ΔE map stay as rendered" in note


def test_a_page_of_files_says_it_cannot_relight(opened):
    driver, _folder = opened
    assert driver.find_elements(By.CSS_SELECTOR, "fieldset[id^=relight]") == []
    note = driver.find_element(By.CSS_SELECTOR, "#notes li.relight").text
    assert "Relighting: not from these files" in note and "--view" in note


def test_the_served_page_opens(browser, relit):
    """spectral view --serve of the files (no factors) and the page as served over HTTP."""
    import os
    import signal
    import subprocess
    import sys

    from conftest import REPO

    env = dict(os.environ, PYTHONWARNINGS="ignore", COLOUR_SCIENCE__FILTER_USAGE_WARNINGS="1")
    server = subprocess.Popen(
        [sys.executable, "-m", "spectral", "view", str(relit / "cc"), "--serve", "--port", "0"],
        cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        line = ""
        while not line.startswith("serving the page at"):
            line = server.stdout.readline()
            assert line or server.poll() is None, server.stderr.read()
        address = line.split()[4]
        assert address.startswith("http://127.0.0.1:")
        driver = browser
        start = time.perf_counter()
        driver.get(address)
        while not driver.execute_script("return document.body.dataset.ready || ''"):
            assert time.perf_counter() - start < OPEN_TIMEOUT_S
            time.sleep(0.02)
        assert driver.execute_script("return document.body.dataset.ready") == "true"
        np.testing.assert_array_equal(linear(driver, "i0"), exr(relit, "cc.spectral-model.exr").rgb)
        assert (
            "not from these files" in driver.find_element(By.CSS_SELECTOR, "#notes li.relight").text
        )
        server.send_signal(signal.SIGINT)
        server.communicate(timeout=60)
    finally:
        if server.poll() is None:
            server.kill()
            server.communicate()
    assert server.returncode == 130


def test_a_notebooks_iframe_opens_and_relights(browser, tmp_path):
    """RenderResult._repr_html_: the page in a sandboxed iframe (srcdoc), as a notebook
    shows it, opens and relights there."""
    scene = sp.load_scene(sp.example_scene_path("colorchecker"))
    camera = scene.camera.with_resolution(32, 24)
    result = sp.render(scene, camera=camera, progress=False)
    under_a = sp.render(scene_under(sp.example_scene_path("colorchecker"), "cie:A"),
                        camera=camera, progress=False)  # fmt: skip
    (tmp_path / "notebook.html").write_text(
        f"<!DOCTYPE html><html><body>{result._repr_html_()}</body></html>", encoding="utf-8"
    )
    browser.get((tmp_path / "notebook.html").as_uri())
    browser.switch_to.frame(browser.find_element(By.TAG_NAME, "iframe"))
    try:
        start = time.perf_counter()
        while not browser.execute_script("return document.body.dataset.ready || ''"):
            assert time.perf_counter() - start < OPEN_TIMEOUT_S, "the iframe did not open"
            time.sleep(0.02)
        assert browser.execute_script("return document.body.dataset.ready") == "true"
        np.testing.assert_array_equal(linear(browser, "i0"), result.images["spectral"])
        choose_lights(browser, ["cie:A", "cie:A"])
        near(linear(browser, "i0"), under_a.images["spectral"])
        near(linear(browser, "i1"), under_a.images["rgb"])
    finally:
        browser.switch_to.default_content()


# --- opening a large pair -----------------------------------------------------------------


def test_a_1920x1080_pair_opens_quickly(browser, tmp_path, shots):
    start = time.perf_counter()
    done = run_cli("render", "two_lights", "--resolution", "1920x1080", "--model", "both",
                   "--quiet", "--out", tmp_path / "big.exr", "--view",
                   tmp_path / "relit.html")  # fmt: skip
    assert done.returncode == 0, done.stderr
    rendered = time.perf_counter() - start
    start = time.perf_counter()
    assert run_cli("view", tmp_path / "big", "--out", tmp_path / "big.html").returncode == 0
    built = time.perf_counter() - start
    seconds, timings = open_page(browser, tmp_path / "big.html")
    size = (tmp_path / "big.html").stat().st_size
    lines = [
        f"1920x1080 pair: page {size / 1e6:.1f} MB built in {built:.2f} s; opened in headless "
        f"Chromium in {seconds:.2f} s (ready {timings['readyMs']:.0f} ms after navigation: "
        f"script from {timings['scriptMs']:.0f} ms, arrays decoded {timings['decodedMs']:.0f} "
        f"ms, first draw {timings['drawMs']:.0f} ms)"
    ]
    browser.save_screenshot(str(shots / "pair-1920x1080.png"))
    assert seconds < 20  # generous: the target (2 s) is measured and reported, not asserted
    # The page render --view made, with the factors for relighting: its size, how long it
    # takes to open, and to relight both lights (the images and the ΔE map).
    relit_seconds, relit_timings = open_page(browser, tmp_path / "relit.html")
    relit_size = (tmp_path / "relit.html").stat().st_size
    start = time.perf_counter()
    browser.execute_async_script(
        "const done = arguments[arguments.length - 1];"
        "spectralView.relight(0, ['cie:D65', 'led:590', null]).then(() => done(true));"
    )
    relight = time.perf_counter() - start
    relit_timings = browser.execute_script("return spectralView.timings")
    lines.append(
        f"1920x1080 render --view (with relighting): page {relit_size / 1e6:.1f} MB, the "
        f"render and its page {rendered:.1f} s; opened in {relit_seconds:.2f} s (ready "
        f"{relit_timings['readyMs']:.0f} ms); two lights relit in {relight:.2f} s (in the "
        f"page {relit_timings['relightMs']:.0f} ms, of which the factors' first decoding "
        f"{relit_timings['relightDecodeMs']:.0f} ms)"
    )
    assert browser.find_element(By.ID, "relight-status-0").text.startswith("relit:")
    browser.save_screenshot(str(shots / "relit-1920x1080.png"))
    print("\n" + "\n".join(lines))
    (shots / "timing.txt").write_text("\n".join(lines) + "\n")
    assert relit_seconds < 20 and relight < 30
