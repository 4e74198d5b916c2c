"""The omnidirectional Δ-array robot (seed Sect. 12.5.2, Eqs. 12.57-12.79, Exercises 12.6-12.10).

The seed's closed forms are typed here from the text and compared with the generic
core (dynamics/noc.py) fed by the four bodies built one by one from the rolling
constraint (Eq. 12.57a); the bodies themselves are checked against the geometry
(no slip at the rollers, rigid-body velocities) and their rates against finite
differences. Exercises become properties; simulations check power balance, the
closed-form spin response and the nonholonomy.
"""

from __future__ import annotations

import numpy as np
import pytest

from loopdyn.dynamics import noc
from loopdyn.rolling import (
    OmniRobot,
    PlatformPath,
    Torques,
    inverse_path,
    kinematic_path,
    load,
    omni,
    simulate,
)

ROBOT = load("omni")
K3 = np.array([0.0, 0.0, 1.0])


def _e_f(sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """e_i, f_i as the contract defines them, (3, 3) rows with z = 0."""
    ang = sigma + 2 * np.pi * np.arange(3) / 3
    e = np.column_stack([np.cos(ang), np.sin(ang), np.zeros(3)])
    f = np.column_stack([-np.sin(ang), np.cos(ang), np.zeros(3)])
    return e, f


def _cpm(v) -> np.ndarray:
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _alpha_beta(rb: OmniRobot) -> tuple[float, float]:
    """α, β as printed after Eq. 12.73."""
    lam = rb.a / (3 * rb.r)
    alpha = rb.I + lam ** 2 * (rb.H + 3 * rb.J + 15 * rb.m_w * rb.r ** 2 + 4 * rb.m_p * rb.r ** 2)
    beta = lam ** 2 * (rb.H + 3 * rb.J - 3 * rb.m_w * rb.r ** 2 - 2 * rb.m_p * rb.r ** 2)
    return alpha, beta


def _assembled(rb: OmniRobot, sigma: float, rates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    wheels, platform = omni.bodies(rb, sigma, rates)
    return noc.generalized_inertia(wheels, platform), noc.coriolis_matrix(wheels, platform)


def _states(rng: np.random.Generator, n: int = 8):
    for _ in range(n):
        yield rng.uniform(-np.pi, np.pi), rng.normal(0.0, 5.0, 3)


# ------------------------------------------------------------------------ kinematics
def test_platform_twist_is_eqs_12_61_and_12_62(rng: np.random.Generator) -> None:
    lam = ROBOT.a / (3 * ROBOT.r)
    for sigma, rates in _states(rng):
        omega, cdot = omni.platform_twist(ROBOT, sigma, rates)
        _, f = _e_f(sigma)
        assert omega == pytest.approx(-lam * rates.sum(), abs=1e-14)                # (12.61)
        np.testing.assert_allclose(cdot, -(2 * ROBOT.a / 3) * (rates @ f)[:2], atol=1e-14)  # (12.62)
        # and Eq. 12.58 row by row: r ω + f_iᵀ ċ = −a θ̇_i
        np.testing.assert_allclose(ROBOT.r * omega + f[:, :2] @ cdot, -ROBOT.a * rates,
                                   atol=1e-14)


def test_bodies_roll_without_slipping(rng: np.random.Generator) -> None:
    """Each wheel's twist (from its T_i) is the platform's rigid motion carried to the
    wheel center, spins about e_i (12.65), and its rim does not slip across the rollers."""
    for sigma, rates in _states(rng):
        wheels, platform = omni.bodies(ROBOT, sigma, rates)
        omega, cdot_xy = platform.T[0, 0] @ rates, platform.T[0, 1:] @ rates
        cdot = np.array([*cdot_xy, 0.0])
        e, f = _e_f(sigma)
        for i in range(3):
            t = wheels.T[i] @ rates
            w_i, c_i = t[:3], t[3:]
            np.testing.assert_allclose(w_i, rates[i] * e[i] + omega * K3, atol=1e-13)
            np.testing.assert_allclose(c_i, cdot + omega * np.cross(K3, ROBOT.r * e[i]),
                                       atol=1e-13)
            rim = c_i + np.cross(w_i, -ROBOT.a * K3)  # hub point in contact with the roller
            assert abs(rim @ f[i]) < 1e-13


def test_twist_rates_by_finite_differences(rng: np.random.Generator) -> None:
    h = 1e-6
    for sigma, rates in _states(rng, 4):
        omega, _ = omni.platform_twist(ROBOT, sigma, rates)
        now = omni.bodies(ROBOT, sigma, rates)
        ahead = omni.bodies(ROBOT, sigma + h * omega, rates)
        back = omni.bodies(ROBOT, sigma - h * omega, rates)
        for b in range(2):
            fd = (ahead[b].T - back[b].T) / (2 * h)
            np.testing.assert_allclose(now[b].T_dot, fd, atol=1e-8)


# ---------------------------------------------------------------- inertia (12.70)
def test_inertia_closed_form_against_the_assembly(rng: np.random.Generator) -> None:
    alpha, beta = _alpha_beta(ROBOT)
    I_seed = np.array([[alpha, beta, beta], [beta, alpha, beta], [beta, beta, alpha]])
    for sigma, rates in _states(rng):
        I, _ = _assembled(ROBOT, sigma, rates)
        assert np.abs(I - I_seed).max() < 1e-15 * 1e3 * np.abs(I_seed).max()
        np.testing.assert_allclose(omni.closed_form_inertia(ROBOT), I, rtol=0, atol=1e-16)
    # the printed inverse
    Delta = (alpha + beta) * alpha - 2 * beta ** 2
    I_inv = np.array([[alpha + beta, -beta, -beta], [-beta, alpha + beta, -beta],
                      [-beta, -beta, alpha + beta]]) / Delta
    np.testing.assert_allclose(I_inv @ I_seed, np.eye(3), atol=1e-12)


def test_wheel_products_as_printed_and_the_T3_misprint() -> None:
    """T_iᵀM_iT_i of each wheel (Sect. 12.5.2, with K, L, M); T₃ᵀM₃T₃'s (1,2) entry is
    λ²M, not λ²J as printed (errata): only then does the sum give the printed β."""
    rb, lam = ROBOT, ROBOT.lam
    wheels, platform = omni.bodies(rb, 0.4, np.ones(3))
    K_ = rb.J + 9 * rb.m_w * rb.r ** 2
    L_ = rb.J + 3 * rb.m_w * rb.r ** 2
    M_ = rb.J - 3 * rb.m_w * rb.r ** 2
    J_ = rb.J
    l2 = lam ** 2
    printed = [
        np.array([[rb.I + l2 * K_, l2 * J_, l2 * J_], [l2 * J_, l2 * L_, l2 * M_],
                  [l2 * J_, l2 * M_, l2 * L_]]),
        np.array([[l2 * L_, l2 * J_, l2 * M_], [l2 * J_, rb.I + l2 * K_, l2 * J_],
                  [l2 * M_, l2 * J_, l2 * L_]]),
        np.array([[l2 * L_, l2 * J_, l2 * J_], [l2 * J_, l2 * L_, l2 * J_],
                  [l2 * J_, l2 * J_, rb.I + l2 * K_]]),
    ]
    products = [wheels.T[i].T @ wheels.M[i] @ wheels.T[i] for i in range(3)]
    np.testing.assert_allclose(products[0], printed[0], rtol=1e-12)
    np.testing.assert_allclose(products[1], printed[1], rtol=1e-12)
    corrected = printed[2].copy()
    corrected[0, 1] = corrected[1, 0] = l2 * M_
    np.testing.assert_allclose(products[2], corrected, rtol=1e-12)
    assert abs(products[2][0, 1] - printed[2][0, 1]) > 0.5 * l2 * 6 * rb.m_w * rb.r ** 2
    H, mp = rb.H, rb.m_p
    P4 = l2 * np.array([[H + 4 * mp * rb.r ** 2, H - 2 * mp * rb.r ** 2, H - 2 * mp * rb.r ** 2],
                        [H - 2 * mp * rb.r ** 2, H + 4 * mp * rb.r ** 2, H - 2 * mp * rb.r ** 2],
                        [H - 2 * mp * rb.r ** 2, H - 2 * mp * rb.r ** 2, H + 4 * mp * rb.r ** 2]])
    np.testing.assert_allclose(platform.T[0].T @ platform.M[0] @ platform.T[0], P4, rtol=1e-12)


# ---------------------------------------------------------------- Coriolis (12.79)
def test_coriolis_closed_form_12_79_against_the_assembly(rng: np.random.Generator) -> None:
    rb = ROBOT
    for sigma, rates in _states(rng):
        _, C = _assembled(rb, sigma, rates)
        omega = -rb.a / (3 * rb.r) * rates.sum()
        C_seed = 2 * np.sqrt(3) * rb.lam ** 2 * (3 * rb.m_w + rb.m_p) * rb.r ** 2 * omega * _cpm(
            [1, 1, 1])
        assert np.abs(C - C_seed).max() <= 1e-13 * np.abs(C_seed).max()
        np.testing.assert_allclose(omni.closed_form_coriolis(rb, omega), C, rtol=0, atol=1e-16)


def test_coriolis_terms_body_by_body(rng: np.random.Generator) -> None:
    """T_iᵀM_iṪ_i of the wheels: 3√3λ²m_w r²ω times the cross-product matrices of
    [0,1,1], [1,0,1], [1,1,0]; the platform's: 2√3λ²m_p r²ω [1,1,1]× (12.74a) with
    M₄Ṫ₄ = λ[0; +2m_p rω e_i] (errata); T_iᵀW_iM_iT_i = O (12.76)."""
    rb, lam = ROBOT, ROBOT.lam
    sigma, rates = 0.7, rng.normal(0, 3, 3)
    wheels, platform = omni.bodies(rb, sigma, rates)
    omega = -lam * rates.sum()
    s = 3 * np.sqrt(3) * lam ** 2 * rb.m_w * rb.r ** 2 * omega
    for i, v in enumerate(([0, 1, 1], [1, 0, 1], [1, 1, 0])):
        T, Td, M, W = wheels.T[i], wheels.T_dot[i], wheels.M[i], wheels.W[i]
        np.testing.assert_allclose(T.T @ M @ Td, s * _cpm(v), atol=1e-15)
        np.testing.assert_allclose(T.T @ W @ M @ T, np.zeros((3, 3)), atol=1e-16)
    T4, Td4, M4 = platform.T[0], platform.T_dot[0], platform.M[0]
    np.testing.assert_allclose(T4.T @ M4 @ Td4,
                               2 * np.sqrt(3) * lam ** 2 * rb.m_p * rb.r ** 2 * omega * _cpm(
                                   [1, 1, 1]), atol=1e-15)
    e, _ = _e_f(sigma)
    printed_plus = lam * 2 * rb.m_p * rb.r * omega * e[:, :2].T  # λ[2 m_p r ω e_i] columns
    np.testing.assert_allclose((M4 @ Td4)[1:], printed_plus, atol=1e-15)
    np.testing.assert_allclose((M4 @ Td4)[0], np.zeros(3), atol=1e-16)


def test_exercise_12_2_constant_inertia_and_skew_coriolis(rng: np.random.Generator) -> None:
    """İ − 2C skew (Exercise 12.2): I does not depend on σ, so C itself is skew."""
    I0, _ = _assembled(ROBOT, 0.0, np.ones(3))
    for sigma, rates in _states(rng):
        I, C = _assembled(ROBOT, sigma, rates)
        np.testing.assert_allclose(I, I0, atol=1e-16)
        assert np.abs(C + C.T).max() < 1e-17
        # the exercise's C (with İ = O) is the same matrix
        C_ex = noc.exercise_coriolis_matrix(np.zeros((3, 3)), *omni.bodies(ROBOT, sigma, rates))
        np.testing.assert_allclose(C_ex, C, atol=1e-17)


def test_the_twist_map_gives_the_seeds_closed_forms(rng: np.random.Generator) -> None:
    """Through the core's TwistMap protocol (OmniTwistMap.bodies, noc.reduce) the omni's
    I and C(ω) are the seed's closed forms (Sect. 12.5.2, Eqs. 12.73 and after), at
    random states."""
    tm = omni.OmniTwistMap(ROBOT)
    assert isinstance(tm, noc.TwistMap)
    for _ in range(4):
        sigma, rates = rng.uniform(-np.pi, np.pi), rng.normal(size=3)
        reduced = noc.reduce(tm.bodies((sigma, rates)), omni.dissipation(ROBOT))
        omega = omni.platform_twist(ROBOT, sigma, rates)[0]
        scale = np.abs(reduced.I).max()
        np.testing.assert_allclose(reduced.I, omni.closed_form_inertia(ROBOT), rtol=0,
                                   atol=1e-12 * scale)
        np.testing.assert_allclose(reduced.C, omni.closed_form_coriolis(ROBOT, omega),
                                   rtol=0, atol=1e-12 * scale * (1 + abs(omega)))


def test_wheel_relabelling_symmetry(rng: np.random.Generator) -> None:
    """Turning the robot by 2π/3 relabels its wheels: σ + 2π/3 with rates (θ̇₂, θ̇₃, θ̇₁)
    moves like σ with (θ̇₁, θ̇₂, θ̇₃), and the torques permute the same way."""
    sigma, rates, acc = 0.3, rng.normal(size=3), rng.normal(size=3)
    perm = [1, 2, 0]
    m0 = omni.model(ROBOT, sigma, rates)
    m1 = omni.model(ROBOT, sigma + 2 * np.pi / 3, rates[perm])
    w0, c0 = omni.platform_twist(ROBOT, sigma, rates)
    w1, c1 = omni.platform_twist(ROBOT, sigma + 2 * np.pi / 3, rates[perm])
    assert w0 == pytest.approx(w1, abs=1e-14)
    np.testing.assert_allclose(c0, c1, atol=1e-14)
    np.testing.assert_allclose(m0.torques(rates, acc)[perm], m1.torques(rates[perm], acc[perm]),
                               atol=1e-14)


# ------------------------------------------------------------------------ exercises
def test_exercise_12_6_isotropic_inertia() -> None:
    """I is isotropic iff β = 0, i.e. H + 3J = (3m_w + 2m_p) r²: then I = α 1."""
    rb = ROBOT
    H_iso = (3 * rb.m_w + 2 * rb.m_p) * rb.r ** 2 - 3 * rb.J
    iso = OmniRobot(a=rb.a, r=rb.r, I=rb.I, J=rb.J, m_w=rb.m_w, H=H_iso, m_p=rb.m_p, c=rb.c)
    I, _ = _assembled(iso, 0.2, np.ones(3))
    alpha, beta = _alpha_beta(iso)
    assert beta == pytest.approx(0.0, abs=1e-18)
    np.testing.assert_allclose(I, alpha * np.eye(3), rtol=0, atol=1e-15 * alpha)
    assert np.linalg.cond(I) == pytest.approx(1.0, abs=1e-12)
    I_ship, _ = _assembled(rb, 0.2, np.ones(3))
    assert np.linalg.cond(I_ship) > 1.05  # the shipped robot is not isotropic


def test_exercise_12_10_eigenvalues_and_eigenvectors() -> None:
    """Eigenvalues α + 2β (eigenvector [1,1,1]/√3: pure rotation about C) and α − β,
    double (eigenspace ⊥ [1,1,1]: pure translations), against numpy.linalg.eigh."""
    alpha, beta = _alpha_beta(ROBOT)
    I, _ = _assembled(ROBOT, 1.1, np.ones(3))
    values, vectors = np.linalg.eigh(I)
    expected = np.sort([alpha + 2 * beta, alpha - beta, alpha - beta])
    np.testing.assert_allclose(values, expected, rtol=1e-13)
    ones = np.ones(3) / np.sqrt(3)
    k = int(np.argmin(np.abs(values - (alpha + 2 * beta))))
    assert abs(abs(vectors[:, k] @ ones) - 1.0) < 1e-12
    for j in range(3):
        if j != k:
            assert abs(vectors[:, j] @ ones) < 1e-12
    np.testing.assert_allclose(I @ ones, (alpha + 2 * beta) * ones, rtol=1e-14)
    # the eigenvectors as motions: [1,1,1] spins about C, [1,-1,0] translates
    assert np.linalg.norm(omni.platform_twist(ROBOT, 1.1, ones)[1]) < 1e-16
    assert omni.platform_twist(ROBOT, 1.1, np.array([1.0, -1.0, 0.0]))[0] == pytest.approx(0.0)


def test_exercise_12_9_maneuvers_without_coriolis_forces(rng: np.random.Generator) -> None:
    """C θ̇ = κ ω ([1,1,1] × θ̇) vanishes for pure translations (ω = 0, 1ᵀθ̇ = 0) and
    pure rotations about C (θ̇ ∥ [1,1,1]), and only for these."""
    sigma = 0.4
    L = np.array([[1.0, 1.0], [-1.0, 1.0], [0.0, -2.0]])  # columns ⊥ [1, 1, 1]
    for _ in range(5):
        translation = L @ rng.normal(size=2)
        rotation = rng.normal() * np.ones(3)
        for rates in (translation, rotation):
            _, C = _assembled(ROBOT, sigma, rates)
            assert np.linalg.norm(C @ rates) < 1e-16
        mixed = translation + rotation
        _, C = _assembled(ROBOT, sigma, mixed)
        kappa = 2 * np.sqrt(3) * ROBOT.lam ** 2 * (3 * ROBOT.m_w + ROBOT.m_p) * ROBOT.r ** 2
        omega = -ROBOT.lam * mixed.sum()
        expected = kappa * omega * np.cross(np.ones(3), mixed)
        np.testing.assert_allclose(C @ mixed, expected, atol=1e-16)
        assert np.linalg.norm(expected) > 1e-6


def test_exercise_12_8_pure_translation_inertia(rng: np.random.Generator) -> None:
    """Pure translation: 1ᵀθ̇ = 0, θ̇ = L u with L an orthonormal complement of 1; the
    2×2 inertia LᵀIL = (α − β) 1₂. In terms of u = ċ it is 3(α − β)/(2a²) 1₂ =
    (3m_w + m_p + 3I/(2a²)) 1₂: the kinetic energy summed body by body agrees."""
    alpha, beta = _alpha_beta(ROBOT)
    L = np.column_stack([[1, -1, 0] / np.sqrt(2), [1, 1, -2] / np.sqrt(6)])
    I, _ = _assembled(ROBOT, 0.9, np.ones(3))
    np.testing.assert_allclose(L.T @ I @ L, (alpha - beta) * np.eye(2), rtol=1e-13,
                               atol=1e-16)
    rb = ROBOT
    m_eq = 3 * rb.m_w + rb.m_p + 3 * rb.I / (2 * rb.a ** 2)
    assert 3 * (alpha - beta) / (2 * rb.a ** 2) == pytest.approx(m_eq, rel=1e-13)
    for sigma in rng.uniform(-np.pi, np.pi, 4):
        cdot = rng.normal(size=2)
        _, f = _e_f(sigma)
        rates = -(f[:, :2] @ cdot) / rb.a                    # Eq. 12.58 with ω = 0
        assert rates.sum() == pytest.approx(0.0, abs=1e-14)
        assert omni.kinetic_energy(rb, sigma, rates) == pytest.approx(0.5 * m_eq * cdot @ cdot,
                                                                      rel=1e-13)


def test_exercise_12_8_translation_stays_translation() -> None:
    """From rest with Στ_i = 0 the robot never turns (ω̇ + kω = 0, Exercise 12.7) and
    u = Lᵀθ̇ obeys the 2×2 model (α − β) u̇ = Lᵀτ − c u."""
    L = np.column_stack([[1, -1, 0] / np.sqrt(2), [1, 1, -2] / np.sqrt(6)])
    alpha, beta = _alpha_beta(ROBOT)
    c = ROBOT.c
    w = 2.0  # [rad/s]

    def tau(t: float) -> np.ndarray:
        return L @ np.array([0.05 * np.sin(w * t), 0.03])  # Σ τ_i = 0

    t_out = np.linspace(0.0, 2.0, 21)
    sim = simulate(ROBOT, tau, t_span=(0.0, 2.0), t_out=t_out)
    assert np.abs(sim.path.omega).max() < 1e-14
    # closed form of (α − β) u̇ + c u = Lᵀτ from rest: u = u_sin + u_const
    m, k = alpha - beta, c / (alpha - beta)
    A, B = 0.05 / m, 0.03 / m
    u1 = A * (k * np.sin(w * t_out) - w * np.cos(w * t_out) + w * np.exp(-k * t_out)) / (
        k ** 2 + w ** 2)
    u2 = B * (1 - np.exp(-k * t_out)) / k
    u = sim.rates @ L
    np.testing.assert_allclose(u[:, 0], u1, atol=1e-9)
    np.testing.assert_allclose(u[:, 1], u2, atol=1e-9)


def test_exercise_12_7_spin_equation_closed_form() -> None:
    """ω̇ + kω = f(t), k = c/(α + 2β), f = −λ Σ τ_i /(α + 2β): the closed-form solution
    ω(t) = ω₀e^{−kt} + ∫₀ᵗ e^{−k(t−s)} f(s) ds against the simulated 3-dof model."""
    rb = ROBOT
    alpha, beta = _alpha_beta(rb)
    lam = rb.a / (3 * rb.r)
    k = rb.c / (alpha + 2 * beta)
    assert (k, -lam / (alpha + 2 * beta)) == pytest.approx(omni.spin_equation(rb), rel=1e-14)
    A, B, W = np.array([0.02, -0.01, 0.015]), np.array([0.03, 0.01, -0.02]), 3.0

    def tau(t: float) -> np.ndarray:
        return A + B * np.sin(W * t)

    F0 = -lam * A.sum() / (alpha + 2 * beta)
    F1 = -lam * B.sum() / (alpha + 2 * beta)
    rates0 = np.array([2.0, -1.0, 0.5])
    w0 = -lam * rates0.sum()
    t = np.linspace(0.0, 3.0, 31)
    closed = (w0 * np.exp(-k * t) + F0 * (1 - np.exp(-k * t)) / k
              + F1 * (k * np.sin(W * t) - W * np.cos(W * t) + W * np.exp(-k * t)) / (k ** 2 + W ** 2))
    sim = simulate(rb, tau, t_span=(0.0, 3.0), t_out=t, start_rates=rates0)
    err = np.abs(sim.path.omega - closed).max()
    assert err < 1e-9 * np.abs(closed).max(), err


# ------------------------------------------------------------------ whole motions
def test_power_balance(rng: np.random.Generator) -> None:
    """d(kinetic energy)/dt = τᵀθ̇ − θ̇ᵀDθ̇: kinetic energy summed body by body equals
    its start value plus the torques' work minus the dissipated energy."""
    coeffs = rng.normal(0, 0.05, (3, 3))

    def tau(t: float) -> np.ndarray:
        return coeffs @ np.array([1.0, np.sin(2 * t), np.cos(3 * t)])

    sim = simulate(ROBOT, tau, t_span=(0.0, 2.0), start=(0.1, -0.2, 0.3),
                   start_rates=np.array([3.0, -2.0, 1.0]))
    balance = sim.kinetic - sim.kinetic[0] - sim.work + sim.dissipated
    assert np.abs(balance).max() < 1e-10 * max(1.0, np.abs(sim.work).max())
    assert sim.dissipated[-1] > 0


def test_inverse_then_simulate_gives_the_path_back() -> None:
    """A path with its derivative group: simulate(inverse(path)) returns it."""
    t = np.linspace(0.0, 3.0, 601)
    s = 0.5 * (1 - np.cos(np.pi * t / 3))
    ds = 0.5 * np.pi / 3 * np.sin(np.pi * t / 3)
    dds = 0.5 * (np.pi / 3) ** 2 * np.cos(np.pi * t / 3)
    x, y, sigma = 0.8 * s, 0.4 * s ** 2, 1.2 * s
    path = PlatformPath(t, x, y, sigma, 1.2 * ds, np.column_stack([0.8 * ds, 0.8 * s * ds]),
                        1.2 * dds, np.column_stack([0.8 * dds, 0.8 * (ds ** 2 + s * dds)]))
    inv = inverse_path(ROBOT, path)
    sim = simulate(ROBOT, Torques(t, inv.tau), start=(0.0, 0.0, 0.0))
    assert np.abs(sim.path.x - x).max() < 1e-8
    assert np.abs(sim.path.y - y).max() < 1e-8
    assert np.abs(sim.path.sigma - sigma).max() < 1e-8
    assert np.abs(sim.rates - inv.rates).max() < 1e-6
    assert np.abs(sim.angles - inv.angles).max() < 1e-7


def test_nonholonomy_a_wheel_loop_moves_the_robot() -> None:
    """Turning wheel 1 by +Δ, wheel 2 by +Δ, wheel 1 by −Δ, wheel 2 by −Δ returns every
    wheel angle and σ = −λΣθ, but not C: c − 2r e_i stays fixed while wheel i alone
    turns (Eqs. 12.61-12.62), so each step turns C about that point by −λΔ."""
    rb, D = ROBOT, 3.0
    steps = [(0, D), (1, D), (0, -D), (1, -D)]

    def bump(t: float) -> float:  # ∫₀¹ = 1, smooth, zero rate at both ends
        return 1.0 - np.cos(2 * np.pi * t) if 0.0 <= t <= 1.0 else 0.0

    def rates(t: float) -> np.ndarray:
        out = np.zeros(3)
        for n, (wheel, amount) in enumerate(steps):
            out[wheel] += amount * bump(t - n)
        return out

    kp = kinematic_path(rb, np.linspace(0.0, 4.0, 9), rates, start=(0.0, 0.0, 0.2))
    np.testing.assert_allclose(kp.angles[-1], np.zeros(3), atol=1e-9)
    assert kp.path.sigma[-1] == pytest.approx(0.2, abs=1e-9)
    c, sigma = np.zeros(2), 0.2
    for wheel, amount in steps:  # closed form: a rotation about c − 2r e_i
        q = c - 2 * rb.r * _e_f(sigma)[0][wheel, :2]
        sigma -= rb.lam * amount
        c = q + 2 * rb.r * _e_f(sigma)[0][wheel, :2]
    np.testing.assert_allclose([kp.path.x[-1], kp.path.y[-1]], c, atol=1e-9)
    assert np.hypot(kp.path.x[-1], kp.path.y[-1]) > 0.01  # [m]: the loop moved C


def test_start_rates_and_output_times_are_checked() -> None:
    from loopdyn import InputError

    with pytest.raises(InputError, match="expected 3 wheel rates"):
        simulate(ROBOT, lambda t: np.zeros(3), t_span=(0, 1), start_rates=[1.0, 2.0])
    with pytest.raises(InputError, match="output times"):
        simulate(ROBOT, lambda t: np.zeros(3), t_span=(0, 1), t_out=[0.0, 2.0])
