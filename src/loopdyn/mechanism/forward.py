"""Forward dynamics of a mechanism and its simulation (Eq. 12.32 in the general form of
Sect. 12.2).

Forward dynamics. At an assembled state (q, v with K v = 0) the tree accelerations v̇
that actuator efforts φ produce satisfy the closures differentiated, K v̇ = −k̇ (k̇ the
drift K̇ v), and the equations of motion projected on the admissible motions, where
the closure forces do no work. With N an orthonormal basis of ker K (every admissible
motion, the idle modes included: they are passive) and a_p the least-norm solution of
K a_p = −k̇, v̇ = N z̈ + a_p and

    (Nᵀ M N) z̈ = Nᵀ (S φ − RNEA(q, v, 0) − c v − M a_p),

M the tree's mass matrix plus the armature, c the viscous damping (Eq. 12.32b with
M⁻¹ taken on ker K). As in the inverse dynamics (:mod:`loopdyn.mechanism.dynamics`),
an idle mode lighter than ``MASSLESS`` times the heaviest diagonal entry of M is held:
it takes no acceleration (N is replaced by a basis of ker K orthogonal to it), so that
the inverse and the forward dynamics are each other's inverse, and Nᵀ M N stays
positive definite.

Simulation. The state is the tree's configuration q and velocity v. So that every
joint type (quaternions of ball and free joints included) is integrated the same way,
the integrators see the state in a chart centred on the configuration at the start of
the step: y = (δ, v) with q = q_c ⊕ δ (``pin.integrate``) and δ̇ = J(δ)⁻¹ v (J =
``pin.dIntegrate`` with respect to δ), v̇ from the forward dynamics. After every
accepted step the loops are closed again and the chart is re-centred:

* q is projected onto the closure manifold by Newton on the closure residual with the
  least-norm correction (:func:`loopdyn.mechanism.kinematics.solve_positions`, to
  1e-12 m or rad);
* v is projected onto ker K at the projected q in the kinetic-energy metric: the
  admissible velocity nearest to v in ‖·‖_M (v' = N (NᵀWN)⁻¹ NᵀW v, W = M plus a
  ``MASSLESS`` fraction of its largest diagonal entry so that a massless idle mode keeps
  its rate). To first order this correction does not change the kinetic energy.

The integrator then restarts from the projected state (δ = 0) with the step size it
had proposed (scipy's public ``first_step``: no solver internals are touched; the
Runge-Kutta methods keep no other memory of the run, so they take the same steps as
without restarts). Radau is given a Jacobian by forward differences that is kept
across restarts (refreshed every ten steps, or after a step shorter than proposed).
Since δ is 0 at the start of each step, its absolute tolerance is rtol × |q| of the
centre (as if q itself were integrated). The outputs are read from the steps' dense
output and projected the same way, so every output is closed (to 1e-12 where round-off
allows). This is what keeps the residual at round-off: without the projection the
integrator's error in the constrained directions would accumulate as a drift.

Efforts between samples, the integrators (``dop853``, ``rk45``, ``radau``, or the
fixed-step ``rk4``), the step budgets and ``MAX_SPEED`` are those of
:mod:`loopdyn.simulation`. Events stop the run at the time they occur (located by
bisection on the step's dense output), the result kept up to there with the event in
``stopped``:

* a one-dof joint of the tree reaches its position limit (the Pinocchio model's, where
  finite; an empty range, lower = upper, is none):
  :class:`~loopdyn.errors.JointLimitError`;
* the actuated joints no longer determine the motion: the scaled condition number κ
  of their twist-shaping map T (the measure of :mod:`loopdyn.mechanism.conditioning`,
  the one ``inverse`` refuses by) reaches ``max_condition``, or a step crosses a
  singularity (σ_r small only for an instant inside it: seen by the sign of a
  determinant that is continuous along the step, see ``_Run._rank``), or the closures
  change rank (the mobility changes): :class:`~loopdyn.errors.SingularConfigurationError`;
* divergence: a tree rate beyond ``MAX_SPEED``, a state that is not finite, loops that
  cannot be closed again, or more steps than the budget:
  :class:`~loopdyn.errors.TrajectoryError`.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..defaults import DEFAULT_MAX_CONDITION
from ..errors import (
    InputError,
    JointLimitError,
    LoopdynError,
    SingularConfigurationError,
    TrajectoryError,
)
from ..spatial import Array
from .dynamics import MASSLESS, external_forces
from .kinematics import (
    CLOSE_TOL,
    RANK_TOL,
    Scratch,
    assemble,
    constraint_jacobian,
    coordinates,
    drift,
    joint_values,
    null_basis,
    residual,
    shaping,
    solve_positions,
)
from .conditioning import Conditioning
from .model import Mechanism, position_limits

if TYPE_CHECKING:
    from ..simulation import EffortSamples

REPROJECT_TOL = 1e-9  # [m, rad] a step whose loops cannot be closed to this has diverged
CROSSED = -50.0  # the log conditioning margin of a state past a singularity


# --- forward dynamics at one state ---------------------------------------------------------
@dataclass(frozen=True)
class ForwardSample:
    """The forward dynamics at one state.

    ``vdot`` (nv,) the tree accelerations; ``particular`` the least-norm a_p with
    K a_p = −k̇; ``basis`` (nv, d') the admissible accelerations' orthonormal basis used
    (ker K less the held massless idle modes) and ``zddot`` (d',) the accelerations
    along it (v̇ = basis z̈ + a_p); ``closure_force`` (nv,) the generalized force the
    closures exert on the tree, M v̇ + RNEA(q, v, 0) + c v − S φ (in the row space of
    K); ``held`` the number of massless idle modes held.
    """

    vdot: Array
    particular: Array
    basis: Array
    zddot: Array
    closure_force: Array
    held: int


def mass_matrix(mech: Mechanism, s: Scratch, q: Array) -> Array:
    """M (nv, nv) at q: the tree's joint-space inertia plus the armature (the lower
    triangle copied from the upper one, which is what CRBA fills)."""
    M = np.array(pin.crba(mech.model, s.data, q))
    low, diag = _indices(mech.nv)
    M[low] = M.T[low]
    M[diag] += mech.armature
    return M


@functools.lru_cache(maxsize=16)
def _indices(n: int) -> tuple[tuple[Array, Array], tuple[Array, Array]]:
    """The strict lower triangle's and the diagonal's indices of an n × n matrix."""
    return np.tril_indices(n, -1), np.diag_indices(n)


def _closure_split(K: Array, nv: int) -> tuple[Array, Array, Array, Array]:
    """One SVD of K: (N an orthonormal basis of ker K, and the factors (W_r, σ_r, V_r) of
    its pseudo-inverse K⁺ = V_r σ_r⁻¹ W_rᵀ), with the rank as in
    :func:`loopdyn.mechanism.kinematics.null_basis`."""
    if K.shape[0] == 0:
        return np.eye(nv), np.zeros((0, 0)), np.zeros(0), np.zeros((nv, 0))
    W, sv, Vt = np.linalg.svd(K)
    rank = int(np.sum(sv > RANK_TOL * max(sv[0], 1e-300)))
    return Vt[rank:].T, W[:, :rank], sv[:rank], Vt[:rank].T


def _held_basis(mech: Mechanism, s: Scratch, q: Array, N: Array, M: Array
                ) -> tuple[Array, int]:
    """(basis of ker K less its massless idle modes, how many are held)."""
    Ni = shaping(mech, s, q).idle
    if not Ni.shape[1]:
        return N, 0
    lam, E = np.linalg.eigh(Ni.T @ M @ Ni)
    light = lam <= MASSLESS * max(float(np.diag(M).max()), 1e-300)
    if not light.any():
        return N, 0
    held = Ni @ E[:, light]  # orthonormal: Ni is, E is orthogonal
    comp, _ = null_basis((N.T @ held).T, N.shape[1])
    return N @ comp, int(light.sum())


def forward_sample(mech: Mechanism, s: Scratch, q: Array, v: Array, phi: Array,
                   wrench: tuple[int, Array] | None = None) -> ForwardSample:
    """The tree accelerations that efforts ``phi`` (n_a,) produce at an assembled state
    (q, v with K v = 0): see the module docstring. ``wrench``: a constant external
    wrench (frame, w) (:func:`loopdyn.mechanism.dynamics.external_forces`).

    Raises:
        LoopdynError: The mass matrix is singular on the admissible motions (a massless
            motion that is not an idle mode).
    """
    model, data = mech.model, s.data
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    loads = 0.0 if wrench is None else external_forces(mech, s, q, wrench)
    K = constraint_jacobian(mech, s, q)
    N, W_r, sv_r, V_r = _closure_split(K, model.nv)
    a_p = -V_r @ ((W_r.T @ drift(mech, s, q, v)) / sv_r) if K.shape[0] else np.zeros(model.nv)
    M = mass_matrix(mech, s, q)
    nle = pin.nonLinearEffects(model, data, q, v)  # RNEA(q, v, 0): Coriolis and gravity
    free = mech.S @ np.asarray(phi, dtype=float) - nle - mech.damping * v + loads
    basis, held = N, 0
    lam, E = np.linalg.eigh(N.T @ M @ N)
    light = MASSLESS * max(float(np.diag(M).max()), 1e-300)
    if lam.size and lam[0] <= light:  # a light motion: held if it is an idle mode
        basis, held = _held_basis(mech, s, q, N, M)
        lam, E = np.linalg.eigh(basis.T @ M @ basis)
        if lam.size and not lam[0] > light * 1e-6:
            raise LoopdynError(f"{mech.source}: the mass matrix is singular on the "
                               "admissible motions (a massless motion that is not an idle "
                               "mode)")
    zddot = E @ ((E.T @ (basis.T @ (free - M @ a_p))) / lam)
    vdot = basis @ zddot + a_p
    return ForwardSample(vdot, a_p, basis, zddot, M @ vdot - free, held)


def project_state(mech: Mechanism, s: Scratch, q: Array, v: Array, *,
                  tol: float = CLOSE_TOL) -> tuple[Array, Array, float]:
    """(q', v', closure residual): q closed by the least-norm Newton steps, v the
    admissible velocity nearest in the kinetic-energy metric (see the module
    docstring). The caller decides whether the residual is small enough."""
    model = mech.model
    q1, err, _ = solve_positions(mech, s, q, None, tol=tol, max_iter=20)
    q1 = pin.normalize(model, q1)
    K = constraint_jacobian(mech, s, q1)
    if not K.shape[0]:
        return q1, np.array(v, dtype=float), err
    N, _ = null_basis(K, model.nv)
    M = mass_matrix(mech, s, q1)
    W = M + MASSLESS * max(float(np.diag(M).max()), 1e-300) * np.eye(model.nv)
    WN = W @ N
    v1 = N @ np.linalg.solve(N.T @ WN, WN.T @ np.asarray(v, dtype=float))
    return q1, v1, err


def start_state(mech: Mechanism, q_near: Array, values: Array, rates: Array | None = None,
                *, task: bool = False) -> tuple[Array, Array]:
    """(q, v) of the mechanism with its actuated joints (``task``: its task frame's masked
    pose, and rates [v; ω] masked the same way) at ``values`` and rates ``rates`` (zero
    by default): the loops closed from ``q_near`` (the branch), v = T u̇ with T those
    coordinates' twist-shaping map (no idle-mode motion).

    Raises:
        ClosureError: The loops do not close with the coordinates there.
        LoopdynError: The coordinates do not determine the motion there.
    """
    joints = mech if task else dataclasses.replace(mech, task=None, task_id=-1)
    s = Scratch.of(joints)
    q, _ = assemble(joints, s, q_near, np.asarray(values, dtype=float))
    if rates is None:
        return q, np.zeros(mech.nv)
    shp = shaping(joints, s, q)
    if shp.rank_UN < min(len(shp.UN), shp.N.shape[1]):
        raise LoopdynError(f"{mech.source}: the {'task' if task else 'actuated joints'} do "
                           "not determine the motion at the start pose (a singular "
                           "configuration)")
    return q, shp.T @ np.asarray(rates, dtype=float)


# --- simulation ----------------------------------------------------------------------------
@dataclass(frozen=True)
class MechanismSimulation:
    """A mechanism's motion at the output times ``t`` (n,).

    ``q`` (n, nq), ``v``, ``vdot`` (n, nv): the tree's state and accelerations, every
    row closed by the projection (to 1e-12); ``joints``, ``joint_rates``, ``joint_accelerations`` (n, n_a)
    the actuated joints' (a continuous joint's angle unwrapped); ``task`` (n, k) the
    task frame's masked x y z roll pitch yaw (rpy unwrapped), or None without a task;
    ``phi`` (n, n_a) the efforts applied. ``stopped`` is the event that ended the run
    early (None when it ran to the end; the rows are those before it), ``t_end`` the
    time the run ended; ``closure_error`` the largest closure residual of an output
    [m, rad], ``correction`` the largest projection of a step's end configuration onto
    the closures [rad or m] (the drift one step would have left); ``evaluations`` of
    the forward dynamics and accepted ``steps``.
    """

    t: Array
    q: Array
    v: Array
    vdot: Array
    joints: Array
    joint_rates: Array
    joint_accelerations: Array
    task: Array | None
    phi: Array
    stopped: TrajectoryError | None
    t_end: float
    closure_error: float
    correction: float
    evaluations: int
    steps: int


class _Run:
    """The state-variable model of one mechanism under given efforts, in the chart
    centred on ``q_c`` (see the module docstring), with its event margins."""

    def __init__(self, mech: Mechanism, phi: Callable[[float], Array],
                 max_condition: float | None, slack: float,
                 wrench: tuple[int, Array] | None = None) -> None:
        self.mech, self.phi, self.wrench = mech, phi, wrench
        self.joints = dataclasses.replace(mech, task=None, task_id=-1)
        self.s = Scratch.of(mech)
        self.nv = mech.nv
        self.eye = np.eye(mech.nv)
        self.q_c = np.zeros(mech.model.nq)
        self.evaluations = 0
        self.correction = 0.0
        self.slack = slack
        self.max_condition = 1.0 / RANK_TOL if max_condition is None else max_condition
        self.measure = Conditioning(self.joints, 0, None)  # κ (the rule's measure)
        limits = position_limits(mech.model)
        self.lim_idx, self.lim_names = limits.index, list(limits.names)
        self.lower, self.upper = limits.lower, limits.upper
        self.mobility = -1  # set at the start
        self.rank_ref = 0
        self.ref: tuple[Array, Array, Array] | None = None  # this step's reference state
        self.next_ref: tuple[Array, Array, Array] | None = None

    # --- state -------------------------------------------------------------------------
    def state(self, chart: Array, y: Array) -> tuple[Array, Array]:
        """(q, v) of ``y`` in the chart centred on ``chart``."""
        return pin.integrate(self.mech.model, chart, y[:self.nv]), y[self.nv:]

    def derivative(self, t: float, y: Array) -> Array:
        """dy/dt: δ̇ = J(δ)⁻¹ v and v̇ from the forward dynamics."""
        self.evaluations += 1
        if not np.all(np.isfinite(y)):
            raise TrajectoryError(t, "the motion diverged (the state is not finite)")
        model = self.mech.model
        delta, v = y[:self.nv], y[self.nv:]
        q = pin.integrate(model, self.q_c, delta)
        ddelta = np.array(v)
        if np.any(delta):
            J = pin.dIntegrate(model, self.q_c, delta, pin.ArgumentPosition.ARG1)
            if not np.array_equal(J, self.eye):  # the joints that are not vector spaces
                ddelta = np.linalg.solve(J, v)
        try:
            phi = np.asarray(self.phi(t), dtype=float)
            vdot = forward_sample(self.mech, self.s, q, v, phi, self.wrench).vdot
        except np.linalg.LinAlgError:
            raise TrajectoryError(t, "the motion diverged (the forward dynamics cannot be "
                                  "solved)") from None
        except LoopdynError as err:
            if isinstance(err, TrajectoryError):
                raise
            raise SingularConfigurationError(t, str(err)) from None
        if not np.all(np.isfinite(vdot)):
            raise TrajectoryError(t, "the motion diverged (the accelerations are not "
                                  "finite)")
        return np.concatenate([ddelta, vdot])

    def project(self, t: float, q: Array, v: Array) -> tuple[Array, Array]:
        """The state closed again (see the module docstring)."""
        q1, v1, err = project_state(self.mech, self.s, q, v)
        if not err < REPROJECT_TOL:
            raise TrajectoryError(t, f"the motion diverged: the loops cannot be closed "
                                  f"again (residual {err:.3g} m or rad)")
        return q1, v1

    def recentre(self, t: float, y: Array) -> Array:
        """Close the loops at the end of a step and centre the chart there: y with δ = 0."""
        q, v = self.state(self.q_c, y)
        q1, v1 = self.project(t, q, v)
        self.correction = max(self.correction,
                              float(np.abs(pin.difference(self.mech.model, q, q1)).max()))
        self.q_c = q1
        return np.concatenate([np.zeros(self.nv), v1])

    def tolerances(self, rtol: float, atol: float) -> Array:
        """The absolute tolerances of y = (δ, v) in the chart centred on ``q_c``: δ is
        0 at the centre, so that its error is weighed against the joint values there
        (rtol × |q| for a joint whose coordinates are a vector space, rtol × 1 for the
        others), as if the configuration itself were integrated; v's is ``atol``."""
        model = self.mech.model
        scale = np.ones(self.nv)
        for j in range(1, model.njoints):
            if model.nqs[j] == model.nvs[j]:
                i, k = model.idx_vs[j], model.idx_qs[j]
                scale[i:i + model.nvs[j]] = np.abs(self.q_c[k:k + model.nqs[j]])
        return np.concatenate([np.maximum(atol, rtol * scale), np.full(self.nv, atol)])

    # --- events ------------------------------------------------------------------------
    def _rank(self, q: Array, keep: bool = False) -> tuple[float, int, float, bool]:
        """(log margin of the actuated joints' conditioning, mobility, κ (the scaled
        condition number of T, :mod:`loopdyn.mechanism.conditioning`), whether a
        singularity was crossed since the reference state). ``keep``: this state is
        the reference of the next step.

        Crossing: with ker K's basis at q aligned to the reference one (the orthogonal
        Procrustes rotation), det(W_rᵀ U N Z_r) (W_r, Z_r the reference's singular
        vectors) is the product of the singular values at the reference and changes
        sign where U N loses rank, so that a step over a singularity is seen although
        σ_r is small only for an instant."""
        shp = shaping(self.joints, self.s, q)
        d = shp.N.shape[1]
        if self.mobility < 0:
            self.mobility, self.rank_ref = d, min(len(self.mech.actuated), d)
        if d != self.mobility:
            return CROSSED, d, 0.0, True
        r = self.rank_ref
        if r == 0:
            return np.inf, d, 1.0, False
        W, sv, Zt = np.linalg.svd(shp.UN)
        kappa = np.inf  # κ = ‖T̂‖₂ (the actuated joints are the coordinates)
        if sv[r - 1] > 0:
            kappa = float(np.linalg.svd(self.measure.scaled(shp.T), compute_uv=False)[0])
        crossed = False
        if self.ref is not None:
            N_ref, W_r, Z_r = self.ref
            P, _, Rt = np.linalg.svd(shp.N.T @ N_ref)
            crossed = not np.linalg.det(W_r.T @ shp.UN @ (P @ Rt) @ Z_r) > 0
        if keep:
            self.next_ref = (shp.N, W[:, :r], Zt[:r].T)
        if crossed or not kappa < np.inf:
            return CROSSED, d, kappa, crossed
        return float(np.log(self.max_condition) - np.log(kappa)), d, kappa, False

    def margins(self, q: Array, keep: bool = False) -> tuple[float, float]:
        """(joint-limit margin [rad or m], log conditioning margin): negative is an event."""
        lim = np.inf
        if self.lim_idx.size:
            x = q[self.lim_idx]
            lim = float(np.min(np.minimum(x - self.lower, self.upper - x))) + self.slack
        return lim, self._rank(q, keep)[0]

    def event_error(self, t: float, q: Array) -> TrajectoryError:
        """Why the state at ``t`` ends the run."""
        lim, cond = self.margins(q)
        if lim <= cond:
            x = q[self.lim_idx]
            gaps = np.minimum(np.abs(x - self.lower), np.abs(self.upper - x))
            k = int(np.argmin(gaps))
            bound = self.lower[k] if abs(x[k] - self.lower[k]) <= abs(self.upper[k] - x[k]) \
                else self.upper[k]
            return JointLimitError(t, f"joint '{self.lim_names[k]}' reached its limit "
                                   f"{bound:.6g} (limits [{self.lower[k]:.6g}, "
                                   f"{self.upper[k]:.6g}])")
        _, d, kappa, _ = self._rank(q)
        if d != self.mobility:
            return SingularConfigurationError(t, f"the closures change rank: the mobility "
                                              f"goes from {self.mobility} to {d}")
        value = f"{kappa:.3g}" if kappa < np.inf else "infinity"
        return SingularConfigurationError(t, "the actuated joints no longer determine the "
                                          "motion: the scaled condition number of T "
                                          f"reached {value} (limit {self.max_condition:.3g})")


