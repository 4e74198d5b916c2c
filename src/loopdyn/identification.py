"""Identification of a mechanism's inertial parameters and its actuated joints'
friction from measured motion and efforts (``loopdyn identify``).

The closed-loop regressor. Along the measured motion (the actuated joints' values,
rates and accelerations; the loops closed by the reference's closure solve, the idle
modes held at rest) the tree's generalized forces are linear in the bodies'
inertial parameters, τ = Y(q, v, v̇) π (Pinocchio's ``computeJointTorqueRegressor``:
per joint body [m, m c, I about the joint's origin], joint axes), and the actuated
joints' viscous and Coulomb friction add c v + f sign(v) at their velocity slots.
Projected by Tᵀ (Eq. 12.31 in the form of Sect. 12.2) the closure forces vanish:

    Tᵀ S φ = Tᵀ (Y π + F ψ) + Tᵀ τ_known,

τ_known the model's armature, the other joints' damping and the springs. With one
actuator per freedom B = Tᵀ S is square and the equations are the efforts' own,
φ = B⁻¹ Tᵀ (Y π + F ψ + τ_known); with redundant actuation only the projection is
measured (the internal forces are not a function of the parameters).

Base parameters. The stacked regressor (whitened by the efforts' noise, per actuator)
has columns no motion can tell apart. A QR factorization with column pivoting of the
column-scaled regressor picks r independent columns B; each base parameter is
β_i = π_Bi + Σ_j K_ij π_Dj, K = R₁₁⁻¹ R₁₂ (named by its terms). β is estimated by
least squares weighted by the noise (estimated from a first, unweighted fit), with the
covariance σ² (WᵀW)⁻¹; the full parameters written back are the model's own moved the
least that matches β.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from .errors import InputError, LoopdynError
from .inertia import consistent_parameters
from .spatial import Array

PARAMS = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")  # Pinocchio's
# |R_ii| below this × |R_00| (columns scaled to unit norm): not identifiable, at random
# states (the structure: exact dependencies are at rounding, 1e-15)
RANK_TOL_STRUCTURAL = 1e-10
TERM_TOL = 1e-9  # coefficients of a base parameter's other terms below this are left out


@dataclass(frozen=True)
class Measurements:
    """Measured motion and efforts of a mechanism: times ``t`` (n,), actuated joints'
    values ``q``, rates ``qd``, accelerations ``qdd`` and efforts ``phi`` (n, n_a, the
    actuator side); ``source`` the file; ``derived`` which of rates and accelerations
    came from a spline fit."""

    t: Array
    q: Array
    qd: Array
    qdd: Array
    phi: Array
    source: str | None = None
    derived: tuple[str, ...] = ()


@dataclass(frozen=True)
class Identification:
    """What identification found.

    ``names``, ``prior``, ``parameters``: every parameter (the joints' bodies' inertial
    ten, then the actuated joints' viscous and Coulomb friction), its value in the model
    and the identified one (the model's moved the least that matches the base
    parameters). ``base_names``, ``base``, ``base_prior``, ``std``: the identifiable
    combinations, their estimates, their values in the model and the estimates'
    standard deviations. ``rms``, ``rms_prior``: per actuator the RMS of the efforts'
    residual with the identified and with the model's parameters (for redundant
    actuation, per independent coordinate of the projection); ``sigma`` the noise per
    actuator the weights used; ``condition`` the condition number of the weighted,
    column-scaled base regressor; ``samples`` used."""

    names: list[str]
    prior: Array
    parameters: Array
    base: Array
    base_prior: Array
    std: Array
    rms: Array
    rms_prior: Array
    sigma: Array
    condition: float
    samples: int
    columns: list[str] = field(default_factory=list)  # the rows' names (actuators)
    combination: Array | None = None  # C (r, p): base = C @ parameters
    base_columns: tuple[int, ...] = ()  # the parameter each base parameter leads with
    # √((C parameters - base)ᵀ cov⁻¹ (…)): how far the physically consistent full
    # parameters are from the estimate, in standard deviations (0 when physical bodies
    # match it exactly)
    mismatch: float = 0.0

    @property
    def base_names(self) -> list[str]:
        """Each base parameter as its combination of the parameters, by name."""
        return _combinations(self.names, self.combination, self.base_columns)

    def base_of(self, parameters: Array) -> Array:
        """The base parameters of a full parameter vector."""
        return self.combination @ np.asarray(parameters, dtype=float)

    def report(self) -> dict:
        """The report as JSON-ready values."""
        return {
            "samples": self.samples,
            "condition_number": self.condition,
            "residual_rms": dict(zip(self.columns, map(float, self.rms))),
            "residual_rms_model": dict(zip(self.columns, map(float, self.rms_prior))),
            "consistent_mismatch_std": self.mismatch,
            "noise": dict(zip(self.columns, map(float, self.sigma))),
            "base_parameters": [
                {"combination": n, "value": float(v), "std": float(s), "model": float(p)}
                for n, v, s, p in zip(self.base_names, self.base, self.std,
                                      self.base_prior)],
            "parameters": {n: {"identified": float(v), "model": float(p)}
                           for n, v, p in zip(self.names, self.parameters, self.prior)},
        }


def body_names(mech) -> list[str]:
    """Per Pinocchio joint (1 …) the name of the body it carries (the first body frame
    on it: a URDF link, an MJCF body), else the joint's own name."""
    model = mech.model
    first: dict[int, str] = {}
    for f in model.frames:
        if f.type == pin.FrameType.BODY and f.parentJoint not in first:
            first[f.parentJoint] = f.name
    return [first.get(j, model.names[j]) for j in range(1, model.njoints)]


