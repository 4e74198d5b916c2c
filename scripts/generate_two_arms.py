"""Write the shipped two-arm example, ``urdf/two-arms/``: two UR5 arms of
example-robot-data rigidly holding one box (twelve motors, six degrees of freedom:
redundant actuation).

    python scripts/generate_two_arms.py      # needs example-robot-data (the test extra)

It writes ``two-arms.urdf`` (the UR5 URDF twice, its links and joints prefixed
``left_``/``right_``, without meshes, transmissions or Gazebo tags; the box on a
floating joint), ``two-arms.json`` (the mechanism file: two weld closures of the tool
flanges on the box's grasp frames, the twelve arm joints actuated, the box as the task,
the home assembled), ``trajectory.csv`` (the box: 4 s at 50 Hz, with the derivative
group) and ``LICENSE-ur_description`` (the UR5 files' licence).
"""

from __future__ import annotations

import json
import sys
from importlib.metadata import distribution
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / "urdf" / "two-arms"
BOX = {"mass": 1.5, "size": 0.3}  # [kg], [m] a 30 cm cube
BOX_HOME = np.array([0.55, 0.0, 0.35])  # [m] world
BASES = {"left": (0.0, 0.42, 0.0), "right": (0.0, -0.42, 0.0)}
# a start for each arm's closure solve near its grasp (elbow up, wrist turned in)
START = {"left": [1.3, -1.2, 1.6, -0.4, 1.57, 0.0], "right": [-1.3, -1.2, 1.6, -0.4, -1.57, 0.0]}


def ur5_text() -> tuple[str, str]:
    dist = distribution("example-robot-data")
    root = "cmeel.prefix/share/example-robot-data/robots/ur_description"
    urdf = Path(str(dist.locate_file(f"{root}/urdf/ur5_robot.urdf"))).read_text()
    readme = Path(str(dist.locate_file(f"{root}/README.md")))
    return urdf, readme.read_text() if readme.exists() else ""


def arm(urdf: str, prefix: str) -> list[ET.Element]:
    """The UR5's links and joints, prefixed, without world, meshes and extras."""
    robot = ET.fromstring(urdf)
    out = []
    for el in robot:
        if el.tag not in ("link", "joint") or el.get("name") in ("world", "world_joint"):
            continue
        el.set("name", prefix + el.get("name"))
        for tag in ("visual", "collision"):
            for child in el.findall(tag):
                el.remove(child)
        for tag in ("parent", "child"):
            child = el.find(tag)
            if child is not None:
                child.set("link", prefix + child.get("link"))
        out.append(el)
    return out


def sub(parent: ET.Element, tag: str, **attrs: str) -> ET.Element:
    return ET.SubElement(parent, tag, {k: v for k, v in attrs.items()})


