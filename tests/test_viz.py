"""The preview scene as plain data, the page, the plots and the CLI (no browser here).

What is drawn is checked on the Scene handed to meshcat: every leg link with a URDF
visual, the platform plate through its anchors, and poses equal to the leg forward
kinematics at the sample times.
"""

from __future__ import annotations

import base64
import os
import re
import socket
from pathlib import Path

import numpy as np
import pytest

import loopdyn
from loopdyn.cli import main
from loopdyn.io.csvfiles import Efforts, Trajectory, trajectory_text
from loopdyn.samples import sample_trajectory
from loopdyn.viz import meshcat_view, plots
from loopdyn.viz import served as served_module
from loopdyn.viz.scene import (
    EFFORT_STOPS,
    OVER_LIMIT_RGB,
    PLATFORM_RGBA,
    build_scene,
    effort_rgb,
    plate_mesh,
)

REPO = Path(__file__).resolve().parent.parent


def _short(robot: loopdyn.ParallelRobot, name: str, n: int = 60) -> Trajectory:
    return sample_trajectory(name, robot.home, duration=n / 100)


def _visual_links(leg) -> set[str]:
    """Links of the leg URDF with a <visual> (read with lxml, not the code under test)."""
    from lxml import etree

    root = etree.fromstring(leg.description.urdf_text.encode("utf-8"))
    return {link.get("name") for link in root.findall("link") if link.find("visual")
            is not None}


def test_home_scene_has_base_platform_and_every_visual_link(shipped) -> None:
    scene = build_scene(shipped)
    names = {n.name for n in scene.nodes}
    assert {"base", "platform"} <= names
    assert len(scene.times) == 1 and not scene.animated
    for j, leg in enumerate(shipped.legs):
        links = {n.link for n in scene.nodes if n.leg == j}
        expected = _visual_links(leg)
        assert expected and links == expected, (leg.name, links, expected)
    # the platform plate passes through the six anchors (platform frame), at home
    plate = scene.node("platform").shapes[0]
    anchors = np.array([leg.description.end_in_platform.p for leg in shipped.legs])
    assert plate.kind == "plate" and plate.rgba == PLATFORM_RGBA
    for a in anchors:
        assert np.min(np.linalg.norm(plate.outline - a, axis=1)) < 1e-12
    assert np.allclose(scene.node("platform").poses[0], shipped.home.homogeneous())
    # base plate: its top face through the legs' root anchors
    base = scene.node("base").shapes[0]
    roots = np.array([leg.description.base.p for leg in shipped.legs])
    top = base.outline + 0.5 * base.size[0] * base.normal
    for r in roots:
        assert np.min(np.linalg.norm(top - r, axis=1)) < 1e-12


def test_leg_links_reach_the_platform_at_home(shipped) -> None:
    """The link moving with the last joint sits where the platform says its anchor is."""
    scene = build_scene(shipped)
    for j, leg in enumerate(shipped.legs):
        tip = shipped.home.homogeneous() @ leg.description.end_in_platform.homogeneous()
        H6 = leg.data.oMi[6].homogeneous  # after build_scene's last FK of this leg
        assert np.allclose(H6 @ leg.chain.in_body[leg.chain.end_link], tip, atol=1e-9)
        first = [n for n in scene.nodes if n.leg == j and n.body == 0]
        for n in first:
            assert np.allclose(n.poses[0], leg.description.base.homogeneous()
                               @ leg.chain.in_body[n.link])


def test_animated_poses_equal_leg_forward_kinematics(robots) -> None:
    import pinocchio as pin

    name = "servo-rus"
    robot = robots[name]
    traj = _short(robot, name, 80)
    scene = build_scene(robot, traj, rate=None)  # every sample a frame
    assert np.array_equal(scene.times, traj.t)
    theta = loopdyn.inverse_trajectory(robot, traj).theta
    for i in (0, 37, len(traj) - 1):
        pose = loopdyn.Pose.from_xyz_rpy(traj.xyz[i], traj.rpy[i])
        assert np.allclose(scene.node("platform").poses[i], pose.homogeneous(), atol=1e-12)
        for j, leg in enumerate(robot.legs):
            pin.forwardKinematics(leg.model, leg.data, theta[i, j])
            for n in (n for n in scene.nodes if n.leg == j):
                body = (leg.description.base.homogeneous() if n.body == 0
                        else leg.data.oMi[n.body].homogeneous)
                expected = body @ leg.chain.in_body[n.link]
                assert np.allclose(n.poses[i], expected, atol=1e-9), (i, n.name)


