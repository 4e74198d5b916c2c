"""The state-variable model of a parallel robot that :func:`loopdyn.simulation.simulate`
integrates: :class:`Simulator`, one robot under given efforts, wrench and controller. It
maps a state (platform mass center, quaternion, twist) to the pose and the legs' joint
values, following the branch from the last solution; gives dy/dt (Eq. 12.32 on the
combined legs model); and gives the events' margins (a joint limit, the scaled condition
number of T) and the error that names the event ending a run.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .dynamics import kernels
from .dynamics.combined import CombinedDynamics
from .dynamics.parallel import PlatformState, platform_state_from_twist
from .errors import JointLimitError, SingularConfigurationError, TrajectoryError
from .kinematics.ik import CONTINUATION_STEP, LIMIT_SLACK, solve_legs
from .kinematics.jacobians import condition, condition_at, jacobians
from .model.robot import ParallelRobot
from .platform_inverse import DEFAULT_MAX_CONDITION
from .spatial import Array, Pose, cross, quaternion_from_rotation

WrenchInput = Array | Callable[[float, PlatformState], Array] | None
Controller = Callable[[float, Array, Array], Array]
"""Feedback efforts ``u(t, q, qd)`` added to the open-loop efforts (actuator space)."""


@dataclass
class _Cache:
    pose: Pose
    theta: Array


@dataclass
class Simulator:
    """The state-variable model of one robot under given efforts and wrench."""

    robot: ParallelRobot
    phi: Callable[[float], Array]
    wrench: WrenchInput = None
    max_condition: float | None = DEFAULT_MAX_CONDITION
    controller: Controller | None = None
    evaluations: int = 0
    closure_error: float = 0.0
    _last: _Cache = field(init=False)

    def __post_init__(self) -> None:
        self._last = _Cache(self.robot.home, self.robot.theta_home)
        self._ks = np.array([leg.k for leg in self.robot.legs])
        self._combined = CombinedDynamics(self.robot)
        self._last_key = b""
        self._last_J_inv: Array | None = None
        self._kin: tuple[Array, ...] | None = None
        self._last_c = self.robot.home.p + self.robot.home.R @ self.robot.com
        self.start_legs: tuple[Pose, Array] | None = None  # leg joints at the start state
        self._lower = np.array([leg.lower for leg in self.robot.legs])
        self._upper = np.array([leg.upper for leg in self.robot.legs])

    # --- state <-> pose ---------------------------------------------------------------
    def state_from(self, pose: Pose, omega: Array, v_origin: Array) -> Array:
        r = pose.R @ self.robot.com
        c = pose.p + r
        return np.concatenate([c, quaternion_from_rotation(pose.R), omega, v_origin + cross(omega, r)])

    def legs(self, y: Array, t: float) -> tuple[Pose, Array]:
        """Pose and leg joint values for state ``y``, following the branch: Newton on all
        legs at once from the last solution, or, if that fails or jumps, leg by leg with
        continuation."""
        key = y.tobytes()
        if key == self._last_key:
            return self._last.pose, self._last.theta
        last = self._last
        y = np.array(y, dtype=float)
        if not np.all(np.isfinite(y)):
            raise TrajectoryError(t, "the motion diverged (the state is not finite)")
        pose, theta, kin = self._combined.follow_state(y, last.theta, last.pose.R,
                                                       self._last_c, self._last_J_inv,
                                                       CONTINUATION_STEP)
        if theta is None:
            twist = y[7:13]
            theta = solve_legs(self.robot, pose, previous=self._last.pose,
                               guess=self._last.theta, t=t, check=False)
            kin = self._combined.kinematics(pose, theta, twist)
        self._kin = kin  # J_J, J_J⁻¹, T, θ̇_J, θ̈_J at this state (None: singular)
        if kin is not None:  # the predictor's J_J⁻¹ goes with the last θ and pose
            self._last_J_inv = kin[1]
        self._last = _Cache(pose, theta)
        self._last_c = y[0:3].copy()
        self._last_key = key
        return pose, theta

    def _wrench(self, t: float, pose: Pose, y: Array) -> Array | None:
        if self.wrench is None or not callable(self.wrench):
            return self.wrench
        state = platform_state_from_twist(self.robot, pose, y[7:13], np.zeros(6))
        return np.asarray(self.wrench(t, state), dtype=float)

    def derivative(self, t: float, y: Array) -> Array:
        """dy/dt (Eq. 12.32 in the pose-twist state)."""
        self.evaluations += 1
        pose, theta = self.legs(y, t)
        try:
            phi = np.asarray(self.phi(t), dtype=float)
            if self.controller is not None:
                ctrl, phi0 = self.controller, phi

                def phi(q: Array, qd: Array) -> Array:  # type: ignore[misc]
                    return phi0 + np.asarray(ctrl(t, q, qd), dtype=float)
            w = self._wrench(t, pose, y)
            w_cm = None if w is None else self.robot.wrench_at_com(pose.R, w)
            kin = self._kin
            if kin is None:
                raise np.linalg.LinAlgError("singular")
            dy = self._combined.derivative(kin, pose, np.ascontiguousarray(y, dtype=float),
                                           theta, phi, w_cm)
        except np.linalg.LinAlgError:
            raise SingularConfigurationError(t, "singular configuration") from None
        return dy

    # --- events -----------------------------------------------------------------------
    def margins(self, t: float, y: Array) -> tuple[float, float, Array]:
        """(joint-limit margin, log condition margin, theta): negative means an event.
        Also records the loop-closure residual at ``y``."""
        pose, theta = self.legs(y, t)
        lim = float(np.min(np.minimum(theta - self._lower, self._upper - theta)))
        cond = np.inf
        if self.max_condition is not None:
            try:
                if self._kin is None:
                    raise np.linalg.LinAlgError("singular")
                _, J_inv, T = self._kin[:3]
                d = pose.R @ self.robot.com
                worst = abs(kernels.state_bound(J_inv, T, d, *self._combined.arrays.scales))
                if not np.isfinite(worst):
                    raise np.linalg.LinAlgError("singular")
                if worst >= self.max_condition / 6:  # the bound is within 6x: be exact
                    worst = float(condition(self.robot, J_inv[None], pose.R[None], d[None])[0])
                # far from the bound, the cheap bounds give a positive margin; near it
                # (and so wherever the margin changes sign) the exact numbers do
                cond = np.log(self.max_condition) - np.log(worst)
            except np.linalg.LinAlgError:
                cond = -np.inf
        self.closure_error = max(self.closure_error, self._combined.closure(
            pose.R[None], pose.p[None], theta[None]))
        return lim + LIMIT_SLACK, cond, theta

    def event_error(self, t: float, y: Array) -> TrajectoryError:
        """The error describing why state ``y`` at ``t`` ends the run."""
        pose, theta = self.legs(y, t)
        lim, cond, _ = self.margins(t, y)
        if lim <= cond:
            worst = (np.inf, 0, 0, 0.0)
            for j, leg in enumerate(self.robot.legs):
                for i in range(6):
                    for bound in (leg.lower[i], leg.upper[i]):
                        gap = abs(theta[j, i] - bound)
                        if gap < worst[0]:
                            worst = (gap, j, i, bound)
            _, j, i, bound = worst
            leg = self.robot.legs[j]
            return JointLimitError(t, f"leg {j + 1} joint {leg.joint_names[i]} reached its "
                                   f"limit {bound:.6g} (limits [{leg.lower[i]:.6g}, "
                                   f"{leg.upper[i]:.6g}])")
        kappa = condition_at(self.robot, jacobians(self.robot, theta), pose)
        where = f"near-singular: the scaled condition number of T {kappa:.3g}"
        return SingularConfigurationError(t, f"{where} reached {self.max_condition:.3g}")
