"""Two classic parallel mechanisms written as MJCF here, against MuJoCo and closed forms.

1. A 6-RSS Stewart platform: a motor hinge at the base drives a crank; a rod (a capsule,
   axisymmetric) hangs from the crank's tip on a ball joint and its other end is held
   at a platform point by a site ``<connect>`` (the platform-side ball); the platform
   is on a free joint; the task is a platform site, mask ``xyzrpy``. Each rod's spin
   about its own axis is an idle mode: mobility 6 + 6.
2. A Delta robot (Clavel's): three motor hinges drive upper arms; each forearm is a
   proper parallelogram of two equal, parallel rods, each with a ball at the elbow (in
   the tree) and a site connect at the travelling plate (the second ball), so four
   balls per forearm. The parallelograms hold the plate's orientation, so the task
   ``xyz`` (the plate site's position) determines the motion: mobility 3 + 6 rod spins.

The efforts are checked against MuJoCo's own rigid equations from the same file,
M q̈ + c − f_passive = momentᵀ u + J_eqᵀ λ (``mj_fullM``, ``qfrc_bias``,
``qfrc_passive``, the actuator moments, the connects' Jacobians from ``mj_jac``),
solved by least squares at the state loopdyn computed (v and v̇, the spins' included);
the helpers are the few lines of ``tests/test_mjcf.py`` they need.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from mujoco_checks import compile_mjcf as _compile
from mujoco_checks import mj_state as _mj_state
from mujoco_checks import mujoco_efforts

from loopdyn.mechanism import kinematics as kin
from loopdyn.mechanism.dynamics import inverse_sample, inverse_trajectory
from loopdyn.mechanism.mjcf import load_mjcf
from loopdyn.mechanism.mobility import check_mobility
from loopdyn.mechanism.model import Task, build

G = 9.81  # [m/s²] MuJoCo's default gravity, along -z


def _f(x) -> str:
    """Numbers for the XML, written exactly (repr), so that the drawn file is closed."""
    return " ".join(repr(float(v)) for v in np.atleast_1d(x))


def _unit(x: np.ndarray) -> np.ndarray:
    return x / np.linalg.norm(x)


# --- MuJoCo's side (copied from tests/test_mjcf.py, site connects only) -----------------
def _rod_spins(mech, data, q: np.ndarray, v: np.ndarray, rods: list[str]) -> np.ndarray:
    """Each rod's angular velocity about its own axis (its body z), world: its spin."""
    pin.forwardKinematics(mech.model, data, q, v)
    pin.updateFramePlacements(mech.model, data)
    out = []
    for name in rods:
        f = mech.model.getFrameId(name)
        w = pin.getFrameVelocity(mech.model, data, f, kin.LWA).angular
        out.append(data.oMf[f].rotation[:, 2] @ w)
    return np.array(out)


# --- 1. a 6-RSS Stewart platform ----------------------------------------------------------
RB, RP, HP, CRANK = 0.5, 0.3, 0.7, 0.12  # base and platform radii, height, crank [m]


def rss_xml() -> str:
    """The rods run from the base points (radius RB, 120k ± 15°) to the platform points
    (radius RP, 120k ± 45°, HP higher). Each crank turns about a horizontal axis normal
    to its rod and is normal to the rod too (the crank tip moves along the rod: the best
    transmission). Cranks and rods are capsules; every body but the rods is world
    aligned, each rod's z along it."""
    legs, sites = [], []
    P = np.array([0.0, 0.0, 0.1 + HP])
    for i in range(6):
        k, sgn = i // 2, 1 if i % 2 == 0 else -1
        bang, pang = np.radians(120 * k + sgn * 15), np.radians(120 * k + sgn * 45)
        c = np.array([RB * np.cos(bang), RB * np.sin(bang), 0.1])  # the crank's tip
        p = np.array([RP * np.cos(pang), RP * np.sin(pang), 0.0])  # in the platform
        rod = P + p - c
        L, a = float(np.linalg.norm(rod)), _unit(rod)
        h = _unit(np.cross([0.0, 0.0, 1.0], a))  # the hinge axis, ⊥ the rod
        kdir = _unit(np.cross(h, a))  # the crank, ⊥ the hinge and the rod
        legs.append(f"""
    <body name="crank{i}" pos="{_f(c - CRANK * kdir)}">
      <joint name="hinge{i}" type="hinge" axis="{_f(h)}" damping="0.2" armature="0.01"/>
      <geom type="capsule" fromto="0 0 0 {_f(CRANK * kdir)}" size="0.015" mass="0.3"/>
      <body name="rod{i}" pos="{_f(CRANK * kdir)}" zaxis="{_f(a)}">
        <joint name="ball{i}" type="ball"/>
        <geom type="capsule" fromto="0 0 0 0 0 {_f(L)}" size="0.012" mass="0.5"/>
        <site name="end{i}" pos="0 0 {_f(L)}"/>
      </body>
    </body>""")
        sites.append(f'<site name="p{i}" pos="{_f(p)}"/>')
    connects = "".join(f'<connect site1="end{i}" site2="p{i}"/>' for i in range(6))
    motors = "".join(f'<motor name="m{i}" joint="hinge{i}" gear="{2 + 0.5 * i}" '
                     f'armature="0.002" damping="0.01"/>' for i in range(6))
    return f"""<mujoco model="rss">
  <worldbody>{''.join(legs)}
    <body name="platform" pos="{_f(P)}">
      <freejoint name="platform"/>
      <geom type="cylinder" size="{RP + 0.03} 0.02" mass="4"/>
      <geom type="box" size="0.05 0.02 0.02" pos="0.1 0 0.05" mass="0.5"/>
      {''.join(sites)}
      <site name="tcp" pos="0.01 -0.02 0.05" euler="0 0 10"/>
    </body>
  </worldbody>
  <equality>{connects}</equality>
  <actuator>{motors}</actuator>
</mujoco>"""


