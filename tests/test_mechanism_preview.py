"""``loopdyn preview`` for any mechanism: the scene of its own visuals, the page, the CLI.

The models are written here: a parallelogram four-bar (a crank driven about y, a
coupler, a rocker; one point closure) as a URDF with ``robot.yaml`` (an STL by a
relative path, an OBJ by ``package://``, primitives, a missing mesh on two links) and
as an MJCF file (a mesh asset, a capsule, box, cylinder, ellipsoid, a hidden geom, a
plane, an actuator with a ``forcerange``). A parallelogram's coupler only translates,
so the poses have a closed form besides Pinocchio's and MuJoCo's kinematics. The
meshes are made with trimesh in the test's folder; Gepetto's five-bar
(``tests/data/example-parallel-robots``, meshes not shipped) and the shipped two-arms
(no visuals) are drawn too.
"""

from __future__ import annotations

import base64
import re
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from loopdyn.cli import main
from loopdyn.errors import PreviewError
from loopdyn.mechanism.dynamics import inverse_trajectory
from loopdyn.mechanism.kinematics import joint_values
from loopdyn.mechanism.loading import load_mechanism
from loopdyn.viz import meshcat_view
from loopdyn.viz import served as served_module
from loopdyn.viz.mechanism_scene import (
    CLOSURE_RGBA,
    capsule_mesh,
    load_mesh,
    mechanism_scene,
    model_visuals,
    resolve_mesh,
    urdf_visuals,
)
from loopdyn.viz.scene import OVER_LIMIT_RGB, effort_rgb

REPO = Path(__file__).resolve().parent.parent
FIVE_BAR = REPO / "tests" / "data" / "example-parallel-robots" / "5bar_linkage"
CRANK, COUPLER = 0.2, 0.3  # [m] the parallelogram's crank (= rocker) and coupler
MISSING = "package:///missing_part.stl"
ROCKER_MASS, ROCKER_BOX = 0.8, (0.03, 0.02, 0.2)  # the rocker's inertia: this box's
ROCKER_COM, ROCKER_RPY = (0.0, 0.0, 0.1), (0.0, 0.0, 0.4)
CRANK_SCALE, COUPLER_SCALE = (1.0, 1.0, 2.0), (0.5, 0.5, 0.5)
LIMIT = 0.05  # [N m] the motor's URDF rating: the motion goes past it


def _box_inertia(m: float, a: float, b: float, c: float) -> np.ndarray:
    return m / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


def _inertial(mass: float, xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0), I=None) -> str:
    I = _box_inertia(mass, 0.02, 0.02, 0.1) if I is None else I
    return (f'<inertial><origin xyz="{" ".join(map(str, xyz))}" '
            f'rpy="{" ".join(map(str, rpy))}"/><mass value="{mass}"/>'
            f'<inertia ixx="{float(I[0, 0])!r}" ixy="0" ixz="0" iyy="{float(I[1, 1])!r}" '
            f'iyz="0" izz="{float(I[2, 2])!r}"/></inertial>')


def _meshes(folder: Path):
    """A crank STL and a coupler OBJ (trimesh's boxes and cylinder)."""
    import trimesh

    folder.mkdir(parents=True, exist_ok=True)
    crank = trimesh.creation.cylinder(radius=0.01, height=0.1, sections=12)
    crank.apply_translation([0.0, 0.0, 0.05])
    crank.export(folder / "crank.stl")
    coupler = trimesh.creation.box(extents=(0.6, 0.04, 0.03))
    coupler.apply_translation([0.3, 0.0, 0.0])
    coupler.export(folder / "coupler.obj")
    return crank, coupler


