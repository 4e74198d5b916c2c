"""The differential drive with a caster (seed Sect. 12.5.1, Eqs. 12.35-12.54, Exercises 12.2, 12.4).

The kinematics Θ(ψ) (the seed cites Sect. 10.5.1, not included) is derived in the
module; here every body's twist is checked against rigid-body motion and rolling
without slipping, Θ̇ against Eq. 12.53, Ṫ against finite differences. The seed's
closed forms (typed from the text) are compared with the generic core fed by the five
bodies; the misprints found are shown by the same comparison.
"""

from __future__ import annotations

import numpy as np
import pytest

from loopdyn import InfeasiblePathError
from loopdyn.dynamics import noc
from loopdyn.rolling import (
    DiffDriveRobot,
    PlatformPath,
    Torques,
    inverse_path,
    kinematic_path,
    load,
    simulate,
)
from loopdyn.rolling import diffdrive as dd

ROBOT = load("diff-drive")
K3 = np.array([0.0, 0.0, 1.0])


def _v3(v, z: float = 0.0) -> np.ndarray:
    return np.array([v[0], v[1], z])


def _params(rb: DiffDriveRobot) -> tuple[float, float, float, float]:
    """α, δ, ρ, λ of Eq. 12.42."""
    return (rb.a + rb.b) / rb.l, rb.d / rb.l, rb.r / rb.d, rb.a / rb.l


def _states(rng: np.random.Generator, n: int = 8):
    for _ in range(n):
        yield rng.uniform(-np.pi, np.pi), rng.uniform(-np.pi, np.pi), rng.normal(0.0, 4.0, 2)


def _assembled(rb: DiffDriveRobot, sigma: float, psi: float, rates: np.ndarray):
    spatial, planar = dd.bodies(rb, sigma, psi, rates)
    return noc.generalized_inertia(spatial, planar), noc.coriolis_matrix(spatial, planar)


def _theta_bar(rb: DiffDriveRobot, psi: float) -> tuple[np.ndarray, np.ndarray]:
    Th = dd.Theta(rb, psi)
    return Th, Th[1] + rb.r / rb.l * np.array([1.0, -1.0])  # θ̄₂₁, θ̄₂₂ (Eq. 12.45b)


# ------------------------------------------------------------------------ kinematics
def test_bodies_are_rigid_and_roll_without_slipping(rng: np.random.Generator) -> None:
    """The five twists from T_i θ̇_a, checked against the geometry of Fig. 12.6: point
    velocities of the platform carried to the wheel centers and the swivel, the bracket
    carrying the swivel and the caster hub, zero velocity at all three contact points,
    no sideways motion of the axle midpoint, wheel spins about their axles."""
    rb = ROBOT
    for sigma, psi, rates in _states(rng):
        (wheels, planar) = dd.bodies(rb, sigma, psi, rates)
        i, j = dd.platform_axes(sigma)
        e3, f3 = dd.caster_axes(sigma, psi)
        C = np.array([0.3, -0.2])                      # any position of the mass center
        O = C + rb.a * j
        P = O - (rb.a + rb.b) * j
        O3 = P + rb.d * f3
        C4 = 0.5 * (P + O3)
        tp = planar.T[1] @ rates                       # platform [ω; ċ]
        omega, cdot = tp[0], tp[1:]

        def v_platform(X, cdot=cdot, omega=omega, C=C):
            return cdot + omega * np.array([-(X - C)[1], (X - C)[0]])

        assert abs(v_platform(O) @ i) < 1e-13         # no sideways slip of the axle
        for w, Ow in ((0, O + 0.5 * rb.l * i), (1, O - 0.5 * rb.l * i)):
            t = wheels.T[w] @ rates
            np.testing.assert_allclose(t[3:], _v3(v_platform(Ow)), atol=1e-13)
            np.testing.assert_allclose(np.cross(t[:3] - omega * K3, _v3(i)), 0.0, atol=1e-13)
            np.testing.assert_allclose(t[3:] + np.cross(t[:3], -rb.r * K3), 0.0, atol=1e-13)
        tb = planar.T[0] @ rates                       # bracket [ω₄; ċ₄]
        w4, c4 = tb[0], tb[1:]

        def v_bracket(X, c4=c4, w4=w4, C4=C4):
            return c4 + w4 * np.array([-(X - C4)[1], (X - C4)[0]])

        np.testing.assert_allclose(v_bracket(P), v_platform(P), atol=1e-13)
        t3 = wheels.T[2] @ rates
        np.testing.assert_allclose(t3[3:], _v3(v_bracket(O3)), atol=1e-13)
        np.testing.assert_allclose(t3[3:] + np.cross(t3[:3], -rb.r * K3), 0.0, atol=1e-13)
        np.testing.assert_allclose(np.cross(t3[:3] - w4 * K3, _v3(e3)), 0.0, atol=1e-13)
        Th = dd.Theta(rb, psi)
        assert w4 - omega == pytest.approx(Th[1] @ rates, abs=1e-13)      # ψ̇
        assert (t3[:3] - w4 * K3) @ _v3(e3) == pytest.approx(Th[0] @ rates, abs=1e-13)  # θ̇₃


