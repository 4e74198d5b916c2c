"""The ``loopdyn`` command line, one module per command, in the order of the flow:

- :mod:`~loopdyn.cli.inverse`, :mod:`~loopdyn.cli.simulate`, :mod:`~loopdyn.cli.info`,
  :mod:`~loopdyn.cli.export`, :mod:`~loopdyn.cli.assemble`, :mod:`~loopdyn.cli.preview`,
  :mod:`~loopdyn.cli.envelope`, :mod:`~loopdyn.cli.rolling`: each ``register(sub)`` its
  parser and ``run(args)`` it, for every kind of model (a version-1 robot on the Stewart
  engine, any mechanism on the general core);
- :mod:`~loopdyn.cli.models`: MODEL arguments and the options every command shares;
- :mod:`~loopdyn.cli.util`: stop signals, progress, output checks, the closing line;
- :mod:`~loopdyn.cli.app`: the parser and :func:`main`.

``main(argv)`` runs one command as the ``loopdyn`` program would and returns its exit
status (:func:`loopdyn.cli.app.main`).
"""

from __future__ import annotations

from .app import build_parser, main

__all__ = ["build_parser", "main"]
