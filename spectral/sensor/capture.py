"""A render's camera capture: the film's expected photo-electrons → raw → processed image.

The film (:mod:`spectral.renderer.film`) leaves a render with ``photons`` (H, W, 4): per
pixel and exposure, the expected photo-electrons of the sensor's r, g, b channels and the
photons reaching the pixel. :func:`capture` takes it on through the sensor:

1. the colour filter array keeps one channel per pixel (:func:`~.raw.mosaic`; all three
   with ``cfa = "none"``);
2. exposure: shot noise, dark current, read noise, full-well clipping and quantisation to
   digital numbers (:func:`~.raw.expose`; ``noise=False``: the expectation, still clipped
   and quantised as it does);
3. the camera's own pipeline (:func:`~.pipeline.process`), as the sensor's
   :class:`~.processing.Processing` (``[sensor]`` keys) says: demosaic (Malvar 2004 by
   default), white balance (by default from the scene's light: the camera RGB of a
   perfect white under it; or a grey patch's raw signal, or given multipliers),
   highlight clipping, the 3 × 3 matrix from white-balanced camera RGB to XYZ fitted on
   the ColorChecker under ``matrix_light`` (default the scene's light) against the scene's
   observer (least squares by default), with the scene light's white as the reference
   white (under the scene's light nothing is adapted: the observer render is not adapted
   either), then the output space.

The white balance and the fit see the camera as its electrons do: their curves are the
columns of :func:`~.optics.electron_matrix` (the sensor's curves × QE × the lens
transmittance × the photon count's λ / (h c)), so a white stays neutral behind a
coloured lens.

Saturation: the share of raw samples whose mean reaches the sensor's saturation (the full
well or the converter's top code, :attr:`~.parameters.Sensor.saturation_e`) or that read
the top code is :attr:`Capture.saturated_share`; when it is not 0,
:attr:`Capture.suggested_exposure_s` is the exposure time that puts the 99.9th percentile
of the samples' means at the saturation level.

With ``[camera] cos4 = true`` the film's cos⁴θ fall-off is divided out before the demosaic
(lens shading correction, as raw converters apply a lens profile), so the fall-off is not
counted as a camera-vs-eye difference; the raw keeps it.

The processed image is put on the observer render's scale: × Y / g of the scene light
(Y: the film's observer luminance, g: the sensor's green photo-electrons), so a perfect
white under the scene light has the luminance the observer render gives it, and
``spectral compare`` of the camera image against the observer image is a ΔE between two
answers to the same scene, not between two exposures.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import SpectralError

BAND_OVERLAP = 8
"""Rows of raw each band of the processing reads beyond its own on either side (even: the
Bayer phase is kept; beyond the demosaic's reach, so every band's own rows come out as
from the whole image)."""
DEFAULT_FIT = "least-squares"
"""The colour matrix's fit (see :func:`spectral.sensor.pipeline.fit_colour_matrix`)."""
SATURATION_PERCENTILE = 99.9
"""The percentile of the raw samples' means that the suggested exposure puts at the
saturation level."""


@dataclass(frozen=True, eq=False)
class Capture:
    """What the camera made of a render.

    - ``raw_dn``: the raw in digital numbers, (H, W) behind a Bayer CFA, (H, W, 3) without;
    - ``expected_e``: expected photo-electrons per pixel, (H, W, 3), before noise and
      clipping (the film's detected photons per exposure, r, g, b);
    - ``incident_photons``: photons reaching each pixel per exposure over the grid (H, W);
    - ``processed``: the camera pipeline's image (H, W, 3), linear in the render's space,
      on the observer render's scale (see the module text);
    - ``seed``: the noise's seed; ``noise``: whether noise was drawn;
    - ``white_balance``: the multipliers (3,), green 1; ``colour_matrix``: white-balanced
      camera RGB → XYZ (3, 3); ``fit``: how it was fitted; ``scale``: the observer-scale
      factor (scene unit per photo-electron);
    - ``saturated_share``: the share (0–1) of raw samples at saturation (module text);
      ``suggested_exposure_s``: an exposure time (s) that avoids it (None when nothing
      saturates);
    - ``matrix_only``: the expected electrons (no mosaic, no noise, no clipping) through
      the same balance, matrix and scale (H, W, 3): what the matrix alone makes of the
      scene, so the camera-vs-eye ΔE can be split into the matrix's share and the
      demosaic's and noise's.
    """

    raw_dn: NDArray[np.float64]
    expected_e: NDArray[np.float32]
    incident_photons: NDArray[np.float32]
    processed: NDArray[np.float64]
    seed: int
    noise: bool
    white_balance: NDArray[np.float64]
    colour_matrix: NDArray[np.float64]
    fit: str
    scale: float
    saturated_share: float = 0.0
    suggested_exposure_s: float | None = None
    matrix_only: NDArray[np.float64] | None = None


