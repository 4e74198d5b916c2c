"""The worst case over an envelope's velocities and accelerations, at a pose, computed.

At a platform pose the actuator efforts are (docs/ENVELOPE.md, "The math")

    φ(t, ṫ) = A ṫ + b(t),   b(t) = g + L t + Q(t)  (Q quadratic in t)

with t = (v, ω) and ṫ = (a, ω̇) in :data:`~loopdyn.envelope.spec.DOFS` order (for a
mechanism, t the rates of its d independent coordinates: a task frame's masked ones, or
the actuated joints'): A does not depend on the velocity and b not on the acceleration.
Both are read off the inverse dynamics at 1 + 3d + d(d - 1)/2 states per pose
(:func:`samples`; 34 for a platform): φ is exactly affine in ṫ and exactly quadratic
in t, so these differences are exact up to round-off. Every function takes d
coordinates and m actuators from its arguments' shapes.

- Over the acceleration box |ṫ_k| ≤ a_k the extreme of A_i ṫ is at a vertex:
  max = Σ_k |A_ik| a_k, attained at ṫ_k = sign(A_ik) a_k.
- Over the velocity box, b_i is a quadratic of any signature: :func:`box_quadratic`
  finds its maximum and minimum exactly by enumerating the 3^d faces of the box (each
  velocity at its lower bound, its upper bound, or free) and, on each, the stationary
  point of b_i restricted to the face.
- The actuator rates q̇ = T⁻¹ t_M are linear in t: max |q̇_i| = Σ_k |R_ik| v_k at a
  vertex.
"""

from __future__ import annotations

import itertools

import numpy as np

Array = np.ndarray

def pairs(d: int) -> tuple[tuple[int, int], ...]:
    """The pairs of d coordinates, in order."""
    return tuple(itertools.combinations(range(d), 2))


def samples(d: int) -> int:
    """States per pose for d coordinates: rest, d accelerations, ±d velocities, pairs."""
    return 1 + 3 * d + d * (d - 1) // 2


PAIRS = pairs(6)
SAMPLES = samples(6)  # a platform's: zero, six accelerations, ±six velocities, 15 pairs


def design(vel_step: Array, acc_step: Array) -> tuple[Array, Array]:
    """The velocities and accelerations (samples(d), d) evaluated at every pose, in the
    coordinates' order: rest, ``acc_step[k]`` along each acceleration axis,
    ±``vel_step[k]`` along each velocity axis, and ``vel_step[k] e_k + vel_step[l] e_l``
    for each pair."""
    d = len(vel_step)
    vel = np.zeros((samples(d), d))
    acc = np.zeros((samples(d), d))
    acc[1:1 + d] = np.diag(acc_step)
    for k in range(d):
        vel[1 + d + 2 * k, k] = vel_step[k]
        vel[2 + d + 2 * k, k] = -vel_step[k]
    for j, (k, m) in enumerate(pairs(d)):
        vel[1 + 3 * d + j, k] = vel_step[k]
        vel[1 + 3 * d + j, m] = vel_step[m]
    return vel, acc


def split(phi: Array, qd: Array, vel_step: Array, acc_step: Array) -> dict[str, Array]:
    """The efforts' affine and quadratic parts from φ and q̇ (n, samples(d), m) at the
    states of :func:`design` (d coordinates, m actuators).

    Returns:
        ``g`` (n, m) the efforts at rest; ``A`` (n, m, d) [effort per unit of
        acceleration k]; ``l`` (n, m, d) and ``Q`` (n, m, d, d) the linear and quadratic
        parts in the velocity measured in steps (u_k = t_k / vel_step[k]); ``R`` (n, m,
        d) the actuator rates per unit of velocity k.
    """
    d = len(vel_step)
    g = phi[:, 0]
    A = (phi[:, 1:1 + d] - g[:, None]).transpose(0, 2, 1) / acc_step
    # (n, d velocity axes, m actuators)
    plus, minus = phi[:, 1 + d:1 + 3 * d:2], phi[:, 2 + d:1 + 3 * d:2]
    l = ((plus - minus) / 2).transpose(0, 2, 1)
    Q = np.zeros((len(phi), phi.shape[2], d, d))
    diag = ((plus + minus) / 2 - g[:, None]).transpose(0, 2, 1)
    Q[:, :, np.arange(d), np.arange(d)] = diag
    for j, (k, m) in enumerate(pairs(d)):
        Q[:, :, k, m] = Q[:, :, m, k] = (phi[:, 1 + 3 * d + j] - plus[:, k] - plus[:, m]
                                         + g) / 2
    R = ((qd[:, 1 + d:1 + 3 * d:2] - qd[:, 2 + d:1 + 3 * d:2])
         / (2 * vel_step[:, None])).transpose(0, 2, 1)
    return {"g": g, "A": A, "l": l, "Q": Q, "R": R}


