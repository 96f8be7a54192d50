"""The camera's development, worked out from the sensor's data before the render.

Besides the render's own photo-electrons, everything the camera pipeline needs is known
before the render: the electron matrix (:func:`~.optics.electron_matrix`), the camera RGB
of a white under the scene's light, the 3 × 3 colour matrix fitted on the ColorChecker,
the white-balance multipliers (unless a grey patch gives them) and the scale that puts the
processed image on the observer render's (:mod:`.capture`'s module text says how each is
made). :func:`plan_development` makes them, once for the capture
(:func:`~.capture.capture`) and once before the render (:func:`spectral.render` and the
progressive passes ask for it before the first tile), so that a sensor that cannot
develop the scene is refused before any work, as a located error naming the ``[sensor]``
and ``[camera]`` keys, and the ``spectral render`` options that override them, whose
values make it fail:

- a Bayer mosaic needs an image of at least 2 × 2 pixels (``cfa``, ``resolution``);
- every channel must collect photo-electrons from the scene's light: a camera channel
  blind to the light (``sensitivities``), a lens that lets none of it through
  (``lens_transmittance``), or an exposure so small that the count underflows to 0
  (``exposure_s``, ``f_number``, ``quantum_efficiency``, ``pixel_pitch_um``,
  ``radiance_scale``);
- a white under the scene's light must not collect more photo-electrons (nor photons) per
  pixel than float32 holds, the type of the film's counts and of ``NAME.photons.exr``;
- the ColorChecker's colours under ``matrix_light`` (default: the scene's light) must span
  the camera's three dimensions for a 3 × 3 matrix to be fitted (``matrix_light``,
  ``matrix_fit``): a line spectrum (``"mono:555"``) leaves one;
- the camera image at saturation (the sensor's saturation, white-balanced, through the
  matrix and the observer scale, lens shading corrected) must stay within float32 with a
  margin (:data:`HEADROOM`): too small an exposure scales its few electrons up beyond it
  (``exposure_s`` …), and so do given multipliers (``white_balance``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import SpectralError
from ..spectra.spectrum import Spectrum

FLOAT32_MAX = float(np.finfo(np.float32).max)
"""The largest finite float32, 3.40282e+38: the film's counts and every EXR hold float32."""
HEADROOM = 16.0
"""How far below :data:`FLOAT32_MAX` the camera image at saturation must stay: the
demosaic's overshoot at edges and the read noise below black reach beyond the clip
level by a few times at most."""
OPTIONS = {
    "f_number": "--f-number",
    "exposure_s": "--exposure-time",
    "radiance_scale": "--radiance-scale",
    "sensitivities": "--sensor",
    "resolution": "--resolution",
}
"""The ``spectral render`` option that overrides each key, named beside it."""
CHANNELS = ("r", "g", "b")


def scene_light(scene) -> Spectrum:
    """The scene's light as one spectrum (the sum of its lights' and emitters' spectra,
    :meth:`spectral.scene.loader.Scene.light_spectrum`): what the camera is white
    balanced and its matrix fitted under."""
    values = scene.light_spectrum()
    if not np.any(values > 0):
        raise SpectralError(
            f"{scene.source}: the scene has no light to white-balance the camera under"
        )
    return Spectrum(scene.grid, values, "relative", "scene light")


SAME_SHAPE_RTOL = 1e-9
"""Two lights whose ratio is constant to this relative tolerance are one light to the fit."""


def same_shape(a: Spectrum, b: Spectrum) -> bool:
    """Whether ``a`` and ``b`` are one spectrum up to a constant factor (to
    :data:`SAME_SHAPE_RTOL`; zero in the same bands): only a light's shape enters the fit,
    so ``matrix_light`` = the scene's light (as given, e.g. ``"cie:D65"`` for a D65 lit by
    an irradiance) fits on the scene light itself, the default's numbers bit for bit."""
    x, y = np.asarray(a.values, dtype=np.float64), np.asarray(b.values, dtype=np.float64)
    if x.shape != y.shape or not np.array_equal(x > 0, y > 0) or not np.any(y > 0):
        return False
    ratio = x[y > 0] / y[y > 0]
    return bool(np.ptp(ratio) <= SAME_SHAPE_RTOL * np.max(ratio))


