"""The ``pvtol`` command line.

    pvtol reproduce [--out DIR]          the paper's section 5: figures, trajectories, summary
    pvtol simulate --x0 X,Y,TH,XD,YD,THD one closed-loop run: summary line, CSV/NPZ, plot
    pvtol --version

Each command parses its options, calls one library function, writes files and prints a summary.
Bad input gives one line on stderr and exit status 2, never a traceback; Ctrl-C gives 130.
argparse (standard library) so that the command line adds no dependency.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
from pathlib import Path

from .. import PvtolInputError, __version__
from .._validate import choice

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130

#: options that take a value, so that a negative number after them ("--eps -0.1",
#: "--x0 -1,2,0,0,0,0") is read as that value, not as an option
_VALUE_OPTIONS = ("--x0", "--gains", "--eps", "--t-final", "--rtol", "--atol", "--dt-out", "--dt")
_NEGATIVE_VALUE = re.compile(r"^-(\d|\.\d|inf|nan)", re.IGNORECASE)


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one short line (no usage block) and exit status 2."""

    def error(self, message):  # noqa: D401 - argparse API
        message = " ".join(str(message).split())
        if message.startswith("argument "):
            message = message[len("argument "):]
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


# -- value parsers (argparse `type=`): raise ArgumentTypeError with the fix

def _number(text: str, *, positive=False, nonnegative=False) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    if positive and value <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    if nonnegative and value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value


def _finite(text):
    return _number(text)


def _positive(text):
    return _number(text, positive=True)


def _nonnegative(text):
    return _number(text, nonnegative=True)


def _numbers(count: int):
    def parse(text: str) -> tuple[float, ...]:
        parts = [p.strip() for p in text.split(",")]
        if len(parts) != count or any(p == "" for p in parts):
            got = len([p for p in parts if p != ""])
            raise argparse.ArgumentTypeError(f"expected {count} comma-separated numbers, got {got}")
        values = []
        for p in parts:
            try:
                v = float(p)
            except ValueError:
                raise argparse.ArgumentTypeError(f"{p!r} is not a number (expected {count} comma-separated "
                                                 "numbers)") from None
            if not math.isfinite(v):
                raise argparse.ArgumentTypeError(f"{p!r} is not finite; give {count} finite numbers")
            values.append(v)
        return tuple(values)

    parse.__name__ = f"{count} numbers"
    return parse


def _named(kind: str, valid):
    def parse(text: str) -> str:
        try:
            return choice(kind, text, valid())
        except PvtolInputError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    parse.__name__ = kind
    return parse


def _controller_names():
    from ..controllers import available

    return available()


def _method_names():
    from ..integrators import METHODS

    return list(METHODS)


# -- output paths: checked before any work is done

def _check_file(option: str, path: str, suffixes) -> Path:
    p = Path(path)
    if p.is_dir():
        raise PvtolInputError(f"{option}: {path} is a folder; give a file name")
    if p.suffix.lower() not in suffixes:
        raise PvtolInputError(f"{option}: cannot tell the file type of {path!r}; "
                              f"give a name ending in {' or '.join(suffixes)}")
    folder = p.parent
    if not folder.is_dir():
        raise PvtolInputError(f"{option}: folder {folder} does not exist; create it first")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise PvtolInputError(f"{option}: folder {folder} is not writable")
    return p


def _prepare_folder(option: str, path: str) -> Path:
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise PvtolInputError(f"{option}: {path} exists and is not a folder")
    if not p.exists():
        if not p.parent.is_dir():
            raise PvtolInputError(f"{option}: folder {p.parent} does not exist; create it first")
        p.mkdir()
    if not os.access(p, os.W_OK | os.X_OK):
        raise PvtolInputError(f"{option}: folder {p} is not writable")
    return p


def _write_text(path: Path, text: str) -> Path:
    from ..simulation import atomic_write

    def write(tmp):
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)

    return atomic_write(path, write)


def _wrote(path) -> None:
    print(f"wrote {path}", flush=True)


# -- commands

