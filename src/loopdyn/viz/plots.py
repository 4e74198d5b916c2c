"""Matplotlib figures of a run: efforts, actuated joint travel, platform pose.

One panel a question, each with its units:

1. How hard do the actuators work? Efforts per leg against time, with the actuators'
   URDF effort limits (``<limit effort>``) as dashed lines.
2. How far do the actuators travel? Actuated joint values per leg against time, with
   the joint limits.
3. Where does the platform go? Position x, y, z [m].
4. How does it turn? roll, pitch, yaw [deg].

Given the sizing figures of the run (:class:`loopdyn.sizing.SizingReport`, as ``loopdyn
inverse --plot`` does), the efforts panel shows the ±rating lines and each actuator's
margin (peak / rating) in the legend, and a panel of the actuated joint rates with the
rate ratings follows it; :func:`figure_actuators` is that pair (and the travel) for any
mechanism.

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


def figure_inverse(result, robot: ParallelRobot, traj=None, sizing=None, efforts=None):
    """The figure of an ``inverse`` run (:class:`loopdyn.InverseResult`): efforts, travel
    and pose; the pose comes from ``traj`` when given, else from the leg joints. With
    ``sizing`` (:class:`loopdyn.sizing.SizingReport` of the run) the efforts panel has
    the ±rating lines and the margins, and the rates panel follows it; ``efforts`` the
    efforts drawn (default ``result.efforts``; with friction, the efforts + friction).

    Returns:
        A ``matplotlib.figure.Figure`` with four axes (five with ``sizing``).
    """
    if traj is not None:
        xyz = np.asarray(traj.xyz, dtype=float)
        rpy = np.unwrap(np.asarray(traj.rpy, dtype=float), axis=0)
    else:
        xyz, rpy = platform_poses(robot, result.theta)
    f = np.asarray(result.efforts if efforts is None else efforts)
    t = np.asarray(result.t)
    if sizing is None:
        fig, axes = _figure(4, f"{robot.name}: inverse dynamics")
        _plot_runs(fig, axes, robot, t, f, np.asarray(result.q), xyz, rpy,
                   "actuator efforts (Eq. 12.31)")
        return fig
    fig, axes = _figure(5, f"{robot.name}: inverse dynamics; {sizing.summary()}")
    # (the efforts panel is drawn with the ratings below)
    _plot_runs(fig, [axes[0]] + axes[2:], robot, t, None, np.asarray(result.q), xyz, rpy,
               "actuator efforts (Eq. 12.31)")
    f_unit, q_unit = _units(robot)
    _rated_panel(axes[0], t, f, sizing, "effort", f"effort [{f_unit}]",
                 "actuator efforts (Eq. 12.31)" + _friction_label(sizing))
    _rated_panel(axes[1], t, np.asarray(result.qd), sizing, "rate",
                 f"actuated joint rate [{q_unit}/s]", "actuated joint rates")
    return fig


def _friction_label(sizing) -> str:
    return " + friction" if any(a.friction for a in sizing.actuators) else ""


def _rated_panel(ax, t: Array, values: Array, sizing, quantity: str, ylabel: str,
                 title: str) -> None:
    """One quantity of every actuator against time, its ratings as dashed ±lines (in the
    actuator's colour when the ratings differ) and the margins in the legend."""
    ax.clear()
    figures = sizing.actuators
    for j, a in enumerate(figures):
        r = getattr(a, quantity)
        label = a.name if r.fraction is None else f"{a.name} {100 * r.fraction:.0f}%"
        ax.plot(t, values[:, j], color=LEG_COLORS[j % 6], lw=1.2, label=label)
    ratings = [getattr(a, quantity).rating for a in figures]
    shown = sorted({r for r in ratings if r is not None})
    peak = float(np.abs(values).max()) if values.size else 0.0
    drawn, far = [], []
    for j, r in enumerate(ratings):
        if r is None:
            continue
        if r >= 4 * max(peak, 1e-300):  # far-off ratings would flatten the curves
            far.append(r)
            continue
        if r in drawn and len(shown) == 1:
            continue
        color = "k" if len(shown) == 1 else LEG_COLORS[j % 6]
        for sign in (1, -1):
            ax.axhline(sign * r, color=color, ls="--", lw=0.8)
        drawn.append(r)
    note = ""
    if drawn:
        note = "; dashed: ±rating"
    if far:
        note += f"; rating ±{min(far):.6g} off scale"
    if shown:
        note += "; legend: peak / rating"
    else:
        note += "; no rating given"
    ax.set_title(title + note, fontsize=10, loc="left")
    ax.set_ylabel(ylabel)
    ax.legend(ncol=min(6, len(figures)), fontsize=8, loc="upper right")
    ax.grid(True, alpha=0.3)


def figure_actuators(sizing, t: Array, efforts: Array, rates: Array, q: Array | None = None,
                     *, title: str = "inverse dynamics"):
    """The actuators of any mechanism along a run: joint-side efforts and rates with
    their ratings and margins (``sizing``: :class:`loopdyn.sizing.SizingReport` of the
    run), then the actuated joints' travel ``q`` when given.

    Returns:
        A ``matplotlib.figure.Figure`` with two axes (three with ``q``).
    """
    t = np.asarray(t, dtype=float)
    fig, axes = _figure(2 if q is None else 3, f"{title}; {sizing.summary()}")
    kinds = {a.prismatic for a in sizing.actuators}
    f_unit = "N" if kinds == {True} else "N·m" if kinds == {False} else "N or N·m"
    q_unit = "m" if kinds == {True} else "rad" if kinds == {False} else "m or rad"
    _rated_panel(axes[0], t, np.asarray(efforts), sizing, "effort", f"effort [{f_unit}]",
                 "actuator efforts" + _friction_label(sizing) + " (joint side)")
    _rated_panel(axes[1], t, np.asarray(rates), sizing, "rate",
                 f"joint rate [{q_unit}/s]", "actuated joint rates")
    if q is not None:
        for j, a in enumerate(sizing.actuators):
            axes[2].plot(t, np.asarray(q)[:, j], color=LEG_COLORS[j % 6], lw=1.2,
                         label=a.name)
        axes[2].set_ylabel(f"actuated joint [{q_unit}]")
        axes[2].set_title("actuated joint travel", fontsize=10, loc="left")
        axes[2].legend(ncol=min(6, len(sizing.actuators)), fontsize=8, loc="upper right")
        axes[2].grid(True, alpha=0.3)
    axes[-1].set_xlabel("time t [s]")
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
