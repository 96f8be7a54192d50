"""RGB and spectral OpenEXR: round trips, header, the Fichet 2021 layout, safe writes; the
headers' scene, lights and units, and write errors that name the target."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import OpenEXR
import pytest
from conftest import run_cli, write_text

import spectral as sp
from spectral.colorimetry.spaces import colour_space
from spectral.errors import SpectralError
from spectral.io import exr
from spectral.io.exr import (
    band_name,
    parse_band_name,
    read_exr,
    spectral_exr_bytes,
    write_channels_exr,
    write_rgb_exr,
    write_spectral_exr,
)

SRGB = colour_space("srgb-linear")
ATTRS = {
    "model": "spectral",
    "shading": "phong",
    "observer": "cie1931",
    "grid": "400:700:5",
    "scene": "scenes/cornell.toml",
}


def _rgb(height=6, width=7, seed=0):
    rng = np.random.default_rng(seed)
    # float64 with negative and > 1 values: linear RGB may leave [0, 1].
    return rng.uniform(-0.25, 4.0, size=(height, width, 3))


def _files(folder):
    return sorted(p.name for p in folder.iterdir())


def _raw_channels(path):
    f = OpenEXR.File(str(path), separate_channels=True)
    return f.header(), f.channels()


# --- RGB ----------------------------------------------------------------------------------


def test_rgb_float32_round_trip_is_exact(tmp_path):
    rgb = _rgb()
    path = tmp_path / "out.exr"
    write_rgb_exr(path, rgb, SRGB)
    image = read_exr(path)
    assert image.rgb.dtype == np.float32
    assert image.rgb.shape == rgb.shape
    np.testing.assert_array_equal(image.rgb, rgb.astype(np.float32))
    assert image.spectra is None and image.wavelengths_nm is None
    _, channels = _raw_channels(path)
    assert sorted(channels) == ["B", "G", "R"]
    assert all(c.type() == OpenEXR.FLOAT for c in channels.values())


def test_rgb_half_round_trip_within_half_precision(tmp_path):
    rgb = _rgb()
    path = tmp_path / "half.exr"
    write_rgb_exr(path, rgb, SRGB, half=True)
    image = read_exr(path)
    assert image.rgb.dtype == np.float32
    np.testing.assert_array_equal(image.rgb, rgb.astype(np.float16).astype(np.float32))
    np.testing.assert_allclose(image.rgb, rgb, rtol=2.0**-11, atol=2.0**-24)
    assert not np.array_equal(image.rgb, rgb.astype(np.float32))  # it really is half
    _, channels = _raw_channels(path)
    assert all(c.type() == OpenEXR.HALF for c in channels.values())


@pytest.mark.parametrize(
    "view",
    [
        lambda a: a.transpose(1, 0, 2),  # transposed: (W, H, 3)
        lambda a: a[::2, ::3],  # strided rows and columns
        lambda a: a[:, ::-1, ::-1],  # reversed columns and channels
        lambda a: np.asfortranarray(a),  # contiguous, but in Fortran order
    ],
    ids=["transpose", "strided", "reversed", "fortran"],
)
@pytest.mark.parametrize("half", [False, True])
def test_rgb_non_contiguous_input_round_trips(tmp_path, view, half):
    rgb = view(_rgb(12, 9).astype(np.float32))
    assert not rgb[..., 0].flags.c_contiguous
    path = tmp_path / "view.exr"
    write_rgb_exr(path, rgb, SRGB, half=half)
    dtype = np.float16 if half else np.float32
    np.testing.assert_array_equal(read_exr(path).rgb, rgb.astype(dtype).astype(np.float32))


def test_rgb_header_attributes(tmp_path):
    space = colour_space("acescg")
    path = tmp_path / "attrs.exr"
    write_rgb_exr(path, _rgb(), space, attributes=ATTRS, compression="piz")
    image = read_exr(path)
    # chromaticities are stored as 32-bit floats
    assert image.chromaticities == pytest.approx(space.chromaticities, rel=1e-6)
    assert image.attributes["chromaticities"] == image.chromaticities
    assert image.chromaticities[:2] == pytest.approx((0.713, 0.293), rel=1e-6)  # AP1 red
    for key, value in ATTRS.items():
        assert image.attributes[key] == value
        assert type(image.attributes[key]) is str
    assert image.attributes["colourSpace"] == space.name == "acescg"
    assert image.attributes["compression"] == "piz"
    assert "spectralLayoutVersion" not in image.attributes
    header, _ = _raw_channels(path)
    assert header["compression"] == OpenEXR.PIZ_COMPRESSION


def test_xyz_space_chromaticities_give_identity(tmp_path):
    """OpenEXR's XYZ convention: primaries (1,0), (0,1), (0,0) and white (1/3, 1/3)."""
    path = tmp_path / "xyz.exr"
    write_rgb_exr(path, _rgb(), colour_space("xyz"))
    image = read_exr(path)
    assert image.chromaticities == pytest.approx((1, 0, 0, 1, 0, 0, 1 / 3, 1 / 3), abs=1e-7)
    assert image.attributes["colourSpace"] == "xyz"


