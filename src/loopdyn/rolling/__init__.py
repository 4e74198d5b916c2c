"""Rolling robots of the seed's Sect. 12.5 on the shared natural-orthogonal-complement core.

- :mod:`.omni`: three omnidirectional wheels in a Δ-array (Sect. 12.5.2);
- :mod:`.diffdrive`: two driven wheels and a caster (Sect. 12.5.1);
- :mod:`.motion`: inverse and forward dynamics along whole paths;
- :mod:`.paths`: path and torque CSV files; :mod:`.description`: TOML robots.

Both robots hand their bodies (mass matrices, twist-shaping matrices and their rates)
to :mod:`loopdyn.dynamics.noc`, the reduction the parallel robots use too.
"""

from ..errors import InfeasiblePathError
from .description import (
    SHIPPED_ROLLING,
    DiffDriveRobot,
    OmniRobot,
    RollingRobot,
    load_rolling,
)
from .motion import (
    KinematicPath,
    RollingInverseResult,
    RollingSimulation,
    inverse_path,
    kinematic_path,
    simulate,
)
from .paths import (
    PlatformPath,
    Torques,
    read_path,
    read_torques,
    with_path_derivatives,
    write_path,
    write_torques,
)

load = load_rolling

__all__ = [
    "SHIPPED_ROLLING",
    "DiffDriveRobot",
    "InfeasiblePathError",
    "KinematicPath",
    "OmniRobot",
    "PlatformPath",
    "RollingInverseResult",
    "RollingRobot",
    "RollingSimulation",
    "Torques",
    "inverse_path",
    "kinematic_path",
    "load",
    "load_rolling",
    "read_path",
    "read_torques",
    "simulate",
    "with_path_derivatives",
    "write_path",
    "write_torques",
]
