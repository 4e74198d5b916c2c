"""``loopdyn retime MODEL PATH.csv -o TRAJ.csv``: the fastest traversal of a path
within the actuators' ratings (:mod:`loopdyn.retime`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from .models import MODEL_HELP, add_model_options, load_model, named_values, report_target
from .util import check_output, nonnegative, rate, say, shown


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``retime`` to the subparsers ``sub``."""
    rt = sub.add_parser(
        "retime", help="the fastest traversal of a path within the actuators' ratings",
        description="Retime a geometric path (the actuated joints, or the task frame's "
        "pose with --task; a Stewart robot's platform pose by default) to the fastest "
        "traversal that keeps every actuator within its effort and rate ratings, from "
        "rest to rest (TOPP-RA on loopdyn's efforts along the path). The path's t column, "
        "if any, only orders its points.")
    rt.add_argument("robot", metavar="MODEL", help=MODEL_HELP)
    rt.add_argument("path", metavar="PATH.csv", help="the path: a trajectory file's "
                    "columns (t, the actuated joints or the task's pose); its rates, if "
                    "any, are not used")
    rt.add_argument("-o", "--output", required=True, metavar="TRAJ.csv",
                    help="the retimed trajectory: t, the coordinates, their rates and "
                    "accelerations (the trajectory files' derivative columns)")
    rt.add_argument("--rate", type=rate, default=100.0, help="output rate [Hz] (default "
                    "100; the last sample at the end of the motion)")
    rt.add_argument("--rating", metavar="NAME=EFFORT[:VELOCITY],...", help="the actuators' "
                    "ratings (joint side), in place of the model's")
    rt.add_argument("--max-rate", metavar="NAME=RATE,...", help="bounds on the path "
                    "coordinates' own rates (NAME an actuated joint, or x y z roll pitch "
                    "yaw of the task: m/s, and rad/s about the world axes)")
    rt.add_argument("--max-acceleration", metavar="NAME=ACC,...", help="bounds on the "
                    "path coordinates' own accelerations (the same names; m/s², rad/s²)")
    rt.add_argument("--start-speed", type=nonnegative, default=0.0, metavar="V",
                    help="the path's speed at its start, along its chord length (the sum of "
                    "the coordinates' steps: m/s, rad/s; default 0, from rest)")
    rt.add_argument("--end-speed", type=nonnegative, default=0.0, metavar="V",
                    help="the path's speed at its end (default 0, to rest)")
    rt.add_argument("--report", metavar="FILE.json", help="the sizing report of the "
                    "retimed motion (as inverse --report)")
    rt.add_argument("--quiet", action="store_true", help="no closing line")
    add_model_options(rt)
    rt.set_defaults(func=_cmd_retime)


def _cmd_retime(args: argparse.Namespace) -> int:
    from ..fileutil import write_atomic, write_together
    from ..io.coordinates import TASK_COLUMNS, write_coordinates
    from ..limits import mechanism_sizing, rated_mechanism, rating_option
    from ..mechanism.fast import inverse_trajectory_fast
    from ..mechanism.trajectory import read_coordinates
    from ..model.robot import ParallelRobot
    from ..retime import retime

    out = Path(args.output)
    inputs = [args.path, args.robot, getattr(args, "loops", None)]
    check_output(out, inputs)
    report = report_target(args, inputs)
    model = load_model(args)
    if isinstance(model, ParallelRobot):  # a Stewart robot: its platform's pose
        from ..api import load

        model = load(args.robot, task="platform")
    mech = rated_mechanism(model.mech, rating_option(args.rating, list(model.mech.actuated),
                                                     list(model.mech.actuated)))
    use, samples = read_coordinates(args.path, mech)
    asm = model.with_mechanism(use)
    rows = None if use.task is None else list(use.task_rows)
    names = list(use.actuated) if rows is None else [TASK_COLUMNS[i] for i in rows]
    res = retime(asm, samples.u, rate=args.rate, speeds=(args.start_speed, args.end_speed),
                 max_rates=_bounds(args.max_rate, names, "--max-rate"),
                 max_accelerations=_bounds(args.max_acceleration, names,
                                           "--max-acceleration"))
    with write_together():
        write_coordinates(out, res.t, res.u, res.ud, res.udd,
                          joints=tuple(use.actuated) if rows is None else None, rows=rows)
        if report is not None:
            inv = inverse_trajectory_fast(use, res.t, res.u, res.ud, res.udd,
                                          q_start=asm.q_home, idle_rtol=None)
            qd = inv.v[:, use.act_v]
            sizing = mechanism_sizing(use, res.t, inv.phi, qd, trajectory=str(out))
            write_atomic(report, sizing.to_json())
    say(args, f"wrote {shown(out)} ({len(res.t)} rows): the path traversed in "
        f"{res.duration:.6g} s within the ratings"
        + ("" if report is None else f" and {shown(Path(report))}"))
    return 0


def _bounds(text: str | None, names: list[str], option: str):
    """``NAME=VALUE,...`` as one bound per coordinate of the path (inf where not named).

    Raises:
        InputError: as :func:`loopdyn.cli.models.named_values`.
    """
    return named_values(text, names, option, default=float("inf"),
                        noun=f"a coordinate of the path ({', '.join(names)})",
                        expected="NAME=VALUE", positive="not a positive number")
