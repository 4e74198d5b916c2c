"""The poses of an envelope, split into tasks, and the tasks run: here, on the cores of
this machine (processes), or on a Dask cluster.

A task (:class:`Task`) is a chunk of poses and everything needed to evaluate them: the
ROBOT argument (each worker loads the robot once and keeps it), the payload, the
envelope's half-ranges and the actuators' ratings. :func:`run_task` evaluates one chunk,
34 batched inverse-dynamics samples per pose (:data:`loopdyn.envelope.bounds.SAMPLES`)
for a Stewart platform (a mechanism's chunk: :mod:`loopdyn.envelope.mechanism`), and
returns plain NumPy arrays. The chunks, and so the results, are the same however
they are run: one process, several, or a cluster.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import (
    InputError,
)
from . import bounds
from .platform import load_robot, with_payload  # noqa: F401 (the tasks' robots)
from .spec import EnvelopeSpec, Payload

Array = np.ndarray

STATUS = ("ok", "workspace", "joint-limit", "singular", "other")
"""Status of a pose: reachable, or why not (outside the workspace: a leg cannot reach;
a leg joint past its limit; singular or near-singular, or past a singularity from home;
anything else the dynamics refused)."""


# --- the poses ------------------------------------------------------------------------

def pose_offsets(spec: EnvelopeSpec) -> Array:
    """The poses of the sweep (n, d) as offsets from home, in the coordinates' order.

    ``grid``: ``points[k]`` evenly spaced values over each moving degree of freedom's
    excursion (its ends included; one point: the middle), every combination, the last
    degree of freedom varying fastest. ``sobol``: the home offset 0 (when inside the
    box) then ``samples`` points of a scrambled Sobol sequence (scipy.stats.qmc, seeded)
    over the box of the moving degrees of freedom."""
    lo, hi = spec.excursion[:, 0], spec.excursion[:, 1]
    moving = spec.moving
    fixed = np.where(moving, 0.0, lo)
    if spec.method == "grid":
        axes = []
        for k in range(len(lo)):
            if not moving[k]:
                axes.append(np.array([lo[k]]))
            elif spec.points[k] == 1:
                axes.append(np.array([(lo[k] + hi[k]) / 2]))
            else:
                axes.append(np.linspace(lo[k], hi[k], spec.points[k]))
        mesh = np.meshgrid(*axes, indexing="ij")
        return np.stack([m.ravel() for m in mesh], axis=1)
    from scipy.stats import qmc

    d = int(moving.sum())
    out = np.tile(fixed, (spec.samples, 1))
    if d:
        engine = qmc.Sobol(d, scramble=True, seed=spec.seed)
        m = int(np.ceil(np.log2(spec.samples)))
        u = engine.random_base2(m)[: spec.samples]  # the first n of 2^m: balanced prefix
        out[:, moving] = lo[moving] + u * (hi - lo)[moving]
    if np.all((lo <= 0) & (hi >= 0)):
        out = np.vstack([np.zeros(len(lo)), out])
    return out


@dataclass(frozen=True)
class Task:
    """One chunk of poses and what evaluating them needs (picklable)."""

    robot: str
    payload: Payload | None
    first: int  # index of the chunk's first pose in the sweep
    offsets: Array  # (n, 6) from home
    velocity: Array  # (6,) half-ranges
    acceleration: Array  # (6,)
    effort_limit: Array  # (6,) NaN: no rating
    max_condition: float
    mechanism: bool = False  # the robot as a mechanism (loopdyn.envelope.mechanism)
    task: str | None = None  # its --task FRAME[:MASK]
    loops: str | None = None  # its --loops file


def robot_argument(robot: str | os.PathLike[str]) -> str:
    """The ROBOT argument as a worker elsewhere can load it: a shipped name as it is, a
    file by its absolute path (workers must see the same file system)."""
    text = str(robot)
    path = Path(text)
    return str(path.resolve()) if path.exists() else text


def make_tasks(robot: str, spec: EnvelopeSpec, offsets: Array, effort_limit: Array,
               **mechanism) -> list[Task]:
    """The sweep's poses in chunks of ``spec.chunk`` (the same chunks for every way of
    running them); ``mechanism``: the :class:`Task` fields of a mechanism's sweep."""
    return [Task(robot, spec.payload, s, offsets[s:s + spec.chunk], spec.velocity,
                 spec.acceleration, effort_limit, spec.max_condition, **mechanism)
            for s in range(0, len(offsets), spec.chunk)]


# --- the robot, once per worker thread ------------------------------------------------


# --- one chunk ------------------------------------------------------------------------


def run_task(task: Task) -> dict[str, object]:
    """Evaluate one chunk: per pose its status, the worst-case efforts and rates over
    the envelope (:func:`loopdyn.envelope.bounds.requirements`) and what the effort
    limits allow (:func:`loopdyn.envelope.bounds.capability`, at rest and over the
    velocity envelope). Arrays of unreachable poses hold NaN."""
    start = time.perf_counter()
    if _in_dask_worker():
        from ..dynamics.compiled import one_thread

        with one_thread():
            return _run_task(task, start)
    return _run_task(task, start)


def _run_task(task: Task, start: float) -> dict[str, object]:
    if task.mechanism:
        from .mechanism import evaluate

        status, messages, phi, qd, cond, _ = evaluate(task)
        vel_step = np.where(task.velocity > 0, task.velocity, 1.0)
        acc_step = np.where(task.acceleration > 0, task.acceleration, 1.0)
        ok = np.flatnonzero(status == 0)
        parts = bounds.split(phi[ok], qd[ok], vel_step, acc_step)
        return _tables(task, start, parts, ok, status, messages, cond, vel_step, acc_step)
    from .platform import evaluate as evaluate_platform

    parts, ok, status, messages, cond, vel_step, acc_step = evaluate_platform(task)
    return _tables(task, start, parts, ok, status, messages, cond, vel_step, acc_step)