def _assembled(folder: Path, text: str, mask: str):
    """(mechanism, scratch, assembled home, correction, MuJoCo's model) of an MJCF text
    whose task is the site ``tcp`` with ``mask``."""
    path = folder / "model.xml"
    path.write_text(text)
    spec = load_mjcf(path)
    spec.task = Task("tcp", mask)
    mech = build(spec)
    s = kin.Scratch.of(mech)
    q_home, corr = kin.assemble(mech, s)
    return mech, s, q_home, corr, _compile(path)


@pytest.fixture(scope="module")
def rss(tmp_path_factory):
    return _assembled(tmp_path_factory.mktemp("rss"), rss_xml(), "xyzrpy")


RODS6 = [f"rod{i}" for i in range(6)]


def test_rss_mobility_is_six_plus_six_rod_spins(rss) -> None:
    mech, s, q_home, corr, m = rss
    assert np.abs(corr).max() < 1e-12  # drawn closed
    assert mech.nv == 30 and mech.n_rows == 18
    spin = np.zeros((m.nv, 6))  # each rod's spin: its ball's rate about the rod (local z)
    for i in range(6):
        spin[m.jnt_dofadr[m.joint(f"ball{i}").id] + 2, i] = 1.0
    u0 = kin.coordinates(mech, s, q_home)
    q = q_home
    for du in ([0, 0, 0, 0, 0, 0], [0.02, -0.01, 0.03, 0.05, -0.04, 0.1]):
        q, _ = kin.assemble(mech, s, q, u0 + du)
        shp = check_mobility(mech, s, q)
        assert shp.rank_K == 18 and shp.N.shape[1] == 12  # mobility 6 + 6
        assert shp.rank_UN == 6 and shp.idle.shape[1] == 6
        np.testing.assert_allclose(spin @ (spin.T @ shp.idle), shp.idle, atol=1e-12)


def test_rss_efforts_agree_with_mujocos_rigid_equations(rss) -> None:
    mech, s, q_home, _, m = rss
    rng = np.random.default_rng(17)
    u0 = kin.coordinates(mech, s, q_home)
    q, worst, worst_resid = q_home, 0.0, 0.0
    cases = [(np.zeros(6), False), ([0.03, -0.02, 0.04, 0.06, -0.05, 0.2], False),
             ([-0.04, 0.03, -0.05, -0.08, 0.04, -0.25], True), ([0.01, 0.04, 0.02, 0, 0.1, 0], True)]
    for du, spinning in cases:
        q, _ = kin.assemble(mech, s, q, u0 + du)
        twist = np.concatenate([rng.normal(size=3) * 0.2, rng.normal(size=3) * 0.5])
        accel = np.concatenate([rng.normal(size=3) * 2.0, rng.normal(size=3) * 5.0])
        idle = rng.normal(size=mech.nv) * 3.0 if spinning else None  # spins turning
        res = inverse_sample(mech, s, q, twist, accel, idle_rates=idle)
        assert np.abs(res.idle_force).max() < 1e-10 * np.abs(res.tau).max()  # passive
        u, _, resid, closed = mujoco_efforts(m, *_mj_state(m, q, res.v, res.vdot))
        assert closed < 1e-12 and resid < 1e-12
        worst_resid = max(worst_resid, resid)
        worst = max(worst, np.abs(u - res.phi).max() / np.abs(res.phi).max())
    assert worst < 1e-9, (worst, worst_resid)


