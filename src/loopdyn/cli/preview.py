"""``loopdyn preview`` and the ``--plot FILE.png`` option of ``inverse`` and ``simulate``.

``register(sub)`` adds the ``preview`` subcommand to the parser of :mod:`loopdyn.cli.app`;
``save_inverse_plot`` / ``save_simulation_plot`` (and ``loopdyn.cli.util.plot_target``) are what
those commands call for ``--plot``. Every bad input raises a :class:`~loopdyn.LoopdynError`
before anything is drawn or written (the CLI turns it into exit status 2, one line).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ..defaults import DEFAULT_PORT, DEFAULT_RATE, SHIPPED
from ..errors import InputError
from .models import RATING_HELP, add_model_options, closed_form, load_model, samples_of
from .util import check_output, nonnegative, port, rate, say

ROBOT_HELP = (f"a shipped robot ({', '.join(SHIPPED)}), a parametric .toml file or an "
              "assembly .json file; or a mechanism: an MJCF file (.xml), a URDF with loop "
              "closures (robot.yaml beside it, or --loops), a mechanism file (.json)")


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``preview`` subcommand."""
    pv = sub.add_parser(
        "preview", help="the robot (and its motion) in the browser through meshcat",
        description="Show the robot at home, or moving along TRAJ.csv, in the browser: on a "
        "local meshcat server (the URL is printed; Ctrl-C stops it), or as one "
        "self-contained page with --html. The motion plays at true speed and loops; "
        "play, pause, time scrubber and speed are under Open Controls -> Animations.")

    pv.add_argument("robot", metavar="MODEL", help=ROBOT_HELP)
    pv.add_argument("trajectory", metavar="TRAJ.csv", nargs="?",
                    help="trajectory CSV (default: the home pose): the platform pose, or a "
                    "mechanism's actuated joints or task frame; a mechanism's actuated "
                    "links are then coloured by the efforts of its inverse dynamics")
    pv.add_argument("--efforts", metavar="EFFORTS.csv", help="efforts CSV (t, f1..f6, as "
                    "written by inverse): actuated links coloured from low to high "
                    "|effort| relative to the actuator limit (Stewart platforms)")
    add_model_options(pv)
    pv.add_argument("--rating", metavar="NAME=EFFORT[:VELOCITY],...", help=RATING_HELP)
    pv.add_argument("--html", metavar="FILE", help="write one self-contained HTML page "
                    "(opens without network; FILE#t=1.5 opens paused at t = 1.5 s) instead "
                    "of serving")
    pv.add_argument("--port", type=port, default=DEFAULT_PORT, help="local port of the "
                    f"meshcat web server (default {DEFAULT_PORT}; auto: the first free one)")
    pv.add_argument("--open", action="store_true", help="open the viewer in the default "
                    "web browser")
    pv.add_argument("--rate", type=rate, default=DEFAULT_RATE, help="animation frames "
                    f"per second kept from the trajectory (default {DEFAULT_RATE:g})")
    pv.add_argument("--no-loop", action="store_true", help="play the motion once")
    pv.add_argument("--serve-for", type=nonnegative, metavar="SECONDS",
                    help="stop serving after this long (default: until Ctrl-C)")
    pv.add_argument("--quiet", action="store_true", help="no message but errors")
    pv.set_defaults(func=_cmd_preview)


def _cmd_preview(args: argparse.Namespace) -> int:
    model = load_model(args)
    if not closed_form(model):
        return _preview_mechanism(args, model)
    from ..fileutil import write_atomic
    from ..io.csvfiles import read_efforts, read_trajectory
    from ..viz.scene import build_scene

    html_path = None if args.html is None else Path(args.html)
    inputs = [args.robot, args.trajectory, args.efforts]
    if html_path is not None:
        check_output(html_path, inputs)
    if args.rate is not None and not args.rate > 0:
        raise InputError(None, "--rate", f"must be positive, got {args.rate:g}")
    if args.efforts is not None and args.trajectory is None:
        raise InputError(args.efforts, None, "--efforts needs the trajectory TRAJ.csv they "
                         "belong to")
    traj = None if args.trajectory is None else read_trajectory(args.trajectory)
    efforts = None if args.efforts is None else read_efforts(args.efforts)
    robot = model
    from ..limits import rate_robot, rating_option

    rate_robot(robot, rating_option(args.rating, [f"f{i + 1}" for i in range(len(robot.legs))],
                                    [leg.joint_names[leg.k] for leg in robot.legs]))
    if html_path is not None:
        check_output(html_path, robot.description.files())
    scene = build_scene(robot, traj, efforts, rate=args.rate)  # refuses unreachable poses
    if html_path is not None:
        from ..viz.meshcat_view import static_html

        write_atomic(html_path, static_html(scene, loop=not args.no_loop))
        say(args, f"wrote {html_path} (open it in a browser; no network needed)")
        return 0
    return _serve(scene, args)


