"""The API raises one error family with specific types; layering of the package."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

import loopdyn
from loopdyn.cli.util import Progress as _Progress
from loopdyn.description.parametric import load_parametric
from loopdyn.description.shipped import shipped_text
from loopdyn.io.csvfiles import Trajectory

SRC = Path(__file__).resolve().parent.parent / "src" / "loopdyn"


def _poses(*rows: tuple[float, ...]) -> Trajectory:
    a = np.array(rows, dtype=float)
    z = np.zeros((len(a), 3))
    return Trajectory(a[:, 0], a[:, 1:4], a[:, 4:7], z, z, z, z, source="api")


def test_trajectory_rejects_non_increasing_time() -> None:
    with pytest.raises(loopdyn.InputError, match="strictly increasing"):
        _poses((0, 0, 0, 1.7, 0, 0, 0), (0, 0, 0, 1.7, 0, 0, 0))


def test_workspace_error_names_sample_and_leg() -> None:
    robot = loopdyn.load("servo-rus")
    traj = _poses(*[(0.1 * k, 0, 0, 0.15 + 0.02 * k, 0, 0, 0) for k in range(5)])
    with pytest.raises((loopdyn.WorkspaceError, loopdyn.JointLimitError), match=r"sample \d"
                       ) as info:
        loopdyn.inverse_trajectory(robot, traj)
    assert info.value.index is not None and info.value.t == pytest.approx(0.1 * info.value.index)


def test_joint_limit_error_type() -> None:
    robot = loopdyn.load("flight-simulator")
    traj = _poses(*[(0.1 * k, 0, 0, 1.7 + 0.1 * k, 0, 0, 0) for k in range(7)])
    with pytest.raises(loopdyn.JointLimitError, match="leg1_slide"):
        loopdyn.inverse_trajectory(robot, traj)


def test_singular_configuration_error_type() -> None:
    text = (shipped_text("flight-simulator")
            .replace("universal_range = [-0.7, 0.7]", "universal_range = [-3.0, 3.0]")
            .replace("spherical_range = [-0.8, 0.8]", "spherical_range = [-3.0, 3.0]")
            .replace("stroke = [1.55, 2.35]", "stroke = [0.5, 4.0]"))
    robot = loopdyn.load(load_parametric("wide.toml", text=text))
    traj = _poses(*[(0.1 * k, 0, 0, 1.7, 0, 0, y) for k, y in
                    enumerate(np.linspace(0, np.pi / 2, 12))])
    with pytest.raises(loopdyn.SingularConfigurationError, match="near-singular"):
        loopdyn.inverse_trajectory(robot, traj)
    # with the check off the same poses are computed up to just before the singularity
    ok = loopdyn.inverse_trajectory(robot, _poses(*[(0.1 * k, 0, 0, 1.7, 0, 0, y) for k, y in
                                                    enumerate(np.linspace(0, 1.2, 5))]))
    assert np.all(np.isfinite(ok.efforts))


def test_all_errors_are_loopdyn_errors() -> None:
    for cls in (loopdyn.InputError, loopdyn.AssemblyError, loopdyn.WorkspaceError,
                loopdyn.JointLimitError, loopdyn.SingularConfigurationError,
                loopdyn.BranchLostError, loopdyn.ModelError):
        assert issubclass(cls, loopdyn.LoopdynError)


def test_progress_only_on_a_terminal(monkeypatch: pytest.MonkeyPatch,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    import sys

    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    bar = _Progress("inverse", quiet=False)
    for k in range(1, 11):
        bar(k, 10)
    assert "inverse: 10/10 samples (100%)" in capsys.readouterr().err
    quiet = _Progress("inverse", quiet=True)
    quiet(10, 10)
    assert capsys.readouterr().err == ""


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            names.add(("." * node.level) + (node.module or ""))
    return names


def test_descriptions_do_not_import_pinocchio_and_core_does_not_import_io_or_cli() -> None:
    for path in (SRC / "description").glob("*.py"):
        assert not any(n.startswith("pinocchio") for n in _imports(path)), path
    for folder in ("description", "model", "kinematics", "dynamics"):
        for path in (SRC / folder).glob("*.py"):
            relative = [n for n in _imports(path) if n.startswith(".")]
            bad = [n for n in relative if n.lstrip(".").startswith(("io", "cli", "inverse"))]
            assert not bad, (path, bad)


def _fs_text(**tables: dict) -> str:
    """The flight simulator's parametric file with some table entries replaced."""
    import tomllib

    from helpers import toml_dumps

    data = tomllib.loads(shipped_text("flight-simulator"))
    for table, entries in tables.items():
        data[table].update(entries)
        if "points" in entries:
            for key in ("radius", "angles_deg", "z"):
                data[table].pop(key, None)
    return toml_dumps(data)


def test_singular_home_pose_is_refused_at_load() -> None:
    """Six vertical, parallel legs (platform anchors right above the base ones) leave
    the rotation about z unconstrained: T is singular at home."""
    base = {"radius": 1.5, "angles_deg": [10.0, 110.0, 130.0, 230.0, 250.0, 350.0]}
    text = _fs_text(platform=base, leg={"stroke": [1.0, 2.35]})
    with pytest.raises(loopdyn.ModelError, match="home pose is singular"):
        loopdyn.load(load_parametric("vertical.toml", text=text))


def test_degenerate_anchors_are_refused() -> None:
    text = _fs_text(base={"angles_deg": [10.0, 10.0, 130.0, 230.0, 250.0, 350.0]})
    with pytest.raises(loopdyn.InputError, match="base: anchors 1 and 2 coincide"):
        load_parametric("coincide.toml", text=text)
    line = [[k * 0.5, 0.0, 0.0] for k in range(6)]
    with pytest.raises(loopdyn.InputError, match="collinear"):
        load_parametric("line.toml", text=_fs_text(base={"points": line}))


def test_branch_lost_between_samples_is_named() -> None:
    """servo-rus rolled from +0.25 to -0.25 rad in one 0.1 s step: a crank would swing by
    1.5 rad between two samples, too far to follow the assembly branch."""
    robot = loopdyn.load("servo-rus")
    traj = _poses((0.0, 0, 0, 0.15, 0, 0, 0), (0.1, 0, 0, 0.15, 0.25, 0, 0),
                  (0.2, 0, 0, 0.15, -0.25, 0, 0))
    with pytest.raises(loopdyn.BranchLostError, match=r"sample 3 \(t=0.2 s\): a leg joint jumps"):
        loopdyn.inverse_trajectory(robot, traj)
    # sampled finely, the same motion is followed without a jump
    fine = _poses(*[(0.01 * k, 0, 0, 0.15, 0.25 * np.cos(np.pi * k / 20), 0, 0)
                    for k in range(21)])
    assert np.all(np.isfinite(loopdyn.inverse_trajectory(robot, fine).efforts))
