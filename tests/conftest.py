"""Shared fixtures: the shipped robots, built once per session."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import settings

import loopdyn

settings.register_profile("ci", max_examples=20, deadline=None, derandomize=True)
settings.register_profile("thorough", max_examples=500, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))  # thorough: bug hunts

SHIPPED = ("flight-simulator", "seed-sru", "servo-rus")


@pytest.fixture(scope="session", params=SHIPPED)
def shipped(request: pytest.FixtureRequest) -> loopdyn.ParallelRobot:
    """Each shipped robot in turn."""
    return loopdyn.load(request.param)


@pytest.fixture(scope="session")
def robots() -> dict[str, loopdyn.ParallelRobot]:
    return {name: loopdyn.load(name) for name in SHIPPED}


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261212)


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels(tmp_path_factory: pytest.TempPathFactory) -> None:
    """Compile the numba kernels once, before the first test: on a fresh clone the cache
    is empty, and the command line's first run would say "compiling" on stderr, one line
    more in the tests that count the lines of a refusal."""
    from loopdyn.dynamics import kernels

    if not (kernels.cache_missing("inverse") or kernels.cache_missing("simulate")):
        return
    from loopdyn.cli import main
    from loopdyn.io.csvfiles import trajectory_text
    from loopdyn.samples import sample_trajectory

    folder = tmp_path_factory.mktemp("compile")
    traj, eff, out = folder / "t.csv", folder / "e.csv", folder / "m.csv"
    robot = loopdyn.load("flight-simulator")
    traj.write_text(trajectory_text(sample_trajectory("flight-simulator", robot.home,
                                                      duration=0.05)))
    assert main(["inverse", "flight-simulator", str(traj), "-o", str(eff), "--quiet"]) == 0
    assert main(["simulate", "flight-simulator", str(eff), "-o", str(out), "--quiet"]) == 0
