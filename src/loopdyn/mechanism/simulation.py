"""Simulation of a mechanism (Eq. 12.32 in the general form of Sect. 12.2, the forward
dynamics of :mod:`loopdyn.mechanism.forward`).

The state is the tree's configuration q and velocity v. So that every joint type
(quaternions of ball and free joints included) is integrated the same way, the
integrators see the state in a chart centred on the configuration at the start of
the step: y = (δ, v) with q = q_c ⊕ δ (``pin.integrate``) and δ̇ = J(δ)⁻¹ v (J =
``pin.dIntegrate`` with respect to δ), v̇ from the forward dynamics. After every
accepted step the loops are closed again and the chart is re-centred:

* q is projected onto the closure manifold by Newton on the closure residual with the
  least-norm correction (:func:`loopdyn.mechanism.kinematics.solve_positions`, to
  1e-12 m or rad);
* v is projected onto ker K at the projected q in the kinetic-energy metric: the
  admissible velocity nearest to v in ‖·‖_M (v' = N (NᵀWN)⁻¹ NᵀW v, W = M plus a
  ``MASSLESS`` fraction of its largest diagonal entry so that a massless idle mode keeps
  its rate). To first order this correction does not change the kinetic energy.

The integrator then restarts from the projected state (δ = 0) with the step size it
had proposed (scipy's public ``first_step``: no solver internals are touched; the
Runge-Kutta methods keep no other memory of the run, so they take the same steps as
without restarts). Radau is given a Jacobian by forward differences that is kept
across restarts (refreshed every ten steps, or after a step shorter than proposed).
Since δ is 0 at the start of each step, its absolute tolerance is rtol × |q| of the
centre (as if q itself were integrated). The outputs are read from the steps' dense
output and projected the same way, so every output is closed (to 1e-12 where round-off
allows). This is what keeps the residual at round-off: without the projection the
integrator's error in the constrained directions would accumulate as a drift.

Efforts between samples, the integrators (``dop853``, ``rk45``, ``radau``, or the
fixed-step ``rk4``), the step budgets and ``MAX_SPEED`` are those of
:mod:`loopdyn.simulation`. Events stop the run at the time they occur (located by
bisection on the step's dense output), the result kept up to there with the event in
``stopped``:

* a one-dof joint of the tree reaches its position limit (the Pinocchio model's, where
  finite; an empty range, lower = upper, is none):
  :class:`~loopdyn.errors.JointLimitError`;
* the actuated joints no longer determine the motion: the scaled condition number κ
  of their twist-shaping map T (the measure of :mod:`loopdyn.mechanism.conditioning`,
  the one ``inverse`` refuses by) reaches ``max_condition``, or a step crosses a
  singularity (σ_r small only for an instant inside it: seen by the sign of a
  determinant that is continuous along the step, see ``_Run._rank``), or the closures
  change rank (the mobility changes): :class:`~loopdyn.errors.SingularConfigurationError`;
* divergence: a tree rate beyond ``MAX_SPEED``, a state that is not finite, loops that
  cannot be closed again, or more steps than the budget:
  :class:`~loopdyn.errors.TrajectoryError`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..defaults import DEFAULT_MAX_CONDITION
from ..errors import (
    InputError,
    LoopdynError,
    TrajectoryError,
)
from ..spatial import Array
from .forward import forward_sample
from .integration import _RadauJacobian, _Run
from .kinematics import (
    assemble,
    coordinates,
    joint_values,
    residual,
)
from .model import Mechanism

if TYPE_CHECKING:
    from ..integrators import EffortSamples


# --- simulation ----------------------------------------------------------------------------
@dataclass(frozen=True)
class MechanismSimulation:
    """A mechanism's motion at the output times ``t`` (n,).

    ``q`` (n, nq), ``v``, ``vdot`` (n, nv): the tree's state and accelerations, every
    row closed by the projection (to 1e-12); ``joints``, ``joint_rates``, ``joint_accelerations`` (n, n_a)
    the actuated joints' (a continuous joint's angle unwrapped); ``task`` (n, k) the
    task frame's masked x y z roll pitch yaw (rpy unwrapped), or None without a task;
    ``phi`` (n, n_a) the efforts applied. ``stopped`` is the event that ended the run
    early (None when it ran to the end; the rows are those before it), ``t_end`` the
    time the run ended; ``closure_error`` the largest closure residual of an output
    [m, rad], ``correction`` the largest projection of a step's end configuration onto
    the closures [rad or m] (the drift one step would have left); ``evaluations`` of
    the forward dynamics and accepted ``steps``.
    """

    t: Array
    q: Array
    v: Array
    vdot: Array
    joints: Array
    joint_rates: Array
    joint_accelerations: Array
    task: Array | None
    phi: Array
    stopped: TrajectoryError | None
    t_end: float
    closure_error: float
    correction: float
    evaluations: int
    steps: int


def _efforts_input(t: Array, phi: Array | Callable[[float], Array], n_a: int,
                   interpolation: str) -> tuple[Callable[[float], Array], Array | None]:
    """(φ(t), the samples' interpolant or None for a function)."""
    if callable(phi):
        return phi, None
    f = np.asarray(phi, dtype=float)
    if f.ndim == 1 and n_a == 1:
        f = f[:, None]
    if f.shape != (len(t), n_a):
        raise InputError(None, "efforts", f"expected {len(t)} samples of {n_a} efforts, got "
                         f"an array of shape {f.shape}")
    if not np.all(np.isfinite(f)):
        raise InputError(None, "efforts", "the efforts are not all finite")
    from ..integrators import EffortSamples

    samples = EffortSamples(t, f, interpolation)
    return samples, samples


def simulate_mechanism(asm_or_mech, q0: Array | None = None, efforts_t: Array | None = None,
                       efforts_phi: Array | Callable[[float], Array] | None = None, *,
                       v0: Array | None = None, t_out: Array | None = None,
                       integrator: str = "dop853", rtol: float = 1e-9, atol: float = 1e-11,
                       dt: float = 1e-3, interpolation: str = "cubic",
                       max_condition: float | None = DEFAULT_MAX_CONDITION,
                       wrench: tuple[int, Array] | None = None,
                       progress: Callable[[int, int], None] | None = None
                       ) -> MechanismSimulation:
    """The motion that actuator efforts produce, from (q0, v0) (see the module docstring).

    Args:
        asm_or_mech: An :class:`~loopdyn.mechanism.loading.Assembled` (q0 defaults to its
            home) or a :class:`~loopdyn.mechanism.model.Mechanism` (q0 defaults to the
            loops closed from its start pose).
        q0: The start configuration (its loops are closed first, from there).
        efforts_t: The effort sample times (n,), strictly increasing: the run covers
            their span; also the output times unless ``t_out`` is given.
        efforts_phi: The samples (n, n_a) [N or N·m, before the gear], interpolated
            (``interpolation``: ``cubic`` or ``linear``), or a function φ(t) -> (n_a,).
        v0: The start tree velocity (projected on ker K); at rest by default.
        integrator: ``dop853`` (default), ``rk45``, ``radau`` (adaptive: ``rtol``,
            ``atol``) or ``rk4`` (fixed step ``dt``).
        max_condition: The largest scaled condition number of the actuated joints' T
            before the run stops (None: only where its rank is lost).
        wrench: A constant external wrench (Pinocchio frame id, [fx fy fz mx my mz]
            world axes) at the mass centre of that frame's body
            (:func:`loopdyn.mechanism.wrench_on` makes it from a frame's name).
    Returns:
        The motion; when an event stops the run, ``stopped`` holds it and the rows end
        before it.
    Raises:
        LoopdynError: Bad arguments (fewer than two samples, time not increasing, an
            unknown integrator or interpolation, a ``dt`` whose steps exceed the budget).
        ClosureError: The loops do not close from ``q0``.
    """
    from scipy.optimize import brentq

    from ..kinematics.ik import LIMIT_SLACK
    from ..integrators import (
        ADAPTIVE,
        INTEGRATORS,
        MAX_RK4_STEPS,
        MAX_SPEED,
        _hermite,
        step_budget,
        step_within_budget,
    )
    from .loading import Assembled

    if isinstance(asm_or_mech, Assembled):
        mech, home = asm_or_mech.mech, asm_or_mech.q_home
    elif isinstance(asm_or_mech, Mechanism):
        mech, home = asm_or_mech, None
    else:
        raise LoopdynError("simulate_mechanism takes an assembled mechanism or a Mechanism")
    if integrator not in INTEGRATORS:
        raise LoopdynError(f"integrator must be one of {', '.join(INTEGRATORS)}")
    if interpolation not in ("cubic", "linear"):
        raise LoopdynError(f"interpolation must be 'cubic' or 'linear', got {interpolation!r}")
    if not (dt > 0 and np.isfinite(dt)):
        raise InputError(None, "dt", f"must be positive and finite, got {dt}")
    if efforts_t is None or efforts_phi is None:
        raise LoopdynError("the effort sample times and the efforts are needed")
    t_samples = np.asarray(efforts_t, dtype=float).ravel()
    if len(t_samples) < 2:
        raise LoopdynError(f"{mech.source}: at least two effort samples (or times) are needed")
    if not np.all(np.isfinite(t_samples)) or np.any(np.diff(t_samples) <= 0):
        raise InputError(None, "efforts", "the sample times must be finite and strictly "
                         "increasing")
    n_a = len(mech.actuated)
    phi, samples = _efforts_input(t_samples, efforts_phi, n_a, interpolation)
    span = (float(t_samples[0]), float(t_samples[-1]))
    t_out = t_samples if t_out is None else np.asarray(t_out, dtype=float).ravel()
    t_out = t_out[(t_out >= span[0] - 1e-12) & (t_out <= span[1] + 1e-12)]
    duration = span[1] - span[0]
    if integrator == "rk4" and duration / dt > MAX_RK4_STEPS:
        raise InputError(None, "dt", f"{dt:g} s over {duration:g} s is {duration / dt:.3g} "
                         f"steps, more than the {MAX_RK4_STEPS} a run may take")
    budget = step_budget(duration)

    run = _Run(mech, phi, max_condition, LIMIT_SLACK, wrench)
    nv = mech.nv
    start = home if q0 is None else np.asarray(q0, dtype=float)
    if q0 is not None or start is None:
        start, _ = assemble(mech, run.s, start)
    v_start = np.zeros(nv) if v0 is None else np.asarray(v0, dtype=float)
    if v_start.shape != (nv,) or not np.all(np.isfinite(v_start)):
        raise InputError(None, "v0", f"expected {nv} finite tree velocities")
    q_start, v_start = run.project(span[0], start, v_start)
    run.q_c = q_start
    y = np.concatenate([np.zeros(nv), v_start])

    rows_q: list[Array] = []
    rows_v: list[Array] = []
    stopped: TrajectoryError | None = None
    t_end = span[1]
    k_out = 0
    steps = 0

    def record_until(t_hi: float, dense: Callable[[float], tuple[Array, Array]]) -> None:
        nonlocal k_out
        while k_out < len(t_out) and t_out[k_out] <= t_hi + 1e-12:
            q, v = run.project(float(t_out[k_out]), *dense(float(t_out[k_out])))
            rows_q.append(q)
            rows_v.append(v)
            k_out += 1

    def check_events(t_lo: float, t_hi: float,
                     dense: Callable[[float], tuple[Array, Array]]) -> float | None:
        if min(run.margins(dense(t_hi)[0], keep=True)) >= 0.0:
            run.ref = run.next_ref  # the next step's reference
            return None

        def g(s: float) -> float:
            return min(run.margins(dense(s)[0]))

        if g(t_lo) < 0.0:
            return t_lo
        return float(brentq(g, t_lo, t_hi, xtol=1e-10, rtol=1e-12))

    def chart_dense(chart: Array, dense_y: Callable[[float], Array]
                    ) -> Callable[[float], tuple[Array, Array]]:
        return lambda s: run.state(chart, dense_y(s))

    def check_speed(t: float, y_new: Array) -> None:
        speed = float(np.abs(y_new[nv:]).max()) if nv else 0.0
        if not speed <= MAX_SPEED:
            raise TrajectoryError(t, f"a tree rate reached {speed:.3g} (rad/s or m/s): the "
                                  "motion diverged")

    try:
        lim, cond = run.margins(q_start, keep=True)
        if lim < 0.0 or cond < 0.0:
            raise run.event_error(span[0], q_start)
        run.ref = run.next_ref
        record_until(span[0], lambda s: (q_start, v_start))
        if integrator == "rk4":
            n_steps = max(int(np.ceil(duration / dt - 1e-9)), 1)
            h = duration / n_steps
            t = span[0]
            f = run.derivative
            for step in range(n_steps):
                t_new = span[0] + (step + 1) * h
                k1 = f(t, y)
                k2 = f(t + h / 2, y + h / 2 * k1)
                k3 = f(t + h / 2, y + h / 2 * k2)
                k4 = f(t + h, y + h * k3)
                y_new = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
                steps += 1
                check_speed(t_new, y_new)
                dense = chart_dense(run.q_c, _hermite(t, y, k1, t_new, y_new,
                                                      f(t_new, y_new)))
                hit = check_events(t, t_new, dense)
                if hit is not None:
                    record_until(hit, dense)
                    t_end, stopped = hit, run.event_error(hit, dense(hit)[0])
                    break
                record_until(t_new, dense)
                y, t = run.recentre(t_new, y_new), t_new
                if progress is not None:
                    progress(step + 1, n_steps)
        else:
            from scipy import integrate

            cls = getattr(integrate, ADAPTIVE[integrator])
            jac = _RadauJacobian(run) if integrator == "radau" else None

            def start_solver(t0: float, y0: Array, first: float | None):
                kw = {"first_step": first} if first is not None else {}
                if jac is not None:
                    kw["jac"] = jac
                return cls(run.derivative, t0, y0, span[1], rtol=rtol,
                           atol=run.tolerances(rtol, atol), **kw)

            solver = start_solver(span[0], y, None)
            first_given = None
            while solver.status == "running":
                t_old = solver.t
                steps = step_within_budget(solver, steps, budget)
                check_speed(float(solver.t), solver.y)
                dense = chart_dense(run.q_c, solver.dense_output())
                hit = check_events(t_old, float(solver.t), dense)
                if hit is not None:
                    record_until(hit, dense)
                    t_end, stopped = hit, run.event_error(hit, dense(hit)[0])
                    break
                record_until(float(solver.t), dense)
                if progress is not None:
                    progress(int(1000 * (solver.t - span[0]) / duration), 1000)
                if solver.status != "running":
                    break
                # the loops closed again, the chart centred there: the integrator
                # restarts with the step it proposed
                t = float(solver.t)
                y = run.recentre(t, solver.y)
                first = min(float(getattr(solver, "h_abs", solver.step_size)), span[1] - t)
                if not first > 0:
                    break
                if jac is not None:
                    jac.after_step(solver.step_size, first_given)
                first_given = first
                solver = start_solver(t, y, first)
    except TrajectoryError as err:  # diverged, singular, integration failed, at the start
        stopped, t_end = err, err.t
    return _result(run, t_out[:len(rows_q)], rows_q, rows_v, samples, stopped, t_end, steps)


def _result(run: _Run, t: Array, rows_q: list[Array], rows_v: list[Array],
            samples: EffortSamples | None, stopped: TrajectoryError | None, t_end: float,
            steps: int) -> MechanismSimulation:
    """The outputs: accelerations, actuated joints, task coordinates, efforts."""
    mech, s = run.mech, run.s
    model = mech.model
    n, n_a = len(rows_q), len(mech.actuated)
    Q = np.array(rows_q).reshape(n, model.nq)
    V = np.array(rows_v).reshape(n, model.nv)
    if samples is not None:
        phi = samples.many(t) if n else np.zeros((0, n_a))
    else:
        phi = np.array([np.asarray(run.phi(float(x)), dtype=float) for x in t]).reshape(n, n_a)
    A = np.array([forward_sample(mech, s, q, v, f, run.wrench).vdot
                  for q, v, f in zip(Q, V, phi)]
                 ).reshape(n, model.nv)
    joints = np.array([joint_values(mech, q) for q in Q]).reshape(n, n_a)
    turning = [k for k, j in enumerate(mech.act_j) if model.nqs[int(j)] == 2]
    if turning and n:  # a continuous joint's angle, from its cos and sin, made continuous
        joints[:, turning] = np.unwrap(joints[:, turning], axis=0)
    task = None
    if mech.task is not None:
        task = np.array([coordinates(mech, s, q) for q in Q]).reshape(n, len(mech.task_rows))
        rot = [c for c, i in enumerate(mech.task_rows) if i >= 3]
        if rot and n:
            task[:, rot] = np.unwrap(task[:, rot], axis=0)
    closure = max((float(np.abs(residual(mech, s, q)).max(initial=0.0)) for q in Q),
                  default=0.0)
    return MechanismSimulation(np.asarray(t, dtype=float), Q, V, A, joints,
                               V[:, mech.act_v], A[:, mech.act_v], task, phi, stopped,
                               float(t_end), closure, run.correction, run.evaluations, steps)
