"""What each command imports: nothing heavy to parse arguments, and no library a
command does not use (issue 11's start-up goals; the times are measured by
scripts/bench_startup.py, not here). Each case runs in a fresh interpreter and lists
which of the heavy packages ended up in ``sys.modules``."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
HEAVY = ("numpy", "scipy", "pinocchio", "numba", "yourdfpy", "trimesh", "meshcat",
         "matplotlib", "IPython", "lxml")

PROBE = """
import json, sys
argv = json.loads(sys.argv[1])
status = None
if argv is None:
    import loopdyn
else:
    from loopdyn.cli import main
    try:
        status = main(argv)
    except SystemExit as exit:  # --help, --version and argument errors end in argparse
        status = exit.code
heavy = json.loads(sys.argv[2])
print(json.dumps([status, sorted(m for m in heavy if m in sys.modules)]))
"""


def _imports(argv: list[str] | None) -> tuple[object, list[str]]:
    proc = subprocess.run([sys.executable, "-c", PROBE, json.dumps(argv), json.dumps(HEAVY)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    status, loaded = json.loads(proc.stdout.strip().splitlines()[-1])
    return status, loaded


@pytest.mark.parametrize("argv", [None, ["--help"], ["--version"], ["inverse", "--help"],
                                  ["inverse"], ["simulate", "--help"], ["preview", "--help"],
                                  ["rolling", "inverse", "--help"]],
                         ids=lambda a: "import loopdyn" if a is None else " ".join(a) or "-")
def test_parsing_and_the_package_import_load_nothing_heavy(argv) -> None:
    status, loaded = _imports(argv)
    assert loaded == [], f"{argv}: imported {loaded}"
    if argv is not None:
        assert status in (0, 2)


@pytest.mark.parametrize("quiet", [True, False], ids=["--quiet", "talking"])
def test_inverse_imports_only_what_it_computes_with(tmp_path: Path, quiet: bool) -> None:
    from loopdyn.dynamics import compiled

    status, loaded = _imports(["inverse", "flight-simulator",
                               str(REPO / "urdf" / "flight-simulator" / "trajectory.csv"),
                               "-o", str(tmp_path / "e.csv")] + ["--quiet"] * quiet)
    assert status == 0
    # the preview's and the figures' libraries stay out of a computation
    assert not set(loaded) & {"yourdfpy", "trimesh", "meshcat", "matplotlib", "IPython",
                              "lxml"}, loaded
    assert {"numpy", "pinocchio"} <= set(loaded)
    # 401 samples: the kernels built at install serve them, numba's JIT is not started
    # (its import and its first call are most of a warm run otherwise)
    if compiled.aot_module() is not None:
        assert "numba" not in loaded, loaded
    else:
        assert "numba" in loaded


def test_a_short_mechanism_inverse_starts_no_numba(tmp_path: Path) -> None:
    """The mechanism engine's kernels built at install serve a short run: numba is not
    imported (nor compiled: its first compile takes some 40 s)."""
    from loopdyn.dynamics import aot, compiled

    status, loaded = _imports(["inverse", str(REPO / "urdf" / "two-arms" / "two-arms.json"),
                               str(REPO / "urdf" / "two-arms" / "trajectory.csv"),
                               "-o", str(tmp_path / "e.csv")])
    assert status == 0
    if compiled.aot_module(aot.MECHANISM) is not None:
        assert "numba" not in loaded, loaded
    else:
        assert "numba" in loaded