def _cmd_reproduce(args) -> int:
    from ..analysis.reproduce import reproduce
    from ..viz import plot_states, plot_states_and_inputs, save_figure

    out = _prepare_folder("--out", args.out)
    rep = reproduce(t_final=args.t_final, dt_out=args.dt_out)
    print(f"Section 5 of the paper: x0 = {tuple(round(v, 6) for v in rep.x0)}, "
          f"t in [0, {rep.t_final:g}] s, output every {rep.dt_out:g} s")
    print(rep.to_markdown(), flush=True)
    # each file as soon as it is ready: the cheap ones first, so a failure later loses nothing
    for e, res in rep.results.items():
        _wrote(res.to_csv(out / f"trajectory_eps{e:g}.csv"))
    _wrote(_write_text(out / "summary.md", f"# pvtol {__version__}: the paper's section 5\n\n"
                                           f"{rep.to_markdown()}\n"))
    _wrote(_write_text(out / "summary.json", json.dumps(rep.to_dict(), indent=2, allow_nan=False) + "\n"))
    for e in (max(rep.eps), 0.0):
        res = rep.result(e)
        _wrote(save_figure(plot_states(res), out / f"fig2_states_eps{e:g}.png"))
        _wrote(save_figure(plot_states_and_inputs(res), out / f"fig3_states_inputs_eps{e:g}.png"))
    _wrote(save_figure(plot_states_and_inputs(rep.batch), out / "fig3_states_inputs_all_eps.png"))
    return 0


def _cmd_simulate(args) -> int:
    import pvtol
    from ..simulation import output_grid
    from ..controllers import make

    out = _check_file("--out", args.out, (".csv", ".npz")) if args.out else None
    plot = None
    if args.plot:
        from ..viz import FIGURE_FORMATS

        plot = _check_file("--plot", args.plot, FIGURE_FORMATS)
    from ..integrators import METHODS

    if args.dt is not None and METHODS[args.method].adaptive:
        raise PvtolInputError(f"--dt: is the fixed step of --method rk4; --method {args.method} is adaptive: "
                              "set --rtol/--atol instead, or use --method rk4")
    options = {}
    if args.gains is not None:
        if args.controller != "paper":
            raise PvtolInputError(f"--gains: controller {args.controller!r} takes no gains; only 'paper' does")
        g = args.gains
        options["gains"] = {"y": g[0:2], "x": g[2:4], "nu": g[4:6]}
    try:
        ctrl = make(args.controller, **options)
    except PvtolInputError as exc:
        raise PvtolInputError(f"--gains: {exc}" if options else str(exc)) from None
    import numpy as np

    why = ctrl.domain_error(np.array([args.x0]))
    if why:
        raise PvtolInputError(f"--x0: {why}")
    grid = output_grid(args.t_final, args.dt_out, name="--dt-out")
    res = pvtol.simulate(args.x0, args.t_final, eps=args.eps, controller=ctrl, method=args.method, rtol=args.rtol,
                         atol=args.atol, dt=args.dt, t_eval=grid)
    print(res.summary(), flush=True)
    if out is not None:
        _wrote(res.to_csv(out) if out.suffix.lower() == ".csv" else res.save(out))
    if plot is not None:
        from ..viz import plot_states_and_inputs, save_figure

        title = f"PVTOL, {ctrl.name} law, ε = {args.eps:g}, x0 = ({', '.join(f'{v:g}' for v in args.x0)})"
        _wrote(save_figure(plot_states_and_inputs(res, title=title), plot))
    return 0


