"""Version-1 assemblies whose legs are beyond the Stewart engines (issue 13): a leg with
groups of three revolute joints made one Pinocchio spherical joint, and a leg of seven
joints with a massless free spin, load as mechanisms. Each is checked against the
Stewart engine on the same physics: the spherical joint replaces three revolute joints
about one point with massless links between them (the same motion, the same inertia),
and a spin joint on a massless link adds only a massless idle mode, held."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

import loopdyn
from loopdyn.cli import main
from loopdyn.errors import ModelError
from loopdyn.io.csvfiles import read_trajectory

REPO = Path(__file__).resolve().parents[1]
N_SAMPLES = 60


def _massless_balls(text: str) -> str:
    """The leg URDF with no inertia on the links between the spherical joint's axes."""
    return re.sub(r'(<link name="[^"]*_ball[12]">)\s*<inertial>.*?</inertial>', r"\1", text,
                  flags=re.S)


def _spin_leg(text: str, leg: str) -> str:
    """A seventh joint: a spin about the rod's axis on a massless link before the ball."""
    text = text.replace(f'<parent link="{leg}_rod"/>\n    <child link="{leg}_ball1"/>',
                        f'<parent link="{leg}_spin"/>\n    <child link="{leg}_ball1"/>')
    spin = (f'  <link name="{leg}_spin"/>\n  <joint name="{leg}_spin" type="continuous">\n'
            f'    <parent link="{leg}_rod"/>\n    <child link="{leg}_spin"/>\n'
            f'    <origin xyz="0 0 0" rpy="0 0 0"/>\n    <axis xyz="0 0 1"/>\n  </joint>\n')
    return text.replace("</robot>", spin + "</robot>")


@pytest.fixture(scope="module")
def assemblies(tmp_path_factory) -> dict[str, Path]:
    """The flight simulator with massless ball links: as a Stewart assembly, with its
    balls as spherical joints, and with a spin joint in every leg."""
    root = tmp_path_factory.mktemp("general-legs")
    base = root / "stewart"
    assert main(["export", "flight-simulator", "-o", str(base), "--quiet"]) == 0
    doc = json.loads((base / "assembly.json").read_text())
    for leg in doc["legs"]:
        f = base / leg["urdf"]
        f.write_text(_massless_balls(f.read_text()))
    (base / "assembly.json").write_text(json.dumps(doc))
    out = {"stewart": base / "assembly.json"}
    for kind in ("spherical", "spin"):
        folder = root / kind
        shutil.copytree(base, folder)
        d = json.loads((folder / "assembly.json").read_text())
        for leg in d["legs"]:
            name = leg["name"]
            if kind == "spherical":
                leg["spherical"] = [[f"{name}_s1", f"{name}_s2", f"{name}_s3"]]
            else:
                f = folder / leg["urdf"]
                f.write_text(_spin_leg(f.read_text(), name))
                # q_home in chain order from the root: the spin comes after the slide
                leg["q_home"] = leg["q_home"][:3] + [0.0] + leg["q_home"][3:]
        (folder / "assembly.json").write_text(json.dumps(d))
        out[kind] = folder / "assembly.json"
    traj = root / "traj.csv"
    lines = (REPO / "urdf" / "flight-simulator" / "trajectory.csv").read_text().splitlines()
    traj.write_text("\n".join(lines[:N_SAMPLES + 1]) + "\n")
    out["traj"] = traj
    return out


def _mechanism_efforts(model: Path, traj: Path, out: Path) -> np.ndarray:
    assert main(["inverse", str(model), str(traj), "-o", str(out), "--quiet"]) == 0
    rows = out.read_text().splitlines()
    header = rows[0].split(",")
    cols = [k for k, h in enumerate(header) if h.endswith("_slide")]
    assert len(cols) == 6, header
    return np.array([[float(r.split(",")[k]) for k in cols] for r in rows[1:]])


