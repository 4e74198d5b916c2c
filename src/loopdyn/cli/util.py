"""What every ``loopdyn`` command shares: the stop signals, progress, output checks and
the closing line on stderr.

It imports nothing heavy at module level (the parser and ``--help`` need none of it).
Every module of :mod:`loopdyn.cli` imports from here; this module imports none of them.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import signal
import sys
import threading
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from ..errors import STOP_SIGNALS as SIGNAL_NAMES
from ..errors import InputError, raise_interrupted
from ..fileutil import output_target

STOP_SIGNALS = tuple(getattr(signal, n) for n in SIGNAL_NAMES if hasattr(signal, n))


def catch_stop_signals() -> dict[int, object]:
    """Make SIGINT, SIGTERM and SIGHUP raise :class:`~loopdyn.errors.Interrupted` in the
    main thread (so ``finally`` blocks remove temporary files and stop child processes);
    a signal that whoever started us ignores (``nohup``, a background job) stays
    ignored. Returns the handlers replaced (none outside the main thread)."""
    from ..errors import forget_stop

    old: dict[int, object] = {}
    if threading.current_thread() is not threading.main_thread():
        return old
    forget_stop()
    for s in STOP_SIGNALS:
        handler = signal.getsignal(s)
        if handler is signal.SIG_IGN or handler is raise_interrupted:
            continue
        old[s] = handler
        signal.signal(s, raise_interrupted)
    return old


def ignore_stop_signals() -> None:
    """From now on a stop signal changes nothing (the command's outputs are complete)."""
    for s in STOP_SIGNALS:
        signal.signal(s, signal.SIG_IGN)


def restore_signals(old: dict[int, object]) -> None:
    """Put back the handlers :func:`catch_stop_signals` replaced."""
    for s, handler in old.items():
        signal.signal(s, handler)  # type: ignore[arg-type]


def interrupted_status(err: BaseException) -> int:
    """Print the one line for a stop signal and return the exit status 128 + signal."""
    from ..fileutil import written

    signum = getattr(err, "signum", signal.SIGINT)
    name = signal.Signals(signum).name
    done = written()  # this run's outputs
    if done:  # the signal came once the outputs were complete: say so
        print(f"loopdyn: interrupted by {name} after writing "
              f"{', '.join(map(str, done))} (complete)", file=sys.stderr)
    else:
        print(f"loopdyn: interrupted by {name}; no output written", file=sys.stderr)
    return 128 + int(signum)


class Progress:
    """A one-line progress counter on stderr, only when stderr is a terminal."""

    def __init__(self, label: str, quiet: bool, unit: str = "samples") -> None:
        self.label, self.unit = label, unit
        self.enabled = not quiet and sys.stderr.isatty()
        self.last = 0.0

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self.last > 0.2 or done == total:
            self.last = now
            sys.stderr.write(f"\r{self.label}: {done}/{total} {self.unit} ({100 * done // total}%)")
            if done == total:
                sys.stderr.write("\n")
            sys.stderr.flush()


def report_limits(args: argparse.Namespace, found: list, source: object) -> None:
    """Ratings exceeded: a warning line, or with ``--strict`` a refusal naming the first."""
    from ..errors import TrajectoryError

    if not found:
        return
    if args.strict:
        raise TrajectoryError(found[0].t, f"{found[0]} (--strict)", source=source)
    more = f" (and {len(found) - 1} more)" if len(found) > 1 else ""
    warnings.warn(f"{found[0]}{more}; --strict refuses such a run")


def say(args: object, text: str) -> None:
    """One line on stderr (``loopdyn: text``) unless the command was given ``--quiet``."""
    from ..fileutil import release_warnings

    release_warnings()  # the run's warnings so far, before this line
    if not getattr(args, "quiet", False):
        print(f"loopdyn: {text}", file=sys.stderr)


def shown(out: object) -> str:
    """An output's name in the closing line (``-`` is stdout)."""
    return "stdout" if str(out) == "-" else str(out)


def number(x: float) -> str:
    """A measured value for the closing lines: four significant digits."""
    return f"{x:.4g}"


def vector(values: Sequence[float]) -> str:
    return "[" + ", ".join(f"{v:.6g}" for v in values) + "]"


def output_times(t: Sequence[float], rate: float | None) -> object:
    """Output times at ``--rate`` over the span of the input samples ``t`` (None: at
    the input samples)."""
    if rate is None:
        return None
    import numpy as np

    if not 0 < rate <= MAX_RATE:
        raise InputError(None, "--rate", f"must be positive and at most {MAX_RATE:g}, got {rate}")
    n = int(np.floor((t[-1] - t[0]) * rate + 1e-9)) + 1
    if n > MAX_OUTPUT_ROWS:
        raise InputError(None, "--rate", f"{rate:g} Hz over {t[-1] - t[0]:g} s gives {n} rows, "
                         f"more than the {MAX_OUTPUT_ROWS} an output may have")
    return t[0] + np.arange(n) / rate


def check_output_folder(out: Path) -> None:
    """Refuse an output folder DIR whose parent does not exist (DIR itself is made, as an
    output file would be, not its folder) or that exists and is not a folder."""
    from ..errors import InputError

    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(out, None, f"output folder {parent} does not exist")
    if out.exists() and not out.is_dir():
        raise InputError(out, None, "exists and is not a folder")


def check_output(out: str | Path, inputs: Sequence[str | Path | None]) -> None:
    """Refuse an output that is one of the files the run reads (``inputs``: the files
    named on the command line, and once the robot is loaded every file its description
    was read from), a folder, a device, FIFO or socket (or a link to one), or in a
    folder that does not exist; ``-`` (stdout) is always fine. Called before the work,
    and again once the robot's own files are known."""
    if str(out) == "-":
        return
    target = output_target(out)
    for item in inputs:
        if item is None or str(item) == "-":
            continue
        p = Path(item)
        try:
            if p.is_dir() and (p / "assembly.json").is_file():  # a robot folder
                p = p / "assembly.json"
            same = target.exists() and p.exists() and os.path.samefile(target, p)
        except (OSError, ValueError):  # a name too long, a NUL: the reader will say so
            same = False
        if same:
            raise InputError(out, None, f"is also an input ({item}); refusing to overwrite "
                             "it")


# --- option values: checked when parsed (argparse ``type=``) ------------------------------
# Bounds that keep time and memory bounded; each message names the option (argparse adds
# "argument --name:") and says what is allowed.
MAX_RATE = 1e6  # [Hz] output rate
MAX_OUTPUT_ROWS = 2_000_000  # rows an output may have (duration x --rate)
MAX_SPEED = 1e3  # [m/s, rad/s] a start twist beyond this is no motion of a robot
MAX_WRENCH = 1e9  # [N, N m], as the CSV values (MAX_MAGNITUDE)


def _value(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"must be finite, got {text}")
    return x


def _checked(test, requirement: str):
    """An option type: a finite number for which ``test`` holds, else ``requirement``."""
    def check(text: str) -> float:
        x = _value(text)
        if not test(x):
            raise argparse.ArgumentTypeError(f"{requirement}, got {text}")
        return x
    return check


finite = _checked(lambda x: True, "must be finite")
positive = _checked(lambda x: x > 0, "must be positive")
nonnegative = _checked(lambda x: x >= 0, "must not be negative")
relative_tolerance = _checked(lambda x: 0 < x < 1, "must be between 0 and 1")
condition_bound = _checked(lambda x: x >= 1, "must be at least 1 (a condition number)")


def rate(text: str) -> float:
    x = positive(text)
    if x > MAX_RATE:
        raise argparse.ArgumentTypeError(f"must be at most {MAX_RATE:g} Hz, got {text}")
    return x


def within(limit: float, unit: str):
    """A finite value of magnitude at most ``limit``."""
    def check(text: str) -> float:
        x = _value(text)
        if abs(x) > limit:
            raise argparse.ArgumentTypeError(f"|{text}| is more than {limit:g} {unit}")
        return x
    check.__name__ = "value"
    return check


def whole(lo: int, hi: int, what: str = "a whole number"):
    """An option type: a whole number from ``lo`` to ``hi``."""
    def check(text: str) -> int:
        try:
            x = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not {what}: {text!r}") from None
        if not lo <= x <= hi:
            raise argparse.ArgumentTypeError(f"must be from {lo} to {hi}, got {text}")
        return x
    return check


_port_number = whole(1, 65535, "a port number")


def port(text: str) -> int | None:
    """A TCP port, or ``auto`` (None: the first free one from 7000 up)."""
    return None if text == "auto" else _port_number(text)


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (``loopdyn inverse: argument --dt:
    must be positive, got 0 (see loopdyn inverse --help)``), exit status 2, and which
    takes ``-2e5`` for a number, not an option (argparse's own test knows only ``-2``
    and ``-.5`` forms)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(
            r"^-(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?$")

    def error(self, message: str) -> NoReturn:
        text = " ".join(message.split())
        self.exit(2, f"{self.prog}: {text} (see {self.prog} --help)\n")


def plot_target(args: argparse.Namespace) -> Path | None:
    """The ``--plot`` file of ``args``, checked before the run (``None`` without it).

    Raises:
        InputError: Not a .png, a missing folder, or the same file as an input or output.
    """
    if getattr(args, "plot", None) is None:
        return None
    from ..viz.plots import check_png_target

    path = check_png_target(args.plot)
    for name in ("output", "trajectory", "efforts", "robot"):
        other = getattr(args, name, None)
        if other and Path(other).resolve() == path.resolve():
            raise InputError(path, None, f"--plot names the same file as {name}")
    return path


def late(module: str, name: str):
    """A command function looked up in ``module`` when the command runs (the parser is
    built once per process; a test may replace a command)."""
    def run(args: argparse.Namespace) -> int:
        return getattr(sys.modules[module], name)(args)
    return run


def check_limits(args: argparse.Namespace, robot, t, efforts, rates, source) -> None:
    """A version-1 robot's efforts and rates against its actuators' ratings: a warning
    line, or with ``--strict`` a refusal naming the first time (nothing is written)."""
    from ..limits import limit_violations

    report_limits(args, limit_violations(robot, t, efforts, rates), source)


def say_if_compiling(args: argparse.Namespace, samples: int | None = None) -> None:
    """Say on stderr that the kernels are about to be compiled, the first time after
    installing (whether or not stderr is a terminal: a silent minute looks like a hang);
    called once the inputs are read, so that a bad file still gets its one line. An
    inverse run of ``samples`` samples that the kernels built ahead of time serve
    compiles nothing (:mod:`loopdyn.dynamics.compiled`)."""
    if getattr(args, "quiet", False):
        return
    from ..dynamics import aot, compiled

    built = compiled.aot_module() is not None  # the kernels built at install
    if args.command == "inverse" and built and samples is not None:
        if samples <= compiled.AOT_SAMPLES:
            return  # nothing to compile, and numba not even imported
        built = False  # a long run: the JIT's threads
    from ..dynamics.kernels import cache_missing

    if cache_missing(args.command, served=aot.EXPORTED if built else ()):
        say(args, "compiling the numerical kernels (first run after installing; the "
            "next runs load them from the cache)")
