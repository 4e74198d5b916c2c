"""The motion envelope file (``SPEC.toml``) of ``loopdyn envelope``: read and checked.

The format is documented in docs/ENVELOPE.md. In short: one table per coordinate the
envelope moves (:class:`Coordinates`: a platform's or a task frame's degrees of freedom
``surge`` x, ``sway`` y, ``heave`` z, ``roll``, ``pitch``, ``yaw``, or a mechanism's
actuated joints by name), each with the excursion about home, the velocity and the
acceleration (datasheet ± values; angles in radians, or in degrees with the ``_deg``
keys); ``[sampling]`` (a grid or a Sobol sample of the excursion box); optional
``[payload]`` and ``[limits]``.

Every error is an :class:`~loopdyn.errors.InputError` naming the file and the key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..defaults import DEFAULT_MAX_CONDITION
from ..documents import read_toml
from ..errors import InputError, did_you_mean
from ..fileutil import read_input_text

DOFS = ("surge", "sway", "heave", "roll", "pitch", "yaw")
"""The platform's degrees of freedom in the order of every array of this package:
x, y, z of the platform-frame origin, then the rotations about the world x, y, z axes."""
ANGULAR = np.array([False, False, False, True, True, True])
QUANTITIES = ("excursion", "velocity", "acceleration")
UNITS = {False: ("m", "m/s", "m/s^2"), True: ("rad", "rad/s", "rad/s^2")}

_OTHER_TABLES = {"title", "sampling", "payload", "limits"}
_LINEAR_KEYS = set(QUANTITIES)
_ANGULAR_KEYS = _LINEAR_KEYS | {f"{q}_deg" for q in QUANTITIES}
_SAMPLING_KEYS = {"method", "points", "samples", "seed", "chunk"}
_PAYLOAD_KEYS = {"mass", "com", "inertia"}
_LIMIT_KEYS = {"effort", "velocity", "max_condition"}
METHODS = ("grid", "sobol")

MAX_POSES = 250_000  # poses a sweep may have (a bound on time and memory: some 2 kB a pose)
MAX_GRID = 101  # grid points per axis
MAX_LINEAR = 100.0  # [m, m/s, m/s^2] no motion base moves farther or faster
MAX_ANGULAR = 1e3  # [rad, rad/s, rad/s^2]
MAX_CHUNK = 588  # poses per task: 588 x 34 samples stay within the kernels built ahead of time
DEFAULT_CHUNK = 128
SHIPPED_SPECS = ("flight-simulator-envelope",)  # shipped examples, by name


@dataclass(frozen=True)
class Coordinates:
    """What an envelope moves: the tables' names, which of them are angles, the names of
    their columns in the output files (positions, velocities, accelerations), and the
    actuators' count (for the ``[limits]`` lists). ``platform``: the six degrees of
    freedom of a pose (x y z roll pitch yaw, velocities v and ω), as a Stewart
    platform's or a task frame's."""

    names: tuple[str, ...]
    angular: np.ndarray
    columns: tuple[str, ...]
    velocity_columns: tuple[str, ...]
    acceleration_columns: tuple[str, ...]
    actuators: int = 6
    what: str = "degree of freedom"

    @property
    def size(self) -> int:
        return len(self.names)


POSE_COLUMNS = ("x", "y", "z", "roll", "pitch", "yaw")
VELOCITY_COLUMNS = ("vx", "vy", "vz", "wx", "wy", "wz")
ACCELERATION_COLUMNS = ("ax", "ay", "az", "dwx", "dwy", "dwz")


def task_coordinates(indices, actuators: int) -> Coordinates:
    """The masked degrees of freedom (indices into x y z roll pitch yaw) of a task frame."""
    k = list(indices)
    return Coordinates(tuple(DOFS[i] for i in k), ANGULAR[k].copy(),
                       tuple(POSE_COLUMNS[i] for i in k),
                       tuple(VELOCITY_COLUMNS[i] for i in k),
                       tuple(ACCELERATION_COLUMNS[i] for i in k), actuators)


def joint_coordinates(names, angular, actuators: int) -> Coordinates:
    """A mechanism's actuated joints as the envelope's coordinates (velocity and
    acceleration columns ``<name>_d``, ``<name>_dd``, as in joint trajectories)."""
    names = tuple(names)
    return Coordinates(names, np.asarray(angular, dtype=bool), names,
                       tuple(f"{n}_d" for n in names), tuple(f"{n}_dd" for n in names),
                       actuators, "actuated joint")


PLATFORM = task_coordinates(range(6), 6)
"""A Stewart platform's six degrees of freedom and six actuators (version 1)."""


