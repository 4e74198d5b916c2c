"""The robot and its motion as plain data: named shapes, one world pose per frame per node.

No meshcat here (style 2.11): :mod:`loopdyn.viz.meshcat_view` only sends a
:class:`Scene`, so what is drawn is tested without a server or a browser.

Nodes:

- ``base``: a plate through the legs' root anchors (world frame, never moves);
- ``platform``: a plate through the platform anchors (the legs' end frames), in the
  platform frame, posed by the trajectory;
- ``legs/<leg>/<link>``: every link of every leg URDF that has a drawable ``<visual>``
  (box, cylinder, sphere), posed by Pinocchio forward kinematics of the leg model at the
  joint values of the leg inverse kinematics. Mesh visuals are skipped with a warning.

With efforts, the links on both sides of each leg's actuated joint carry one colour per
frame, from low to high ``|f| / limit`` (:data:`EFFORT_STOPS`), ``limit`` being the
actuator's URDF ``<limit effort>`` (or the largest ``|f|`` of that leg when the URDF
gives none).
"""

from __future__ import annotations

import io
import warnings
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..defaults import DEFAULT_RATE  # noqa: F401  (re-exported)
from ..errors import InputError, TrajectoryError
from ..io.csvfiles import Efforts, Trajectory
from ..model.leg import LegModel
from ..model.robot import ParallelRobot
from ..spatial import Array

PLATFORM_RGBA = (0.07, 0.64, 0.56, 1.0)  # teal: nothing else in the scene has this hue
BASE_RGBA = (0.42, 0.44, 0.47, 1.0)
LINK_RGBA = (0.6, 0.6, 0.6, 1.0)  # for URDF visuals without a colour
OVER_LIMIT_RGB = (0.85, 0.0, 0.85)  # magenta: |f| above the actuator limit
EFFORT_STOPS = ((0.0, (0.17, 0.38, 0.80)), (0.5, (0.98, 0.85, 0.25)),
                (1.0, (0.84, 0.10, 0.11)))
"""Effort colour map: (fraction of the limit, RGB); blue at rest, yellow at half, red at
the limit; linear in between, :data:`OVER_LIMIT_RGB` beyond."""


@dataclass(frozen=True)
class Shape:
    """One piece of geometry, fixed in its node's frame.

    ``kind`` and ``size`` [m]: ``"box"`` (x, y, z lengths), ``"cylinder"`` (radius,
    length; axis z, as in URDF), ``"sphere"`` (radius,), ``"plate"`` (thickness,): a
    prism whose mid-plane polygon is ``outline`` (m, 3), the plate's normal being
    ``normal``. ``origin`` is the 4x4 pose of the geometry in the node frame.

    A shape with ``vertices`` (k, 3) [m, shape frame] and ``faces`` (m, 3) (vertex
    indices, counter-clockwise seen from outside) is drawn as those triangles, whatever
    its ``kind``: ``"mesh"`` (a mesh file's or an MJCF mesh's vertices, ``size`` the
    scale already applied), ``"capsule"`` (radius, length of the cylinder part; axis
    z), ``"ellipsoid"`` (x, y, z radii).
    """

    name: str
    kind: str
    size: tuple[float, ...]
    rgba: tuple[float, float, float, float]
    origin: Array = field(default_factory=lambda: np.eye(4))
    outline: Array | None = None
    normal: Array | None = None
    vertices: Array | None = None
    faces: Array | None = None


@dataclass(frozen=True)
class Node:
    """A rigid body of the drawing: its shapes and its pose (node -> world) per frame.

    ``colors`` (n_frames, 3) RGB, when set, replaces the shapes' colour frame by frame
    (effort colours). ``leg`` is the 0-based leg index and ``link`` the URDF link name
    for leg links, ``body`` the leg body (0 root … 6 moving with the last joint).
    """

    name: str
    shapes: tuple[Shape, ...]
    poses: Array
    colors: Array | None = None
    leg: int | None = None
    link: str | None = None
    body: int | None = None


@dataclass(frozen=True)
class EffortLegend:
    """What the effort colours mean: per leg (or per actuated joint, ``names``) the limit
    used [N or N·m] and its source (``source``: the file's limit, e.g. a URDF
    ``<limit effort>``)."""

    limits: Array  # (6,)
    units: tuple[str, ...]  # "N" or "N·m" per leg
    from_urdf: tuple[bool, ...]  # limit from <limit effort>, else the largest |f|
    peak: Array  # (6,) largest |f| / limit over the frames
    stops: tuple = EFFORT_STOPS
    over: tuple[float, float, float] = OVER_LIMIT_RGB
    names: tuple[str, ...] | None = None  # the actuated joints (None: legs 1 to 6)
    source: str = "URDF"  # where a limit comes from when ``from_urdf``


