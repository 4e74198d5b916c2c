"""File access of loopdyn: inputs only from regular files (or ``-``, stdin read once),
within a size bound; outputs written atomically (a temporary file beside the target,
then renamed), or to stdout for ``-o -``.

What a command of the command line must remember while it runs (the outputs it has
completed, what stdin held) belongs to that run: :func:`command_run`, opened by
``loopdyn.cli.main`` for each call, so that nothing of one call reaches the next."""

from __future__ import annotations

import contextlib
import contextvars
import os
import stat
import sys
import tempfile
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import BinaryIO

from .errors import InputError, stops_held

_pending: list[list[tuple[str, Path]]] = []  # open write_together blocks: (temp, target);
# each block is closed by its own with statement, so none outlives the call that opened it


class CommandRun:
    """What one run of a command remembers while it runs.

    Attributes:
        written: The outputs renamed into place so far, in order (the command's last
            words on a stop signal name them as complete).
        stdin: What stdin held, once an input named ``-`` has been read (a pipe cannot
            be read twice, and a command may read an input twice), else ``None``.
        inputs: Every file read so far (:func:`read_input`, :func:`note_input`): the
            command's own and every file its model reads; no output may replace one.
    """

    def __init__(self) -> None:
        self.written: list[Path] = []
        self.stdin: bytes | None = None
        self.inputs: list[tuple[Path, os.stat_result]] = []
        self.warnings: list[str] = []  # shown when the run succeeds (see held_warning)


_RUN: contextvars.ContextVar[CommandRun | None] = contextvars.ContextVar("loopdyn_run",
                                                                          default=None)
_API_STDIN: list[bytes] = []  # stdin read by library code outside any command run


@contextlib.contextmanager
def command_run() -> Iterator[CommandRun]:
    """One run of a command: within the block, the outputs written and stdin are
    recorded in the :class:`CommandRun` it yields, and in no other (a second run in the
    same process, even a nested one, starts with nothing written and stdin unread)."""
    run = CommandRun()
    token = _RUN.set(run)
    try:
        yield run
    finally:
        _RUN.reset(token)


def written() -> list[Path]:
    """The outputs the current command run has completed so far (none outside a run:
    library code is not told of files it wrote before)."""
    run = _RUN.get()
    return list(run.written) if run is not None else []


def note_input(path: Path, info: os.stat_result | None = None) -> None:
    """Record a file the current command run reads (a model's URDF, an MJCF
    ``<include>``, a mesh): no output of the run may replace it (:func:`write_atomic`)."""
    run = _RUN.get()
    if run is None:
        return
    try:
        info = os.stat(path) if info is None else info
    except (OSError, ValueError):
        return
    run.inputs.append((Path(path), info))


def _an_input(path: Path) -> Path | None:
    """The input of the current run that ``path`` (an output's target) is, if any."""
    run = _RUN.get()
    if run is None or not run.inputs:
        return None
    try:
        info = os.stat(path)
    except (OSError, ValueError):
        return None  # not there yet: no input
    for name, seen in run.inputs:
        if (seen.st_dev, seen.st_ino) == (info.st_dev, info.st_ino):
            return name
    return None


def held_warning(line: str) -> bool:
    """Keep a warning line of the current command run until the run says its next line
    or ends well (:func:`release_warnings`); a run that fails says only its one line.
    False outside a run (the caller shows it)."""
    run = _RUN.get()
    if run is None:
        return False
    run.warnings.append(line)
    return True


def release_warnings(show: bool = True) -> None:
    """Print (``show``) or drop the current run's held warnings."""
    run = _RUN.get()
    if run is None:
        return
    lines, run.warnings = run.warnings, []
    if show:
        for line in lines:
            print(line, file=sys.stderr)


def _count_written(path: Path) -> None:
    run = _RUN.get()
    if run is not None:
        run.written.append(path)