def _heave_yaw(u0: np.ndarray, t: np.ndarray, period: float = 1.0):
    """A heave of 4 cm and a yaw of 0.25 rad, from rest: u0 + amp (1 - cos ωt)/2 with
    its exact rates. Roll and pitch stay zero, so the yaw rate is the angular velocity's
    z (what a task's orientation rate is)."""
    amp = np.array([0.0, 0.0, 0.04, 0.0, 0.0, 0.25])
    w = 2 * np.pi / period
    s, sd, sdd = (1 - np.cos(w * t)) / 2, w * np.sin(w * t) / 2, w * w * np.cos(w * t) / 2
    return u0 + np.outer(s, amp), np.outer(sd, amp), np.outer(sdd, amp)


def test_rss_heave_and_yaw_trajectory_keeps_its_branch(rss) -> None:
    mech, s, q_home, _, _ = rss
    assert abs(kin.coordinates(mech, s, q_home)[3]) < 1e-12  # the tcp has roll 0, pitch 0
    t = np.linspace(0.0, 1.0, 20)
    u, ud, udd = _heave_yaw(kin.coordinates(mech, s, q_home), t)
    res = inverse_trajectory(mech, t, u, ud, udd, q_start=q_home)  # raises on a lost branch
    assert np.all(np.isfinite(res.phi)) and np.abs(res.phi).max() > 1.0
    for qi, ui in zip(res.q, u):
        np.testing.assert_allclose(kin.coordinates(mech, s, qi), ui, atol=1e-10)
    steps = [np.abs(pin.difference(mech.model, a, b)).max() for a, b in zip(res.q, res.q[1:])]
    assert max(steps) < 0.2
    assert np.abs(res.idle_force).max() < 1e-9 * np.abs(res.phi).max()


def _balance_and_spins(mech, s, q_home, n: int):
    """(the power balance's error relative to the actuators' work scale, Δ energy, the
    damping losses, the rods' largest absolute spin, their largest angular speed, the
    balls' largest rate about the rods over the cranks' largest rate)
    along the heave and yaw on [0, 0.8] s (not a whole period: it ends moving, higher)
    in n samples."""
    t = np.linspace(0.0, 0.8, n)
    u, ud, udd = _heave_yaw(kin.coordinates(mech, s, q_home), t)
    res = inverse_trajectory(mech, t, u, ud, udd, q_start=q_home)
    model, data = mech.model, s.data
    energy = np.array([pin.computeKineticEnergy(model, data, q, v)
                       + 0.5 * v @ (mech.armature * v)
                       + pin.computePotentialEnergy(model, data, q)
                       for q, v in zip(res.q, res.v)])
    power_in = np.sum(res.phi * mech.gear * res.v[:, mech.act_v], axis=1)  # Σ φ gear θ̇
    dissipated = np.sum(mech.damping * res.v**2, axis=1)
    work = np.trapezoid(power_in - dissipated, t)
    scale = np.trapezoid(np.abs(power_in), t)
    spins, swing = [], 0.0
    for q, v in zip(res.q, res.v):
        spins.append(_rod_spins(mech, data, q, v, RODS6))
        swing = max(swing, max(np.linalg.norm(pin.getFrameVelocity(
            model, data, model.getFrameId(r), kin.LWA).angular) for r in RODS6))
    balls = [model.idx_vs[model.getJointId(f"ball{i}")] + 2 for i in range(6)]  # about z
    relative = np.abs(res.v[:, balls]).max() / np.abs(res.v[:, mech.act_v]).max()
    return (abs(work - (energy[-1] - energy[0])) / scale, energy[-1] - energy[0],
            np.trapezoid(dissipated, t), np.abs(spins).max(), swing, relative)


