"""Any mechanism as an MJCF file (MuJoCo's XML): ``mjcf_text(mech, q_home) -> str``,
``write_mjcf(mech, q_home, folder) -> Path``; the inverse of :mod:`.mjcf`.

The correspondence:

- bodies follow the Pinocchio tree, written at the assembled home configuration
  ``q_home``: each MuJoCo body is a Pinocchio joint's frame (named as the joint), its
  ``pos``/``quat`` the joint's placement at home in its parent's frame. Hinge and slide
  joints get ``ref`` = their home value, so MuJoCo's ``qpos`` of a hinge or slide is
  Pinocchio's joint value and ``qpos0`` (and the keyframe ``home``) is the home pose.
- joints: revolute (any axis; continuous ones too) → hinge; prismatic → slide;
  spherical → ball (MuJoCo's quaternion is the rotation from the home orientation);
  free-flyer → a free joint (only under the world, as MuJoCo requires); spherical ZYX,
  translation, universal and composite joints → consecutive hinges and slides in one
  body (MuJoCo composes a body's joints in order, each in the body frame, which the
  conjugation by the joint frames' home poses makes exact). Other Pinocchio joints
  (planar, helical, ellipsoid, mimic) are refused, named.
- massless bodies (zero mass and inertia: MuJoCo's compiler refuses them on moving
  bodies): a massless body with one child joint and no closure or task frame is merged
  into its child (its joints go first in the child's body). A massless leaf whose only
  use is one weld closure, with no damping or armature on its joints, is left out and
  the weld replaced by what it leaves: after a single hinge, a hinge closure between
  the parent and the weld's other side (the Stewart legs' last link); after rotations
  about one point spanning every rotation, a point closure there. Any other massless
  moving body is refused, named. A point mass (zero rotational inertia) gets principal
  moments of ``INERTIA_FLOOR`` × m L² (L the mechanism's size), at least 1e-14 kg m².
- inertias: ``<inertial>`` with mass, centre of mass, principal moments and axes (the
  compiler's ``inertiafromgeom`` is off: the geoms, capsules between joints, are for
  viewing only, with no contacts and no mass).
- limits: a finite range of a hinge or slide → ``range`` with ``limited``.
- damping and armature per joint (uniform over a ball's or a free joint's velocities,
  as MuJoCo's attributes are per joint; a free joint's linear armature is refused:
  MuJoCo applies it in world axes, loopdyn in the body's).
- closures: sites at the closure frames; point → ``<connect site1 site2>``, weld →
  ``<weld site1 site2>`` (the two site frames held together: the home pose, where
  they coincide, is satisfied exactly), hinge → two connects, at the frames' origins
  and ``hinge_span`` along the axis (6 rows for 5, one redundant: MuJoCo's soft
  constraints take it). The equalities are named ``loop<k>`` (k the closure's 1-based
  index; a hinge's second connect ``loop<k>_axis``). The task frame and the other link
  and operational frames become sites too (named as the frames, made unique against
  the bodies' names), so that a task can be named on the exported model.
- actuators: ``<motor>`` named as the actuated joint (loopdyn's efforts columns) with
  the mechanism's gear, unbounded: MuJoCo's generalized force gear × ctrl is loopdyn's
  S φ, so the efforts are the controls.
- gravity from the Pinocchio model; ``<option>`` with the timestep, integrator and
  stiff equality constraints (``solref``/``solimp``) of the MuJoCo check
  (tests/test_mjcf_export.py); contacts disabled.

What the export changed (bodies merged or left out) is in :attr:`MjcfExport.notes`,
and in comments at the top of the file. The mapping of loopdyn's state (q, v) to
MuJoCo's (qpos, qvel) is :meth:`MjcfExport.qpos` and :meth:`MjcfExport.qvel`.
"""

from __future__ import annotations

import dataclasses
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import InputError, ModelError
from ..spatial import Array, rotation_from_quaternion, wxyz_from_rotation
from .model import Mechanism

