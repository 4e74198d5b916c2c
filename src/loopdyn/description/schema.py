"""Plain, frozen descriptions of a parallel robot: what an assembly file says."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..spatial import Mat3, Pose, Vec3


@dataclass(frozen=True)
class PlatformInertia:
    """Mass [kg], mass center [m] in platform axes, inertia about it [kg·m²] in platform axes."""

    mass: float
    com: Vec3
    inertia: Mat3


@dataclass(frozen=True)
class LegDescription:
    """One leg: a URDF serial chain placed in the world and closed on the platform.

    ``urdf_text`` is the leg's URDF; ``urdf_name`` the file name it is exported under and
    ``urdf_path`` where it was read from (for messages), if anywhere.
    """

    name: str
    urdf_text: str
    urdf_name: str
    base: Pose  # root link frame -> world
    end_frame: str
    end_in_platform: Pose  # end_frame -> platform
    actuated_joint: str
    q_home: np.ndarray
    urdf_path: Path | None = None
    # groups of three revolute joints about one point to be one spherical joint (legs
    # with such groups, or not six one-dof joints, load as mechanisms only)
    spherical: tuple[tuple[str, str, str], ...] = ()

    @property
    def general(self) -> bool:
        """Whether the leg is beyond the Stewart engines (six one-dof joints): it has
        spherical groups or another number of joints."""
        return bool(self.spherical) or len(self.q_home) != 6


@dataclass(frozen=True)
class RobotDescription:
    """A whole parallel robot: six legs, the platform, gravity and the home pose."""

    name: str
    gravity: Vec3
    platform: PlatformInertia
    home: Pose  # platform frame -> world at home
    legs: tuple[LegDescription, ...]
    source: str = ""  # file or shipped name it came from, for messages
    parametric_text: str | None = field(default=None, repr=False)

    def files(self) -> list[Path]:
        """Every file this description was read from (none for a shipped robot): an
        output must never be one of them."""
        found = [Path(self.source)] if self.source and Path(self.source).is_file() else []
        return found + [leg.urdf_path for leg in self.legs if leg.urdf_path is not None]
