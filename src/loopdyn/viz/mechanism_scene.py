"""Any mechanism (MJCF, URDF with loop closures, a mechanism file) as a :class:`Scene`,
drawn with the model's own visuals, at home or along a trajectory.

The loaders of :mod:`loopdyn.mechanism` build Pinocchio trees only; what a file says
about looks is read here, from the same file, without touching them:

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
import itertools
import os
import re
import urllib.parse
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..defaults import DEFAULT_RATE
from ..errors import InputError
from ..spatial import Array, rotation_from_wxyz
from .scene import LINK_RGBA, EffortLegend, Node, Scene, Shape, effort_rgb, frame_indices

ACTUATOR_RGBA = (0.25, 0.25, 0.28, 1.0)  # actuator markers without efforts (home pose)
CLOSURE_RGBA = (0.08, 0.08, 0.08, 1.0)
INERTIA_SHAPE = "inertia"  # the name of a link's inertia box
NO_LIMIT = 1e300  # Pinocchio's "no effort limit" is the largest double
MJCF_DEFAULT_RGBA = (0.5, 0.5, 0.5, 1.0)
MJCF_VISIBLE_GROUPS = 3  # groups 0, 1, 2: what MuJoCo's viewer shows by default
SEGMENTS = 24  # around the axis of a capsule or an ellipsoid
SKELETON_NOTE = ("the model has no visual: drawn as a skeleton of its tree (its joints "
                 "and the segments between them)")


# --- geometry -------------------------------------------------------------------------
def homogeneous(R: Array | None = None, p: Array | None = None) -> Array:
    H = np.eye(4)
    if R is not None:
        H[:3, :3] = R
    if p is not None:
        H[:3, 3] = p
    return H


def _lathe(profile: list[tuple[float, float]], segments: int = SEGMENTS
           ) -> tuple[Array, Array]:
    """A closed surface of revolution about z from its profile (radius, z), top to
    bottom, starting and ending on the axis (radius 0): (vertices, faces), faces
    counter-clockwise seen from outside."""
    ang = 2.0 * np.pi * np.arange(segments) / segments
    verts: list[Array] = []
    rings: list[list[int]] = []
    for r, z in profile:
        if r == 0.0:
            rings.append([len(verts)])
            verts.append(np.array([0.0, 0.0, z]))
        else:
            rings.append(list(range(len(verts), len(verts) + segments)))
            verts.extend(np.column_stack([r * np.cos(ang), r * np.sin(ang),
                                          np.full(segments, z)]))
    faces = []
    for a, b in itertools.pairwise(rings):
        for k in range(segments):
            k1 = (k + 1) % segments
            if len(a) == 1:
                faces.append((a[0], b[k], b[k1]))
            elif len(b) == 1:
                faces.append((b[0], a[k1], a[k]))
            else:
                faces.append((a[k], b[k], b[k1]))
                faces.append((a[k], b[k1], a[k1]))
    return np.array(verts), np.array(faces, dtype=np.int64)


def capsule_mesh(radius: float, length: float, rings: int = 6) -> tuple[Array, Array]:
    """A capsule along z: a cylinder of ``length`` between two half-spheres of
    ``radius``, centred on the origin (URDF's and MuJoCo's convention)."""
    half = 0.5 * length
    phi = np.linspace(0.5 * np.pi, 0.0, rings + 1)
    top = [(radius * np.cos(p), half + radius * np.sin(p)) for p in phi]
    bottom = [(r, -z) for r, z in reversed(top)]
    top[0] = (0.0, half + radius)
    bottom[-1] = (0.0, -half - radius)
    return _lathe(top + bottom)


def ellipsoid_mesh(radii: Array, rings: int = 12) -> tuple[Array, Array]:
    """An ellipsoid of semi-axes ``radii`` along x, y, z."""
    phi = np.linspace(0.5 * np.pi, -0.5 * np.pi, rings + 1)
    profile = [(0.0 if k in (0, rings) else float(np.cos(p)), float(np.sin(p)))
               for k, p in enumerate(phi)]
    V, F = _lathe(profile)
    return V * np.asarray(radii, dtype=float), F


def inertia_box(mass: float, com: Array, inertia: Array,
                rgba: tuple[float, float, float, float] = LINK_RGBA,
                name: str = INERTIA_SHAPE) -> Shape | None:
    """The box of uniform density with this mass and rotational inertia (about the
    centre of mass ``com``, in the link frame's axes): edges along the principal axes,
    lengths ``a_i = sqrt(6 (I_1 + I_2 + I_3 - 2 I_i) / m)``. None for no mass or no
    inertia (a point mass)."""
    m = float(mass)
    I = 0.5 * (np.asarray(inertia, dtype=float) + np.asarray(inertia, dtype=float).T)
    if not (np.isfinite(m) and m > 0 and np.all(np.isfinite(I))):
        return None
    w, V = np.linalg.eigh(I)
    if np.linalg.det(V) < 0:
        V[:, 0] = -V[:, 0]
    edges = np.sqrt(np.clip(6.0 * (w.sum() - 2.0 * w) / m, 0.0, None))
    if not edges.max() > 0:
        return None
    edges = np.maximum(edges, 1e-3 * edges.max())  # a flat inertia: a thin plate
    return Shape(name, "box", tuple(float(e) for e in edges), rgba,
                 homogeneous(V, np.asarray(com, dtype=float)))


def shape_corners(shape: Shape) -> Array:
    """Corners (8, 3) of a box around ``shape``, in its node frame."""
    if shape.vertices is not None and len(shape.vertices):
        lo, hi = shape.vertices.min(axis=0), shape.vertices.max(axis=0)
    elif shape.kind == "box":
        hi = 0.5 * np.asarray(shape.size, dtype=float)
        lo = -hi
    elif shape.kind == "cylinder":
        hi = np.array([shape.size[0], shape.size[0], 0.5 * shape.size[1]])
        lo = -hi
    elif shape.kind == "sphere":
        hi = np.full(3, shape.size[0])
        lo = -hi
    elif shape.outline is not None:
        lo, hi = shape.outline.min(axis=0), shape.outline.max(axis=0)
    else:
        lo = hi = np.zeros(3)
    c = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                  for z in (lo[2], hi[2])])
    return c @ shape.origin[:3, :3].T + shape.origin[:3, 3]


# --- mesh files ----------------------------------------------------------------------
def resolve_mesh(filename: str, folder: str | os.PathLike[str]) -> Path | None:
    """The file a URDF ``<mesh filename>`` names, for a URDF in ``folder`` (None when
    no candidate exists, or for a network URL, which is never fetched)."""
    folder = Path(folder).resolve()
    candidates: list[Path] = []
    if filename.startswith("package://"):
        pkg, _, rel = filename[len("package://"):].partition("/")
        if not pkg:  # package:///file: a folder exported with its meshes beside the URDF
            candidates += [folder / rel, folder / "meshes" / rel]
        else:
            for d in (folder, *folder.parents):
                if d.name == pkg:
                    candidates.append(d / rel)
                candidates.append(d / pkg / rel)
            for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep):
                if p:
                    candidates += [Path(p) / pkg / rel] + (
                        [Path(p) / rel] if Path(p).name == pkg else [])
            candidates += [folder / rel, folder / Path(rel).name]
    elif filename.startswith("file://"):
        candidates.append(Path(urllib.parse.unquote(urllib.parse.urlparse(filename).path)))
    elif "://" in filename:
        return None
    else:
        p = Path(filename)
        candidates.append(p if p.is_absolute() else folder / p)
    for c in candidates:
        try:
            if c.is_file():
                return c.resolve()
        except (OSError, ValueError):
            continue
    return None


def _dae_unit(path: Path) -> float:
    """A COLLADA file's ``<unit meter>`` (1 when it gives none)."""
    with open(path, "rb") as fh:
        head = fh.read(65536).decode("utf-8", "replace")
    found = re.search(r"<unit\b[^>]*\bmeter\s*=\s*[\"']([^\"']+)[\"']", head)
    try:
        unit = float(found.group(1)) if found else 1.0
    except ValueError:
        return 1.0
    return unit if np.isfinite(unit) and unit > 0 else 1.0


def load_mesh(path: str | os.PathLike[str], scale: Array = (1.0, 1.0, 1.0)
              ) -> tuple[Array, Array, tuple[float, float, float, float] | None]:
    """A mesh file's triangles, its vertices as in the file times ``scale`` (times a DAE
    file's unit), and its own colour if it has one: (vertices, faces, rgba or None).

    Raises:
        ValueError: trimesh cannot read the file, or it holds no triangle.
    """
    import trimesh

    path = Path(path)
    try:
        mesh = trimesh.load(str(path), force="mesh", process=False)
    except Exception as err:  # noqa: BLE001 (trimesh raises whatever its readers raise)
        raise ValueError(" ".join(str(err).split())[:120] or type(err).__name__) from None
    V = np.asarray(getattr(mesh, "vertices", np.zeros((0, 3))), dtype=float)
    F = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))), dtype=np.int64)
    if V.ndim != 2 or V.shape[1:] != (3,) or F.ndim != 2 or F.shape[1:] != (3,) \
            or not len(F):
        raise ValueError("no triangles in it")
    unit = _dae_unit(path) if path.suffix.lower() == ".dae" else 1.0
    V = V * (np.asarray(scale, dtype=float) * unit)
    rgba = None
    try:
        visual = mesh.visual
        if visual.kind in ("face", "vertex"):
            rgba = tuple(float(c) / 255.0 for c in visual.main_color)
        elif visual.kind == "texture" and visual.material is not None:
            rgba = tuple(float(c) / 255.0 for c in visual.material.main_color)
    except Exception:  # noqa: BLE001 (no usable colour information: the default colour)
        rgba = None
    return V, F, rgba


