"""The camera's files of a render with a sensor, beside the observer's.

For ``--out NAME.exr``:

- ``NAME.raw.exr``: the raw in digital numbers (DN, the black level included), float32:
  one channel named for the colour filter array (e.g. ``RGGB``, the mosaic as the sensor
  reads it out), or ``R``, ``G``, ``B`` for a three-channel sensor (``cfa = "none"``);
  the sensor's and the optics' parameters, the noise's seed, whether noise was drawn and
  the share of saturated samples (with an exposure time that avoids them) in the header
  (:func:`sensor_attributes`, in every camera file);
- ``NAME.photons.exr``: ``photons.R``, ``photons.G``, ``photons.B``, the expected
  photo-electrons per pixel per exposure of each channel (the detected photons: QE and
  the filters applied, before noise, dark current and clipping), and ``photons.total``,
  the photons reaching the pixel per exposure summed over the grid (before the filters
  and QE); its ``spectralUnits`` attribute says so;
- ``NAME.camera.exr``: the camera pipeline's processed image (linear RGB of the render's
  space, on the observer render's scale: :mod:`spectral.sensor.capture`), with object ids,
  so ``spectral compare`` sets it against the observer render; with ``--png FILE.png``
  also ``FILE.camera.png``, its preview at the render preview's settings.

Every number is written as its exact decimal text (``repr``), since EXR float attributes
hold 32 bits; ``sensorAdcBits`` is an int.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..files import OutputSet
from .exr import write_channels_exr, write_rgb_exr

CAMERA_SUFFIXES = {"raw": ".raw.exr", "photons": ".photons.exr", "camera": ".camera.exr"}
PHOTON_UNITS = (
    "photons.R, photons.G, photons.B: expected photo-electrons per pixel per exposure "
    "(detected photons: filters and QE applied; before noise, dark current and clipping); "
    "photons.total: photons reaching the pixel per exposure, summed over the grid"
)
RAW_UNITS = "DN (digital numbers, black level included)"


def camera_outputs(out: Path, png: Path | None = None) -> dict[str, Path]:
    """The camera's files of the render ``out`` = ``NAME.exr``: ``raw``, ``photons``,
    ``camera`` (``NAME.raw.exr``, …), and ``preview`` (``FILE.camera.png``) with ``png``."""
    stem = out.with_suffix("")
    found = {key: stem.with_name(stem.name + suffix) for key, suffix in CAMERA_SUFFIXES.items()}
    if png is not None:
        found["preview"] = png.with_name(f"{png.stem}.camera{png.suffix}")
    return found


def declare_camera_outputs(outputs: OutputSet, out: Path, png: Path | None = None):
    """Declare :func:`camera_outputs` in ``outputs`` (checked now); return them."""
    targets = camera_outputs(out, png)
    for key, target in targets.items():
        suffix = ".png" if key == "preview" else ".exr"
        outputs.file(target, f"--out (camera {key})", (suffix,))
    return targets


def _number(value) -> str:
    return repr(float(value))


def sensor_attributes(result, capture) -> dict[str, str | int]:
    """The raw's header attributes: the camera (its curves' name and source), every sensor
    parameter, the optics, the noise's seed and whether noise was drawn."""
    from ..sensor.optics import CameraOptics

    sensor = result.scene.sensor
    optics = getattr(result.camera, "optics", None) or CameraOptics()
    found: dict[str, str | int] = {
        "sensorCamera": str(sensor.sensitivities.name),
        "sensorSensitivitiesSource": str(sensor.sensitivities.source),
        "sensorQuantumEfficiency": _number(sensor.quantum_efficiency),
        "sensorPixelPitchUm": _number(sensor.pixel_pitch_um),
        "sensorFullWellE": _number(sensor.full_well_e),
        "sensorReadNoiseE": _number(sensor.read_noise_e),
        "sensorDarkCurrentEPerS": _number(sensor.dark_current_e_per_s),
        "sensorAdcBits": int(sensor.adc_bits),
        "sensorGainEPerDn": _number(sensor.gain_e_per_dn),
        "sensorBlackLevelDn": _number(sensor.black_level_dn),
        "sensorCfa": str(sensor.cfa),
        "cameraFNumber": _number(optics.f_number),
        "cameraExposureS": _number(optics.exposure_s),
        "cameraCos4": "on" if optics.cos4 else "off",
        "sensorSeed": str(capture.seed),
        "sensorNoise": "on" if capture.noise else "off",
        "sensorSaturatedShare": _number(capture.saturated_share),
    }
    if capture.suggested_exposure_s is not None:
        found["sensorSuggestedExposureS"] = _number(capture.suggested_exposure_s)
    if sensor.radiance_scale is not None:
        found["sensorRadianceScale"] = _number(sensor.radiance_scale)
    return found


def write_camera_outputs(result, capture, targets: dict[str, Path], attributes, display=None):
    """Write the camera's files (``targets`` from :func:`camera_outputs`) of ``result`` and
    its ``capture``; ``attributes``: the render's own (scene, grid, …), in every header;
    ``display`` (the render preview's) for the camera preview. Returns the files written."""
    from .png import write_png

    ids = {"object_id": result.object_id,
           "object_names": [obj.label for obj in result.scene.objects]}  # fmt: skip
    raw = capture.raw_dn
    cfa = result.scene.sensor.cfa
    planes = {c: raw[..., i] for i, c in enumerate("RGB")} if raw.ndim == 3 else {cfa: raw}
    # The render's attributes (scene, grid, lights, flavour), the sensor's, and per file
    # what its values are.
    common = {**attributes, "spectralPath": "sensor", **sensor_attributes(result, capture)}
    header = {**common, "spectralModel": "camera raw", "spectralUnits": RAW_UNITS}
    write_channels_exr(targets["raw"], planes, header, **ids)
    photons = {f"photons.{c}": capture.expected_e[..., i] for i, c in enumerate("RGB")}
    photons["photons.total"] = capture.incident_photons
    header = {**common, "spectralModel": "camera photons", "spectralUnits": PHOTON_UNITS}
    write_channels_exr(targets["photons"], photons, header, **ids)
    choices = result.scene.sensor.processing
    light = choices.matrix_light
    matrix_light = "the scene light" if light is None else repr(light.name)
    if choices.white_patch is not None:
        common = {**common, "cameraWhitePatch": choices.white_patch}
    processed = {
        **common,
        "spectralModel": "camera",
        "cameraWhiteBalance": " ".join(_number(v) for v in capture.white_balance),
        "cameraColourMatrix": " ".join(_number(v) for v in np.ravel(capture.colour_matrix)),
        "cameraColourMatrixFit": f"{capture.fit}, ColorChecker under {matrix_light}",
        "cameraMatrixLight": matrix_light,
        "cameraWhiteBalanceMode": choices.white_balance_text,
        "cameraDemosaic": "none (three-channel sensor)" if cfa == "none" else choices.demosaic,
        "cameraScale": _number(capture.scale),
    }
    write_rgb_exr(targets["camera"], capture.processed, result.space, processed, **ids)
    files = [targets["raw"], targets["photons"], targets["camera"]]
    if "preview" in targets and display is not None:
        look = {"tone": display.tone, "adaptation": display.adaptation}
        write_png(targets["preview"], capture.processed, result.space, display.exposure_ev, **look)
        files.append(targets["preview"])
    return files
