"""The tables of a parametric robot file (:mod:`loopdyn.description.parametric`) read
with one-line errors that name the file and the key: a TOML table whose unknown keys are
refused, its numbers, strings, arrays and ranges checked for type, shape, sign and size;
and a body's mass, mass center and inertia from an optional table, the inertia checked
to be physical (symmetric, positive definite, the triangle inequality).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError, did_you_mean

MAX_MAGNITUDE = 1e6  # no length [m], mass [kg] or inertia [kg·m²] of a robot is larger
_BODY_KEYS = {"mass", "com", "inertia"}


class _Table:
    """A TOML table with the file path and key path, for one-line errors."""

    def __init__(self, path: str, prefix: str, data: Any, allowed: set[str]) -> None:
        self.path, self.prefix = path, prefix
        if not isinstance(data, dict):
            raise InputError(path, prefix or "(top level)", "expected a table")
        self.data = data
        for key in data:
            if key not in allowed:
                raise InputError(path, self._key(key),
                                 f"unknown key{did_you_mean(key, allowed)}")

    def _key(self, key: str) -> str:
        return f"{self.prefix}.{key}" if self.prefix else key

    def error(self, key: str, reason: str) -> InputError:
        return InputError(self.path, f"key {self._key(key)}", reason)

    def has(self, key: str) -> bool:
        return key in self.data

    def table(self, key: str, allowed: set[str], *, required: bool = True) -> "_Table":
        if key not in self.data:
            if required:
                raise self.error(key, "missing")
            return _Table(self.path, self._key(key), {}, allowed)
        return _Table(self.path, self._key(key), self.data[key], allowed)

    def number(self, key: str, default: float | None = None, *, positive: bool = False,
               nonneg: bool = False) -> float:
        if key not in self.data:
            if default is None:
                raise self.error(key, "missing")
            return default
        v = self.data[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
            raise self.error(key, f"expected a finite number, got {v!r}")
        if abs(v) > MAX_MAGNITUDE:
            raise self.error(key, f"implausibly large: {v!r} (limit {MAX_MAGNITUDE:g} in SI units)")
        if positive and v <= 0.0:
            raise self.error(key, f"must be positive, got {v!r}")
        if nonneg and v < 0.0:
            raise self.error(key, f"must not be negative, got {v!r}")
        return float(v)

    def string(self, key: str, default: str | None = None) -> str:
        if key not in self.data:
            if default is None:
                raise self.error(key, "missing")
            return default
        v = self.data[key]
        if not isinstance(v, str):
            raise self.error(key, f"expected a string, got {v!r}")
        return v

    def array(self, key: str, shape: tuple[int, ...], default: Any = None) -> np.ndarray:
        if key not in self.data:
            if default is None:
                raise self.error(key, "missing")
            return np.array(default, dtype=float)
        v = self.data[key]
        try:
            a = np.array(v, dtype=float)
        except (TypeError, ValueError):
            raise self.error(key, f"expected numbers of shape {shape}, got {v!r}") from None
        if a.shape != shape or not np.all(np.isfinite(a)):
            raise self.error(key, f"expected finite numbers of shape {shape}, got {v!r}")
        if np.abs(a).max(initial=0.0) > MAX_MAGNITUDE:
            raise self.error(key, f"implausibly large values (limit {MAX_MAGNITUDE:g} in SI units)")
        return a

    def range(self, key: str, default: tuple[float, float] | None = None) -> tuple[float, float]:
        a = self.array(key, (2,), default)
        if a[0] >= a[1]:
            raise self.error(key, f"min must be below max, got {a.tolist()}")
        return float(a[0]), float(a[1])


@dataclass(frozen=True)
class _Body:
    mass: float
    com: np.ndarray
    inertia: np.ndarray


def _body(table: _Table, key: str, default_mass: float, default_com=(0.0, 0.0, 0.0)) -> _Body:
    t = table.table(key, _BODY_KEYS, required=False)
    mass = t.number("mass", default_mass, nonneg=True)
    com = t.array("com", (3,), default_com)
    if t.has("inertia"):
        raw = np.array(t.data["inertia"], dtype=object)
        inertia = np.diag(t.array("inertia", (3,))) if raw.shape == (3,) else t.array(
            "inertia", (3, 3))
    else:
        inertia = np.eye(3) * mass * 1e-4
    _check_inertia(t, "inertia", mass, inertia)
    return _Body(mass, com, inertia)


def _check_inertia(t: _Table, key: str, mass: float, inertia: np.ndarray) -> None:
    if np.abs(inertia - inertia.T).max() > 1e-9 * max(1.0, np.abs(inertia).max()):
        raise t.error(key, "inertia matrix is not symmetric")
    ev = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
    if mass > 0.0 and ev.min() <= 0.0:
        raise t.error(key, f"inertia is not positive definite (eigenvalues {ev.tolist()})")
    if mass > 0.0 and (ev[0] + ev[1] < ev[2] * (1 - 1e-9)):
        raise t.error(key, f"principal moments {ev.tolist()} break the triangle inequality")
