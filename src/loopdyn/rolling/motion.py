"""Inverse and forward dynamics of the rolling robots along whole paths.

Inverse (:func:`inverse_path`): the wheel rates and accelerations follow from the
platform path by the rolling constraints (Eq. 12.58 for the omni robot, Eq. 12.41 for
the differential drive, which refuses a sideways velocity); the torques are
τ = I θ̈_a + C θ̇_a + D θ̇_a (Eqs. 12.78 and the model of Sect. 12.5.1) with I, C by the
shared core at each sample. The differential drive's caster angle ψ is not fixed by
the path: it is integrated from ``caster_angle`` at the first sample with
ψ̇ = [Θ(ψ)]₂ θ̇_a(t), θ̇_a(t) the cubic Hermite interpolant of the sampled rates and
accelerations. Wheel angles (from 0 at the first sample) are the exact integrals of
that interpolant.

Forward (:func:`simulate`): θ̈_a = I⁻¹(τ − C θ̇_a − D θ̇_a), and the platform pose by
quadrature of its rates (Eqs. 12.61-12.62; Eq. 12.41 and ψ̇, θ̇₃ from Θ), by DOP853.
The state also carries the actuator work ∫τᵀθ̇_a dt and the dissipated energy
∫θ̇_aᵀ D θ̇_a dt, so that the power balance can be checked.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..defaults import DEFAULT_CASTER_ANGLE, DEFAULT_SLIP_TOLERANCE  # noqa: F401
from ..errors import InfeasiblePathError, InputError, TrajectoryError
from ..spatial import Array
from . import diffdrive, omni
from .description import DiffDriveRobot, OmniRobot, RollingRobot
from .paths import PlatformPath, Torques, with_path_derivatives

INTERPOLATIONS = ("cubic", "linear")
MAX_WHEEL_RATE = 1e3              # [rad/s] ~10,000 rpm (100 m/s on a 0.1 m wheel): a run stops there


@dataclass(frozen=True)
class RollingInverseResult:
    """Wheel torques ``tau`` (n, k) [N·m] at times ``t``, with the wheel ``rates``,
    ``accelerations`` and ``angles`` (n, k) and, for the differential drive, the caster
    angle ``psi`` (n,) [rad] (``None`` for the omni robot)."""

    t: Array
    tau: Array
    rates: Array
    accelerations: Array
    angles: Array
    psi: Array | None = None


@dataclass(frozen=True)
class RollingSimulation:
    """A simulated motion: ``path`` (with its derivative group), driven-wheel ``rates``
    and ``angles`` (n, k) (angles from 0 at the start), for the differential drive the
    caster angle ``psi`` and caster-wheel angle ``theta3`` (n,), and the energies [J]:
    ``kinetic`` (body by body), ``work`` of the torques and ``dissipated`` since the start."""

    path: PlatformPath
    rates: Array
    angles: Array
    psi: Array | None
    theta3: Array | None
    kinetic: Array
    work: Array
    dissipated: Array


def _model(robot: RollingRobot, sigma: float, psi: float, rates: Array):
    if isinstance(robot, OmniRobot):
        return omni.model(robot, sigma, rates)
    return diffdrive.model(robot, sigma, psi, rates)


def _check_slip(robot: DiffDriveRobot, path: PlatformPath, tolerance: float) -> None:
    """Refuse the first sample whose sideways speed exceeds ``tolerance`` times the path's
    largest |ċ| + (l/2)|ω| (a speed scale that noise in fitted derivatives cannot fool)."""
    speeds = np.hypot(path.v[:, 0], path.v[:, 1]) + 0.5 * robot.l * np.abs(path.omega)
    allowed = tolerance * float(speeds.max()) + 1e-12
    for k in range(len(path)):
        slip = diffdrive.side_slip(robot, path.sigma[k], path.omega[k], path.v[k])
        if abs(slip) > allowed:
            i, _ = diffdrive.platform_axes(path.sigma[k])
            raise InfeasiblePathError(
                float(path.t[k]), f"sideways velocity: the mass center moves at "
                f"{float(np.dot(path.v[k], i)):.6g} m/s across the heading, the wheels allow "
                f"a·ω = {robot.a * path.omega[k]:.6g} m/s (the axle midpoint would slip at "
                f"{abs(slip):.3g} m/s, more than {allowed:.3g})", index=k, source=path.source)


def _hermite(t: Array, rates: Array, acc: Array):
    from scipy.interpolate import CubicHermiteSpline

    return CubicHermiteSpline(t, rates, acc, axis=0)


def inverse_path(robot: RollingRobot, path: PlatformPath, *,
                 caster_angle: float = DEFAULT_CASTER_ANGLE,
                 slip_tolerance: float = DEFAULT_SLIP_TOLERANCE) -> RollingInverseResult:
    """Wheel torques that make the robot follow ``path`` (inverse dynamics).

    Args:
        caster_angle: ψ at the first sample (differential drive) [rad].
        slip_tolerance: Sideways speed of the differential drive's axle midpoint allowed,
            relative to the path's largest |ċ| + (l/2)|ω| (fitted derivatives are not exact).
    Returns:
        Torques (motor torque at each hub, overcoming its damping) and the wheel motion.
    Raises:
        InfeasiblePathError: The differential drive would move sideways (sample named).
        InputError: Too few samples for the derivative fit.
    """
    path = with_path_derivatives(path)
    n = len(path)
    if isinstance(robot, DiffDriveRobot):
        _check_slip(robot, path, slip_tolerance)
        kinematics = diffdrive.wheel_motion
    else:
        kinematics = omni.wheel_motion
    rates = np.empty((n, robot.n_wheels))
    acc = np.empty_like(rates)
    for k in range(n):
        rates[k], acc[k] = kinematics(robot, path.sigma[k], path.omega[k], path.v[k],
                                      path.domega[k], path.a[k])
    if n > 1:
        spline = _hermite(path.t, rates, acc)
        angles = spline.antiderivative()(path.t)
    else:
        spline, angles = None, np.zeros_like(rates)
    psi = None
    if isinstance(robot, DiffDriveRobot):
        psi = _caster_history(robot, path.t, spline, float(caster_angle))
    tau = np.empty_like(rates)
    for k in range(n):
        m = _model(robot, path.sigma[k], 0.0 if psi is None else psi[k], rates[k])
        tau[k] = m.torques(rates[k], acc[k])
    return RollingInverseResult(path.t.copy(), tau, rates, acc, angles, psi)


def _caster_history(robot: DiffDriveRobot, t: Array, spline, psi0: float) -> Array:
    if spline is None:
        return np.array([psi0])
    from scipy.integrate import solve_ivp

    def rhs(time: float, y: Array) -> Array:
        return np.array([diffdrive.Theta(robot, y[0])[1] @ spline(time)])

    sol = solve_ivp(rhs, (t[0], t[-1]), [psi0], method="DOP853", t_eval=t, rtol=1e-11,
                    atol=1e-12)
    if sol.status != 0:
        raise TrajectoryError(float(sol.t[-1]), f"caster-angle integration failed: "
                              f"{sol.message}")
    return sol.y[0]


@dataclass(frozen=True)
class KinematicPath:
    """The path rolled out by given wheel rates: ``path`` (with its group when the
    accelerations were given), wheel ``angles`` (n, k) from 0, and for the differential
    drive the caster angle ``psi`` and caster-wheel angle ``theta3`` (n,)."""

    path: PlatformPath
    angles: Array
    psi: Array | None = None
    theta3: Array | None = None


def kinematic_path(robot: RollingRobot, t: Array, rates: Callable[[float], Array], *,
                   accelerations: Callable[[float], Array] | None = None,
                   start: tuple[float, float, float] = (0.0, 0.0, 0.0),
                   caster_angle: float = DEFAULT_CASTER_ANGLE) -> KinematicPath:
    """The platform path that wheel rates θ̇_a(t) roll out (kinematics only, by
    quadrature of Eqs. 12.61-12.62 or 12.41): a feasible path for :func:`inverse_path`.

    Args:
        t: Sample times [s], increasing; the path starts at ``start`` = (x, y, σ) at t[0].
        rates: θ̇_a(t) [rad/s]; ``accelerations``: θ̈_a(t), to fill the derivative group.
    """
    from scipy.integrate import solve_ivp

    t = np.asarray(t, dtype=float)
    k = robot.n_wheels
    is_dd = isinstance(robot, DiffDriveRobot)

    def twist(sigma: float, th: Array) -> tuple[float, Array]:
        if is_dd:
            return diffdrive.platform_twist(robot, sigma, th)
        return omni.platform_twist(robot, sigma, th)

    def rhs(time: float, y: Array) -> Array:
        th = np.asarray(rates(time), dtype=float)
        omega, cdot = twist(y[2], th)
        dy = np.zeros_like(y)
        dy[0:2], dy[2], dy[3:3 + k] = cdot, omega, th
        if is_dd:
            Th = diffdrive.Theta(robot, y[3 + k])
            dy[3 + k], dy[4 + k] = Th[1] @ th, Th[0] @ th
        return dy

    y0 = np.zeros(3 + k + (2 if is_dd else 0))
    y0[0:3] = start
    if is_dd:
        y0[3 + k] = caster_angle
    if len(t) > 1:
        sol = solve_ivp(rhs, (t[0], t[-1]), y0, method="DOP853", t_eval=t, rtol=1e-12,
                        atol=1e-13)
        if sol.status != 0:
            raise TrajectoryError(float(sol.t[-1]), f"integration failed: {sol.message}")
        Y = sol.y.T
    else:
        Y = y0[None]
    kw: dict[str, Array] = {}
    if accelerations is not None:
        omega, v = np.empty(len(t)), np.empty((len(t), 2))
        domega, a = np.empty(len(t)), np.empty((len(t), 2))
        for s, time in enumerate(t):
            th = np.asarray(rates(time), dtype=float)
            omega[s], v[s] = twist(Y[s, 2], th)
            domega[s], a[s] = _platform_acceleration(robot, Y[s, 2], th,
                                                     np.asarray(accelerations(time), dtype=float))
        kw = dict(omega=omega, v=v, domega=domega, a=a)
    path = PlatformPath(t, Y[:, 0], Y[:, 1], Y[:, 2], **kw)
    if is_dd:
        return KinematicPath(path, Y[:, 3:3 + k], Y[:, 3 + k], Y[:, 4 + k])
    return KinematicPath(path, Y[:, 3:3 + k])


def torque_function(torques: Torques, interpolation: str = "cubic"
                    ) -> Callable[[float], Array]:
    """τ(t) between the samples: cubic spline with not-a-knot ends, or linear."""
    if interpolation not in INTERPOLATIONS:
        raise ValueError(f"interpolation must be one of {INTERPOLATIONS}, got {interpolation!r}")
    t, tau = torques.t, torques.tau
    if len(t) == 1:
        return lambda _time: tau[0].copy()
    from ..integrators import EffortSamples  # (the one interpolant of effort samples)

    return EffortSamples(t, tau, interpolation)


def _first_rate(robot: RollingRobot) -> int:
    """Index of the first wheel rate in the state vector."""
    if isinstance(robot, OmniRobot):
        return 6   # [x, y, σ, θ₁, θ₂, θ₃, θ̇₁, θ̇₂, θ̇₃, work, dissipated]
    return 7       # [x, y, σ, ψ, θ₁, θ₂, θ₃, θ̇₁, θ̇₂, work, dissipated]


def _derivative(robot: RollingRobot, y: Array, tau: Array) -> tuple[Array, Array]:
    """(ẏ, θ̈_a) of the state y under torques τ."""
    i0 = _first_rate(robot)
    k = robot.n_wheels
    rates = y[i0:i0 + k]
    sigma = y[2]
    dy = np.empty_like(y)
    if isinstance(robot, OmniRobot):
        omega, cdot = omni.platform_twist(robot, sigma, rates)
        m = omni.model(robot, sigma, rates)
        dy[3:6] = rates
    else:
        psi = y[3]
        omega, cdot = diffdrive.platform_twist(robot, sigma, rates)
        Th = diffdrive.Theta(robot, psi)
        m = diffdrive.model(robot, sigma, psi, rates)
        dy[3] = Th[1] @ rates           # ψ̇
        dy[4:6] = rates
        dy[6] = Th[0] @ rates           # θ̇₃
    acc = m.accelerations(rates, tau)
    dy[0:2] = cdot
    dy[2] = omega
    dy[i0:i0 + k] = acc
    dy[i0 + k] = float(tau @ rates)
    dy[i0 + k + 1] = float(rates @ m.D @ rates)
    return dy, acc


def _platform_acceleration(robot: RollingRobot, sigma: float, rates: Array, acc: Array
                           ) -> tuple[float, Array]:
    """(ω̇, c̈) from the wheel rates and accelerations."""
    if isinstance(robot, OmniRobot):
        e, f = omni.wheel_axes(sigma)
        omega = -robot.lam * rates.sum()
        # c̈ = −(2a/3) Σ (θ̈_i f_i + θ̇_i ḟ_i), ḟ_i = −ω e_i (from Eq. 12.62)
        return -robot.lam * acc.sum(), -(2 * robot.a / 3) * (acc @ f - omega * (rates @ e))
    i, j = diffdrive.platform_axes(sigma)
    rl = robot.r / robot.l
    omega, domega = rl * (rates[0] - rates[1]), rl * (acc[0] - acc[1])
    speed, dspeed = 0.5 * robot.r * rates.sum(), 0.5 * robot.r * acc.sum()
    # ċ = v j + a ω i, di/dt = ω j, dj/dt = −ω i
    return domega, (dspeed + robot.a * omega ** 2) * j + (robot.a * domega - speed * omega) * i


def _kinetic(robot: RollingRobot, y: Array) -> float:
    i0 = _first_rate(robot)
    rates = y[i0:i0 + robot.n_wheels]
    if isinstance(robot, OmniRobot):
        return omni.kinetic_energy(robot, y[2], rates)
    return diffdrive.kinetic_energy(robot, y[2], y[3], rates)


def simulate(robot: RollingRobot, torques: Torques | Callable[[float], Array], *,
             t_span: tuple[float, float] | None = None, t_out: Array | None = None,
             start: tuple[float, float, float] = (0.0, 0.0, 0.0),
             start_rates: Array | None = None,
             caster_angle: float = DEFAULT_CASTER_ANGLE, interpolation: str = "cubic",
             rtol: float = 1e-10, atol: float = 1e-12) -> RollingSimulation:
    """The motion that wheel torques produce (forward dynamics), from ``start``.

    Args:
        torques: A :class:`Torques` table (interpolated by ``interpolation``) or τ(t).
        t_span: Start and end time (default: the table's time span; required for τ(t)).
        t_out: Output times (default: the table's sample times, or 101 over t_span).
        start: (x, y, σ) of the start pose [m, m, rad]; the robot starts at rest unless
            ``start_rates`` gives the wheel rates [rad/s].
        caster_angle: ψ at the start (differential drive) [rad].
    Raises:
        InputError: Wrong number of start rates, output times outside the span.
        TrajectoryError: The integrator failed.
    """
    from scipy.integrate import solve_ivp

    k = robot.n_wheels
    if isinstance(torques, Torques):
        if torques.tau.shape[1] != k:
            raise InputError(torques.source, None, f"{torques.tau.shape[1]} torque columns "
                             f"for a robot with {k} driven wheels")
        tau_of = torque_function(torques, interpolation)
        span = t_span or (float(torques.t[0]), float(torques.t[-1]))
        times = torques.t if t_out is None else np.asarray(t_out, dtype=float)
    else:
        if t_span is None:
            raise ValueError("t_span is required when the torques are a function of time")
        tau_of, span = torques, (float(t_span[0]), float(t_span[1]))
        times = np.linspace(*span, 101) if t_out is None else np.asarray(t_out, dtype=float)
    if times.size and (times[0] < span[0] - 1e-12 or times[-1] > span[1] + 1e-12):
        raise InputError(None, "t_out", f"output times must lie in [{span[0]:g}, {span[1]:g}]")
    rates0 = np.zeros(k) if start_rates is None else np.asarray(start_rates, dtype=float)
    if rates0.shape != (k,):
        raise InputError(None, "start rates", f"expected {k} wheel rates, got {rates0.size}")
    if not np.abs(rates0).max() < MAX_WHEEL_RATE:
        raise InputError(None, "start rates", f"at most {MAX_WHEEL_RATE:g} rad/s")
    i0 = _first_rate(robot)
    y0 = np.zeros(i0 + k + 2)
    y0[0:3] = start
    if isinstance(robot, DiffDriveRobot):
        y0[3] = caster_angle
    y0[i0:i0 + k] = rates0

    def rhs(time: float, y: Array) -> Array:
        return _derivative(robot, y, np.asarray(tau_of(time), dtype=float))[0]

    if not np.all(np.isfinite(y0)):
        raise InputError(None, "start", "the start pose, rates and caster angle must be finite")
    def runaway(time: float, y: Array) -> float:
        return MAX_WHEEL_RATE - float(np.abs(y[i0:i0 + k]).max())

    runaway.terminal = True  # type: ignore[attr-defined]
    if span[1] > span[0]:
        with np.errstate(all="ignore"):  # a motion that is not finite is reported below
            sol = solve_ivp(rhs, span, y0, method="DOP853", t_eval=times, rtol=rtol,
                            atol=atol, events=runaway)
        if sol.status == 1:
            t_stop = float(sol.t_events[0][0])
            raise TrajectoryError(t_stop, f"a wheel reaches {MAX_WHEEL_RATE:g} rad/s: the "
                                  "torques are far too large for this robot")
        if sol.status != 0:
            t_fail = np.asarray(sol.t, dtype=float)
            raise TrajectoryError(float(t_fail[-1]) if t_fail.size else span[0],
                                  f"integration failed: {sol.message}")
        Y = sol.y.T
        bad = ~np.isfinite(Y).all(axis=1)
        if bad.any():
            raise TrajectoryError(float(times[int(np.argmax(bad))]), "the motion is not finite "
                                  "(torques far too large?)")
    else:
        Y = np.repeat(y0[None], len(times), axis=0)
    return _outputs(robot, times, Y, tau_of)


def _outputs(robot: RollingRobot, times: Array, Y: Array, tau_of) -> RollingSimulation:
    k = robot.n_wheels
    i0 = _first_rate(robot)
    n = len(times)
    omega, v = np.empty(n), np.empty((n, 2))
    domega, a = np.empty(n), np.empty((n, 2))
    kinetic = np.empty(n)
    for s in range(n):
        dy, acc = _derivative(robot, Y[s], np.asarray(tau_of(times[s]), dtype=float))
        omega[s], v[s] = dy[2], dy[0:2]
        domega[s], a[s] = _platform_acceleration(robot, Y[s, 2], Y[s, i0:i0 + k], acc)
        kinetic[s] = _kinetic(robot, Y[s])
    path = PlatformPath(np.asarray(times, dtype=float), Y[:, 0], Y[:, 1], Y[:, 2], omega, v,
                        domega, a)
    if isinstance(robot, OmniRobot):
        angles, psi, theta3 = Y[:, 3:6], None, None
    else:
        angles, psi, theta3 = Y[:, 4:6], Y[:, 3], Y[:, 6]
    return RollingSimulation(path, Y[:, i0:i0 + k], angles, psi, theta3, kinetic,
                             Y[:, i0 + k], Y[:, i0 + k + 1])
