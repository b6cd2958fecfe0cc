"""Every controller on one suite, on equal terms: the benchmark.

The suite varies one thing at a time from the nominal case (ε = 0, continuous feedback, no
limits, no noise):

    eps=0.1, eps=0.3, eps=0.5      the plant's ε
    hold=10ms, hold=50ms           sample-and-hold (zero-order hold, first sample at t = 0)
    thrust[0,4]                    u1 ∈ [0, 4]
    noise                          Gaussian measurement noise σ = 0.01 on every state, hold 10 ms

Every controller is built with the true ε of the case as its nominal model (the same knowledge
for all; the paper's law is designed on ε = 0 and ignores it). Each (controller, case) runs

- the paper's initial state (2, 4, π/3, 3, 1, 1),
- a fixed Sobol sample of initial states (scrambled, seed 0) in the box
  x, y ∈ [−5, 5], θ ∈ [−π/3, π/3], ẋ, ẏ ∈ [−3, 3], θ̇ ∈ [−1, 1],
- a standard region-of-attraction slice: θ × θ̇ over (−π/2, π/2) × [−5, 5], the other states at
  the paper's initial state, on a square grid of cell centres,

over a 120 s horizon (long enough for the slow saturated laws: speed shows in the settling
times) with an early stop at ‖state‖ < 1e-3 (under noise: < 0.05, about 3σ√6).
Per (controller, case): the converged fraction of the sample, the median and 95th percentile
settling time (‖state‖ < 1e-2 for good) of the converged ones, the worst peak |u1|, the lowest
u1 (does it need negative thrust?), the worst peak |u2|, the median control effort
∫ ‖u − u_hover‖² dt, the paper's example's outcome, and the converged fraction of the slice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import controllers as _controllers
from .._validate import PvtolInputError, _show, check_memory, choice, label, whole_number
from ..model import N_STATES, Params
from ..simulation.options import analysis_options
from ._sobol import MAX_POINTS
from .reproduce import PAPER_X0
from .runner import METRIC_KEYS, OUTCOMES, classify, run_chunks, simulate_metrics
from .sampling import BENCHMARK_BOX, Box, sobol_states

#: the box of the Sobol sample (the benchmark's, as the sweep's)
BOX = Box.from_pairs(BENCHMARK_BOX)
BOX_LO, BOX_HI = BOX.bounds()
T_FINAL = 120.0
CONVERGE_TOL = 1e-3
NOISE_SIGMA = 0.01
NOISE_CONVERGE_TOL = 0.05

#: the suite: name → what differs from the nominal case
CASES: dict[str, dict] = {
    "nominal": {},
    "eps=0.1": {"eps": 0.1},
    "eps=0.3": {"eps": 0.3},
    "eps=0.5": {"eps": 0.5},
    "hold=10ms": {"hold": 0.01},
    "hold=50ms": {"hold": 0.05},
    "thrust[0,4]": {"u_min": (0.0, -np.inf), "u_max": (4.0, np.inf)},
    "noise": {"hold": 0.01, "noise": NOISE_SIGMA},
}

#: the columns of the comparison, in order
METRICS = (
    "converged_fraction",
    "settling_median",
    "settling_p95",
    "peak_u1",
    "min_u1",
    "peak_u2",
    "effort_median",
    "example_outcome",
    "example_settling",
    "roa_converged_fraction",
)


def sample_states(n: int, seed: int = 0) -> np.ndarray:
    """The suite's fixed Sobol sample: ``pvtol.analysis.sampling.sobol_states`` in the box, n
    rounded up to a power of two.

    Parameters
    ----------
    n : int
        The number of states asked for (the sample has the next power of two, at least 1).
    seed : int
        The seed of the scrambling.

    Returns
    -------
    ndarray, shape (2**ceil(log2 n), 6)

    Raises
    ------
    PvtolInputError
        Past the 2**30 points of the sequence.
    """
    m = max(0, int(np.ceil(np.log2(max(n, 1)))))
    return sobol_states(2**m, BOX, seed)


def roa_slice(resolution: int) -> np.ndarray:
    """The standard slice: θ × θ̇ cell centres over (−π/2, π/2) × [−5, 5], the rest at the paper's x0.

    Parameters
    ----------
    resolution : int
        Cells per axis.

    Returns
    -------
    numpy.ndarray
        The cells' initial states, (resolution², 6), θ-major.
    """
    th = -np.pi / 2 + (np.arange(resolution) + 0.5) * np.pi / resolution
    thd = -5 + (np.arange(resolution) + 0.5) * 10 / resolution
    grid = np.tile(np.array(PAPER_X0), (resolution * resolution, 1))
    grid[:, 2] = np.repeat(th, resolution)
    grid[:, 5] = np.tile(thd, resolution)
    return grid


def _case_kwargs(case: dict) -> dict:
    kw = {k: v for k, v in case.items() if k in ("hold", "u_min", "u_max", "noise")}
    kw["converge_tol"] = NOISE_CONVERGE_TOL if case.get("noise") else CONVERGE_TOL
    return kw


def run_pair(payload: dict) -> dict[str, np.ndarray]:
    """One (controller, case): a job for run_chunks; one row of metrics.

    Parameters
    ----------
    payload : dict
        "controller" (a registered name), "case" (a key of `CASES`), "sample" and "roa" (initial
        states), and optionally "options" (simulation options for every run).

    Returns
    -------
    dict of str to numpy.ndarray
        Each of `METRICS` as a one-element float array.
    """
    case = CASES[payload["case"]]
    eps = float(case.get("eps", 0.0))
    ctrl = _controllers.make(payload["controller"], model=Params(eps=eps))
    states = np.vstack([np.array(PAPER_X0)[None], payload["sample"], payload["roa"]])
    m = simulate_metrics(
        {
            "x0": states,
            "t_final": T_FINAL,
            "eps": eps,
            "controller": ctrl,
            **_case_kwargs(case),
            **payload.get("options", {}),
        }
    )
    outcome = classify(m["status"])
    n_sample = len(payload["sample"])
    ex, smp, roa = slice(0, 1), slice(1, 1 + n_sample), slice(1 + n_sample, None)
    conv = outcome[smp] == 0
    settle = m["settling_time"][smp][conv]
    row = {
        "converged_fraction": np.mean(conv),
        "settling_median": np.median(settle) if settle.size else np.nan,
        "settling_p95": np.percentile(settle, 95) if settle.size else np.nan,
        "peak_u1": np.nanmax(m["peak_u1"][smp]),
        "min_u1": np.nanmin(m["min_u1"][smp]),
        "peak_u2": np.nanmax(m["peak_u2"][smp]),
        "effort_median": np.median(m["effort"][smp]),
        "example_outcome": outcome[ex][0],
        "example_settling": m["settling_time"][ex][0],
        "roa_converged_fraction": np.mean(outcome[roa] == 0) if outcome[roa].size else np.nan,
    }
    return {k: np.array([v], dtype=float) for k, v in row.items()}


@dataclass(frozen=True, eq=False)
class Comparison:
    """The suite's results: every metric as a controllers × cases table.

    Parameters
    ----------
    controllers : tuple of str
        The controllers, the tables' rows.
    cases : tuple of str
        The cases, the tables' columns.
    table : dict of str to numpy.ndarray
        Metric → (n_controllers, n_cases) array.
    n_sample : int
        The size of the Sobol sample each run used.
    roa_resolution : int
        Cells per axis of the ROA slice.
    """

    controllers: tuple[str, ...]
    cases: tuple[str, ...]
    table: dict[str, np.ndarray]  # metric → (n_controllers, n_cases)
    n_sample: int
    roa_resolution: int

    def rows(self) -> list[dict]:
        """One dict per (controller, case), in controller-major order."""
        out = []
        for i, c in enumerate(self.controllers):
            for j, k in enumerate(self.cases):
                row = {"controller": c, "case": k}
                for m in METRICS:
                    v = float(self.table[m][i, j])
                    row[m] = OUTCOMES[int(v)] if m == "example_outcome" else v
                out.append(row)
        return out

    def to_dict(self) -> dict:
        """What summary.json holds: the controllers, cases, sizes, the suite's settings and the rows.

        Returns
        -------
        dict
        """
        return {
            "controllers": self.controllers,
            "cases": self.cases,
            "n_sample": self.n_sample,
            "roa_resolution": self.roa_resolution,
            "settings": {
                "t_final": T_FINAL,
                "converge_tol": CONVERGE_TOL,
                "noise_converge_tol": NOISE_CONVERGE_TOL,
                "noise_sigma": NOISE_SIGMA,
                "method": "dop853",
                "cases": CASES,
                "box": {"low": BOX_LO.tolist(), "high": BOX_HI.tolist()},
            },
            "rows": self.rows(),
        }

    def tables_markdown(self) -> str:
        """Every metric's table, each under a "### metric" heading.

        Returns
        -------
        str
        """
        return "\n\n".join(f"### {m}\n\n{self.to_markdown(m)}" for m in METRICS)

    def report(self, figures=("compare.png", "example.png")):
        """The comparison's report (``pvtol.analysis.report.Report``; ``.to_markdown()`` renders report.md).

        Parameters
        ----------
        figures : sequence of str
            File names of figures the results show (compare.png: "comparison", example.png: "example").

        Returns
        -------
        Report
        """
        from .report import METRICS as METRIC_WORDS
        from .report import OUTCOMES as OUTCOME_WORDS
        from .report import UNITS, Report

        settings = [
            f"controllers: {', '.join(self.controllers)}",
            f"cases: {', '.join(self.cases)}",
            f"horizon t_final = {T_FINAL:g}; early stop at ||state|| < {CONVERGE_TOL:g} (under noise "
            f"< {NOISE_CONVERGE_TOL:g}); the simulator's defaults otherwise (dop853, rtol 1e-8, atol 1e-10, "
            "settle_tol 1e-2, diverge_bound 1e6)",
            f"sample: {self.n_sample} scrambled-Sobol states (seed 0) in x, y in [-5, 5], theta in "
            "[-pi/3, pi/3], x_dot, y_dot in [-3, 3], theta_dot in [-1, 1]",
            f"ROA slice: {self.roa_resolution} x {self.roa_resolution} cell centres of theta x theta_dot over "
            "(-pi/2, pi/2) x [-5, 5], the other states at the paper's x0",
        ]
        alt = {"compare.png": "comparison", "example.png": "example"}
        results = self.tables_markdown() + "".join(f"\n\n![{alt.get(f, f.rsplit('.', 1)[0])}]({f})" for f in figures)
        return Report(
            "Every controller on one suite",
            settings,
            results,
            {**REPORT_DEFINITIONS, **OUTCOME_WORDS, **METRIC_WORDS},
            dict(UNITS),
            source="pvtol.analysis.compare.compare",
        )

    def summary_text(self) -> str:
        """What the command line prints: the converged fractions, controllers × cases.

        Returns
        -------
        str
        """
        return self.to_markdown("converged_fraction")

    def to_markdown(self, metric: str = "converged_fraction") -> str:
        """One metric as a controllers × cases table.

        Parameters
        ----------
        metric : str
            A name of METRICS.

        Returns
        -------
        str
        """
        fmt = (lambda v: OUTCOMES[int(v)]) if metric == "example_outcome" else (lambda v: f"{v:.3g}")
        lines = ["| controller | " + " | ".join(self.cases) + " |", "|---|" + "--:|" * len(self.cases)]
        for i, c in enumerate(self.controllers):
            lines.append(
                f"| {c} | " + " | ".join(fmt(v) if np.isfinite(v) else "—" for v in self.table[metric][i]) + " |"
            )
        return "\n".join(lines)


#: the words of a comparison report: the columns of compare.csv
REPORT_DEFINITIONS = {
    "controller, case": "the pair of the row; the case changes one thing from the nominal (eps = 0, continuous "
    "feedback, no limits, no noise): eps=E the plant's eps (every law told it; paper ignores it), "
    "hold=H sample-and-hold, thrust[0,4] u1 in [0, 4], noise sigma 0.01 on every state with hold "
    "10 ms",
    "converged_fraction": "the share of the Sobol sample that converged",
    "settling_median, settling_p95": "median / 95th percentile settling time of the converged sample states",
    "peak_u1": "the largest peak |u1| over the sample",
    "min_u1": "the lowest u1 over the sample",
    "peak_u2": "the largest peak |u2| over the sample",
    "effort_median": "the median control effort over the sample",
    "example_outcome, example_settling": "the paper's example (2, 4, pi/3, 3, 1, 1): outcome and settling time",
    "roa_converged_fraction": "the share of the theta x theta_dot slice (-pi/2, pi/2) x [-5, 5] that converged",
}


def _names(what: str, value, valid: list[str]) -> tuple[str, ...]:
    """A non-empty list of distinct names from valid (None: all of them)."""
    if value is None:
        return tuple(valid)
    arg = label(f"{what}s")
    if isinstance(value, str) or not isinstance(value, (list, tuple)):
        raise PvtolInputError(f"{arg} must be a list of names, got {_show(value)}; e.g. [{valid[0]!r}]")
    names = tuple(choice(what, v, valid) for v in value)
    if not names:
        raise PvtolInputError(f"{arg}: give at least one {what}; valid: {', '.join(valid)}")
    twice = sorted({v for v in names if names.count(v) > 1})
    if twice:
        raise PvtolInputError(f"{arg}: {', '.join(twice)} given twice; give each {what} once")
    return names


#: what the cases set themselves (CASES), refused as options of compare, and the output time
FIXED = {
    "eps": "the case",
    "hold": "the case",
    "u_min": "the case",
    "u_max": "the case",
    "noise": "the case",
    "converge_tol": "the case",
    "t_eval": "[T_FINAL]",
}


def compare(
    controllers=None,
    *,
    n_sample: int = 64,
    roa_resolution: int = 16,
    cases=None,
    folder=None,
    resume: bool = False,
    scheduler: str | None = None,
    progress: bool = True,
    plant=None,
    integration=None,
    sampling=None,
    limits=None,
    outcomes=None,
    **options,
) -> Comparison:
    """Run the suite for each controller (default: all registered) and each case (default: all).

    Parameters
    ----------
    controllers : sequence of str, optional
        Registered controller names (default: all).
    n_sample : int
        The size of the Sobol sample (rounded up to a power of two).
    roa_resolution : int
        Cells per axis of the ROA slice.
    cases : sequence of str, optional
        Keys of `CASES` (default: all).
    folder : path-like, optional
        The results folder the chunks are saved in (see `run_chunks`).
    resume : bool
        Resume the run saved in ``folder``.
    scheduler : str, optional
        A Dask scheduler's address to run the jobs on.
    progress : bool
        Show a progress bar.
    plant, integration, sampling, limits, outcomes : optional
        The simulation's option groups, as in ``pvtol.simulate``: every run of every case uses them,
        except the fields the cases set (eps, hold, u_min, u_max, noise, converge_tol), which are
        refused.
    **options
        The groups' fields as flat keywords (``rtol=1e-10``), with the same exceptions.

    Returns
    -------
    Comparison
        The suite's tables.

    Raises
    ------
    PvtolInputError
        For an invalid argument or option.
    """
    _, extra = analysis_options(
        "compare",
        {"plant": plant, "integration": integration, "sampling": sampling, "limits": limits, "outcomes": outcomes},
        options,
        defaults={},
        fixed=FIXED,
    )
    names = _names("controller", controllers, _controllers.available())
    case_names = _names("case", cases, list(CASES))
    # sample_states rounds n_sample up to a power of 2
    n_sample = whole_number("n_sample", n_sample, least=1, most=MAX_POINTS)
    roa_resolution = whole_number("roa_resolution", roa_resolution, least=1)
    rows = 2 ** math.ceil(math.log2(n_sample)) + roa_resolution**2 + 1  # states of each job
    ns, rr = label("n_sample"), label("roa_resolution")
    check_memory(
        f"{ns} = {n_sample} and {rr} = {roa_resolution} ({rows} initial states per run)",
        8.0 * 4 * rows * (N_STATES + len(METRIC_KEYS) + 6),
        f"use a smaller {ns} or {rr}",
    )
    sample = sample_states(n_sample)
    roa = roa_slice(roa_resolution)
    jobs = [
        {"controller": c, "case": k, "sample": sample, "roa": roa, **({"options": extra} if extra else {})}
        for c in names
        for k in case_names
    ]
    settings = {
        "controllers": names,
        "cases": case_names,
        "n_sample": len(sample),
        "roa": roa_resolution,
        "t_final": T_FINAL,
        **({"options": extra} if extra else {}),
    }
    out = run_chunks(
        run_pair,
        jobs,
        folder=folder,
        settings=settings,
        resume=resume,
        scheduler=scheduler,
        progress=progress,
        desc="compare",
        rows=lambda job: 1,
    )
    table = {m: out[m].reshape(len(names), len(case_names)) for m in METRICS}
    return Comparison(names, case_names, table, len(sample), roa_resolution)