def test_the_twist_map_gives_the_seeds_closed_forms(rng: np.random.Generator) -> None:
    """Through the core's TwistMap protocol (DiffDriveTwistMap.bodies, noc.reduce) the
    differential drive's I(ψ) and C θ̇ are the seed's closed forms of Sect. 12.5.1 (with
    the corrections of docs/SEED-ERRATA.md), at random states."""
    tm = dd.DiffDriveTwistMap(ROBOT)
    assert isinstance(tm, noc.TwistMap)
    for _ in range(4):
        sigma, psi, rates = rng.uniform(-np.pi, np.pi), rng.uniform(-2.5, 2.5), rng.normal(size=2)
        reduced = noc.reduce(tm.bodies((sigma, psi, rates)), dd.dissipation(ROBOT, psi))
        scale = np.abs(reduced.I).max()
        np.testing.assert_allclose(reduced.I, dd.closed_form_inertia(ROBOT, psi), rtol=0,
                                   atol=1e-12 * scale)
        np.testing.assert_allclose(reduced.C @ rates,
                                   dd.closed_form_coriolis_forces(ROBOT, psi, rates),
                                   rtol=0, atol=1e-11 * scale * (1 + np.abs(rates).max()) ** 2)


def test_theta_rate_is_eq_12_53(rng: np.random.Generator) -> None:
    """dΘ/dt by central differences of the derived Θ(ψ) along ψ̇, against Eq. 12.53."""
    al, _, rho, _ = _params(ROBOT)
    h = 1e-6
    for _, psi, rates in _states(rng):
        psi_dot = dd.Theta(ROBOT, psi)[1] @ rates
        s, c = np.sin(psi), np.cos(psi)
        printed = psi_dot * np.array([[-al * s + c / 2, al * s + c / 2],
                                      [rho * (-al * c - s / 2), rho * (al * c - s / 2)]])
        fd = (dd.Theta(ROBOT, psi + h * psi_dot) - dd.Theta(ROBOT, psi - h * psi_dot)) / (2 * h)
        np.testing.assert_allclose(fd, printed, atol=1e-8 * max(1.0, abs(psi_dot)))
        np.testing.assert_allclose(dd.Theta_prime(ROBOT, psi) * psi_dot, printed, atol=1e-13)


def test_twist_rates_by_finite_differences(rng: np.random.Generator) -> None:
    h = 1e-6
    for sigma, psi, rates in _states(rng, 4):
        omega = ROBOT.r / ROBOT.l * (rates[0] - rates[1])
        psi_dot = dd.Theta(ROBOT, psi)[1] @ rates
        now = dd.bodies(ROBOT, sigma, psi, rates)
        ahead = dd.bodies(ROBOT, sigma + h * omega, psi + h * psi_dot, rates)
        back = dd.bodies(ROBOT, sigma - h * omega, psi - h * psi_dot, rates)
        for b in range(2):
            np.testing.assert_allclose(now[b].T_dot, (ahead[b].T - back[b].T) / (2 * h),
                                       atol=1e-7)


