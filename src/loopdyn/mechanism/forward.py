"""Forward dynamics of a mechanism and its simulation (Eq. 12.32 in the general form of
Sect. 12.2).

Forward dynamics. At an assembled state (q, v with K v = 0) the tree accelerations v̇
that actuator efforts φ produce satisfy the closures differentiated, K v̇ = −k̇ (k̇ the
drift K̇ v), and the equations of motion projected on the admissible motions, where
the closure forces do no work. With N an orthonormal basis of ker K (every admissible
motion, the idle modes included: they are passive) and a_p the least-norm solution of
K a_p = −k̇, v̇ = N z̈ + a_p and

    (Nᵀ M N) z̈ = Nᵀ (S φ − RNEA(q, v, 0) − c v − M a_p),

M the tree's mass matrix plus the armature, c the viscous damping (Eq. 12.32b with
M⁻¹ taken on ker K). As in the inverse dynamics (:mod:`loopdyn.mechanism.dynamics`),
an idle mode lighter than ``MASSLESS`` times the heaviest diagonal entry of M is held:
it takes no acceleration (N is replaced by a basis of ker K orthogonal to it), so that
the inverse and the forward dynamics are each other's inverse, and Nᵀ M N stays
positive definite.

The simulation built on it (the state integrated in charts, the loops closed again
after every step, the events) is :mod:`loopdyn.mechanism.simulation`.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..errors import (
    LoopdynError,
)
from ..spatial import Array
from .motion import MASSLESS, external_forces
from .kinematics import (
    CLOSE_TOL,
    RANK_TOL,
    Scratch,
    assemble,
    constraint_jacobian,
    coordinate_map,
    drift,
    null_basis,
    shaping,
    solve_positions,
)
from .model import Mechanism

if TYPE_CHECKING:
    pass


# --- forward dynamics at one state ---------------------------------------------------------
@dataclass(frozen=True)
class ForwardSample:
    """The forward dynamics at one state.

    ``vdot`` (nv,) the tree accelerations; ``particular`` the least-norm a_p with
    K a_p = −k̇; ``basis`` (nv, d') the admissible accelerations' orthonormal basis used
    (ker K less the held massless idle modes) and ``zddot`` (d',) the accelerations
    along it (v̇ = basis z̈ + a_p); ``closure_force`` (nv,) the generalized force the
    closures exert on the tree, M v̇ + RNEA(q, v, 0) + c v − S φ (in the row space of
    K); ``held`` the number of massless idle modes held.
    """

    vdot: Array
    particular: Array
    basis: Array
    zddot: Array
    closure_force: Array
    held: int


def mass_matrix(mech: Mechanism, s: Scratch, q: Array) -> Array:
    """M (nv, nv) at q: the tree's joint-space inertia plus the armature (the lower
    triangle copied from the upper one, which is what CRBA fills)."""
    M = np.array(pin.crba(mech.model, s.data, q))
    low, diag = _indices(mech.nv)
    M[low] = M.T[low]
    M[diag] += mech.armature
    return M


@functools.lru_cache(maxsize=16)
def _indices(n: int) -> tuple[tuple[Array, Array], tuple[Array, Array]]:
    """The strict lower triangle's and the diagonal's indices of an n × n matrix."""
    return np.tril_indices(n, -1), np.diag_indices(n)


def _closure_split(K: Array, nv: int) -> tuple[Array, Array, Array, Array]:
    """One SVD of K: (N an orthonormal basis of ker K, and the factors (W_r, σ_r, V_r) of
    its pseudo-inverse K⁺ = V_r σ_r⁻¹ W_rᵀ), with the rank as in
    :func:`loopdyn.mechanism.kinematics.null_basis`."""
    if K.shape[0] == 0:
        return np.eye(nv), np.zeros((0, 0)), np.zeros(0), np.zeros((nv, 0))
    W, sv, Vt = np.linalg.svd(K)
    rank = int(np.sum(sv > RANK_TOL * max(sv[0], 1e-300)))
    return Vt[rank:].T, W[:, :rank], sv[:rank], Vt[:rank].T


def _held_basis(mech: Mechanism, s: Scratch, q: Array, N: Array, M: Array
                ) -> tuple[Array, int]:
    """(basis of ker K less its massless idle modes, how many are held)."""
    Ni = shaping(mech, s, q).idle
    if not Ni.shape[1]:
        return N, 0
    lam, E = np.linalg.eigh(Ni.T @ M @ Ni)
    light = lam <= MASSLESS * max(float(np.diag(M).max()), 1e-300)
    if not light.any():
        return N, 0
    held = Ni @ E[:, light]  # orthonormal: Ni is, E is orthogonal
    comp, _ = null_basis((N.T @ held).T, N.shape[1])
    return N @ comp, int(light.sum())


def forward_sample(mech: Mechanism, s: Scratch, q: Array, v: Array, phi: Array,
                   wrench: tuple[int, Array] | None = None) -> ForwardSample:
    """The tree accelerations that efforts ``phi`` (n_a,) produce at an assembled state
    (q, v with K v = 0): see the module docstring. ``wrench``: a constant external
    wrench (frame, w) (:func:`loopdyn.mechanism.motion.external_forces`).

    Raises:
        LoopdynError: The mass matrix is singular on the admissible motions (a massless
            motion that is not an idle mode).
    """
    model, data = mech.model, s.data
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    loads = 0.0 if wrench is None else external_forces(mech, s, q, wrench)
    K = constraint_jacobian(mech, s, q)
    N, W_r, sv_r, V_r = _closure_split(K, model.nv)
    a_p = -V_r @ ((W_r.T @ drift(mech, s, q, v)) / sv_r) if K.shape[0] else np.zeros(model.nv)
    M = mass_matrix(mech, s, q)
    nle = pin.nonLinearEffects(model, data, q, v)  # RNEA(q, v, 0): Coriolis and gravity
    free = (mech.S @ np.asarray(phi, dtype=float) - nle - mech.damping * v
            - mech.spring_force(q) + loads)
    basis, held = N, 0
    lam, E = np.linalg.eigh(N.T @ M @ N)
    light = MASSLESS * max(float(np.diag(M).max()), 1e-300)
    if lam.size and lam[0] <= light:  # a light motion: held if it is an idle mode
        basis, held = _held_basis(mech, s, q, N, M)
        lam, E = np.linalg.eigh(basis.T @ M @ basis)
        if lam.size and not lam[0] > light * 1e-6:
            raise LoopdynError(f"{mech.source}: the mass matrix is singular on the "
                               "admissible motions (a massless motion that is not an idle "
                               "mode)")
    zddot = E @ ((E.T @ (basis.T @ (free - M @ a_p))) / lam)
    vdot = basis @ zddot + a_p
    return ForwardSample(vdot, a_p, basis, zddot, M @ vdot - free, held)


def project_state(mech: Mechanism, s: Scratch, q: Array, v: Array, *,
                  tol: float = CLOSE_TOL) -> tuple[Array, Array, float]:
    """(q', v', closure residual): q closed by the least-norm Newton steps, v the
    admissible velocity nearest in the kinetic-energy metric (see the module
    docstring). The caller decides whether the residual is small enough."""
    model = mech.model
    q1, err, _ = solve_positions(mech, s, q, None, tol=tol, max_iter=20)
    q1 = pin.normalize(model, q1)
    K = constraint_jacobian(mech, s, q1)
    if not K.shape[0]:
        return q1, np.array(v, dtype=float), err
    N, _ = null_basis(K, model.nv)
    M = mass_matrix(mech, s, q1)
    W = M + MASSLESS * max(float(np.diag(M).max()), 1e-300) * np.eye(model.nv)
    WN = W @ N
    v1 = N @ np.linalg.solve(N.T @ WN, WN.T @ np.asarray(v, dtype=float))
    return q1, v1, err


def start_state(mech: Mechanism, q_near: Array, values: Array, rates: Array | None = None,
                *, task: bool = False) -> tuple[Array, Array]:
    """(q, v) of the mechanism with its actuated joints (``task``: its task frame's masked
    pose, and rates [v; ω] masked the same way) at ``values`` and rates ``rates`` (zero
    by default): the loops closed from ``q_near`` (the branch), v = T u̇ with T those
    coordinates' twist-shaping map (no idle-mode motion).

    Raises:
        ClosureError: The loops do not close with the coordinates there.
        LoopdynError: The coordinates do not determine the motion there.
    """
    joints = mech if task else dataclasses.replace(mech, task=None, task_id=-1)
    s = Scratch.of(joints)
    q, _ = assemble(joints, s, q_near, np.asarray(values, dtype=float))
    if rates is None:
        return q, np.zeros(mech.nv)
    shp = shaping(joints, s, q)
    what = "task" if task else "actuated joints"
    rates = np.asarray(rates, dtype=float)
    if len(shp.UN) <= shp.N.shape[1] and shp.rank_UN < len(shp.UN):
        raise LoopdynError(f"{mech.source}: the {what} do not determine the motion at the "
                           "start pose (a singular configuration)")
    v = shp.T @ rates
    # more coordinates than freedoms (redundant actuation): their rates must be one motion's
    off = float(np.abs(coordinate_map(joints, s, q) @ v - rates).max(initial=0.0))
    if not off <= 1e-6 * max(1.0, float(np.abs(rates).max(initial=0.0))):
        raise LoopdynError(f"{mech.source}: the {what}' rates at the start are not those of "
                           f"one motion of the mechanism (off by {off:.3g})")
    return q, v