def parameter_names(mech) -> list[str]:
    names = [f"{b}.{p}" for b in body_names(mech) for p in PARAMS]
    return names + [f"{a}.{k}" for a in mech.actuated for k in ("viscous", "coulomb")]


def prior_parameters(mech) -> Array:
    """The model's own parameters, in :func:`parameter_names`' order."""
    model = mech.model
    pi = [model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)]
    fr = np.zeros(model.nv) if mech.friction is None else mech.friction
    fric = np.column_stack([mech.damping[mech.act_v], fr[mech.act_v]]).reshape(-1)
    return np.concatenate(pi + [fric])


def joint_mechanism(mech):
    """``mech`` driven by its actuated joints (its task, if any, dropped)."""
    import dataclasses

    return mech if mech.task is None else dataclasses.replace(mech, task=None, task_id=-1)


def regressor(mech, q_start: Array, data: Measurements, wrench=None, *, limits=None
              ) -> tuple[Array, Array, Array]:
    """(R, y, B): per sample the projected regressor rows R (n, k, p), the measured side
    y = Pᵀ S φ - Pᵀ τ_known (n, k) and B = Pᵀ S (n, k, n_a), along the measured motion
    followed from ``q_start``; P is T, or with redundant coordinates an orthonormal
    basis of T's range (k its rank). ``limits`` (:func:`loopdyn.mechanism.model.
    position_limits`): a tree joint past them is refused.

    Raises:
        WorkspaceError, BranchLostError, SingularConfigurationError, JointLimitError:
            naming the sample.
    """
    from .mechanism.dynamics import trajectory_sample
    from .mechanism.kinematics import Scratch

    mech = joint_mechanism(mech)
    model = mech.model
    s = Scratch.of(mech)
    coords, sub = coordinate_joints(mech, s, q_start)
    t = data.t
    n = len(t)
    rows = []
    q_prev, v_prev, vd_prev, t_prev = np.asarray(q_start, dtype=float), None, None, None
    for i in range(n):
        res = trajectory_sample(coords, s, t, data.q[:, sub], data.qd[:, sub],
                                data.qdd[:, sub], i, q_prev,
                                np.zeros(model.nv) if v_prev is None else v_prev,
                                np.zeros(model.nv) if vd_prev is None else vd_prev,
                                t_prev, None, data.source, wrench, "held", None, None)
        q, v, vd = res.q, res.v, res.vdot
        if limits is not None:
            from .defaults import LIMIT_SLACK
            from .errors import JointLimitError

            past = limits.first_past(q, LIMIT_SLACK)
            if past is not None:
                raise JointLimitError(float(t[i]), limits.message(q, past), index=i,
                                      source=data.source)
        if coords is not mech:  # the rates and accelerations of every measured joint
            v, vd = _least_squares_motion(mech, s, q, data.qd[i], data.qdd[i])
        rows.append(sample_rows(mech, s, q, v, vd, data.phi[i], wrench,
                                None if coords is mech else len(sub)))
        q_prev, v_prev, vd_prev, t_prev = q, v, vd, t[i]
    return tuple(np.array(x) for x in zip(*rows))


