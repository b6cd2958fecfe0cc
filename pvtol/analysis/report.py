"""The report an analysis renders of itself: ``report.md`` of a results folder, from the result.

Every analysis result has a ``report()`` method that returns a `Report`: its title, the settings
of the run, its results in markdown, the definitions of the words it uses and the units of its
quantities. `Report.to_markdown` lays these out in the sections of `SECTIONS`, with the command
line that ran it and the folder's files when the command line gives them. The vocabulary that
every analysis shares (the trajectory outcomes, the simulation statuses, the per-trajectory
metrics and the units) is written here once.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field

#: the sections of every report.md, in this order
SECTIONS = ("What was run", "Settings", "Results", "Definitions", "Units", "Files")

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
    "finished": "ran to t_final",
    "converged": OUTCOMES["converged"],
    "diverged": OUTCOMES["diverged"],
    "left_domain": OUTCOMES["left_domain"],
    "step_limit": "max_steps attempted steps, or the step size underflowed",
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
    "x, y, target": "L",
    "theta": "rad",
    "x_dot, y_dot": "L/T",
    "theta_dot": "rad/T",
    "u1 (peak_u1, min_u1)": "L/T^2 (the thrust per unit mass; hover: g = 1)",
    "u2 (peak_u2)": "rad/T^2",
    "effort": "(L/T^2)^2 T",
    "eps": "L (the coupling of eq. (1); 1 for normalized units)",
    "rtol, atol, converge_tol, settle_tol, diverge_bound, fractions, counts": "1 (dimensionless)",
}


def versions() -> dict[str, str]:
    """pvtol's, Python's and the numerical libraries' versions, from the installed metadata (no import).

    Returns
    -------
    dict
        Package name -> version ("not installed" for a missing one).
    """
    from importlib import metadata

    from .. import __version__

    out = {"pvtol": __version__, "python": sys.version.split()[0]}
    for name in ("numpy", "scipy", "numba", "matplotlib"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:  # pragma: no cover - a core dependency
            out[name] = "not installed"
    return out


def simulation_settings(d: dict) -> list[str]:
    """The settings lines of a simulation's parameters (the keys that are present).

    Parameters
    ----------
    d : dict
        Simulation settings (t_final, method, rtol, atol, converge_tol, ...).

    Returns
    -------
    list of str
        One "name: value" line per known key present and not None. Raises nothing.
    """
    names = {
        "t_final": "horizon t_final",
        "method": "method",
        "rtol": "rtol",
        "atol": "atol",
        "converge_tol": "early stop converge_tol",
        "diverge_bound": "diverge_bound",
        "settle_tol": "settle_tol",
        "max_steps": "max_steps",
        "hold": "hold",
        "dt_out": "output grid dt_out",
    }
    return [f"{label}: {d[k]}" for k, label in names.items() if k in d and d[k] is not None]


def g4(v) -> str:
    """A number in 4 significant digits, "—" for None or a non-finite float.

    Parameters
    ----------
    v : float or None

    Returns
    -------
    str
    """
    return "—" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.4g}"


@dataclass(frozen=True)
class Report:
    """What a results folder's report.md says about one run, from the analysis's result.

    Parameters
    ----------
    title : str
        The report's title.
    settings : list of str
        One line per setting of the run.
    results : str
        The results, in markdown.
    definitions : dict
        Word -> what it means in this report.
    units : dict
        Quantity -> its unit.
    source : str
        What made the result (the analysis function), said when no command line is given.

    Raises
    ------
    PvtolInputError
        Never: a Report holds text.
    """

    title: str
    settings: list
    results: str
    definitions: dict = field(default_factory=dict)
    units: dict = field(default_factory=lambda: dict(UNITS))
    source: str = "pvtol"

    def to_markdown(
        self, *, command_line: str | None = None, started: str | None = None, files: dict | None = None
    ) -> str:
        """report.md: the sections of SECTIONS, each a reader can follow without the others.

        Parameters
        ----------
        command_line : str, optional
            The command line that ran the analysis (None: the report says it came from `source`).
        started : str, optional
            When the run started (ISO 8601).
        files : dict, optional
            The folder's files: name or pattern -> what it holds (None: a report without a folder).

        Returns
        -------
        str
            The markdown, ending with a newline. Raises nothing.
        """
        from .store import NON_FINITE_TEXT

        v = versions()
        run = ["```", command_line, "```"] if command_line is not None else [f"From Python: `{self.source}`."]
        lines = [
            f"# {self.title}",
            "",
            "## What was run",
            "",
            *run,
            "",
            f"pvtol {v['pvtol']}, Python {v['python']}, numpy {v['numpy']}, scipy {v['scipy']}, numba "
            f"{v['numba']}, matplotlib {v['matplotlib']}; started {started or 'unknown'}.",
            "",
            "## Settings",
            "",
        ]
        lines += [f"- {s}" for s in self.settings]
        lines += ["", "## Results", "", self.results.strip(), "", "## Definitions", ""]
        lines += [f"- **{k}**: {d}" for k, d in self.definitions.items()]
        lines += [
            "",
            "## Units",
            "",
            "Normalized units of eq. (1) unless said: lengths in L, time in T = sqrt(L/g), "
            "angles in rad, u1 in L/T^2 (hover: g = 1), u2 in rad/T^2; with g = 1, L = 1 these are the paper's "
            "plain numbers.",
            "",
        ]
        lines += [f"- {k}: {u}" for k, u in self.units.items()]
        lines += [
            "",
            "## Files",
            "",
            f"In summary.json (and here), {NON_FINITE_TEXT}. Load it with "
            "`pvtol.analysis.store.read_json(path)`; the .npz files with `numpy.load(path)`.",
            "",
        ]
        lines += [f"- `{k}`: {d}" for k, d in (files or {}).items()] or [
            "- (none: this report was rendered from the result, not written to a folder)"
        ]
        return "\n".join(lines) + "\n"


__all__ = ["METRICS", "OUTCOMES", "Report", "SECTIONS", "STATUSES", "UNITS", "g4", "simulation_settings", "versions"]