def test_frames_are_thinned_to_the_rate_with_both_ends(robots) -> None:
    robot = robots["flight-simulator"]
    traj = _short(robot, "flight-simulator", 100)  # 1 s at 100 Hz
    scene = build_scene(robot, traj, rate=20.0)
    assert scene.times[0] == traj.t[0] and scene.times[-1] == traj.t[-1]
    assert 20 <= len(scene.times) <= 22
    assert all(n.poses.shape == (len(scene.times), 4, 4) for n in scene.nodes)


def test_effort_colours_follow_the_actuator_limit(robots) -> None:
    name = "flight-simulator"
    robot = robots[name]
    traj = _short(robot, name)
    f = np.zeros((len(traj), 6))
    f[:, 0] = np.linspace(0.0, 60000.0, len(traj))  # leg 1 ramps to twice its 30 kN limit
    scene = build_scene(robot, traj, Efforts(traj.t, f, "e.csv"), rate=None)
    legend = scene.legend
    assert legend is not None and np.allclose(legend.limits, 30000.0)
    assert all(legend.from_urdf) and legend.units == ("N",) * 6
    assert legend.peak[0] == pytest.approx(2.0) and legend.peak[1] == 0.0
    rod = scene.node("legs/leg1/leg1_rod")
    assert rod.colors is not None and rod.body == robot.legs[0].k + 1
    assert np.allclose(rod.colors[0], EFFORT_STOPS[0][1])
    assert np.allclose(rod.colors[-1], OVER_LIMIT_RGB)
    half = int(np.argmin(np.abs(f[:, 0] - 15000.0)))
    assert np.allclose(rod.colors[half], effort_rgb(np.array([f[half, 0] / 30000.0]))[0])
    assert scene.node("legs/leg1/leg1_cross").colors is None  # passive link: its own colour
    assert np.allclose(scene.node("legs/leg2/leg2_cylinder").colors, EFFORT_STOPS[0][1])


def test_effort_colour_map_ends_and_middle() -> None:
    rgb = effort_rgb(np.array([0.0, 0.5, 1.0, 1.5]))
    assert np.allclose(rgb[:3], [c for _, c in EFFORT_STOPS])
    assert np.allclose(rgb[3], OVER_LIMIT_RGB)


def test_plate_mesh_is_closed_and_flat_faced(robots) -> None:
    plate = build_scene(robots["seed-sru"]).node("platform").shapes[0]
    V, F = plate_mesh(plate)
    m = len(plate.outline)
    assert F.shape == (4 * m, 3) and F.max() < len(V)
    heights = (V - plate.outline.mean(axis=0)) @ plate.normal
    assert np.allclose(np.abs(heights), 0.5 * plate.size[0])


def test_unreachable_trajectory_names_the_sample(robots) -> None:
    robot = robots["flight-simulator"]
    traj = _short(robot, "flight-simulator", 20)
    xyz = traj.xyz.copy()
    xyz[12:, 2] += 5.0  # 5 m up from sample 13 on
    bad = Trajectory(traj.t, xyz, traj.rpy, source="bad.csv")
    with pytest.raises(loopdyn.TrajectoryError, match=r"bad.csv: sample 13 \(t=0.12 s\)"):
        build_scene(robot, bad)


def test_efforts_must_cover_the_trajectory(robots) -> None:
    robot = robots["servo-rus"]
    traj = _short(robot, "servo-rus", 40)
    with pytest.raises(loopdyn.InputError, match="e.csv: efforts cover"):
        build_scene(robot, traj, Efforts(traj.t[:10], np.zeros((10, 6)), "e.csv"))
    with pytest.raises(loopdyn.InputError, match="need the trajectory"):
        build_scene(robot, None, Efforts(traj.t, np.zeros((len(traj), 6)), "e.csv"))


def test_mesh_visuals_are_skipped_with_a_warning(robots) -> None:
    import dataclasses

    from lxml import etree

    robot = robots["seed-sru"]
    desc = robot.description
    leg = desc.legs[0]
    root = etree.fromstring(leg.urdf_text.encode("utf-8"))
    geometry = root.find("link/visual/geometry")  # the root link's only visual
    for child in list(geometry):
        geometry.remove(child)
    etree.SubElement(geometry, "mesh", filename="package://x/base.stl")
    text = etree.tostring(root, encoding="unicode")
    legs = (dataclasses.replace(leg, urdf_text=text),) + desc.legs[1:]
    other = loopdyn.load(dataclasses.replace(desc, legs=legs))
    with pytest.warns(UserWarning, match="mesh visual 'package://x/base.stl' is not drawn"):
        scene = build_scene(other)
    assert len(scene.nodes) == len(build_scene(robot).nodes) - 1