def test_rss_power_balance_and_the_rods_do_not_spin(rss) -> None:
    """The actuators' work Σ ∫ φ_i gear_i θ̇_i dt = Δ(kinetic + armature + potential
    energy) + ∫ Σ c v² dt, by the trapezoid rule on 801 samples: agreement to 3e-6 of
    ∫ |power| dt (measured 1.1e-6), and it is the rule's error: a quarter of 401
    samples' (second order; idle rates carried by explicit Euler on the samples would
    show as a first-order error).

    The rods are capsules (axisymmetric) with undamped balls: nothing turns them about
    their axes, so from rest their absolute spin (angular velocity along the rod, world)
    stays zero, up to the tolerance of the idle modes' integration between the samples
    (measured 4e-12 rad/s at 801 samples, 1e-11 at 401, against rods swinging at 0.36
    rad/s; explicit Euler on the samples left 3.2e-4 and 6.5e-4, first order). The balls' own rates about the rods, loopdyn's idle rates, do not stay
    zero: they cancel the cranks' rotation about the rods' axes (a few % of the crank
    rates here)."""
    mech, s, q_home, _, _ = rss
    coarse = _balance_and_spins(mech, s, q_home, 401)
    fine = _balance_and_spins(mech, s, q_home, 801)
    err, d_energy, lost, spin, swing, relative = fine
    assert err < 3e-6, fine
    assert 3.5 < coarse[0] / err < 4.5, (coarse, fine)  # second order: the trapezoid rule
    assert d_energy > 0.5 and lost > 0.5  # energy went in, and the dampers mattered
    assert swing > 0.3
    assert spin < 1e-6 * swing and coarse[3] < 1e-6 * swing, (coarse, fine)
    assert relative > 0.01, fine  # the idle rates themselves are not at rest


# --- 2. a Delta robot (parallelogram forearms, four balls each) ----------------------------
R_BASE, ARM, ROD, R_PLATE, WIDTH = 0.2, 0.25, 0.55, 0.05, 0.08  # [m]
THETA0 = np.radians(30.0)  # the upper arms' angle below the horizontal at home
M_ARM, M_BAR, M_ROD, M_PLATE, GEAR = 0.4, 0.05, 0.1, 0.5, 3.0  # [kg], the motors' gear


def delta_geometry(k: int) -> dict[str, np.ndarray]:
    """Arm k (at 90° + 120k): its radial and tangential (hinge axis) directions, the
    hinge, the upper arm's vector, the rods' direction and the plate centre."""
    al = np.radians(90.0 + 120.0 * k)
    u, d = np.array([np.cos(al), np.sin(al), 0.0]), np.array([-np.sin(al), np.cos(al), 0.0])
    arm = ARM * (np.cos(THETA0) * u - np.sin(THETA0) * np.array([0.0, 0.0, 1.0]))
    H = ARM * np.sin(THETA0) + np.sqrt(ROD**2 - (R_BASE + ARM * np.cos(THETA0) - R_PLATE)**2)
    P = np.array([0.0, 0.0, -H])
    b = R_BASE * u
    rod = P + R_PLATE * u - (b + arm)
    return {"u": u, "d": d, "b": b, "arm": arm, "a": rod / np.linalg.norm(rod), "P": P}


def delta_xml() -> str:
    arms, sites = [], []
    for k in range(3):
        g = delta_geometry(k)
        rods = ""
        for side, sgn in (("l", 1.0), ("r", -1.0)):
            off = sgn * WIDTH / 2 * g["d"]
            rods += f"""
        <body name="rod{k}{side}" pos="{_f(g['arm'] + off)}" zaxis="{_f(g['a'])}">
          <joint name="ball{k}{side}" type="ball"/>
          <geom type="capsule" fromto="0 0 0 0 0 {_f(ROD)}" size="0.008" mass="{M_ROD}"/>
          <site name="end{k}{side}" pos="0 0 {_f(ROD)}"/>
        </body>"""
            sites.append(f'<site name="p{k}{side}" pos="{_f(R_PLATE * g["u"] + off)}"/>')
        bar = f"{_f(g['arm'] - WIDTH / 2 * g['d'])} {_f(g['arm'] + WIDTH / 2 * g['d'])}"
        arms.append(f"""
    <body name="arm{k}" pos="{_f(g['b'])}">
      <joint name="motor{k}" type="hinge" axis="{_f(g['d'])}" damping="0.1" armature="0.005"/>
      <geom type="capsule" fromto="0 0 0 {_f(g['arm'])}" size="0.015" mass="{M_ARM}"/>
      <geom type="capsule" fromto="{bar}" size="0.01" mass="{M_BAR}"/>{rods}
    </body>""")
    connects = "".join(f'<connect site1="end{k}{s}" site2="p{k}{s}"/>'
                       for k in range(3) for s in "lr")
    motors = "".join(f'<motor name="m{k}" joint="motor{k}" gear="{GEAR}"/>' for k in range(3))
    P = delta_geometry(0)["P"]
    return f"""<mujoco model="delta">
  <worldbody>{''.join(arms)}
    <body name="plate" pos="{_f(P)}">
      <freejoint name="plate"/>
      <geom type="cylinder" size="{R_PLATE + 0.01} 0.01" mass="{M_PLATE}"/>
      {''.join(sites)}
      <site name="tcp" pos="0 0 -0.03"/>
    </body>
  </worldbody>
  <equality>{connects}</equality>
  <actuator>{motors}</actuator>
</mujoco>"""