# ---------------------------------------------------------------- inertia (12.52)
def _seed_inertia(rb: DiffDriveRobot, psi: float) -> dict[str, np.ndarray]:
    """I_w, I_c, I_b, I_p as printed in Sect. 12.5.1."""
    _, de, rho, lam = _params(rb)
    Th, bar = _theta_bar(rb, psi)
    t11, t12 = Th[0]
    b1, b2 = bar
    rd2 = (rho * de) ** 2
    r = rb.r
    dg = rb.I + 2 * rd2 * rb.H + rb.m_w * r ** 2
    Iw = np.array([[dg, -2 * rd2 * rb.H], [-2 * rd2 * rb.H, dg]])
    Ic = rb.m_c * r ** 2 / 4 * np.array([[6 * t11 ** 2 + b1 ** 2, 6 * t11 * t12 + b1 * b2],
                                          [6 * t11 * t12 + b1 * b2, 6 * t12 ** 2 + b2 ** 2]])
    Ib = rb.I_b * np.array([[b1 ** 2, b1 * b2], [b1 * b2, b2 ** 2]]) + rb.m_b * rb.d ** 2 / 4 * (
        np.array([[b1 ** 2 + 4 * rho ** 2 * t11 ** 2, b1 * b2 + 4 * rho ** 2 * t11 * t12],
                  [b1 * b2 + 4 * rho ** 2 * t11 * t12, b2 ** 2 + 4 * rho ** 2 * t12 ** 2]]))
    Ip = rb.I_p * rd2 * np.array([[1, -1], [-1, 1.0]]) + rb.m_p * r ** 2 * np.array(
        [[0.25 + lam ** 2, 0.25 - lam ** 2], [0.25 - lam ** 2, 0.25 + lam ** 2]])
    return dict(w=Iw, c=Ic, b=Ib, p=Ip)


def test_inertia_closed_form_against_the_assembly(rng: np.random.Generator) -> None:
    for sigma, psi, rates in _states(rng):
        I, _ = _assembled(ROBOT, sigma, psi, rates)
        seed = sum(_seed_inertia(ROBOT, psi).values())
        assert np.abs(I - seed).max() < 1e-14 * np.abs(seed).max()
        np.testing.assert_allclose(dd.closed_form_inertia(ROBOT, psi), I, rtol=1e-13)
        assert np.all(np.linalg.eigvalsh(I) > 0)


def test_inertia_body_by_body(rng: np.random.Generator) -> None:
    """Each contribution (I_w: bodies 1-2, I_c: 3, I_b: 4, I_p: 5) by itself."""
    sigma, psi, rates = 0.3, 1.9, rng.normal(size=2)
    wheels, planar = dd.bodies(ROBOT, sigma, psi, rates)
    seed = _seed_inertia(ROBOT, psi)
    def part(g, idx):
        return sum(g.T[k].T @ g.M[k] @ g.T[k] for k in idx)

    np.testing.assert_allclose(part(wheels, [0, 1]), seed["w"], rtol=1e-13)
    np.testing.assert_allclose(part(wheels, [2]), seed["c"], rtol=1e-13, atol=1e-18)
    np.testing.assert_allclose(part(planar, [0]), seed["b"], rtol=1e-13, atol=1e-18)
    np.testing.assert_allclose(part(planar, [1]), seed["p"], rtol=1e-13)


# ---------------------------------------------------------------- Coriolis
def _seed_coriolis_forces(rb: DiffDriveRobot, psi: float, rates: np.ndarray, *,
                          printed: bool) -> np.ndarray:
    """The seed's summary of C θ̇_a. ``printed=True``: exactly as printed (θ̇₁₂θ̇₁ in the
    caster's first line, unbarred θ₂₁, θ₂₂ in the I_b term, no platform term)."""
    al, de, rho, lam = _params(rb)
    Th, bar = _theta_bar(rb, psi)
    t11, t12 = Th[0]
    psi_dot = Th[1] @ rates
    s, c = np.sin(psi), np.cos(psi)
    d11, d12 = psi_dot * (-al * s + c / 2), psi_dot * (al * s + c / 2)          # (12.53)
    d21, d22 = psi_dot * rho * (-al * c - s / 2), psi_dot * rho * (al * c - s / 2)
    w4 = bar @ rates
    c11, c12 = d21 / 2 + rho * t11 * w4, bar[0] * w4 / 2 - rho * d11
    c21, c22 = d22 / 2 + rho * t12 * w4, bar[1] * w4 / 2 - rho * d12
    th1, th2 = rates
    first = (d12 if printed else d21) * th1 + d22 * th2
    out = rb.m_c * rb.r ** 2 / 4 * np.array([6 * t11 * (d11 * th1 + d12 * th2) + bar[0] * first,
                                             6 * t12 * (d11 * th1 + d12 * th2) + bar[1] * (
                                                 d21 * th1 + d22 * th2)])
    out += rb.I_b * (d21 * th1 + d22 * th2) * (Th[1] if printed else bar)
    out += rb.m_b * rb.d ** 2 / 2 * (c11 * th1 + c21 * th2) * bar
    out -= rb.m_b * rb.d ** 2 * rho * (c12 * th1 + c22 * th2) * Th[0]
    if not printed:  # the platform's T₅ᵀM₅Ṫ₅ θ̇_a, which the seed drops
        omega = rho * de * (th1 - th2)
        out += rb.m_p * lam * rb.r ** 2 * omega * np.array([-th2, th1])
    return out


