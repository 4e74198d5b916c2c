"""What a mechanism looks like: the visuals of its model file (URDF ``<visual>``s,
MJCF geoms), or, without any, a skeleton of its tree; each link's inertia box."""


from __future__ import annotations

import os
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import InputError
from ..spatial import Array, rotation_from_wxyz
from .meshes import (
    capsule_mesh,
    ellipsoid_mesh,
    homogeneous,
    inertia_box,
    load_mesh,
    resolve_mesh,
)
from .scene import LINK_RGBA, Shape

MJCF_DEFAULT_RGBA = (0.5, 0.5, 0.5, 1.0)


MJCF_VISIBLE_GROUPS = 3  # groups 0, 1, 2: what MuJoCo's viewer shows by default


SKELETON_NOTE = ("the model has no visual: drawn as a skeleton of its tree (its joints "
                 "and the segments between them)")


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
    from ..mechanism.mjcf_compiled import _compile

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
        origin = homogeneous(rotation_from_wxyz(m.geom_quat[g]), m.geom_pos[g])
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
        from ..documents import read_json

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
