"""Stop signals at random moments of ``loopdyn inverse``: how often each outcome occurs.

    python scripts/interrupt_trials.py [--tries 50] [--samples 60000] [--signal INT|TERM|HUP]

First times one uninterrupted run; then, ``--tries`` times, starts the same run and
sends the signal at a moment drawn uniformly over that duration (counted from the
start of the process, so it may fall in Python's own start-up, the imports, loading,
computing or writing). Each outcome is classed as: stopped cleanly (exit 128 + signal,
the one line on stderr, no output, no temporary file, no child process left); stopped
after writing (the signal came once the output was complete: exit 128 + signal, the
line says so, the whole output there); killed
during Python's start-up (the signal's default action, before any code of loopdyn ran:
a shell reports 128 + signal too, nothing is printed or written); finished (exit 0
with the whole output: the signal came too late); or wrong (anything else, printed).
Exit status 1 if any was wrong.
"""

from __future__ import annotations

import argparse
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _alive_naming(text: str) -> list[str]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if text in (entry / "cmdline").read_bytes().decode(errors="replace") and \
                        "State:\tZ" not in (entry / "status").read_text():
                    out.append(entry.name)
            except OSError:
                pass
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--tries", type=int, default=50)
    p.add_argument("--samples", type=int, default=60_000)
    p.add_argument("--signal", default="INT", choices=("INT", "TERM", "HUP"))
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args()
    signum = getattr(signal, "SIG" + args.signal)

    from loopdyn.io.csvfiles import write_trajectory
    from loopdyn.loading import load
    from loopdyn.samples import sample_trajectory

    with tempfile.TemporaryDirectory() as tmp:
        traj = Path(tmp) / "traj.csv"
        robot = load("flight-simulator")
        write_trajectory(traj, sample_trajectory("flight-simulator", robot.home,
                                                 duration=(args.samples - 1) / 1000,
                                                 rate=1000.0))

        def command(out: Path) -> list[str]:
            return [sys.executable, "-m", "loopdyn", "inverse", "flight-simulator",
                    str(traj), "-o", str(out)]

        start = time.monotonic()
        subprocess.run(command(Path(tmp) / "warm.csv"), check=True, capture_output=True)
        duration = time.monotonic() - start
        print(f"one uninterrupted run: {duration:.2f} s; {args.tries} tries with SIG"
              f"{args.signal} at uniform moments in [0, {duration:.2f}] s")
        rng = random.Random(args.seed)
        counts = {"stopped": 0, "stopped after writing": 0, "killed in start-up": 0,
                  "finished": 0, "wrong": 0}
        for k in range(args.tries):
            folder = Path(tmp) / f"try{k}"
            folder.mkdir()
            out = folder / "efforts.csv"
            moment = rng.uniform(0.0, duration)
            proc = subprocess.Popen(command(out), stderr=subprocess.PIPE, text=True,
                                    preexec_fn=_default_sigint)
            time.sleep(moment)
            if proc.poll() is None:
                proc.send_signal(signum)
            _, err = proc.communicate(timeout=300)
            lines = err.strip().splitlines()
            left = [f.name for f in folder.iterdir() if f.name != "efforts.csv"]
            alive = _alive_naming(str(out))
            if proc.returncode == 128 + signum and not out.exists() and not left \
                    and not alive and lines == [f"loopdyn: interrupted by SIG{args.signal}; "
                                                "no output written"]:
                counts["stopped"] += 1
            elif proc.returncode == 128 + signum and out.exists() and not left and not alive \
                    and lines and lines[-1].endswith("(complete)") and len(
                    out.read_text().splitlines()) == args.samples + 1:
                counts["stopped after writing"] += 1
            elif proc.returncode == -signum and not lines and not out.exists() and not left:
                counts["killed in start-up"] += 1
            elif proc.returncode == 0 and out.exists() and not left and not alive and len(
                    out.read_text().splitlines()) == args.samples + 1:
                counts["finished"] += 1
            else:
                counts["wrong"] += 1
                print(f"  try {k} at {moment:.3f} s: exit {proc.returncode}, stderr "
                      f"{lines[-3:]}, left {left}, alive {alive}, output "
                      f"{'present' if out.exists() else 'absent'}")
        print(", ".join(f"{name} {n}" for name, n in counts.items()))
        return 1 if counts["wrong"] else 0


if __name__ == "__main__":
    sys.exit(main())
