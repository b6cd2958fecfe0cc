"""The CLI reference, generated from the argparse parsers that ``pvtol`` itself runs (mkdocs-gen-files).

``pvtol.cli.main.build_parser()`` builds the parser of ``pvtol`` and of every command; this walks
it, so every command, argument, default and help line on the page is the one the program has.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import mkdocs_gen_files

sys.path.insert(0, str(Path(__file__).parent))
from _common import fence

os.environ["COLUMNS"] = "100"  # argparse wraps help to the terminal: one width for every build
from pvtol.cli.main import COMMANDS, build_parser


def _escape(text: str) -> str:
    return text.replace("|", "\\|").replace("[", "\\[").replace("\n", " ")


def option_rows(parser: argparse.ArgumentParser) -> list[str]:
    """One table row per argument: its flags (or name), metavar, default and help."""
    rows = ["| argument | value | default | help |", "|---|---|---|---|"]
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            continue
        flags = ", ".join(f"`{o}`" for o in action.option_strings) or f"`{action.dest}` (positional)"
        if action.nargs == 0:
            value = "(flag)"
        else:
            value = (
                f"`{action.metavar or action.dest.upper()}`"
                if not isinstance(action.metavar, tuple)
                else " ".join(f"`{m}`" for m in action.metavar)
            )
        if action.choices and not action.metavar:
            value = ", ".join(f"`{c}`" for c in action.choices)
        default = (
            "" if action.default in (None, argparse.SUPPRESS, False) or action.nargs == 0 else f"`{action.default}`"
        )
        help_text = (action.help or "") % {"default": action.default, "prog": parser.prog} if action.help else ""
        rows.append(f"| {flags} | {value} | {_escape(default)} | {_escape(help_text)} |")
    return rows


def subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def page() -> str:
    top = build_parser()
    subs = subparsers(top)
    out = [
        "# CLI reference",
        "",
        "Generated at each build from the parsers of `pvtol` (`pvtol.cli.main.build_parser()`), so it lists "
        "exactly the commands and options the program accepts, with their help lines. For what the commands "
        "do and how their output reads, see [the command line](command-line.md).",
        "",
        "## pvtol",
        "",
        fence(top.format_help(), "text"),
        "",
    ]
    for name in COMMANDS:
        p = subs[name]
        out += [f"## pvtol {name}", "", fence(p.format_usage().strip(), "text"), ""]
        if p.description:
            out += [_escape(p.description), ""]
        out += option_rows(p) + [""]
    return "\n".join(out)


with mkdocs_gen_files.open("reference/cli.md", "w") as f:
    f.write(page())
mkdocs_gen_files.set_edit_path("reference/cli.md", "pvtol/cli/main.py")
