"""``loopdyn.Stream``: one streaming class for every model, one ``step(t, u, ud, udd)``.

The flight simulator's shipped trajectory streamed sample by sample on the Stewart
engine (closed-form legs, the combined model) and on the same robot as a mechanism
(``task="platform"``: the general closure, twist map and compiled kernels): the same
efforts to 1e-9 of the largest; each against its engine's batch run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import loopdyn
from loopdyn.errors import InputError

REPO = Path(__file__).resolve().parents[1]
TRAJ = REPO / "urdf" / "flight-simulator" / "trajectory.csv"


def _stream(model, traj, n: int, **options) -> np.ndarray:
    stream = loopdyn.Stream(model, **options)
    rows = []
    for i in range(n):
        u = np.concatenate([traj.xyz[i], traj.rpy[i]])
        ud = np.concatenate([traj.v[i], traj.omega[i]])
        udd = np.concatenate([traj.a[i], traj.domega[i]])
        rows.append(stream.step(traj.t[i], u, ud, udd))
    return np.array(rows)


def test_one_stream_gives_both_engines_efforts() -> None:
    traj = loopdyn.read_trajectory(TRAJ)
    n = 60
    stewart = _stream(loopdyn.load("flight-simulator"), traj, n)
    mech = _stream(loopdyn.load("flight-simulator", task="platform"), traj, n)
    scale = np.abs(stewart).max()
    assert scale > 1e3  # a 1.5 t platform's legs
    assert np.abs(mech - stewart).max() < 1e-9 * scale
    batch = loopdyn.inverse(loopdyn.load("flight-simulator"), traj).efforts[:n]
    assert np.abs(batch - stewart).max() < 1e-9 * scale


def test_a_wrench_on_the_stewart_stream_is_the_engines() -> None:
    traj = loopdyn.read_trajectory(TRAJ)
    w = np.array([0.0, 0.0, -2.0e4, 0.0, 0.0, 0.0])
    pushed = _stream(loopdyn.load("flight-simulator"), traj, 5, wrench=w)
    batch = loopdyn.inverse(loopdyn.load("flight-simulator"), traj, wrench=w).efforts[:5]
    assert np.abs(pushed - batch).max() < 1e-9 * np.abs(batch).max()
    plain = _stream(loopdyn.load("flight-simulator"), traj, 5)
    assert np.abs(pushed - plain).min() > 100.0  # 20 kN down: every leg carries more


@pytest.mark.parametrize("options, words", [
    ({"weights": [1.0] * 6}, "weights"),
    ({"wrench": [1.0, 2.0]}, "wrench"),
])
def test_bad_stream_options_are_refused(options, words) -> None:
    with pytest.raises(InputError, match=words):
        loopdyn.Stream(loopdyn.load("flight-simulator"), **options)


def test_a_bad_sample_is_refused_naming_its_time() -> None:
    stream = loopdyn.Stream(loopdyn.load("flight-simulator"))
    with pytest.raises(InputError, match="t=0.5"):
        stream.step(0.5, [0.0, 0.0, 1.7, 0.0, 0.0], np.zeros(6), np.zeros(6))
