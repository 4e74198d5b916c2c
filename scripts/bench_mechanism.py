"""Benchmark: the mechanism inverse dynamics, the fast path against the reference and a
per-sample Lagrange-multiplier solve, on every kind of mechanism loopdyn ships or tests.

Models: a four-bar (tests/test_mechanism.py), the Delta and 6-R-S-S Stewart MJCF
(tests/test_mechanism_examples.py), the Gepetto robots of tests/data (five-bar,
digit-like leg, talos-like leg), the two-arm example (urdf/two-arms) and the shipped
flight simulator as a mechanism (``stewart_spec``: a free-flyer platform, six six-joint
legs, six weld closures, 42 velocities). Each is driven along a smooth motion of its
independent coordinates over 4 s (the Stewart along its sample trajectory), sampled
``--samples`` times.

Per model, in µs per sample:

- fast: :func:`loopdyn.mechanism.fast.inverse_trajectory_fast` on all samples (after a
  warm-up call); a run of up to 20,000 samples uses the kernels built ahead of time at
  install (one thread), a longer one numba's JIT (the cores), whose start (numba's
  import and the cache's load) is timed apart, once;
- reference: :func:`loopdyn.mechanism.dynamics.inverse_trajectory` on the first
  ``--subset`` samples;
- Lagrange: per sample, the closure solve from the previous sample's prediction
  (kinematics.solve_positions), v and v̇ from [K; U] by least squares, Pinocchio's RNEA,
  and [S Kᵀ] [φ; λ] = τ by least squares (the textbook multiplier method, Python and
  Pinocchio), on the first ``--subset`` samples;
- ratio: Lagrange over fast;
- stream: :class:`loopdyn.mechanism.MechanismStream`, one ``step`` per sample on the
  calling thread (a control loop's latency): the median and the 99th percentile over
  the first ``--stream`` samples (after the stream's first 10).

Then, for the Stewart, the fast path at 1k, 10k and 100k samples (``--linearity``) of
its sample motion at 25 kHz (the same sampling: the runs differ in length only) with
the µs per sample of each (a run short enough for the build made at install also on
numba's JIT), and the peak memory of the largest run (tracemalloc's peak
of the Python and NumPy allocations, and the process's peak resident set).

    python scripts/bench_mechanism.py [--samples 5000] [--subset 100]
        [--linearity 1000,10000,100000] [--models stewart,delta] [--threads N]
        [--stream 2000]
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pinocchio as pin

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tests"))  # the four-bar, Delta and RSS models of the tests

import loopdyn
from loopdyn.dynamics import compiled
from loopdyn.mechanism import kinematics as kin
from loopdyn.mechanism.dynamics import inverse_trajectory
from loopdyn.mechanism.fast import can_run_fast, inverse_trajectory_fast, kernels
from loopdyn.mechanism.loading import Assembled, load_mechanism
from loopdyn.mechanism.model import Task, build
from loopdyn.mechanism.stewart import stewart_spec
from loopdyn.mechanism.stream import MechanismStream

DURATION = 4.0
RATE = 25_000.0  # [Hz] the Stewart's linearity runs: one sampling, longer runs
MODELS = ["fourbar", "delta", "rss", "5bar_linkage", "digit_like", "talos_like", "two_arms",
          "stewart"]


def _smooth(u0, amp, n: int):
    """u0 + amp (1 - cos 2πt/T)/2 on [0, T] (T = DURATION) and its exact rates."""
    t = np.linspace(0.0, DURATION, n)
    w = 2 * np.pi / DURATION
    s, sd, sdd = (1 - np.cos(w * t)) / 2, w * np.sin(w * t) / 2, w * w * np.cos(w * t) / 2
    return t, u0 + np.outer(s, amp), np.outer(sd, amp), np.outer(sdd, amp)


def model_case(name: str, n: int, rate: float | None = None):
    """(mechanism, t, u, u̇, ü, q_start) for ``n`` samples of model ``name`` over
    DURATION (the Stewart: at ``rate`` [Hz] instead, if given). A task's orientation
    moves about z only (roll and pitch zero): its ω is the yaw rate's z."""
    if name == "fourbar":
        from test_mechanism import fourbar

        mech = build(fourbar())
        q0, _ = kin.assemble(mech, u=np.array([0.5]))
        return (mech, *_smooth(np.array([0.5]), np.array([1.5]), n), q0)
    if name in ("delta", "rss"):
        import test_mechanism_examples as ex

        from loopdyn.mechanism.mjcf import load_mjcf

        folder = Path(tempfile.mkdtemp())
        xml, mask = (ex.delta_xml(), "xyz") if name == "delta" else (ex.rss_xml(), "xyzrpy")
        (folder / "model.xml").write_text(xml)
        spec = load_mjcf(folder / "model.xml")
        spec.task = Task("tcp", mask)
        mech = build(spec)
        q0, _ = kin.assemble(mech)
        u0 = kin.coordinates(mech, kin.Scratch.of(mech), q0)
        amp = (np.array([0.03, -0.02, 0.04]) if name == "delta"
               else np.array([0.02, -0.01, 0.04, 0.0, 0.0, 0.25]))
        return (mech, *_smooth(u0, amp, n), q0)
    if name in ("5bar_linkage", "digit_like", "talos_like"):
        asm = load_mechanism(REPO / "tests" / "data" / "example-parallel-robots" / name
                             / "robot.urdf")
        n_a = len(asm.mech.actuated)
        amp = 0.1 * (-1.0) ** np.arange(n_a)
        q0 = asm.mech.q_guess  # the loader's start: motors at zero
        return (asm.mech, *_smooth(np.zeros(n_a), amp, n), q0)
    if name == "two_arms":
        asm = load_mechanism(REPO / "urdf" / "two-arms" / "two-arms.json")
        u0 = kin.coordinates(asm.mech, kin.Scratch.of(asm.mech), asm.q_home)
        amp = np.array([-0.05, 0.04, 0.03, 0.0, 0.0, 0.2])
        return (asm.mech, *_smooth(u0, amp, n), asm.q_home)
    if name == "stewart":
        from loopdyn.samples import sample_trajectory

        robot = loopdyn.load("flight-simulator")
        mech = build(stewart_spec(robot))
        times = np.linspace(0.0, DURATION, n) if rate is None else np.arange(n) / rate
        traj = sample_trajectory("flight-simulator", robot.home, times=times)
        return (mech, traj.t, np.column_stack([traj.xyz, traj.rpy]),
                np.column_stack([traj.v, traj.omega]), np.column_stack([traj.a, traj.domega]),
                mech.q_guess)
    raise SystemExit(f"unknown model {name!r} (one of {', '.join(MODELS)})")


