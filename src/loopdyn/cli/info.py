"""``loopdyn info MODEL``: bodies, joints, loops, degrees of freedom, mass and
conditioning of a version-1 robot or any mechanism.
"""

from __future__ import annotations

import argparse

from .models import MODEL_HELP, add_model_options, closed_form, load_model
from .util import late


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``info`` to the subparsers ``sub``."""
    info = sub.add_parser("info", help="bodies, joints, loops, dof, mass, conditioning")
    info.add_argument("robot", metavar="MODEL", help=MODEL_HELP)
    add_model_options(info)
    info.set_defaults(func=late(__name__, 'run'))


def run(args: argparse.Namespace) -> int:
    model = load_model(args)
    print(robot_summary(model) if closed_form(model) else mechanism_summary(model))
    return 0


def robot_summary(robot: object) -> str:
    """The text of ``loopdyn info``."""
    import numpy as np

    from ..kinematics.jacobians import condition_at, jacobians
    from ..model.robot import ParallelRobot

    assert isinstance(robot, ParallelRobot)
    legs = robot.legs
    n_links = 2 + 5 * len(legs)  # base, platform, five links between six joints per leg
    n_joints = 6 * len(legs)
    loops = n_joints - n_links + 1  # Eq. 12.9
    dof = 6 * (n_links - 1) - 5 * n_joints  # Grübler-Kutzbach, one-dof joints
    leg_mass = sum(float(sum(leg.model.inertias[j].mass for j in range(1, 6))) for leg in legs)
    kappa = condition_at(robot, jacobians(robot, robot.theta_home), robot.home)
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
        conditioning_line(kappa, robot.length),
    ]
    return "\n".join(lines)


def mechanism_summary(asm) -> str:
    """``loopdyn info MODEL`` for a mechanism: its tree, closures and their ranks,
    mobility (Grübler-Kutzbach and by rank), idle modes, actuators, conditioning."""
    import numpy as np

    from ..mechanism import kinematics as kin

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
        from ..mechanism.mobility import largest_coordinates

        lines.append(f"  {k + 1}: along {largest_coordinates(mech, shp.idle[:, k])}")
    if shp.rank_UN == len(shp.UN) and shp.rank_UN:
        from ..mechanism.conditioning import Conditioning, characteristic_length

        kappa = Conditioning(mech, 1, None).condition(shp.T[None])[0]
        lines.append(conditioning_line(kappa, characteristic_length(mech)))
    else:
        lines.append(f"conditioning at home: singular ({shp.rank_UN} of {len(shp.UN)} "
                     "coordinates independent)")
    lines.append(f"home: closed to {np.abs(kin.residual(mech, s, q)).max(initial=0):.2g}; "
                 f"correction from the file's start pose {np.abs(asm.correction).max():.3g}")
    for note in mech.notes:
        lines.append(f"note: {note}")
    return "\n".join(lines)


def conditioning_line(kappa: float, length: float) -> str:
    """The line of κ at home, for every model."""
    return (f"conditioning at home: {kappa:.4g} (the scaled condition number of T, length "
            f"{length:.4g} m; refused beyond --max-condition)")
