"""A scene's ``[display]`` table: how its previews look unless the command says otherwise.

    [display]
    exposure = 1.5         # EV, or "auto" (with percentile = P, default 99)
    adapt_to = "scene"     # "none", "scene" or a light's spectrum name, e.g. "cie:A"
    tone = "clip"          # or "reinhard"
    cat = "bradford"       # von-kries, bradford or cat16

Only PNG previews and figures follow it; EXRs hold the linear values. The command line's
display options (``--exposure``, ``--auto-exposure``, ``--adapt-to``, ...) override it
key by key (:meth:`spectral.io.png.DisplayOptions.over`)."""

from __future__ import annotations

from ..colorimetry.adaptation import CAT_TRANSFORMS, light_white
from ..errors import SpectralError
from ..io.png import TONES, DisplayOptions
from ..spectra.spectrum import WavelengthGrid
from ..validate import Table
from .camera import check_exposure

AUTO = "auto"
KEYS = ("exposure", "percentile", "adapt_to", "tone", "cat")


def parse_display(
    raw: object, source: str, grid: WavelengthGrid, observer: str, camera_exposure: bool
) -> DisplayOptions:
    """The :class:`DisplayOptions` of a ``[display]`` table; ``camera_exposure`` tells
    whether ``[camera]`` gives an ``exposure`` too (refused: one place for one setting)."""
    t = Table(raw, f"{source}: [display]")
    exposure_ev = percentile = None
    if t.has("exposure"):
        if camera_exposure:
            raise t.error("exposure", "give the exposure in [display] or in [camera], not both")
        value = t.raw("exposure")
        if value == AUTO:
            percentile = t.number("percentile", 99.0, positive=True, maximum=100.0)
        elif isinstance(value, int | float) and not isinstance(value, bool):
            exposure_ev = check_exposure(t.number("exposure"), f"{t.where}: key 'exposure'")
        else:
            raise t.error("exposure", f'expected a number of EV or "auto", found {value!r}')
    if t.has("percentile") and percentile is None:
        raise t.error("percentile", 'goes with exposure = "auto"')
    tone = t.string("tone", "clip", TONES) if t.has("tone") else None
    cat = t.string("cat", "bradford", tuple(CAT_TRANSFORMS)) if t.has("cat") else None
    adapt_to = t.string("adapt_to") if t.has("adapt_to") else None
    if adapt_to not in (None, "none", "scene"):  # a light's name: it must resolve now
        try:
            light_white(adapt_to, grid, observer, where=f"{t.where}: key 'adapt_to'")
        except SpectralError as exc:
            raise SpectralError(f'{exc}; or "none" or "scene"') from None
    t.used.update(KEYS)  # so an unknown key's message lists them all
    t.finish()
    return DisplayOptions(exposure_ev, percentile, tone, adapt_to, cat)
