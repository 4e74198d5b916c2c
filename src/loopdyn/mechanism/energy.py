"""The energy balance of a mechanism's motion: what the actuators put in against what
the motion stores and loses (the report's ``energy_balance``, docs/REPORT.md).

Along samples of the tree's state (q, v) and the actuators' efforts φ, by the trapezoid
rule on the samples:

    W_act + W_ext = ΔT + ΔV_g + ΔV_s + D

W_act = ∫ Σ gear_i φ_i θ̇_i dt the actuators' work (their rigid-body efforts: a friction
term the actuators also supply is the report's ``friction.energy``), W_ext = ∫ (Jᵀw)·v
dt an external wrench's, T the kinetic energy with the rotors' (½ vᵀ M v, M with the
armature), V_g the gravity's potential energy, V_s the joint springs' ½ Σ k (q −
q_spring)², D = ∫ Σ c v² dt the joints' damping losses. The closures and the contacts
(held to the world) do no work, and the idle modes take none (no force acts on them).
``residual`` is the left side less the right; ``relative`` it over the sum of the
terms' sizes: the trapezoid rule's error, second order in the sample interval, for
efforts that carry the motion.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..spatial import Array
from .kinematics import Scratch
from .model import Mechanism
from .motion import external_forces


def energy_balance(mech: Mechanism, t: Array, q: Array, v: Array, phi: Array,
                   wrench: tuple[int, Array] | None = None) -> dict[str, float]:
    """The terms of the balance (module docstring) [J] along samples t (n,), the
    tree's q (n, nq) and v (n, nv), and the efforts φ (n, n_a)."""
    model = mech.model
    s = Scratch.of(mech)
    data = s.data
    t = np.asarray(t, dtype=float)
    kinetic = np.array([pin.computeKineticEnergy(model, data, qi, vi)
                        + 0.5 * vi @ (mech.armature * vi) for qi, vi in zip(q, v)])
    gravity = np.array([pin.computePotentialEnergy(model, data, qi) for qi in q])
    iv, iq, k, q0 = mech.springs
    springs = (0.5 * np.sum(np.asarray(k) * (q[:, list(iq)] - q0) ** 2, axis=1) if len(iv)
               else np.zeros(len(t)))
    power = np.sum(np.asarray(phi) * mech.gear * v[:, mech.act_v], axis=1)
    losses = np.sum(mech.damping * v**2, axis=1)
    external = (np.array([external_forces(mech, s, qi, wrench) @ vi for qi, vi in zip(q, v)])
                if wrench is not None else np.zeros(len(t)))

    def integral(x: Array) -> float:
        return float(np.trapezoid(x, t)) if len(t) > 1 else 0.0

    terms = {"actuators": integral(power), "external": integral(external),
             "kinetic": float(kinetic[-1] - kinetic[0]),
             "gravity": float(gravity[-1] - gravity[0]),
             "springs": float(springs[-1] - springs[0]), "damping": integral(losses)}
    residual = (terms["actuators"] + terms["external"] - terms["kinetic"] - terms["gravity"]
                - terms["springs"] - terms["damping"])
    size = (integral(np.abs(power)) + integral(np.abs(external)) + abs(terms["kinetic"])
            + abs(terms["gravity"]) + abs(terms["springs"]) + terms["damping"])
    return terms | {"residual": float(residual),
                    "relative": float(abs(residual) / size) if size > 0 else 0.0}
