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
at singular configurations). A recognised leg is checked at build time: the closed form
must give back ``q_home`` at home to 1e-9, else the leg falls back to Newton's method.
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


def _rx(a: Array) -> Array:
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1),
                     np.stack([z, s, c], -1)], -2)


def _ry(a: Array) -> Array:
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1),
                     np.stack([-s, z, c], -1)], -2)


def _rz(a: Array) -> Array:
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1),
                     np.stack([z, z, o], -1)], -2)


def _xyz_angles(W: Array) -> tuple[Array, Array, Array]:
    """(a, b, c) with W = Rx(a) Ry(b) Rz(c), |b| < π/2."""
    b = np.arcsin(np.clip(W[..., 0, 2], -1.0, 1.0))
    a = np.arctan2(-W[..., 1, 2], W[..., 2, 2])
    c = np.arctan2(-W[..., 0, 1], W[..., 0, 0])
    return a, b, c


def _near(angle: Array, ref: float) -> Array:
    """``angle`` shifted by a multiple of 2π to lie within π of ``ref``."""
    return ref + np.angle(np.exp(1j * (angle - ref)))


@dataclass(frozen=True)
class ClosedFormLeg:
    """Closed-form inverse kinematics of one recognised leg."""

    architecture: str
    base: pin.SE3  # placement of joint 1 in the world
    params: dict
    branch: float  # sign of the branch taken at home
    q_home: Array
    joint6_from_tip: pin.SE3

    def solve(self, R6: Array, p6: Array) -> tuple[Array, Array]:
        """Joint values (n, 6) for last-joint frame poses (n, 3, 3), (n, 3), and a mask
        of the samples the leg can reach."""
        R0, A = self.base.rotation, self.base.translation
        d = (p6 - A) @ R0  # R0ᵀ (p − A), row-wise
        W = np.einsum("ji,njk->nik", R0, R6)  # R0ᵀ R6
        return _SOLVERS[self.architecture](self, d, W)

    def solve_one(self, R6: Array, p6: Array) -> tuple[Array, bool]:
        q, ok = self.solve(R6[None], p6[None])
        return q[0], bool(ok[0])


def _ups(leg: ClosedFormLeg, d: Array, W: Array) -> tuple[Array, Array]:
    q3 = np.linalg.norm(d, axis=1)
    u = d / np.where(q3 > 0, q3, 1.0)[:, None]
    q2 = np.arcsin(np.clip(u[:, 0], -1.0, 1.0))
    q1 = np.arctan2(-u[:, 1], u[:, 2])
    Wr = np.einsum("nji,njk->nik", _rx(q1) @ _ry(q2), W)
    q4, q5, q6 = _xyz_angles(Wr)
    return np.column_stack([q1, q2, q3, q4, q5, q6]), q3 > 0


def _rus(leg: ClosedFormLeg, d: Array, W: Array) -> tuple[Array, Array]:
    h, rod, Ru = leg.params["h"], leg.params["l"], leg.params["Ru"]
    rho = np.hypot(d[:, 0], d[:, 1])
    c = (np.einsum("ni,ni->n", d, d) + h * h - rod * rod) / (2 * h)
    ratio = c / np.where(rho > 0, rho, 1.0)
    ok = np.abs(ratio) <= 1.0
    q1 = np.arctan2(d[:, 1], d[:, 0]) + leg.branch * np.arccos(np.clip(ratio, -1.0, 1.0))
    q1 = _near(q1, leg.q_home[0])
    Rc = _rz(q1) @ Ru
    tip = np.column_stack([h * np.cos(q1), h * np.sin(q1), np.zeros_like(q1)])
    w = np.einsum("nji,nj->ni", Rc, d - tip) / rod
    q3 = np.arcsin(np.clip(w[:, 0], -1.0, 1.0))
    q2 = np.arctan2(-w[:, 1], w[:, 2])
    Wr = np.einsum("nji,njk->nik", Rc @ _rx(q2) @ _ry(q3), W)
    q4, q5, q6 = _xyz_angles(Wr)
    return np.column_stack([q1, q2, q3, q4, q5, q6]), ok


def _sru(leg: ClosedFormLeg, d: Array, W: Array) -> tuple[Array, Array]:
    l1, l2 = leg.params["l1"], leg.params["l2"]
    dist2 = np.einsum("ni,ni->n", d, d)
    cos4 = (dist2 - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    ok = np.abs(cos4) <= 1.0
    q4 = np.sign(leg.q_home[3]) * np.arccos(np.clip(cos4, -1.0, 1.0))
    vy, vz = -l2 * np.sin(q4), l1 + l2 * np.cos(q4)
    w = np.einsum("nji,nj->ni", W, d)  # Wᵀ d
    amp = np.hypot(vy, vz)
    ratio = w[:, 1] / amp
    ok &= np.abs(ratio) <= 1.0
    alpha = np.arctan2(vz, vy) + leg.branch * np.arccos(np.clip(ratio, -1.0, 1.0))
    alpha = _near(alpha, leg.q_home[3] + leg.q_home[4])
    zp = -np.sin(alpha) * vy + np.cos(alpha) * vz
    q6 = np.arctan2(-w[:, 0] / zp, w[:, 2] / zp)
    Rs = W @ _ry(-q6) @ _rx(-alpha)
    q1, q2, q3 = _xyz_angles(Rs)
    return np.column_stack([q1, q2, q3, q4, alpha - q4, q6]), ok


_SOLVERS = {"UPS": _ups, "RUS": _rus, "SRU": _sru}


def _is(M: pin.SE3, translation: Array | None = None, tol: float = 1e-12) -> bool:
    t = np.zeros(3) if translation is None else translation
    return bool(np.abs(M.rotation - np.eye(3)).max() < tol and np.abs(M.translation - t).max()
                < tol)


def recognise(leg: LegModel) -> ClosedFormLeg | None:
    """The closed form for this leg, if its structure is one of the shipped ones."""
    model = leg.model
    kinds = "".join("P" if p else "R" for p in leg.prismatic)
    axes = []
    for j in range(1, 7):
        a = np.asarray(model.joints[j].extract().axis, dtype=float)
        name = next((n for n, v in _AXES.items() if np.abs(a - v).max() < 1e-12), None)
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
    q_home = np.array(leg.description.q_home, dtype=float)
    pin.framesForwardKinematics(model, leg.data, q_home)
    X6 = leg.data.oMi[6]
    for branch in (1.0, -1.0):
        cf = ClosedFormLeg(arch, pin.SE3(M[0]), params, branch, q_home,
                           leg.tip_in_joint6.inverse())
        q, ok = cf.solve_one(np.array(X6.rotation), np.array(X6.translation))
        if ok and np.abs(q - q_home).max() < 1e-9:
            return cf
    return None
