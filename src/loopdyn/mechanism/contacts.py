"""Bodies held to the world (issue 22: a legged robot standing on its feet).

``--contacts NAME[:point|:weld|:hinge:AXIS],…`` holds each named body, site or frame
to the world at its home placement: a closure like any other, between the frame and a
frame of the world placed where it is at home (``NAME@world``): ``weld`` (the default)
its whole pose, ``point`` its origin, ``hinge`` its origin with its rotation about AXIS
(``x``, ``y``, ``z`` of the world, or a vector ``a:b:c``) left free — a foot rolling on
its edge. Such closures hold a floating base (:mod:`loopdyn.mechanism.base`).

The contact wrenches (:func:`closure_wrenches`): the generalized forces the closures
supply are τ − S φ (Eq. 12.26's balance with the closures' own term), = Kᵀ λ with K the
closures' rows (:func:`loopdyn.mechanism.kinematics.constraint_jacobian`: frame a's
velocity minus frame b's, world axes, at the frames' origins), so λ is the wrench the
closure exerts on frame a's body at its origin, world axes; for a contact, the wrench
the world exerts on the body, its moment about the contact frame's origin.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin

from ..errors import InputError, did_you_mean
from ..spatial import Array
from .model import Closure, Mechanism, MechanismSpec

KINDS = ("weld", "point", "hinge")
_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def parse_contacts(text: str) -> tuple:
    """``--contacts``' value: ((name, kind, axis (world) or None), …).

    Raises:
        InputError: A malformed item, an unknown kind, a hinge without a usable axis.
    """
    out = []
    for item in text.split(","):
        parts = [p.strip() for p in item.split(":")]
        name, kind = parts[0], parts[1] if len(parts) > 1 else "weld"
        if not name:
            raise InputError(None, "--contacts", f"expected NAME[:point|:weld|:hinge:AXIS], "
                             f"got {item!r}")
        if kind not in KINDS:
            raise InputError(None, "--contacts", f"{item!r}: '{kind}' is not one of "
                             f"{', '.join(KINDS)}" + did_you_mean(kind, KINDS))
        axis = None
        if kind == "hinge":
            rest = parts[2:]
            try:
                axis = _AXES[rest[0]] if len(rest) == 1 and rest[0] in _AXES else \
                    tuple(float(x) for x in rest)
            except ValueError:
                axis = ()
            if len(axis) != 3 or not np.all(np.isfinite(axis)) or \
                    np.linalg.norm(axis) < 1e-9:
                raise InputError(None, "--contacts", f"{item!r}: a hinge needs its axis: x, "
                                 "y, z or a:b:c (world axes)")
        elif len(parts) > 2:
            raise InputError(None, "--contacts", f"{item!r}: only a hinge takes an axis")
        out.append((name, kind, axis))
    names = [c[0] for c in out]
    if len(set(names)) != len(names):
        raise InputError(None, "--contacts", "a body is held twice")
    return tuple(out)


def add_contacts(spec: MechanismSpec, mech: Mechanism, q_home: Array) -> MechanismSpec:
    """The spec with its ``contacts`` as closures to frames of the world placed where
    the contact frames are at ``q_home``.

    Raises:
        InputError: An unknown frame (the nearest names given).
    """
    model = spec.model.copy()
    data = mech.model.createData()
    pin.framesForwardKinematics(mech.model, data, np.asarray(q_home, dtype=float))
    frames = [f.name for f in list(model.frames)[1:]]
    closures, names = list(spec.closures), []
    for name, kind, axis in spec.contacts:
        if not model.existFrame(name):
            raise InputError(spec.source or spec.name, "--contacts", f"'{name}' is not a "
                             "body, site or frame of the model" + did_you_mean(name, frames))
        home = pin.SE3(data.oMf[model.getFrameId(name)])
        world = f"{name}@world"
        model.addFrame(pin.Frame(world, 0, home, pin.FrameType.OP_FRAME), False)
        local = None
        if axis is not None:  # the closure's axis is in frame a's (the same in b's) axes
            a = np.asarray(axis, dtype=float)
            local = tuple(float(x) for x in home.rotation.T @ (a / np.linalg.norm(a)))
        closures.append(Closure(kind, name, world, local))
        names.append(name)
    return dataclasses.replace(spec, model=model, closures=closures, contacts=(),
                               contact_names=tuple(names))


def closure_wrenches(mech: Mechanism, s, q: Array, tau: Array, phi: Array) -> Array:
    """(closures, 6): per closure the wrench [f; m] it exerts on frame a's body, at
    frame a's origin, world axes (a point: no moment; a hinge: none about its axis), at
    one sample: λ of Kᵀ λ = τ − S φ, least squares (least-norm where the closures are
    redundant)."""
    from .kinematics import constraint_jacobian

    K = constraint_jacobian(mech, s, q)
    lam = np.linalg.lstsq(K.T, np.asarray(tau, dtype=float) - mech.S @ phi, rcond=None)[0]
    return _wrenches(mech, s, lam)


def _wrenches(mech: Mechanism, s, lam: Array) -> Array:
    """(closures, 6): the closures' multipliers λ (K's rows) as wrenches on frame a's
    body at its origin, world axes (frames placed in ``s`` at the sample)."""
    from .kinematics import _hinge_normals

    out = np.zeros((len(mech.closures), 6))
    row = 0
    for k, c in enumerate(mech.closures):
        out[k, :3] = lam[row:row + 3]
        if c.kind == "weld":
            out[k, 3:] = lam[row + 3:row + 6]
        elif c.kind == "hinge":
            R_a = s.data.oMf[mech.frame_ids[k][0]].rotation
            out[k, 3:] = _hinge_normals(mech, k, R_a).T @ lam[row + 3:row + 5]
        row += c.rows
    return out


AXES = ("fx", "fy", "fz", "mx", "my", "mz")  # a wrench's columns, <name>.fx … .mz


def wrench_columns(names, W: Array, points=()) -> dict:
    """Columns ``<name>.fx`` … ``.mz`` of wrenches W (n, len(names), 6); the names in
    ``points`` (point closures: no moment) get ``.fx`` … ``.fz`` only."""
    return {f"{name}.{axis}": W[:, k, m] for k, name in enumerate(names)
            for m, axis in enumerate(AXES[:3] if name in points else AXES)}


def contact_closures(mech: Mechanism) -> list[int]:
    """The indices of the closures that hold a body to the world (the contacts)."""
    return [k for k, c in enumerate(mech.closures) if c.frame_a in mech.contacts
            and c.frame_b == f"{c.frame_a}@world"]


def closure_names(mech: Mechanism) -> list[str]:
    """A name per closure for its columns: its first frame's (a contact's: the body's),
    with ``#2``, ``#3``… where two closures share it."""
    out, seen = [], {}
    for c in mech.closures:
        seen[c.frame_a] = seen.get(c.frame_a, 0) + 1
        out.append(c.frame_a if seen[c.frame_a] == 1 else f"{c.frame_a}#{seen[c.frame_a]}")
    return out


