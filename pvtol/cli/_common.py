"""What every command shares: the one-line-error parser, value parsers, output-path checks, and
the simulation flags, made from the option groups' fields (`add_simulation_options`)."""

from __future__ import annotations

import argparse
import os
import re
from pathlib import Path

from .. import PvtolInputError
from .._validate import _show, choice, number_text, regular_file, scheduler_address, shorten
from . import EXIT_USAGE

#: longest error line (the echoed values in it are shortened first, see one_line)
MAX_MESSAGE = 400
#: argparse's own messages that echo what was typed: (before, the echo, after)
_ARGPARSE_ECHOES = (
    re.compile(r"^(.*invalid choice: )(.*)( \(choose from .*\))$"),
    re.compile(r"^(.*invalid .+? value: )(.*)()$"),
    re.compile(r"^(.*unrecognized arguments: )(.*)()$"),
)


def one_line(message: str) -> str:
    """An error message as one short line: whitespace collapsed, the value argparse echoes
    shortened as the package's own messages shorten theirs (_validate._show), the whole capped."""
    text = " ".join(str(message).split())
    for pattern in _ARGPARSE_ECHOES:
        m = pattern.match(text)
        if m:
            text = m.group(1) + shorten(m.group(2)) + m.group(3)
            break
    return shorten(text, MAX_MESSAGE)


class _Once:
    """Mixin of the parser's store actions: an option given twice is an error, not "the last
    one wins" (which hides a mistyped command line, and results depend on the options)."""

    def __call__(self, parser, namespace, values, option_string=None):
        given = parser.__dict__.setdefault("_given", {})
        if self.dest in given and option_string is not None:
            raise argparse.ArgumentError(self, f"given twice ({given[self.dest]} and {option_string}); give it once")
        given[self.dest] = option_string
        super().__call__(parser, namespace, values, option_string)


class _StoreOnce(_Once, argparse._StoreAction):
    pass


class _StoreTrueOnce(_Once, argparse._StoreTrueAction):
    pass


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one short line (no usage block) and exit status 2,
    where an option may be given once, and where every option that takes a value gets one."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.register("action", None, _StoreOnce)
        self.register("action", "store", _StoreOnce)
        self.register("action", "store_true", _StoreTrueOnce)

    def parse_known_args(self, args=None, namespace=None):
        self._given = {}
        namespace, extras = super().parse_known_args(args, namespace)
        for action in self._actions:
            # "--out=--": argparse drops the "--" and stores [] without calling the type function
            if action.option_strings and action.nargs is None and getattr(namespace, action.dest, None) == []:
                self.error(f"argument {'/'.join(action.option_strings)}: expected one argument")
        return namespace, extras

    def error(self, message):  # argparse API
        message = one_line(message)
        if message.startswith("argument "):
            message = message[len("argument ") :]
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def option_labels(parser: argparse.ArgumentParser, command: str) -> dict[str, str]:
    """The options of a command by the library argument they set ("t_final": "--t-final"), for
    _validate.labels: the library's messages then name the options as the user typed them."""
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {
        a.dest: a.option_strings[-1]
        for a in sub.choices[command]._actions
        if a.option_strings and a.dest not in ("help", argparse.SUPPRESS)
    }


# -- value parsers (argparse `type=`): raise ArgumentTypeError with the fix


