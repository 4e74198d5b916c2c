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
from ..spatial import euler_rate_matrix, euler_rate_matrix_dot
from .csvfiles import Trajectory

MIN_SAMPLES = 4


def with_derivatives(traj: Trajectory) -> Trajectory:
    """``traj`` with its derivative group, computed by the spline fit if absent."""
    if traj.has_derivatives:
        return traj
    from scipy.interpolate import CubicSpline  # imported here: it costs 0.3 s
    if len(traj) < MIN_SAMPLES:
        raise InputError(traj.source, None, f"{len(traj)} samples: the derivative fit needs "
                         f"at least {MIN_SAMPLES} (or give the derivative group)")
    pos = CubicSpline(traj.t, traj.xyz, axis=0, bc_type="not-a-knot")
    rpy = np.unwrap(traj.rpy, axis=0)
    ang = CubicSpline(traj.t, rpy, axis=0, bc_type="not-a-knot")
    rd, rdd = ang(traj.t, 1), ang(traj.t, 2)
    omega = np.empty_like(rd)
    domega = np.empty_like(rd)
    for i in range(len(traj)):
        E = euler_rate_matrix(rpy[i])
        omega[i] = E @ rd[i]
        domega[i] = E @ rdd[i] + euler_rate_matrix_dot(rpy[i], rd[i]) @ rd[i]
    return replace(traj, omega=omega, v=pos(traj.t, 1), domega=domega, a=pos(traj.t, 2))
