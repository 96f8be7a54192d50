"""Camera characterisation: a camera's response to the ColorChecker under a light, and the
3 × 3 matrix from its white-balanced RGB to CIE XYZ fitted on the 24 patches.

Conventions (one place each):

- **Camera response** of spectral values v(λ) (…, Nλ) through curves s_c(λ) (Nλ, 3):
  Σ_λ v(λ) · b(λ) · s_c(λ) · Δλ, with b(λ) = λ (nm) on the photon basis (the curves weight
  photon counts, q = h c / λ per photon: b = q(1 nm) / q(λ), from the optics' own
  :func:`spectral.units.photon_energy_j`) or b = 1 on the energy basis (the curves weight
  spectral energy, as colour-science's ``matrix_idt`` and ``sd_to_XYZ`` do). Every
  function's ``basis`` defaults to :data:`spectral.sensor.sensitivities.CURVE_BASIS`,
  the one place the curves' basis is decided (read at each call). The result is
  proportional to the photo-electrons; white balance and the fits below divide the scale out.
- **White-balanced camera RGB** for the fit: the response divided by the response to the
  perfect white under the same light, so the white is (1, 1, 1). (``process`` balances
  with green = 1 multipliers; that differs from this only by the white's green response,
  one scale that the linear matrix carries through.)
- **Targets**: CIE XYZ of the patches under the light (the perfect white has Y = 1),
  adapted by CAT02 (colour-science's von Kries-type ``chromatic_adaptation``, complete)
  from the light's white to the *reference white* (default: CIE D65 on the same grid), as
  a camera that is white balanced shows a scene. Under D65 itself nothing is adapted.
- **Fits** (``method``): ``"least-squares"`` — plain linear least squares in XYZ over the
  24 patches, no constraint (colour-science's ``matrix_colour_correction``, Cheung 2004,
  3 terms, gives the same matrix); ``"white-preserving"`` — least squares under the
  constraint that (1, 1, 1) maps to the reference white exactly (Lagrange multipliers);
  ``"idt"`` — colour-science's ``matrix_idt`` with its defaults (RAW to ACES v1: BFGS on
  the CIE L*a*b* distance of the patches against the ACES white, white-preserving, CAT02
  to that white), given the 24 patches as training data and curves pre-balanced under the
  light (see :func:`fit_colour_matrix`), converted ACES2065-1 → XYZ and adapted (CAT02)
  from the ACES white to the reference white.
- **ΔE** (:func:`patch_delta_e`): CIE 2000 in L*a*b* against the reference white, camera
  (white-balanced, matrix) against the observer's adapted XYZ.

Under these conventions a Nikon 5100 (colour-science's NPL curves, energy basis, CIE 1931,
400–700 nm at 5 nm) with the least-squares matrix fitted under D65 has mean ΔE 2000 0.99 /
max 2.77 under D65 and 3.24 / 9.25 under illuminant A on the Ohta chart (the scenes'
patches), 1.01 / 2.52 and 3.18 / 8.86 on colour-science's "BabelColor Average" chart —
the issue's 1.0 and 3.2 (max 8.9).
"""

from __future__ import annotations

from functools import lru_cache
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..colorimetry.observer import cmfs
from ..colour_science import colour, quiet
from ..errors import SpectralError, suggest
from ..spectra.spectrum import Spectrum, WavelengthGrid
from ..units import photon_energy_j
from . import sensitivities as _curves

Basis = Literal["photon", "energy"]
FitMethod = Literal["least-squares", "white-preserving", "idt"]

BASES = ("photon", "energy")
FIT_METHODS = ("least-squares", "white-preserving", "idt")
DEFAULT_CHART = "ColorChecker N Ohta"
"""The chart the scenes' ``colorchecker:N`` patches use (N. Ohta's measurements)."""
ADAPTATION_TRANSFORM = "CAT02"
"""The von Kries-type transform from a light's white to the reference white."""
CHART_SPAN_RTOL = 1e-6
"""The smallest extent of the chart's white-balanced camera RGB along any axis, relative to
the largest, that a fit takes: daylight, A and fluorescent lights give 0.1; a line
spectrum's patches all lie on the grey axis (1e-16), a two-line spectrum's on a plane."""