def test_attribute_numbers_and_numpy_scalars_become_python(tmp_path):
    path = tmp_path / "n.exr"
    write_rgb_exr(path, _rgb(), SRGB, attributes={"samples": np.int64(16), "ev": 1.5})
    image = read_exr(path)
    assert image.attributes["samples"] == 16 and type(image.attributes["samples"]) is int
    assert image.attributes["ev"] == 1.5


@pytest.mark.parametrize("compression", ["none", "NO", "rle", "zips", "zip", "PIZ"])
def test_lossless_compressions_round_trip(tmp_path, compression):
    rgb = _rgb()
    path = tmp_path / "c.exr"
    write_rgb_exr(path, rgb, SRGB, compression=compression)
    np.testing.assert_array_equal(read_exr(path).rgb, rgb.astype(np.float32))
    short = compression.lower()
    assert read_exr(path).attributes["compression"] == ("none" if short == "no" else short)


@pytest.mark.parametrize("compression", ["pxr24", "b44", "B44A", "dwaa", "DWAB"])
def test_lossy_compression_is_rejected(tmp_path, compression):
    path = tmp_path / "lossy.exr"
    with pytest.raises(SpectralError, match="lossy"):
        write_rgb_exr(path, _rgb(), SRGB, compression=compression)
    with pytest.raises(SpectralError, match="lossy"):
        write_spectral_exr(path, np.ones((2, 2, 3)), [400, 500, 600], np.ones((2, 2, 3)),
                           compression=compression)  # fmt: skip
    assert _files(tmp_path) == []


def test_unknown_compression_suggests(tmp_path):
    with pytest.raises(SpectralError, match="did you mean 'zip'"):
        write_rgb_exr(tmp_path / "x.exr", _rgb(), SRGB, compression="zipp")


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"path": "out.png"}, r"\.exr"),
        ({"rgb": np.ones((4, 4))}, r"expected \(height, width, channels\)"),
        ({"rgb": np.ones((4, 4, 4))}, r"expected \(height, width, 3\)"),
        ({"rgb": np.ones((0, 4, 3))}, "expected"),
        ({"rgb": np.full((2, 2, 3), "a")}, "expected real numbers"),
        ({"space": colour_space("srgb")}, "linear"),
        ({"attributes": {"chromaticities": "x"}}, "set by the writer"),
        ({"attributes": {"colourSpace": "x"}}, "set by the writer"),
        ({"attributes": {"model": ["a"]}}, "expected a str"),
        ({"attributes": {"flag": True}}, "expected a str"),
        ({"half": True, "rgb": np.full((2, 2, 3), 1e5)}, "half-float range"),
    ],
)
def test_bad_rgb_input_is_a_spectral_error(tmp_path, kwargs, message):
    args = {"path": "out.exr", "rgb": _rgb(), "space": SRGB, **kwargs}
    args["path"] = tmp_path / args["path"]
    with pytest.raises(SpectralError, match=message):
        write_rgb_exr(**args)
    assert _files(tmp_path) == []


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_input_is_rejected_and_keeps_existing_file(tmp_path, bad):
    path = tmp_path / "good.exr"
    good = _rgb(seed=1)
    write_rgb_exr(path, good, SRGB)
    rgb = _rgb(seed=2)
    rgb[3, 4, 1] = bad
    with pytest.raises(SpectralError, match=r"good\.exr.*1 NaN or infinite.*expected finite"):
        write_rgb_exr(path, rgb, SRGB)
    cube = np.ones((6, 7, 3))
    cube[0, 0, 2] = bad
    with pytest.raises(SpectralError, match=r"spectral image.*expected finite"):
        write_spectral_exr(path, cube, [400, 500, 600], good)
    with pytest.raises(SpectralError, match=r"RGB preview.*expected finite"):
        write_spectral_exr(path, np.ones((6, 7, 3)), [400, 500, 600], rgb)
    assert _files(tmp_path) == ["good.exr"]
    np.testing.assert_array_equal(read_exr(path).rgb, good.astype(np.float32))