@contextlib.contextmanager
def write_together() -> Iterator[None]:
    """Within the block, :func:`write_atomic` leaves each file under its temporary name;
    when the block ends normally all are renamed to their targets, and when it raises
    (a bad input, a full disk, a stop signal) all are removed: a command that writes
    several files (``--plot``, ``export``) writes all or none."""
    _pending.append([])
    try:
        yield
    except BaseException:
        for tmp, _ in _pending.pop():
            remove_if_there(tmp)
        raise
    done = _pending.pop()
    try:
        for k, (tmp, target) in enumerate(done):
            with stops_held():
                os.replace(tmp, target)
                _count_written(target)
    except BaseException:
        for tmp, _ in done[k:]:
            remove_if_there(tmp)
        raise


def remove_if_there(path: str) -> None:
    """Remove the file ``path`` if it is there (a temporary file, in a clean-up)."""
    try:
        os.unlink(path)
    except OSError:
        pass


def output_target(path: str | os.PathLike[str]) -> Path:
    """Where an output named ``path`` is written: the file a symbolic link points to
    (the link is kept), else ``path``.

    Raises:
        InputError: The name is, or links to, something other than a regular file (a
            device, FIFO, socket or folder), or a link to nothing; its folder is missing.
    """
    if not str(path):
        raise InputError("''", None, "an empty name is no output file")
    path = named = Path(path)
    try:
        link = ""
        if path.is_symlink():
            path = Path(os.path.realpath(path))
            link = f"links to {path}, which "
            if not path.exists():
                raise InputError(named, None, f"{link}does not exist")
        if path.is_dir():
            raise InputError(named, None, f"{link or ''}is a folder, expected a file name")
        if path.exists() and not path.is_file():
            raise InputError(named, None, f"{link or 'exists and '}is not a regular file (a "
                             "device, FIFO or socket): refusing to write to it")
    except (OSError, ValueError) as err:
        raise InputError(named, None, f"cannot write: {_reason(err)}") from None
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(path, None, f"output folder {folder} does not exist")
    return path