HOME_KEY = "home"
# MuJoCo's settings for the exported model: RK4 at 0.2 ms; equality constraints as stiff
# as MuJoCo makes them: a time constant of twice the timestep (the smallest its safety
# clamp keeps), critically damped, and the largest impedance, 0.9999 (the constraint's
# regularization is (1 - d)/d of its inverse inertia). With them the MuJoCo check
# (tests/test_mjcf_export.py) follows loopdyn's trajectories to some 1e-7 m or rad over
# 0.5 s; MuJoCo's defaults (0.02 s, 0.9 to 0.95) or its implicit integrators leave
# errors of 1e-4 to 1e-3.
TIMESTEP = 2e-4  # [s]
INTEGRATOR = "RK4"
SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)  # dmin, dmax, width, midpoint, power
INERTIA_FLOOR = 1e-10  # the smallest principal moment written, relative to m L²
_ROTATIONS = ("hinge", "ball")
_SUPPORTED = ("revolute (any axis, bounded or continuous), prismatic, spherical, "
              "spherical ZYX, translation, universal, free-flyer, and composites of them")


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


_quat_wxyz = wxyz_from_rotation  # MuJoCo quaternions (w, x, y, z)


def _num(x: float) -> str:
    x = float(x)
    return "0" if abs(x) < 1e-15 else format(x, ".17g")  # round-off below 1e-15 dropped


def _nums(xs) -> str:
    return " ".join(_num(x) for x in np.ravel(xs))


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


@dataclass(frozen=True)
class MjcfExport:
    """An exported mechanism: the MJCF ``text``, what was changed on the way
    (``notes``), and the maps of loopdyn's state to MuJoCo's."""

    text: str
    notes: tuple[str, ...]
    steps: tuple[_Step, ...]  # MuJoCo's joints, in its qpos order
    free_placement: dict[int, pin.SE3]  # a free-flyer's placement in the world
    home: dict[int, object]  # the home value of each step (by index)
    actuated: tuple[str, ...]

    @property
    def nq(self) -> int:
        return sum({"hinge": 1, "slide": 1, "ball": 4, "free": 7}[s.kind] for s in self.steps)

    @property
    def nv(self) -> int:
        return sum({"hinge": 1, "slide": 1, "ball": 3, "free": 6}[s.kind] for s in self.steps)

    def qpos(self, q: Array) -> Array:
        """MuJoCo's qpos of loopdyn's configuration q (the joints left out dropped)."""
        q = np.asarray(q, dtype=float)
        out = []
        for k, s in enumerate(self.steps):
            value = _value(s, q)
            if s.kind in ("hinge", "slide"):
                out.append(value)
            elif s.kind == "ball":
                Rx = s.X.rotation
                out += list(_quat_wxyz(Rx @ self.home[k].T @ value @ Rx.T))
            else:
                M = self.free_placement[s.joint] * value
                out += list(M.translation) + list(_quat_wxyz(M.rotation))
        return np.array(out)

    def qvel(self, q: Array, v: Array) -> Array:
        """MuJoCo's qvel of loopdyn's state (q, v): the same rates but a ball's angular
        velocity in the body's axes and a free joint's linear velocity in the world's."""
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        out = []
        for s in self.steps:
            if s.kind in ("hinge", "slide"):
                out.append(v[s.iv])
            elif s.kind == "ball":
                out += list(s.X.rotation @ v[s.iv:s.iv + 3])
            else:
                R = (self.free_placement[s.joint] * _value(s, q)).rotation
                out += list(R @ v[s.iv:s.iv + 3]) + list(v[s.iv + 3:s.iv + 6])
        return np.array(out)


def _massless(I: pin.Inertia) -> bool:
    """Zero mass and zero rotational inertia (a body MuJoCo refuses to move)."""
    return float(I.mass) == 0.0 and not np.any(np.asarray(I.inertia))


