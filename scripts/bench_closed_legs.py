"""Benchmark: the Stewart legs' closed forms inside the compiled mechanism engine
(loopdyn.mechanism.closed_legs) against the engine's Newton closure solve from the
prediction, on a shipped robot as a mechanism (``--task platform``) along its shipped
trajectory resampled to ``--samples``: µs a sample, best of ``--repeat``, for the whole
inverse dynamics and for the closure solve alone (``rule=False, efforts=False``), both
ways in the same run.

    python scripts/bench_closed_legs.py [--robot flight-simulator] [--samples 8020]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import loopdyn
from loopdyn.mechanism.fast import inverse_trajectory_fast
from loopdyn.mechanism.trajectory import read_coordinates

REPO = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="flight-simulator")
    ap.add_argument("--samples", type=int, default=8020)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    asm = loopdyn.load(args.robot, task="platform")
    use, s = read_coordinates(REPO / "urdf" / args.robot / "trajectory.csv", asm.mech)
    n = args.samples
    t = np.linspace(s.t[0], s.t[-1], n)
    u, ud, udd = (np.column_stack([np.interp(t, s.t, c) for c in x.T])
                  for x in (s.u, s.ud, s.udd))
    for label, kw in (("inverse dynamics", {}),
                      ("closure solve alone", {"rule": False, "efforts": False})):
        best: dict[bool, float] = {}
        for _ in range(args.repeat):
            for closed in (False, True):
                t0 = time.perf_counter()
                inverse_trajectory_fast(use, t, u, ud, udd, q_start=asm.q_home,
                                        closed_forms=closed, **kw)
                dt = (time.perf_counter() - t0) / n * 1e6
                best[closed] = min(best.get(closed, np.inf), dt)
        print(f"{args.robot}, {n} samples, {label}: from the prediction "
              f"{best[False]:.1f} µs a sample, from the closed forms {best[True]:.1f} "
              f"(ratio {best[False] / best[True]:.2f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
