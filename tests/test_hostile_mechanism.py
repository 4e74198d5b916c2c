"""Hostile input on the mechanism path (issue 21): the promises the Stewart path keeps,
kept for every model kind — wrong answers with exit 0 closed at their root.

- A task that leaves a motion the actuators drive undetermined is refused (the flight
  simulator's platform with only its position as the task: its orientation would be
  left to the efforts' least-norm choice; a Delta's tool point without its height).
- A tree joint past its limits along an inverse run is refused, naming the time and the
  joint, as the Stewart path refuses a leg joint past its limits.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_mechanism_examples import delta_xml

import loopdyn
from loopdyn.cli import main
from loopdyn.errors import InputError

REPO = Path(__file__).resolve().parents[1]
TRAJ = REPO / "urdf" / "flight-simulator" / "trajectory.csv"


@pytest.fixture(scope="module")
def delta_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("delta-hostile") / "delta.xml"
    path.write_text(delta_xml())
    return path


@pytest.mark.parametrize("model, task", [("flight-simulator", "platform:xyz"),
                                         ("delta", "tcp:xy"), ("delta", "tcp:z")])
def test_a_task_that_leaves_an_actuated_motion_free_is_refused(model, task, delta_file,
                                                               tmp_path, capsys) -> None:
    path = str(delta_file) if model == "delta" else model
    with pytest.raises(InputError, match="undetermined"):
        loopdyn.load(path, task=task)
    out = tmp_path / "e.csv"
    assert main(["inverse", path, str(TRAJ), "--task", task, "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"task {task}" in err and "undetermined" in err
    assert not out.exists()


def test_a_task_that_fixes_every_actuated_motion_is_taken(delta_file) -> None:
    """The Delta's rods spin freely under the task xyz (idle modes that move no motor):
    not refused."""
    asm = loopdyn.load(str(delta_file), task="tcp:xyz")
    from loopdyn.mechanism.kinematics import Scratch, shaping

    shp = shaping(asm.mech, Scratch.of(asm.mech), asm.q_home)
    assert shp.idle.shape[1] == 6
    assert np.abs(shp.idle[asm.mech.act_v]).max() < 1e-12