def number(text: str, *, positive=False, nonnegative=False) -> float:
    """A finite number or a multiple of pi (pvtol._validate.number_text: the one parser of every
    command's numbers)."""
    try:
        value = number_text(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    if positive and value <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {shorten(text.strip())}")
    if nonnegative and value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {shorten(text.strip())}")
    return value


def finite(text):
    return number(text)


def positive(text):
    return number(text, positive=True)


def nonnegative(text):
    return number(text, nonnegative=True)


def numbers(count: int, *, least: int | None = None):
    """``count`` comma-separated numbers (each as `number`); with ``least``, also a
    single number, repeated ``count`` times (``--noise 0.01`` for all six states)."""

    def parse(text: str) -> tuple[float, ...]:
        parts = [p.strip() for p in text.split(",")]
        if len(parts) == 1 and least == 1 and parts[0] != "":
            parts = parts * count
        if len(parts) != count or any(p == "" for p in parts):
            got = len([p for p in parts if p != ""])
            one = "one number or " if least == 1 else ""
            raise argparse.ArgumentTypeError(f"expected {one}{count} comma-separated numbers, got {got}")
        values = []
        for p in parts:
            try:
                values.append(number_text(p))
            except ValueError as exc:
                raise argparse.ArgumentTypeError(f"{exc} (expected {count} comma-separated numbers)") from None
        return tuple(values)

    parse.__name__ = f"{count} numbers"
    return parse


def bounds(text: str) -> tuple[float, float]:
    """An actuator bound on (u1, u2): two comma-separated numbers, each finite, a multiple of pi,
    or inf / -inf for "no bound on this input" (``--u-min 0,-inf``)."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 2 or "" in parts:
        raise argparse.ArgumentTypeError(
            f"expected two comma-separated numbers U1,U2 (inf or -inf: no bound), got {_show(text)}"
        )
    out = []
    for p in parts:
        if p.lower() in ("inf", "+inf", "-inf", "infinity", "+infinity", "-infinity"):
            out.append(float(p))
            continue
        try:
            out.append(number_text(p))
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"{exc} (expected U1,U2; inf or -inf: no bound)") from None
    return tuple(out)


def named(kind: str, valid):
    def parse(text: str) -> str:
        try:
            return choice(kind, text, valid())
        except PvtolInputError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    parse.__name__ = kind
    return parse


def path(text: str) -> str:
    """A file or folder name: not empty (which would mean the current folder), no NUL byte."""
    if not text:
        raise argparse.ArgumentTypeError("expected a file or folder name, got nothing")
    if "\0" in text:
        raise argparse.ArgumentTypeError(f"{_show(text)} holds a NUL byte, which no file name can")
    return text


def scheduler(text: str) -> str:
    """A Dask scheduler address, its form checked before any work."""
    try:
        return scheduler_address("address", text)
    except PvtolInputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def plugin(text: str) -> str:
    """``--plugin MODULE``: import the module now (before the command's options are read), so that
    the controllers it registers (pvtol.controllers.register) are known to every option."""
    import importlib

    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*", text):
        raise argparse.ArgumentTypeError(
            f"{_show(text)} is not a module name; give a dotted name such as "
            "mypackage.controllers (the module must be importable: on sys.path)"
        )
    try:
        importlib.import_module(text)
    except PvtolInputError as exc:
        raise argparse.ArgumentTypeError(f"module {text}: {exc}") from None
    except ImportError as exc:
        raise argparse.ArgumentTypeError(f"cannot import {text}: {exc} (is it on PYTHONPATH?)") from None
    except Exception as exc:  # the module's own error, as one line
        raise argparse.ArgumentTypeError(f"importing {text} failed: {type(exc).__name__}: {exc}") from None
    return text


def controller_names():
    from ..controllers import available

    return available()


def method_names():
    from ..integrators import METHODS

    return METHODS  # its resolve(): any case, scipy's names as aliases


# -- output paths: checked before any work is done


def check_file(option: str, path: str, suffixes) -> Path:
    p = Path(path)
    regular_file(option, p, exists=False)  # a folder, a FIFO or a device: not a file to write
    if p.suffix.lower() not in suffixes:
        raise PvtolInputError(
            f"{option}: cannot tell the file type of {_show(path)}; give a name ending in {' or '.join(suffixes)}"
        )
    folder = p.parent
    if not folder.is_dir():
        raise PvtolInputError(f"{option}: folder {folder} does not exist; create it first")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise PvtolInputError(f"{option}: folder {folder} is not writable")
    return p


def prepare_folder(option: str, path: str) -> Path:
    """The results folder of a command, which its run owns and has created (pvtol.cli.main)."""
    p = Path(path)
    if not p.is_dir():
        raise PvtolInputError(f"{option}: {path} is not a folder")
    if not os.access(p, os.W_OK | os.X_OK):
        raise PvtolInputError(f"{option}: folder {p} is not writable")
    return p


def write_text(path: Path, text: str) -> Path:
    from ..simulation import atomic_write

    def write(tmp):
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)

    return atomic_write(path, write)


def wrote(path) -> None:
    print(f"wrote {path}", flush=True)


class closing_figures:
    """Around a command: every pyplot figure it opened is closed when it ends, also on an error
    (the commands close each figure once saved; this catches the rest). Does not import
    matplotlib: a command that draws nothing pays nothing."""

    def __enter__(self):
        import sys

        plt = sys.modules.get("matplotlib.pyplot")
        self.before = set(plt.get_fignums()) if plt is not None else set()
        return self

    def __exit__(self, *exc):
        import sys

        plt = sys.modules.get("matplotlib.pyplot")
        if plt is not None:
            for num in set(plt.get_fignums()) - self.before:
                plt.close(num)
        return False


def whole_number(text: str, *, least: int = 1) -> int:
    try:
        if not text.isascii():  # int() reads other scripts' digits ("١" is 1)
            raise ValueError(text)
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= {least}, got {_show(text)}") from None
    if value < least:
        raise argparse.ArgumentTypeError(f"must be >= {least}, got {shorten(str(value))}")
    return value


def positive_int(text: str) -> int:
    return whole_number(text, least=1)


def nonnegative_int(text: str) -> int:
    return whole_number(text, least=0)


def seed(text: str) -> int:
    """A random seed: a whole number >= 0."""
    return whole_number(text, least=0)


#: options of add_run_options that take a value
RUN_VALUE_OPTIONS = ("--out", "--scheduler", "--chunk-size")


def add_run_options(parser, default_out: str, chunk_size: int, chunk_help: str | None = None) -> None:
    """--out, --resume, --overwrite, --scheduler, --chunk-size, --no-progress: the options of every
    long run. ``chunk_help``: the help of --chunk-size where a chunk is not a set of trajectories."""
    parser.add_argument(
        "--out",
        type=path,
        default=default_out,
        metavar="DIR",
        help="results folder, created if missing (default: %(default)s)",
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue an interrupted run in --out: finished chunks are kept, not redone",
    )
    add_overwrite(parser)
    parser.add_argument(
        "--scheduler",
        type=scheduler,
        metavar="ADDRESS",
        help="run the chunks on a Dask distributed scheduler, e.g. tcp://127.0.0.1:8786 "
        "(default: the local cores; needs pip install 'pvtol[dask]')",
    )
    parser.add_argument(
        "--chunk-size",
        type=positive_int,
        default=chunk_size,
        metavar="N",
        help=chunk_help or "trajectories per saved chunk (default: %(default)s)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(resumable=True, writes_folder=True)


def add_overwrite(parser) -> None:
    """--overwrite, on every command that writes a folder (pvtol.cli._folder.prepare)."""
    parser.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an earlier run of this command in --out: its own files (those its report.md "
        "lists) and chunks/ are deleted first, nothing else; refused while another run owns "
        "the folder, and for a folder of another command (default: refuse an earlier run)",
    )


def run_options(args) -> dict:
    """The runner's keyword arguments from add_run_options' options (the folder is made here)."""
    return {
        "folder": prepare_folder("--out", args.out),
        "resume": args.resume,
        "scheduler": args.scheduler,
        "progress": not args.no_progress,
    }


# -- the simulation flags: one per field of the option groups (pvtol.simulation.options)

#: the value parser of each field type the groups' metadata names (pvtol.simulation.options.option)
FIELD_TYPES = {
    "positive": positive,
    "nonnegative": nonnegative,
    "finite": finite,
    "bounds": bounds,
    "noise": numbers(6, least=1),
    "seed": seed,
    "positive_int": positive_int,
    "method": named("method", method_names),
}
#: every group, for a command that simulates with all of them
ALL_GROUPS = ("plant", "integration", "sampling", "limits", "outcomes")


def _option_fields(groups):
    """(field, flag) of every field of the groups that has a flag (a type in its metadata)."""
    from dataclasses import fields

    from ..simulation.options import GROUPS

    for group in groups:
        for f in fields(GROUPS[group]):
            if f.metadata.get("type") is not None:
                yield f, f.metadata.get("flag") or "--" + f.name.replace("_", "-")


def simulation_flags(groups) -> tuple[str, ...]:
    """The flags add_simulation_options adds for groups (for a command's VALUE_OPTIONS: those that
    take a value)."""
    return tuple(flag for f, flag in _option_fields(groups) if f.metadata["type"] != "exact")


def add_simulation_options(parser, groups=ALL_GROUPS, *, defaults=None, skip=(), help=None) -> None:
    """Add a flag for every field of the option groups a command takes: its name, help text and
    value type come from the field (``pvtol.simulation.options.option``), so a field added to a
    group is a flag of every command that takes the group.

    parser: the command's parser; groups: the group keywords it takes ("integration", ...);
    defaults: the command's own defaults by field name (its analysis's; default: the group's);
    skip: fields the command offers its own way; help: help texts by field name that replace the
    group's (e.g. to say what --aircraft changes). Does not raise.
    """
    defaults, help = defaults or {}, help or {}
    for f, flag in _option_fields(groups):
        if f.name in skip:
            continue
        kind, text = f.metadata["type"], help.get(f.name, f.metadata["help"])
        if kind == "method":
            text = text.format(methods=", ".join(method_names()))
        if kind == "exact":  # the inverted switch of interpolate
            parser.add_argument(flag, action="store_true", help=text)
            continue
        parser.add_argument(
            flag,
            dest=f.name,
            type=FIELD_TYPES[kind],
            default=defaults.get(f.name, f.default),
            metavar=f.metadata.get("metavar"),
            help=text,
        )


def changed_flags(args, groups=ALL_GROUPS) -> list[str]:
    """The flags of add_simulation_options whose value is not their field's default (those given
    with another value): for a command that refuses them in some case. Does not raise."""
    from dataclasses import MISSING

    out = []
    for f, flag in _option_fields(groups):
        if f.metadata["type"] == "exact":
            if getattr(args, flag[2:].replace("-", "_")):
                out.append(flag)
        elif f.default is not MISSING and getattr(args, f.name) != f.default:
            out.append(flag)
    return out


def simulation_options(args, groups=ALL_GROUPS, *, skip=()) -> dict:
    """The flat simulation options of the flags add_simulation_options added (those given or with
    a default; None is left out, so that the library's default applies), for ``pvtol.simulate``
    or an analysis. Does not raise."""
    out = {}
    for f, flag in _option_fields(groups):
        if f.name in skip:
            continue
        if f.metadata["type"] == "exact":
            if getattr(args, flag[2:].replace("-", "_")):
                out[f.name] = False
            continue
        value = getattr(args, f.name)
        if value is not None:
            out[f.name] = value
    return out
