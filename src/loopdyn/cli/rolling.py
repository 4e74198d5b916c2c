"""``loopdyn rolling inverse|simulate``: the rolling robots of Sect. 12.5 on the command line.

``register(sub)`` adds the ``rolling`` subcommand to the main parser; errors are
``LoopdynError`` and reach ``loopdyn.cli.main``, which prints one line and exits 2.
Parsing imports nothing heavy: the commands import NumPy and the models when they run.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from ..defaults import DEFAULT_CASTER_ANGLE, DEFAULT_SLIP_TOLERANCE
from ..errors import InputError, TrajectoryError
from .util import MAX_SPEED, nonnegative, positive, rate, relative_tolerance, within

if TYPE_CHECKING:
    import numpy as np

ROBOT_HELP = "omni or diff-drive (shipped), or a rolling-robot .toml file"


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``rolling inverse`` and ``rolling simulate`` to the subparsers ``sub``."""
    rolling = sub.add_parser("rolling", help="rolling robots (Sect. 12.5): wheel torques "
                             "for a platform path, and back")
    rsub = rolling.add_subparsers(dest="rolling_command", required=True, metavar="COMMAND")
    caster = dict(type=within(1e3, "rad"), default=DEFAULT_CASTER_ANGLE, metavar="PSI",
                  help="diff-drive: caster angle at the first sample [rad] (default pi/2, "
                  "straight behind its swivel)")

    inv = rsub.add_parser("inverse", help="wheel torques for a platform path")
    inv.add_argument("robot", metavar="ROBOT", help=ROBOT_HELP)
    inv.add_argument("path", metavar="PATH.csv", help="platform path: t, x, y, sigma "
                     "[, omega, vx, vy, domega, ax, ay]")
    inv.add_argument("-o", "--output", required=True, metavar="TORQUES.csv")
    inv.add_argument("--caster-angle", **caster)
    inv.add_argument("--slip-tolerance", type=nonnegative, default=DEFAULT_SLIP_TOLERANCE,
                     metavar="X", help="diff-drive: sideways speed allowed, relative to "
                     f"the path's largest |v| + (l/2)|omega| (default {DEFAULT_SLIP_TOLERANCE:g})")
    inv.add_argument("--plot", metavar="FILE.png", help="also draw the path and the torques")
    inv.add_argument("--quiet", action="store_true", help="no closing line on stderr")
    inv.set_defaults(func=_cmd_inverse)

    sim = rsub.add_parser("simulate", help="platform path and wheel rates from wheel torques")
    sim.add_argument("robot", metavar="ROBOT", help=ROBOT_HELP)
    sim.add_argument("torques", metavar="TORQUES.csv", help="wheel torques: t, tau1, tau2"
                     "[, tau3]")
    sim.add_argument("-o", "--output", required=True, metavar="PATH.csv")
    sim.add_argument("--start", nargs=3, type=within(1e6, "m or rad"), metavar=("X", "Y", "SIGMA"),
                     default=(0.0, 0.0, 0.0), help="start pose, at rest (default 0 0 0)")
    sim.add_argument("--start-rates", nargs="+", type=within(MAX_SPEED, "rad/s"), metavar="THD",
                     help="initial wheel rates [rad/s], one per driven wheel")
    sim.add_argument("--caster-angle", **caster)
    sim.add_argument("--rate", type=rate, metavar="HZ", help="output rate (default: at "
                     "the torque samples' times)")
    sim.add_argument("--interpolation", choices=("cubic", "linear"), default="cubic",
                     help="torques between samples: cubic spline (default) or linear")
    sim.add_argument("--rtol", type=relative_tolerance, default=1e-10,
                     help="relative tolerance (DOP853)")
    sim.add_argument("--atol", type=positive, default=1e-12, help="absolute tolerance (DOP853)")
    sim.add_argument("--plot", metavar="FILE.png", help="also draw the path and the torques")
    sim.add_argument("--quiet", action="store_true", help="no closing line on stderr")
    sim.set_defaults(func=_cmd_simulate)


def _check_plot(args: argparse.Namespace, inputs: list[str]) -> Path | None:
    """The ``--plot`` target, checked before the run (a .png in an existing folder, not
    an input or the ``-o`` file)."""
    if args.plot is None:
        return None
    from ..viz.plots import check_png_target

    plot = check_png_target(args.plot)
    for other in inputs + [args.output]:
        if Path(other).resolve() == plot.resolve():
            raise InputError(plot, None, f"--plot names the same file as {other}")
    return plot


def _finite(args: argparse.Namespace, *names: str) -> None:
    import numpy as np

    for name in names:
        value = getattr(args, name)
        if value is not None and not np.all(np.isfinite(np.asarray(value, dtype=float))):
            raise InputError(None, "--" + name.replace("_", "-"), f"must be finite, got {value}")


def _rates_columns(rates: np.ndarray, angles: np.ndarray, psi: np.ndarray | None
                   ) -> dict[str, np.ndarray]:
    k = rates.shape[1]
    out = {f"thd{i + 1}": rates[:, i] for i in range(k)}
    out |= {f"th{i + 1}": angles[:, i] for i in range(k)}
    if psi is not None:
        out["psi"] = psi
    return out