class _RadauJacobian:
    """∂(dy/dt)/∂y for Radau by forward differences, kept across the restarts (Radau
    asks for it once per restart): recomputed every ``EVERY`` steps, or after a step
    shorter than the one proposed (a sign that Newton's iterations struggled)."""

    EVERY = 10

    def __init__(self, run: _Run) -> None:
        self.run, self.J, self.age = run, None, 0

    def after_step(self, taken: float, given: float | None) -> None:
        if given is not None and taken < 0.99 * given:
            self.J = None

    def __call__(self, t: float, y: Array) -> Array:
        if self.J is None or self.age >= self.EVERY:
            f0 = self.run.derivative(t, y)
            J = np.empty((len(y), len(y)))
            for j in range(len(y)):
                h = 1.5e-8 * max(1.0, abs(float(y[j])))
                yh = np.array(y)
                yh[j] += h
                J[:, j] = (self.run.derivative(t, yh) - f0) / h
            self.J, self.age = J, 0
        self.age += 1
        return self.J


def _efforts_input(t: Array, phi: Array | Callable[[float], Array], n_a: int,
                   interpolation: str) -> tuple[Callable[[float], Array], Array | None]:
    """(φ(t), the samples' interpolant or None for a function)."""
    if callable(phi):
        return phi, None
    f = np.asarray(phi, dtype=float)
    if f.ndim == 1 and n_a == 1:
        f = f[:, None]
    if f.shape != (len(t), n_a):
        raise InputError(None, "efforts", f"expected {len(t)} samples of {n_a} efforts, got "
                         f"an array of shape {f.shape}")
    if not np.all(np.isfinite(f)):
        raise InputError(None, "efforts", "the efforts are not all finite")
    from ..simulation import EffortSamples

    samples = EffortSamples(t, f, interpolation)
    return samples, samples


