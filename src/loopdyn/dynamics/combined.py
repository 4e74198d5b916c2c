"""One-sample kinematics and forward dynamics on the combined model of the six legs.

The same equations as :func:`loopdyn.dynamics.parallel.forward_dynamics`, with the
Pinocchio work done by a handful of calls on :class:`loopdyn.model.legs.LegsModel`
(one frame placement pass and one joint-Jacobian pass per Newton step of the leg
inverse kinematics; one joint-Jacobian, one Jacobian-time-variation, one RNEA and one
CRBA pass per evaluation) and the linear algebra stacked over the legs. This is what
the simulator evaluates at every step.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from collections.abc import Callable

from ..model.legs import LegsModel
from ..model.robot import ParallelRobot
from ..spatial import Array, Pose, cross, skew


class CombinedDynamics:
    """Scratch space and index maps for one robot (not thread-safe)."""

    def __init__(self, robot: ParallelRobot) -> None:
        self.robot = robot
        self.legs = LegsModel(robot)
        self.ends = [leg.end_in_platform for leg in robot.legs]
        self.ks = np.array([leg.k for leg in robot.legs])
        self.cols = [slice(6 * j, 6 * j + 6) for j in range(6)]

    def solve_legs(self, pose: Pose, guess: Array, *, tol: float = 1e-9, max_iter: int = 8
                   ) -> Array | None:
        """Leg joints (6, 6) closing every loop at ``pose`` by Newton's method from
        ``guess`` (all legs at once), or ``None`` if it does not converge.

        Newton converges quadratically: once the residual is below ``tol`` [m, rad], the
        step then taken leaves it at round-off (about tol², checked in the tests)."""
        model, data = self.legs.model, self.legs.data
        P = pin.SE3(np.array(pose.R), np.array(pose.p))
        targets = [P * e for e in self.ends]
        q = np.array(guess, dtype=float).ravel()
        tips, cols = self.legs.tip_frames, self.cols
        for _ in range(max_iter):
            pin.framesForwardKinematics(model, data, q)
            err = np.concatenate([pin.log6(data.oMf[f].actInv(T)).vector
                                  for f, T in zip(tips, targets)])
            pin.computeJointJacobians(model, data, q)
            Js = np.array([pin.getFrameJacobian(model, data, f, pin.LOCAL)[:, c]
                           for f, c in zip(tips, cols)])
            try:
                dq = np.linalg.solve(Js, err.reshape(6, 6, 1))[..., 0].ravel()
            except np.linalg.LinAlgError:
                return None
            q = q + dq
            if np.abs(err).max() < tol:  # the step just taken polishes to round-off
                return q.reshape(6, 6)
        return None

    def jacobians(self, pose: Pose, theta: Array) -> tuple[Array, Array, Array, Array]:
        """(J_J (6, 6, 6), J_J⁻¹, T, T⁻¹) at C_M, angular rows first, from one pass of
        Pinocchio's world-frame joint Jacobians (a column (v_o; ω) moves C_M at c with
        ċ = v_o + ω × c)."""
        model, data = self.legs.model, self.legs.data
        c = pose.p + pose.R @ self.robot.com
        Jw = pin.computeJointJacobians(model, data, theta.ravel()).reshape(6, 6, 6)
        Jw = Jw.transpose(1, 0, 2)
        J = np.empty((6, 6, 6))
        J[:, :3] = Jw[:, 3:]
        J[:, 3:] = Jw[:, :3] - skew(c) @ Jw[:, 3:]
        J_inv = np.linalg.inv(J)
        T_inv = J_inv[np.arange(6), self.ks, :]
        return J, J_inv, np.linalg.inv(T_inv), T_inv

    def forward(self, pose: Pose, twist: Array, theta: Array,
                phi: Array | Callable[[Array, Array], Array], wrench_cm: Array
                ) -> tuple[Array, Array, Array]:
        """(ṫ_M, J_J⁻¹ (6, 6, 6), T⁻¹) under efforts φ and the external wrench w^W at C_M
        ([n; f], world axes): ṫ_M = T M⁻¹ (φ − c), as in ``forward_dynamics``. ``phi``
        may be a function of the actuated joint values and rates (q, q̇)."""
        robot = self.robot
        jac = self.jacobians(pose, theta)
        _, J_inv, T, T_inv = jac
        if callable(phi):
            phi = phi(theta[np.arange(6), self.ks], T_inv @ twist)
        bias = self._recursive(pose, twist, np.zeros(6), theta, wrench_cm, jac)
        M_legs = pin.crba(self.legs.model, self.legs.data, theta.ravel())
        L = J_inv @ T
        blocks = np.array([M_legs[cc, cc] for cc in self.cols])
        MM = np.zeros((6, 6))
        MM[:3, :3], MM[3:, 3:] = pose.R @ robot.inertia @ pose.R.T, robot.mass * np.eye(3)
        M = T.T @ MM @ T + np.einsum("jba,jbc,jcd->ad", L, blocks, L)  # Eq. 12.27a
        tdot = T @ np.linalg.solve(0.5 * (M + M.T), np.asarray(phi, float) - bias)
        return tdot, J_inv, T_inv

    def inverse(self, pose: Pose, twist: Array, tdot: Array, theta: Array,
                wrench_cm: Array | None = None) -> tuple[Array, Array, Array]:
        """(φ, J_J⁻¹, T⁻¹): the recursive inverse dynamics of one sample on the combined
        model, φ = Tᵀ [M_M ṫ + W_M M_M t − w^W − w^G + Σ J_J⁻ᵀ τ_J]."""
        jac = self.jacobians(pose, theta)
        return self._recursive(pose, twist, tdot, theta, wrench_cm, jac), jac[1], jac[3]

    def _recursive(self, pose: Pose, twist: Array, tdot: Array, theta: Array,
                   wrench_cm: Array | None, jac: tuple[Array, Array, Array, Array]) -> Array:
        """φ for the platform motion (t_M, ṫ_M): the legs' motion (Eqs. 12.17, 12.23) and
        RNEA, the platform's Newton-Euler equation, Tᵀ."""
        robot = self.robot
        model, data = self.legs.model, self.legs.data
        _, J_inv, T, _ = jac
        q = theta.ravel()
        R = pose.R
        c = pose.p + R @ robot.com
        th_d = J_inv @ twist
        dJ = pin.computeJointJacobiansTimeVariation(model, data, q, th_d.ravel())
        spatial = np.einsum("rjk,jk->jr", dJ.reshape(6, 6, 6), th_d)
        w, c_dot = twist[:3], twist[3:]
        drift = np.empty((6, 6))
        drift[:, :3] = spatial[:, 3:]
        drift[:, 3:] = spatial[:, :3] + spatial[:, 3:] @ skew(c) + cross(w, c_dot)
        th_dd = np.einsum("jab,jb->ja", J_inv, tdot[None, :] - drift)
        tau = pin.rnea(model, data, q, th_d.ravel(), th_dd.ravel()) + self.legs.damping * \
            th_d.ravel()
        Ic = R @ robot.inertia @ R.T
        w_plat = np.concatenate([Ic @ tdot[:3] + cross(w, Ic @ w),
                                 robot.mass * (tdot[3:] - robot.gravity)])
        if wrench_cm is not None:
            w_plat -= wrench_cm
        w_plat += np.einsum("jba,jb->a", J_inv, tau.reshape(6, 6))
        return T.T @ w_plat