def test_failure_inside_the_writer_leaves_no_file_and_keeps_existing(tmp_path, monkeypatch):
    path = tmp_path / "good.exr"
    good = _rgb(seed=1)
    write_rgb_exr(path, good, SRGB)

    class BrokenFile:
        def __init__(self, header, channels):
            pass

        def write(self, name):
            with open(name, "wb") as f:
                f.write(b"v/1\x01 partial")  # a truncated file on the temporary path
            raise RuntimeError("disk full")

    monkeypatch.setattr(OpenEXR, "File", BrokenFile)
    with pytest.raises(SpectralError, match=r"good\.exr: cannot write EXR \(disk full\)"):
        write_rgb_exr(path, _rgb(seed=2), SRGB)
    with pytest.raises(SpectralError, match="disk full"):
        write_spectral_exr(tmp_path / "new.exr", np.ones((6, 7, 2)), [500, 600], good)
    monkeypatch.undo()
    assert _files(tmp_path) == ["good.exr"]
    np.testing.assert_array_equal(read_exr(path).rgb, good.astype(np.float32))


def test_writer_does_not_keep_the_channel_dict(tmp_path):
    """Writing twice from the same arrays works (the bindings replace dict values)."""
    rgb = _rgb().astype(np.float32)
    for name in ("a.exr", "b.exr"):
        write_rgb_exr(tmp_path / name, rgb, SRGB)
    np.testing.assert_array_equal(
        read_exr(tmp_path / "a.exr").rgb, read_exr(tmp_path / "b.exr").rgb
    )
    assert isinstance(rgb, np.ndarray) and rgb.dtype == np.float32


# --- spectral -----------------------------------------------------------------------------


def _cube(wavelengths, height=5, width=4):
    """Band i holds wavelength + pixel index / 100, so every value says where it belongs."""
    pixel = np.arange(height * width, dtype=np.float64).reshape(height, width, 1) / 100
    return np.asarray(wavelengths, dtype=np.float64)[None, None, :] + pixel


def test_band_names_follow_the_reference_implementation():
    assert band_name(550) == "S0.550,000000nm"
    assert band_name(402.5) == "S0.402,500000nm"
    assert band_name(1000) == "S0.1000,000000nm"


def test_spectral_layout_channels_and_header(tmp_path):
    wavelengths = np.arange(400.0, 1001.0, 100.0)  # S0.1000,… sorts before S0.400,…
    path = tmp_path / "spectral.exr"
    preview = _rgb(5, 4)
    write_spectral_exr(path, _cube(wavelengths), wavelengths, preview, attributes=ATTRS)
    header, channels = _raw_channels(path)
    expected = [f"S0.{int(w)},000000nm" for w in wavelengths]
    assert set(channels) == {"R", "G", "B", *expected}
    stored = [name for name in channels if name.startswith("S0.")]
    assert stored[0] == "S0.1000,000000nm"  # EXR stores channels by name, not wavelength
    assert all(channels[c].type() == OpenEXR.FLOAT for c in channels)
    assert header["spectralLayoutVersion"] == "1.0"
    assert header["emissiveUnits"] == "W.m^-2.sr^-1"
    assert header["colourSpace"] == "srgb-linear"
    assert header["model"] == "spectral"
    assert header["chromaticities"] == pytest.approx(SRGB.chromaticities, rel=1e-6)


def test_spectral_round_trip_orders_bands_by_wavelength(tmp_path):
    wavelengths = np.arange(400.0, 1001.0, 100.0)
    cube = _cube(wavelengths)
    preview = _rgb(5, 4)
    path = tmp_path / "spectral.exr"
    write_spectral_exr(path, cube, wavelengths, preview, attributes=ATTRS)
    image = read_exr(path)
    np.testing.assert_array_equal(image.wavelengths_nm, wavelengths)
    assert image.spectra.dtype == np.float32
    np.testing.assert_array_equal(image.spectra, cube.astype(np.float32))
    np.testing.assert_array_equal(image.rgb, preview.astype(np.float32))
    assert image.attributes["spectralLayoutVersion"] == "1.0"
    assert image.attributes["scene"] == "scenes/cornell.toml"


