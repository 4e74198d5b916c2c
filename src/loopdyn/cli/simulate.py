"""``loopdyn simulate MODEL EFFORTS.csv -o TRAJ.csv``: the motion actuator efforts
produce (Eq. 12.32), for a version-1 robot or any mechanism.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..defaults import DEFAULT_MAX_CONDITION
from ..errors import InputError
from ..fileutil import write_together
from .models import MODEL_HELP, add_model_options, closed_form, load_model, unit_of
from .util import (
    MAX_SPEED,
    MAX_WRENCH,
    Progress,
    check_limits,
    check_output,
    condition_bound,
    late,
    number,
    output_times,
    positive,
    rate,
    relative_tolerance,
    report_limits,
    say,
    say_if_compiling,
    shown,
    vector,
    within,
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``simulate`` to the subparsers ``sub``."""
    wrench = within(MAX_WRENCH, "N or N m")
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
    sim.set_defaults(func=late(__name__, 'run'))


def run(args: argparse.Namespace) -> int:
    model = load_model(args)
    if not closed_form(model):
        return mechanism_simulate(args, model)
    import numpy as np

    from ..dynamics.parallel import PlatformState
    from ..io.csvfiles import read_efforts, write_trajectory
    from ..kinematics.ik import solve_legs
    from ..simulation import simulate
    from ..spatial import Pose

    out = Path(args.output)
    check_output(out, [args.efforts, args.robot])
    from .preview import save_simulation_plot  # viz: --plot
    from .util import plot_target
    plot = plot_target(args)  # viz: --plot
    efforts = read_efforts(args.efforts)
    robot = model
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
    say_if_compiling(args)
    result = simulate(robot, efforts, t_out=t_out, start=start, wrench=wrench,
                      integrator=args.integrator, rtol=args.rtol, atol=args.atol, dt=args.dt,
                      interpolation=args.interpolation, max_condition=args.max_condition,
                      progress=Progress("simulate", args.quiet, unit="‰"))
    if result.stopped is None:
        check_limits(args, robot, result.trajectory.t, efforts_at(efforts, result.trajectory.t,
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
    from ..simulation import effort_function

    return effort_function(efforts, interpolation).many(t)


def mechanism_simulate(args: argparse.Namespace, asm) -> int:
    """``loopdyn simulate MODEL EFFORTS.csv -o TRAJ.csv`` for a mechanism.

    EFFORTS.csv has ``t`` and one column per actuated joint (N or N m, before the
    gear: what ``loopdyn inverse MODEL`` writes). The run starts where the file's
    ``<joint>.q`` and ``<joint>.qd`` columns say at its first row (the start of the motion
    the efforts were computed for), or at home at rest without them. TRAJ.csv has ``t``,
    the actuated joints' values and their ``<joint>_d``, ``<joint>_dd``: a joint
    trajectory that ``loopdyn inverse MODEL`` reads back; with a task frame, its masked
    pose too (:func:`task_pose_columns`).
    """

    from ..errors import LoopdynError
    from ..io.csvfiles import read_columns
    from ..io.tables import _write_table
    from ..limits import mechanism_negative_ratings, mechanism_ratings, violations
    from ..mechanism.forward import start_state
    from ..mechanism.simulation import simulate_mechanism
    from .util import Progress, output_times

    out = Path(args.output)
    check_output(out, [args.efforts, args.robot, getattr(args, "loops", None)])
    if getattr(args, "plot", None) is not None:
        raise InputError(None, "--plot", "applies to a version-1 robot: a mechanism's "
                         "figure is inverse's (inverse --plot)")
    mech = asm.mech
    given_start = _task_start(args, asm)
    from ..mechanism import wrench_on

    wrench = wrench_on(mech, args.wrench, getattr(args, "wrench_frame", None))
    check_output(out, [mech.source])
    names, n_a = mech.actuated, len(mech.actuated)
    group = tuple(f"{n}.q" for n in names) + tuple(f"{n}.qd" for n in names)
    data, lines, started = read_columns(Path(args.efforts), ("t",) + names, group)
    if len(data) < 2:
        raise InputError(args.efforts, None, "at least two effort samples are needed")
    t, phi = data[:, 0], data[:, 1:1 + n_a]
    q0, v0 = asm.q_home, None
    if given_start is not None:  # --start / --start-twist: the task frame's
        q0, v0 = given_start
    elif started:
        try:
            q0, v0 = start_state(mech, asm.q_home, data[0, 1 + n_a:1 + 2 * n_a],
                                 data[0, 1 + 2 * n_a:])
        except LoopdynError as err:
            raise InputError(args.efforts, f"line {int(lines[0])}", "the start (the "
                             f"<joint>.q and <joint>.qd columns): {err}") from None
    res = simulate_mechanism(asm, q0, t, phi, v0=v0, t_out=output_times(t, args.rate),
                             integrator=args.integrator, rtol=args.rtol, atol=args.atol,
                             dt=args.dt, interpolation=args.interpolation,
                             max_condition=args.max_condition, wrench=wrench,
                             progress=Progress("simulate", args.quiet, unit="‰"))
    units = [unit_of(mech, j) for j in mech.act_j]
    if res.stopped is None:
        report_limits(args, violations(list(names), [u == "N" for u in units], res.t,
                                       res.phi * mech.gear, res.joint_rates,
                                       *mechanism_ratings(mech),
                                       mechanism_negative_ratings(mech)),
                      args.efforts)
    if len(res.t) and (res.stopped is None or args.keep_partial):
        header = ["t", *names, *(f"{n}_d" for n in names), *(f"{n}_dd" for n in names)]
        columns = [res.t[:, None], res.joints, res.joint_rates, res.joint_accelerations]
        if mech.task is not None and res.task is not None:  # the task frame's pose too
            header += task_pose_columns(mech)
            columns.append(res.task)
        _write_table(out, header, columns)
    if res.stopped is not None:
        raise res.stopped.at_source(args.efforts)
    say(args, f"wrote {shown(out)} ({len(res.t)} rows, {res.t[-1] - res.t[0]:g} s "
        "simulated); final " + ", ".join(f"{n} {number(x)}" for n, x in
                                         zip(names, res.joints[-1]))
        + f"; loop-closure error {res.closure_error:.2g}")
    return 0


def task_pose_columns(mech) -> list[str]:
    """The columns of a simulated motion's task pose: ``<frame>.x`` … ``<frame>.yaw``
    of the mask (named apart from a task trajectory's own columns, so that the file
    stays a joint trajectory ``inverse MODEL`` reads back)."""
    from ..io.csvfiles import POSE_COLUMNS

    return [f"{mech.task.frame}.{POSE_COLUMNS[1 + k]}" for k in mech.task_rows]


def _task_start(args: argparse.Namespace, asm):
    """(q, v) from ``--start X Y Z ROLL PITCH YAW`` and ``--start-twist WX WY WZ VX VY
    VZ`` for a mechanism with a task frame (the masked coordinates; a coordinate outside
    the mask must keep its home value, a rate outside it be zero), or None without
    them (the run then starts at home, or where the efforts file's first <joint>.q and
    <joint>.qd say).

    Raises:
        InputError: No task frame, a value the mask cannot set, a start the loops do not
            close at or where the task does not determine the motion.
    """
    import numpy as np

    from ..errors import LoopdynError
    from ..mechanism.forward import start_state
    from ..mechanism.kinematics import Scratch, task_pose

    start, twist = getattr(args, "start", None), getattr(args, "start_twist", None)
    if start is None and twist is None:
        return None
    option = "--start" if start is not None else "--start-twist"
    mech = asm.mech
    if mech.task is None:
        raise InputError(None, option, "sets the task frame's start: give --task FRAME")
    pose = task_pose(mech, Scratch.of(mech), asm.q_home)
    rows = np.asarray(mech.task_rows)
    free = [k for k in range(6) if k not in set(rows.tolist())]
    values = pose.copy() if start is None else np.asarray(start, dtype=float)
    rates = np.zeros(6) if twist is None else np.concatenate([twist[3:], twist[:3]])
    axes = ("x", "y", "z", "roll", "pitch", "yaw")
    for k in free:
        if abs(values[k] - pose[k]) > 1e-9 * max(1.0, abs(pose[k])):
            raise InputError(None, "--start", f"{axes[k]} is not a coordinate of the task "
                             f"({mech.task.frame}:{mech.task.mask}): it is the mechanism's "
                             f"own there (home {pose[k]:.6g})")
        if rates[k] != 0.0:
            raise InputError(None, "--start-twist", f"{('vx', 'vy', 'vz', 'wx', 'wy', 'wz')[k]}"
                             f" is not a rate of the task ({mech.task.frame}:"
                             f"{mech.task.mask}): leave it 0")
    try:
        return start_state(mech, asm.q_home, values[rows], rates[rows] if twist is not None
                           else None, task=True)
    except LoopdynError as err:
        raise InputError(None, option, str(err)) from None
