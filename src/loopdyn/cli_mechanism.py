"""The command line for general mechanisms: ``inverse`` and ``info`` on any MODEL
(MJCF, URDF with loop closures, a mechanism file), and ``assemble``.

:mod:`loopdyn.cli` hands a MODEL that is not a version-1 robot description (or that
comes with ``--task`` / ``--loops``) to the functions here. Nothing heavy is imported
until a command runs.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .cli_util import check_output, check_output_folder, number, report_limits, say, shown
from .errors import InputError

RATING_HELP = ("NAME=EFFORT[:VELOCITY],...: the actuators' ratings, joint side [N or N m; "
               "m/s or rad/s] (NAME an efforts column or its actuated joint), in place of "
               "the model's (URDF <limit effort velocity>, MJCF forcerange)")
MODEL_HELP = ("an MJCF file (.xml), a URDF with loop closures (robot.yaml beside it, or "
              "--loops), a mechanism file (.json), or a shipped robot, .toml or assembly")


def add_model_options(p: argparse.ArgumentParser) -> None:
    """``--task`` and ``--loops``, for every command that takes a MODEL."""
    p.add_argument("--task", metavar="FRAME[:MASK]", help="the task frame (a link, frame, "
                   "MJCF body or site) and its mask (xyz, xy, xyzrpy, ...): the trajectory "
                   "gives its pose")
    p.add_argument("--loops", metavar="FILE.yaml", help="the loop closures of a URDF, in "
                   "the convention of example-parallel-robots (default: robot.yaml beside "
                   "the URDF)")


def is_mechanism(args: argparse.Namespace) -> bool:
    """Whether MODEL goes to the general mechanism core."""
    from .loading import model_kind

    return bool(getattr(args, "task", None) or getattr(args, "loops", None)) or model_kind(
        args.robot, getattr(args, "loops", None)) != "robot"


def _load(args: argparse.Namespace):
    from .mechanism.loading import load_mechanism, parse_task

    task = parse_task(args.task) if getattr(args, "task", None) else None
    return load_mechanism(args.robot, loops=getattr(args, "loops", None), task=task)


def _say_if_compiling(args: argparse.Namespace, mech, samples: int) -> None:
    """Say on stderr that the compiled mechanism engine is about to be compiled (a first
    run after installing that the kernels built at install do not serve: some 40 s
    here), unless ``--quiet``."""
    if getattr(args, "quiet", False):
        return
    from .dynamics import compiled
    from .mechanism.fast import can_run_fast, kernels

    if not can_run_fast(mech) or not compiled.is_jit(kernels(samples).chain):
        return
    from .dynamics.kernels import not_cached
    from .mechanism import tree_kernels

    if not_cached([tree_kernels.chain, tree_kernels.efforts]):
        say(args, "compiling the mechanism kernels (first run after installing, about a "
            "minute; the next runs load them from the cache)")


def _weights(text: str | None, actuated: tuple[str, ...]):
    if text is None:
        return None
    import numpy as np

    from .errors import did_you_mean

    w = np.ones(len(actuated))
    for part in text.split(","):
        name, _, value = part.partition("=")
        name = name.strip()
        if name not in actuated:
            raise InputError(None, "--weights", f"'{name}' is not an actuated joint"
                             + did_you_mean(name, actuated))
        try:
            w[actuated.index(name)] = float(value)
        except ValueError:
            raise InputError(None, "--weights", f"{part!r}: expected name=weight") from None
        if not (np.isfinite(w[actuated.index(name)]) and w[actuated.index(name)] > 0):
            raise InputError(None, "--weights", f"{part!r}: a weight is positive and finite")
    return w


def _samples(path: str, mech):
    """The trajectory's independent coordinates for ``mech``: (mechanism to use, samples
    with derivatives) (:func:`loopdyn.mechanism.trajectory.read_coordinates`)."""
    from .mechanism.trajectory import read_coordinates

    return read_coordinates(path, mech)


def report_target(args: argparse.Namespace, inputs: list) -> Path | None:
    """The ``--report`` file of ``args``, checked before the run (None without it): not
    an input, not the efforts file or the figure, in an existing folder.

    Raises:
        InputError: A missing folder, a folder, an input, the same file as another output.
    """
    name = getattr(args, "report", None)
    if name is None:
        return None
    if str(name) == "-" and str(args.output) == "-":
        raise InputError(None, "--report", "the efforts go to stdout (-o -): write the "
                         "report to a file")
    check_output(name, inputs)
    path = Path(name)
    if str(name) != "-":
        for option, other in (("-o", args.output), ("--plot", getattr(args, "plot", None))):
            if other is not None and str(other) != "-" and \
                    Path(other).resolve() == path.resolve():
                raise InputError(path, None, f"--report names the same file as {option}")
    return path


def gear_option(text: str | None, names: list[str], joints: list[str]):
    """``--gear``: one ratio for every actuator, or ``NAME=RATIO,...`` (NAME an efforts
    column such as ``f3`` or the actuated joint's name; the others keep theirs); None
    without the option.

    Raises:
        InputError: Not a number, zero or not finite, an unknown name.
    """
    if text is None:
        return None
    import math

    import numpy as np

    from .limits import actuator_index

    def ratio(part: str) -> float:
        try:
            value = float(part)
        except ValueError:
            raise InputError(None, "--gear", f"{part!r}: expected a ratio or "
                             "NAME=RATIO,...") from None
        if not math.isfinite(value) or value == 0.0:
            raise InputError(None, "--gear", f"{part!r}: a ratio is finite and non-zero")
        return value

    if "=" not in text:
        return np.full(len(names), ratio(text.strip()))
    out = np.full(len(names), np.nan)
    for part in text.split(","):
        name, _, value = part.partition("=")
        out[actuator_index(name.strip(), names, joints, "--gear")] = ratio(value.strip())
    return out  # NaN: that actuator's own ratio


def inverse(args: argparse.Namespace) -> int:
    """``loopdyn inverse MODEL TRAJ.csv -o EFFORTS.csv`` for a mechanism.

    EFFORTS.csv: ``t``, the actuators' efforts φ (actuator side: MJCF joint effort =
    gear × φ), ``<name>.q``, ``<name>.qd``, and when the model has Coulomb friction the
    term apart that overcomes it, ``<name>.friction`` (:func:`loopdyn.limits.
    mechanism_friction`). ``--report`` and ``--plot`` are of φ + friction.
    """
    import numpy as np

    from .cli_util import plot_target
    from .fileutil import write_atomic, write_together
    from .io.csvfiles import write_joint_efforts
    from .limits import (
        mechanism_friction,
        mechanism_ratings,
        mechanism_sizing,
        rated_mechanism,
        rating_option,
        violations,
    )
    from .mechanism import wrench_on
    from .mechanism.dynamics import inverse_trajectory
    from .mechanism.fast import inverse_trajectory_fast
    from .mechanism.kinematics import joint_values

    out = Path(args.output)
    inputs = [args.trajectory, args.robot, getattr(args, "loops", None)]
    check_output(out, inputs)
    plot = plot_target(args)
    report = report_target(args, inputs)
    if getattr(args, "gear", None) is not None:
        raise InputError(None, "--gear", "applies to a version-1 robot: a mechanism's gear "
                         "is its model's (MJCF actuator gear, the mechanism file's gear)")
    asm = _load(args)
    mech = rated_mechanism(asm.mech, rating_option(getattr(args, "rating", None),
                                                   list(asm.mech.actuated),
                                                   list(asm.mech.actuated)))
    check_output(out, [mech.source])
    if report is not None:
        check_output(report, [mech.source])
    weights = _weights(getattr(args, "weights", None), mech.actuated)
    wrench = wrench_on(mech, args.wrench, getattr(args, "wrench_frame", None))
    use, s = _samples(args.trajectory, mech)
    if weights is not None and not (use.task is not None
                                    and len(use.actuated) > len(use.task_rows)):
        raise InputError(None, "--weights", "applies to redundant actuation (more actuators "
                         "than independent coordinates): here the efforts are unique")
    if args.method == "textbook":  # the reference, sample by sample (Sect. 12.2)
        engine = inverse_trajectory
    else:
        _say_if_compiling(args, use, len(s.t))
        engine = inverse_trajectory_fast
    res = engine(use, s.t, s.u, s.ud, s.udd, q_start=asm.q_home, weights=weights,
                 max_condition=args.max_condition, wrench=wrench, source=s.source)
    q = np.array([joint_values(mech, qq) for qq in res.q])
    qd = res.v[:, mech.act_v]
    units = [_unit(mech, j) for j in mech.act_j]
    friction = mechanism_friction(use, res.q, res.v, weights=weights)
    total = res.phi if friction is None else res.phi + friction

    # the joints' ratings (URDF <limit effort velocity>, MJCF forcerange x gear) against
    # the joint efforts (gear x actuator effort, friction included) and rates
    report_limits(args, violations(list(mech.actuated), [u == "N" for u in units], res.t,
                                   total * mech.gear, qd, *mechanism_ratings(mech)),
                  s.source)
    sizing = mechanism_sizing(mech, res.t, res.phi, qd, friction,
                              prismatic=[u == "N" for u in units],
                              trajectory=str(s.source))  # for the closing line too
    geared = bool(np.any(np.asarray(mech.gear) != 1.0))
    with write_together():  # the efforts, the report and the figure, or none of them
        write_joint_efforts(out, res.t, mech.actuated, res.phi, q, qd, friction=friction,
                            joint=res.phi * mech.gear if geared else None,
                            extra={"cond": res.condition} if args.report_condition else None)
        if report is not None:
            write_atomic(report, sizing.to_json())
        if plot is not None:
            from .viz.plots import figure_actuators, save_png

            save_png(figure_actuators(sizing, res.t, total * mech.gear, qd, q,
                                      title=f"{mech.name}: inverse dynamics"), plot)
    peak = np.abs(total).max(axis=0)
    also = [str(p) for p in (plot, report) if p is not None]
    say(args, f"wrote {shown(out)} ({len(res.t)} rows, t {res.t[0]:g} to {res.t[-1]:g} s)"
        + "".join(f" and {shown(p)}" for p in also)
        + ("; redundant actuation: the least-norm efforts" if res.redundant else "")
        + ("; efforts actuator side (MuJoCo's ctrl of a motor), the joints' (gear × effort) "
           "in <name>.joint" if geared else "")
        + ("; peak |effort|: " if friction is None else "; peak |effort + friction|: ")
        + ", ".join(f"{n} {number(f)} {u}" for n, f, u in zip(mech.actuated, peak, units))
        + ("" if sizing.worst() is None else f"; {sizing.summary()}"))
    return 0


def simulate(args: argparse.Namespace) -> int:
    """``loopdyn simulate MODEL EFFORTS.csv -o TRAJ.csv`` for a mechanism.

    EFFORTS.csv has ``t`` and one column per actuated joint (N or N m, before the
    gear: what ``loopdyn inverse MODEL`` writes). The run starts where the file's
    ``<joint>.q`` and ``<joint>.qd`` columns say at its first row (the start of the motion
    the efforts were computed for), or at home at rest without them. TRAJ.csv has ``t``,
    the actuated joints' values and their ``<joint>_d``, ``<joint>_dd``: a joint
    trajectory that ``loopdyn inverse MODEL`` reads back; with a task frame, its masked
    pose too (:func:`task_pose_columns`).
    """
    import numpy as np

    from .cli_util import Progress, output_times
    from .errors import LoopdynError
    from .io.csvfiles import _write_table, read_columns
    from .limits import violations
    from .mechanism.forward import simulate_mechanism, start_state

    out = Path(args.output)
    check_output(out, [args.efforts, args.robot, getattr(args, "loops", None)])
    if getattr(args, "plot", None) is not None:
        raise InputError(None, "--plot", "applies to a version-1 robot: a mechanism's "
                         "figure is inverse's (inverse --plot)")
    asm = _load(args)
    mech = asm.mech
    given_start = _task_start(args, asm)
    from .mechanism import wrench_on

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
    units = [_unit(mech, j) for j in mech.act_j]
    if res.stopped is None:
        report_limits(args, violations(list(names), [u == "N" for u in units], res.t,
                                       res.phi * mech.gear, res.joint_rates,
                                       np.asarray(mech.model.effortLimit)[mech.act_v],
                                       np.asarray(mech.model.velocityLimit)[mech.act_v]),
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
    from .io.csvfiles import POSE_COLUMNS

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

    from .errors import LoopdynError
    from .mechanism.forward import start_state
    from .mechanism.kinematics import Scratch, task_pose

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


def _unit(mech, j: int) -> str:
    return "N" if "P" in mech.model.joints[int(j)].shortname().replace("Spherical", "") \
        else "N m"


def info(args: argparse.Namespace) -> int:
    """``loopdyn info MODEL`` for a mechanism: its tree, closures and their ranks,
    mobility (Grübler-Kutzbach and by rank), idle modes, actuators, conditioning."""
    print(mechanism_summary(_load(args)))
    return 0


def mechanism_summary(asm) -> str:
    import numpy as np

    from .mechanism import kinematics as kin

    mech, q = asm.mech, asm.q_home
    model = mech.model
    s = kin.Scratch.of(mech)
    shp = kin.shaping(mech, s, q)
    bodies = model.njoints  # the world and one body per joint
    joints = model.njoints - 1
    dof_joints = sum(model.nvs[j] for j in range(1, model.njoints))
    rows = mech.n_rows
    gk = dof_joints - rows  # Grübler-Kutzbach with the closures' rows as constraints
    lines = [f"mechanism: {mech.name}  ({mech.source})",
             f"gravity: {np.round(model.gravity.linear, 6).tolist()} m/s^2",
             f"tree: {bodies - 1} bodies, {joints} joints, {dof_joints} joint velocities"]
    for j in range(1, model.njoints):
        role = ", actuated" if j in set(int(a) for a in mech.act_j) else ""
        lines.append(f"  {model.names[j]} ({model.joints[j].shortname()}, parent "
                     f"{model.names[model.parents[j]]}{role})")
    K = kin.constraint_jacobian(mech, s, q)
    k0 = 0
    lines.append(f"closures: {len(mech.closures)}, {rows} rows, rank {shp.rank_K}")
    for c in mech.closures:
        part = K[k0:k0 + c.rows]
        r = int(np.linalg.matrix_rank(part, tol=1e-9 * max(1.0, np.abs(part).max()))) \
            if part.size else 0
        lines.append(f"  {c.kind} {c.frame_a} - {c.frame_b}: {c.rows} rows, rank {r}")
        k0 += c.rows
    lines += [
        f"mobility: Gruebler-Kutzbach {dof_joints} - {rows} = {gk}; by rank "
        f"{dof_joints} - {shp.rank_K} = {shp.N.shape[1]}",
        f"independent coordinates: {', '.join(mech.actuated) if mech.task is None else ''}"
        + (f"task {mech.task.frame} ({mech.task.mask})" if mech.task else ""),
        f"actuators: {len(mech.actuated)} ({', '.join(mech.actuated)})",
        f"idle modes: {shp.idle.shape[1]}",
    ]
    for k in range(shp.idle.shape[1]):
        from .mechanism.dynamics import _largest_coordinates

        lines.append(f"  {k + 1}: along {_largest_coordinates(mech, shp.idle[:, k])}")
    if shp.rank_UN == len(shp.UN) and shp.rank_UN:
        from .mechanism.conditioning import Conditioning, characteristic_length

        kappa = Conditioning(mech, 1, None).condition(shp.T[None])[0]
        lines.append(f"conditioning at home: {kappa:.4g} (the scaled condition number of "
                     f"T, length {characteristic_length(mech):.4g} m; refused beyond "
                     "--max-condition)")
    else:
        lines.append(f"conditioning at home: singular ({shp.rank_UN} of {len(shp.UN)} "
                     "coordinates independent)")
    lines.append(f"home: closed to {np.abs(kin.residual(mech, s, q)).max(initial=0):.2g}; "
                 f"correction from the file's start pose {np.abs(asm.correction).max():.3g}")
    for note in mech.notes:
        lines.append(f"note: {note}")
    return "\n".join(lines)


def assemble(args: argparse.Namespace) -> int:
    """``loopdyn assemble MODEL -o FILE``: close the loops from the file's home or start
    pose, print the correction per joint, write a mechanism file assembled exactly."""
    import numpy as np

    from .fileutil import write_together
    from .loading import model_kind
    from .mechanism.files import mechanism_json, write_mechanism_file
    from .mechanism.loading import mechanism_spec

    out = Path(args.output)
    check_output(out, [args.robot, getattr(args, "loops", None)])
    kind = model_kind(args.robot, getattr(args, "loops", None))
    if kind not in ("mechanism", "urdf-loops"):
        raise InputError(args.robot, None, "assemble writes a mechanism file, whose tree is "
                         "a URDF: give a mechanism file or a URDF with loop closures")
    asm = _load(args)
    mech = asm.mech
    spec = mechanism_spec(args.robot, loops=getattr(args, "loops", None))
    urdf = _urdf_of(spec, args.robot)
    import pinocchio as pin

    model = mech.model
    # the correction from the description's own pose: a URDF's zero pose (its loader may
    # have begun the closure solve for us), a mechanism file's start
    start = pin.neutral(model) if kind == "urdf-loops" else spec.q_guess
    correction = pin.difference(model, start, asm.q_home)
    say(args, f"closed {len(mech.closures)} loop(s); the correction per joint from the "
        f"{'zero pose' if kind == 'urdf-loops' else 'start pose'} [rad or m]:")
    for j in range(1, model.njoints):
        i, n = model.idx_vs[j], model.nvs[j]
        c = correction[i:i + n]
        if n and np.abs(c).max() > 1e-12:
            say(args, f"  {model.names[j]}: {np.round(c, 9).tolist()}")
    doc = mechanism_json(mech, str(Path(urdf).resolve()), asm.q_home)
    with write_together():
        write_mechanism_file(out, doc)
    say(args, f"wrote {out} (every loop closed to 1e-12; largest correction "
        f"{np.abs(correction).max():.3g} rad or m)")
    return 0


def export_mjcf(args: argparse.Namespace) -> int:
    """``loopdyn export MODEL --format mjcf -o DIR``: ``DIR/<name>.xml``, any MODEL at its
    assembled home, checked in MuJoCo (it compiles, its closures hold at home) before it
    is written; nothing is left behind on an error (DIR included, when this made it)."""
    import contextlib

    from .fileutil import write_together
    from .mechanism.mjcf_out import file_name, mjcf_model, write_export

    out = Path(args.output)
    check_output_folder(out)
    asm = _load(args)  # validates everything before anything is written
    mech = asm.mech
    export = mjcf_model(mech, asm.q_home)  # refuses what MJCF cannot hold, named
    target = out / file_name(mech)
    if target.exists():
        check_output(target, [args.robot, getattr(args, "loops", None), mech.source])
    made = not out.exists()
    if made:
        out.mkdir()
    try:
        with write_together():
            path = write_export(export, mech, out)
    except BaseException:
        if made:
            with contextlib.suppress(OSError):
                out.rmdir()
        raise
    left = f"; {len(export.notes)} note(s) in the file" if export.notes else ""
    say(args, f"wrote {path} ({export.nv} degrees of freedom in MuJoCo, "
        f"{len(mech.closures)} closure(s) as equalities, {len(mech.actuated)} motor(s), "
        f"keyframe 'home'; compiled and closed at home in MuJoCo{left})")
    return 0


def _urdf_of(spec, model: str) -> str:
    """The URDF file a mechanism file or a URDF with loops is built on."""
    p = Path(str(model))
    if p.suffix.lower() == ".urdf":
        return str(p)
    from .fileutil import read_json

    data = read_json(p)
    return str((p.parent / data["urdf"]))


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``assemble``."""
    asm = sub.add_parser("assemble", help="close a mechanism's loops at its home and "
                         "write a mechanism file assembled exactly")
    asm.add_argument("robot", metavar="MODEL", help="a mechanism file or a URDF with loop "
                     "closures")
    asm.add_argument("-o", "--output", required=True, metavar="FILE.json")
    add_model_options(asm)
    asm.add_argument("--quiet", action="store_true", help="no lines on stderr but errors")
    asm.set_defaults(func=assemble)
