"""`spectral compare` and the compare module: statistics against direct colour-science ΔE,
the headline's default objects (planes left out), physical renders' ΔE on the auto-exposure
scale, and the older output names."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import run_cli
from PIL import Image

import spectral as sp
from spectral.analysis.compare import DeltaEStats, compare_renders, load_render
from spectral.errors import SpectralError


@pytest.fixture(scope="module")
def renders(tmp_path_factory):
    """The two-lights scene at 48×32: both models, the spectral EXR, and an ACEScg render."""
    folder = tmp_path_factory.mktemp("renders")
    scene = sp.load_scene(sp.example_scene_path("two_lights"))
    camera = scene.camera.with_resolution(48, 32)
    result = sp.render(scene, keep_spectra=True, camera=camera, progress=False)
    sp.save_render(result, folder / "shot.exr", spectral_exr=folder / "cube.exr")
    aces = sp.render(scene, ("rgb",), space="ACEScg", camera=camera, progress=False)
    sp.save_render(aces, folder / "aces.exr")
    small = sp.render(scene, ("rgb",), camera=scene.camera.with_resolution(24, 16), progress=False)
    sp.save_render(small, folder / "small.exr")
    return folder, result


def test_statistics_match_colour_science_delta_e(renders):
    import colour

    folder, result = renders
    report = compare_renders(folder / "shot.spectral-model.exr", folder / "shot.rgb-model.exr")
    white = np.array([0.3127, 0.3290])
    # The exact inverse of the XYZ→RGB matrix the renders were projected with (colour's
    # matrix_RGB_to_XYZ is derived from the primaries and differs in the 5th digit).
    to_xyz = np.linalg.inv(colour.RGB_COLOURSPACES["sRGB"].matrix_XYZ_to_RGB)
    lab = [
        colour.XYZ_to_Lab(result.images[m].astype(np.float64) @ to_xyz.T, white)
        for m in ("spectral", "rgb")
    ]
    de = np.asarray(colour.delta_E(lab[0], lab[1], method="CIE 2000"))
    # The background never counts; infinite planes (the floor) are left out by default.
    planes = [i for i, o in enumerate(result.scene.objects) if o.label.startswith("plane ")]
    de = de[(result.object_id >= 0) & ~np.isin(result.object_id, planes)]
    stats = report["stats"]
    assert stats["mean"] == pytest.approx(de.mean(), rel=1e-5)
    assert stats["median"] == pytest.approx(np.median(de), rel=1e-5)
    assert stats["p95"] == pytest.approx(np.percentile(de, 95), rel=1e-5)
    assert stats["max"] == pytest.approx(de.max(), rel=1e-5)
    assert stats["share_above_2"] == pytest.approx(np.mean(de > 2))
    assert stats["max"] > 5  # the blue LED on the cyan sphere: the models differ


def test_per_object_rows_from_the_object_ids(renders):
    folder, result = renders
    report = compare_renders(folder / "shot.spectral-model.exr", folder / "shot.rgb-model.exr")
    names = [row["name"] for row in report["regions"]]
    assert names == [obj.label for obj in result.scene.objects]
    assert sum(row["count"] for row in report["regions"]) == (result.object_id >= 0).sum()
    cyan = next(row for row in report["regions"] if "cyan" in row["name"])
    white = next(row for row in report["regions"] if "white" in row["name"])
    assert cyan["mean"] > 3 * white["mean"]


def _with_ids_beside_rgb(source, target):
    """``source`` rewritten as one part, its objectId channel beside R, G, B and the
    objectNames in the image's header: files as written before the ids had a part."""
    import OpenEXR

    image, ids = OpenEXR.File(str(source), separate_channels=True).parts
    header = {k: v for k, v in image.header.items() if k not in ("channels", "name", "chunkCount")}
    header["objectNames"] = ids.header["objectNames"]
    channels = {name: np.ascontiguousarray(c.pixels) for name, c in image.channels.items()}
    channels["objectId"] = np.ascontiguousarray(ids.channels["objectId"].pixels)
    OpenEXR.File(header, channels).write(str(target))


def test_compare_of_exrs_with_the_ids_beside_rgb_reports_per_object(renders, tmp_path):
    folder, result = renders
    pair = [folder / "shot.spectral-model.exr", folder / "shot.rgb-model.exr"]
    for model, path in zip(("a", "b"), pair, strict=True):
        _with_ids_beside_rgb(path, tmp_path / f"{model}.exr")
    now = compare_renders(*pair)
    old = compare_renders(tmp_path / "a.exr", tmp_path / "b.exr")
    assert old["regions"] == now["regions"] and old["stats"] == now["stats"]
    assert [row["name"] for row in old["regions"]] == [o.label for o in result.scene.objects]