def capture(result, noise: bool = True, seed: int | None = None, fit: str | None = None):
    """The :class:`Capture` of ``result`` (a render of a scene with a ``[sensor]``), with
    noise drawn from ``seed`` (default: the render's camera seed, ``[camera] seed`` /
    ``--seed``) unless ``noise`` is False; the pipeline's choices are the sensor's
    :class:`~.processing.Processing` (``fit`` overrides its ``matrix_fit``)."""
    from dataclasses import replace

    from .development import exposure_keys, plan_development
    from .optics import CameraOptics
    from .pipeline import process, white_balance_multipliers
    from .raw import expose, mosaic

    scene, camera = result.scene, result.camera
    sensor = getattr(scene, "sensor", None)
    if sensor is None or result.photons is None:
        raise SpectralError(f"{scene.source}: the render has no sensor ([sensor] or --sensor)")
    plan = plan_development(scene, camera, result.space.name, fit)
    seed = camera.seed if seed is None else seed
    optics = getattr(camera, "optics", None) or CameraOptics()
    counted = np.isfinite(result.photons)
    if not counted.all():  # the film's float32 counts overflowed on a bright surface
        raise SpectralError(
            f"{scene.source}: {int(counted.size - np.count_nonzero(counted))} of the film's "
            "photo-electron and photon counts overflow float32; expected a smaller "
            f"exposure: {exposure_keys(sensor, optics)}"
        )
    expected = result.photons[..., :3]
    mosaiced = mosaic(expected, sensor.cfa)
    raw = expose(mosaiced, sensor, optics.exposure_s, seed, noise=noise)
    falloff = plan.falloff
    multipliers = plan.multipliers
    if multipliers is None:  # a grey patch: the balance comes from its raw
        patch = sensor.processing.white_patch
        mask = white_patch_mask(result, patch)
        try:
            grey = grey_patch_raw_white(raw, mask, sensor, falloff)
        except SpectralError as exc:
            raise SpectralError(
                f"{scene.source}: [sensor] white_patch = {patch!r}: {exc}"
            ) from None
        multipliers = white_balance_multipliers(grey)
    # The scale rides on the matrix (it applies after the clip): no pass of its own.
    matrix, scale = plan.matrix, plan.scale
    scaled = matrix * scale
    processed = _process_in_bands(raw, sensor, scaled, result.space, multipliers, falloff,
                                  sensor.processing.demosaic)  # fmt: skip
    ideal = replace(sensor, cfa="none", black_level_dn=0.0, gain_e_per_dn=1.0)
    matrix_only = process(expected, ideal, multipliers, scaled, result.space,
                          clip_highlights=False, flat_field=falloff)  # fmt: skip
    share, suggested = saturation(mosaiced, raw, sensor, optics.exposure_s)
    return Capture(
        np.asarray(raw, dtype=np.float64), expected, result.photons[..., 3],
        processed, int(seed), bool(noise), multipliers, matrix,
        plan.fit, scale, share, suggested, matrix_only,
    )  # fmt: skip


def white_patch_mask(result, material: str) -> NDArray[np.bool_]:
    """The pixels (H, W) of the objects whose material is called ``material``, without the
    pixels at the patch's border (the 4-neighbours of another object: an edge pixel's
    camera samples mix the patch with what lies beside it), unless that leaves none."""
    scene = result.scene
    index = [i for i, m in enumerate(scene.materials) if m.name == material]
    ids = [k for k, obj in enumerate(scene.objects) if obj.material in index]
    mask = np.isin(result.object_id, ids)
    inner = mask.copy()
    inner[1:] &= mask[:-1]
    inner[:-1] &= mask[1:]
    inner[:, 1:] &= mask[:, :-1]
    inner[:, :-1] &= mask[:, 1:]
    if not mask.any():
        raise SpectralError(
            f"{scene.source}: [sensor]: key 'white_patch': no pixel of the image shows the "
            f"material {material!r}; expected an object with it in view for the grey-patch "
            "white balance"
        )
    return inner if inner.any() else mask


