"""Outputs and tools around the bispectral materials: the bispectral EXR (Fichet et al. 2021
reflective layout, read back by colour-science), ``spectral spectra show`` of a matrix, the
example scene ``fluorescent`` and the photon budget of a render's first hits.

Reference values: the layout's channel count (the reference ``BiSpectral.exr``: 864 on 41
bands), the shipped matrices' D65 luminance (tests/test_fluorescence.py's table) and a
photon budget computed by hand on one plane.
"""

from __future__ import annotations

import numpy as np
import pytest

import spectral as sp
from spectral.analysis.fluorescent_colour import YIELD_COLUMNS
from spectral.errors import SpectralError
from spectral.spectra.bispectral import measured_reradiation
from tests.conftest import run_cli, write_text

GRID_41 = sp.WavelengthGrid(380, 780, 10)


def two_patches(grid: str = "380:780:10", resolution=(8, 6), extra: str = "") -> str:
    """A pink Post-It (left) and a grey card (right) facing a D65 light head on, seen by an
    orthographic camera with background above and below them."""
    w, h = resolution
    return f"""
[settings]
grid = "{grid}"
shading = "physical"
extrapolate = "zero"
{extra}
[camera]
kind = "orthographic"
position = [0, 0, 1]
look_at = [0, 0, 0]
width = 2.0
resolution = [{w}, {h}]

[[lights]]
kind = "directional"
spectrum = "cie:D65"
direction = [0, 0, 1]

[[materials]]
name = "pink"
fluorescence = "postit_pink"
specular = 0.0

[[materials]]
name = "grey"
diffuse = 0.5
specular = 0.0

[[objects]]
kind = "rectangle"
center = [-0.5, 0, 0]
normal = [0, 0, 1]
size = [1, 1]
material = "pink"

[[objects]]
kind = "rectangle"
center = [0.5, 0, 0]
normal = [0, 0, 1]
size = [1, 1]
material = "grey"
"""


def listing(folder):
    return sorted(p.name for p in folder.iterdir())


# --- the bispectral EXR -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def bispectral_file(tmp_path_factory):
    folder = tmp_path_factory.mktemp("bispectral")
    scene = write_text(folder / "patches.toml", two_patches())
    done = run_cli("render", scene, "--out", "p.exr", "--bispectral-exr", "b.exr", cwd=folder)
    assert done.returncode == 0, done.stderr
    return folder / "b.exr"


def test_the_bispectral_exr_has_the_reference_layouts_864_channels(bispectral_file):
    import OpenEXR

    from spectral.io.exr import bispectral_channel_count

    image, ids = OpenEXR.File(str(bispectral_file), header_only=True).parts
    names = [c.name for c in image.header["channels"]]
    assert len(names) == 864 == bispectral_channel_count(41)
    assert {"R", "G", "B", "T.380,000000nm", "T.380,000000nm.390,000000nm"} <= set(names)
    pairs = [n for n in names if n.count("nm") == 2]
    assert len(pairs) == 820  # λin < λout only: no anti-Stokes channel
    assert "T.390,000000nm.380,000000nm" not in names
    assert image.header["spectralLayoutVersion"] == "1.0"
    assert "emissiveUnits" not in image.header  # reflective: the values are not radiance
    assert ids.name() == "objectId"


def test_colour_science_reads_it_back_to_the_matrices(bispectral_file):
    import colour

    components, spec = colour.io.read_spectral_image_Fichet2021(
        bispectral_file, additional_data=True
    )
    assert spec.is_bispectral and not spec.is_emissive
    pink = measured_reradiation("postit_pink", GRID_41).matrix.astype(np.float32)
    wl = GRID_41.wavelengths
    t_wl, diagonal = components["T"]
    np.testing.assert_array_equal(t_wl, wl)
    # rows 1-4: pink on columns 0-3, grey on 4-7; rows 0 and 5: the background
    np.testing.assert_array_equal(diagonal[2, 1], np.diagonal(pink))
    np.testing.assert_array_equal(diagonal[2, 6], np.full(41, 0.5, dtype=np.float32))
    assert not diagonal[0].any() and not diagonal[5].any()
    for i, excitation in enumerate(wl[:-1]):
        out_wl, values = components[float(excitation)]
        np.testing.assert_array_equal(out_wl, wl[i + 1 :])
        np.testing.assert_array_equal(values[3, 2], pink[i + 1 :, i])
        assert not values[3, 5].any() and not values[0].any()  # grey: no fluorescence
    assert pink[23, 18] == pytest.approx(0.0472522)  # 560 → 610 nm, the reference's entry