# --- what the model files say --------------------------------------------------------
@dataclass(frozen=True)
class ModelVisuals:
    """A model file's visuals: shapes per Pinocchio frame (a URDF link or an MJCF body,
    by name), the mesh files drawn or missing, and the effort limits it gives.

    ``actuator_limits``, when given, are the actuated joints' limits in the order of
    :attr:`Mechanism.actuated` [N or N·m, the joint's effort; 0: none], ``limit_source``
    names where limits come from. ``files``: every mesh file read (an output must not
    overwrite one). ``missing``: the mesh names not drawn (each once), replaced by
    inertia boxes.
    """

    kind: str  # "urdf", "mjcf" or "none"
    source: str
    shapes: dict[str, tuple[Shape, ...]]
    missing: tuple[str, ...] = ()
    files: tuple[str, ...] = ()
    actuator_limits: tuple[float, ...] | None = None
    limit_source: str = "URDF"
    notes: tuple[str, ...] = ()
    on_joints: bool = False  # keys are the tree's joint names (their bodies), not frames


def _floats(text: str | None, n: int, default: tuple[float, ...] | None = None
            ) -> tuple[float, ...]:
    if text is None:
        if default is None:
            raise ValueError("missing")
        return default
    vals = tuple(float(x) for x in text.split())
    if len(vals) == 1 and n == 3 and default == (1.0, 1.0, 1.0):  # scale="2"
        vals = vals * 3
    if len(vals) != n or not all(np.isfinite(vals)):
        raise ValueError(f"expected {n} numbers, got {text!r}")
    return vals


