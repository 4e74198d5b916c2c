"""The ``loopdyn`` command line: ``inverse``, ``simulate``, ``export``, ``info`` (and
``preview``, ``rolling`` from their own modules).

``main(argv)`` returns the exit status: 0 on success, 2 on bad input (one line on
stderr naming the file and the row or time sample), 128 + the signal after SIGINT,
SIGTERM or SIGHUP (130, 143, 129). Parsing the arguments imports nothing heavy: each
command imports what it needs when it runs.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import os
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

from ._version import __version__
from .cli_mechanism import MODEL_HELP, RATING_HELP, add_model_options
from .cli_mechanism import register as register_mechanism
from .cli_util import (
    MAX_SPEED,
    MAX_WRENCH,
    Parser,
    Progress,
    catch_stop_signals,
    check_output,
    check_output_folder,
    condition_bound,
    ignore_stop_signals,
    interrupted_status,
    number,
    output_times,
    positive,
    rate,
    relative_tolerance,
    report_limits,
    restore_signals,
    say,
    shown,
    vector,
    within,
)
from .defaults import DEFAULT_MAX_CONDITION, SHIPPED
from .errors import InputError, Interrupted, LoopdynError, stop_received
from .fileutil import command_run, write_together


def _cmd_inverse(args: argparse.Namespace) -> int:
    from . import cli_mechanism

    if cli_mechanism.is_mechanism(args):
        return cli_mechanism.inverse(args)
    import numpy as np

    from .cli_preview import save_inverse_plot  # viz: --plot
    from .cli_util import plot_target
    from .fileutil import write_atomic
    from .platform_inverse import inverse_trajectory
    from .io.csvfiles import read_trajectory, write_efforts
    from .limits import (
        rate_robot,
        rating_option,
        stewart_friction,
        stewart_has_friction,
        stewart_sizing,
    )
    from .loading import load

    out = Path(args.output)
    check_output(out, [args.trajectory, args.robot])
    plot = plot_target(args)  # viz: --plot
    report = cli_mechanism.report_target(args, [args.trajectory, args.robot])
    traj = read_trajectory(args.trajectory)
    robot = load(args.robot)
    check_output(out, robot.description.files())  # not a leg URDF the robot is built from
    if report is not None:
        check_output(report, robot.description.files())
    names = [f"f{i + 1}" for i in range(len(robot.legs))]
    rate_robot(robot, rating_option(args.rating, names,
                                    [leg.joint_names[leg.k] for leg in robot.legs]))
    gear = cli_mechanism.gear_option(getattr(args, "gear", None), names,
                                     [leg.joint_names[leg.k] for leg in robot.legs])
    if getattr(args, "wrench_frame", None) is not None:
        raise InputError(None, "--wrench-frame", "applies to a mechanism: a version-1 "
                         "robot's wrench acts at its platform's mass centre")
    if getattr(args, "weights", None) is not None:
        raise InputError(None, "--weights", "applies to redundant actuation: a Stewart "
                         "platform's legs drive its degrees of freedom one each (the "
                         "efforts are unique)")
    wrench = None if args.wrench is None else np.array(args.wrench, dtype=float)
    _say_if_compiling(args, len(traj))
    passive = stewart_has_friction(robot)[1]  # needs every leg joint's values
    result = inverse_trajectory(robot, traj, wrench=wrench, method=args.method,
                                max_condition=args.max_condition,
                                progress=Progress("inverse", args.quiet),
                                keep_theta=plot is not None or passive,
                                condition=args.report_condition or plot is not None)
    extra = {"cond": result.condition} if args.report_condition else None
    friction = stewart_friction(robot, result.qd, result.theta if passive else None)
    total = result.efforts  # what the actuators supply: rigid-body efforts + friction
    if friction is not None:
        total = result.efforts + friction
        extra = (extra or {}) | {f"{n}.friction": friction[:, i] for i, n in enumerate(names)}
    _check_limits(args, robot, result.t, total, result.qd, traj.source)
    sizing = stewart_sizing(robot, result.t, result.efforts, result.qd, friction, gear=gear,
                            trajectory=str(traj.source))  # for the closing line too
    with write_together():  # the efforts, the report and the figure, or none of them
        write_efforts(out, result.t, result.efforts, result.q, result.qd, extra)
        if report is not None:
            write_atomic(report, sizing.to_json())
        save_inverse_plot(plot, result, robot, traj, sizing=sizing,
                          efforts=total)  # viz: --plot
    peak = np.abs(total).max(axis=0)
    units = ["N" if leg.prismatic[leg.k] else "N m" for leg in robot.legs]
    also = [str(p) for p in (plot, report) if p is not None]
    say(args, f"wrote {shown(out)} ({len(result.t)} rows, t {result.t[0]:g} to {result.t[-1]:g} s)"
        + "".join(f" and {shown(p)}" for p in also)
        + ("; peak |effort|: " if friction is None else "; peak |effort + friction|: ")
        + ", ".join(f"f{i + 1} {number(f)} {u}" for i, (f, u) in enumerate(zip(peak, units)))
        + ("" if sizing.worst() is None else f"; {sizing.summary()}"))
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    from . import cli_mechanism

    if cli_mechanism.is_mechanism(args):
        return cli_mechanism.simulate(args)
    import numpy as np

    from .dynamics.parallel import PlatformState
    from .io.csvfiles import read_efforts, write_trajectory
    from .kinematics.ik import solve_legs
    from .loading import load
    from .simulation import simulate
    from .spatial import Pose

    out = Path(args.output)
    check_output(out, [args.efforts, args.robot])
    from .cli_preview import save_simulation_plot  # viz: --plot
    from .cli_util import plot_target
    plot = plot_target(args)  # viz: --plot
    efforts = read_efforts(args.efforts)
    robot = load(args.robot)
    check_output(out, robot.description.files())
    start = None
    if args.start is not None or args.start_twist is not None:
        pose = robot.home if args.start is None else Pose.from_xyz_rpy(args.start[:3],
                                                                      args.start[3:])
        solve_legs(robot, pose, t=float(efforts.t[0]))  # refuses an unreachable start
        twist = np.zeros(6) if args.start_twist is None else np.array(args.start_twist)
        start = PlatformState(pose, twist[:3], twist[3:], np.zeros(3), np.zeros(3))
    t_out = output_times(efforts.t, args.rate)
    if getattr(args, "wrench_frame", None) is not None:
        raise InputError(None, "--wrench-frame", "applies to a mechanism: a version-1 "
                         "robot's wrench acts at its platform's mass centre")
    wrench = None if args.wrench is None else np.array(args.wrench, dtype=float)
    _say_if_compiling(args)
    result = simulate(robot, efforts, t_out=t_out, start=start, wrench=wrench,
                      integrator=args.integrator, rtol=args.rtol, atol=args.atol, dt=args.dt,
                      interpolation=args.interpolation, max_condition=args.max_condition,
                      progress=Progress("simulate", args.quiet, unit="‰"))
    if result.stopped is None:
        _check_limits(args, robot, result.trajectory.t, efforts_at(efforts, result.trajectory.t,
                                                                   args.interpolation),
                      result.qd, efforts.source)
    if result.trajectory is not None and (result.stopped is None or args.keep_partial):
        extra = {f"q{i + 1}": result.q[:, i] for i in range(6)}
        extra |= {f"qd{i + 1}": result.qd[:, i] for i in range(6)}
        with write_together():  # the trajectory and the figure, or neither
            write_trajectory(out, result.trajectory, extra)
            save_simulation_plot(plot, result, robot, efforts)  # viz: --plot
    if result.stopped is not None:
        raise result.stopped.at_source(efforts.source)
    traj = result.trajectory
    say(args, f"wrote {shown(out)} ({len(traj.t)} rows, {traj.t[-1] - traj.t[0]:g} s simulated)"
        + ("" if plot is None else f" and {plot}") + f"; final pose xyz {vector(traj.xyz[-1])} "
        f"m, rpy {vector(traj.rpy[-1])} rad; loop-closure error {result.closure_error:.2g}")
    return 0


def efforts_at(efforts, t, interpolation: str):
    """The efforts a simulation applied, at its output times."""
    from .simulation import effort_function

    return effort_function(efforts, interpolation).many(t)


def _check_limits(args: argparse.Namespace, robot, t, efforts, rates, source) -> None:
    """Efforts and rates against the actuators' ratings: a warning line, or with
    ``--strict`` a refusal naming the first time (nothing is written)."""
    from .limits import limit_violations

    report_limits(args, limit_violations(robot, t, efforts, rates), source)


def _cmd_export(args: argparse.Namespace) -> int:
    if getattr(args, "format", "assembly") == "mjcf":  # any MODEL, as MJCF for MuJoCo
        from .cli_mechanism import export_mjcf

        return export_mjcf(args)
    for option in ("task", "loops"):
        if getattr(args, option, None):
            raise InputError(None, f"--{option}", "applies to --format mjcf only (the "
                             "assembly format exports a version-1 ROBOT)")
    from .description.assembly import leg_file_names, write_assembly
    from .loading import load

    out = Path(args.output)
    check_output_folder(out)
    robot = load(args.robot)  # validates everything before anything is written
    files = [args.robot] + robot.description.files()
    targets = [out / "assembly.json"] + [out / "legs" / n for n in leg_file_names(
        robot.description)]
    for target in targets:
        if target.exists():
            check_output(target, files)  # not the input assembly or one of its URDFs
    made = [d for d in (out, out / "legs") if not d.exists()]
    try:
        with write_together():  # the assembly and its URDFs, or none of them
            path = write_assembly(robot.description, out)
    except BaseException:
        for folder in reversed(made):  # and no folder of its own left behind
            with contextlib.suppress(OSError):
                folder.rmdir()
        raise
    say(args, f"wrote {path} and {len(robot.legs)} leg URDFs in {path.parent / 'legs'}")
    return 0


def _cmd_info(args: argparse.Namespace) -> int:
    from . import cli_mechanism

    if cli_mechanism.is_mechanism(args):
        return cli_mechanism.info(args)
    from .loading import load

    robot = load(args.robot)
    print(robot_summary(robot))
    return 0


def robot_summary(robot: object) -> str:
    """The text of ``loopdyn info``."""
    import numpy as np

    from .kinematics.jacobians import jacobians, scaled_condition
    from .model.robot import ParallelRobot

    assert isinstance(robot, ParallelRobot)
    legs = robot.legs
    n_links = 2 + 5 * len(legs)  # base, platform, five links between six joints per leg
    n_joints = 6 * len(legs)
    loops = n_joints - n_links + 1  # Eq. 12.9
    dof = 6 * (n_links - 1) - 5 * n_joints  # Grübler-Kutzbach, one-dof joints
    leg_mass = sum(float(sum(leg.model.inertias[j].mass for j in range(1, 6))) for leg in legs)
    jac = jacobians(robot, robot.q_home)
    cond_T, cond_legs = scaled_condition(robot, jac, robot.length)
    lines = [
        f"robot: {robot.name}  ({robot.description.source})",
        f"gravity: {np.round(robot.gravity, 6).tolist()} m/s^2",
        f"home: xyz {np.round(robot.home.p, 6).tolist()} m, "
        f"rpy {np.round(robot.home.rpy, 6).tolist()} rad",
        f"bodies: {n_links} (base, platform, {n_links - 2} leg links)",
        f"joints: {n_joints} one-dof joints ({len(legs)} actuated)",
    ]
    for j, leg in enumerate(legs):
        parts = []
        for i, (name, kind) in enumerate(zip(leg.joint_names, leg.joint_kinds)):
            parts.append(f"{name} ({kind}{', actuated' if i == leg.k else ''})")
        lines.append(f"  leg {j + 1} {leg.name}: " + ", ".join(parts))
    lines += [
        f"independent loops (Euler, Eq. 12.9): j - l + 1 = {n_joints} - {n_links} + 1 = {loops}",
        f"dof (Gruebler-Kutzbach): 6(l - 1) - 5j = 6*{n_links - 1} - 5*{n_joints} = {dof}",
        f"mass: {robot.mass + leg_mass:.6g} kg moving (platform {robot.mass:.6g} kg, "
        f"legs {leg_mass:.6g} kg)",
        f"conditioning at home (2-norm, dimensionless with length {robot.length:.4g} m): "
        f"T {cond_T:.4g}, leg Jacobians {cond_legs.min():.4g} to {cond_legs.max():.4g}",
    ]
    return "\n".join(lines)


def _command(name: str):
    """The command function ``name`` of this module, looked up when it runs (the parser
    is built once per process; a test may replace a command)."""
    def run(args: argparse.Namespace) -> int:
        return globals()[name](args)
    return run


@functools.cache
def build_parser() -> argparse.ArgumentParser:
    robot_help = (f"a shipped robot ({', '.join(SHIPPED)}), a parametric .toml file or an "
                  "assembly .json file")
    p = Parser(prog="loopdyn", description="Dynamics of parallel robots "
                                "(Angeles, ch. 12) on Pinocchio.")
    p.add_argument("--version", action="version", version=f"loopdyn {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    inv = sub.add_parser("inverse", help="actuator efforts along a trajectory (Eq. 12.31)")
    inv.add_argument("robot", metavar="MODEL", help=MODEL_HELP)
    inv.add_argument("trajectory", metavar="TRAJ.csv", help="trajectory CSV: the platform pose, or a mechanism's actuated joints or task frame")
    inv.add_argument("-o", "--output", required=True, metavar="EFFORTS.csv")
    wrench = within(MAX_WRENCH, "N or N m")
    inv.add_argument("--wrench", nargs=6, type=wrench, metavar=("FX", "FY", "FZ", "MX", "MY",
                     "MZ"), help="constant external wrench at the platform mass center, "
                     "world axes [N, N m]; for a mechanism at the mass centre of the body "
                     "that carries the task frame (or --wrench-frame)")
    inv.add_argument("--wrench-frame", metavar="FRAME", help="mechanisms: the frame (link, "
                     "MJCF body or site) whose body --wrench acts on (default: the task "
                     "frame)")
    inv.add_argument("--method", choices=("textbook", "recursive"), default="recursive",
                     help="recursive (default): batched RNEA per leg, or the compiled "
                     "mechanism engine; textbook: Eqs. 12.27-12.31 sample by sample, or "
                     "the mechanism reference (the reference)")
    inv.add_argument("--max-condition", type=condition_bound, default=DEFAULT_MAX_CONDITION,
                     help="refuse poses whose scaled condition number exceeds this "
                     f"(default {DEFAULT_MAX_CONDITION:g})")
    inv.add_argument("--strict", action="store_true", help="an effort or rate beyond the "
                     "actuators' URDF <limit effort/velocity> is an error (exit 2), not a "
                     "warning")
    inv.add_argument("--rating", metavar="NAME=EFFORT[:VELOCITY],...", help=RATING_HELP)
    inv.add_argument("--report-condition", action="store_true", help="add a column `cond`: "
                     "the scaled condition number of T at each sample")
    inv.add_argument("--report", metavar="FILE.json", help="also write the actuators' "
                     "sizing figures (peak and RMS effort, peak rate, power, energy, motor "
                     "side, margins to the ratings, first exceedance; docs/REPORT.md) and "
                     "name the worst margin in the closing line")
    inv.add_argument("--gear", metavar="RATIO|NAME=RATIO,...", help="version-1 robots: the "
                     "gear or screw ratio of the actuators for the report's motor side "
                     "(motor torque = effort / ratio, motor speed = rate x ratio; a screw "
                     "of lead l m: 2*pi/l; default: the URDF <transmission> "
                     "mechanicalReduction, else 1); a mechanism's is its model's")
    inv.add_argument("--quiet", action="store_true", help="no progress or closing line on "
                     "stderr (errors still)")
    inv.add_argument("--plot", metavar="FILE.png", help="also draw efforts, actuated joint "
                     "travel and platform pose against time to this PNG")  # viz
    add_model_options(inv)
    inv.add_argument("--weights", metavar="NAME=W,...", help="redundant actuation: weights "
                     "of the least-norm efforts (default 1 each)")
    inv.set_defaults(func=_command("_cmd_inverse"))

    sim = sub.add_parser("simulate", help="the motion actuator efforts produce (Eq. 12.32)")
    sim.add_argument("robot", metavar="MODEL", help=MODEL_HELP)
    sim.add_argument("efforts", metavar="EFFORTS.csv", help="efforts CSV: t, f1, ..., f6 "
                     "(a mechanism: t and one column per actuated joint)")
    sim.add_argument("-o", "--output", required=True, metavar="TRAJ.csv")
    sim.add_argument("--start", nargs=6, type=within(1e3, "m or rad"),
                     metavar=("X", "Y", "Z", "ROLL", "PITCH",
                     "YAW"), help="start pose (default: home)")
    sim.add_argument("--start-twist", nargs=6, type=within(MAX_SPEED, "rad/s or m/s"),
                     metavar=("WX", "WY", "WZ", "VX",
                     "VY", "VZ"), help="start angular velocity and dp/dt, world axes "
                     "(default: at rest)")
    sim.add_argument("--wrench", nargs=6, type=wrench, metavar=("FX", "FY", "FZ", "MX", "MY",
                     "MZ"), help="constant external wrench at the platform mass center; for "
                     "a mechanism at the mass centre of the body that carries the task frame "
                     "(or --wrench-frame)")
    sim.add_argument("--wrench-frame", metavar="FRAME", help="mechanisms: the frame whose "
                     "body --wrench acts on (default: the task frame)")
    sim.add_argument("--integrator", choices=("dop853", "rk45", "radau", "rk4"),
                     default="dop853", help="adaptive dop853 (default), rk45, radau, or "
                     "fixed-step rk4")
    sim.add_argument("--rtol", type=relative_tolerance, default=1e-9,
                     help="adaptive: relative tolerance")
    sim.add_argument("--atol", type=positive, default=1e-11, help="adaptive: absolute tolerance")
    sim.add_argument("--dt", type=positive, default=1e-3, help="rk4: step [s] (default 1e-3)")
    sim.add_argument("--rate", type=rate, help="output rate [Hz] (default: at the effort "
                     "sample times)")
    sim.add_argument("--interpolation", choices=("cubic", "linear"), default="cubic",
                     help="efforts between samples: cubic spline (default) or linear")
    sim.add_argument("--max-condition", type=condition_bound, default=DEFAULT_MAX_CONDITION,
                     help="stop when the scaled condition number reaches this")
    sim.add_argument("--strict", action="store_true", help="an effort or rate beyond the "
                     "actuators' URDF <limit effort/velocity> is an error (exit 2), not a "
                     "warning")
    sim.add_argument("--keep-partial", action="store_true", help="when an event stops the "
                     "run, write the trajectory up to it (the exit status is still 2)")
    sim.add_argument("--quiet", action="store_true", help="no progress or closing line on "
                     "stderr (errors still)")
    sim.add_argument("--plot", metavar="FILE.png", help="also draw efforts, actuated joint "
                     "travel and platform pose against time to this PNG")  # viz
    add_model_options(sim)
    sim.set_defaults(func=_command("_cmd_simulate"))

    exp = sub.add_parser("export", help="write the assembly file and leg URDFs, or "
                         "(--format mjcf) any model as MJCF for MuJoCo")
    exp.add_argument("robot", metavar="MODEL", help=f"{robot_help}; with --format mjcf "
                     f"any MODEL: {MODEL_HELP}")
    exp.add_argument("-o", "--output", required=True, metavar="DIR", help="the folder to "
                     "write (made if missing; the folder that holds it must exist)")
    exp.add_argument("--format", choices=("assembly", "mjcf"), default="assembly",
                     help="assembly (default): DIR/assembly.json and DIR/legs/*.urdf; mjcf: "
                     "DIR/<name>.xml, closures as equalities, the actuated joints as "
                     "motors, at the assembled home (keyframe 'home')")
    add_model_options(exp)
    exp.add_argument("--quiet", action="store_true", help="no closing line on stderr")
    exp.set_defaults(func=_command("_cmd_export"))

    info = sub.add_parser("info", help="bodies, joints, loops, dof, mass, conditioning")
    info.add_argument("robot", metavar="MODEL", help=MODEL_HELP)
    add_model_options(info)
    info.set_defaults(func=_command("_cmd_info"))
    register_mechanism(sub)  # loopdyn assemble
    from .cli_preview import register as register_preview  # viz: loopdyn preview
    register_preview(sub)
    from .cli_rolling import register as register_rolling  # loopdyn rolling
    register_rolling(sub)
    from .cli_envelope import register as register_envelope  # loopdyn envelope
    register_envelope(sub)
    _add_debug(p)
    return p


def _add_debug(parser: argparse.ArgumentParser) -> None:
    """``--debug`` on every command (after its name, where users type options)."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    for action in subs:
        for child in set(action.choices.values()):
            _add_debug(child)
    if not subs:
        parser.add_argument("--debug", action="store_true", help="show the traceback of an "
                            "unexpected error (also: environment LOOPDYN_DEBUG=1)")


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"loopdyn: warning: {message}", file=sys.stderr)