def test_a_spectral_exr_is_projected_to_the_spectral_models_image(renders):
    folder, result = renders
    report = compare_renders(folder / "cube.exr", folder / "shot.spectral-model.exr")
    assert report["stats"]["max"] < 1e-3
    assert load_render(folder / "cube.exr").projected
    # The spectral EXR carries the object ids too: per-object rows against the RGB model.
    rows = compare_renders(folder / "cube.exr", folder / "shot.rgb-model.exr")["regions"]
    assert [row["name"] for row in rows] == [obj.label for obj in result.scene.objects]


def test_mask_regions_and_outputs(renders, tmp_path):
    folder, _ = renders
    mask = np.zeros((32, 48), dtype=np.uint8)
    mask[:, :24], mask[:, 24:] = 1, 2
    Image.fromarray(mask).save(tmp_path / "mask.png")
    out = tmp_path / "report"
    report = compare_renders(
        folder / "shot.spectral-model.exr",
        folder / "shot.rgb-model.exr",
        out,
        mask=tmp_path / "mask.png",
        metric="de76",
    )
    assert [row["id"] for row in report["regions"]] == [1, 2]
    assert report["pixels"] == 32 * 48
    saved = json.loads((out / "stats.json").read_text())
    assert saved["metric"] == "de76" and saved["stats"] == report["stats"]
    for name in ("difference.png", "side_by_side.png"):
        assert Image.open(out / name).size[0] > 48


def test_statistics_of_hand_picked_values():
    """Ten values, some exactly on the thresholds 1, 2 and 5 (shares count strictly above).
    Hand: mean 36/10; median (2 + 2.5)/2; p95 by linear interpolation at rank 0.95·9 = 8.55
    between 8 and 10: 8 + 0.55·2 = 9.1."""
    values = np.array([[5.0, 0.5, 10.0, 1.0, 2.5], [0.0, 8.0, 2.0, 1.5, 5.5]])
    stats = DeltaEStats.of(values)
    assert stats.count == 10
    assert stats.mean == pytest.approx(3.6, rel=1e-15)
    assert stats.median == pytest.approx(2.25, rel=1e-15)
    assert stats.p95 == pytest.approx(9.1, rel=1e-15)
    assert stats.max == 10.0
    assert stats.share_above_1 == pytest.approx(0.7)  # 1.5 2 2.5 5 5.5 8 10 (not 1 itself)
    assert stats.share_above_2 == pytest.approx(0.5)  # 2.5 5 5.5 8 10
    assert stats.share_above_5 == pytest.approx(0.3)  # 5.5 8 10
    with pytest.raises(SpectralError, match="no values"):
        DeltaEStats.of([])


def test_rmse_metric(renders):
    folder, result = renders
    report = compare_renders(
        folder / "shot.spectral-model.exr", folder / "shot.rgb-model.exr", metric="rmse"
    )
    diff = result.images["spectral"].astype(np.float64) - result.images["rgb"]
    planes = [i for i, o in enumerate(result.scene.objects) if o.label.startswith("plane ")]
    headline = (result.object_id >= 0) & ~np.isin(result.object_id, planes)  # not the floor
    rmse = np.sqrt(np.mean(diff**2, axis=-1))[headline]  # nor the background
    assert report["stats"]["mean"] == pytest.approx(rmse.mean(), rel=1e-5)


def test_mismatched_size_and_space_are_clear_errors(renders):
    folder, _ = renders
    with pytest.raises(SpectralError, match="same size"):
        compare_renders(folder / "shot.rgb-model.exr", folder / "small.exr")
    with pytest.raises(SpectralError, match=r"(?i)acescg.*same space"):
        compare_renders(folder / "shot.rgb-model.exr", folder / "aces.exr")


def test_cli_compare_json_and_errors(renders, tmp_path):
    folder, _ = renders
    ok = run_cli(
        "compare", folder / "shot.spectral-model.exr", folder / "shot.rgb-model.exr", "--json"
    )
    assert ok.returncode == 0, ok.stderr
    report = json.loads(ok.stdout)
    assert set(report["stats"]) >= {
        "mean",
        "median",
        "p95",
        "max",
        "share_above_1",
        "share_above_2",
        "share_above_5",
    }
    missing = run_cli("compare", tmp_path / "nope.exr", folder / "shot.rgb-model.exr")
    assert missing.returncode == 2 and "nope.exr" in missing.stderr
    sizes = run_cli(
        "compare", folder / "shot.rgb-model.exr", folder / "small.exr", "--out", tmp_path / "o"
    )
    assert sizes.returncode == 2 and "same size" in sizes.stderr
    assert not (tmp_path / "o").exists()


