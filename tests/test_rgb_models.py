"""The RGB models of a fluorescent surface (``rgb``, ``rgb-d65``, ``rgb-reduced``).

Without fluorescence the three are one model, bit for bit, in every integrator. On the
``fluorescent`` example under D65 the D65 appearance is the spectral model on the
Post-Its while the diagonal is not; under CIE A and a 405 nm LED the D65 appearance
fails and the reduced matrix (Fichet, Belcour and Barla 2024) does better. The reduced
matrix of a grey diagonal is that grey, and the reduced matrix is exact for lights in the
span of the colour-matching functions.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

import spectral as sp
from spectral.cli.render import _with_light
from spectral.rgbmodel.fluorescence import RGB_MODELS, d65_appearance_rgb, reduced_matrix
from spectral.spectra.bispectral import measured_reradiation
from spectral.spectra.library import resolve
from tests.conftest import run_cli
from tests.test_fluorescence import rich_fluorescent_scene

GRID = sp.WavelengthGrid(300, 780, 10)
ALL = ("spectral", *RGB_MODELS)


def test_the_reduced_matrix_of_a_grey_diagonal_is_that_grey():
    projection = sp.Projection.create(GRID)
    reduced = reduced_matrix(0.37 * np.eye(GRID.count), projection)
    np.testing.assert_allclose(reduced, 0.37 * np.eye(3), rtol=0, atol=1e-12)


def test_the_reduced_matrix_is_exact_for_lights_in_the_span_of_the_cmfs():
    """R (Cᵀ E) = Cᵀ D E for E = C a: what the values-basis form is made to do (the paper's
    coefficient form (CᵀC)⁻¹ Cᵀ D C is not, on values, but has the same eigenvalues)."""
    projection = sp.Projection.create(GRID)
    c = projection.matrix
    d = measured_reradiation("postit_pink", GRID, extrapolate="zero").matrix
    reduced = reduced_matrix(d, projection)
    light = c @ np.array([0.3, 1.0, 0.6])
    np.testing.assert_allclose(reduced @ projection(light), projection(d @ light), rtol=1e-12)
    paper = np.linalg.solve(c.T @ c, c.T @ d @ c)
    assert not np.allclose(paper @ projection(light), projection(d @ light), rtol=1e-3)
    np.testing.assert_allclose(
        np.sort_complex(np.linalg.eigvals(reduced)),
        np.sort_complex(np.linalg.eigvals(paper)),
        rtol=1e-10,
    )
    assert np.abs(reduced - np.diag(np.diagonal(reduced))).max() > 0.01  # D moves colour


def test_the_d65_appearance_of_a_diagonal_is_the_rgb_models_colour():
    projection = sp.Projection.create(GRID)
    d65 = resolve("cie:D65", GRID).values
    reflectance = resolve("colorchecker:15", GRID, extrapolate="zero")
    seen = d65_appearance_rgb(np.diag(reflectance.values), projection, d65)
    np.testing.assert_allclose(seen, projection.reflectance_rgb(reflectance), rtol=1e-6)
    pink = measured_reradiation("postit_pink", GRID, extrapolate="zero").matrix
    full = d65_appearance_rgb(pink, projection, d65)
    diagonal = d65_appearance_rgb(np.diag(np.diagonal(pink)), projection, d65)
    assert full[0] > 1.2 * diagonal[0]  # the pink's fluorescence adds red under D65


@pytest.mark.parametrize("name", ["colorchecker", "glass_spheres", "cornell_box"])
def test_without_fluorescence_every_rgb_model_is_the_rgb_model_bit_for_bit(name):
    """direct (colorchecker), whitted (glass_spheres) and path (cornell_box)."""
    scene = sp.load_scene(name)
    camera = scene.camera.with_resolution(12, 9)
    if scene.settings.integrator == "path":
        camera = camera.with_samples(2)
    result = sp.render(scene, RGB_MODELS, camera=camera, progress=False)
    rgb = result.images["rgb"]
    assert rgb.max() > 0
    for model in RGB_MODELS[1:]:
        assert np.array_equal(result.images[model], rgb), model


def _per_patch_delta_e(light: str) -> dict[str, dict[str, float]]:
    """Median ΔE 2000 of each RGB model against the spectral model per object of the
    ``fluorescent`` example under ``light``."""
    base = sp.load_scene("fluorescent")
    scene = _with_light(base, light, "fluorescent", base.grid)
    result = sp.render(scene, ALL, camera=scene.camera.with_resolution(40, 24), progress=False)
    names = [obj.label for obj in scene.objects]
    out = {}
    for model in RGB_MODELS:
        de = sp.delta_e(result.images["spectral"], result.images[model], result.space)
        out[model] = {n: float(np.median(de[result.object_id == k])) for k, n in enumerate(names)}
    return out


def test_under_d65_the_d65_appearance_is_the_spectral_model_and_the_diagonal_is_not():
    de = _per_patch_delta_e("cie:D65")
    for patch in ("pink Post-It", "yellow Post-It", "brightened paper"):
        assert de["rgb-d65"][patch] < 1e-3  # light ⊙ P(D E65)/P(E65) = P(D E65) exactly
        assert de["rgb"][patch] > 7  # 11.3, 8.7, 7.5
    assert 1 < de["rgb-reduced"]["pink Post-It"] < 5  # 2.7
    for plain in ("red", "green", "blue", "white", "plain paper"):
        assert max(de[m][plain] for m in RGB_MODELS) < 1e-3


@pytest.mark.parametrize("light", ["cie:A", "led:405"])
def test_away_from_d65_the_d65_appearance_fails_and_the_reduced_matrix_does_better(light):
    de = _per_patch_delta_e(light)
    for patch in ("pink Post-It", "yellow Post-It"):
        assert de["rgb-d65"][patch] > 4  # A: 6.9, 4.1; 405 nm: 7.9, 82
        assert de["rgb-reduced"][patch] < 0.7 * de["rgb-d65"][patch]  # A: 2.3, 2.3; 3.3, 43


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_the_direct_fast_path_is_the_reference_for_every_model(monkeypatch, backend):
    monkeypatch.setenv("SPECTRAL_BACKEND", backend)
    scene = rich_fluorescent_scene("physical")
    fast = sp.render(scene, ALL, progress=False)
    reference = sp.render(scene, ALL, "reference", progress=False)
    for model in ALL:
        image = fast.images[model]
        assert image.max() > 0
        np.testing.assert_allclose(reference.images[model], image, rtol=2e-6, atol=1e-7)
    assert not np.allclose(fast.images["rgb-reduced"], fast.images["rgb"], rtol=1e-3)


def test_render_prints_a_delta_e_line_for_every_rgb_model(tmp_path):
    """``render --model spectral,rgb,rgb-d65,rgb-reduced``: one ΔE line per model against
    the spectral model, in the order given, then one table of each model's mean per
    object; the numbers are those of the images it wrote (on the line's scale)."""
    done = run_cli("render", "fluorescent", "--out", "f.exr", "--model", ",".join(ALL),
                   "--resolution", "40x24", cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    heads = [line for line in lines if line.startswith("ΔE 2000 spectral vs ")]
    titles = ("RGB over", "RGB (D65 appearance) over", "RGB (reduced matrix) over")
    assert [h.removeprefix("ΔE 2000 spectral vs ").startswith(t) for h, t in
            zip(heads, titles, strict=True)] == [True] * 3  # fmt: skip
    note = next(x for x in lines if x.startswith("ΔE on the scale"))
    scale = float(re.search(r"× ([0-9.e+-]+)\)", note).group(1))  # 6 digits
    spectral_model = sp.read_exr(tmp_path / "f.spectral-model.exr")
    ids = spectral_model.object_id
    for head, model in zip(heads, RGB_MODELS, strict=True):
        image = sp.read_exr(tmp_path / f"f.{model}-model.exr").rgb
        de = sp.delta_e(spectral_model.rgb * scale, image * scale, sp.colour_space("srgb-linear"))
        mean = float(re.search(r": mean ([0-9.]+) ", head).group(1))
        assert mean == pytest.approx(de[ids >= 0].mean(), abs=2e-3)
    # the D65 appearance is exact under the scene's D65; the diagonal is not
    assert "mean 0.000  p95 0.000  max 0.000" in heads[1]
    table = lines.index(heads[-1]) + 1
    assert lines[table].split() == ["object", "pixels", "rgb", "mean", "rgb-d65", "mean",
                                    "rgb-reduced", "mean"]  # fmt: skip
    pink = next(x for x in lines[table:] if x.strip().startswith("pink Post-It")).split()
    assert float(pink[-3]) > 10 and float(pink[-2]) == 0.0 and 1 < float(pink[-1]) < 5


def test_render_with_the_spectral_and_one_other_model_prints_that_pair(tmp_path):
    done = run_cli("render", "fluorescent", "--out", "f.exr", "--model", "spectral,rgb-reduced",
                   "--resolution", "20x12", cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    heads = [x for x in done.stdout.splitlines() if x.startswith("ΔE 2000 spectral vs ")]
    assert len(heads) == 1 and heads[0].startswith("ΔE 2000 spectral vs RGB (reduced matrix)")