# --- the page -----------------------------------------------------------------------------
def _decoded_commands(page: str) -> list[dict]:
    import umsgpack

    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([^"]+)"\)', page)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def test_page_is_self_contained_and_animation_comes_last(robots) -> None:
    robot = robots["seed-sru"]
    scene = build_scene(robot, _short(robot, "seed-sru", 50))
    page = meshcat_view.static_html(scene)
    assert "MeshCat.Viewer" in page and len(page) > 500_000  # viewer script inlined
    assert not re.search(r'(src|href)="https?://', page)  # nothing fetched from a network
    cmds = _decoded_commands(page)
    kinds = [c["type"] for c in cmds]
    assert kinds[-1] == "set_animation" and kinds.count("set_animation") == 1
    drawn = {c["path"] for c in cmds if c["type"] == "set_object"}
    for n in scene.nodes:
        for s in n.shapes:
            assert f"/meshcat/loopdyn/{n.name}/{s.name}" in drawn
    anim = cmds[-1]
    assert anim["options"]["repetitions"] == float("inf")
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    plat = clips["/meshcat/loopdyn/platform"]
    times = [k["time"] for k in plat["tracks"][0]["keys"]]
    assert plat["fps"] == 1 and np.allclose(times, scene.times - scene.times[0])  # seconds
    assert 'id="loopdyn-time"' in page and '<div id="loopdyn-legend">' not in page


def test_page_with_efforts_has_a_legend_and_colour_tracks(robots) -> None:
    robot = robots["servo-rus"]
    traj = _short(robot, "servo-rus", 30)
    res = loopdyn.inverse_trajectory(robot, traj)
    scene = build_scene(robot, traj, Efforts(res.t, res.efforts))
    page = meshcat_view.static_html(scene)
    assert '<div id="loopdyn-legend">' in page and "1.1 N·m (URDF)" in page
    anim = _decoded_commands(page)[-1]
    colour = [a for a in anim["animations"] if a["path"].endswith("/<object>")]
    assert colour and all(a["clip"]["tracks"][0]["name"] == ".material.color" for a in colour)


def test_serve_on_a_free_port_then_close(robots) -> None:
    """port=None: meshcat listens on the first free port from 7000 up (no port found by
    binding and closing, which another program could take in between)."""
    import re
    import urllib.request

    served = served_module.serve(build_scene(robots["servo-rus"]), port=None)
    try:
        assert re.fullmatch(r"http://127\.0\.0\.1:\d+/static/", served.url)
        with urllib.request.urlopen(served.url, timeout=10) as page:
            assert b"meshcat" in page.read().lower()
    finally:
        served.close()
    assert served.process.poll() is not None


def test_port_in_use_is_one_clear_line(robots, capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        code = main(["preview", "servo-rus", "--port", str(port)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert f"port {port} on 127.0.0.1 is in use" in err[0] and "--port" in err[0]


def test_a_missing_browser_is_one_clear_line(monkeypatch: pytest.MonkeyPatch) -> None:
    import loopdyn
    from loopdyn.viz import browser

    monkeypatch.setattr(browser, "CHROMIUM", ("no-such-browser-here",))
    monkeypatch.setenv("PATH", os.devnull)
    monkeypatch.delenv("LOOPDYN_CHROMIUM", raising=False)
    with pytest.raises(loopdyn.LoopdynError, match="apt-get install chromium") as err:
        browser.find_chromium()
    assert "\n" not in str(err.value)


# --- plots --------------------------------------------------------------------------------
def _png_ok(path: Path) -> None:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000


def test_inverse_figure_has_four_labelled_axes(robots, tmp_path: Path) -> None:
    robot = robots["seed-sru"]
    traj = _short(robot, "seed-sru", 40)
    res = loopdyn.inverse_trajectory(robot, traj)
    fig = plots.figure_inverse(res, robot)  # pose from the leg joints
    axes = fig.get_axes()
    assert len(axes) == 4
    assert [a.get_ylabel() for a in axes] == ["effort [N·m]", "actuated joint [rad]",
                                              "position [m]", "orientation [deg]"]
    assert axes[-1].get_xlabel() == "time t [s]"
    z = axes[2].get_lines()[2].get_ydata()
    assert np.allclose(z, traj.xyz[:, 2], atol=1e-9)  # the pose from FK is the trajectory's
    out = tmp_path / "inv.png"
    plots.save_png(fig, out)
    _png_ok(out)
    assert not list(tmp_path.glob(".inv.png.*"))


def test_simulation_figure_draws_the_runs_numbers(robots) -> None:
    """The simulation figure's curves are the run's: each leg's input effort at the
    output times, each actuated joint's travel, the platform's height (what is drawn,
    read back from the axes)."""
    robot = robots["servo-rus"]
    traj = _short(robot, "servo-rus", 20)
    res = loopdyn.inverse_trajectory(robot, traj)
    eff = Efforts(res.t, res.efforts)
    sim = loopdyn.simulate(robot, eff, integrator="rk4", dt=2e-3)
    fig = plots.figure_simulation(sim, robot, eff)
    axes = fig.get_axes()
    assert len(axes) == 4
    t = np.asarray(sim.trajectory.t)
    for j in range(6):
        x, y = axes[0].get_lines()[j].get_data()
        np.testing.assert_allclose(x, t)
        np.testing.assert_allclose(y, np.interp(t, eff.t, eff.f[:, j]), rtol=1e-12,
                                   atol=1e-12)
        np.testing.assert_allclose(axes[1].get_lines()[j].get_ydata(),
                                   np.asarray(sim.q)[:, j], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(axes[2].get_lines()[2].get_ydata(),
                               np.asarray(sim.trajectory.xyz)[:, 2], rtol=1e-12)


# --- the command line -----------------------------------------------------------------------
def _traj_file(tmp_path: Path, name: str, n: int = 40, lift: float = 0.0) -> Path:
    robot = loopdyn.load(name)
    traj = sample_trajectory(name, robot.home, duration=n / 100)
    if lift:
        xyz = traj.xyz.copy()
        xyz[n // 2:, 2] += lift
        traj = Trajectory(traj.t, xyz, traj.rpy)
    path = tmp_path / "traj.csv"
    path.write_text(trajectory_text(traj))
    return path


def test_cli_preview_html(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    traj = _traj_file(tmp_path, "flight-simulator")
    eff = tmp_path / "e.csv"
    assert main(["inverse", "flight-simulator", str(traj), "-o", str(eff), "--quiet",
                 "--plot", str(tmp_path / "inv.png")]) == 0
    _png_ok(tmp_path / "inv.png")
    page = tmp_path / "p.html"
    assert main(["preview", "flight-simulator", str(traj), "--efforts", str(eff),
                 "--html", str(page)]) == 0
    assert f"loopdyn: wrote {page}" in capsys.readouterr().err
    text = page.read_text(encoding="utf-8")
    assert "loopdyn preview: flight-simulator" in text and "loopdyn-legend" in text
    home = tmp_path / "home.html"
    assert main(["preview", "servo-rus", "--html", str(home), "--quiet"]) == 0
    assert home.stat().st_size > 500_000


def test_cli_simulate_plot(tmp_path: Path) -> None:
    traj = _traj_file(tmp_path, "servo-rus", 20)
    eff, motion, png = tmp_path / "e.csv", tmp_path / "m.csv", tmp_path / "sim.png"
    assert main(["inverse", "servo-rus", str(traj), "-o", str(eff), "--quiet"]) == 0
    assert main(["simulate", "servo-rus", str(eff), "-o", str(motion), "--quiet",
                 "--integrator", "rk4", "--dt", "0.002", "--plot", str(png)]) == 0
    _png_ok(png)


def _one_line_error(capsys, argv: list[str], *outs: Path) -> str:
    code = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    for out in outs:
        assert not out.exists()
        assert not list(out.parent.glob(f".{out.name}.*"))
    return err[0]


def test_cli_unreachable_trajectory_names_the_sample_and_writes_nothing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    traj = _traj_file(tmp_path, "servo-rus", 40, lift=1.0)  # 1 m up: far out of reach
    page = tmp_path / "p.html"
    line = _one_line_error(capsys, ["preview", "servo-rus", str(traj), "--html", str(page)],
                           page)
    assert f"{traj}: sample 21 (t=0.2 s)" in line, line


def test_cli_bad_preview_and_plot_arguments(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    traj = _traj_file(tmp_path, "servo-rus", 20)
    page = tmp_path / "p.html"
    line = _one_line_error(capsys, ["preview", "servo-rus", "--efforts", str(traj),
                                    "--html", str(page)], page)
    assert "needs the trajectory" in line
    line = _one_line_error(capsys, ["preview", "servo-rus", "--html",
                                    str(tmp_path / "no" / "p.html")])
    assert "does not exist" in line
    out, png = tmp_path / "e.csv", tmp_path / "e.jpg"
    line = _one_line_error(capsys, ["inverse", "servo-rus", str(traj), "-o", str(out),
                                    "--plot", str(png)], out, png)
    assert "must end in .png" in line
