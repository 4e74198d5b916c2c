"""An MJCF file (MuJoCo's XML) as a mechanism: ``load_mjcf(path) -> MechanismSpec``.

MuJoCo's own compiler reads the file (``mujoco.MjModel.from_xml_path``: defaults and
classes, ``fromto``, inertias from geoms, degrees or radians, includes, keyframes); the
Pinocchio tree is built from the compiled arrays, so that whatever MuJoCo accepts
loads the same way (Pinocchio's own MJCF reader keeps only the first body under
``<worldbody>``).

The correspondence, exact for every joint type MuJoCo has:

- a body with one joint: a Pinocchio joint named as the MuJoCo joint; hinge → revolute
  about ``jnt_axis`` through ``jnt_pos``, slide → prismatic, ball → spherical
  (quaternion in q), free → free-flyer. A body with several joints: a chain of joints
  (massless bodies between them), in MuJoCo's order, each acting in the body frame as
  MuJoCo's kinematics does. A body with no joint: fixed to its parent (its inertia
  merged into the parent's joint).
- configurations: hinge and slide values are MuJoCo's ``qpos`` (the joint's zero is
  placed so that ``ref``/``qpos0`` gives the file's pose); ball quaternions are
  Pinocchio's (x, y, z, w) for MuJoCo's (w, x, y, z); a free joint is [position,
  quaternion (x, y, z, w)] of the body frame in the world.
- velocities: MuJoCo's ``qvel`` except on a free joint, whose linear part MuJoCo gives
  in world axes and Pinocchio in the body's (v_mujoco = R v_pinocchio); the angular
  parts are the body's in both.
- frames: one per body (named as the body; ``world`` for the world body), one per site,
  one per joint unless a body or site has the joint's name, and two per equality,
  ``<name>_a`` on body1/site1 and ``<name>_b`` on body2/site2 (``<name>``: the
  equality's name, else ``connect<k>``/``weld<k>``, k its 1-based index in
  ``<equality>``), which the closures join.
- ``<connect>`` → point closure, ``<weld>`` → weld closure (a weld of ``torquescale``
  0 is a connect: a point closure), both for the body and the site forms; inactive
  equalities are left out with a note; other equality types are refused.
- ``<actuator>`` on a hinge or slide joint (transmission ``joint`` or
  ``jointinparent``) → an actuated joint with its ``gear[0]``; any other actuator is
  refused, naming it.
- armature and damping per velocity: the joints' and the actuators' own (scaled by
  gear², as MuJoCo applies them); limits of limited hinges and slides → the model's
  position limits; gravity ``opt.gravity`` (zero if the file disables gravity).
- ``frictionloss`` per velocity → the spec's ``friction`` (Coulomb friction, which
  ``loopdyn inverse`` reports as a term apart from the rigid-body efforts; the rigid-body
  efforts and ``simulate`` leave it out, hence the note); an actuated joint's rating
  (``model.effortLimit``, joint side) from the actuator's ``forcerange`` × gear, a
  motor's ``ctrlrange`` × gain × gear, the joint's ``actuatorfrcrange``.
- the start pose: the keyframe named ``home`` if the file has one (its actuated joint
  values become the spec's home), else ``qpos0``.
- what no loopdyn model holds is listed in ``notes`` (friction loss, springs,
  nonlinear damping, gravity compensation, tendons' passive forces, fluid forces,
  limits of ball joints, mocap bodies); contacts are not part of inverse dynamics.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import InputError, ModelError
from ..spatial import Array, rotation_from_wxyz
from .mjcf_compiled import _compile, _effort_range, _field, q_from_qpos
from .model import Closure, MechanismSpec

HOME_KEY = "home"


_rotation = rotation_from_wxyz  # MuJoCo quaternions (w, x, y, z)


def _axis_angle(axis: Array, angle: float) -> Array:
    """Rotation by ``angle`` about the unit ``axis``."""
    return pin.AngleAxis(float(angle), np.asarray(axis, dtype=float)).matrix()


def _se3(R: Array | None = None, p: Array | None = None) -> pin.SE3:
    return pin.SE3(np.eye(3) if R is None else np.asarray(R, dtype=float),
                   np.zeros(3) if p is None else np.asarray(p, dtype=float))


def _unique(name: str, taken: set[str]) -> str:
    out, k = name, 2
    while out in taken:
        out, k = f"{name}_{k}", k + 1
    taken.add(out)
    return out


def _revolute(axis: Array) -> pin.JointModel:
    for k, cls in enumerate((pin.JointModelRX, pin.JointModelRY, pin.JointModelRZ)):
        if np.array_equal(axis, np.eye(3)[k]):
            return cls()
    return pin.JointModelRevoluteUnaligned(axis)


def _prismatic(axis: Array) -> pin.JointModel:
    for k, cls in enumerate((pin.JointModelPX, pin.JointModelPY, pin.JointModelPZ)):
        if np.array_equal(axis, np.eye(3)[k]):
            return cls()
    return pin.JointModelPrismaticUnaligned(axis)


def load_mjcf(path: str | Path) -> MechanismSpec:
    """The mechanism of an MJCF file (see the module's docstring for the mapping).

    Raises:
        InputError: A file MuJoCo cannot read or compile (its message, one line); an
            actuator that does not drive a hinge or slide joint, two actuators on one
            joint, an active equality other than connect and weld (each named).
    """
    path = Path(str(path))
    source = str(path)
    mujoco, m = _compile(path)
    obj = mujoco.mjtObj
    names_buf = bytes(m.names)
    model_name = names_buf.split(b"\0", 1)[0].decode("utf-8", "replace") or path.stem

    def name_of(kind, i: int) -> str | None:
        return mujoco.mj_id2name(m, kind, int(i)) or None

    notes: list[str] = []
    taken: set[str] = {"universe"}
    body_names = []
    for b in range(m.nbody):
        body_names.append(_unique(name_of(obj.mjOBJ_BODY, b) or
                                  ("world" if b == 0 else f"body{b}"), taken))
    site_names = []
    for s in range(m.nsite):
        given = name_of(obj.mjOBJ_SITE, s)
        name = _unique(given or f"site{s}", taken)
        if given and name != given:
            notes.append(f"site '{given}' shares its name with a body: its frame is '{name}'")
        site_names.append(name)
    frame_names_reserved = set(taken)

    model = pin.Model()
    model.name = model_name
    gravity = np.array(m.opt.gravity, dtype=float)
    if m.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_GRAVITY):
        gravity = np.zeros(3)
        notes.append("the file disables gravity: the model has none")
    model.gravity = pin.Motion(gravity, np.zeros(3))

    JT = mujoco.mjtJoint
    body_joint = [0] * m.nbody                # Pinocchio joint carrying each body
    body_in_joint = [_se3()] * m.nbody        # the body frame in that joint's frame
    joint_ids = {}                            # MuJoCo joint id -> Pinocchio joint id
    joint_names_taken: set[str] = {"universe"}
    model.addFrame(pin.Frame(body_names[0], 0, _se3(), pin.FrameType.BODY), False)
    for b in range(1, m.nbody):
        parent = int(m.body_parentid[b])
        jparent = body_joint[parent]
        cur = body_in_joint[parent] * _se3(_rotation(m.body_quat[b]), m.body_pos[b])
        adr, num = int(m.body_jntadr[b]), int(m.body_jntnum[b])
        for k in range(num):
            jid = adr + k
            jtype = int(m.jnt_type[jid])
            given = name_of(obj.mjOBJ_JOINT, jid)
            jname = _unique(given or f"{body_names[b]}_joint{k}", joint_names_taken)
            anchor = np.array(m.jnt_pos[jid], dtype=float)
            axis = np.array(m.jnt_axis[jid], dtype=float)
            qadr = int(m.jnt_qposadr[jid])
            if jtype == JT.mjJNT_FREE:
                if parent != 0 or num != 1:  # MuJoCo refuses both; keep the tree exact
                    raise InputError(source, f"joint '{jname}'", "a free joint must be the "
                                     "only joint of a body under the world body")
                jm, placement, after = pin.JointModelFreeFlyer(), _se3(), _se3()
            elif jtype == JT.mjJNT_BALL:
                jm = pin.JointModelSpherical()
                placement, after = cur * _se3(p=anchor), _se3(p=-anchor)
                if m.jnt_limited[jid]:
                    notes.append(f"the range of ball joint '{jname}' is not kept as a "
                                 "limit (a cone)")
            elif jtype == JT.mjJNT_HINGE:
                axis = axis / np.linalg.norm(axis)
                jm = _revolute(axis)
                ref = float(m.qpos0[qadr])  # Pinocchio's zero: MuJoCo's qpos = 0
                placement = cur * _se3(_axis_angle(axis, -ref), anchor)
                after = _se3(p=-anchor)
            elif jtype == JT.mjJNT_SLIDE:
                axis = axis / np.linalg.norm(axis)
                jm = _prismatic(axis)
                ref = float(m.qpos0[qadr])
                placement, after = cur * _se3(p=anchor - ref * axis), _se3(p=-anchor)
            else:  # pragma: no cover - MuJoCo has no other joint type
                raise InputError(source, f"joint '{jname}'", f"unknown joint type {jtype}")
            pj = model.addJoint(jparent, jm, placement, jname)
            if model.idx_qs[pj] != qadr or model.idx_vs[pj] != int(m.jnt_dofadr[jid]):
                raise ModelError(f"{source}: joint '{jname}': the Pinocchio coordinates do "
                                 "not follow MuJoCo's order (a defect of the loader)")
            if m.jnt_limited[jid] and jtype in (JT.mjJNT_HINGE, JT.mjJNT_SLIDE):
                lo, hi = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
                lo[qadr], hi[qadr] = m.jnt_range[jid]
                model.lowerPositionLimit, model.upperPositionLimit = lo, hi
            joint_ids[jid] = pj
            jparent, cur = pj, after
        body_joint[b], body_in_joint[b] = jparent, cur
        # the body's inertia: principal moments in the inertial frame (ipos, iquat)
        Ri = _rotation(m.body_iquat[b])
        inertia = pin.Inertia(float(m.body_mass[b]), np.array(m.body_ipos[b], dtype=float),
                              Ri @ np.diag(m.body_inertia[b]) @ Ri.T)
        if jparent != 0:  # a body welded to the world moves nothing
            model.appendBodyToJoint(jparent, inertia, pin.SE3(cur))
        model.addFrame(pin.Frame(body_names[b], jparent, pin.SE3(cur), pin.FrameType.BODY),
                       False)
        if m.body_mocapid[b] >= 0:
            notes.append(f"mocap body '{body_names[b]}' is held at its pose in the file")
    # joint frames, unless a body or a site has the joint's name
    for jid, pj in joint_ids.items():
        if model.names[pj] not in frame_names_reserved:
            taken.add(model.names[pj])
            model.addJointFrame(pj)

    def attach(body: int, local: pin.SE3) -> tuple[int, pin.SE3]:
        return body_joint[body], body_in_joint[body] * local

    site_place = []
    for s in range(m.nsite):
        j, M = attach(int(m.site_bodyid[s]), _se3(_rotation(m.site_quat[s]), m.site_pos[s]))
        site_place.append((j, M))
        model.addFrame(pin.Frame(site_names[s], j, pin.SE3(M), pin.FrameType.OP_FRAME), False)

    # --- equalities -> closures ------------------------------------------------------
    closures: list[Closure] = []
    EQ = mujoco.mjtEq
    kinds = {int(EQ.mjEQ_CONNECT): "connect", int(EQ.mjEQ_WELD): "weld"}
    for e in range(m.neq):
        etype = int(m.eq_type[e])
        given = name_of(obj.mjOBJ_EQUALITY, e)
        label = given or f"{kinds.get(etype, 'equality')}{e + 1}"
        if not m.eq_active0[e]:
            notes.append(f"equality '{label}' is inactive in the file: not a closure")
            continue
        if etype not in kinds:
            type_name = EQ(etype).name.removeprefix("mjEQ_").lower()
            raise InputError(source, f"equality '{label}'", f"type '{type_name}' is not "
                             "supported (only connect and weld become closures)")
        data = np.array(m.eq_data[e], dtype=float)
        id1, id2 = int(m.eq_obj1id[e]), int(m.eq_obj2id[e])
        on_sites = int(m.eq_objtype[e]) == int(obj.mjOBJ_SITE)
        if on_sites:
            (ja, Ma), (jb, Mb) = site_place[id1], site_place[id2]
        elif etype == int(EQ.mjEQ_CONNECT):  # anchors in body1's and body2's frames
            ja, Ma = attach(id1, _se3(p=data[0:3]))
            jb, Mb = attach(id2, _se3(p=data[3:6]))
        else:  # weld: body1 at data[3:6] turned by relpose (data[6:10]); body2 at data[0:3]
            rel = data[6:10] if np.linalg.norm(data[6:10]) > 0 else np.array([1.0, 0, 0, 0])
            ja, Ma = attach(id1, _se3(_rotation(rel), data[3:6]))
            jb, Mb = attach(id2, _se3(p=data[0:3]))
        kind = "point" if etype == int(EQ.mjEQ_CONNECT) else "weld"
        if kind == "weld" and data[10] == 0.0:
            kind = "point"
            notes.append(f"weld '{label}' has torquescale 0: it holds the point only")
        fa = _unique(f"{label}_a", taken)
        fb = _unique(f"{label}_b", taken)
        model.addFrame(pin.Frame(fa, ja, pin.SE3(Ma), pin.FrameType.OP_FRAME), False)
        model.addFrame(pin.Frame(fb, jb, pin.SE3(Mb), pin.FrameType.OP_FRAME), False)
        closures.append(Closure(kind, fa, fb))

    # --- actuators, armature, damping ----------------------------------------------------
    armature = np.array(m.dof_armature, dtype=float)
    damping = np.array(m.dof_damping, dtype=float)
    act_armature = _field(m, "actuator_armature", (m.nu,))
    act_damping = _field(m, "actuator_damping", (m.nu,))
    act_dampingpoly = _field(m, "actuator_dampingpoly", (m.nu, 1))
    TRN = mujoco.mjtTrn
    actuated: list[str] = []
    gear: list[float] = []
    negative: list[float] = []  # per actuator its negative side's bound (NaN: symmetric)
    by_joint: dict[int, str] = {}
    for a in range(m.nu):
        aname = name_of(obj.mjOBJ_ACTUATOR, a) or f"actuator {a + 1} (unnamed)"
        where = f"actuator '{aname}'"
        trn = int(m.actuator_trntype[a])
        if trn not in (int(TRN.mjTRN_JOINT), int(TRN.mjTRN_JOINTINPARENT)):
            kind = TRN(trn).name.removeprefix("mjTRN_").lower()
            raise InputError(source, where, f"acts on a {kind}: only actuators on hinge "
                             "and slide joints are supported")
        jid = int(m.actuator_trnid[a][0])
        jname = model.names[joint_ids[jid]]
        if int(m.jnt_type[jid]) not in (JT.mjJNT_HINGE, JT.mjJNT_SLIDE):
            raise InputError(source, where, f"acts on joint '{jname}', which is not a "
                             "hinge or a slide (only one-dof joints can be actuated)")
        if jid in by_joint:
            raise InputError(source, where, f"acts on joint '{jname}' as actuator "
                             f"'{by_joint[jid]}' does (one actuator per joint)")
        by_joint[jid] = aname
        g = float(m.actuator_gear[a][0])
        actuated.append(jname)
        gear.append(g)
        dof = int(m.jnt_dofadr[jid])
        armature[dof] += float(act_armature[a]) * g * g  # reflected, as MuJoCo applies it
        damping[dof] += float(act_damping[a]) * g * g
        rating = _effort_range(m, a, jid, mujoco)
        negative.append(np.nan)
        if rating is not None:  # the joint's rating: what the actuator can put on it
            lo, hi = rating
            limit = np.array(model.effortLimit, dtype=float)
            limit[dof] = hi
            model.effortLimit = limit
            if lo != hi:  # an asymmetric range: the negative side's bound apart
                negative[-1] = lo
        if np.any(act_dampingpoly[a] != 0):
            notes.append(f"the nonlinear damping of actuator '{aname}' is not modelled")

    # --- what no loopdyn model holds ------------------------------------------------------
    dampingpoly = _field(m, "dof_dampingpoly", (m.nv, 1))
    stiffnesspoly = _field(m, "jnt_stiffnesspoly", (m.njnt, 1))
    stiffness, spring_zero = np.zeros(m.nv), np.zeros(m.nv)
    for jid, pj in joint_ids.items():
        jname = model.names[pj]
        dofs = range(int(m.jnt_dofadr[jid]), int(m.jnt_dofadr[jid]) + int(model.nvs[pj]))
        if any(m.dof_frictionloss[d] != 0 for d in dofs):
            notes.append(f"frictionloss of joint '{jname}' is not modelled")
        if any(np.any(dampingpoly[d] != 0) for d in dofs):
            notes.append(f"the nonlinear damping of joint '{jname}' is not modelled")
        one_axis = int(m.jnt_type[jid]) in (JT.mjJNT_HINGE, JT.mjJNT_SLIDE)
        if m.jnt_stiffness[jid] != 0 and one_axis and not np.any(stiffnesspoly[jid] != 0):
            d0 = int(m.jnt_dofadr[jid])  # a linear spring about MuJoCo's qpos_spring
            stiffness[d0] = float(m.jnt_stiffness[jid])
            spring_zero[d0] = float(m.qpos_spring[int(m.jnt_qposadr[jid])])
        elif m.jnt_stiffness[jid] != 0 or np.any(stiffnesspoly[jid] != 0):
            notes.append(f"the stiffness (spring) of joint '{jname}' is not modelled")
        if int(m.jnt_type[jid]) == JT.mjJNT_FREE:
            d0 = int(m.jnt_dofadr[jid])
            for label, arr in (("armature", armature), ("damping", damping)):
                if np.ptp(arr[d0:d0 + 3]) != 0:
                    notes.append(f"the linear {label} of free joint '{jname}' differs per "
                                 "axis: MuJoCo applies it in world axes, loopdyn in the "
                                 "body's")
    for b in range(1, m.nbody):
        if m.body_gravcomp[b] != 0:
            notes.append(f"the gravity compensation of body '{body_names[b]}' is not "
                         "modelled")
    for t in range(m.ntendon):
        passive = [_field(m, f"tendon_{f}", (m.ntendon,))[t]
                   for f in ("stiffness", "damping", "frictionloss", "armature")]
        if any(np.any(np.asarray(x) != 0) for x in passive):
            tname = name_of(obj.mjOBJ_TENDON, t) or f"tendon {t + 1}"
            notes.append(f"the passive forces and armature of tendon '{tname}' are not "
                         "modelled")
    if m.opt.density != 0 or m.opt.viscosity != 0:
        notes.append("fluid forces (density, viscosity) are not modelled")

    # --- start pose ----------------------------------------------------------------------
    qpos, home = np.array(m.qpos0, dtype=float), None
    for k in range(m.nkey):
        if name_of(obj.mjOBJ_KEY, k) == HOME_KEY:
            qpos = np.array(m.key_qpos[k], dtype=float)
            if not np.all(np.isfinite(qpos)):
                raise InputError(source, f"keyframe '{HOME_KEY}'", "qpos is not finite")
            home = {actuated[i]: float(qpos[int(m.jnt_qposadr[jid])])
                    for i, jid in enumerate(by_joint)}
            break
    q_guess = q_from_qpos(m, qpos)
    return MechanismSpec(model_name, model, closures, actuated, gear=gear, q_guess=q_guess,
                         home=home, armature=armature, damping=damping, source=source,
                         effort_negative=negative if np.any(np.isfinite(negative)) else None,
                         notes=notes, friction=np.array(m.dof_frictionloss, dtype=float),
                         stiffness=stiffness if np.any(stiffness) else None,
                         spring_zero=spring_zero)
