"""The sensor's parameters (a ``[sensor]`` table, or ``--sensor NAME`` with defaults).

``[sensor]`` keys (units as in :class:`Sensor`)::

    kind = "camera"                      # the only kind so far (default)
    sensitivities = NAME | "file.csv"    # required; see spectral.sensor.sensitivities
    quantum_efficiency = 0.5             # peak QE, electrons per photon
    pixel_pitch_um = 4.0
    full_well_e = 30000
    read_noise_e = 2.0
    dark_current_e_per_s = 0.1
    adc_bits = 14
    gain_e_per_dn = G     |   iso = 100  # one of the two; default ISO 100 (gain_from_iso)
    black_level_dn = 256                 # default: default_black_level_dn(adc_bits)
    cfa = "RGGB" | "BGGR" | "GRBG" | "GBRG" | "none"
    radiance_scale = W·sr⁻¹·m⁻²·nm⁻¹ per scene unit   # classic flavour only, and required there
    # the pipeline's choices (spectral.sensor.processing):
    white_balance = "scene-light" | "grey-patch" | [r, 1, b]
    white_patch = "MATERIAL"             # grey-patch only, and required there
    matrix_light = SPECTRUM              # default: the scene's light
    matrix_fit = "least-squares" | "white-preserving" | "idt"
    demosaic = "malvar2004" | "bilinear" | "menon2007"

The rules for each value live in :func:`field_problem`, used both by the dataclass (for
the Python API) and by :func:`parse_sensor` (whose errors name the file, table and key).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from ..errors import SpectralError
from ..spectra.spectrum import Extrapolation, WavelengthGrid
from ..validate import Table
from .processing import Processing, parse_processing
from .sensitivities import Sensitivities, load_sensitivities

CFA_PATTERNS = ("RGGB", "BGGR", "GRBG", "GBRG", "none")
"""Bayer patterns, read row by row over a 2×2 cell (RGGB: R at the top left, B at the
bottom right); ``none``: a three-channel sensor (every pixel has r, g and b)."""
MAX_ADC_BITS = 32
BASE_ISO = 100.0
"""The ISO at which the full well fills the ADC's range (:func:`gain_from_iso`)."""
MIN_PIXEL_PITCH_UM = 0.01
"""A tenth of the smallest pixels made (0.56 µm) and far below any wavelength; the pixel's
area, pitch², would otherwise fall to 0 m² (pitches below 1e-148 µm)."""
MAX_PIXEL_PITCH_UM = 1000.0
MAX_FULL_WELL_E = 1e9
BLACK_LEVEL_SHARE = 1 / 64
"""The default black level's share of the converter's codes (at most
:data:`MAX_DEFAULT_BLACK_LEVEL_DN`): see :func:`default_black_level_dn`."""
MAX_DEFAULT_BLACK_LEVEL_DN = 256.0


def gain_from_iso(iso: float, full_well_e: float, adc_bits: int) -> float:
    """Conversion gain in electrons per digital number for ``iso``: at :data:`BASE_ISO`
    the full well maps to the largest code, ``full_well_e / (2**adc_bits − 1)``, and the
    gain falls in proportion to the ISO above it (ISO 200 halves the electrons per DN).
    The default gain is ISO 100's (at 1 e⁻/DN a 14-bit converter clipped at 16 383 e⁻,
    below a 30 000 e⁻ well)."""
    return full_well_e / (2**adc_bits - 1) * BASE_ISO / iso


def default_black_level_dn(adc_bits: int) -> float:
    """The default black level, DN: 1/64 of the codes, at most 256 (256 DN at 14 bits and
    up, 64 at 12, 4 at 8, 0 below 6 bits). An offset above code 0 keeps the read noise
    around a dark pixel from being clipped at 0 DN (at black 0 a dark pixel's mean came
    out 0.79 DN instead of 0: half its noise cut off); 1/64 of the range costs 1.6 % of
    the highlights' codes, and at the ISO 100 gain 256 DN is 469 e⁻, over 200 σ of the
    default read noise."""
    return float(min(MAX_DEFAULT_BLACK_LEVEL_DN, math.floor(2**adc_bits * BLACK_LEVEL_SHARE)))


