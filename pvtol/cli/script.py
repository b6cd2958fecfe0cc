"""The module of the ``pvtol`` console script (and of ``python -m pvtol``); nothing else imports it.

Importing it makes Ctrl-C in the moments before `pvtol.cli.main.main` takes over (the rest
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


#: the cyclic garbage collector's first threshold in a command's process (Python's default: 700).
#: Loading the compiled code creates hundreds of thousands of objects, and with the default the
#: collector runs hundreds of times in a short command (`pvtol reproduce`, `pvtol theorem --n 2000`,
#: a 100 x 100 `pvtol roa`), a good part of its time; with 10,000, a few dozen times.
#: Only the command's own process: the library leaves a user's collector alone.
GC_THRESHOLD = 10_000


def main() -> int:
    import gc
    import os

    gc.set_threshold(GC_THRESHOLD, *gc.get_threshold()[1:])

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
