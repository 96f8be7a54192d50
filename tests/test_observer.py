"""Observers and colour: XYZ against colour-science's own integration, colourspaces,
normalisation, upsampling round trips and ΔE."""

from __future__ import annotations

import numpy as np
import pytest

from spectral import (
    DEFAULT_GRID,
    Projection,
    Quantity,
    SpectralError,
    Spectrum,
    WavelengthGrid,
    cmfs,
    colour_space,
    delta_e,
    resolve,
    rgb_to_reflectance,
    spectrum_to_xyz,
    xyz_to_space,
)
from spectral.colorimetry.observer import photopic_efficiency
from spectral.colorimetry.spaces import white_spectrum
from spectral.spectra.library import colorchecker_names

ONE_NM = WavelengthGrid(400, 700, 1)
OBSERVERS = {
    "cie1931": "CIE 1931 2 Degree Standard Observer",
    "cie1964": "CIE 1964 10 Degree Standard Observer",
}


def colour_xyz(colour, patch, shape, observer="cie1931", linear=False):
    """colour-science's XYZ/100 of a ColorChecker patch under D65, CMFs, illuminant and
    reflectance all aligned to ``shape``, by its "Integration" method."""
    kwargs = {"interpolator": colour.LinearInterpolator} if linear else {}
    sd = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"][patch].copy().align(shape, **kwargs)
    cmf = colour.MSDS_CMFS[OBSERVERS[observer]].copy().align(shape)
    illuminant = colour.SDS_ILLUMINANTS["D65"].copy().align(shape, **kwargs)
    return np.asarray(colour.sd_to_XYZ(sd, cmf, illuminant, method="Integration")) / 100


@pytest.mark.parametrize("observer", ["cie1931", "cie1964"])
def test_colorchecker_xyz_matches_colour_science_at_5nm(colour, observer):
    shape = colour.SpectralShape(400, 700, 5)
    d65 = resolve("cie:D65")
    worst = 0.0
    for i, patch in enumerate(colorchecker_names()):
        ours = spectrum_to_xyz(resolve(f"colorchecker:{i + 1}"), d65, observer)
        ref = colour_xyz(colour, patch, shape, observer)
        np.testing.assert_allclose(ours, ref, rtol=1e-10, atol=1e-12, err_msg=patch)
        worst = max(worst, float(np.max(np.abs(ours - ref))))
    print(f"5 nm, {observer}: max |ΔXYZ| over 24 patches = {worst:.2e}")


def test_colorchecker_xyz_matches_colour_science_at_1nm(colour):
    shape = colour.SpectralShape(400, 700, 1)
    d65 = resolve("cie:D65", ONE_NM)
    worst_sprague = 0.0
    for i, patch in enumerate(colorchecker_names()):
        ours = spectrum_to_xyz(resolve(f"colorchecker:{i + 1}", ONE_NM), d65)
        # our resampling is linear: with colour aligning linearly too, the sums are equal
        np.testing.assert_allclose(ours, colour_xyz(colour, patch, shape, linear=True), rtol=1e-10)
        # colour's default (Sprague) interpolation of the 5 nm data differs a little
        sprague = colour_xyz(colour, patch, shape)
        worst_sprague = max(worst_sprague, float(np.max(np.abs(ours - sprague))))
    print(f"1 nm: linear vs colour's Sprague alignment, max |ΔXYZ| = {worst_sprague:.2e}")
    assert worst_sprague < 2e-3


def test_perfect_white_has_y_one():
    for grid in (DEFAULT_GRID, ONE_NM):
        white = Spectrum.constant(1.0, grid)
        for illuminant in ("cie:D65", "cie:A", "cie:F11"):
            xyz = spectrum_to_xyz(white, resolve(illuminant, grid))
            assert xyz[1] == pytest.approx(1.0, rel=1e-12)


def test_d65_white_point_chromaticity():
    xyz = spectrum_to_xyz(Spectrum.constant(1.0, ONE_NM), resolve("cie:D65", ONE_NM))
    x, y = xyz[:2] / xyz.sum()
    # 400–700 nm truncation moves D65 from (0.3127, 0.3290) by a little
    assert x == pytest.approx(0.3127, abs=2e-3) and y == pytest.approx(0.3290, abs=2e-3)


