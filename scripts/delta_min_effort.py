"""A minimum-effort motion of the shipped Delta (urdf/delta/delta.xml) between two
tool-point positions in a given time, by scipy.optimize.minimize (BFGS), with the
analytic gradients of loopdyn.derivatives and without them (scipy's finite
differences of loopdyn.inverse): both reach the same motion; the analytic gradients
need far fewer evaluations of the efforts.

The path: p(τ) = p0 + (p1 - p0) s(τ) + Σ_k c_k τ^(k+1) (1 - τ)², τ = t / duration,
s(τ) = 10τ³ - 15τ⁴ + 6τ⁵: at rest at both ends for any coefficients c (K × 3). The
cost: the mean over the samples of Σ_a (φ_a / φ_ref)², φ_ref the efforts' largest
magnitude along the straight motion (c = 0).

    python scripts/delta_min_effort.py [--harmonics K] [--samples N]

prints, for each method, the cost reached, the evaluations of the efforts (scipy's
nfev: each analytic-gradient evaluation is one loopdyn.derivatives call) and the time.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.polynomial import Polynomial
from scipy.optimize import minimize

import loopdyn
from loopdyn import mechanism

DELTA = Path(__file__).resolve().parents[1] / "urdf" / "delta" / "delta.xml"
START, END = np.array([-0.08, 0.0, -0.60]), np.array([0.08, 0.05, -0.52])  # [m]
DURATION = 0.4  # [s]


@dataclass
class Problem:
    asm: object
    t: np.ndarray
    basis: list[tuple[np.ndarray, np.ndarray, np.ndarray]]  # per k: b, b', b'' at t
    s: tuple[np.ndarray, np.ndarray, np.ndarray]
    scale: float = 1.0

    @property
    def n_params(self) -> int:
        return 3 * len(self.basis)

    def trajectory(self, c: np.ndarray) -> mechanism.MechanismTrajectory:
        c = c.reshape(len(self.basis), 3)
        s0, s1, s2 = self.s
        u = START + np.outer(s0, END - START)
        ud = np.outer(s1, END - START)
        udd = np.outer(s2, END - START)
        for (b0, b1, b2), ck in zip(self.basis, c):
            u, ud, udd = u + np.outer(b0, ck), ud + np.outer(b1, ck), udd + np.outer(b2, ck)
        return mechanism.MechanismTrajectory(self.asm.mech, self.t, u, ud, udd, "delta path")

    def cost(self, c: np.ndarray) -> float:
        """The cost from loopdyn.inverse (the compiled engine)."""
        phi = loopdyn.inverse(self.asm, self.trajectory(c)).phi / self.scale
        return float(np.mean(np.sum(phi**2, axis=1)))

    def cost_and_gradient(self, c: np.ndarray) -> tuple[float, np.ndarray]:
        """The cost and its gradient from loopdyn.derivatives: ∂φᵢ/∂c = ∂φᵢ/∂u b(tᵢ) +
        ∂φᵢ/∂u̇ b'(tᵢ) + ∂φᵢ/∂ü b''(tᵢ) for each coefficient."""
        d = loopdyn.derivatives(self.asm, self.trajectory(c))
        phi = d.phi / self.scale
        n = len(self.t)
        grad = np.zeros((len(self.basis), 3))
        for k, (b0, b1, b2) in enumerate(self.basis):
            # (n, n_a, 3): the efforts' change per unit of coefficient k's x, y, z
            J = (d.du * b0[:, None, None] + d.dud * b1[:, None, None]
                 + d.dudd * b2[:, None, None]) / self.scale
            grad[k] = 2.0 * np.einsum("na,naj->j", phi, J) / n
        return float(np.mean(np.sum(phi**2, axis=1))), grad.reshape(-1)


def problem(harmonics: int = 2, samples: int = 41) -> Problem:
    asm = loopdyn.load(DELTA, task="tcp:xyz")
    t = np.linspace(0.0, DURATION, samples)
    tau = t / DURATION
    ds = [1.0, 1.0 / DURATION, 1.0 / DURATION**2]  # d/dt = d/dτ / duration

    def values(p: Polynomial) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return tuple(p.deriv(m)(tau) * ds[m] if m else p(tau) for m in range(3))

    smooth = Polynomial([0, 0, 0, 10, -15, 6])
    basis = [values(Polynomial([0] * (k + 1) + [1]) * Polynomial([1, -1]) ** 2)
             for k in range(1, harmonics + 1)]
    prob = Problem(asm, t, basis, values(smooth))
    straight = loopdyn.inverse(asm, prob.trajectory(np.zeros(prob.n_params))).phi
    prob.scale = float(np.abs(straight).max())
    return prob


def optimise(prob: Problem, gradient: bool, tol: float = 1e-6):
    """BFGS from the straight motion: with the analytic gradient, or scipy's finite
    differences of the cost."""
    x0 = np.zeros(prob.n_params)
    if gradient:
        return minimize(prob.cost_and_gradient, x0, jac=True, method="BFGS",
                        options={"gtol": tol})
    return minimize(prob.cost, x0, method="BFGS", options={"gtol": tol})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--harmonics", type=int, default=2)
    ap.add_argument("--samples", type=int, default=41)
    args = ap.parse_args()
    prob = problem(args.harmonics, args.samples)
    straight = prob.cost(np.zeros(prob.n_params))
    print(f"Delta, {args.samples} samples over {DURATION} s, {prob.n_params} coefficients; "
          f"cost of the straight motion {straight:.6f}")
    for gradient in (True, False):
        t0 = time.perf_counter()
        res = optimise(prob, gradient)
        wall = time.perf_counter() - t0
        what = "analytic gradients (loopdyn.derivatives)" if gradient else \
            "finite differences (scipy, of loopdyn.inverse)"
        print(f"  {what:48s} cost {res.fun:.6f}  evaluations {res.nfev:4d}  "
              f"{wall:6.2f} s  ({res.message})")


if __name__ == "__main__":
    main()