def build_parser() -> argparse.ArgumentParser:
    from ..simulation import DEFAULTS

    parser = _Parser(prog="pvtol", allow_abbrev=False,
                     description="The PVTOL aircraft and the Fantoni-Lozano-Castillo (2002) stabilizing law.")
    parser.add_argument("--version", action="version", version=f"pvtol {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    rep = sub.add_parser("reproduce", allow_abbrev=False, help="reproduce the paper's section 5 (Figs. 2, 3)",
                         description="Run the paper's section-5 example (x0 = (2, 4, pi/3, 3, 1, 1)) for "
                                     "eps = 0, 0.1, 0.2, 0.3; write Figs. 2 and 3 for eps = 0.3 and 0 (PNG), "
                                     "each trajectory (CSV), and the summary table (summary.md, summary.json).")
    rep.add_argument("--out", default="reproduce", metavar="DIR",
                     help="output folder, created if missing (default: %(default)s)")
    rep.add_argument("--t-final", type=_positive, default=20.0, metavar="T",
                     help="horizon in seconds (default: %(default)s, the span of the paper's figures)")
    rep.add_argument("--dt-out", type=_positive, default=0.01, metavar="DT",
                     help="spacing of the output grid (default: %(default)s)")
    rep.set_defaults(run=_cmd_reproduce)

    sim = sub.add_parser("simulate", allow_abbrev=False, help="simulate one closed-loop trajectory",
                         description="Simulate the closed loop from one initial state; print a one-line "
                                     "summary, optionally write the trajectory and a plot.")
    sim.add_argument("--x0", type=_numbers(6), required=True, metavar="X,Y,THETA,XDOT,YDOT,THETADOT",
                     help="initial state; |THETA| < pi/2 for the paper law (write --x0=-1,... for a "
                          "negative first value if your shell needs it)")
    sim.add_argument("--eps", type=_finite, default=0.0, metavar="E", help="the plant's eps (default: 0)")
    sim.add_argument("--t-final", type=_positive, default=20.0, metavar="T", help="horizon (default: 20)")
    sim.add_argument("--controller", type=_named("controller", _controller_names), default="paper",
                     metavar="NAME", help=f"controller: {', '.join(_controller_names())} (default: paper)")
    sim.add_argument("--gains", type=_numbers(6), metavar="AY,BY,AX,BX,ANU,BNU",
                     help="paper law: s^2 + a s + b for the y loop, the x loop and nu1 (default: 2,1,2,1,2,1)")
    sim.add_argument("--method", type=_named("method", _method_names), default=DEFAULTS["method"],
                     metavar="NAME", help=f"integrator: {', '.join(_method_names())} (default: %(default)s)")
    sim.add_argument("--rtol", type=_positive, default=DEFAULTS["rtol"], metavar="R",
                     help="relative tolerance, adaptive methods (default: %(default)s)")
    sim.add_argument("--atol", type=_nonnegative, default=DEFAULTS["atol"], metavar="A",
                     help="absolute tolerance, adaptive methods (default: %(default)s)")
    sim.add_argument("--dt", type=_positive, default=None, metavar="H",
                     help=f"fixed step of rk4 (default: {DEFAULTS['rk4_dt']})")
    sim.add_argument("--dt-out", type=_positive, default=0.01, metavar="DT",
                     help="spacing of the output grid (default: %(default)s)")
    sim.add_argument("--out", metavar="FILE", help="write the trajectory: FILE.csv (table) or FILE.npz (full result)")
    sim.add_argument("--plot", metavar="FILE", help="write Fig. 3-style plot of states and inputs (.png, .pdf, .svg)")
    sim.set_defaults(run=_cmd_simulate)
    return parser


def _glue_negative_values(argv: list[str]) -> list[str]:
    out, i = [], 0
    while i < len(argv):
        tok = argv[i]
        if tok in _VALUE_OPTIONS and i + 1 < len(argv) and _NEGATIVE_VALUE.match(argv[i + 1]):
            out.append(f"{tok}={argv[i + 1]}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


def _fail(prog: str, message: str) -> int:
    print(f"{prog}: error: {' '.join(message.split())}", file=sys.stderr)
    return EXIT_USAGE


def _os_message(exc: OSError) -> str:
    if exc.filename is not None:
        return f"cannot write {exc.filename}: {exc.strerror or exc}"
    return str(exc)


def main(argv: list[str] | None = None) -> int:
    """Run the command line on argv (default sys.argv[1:]); returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    prog = "pvtol"
    try:
        parser = build_parser()
        try:
            args = parser.parse_args(_glue_negative_values(argv))
        except SystemExit as exc:  # --help, --version, usage errors
            return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else EXIT_USAGE)
        prog = f"pvtol {args.command}"
        return args.run(args)
    except PvtolInputError as exc:
        return _fail(prog, str(exc))
    except OSError as exc:
        return _fail(prog, _os_message(exc))
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