def test_spectral_fine_grid_and_non_contiguous_cube(tmp_path):
    wavelengths = np.arange(400.0, 700.0 + 0.5, 2.5)  # fractional band centres
    cube = _cube(wavelengths, 4, 6).transpose(1, 0, 2)  # (6, 4, Nλ), not contiguous
    preview = _rgb(4, 6).transpose(1, 0, 2)
    path = tmp_path / "fine.exr"
    write_spectral_exr(path, cube, wavelengths, preview)
    image = read_exr(path)
    assert "S0.402,500000nm" in _raw_channels(path)[1]
    np.testing.assert_array_equal(image.wavelengths_nm, wavelengths)
    np.testing.assert_array_equal(image.spectra, cube.astype(np.float32))
    np.testing.assert_array_equal(image.rgb, preview.astype(np.float32))


def test_spectral_half_round_trip(tmp_path):
    wavelengths = np.array([450.0, 550.0, 650.0])
    cube = np.random.default_rng(3).uniform(0, 50, size=(3, 5, 3))
    path = tmp_path / "half.exr"
    write_spectral_exr(path, cube, wavelengths, _rgb(3, 5), half=True)
    image = read_exr(path)
    np.testing.assert_array_equal(image.spectra, cube.astype(np.float16).astype(np.float32))
    np.testing.assert_allclose(image.spectra, cube, rtol=2.0**-11)
    assert all(c.type() == OpenEXR.HALF for c in _raw_channels(path)[1].values())


def test_read_band_names_with_fewer_decimals(tmp_path):
    """Files from other writers: any number of decimals, written here with OpenEXR itself."""
    names = {
        "S0.550,0nm": 550.0,
        "S0.1000nm": 1000.0,
        "S0.400,000nm": 400.0,
        "S0.700,5nm": 700.5,
        "S0.450,000000nm": 450.0,
    }
    height, width = 3, 2
    channels = {name: np.full((height, width), wl, dtype=np.float32) for name, wl in names.items()}
    channels["S1.500,0nm"] = np.zeros((height, width), dtype=np.float32)  # polarised: ignored
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    path = tmp_path / "other.exr"
    OpenEXR.File(header, channels).write(str(path))
    image = read_exr(path)
    np.testing.assert_array_equal(image.wavelengths_nm, [400.0, 450.0, 550.0, 700.5, 1000.0])
    assert image.spectra.shape == (height, width, 5)
    np.testing.assert_array_equal(image.spectra[1, 1], [400.0, 450.0, 550.0, 700.5, 1000.0])
    assert image.rgb is None and image.chromaticities is None


def test_read_reflective_bands_when_no_emissive_ones(tmp_path):
    channels = {
        "T.600nm": np.full((2, 2), 0.6, np.float32),
        "T.500nm": np.full((2, 2), 0.5, np.float32),
    }
    path = tmp_path / "refl.exr"
    OpenEXR.File({"type": OpenEXR.scanlineimage}, channels).write(str(path))
    image = read_exr(path)
    np.testing.assert_array_equal(image.wavelengths_nm, [500.0, 600.0])
    np.testing.assert_array_equal(image.spectra[0, 0], np.float32([0.5, 0.6]))


def test_emissive_bands_win_over_reflective_ones(tmp_path):
    """A file with both S0 (emissive) and T (reflective) bands reads as its S0 bands."""
    channels = {
        "T.500nm": np.full((2, 2), 0.5, np.float32),
        "T.600nm": np.full((2, 2), 0.6, np.float32),
        "T.700nm": np.full((2, 2), 0.7, np.float32),
        "S0.450nm": np.full((2, 2), 4.5, np.float32),
        "S0.650nm": np.full((2, 2), 6.5, np.float32),
    }
    path = tmp_path / "both.exr"
    OpenEXR.File({"type": OpenEXR.scanlineimage}, channels).write(str(path))
    image = read_exr(path)
    np.testing.assert_array_equal(image.wavelengths_nm, [450.0, 650.0])
    np.testing.assert_array_equal(image.spectra[1, 0], np.float32([4.5, 6.5]))


@pytest.mark.parametrize(
    ("name", "expected"),
    [
        ("S0.550,000000nm", ("S0", 550.0)),
        ("S0.550,000nm", ("S0", 550.0)),
        ("S0.550,0nm", ("S0", 550.0)),
        ("S0.550nm", ("S0", 550.0)),
        ("S0.550.5nm", ("S0", 550.5)),
        ("S0.0,55um", ("S0", 550.0)),
        ("T.402,5nm", ("T", 402.5)),
        ("R", None),
        ("S0.nm", None),
        ("S0.550,0", None),
        ("S2.550,0nm", None),
        ("layer.S0.550nm", None),
    ],
)
def test_parse_band_name(name, expected):
    parsed = parse_band_name(name)
    if expected is None:
        assert parsed is None
    else:
        assert parsed[0] == expected[0]
        assert parsed[1] == pytest.approx(expected[1], rel=1e-12)


