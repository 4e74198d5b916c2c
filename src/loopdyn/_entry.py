"""The ``loopdyn`` console script and ``python -m loopdyn``: the stop signals are caught
before anything else is imported, so that a Ctrl-C during the imports is one line and
exit 130 too (only the interpreter's own start-up and this small module come before).
The handlers are installed inside the ``try`` that turns a stop into its exit status,
so that no moment is left where a caught signal would escape as a traceback.

A stopped run, its outputs removed or complete and its line printed, ends the process
at once (``os._exit``) rather than through the interpreter's shutdown, which joins the
worker threads a run may have started: the stop arrives as an exception anywhere in
the main thread, and a lock it held there (between an ``acquire`` and the ``try`` of a
``with``) would leave a worker, and so the shutdown, waiting for ever."""

import os
import signal
import sys

from .errors import STOP_SIGNALS, raise_interrupted


def _catch_stop_signals() -> None:
    for name in STOP_SIGNALS:  # a signal ignored by whoever started us stays ignored
        s = getattr(signal, name, None)
        if s is not None and signal.getsignal(s) is not signal.SIG_IGN:
            signal.signal(s, raise_interrupted)


def entry_point() -> None:
    try:
        _catch_stop_signals()
        from .cli import main

        status = main(exiting=True)
    except KeyboardInterrupt as err:  # during the imports, before main catches them
        from .cli.util import interrupted_status

        status = interrupted_status(err)
    from .errors import stop_received

    if stop_received():  # stopped: no shutdown that could wait on a worker thread
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        os._exit(status)
    sys.exit(status)
