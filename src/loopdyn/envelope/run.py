"""A whole envelope sweep: the poses, the tasks run, the results gathered and summed up
per actuator (the requirements) and per pose (the margins, the violations)."""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..sizing import NO_RATING
from . import sweep
from .spec import EnvelopeSpec

Array = np.ndarray


@dataclass
class Actuator:
    """What one actuator must do over the envelope (the requirements' row)."""

    index: int  # 0-based
    name: str  # "leg 3 (leg3_slide)"
    prismatic: bool
    effort: float  # max |φ| over every reachable pose, velocity and acceleration
    effort_limit: float  # NaN: no rating
    effort_pose: int  # index of the pose where it is reached
    effort_sign: float
    effort_velocity: Array  # (6,) the velocity there (DOFS order)
    effort_acceleration: Array  # (6,) the acceleration vertex there
    effort_at_rest: float  # max |φ| at rest over the poses (the static load)
    rate: float  # max |q̇|
    rate_limit: float
    rate_pose: int
    rate_velocity: Array  # (6,) the velocity vertex

    @property
    def units(self) -> tuple[str, str]:
        return ("N", "m/s") if self.prismatic else ("N m", "rad/s")

    @property
    def effort_margin(self) -> float:
        """The fraction of the rating left at the worst case (negative: over it)."""
        return 1.0 - self.effort / self.effort_limit

    @property
    def rate_margin(self) -> float:
        return 1.0 - self.rate / self.rate_limit


@dataclass
class EnvelopeResult:
    """Everything an envelope run found, per pose (arrays of n) and per actuator.

    ``fields`` holds the per-pose arrays of :func:`loopdyn.envelope.sweep.run_task`
    concatenated in pose order (NaN where a pose is not reachable); ``status`` (n,)
    indexes :data:`loopdyn.envelope.sweep.STATUS`; ``messages`` says why.
    """

    robot_name: str
    spec: EnvelopeSpec
    offsets: Array  # (n, 6) from home
    home: Array  # (6,) xyz and rpy of home
    status: Array
    messages: list[str]
    fields: dict[str, Array]
    actuators: list[Actuator]
    effort_limit: Array
    velocity_limit: Array
    mass: float  # platform mass with the payload [kg]
    seconds: float  # wall time of the sweep
    task_seconds: Array  # each task's own time
    workers: str  # how the tasks ran: "1 process", "2 processes", "dask tcp://..."
    pids: int = 0  # distinct worker processes seen
    _violations: list | None = field(default=None, repr=False)

    @property
    def reachable(self) -> Array:
        return self.status == 0

    def effort_margin(self) -> tuple[Array, Array]:
        """Per pose the worst actuator's effort margin 1 − max|φ_i|/rating_i (NaN where
        unreachable or unrated) and which actuator (0-based, −1 where none)."""
        return _worst(self.fields["effort"], self.effort_limit)

    def rate_margin(self) -> tuple[Array, Array]:
        return _worst(self.fields["rate"], self.velocity_limit)

    def violations(self) -> list[Violation]:
        """Every pose out of reach or where a rating is exceeded, in pose order."""
        if self._violations is not None:
            return self._violations
        with np.errstate(invalid="ignore", divide="ignore"):
            e_ratio = self.fields["effort"] / self.effort_limit
            r_ratio = self.fields["rate"] / self.velocity_limit
        e_over, r_over = e_ratio > 1, r_ratio > 1
        rows = []
        for i in np.flatnonzero((self.status != 0) | e_over.any(axis=1) | r_over.any(axis=1)):
            if self.status[i]:
                rows.append(Violation(int(i), sweep.STATUS[self.status[i]], (), np.nan, (),
                                      np.nan, self.messages[i]))
                continue
            ev, rv = tuple(np.flatnonzero(e_over[i])), tuple(np.flatnonzero(r_over[i]))
            kind = "+".join(k for k, v in (("effort", ev), ("rate", rv)) if v)
            em, rm = float(np.nanmax(e_ratio[i])), float(np.nanmax(r_ratio[i]))
            words = []
            if ev:
                words.append(f"effort over the rating on {_legs(ev)} (up to {100 * em:.4g} %)")
            if rv:
                words.append(f"rate over the rating on {_legs(rv)} (up to {100 * rm:.4g} %)")
            rows.append(Violation(int(i), kind, ev, em, rv, rm, "; ".join(words)))
        self._violations = rows
        return rows


@dataclass(frozen=True)
class Violation:
    """A pose out of reach (``kind`` a :data:`~loopdyn.envelope.sweep.STATUS` name) or
    where ratings are exceeded (``kind`` ``effort``, ``rate`` or ``effort+rate``): the
    actuators over (0-based) and the largest requirement-to-rating ratio."""

    pose: int
    kind: str
    effort_over: tuple
    effort_ratio: float
    rate_over: tuple
    rate_ratio: float
    message: str


