"""The pieces of a mechanism's MJCF export (:mod:`loopdyn.mechanism.mjcf_out`): each
Pinocchio joint as MuJoCo's elementary joints, the bodies a closure leaves out, and the
passive forces; :mod:`loopdyn.mechanism.mjcf_xml` writes the inertials and the XML."""


from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..errors import ModelError
from ..spatial import Array, rotation_from_quaternion, wxyz_from_rotation
from .model import Mechanism

HOME_KEY = "home"
_SUPPORTED = ("revolute (any axis, bounded or continuous), prismatic, spherical, "
              "spherical ZYX, translation, universal, free-flyer, and composites of them")
_quat_wxyz = wxyz_from_rotation  # MuJoCo quaternions (w, x, y, z)
_ROTATIONS = ("hinge", "ball")


# --- the elementary motions: one MuJoCo joint each --------------------------------------
@dataclass
class _Step:
    """One MuJoCo joint: ``kind`` hinge, slide, ball or free; ``axis`` (hinge, slide)
    in its own frame; ``pre`` the placement before it (in the previous step's frame);
    Pinocchio's q and v slots (``nq`` 2 for a continuous joint's cos, sin)."""

    kind: str
    name: str
    joint: int
    iq: int
    nq: int
    iv: int
    axis: Array | None = None
    pre: pin.SE3 = field(default_factory=pin.SE3.Identity)
    X: pin.SE3 = field(default_factory=pin.SE3.Identity)  # its home frame in the body's
    qadr: int = -1  # its first slot in MuJoCo's qpos


_AXES = {"X": np.array([1.0, 0.0, 0.0]), "Y": np.array([0.0, 1.0, 0.0]),
         "Z": np.array([0.0, 0.0, 1.0])}


def _elementary(jm, name: str, joint: int, iq: int, iv: int, source: str) -> list[_Step]:
    """The steps of one (extracted) Pinocchio joint model, its q and v from iq, iv."""
    short = jm.shortname()
    kind = short.removeprefix("JointModel")
    if kind in ("RX", "RY", "RZ"):
        return [_Step("hinge", name, joint, iq, 1, iv, _AXES[kind[1]])]
    if kind in ("RUBX", "RUBY", "RUBZ"):
        return [_Step("hinge", name, joint, iq, 2, iv, _AXES[kind[3]])]
    if kind == "RevoluteUnaligned":
        return [_Step("hinge", name, joint, iq, 1, iv, _unit(jm.axis))]
    if kind == "RevoluteUnboundedUnaligned":
        return [_Step("hinge", name, joint, iq, 2, iv, _unit(jm.axis))]
    if kind in ("PX", "PY", "PZ"):
        return [_Step("slide", name, joint, iq, 1, iv, _AXES[kind[1]])]
    if kind == "PrismaticUnaligned":
        return [_Step("slide", name, joint, iq, 1, iv, _unit(jm.axis))]
    if kind == "Spherical":
        return [_Step("ball", name, joint, iq, 4, iv)]
    if kind == "FreeFlyer":
        return [_Step("free", name, joint, iq, 7, iv)]
    if kind == "SphericalZYX":
        return [_Step("hinge", f"{name}_{a.lower()}", joint, iq + k, 1, iv + k, _AXES[a])
                for k, a in enumerate("ZYX")]
    if kind == "Translation":
        return [_Step("slide", f"{name}_{a.lower()}", joint, iq + k, 1, iv + k, _AXES[a])
                for k, a in enumerate("XYZ")]
    if kind == "Universal":
        return [_Step("hinge", f"{name}_{k + 1}", joint, iq + k, 1, iv + k, _unit(ax))
                for k, ax in enumerate((jm.axis1, jm.axis2))]
    if kind == "Composite":
        out: list[_Step] = []
        dq = dv = 0
        for k, (inner, place) in enumerate(zip(jm.joints, jm.jointPlacements)):
            sub = inner.extract()
            part = _elementary(sub, f"{name}_{k + 1}", joint, iq + dq, iv + dv, source)
            part[0].pre = pin.SE3(place) * part[0].pre
            out += part
            dq, dv = dq + sub.nq, dv + sub.nv
        return out
    raise ModelError(f"{source}: joint '{name}': a Pinocchio {kind} joint has no MJCF "
                     f"counterpart (exported joints: {_SUPPORTED})")


def _unit(axis) -> Array:
    a = np.asarray(axis, dtype=float).reshape(3)
    return a / np.linalg.norm(a)


