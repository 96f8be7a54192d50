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


def suggest(name: str, choices: Iterable[str]) -> str:
    """Return ' (did you mean ...?)' for close matches of `name`, or ''."""
    choices = list(choices)
    lowered = {c.lower(): c for c in choices}
    close = difflib.get_close_matches(name.lower(), list(lowered), n=3, cutoff=0.6)
    if not close:
        return ""
    return " (did you mean " + " or ".join(repr(lowered[c]) for c in close) + "?)"
