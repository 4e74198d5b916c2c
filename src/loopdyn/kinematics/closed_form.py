"""Closed-form inverse kinematics of the shipped leg architectures, batched over samples.

A leg model is recognised from its Pinocchio joints (kinds, axes, placements), so an
exported or hand-written assembly with the same structure gets the closed form too:

- ``UPS``: R(x) R(y) P(z) R(x) R(y) R(z), all joints at one point but the prismatic
  offset: universal at the base, slide, spherical at the platform.
- ``RUS``: R(z) crank, then at (h, 0, 0) with a fixed rotation a universal R(x) R(y),
  a rod of length l along z, and a spherical R(x) R(y) R(z).
- ``SRU``: spherical R(x) R(y) R(z), thigh l1 along z, knee R(x), shank l2 along z,
  universal R(x) R(y).

Each solver maps poses of the last joint's frame (n samples) to the six joint values;
where a formula has two branches, the branch of ``q_home`` is kept (branches only meet
at singular configurations). The formulas are written once, compiled, in
:mod:`loopdyn.dynamics.kernels` (``closed_form_ups`` and its two siblings); this module
recognises the legs and holds their parameters. A recognised leg is checked at build
time: the closed form must give back ``q_home`` at home to 1e-9, else the leg falls back
to Newton's method (:meth:`loopdyn.model.leg.LegModel.solve_ik`, the reference the tests
hold the closed forms to).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..model.leg import LegModel
from ..spatial import Array

_AXES = {"x": np.array([1.0, 0, 0]), "y": np.array([0, 1.0, 0]), "z": np.array([0, 0, 1.0])}
_PATTERNS = {
    "UPS": ("RRPRRR", "xyzxyz"),
    "RUS": ("RRRRRR", "zxyxyz"),
    "SRU": ("RRRRRR", "xyzxxy"),
}


@dataclass(frozen=True)
class ClosedFormLeg:
    """Closed-form inverse kinematics of one recognised leg."""

    architecture: str
    base: pin.SE3  # placement of joint 1 in the world
    params: dict
    branch: float  # sign of the branch taken at home
    q_home: Array
    joint6_from_tip: pin.SE3

    def kernel_args(self) -> tuple:
        """The leg's own arguments of :func:`loopdyn.dynamics.compiled.closed_form_leg`
        (architecture, parameters, crank-to-universal rotation, branch, q_home, base
        rotation and position)."""
        prm = self.params
        params = np.array([prm["h"], prm["l"]] if self.architecture == "RUS" else
                          [prm["l1"], prm["l2"]] if self.architecture == "SRU" else [0.0, 0.0])
        Ru = np.array(prm["Ru"], dtype=float) if "Ru" in prm else np.eye(3)
        return (self.architecture, params, Ru, float(self.branch),
                np.array(self.q_home, dtype=float), np.array(self.base.rotation),
                np.array(self.base.translation))

    def solve(self, R6: Array, p6: Array) -> tuple[Array, Array]:
        """Joint values (n, 6) for last-joint frame poses (n, 3, 3), (n, 3), and a mask
        of the samples the leg can reach (the compiled formulas)."""
        from ..dynamics import compiled

        R6 = np.ascontiguousarray(R6, dtype=float)
        p6 = np.ascontiguousarray(p6, dtype=float)
        n = len(p6)
        q, ok = np.empty((n, 6)), np.ones(n, dtype=np.bool_)
        compiled.closed_form_leg(*self.kernel_args(), np.eye(3), np.zeros(3), R6, p6, q, ok,
                                 0, n, n=n)
        return q, ok

    def solve_one(self, R6: Array, p6: Array) -> tuple[Array, bool]:
        q, ok = self.solve(R6[None], p6[None])
        return q[0], bool(ok[0])


def _is(M: pin.SE3, translation: Array | None = None, tol: float = 1e-12) -> bool:
    t = np.zeros(3) if translation is None else translation
    return bool(np.abs(M.rotation - np.eye(3)).max() < tol and np.abs(M.translation - t).max()
                < tol)


def _axis_name(joint) -> str | None:
    """x, y or z: the axis of a one-axis joint along one (an aligned joint, RX … PZ, by
    its kind; an unaligned one by its axis), else None."""
    short = joint.shortname()
    if short[-1] in "XYZ" and short[:-1] in ("JointModelR", "JointModelP"):
        return short[-1].lower()
    axis = getattr(joint.extract(), "axis", None)
    if axis is None:
        return None
    a = np.asarray(axis, dtype=float)
    return next((n for n, v in _AXES.items() if np.abs(a - v).max() < 1e-12), None)


def recognise(leg: LegModel) -> ClosedFormLeg | None:
    """The closed form for this leg, if its structure is one of the shipped ones."""
    return recognise_chain(leg.model, leg.prismatic,
                           np.array(leg.description.q_home, dtype=float), leg.tip_in_joint6)


def recognise_chain(model: pin.Model, prismatic, q_home: Array, tip_in_joint6: pin.SE3
                    ) -> ClosedFormLeg | None:
    """The closed form of a chain of six one-axis joints from the world (``model``: those
    joints alone, ``prismatic`` (6,) which slide, ``q_home`` a configuration on the
    branch to keep, ``tip_in_joint6`` the leg's end in the last joint's frame), if its
    structure is one of the shipped ones; None otherwise."""
    kinds = "".join("P" if p else "R" for p in prismatic)
    axes = []
    for j in range(1, 7):
        name = _axis_name(model.joints[j])
        if name is None:
            return None
        axes.append(name)
    M = [model.jointPlacements[j] for j in range(1, 7)]
    arch = next((k for k, (kd, ax) in _PATTERNS.items()
                 if kd == kinds and ax == "".join(axes)), None)
    if arch is None:
        return None
    params: dict = {}
    if arch == "UPS":
        if not all(_is(M[k]) for k in range(1, 6)):
            return None
    elif arch == "RUS":
        h = float(M[1].translation[0])
        rod = float(M[3].translation[2])
        if not (np.abs(M[1].translation[1:]).max() < 1e-12 and h > 0 and rod > 0
                and _is(M[2]) and _is(M[3], np.array([0, 0, rod])) and _is(M[4])
                and _is(M[5])):
            return None
        params = {"h": h, "l": rod, "Ru": np.array(M[1].rotation)}
    else:
        l1, l2 = float(M[3].translation[2]), float(M[4].translation[2])
        if not (_is(M[1]) and _is(M[2]) and _is(M[3], np.array([0, 0, l1]))
                and _is(M[4], np.array([0, 0, l2])) and _is(M[5]) and l1 > 0 and l2 > 0):
            return None
        params = {"l1": l1, "l2": l2}
    q_home = np.array(q_home, dtype=float)
    data = model.createData()
    pin.framesForwardKinematics(model, data, q_home)
    X6 = data.oMi[6]
    for branch in (1.0, -1.0):
        cf = ClosedFormLeg(arch, pin.SE3(M[0]), params, branch, q_home,
                           tip_in_joint6.inverse())
        q, ok = cf.solve_one(np.array(X6.rotation), np.array(X6.translation))
        if ok and np.abs(q - q_home).max() < 1e-9:
            return cf
    return None
