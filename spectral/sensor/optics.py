"""Camera optics: scene radiance → image-plane irradiance → photons and electrons per pixel.

``[camera]`` keys read here (:func:`parse_optics`): ``f_number = 4``, ``exposure_s = 1/60``
(seconds), ``lens_transmittance = SPECTRUM`` (a reflectance-like factor in [0, 1]: a name
or CSV as materials take them; default 1) and ``cos4 = false``.

The chain, per pixel and wavelength band (λ in nm on the grid, Δλ its step):

- image-plane irradiance of a thin lens focused at infinity, on axis:
  E(λ) = π · L(λ) · T(λ) / (4 N²)   [W·m⁻²·nm⁻¹ from L in W·sr⁻¹·m⁻²·nm⁻¹];
- photons per pixel per exposure in the band:
  n(λ) = E(λ) · A_pixel · t · Δλ / q(λ),  q(λ) = h c / λ  (λ in metres at that boundary,
  :func:`spectral.units.photon_energy_j`); Δλ is the grid step for every sample, the
  rectangle rule Σ v·Δλ that :meth:`Spectrum.integrate` and the colorimetry use;
- expected photo-electrons per channel: e_c = Σ_λ n(λ) · QE · s_c(λ), with s_c the
  sensor's peak-normalised photon-basis curves (:mod:`spectral.sensor.sensitivities`).

Everything is linear in L, so a render's radiance (…, Nλ) times one (Nλ, 3) matrix
(:func:`electron_matrix`) gives the expected electrons: the sensor is one more projection.
Off axis, the optional cos⁴θ fall-off (:meth:`spectral.scene.camera.Camera.cos4_falloff`:
the angle of the camera's own rays) multiplies the image.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import SpectralError
from ..spectra.spectrum import Extrapolation, Spectrum, WavelengthGrid
from ..units import photon_energy_j

if TYPE_CHECKING:
    from ..validate import Table
    from .parameters import Sensor

OPTICS_KEYS = ("f_number", "exposure_s", "lens_transmittance", "cos4")
"""The ``[camera]`` keys of the camera's optics."""
MIN_F_NUMBER = 0.5
"""The fastest lens in air: N = 1 / (2 NA) with the numerical aperture NA = sin θ ≤ 1."""
MAX_F_NUMBER = 1e4
"""The slowest f-number taken (pinhole cameras work near f/200–f/1000): π / (4 N²) stays
above 7.8e-9, where it would otherwise fall to 0 or overflow N² (N ≥ 1.3e154)."""


def optics_problem(name: str, value: Any) -> str | None:
    """What is wrong with ``value`` for the :class:`CameraOptics` number ``name``
    (``f_number`` or ``exposure_s``; None: nothing)."""
    number = isinstance(value, int | float) and not isinstance(value, bool)
    if not (number and math.isfinite(value)):
        return f"expected a finite number, found {value!r}"
    if name == "f_number" and not MIN_F_NUMBER <= value <= MAX_F_NUMBER:
        return f"expected an f-number from {MIN_F_NUMBER:g} to {MAX_F_NUMBER:g}, found {value:g}"
    if value <= 0:
        return f"expected a number > 0, found {value:g}"
    return None


@dataclass(frozen=True, eq=False)
class CameraOptics:
    """A camera's lens and shutter.

    - ``f_number``: N = focal length / aperture diameter (unitless,
      :data:`MIN_F_NUMBER` to :data:`MAX_F_NUMBER`);
    - ``exposure_s``: shutter time t, seconds (> 0);
    - ``transmittance``: the lens's spectral transmittance T(λ) in [0, 1] on the scene's
      grid (None: 1 at every wavelength);
    - ``cos4``: apply the cos⁴θ off-axis fall-off of image irradiance (θ: the angle of a
      pixel's ray to the optical axis).
    """

    f_number: float = 4.0
    exposure_s: float = 1 / 60
    transmittance: Spectrum | None = None
    cos4: bool = False

    def __post_init__(self) -> None:
        for name in ("f_number", "exposure_s"):
            problem = optics_problem(name, getattr(self, name))
            if problem:
                raise SpectralError(f"camera optics: {name}: {problem}")
        if self.transmittance is not None:
            self.transmittance.check_reflectance("camera optics: transmittance")

    def transmittance_on(self, grid: WavelengthGrid) -> NDArray[np.float64]:
        """T(λ) on ``grid``, (Nλ,), unitless (ones without a lens transmittance)."""
        if self.transmittance is None:
            return np.ones(grid.count)
        if self.transmittance.grid != grid:
            raise SpectralError(
                f"camera optics: the lens transmittance is on {self.transmittance.grid}, "
                f"the radiance on {grid}; resample it first"
            )
        return self.transmittance.values


def irradiance_factor(grid: WavelengthGrid, optics: CameraOptics) -> NDArray[np.float64]:
    """π T(λ) / (4 N²) per band, (Nλ,), sr: image-plane irradiance per unit radiance."""
    return math.pi * optics.transmittance_on(grid) / (4.0 * optics.f_number**2)


def _per_band(values: ArrayLike, grid: WavelengthGrid) -> NDArray[np.float64]:
    out = np.asarray(values, dtype=np.float64)
    if out.shape[-1:] != (grid.count,):
        raise SpectralError(
            f"radiance: expected {grid.count} bands on the last axis ({grid}), found "
            f"shape {out.shape}"
        )
    return out