@pytest.mark.parametrize("kind", ["spherical", "spin"])
def test_legs_beyond_the_stewart_engines_give_its_efforts(assemblies, kind, tmp_path) -> None:
    robot = loopdyn.load(assemblies["stewart"])
    ref = loopdyn.inverse_trajectory(robot, read_trajectory(assemblies["traj"])).efforts
    got = _mechanism_efforts(assemblies[kind], assemblies["traj"], tmp_path / "e.csv")
    assert np.abs(got - ref).max() < 1e-9 * np.abs(ref).max()


def test_the_spherical_groups_are_single_pinocchio_joints(assemblies) -> None:
    from loopdyn import mechanism

    asm = mechanism.load(str(assemblies["spherical"]))
    model = asm.mech.model
    kinds = [model.joints[j].shortname() for j in range(1, model.njoints)]
    assert kinds.count("JointModelSpherical") == 6
    assert model.nq == 7 + 6 * (3 + 4) and model.nv == 6 + 6 * 6
    spin = mechanism.load(str(assemblies["spin"]))
    from loopdyn.mechanism.kinematics import Scratch, shaping

    shp = shaping(spin.mech, Scratch.of(spin.mech), spin.q_home)
    assert shp.idle.shape[1] == 6  # one free spin per leg


def test_the_stewart_api_says_such_legs_are_mechanisms(assemblies) -> None:
    """The Stewart loader refuses them, naming the mechanism; ``loopdyn.load``, the one
    loader, gives the mechanism."""
    from loopdyn.loading import load as load_robot
    from loopdyn.mechanism.loading import Assembled

    with pytest.raises(ModelError, match="spherical joints.*mechanism"):
        load_robot(assemblies["spherical"])
    asm = loopdyn.load(assemblies["spherical"])
    assert isinstance(asm, Assembled) and len(asm.mech.actuated) == 6


@pytest.mark.parametrize("change, words", [
    (lambda leg: leg.update(spherical=[[leg["name"] + "_s1", leg["name"] + "_s2",
                                        leg["name"] + "_sx"]]), "no such joint"),
    (lambda leg: leg.update(spherical=[[leg["name"] + "_u1", leg["name"] + "_u2",
                                        leg["name"] + "_slide"]]), "revolute"),
    (lambda leg: leg.update(q_home=leg["q_home"] + [0.0, 0.0]), "8 values for the 6 joints"),
])
def test_bad_leg_declarations_are_one_line(assemblies, tmp_path, capsys, change, words) -> None:
    folder = tmp_path / "bad"
    shutil.copytree(assemblies["spherical"].parent, folder)
    d = json.loads((folder / "assembly.json").read_text())
    change(d["legs"][2])
    (folder / "assembly.json").write_text(json.dumps(d))
    out = tmp_path / "e.csv"
    assert main(["inverse", str(folder / "assembly.json"), str(assemblies["traj"]), "-o",
                 str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err
    assert not out.exists()


def test_massive_links_inside_a_spherical_group_are_refused(tmp_path, capsys) -> None:
    folder = tmp_path / "robot"
    assert main(["export", "flight-simulator", "-o", str(folder), "--quiet"]) == 0
    d = json.loads((folder / "assembly.json").read_text())
    for leg in d["legs"]:
        name = leg["name"]
        leg["spherical"] = [[f"{name}_s1", f"{name}_s2", f"{name}_s3"]]
    (folder / "assembly.json").write_text(json.dumps(d))
    assert main(["info", str(folder / "assembly.json")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "must be massless" in err[0], err


def test_such_a_robot_is_previewed_with_its_legs_urdf_visuals(assemblies, tmp_path) -> None:
    from loopdyn.viz.mechanism_scene import model_visuals

    visuals = model_visuals(assemblies["spin"])
    assert visuals.kind == "urdf"
    assert {f"leg{k}/leg{k}_rod" for k in range(1, 7)} <= set(visuals.shapes)
    page = tmp_path / "p.html"
    assert main(["preview", str(assemblies["spin"]), str(assemblies["traj"]), "--html",
                 str(page), "--quiet"]) == 0
    assert page.stat().st_size > 0
