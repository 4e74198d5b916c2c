"""One model type: every MODEL argument loads to an ``Assembled`` mechanism, closed at
its home; a Stewart robot's is a ``ParallelRobot``, whose mechanism (built at its first
use) is the one the general core builds from the same description."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import loopdyn
from loopdyn.mechanism import kinematics as kin
from loopdyn.mechanism.loading import load_mechanism
from tests.test_conditioning import fivebar_xml

REPO = Path(__file__).resolve().parents[1]
FIVEBAR = REPO / "tests" / "data" / "example-parallel-robots" / "5bar_linkage" / "robot.urdf"


@pytest.fixture(scope="module")
def mjcf(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("one") / "fivebar.xml"
    path.write_text(fivebar_xml())
    return path


@pytest.mark.parametrize("model", [
    "servo-rus",                                   # a shipped name
    "src/loopdyn/robots/seed-sru.toml",            # a parametric file
    "urdf/flight-simulator/assembly.json",         # an assembly
    "urdf/two-arms/two-arms.json",                 # a mechanism file
    "mjcf",                                        # MJCF with equality loops
    "urdf-loops",                                  # a URDF with its robot.yaml
])
def test_every_model_kind_loads_to_one_type_closed_at_home(model, mjcf, monkeypatch) -> None:
    monkeypatch.chdir(REPO)
    path = {"mjcf": str(mjcf), "urdf-loops": str(FIVEBAR)}.get(model, model)
    asm = loopdyn.load(path)
    assert isinstance(asm, loopdyn.Assembled)
    mech = asm.mech
    residual = kin.residual(mech, kin.Scratch.of(mech), asm.q_home)
    assert residual.size == 0 or np.abs(residual).max() < 1e-10
    assert asm.correction.shape == (mech.nv,)
    # the Stewart specialisation exactly where the legs have closed forms
    assert isinstance(asm, loopdyn.ParallelRobot) == (model in (
        "servo-rus", "src/loopdyn/robots/seed-sru.toml", "urdf/flight-simulator/assembly.json"))


@pytest.mark.parametrize("name", ["flight-simulator", "seed-sru", "servo-rus"])
def test_a_stewart_robots_mechanism_is_the_general_cores(name) -> None:
    """The ParallelRobot's own mechanism: the tree, home and closures the general loader
    builds from the name; its q_home is the platform's pose then the legs' joints
    (theta_home, the Stewart engines' home)."""
    robot = loopdyn.load(name)
    general = load_mechanism(name)
    assert robot.mech.nv == general.mech.nv == 6 + 36
    assert robot.mech.actuated == general.mech.actuated
    np.testing.assert_array_equal(robot.q_home, general.q_home)
    np.testing.assert_allclose(robot.q_home[:3], robot.home.p, atol=0)
    np.testing.assert_allclose(robot.q_home[7:], np.ravel(robot.theta_home), atol=0)
    assert robot.mech is robot.mech  # built once


def test_a_modified_mechanism_drops_the_specialisation() -> None:
    """with_mechanism (other ratings, inertias): a plain Assembled at the same home, not
    a ParallelRobot whose closed forms would no longer describe it."""
    robot = loopdyn.load("servo-rus")
    other = robot.with_mechanism(robot.mech)
    assert type(other) is loopdyn.Assembled
    np.testing.assert_array_equal(other.q_home, robot.q_home)
