"""Fluorescence: the bispectral matrices (data, reading, resampling, the photon budget),
the scene key, and the direct integrator's fluorescent Phong products.

Reference values: the shipped matrices' luminance and chromaticity under CIE D65 (the data
README's recipe: CIE 1931 2°, D65 tabulated at 300–780 nm every 10 nm, Y = 100·Σȳ·S/Σȳ·E
over 380–780 nm); photon conservation of a synthetic fluorophore by hand.
"""

from __future__ import annotations

import doctest

import numpy as np
import pytest

import spectral as sp
from spectral.errors import SpectralError
from spectral.spectra import bispectral
from spectral.spectra.bispectral import (
    Reradiation,
    check_budget,
    measured_reradiation,
    read_matrix_csv,
    reradiation_from_spectra,
)

NATIVE = sp.WavelengthGrid(300, 780, 10)  # the shipped matrices' excitation grid


def test_the_module_examples_run():
    result = doctest.testmod(bispectral, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 8 and result.failed == 0


# --- the shipped data ----------------------------------------------------------------------


@pytest.mark.parametrize("name", ["postit_pink", "postit_yellow"])
def test_the_shipped_matrices_keep_their_source_and_every_entry(name):
    path = bispectral.shipped_matrices()[name]
    first = path.read_text(encoding="utf-8").splitlines()[0]
    assert first.startswith("# Source: github.com/afichet/spectral-exr app/fluo-exr/fluo_data.h")
    assert "BSD-3-Clause" in first and "Labsphere" in first
    m = read_matrix_csv(path)
    assert m.values.shape == (41, 49) and m.step_nm == 10.0
    assert m.excitation_nm[[0, -1]].tolist() == [300.0, 780.0]
    assert m.emission_nm[[0, -1]].tolist() == [380.0, 780.0]
    assert m.comment == first.lstrip("# ").strip()
    # the fluorescence peaks at emission > excitation (the Stokes shift)
    k, j = np.unravel_index(np.argmax(np.where(m.emission_nm[:, None] > m.excitation_nm,
                                               m.values, 0)), m.values.shape)  # fmt: skip
    peak = {"postit_pink": (560, 610, 0.0473), "postit_yellow": (470, 520, 0.0378)}[name]
    assert (m.excitation_nm[j], m.emission_nm[k]) == peak[:2]
    assert m.values[k, j] == pytest.approx(peak[2], abs=5e-5)


def recipe(values_of_s, e_native):
    """Y and xy of S over 380–780 nm against E, as the data README computes them: colour-
    science's CIE 1931 2° at 380–780 nm every 10 nm, no interpolation."""
    import colour

    cmf = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    bars = np.array([cmf[w] for w in range(380, 781, 10)])  # (41, 3)
    inside = NATIVE.wavelengths >= 380
    s, e = values_of_s[inside], e_native[inside]
    xyz = bars.T @ s
    return 100 * xyz[1] / (bars[:, 1] @ e), xyz[:2] / xyz.sum()


def tabulated_d65():
    import colour

    d65 = colour.SDS_ILLUMINANTS["D65"]
    return np.array([d65[w] for w in range(300, 781, 10)])


REFERENCE = {  # the data README's table: Y full (negatives → 0), Y diagonal, Y as stored; xy
    "postit_pink": (56.40, 40.03, 55.78, (0.4053, 0.2770), (0.3467, 0.2512)),
    "postit_yellow": (95.47, 78.19, 94.92, (0.4006, 0.4976), (0.4236, 0.4744)),
}


@pytest.mark.parametrize("name", list(REFERENCE))
def test_the_luminance_under_d65_is_the_published_one(name):
    full, diagonal, stored, xy_stored, xy_diagonal = REFERENCE[name]
    e = tabulated_d65()

    def matrix(**keep):
        return measured_reradiation(name, NATIVE, extrapolate="zero", **keep)

    clamped = matrix(keep_negative=False, keep_anti_stokes=True)
    raw = matrix(keep_noise=True)
    y, _ = recipe(clamped.apply(e), e)
    assert round(y, 2) == full
    y, xy = recipe(raw.apply(e), e)
    assert round(y, 2) == stored and tuple(np.round(xy, 4)) == xy_stored
    y, xy = recipe(raw.diagonal * e, e)
    assert round(y, 2) == diagonal and tuple(np.round(xy, 4)) == xy_diagonal
    # the default (the Stokes rule and no negatives) lies between the diagonal and the full
    y_default, _ = recipe(matrix().apply(e), e)
    assert diagonal + 15 < y_default < full


@pytest.mark.parametrize("name", ["postit_pink", "postit_yellow"])
def test_the_d65_luminance_does_not_depend_on_the_grid(name):
    """Y under D65 on a 10, 5 and 2 nm grid (each with its own D65 and CMFs): the shares of
    each 10 nm entry keep the fluorescence's part of Y to 0.1 (without them a 5 nm grid
    would double it) and Y itself to 0.15 (the diagonal's own sampling moves it 0.13)."""
    luminance, fluorescent = [], []
    for step in (10, 5, 2):
        grid = sp.WavelengthGrid(300, 780, step)
        r = measured_reradiation(name, grid, extrapolate="zero")
        e = sp.resolve("cie:D65", grid).values
        ybar = sp.cmfs(grid)[:, 1]
        y = 100 * ybar @ r.apply(e) / (ybar @ e)
        luminance.append(y)
        fluorescent.append(y - 100 * ybar @ (r.diagonal * e) / (ybar @ e))
    assert fluorescent[0] > 15
    assert np.ptp(fluorescent) < 0.1 and np.ptp(luminance) < 0.15


def test_on_its_own_grid_the_matrix_is_the_file():
    m = read_matrix_csv(bispectral.matrix_file("postit_pink"))
    values, _ = bispectral.clean_entries(m)
    r = measured_reradiation("postit_pink", NATIVE, extrapolate="zero")
    np.testing.assert_array_equal(r.matrix[8:], values)  # emission 380–780 nm: rows 8…
    assert not r.matrix[:8].any()  # nothing is emitted or reflected below 380 nm


def test_the_stokes_rule_holds_by_construction_and_noise_is_counted():
    grid = sp.WavelengthGrid(380, 780, 5)
    pink = measured_reradiation("postit_pink", grid)
    assert not np.triu(pink.matrix, k=1).any()  # no λo < λi entry
    assert pink.matrix.min() >= 0
    assert "dropped 820 anti-Stokes entries" in pink.dropped
    assert "259 negative entries" in pink.dropped
    yellow = measured_reradiation("postit_yellow", grid)
    assert "820 anti-Stokes entries" in yellow.dropped and "349 negative" in yellow.dropped
    noisy = measured_reradiation("postit_pink", grid, keep_noise=True)
    assert np.triu(noisy.matrix, k=1).any() and noisy.matrix.min() < 0 and noisy.dropped == ""


@pytest.mark.parametrize("step", [10, 5, 2])
def test_the_shipped_matrices_keep_the_photon_budget(step):
    grid = sp.WavelengthGrid(300, 780, step)
    for name in ("postit_pink", "postit_yellow"):
        r = measured_reradiation(name, grid, extrapolate="hold")
        photons, energy = r.photon_yield(), r.energy_yield()
        assert photons.max() < 1 and photons.min() >= 0
        below = np.tril(r.matrix, k=-1).any(axis=0)  # bands that fluoresce
        assert below.sum() > 40
        assert np.all(energy[below] < photons[below])  # the Stokes loss


# --- matrices from spectra: photons are conserved -------------------------------------------

FLUO_GRID = sp.WavelengthGrid(300, 700, 5)


def fluorophore(phi: float, reflectance: float = 0.0) -> Reradiation:
    wl = FLUO_GRID.wavelengths
    a = sp.Spectrum(FLUO_GRID, 0.9 * np.exp(-(((wl - 360) / 25) ** 2)), "reflectance")
    e = sp.Spectrum(FLUO_GRID, np.exp(-(((wl - 450) / 30) ** 2)))
    r = sp.Spectrum.constant(reflectance, FLUO_GRID)
    return reradiation_from_spectra(a, e, phi, r.scaled(1.0, "reflectance"), "synthetic")


def test_a_fluorophore_re_emits_every_photon_it_absorbs():
    wl = FLUO_GRID.wavelengths
    r = fluorophore(1.0)
    a = 0.9 * np.exp(-(((wl - 360) / 25) ** 2))
    e = np.exp(-(((wl - 450) / 30) ** 2))
    beyond = np.array([e[wl > w].sum() > 0 for w in wl])
    np.testing.assert_allclose(r.photon_yield(), np.where(beyond, a, 0.0), rtol=0, atol=1e-12)
    # under a light: photons out (∝ S·λ) = photons absorbed (∝ a·E·λ)
    light = sp.resolve("cie:D65", FLUO_GRID).values
    out = r.apply(light) @ wl
    absorbed = (np.where(beyond, a, 0.0) * light) @ wl
    assert out == pytest.approx(absorbed, rel=1e-12)
    # energy out / energy in: the photon-weighted mean of λi/λo
    for i in (4, 12, 20):  # 320, 360, 400 nm
        longer = wl > wl[i]
        mean_ratio = (e[longer] * wl[i] / wl[longer]).sum() / e[longer].sum()
        assert r.energy_yield()[i] / r.photon_yield()[i] == pytest.approx(mean_ratio, rel=1e-12)
    assert np.all(np.triu(r.matrix) == 0)  # nothing reflected, nothing anti-Stokes
    half = fluorophore(0.5)
    np.testing.assert_allclose(half.photon_yield(), r.photon_yield() / 2, rtol=1e-12, atol=0)
    np.testing.assert_allclose(half.energy_yield(), r.energy_yield() / 2, rtol=1e-12, atol=0)


def test_a_fluorophore_refuses_to_make_light():
    with pytest.raises(SpectralError, match=r"synthetic: quantum_yield 1\.2 is outside \[0, 1\]"):
        fluorophore(1.2)
    with pytest.raises(
        SpectralError,
        match=r"synthetic: excitation band 350 nm returns 1\.067 photons per incident",
    ):
        fluorophore(1.0, reflectance=0.3)  # 0.3 reflected + 0.77 reradiated at 350 nm
    zero = sp.Spectrum(FLUO_GRID, np.zeros(FLUO_GRID.count))
    a = sp.Spectrum.constant(0.5, FLUO_GRID).scaled(1.0, "reflectance")
    with pytest.raises(SpectralError, match="x: emission is zero everywhere on the grid"):
        reradiation_from_spectra(a, zero, 0.5, a, "x")


def test_the_budget_check_names_the_band():
    wl = np.array([400.0, 410.0, 420.0])
    d = np.diag([0.5, 0.5, 0.5])
    d[2, 1] = 0.52  # band 410 nm: 0.5 + 0.52·420/410 photons
    with pytest.raises(SpectralError, match=r"m\.csv: excitation band 410 nm returns 1\.033"):
        check_budget(d, wl, wl, "m.csv", 0.01)
    d[2, 1] = 0.495  # photons 0.5 + 0.507 = 1.007 (within the tolerance) but energy 0.995
    check_budget(d, wl, wl, "m.csv", 0.01)
    anti = np.diag([0.5, 0.5, 0.5])
    anti[0, 1] = 0.52  # anti-Stokes: more energy than photons, 1.02 of the energy
    with pytest.raises(
        SpectralError, match=r"band 410 nm fluoresces but returns 1\.02 of its energy"
    ):
        check_budget(anti, wl, wl, "m.csv", 0.01)


# --- bad CSVs: located errors ----------------------------------------------------------------


def write_matrix(path, rows, header="excitation_nm,emission_nm,value"):
    path.write_text("# test matrix\n" + header + "\n" + "".join(f"{r}\n" for r in rows))
    return path


def diagonal_rows(reflectance=0.5, wavelengths=(400, 410, 420)):
    return [f"{x},{o},{reflectance if x == o else 0.0}" for x in wavelengths for o in wavelengths]


@pytest.mark.parametrize(
    ("rows", "header", "message"),
    [
        (diagonal_rows(), "excitation_nm,emission,value", r"m\.csv:2: expected the header"),
        (diagonal_rows()[:-1], None, r"m\.csv: the pair excitation 420 nm, emission 420 nm is "
                                     "missing"),
        ([*diagonal_rows(), "410,400,0.0"], None,
         r"m\.csv:12: the pair excitation 410 nm, emission 400 nm is given twice \(first on "
         r"line 6\)"),
        ([*diagonal_rows()[:4], "410,410,nan", *diagonal_rows()[5:]], None,
         r"m\.csv:7: column 'value': NaN or infinite value"),
        (diagonal_rows(wavelengths=(400, 410, 430)), None, r"excitation wavelengths must be "
                                                           "evenly spaced"),
        (diagonal_rows(1.2), None, r"m\.csv: excitation band 400 nm returns 1\.2 photons"),
    ],
)  # fmt: skip
def test_bad_matrix_files_are_located_errors(tmp_path, rows, header, message):
    path = write_matrix(tmp_path / "m.csv", rows, header or "excitation_nm,emission_nm,value")
    with pytest.raises(SpectralError, match=message):
        measured_reradiation(str(path), sp.WavelengthGrid(400, 420, 10))


def test_an_unknown_matrix_name_suggests_the_shipped_ones():
    with pytest.raises(SpectralError, match=r"'postit_pnk' \(did you mean 'postit_pink'"):
        measured_reradiation("postit_pnk", NATIVE)


def test_a_grid_beyond_the_diagonal_follows_the_extrapolation_rule():
    with pytest.raises(SpectralError, match=r"postit_pink\.csv diagonal \(reflectance\)'?: data "
                                            r"covers 380–780 nm"):  # fmt: skip
        measured_reradiation("postit_pink", NATIVE)
    held = measured_reradiation("postit_pink", NATIVE, extrapolate="hold")
    assert held.diagonal[0] == held.diagonal[8] > 0  # 300 nm holds the 380 nm reflectance
    with pytest.raises(SpectralError, match="holds none of the matrix's excitation bands"):
        measured_reradiation("postit_pink", sp.WavelengthGrid(800, 900, 10), extrapolate="zero")


# --- the scene key and the direct integrator ------------------------------------------------

PLANE_CAMERA = {"kind": "orthographic", "position": [0, 0, 5], "look_at": [0, 0, 0],
                "width": 2.0, "resolution": [4, 3]}  # fmt: skip


def plane_scene(material, light="cie:D65", grid="380:780:5", shading="classic", **settings):
    amount = {"irradiance": 2.0} if shading == "physical" else {}
    return sp.scene_from_dict(
        {
            "settings": {"grid": grid, "shading": shading, **settings},
            "lights": [{"kind": "directional", "spectrum": light, "direction": [0, 0, 1],
                        **amount}],
            "materials": [{"name": "patch", "specular": 0.0, **material}],
            "camera": PLANE_CAMERA,
            "objects": [{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1],
                         "material": "patch"}],
        }
    )  # fmt: skip


