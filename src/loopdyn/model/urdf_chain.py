"""Parse a leg URDF (the standard library's XML parser) and extract its six-joint chain,
with validation."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..defaults import MAX_GEAR
from ..errors import InputError

MOVABLE = ("revolute", "continuous", "prismatic")


@dataclass(frozen=True)
class ChainJoint:
    name: str
    kind: str  # revolute | continuous | prismatic
    parent: str
    child: str
    origin: np.ndarray  # 4x4, parent link -> joint (child link) frame
    axis: np.ndarray  # unit, in the joint frame
    lower: float
    upper: float
    damping: float
    effort: float = 0.0  # <limit effort>: the largest |effort| [N or N m]; 0 when none
    velocity: float = 0.0  # <limit velocity>: the largest |rate| [m/s or rad/s]; 0 when none
    friction: float = 0.0  # <dynamics friction>: Coulomb friction [N or N m]
    reduction: float = 1.0  # <transmission> mechanicalReduction: joint effort / motor torque


@dataclass(frozen=True)
class LinkInertial:
    mass: float
    origin: np.ndarray  # 4x4, link -> inertial frame
    inertia: np.ndarray  # 3x3 about the com, inertial-frame axes


@dataclass(frozen=True)
class ParsedChain:
    """The chain root -> end link: six movable joints; every link assigned to a body.

    ``body_of[link]`` is 0 for links fixed to the root, k (1..6) for links moving with
    movable joint k; ``in_body[link]`` is the 4x4 pose of the link in its body frame
    (the body frame of body k is the child link frame of movable joint k; for body 0
    it is the root link frame).
    """

    root: str
    end_link: str
    joints: tuple[ChainJoint, ...]
    body_of: dict[str, int]
    in_body: dict[str, np.ndarray]
    inertials: dict[str, LinkInertial]
    friction: bool
    # pose of movable joint k's frame in body k-1's frame, k = 1..6
    joint_in_parent_body: tuple[np.ndarray, ...]


def _numbers(element, attr: str, count: int, default: str, source, where: str
             ) -> np.ndarray:
    """The ``count`` numbers of an attribute (``default`` when absent)."""
    text = default if element is None else element.get(attr, default)
    try:
        values = np.array([float(v) for v in text.split()], dtype=float)
    except ValueError:
        values = np.zeros(0)
    if values.shape != (count,):
        raise InputError(source, where, f"{attr}=\"{text}\": expected {count} numbers")
    return values


def _number(element, attr: str, default: float, source, where: str) -> float:
    if element is None or element.get(attr) is None:
        return default
    return float(_numbers(element, attr, 1, "", source, where)[0])


def _origin(element, source, where: str) -> np.ndarray:
    """The 4x4 pose of an ``<origin xyz rpy>`` child of ``element`` (identity if none)."""
    from ..spatial import rotation_from_rpy

    origin = element.find("origin")
    m = np.eye(4)
    if origin is not None:
        xyz = _numbers(origin, "xyz", 3, "0 0 0", source, where)
        rpy = _numbers(origin, "rpy", 3, "0 0 0", source, where)
        if not (np.all(np.isfinite(xyz)) and np.all(np.isfinite(rpy))):
            raise InputError(source, where, "invalid <origin> (xyz and rpy take three "
                             "finite numbers each)")
        m[:3, :3], m[:3, 3] = rotation_from_rpy(rpy), xyz
    return m


@dataclass(frozen=True)
class _Joint:
    """A URDF ``<joint>`` as read (values checked later, where their rules are)."""

    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray
    element: object  # the XML element, for the optional children


def _read_urdf(text: str, source: str | Path) -> tuple[list[str], list[_Joint], object]:
    """(link names, joints, the <robot> element) of a URDF text.

    The standard library's XML parser reads the elements the chain needs; the URDF
    rules are checked here and by :func:`parse_leg_urdf` (yourdfpy, which the preview
    uses for visuals, costs a second of imports that a computation does not need).
    """
    from xml.etree import ElementTree

    try:
        root = ElementTree.fromstring(text)
    except ElementTree.ParseError as err:
        line = err.position[0]
        msg = str(err).split(":")[0]
        raise InputError(source, f"line {line}", f"malformed XML: {msg}") from None
    if root.tag != "robot":
        raise InputError(source, None, f"not a valid URDF: the root element is <{root.tag}>, "
                         "expected <robot>")
    links = []
    for link in root.findall("link"):
        name = link.get("name")
        if not name:
            raise InputError(source, None, "not a valid URDF: a <link> without a name")
        links.append(name)
    joints = []
    for j in root.findall("joint"):
        name, kind = j.get("name"), j.get("type")
        if not name or not kind:
            raise InputError(source, f"joint '{name or ''}'", "not a valid URDF: a <joint> "
                             "needs a name and a type")
        ends = []
        for tag in ("parent", "child"):
            e = j.find(tag)
            if e is None or not e.get("link"):
                raise InputError(source, f"joint '{name}'", f"not a valid URDF: no <{tag} "
                                 "link=...>")
            ends.append(e.get("link"))
        where = f"joint '{name}'"
        origin = _origin(j, source, where)
        if np.abs(origin[:3, 3]).max() > 1e6:
            raise InputError(source, where, "invalid <origin> (xyz and rpy take three "
                             "finite numbers each)")
        joints.append(_Joint(name, kind, ends[0], ends[1], origin, j))
    return links, joints, root


def _reductions(robot, source) -> dict[str, float]:
    """Joint name -> the ``mechanicalReduction`` of the ROS ``<transmission>`` that drives
    it (``<actuator><mechanicalReduction>``, or the older form directly under
    ``<transmission>``): joint effort = reduction × motor torque, motor speed =
    reduction × joint rate. Joints without one are left out (a reduction of 1)."""
    out: dict[str, float] = {}
    for tr in robot.findall("transmission"):
        element = tr.find("actuator/mechanicalReduction")
        if element is None:
            element = tr.find("mechanicalReduction")
        if element is None:
            continue
        where = f"transmission '{tr.get('name', '')}'"
        try:
            value = float((element.text or "").strip())
        except ValueError:
            value = np.nan
        if not np.isfinite(value) or value == 0.0:
            raise InputError(source, where, f"mechanicalReduction {element.text!r}: expected "
                             "a finite, non-zero number")
        if not 1.0 / MAX_GEAR <= abs(value) <= MAX_GEAR:
            raise InputError(source, where, f"mechanicalReduction {element.text!r}: a "
                             f"drive's ratio is from {1.0 / MAX_GEAR:g} to {MAX_GEAR:g} in size")
        for joint in tr.findall("joint"):
            if joint.get("name"):
                out[str(joint.get("name"))] = value
    return out


def parse_leg_urdf(text: str, source: str | Path, end_frame: str) -> ParsedChain:
    """Parse and validate a leg URDF.

    Raises:
        InputError: Malformed XML/URDF, a cycle, a floating/planar or mimic joint, a zero
            axis, not exactly six movable joints from the root to ``end_frame`` (the file
            and the element are named).
    """
    links, robot_joints, robot = _read_urdf(text, source)
    if len(set(links)) != len(links):
        dup = next(n for n in links if links.count(n) > 1)
        raise InputError(source, f"link '{dup}'", "link name used twice")
    if end_frame not in links:
        raise InputError(source, f"end_frame '{end_frame}'", "no such link (links: "
                         + ", ".join(links[:12]) + (", …" if len(links) > 12 else "") + ")")
    parent_joint: dict[str, _Joint] = {}
    for j in robot_joints:
        for lk in (j.parent, j.child):
            if lk not in links:
                raise InputError(source, f"joint '{j.name}'", f"names unknown link '{lk}'")
        if j.child in parent_joint:
            raise InputError(source, f"link '{j.child}'", "has two parent joints")
        parent_joint[j.child] = j
    roots = [l for l in links if l not in parent_joint]
    if len(roots) != 1:
        raise InputError(source, None, "the links do not form one tree (a kinematic cycle or "
                         f"{len(roots)} root links)")
    root = roots[0]
    # path from end_frame up to the root
    path, seen, link = [], set(), end_frame
    while link != root:
        if link in seen:
            raise InputError(source, f"link '{link}'", "kinematic cycle")
        seen.add(link)
        j = parent_joint[link]
        path.append(j)
        link = j.parent
    path.reverse()
    for j in robot_joints:
        if j.element.find("mimic") is not None:
            raise InputError(source, f"joint '{j.name}'", "mimic joints are not supported")
        if j.type not in MOVABLE + ("fixed",):
            raise InputError(source, f"joint '{j.name}'", f"type '{j.type}' is not allowed in a "
                             "leg (revolute, continuous, prismatic or fixed)")
    on_path = {j.name for j in path}
    movable = [j for j in path if j.type in MOVABLE]
    for j in robot_joints:
        if j.type in MOVABLE and j.name not in on_path:
            raise InputError(source, f"joint '{j.name}'", f"movable joint off the chain to "
                             f"'{end_frame}' (only fixed joints may branch off)")
    if len(movable) != 6:
        raise InputError(source, f"end_frame '{end_frame}'", f"the chain from '{root}' has "
                         f"{len(movable)} movable joints, expected 6")
    joints = []
    friction = False
    reductions = _reductions(robot, source)
    for j in movable:
        where = f"joint '{j.name}'"
        axis_element = j.element.find("axis")
        try:
            axis = _numbers(axis_element, "xyz", 3, "1 0 0", source, where)
        except InputError:
            axis = np.zeros(0)
        norm = np.linalg.norm(axis) if axis.shape == (3,) else 0.0
        if not np.isfinite(norm) or norm < 1e-9:
            raise InputError(source, where, "zero or invalid axis (three numbers, not all "
                             "zero)")
        lower, upper, effort, velocity = -np.inf, np.inf, 0.0, 0.0
        limit = j.element.find("limit")
        if limit is not None:
            values = {key: _number(limit, key, 0.0, source, where) for key in
                      ("lower", "upper", "effort", "velocity")}
            for key, value in values.items():
                if not np.isfinite(value):
                    raise InputError(source, where, f"limit {key} {value} is not a finite "
                                     "number")
                if key in ("effort", "velocity") and value < 0:
                    raise InputError(source, where, f"limit {key} {value} is negative")
            effort, velocity = values["effort"], values["velocity"]
            if j.type != "continuous":
                # the URDF specification's defaults for a <limit> without lower/upper are 0
                lower, upper = values["lower"], values["upper"]
                if lower > upper:
                    raise InputError(source, where, f"limit lower {lower} > upper {upper}")
        damping, coulomb = 0.0, 0.0
        dynamics = j.element.find("dynamics")
        if dynamics is not None:
            damping = _number(dynamics, "damping", 0.0, source, where)
            coulomb = _number(dynamics, "friction", 0.0, source, where)
            friction = friction or coulomb != 0.0
            if damping < 0.0 or not np.isfinite(damping):
                raise InputError(source, where, f"damping {damping} is negative")
            if coulomb < 0.0 or not np.isfinite(coulomb):
                raise InputError(source, where, f"friction {coulomb} is not a finite, "
                                 "non-negative number")
        joints.append(ChainJoint(j.name, j.type, j.parent, j.child, j.origin, axis / norm,
                                 lower, upper, damping, effort, velocity, coulomb,
                                 reductions.get(j.name, 1.0)))
    # bodies: walk the tree from the root
    children: dict[str, list[_Joint]] = {l: [] for l in links}
    for j in robot_joints:
        children[j.parent].append(j)
    index = {j.name: k + 1 for k, j in enumerate(movable)}
    body_of = {root: 0}
    in_body = {root: np.eye(4)}
    stack = [root]
    while stack:
        link = stack.pop()
        for j in children[link]:
            if j.type == "fixed":
                body_of[j.child] = body_of[link]
                in_body[j.child] = in_body[link] @ j.origin
            else:
                body_of[j.child] = index[j.name]
                in_body[j.child] = np.eye(4)
            stack.append(j.child)
    joint_in_parent = tuple(in_body[j.parent] @ j.origin for j in joints)
    inertials = link_inertials(robot, source)
    return ParsedChain(root, end_frame, tuple(joints), body_of, in_body, inertials, friction,
                       joint_in_parent)


def link_inertials(robot, source: str | Path) -> dict[str, LinkInertial]:
    """Every link's ``<inertial>`` of a URDF's ``<robot>`` element, checked by loopdyn
    itself (a parser that drops a block it cannot read would compute without it): a
    finite mass from 0 to 1e6 kg, a finite inertia tensor of a body (positive, the
    triangle inequality; a massless link's too) and a finite origin.

    Raises:
        InputError: The link and what is wrong named.
    """
    inertials = {}
    for element in robot.findall("link"):
        name = element.get("name")
        inertial = element.find("inertial")
        mass_element = None if inertial is None else inertial.find("mass")
        if mass_element is None:
            continue
        where = f"link '{name}'"
        try:
            mass = _number(mass_element, "value", 0.0, source, where)
        except InputError:
            mass = np.nan
        if mass < 0.0 or not np.isfinite(mass) or mass > 1e6:
            raise InputError(source, where, f"invalid mass {mass_element.get('value')}")
        inertia = np.zeros((3, 3))
        moments = inertial.find("inertia")
        if moments is not None:
            try:
                (xx, xy, xz, yy, yz, zz) = (_number(moments, k, 0.0, source, where) for k in
                                            ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
            except InputError:
                raise InputError(source, where, "invalid <inertia>") from None
            inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        if not np.all(np.isfinite(inertia)):
            raise InputError(source, where, "invalid <inertia>")
        try:
            origin = _origin(inertial, source, where)
        except InputError:
            raise InputError(source, where, "invalid <inertial><origin>") from None
        if np.abs(origin[:3, 3]).max() > 1e6 or np.abs(inertia).max() > 1e6:
            raise InputError(source, where, "implausibly large <inertial> (an origin or "
                             "inertia beyond 1e6 in SI units)")
        if mass > 0.0 or inertia.any():  # a massless link may not have a wrong inertia either
            ev = np.linalg.eigvalsh(inertia)
            if ev.min() < -1e-12 * max(1.0, ev.max()) or ev[0] + ev[1] < ev[2] * (1 - 1e-6):
                raise InputError(source, where, "inertia is not physical "
                                 f"(principal moments {np.round(ev, 12).tolist()})")
        inertials[name] = LinkInertial(mass, origin, inertia)
    return inertials