def test_coriolis_forces_against_the_assembly(rng: np.random.Generator) -> None:
    """C θ̇_a: the seed's summary, with its misprints corrected and the platform term
    added, equals the assembly; as printed it does not."""
    worst_printed = 0.0
    for sigma, psi, rates in _states(rng):
        _, C = _assembled(ROBOT, sigma, psi, rates)
        forces = C @ rates
        corrected = _seed_coriolis_forces(ROBOT, psi, rates, printed=False)
        assert np.abs(forces - corrected).max() < 1e-13 * max(1e-3, np.abs(forces).max())
        np.testing.assert_allclose(dd.closed_form_coriolis_forces(ROBOT, psi, rates), forces,
                                   rtol=1e-12, atol=1e-16)
        as_printed = _seed_coriolis_forces(ROBOT, psi, rates, printed=True)
        worst_printed = max(worst_printed, np.abs(forces - as_printed).max()
                            / np.abs(forces).max())
    assert worst_printed > 0.1


def test_coriolis_terms_body_by_body(rng: np.random.Generator) -> None:
    """T_iᵀW_iM_iT_i = O for every body (the caster's by Eq. 12.54); the driven wheels
    give no TᵀMṪ either; the caster's T₃ᵀM₃Ṫ₃ and the bracket's T₄ᵀM₄Ṫ₄ are as printed
    (the latter with θ₄ = θ̄); the platform's T₅ᵀM₅Ṫ₅ = m_p λ r² ω [[0, −1], [1, 0]],
    not zero as the seed states (its inertia contribution is constant, its Ṫ₅ is not)."""
    rb = ROBOT
    _, de, rho, lam = _params(rb)
    sigma, psi, rates = -0.4, 2.2, rng.normal(0, 3, 2)
    wheels, planar = dd.bodies(rb, sigma, psi, rates)
    for k in range(3):
        T, M, W = wheels.T[k], wheels.M[k], wheels.W[k]
        np.testing.assert_allclose(T.T @ W @ M @ T, 0.0, atol=1e-17)
    for k in (0, 1):
        np.testing.assert_allclose(wheels.T[k].T @ wheels.M[k] @ wheels.T_dot[k], 0.0, atol=1e-17)
    Th, bar = _theta_bar(rb, psi)
    dTh = dd.Theta_prime(rb, psi) * (Th[1] @ rates)
    t1 = Th[0]
    printed3 = rb.m_c * rb.r ** 2 / 4 * (6 * np.outer(t1, dTh[0]) + np.outer(bar, dTh[1]))
    np.testing.assert_allclose(wheels.T[2].T @ wheels.M[2] @ wheels.T_dot[2], printed3,
                               rtol=1e-12, atol=1e-18)
    w4 = bar @ rates
    c11, c12 = dTh[1, 0] / 2 + rho * t1[0] * w4, bar[0] * w4 / 2 - rho * dTh[0, 0]
    c21, c22 = dTh[1, 1] / 2 + rho * t1[1] * w4, bar[1] * w4 / 2 - rho * dTh[0, 1]
    printed4 = rb.I_b * np.outer(bar, dTh[1]) + rb.m_b * rb.d ** 2 / 2 * np.array(
        [[bar[0] * c11 - 2 * rho * t1[0] * c12, bar[0] * c21 - 2 * rho * t1[0] * c22],
         [bar[1] * c11 - 2 * rho * t1[1] * c12, bar[1] * c21 - 2 * rho * t1[1] * c22]])
    np.testing.assert_allclose(planar.T[0].T @ planar.M[0] @ planar.T_dot[0], printed4,
                               rtol=1e-12, atol=1e-18)
    omega = rho * de * (rates[0] - rates[1])
    np.testing.assert_allclose(planar.T[1].T @ planar.M[1] @ planar.T_dot[1],
                               rb.m_p * lam * rb.r ** 2 * omega * np.array([[0, -1], [1, 0.0]]),
                               atol=1e-16)