def _cmd_inverse(args: argparse.Namespace) -> int:
    from ..fileutil import write_atomic
    from ..rolling.description import load_rolling
    from ..rolling.motion import inverse_path
    from ..rolling.paths import read_path, torques_text
    from .util import check_output, number, say, shown

    out = Path(args.output)
    check_output(out, [args.path, args.robot])
    plot = _check_plot(args, [args.path, args.robot])
    _finite(args, "caster_angle")
    robot = load_rolling(args.robot)
    path = read_path(args.path)
    result = inverse_path(robot, path, caster_angle=args.caster_angle,
                          slip_tolerance=args.slip_tolerance)
    write_atomic(out, torques_text(result.t, result.tau,
                                   _rates_columns(result.rates, result.angles, result.psi)))
    if plot is not None:
        from ..viz.plots import save_png

        save_png(rolling_figure(robot, path.t, path.x, path.y, path.sigma, result.t,
                                result.tau, "inverse dynamics"), plot)
    peak = abs(result.tau).max(axis=0)
    say(args, f"wrote {shown(out)} ({len(result.t)} rows, t {result.t[0]:g} to {result.t[-1]:g} s)"
        + ("" if plot is None else f" and {plot}") + "; peak |torque|: "
        + ", ".join(f"tau{i + 1} {number(v)} N m" for i, v in enumerate(peak)))
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    import numpy as np

    from ..fileutil import write_atomic
    from ..rolling.description import load_rolling
    from ..rolling.motion import simulate, torque_function
    from ..rolling.paths import path_text, read_torques
    from .util import check_output, output_times, say, shown

    out = Path(args.output)
    check_output(out, [args.torques, args.robot])
    plot = _check_plot(args, [args.torques, args.robot])
    _finite(args, "caster_angle", "start", "start_rates", "rate", "rtol", "atol")
    robot = load_rolling(args.robot)
    if args.start_rates is not None and len(args.start_rates) != robot.n_wheels:
        raise InputError(None, "--start-rates", f"{robot.name} has {robot.n_wheels} driven "
                         f"wheels: give {robot.n_wheels} rates, got {len(args.start_rates)}")
    torques = read_torques(args.torques, robot.n_wheels)
    t_out = output_times(torques.t, args.rate)
    for name in ("rtol", "atol"):
        if not getattr(args, name) > 0:
            raise InputError(None, f"--{name}", f"must be positive, got {getattr(args, name)}")
    try:
        result = simulate(robot, torques, t_out=t_out, start=tuple(args.start),
                          start_rates=args.start_rates, caster_angle=args.caster_angle,
                          interpolation=args.interpolation, rtol=args.rtol, atol=args.atol)
    except TrajectoryError as err:  # it names the time; add the file
        raise err.at_source(torques.source) from None
    p = result.path
    write_atomic(out, path_text(p, _rates_columns(result.rates, result.angles, result.psi)))
    if plot is not None:
        from ..viz.plots import save_png

        tau_of = torque_function(torques, args.interpolation)
        tau = np.array([tau_of(s) for s in p.t])
        save_png(rolling_figure(robot, p.t, p.x, p.y, p.sigma, p.t, tau, "forward dynamics"),
                 plot)
    say(args, f"wrote {shown(out)} ({len(p.t)} rows, {p.t[-1] - p.t[0]:g} s simulated)"
        + ("" if plot is None else f" and {plot}") + f"; final pose x {p.x[-1]:.6g} m, "
        f"y {p.y[-1]:.6g} m, sigma {p.sigma[-1]:.6g} rad")
    return 0


def rolling_figure(robot, t_path: np.ndarray, x: np.ndarray, y: np.ndarray, sigma: np.ndarray,
                   t_tau: np.ndarray, tau: np.ndarray, what: str):
    """A figure of two panels: the path of C with the heading every so often, and the
    wheel torques against time (Agg canvas, no pyplot)."""
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4.8), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    ax_path, ax_tau = fig.subplots(1, 2, width_ratios=(1, 1.3))
    title = robot.name if robot.name == robot.kind else f"{robot.name} ({robot.kind})"
    fig.suptitle(f"{title}: {what}")
    ax_path.plot(x, y, color="#1f77b4", lw=1.5, label="mass center C")
    span = max(float(np.ptp(x)), float(np.ptp(y)), 1e-3)
    every = max(1, len(x) // 12)
    hx, hy = np.cos(sigma[::every]), np.sin(sigma[::every])
    if robot.kind == "omni":  # σ is the direction of e₁ (toward wheel 1)
        label = "e1 (toward wheel 1)"
    else:
        label = "heading j (forward)"
    ax_path.quiver(x[::every], y[::every], hx, hy, angles="xy", scale_units="xy",
                   scale=12.0 / span, width=0.004, color="#d62728", label=label)
    ax_path.plot(x[:1], y[:1], "o", color="k", ms=5, label="start")
    half = 0.55 * span  # a square box around the whole path, equal axes
    cx, cy = 0.5 * (float(np.min(x)) + float(np.max(x))), 0.5 * (float(np.min(y)) + float(
        np.max(y)))
    ax_path.set_xlim(cx - half, cx + half)
    ax_path.set_ylim(cy - half, cy + half)
    ax_path.set_aspect("equal", adjustable="box")
    ax_path.set_xlabel("x [m]")
    ax_path.set_ylabel("y [m]")
    ax_path.set_title("path (world frame)")
    ax_path.grid(True, alpha=0.3)
    ax_path.legend(loc="best", fontsize=8)
    for i in range(tau.shape[1]):
        ax_tau.plot(t_tau, tau[:, i], lw=1.3, label=f"tau{i + 1} (wheel {i + 1})")
    ax_tau.set_xlabel("t [s]")
    ax_tau.set_ylabel("torque [N m]")
    ax_tau.set_title("wheel torques")
    ax_tau.grid(True, alpha=0.3)
    ax_tau.legend(loc="best", fontsize=8)
    return fig