def fourbar_urdf(root: Path) -> Path:
    """``root/fourbar/urdf/fourbar.urdf`` (+ robot.yaml), meshes in
    ``root/fourbar/meshes``."""
    pkg = root / "fourbar"
    _meshes(pkg / "meshes")
    urdf = pkg / "urdf"
    urdf.mkdir(parents=True)
    rocker_I = _box_inertia(ROCKER_MASS, *ROCKER_BOX)
    text = f"""<robot name="fourbar">
  <material name="steel"><color rgba="0.72 0.72 0.74 1"/></material>
  <link name="base">
    <visual><origin xyz="0.15 0 -0.02"/><geometry><box size="0.4 0.05 0.02"/></geometry>
      <material name="steel"/></visual>
    <visual><geometry><mesh filename="{MISSING}"/></geometry></visual>
    {_inertial(2.0)}
  </link>
  <link name="crank">
    <visual><geometry><mesh filename="../meshes/crank.stl" scale="{' '.join(map(str, CRANK_SCALE))}"/>
      </geometry><material name="steel"/></visual>
    {_inertial(0.5, (0, 0, 0.1))}
  </link>
  <link name="coupler">
    <visual><geometry><mesh filename="package://fourbar/meshes/coupler.obj"
      scale="{' '.join(map(str, COUPLER_SCALE))}"/></geometry>
      <material name="grey"><color rgba="0.55 0.55 0.55 1"/></material></visual>
    <visual><origin xyz="0.15 0 0.03" rpy="0 1.5707963267948966 0"/>
      <geometry><capsule radius="0.01" length="0.2"/></geometry></visual>
    <visual><origin xyz="0.3 0 0"/><geometry><sphere radius="0.02"/></geometry></visual>
    {_inertial(1.0, (0.15, 0, 0))}
  </link>
  <link name="rocker">
    <visual><geometry><mesh filename="{MISSING}"/></geometry>
      <material name="grey"/></visual>
    <visual><origin xyz="0 0 0.1"/><geometry><cylinder radius="0.008" length="0.2"/>
      </geometry></visual>
    {_inertial(ROCKER_MASS, ROCKER_COM, ROCKER_RPY, rocker_I)}
  </link>
  <link name="c_end"/>
  <link name="r_end"/>
  <joint name="motor" type="revolute"><parent link="base"/><child link="crank"/>
    <axis xyz="0 1 0"/><limit effort="{LIMIT}" lower="-3" upper="3" velocity="10"/></joint>
  <joint name="j2" type="revolute"><parent link="crank"/><child link="coupler"/>
    <origin xyz="0 0 {CRANK}"/><axis xyz="0 1 0"/>
    <limit effort="0" lower="-3" upper="3" velocity="10"/></joint>
  <joint name="j3" type="revolute"><parent link="base"/><child link="rocker"/>
    <origin xyz="{COUPLER} 0 0"/><axis xyz="0 1 0"/>
    <limit effort="0" lower="-3" upper="3" velocity="10"/></joint>
  <joint name="c_fix" type="fixed"><parent link="coupler"/><child link="c_end"/>
    <origin xyz="{COUPLER} 0 0"/></joint>
  <joint name="r_fix" type="fixed"><parent link="rocker"/><child link="r_end"/>
    <origin xyz="0 0 {CRANK}"/></joint>
</robot>
"""
    (urdf / "fourbar.urdf").write_text(text)
    (urdf / "robot.yaml").write_text("closed_loop: [['c_end', 'r_end']]\ntype: ['3d']\n"
                                     "name_mot: ['motor']\n")
    return urdf / "fourbar.urdf"