def simulate_mechanism(asm_or_mech, q0: Array | None = None, efforts_t: Array | None = None,
                       efforts_phi: Array | Callable[[float], Array] | None = None, *,
                       v0: Array | None = None, t_out: Array | None = None,
                       integrator: str = "dop853", rtol: float = 1e-9, atol: float = 1e-11,
                       dt: float = 1e-3, interpolation: str = "cubic",
                       max_condition: float | None = DEFAULT_MAX_CONDITION,
                       wrench: tuple[int, Array] | None = None,
                       progress: Callable[[int, int], None] | None = None
                       ) -> MechanismSimulation:
    """The motion that actuator efforts produce, from (q0, v0) (see the module docstring).

    Args:
        asm_or_mech: An :class:`~loopdyn.mechanism.loading.Assembled` (q0 defaults to its
            home) or a :class:`~loopdyn.mechanism.model.Mechanism` (q0 defaults to the
            loops closed from its start pose).
        q0: The start configuration (its loops are closed first, from there).
        efforts_t: The effort sample times (n,), strictly increasing: the run covers
            their span; also the output times unless ``t_out`` is given.
        efforts_phi: The samples (n, n_a) [N or N·m, before the gear], interpolated
            (``interpolation``: ``cubic`` or ``linear``), or a function φ(t) -> (n_a,).
        v0: The start tree velocity (projected on ker K); at rest by default.
        integrator: ``dop853`` (default), ``rk45``, ``radau`` (adaptive: ``rtol``,
            ``atol``) or ``rk4`` (fixed step ``dt``).
        max_condition: The largest scaled condition number of the actuated joints' T
            before the run stops (None: only where its rank is lost).
        wrench: A constant external wrench (Pinocchio frame id, [fx fy fz mx my mz]
            world axes) at the mass centre of that frame's body
            (:func:`loopdyn.mechanism.wrench_on` makes it from a frame's name).
    Returns:
        The motion; when an event stops the run, ``stopped`` holds it and the rows end
        before it.
    Raises:
        LoopdynError: Bad arguments (fewer than two samples, time not increasing, an
            unknown integrator or interpolation, a ``dt`` whose steps exceed the budget).
        ClosureError: The loops do not close from ``q0``.
    """
    from scipy.optimize import brentq

    from ..kinematics.ik import LIMIT_SLACK
    from ..simulation import (
        ADAPTIVE,
        INTEGRATORS,
        MAX_RK4_STEPS,
        MAX_SPEED,
        _hermite,
        step_budget,
        step_within_budget,
    )
    from .loading import Assembled

    if isinstance(asm_or_mech, Assembled):
        mech, home = asm_or_mech.mech, asm_or_mech.q_home
    elif isinstance(asm_or_mech, Mechanism):
        mech, home = asm_or_mech, None
    else:
        raise LoopdynError("simulate_mechanism takes an assembled mechanism or a Mechanism")
    if integrator not in INTEGRATORS:
        raise LoopdynError(f"integrator must be one of {', '.join(INTEGRATORS)}")
    if interpolation not in ("cubic", "linear"):
        raise LoopdynError(f"interpolation must be 'cubic' or 'linear', got {interpolation!r}")
    if not (dt > 0 and np.isfinite(dt)):
        raise InputError(None, "dt", f"must be positive and finite, got {dt}")
    if efforts_t is None or efforts_phi is None:
        raise LoopdynError("the effort sample times and the efforts are needed")
    t_samples = np.asarray(efforts_t, dtype=float).ravel()
    if len(t_samples) < 2:
        raise LoopdynError(f"{mech.source}: at least two effort samples (or times) are needed")
    if not np.all(np.isfinite(t_samples)) or np.any(np.diff(t_samples) <= 0):
        raise InputError(None, "efforts", "the sample times must be finite and strictly "
                         "increasing")
    n_a = len(mech.actuated)
    phi, samples = _efforts_input(t_samples, efforts_phi, n_a, interpolation)
    span = (float(t_samples[0]), float(t_samples[-1]))
    t_out = t_samples if t_out is None else np.asarray(t_out, dtype=float).ravel()
    t_out = t_out[(t_out >= span[0] - 1e-12) & (t_out <= span[1] + 1e-12)]
    duration = span[1] - span[0]
    if integrator == "rk4" and duration / dt > MAX_RK4_STEPS:
        raise InputError(None, "dt", f"{dt:g} s over {duration:g} s is {duration / dt:.3g} "
                         f"steps, more than the {MAX_RK4_STEPS} a run may take")
    budget = step_budget(duration)

    run = _Run(mech, phi, max_condition, LIMIT_SLACK, wrench)
    nv = mech.nv
    start = home if q0 is None else np.asarray(q0, dtype=float)
    if q0 is not None or start is None:
        start, _ = assemble(mech, run.s, start)
    v_start = np.zeros(nv) if v0 is None else np.asarray(v0, dtype=float)
    if v_start.shape != (nv,) or not np.all(np.isfinite(v_start)):
        raise InputError(None, "v0", f"expected {nv} finite tree velocities")
    q_start, v_start = run.project(span[0], start, v_start)
    run.q_c = q_start
    y = np.concatenate([np.zeros(nv), v_start])

    rows_q: list[Array] = []
    rows_v: list[Array] = []
    stopped: TrajectoryError | None = None
    t_end = span[1]
    k_out = 0
    steps = 0

    def record_until(t_hi: float, dense: Callable[[float], tuple[Array, Array]]) -> None:
        nonlocal k_out
        while k_out < len(t_out) and t_out[k_out] <= t_hi + 1e-12:
            q, v = run.project(float(t_out[k_out]), *dense(float(t_out[k_out])))
            rows_q.append(q)
            rows_v.append(v)
            k_out += 1

    def check_events(t_lo: float, t_hi: float,
                     dense: Callable[[float], tuple[Array, Array]]) -> float | None:
        if min(run.margins(dense(t_hi)[0], keep=True)) >= 0.0:
            run.ref = run.next_ref  # the next step's reference
            return None

        def g(s: float) -> float:
            return min(run.margins(dense(s)[0]))

        if g(t_lo) < 0.0:
            return t_lo
        return float(brentq(g, t_lo, t_hi, xtol=1e-10, rtol=1e-12))

    def chart_dense(chart: Array, dense_y: Callable[[float], Array]
                    ) -> Callable[[float], tuple[Array, Array]]:
        return lambda s: run.state(chart, dense_y(s))

    def check_speed(t: float, y_new: Array) -> None:
        speed = float(np.abs(y_new[nv:]).max()) if nv else 0.0
        if not speed <= MAX_SPEED:
            raise TrajectoryError(t, f"a tree rate reached {speed:.3g} (rad/s or m/s): the "
                                  "motion diverged")

    try:
        lim, cond = run.margins(q_start, keep=True)
        if lim < 0.0 or cond < 0.0:
            raise run.event_error(span[0], q_start)
        run.ref = run.next_ref
        record_until(span[0], lambda s: (q_start, v_start))
        if integrator == "rk4":
            n_steps = max(int(np.ceil(duration / dt - 1e-9)), 1)
            h = duration / n_steps
            t = span[0]
            f = run.derivative
            for step in range(n_steps):
                t_new = span[0] + (step + 1) * h
                k1 = f(t, y)
                k2 = f(t + h / 2, y + h / 2 * k1)
                k3 = f(t + h / 2, y + h / 2 * k2)
                k4 = f(t + h, y + h * k3)
                y_new = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
                steps += 1
                check_speed(t_new, y_new)
                dense = chart_dense(run.q_c, _hermite(t, y, k1, t_new, y_new,
                                                      f(t_new, y_new)))
                hit = check_events(t, t_new, dense)
                if hit is not None:
                    record_until(hit, dense)
                    t_end, stopped = hit, run.event_error(hit, dense(hit)[0])
                    break
                record_until(t_new, dense)
                y, t = run.recentre(t_new, y_new), t_new
                if progress is not None:
                    progress(step + 1, n_steps)
        else:
            from scipy import integrate

            cls = getattr(integrate, ADAPTIVE[integrator])
            jac = _RadauJacobian(run) if integrator == "radau" else None

            def start_solver(t0: float, y0: Array, first: float | None):
                kw = {"first_step": first} if first is not None else {}
                if jac is not None:
                    kw["jac"] = jac
                return cls(run.derivative, t0, y0, span[1], rtol=rtol,
                           atol=run.tolerances(rtol, atol), **kw)

            solver = start_solver(span[0], y, None)
            first_given = None
            while solver.status == "running":
                t_old = solver.t
                steps = step_within_budget(solver, steps, budget)
                check_speed(float(solver.t), solver.y)
                dense = chart_dense(run.q_c, solver.dense_output())
                hit = check_events(t_old, float(solver.t), dense)
                if hit is not None:
                    record_until(hit, dense)
                    t_end, stopped = hit, run.event_error(hit, dense(hit)[0])
                    break
                record_until(float(solver.t), dense)
                if progress is not None:
                    progress(int(1000 * (solver.t - span[0]) / duration), 1000)
                if solver.status != "running":
                    break
                # the loops closed again, the chart centred there: the integrator
                # restarts with the step it proposed
                t = float(solver.t)
                y = run.recentre(t, solver.y)
                first = min(float(getattr(solver, "h_abs", solver.step_size)), span[1] - t)
                if not first > 0:
                    break
                if jac is not None:
                    jac.after_step(solver.step_size, first_given)
                first_given = first
                solver = start_solver(t, y, first)
    except TrajectoryError as err:  # diverged, singular, integration failed, at the start
        stopped, t_end = err, err.t
    return _result(run, t_out[:len(rows_q)], rows_q, rows_v, samples, stopped, t_end, steps)


