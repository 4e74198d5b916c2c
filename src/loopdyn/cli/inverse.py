"""``loopdyn inverse MODEL TRAJ.csv -o EFFORTS.csv``: the actuator efforts along a
trajectory (Eq. 12.31), for a version-1 robot (the Stewart engine) or any mechanism
(the general core).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..defaults import DEFAULT_MAX_CONDITION
from ..errors import InputError
from ..fileutil import write_together
from .models import (
    MODEL_HELP,
    RATING_HELP,
    add_model_options,
    gear_option,
    closed_form,
    load_model,
    report_target,
    samples_of,
    say_if_compiling_mechanism,
    unit_of,
    weights_of,
)
from .util import (
    MAX_WRENCH,
    Progress,
    check_limits,
    check_output,
    condition_bound,
    late,
    number,
    positive,
    report_limits,
    say,
    say_if_compiling,
    shown,
    within,
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``inverse`` to the subparsers ``sub``."""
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
    inv.add_argument("--friction", metavar="MU", type=positive, help="with --contacts: the "
                     "least-norm efforts that every contact can give with this friction "
                     "coefficient (inside its cone about the world's z, no pull), a convex "
                     "QP per sample; a sample none can carry is refused")
    inv.add_argument("--idle", choices=("passive", "held"), default="passive",
                     help="a mechanism's idle modes (motions neither the coordinates nor "
                     "the actuators fix, such as a rod's spin): passive, moving by their own "
                     "dynamics (default), or held at rest (the force holding them apart)")
    inv.add_argument("--reactions", action="store_true", help="add the force (and moment, "
                     "for a weld or hinge) each closure carries: <closure>.fx ... .mz, the "
                     "closure named by its first frame (a Stewart robot: each leg end's weld on "
                     "the platform)")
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
    inv.set_defaults(func=late(__name__, 'run'))


def run(args: argparse.Namespace) -> int:
    model = load_model(args)
    if not closed_form(model):
        return mechanism_inverse(args, model)
    import numpy as np

    from ..fileutil import write_atomic
    from ..io.csvfiles import read_trajectory, write_efforts
    from ..limits import (
        rate_robot,
        rating_option,
        stewart_friction,
        stewart_has_friction,
        stewart_sizing,
    )
    from ..platform_inverse import inverse_trajectory
    from .preview import save_inverse_plot  # viz: --plot
    from .util import plot_target

    out = Path(args.output)
    check_output(out, [args.trajectory, args.robot])
    plot = plot_target(args)  # viz: --plot
    report = report_target(args, [args.trajectory, args.robot])
    traj = read_trajectory(args.trajectory)
    robot = model
    check_output(out, robot.description.files())  # not a leg URDF the robot is built from
    if report is not None:
        check_output(report, robot.description.files())
    names = [f"f{i + 1}" for i in range(len(robot.legs))]
    rate_robot(robot, rating_option(args.rating, names,
                                    [leg.joint_names[leg.k] for leg in robot.legs]))
    gear = gear_option(getattr(args, "gear", None), names,
                                     [leg.joint_names[leg.k] for leg in robot.legs])
    if getattr(args, "wrench_frame", None) is not None:
        raise InputError(None, "--wrench-frame", "applies to a mechanism: a version-1 "
                         "robot's wrench acts at its platform's mass centre")
    if getattr(args, "friction", None) is not None:
        raise InputError(None, "--friction", "applies to a model held by --contacts")
    if getattr(args, "idle", "passive") != "passive":
        raise InputError(None, "--idle", "applies to a mechanism's idle modes: a Stewart "
                         "robot has none")
    if getattr(args, "weights", None) is not None:
        raise InputError(None, "--weights", "applies to redundant actuation: a Stewart "
                         "platform's legs drive its degrees of freedom one each (the "
                         "efforts are unique)")
    wrench = None if args.wrench is None else np.array(args.wrench, dtype=float)
    say_if_compiling(args, len(traj))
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
    if getattr(args, "reactions", False):  # each leg end's weld on the platform
        extra = (extra or {}) | _leg_reactions(robot, traj, wrench)
    check_limits(args, robot, result.t, total, result.qd, traj.source)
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
        + ("" if sizing.worst() is None and report is None else f"; {sizing.summary()}"))
    return 0