def test_exercise_12_2_skew_symmetry(rng: np.random.Generator) -> None:
    """İ − 2C is skew-symmetric, İ by central differences of the assembled I along the
    motion (σ̇ = ω, ψ̇ = [Θ]₂ θ̇_a)."""
    h = 1e-6
    for sigma, psi, rates in _states(rng):
        omega = ROBOT.r / ROBOT.l * (rates[0] - rates[1])
        psi_dot = dd.Theta(ROBOT, psi)[1] @ rates
        I_plus, _ = _assembled(ROBOT, sigma + h * omega, psi + h * psi_dot, rates)
        I_minus, _ = _assembled(ROBOT, sigma - h * omega, psi - h * psi_dot, rates)
        _, C = _assembled(ROBOT, sigma, psi, rates)
        I_dot = (I_plus - I_minus) / (2 * h)
        S = I_dot - 2 * C
        assert np.abs(S + S.T).max() < 1e-8 * max(1e-3, np.abs(C).max())
        # the exercise's own C = ½[İ + TᵀMṪ − ṪᵀMT + Tᵀ(WM + MW)T] is this C
        spatial, planar = dd.bodies(ROBOT, sigma, psi, rates)
        C_ex = noc.exercise_coriolis_matrix(I_dot, spatial, planar)
        S_ex = I_dot - 2 * C_ex
        assert np.abs(S_ex + S_ex.T).max() < 1e-15
        np.testing.assert_allclose(C_ex, C, atol=1e-8 * max(1e-3, np.abs(C).max()))


def test_dissipation_is_c12_plus_theta_t_c34_theta(rng: np.random.Generator) -> None:
    """½ θ̇_aᵀ D(ψ) θ̇_a equals Δ = ½(c₁θ̇₁² + c₂θ̇₂² + c₃θ̇₃² + c₄ψ̇²), with θ̇₃ and ψ̇
    read off the caster's and bracket's twists."""
    rb = ROBOT
    for sigma, psi, rates in _states(rng):
        wheels, planar = dd.bodies(rb, sigma, psi, rates)
        e3, _ = dd.caster_axes(sigma, psi)
        w4 = planar.T[0, 0] @ rates
        omega = planar.T[1, 0] @ rates
        th3 = (wheels.T[2, :3] @ rates - w4 * K3) @ _v3(e3)
        psi_dot = w4 - omega
        Delta = 0.5 * (rb.c1 * rates[0] ** 2 + rb.c2 * rates[1] ** 2 + rb.c3 * th3 ** 2
                       + rb.c4 * psi_dot ** 2)
        assert 0.5 * rates @ dd.dissipation(rb, psi) @ rates == pytest.approx(Delta, rel=1e-13)


def _with(rb: DiffDriveRobot, **kw) -> DiffDriveRobot:
    from dataclasses import replace

    return replace(rb, **kw)


def test_exercise_12_4_isotropy_conditions() -> None:
    """I_w = Σ₁² T_iᵀM_iT_i is isotropic iff H (r/l)² = 0; I_p = T₅ᵀM₅T₅ iff
    a² = l²/4 − I_p/m_p; their sum iff a² = l²/4 − (I_p + 2H)/m_p (the off-diagonal
    entries vanish; the diagonal ones are equal by symmetry). Shown on the assembly."""
    rb = ROBOT

    def parts(robot: DiffDriveRobot) -> tuple[np.ndarray, np.ndarray]:
        wheels, planar = dd.bodies(robot, 0.2, 1.0, np.ones(2))
        Iw = sum(wheels.T[k].T @ wheels.M[k] @ wheels.T[k] for k in (0, 1))
        Ip = planar.T[1].T @ planar.M[1] @ planar.T[1]
        return Iw, Ip

    def isotropic(A: np.ndarray) -> bool:
        return abs(A[0, 1]) < 1e-14 * A[0, 0] and abs(A[0, 0] - A[1, 1]) < 1e-14 * A[0, 0]

    Iw, Ip = parts(rb)
    assert not isotropic(Iw) and not isotropic(Ip)
    # the shipped platform's radius of gyration exceeds l/2: I_p cannot be isotropic
    assert rb.I_p / rb.m_p > rb.l ** 2 / 4
    Iw0, _ = parts(_with(rb, H=1e-300, I=1e-300))   # H → 0 (with I ≤ 2H kept)
    assert isotropic(Iw0)
    rb = _with(rb, I_p=0.1)                          # [kg m²] a lighter platform
    a_p = np.sqrt(rb.l ** 2 / 4 - rb.I_p / rb.m_p)
    _, Ip_iso = parts(_with(rb, a=a_p, b=rb.a + rb.b - a_p))
    assert isotropic(Ip_iso)
    a_wp = np.sqrt(rb.l ** 2 / 4 - (rb.I_p + 2 * rb.H) / rb.m_p)
    Iw1, Ip1 = parts(_with(rb, a=a_wp, b=rb.a + rb.b - a_wp))
    assert isotropic(Iw1 + Ip1) and not isotropic(Iw1) and not isotropic(Ip1)