def _say_if_compiling(args: argparse.Namespace, samples: int | None = None) -> None:
    """Say on stderr that the kernels are about to be compiled, the first time after
    installing (whether or not stderr is a terminal: a silent minute looks like a hang);
    called once the inputs are read, so that a bad file still gets its one line. An
    inverse run of ``samples`` samples that the kernels built ahead of time serve
    compiles nothing (:mod:`loopdyn.dynamics.compiled`)."""
    if getattr(args, "quiet", False):
        return
    from .dynamics import aot, compiled

    built = compiled.aot_module() is not None  # the kernels built at install
    if args.command == "inverse" and built and samples is not None:
        if samples <= compiled.AOT_SAMPLES:
            return  # nothing to compile, and numba not even imported
        built = False  # a long run: the JIT's threads
    from .dynamics.kernels import cache_missing

    if cache_missing(args.command, served=aot.EXPORTED if built else ()):
        say(args, "compiling the numerical kernels (first run after installing; the "
            "next runs load them from the cache)")


def main(argv: Sequence[str] | None = None, *, exiting: bool = False) -> int:
    """Run one command; return its exit status. ``exiting``: the process ends after
    this (the console script): a stop signal from now on is ignored rather than the
    caller's handlers put back, since the outputs are complete.

    Each call is a run of its own (:func:`loopdyn.fileutil.command_run`): the outputs it
    names on a stop signal and what it read from stdin are its own, its warnings are
    shown even where an earlier call showed the same one, and the stop-signal handlers
    and warning settings of the caller are put back when it returns."""
    old_handlers = catch_stop_signals()
    try:
        with command_run():
            try:
                with warnings.catch_warnings():  # the caller's filters and showwarning
                    return _run(argv)
            except KeyboardInterrupt as err:  # a stop as the run ends: still this run's
                return interrupted_status(err)
    finally:
        if exiting:
            ignore_stop_signals()
        else:
            restore_signals(old_handlers)