@dataclass(frozen=True, eq=False)
class Development:
    """How the camera develops a render of its scene.

    - ``electrons``: (Nλ, 3) expected photo-electrons per pixel per exposure of r, g, b per
      unit of the render's spectral values (:func:`~.optics.electron_matrix`);
    - ``curves``: ``electrons`` over their peak, unitless: the camera's curves for the
      balance and the fit (energy basis: they count photons already);
    - ``light``: the scene's light (relative spectral power, :func:`~.capture.scene_light`);
    - ``white``: the camera RGB (3,) of a perfect white under ``light``, in the unit of
      ``curves`` × the light's;
    - ``matrix``: white-balanced camera RGB → XYZ (3, 3), unitless; ``fit`` its method;
    - ``scale``: the observer-scale factor, the scene's unit of Y per photo-electron;
    - ``multipliers``: the white balance (3,), green 1, unitless; None with a grey patch
      (its raw gives them);
    - ``falloff``: the optics' cos⁴θ per pixel (H, W), or None.
    """

    electrons: NDArray[np.float64]
    curves: NDArray[np.float64]
    light: Spectrum
    white: NDArray[np.float64]
    matrix: NDArray[np.float64]
    fit: str
    scale: float
    multipliers: NDArray[np.float64] | None
    falloff: NDArray[np.float64] | None


def key(table: str, name: str, value: Any = None) -> str:
    """``[table] name`` (with `` = value`` when given) and the option that overrides it."""
    said = f"[{table}] {name}" + ("" if value is None else f" = {value!r}")
    return said + (f" ({OPTIONS[name]})" if name in OPTIONS else "")


def exposure_keys(sensor, optics) -> str:
    """The keys whose product is the electrons per unit radiance, with their values."""
    keys = [
        key("camera", "exposure_s", optics.exposure_s),
        key("camera", "f_number", optics.f_number),
        key("sensor", "quantum_efficiency", sensor.quantum_efficiency),
        key("sensor", "pixel_pitch_um", sensor.pixel_pitch_um),
    ]
    if sensor.radiance_scale is not None:
        keys.append(key("sensor", "radiance_scale", sensor.radiance_scale))
    return ", ".join(keys)


def plan_development(scene, camera, space: str | None = None, fit: str | None = None):
    """The :class:`Development` of a render of ``scene`` (prepared: RGB made into spectra;
    with a ``[sensor]``) through ``camera`` into ``space`` (None: the scene's), with the
    fit ``fit`` (None: the sensor's ``matrix_fit``); a SpectralError naming the keys at
    fault when the camera cannot develop it (see the module text)."""
    from ..colorimetry.spaces import colour_space
    from .optics import CameraOptics, electron_matrix, incident_photon_weights
    from .pipeline import camera_white, fit_colour_matrix, white_balance_multipliers

    sensor = getattr(scene, "sensor", None)
    if sensor is None:
        raise SpectralError(f"{scene.source}: the render has no sensor ([sensor] or --sensor)")
    where = f"{scene.source}: "
    width, height = camera.resolution
    if sensor.cfa != "none" and min(width, height) < 2:
        raise SpectralError(
            f"{where}{key('sensor', 'cfa', sensor.cfa)}: a Bayer mosaic needs an image of at "
            f"least 2 × 2 pixels; {key('camera', 'resolution')} gives {width} × {height} "
            '(or use cfa = "none", a three-channel sensor)'
        )
    choices = sensor.processing
    fit = choices.matrix_fit if fit is None else fit
    optics = getattr(camera, "optics", None) or CameraOptics()
    light = scene_light(scene)
    electrons = electron_matrix(scene.grid, optics, sensor)
    # Per pixel, from a white whose radiance is the light as given: e⁻ of r, g, b, and the
    # photons reaching the pixel (the most of the film's four counts).
    white_e = light.values @ electrons
    photons = float(light.values @ incident_photon_weights(scene.grid, optics, sensor))
    if not (np.all(np.isfinite(white_e)) and photons <= FLOAT32_MAX):
        raise SpectralError(
            f"{where}a white under the scene's light would bring {photons:.3g} photons to "
            "a pixel, beyond the largest float32 the film and NAME.photons.exr hold "
            f"({FLOAT32_MAX:.6g}); expected a smaller exposure: {exposure_keys(sensor, optics)}"
        )
    if not np.all(white_e > 0):
        raise _no_electrons(where, scene, sensor, optics, light, white_e)
    # The electrons' own weights (curves × QE × lens × λ/(hc)) are the camera's curves
    # for the balance and the fit: on the energy basis, as they count photons already.
    curves = electrons / electrons.max()
    white = camera_white(curves, light, "energy")
    # Fitted under matrix_light (default the scene's), with the scene light's own white as
    # the reference white: the observer image is not adapted, so neither is the camera's.
    fit_light = light
    if choices.matrix_light is not None and not same_shape(choices.matrix_light, light):
        fit_light = choices.matrix_light
    try:
        matrix = fit_colour_matrix(curves, scene.grid, fit_light, fit, reference_white=light,
                                   observer=scene.settings.observer, basis="energy")  # fmt: skip
    except SpectralError as exc:
        under = "the scene's light (no matrix_light)"
        if choices.matrix_light is not None:
            under = key("sensor", "matrix_light", choices.matrix_light.name)
        raise SpectralError(
            f"{where}{key('sensor', 'matrix_fit', fit)} under {under}: {exc}"
        ) from None
    falloff = camera.cos4_falloff(width, height) if optics.cos4 else None
    # Y of the light through the film's observer over its green photo-electrons: the
    # processed white's Y is its green signal in e⁻ (see spectral.sensor.pipeline).
    space_name = space or scene.settings.space
    y = float(scene.projection(space_name).xyz(light.values)[1])
    scale = y / float(electrons[:, 1] @ light.values)
    multipliers = None
    if choices.white_balance == "scene-light":
        multipliers = white_balance_multipliers(white)
    elif choices.white_balance != "grey-patch":
        multipliers = np.asarray(choices.white_balance, dtype=np.float64)
    plan = Development(electrons, curves, light, white, matrix, fit, scale, multipliers, falloff)
    _check_camera_range(where, plan, sensor, optics, colour_space(space_name))
    return plan