# ------------------------------------------------------------------ whole motions
def _rates_fn(t: float) -> np.ndarray:
    """Wheel rates from rest, smooth: a left turn tightening into a right one."""
    s = 0.5 * (1 - np.cos(np.pi * t / 4))
    return np.array([6.0 * s, 6.0 * s * (1.0 - 0.4 * np.sin(np.pi * t / 2))])


def _accelerations_fn(t: float) -> np.ndarray:
    s, ds = 0.5 * (1 - np.cos(np.pi * t / 4)), np.pi / 8 * np.sin(np.pi * t / 4)
    g, dg = 1.0 - 0.4 * np.sin(np.pi * t / 2), -0.2 * np.pi * np.cos(np.pi * t / 2)
    return np.array([6.0 * ds, 6.0 * (ds * g + s * dg)])


def test_power_balance(rng: np.random.Generator) -> None:
    coeffs = rng.normal(0, 0.1, (2, 3))

    def tau(t: float) -> np.ndarray:
        return coeffs @ np.array([1.0, np.sin(2 * t), np.cos(3 * t)])

    sim = simulate(ROBOT, tau, t_span=(0.0, 2.0), start=(0.0, 0.0, 0.5),
                   start_rates=np.array([4.0, 2.0]), caster_angle=1.0)
    balance = sim.kinetic - sim.kinetic[0] - sim.work + sim.dissipated
    assert np.abs(balance).max() < 1e-10 * max(1.0, np.abs(sim.work).max())
    assert sim.dissipated[-1] > 0


def test_inverse_then_simulate_gives_the_path_back() -> None:
    """A feasible path rolled out by known wheel rates (with its derivative group):
    inverse returns those rates and the caster's history, simulate returns the path."""
    t = np.linspace(0.0, 4.0, 801)
    kp = kinematic_path(ROBOT, t, _rates_fn, accelerations=_accelerations_fn,
                        start=(1.0, 2.0, 0.3), caster_angle=1.4)
    inv = inverse_path(ROBOT, kp.path, caster_angle=1.4)
    np.testing.assert_allclose(inv.rates, np.array([_rates_fn(s) for s in t]), atol=1e-12)
    assert np.abs(inv.psi - kp.psi).max() < 1e-8
    sim = simulate(ROBOT, Torques(t, inv.tau), start=(1.0, 2.0, 0.3), caster_angle=1.4)
    for got, want in ((sim.path.x, kp.path.x), (sim.path.y, kp.path.y),
                      (sim.path.sigma, kp.path.sigma), (sim.psi, kp.psi)):
        assert np.abs(got - want).max() < 1e-7
    assert np.abs(sim.rates - inv.rates).max() < 1e-6


def test_derivative_fit_path_is_followed() -> None:
    """The same path without its group: the spline fit (100 Hz) is close enough for the
    sideways check and gives the wheel rates to ~1e-5 rad/s."""
    t = np.linspace(0.0, 4.0, 401)
    kp = kinematic_path(ROBOT, t, _rates_fn)
    inv = inverse_path(ROBOT, PlatformPath(t, kp.path.x, kp.path.y, kp.path.sigma))
    assert np.abs(inv.rates - np.array([_rates_fn(s) for s in t])).max() < 1e-4


