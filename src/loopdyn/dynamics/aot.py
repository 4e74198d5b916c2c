"""Ahead-of-time compilation of the inverse dynamics' kernels (run at install time).

A warm ``loopdyn inverse`` of a few hundred samples spends most of its time starting
numba, not computing: importing numba (some 0.3 s here) and, at the first call of any
cached kernel, loading numba's whole CPU target (its NumPy implementations, SciPy's
BLAS bindings: some 0.5 s). The kernels a short inverse run calls are therefore also
compiled ahead of time, from the same source (:mod:`loopdyn.dynamics.kernels`), into a
small extension module that needs NumPy alone at run time.

``setup.py`` calls :func:`build` when loopdyn is installed (``pip install``, editable
or not); where that cannot be done (no C compiler, a numba without ``numba.pycc``) the
install goes on and every run uses numba's JIT, as before. The module is named
``_aot_<hash>``, the hash that of ``kernels.py``'s bytes, so that a module built from
another version of the kernels is never loaded (:mod:`loopdyn.dynamics.compiled` picks
the module or the JIT).

    python -m loopdyn.dynamics.aot [DIR]   # build into DIR (default: next to this file)
"""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "kernels.py"

# The kernels built ahead of time: what every inverse run calls. Anything else (the
# simulator's kernels, the exact condition numbers of rare near-singular samples) stays
# with the JIT.
EXPORTED = ("closed_form_ups", "closed_form_rus", "closed_form_sru", "batch_kinematics",
            "batch_efforts")


def source_hash(source: Path = SOURCE) -> str:
    """The first 16 hex digits of the SHA-256 of the kernels' source file."""
    return hashlib.sha256(source.read_bytes()).hexdigest()[:16]


def module_name(source: Path = SOURCE) -> str:
    """The extension module's name for this source: ``_aot_<hash>``."""
    return f"_aot_{source_hash(source)}"


def signatures() -> dict[str, object]:
    """numba signatures of the exported kernels, as the Python callers call them: every
    array C-contiguous, float64 unless said (see the kernels' module docstring)."""
    from numba import types
    from numba.core.typing import signature

    def a(ndim: int, dtype=types.float64) -> types.Array:
        return types.Array(dtype, ndim, "C")

    f8, i8 = types.float64, types.int64
    closed = signature(types.none, a(1), a(2), f8, a(1), a(2), a(1), a(2), a(1), a(3), a(2),
                       a(2), a(1, types.boolean), i8, i8)
    return {
        "closed_form_ups": closed,
        "closed_form_rus": closed,
        "closed_form_sru": closed,
        "batch_kinematics": signature(
            i8, a(4), a(3), a(3), a(2, types.boolean), a(3), a(2), a(1, i8), a(3), a(2),
            a(2), a(2), a(4), a(3), a(3), a(3), a(1), a(1), a(1), a(2), a(1), a(2), i8, i8),
        "batch_efforts": signature(types.none, a(4), a(3), a(2), a(3), a(2), f8, a(1), a(2),
                                   a(2), a(2), a(2)),
    }


def build(output_dir: Path = HERE) -> Path:
    """Compile the exported kernels into ``output_dir/_aot_<hash>.<ext suffix>``.

    Raises:
        ImportError: numba has no ``numba.pycc``.
        Exception: whatever the compiler or linker raise (the caller decides to go on).
    """
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numba.pycc's deprecation notice
        from numba.pycc import CC

    from . import kernels

    cc = CC(module_name())
    cc.output_dir = str(output_dir)
    cc.verbose = False
    sigs = signatures()
    for name in EXPORTED:
        cc.export(name, sigs[name])(getattr(kernels, name).py_func)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cc.compile()
    return Path(cc.output_file)


if __name__ == "__main__":
    out = build(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)
    print(out)