def mechanism_inverse(args: argparse.Namespace, asm) -> int:
    """``loopdyn inverse MODEL TRAJ.csv -o EFFORTS.csv`` for a mechanism.

    EFFORTS.csv: ``t``, the actuators' efforts φ (actuator side: MJCF joint effort =
    gear × φ), ``<name>.q``, ``<name>.qd``, and when the model has Coulomb friction the
    term apart that overcomes it, ``<name>.friction`` (:func:`loopdyn.limits.
    mechanism_friction`). ``--report`` and ``--plot`` are of φ + friction.
    """
    import numpy as np

    from ..fileutil import write_atomic, write_together
    from ..io.coordinates import write_joint_efforts
    from ..limits import (
        mechanism_friction,
        mechanism_negative_ratings,
        mechanism_ratings,
        mechanism_sizing,
        rated_mechanism,
        rating_option,
        violations,
    )
    from ..mechanism import wrench_on
    from ..mechanism.dynamics import inverse_trajectory
    from ..mechanism.fast import inverse_trajectory_fast
    from ..mechanism.kinematics import joint_values
    from .util import plot_target

    out = Path(args.output)
    inputs = [args.trajectory, args.robot, getattr(args, "loops", None)]
    check_output(out, inputs)
    plot = plot_target(args)
    report = report_target(args, inputs)
    if getattr(args, "gear", None) is not None:
        raise InputError(None, "--gear", "applies to a version-1 robot: a mechanism's gear "
                         "is its model's (MJCF actuator gear, the mechanism file's gear)")
    mech = rated_mechanism(asm.mech, rating_option(getattr(args, "rating", None),
                                                   list(asm.mech.actuated),
                                                   list(asm.mech.actuated)))
    check_output(out, [mech.source])
    if report is not None:
        check_output(report, [mech.source])
    weights = weights_of(getattr(args, "weights", None), mech.actuated)
    wrench = wrench_on(mech, args.wrench, getattr(args, "wrench_frame", None))
    use, s = samples_of(args.trajectory, mech)
    if weights is not None and not (use.task is not None
                                    and len(use.actuated) > len(use.task_rows)):
        raise InputError(None, "--weights", "applies to redundant actuation (more actuators "
                         "than independent coordinates): here the efforts are unique")
    if args.method == "textbook":  # the reference, sample by sample (Sect. 12.2)
        engine = inverse_trajectory
    else:
        say_if_compiling_mechanism(args, use, len(s.t))
        engine = inverse_trajectory_fast
    res = engine(use, s.t, s.u, s.ud, s.udd, q_start=asm.q_home, weights=weights,
                 max_condition=args.max_condition, wrench=wrench, source=s.source,
                 idle=getattr(args, "idle", "passive"))
    _note_idle_start(args, use, asm.q_home, wrench)
    held = None  # the contacts' wrenches with friction
    if getattr(args, "friction", None) is not None:
        if not use.contacts:
            raise InputError(None, "--friction", "applies to a model held by --contacts")
        import dataclasses

        from ..mechanism.contacts import friction_efforts

        phi, held = friction_efforts(use, res, s.ud, s.udd, args.friction, weights, wrench,
                                     source=s.source)
        res = dataclasses.replace(res, phi=phi)
    q = np.array([joint_values(mech, qq) for qq in res.q])
    qd = res.v[:, mech.act_v]
    units = [unit_of(mech, j) for j in mech.act_j]
    friction = mechanism_friction(use, res.q, res.v, weights=weights)
    total = res.phi if friction is None else res.phi + friction

    # the joints' ratings (URDF <limit effort velocity>, MJCF forcerange x gear) against
    # the joint efforts (gear x actuator effort, friction included) and rates
    report_limits(args, violations(list(mech.actuated), [u == "N" for u in units], res.t,
                                   total * mech.gear, qd, *mechanism_ratings(mech),
                                   mechanism_negative_ratings(mech)),
                  s.source)
    sizing = mechanism_sizing(mech, res.t, res.phi, qd, friction,
                              prismatic=[u == "N" for u in units],
                              trajectory=str(s.source))  # for the closing line too
    if report is not None:  # the motion's energy balance (loopdyn.mechanism.energy)
        import dataclasses

        from ..mechanism.energy import energy_balance

        sizing = dataclasses.replace(sizing, balance=energy_balance(use, res.t, res.q, res.v,
                                                                    res.phi, wrench))
    geared = bool(np.any(np.asarray(mech.gear) != 1.0))
    with write_together():  # the efforts, the report and the figure, or none of them
        write_joint_efforts(out, res.t, mech.actuated, res.phi, q, qd, friction=friction,
                            joint=res.phi * mech.gear if geared else None,
                            extra=_contact_columns(args, use, res, s, weights, wrench, held)
                            | ({"cond": res.condition} if args.report_condition else {})
                            or None)
        if report is not None:
            write_atomic(report, sizing.to_json())
        if plot is not None:
            from ..viz.plots import figure_actuators, save_png

            save_png(figure_actuators(sizing, res.t, total * mech.gear, qd, q,
                                      title=f"{mech.name}: inverse dynamics"), plot)
    peak = np.abs(total).max(axis=0)
    also = [str(p) for p in (plot, report) if p is not None]
    say(args, f"wrote {shown(out)} ({len(res.t)} rows, t {res.t[0]:g} to {res.t[-1]:g} s)"
        + "".join(f" and {shown(p)}" for p in also)
        + ("; redundant actuation: the least-norm efforts" if res.redundant else "")
        + (f"; the contacts' wrenches (the world's on {', '.join(use.contacts)}) in "
           "<name>.fx ... .mz" if use.contacts else "")
        + ("; efforts actuator side (MuJoCo's ctrl of a motor), the joints' (gear × effort) "
           "in <name>.joint" if geared else "")
        + ("; peak |effort|: " if friction is None else "; peak |effort + friction|: ")
        + ", ".join(f"{n} {number(f)} {u}" for n, f, u in zip(mech.actuated, peak, units))
        + ("" if sizing.worst() is None and report is None else f"; {sizing.summary()}"))
    return 0


