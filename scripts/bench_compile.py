"""Benchmark: the first run after installing (numba compiles the kernels) against the next.

For each shipped robot: `loopdyn inverse` on its urdf/<robot>/trajectory.csv with an empty
kernel cache (cold: the first run after installing), then again (warm); then `loopdyn
simulate` of the flight simulator under the efforts of its inverse run, cold with an
empty cache, cold with only the inverse kernels cached (what simulate compiles of its
own), and warm. Each run is a fresh `python -m loopdyn` process timed from the outside
(wall seconds, imports included). The cache is emptied by deleting the numba cache files
(*.nbi, *.nbc) under the installed loopdyn package, the one ``python -m loopdyn`` runs;
at the end every command is run once more, so the cache is left warm.

    python scripts/bench_compile.py [--repeat 3]

``--repeat N`` times every cold and warm run N times and reports the median (the
machine's other work makes single runs noisy). NUMBA_CACHE_DIR is removed from the
environment of the runs, so that the cache is the one next to the sources.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import importlib.util
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SHIPPED = ("flight-simulator", "seed-sru", "servo-rus")
ROOT = Path(__file__).resolve().parent.parent
ENV = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}


def package_dir() -> Path:
    """The loopdyn package ``python -m loopdyn`` imports (found without importing it)."""
    spec = importlib.util.find_spec("loopdyn")
    if spec is None or not spec.submodule_search_locations:
        sys.exit("bench_compile: loopdyn is not installed in this Python")
    return Path(next(iter(spec.submodule_search_locations)))


def empty_cache() -> int:
    """Delete loopdyn's numba cache files; returns how many."""
    files = [f for pattern in ("*.nbi", "*.nbc") for f in package_dir().rglob(pattern)]
    for f in files:
        f.unlink(missing_ok=True)
    return len(files)


def run(*args: str) -> float:
    """Wall seconds of one `python -m loopdyn ARGS --quiet` in a fresh process."""
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "loopdyn", *args, "--quiet"], check=False,
                          env=ENV, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        sys.exit(f"bench_compile: `loopdyn {' '.join(args)}` failed:\n{done.stderr}")
    return wall


def timed(args: tuple[str, ...], repeat: int, *, cold: bool,
          before: tuple[tuple[str, ...], ...] = ()) -> float:
    """Median wall time of ``repeat`` runs; cold: each from an empty cache (after the
    commands ``before``, untimed)."""
    times = []
    for _ in range(repeat):
        if cold:
            empty_cache()
            for b in before:
                run(*b)
        times.append(run(*args))
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=1, help="runs per measurement (median)")
    args = ap.parse_args()
    numba = importlib.metadata.version("numba")
    print(f"loopdyn from {package_dir()}, numba {numba}, {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.2f}")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        inverse = {name: ("inverse", name, str(ROOT / "urdf" / name / "trajectory.csv"),
                          "-o", str(out / f"{name}.csv")) for name in SHIPPED}
        for name in SHIPPED:
            cold = timed(inverse[name], args.repeat, cold=True)
            warm = timed(inverse[name], args.repeat, cold=False)
            rows.append((f"inverse {name}", cold, warm))
        sim = ("simulate", "flight-simulator", str(out / "flight-simulator.csv"), "-o",
               str(out / "simulated.csv"))
        cold = timed(sim, args.repeat, cold=True)
        after_inverse = timed(sim, args.repeat, cold=True,
                              before=(inverse["flight-simulator"],))
        warm = timed(sim, args.repeat, cold=False)
        rows.append(("simulate flight-simulator", cold, warm))
        rows.append(("  (inverse kernels cached)", after_inverse, warm))
        for name in SHIPPED:  # leave every kernel the commands use in the cache
            run(*inverse[name])
        run(*sim)
    print(f"\nwall seconds per run, fresh processes (median of {args.repeat}); cold: empty "
          "kernel cache (the first run after installing)")
    print(f"{'command':30s} {'cold':>7s} {'warm':>7s} {'cold/warm':>10s} {'cold-warm':>10s}")
    for what, cold, warm in rows:
        print(f"{what:30s} {cold:7.2f} {warm:7.2f} {cold / warm:10.1f} {cold - warm:10.2f}")


if __name__ == "__main__":
    main()
