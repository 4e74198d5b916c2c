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
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import InputError, ModelError
from ..spatial import Array
from .mjcf_parts import (  # noqa: F401 (HOME_KEY: the module's API)
    HOME_KEY,
    _Body,
    _check_passive,
    _check_steps,
    _elementary,
    _leave_out,
    _massless,
    _mergeable,
    _motion,
    _quat_wxyz,
    _size,
    _Step,
    _unique,
    _unit,
    _value,
)
from .mjcf_xml import INERTIA_FLOOR, _xml  # noqa: F401 (INERTIA_FLOOR: the module's API)
from .model import Mechanism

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
