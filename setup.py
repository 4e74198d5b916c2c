"""Install-time hook: compile the kernels ahead of time.

Everything else about the package is in pyproject.toml. The two extension modules (the
Stewart inverse kernels, the mechanism engine's) are built by numba from loopdyn's own
kernels (see src/loopdyn/dynamics/aot.py for why); where that cannot be done here (no
C compiler, a numba without numba.pycc), the install goes on without them and loopdyn
compiles the kernels just in time, as it always can. An install beside the sources
(pip install -e) also fills numba's cache with the JIT build of the same kernels, which
runs too long for the ahead-of-time build use.
"""

import sys
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

SRC = Path(__file__).resolve().parent / "src"


def _aot():
    sys.path.insert(0, str(SRC))
    from loopdyn.dynamics import aot

    return aot


class KernelsAheadOfTime(build_ext):
    """Builds the extension with numba.pycc instead of compiling C sources."""

    def build_extension(self, ext: Extension) -> None:
        target = Path(self.get_ext_fullpath(ext.name)).parent
        target.mkdir(parents=True, exist_ok=True)
        aot = _aot()
        unit = next(u for u in aot.UNITS if ext.name.startswith(u.package + "."))
        try:
            out = aot.build(target, unit)
            print(f"loopdyn: kernels compiled ahead of time: {out}")
        except Exception as err:  # noqa: BLE001 (any failure: the JIT does the work)
            print(f"loopdyn: warning: kernels not compiled ahead of time ({err}); the "
                  "first run compiles them just in time", file=sys.stderr)
        if getattr(self, "editable_mode", False) or self.inplace:
            # an install that runs the sources where they are (pip install -e): numba's
            # JIT build too, into its cache beside them, for the long runs (and the
            # tests that compare the builds)
            try:
                aot.warm_jit(unit)
                print(f"loopdyn: numba's JIT build of {unit.module} cached")
            except Exception as err:  # noqa: BLE001 (the first long run compiles it)
                print(f"loopdyn: warning: numba's JIT build of {unit.module} not cached "
                      f"({err}); the first long run compiles it", file=sys.stderr)


setup(
    ext_modules=[Extension(f"{u.package}.{_aot().unit_module_name(u)}", sources=[])
                 for u in _aot().UNITS],
    cmdclass={"build_ext": KernelsAheadOfTime},
)
