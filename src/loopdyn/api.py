"""One entry for every model: ``loopdyn.load``, ``loopdyn.read_trajectory`` and
``loopdyn.inverse`` take any MODEL, as the command line does.

A version-1 robot (a shipped name, a parametric ``.toml``, an assembly ``.json`` whose
legs the Stewart engine takes) loads as a :class:`~loopdyn.model.robot.ParallelRobot`;
every other model (MJCF, a URDF with loop closures, a mechanism file, an assembly whose
legs have spherical joints or more than six joints, or any model with ``task`` or
``loops``) as an :class:`~loopdyn.mechanism.loading.Assembled` mechanism. The two other
functions take either and do the same thing on both.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .description.schema import RobotDescription
    from .platform_inverse import InverseResult
    from .io.csvfiles import Trajectory
    from .mechanism.dynamics import MechanismInverse
    from .mechanism.loading import Assembled
    from .mechanism.model import Task
    from .mechanism.trajectory import MechanismTrajectory
    from .model.robot import ParallelRobot


def load(model: str | Path | RobotDescription, *, loops: str | Path | None = None,
         task: Task | str | None = None) -> ParallelRobot | Assembled:
    """MODEL, as the command line reads it: a ``ParallelRobot`` for a version-1 robot
    the Stewart engine takes, else the assembled mechanism. ``task``: a
    :class:`~loopdyn.mechanism.model.Task` or ``"FRAME[:MASK]"``; ``loops``: a URDF's loop
    closures (default: ``robot.yaml`` beside it).

    Raises:
        InputError, ModelError, AssemblyError: As the loaders (file and element named).
    """
    from .description.schema import RobotDescription
    from .loading import load as load_robot
    from .loading import load_description, model_kind

    if isinstance(model, RobotDescription):
        if task is None and loops is None and not any(leg.general for leg in model.legs):
            return load_robot(model)
    elif task is None and loops is None and model_kind(model, None) == "robot":
        desc = load_description(model)
        if not any(leg.general for leg in desc.legs):
            return load_robot(desc)
    from .mechanism.loading import load_mechanism, parse_task

    if isinstance(task, str):
        task = parse_task(task)
    source = model.source if isinstance(model, RobotDescription) else model
    return load_mechanism(source, loops=loops, task=task)


def read_trajectory(path: str | Path, model: ParallelRobot | Assembled | None = None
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
    from .mechanism.loading import Assembled

    if isinstance(model, Assembled):
        from .mechanism.trajectory import read_mechanism_trajectory

        return read_mechanism_trajectory(path, model.mech)
    return read_platform(path)


def inverse(model: ParallelRobot | Assembled, trajectory: Trajectory | MechanismTrajectory,
            **options) -> InverseResult | MechanismInverse:
    """The efforts along ``trajectory`` (as :func:`read_trajectory` gives it for the
    model): :func:`loopdyn.inverse_trajectory` for a ``ParallelRobot`` (options
    ``wrench``, ``method``, ``max_condition``, …), :func:`loopdyn.mechanism.inverse` for
    a mechanism (``wrench``, ``wrench_frame``, ``weights``, ``max_condition``,
    ``method``).

    Raises:
        InputError: A trajectory of the other kind; the engines' errors.
    """
    from .errors import InputError
    from .io.csvfiles import Trajectory
    from .mechanism.loading import Assembled
    from .mechanism.trajectory import MechanismTrajectory

    if isinstance(model, Assembled):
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
