"""Forward dynamics in time: the state-variable model (Eq. 12.32) integrated.

State. The platform pose and twist, y = [c_M (3), quaternion x, y, z, w (4), ω (3),
ċ_M (3)], rather than the actuated joint values q and rates. Both carry the same
information (Eq. 12.20 maps one twist to the other), but every evaluation of the model
needs the legs' joint values: from the pose they come from six independent leg inverse
kinematics (a few Newton steps on a six-joint chain, warm-started), while from q they
would need the forward kinematics of the whole platform, a coupled 6-D Newton problem
whose every iteration solves all six legs anyway. The loops close by construction
(each leg is solved for the pose to 1e-12), so there is no drift to stabilise. The
equations integrated are Eq. 12.32 mapped by Eq. 12.21: ṫ_M = T M⁻¹(φ − c) (see
:func:`loopdyn.dynamics.parallel.forward_dynamics`, evaluated on the combined legs
model by :mod:`loopdyn.dynamics.combined`); the quaternion follows
q̇ = ½ (ω, 0) ⊗ q and is renormalised at every evaluation.

Efforts between samples: a cubic spline with not-a-knot ends through the effort
samples (``interpolation="cubic"``, default), or linear interpolation
(``"linear"``, the right choice for a zero-order-hold log); efforts are not
extrapolated: the run covers the efforts' time span.

Integrators: scipy's adaptive ``RK45``, ``DOP853`` or ``Radau`` (``rtol``, ``atol``
exposed), stepped one step at a time so that a run stopped by an event keeps what it
computed, or a fixed-step classical Runge-Kutta ``rk4`` (``dt``) for real-time use.

Events stop the run cleanly at the time they occur (located by bisection on the
step's dense output): a leg joint reaches its limit, the scaled condition number of T
(κ, the measure of every model: :mod:`loopdyn.mechanism.conditioning`) exceeds
``max_condition``, or a leg cannot reach the pose (the platform leaves the workspace).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .dynamics import kernels
from .dynamics.combined import CombinedDynamics
from .dynamics.parallel import PlatformState, platform_state_from_twist
from .errors import (
    InputError,
    JointLimitError,
    LoopdynError,
    SingularConfigurationError,
    TrajectoryError,
)
from .io.csvfiles import Efforts, Trajectory
from .kinematics.ik import LIMIT_SLACK, MAX_JUMP, solve_legs
from .kinematics.jacobians import condition, condition_at, jacobians
from .model.robot import ParallelRobot
from .platform_inverse import DEFAULT_MAX_CONDITION
from .spatial import (
    Array,
    Pose,
    cross,
    motion_at_origin,
    quaternion_from_rotation,
    rotation_from_quaternion,
    rpy_from_rotation,
)
from .integrators import (  # noqa: F401 (the simulation's API, as before)
    ADAPTIVE,
    INTEGRATORS,
    MAX_RK4_STEPS,
    MAX_SPAN,
    MAX_SPEED,
    MIN_STEPS,
    STEPS_PER_SECOND,
    EffortSamples,
    _hermite,
    effort_function,
    step_budget,
    step_within_budget,
)

WrenchInput = Array | Callable[[float, PlatformState], Array] | None
Controller = Callable[[float, Array, Array], Array]
"""Feedback efforts ``u(t, q, qd)`` added to the open-loop efforts (actuator space)."""


@dataclass
class SimulationResult:
    """Platform trajectory at the output times, with the actuated joints.

    ``trajectory`` has the full derivative group (``None`` if an event stopped the run
    before the first output time); ``q, qd`` are (n, 6); ``stopped`` is the event that
    ended the run early (``None`` when it ran to the end) and ``t_end`` the time the run
    ended; ``closure_error`` the largest loop-closure residual seen [m, rad].
    """

    trajectory: Trajectory | None
    q: Array
    qd: Array
    theta: Array
    stopped: TrajectoryError | None = None
    closure_error: float = 0.0
    evaluations: int = 0
    t_end: float = 0.0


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
                                                       MAX_JUMP)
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


def simulate(robot: ParallelRobot, efforts: Efforts | Callable[[float], Array], *,
             t_span: tuple[float, float] | None = None, t_out: Array | None = None,
             start: PlatformState | None = None, wrench: WrenchInput = None,
             integrator: str = "dop853", rtol: float = 1e-9, atol: float = 1e-11,
             dt: float = 1e-3, interpolation: str = "cubic",
             max_condition: float | None = DEFAULT_MAX_CONDITION,
             controller: Controller | None = None,
             progress: Callable[[int, int], None] | None = None) -> SimulationResult:
    """Motion produced by actuator efforts, from ``start`` (default: home at rest).

    Args:
        efforts: Effort samples (interpolated, see the module docstring) or a function
            φ(t) -> (6,) [N or N·m].
        t_span: Start and end time (default: the effort samples' span).
        t_out: Output times (default: the effort sample times inside ``t_span``).
        wrench: External (f, m) at the platform mass center, world axes: constant, or a
            function of (t, PlatformState).
        integrator: ``dop853`` (default), ``rk45``, ``radau`` (adaptive), or ``rk4``
            (fixed step ``dt``).
        controller: Optional feedback ``u(t, q, qd)`` added to the efforts.
    Returns:
        The trajectory; when an event stops the run, ``stopped`` holds it and the
        trajectory ends at the event time.
        An adaptive run that needs more than :func:`step_budget` steps, or whose
        platform speed passes ``MAX_SPEED``, stops there with a ``TrajectoryError``.
    Raises:
        LoopdynError: Bad arguments (too few samples, an unknown integrator, a ``dt``
            whose steps exceed the budget).
    """
    if integrator not in INTEGRATORS:
        raise LoopdynError(f"integrator must be one of {', '.join(INTEGRATORS)}")
    if not (dt > 0 and np.isfinite(dt)):
        raise InputError(None, "dt", f"must be positive and finite, got {dt}")
    if isinstance(efforts, Efforts):
        phi = effort_function(efforts, interpolation)
        span = (float(efforts.t[0]), float(efforts.t[-1]))
        default_out = efforts.t
    else:
        phi = efforts
        if t_span is None:
            raise LoopdynError("t_span is needed when efforts are a function")
        span, default_out = t_span, None
    if t_span is not None:
        span = (float(t_span[0]), float(t_span[1]))
    if t_out is None:
        t_out = default_out if default_out is not None else np.linspace(*span, 101)
    t_out = np.asarray(t_out, dtype=float)
    t_out = t_out[(t_out >= span[0] - 1e-12) & (t_out <= span[1] + 1e-12)]
    budget = step_budget(span[1] - span[0])
    if integrator == "rk4" and (span[1] - span[0]) / dt > MAX_RK4_STEPS:
        raise InputError(None, "dt", f"{dt:g} s over {span[1] - span[0]:g} s is "
                         f"{(span[1] - span[0]) / dt:.3g} steps, more than the "
                         f"{MAX_RK4_STEPS} a run may take")
    sim = Simulator(robot, phi, wrench, max_condition, controller)
    start = start or PlatformState.at_rest(robot.home)
    y0 = sim.state_from(start.pose, np.asarray(start.omega, float), np.asarray(start.v, float))
    ys: list[Array] = []
    stopped: TrajectoryError | None = None
    t_end = span[1]
    k_out = 0

    def record_until(t_hi: float, dense: Callable[[float], Array]) -> None:
        nonlocal k_out
        while k_out < len(t_out) and t_out[k_out] <= t_hi + 1e-12:
            ys.append(dense(t_out[k_out]))
            k_out += 1

    def check_events(t_lo: float, t_hi: float, dense: Callable[[float], Array]) -> float | None:
        lim, cond, _ = sim.margins(t_hi, dense(t_hi))
        if lim >= 0.0 and cond >= 0.0:
            return None
        def g(s: float) -> float:
            a, b, _ = sim.margins(s, dense(s))
            return min(a, b)
        lo_val = g(t_lo)
        if lo_val < 0.0:
            return t_lo
        from scipy.optimize import brentq

        return brentq(g, t_lo, t_hi, xtol=1e-10, rtol=1e-12)

    try:
        sim.margins(span[0], y0)
        sim.start_legs = (sim._last.pose, sim._last.theta)  # outputs follow from here
        if integrator == "rk4":
            t, y = span[0], y0
            n_steps = int(np.ceil((span[1] - span[0]) / dt - 1e-9))
            h = (span[1] - span[0]) / max(n_steps, 1)
            record_until(t, lambda s: y0)
            for step in range(n_steps):
                f = sim.derivative
                k1 = f(t, y)
                k2 = f(t + h / 2, y + h / 2 * k1)
                k3 = f(t + h / 2, y + h / 2 * k2)
                k4 = f(t + h, y + h * k3)
                y_new = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
                t_new = span[0] + (step + 1) * h
                y_old, t_old = y, t
                dense = _hermite(t_old, y_old, k1, t_new, y_new, f(t_new, y_new))
                hit = check_events(t_old, t_new, dense)
                if hit is not None:
                    record_until(hit, dense)
                    t_end, stopped = hit, sim.event_error(hit, dense(hit))
                    break
                record_until(t_new, dense)
                t, y = t_new, y_new
                if progress is not None:
                    progress(step + 1, n_steps)
        else:
            from scipy import integrate

            solver_class = getattr(integrate, ADAPTIVE[integrator])
            solver = solver_class(sim.derivative, span[0], y0, span[1], rtol=rtol, atol=atol)
            record_until(span[0], lambda s: y0)
            steps = 0
            while solver.status == "running":
                t_old = solver.t
                steps = step_within_budget(solver, steps, budget)
                speed = float(np.abs(solver.y[7:13]).max())
                if not speed <= MAX_SPEED:
                    raise TrajectoryError(float(solver.t), f"the platform's speed reached "
                                          f"{speed:.3g} (rad/s or m/s): the motion diverged")
                dense = solver.dense_output()
                hit = check_events(t_old, solver.t, dense)
                if hit is not None:
                    record_until(hit, dense)
                    t_end, stopped = hit, sim.event_error(hit, dense(hit))
                    break
                record_until(solver.t, dense)
                if progress is not None:
                    done = int(1000 * (solver.t - span[0]) / (span[1] - span[0]))
                    progress(done, 1000)
    except TrajectoryError as err:  # left the workspace, singular, integration failed
        stopped = err
        t_end = err.t
    return _result(sim, t_out[: len(ys)], ys, stopped, t_end)


def _result(sim: Simulator, t: Array, ys: list[Array], stopped: TrajectoryError | None,
            t_end: float) -> SimulationResult:
    """The outputs, evaluated for all output times at once (batched path)."""
    from .dynamics.batched import forward_batch

    robot = sim.robot
    n = len(ys)
    if n == 0:
        return SimulationResult(None, np.empty((0, 6)), np.empty((0, 6)), np.empty((0, 6, 6)),
                                stopped, sim.closure_error, sim.evaluations, t_end)
    Y = np.array(ys)
    R = rotation_from_quaternion(Y[:, 3:7])
    r = R @ robot.com
    p = Y[:, 0:3] - r
    tw = Y[:, 7:13]
    if isinstance(sim.phi, EffortSamples):  # all output times at once
        phi_t = sim.phi.many(t)
    else:
        phi_t = np.array([np.asarray(sim.phi(s), dtype=float) for s in t])
    if sim.controller is not None:
        def phi(q: Array, qd: Array) -> Array:
            return phi_t + np.array([sim.controller(float(s), qq, dd)
                                     for s, qq, dd in zip(t, q, qd)])
    else:
        phi = phi_t
    wrench = None
    if sim.wrench is not None:
        wrench = np.array([np.asarray(sim._wrench(float(s), Pose(pp, RR), y), dtype=float)
                           for s, pp, RR, y in zip(t, p, R, Y)])
    out = forward_batch(robot, t, R, p, tw, phi, wrench=wrench,
                        previous=sim.start_legs)
    w, dw = tw[:, :3], out["tdot"][:, :3]
    v, a = motion_at_origin(r, w, tw[:, 3:], dw, out["tdot"][:, 3:])
    rpy = np.unwrap(rpy_from_rotation(R), axis=0)
    # the loop closure at every output: the legs' tips against the platform's end frames
    sim.closure_error = max(sim.closure_error, sim._combined.closure(R, p, out["theta"]))
    traj = Trajectory(np.asarray(t, dtype=float), p, rpy, w.copy(), v, dw.copy(), a,
                      source="simulation")
    return SimulationResult(traj, out["q"], out["qd"], out["theta"], stopped,
                            sim.closure_error, sim.evaluations, t_end)
