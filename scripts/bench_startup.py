"""Start-up of the ``loopdyn`` commands, as ratios to ``python -c "import numpy"``.

    python scripts/bench_startup.py [--repeat 7]

Each command runs ``--repeat`` times in a fresh process (after one run to warm the
file cache and the kernels' cache); the table gives the median wall time, its ratio to
the NumPy import measured in the same run, and the goal of issue 11. Run it on a quiet
machine: other work on the cores stretches every figure (the ratios less).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SHIPPED = ("flight-simulator", "seed-sru", "servo-rus")


def _time(cmd: list[str], repeat: int, ok: tuple[int, ...] = (0,)) -> float:
    """Median wall time of ``cmd`` over ``repeat`` runs, after one unmeasured run."""
    times = []
    for k in range(repeat + 1):
        start = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        elapsed = time.perf_counter() - start
        if proc.returncode not in ok:
            raise SystemExit(f"{' '.join(cmd)}: exit {proc.returncode}: {proc.stderr[-500:]}")
        if k:
            times.append(elapsed)
    return statistics.median(times)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--repeat", type=int, default=7)
    args = p.parse_args()
    py = sys.executable
    loopdyn = str(Path(py).parent / "loopdyn")
    with tempfile.TemporaryDirectory() as tmp:
        rows = [
            ("python -c pass", [py, "-c", "pass"], None, None),
            ('python -c "import numpy" (the baseline)', [py, "-c", "import numpy"], None,
             None),
            ("loopdyn --help", [loopdyn, "--help"], 0.3, 2.0),
            ("loopdyn inverse --help", [loopdyn, "inverse", "--help"], 0.3, 2.0),
            ("loopdyn inverse (an argument error, exit 2)", [loopdyn, "inverse"], 0.3, 2.0),
            ('python -c "import loopdyn"', [py, "-c", "import loopdyn"], 0.5, None),
        ]
        for name in SHIPPED:
            rows.append((f"loopdyn inverse {name} (401 samples)",
                         [loopdyn, "inverse", name, str(REPO / "urdf" / name /
                                                         "trajectory.csv"),
                          "-o", str(Path(tmp) / f"{name}.csv"), "--quiet"], 1.5, None))
        results = []
        for label, cmd, goal_s, goal_ratio in rows:
            ok = (2,) if label.endswith("exit 2)") else (0,)
            results.append((label, _time(cmd, args.repeat, ok), goal_s, goal_ratio))
    base = results[1][1]
    print(f"median of {args.repeat} runs each; ratio = time / numpy import ({base:.3f} s)\n")
    print("| command | time [s] | ratio to numpy import | goal | met |")
    print("| --- | --- | --- | --- | --- |")
    for label, t, goal_s, goal_ratio in results:
        goals, met = [], True
        if goal_s is not None:
            goals.append(f"≤ {goal_s:g} s")
            met &= t <= goal_s
        if goal_ratio is not None:
            goals.append(f"≤ {goal_ratio:g}×")
            met &= t / base <= goal_ratio
        print(f"| `{label}` | {t:.3f} | {t / base:.2f} | {', '.join(goals) or '—'} | "
              f"{('yes' if met else 'no') if goals else '—'} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