def lagrange(mech, t, u, ud, udd, q_start) -> np.ndarray:
    """The per-sample multiplier method: closure solve, v and v̇ by least squares on
    [K; U], RNEA, then [S Kᵀ] [φ; λ] = τ by least squares."""
    model = mech.model
    s = kin.Scratch.of(mech)
    data = model.createData()
    q_prev, v_prev = np.asarray(q_start, dtype=float), np.zeros(model.nv)
    phi = np.empty((len(t), mech.S.shape[1]))
    for i in range(len(t)):
        guess = q_prev if i == 0 else pin.integrate(model, q_prev, v_prev * (t[i] - t[i - 1]))
        q, _, _ = kin.solve_positions(mech, s, guess, u[i])
        K = kin.constraint_jacobian(mech, s, q)
        A = np.vstack([K, kin.coordinate_map(mech, s, q)])
        v = np.linalg.lstsq(A, np.concatenate([np.zeros(len(K)), ud[i]]), rcond=None)[0]
        rhs = np.concatenate([-kin.drift(mech, s, q, v),
                              udd[i] - kin.coordinate_drift(mech, s, q, v)])
        vd = np.linalg.lstsq(A, rhs, rcond=None)[0]
        tau = pin.rnea(model, data, q, v, vd) + mech.armature * vd + mech.damping * v
        phi[i] = np.linalg.lstsq(np.hstack([mech.S, K.T]), tau, rcond=None)[0][:mech.S.shape[1]]
        q_prev, v_prev = q, v
    return phi


def per_sample(fn, n: int, *args, **kwargs) -> float:
    """µs per sample of fn(*args, **kwargs) over n samples."""
    t0 = time.perf_counter()
    fn(*args, **kwargs)
    return (time.perf_counter() - t0) / n * 1e6


def _build(n: int, threads: int | None = None) -> str:
    """Which build of the kernels a run of n samples uses, on how many threads."""
    if compiled.is_jit(kernels(n).chain):
        return f"numba's JIT, {threads or compiled.threads()} threads"
    return f"ahead of time, {threads or 1} thread{'s' * ((threads or 1) > 1)}"


