"""Benchmark: inverse dynamics along 10,000-sample trajectories of the shipped robots.

One run, one table: µs per sample for
  (a) the textbook path (Eqs. 12.27-12.31, M and N formed), sample by sample;
  (b) the recursive path one sample at a time (``InverseStream``: leg joints followed
      from the previous sample, one Newton step on the combined legs model, RNEA);
  (c) the recursive path batched (loopdyn's default; as the command line runs it, without
      the optional exact condition numbers);
  (d) Pinocchio's closed-loop tree solved for efforts and constraint forces by Lagrange
      multipliers, per sample (the leg joint values are given to it untimed);
  (e) toolbox-parallel-robots' QP inverse dynamics on the same tree, if it imports.
(a), (b), (d), (e) are timed on a subset of the samples (--subset) and reported per
sample. Then: cost of (c) against the number of samples, its peak memory for 100k
samples, and `loopdyn inverse` end to end on a 100,000-sample CSV.

    python scripts/bench_inverse.py [--subset 300]
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import io
import os
import platform
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from tree_model import KKTInverse, build_tree  # noqa: E402 (the tests' cross-checks)

import loopdyn
from loopdyn.dynamics.batched import inverse_chunks
from loopdyn.dynamics.combined import InverseStream
from loopdyn.io.csvfiles import write_trajectory
from loopdyn.samples import sample_trajectory

SHIPPED = ("flight-simulator", "seed-sru", "servo-rus")


@contextlib.contextmanager
def quiet_fds():
    """Silence C-level stdout (the QP solver prints from C++)."""
    sys.stdout.flush()
    saved = os.dup(1)
    with open(os.devnull, "w") as null:
        os.dup2(null.fileno(), 1)
        try:
            with contextlib.redirect_stdout(io.StringIO()):
                yield
        finally:
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)


def per_sample(fn, n: int) -> float:
    t0 = time.perf_counter()
    fn()
    return (time.perf_counter() - t0) / n * 1e6


def toolbox_inverse():
    """toolbox-parallel-robots' closedLoopInverseDynamicsCasadi, loaded from its file
    (its package import needs pinocchio.casadi, absent from the pin wheel)."""
    spec = importlib.util.find_spec("toolbox_parallel_robots")
    if spec is None or not spec.submodule_search_locations:
        return None
    path = Path(list(spec.submodule_search_locations)[0]) / "inverse_dynamics.py"
    try:
        mod_spec = importlib.util.spec_from_file_location("tpr_inverse_dynamics", path)
        mod = importlib.util.module_from_spec(mod_spec)
        mod_spec.loader.exec_module(mod)
    except Exception as err:  # noqa: BLE001 - optional peer, report why it is absent
        print(f"(e) unavailable: {err}")
        return None
    if not hasattr(pin.RigidConstraintModel, "size"):  # Pinocchio 4 renamed it
        pin.RigidConstraintModel.size = lambda self: self.residualSize()
    return mod.closedLoopInverseDynamicsCasadi


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--subset", type=int, default=300)
    args = ap.parse_args()
    m = args.subset
    tpr = toolbox_inverse()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}, Pinocchio {pin.__version__}, NumPy {np.__version__}")
    rows = []
    for name in SHIPPED:
        robot = loopdyn.load(name)
        traj = sample_trajectory(name, robot.home, duration=9.999, rate=1000.0)
        n = len(traj)
        sub = sample_trajectory(name, robot.home, times=traj.t[:m])
        inverse_chunks(robot, sub, condition=False)  # warm-up: kernels loaded or compiled
        c = min(per_sample(lambda: inverse_chunks(robot, traj, condition=False), n)
                for _ in range(3))
        ref = loopdyn.inverse_trajectory(robot, traj)
        a = per_sample(lambda: loopdyn.inverse_trajectory(robot, sub, method="textbook",
                                                          max_condition=None), m)

        poses_b = [loopdyn.Pose.from_xyz_rpy(sub.xyz[i], sub.rpy[i]) for i in range(m)]

        def one_at_a_time() -> None:
            stream = InverseStream(robot)
            for i in range(m):
                stream.step(poses_b[i], sub.omega[i], sub.v[i], sub.domega[i], sub.a[i])

        one_at_a_time()  # warm-up
        b = min(per_sample(one_at_a_time, m) for _ in range(3))
        tree = build_tree(robot)
        kkt = KKTInverse(tree, robot)
        poses = [loopdyn.Pose.from_xyz_rpy(sub.xyz[i], sub.rpy[i]) for i in range(m)]
        d_err = []

        def lagrange() -> None:
            for i in range(m):
                u = kkt.efforts(poses[i], sub.omega[i], sub.v[i], sub.domega[i], sub.a[i],
                                ref.theta[i])
                d_err.append(np.abs(u - ref.efforts[i]).max())

        d = per_sample(lagrange, m)
        e, e_err = float("nan"), float("nan")
        if tpr is not None:
            k = min(m, 30)
            motions = [kkt.motion(poses[i], sub.omega[i], sub.v[i], sub.domega[i], sub.a[i],
                                  ref.theta[i])[:3] for i in range(k)]
            S = kkt.actuation
            got = []

            def toolbox() -> None:
                for q, v, acc in motions:
                    u, _ = tpr(tree.model, tree.constraints, q, v, acc, S, np.zeros(6),
                               tol=1e-10)
                    got.append(u)

            try:
                with quiet_fds():
                    e = per_sample(toolbox, k)
                e_err = float(np.abs(np.array(got) - ref.efforts[:k]).max())
            except Exception as err:  # noqa: BLE001 - optional peer
                print(f"(e) failed on {name}: {type(err).__name__}: {err}")
        scale = np.abs(ref.efforts).max()
        rows.append((name, a, b, c, d, e, max(d_err) / scale, e_err / scale))
    print()
    print("µs per sample, 10,000-sample trajectories ((a), (b), (d) on the first "
          f"{m} samples, (e) on the first 30); |d-c|, |e-c|: largest difference of the "
          "efforts, relative")
    print(f"{'robot':18s} {'(a) textbook':>13s} {'(b) rec. 1-by-1':>16s} {'(c) batched':>12s} "
          f"{'(d) Lagrange':>13s} {'(e) toolbox QP':>15s} {'a/c':>6s} {'d/c':>6s} "
          f"{'|d-c|':>8s} {'|e-c|':>8s}")
    for name, a, b, c, d, e, err, e_err in rows:
        print(f"{name:18s} {a:13.1f} {b:16.1f} {c:12.1f} {d:13.1f} {e:15.1f} {a / c:6.1f} "
              f"{d / c:6.1f} {err:8.1e} {e_err:8.1e}")
    # scaling and memory
    robot = loopdyn.load("flight-simulator")
    print("\nbatched cost against the number of samples (flight-simulator):")
    for n in (1_000, 10_000, 100_000):
        traj = sample_trajectory("flight-simulator", robot.home, duration=(n - 1) / 1000,
                                 rate=1000.0)
        us = per_sample(lambda: inverse_chunks(robot, traj, condition=False), n)
        print(f"  {n:>7,d} samples: {us:6.1f} µs/sample, {us * n / 1e6:6.2f} s")
    tracemalloc.start()
    loopdyn.inverse_trajectory(robot, traj)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    print(f"  peak memory allocated for 100,000 samples: {peak / 2**20:.0f} MiB "
          "(trajectory, results and chunk buffers)")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "t.csv"
        write_trajectory(path, traj)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "loopdyn", "inverse", "flight-simulator",
                        str(path), "-o", str(Path(tmp) / "e.csv"), "--quiet"], check=True)
        wall = time.perf_counter() - t0
    print(f"  `loopdyn inverse` end to end, 100,000 samples: {wall:.2f} s, "
          f"{wall / 1e5 * 1e6:.1f} µs/sample")


if __name__ == "__main__":
    main()