def test_parse_band_name_frequency():
    component, nm = parse_band_name("S0.545,0THz")
    assert component == "S0"
    assert nm == pytest.approx(299792458.0 / 545e12 * 1e9, rel=1e-12)


def test_colour_science_reads_our_spectral_exr(tmp_path, colour):
    """colour's Fichet 2021 reader gets our values and wavelengths back.

    It returns bands in channel (name) order, which is not wavelength order for a grid that
    crosses 1000 nm, so the comparison sorts by the wavelengths it reports.
    """
    pytest.importorskip("OpenImageIO")
    from colour.io import read_spectral_image_Fichet2021

    wavelengths = np.arange(400.0, 1001.0, 100.0)
    cube = _cube(wavelengths)
    path = tmp_path / "spectral.exr"
    write_spectral_exr(path, cube, wavelengths, _rgb(5, 4), attributes=ATTRS)
    components, specification = read_spectral_image_Fichet2021(path, additional_data=True)
    assert list(components) == ["S0"]
    assert specification.is_emissive and not specification.is_polarised
    their_wavelengths, their_values = components["S0"]
    assert their_values.shape == (5, 4, len(wavelengths))
    order = np.argsort(their_wavelengths)
    np.testing.assert_array_equal(their_wavelengths[order], wavelengths)
    np.testing.assert_array_equal(their_values[..., order], cube.astype(np.float32))
    attributes = {a.name: a.value for a in specification.attributes}
    assert attributes["spectralLayoutVersion"] == "1.0"
    assert attributes["emissiveUnits"] == "W.m^-2.sr^-1"
    assert attributes["model"] == "spectral"


@pytest.mark.parametrize(
    ("wavelengths", "message"),
    [
        ([400, 500], "2 values"),
        ([400, 600, 500], "strictly increasing"),
        ([400, 400, 500], "strictly increasing"),
        ([-1, 400, 500], "> 0 nm"),
        ([400, np.nan, 500], "finite"),
        ([[400, 500, 600]], "1-D"),
        ([500, 500.0000001, 600], "distinct"),
    ],
)
def test_bad_wavelengths_are_rejected(tmp_path, wavelengths, message):
    with pytest.raises(SpectralError, match=message):
        write_spectral_exr(tmp_path / "s.exr", np.ones((2, 2, 3)), wavelengths, np.ones((2, 2, 3)))
    assert _files(tmp_path) == []


def test_preview_must_match_the_cube(tmp_path):
    with pytest.raises(SpectralError, match="expected the same size"):
        write_spectral_exr(tmp_path / "s.exr", np.ones((2, 3, 2)), [400, 500], np.ones((3, 2, 3)))


def test_spectral_exr_bytes():
    assert spectral_exr_bytes(1080, 1920, 61) == 1080 * 1920 * 61 * 4 == 505_958_400
    assert spectral_exr_bytes(1080, 1920, 61, half=True) == 1080 * 1920 * 61 * 2
    assert spectral_exr_bytes(5, 4, 7) == np.empty((5, 4, 7), np.float32).nbytes
    assert spectral_exr_bytes(0, 4, 7) == 0
    for bad in ((-1, 4, 7), (5, 4.0, 7), (5, 4, True)):
        with pytest.raises(SpectralError, match="expected an integer"):
            spectral_exr_bytes(*bad)


# --- object ids: a part of their own --------------------------------------------------------


def _ids(height=6, width=7):
    ids = np.full((height, width), -1, dtype=np.int32)
    ids[2:, 3:] = 0
    ids[:2, :2] = 1
    return ids