def fourbar_mjcf(folder: Path) -> Path:
    import trimesh

    folder.mkdir(parents=True, exist_ok=True)
    trimesh.creation.box(extents=(0.1, 0.04, 0.02)).export(folder / "part.stl")
    text = f"""<mujoco model="fourbar-mjcf">
  <asset><mesh name="part" file="part.stl" scale="0.5 0.5 0.5"/></asset>
  <worldbody>
    <geom type="plane" size="1 1 0.01"/>
    <geom name="ground" type="box" pos="0.15 0 -0.02" size="0.2 0.03 0.01"
          rgba="0.5 0.5 0.55 1"/>
    <body name="crank">
      <joint name="motor" type="hinge" axis="0 1 0"/>
      <geom type="capsule" fromto="0 0 0 0 0 {CRANK}" size="0.012" rgba="0.8 0.8 0.8 1"/>
      <body name="coupler" pos="0 0 {CRANK}">
        <joint name="j2" type="hinge" axis="0 1 0"/>
        <geom type="box" pos="0.15 0 0" size="0.15 0.01 0.01" rgba="0.7 0.7 0.7 1"/>
        <geom type="mesh" mesh="part" pos="0.15 0 0.03" euler="0 0 0.3"
              rgba="0.6 0.6 0.6 1"/>
        <geom type="ellipsoid" size="0.03 0.02 0.01" pos="{COUPLER} 0 0"/>
        <site name="c_end" pos="{COUPLER} 0 0"/>
      </body>
    </body>
    <body name="rocker" pos="{COUPLER} 0 0">
      <joint name="j3" type="hinge" axis="0 1 0"/>
      <geom type="cylinder" fromto="0 0 0 0 0 {CRANK}" size="0.01"/>
      <geom type="sphere" size="0.05" pos="0 0 {CRANK}" group="3"/>
      <site name="r_end" pos="0 0 {CRANK}"/>
    </body>
  </worldbody>
  <equality><connect site1="c_end" site2="r_end"/></equality>
  <actuator><motor name="m" joint="motor" gear="2" forcerange="-5 5"
    forcelimited="true"/></actuator>
</mujoco>
"""
    path = folder / "fourbar.xml"
    path.write_text(text)
    return path


def _motion(n: int = 41, amp: float = 0.3):
    """The crank from 0 to ``amp`` rad and back in 1 s: (t, u, u', u'')."""
    t = np.linspace(0.0, 1.0, n)
    w = 2 * np.pi
    u = amp * (1 - np.cos(w * t)) / 2
    return t, u[:, None], (amp * w * np.sin(w * t) / 2)[:, None], \
        (amp * w * w * np.cos(w * t) / 2)[:, None]


def traj_csv(path: Path, n: int = 41) -> Path:
    t, u, ud, udd = _motion(n)
    lines = ["t,motor,motor_d,motor_dd"] + [",".join(repr(float(x)) for x in row) for row in
                                              zip(t, u[:, 0], ud[:, 0], udd[:, 0])]
    path.write_text("\n".join(lines) + "\n")
    return path


def _scene(model: Path, *, rate=None, moving: bool = True, **kw):
    asm = load_mechanism(model)
    result = inverse_trajectory(asm.mech, *_motion(), q_start=asm.q_home) if moving else None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        visuals = model_visuals(model)
    return asm, result, mechanism_scene(asm, visuals, result, rate=rate, **kw)


@pytest.fixture(scope="module")
def urdf_model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return fourbar_urdf(tmp_path_factory.mktemp("urdf"))


@pytest.fixture(scope="module")
def mjcf_model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return fourbar_mjcf(tmp_path_factory.mktemp("mjcf"))


@pytest.fixture(scope="module")
def urdf_scene(urdf_model: Path):
    return _scene(urdf_model)


def _ry(a: float) -> np.ndarray:
    return pin.utils.rotate("y", float(a))


