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
    import os

    from .. import _interrupt
    from .main import main as run

    # the commands write figures to files: no GUI backend (a user's MPLBACKEND is kept)
    os.environ.setdefault("MPLBACKEND", "agg")

    default = sys.unraisablehook

    def quiet_after_ctrl_c(unraisable):
        # An interrupt can leave half-built llvmlite objects whose finalizers fail later, up to the
        # interpreter's exit ("Exception ignored in ... __del__"): the one line has said it all.
        if not _interrupt.requested:
            default(unraisable)

    sys.unraisablehook = quiet_after_ctrl_c
    return run()
