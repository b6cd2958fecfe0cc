"""The module of the ``pvtol`` console script (and of ``python -m pvtol``); nothing else imports it.

Importing it makes Ctrl-C in the moments before :func:`pvtol.cli.main.main` takes over (the rest
of the installer's generated script) end the program with the same one line and exit status 130
as later; ``main`` then hands Ctrl-C back to Python's usual KeyboardInterrupt.
"""

import signal
import sys

from . import EXIT_INTERRUPTED


def _interrupted_at_start(signum, frame):
    sys.stderr.write("pvtol: interrupted\n")
    raise SystemExit(EXIT_INTERRUPTED)


signal.signal(signal.SIGINT, _interrupted_at_start)


def main() -> int:
    from .main import main as run

    code = run()
    if code == EXIT_INTERRUPTED:
        # An interrupt can leave half-built llvmlite objects whose finalizers then fail while the
        # interpreter exits ("Exception ignored in ... __del__"): the one line said it all.
        sys.unraisablehook = lambda unraisable: None
    return code
