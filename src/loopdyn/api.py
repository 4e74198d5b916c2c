"""One entry for every model: ``loopdyn.load``, ``loopdyn.read_trajectory`` and
``loopdyn.inverse`` take any MODEL, as the command line does.

Every model loads to one type, an :class:`~loopdyn.model.assembled.Assembled` mechanism
(MJCF, a URDF with loop closures, a mechanism file, an assembly whose legs have
spherical joints or more than six joints, any model given ``task`` or ``loops``). A
version-1 robot (a shipped name, a parametric ``.toml``, an assembly ``.json`` whose
legs the Stewart engine takes) is a :class:`~loopdyn.model.robot.ParallelRobot`: an
``Assembled`` whose legs also have closed forms, which the Stewart engine uses for its
platform-pose trajectories; the mechanism core takes it as any other (its ``mech``).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .description.schema import RobotDescription
    from .io.csvfiles import Trajectory
    from .mechanism.dynamics import MechanismInverse
    from .identification import Identification, Measurements
    from .mechanism.derivatives import EffortDerivatives
    from .mechanism.model import Task
    from .model.assembled import Assembled
    from .mechanism.trajectory import MechanismTrajectory
    from .platform_inverse import InverseResult


def load(model: str | Path | RobotDescription, *, loops: str | Path | None = None,
         task: Task | str | None = None, base: str | None = None,
         lock: tuple[str, ...] | list[str] = (),
         actuated: tuple[str, ...] | list[str] = (), contacts: str | tuple = ()
         ) -> Assembled:
    """MODEL, as the command line reads it, assembled at its home: a ``ParallelRobot``
    (an ``Assembled`` with the legs' closed forms) for a version-1 robot the Stewart
    engine takes, else a plain ``Assembled``. ``task``: a
    :class:`~loopdyn.mechanism.model.Task` or ``"FRAME[:MASK]"``; ``loops``: a URDF's loop
    closures (default: ``robot.yaml`` beside it); ``base``: ``"fixed"`` welds a floating
    base (a free joint from the world that nothing holds: a legged robot as published)
    to the world at its home pose; a floating base is refused otherwise
    (:mod:`loopdyn.mechanism.base`); ``lock``: joints held at their home values;
    ``actuated``: the actuated joints of a model that names none (an MJCF without
    ``<actuator>``); ``contacts``: bodies held to the world at their home placements,
    ``"NAME[:point|:weld|:hinge:AXIS],…"`` or its parsed tuple
    (:mod:`loopdyn.mechanism.contacts`).

    Raises:
        InputError, ModelError, AssemblyError: As the loaders (file and element named).
    """
    from .description.schema import RobotDescription
    from .loading import load as load_robot
    from .loading import load_description, model_kind

    plain = (task is None and loops is None and base is None and not lock and not actuated
             and not contacts)
    if isinstance(model, RobotDescription):
        if plain and not any(leg.general for leg in model.legs):
            return load_robot(model)
    elif plain and model_kind(model, None) == "robot":
        desc = load_description(model)
        if not any(leg.general for leg in desc.legs):
            return load_robot(desc)
    from .mechanism.loading import load_mechanism, parse_task

    if isinstance(task, str):
        task = parse_task(task)
    source = model.source if isinstance(model, RobotDescription) else model
    return load_mechanism(source, loops=loops, task=task, base=base, lock=lock,
                          actuated=actuated, contacts=contacts)


def read_trajectory(path: str | Path, model: Assembled | None = None
                    ) -> Trajectory | MechanismTrajectory:
    """A trajectory file: without ``model``, or for a ``ParallelRobot``, the platform's
    pose (a :class:`~loopdyn.io.csvfiles.Trajectory`); for a mechanism, its actuated
    joints or its task frame's pose, whichever the file gives, with the spline
    derivatives when it has none (a :class:`~loopdyn.mechanism.trajectory.
    MechanismTrajectory`).

    Raises:
        InputError: A bad file (file and line named).
    """
    from .io.csvfiles import read_trajectory as read_platform
    from .model.assembled import Assembled
    from .model.robot import ParallelRobot

    if isinstance(model, Assembled) and not isinstance(model, ParallelRobot):
        from .mechanism.trajectory import read_mechanism_trajectory

        return read_mechanism_trajectory(path, model.mech)
    return read_platform(path)


def inverse(model: Assembled, trajectory: Trajectory | MechanismTrajectory,
            **options) -> InverseResult | MechanismInverse:
    """The efforts along ``trajectory`` (as :func:`read_trajectory` gives it for the
    model): for a platform pose trajectory of a ``ParallelRobot``, the Stewart engine's
    :func:`loopdyn.inverse_trajectory` (options ``wrench``, ``method``,
    ``max_condition``, …); for a mechanism trajectory of any model (a ``ParallelRobot``
    too), :func:`loopdyn.mechanism.inverse` (``wrench``, ``wrench_frame``, ``weights``,
    ``max_condition``, ``method``).

    Raises:
        InputError: A trajectory of the other kind; the engines' errors.
    """
    from .errors import InputError
    from .io.csvfiles import Trajectory
    from .mechanism.trajectory import MechanismTrajectory
    from .model.robot import ParallelRobot

    if isinstance(trajectory, MechanismTrajectory) or not isinstance(model, ParallelRobot):
        if not isinstance(trajectory, MechanismTrajectory):
            raise InputError(None, "trajectory", "a mechanism's trajectory is read with "
                             "loopdyn.read_trajectory(path, model)")
        from . import mechanism

        return mechanism.inverse(model, trajectory, **options)
    if not isinstance(trajectory, Trajectory):
        raise InputError(None, "trajectory", "a Stewart robot's trajectory is the platform's "
                         "pose: loopdyn.read_trajectory(path)")
    from .platform_inverse import inverse_trajectory

    return inverse_trajectory(model, trajectory, **options)


def derivatives(model: Assembled, trajectory: Trajectory | MechanismTrajectory, *,
                weights=None, wrench=None, wrench_frame: str | None = None,
                max_condition: float | None = ..., idle: str = "passive"
                ) -> EffortDerivatives:
    """The actuator efforts along ``trajectory`` and, per sample, their analytic first
    derivatives with respect to the independent coordinates, their rates and their
    accelerations (:mod:`loopdyn.mechanism.derivatives`): ``du``, ``dud``, ``dudd``
    (n, n_a, n_u). For every model: a Stewart robot's platform-pose trajectory is its
    mechanism's x y z roll pitch yaw (rates: the origin's velocity and ω, world axes);
    a mechanism's, its actuated joints or its task frame's masked pose, as
    :func:`read_trajectory` reads them. Options as :func:`inverse`'s for a mechanism
    (``weights``, ``wrench`` on ``wrench_frame``, default the task frame or the
    platform; ``max_condition``), and ``idle`` (``"passive"`` or ``"held"``).

    Raises:
        InputError: A trajectory of another model or kind, bad options; the inverse
            dynamics' errors, naming the sample.
    """
    import numpy as np

    from .defaults import DEFAULT_MAX_CONDITION
    from .errors import InputError
    from .io.csvfiles import Trajectory
    from .io.derivatives import with_derivatives
    from .mechanism import wrench_on
    from .mechanism.derivatives import derivatives_trajectory
    from .mechanism.trajectory import MechanismTrajectory
    from .model.assembled import Assembled

    if not isinstance(model, Assembled):
        raise InputError(None, "model", "expected a model from loopdyn.load")
    mech, source = model.mech, None
    if isinstance(trajectory, MechanismTrajectory):
        mech, source = trajectory.mech, trajectory.source
        t, u, ud, udd = trajectory.t, trajectory.u, trajectory.ud, trajectory.udd
    elif isinstance(trajectory, Trajectory):
        if mech.task is None or mech.task.mask != "xyzrpy":
            raise InputError(trajectory.source, "trajectory", "a platform pose trajectory "
                             "needs a model whose task is a whole pose (a Stewart robot, "
                             "or task=FRAME): read a mechanism's with "
                             "loopdyn.read_trajectory(path, model)")
        traj = with_derivatives(trajectory)
        source = traj.source
        t, u = traj.t, np.column_stack([traj.xyz, traj.rpy])
        ud = np.column_stack([traj.v, traj.omega])
        udd = np.column_stack([traj.a, traj.domega])
    else:
        raise InputError(None, "trajectory", "expected loopdyn.read_trajectory(path, model)'s "
                         "result")
    loads = wrench_on(mech, wrench, wrench_frame)
    bound = DEFAULT_MAX_CONDITION if max_condition is ... else max_condition
    return derivatives_trajectory(mech, t, u, ud, udd, q_start=model.q_home,
                                  weights=weights, wrench=loads, source=source, idle=idle,
                                  max_condition=bound)


def read_measurements(path: str | Path, model: Assembled) -> Measurements:
    """Measured motion and efforts for :func:`identify`: the efforts file's columns
    (``t``, one per actuator, ``<name>.q``, optionally ``<name>.qd`` and
    ``<name>.qdd``; a Stewart robot's ``f1 …``, ``q1 …``, ``qd1 …``), the rates and
    accelerations from a cubic spline when absent (:mod:`loopdyn.io.measurements`).

    Raises:
        InputError: A bad file (file and line named).
    """
    from .identification import Measurements
    from .io.measurements import read_measurements as read
    from .model.robot import ParallelRobot

    cols = read(path, tuple(model.mech.actuated), version1=isinstance(model, ParallelRobot))
    return Measurements(cols.t, cols.q, cols.qd, cols.qdd, cols.phi, cols.source,
                        cols.derived)


def identify(model: Assembled, data: Measurements, *, noise=None) -> Identification:
    """The model's identifiable inertial and friction parameters from measured motion
    and efforts (:func:`read_measurements`), weighted by the efforts' ``noise`` per
    actuator (standard deviations; default: estimated): an :class:`~loopdyn.
    identification.Identification` (base parameters, their standard deviations, the
    identified full parameters, residuals, condition number).

    Raises:
        InputError: Data that do not determine the parameters, bad noise; the inverse
            dynamics' errors along the measured motion, naming the sample.
    """
    import numpy as np

    from .errors import InputError
    from .identification import check_samples
    from .identification import identify as run

    check_samples(data)
    sigma = None
    if noise is not None:
        sigma = np.asarray(noise, dtype=float).reshape(-1)
        if sigma.shape != (len(model.mech.actuated),) or not np.all(sigma > 0) or \
                not np.all(np.isfinite(sigma)):
            raise InputError(None, "noise", "one positive, finite standard deviation per "
                             "actuator")
    return run(model.mech, model.q_home, data, noise=sigma)


class Stream:
    """Efforts one sample at a time, for any model (control loops):
    ``step(t, u, ud, udd)`` with u the independent coordinates at time t and their rates
    and accelerations, as a trajectory file has them:

    - a Stewart robot (a ``ParallelRobot``): u the platform's x y z roll pitch yaw, ud
      its origin's velocity and angular velocity [vx vy vz wx wy wz] (world axes), udd
      [ax ay az dwx dwy dwz] (the Stewart engine's :class:`~loopdyn.InverseStream`);
    - a mechanism (an ``Assembled``): u its actuated joints, or its task frame's masked
      pose with the rates of the same mask (:class:`~loopdyn.mechanism.MechanismStream`).

    ``options``: ``max_condition`` (the conditioning rule of every model, default
    1e4; None: off); a mechanism's ``q_start``, ``weights``; a Stewart robot's
    ``wrench`` (f, m) at the platform's mass centre, applied at every step.
    ``step`` returns the efforts (one per actuator) and raises the engines' errors.

    >>> stream = loopdyn.Stream(loopdyn.load("flight-simulator"))
    >>> phi = stream.step(t, u, ud, udd)
    """

    def __init__(self, model: Assembled, **options) -> None:
        from .errors import InputError
        from .model.robot import ParallelRobot

        self.model = model
        self._wrench = None
        if not isinstance(model, ParallelRobot):
            from .mechanism.stream import MechanismStream

            self._engine = MechanismStream(model, **options)
            self._platform = False
            return
        from .dynamics.combined import InverseStream

        unknown = set(options) - {"wrench", "max_condition"}
        if unknown:
            raise InputError(None, sorted(unknown)[0], "applies to a mechanism: a Stewart "
                             "robot's stream takes wrench= and max_condition= only")
        if options.get("wrench") is not None:
            import numpy as np

            w = np.asarray(options["wrench"], dtype=float).reshape(-1)
            if w.shape != (6,) or not np.all(np.isfinite(w)):
                raise InputError(None, "wrench", "six finite numbers FX FY FZ MX MY MZ")
            self._wrench = w
        if "max_condition" in options:
            self._engine = InverseStream(model, max_condition=options["max_condition"])
        else:
            self._engine = InverseStream(model)
        self._platform = True

    def step(self, t: float, u, ud, udd):
        """The efforts at time ``t`` for coordinates ``u``, rates ``ud``, accelerations
        ``udd`` (see the class)."""
        if not self._platform:
            return self._engine.step(t, u, ud, udd)
        import numpy as np

        from .errors import InputError
        from .spatial import Pose

        parts = [np.asarray(x, dtype=float).reshape(-1) for x in (u, ud, udd)]
        for name, x in zip(("u", "ud", "udd"), parts):
            if x.shape != (6,) or not np.all(np.isfinite(x)):
                raise InputError(None, name, f"six finite numbers at t={t!r} (a platform's "
                                 "x y z roll pitch yaw, its rates, its accelerations)")
        u, ud, udd = parts
        pose = Pose.from_xyz_rpy(u[:3], u[3:])
        return self._engine.step(pose, ud[3:], ud[:3], udd[3:], udd[:3], wrench=self._wrench,
                                 t=float(t))
