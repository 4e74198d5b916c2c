"""One-state kinematics and forward dynamics: what the simulator evaluates at every step.

The same equations as :func:`loopdyn.dynamics.parallel.forward_dynamics`: the compiled
kernels of :mod:`loopdyn.dynamics.kernels` do the leg kinematics (an all-legs Newton
step for the leg joints, J_J, J_J⁻¹, T, the leg rates and accelerations) and the 6×6
algebra; Pinocchio does the legs' dynamics on the combined model
(:class:`loopdyn.model.legs.LegsModel`), one RNEA and one CRBA per evaluation.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from ..defaults import DEFAULT_MAX_CONDITION
from ..errors import LoopdynError, SingularConfigurationError
from ..kinematics.crossing import orientation
from ..kinematics.ik import CONTINUATION_STEP, solve_legs
from ..kinematics.jacobians import condition
from ..model.legs import LegsModel
from ..model.robot import ParallelRobot
from ..spatial import Array, Pose, cross
from . import compiled, kernels
from .packing import Pack, places


def _put(view: Array, x, what: str) -> None:
    """``x`` into ``view`` (a kernel buffer's): of its shape, or as many values."""
    a = np.asarray(x, dtype=float)
    if a.shape != view.shape:
        if a.size != view.size:
            raise LoopdynError(f"{what} must have shape {view.shape}, got {np.shape(x)}")
        a = a.reshape(view.shape)
    view[...] = a


def _vec(x, shape: tuple[int, ...], what: str) -> Array:
    """``x`` as a fresh C-contiguous float array of ``shape`` (the compiled kernels take
    one array type, so that no new specialisation is compiled for a read-only or strided
    input)."""
    out = np.empty(shape)
    _put(out, x, what)
    return out


_KINEMATICS = ("J", "J_inv", "T", "theta_d", "theta_dd")  # (J_J, J_J⁻¹, T, θ̇_J, θ̈_J)


class CombinedDynamics:
    """Scratch space and index maps for one robot (not thread-safe)."""

    def __init__(self, robot: ParallelRobot) -> None:
        self.robot = robot
        self.legs = LegsModel(robot)
        self.ends = [leg.end_in_platform for leg in robot.legs]
        self.ks = np.array([leg.k for leg in robot.legs])
        self.arrays = compiled.LegArrays(robot)
        self._end_R = np.array([e.rotation for e in self.ends])
        self._end_p = np.array([e.translation for e in self.ends])
        self._zero6 = np.zeros(6)
        self._nan666 = np.full((6, 6, 6), np.nan)
        # the one-state kernels' buffer S (packing): inputs copied in, outputs copied out
        self._S = Pack(compiled.STATE_SLOTS, float, {
            "R": (3, 3), "p": (3,), "theta_last": (6, 6), "R_last": (3, 3), "c_last": (3,),
            "J_inv_last": (6, 6, 6), "tw": (6,), "tw_dot": (6,), "y": (13,), "c": (3,),
            "theta": (6, 6), "J": (6, 6, 6), "J_inv": (6, 6, 6), "T": (6, 6),
            "theta_d": (6, 6), "theta_dd": (6, 6)})
        self._P = places(self.arrays.G, self._S)

    def solve_legs(self, pose: Pose, guess: Array, *, tol: float = 1e-9, max_iter: int = 8
                   ) -> Array | None:
        """Leg joints (6, 6) closing every loop at ``pose`` by Newton's method from
        ``guess`` (all legs at once), or ``None`` if it does not converge.

        Newton converges quadratically: once the residual is below ``tol`` [m, rad], the
        step then taken leaves it at round-off (about tol², checked in the tests)."""
        R = _vec(pose.R, (3, 3), "R")
        target_R = R @ self._end_R
        target_p = pose.p + self._end_p @ R.T
        out = np.empty((6, 6))
        it = kernels.newton_legs(*self.arrays.geometry, target_R, target_p,
                                 _vec(guess, (6, 6), "leg joints"), tol, max_iter, out)
        return out if it > 0 else None

    def follow(self, pose: Pose, twist: Array, tdot: Array, theta_last: Array,
               pose_last: Pose, J_inv_last: Array | None, max_jump: float
               ) -> tuple[Array | None, tuple[Array, ...] | None]:
        """Leg joints at ``pose`` following the branch from the last solution (at
        ``pose_last``: first-order prediction with ``J_inv_last`` if given, then
        all-legs Newton, refused if a joint jumps by more than ``max_jump``) and, at the
        twist ``twist`` and its rate ``tdot``, the kinematics (J_J, J_J⁻¹, T, θ̇_J, θ̈_J),
        in one compiled call.

        Returns:
            (θ, kinematics); (None, None) if Newton failed or jumped (follow the legs
            another way, then call :meth:`kinematics`); (θ, None) if singular.
        """
        a, S = self.arrays, self._S
        _put(S["R"], pose.R, "R")
        _put(S["p"], pose.p, "p")
        _put(S["theta_last"], theta_last, "leg joints")
        _put(S["R_last"], pose_last.R, "R")
        S["c_last"][:] = pose_last.p + pose_last.R @ a.com
        S["J_inv_last"][...] = self._nan666 if J_inv_last is None else J_inv_last
        _put(S["tw"], twist, "twist")
        _put(S["tw_dot"], tdot, "twist rate")
        it = kernels.state_follow(a.G.buffer, a.prism, a.ks, S.buffer, self._P, 1e-9, 8,
                                  max_jump)
        theta = S["theta"].copy()
        kin = tuple(S[name].copy() for name in _KINEMATICS)
        if it == -3:
            return theta, None
        if it < 0:
            return None, None
        return theta, kin

    def efforts(self, kin: tuple[Array, ...], pose: Pose, twist: Array, tdot: Array,
                theta: Array, wrench_cm: Array | None) -> Array:
        """φ from the kinematics of :meth:`follow` (RNEA of the legs, then the platform)."""
        a = self.arrays
        _, J_inv, T, _, _ = kin
        tau = self._legs_rnea(kin, theta)
        w_ext = self._zero6 if wrench_cm is None else _vec(wrench_cm, (6,), "wrench")
        return kernels.state_efforts(J_inv, T, tau, _vec(pose.R, (3, 3), "R"), a.inertia,
                                     a.mass, a.gravity, twist, tdot, w_ext)

    def follow_state(self, y: Array, theta_last: Array, R_last: Array, c_last: Array,
                     J_inv_last: Array | None, max_jump: float
                     ) -> tuple[Pose, Array | None, tuple[Array, ...] | None]:
        """:meth:`follow` from the simulator's state y = (c_M, quaternion, t_M):
        (pose, θ, kinematics) with the same None conventions."""
        a, S = self.arrays, self._S
        S["y"][:] = y[:13]
        _put(S["theta_last"], theta_last, "leg joints")
        _put(S["R_last"], R_last, "R")
        _put(S["c_last"], c_last, "c")
        S["J_inv_last"][...] = self._nan666 if J_inv_last is None else J_inv_last
        it = kernels.state_follow_y(a.G.buffer, a.prism, a.ks, S.buffer, self._P, 1e-9, 8,
                                    max_jump)
        R, p, theta = S["R"].copy(), S["p"].copy(), S["theta"].copy()
        kin = tuple(S[name].copy() for name in _KINEMATICS)
        pose = Pose.trusted(p, R)
        if it == -3:
            return pose, theta, None
        if it < 0:
            return pose, None, None
        return pose, theta, kin

    def _legs_dynamics(self, kin: tuple[Array, ...], theta: Array,
                       phi: Array | Callable[[Array, Array], Array]
                       ) -> tuple[Array, Array, Array]:
        """(φ, τ, I_J): the efforts (``phi`` called with the actuated joints and rates if
        it is a function), the legs' RNEA efforts at zero platform acceleration plus
        damping, and the diagonal blocks (6, 6, 6) of their CRBA matrix."""
        if callable(phi):
            idx = np.arange(6)
            phi = phi(theta[idx, self.ks], kin[3][idx, self.ks])
        tau = self._legs_rnea(kin, theta)
        M36 = pin.crba(self.legs.model, self.legs.data, theta.ravel())
        return _vec(phi, (6,), "efforts"), tau, M36.ravel()[compiled.DIAGONAL_BLOCKS]

    def _legs_rnea(self, kin: tuple[Array, ...], theta: Array) -> Array:
        """The legs' joint efforts for the motion in ``kin`` (RNEA) plus damping."""
        qd = kin[3].ravel()
        return pin.rnea(self.legs.model, self.legs.data, theta.ravel(), qd,
                        kin[4].ravel()) + self.legs.damping * qd

    def derivative(self, kin: tuple[Array, ...], pose: Pose, y: Array, theta: Array,
                   phi: Array | Callable[[Array, Array], Array], wrench_cm: Array | None
                   ) -> Array:
        """dy/dt of the simulator's state (see :func:`kernels.state_derivative`)."""
        a = self.arrays
        phi, tau, blocks = self._legs_dynamics(kin, theta, phi)
        dy = np.empty(13)
        w_ext = self._zero6 if wrench_cm is None else _vec(wrench_cm, (6,), "wrench")
        if not kernels.state_derivative(kin[1], kin[2], tau, blocks,
                                        _vec(pose.R, (3, 3), "R"), a.inertia, a.mass,
                                        a.gravity, y, w_ext, phi, dy):
            raise np.linalg.LinAlgError("singular reduced mass matrix")
        return dy

    def kinematics(self, pose: Pose, theta: Array, twist: Array, tdot: Array | None = None
                   ) -> tuple[Array, ...] | None:
        """(J_J, J_J⁻¹, T, θ̇_J, θ̈_J) at C_M, at the twist and its rate (default: zero
        platform acceleration), or None if the configuration is singular."""
        a, S = self.arrays, self._S
        S["c"][:] = pose.p + pose.R @ a.com
        _put(S["theta"], theta, "leg joints")
        _put(S["tw"], twist, "twist")
        _put(S["tw_dot"], self._zero6 if tdot is None else tdot, "twist rate")
        if kernels.state_kinematics(a.G.buffer, a.prism, a.ks, S.buffer, self._P):
            return None
        return tuple(S[name].copy() for name in _KINEMATICS)

    def _kinematics_or_raise(self, pose: Pose, theta: Array, twist: Array,
                             tdot: Array | None = None) -> tuple[Array, ...]:
        kin = self.kinematics(pose, theta, twist, tdot)
        if kin is None:
            raise np.linalg.LinAlgError("singular leg Jacobian or T")
        return kin

    def forward_from(self, kin: tuple[Array, ...], pose: Pose, twist: Array, theta: Array,
                     phi: Array | Callable[[Array, Array], Array], wrench_cm: Array | None
                     ) -> Array:
        """ṫ_M as :meth:`forward`, from kinematics (of :meth:`follow` or :meth:`kinematics`)
        computed at zero platform acceleration: their θ̈_J give the bias c."""
        a = self.arrays
        phi, tau, blocks = self._legs_dynamics(kin, theta, phi)
        tdot = np.empty(6)
        w_ext = self._zero6 if wrench_cm is None else _vec(wrench_cm, (6,), "wrench")
        if not kernels.state_forward(kin[1], kin[2], tau, blocks, _vec(pose.R, (3, 3), "R"),
                                     a.inertia, a.mass, a.gravity,
                                     _vec(twist, (6,), "twist"), w_ext, phi, tdot):
            raise np.linalg.LinAlgError("singular reduced mass matrix")
        return tdot

    def closure(self, R: Array, p: Array, theta: Array) -> float:
        """Largest loop-closure residual [m, rad] (norm of the rotation vector and the
        position error of each leg's tip against the platform's end frame) over the
        states R (n, 3, 3), p (n, 3), theta (n, 6, 6)."""
        R = np.asarray(R, dtype=float)
        target_R = np.ascontiguousarray(R[:, None] @ self._end_R[None])
        target_p = np.ascontiguousarray(p[:, None, :] + np.einsum("nab,jb->nja", R,
                                                                  self._end_p))
        return float(kernels.batch_closure(*self.arrays.geometry,
                                           _vec(theta, (len(theta), 6, 6), "leg joints"),
                                           target_R, target_p))

    def forward(self, pose: Pose, twist: Array, theta: Array,
                phi: Array | Callable[[Array, Array], Array], wrench_cm: Array
                ) -> tuple[Array, Array, Array]:
        """(ṫ_M, J_J⁻¹ (6, 6, 6), T⁻¹) under efforts φ and the external wrench w^W at C_M
        ([n; f], world axes): ṫ_M = T M⁻¹ (φ − c), as in ``forward_dynamics``. ``phi``
        may be a function of the actuated joint values and rates (q, q̇)."""
        kin = self._kinematics_or_raise(pose, theta, twist)
        tdot = self.forward_from(kin, pose, twist, theta, phi, wrench_cm)
        J_inv = kin[1]
        return tdot, J_inv, J_inv[np.arange(6), self.ks, :]

    def inverse(self, pose: Pose, twist: Array, tdot: Array, theta: Array,
                wrench_cm: Array | None = None) -> tuple[Array, Array, Array]:
        """(φ, J_J⁻¹, T⁻¹): the recursive inverse dynamics of one sample on the combined
        model, φ = Tᵀ [M_M ṫ + W_M M_M t − w^W − w^G + Σ J_J⁻ᵀ τ_J]."""
        twist = _vec(twist, (6,), "twist")
        tdot = _vec(tdot, (6,), "twist rate")
        kin = self._kinematics_or_raise(pose, theta, twist, tdot)
        phi = self.efforts(kin, pose, twist, tdot, theta, wrench_cm)
        J_inv = kin[1]
        return phi, J_inv, J_inv[np.arange(6), self.ks, :]


def combined_dynamics(robot: ParallelRobot) -> CombinedDynamics:
    """The (cached) one-state companion of ``robot``."""
    cached = getattr(robot, "_combined", None)
    if cached is None:
        cached = CombinedDynamics(robot)
        robot._combined = cached
    return cached


class InverseStream:
    """Inverse dynamics one sample at a time, for control loops: the leg joints are
    followed from the previous sample (first-order prediction, one all-legs Newton step
    and a polish), everything on the combined legs model.

    The conditioning rule of every model (:mod:`loopdyn.mechanism.conditioning`), as
    the mechanism stream has it: a step whose κ exceeds ``max_condition`` (None: not
    checked), or that passed through a singular configuration since the previous step
    (or home, for the first: det T changed sign), is refused, and the stream stays at
    the last good step. κ itself is computed only where the compiled bound reaches the
    limit; :attr:`condition` gives it for the last step.

    >>> stream = InverseStream(robot)
    >>> phi = stream.step(pose, omega, v, domega, a)   # efforts [N or N·m], leg order
    """

    def __init__(self, robot: ParallelRobot,
                 max_condition: float | None = DEFAULT_MAX_CONDITION) -> None:
        self.robot = robot
        self.combined = CombinedDynamics(robot)
        self.pose, self.theta = robot.home, np.array(robot.theta_home)
        self.J_inv: Array | None = None
        self.max_condition = max_condition
        self._sign = orientation(robot, robot.theta_home)  # det T's, at the last good step

    @property
    def condition(self) -> float:
        """κ at the last good step (NaN before the first)."""
        if self.J_inv is None:
            return float("nan")
        R = self.pose.R
        return float(condition(self.robot, self.J_inv[None], R[None],
                               (R @ self.robot.com)[None])[0])

    def step(self, pose: Pose, omega: Array, v: Array, domega: Array, a: Array,
             wrench: Array | None = None, t: float = float("nan")) -> Array:
        """Efforts for this platform motion (contract terms, world axes; ``wrench`` (f, m)
        at the declared mass center; ``t`` the sample time, for error messages).

        Raises:
            WorkspaceError: the legs cannot follow to this pose.
            SingularConfigurationError: a leg Jacobian or T is singular there.
        """

        robot = self.robot
        r = pose.R @ robot.com
        twist = np.concatenate([omega, v + cross(omega, r)])
        tdot = np.concatenate([domega, a + cross(domega, r) + cross(omega, cross(omega, r))])
        combined = self.combined
        theta, kin = combined.follow(pose, twist, tdot, self.theta, self.pose, self.J_inv,
                                     CONTINUATION_STEP)
        if theta is None:  # Newton from the prediction failed or jumped: careful solve
            theta = solve_legs(robot, pose, previous=self.pose, guess=self.theta, t=t,
                               check=False)
            kin = combined.kinematics(pose, theta, twist, tdot)
        if kin is None:
            raise SingularConfigurationError(t, "singular configuration (T or a leg "
                                             "Jacobian is not invertible)")
        sign = self._conditioned(t, pose, kin[1], kin[2], r)
        w_cm = None
        if wrench is not None:
            w_cm = robot.wrench_at_com(pose.R, np.asarray(wrench, dtype=float))
        phi = combined.efforts(kin, pose, twist, tdot, theta, w_cm)
        self.pose, self.theta, self.J_inv, self._sign = pose, theta, kin[1], sign
        return phi

    def _conditioned(self, t: float, pose: Pose, J_inv: Array, T: Array, r: Array) -> float:
        """The sign of det T at this step, after the conditioning rule (see the class).

        Raises:
            SingularConfigurationError: κ beyond the limit, or det T's sign changed.
        """
        bound = kernels.state_bound(J_inv, T, r, *self.combined.arrays.scales)
        if not np.isfinite(bound):
            raise SingularConfigurationError(t, "singular configuration (T is not "
                                             "invertible)")
        sign = 1.0 if bound > 0 else -1.0
        limit = self.max_condition
        if limit is None:
            return sign
        if sign != self._sign:
            raise SingularConfigurationError(
                t, "since the previous sample the motion passed through a singular "
                "configuration (det T changed sign): no efforts can carry it there")
        if not abs(bound) < limit:
            kappa = float(condition(self.robot, J_inv[None], pose.R[None], r[None])[0])
            if not kappa < limit:
                raise SingularConfigurationError(
                    t, f"near-singular: the scaled condition number of T {kappa:.3g} "
                    f"exceeds {limit:.3g}")
        return sign
