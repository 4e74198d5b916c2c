"""The ``loopdyn`` console script and ``python -m loopdyn``: the stop signals are caught
before anything else is imported, so that a Ctrl-C during the imports is one line and
exit 130 too (only the interpreter's own start-up and this small module come before).
The handlers are installed inside the ``try`` that turns a stop into its exit status,
so that no moment is left where a caught signal would escape as a traceback."""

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
    sys.exit(status)