def _least_squares_motion(mech, s, q: Array, qd: Array, qdd: Array) -> tuple[Array, Array]:
    """The admissible v and v̇ nearest redundant coordinates' rates and accelerations
    (least squares over all of them)."""
    from .mechanism.kinematics import closure_accelerations, shaping

    shp = shaping(mech, s, q)
    v = shp.T @ qd
    return v, closure_accelerations(mech, s, q, v, qdd, shp)


def sample_rows(mech, s, q: Array, v: Array, vd: Array, phi: Array | None, wrench=None,
                rank: int | None = None) -> tuple[Array, Array, Array]:
    """One sample's (Pᵀ [Y F], Pᵀ S φ - Pᵀ τ_known, Pᵀ S) at the state (q, v, v̇), the
    idle modes held (``phi`` None: zero efforts); ``rank``: redundant coordinates'."""
    from .mechanism.kinematics import shaping
    from .mechanism.motion import external_forces

    model = mech.model
    n_a = len(mech.actuated)
    T = shaping(mech, s, q).T
    P = T if rank is None else np.linalg.svd(T, full_matrices=False)[0][:, :rank]
    Y = pin.computeJointTorqueRegressor(model, s.data, q, v, vd)
    F = np.zeros((model.nv, 2 * n_a))
    F[mech.act_v, 2 * np.arange(n_a)] = v[mech.act_v]
    F[mech.act_v, 2 * np.arange(n_a) + 1] = np.sign(v[mech.act_v])
    damp = mech.damping.copy()
    damp[mech.act_v] = 0.0  # the actuated joints' viscous friction is identified
    known = mech.armature * vd + damp * v + mech.spring_force(q)
    if wrench is not None:
        known = known - external_forces(mech, s, q, wrench)
    B = P.T @ mech.S
    y = (B @ phi if phi is not None else np.zeros(P.shape[1])) - P.T @ known
    return P.T @ np.hstack([Y, F]), y, B


def structural_base(mech, q_start: Array, samples: int = 40, seed: int = 0
                    ) -> tuple[list[int], Array]:
    """(base columns, K): the parameters' identifiable combinations whatever the
    motion, from the regressor at random states (configurations a little away from
    ``q_start`` along the free motions, random rates and accelerations): QR with
    column pivoting, columns scaled to unit norm, rank at ``RANK_TOL_STRUCTURAL``."""
    from .mechanism.kinematics import (Scratch, closure_accelerations, coordinates,
                                       shaping, solve_positions)

    mech = joint_mechanism(mech)
    s = Scratch.of(mech)
    coords, sub = coordinate_joints(mech, s, q_start)
    rank = None if coords is mech else len(sub)
    rng = np.random.default_rng(seed)
    u0 = coordinates(coords, s, q_start)
    rows = []
    for _ in range(4 * samples):
        if len(rows) == samples:
            break
        q, err, _ = solve_positions(coords, s, q_start,
                                    u0 + 0.05 * rng.uniform(-1, 1, len(u0)))
        if not err < 1e-10:
            continue
        shp = shaping(coords, s, q)
        if shp.rank_UN < len(sub):
            continue
        v = shp.T @ rng.normal(size=len(sub))
        vd = closure_accelerations(coords, s, q, v, rng.normal(size=len(sub)), shp)
        rows.append(sample_rows(mech, s, q, v, vd, None, None, rank)[0])
    if len(rows) < samples // 2:
        raise LoopdynError("the mechanism does not move far enough from its start to tell "
                           "its parameters apart")
    W = np.concatenate(rows)
    return _base_columns(W, None, RANK_TOL_STRUCTURAL)[:2]


def coordinate_joints(mech, s, q_start: Array):
    """(the mechanism whose coordinates locate the motion, their indices among the
    actuated joints): all of them, or, where the actuated joints are redundant
    coordinates (two arms holding a box: twelve joints for six freedoms), as many
    independent ones as the motion has freedoms (pivoted QR of U N at the start), so
    that the measured joints need not close the loops exactly."""
    import dataclasses

    from .mechanism.dynamics import coordinate_rank
    from .mechanism.kinematics import shaping

    rank = coordinate_rank(mech, s, q_start)
    everyone = np.arange(len(mech.act_v))
    if rank is None:
        return mech, everyone
    from scipy.linalg import qr

    UN = shaping(mech, s, np.asarray(q_start, dtype=float)).UN
    _, _, P = qr(UN.T, pivoting=True)
    sub = np.sort(P[:rank])
    return dataclasses.replace(mech, act_v=mech.act_v[sub], act_j=mech.act_j[sub]), sub


