"""The compiled camera processing (spectral.sensor.process_kernel) against the numpy
pipeline it replaced: colour-demosaicing's Malvar 2004 on the mirrored input, then white
balance, highlight clip and the matrix as numpy array operations."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from spectral.colorimetry.spaces import colour_space
from spectral.sensor.pipeline import BAYER_PATTERNS, DEMOSAIC_PAD, demosaic, process

SIZES = [(5, 5), (7, 9), (13, 6), (22, 31)]
SPACE = colour_space("srgb-linear")


@pytest.fixture(scope="module")
def malvar(colour):
    """colour-demosaicing's Malvar 2004 (imported after colour-science, quietly)."""
    import colour_demosaicing

    return colour_demosaicing.demosaicing_CFA_Bayer_Malvar2004


def library_demosaic(malvar, signal, cfa):
    """The library on the pipeline's mirrored input (numpy "reflect", cropped after)."""
    pad = DEMOSAIC_PAD
    out = malvar(np.pad(signal, pad, mode="reflect"), cfa)
    return out[pad:-pad, pad:-pad]


def numpy_process(malvar, raw, sensor, multipliers, matrix, in_electrons, clip, flat=None):
    """The pipeline's numpy steps, written out: linearise, flat field, demosaic, balance,
    clip, matrix."""
    gain = sensor.gain_e_per_dn
    signal = (np.asarray(raw, dtype=np.float64) - sensor.black_level_dn) * (
        gain if in_electrons else 1.0
    )
    if flat is not None:
        signal = signal / (flat if signal.ndim == 2 else flat[..., None])
    rgb = signal if sensor.cfa == "none" else library_demosaic(malvar, signal, sensor.cfa)
    rgb = rgb * multipliers
    if clip:
        level = sensor.saturation_e / (1.0 if in_electrons else gain) * multipliers.min()
        rgb = np.minimum(rgb, level)
    return rgb @ (SPACE.matrix_from_xyz @ matrix).T


def close(a, b):
    """Equal to rounding: 1e-12 of the values' scale."""
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * np.abs(b).max())


@pytest.mark.parametrize("cfa", BAYER_PATTERNS)
@pytest.mark.parametrize("shape", SIZES)
def test_compiled_malvar_is_colour_demosaicings_on_the_mirrored_input(malvar, cfa, shape):
    signal = np.random.default_rng(hash((cfa, shape)) % 2**32).uniform(-5, 1000, shape)
    ours = demosaic(signal, cfa)
    close(ours, library_demosaic(malvar, signal, cfa))
    # the mosaic's own samples pass through exactly
    channel = {"R": 0, "G": 1, "B": 2}
    for k, letter in enumerate(cfa):
        di, dj = divmod(k, 2)
        np.testing.assert_array_equal(ours[di::2, dj::2, channel[letter]], signal[di::2, dj::2])


@pytest.mark.parametrize("in_electrons", [False, True])
@pytest.mark.parametrize("cfa", [*BAYER_PATTERNS, "none"])
@pytest.mark.parametrize("shape", SIZES)
def test_process_in_one_pass_is_the_numpy_pipeline(malvar, cfa, shape, in_electrons):
    rng = np.random.default_rng(hash((cfa, shape, in_electrons)) % 2**32)
    sensor = SimpleNamespace(cfa=cfa, black_level_dn=64.0, gain_e_per_dn=2.5, saturation_e=4000.0)
    # DN from below black to well above saturation, so the highlight clip acts
    raw = rng.uniform(40.0, 2500.0, shape if cfa != "none" else (*shape, 3))
    multipliers = np.array([2.1, 1.0, 1.6])
    matrix = rng.normal(size=(3, 3))
    flat = rng.uniform(0.5, 1.0, shape)  # a lens's fall-off, divided out
    for clip in (True, False):
        for shading in (None, flat):
            ours = process(raw, sensor, multipliers, matrix, SPACE, in_electrons=in_electrons,
                           clip_highlights=clip, flat_field=shading)  # fmt: skip
            reference = numpy_process(
                malvar, raw, sensor, multipliers, matrix, in_electrons, clip, shading
            )
            close(ours, reference)
    # the clip acted: the clipped and unclipped images differ
    clipped = numpy_process(malvar, raw, sensor, multipliers, matrix, in_electrons, True)
    assert np.abs(clipped - reference).max() > 1.0


@pytest.mark.parametrize("cfa", ["GRBG", "none"])
def test_scene_light_and_grey_patch_balances_are_the_numpy_pipelines(malvar, cfa):
    rng = np.random.default_rng(7)
    shape = (11, 15) if cfa != "none" else (11, 15, 3)
    sensor = SimpleNamespace(cfa=cfa, black_level_dn=0.0, gain_e_per_dn=1.0, saturation_e=1e9)
    raw = rng.uniform(10.0, 20.0, shape)
    matrix = rng.normal(size=(3, 3))
    white = np.array([0.5, 0.8, 0.4])
    expected = numpy_process(malvar, raw, sensor, white[1] / white, matrix, False, True)
    close(process(raw, sensor, "scene-light", matrix, SPACE, light_white=white), expected)
    mask = np.zeros((11, 15), dtype=bool)
    mask[3:8, 4:9] = True
    camera = raw if cfa == "none" else library_demosaic(malvar, raw, cfa)
    patch = camera[mask].mean(axis=0)
    expected = numpy_process(malvar, raw, sensor, patch[1] / patch, matrix, False, True)
    close(process(raw, sensor, "grey-patch", matrix, SPACE, grey_mask=mask), expected)


def test_a_mosaic_too_small_to_pad_keeps_the_library(malvar):
    signal = np.random.default_rng(3).uniform(0, 1, (4, 6))
    np.testing.assert_array_equal(demosaic(signal, "BGGR"), malvar(signal, "BGGR"))


def test_a_float32_view_with_strides_is_developed_as_its_float64_copy(malvar):
    # capture develops the film's expected electrons: float32 (H, W, 3) of an (H, W, 4)
    photons = np.random.default_rng(5).uniform(0, 900, (9, 12, 4)).astype(np.float32)
    sensor = SimpleNamespace(cfa="none", black_level_dn=0.0, gain_e_per_dn=1.0, saturation_e=1e9)
    matrix = np.arange(9.0).reshape(3, 3) / 7
    view = photons[..., :3]
    expected = numpy_process(malvar, np.array(view, np.float64), sensor, np.ones(3), matrix,
                             False, False)  # fmt: skip
    close(process(view, sensor, np.ones(3), matrix, SPACE, clip_highlights=False), expected)
    mosaic = photons[..., 1]  # a strided float32 mosaic
    sensor.cfa = "GBRG"
    expected = numpy_process(malvar, np.array(mosaic, np.float64), sensor, np.ones(3), matrix,
                             False, False)  # fmt: skip
    close(process(mosaic, sensor, np.ones(3), matrix, SPACE, clip_highlights=False), expected)
    # The mosaic arrives as its float64 copy: the mosaic kernel is compiled for expose's
    # one array type whatever the caller hands process (a float32 strided signature beside
    # it cost another compile, 8 CPU s, on a fresh machine).
    from spectral.sensor.process_kernel import _develop_mosaic

    assert [str(sig[0]) for sig in _develop_mosaic.signatures] == ["array(float64, 2d, C)"]