@dataclass(frozen=True)
class Scene:
    """Everything the viewer shows: nodes with one pose per frame at ``times`` [s]."""

    robot: str
    times: Array
    nodes: tuple[Node, ...]
    efforts: Array | None = None  # (n_frames, 6) at ``times``
    legend: EffortLegend | None = None
    length: float = 1.0  # [m] a characteristic size, for the camera and grid

    @property
    def animated(self) -> bool:
        return len(self.times) > 1

    def node(self, name: str) -> Node:
        for n in self.nodes:
            if n.name == name:
                return n
        raise KeyError(f"no node {name!r} (nodes: {', '.join(n.name for n in self.nodes)})")

    def bounds(self, frame: int = 0) -> tuple[Array, Array]:
        """Lowest and highest world point of the node origins and plate outlines [m]."""
        points = []
        for n in self.nodes:
            H = n.poses[frame]
            points.append(H[:3, 3])
            for s in n.shapes:
                if s.outline is not None:
                    points.extend((H[:3, :3] @ s.outline.T + H[:3, 3:4]).T)
        pts = np.array(points)
        return pts.min(axis=0), pts.max(axis=0)


# --- geometry helpers ----------------------------------------------------------------
def plate_outline(points: Array) -> tuple[Array, Array]:
    """The anchors in polygon order around their centroid, and the plate normal.

    The normal is that of the best-fit plane, turned to point up (+z) where it can.
    """
    pts = np.asarray(points, dtype=float)
    c = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - c)
    n = vt[2] if np.linalg.norm(vt[2]) > 0 else np.array([0.0, 0.0, 1.0])
    if n[2] < 0 or (n[2] == 0 and n @ np.ones(3) < 0):
        n = -n
    u = vt[0]
    v = np.cross(n, u)
    ang = np.arctan2((pts - c) @ v, (pts - c) @ u)
    return pts[np.argsort(ang)], n / np.linalg.norm(n)


def plate_mesh(shape: Shape) -> tuple[Array, Array]:
    """Triangles of a ``plate`` shape: (vertices (k, 3) in the shape frame, faces (m, 3)).

    Top and bottom faces are fans from the centroid (exact for star-shaped outlines, as
    hexapod anchors are), joined by side quads; every flat face has its own vertices so
    that the viewer's computed normals stay flat.
    """
    P, n, h = shape.outline, shape.normal, 0.5 * shape.size[0]
    m = len(P)
    c = P.mean(axis=0)
    verts: list[Array] = []
    faces: list[tuple[int, int, int]] = []
    for sign in (1.0, -1.0):  # top, bottom: fan from the centroid
        o = len(verts)
        verts.extend(P + sign * h * n)
        verts.append(c + sign * h * n)
        for i in range(m):
            a, b = o + i, o + (i + 1) % m
            faces.append((o + m, a, b) if sign > 0 else (o + m, b, a))
    for i in range(m):  # sides
        k = (i + 1) % m
        o = len(verts)
        verts.extend([P[i] + h * n, P[i] - h * n, P[k] - h * n, P[k] + h * n])
        faces.extend([(o, o + 1, o + 2), (o, o + 2, o + 3)])
    return np.array(verts), np.array(faces, dtype=np.int64)


def effort_rgb(fraction: Array) -> Array:
    """Colours (n, 3) for ``|f| / limit`` values (n,), by :data:`EFFORT_STOPS`."""
    x = np.asarray(fraction, dtype=float)
    xs = np.array([s[0] for s in EFFORT_STOPS])
    cs = np.array([s[1] for s in EFFORT_STOPS])
    rgb = np.column_stack([np.interp(x, xs, cs[:, i]) for i in range(3)])
    rgb[x > 1.0 + 1e-9] = OVER_LIMIT_RGB
    return rgb


# --- URDF visuals ----------------------------------------------------------------------
@dataclass(frozen=True)
class LegVisuals:
    """A leg URDF's drawable visuals per link, and its actuator's effort limit."""

    shapes: dict[str, tuple[Shape, ...]]  # link -> shapes (links with something drawn)
    effort_limit: float  # 0 when the URDF gives none