def test_generic_readers_see_rgb_only_and_ours_the_ids(tmp_path, colour):
    """colour-science's read_image (through OpenImageIO) and OpenEXR's own reader take the
    first part: R, G, B, with no fourth channel to mistake for alpha (−1 on the background)."""
    pytest.importorskip("OpenImageIO")
    rgb, ids = _rgb(), _ids()
    path = tmp_path / "ids.exr"
    write_rgb_exr(path, rgb, SRGB, object_id=ids, object_names=["box", "ball"])
    generic = colour.read_image(str(path))
    assert generic.shape == (6, 7, 3)
    np.testing.assert_array_equal(generic, rgb.astype(np.float32))
    first = OpenEXR.File(str(path))
    assert {name: c.pixels.shape for name, c in first.channels().items()} == {"RGB": (6, 7, 3)}
    assert [part.name() for part in first.parts] == ["image", "objectId"]
    assert list(first.parts[1].channels) == ["objectId"]
    back = read_exr(path)
    np.testing.assert_array_equal(back.object_id, ids)
    assert back.object_names == ("box", "ball")
    assert "name" not in back.attributes and "chunkCount" not in back.attributes
    # A spectral EXR: the layout's reader finds its bands, and no ids among them.
    bands = np.random.default_rng(1).uniform(0, 2, size=(6, 7, 4))
    cube = tmp_path / "cube.exr"
    write_spectral_exr(cube, bands, [450, 500, 550, 600], rgb, object_id=ids)
    assert colour.read_image(str(cube)).shape == (6, 7, 3 + 4)
    components = colour.io.read_spectral_image_Fichet2021(str(cube))
    np.testing.assert_array_equal(components["S0"][0], [450, 500, 550, 600])
    np.testing.assert_array_equal(components["S0"][1], bands.astype(np.float32))
    np.testing.assert_array_equal(read_exr(cube).object_id, ids)


def test_an_ids_part_of_another_size_or_odd_chromaticities_are_named_errors(tmp_path):
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    image = {c: np.zeros((4, 5), dtype=np.float32) for c in "RGB"}
    short = dict(header, dataWindow=((0, 0), (4, 2)), displayWindow=((0, 0), (4, 3)))
    ids = {"objectId": np.zeros((3, 5), dtype=np.float32)}
    path = tmp_path / "two.exr"
    parts = [OpenEXR.Part(header, image, "image"), OpenEXR.Part(short, ids, "objectId")]
    OpenEXR.File(parts).write(str(path))
    with pytest.raises(SpectralError, match=r"two\.exr: object ids are 5x3 but the image is 5x4"):
        read_exr(path)
    # A corrupt type name turns the chromaticities into an attribute of unknown type.
    path = tmp_path / "odd.exr"
    write_rgb_exr(path, _rgb(), SRGB, object_id=_ids())
    data = path.read_bytes()
    path.write_bytes(
        data.replace(b"chromaticities\x00chromaticities", b"chromaticities\x00xhromaticities")
    )
    with pytest.raises(SpectralError, match=r"odd\.exr: attribute 'chromaticities' = .*8 numbers"):
        read_exr(path)


def test_an_exr_with_the_ids_beside_rgb_still_loads_with_them(tmp_path):
    """Files that keep the objectId channel in the image's one part, beside R, G, B."""
    import json

    from spectral.analysis.compare import load_render

    rgb, ids = _rgb(), _ids()
    path = tmp_path / "old.exr"
    header = {
        "compression": OpenEXR.ZIP_COMPRESSION,
        "type": OpenEXR.scanlineimage,
        "chromaticities": tuple(float(v) for v in SRGB.chromaticities),
        "colourSpace": "srgb-linear",
        "objectNames": json.dumps(["box", "ball"]),
    }
    channels = {c: np.ascontiguousarray(rgb[..., i], dtype=np.float32) for i, c in enumerate("RGB")}
    channels["objectId"] = ids.astype(np.float32)
    OpenEXR.File(header, channels).write(str(path))
    back = read_exr(path)
    np.testing.assert_array_equal(back.object_id, ids)
    assert back.object_names == ("box", "ball") and back.rgb.shape == (6, 7, 3)
    loaded = load_render(path)
    np.testing.assert_array_equal(loaded.object_id, ids)
    assert loaded.object_names == ("box", "ball")


# --- reading errors -----------------------------------------------------------------------


def test_read_missing_file(tmp_path):
    with pytest.raises(SpectralError, match=r"nothere\.exr: no such file"):
        read_exr(tmp_path / "nothere.exr")


def test_read_not_an_exr(tmp_path):
    path = tmp_path / "fake.exr"
    path.write_text("not an image")
    with pytest.raises(SpectralError, match=r"fake\.exr: not an OpenEXR file"):
        read_exr(path)
    with pytest.raises(SpectralError, match="not a file"):
        read_exr(tmp_path)


def test_read_without_rgb_or_spectral_channels(tmp_path):
    path = tmp_path / "depth.exr"
    channels = {"Z": np.ones((2, 2), np.float32), "R": np.ones((2, 2), np.float32)}
    OpenEXR.File({"type": OpenEXR.scanlineimage}, channels).write(str(path))
    with pytest.raises(SpectralError, match=r"depth\.exr: channels R, Z; expected R, G, B"):
        read_exr(path)