def stream_latency(mech, t, u, ud, udd, q0) -> tuple[float, float]:
    """(median, 99th percentile) of a stream's step [µs] over these samples, the first
    ten (the stream settling in) left out."""
    stream = MechanismStream(Assembled(mech, q0, np.zeros(0)))
    clock = time.perf_counter
    took = np.empty(len(t))
    for i in range(len(t)):
        start = clock()
        stream.step(t[i], u[i], ud[i], udd[i])
        took[i] = clock() - start
    took = took[10:] * 1e6
    return float(np.median(took)), float(np.percentile(took, 99))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=5000, help="samples per model (fast)")
    ap.add_argument("--subset", type=int, default=100,
                    help="samples timed for the reference and the Lagrange solve")
    ap.add_argument("--linearity", default="1000,10000,100000",
                    help="sample counts of the Stewart linearity runs ('' for none)")
    ap.add_argument("--models", default=",".join(MODELS))
    ap.add_argument("--threads", type=int, default=None,
                    help="threads of the fast path (default: the cores)")
    ap.add_argument("--stream", type=int, default=2000,
                    help="samples timed one at a time by the stream")
    args = ap.parse_args(argv)
    print(f"machine: {os.cpu_count()} cores, load average "
          f"{', '.join(f'{x:.2f}' for x in os.getloadavg())} at the start")
    t0 = time.perf_counter()
    import loopdyn.mechanism.tree_kernels  # noqa: F401  (numba's import, once)
    rows = []
    for name in args.models.split(","):
        mech, t, u, ud, udd, q0 = model_case(name, args.samples)
        assert can_run_fast(mech), name
        k = min(args.subset, len(t))
        start = time.perf_counter()
        inverse_trajectory_fast(mech, t[:3], u[:3], ud[:3], udd[:3], q_start=q0,
                                threads=args.threads)  # warm: the kernels loaded
        warm = time.perf_counter() - start
        fast = per_sample(inverse_trajectory_fast, len(t), mech, t, u, ud, udd, q_start=q0,
                          threads=args.threads)
        ref = per_sample(inverse_trajectory, k, mech, t[:k], u[:k], ud[:k], udd[:k],
                         q_start=q0)
        lag = per_sample(lagrange, k, mech, t[:k], u[:k], ud[:k], udd[:k], q0)
        m = min(args.stream, len(t))
        latency = stream_latency(mech, t[:m], u[:m], ud[:m], udd[:m], q0)
        rows.append((name, mech.nv, mech.n_rows, fast, ref, lag, warm, latency))
        print(f"  {name}: done", file=sys.stderr)
    print(f"\n{args.samples} samples per model (fast: {_build(args.samples, args.threads)}); "
          f"reference and Lagrange on the first {args.subset}; µs per sample\n")
    print("| model | nv | closure rows | fast | reference | Lagrange | Lagrange / fast | "
          "reference / fast | stream step, median | stream step, 99 % |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name, nv, rows_k, fast, ref, lag, _, (med, p99) in rows:
        print(f"| {name} | {nv} | {rows_k} | {fast:.1f} | {ref:.0f} | {lag:.0f} | "
              f"{lag / fast:.0f}× | {ref / fast:.0f}× | {med:.0f} | {p99:.0f} |")
    print(f"\nfirst call of the session ({_build(3, args.threads)}): {rows[0][6]:.2f} s; whole run so "
          f"far {time.perf_counter() - t0:.1f} s")
    sizes = [int(x) for x in args.linearity.split(",") if x.strip()]
    if sizes:
        if any(compiled.is_jit(kernels(n).chain) for n in sizes):
            # numba's start, once per process, apart from the per-sample figures
            mech, t, u, ud, udd, q0 = model_case("stewart", 3, rate=RATE)
            os.environ["LOOPDYN_JIT"] = "1"
            start = time.perf_counter()
            inverse_trajectory_fast(mech, t, u, ud, udd, q_start=q0, threads=args.threads)
            del os.environ["LOOPDYN_JIT"]
            print(f"\nnumba's JIT build, first call (its import and cache load, or its "
                  f"compilation), once per process: {time.perf_counter() - start:.2f} s")
        print(f"\nStewart (flight simulator as a mechanism), fast path, its sample motion at "
              f"{RATE / 1000:.0f} kHz (the runs differ in length only), µs per sample:\n")
        print("| samples | build | µs per sample | wall [s] |")
        print("| --- | --- | --- | --- |")
        peak = None
        for n in sizes:
            mech, t, u, ud, udd, q0 = model_case("stewart", n, rate=RATE)
            # the build a run of n samples uses, then (for a short run) numba's JIT too:
            # each build's cost against the samples
            for jit in ([False, True] if not compiled.is_jit(kernels(n).chain) else [False]):
                if jit:
                    os.environ["LOOPDYN_JIT"] = "1"
                last = n == max(sizes) and not jit
                if last:
                    tracemalloc.start()
                build = _build(n, args.threads)
                start = time.perf_counter()
                inverse_trajectory_fast(mech, t, u, ud, udd, q_start=q0, threads=args.threads)
                wall = time.perf_counter() - start
                os.environ.pop("LOOPDYN_JIT", None)
                if last:
                    peak = tracemalloc.get_traced_memory()[1]
                    tracemalloc.stop()
                print(f"| {n} | {build} | {wall / n * 1e6:.1f} | {wall:.2f} |")
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(f"\npeak memory of the {max(sizes)}-sample run: {peak / 2**20:.0f} MiB traced "
              f"(Python and NumPy: the trajectory's inputs are allocated before and not "
              f"counted); the process's peak resident set: {rss:.0f} MiB")
    print(f"\nload average at the end: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