def test_its_preview_is_each_matrix_under_the_spaces_white(bispectral_file):
    from spectral.analysis.bispectral_image import matrix_colours
    from spectral.io.exr import read_exr

    exr = read_exr(bispectral_file)
    pink = measured_reradiation("postit_pink", GRID_41, extrapolate="zero")
    projection = sp.Projection.create(GRID_41)
    expected = matrix_colours(pink.matrix[None], projection)[0]
    np.testing.assert_allclose(exr.rgb[2, 1], expected, rtol=1e-6)
    assert exr.rgb[2, 1, 0] > 1.2  # its reradiated red: more than a white reflector
    np.testing.assert_allclose(exr.rgb[2, 6], 0.5, rtol=1e-6)  # grey: 0.5 in every channel
    assert exr.object_id[2].tolist() == [0] * 4 + [1] * 4


def test_without_fluorescence_the_file_holds_the_diagonal_only(tmp_path):
    import OpenEXR

    text = two_patches().replace('fluorescence = "postit_pink"', "diffuse = 0.25")
    scene = write_text(tmp_path / "plain.toml", text)
    done = run_cli("render", scene, "--out", "p.exr", "--bispectral-exr", "b.exr", "--half",
                   cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    channels = OpenEXR.File(str(tmp_path / "b.exr"), separate_channels=True).parts[0].channels
    assert channels["T.550,000000nm"].pixels.dtype == np.float16  # --half
    assert channels["T.550,000000nm"].pixels[2].tolist() == [0.25] * 4 + [0.5] * 4
    assert not any(c.pixels.any() for n, c in channels.items() if n.count("nm") == 2)


def test_a_bispectral_exr_that_cannot_fit_is_refused_and_nothing_is_written(tmp_path, monkeypatch):
    import spectral.memory
    from spectral.io.exr import bispectral_exr_bytes

    scene = write_text(tmp_path / "patches.toml", two_patches())
    planes = bispectral_exr_bytes(480, 640, 41)
    assert planes == 640 * 480 * 864 * 4
    monkeypatch.setattr(spectral.memory, "available_bytes", lambda: planes // 2)
    done = run_cli("render", scene, "--out", "p.exr", "--bispectral-exr", "b.exr",
                   "--resolution", "640x480", cwd=tmp_path)  # fmt: skip
    assert done.returncode == 2
    assert "--bispectral-exr (864 channels)" in done.stderr
    assert "no --bispectral-exr" in done.stderr
    assert listing(tmp_path) == ["patches.toml"]
    done = run_cli("render", scene, "--out", "p.exr", "--resolution", "640x480",
                   "--quiet", cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr  # the same render without it fits


def test_the_writer_refuses_bad_input_by_name(tmp_path):
    target = tmp_path / "b.exr"
    eye = np.eye(2)[None]
    preview = np.zeros((1, 2, 3))
    cases = [
        (np.eye(3)[None], [[0, 0]], [400, 500], preview, r"matrices have shape \(1, 3, 3\)"),
        (eye, [[0, 1]], [400, 500], preview, r"matrix_index holds 0..1"),
        (eye, [[0.0, 0.0]], [400, 500], preview, "integer array"),
        (eye, [[0, 0]], [500, 400], preview, "strictly increasing"),
        (eye * np.nan, [[0, 0]], [400, 500], preview, "matrices: 4 NaN"),
        (eye, [[0, 0]], [400, 500], np.zeros((2, 2, 3)), "RGB preview is 2×2"),
    ]
    for matrices, index, wl, rgb, message in cases:
        with pytest.raises(SpectralError, match=message):
            sp.write_bispectral_exr(target, matrices, np.array(index), wl, rgb)
    with pytest.raises(SpectralError, match="half-float range"):
        sp.write_bispectral_exr(target, eye * 1e5, np.array([[0, 0]]), [400, 500], preview,
                                half=True)  # fmt: skip
    assert listing(tmp_path) == []


# --- spectra show of a fluorescent material ---------------------------------------------------


def shown_rows(stdout: str) -> np.ndarray:
    lines = stdout.splitlines()
    start = lines.index(",".join(YIELD_COLUMNS)) + 1
    rows = [ln for ln in lines[start:] if not ln.startswith("#")]
    return np.array([[float(v) for v in ln.split(",")] for ln in rows])


def shown_colour(stdout: str, label: str) -> tuple[float, tuple[float, float]]:
    line = next(ln for ln in stdout.splitlines() if ln.startswith(f"# {label}:"))
    words = line.split()
    y = float(words[words.index("Y") + 1])
    at = words.index("xy")
    return y, (float(words[at + 1]), float(words[at + 2]))


REFERENCE = {  # tests/test_fluorescence.py: Y under D65 as stored and diagonal alone; xy
    "postit_pink": (55.78, 40.03, (0.4053, 0.2770), (0.3467, 0.2512)),
    "postit_yellow": (94.92, 78.19, (0.4006, 0.4976), (0.4236, 0.4744)),
}


@pytest.mark.parametrize("name", list(REFERENCE))
def test_spectra_show_of_a_matrix_prints_the_published_colours(name):
    done = run_cli("spectra", "show", name, "--keep-noise")
    assert done.returncode == 0, done.stderr
    full, diagonal, xy_full, xy_diagonal = REFERENCE[name]
    assert shown_colour(done.stdout, "with fluorescence") == (full, xy_full)
    assert shown_colour(done.stdout, "diagonal alone") == (diagonal, xy_diagonal)
    added = next(ln for ln in done.stdout.splitlines() if "fluorescence adds Y" in ln)
    assert float(added.split()[-1]) == pytest.approx(full - diagonal, abs=0.01)
    assert "as stored (--keep-noise)" in done.stdout


def test_spectra_show_of_a_matrix_prints_the_modules_yields_per_band():
    from spectral.analysis.fluorescent_colour import band_yields, colour_under

    done = run_cli("spectra", "show", "postit_pink", "--grid", "300:780:10")
    assert done.returncode == 0, done.stderr
    grid = sp.WavelengthGrid(300, 780, 10)
    pink = measured_reradiation("postit_pink", grid, extrapolate="zero")  # the default cleaning
    rows = shown_rows(done.stdout)
    assert rows.shape == (49, 5)
    np.testing.assert_array_equal(rows[:, 0], grid.wavelengths)
    np.testing.assert_allclose(rows[:, 1], pink.diagonal, rtol=1e-5, atol=1e-12)
    np.testing.assert_allclose(rows[:, 2], pink.photon_yield(), rtol=1e-5)
    np.testing.assert_allclose(rows[:, 3], pink.energy_yield(), rtol=1e-5)
    np.testing.assert_allclose(rows[:, 1:], band_yields(pink)[:, 1:], rtol=1e-5, atol=1e-12)
    # below the diagonal's data (380 nm) the band only fluoresces; everywhere photons ≥ energy
    assert (rows[:8, 1] == 0).all() and (rows[:8, 4] == 1).all()
    fluoresces = rows[:, 4] > 0.01
    assert (rows[fluoresces, 2] > rows[fluoresces, 3]).all()  # the Stokes loss
    colour = colour_under(pink, sp.resolve("cie:D65", grid))
    y, xy = shown_colour(done.stdout, "with fluorescence")
    assert y == round(float(colour.full[1]), 2) and 40.03 + 15 < y < 56.40
    assert xy == tuple(np.round(colour.xy(colour.full), 4))
    assert "dropped 820 anti-Stokes entries" in done.stdout


def test_spectra_show_of_a_matrix_plots_and_reads_a_csv(tmp_path):
    rows = ["excitation_nm,emission_nm,value"]
    for ex in (400, 410, 420):
        for em in (400, 410, 420):
            value = 0.5 if ex == em else (0.1 if em > ex else 0.0)
            rows.append(f"{ex},{em},{value}")
    csv = write_text(tmp_path / "toy.csv", "# a toy matrix\n" + "\n".join(rows) + "\n")
    done = run_cli("spectra", "show", csv, "--grid", "400:420:10", "--plot", "toy.png",
                   cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    table = shown_rows(done.stdout)
    # 400 nm: 0.5 reflected, 0.1 into 410 and 420 each: photons 0.5 + 0.1·(410 + 420)/400
    np.testing.assert_allclose(table[0, 1:4], [0.5, 0.5 + 0.1 * 830 / 400, 0.7], rtol=1e-5)
    assert (tmp_path / "toy.png").stat().st_size > 10_000
    assert "# a toy matrix" in done.stdout


def test_spectra_list_lists_the_fluorescent_materials():
    done = run_cli("spectra", "list")
    assert done.returncode == 0
    lines = done.stdout.splitlines()
    at = next(i for i, ln in enumerate(lines) if ln.startswith("fluorescence:"))
    assert lines[at + 1].startswith("  postit_pink  (3M fluorescent pink Post-It")
    assert lines[at + 2].startswith("  postit_yellow  (3M fluorescent yellow Post-It")
    assert "excitation_nm,emission_nm,value" in lines[at + 3]


def test_keep_noise_is_for_matrices_only():
    done = run_cli("spectra", "show", "cie:D65", "--keep-noise")
    assert done.returncode == 2 and "not a fluorescence matrix" in done.stderr


# --- the example scene and --light ------------------------------------------------------------


def test_the_fluorescent_example_loads_without_notes_on_a_grid_from_300_nm():
    scene = sp.load_scene("fluorescent")
    assert scene.notes == ()
    assert scene.grid.wavelengths[0] == 300
    fluorescent = {m.name for m in scene.materials if m.fluorescence is not None}
    assert fluorescent == {"pink Post-It", "yellow Post-It", "brightened paper"}
    paper = scene.materials[scene.material_index("brightened paper")].fluorescence
    # the synthetic brightener: Φ = 0.8 of the photons a(λ) absorbs near 350 nm come back
    i = int(np.flatnonzero(scene.grid.wavelengths == 350)[0])
    reradiated = paper.photon_yield()[i] - paper.diagonal[i]
    assert reradiated == pytest.approx(0.8 * 0.8, rel=1e-6)  # Φ · a(350 nm) = 0.8 · 0.8


def test_the_fluorescent_example_with_both_models_under_d65():
    scene = sp.load_scene("fluorescent")
    camera = scene.camera.with_resolution(40, 24)
    result = sp.render(scene, ("spectral", "rgb"), camera=camera, progress=False)
    de = sp.delta_e(result.images["spectral"], result.images["rgb"], result.space)
    names = [obj.label for obj in scene.objects]
    per_object = {n: float(de[result.object_id == k].max()) for k, n in enumerate(names)}
    for ordinary in ("board", "plain paper", "red", "green", "blue", "white"):
        assert per_object[ordinary] < 1e-3  # no fluorescence: the models agree under D65
    for fluorescent, lo in (("pink Post-It", 10), ("yellow Post-It", 7), ("brightened paper", 6)):
        assert per_object[fluorescent] > lo
    # the fluorescence adds light (Y under D65: pink 40 → 56, yellow 78 → 95 by the data);
    # the brightener adds blue, where Y weighs little
    ratio = {}
    for k, n in enumerate(names):
        where = result.object_id == k
        ratio[n] = result.images["spectral"][where].mean(0) / result.images["rgb"][where].mean(0)
    assert 1.3 < _y_ratio(result, 1) < 1.5 and 1.15 < _y_ratio(result, 2) < 1.3
    assert 1.0 < _y_ratio(result, 3) < 1.05 and ratio["brightened paper"][2] > 1.1
    # the photon budget docs/physics.md quotes for the pink Post-It
    pink = next(b for b in sp.photon_budget(result) if b.material == "pink Post-It")
    assert pink.incident_energy == pytest.approx(1000 / np.sqrt(1.13), rel=1e-9)  # cos θ
    assert round(pink.shares()["reradiated_per_incident_photon"], 3) == 0.129
    assert round(pink.shares()["stokes_loss_per_incident_energy"], 3) == 0.024


def _y_ratio(result, k: int) -> float:
    """Y of object ``k`` in the spectral model over the RGB model."""
    y = result.space.matrix_to_xyz[1]
    where = result.object_id == k
    spectral, rgb = (result.images[m][where] @ y for m in ("spectral", "rgb"))
    return float(spectral.mean() / rgb.mean())


def test_render_light_swaps_every_light_and_an_ultraviolet_line_shows_only_fluorescence(
    tmp_path,
):
    done = run_cli("render", "fluorescent", "--out", "uv.exr", "--model", "both",
                   "--light", "mono:350", "--resolution", "40x24", cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    spectral_model = sp.read_exr(tmp_path / "uv.spectral-model.exr")
    rgb_model = sp.read_exr(tmp_path / "uv.rgb-model.exr")
    assert spectral_model.attributes["spectralLights"] == "directional mono:350"
    # 350 nm has no colour: the RGB model (each surface by its diagonal) sees nothing at all
    assert not rgb_model.rgb.any()
    ids, names = spectral_model.object_id, spectral_model.object_names
    y = spectral_model.rgb @ sp.colour_space("srgb-linear").matrix_to_xyz[1]
    lit = {n: float(y[ids == k].mean()) for k, n in enumerate(names)}
    for ordinary in ("board", "plain paper", "red", "green", "blue", "white"):
        assert lit[ordinary] == 0.0
    assert lit["brightened paper"] > 0 and lit["pink Post-It"] > 0
    blue = spectral_model.rgb[ids == names.index("brightened paper")].mean(axis=0)
    assert blue[2] > blue[0] and blue[2] > blue[1]  # the brightener's emission near 440 nm


def test_render_light_is_checked_first(tmp_path):
    done = run_cli("render", "fluorescent", "--out", "x.exr", "--light", "cie:D66",
                   cwd=tmp_path)  # fmt: skip
    assert done.returncode == 2
    assert "--light cie:D66" in done.stderr and "D65" in done.stderr  # a suggestion
    assert listing(tmp_path) == []


# --- the photon budget ------------------------------------------------------------------------

H_J_S, C_M_S = 6.62607015e-34, 299792458.0  # exact SI values


def one_plane(tmp_path, light: str = "constant:1", irradiance: float = 150.0) -> str:
    """A fluorophore that absorbs every photon at 400 nm and re-emits half of them at
    500 nm (Φ = 0.5), reflectance 0.2, 0.3, 0.4 at 400, 450, 500 nm, facing a directional
    light head on; a grey plane beside it."""
    write_text(tmp_path / "a.csv", "wavelength_nm,value\n400,1\n450,0\n500,0\n")
    write_text(tmp_path / "e.csv", "wavelength_nm,value\n400,0\n450,0\n500,1\n")
    write_text(tmp_path / "rho.csv", "wavelength_nm,value\n400,0.2\n450,0.3\n500,0.4\n")
    return f"""
[settings]
grid = "400:500:50"
shading = "physical"

[camera]
kind = "orthographic"
position = [0, 0, 1]
look_at = [0, 0, 0]
width = 2.0
resolution = [6, 4]

[[lights]]
kind = "directional"
spectrum = "{light}"
direction = [0, 0, 1]
irradiance = {irradiance}

[[materials]]
name = "dye"
diffuse = "rho.csv"
fluorescence = {{excitation = "a.csv", emission = "e.csv", quantum_yield = 0.5}}
specular = 0.0

[[materials]]
name = "grey"
diffuse = 0.5
specular = 0.0

[[objects]]
kind = "rectangle"
center = [-0.5, 0, 0]
normal = [0, 0, 1]
size = [1, 4]
material = "dye"

[[objects]]
kind = "rectangle"
center = [0.5, 0, 0]
normal = [0, 0, 1]
size = [1, 4]
material = "grey"
"""


def test_the_photon_budget_is_the_hand_computation_on_one_plane(tmp_path):
    from spectral.analysis.photon_budget import photon_budget

    scene_file = write_text(tmp_path / "dye.toml", one_plane(tmp_path))
    scene = sp.load_scene(scene_file)
    result = sp.render(scene, ("spectral",), progress=False)
    [budget] = photon_budget(result)
    assert budget.material == "dye" and budget.pixels == 12  # the left half of 6 × 4
    e_nm = scene.lights[0].spectrum.values  # W·m⁻²·nm⁻¹ at 400, 450, 500 nm (cos θ = 1)
    band = e_nm * 50.0  # W·m⁻² per 50 nm band
    wl_m = np.array([400e-9, 450e-9, 500e-9])
    photons = band * wl_m / (H_J_S * C_M_S)
    rho = np.array([0.2, 0.3, 0.4])
    reradiated = 0.5 * photons[0]  # Φ of the photons absorbed at 400 nm
    expected = {
        "incident_photons": photons.sum(),
        "absorbed_photons": photons @ (1 - rho),
        "reradiated_photons": reradiated,
        "incident_energy": band.sum(),
        "absorbed_energy": band @ (1 - rho),
        "reradiated_energy": reradiated * H_J_S * C_M_S / 500e-9,
        "stokes_loss": reradiated * H_J_S * C_M_S * (1 / 400e-9 - 1 / 500e-9),
    }
    for key, value in expected.items():
        assert getattr(budget, key) == pytest.approx(value, rel=1e-9), key
    assert budget.incident_energy == pytest.approx(150.0, rel=1e-9)  # the light's irradiance
    assert budget.shares()["reradiated_per_absorbed_photon"] == pytest.approx(
        reradiated / (photons @ (1 - rho)), rel=1e-9
    )


def test_the_photon_budget_is_in_the_exr_headers_and_the_summary(tmp_path):
    import json

    scene_file = write_text(tmp_path / "dye.toml", one_plane(tmp_path))
    done = run_cli("render", scene_file, "--out", "d.exr", "--model", "both",
                   "--bispectral-exr", "b.exr", cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    line = next(ln for ln in done.stdout.splitlines() if ln.startswith("photon budget"))
    assert "dye: 12 pixels" in line
    budgets = {}
    for name in ("d.spectral-model.exr", "d.rgb-model.exr", "b.exr"):
        attributes = sp.read_exr(tmp_path / name).attributes
        budgets[name] = json.loads(attributes["spectralPhotonBudget"])
    assert budgets["d.spectral-model.exr"] == budgets["d.rgb-model.exr"] == budgets["b.exr"]
    [row] = budgets["b.exr"]
    assert row["material"] == "dye" and row["incident_energy"] == pytest.approx(150.0)
    assert row["units"].startswith("photons.s^-1.m^-2 and W.m^-2")
    # a scene without fluorescence states no budget
    plain = write_text(tmp_path / "plain.toml", two_patches().replace(
        'fluorescence = "postit_pink"', "diffuse = 0.25"))  # fmt: skip
    done = run_cli("render", plain, "--out", "p.exr", cwd=tmp_path)
    assert done.returncode == 0 and "photon budget" not in done.stdout
    assert "spectralPhotonBudget" not in sp.read_exr(tmp_path / "p.exr").attributes
