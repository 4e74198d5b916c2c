"""Actuator sizing: the figures a motor and its drive are chosen by, from the efforts and
rates of the actuated joints along a motion (pure numpy).

:func:`size_actuators` takes the sample times ``t`` (n,), the joint-side efforts (n, k)
[N or N m] and rates (n, k) [m/s or rad/s] of k actuators, their ratings and their gear
or screw ratios, and gives per actuator (:class:`ActuatorFigures`):

- peak |effort| and its time, RMS effort ``sqrt(∫ f² dt / T)``;
- peak |rate| and its time, RMS rate;
- mechanical power P = effort · rate: its largest and smallest value, its mean
  ``∫ P dt / T``; the energy delivered ``∫ max(P, 0) dt`` and regenerated
  ``∫ min(P, 0) dt`` (≤ 0). Every integral is the trapezoid rule on the samples (the
  clipped power samples for the two energies), T = t[-1] − t[0]; one sample: its value;
- against each rating (0, None or not finite: no rating) the fraction peak / rating and
  the first sample time where |value| > rating;
- motor side, with ratio g (joint effort = g × motor torque, motor speed = g × joint
  rate; a screw of lead l [m/turn]: g = 2π/l rad/m): peak and RMS motor torque, peak and
  RMS motor speed, and the ratings seen from the motor;
- the friction term, when given: Coulomb friction as a separate term (n, k) that the
  actuators supply on top of the rigid-body efforts. Every figure above is of the
  total, rigid-body efforts + friction; ``friction_peak`` and ``friction_energy`` (∫
  friction · rate dt ≥ 0, the energy the friction takes) are the term's own.

The friction of a joint is μ·sign(q̇) smoothed near zero rate as μ·tanh(q̇ / w),
:func:`friction_effort`, with the width ``w`` = :data:`FRICTION_WIDTH`.

:class:`SizingReport` holds the figures of all actuators; :meth:`SizingReport.to_json`
is the text ``loopdyn inverse --report FILE.json`` writes (schema in docs/REPORT.md).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .spatial import Array

FORMAT = "loopdyn-report/1"
FRICTION_WIDTH = 1e-3
"""[rad/s or m/s] w of the smoothed Coulomb friction μ·tanh(q̇ / w): the friction is within
0.5 % of ±μ from 3 w (3 mrad/s, 3 mm/s) on, and vanishes linearly (slope μ/w) at rest."""
NO_RATING = 1e30  # a rating at or above this (Pinocchio's default: the largest double) is none


def friction_effort(mu: Array | float, rate: Array, width: float = FRICTION_WIDTH) -> Array:
    """The smoothed Coulomb friction μ·tanh(rate / width) a joint moving at ``rate``
    meets, as the effort that overcomes it (same sign as the rate)."""
    return np.asarray(mu, dtype=float) * np.tanh(np.asarray(rate, dtype=float) / width)


def rating_or_none(value: float | None) -> float | None:
    """A rating as given (positive, finite, below :data:`NO_RATING`), else None."""
    if value is None:
        return None
    value = float(value)
    return value if 0.0 < value < NO_RATING else None


def _integral(t: Array, y: Array) -> float:
    """∫ y dt by the trapezoid rule (0 for one sample)."""
    if len(t) < 2:
        return 0.0
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def _mean(t: Array, y: Array) -> float:
    """∫ y dt / T, or y itself for one sample."""
    if len(t) < 2:
        return float(y[0])
    return _integral(t, y) / float(t[-1] - t[0])


def _rms(t: Array, y: Array) -> float:
    return math.sqrt(max(_mean(t, y * y), 0.0))


def _first_over(t: Array, values: Array, rating: float | None,
                negative: float | None = None) -> float | None:
    """The first sample time where |value| > rating (a negative value against
    ``negative`` when given), or None."""
    if rating is None:
        return None
    over = np.abs(values) > rating if negative is None else \
        (values > rating) | (-values > negative)
    return float(t[int(np.argmax(over))]) if over.any() else None


@dataclass(frozen=True)
class Rated:
    """One quantity of one actuator (its effort or its rate) against its rating."""

    peak: float  # the largest |value|
    t_peak: float  # [s] when it is reached (the first such sample)
    rms: float
    rating: float | None  # the largest |value| allowed (None: no rating)
    fraction: float | None  # peak / rating (per sign: the larger of the two sides')
    first_exceeded: float | None  # [s] the first sample time where |value| > rating
    # the largest -value allowed where it differs from ``rating`` (an asymmetric range,
    # MJCF forcerange): the positive values against ``rating``, the negative against it
    rating_negative: float | None = None

    @classmethod
    def of(cls, t: Array, values: Array, rating: float | None,
           negative: float | None = None) -> Rated:
        a = np.abs(values)
        k = int(np.argmax(a))
        rating = rating_or_none(rating)
        negative = None if rating is None else rating_or_none(negative)
        if negative == rating:
            negative = None
        peak = float(a[k])
        if rating is None:
            fraction = None
        elif negative is None:
            fraction = peak / rating
        else:
            fraction = max(float(np.max(values, initial=0.0)) / rating,
                           float(np.max(-values, initial=0.0)) / negative)
        return cls(peak, float(t[k]), _rms(t, values), rating, fraction,
                   _first_over(t, values, rating, negative), negative)

    def as_dict(self) -> dict:
        out = {"peak": self.peak, "t_peak": self.t_peak, "rms": self.rms,
               "rating": self.rating, "fraction": self.fraction,
               "first_exceeded": self.first_exceeded}
        if self.rating_negative is not None:
            out["rating_negative"] = self.rating_negative
        return out


@dataclass(frozen=True)
class ActuatorFigures:
    """The sizing figures of one actuator (joint side unless ``motor_``); see the
    module for each definition."""

    name: str  # the efforts file's column: "f3", or a mechanism's joint name
    joint: str  # the actuated joint
    prismatic: bool
    effort: Rated  # [N or N m], rigid-body efforts + friction
    rate: Rated  # [m/s or rad/s]
    power_max: float  # [W] the largest effort · rate
    power_min: float  # [W] the smallest (most regenerative) effort · rate
    power_mean: float  # [W] ∫ P dt / T
    energy_positive: float  # [J] ∫ max(P, 0) dt
    energy_regenerated: float  # [J] ∫ min(P, 0) dt (≤ 0)
    gear: float  # joint effort = gear × motor torque; motor speed = gear × joint rate
    motor_torque: Rated  # [N m, or N for a linear motor with gear 1 on a prismatic joint]
    motor_speed: Rated  # [rad/s, or m/s likewise]
    friction: bool  # whether a friction term is included
    friction_peak: float  # [N or N m] the largest |friction term|
    friction_energy: float  # [J] ∫ friction · rate dt: the energy the friction takes

    @property
    def units(self) -> tuple[str, str]:
        """(effort unit, rate unit) on the joint side."""
        return ("N", "m/s") if self.prismatic else ("N m", "rad/s")

    @property
    def motor_units(self) -> tuple[str, str]:
        """(torque unit, speed unit) on the motor side: a prismatic joint without a ratio
        (gear 1) has a linear motor."""
        if self.prismatic and self.gear == 1.0:
            return "N", "m/s"
        return "N m", "rad/s"

    def as_dict(self) -> dict:
        f_unit, r_unit = self.units
        m_unit, s_unit = self.motor_units
        return {
            "name": self.name, "joint": self.joint,
            "kind": "prismatic" if self.prismatic else "revolute",
            "units": {"effort": f_unit, "rate": r_unit, "power": "W", "energy": "J",
                      "motor_torque": m_unit, "motor_speed": s_unit},
            "effort": self.effort.as_dict(),
            "rate": self.rate.as_dict(),
            "power": {"max": self.power_max, "min": self.power_min, "mean": self.power_mean},
            "energy": {"positive": self.energy_positive,
                       "regenerated": self.energy_regenerated,
                       "net": self.energy_positive + self.energy_regenerated},
            "friction": {"included": self.friction, "peak": self.friction_peak,
                         "energy": self.friction_energy},
            "motor": {"gear": self.gear, "torque": self.motor_torque.as_dict(),
                      "speed": self.motor_speed.as_dict()},
        }


@dataclass(frozen=True)
class Margin:
    """The quantity closest to (or furthest past) its rating."""

    actuator: str
    quantity: str  # "effort" or "rate"
    fraction: float  # peak / rating
    first_exceeded: float | None

    def __str__(self) -> str:
        text = f"{self.actuator} {self.quantity} at {_percent(self.fraction)} % of its rating"
        if self.first_exceeded is not None:
            text += f", exceeded first at t={self.first_exceeded:.6g} s"
        return text


def _percent(fraction: float) -> str:
    v = 100.0 * fraction
    return f"{v:.0f}" if v >= 10 else f"{v:.2g}"


@dataclass(frozen=True)
class SizingReport:
    """The figures of every actuator along one motion."""

    t_start: float
    t_end: float
    samples: int
    actuators: tuple[ActuatorFigures, ...]
    friction_width: float = FRICTION_WIDTH
    model: str = ""
    trajectory: str = ""
    notes: tuple[str, ...] = field(default_factory=tuple)
    # a mechanism's energy balance along the motion (loopdyn.mechanism.energy), or None
    balance: dict | None = None

    def worst(self) -> Margin | None:
        """The largest peak / rating over every rated effort and rate (None: no
        rating); of equal fractions, the first actuator, effort before rate."""
        best: Margin | None = None
        for a in self.actuators:
            for quantity, r in (("effort", a.effort), ("rate", a.rate)):
                if r.fraction is not None and (best is None or r.fraction > best.fraction):
                    best = Margin(a.name, quantity, r.fraction, r.first_exceeded)
        return best

    def summary(self) -> str:
        """``worst margin: f3 effort at 82 % of its rating`` (or that no rating is given)."""
        worst = self.worst()
        return "no actuator ratings given" if worst is None else f"worst margin: {worst}"

    def as_dict(self) -> dict:
        worst = self.worst()
        return {
            "format": FORMAT,
            "model": self.model,
            "trajectory": self.trajectory,
            "samples": self.samples,
            "t_start": self.t_start,
            "t_end": self.t_end,
            "friction_width": self.friction_width,
            "worst": None if worst is None else {
                "actuator": worst.actuator, "quantity": worst.quantity,
                "fraction": worst.fraction, "first_exceeded": worst.first_exceeded},
            "actuators": [a.as_dict() for a in self.actuators],
            "notes": list(self.notes),
        } | ({} if self.balance is None else {"energy_balance": dict(self.balance)})

    def to_json(self) -> str:
        """The report as JSON text (two-space indent, a final newline; finite numbers,
        ``null`` where there is no rating or no exceedance)."""
        return json.dumps(self.as_dict(), indent=2, allow_nan=False) + "\n"


def _column(values: Sequence[float] | Array | float | None, k: int, default: float,
            label: str) -> Array:
    """k values: ``default`` for None, one value for all, or k values."""
    if values is None:
        return np.full(k, default)
    a = np.asarray(values, dtype=float)
    if a.ndim == 0:
        return np.full(k, float(a))
    if a.shape != (k,):
        raise ValueError(f"{label}: expected {k} values, got shape {a.shape}")
    return a


def size_actuators(t: Array, efforts: Array, rates: Array, *, names: Sequence[str],
                   joints: Sequence[str] | None = None,
                   prismatic: Sequence[bool] | None = None,
                   effort_ratings: Sequence[float | None] | Array | None = None,
                   rate_ratings: Sequence[float | None] | Array | None = None,
                   effort_negative: Sequence[float | None] | Array | None = None,
                   gear: Sequence[float] | Array | float | None = None,
                   friction: Array | None = None, friction_width: float = FRICTION_WIDTH,
                   model: str = "", trajectory: str = "",
                   notes: Sequence[str] = ()) -> SizingReport:
    """The sizing figures of k actuators along a motion (see the module).

    Args:
        t: (n,) sample times [s], increasing.
        efforts: (n, k) the rigid-body efforts of the actuated joints (joint side).
        rates: (n, k) their rates.
        names: k names (the efforts file's columns); ``joints`` the joints' names
            (default: ``names``).
        prismatic: k flags (units N and m/s; default: revolute, N m and rad/s).
        effort_ratings, rate_ratings: k joint-side ratings (None, 0 or not finite: none).
        effort_negative: k joint-side bounds of the negative efforts where they differ
            from ``effort_ratings`` (an asymmetric range; None or NaN: symmetric).
        gear: the joint-to-motor ratio, one for all or k (default 1).
        friction: (n, k) the friction term of each actuator (joint side), or None.

    Raises:
        ValueError: Shapes that do not agree, no sample, values that are not finite, a
            zero or non-finite gear.
    """
    t = np.asarray(t, dtype=float)
    f = np.asarray(efforts, dtype=float)
    qd = np.asarray(rates, dtype=float)
    n = len(t)
    if f.ndim != 2 or f.shape[0] != n or qd.shape != f.shape or n == 0:
        raise ValueError(f"t {t.shape}, efforts {f.shape} and rates {qd.shape} do not agree "
                         "(n samples: (n,), (n, k), (n, k), n ≥ 1)")
    k = f.shape[1]
    if len(names) != k:
        raise ValueError(f"{len(names)} names for {k} actuators")
    joints = list(names) if joints is None else list(joints)
    kinds = [False] * k if prismatic is None else [bool(p) for p in prismatic]
    ratios = _column(gear, k, 1.0, "gear")
    if not np.all(np.isfinite(ratios)) or np.any(ratios == 0):
        raise ValueError("a gear ratio is finite and non-zero")
    e_rate = [None] * k if effort_ratings is None else [rating_or_none(x) for x in
                                                        effort_ratings]
    r_rate = [None] * k if rate_ratings is None else [rating_or_none(x) for x in rate_ratings]
    e_neg = [None] * k if effort_negative is None else [rating_or_none(x) for x in
                                                         effort_negative]
    if len(e_neg) != k:
        raise ValueError("one negative effort bound per actuator")
    if len(joints) != k or len(kinds) != k or len(e_rate) != k or len(r_rate) != k:
        raise ValueError("one joint name, kind and rating per actuator")
    fr = None
    if friction is not None:
        fr = np.asarray(friction, dtype=float)
        if fr.shape != f.shape:
            raise ValueError(f"friction {fr.shape} and efforts {f.shape} do not agree")
        total = f + fr
    else:
        total = f
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(total)) and np.all(np.isfinite(qd))):
        raise ValueError("the times, efforts and rates must be finite")
    out = []
    for i in range(k):
        fi, vi, g = total[:, i], qd[:, i], float(ratios[i])
        p = fi * vi
        er, rr, en = e_rate[i], r_rate[i], e_neg[i]
        motor_e = None if er is None else er / abs(g)
        motor_r = None if rr is None else rr * abs(g)
        motor_n = None if en is None else en / abs(g)
        if g < 0 and en is not None and er is not None:  # a reversing drive swaps sides
            motor_e, motor_n = motor_n, motor_e
        if fr is None:
            f_peak, f_energy = 0.0, 0.0
        else:
            f_peak = float(np.abs(fr[:, i]).max())
            f_energy = _integral(t, fr[:, i] * vi)
        out.append(ActuatorFigures(
            str(names[i]), str(joints[i]), kinds[i],
            Rated.of(t, fi, er, en), Rated.of(t, vi, rr),
            float(p.max()), float(p.min()), _mean(t, p),
            _integral(t, np.maximum(p, 0.0)), _integral(t, np.minimum(p, 0.0)),
            g, Rated.of(t, fi / g, motor_e, motor_n), Rated.of(t, vi * g, motor_r),
            fr is not None, f_peak, f_energy))
    return SizingReport(float(t[0]), float(t[-1]), n, tuple(out), float(friction_width),
                        str(model), str(trajectory), tuple(notes))