def _origin(el: ET.Element | None) -> Array:
    if el is None:
        return np.eye(4)
    xyz = _floats(el.get("xyz"), 3, (0.0, 0.0, 0.0))
    rpy = _floats(el.get("rpy"), 3, (0.0, 0.0, 0.0))
    return homogeneous(pin.rpy.rpyToMatrix(*rpy), np.array(xyz))


def _rgba(material: ET.Element | None, named: dict[str, tuple[float, ...]]
          ) -> tuple[float, float, float, float] | None:
    if material is None:
        return None
    color = material.find("color")
    if color is not None and color.get("rgba"):
        try:
            c = _floats(color.get("rgba"), 4)
            return tuple(float(np.clip(x, 0.0, 1.0)) for x in c)  # type: ignore[return-value]
        except ValueError:
            return None
    return named.get(material.get("name") or "")  # type: ignore[return-value]


def _urdf_inertial(link: ET.Element) -> tuple[float, Array, Array] | None:
    """(mass, centre of mass, inertia about it in the link's axes) of a URDF link."""
    el = link.find("inertial")
    if el is None:
        return None
    try:
        mass = float(el.find("mass").get("value"))  # type: ignore[union-attr]
        H = _origin(el.find("origin"))
        i = el.find("inertia")
        g = {k: float(i.get(k, "0")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")} \
            if i is not None else dict.fromkeys(("ixx", "ixy", "ixz", "iyy", "iyz", "izz"), 0.0)
    except (AttributeError, TypeError, ValueError):
        return None
    I = np.array([[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]],
                  [g["ixz"], g["iyz"], g["izz"]]])
    R = H[:3, :3]
    return mass, H[:3, 3], R @ I @ R.T


def _listed(names: list[str], most: int = 8) -> str:
    more = len(names) - most
    return ", ".join(names[:most]) + (f" and {more} more" if more > 0 else "")


def urdf_visuals(path: str | os.PathLike[str], text: str | None = None) -> ModelVisuals:
    """The visuals of a URDF file (see the module), keyed by link name.

    Warns (one line, once per call) naming every mesh file not found or not readable;
    each link with such a mesh is drawn as its inertia box.

    Raises:
        InputError: Not an XML file.
    """
    from ..fileutil import read_input_text

    path = Path(path)
    if text is None:
        text = read_input_text(path)
    try:
        root = ET.fromstring(text)
    except ET.ParseError as err:
        raise InputError(path, None, f"not XML: {err}") from None
    named: dict[str, tuple[float, ...]] = {}
    for mat in root.iter("material"):  # defined at the top or in a visual (urdfdom's way)
        c = _rgba(mat, {})
        if c is not None and mat.get("name"):
            named[mat.get("name")] = c  # type: ignore[index]
    folder = path.parent
    shapes: dict[str, tuple[Shape, ...]] = {}
    missing: list[str] = []
    unreadable: dict[str, str] = {}
    cache: dict[tuple[Path, tuple[float, ...]], tuple] = {}
    files: list[str] = []
    notes: list[str] = []
    massless: list[str] = []
    for link in root.findall("link"):
        name = link.get("name") or ""
        inertial = _urdf_inertial(link)
        out: list[Shape] = []
        lost_rgba = None  # the colour of a mesh not drawn: its inertia box's
        for i, vis in enumerate(link.findall("visual")):
            geom = vis.find("geometry")
            child = None if geom is None else next(iter(geom), None)
            if child is None:
                continue
            rgba = _rgba(vis.find("material"), named)
            label = f"visual{i}"
            try:
                origin = _origin(vis.find("origin"))
                tag = child.tag
                if tag == "box":
                    out.append(Shape(label, "box", _floats(child.get("size"), 3),
                                     rgba or LINK_RGBA, origin))
                elif tag == "cylinder":
                    out.append(Shape(label, "cylinder", (float(child.get("radius")),
                                                         float(child.get("length"))),
                                     rgba or LINK_RGBA, origin))
                elif tag == "sphere":
                    out.append(Shape(label, "sphere", (float(child.get("radius")),),
                                     rgba or LINK_RGBA, origin))
                elif tag == "capsule":
                    r, length = float(child.get("radius")), float(child.get("length"))
                    V, F = capsule_mesh(r, length)
                    out.append(Shape(label, "capsule", (r, length), rgba or LINK_RGBA,
                                     origin, vertices=V, faces=F))
                elif tag == "mesh":
                    fname = child.get("filename") or ""
                    scale = _floats(child.get("scale"), 3, (1.0, 1.0, 1.0))
                    found = resolve_mesh(fname, folder)
                    if found is None:
                        if fname not in missing:
                            missing.append(fname)
                        lost_rgba = lost_rgba or rgba or LINK_RGBA
                        continue
                    key = (found, scale)
                    if key not in cache:
                        try:
                            cache[key] = load_mesh(found, scale)
                            files.append(str(found))
                        except ValueError as err:
                            cache[key] = (None, None, str(err))
                    V, F, own = cache[key]
                    if V is None:
                        unreadable.setdefault(fname, own)
                        lost_rgba = lost_rgba or rgba or LINK_RGBA
                        continue
                    out.append(Shape(label, "mesh", scale, rgba or own or LINK_RGBA,
                                     origin, vertices=V, faces=F))
                else:
                    notes.append(f"link '{name}': visual geometry <{tag}> is not drawn")
            except (TypeError, ValueError) as err:
                notes.append(f"link '{name}': visual {i} not drawn ({err})")
        if lost_rgba is not None:
            box = None if inertial is None else inertia_box(*inertial, rgba=lost_rgba)
            if box is None:
                massless.append(name)
            else:
                out.append(box)
        if out:
            shapes[name] = tuple(out)
    if missing or unreadable:
        parts = []
        if missing:
            parts.append(f"mesh file{'s' if len(missing) > 1 else ''} not found: "
                         + _listed(missing))
        if unreadable:
            parts.append("mesh file{} not readable: ".format("s" if len(unreadable) > 1
                                                             else "")
                         + _listed([f"{f} ({why})" for f, why in unreadable.items()]))
        tail = "; each link with one drawn as its inertia box"
        if massless:
            tail += f" (no mass, nothing drawn: {', '.join(massless)})"
        warnings.warn(f"{path}: " + "; ".join(parts) + tail, stacklevel=2)
    return ModelVisuals("urdf", str(path), shapes, tuple(missing) + tuple(unreadable),
                        tuple(files), None, "URDF", tuple(notes))


_quat_matrix = rotation_from_wxyz  # MuJoCo quaternions (w, x, y, z)


def mjcf_body_names(m) -> list[str]:
    """The Pinocchio frame name of each MuJoCo body, as :func:`load_mjcf` gives them."""
    import mujoco

    from ..mechanism.mjcf import _unique

    taken: set[str] = {"universe"}
    return [_unique(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or
                    ("world" if b == 0 else f"body{b}"), taken) for b in range(m.nbody)]


def mjcf_visuals(path: str | os.PathLike[str]) -> ModelVisuals:
    """The visuals of an MJCF file from MuJoCo's compiled model (see the module),
    keyed by body frame name.

    Raises:
        InputError: MuJoCo cannot read or compile the file.
    """
    from ..mechanism.mjcf import _compile

    path = Path(path)
    mujoco, m = _compile(path)
    GT = mujoco.mjtGeom
    names = mjcf_body_names(m)
    per_body: dict[int, list[Shape]] = {}
    notes: list[str] = []
    visible = [g for g in range(m.ngeom) if m.geom_group[g] < MJCF_VISIBLE_GROUPS]
    if not visible:  # every geom hidden in MuJoCo's viewer: show them all
        visible = list(range(m.ngeom))
    skipped: set[str] = set()
    for g in visible:
        gtype = int(m.geom_type[g])
        matid = int(m.geom_matid[g])
        rgba = tuple(float(c) for c in m.geom_rgba[g])
        if matid >= 0 and np.allclose(rgba, MJCF_DEFAULT_RGBA):
            rgba = tuple(float(c) for c in m.mat_rgba[matid])
        if rgba[3] <= 0.0:
            continue
        size = np.array(m.geom_size[g], dtype=float)
        origin = homogeneous(_quat_matrix(m.geom_quat[g]), m.geom_pos[g])
        label = f"geom{g}"
        if gtype == GT.mjGEOM_SPHERE:
            s = Shape(label, "sphere", (size[0],), rgba, origin)
        elif gtype == GT.mjGEOM_BOX:
            s = Shape(label, "box", tuple(2.0 * size), rgba, origin)
        elif gtype == GT.mjGEOM_CYLINDER:
            s = Shape(label, "cylinder", (size[0], 2.0 * size[1]), rgba, origin)
        elif gtype == GT.mjGEOM_CAPSULE:
            V, F = capsule_mesh(size[0], 2.0 * size[1])
            s = Shape(label, "capsule", (size[0], 2.0 * size[1]), rgba, origin,
                      vertices=V, faces=F)
        elif gtype == GT.mjGEOM_ELLIPSOID:
            V, F = ellipsoid_mesh(size)
            s = Shape(label, "ellipsoid", tuple(size), rgba, origin, vertices=V, faces=F)
        elif gtype == GT.mjGEOM_MESH:
            mid = int(m.geom_dataid[g])
            va, vn = int(m.mesh_vertadr[mid]), int(m.mesh_vertnum[mid])
            fa, fn = int(m.mesh_faceadr[mid]), int(m.mesh_facenum[mid])
            V = np.array(m.mesh_vert[va:va + vn], dtype=float)
            F = np.array(m.mesh_face[fa:fa + fn], dtype=np.int64)
            s = Shape(label, "mesh", tuple(float(x) for x in m.mesh_scale[mid]), rgba,
                      origin, vertices=V, faces=F)
        else:  # planes (the grid is the floor), height fields, SDFs
            if gtype != GT.mjGEOM_PLANE:
                skipped.add(GT(gtype).name.removeprefix("mjGEOM_").lower())
            continue
        per_body.setdefault(int(m.geom_bodyid[g]), []).append(s)
    if skipped:
        notes.append(f"geoms of type {', '.join(sorted(skipped))} are not drawn")
    limits = []
    for a in range(m.nu):
        jid = int(m.actuator_trnid[a][0])
        gear = abs(float(m.actuator_gear[a][0]))
        lim = np.inf
        if m.actuator_forcelimited[a]:
            lim = min(lim, float(np.abs(m.actuator_forcerange[a]).max()) * gear)
        if 0 <= jid < m.njnt and m.jnt_actfrclimited[jid]:
            lim = min(lim, float(np.abs(m.jnt_actfrcrange[jid]).max()))
        limits.append(lim if np.isfinite(lim) and lim > 0 else 0.0)
    shapes = {names[b]: tuple(v) for b, v in sorted(per_body.items())}
    return ModelVisuals("mjcf", str(path), shapes, (), (), tuple(limits),
                        "MJCF forcerange", tuple(notes))


def model_visuals(model: str | os.PathLike[str], *, loops: str | os.PathLike[str] | None = None
                  ) -> ModelVisuals:
    """The visuals of a MODEL as :func:`loopdyn.mechanism.loading.load_mechanism` takes
    it: an MJCF file, a URDF (with loop closures), a mechanism file (its URDF); none for
    a version-1 robot (a Stewart platform)."""
    from ..loading import model_kind

    kind = model_kind(model, loops)
    if kind == "mjcf":
        return mjcf_visuals(model)
    if kind == "urdf-loops":
        return urdf_visuals(model)
    if kind == "mechanism":
        from ..fileutil import read_json

        data = read_json(Path(model))
        return urdf_visuals(Path(model).parent / str(data["urdf"]))
    if kind == "stewart-legs":  # a Stewart assembly as a mechanism: its legs' URDFs
        from ..loading import load_description

        shapes: dict[str, tuple[Shape, ...]] = {}
        missing: list[str] = []
        files: list[str] = []
        for leg in load_description(model).legs:
            v = urdf_visuals(leg.urdf_path or Path(str(model)), text=leg.urdf_text)
            shapes.update({f"{leg.name}/{link}": s for link, s in v.shapes.items()})
            missing += [m for m in v.missing if m not in missing]
            files += list(v.files)
        return ModelVisuals("urdf", str(model), shapes, tuple(missing), tuple(files))
    return ModelVisuals("none", str(model), {})


def _segment(a: Array, b: Array, radius: float, name: str) -> Shape | None:
    """A capsule from point ``a`` to point ``b`` (None when they coincide)."""
    d = np.asarray(b, dtype=float) - np.asarray(a, dtype=float)
    length = float(np.linalg.norm(d))
    if length < 1e-9:
        return None
    z = d / length
    R = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), z).matrix()
    V, F = capsule_mesh(radius, length)
    return Shape(name, "capsule", (radius, length), LINK_RGBA,
                 homogeneous(R, 0.5 * (np.asarray(a, dtype=float) + np.asarray(b, dtype=float))),
                 vertices=V, faces=F)


