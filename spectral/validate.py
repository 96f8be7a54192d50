"""Reading TOML tables with validation: every key consumed or reported, typed getters whose
errors name the table, the key and the bad value."""

from __future__ import annotations

import difflib
import math
import re
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import SpectralError, suggest
from .files import SCENE_MAX_BYTES, read_text

COORDINATE_LIMIT = 1e9
"""Largest |coordinate| or size in a scene or vertex file, in scene units: beyond it,
squared distances overflow or objects vanish in rounding; no real model is that large."""
MIN_SIZE = 1.0 / COORDINATE_LIMIT
"""Smallest size (a radius, a width, a box's extent) in scene units, 1e-9: the other end of
the same range; a smaller object's squared size underflows or is lost in rounding against
the scene's distances (a sphere of radius 1e-300 vanished)."""
MISSPELLING_RATIO = 0.8
"""How close (difflib's ratio) a key not read yet must be to a missing required key to be
reported as its misspelling: above the closest keys one table holds (step and stop of a
grid, 0.75; ior and ior_rgb, 0.6), and reached by one dropped letter (radus for radius:
0.91) or one wrong letter of a key of five letters or more."""
MAX_TOML_NESTING = 100
"""Deepest nesting of arrays and inline tables a TOML file may have (Python's TOML parser
recurses once per level and would exhaust the stack a few hundred levels down)."""

# Strings and comments, whose brackets do not nest: multi-line, basic and literal strings.
_TOML_NOT_NESTING = re.compile(
    r'"""(?:[^\\]|\\.)*?"""|\'\'\'.*?\'\'\'|"(?:[^"\\\n]|\\.)*"|\'[^\'\n]*\'|#[^\n]*',
    re.S,
)


# A run of key characters and dots: a dotted key (a.b.c) or a number (1.5, one dot).
_TOML_KEY_RUN = re.compile(r"[\w\- \t.]+")


def _check_nesting(text: str, path: str | Path) -> None:
    """Raise when brackets and braces (outside strings and comments) nest deeper than
    :data:`MAX_TOML_NESTING`, or a dotted key has more parts, naming the line; a cheap scan
    before the parser recurses (nesting) or slows down quadratically (dotted keys)."""
    brackets = text.count("[") + text.count("{") > MAX_TOML_NESTING
    dots = text.count(".") > MAX_TOML_NESTING
    if not (brackets or dots):
        return
    # Keep the line ends of what is blanked out, so line numbers stay right.
    bare = _TOML_NOT_NESTING.sub(lambda m: "\n" * m.group().count("\n"), text)
    if brackets:
        codes = np.frombuffer(bare.encode("utf-8"), dtype=np.uint8)
        step = np.isin(codes, (ord("["), ord("{"))).astype(np.int32)
        step -= np.isin(codes, (ord("]"), ord("}")))
        depth = np.cumsum(step)
        if depth.size and depth.max() > MAX_TOML_NESTING:
            at = int(np.argmax(depth > MAX_TOML_NESTING))
            line = 1 + int(np.count_nonzero(codes[:at] == ord("\n")))
            raise SpectralError(
                f"{path}:{line}: arrays or tables nested more than {MAX_TOML_NESTING} deep"
            )
    if dots:
        for run in _TOML_KEY_RUN.finditer(bare):
            if run.group().count(".") > MAX_TOML_NESTING:
                line = 1 + bare.count("\n", 0, run.start())
                raise SpectralError(
                    f"{path}:{line}: a dotted key of more than {MAX_TOML_NESTING} parts"
                )


def load_toml(path: str | Path, what: str = "scene file") -> dict[str, Any]:
    """Parse the TOML file ``path`` (bounded in size and nesting; UTF-8, a BOM accepted);
    every failure a SpectralError naming the file."""
    text = read_text(path, what, SCENE_MAX_BYTES)
    _check_nesting(text, path)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpectralError(f"{path}: invalid TOML: {exc}") from None
    except RecursionError:  # a shape of nesting the scan did not foresee
        raise SpectralError(f"{path}: arrays or tables nested too deeply") from None


