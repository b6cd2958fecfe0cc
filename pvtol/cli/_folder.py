"""One results-folder format for every command that writes a folder (``--out DIR``).

Every such folder holds:

- ``summary.json``: the command's results, with a ``run`` object in front that says what wrote
  them (format, command, the exact command line, versions, when, how non-finite numbers are
  written, the units of the quantities, the files of the folder). Non-finite numbers are the
  strings "NaN", "inf", "-inf" (:data:`pvtol.analysis.store.NON_FINITE_TEXT`); read it with
  :func:`pvtol.analysis.store.read_json`. Its schema: ``pvtol/analysis/schemas/results.schema.json``.
- ``report.md``: the same run for a reader, with the sections of :data:`REPORT_SECTIONS`.
- the command's data files (``.npz``, ``.csv``) and figures (``.png``), and for the chunked
  commands ``chunks/`` (pvtol.analysis.store).

``--overwrite`` (see :func:`prepare`) removes the command's own earlier results from the
folder, and nothing else.
"""

from __future__ import annotations

import datetime
import fnmatch
import shlex
import sys
from pathlib import Path

from .. import PvtolInputError

FORMAT = "pvtol-results"
FORMAT_VERSION = 1
SUMMARY = "summary.json"
REPORT = "report.md"
#: the sections of every report.md, in this order
REPORT_SECTIONS = ("What was run", "Settings", "Results", "Definitions", "Units", "Files")
#: the files of chunks/ that --overwrite removes (and the temporary files of their atomic writes)
_CHUNK_FILES = ("manifest.json", "journal.jsonl", "chunk_??????.npz", ".manifest.json.*", ".chunk_??????.npz.*",
                ".journal.jsonl.*")


def versions() -> dict[str, str]:
    """pvtol's, Python's and the numerical libraries' versions (from the installed metadata: no
    import)."""
    from importlib import metadata

    from .. import __version__

    out = {"pvtol": __version__, "python": sys.version.split()[0]}
    for name in ("numpy", "scipy", "numba", "matplotlib"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:  # pragma: no cover - a core dependency
            out[name] = "not installed"
    return out


def command_line(args) -> str:
    """The command line as typed (shell-quoted)."""
    return shlex.join(["pvtol", *getattr(args, "argv", [args.command])])


def run_record(args, *, units: dict, files: dict) -> dict:
    """The ``run`` object of summary.json."""
    from ..analysis.store import NON_FINITE_TEXT

    return {"format": FORMAT, "format_version": FORMAT_VERSION, "command": args.command,
            "command_line": command_line(args), "argv": ["pvtol", *getattr(args, "argv", [args.command])],
            "started": getattr(args, "started", None), "versions": versions(), "non_finite": NON_FINITE_TEXT,
            "units": dict(units), "files": dict(files)}


def write_summary(folder: Path, args, data: dict, *, units: dict, files: dict) -> Path:
    """summary.json: {"run": run_record, **data}."""
    from ..analysis.store import write_json

    if "run" in data:
        raise RuntimeError("a command's results may not have a key 'run': it is the folder's record")
    return write_json(Path(folder) / SUMMARY, {"run": run_record(args, units=units, files=files), **data})


def report(args, *, title: str, settings: list[str], results: str, definitions: dict, units: dict,
           files: dict) -> str:
    """report.md: the REPORT_SECTIONS, each a reader can follow without the others."""
    v = versions()
    lines = [f"# {title}", "", "## What was run", "", "```", command_line(args), "```", "",
             f"pvtol {v['pvtol']}, Python {v['python']}, numpy {v['numpy']}, scipy {v['scipy']}, numba {v['numba']}, "
             f"matplotlib {v['matplotlib']}; started {getattr(args, 'started', None) or 'unknown'}.", "",
             "## Settings", ""]
    lines += [f"- {s}" for s in settings]
    lines += ["", "## Results", "", results.strip(), "", "## Definitions", ""]
    lines += [f"- **{k}**: {d}" for k, d in definitions.items()]
    lines += ["", "## Units", "", "Normalized units of eq. (1) unless said: lengths in L, time in T = sqrt(L/g), "
              "angles in rad, u1 in L/T^2 (hover: g = 1), u2 in rad/T^2; with g = 1, L = 1 these are the paper's "
              "plain numbers.", ""]
    lines += [f"- {k}: {u}" for k, u in units.items()]
    from ..analysis.store import NON_FINITE_TEXT

    lines += ["", "## Files", "", f"In {SUMMARY} (and here), {NON_FINITE_TEXT}. Load it with "
              "`pvtol.analysis.store.read_json(path)`; the .npz files with `numpy.load(path)`.", ""]
    lines += [f"- `{k}`: {d}" for k, d in files.items()]
    return "\n".join(lines) + "\n"


def write_report(folder: Path, args, **parts) -> Path:
    from ._common import write_text

    return write_text(Path(folder) / REPORT, report(args, **parts))


# ---------------------------------------------------------------- --overwrite

def _earlier_command(folder: Path) -> str | None:
    """Which command wrote the folder's earlier results, as far as they say (None: unknown)."""
    import json

    for path, key in ((folder / SUMMARY, ("run", "command")), (folder / "chunks" / "manifest.json", ("analysis",))):
        try:
            v = json.loads(path.read_text(encoding="utf-8"))
            for k in key:
                v = v[k]
        except (OSError, ValueError, KeyError, TypeError):
            continue
        if isinstance(v, str):
            return v
    return None


def _own(folder: Path, patterns) -> list[Path]:
    """The regular files (or symbolic links) of ``folder`` whose names match ``patterns``."""
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if (p.is_symlink() or p.is_file())
                  and any(fnmatch.fnmatchcase(p.name, pat) for pat in patterns))