@dataclass(frozen=True)
class Payload:
    """A rigid payload fixed to the platform: mass [kg], its mass center [m] in platform
    axes, its inertia about that center [kg m^2] in platform axes."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray

    def key(self) -> tuple:
        return (self.mass, tuple(self.com), tuple(self.inertia.ravel()))


@dataclass(frozen=True)
class EnvelopeSpec:
    """A motion envelope, SI units, arrays in the order of ``coords`` (d coordinates;
    a platform's: :data:`DOFS`).

    Attributes:
        excursion: (d, 2) lowest and highest offset from home of each coordinate
            [m, rad] (position added to home's, angles added to home's rpy).
        velocity, acceleration: (d,) half-ranges: every velocity (acceleration) with
            |component k| <= velocity[k] (acceleration[k]) is in the envelope.
        method: ``grid`` or ``sobol``; ``points``: grid points per axis (d,);
            ``samples``/``seed``: the Sobol sample; ``chunk``: poses per task.
        payload: Added to the platform (the task frame's body), or None.
        effort_limit, velocity_limit: (actuators,) ratings replacing the robot's, or
            None.
        max_condition: Poses where the scaled condition number of T is larger are
            reported as near-singular.
    """

    excursion: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    method: str = "grid"
    points: tuple[int, ...] = (5,) * 6
    samples: int = 1024
    seed: int = 0
    chunk: int = DEFAULT_CHUNK
    payload: Payload | None = None
    effort_limit: np.ndarray | None = None
    velocity_limit: np.ndarray | None = None
    max_condition: float = DEFAULT_MAX_CONDITION
    title: str = ""
    source: str = ""
    text: str = field(default="", repr=False)
    coords: Coordinates = PLATFORM

    @property
    def moving(self) -> np.ndarray:
        """Degrees of freedom whose excursion range is not a single value."""
        return self.excursion[:, 1] > self.excursion[:, 0]


class _Table:
    """A TOML table with its file and key path, for one-line errors."""

    def __init__(self, path: str, prefix: str, data: Any, allowed: set[str]) -> None:
        self.path, self.prefix = path, prefix
        if not isinstance(data, dict):
            raise InputError(path, f"key {prefix}" if prefix else None, "expected a table")
        self.data = data
        for key in data:
            if key not in allowed:
                raise InputError(path, f"key {self.name(key)}",
                                 f"unknown key{did_you_mean(key, allowed)}")

    def name(self, key: str) -> str:
        return f"{self.prefix}.{key}" if self.prefix else key

    def error(self, key: str, reason: str) -> InputError:
        return InputError(self.path, f"key {self.name(key)}", reason)

    def number(self, key: str, *, limit: float = 1e12, nonneg: bool = False) -> float:
        v = self.data[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self.error(key, f"expected a finite number, got {v!r}")
        if nonneg and v < 0:
            raise self.error(key, f"must not be negative, got {v!r} (the value is a ± "
                             "half-range)")
        if abs(v) > limit:
            raise self.error(key, f"implausibly large: {v!r} (limit {limit:g})")
        return float(v)

    def integer(self, key: str, lo: int, hi: int) -> int:
        v = self.data[key]
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(key, f"expected an integer, got {v!r}")
        if not lo <= v <= hi:
            raise self.error(key, f"must be from {lo} to {hi}, got {v}")
        return int(v)

    def numbers(self, key: str, n: int, *, limit: float = 1e12, nonneg: bool = False
                ) -> np.ndarray:
        """A number (the same for all n) or a list of n numbers."""
        v = self.data[key]
        if isinstance(v, list):
            if len(v) != n:
                raise self.error(key, f"expected one number or a list of {n}, got {len(v)}")
            sub = _Table(self.path, self.name(key), {str(i): x for i, x in enumerate(v)},
                         {str(i) for i in range(n)})
            return np.array([sub.number(str(i), limit=limit, nonneg=nonneg) for i in range(n)])
        return np.full(n, self.number(key, limit=limit, nonneg=nonneg))


def _dof(top: _Table, name: str, angular: bool) -> tuple[np.ndarray, float, float]:
    """(excursion (lo, hi), velocity, acceleration) of one degree of freedom."""
    if name not in top.data:
        return np.zeros(2), 0.0, 0.0
    t = _Table(top.path, name, top.data[name], _ANGULAR_KEYS if angular else _LINEAR_KEYS)
    limit = MAX_ANGULAR if angular else MAX_LINEAR
    values: dict[str, Any] = {}
    for q in QUANTITIES:
        keys = [k for k in (q, f"{q}_deg") if k in t.data]
        if len(keys) == 2:
            raise t.error(f"{q}_deg", f"give {name}.{q} [rad] or {name}.{q}_deg, not both")
        if not keys:
            values[q] = np.zeros(2) if q == "excursion" else 0.0
            continue
        key = keys[0]
        scale = math.pi / 180.0 if key.endswith("_deg") else 1.0
        raw = t.data[key]
        if q == "excursion" and isinstance(raw, list):
            pair = t.numbers(key, 2, limit=limit / scale) * scale
            if pair[0] > pair[1]:
                raise t.error(key, f"expected [lowest, highest], got {raw!r} (lowest above "
                              "highest)")
            values[q] = pair
        else:
            x = t.number(key, limit=limit / scale, nonneg=True) * scale
            values[q] = np.array([-x, x]) if q == "excursion" else x
    return values["excursion"], values["velocity"], values["acceleration"]


def parse_spec(text: str, source: str = "SPEC.toml", coords: Coordinates = PLATFORM
               ) -> EnvelopeSpec:
    """An envelope from the text of its TOML file, for the coordinates ``coords`` (its
    tables; by default a platform's six degrees of freedom).

    Raises:
        InputError: Malformed TOML, an unknown key (with the nearest known one), a
            negative or reversed range, a value of the wrong type or too large.
    """
    data = read_toml(text, source)
    names, d = coords.names, coords.size
    _other_coordinates(data, source, coords)
    top = _Table(source, "", data, set(names) | _OTHER_TABLES)
    title = data.get("title", "")
    if not isinstance(title, str):
        raise top.error("title", f"expected a string, got {title!r}")
    exc, vel, acc = np.zeros((d, 2)), np.zeros(d), np.zeros(d)
    for k, name in enumerate(names):
        exc[k], vel[k], acc[k] = _dof(top, name, bool(coords.angular[k]))
    if not any(name in data for name in names):
        raise InputError(source, None, f"no {coords.what} given: expected tables "
                         + ", ".join(f"[{n}]" for n in names))
    kwargs: dict[str, Any] = {}
    s = _Table(source, "sampling", data.get("sampling", {}), _SAMPLING_KEYS)
    method = s.data.get("method", "grid")
    if method not in METHODS:
        raise s.error("method", f"expected one of {', '.join(METHODS)}, got {method!r}"
                      + did_you_mean(method, METHODS))
    kwargs["method"] = method
    if method == "grid":
        for key in ("samples", "seed"):
            if key in s.data:
                raise s.error(key, "is for method = \"sobol\"; a grid takes points "
                              "(per axis)")
        if "points" in s.data:
            pts = s.numbers("points", d, limit=MAX_GRID)
            if np.any(pts != np.round(pts)) or np.any(pts < 1):
                raise s.error("points", f"expected whole numbers from 1 to {MAX_GRID}, got "
                              f"{s.data['points']!r}")
            kwargs["points"] = tuple(int(p) for p in pts)
        count = math.prod(p if m else 1 for p, m in
                          zip(kwargs.get("points", (5,) * d), exc[:, 1] > exc[:, 0]))
    else:
        if "points" in s.data:
            raise s.error("points", "is for method = \"grid\"; a Sobol sample takes "
                          "samples (in all)")
        if "samples" in s.data:
            kwargs["samples"] = s.integer("samples", 1, MAX_POSES)
        if "seed" in s.data:
            kwargs["seed"] = s.integer("seed", 0, 2**31 - 1)
        count = kwargs.get("samples", 1024)
    if count > MAX_POSES:
        raise s.error("points", f"{count} poses: more than the {MAX_POSES} a sweep may have")
    if "chunk" in s.data:
        kwargs["chunk"] = s.integer("chunk", 1, MAX_CHUNK)
    if "payload" in data:
        kwargs["payload"] = _payload(_Table(source, "payload", data["payload"], _PAYLOAD_KEYS))
    if "limits" in data:
        lim = _Table(source, "limits", data["limits"], _LIMIT_KEYS)
        for key, name in (("effort", "effort_limit"), ("velocity", "velocity_limit")):
            if key in lim.data:
                values = lim.numbers(key, coords.actuators, nonneg=True)
                if np.any(values <= 0):
                    raise lim.error(key, f"must be positive, got {lim.data[key]!r}")
                kwargs[name] = values
        if "max_condition" in lim.data:
            c = lim.number("max_condition")
            if not c >= 1:
                raise lim.error("max_condition", f"must be at least 1, got {c!r}")
            kwargs["max_condition"] = c
    kwargs.setdefault("points", (5,) * d)
    return EnvelopeSpec(exc, vel, acc, title=title, source=source, text=text,
                        coords=coords, **kwargs)


def _other_coordinates(data: dict, source: str, coords: Coordinates) -> None:
    """A table of a platform's degree of freedom that these coordinates do not have
    (a task mask without it, a joint-space envelope), refused as such."""
    if not isinstance(data, dict):
        return
    for key in data:
        if key in DOFS and key not in coords.names:
            have = ", ".join(f"[{n}]" for n in coords.names)
            raise InputError(source, f"key {key}", f"this envelope moves {have}: [{key}] "
                             "is not among them (a task mask without it, or a joint-space "
                             "envelope: give --task FRAME[:MASK] for a task-space one)")


def _payload(t: _Table) -> Payload:
    if "mass" not in t.data:
        raise t.error("mass", "missing")
    mass = t.number("mass", limit=1e6, nonneg=True)
    if mass <= 0:
        raise t.error("mass", f"must be positive, got {mass!r}")
    com = t.numbers("com", 3, limit=1e3) if "com" in t.data else np.zeros(3)
    if "inertia" not in t.data:
        inertia = np.zeros((3, 3))  # a point mass
    else:
        raw = t.data["inertia"]
        if isinstance(raw, list) and raw and all(isinstance(r, list) for r in raw):
            if len(raw) != 3:
                raise t.error("inertia", "expected three numbers (principal moments) or a "
                              "3x3 matrix")
            rows = [_Table(t.path, f"{t.name('inertia')}[{i}]", {"row": r}, {"row"})
                    .numbers("row", 3, limit=1e6) for i, r in enumerate(raw)]
            inertia = np.array(rows)
        else:
            inertia = np.diag(t.numbers("inertia", 3, limit=1e6))
        if np.abs(inertia - inertia.T).max() > 1e-9 * max(1.0, np.abs(inertia).max()):
            raise t.error("inertia", "the inertia matrix is not symmetric")
        ev = np.linalg.eigvalsh(inertia)
        if ev.min() < 0 or ev[0] + ev[1] < ev[2] * (1 - 1e-9):
            raise t.error("inertia", f"principal moments {np.round(ev, 6).tolist()} are not "
                          "those of a body (negative, or breaking the triangle inequality)")
    return Payload(mass, com, inertia)


def read_spec(path: str | Path, coords: Coordinates = PLATFORM) -> EnvelopeSpec:
    """The envelope in the file ``path`` (or a shipped example by name, e.g.
    ``flight-simulator-envelope``), for the coordinates ``coords``.

    Raises:
        InputError: As :func:`parse_spec`, or the file cannot be read.
    """
    text_path = str(path)
    if text_path in SHIPPED_SPECS and not Path(text_path).exists():
        from ..description.shipped import shipped_text  # (the same folder of .toml files)

        return parse_spec(shipped_text(text_path), f"{text_path}.toml", coords)
    if Path(text_path).suffix.lower() != ".toml":
        raise InputError(text_path, None, "an envelope is a .toml file (or a shipped "
                         "example: " + ", ".join(SHIPPED_SPECS) + ")"
                         + did_you_mean(Path(text_path).name, SHIPPED_SPECS))
    return parse_spec(read_input_text(path), text_path, coords)