def mjcf_model(mech: Mechanism, q_home: Array, *, timestep: float = TIMESTEP,
               integrator: str = INTEGRATOR, solref=None, solimp=SOLIMP,
               hinge_span: float | None = None) -> MjcfExport:
    """The MJCF export of ``mech`` at its assembled home configuration ``q_home`` (see
    the module's docstring). ``solref``: the equalities' (time constant [s], damping
    ratio), by default (2 × timestep, 1); ``hinge_span`` [m]: the distance along a hinge
    closure's axis of its second connect (default a quarter of the mechanism's size).

    Raises:
        ModelError: A joint type MJCF has no counterpart for, a free-flyer not under the
            world, a massless moving body that cannot be merged or left out, damping or
            armature MuJoCo cannot hold (each named).
        InputError: ``q_home`` of the wrong size.
    """
    model = mech.model
    source = mech.source or mech.name
    if solref is None:
        solref = (2.0 * timestep, 1.0)
    q_home = np.asarray(q_home, dtype=float)
    if q_home.shape != (model.nq,):
        raise InputError(source, "home", f"{q_home.size} values for a tree of {model.nq}")
    data = model.createData()
    pin.forwardKinematics(model, data, q_home)
    pin.updateFramePlacements(model, data)
    notes: list[str] = []

    names = [model.names[j] for j in range(model.njoints)]
    steps_of = {j: _elementary(model.joints[j].extract(), names[j], j, model.idx_qs[j],
                               model.idx_vs[j], source) for j in range(1, model.njoints)}
    _check_steps(model, q_home, steps_of, source)
    children: dict[int, list[int]] = {j: [] for j in range(model.njoints)}
    for j in range(1, model.njoints):
        children[model.parents[j]].append(j)
    needed: dict[int, set[int]] = {j: set() for j in range(model.njoints)}  # frames in use
    for fa, fb in mech.frame_ids:
        for f in (fa, fb):
            needed[model.frames[f].parentJoint].add(f)
    if mech.task_id >= 0:
        needed[model.frames[mech.task_id].parentJoint].add(mech.task_id)
    massless = {j: _massless(model.inertias[j]) for j in range(1, model.njoints)}

    # --- bodies: chains of joints whose bodies but the last are massless ---------------
    bodies: list[_Body] = []
    body_of: dict[int, int] = {}  # Pinocchio joint (the body's last) -> body index
    stack = [(j, -1) for j in reversed(children[0])]
    while stack:
        start, parent = stack.pop()
        chain = [start]
        while _mergeable(chain, children, needed, massless, steps_of):
            chain.append(children[chain[-1]][0])
        steps = [s for j in chain for s in steps_of[j]]
        if any(s.kind == "free" for s in steps) and (parent != -1 or len(steps) > 1):
            raise ModelError(f"{source}: joint '{names[chain[0]]}': a free-flyer must hang "
                             "from the world (MuJoCo's free joints do)")
        H, homes = pin.SE3.Identity(), []
        for j in chain:
            H = H * model.jointPlacements[j]
            for s in steps_of[j]:
                H = H * s.pre * _motion(s, _value(s, q_home))
                homes.append(H)
        for s, Hs in zip(steps, homes):
            s.X = H.inverse() * Hs
        last = chain[-1]
        bodies.append(_Body(names[last], chain, parent, steps, H, data.oMi[last]))
        body_of[last] = len(bodies) - 1
        stack += [(c, len(bodies) - 1) for c in reversed(children[last])]
    size = _size(mech, data, q_home)
    span = 0.25 * size if hinge_span is None else float(hinge_span)

    # --- massless leaves: left out, their weld replaced -------------------------------
    closures = [(k, c.kind, fa, fb, None) for k, (c, (fa, fb)) in
                enumerate(zip(mech.closures, mech.frame_ids))]
    # a closure: (index, kind, frame a, frame b, axis); frames are Pinocchio frame ids,
    # or (body index or -1, SE3 in that body, name) for the frames an elimination makes
    dropped: set[int] = set()
    for b, body in enumerate(bodies):
        if not massless[body.joints[-1]]:
            continue
        closures = _leave_out(mech, bodies, b, closures, children, size, source, notes)
        dropped.add(b)
    for b in dropped:
        if any(other.parent == b for other in bodies):  # pragma: no cover - leaves only
            raise ModelError(f"{source}: body '{bodies[b].name}' is massless")
    kept = [b for b in range(len(bodies)) if b not in dropped]

    # --- names --------------------------------------------------------------------------
    body_names: set[str] = {"world"}
    bname = {b: _unique(bodies[b].name, body_names) for b in kept}
    # a one-step joint keeps its name (the actuated ones are loopdyn's columns); the
    # steps of a composite joint are named after it, then made unique
    joint_names: set[str] = {s.name for b in kept for s in bodies[b].steps
                             if len(steps_of[s.joint]) == 1}
    for b in kept:
        for s in bodies[b].steps:
            if len(steps_of[s.joint]) > 1:
                s.name = _unique(s.name, joint_names)
    site_names = set(body_names)

    # --- sites: closure and task frames, and the frames of links -----------------------
    sites: dict[int, list[tuple[str, pin.SE3]]] = {b: [] for b in [-1] + kept}
    site_of: dict[object, str] = {}

    def frame_body(f: int) -> int:
        j = model.frames[f].parentJoint
        return -1 if j == 0 else body_of[j]

    def add_site(key, name: str, b: int, M: pin.SE3) -> str:
        if key in site_of:
            return site_of[key]
        if b in dropped:
            raise ModelError(f"{source}: frame '{name}' is on body '{bodies[b].name}', "
                             "massless and left out: a closure joins it to another massless "
                             "body; give one of them an inertia")
        site_of[key] = _unique(name, site_names)
        sites[b].append((site_of[key], M))
        return site_of[key]

    def site(ref) -> tuple[str, int, pin.SE3]:
        if isinstance(ref, tuple):
            b, M, name = ref
            return add_site(("made", name), name, b, M), b, M
        fr = model.frames[ref]
        b = frame_body(ref)
        return add_site(ref, fr.name, b, pin.SE3(fr.placement)), b, pin.SE3(fr.placement)

    equalities: list[tuple[str, str, str, str]] = []
    for k, kind, fa, fb, axis in closures:
        sa, ba, Ma = site(fa)
        sb, bb, Mb = site(fb)
        if ba == bb:
            raise ModelError(f"{source}: closure {k + 1} holds a body on itself (MJCF's "
                             "equalities join two bodies)")
        if kind == "point":
            equalities.append((f"loop{k + 1}", "connect", sa, sb))
        elif kind == "weld":
            equalities.append((f"loop{k + 1}", "weld", sa, sb))
        else:
            if axis is None:
                axis = mech.closures[k].axis
            a = _unit(axis) * span
            sa2, _, _ = site((ba, Ma * pin.SE3(np.eye(3), a), f"{sa}_axis"))
            sb2, _, _ = site((bb, Mb * pin.SE3(np.eye(3), a), f"{sb}_axis"))
            equalities += [(f"loop{k + 1}", "connect", sa, sb),
                           (f"loop{k + 1}_axis", "connect", sa2, sb2)]

    def is_body_frame(f: int) -> bool:
        fr = model.frames[f]
        j = fr.parentJoint
        return j in body_of and body_of[j] in bname and fr.name == bname[body_of[j]] \
            and pin.SE3(fr.placement).isIdentity(0.0)

    if mech.task_id >= 0 and not is_body_frame(mech.task_id):
        site(mech.task_id)
    for f, fr in enumerate(model.frames):
        if fr.type in (pin.FrameType.BODY, pin.FrameType.OP_FRAME) and f not in site_of:
            j = fr.parentJoint
            if j != 0 and (j not in body_of or body_of[j] in dropped):
                continue
            if not is_body_frame(f):
                site(f)

    # --- joints: damping, armature, limits ---------------------------------------------
    for b in kept:
        for s in bodies[b].steps:
            _check_passive(mech, s, source)

    steps = tuple(s for b in kept for s in bodies[b].steps)
    adr = 0
    for s in steps:
        s.qadr, adr = adr, adr + {"hinge": 1, "slide": 1, "ball": 4, "free": 7}[s.kind]
    free_placement = {s.joint: pin.SE3(model.jointPlacements[s.joint]) for s in steps
                      if s.kind == "free"}
    home = {k: _value(s, q_home) for k, s in enumerate(steps)}
    export = MjcfExport("", tuple(notes), steps, free_placement, home, mech.actuated)
    text = _xml(mech, bodies, kept, bname, sites, equalities, size, timestep, integrator,
                solref, solimp, export.qpos(q_home), notes)
    return dataclasses.replace(export, text=text)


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


