"""One results-folder format for every command that writes a folder (``--out DIR``).

Every such folder holds:

- ``summary.json``: the command's results, with a ``run`` object in front that says what wrote
  them (format, command, the exact command line, versions, when, how non-finite numbers are
  written, the units of the quantities, the files of the folder). Non-finite numbers are the
  strings "NaN", "inf", "-inf" (`pvtol.analysis.store.NON_FINITE_TEXT`); read it with
  `pvtol.analysis.store.read_json`. Its schema: ``pvtol/analysis/schemas/results.schema.json``.
- ``report.md``: the same run for a reader, with the sections of `REPORT_SECTIONS`.
- the command's data files (``.npz``, ``.csv``) and figures (``.png``), and for the chunked
  commands ``chunks/`` (pvtol.analysis.store).

``--overwrite`` (see `prepare`) removes the command's own earlier results from the
folder, and nothing else.
"""

from __future__ import annotations

import fnmatch
import shlex
from pathlib import Path

from .. import PvtolInputError
from ..analysis.report import METRICS, OUTCOMES, STATUSES, UNITS, Report, simulation_settings, versions  # noqa: F401
from ..analysis.report import SECTIONS as REPORT_SECTIONS  # noqa: F401 - named by the docstring above

FORMAT = "pvtol-results"
FORMAT_VERSION = 1
SUMMARY = "summary.json"
REPORT = "report.md"
#: the files of chunks/ that --overwrite removes (and the temporary files of their atomic writes)
_CHUNK_FILES = (
    "manifest.json",
    "journal.jsonl",
    "chunk_??????.npz",
    ".manifest.json.*",
    ".chunk_??????.npz.*",
    ".journal.jsonl.*",
)


def command_line(args) -> str:
    """The command line as typed (shell-quoted)."""
    return shlex.join(["pvtol", *getattr(args, "argv", [args.command])])


def run_record(args, *, units: dict, files: dict) -> dict:
    """The ``run`` object of summary.json."""
    from ..analysis.store import NON_FINITE_TEXT

    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "command": args.command,
        "command_line": command_line(args),
        "argv": ["pvtol", *getattr(args, "argv", [args.command])],
        "started": getattr(args, "started", None),
        "versions": versions(),
        "non_finite": NON_FINITE_TEXT,
        "units": dict(units),
        "files": dict(files),
    }


def write_summary(folder: Path, args, data: dict, *, units: dict, files: dict) -> Path:
    """summary.json: {"run": run_record, **data}."""
    from ..analysis.store import write_json

    if "run" in data:
        raise RuntimeError("a command's results may not have a key 'run': it is the folder's record")
    return write_json(Path(folder) / SUMMARY, {"run": run_record(args, units=units, files=files), **data})


def report(args, *, title: str, settings: list[str], results: str, definitions: dict, units: dict, files: dict) -> str:
    """report.md of a command: pvtol.analysis.report.Report laid out with the command line and the files."""
    return Report(title, settings, results, definitions, units).to_markdown(
        command_line=command_line(args), started=getattr(args, "started", None), files=files
    )


def write_report(folder: Path, args, report_=None, *, files: dict, **parts) -> Path:
    """report.md into the folder: an analysis's Report (``result.report()``), or its parts."""
    from ._common import write_text

    rep = (
        report_
        if report_ is not None
        else Report(parts["title"], parts["settings"], parts["results"], parts["definitions"], parts["units"])
    )
    return write_text(
        Path(folder) / REPORT,
        rep.to_markdown(command_line=command_line(args), started=getattr(args, "started", None), files=files),
    )


# ---------------------------------------------------------------- --overwrite


def _earlier_command(folder: Path) -> str | None:
    """Which command wrote the folder's earlier results, as far as they say (None: unknown)."""
    import json

    from ..analysis.store import read_own

    for path, key in ((folder / SUMMARY, ("run", "command")), (folder / "chunks" / "manifest.json", ("analysis",))):
        try:
            v = json.loads(read_own(path, what="--out").decode("utf-8"))  # no link followed, no FIFO waited on
            for k in key:
                v = v[k]
        except PvtolInputError:
            if path.name == SUMMARY:
                continue  # replaced, not followed, by the command's atomic write (or --overwrite)
            raise
        except (OSError, ValueError, KeyError, TypeError):
            continue
        if isinstance(v, str):
            return v
    return None


def _own(folder: Path, patterns) -> list[Path]:
    """The regular files (or symbolic links) of ``folder`` whose names match ``patterns``."""
    if not folder.is_dir():
        return []
    return sorted(
        p
        for p in folder.iterdir()
        if (p.is_symlink() or p.is_file()) and any(fnmatch.fnmatchcase(p.name, pat) for pat in patterns)
    )


def own_patterns(files: dict) -> list[str]:
    """A command's FILES and the temporary names of their atomic writes (".NAME.*")."""
    return [*files, *(f".{name}.*" for name in files)]


def _refuse_special_files(folder: Path, files: dict) -> None:
    """A FIFO, socket, device or folder where the command writes one of its files is refused before the run
    (writing it would fail only after all the work)."""
    import stat

    for name in files:
        path = folder / name
        try:
            mode = path.lstat().st_mode
        except OSError:
            continue
        if not (stat.S_ISREG(mode) or stat.S_ISLNK(mode)):  # a link is replaced, not followed
            raise PvtolInputError(
                f"--out: {path} is not a regular file (a folder, FIFO, socket or device) where pvtol writes "
                "its own file; remove it or choose another --out"
            )


def prepare(folder: Path, args, files: dict) -> None:
    """Before a command writes into ``folder`` (which it owns, pvtol.analysis.store.owned_folder):

    - a folder holding another command's results is refused (never mixed, never deleted);
    - ``--overwrite``: the command's own earlier results are removed: the files named in its
      FILES (and their temporary files), and in ``chunks/`` the manifest, the journal and the
      chunk files; ``chunks/`` itself if that leaves it empty. Nothing else is touched.
    - otherwise an earlier run of the same command is refused (``--resume`` continues a chunked
      one; its chunks are then verified by pvtol.analysis.store)."""
    command = args.command
    _refuse_special_files(folder, files)
    earlier = _earlier_command(folder)
    if earlier is not None and earlier != command:
        raise PvtolInputError(
            f"--out: {folder} holds the results of pvtol {earlier}; choose another --out "
            f"(--overwrite replaces only pvtol {command}'s own results)"
        )
    own = _own(folder, own_patterns(files))
    chunks = folder / "chunks"
    chunk_files = _own(chunks, _CHUNK_FILES)
    if getattr(args, "overwrite", False):
        if getattr(args, "resume", False):
            raise PvtolInputError("--overwrite: replaces the earlier results, --resume continues them; give one")
        for p in own + chunk_files:
            p.unlink(missing_ok=True)
        if chunks.is_dir() and not chunks.is_symlink() and not any(chunks.iterdir()):
            chunks.rmdir()
        return
    if getattr(args, "resume", False) or chunk_files:  # pvtol.analysis.store decides (resume or refuse)
        return
    if own:
        names = ", ".join(p.name for p in own[:3]) + (", ..." if len(own) > 3 else "")
        raise PvtolInputError(
            f"--out: {folder} holds the results of an earlier run ({names}): pass --overwrite to "
            "replace them, or choose another --out"
        )


# ---------------------------------------------------------------- shared definitions

# the vocabulary every analysis's report shares is the analyses' own (pvtol.analysis.report)
