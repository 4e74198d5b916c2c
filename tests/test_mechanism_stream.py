"""The mechanism stream (:class:`loopdyn.mechanism.MechanismStream`), one sample at a
time, against the reference engine (:func:`loopdyn.mechanism.dynamics.
inverse_trajectory`: SVDs, Pinocchio's RNEA, sample after sample) and the batched
compiled engine on the same motions: the efforts, the tree's state and the force left
on the idle modes; errors of the same kind at the same sample, after which the stream
goes on from the last good sample; a model the compiled engine does not take runs the
reference."""

from __future__ import annotations

import numpy as np
import pytest
from test_mechanism import fourbar
from test_mechanism_fast import (
    _jump,
    _out_of_reach,
    _undriven,
    case,
    plate_on_a_planar_joint,
    reference,
    rel,
)

from loopdyn.errors import LoopdynError, TrajectoryError
from loopdyn.mechanism import MechanismStream
from loopdyn.mechanism import kinematics as kin
from loopdyn.mechanism.dynamics import inverse_trajectory
from loopdyn.mechanism.fast import can_run_fast, inverse_trajectory_fast
from loopdyn.mechanism.loading import Assembled
from loopdyn.mechanism.model import build


def _stream_run(mech, t, u, ud, udd, q0, options):
    stream = MechanismStream(Assembled(mech, q0, np.zeros(0)), **options)
    phi, q, v, idle = [], [], [], []
    for i in range(len(t)):
        phi.append(stream.step(t[i], u[i], ud[i], udd[i]))
        q.append(stream.q)
        v.append(stream.v)
        idle.append(np.linalg.norm(stream.idle_force))
    assert stream.count == len(t)
    return np.array(phi), np.array(q), np.array(v), np.array(idle)


@pytest.mark.parametrize("name", ["fourbar_redundant", "delta", "rss_light_rod",
                                  "digit_like", "two_arms", "stewart", "crank_slider"])
def test_a_stream_gives_the_reference_efforts(name: str) -> None:
    """Redundant weighted actuation, massive and massless idle modes, two arms on one
    object, a free-flyer Stewart, a continuous joint: φ to 1e-10 of the largest effort
    and the states to 1e-9 against the reference; the batched compiled engine, which
    runs the same kernels, to 1e-12 (its closure solve started from the prediction as
    the stream's: the Stewart legs' closed forms, which the batch starts from, give the
    same joints to the closure tolerance, tests/test_closed_legs.py)."""
    mech, t, u, ud, udd, q0, options = case(name)
    assert can_run_fast(mech)
    phi, q, v, idle = _stream_run(mech, t, u, ud, udd, q0, options)
    ref = reference(name)
    assert rel(phi, ref.phi) < 1e-10, rel(phi, ref.phi)
    assert np.abs(q - ref.q).max() < 1e-9
    assert rel(v, ref.v) < 1e-9
    if ref.idle_force.size:
        scale = max(1.0, np.abs(ref.phi).max())
        assert np.abs(idle - np.linalg.norm(ref.idle_force, axis=1)).max() < 1e-9 * scale
    batched = inverse_trajectory_fast(mech, t, u, ud, udd, q_start=q0, closed_forms=False,
                                      **options)
    assert rel(phi, batched.phi) < 1e-12
    assert np.abs(q - batched.q).max() < 1e-12


@pytest.mark.parametrize("bad, kind, index", [
    (_jump, "BranchLostError", 25), (_out_of_reach, "WorkspaceError", 40),
    (_undriven, "SingularConfigurationError", 0)])
def test_a_stream_fails_where_the_reference_does(bad, kind, index) -> None:
    mech, t, u, ud, udd, q0 = bad()
    with pytest.raises(TrajectoryError) as expected:
        inverse_trajectory(mech, t, u, ud, udd, q_start=q0)
    stream = MechanismStream(Assembled(mech, q0, np.zeros(0)))
    for i in range(index):
        stream.step(t[i], u[i], ud[i], udd[i])
    with pytest.raises(TrajectoryError) as got:
        stream.step(t[index], u[index], ud[index], udd[index])
    assert type(got.value).__name__ == type(expected.value).__name__ == kind
    assert got.value.index == expected.value.index == index
    assert got.value.message == expected.value.message
    assert stream.count == index