def write_atomic(path: str | os.PathLike[str],
                 text: str | Iterable[str] | Callable[[BinaryIO], None]) -> None:
    """Write ``text`` (a string, or pieces of it, or a function that writes bytes to a
    binary file) to ``path`` so that readers see the old file or the whole new one;
    ``-`` writes to stdout.

    Raises:
        InputError: The target is not a regular file, the folder does not exist or
            cannot be written.
    """
    if str(path) == "-":
        _write_to(sys.stdout.buffer, text)
        sys.stdout.buffer.flush()
        return
    path = output_target(path)
    source = _an_input(path)
    if source is not None:
        raise InputError(path, None, f"is also an input of this run ({source}); refusing "
                         "to overwrite it")
    tmp = None
    try:
        with stops_held():  # a stop comes after the name is known, not before
            fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp",
                                       dir=path.parent)
        with os.fdopen(fd, "wb") as fb:
            _write_to(fb, text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600: give the usual permissions
        with stops_held():
            if _pending:
                _pending[-1].append((tmp, path))
            else:
                os.replace(tmp, path)
                _count_written(path)
    except BaseException as err:
        if tmp is not None:
            remove_if_there(tmp)
        if isinstance(err, OSError):  # a full disk, a file too large, ...
            raise InputError(path, None, f"cannot write: {_reason(err)}") from None
        raise


def _write_to(fb: BinaryIO, text: str | Iterable[str] | Callable[[BinaryIO], None]) -> None:
    if callable(text):
        text(fb)
    elif isinstance(text, str):
        fb.write(text.encode("utf-8"))
    else:
        for piece in text:
            fb.write(piece.encode("utf-8"))


MAX_INPUT_BYTES = 256 * 2**20
"""The largest input file read (256 MiB: some 1.3 million trajectory rows with the
derivative group); a larger one is refused before it is read."""

def read_input(path: str | os.PathLike[str]) -> bytes:
    """The bytes of an input: a regular file, or ``-`` for stdin (read once, then kept
    for the rest of the command run, or of the process outside one, since a pipe cannot
    be read again). Devices, FIFOs, sockets and folders are refused
    by name before they are opened (opening a FIFO waits for a writer; a device may
    never end).

    Raises:
        InputError: No such file, not a regular file, too large, unreadable.
    """
    if str(path) == "-":
        return _read_stdin()
    p = Path(path)
    info = _input_stat(p)
    try:
        with open(p, "rb") as fh:
            data = fh.read(MAX_INPUT_BYTES + 1)
    except OSError as err:
        raise InputError(p, None, f"cannot read: {_reason(err)}") from None
    note_input(p, info)
    return data


def _input_stat(p: Path, what: str = "") -> os.stat_result:
    """The stat of an input file, refused unless a regular file within the size bound
    (``what``: how the message names it, e.g. ``mesh file``)."""
    name = f"{what} {p}".strip() if what else p
    try:
        info = os.stat(p)
    except FileNotFoundError:
        raise InputError(name, None, "no such file") from None
    except (OSError, ValueError) as err:  # permission, a name too long, a NUL byte
        raise InputError(name, None, f"cannot read: {_reason(err)}") from None
    if stat.S_ISDIR(info.st_mode):
        raise InputError(name, None, "is a folder, expected a file")
    if not stat.S_ISREG(info.st_mode):
        raise InputError(name, None, "is not a regular file (a device, FIFO or socket); "
                         "inputs are read from files, or from stdin as '-'")
    if info.st_size > MAX_INPUT_BYTES:
        raise InputError(name, None, f"is {info.st_size / 2**20:.0f} MiB, more than the "
                         f"{MAX_INPUT_BYTES // 2**20} MiB inputs may be")
    return info


def check_input(path: str | os.PathLike[str], what: str = "") -> Path:
    """An input another library will open (MuJoCo's includes and meshes): checked as
    :func:`read_input` checks one (a regular file within the size bound, never a FIFO
    that would block) and recorded as an input of the run; not read.

    Raises:
        InputError: As :func:`read_input`.
    """
    p = Path(path)
    note_input(p, _input_stat(p, what))
    return p


def _read_stdin() -> bytes:
    """stdin, read the first time and kept in the command run (or the process)."""
    run = _RUN.get()
    kept = run.stdin if run is not None else (_API_STDIN[0] if _API_STDIN else None)
    if kept is None:
        kept = sys.stdin.buffer.read(MAX_INPUT_BYTES + 1)
        if len(kept) > MAX_INPUT_BYTES:
            raise InputError("-", None, f"stdin holds more than {MAX_INPUT_BYTES // 2**20} "
                             "MiB (the input size bound)")
        if run is not None:
            run.stdin = kept
        else:
            _API_STDIN[:] = [kept]
    return kept


def read_input_text(path: str | os.PathLike[str]) -> str:
    """:func:`read_input` decoded as UTF-8 (a leading byte-order mark dropped).

    Raises:
        InputError: as :func:`read_input`, or not UTF-8 text.
    """
    data = read_input(path)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise InputError(path, None, f"not UTF-8 text (byte {err.start})") from None


def _reason(err: BaseException) -> str:
    """The operating system's words for an error, without the file name repeated."""
    return getattr(err, "strerror", None) or str(err)


@contextlib.contextmanager
def captured_stderr() -> Iterator[list[str]]:
    """The process's standard error (file descriptor 2, where C++ parsers write) sent to
    a temporary file for the block; yields a list that holds what was written once the
    block ends. For the parsers of model files only (a line of theirs would come before
    loopdyn's one line, or after a success)."""
    said: list[str] = []
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError, AttributeError):  # no descriptor 2: nothing to keep out
        yield said
        return
    with tempfile.TemporaryFile(mode="w+b") as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield said
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            said.append(sink.read(1 << 16).decode("utf-8", "replace"))