def leg_visuals(leg: LegModel) -> LegVisuals:
    """The ``<visual>`` shapes of every link of ``leg``'s URDF (yourdfpy), and the
    ``<limit effort>`` of its actuated joint (0 when none); mesh visuals are skipped
    with a warning."""
    import yourdfpy

    source = leg.description.urdf_path or leg.description.urdf_name
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        urdf = yourdfpy.URDF.load(io.BytesIO(leg.description.urdf_text.encode("utf-8")),
                                  build_scene_graph=False, load_meshes=False,
                                  build_collision_scene_graph=False,
                                  load_collision_meshes=False)
    robot = urdf.robot
    named = {m.name: m for m in robot.materials if m.name}
    out: dict[str, tuple[Shape, ...]] = {}
    for link in robot.links:
        shapes = []
        for i, vis in enumerate(link.visuals):
            g = vis.geometry
            name = f"visual{i}"
            origin = np.eye(4) if vis.origin is None else np.array(vis.origin, dtype=float)
            mat = vis.material
            if mat is not None and mat.color is None and mat.name in named:
                mat = named[mat.name]
            rgba = LINK_RGBA if mat is None or mat.color is None else tuple(
                float(c) for c in mat.color.rgba)
            if g.box is not None:
                shapes.append(Shape(name, "box", tuple(float(s) for s in g.box.size), rgba,
                                    origin))
            elif g.cylinder is not None:
                shapes.append(Shape(name, "cylinder", (float(g.cylinder.radius),
                                                       float(g.cylinder.length)), rgba, origin))
            elif g.sphere is not None:
                shapes.append(Shape(name, "sphere", (float(g.sphere.radius),), rgba, origin))
            elif g.mesh is not None:
                warnings.warn(f"{source}: link '{link.name}': mesh visual "
                              f"'{g.mesh.filename}' is not drawn (only box, cylinder and "
                              "sphere are)", stacklevel=3)
        if shapes:
            out[link.name] = tuple(shapes)
    limit = 0.0
    for j in robot.joints:
        if j.name == leg.description.actuated_joint and j.limit is not None:
            limit = float(j.limit.effort or 0.0)
    return LegVisuals(out, limit)


# --- motion ------------------------------------------------------------------------------
def _leg_joints(robot: ParallelRobot, traj: Trajectory) -> Array:
    """Leg joint values (n, 6, 6) along ``traj``, the branch followed from home.

    Raises:
        TrajectoryError: A sample the legs cannot reach (or past a joint limit), named
            by its index, time and the trajectory file.
    """
    from ..dynamics.batched import batched_robot, leg_joints
    from ..spatial import rotation_from_rpy

    R = rotation_from_rpy(traj.rpy)
    try:
        return leg_joints(batched_robot(robot), R, np.asarray(traj.xyz, dtype=float),
                          traj.t, previous=(robot.home, robot.theta_home), from_home=True)
    except TrajectoryError as err:
        raise err.at_source(traj.source) from None


def frame_indices(t: Array, rate: float | None) -> Array:
    """Indices of the samples kept as frames: about ``rate`` per second, ends included."""
    n = len(t)
    if rate is None or n <= 2:
        return np.arange(n)
    if not rate > 0:
        raise InputError(None, "rate", f"must be positive, got {rate}")
    grid = np.arange(t[0], t[-1], 1.0 / rate)
    idx = np.unique(np.concatenate([np.searchsorted(t, grid), [n - 1]]))
    return idx[idx < n]


def _efforts_at(efforts: Efforts, t: Array, n_legs: int) -> Array:
    f = np.asarray(efforts.f, dtype=float)
    te = np.asarray(efforts.t, dtype=float)
    if f.ndim != 2 or f.shape[1] != n_legs:
        raise InputError(efforts.source, None, f"expected {n_legs} effort columns")
    tol = 1e-9 * max(1.0, abs(t[-1]))
    if te[0] > t[0] + tol or te[-1] < t[-1] - tol:
        raise InputError(efforts.source, None, f"efforts cover t = {te[0]:.6g} to "
                         f"{te[-1]:.6g} s, the trajectory t = {t[0]:.6g} to {t[-1]:.6g} s")
    return np.column_stack([np.interp(t, te, f[:, j]) for j in range(n_legs)])


