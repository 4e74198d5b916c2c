"""The compiled kernels as the engines call them: ahead of time, or numba's JIT.

The Stewart kernels have one source, :mod:`loopdyn.dynamics.kernels` (the mechanism
engine's, :mod:`loopdyn.mechanism.tree_kernels`, are built and picked the same way, by
:func:`loopdyn.mechanism.fast.kernels`). Two builds of each serve:

- the module compiled ahead of time at install (:mod:`loopdyn.dynamics.aot`): loads in a
  millisecond with NumPy alone, but holds the GIL, so it runs on one core. Runs of up to
  ``AOT_SAMPLES`` samples use it (a warm short run then never imports numba);
- numba's JIT (cached on disk): some 0.8 s to start in every process, then releases the
  GIL, so longer runs share their samples between the cores.

``LOOPDYN_JIT=1`` in the environment makes every call use the JIT (the tests compare the
two builds). This module imports no numba itself; what the kernels take from Python (the
legs' arrays, the thread split) lives here for the same reason.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import sys
import threading
from collections.abc import Callable, Iterator

import numpy as np

from . import aot
from .packing import Pack

# the packed kernels' buffers (kernels_base.ROBOT_SLOTS, kernels_closed_form.LEG_SLOTS,
# the kernels' copies: a test holds them equal)
ROBOT_SLOTS = ("XR", "Xp", "axis", "tipR", "tipp", "scale_legs", "scale_task", "scale_act",
               "com", "end_R", "end_p")
LEG_SLOTS = ("params", "Ru", "branch", "q_home", "R0T", "A", "ER", "Ep")
KINEMATICS_SLOTS = ("theta", "c", "offset", "tw", "tw_dot", "J_inv", "T", "theta_d",
                    "theta_dd", "bound")
STATE_SLOTS = ("R", "p", "theta_last", "R_last", "c_last", "J_inv_last", "tw", "tw_dot",
               "y", "c", "theta", "J", "J_inv", "T", "theta_d", "theta_dd")

AOT_SAMPLES = 20_000  # the longest run the single-core ahead-of-time build takes

_AOT: dict = {}  # unit's package -> its module or None, looked up once


def aot_module(unit: aot.Unit = aot.INVERSE):
    """The unit's module built ahead of time from this very source (by default the
    Stewart inverse kernels'; :data:`loopdyn.dynamics.aot.MECHANISM` the mechanism
    engine's), or None (not built, built from another version of the source, or
    ``LOOPDYN_JIT`` set)."""
    if os.environ.get("LOOPDYN_JIT", "") not in ("", "0"):
        return None
    if unit.package not in _AOT:
        try:
            _AOT[unit.package] = importlib.import_module(
                f"{unit.package}.{aot.unit_module_name(unit)}")
        except (ImportError, OSError):
            _AOT[unit.package] = None
    return _AOT[unit.package]


def serving(n: int | None, unit: aot.Unit = aot.INVERSE):
    """The unit's module built ahead of time if it serves a run of ``n`` samples (there
    is one and ``n`` ≤ ``AOT_SAMPLES``), else None: numba's JIT serves it (``n=None``:
    the JIT)."""
    return aot_module(unit) if n is not None and n <= AOT_SAMPLES else None


def kernel(name: str, n: int | None = None) -> Callable:
    """The kernel ``name`` for a run of ``n`` samples: the ahead-of-time build when it
    serves the run (:func:`serving`), numba's JIT otherwise."""
    module = serving(n)
    if module is not None and hasattr(module, name):
        return getattr(module, name)
    from . import kernels

    return getattr(kernels, name)


def is_jit(fn: Callable) -> bool:
    """Whether ``fn`` is a numba JIT kernel (which releases the GIL)."""
    return hasattr(fn, "py_func")


# --- threads ---------------------------------------------------------------------------

_POOL: list = []
_FORKED: list = []  # non-empty in a process forked from one that may have run threads


def _after_fork_in_child() -> None:
    # the parent's worker threads (and OpenMP's) do not exist in the child
    _POOL.clear()
    _FORKED.append(True)


os.register_at_fork(after_in_child=_after_fork_in_child)


_LOCAL = threading.local()  # a thread's own limit (one_thread)


@contextlib.contextmanager
def one_thread() -> Iterator[None]:
    """Within the block, the engines that the calling thread runs use one thread (a Dask
    worker's task: the cluster's threads are the parallelism). Only this thread is
    affected; the process's environment is not touched."""
    old = getattr(_LOCAL, "threads", None)
    _LOCAL.threads = 1
    try:
        yield
    finally:
        _LOCAL.threads = old


def threads() -> int:
    """Threads to use: numba's thread count (``NUMBA_NUM_THREADS``, the cores by
    default); one in a forked child, where the parent's thread pools are gone (GNU
    OpenMP hangs there), and within :func:`one_thread`."""
    if _FORKED or getattr(_LOCAL, "threads", None) == 1:
        return 1
    if "numba" in sys.modules:
        return int(sys.modules["numba"].get_num_threads())
    env = os.environ.get("NUMBA_NUM_THREADS", "")
    return int(env) if env.isdigit() and int(env) > 0 else (os.cpu_count() or 1)