def _inertial(I: pin.Inertia, size: float) -> dict[str, str]:
    """``<inertial>`` attributes: principal moments and axes; moments below the floor
    (a point mass) raised to it, the triangle inequality kept."""
    m = float(I.mass)
    lam, V = np.linalg.eigh(np.asarray(I.inertia, dtype=float))
    if np.linalg.det(V) < 0:
        V[:, 0] = -V[:, 0]
    floor = max(INERTIA_FLOOR * m * size * size, 1e-14)
    lam = np.maximum(lam, floor)
    for i in range(3):  # MuJoCo checks A + B >= C on the principal moments
        others = lam.sum() - lam[i]
        lam[i] = min(lam[i], others)
    return {"pos": _nums(I.lever), "mass": _num(max(m, 1e-12)), "diaginertia": _nums(lam),
            "quat": _nums(_quat_wxyz(V))}


def _xml(mech, bodies, kept, bname, sites, equalities, size, timestep, integrator, solref,
         solimp, qpos_home, notes) -> str:
    model = mech.model
    root = ET.Element("mujoco", model=mech.name or "mechanism")
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false",
                  autolimits="true")
    opt = ET.SubElement(root, "option", timestep=_num(timestep), integrator=integrator,
                        gravity=_nums(model.gravity.linear))
    ET.SubElement(opt, "flag", contact="disable")
    r = 0.01 * size
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "equality", solref=_nums(solref), solimp=_nums(solimp))
    ET.SubElement(default, "geom", contype="0", conaffinity="0", group="1",
                  rgba="0.55 0.6 0.7 1")
    ET.SubElement(default, "site", size=_num(0.8 * r), rgba="0.9 0.4 0.2 1")
    world = ET.SubElement(root, "worldbody")
    elements = {-1: world}
    for name, M in sites[-1]:
        _site(world, name, M)
    kids: dict[int, list[int]] = {b: [] for b in [-1] + kept}
    for b in kept:
        kids[bodies[b].parent].append(b)
    for b in kept:  # depth first, parents before children: MuJoCo's qpos order
        body = bodies[b]
        el = ET.SubElement(elements[body.parent], "body", name=bname[b],
                           pos=_nums(body.B.translation), quat=_nums(_quat_wxyz(body.B.rotation)))
        elements[b] = el
        ET.SubElement(el, "inertial", _inertial(model.inertias[body.joints[-1]], size))
        for s in body.steps:
            damping, armature = _passive(mech, s)
            attrs = {"name": s.name, "type": s.kind}
            if s.kind in ("hinge", "slide"):
                attrs |= {"axis": _nums(s.X.rotation @ s.axis), "pos": _nums(s.X.translation),
                          "ref": _num(qpos_home[s.qadr])}
                if s.nq == 1:
                    lo = float(model.lowerPositionLimit[s.iq])
                    hi = float(model.upperPositionLimit[s.iq])
                    # a URDF limit without lower and upper reads as [0, 0]: no range
                    if np.isfinite(lo) and np.isfinite(hi) and max(abs(lo), abs(hi)) < 1e100 \
                            and lo < hi:
                        attrs |= {"range": f"{_num(lo)} {_num(hi)}", "limited": "true"}
            elif s.kind == "ball":
                attrs["pos"] = _nums(s.X.translation)
            if damping:
                attrs["damping"] = _num(damping)
            if armature:
                attrs["armature"] = _num(armature)
            ET.SubElement(el, "joint", attrs)
        ET.SubElement(el, "geom", type="sphere", size=_num(1.5 * r), pos="0 0 0")
        ends: list[Array] = []  # capsules to the child bodies and the closure sites
        for p in [bodies[c].B.translation for c in kids[b]] + [
                M.translation for name, M in sites[b] if not name.endswith("_axis")]:
            if np.linalg.norm(p) > 2 * r and all(np.linalg.norm(p - e) > r for e in ends):
                ends.append(p)
                ET.SubElement(el, "geom", type="capsule", size=_num(r),
                              fromto=f"0 0 0 {_nums(p)}")
        for name, M in sites[b]:
            _site(el, name, M)
    if equalities:
        eq = ET.SubElement(root, "equality")
        for name, kind, sa, sb in equalities:
            ET.SubElement(eq, kind, name=name, site1=sa, site2=sb)
    act = ET.SubElement(root, "actuator")
    joint_of = {}
    for b in kept:
        for s in bodies[b].steps:
            joint_of.setdefault(s.joint, s.name)
    for name, g in zip(mech.actuated, mech.gear):
        j = model.getJointId(name)
        if j not in joint_of:  # pragma: no cover - actuated joints carry mass
            raise ModelError(f"{mech.source}: actuated joint '{name}' was left out")
        ET.SubElement(act, "motor", name=name, joint=joint_of[j], gear=_num(g))
    key = ET.SubElement(root, "keyframe")
    ET.SubElement(key, "key", name=HOME_KEY, qpos=_nums(qpos_home))
    ET.indent(root, "  ")
    head = "".join(f"<!-- {n.replace('--', '- -')} -->\n" for n in notes)
    return (f"<!-- {mech.name}: exported by loopdyn from {mech.source or mech.name} -->\n"
            + head + ET.tostring(root, encoding="unicode") + "\n")


