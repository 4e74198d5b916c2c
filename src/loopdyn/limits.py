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

    actuator: str  # "leg 3 (leg3_slide)", or a mechanism's joint name
    quantity: str  # "effort" or "rate"
    t: float  # the first time it is past the limit [s]
    peak: float  # the largest |value| over the motion
    limit: float
    unit: str

    def __str__(self) -> str:
        return (f"{self.actuator} {self.quantity} {self.peak:.4g} {self.unit} exceeds its "
                f"limit {self.limit:.4g} {self.unit}, first at t={self.t:.6g} s")


def violations(names: list[str], prismatic: list[bool], t: Array, efforts: Array,
               rates: Array, effort_limits: Array, velocity_limits: Array
               ) -> list[LimitExceeded]:
    """Every rating exceeded: ``efforts`` and ``rates`` (n, k) of the k actuators named,
    against their limits (0, or not finite: no rating); ordered by the first time."""
    found = []
    for i, name in enumerate(names):
        units = ("N", "m/s") if prismatic[i] else ("N m", "rad/s")
        for quantity, values, limit, unit in (
                ("effort", efforts[:, i], effort_limits[i], units[0]),
                ("rate", rates[:, i], velocity_limits[i], units[1])):
            if not (0 < limit < 1e30):  # no rating given
                continue
            over = np.abs(values) > limit
            if over.any():
                first = int(np.argmax(over))
                found.append(LimitExceeded(name, quantity, float(t[first]),
                                           float(np.abs(values).max()), float(limit), unit))
    return sorted(found, key=lambda v: v.t)


def limit_violations(robot: ParallelRobot, t: Array, efforts: Array, rates: Array
                     ) -> list[LimitExceeded]:
    """:func:`violations` of a Stewart platform's legs' actuated joints."""
    legs = robot.legs
    return violations([f"leg {i + 1} ({leg.joint_names[leg.k]})" for i, leg in enumerate(legs)],
                      [bool(leg.prismatic[leg.k]) for leg in legs], t, efforts, rates,
                      np.array([leg.effort_limit[leg.k] for leg in legs]),
                      np.array([leg.velocity_limit[leg.k] for leg in legs]))
