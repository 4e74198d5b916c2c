"""The package's layers import downward only: no module of loopdyn imports, directly or
through others, a module that imports it back (imports inside functions count too;
those under ``if TYPE_CHECKING:`` do not)."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parent.parent / "src" / "loopdyn"


def _module_name(path: Path) -> str:
    rel = path.relative_to(SRC.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path, name: str) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    skip: set[int] = set()
    for node in ast.walk(tree):  # what TYPE_CHECKING blocks import is for type checkers
        if isinstance(node, ast.If) and getattr(node.test, "id", "") == "TYPE_CHECKING":
            skip |= {id(n) for n in ast.walk(node)}
    found = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod.startswith("loopdyn"):
                found.add(mod)
                found |= {f"{mod}.{a.name}" for a in node.names}
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("loopdyn")}
    return found


def test_no_import_cycle() -> None:
    modules = {_module_name(p): p for p in SRC.rglob("*.py")}
    graph = {m: {i for i in _imports(p, m) if i in modules and i != m}
             for m, p in modules.items()}
    # a package's __init__ importing its own submodules is the package's interface, not
    # a layer below importing a layer above
    for m in graph:
        graph[m] = {i for i in graph[m] if not i.startswith(m + ".")}
    cycles = []
    for start in sorted(graph):
        stack = [(start, [start])]
        seen = set()
        while stack:
            node, path = stack.pop()
            for nxt in graph[node]:
                if nxt == start:
                    cycles.append(path + [start])
                elif nxt not in seen:
                    seen.add(nxt)
                    stack.append((nxt, path + [nxt]))
        if cycles:
            break
    assert not cycles, "import cycle: " + " -> ".join(cycles[0])


def test_descriptions_import_nothing_above_them() -> None:
    """description/ (every format's reader, no physics) imports, directly or through the
    loopdyn modules it imports, none of the layers above it (model, kinematics,
    dynamics, mechanism, sizing, envelope, viz, the command line)."""
    modules = {_module_name(p): p for p in SRC.rglob("*.py")}
    start = [m for m in modules if m.startswith("loopdyn.description")]
    seen, stack = set(start), list(start)
    while stack:
        m = stack.pop()
        for i in _imports(modules[m], m):
            if i in modules and i not in seen:
                seen.add(i)
                stack.append(i)
    above = ("loopdyn.model", "loopdyn.kinematics", "loopdyn.dynamics", "loopdyn.mechanism",
             "loopdyn.sizing", "loopdyn.limits", "loopdyn.envelope", "loopdyn.viz",
             "loopdyn.cli")
    assert not [m for m in seen if m.startswith(above)], sorted(seen)


def test_reading_descriptions_loads_no_pinocchio() -> None:
    """Reading version-1 descriptions with description/ (the shipped robots, generated
    from their parametric files with their leg URDFs, and an assembly) loads neither
    Pinocchio, numba nor MuJoCo (in a fresh interpreter)."""
    import subprocess
    import sys

    code = """
import sys, tempfile
from pathlib import Path
from loopdyn.description.assembly import load_assembly
from loopdyn.description.shipped import load_shipped
for name in ("flight-simulator", "seed-sru", "servo-rus"):
    load_shipped(name)
load_assembly(Path(%r) / "urdf" / "servo-rus" / "assembly.json")
heavy = sorted(m for m in ("pinocchio", "numba", "mujoco") if m in sys.modules)
print(",".join(heavy))
""" % str(SRC.parent.parent)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "", out.stdout


def test_kernel_units_import_numpy_numba_and_their_own_parts_only() -> None:
    """The ahead-of-time build imports a unit's files in an environment with NumPy and
    numba alone, the entry points' package stood in for by its folder: each file of a
    unit imports NumPy, numba, the unit's other files (relatively) and, for the cache's
    check, loopdyn.dynamics.aot (the standard library only), nothing else."""
    from loopdyn.dynamics import aot

    for unit in aot.UNITS:
        files = aot.unit_files(unit)
        own = {p.stem for p in files}
        for path in files:
            tree = ast.parse(path.read_text(encoding="utf-8"))
            for node in ast.walk(tree):
                if isinstance(node, ast.ImportFrom):
                    if node.level:
                        assert node.level == 1 and node.module in own, (path.name, node.module)
                    else:
                        assert node.module in ("__future__", "numba", "collections",
                                               "loopdyn.dynamics"), (path.name, node.module)
                elif isinstance(node, ast.Import):
                    assert all(a.name in ("numpy",) for a in node.names), path.name
