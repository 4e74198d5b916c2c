"""Ahead-of-time compilation of the compiled kernels (run at install time).

A warm ``loopdyn inverse`` of a few hundred samples spends most of its time starting
numba, not computing: importing numba (some 0.3 s here) and, at the first call of any
cached kernel, loading numba's whole CPU target (its NumPy implementations, SciPy's
BLAS bindings: some 0.5 s). The mechanism engine's kernels take some 40 s to compile
by numba's JIT at their first use, and each call of a JIT kernel costs some µs of type
dispatch, a large part of a control loop's budget. The kernels a
run calls are therefore also compiled ahead of time, from the same sources, into small
extension modules that need NumPy alone at run time. Two units, each one module:

- :data:`INVERSE`: the Stewart inverse dynamics (:mod:`loopdyn.dynamics.kernels`:
  the closed-form leg solutions, the batched kinematics and efforts), into
  ``loopdyn.dynamics``;
- :data:`MECHANISM`: the mechanism engine (:mod:`loopdyn.mechanism.tree_kernels`:
  ``chain`` and ``efforts``), into ``loopdyn.mechanism``. Its source is read from its
  file, not imported through its package (which needs Pinocchio: the build
  environment has numba and NumPy only).

``setup.py`` calls :func:`build` for each unit when loopdyn is installed (``pip
install``, editable or not); where that cannot be done (no C compiler, a numba without
``numba.pycc``) the install goes on and every run uses numba's JIT, as before. A module
is named ``_aot_<hash>``, the hash that of its source files' bytes (the entry points'
module and the helpers' it imports, :func:`unit_files`), so that a module built from
another version of the kernels is never loaded
(:func:`loopdyn.dynamics.compiled.aot_module` picks the module or the JIT). The same
hash keeps numba's JIT cache honest (:func:`fresh_jit_cache`).

    python -m loopdyn.dynamics.aot [DIR]   # build both into DIR (default: their packages)
"""

from __future__ import annotations

import hashlib
import importlib
import sys
import types
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "kernels.py"


def source_hash(*sources: Path) -> str:
    """The first 16 hex digits of the SHA-256 of kernels' source files (their bytes, in
    order)."""
    h = hashlib.sha256()
    for source in sources:
        h.update(source.read_bytes())
    return h.hexdigest()[:16]


# The kernels' arguments, in order, as the Python callers pass them: "f2" a C-contiguous
# float64 array of two dimensions ("i" int64, "b" boolean), "f" a float64, "n" an int64;
# each with its return type (None: none).
_CLOSED_FORM = (None, "f1 i2 f3 f2 f2 b1 n n")  # (the leg's buffer L, its places P, ...)
INVERSE_ARGUMENTS = {  # (the Stewart inverse kernels)
    "closed_form_ups": _CLOSED_FORM,
    "closed_form_rus": _CLOSED_FORM,
    "closed_form_sru": _CLOSED_FORM,
    "batch_kinematics": ("n", "f1 b2 i1 f1 i2 n n"),  # (G, prism, ks, X, P, start, stop)
    "batch_efforts": (None, "f4 f3 f2 f3 f2 f f1 f2 f2 f2 f2"),
}
TREE_ARGUMENTS = {  # (the mechanism engine's: tree_kernels.chain, .efforts, .modes)
    # (the buffers MF MI RF RI BF BI, the places P, then start, stop, base)
    "chain": ("n", "f1 i1 f1 i1 f1 i1 i2 n n n"),
    "efforts": (None, "f1 i1 f1 i1 f1 i1 i2 n n n"),
    "modes": (None, "f3 f2 f1 f1 i1 n n f1 i1"),
}
# The kernels built ahead of time for the Stewart engines: what every inverse run calls.
# Anything else (the simulator's kernels, the exact condition numbers of rare
# near-singular samples) stays with the JIT.
EXPORTED = tuple(INVERSE_ARGUMENTS)
# The simulator's kernels, which always run on numba's JIT: an editable install caches
# their JIT build too (warm_jit).
SIMULATE_ARGUMENTS = {
    "batch_closure": (None, "f4 f3 f3 b2 f3 f2 f3 f4 f3"),
    "batch_forward": (None, "f4 f3 f4 f3 f2 f f2 f2"),
    "state_bound": (None, "f3 f2 f1 f2 f1 f1"),
    "state_derivative": (None, "f3 f2 f1 f3 f2 f2 f f1 f1 f1 f1 f1"),
    "state_follow_y": (None, "f1 b2 i1 f1 i2 f n f"),  # (G, prism, ks, S, P, ...)
}


def numba_type(code: str | None):
    """The numba type of an argument code (see :data:`INVERSE_ARGUMENTS`)."""
    from numba import types

    if code is None:
        return types.none
    scalar = {"f": types.float64, "n": types.int64, "b": types.boolean}
    if code in scalar:
        return scalar[code]
    dtype = {"f": types.float64, "i": types.int64, "b": types.boolean}[code[0]]
    return types.Array(dtype, int(code[1:]), "C")


def _signatures(table: dict[str, tuple]) -> dict[str, object]:
    """numba signatures of the kernels of an argument table."""
    from numba.core.typing import signature

    return {name: signature(numba_type(ret), *(numba_type(c) for c in args.split()))
            for name, (ret, args) in table.items()}


def signatures() -> dict[str, object]:
    """numba signatures of the Stewart inverse kernels (:data:`INVERSE_ARGUMENTS`)."""
    return _signatures(INVERSE_ARGUMENTS)


def tree_signatures() -> dict[str, object]:
    """numba signatures of the mechanism kernels (:data:`TREE_ARGUMENTS`)."""
    return _signatures(TREE_ARGUMENTS)


