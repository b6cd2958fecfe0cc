"""The ``pvtol`` command line.

    pvtol reproduce                      the paper's section 5: figures, trajectories, summary
    pvtol simulate --x0 X,Y,TH,XD,YD,THD one closed-loop run: summary line, CSV/NPZ, plot
    pvtol theorem                        Theorem 1 over a million initial states
    pvtol lyapunov                       the section-4 Lyapunov argument along trajectories
    pvtol margin                         the interval of ε where hover stays locally stable
    pvtol sweep PARAM --from A --to B --step S    one parameter against the outcomes
    pvtol roa --axes A,B --ranges ...    a region-of-attraction slice
    pvtol compare                        every controller on one suite (the benchmark)
    pvtol animate --out FILE.gif         an animation of the aircraft (GIF, MP4, HTML)
    pvtol cache [--clear]                where the compiled code is kept; empty it
    pvtol --version
    pvtol                                this list (as pvtol --help)
    pvtol --plugin MODULE COMMAND ...    import MODULE first (e.g. one that registers a controller)

Each command parses its options, calls one library function, writes files and prints a summary.
Bad input gives one line on stderr and exit status 2, never a traceback; Ctrl-C gives 130.
argparse (standard library) so that the command line adds no dependency.
"""

from __future__ import annotations

import importlib
import re
import sys
import warnings

from . import EXIT_BROKEN_PIPE, EXIT_INTERRUPTED, EXIT_USAGE

# Start-up imports only the standard library at module level: everything else is imported inside
# main(), where Ctrl-C is caught, so an interrupt at any moment gives one line and exit 130.

#: the commands, each a module of this package with add_parser(sub), run(args), VALUE_OPTIONS
COMMANDS = ("reproduce", "simulate", "roa", "theorem", "lyapunov", "margin", "sweep", "compare", "animate", "cache")
_NEGATIVE_VALUE = re.compile(r"^-(\d|\.\d|inf|nan|pi)", re.IGNORECASE)


def _command_modules():
    return [importlib.import_module(f"{__package__}.{name}") for name in COMMANDS]


def build_parser():
    from .. import __version__
    from ._common import Parser, plugin

    parser = Parser(
        prog="pvtol",
        allow_abbrev=False,
        description="The PVTOL aircraft and the Fantoni-Lozano-Castillo (2002) stabilizing law.",
    )
    parser.add_argument("--version", action="version", version=f"pvtol {__version__}")
    parser.add_argument(
        "--plugin",
        action="append",
        type=plugin,
        metavar="MODULE",
        help="import MODULE before the command runs, e.g. one that calls "
        "pvtol.controllers.register('mine', Mine); may be given more than once (before COMMAND)",
    )
    # not required: `pvtol` alone prints this help (exit 0) rather than a usage error
    sub = parser.add_subparsers(
        dest="command",
        metavar="COMMAND",
        required=False,
        help="one of the commands below; `pvtol COMMAND --help` for its options",
    )
    for module in _command_modules():
        module.add_parser(sub)
    return parser


def _glue_negative_values(argv: list[str]) -> list[str]:
    """ "--eps -0.1" and "--x0 -1,2,0,0,0,0" read as values, not as options."""
    value_options = {opt for module in _command_modules() for opt in module.VALUE_OPTIONS}
    out, i = [], 0
    while i < len(argv):
        tok = argv[i]
        if tok in value_options and i + 1 < len(argv) and _NEGATIVE_VALUE.match(argv[i + 1]):
            out.append(f"{tok}={argv[i + 1]}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


def _fail(prog: str, message: str) -> int:
    from ._common import one_line

    print(f"{prog}: error: {one_line(message)}", file=sys.stderr)
    return EXIT_USAGE


def _os_message(exc: OSError) -> str:
    if exc.filename is not None:
        return f"cannot write {exc.filename}: {exc.strerror or exc}"
    return str(exc)


def main(argv: list[str] | None = None) -> int:
    """Run the command line on argv (default sys.argv[1:]); returns the exit status."""
    from .. import _interrupt  # standard library only

    argv = list(sys.argv[1:] if argv is None else argv)
    state = {"prog": "pvtol", "args": None}
    _interrupt.requested = _interrupt.dropped = False
    previous = _set_ctrl_c(_interrupt.on_sigint)
    try:
        with _interrupt.catching():
            code = _run(argv, state)
            _interrupt.checkpoint()  # an interrupt a callback dropped: not a success
        return code
    except KeyboardInterrupt:
        return _interrupted(state)
    except Exception as exc:  # sorted below; anything else is a bug and keeps its traceback
        if _interrupt.requested:  # a Ctrl-C that surfaced as another error (see pvtol._interrupt)
            return _interrupted(state)
        try:
            return _known_error(state["prog"], exc)
        except KeyboardInterrupt:
            return _interrupted(state)
    finally:
        _set_ctrl_c(previous)


def _run(argv: list[str], state: dict) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(_glue_negative_values(argv))
    except SystemExit as exc:  # --help, --version, usage errors
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else EXIT_USAGE)
    if args.command is None:  # `pvtol` alone: the help, as `pvtol --help`
        parser.print_help()
        return 0
    state.update(prog=f"pvtol {args.command}", args=args)
    import datetime

    args.argv = list(argv)  # as typed: the results folder records the exact command line
    args.started = datetime.datetime.now().astimezone().isoformat(timespec="seconds")
    from .._validate import labels
    from ._common import closing_figures, option_labels

    # the library's messages name the options as typed: "--t-final", not "t_final"
    with warnings.catch_warnings(), labels(option_labels(parser, args.command)), closing_figures():
        warnings.showwarning = lambda message, *rest, **kw: print(
            f"{state['prog']}: warning: {message}", file=sys.stderr, flush=True
        )
        if getattr(args, "writes_folder", False):  # the run owns its --out folder (pvtol.analysis.store)
            from pathlib import Path

            from ..analysis.store import owned_folder
            from ._folder import prepare

            with owned_folder(args.out, what="--out"):
                prepare(Path(args.out), args, importlib.import_module(f"{__package__}.{args.command}").FILES)
                return args.run(args)
        return args.run(args)


def _set_ctrl_c(handler):
    """Install a SIGINT handler (main thread only); returns the one it replaces."""
    import signal
    import threading

    if handler is None or threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGINT, handler)


def _known_error(prog: str, exc: Exception) -> int:
    """Exit status 2 and one line for the errors a user can cause and fix; re-raise the rest."""
    from .._validate import PvtolInputError

    if isinstance(exc, PvtolInputError):
        return _fail(prog, str(exc))
    if isinstance(exc, BrokenPipeError):  # the reader went away (pvtol ... | head): stop quietly, as on SIGPIPE
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
    if isinstance(exc, OSError):
        return _fail(prog, _os_message(exc))
    raise exc


def _interrupted(state: dict) -> int:
    """Ctrl-C: one line, exit 130; a second Ctrl-C while saying so is ignored."""
    import signal

    previous = _set_ctrl_c(signal.SIG_IGN)
    try:
        args = state["args"]
        hint = (
            f" (finished chunks are saved in {args.out}: run again with --resume)"
            if getattr(args, "resumable", False)
            else ""
        )
        print(f"{state['prog']}: interrupted{hint}", file=sys.stderr, flush=True)
    finally:
        _set_ctrl_c(previous)
    return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
