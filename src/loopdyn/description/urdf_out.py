"""Write leg URDF text from a small chain specification (used by parametric robots)."""

from __future__ import annotations

from dataclasses import dataclass, field
from html import escape

import numpy as np

from ..spatial import Pose


@dataclass(frozen=True)
class Visual:
    """A primitive shape: kind 'cylinder' (radius, length along z), 'sphere' or 'box'."""

    kind: str
    size: tuple[float, ...]
    origin: Pose = field(default_factory=Pose.identity)
    rgba: tuple[float, float, float, float] = (0.6, 0.6, 0.65, 1.0)


@dataclass(frozen=True)
class LinkSpec:
    name: str
    mass: float = 0.0
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: np.ndarray | None = None  # 3x3 about the com, link axes
    visuals: tuple[Visual, ...] = ()


@dataclass(frozen=True)
class JointSpec:
    name: str
    kind: str  # revolute | prismatic | continuous | fixed
    parent: str
    child: str
    origin: Pose
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    lower: float = 0.0
    upper: float = 0.0
    effort: float = 0.0
    velocity: float = 0.0
    damping: float = 0.0


def _fmt(values: object) -> str:
    return " ".join(f"{float(v):.17g}" for v in np.ravel(values))


def _origin(pose: Pose) -> str:
    return f'<origin xyz="{_fmt(pose.p)}" rpy="{_fmt(pose.rpy)}"/>'


def _geometry(v: Visual) -> str:
    if v.kind == "cylinder":
        return f'<cylinder radius="{v.size[0]:.17g}" length="{v.size[1]:.17g}"/>'
    if v.kind == "sphere":
        return f'<sphere radius="{v.size[0]:.17g}"/>'
    return f'<box size="{_fmt(v.size)}"/>'


def quoteattr(text: str) -> str:
    """An XML attribute value, quoted and escaped (the standard library's html.escape:
    xml.sax.saxutils would import urllib, 50 ms of start-up)."""
    return f'"{escape(text, quote=True)}"'


def urdf_text(robot_name: str, links: list[LinkSpec], joints: list[JointSpec]) -> str:
    """The URDF document for these links and joints."""
    out = ['<?xml version="1.0"?>', f"<robot name={quoteattr(robot_name)}>"]
    for link in links:
        out.append(f"  <link name={quoteattr(link.name)}>")
        if link.mass > 0.0:
            inertia = np.zeros((3, 3)) if link.inertia is None else np.asarray(link.inertia)
            out.append("    <inertial>")
            out.append(f'      <origin xyz="{_fmt(link.com)}" rpy="0 0 0"/>')
            out.append(f'      <mass value="{link.mass:.17g}"/>')
            out.append(
                f'      <inertia ixx="{inertia[0, 0]:.17g}" ixy="{inertia[0, 1]:.17g}" '
                f'ixz="{inertia[0, 2]:.17g}" iyy="{inertia[1, 1]:.17g}" '
                f'iyz="{inertia[1, 2]:.17g}" izz="{inertia[2, 2]:.17g}"/>'
            )
            out.append("    </inertial>")
        for k, vis in enumerate(link.visuals):
            out.append(f"    <visual name=\"{link.name}_visual{k}\">")
            out.append(f"      {_origin(vis.origin)}")
            out.append(f"      <geometry>{_geometry(vis)}</geometry>")
            out.append(
                f'      <material name="{link.name}_mat{k}"><color rgba="{_fmt(vis.rgba)}"/>'
                "</material>"
            )
            out.append("    </visual>")
        out.append("  </link>")
    for j in joints:
        out.append(f"  <joint name={quoteattr(j.name)} type={quoteattr(j.kind)}>")
        out.append(f"    <parent link={quoteattr(j.parent)}/>")
        out.append(f"    <child link={quoteattr(j.child)}/>")
        out.append(f"    {_origin(j.origin)}")
        if j.kind != "fixed":
            out.append(f'    <axis xyz="{_fmt(j.axis)}"/>')
        if j.kind in ("revolute", "prismatic"):
            out.append(
                f'    <limit lower="{j.lower:.17g}" upper="{j.upper:.17g}" '
                f'effort="{j.effort:.17g}" velocity="{j.velocity:.17g}"/>'
            )
        if j.kind != "fixed" and j.damping > 0.0:
            out.append(f'    <dynamics damping="{j.damping:.17g}"/>')
        out.append("  </joint>")
    out.append("</robot>")
    return "\n".join(out) + "\n"
