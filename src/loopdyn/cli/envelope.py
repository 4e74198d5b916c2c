"""``loopdyn envelope MODEL SPEC.toml -o DIR [--task FRAME[:MASK]]``: actuator
requirements and dynamic capability over a motion envelope (docs/ENVELOPE.md): a Stewart
platform's, a mechanism's task frame's, or a mechanism's actuated joints'.

``register(sub)`` adds the subcommand to the main parser. Parsing imports nothing heavy;
errors are ``LoopdynError`` and reach ``loopdyn.cli.main`` (one line, exit 2). Nothing
is written unless the whole run succeeds: the inputs are checked first, the folder is
made only then (and removed again if the run fails), and the files are written together.
"""

from __future__ import annotations

import argparse
import contextlib
from pathlib import Path

from ..defaults import SHIPPED
from ..errors import InputError
from .util import Progress, check_output_folder, say, whole

_jobs = whole(1, 256)


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``envelope`` to the subparsers ``sub``."""
    env = sub.add_parser(
        "envelope", help="actuator requirements and capability over a motion envelope",
        description="Over every pose of a datasheet motion envelope (excursions about "
        "home of a platform's or a task frame's degrees of freedom, or of a mechanism's "
        "actuated joints) and every velocity and acceleration within its ± bounds: the "
        "worst-case "
        "effort and rate of each actuator (exact at the sampled poses), the poses past a "
        "limit, the margin map, and the accelerations the effort ratings allow at each "
        "pose (dynamic capability, always computed). Writes DIR/requirements.csv, "
        "requirements.json, violations.csv, margins.csv, capability.csv, four PNG "
        "figures and report.html (self-contained).")
    env.add_argument("robot", metavar="MODEL", help=f"a shipped robot ({', '.join(SHIPPED)}),"
                     " a parametric .toml file, an assembly .json file, or any mechanism "
                     "(MJCF, URDF with loops, mechanism file)")
    env.add_argument("spec", metavar="SPEC.toml", help="the envelope (docs/ENVELOPE.md), or "
                     "a shipped example by name: flight-simulator-envelope")
    env.add_argument("-o", "--output", required=True, metavar="DIR", help="the folder to "
                     "write (made if missing; the folder that holds it must exist)")
    env.add_argument("--jobs", type=_jobs, default=None, metavar="N", help="worker "
                     "processes on this machine (default: the cores; 1: this process only)")
    env.add_argument("--dask", metavar="ADDRESS", help="run the tasks on the Dask cluster "
                     "whose scheduler is at ADDRESS (tcp://host:8786); needs "
                     "pip install 'loopdyn[dask]' here and on the workers")
    env.add_argument("--rating", metavar="NAME=EFFORT[:VELOCITY],...", help="the "
                     "actuators' ratings (NAME f1..f6 or the actuated joint), in place of "
                     "the SPEC's [limits] and the model's (URDF <limit effort velocity>, "
                     "MJCF forcerange)")
    env.add_argument("--task", metavar="FRAME[:MASK]", help="a task-space envelope of this "
                     "frame's masked degrees of freedom (a link, frame, MJCF body or site; "
                     "mask xyz, xyzrpy, ...); without it a mechanism's envelope is of its "
                     "actuated joints")
    env.add_argument("--loops", metavar="FILE.yaml", help="the loop closures of a URDF "
                     "(default: robot.yaml beside it)")
    env.add_argument("--quiet", action="store_true", help="no progress or closing line on "
                     "stderr (errors still)")
    env.set_defaults(func=_cmd_envelope)


def _cmd_envelope(args: argparse.Namespace) -> int:
    from ..envelope import default_jobs, read_spec, run_envelope, write_report
    from ..envelope.report import FILES
    from ..envelope.run import coordinates

    out = Path(args.output)
    check_output_folder(out)
    if args.dask is not None and args.jobs is not None:
        raise InputError(None, "--jobs", "does not apply with --dask (the cluster's workers "
                         "run the tasks)")
    spec = read_spec(args.spec, coordinates(args.robot, args.task, args.loops))
    for name in FILES:  # never overwrite an input
        target = out / name
        for given in (args.spec, args.robot, args.loops or args.robot):
            with contextlib.suppress(OSError):
                if target.exists() and Path(given).exists() and target.samefile(given):
                    raise InputError(target, None, f"is also an input ({given}); refusing "
                                     "to overwrite it")
    jobs = default_jobs() if args.jobs is None else args.jobs
    result = run_envelope(args.robot, spec, jobs=jobs, dask=args.dask,
                          progress=Progress("envelope", args.quiet, unit="poses"),
                          rating=args.rating, task=args.task, loops=args.loops)
    made = not out.exists()
    if made:
        out.mkdir()
    try:
        write_report(result, out)
    except BaseException:
        if made:
            with contextlib.suppress(OSError):
                out.rmdir()
        raise
    n, ok = len(result.status), int(result.reachable.sum())
    worst_f = _worst(result.actuators, "effort")
    worst_r = _worst(result.actuators, "rate")
    fu, ru = worst_f.units[0], worst_r.units[1]
    word = "force" if worst_f.prismatic else "torque"
    for a in result.actuators:  # the requirement of each actuator, one line each
        u_f, u_r = a.units
        say(args, f"{a.name}: effort {a.effort:.5g} {u_f}{_margin(a.effort_margin)}; "
            f"rate {a.rate:.4g} {u_r}{_margin(a.rate_margin)}")
    say(args, f"wrote {out}/ (report.html, requirements, margins, capability, violations): "
        f"{n} poses, {ok} reachable; worst actuator {word} {worst_f.effort:.5g} {fu} "
        f"({worst_f.name}{_margin(worst_f.effort_margin)}), speed {worst_r.rate:.4g} {ru} "
        f"({worst_r.name}{_margin(worst_r.rate_margin)}); {result.seconds:.3g} s on "
        f"{result.workers}")
    return 0


def _worst(actuators, what: str):
    """The actuator with the smallest margin (the largest value when unrated)."""
    import math

    def key(a):
        m = a.effort_margin if what == "effort" else a.rate_margin
        v = a.effort if what == "effort" else a.rate
        return (0, m) if math.isfinite(m) else (1, -v)
    return min(actuators, key=key)


def _margin(m: float) -> str:
    import math

    if not math.isfinite(m):
        return ", no rating"
    return f", {100 * m:.1f} % margin" if m >= 0 else f", {-100 * m:.1f} % over its rating"
