"""The state-variable model of a mechanism under given efforts, as its simulation
integrates it (:mod:`loopdyn.mechanism.simulation`: the charts, the projections, the
event margins)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..errors import (
    JointLimitError,
    LoopdynError,
    SingularConfigurationError,
    TrajectoryError,
)
from ..spatial import Array
from .conditioning import Conditioning
from .forward import forward_sample, project_state
from .kinematics import (
    RANK_TOL,
    Scratch,
    shaping,
)
from .model import Mechanism, position_limits

if TYPE_CHECKING:
    pass


REPROJECT_TOL = 1e-9  # [m, rad] a step whose loops cannot be closed to this has diverged


CROSSED = -50.0  # the log conditioning margin of a state past a singularity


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
            # the coordinates' rank at the start: all of them, or every freedom they see
            # (idle modes, redundant actuation: fewer than min(n_a, d))
            self.mobility, self.rank_ref = d, min(len(self.mech.actuated), d, shp.rank_UN)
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
