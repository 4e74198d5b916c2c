"""The actuators' ratings against a motion: efforts beyond ``<limit effort>`` and rates
beyond ``<limit velocity>`` of each leg's actuated joint (0 in the URDF: no rating).

The command line warns (one line) or, with ``--strict``, refuses the run.

The drive train of a robot or a mechanism, for :mod:`loopdyn.sizing`: the Coulomb
friction of its joints as a term apart from the rigid-body efforts
(:func:`stewart_friction`, :func:`mechanism_friction`: what the actuators supply to
overcome it, μ·tanh(q̇ / w) on each joint, w = :data:`loopdyn.sizing.FRICTION_WIDTH`),
and the sizing figures with the model's ratings and gear ratios
(:func:`stewart_sizing`, :func:`mechanism_sizing`).

- Stewart platforms: friction on every leg joint, URDF ``<dynamics friction>``. On the
  actuated joint it adds to that leg's effort; on a passive joint its torque τ_J maps to
  the efforts as the leg joints' loads do, Σ_J L_Jᵀ τ_J (L_J = J_J⁻¹ T, Eq. 12.25). The
  gear of each actuated joint is its ROS ``<transmission>`` ``mechanicalReduction`` (1
  without), or the ratio the caller gives. A URDF gives no armature.
- Mechanisms: friction on every velocity of the tree (MJCF ``frictionloss``, URDF
  ``<dynamics friction>``) enters the generalized forces before the projection on the
  admissible motions, τ_f = μ·tanh(v / w), φ_f from Tᵀ S φ_f = Tᵀ τ_f as the efforts
  themselves (the same weights when redundant); the idle modes' own motion is left as
  the rigid-body inverse dynamics has it (friction on them is not applied). Efforts φ
  are on the actuator side (MJCF: joint effort = gear × φ); the sizing figures are on
  the joint side, the motor side the actuator's (φ, gear × q̇).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model.robot import ParallelRobot
from .sizing import rating_or_none
from .spatial import Array


@dataclass(frozen=True)
class LimitExceeded:
    """One actuator past one of its ratings along a motion."""

    actuator: str  # "leg 3 (leg3_slide)", or a mechanism's joint name
    quantity: str  # "effort" or "rate"
    t: float  # the first time it is past the limit [s]
    peak: float  # the largest |value| over the motion (per sign: on the side past)
    limit: float
    unit: str
    side: int = 0  # 0: |value| against the limit; +1 / -1: the positive / negative side

    def __str__(self) -> str:
        if self.side < 0:
            return (f"{self.actuator} {self.quantity} {-self.peak:.4g} {self.unit} is below "
                    f"its limit {-self.limit:.4g} {self.unit}, first at t={self.t:.6g} s")
        return (f"{self.actuator} {self.quantity} {self.peak:.4g} {self.unit} exceeds its "
                f"limit {self.limit:.4g} {self.unit}, first at t={self.t:.6g} s")


def violations(names: list[str], prismatic: list[bool], t: Array, efforts: Array,
               rates: Array, effort_limits: Array, velocity_limits: Array,
               effort_negative: Array | None = None) -> list[LimitExceeded]:
    """Every rating exceeded: ``efforts`` and ``rates`` (n, k) of the k actuators named,
    against their limits (0, or not finite: no rating); ``effort_negative`` (k,) the
    bounds of the negative efforts where they differ (NaN: symmetric); ordered by the
    first time."""
    found = []
    for i, name in enumerate(names):
        units = ("N", "m/s") if prismatic[i] else ("N m", "rad/s")
        negative = None if effort_negative is None else rating_or_none(effort_negative[i])
        for quantity, values, limit, unit in (
                ("effort", efforts[:, i], effort_limits[i], units[0]),
                ("rate", rates[:, i], velocity_limits[i], units[1])):
            if rating_or_none(limit) is None:  # no rating given
                continue
            if quantity == "effort" and negative is not None and negative != limit:
                for side, v, bound in ((1, values, limit), (-1, -values, negative)):
                    over = v > bound
                    if over.any():
                        found.append(LimitExceeded(name, quantity,
                                                   float(t[int(np.argmax(over))]),
                                                   float(v.max()), float(bound), unit, side))
                continue
            over = np.abs(values) > limit
            if over.any():
                first = int(np.argmax(over))
                found.append(LimitExceeded(name, quantity, float(t[first]),
                                           float(np.abs(values).max()), float(limit), unit))
    found.sort(key=lambda v: v.t)
    return found


def limit_violations(robot: ParallelRobot, t: Array, efforts: Array, rates: Array
                     ) -> list[LimitExceeded]:
    """:func:`violations` of a Stewart platform's legs' actuated joints."""
    legs = robot.legs
    return violations([f"leg {i + 1} ({leg.joint_names[leg.k]})" for i, leg in enumerate(legs)],
                      [bool(leg.prismatic[leg.k]) for leg in legs], t, efforts, rates,
                      np.array([leg.effort_limit[leg.k] for leg in legs]),
                      np.array([leg.velocity_limit[leg.k] for leg in legs]))


# --- the drive train: friction, gear, ratings -------------------------------------------
def stewart_has_friction(robot: ParallelRobot) -> tuple[bool, bool]:
    """(friction on some leg's actuated joint, friction on some passive leg joint)."""
    act = any(leg.friction[leg.k] != 0 for leg in robot.legs)
    passive = any(np.any(np.delete(leg.friction, leg.k) != 0) for leg in robot.legs)
    return bool(act), bool(passive)


def stewart_friction(robot: ParallelRobot, qd: Array, theta: Array | None = None, *,
                     width: float | None = None) -> Array | None:
    """The efforts (n, 6) that overcome the legs' Coulomb friction along a motion (None
    when no leg joint has any): the actuated joints' rates ``qd`` (n, 6) and, when a
    passive joint has friction, every leg joint's values ``theta`` (n, 6, 6) (their
    rates are θ̇_J = L_J q̇, Eq. 12.17).

    Raises:
        ValueError: Passive friction and no ``theta``.
    """
    from .sizing import FRICTION_WIDTH, friction_effort

    w = FRICTION_WIDTH if width is None else width
    act, passive = stewart_has_friction(robot)
    if not (act or passive):
        return None
    qd = np.asarray(qd, dtype=float)
    if not passive:
        mu = np.array([leg.friction[leg.k] for leg in robot.legs])
        return friction_effort(mu, qd, w)
    if theta is None or len(theta) != len(qd):
        raise ValueError("friction on passive leg joints needs the leg joint values")
    from .kinematics.jacobians import jacobians

    mu = np.array([leg.friction for leg in robot.legs])  # (6 legs, 6 joints)
    out = np.empty_like(qd)
    for i in range(len(qd)):
        L = jacobians(robot, np.asarray(theta[i], dtype=float)).L  # (6, 6, 6)
        tau = friction_effort(mu, L @ qd[i], w)  # (6 legs, 6 joints)
        out[i] = np.einsum("jab,ja->b", L, tau)
    return out


def stewart_sizing(robot: ParallelRobot, t: Array, efforts: Array, qd: Array,
                   friction: Array | None = None, *, gear: Array | None = None,
                   trajectory: str = ""):
    """:func:`loopdyn.sizing.size_actuators` of a Stewart platform's actuators ``f1`` …
    ``f6``: their URDF ratings, gear ``gear`` (default, and where it is NaN: the legs'
    transmissions)."""
    from .sizing import size_actuators

    legs = robot.legs
    ratio = np.array([leg.reduction[leg.k] for leg in legs])
    if gear is not None:  # NaN: the leg's own
        ratio = np.where(np.isnan(gear), ratio, np.asarray(gear, dtype=float))
    _, passive = stewart_has_friction(robot)
    notes = []
    if friction is not None:
        notes.append("friction: Coulomb friction of the " + ("leg joints (actuated and "
                     "passive)" if passive else "actuated joints") + " as a term apart "
                     "(the efforts file's f<i>.friction); every figure is of the efforts "
                     "file's f<i> + f<i>.friction")
    notes.append("armature: a URDF gives none (no rotor inertia in the efforts)")
    return size_actuators(
        t, efforts, qd, names=[f"f{i + 1}" for i in range(len(legs))],
        joints=[leg.joint_names[leg.k] for leg in legs],
        prismatic=[bool(leg.prismatic[leg.k]) for leg in legs],
        effort_ratings=[leg.effort_limit[leg.k] for leg in legs],
        rate_ratings=[leg.velocity_limit[leg.k] for leg in legs], gear=ratio,
        friction=friction, model=str(robot.description.source or robot.name),
        trajectory=trajectory, notes=notes)


def mechanism_friction(mech, q: Array, v: Array, *, weights: Array | None = None,
                       width: float | None = None) -> Array | None:
    """The actuator efforts (n, n_a), actuator side as the efforts φ, that overcome the
    tree's Coulomb friction ``mech.friction`` along the tree's configurations ``q``
    (n, nq) and velocities ``v`` (n, nv) of an inverse run; None when it has none."""
    from .mechanism.dynamics import actuator_efforts
    from .mechanism.kinematics import Scratch, shaping
    from .sizing import FRICTION_WIDTH, friction_effort

    mu = np.zeros(mech.nv) if mech.friction is None else np.asarray(mech.friction, float)
    if not np.any(mu != 0):
        return None
    w = FRICTION_WIDTH if width is None else width
    s = Scratch.of(mech)
    out = np.empty((len(q), mech.S.shape[1]))
    for i in range(len(q)):
        tau = friction_effort(mu, np.asarray(v[i], dtype=float), w)
        out[i] = actuator_efforts(mech, shaping(mech, s, np.asarray(q[i], float)), tau,
                                  weights)[0]
    return out


def mechanism_negative_ratings(mech) -> Array | None:
    """The actuated joints' bounds of their negative efforts (joint side) where the
    model gives an asymmetric range (MJCF ``forcerange``), NaN elsewhere; None when
    every range is symmetric."""
    neg = getattr(mech, "effort_negative", None)
    if neg is None or not np.any(np.isfinite(neg)):
        return None
    return np.asarray(neg, dtype=float)


def mechanism_ratings(mech) -> tuple[Array, Array]:
    """The actuated joints' ratings (joint side): effort (URDF ``<limit effort>``, MJCF
    ``forcerange`` × gear, ...: ``model.effortLimit``) and rate (``velocityLimit``)."""
    return (np.asarray(mech.model.effortLimit, dtype=float)[mech.act_v],
            np.asarray(mech.model.velocityLimit, dtype=float)[mech.act_v])


def mechanism_sizing(mech, t: Array, phi: Array, qd: Array, friction: Array | None = None,
                     *, prismatic: list[bool] | None = None, trajectory: str = ""):
    """:func:`loopdyn.sizing.size_actuators` of a mechanism's actuators: the joint-side
    efforts gear × (φ + friction term), the joint rates ``qd``; motor side φ and
    gear × q̇."""
    from .sizing import size_actuators

    effort_r, rate_r = mechanism_ratings(mech)
    gear = np.asarray(mech.gear, dtype=float)
    notes = []
    if friction is not None:
        notes.append("friction: Coulomb friction of the tree's joints, entered before "
                     "the projection, as a term apart (the efforts file's "
                     "<name>.friction); every figure is of <name> + <name>.friction")
    arm = np.asarray(mech.armature, dtype=float)
    if np.any(arm != 0):
        notes.append("armature: in the rigid-body efforts (the model's reflected inertia)")
    return size_actuators(
        t, np.asarray(phi) * gear, qd, names=list(mech.actuated), prismatic=prismatic,
        effort_ratings=effort_r, rate_ratings=rate_r,
        effort_negative=mechanism_negative_ratings(mech), gear=gear,
        friction=None if friction is None else np.asarray(friction) * gear,
        model=str(mech.source or mech.name), trajectory=trajectory, notes=notes)


# --- ratings from the command line ---------------------------------------------------------
def actuator_index(name: str, names: list[str], joints: list[str], option: str) -> int:
    """The actuator an option names: by its efforts column (``names``), or by its actuated
    joint's name where that is one actuator's.

    Raises:
        InputError: Neither (the nearest names given).
    """
    from .errors import InputError, did_you_mean

    if name in names:
        return names.index(name)
    if name in joints and joints.count(name) == 1:
        return joints.index(name)
    raise InputError(None, option, f"'{name}' is not an actuator ({', '.join(names)})"
                     + did_you_mean(name, names + joints))


def rating_option(text: str | None, names: list[str], joints: list[str]
                  ) -> list[tuple[int, float, float | None]] | None:
    """``--rating NAME=EFFORT[:VELOCITY],...``: per named actuator (NAME an efforts
    column, or its actuated joint's name) its effort rating [N or N m] and, optionally,
    its rate rating [m/s or rad/s], both joint side (the URDF ``<limit effort velocity>``
    or MJCF ``forcerange`` they replace); as (actuator index, effort, rate or None);
    None without the option.

    Raises:
        InputError: Not NAME=EFFORT[:VELOCITY], a rating not positive and finite, an
            unknown or repeated name.
    """
    if text is None:
        return None
    import math

    from .errors import InputError

    def value(part: str, what: str) -> float:
        try:
            x = float(part)
        except ValueError:
            raise InputError(None, "--rating", f"{part!r}: expected a number ({what})") \
                from None
        if not (math.isfinite(x) and x > 0):
            raise InputError(None, "--rating", f"{part!r}: a rating is positive and finite")
        return x

    out: list[tuple[int, float, float | None]] = []
    for part in text.split(","):
        name, eq, rest = part.partition("=")
        name = name.strip()
        if not eq or not rest.strip():
            raise InputError(None, "--rating", f"{part!r}: expected NAME=EFFORT[:VELOCITY]")
        k = actuator_index(name, names, joints, "--rating")
        if any(k == j for j, _, _ in out):
            raise InputError(None, "--rating", f"'{name}' is rated twice")
        effort, colon, rate = rest.partition(":")
        out.append((k, value(effort.strip(), "the effort"),
                    value(rate.strip(), "the rate") if colon else None))
    return out


def rate_robot(robot: ParallelRobot, ratings) -> None:
    """Set a Stewart platform's actuated joints' ratings from :func:`rating_option`."""
    for k, effort, rate in ratings or ():
        leg = robot.legs[k]
        leg.effort_limit[leg.k] = effort
        if rate is not None:
            leg.velocity_limit[leg.k] = rate


def rated_mechanism(mech, ratings):
    """The mechanism with its actuated joints' ratings from :func:`rating_option` (a copy
    of its model; ``mech`` itself unchanged)."""
    if not ratings:
        return mech
    import dataclasses

    import pinocchio as pin

    model = pin.Model(mech.model)
    effort, rate = model.effortLimit.copy(), model.velocityLimit.copy()
    negative = None if mech.effort_negative is None else np.array(mech.effort_negative)
    for k, e, r in ratings:
        effort[mech.act_v[k]] = e
        if negative is not None:
            negative[k] = np.nan  # a rating given is the same both ways
        if r is not None:
            rate[mech.act_v[k]] = r
    model.effortLimit, model.velocityLimit = effort, rate
    return dataclasses.replace(mech, model=model, effort_negative=negative)
