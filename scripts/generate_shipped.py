"""Regenerate the shipped robots' files under urdf/: parametric file, leg URDFs,
assembly, and the sample trajectory. Run from the repository root:

    python scripts/generate_shipped.py
"""

from __future__ import annotations

from pathlib import Path

import loopdyn
from loopdyn.description.assembly import write_assembly
from loopdyn.description.shipped import SHIPPED, shipped_text
from loopdyn.io.csvfiles import write_trajectory
from loopdyn.samples import sample_trajectory

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    for name in SHIPPED:
        folder = ROOT / "urdf" / name
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "robot.toml").write_text(shipped_text(name), encoding="utf-8")
        robot = loopdyn.load(name)
        write_assembly(robot.description, folder)
        write_trajectory(folder / "trajectory.csv", sample_trajectory(name, robot.home))
        print(f"wrote {folder}")


if __name__ == "__main__":
    main()