def _check_choice(value: str, choices: tuple[str, ...], what: str) -> str:
    if value not in choices:
        raise SpectralError(
            f"{what} {value!r}{suggest(value, choices)}; expected one of {', '.join(choices)}"
        )
    return value


def _check_sensitivities(values: ArrayLike, grid: WavelengthGrid) -> NDArray[np.float64]:
    s = np.asarray(values, dtype=np.float64)
    if s.shape != (grid.count, 3):
        raise SpectralError(
            f"camera sensitivities of shape {s.shape}: expected ({grid.count}, 3), r, g, b "
            f"on the grid {grid}"
        )
    if not np.all(np.isfinite(s)) or np.any(s < 0):
        raise SpectralError("camera sensitivities: expected finite values ≥ 0")
    return s


def _on_grid(spectrum: Spectrum, grid: WavelengthGrid, what: str) -> NDArray[np.float64]:
    if spectrum.grid != grid:
        raise SpectralError(
            f"{what} {spectrum.name!r} is on the grid {spectrum.grid}; expected {grid}"
        )
    return spectrum.values


def curve_basis(basis: Basis | None = None) -> Basis:
    """``basis``, or the curves' own (:data:`spectral.sensor.sensitivities.CURVE_BASIS`)."""
    return _check_choice(_curves.CURVE_BASIS if basis is None else basis, BASES, "curve basis")


def basis_weights(grid: WavelengthGrid, basis: Basis | None = None) -> NDArray[np.float64]:
    """(Nλ,) weights b(λ)·Δλ of the camera response: λ·Δλ in nm² on the photon basis (the
    photon count's 1 / (h c / λ) as the optics count it, relative to a 1 nm photon's
    energy: q(1 nm) / q(λ) = λ in nm), Δλ in nm on the energy basis; None: the curves'
    basis (:func:`curve_basis`)."""
    step = np.full(grid.count, grid.step)
    if curve_basis(basis) == "energy":
        return step
    return step * (photon_energy_j(1.0) / photon_energy_j(grid.wavelengths))


def camera_response(
    values: ArrayLike, sensitivities: ArrayLike, grid: WavelengthGrid, basis: Basis | None = None
) -> NDArray[np.float64]:
    """Camera r, g, b (…, 3) of spectral values (…, Nλ) on ``grid``: Σ v·b·s·Δλ, in the
    values' unit × nm (energy basis) or × nm² (photon basis); relative photo-electrons."""
    s = _check_sensitivities(sensitivities, grid)
    return np.asarray(values, dtype=np.float64) @ (s * basis_weights(grid, basis)[:, None])


def camera_white(
    sensitivities: ArrayLike, illuminant: Spectrum, basis: Basis | None = None
) -> NDArray[np.float64]:
    """The camera's r, g, b (3,) for a perfect white (reflectance 1) under ``illuminant``
    (on the sensitivities' grid); the unit of :func:`camera_response`."""
    return camera_response(illuminant.values, sensitivities, illuminant.grid, basis)


@lru_cache(maxsize=16)
def chart_reflectances(grid: WavelengthGrid, chart: str = DEFAULT_CHART) -> NDArray[np.float64]:
    """The 24 ColorChecker reflectances (24, Nλ) on ``grid``, unitless, in patch order
    (1 dark skin … 24 black), from colour-science's ``SDS_COLOURCHECKERS[chart]``."""
    with quiet():
        charts = colour.SDS_COLOURCHECKERS
        if chart not in charts:
            raise SpectralError(
                f"ColorChecker chart {chart!r}{suggest(chart, charts)}; expected one of "
                + ", ".join(repr(c) for c in charts)
            )
        sds = list(charts[chart].values())
    rows = [
        Spectrum.from_samples(sd.wavelengths, sd.values, grid, "reflectance", sd.name).values
        for sd in sds
    ]
    out = np.array(rows)
    out.flags.writeable = False
    return out