def quadratic(Q: Array, l: Array, g: Array, u: Array) -> Array:
    """g + l·u + uᵀQu for stacks Q (..., d, d), l (..., d), g (...), u (..., d)."""
    return g + np.einsum("...i,...i->...", l, u) + np.einsum("...i,...ij,...j->...", u, Q, u)


_FACES: dict[tuple[int, int], list] = {}


def _faces(d: int, code: int) -> list[tuple[Array, Array, Array]]:
    """The faces of the box [-1, 1]^d whose free coordinates are among those of the bit
    mask ``code``: (free (k,), fixed (d - k,), signs (2^(d - k), d - k)) for each set
    of free coordinates, the signs being every choice of bound for the fixed ones."""
    key = (d, code)
    if key not in _FACES:
        among = [i for i in range(d) if code >> i & 1]
        faces = []
        for k in range(len(among) + 1):
            for free in itertools.combinations(among, k):
                fixed = [i for i in range(d) if i not in free]
                signs = np.array(list(itertools.product((-1.0, 1.0), repeat=len(fixed))),
                                 dtype=float).reshape(2 ** len(fixed), len(fixed))
                faces.append((np.array(free, dtype=int), np.array(fixed, dtype=int), signs))
        _FACES[key] = faces
    return _FACES[key]


def _candidates(Q: Array, l: Array, code: int) -> Array:
    """The stationary point of f on each face whose free coordinates are among
    ``code``'s, clipped into the box: (N, d, number of candidates)."""
    N, d = l.shape
    out = []
    for free, fixed, signs in _faces(d, code):
        U = np.empty((N, d, len(signs)))
        U[:, fixed, :] = signs.T[None]
        if len(free):
            QFF = Q[:, free[:, None], free[None, :]]
            rhs = Q[:, free[:, None], fixed[None, :]] @ signs.T + l[:, free, None] / 2
            try:
                P = np.linalg.inv(QFF)
            except np.linalg.LinAlgError:  # some exactly singular: least-squares points
                P = np.linalg.pinv(QFF)
            U[:, free, :] = np.clip(-(P @ rhs), -1.0, 1.0)
        out.append(U)
    return np.concatenate(out, axis=2)


def _box_max(Q: Array, l: Array, g: Array) -> tuple[Array, Array]:
    """Maximum of f(u) = g + l·u + uᵀQu over |u_k| ≤ 1 and a point where it is attained,
    for N quadratics (see :func:`box_quadratic`)."""
    N, d = l.shape
    best, where = np.empty(N), np.zeros((N, d))
    diag = np.diagonal(Q, axis1=1, axis2=2)
    codes = ((diag < 0) * (1 << np.arange(d))).sum(axis=1)  # the concave coordinates
    for code in np.unique(codes):
        idx = np.flatnonzero(codes == code)
        Qc, lc = Q[idx], l[idx]
        U = _candidates(Qc, lc, int(code))
        with np.errstate(invalid="ignore", over="ignore"):
            f = (g[idx, None] + np.einsum("ni,nim->nm", lc, U)
                 + np.einsum("nim,nim->nm", U, Qc @ U))
        i = np.argmax(np.where(np.isnan(f), -np.inf, f), axis=1)
        rows = np.arange(len(idx))
        best[idx], where[idx] = f[rows, i], U[rows, :, i]
    return best, where