def in_threads(task, n: int, *, parallel: bool = True, count: int | None = None) -> list:
    """``task(start, stop)`` over [0, n) in contiguous blocks, one per thread (``count``
    threads if given, else as many as :func:`threads`, one for short runs; one when not
    ``parallel``: a kernel that holds the GIL gains nothing from threads). Returns the
    results in block order."""
    if count is not None:
        k = max(1, min(int(count), n))
    else:
        k = max(1, min(threads(), n // 64)) if parallel else 1
    if k == 1:
        return [task(0, n)]
    if not _POOL or _POOL[0]._max_workers < k:
        from concurrent.futures import ThreadPoolExecutor

        _POOL[:] = [ThreadPoolExecutor(max_workers=k, thread_name_prefix="loopdyn")]
    edges = (np.arange(k + 1) * n) // k
    futures = [_POOL[0].submit(task, int(edges[b]), int(edges[b + 1])) for b in range(k)]
    return [f.result() for f in futures]


# --- what the kernels take from Python ------------------------------------------------

# flat indices of the six diagonal 6×6 blocks I_J of the legs' 36×36 CRBA matrix, as
# (6, 6, 6): ``M36.ravel()[DIAGONAL_BLOCKS]`` is what the forward kernels take
DIAGONAL_BLOCKS = (36 * (6 * np.arange(6)[:, None, None] + np.arange(6)[None, :, None])
                   + 6 * np.arange(6)[:, None, None] + np.arange(6)[None, None, :])

CLOSED_FORMS = {"UPS": "closed_form_ups", "RUS": "closed_form_rus", "SRU": "closed_form_sru"}


def closed_form_leg(architecture: str, params, Ru, branch, q_home, R0, A, ER, Ep, R, p, out,
                    ok, start, stop, *, n: int | None = None) -> None:
    """Joint values out (n, 6) of one recognised leg (``architecture`` UPS, RUS or SRU)
    for the platform poses R (n, 3, 3), p (n, 3) of samples [start, stop): the last
    joint's frame is at (R ER, p + R Ep), the leg's first joint at (R0, A) in the world;
    ok (n,) False where the leg cannot reach. ``params`` holds (h, l) for RUS and (l1,
    l2) for SRU; ``Ru`` the RUS crank-to-universal rotation. R, p, out and ok must be
    C-contiguous; the leg's own arrays are copied to the kernels' one array type here.
    ``n``: the run's length, choosing the build (:func:`kernel`)."""
    L = Pack(LEG_SLOTS, float, {
        "params": np.asarray(params, dtype=float), "Ru": np.asarray(Ru, dtype=float),
        "branch": np.array([float(branch)]), "q_home": np.asarray(q_home, dtype=float),
        "R0T": np.transpose(np.asarray(R0, dtype=float)), "A": np.asarray(A, dtype=float),
        "ER": np.asarray(ER, dtype=float), "Ep": np.asarray(Ep, dtype=float)})
    kernel(CLOSED_FORMS[architecture], n)(L.buffer, L.places, R, p, out, ok, start, stop)


class LegArrays:
    """The legs of a robot as the kernels take them (from the Pinocchio leg models)."""

    def __init__(self, robot) -> None:
        # the robot's buffer G (packing): every float array below is a view of it
        from ..kinematics.jacobians import condition_scales

        legs, task, act = condition_scales(robot)
        ends = [leg.end_in_platform for leg in robot.legs]
        self.G = G = Pack(ROBOT_SLOTS, float, {
            "XR": (6, 6, 3, 3), "Xp": (6, 6, 3), "axis": (6, 6, 3), "tipR": (6, 3, 3),
            "tipp": (6, 3),
            # the scalings of κ (kinematics.jacobians.condition)
            "scale_legs": legs, "scale_task": task, "scale_act": act,
            "com": np.asarray(robot.com, dtype=float),
            "end_R": np.array([e.rotation for e in ends]),
            "end_p": np.array([e.translation for e in ends])})
        self.XR, self.Xp, self.axis = G["XR"], G["Xp"], G["axis"]
        self.tipR, self.tipp = G["tipR"], G["tipp"]
        self.prism = np.zeros((6, 6), dtype=np.bool_)
        for j, leg in enumerate(robot.legs):
            for k in range(6):
                joint = leg.model.joints[k + 1]
                X = leg.model.jointPlacements[k + 1]
                self.XR[j, k], self.Xp[j, k] = X.rotation, X.translation
                self.axis[j, k] = joint.extract().axis
                self.prism[j, k] = "Prismatic" in joint.shortname()
            self.tipR[j], self.tipp[j] = leg.tip_in_joint6.rotation, leg.tip_in_joint6.translation
        self.ks = np.array([leg.k for leg in robot.legs], dtype=np.int64)
        # one array type for the kernels: C-contiguous float64
        self.inertia = np.ascontiguousarray(robot.inertia, dtype=float)
        self.mass = float(robot.mass)
        self.gravity = np.ascontiguousarray(robot.gravity, dtype=float)
        self.com = G["com"]
        self.geometry = (self.XR, self.Xp, self.axis, self.prism, self.tipR, self.tipp)
        self.scales = (G["scale_legs"], G["scale_task"], G["scale_act"])
