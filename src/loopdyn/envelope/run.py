"""A whole envelope sweep: the poses, the tasks run, the results gathered and summed up
per actuator (the requirements) and per pose (the margins, the violations)."""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..loading import is_mechanism
from ..sizing import NO_RATING
from . import sweep
from .spec import PLATFORM, Coordinates, EnvelopeSpec

Array = np.ndarray


@dataclass
class Actuator:
    """What one actuator must do over the envelope (the requirements' row)."""

    index: int  # 0-based
    name: str  # "leg 3 (leg3_slide)"; a mechanism's: its actuated joint
    prismatic: bool
    effort: float  # max |φ| over every reachable pose, velocity and acceleration
    effort_limit: float  # NaN: no rating
    effort_pose: int  # index of the pose where it is reached
    effort_sign: float
    effort_velocity: Array  # (d,) the velocity there (the coordinates' order)
    effort_acceleration: Array  # (d,) the acceleration vertex there
    effort_at_rest: float  # max |φ| at rest over the poses (the static load)
    rate: float  # max |q̇|
    rate_limit: float
    rate_pose: int
    rate_velocity: Array  # (d,) the velocity vertex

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
    offsets: Array  # (n, d) from home
    home: Array  # (d,) home's coordinates: a platform's xyz and rpy
    status: Array
    messages: list[str]
    fields: dict[str, Array]
    actuators: list[Actuator]
    effort_limit: Array
    velocity_limit: Array
    mass: float  # platform (task body) mass with the payload [kg]; NaN: no task
    seconds: float  # wall time of the sweep
    task_seconds: Array  # each task's own time
    workers: str  # how the tasks ran: "1 process", "2 processes", "dask tcp://..."
    pids: int = 0  # distinct worker processes seen
    # the efforts' and rates' column stems (f1…, qd1… for a platform; a mechanism's
    # actuated joints, <name>.qd)
    columns: tuple[tuple[str, ...], tuple[str, ...]] = (
        tuple(f"f{j + 1}" for j in range(6)), tuple(f"qd{j + 1}" for j in range(6)))
    task: str | None = None  # a mechanism's task frame and mask (FRAME:MASK)
    _violations: list | None = field(default=None, repr=False)

    @property
    def reachable(self) -> Array:
        return self.status == 0

    @property
    def platform(self) -> bool:
        """Whether the coordinates are a whole platform pose (the version-1 layout)."""
        return self.spec.coords.names == PLATFORM.names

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
                words.append(f"effort over the rating on {self._legs(ev)} (up to "
                             f"{100 * em:.4g} %)")
            if rv:
                words.append(f"rate over the rating on {self._legs(rv)} (up to "
                             f"{100 * rm:.4g} %)")
            rows.append(Violation(int(i), kind, ev, em, rv, rm, "; ".join(words)))
        self._violations = rows
        return rows

    def _legs(self, idx) -> str:
        """Actuators by number (a platform's legs) or by name (a mechanism's)."""
        if self.task is None and self.spec.coords.names == PLATFORM.names:
            return ("leg " if len(idx) == 1 else "legs ") + ", ".join(str(j + 1) for j in idx)
        return ", ".join(self.columns[0][j] for j in idx)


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
    return _ratings([leg.effort_limit[leg.k] for leg in robot.legs],
                    [leg.velocity_limit[leg.k] for leg in robot.legs], spec)


def _ratings(effort, rate, spec: EnvelopeSpec, option: str | None = None,
             names: list[str] | None = None, joints: list[str] | None = None
             ) -> tuple[Array, Array]:
    """The model's ratings ``effort``, ``rate`` (NaN where none: not positive, or
    Pinocchio's no-limit value), replaced by the SPEC's ``[limits]``, then by
    ``--rating`` (``option``, its NAMEs among ``names`` or ``joints``)."""
    from ..limits import rating_option

    eff, vel = np.asarray(effort, dtype=float), np.asarray(rate, dtype=float)
    eff = np.where((eff > 0) & (eff < NO_RATING), eff, np.nan)
    vel = np.where((vel > 0) & (vel < NO_RATING), vel, np.nan)
    if spec.effort_limit is not None:
        eff = spec.effort_limit.astype(float)
    if spec.velocity_limit is not None:
        vel = spec.velocity_limit.astype(float)
    for k, e, r in rating_option(option, names or [], joints or []) or ():
        eff[k] = e
        if r is not None:
            vel[k] = r
    return eff, vel