def box_quadratic(Q: Array, l: Array, g: Array) -> tuple[Array, Array, Array, Array]:
    """Maximum and minimum of f(u) = g + l·u + uᵀQu over the box |u_k| ≤ 1, for N
    quadratics at once: Q (N, d, d) symmetric, l (N, d), g (N,). Exact: the method is
    a complete enumeration of the candidates.

    The maximum of a continuous function on the box is attained at some point u*.

    1. Where Q_kk ≥ 0, f is convex in u_k (the others held): moving u*_k to the better
       of its two bounds does not lower f, so some maximizer has all those
       coordinates at a bound. Only the other ("concave") coordinates may be free.
    2. That maximizer lies in the relative interior of one face of the box (its free
       coordinates strictly inside their bounds, the others at them), where f
       restricted to the face is stationary: Q_FF u_F = -(l_F / 2 + Q_FG s), s the
       fixed coordinates' bounds. Every face whose free coordinates are concave ones
       is visited and its stationary point taken as a candidate (clipped into the box
       and f evaluated there, so every candidate value is one f takes on the box).
    3. Where Q_FF is singular, its stationary points, if any, form an affine set on
       which f is constant; the set meets the face's boundary, a smaller face of the
       same kind, whose candidate has the same value: skipping singular faces loses
       nothing.

    The largest candidate is the maximum; the minimum is minus the maximum of −f (for
    which the concave coordinates are those with Q_kk > 0). At most 3^d candidates
    (3^d = 729 for the six velocities), fewer the more coordinates are convex.

    Returns:
        (max (N,), argmax (N, d), min (N,), argmin (N, d)).
    """
    if l.shape[1] == 0:
        return g.copy(), np.zeros((len(g), 0)), g.copy(), np.zeros((len(g), 0))
    hi, u_hi = _box_max(Q, l, g)
    lo, u_lo = _box_max(-Q, -l, -g)
    return hi, u_hi, -lo, u_lo


def requirements(parts: dict[str, Array], velocity: Array, acceleration: Array,
                 vel_step: Array) -> dict[str, Array]:
    """Per pose and actuator the largest |effort| over the envelope's velocity and
    acceleration boxes (half-ranges ``velocity``, ``acceleration`` (d,)), where it is
    attained, and the largest |rate|.

    Returns (n poses, m actuators, d coordinates):
        ``effort`` (n, m) max |φ_i|; ``effort_sign`` (n, m) ±1, the sign of φ_i there;
        ``effort_velocity``, ``effort_acceleration`` (n, m, d) the velocity (a point of
        the velocity box, not always a vertex) and the acceleration (a vertex of the
        acceleration box) where it is attained; ``b_max``, ``b_min`` (n, m) the extremes
        of the velocity part b_i(t) (the efforts at zero acceleration); ``rate`` (n, m)
        max |q̇_i| and ``rate_velocity`` (n, m, d) the vertex where it is attained.
    """
    g, A, l, Q, R = (parts[k] for k in ("g", "A", "l", "Q", "R"))
    n, m, d = A.shape
    active = np.flatnonzero(velocity > 0)
    # in the box's own coordinates u_k = t_k / velocity[k]
    s = velocity[active] / vel_step[active]
    Qa = Q[:, :, active][:, :, :, active] * s[:, None] * s[None, :]
    la = l[:, :, active] * s
    hi, u_hi, lo, u_lo = box_quadratic(Qa.reshape(n * m, len(active), len(active)),
                                       la.reshape(n * m, len(active)), g.reshape(n * m))
    hi, lo = hi.reshape(n, m), lo.reshape(n, m)
    u_hi, u_lo = u_hi.reshape(n, m, len(active)), u_lo.reshape(n, m, len(active))
    sign_A = np.where(A >= 0, 1.0, -1.0)
    acc_part = np.abs(A) @ acceleration  # (n, m)
    pos, neg = hi + acc_part, acc_part - lo
    sign = np.where(pos >= neg, 1.0, -1.0)
    v_hi, v_lo = np.zeros((n, m, d)), np.zeros((n, m, d))
    v_hi[:, :, active] = u_hi * velocity[active]
    v_lo[:, :, active] = u_lo * velocity[active]
    vel_at = np.where(sign[..., None] > 0, v_hi, v_lo)
    acc_at = sign[..., None] * sign_A * acceleration + 0.0  # + 0.0: no -0 where a_k = 0
    sign_R = np.where(R >= 0, 1.0, -1.0)
    return {"effort": np.maximum(pos, neg), "effort_sign": sign, "effort_velocity": vel_at,
            "effort_acceleration": acc_at, "b_max": hi, "b_min": lo,
            "b_max_velocity": v_hi, "b_min_velocity": v_lo,
            "rate": np.abs(R) @ velocity, "rate_velocity": sign_R * velocity + 0.0}