def test_a_lit_plane_returns_its_matrix_applied_to_the_light():
    """Physical flavour, head-on: radiance = D @ E / π (Lambert), per band, by hand."""
    scene = plane_scene({"fluorescence": "postit_yellow"}, shading="physical")
    material = scene.materials[0]
    result = sp.render(scene, ("spectral",), keep_spectra=True, progress=False)
    irradiance = scene.lights[0].spectrum.values
    expected = material.fluorescence.apply(irradiance) / np.pi
    np.testing.assert_allclose(result.spectra[1, 2], expected, rtol=1e-6)  # float32 film
    assert material.diffuse.values.tolist() == material.fluorescence.diagonal.tolist()


def test_a_diagonal_matrix_renders_as_the_plain_reflectance(tmp_path):
    wl = np.arange(380, 781, 10)
    reflectance = 0.2 + 0.6 * np.exp(-(((wl - 600) / 60) ** 2))
    rows = [f"{x},{o},{reflectance[i] if x == o else 0.0}" for i, x in enumerate(wl) for o in wl]
    write_matrix(tmp_path / "diagonal.csv", rows)
    samples = "".join(f"{w},{r}\n" for w, r in zip(wl, reflectance, strict=True))
    (tmp_path / "plain.csv").write_text("wavelength_nm,reflectance\n" + samples)
    for grid in ("380:780:10", "380:780:5"):
        images = []
        for material in ({"fluorescence": str(tmp_path / "diagonal.csv")},
                         {"diffuse": str(tmp_path / "plain.csv")}):  # fmt: skip
            scene = plane_scene(material, "cie:A", grid)
            images.append(sp.render(scene, keep_spectra=True, progress=False))
        fluorescent, plain = images
        for model in ("spectral", "rgb"):
            np.testing.assert_array_equal(fluorescent.images[model], plain.images[model])
        np.testing.assert_array_equal(fluorescent.spectra, plain.spectra)


