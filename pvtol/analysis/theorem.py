"""Theorem 1 of the paper at scale: every state with |θ(0)| < π/2 converges (ε = 0).

Fantoni, Lozano & Castillo (2002), Theorem 1: with ε = 0, the law (8), (17) drives the PVTOL to
the origin from every initial state with |θ(0)| < π/2. `run_theorem` tests this on N
initial states drawn by a scrambled, seeded Sobol sequence in a box (`DEFAULT_BOX`):

- each trajectory is simulated with ε = 0 and classified (`pvtol.analysis.runner.classify`):
  *converged* (‖state‖ < converge_tol: simulate's early stop), *diverged* (‖state‖ above
  diverge_bound or not finite), *left_domain* (|θ| reached π/2, where the law is undefined),
  *undecided* (neither by the horizon or the step limit);
- every trajectory that is not converged is run again at a much tighter tolerance, a longer
  horizon and a higher divergence bound (`RECHECK`); a diverged / left-domain outcome that
  survives the re-check is a counterexample to Theorem 1;
- peaks of |u1|, |u2| and the settling time, their percentiles, and how the peaks grow as θ0
  approaches the edge π/2 (`pvtol.analysis.statistics.peak_growth`: a table over log-spaced bins of δ = π/2 − |θ0|
  and fitted log-log slopes);
- an independent check (`pvtol.analysis.ltv.ltv_check`, section 4 of the paper): with ε = 0,
  y and ν1 are in closed form, and x obeys the linear time-varying equation
  ẍ = r1 (1 + r2/g) − ν1 (g + r2), r1 = −a_x ẋ − b_x (x − x*), r2(t) = −a_y ẏ − b_y (y − y*);
  that 2-state system is integrated by scipy (DOP853, rtol = atol = 1e-12) and compared with the
  full simulation in x, ẋ, y and θ (tan θ = ν1 − r1/g) at a few times.

The box and its Sobol sample come from `pvtol.analysis.sampling`, the statistics from
`pvtol.analysis.statistics`; their names are importable from this module too.

**The default box** (`DEFAULT_BOX`): x, y ∈ [−10, 10], ẋ, ẏ, θ̇ ∈ [−5, 5], and
|θ| ≤ π/2 − 1e-3. The margin: the law is singular at |θ| = π/2 (u1 = (g + r2)/cos θ), and the
transients grow like δ^−2 (u1, x) and δ^−4 (u2) (see `peak_growth`): in the default run,
for δ in [1e-3, 3.2e-3) the median peak |u1| is ~3e5 and the worst 2e11, |x| reaches 6e10 and
|u2| 4e20, so a smaller margin only measures the blow-up further, at rising cost and falling
accuracy of double precision (cos θ near π/2 carries the rounding of θ), while 1e-3 leaves three
decades of δ for the growth table. Any box may be given (``box=``, CLI ``--box``), with
|θ| < π/2 strictly.

**The default run** (`DEFAULTS`): 1,000,000 states, 60 s horizon, converge_tol 1e-3 (the
origin is locally exponentially stable, so a trajectory inside that ball stays converged),
dop853 at the package's rtol 1e-8, atol 1e-10 (the independent check measures the accuracy
this buys: at 1e-7 the worst state of the check disagreed by 1e-4 relative in θ, at 1e-8 by
6e-6, at 1e-10 by 1e-7), diverge_bound 1e12 (legitimate transients from near the edge reach
~1e11 in x and ẋ, far above simulate's default 1e6; a larger box edge may need a larger
bound), chunks of 20,000 trajectories (50 chunks, so an interrupted run loses little).

**Runs larger than memory** (`pvtol.analysis._stream`): the Sobol sample is drawn chunk by
chunk when each job is made (`SobolJobs`; the same numbers as `sobol_states`, so
the results do not depend on the chunk size), and each chunk's results go, as they arrive, into
per-state columns: memory maps in a scratch folder of the results folder when there is one
(removed when the run ends; `TheoremResult`'s arrays are then those maps), arrays
otherwise. Above 2^20 states the summary is reduced from the columns in blocks of 2^17 rows:
exact percentiles (a radix selection, the very numbers np.percentile gives), the peak-growth
bins likewise and the all-points slopes from running sums. So with a results folder the memory
of a run does not grow with n (`python benchmarks/memory.py`).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .._validate import PvtolInputError, check_memory, finite_float, label, whole_number
from ..integrators import kernel as K
from ..model import N_INPUTS, N_STATES, STATE_NAMES
from ..simulation import Simulator, simulate
from ..simulation.options import analysis_options
from . import _stream
from . import sampling as _sampling
from ._sobol import MAX_POINTS

# the independent check and the summary statistics live in their own modules; their names are
# importable from here as well
from .ltv import CHECK_TIMES, CHECK_TOL, check_subsample, check_subsample_streamed, ltv_check, ltv_reference  # noqa: F401
from .runner import OUTCOMES, classify, run_chunks, x0_rows
from .sampling import HALF_PI, THEOREM_BOX, THETA_MARGIN, box_text  # noqa: F401
from .statistics import (  # noqa: F401
    FIT_DELTA_MAX,
    FIT_MIN_COUNT,
    PERCENTILE_KEYS,
    PERCENTILES,
    WORST_KEYS,
    delta_bins,
    peak_growth,
    peak_growth_streamed,
    percentiles,
    summary_statistics,
)
from .store import owned_folder

#: the default box of initial states, per state name: (low, high)
DEFAULT_BOX = THEOREM_BOX
#: settings of the default run
DEFAULTS = dict(
    n=1_000_000,
    seed=0,
    t_final=60.0,
    rtol=1e-8,
    atol=1e-10,
    converge_tol=1e-3,
    diverge_bound=1e12,
    settle_tol=1e-2,
    max_steps=200_000,
    chunk_size=20_000,
    n_check=1000,
    n_check_edge=100,
)
#: the re-check of every trajectory that did not converge: tighter tolerance, a longer horizon
#: and a higher diverge_bound (a large transient is not a divergence); at most max_count of them
RECHECK = dict(rtol=1e-12, atol=1e-14, horizon_factor=4.0, bound_factor=1e3, max_steps=2_000_000, max_count=10_000)

CSV_COLUMNS = STATE_NAMES + ("outcome",)


# ------------------------------------------------------------------ the box and the sample


def parse_box(text: str, *, option: str = "--box") -> dict[str, tuple[float, float]]:
    """``"x=-10:10,theta=-1.5:1.5"`` -> the default box with those ranges replaced.

    Parameters
    ----------
    text : str
        Comma-separated NAME=LOW:HIGH (numbers or multiples of pi).
    option : str
        The option's name in error messages.

    Returns
    -------
    dict
        State name -> (low, high), every state, in state order.

    Raises
    ------
    PvtolInputError
        If the text is malformed or the box is not valid for Theorem 1 (see `check_box`).
    """
    return _sampling.parse_box(text, option=option).as_dict()


def check_box(box, *, option: str = "box") -> dict[str, tuple[float, float]]:
    """A validated box: every state named once, finite low < high, |θ| < π/2 strictly.

    Parameters
    ----------
    box : dict, Box or array_like (6, 2)
        State name -> (low, high) (the states not named from DEFAULT_BOX), a
        ``pvtol.analysis.sampling.Box``, or six pairs.
    option : str
        The argument's name in error messages.

    Returns
    -------
    dict
        State name -> (low, high), every state, in state order.

    Raises
    ------
    PvtolInputError
        For an unknown state, a range that is not finite or empty, or θ reaching ±π/2.
    """
    return _sampling.check_box(box, option=option).as_dict()


def sobol_states(n: int, box=None, seed: int = 0) -> np.ndarray:
    """n initial states (n, 6) of a theorem run: the first n points of a scrambled Sobol sequence
    (the numbers of scipy.stats.qmc.Sobol with this seed), scaled to the box
    (``pvtol.analysis.sampling.sobol_states``). Rows a…b of it are
    `sobol_block` (a, b − a): the same numbers, so a run that draws its sample chunk by chunk
    sees the same states.

    Parameters
    ----------
    n : int
        Number of states, 1 … 2**30.
    box : dict or Box, optional
        The box (default DEFAULT_BOX), valid for Theorem 1 (`check_box`).
    seed : int
        The seed of the scrambling, >= 0.

    Returns
    -------
    ndarray, shape (n, 6)

    Raises
    ------
    PvtolInputError
        If n, seed or the box is invalid.
    """
    n = _sample_count(n)
    box = _sampling.check_box(DEFAULT_BOX if box is None else box)
    return _sampling.sobol_block(0, n, box, _seed(seed))


def sobol_block(start: int, count: int, box, seed: int) -> np.ndarray:
    """Rows start … start + count − 1 of `sobol_states` (box and seed already validated).

    Parameters
    ----------
    start, count : int
        The first row and the number of rows.
    box : dict or Box
        The box.
    seed : int
        The seed of the scrambling.

    Returns
    -------
    ndarray, shape (count, 6)

    Raises
    ------
    PvtolInputError
        Past the 2**30 points of the sequence.
    """
    return _sampling.sobol_block(start, count, box, seed)


class SobolJobs(Sequence):
    """The jobs of a theorem run, made when asked for.

    Job i simulates rows i·chunk_size … of the Sobol sample, drawn then, so the sample is never held
    whole. The last job made is kept (run_chunks asks for a job more than once).

    Parameters
    ----------
    n : int
        The size of the sample.
    chunk_size : int
        Rows per job.
    box : array_like (6, 2), dict or Box
        The box of the sample.
    seed : int
        The seed of the scrambling.
    sim : dict
        The simulation keyword arguments every job carries.
    """

    def __init__(self, n: int, chunk_size: int, box, seed: int, sim: dict):
        self.n, self.chunk_size, self.box, self.seed, self.sim = n, chunk_size, box, seed, sim
        self._box = _sampling.as_box(box)
        self._last = (None, None)

    def __len__(self) -> int:
        return -(-self.n // self.chunk_size)

    def offset(self, i: int) -> int:
        """The first row of job i in the sample.

        Parameters
        ----------
        i : int
            The job's index.

        Returns
        -------
        int
            ``i * chunk_size``.
        """
        return i * self.chunk_size

    def x0(self, i: int) -> np.ndarray:
        """The initial states of job i, drawn from the Sobol sequence (the last job's kept).

        Parameters
        ----------
        i : int
            The job's index, 0 <= i < len(self).

        Returns
        -------
        numpy.ndarray
            The states, (at most chunk_size, 6).

        Raises
        ------
        IndexError
            If i is out of range.
        """
        if not 0 <= i < len(self):
            raise IndexError(i)
        if self._last[0] == i:
            return self._last[1]
        start = self.offset(i)
        X = sobol_block(start, min(self.chunk_size, self.n - start), self._box, self.seed)
        self._last = (i, X)
        return X

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        return {"x0": self.x0(i), **self.sim}


def _count(name, n) -> int:
    return whole_number(name, n, least=1)


def _sample_count(n) -> int:
    """The number of Sobol states asked for: 1 … 2**30 (what the sequence has)."""
    return whole_number("n", n, least=1, most=MAX_POINTS)


def _seed(seed) -> int:
    return whole_number("seed", seed)


def check_sample_size(n: int, floats_per_state: int) -> None:
    """Refuse, before sampling, n states whose arrays (floats_per_state each) would not fit in memory.

    Parameters
    ----------
    n : int
        The number of states.
    floats_per_state : int
        The float64 values held per state.

    Raises
    ------
    PvtolInputError
        If the arrays would not fit in the memory available.
    """
    check_memory(f"{label('n')} = {n} initial states", 8.0 * n * floats_per_state, f"use a smaller {label('n')}")


def _scaled(name: str, value: float, factor: float, why: str) -> float:
    """value, checked to stay finite when multiplied by factor (why: where that happens)."""
    if not abs(value) * factor < math.inf:
        name = label(name)
        raise PvtolInputError(
            f"{name} = {value:g} is too large: {why} uses {factor:g} times it; use {name} <= {1.7e308 / factor:.3g}"
        )
    return value


# ------------------------------------------------------------------ simulation in chunks

#: what each chunk returns per trajectory
CHUNK_KEYS = (
    "status",
    "t_end",
    "settling_time",
    "peak_u1",
    "min_u1",
    "peak_u2",
    "max_abs_theta",
    "max_abs_x",
    "max_abs_x_dot",
    "final_norm",
    "n_steps",
)


def theorem_chunk(payload: dict) -> dict[str, np.ndarray]:
    """A job of run_chunks: simulate one chunk of initial states with ε = 0, keep the outcome.

    Parameters
    ----------
    payload : dict
        "x0" (the chunk's states), "t_final", and other keyword arguments of `pvtol.simulate`.

    Returns
    -------
    dict of str to numpy.ndarray
        The `CHUNK_KEYS` arrays, one row per trajectory.
    """
    kwargs = dict(payload)
    x0, t_final = kwargs.pop("x0"), kwargs.pop("t_final")
    res = simulate(x0, t_final, t_eval=[t_final], eps=0.0, **kwargs)
    one = np.atleast_1d
    absmax = res.metrics[:, K.metric_layout(N_INPUTS, N_STATES)["state_absmax"]]
    return {
        "status": one(res.status).astype(np.int64),
        "t_end": one(res.t_end),
        "settling_time": one(res.settling_time),
        "peak_u1": one(res.peak_u1),
        "min_u1": one(res.min_u1),
        "peak_u2": one(res.peak_u2),
        "max_abs_theta": one(res.max_abs_theta),
        "max_abs_x": absmax[:, 0],
        "max_abs_x_dot": absmax[:, 3],
        "final_norm": one(res.final_norm),
        "n_steps": one(res.n_steps).astype(np.int64),
    }


# ------------------------------------------------------------------ the whole run

#: the words of a theorem report
REPORT_DEFINITIONS = {
    "Theorem 1": "every initial state with |theta0| < pi/2 converges to hover under the paper's law (eps = 0)",
    "re-check": "the non-converged trajectories simulated again at rtol 1e-12 over a longer horizon",
    "counterexample": "a state that still does not converge after the re-check",
    "pNN": "the NN-th percentile over the trajectories (of the converged ones for the times)",
    "converge_time": "when the run stopped early (||state|| < converge_tol)",
    "max_abs_x, max_abs_x_dot": "the largest |x|, |x_dot| along the trajectory",
    "delta": "pi/2 - |theta0|, the distance of the initial angle from the law's singularity",
    "slopes": "log-log slopes of the peak inputs against delta (bin medians, maxima, all points)",
    "independent check": "x from the closed-form linear time-varying equation of section 4 (y and nu1 in closed form, "
    "scipy DOP853 at 1e-12) against the simulation: relative and absolute disagreement",
}


def report_markdown(s: dict, wall: float | None = None) -> str:
    """A theorem run's results in markdown, under a title line, from its summary.

    Parameters
    ----------
    s : dict
        `TheoremResult.summary`.
    wall : float, optional
        The run's wall time in seconds (None: not said).

    Returns
    -------
    str
        Raises nothing for a summary `run_theorem` made.
    """
    from .report import g4 as _g

    n = s["n"]
    timing = f" Wall time {wall:.1f} s." if wall is not None else ""
    lines = [
        f"# Theorem 1 at scale: {n:,} initial states, eps = 0",
        "",
        f"Box: {', '.join(f'{k} in [{lo:.6g}, {hi:.6g}]' for k, (lo, hi) in s['box'].items())}; "
        f"scrambled Sobol, seed {s['seed']}. Horizon {s['simulation']['t_final']:g} s, dop853 rtol "
        f"{s['simulation']['rtol']:g}, atol {s['simulation']['atol']:g}, converge_tol "
        f"{s['simulation']['converge_tol']:g}, diverge_bound {s['simulation']['diverge_bound']:g}.{timing}",
        "",
        "| outcome | count | fraction | reason |",
        "|---|--:|--:|---|",
    ]
    for k in OUTCOMES:
        lines.append(f"| {k} | {s['counts'][k]:,} | {s['fractions'][k]:.6g} | {s['reasons'][k]} |")
    rc = s["recheck"]
    lines += [
        "",
        f"Re-check of the {rc['n_candidates']} non-converged trajectories at rtol {rc['rtol']:g}, "
        f"{rc['horizon_factor']:g}x the horizon: {rc['after']}. "
        f"Candidates (diverged or left the domain in the first pass): {rc['first_pass_diverged_or_left']}; "
        f"**counterexamples to Theorem 1 after the re-check: {s['counterexamples']}**.",
        "",
        "| quantity | p50 | p90 | p99 | p99.9 | max |",
        "|---|--:|--:|--:|--:|--:|",
    ]
    for k in ("peak_u1", "peak_u2", "settling_time", "converge_time", "max_abs_theta", "max_abs_x", "max_abs_x_dot"):
        q = s["percentiles"][k]
        lines.append(f"| {k} | " + " | ".join(_g(q[c]) for c in ("p50", "p90", "p99", "p99.9", "max")) + " |")
    lines += [
        "",
        f"settling_time: when |state| fell below {s['simulation']['settle_tol']:g} for good; not settled: "
        f"{s['not_settled']}.",
        "",
        "Peak growth as theta0 -> +-pi/2 (delta = pi/2 - |theta0|):",
        "",
        "| delta | count | median peak u1 | p99 | max | median peak u2 | p99 | max |",
        "|---|--:|--:|--:|--:|--:|--:|--:|",
    ]
    pg = s["peak_growth"]
    for r in pg["bins"]:
        lines.append(
            f"| [{r['delta_lo']:.3g}, {r['delta_hi']:.3g}) | {r['count']:,} | {_g(r['median_u1'])} | "
            f"{_g(r['p99_u1'])} | {_g(r['max_u1'])} | {_g(r['median_u2'])} | {_g(r['p99_u2'])} | "
            f"{_g(r['max_u2'])} |"
        )
    sl = pg["slopes"]
    lines += [
        "",
        f"Log-log slopes over delta <= {pg['fit_delta_max']:g} ({pg['fit_bins']} bins): peak |u1| "
        f"median {sl['u1']['median']:.3f}, max {sl['u1']['max']:.3f}, all points "
        f"{sl['u1']['all_points']:.3f}; "
        f"peak |u2| median {sl['u2']['median']:.3f}, max {sl['u2']['max']:.3f}, all points "
        f"{sl['u2']['all_points']:.3f}.",
    ]
    ic = s.get("independent_check")
    if ic:
        lines += [
            "",
            f"Independent check ({ic['subsample']}, {ic['n']} states; scipy DOP853 at 1e-12 on the "
            f"closed-form LTV x equation vs the simulator at rtol {ic['rtol']:g}, times {ic['times']}): "
            f"largest relative disagreement "
            + ", ".join(f"{k} {v:.3g}" for k, v in ic["max_rel"].items())
            + "; largest absolute "
            + ", ".join(f"{k} {v:.3g}" for k, v in ic["max_abs"].items())
            + f"; states beyond {ic['tol']:g}: {ic['n_disagree']}.",
        ]
    return "\n".join(lines) + "\n"


@dataclass
class TheoremResult:
    """Everything `run_theorem` found: per-trajectory arrays and the summary.

    ``summary["wall_time_s"]``, when the caller sets it (the command line does), is reported.
    Renders its own report: `to_markdown`, `report`, `summary_text`.

    Parameters
    ----------
    x0 : numpy.ndarray
        The initial states, (n, 6).
    data : dict
        The per-trajectory arrays (`CHUNK_KEYS`).
    outcome : numpy.ndarray
        The outcome code of each trajectory.
    summary : dict
        The summary (what summary.json holds).
    counterexamples : numpy.ndarray
        (k, 6): the states confirmed after the re-check.
    counterexample_outcomes : numpy.ndarray
        (k,) their outcome codes.
    candidates : numpy.ndarray
        (m, 6): the states not converged in the first pass.
    candidate_outcomes : numpy.ndarray
        (m,) their codes in the first pass.
    recheck_outcomes : numpy.ndarray
        (m,) their codes after the re-check (-1: not re-checked, over max_count).
    check : dict
        The independent check's result (`pvtol.analysis.ltv.ltv_check`; empty when none was made).
    """

    x0: np.ndarray
    data: dict
    outcome: np.ndarray
    summary: dict
    counterexamples: np.ndarray  # (k, 6) confirmed after the re-check
    counterexample_outcomes: np.ndarray  # (k,) outcome codes
    candidates: np.ndarray  # (m, 6) not converged in the first pass
    candidate_outcomes: np.ndarray  # (m,) first pass
    recheck_outcomes: np.ndarray  # (m,) after the re-check (-1: not re-checked, over max_count)
    check: dict = field(default_factory=dict)

    def to_markdown(self) -> str:
        """The results in markdown under a title line (`report_markdown` of the summary).

        Returns
        -------
        str
        """
        return report_markdown(self.summary, self.summary.get("wall_time_s"))

    def report(self):
        """The run's report (``pvtol.analysis.report.Report``; ``.to_markdown()`` renders report.md).

        Returns
        -------
        Report
        """
        from .report import METRICS, UNITS, Report, simulation_settings
        from .report import OUTCOMES as OUTCOME_WORDS

        s = self.summary
        settings = [
            f"{s['n']:,} scrambled-Sobol initial states, seed {s['seed']}, eps = 0, the paper's law",
            "box: " + ", ".join(f"{k} in [{lo:.6g}, {hi:.6g}]" for k, (lo, hi) in s["box"].items()),
            *simulation_settings(s["simulation"]),
        ]
        return Report(
            f"Theorem 1 at scale: {s['n']:,} initial states",
            settings,
            self.to_markdown().split("\n", 1)[1],
            {**REPORT_DEFINITIONS, **OUTCOME_WORDS, **METRICS},
            dict(UNITS),
            source="pvtol.analysis.theorem.run_theorem",
        )

    def summary_text(self) -> str:
        """The run in one line: counts, counterexamples (and the wall time when the summary has it).

        Returns
        -------
        str
        """
        s, c = self.summary, self.summary["counts"]
        wall = s.get("wall_time_s")
        return (
            f"theorem: {s['n']:,} states, converged {c['converged']:,}, diverged {c['diverged']:,}, left_domain "
            f"{c['left_domain']:,}, undecided {c['undecided']:,}; counterexamples {s['counterexamples']}"
            + (f"; {wall:.1f} s" if wall is not None else "")
        )


def _recheck(X, t_final, settings) -> np.ndarray:
    if len(X) == 0:
        return np.zeros(0, dtype=np.int64)
    res = simulate(
        X,
        t_final * RECHECK["horizon_factor"],
        eps=0.0,
        t_eval=[t_final * RECHECK["horizon_factor"]],
        rtol=RECHECK["rtol"],
        atol=RECHECK["atol"],
        max_steps=RECHECK["max_steps"],
        converge_tol=settings["converge_tol"],
        diverge_bound=settings["diverge_bound"] * RECHECK["bound_factor"],
        settle_tol=settings["settle_tol"],
        **{k: v for k, v in settings.items() if k not in ("t_final", *SIM_KEYS)},
    )  # the other options
    return classify(np.atleast_1d(res.status))


#: the simulation settings a theorem run always records (its defaults in DEFAULTS)
SIM_KEYS = ("rtol", "atol", "converge_tol", "diverge_bound", "settle_tol", "max_steps")
#: what the theorem sets itself: the paper's plant (eps = 0) and one output time, the horizon
FIXED = {"eps": 0.0, "t_eval": "[t_final]"}


def run_theorem(
    n: int = DEFAULTS["n"],
    *,
    box=None,
    seed: int = DEFAULTS["seed"],
    t_final: float = DEFAULTS["t_final"],
    chunk_size: int = DEFAULTS["chunk_size"],
    n_check: int = DEFAULTS["n_check"],
    n_check_edge: int = DEFAULTS["n_check_edge"],
    folder=None,
    resume: bool = False,
    progress: bool = True,
    scheduler: str | None = None,
    plant=None,
    integration=None,
    sampling=None,
    limits=None,
    outcomes=None,
    **options,
) -> TheoremResult:
    """Test Theorem 1 on n Sobol states in ``box`` (see the module docstring for every step).

    Parameters
    ----------
    n, box, seed : int, dict, int
        The sample: n scrambled Sobol states in box (default `DEFAULT_BOX`) with this seed.
    t_final : float
        The horizon of the first pass.
    chunk_size, n_check, n_check_edge : int
        States per saved chunk; states of the independent LTV check (the first ones and those
        nearest θ = ±π/2).
    folder, resume, progress, scheduler
        As in ``runner.run_chunks``.
    plant, integration, sampling, limits, outcomes
        The simulation's option groups (``pvtol.Integration`` and the others), as in
        ``pvtol.simulate``; without them, the theorem's defaults in `DEFAULTS` (rtol, atol,
        converge_tol, diverge_bound, settle_tol, max_steps). The theorem sets eps = 0 and the
        output time itself.
    **options
        The groups' fields as flat keywords (``rtol=1e-9``).

    Returns
    -------
    TheoremResult
        The outcome of every state, the re-check, the statistics and the independent check.

    Raises
    ------
    PvtolInputError
        For an invalid argument or option, or eps/t_eval given (the theorem sets them).
    """
    n = _sample_count(n)
    box = check_box(DEFAULT_BOX if box is None else box)
    seed = _seed(seed)
    t_final = _scaled(
        "t_final", finite_float("t_final", t_final, positive=True), RECHECK["horizon_factor"], "the re-check"
    )
    _, given = analysis_options(
        "run_theorem",
        {"plant": plant, "integration": integration, "sampling": sampling, "limits": limits, "outcomes": outcomes},
        options,
        defaults={k: DEFAULTS[k] for k in SIM_KEYS},
        keys=SIM_KEYS,
        fixed=FIXED,
    )
    converge_tol = finite_float("converge_tol", given["converge_tol"], positive=True)
    chunk_size = _count("chunk_size", chunk_size)
    n_check = whole_number("n_check", n_check)
    n_check_edge = whole_number("n_check_edge", n_check_edge)
    diverge_bound = _scaled(
        "diverge_bound",
        finite_float("diverge_bound", given["diverge_bound"], positive=True),
        RECHECK["bound_factor"],
        "the re-check",
    )
    rtol, atol, max_steps = given["rtol"], given["atol"], given["max_steps"]
    sim = {
        "t_final": t_final,
        "rtol": rtol,
        "atol": atol,
        "converge_tol": converge_tol,
        "diverge_bound": diverge_bound,
        "settle_tol": given["settle_tol"],
        "max_steps": max_steps,
        **{k: v for k, v in given.items() if k not in SIM_KEYS},
    }
    if folder is None:  # the result's arrays live in memory: x0, outcome and CHUNK_KEYS per state
        check_sample_size(n, N_STATES + len(CHUNK_KEYS) + 1)
    jobs = SobolJobs(n, chunk_size, box, seed, sim)
    # the simulator validates the settings once, before any chunk runs, when it is made: nothing is
    # run and no compiled code loaded
    Simulator(**sim)
    settings = {"analysis": "theorem", "n": n, "box": box, "seed": seed, "chunk_size": chunk_size, **sim}
    # every per-state array goes to Columns (memory maps in a scratch folder of the results folder,
    # removed when the run ends) as each chunk arrives: nothing of size n is held in memory
    with contextlib.ExitStack() as stack:
        if folder is not None:  # owned for the whole run (run_chunks owns it again, nested), scratch inside
            stack.enter_context(owned_folder(folder))
        cols = stack.enter_context(_stream.columns(n, folder))

        def sink(i, arrays):
            x0 = jobs.x0(i)
            cols.add(jobs.offset(i), {"x0": x0, "outcome": classify(arrays["status"]), **arrays})

        run_chunks(
            theorem_chunk,
            jobs,
            folder=folder,
            settings=settings,
            resume=resume,
            progress=progress,
            scheduler=scheduler,
            desc="theorem",
            rows=x0_rows,
            sink=sink,
        )
        arrays = dict(cols.arrays)
    X, outcome = arrays.pop("x0"), arrays.pop("outcome")
    data = {k: arrays[k] for k in CHUNK_KEYS}

    # re-check everything that did not converge
    cand = np.concatenate([np.flatnonzero(_stream.read(outcome, b) != 0) + b.start for b in _stream.blocks(n)])
    checked = cand[: RECHECK["max_count"]]
    re = np.full(cand.size, -1, dtype=np.int64)
    re[: checked.size] = _recheck(_stream.read(X, checked), t_final, sim)
    cand_outcome = _stream.read(outcome, cand)
    first_bad = np.isin(cand_outcome, (1, 2))
    confirmed = cand[np.isin(re, (1, 2))]
    count = sum(np.bincount(_stream.read(outcome, b), minlength=len(OUTCOMES)) for b in _stream.blocks(n))
    counts = {name: int(count[k]) for k, name in enumerate(OUTCOMES)}

    summary = {
        "theorem": "Theorem 1 (Fantoni, Lozano & Castillo 2002): with eps = 0 every state with |theta(0)| < pi/2 "
        "converges to the origin",
        "n": n,
        "box": box,
        "seed": seed,
        "sampler": "scipy.stats.qmc.Sobol(d=6, scramble=True, seed=seed), first n",
        "simulation": {**sim, "eps": 0.0, "method": sim.get("method", "dop853")},
        "counts": counts,
        "fractions": {k: v / n for k, v in counts.items()},
        "reasons": {
            "converged": f"norm of the state fell below converge_tol = {converge_tol:g} before t = {t_final:g}",
            "diverged": f"norm of the state exceeded diverge_bound = {diverge_bound:g} or became non-finite",
            "left_domain": "|theta| reached pi/2, where the law is undefined",
            "undecided": f"neither by t = {t_final:g} s (or the step limit {max_steps})",
        },
        "recheck": {
            **RECHECK,
            "n_candidates": int(cand.size),
            "n_rechecked": int(checked.size),
            "first_pass_diverged_or_left": int(first_bad.sum()),
            "after": {name: int(np.sum(re == k)) for k, name in enumerate(OUTCOMES)},
        },
        "counterexamples": int(confirmed.size),
        **summary_statistics(X, data, outcome),
    }
    check = {}
    if n_check > 0:
        idx = (
            check_subsample(_stream.read(X, slice(None)), n_check, n_check_edge)
            if n <= _stream.IN_MEMORY_ROWS
            else check_subsample_streamed(X, n_check, n_check_edge)
        )
        check = ltv_check(_stream.read(X, idx), rtol=rtol, atol=atol, max_steps=max_steps, diverge_bound=diverge_bound)
        summary["independent_check"] = {k: v for k, v in check.items() if k != "worst_rel"}
        summary["independent_check"]["subsample"] = (
            f"the first {min(n_check, n)} states of the Sobol sample and "
            f"the {n_check_edge} with theta0 closest to +-pi/2"
        )
    return TheoremResult(
        x0=X,
        data=data,
        outcome=outcome,
        summary=summary,
        counterexamples=_stream.read(X, confirmed),
        counterexample_outcomes=re[np.isin(re, (1, 2))],
        candidates=_stream.read(X, cand),
        candidate_outcomes=cand_outcome,
        recheck_outcomes=re,
        check=check,
    )