def capability(A: Array, b_max: Array, b_min: Array, limit: Array, scale: Array
               ) -> dict[str, Array]:
    """What the effort limits allow: the accelerations ṫ with |A ṫ + b| ≤ φ_max for
    every b_i in [b_min_i, b_max_i] (b at rest: b_min = b_max = the static efforts).

    The set is the polytope of the 2m half-spaces A_i ṫ ≤ φ_i − b_max_i and
    −A_i ṫ ≤ φ_i + b_min_i (m actuators; A (n, m, d)). Measured in ``scale`` units
    (x_k = ṫ_k / scale[k]):

    - ``ball`` (n,): the radius of the largest ball about ṫ = 0 inside it, the smallest
      distance from 0 to the 2m planes: min_i min(φ_i − b_max_i, φ_i + b_min_i) /
      ‖A_i diag(scale)‖₂ (negative when 0 itself is outside: the actuators cannot even
      hold the platform there);
    - ``box`` (n,): the largest s such that every |x_k| ≤ s is inside: the same with the
      1-norm; s ≥ 1 means the whole acceleration box of half-ranges ``scale`` is;
    - ``axis_max``, ``axis_min`` (n, d): along each axis alone (ṫ = s e_k), the largest
      and smallest s in SI units (a one-variable linear programme: the ratio test);
      NaN where no such acceleration is allowed;
    - ``ball_actuator`` (n,), ``ball_side`` (n,): the actuator whose plane is the
      nearest and on which side (+1: at +φ_max, −1: at −φ_max).
    """
    up = limit - b_max  # A_i ṫ ≤ up_i
    down = limit + b_min  # −A_i ṫ ≤ down_i
    As = A * scale
    m2 = 2 * A.shape[1]
    margin = np.stack([up, down], axis=-1)  # (n, m, 2)
    norm2 = np.linalg.norm(As, axis=-1)[..., None]
    norm1 = np.abs(As).sum(axis=-1)[..., None]
    with np.errstate(divide="ignore", invalid="ignore"):
        d2 = np.where(norm2 > 0, margin / norm2, np.where(margin >= 0, np.inf, -np.inf))
        d1 = np.where(norm1 > 0, margin / norm1, np.where(margin >= 0, np.inf, -np.inf))
    flat = d2.reshape(len(A), m2)
    k = np.argmin(flat, axis=1)
    out = {"ball": flat.min(axis=1, initial=np.inf),
           "box": d1.reshape(len(A), m2).min(axis=1, initial=np.inf),
           "ball_actuator": k // 2, "ball_side": np.where(k % 2 == 0, 1.0, -1.0)}
    # one variable s along axis k: c_j s <= d_j for the 2m planes
    c = np.concatenate([A, -A], axis=1)  # (n, 2m, d)
    d = np.concatenate([up, down], axis=1)[..., None]  # (n, 2m, 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = d / c
    s_max = np.where(c > 0, ratio, np.inf).min(axis=1)
    s_min = np.where(c < 0, ratio, -np.inf).max(axis=1)
    feasible = (s_min <= s_max) & np.all((c != 0) | (d >= 0), axis=1)
    out["axis_max"] = np.where(feasible, s_max, np.nan)
    out["axis_min"] = np.where(feasible, s_min, np.nan)
    return out


def axis_extreme_lp(A: Array, b_max: Array, b_min: Array, limit: Array, k: int,
                    sense: float) -> float | None:
    """The largest (``sense`` = 1) or smallest (−1) acceleration along axis k alone at
    one pose, by linear programming (scipy's HiGHS): the check of :func:`capability`'s
    ratio test. None when infeasible. A (m, d), the others (m,)."""
    from scipy.optimize import linprog

    col = A[:, k:k + 1]
    res = linprog([-sense], A_ub=np.vstack([col, -col]),
                  b_ub=np.concatenate([limit - b_max, limit + b_min]),
                  bounds=[(None, None)], method="highs")
    return float(res.x[0]) if res.status == 0 else None


def ball_lp(A: Array, b_max: Array, b_min: Array, limit: Array, scale: Array
            ) -> float | None:
    """The largest ball about 0 in the polytope by linear programming (maximise r with
    a_j·x + r ‖a_j‖ ≤ d_j and x = 0 fixed): the check of :func:`capability`'s closed
    form. A (m, d), the others (m,)."""
    from scipy.optimize import linprog

    As = A * scale
    rows = np.vstack([As, -As])
    d = np.concatenate([limit - b_max, limit + b_min])
    res = linprog([-1.0], A_ub=np.linalg.norm(rows, axis=1)[:, None], b_ub=d,
                  bounds=[(None, None)], method="highs")
    return float(res.x[0]) if res.status == 0 else None
