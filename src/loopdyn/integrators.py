"""What both simulators share (the Stewart platform's, :mod:`loopdyn.simulation`, and a
mechanism's, :mod:`loopdyn.mechanism.simulation`): the integrators, the bounds on a
run's work (steps per simulated second, the span, the fixed steps), the efforts
between their samples and the cubic Hermite dense output of the fixed-step rk4."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .errors import InputError, LoopdynError, TrajectoryError
from .io.csvfiles import Efforts
from .spatial import Array


ADAPTIVE = {"rk45": "RK45", "dop853": "DOP853", "radau": "Radau"}  # scipy.integrate classes


INTEGRATORS = tuple(ADAPTIVE) + ("rk4",)


# Bounds on the work of one run (about 12 evaluations of some 0.1-0.3 ms a DOP853 step):
STEPS_PER_SECOND = 2_000  # adaptive steps per simulated second (the shipped robots take ~100)


MIN_STEPS = 5_000  # and never fewer: an adaptive run stops within about half a minute


MAX_RK4_STEPS = 200_000  # fixed steps (duration / dt), refused beyond: about a minute's work


MAX_SPAN = 3_600.0  # [s] the motion one simulation may cover (the budget grows with it)


MAX_SPEED = 1e4  # [rad/s, m/s] a platform beyond this has diverged: the run stops


def step_within_budget(solver, steps: int, budget: int) -> int:
    """One step of a scipy ODE solver; the steps taken so far, this one included.

    Raises:
        TrajectoryError: The step failed, or the run's ``budget`` of steps is spent.
    """
    message = solver.step()
    steps += 1
    if solver.status == "failed":
        raise TrajectoryError(float(solver.t), f"integration failed: {message}")
    if steps > budget:
        raise TrajectoryError(float(solver.t), f"stopped after {budget} steps (the budget "
                              "of the run): the motion is too stiff or too fast to follow")
    return steps


def step_budget(duration: float) -> int:
    """The most adaptive integration steps a run of ``duration`` seconds may take.

    Raises:
        InputError: A run longer than :data:`MAX_SPAN` (its work would be unbounded:
            simulate a long motion in parts).
    """
    if not duration <= MAX_SPAN:
        raise InputError(None, "efforts", f"span {duration:.6g} s: more than the "
                         f"{MAX_SPAN:g} s of motion one simulation may cover (its work grows "
                         "with the span: simulate a longer motion in parts)")
    return max(MIN_STEPS, int(np.ceil(STEPS_PER_SECOND * max(duration, 0.0))))


class EffortSamples:
    """φ(t) interpolated from effort samples (n, n_a) (any number of actuators); also
    takes an array of times (m,) -> (m, n_a)."""

    def __init__(self, t: Array, f: Array, interpolation: str) -> None:
        self.t, self.f = t, f
        self.spline = None
        if interpolation == "cubic" and len(t) >= 4:
            from scipy.interpolate import CubicSpline

            self.spline = CubicSpline(t, f, axis=0, bc_type="not-a-knot")

    def __call__(self, s: float | Array) -> Array:
        if self.spline is not None:
            return self.spline(s)
        return np.stack([np.interp(s, self.t, self.f[:, j]) for j in range(self.f.shape[1])],
                        axis=-1)

    def many(self, s: Array) -> Array:
        return np.asarray(self(np.asarray(s, dtype=float)), dtype=float).reshape(
            len(s), self.f.shape[1])


def effort_function(efforts: Efforts, interpolation: str = "cubic") -> Callable[[float], Array]:
    """φ(t) from effort samples (see the module docstring)."""
    t, f = efforts.t, efforts.f
    if len(t) < 2:
        raise LoopdynError(f"{efforts.source}: at least two effort samples are needed")
    if interpolation not in ("cubic", "linear"):
        raise ValueError(f"interpolation must be 'cubic' or 'linear', got {interpolation!r}")
    return EffortSamples(t, f, interpolation)


def _hermite(t0: float, y0: Array, f0: Array, t1: float, y1: Array, f1: Array
             ) -> Callable[[float], Array]:
    """Cubic Hermite interpolant over one fixed step (dense output for rk4)."""
    h = t1 - t0

    def dense(t: float) -> Array:
        s = (t - t0) / h
        h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
        h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
        return h00 * y0 + h10 * h * f0 + h01 * y1 + h11 * h * f1

    return dense
