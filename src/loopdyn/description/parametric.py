"""Parametric robot files (``.toml``) -> :class:`RobotDescription` with generated leg URDFs.

The schema is documented in the README ("Your own robot") and docs/DESCRIPTIONS.md. Three
leg architectures are built, each a six-joint serial chain whose passive joints are all
zero at the home pose (the chain frames are aligned with the home leg):

- ``UPS``: universal (x, y) at the base anchor, actuated prismatic along the leg
  (joint value = distance between the joint centres [m]), spherical (x, y, z) at the
  platform anchor.
- ``RUS``: actuated revolute crank at the base (servo shaft), universal at the crank
  tip, a rod of fixed length, spherical at the platform anchor.
- ``SRU``: the seed's Fig. 12.2 leg: spherical at the base anchor, thigh, actuated
  knee revolute (axis perpendicular to the line from the spherical to the universal
  centre), shank, universal at the platform anchor.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..documents import read_toml
from ..errors import InputError
from ..fileutil import read_input_text
from ..spatial import Pose, orthonormal_from_z, rotation_from_rpy
from .schema import LegDescription, PlatformInertia, RobotDescription
from .toml_table import _Body, _body, _check_inertia, _Table
from .urdf_out import JointSpec, LinkSpec, Visual, urdf_text

ARCHITECTURES = ("UPS", "RUS", "SRU")

_TOP_KEYS = {"name", "architecture", "gravity", "source", "base", "platform", "home", "leg"}
_ANCHOR_KEYS = {"radius", "angles_deg", "z", "points"}
_PLATFORM_KEYS = _ANCHOR_KEYS | {"mass", "com", "inertia"}
_HOME_KEYS = {"xyz", "rpy"}
_LEG_KEYS = {
    "UPS": {"stroke", "universal_range", "spherical_range", "cross", "cylinder", "rod",
            "ball", "actuator_damping", "passive_damping", "effort", "velocity"},
    "RUS": {"crank_length", "rod_length", "crank_directions_deg", "crank_range",
            "universal_range", "spherical_range", "crank", "cross", "rod", "ball",
            "actuator_damping", "passive_damping", "effort", "velocity"},
    "SRU": {"thigh_length", "shank_length", "knee_sign", "knee_range", "spherical_range",
            "universal_range", "ball", "thigh", "shank", "cross", "actuator_damping",
            "passive_damping", "effort", "velocity"},
}

_GREY = (0.55, 0.57, 0.6, 1.0)
_STEEL = (0.75, 0.77, 0.8, 1.0)
_ORANGE = (0.95, 0.55, 0.1, 1.0)
_JOINT = (0.25, 0.3, 0.35, 1.0)


def _anchors(t: _Table) -> np.ndarray:
    if t.has("points"):
        return t.array("points", (6, 3))
    r = t.number("radius", positive=True)
    ang = np.radians(t.array("angles_deg", (6,)))
    z = t.number("z", 0.0)
    return np.column_stack([r * np.cos(ang), r * np.sin(ang), np.full(6, z)])


def load_parametric(path: str | Path, *, text: str | None = None) -> RobotDescription:
    """Read a parametric robot file and generate its six leg URDFs.

    Raises:
        InputError: Malformed TOML, a missing, unknown or invalid key (file and key named).
    """
    path = Path(path)
    if text is None:
        text = read_input_text(path)
    data = read_toml(text, path)
    top = _Table(str(path), "", data, _TOP_KEYS)
    name = top.string("name", path.stem)
    arch = top.string("architecture").upper()
    if arch not in ARCHITECTURES:
        raise top.error("architecture", f"'{arch}' is not one of {', '.join(ARCHITECTURES)}")
    gravity = top.array("gravity", (3,), [0.0, 0.0, -9.81])
    base_pts = _anchors(top.table("base", _ANCHOR_KEYS))
    pt = top.table("platform", _PLATFORM_KEYS)
    plat_pts = _anchors(pt)
    mass = pt.number("mass", positive=True)
    com = pt.array("com", (3,), [0.0, 0.0, 0.0])
    inertia = pt.array("inertia", (3, 3))
    _check_inertia(pt, "inertia", mass, inertia)
    ht = top.table("home", _HOME_KEYS)
    home = Pose(ht.array("xyz", (3,)), rotation_from_rpy(ht.array("rpy", (3,), [0, 0, 0])))
    leg = top.table("leg", _LEG_KEYS[arch])
    build = {"UPS": _ups_leg, "RUS": _rus_leg, "SRU": _sru_leg}[arch]
    for table, pts in (("base", base_pts), ("platform", plat_pts)):
        gaps = np.linalg.norm(pts[:, None] - pts[None, :], axis=2) + np.eye(6)
        if gaps.min() < 1e-6:
            i, j = np.unravel_index(int(np.argmin(gaps)), gaps.shape)
            raise InputError(path, f"key {table}", f"anchors {i + 1} and {j + 1} coincide")
        centred = pts - pts.mean(axis=0)
        if np.linalg.svd(centred, compute_uv=False)[1] < 1e-6 * np.abs(centred).max():
            raise InputError(path, f"key {table}", "the six anchors are collinear")
    legs = []
    for i in range(6):
        b, p_world = base_pts[i], home.apply(plat_pts[i])
        if np.linalg.norm(p_world - b) < 1e-6:
            raise InputError(path, f"leg {i + 1}", "base and platform anchors coincide at home")
        legs.append(build(leg, i, b, p_world, home))
    return RobotDescription(
        name=name,
        gravity=gravity,
        platform=PlatformInertia(mass, com, inertia),
        home=home,
        legs=tuple(legs),
        source=str(path),
        parametric_text=text,
    )


def _link(name: str, body: _Body, *visuals: Visual) -> LinkSpec:
    return LinkSpec(name, body.mass, tuple(body.com), body.inertia, tuple(visuals))


def _finish(leg_no: int, base: Pose, tip_world: Pose, home: Pose, links, joints,
            actuated: str, q_home: list[float]) -> LegDescription:
    name = f"leg{leg_no}"
    return LegDescription(
        name=name,
        urdf_text=urdf_text(name, links, joints),
        urdf_name=f"{name}.urdf",
        base=base,
        end_frame=f"{name}_tip",
        end_in_platform=home.inverse() * tip_world,
        actuated_joint=actuated,
        q_home=np.array(q_home, dtype=float),
    )


def _common(leg: _Table) -> tuple[float, float, float, float]:
    return (leg.number("actuator_damping", 0.0, nonneg=True),
            leg.number("passive_damping", 0.0, nonneg=True),
            leg.number("effort", 1e4, positive=True), leg.number("velocity", 1.0, positive=True))


def _ups_leg(leg: _Table, i: int, a: np.ndarray, b: np.ndarray, home: Pose) -> LegDescription:
    n = f"leg{i + 1}"
    stroke = leg.range("stroke")
    u_rng = leg.range("universal_range", (-0.8, 0.8))
    s_rng = leg.range("spherical_range", (-0.8, 0.8))
    cross = _body(leg, "cross", 0.5)
    cyl = _body(leg, "cylinder", 20.0)
    rod = _body(leg, "rod", 10.0)
    ball = _body(leg, "ball", 0.2)
    c_act, c_pas, effort, vel = _common(leg)
    length = float(np.linalg.norm(b - a))
    if not stroke[0] <= length <= stroke[1]:
        raise leg.error("stroke", f"leg {i + 1} length at home {length:.4f} m is outside "
                        f"the stroke {list(stroke)}")
    R0 = orthonormal_from_z(b - a, hint=np.cross([0.0, 0.0, 1.0], b - a))
    base = Pose(a, R0)
    I, z = Pose.identity(), (0.0, 0.0, 0.0)
    lr = 0.06 * max(1.0, length / 2)  # visual radius scale
    links = [
        LinkSpec(f"{n}_base", visuals=(Visual("cylinder", (2 * lr, 0.04), rgba=_GREY),)),
        _link(f"{n}_cross", cross, Visual("sphere", (1.2 * lr,), rgba=_JOINT)),
        _link(f"{n}_cylinder", cyl, Visual("cylinder", (lr, stroke[0] * 0.8),
              Pose.from_xyz_rpy((0, 0, stroke[0] * 0.4), z), _GREY)),
        _link(f"{n}_rod", rod, Visual("cylinder", (0.6 * lr, stroke[0] * 0.8),
              Pose.from_xyz_rpy((0, 0, -stroke[0] * 0.4), z), _STEEL)),
        _link(f"{n}_ball1", ball, Visual("sphere", (lr,), rgba=_JOINT)),
        _link(f"{n}_ball2", ball),
        LinkSpec(f"{n}_tip"),
    ]
    names = ["u1", "u2", "slide", "s1", "s2", "s3"]
    chain = [l.name for l in links]
    kinds = ["revolute", "revolute", "prismatic", "revolute", "revolute", "revolute"]
    axes = [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
    ranges = [u_rng, u_rng, stroke, s_rng, s_rng, s_rng]
    joints = [
        JointSpec(f"{n}_{names[k]}", kinds[k], chain[k], chain[k + 1], I, axes[k],
                  ranges[k][0], ranges[k][1], effort if k == 2 else 0.0, vel if k == 2 else 0.0,
                  c_act if k == 2 else c_pas)
        for k in range(6)
    ]
    tip = Pose(b, R0)
    return _finish(i + 1, base, tip, home, links, joints, f"{n}_slide",
                   [0, 0, length, 0, 0, 0])


def _rus_leg(leg: _Table, i: int, a: np.ndarray, b: np.ndarray, home: Pose) -> LegDescription:
    n = f"leg{i + 1}"
    h = leg.number("crank_length", positive=True)
    rod_len = leg.number("rod_length", positive=True)
    beta = np.radians(leg.array("crank_directions_deg", (6,))[i])
    c_rng = leg.range("crank_range", (-1.5, 1.5))
    u_rng = leg.range("universal_range", (-1.0, 1.0))
    s_rng = leg.range("spherical_range", (-1.0, 1.0))
    crank = _body(leg, "crank", 0.01, (h / 2, 0.0, 0.0))
    cross = _body(leg, "cross", 0.002)
    rod = _body(leg, "rod", 0.01, (0.0, 0.0, rod_len / 2))
    ball = _body(leg, "ball", 0.002)
    c_act, c_pas, effort, vel = _common(leg)
    x0 = np.array([np.cos(beta), np.sin(beta), 0.0])  # crank at zero angle
    s = np.array([np.sin(beta), -np.cos(beta), 0.0])  # shaft axis: positive angle lifts
    R0 = np.column_stack([x0, np.cross(s, x0), s])  # base frame: x crank, z shaft
    # crank tip C(th) = a + h (cos th x0 + sin th (s x x0)); solve |C - b| = rod_len
    d = a - b
    y0 = np.cross(s, x0)
    p_, q_, r_ = 2 * h * (d @ x0), 2 * h * (d @ y0), rod_len**2 - d @ d - h * h
    amp = np.hypot(p_, q_)
    if amp < 1e-12 or abs(r_) > amp:
        raise leg.error("rod_length", f"leg {i + 1} cannot reach its platform anchor at home "
                        f"(rod {rod_len} m, crank {h} m)")
    phi0, dphi = np.arctan2(q_, p_), np.arccos(r_ / amp)
    th = min((phi0 + dphi, phi0 - dphi), key=lambda v: abs(np.angle(np.exp(1j * v))))
    th = float(np.angle(np.exp(1j * th)))
    if not c_rng[0] <= th <= c_rng[1]:
        raise leg.error("crank_range", f"leg {i + 1} home crank angle {th:.4f} rad is outside")
    Rc = R0 @ np.array([[np.cos(th), -np.sin(th), 0], [np.sin(th), np.cos(th), 0], [0, 0, 1]])
    tipc = a + Rc @ np.array([h, 0.0, 0.0])
    Rrod = orthonormal_from_z(b - tipc, hint=s)
    u_origin = Pose(np.array([h, 0.0, 0.0]), Rc.T @ Rrod)
    I, z = Pose.identity(), (0.0, 0.0, 0.0)
    lr = 0.004
    links = [
        LinkSpec(f"{n}_base", visuals=(Visual("box", (0.02, 0.04, 0.03),
                 Pose.from_xyz_rpy((0, 0, -0.02), z), _GREY),)),
        _link(f"{n}_crank", crank, Visual("box", (h, 0.008, 0.004),
              Pose.from_xyz_rpy((h / 2, 0, 0), z), _GREY)),
        _link(f"{n}_cross", cross, Visual("sphere", (1.5 * lr,), rgba=_JOINT)),
        _link(f"{n}_rod", rod, Visual("cylinder", (0.5 * lr, rod_len),
              Pose.from_xyz_rpy((0, 0, rod_len / 2), z), _STEEL)),
        _link(f"{n}_ball1", ball, Visual("sphere", (1.5 * lr,), rgba=_JOINT)),
        _link(f"{n}_ball2", ball),
        LinkSpec(f"{n}_tip"),
    ]
    names = ["crank", "u1", "u2", "s1", "s2", "s3"]
    chain = [l.name for l in links]
    origins = [I, u_origin, I, Pose.from_xyz_rpy((0, 0, rod_len), z), I, I]
    axes = [(0, 0, 1), (1, 0, 0), (0, 1, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
    ranges = [c_rng, u_rng, u_rng, s_rng, s_rng, s_rng]
    joints = [
        JointSpec(f"{n}_{names[k]}", "revolute", chain[k], chain[k + 1], origins[k], axes[k],
                  ranges[k][0], ranges[k][1], effort if k == 0 else 0.0, vel if k == 0 else 0.0,
                  c_act if k == 0 else c_pas)
        for k in range(6)
    ]
    tip = Pose(b, Rrod)
    return _finish(i + 1, Pose(a, R0), tip, home, links, joints, f"{n}_crank",
                   [th, 0, 0, 0, 0, 0])


def _sru_leg(leg: _Table, i: int, a: np.ndarray, b: np.ndarray, home: Pose) -> LegDescription:
    n = f"leg{i + 1}"
    l1 = leg.number("thigh_length", positive=True)
    l2 = leg.number("shank_length", positive=True)
    sign = leg.number("knee_sign", 1.0)
    if sign not in (1.0, -1.0):
        raise leg.error("knee_sign", f"must be 1 or -1, got {sign}")
    k_rng = leg.range("knee_range", (-2.8, 2.8))
    s_rng = leg.range("spherical_range", (-0.9, 0.9))
    u_rng = leg.range("universal_range", (-0.9, 0.9))
    ball = _body(leg, "ball", 0.05)
    thigh = _body(leg, "thigh", 2.0, (0.0, 0.0, l1 / 2))
    shank = _body(leg, "shank", 1.5, (0.0, 0.0, l2 / 2))
    cross = _body(leg, "cross", 0.05)
    c_act, c_pas, effort, vel = _common(leg)
    dvec = b - a
    dist = float(np.linalg.norm(dvec))
    cos_k = (dist**2 - l1**2 - l2**2) / (2 * l1 * l2)
    if not -1.0 < cos_k < 1.0:
        raise leg.error("thigh_length", f"leg {i + 1}: thigh {l1} m and shank {l2} m cannot "
                        f"span {dist:.4f} m at home")
    knee = sign * float(np.arccos(cos_k))
    if not k_rng[0] <= knee <= k_rng[1]:
        raise leg.error("knee_range", f"leg {i + 1} home knee angle {knee:.4f} rad is outside")
    v_loc = np.array([0.0, -l2 * np.sin(knee), l1 + l2 * np.cos(knee)]) / dist
    ex = np.array([1.0, 0.0, 0.0])
    dh = dvec / dist
    k_axis = np.cross(dh, [0.0, 0.0, 1.0])
    if np.linalg.norm(k_axis) < 1e-9:
        k_axis = np.array([1.0, 0.0, 0.0])
    k_axis /= np.linalg.norm(k_axis)
    R0 = np.column_stack([k_axis, np.cross(dh, k_axis), dh]) @ np.column_stack(
        [ex, np.cross(v_loc, ex), v_loc]).T
    Rk = np.array([[1, 0, 0], [0, np.cos(knee), -np.sin(knee)], [0, np.sin(knee), np.cos(knee)]])
    I, z = Pose.identity(), (0.0, 0.0, 0.0)
    lr = 0.025
    links = [
        LinkSpec(f"{n}_base", visuals=(Visual("cylinder", (2 * lr, 0.03), rgba=_GREY),)),
        _link(f"{n}_ball1", ball, Visual("sphere", (1.4 * lr,), rgba=_JOINT)),
        _link(f"{n}_ball2", ball),
        _link(f"{n}_thigh", thigh, Visual("cylinder", (lr, l1),
              Pose.from_xyz_rpy((0, 0, l1 / 2), z), _GREY)),
        _link(f"{n}_shank", shank, Visual("cylinder", (0.8 * lr, l2),
              Pose.from_xyz_rpy((0, 0, l2 / 2), z), _STEEL),
              Visual("sphere", (1.2 * lr,), rgba=_ORANGE)),
        _link(f"{n}_cross", cross, Visual("sphere", (1.2 * lr,), rgba=_JOINT)),
        LinkSpec(f"{n}_tip"),
    ]
    names = ["s1", "s2", "s3", "knee", "u1", "u2"]
    chain = [l.name for l in links]
    origins = [I, I, I, Pose.from_xyz_rpy((0, 0, l1), z), Pose.from_xyz_rpy((0, 0, l2), z), I]
    axes = [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 0, 0), (1, 0, 0), (0, 1, 0)]
    ranges = [s_rng, s_rng, s_rng, k_rng, u_rng, u_rng]
    joints = [
        JointSpec(f"{n}_{names[k]}", "revolute", chain[k], chain[k + 1], origins[k], axes[k],
                  ranges[k][0], ranges[k][1], effort if k == 3 else 0.0, vel if k == 3 else 0.0,
                  c_act if k == 3 else c_pas)
        for k in range(6)
    ]
    tip = Pose(b, R0 @ Rk)
    return _finish(i + 1, Pose(a, R0), tip, home, links, joints, f"{n}_knee",
                   [0, 0, 0, knee, 0, 0])