# --- the scene ------------------------------------------------------------------------
def test_every_urdf_link_with_a_visual_is_a_node(urdf_model: Path, urdf_scene) -> None:
    import xml.etree.ElementTree as ET

    _, _, scene = urdf_scene
    drawn = {n.link for n in scene.nodes if n.name.startswith("links/")}
    root = ET.parse(urdf_model).getroot()
    assert drawn == {link.get("name") for link in root.iter("link")
                     if link.find("visual") is not None} == {"base", "crank", "coupler",
                                                             "rocker"}
    kinds = {s.kind for n in scene.nodes for s in n.shapes}
    assert {"box", "mesh", "capsule", "sphere", "cylinder"} <= kinds
    assert [n.name for n in scene.nodes if not n.name.startswith("links/")] == [
        "actuators/motor", "closures/1"]
    coupler = scene.node("links/coupler")
    assert [s.kind for s in coupler.shapes] == ["mesh", "capsule", "sphere"]
    assert coupler.shapes[0].rgba == (0.55, 0.55, 0.55, 1.0)  # inline <material>
    assert scene.node("links/crank").shapes[0].rgba == (0.72, 0.72, 0.74, 1.0)  # named
    assert scene.node("links/base").shapes[0].rgba == (0.72, 0.72, 0.74, 1.0)


def test_poses_follow_pinocchio_and_the_parallelogram(urdf_scene) -> None:
    asm, result, scene = urdf_scene
    model = asm.mech.model
    data = model.createData()
    assert np.array_equal(scene.times, result.t)  # rate=None: every sample a frame
    for i in (0, 13, 27, len(result.t) - 1):
        pin.framesForwardKinematics(model, data, result.q[i])
        for n in scene.nodes:
            if n.link in ("base", "crank", "coupler", "rocker"):
                f = model.getFrameId(n.link, pin.FrameType.BODY)
                np.testing.assert_allclose(n.poses[i], data.oMf[f].homogeneous, atol=1e-12)
        th = joint_values(asm.mech, result.q[i])[0]
        np.testing.assert_allclose(th, _motion()[1][i, 0], atol=1e-12)
        crank = scene.node("links/crank").poses[i]
        np.testing.assert_allclose(crank[:3, :3], _ry(th), atol=1e-9)
        coupler = scene.node("links/coupler").poses[i]  # a parallelogram: it translates
        np.testing.assert_allclose(coupler[:3, :3], np.eye(3), atol=1e-9)
        np.testing.assert_allclose(coupler[:3, 3], _ry(th) @ [0, 0, CRANK], atol=1e-9)
        rocker = scene.node("links/rocker").poses[i]
        np.testing.assert_allclose(rocker[:3, :3], _ry(th), atol=1e-9)
        # the closure marker at the coupler's end, which is the rocker's
        mark = scene.node("closures/1").poses[i][:3, 3]
        np.testing.assert_allclose(mark, coupler[:3, 3] + [COUPLER, 0, 0], atol=1e-9)
        np.testing.assert_allclose(scene.node("actuators/motor").poses[i], np.eye(4)
                                   @ np.block([[_ry(th), np.zeros((3, 1))],
                                               [np.zeros((1, 3)), np.ones((1, 1))]]),
                                   atol=1e-9)
    assert scene.node("closures/1").shapes[0].rgba == CLOSURE_RGBA


def test_mesh_vertices_are_the_files_scaled(urdf_model: Path, urdf_scene) -> None:
    import trimesh

    _, _, scene = urdf_scene
    meshes = urdf_model.parent.parent / "meshes"
    crank = scene.node("links/crank").shapes[0]
    stl = trimesh.load(meshes / "crank.stl", process=False)
    assert crank.kind == "mesh" and crank.size == CRANK_SCALE
    np.testing.assert_array_equal(crank.vertices, stl.vertices * CRANK_SCALE)
    np.testing.assert_array_equal(crank.faces, stl.faces)
    assert crank.vertices[:, 2].max() == pytest.approx(0.2)  # 0.1 m tall, z scaled by 2
    obj = scene.node("links/coupler").shapes[0]
    made = trimesh.creation.box(extents=(0.6, 0.04, 0.03))
    made.apply_translation([0.3, 0.0, 0.0])
    assert len(obj.vertices) == len(made.vertices) and len(obj.faces) == len(made.faces)
    np.testing.assert_allclose(np.sort(obj.vertices, axis=0),
                               np.sort(made.vertices * COUPLER_SCALE, axis=0), atol=1e-6)
    V, _, _ = load_mesh(meshes / "coupler.obj", (2.0, 2.0, 2.0))  # the scale multiplies
    np.testing.assert_allclose(V, obj.vertices * 4.0, atol=1e-12)


