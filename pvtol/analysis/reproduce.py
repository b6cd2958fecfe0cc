"""The paper's section 5 as a library function.

Fantoni, Lozano & Castillo (2002), section 5: the aircraft starts at
(x, y, θ, ẋ, ẏ, θ̇) = (2, 4, π/3, 3, 1, 1); the law (8), (17), designed on ε = 0, is applied to
plants with ε = 0 and ε ≠ 0, and "for ε ≤ 0.3 the results were very similar as for ε = 0".
Figures 2 and 3 (missing from the text) show the states and the two inputs for ε = 0.3.

`reproduce` runs all ε in one batched simulation on a common output grid and puts
numbers on that claim: per ε, the settling time, the peaks of the inputs, the largest attitude
and the largest deviation from the ε = 0 run.

Horizon: 20 s by default. The paper's figures span about 20 s, and with its gains (all three
polynomials s² + 2s + 1) the closed loop is a chain of double poles at −1, so the slowest state
(x) decays like a polynomial in t times e^(−t): ‖state‖ falls below 1e-2 around t ≈ 15 s and is
about 1e-3 at 20 s, so the settling time lies inside the horizon with margin and the figures show
the whole transient. A trajectory that has not settled by ``t_final`` reports NaN.

Peaks and extremes are the simulator's: over the accepted steps and the output times. The
settling time is the simulator's too: the exact time the norm crosses the tolerance for good.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validate import PvtolInputError, finite_array
from .._version import __version__
from ..controllers import make as _make_controller
from ..model import STATE_NAMES
from ..simulation import SimulationResult, output_grid, simulate
from ..simulation.options import analysis_options

#: the paper's section-5 initial state (x, y, θ, ẋ, ẏ, θ̇) = (2, 4, π/3, 3, 1, 1)
PAPER_X0 = (2.0, 4.0, math.pi / 3, 3.0, 1.0, 1.0)
#: the ε values of the paper's section 5 (ε = 0 first: it is the reference for deviations)
PAPER_EPS = (0.0, 0.1, 0.2, 0.3)
#: default horizon (s): the span of the paper's figures (see the module docstring)
DEFAULT_T_FINAL = 20.0
DEFAULT_DT_OUT = 0.01

#: summary columns: key in each row, Markdown header, number format
COLUMNS = (
    ("eps", "ε", "{:g}"),
    ("status", "status", "{}"),
    ("settling_time", "t_settle", "{:.3f}"),
    ("peak_abs_u1", "peak \\|u1\\|", "{:.4g}"),
    ("min_u1", "min u1", "{:.4g}"),
    ("peak_abs_u2", "peak \\|u2\\|", "{:.4g}"),
    ("max_abs_theta", "max \\|θ\\|", "{:.4f}"),
    ("final_norm", "final ‖state‖", "{:.3g}"),
    ("max_deviation", "max dev. from ε=0", "{:.4g}"),
    ("worst_state", "worst state", "{}"),
    ("max_relative_deviation", "max rel. dev.", "{:.3g}"),
)


def _nanmax(a, axis=None):
    """nanmax that gives NaN (not a warning) for all-NaN slices."""
    a = np.asarray(a, dtype=float)
    with np.errstate(invalid="ignore"):
        out = np.fmax.reduce(a, axis=axis) if a.size else np.nan
    return out


def _num(v):
    """A Python float (NaN and ±inf kept: pvtol.analysis.store.write_json writes them as "NaN",
    "inf", "-inf")."""
    return float(v)


#: the words of a section-5 report: the columns of the table
REPORT_DEFINITIONS = {
    "eps": "the plant's coupling (the law is designed on eps = 0)",
    "status": "the simulation's status (see below)",
    "t_settle / settling_time": "when ||state|| fell below settle_tol for good, found exactly (not read off a grid)",
    "peak |u1| / peak_abs_u1, min u1 / min_u1, peak |u2| / peak_abs_u2": "over the integrator's steps and the "
    "output grid",
    "max |theta| / max_abs_theta": "the largest |theta| reached",
    "final ||state|| / final_norm": "||state|| at t_final",
    "max dev. from eps=0 / max_deviation": "the largest |state_eps(t) - state_0(t)| over the output grid and the "
    "six states",
    "worst state / worst_state": "the state where that deviation is largest",
    "max rel. dev. / max_relative_deviation": "per state, the deviation divided by that state's peak in the "
    "eps = 0 run; the largest of the six",
    "deviation": "(summary.json) the per-state maximum deviation, by state name",
}


@dataclass(frozen=True, eq=False)
class Reproduction:
    """The section-5 runs: one batched result (trajectory i has ε = ``eps[i]``) and a summary.

    Parameters
    ----------
    eps : tuple of float
        The plant couplings, one per trajectory.
    batch : SimulationResult
        The batched result.
    rows : tuple of dict
        The summary, one row per ε (the keys of `COLUMNS`).
    x0 : tuple of float
        The initial state.
    t_final : float
        The horizon.
    dt_out : float
        The output spacing.
    settle_tol : float
        The norm the settling time is measured against.
    """

    eps: tuple[float, ...]
    batch: SimulationResult
    rows: tuple[dict, ...]
    x0: tuple[float, ...]
    t_final: float
    dt_out: float
    settle_tol: float

    @property
    def results(self) -> dict[float, SimulationResult]:
        """Each ε's run as a single-trajectory result, by ε."""
        return {e: self.batch.trajectory(i) for i, e in enumerate(self.eps)}

    def result(self, eps: float) -> SimulationResult:
        """The single-trajectory result for one ε.

        Parameters
        ----------
        eps : float
            One of the run's ε values (matched to 1e-12).

        Returns
        -------
        SimulationResult
            That ε's run.

        Raises
        ------
        PvtolInputError
            If no run has that ε.
        """
        for i, e in enumerate(self.eps):
            if math.isclose(e, float(eps), rel_tol=0, abs_tol=1e-12):
                return self.batch.trajectory(i)
        raise PvtolInputError(f"no run with eps = {eps}; runs: {', '.join(f'{e:g}' for e in self.eps)}")

    def row(self, eps: float) -> dict:
        """The summary row for one ε.

        Parameters
        ----------
        eps : float
            One of the run's ε values (matched to 1e-12).

        Returns
        -------
        dict
            That ε's row of the summary.

        Raises
        ------
        PvtolInputError
            If no run has that ε.
        """
        for r in self.rows:
            if math.isclose(r["eps"], float(eps), rel_tol=0, abs_tol=1e-12):
                return r
        raise PvtolInputError(f"no run with eps = {eps}; runs: {', '.join(f'{e:g}' for e in self.eps)}")

    def report(self):
        """The runs' report (``pvtol.analysis.report.Report``; ``.to_markdown()`` renders report.md).

        Returns
        -------
        Report
        """
        from .report import METRICS, STATUSES, UNITS, Report

        d = self.to_dict()
        settings = [
            f"x0 = {tuple(d['x0'])} (x, y, theta, x_dot, y_dot, theta_dot)",
            f"plant eps = {d['eps']}",
            f"controller: {d['controller']}",
            f"method {d['method']}, rtol {d['rtol']}, atol {d['atol']}",
            f"horizon t_final = {d['t_final']:g}, output grid every {d['dt_out']:g}",
            f"settle_tol {d['settle_tol']}",
        ]
        return Report(
            f"The paper's section 5 (pvtol {__version__})",
            settings,
            self.to_markdown(),
            {**REPORT_DEFINITIONS, **{f"status {k}": v for k, v in STATUSES.items()}, **METRICS},
            dict(UNITS),
            source="pvtol.analysis.reproduce.reproduce",
        )

    def summary_text(self) -> str:
        """What the command line prints: the setup in one line, then the table.

        Returns
        -------
        str
        """
        return (
            f"Section 5 of the paper: x0 = {tuple(round(v, 6) for v in self.x0)}, "
            f"t in [0, {self.t_final:g}] s, output every {self.dt_out:g} s\n{self.to_markdown()}"
        )

    def to_markdown(self) -> str:
        """The summary as a Markdown table (one row per ε).

        Returns
        -------
        str
        """
        head = "| " + " | ".join(h for _, h, _ in COLUMNS) + " |"
        rule = "|" + "|".join("---" if k in ("status", "worst_state") else "---:" for k, _, _ in COLUMNS) + "|"
        lines = [head, rule]
        for r in self.rows:
            cells = []
            for key, _, fmt in COLUMNS:
                v = r[key]
                if v is None:
                    cells.append("—")
                elif isinstance(v, float) and not math.isfinite(v):
                    cells.append("—" if key != "settling_time" else "not settled")
                else:
                    cells.append(fmt.format(v))
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """The setup and the summary as plain values (NaN kept; see pvtol.analysis.store.write_json)."""

        def clean(v):
            if isinstance(v, dict):
                return {k: clean(x) for k, x in v.items()}
            if isinstance(v, (float, np.floating)):
                return _num(v)
            return v

        meta = self.batch.meta
        return {
            "pvtol_version": __version__,
            "paper": "Fantoni, Lozano & Castillo, A simple stabilization algorithm for the PVTOL aircraft, "
            "IFAC 2002, section 5",
            "x0": list(self.x0),
            "eps": list(self.eps),
            "t_final": self.t_final,
            "dt_out": self.dt_out,
            "settle_tol": self.settle_tol,
            "controller": meta.get("controller"),
            "method": meta.get("method"),
            "rtol": meta.get("rtol"),
            "atol": meta.get("atol"),
            "columns": [k for k, _, _ in COLUMNS] + ["deviation"],
            "rows": [clean(r) for r in self.rows],
        }