def _tables(task: Task, start: float, parts: dict[str, Array], ok: Array, status: Array,
            messages: list[str], cond: Array, vel_step: Array, acc_step: Array
            ) -> dict[str, object]:
    """A chunk's result from the efforts' parts at its reachable poses ``ok``."""
    n = len(task.offsets)
    out: dict[str, object] = {"first": task.first, "n": n}
    req = bounds.requirements(parts, task.velocity, task.acceleration, vel_step)
    limit = task.effort_limit[None, :]
    rest = bounds.capability(parts["A"], parts["g"], parts["g"], limit, acc_step)
    moving = bounds.capability(parts["A"], req["b_max"], req["b_min"], limit, acc_step)
    fields = {"g": parts["g"], "A": parts["A"], **req}
    fields |= {f"rest_{k}": v for k, v in rest.items()}
    fields |= {f"cap_{k}": v for k, v in moving.items()}
    for name, value in fields.items():
        full = np.full((n,) + value.shape[1:], np.nan)
        full[ok] = value
        out[name] = full
    out["cond"] = cond
    out["status"] = status
    out["messages"] = messages
    out["seconds"] = time.perf_counter() - start
    out["samples"] = len(ok) * bounds.samples(len(task.velocity))
    out["pid"] = os.getpid()
    return out


# --- running the tasks ----------------------------------------------------------------

def _start_method() -> str:
    import multiprocessing

    wanted = os.environ.get("LOOPDYN_START_METHOD", "")
    methods = multiprocessing.get_all_start_methods()
    if wanted:
        if wanted not in methods:
            raise InputError(None, "LOOPDYN_START_METHOD", f"'{wanted}' is not one of "
                             + ", ".join(methods))
        return wanted
    return "fork" if "fork" in methods else "spawn"


def _worker_init() -> None:
    """One thread per worker process: the processes are the parallelism (a forked
    worker already runs the engine on one thread; a spawned one would take them all)."""
    os.environ["NUMBA_NUM_THREADS"] = "1"
    os.environ["OMP_NUM_THREADS"] = "1"


def _in_dask_worker() -> bool:
    """Whether this thread runs a Dask worker's task (there the engine runs each task on
    one thread: the cluster's workers and their threads are the parallelism, and
    Pinocchio's OpenMP threads would compete with them), unless NUMBA_NUM_THREADS says
    otherwise."""
    import sys

    if "distributed" not in sys.modules or "NUMBA_NUM_THREADS" in os.environ:
        return False
    try:
        sys.modules["distributed"].get_worker()
    except (ValueError, AttributeError):
        return False  # not in a worker
    return True


def run_tasks(tasks: Sequence[Task], *, jobs: int = 1, dask: str | None = None,
              client: object | None = None,
              progress: Callable[[int, int], None] | None = None) -> list[dict]:
    """Every task's result, in task order.

    Args:
        jobs: Worker processes on this machine (1: in this process, one chunk after the
            other). The processes are forked where the system can (``spawn``
            otherwise, or as ``LOOPDYN_START_METHOD`` says).
        dask: The address of a Dask scheduler (``tcp://host:8786``) to run the tasks
            on; ``client``: a ``distributed.Client`` already made (for an in-process
            cluster).
        progress: Called with (poses done, poses) after each task.
    Raises:
        InputError: Dask asked for but not installed, or the scheduler unreachable.
    """
    total = sum(len(t.offsets) for t in tasks)
    done = 0
    results: list[dict | None] = [None] * len(tasks)

    def finished(k: int, res: dict) -> None:
        nonlocal done
        results[k] = res
        done += res["n"]
        if progress is not None:
            progress(done, total)

    if dask is not None or client is not None:
        _run_dask(tasks, dask, client, finished)
    elif jobs <= 1 or len(tasks) <= 1:
        for k, task in enumerate(tasks):
            finished(k, run_task(task))
    else:
        import multiprocessing
        from concurrent.futures import FIRST_EXCEPTION, ProcessPoolExecutor, wait

        context = multiprocessing.get_context(_start_method())
        with ProcessPoolExecutor(max_workers=min(jobs, len(tasks)), mp_context=context,
                                 initializer=_worker_init) as pool:
            futures = {pool.submit(run_task, task): k for k, task in enumerate(tasks)}
            pending = set(futures)
            try:
                while pending:
                    over, pending = wait(pending, return_when=FIRST_EXCEPTION)
                    for fut in over:
                        finished(futures[fut], fut.result())
            except BaseException:
                for fut in pending:
                    fut.cancel()
                raise
    return results  # type: ignore[return-value]


def _run_dask(tasks: Sequence[Task], address: str | None, client: object | None,
              finished: Callable[[int, dict], None]) -> None:
    try:
        import distributed
    except ImportError:
        raise InputError(None, "--dask", "needs Dask's distributed scheduler, which is not "
                         "installed: pip install 'loopdyn[dask]'") from None
    own = client is None
    if own:
        try:
            client = distributed.Client(address)  # waits distributed.comm.timeouts.connect
        except (OSError, TimeoutError, ValueError) as err:
            raise InputError(None, "--dask", f"cannot reach the Dask scheduler at {address}: "
                             f"{err}") from None
    try:
        futures = client.map(run_task, list(tasks), pure=False)  # type: ignore[union-attr]
        index = {f.key: k for k, f in enumerate(futures)}
        for fut in distributed.as_completed(futures):
            finished(index[fut.key], fut.result())
    finally:
        if own:
            client.close()  # type: ignore[union-attr]