def _run(argv: Sequence[str] | None) -> int:
    """:func:`main`'s command, with every error turned into its one line and status."""
    args = None
    try:
        try:
            args = build_parser().parse_args(argv)
        except SystemExit as done:  # --help, --version, or an argument error (one line)
            return done.code if isinstance(done.code, int) else 2
        warnings.showwarning = _show_warning
        return int(args.func(args))
    except Exception as err:
        if stop_received():  # the error is the stop's, turned into another by a library
            return interrupted_status(Interrupted(stop_received()))
        return _error_status(err, args)
    except KeyboardInterrupt as err:  # SIGINT, SIGTERM, SIGHUP (Interrupted)
        return interrupted_status(err)


def _error_status(err: Exception, args: argparse.Namespace | None) -> int:
    """The one line and exit status of an error that ended a command: 2 for bad input
    (loopdyn's own errors, a file the system would not give us), 1 for a defect."""
    debug = getattr(args, "debug", False)
    if isinstance(err, LoopdynError):
        text = " ".join(str(err).split())
        print(f"loopdyn: {text}", file=sys.stderr)
        return 2
    if isinstance(err, OSError):  # a file named by the user that the system would not give
        if debug:
            raise err
        name = f"{err.filename}: " if err.filename is not None else ""
        print(f"loopdyn: {name}{err.strerror or err}", file=sys.stderr)
        return 2
    if debug or os.environ.get("LOOPDYN_DEBUG", "") not in ("", "0"):
        raise err
    text = " ".join(f"{type(err).__name__}: {err}".split())[:500]
    print(f"loopdyn: internal error (a defect of loopdyn, please report it): {text}; "
          "run again with --debug for the traceback", file=sys.stderr)
    return 1
