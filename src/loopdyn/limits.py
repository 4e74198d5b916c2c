"""The actuators' ratings against a motion: efforts beyond ``<limit effort>`` and rates
beyond ``<limit velocity>`` of each leg's actuated joint (0 in the URDF: no rating).

The command line warns (one line) or, with ``--strict``, refuses the run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model.robot import ParallelRobot
from .spatial import Array


@dataclass(frozen=True)
class LimitExceeded:
    """One actuator past one of its ratings along a motion."""

    leg: int  # 0-based, in the description's order
    joint: str
    quantity: str  # "effort" or "rate"
    t: float  # the first time it is past the limit [s]
    peak: float  # the largest |value| over the motion
    limit: float
    unit: str

    def __str__(self) -> str:
        return (f"leg {self.leg + 1} ({self.joint}) {self.quantity} {self.peak:.4g} {self.unit} "
                f"exceeds its limit {self.limit:.4g} {self.unit}, first at t={self.t:.6g} s")


def limit_violations(robot: ParallelRobot, t: Array, efforts: Array, rates: Array
                     ) -> list[LimitExceeded]:
    """Every actuator rating the motion exceeds: ``efforts`` and actuated joint
    ``rates`` are (n, legs) at times ``t``; ordered by the first time."""
    found = []
    for i, leg in enumerate(robot.legs):
        k = leg.k
        prismatic = bool(leg.prismatic[k])
        for quantity, values, limit, unit in (
                ("effort", efforts[:, i], leg.effort_limit[k], "N" if prismatic else "N m"),
                ("rate", rates[:, i], leg.velocity_limit[k], "m/s" if prismatic else "rad/s")):
            if not limit > 0:
                continue
            over = np.abs(values) > limit
            if over.any():
                first = int(np.argmax(over))
                found.append(LimitExceeded(i, leg.joint_names[k], quantity, float(t[first]),
                                           float(np.abs(values).max()), float(limit), unit))
    return sorted(found, key=lambda v: (v.t, v.leg))