def _summary_rows(res: SimulationResult, eps: tuple[float, ...], ref: int) -> tuple[dict, ...]:
    S = res.states_all[..., : len(STATE_NAMES)]  # (N, M, 6)
    with np.errstate(invalid="ignore"):
        dev = _nanmax(np.abs(S - S[ref]), axis=1)  # (N, 6): max over time, per state
        scale = _nanmax(np.abs(S[ref]), axis=0)  # (6,): peak |state| of the reference
        rel = np.where(scale > 0, dev / np.where(scale > 0, scale, 1.0), np.where(dev > 0, np.inf, 0.0))
    one = np.atleast_1d
    peak_u1, min_u1, peak_u2, th = (one(v) for v in (res.peak_u1, res.min_u1, res.peak_u2, res.max_abs_theta))
    names = [res.status_names] if res.single else res.status_names
    settle = one(res.settling_time)
    final = one(res.final_norm)
    rows = []
    for i, e in enumerate(eps):
        k = int(np.nanargmax(dev[i])) if np.any(np.isfinite(dev[i])) else 0
        worst = STATE_NAMES[k] if dev[i, k] > 0 else None  # None for the reference itself
        rows.append(
            {
                "eps": float(e),
                "status": names[i],
                "settling_time": float(settle[i]),
                "peak_abs_u1": float(peak_u1[i]),
                "min_u1": float(min_u1[i]),
                "peak_abs_u2": float(peak_u2[i]),
                "max_abs_theta": float(th[i]),
                "final_norm": float(final[i]),
                "max_deviation": float(dev[i, k]),
                "worst_state": worst,
                "max_relative_deviation": float(np.nanmax(rel[i])) if np.any(np.isfinite(rel[i])) else float("nan"),
                "deviation": {n: float(dev[i, j]) for j, n in enumerate(STATE_NAMES)},
            }
        )
    return tuple(rows)