def test_absolute_emission_xyz_is_in_lumens():
    # 1 W at 555 nm on the grid: Y = 683 lm (V(555) = 1)
    line = resolve("mono:555").scaled(1.0, Quantity.ENERGY)
    assert spectrum_to_xyz(line)[1] == pytest.approx(683.0, rel=1e-12)
    # photon units are converted back to energy first
    assert spectrum_to_xyz(line.to_photons())[1] == pytest.approx(683.0, rel=1e-12)
    # relative emission is normalised to Y = 1
    assert spectrum_to_xyz(resolve("cie:A"))[1] == pytest.approx(1.0)


def test_photopic_efficiency_is_cie_1924(colour):
    v = photopic_efficiency(DEFAULT_GRID)
    assert v[31] == pytest.approx(1.0)  # 555 nm
    data = colour.colorimetry.SDS_LEFS_PHOTOPIC["CIE 1924 Photopic Standard Observer"]
    np.testing.assert_allclose(v, [data[w] for w in DEFAULT_GRID.wavelengths])


def test_cmfs_shape_values_and_range(colour):
    bars = cmfs(ONE_NM)
    assert bars.shape == (301, 3)
    data = colour.MSDS_CMFS[OBSERVERS["cie1931"]]
    np.testing.assert_allclose(bars[155], data[555])
    with pytest.raises(SpectralError, match=r"no band within .*360–830"):
        cmfs(WavelengthGrid(200, 355, 5))
    with pytest.raises(SpectralError, match="did you mean 'cie1931'"):
        cmfs(DEFAULT_GRID, "cie1913")


def test_projection_normalisation_and_linearity():
    for grid in (DEFAULT_GRID, ONE_NM):
        p = Projection.create(grid)
        assert p.matrix.shape == (grid.count, 3)
        assert p.xyz(np.ones(grid.count))[1] == pytest.approx(1.0)
        rng = np.random.default_rng(0)
        a, b = rng.uniform(size=(2, grid.count))
        np.testing.assert_allclose(p(a + 2 * b), p(a) + 2 * p(b))
        np.testing.assert_allclose(p(a), p.xyz(a) @ p.space.matrix_from_xyz.T)


def test_reflectance_rgb_of_perfect_white_is_one():
    for space in ("srgb-linear", "ACEScg", "ITU-R BT.2020", "xyz"):
        p = Projection.create(DEFAULT_GRID, space=space)
        np.testing.assert_allclose(p.reflectance_rgb(Spectrum.constant(1.0)), 1.0, rtol=1e-12)


def test_xyz_to_srgb_reference(colour):
    xyz = np.array([0.2, 0.3, 0.1])
    np.testing.assert_allclose(
        xyz_to_space(xyz, "srgb-linear"),
        colour.XYZ_to_RGB(xyz, "sRGB", apply_cctf_encoding=False),
        rtol=1e-6,
    )
    np.testing.assert_allclose(
        xyz_to_space(xyz, "srgb"),
        colour.XYZ_to_RGB(xyz, "sRGB", apply_cctf_encoding=True),
        rtol=1e-6,
    )
    np.testing.assert_array_equal(xyz_to_space(xyz, "xyz"), xyz)
    # D65 white maps to sRGB (1, 1, 1)
    white = colour.xy_to_XYZ([0.3127, 0.3290])
    np.testing.assert_allclose(xyz_to_space(white), 1.0, atol=2e-4)


