"""General mechanisms: any Pinocchio tree with loop closures, actuated joints and an
optional task frame (Angeles Sect. 12.2).

The small API::

    from loopdyn import mechanism
    asm = mechanism.load("robot.urdf")               # MJCF, URDF + robot.yaml, .json, ...
    asm = mechanism.assemble(asm.mech, q0)           # close the loops from another pose
    traj = mechanism.read_trajectory(asm, "traj.csv")  # joints or task pose, any file
    res = mechanism.inverse(asm, traj)               # efforts along it (or t, u, ud, udd)
    stream = mechanism.MechanismStream(asm)          # ... or one sample at a time:
    phi = stream.step(t_i, u_i, ud_i, udd_i)         #     control loops
    sim = mechanism.simulate(asm, t, phi)            # the motion efforts produce
    mechanism.export_mjcf(asm, "out/")               # the model for MuJoCo

Modules: ``model`` (the constant model and its checks), ``kinematics`` (closures, T,
closure solve), ``dynamics`` (inverse dynamics), ``forward`` (forward dynamics),
``simulation`` and ``integration`` (simulation), ``stewart`` (version-1 descriptions
as mechanisms), ``files`` (the mechanism file), ``loading`` (every model kind), the ``mjcf`` and ``urdf_loops``
loaders, ``mjcf_out`` (MJCF export), ``fast`` and ``tree_kernels`` (the compiled
engine), and ``stream`` (the compiled engine one sample at a time).
"""

from __future__ import annotations

from ..defaults import DEFAULT_MAX_CONDITION
from ..spatial import Array
from .dynamics import MechanismInverse
from .fast import inverse_trajectory_fast
from .kinematics import Scratch
from .kinematics import assemble as _assemble
from .loading import Assembled, load_mechanism
from .mobility import check_task
from .model import Closure, Mechanism, MechanismSpec, Task, build
from .simulation import MechanismSimulation, simulate_mechanism
from .stream import MechanismStream
from .trajectory import MechanismTrajectory, read_mechanism_trajectory

__all__ = ["Assembled", "Closure", "Mechanism", "MechanismInverse", "MechanismSimulation",
           "MechanismSpec", "MechanismStream", "MechanismTrajectory", "Task", "assemble",
           "build", "export_mjcf", "inverse", "load", "read_trajectory", "simulate"]


def load(model: str, *, loops: str | None = None, task: Task | str | None = None,
         base: str | None = None, lock: tuple[str, ...] = ()) -> Assembled:
    """MODEL (a path, or a shipped robot's name) as an assembled mechanism (``task`` a
    :class:`Task` or ``"FRAME[:MASK]"``; ``base="fixed"`` a floating base welded at
    home): see :func:`loopdyn.mechanism.loading.load_mechanism`."""
    return load_mechanism(model, loops=loops, task=task, base=base, lock=lock)


def assemble(mech: Mechanism, q0: Array | None = None, u: Array | None = None) -> Assembled:
    """Close every loop from ``q0`` (default: the file's start pose), holding the
    independent coordinates at ``u`` if given."""
    s = Scratch.of(mech)
    q, correction = _assemble(mech, s, q0, u)
    check_task(mech, s, q)
    return Assembled(mech, q, correction)


def read_trajectory(asm: Assembled, path: str) -> MechanismTrajectory:
    """A trajectory file's samples for this mechanism: its actuated joints' columns, or
    its task frame's pose; the rates and accelerations from a cubic spline when the file
    has none (:func:`loopdyn.mechanism.trajectory.read_coordinates`). Pass it whole to
    :func:`inverse`."""
    return read_mechanism_trajectory(path, asm.mech)