def field_problem(name: str, value: Any, adc_bits: int = 14) -> str | None:
    """What is wrong with ``value`` for the :class:`Sensor` field ``name`` (None: nothing).
    ``adc_bits`` bounds the black level."""

    def number(v: Any) -> bool:
        return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)

    if name == "cfa":
        if value not in CFA_PATTERNS:
            return f"expected one of {', '.join(CFA_PATTERNS)}, found {value!r}"
        return None
    if name == "radiance_scale":
        if value is not None and not (number(value) and value > 0):
            return f"expected a number > 0 (W·sr⁻¹·m⁻²·nm⁻¹ per scene unit), found {value!r}"
        return None
    if not number(value):
        return f"expected a finite number, found {value!r}"
    if name == "adc_bits":
        if value != int(value) or not 1 <= value <= MAX_ADC_BITS:
            return f"expected a whole number of bits from 1 to {MAX_ADC_BITS}, found {value:g}"
    elif name == "quantum_efficiency":
        if not 0 < value <= 1:
            return f"expected electrons per photon in (0, 1], found {value:g}"
    elif name == "pixel_pitch_um":
        if not MIN_PIXEL_PITCH_UM <= value <= MAX_PIXEL_PITCH_UM:
            return (
                f"expected a pitch from {MIN_PIXEL_PITCH_UM:g} to {MAX_PIXEL_PITCH_UM:g} µm, "
                f"found {value:g}"
            )
    elif name == "full_well_e":
        if not 0 < value <= MAX_FULL_WELL_E:
            return f"expected a capacity in (0, {MAX_FULL_WELL_E:g}] electrons, found {value:g}"
    elif name in ("read_noise_e", "dark_current_e_per_s"):
        if value < 0:
            return f"expected a number >= 0, found {value:g}"
    elif name in ("gain_e_per_dn", "iso"):
        if value <= 0:
            return f"expected a number > 0, found {value:g}"
    elif name == "black_level_dn":
        top = 2 ** int(adc_bits) - 1
        if not 0 <= value < top:
            return f"expected a level from 0 to below the largest code {top}, found {value:g}"
    return None


@dataclass(frozen=True, eq=False)
class Sensor:
    """A camera sensor: colour filters, photo-electric conversion, noise and read-out.

    - ``sensitivities``: the r, g, b relative curves on the scene's grid (1 = peak);
    - ``quantum_efficiency``: electrons per photon at the curves' peak (unitless, 0–1];
    - ``pixel_pitch_um``: pixel side, µm (square pixels, fill factor 1; :data:`MIN_PIXEL_PITCH_UM`
      to :data:`MAX_PIXEL_PITCH_UM`);
    - ``full_well_e``: electrons a pixel holds before it clips;
    - ``read_noise_e``: read-out noise, σ in electrons (normal);
    - ``dark_current_e_per_s``: thermal electrons per pixel per second (Poisson);
    - ``adc_bits``: bits of the converter; codes 0 … 2**adc_bits − 1 (DN);
    - ``gain_e_per_dn``: electrons per digital number (:func:`gain_from_iso` for an ISO;
      None: ISO 100's, the full well at the largest code);
    - ``black_level_dn``: offset added to every pixel, DN (None:
      :func:`default_black_level_dn` of ``adc_bits``);
    - ``cfa``: colour filter array (:data:`CFA_PATTERNS`);
    - ``radiance_scale``: classic flavour only: W·sr⁻¹·m⁻²·nm⁻¹ per unit of the scene's
      unitless radiance (None in the physical flavour, whose radiance is absolute);
    - ``processing``: the camera pipeline's choices (white balance, the matrix's light and
      fit, the demosaic: :class:`~.processing.Processing`).
    """

    sensitivities: Sensitivities
    quantum_efficiency: float = 0.5
    pixel_pitch_um: float = 4.0
    full_well_e: float = 30000.0
    read_noise_e: float = 2.0
    dark_current_e_per_s: float = 0.1
    adc_bits: int = 14
    gain_e_per_dn: float | None = None
    black_level_dn: float | None = None
    cfa: str = "RGGB"
    radiance_scale: float | None = None
    processing: Processing = field(default_factory=Processing)

    def __post_init__(self) -> None:
        if not isinstance(self.sensitivities, Sensitivities):
            raise SpectralError("sensor: sensitivities: expected a Sensitivities")
        # The defaults that depend on other fields (resolved once: dataclasses.replace
        # keeps them as they are).
        if self.gain_e_per_dn is None and field_problem("full_well_e", self.full_well_e) is None:
            gain = gain_from_iso(BASE_ISO, float(self.full_well_e), self._bits())
            object.__setattr__(self, "gain_e_per_dn", gain)
        if self.black_level_dn is None:
            object.__setattr__(self, "black_level_dn", default_black_level_dn(self._bits()))
        for f in fields(self)[1:-1]:  # the numbers and the CFA (not the curves, the pipeline)
            problem = field_problem(f.name, getattr(self, f.name), self._bits())
            if problem:
                raise SpectralError(f"sensor: {f.name}: {problem}")
        object.__setattr__(self, "adc_bits", int(self.adc_bits))

    def _bits(self) -> int:
        ok = field_problem("adc_bits", self.adc_bits) is None
        return int(self.adc_bits) if ok else 14

    @property
    def pixel_area_m2(self) -> float:
        """Area of one pixel, m² (pitch², fill factor 1)."""
        return (self.pixel_pitch_um * 1e-6) ** 2

    @property
    def white_level_dn(self) -> float:
        """The largest code, 2**adc_bits − 1, DN."""
        return float(2**self.adc_bits - 1)

    @property
    def saturation_e(self) -> float:
        """Electrons above black at which a pixel's raw stops growing: the full well, or
        the converter's top code, (white − black) · gain, whichever comes first."""
        top = (self.white_level_dn - self.black_level_dn) * self.gain_e_per_dn
        return min(self.full_well_e, top)

    @property
    def channels(self) -> int:
        """Values per raw pixel: 1 behind a Bayer CFA, 3 without one."""
        return 3 if self.cfa == "none" else 1


