"""Benchmark: `loopdyn retime` on each shipped robot's sample path (as a platform-pose
task) and on the Delta of the tests (5 N m, 10 rad/s motors; the first half of its
benchmark path, which turns back at the middle): the duration given and retimed, the
share of samples within 1e-2 and 1e-3 of a rating (the engine's inverse dynamics of
the retimed samples), the largest fraction of a rating, and the time the retiming
takes (one run, after a warm-up).

    python scripts/bench_retime.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tests"))
sys.path.insert(0, str(REPO / "scripts"))

import loopdyn  # noqa: E402
import loopdyn.retime as R  # noqa: E402
from loopdyn.mechanism.trajectory import read_coordinates  # noqa: E402


def cases():
    for name in ("flight-simulator", "servo-rus", "seed-sru"):
        asm = loopdyn.load(name, task="platform")
        use, smp = read_coordinates(REPO / "urdf" / name / "trajectory.csv", asm.mech)
        yield name, asm.with_mechanism(use), smp.u, float(smp.t[-1])
    import bench_mechanism as b

    from loopdyn.limits import rated_mechanism
    from loopdyn.model.assembled import Assembled

    mech, t, u, _, _, q0 = b.model_case("delta", 400)
    mech = rated_mechanism(mech, [(k, 5.0, 10.0) for k in range(3)])
    yield "Delta (MJCF)", Assembled(mech, q0, np.zeros(0)), u[:200], float(t[199])


def main() -> int:
    print("| path | given [s] | retimed [s] | within 1e-2 / 1e-3 of a rating | largest "
          "fraction | time [s] |")
    print("| --- | --- | --- | --- | --- | --- |")
    for name, asm, u, given in cases():
        R.retime(asm, u)  # warm-up
        t0 = time.perf_counter()
        r = R.retime(asm, u)
        took = time.perf_counter() - t0
        frac, rates = R._fractions(asm, r, R._ratings(asm.mech, u.shape[1]), None)
        w = np.maximum(frac, rates)
        print(f"| {name} | {given:.3g} | {r.duration:.4g} | {np.mean(w > 1 - 1e-2):.0%} / "
              f"{np.mean(w > 1 - 1e-3):.0%} | {w.max():.7f} | {took:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