def _result(run: _Run, t: Array, rows_q: list[Array], rows_v: list[Array],
            samples: EffortSamples | None, stopped: TrajectoryError | None, t_end: float,
            steps: int) -> MechanismSimulation:
    """The outputs: accelerations, actuated joints, task coordinates, efforts."""
    mech, s = run.mech, run.s
    model = mech.model
    n, n_a = len(rows_q), len(mech.actuated)
    Q = np.array(rows_q).reshape(n, model.nq)
    V = np.array(rows_v).reshape(n, model.nv)
    if samples is not None:
        phi = samples.many(t) if n else np.zeros((0, n_a))
    else:
        phi = np.array([np.asarray(run.phi(float(x)), dtype=float) for x in t]).reshape(n, n_a)
    A = np.array([forward_sample(mech, s, q, v, f, run.wrench).vdot
                  for q, v, f in zip(Q, V, phi)]
                 ).reshape(n, model.nv)
    joints = np.array([joint_values(mech, q) for q in Q]).reshape(n, n_a)
    turning = [k for k, j in enumerate(mech.act_j) if model.nqs[int(j)] == 2]
    if turning and n:  # a continuous joint's angle, from its cos and sin, made continuous
        joints[:, turning] = np.unwrap(joints[:, turning], axis=0)
    task = None
    if mech.task is not None:
        task = np.array([coordinates(mech, s, q) for q in Q]).reshape(n, len(mech.task_rows))
        rot = [c for c, i in enumerate(mech.task_rows) if i >= 3]
        if rot and n:
            task[:, rot] = np.unwrap(task[:, rot], axis=0)
    closure = max((float(np.abs(residual(mech, s, q)).max(initial=0.0)) for q in Q),
                  default=0.0)
    return MechanismSimulation(np.asarray(t, dtype=float), Q, V, A, joints,
                               V[:, mech.act_v], A[:, mech.act_v], task, phi, stopped,
                               float(t_end), closure, run.correction, run.evaluations, steps)