def test_a_sideways_path_is_refused_naming_the_sample() -> None:
    t = np.linspace(0.0, 1.0, 11)
    x = np.where(t < 0.45, 0.0, (t - 0.45) ** 2)  # at rest, then moving along x
    vx = np.where(t < 0.45, 0.0, 2 * (t - 0.45))
    path = PlatformPath(t, x, np.zeros_like(t), np.full_like(t, np.pi / 2), source="side.csv",
                        omega=np.zeros_like(t), v=np.column_stack([vx, 0 * t]),
                        domega=np.zeros_like(t), a=np.zeros((len(t), 2)))
    # σ = π/2: heading along +y, so motion along x is sideways
    with pytest.raises(InfeasiblePathError, match=r"side.csv: sample 6 \(t=0.5 s\): sideways") as info:
        inverse_path(ROBOT, path)
    assert info.value.index == 5 and info.value.t == pytest.approx(0.5)


def test_nonholonomy_a_wheel_loop_moves_the_robot() -> None:
    """Wheel 1 by +Δ, wheel 2 by +Δ, wheel 1 by −Δ, wheel 2 by −Δ: every wheel angle and
    σ come back, C does not. Each step pivots the platform about the standing wheel's
    contact point by ±rΔ/l (Eq. 12.41): the closed form below."""
    rb, D = ROBOT, 4.0
    steps = [(0, D), (1, D), (0, -D), (1, -D)]

    def bump(t: float) -> float:
        return 1.0 - np.cos(2 * np.pi * t) if 0.0 <= t <= 1.0 else 0.0

    def rates(t: float) -> np.ndarray:
        out = np.zeros(2)
        for n, (wheel, amount) in enumerate(steps):
            out[wheel] += amount * bump(t - n)
        return out

    kp = kinematic_path(rb, np.linspace(0.0, 4.0, 5), rates, start=(0.0, 0.0, 0.0))
    np.testing.assert_allclose(kp.angles[-1], 0.0, atol=1e-9)
    assert kp.path.sigma[-1] == pytest.approx(0.0, abs=1e-9)
    c, sigma = np.zeros(2), 0.0
    for wheel, amount in steps:
        i, j = dd.platform_axes(sigma)
        O = c + rb.a * j
        pivot = O - 0.5 * rb.l * i if wheel == 0 else O + 0.5 * rb.l * i  # the other wheel
        turn = (rb.r / rb.l) * amount * (1 if wheel == 0 else -1)
        R = np.array([[np.cos(turn), -np.sin(turn)], [np.sin(turn), np.cos(turn)]])
        c = pivot + R @ (c - pivot)
        sigma += turn
    np.testing.assert_allclose([kp.path.x[-1], kp.path.y[-1]], c, atol=1e-9)
    assert np.hypot(*c) > 0.01


def test_robot_file_checks() -> None:
    from loopdyn import InputError
    from loopdyn.rolling.description import rolling_from_toml

    good = "kind = 'diff-drive'\n" + "\n".join(
        f"{k} = {v}" for k, v in dict(a=0.04, b=0.16, d=0.03, h=0.16, l=0.33, r=0.0975,
                                      I=3.4e-3, H=1.8e-3, m_w=0.6, m_c=0.3, m_b=0.15,
                                      I_b=1e-4, m_p=7.0, I_p=0.2).items())
    robot = rolling_from_toml(good, "my.toml")
    assert robot.name == "my" and robot.c1 == 0.0
    with pytest.raises(InputError, match=r"my.toml: key m_pp: unknown key .*did you mean 'm_p'"):
        rolling_from_toml(good + "\nm_pp = 1", "my.toml")
    with pytest.raises(InputError, match=r"my.toml: key I: wheel inertia"):
        rolling_from_toml(good.replace("I = 0.0034", "I = 0.01"), "my.toml")
    with pytest.raises(InputError, match=r"key l: must be positive"):
        rolling_from_toml(good.replace("l = 0.33", "l = -0.33"), "my.toml")
    with pytest.raises(InputError, match=r"key kind: 'omnii' is not one of .*did you mean 'omni'"):
        rolling_from_toml(good.replace("'diff-drive'", "'omnii'"), "my.toml")
    with pytest.raises(InputError, match=r"key h: missing"):
        rolling_from_toml(good.replace("h = 0.16\n", ""), "my.toml")