def _preview_mechanism(args: argparse.Namespace, asm) -> int:
    """``loopdyn preview MODEL [TRAJ.csv]`` for a mechanism: the model's own visuals,
    posed by the tree's configuration from its inverse dynamics along TRAJ.csv (every
    sample solved before anything is drawn), actuated links coloured by the efforts."""
    from ..fileutil import write_atomic
    from ..viz.mechanism_scene import mechanism_scene, model_visuals

    html_path = None if args.html is None else Path(args.html)
    loops = getattr(args, "loops", None)
    if html_path is not None:
        check_output(html_path, [args.robot, args.trajectory, loops])
    if args.rate is not None and not args.rate > 0:
        raise InputError(None, "--rate", f"must be positive, got {args.rate:g}")
    if args.efforts is not None:
        raise InputError(args.efforts, None, "--efforts is for Stewart platforms: a "
                         "mechanism's efforts come from its inverse dynamics along TRAJ.csv "
                         "(leave --efforts out)")
    from ..limits import rated_mechanism, rating_option

    names = list(asm.mech.actuated)
    asm = asm.with_mechanism(rated_mechanism(asm.mech, rating_option(args.rating, names,
                                                                      names)))
    result = None
    if args.trajectory is not None:  # refuses a bad file or sample before any warning
        from ..mechanism.dynamics import inverse_trajectory

        use, s = samples_of(args.trajectory, asm.mech)
        result = inverse_trajectory(use, s.t, s.u, s.ud, s.udd, q_start=asm.q_home,
                                    source=s.source)
    visuals = model_visuals(args.robot, loops=loops)
    if html_path is not None:
        check_output(html_path, [asm.mech.source, visuals.source, *visuals.files])
    scene = mechanism_scene(asm, visuals, result, rate=args.rate)
    for note in scene.notes:
        say(args, f"note: {note}")
    if html_path is not None:
        from ..viz.meshcat_view import static_html

        write_atomic(html_path, static_html(scene, loop=not args.no_loop))
        say(args, f"wrote {html_path} (open it in a browser; no network needed)")
        return 0
    return _serve(scene, args)


def _serve(scene, args: argparse.Namespace) -> int:
    from ..viz.served import serve

    served = serve(scene, port=args.port, loop=not args.no_loop, open_browser=args.open)
    try:
        if not args.quiet:
            print(f"meshcat viewer of {scene.robot}: {served.url}  (Ctrl-C to stop)")
            for line in legend_lines(scene):
                print(line)
            sys.stdout.flush()
        end = None if args.serve_for is None else time.monotonic() + args.serve_for
        while end is None or time.monotonic() < end:
            time.sleep(0.2 if end is None else max(0.0, min(0.2, end - time.monotonic())))
            if served.process.poll() is not None:
                from ..errors import PreviewError

                raise PreviewError("the meshcat server stopped")
    finally:  # Ctrl-C (or SIGTERM, SIGHUP) ends serving: the server is stopped, and the
        served.close()  # command exits 128 + the signal like every other one
    return 0


def legend_lines(scene) -> list[str]:
    """The effort colours' legend as text (the served viewer has no page to show it)."""
    legend = scene.legend
    if legend is None:
        return []
    lines = [("actuated links coloured by |effort| / actuator limit: blue 0, yellow 50%, "
              "red 100%, magenta above")]
    source = getattr(legend, "source", "URDF")
    names = getattr(legend, "names", None)
    for j in range(len(legend.limits)):
        src = ((f"{source} <limit effort>" if source == "URDF" else source)
               if legend.from_urdf[j] else f"largest |f|: no {source} limit")
        who = f"leg {j + 1}" if names is None else names[j]
        lines.append(f"  {who}: limit {legend.limits[j]:.6g} {legend.units[j]} ({src}), "
                     f"peak {100 * legend.peak[j]:.0f}%")
    return lines


# --- --plot for inverse and simulate -------------------------------------------------------
def save_inverse_plot(path: Path | None, result, robot, traj=None, *, sizing=None,
                      efforts=None) -> None:
    """Write the figure of an ``inverse`` run to ``path`` (nothing when ``None``); with
    the run's sizing figures, its ratings and margins (efforts: those drawn)."""
    if path is None:
        return
    from ..viz.plots import figure_inverse, save_png

    save_png(figure_inverse(result, robot, traj, sizing=sizing, efforts=efforts), path)


def save_simulation_plot(path: Path | None, result, robot, efforts=None) -> None:
    """Write the figure of a ``simulate`` run to ``path`` (nothing when ``None``)."""
    if path is None or result.trajectory is None:
        return
    from ..viz.plots import figure_simulation, save_png

    save_png(figure_simulation(result, robot, efforts), path)