def contact_wrenches(mech: Mechanism, result, ud: Array, udd: Array, weights=None,
                     wrench=None, every: bool = False) -> Array:
    """(n, contacts, 6): the contacts' wrenches (:func:`closure_wrenches`) along an
    inverse-dynamics result (its q and v), each sample's τ from the reference
    (:func:`loopdyn.mechanism.dynamics.inverse_sample`); ``every``: every closure's
    (n, closures, 6)."""
    from .dynamics import coordinate_rank, inverse_sample
    from .kinematics import Scratch

    s = Scratch.of(mech)
    which = list(range(len(mech.closures))) if every else contact_closures(mech)
    out = np.zeros((len(result.t), len(which), 6))
    rank = coordinate_rank(mech, s, result.q[0]) if len(result.t) else None
    for i in range(len(result.t)):
        res = inverse_sample(mech, s, result.q[i], ud[i], udd[i], weights=weights,
                             idle_rates=result.v[i], wrench=wrench, rank=rank)
        out[i] = closure_wrenches(mech, s, res.q, res.tau, result.phi[i])[which]
    return out


def friction_efforts(mech: Mechanism, result, ud: Array, udd: Array, mu: float,
                     weights: Array | None = None, wrench=None, source=None
                     ) -> tuple[Array, Array]:
    """The least-norm efforts that every contact can give with friction ``mu`` (its
    force inside the friction cone about the world's z, no pull), sample by sample, and
    the contacts' wrenches with them: (φ (n, n_a), (n, contacts, 6)).

    Each sample is a convex QP (scipy's SLSQP): min φᵀ W φ over (φ, λ) subject to the
    balance S φ + Kᵀ λ = τ (τ the motion's generalized forces, from the reference) and
    per contact f_z ≥ 0, |f_x|, |f_y| ≤ (μ/√2) f_z: the pyramid inscribed in the cone
    (so |f_xy| ≤ μ f_z holds; a little stricter than the cone). Started from the
    least-norm efforts and their closure forces.

    Raises:
        TrajectoryError: A sample no such efforts can carry (the time named).
    """
    from scipy.optimize import minimize

    from ..errors import TrajectoryError
    from .dynamics import coordinate_rank, inverse_sample
    from .kinematics import Scratch, constraint_jacobian

    s = Scratch.of(mech)
    n_a = len(mech.actuated)
    w = np.ones(n_a) if weights is None else np.asarray(weights, dtype=float)
    contacts = contact_closures(mech)
    starts = np.cumsum([0] + [c.rows for c in mech.closures])
    rows = [int(starts[k]) for k in contacts]
    c_mu = float(mu) / np.sqrt(2.0)
    n = len(result.t)
    rank = coordinate_rank(mech, s, result.q[0]) if n else None
    phi = np.empty((n, n_a))
    out = np.zeros((n, len(rows), 6))
    for i in range(n):
        res = inverse_sample(mech, s, result.q[i], ud[i], udd[i], weights=weights,
                             idle_rates=result.v[i], wrench=wrench, rank=rank)
        K = constraint_jacobian(mech, s, res.q)
        m = len(K)
        A = np.hstack([mech.S, K.T])
        lam0 = np.linalg.lstsq(K.T, res.tau - mech.S @ result.phi[i], rcond=None)[0]
        G = []
        for r in rows:  # G x >= 0
            for k, sign in ((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0)):
                g = np.zeros(n_a + m)
                g[n_a + r + 2] = c_mu
                g[n_a + r + k] = -sign
                G.append(g)
            g = np.zeros(n_a + m)
            g[n_a + r + 2] = 1.0
            G.append(g)
        G = np.array(G)
        scale = max(1.0, float(np.abs(res.tau).max()))
        # the balance's independent rows (redundant closures make A rank-deficient,
        # which SLSQP's subproblem cannot take)
        Ua, sa, _ = np.linalg.svd(A, full_matrices=False)
        Ar = Ua[:, sa > 1e-10 * sa[0]].T
        A_r, b_r = Ar @ A, Ar @ res.tau
        sol = minimize(lambda x: float(np.sum(w * x[:n_a] ** 2)) / scale**2,
                       np.concatenate([result.phi[i], lam0]),
                       jac=lambda x: np.concatenate([2 * w * x[:n_a], np.zeros(m)]) / scale**2,
                       constraints=[{"type": "eq", "fun": lambda x: (A_r @ x - b_r) / scale,
                                     "jac": lambda x: A_r / scale},
                                    {"type": "ineq", "fun": lambda x: G @ x / scale,
                                     "jac": lambda x: G / scale}],
                       method="SLSQP", options={"ftol": 1e-14, "maxiter": 500})
        x = sol.x
        if not (sol.success and np.abs(A @ x - res.tau).max() <= 1e-8 * scale
                and (G @ x).min(initial=0.0) >= -1e-8 * scale):
            raise TrajectoryError(float(result.t[i]), f"no efforts carry the motion here "
                                  f"with the contacts' friction {mu:g} (a foot would slip or "
                                  "lift)", index=i, source=source)
        phi[i] = x[:n_a]
        out[i] = _wrenches(mech, s, x[n_a:])[contacts]
    return phi, out
