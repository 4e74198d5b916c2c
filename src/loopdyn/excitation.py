"""Exciting trajectories for identification (``loopdyn excite``): the actuated joints
move by finite Fourier series about their home values, with coefficients chosen to
minimise the condition number of the weighted base regressor of
:mod:`loopdyn.identification` (the measure its report gives), within the tree joints'
ranges, the actuators' effort and rate ratings and the closures' reach.

Each joint j moves as u_j(t) = u_j,home + Σ_k (a_jk sin(k ω t) + b_jk (1 - cos(k ω t))),
ω = 2π / duration: the motion starts and ends at home, and the last harmonic's
coefficients are those that make it start and end at rest with zero acceleration, so
that it can be run from standstill and repeated. The search is scipy's Powell method on
the log of the condition number plus penalties for leaving the ranges and ratings (a
configuration the loops cannot reach costs most), from small random coefficients.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError, LoopdynError
from .spatial import Array


@dataclass(frozen=True)
class Excitation:
    """An exciting trajectory: ``t`` (n,), the actuated joints' ``u``, ``ud``, ``udd``
    (n, n_a); the base regressor's condition number along it (``condition``) and along
    the starting guess (``condition_start``); the evaluations the search took."""

    t: Array
    u: Array
    ud: Array
    udd: Array
    condition: float
    condition_start: float
    evaluations: int


def fourier(coefficients: Array, u0: Array, t: Array, duration: float, harmonics: int
            ) -> tuple[Array, Array, Array]:
    """(u, u̇, ü) at times t of the series above; ``coefficients`` holds, per joint, the
    free a and b (harmonics - 1 each: the last ones follow from rest at the ends)."""
    k = len(u0)
    c = np.asarray(coefficients, dtype=float).reshape(k, 2, harmonics - 1)
    w = 2 * np.pi / duration * np.arange(1, harmonics + 1)
    a = np.concatenate([c[:, 0], np.zeros((k, 1))], axis=1)
    b = np.concatenate([c[:, 1], np.zeros((k, 1))], axis=1)
    a[:, -1] = -(a[:, :-1] @ w[:-1]) / w[-1]  # u̇(0) = Σ a_k ω_k = 0
    b[:, -1] = -(b[:, :-1] @ w[:-1] ** 2) / w[-1] ** 2  # ü(0) = Σ b_k ω_k² = 0
    s, co = np.sin(np.outer(t, w)), np.cos(np.outer(t, w))
    u = u0 + s @ a.T + (1 - co) @ b.T
    ud = (co * w) @ a.T + (s * w) @ b.T
    udd = -(s * w**2) @ a.T + (co * w**2) @ b.T
    return u, ud, udd


def excite(mech, q_home: Array, *, duration: float = 10.0, harmonics: int = 5,
           samples: int = 60, evaluations: int = 300, seed: int = 0,
           rate: float = 100.0, start_amplitude: float = 0.02) -> Excitation:
    """The exciting trajectory of ``mech``'s actuated joints (see the module's
    docstring), sampled at ``rate`` [Hz]; the condition number is evaluated on
    ``samples`` evenly spaced samples during the search, and on the output at the end.

    Raises:
        InputError: Fewer than two harmonics, a duration or rate not positive.
        LoopdynError: No start near home that the loops reach and the ranges allow.
    """
    from .identification import (Measurements, condition_number, joint_mechanism,
                                  prior_parameters, regressor, structural_base, whitened)
    from .limits import mechanism_ratings
    from .mechanism.kinematics import Scratch, coordinates
    from .mechanism.model import position_limits

    if harmonics < 2 or not duration > 0 or not rate > 0:
        raise InputError(None, "excite", "needs two harmonics or more, a positive duration "
                         "and rate")
    from scipy.optimize import minimize

    mech = joint_mechanism(mech)
    s = Scratch.of(mech)
    u0 = coordinates(mech, s, q_home)
    base = structural_base(mech, q_home)
    effort, velocity = mechanism_ratings(mech)
    rated_e = np.isfinite(effort) & (effort > 0)
    rated_v = np.isfinite(velocity) & (velocity > 0)
    limits = position_limits(mech.model)
    t_search = np.linspace(0.0, duration, samples)
    count = [0]

    def cost(x: Array, t: Array = t_search) -> float:
        count[0] += 1
        u, ud, udd = fourier(x, u0, t, duration, harmonics)
        penalty = 0.0
        if rated_v.any():
            over = np.abs(ud[:, rated_v]) / velocity[rated_v] - 1
            penalty += float(np.sum(np.maximum(over, 0.0) ** 2))
        try:
            data = Measurements(t, u, ud, udd, np.zeros_like(u))
            R, y, Bs = regressor(mech, q_home, data, None, limits=limits)
        except LoopdynError:
            return 1e6 + 10.0 * float(np.abs(x).sum())  # unreachable: back toward home
        if rated_e.any():
            phi = np.linalg.solve(Bs, (R @ prior - y)[..., None])[..., 0] \
                if Bs.shape[1] == Bs.shape[2] else None
            if phi is not None:
                over = np.abs(phi * mech.gear)[:, rated_e] / effort[rated_e] - 1
                penalty += float(np.sum(np.maximum(over, 0.0) ** 2))
        try:
            W, _ = whitened(R, y, Bs, np.ones(Bs.shape[2]))
            kappa = condition_number(W[:, base[0]])
        except np.linalg.LinAlgError:
            return 1e5
        return float(np.log10(min(kappa, 1e30))) + 100.0 * penalty

    prior = prior_parameters(mech)
    rng = np.random.default_rng(seed)
    n = len(u0) * 2 * (harmonics - 1)
    x0 = None
    for _ in range(20):  # a start the loops reach
        guess = start_amplitude * rng.normal(size=n)
        if cost(guess) < 1e5:
            x0 = guess
            break
        start_amplitude /= 2
    if x0 is None:
        raise LoopdynError("no exciting motion near home stays within the loops' reach and "
                           "the joint ranges")
    start = 10 ** cost(x0)
    res = minimize(cost, x0, method="Powell",
                   options={"maxfev": evaluations, "xtol": 1e-4, "ftol": 1e-6})
    best = res.x if res.fun <= cost(x0) else x0
    n_out = int(round(duration * rate)) + 1
    t = np.linspace(0.0, duration, n_out)
    u, ud, udd = fourier(best, u0, t, duration, harmonics)
    final = cost(best, t)
    if final >= 100:
        raise LoopdynError("the exciting motion found leaves the ranges or ratings between "
                           "the search's samples: give more --samples")
    return Excitation(t, u, ud, udd, 10 ** final, start, count[0])
