"""Chromatic adaptation for display: von Kries-type transforms from a light's white to a
colour space's white, and the white of a named light.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import SpectralError, suggest
from .spaces import ColourSpace

CAT_TRANSFORMS = {"von-kries": "Von Kries", "bradford": "Bradford", "cat16": "CAT16"}
"""Chromatic adaptation transforms offered for display (our name: colour-science's)."""


@dataclass(frozen=True, eq=False)
class Adaptation:
    """Complete (D = 1) chromatic adaptation of XYZ from the white ``source`` to the white
    ``target``, as a 3 × 3 ``matrix`` on XYZ column vectors; for display only."""

    source: str
    target: str
    transform: str
    matrix: NDArray[np.float64]

    @property
    def label(self) -> str:
        return f"adapted {self.source} → {self.target} ({self.transform})"


def adaptation(
    source_xyz: ArrayLike, space: ColourSpace, transform: str = "bradford", source: str = ""
) -> Adaptation:
    """The adaptation that shows the white ``source_xyz`` (XYZ, any scale) as the white of
    ``space``, by colour-science's von Kries-type ``colour.chromatic_adaptation`` with the
    ``transform`` (von-kries, bradford or cat16)."""
    from ..colour_science import colour

    if transform not in CAT_TRANSFORMS:
        raise SpectralError(
            f"chromatic adaptation {transform!r}{suggest(transform, CAT_TRANSFORMS)}; "
            f"expected one of {', '.join(CAT_TRANSFORMS)}"
        )
    white = np.asarray(source_xyz, dtype=np.float64)
    if white.shape != (3,) or not np.all(np.isfinite(white)) or not white[1] > 0:
        raise SpectralError(
            f"white {source or list(white)}: expected XYZ with luminance Y > 0 to adapt from"
        )
    x, y = space.white_xy
    target = np.array([x / y, 1.0, (1.0 - x - y) / y])
    # The transform is linear in XYZ: adapting the unit vectors gives the matrix's columns.
    columns = colour.chromatic_adaptation(
        np.eye(3),
        white / white[1],
        target,
        method="Von Kries",
        transform=CAT_TRANSFORMS[transform],
    )
    return Adaptation(
        source or "white", f"{space.white_name}", transform, np.asarray(columns).T.copy()
    )


def light_white(
    name: str,
    grid,
    observer: str = "cie1931",
    words: Sequence[str] = (),
    where: str = "--adapt-to",
) -> NDArray[np.float64]:
    """XYZ (Y = 1) of the light spectrum called ``name`` on ``grid``: a white to adapt from;
    errors name ``where`` (the option or scene key that asked).

    ``words`` are the other values ``--adapt-to`` takes where it is given (``none``,
    ``scene``, the spectrum names of the scene's lights): a name that is no spectrum but
    close to one of them (``sceen``) is reported with suggestions from them and the
    spectrum names together; any other bad name with the spectrum's own message."""
    from ..spectra.library import resolve, spectrum_names
    from .projection import Projection

    try:
        spectrum = resolve(name, grid, role="emission")
    except SpectralError as exc:
        if suggest(name, words, contains=True):
            hint = suggest(name, [*words, *spectrum_names()], contains=True)
            raise SpectralError(
                f"{where} {name!r}{hint}; expected {', '.join(words)} or a light's spectrum name"
            ) from None
        raise SpectralError(f"{where} {name!r}: {exc}") from None
    xyz = Projection.create(grid, observer).xyz(spectrum.values)
    if not xyz[1] > 0:
        raise SpectralError(f"{where} {name!r}: the light has no luminance on the grid {grid}")
    return xyz / xyz[1]
