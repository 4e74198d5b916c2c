"""The shipped two-arm example (urdf/two-arms: two UR5s of example-robot-data holding a
box; twelve motors, six degrees of freedom): its least-norm efforts against an
independent Lagrange-multiplier solve, and Pinocchio's constrained forward dynamics
under those efforts giving back the accelerations."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from loopdyn.cli import main
from loopdyn.io.csvfiles import read_trajectory
from loopdyn.mechanism import kinematics as kin
from loopdyn.mechanism.dynamics import inverse_sample, inverse_trajectory
from loopdyn.mechanism.loading import load_mechanism

REPO = Path(__file__).resolve().parent.parent
MODEL = REPO / "urdf" / "two-arms" / "two-arms.json"
TRAJ = REPO / "urdf" / "two-arms" / "trajectory.csv"


@pytest.fixture(scope="module")
def two_arms():
    return load_mechanism(MODEL)


def _least_norm_lagrange(S: np.ndarray, K: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """min |φ| over all (φ, λ) with S φ + Kᵀ λ = τ: the general solution x0 + Z y of
    the (under-determined) Lagrange system, then the y that makes φ shortest."""
    A = np.hstack([S, K.T])
    x0 = np.linalg.lstsq(A, tau, rcond=None)[0]
    _, sv, Vt = np.linalg.svd(A)
    rank = int(np.sum(sv > 1e-10 * sv[0]))
    Z = Vt[rank:].T
    n_a = S.shape[1]
    y = np.linalg.lstsq(Z[:n_a], -x0[:n_a], rcond=None)[0]
    return (x0 + Z @ y)[:n_a]


def test_two_arms_assembled_and_redundant(two_arms) -> None:
    mech, q = two_arms.mech, two_arms.q_home
    s = kin.Scratch.of(mech)
    assert np.abs(kin.residual(mech, s, q)).max() < 1e-12
    shp = kin.shaping(mech, s, q)
    assert (shp.rank_K, shp.N.shape[1], shp.idle.shape[1]) == (12, 6, 0)
    assert mech.S.shape == (18, 12)


def test_least_norm_efforts_against_lagrange_and_pinocchio(two_arms) -> None:
    mech = two_arms.mech
    s = kin.Scratch.of(mech)
    traj = read_trajectory(TRAJ)
    u = np.column_stack([traj.xyz, traj.rpy])
    ud = np.column_stack([traj.v, traj.omega])
    udd = np.column_stack([traj.a, traj.domega])
    res = inverse_trajectory(mech, traj.t[:101], u[:101], ud[:101], udd[:101],
                             q_start=two_arms.q_home)
    assert res.redundant
    model = mech.model
    data = model.createData()
    cms = []
    for fa, fb in mech.frame_ids:
        Fa, Fb = model.frames[fa], model.frames[fb]
        cms.append(pin.RigidConstraintModel(pin.ContactType.CONTACT_6D, model, Fa.parentJoint,
                                            pin.SE3(Fa.placement), Fb.parentJoint,
                                            pin.SE3(Fb.placement), pin.ReferenceFrame.LOCAL))
    cds = [c.createData() for c in cms]
    pin.initConstraintDynamics(model, data, cms, cds)
    prox = pin.ProximalSettings(1e-14, 1e-12, 100)
    for i in (0, 40, 100):
        q, v = res.q[i], res.v[i]
        sample = inverse_sample(mech, s, q, ud[i], udd[i])
        np.testing.assert_allclose(sample.phi, res.phi[i], rtol=1e-12, atol=1e-12)
        K = kin.constraint_jacobian(mech, s, q)
        tau = pin.rnea(model, data, q, v, sample.vdot)
        ref = _least_norm_lagrange(mech.S, K, tau)
        assert np.abs(ref - sample.phi).max() < 1e-9 * np.abs(ref).max()
        a = pin.constraintDynamics(model, data, q, v, mech.S @ sample.phi, cms, cds, prox)
        assert np.abs(a - sample.vdot).max() < 1e-9 * max(1.0, np.abs(a).max())
        # the box follows the trajectory: its frame's acceleration is the one asked for
        assert np.abs(kin.coordinate_map(mech, s, q) @ sample.vdot
                      + kin.coordinate_drift(mech, s, q, v) - udd[i]).max() < 1e-9


def test_cli_says_redundant(tmp_path: Path, capsys) -> None:
    out = tmp_path / "e.csv"
    assert main(["inverse", str(MODEL), str(TRAJ), "-o", str(out)]) == 0
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert "redundant actuation: the least-norm efforts" in line
    header = out.read_text().splitlines()[0].split(",")
    assert header[:3] == ["t", "left_shoulder_pan_joint", "left_shoulder_lift_joint"]
    assert len(header) == 1 + 36