def test_after_an_error_the_stream_goes_on_from_the_last_good_sample() -> None:
    """The crank jumps at sample 25 (refused); the same sample without the jump, and
    those after it, then give the efforts of the motion without the jump."""
    mech, t, u, ud, udd, q0 = _jump()
    smooth = u.copy()
    smooth[25:] -= 1.2
    ref = inverse_trajectory(mech, t, smooth, ud, udd, q_start=q0)
    stream = MechanismStream(Assembled(mech, q0, np.zeros(0)))
    phi = []
    for i in range(len(t)):
        if i == 25:
            with pytest.raises(TrajectoryError):
                stream.step(t[i], u[i], ud[i], udd[i])
        phi.append(stream.step(t[i], smooth[i], ud[i], udd[i]))
    assert rel(np.array(phi), ref.phi) < 1e-10


def test_bad_input_is_refused_with_one_line_and_changes_nothing() -> None:
    mech = build(fourbar())
    q0, _ = kin.assemble(mech, u=np.array([0.5]))
    stream = MechanismStream(Assembled(mech, q0, np.zeros(0)))
    first = stream.step(0.0, [0.5], [0.1], [0.0])
    for args, words in (((0.01, [0.5, 0.1], [0.1], [0.0]), "u must have 1 value,"),
                        ((0.01, [0.5], [0.1], [[0.0, 1.0]]), "udd must have 1 value,"),
                        ((0.01, ["a"], [0.1], [0.0]), "must be numbers"),
                        ((0.01, 0.5, [0.1], [0.0]), "u must have 1 value,"),
                        ((0.01, [0.5], [np.inf], [0.0]), "not finite"),
                        ((0.01, [0.5], [0.1], [np.nan]), "not finite"),
                        ((0.0, [0.5], [0.1], [0.0]), "does not come after"),
                        ((float("nan"), [0.5], [0.1], [0.0]), "does not come after"),
                        ((float("inf"), [0.5], [0.1], [0.0]), "does not come after")):
        with pytest.raises(LoopdynError, match=words) as err:
            stream.step(*args)
        assert "\n" not in str(err.value)
    assert stream.count == 1
    # the next good sample is what a fresh stream computes after the first
    again = MechanismStream(Assembled(mech, q0, np.zeros(0)))
    np.testing.assert_array_equal(again.step(0.0, [0.5], [0.1], [0.0]), first)
    np.testing.assert_array_equal(stream.step(0.01, [0.501], [0.1], [0.0]),
                                  again.step(0.01, [0.501], [0.1], [0.0]))
    with pytest.raises(LoopdynError, match="q_start must have"):
        MechanismStream(Assembled(mech, q0, np.zeros(0)), q_start=q0[:2])
    for weights in ([1.0, 2.0], [0.0], [np.nan]):
        with pytest.raises(LoopdynError, match="weights must be 1 positive numbers"):
            MechanismStream(Assembled(mech, q0, np.zeros(0)), weights=weights)


def test_a_model_the_compiled_engine_does_not_take_streams_on_the_reference() -> None:
    """A planar joint (JointModelPlanar): every sample by the reference, its results."""
    mech = plate_on_a_planar_joint()
    assert not can_run_fast(mech)
    q0, _ = kin.assemble(mech)
    t = np.linspace(0.0, 0.5, 20)
    u = (0.3 * t)[:, None]
    ud, udd = np.full((20, 1), 0.3), np.zeros((20, 1))
    ref = inverse_trajectory(mech, t, u, ud, udd, q_start=q0)
    phi, q, _, _ = _stream_run(mech, t, u, ud, udd, q0, {})
    np.testing.assert_array_equal(phi, ref.phi)
    np.testing.assert_array_equal(q, ref.q)


@pytest.mark.parametrize("name", ["fourbar", "delta"])
@pytest.mark.parametrize("what", ["chain", "efforts"])
def test_samples_handed_to_the_reference_keep_the_stream_on_its_track(name, what) -> None:
    """The compiled kernels hand a sample to the reference (a borderline closure solve
    or rank: here forced at samples 0, 7 and 8): the reference computes it from the
    stream's last sample, the kernels go on from it, and the run keeps the reference's
    efforts and states."""
    mech, t, u, ud, udd, q0, options = case(name)
    stream = MechanismStream(Assembled(mech, q0, np.zeros(0)), **options)
    chain, efforts = stream._chain, stream._efforts
    phi, q = [], []
    for i in range(len(t)):
        forced = i in (0, 7, 8)
        if what == "chain":
            stream._chain = (lambda *a: 0) if forced else chain
        else:
            def flagged(*a, forced=forced):
                efforts(*a)
                stream._blk.flag[0] = int(forced)
            stream._efforts = flagged
        phi.append(stream.step(t[i], u[i], ud[i], udd[i]))
        q.append(stream.q)
    ref = reference(name)
    assert rel(np.array(phi), ref.phi) < 1e-10
    assert np.abs(np.array(q) - ref.q).max() < 1e-9