class InverseStream:
    """Inverse dynamics one sample at a time, for control loops: the leg joints are
    followed from the previous sample (first-order prediction, one all-legs Newton step
    and a polish), everything on the combined legs model.

    >>> stream = InverseStream(robot)
    >>> phi = stream.step(pose, omega, v, domega, a)   # efforts [N or N·m], leg order
    """

    def __init__(self, robot: ParallelRobot) -> None:
        self.robot = robot
        self.combined = CombinedDynamics(robot)
        self.pose, self.theta = robot.home, np.array(robot.q_home)
        self.J_inv: Array | None = None

    def step(self, pose: Pose, omega: Array, v: Array, domega: Array, a: Array,
             wrench: Array | None = None) -> Array:
        """Efforts for this platform motion (contract terms, world axes; ``wrench`` (f, m)
        at the declared mass center).

        Raises:
            WorkspaceError: the legs cannot follow to this pose.
        """
        from ..errors import WorkspaceError
        from ..kinematics.ik import solve_legs

        robot = self.robot
        guess = self.theta
        if self.J_inv is not None:
            dw = pin.log3(pose.R @ self.pose.R.T)
            dc = (pose.p + pose.R @ robot.com) - (self.pose.p + self.pose.R @ robot.com)
            guess = self.theta + self.J_inv @ np.concatenate([dw, dc])
        theta = self.combined.solve_legs(pose, guess)
        if theta is None:
            try:
                theta = solve_legs(robot, pose, previous=self.pose, guess=self.theta,
                                   check=False)
            except WorkspaceError:
                raise
        r = pose.R @ robot.com
        twist = np.concatenate([omega, v + cross(omega, r)])
        tdot = np.concatenate([domega, a + cross(domega, r) + cross(omega, cross(omega, r))])
        w_cm = None
        if wrench is not None:
            from .parallel import external_wrench

            w_cm = external_wrench(robot, pose, np.asarray(wrench, dtype=float))
        phi, self.J_inv, _ = self.combined.inverse(pose, twist, tdot, theta, w_cm)
        self.pose, self.theta = pose, theta
        return phi
