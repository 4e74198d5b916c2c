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
from dataclasses import dataclass

import numpy as np

from .dynamics.parallel import PlatformState
from .errors import InputError, LoopdynError, TrajectoryError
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
from .io.csvfiles import Efforts, Trajectory
from .model.robot import ParallelRobot
from .platform_inverse import DEFAULT_MAX_CONDITION
from .simulator import Controller, Simulator, WrenchInput
from .spatial import (
    Array,
    Pose,
    motion_at_origin,
    rotation_from_quaternion,
    rpy_from_rotation,
)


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
