"""Thin films whose thickness varies over the surface: ``thickness_nm = {gradient = [D₀,
D₁], from = P₀, to = P₁}`` read and refused as located errors, the thickness at a point
(ends, between, clamped beyond), a gradient whose ends agree rendered as the constant
film bit for bit, and a sphere's pixels reflecting Airy's R at their own thickness in the
whitted and path integrators (numpy and compiled)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import run_cli

import spectral as sp
from spectral.errors import SpectralError
from spectral.optics import parse_ior
from spectral.optics.thin_film import thin_film_reflectance
from spectral.renderer.tables import channel_tables, film_thickness

BUBBLE = {"gradient": [150, 900], "from": [0, 2, 0], "to": [0, 0, 0]}


def film_scene(thickness, kind: str = "thin_film", integrator: str = "whitted", radius=0.9):
    """A filmed sphere of ``radius`` at the origin (a ``thin_film``, or gold or glass
    coated; ``kind = "mirror"``: a mirror, without a film), seen head-on by an
    orthographic camera against a uniform background of radiance 1 per nm (also the path
    integrator's environment)."""
    material = {"name": "f", "kind": kind, "film": {"thickness_nm": thickness, "ior": 1.45}}
    if kind == "conductor":
        material["ior"] = "Au"
    elif kind == "dielectric":
        material["ior"] = 1.52
    elif kind == "mirror":
        del material["film"]
    return sp.scene_from_dict(
        {
            "lights": [{"kind": "ambient", "spectrum": "constant:1"}],
            "settings": {"shading": "physical", "integrator": integrator, "max_depth": 6,
                         "background": "constant:1", "grid": "400:700:10"},
            "camera": {"kind": "orthographic", "position": [0, 0, 5], "look_at": [0, 0, 0],
                       "width": 2.0, "resolution": [24, 12], "samples": 1},
            "materials": [material],
            "objects": [{"kind": "sphere", "center": [0, 0, 0], "radius": radius,
                         "material": "f"}],
        },
        "gradient.toml",
    )  # fmt: skip


def test_the_thickness_is_start_at_from_stop_at_to_linear_between_and_clamped_beyond():
    scene = film_scene(BUBBLE)
    film = scene.materials[0].film
    p = np.array(
        [[0, 2, 0], [0, 0, 0], [0, 1, 0], [0, 1.5, 0], [3, 1, -7],  # ends, between, off-axis
         [0, 2.5, 0], [0, 40, 1], [0, -0.5, 0], [2, -9, 0]],  # beyond either end
        dtype=float,
    )  # fmt: skip
    want = [150, 900, 525, 337.5, 525, 150, 150, 900, 900]
    np.testing.assert_allclose(film.thickness_at(p), want, rtol=1e-15)
    # the integrators' form, from the material tables, per hit
    tables = channel_tables(scene, "spectral")
    got = film_thickness(tables, np.zeros(len(p), dtype=np.intp), p)
    np.testing.assert_allclose(got, want, rtol=1e-15)
    assert film.thickness_at(p[0]) == 150.0  # exact at the start
    # a constant film is its thickness everywhere, exactly
    flat = channel_tables(film_scene(350), "spectral")
    assert np.all(film_thickness(flat, np.zeros(len(p), dtype=np.intp), p) == 350.0)


def test_a_gradient_along_any_direction_and_falling_thickness():
    scene = film_scene({"gradient": [800, 200], "from": [-1, -1, 0], "to": [1, 1, 0]})
    film = scene.materials[0].film
    p = np.array([[-1, -1, 0], [1, 1, 0], [0, 0, 5], [1, -1, 0], [0.5, 0.5, 0], [9, 9, 9]])
    np.testing.assert_allclose(film.thickness_at(p.astype(float)),
                               [800, 200, 500, 500, 350, 200], rtol=1e-14)  # fmt: skip


@pytest.mark.parametrize("kind", ["thin_film", "conductor", "dielectric"])
@pytest.mark.parametrize("integrator", ["whitted", "path"])
@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_a_gradient_whose_ends_agree_renders_as_the_constant_film(
    kind, integrator, backend, monkeypatch
):
    """start == stop: every hit's thickness is the constant's exactly, so the images are
    the same bit for bit (also the path kernel's)."""
    monkeypatch.setenv("SPECTRAL_BACKEND", backend)
    flat = film_scene(320, kind, integrator)
    same = film_scene({"gradient": [320, 320], "from": [0, 1, 0], "to": [0.3, -1, 0.2]},
                      kind, integrator)  # fmt: skip
    a = sp.render(flat, ("spectral", "rgb"), keep_spectra=True, progress=False)
    b = sp.render(same, ("spectral", "rgb"), keep_spectra=True, progress=False)
    np.testing.assert_array_equal(a.spectra, b.spectra)
    for model in ("spectral", "rgb"):
        np.testing.assert_array_equal(a.images[model], b.images[model])


def sphere_row(scene, row: int):
    """The middle row's pixels on the sphere: their columns, hit points (n, 3) and cos θ
    at the hit, from the camera's pixel-centre rays meeting the sphere at the origin."""
    camera = scene.camera
    origin, direction = camera.rays(row, row + 1)
    radius = scene.objects[0].radius
    # orthographic rays along −z: the hit lies at z = √(r² − x² − y²)
    xy2 = origin[:, 0] ** 2 + origin[:, 1] ** 2
    on = np.flatnonzero(xy2 < (0.98 * radius) ** 2)  # off the rim, where Airy's sum is stiff
    z = np.sqrt(radius**2 - xy2[on])
    hit = np.column_stack([origin[on, 0], origin[on, 1], z])
    cos_i = np.abs(np.einsum("ij,ij->i", direction[on], hit / radius))
    return on, hit, cos_i


@pytest.mark.parametrize(
    ("integrator", "backend"), [("whitted", "numpy"), ("path", "numpy"), ("path", "compiled")]
)
def test_a_graded_gold_sphere_reflects_airys_r_at_each_pixels_own_thickness(
    integrator, backend, monkeypatch
):
    """A gold sphere coated with a film graded left to right (50 to 450 nm across it):
    each pixel of a row reflects the uniform sky by thin_film_reflectance at its hit's
    angle and thickness, per band (a coated conductor is one delta lobe: deterministic in
    the path integrator too), and the RGB model's pixel by the same at its three
    wavelengths."""
    monkeypatch.setenv("SPECTRAL_BACKEND", backend)
    gradient = {"gradient": [50, 450], "from": [-0.9, 0, 0], "to": [0.9, 0, 0]}
    scene = film_scene(gradient, "conductor", integrator)
    models = ("spectral", "rgb")
    result = sp.render(scene, models, keep_spectra=True, progress=False)
    # the sky each pixel's reflected ray sees: a mirror sphere's pixel (kr = 1)
    sky = sp.render(film_scene(0, "mirror", integrator), models, keep_spectra=True,
                    progress=False)  # fmt: skip
    row = 5
    columns, hit, cos_i = sphere_row(scene, row)
    assert columns.size >= 16
    d = 50 + 400 * (hit[:, 0] + 0.9) / 1.8
    assert np.ptp(d) > 300  # the row crosses most of the gradient
    wavelengths = scene.grid.wavelengths
    n, k = parse_ior("Au", "Au", None, "error", wavelengths).nk(wavelengths)
    want = thin_film_reflectance(cos_i[:, None], wavelengths, d[:, None], 1.45, n, k)
    seen = result.spectra[row, columns] / sky.spectra[row, columns]
    np.testing.assert_allclose(seen, want, rtol=2e-6, atol=2e-7)
    # the RGB model: the same function at its channels' wavelengths
    tables = channel_tables(scene, "rgb", scene.projection())
    rgb_want = thin_film_reflectance(
        cos_i[:, None], tables.wavelength, d[:, None], 1.45, tables.n[0], tables.k[0]
    )
    rgb = result.images["rgb"][row, columns] / sky.images["rgb"][row, columns]
    np.testing.assert_allclose(rgb, rgb_want, rtol=2e-6, atol=2e-7)
    # and the colours move along the row: not one colour across the sphere
    assert np.ptp(want[:, 10]) > 0.2


def film_plane(material: dict):
    """``material`` on a rectangle filling an orthographic view head-on, over a black
    backdrop (what passes is lost), against a uniform sky (whitted)."""
    return sp.scene_from_dict(
        {
            "lights": [{"kind": "ambient", "spectrum": "constant:1"}],
            "settings": {"shading": "physical", "integrator": "whitted", "max_depth": 4,
                         "background": "constant:1", "grid": "400:700:10"},
            "camera": {"kind": "orthographic", "position": [0, 0, 5], "look_at": [0, 0, 0],
                       "width": 2.0, "resolution": [24, 4], "samples": 1},
            "materials": [{"name": "f", **material},
                          {"name": "black", "diffuse": 0.0, "specular": 0.0}],
            "objects": [
                {"kind": "rectangle", "center": [0, 0, 0], "normal": [0, 0, 1],
                 "up": [0, 1, 0], "size": [4, 4], "material": "f"},
                {"kind": "rectangle", "center": [0, 0, -1], "normal": [0, 0, 1],
                 "up": [0, 1, 0], "size": [4, 4], "material": "black"},
            ],
        },
        "film.toml",
    )  # fmt: skip


def test_a_graded_film_in_air_reflects_airys_r_at_each_columns_thickness():
    """A thin_film plane graded 100 to 900 nm left to right: each pixel is R at normal
    incidence at its column's thickness times the sky (a mirror's pixel), per band."""
    gradient = {"gradient": [100, 900], "from": [-1, 0, 0], "to": [1, 0, 0]}
    scene = film_plane({"kind": "thin_film", "film": {"thickness_nm": gradient, "ior": 1.33}})
    result = sp.render(scene, ("spectral",), keep_spectra=True, progress=False)
    sky = sp.render(film_plane({"kind": "mirror"}), ("spectral",), keep_spectra=True,
                    progress=False)  # fmt: skip
    origin, _ = scene.camera.rays(2, 3)
    d = 100 + 800 * (origin[:, 0] + 1) / 2
    want = thin_film_reflectance(1.0, scene.grid.wavelengths, d[:, None], 1.33)
    np.testing.assert_allclose(result.spectra[2] / sky.spectra[2], want, rtol=2e-6, atol=2e-7)
    assert np.ptp(d) > 700 and np.ptp(want[:, 15]) > 0.05  # the fringes move


# --- located errors ---------------------------------------------------------------------------


SCENE = """[settings]
integrator = "whitted"

[[lights]]
kind = "ambient"
spectrum = "cie:D65"

[[materials]]
name = "soap"
kind = "thin_film"
film = {{thickness_nm = {thickness}, ior = 1.33}}

[[objects]]
kind = "sphere"
center = [0, 1, 0]
radius = 1.0
material = "soap"
"""


@pytest.mark.parametrize(
    ("thickness", "words"),
    [
        ("{gradient = [-5, 900], from = [0, 2, 0], to = [0, 0, 0]}",
         ["'gradient'", "from 0 to 1e+06 nm", "[-5, 900]"]),
        ("{gradient = [150, nan], from = [0, 2, 0], to = [0, 0, 0]}", ["'gradient'", "nan"]),
        ("{gradient = [150, inf], from = [0, 2, 0], to = [0, 0, 0]}", ["'gradient'", "inf"]),
        ("{gradient = [150, 2e6], from = [0, 2, 0], to = [0, 0, 0]}", ["'gradient'", "1e+06"]),
        ("{gradient = [150, 900], from = [0, 2, 0], to = [0, 2, 0]}",
         ["'to'", "must differ from 'from'"]),
        ("{gradient = [150, 900, 300], from = [0, 2, 0], to = [0, 0, 0]}",
         ["'gradient'", "two thicknesses"]),
        ("{gradient = 150, from = [0, 2, 0], to = [0, 0, 0]}", ["'gradient'", "two thick"]),
        ("{gradient = ['a', 900], from = [0, 2, 0], to = [0, 0, 0]}", ["'gradient'"]),
        ("{gradient = [true, 900], from = [0, 2, 0], to = [0, 0, 0]}", ["'gradient'"]),
        ("{gradient = [150, 900], from = [0, 2], to = [0, 0, 0]}",
         ["'from'", "three numbers"]),
        ("{gradient = [150, 900], from = [0, 2, 0], to = 'down'}", ["'to'", "three numbers"]),
        ("{gradient = [150, 900], from = [0, 2, 0]}", ["'to'", "is required"]),
        ("{gradient = [150, 900], from = [0, 2, 0], to = [0, 0, 0], form = 1}",
         ["unknown key 'form'"]),
        ("{gradient = [150, 900], fro = [0, 2, 0], to = [0, 0, 0]}",
         ["unknown key 'fro'", "did you mean 'from'"]),
        ("{start = 150, stop = 900, from = [0, 2, 0], to = [0, 0, 0]}",
         ["'gradient'", "is required"]),
        ("'thick'", ["'thickness_nm'", "a thickness in nm or a gradient", "'thick'"]),
        ("true", ["'thickness_nm'", "a thickness in nm or a gradient"]),
        ("-3", ["'thickness_nm'", ">= 0"]),
    ],
)  # fmt: skip
def test_bad_gradients_are_located_errors_and_the_cli_writes_nothing(tmp_path, thickness, words):
    file = tmp_path / "bubble.toml"
    file.write_text(SCENE.format(thickness=thickness), encoding="utf-8")
    out = tmp_path / "out"
    out.mkdir()
    result = run_cli(
        "render", str(file), "--out", str(out / "x.exr"), "--png", str(out / "x.png"), "--quiet"
    )
    assert result.returncode == 2, result.stderr
    message = result.stderr
    assert "bubble.toml" in message and "[[materials]] #1" in message and "'soap'" in message
    assert "key 'film'" in message and "key 'thickness_nm'" in message
    for word in words:
        assert word in message, message
    assert "Traceback" not in message
    assert list(out.iterdir()) == []
    with pytest.raises(SpectralError):
        sp.load_scene(file)


def test_a_gradient_on_a_coating_is_read_too():
    gold = film_scene({"gradient": [0, 200], "from": [0, 0, 0.9], "to": [0, 0, -0.9]},
                      "conductor")  # fmt: skip
    film = gold.materials[0].film
    assert film.thickness_nm == 0.0 and film.gradient.stop_nm == 200.0
    np.testing.assert_array_equal(film.gradient.start, [0, 0, 0.9])
    np.testing.assert_array_equal(film.gradient.stop, [0, 0, -0.9])
