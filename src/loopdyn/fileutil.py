"""File access of loopdyn: inputs only from regular files (or ``-``, stdin read once),
within a size bound; outputs written atomically (a temporary file beside the target,
then renamed), or to stdout for ``-o -``."""

from __future__ import annotations

import os
import stat
import sys
import tempfile
from collections.abc import Callable, Iterable
from typing import BinaryIO
from pathlib import Path

from .errors import InputError


def write_atomic(path: str | os.PathLike[str],
                 text: str | Iterable[str] | Callable[[BinaryIO], None]) -> None:
    """Write ``text`` (a string, or pieces of it, or a function that writes bytes to a
    binary file) to ``path`` so that readers see the old file or the whole new one.

    Raises:
        InputError: The folder does not exist or cannot be written.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(path, None, f"output folder {folder} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    except OSError as err:
        raise InputError(path, None, f"cannot write: {err}") from None
    try:
        if callable(text):
            with os.fdopen(fd, "wb") as fb:
                text(fb)
        else:
            with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
                if isinstance(text, str):
                    fh.write(text)
                else:
                    for piece in text:
                        fh.write(piece)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600: give the usual permissions
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


MAX_INPUT_BYTES = 256 * 2**20
"""The largest input file read (256 MiB: some 1.3 million trajectory rows with the
derivative group); a larger one is refused before it is read."""

_stdin: list[bytes] = []  # what stdin held, read once for "-" (an input may be read twice)


def read_input(path: str | os.PathLike[str]) -> bytes:
    """The bytes of an input: a regular file, or ``-`` for stdin (read once, then kept,
    since a pipe cannot be read again). Devices, FIFOs, sockets and folders are refused
    by name before they are opened (opening a FIFO waits for a writer; a device may
    never end).

    Raises:
        InputError: No such file, not a regular file, too large, unreadable.
    """
    if str(path) == "-":
        if not _stdin:
            data = sys.stdin.buffer.read(MAX_INPUT_BYTES + 1)
            if len(data) > MAX_INPUT_BYTES:
                raise InputError("-", None, f"stdin holds more than {MAX_INPUT_BYTES // 2**20} "
                                 "MiB (the input size bound)")
            _stdin.append(data)
        return _stdin[0]
    p = Path(path)
    try:
        info = os.stat(p)
    except FileNotFoundError:
        raise InputError(p, None, "no such file") from None
    except (OSError, ValueError) as err:  # permission, a name too long, a NUL byte
        raise InputError(p, None, f"cannot read: {_reason(err)}") from None
    if stat.S_ISDIR(info.st_mode):
        raise InputError(p, None, "is a folder, expected a file")
    if not stat.S_ISREG(info.st_mode):
        raise InputError(p, None, "is not a regular file (a device, FIFO or socket); "
                         "inputs are read from files, or from stdin as '-'")
    if info.st_size > MAX_INPUT_BYTES:
        raise InputError(p, None, f"is {info.st_size / 2**20:.0f} MiB, more than the "
                         f"{MAX_INPUT_BYTES // 2**20} MiB inputs may be")
    try:
        with open(p, "rb") as fh:
            return fh.read(MAX_INPUT_BYTES + 1)
    except OSError as err:
        raise InputError(p, None, f"cannot read: {_reason(err)}") from None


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