#: what reproduce sets itself: the plant's eps (eps_values) and the output times (dt_out)
FIXED = {"eps": "eps_values", "t_eval": "the grid of dt_out"}


def reproduce(
    eps_values=PAPER_EPS,
    t_final: float = DEFAULT_T_FINAL,
    dt_out: float = DEFAULT_DT_OUT,
    *,
    x0=PAPER_X0,
    controller="paper",
    plant=None,
    integration=None,
    sampling=None,
    limits=None,
    outcomes=None,
    **options,
) -> Reproduction:
    """Run the paper's section-5 experiment and summarize it.

    Summary per ε: status, settling time (‖state‖ < settle_tol for good), peak |u1|, min u1
    (the law allows negative thrust), peak |u2|, max |θ|, final ‖state‖, and the largest
    deviation from the ε = 0 run: max over the output grid and the six states of
    |state_ε(t) − state_0(t)|, with the state where it occurs, the per-state values, and the
    largest per-state deviation relative to that state's peak |value| in the ε = 0 run.

    Parameters
    ----------
    eps_values : sequence of float
        The plant's ε for each run (the law is always the ε = 0 design). ε = 0 is the reference
        of the deviation columns; if it is missing it is added in front.
    t_final : float
        Horizon in seconds (default 20 s, the span of the paper's figures).
    dt_out : float
        Spacing of the common output grid on which the runs are compared.
    x0 : array_like
        Initial state (default the paper's (2, 4, π/3, 3, 1, 1)).
    controller : str or Controller
        As in `pvtol.simulate`.
    plant, integration, sampling, limits, outcomes
        The simulation's option groups (``pvtol.Integration`` and the others), as in
        `pvtol.simulate`; the runs set the plant's eps (eps_values) and the output times (dt_out).
    **options
        The groups' fields as flat keywords (``method="dopri5"``, ``rtol=1e-10``, ``settle_tol=0.05``).

    Returns
    -------
    Reproduction
        The batch, the table's rows, the settings.

    Raises
    ------
    PvtolInputError
        For an invalid ε, horizon, grid, x0 or simulator option, or eps/t_eval given as options.
    """
    _, given = analysis_options(
        "reproduce",
        {"plant": plant, "integration": integration, "sampling": sampling, "limits": limits, "outcomes": outcomes},
        options,
        defaults={},
        keys=("method", "rtol", "atol", "settle_tol"),
        fixed=FIXED,
    )
    eps_arr = finite_array("eps_values", eps_values, ndim=(0, 1)).reshape(-1)
    if eps_arr.size == 0:
        raise PvtolInputError("eps_values is empty; give at least one ε, e.g. (0.0, 0.1, 0.2, 0.3)")
    if np.unique(eps_arr).size != eps_arr.size:
        raise PvtolInputError(f"eps_values has repeated values: {eps_arr.tolist()}; give each ε once")
    if not np.any(eps_arr == 0.0):
        eps_arr = np.concatenate([[0.0], eps_arr])
    ref = int(np.flatnonzero(eps_arr == 0.0)[0])
    grid = output_grid(t_final, dt_out)
    x0_arr = finite_array("x0", x0, ndim=(1,))
    ctrl = _make_controller(controller)
    res = simulate(x0_arr, float(grid[-1]), eps=eps_arr, controller=ctrl, t_eval=grid, **given)
    settle_tol = given["settle_tol"]
    eps = tuple(float(e) for e in eps_arr)
    return Reproduction(
        eps=eps,
        batch=res,
        rows=_summary_rows(res, eps, ref),
        x0=tuple(x0_arr.tolist()),
        t_final=float(grid[-1]),
        dt_out=float(dt_out),
        settle_tol=float(settle_tol),
    )


__all__ = ["reproduce", "Reproduction", "PAPER_X0", "PAPER_EPS", "COLUMNS", "DEFAULT_T_FINAL", "DEFAULT_DT_OUT"]
