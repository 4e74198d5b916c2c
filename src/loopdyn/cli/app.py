"""The ``loopdyn`` program: its parser (each command module registers its command) and
``main(argv)``, which returns the exit status: 0 on success, 2 on bad input (one line
on stderr naming the file and the row or time sample), 1 for a defect of loopdyn, 128 +
the signal after SIGINT, SIGTERM or SIGHUP (130, 143, 129). Parsing the arguments
imports nothing heavy: each command imports what it needs when it runs.
"""

from __future__ import annotations

import argparse
import functools
import os
import sys
import warnings
from collections.abc import Sequence

from .._version import __version__
from ..errors import Interrupted, LoopdynError, stop_received
from ..fileutil import command_run, held_warning, release_warnings
from .util import (
    Parser,
    catch_stop_signals,
    ignore_stop_signals,
    interrupted_status,
    restore_signals,
)


@functools.cache
def build_parser() -> argparse.ArgumentParser:
    """The parser of every command (built once per process; each command module
    registers its own)."""
    from . import (
        assemble,
        envelope,
        excite,
        export,
        identify,
        info,
        inverse,
        preview,
        retime,
        rolling,
        simulate,
    )

    p = Parser(prog="loopdyn", description="Dynamics of parallel robots "
                                "(Angeles, ch. 12) on Pinocchio.")
    p.add_argument("--version", action="version", version=f"loopdyn {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in (inverse, simulate, export, info, assemble, preview, rolling, envelope,
                    retime, identify, excite):
        command.register(sub)
    _add_debug(p)
    return p


def _add_debug(parser: argparse.ArgumentParser) -> None:
    """``--debug`` on every command (after its name, where users type options)."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    for action in subs:
        for child in set(action.choices.values()):
            _add_debug(child)
    if not subs:
        parser.add_argument("--debug", action="store_true", help="show the traceback of an "
                            "unexpected error (also: environment LOOPDYN_DEBUG=1)")


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning as loopdyn's line, held until the run's next line or its good end (a
    run that fails says one line only: :func:`loopdyn.fileutil.held_warning`)."""
    text = f"loopdyn: warning: {message}"
    if not held_warning(text):
        print(text, file=sys.stderr)


def main(argv: Sequence[str] | None = None, *, exiting: bool = False) -> int:
    """Run one command; return its exit status. ``exiting``: the process ends after
    this (the console script): a stop signal from now on is ignored rather than the
    caller's handlers put back, since the outputs are complete.

    Each call is a run of its own (:func:`loopdyn.fileutil.command_run`): the outputs it
    names on a stop signal and what it read from stdin are its own, its warnings are
    shown even where an earlier call showed the same one, and the stop-signal handlers
    and warning settings of the caller are put back when it returns."""
    old_handlers = catch_stop_signals()
    try:
        with command_run():
            try:
                with warnings.catch_warnings():  # the caller's filters and showwarning
                    return _run(argv)
            except KeyboardInterrupt as err:  # a stop as the run ends: still this run's
                return interrupted_status(err)
    finally:
        if exiting:
            ignore_stop_signals()
        else:
            restore_signals(old_handlers)


def _run(argv: Sequence[str] | None) -> int:
    """:func:`main`'s command, with every error turned into its one line and status."""
    args = None
    try:
        try:
            args = build_parser().parse_args(argv)
        except SystemExit as done:  # --help, --version, or an argument error (one line)
            return done.code if isinstance(done.code, int) else 2
        warnings.showwarning = _show_warning
        _no_empty_names(args)
        status = int(args.func(args))
        release_warnings(show=status == 0)
        return status
    except Exception as err:
        release_warnings(show=False)  # one line: the error's
        if stop_received():  # the error is the stop's, turned into another by a library
            return interrupted_status(Interrupted(stop_received()))
        return _error_status(err, args)
    except KeyboardInterrupt as err:  # SIGINT, SIGTERM, SIGHUP (Interrupted)
        release_warnings(show=False)
        return interrupted_status(err)


def _no_empty_names(args: argparse.Namespace) -> None:
    """An output or input named by the empty string (``-o ''``: ``Path('')`` is the
    current folder) is refused, naming the option."""
    from ..errors import InputError

    for option in ("output", "report", "plot", "robot", "trajectory", "efforts", "spec",
                   "loops"):
        if getattr(args, option, None) == "":
            flag = {"output": "-o", "robot": "MODEL", "trajectory": "TRAJ.csv",
                    "efforts": "EFFORTS.csv", "spec": "SPEC.toml"}.get(option, f"--{option}")
            raise InputError(None, flag, "an empty name names no file")


def _error_status(err: Exception, args: argparse.Namespace | None) -> int:
    """The one line and exit status of an error that ended a command: 2 for bad input
    (loopdyn's own errors, a file the system would not give us), 1 for a defect."""
    debug = getattr(args, "debug", False)
    if isinstance(err, LoopdynError):
        text = " ".join(str(err).split())
        print(f"loopdyn: {text}", file=sys.stderr)
        return 2
    if isinstance(err, OSError):  # a file named by the user that the system would not give
        if debug:
            raise err
        name = f"{err.filename}: " if err.filename is not None else ""
        print(f"loopdyn: {name}{err.strerror or err}", file=sys.stderr)
        return 2
    if debug or os.environ.get("LOOPDYN_DEBUG", "") not in ("", "0"):
        raise err
    text = " ".join(f"{type(err).__name__}: {err}".split())[:500]
    print(f"loopdyn: internal error (a defect of loopdyn, please report it): {text}; "
          "run again with --debug for the traceback", file=sys.stderr)
    return 1