def _contact_columns(args, use, res, s, weights, wrench, held=None) -> dict:
    """The contacts' wrenches as columns ``<name>.fx`` … ``.mz`` (the wrench the world
    exerts on the body, world axes, the moment about the contact frame's origin), and
    a warning where the least-norm efforts have a contact pull (f_z < 0) or slide
    (|f_xy| > f_z): a stance is redundant, and the least-norm choice need not be one
    the ground can give."""
    reactions = getattr(args, "reactions", False)
    if not use.contacts and not reactions:
        return {}
    import warnings

    import numpy as np

    from ..mechanism.contacts import (
        closure_names,
        contact_closures,
        contact_wrenches,
        wrench_columns,
    )

    names = closure_names(use)
    contact = contact_closures(use)
    if held is not None and not reactions:  # the friction QP's own, and nothing else
        W = held
    else:
        W = contact_wrenches(use, res, s.ud, s.udd, weights, wrench, every=reactions)
    out = {}
    if reactions:
        if held is not None:  # the friction QP's own (the stance's closure forces)
            W[:, contact] = held
        others = [k for k in range(len(use.closures)) if k not in contact]
        out = wrench_columns([names[k] for k in others], W[:, others],
                             points={names[k] for k in others
                                     if use.closures[k].kind == "point"})
        W = W[:, contact]
    out |= wrench_columns(use.contacts, W)
    for k, name in enumerate(use.contacts):
        fz, ft = W[:, k, 2], np.hypot(W[:, k, 0], W[:, k, 1])
        bad = np.flatnonzero((fz < 0) | (ft > np.abs(fz)))
        if bad.size and held is None:
            i = int(bad[0])
            warnings.warn(f"contact {name}: at t={res.t[i]:g} s the least-norm efforts "
                          f"{'pull on it' if fz[i] < 0 else 'need it to slide'} (f_z "
                          f"{fz[i]:.3g} N, |f_xy| {ft[i]:.3g} N; {bad.size} sample(s)): a "
                          "stance is redundant, and these efforts are one choice of many")
    return out


