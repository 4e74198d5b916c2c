"""Atomic file output: write to a temporary file beside the target, then rename."""

from __future__ import annotations

import os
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