def test_a_missing_mesh_is_reported_once_and_drawn_as_the_inertia_box(
        urdf_model: Path) -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        vis = urdf_visuals(urdf_model)
    lines = [str(w.message) for w in caught]
    assert len(lines) == 1, lines  # two links use the file: one line
    assert MISSING in lines[0] and "inertia box" in lines[0] and "\n" not in lines[0]
    assert lines[0].count(MISSING) == 1 and vis.missing == (MISSING,)
    rocker = vis.shapes["rocker"]
    assert [s.kind for s in rocker] == ["cylinder", "box"]
    box = rocker[1]
    assert box.name == "inertia" and box.rgba == (0.55, 0.55, 0.55, 1.0)  # the visual's
    assert sorted(box.size) == pytest.approx(sorted(ROCKER_BOX), rel=1e-9)
    # the box of uniform density has the link's inertia, about its centre of mass
    R = box.origin[:3, :3]
    np.testing.assert_allclose(box.origin[:3, 3], ROCKER_COM, atol=1e-12)
    I_box = R @ _box_inertia(ROCKER_MASS, *box.size) @ R.T
    R_in = pin.rpy.rpyToMatrix(*ROCKER_RPY)
    np.testing.assert_allclose(I_box, R_in @ _box_inertia(ROCKER_MASS, *ROCKER_BOX) @ R_in.T,
                               atol=1e-12)
    assert np.isclose(np.linalg.det(R), 1.0)
    base = vis.shapes["base"]
    assert [s.name for s in base] == ["visual0", "inertia"]


def test_mesh_files_are_found_the_ways_urdfs_name_them(tmp_path: Path) -> None:
    pkg = tmp_path / "share" / "mypkg"
    (pkg / "meshes").mkdir(parents=True)
    (pkg / "urdf").mkdir()
    mesh = pkg / "meshes" / "a.stl"
    mesh.write_bytes(b"solid a\nendsolid a\n")
    (pkg / "urdf" / "b.stl").write_bytes(b"")
    here = pkg / "urdf"
    assert resolve_mesh("package://mypkg/meshes/a.stl", here) == mesh  # enclosing folder
    assert resolve_mesh("package://mypkg/meshes/a.stl", tmp_path / "share") == mesh
    assert resolve_mesh("package:///b.stl", here) == here / "b.stl"  # beside the URDF
    assert resolve_mesh("../meshes/a.stl", here) == mesh.resolve()
    assert resolve_mesh(mesh.as_uri(), tmp_path) == mesh
    assert resolve_mesh("https://example.org/a.stl", here) is None  # never fetched
    assert resolve_mesh("package://otherpkg/meshes/a.stl", here) is None


def test_capsule_mesh_is_closed_and_outward() -> None:
    V, F = capsule_mesh(0.1, 0.4)
    assert V[:, 2].max() == pytest.approx(0.3) and V[:, 2].min() == pytest.approx(-0.3)
    assert np.allclose(np.hypot(V[:, 0], V[:, 1]).max(), 0.1)
    edges = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert np.all(counts == 2)  # closed: every edge in two triangles
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    normals = np.cross(b - a, c - a)
    centres = (a + b + c) / 3
    assert np.all(np.einsum("ij,ij->i", normals, centres) > 0)  # counter-clockwise outside


