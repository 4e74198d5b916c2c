"""The README's Python blocks run as written (from the repository's top folder, as a
user who cloned it would), and say what they claim."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
BLOCKS = re.findall(r"```python\n(.*?)```", (REPO / "README.md").read_text(), re.S)


def test_the_readme_has_python_blocks() -> None:
    assert len(BLOCKS) >= 2


@pytest.mark.parametrize("k", range(len(BLOCKS)))
def test_a_readme_python_block_runs(k: int, monkeypatch, capsys) -> None:
    monkeypatch.chdir(REPO)
    scope: dict = {}
    exec(compile(BLOCKS[k], f"README.md python block {k + 1}", "exec"), scope)
    if "stream" in scope and "res" in scope:  # the stream's first sample is the batch's
        np.testing.assert_allclose(scope["phi"], scope["res"].phi[0], rtol=1e-9,
                                   atol=1e-9 * np.abs(scope["res"].phi).max())


def test_the_readme_is_at_most_20_kib() -> None:
    """One path explained once: the details live in docs/ (issue 20)."""
    assert len((REPO / "README.md").read_bytes()) <= 20 * 1024


@pytest.mark.parametrize("doc", ["README.md", *sorted(
    str(p.relative_to(REPO)) for p in (REPO / "docs").glob("*.md"))])
def test_relative_links_lead_to_files(doc: str) -> None:
    """Every relative link of the README and of docs/*.md names a file that exists."""
    path = REPO / doc
    for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", path.read_text()):
        if "://" in target or target.startswith("mailto:"):
            continue
        assert (path.parent / target).exists(), (doc, target)


def test_one_loader_one_reader_one_inverse_for_every_model(monkeypatch) -> None:
    """loopdyn.load, loopdyn.read_trajectory and loopdyn.inverse on a Stewart robot and
    on a mechanism (the flight simulator as a mechanism through its task frame): the
    same efforts from both, to 1e-10 of the largest, also from the Stewart robot given
    a mechanism trajectory; a trajectory of the wrong kind is a one-line InputError."""
    import loopdyn
    from loopdyn.errors import InputError

    monkeypatch.chdir(REPO)
    path = "urdf/flight-simulator/trajectory.csv"
    robot = loopdyn.load("flight-simulator")
    asm = loopdyn.load("flight-simulator", task="platform")
    assert type(robot).__name__ == "ParallelRobot" and type(asm).__name__ == "Assembled"
    a = loopdyn.inverse(robot, loopdyn.read_trajectory(path)).efforts
    b = loopdyn.inverse(asm, loopdyn.read_trajectory(path, asm)).phi
    assert np.abs(a - b).max() < 1e-10 * np.abs(a).max()
    with pytest.raises(InputError, match="read_trajectory"):
        loopdyn.inverse(asm, loopdyn.read_trajectory(path))
    # one model type: the Stewart robot is a mechanism too, and the general core takes
    # it (its mechanism built at the first use) to the same efforts
    assert isinstance(robot, loopdyn.Assembled) and isinstance(asm, loopdyn.Assembled)
    c = loopdyn.inverse(robot, loopdyn.read_trajectory(path, asm)).phi
    assert np.abs(a - c).max() < 1e-10 * np.abs(a).max()
    with pytest.raises(InputError, match="platform's pose"):
        loopdyn.inverse(robot, np.zeros((3, 6)))
    two = loopdyn.load("urdf/two-arms/two-arms.json")
    res = loopdyn.inverse(two, loopdyn.read_trajectory("urdf/two-arms/trajectory.csv", two))
    assert res.phi.shape == (201, 12) and res.redundant
