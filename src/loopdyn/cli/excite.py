"""``loopdyn excite MODEL -o TRAJ.csv``: an exciting trajectory of the actuated joints
for ``loopdyn identify`` (:mod:`loopdyn.excitation`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError
from .models import MODEL_HELP, add_model_options, load_model
from .util import _checked, check_output, rate, say, shown, whole


_duration = _checked(lambda x: 0 < x <= 600, "must be positive, at most 600 s")


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``excite`` to the subparsers ``sub``."""
    p = sub.add_parser(
        "excite", help="an exciting trajectory for identify",
        description="A trajectory of the actuated joints (finite Fourier series about "
        "home, from rest to rest) whose coefficients minimise the condition number of "
        "the identification's weighted base regressor, within the tree joints' ranges, "
        "the actuators' effort and rate ratings and the loops' reach.")
    p.add_argument("robot", metavar="MODEL", help=MODEL_HELP)
    p.add_argument("-o", "--output", required=True, metavar="TRAJ.csv",
                   help="the trajectory: t, the actuated joints, <joint>_d, <joint>_dd")
    p.add_argument("--duration", type=_duration, default=10.0,
                   help="its period [s] (default 10)")
    p.add_argument("--harmonics", type=whole(2, 50), default=5,
                   help="harmonics per joint (default 5; at least 2)")
    p.add_argument("--rate", type=rate, default=100.0, help="output rate [Hz] (default 100)")
    p.add_argument("--samples", type=whole(10, 100000), default=60, help="samples the "
                   "search evaluates the condition number and the bounds on (default 60)")
    p.add_argument("--evaluations", type=whole(1, 1000000), default=300,
                   help="the search's budget of evaluations (default 300)")
    p.add_argument("--seed", type=whole(0, 2**31 - 1), default=0,
                   help="the random start (default 0)")
    p.add_argument("--rating", metavar="NAME=EFFORT[:VELOCITY],...", help="the actuators' "
                   "ratings (joint side), in place of the model's")
    p.add_argument("--quiet", action="store_true", help="no closing line")
    add_model_options(p)
    p.set_defaults(func=_cmd_excite)


def _cmd_excite(args: argparse.Namespace) -> int:
    from ..excitation import excite
    from ..identification import joint_mechanism
    from ..io.coordinates import write_coordinates
    from ..limits import rated_mechanism, rating_option

    out = Path(args.output)
    check_output(out, [args.robot, getattr(args, "loops", None)])
    if getattr(args, "task", None):
        raise InputError(None, "--task", "excite moves the actuated joints (identify's "
                         "measurements): a task frame does not apply")
    model = load_model(args)
    names = list(model.mech.actuated)
    mech = joint_mechanism(rated_mechanism(model.mech,
                                           rating_option(args.rating, names, names)))
    check_output(out, [mech.source])
    res = excite(mech, model.q_home, duration=args.duration, harmonics=args.harmonics,
                 samples=args.samples, evaluations=args.evaluations, seed=args.seed,
                 rate=args.rate)
    from ..model.robot import ParallelRobot

    if isinstance(model, ParallelRobot):  # a Stewart robot's trajectories are poses
        from ..io.csvfiles import write_trajectory

        write_trajectory(out, platform_motion(model, mech, res))
    else:
        write_coordinates(out, res.t, res.u, res.ud, res.udd, joints=tuple(mech.actuated))
    say(args, f"wrote {shown(out)} ({len(res.t)} rows, {args.duration:g} s): condition "
        f"number {res.condition:.3g} of the identification's base regressor (the start's "
        f"{res.condition_start:.3g}; {res.evaluations} evaluations), within the joint "
        "ranges and ratings")
    return 0


def platform_motion(robot, mech, res):
    """The platform's pose, velocity and acceleration along the actuated joints'
    motion ``res`` (a :class:`~loopdyn.io.csvfiles.Trajectory` with its derivative
    group): the tree's state by the reference (the closure solve from home), the
    platform frame's pose and twist from it."""
    import numpy as np

    from ..io.csvfiles import Trajectory
    from ..mechanism.dynamics import inverse_trajectory
    from ..mechanism.kinematics import (Scratch, closure_accelerations, coordinate_drift,
                                        coordinate_map, shaping, task_pose)

    inv = inverse_trajectory(mech, res.t, res.u, res.ud, res.udd, q_start=robot.q_home,
                             idle="held", max_condition=None)
    task = robot.mech  # a Stewart robot's mechanism: its platform's pose is the task
    s = Scratch.of(mech)
    pose, rates, accs = [], [], []
    for i, q in enumerate(inv.q):
        shp = shaping(mech, s, q)
        vd = closure_accelerations(mech, s, q, inv.v[i], res.udd[i], shp)
        pose.append(task_pose(task, s, q))
        U = coordinate_map(task, s, q)
        rates.append(U @ inv.v[i])
        accs.append(U @ vd + coordinate_drift(task, s, q, inv.v[i]))
    pose, rates, accs = (np.array(x) for x in (pose, rates, accs))
    return Trajectory(res.t, pose[:, :3], np.unwrap(pose[:, 3:], axis=0), rates[:, 3:],
                      rates[:, :3], accs[:, 3:], accs[:, :3])
