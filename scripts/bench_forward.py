"""Benchmark: 10 s of flight-simulator motion, loopdyn's reduced model against
Pinocchio's closed-loop tree (``pin.constraintDynamics`` with Baumgarte stabilisation).

Both track the flight simulator's sample motion (10 s, output at 1 kHz) under the same
efforts: the feed-forward efforts of loopdyn's inverse dynamics plus one PD loop per
actuator (the open-loop platform is unstable, see tests/test_forward.py), and both are
integrated by scipy's DOP853 at the same tolerances. Reported: real-time factor
(simulated time / wall time), the largest loop-closure error, and the tracking error.

    python scripts/bench_forward.py [--duration 10] [--rtol 1e-8]
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np
import pinocchio as pin
from scipy import integrate, interpolate

import sys
from pathlib import Path as _Path

sys.path.insert(0, str(_Path(__file__).resolve().parent.parent / "tests"))
from tree_model import build_tree  # noqa: E402 (the tests' cross-check tree)

import loopdyn
from loopdyn.io.csvfiles import Efforts
from loopdyn.samples import sample_trajectory
from loopdyn.simulation import simulate

KP, KD = 2.0e5, 2.0e4  # [N/m], [N s/m] per actuator


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--rtol", type=float, default=1e-8)
    args = ap.parse_args()
    robot = loopdyn.load("flight-simulator")
    ref = sample_trajectory("flight-simulator", robot.home, duration=args.duration, rate=1000.0)
    inv = loopdyn.inverse_trajectory(robot, ref, method="recursive")
    ff = interpolate.CubicSpline(inv.t, inv.efforts, axis=0)
    q_ref = interpolate.CubicSpline(inv.t, inv.q, axis=0)
    qd_ref = interpolate.CubicSpline(inv.t, inv.qd, axis=0)

    def pd(t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        return KP * (q_ref(t) - q) + KD * (qd_ref(t) - qd)

    rtol, atol = args.rtol, args.rtol * 1e-2
    # --- loopdyn ---------------------------------------------------------------------
    simulate(robot, Efforts(inv.t, inv.efforts), t_span=(0.0, 0.05), t_out=ref.t[:50],
             controller=pd, rtol=rtol, atol=atol)  # warm-up: kernels loaded or compiled
    t0 = time.perf_counter()
    # the feed-forward efforts as samples, as `loopdyn simulate` takes them (interpolated
    # by the same not-a-knot cubic spline as ``ff`` below)
    res = simulate(robot, Efforts(inv.t, inv.efforts), t_span=(0.0, args.duration),
                   t_out=ref.t, controller=pd, rtol=rtol, atol=atol)
    wall_ld = time.perf_counter() - t0
    if res.stopped is not None:
        raise SystemExit(f"loopdyn run stopped: {res.stopped}")
    track_ld = np.abs(res.trajectory.xyz - ref.xyz).max()

    # --- Pinocchio tree with loop constraints -----------------------------------------
    tree = build_tree(robot)
    for cm in tree.constraints:  # the usual critically damped stabilisation, 10 rad/s
        cm.setBaumgarteCorrectorParameters(pin.BaumgarteCorrectorParameters(100.0, 20.0))
    model, data = tree.model, tree.data
    settings = pin.ProximalSettings(1e-12, 1e-10, 20)
    act = np.array([tree.leg_v[j][leg.k] for j, leg in enumerate(robot.legs)])
    nq = model.nq
    evals = [0]

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        evals[0] += 1
        q, v = x[:nq].copy(), x[nq:]
        q[3:7] /= np.linalg.norm(q[3:7])
        # actuated joint values are tree coordinates: leg joint j of leg J at 7 + 6J + j
        q_act, v_act = q[act + 1], v[act]
        tau = -tree.damping * v
        tau[act] += ff(t) + pd(t, q_act, v_act)
        ddq = pin.constraintDynamics(model, data, q, v, tau, tree.constraints,
                                     tree.constraint_datas, settings)
        quat = pin.Quaternion(q[6], q[3], q[4], q[5])
        R = quat.toRotationMatrix()
        w = v[3:6]
        qv, qw = q[3:6], q[6]
        dquat = 0.5 * np.concatenate([qw * w + np.cross(qv, w), [-(qv @ w)]])
        dq = np.concatenate([R @ v[:3], dquat, v[6:]])
        return np.concatenate([dq, ddq])

    from tree_model import tree_state

    q0, v0 = tree_state(tree, robot.home, np.zeros(3), np.zeros(3), robot.theta_home,
                        np.zeros((6, 6)))
    t0 = time.perf_counter()
    sol = integrate.solve_ivp(rhs, (0.0, args.duration), np.concatenate([q0, v0]),
                              method="DOP853", t_eval=ref.t, rtol=rtol, atol=atol)
    wall_pin = time.perf_counter() - t0
    drift, track_pin = 0.0, 0.0
    for k in range(0, len(sol.t), 10):
        q = sol.y[:nq, k].copy()
        q[3:7] /= np.linalg.norm(q[3:7])
        pin.framesForwardKinematics(model, data, q)
        for cm in tree.constraints:
            a = data.oMi[cm.joint1_id] * cm.joint1_placement
            b = data.oMi[cm.joint2_id] * cm.joint2_placement
            drift = max(drift, float(np.linalg.norm(pin.log6(a.actInv(b)).vector)))
        track_pin = max(track_pin, float(np.abs(q[:3] - ref.xyz[k]).max()))

    sim_t = args.duration
    print(f"machine: {platform.processor() or platform.machine()}, Python "
          f"{platform.python_version()}, Pinocchio {pin.__version__}; DOP853 rtol {rtol:g}")
    print(f"{'model':44s} {'RTF':>8s} {'RHS calls':>10s} {'loop closure':>13s} {'tracking':>10s}")
    print(f"{'loopdyn reduced model (pose-twist state)':44s} {sim_t / wall_ld:8.3f} "
          f"{res.evaluations:10d} {res.closure_error:13.2e} {track_ld:10.2e}")
    print(f"{'Pinocchio tree + constraintDynamics (Baumgarte)':44s} {sim_t / wall_pin:8.3f} "
          f"{evals[0]:10d} {drift:13.2e} {track_pin:10.2e}")
    print(f"ratio loopdyn / Pinocchio real-time factor: {wall_pin / wall_ld:.3f}")


if __name__ == "__main__":
    main()
