"""loopdyn: dynamics of robots with kinematic loops, on Pinocchio (Angeles, ch. 12).

The public names; everything else is reached by module path.

``import loopdyn`` is light: each public name is imported from its module when it is
first used (PEP 562), so that Pinocchio, numba and the rest are loaded only by what
needs them (the command line's ``--help`` needs none of them).
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

from ._version import __version__

# public name -> the module that defines it (relative to this package)
_WHERE = {
    "InverseStream": ".dynamics.combined",
    "ForwardSample": ".dynamics.parallel",
    "InverseSample": ".dynamics.parallel",
    "PlatformState": ".dynamics.parallel",
    "SampleDynamics": ".dynamics.parallel",
    "forward_dynamics": ".dynamics.parallel",
    "inverse_dynamics": ".dynamics.parallel",
    "sample_dynamics": ".dynamics.parallel",
    "AssemblyError": ".errors",
    "BranchLostError": ".errors",
    "InfeasiblePathError": ".errors",
    "InputError": ".errors",
    "JointLimitError": ".errors",
    "LoopdynError": ".errors",
    "ModelError": ".errors",
    "SingularConfigurationError": ".errors",
    "TrajectoryError": ".errors",
    "WorkspaceError": ".errors",
    "InverseResult": ".platform_inverse",
    "inverse_trajectory": ".platform_inverse",
    "Efforts": ".io.csvfiles",
    "Trajectory": ".io.csvfiles",
    "read_efforts": ".io.csvfiles",
    "read_trajectory": ".api",
    "forward_kinematics": ".kinematics.ik",
    "solve_legs": ".kinematics.ik",
    "Jacobians": ".kinematics.jacobians",
    "jacobians": ".kinematics.jacobians",
    "inverse": ".api",
    "derivatives": ".api",
    "identify": ".api",
    "read_measurements": ".api",
    "Identification": ".identification",
    "Measurements": ".identification",
    "EffortDerivatives": ".mechanism.derivatives",
    "Stream": ".api",
    "load": ".api",
    "load_description": ".loading",
    "Assembled": ".model.assembled",
    "ParallelRobot": ".model.robot",
    "SimulationResult": ".simulation",
    "simulate": ".simulation",
    "Pose": ".spatial",
}

__all__ = sorted(_WHERE) + ["__version__"]


def __getattr__(name: str) -> object:
    if name == "mechanism":  # the general mechanisms' API, a subpackage
        return import_module(".mechanism", __name__)
    where = _WHERE.get(name)
    if where is None:
        raise AttributeError(f"module 'loopdyn' has no attribute '{name}'")
    value = getattr(import_module(where, __name__), name)
    globals()[name] = value  # the next look-up is a plain attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_WHERE))


if TYPE_CHECKING:  # for type checkers and editors: the same names, imported eagerly
    # ruff: noqa: F401  (names for type checkers; __all__ is built from _WHERE)
    from .api import (Stream, derivatives, identify, inverse, load, read_measurements,
                      read_trajectory)
    from .dynamics.combined import InverseStream
    from .dynamics.parallel import (
        ForwardSample,
        InverseSample,
        PlatformState,
        SampleDynamics,
        forward_dynamics,
        inverse_dynamics,
        sample_dynamics,
    )
    from .errors import (
        AssemblyError,
        BranchLostError,
        InfeasiblePathError,
        InputError,
        JointLimitError,
        LoopdynError,
        ModelError,
        SingularConfigurationError,
        TrajectoryError,
        WorkspaceError,
    )
    from .io.csvfiles import Efforts, Trajectory, read_efforts
    from .kinematics.ik import forward_kinematics, solve_legs
    from .kinematics.jacobians import Jacobians, jacobians
    from .loading import load_description
    from .model.assembled import Assembled
    from .model.robot import ParallelRobot
    from .platform_inverse import InverseResult, inverse_trajectory
    from .simulation import SimulationResult, simulate
    from .spatial import Pose