def simulate_signatures() -> dict[str, object]:
    """numba signatures of the simulator's kernels (:data:`SIMULATE_ARGUMENTS`)."""
    return _signatures(SIMULATE_ARGUMENTS)


@dataclass(frozen=True)
class Unit:
    """Kernels built into one module: the package it goes in, the entry points' source
    file and module, the kernels exported and their signatures, the modules beside the
    source that hold its helpers (``parts``: they import NumPy, numba and one another
    only, relatively)."""

    package: str
    source: Path
    module: str
    exported: tuple[str, ...]
    signatures: Callable[[], dict[str, object]]
    jit_only: Callable[[], dict[str, object]] = dict  # more kernels warm_jit caches
    parts: tuple[str, ...] = ()

    def jit_arguments(self) -> dict[str, tuple]:
        """The argument types of every kernel :func:`warm_jit` compiles."""
        sigs = {**self.signatures(), **self.jit_only()}
        return {name: tuple(sig.args) for name, sig in sigs.items()}


INVERSE = Unit("loopdyn.dynamics", SOURCE, "loopdyn.dynamics.kernels", EXPORTED, signatures,
               simulate_signatures, parts=("kernels_base", "kernels_legs",
                                           "kernels_closed_form", "kernels_platform"))
MECHANISM = Unit("loopdyn.mechanism", HERE.parent / "mechanism" / "tree_kernels.py",
                 "loopdyn.mechanism.tree_kernels", tuple(TREE_ARGUMENTS), tree_signatures,
                 parts=("tree_base", "tree_config", "tree_closures", "tree_linalg",
                        "tree_idle", "tree_chain"))
UNITS = (INVERSE, MECHANISM)


def unit_files(unit: Unit) -> tuple[Path, ...]:
    """The unit's source files: the entry points' module, then its helpers'."""
    return (unit.source, *(unit.source.parent / f"{p}.py" for p in unit.parts))


def unit_module_name(unit: Unit) -> str:
    """The unit's extension module's name, in its package: ``_aot_<hash>``."""
    return f"_aot_{source_hash(*unit_files(unit))}"


def fresh_jit_cache(unit: Unit) -> None:
    """Drop numba's on-disk cache of the unit's kernels when any of its files changed
    since the cache was written. numba keeps a kernel's machine code while the kernel's
    own file is unchanged, but that code holds the helpers it calls from the unit's
    other files: a stamp named by the unit's hash, beside the cache, says which sources
    the cache was built from. (A read-only install, whose files never change: nothing
    done.)"""
    folder = unit.source.parent / "__pycache__"
    stem = unit.source.stem
    stamp = folder / f"{stem}.unit-{unit_module_name(unit)[5:]}"
    if stamp.exists():
        return
    try:
        for path in unit_files(unit):
            for old in folder.glob(f"{path.stem}.*.nb[ic]"):
                old.unlink(missing_ok=True)
        for old in folder.glob(f"{stem}.unit-*"):
            old.unlink(missing_ok=True)
        folder.mkdir(exist_ok=True)
        stamp.touch()
    except OSError:
        pass


def build(output_dir: Path = HERE, unit: Unit = INVERSE) -> Path:
    """Compile the unit's exported kernels into ``output_dir/_aot_<hash>.<ext suffix>``.

    Raises:
        ImportError: numba has no ``numba.pycc``.
        Exception: whatever the compiler or linker raise (the caller decides to go on).
    """
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numba.pycc's deprecation notice
        from numba.pycc import CC

    import tempfile

    from numba.core import config

    # The sources by their paths, in a package of their own (theirs may need more than
    # the build environment has). Compiling them also compiles the helpers through their
    # dispatchers, whose on-disk cache would then hold entries for modules of that
    # name, which no run can import: they go to a folder that is removed after.
    with tempfile.TemporaryDirectory(prefix="loopdyn-aot-") as cache:
        old, config.CACHE_DIR = config.CACHE_DIR, cache
        try:
            kernels = _source_module(unit, f"_loopdyn_aot_{unit.source.stem}")
            cc = CC(unit_module_name(unit))
            cc.output_dir = str(output_dir)
            cc.verbose = False
            sigs = unit.signatures()
            for name in unit.exported:
                cc.export(name, sigs[name])(getattr(kernels, name).py_func)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                cc.compile()
        finally:
            config.CACHE_DIR = old
    return Path(cc.output_file)


def _source_module(unit: Unit, package: str):
    """The unit's entry points' module, imported from its file as
    ``<package>.<its name>``, with its helpers beside it (relative imports): when
    ``package`` is not imported, a stand-in for it, the source's folder, is (its
    ``__init__`` not run: it may need more than the build environment has)."""
    if package not in sys.modules:
        stand_in = types.ModuleType(package)
        stand_in.__path__ = [str(unit.source.parent)]
        sys.modules[package] = stand_in
    return importlib.import_module(f"{package}.{unit.source.stem}")


def warm_jit(unit: Unit) -> None:
    """Compile numba's JIT build of the unit's exported kernels for their signatures
    (and of the kernels only the JIT serves, the simulator's) into numba's on-disk cache
    beside the source (as their first run would): called at an install that runs the
    sources where they are (``pip install -e``), so that neither
    the first long run nor the tests compile them later. The source runs under its own
    module name, which the cache records (a run imports it by that name)."""
    import warnings

    fresh_jit_cache(unit)
    module = sys.modules.get(unit.module)
    if module is None:
        module = _source_module(unit, unit.package)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name, args in unit.jit_arguments().items():
            getattr(module, name).compile(args)


if __name__ == "__main__":
    for u in UNITS:
        print(build(Path(sys.argv[1]) if len(sys.argv) > 1 else u.source.parent, u))
