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


WARM_MECHANISM_KERNELS = """
import numpy as np
from pathlib import Path
from loopdyn import mechanism
from loopdyn.mechanism.kinematics import joint_values
asm = mechanism.load(str(Path({folder!r}) / "robot.urdf"))
u = np.tile(joint_values(asm.mech, asm.q_home), (3, 1))
mechanism.inverse(asm, np.arange(3) * 0.01, u, 0 * u, 0 * u)
"""


@pytest.fixture(scope="session", autouse=True)
def mechanism_kernels_compiled_aside():
    """On a fresh clone numba's JIT build of the mechanism engine's kernels is not in
    its cache yet (some 40 s to compile). Short runs and the stream use the build made
    at install, but the tests that compare the two builds, and the threaded pipeline's
    (which only the JIT build runs in parallel), need the JIT: compile it in a process
    of its own from the start of the session, on the core the tests leave idle, so that
    those tests usually find it cached. The tests are correct either way (a test that
    comes first compiles it itself)."""
    import subprocess
    import sys
    from pathlib import Path

    from loopdyn.dynamics.kernels import not_cached
    from loopdyn.mechanism import tree_kernels

    if not not_cached([tree_kernels.chain, tree_kernels.efforts]):
        yield
        return
    folder = Path(__file__).parent / "data" / "example-parallel-robots" / "5bar_linkage"
    proc = subprocess.Popen([sys.executable, "-c", WARM_MECHANISM_KERNELS.format(
        folder=str(folder))], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        env={**os.environ, "LOOPDYN_JIT": "1"})  # (a short run: the install's build else)
    try:
        yield
    finally:
        try:
            proc.wait(timeout=300)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
