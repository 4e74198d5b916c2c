"""The fast mechanism engine (:mod:`loopdyn.mechanism.fast`) against the reference
(:func:`loopdyn.mechanism.dynamics.inverse_trajectory`) on every kind of mechanism the
tests know: the four-bar (point and hinge closures, joint and task coordinates,
redundant weighted actuation), the Delta and 6-R-S-S Stewart MJCF (massive idle
modes), the Gepetto robots of tests/data (a redundant weld; massless idle modes), the
two-arm example, a shipped Stewart as a mechanism (free flyer, unaligned revolute and
prismatic joints), a crank with a continuous joint (cos, sin) driving a translation
joint, and an R-S-S whose rods' spins are partly massless. Then: the errors name the
same sample with the same message; the results do not depend on the thread count or
the block size, to the bit; a joint the fast path does not know falls back to the
reference."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import test_mechanism_examples as ex
from test_mechanism import fourbar

import loopdyn
from loopdyn.errors import TrajectoryError
from loopdyn.io.csvfiles import read_trajectory
from loopdyn.mechanism import kinematics as kin
from loopdyn.mechanism.dynamics import inverse_trajectory
from loopdyn.mechanism.fast import can_run_fast, inverse_trajectory_fast
from loopdyn.mechanism.loading import load_mechanism
from loopdyn.mechanism.mjcf import load_mjcf
from loopdyn.mechanism.model import Closure, MechanismSpec, Task, build
from loopdyn.mechanism.stewart import stewart_spec

REPO = Path(__file__).resolve().parent.parent
DATA = REPO / "tests" / "data" / "example-parallel-robots"


def _smooth(u0, amp, n: int, duration: float = 1.0):
    """u0 + amp (1 - cos 2πt/T)/2 on [0, T] and its exact rates (n samples)."""
    t = np.linspace(0.0, duration, n)
    w = 2 * np.pi / duration
    s, sd, sdd = (1 - np.cos(w * t)) / 2, w * np.sin(w * t) / 2, w * w * np.cos(w * t) / 2
    u0, amp = np.atleast_1d(u0), np.atleast_1d(amp)
    return t, u0 + np.outer(s, amp), np.outer(sd, amp), np.outer(sdd, amp)


def _mjcf(folder: Path, text: str, mask: str):
    (folder / "model.xml").write_text(text)
    spec = load_mjcf(folder / "model.xml")
    spec.task = Task("tcp", mask)
    mech = build(spec)
    q0, _ = kin.assemble(mech)
    return mech, q0


def _crank_and_slider():
    """A crank on a continuous joint about an unaligned axis (Pinocchio's
    RevoluteUnboundedUnaligned, q = cos, sin) whose tip carries, by a point closure, a
    body on a translation joint (three velocities)."""
    urdf = ("<robot name='slider'><link name='ground'/><link name='crank'><inertial>"
            "<origin xyz='0.15 0 0'/><mass value='0.8'/><inertia ixx='1e-3' ixy='0' "
            "ixz='0' iyy='4e-3' iyz='0' izz='4e-3'/></inertial></link>"
            "<joint name='crank' type='continuous'><parent link='ground'/>"
            "<child link='crank'/><axis xyz='0 0.6 0.8'/></joint></robot>")
    model = pin.buildModelFromXML(urdf)
    crank = model.getJointId("crank")
    slide = model.addJoint(0, pin.JointModelTranslation(),
                           pin.SE3(np.eye(3), np.array([0.3, 0.0, 0.0])), "slide")
    model.appendBodyToJoint(slide, pin.Inertia.FromSphere(0.5, 0.05), pin.SE3.Identity())
    model.addFrame(pin.Frame("tip", crank, 0, pin.SE3(np.eye(3), np.array([0.3, 0.0, 0.0])),
                             pin.FrameType.OP_FRAME))
    model.addFrame(pin.Frame("slider", slide, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    spec = MechanismSpec("slider", model, [Closure("point", "tip", "slider")], ["crank"],
                         damping=np.array([0.05, 0.0, 0.0, 0.0]), source="slider")
    return build(spec)


@functools.cache
def case(name: str):
    """(mechanism, t, u, u̇, ü, q_start, options) of a test case."""
    if name.startswith("fourbar"):
        kind = "hinge" if name == "fourbar_hinge" else "point"
        if name == "fourbar_redundant":
            mech = build(fourbar(actuated=("crank_joint", "rocker_joint"),
                                 task=Task("effector", "x")))
            q0, _ = kin.assemble(build(fourbar()), u=np.array([0.9]))
            u0 = kin.coordinates(mech, kin.Scratch.of(mech), q0)
            return (mech, *_smooth(u0, -0.05, 40), q0, {"weights": np.array([3.0, 1.0])})
        mech = build(fourbar(kind))
        q0, _ = kin.assemble(mech, u=np.array([0.5]))
        return (mech, *_smooth(0.5, 2.5, 60), q0, {})
    if name in ("delta", "rss", "rss_light_rod"):
        import tempfile

        folder = Path(tempfile.mkdtemp())
        if name == "delta":
            mech, q0 = _mjcf(folder, ex.delta_xml(), "xyz")
            amp = [0.04, -0.03, 0.05]
        else:
            text = ex.rss_xml()
            if name == "rss_light_rod":  # rod 0 nearly massless: its spin too
                text = text.replace('mass="0.5"', 'mass="1e-9"', 1)
            mech, q0 = _mjcf(folder, text, "xyzrpy")
            amp = [0.02, -0.01, 0.04, 0.0, 0.0, 0.25]
        u0 = kin.coordinates(mech, kin.Scratch.of(mech), q0)
        return (mech, *_smooth(u0, amp, 40), q0, {})
    if name in ("5bar_linkage", "digit_like", "talos_like"):
        asm = load_mechanism(DATA / name / "robot.urdf")
        n_a = len(asm.mech.actuated)
        return (asm.mech, *_smooth(np.zeros(n_a), 0.1 * (-1.0) ** np.arange(n_a), 40),
                asm.mech.q_guess, {})
    if name == "two_arms":  # as tests/test_two_arms.py drives it
        asm = load_mechanism(REPO / "urdf" / "two-arms" / "two-arms.json")
        traj = read_trajectory(REPO / "urdf" / "two-arms" / "trajectory.csv")
        k = slice(0, 101)
        return (asm.mech, traj.t[k], np.column_stack([traj.xyz, traj.rpy])[k],
                np.column_stack([traj.v, traj.omega])[k],
                np.column_stack([traj.a, traj.domega])[k], asm.q_home, {})
    if name == "stewart":  # as tests/test_mechanism.py drives it
        from loopdyn.io.derivatives import with_derivatives

        robot = loopdyn.load("flight-simulator")
        traj = loopdyn.read_trajectory(REPO / "urdf" / "flight-simulator" / "trajectory.csv")
        traj = with_derivatives(loopdyn.Trajectory(traj.t[::8], traj.xyz[::8], traj.rpy[::8],
                                                   traj.omega[::8], traj.v[::8],
                                                   traj.domega[::8], traj.a[::8]))
        mech = build(stewart_spec(robot))
        return (mech, traj.t, np.column_stack([traj.xyz, traj.rpy]),
                np.column_stack([traj.v, traj.omega]), np.column_stack([traj.a, traj.domega]),
                mech.q_guess, {})
    if name == "crank_slider":
        mech = _crank_and_slider()
        return (mech, *_smooth(0.0, 1.5, 40), pin.neutral(mech.model), {})
    raise KeyError(name)


CASES = ["fourbar", "fourbar_hinge", "fourbar_redundant", "delta", "rss", "rss_light_rod",
         "5bar_linkage", "digit_like", "talos_like", "two_arms", "stewart", "crank_slider"]


@functools.cache
def reference(name: str):
    """The reference in the kernels' scheme: undamped idle modes carried by explicit
    Euler on the samples (``idle_rtol=None``)."""
    mech, t, u, ud, udd, q0, options = case(name)
    return inverse_trajectory(mech, t, u, ud, udd, q_start=q0, idle_rtol=None, **options)


def rel(a, b) -> float:
    return float(np.abs(np.asarray(a) - b).max() / max(np.abs(b).max(), 1e-300))


@pytest.mark.parametrize("name", CASES)
def test_the_fast_path_gives_the_reference_efforts(name: str) -> None:
    """φ to 1e-10 of the largest effort; the states to 1e-9 (rad, m; v relative: the
    idle modes' rates, carried from sample to sample, are the most sensitive); the
    force left on the idle modes, in another orthonormal basis of them, by its norm.
    The reference in the kernels' scheme (explicit Euler on the samples for the free
    spins); against the reference's integration between the samples, the efforts
    agree to 1e-6 of the largest (the free spins barely load the motors)."""
    mech, t, u, ud, udd, q0, options = case(name)
    assert can_run_fast(mech)
    ref = reference(name)
    res = inverse_trajectory_fast(mech, t, u, ud, udd, q_start=q0, **options)
    assert res.phi.shape == ref.phi.shape and res.q.shape == ref.q.shape
    assert res.redundant == ref.redundant
    assert rel(res.phi, ref.phi) < 1e-10, rel(res.phi, ref.phi)
    assert np.abs(res.q - ref.q).max() < 1e-9
    assert rel(res.v, ref.v) < 1e-9
    np.testing.assert_array_equal(res.t, ref.t)
    assert res.idle_force.shape == ref.idle_force.shape
    if ref.idle_force.size:
        scale = max(1.0, np.abs(ref.phi).max())
        assert np.abs(np.linalg.norm(res.idle_force, axis=1)
                      - np.linalg.norm(ref.idle_force, axis=1)).max() < 1e-9 * scale
        integrated = inverse_trajectory(mech, t, u, ud, udd, q_start=q0, **options)
        assert rel(res.phi, integrated.phi) < 1e-6, rel(res.phi, integrated.phi)


def test_the_idle_modes_are_what_the_cases_are_meant_to_test() -> None:
    """Massive spins (Delta), massless ones (digit-like), and some of each (the light
    rod): the three ways the fast path decides the idle modes' own dynamics."""
    from loopdyn.mechanism.dynamics import MASSLESS

    found = {}
    for name in ("delta", "digit_like", "rss_light_rod"):
        mech, _, _, _, _, q0, _ = case(name)
        s = kin.Scratch.of(mech)
        Ni = kin.shaping(mech, s, q0).idle
        M = pin.crba(mech.model, s.data, q0)
        M = np.triu(M) + np.triu(M, 1).T + np.diag(mech.armature)
        lam = np.linalg.eigvalsh(Ni.T @ M @ Ni) / (MASSLESS * M.diagonal().max())
        found[name] = (int(np.sum(lam > 1)), int(np.sum(lam < 1)))
    assert found == {"delta": (6, 0), "digit_like": (0, 3), "rss_light_rod": (5, 1)}


