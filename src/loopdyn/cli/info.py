"""``loopdyn info MODEL``: bodies, joints, loops, degrees of freedom, mass and
conditioning of a version-1 robot or any mechanism.
"""

from __future__ import annotations

import argparse
import dataclasses

from .models import MODEL_HELP, add_model_options, closed_form, load_model, unit_of
from .util import late


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``info`` to the subparsers ``sub``."""
    info = sub.add_parser("info", help="bodies, joints, loops, dof, mass, conditioning")
    info.add_argument("robot", metavar="MODEL", help=MODEL_HELP)
    info.add_argument("--json", action="store_true", help="the report as JSON, for "
                      "scripts (any model: a Stewart robot's of its mechanism)")
    add_model_options(info)
    info.set_defaults(func=late(__name__, 'run'))


def run(args: argparse.Namespace) -> int:
    model = load_model(args)
    if args.json:
        import json

        print(json.dumps(mechanism_report(model), indent=1))
        return 0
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


def mechanism_report(asm) -> dict:
    """What ``loopdyn info`` says of a mechanism (``info --json`` writes it): its tree,
    closures and their ranks, mobility (Grübler-Kutzbach and by rank), coordinates and
    actuators with their home values, the task frame's home pose, the frames a task may
    name, idle modes, κ at home, how closed the home is, the loader's notes."""
    import numpy as np
    import pinocchio as pin

    from ..mechanism import kinematics as kin
    from ..mechanism.conditioning import Conditioning, characteristic_length
    from ..mechanism.mobility import largest_coordinates

    mech, q = asm.mech, asm.q_home
    model = mech.model
    s = kin.Scratch.of(mech)
    shp = kin.shaping(mech, s, q)
    dof_joints = sum(model.nvs[j] for j in range(1, model.njoints))
    actuated = set(int(a) for a in mech.act_j)
    K = kin.constraint_jacobian(mech, s, q)
    closures, k0 = [], 0
    for c in mech.closures:
        part = K[k0:k0 + c.rows]
        r = int(np.linalg.matrix_rank(part, tol=1e-9 * max(1.0, np.abs(part).max()))) \
            if part.size else 0
        closures.append({"kind": c.kind, "frame_a": c.frame_a, "frame_b": c.frame_b,
                         "rows": c.rows, "rank": r})
        k0 += c.rows
    homes = kin.joint_values(dataclasses.replace(mech, task=None, task_id=-1), q)
    prismatic = [unit_of(mech, j) == "N" for j in mech.act_j]
    frames = {"bodies": [], "sites": [], "other": []}
    for f in list(model.frames)[1:]:
        kind = ("bodies" if f.type == pin.FrameType.BODY else
                "sites" if f.type == pin.FrameType.OP_FRAME else "other")
        frames[kind].append(f.name)
    kappa = None
    if shp.rank_UN == len(shp.UN) and shp.rank_UN:
        kappa = float(Conditioning(mech, 1, None).condition(shp.T[None])[0])
    return {
        "mechanism": mech.name, "source": str(mech.source),
        "gravity": np.round(model.gravity.linear, 12).tolist(),
        "joints": [{"name": model.names[j], "kind": model.joints[j].shortname(),
                    "parent": model.names[model.parents[j]], "actuated": j in actuated}
                   for j in range(1, model.njoints)],
        "joint_velocities": int(dof_joints),
        "closures": closures, "closure_rows": int(mech.n_rows), "rank_K": int(shp.rank_K),
        "mobility": {"gruebler_kutzbach": int(dof_joints - mech.n_rows),
                     "by_rank": int(shp.N.shape[1])},
        "actuated": {n: {"home": float(v), "unit": "m" if pr else "rad"}
                     for n, v, pr in zip(mech.actuated, homes, prismatic)},
        "task": None if mech.task is None else {
            "frame": mech.task.frame, "mask": mech.task.mask,
            "home": [float(x) for x in kin.task_pose(mech, s, q)]},
        "frames": frames,
        "idle_modes": [largest_coordinates(mech, shp.idle[:, k])
                       for k in range(shp.idle.shape[1])],
        "independent_coordinates": int(len(shp.UN)), "independent_rank": int(shp.rank_UN),
        "conditioning": kappa, "length": characteristic_length(mech),
        "home_residual": float(np.abs(kin.residual(mech, s, q)).max(initial=0)),
        "correction": float(np.abs(asm.correction).max(initial=0)),
        "notes": list(mech.notes),
    }


def mechanism_summary(asm) -> str:
    """``loopdyn info MODEL`` for a mechanism (:func:`mechanism_report`, as text)."""
    import numpy as np

    r = mechanism_report(asm)
    lines = [f"mechanism: {r['mechanism']}  ({r['source']})",
             f"gravity: {np.round(r['gravity'], 6).tolist()} m/s^2",
             f"tree: {len(r['joints'])} bodies, {len(r['joints'])} joints, "
             f"{r['joint_velocities']} joint velocities"]
    for j in r["joints"]:
        role = ", actuated" if j["actuated"] else ""
        lines.append(f"  {j['name']} ({j['kind']}, parent {j['parent']}{role})")
    lines.append(f"closures: {len(r['closures'])}, {r['closure_rows']} rows, rank "
                 f"{r['rank_K']}")
    for c in r["closures"]:
        lines.append(f"  {c['kind']} {c['frame_a']} - {c['frame_b']}: {c['rows']} rows, "
                     f"rank {c['rank']}")
    task = r["task"]
    dof = r["joint_velocities"]
    lines += [
        f"mobility: Gruebler-Kutzbach {dof} - {r['closure_rows']} = "
        f"{r['mobility']['gruebler_kutzbach']}; by rank {dof} - {r['rank_K']} = "
        f"{r['mobility']['by_rank']}",
        f"independent coordinates: {', '.join(r['actuated']) if task is None else ''}"
        + (f"task {task['frame']} ({task['mask']})" if task else ""),
        f"actuators: {len(r['actuated'])} ({', '.join(r['actuated'])})",
        "actuated joints at home: " + ", ".join(
            f"{n} {a['home']:.6g} {a['unit']}" for n, a in r["actuated"].items()),
    ]
    if task is not None:
        h = task["home"]
        lines.append(f"task frame {task['frame']} at home: xyz "
                     f"{np.round(h[:3], 6).tolist()} m, rpy {np.round(h[3:], 6).tolist()} rad")
    lines.append("frames a task may name: " + "; ".join(
        f"{kind} {', '.join(names)}" for kind, names in r["frames"].items() if names))
    lines.append(f"idle modes: {len(r['idle_modes'])}")
    for k, along in enumerate(r["idle_modes"]):
        lines.append(f"  {k + 1}: along {along}")
    if r["conditioning"] is not None:
        lines.append(conditioning_line(r["conditioning"], r["length"]))
    else:
        lines.append(f"conditioning at home: singular ({r['independent_rank']} of "
                     f"{r['independent_coordinates']} coordinates independent)")
    lines.append(f"home: closed to {r['home_residual']:.2g}; correction from the file's "
                 f"start pose {r['correction']:.3g}")
    for note in r["notes"]:
        lines.append(f"note: {note}")
    return "\n".join(lines)


def conditioning_line(kappa: float, length: float) -> str:
    """The line of κ at home, for every model."""
    return (f"conditioning at home: {kappa:.4g} (the scaled condition number of T, length "
            f"{length:.4g} m; refused beyond --max-condition)")
