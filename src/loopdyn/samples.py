"""The shipped sample trajectories: smooth mixes of heave, surge, roll, pitch and yaw.

Each channel is ``A · e(t) · sin(2π f t + φ)`` with ``e`` the septic ramp
35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷ (τ = t/1 s, clipped to 1), so the motion starts at home at rest
(position, velocity, acceleration and jerk zero at t = 0) and its jerk is continuous.
Derivatives are exact.
"""

from __future__ import annotations

import numpy as np

from .io.csvfiles import Trajectory
from .spatial import Array, Pose, euler_rate_matrix, euler_rate_matrix_dot

# channel: (amplitude [m or rad], frequency [Hz], phase [rad])
_CHANNELS = ("x", "y", "z", "roll", "pitch", "yaw")
AMPLITUDES: dict[str, dict[str, tuple[float, float, float]]] = {
    "flight-simulator": {"x": (0.12, 0.4, 0.0), "z": (0.12, 0.5, 0.7),
                         "roll": (0.08, 0.3, 0.0), "pitch": (0.06, 0.45, 1.0),
                         "yaw": (0.05, 0.35, 2.0)},
    "servo-rus": {"x": (0.004, 0.5, 0.0), "z": (0.004, 0.7, 0.7),
                  "roll": (0.03, 0.4, 0.0), "pitch": (0.03, 0.6, 1.0),
                  "yaw": (0.04, 0.5, 2.0)},
    "seed-sru": {"x": (0.05, 0.4, 0.0), "z": (0.05, 0.5, 0.7),
                 "roll": (0.07, 0.3, 0.0), "pitch": (0.06, 0.45, 1.0),
                 "yaw": (0.06, 0.35, 2.0)},
}


def _ramp(t: Array, t_ramp: float) -> tuple[Array, Array, Array]:
    s = np.clip(t / t_ramp, 0.0, 1.0)
    inside = (t < t_ramp).astype(float)
    e = 35 * s**4 - 84 * s**5 + 70 * s**6 - 20 * s**7
    de = (140 * s**3 - 420 * s**4 + 420 * s**5 - 140 * s**6) / t_ramp * inside
    dde = (420 * s**2 - 1680 * s**3 + 2100 * s**4 - 840 * s**5) / t_ramp**2 * inside
    return e, de, dde


def channel(t: Array, amp: float, freq: float, phase: float, t_ramp: float = 1.0
            ) -> tuple[Array, Array, Array]:
    """Value, rate and second rate of one ramped sinusoidal channel (zero at t = 0)."""
    w = 2 * np.pi * freq
    e, de, dde = _ramp(t, t_ramp)
    s, c = np.sin(w * t + phase) - np.sin(phase), np.cos(w * t + phase)
    f = amp * e * s
    df = amp * (de * s + e * w * c)
    ddf = amp * (dde * s + 2 * de * w * c - e * w * w * (s + np.sin(phase)))
    return f, df, ddf


def sample_trajectory(name: str, home: Pose, *, duration: float = 4.0, rate: float = 100.0,
                      times: Array | None = None) -> Trajectory:
    """The sample trajectory of a shipped robot about its home pose, with derivatives.

    Sampled at ``rate`` [Hz] over ``duration`` [s], or at the given ``times``.
    """
    if times is None:
        t = np.arange(int(round(duration * rate)) + 1) / rate
    else:
        t = np.atleast_1d(np.asarray(times, dtype=float))
    spec = AMPLITUDES[name]
    vals = {c: channel(t, *spec.get(c, (0.0, 1.0, 0.0))) for c in _CHANNELS}
    xyz = np.column_stack([vals[c][0] for c in "xyz"]) + home.p
    v = np.column_stack([vals[c][1] for c in "xyz"])
    a = np.column_stack([vals[c][2] for c in "xyz"])
    rpy0 = home.rpy
    rpy = np.column_stack([vals[c][0] for c in ("roll", "pitch", "yaw")]) + rpy0
    rd = np.column_stack([vals[c][1] for c in ("roll", "pitch", "yaw")])
    rdd = np.column_stack([vals[c][2] for c in ("roll", "pitch", "yaw")])
    omega = np.array([euler_rate_matrix(r) @ d for r, d in zip(rpy, rd)])
    domega = np.array([euler_rate_matrix(r) @ dd + euler_rate_matrix_dot(r, d) @ d
                       for r, d, dd in zip(rpy, rd, rdd)])
    return Trajectory(t, xyz, rpy, omega, v, domega, a, source=f"{name} sample")
