"""Benchmark: a Stewart assembly whose six-joint URDF legs match none of the closed
forms (six UR5 arms of example-robot-data as legs, tests/test_real_urdf.py), along a
smooth 2 s motion: the batched path (its legs' joints from the compiled mechanism
engine's closure solve) at 1,000, 10,000 and 100,000 samples, warm, as ``loopdyn
inverse`` runs it (no κ but where a bound nears the limit) and with κ at every sample
(``--report-condition``), against the
textbook path (a Newton solve of each leg per sample, Eqs. 12.27-12.31) on the first
``--subset`` samples; µs per sample and the ratio, in one run.

    python scripts/bench_general_legs.py [--sizes 1000,10000,100000] [--subset 200]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

import test_real_urdf as tr  # noqa: E402

import loopdyn  # noqa: E402
from loopdyn.dynamics import compiled  # noqa: E402
from loopdyn.io.csvfiles import Trajectory  # noqa: E402
from loopdyn.io.derivatives import with_derivatives  # noqa: E402
from loopdyn.spatial import rpy_from_rotation  # noqa: E402


def motion(robot, n: int) -> Trajectory:
    t = np.linspace(0.0, 2.0, n)
    s = (1 - np.cos(np.pi * t)) / 2
    xyz = robot.home.p + np.outer(s, [0.02, -0.01, 0.015])
    rpy = rpy_from_rotation(robot.home.R) + np.outer(s, [0.03, 0.02, 0.05])
    return with_derivatives(Trajectory(t, xyz, rpy, source="motion", first_line=2))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1000,10000,100000")
    ap.add_argument("--subset", type=int, default=200)
    args = ap.parse_args(argv)
    urdf = tr._ur5_urdf()
    robot = loopdyn.load(tr._write_assembly(Path(tempfile.mkdtemp()), urdf.read_text(),
                                            tr.Arm(urdf)))
    small = motion(robot, args.subset)
    loopdyn.inverse_trajectory(robot, small)  # warm-up: the mechanism made, kernels loaded
    t0 = time.perf_counter()
    loopdyn.inverse_trajectory(robot, small, method="textbook")
    textbook = (time.perf_counter() - t0) / args.subset * 1e6
    print(f"textbook, {args.subset} samples: {textbook:.0f} µs a sample")
    for n in (int(x) for x in args.sizes.split(",")):
        traj = motion(robot, n)
        # warm this size's build: a run longer than compiled.AOT_SAMPLES takes numba's JIT
        # (its import and cache load are then not in the timing), a shorter one the
        # kernels built at install
        warm = min(n, 500) if n <= compiled.AOT_SAMPLES else compiled.AOT_SAMPLES + 1
        loopdyn.inverse_trajectory(robot, motion(robot, warm))
        t0 = time.perf_counter()  # as `loopdyn inverse` runs (no --report-condition)
        loopdyn.inverse_trajectory(robot, traj, condition=False)
        batched = (time.perf_counter() - t0) / n * 1e6
        t0 = time.perf_counter()  # and with κ at every sample
        loopdyn.inverse_trajectory(robot, traj)
        with_kappa = (time.perf_counter() - t0) / n * 1e6
        print(f"batched, {n} samples: {batched:.1f} µs a sample "
              f"(textbook / batched {textbook / batched:.1f}); with κ at every sample "
              f"{with_kappa:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