def inverse(asm: Assembled, t: Array | MechanismTrajectory, u: Array | None = None,
            ud: Array | None = None, udd: Array | None = None, *,
            weights: Array | None = None, wrench: Array | None = None,
            wrench_frame: str | None = None, max_condition: float | None = DEFAULT_MAX_CONDITION,
            method: str = "recursive") -> MechanismInverse:
    """Efforts along samples (n, k) of the independent coordinates and their rates and
    accelerations (a task's orientation rates are ω and ω̇, world axes: see
    :func:`loopdyn.mechanism.dynamics.inverse_trajectory`), or along a trajectory
    :func:`read_trajectory` read (``t``; no ``u``, ``ud``, ``udd``), the branch followed
    from the assembled home.

    ``wrench``: a constant external wrench [fx fy fz mx my mz] (world axes, N and N m) at
    the mass centre of the body carrying ``wrench_frame`` (default: the task frame);
    ``max_condition``: the conditioning rule's bound (None: none;
    :mod:`loopdyn.mechanism.conditioning`); ``method``: ``"recursive"`` the compiled
    engine (:mod:`loopdyn.mechanism.fast`), ``"textbook"`` the reference, sample by
    sample (:mod:`loopdyn.mechanism.dynamics`).

    Raises:
        InputError: A wrench without a frame, an unknown frame, a wrench not of six
            finite numbers, an unknown method.
    """
    from ..errors import InputError
    from .dynamics import inverse_trajectory

    loads = wrench_on(asm.mech, wrench, wrench_frame)
    if method not in ("recursive", "textbook"):
        raise InputError(None, "method", f"{method!r} is not 'recursive' or 'textbook'")
    engine = inverse_trajectory_fast if method == "recursive" else inverse_trajectory
    mech, source = asm.mech, None
    if isinstance(t, MechanismTrajectory):
        if u is not None or ud is not None or udd is not None:
            raise InputError(None, "u", "a MechanismTrajectory holds u, ud and udd: give "
                             "it alone")
        mech, source, t, u, ud, udd = t.mech, t.source, t.t, t.u, t.ud, t.udd
    elif u is None or ud is None or udd is None:
        raise InputError(None, "u", "give u, ud and udd with t (or a MechanismTrajectory)")
    return engine(mech, t, u, ud, udd, q_start=asm.q_home, weights=weights,
                  max_condition=max_condition, wrench=loads, source=source)


def wrench_on(mech: Mechanism, wrench: Array | None, frame: str | None
              ) -> tuple[int, Array] | None:
    """(Pinocchio frame id, wrench) for the engines: ``frame`` (a link, frame, MJCF body
    or site), else the task frame; None without a wrench.

    Raises:
        InputError: No frame to put the wrench on, an unknown frame, not six finite
            numbers.
    """
    import numpy as np

    from ..errors import InputError, did_you_mean

    if wrench is None:
        return None
    w = np.asarray(wrench, dtype=float).reshape(-1)
    if w.shape != (6,) or not np.all(np.isfinite(w)):
        raise InputError(None, "--wrench", "six finite numbers FX FY FZ MX MY MZ")
    if frame is None:
        if mech.task is None:
            raise InputError(None, "--wrench", "acts on the task frame, and this model has "
                             "none: give --task FRAME (or the wrench's frame)")
        frame = mech.task.frame
    if not mech.model.existFrame(frame):
        names = [f.name for f in mech.model.frames]
        raise InputError(None, "--wrench", f"no frame or link named '{frame}'"
                         + did_you_mean(frame, names))
    return int(mech.model.getFrameId(frame)), w


def simulate(asm: Assembled, t: Array, phi: Array, **options) -> MechanismSimulation:
    """The motion that effort samples ``phi`` (n, n_a) at times ``t`` produce from the
    assembled home at rest (options: :func:`loopdyn.mechanism.simulation.simulate_mechanism`)."""
    return simulate_mechanism(asm, None, t, phi, **options)


def export_mjcf(asm: Assembled, folder: str) -> str:
    """Write the mechanism as MJCF at its assembled home into ``folder``; the file's path
    (see :mod:`loopdyn.mechanism.mjcf_out`)."""
    from .mjcf_out import write_mjcf

    return str(write_mjcf(asm.mech, asm.q_home, folder))