def test_mjcf_geoms_sit_where_mujoco_puts_them(mjcf_model: Path) -> None:
    import mujoco

    _, result, scene = _scene(mjcf_model)
    m = mujoco.MjModel.from_xml_path(str(mjcf_model))
    d = mujoco.MjData(m)
    shapes = {s.name: (n, s) for n in scene.nodes for s in n.shapes}
    drawn = {int(k[4:]) for k in shapes if k.startswith("geom")}
    plane, hidden = 0, int(np.flatnonzero(m.geom_group == 3)[0])
    assert drawn == set(range(m.ngeom)) - {plane, hidden}
    kinds = {int(k[4:]): s.kind for k, (_, s) in shapes.items() if k.startswith("geom")}
    assert sorted(kinds.values()) == ["box", "box", "capsule", "cylinder", "ellipsoid",
                                      "mesh"]
    for i in (0, 17, len(result.t) - 1):
        d.qpos[:] = result.q[i]  # hinges only: MuJoCo's qpos is Pinocchio's q
        mujoco.mj_kinematics(m, d)
        for g in drawn:
            node, s = shapes[f"geom{g}"]
            H = node.poses[i] @ s.origin
            np.testing.assert_allclose(H[:3, 3], d.geom_xpos[g], atol=1e-12)
            np.testing.assert_allclose(H[:3, :3], d.geom_xmat[g].reshape(3, 3), atol=1e-12)
    mesh = next(s for _, s in shapes.values() if s.kind == "mesh")
    va, vn = m.mesh_vertadr[0], m.mesh_vertnum[0]
    np.testing.assert_array_equal(mesh.vertices, m.mesh_vert[va:va + vn])
    assert mesh.size == (0.5, 0.5, 0.5) and mesh.faces.shape == (m.mesh_facenum[0], 3)
    # efforts: |gear φ| / (gear × forcerange), on the crank and the motor's marker
    legend = scene.legend
    assert legend.names == ("motor",) and legend.source == "MJCF forcerange"
    assert legend.limits == pytest.approx([10.0]) and legend.from_urdf == (True,)
    frac = np.abs(result.phi[:, 0] * 2.0) / 10.0
    np.testing.assert_allclose(scene.node("links/crank").colors, effort_rgb(frac))
    np.testing.assert_allclose(scene.node("actuators/motor").colors, effort_rgb(frac))
    assert scene.node("links/coupler").colors is None  # passive: its own colours


def test_effort_colours_use_the_urdf_rating(urdf_scene) -> None:
    _, result, scene = urdf_scene
    legend = scene.legend
    assert legend.limits == pytest.approx([LIMIT]) and legend.units == ("N·m",)
    frac = np.abs(result.phi[:, 0]) / LIMIT
    assert frac.max() > 1.0 and frac.min() < 0.5  # under and over its rating
    colours = scene.node("links/crank").colors
    np.testing.assert_allclose(colours, effort_rgb(frac))
    assert np.allclose(colours[np.argmax(frac)], OVER_LIMIT_RGB)
    assert legend.peak == pytest.approx([frac.max()])
    for name in ("links/base", "links/coupler", "links/rocker", "closures/1"):
        assert scene.node(name).colors is None


def test_home_scene_and_the_rate(urdf_model: Path) -> None:
    _, _, home = _scene(urdf_model, moving=False)
    assert len(home.times) == 1 and home.legend is None and home.efforts is None
    assert all(n.colors is None for n in home.nodes)
    _, _, thin = _scene(urdf_model, rate=10.0)
    assert thin.times[0] == 0.0 and thin.times[-1] == 1.0 and 10 <= len(thin.times) <= 12


def test_a_model_without_visuals_is_drawn_as_its_skeleton() -> None:
    model = REPO / "urdf" / "two-arms" / "two-arms.json"
    asm = load_mechanism(model)
    vis = model_visuals(model)
    assert vis.kind == "urdf" and vis.shapes == {}
    scene = mechanism_scene(asm, vis)
    assert any("skeleton" in n for n in scene.notes)
    links = [n for n in scene.nodes if n.name.startswith("links/")]
    tree = asm.mech.model
    joints = {tree.names[j] for j in range(1, tree.njoints)}
    assert joints <= {n.link for n in links}
    data = tree.createData()
    pin.framesForwardKinematics(tree, data, asm.q_home)
    elbow = scene.node("links/left_elbow_joint")
    np.testing.assert_allclose(elbow.poses[0],
                               data.oMi[tree.getJointId("left_elbow_joint")].homogeneous)
    assert len(scene.nodes) == len(links) + 12 + 2  # the actuators' and closures' markers