def test_colour_space_names():
    assert colour_space("srgb-linear").is_linear
    assert colour_space("srgb").encoded
    assert colour_space("SRGB").encoded
    assert colour_space("ACEScg").name == "acescg"  # the alias, as the CLI writes it
    assert colour_space("ITU-R BT.2020").name == "ITU-R BT.2020"
    assert colour_space("acescg").white_xy == pytest.approx((0.32168, 0.33767), abs=1e-5)
    assert colour_space("xyz").name == "xyz"
    with pytest.raises(SpectralError, match="did you mean"):
        colour_space("srgb-lnear")
    # a white without a colour-science illuminant of that name: a D-series spectrum at its xy
    aces_white = white_spectrum(colour_space("ACEScg"))
    p = Projection.create(space="xyz")
    xyz = p.xyz(aces_white.values)
    assert xyz[0] / xyz.sum() == pytest.approx(0.32168, abs=3e-3)


def test_srgb_encoding_round_trip():
    space = colour_space("srgb")
    v = np.linspace(0, 1, 11)
    np.testing.assert_allclose(space.decode(space.encode(v)), v, atol=1e-12)
    assert space.encode(np.array([0.0031308]))[0] == pytest.approx(0.04045, abs=1e-5)


@pytest.mark.parametrize(
    "rgb",
    [(0.8, 0.2, 0.1), (0.1, 0.5, 0.2), (0.2, 0.3, 0.7), (0.5, 0.5, 0.5), (0.9, 0.85, 0.1)],
)
@pytest.mark.parametrize("space", ["srgb-linear", "ACEScg"])
def test_rgb_upsampling_round_trip(rgb, space):
    refl = rgb_to_reflectance(rgb, space)
    assert refl.quantity is Quantity.REFLECTANCE
    assert np.all((refl.values >= 0) & (refl.values <= 1))
    back = Projection.create(DEFAULT_GRID, space=space).reflectance_rgb(refl)
    np.testing.assert_allclose(back, rgb, atol=1e-3)
    assert rgb_to_reflectance(rgb, space) is refl  # cached


def test_rgb_upsampling_round_trip_at_1nm_and_black():
    refl = rgb_to_reflectance((0.3, 0.6, 0.2), grid=ONE_NM)
    back = Projection.create(ONE_NM).reflectance_rgb(refl)
    np.testing.assert_allclose(back, (0.3, 0.6, 0.2), atol=1e-3)
    np.testing.assert_array_equal(rgb_to_reflectance((0, 0, 0)).values, 0.0)
    with pytest.raises(SpectralError, match=r"in \[0, 1\]"):
        rgb_to_reflectance((1.2, 0, 0))


def test_delta_e_2000_reference(colour):
    a = np.array([[0.2, 0.3, 0.4], [0.5, 0.5, 0.5]])
    b = np.array([[0.21, 0.3, 0.38], [0.5, 0.5, 0.5]])
    de = delta_e(a, b)
    white = np.array([0.3127, 0.3290])
    ref = colour.delta_E(
        colour.XYZ_to_Lab(colour.RGB_to_XYZ(a, "sRGB"), white),
        colour.XYZ_to_Lab(colour.RGB_to_XYZ(b, "sRGB"), white),
        method="CIE 2000",
    )
    np.testing.assert_allclose(de, ref, rtol=1e-4)
    assert de[1] == 0 and de[0] > 0.5


def test_delta_e_uses_the_spaces_own_white():
    """Lab is taken under the space's white: in ACEScg (white ≈ D60, not D65) neutral greys
    have a* = b* = 0, so ΔE 1976 between RGB 1 and 0.5 is the L* difference alone,
    100 − (116 · 0.5^(1/3) − 16) = 23.9307 (0.5 > 216/24389, the cube-root branch)."""
    acescg = colour_space("acescg")
    assert acescg.white_xy == pytest.approx((0.32168, 0.33767), abs=1e-5)
    expected = 100 - (116 * 0.5 ** (1 / 3) - 16)
    assert expected == pytest.approx(23.9307, abs=1e-4)
    de = delta_e([1.0, 1.0, 1.0], [0.5, 0.5, 0.5], acescg, "CIE 1976")
    assert float(de) == pytest.approx(expected, rel=1e-5)


def test_relative_emission_without_luminance_is_an_error():
    """Regression: a relative emission with Y = 0 gave NaN XYZ (0/0) and a warning."""
    with pytest.raises(SpectralError, match="no luminance"):
        spectrum_to_xyz(Spectrum.constant(0.0, DEFAULT_GRID, "relative"))