def image_irradiance(
    radiance: ArrayLike, grid: WavelengthGrid, optics: CameraOptics
) -> NDArray[np.float64]:
    """Image-plane spectral irradiance E = π L T / (4 N²), W·m⁻²·nm⁻¹, from scene spectral
    radiance L (…, Nλ) in W·sr⁻¹·m⁻²·nm⁻¹ (on axis: no cos⁴θ)."""
    return _per_band(radiance, grid) * irradiance_factor(grid, optics)


def band_photon_weights(
    grid: WavelengthGrid, optics: CameraOptics, pixel_area_m2: float
) -> NDArray[np.float64]:
    """Photons per pixel per exposure per band for a radiance of 1 W·sr⁻¹·m⁻²·nm⁻¹ in that
    band, (Nλ,): π T / (4 N²) · A_pixel · t · Δλ / (h c / λ). The one place photons are
    counted."""
    if not (math.isfinite(pixel_area_m2) and pixel_area_m2 > 0):
        raise SpectralError(f"pixel area {pixel_area_m2!r} m²: expected a number > 0")
    energy_j = pixel_area_m2 * optics.exposure_s * grid.step * irradiance_factor(grid, optics)
    return energy_j / photon_energy_j(grid.wavelengths)


def photons_per_band(
    radiance: ArrayLike, grid: WavelengthGrid, optics: CameraOptics, pixel_area_m2: float
) -> NDArray[np.float64]:
    """Photons per pixel per exposure in each band, (…, Nλ), from spectral radiance
    (…, Nλ) in W·sr⁻¹·m⁻²·nm⁻¹: E · A_pixel · t · Δλ · λ / (h c) (pixel area in m²)."""
    return _per_band(radiance, grid) * band_photon_weights(grid, optics, pixel_area_m2)


def _radiance_unit(sensor: Sensor) -> float:
    """W·sr⁻¹·m⁻²·nm⁻¹ per unit of the render's radiance: the classic flavour's
    ``radiance_scale``, 1 in the physical flavour."""
    return 1.0 if sensor.radiance_scale is None else sensor.radiance_scale


def incident_photon_weights(
    grid: WavelengthGrid, optics: CameraOptics, sensor: Sensor
) -> NDArray[np.float64]:
    """(Nλ,) weights w: ``radiance @ w`` is the photons reaching one pixel per exposure,
    all bands together, for the render's radiance (…, Nλ) in the scene's unit (times
    ``sensor.radiance_scale`` in the classic flavour)."""
    return band_photon_weights(grid, optics, sensor.pixel_area_m2) * _radiance_unit(sensor)


def electron_matrix(
    grid: WavelengthGrid, optics: CameraOptics, sensor: Sensor
) -> NDArray[np.float64]:
    """(Nλ, 3) matrix M: ``radiance @ M`` is the expected photo-electrons per pixel per
    channel (r, g, b) per exposure, M[λ, c] = w(λ) · QE · s_c(λ) with s_c the curves as
    photon-basis shapes (:func:`~.sensitivities.photon_quantum_efficiency`) and w from
    :func:`incident_photon_weights` (dark current not included: it is added at exposure,
    :func:`spectral.sensor.raw.expose`)."""
    curves = sensor.sensitivities
    if curves.grid != grid:
        raise SpectralError(
            f"sensor {curves.name!r}: its sensitivities are on {curves.grid}, the radiance "
            f"on {grid}; load them on the render's grid"
        )
    from .sensitivities import photon_quantum_efficiency

    weights = incident_photon_weights(grid, optics, sensor)
    # The curves' basis (photon or energy) is decided in sensitivities.CURVE_BASIS.
    return weights[:, None] * sensor.quantum_efficiency * photon_quantum_efficiency(curves)


def parse_optics(
    t: Table, grid: WavelengthGrid | None, base_dir: Path | None, extrapolate: Extrapolation
) -> CameraOptics | None:
    """The optics keys of the ``[camera]`` table ``t`` (see the module text); None when it
    has none of them. ``grid`` is the scene's (a lens transmittance is resolved on it)."""
    from ..spectra.library import resolve
    from ..validate import boolean

    t.used.update(OPTICS_KEYS)  # optional but known: typos get suggestions
    if not any(t.has(key) for key in OPTICS_KEYS):
        return None
    defaults = CameraOptics()
    f_number = t.number("f_number", defaults.f_number, positive=True)
    problem = optics_problem("f_number", f_number)
    if problem:
        raise t.error("f_number", problem)
    exposure = t.number("exposure_s", defaults.exposure_s, positive=True)
    cos4 = boolean(t, "cos4", False)
    transmittance = None
    raw: Any = t.raw("lens_transmittance")
    if raw is not None:
        if not isinstance(raw, str):
            raise t.error("lens_transmittance", f"expected a spectrum name or CSV, found {raw!r}")
        if grid is None:
            raise t.error("lens_transmittance", "needs the scene's wavelength grid")
        try:
            transmittance = resolve(raw, grid, "reflectance", base_dir, extrapolate)
        except SpectralError as exc:
            raise t.error("lens_transmittance", f"{exc} (a transmittance in [0, 1])") from None
    return CameraOptics(f_number, exposure, transmittance, cos4)