def identify(mech, q_start: Array, data: Measurements, *, wrench=None,
             noise: Array | None = None) -> Identification:
    """The base parameters and the identified model (see the module's docstring).
    ``noise``: the efforts' noise per actuator (standard deviation) if known, else
    estimated from an unweighted fit.

    Raises:
        InputError: Data that excite no parameter, fewer samples than parameters.
        WorkspaceError, BranchLostError, SingularConfigurationError: as the inverse
            dynamics, naming the sample.
    """
    mech = joint_mechanism(mech)
    base = structural_base(mech, q_start)
    R, y, Bs = regressor(mech, q_start, data, wrench)
    return fit(mech, R, y, Bs, base, noise=noise, source=data.source,
               scale=float(np.abs(data.phi).max(initial=0.0)))


def fit(mech, R: Array, y: Array, Bs: Array, base: tuple[list[int], Array], *,
        noise: Array | None = None, source: object = None, scale: float = 1.0,
        full: bool = True) -> Identification:
    """The weighted least-squares fit of the base parameters (``base``:
    :func:`structural_base`'s) to :func:`regressor`'s rows (``scale``: the efforts'
    size, a floor for the noise). ``full=False``: the full parameters are the model's
    moved the least (Euclidean) to the estimate, not necessarily physical (no
    semidefinite program: for many fits of one regressor)."""
    n, n_u, p = R.shape
    square = Bs.shape[1] == Bs.shape[2]
    names = parameter_names(mech)
    prior = prior_parameters(mech)

    n_a = Bs.shape[2]
    sigma = np.ones(n_a) if noise is None else np.asarray(noise, dtype=float)
    W, z = whitened(R, y, Bs, sigma)
    cols, K = base
    rank = len(cols)
    if n * n_u <= rank:
        raise InputError(source, None, f"{n} samples give {n * n_u} equations for "
                         f"{rank} identifiable parameters: measure more")
    if noise is None:  # the noise per actuator from an unweighted fit, then weighted
        beta = _least_squares(W[:, cols], z)[0]
        resid = (z - W[:, cols] @ beta).reshape(n, n_u)
        if square:
            sigma = np.sqrt(np.sum(resid**2, axis=0) / max(n - rank / n_u, 1.0))
        else:
            sigma = np.full(n_a, np.sqrt(np.sum(resid**2) / max(n * n_u - rank, 1)))
        sigma = np.maximum(sigma, 1e-12 * max(scale, 1e-300))
        W, z = whitened(R, y, Bs, sigma)
    WB = W[:, cols]
    beta, cov1, sv = _least_squares(WB, z)
    resid = z - WB @ beta
    scale2 = float(resid @ resid) / max(n * n_u - rank, 1) if noise is None else 1.0
    cov = scale2 * cov1
    std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    C = np.zeros((rank, p))  # β = C π
    C[np.arange(rank), cols] = 1.0
    others = [j for j in range(p) if j not in set(cols)]
    C[:, others] = K
    base_prior = C @ prior
    if full:
        parameters, mismatch = consistent_parameters(C, beta, WB.T @ WB / scale2, prior,
                                                     mech.model.njoints - 1)
    else:
        parameters, mismatch = prior + C.T @ np.linalg.solve(C @ C.T, beta - base_prior), 0.0
    rms, rms_prior = _residuals(R, y, Bs, parameters, prior, square)
    return Identification(names, prior, parameters, beta, base_prior, std, rms, rms_prior, sigma,
                          float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf"), n,
                          list(mech.actuated) if square else
                          [f"projection {k + 1}" for k in range(n_u)],
                          combination=C, mismatch=mismatch,
                          base_columns=tuple(int(c) for c in cols))


def _least_squares(W: Array, z: Array) -> tuple[Array, Array, Array]:
    """(x, (WᵀW)⁻¹, the singular values of W's columns scaled to unit norm) of
    min ‖W x - z‖ by the SVD of W with its columns scaled to unit norm
    (the columns' sizes differ by many orders: kg against kg m²), so that neither the
    estimate nor its covariance loses the digits the normal equations would."""
    norms = np.linalg.norm(W, axis=0)
    norms = np.where(norms > 0, norms, 1.0)
    U, sv, Vt = np.linalg.svd(W / norms, full_matrices=False)
    x = (Vt.T @ ((U.T @ z) / sv)) / norms
    cov = (Vt.T / sv**2) @ Vt / np.outer(norms, norms)
    return x, cov, sv