def _jump():
    mech = build(fourbar())
    q0, _ = kin.assemble(mech, u=np.array([0.5]))
    t = np.linspace(0.0, 1.0, 40)
    u = 0.5 + 0.2 * t
    u[25:] += 1.2  # the crank jumps: the loop closes on the other side
    return mech, t, u[:, None], np.full((40, 1), 0.2), np.zeros((40, 1)), q0


def _out_of_reach():
    mech = build(fourbar(task=Task("effector", "x")))
    q0, _ = kin.assemble(build(fourbar()), u=np.array([0.5]))
    x0 = kin.coordinates(mech, kin.Scratch.of(mech), q0)[0]
    t = np.linspace(0.0, 1.0, 60)  # x leaves the coupler point's range at sample 41
    return mech, t, (x0 - 0.5 * t)[:, None], np.full((60, 1), -0.5), np.zeros((60, 1)), q0


def _dependent_coordinates():
    mech = build(fourbar(actuated=("crank_joint", "rocker_joint")))
    one = build(fourbar())
    q0, _ = kin.assemble(one, u=np.array([0.5]))
    t = np.linspace(0.0, 0.4, 5)
    ref = inverse_trajectory(one, t, (0.5 + 0.1 * t)[:, None], np.full((5, 1), 0.1),
                             np.zeros((5, 1)), q_start=q0)
    u = ref.q[:, [0, 2]]  # crank and rocker: consistent, but one loop has one dof
    return mech, t, u, ref.v[:, [0, 2]], np.zeros((5, 2)), q0