def test_upsampling_with_an_unknown_observer_is_named():
    """Regression: an unknown observer escaped from rgb_to_reflectance as a KeyError."""
    with pytest.raises(SpectralError, match="unknown observer 'cie2015'"):
        rgb_to_reflectance([0.5, 0.5, 0.5], observer="cie2015")


def test_srgb_encodes_negatives_by_the_mirrored_curve():
    from spectral.colorimetry.spaces import colour_space

    srgb = colour_space("srgb")
    values = np.array([-3.395, -0.5, -0.001, 0.0, 0.001, 0.5, 3.395])
    encoded = srgb.encode(values)
    np.testing.assert_allclose(encoded[:3], -srgb.encode(-values[:3]), rtol=1e-15)
    assert encoded[0] == pytest.approx(-(1.055 * 3.395 ** (1 / 2.4) - 0.055), rel=1e-6)
    # Each way from its own table of colour-science's curve (1e-7): the round trip to 1e-7.
    np.testing.assert_allclose(srgb.decode(encoded), values, rtol=1e-7, atol=1e-12)


# --- grids that extend beyond the observer's data ------------------------------------------

UV_GRID = WavelengthGrid(300, 900, 5)  # 300–355 and 835–900 nm lie outside 360–830 nm


def test_bands_outside_the_observer_have_zero_colour_matching_functions(colour):
    bars = cmfs(UV_GRID)
    wl = UV_GRID.wavelengths
    outside = (wl < 360) | (wl > 830)
    assert np.count_nonzero(outside) == 26
    assert np.all(bars[outside] == 0.0)
    data = colour.MSDS_CMFS[OBSERVERS["cie1931"]]
    np.testing.assert_allclose(bars[~outside], data[wl[~outside]], rtol=1e-12, atol=1e-15)
    assert np.all(photopic_efficiency(UV_GRID)[outside] == 0.0)
    # a line in the UV has no colour at all; one at 555 nm the same as on the inside grid
    projection = Projection.create(UV_GRID)
    assert projection(resolve("mono:320", UV_GRID).values).tolist() == [0.0, 0.0, 0.0]


@pytest.mark.parametrize("observer", ["cie1931", "cie1964"])
def test_the_projection_on_a_wider_grid_is_the_projection_of_its_part_inside(observer):
    inside = WavelengthGrid(360, 830, 5)
    rng = np.random.default_rng(3)
    values = rng.random((7, UV_GRID.count))
    part = values[:, (UV_GRID.wavelengths >= 360) & (UV_GRID.wavelengths <= 830)]
    for space in ("srgb-linear", "xyz"):
        wide = Projection.create(UV_GRID, observer, space)(values)
        inner = Projection.create(inside, observer, space)(part)
        np.testing.assert_allclose(wide, inner, rtol=1e-14, atol=0)


def test_a_grid_from_300_nm_renders_and_its_uv_bands_carry_no_colour():
    from spectral import render, scene_from_dict

    def scene(grid):
        return scene_from_dict(
            {
                "settings": {"grid": grid},
                "lights": [{"kind": "directional", "spectrum": "cie:D65", "direction": [0, 0, 1]}],
                "materials": [{"name": "grey", "diffuse": 0.5, "specular": 0.0}],
                "camera": {"kind": "orthographic", "position": [0, 0, 5], "look_at": [0, 0, 0],
                           "width": 2.0, "resolution": [4, 3]},
                "objects": [{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1],
                             "material": "grey"}],
            }
        )  # fmt: skip

    wide = render(scene("300:780:10"), keep_spectra=True, progress=False)
    spectra = wide.spectra[1, 2]
    assert spectra.shape == (49,) and spectra[:4].min() > 0  # UV light reaches the surface
    # the D65 light is scaled to Y = 1 with the observer's weights: zero below 360 nm
    inner = render(scene("360:780:10"), progress=False)
    for model in ("spectral", "rgb"):
        np.testing.assert_allclose(wide.images[model], inner.images[model], rtol=1e-13)