def _legs(idx) -> str:
    return ("leg " if len(idx) == 1 else "legs ") + ", ".join(str(j + 1) for j in idx)


def _worst(values: Array, limits: Array) -> tuple[Array, Array]:
    with np.errstate(invalid="ignore", divide="ignore"):
        margin = 1.0 - values / limits
    bad = np.isnan(margin).all(axis=1)
    filled = np.where(np.isnan(margin), np.inf, margin)
    which = np.where(bad, -1, np.argmin(filled, axis=1))
    return np.where(bad, np.nan, filled.min(axis=1)), which


def ratings(robot, spec: EnvelopeSpec) -> tuple[Array, Array]:
    """The actuators' effort and rate ratings: the SPEC's ``[limits]``, else the leg
    URDFs' ``<limit effort velocity>`` (NaN where there is none)."""
    eff = np.array([leg.effort_limit[leg.k] for leg in robot.legs], dtype=float)
    vel = np.array([leg.velocity_limit[leg.k] for leg in robot.legs], dtype=float)
    eff = np.where((eff > 0) & (eff < NO_RATING), eff, np.nan)
    vel = np.where((vel > 0) & (vel < NO_RATING), vel, np.nan)
    if spec.effort_limit is not None:
        eff = spec.effort_limit.astype(float)
    if spec.velocity_limit is not None:
        vel = spec.velocity_limit.astype(float)
    return eff, vel


def default_jobs() -> int:
    """Worker processes by default: the cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def run_envelope(robot: str, spec: EnvelopeSpec, *, jobs: int = 1, dask: str | None = None,
                 client: object | None = None,
                 progress: Callable[[int, int], None] | None = None,
                 rating: str | None = None) -> EnvelopeResult:
    """Sweep the envelope ``spec`` of the robot ``robot`` (a ROBOT argument: shipped
    name or file).

    Args:
        jobs: Worker processes on this machine (1: this process only).
        dask: A Dask scheduler's address; ``client``: a ``distributed.Client``.
        rating: ``NAME=EFFORT[:VELOCITY],...`` (the command line's ``--rating``): these
            actuators' ratings in place of the SPEC's ``[limits]`` and the URDFs'.
    Raises:
        InputError, ModelError: Bad robot or envelope; no pose of the envelope reachable.
    """
    argument = sweep.robot_argument(robot)
    model = sweep.load_robot(argument, spec.payload)  # refuses a bad robot before any work
    eff_limit, vel_limit = ratings(model, spec)
    from ..limits import rating_option

    for k, effort, rate in rating_option(rating, [f"f{i + 1}" for i in range(len(model.legs))],
                                         [leg.joint_names[leg.k] for leg in model.legs]
                                         ) or ():
        eff_limit[k] = effort
        if rate is not None:
            vel_limit[k] = rate
    offsets = sweep.pose_offsets(spec)
    tasks = sweep.make_tasks(argument, spec, offsets, eff_limit)
    start = time.perf_counter()
    results = sweep.run_tasks(tasks, jobs=jobs, dask=dask, client=client, progress=progress)
    seconds = time.perf_counter() - start
    n = len(offsets)
    status = np.concatenate([r["status"] for r in results])
    messages = [m for r in results for m in r["messages"]]
    skip = {"first", "n", "status", "messages", "seconds", "samples", "pid"}
    fields = {k: np.concatenate([r[k] for r in results]) for k in results[0] if k not in skip}
    ok = np.flatnonzero(status == 0)
    source = spec.source or "SPEC"
    if not len(ok):
        first = next(m for m in messages if m)
        raise InputError(source, None, f"no pose of the envelope is reachable ({n} poses; "
                         f"the first: {first})")
    legs = model.legs
    actuators = []
    for j, leg in enumerate(legs):
        e = fields["effort"][ok, j]
        i_e = int(ok[np.argmax(e)])
        r = fields["rate"][ok, j]
        i_r = int(ok[np.argmax(r)])
        actuators.append(Actuator(
            j, f"leg {j + 1} ({leg.joint_names[leg.k]})", bool(leg.prismatic[leg.k]),
            float(e.max()), float(eff_limit[j]), i_e, float(fields["effort_sign"][i_e, j]),
            fields["effort_velocity"][i_e, j].copy(),
            fields["effort_acceleration"][i_e, j].copy(),
            float(np.abs(fields["g"][ok, j]).max()), float(r.max()), float(vel_limit[j]),
            i_r, fields["rate_velocity"][i_r, j].copy()))
    if dask is not None or client is not None:
        workers = f"dask {dask or 'client'}"
    else:
        k = max(1, min(jobs, len(tasks)))
        workers = "1 process" if k == 1 else f"{k} processes"
    return EnvelopeResult(
        model.name, spec, offsets, np.concatenate([model.home.p, model.home.rpy]), status,
        messages, fields, actuators, eff_limit, vel_limit, model.mass, seconds,
        np.array([r["seconds"] for r in results]), workers, len({r["pid"] for r in results}))
