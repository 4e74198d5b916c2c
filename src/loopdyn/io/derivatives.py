"""Derivatives of a sampled platform trajectory (when the CSV has no derivative group).

Method: an interpolating cubic spline with not-a-knot end conditions
(``scipy.interpolate.CubicSpline``) through each of x, y, z and the unwrapped roll,
pitch, yaw. Velocities and accelerations are the spline's first and second
derivatives; the angular velocity and acceleration follow from the rpy rates:
ω = E(rpy) d(rpy)/dt and ω̇ = E d²(rpy)/dt² + Ė d(rpy)/dt for R = Rz Ry Rx. The spline
is exact for cubic motions and has continuous accelerations; it needs four samples.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..errors import InputError
from ..spatial import Array, euler_rate_matrix, euler_rate_matrix_dot
from .csvfiles import Trajectory

MIN_SAMPLES = 4
MIN_STEP = 1e-9  # [s] smallest time step the fit accepts


def with_derivatives(traj: Trajectory) -> Trajectory:
    """``traj`` with its derivative group, computed by the spline fit if absent."""
    if traj.has_derivatives:
        return traj
    from scipy.interpolate import CubicSpline  # imported here: it costs 0.3 s

    dt = np.diff(traj.t)
    if len(dt) and dt.min() < MIN_STEP:
        i = int(np.argmin(dt)) + 1
        raise InputError(traj.source, f"line {traj.first_line + i}", f"time step "
                         f"{dt[i - 1]:.3g} s below {MIN_STEP:g} s: the derivative fit needs "
                         "distinct times (or give the derivative group)")
    if len(traj) < MIN_SAMPLES:
        raise InputError(traj.source, None, f"{len(traj)} samples: the derivative fit needs "
                         f"at least {MIN_SAMPLES} (or give the derivative group)")
    rpy = np.unwrap(traj.rpy, axis=0)
    try:
        pos = CubicSpline(traj.t, traj.xyz, axis=0, bc_type="not-a-knot")
        ang = CubicSpline(traj.t, rpy, axis=0, bc_type="not-a-knot")
    except ValueError as err:  # scipy refuses the samples: say so in loopdyn's terms
        raise InputError(traj.source, None, f"the derivative fit failed: {err}") from None
    rd, rdd = ang(traj.t, 1), ang(traj.t, 2)
    omega = np.empty_like(rd)
    domega = np.empty_like(rd)
    for i in range(len(traj)):
        E = euler_rate_matrix(rpy[i])
        omega[i] = E @ rd[i]
        domega[i] = E @ rdd[i] + euler_rate_matrix_dot(rpy[i], rd[i]) @ rd[i]
    return replace(traj, omega=omega, v=pos(traj.t, 1), domega=domega, a=pos(traj.t, 2))


def spline_derivatives(t: Array, values: Array, *, source: object | None = None,
                       first_line: int = 2) -> tuple[Array, Array]:
    """First and second derivatives at the samples by the method above (interpolating
    cubic spline, not-a-knot ends) for any columns ``values`` (n, k), used as given (no
    unwrapping). ``first_line`` is the file line of sample 0, for messages.

    Raises:
        InputError: Fewer than four samples, time steps below 1 ns.
    """
    from scipy.interpolate import CubicSpline

    dt = np.diff(t)
    if len(dt) and dt.min() < MIN_STEP:
        i = int(np.argmin(dt)) + 1
        raise InputError(source, f"line {first_line + i}", f"time step {dt[i - 1]:.3g} s "
                         f"below {MIN_STEP:g} s: the derivative fit needs distinct times "
                         "(or give the derivative group)")
    if len(t) < MIN_SAMPLES:
        raise InputError(source, None, f"{len(t)} samples: the derivative fit needs at least "
                         f"{MIN_SAMPLES} (or give the derivative group)")
    try:
        spline = CubicSpline(t, values, axis=0, bc_type="not-a-knot")
    except ValueError as err:
        raise InputError(source, None, f"the derivative fit failed: {err}") from None
    return spline(t, 1), spline(t, 2)