def test_exr_image_is_frozen(tmp_path):
    path = tmp_path / "f.exr"
    write_rgb_exr(path, _rgb(), SRGB)
    image = read_exr(path)
    with pytest.raises(AttributeError):
        image.rgb = None
    assert isinstance(image, exr.ExrImage)


# --- corrupt and hostile files -------------------------------------------------------------


def _small_rgb_exr(path, attributes=None):
    rgb = np.full((4, 6, 3), 0.5, dtype=np.float32)
    exr.write_rgb_exr(path, rgb, colour_space("srgb-linear"), attributes or {})
    return path


def test_an_exr_declaring_a_huge_image_is_refused_before_reading_pixels(tmp_path):
    path = _small_rgb_exr(tmp_path / "bomb.exr")
    data = bytearray(path.read_bytes())
    at = data.index(b"dataWindow\x00box2i\x00") + len(b"dataWindow\x00box2i\x00") + 4
    data[at + 8 : at + 16] = np.array([199_999, 199_999], dtype="<i4").tobytes()  # xmax, ymax
    path.write_bytes(bytes(data))
    with pytest.raises(SpectralError, match=r"bomb\.exr: reading a 200000x200000 EXR .* memory"):
        exr.read_exr(path)


def test_an_exr_attribute_that_is_not_utf8_is_a_named_error(tmp_path):
    path = _small_rgb_exr(tmp_path / "bad.exr", {"spectralScene": "scene-name"})
    # A corrupt type name makes an attribute of unknown type, shown with its type name,
    # which is not UTF-8 here.
    data = path.read_bytes().replace(b"spectralScene\x00string", b"spectralScene\x00stri\x80g")
    path.write_bytes(data)
    with pytest.raises(SpectralError, match=r"bad\.exr: cannot read EXR"):
        exr.read_exr(path)


def test_an_exr_write_error_names_only_the_target(tmp_path, monkeypatch):
    import OpenEXR

    from spectral.colorimetry.spaces import colour_space
    from spectral.errors import SpectralError
    from spectral.io.exr import write_rgb_exr

    def full_disk(self, path):
        raise RuntimeError(
            f'Cannot open image file for writing: "{path}". No space left on device.'
        )

    monkeypatch.setattr(OpenEXR.File, "write", full_disk)
    target = tmp_path / "x.exr"
    with pytest.raises(SpectralError) as failed:
        write_rgb_exr(target, np.zeros((2, 2, 3)), colour_space("srgb-linear"))
    message = str(failed.value)
    assert message == (
        f'{target}: cannot write EXR (Cannot open image file for writing: "{target}". '
        "No space left on device.)"
    )
    assert list(tmp_path.iterdir()) == []


# --- headers name the scene as given, the lights apart, and true units -----------------------


def test_headers_hold_the_scene_as_named_and_the_lights_apart(tmp_path):
    from spectral.demo import image_demo

    image_demo(tmp_path, (8, 6), illuminants=("cie:F11",), progress=False)
    for suffix in ("spectral-model", "rgb-model", "spectrum"):
        attributes = sp.read_exr(tmp_path / f"colorchecker_cie_F11.{suffix}.exr").attributes
        assert attributes["spectralScene"] == "colorchecker"
        assert attributes["spectralLights"] == "directional cie:F11, ambient cie:F11"
        assert attributes["spectralUnits"].startswith("unitless")
        # Classic renders are unitless: no radiometric unit is claimed.
        assert "emissiveUnits" not in attributes
    scene_toml = write_text(tmp_path / "mine.toml", "[camera]\n" + ONE_SPHERE)
    done = run_cli("render", scene_toml, "--out", tmp_path / "mine.exr", "--resolution", "4x3")
    assert done.returncode == 0, done.stderr
    assert sp.read_exr(tmp_path / "mine.exr").attributes["spectralScene"] == str(scene_toml)


ONE_SPHERE = """position = [0, 0, 5]
[[lights]]
kind = "directional"
spectrum = "cie:A"
direction = [0, 0, 1]
[[materials]]
name = "grey"
diffuse = 0.5
[[objects]]
kind = "sphere"
center = [0, 0, 0]
radius = 1
material = "grey"
"""


