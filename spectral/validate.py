"""Reading TOML tables with validation: every key consumed or reported, typed getters whose
errors name the table, the key and the bad value."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import SpectralError, suggest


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

    def number(
        self,
        key: str,
        default: float | None = None,
        minimum: float | None = None,
        positive: bool = False,
    ) -> float:
        value = self.raw(key, default)
        if value is None:
            raise self.error(key, "is required (a number)")
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(key, f"expected a number, found {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise self.error(key, "expected a finite number")
        if positive and value <= 0:
            raise self.error(key, f"expected a number > 0, found {value:g}")
        if minimum is not None and value < minimum:
            raise self.error(key, f"expected a number >= {minimum:g}, found {value:g}")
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
            raise self.error(key, "is required ([x, y, z])")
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
            length = float(np.linalg.norm(vec))
            if length == 0:
                raise self.error(key, "a direction must not be the zero vector")
            vec = vec / length
        return vec

    def finish(self) -> None:
        unknown = [k for k in self.data if k not in self.used]
        if unknown:
            key = unknown[0]
            raise SpectralError(
                f"{self.where}: unknown key '{key}'{suggest(key, self.used)}; "
                f"expected {', '.join(sorted(self.used))}"
            )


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
        raise t.error(key, f"is required (a list of {count} numbers)")
    if (
        not isinstance(value, list | tuple)
        or len(value) != count
        or not all(_is_number(v) and math.isfinite(v) for v in value)
    ):
        raise t.error(key, f"expected a list of {count} finite numbers, found {value!r}")
    return tuple(float(v) for v in value)
