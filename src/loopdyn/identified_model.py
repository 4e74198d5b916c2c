"""The identified model in its input's format (``loopdyn identify``): an MJCF file
(MuJoCo's own ``MjSpec``: each body's explicit inertial, the actuated joints'
``damping`` and ``frictionloss``), a URDF (each link's ``<inertial>``, the actuated
joints' ``<dynamics damping friction>``; its loop closures' file copied beside it) or a
mechanism file (its URDF so written, the file pointing to it).

Each Pinocchio joint carries one body of the file (its first: the body or link the joint
moves) and, merged into it, the bodies welded to that one; the identified inertia of
the joint, less the others' (as the file has them), is written as that body's. A model
file of another kind (a Stewart robot's description) is refused in one line.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import InputError
from .identification import body_names
from .inertia import physical
from .spatial import Array, quaternion_from_rotation, rotation_from_wxyz


def moved(dyn: Array, R: Array, p: Array) -> Array:
    """Ten inertial parameters (Pinocchio's order, about frame A's origin in A's axes)
    in frame B, A_M_B = (R, p): linear in the parameters, so that differences of
    inertias move too (Pinocchio's SE3 action needs a mass to divide by)."""
    m, h = dyn[0], np.asarray(dyn[1:4], dtype=float)
    xx, xy, yy, xz, yz, zz = dyn[4:10]
    I_o = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    I_p = (I_o + (m * p @ p - 2 * h @ p) * np.eye(3) - m * np.outer(p, p)
           + np.outer(h, p) + np.outer(p, h))
    I_b = R.T @ I_p @ R
    h_b = R.T @ (h - m * p)
    return np.array([m, *h_b, I_b[0, 0], I_b[0, 1], I_b[1, 1], I_b[0, 2], I_b[1, 2],
                     I_b[2, 2]])


def _inertial(dyn: Array, where: str) -> tuple[float, Array, Array]:
    """(mass, mass centre, inertia about it) of ten parameters about a body's origin.

    Raises:
        InputError: Not a body's (``where`` named)."""
    if not physical(dyn) or dyn[0] <= 0:
        raise InputError(None, where, "the identified inertia is not physical (a mass or "
                         "moment below zero): excite this body more (loopdyn excite) or "
                         "write the report only")
    m = float(dyn[0])
    c = np.asarray(dyn[1:4], dtype=float) / m
    xx, xy, yy, xz, yz, zz = dyn[4:10]
    I_o = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    I_c = I_o - m * ((c @ c) * np.eye(3) - np.outer(c, c))
    return m, c, I_c


def principal(I_c: Array) -> tuple[Array, Array]:
    """(principal moments, rotation to their axes) of an inertia about the mass centre,
    each moment kept below the sum of the others by 1e-6 of it (a body as thin as a
    line is physical with the triangle inequality tight; rounding in the file must not
    break it)."""
    w, V = np.linalg.eigh(0.5 * (I_c + I_c.T))
    if np.linalg.det(V) < 0:
        V[:, 0] = -V[:, 0]
    w = np.maximum(w, 1e-12 * max(float(w.max()), 1e-300))
    short = w[2] * (1 + 1e-6) - (w[0] + w[1])
    if short > 0:  # the largest moment is the only one that can exceed the others' sum
        w[:2] += short / 2
    return w, V


def body_changes(mech, prior: Array, parameters: Array) -> dict[str, tuple[Array, Array]]:
    """Per body carried by a joint: (Δ of its ten parameters in its own frame, the
    joint's placement of it as (R, p)), from the joints' prior and identified ones."""
    model = mech.model
    names = body_names(mech)
    first: dict[int, pin.SE3] = {}
    for f in model.frames:
        if f.type == pin.FrameType.BODY and f.parentJoint not in first:
            first[f.parentJoint] = f.placement
    out = {}
    for j in range(1, model.njoints):
        if j not in first:
            continue
        d = np.asarray(parameters[10 * (j - 1):10 * j]) - np.asarray(prior[10 * (j - 1):10 * j])
        X = first[j]
        out[names[j - 1]] = (moved(d, X.rotation, X.translation), X)
    return out


def friction_values(mech, parameters: Array) -> dict[str, tuple[float, float]]:
    """Per actuated joint (its name in the tree): (viscous damping, Coulomb friction)."""
    n_b = mech.model.njoints - 1
    fric = np.asarray(parameters[10 * n_b:], dtype=float).reshape(-1, 2)
    return {mech.model.names[int(j)]: (float(c), float(f))
            for j, (c, f) in zip(mech.act_j, fric)}


def identified_files(kind: str, source: Path, mech, prior: Array, parameters: Array,
                     folder: Path, loops: Path | None = None) -> list[tuple[Path, str]]:
    """The identified model of ``kind`` (``mjcf``, ``urdf-loops``, ``mechanism``) read
    from ``source``, as (path in ``folder``, text) pairs: the model file and what it
    refers to (a URDF's loop closures, a mechanism file's URDF).

    Raises:
        InputError: Another kind of model, or a body whose identified inertia is not
            physical (named)."""
    changes = body_changes(mech, prior, parameters)
    friction = friction_values(mech, parameters)
    if kind == "mjcf":
        return [(folder / source.name, _mjcf(source, changes, friction))]
    if kind == "urdf-loops":
        out = [(folder / source.name, _urdf(source, changes, friction))]
        given = Path(loops) if loops is not None else source.parent / "robot.yaml"
        if given.is_file():
            out.append((folder / given.name, given.read_text()))
        return out
    if kind == "mechanism":
        import json

        from .documents import read_json

        data = read_json(source)
        urdf = (source.parent / data["urdf"]).resolve()
        data["urdf"] = urdf.name
        return [(folder / source.name, json.dumps(data, indent=2) + "\n"),
                (folder / urdf.name, _urdf(urdf, changes, friction))]
    raise InputError(None, "MODEL", "the identified model is written for MJCF, URDF with "
                     "loops and mechanism files; a Stewart robot's description keeps its "
                     "own inertias: give --report-only (the report has every parameter)")


def _mjcf(source: Path, changes, friction) -> str:
    """The MJCF text with each changed body's explicit ``<inertial>`` and the actuated
    joints' ``damping`` and ``frictionloss``, every number as Python writes it (MuJoCo's
    own writer keeps six digits); asset folders made absolute, so that the file reads
    from anywhere; checked by MuJoCo's compiler."""
    import mujoco

    compiled = mujoco.MjModel.from_xml_path(str(source))
    tree = ET.parse(source)
    root = tree.getroot()
    bodies = {e.get("name"): e for e in root.iter("body")}
    for name, (delta, _) in changes.items():
        b = mujoco.mj_name2id(compiled, mujoco.mjtObj.mjOBJ_BODY, name)
        element = bodies.get(name)
        if b < 0 or element is None:
            raise InputError(source, name, "no body of that name in the file (an unnamed "
                             "body, or one in an included file, cannot be written back)")
        Ri = rotation_from_wxyz(compiled.body_iquat[b])
        own = pin.Inertia(float(compiled.body_mass[b]), np.array(compiled.body_ipos[b]),
                          Ri @ np.diag(compiled.body_inertia[b]) @ Ri.T)
        m, c, I_c = _inertial(own.toDynamicParameters() + delta, f"body '{name}'")
        moments, axes = principal(I_c)
        quat = quaternion_from_rotation(axes)[[3, 0, 1, 2]]  # MuJoCo's w x y z
        for old in element.findall("inertial"):
            element.remove(old)
        element.insert(0, ET.Element("inertial", pos=_text(c), quat=_text(quat),
                                     mass=repr(float(m)), diaginertia=_text(moments)))
    for joint in root.iter("joint"):
        if joint.get("name") in friction:
            c, f = friction[joint.get("name")]
            joint.set("damping", repr(float(c)))
            joint.set("frictionloss", repr(float(f)))
    compiler = root.find("compiler")
    if compiler is None:
        compiler = ET.Element("compiler")
        root.insert(0, compiler)
    if compiler.get("inertiafromgeom") == "true":  # the explicit inertials must count
        compiler.set("inertiafromgeom", "auto")
    base = source.parent.resolve()
    for key in ("meshdir", "texturedir", "assetdir"):
        if compiler.get(key) is not None:
            compiler.set(key, str((base / compiler.get(key)).resolve()))
    if compiler.get("assetdir") is None and compiler.get("meshdir") is None:
        compiler.set("meshdir", str(base))
    if compiler.get("assetdir") is None and compiler.get("texturedir") is None:
        compiler.set("texturedir", str(base))
    text = ET.tostring(root, encoding="unicode") + "\n"
    try:
        mujoco.MjModel.from_xml_string(text)
    except ValueError as err:  # MuJoCo's checks of what is written
        raise InputError(source, None, "the identified model does not compile in MuJoCo: "
                         + " ".join(str(err).split())) from None
    return text


def _text(values) -> str:
    return " ".join(repr(float(a)) for a in values)


def _urdf(source: Path, changes, friction) -> str:
    from .model.urdf_chain import link_inertials

    tree = ET.parse(source)
    root = tree.getroot()
    links = {e.get("name"): e for e in root.findall("link")}
    inertials = link_inertials(root, source)
    for name, (delta, _) in changes.items():
        link = links.get(name)
        if link is None:
            raise InputError(source, name, "no link of that name in the file")
        own = np.zeros(10)
        if name in inertials:  # the file's, as loopdyn reads and checks it
            given = inertials[name]
            R = given.origin[:3, :3]
            own = pin.Inertia(given.mass, given.origin[:3, 3],
                              R @ given.inertia @ R.T).toDynamicParameters()
        for old in link.findall("inertial"):
            link.remove(old)
        m, c, I_c = _inertial(own + delta, f"link '{name}'")
        new = ET.Element("inertial")
        ET.SubElement(new, "origin", xyz=" ".join(repr(float(a)) for a in c), rpy="0 0 0")
        ET.SubElement(new, "mass", value=repr(float(m)))
        ET.SubElement(new, "inertia", **{k: repr(float(I_c[i, j])) for k, (i, j) in (
            ("ixx", (0, 0)), ("ixy", (0, 1)), ("ixz", (0, 2)), ("iyy", (1, 1)),
            ("iyz", (1, 2)), ("izz", (2, 2)))})
        link.insert(0, new)
    joints = {e.get("name"): e for e in root.findall("joint")}
    for name, (c, f) in friction.items():
        joint = joints.get(name)
        if joint is None:
            continue
        dyn = joint.find("dynamics")
        if dyn is None:
            dyn = ET.SubElement(joint, "dynamics")
        dyn.set("damping", repr(float(c)))
        dyn.set("friction", repr(float(f)))
    for mesh in root.iter("mesh"):  # relative meshes still found from the new folder
        name = mesh.get("filename", "")
        if name and "://" not in name and not Path(name).is_absolute():
            mesh.set("filename", str((source.parent / name).resolve()))
    return ET.tostring(root, encoding="unicode", xml_declaration=True) + "\n"