class Table:
    """A TOML table being read: every key must be consumed or it is reported unknown."""

    def __init__(self, data: Any, where: str) -> None:
        if not isinstance(data, dict):
            raise SpectralError(f"{where}: expected a table, found {type(data).__name__}")
        self.data = data
        self.where = where
        self.used: set[str] = set()

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default: Any = None) -> Any:
        self.used.add(key)
        return self.data.get(key, default)

    def error(self, key: str, message: str) -> SpectralError:
        return SpectralError(f"{self.where}: key '{key}': {message}")

    def missing(self, key: str, what: str) -> SpectralError:
        """The error for the required ``key`` that the table lacks (``what``: what it
        takes, e.g. "a number"). A key of the table not read yet and as close to it as
        :data:`MISSPELLING_RATIO` (``radus`` for ``radius``) is its misspelling: the error
        names it first, as unknown, with the suggestion."""
        unread = [k for k in self.data if k not in self.used and k != key]
        typo = difflib.get_close_matches(key, unread, n=1, cutoff=MISSPELLING_RATIO)
        if typo:
            return SpectralError(
                f"{self.where}: unknown key '{typo[0]}' (did you mean '{key}'?); key '{key}' "
                f"is required ({what})"
            )
        return self.error(key, f"is required ({what})")

    def number(
        self,
        key: str,
        default: float | None = None,
        minimum: float | None = None,
        positive: bool = False,
        maximum: float | None = None,
    ) -> float:
        value = self.raw(key, default)
        if value is None:
            raise self.missing(key, "a number")
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(key, f"expected a number, found {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise self.error(key, "expected a finite number")
        if positive and value <= 0:
            raise self.error(key, f"expected a number > 0, found {value:g}")
        if minimum is not None and value < minimum:
            raise self.error(key, f"expected a number >= {minimum:g}, found {value:g}")
        if maximum is not None and value > maximum:
            raise self.error(key, f"expected a number <= {maximum:g}, found {value:g}")
        return value

    def string(self, key: str, default: str | None = None, choices: tuple[str, ...] = ()) -> str:
        value = self.raw(key, default)
        if not isinstance(value, str):
            raise self.error(key, f"expected a string, found {value!r}")
        if choices and value not in choices:
            raise self.error(
                key,
                f"expected one of {', '.join(choices)}, found {value!r}{suggest(value, choices)}",
            )
        return value

    def vector(self, key: str, default: Any = None, unit: bool = False) -> NDArray[np.float64]:
        value = self.raw(key, default)
        if value is None:
            raise self.missing(key, "[x, y, z]")
        if (
            not isinstance(value, list | tuple)
            or len(value) != 3
            or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
        ):
            raise self.error(key, f"expected three numbers [x, y, z], found {value!r}")
        vec = np.array(value, dtype=np.float64)
        if not np.all(np.isfinite(vec)):
            raise self.error(key, "expected finite numbers")
        if unit:
            vec = unit_rows(vec[None])[0]
            if not vec.any():
                raise self.error(key, "a direction must not be the zero vector")
        elif np.any(np.abs(vec) > COORDINATE_LIMIT):
            raise self.error(
                key, f"expected coordinates within ±{COORDINATE_LIMIT:g}, found {value!r}"
            )
        return vec

    def finish(self) -> None:
        unknown = [k for k in self.data if k not in self.used]
        if unknown:
            key = unknown[0]
            raise SpectralError(
                f"{self.where}: unknown key '{key}'{suggest(key, self.used)}; "
                f"expected {', '.join(sorted(self.used))}"
            )


def unit_rows(v: NDArray[np.float64], in_place: bool = False) -> NDArray[np.float64]:
    """Each row of ``v`` (n, 3) scaled to unit length (in ``v`` itself with ``in_place``);
    rows of zeros stay zero. Rows are first divided by their largest component, so that
    lengths neither overflow (1e200) nor underflow (1e-200)."""
    out = v if in_place else np.array(v, dtype=np.float64)
    peak = np.maximum(np.maximum(np.abs(out[:, 0]), np.abs(out[:, 1])), np.abs(out[:, 2]))
    peak[peak == 0] = 1.0
    out /= peak[:, None]
    length = np.sqrt(np.einsum("ij,ij->i", out, out))
    length[length == 0] = 1.0
    out /= length[:, None]
    return out


def rgb_value(value: Any) -> NDArray[np.float64] | None:
    if isinstance(value, list) and len(value) == 3:
        if all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
            return np.array(value, dtype=np.float64)
    return None


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def boolean(t: Table, key: str, default: bool) -> bool:
    value = t.raw(key, default)
    if not isinstance(value, bool):
        raise t.error(key, f"expected true or false, found {value!r}")
    return value


def numbers(t: Table, key: str, count: int, default: Any = None) -> tuple[float, ...]:
    """A list of exactly ``count`` finite numbers."""
    value = t.raw(key, default)
    if value is None:
        raise t.missing(key, f"a list of {count} numbers")
    if (
        not isinstance(value, list | tuple)
        or len(value) != count
        or not all(_is_number(v) and math.isfinite(v) for v in value)
    ):
        raise t.error(key, f"expected a list of {count} finite numbers, found {value!r}")
    return tuple(float(v) for v in value)