def _site(parent: ET.Element, name: str, M: pin.SE3) -> None:
    attrs = {"name": name, "pos": _nums(M.translation)}
    if not np.allclose(M.rotation, np.eye(3), atol=0, rtol=0):
        attrs["quat"] = _nums(_quat_wxyz(M.rotation))
    ET.SubElement(parent, "site", attrs)


def mjcf_text(mech: Mechanism, q_home: Array, **options) -> str:
    """The MJCF text of ``mech`` at its assembled home (options: :func:`mjcf_model`)."""
    return mjcf_model(mech, q_home, **options).text


def file_name(mech: Mechanism) -> str:
    """The exported file's name: the mechanism's name, made a plain file name."""
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", mech.name or "").strip("._") or "mechanism"
    return f"{stem}.xml"


def check_in_mujoco(text: str, export: MjcfExport | None = None) -> float:
    """Compile ``text`` with MuJoCo; the largest equality residual at the home keyframe
    [m, rad] (a defect of the exporter if it does not compile or its qpos differs)."""
    import mujoco

    try:
        m = mujoco.MjModel.from_xml_string(text)
    except ValueError as err:
        raise ModelError(f"MuJoCo refuses the exported model (a defect of the exporter): "
                         f"{' '.join(str(err).split())}") from None
    d = mujoco.MjData(m)
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, HOME_KEY)
    mujoco.mj_resetDataKeyframe(m, d, key)
    if export is not None and (m.nq != export.nq or m.nv != export.nv or np.abs(
            m.qpos0 - m.key_qpos[key]).max() > 1e-9):
        raise ModelError("the exported model's coordinates are not those mapped, or its "
                         "qpos0 is not the home (a defect of the exporter)")
    mujoco.mj_forward(m, d)
    eq = d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    return float(np.abs(d.efc_pos[eq]).max(initial=0.0))


def write_mjcf(mech: Mechanism, q_home: Array, folder: str | Path, **options) -> Path:
    """Write ``folder``/<name>.xml (the folder must exist) atomically, once MuJoCo has
    compiled it and its closures hold at home to 1e-9 (options: :func:`mjcf_model`)."""
    return write_export(mjcf_model(mech, q_home, **options), mech, folder)


def write_export(export: MjcfExport, mech: Mechanism, folder: str | Path) -> Path:
    """Write an export of ``mech`` as :func:`write_mjcf` does.

    Raises:
        ModelError: MuJoCo refuses the text, or its closures do not hold at home (a
            defect of the exporter); nothing is written.
        InputError: The file cannot be written.
    """
    from ..fileutil import write_atomic

    residual = check_in_mujoco(export.text, export)
    if not residual < 1e-9:
        raise ModelError(f"{mech.source}: the exported closures are {residual:.3g} apart at "
                         "home (a defect of the exporter)")
    path = Path(folder) / file_name(mech)
    write_atomic(path, export.text)
    return path
