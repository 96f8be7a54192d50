"""The one exception type users see for bad input."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class SpectralError(ValueError):
    """
    Bad input: a malformed file, an unknown name, a value out of range.

    The message names the file, line or field and what was expected; the command line
    prints it and exits with status 2. A subclass of :class:`ValueError`, so code that
    catches ``ValueError`` catches it too.

    Examples
    --------
    >>> import spectral as sp
    >>> try:  # doctest: +ELLIPSIS
    ...     sp.resolve("cie:D56")
    ... except sp.SpectralError as error:
    ...     print(error)
    unknown CIE illuminant 'cie:D56' (did you mean 'cie:D75' or 'cie:D65' or 'cie:D60'?); ...
    >>> issubclass(sp.SpectralError, ValueError)
    True
    """


def suggest(name: str, choices: Iterable[str], contains: bool = False, most: int = 3) -> str:
    """Return ' (did you mean ...?)' for close matches of ``name`` among ``choices``
    (case-insensitive, difflib's ratio 0.6 or more), or ''.

    With ``contains``, the choices that contain ``name`` (case-insensitive, two characters
    or more) are suggested too, shortest first, after the close matches: 'P3' finds
    'Display P3'. At most ``most`` names are suggested.

    Examples
    --------
    >>> suggest("radus", ["center", "radius"])
    " (did you mean 'radius'?)"
    >>> suggest("P3", ["sRGB", "DCI-P3", "Display P3"], contains=True)
    " (did you mean 'DCI-P3' or 'Display P3'?)"
    >>> suggest("P3", ["sRGB", "DCI-P3", "Display P3"])
    ''
    """
    lowered = {c.lower(): c for c in choices}
    key = name.lower()
    found = difflib.get_close_matches(key, list(lowered), n=most, cutoff=0.6)
    if contains and len(key.strip()) >= 2:
        inside = sorted((c for c in lowered if key in c and c not in found), key=len)
        found += inside[: most - len(found)]
    if not found:
        return ""
    return " (did you mean " + " or ".join(repr(lowered[c]) for c in found) + "?)"