def test_a_physical_spectral_exr_claims_radiance_units(tmp_path):
    scene_toml = write_text(
        tmp_path / "p.toml", '[settings]\nshading = "physical"\n[camera]\n' + ONE_SPHERE
    )
    done = run_cli(
        "render", scene_toml, "--out", tmp_path / "p.exr", "--resolution", "4x3",
        "--spectral-exr", tmp_path / "p.spectrum.exr", "--quiet",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    cube = sp.read_exr(tmp_path / "p.spectrum.exr").attributes
    assert cube["emissiveUnits"] == "W.m^-2.sr^-1"
    assert cube["spectralUnits"].startswith("W.m^-2.sr^-1.nm^-1")
    assert cube["spectralLights"] == "directional cie:A"


def test_area_emitters_are_named_as_the_scene_lights(tmp_path):
    """The Cornell box has no [[lights]], only an emitting material: headers and figure
    titles name it (not "lights none")."""
    done = run_cli(
        *("render", "cornell_box", "--out", tmp_path / "box.exr", "--png", tmp_path / "box.png"),
        *("--resolution", "8x8", "--samples", "1", "--quiet"),
    )
    assert done.returncode == 0, done.stderr
    attributes = sp.read_exr(tmp_path / "box.exr").attributes
    assert attributes["spectralLights"] == "area cornell_light"
    assert attributes["spectralScene"] == "cornell_box"  # the example's name, not its path


def test_the_scene_is_recorded_by_example_name_or_as_the_path_given(tmp_path):
    example = sp.example_scene_path("two_lights")
    assert example.is_absolute()  # the install path, which no header should hold
    assert sp.load_scene(example).source == "two_lights"
    assert sp.load_scene("two_lights").source == "two_lights"
    from spectral.demo import scene_under

    assert scene_under(example, "cie:A").source == "two_lights"
    (tmp_path / "scenes").mkdir()
    write_text(tmp_path / "scenes" / "mine.toml", "[camera]\n" + ONE_SPHERE)
    for given in ("scenes/mine.toml", str(example)):
        done = run_cli(
            "render", given, "--out", tmp_path / "mine.exr", "--resolution", "4x3", "--quiet",
            cwd=tmp_path,
        )  # fmt: skip
        assert done.returncode == 0, done.stderr
        stored = sp.read_exr(tmp_path / "mine.exr").attributes["spectralScene"]
        assert stored == ("two_lights" if given == str(example) else "scenes/mine.toml")
        (tmp_path / "mine.exr").unlink()
    # A copy of an example elsewhere is the user's own file: its path as given.
    copy = tmp_path / "two_lights.toml"
    copy.write_text(example.read_text(encoding="utf-8"), encoding="utf-8")
    assert sp.load_scene(copy).source == str(copy)


def test_values_beyond_float32_are_refused_by_every_writer_naming_the_count(tmp_path):
    """A float64 image whose values float32 cannot hold (they would be written as ±inf)."""
    rgb = _rgb(seed=3).astype(np.float64)
    rgb[1, 2, 0], rgb[2, 3, 1] = 1e39, -5e38
    limit = r"exceed the float32 range \(±3\.40282e\+38"
    with pytest.raises(SpectralError, match=rf"a\.exr: RGB image: 2 values, up to 1e\+39, {limit}"):
        write_rgb_exr(tmp_path / "a.exr", rgb, SRGB)
    with pytest.raises(SpectralError, match=rf"b\.exr: spectral image: 2 values.*{limit}"):
        write_spectral_exr(tmp_path / "b.exr", rgb, [400, 500, 600], _rgb())
    with pytest.raises(SpectralError, match=rf"c\.exr: channel 'raw': 1 values.*{limit}"):
        write_channels_exr(tmp_path / "c.exr", {"raw": rgb[..., 0]})
    assert _files(tmp_path) == []


def test_the_cast_channels_are_checked_finite():
    """What reaches the file is checked after the cast to float32: the count of values the
    cast made infinite and the largest float32."""
    from spectral.io.exr import check_cast

    with np.errstate(over="ignore"):
        cast = np.array([[1.0, 4e38, 1.0], [-1e300, 1.0, 1.0]]).astype(np.float32)
    planes = {"R": np.ones((2, 3), dtype=np.float32), "G": cast}
    with pytest.raises(SpectralError) as err:
        check_cast(Path("x.exr"), planes)
    assert str(err.value).startswith(
        "x.exr: channel 'G': 2 of its 6 values are not finite as float32 (beyond "
        "±3.40282e+38, the largest finite magnitude float32 holds)"
    )
    check_cast(Path("x.exr"), {"R": planes["R"]})  # finite: nothing to say
