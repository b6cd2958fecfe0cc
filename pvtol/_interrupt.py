"""Ctrl-C (SIGINT) around compiled code: never lost, never turned into another error.

Python raises ``KeyboardInterrupt`` between bytecodes, which inside numba, llvmlite and C
extensions can land where it does harm (found by interrupting ``pvtol roa`` at random moments):

- in the arguments' unboxing of a compiled call, numba's generated code unpickles each
  first-class function's signature and does not check for failure, so the interrupt becomes
  ``TypeError: _get_jit_address() missing 1 required positional argument``;
- in llvmlite's object-cache callback during a compile, Python can only print the exception
  ("Exception ignored on calling ctypes callback function") and drop it: the run goes on;
- inside a C extension's import (numpy's), it becomes an ``ImportError``;
- inside a C or Cython callback that cannot raise (scipy's Sobol initialisation, llvmlite's
  callbacks), Python prints it as "Exception ignored in ..." and drops it: the run goes on;
  C code that calls ``PyErr_Print`` during an import does the same through ``sys.excepthook``.

`held` runs compiled code with Ctrl-C held until it returns (it cannot interrupt compiled
code anyway: Python handles signals only between bytecodes), then raises it. `watched`
compiles with Ctrl-C raising at once, as usual, but one dropped inside a callback is raised
when the compile returns. `catching` replaces Python's printout of a dropped interrupt by
a note (`dropped`) that `checkpoint` turns back into KeyboardInterrupt; the runner
calls it after every chunk, the command line before it reports success. `on_sigint` is
Python's behaviour plus a record (`requested`), so that the command line can tell an
interrupt that surfaced as another exception. held and watched step aside outside the main
thread or when a program has its own Ctrl-C handler.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading

#: a Ctrl-C arrived while one of this module's handlers was installed
requested = False
#: a Ctrl-C is held by `held` and waits to be raised (a Python controller's bridge reads it)
pending = False
#: a KeyboardInterrupt was dropped by a callback that could not raise it (see `catching`)
dropped = False


@contextlib.contextmanager
def catching():
    """While the body runs, an interrupt that C code prints and drops (through
    ``sys.unraisablehook``, or ``sys.excepthook`` from ``PyErr_Print``, as an extension's import
    can) is noted in `dropped` instead of printed; other exceptions go to the hooks that
    were there before."""
    previous_unraisable, previous_except = sys.unraisablehook, sys.excepthook

    def unraisable_hook(unraisable):
        global dropped
        if issubclass(unraisable.exc_type, KeyboardInterrupt):
            dropped = True
        else:
            previous_unraisable(unraisable)

    def except_hook(exc_type, exc, tb):
        global dropped
        if issubclass(exc_type, KeyboardInterrupt):
            dropped = True
        else:
            previous_except(exc_type, exc, tb)

    sys.unraisablehook, sys.excepthook = unraisable_hook, except_hook
    try:
        yield
    finally:
        sys.unraisablehook, sys.excepthook = previous_unraisable, previous_except


def checkpoint() -> None:
    """Raise KeyboardInterrupt if one was dropped since the last checkpoint."""
    global dropped
    if dropped:
        dropped = False
        raise KeyboardInterrupt


def on_sigint(signum, frame):
    """Ctrl-C as Python's KeyboardInterrupt, remembered in `requested`."""
    global requested
    requested = True
    raise KeyboardInterrupt


def _ours() -> bool:
    return threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGINT) in (
        signal.default_int_handler,
        on_sigint,
    )


@contextlib.contextmanager
def held():
    """Hold Ctrl-C while the body runs; raise KeyboardInterrupt when it returns."""
    global pending
    if not _ours():
        yield
        return

    def record(signum, frame):
        global pending, requested
        pending = requested = True

    pending = False
    previous = signal.signal(signal.SIGINT, record)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if pending:
        pending = False
        raise KeyboardInterrupt


@contextlib.contextmanager
def watched():
    """Ctrl-C raises at once; one that a C callback dropped is raised when the body returns."""
    if not _ours():
        yield
        return
    hit = []

    def interrupt(signum, frame):
        hit.append(signum)
        on_sigint(signum, frame)

    previous = signal.signal(signal.SIGINT, interrupt)
    try:
        with catching():
            yield
    finally:
        signal.signal(signal.SIGINT, previous)
    checkpoint()
    if hit:
        raise KeyboardInterrupt
