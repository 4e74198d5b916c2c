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


def test_the_stewart_stream_keeps_the_rule_of_every_model(tmp_path: Path) -> None:
    """The conditioning rule on the Stewart stream, as on the mechanism's: κ after each
    step is the batched engine's; a yaw sweep whose torsional singularity (yaw near
    pi/2) lies between two well-conditioned steps is refused at the step after it, and
    the stream stays at the last good step (it goes on from there); a limit between
    the steps' κ refuses the first step beyond it; max_condition=None keeps no rule."""
    from loopdyn.description.shipped import shipped_text
    from loopdyn.errors import SingularConfigurationError

    toml = tmp_path / "wide.toml"  # joints free enough to turn through the singularity
    toml.write_text(shipped_text("flight-simulator")
                    .replace("universal_range = [-0.7, 0.7]", "universal_range = [-3.0, 3.0]")
                    .replace("spherical_range = [-0.8, 0.8]", "spherical_range = [-3.0, 3.0]")
                    .replace("stroke = [1.55, 2.35]", "stroke = [0.5, 4.0]"))
    robot = loopdyn.load(toml)
    yaws = [0.0, 0.3, 0.6, 0.9, 1.15, 1.35, 1.45, 1.7]
    zero = np.zeros(6)

    def u(yaw):
        return np.concatenate([robot.home.p, [0.0, 0.0, yaw]])

    stream = loopdyn.Stream(robot)
    kappas = []
    for i, yaw in enumerate(yaws[:-1]):
        stream.step(0.5 * i, u(yaw), zero, zero)
        kappas.append(stream._engine.condition)
    before = loopdyn.inverse(robot, loopdyn.Trajectory(
        0.5 * np.arange(7), np.tile(robot.home.p, (7, 1)),
        np.column_stack([np.zeros(7), np.zeros(7), yaws[:-1]]),
        omega=np.zeros((7, 3)), v=np.zeros((7, 3)), domega=np.zeros((7, 3)),
        a=np.zeros((7, 3))), condition=True).condition
    np.testing.assert_allclose(kappas, before, rtol=1e-9)
    with pytest.raises(SingularConfigurationError, match="det T changed sign") as err:
        stream.step(3.5, u(yaws[-1]), zero, zero)
    assert err.value.t == 3.5
    assert stream._engine.pose.rpy[2] == pytest.approx(1.45)  # the last good step
    stream.step(3.5, u(1.40), zero, zero)  # and it goes on from there
    free = loopdyn.Stream(robot, max_condition=None)
    for i, yaw in enumerate(yaws):
        free.step(0.5 * i, u(yaw), zero, zero)  # no rule: across, on the other mode
    limit = 0.5 * (kappas[3] + kappas[4])
    assert kappas[3] < limit < kappas[4]  # κ grows towards the singularity
    strict = loopdyn.Stream(robot, max_condition=limit)
    for i in range(4):
        strict.step(0.5 * i, u(yaws[i]), zero, zero)
    with pytest.raises(SingularConfigurationError, match="near-singular: the scaled"):
        strict.step(2.0, u(yaws[4]), zero, zero)