def parse_sensor(
    table: dict,
    source: str,
    grid: WavelengthGrid,
    shading: str,
    base_dir: Path | None,
    extrapolate: Extrapolation = "error",
    material_names: list[str] | None = None,
) -> Sensor:
    """A :class:`Sensor` from a scene's ``[sensor]`` table (keys in the module text).
    ``shading`` is the scene's flavour: the classic one needs ``radiance_scale``, the
    physical one refuses it. ``material_names``: the scene's (for ``white_patch``). Errors
    name ``source``, the table and the key."""
    t = Table(table, f"{source}: [sensor]")
    t.string("kind", "camera", ("camera",))
    if not t.has("sensitivities"):
        raise t.missing("sensitivities", "a camera name or a CSV file")
    spec = t.raw("sensitivities")
    if not isinstance(spec, str):
        raise t.error("sensitivities", f"expected a camera name or a CSV file, found {spec!r}")
    sensitivities = load_sensitivities(
        spec, grid, f"{t.where}: key 'sensitivities'", base_dir, extrapolate
    )
    defaults = Sensor(sensitivities)

    def value(key: str, default: Any = None) -> Any:
        got = t.raw(key, getattr(defaults, key, None) if default is None else default)
        problem = field_problem(key, got, bits)
        if problem:
            raise t.error(key, problem)
        return got

    bits = 14  # the default's, until adc_bits itself is read
    bits = int(value("adc_bits"))
    t.used.update(("iso", "gain_e_per_dn", "radiance_scale"))  # known: typos get suggestions
    cfa = t.raw("cfa", defaults.cfa)
    if isinstance(cfa, str):  # "rggb" and "None" are meant as RGGB and none
        cfa = "none" if cfa.strip().lower() == "none" else cfa.strip().upper()
    problem = field_problem("cfa", cfa)
    if problem:
        raise t.error("cfa", problem)
    full_well = float(value("full_well_e"))
    if t.has("gain_e_per_dn") and t.has("iso"):
        raise t.error("iso", "give only one of gain_e_per_dn or iso")
    if t.has("gain_e_per_dn"):
        gain = float(value("gain_e_per_dn"))
    else:  # ISO 100 by default: the full well at the top code
        iso = float(value("iso", BASE_ISO))
        gain = gain_from_iso(iso, full_well, bits)
        if not (math.isfinite(gain) and gain > 0):  # the ISO and the well's codes overflow it
            raise t.error("iso", f"{iso:g} makes the gain {gain:g} e⁻/DN; expected a larger ISO")
    scale = value("radiance_scale")
    if shading == "classic" and scale is None:
        raise t.error(
            "radiance_scale",
            "is required in the classic flavour: its radiance is unitless, so the sensor "
            "needs W·sr⁻¹·m⁻²·nm⁻¹ per scene unit to count photons (or use "
            'shading = "physical")',
        )
    if shading != "classic" and scale is not None:
        raise t.error(
            "radiance_scale",
            "is for the classic flavour only; the physical flavour's radiance is already "
            "in W·sr⁻¹·m⁻²·nm⁻¹",
        )
    sensor = Sensor(
        sensitivities,
        quantum_efficiency=float(value("quantum_efficiency")),
        pixel_pitch_um=float(value("pixel_pitch_um")),
        full_well_e=full_well,
        read_noise_e=float(value("read_noise_e")),
        dark_current_e_per_s=float(value("dark_current_e_per_s")),
        adc_bits=bits,
        gain_e_per_dn=gain,
        black_level_dn=float(value("black_level_dn", default_black_level_dn(bits))),
        cfa=cfa,
        radiance_scale=None if scale is None else float(scale),
        processing=parse_processing(t, grid, base_dir, extrapolate, material_names),
    )
    t.finish()
    return sensor


def sensor_by_name(name: str, grid: WavelengthGrid, extrapolate: Extrapolation = "error") -> Sensor:
    """The ``--sensor NAME`` shortcut: the camera ``name``'s curves (or a CSV) with every
    other parameter at its default (physical flavour: no radiance scale)."""
    return Sensor(load_sensitivities(name, grid, "--sensor", extrapolate=extrapolate))
