"""Matplotlib figures of a run: efforts, actuated joint travel, platform pose.

One panel a question, each with its units:

1. How hard do the actuators work? Efforts per leg against time, with the actuators'
   URDF effort limits (``<limit effort>``) as dashed lines.
2. How far do the actuators travel? Actuated joint values per leg against time, with
   the joint limits.
3. Where does the platform go? Position x, y, z [m].
4. How does it turn? roll, pitch, yaw [deg].

Figures are built on the Agg canvas (no pyplot, no GUI, no global state): they show in
notebooks as they are and :func:`save_png` writes them atomically.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..fileutil import write_atomic
from ..model.robot import ParallelRobot
from ..spatial import Array, rpy_from_rotation

LEG_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b")


def _actuator_limits(robot: ParallelRobot) -> list[float]:
    """Effort limits of the actuated joints from the leg URDFs (0 when none)."""
    from .scene import leg_visuals

    return [leg_visuals(leg).effort_limit for leg in robot.legs]


def _units(robot: ParallelRobot) -> tuple[str, str]:
    """(effort unit, joint unit) of the actuators, 'N or N·m' when they are mixed."""
    prismatic = robot.actuated_prismatic
    if prismatic.all():
        return "N", "m"
    if not prismatic.any():
        return "N·m", "rad"
    return "N or N·m", "m or rad"


def platform_poses(robot: ParallelRobot, theta: Array) -> tuple[Array, Array]:
    """Platform positions (n, 3) [m] and rpy (n, 3) [rad] from leg 1's joint values,
    by Pinocchio forward kinematics of that leg (the loop is closed: every leg agrees)."""
    leg = robot.legs[0]
    inv = leg.end_in_platform.inverse()
    xyz, rpy = np.empty((len(theta), 3)), np.empty((len(theta), 3))
    for i, th in enumerate(theta):
        pose = leg.tip_pose(np.asarray(th[0], dtype=float)) * inv
        xyz[i] = pose.translation
        rpy[i] = rpy_from_rotation(np.array(pose.rotation))
    return xyz, np.unwrap(rpy, axis=0)


def _figure(n_panels: int, title: str):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 2.4 * n_panels + 0.6), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(n_panels, 1, sharex=True)
    fig.suptitle(title)
    return fig, list(np.atleast_1d(axes))


def _plot_runs(fig, axes, robot: ParallelRobot, t: Array, efforts: Array | None,
               q: Array, xyz: Array, rpy: Array, efforts_label: str) -> None:
    f_unit, q_unit = _units(robot)
    ax_f, ax_q, ax_p, ax_r = axes
    if efforts is not None:
        for j in range(efforts.shape[1]):
            ax_f.plot(t, efforts[:, j], color=LEG_COLORS[j % 6], lw=1.2, label=f"leg {j + 1}")
        limits = _actuator_limits(robot)
        shown = sorted({lim for lim in limits if lim > 0})
        peak = float(np.abs(efforts).max()) if efforts.size else 0.0
        for lim in shown:
            if lim < 4 * max(peak, 1e-300):  # far-off limits would flatten the curves
                for sign in (1, -1):
                    ax_f.axhline(sign * lim, color="k", ls="--", lw=0.8)
        note = ""
        if shown:
            far = [lim for lim in shown if lim >= 4 * max(peak, 1e-300)]
            if far:
                note = f"; actuator limit ±{far[0]:.6g} {f_unit} is off scale"
            else:
                note = "; dashed: actuator limits"
        ax_f.set_title(f"{efforts_label}{note}", fontsize=10, loc="left")
        ax_f.legend(ncol=6, fontsize=8, loc="upper right")
    else:
        ax_f.set_title("actuator efforts: not given", fontsize=10, loc="left")
    ax_f.set_ylabel(f"effort [{f_unit}]")
    for j, leg in enumerate(robot.legs):
        ax_q.plot(t, q[:, j], color=LEG_COLORS[j % 6], lw=1.2, label=f"leg {j + 1}")
    lows = {float(leg.lower[leg.k]) for leg in robot.legs}
    highs = {float(leg.upper[leg.k]) for leg in robot.legs}
    for v in sorted(lows | highs):
        if np.isfinite(v):
            ax_q.axhline(v, color="k", ls="--", lw=0.8)
    ax_q.set_ylabel(f"actuated joint [{q_unit}]")
    ax_q.set_title("actuated joint travel, legs coloured as above (dashed: joint limits)",
                   fontsize=10, loc="left")
    for c, name in enumerate("xyz"):
        ax_p.plot(t, xyz[:, c], lw=1.2, label=name)
    ax_p.set_ylabel("position [m]")
    ax_p.set_title("platform position (frame origin, world axes)", fontsize=10, loc="left")
    ax_p.legend(fontsize=8, loc="upper right", ncol=3)
    for c, name in enumerate(("roll", "pitch", "yaw")):
        ax_r.plot(t, np.degrees(rpy[:, c]), lw=1.2, label=name)
    ax_r.set_ylabel("orientation [deg]")
    ax_r.set_title("platform orientation (R = Rz(yaw) Ry(pitch) Rx(roll))", fontsize=10,
                   loc="left")
    ax_r.legend(fontsize=8, loc="upper right", ncol=3)
    ax_r.set_xlabel("time t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)


def figure_inverse(result, robot: ParallelRobot, traj=None):
    """The figure of an ``inverse`` run (:class:`loopdyn.InverseResult`): efforts, travel
    and pose; the pose comes from ``traj`` when given, else from the leg joints.

    Returns:
        A ``matplotlib.figure.Figure`` with four axes.
    """
    if traj is not None:
        xyz = np.asarray(traj.xyz, dtype=float)
        rpy = np.unwrap(np.asarray(traj.rpy, dtype=float), axis=0)
    else:
        xyz, rpy = platform_poses(robot, result.theta)
    fig, axes = _figure(4, f"{robot.name}: inverse dynamics")
    _plot_runs(fig, axes, robot, np.asarray(result.t), np.asarray(result.efforts),
               np.asarray(result.q), xyz, rpy, "actuator efforts (Eq. 12.31)")
    return fig


def figure_simulation(result, robot: ParallelRobot, efforts=None):
    """The figure of a ``simulate`` run (:class:`loopdyn.SimulationResult`): the input
    efforts (an :class:`loopdyn.Efforts` table, when given) at the output times, the
    actuated joint travel and the platform pose it produced.

    Returns:
        A ``matplotlib.figure.Figure`` with four axes.
    Raises:
        InputError: The run stopped before its first output (nothing to plot).
    """
    traj = result.trajectory
    if traj is None:
        raise InputError(None, "--plot", "the simulation stopped before its first output")
    t = np.asarray(traj.t, dtype=float)
    f = None
    if efforts is not None:
        te, fe = np.asarray(efforts.t), np.asarray(efforts.f)
        f = np.column_stack([np.interp(t, te, fe[:, j]) for j in range(fe.shape[1])])
    title = f"{robot.name}: forward dynamics"
    if result.stopped is not None:
        title += f" (stopped at t = {result.t_end:.6g} s)"
    fig, axes = _figure(4, title)
    _plot_runs(fig, axes, robot, t, f, np.asarray(result.q), np.asarray(traj.xyz),
               np.unwrap(np.asarray(traj.rpy), axis=0), "actuator efforts (input)")
    return fig


def check_png_target(path: str | os.PathLike[str]) -> Path:
    """The plot file, checked before any computation: a ``.png`` in an existing folder.

    Raises:
        InputError: Not a .png name, a folder, or a missing folder.
    """
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise InputError(path, None, "the plot file must end in .png")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(path, None, f"output folder {folder} does not exist")
    if path.is_dir():
        raise InputError(path, None, "is a folder, expected a file name")
    return path


def save_png(fig, path: str | os.PathLike[str]) -> None:
    """Write ``fig`` as a PNG atomically (temporary file beside it, then rename)."""
    path = check_png_target(path)
    write_atomic(path, lambda fh: fig.savefig(fh, format="png"))