def grey_patch_raw_white(raw_dn, mask, sensor, flat_field=None) -> NDArray[np.float64]:
    """The grey patch's camera r, g, b (3,), e⁻ above black: the mean signal of each filter
    colour's raw samples inside ``mask`` (H, W) (with ``cfa = "none"``, each channel's mean
    over the mask), the ``flat_field`` (H, W) divided out first as the pipeline does."""
    from .pipeline import linearise
    from .raw import cfa_channels

    signal = linearise(raw_dn, sensor.black_level_dn, sensor.gain_e_per_dn)
    if flat_field is not None:
        signal /= flat_field if signal.ndim == 2 else flat_field[..., None]
    if signal.ndim == 3:
        return signal[mask].mean(axis=0)
    channel = cfa_channels(sensor.cfa, *mask.shape)
    white = np.zeros(3)
    for c in range(3):
        where = mask & (channel == c)
        if not where.any():
            raise SpectralError(
                f"white patch: no {'rgb'[c]} sample among its {int(mask.sum())} pixels; "
                "expected a patch of at least 2 × 2 pixels"
            )
        white[c] = signal[where].mean()
    return white


def saturation(expected_e, raw_dn, sensor, exposure_s: float) -> tuple[float, float | None]:
    """The share (0–1) of raw samples at saturation, and an exposure time (s) that avoids
    it (None when none saturates): ``expected_e`` the expected photo-electrons behind the
    CFA (the raw's shape), ``raw_dn`` the raw (DN), ``exposure_s`` its exposure (s). A
    sample saturates when its mean (with dark current) reaches
    :attr:`~.parameters.Sensor.saturation_e` or its raw reads the top code; with
    ``cfa = "none"`` a pixel counts when any channel does."""
    mean = np.asarray(expected_e, dtype=np.float64) + sensor.dark_current_e_per_s * exposure_s
    level = sensor.saturation_e
    hit = (mean >= level) | (np.asarray(raw_dn) >= sensor.white_level_dn)
    if hit.ndim == 3:
        hit, mean = hit.any(axis=-1), mean.max(axis=-1)
    share = float(hit.mean()) if hit.size else 0.0
    if share == 0.0:
        return 0.0, None
    # Everything is linear in the exposure time (dark current too).
    top = float(np.percentile(mean, SATURATION_PERCENTILE))
    if not top >= level:  # fewer than 0.1 % of the samples: highlights, no suggestion
        return share, None
    suggested = exposure_s * level / top
    digits = 10.0 ** (np.floor(np.log10(suggested)) - 1)  # two significant digits, down
    return share, float(np.floor(suggested / digits * (1 + 1e-12)) * digits)


def _process_in_bands(raw, sensor, matrix, space, multipliers, flat_field=None,
                      demosaic_method: str = "malvar2004") -> NDArray[np.float64]:  # fmt: skip
    """:func:`~.pipeline.process` of ``raw`` (white balance by the ``multipliers`` (3,),
    values in electrons, ``flat_field`` (H, W) divided out or None, ``demosaic_method``),
    in bands of rows on a thread per core: demosaicing
    (scipy's convolutions) releases the GIL, and each band reads :data:`BAND_OVERLAP`
    rows of its neighbours, so the image equals the whole image's processing. When the
    pipeline's compiled pass applies (:func:`~.pipeline.develops_in_one_pass`), one band:
    the pass has numba's threads."""
    from concurrent.futures import ThreadPoolExecutor

    from ..backend import tile_threads
    from .pipeline import develops_in_one_pass, process

    height = raw.shape[0]
    workers = min(tile_threads(), max(1, height // (8 * BAND_OVERLAP)))
    if develops_in_one_pass(raw.shape, sensor.cfa, demosaic_method):
        workers = 1  # the compiled pass runs on numba's threads over the whole image
    step = -(-height // workers)
    step += step % 2  # even band starts keep the Bayer phase
    starts = range(0, height, step)

    def band(r0: int) -> NDArray[np.float64]:
        lo, hi = max(0, r0 - BAND_OVERLAP), min(height, r0 + step + BAND_OVERLAP)
        shading = None if flat_field is None else flat_field[lo:hi]
        out = process(raw[lo:hi], sensor, multipliers, matrix, space, in_electrons=True,
                      flat_field=shading, demosaic_method=demosaic_method)  # fmt: skip
        return out[r0 - lo : r0 - lo + min(step, height - r0)]

    if workers == 1:
        return band(0)
    with ThreadPoolExecutor(workers, "spectral-camera") as pool:
        return np.concatenate(list(pool.map(band, starts)))