def rich_fluorescent_scene(shading="classic"):
    """Every kind of fluorescent body beside plain ones, under a point, a directional and
    an ambient light, with shadows and specular highlights."""
    light_amount = {"irradiance": 1.0} if shading == "physical" else {}
    point_amount = {"power": 20.0} if shading == "physical" else {}
    ambient_amount = {"radiance": 0.05} if shading == "physical" else {"intensity": 0.2}
    specular = 0.04 if shading == "physical" else 0.3  # physical: 0.95 + 0.04 <= 1
    return sp.scene_from_dict(
        {
            "settings": {"grid": "300:780:10", "shading": shading, "shadows": True,
                         "extrapolate": "hold"},
            "lights": [
                {"kind": "directional", "spectrum": "cie:D65", "direction": [0.3, 0.5, 1],
                 **light_amount},
                {"kind": "point", "spectrum": "led:405", "position": [1, 2, 3], **point_amount},
                {"kind": "ambient", "spectrum": "cie:A", **ambient_amount},
            ],
            "materials": [
                {"name": "floor", "diffuse": "constant:0.5", "specular": 0.0},
                {"name": "pink", "fluorescence": "postit_pink", "specular": specular},
                {"name": "yellow", "fluorescence": "postit_yellow", "keep_noise": True,
                 "specular": specular, "ambient": 0.1},
                {"name": "brightener", "diffuse": 0.7, "specular": 0.05,
                 "fluorescence": {"excitation": "0.25*led:350:30", "emission": "led:440:40",
                                  "quantum_yield": 0.8}},
            ],
            "camera": {"position": [0, 1.5, 5], "look_at": [0, 0.3, 0], "resolution": [24, 16]},
            "objects": [
                {"kind": "plane", "point": [0, -1, 0], "normal": [0, 1, 0], "material": "floor"},
                {"kind": "sphere", "center": [-1.3, 0, 0], "radius": 0.6, "material": "pink"},
                {"kind": "sphere", "center": [0, 0, 0], "radius": 0.6, "material": "yellow"},
                {"kind": "sphere", "center": [1.3, 0, 0], "radius": 0.6, "material": "brightener"},
            ],
        }
    )  # fmt: skip