def _no_electrons(where, scene, sensor, optics, light, white_e) -> SpectralError:
    """Why a channel of the camera collects nothing from the scene's light, by key."""
    from .sensitivities import photon_quantum_efficiency

    c = int(np.argmin(white_e > 0))
    channel = CHANNELS[c]
    bare = light.values @ photon_quantum_efficiency(sensor.sensitivities)
    if not bare[c] > 0:
        return SpectralError(
            f"{where}{key('sensor', 'sensitivities', sensor.sensitivities.name)}: the "
            f"camera's {channel} channel sees none of the scene's light (its curve is 0 "
            "wherever the light has power): nothing to white-balance; expected a light that "
            "every channel sees"
        )
    lens = optics.transmittance_on(scene.grid)
    if not (light.values * lens) @ photon_quantum_efficiency(sensor.sensitivities)[:, c] > 0:
        return SpectralError(
            f"{where}{key('camera', 'lens_transmittance', optics.transmittance.name)}: the "
            f"lens lets none of the scene's light through to the camera's {channel} channel; "
            "expected a transmittance above 0 where the channel sees the light"
        )
    return SpectralError(
        f"{where}the camera's {channel} channel collects {white_e[c]:.3g} photo-electrons "
        "per pixel from a white under the scene's light (the count underflows); expected a "
        f"larger exposure: {exposure_keys(sensor, optics)}"
    )


def _check_camera_range(where, plan: Development, sensor, optics, space) -> None:
    """Refuse a development whose camera image at saturation leaves float32 (with
    :data:`HEADROOM`), naming the white balance when given multipliers make it so, else
    the exposure."""
    to_space = space.matrix_from_xyz @ plan.matrix * plan.scale
    reach = sensor.saturation_e * float(np.abs(to_space).sum(axis=1).max())
    if plan.falloff is not None:
        reach /= float(plan.falloff.min())  # the lens shading correction divides by it
    balanced = reach * (1.0 if plan.multipliers is None else float(plan.multipliers.max()))
    if balanced * HEADROOM <= FLOAT32_MAX:
        return
    beyond = f"beyond the float32 the camera's EXR holds ({FLOAT32_MAX:.6g}, with a margin)"
    given = sensor.processing.white_balance
    if not isinstance(given, str) and reach * HEADROOM <= FLOAT32_MAX:
        raise SpectralError(
            f"{where}{key('sensor', 'white_balance', list(given))}: the camera image would "
            f"reach {balanced:.3g} at saturation ({sensor.saturation_e:.6g} e⁻), {beyond}; "
            "expected multipliers nearer 1"
        )
    raise SpectralError(
        f"{where}the exposure collects {plan.scale**-1:.3g} photo-electrons per unit of "
        "the observer's Y: the camera image, on the observer render's scale, would reach "
        f"{balanced:.3g} at saturation ({sensor.saturation_e:.6g} e⁻), {beyond}; expected "
        f"a larger exposure: {exposure_keys(sensor, optics)}"
    )