def test_a_spectral_exr_is_projected_with_the_renders_observer(tmp_path):
    """Regression: spectral EXRs were always projected with the CIE 1931 observer, so a
    CIE 1964 render compared against its own spectral EXR showed ΔE up to ~4."""
    scene = sp.scene_from_dict(
        {
            "settings": {"observer": "cie1964"},
            "camera": {"position": [0, 0, 5], "resolution": [16, 12]},
            "lights": [{"kind": "directional", "direction": [0, 0, 1]}],
            "materials": [{"name": "m", "diffuse": "colorchecker:cyan"}],
            "objects": [{"kind": "sphere", "radius": 1, "material": "m"}],
        }
    )
    result = sp.render(scene, ("spectral",), keep_spectra=True, progress=False)
    sp.save_render(result, tmp_path / "rgb.exr", spectral_exr=tmp_path / "cube.exr")
    report = compare_renders(tmp_path / "cube.exr", tmp_path / "rgb.exr")
    assert report["stats"]["max"] < 1e-3
    # An explicit observer still wins over the file's.
    forced = load_render(tmp_path / "cube.exr", observer="cie1931")
    assert not np.allclose(forced.rgb, load_render(tmp_path / "cube.exr").rgb, atol=1e-3)


# --- the ΔE headline's default objects: infinite planes are background ------------------------


def test_select_objects_leaves_planes_out_by_default():
    from spectral.analysis.compare import select_objects

    labels = ["sphere 1 (white)", "plane 2 (floor)", "rectangle 3 (card)", "wall"]
    assert select_objects(labels) == (0, 2, 3)  # a rectangle is finite; a named object counts
    assert select_objects(labels, ["all"]) == (0, 1, 2, 3)
    assert select_objects(labels, ["floor", "white"]) == (0, 1)
    assert select_objects(labels, exclude=["card"]) == (0, 3)
    assert select_objects(["plane 1 (floor)"]) == (0,)  # only planes: they are what there is


def test_render_and_compare_leave_the_floor_out_of_the_headline(tmp_path):
    from spectral.colorimetry.difference import delta_e
    from spectral.io.exr import read_exr

    out = tmp_path / "t.exr"
    done = run_cli("render", "two_lights", "--model", "both", "--resolution", "64x40", "--out", out)
    assert done.returncode == 0, done.stderr
    a, b = tmp_path / "t.spectral-model.exr", tmp_path / "t.rgb-model.exr"
    ra, rb = read_exr(a), read_exr(b)
    de = delta_e(ra.rgb, rb.rgb, "srgb-linear")
    floor = ra.object_names.index("plane 5 (floor)")
    spheres = (ra.object_id >= 0) & (ra.object_id != floor)
    objects = ra.object_id >= 0
    headline = next(x for x in done.stdout.splitlines() if x.startswith("ΔE 2000 spectral vs RGB"))
    assert "4 of 5 objects (without plane 5 (floor))" in headline
    assert f"{int(spheres.sum())} pixels" in headline
    assert f"mean {de[spheres].mean():.3f}" in headline
    assert any("plane 5 (floor)" in x and "(left out)" in x for x in done.stdout.splitlines())
    # compare: the same rule from the EXRs' labels; --objects all takes every object
    report = json.loads(run_cli("compare", a, b, "--json").stdout)
    assert report["excluded"] == ["plane 5 (floor)"] and report["pixels"] == int(spheres.sum())
    assert report["stats"]["mean"] == pytest.approx(de[spheres].mean(), rel=1e-9)
    every = json.loads(run_cli("compare", a, b, "--json", "--objects", "all").stdout)
    assert every["excluded"] == [] and every["pixels"] == int(objects.sum())
    assert every["stats"]["mean"] == pytest.approx(de[objects].mean(), rel=1e-9)
    # render's --objects all too
    done = run_cli(
        "render",
        "two_lights",
        "--model",
        "both",
        "--resolution",
        "64x40",
        "--out",
        out,
        "--objects",
        "all",
    )
    assert f"over all 5 objects, {int(objects.sum())} pixels" in done.stdout


# --- ΔE of physical-flavour renders on the auto-exposure scale -------------------------------


PHYSICAL_SCENE = """
[settings]
shading = "physical"
grid = {start = 400, stop = 700, step = 20}

[camera]
position = [0, 1, 6]
look_at = [0, 0.5, 0]
fov = 40
resolution = [64, 48]

[[lights]]
kind = "point"
spectrum = "cie:A"
position = [2, 4, 4]
intensity = 0.01

[[materials]]
name = "cyan"
diffuse = "colorchecker:cyan"
specular = 0.1

[[materials]]
name = "orange"
diffuse = "colorchecker:orange"
specular = 0.1

[[materials]]
name = "floor"
diffuse = "colorchecker:neutral 8"
specular = 0.0

[[objects]]
kind = "sphere"
center = [-0.8, 0.7, 0]
radius = 0.7
material = "cyan"

[[objects]]
kind = "sphere"
center = [0.8, 0.7, 0]
radius = 0.7
material = "orange"

[[objects]]
kind = "plane"
point = [0, 0, 0]
normal = [0, 1, 0]
material = "floor"
"""


