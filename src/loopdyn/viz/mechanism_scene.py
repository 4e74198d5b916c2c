"""Any mechanism (MJCF, URDF with loop closures, a mechanism file) as a :class:`Scene`,
drawn with the model's own visuals, at home or along a trajectory.

The loaders of :mod:`loopdyn.mechanism` build Pinocchio trees only; what a file says
about looks is read from the same file, without touching them (:mod:`loopdyn.viz.visuals`,
the meshes by :mod:`loopdyn.viz.meshes`; this module draws the scene):

- a URDF (``urdf_visuals``, xml.etree): every ``<link><visual>``, its ``<origin>``,
  ``<material>`` (inline or named at the top level) and geometry: ``box``, ``cylinder``,
  ``sphere``, ``capsule`` (radius, length), ``mesh filename= scale=`` (STL, OBJ, DAE,
  PLY, glTF: whatever trimesh reads, DAE ``<unit meter>`` applied). ``package://pkg/…``
  is looked for in an enclosing folder named ``pkg``, in ``pkg/`` under the URDF's folder
  or any enclosing one, under ``ROS_PACKAGE_PATH``, and beside the URDF;
  ``package:///…`` (no package: onshape-to-robot exports) beside the URDF; plain names
  relative to it. Nothing is fetched from a network. A mesh file that is missing or
  unreadable is reported once (one warning line naming every such file) and its link
  drawn as its inertia box instead: the box of uniform density with the link's mass
  and inertia (URDF ``<inertial>``), along its principal axes at its centre of mass.
- an MJCF file (``mjcf_visuals``, MuJoCo's compiled model): every geom of the groups
  MuJoCo's viewer shows (0, 1, 2) but planes, height fields and SDFs, with its compiled
  size, pose and colour (material or rgba); mesh geoms from the compiled vertices and
  faces (``mesh_vert``, ``mesh_face``: scaled, in the geom frame), so no mesh file is
  read here. The actuators' ``forcerange`` (and the joints' ``actuatorfrcrange``) give
  the effort limits.
- a model with no visual at all: a skeleton of the tree (a capsule from each joint to
  the next joints and to the frames its body carries, a sphere at each joint).

Nodes (one pose per frame: Pinocchio's frame placements, ``oMf``, for the tree's q):

- ``links/<link>``: a link (URDF link, MJCF body) with something drawn, posed by its
  Pinocchio frame; the links moving with an actuated joint are coloured per frame by
  ``|effort| / limit`` (:func:`~loopdyn.viz.scene.effort_rgb`), the limit the joint's
  rating (URDF ``<limit effort>``, MJCF ``forcerange`` × gear) or, without one, the
  largest ``|effort|`` of that joint along the motion;
- ``actuators/<joint>``: a sphere at each actuated joint (its frame), effort coloured;
- ``closures/<k>``: a small dark sphere where closure k holds its two frames together.

``/`` in a name becomes ``|`` in the node's path (meshcat's separator).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..defaults import DEFAULT_RATE
from ..spatial import Array
from .scene import EffortLegend, Node, Scene, Shape, effort_rgb, frame_indices

from .meshes import capsule_mesh, load_mesh, resolve_mesh, shape_corners  # noqa: F401
from .visuals import ModelVisuals, model_visuals, skeleton_visuals, urdf_visuals  # noqa: F401

ACTUATOR_RGBA = (0.25, 0.25, 0.28, 1.0)  # actuator markers without efforts (home pose)
CLOSURE_RGBA = (0.08, 0.08, 0.08, 1.0)
NO_LIMIT = 1e300  # Pinocchio's "no effort limit" is the largest double




# --- the scene ----------------------------------------------------------------------------
@dataclass(frozen=True)
class MechanismScene(Scene):
    """A :class:`Scene` of a mechanism; ``notes`` say what was not drawn as the file
    says. Its bounds hold every shape (not only the nodes' origins)."""

    notes: tuple[str, ...] = field(default=())
    missing: tuple[str, ...] = field(default=())

    def bounds(self, frame: int = 0) -> tuple[Array, Array]:
        points = []
        for n in self.nodes:
            H = n.poses[frame]
            points.append(H[:3, 3][None])
            for s in n.shapes:
                points.append(shape_corners(s) @ H[:3, :3].T + H[:3, 3])
        pts = np.concatenate(points)
        return pts.min(axis=0), pts.max(axis=0)

    def view_bounds(self, frames: int = 40) -> tuple[Array, Array]:
        """The bounds over the motion (about ``frames`` frames, the ends included): what
        the camera frames."""
        idx = np.unique(np.linspace(0, len(self.times) - 1, frames).round().astype(int))
        b = [self.bounds(int(i)) for i in idx]
        return np.min([lo for lo, _ in b], axis=0), np.max([hi for _, hi in b], axis=0)


def _node_path(name: str) -> str:
    return name.replace("/", "|")


def _locate(model: pin.Model, key: str) -> tuple[str, int]:
    """Where a visual's key is in the tree: ("frame", id) for a link/body frame (else any
    frame of that name), ("joint", id) for a joint."""
    if model.existFrame(key, pin.FrameType.BODY):
        return "frame", int(model.getFrameId(key, pin.FrameType.BODY))
    if model.existFrame(key):
        return "frame", int(model.getFrameId(key))
    if model.existJointName(key):
        return "joint", int(model.getJointId(key))
    return "none", -1


def _unit(model: pin.Model, j: int) -> str:
    return "N" if "P" in model.joints[j].shortname().replace("Spherical", "") else "N·m"


def mechanism_scene(asm, visuals: ModelVisuals | None = None, result=None, *,
                    rate: float | None = DEFAULT_RATE) -> MechanismScene:
    """The drawing of an assembled mechanism (``asm``: a
    :class:`~loopdyn.mechanism.loading.Assembled`) at home, or along ``result`` (a
    :class:`~loopdyn.mechanism.dynamics.MechanismInverse`: per sample the tree's q and
    the actuators' efforts φ) with frames at about ``rate`` per second.

    ``visuals``: what the model file draws (:func:`model_visuals`); without one, or
    when it draws nothing, the tree's skeleton (:func:`skeleton_visuals`).
    """
    mech = asm.mech
    model = mech.model
    data = model.createData()
    if visuals is None or not visuals.shapes:
        base = visuals
        visuals = skeleton_visuals(model)
        if base is not None:
            visuals = dataclasses.replace(visuals, notes=base.notes + visuals.notes,
                                          source=base.source,
                                          limit_source=base.kind.upper()
                                          if base.kind in ("urdf", "mjcf") else "model")
    if result is None:
        times = np.zeros(1)
        Q = np.asarray(asm.q_home, dtype=float)[None]
        phi = None
    else:
        keep = frame_indices(np.asarray(result.t, dtype=float), rate)
        times = np.asarray(result.t, dtype=float)[keep]
        Q = np.asarray(result.q, dtype=float)[keep]
        phi = np.asarray(result.phi, dtype=float)[keep] * mech.gear  # the joints' efforts
    n = len(times)
    notes = list(visuals.notes)

    located = []
    unplaced = []
    for key, shapes in visuals.shapes.items():
        where = (("joint", int(model.getJointId(key))) if visuals.on_joints
                 else _locate(model, key))
        if where[0] == "none":
            unplaced.append(key)
        else:
            located.append((key, where, shapes))
    if unplaced:
        notes.append(f"visuals of {', '.join(unplaced)} not drawn: no such frame in the tree")
    act_j = [int(j) for j in mech.act_j]
    closures = list(mech.frame_ids)

    # poses: every link, every actuated joint, every closure, frame by frame
    link_poses = np.empty((len(located), n, 4, 4))
    act_poses = np.empty((len(act_j), n, 4, 4))
    clo_poses = np.empty((len(closures), n, 4, 4))
    for i in range(n):
        pin.framesForwardKinematics(model, data, Q[i])
        for k, (_, (kind, idx), _) in enumerate(located):
            link_poses[k, i] = (data.oMf[idx] if kind == "frame" else data.oMi[idx]).homogeneous
        for k, j in enumerate(act_j):
            act_poses[k, i] = data.oMi[j].homogeneous
        for k, (fa, _) in enumerate(closures):
            clo_poses[k, i] = data.oMf[fa].homogeneous

    legend, frac = None, None
    if phi is not None:
        file_limits = visuals.actuator_limits
        limits, from_file = np.empty(len(act_j)), []
        rated = np.asarray(model.effortLimit, dtype=float)
        for k, j in enumerate(act_j):
            lim = (file_limits[k] if file_limits is not None and len(file_limits) == len(act_j)
                   else float(rated[model.idx_vs[j]]))
            ok = bool(np.isfinite(lim) and 0 < lim < NO_LIMIT)
            peak = float(np.abs(phi[:, k]).max())
            limits[k] = lim if ok else (peak if peak > 0 else 1.0)
            from_file.append(ok)
        frac = np.abs(phi) / limits
        legend = EffortLegend(limits, tuple(_unit(model, j) for j in act_j), tuple(from_file),
                              frac.max(axis=0), names=tuple(mech.actuated),
                              source=visuals.limit_source)

    def joint_of(where: tuple[str, int]) -> int:
        kind, idx = where
        return int(model.frames[idx].parentJoint) if kind == "frame" else idx

    nodes = []
    for k, (key, where, shapes) in enumerate(located):
        j = joint_of(where)
        colors = None
        if frac is not None and j in act_j:
            colors = effort_rgb(frac[:, act_j.index(j)])
        nodes.append(Node(f"links/{_node_path(key)}", tuple(shapes), link_poses[k], colors,
                          link=key))
    draft = MechanismScene(model.name or mech.name, times, tuple(nodes))
    if nodes:
        lo, hi = draft.bounds(0)
    else:
        pts = np.concatenate([act_poses[:, 0, :3, 3], clo_poses[:, 0, :3, 3], np.zeros((1, 3))])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
    length = max(0.5 * float(np.linalg.norm(hi - lo)), 1e-2)

    r_act, r_clo = 0.03 * length, 0.018 * length
    for k in range(len(act_j)):
        colors = None if frac is None else effort_rgb(frac[:, k])
        nodes.append(Node(f"actuators/{_node_path(mech.actuated[k])}",
                          (Shape("marker", "sphere", (r_act,), ACTUATOR_RGBA),),
                          act_poses[k], colors, link=None))
    for k, c in enumerate(mech.closures):
        nodes.append(Node(f"closures/{k + 1}",
                          (Shape("marker", "sphere", (r_clo,), CLOSURE_RGBA),),
                          clo_poses[k], None, link=f"{c.frame_a}|{c.frame_b}"))
    return MechanismScene(model.name or mech.name, times, tuple(nodes), phi, legend, length,
                          notes=tuple(notes), missing=visuals.missing)