def link_poses(leg: LegModel, q: Array, links: list[str]) -> dict[str, Array]:
    """World poses (4x4) of URDF links for leg joint values ``q``, by Pinocchio FK."""
    pin.forwardKinematics(leg.model, leg.data, np.asarray(q, dtype=float))
    root = leg.description.base.homogeneous()
    out = {}
    for link in links:
        b = leg.chain.body_of[link]
        body = root if b == 0 else leg.data.oMi[b].homogeneous
        out[link] = body @ leg.chain.in_body[link]
    return out


def build_scene(robot: ParallelRobot, traj: Trajectory | None = None,
                efforts: Efforts | None = None, *,
                rate: float | None = DEFAULT_RATE) -> Scene:
    """The drawing of ``robot`` at home, or along ``traj`` (frames at about ``rate`` Hz).

    The whole trajectory is solved (leg inverse kinematics from home, sample by sample)
    before anything is drawn; ``efforts`` (an :class:`~loopdyn.io.csvfiles.Efforts`
    table covering the trajectory's time span) colour the actuated links.

    Raises:
        TrajectoryError: A sample the robot cannot reach, named by index and time.
        InputError: Efforts without a trajectory, or not covering its time span.
    """
    if efforts is not None and traj is None:
        raise InputError(efforts.source, None, "efforts need the trajectory they belong to")
    legs = robot.legs
    if traj is None:
        times = np.zeros(1)
        theta = robot.theta_home[None]
        plat = robot.home.homogeneous()[None]
    else:
        theta_all = _leg_joints(robot, traj)
        keep = frame_indices(np.asarray(traj.t), rate)
        times = np.asarray(traj.t, dtype=float)[keep]
        theta = theta_all[keep]
        from ..spatial import rotation_from_rpy

        plat = np.tile(np.eye(4), (len(keep), 1, 1))
        plat[:, :3, :3] = rotation_from_rpy(np.asarray(traj.rpy)[keep])
        plat[:, :3, 3] = np.asarray(traj.xyz)[keep]
    n = len(times)
    f = None if efforts is None else _efforts_at(efforts, times, len(legs))

    visuals = [leg_visuals(leg) for leg in legs]
    legend = None
    frac = None
    if f is not None:
        limits, from_urdf = np.empty(len(legs)), []
        for j, v in enumerate(visuals):
            ok = v.effort_limit > 0
            peak = float(np.abs(f[:, j]).max())
            limits[j] = v.effort_limit if ok else (peak if peak > 0 else 1.0)
            from_urdf.append(ok)
        frac = np.abs(f) / limits
        units = tuple("N" if leg.prismatic[leg.k] else "N·m" for leg in legs)
        legend = EffortLegend(limits, units, tuple(from_urdf), frac.max(axis=0))

    anchors_base = np.array([leg.description.base.p for leg in legs])
    anchors_plat = np.array([leg.description.end_in_platform.p for leg in legs])
    size = float(np.linalg.norm(anchors_base - anchors_base.mean(axis=0), axis=1).max())
    size = max(size, float(np.linalg.norm(anchors_plat - anchors_plat.mean(axis=0),
                                          axis=1).max()), 1e-3)
    nodes = []
    outline, normal = plate_outline(anchors_base)
    thick = 0.04 * size
    base_plate = Shape("plate", "plate", (thick,), BASE_RGBA, np.eye(4),
                       outline - 0.5 * thick * normal, normal)
    nodes.append(Node("base", (base_plate,), np.tile(np.eye(4), (n, 1, 1))))
    outline, normal = plate_outline(anchors_plat)
    nodes.append(Node("platform", (Shape("plate", "plate", (0.6 * thick,), PLATFORM_RGBA,
                                         np.eye(4), outline, normal),), plat))

    unique = len({leg.name for leg in legs}) == len(legs)
    for j, (leg, vis) in enumerate(zip(legs, visuals)):
        folder = leg.name if unique else f"leg{j + 1}"
        links = list(vis.shapes)
        poses = {link: np.empty((n, 4, 4)) for link in links}
        for i in range(n):
            for link, H in link_poses(leg, theta[i, j], links).items():
                poses[link][i] = H
        actuated = {leg.k, leg.k + 1} - {6}  # bodies on both sides of the actuated joint
        for link in links:
            b = leg.chain.body_of[link]
            colors = None
            if frac is not None and b in actuated:
                colors = effort_rgb(frac[:, j])
            nodes.append(Node(f"legs/{folder}/{link}", vis.shapes[link], poses[link],
                              colors, j, link, b))
    return Scene(robot.name, times, tuple(nodes), f, legend, size)