def test_physical_delta_e_is_on_the_auto_exposure_scale(tmp_path, colour):
    from spectral.colorimetry.difference import delta_e
    from spectral.io.exr import read_exr

    (tmp_path / "phys.toml").write_text(PHYSICAL_SCENE)
    done = run_cli("render", "phys.toml", "--model", "both", "--out", "p.exr", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    a, b = tmp_path / "p.spectral-model.exr", tmp_path / "p.rgb-model.exr"
    ra, rb = read_exr(a), read_exr(b)
    spheres = np.isin(ra.object_id, [0, 1])  # the floor (a plane) is background
    to_y = colour.RGB_COLOURSPACES["sRGB"].matrix_RGB_to_XYZ[1]
    y = ra.rgb.astype(np.float64) @ to_y
    scale = 1 / np.percentile(y[spheres], 99)
    assert 1e5 < scale < 1e8  # absolute radiance: Y far below 1e-4 here
    de = delta_e(ra.rgb * scale, rb.rgb * scale, "srgb-linear")[spheres]
    raw = delta_e(ra.rgb, rb.rgb, "srgb-linear")[spheres]
    assert raw.mean() < 0.1 * de.mean()  # on the images' own scale ΔE is near zero
    lines = done.stdout.splitlines()
    note = next(x for x in lines if x.startswith("ΔE on the scale where the 99th percentile"))
    assert float(note.split("× ")[1].split(")")[0]) == pytest.approx(scale, rel=1e-4)
    headline = next(x for x in lines if x.startswith("ΔE 2000 spectral vs RGB"))
    assert f"mean {de.mean():.3f}" in headline
    # compare: the same scale, from the EXRs' spectralShading = physical, kept in stats.json
    done = run_cli("compare", a, b, "--out", tmp_path / "cmp", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    report = json.loads((tmp_path / "cmp" / "stats.json").read_text())
    assert report["delta_e_scale"] == pytest.approx(scale, rel=1e-4)
    assert "99th percentile of Y" in report["delta_e_scale_rule"]
    assert report["stats"]["mean"] == pytest.approx(de.mean(), rel=1e-4)
    # RMSE stays in the images' units; classic renders are unchanged (their white is Y = 1)
    rmse = json.loads(run_cli("compare", a, b, "--metric", "rmse", "--json").stdout)
    assert rmse["delta_e_scale"] is None
    classic = tmp_path / "c.exr"
    run_cli("render", "two_lights", "--model", "both", "--resolution", "32x20", "--out", classic)
    pair = (tmp_path / "c.spectral-model.exr", tmp_path / "c.rgb-model.exr")
    assert json.loads(run_cli("compare", *pair, "--json").stdout)["delta_e_scale"] is None


# --- output names: the current ones and the older ones compare still reads ------------------


def test_other_naming_maps_current_and_earlier_names_both_ways():
    from pathlib import Path

    from spectral.io.naming import other_naming

    pairs = [
        ("a/x.spectral-model.exr", "a/x.spectral.exr"),
        ("x.rgb-model.exr", "x.rgb.exr"),
        ("x.spectrum.exr", "x.spectra.exr"),
    ]
    for current, earlier in pairs:
        assert other_naming(Path(current)) == Path(earlier)
        assert other_naming(Path(earlier)) == Path(current)
    assert other_naming(Path("x.exr")) is None
    assert other_naming(Path(".spectral.exr")) is None


def test_compare_reads_the_names_earlier_versions_wrote(tmp_path):
    from spectral.analysis.compare import compare_renders

    out = tmp_path / "shot.exr"
    run_cli("render", "two_lights", "--out", out, "--model", "both", "--resolution", "8x6")
    now = compare_renders(tmp_path / "shot.spectral-model.exr", tmp_path / "shot.rgb-model.exr")
    # Renamed to the older names (x.spectral.exr, x.rgb.exr):
    for model in ("spectral", "rgb"):
        (tmp_path / f"shot.{model}-model.exr").rename(tmp_path / f"shot.{model}.exr")
    for a, b in (("spectral.exr", "rgb.exr"), ("spectral-model.exr", "rgb-model.exr")):
        report = compare_renders(tmp_path / f"shot.{a}", tmp_path / f"shot.{b}")
        assert report["a"].endswith("shot.spectral.exr") and report["b"].endswith("shot.rgb.exr")
        assert report["stats"] == now["stats"] and now["stats"]["max"] > 1