def _undriven():
    spec = fourbar()
    spec.closures = []
    spec.task = Task("effector", "xy")
    mech = build(spec)
    x = kin.coordinates(mech, kin.Scratch.of(mech), mech.q_guess)
    t = np.linspace(0.0, 0.4, 5)
    return mech, t, np.tile(x, (5, 1)), np.zeros((5, 2)), np.zeros((5, 2)), mech.q_guess


@pytest.mark.parametrize("bad, kind, index", [
    (_jump, "BranchLostError", 25), (_out_of_reach, "WorkspaceError", 40),
    (_dependent_coordinates, "SingularConfigurationError", 0),
    (_undriven, "SingularConfigurationError", 0)])
@pytest.mark.parametrize("block", [None, 7])
def test_errors_name_the_same_sample_as_the_reference(bad, kind, index, block) -> None:
    mech, t, u, ud, udd, q0 = bad()
    with pytest.raises(TrajectoryError) as expected:
        inverse_trajectory(mech, t, u, ud, udd, q_start=q0, source="traj.csv")
    with pytest.raises(TrajectoryError) as got:
        inverse_trajectory_fast(mech, t, u, ud, udd, q_start=q0, source="traj.csv",
                                block=block)
    assert type(got.value).__name__ == type(expected.value).__name__ == kind
    assert got.value.index == expected.value.index == index
    assert str(got.value) == str(expected.value)