@pytest.mark.parametrize("shading", ["classic", "physical"])
def test_the_fast_path_is_the_per_band_reference_on_a_fluorescent_scene(shading):
    from spectral.renderer.tables import direct_lights

    scene = rich_fluorescent_scene(shading)
    rng = np.random.default_rng(11)
    n = 3000
    points = sp.SurfacePoints(
        rng.uniform(-1, 1, (n, 3)), sp_units(rng.normal(size=(n, 3))), rng.integers(0, 4, n)
    )
    fast = sp.shade(points, scene, "spectral", "fast")
    reference = sp.shade(points, scene, "spectral", "reference")
    assert np.abs(fast).max() > 0
    np.testing.assert_allclose(fast, reference, rtol=1e-10, atol=1e-13 * np.abs(fast).max())
    # the per-band spectra are the matrices applied to the light each point receives
    factors = sp.geometric_factors(points, scene)
    lights = direct_lights(scene)
    la = sum(li.spectrum.values for li in scene.lights if li.kind == "ambient")
    expected = np.empty((n, scene.grid.count))
    for p in range(n):
        m = scene.materials[points.material[p]]
        body = m.fluorescence.matrix if m.fluorescence is not None else np.diag(m.diffuse.values)
        received = sum(factors.diffuse[i, p] * li.spectrum.values for i, li in enumerate(lights))
        ambient = (
            body + np.diag(m.specular.values)
            if m.ambient_default and shading == "physical"
            else body
            if m.ambient_default
            else np.diag(m.ambient.values)
        )
        expected[p] = body @ received + ambient @ la + m.specular.values * sum(
            factors.specular[i, p] * li.spectrum.values for i, li in enumerate(lights)
        )  # fmt: skip
    np.testing.assert_allclose(sp.shade_spectra(points, scene), expected, rtol=1e-10, atol=1e-12)


