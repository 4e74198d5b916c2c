"""Benchmark: the peak memory of ``loopdyn inverse`` on a mechanism, against the model's
size and the samples' count.

The models: N independent actuated pendulums in one MJCF file (N joint velocities, no
loop: the size of the tree alone), N = 16, 32, 64, 128 (128 is the bound,
``loopdyn.mechanism.model.MAX_VELOCITIES``); each driven along a smooth joint
trajectory of 1,000 and 10,000 samples. Each run is a fresh process
(``python -m loopdyn inverse``); its peak resident set is read with
``resource.getrusage(RUSAGE_CHILDREN)``, the start-up's (``loopdyn info`` of the same
model) subtracted. Reported in MiB; per 1,000 samples, the slope between the two runs.

    python scripts/bench_memory.py [--sizes 16,32,64,128] [--samples 1000,10000]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np


def pendulums(folder: Path, n: int) -> Path:
    bodies = "".join(
        f'<body name="b{i}" pos="{0.3 * i} 0 0"><joint name="j{i}" type="hinge" '
        f'axis="0 1 0" damping="0.01"/><geom type="capsule" fromto="0 0 0 0 0 -0.2" '
        f'size="0.02" mass="0.1"/></body>' for i in range(n))
    motors = "".join(f'<motor joint="j{i}"/>' for i in range(n))
    path = folder / f"pendulums{n}.xml"
    path.write_text(f'<mujoco model="p{n}"><worldbody>{bodies}</worldbody>'
                    f"<actuator>{motors}</actuator></mujoco>")
    return path


def trajectory(folder: Path, n: int, samples: int) -> Path:
    t = np.linspace(0.0, 4.0, samples)
    q = 0.2 * np.sin(np.outer(t, np.ones(n)) + np.arange(n))
    path = folder / f"joints{n}-{samples}.csv"
    header = "t," + ",".join(f"j{i}" for i in range(n))
    np.savetxt(path, np.column_stack([t, q]), delimiter=",", header=header, comments="",
               fmt="%.9g")
    return path


def peak_mib(argv: list[str]) -> float:
    """The peak resident set [MiB] of one child process running ``argv``."""
    code = ("import resource, runpy, sys; sys.argv = ['loopdyn'] + sys.argv[1:]\n"
            "try:\n    runpy.run_module('loopdyn', run_name='__main__')\n"
            "except SystemExit:\n    pass\n"
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr)")
    done = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True,
                          text=True, env={**os.environ, "OMP_NUM_THREADS": "1"})
    return int(done.stderr.strip().splitlines()[-1]) / 1024


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="16,32,64,128")
    ap.add_argument("--samples", default="1000,10000")
    args = ap.parse_args(argv)
    sizes = [int(x) for x in args.sizes.split(",")]
    counts = [int(x) for x in args.samples.split(",")]
    folder = Path(tempfile.mkdtemp())
    print("| joint velocities | start-up | " + " | ".join(f"{c} samples" for c in counts)
          + " | MiB per 1,000 samples |")
    print("| --- | --- | " + " | ".join("---" for _ in counts) + " | --- |")
    for n in sizes:
        model = pendulums(folder, n)
        base = peak_mib(["info", str(model)])
        peaks = []
        for c in counts:
            traj = trajectory(folder, n, c)
            peaks.append(peak_mib(["inverse", str(model), str(traj), "-o",
                                   str(folder / "e.csv"), "--quiet"]) - base)
        slope = (peaks[-1] - peaks[0]) / max(1, counts[-1] - counts[0]) * 1000
        print(f"| {n} | {base:.0f} | " + " | ".join(f"{p:.0f}" for p in peaks)
              + f" | {slope:.2f} |")
    print(f"\n(peak resident set of each run minus that of `loopdyn info` on the same "
          f"model; {os.cpu_count()} cores; MiB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
