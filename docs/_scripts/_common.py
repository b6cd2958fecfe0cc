"""Shared by the docs build's page generators (run by mkdocs-gen-files; nothing here is public)."""

from __future__ import annotations

import os

os.environ.setdefault("MPLBACKEND", "Agg")

#: the size of the build-time comparison on each controller page (the full run is `pvtol compare`)
COMPARE_SIZE = {"n_sample": 8, "roa_resolution": 4, "cases": ["nominal", "eps=0.5", "hold=50ms", "thrust[0,4]"]}


def fence(text: str, lang: str = "") -> str:
    """text as a fenced code block that no backtick inside it can close."""
    ticks = "```"
    while ticks in text:
        ticks += "`"
    return f"{ticks}{lang}\n{text.rstrip()}\n{ticks}"