def sp_units(v):
    return v / np.linalg.norm(v, axis=1, keepdims=True)


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_a_fluorescent_render_fast_reference_and_backends_agree(monkeypatch, backend):
    monkeypatch.setenv("SPECTRAL_BACKEND", backend)
    scene = rich_fluorescent_scene("physical")
    fast = sp.render(scene, keep_spectra=True, progress=False)
    reference = sp.render(scene, ("spectral",), "reference", progress=False)
    image = fast.images["spectral"]
    assert (fast.object_id >= 1).sum() > 60 and image.max() > 0
    np.testing.assert_allclose(reference.images["spectral"], image, rtol=2e-6, atol=1e-7)
    projected = scene.projection()(fast.spectra.astype(np.float64))
    np.testing.assert_allclose(image, projected, rtol=2e-6, atol=1e-7)


def test_a_line_below_the_emission_band_is_reradiated_red_in_the_spectral_model_only():
    scene = plane_scene({"fluorescence": "postit_pink"}, "mono:450")
    plain = plane_scene({"diffuse": "constant:0.5"}, "mono:450")
    result = sp.render(scene, keep_spectra=True, progress=False)
    wl = scene.grid.wavelengths
    spectrum = result.spectra[1, 2].astype(np.float64)
    assert not spectrum[wl < 450].any()  # nothing at shorter wavelengths
    assert wl[np.argmax(np.where(wl > 450, spectrum, 0))] == 610  # the pink's emission peak
    reflected = np.where(wl == 450, spectrum, 0.0)
    emitted = spectrum - reflected
    assert emitted.sum() > 0.1 * reflected.sum()
    xyz = scene.projection("xyz")(emitted)
    assert xyz[0] / xyz.sum() > 0.6  # red light, moved from 450 nm
    # the RGB model multiplies the line's colour by the diagonal's: no light moves, so its
    # image is the blue line's colour times the reflectance at 450 nm (the plain material
    # at the same reflectance gives the same colour, scaled)
    rgb = result.images["rgb"][1, 2].astype(np.float64)
    plain_rgb = sp.render(plain, progress=False).images["rgb"][1, 2].astype(np.float64)
    material = scene.materials[0]
    ratio = scene.projection().reflectance_rgb(material.diffuse) / 0.5
    np.testing.assert_allclose(rgb, plain_rgb * ratio, rtol=1e-5)
    spectral = result.images["spectral"][1, 2]
    np.testing.assert_allclose(scene.projection()(spectrum), spectral, rtol=1e-5)
    # most of the spectral model's red is the reradiated light, which the RGB model lacks
    assert scene.projection()(emitted)[0] > 0.5 * spectral[0] > 0


