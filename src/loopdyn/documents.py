"""TOML and JSON inputs parsed, with one-line errors: a TOML text's table, a JSON file
read as an input (:func:`loopdyn.fileutil.read_input_text`) and parsed, and a JSON
document, an object that names its ``format``. A malformed file is refused naming the
file (and the line of a JSON syntax error), never with the parser's traceback.
"""

from __future__ import annotations

import os
from pathlib import Path

from .errors import InputError
from .fileutil import read_input_text


def read_toml(text: str, source: str | Path) -> dict:
    """The table of a TOML text (``source`` names the file in errors).

    Raises:
        InputError: Malformed TOML (the parser's message), or nested too deeply.
    """
    import tomllib

    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise InputError(source, None, f"malformed TOML: {err}") from None
    except RecursionError:
        raise InputError(source, None, "malformed TOML: nested too deeply") from None


def read_json(path: str | os.PathLike[str]) -> object:
    """A JSON input file, parsed (one line naming the file and line when malformed).

    Raises:
        InputError: as :func:`read_input_text`, or malformed JSON (nested too deeply,
            an integer too long).
    """
    import json

    text = read_input_text(path)
    try:
        return json.loads(text)
    except json.JSONDecodeError as err:
        raise InputError(path, f"line {err.lineno}", f"malformed JSON: {err.msg}") from None
    except (RecursionError, ValueError) as err:  # nesting too deep, an integer too long
        raise InputError(path, None, f"malformed JSON: {type(err).__name__}: "
                         f"{str(err)[:200]}") from None


def read_json_document(path: str | os.PathLike[str], fmt: str) -> dict:
    """A JSON file that must be an object whose ``format`` is ``fmt``.

    Raises:
        InputError: as :func:`read_json`; not an object; another format.
    """
    data = read_json(path)
    if not isinstance(data, dict):
        raise InputError(path, None, "expected a JSON object")
    if data.get("format") != fmt:
        raise InputError(path, "format", f"expected '{fmt}', got {data.get('format')!r}")
    return data
