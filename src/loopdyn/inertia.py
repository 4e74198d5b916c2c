"""Physically consistent inertial parameters: a body's ten (Pinocchio's order, m, m c,
the inertia about the frame's origin) are physical when its pseudo-inertia
J = [Σ h; hᵀ m] (Σ = ½ tr(I) 1 - I, h = m c) is positive semi-definite (Wensing, Kim
and Slotine's condition: a mass distribution has them); and the nearest consistent
parameters to an identification's estimate (:func:`consistent_parameters`)."""

from __future__ import annotations

import numpy as np

from .spatial import Array


def physical(dyn: Array, tol: float = 1e-12) -> bool:
    """Whether ten inertial parameters are a body's: mass ≥ 0 and the pseudo-inertia
    [Σ h; hᵀ m] (Σ = ½ tr(I) 1 - I, h = m c) positive semi-definite."""
    m, h, I = dyn[0], dyn[1:4], _inertia_matrix(dyn)
    if m < -tol:
        return False
    Sigma = 0.5 * np.trace(I) * np.eye(3) - I
    J = np.block([[Sigma, h[:, None]], [h[None, :], np.array([[m]])]])
    scale = max(float(np.abs(J).max()), 1e-300)
    return bool(np.linalg.eigvalsh(J).min() >= -tol * scale)


def _inertia_matrix(dyn: Array) -> Array:
    xx, xy, yy, xz, yz, zz = dyn[4:10]
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


def _pseudo_inertia_basis() -> Array:
    """A (10, 4, 4): the pseudo-inertia J = [Σ h; hᵀ m] (Σ = ½ tr(I) 1 - I) of ten
    inertial parameters is Σ_k π_k A_k."""
    A = np.zeros((10, 4, 4))
    for k in range(10):
        e = np.zeros(10)
        e[k] = 1.0
        m, h, I = e[0], e[1:4], _inertia_matrix(e)
        Sigma = 0.5 * np.trace(I) * np.eye(3) - I
        A[k] = np.block([[Sigma, h[:, None]], [h[None, :], np.array([[m]])]])
    return A


def consistent_parameters(C: Array, beta: Array, information: Array, prior: Array,
                          n_bodies: int) -> tuple[Array, float]:
    """(the full parameters, mismatch): every body physically consistent (its
    pseudo-inertia positive semi-definite) and the friction not negative; the base
    parameters the estimate β where a physical model has them, else those of least
    weighted residual, (Cπ - β)ᵀ H (Cπ - β) with H = ``information`` (the inverse of
    the estimate's covariance: the same as the fit's weighted residual); and otherwise
    the nearest the model's own (each parameter relative to its size). A semidefinite
    program (cvxpy, Clarabel). The mismatch is √((Cπ - β)ᵀ H (Cπ - β)), in standard
    deviations (inf where the solver fails: then the least-norm move, which need not be
    physical)."""
    import warnings

    import cvxpy as cp

    p = len(prior)
    scale = np.abs(prior) + 1e-3 * max(float(np.abs(prior).max()), 1e-300)
    A = _pseudo_inertia_basis()
    x = cp.Variable(p)  # (π - prior) / scale
    pi = prior + cp.multiply(scale, x)
    cones = []
    for b in range(n_bodies):
        J = sum(pi[10 * b + k] * A[k] for k in range(10))
        cones.append(0.5 * (J + J.T) >> 0)
    if p > 10 * n_bodies:  # viscous and Coulomb friction dissipate
        cones.append(pi[10 * n_bodies:] >= 0)
    w, V = np.linalg.eigh(0.5 * (information + information.T))
    L = V * np.sqrt(np.maximum(w, 0.0))  # H = L Lᵀ
    out = None
    for exact in (True, False):
        if exact:
            problem = cp.Problem(cp.Minimize(cp.sum_squares(x)), [C @ pi == beta] + cones)
        else:
            problem = cp.Problem(cp.Minimize(cp.sum_squares(L.T @ (C @ pi - beta))
                                             + 1e-6 * cp.sum_squares(x)), cones)
        try:
            with warnings.catch_warnings():  # "may be inaccurate": the mismatch says
                warnings.simplefilter("ignore")
                problem.solve(solver=cp.CLARABEL)
        except cp.error.SolverError:
            continue
        if problem.status in ("optimal", "optimal_inaccurate") and x.value is not None:
            out = prior + scale * x.value
            break
    if out is None:  # the solver failed: the least-norm move, not necessarily physical
        out = prior + C.T @ np.linalg.solve(C @ C.T, beta - C @ prior)
        return out, float("inf")
    for b in range(n_bodies):  # the solver's last digits: onto the semidefinite cone
        out[10 * b:10 * b + 10] = _psd_body(out[10 * b:10 * b + 10], A)
    out[10 * n_bodies:] = np.maximum(out[10 * n_bodies:], 0.0)
    d = C @ out - beta
    return out, float(np.sqrt(max(d @ information @ d, 0.0)))


def _psd_body(dyn: Array, A: Array) -> Array:
    """Ten parameters whose pseudo-inertia has its negative eigenvalues (rounding)
    raised to zero."""
    J = np.einsum("k,kij->ij", dyn, A)
    w, V = np.linalg.eigh(0.5 * (J + J.T))
    if w.min() >= 0:
        return dyn
    J = (V * np.maximum(w, 0.0)) @ V.T
    return np.linalg.lstsq(A.reshape(10, 16).T, J.reshape(16), rcond=None)[0]