def test_a_fluorophore_from_spectra_keeps_the_diffuse_key_as_its_diagonal():
    fluorophore = {"excitation": "0.5*led:360:30", "emission": "led:450:40", "quantum_yield": 0.9}
    scene = plane_scene({"diffuse": 0.5, "fluorescence": fluorophore}, grid="300:780:5")
    material = scene.materials[0]
    np.testing.assert_array_equal(material.fluorescence.diagonal, np.full(97, 0.5))
    # at the excitation's peak, 360 nm: 0.5 reflected + 0.9 · 0.5 reradiated per photon
    assert material.fluorescence.photon_yield()[12] == pytest.approx(0.5 + 0.45, rel=1e-12)
    assert material.diffuse.values.tolist() == [0.5] * 97


def test_the_tables_hold_each_fluorescent_matrix_once_by_index():
    from spectral.renderer.tables import channel_tables, join_tables, take_channels

    scene = rich_fluorescent_scene()
    projection = scene.projection()
    spectral = channel_tables(scene, "spectral")
    rgb = channel_tables(scene, "rgb", projection)
    n = scene.grid.count
    assert spectral.fluorescent.tolist() == [-1, 0, 1, 2] == rgb.fluorescent.tolist()
    assert spectral.reradiation.shape == (3, n, n) and rgb.reradiation.shape == (3, 3, 3)
    np.testing.assert_array_equal(spectral.reradiation[0], scene.materials[1].fluorescence.matrix)
    # the RGB model's matrix is the diagonal's colour: the diffuse colour it shades with
    np.testing.assert_array_equal(rgb.reradiation[1], np.diag(rgb.diffuse[2]))
    np.testing.assert_allclose(
        rgb.diffuse[1], projection.reflectance_rgb(scene.materials[1].diffuse), rtol=1e-12
    )
    both = join_tables([spectral, rgb])
    assert both.reradiation.shape == (3, n + 3, n + 3)
    back = take_channels(both, slice(n, n + 3))
    np.testing.assert_array_equal(back.reradiation, rgb.reradiation)
    np.testing.assert_array_equal(take_channels(both, slice(0, n)).reradiation,
                                  spectral.reradiation)  # fmt: skip
    assert not both.reradiation[:, :n, n:].any()  # the groups' channels do not mix
    # the diffuse products are the matrix applied to each light; an explicit ambient is
    # a plain reflectance (yellow's 0.1), the default one the body's matrix
    e = np.array([li.spectrum.values for li in scene.lights if li.kind != "ambient"])
    la = scene.lights[2].spectrum.values
    np.testing.assert_allclose(spectral.phong.diffuse[1], e @ spectral.reradiation[0].T)
    np.testing.assert_allclose(spectral.phong.ambient[1], spectral.reradiation[0] @ la)
    np.testing.assert_allclose(spectral.phong.ambient[2], 0.1 * la)