# --- the page ---------------------------------------------------------------------------
def _decoded_commands(page: str) -> list[dict]:
    import umsgpack

    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([^"]+)"\)', page)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def test_the_page_is_self_contained_and_embeds_the_meshes(urdf_scene) -> None:
    _, _, scene = urdf_scene
    page = meshcat_view.static_html(scene)
    assert not re.search(r'(src|href)\s*=\s*["\']?https?://', page, re.IGNORECASE)
    assert not re.search(r'(fetch|import)\(\s*["\']https?://', page)
    cmds = _decoded_commands(page)
    assert "http" not in repr(cmds)  # no resource of the scene is a URL
    objects = {c["path"]: c["object"] for c in cmds if c["type"] == "set_object"}
    for n in scene.nodes:
        for s in n.shapes:
            path = f"/meshcat/loopdyn/{n.name}/{s.name}"
            assert path in objects, path
            if s.vertices is None:
                continue
            geom = objects[path]["geometries"][0]
            assert geom["type"] == "BufferGeometry"
            pos = geom["data"]["attributes"]["position"]["array"].data
            V = np.frombuffer(pos, dtype=np.float32).reshape(-1, 3)
            np.testing.assert_allclose(V, s.vertices, atol=1e-6)  # embedded, not linked
    assert '<div id="loopdyn-legend">' in page and "<td>motor</td>" in page
    assert f"{LIMIT:g} N·m (URDF)" in page and "<td>joint</td>" in page
    anim = cmds[-1]
    assert anim["type"] == "set_animation"
    clips = {a["path"] for a in anim["animations"]}
    assert "/meshcat/loopdyn/links/crank/visual0/<object>" in clips  # the effort colour


def test_the_live_server_shows_a_mechanism(mjcf_model: Path) -> None:
    import urllib.request

    _, _, scene = _scene(mjcf_model, rate=20.0)
    served = served_module.serve(scene, port=None)
    try:
        with urllib.request.urlopen(served.url, timeout=10) as page:
            assert b"meshcat" in page.read().lower()
    finally:
        served.close()
    assert served.process.poll() is not None


# --- the command line -------------------------------------------------------------------
def test_cli_preview_writes_the_page(urdf_model: Path, tmp_path: Path,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    traj = traj_csv(tmp_path / "motor.csv")
    page = tmp_path / "p.html"
    assert main(["preview", str(urdf_model), str(traj), "--html", str(page)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == f"loopdyn: wrote {page} (open it in a browser; no network needed)"
    assert [line for line in err if "warning" in line and MISSING in line]
    text = page.read_text(encoding="utf-8")
    assert "loopdyn preview: fourbar" in text and "loopdyn-legend" in text
    home = tmp_path / "home.html"
    assert main(["preview", str(urdf_model), "--html", str(home), "--quiet"]) == 0
    assert "home pose" in home.read_text(encoding="utf-8")


def _one_line_error(capsys, argv: list[str], *outs: Path) -> str:
    code = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    for out in outs:
        assert not out.exists()
        assert not list(out.parent.glob(f".{out.name}.*"))
    return err[0]


def test_cli_bad_input_is_one_line_and_writes_nothing(mjcf_model: Path, tmp_path: Path,
                                                      capsys) -> None:
    traj = traj_csv(tmp_path / "motor.csv")
    page = tmp_path / "p.html"
    bad = tmp_path / "bad.csv"
    bad.write_text("t,crank\n0,0\n0.1,0.01\n")
    line = _one_line_error(capsys, ["preview", str(mjcf_model), str(bad), "--html",
                                    str(page)], page)
    assert "missing the actuated joints' column(s) motor" in line
    far = tmp_path / "far.csv"  # 1.5 rad between two samples: the branch is lost
    far.write_text("t,motor\n0,0\n0.1,0.02\n0.2,1.5\n0.3,1.52\n")
    line = _one_line_error(capsys, ["preview", str(mjcf_model), str(far), "--html",
                                    str(page)], page)
    assert f"{far}: sample 3 (t=0.2 s)" in line and "jumps" in line, line
    line = _one_line_error(capsys, ["preview", str(mjcf_model), str(traj), "--efforts",
                                    str(traj), "--html", str(page)], page)
    assert "--efforts" in line
    line = _one_line_error(capsys, ["preview", str(mjcf_model), "--html", str(mjcf_model)])
    assert "is also an input" in line
    assert main(["preview", str(mjcf_model), str(traj), "--html", str(page), "--quiet"]) == 0
    assert capsys.readouterr().err == "" and page.stat().st_size > 500_000


# --- a real browser -------------------------------------------------------------------------
def _no_browser() -> str:
    from loopdyn.viz.browser import find_chromium

    try:
        find_chromium()
    except PreviewError as err:
        return str(err)
    return ""


@pytest.mark.slow
@pytest.mark.skipif(bool(_no_browser()), reason=f"browser test: {_no_browser()}")
def test_chromium_draws_gepettos_five_bar_and_its_effort_colours(tmp_path: Path,
                                                                 capsys) -> None:
    """The five-bar's motors are rated 1 N·m and hold 90 kg links: over the limit."""
    from loopdyn.viz.browser import dark_fraction, hue_mask, screenshot

    page = tmp_path / "fivebar.html"
    assert main(["preview", str(FIVE_BAR / "robot.urdf"), str(FIVE_BAR / "motors.csv"),
                 "--html", str(page), "--quiet"]) == 0
    warned = capsys.readouterr().err.strip().splitlines()
    assert len(warned) == 1 and "rod.stl" in warned[0]  # the meshes are not shipped
    run = screenshot(page, tmp_path / "fivebar.png", fragment="t=1")
    assert run.console_errors == (), "\n".join(run.console_errors)
    over = hue_mask(run.png, OVER_LIMIT_RGB).mean()
    assert over > 0.01, f"effort colour on {over:.3%} of the screenshot"
    assert dark_fraction(run.png, below=160) > 0.01, "nothing drawn: blank canvas?"


@pytest.mark.slow
@pytest.mark.skipif(bool(_no_browser()), reason=f"browser test: {_no_browser()}")
def test_chromium_draws_the_mjcf_meshes_and_primitives(mjcf_model: Path,
                                                       tmp_path: Path) -> None:
    from PIL import Image

    from loopdyn.viz.browser import hue_mask, screenshot

    traj = traj_csv(tmp_path / "motor.csv")
    page = tmp_path / "mjcf.html"
    assert main(["preview", str(mjcf_model), str(traj), "--html", str(page), "--quiet"]) == 0
    run = screenshot(page, tmp_path / "mjcf.png", fragment="t=0")
    assert run.console_errors == (), "\n".join(run.console_errors)
    rgb = np.asarray(Image.open(run.png).convert("RGB"), dtype=float)
    background = rgb[-1, -1]  # the bottom right corner: nothing drawn there
    drawn = np.abs(rgb - background).sum(axis=2) > 60
    assert drawn.mean() > 0.01, f"{drawn.mean():.3%} of the screenshot drawn"
    blue = hue_mask(run.png, effort_rgb(np.zeros(1))[0]).mean()  # at rest: low effort
    assert blue > 0.001, f"effort colour on {blue:.3%} of the screenshot"