def combined_urdf(ur5: str) -> str:
    robot = ET.Element("robot", name="two-arms")
    sub(robot, "link", name="world")
    for side, xyz in BASES.items():
        robot.extend(arm(ur5, f"{side}_"))
        j = sub(robot, "joint", name=f"{side}_mount", type="fixed")
        sub(j, "parent", link="world")
        sub(j, "child", link=f"{side}_base_link")
        sub(j, "origin", xyz=" ".join(map(str, xyz)), rpy="0 0 0")
    box = sub(robot, "link", name="box")
    inertial = sub(box, "inertial")
    sub(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    sub(inertial, "mass", value=str(BOX["mass"]))
    i = BOX["mass"] * BOX["size"] ** 2 / 6
    sub(inertial, "inertia", ixx=str(i), ixy="0", ixz="0", iyy=str(i), iyz="0", izz=str(i))
    j = sub(robot, "joint", name="box_free", type="floating")
    sub(j, "parent", link="world")
    sub(j, "child", link="box")
    half = BOX["size"] / 2
    # grasp frames on the box's ±y faces; the flange's z axis points into the box
    for side, y, rpy in (("left", half, f"{np.pi / 2} 0 0"), ("right", -half, f"{-np.pi / 2} 0 0")):
        sub(robot, "link", name=f"box_{side}_grasp")
        g = sub(robot, "joint", name=f"box_{side}_grasp_joint", type="fixed")
        sub(g, "parent", link="box")
        sub(g, "child", link=f"box_{side}_grasp")
        sub(g, "origin", xyz=f"0 {y} 0", rpy=rpy)
    ET.indent(robot)
    return ET.tostring(robot, encoding="unicode") + "\n"


def box_trajectory() -> str:
    """4 s at 50 Hz: the box moves 6 cm along x and 4 cm up and turns -0.15 rad about z,
    with a smooth start and stop (quintic), derivatives exact. (Turned the other way,
    +0.15 rad, the right arm's wrist 2 passes through 0, a wrist singularity: the
    scaled condition number of T reaches 1.8e4 at t = 2.8 s, and loopdyn refuses it.)"""
    t = np.linspace(0.0, 4.0, 201)
    s = t / 4.0
    f = 10 * s**3 - 15 * s**4 + 6 * s**5
    fd = (30 * s**2 - 60 * s**3 + 30 * s**4) / 4.0
    fdd = (60 * s - 180 * s**2 + 120 * s**3) / 16.0
    amp = np.array([0.06, 0.0, 0.04])
    rows = ["t,x,y,z,roll,pitch,yaw,wx,wy,wz,vx,vy,vz,dwx,dwy,dwz,ax,ay,az"]
    for k in range(len(t)):
        xyz = BOX_HOME + amp * f[k]
        yaw, w, dw = -0.15 * f[k], -0.15 * fd[k], -0.15 * fdd[k]
        values = [t[k], *xyz, 0, 0, yaw, 0, 0, w, *(amp * fd[k]), 0, 0, dw, *(amp * fdd[k])]
        rows.append(",".join(repr(float(v)) for v in values))
    return "\n".join(rows) + "\n"


def main() -> int:
    import pinocchio as pin

    sys.path.insert(0, str(REPO / "src"))
    from loopdyn.mechanism.files import read_mechanism_file
    from loopdyn.mechanism.loading import load_mechanism

    OUT.mkdir(parents=True, exist_ok=True)
    ur5, readme = ur5_text()
    (OUT / "two-arms.urdf").write_text(combined_urdf(ur5))
    doc = {
        "format": "loopdyn-mechanism/1",
        "name": "two-arms",
        "urdf": "two-arms.urdf",
        "gravity": [0.0, 0.0, -9.81],
        "closures": [{"type": "weld", "frame_a": f"{side}_tool0", "frame_b": f"box_{side}_grasp"}
                     for side in BASES],
        "actuated": [f"{side}_{j}" for side in BASES for j in (
            "shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
            "wrist_2_joint", "wrist_3_joint")],
        "task": {"frame": "box", "mask": "xyzrpy"},
        "home": {"xyz": BOX_HOME.tolist(), "rpy": [0.0, 0.0, 0.0]},
    }
    model = pin.buildModelFromXML((OUT / "two-arms.urdf").read_text())
    start = {model.names[j]: [0.0] * model.nqs[j] for j in range(1, model.njoints)}
    start["box_free"] = [*BOX_HOME.tolist(), 0.0, 0.0, 0.0, 1.0]
    for side, values in START.items():
        for name, v in zip(doc["actuated"][:6], values):
            start[name.replace("left_", f"{side}_")] = [v]
    doc["start"] = start
    path = OUT / "two-arms.json"
    path.write_text(json.dumps(doc, indent=2) + "\n")
    asm = load_mechanism(read_mechanism_file(path))  # assemble at the home pose
    from loopdyn.mechanism.files import mechanism_json

    final = mechanism_json(asm.mech, "two-arms.urdf", asm.q_home)
    final["home"] = doc["home"]  # the box pose (the arms follow from it)
    path.write_text(json.dumps(final, indent=2) + "\n")
    (OUT / "trajectory.csv").write_text(box_trajectory())
    (OUT / "LICENSE-ur_description").write_text(
        "The UR5 description in two-arms.urdf comes from example-robot-data "
        "(https://github.com/Gepetto/example-robot-data, robots/ur_description), BSD "
        "3-Clause licence, itself from ROS-Industrial's universal_robot package (BSD).\n\n"
        + readme)
    print(f"wrote {OUT}: closure corrections up to {np.abs(asm.correction).max():.3g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
