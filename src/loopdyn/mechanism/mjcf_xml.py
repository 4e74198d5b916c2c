"""The XML of a mechanism's MJCF export (:mod:`loopdyn.mechanism.mjcf_out`), from the
pieces :mod:`loopdyn.mechanism.mjcf_parts` makes: numbers written in full precision, each
body's ``<inertial>`` (principal moments, a point mass's raised to a floor), its joints
with their limits, damping and armature, the viewing geoms, the sites, the equalities,
the motors and the home keyframe.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from ..errors import ModelError
from ..spatial import Array
from .mjcf_parts import HOME_KEY, _passive, _quat_wxyz

INERTIA_FLOOR = 1e-10  # the smallest principal moment written, relative to m L²


def _num(x: float) -> str:
    x = float(x)
    return "0" if abs(x) < 1e-15 else format(x, ".17g")  # round-off below 1e-15 dropped


def _nums(xs) -> str:
    return " ".join(_num(x) for x in np.ravel(xs))


def _inertial(I: pin.Inertia, size: float) -> dict[str, str]:
    """``<inertial>`` attributes: principal moments and axes; moments below the floor
    (a point mass) raised to it, the triangle inequality kept."""
    m = float(I.mass)
    lam, V = np.linalg.eigh(np.asarray(I.inertia, dtype=float))
    if np.linalg.det(V) < 0:
        V[:, 0] = -V[:, 0]
    floor = max(INERTIA_FLOOR * m * size * size, 1e-14)
    lam = np.maximum(lam, floor)
    for i in range(3):  # MuJoCo checks A + B >= C on the principal moments
        others = lam.sum() - lam[i]
        lam[i] = min(lam[i], others)
    return {"pos": _nums(I.lever), "mass": _num(max(m, 1e-12)), "diaginertia": _nums(lam),
            "quat": _nums(_quat_wxyz(V))}


def _xml(mech, bodies, kept, bname, sites, equalities, size, timestep, integrator, solref,
         solimp, qpos_home, notes) -> str:
    model = mech.model
    root = ET.Element("mujoco", model=mech.name or "mechanism")
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false",
                  autolimits="true")
    opt = ET.SubElement(root, "option", timestep=_num(timestep), integrator=integrator,
                        gravity=_nums(model.gravity.linear))
    ET.SubElement(opt, "flag", contact="disable")
    r = 0.01 * size
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "equality", solref=_nums(solref), solimp=_nums(solimp))
    ET.SubElement(default, "geom", contype="0", conaffinity="0", group="1",
                  rgba="0.55 0.6 0.7 1")
    ET.SubElement(default, "site", size=_num(0.8 * r), rgba="0.9 0.4 0.2 1")
    world = ET.SubElement(root, "worldbody")
    elements = {-1: world}
    for name, M in sites[-1]:
        _site(world, name, M)
    kids: dict[int, list[int]] = {b: [] for b in [-1] + kept}
    for b in kept:
        kids[bodies[b].parent].append(b)
    for b in kept:  # depth first, parents before children: MuJoCo's qpos order
        body = bodies[b]
        el = ET.SubElement(elements[body.parent], "body", name=bname[b],
                           pos=_nums(body.B.translation), quat=_nums(_quat_wxyz(body.B.rotation)))
        elements[b] = el
        ET.SubElement(el, "inertial", _inertial(model.inertias[body.joints[-1]], size))
        for s in body.steps:
            damping, armature = _passive(mech, s)
            attrs = {"name": s.name, "type": s.kind}
            if s.kind in ("hinge", "slide"):
                attrs |= {"axis": _nums(s.X.rotation @ s.axis), "pos": _nums(s.X.translation),
                          "ref": _num(qpos_home[s.qadr])}
                if s.nq == 1:
                    lo = float(model.lowerPositionLimit[s.iq])
                    hi = float(model.upperPositionLimit[s.iq])
                    # a URDF limit without lower and upper reads as [0, 0]: no range
                    if np.isfinite(lo) and np.isfinite(hi) and max(abs(lo), abs(hi)) < 1e100 \
                            and lo < hi:
                        attrs |= {"range": f"{_num(lo)} {_num(hi)}", "limited": "true"}
            elif s.kind == "ball":
                attrs["pos"] = _nums(s.X.translation)
            if damping:
                attrs["damping"] = _num(damping)
            iv, _, k_s, q0_s = mech.springs
            spring = [k for k, i in enumerate(iv) if i == s.iv] if s.nq == 1 else []
            if spring:  # (MuJoCo's qpos of a hinge or slide is loopdyn's joint value)
                attrs["stiffness"] = _num(float(k_s[spring[0]]))
                attrs["springref"] = _num(float(q0_s[spring[0]]))
            if armature:
                attrs["armature"] = _num(armature)
            ET.SubElement(el, "joint", attrs)
        ET.SubElement(el, "geom", type="sphere", size=_num(1.5 * r), pos="0 0 0")
        ends: list[Array] = []  # capsules to the child bodies and the closure sites
        for p in [bodies[c].B.translation for c in kids[b]] + [
                M.translation for name, M in sites[b] if not name.endswith("_axis")]:
            if np.linalg.norm(p) > 2 * r and all(np.linalg.norm(p - e) > r for e in ends):
                ends.append(p)
                ET.SubElement(el, "geom", type="capsule", size=_num(r),
                              fromto=f"0 0 0 {_nums(p)}")
        for name, M in sites[b]:
            _site(el, name, M)
    if equalities:
        eq = ET.SubElement(root, "equality")
        for name, kind, sa, sb in equalities:
            ET.SubElement(eq, kind, name=name, site1=sa, site2=sb)
    act = ET.SubElement(root, "actuator")
    joint_of = {}
    for b in kept:
        for s in bodies[b].steps:
            joint_of.setdefault(s.joint, s.name)
    for name, g in zip(mech.actuated, mech.gear):
        j = model.getJointId(name)
        if j not in joint_of:  # pragma: no cover - actuated joints carry mass
            raise ModelError(f"{mech.source}: actuated joint '{name}' was left out")
        ET.SubElement(act, "motor", name=name, joint=joint_of[j], gear=_num(g))
    key = ET.SubElement(root, "keyframe")
    ET.SubElement(key, "key", name=HOME_KEY, qpos=_nums(qpos_home))
    ET.indent(root, "  ")
    head = "".join(f"<!-- {n.replace('--', '- -')} -->\n" for n in notes)
    return (f"<!-- {mech.name}: exported by loopdyn from {mech.source or mech.name} -->\n"
            + head + ET.tostring(root, encoding="unicode") + "\n")


def _site(parent: ET.Element, name: str, M: pin.SE3) -> None:
    attrs = {"name": name, "pos": _nums(M.translation)}
    if not np.allclose(M.rotation, np.eye(3), atol=0, rtol=0):
        attrs["quat"] = _nums(_quat_wxyz(M.rotation))
    ET.SubElement(parent, "site", attrs)
