"""Time-optimal retiming of a geometric path within the actuators' ratings (TOPP-RA).

A path u(s), s ∈ [0, 1], of a mechanism's independent coordinates (its actuated joints,
or its task frame's pose) is traversed in the least time such that every actuator's
joint-side effort gear_i φ_i stays within its rating and its rate within its rate
rating, from rest to rest (or given path speeds at the ends). Along the path, with
u̇ = u' ṡ and ü = u' s̈ + u'' ṡ², the efforts are exactly

    φ(s) = a(s) s̈ + b(s) ṡ² + c(s) + d(s) ṡ,

a the inertia along the path, b the velocity products, c gravity (and springs), d the
joints' damping (Eq. 12.31 is affine in the accelerations and quadratic in the rates,
the damping linear): four runs of the compiled engine over all the grid points give
them, φ(u, 0, 0) = c, φ(u, 0, u') = a + c, φ(u, ±u', u'') = b + c ± d. The joints'
Coulomb friction adds, once the path moves forward, the efforts e(s) that overcome it
in the sense each joint then moves (constant in ṡ); as ``loopdyn inverse`` smooths it
to nothing at rest, the ratings are kept both with c and with c + e (held still the
check of c alone stays). For a pose task
the orientation's rates are the angular velocity, ω = E(r) r' ṡ, and ω̇ = E r' s̈ + (E r''
+ Ė r') ṡ². TOPP-RA (the ``toppra`` package) then finds the fastest ṡ(s) on the grid,
x = ṡ² and s̈ its unknowns, against a b c; the damping's d ṡ, linear in ṡ, is taken in
by iterating: c + d ṡ with the previous ṡ, until ṡ stops changing. The actuators'
rates, θ' ṡ (θ' from the same run), bound x from above.

The motion sampled at the rate is checked by the engine's inverse dynamics of its
samples, and the grid refined where a sample passes a rating (:func:`retime`). Idle
modes that move by their own dynamics (damped, sprung or coupled: their efforts depend
on the motion's history, not on the path's state) are refused.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError, LoopdynError
from .spatial import Array, euler_rate_matrix, euler_rate_matrix_dot

ITERATIONS = 12  # at most, for the damping's term
SETTLED = 1e-9  # ṡ's largest relative change that ends the iteration


@dataclass(frozen=True)
class Retimed:
    """The path's fastest traversal: grid ``s`` (N,), its speeds ``sd`` (N,) [1/s] and
    times ``t_s`` (N,) [s]; ``duration`` [s]; sampled at a rate: ``t`` (n,), the
    coordinates ``u``, their rates ``ud`` and accelerations ``udd`` (n, n_u; for a pose
    task the translation's then ω and ω̇, world axes, as the trajectory files have
    them)."""

    s: Array
    sd: Array
    t_s: Array
    duration: float
    t: Array
    u: Array
    ud: Array
    udd: Array
    s_t: Array  # the path parameter at each sample
    coefficients: tuple | None = None  # (grid, (a, b, c, d, θ')) the solve used


def _rates(mech, p: Array, dp: Array, ddp: Array) -> tuple[Array, Array, Array]:
    """(a_u (N, n_u), b_u (N, n_u), v_u (N, n_u)): the coordinates' accelerations are
    a_u s̈ + b_u ṡ², their rates v_u ṡ, in the form the engine takes (a pose task's
    orientation as ω)."""
    rows = None if mech.task is None else list(mech.task_rows)
    if rows is None or not any(r >= 3 for r in rows):
        return dp, ddp, dp
    if rows != [0, 1, 2, 3, 4, 5]:
        raise InputError(None, "--task", "retime takes a task of every coordinate "
                         "(xyzrpy) or of translations only; this mask mixes rotations")
    a, b, v = dp.copy(), ddp.copy(), dp.copy()
    for i in range(len(p)):
        E = euler_rate_matrix(p[i, 3:])
        Ed = euler_rate_matrix_dot(p[i, 3:], dp[i, 3:])
        v[i, 3:] = a[i, 3:] = E @ dp[i, 3:]
        b[i, 3:] = E @ ddp[i, 3:] + Ed @ dp[i, 3:]
    return a, b, v


def coefficients(asm, s: Array, p: Array, dp: Array, ddp: Array, wrench=None
                 ) -> tuple[Array, Array, Array, Array, Array, Array]:
    """(a, b, c, d, θ', e) (each (N, n_a)) of the efforts along the path at its grid
    points (module docstring): actuator-side efforts, θ' the actuated joints' rates per
    unit ṡ, e the efforts that overcome the joints' Coulomb friction moving forward
    along the path (the friction's full value in the sense each joint moves: what
    ``loopdyn inverse`` adds, :func:`loopdyn.limits.mechanism_friction`, once the
    joints move faster than its smoothing width; zeros without friction).

    Raises:
        LoopdynError: The engine's errors along the path (a point out of reach, …), or
            idle modes that move by their own dynamics.
    """
    from .mechanism.fast import integrated_idle, inverse_trajectory_fast
    from .mechanism.kinematics import Scratch

    mech = asm.mech
    if integrated_idle(mech, Scratch.of(mech), asm.q_home):
        raise LoopdynError(f"{mech.source}: its idle modes move by their own dynamics "
                           "(damped, sprung or coupled to the motion: the efforts then "
                           "depend on the motion's history, not on the path's state), "
                           "which retime cannot take; lock the passive joints that move "
                           "them (--lock)")
    a_u, b_u, v_u = _rates(mech, p, dp, ddp)
    zero = np.zeros_like(p)

    def run(ud, udd):
        return inverse_trajectory_fast(mech, s, p, ud, udd, q_start=asm.q_home,
                                       wrench=wrench, idle="passive", idle_rtol=None,
                                       max_condition=None)

    rest = run(zero, zero)
    c = rest.phi
    a = run(zero, a_u).phi - c
    fwd, back = run(v_u, b_u), run(-v_u, b_u)
    b = 0.5 * (fwd.phi + back.phi) - c
    d = 0.5 * (fwd.phi - back.phi)
    theta = fwd.v[:, mech.act_v]
    from .limits import mechanism_friction

    e = mechanism_friction(mech, fwd.q, fwd.v, width=1e-12)
    return a, b, c, d, theta, np.zeros_like(c) if e is None else e


def retime(asm, u: Array, *, s: Array | None = None, rate: float = 100.0,
           sd_start: float = 0.0, sd_end: float = 0.0, wrench=None,
           max_rates: Array | None = None, max_accelerations: Array | None = None,
           speeds: tuple[float, float] | None = None) -> Retimed:
    """The fastest traversal of the path through the samples ``u`` (N, n_u) of the
    independent coordinates (at path parameters ``s``, default the chord length: the
    samples' times, if any, are not used, so that a path given at rest at its ends
    keeps a parameter rate) within the ratings of ``asm``'s actuators
    (joint side: the model's effort and rate limits, ``--rating``'s), sampled at
    ``rate`` [Hz]. ``max_rates``, ``max_accelerations`` (n_u,): bounds on the
    coordinates' own rates and accelerations (inf: none; a pose's orientation as ω and
    ω̇, world axes), kept as the ratings are. ``sd_start``, ``sd_end``: the path
    parameter's rates at the ends (s runs from 0 to 1); ``speeds``: instead, the path's
    speeds at its ends in the units of ``s`` per second (by default the chord length,
    ‖Δu‖ summed: m/s for joints in m, rad/s in rad, a pose's mixing them).

    Raises:
        InputError: Fewer than three points, parameters that do not increase, no rating.
        LoopdynError: The path cannot be traversed (a point past a rating at rest, the
            engine's errors).
    """
    from scipy.interpolate import CubicSpline

    mech = asm.mech
    u = np.asarray(u, dtype=float)
    if u.ndim != 2 or len(u) < 3:
        raise InputError(None, "path", "needs three points or more (rows of coordinates)")
    if s is None:  # the chord length: a parameter whose rate never vanishes on the way
        step = np.linalg.norm(np.diff(u, axis=0), axis=1)
        if not np.all(step > 0):
            k = int(np.argmin(step))
            raise InputError(None, "path", f"points {k + 1} and {k + 2} are the same: a "
                             "path's points must differ")
        u = _spaced(u, CROWDED * float(step.sum()))
        if len(u) < 3:
            raise InputError(None, "path", "needs three points or more that are apart")
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(u, axis=0), axis=1))])
    s = np.asarray(s, dtype=float)
    if s.shape != (len(u),) or not np.all(np.diff(s) > 0):
        raise InputError(None, "path", "its parameters must increase")
    length = float(s[-1] - s[0])
    if speeds is not None:
        start, end = (float(x) for x in speeds)
        if not (start >= 0 and end >= 0 and np.isfinite(start) and np.isfinite(end)):
            raise InputError(None, "speeds", "the path's speeds at its ends must be finite "
                             "and not negative")
        sd_start, sd_end = start / length, end / length
    s = (s - s[0]) / length
    spline = CubicSpline(s, u, bc_type="not-a-knot")
    ratings = _ratings(mech, u.shape[1], max_rates, max_accelerations)
    # the grid: the path's points, and evenly in s between them up to GRID points (the
    # efforts between two grid points are checked at the ends only)
    grid = np.union1d(s, np.linspace(0.0, 1.0, max(GRID - len(s), 0)))
    base_grid, out = grid, None
    for _ in range(ALIGN):  # the samples on grid points: the ratings then hold, and are
        # reached where a bound is active, at the samples themselves
        out = _parameterize(asm, spline, grid, ratings, rate, sd_start, sd_end, wrench, out)
        grid = _merged(base_grid, out.s_t)
    for _ in range(REFINE):
        out = _parameterize(asm, spline, grid, ratings, rate, sd_start, sd_end, wrench, out)
        over = _over(asm, out, ratings, wrench)
        if not over.size:
            return out
        # the ratings hold at the grid points: halve the intervals the samples past them
        # fall in, and their neighbours
        k = np.unique(np.clip(np.searchsorted(grid, over) - 1, 0, len(grid) - 2))
        k = np.unique(np.concatenate([k - 1, k, k + 1]).clip(0, len(grid) - 2))
        grid = np.union1d(grid, 0.5 * (grid[k] + grid[k + 1]))
    return _slowed(asm, out, ratings, wrench)


REFINE = 6  # grid refinements at most, where the sampled motion passes a rating
CROWDED = 1e-4  # path points nearer than this × the chord length to the last one kept:
# left out (a trajectory sampled from rest crowds its ends with points whose directions
# rounding sets, which a spline through them turns into a huge curvature)


def _spaced(u: Array, gap: float) -> Array:
    """The path's points, each at least ``gap`` from the one kept before it (the last
    point kept in place of the one before it if those two are nearer)."""
    keep = [0]
    for i in range(1, len(u)):
        if np.linalg.norm(u[i] - u[keep[-1]]) >= gap:
            keep.append(i)
    if keep[-1] != len(u) - 1:
        if len(keep) > 1:
            keep[-1] = len(u) - 1
        else:
            keep.append(len(u) - 1)
    return u[keep]
ALIGN = 1  # solves that move grid points onto the previous solve's samples


def _merged(grid: Array, extra: Array) -> Array:
    """The grid with the points ``extra`` (clipped inside, those nearer than 1e-9 to a
    point of the grid left out: TOPP-RA needs distinct points)."""
    extra = np.clip(np.asarray(extra, dtype=float), 0.0, 1.0)
    k = np.clip(np.searchsorted(grid, extra), 1, len(grid) - 1)
    near = np.minimum(np.abs(grid[k] - extra), np.abs(grid[k - 1] - extra)) < 1e-9
    return np.union1d(grid, extra[~near])
GRID = 2000  # grid points at least


def _ratings(mech, n_u: int, max_rates: Array | None = None,
             max_accelerations: Array | None = None):
    """(F, g, effort rating, lower rating, rate rating, rated, the coordinates' rate
    bounds, their acceleration bounds) of the actuators, joint side (F v ≤ g on the
    actuator-side efforts v), and of the ``n_u`` coordinates (inf: none)."""
    from .limits import mechanism_negative_ratings, mechanism_ratings

    effort, speed = mechanism_ratings(mech)
    gear = np.asarray(mech.gear, dtype=float)
    neg = mechanism_negative_ratings(mech)
    neg = np.full(len(gear), np.nan) if neg is None else np.abs(neg)
    lower = np.where(np.isfinite(neg), neg, effort)
    rated = np.isfinite(effort) & (effort > 0) & (effort < 1e300)
    if not rated.any():
        raise InputError(None, "--rating", f"{mech.source}: no actuator has an effort "
                         "rating to retime against: give --rating NAME=EFFORT[:VELOCITY]")
    both = np.concatenate([rated, rated])
    F = np.vstack([np.diag(gear), -np.diag(gear)])[both]
    g = np.concatenate([effort, lower])[both]
    speed = np.where(np.isfinite(speed) & (speed > 0) & (speed < 1e300), speed, np.inf)
    bounds = []
    for what, x in (("max_rates", max_rates), ("max_accelerations", max_accelerations)):
        x = np.full(n_u, np.inf) if x is None else np.asarray(x, dtype=float)
        if x.shape != (n_u,) or not np.all(x > 0):
            raise InputError(None, what, f"expected {n_u} positive bounds, one per "
                             "coordinate (inf: none)")
        bounds.append(x)
    return (F, g, effort, lower, speed, rated, *bounds)


def _grid_coefficients(asm, spline, s: Array, wrench, previous: Retimed | None):
    """:func:`coefficients` at the grid points ``s``: those of ``previous``'s grid
    reused (kept on it), the engine run on the new points alone (in order along the
    path, from home; all of them again if that run fails)."""
    old = None if previous is None else getattr(previous, "coefficients", None)
    if old is not None:
        s_old, values = old
        k = np.searchsorted(s_old, s).clip(0, len(s_old) - 1)
        known = np.abs(s_old[k] - s) <= 1e-15
        new = s[~known]
        try:
            fresh = coefficients(asm, new, spline(new), spline(new, 1), spline(new, 2),
                                 wrench) if len(new) else None
        except LoopdynError:
            fresh = None
        if fresh is not None or not len(new):
            out = []
            for j, v in enumerate(values):
                x = np.empty((len(s),) + v.shape[1:])
                x[known] = v[k[known]]
                if len(new):
                    x[~known] = fresh[j]
                out.append(x)
            return tuple(out)
    return coefficients(asm, s, spline(s), spline(s, 1), spline(s, 2), wrench)


def _parameterize(asm, spline, s: Array, ratings, rate: float, sd_start: float,
                  sd_end: float, wrench, previous: Retimed | None = None) -> Retimed:
    """TOPP-RA on the grid ``s`` (module docstring), the motion sampled at ``rate``;
    the damping's iteration starts from ``previous``'s speeds if given."""
    import toppra

    mech = asm.mech
    F, g, _, _, speed, _, max_rates, max_acc = ratings
    p, dp, ddp = spline(s), spline(s, 1), spline(s, 2)
    a, b, c, d, theta, e = _grid_coefficients(asm, spline, s, wrench, previous)
    computed = (a, b, c, d, theta, e)  # the acceleration bounds extend a b c d below
    a_u, b_u, v_u = _rates(mech, p, dp, ddp)
    past = (F @ c.T).T > g[None, :]  # held still (gravity, springs) past a rating
    if past.any():
        i, r = np.argwhere(past)[0]
        k = int(np.flatnonzero(np.abs(F[r]) > 0)[0])
        raise LoopdynError(f"{mech.source}: held still at s = {s[i]:.4g} of the path, "
                           f"'{mech.actuated[k]}' needs {abs(c[i, k] * mech.gear[k]):.4g} "
                           f"(joint side), past its rating {g[r]:.4g}: no traversal keeps "
                           "the ratings")
    with np.errstate(divide="ignore"):
        xmax = np.min((speed[None, :] / np.abs(theta)) ** 2, axis=1)
        xmax = np.minimum(xmax, np.min((max_rates[None, :] / np.abs(v_u)) ** 2, axis=1))
    # the coordinates' accelerations a_u s̈ + b_u ṡ² as more rows of the constraint
    bound = np.isfinite(max_acc)
    if bound.any():
        m = F.shape[1]
        k = int(bound.sum())
        F = np.block([[F, np.zeros((len(F), k))],
                      [np.zeros((k, m)), np.eye(k)], [np.zeros((k, m)), -np.eye(k)]])
        g = np.concatenate([g, max_acc[bound], max_acc[bound]])
        a = np.hstack([a, a_u[:, bound]])
        b = np.hstack([b, b_u[:, bound]])
        c = np.hstack([c, np.zeros((len(s), k))])
        d = np.hstack([d, np.zeros((len(s), k))])
    if np.any(e):  # the friction anywhere from none (at rest, where inverse's smoothed
        # friction vanishes) to its full value (moving): both ends of it kept
        m = F.shape[1]
        F = np.block([[F, np.zeros_like(F)], [np.zeros_like(F), F]])
        g = np.concatenate([g, g])
        a, b, d = (np.hstack([x, x]) for x in (a, b, d))
        c = np.hstack([c, c + np.hstack([e, np.zeros((len(s), m - e.shape[1]))])])
    # ṡ² is linear in s between two grid points: bounded by both ends' bounds there
    xmax = np.minimum(xmax, np.minimum(np.r_[xmax[1:], np.inf], np.r_[np.inf, xmax[:-1]]))
    path = toppra.SplineInterpolator(s, p)
    sd = np.zeros(len(s)) if previous is None else np.interp(s, previous.s, previous.sd)
    for _ in range(ITERATIONS):
        constraint = _constraint(a, b, c + d * sd[:, None], F, g, xmax)
        algo = toppra.algorithm.TOPPRA([constraint], path, gridpoints=s,
                                       solver_wrapper="seidel")
        new = algo.compute_parameterization(sd_start, sd_end)[1]
        if new is None or not np.all(np.isfinite(new)):
            raise LoopdynError(f"{mech.source}: no traversal of the path stays within the "
                               "ratings (a point past a rating at rest, or the path's "
                               "start or end speed too high)")
        new = np.maximum(np.asarray(new, dtype=float), 0.0)
        done = np.abs(new - sd).max() <= SETTLED * max(new.max(), 1e-300)
        sd = new
        if done or not np.any(d):
            break
    # times: over each grid interval s̈ is constant, ṡ² linear in s
    ds = np.diff(s)
    t_s = np.concatenate([[0.0], np.cumsum(2 * ds / np.maximum(sd[:-1] + sd[1:], 1e-300))])
    duration = float(t_s[-1])
    t = np.arange(0.0, duration, 1.0 / rate)
    t = np.append(t, duration) if duration - t[-1] > 1e-9 / rate else t
    i = np.clip(np.searchsorted(t_s, t, side="right") - 1, 0, len(s) - 2)
    accel = (sd[1:] ** 2 - sd[:-1] ** 2) / (2 * ds)  # s̈ on each interval
    tau = t - t_s[i]
    s_t = np.clip(s[i] + sd[i] * tau + 0.5 * accel[i] * tau**2, 0.0, 1.0)
    sd_t = np.maximum(sd[i] + accel[i] * tau, 0.0)
    q = spline(s_t)
    a_u, b_u, v_u = _rates(mech, q, spline(s_t, 1), spline(s_t, 2))
    return Retimed(s, sd, t_s, duration, t, q, v_u * sd_t[:, None],
                   a_u * accel[i][:, None] + b_u * sd_t[:, None] ** 2, s_t,
                   (s, computed))


def _fractions(asm, out: Retimed, ratings, wrench) -> tuple[Array, Array]:
    """Per sample of the motion the largest |effort| / rating and |rate| / rating, from
    the engine's inverse dynamics of the samples (what ``loopdyn inverse`` computes)."""
    from .mechanism.fast import inverse_trajectory_fast

    mech = asm.mech
    _, _, effort, lower, speed, rated, max_rates, max_acc = ratings
    from .limits import mechanism_friction

    res = inverse_trajectory_fast(mech, out.t, out.u, out.ud, out.udd, q_start=asm.q_home,
                                  wrench=wrench, idle="passive", idle_rtol=None)
    friction = mechanism_friction(mech, res.q, res.v)  # as inverse adds it
    f = (res.phi if friction is None else res.phi + friction) * mech.gear
    bound = np.where(f >= 0, effort, lower)
    frac = np.where(rated[None, :], np.abs(f) / bound, 0.0).max(axis=1)
    rates = (np.abs(res.v[:, mech.act_v]) / speed[None, :]).max(axis=1)
    # the coordinates' own bounds count as rates do
    rates = np.maximum(rates, (np.abs(out.ud) / max_rates[None, :]).max(axis=1))
    rates = np.maximum(rates, (np.abs(out.udd) / max_acc[None, :]).max(axis=1))
    return frac, rates


def _over(asm, out: Retimed, ratings, wrench) -> Array:
    """The path parameters of the samples past a rating by more than 1e-6 relative."""
    frac, rates = _fractions(asm, out, ratings, wrench)
    return out.s_t[(frac > 1 + 1e-6) | (rates > 1 + 1e-6)]


def _slowed(asm, out: Retimed, ratings, wrench) -> Retimed:
    """The motion slowed uniformly by the least factor k ≥ 1 that brings its samples
    within the ratings (rates scale by 1/k, the inertial and velocity terms by 1/k²,
    gravity not): what is left past them after the grid's refinement."""
    frac, rates = _fractions(asm, out, ratings, wrench)
    k = max(1.0, float(rates.max()), float(np.sqrt(max(frac.max(), 1.0))) * (1 + 1e-6))
    return Retimed(out.s, out.sd / k, out.t_s * k, out.duration * k, out.t * k, out.u,
                   out.ud / k, out.udd / k**2, out.s_t, out.coefficients)


def _constraint(a: Array, b: Array, c: Array, F: Array, g: Array, xmax: Array):
    """TOPP-RA's canonical linear constraint a s̈ + b ṡ² + c = v, F v ≤ g, with the
    coefficients computed by loopdyn at the grid points (and a bound on ṡ²), in
    TOPP-RA's interpolation scheme: each interval's s̈ checked at both its ends (no
    effort past its rating where s̈ switches)."""
    import toppra
    from toppra.constraint.linear_constraint import canlinear_colloc_to_interpolate

    class Constraint(toppra.constraint.LinearConstraint):
        def __init__(self) -> None:
            super().__init__()
            self.identical = True
            self.set_discretization_type(toppra.constraint.DiscretizationType.Interpolation)

        def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
            xb = np.column_stack([np.zeros(len(gridpoints)),
                                  np.where(np.isfinite(xmax), xmax, 1e12)])
            ai, bi, ci, Fi, gi, _, _ = canlinear_colloc_to_interpolate(
                a, b, c, F, g, None, None, gridpoints, identical=True)
            return ai, bi, ci, Fi, gi, None, xb

    return Constraint()
