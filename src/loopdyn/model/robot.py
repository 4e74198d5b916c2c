"""The Stewart platform: six leg models closed on one platform (read-only), a mechanism
whose legs have closed-form solutions."""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin

from ..description.schema import RobotDescription
from ..errors import AssemblyError, ModelError
from .assembled import Assembled
from ..spatial import Array, Mat3, Pose, Vec3, wrench_at
from .leg import LegModel

HOME_TOLERANCE = 1e-9  # [m, rad] closure residual allowed for q_home at home


class ParallelRobot(Assembled):
    """Legs, platform and gravity of a six-legged parallel robot.

    An :class:`~loopdyn.model.assembled.Assembled` like every model: ``mech``,
    ``q_home`` (the tree's configuration: platform pose, then the legs' joints) and
    ``correction`` are the platform as a general mechanism
    (:func:`loopdyn.mechanism.stewart.stewart_spec`), built at their first use; the
    Stewart engines use the legs' closed forms instead.

    Attributes:
        name, description: From the robot description.
        legs: The six :class:`LegModel` in leg order.
        gravity: [m/s²] world axes.
        mass: Platform mass [kg], including links rigidly fixed to the legs' end frames.
        com: Platform mass center C_M in platform axes [m] (same inclusion).
        inertia: Platform inertia about C_M, platform axes [kg·m²].
        declared_com: ``platform.com`` as written in the description (where the
            external wrench is applied).
        home: Platform pose at home; ``theta_home``: the six legs' joint values there
            (6, 6).
    """

    def __init__(self, desc: RobotDescription) -> None:
        if len(desc.legs) != 6:
            raise ModelError(f"{desc.source}: expected six legs, got {len(desc.legs)}")
        self.description = desc
        self.name = desc.name
        self.gravity = np.array(desc.gravity, dtype=float)
        self.legs = tuple(LegModel.from_description(leg, self.gravity) for leg in desc.legs)
        if any(leg.chain.friction for leg in self.legs):
            warnings.warn(f"{desc.source}: joint friction is not in the rigid-body efforts "
                          "or in simulate; inverse gives it as the term f<i>.friction",
                          stacklevel=2)
        p = desc.platform
        total = pin.Inertia(p.mass, np.array(p.com, dtype=float), np.array(p.inertia, dtype=float))
        for leg in self.legs:
            total += leg.platform_inertia
        self.mass = float(total.mass)
        self.com = np.array(total.lever)
        self.inertia = np.array(total.inertia)
        self.declared_com = np.array(p.com, dtype=float)
        for leg in self.legs:
            leg.set_platform_com(self.com)
        self.home = desc.home
        self.theta_home = np.array([leg.q_home for leg in desc.legs])
        self._assembly = None  # the mechanism, built when asked
        self._check_home()
        # [m] the characteristic length of its mechanism's tree (the legs' joint offsets;
        # the platform's free joint has none), which scales the condition number
        from ..mechanism.conditioning import mean_length

        self.length = mean_length(leg.model.jointPlacements[j].translation
                                  for leg in self.legs for j in range(1, 7))

    def _check_home(self) -> None:
        for leg, q in zip(self.legs, self.theta_home):
            target = self.tip_target(leg, self.home)
            residual = float(np.linalg.norm(leg.closure_error(q, target)))
            if not residual < HOME_TOLERANCE:
                raise AssemblyError(leg.name, residual, self.description.source or None)

    def _assembled(self):
        if self._assembly is None:
            from ..mechanism.assembly import assemble_spec
            from ..mechanism.stewart import stewart_spec

            self._assembly = assemble_spec(stewart_spec(self))._assembly
        return self._assembly

    @staticmethod
    def tip_target(leg: LegModel, pose: Pose) -> pin.SE3:
        """Where ``end_frame`` of ``leg`` must be for the platform at ``pose``."""
        return pin.SE3(np.array(pose.R), np.array(pose.p)) * leg.end_in_platform

    def com_world(self, pose: Pose) -> Vec3:
        """Position of C_M in the world for platform pose ``pose`` [m]."""
        return pose.p + pose.R @ self.com

    def inertia_world(self, pose: Pose) -> Mat3:
        """Platform inertia about C_M in world axes [kg·m²]."""
        return pose.R @ self.inertia @ pose.R.T

    def wrench_at_com(self, R: Array, wrench_fm: Array | None) -> Array:
        """w^W = [n; f] about C_M from the contract's (f, m) at the declared platform mass
        center, world axes, the platform at rotation R (3, 3) or R (n, 3, 3) with
        wrenches (6,) or (n, 6); zero when ``wrench_fm`` is None."""
        R = np.asarray(R, dtype=float)
        if wrench_fm is None:
            return np.zeros(R.shape[:-2] + (6,))
        w = np.broadcast_to(np.asarray(wrench_fm, dtype=float), R.shape[:-2] + (6,))
        offset = R @ (self.declared_com - self.com)  # from C_M to the application point
        return wrench_at(offset, w[..., :3], w[..., 3:])

    @property
    def actuated_prismatic(self) -> np.ndarray:
        """True for legs whose actuated joint is prismatic (efforts in N, else N·m)."""
        return np.array([leg.prismatic[leg.k] for leg in self.legs])

    def __repr__(self) -> str:
        return f"ParallelRobot({self.name!r}, mass={self.mass:.4g} kg)"
