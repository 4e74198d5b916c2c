"""loopdyn: dynamics of robots with kinematic loops, on Pinocchio (Angeles, ch. 12).

The public names; everything else is reached by module path.
"""

from .dynamics.combined import InverseStream
from .dynamics.parallel import (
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
from .inverse import InverseResult, inverse_trajectory
from .io.csvfiles import Efforts, Trajectory, read_efforts, read_trajectory
from .kinematics.ik import forward_kinematics, solve_legs
from .kinematics.jacobians import Jacobians, jacobians
from .loading import load, load_description
from .model.robot import ParallelRobot
from .simulate import SimulationResult, simulate
from .spatial import Pose

__version__ = "0.1.0"

__all__ = [
    "AssemblyError",
    "BranchLostError",
    "Efforts",
    "InfeasiblePathError",
    "InputError",
    "InverseResult",
    "InverseStream",
    "Jacobians",
    "JointLimitError",
    "LoopdynError",
    "ModelError",
    "ParallelRobot",
    "PlatformState",
    "Pose",
    "SampleDynamics",
    "SimulationResult",
    "SingularConfigurationError",
    "Trajectory",
    "TrajectoryError",
    "WorkspaceError",
    "forward_dynamics",
    "forward_kinematics",
    "inverse_dynamics",
    "inverse_trajectory",
    "jacobians",
    "load",
    "load_description",
    "read_efforts",
    "read_trajectory",
    "sample_dynamics",
    "simulate",
    "solve_legs",
]
