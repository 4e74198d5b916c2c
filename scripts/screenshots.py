"""Screenshots of the shipped robots for the README: ``docs/img/<robot>.png``.

Each robot moves along its sample trajectory (``urdf/<robot>/trajectory.csv``) with the
efforts of ``loopdyn inverse`` colouring the actuated links; the page written by
``loopdyn preview --html`` is opened at t = 2.2 s in headless Chromium (Debian's
``chromium``) and saved at 800 x 600. A screenshot without the
platform's colour, or with console errors, is refused.

    python scripts/screenshots.py            # all three robots
    python scripts/screenshots.py servo-rus  # one
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from PIL import Image

from loopdyn.cli import main as loopdyn
from loopdyn.errors import LoopdynError
from loopdyn.viz.browser import hue_mask, screenshot
from loopdyn.viz.scene import PLATFORM_RGBA

REPO = Path(__file__).resolve().parent.parent
SHIPPED = ("flight-simulator", "seed-sru", "servo-rus")


def shoot(name: str, out: Path, t: float, work: Path) -> Path:
    traj = REPO / "urdf" / name / "trajectory.csv"
    efforts, page = work / f"{name}-efforts.csv", work / f"{name}.html"
    for argv in (["inverse", name, str(traj), "-o", str(efforts), "--quiet"],
                 ["preview", name, str(traj), "--efforts", str(efforts), "--html", str(page),
                  "--quiet"]):
        if loopdyn(argv) != 0:
            raise SystemExit(f"loopdyn {' '.join(argv)} failed")
    run = screenshot(page, work / f"{name}.png", fragment=f"t={t}")
    if run.console_errors:
        raise SystemExit(f"{name}: console errors:\n" + "\n".join(run.console_errors))
    if hue_mask(run.png, PLATFORM_RGBA).mean() < 0.002:
        raise SystemExit(f"{name}: the platform is not in the screenshot")
    target = out / f"{name}.png"
    Image.open(run.png).convert("RGB").save(target, optimize=True)
    return target


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("robots", nargs="*",
                        metavar="ROBOT", help="shipped robots (default: all three)")
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "img")
    parser.add_argument("--time", type=float, default=2.2, help="trajectory time [s]")
    args = parser.parse_args(argv)
    args.robots = args.robots or list(SHIPPED)
    for name in args.robots:
        if name not in SHIPPED:
            parser.error(f"{name}: not a shipped robot ({', '.join(SHIPPED)})")
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="loopdyn-shots-") as tmp:
        for name in args.robots:
            try:
                path = shoot(name, args.out, args.time, Path(tmp))
            except LoopdynError as err:
                print(f"screenshots: {err}", file=sys.stderr)
                return 2
            print(f"wrote {path.relative_to(REPO) if path.is_relative_to(REPO) else path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