# --- bad scene input: located errors, exit 2, nothing written -------------------------------

BAD_MATERIALS = {
    "diffuse with a measured matrix": (
        {"fluorescence": "postit_pink", "diffuse": 0.5},
        "key 'diffuse': a measured fluorescence matrix holds the diffuse reflectance",
    ),
    "unknown matrix": (
        {"fluorescence": "postit_yelow"},
        "key 'fluorescence': unknown fluorescence matrix 'postit_yelow' (did you mean "
        "'postit_yellow'",
    ),
    "keep_noise without a matrix": ({"keep_noise": True}, "key 'keep_noise': is a setting of"),
    "missing quantum yield": (
        {"fluorescence": {"excitation": 0.5, "emission": "led:450"}},
        "key 'fluorescence': key 'quantum_yield': is required (a number in [0, 1])",
    ),
    "yield above 1": (
        {"fluorescence": {"excitation": 0.5, "emission": "led:450", "quantum_yield": 1.5}},
        "key 'fluorescence': key 'quantum_yield': expected a number <= 1, found 1.5",
    ),
    "emission zero everywhere": (
        {"diffuse": 0.3,
         "fluorescence": {"excitation": 0.5, "emission": "0*led:450", "quantum_yield": 0.5}},
        "key 'fluorescence': emission is zero everywhere on the grid",
    ),
    "excitation above 1": (
        {"fluorescence": {"excitation": "2*led:420", "emission": "led:450", "quantum_yield": 1}},
        "key 'fluorescence': excitation 2 at 420 nm is outside [0, 1]",
    ),
    "unknown fluorophore key": (
        {"fluorescence": {"excitation": 0.5, "emision": "led:450", "quantum_yield": 1}},
        "unknown key 'emision' (did you mean 'emission'",
    ),
    "a budget above 1": (
        {"diffuse": 0.8, "fluorescence": {"excitation": 0.5, "emission": "led:500",
                                          "quantum_yield": 1}},
        "key 'fluorescence': excitation band 380 nm returns 1.3 photons per incident photon",
    ),
    "a metal": (
        {"fluorescence": "postit_pink", "specular": "metal"},
        "key 'specular': a metal has no diffuse body to fluoresce",
    ),
    "a checker": (
        {"fluorescence": "postit_pink", "diffuse": {"checker": ["constant:0.1", "constant:0.9"]}},
        "key 'diffuse': a fluorescent material has one diffuse reflectance, not a checker",
    ),
}  # fmt: skip


