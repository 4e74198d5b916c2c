"""The Menagerie Cassie worked example of docs/LEGGED.md: runs its commands and draws
the contact wrenches of the standing robot with and without friction.

    python scripts/cassie_example.py [--out DIR] [--figure docs/img/cassie-contacts.png]

Writes, in DIR (default a temporary folder): the motions (hanging swing at 100 Hz,
standing lowered and raised with a sway at 100 Hz), the efforts of each run, and
prints each command, its closing line and what the docs quote (run times are one
run's; the ratio is to the least-norm standing run).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
CASSIE = REPO / "tests" / "data" / "menagerie-cassie" / "cassie.xml"
SPRINGS = "left-shin,right-shin,left-heel-spring,right-heel-spring"
HINGES = "left-foot:hinge:x,right-foot:hinge:x"


def _run(argv: list[str]) -> tuple[int, float]:
    from loopdyn.cli import main

    print("$ loopdyn " + " ".join(str(a).replace(str(REPO) + "/", "") for a in argv))
    t0 = time.perf_counter()
    code = main(argv)
    return code, time.perf_counter() - t0


def motions(out: Path) -> tuple[Path, Path, Path]:
    """The hanging swing (motors, 2 s at 100 Hz), the standing motion (pelvis, 2 s at
    100 Hz: lowered 5 cm and raised again, swaying ±1 cm sideways) and, on welded feet,
    the pelvis swaying 2 cm forward and back (x and the three rotations: what the
    welded stance allows)."""
    import loopdyn
    from loopdyn.mechanism import kinematics as kin

    hang = loopdyn.load(CASSIE, base="fixed")
    u0 = kin.joint_values(hang.mech, hang.q_home)
    t = np.arange(0.0, 2.0 + 1e-12, 0.01)
    swing = out / "swing.csv"
    amp = 0.1 * np.linspace(1.0, -1.0, len(u0))
    np.savetxt(swing, np.column_stack([t, u0 + np.outer(np.sin(np.pi * t), amp)]),
               delimiter=",", comments="", fmt="%.12g",
               header="t," + ",".join(hang.mech.actuated))
    stand = loopdyn.load(CASSIE, task="cassie-pelvis", contacts=HINGES,
                         lock=SPRINGS.split(","))
    home = kin.task_pose(stand.mech, kin.Scratch.of(stand.mech), stand.q_home)
    d = np.zeros((len(t), 6))
    d[:, 2] = -0.05 * np.sin(np.pi * t / 2.0) ** 2
    d[:, 1] = 0.01 * np.sin(np.pi * t)
    pose = out / "pelvis.csv"
    np.savetxt(pose, np.column_stack([t, home + d]), delimiter=",", comments="",
               fmt="%.12g", header="t,x,y,z,roll,pitch,yaw")
    sway = out / "pelvis-sway.csv"
    x = home[[0, 3, 4, 5]] + np.outer(0.02 * np.sin(np.pi * t), [1, 0, 0, 0])
    np.savetxt(sway, np.column_stack([t, x]), delimiter=",", comments="", fmt="%.12g",
               header="t,x,roll,pitch,yaw")
    return swing, pose, sway


def figure(cases: list[tuple[str, Path, Path]], path: Path) -> None:
    """Per case (title, least-norm efforts, with friction 0.8): the feet's forces and
    moments, least-norm on the left, with friction on the right."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4.2 * len(cases)), layout="constrained")
    axes = fig.subplots(2 * len(cases), 2, sharex=True)
    for k, (case, plain, rubbed) in enumerate(cases):
        for col, (file, how) in enumerate(((plain, "least-norm efforts"),
                                           (rubbed, "--friction 0.8"))):
            head = file.read_text().split("\n", 1)[0].split(",")
            rows = np.loadtxt(file, delimiter=",", skiprows=1)
            t = rows[:, 0]
            for r, group in enumerate((("fx", "fy", "fz"), ("mx", "my", "mz"))):
                ax = axes[2 * k + r, col]
                for foot, style in (("left-foot", "-"), ("right-foot", "--")):
                    for axis in group:
                        ax.plot(t, rows[:, head.index(f"{foot}.{axis}")], style,
                                label=f"{foot}.{axis}")
                ax.grid(alpha=0.3)
                ax.set_ylabel("force [N]" if r == 0 else "moment [N m]")
                if r == 0:
                    ax.set_title(f"{case}: {how}", fontsize=10)
                ax.legend(fontsize=7, ncol=2)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle("Cassie: the world's wrench on each foot (world axes, moment about the "
                 "foot's origin)", fontsize=11)
    FigureCanvasAgg(fig).print_png(str(path))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--figure", type=Path, default=None)
    args = ap.parse_args(argv)
    out = args.out or Path(tempfile.mkdtemp(prefix="cassie-"))
    out.mkdir(parents=True, exist_ok=True)
    swing, pose, sway = motions(out)
    c = str(CASSIE)
    runs = {
        "hanging, springs modelled": ["inverse", c, swing, "--fix-base", "-o",
                                      out / "hang-springs.csv", "--report",
                                      out / "hang-springs.json"],
        "hanging, springs locked": ["inverse", c, swing, "--fix-base", "--lock", SPRINGS,
                                    "-o", out / "hang-locked.csv"],
        "standing, least-norm": ["inverse", c, pose, "--task", "cassie-pelvis",
                                 "--contacts", HINGES, "--lock", SPRINGS, "-o",
                                 out / "stand.csv"],
        "standing, friction 0.8": ["inverse", c, pose, "--task", "cassie-pelvis",
                                   "--contacts", HINGES, "--lock", SPRINGS,
                                   "--friction", "0.8", "-o", out / "stand-friction.csv"],
        "welded, swaying forward, least-norm": [
            "inverse", c, sway, "--task", "cassie-pelvis:xrpy", "--contacts",
            "left-foot,right-foot", "--lock", SPRINGS, "-o", out / "sway.csv"],
        "welded, swaying forward, friction 0.8": [
            "inverse", c, sway, "--task", "cassie-pelvis:xrpy", "--contacts",
            "left-foot,right-foot", "--lock", SPRINGS, "--friction", "0.8", "-o",
            out / "sway-friction.csv"],
        "welded squat (refused)": ["inverse", c, pose, "--task", "cassie-pelvis",
                                   "--contacts", "left-foot,right-foot", "--lock", SPRINGS,
                                   "-o", out / "squat.csv"],
    }
    took = {}
    for name, argv_ in runs.items():
        code, seconds = _run([str(a) for a in argv_])
        took[name] = seconds
        print(f"  -> exit {code}, {seconds:.2f} s\n")
    base = took["standing, least-norm"]
    print("run times [s] (ratio to the least-norm standing run):")
    for name, seconds in took.items():
        print(f"  {name}: {seconds:.2f} ({seconds / base:.1f})")
    for name in ("stand", "stand-friction", "sway", "sway-friction"):
        file = out / f"{name}.csv"
        head = file.read_text().split("\n", 1)[0].split(",")
        rows = np.loadtxt(file, delimiter=",", skiprows=1)
        ratio = max(float((np.hypot(rows[:, head.index(f"{f}.fx")],
                                    rows[:, head.index(f"{f}.fy")])
                           / rows[:, head.index(f"{f}.fz")]).max())
                    for f in ("left-foot", "right-foot"))
        lateral = max(float(np.abs(rows[:, head.index(f"{f}.fy")]).max())
                      for f in ("left-foot", "right-foot"))
        print(f"{name}: largest |f_xy| / f_z {ratio:.3g}, largest |f_y| {lateral:.4g} N")
    if args.figure is not None:
        figure([("feet on their edges, lowered and swaying", out / "stand.csv",
                 out / "stand-friction.csv"),
                ("welded feet, swaying forward", out / "sway.csv",
                 out / "sway-friction.csv")], args.figure)
        print(f"wrote {args.figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
