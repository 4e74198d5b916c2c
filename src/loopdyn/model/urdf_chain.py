"""Parse a leg URDF (lxml + yourdfpy) and extract its six-joint chain, with validation."""

from __future__ import annotations

import io
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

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


def _as_float(value: object, default: float = 0.0) -> float:
    if value is None:
        return default
    return float(value)  # yourdfpy keeps some attributes as strings


def parse_leg_urdf(text: str, source: str | Path, end_frame: str) -> ParsedChain:
    """Parse and validate a leg URDF.

    Raises:
        InputError: Malformed XML/URDF, a cycle, a floating/planar or mimic joint, a zero
            axis, not exactly six movable joints from the root to ``end_frame`` (the file
            and the element are named).
    """
    import yourdfpy
    from lxml import etree

    try:
        etree.fromstring(text.encode("utf-8"))
    except etree.XMLSyntaxError as err:
        raise InputError(source, f"line {err.lineno}", f"malformed XML: {err.msg}") from None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            urdf = yourdfpy.URDF.load(
                io.BytesIO(text.encode("utf-8")), build_scene_graph=False, load_meshes=False,
                build_collision_scene_graph=False, load_collision_meshes=False,
            )
    except Exception as err:  # yourdfpy raises many unrelated types on bad URDF
        raise InputError(source, None, f"not a valid URDF: {err}") from None
    robot = urdf.robot
    links = [l.name for l in robot.links]
    if len(set(links)) != len(links):
        dup = next(n for n in links if links.count(n) > 1)
        raise InputError(source, f"link '{dup}'", "link name used twice")
    if end_frame not in links:
        raise InputError(source, f"end_frame '{end_frame}'", "no such link (links: "
                         + ", ".join(links[:12]) + (", …" if len(links) > 12 else "") + ")")
    parent_joint: dict[str, object] = {}
    for j in robot.joints:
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
    for j in robot.joints:
        if j.mimic is not None:
            raise InputError(source, f"joint '{j.name}'", "mimic joints are not supported")
        if j.type not in MOVABLE + ("fixed",):
            raise InputError(source, f"joint '{j.name}'", f"type '{j.type}' is not allowed in a "
                             "leg (revolute, continuous, prismatic or fixed)")
    on_path = {j.name for j in path}
    movable = [j for j in path if j.type in MOVABLE]
    for j in robot.joints:
        if j.type in MOVABLE and j.name not in on_path:
            raise InputError(source, f"joint '{j.name}'", f"movable joint off the chain to "
                             f"'{end_frame}' (only fixed joints may branch off)")
    if len(movable) != 6:
        raise InputError(source, f"end_frame '{end_frame}'", f"the chain from '{root}' has "
                         f"{len(movable)} movable joints, expected 6")
    for j in robot.joints:
        if j.origin is not None:
            origin = np.asarray(j.origin, dtype=float)
            if origin.shape != (4, 4) or not np.all(np.isfinite(origin)) or np.abs(
                    origin[:3, 3]).max() > 1e6:
                raise InputError(source, f"joint '{j.name}'", "invalid <origin> (xyz and rpy "
                                 "take three finite numbers each)")
    joints = []
    friction = False
    for j in movable:
        try:
            axis = np.array([1.0, 0.0, 0.0] if j.axis is None else j.axis, dtype=float)
        except (TypeError, ValueError):
            axis = np.zeros(0)
        norm = np.linalg.norm(axis) if axis.shape == (3,) else 0.0
        if not np.isfinite(norm) or norm < 1e-9:
            raise InputError(source, f"joint '{j.name}'", "zero or invalid axis (three "
                             "numbers, not all zero)")
        lower, upper = -np.inf, np.inf
        if j.type != "continuous" and j.limit is not None:
            # the URDF specification's defaults for a <limit> without lower/upper are 0
            lower, upper = _as_float(j.limit.lower, 0.0), _as_float(j.limit.upper, 0.0)
            if lower > upper:
                raise InputError(source, f"joint '{j.name}'", f"limit lower {lower} > upper {upper}")
        damping = 0.0
        if j.dynamics is not None:
            damping = _as_float(j.dynamics.damping)
            friction = friction or _as_float(j.dynamics.friction) != 0.0
            if damping < 0.0 or not np.isfinite(damping):
                raise InputError(source, f"joint '{j.name}'", f"damping {damping} is negative")
        origin = np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float)
        joints.append(ChainJoint(j.name, j.type, j.parent, j.child, origin, axis / norm,
                                 lower, upper, damping))
    # bodies: walk the tree from the root
    children: dict[str, list] = {l: [] for l in links}
    for j in robot.joints:
        children[j.parent].append(j)
    index = {j.name: k + 1 for k, j in enumerate(movable)}
    body_of = {root: 0}
    in_body = {root: np.eye(4)}
    stack = [root]
    while stack:
        link = stack.pop()
        for j in children[link]:
            origin = np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float)
            if j.type == "fixed":
                body_of[j.child] = body_of[link]
                in_body[j.child] = in_body[link] @ origin
            else:
                body_of[j.child] = index[j.name]
                in_body[j.child] = np.eye(4)
            stack.append(j.child)
    joint_in_parent = tuple(in_body[j.parent] @ j.origin for j in joints)
    inertials = {}
    for l in robot.links:
        if l.inertial is None or l.inertial.mass is None:
            continue
        mass = _as_float(l.inertial.mass)
        inertia = np.zeros((3, 3)) if l.inertial.inertia is None else np.asarray(
            l.inertial.inertia, dtype=float)
        if mass < 0.0 or not np.isfinite(mass) or mass > 1e6:
            raise InputError(source, f"link '{l.name}'", f"invalid mass {mass}")
        if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
            raise InputError(source, f"link '{l.name}'", "invalid <inertia>")
        origin = np.eye(4) if l.inertial.origin is None else np.asarray(l.inertial.origin,
                                                                         dtype=float)
        if origin.shape != (4, 4) or not np.all(np.isfinite(origin)):
            raise InputError(source, f"link '{l.name}'", "invalid <inertial><origin>")
        if mass > 0.0:
            ev = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
            if ev.min() < -1e-12 * max(1.0, ev.max()) or ev[0] + ev[1] < ev[2] * (1 - 1e-6):
                raise InputError(source, f"link '{l.name}'", "inertia is not physical "
                                 f"(principal moments {np.round(ev, 12).tolist()})")
        origin = np.eye(4) if l.inertial.origin is None else np.asarray(l.inertial.origin)
        inertials[l.name] = LinkInertial(mass, origin, inertia)
    return ParsedChain(root, end_frame, tuple(joints), body_of, in_body, inertials, friction,
                       joint_in_parent)