def own_patterns(files: dict) -> list[str]:
    """A command's FILES and the temporary names of their atomic writes (".NAME.*")."""
    return [*files, *(f".{name}.*" for name in files)]


def prepare(folder: Path, args, files: dict) -> None:
    """Before a command writes into ``folder`` (which it owns, pvtol.analysis.store.owned_folder):

    - a folder holding another command's results is refused (never mixed, never deleted);
    - ``--overwrite``: the command's own earlier results are removed: the files named in its
      FILES (and their temporary files), and in ``chunks/`` the manifest, the journal and the
      chunk files; ``chunks/`` itself if that leaves it empty. Nothing else is touched.
    - otherwise an earlier run of the same command is refused (``--resume`` continues a chunked
      one; its chunks are then verified by pvtol.analysis.store)."""
    command = args.command
    earlier = _earlier_command(folder)
    if earlier is not None and earlier != command:
        raise PvtolInputError(f"--out: {folder} holds the results of pvtol {earlier}; choose another --out (--overwrite "
                              f"replaces only pvtol {command}'s own results)")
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
        raise PvtolInputError(f"--out: {folder} holds the results of an earlier run ({names}): pass --overwrite to "
                              "replace them, or choose another --out")


# ---------------------------------------------------------------- shared definitions

#: what each trajectory outcome means (theorem, lyapunov, sweep, roa, compare)
OUTCOMES = {
    "converged": "stopped early once ||state - target|| < converge_tol (the early-stop tolerance of the run)",
    "diverged": "||state - target|| passed diverge_bound, or the state stopped being finite (beyond the bound, "
                "not necessarily unbounded)",
    "left_domain": "the controller could not be evaluated any more (for the paper law: |theta| reached pi/2)",
    "undecided": "neither by the horizon t_final (or the step limit was reached)",
    "outside_domain": "(roa) the initial state is outside the law's domain: not simulated",
}
#: what each simulation status means (reproduce, simulate)
STATUSES = {
    "finished": "ran to t_final", "converged": OUTCOMES["converged"], "diverged": OUTCOMES["diverged"],
    "left_domain": OUTCOMES["left_domain"], "step_limit": "max_steps attempted steps, or the step size underflowed",
}
#: the per-trajectory metrics every analysis reports
METRICS = {
    "settling_time": "when ||state - target|| fell below settle_tol for good, found exactly (NaN: never)",
    "peak_u1 / peak_abs_u1": "max |u1| of the applied thrust over the integrator's steps and the output times",
    "min_u1": "lowest applied thrust (negative: the law pushes down)",
    "peak_u2 / peak_abs_u2": "max |u2| of the applied rolling moment",
    "max_abs_theta": "max |theta| along the trajectory",
    "final_norm": "||state - target|| at the end of the trajectory",
    "effort": "integral of ||u - u_hover||^2 dt, u_hover = (g, 0)",
    "||state||": "the Euclidean norm of (x, y, theta, x_dot, y_dot, theta_dot) - target, theta modulo 2 pi",
}
#: units of the quantities that appear in every folder
UNITS = {
    "t, t_final, t_end, settling_time, hold, delay, dt_out, wall_time_s, run_time_s": "T (s for wall-clock times)",
    "x, y, target": "L", "theta": "rad", "x_dot, y_dot": "L/T", "theta_dot": "rad/T",
    "u1 (peak_u1, min_u1)": "L/T^2 (the thrust per unit mass; hover: g = 1)", "u2 (peak_u2)": "rad/T^2",
    "effort": "(L/T^2)^2 T", "eps": "L (the coupling of eq. (1); 1 for normalized units)",
    "rtol, atol, converge_tol, settle_tol, diverge_bound, fractions, counts": "1 (dimensionless)",
}


def simulation_settings(d: dict) -> list[str]:
    """The settings lines of a simulation's parameters (the keys that are present)."""
    names = {"t_final": "horizon t_final", "method": "method", "rtol": "rtol", "atol": "atol",
             "converge_tol": "early stop converge_tol", "diverge_bound": "diverge_bound",
             "settle_tol": "settle_tol", "max_steps": "max_steps", "hold": "hold", "dt_out": "output grid dt_out"}
    return [f"{label}: {d[k]}" for k, label in names.items() if k in d and d[k] is not None]