def adaptation_matrix(
    source_white: ArrayLike, target_white: ArrayLike, transform: str = ADAPTATION_TRANSFORM
) -> NDArray[np.float64]:
    """3 × 3 matrix on XYZ column vectors adapting the white ``source_white`` (XYZ) to
    ``target_white`` (XYZ), complete von Kries-type adaptation with ``transform``."""
    src = np.asarray(source_white, dtype=np.float64)
    dst = np.asarray(target_white, dtype=np.float64)
    with quiet():
        # Linear in XYZ: the adapted unit vectors are the matrix's columns.
        columns = colour.chromatic_adaptation(
            np.eye(3), src, dst, method="Von Kries", transform=transform
        )
    return np.asarray(columns, dtype=np.float64).T.copy()


def _white_xyz(light: NDArray[np.float64], bars: NDArray[np.float64]) -> NDArray[np.float64]:
    xyz = light @ bars
    if not xyz[1] > 0:
        raise SpectralError("the light has no luminance on the grid: no white to adapt from")
    return xyz / xyz[1]


def training_data(
    sensitivities: ArrayLike,
    grid: WavelengthGrid,
    illuminant: Spectrum,
    reference_white: Spectrum | None = None,
    chart: str = DEFAULT_CHART,
    observer: str = "cie1931",
    basis: Basis | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The fit's data for the chart under ``illuminant``: white-balanced camera RGB (24, 3)
    (the perfect white is 1, 1, 1), target XYZ (24, 3) adapted to the reference white, and
    that white's XYZ (3,) (Y = 1). ``reference_white`` None: CIE D65 on ``grid``."""
    light = _on_grid(illuminant, grid, "illuminant")
    reflectances = chart_reflectances(grid, chart)
    rgb = camera_response(reflectances * light, sensitivities, grid, basis)
    white_rgb = camera_white(sensitivities, illuminant, basis)
    if not np.all(white_rgb > 0):
        raise SpectralError(
            f"illuminant {illuminant.name!r}: the camera sees no signal in some channel "
            f"under it (white r, g, b = {white_rgb}); no white balance"
        )
    bars = cmfs(grid, observer)
    light_white = _white_xyz(light, bars)
    xyz = (reflectances * light) @ bars / (light @ bars[:, 1])
    ref = reference_white_xyz(grid, reference_white, observer)
    xyz = xyz @ adaptation_matrix(light_white, ref).T
    return rgb / white_rgb, xyz, ref


def reference_white_xyz(
    grid: WavelengthGrid, reference_white: Spectrum | None = None, observer: str = "cie1931"
) -> NDArray[np.float64]:
    """XYZ (Y = 1) of the reference white: ``reference_white``'s, or CIE D65's on ``grid``."""
    if reference_white is None:
        from ..spectra.library import resolve

        reference_white = resolve("cie:D65", grid)
    return _white_xyz(_on_grid(reference_white, grid, "reference white"), cmfs(grid, observer))


def fit_colour_matrix(
    sensitivities: ArrayLike,
    grid: WavelengthGrid,
    illuminant: Spectrum,
    method: FitMethod = "least-squares",
    *,
    reference_white: Spectrum | None = None,
    chart: str = DEFAULT_CHART,
    observer: str = "cie1931",
    basis: Basis | None = None,
) -> NDArray[np.float64]:
    """3 × 3 matrix M, unitless: XYZ = M · rgb for white-balanced camera RGB (white = 1, 1,
    1), fitted on the 24 patches of ``chart`` under ``illuminant`` (see the module text for
    the targets and ``method``). ``sensitivities`` (Nλ, 3) on ``grid``."""
    _check_choice(method, FIT_METHODS, "colour matrix method")
    rgb, xyz, ref = training_data(
        sensitivities, grid, illuminant, reference_white, chart, observer, basis
    )
    spread = np.linalg.svd(rgb, compute_uv=False)  # the patches' extent along 3 axes
    if not spread[-1] > CHART_SPAN_RTOL * spread[0]:
        span = int(np.count_nonzero(spread > CHART_SPAN_RTOL * spread[0]))
        raise SpectralError(
            f"illuminant {illuminant.name!r}: the camera RGB of the {len(rgb)} patches under "
            f"it spans {span} of 3 dimensions (singular values "
            f"{', '.join(f'{v:.3g}' for v in spread)}), so no 3 × 3 matrix can be fitted; "
            "expected a light with power across the camera's channels, not a line spectrum"
        )
    if method == "least-squares":
        return np.linalg.lstsq(rgb, xyz, rcond=None)[0].T
    if method == "white-preserving":
        # Minimise ‖rgb Mᵀ − xyz‖² subject to M·1 = ref: each row m solves the normal
        # equations with one Lagrange term, m = m₀ − λ (AᵀA)⁻¹ 1.
        gram_inv = np.linalg.inv(rgb.T @ rgb)
        free = (gram_inv @ rgb.T @ xyz).T
        ones = np.ones(3)
        shift = gram_inv @ ones / (ones @ gram_inv @ ones)
        return free - np.outer(free @ ones - ref, shift)
    return _fit_idt(sensitivities, grid, illuminant, ref, chart, observer, basis)


def _fit_idt(sensitivities, grid, illuminant, ref, chart, observer, basis) -> NDArray[np.float64]:
    from ..colour_tables import OBSERVERS

    s = _check_sensitivities(sensitivities, grid)
    light = _on_grid(illuminant, grid, "illuminant")
    # matrix_idt sums Σ L·R·s (energy basis): the photon basis enters through s·λ. The
    # curves are pre-balanced (each channel's white response 1): matrix_idt normalises the
    # light by the channel with the highest peak, and with peak-normalised curves (all 1)
    # that is red, which leaves its training RGB 1.7× its XYZ for a Nikon 5100 (mean ΔE
    # 10.8); balanced, its white is (1, 1, 1) and its XYZ white Y = 1, as its fit assumes.
    weighted = s * (basis_weights(grid, basis) / grid.step)[:, None]
    balanced = weighted / (light @ weighted)
    shape = colour.SpectralShape(grid.start, grid.stop, grid.step)
    with quiet():
        camera = colour.characterisation.RGB_CameraSensitivities(
            balanced, shape.wavelengths, labels=("r", "g", "b")
        )
        patches = colour.MultiSpectralDistributions(
            chart_reflectances(grid, chart).T, shape.wavelengths
        )
        observer_msds = colour.MultiSpectralDistributions(
            cmfs(grid, observer), shape.wavelengths, name=OBSERVERS[observer]
        )
        light_sd = colour.SpectralDistribution(light, shape.wavelengths)
        to_aces, _ = colour.matrix_idt(camera, light_sd, training_data=patches, cmfs=observer_msds)
        aces = colour.RGB_COLOURSPACES["ACES2065-1"]
        aces_white = colour.xy_to_XYZ(aces.whitepoint)
    return adaptation_matrix(aces_white, ref) @ aces.matrix_RGB_to_XYZ @ to_aces


def patch_delta_e(
    sensitivities: ArrayLike,
    grid: WavelengthGrid,
    illuminant: Spectrum,
    matrix: ArrayLike,
    *,
    reference_white: Spectrum | None = None,
    chart: str = DEFAULT_CHART,
    observer: str = "cie1931",
    basis: Basis | None = None,
) -> NDArray[np.float64]:
    """ΔE 2000 (24,), unitless, of each patch as the camera shows it under ``illuminant``
    (white-balanced to that light, then ``matrix``) against the observer's XYZ adapted to
    the reference white, in L*a*b* against that white."""
    from ..colorimetry.difference import xyz_to_lab

    rgb, xyz, ref = training_data(
        sensitivities, grid, illuminant, reference_white, chart, observer, basis
    )
    camera_xyz = rgb @ np.asarray(matrix, dtype=np.float64).T
    white_xy = (float(ref[0] / ref.sum()), float(ref[1] / ref.sum()))
    with quiet():
        return np.asarray(
            colour.delta_E(
                xyz_to_lab(camera_xyz, white_xy), xyz_to_lab(xyz, white_xy), method="CIE 2000"
            )
        )
