"""Benchmark: what the conditioning rule (loopdyn.mechanism.conditioning) costs the
mechanism engines, as ratios in one run.

Per model of ``scripts/bench_mechanism.py`` (the same motions), in µs per sample: the
compiled engine on ``--samples`` samples with the rule (κ of every sample, the mode
compared between consecutive samples), and without it (the rule's ``check`` replaced by
a no-op, in the same process); and the stream's median step with and without it (its
``one``), over the first ``--stream`` samples. Each timing is the best of ``--repeat``.

    python scripts/bench_conditioning.py [--samples 5000] [--models delta,stewart]
        [--stream 2000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_mechanism import MODELS, model_case  # noqa: E402

from loopdyn.mechanism import conditioning  # noqa: E402
from loopdyn.mechanism.fast import inverse_trajectory_fast  # noqa: E402
from loopdyn.mechanism.loading import Assembled  # noqa: E402
from loopdyn.mechanism.stream import MechanismStream  # noqa: E402


def best(fn, repeat: int) -> float:
    out = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out = min(out, time.perf_counter() - t0)
    return out


def stream_median(mech, t, u, ud, udd, q0) -> float:
    stream = MechanismStream(Assembled(mech, q0, np.zeros(0)))
    took = np.empty(len(t))
    for i in range(len(t)):
        start = time.perf_counter()
        stream.step(t[i], u[i], ud[i], udd[i])
        took[i] = time.perf_counter() - start
    return float(np.median(took[10:]) * 1e6)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=5000)
    ap.add_argument("--models", default=",".join(MODELS))
    ap.add_argument("--stream", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    check, one = conditioning.Conditioning.check, conditioning.Conditioning.one
    print(f"{'model':14s} {'with':>9s} {'without':>9s} {'ratio':>6s}   stream: "
          f"{'with':>7s} {'without':>8s} {'ratio':>6s}   [µs a sample]")
    for name in args.models.split(","):
        mech, t, u, ud, udd, q0 = model_case(name, args.samples)
        n = len(t)

        def run():
            inverse_trajectory_fast(mech, t, u, ud, udd, q_start=q0, max_condition=None)

        run()  # warm-up (kernels loaded)
        timed = {}
        for label, rule in (("with", (check, one)), ("without", (
                lambda self, *a, **k: None, lambda self, *a, **k: 1.0))):
            conditioning.Conditioning.check, conditioning.Conditioning.one = rule
            try:
                batch = best(run, args.repeat) / n * 1e6
                m = min(args.stream, n)
                stream = stream_median(mech, t[:m], u[:m], ud[:m], udd[:m], q0)
            finally:
                conditioning.Conditioning.check, conditioning.Conditioning.one = check, one
            timed[label] = (batch, stream)
        (bw, sw), (bo, so) = timed["with"], timed["without"]
        print(f"{name:14s} {bw:9.1f} {bo:9.1f} {bw / bo:6.2f}   stream: {sw:7.1f} "
              f"{so:8.1f} {sw / so:6.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