def toml_value(value) -> str:
    """``value`` as a TOML inline value (tables inline, strings as JSON writes them)."""
    import json

    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {toml_value(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    return json.dumps(value)


def write_scene(folder, material, settings=None):
    data = {
        "settings": {"grid": "380:780:10", **(settings or {})},
        "lights": [{"kind": "directional", "spectrum": "cie:D65", "direction": [0, 0, 1]}],
        "materials": [{"name": "patch", "specular": 0.0, **material}],
        "camera": PLANE_CAMERA,
        "objects": [{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1],
                     "material": "patch"}],
    }  # fmt: skip
    path = folder / "s.toml"
    path.write_text("".join(f"{key} = {toml_value(v)}\n" for key, v in data.items()))
    return path


@pytest.mark.parametrize("case", list(BAD_MATERIALS))
def test_bad_fluorescence_is_a_located_error_and_writes_nothing(tmp_path, case):
    from conftest import run_cli

    material, message = BAD_MATERIALS[case]
    path = write_scene(tmp_path, material)
    done = run_cli("render", path.name, "--out", "x.exr", cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert done.stderr.startswith("spectral: error: s.toml: [[materials]] #1 ('patch'): ")
    assert message in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


@pytest.mark.parametrize(
    ("settings", "specular", "message"),
    [
        ({"grid": "300:780:10"}, 0.0,  # the diagonal (the reflectance) starts at 380 nm
         "key 'fluorescence': spectrum '" ),
        ({"shading": "physical"}, 0.06,
         "fluorescence (its energy yield) + specular = 1.01 at 750 nm"),
    ],
)  # fmt: skip
def test_a_grid_or_a_flavour_that_cannot_hold_the_matrix_is_refused(
    tmp_path, settings, specular, message
):
    from conftest import run_cli

    path = write_scene(tmp_path, {"fluorescence": "postit_pink", "specular": specular}, settings)
    done = run_cli("render", path.name, "--out", "x.exr", cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert "s.toml: [[materials]] #1 ('patch'): " + message in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


def test_the_render_command_renders_a_post_it_with_both_models(tmp_path):
    from conftest import run_cli

    path = write_scene(tmp_path, {"fluorescence": "postit_pink", "specular": 0.1})
    done = run_cli("render", path.name, "--model", "both", "--out", "p.exr",
                   "--spectral-exr", "ps.exr", cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "key 'fluorescence': postit_pink: dropped 820 anti-Stokes entries" in done.stderr
    image = sp.read_exr(tmp_path / "ps.exr")
    assert image.wavelengths_nm.tolist() == list(range(380, 781, 10))
    spectral = sp.read_exr(tmp_path / "p.spectral-model.exr").rgb
    rgb = sp.read_exr(tmp_path / "p.rgb-model.exr").rgb
    de = sp.delta_e(spectral, rgb)
    assert de.min() > 5  # under D65 the RGB model misses the reradiated light everywhere