@pytest.fixture(scope="module")
def delta(tmp_path_factory):
    return _assembled(tmp_path_factory.mktemp("delta"), delta_xml(), "xyz")


def _plate_rotation_rows(mech) -> slice:
    j = mech.model.getJointId("plate")
    i = mech.model.idx_vs[j]
    return slice(i + 3, i + 6)


def test_delta_mobility_is_three_translations_plus_six_rod_spins(delta) -> None:
    mech, s, q_home, corr, m = delta
    assert np.abs(corr).max() < 1e-12 and mech.nv == 27 and mech.n_rows == 18
    spin = np.zeros((m.nv, 6))
    for n, name in enumerate(f"ball{k}{side}" for k in range(3) for side in "lr"):
        spin[m.jnt_dofadr[m.joint(name).id] + 2, n] = 1.0
    u0 = kin.coordinates(mech, s, q_home)
    q = q_home
    for du in ([0, 0, 0], [0.05, -0.03, 0.04], [-0.06, 0.02, -0.05]):
        q, _ = kin.assemble(mech, s, q, u0 + du)
        shp = check_mobility(mech, s, q)
        assert shp.rank_K == 18 and shp.N.shape[1] == 9 and shp.rank_UN == 3
        assert shp.idle.shape[1] == 6
        np.testing.assert_allclose(spin @ (spin.T @ shp.idle), shp.idle, atol=1e-12)
        # the parallelograms hold the plate's orientation: no admissible motion turns it
        assert np.abs(shp.N[_plate_rotation_rows(mech)]).max() < 1e-10
        pin.framesForwardKinematics(mech.model, s.data, q)
        R = s.data.oMf[mech.model.getFrameId("plate")].rotation
        assert np.abs(R - np.eye(3)).max() < 1e-10  # it translates


def test_delta_efforts_agree_with_mujocos_rigid_equations(delta) -> None:
    mech, s, q_home, _, m = delta
    rng = np.random.default_rng(23)
    u0 = kin.coordinates(mech, s, q_home)
    q, worst = q_home, 0.0
    for du, spinning in (([0, 0, 0], False), ([0.05, -0.03, 0.04], False),
                         ([-0.06, 0.02, -0.05], True)):
        q, _ = kin.assemble(mech, s, q, u0 + du)
        idle = rng.normal(size=mech.nv) * 3.0 if spinning else None
        res = inverse_sample(mech, s, q, rng.normal(size=3) * 0.5, rng.normal(size=3) * 5.0,
                             idle_rates=idle)
        assert np.abs(res.idle_force).max() < 1e-10 * np.abs(res.tau).max()
        u, _, resid, closed = mujoco_efforts(m, *_mj_state(m, q, res.v, res.vdot))
        assert closed < 1e-12 and resid < 1e-12
        worst = max(worst, np.abs(u - res.phi).max() / np.abs(res.phi).max())
    assert worst < 1e-9, worst


def test_delta_static_gravity_load_at_home_in_closed_form(delta) -> None:
    """At the symmetric home, at rest: the three motor torques are equal, and by virtual
    work 3 · gear · φ · δθ = δV for a vertical plate displacement δz, with, by hand,
    δθ = a_z δz / a·(d × ℓ) (the rod's length kept: a·(δz ẑ − δθ d × ℓ) = 0) and
    δV = g [m_plate δz + 3 (m_arm δθ (d×ℓ)_z / 2 + m_bar δθ (d×ℓ)_z
    + 2 m_rod (δθ (d×ℓ)_z + δz) / 2)] (the capsules' centres at their middles)."""
    mech, s, q_home, _, _ = delta
    res = inverse_sample(mech, s, q_home, np.zeros(3), np.zeros(3))
    assert np.ptp(res.phi) < 1e-12 * np.abs(res.phi).max()
    g = delta_geometry(0)
    lift = np.cross(g["d"], g["arm"])  # the elbow's velocity per unit hinge rate
    dtheta = g["a"][2] / (g["a"] @ lift)  # per unit δz
    dV = G * (M_PLATE + 3 * (M_ARM * dtheta * lift[2] / 2 + M_BAR * dtheta * lift[2]
                             + M_ROD * (dtheta * lift[2] + 1.0)))
    phi = dV / (3 * GEAR * dtheta)
    np.testing.assert_allclose(res.phi, phi, rtol=1e-12)
