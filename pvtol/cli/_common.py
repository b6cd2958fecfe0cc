"""What every command shares: the one-line-error parser, value parsers, output-path checks."""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

from .. import PvtolInputError
from .._validate import choice
from . import EXIT_USAGE


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one short line (no usage block) and exit status 2."""

    def error(self, message):  # noqa: D401 - argparse API
        message = " ".join(str(message).split())
        if message.startswith("argument "):
            message = message[len("argument "):]
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


# -- value parsers (argparse `type=`): raise ArgumentTypeError with the fix

def number(text: str, *, positive=False, nonnegative=False) -> float:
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


def finite(text):
    return number(text)


def positive(text):
    return number(text, positive=True)


def nonnegative(text):
    return number(text, nonnegative=True)


def numbers(count: int):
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


def named(kind: str, valid):
    def parse(text: str) -> str:
        try:
            return choice(kind, text, valid())
        except PvtolInputError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    parse.__name__ = kind
    return parse


def controller_names():
    from ..controllers import available

    return available()


def method_names():
    from ..integrators import METHODS

    return list(METHODS)


# -- output paths: checked before any work is done

def check_file(option: str, path: str, suffixes) -> Path:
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


def whole_number(text: str, *, least: int = 1) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= {least}, got {text!r}") from None
    if value < least:
        raise argparse.ArgumentTypeError(f"must be >= {least}, got {value}")
    return value


def positive_int(text: str) -> int:
    return whole_number(text, least=1)


def seed(text: str) -> int:
    """A random seed: a whole number >= 0."""
    return whole_number(text, least=0)


#: options of add_run_options that take a value
RUN_VALUE_OPTIONS = ("--out", "--scheduler", "--chunk-size")


def add_run_options(parser, default_out: str, chunk_size: int) -> None:
    """--out, --resume, --scheduler, --chunk-size, --no-progress: the options of every long run."""
    parser.add_argument("--out", default=default_out, metavar="DIR",
                        help="results folder, created if missing (default: %(default)s)")
    parser.add_argument("--resume", action="store_true",
                        help="continue an interrupted run in --out: finished chunks are kept, not redone")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="run the chunks on a Dask distributed scheduler, e.g. tcp://127.0.0.1:8786 "
                             "(default: the local cores; needs pip install 'pvtol[dask]')")
    parser.add_argument("--chunk-size", type=positive_int, default=chunk_size, metavar="N",
                        help="trajectories per saved chunk (default: %(default)s)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(resumable=True, writes_folder=True)


def run_options(args) -> dict:
    """The runner's keyword arguments from add_run_options' options (the folder is made here)."""
    return {"folder": prepare_folder("--out", args.out), "resume": args.resume, "scheduler": args.scheduler,
            "progress": not args.no_progress}
