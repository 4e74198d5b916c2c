"""The ``loopdyn`` console script and ``python -m loopdyn``: the stop signals are caught
before anything else is imported, so that a Ctrl-C during the imports is one line and
exit 130 too (only the interpreter's own start-up comes before this module)."""

import signal
import sys

from .errors import STOP_SIGNALS, raise_interrupted

for _name in STOP_SIGNALS:  # a signal ignored by whoever started us stays ignored
    _s = getattr(signal, _name, None)
    if _s is not None and signal.getsignal(_s) is not signal.SIG_IGN:
        signal.signal(_s, raise_interrupted)


def entry_point() -> None:
    try:
        from .cli import main

        status = main(exiting=True)
    except KeyboardInterrupt as err:  # during the imports, before main catches them
        from .cli_util import interrupted_status

        status = interrupted_status(err)
    sys.exit(status)
