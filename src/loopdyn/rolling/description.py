"""Rolling robots from TOML files whose keys are the seed's symbols (Sect. 12.5).

Two kinds (see docs/ROLLING.md):

- ``kind = "omni"``: :class:`OmniRobot`, three omnidirectional wheels in a Δ-array;
- ``kind = "diff-drive"``: :class:`DiffDriveRobot`, two coaxial driven wheels and a caster.

Shipped defaults: ``omni`` and ``diff-drive`` (``rolling/robots/*.toml``, each with the
source of its numbers). Every key is checked: unknown keys are named with the nearest
valid one, lengths and masses must be positive, damping non-negative, and wheel
inertias must satisfy the triangle inequality of an axisymmetric body (I ≤ 2 J).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..defaults import SHIPPED_ROLLING  # noqa: F401  (re-exported)
from ..documents import read_toml
from ..errors import InputError, did_you_mean
from ..fileutil import read_input_text

KINDS = ("omni", "diff-drive")
MAX_MAGNITUDE = 1e6  # as for the parallel robots: no SI value of a robot is larger


@dataclass(frozen=True)
class OmniRobot:
    """Three-wheeled robot with omnidirectional wheels in a Δ-array, α = π/2 (Sect. 12.5.2).

    Attributes:
        a: Hub height = wheel radius [m]. r: distance from C to each contact point [m].
        I: Wheel moment of inertia about its hub axis; J: about a diameter [kg·m²].
        m_w: Wheel mass; m_p: platform mass [kg]. H: platform moment of inertia about
            the vertical through C [kg·m²]. c: hub viscous damping [N·m·s/rad].
    """

    a: float
    r: float
    I: float
    J: float
    m_w: float
    H: float
    m_p: float
    c: float = 0.0
    name: str = "omni"
    source: str = ""

    kind = "omni"
    n_wheels = 3

    def __post_init__(self) -> None:
        _check(self, positive=("a", "r", "I", "J", "m_w", "H", "m_p"), nonneg=("c",))
        if self.I > 2.0 * self.J * (1 + 1e-12):
            raise InputError(None, "key I", f"wheel inertia I = {self.I:g} exceeds 2 J = "
                             f"{2 * self.J:g} (no rigid wheel has it)")

    @property
    def lam(self) -> float:
        """λ = a / (3 r) (Eq. 12.64)."""
        return self.a / (3.0 * self.r)


@dataclass(frozen=True)
class DiffDriveRobot:
    """Differential-drive robot with a caster wheel (Sect. 12.5.1, Fig. 12.6).

    Attributes:
        a: From the midpoint O of the wheel axle back to the platform mass center C [m]
            (negative: C ahead of the axle).
        b: From C back to the caster's swivel axis P [m] (P is a + b behind O).
        d: Caster trail, from P to the caster hub O₃, horizontally [m].
        h: Height of the swivel joint above the ground [m] (above the caster hub).
        l: Distance between the driven wheels [m]. r: Wheel radius, caster included [m].
        I, H: Driven-wheel moments of inertia about the axle and a diameter
            (J_w = diag(I, H, H)) [kg·m²]. m_w: driven-wheel mass [kg].
        m_c: Caster-wheel mass (uniform disk of radius r) [kg].
        m_b, I_b: Bracket mass [kg] and moment of inertia about the vertical through
            its mass center, the midpoint of P and O₃ [kg·m²].
        m_p, I_p: Platform mass [kg] and moment of inertia about the vertical through C.
        c1, c2, c3, c4: Viscous damping of the wheel-1 and wheel-2 axles, the caster
            axle and the caster swivel [N·m·s/rad].
    """

    a: float
    b: float
    d: float
    h: float
    l: float
    r: float
    I: float
    H: float
    m_w: float
    m_c: float
    m_b: float
    I_b: float
    m_p: float
    I_p: float
    c1: float = 0.0
    c2: float = 0.0
    c3: float = 0.0
    c4: float = 0.0
    name: str = "diff-drive"
    source: str = ""

    kind = "diff-drive"
    n_wheels = 2

    def __post_init__(self) -> None:
        _check(self, positive=("d", "h", "l", "r", "I", "H", "m_w", "m_c", "m_p", "I_p"),
               nonneg=("m_b", "I_b", "c1", "c2", "c3", "c4"), free=("a", "b"))
        if not self.a + self.b > 0.0:
            raise InputError(None, "key b", f"the caster axis must lie behind the wheel "
                             f"axle: a + b = {self.a + self.b:g} m must be positive")
        if not self.h > self.r:
            raise InputError(None, "key h", f"the swivel joint (h = {self.h:g} m) must lie "
                             f"above the caster hub (r = {self.r:g} m)")
        if self.I > 2.0 * self.H * (1 + 1e-12):
            raise InputError(None, "key I", f"wheel inertia I = {self.I:g} exceeds 2 H = "
                             f"{2 * self.H:g} (no rigid wheel has it)")

    @property
    def alpha(self) -> float:
        """α = (a + b) / l (Eq. 12.42)."""
        return (self.a + self.b) / self.l

    @property
    def delta(self) -> float:
        """δ = d / l (Eq. 12.42)."""
        return self.d / self.l

    @property
    def rho(self) -> float:
        """ρ = r / d (Eq. 12.42)."""
        return self.r / self.d

    @property
    def lam(self) -> float:
        """λ = a / l (Eq. 12.42)."""
        return self.a / self.l


RollingRobot = OmniRobot | DiffDriveRobot


def _check(robot: Any, *, positive: tuple[str, ...] = (), nonneg: tuple[str, ...] = (),
           free: tuple[str, ...] = ()) -> None:
    for key in positive + nonneg + free:
        v = getattr(robot, key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
            raise InputError(None, f"key {key}", f"expected a finite number, got {v!r}")
        if abs(v) > MAX_MAGNITUDE:
            raise InputError(None, f"key {key}", f"implausibly large: {v!r} (limit "
                             f"{MAX_MAGNITUDE:g} in SI units)")
        if key in positive and not v > 0.0:
            raise InputError(None, f"key {key}", f"must be positive, got {v!r}")
        if key in nonneg and v < 0.0:
            raise InputError(None, f"key {key}", f"must not be negative, got {v!r}")


_CLASSES: dict[str, type] = {"omni": OmniRobot, "diff-drive": DiffDriveRobot}


def _keys(cls: type) -> list[str]:
    return [f.name for f in fields(cls)]


def rolling_from_toml(text: str, source: str | Path) -> RollingRobot:
    """A rolling robot from TOML text (``source`` names the file in errors).

    Raises:
        InputError: Malformed TOML, unknown ``kind``, a missing, unknown or invalid key.
    """
    data = read_toml(text, source)
    if "kind" not in data:
        raise InputError(source, "key kind", f"missing (one of {', '.join(KINDS)})")
    kind = data.pop("kind")
    if kind not in _CLASSES:
        raise InputError(source, "key kind", f"{kind!r} is not one of {', '.join(KINDS)}"
                         f"{did_you_mean(kind, KINDS)}")
    cls = _CLASSES[kind]
    allowed = _keys(cls)
    for key in data:
        if key not in allowed:
            raise InputError(source, f"key {key}", f"unknown key for kind '{kind}'"
                             f"{did_you_mean(key, allowed)}")
    optional = {"c", "c1", "c2", "c3", "c4", "name", "source"}
    missing = [k for k in allowed if k not in data and k not in optional]
    if missing:
        raise InputError(source, f"key {missing[0]}", f"missing (kind '{kind}' needs "
                         f"{', '.join(k for k in allowed if k not in optional)})")
    for key in ("name", "source"):
        if key in data and not isinstance(data[key], str):
            raise InputError(source, f"key {key}", f"expected a string, got {data[key]!r}")
    data.setdefault("name", Path(str(source)).stem)
    try:
        return cls(**data)
    except InputError as err:
        raise InputError(source, err.where, err.reason) from None
    except TypeError as err:  # a non-number where a number belongs, caught by _check
        raise InputError(source, None, str(err)) from None


def shipped_rolling_text(name: str) -> str:
    """The TOML text of a shipped rolling robot."""
    return resources.files("loopdyn.rolling").joinpath("robots", f"{name}.toml").read_text(
        encoding="utf-8")


def load_rolling(robot: str | Path | RollingRobot) -> RollingRobot:
    """A shipped rolling robot (``omni``, ``diff-drive``), a ``.toml`` file, or the robot itself.

    Raises:
        InputError: Unknown name, missing or malformed file, invalid key.
    """
    if isinstance(robot, (OmniRobot, DiffDriveRobot)):
        return robot
    text = str(robot)
    if text in SHIPPED_ROLLING:
        return rolling_from_toml(shipped_rolling_text(text), text)
    path = Path(text)
    if path.suffix.lower() == ".toml":
        return rolling_from_toml(read_input_text(path), path)
    raise InputError(text, None, "not a shipped rolling robot (" + ", ".join(SHIPPED_ROLLING)
                     + ") or a .toml file" + did_you_mean(path.name, SHIPPED_ROLLING))