def skeleton_visuals(model: pin.Model) -> ModelVisuals:
    """The tree as a skeleton, for models whose file draws nothing: per body (keyed by
    its joint's name) a capsule from its joint to each child joint and to each frame it
    carries (links fixed to it, closure and tool frames), and a sphere at its joint."""
    ends: dict[int, list[Array]] = {j: [] for j in range(model.njoints)}
    for j in range(1, model.njoints):
        ends[int(model.parents[j])].append(np.array(model.jointPlacements[j].translation))
    for f in model.frames:
        if f.type in (pin.FrameType.OP_FRAME, pin.FrameType.FIXED_JOINT) and f.name != "universe":
            ends[int(f.parentJoint)].append(np.array(f.placement.translation))
    longest = max((float(np.linalg.norm(e)) for v in ends.values() for e in v), default=0.0)
    radius = 0.05 * longest if longest > 0 else 0.01
    shapes = {}
    for j in range(model.njoints):
        out = []
        seen: list[Array] = []
        for k, e in enumerate(ends[j]):
            if any(np.allclose(e, s_, atol=1e-9) for s_ in seen):
                continue
            seen.append(e)
            seg = _segment(np.zeros(3), e, radius, f"segment{k}")
            if seg is not None:
                out.append(seg)
        if j > 0:
            out.append(Shape("joint", "sphere", (1.6 * radius,), LINK_RGBA))
        if out:
            shapes[model.names[j]] = tuple(out)
    return ModelVisuals("none", model.name, shapes,
                        notes=(SKELETON_NOTE,), on_joints=True)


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
                                          source=base.source)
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

