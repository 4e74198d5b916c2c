"""Benchmark: the efforts' analytic derivatives (loopdyn.mechanism.derivatives) per
sample, against one inverse-dynamics sample of the compiled engine and of the
reference, in one run on the same samples (bench_mechanism's models and paths).

    python scripts/bench_derivatives.py [--samples N]

prints per model: µs a sample for the compiled engine (the whole run / N), the
reference's per-sample inverse dynamics, and the derivatives (loopdyn.derivatives'
per-sample part, after the engine's run), the ratios derivatives / compiled and
derivatives / reference, and the largest relative difference of the derivatives from
central differences of the reference inverse dynamics (steps 1e-4 and 5e-5,
Richardson-extrapolated) at the run's middle sample.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tests"))
sys.path.insert(0, str(REPO / "scripts"))

import bench_mechanism as b  # noqa: E402

from loopdyn.mechanism import kinematics as kin  # noqa: E402
from loopdyn.mechanism.derivatives import sample_derivatives  # noqa: E402
from loopdyn.mechanism.dynamics import inverse_sample  # noqa: E402
from loopdyn.mechanism.fast import inverse_trajectory_fast  # noqa: E402

MODELS = ["fourbar", "delta", "rss", "digit_like", "two_arms", "stewart"]


def central_difference_error(mech, q, v, ud, udd) -> float:
    """The largest of ∂φ/∂u's, ∂φ/∂u̇'s and ∂φ/∂ü's differences from central
    differences, relative to each one's largest entry."""
    s = kin.Scratch.of(mech)
    u0 = kin.coordinates(mech, s, q)
    idle = kin.shaping(mech, s, q).idle
    rates = idle @ (idle.T @ v)

    def phi(u, a, b):
        qq, _, _ = kin.solve_positions(mech, s, q, u)
        return inverse_sample(mech, s, qq, a, b, idle_rates=rates).phi

    def central(f, x, h):
        return np.column_stack([(f(x + h * e) - f(x - h * e)) / (2 * h)
                                for e in np.eye(len(x))])

    got = sample_derivatives(mech, s, q, v, ud, udd)[1:]
    worst = 0.0
    for g, f, x in ((got[0], lambda x: phi(x, ud, udd), u0),
                    (got[1], lambda x: phi(u0, x, udd), ud),
                    (got[2], lambda x: phi(u0, ud, x), udd)):
        want = (4 * central(f, x, 5e-5) - central(f, x, 1e-4)) / 3
        worst = max(worst, float(np.abs(g - want).max() / np.abs(want).max()))
    return worst


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=200)
    n = ap.parse_args().samples
    print("| model | nv | compiled [µs] | reference [µs] | derivatives [µs] | "
          "derivatives / compiled | derivatives / reference | vs central differences |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for name in MODELS:
        mech, t, u, ud, udd, q0 = b.model_case(name, n)
        inverse_trajectory_fast(mech, t, u, ud, udd, q_start=q0)  # warm-up (and the JIT)
        t0 = time.perf_counter()
        res = inverse_trajectory_fast(mech, t, u, ud, udd, q_start=q0)
        compiled = (time.perf_counter() - t0) / n
        s = kin.Scratch.of(mech)
        k = min(n, 50)
        t0 = time.perf_counter()
        for i in range(k):
            inverse_sample(mech, s, res.q[i], ud[i], udd[i], idle_rates=res.v[i])
        reference = (time.perf_counter() - t0) / k
        t0 = time.perf_counter()
        for i in range(k):
            sample_derivatives(mech, s, res.q[i], res.v[i], ud[i], udd[i])
        deriv = (time.perf_counter() - t0) / k
        m = n // 2
        err = central_difference_error(mech, res.q[m], res.v[m], ud[m], udd[m])
        print(f"| {name} | {mech.nv} | {compiled * 1e6:.1f} | {reference * 1e6:.0f} | "
              f"{deriv * 1e6:.0f} | {deriv / compiled:.0f}× | {deriv / reference:.1f}× | "
              f"{err:.1e} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