def _leg_reactions(robot, traj, wrench) -> dict:
    """A Stewart robot's ``--reactions``: the load each leg's end carries, the closure of
    its mechanism (the leg's end frame welded to the platform), from the mechanism core
    along the same platform motion: ``<leg>/tip.fx`` … ``.mz``, the wrench the platform
    exerts on the leg's last body at the leg's end frame, world axes (what the
    platform joint's bearing is sized by)."""
    import numpy as np

    from ..mechanism import wrench_on
    from ..mechanism.contacts import closure_names, contact_wrenches, wrench_columns
    from ..mechanism.fast import inverse_trajectory_fast
    from ..platform_inverse import with_derivatives

    mech = robot.mech
    full = with_derivatives(traj)
    u = np.column_stack([full.xyz, full.rpy])
    ud = np.column_stack([full.v, full.omega])
    udd = np.column_stack([full.a, full.domega])
    loads = wrench_on(mech, wrench, None)  # at the platform's mass centre, as the engine's
    res = inverse_trajectory_fast(mech, full.t, u, ud, udd, q_start=robot.q_home,
                                  max_condition=None, wrench=loads, rule=False)
    W = contact_wrenches(mech, res, ud, udd, wrench=loads, every=True)
    return wrench_columns(closure_names(mech), W)


def _note_idle_start(args: argparse.Namespace, mech, q_home, wrench) -> None:
    """A note when passive idle modes start at rest at home but home is not their
    equilibrium (a sprung passive joint that gravity bends): their acceleration there,
    at rest with the coordinates held, beyond 1e-3 rad/s² (or m/s²)."""
    import numpy as np

    from ..errors import LoopdynError
    from ..mechanism.conditioning import linear_velocities
    from ..mechanism.dynamics import integrates_idle, inverse_sample
    from ..mechanism.kinematics import Scratch, shaping

    if getattr(args, "idle", "passive") != "passive":
        return
    sc = Scratch.of(mech)
    if not integrates_idle(mech, sc, q_home):
        return
    try:
        n_u = len(mech.act_v) if mech.task is None else len(mech.task_rows)
        first = inverse_sample(mech, sc, q_home, np.zeros(n_u), np.zeros(n_u), wrench=wrench)
        Ni = shaping(mech, sc, q_home).idle
    except (LoopdynError, np.linalg.LinAlgError):  # the run itself says what is wrong
        return
    a = Ni @ (Ni.T @ first.vdot)
    k = int(np.argmax(np.abs(a)))
    if abs(a[k]) > 1e-3:
        model = mech.model
        j = next(j for j in range(1, model.njoints)
                 if model.idx_vs[j] <= k < model.idx_vs[j] + model.nvs[j])
        say(args, f"note: the idle modes start at rest at home, which is not their "
            f"equilibrium: held still there, joint '{model.names[j]}' accelerates at "
            f"{abs(a[k]):.3g} {'m/s²' if linear_velocities(mech)[k] else 'rad/s²'} (they swing from the start; --idle held holds them, "
            "--lock makes joints rigid)")

