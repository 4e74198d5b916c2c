"""The one error family of loopdyn: every error raised on purpose is a LoopdynError."""

from __future__ import annotations

import contextlib
from collections.abc import Iterable, Iterator


class LoopdynError(Exception):
    """Base class for every error loopdyn raises on purpose."""


class InputError(LoopdynError):
    """A file or value given by the user is malformed or inconsistent.

    Attributes:
        path: The file concerned (or ``None`` for values given in code).
        where: The row, key or element inside it (or ``None``).
        reason: What is wrong, in one line.
    """

    def __init__(self, path: object | None, where: str | None, reason: str) -> None:
        parts = [str(p) for p in (path, where) if p is not None]
        prefix = ": ".join(parts)
        super().__init__(f"{prefix}: {reason}" if prefix else reason)
        self.path, self.where, self.reason = path, where, reason


class ModelError(LoopdynError):
    """A robot description is well formed but does not make a valid robot."""


class ClosureError(ModelError):
    """A mechanism's loops cannot be closed from the pose given (the closure is named)."""


class AssemblyError(ModelError):
    """The legs do not close on the platform at the home pose."""

    def __init__(self, leg: str, residual: float, source: object | None = None) -> None:
        prefix = f"{source}: " if source else ""
        super().__init__(
            f"{prefix}leg {leg}: q_home does not close the loop at home (residual "
            f"{residual:.3e}, must be below 1e-9)"
        )
        self.leg, self.residual, self.source = leg, residual, source


class TrajectoryError(LoopdynError):
    """A trajectory sample the robot cannot follow.

    Attributes:
        t: Time of the sample [s]; ``index``: its 0-based index, if known;
        source: The trajectory file, if any; ``message``: what is wrong.
    """

    def __init__(self, t: float, message: str, *, index: int | None = None,
                 source: object | None = None) -> None:
        where = f"t={t:.6g} s" if index is None else f"sample {index + 1} (t={t:.6g} s)"
        prefix = f"{source}: " if source is not None else ""
        super().__init__(f"{prefix}{where}: {message}")
        self.t, self.index, self.source, self.message = t, index, source, message

    def at(self, index: int, source: object | None) -> "TrajectoryError":
        """The same error, naming the sample index and the file."""
        return type(self)(self.t, self.message, index=index, source=source)

    def at_source(self, source: object | None) -> "TrajectoryError":
        """The same error, naming the file (for errors at a time between samples)."""
        return type(self)(self.t, self.message, index=self.index, source=source)


class WorkspaceError(TrajectoryError):
    """The platform pose is out of reach: some leg cannot close its loop."""


class JointLimitError(TrajectoryError):
    """A leg joint is past its limit."""


class SingularConfigurationError(TrajectoryError):
    """The configuration is singular or near-singular (conditioning beyond the threshold)."""


class BranchLostError(TrajectoryError):
    """The assembly branch could not be followed continuously."""


class PreviewError(LoopdynError):
    """The viewer cannot be shown: its port is in use, no browser is found, …"""


class InfeasiblePathError(TrajectoryError):
    """A rolling robot cannot follow the path (a differential drive moving sideways)."""


def did_you_mean(word: object, choices: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` naming the nearest of ``choices`` to a misspelt ``word``,
    or an empty string when none is near (for the messages of the errors above)."""
    import difflib

    near = difflib.get_close_matches(str(word), sorted(choices), n=1)
    return f" (did you mean '{near[0]}'?)" if near else ""


class Interrupted(KeyboardInterrupt):
    """A stop signal (SIGINT, SIGTERM or SIGHUP) reached the command line: the command
    stops, removes what it had begun to write, and exits with 128 + the signal number.
    A ``KeyboardInterrupt``, so that code which stops cleanly on Ctrl-C does on all three."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


STOP_SIGNALS = ("SIGINT", "SIGTERM", "SIGHUP")  # the signals a command stops cleanly on


_held = [0, 0]  # [depth of the open stops_held blocks, the stop signal they hold or 0]
_received = [0]  # the stop signal received since the handlers were put in place, or 0


def stop_received() -> int:
    """The stop signal :func:`raise_interrupted` received since :func:`forget_stop` (the
    start of the command), or 0. Whatever error follows it (a library may turn the
    :class:`Interrupted` raised inside it into its own error: NumPy, stopped while it
    imports its C extensions, raises ImportError), the command stopped on that signal."""
    return _received[0]


def forget_stop() -> None:
    """A new command starts: no stop signal received yet."""
    _received[0] = 0


def raise_interrupted(signum: int, frame: object) -> None:
    """The command line's handler of the stop signals: one stop (the clean-up that
    follows is not itself interrupted by a second Ctrl-C), as an :class:`Interrupted`;
    within :func:`stops_held`, raised when the block ends."""
    import signal

    for name in STOP_SIGNALS:
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_IGN)
    _received[0] = _received[0] or signum
    if _held[0]:
        _held[1] = signum
        return
    raise Interrupted(signum)


@contextlib.contextmanager
def stops_held() -> Iterator[None]:
    """A stop signal (handled by :func:`raise_interrupted`) that arrives within the
    block is raised when the block ends, not inside it. For the steps that must not be
    cut in two: a temporary file made but its name not yet known to the code that
    removes it, a file renamed into place but not yet counted as written.

    Held here, in the handler, and not by blocking the signals: any thread of the
    process (BLAS's, numba's) may receive a signal, and Python runs the handler in the
    main thread at its next instruction, blocked there or not."""
    _held[0] += 1
    try:
        yield
    finally:
        _held[0] -= 1
        if not _held[0] and _held[1]:
            signum, _held[1] = _held[1], 0
            raise Interrupted(signum)