@pytest.mark.parametrize("name", ["stewart", "delta", "two_arms"])
def test_results_do_not_depend_on_threads_or_blocks(name: str, monkeypatch) -> None:
    """On numba's JIT build (the one that releases the GIL: the chain of the next block
    really runs while the efforts of this one are computed), and on the build made at
    install (which serves short runs)."""
    mech, t, u, ud, udd, q0, options = case(name)
    for jit in ("1", "0"):
        monkeypatch.setenv("LOOPDYN_JIT", jit)
        runs = [inverse_trajectory_fast(mech, t, u, ud, udd, q_start=q0, threads=threads,
                                        block=block, **options)
                for threads, block in ((1, None), (2, 5), (2, 16), (3, 1000))]
        for other in runs[1:]:
            for field in ("phi", "q", "v", "idle_force"):
                np.testing.assert_array_equal(getattr(other, field), getattr(runs[0], field))


@pytest.mark.parametrize("name", ["stewart", "delta"])
def test_the_closure_solve_alone_gives_the_same_configurations(name: str) -> None:
    """``efforts=False`` (what the Stewart engine's general legs use): the tree's q and v
    of the whole run, to the bit, blocks pipelined or not; no efforts."""
    mech, t, u, ud, udd, q0, options = case(name)
    whole = inverse_trajectory_fast(mech, t, u, ud, udd, q_start=q0, **options)
    for threads, block in ((1, None), (2, 7)):
        alone = inverse_trajectory_fast(mech, t, u, ud, udd, q_start=q0, efforts=False,
                                        threads=threads, block=block, **options)
        np.testing.assert_array_equal(alone.q, whole.q)
        np.testing.assert_array_equal(alone.v, whole.v)
        assert np.isnan(alone.phi).all()


def test_ahead_of_time_and_jit_builds_agree(monkeypatch) -> None:
    """One source (tree_kernels.py), two builds: the module compiled at install (short
    runs, the stream) and numba's JIT (long runs) give the same efforts to round-off on
    every case (1e-12 of the largest; 6e-15 measured), and the same states to the closure
    tolerance (the idle modes' positions, which no closure fixes, carry their rounding
    from sample to sample: 2e-11 on the Delta)."""
    from loopdyn.dynamics import aot, compiled
    from loopdyn.mechanism.fast import kernels

    monkeypatch.delenv("LOOPDYN_JIT", raising=False)
    if compiled.aot_module(aot.MECHANISM) is None:
        pytest.skip("no ahead-of-time build here (test_kernels says whether there should be)")
    for name in CASES:
        mech, t, u, ud, udd, q0, options = case(name)
        monkeypatch.delenv("LOOPDYN_JIT", raising=False)
        assert not compiled.is_jit(kernels(len(t)).chain)
        a = inverse_trajectory_fast(mech, t, u, ud, udd, q_start=q0, **options)
        monkeypatch.setenv("LOOPDYN_JIT", "1")
        assert compiled.is_jit(kernels(len(t)).chain)
        b = inverse_trajectory_fast(mech, t, u, ud, udd, q_start=q0, **options)
        assert rel(a.phi, b.phi) < 1e-12, (name, rel(a.phi, b.phi))
        assert np.abs(a.q - b.q).max() < 1e-9, name