def _value(step: _Step, q: Array):
    """The step's coordinate at q: an angle or length, a rotation (ball) or a pose."""
    s = q[step.iq:step.iq + step.nq]
    if step.kind == "hinge":
        return float(s[0]) if step.nq == 1 else float(np.arctan2(s[1], s[0]))
    if step.kind == "slide":
        return float(s[0])
    if step.kind == "ball":
        return rotation_from_quaternion(s)  # loopdyn's (x, y, z, w)
    return pin.XYZQUATToSE3(np.asarray(s, dtype=float))


def _motion(step: _Step, value) -> pin.SE3:
    if step.kind == "hinge":
        return pin.SE3(pin.AngleAxis(value, step.axis).matrix(), np.zeros(3))
    if step.kind == "slide":
        return pin.SE3(np.eye(3), step.axis * value)
    if step.kind == "ball":
        return pin.SE3(value, np.zeros(3))
    return value


def _unique(name: str, taken: set[str]) -> str:
    name = name or "unnamed"
    out, k = name, 2
    while out in taken:
        out, k = f"{name}_{k}", k + 1
    taken.add(out)
    return out


# --- the exported model ----------------------------------------------------------------
@dataclass
class _Body:
    name: str
    joints: list[int]          # Pinocchio joints merged in this body (the last one: its frame)
    parent: int                # index of the parent body, -1 for the world
    steps: list[_Step]
    B: pin.SE3                 # the body frame at home in its parent's
    world: pin.SE3             # and in the world


def _massless(I: pin.Inertia) -> bool:
    """Zero mass and zero rotational inertia (a body MuJoCo refuses to move)."""
    return float(I.mass) == 0.0 and not np.any(np.asarray(I.inertia))


def _mergeable(chain, children, needed, massless, steps_of) -> bool:
    """Whether the chain's last joint, massless, goes on into its only child's body."""
    j = chain[-1]
    if not massless[j] or len(children[j]) != 1 or needed[j]:
        return False
    c = children[j][0]
    kinds = [s.kind for k in chain + [c] for s in steps_of[k]]
    if "free" in kinds:
        return False
    if "ball" in kinds:  # MuJoCo: no rotation after a ball in one body
        after = kinds[kinds.index("ball") + 1:]
        if any(k in _ROTATIONS for k in after):
            return False
    return True


def _check_steps(model: pin.Model, q_home: Array, steps_of, source: str) -> None:
    """The steps' product is each joint's motion, at home and at a nearby pose (a
    defect of the decomposition otherwise)."""
    data = model.createData()
    dv = 0.1 * np.sin(1.0 + np.arange(model.nv))
    for q in (q_home, pin.integrate(model, q_home, dv)):
        pin.forwardKinematics(model, data, q)
        for j, steps in steps_of.items():
            M = pin.SE3(model.jointPlacements[j])
            for s in steps:
                M = M * s.pre * _motion(s, _value(s, q))
            ref = data.liMi[j]
            if not (np.abs(M.rotation - ref.rotation).max() < 1e-9
                    and np.abs(M.translation - ref.translation).max()
                    < 1e-9 * (1 + np.abs(ref.translation).max())):
                raise ModelError(f"{source}: joint '{model.names[j]}': its MJCF joints do "
                                 "not reproduce its motion (a defect of the exporter)")


def _size(mech: Mechanism, data: pin.Data, q: Array) -> float:
    """The mechanism's size at home [m]: the largest distance between its joints and
    closure frames (1 if they all sit at one point)."""
    pts = [data.oMi[j].translation for j in range(1, mech.model.njoints)]
    pts += [data.oMf[f].translation for pair in mech.frame_ids for f in pair]
    pts = np.array(pts + [np.zeros(3)])
    extent = float(np.max(np.ptp(pts, axis=0))) if len(pts) else 0.0
    return extent if extent > 1e-9 else 1.0