def whitened(R: Array, y: Array, Bs: Array, sigma: Array) -> tuple[Array, Array]:
    """:func:`regressor`'s rows and measured side stacked and weighted by the efforts'
    noise ``sigma`` per actuator: with one actuator per freedom the efforts' own
    equations (B⁻¹ R, B⁻¹ y) over their noise, else the projection's whitened by
    (B Σ Bᵀ)^(-1/2)."""
    n, n_u, p = R.shape
    if Bs.shape[1] == Bs.shape[2]:  # all samples at once
        Binv = np.linalg.inv(Bs) / sigma[None, :, None]
        W = np.einsum("nij,njp->nip", Binv, R)
        z = np.einsum("nij,nj->ni", Binv, y)
    else:
        L = np.linalg.cholesky(np.einsum("nia,a,nja->nij", Bs, sigma**2, Bs))
        W = np.linalg.solve(L, R)
        z = np.linalg.solve(L, y[..., None])[..., 0]
    return W.reshape(n * n_u, p), z.reshape(-1)


def condition_number(WB: Array) -> float:
    """The condition number of the weighted base regressor with its columns scaled to
    unit norm (the excitation's quality: 1 is ideal)."""
    norms = np.linalg.norm(WB, axis=0)
    if not np.all(norms > 0):
        return float("inf")
    sv = np.linalg.svd(WB / norms, compute_uv=False)
    return float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf")


def _base_columns(W: Array, source, tol: float) -> tuple[list[int], Array, int]:
    """(the base columns, K (r, p - r) over the other columns in increasing order,
    r) by QR with column pivoting of W with its columns scaled to unit norm."""
    from scipy.linalg import qr

    norms = np.linalg.norm(W, axis=0)
    # columns that only rounding fills (a rod's spin inertia seen through its own
    # closure) are no parameter's effect
    live = np.flatnonzero(norms > tol * max(float(norms.max(initial=0.0)), 1e-300))
    if not len(live):
        raise InputError(source, None, "the motion excites no parameter")
    Ws = W[:, live] / norms[live]
    _, Rq, P = qr(Ws, mode="economic", pivoting=True)
    d = np.abs(np.diag(Rq))
    r = int(np.sum(d > tol * d[0]))
    cols_l = P[:r]
    Ks = np.linalg.solve(Rq[:r, :r], Rq[:r, r:])  # in scaled variables, pivoted order
    cols = [int(live[c]) for c in cols_l]
    p = W.shape[1]
    others = [j for j in range(p) if j not in set(cols)]
    K = np.zeros((r, len(others)))
    pos = {j: k for k, j in enumerate(others)}
    for k, c in enumerate(P[r:]):
        j = int(live[c])
        K[:, pos[j]] = Ks[:, k] * norms[j] / norms[np.array(cols)]
    order = np.argsort(cols)  # base parameters in the parameters' order
    return [cols[k] for k in order], K[order], r


def _combinations(names: list[str], C: Array, cols) -> list[str]:
    """Each row of C (β = C π) by name, its base column (coefficient 1) first."""
    out = []
    for row, first in zip(C, cols):
        terms = [names[first]]
        for j in np.flatnonzero(np.abs(row) > TERM_TOL):
            if j != first:
                a = row[j]
                terms.append(f"{'+' if a > 0 else '-'} {abs(a):.6g} {names[j]}")
        out.append(" ".join(terms))
    return out


def _residuals(R, y, Bs, parameters, prior, square) -> tuple[Array, Array]:
    """RMS of the efforts' residuals per actuator (per coordinate of the projection
    with redundant actuation), with the identified and the model's parameters."""
    out = []
    for pi in (parameters, prior):
        r = y - R @ pi
        if square:
            r = np.linalg.solve(Bs, r[..., None])[..., 0]
        out.append(np.sqrt(np.mean(r**2, axis=0)))
    return out[0], out[1]


def check_samples(data: Measurements) -> None:
    """Finite numbers of the right shapes.

    Raises:
        InputError: naming the sample."""
    n = len(data.t)
    for name, a in (("q", data.q), ("qd", data.qd), ("qdd", data.qdd), ("phi", data.phi)):
        if a.shape[0] != n:
            raise InputError(data.source, name, f"{a.shape[0]} samples for {n} times")
        bad = ~np.isfinite(a).all(axis=1)
        if bad.any():
            raise InputError(data.source, name, f"sample {int(np.flatnonzero(bad)[0]) + 1}"
                             ": not finite")


__all__ = ["Identification", "Measurements", "fit", "identify", "parameter_names",
           "prior_parameters", "regressor", "structural_base"]