def plate_on_a_planar_joint():
    """A crank pinned to a plate on a planar joint (Pinocchio's JointModelPlanar, q = x,
    y, cos, sin): a joint the fast path does not know."""
    model = pin.Model()
    crank = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "crank")
    model.appendBodyToJoint(crank, pin.Inertia.FromCylinder(0.5, 0.01, 0.3),
                            pin.SE3(np.eye(3), np.array([0.15, 0.0, 0.0])))
    plate = model.addJoint(0, pin.JointModelPlanar(), pin.SE3.Identity(), "plate")
    model.appendBodyToJoint(plate, pin.Inertia.FromBox(1.0, 0.2, 0.1, 0.02), pin.SE3.Identity())
    model.addFrame(pin.Frame("tip", crank, 0, pin.SE3(np.eye(3), np.array([0.3, 0.0, 0.0])),
                             pin.FrameType.OP_FRAME))
    model.addFrame(pin.Frame("pin", plate, 0, pin.SE3(np.eye(3), np.array([0.1, 0.0, 0.0])),
                             pin.FrameType.OP_FRAME))
    q_guess = pin.neutral(model)
    q_guess[1] = 0.2  # the plate's pin at (0.3, 0): the tip's
    return build(MechanismSpec("plate", model, [Closure("point", "tip", "pin")], ["crank"],
                               q_guess=q_guess, source="plate"))


def test_an_unknown_joint_falls_back_to_the_reference() -> None:
    """The reference's results unchanged."""
    mech = plate_on_a_planar_joint()
    assert not can_run_fast(mech)
    q0, _ = kin.assemble(mech)
    t, u, ud, udd = _smooth(0.0, 0.3, 12)
    ref = inverse_trajectory(mech, t, u, ud, udd, q_start=q0)
    res = inverse_trajectory_fast(mech, t, u, ud, udd, q_start=q0)
    np.testing.assert_array_equal(res.phi, ref.phi)
    np.testing.assert_array_equal(res.q, ref.q)


def test_the_kernels_and_the_packer_agree_on_the_buffers_layout() -> None:
    """The entry points unpack their arrays by the rows of P: the kernels' list of them
    (tree_kernels.SLOTS) is the packer's (packing.SLOTS), name for name; a pack's views
    are its buffer's memory, at the places P says."""
    from loopdyn.dynamics.packing import Pack
    from loopdyn.mechanism import packing, tree_kernels

    assert tree_kernels.SLOTS == packing.SLOTS
    assert len(set(packing.SLOTS)) == len(packing.SLOTS)
    a = np.arange(6.0).reshape(2, 3)
    pack = Pack(("x", "y", "z"), float, {"x": (4,), "y": a, "z": (2, 0)})
    pack["x"][:] = 7.0
    np.testing.assert_array_equal(pack.buffer, [7, 7, 7, 7, 0, 1, 2, 3, 4, 5])
    np.testing.assert_array_equal(pack.places, [[0, 4, 1, 1, 1], [4, 2, 3, 1, 1],
                                                [10, 2, 0, 1, 1]])
    assert np.shares_memory(pack["y"], pack.buffer) and pack["y"].flags.c_contiguous


def test_the_kernels_constants_are_the_packages() -> None:
    """The kernels' module is built alone (no package imports): its copies of the
    package's thresholds are the package's, so that both engines decide alike."""
    from loopdyn.defaults import BRANCH_JUMP
    from loopdyn.mechanism import dynamics, kinematics, tree_base

    assert tree_base.MAX_JUMP == dynamics.MAX_JUMP == BRANCH_JUMP
    assert tree_base.RANK_TOL == kinematics.RANK_TOL
