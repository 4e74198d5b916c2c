"""The tree's motion at one state of a mechanism: the closure-consistent accelerations
with the idle modes' own dynamics, and the generalized forces that carry them (the
pieces of Eq. 12.31 in the general form of Sect. 12.2 that the inverse dynamics and the
idle modes' integration share)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..spatial import Array
from .kinematics import Scratch, Shaping, closure_accelerations
from .model import Mechanism

MASSLESS = 1e-6  # an idle mode lighter than this, relative to the tree's heaviest, is held


def idle_inertia(mech: Mechanism, s: Scratch, q: Array, Ni: Array,
                 massless: float) -> tuple[Array, Array, Array]:
    """(M, λ, E) at q: the mass matrix with the armature, and the idle modes' inertia
    NᵢᵀMNᵢ = E diag(λ) Eᵀ restricted to its directions heavier than ``massless`` × the
    heaviest diagonal entry of M (the others are massless: no acceleration)."""
    M = pin.crba(mech.model, s.data, q)
    M = np.triu(M) + np.triu(M, 1).T + np.diag(mech.armature)
    lam, E = np.linalg.eigh(Ni.T @ M @ Ni)
    keep = lam > massless * max(float(np.diag(M).max()), 1e-300)
    return M, lam[keep], E[:, keep]


def motion(mech: Mechanism, s: Scratch, q: Array, v: Array, uddot: Array, shp: Shaping,
           closure_inv: Array | None = None, wrench: tuple[int, Array] | None = None,
           idle: str = "passive") -> tuple[Array, Array]:
    """(v̇, τ) at the state (q, v) (v admissible) with the coordinates' accelerations ü:
    the closure-consistent v̇, the idle modes accelerated by their own dynamics
    (``idle="passive"``; "held": not at all), and the tree's generalized forces τ that
    carry it (RNEA, armature, damping, springs, less an external ``wrench``)."""
    vdot = closure_accelerations(mech, s, q, v, uddot, shp, closure_inv)
    model = mech.model
    tau = (pin.rnea(model, s.data, q, v, vdot) + mech.armature * vdot + mech.damping * v
           + mech.spring_force(q))
    if wrench is not None:
        tau = tau - external_forces(mech, s, q, wrench)
    Ni = shp.idle
    if Ni.shape[1] and idle == "passive":  # the idle modes' own dynamics: no force on them
        # (directions lighter than MASSLESS × the heaviest entry of M take no acceleration)
        M, lam, E = idle_inertia(mech, s, q, Ni, MASSLESS)
        zeta_dot = -E @ ((E.T @ (Ni.T @ tau)) / lam)
        vdot = vdot + Ni @ zeta_dot
        tau = tau + M @ (Ni @ zeta_dot)
    return vdot, tau


def external_forces(mech: Mechanism, s: Scratch, q: Array, wrench: tuple[int, Array]
                    ) -> Array:
    """The generalized forces (nv,) of a constant external wrench ``(frame, w)``: w =
    [fx fy fz mx my mz] (world axes, N and N m) on the body that carries Pinocchio frame
    ``frame``, at that body's mass centre (for a Stewart platform's task frame, the
    platform's mass centre): Jᵀ w, J the body's Jacobian at its joint's origin in world
    axes and the moment moved there."""
    model, data = mech.model, s.data
    frame, w = wrench
    j = model.frames[int(frame)].parentJoint
    pin.computeJointJacobians(model, data, q)
    J = pin.getJointJacobian(model, data, j, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    M = data.oMi[j]
    w = np.asarray(w, dtype=float)
    centre = M.act(model.inertias[j].lever)
    moment = w[3:] + np.cross(centre - M.translation, w[:3])
    return J.T @ np.concatenate([w[:3], moment])