def default_jobs() -> int:
    """Worker processes by default: the cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def coordinates(robot: str, task: str | None = None, loops: str | None = None
                ) -> Coordinates:
    """The coordinates an envelope of ``robot`` moves (its SPEC's tables): a
    platform's six degrees of freedom, or a mechanism's (:func:`loopdyn.envelope.
    mechanism.coordinates_of`).

    Raises:
        InputError, ModelError, ClosureError: A bad model.
    """
    if not is_mechanism(robot, task, loops):
        return PLATFORM
    from .mechanism import coordinates_of, load_model

    return coordinates_of(load_model(sweep.robot_argument(robot), None, task,
                                     _argument(loops)).mech)


def _argument(path: str | None) -> str | None:
    return None if path is None else sweep.robot_argument(path)


def run_envelope(robot: str, spec: EnvelopeSpec, *, jobs: int = 1, dask: str | None = None,
                 client: object | None = None,
                 progress: Callable[[int, int], None] | None = None,
                 rating: str | None = None, task: str | None = None,
                 loops: str | None = None) -> EnvelopeResult:
    """Sweep the envelope ``spec`` of the robot ``robot`` (a MODEL argument: shipped
    name or file; ``spec`` read for its :func:`coordinates`).

    Args:
        jobs: Worker processes on this machine (1: this process only).
        dask: A Dask scheduler's address; ``client``: a ``distributed.Client``.
        rating: ``NAME=EFFORT[:VELOCITY],...`` (the command line's ``--rating``): these
            actuators' ratings in place of the SPEC's ``[limits]`` and the model's.
        task, loops: A mechanism's ``--task FRAME[:MASK]`` (a task-space envelope; else
            a joint-space one) and ``--loops`` file.
    Raises:
        InputError, ModelError: Bad robot or envelope; no pose of the envelope reachable.
    """
    argument = sweep.robot_argument(robot)
    mechanism = is_mechanism(robot, task, loops)
    if mechanism:
        return _run_mechanism(argument, spec, jobs, dask, client, progress, rating, task,
                              _argument(loops))
    if spec.coords is not PLATFORM and spec.coords.names != PLATFORM.names:
        raise InputError(spec.source or "SPEC", None, "this envelope was read for a "
                         "mechanism's coordinates, not a platform's")
    model = sweep.load_robot(argument, spec.payload)  # refuses a bad robot before any work
    eff_limit, vel_limit = _ratings(
        [leg.effort_limit[leg.k] for leg in model.legs],
        [leg.velocity_limit[leg.k] for leg in model.legs], spec, rating,
        [f"f{i + 1}" for i in range(len(model.legs))],
        [leg.joint_names[leg.k] for leg in model.legs])
    offsets = sweep.pose_offsets(spec)
    tasks = sweep.make_tasks(argument, spec, offsets, eff_limit)
    results, seconds, workers = _run(tasks, jobs, dask, client, progress)
    legs = model.legs
    names = [f"leg {j + 1} ({leg.joint_names[leg.k]})" for j, leg in enumerate(legs)]
    prismatic = [bool(leg.prismatic[leg.k]) for leg in legs]
    return _gather(model.name, spec, offsets, np.concatenate([model.home.p, model.home.rpy]),
                   results, names, prismatic, eff_limit, vel_limit, model.mass, seconds,
                   workers)


def _run(tasks, jobs, dask, client, progress) -> tuple[list[dict], float, str]:
    start = time.perf_counter()
    results = sweep.run_tasks(tasks, jobs=jobs, dask=dask, client=client, progress=progress)
    seconds = time.perf_counter() - start
    if dask is not None or client is not None:
        workers = f"dask {dask or 'client'}"
    else:
        k = max(1, min(jobs, len(tasks)))
        workers = "1 process" if k == 1 else f"{k} processes"
    return results, seconds, workers


def _run_mechanism(argument: str, spec: EnvelopeSpec, jobs, dask, client, progress,
                   rating: str | None, task: str | None, loops: str | None
                   ) -> EnvelopeResult:
    from ..limits import mechanism_negative_ratings, mechanism_ratings
    from ..mechanism.conditioning import linear_velocities
    from ..mechanism.kinematics import Scratch
    from ..mechanism.kinematics import coordinates as coords_at
    from .mechanism import body_mass, coordinates_of, load_model

    asm = load_model(argument, spec.payload, task, loops)
    mech = asm.mech
    want = coordinates_of(mech)
    if spec.coords.names != want.names:
        raise InputError(spec.source or "SPEC", None, "this envelope was read for other "
                         f"coordinates than the model's ({', '.join(want.names)})")
    names = list(mech.actuated)
    eff, vel = mechanism_ratings(mech)
    negative = mechanism_negative_ratings(mech)
    if negative is not None:  # an asymmetric range: the envelope sizes to its weaker side
        eff = np.where(np.isfinite(negative), np.minimum(eff, negative), eff)
    eff, vel = _ratings(eff, vel, spec, rating, names, names)
    offsets = sweep.pose_offsets(spec)
    tasks = sweep.make_tasks(argument, spec, offsets, eff, mechanism=True, task=task,
                             loops=loops)
    results, seconds, workers = _run(tasks, jobs, dask, client, progress)
    prismatic = linear_velocities(mech)[np.asarray(mech.act_v, dtype=int)].tolist()
    home = coords_at(mech, Scratch.of(mech), asm.q_home)
    res = _gather(mech.name, spec, offsets, home, results, names, prismatic, eff, vel,
                  body_mass(mech), seconds, workers)
    res.columns = (tuple(names), tuple(f"{n}.qd" for n in names))
    res.task = None if mech.task is None else f"{mech.task.frame}:{mech.task.mask}"
    return res


def _gather(name: str, spec: EnvelopeSpec, offsets: Array, home: Array, results: list[dict],
            names: list[str], prismatic: list[bool], eff_limit: Array, vel_limit: Array,
            mass: float, seconds: float, workers: str) -> EnvelopeResult:
    """The tasks' results as one result, summed up per actuator."""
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
    actuators = []
    for j, label in enumerate(names):
        e = fields["effort"][ok, j]
        i_e = int(ok[np.argmax(e)])
        r = fields["rate"][ok, j]
        i_r = int(ok[np.argmax(r)])
        actuators.append(Actuator(
            j, label, bool(prismatic[j]),
            float(e.max()), float(eff_limit[j]), i_e, float(fields["effort_sign"][i_e, j]),
            fields["effort_velocity"][i_e, j].copy(),
            fields["effort_acceleration"][i_e, j].copy(),
            float(np.abs(fields["g"][ok, j]).max()), float(r.max()), float(vel_limit[j]),
            i_r, fields["rate_velocity"][i_r, j].copy()))
    return EnvelopeResult(
        name, spec, offsets, home, status, messages, fields, actuators, eff_limit,
        vel_limit, mass, seconds, np.array([r["seconds"] for r in results]), workers,
        len({r["pid"] for r in results}))