def _leave_out(mech, bodies, b, closures, children, size, source, notes):
    """Leave out the massless leaf body b, replacing the weld it carries (see the
    module's docstring); the closures with the replacement."""
    model = mech.model
    body = bodies[b]
    name = body.name
    last = body.joints[-1]
    why = (f"{source}: body '{name}' is massless (zero mass and inertia), which MuJoCo "
           "refuses on a moving body")
    if children[last]:
        raise ModelError(f"{why}, and it carries other bodies: give it an inertia")
    if mech.task_id >= 0 and model.frames[mech.task_id].parentJoint in body.joints:
        raise ModelError(f"{why}, and it carries the task frame: give it an inertia")
    for s in body.steps:
        n = {"hinge": 1, "slide": 1, "ball": 3, "free": 6}[s.kind]
        if np.any(mech.damping[s.iv:s.iv + n]) or np.any(mech.armature[s.iv:s.iv + n]):
            raise ModelError(f"{why}, and its joint '{model.names[s.joint]}' has damping or "
                             "armature: give it an inertia")
    on = [c for c in closures if any(not isinstance(f, tuple)
                                     and model.frames[f].parentJoint in body.joints
                                     for f in (c[2], c[3]))]
    if not on:
        notes.append(f"massless body '{name}' carries nothing: left out")
        return closures
    if len(on) != 1 or on[0][1] != "weld":
        raise ModelError(f"{why}, and it is held by {len(on)} closure(s) other than one "
                         "weld: give it an inertia")
    k, _, fa, fb, _ = on[0]
    other = fb if model.frames[fa].parentJoint in body.joints else fa
    if isinstance(other, tuple) or model.frames[other].parentJoint in body.joints:
        raise ModelError(f"{why}, and its weld does not join it to another body")
    jo = model.frames[other].parentJoint
    ob = -1 if jo == 0 else next(i for i, x in enumerate(bodies) if x.joints[-1] == jo)
    if ob >= 0 and ob == body.parent:
        raise ModelError(f"{why}, and its weld joins it to its own parent")
    W_other = pin.SE3.Identity() if ob < 0 else bodies[ob].world
    rel = W_other.inverse() * body.world  # the body's home frame in the other body
    steps = body.steps
    kinds = {s.kind for s in steps}
    label = model.names[last]
    if len(steps) == 1 and steps[0].kind == "hinge":
        s = steps[0]
        A = (body.parent, body.B, label)
        Bf = (ob, rel, f"{label}_mate")
        notes.append(f"massless body '{name}' (joint '{label}') left out: its weld "
                     f"(closure {k + 1}) becomes a hinge closure about the joint's axis")
        new = (k, "hinge", A, Bf, s.X.rotation @ s.axis)
    elif kinds <= set(_ROTATIONS):
        c = _common_point(steps, size)
        if c is None:
            raise ModelError(f"{why}, and its joints are not one hinge or rotations about "
                             "one point: give it an inertia")
        A = (body.parent, body.B * pin.SE3(np.eye(3), c), label)
        Bf = (ob, rel * pin.SE3(np.eye(3), c), f"{label}_mate")
        notes.append(f"massless body '{name}' left out: its weld (closure {k + 1}) "
                     "becomes a point closure at the centre of its joints")
        new = (k, "point", A, Bf, None)
    else:
        raise ModelError(f"{why}, and its joints are not one hinge or rotations about "
                         "one point: give it an inertia")
    return [new if c[0] == k else c for c in closures]


def _common_point(steps, size) -> Array | None:
    """The point (body frame) every rotation of the steps turns about, when they span
    every rotation; None otherwise."""
    rows, rhs, axes = [], [], []
    for s in steps:
        p = s.X.translation
        if s.kind == "ball":
            rows.append(np.eye(3))
            rhs.append(p)
            axes += list(np.eye(3))
        else:
            a = s.X.rotation @ s.axis
            P = np.eye(3) - np.outer(a, a)  # the point lies on the axis
            rows.append(P)
            rhs.append(P @ p)
            axes.append(a)
    A, y = np.vstack(rows), np.concatenate(rhs)
    if np.linalg.matrix_rank(np.array(axes), tol=1e-9) < 3:
        return None
    c = np.linalg.lstsq(A, y, rcond=None)[0]
    if np.abs(A @ c - y).max() > 1e-9 * size:
        return None
    return c


def _check_passive(mech: Mechanism, s: _Step, source: str) -> None:
    n = {"hinge": 1, "slide": 1, "ball": 3, "free": 6}[s.kind]
    name = mech.model.names[s.joint]
    for label, arr in (("damping", mech.damping), ("armature", mech.armature)):
        part = arr[s.iv:s.iv + n]
        if s.kind == "free" and label == "armature" and np.any(part[:3]):
            raise ModelError(f"{source}: joint '{name}': the armature of a free-flyer's "
                             "linear velocity has no MJCF counterpart (MuJoCo applies it in "
                             "world axes, loopdyn in the body's)")
        if s.kind == "free" and label == "armature":
            part = part[3:]
        if np.ptp(part) != 0:
            raise ModelError(f"{source}: joint '{name}': its {label} differs between its "
                             f"velocities ({np.round(part, 9).tolist()}); MJCF has one value "
                             "per joint")


def _passive(mech: Mechanism, s: _Step) -> tuple[float, float]:
    n = {"hinge": 1, "slide": 1, "ball": 3, "free": 6}[s.kind]
    damping = float(mech.damping[s.iv:s.iv + n][0])
    armature = float(mech.armature[s.iv + n - 1]) if s.kind == "free" else \
        float(mech.armature[s.iv])
    return damping, armature
