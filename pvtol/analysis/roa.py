"""Regions of attraction: a 2-D slice of the 6-D state space, one trajectory per cell.

Two of the six states (x, y, θ, ẋ, ẏ, θ̇) are swept over ranges [a0, b0] × [a1, b1] on an
R × R grid; the other four are fixed (default: the paper's initial state ``PAPER_X0``). The grid
is made of **cell centres**: axis k takes the values a_k + (i + ½)(b_k − a_k)/R, i = 0 … R−1, so the
map covers [a_k, b_k] exactly and no cell sits on a range end (θ ∈ (−π/2, π/2) is then a valid
slice of the paper law's open domain). Arrays are indexed ``[i, j]``: cell (values0[i], values1[j]).

Each cell is simulated with early stop at ``converge_tol`` and classified (``runner.classify``):

    0 converged       ‖state‖ fell below converge_tol within t_final
    1 diverged        ‖state‖ exceeded diverge_bound (or was not finite)
    2 left_domain     the law could not be evaluated on the way (|θ| reached π/2)
    3 undecided       neither, by t_final or max_steps: the horizon was too short to tell
    4 outside_domain  the initial state itself is outside the controller's domain (not simulated)

Cells outside the law's domain are a class of their own rather than an error, so that a range
may reach past |θ| = π/2 and the map shows where the law is undefined; a grid with no cell
inside the domain is an error. The settling time (‖state‖ below settle_tol for good, found
exactly by the simulator) is kept for converged cells and NaN elsewhere; peak |u1| and |u2| for
every simulated cell.

Defaults: a 60 s horizon with early stop at ‖state‖ < 1e-3 and the simulator's rtol 1e-8: a
converging trajectory stops as soon as it is decided, so the horizon only costs for the
undecided and slowly diverging ones. In the (θ, θ̇) slice at the paper's x0 the slowest
converging cell settles (‖state‖ < 1e-2) at 26 s for ε = 0 and 51 s for ε = 0.3, so a 20 s
horizon would leave cells undecided. Because the early stop ends a trajectory inside the
settle_tol ball, converge_tol must be below settle_tol; a test checks that the early stop leaves
the settling time unchanged. max_steps 50,000 (a diverging cell there needs at most ~9,000);
a cell that hits it is undecided.

"Diverged" means ‖state‖ exceeded diverge_bound (default 1e6, the simulator's), not that the
trajectory is unbounded. The paper law's transients can be enormous: at ε = 0 from the paper's
x0 with y = 25, ‖state‖ passes 1e6 within 0.6 s (|u1| reaches 2e7) and the trajectory still
converges, as Theorem 1 says. Raise diverge_bound (up to ~1e300) to separate the two, at a cost:
truly failing cells then run until max_steps or the end of the domain.

Cells are simulated in `cell_order`, not row by row, so that the costly cells near the
edge of the domain are spread over every chunk and thread. Each chunk's initial states are made
when its job is (`RoaJobs`) and its results are written into the map's grids as it
arrives: a map holds its four R × R result grids and the domain mask (33 bytes per cell, 41 when
some cells are outside the domain: 330–410 MB at 10⁷ cells) and one chunk, whatever R (up to
`MAX_RESOLUTION`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from .. import controllers as _controllers
from .._validate import PvtolInputError, _show, finite_float, items, label, whole_number
from .._version import __version__
from ..model import STATE_NAMES
from ..simulation import Simulator
from ..simulation.options import FLAT, analysis_options
from . import _stream, runner
from .reproduce import PAPER_X0

#: the outcome classes of a map, in code order: runner.OUTCOMES and one more
ROA_OUTCOMES = runner.OUTCOMES + ("outside_domain",)
CONVERGED, DIVERGED, LEFT_DOMAIN, UNDECIDED, OUTSIDE_DOMAIN = range(len(ROA_OUTCOMES))
#: largest resolution accepted (R² trajectories: 16 million; a map streams its cells in chunks,
#: so memory holds the four R × R result grids, 33 bytes per cell, and one chunk)
MAX_RESOLUTION = 4000
DEFAULTS = dict(
    t_final=60.0,
    converge_tol=1e-3,
    settle_tol=1e-2,
    rtol=1e-8,
    atol=1e-10,
    diverge_bound=1e6,
    max_steps=50_000,
    chunk_size=20_000,
)


# ---------------------------------------------------------------- the grid


def _axis_name(what: str, name) -> str:
    if not isinstance(name, str) or name not in STATE_NAMES:
        raise PvtolInputError(f"{label(what)}: unknown state {_show(name)}; valid: {', '.join(STATE_NAMES)}")
    return name


@dataclass(frozen=True)
class RoaGrid:
    """Two swept states, their ranges, the resolution and the fixed state (see the module doc).

    Parameters
    ----------
    axes : tuple of str
        The two swept state names.
    ranges : tuple of tuple of float
        (low, high) of each axis.
    resolution : int
        Cells per axis, R.
    base : tuple of float
        The full state; the swept entries are ignored.
    """

    axes: tuple[str, str]
    ranges: tuple[tuple[float, float], tuple[float, float]]
    resolution: int
    base: tuple[float, ...]  # the full state; the swept entries are ignored

    @property
    def indices(self) -> tuple[int, int]:
        return STATE_NAMES.index(self.axes[0]), STATE_NAMES.index(self.axes[1])

    @property
    def values(self) -> tuple[np.ndarray, np.ndarray]:
        """Cell centres along each axis, (R,) each."""
        r = self.resolution
        return tuple(a + (np.arange(r) + 0.5) * ((b - a) / r) for a, b in self.ranges)

    @property
    def fixed(self) -> dict[str, float]:
        """The four states held fixed, by name."""
        return {n: float(v) for n, v in zip(STATE_NAMES, self.base) if n not in self.axes}

    def initial_states(self, cells=None) -> np.ndarray:
        """(R², 6): row i·R + j is cell (values0[i], values1[j]).

        Parameters
        ----------
        cells : slice or array_like of int, optional
            Only those rows (a slice or an index array of cells), without making the others (default:
            every cell).

        Returns
        -------
        numpy.ndarray
            The cells' initial states, one row per cell.
        """
        v0, v1 = self.values
        r = self.resolution
        if cells is None or isinstance(cells, slice):
            rows = range(r * r)[cells or slice(None)]
            k = np.arange(rows.start, rows.stop, rows.step, dtype=np.int64)
        else:
            k = np.asarray(cells, dtype=np.int64)
        X = np.tile(np.asarray(self.base, dtype=float), (len(k), 1))
        X[:, self.indices[0]] = v0[k // r]
        X[:, self.indices[1]] = v1[k % r]
        return X

    def to_dict(self) -> dict:
        return {
            "axes": list(self.axes),
            "ranges": [list(r) for r in self.ranges],
            "resolution": self.resolution,
            "grid": "cell centres",
            "fixed": self.fixed,
        }


def make_grid(axes: Sequence[str], ranges, resolution: int, fixed: Mapping[str, float] | None = None) -> RoaGrid:
    """Validate a slice into a `RoaGrid`.

    Parameters
    ----------
    axes : sequence of str
        Two distinct state names.
    ranges : sequence
        Two ranges (a, b) with a < b, one per axis.
    resolution : int
        Cells per axis, R, in 2 … `MAX_RESOLUTION`.
    fixed : mapping of str to float, optional
        Values (by state name) for states that are not swept; the others from PAPER_X0.

    Returns
    -------
    RoaGrid
        The slice.

    Raises
    ------
    PvtolInputError
        For an unknown or repeated state name, an empty or non-finite range, a resolution out of
        range, or a fixed value for a swept state.
    """
    if isinstance(axes, str) or not isinstance(axes, Sequence) or len(axes) != 2:
        raise PvtolInputError(
            f"{label('axes')}: give exactly two state names, e.g. ('theta', 'theta_dot'); got "
            f"{_show(axes)}; valid names: {', '.join(STATE_NAMES)}"
        )
    axes = tuple(_axis_name("axes", a) for a in axes)
    if axes[0] == axes[1]:
        raise PvtolInputError(f"{label('axes')}: {axes[0]!r} is given twice; sweep two different states")
    form = "one (low, high) pair per axis, two in all"
    pairs = [items("ranges", r, 2, form) for r in items("ranges", ranges, 2, form)]
    clean = []
    for name, (a, b) in zip(axes, pairs):
        a = finite_float(f"ranges ({name} low)", a)
        b = finite_float(f"ranges ({name} high)", b)
        if not a < b:
            raise PvtolInputError(f"{label('ranges')}: the range of {name} must have low < high, got {a:g}:{b:g}")
        clean.append((a, b))
    if isinstance(resolution, bool) or not isinstance(resolution, (int, np.integer)):
        raise PvtolInputError(f"{label('resolution')} must be a whole number >= 2, got {_show(resolution)}")
    if not 2 <= resolution <= MAX_RESOLUTION:
        raise PvtolInputError(
            f"{label('resolution')} must be in 2 … {MAX_RESOLUTION} (cells per axis), got {resolution}"
        )
    if fixed is not None and not isinstance(fixed, Mapping):
        raise PvtolInputError(f"{label('fixed')} must be a dict state name -> value, got {_show(fixed)}")
    base = list(map(float, PAPER_X0))
    for name, value in dict(fixed or {}).items():
        name = _axis_name("fixed", name)
        if name in axes:
            raise PvtolInputError(
                f"{label('fixed')}: {name} is also a swept axis; drop {name}={value} from fixed or sweep another state"
            )
        base[STATE_NAMES.index(name)] = finite_float(f"fixed {name}", value)
    return RoaGrid(axes, tuple(clean), int(resolution), tuple(base))


def outside_domain(controller, X: np.ndarray) -> np.ndarray:
    """Rows of X (N, 6) at which the controller's law is not defined (its ``domain_error``).

    Parameters
    ----------
    controller : str or Controller
        The controller (a registered name or an instance).
    X : numpy.ndarray
        States, (N, 6).

    Returns
    -------
    numpy.ndarray
        (N,) bool, True outside the law's domain.
    """
    ctrl = _controllers.make(controller)
    if ctrl.domain_error(X) is None:
        return np.zeros(len(X), dtype=bool)
    return np.array([ctrl.domain_error(X[i : i + 1]) is not None for i in range(len(X))], dtype=bool)


# ---------------------------------------------------------------- the map


@dataclass(frozen=True, eq=False)
class RoaMap:
    """The result of `roa_map`: (R, R) grids indexed [i, j] = (values0[i], values1[j]).

    Parameters
    ----------
    grid : RoaGrid
        The slice.
    eps : float
        The true plant's ε.
    outcome : numpy.ndarray
        Codes into `ROA_OUTCOMES`.
    settling_time : numpy.ndarray
        The settling time of converged cells; NaN elsewhere.
    peak_u1 : numpy.ndarray
        max |u1|, NaN outside the domain.
    peak_u2 : numpy.ndarray
        max |u2|, NaN outside the domain.
    settings : dict
        The settings that fingerprint the run.
    run_time : float
        Seconds spent simulating in this call (resumed chunks excluded).
    """

    grid: RoaGrid
    eps: float
    outcome: np.ndarray  # codes into ROA_OUTCOMES
    settling_time: np.ndarray  # converged cells; NaN elsewhere
    peak_u1: np.ndarray  # max |u1|, NaN outside the domain
    peak_u2: np.ndarray
    settings: dict = field(default_factory=dict)
    run_time: float = float("nan")  # seconds spent simulating in this call (resumed chunks excluded)

    def counts(self) -> dict[str, int]:
        return {name: int(np.sum(self.outcome == k)) for k, name in enumerate(ROA_OUTCOMES)}

    @property
    def n_simulated(self) -> int:
        return int(np.sum(self.outcome != OUTSIDE_DOMAIN))

    @property
    def converged_fraction(self) -> float:
        """Converged cells over the simulated ones (cells inside the controller's domain)."""
        return self.counts()["converged"] / self.n_simulated

    def arrays(self) -> dict[str, np.ndarray]:
        """What roa.npz holds."""
        v0, v1 = self.grid.values
        return {
            "outcome": self.outcome,
            "settling_time": self.settling_time,
            "peak_u1": self.peak_u1,
            "peak_u2": self.peak_u2,
            "values0": v0,
            "values1": v1,
            "axes": np.array(self.grid.axes),
            "outcome_names": np.array(ROA_OUTCOMES),
            "base_state": np.array(self.grid.base),
            "eps": np.array(self.eps),
        }

    def to_dict(self) -> dict:
        conv = self.outcome == CONVERGED
        st = self.settling_time[conv]
        sim = self.outcome != OUTSIDE_DOMAIN

        def stats(a):
            return {"min": float(np.min(a)), "median": float(np.median(a)), "max": float(np.max(a))} if a.size else None

        return {
            **self.grid.to_dict(),
            "eps": self.eps,
            "n_cells": int(self.outcome.size),
            "n_simulated": self.n_simulated,
            "counts": self.counts(),
            "converged_fraction": self.converged_fraction,
            "outcome_codes": {name: k for k, name in enumerate(ROA_OUTCOMES)},
            "settling_time": stats(st),
            "peak_abs_u1": stats(self.peak_u1[sim]),
            "peak_abs_u2": stats(self.peak_u2[sim]),
            "settings": self.settings,
            "run_time_s": self.run_time,
            "pvtol_version": __version__,
        }

    def to_markdown(self, figures=()) -> str:
        """The map's results in markdown under a title line: the slice, the settings, the counts per
        class, `describe`'s sentences, the simulation time, and the figures.

        Parameters
        ----------
        figures : sequence of str
            File names of figures to show (``roa_outcomes.png``, ...), in order.

        Returns
        -------
        str
        """
        g = self.grid
        c = self.counts()
        s = self.settings
        lines = [
            f"# Region of attraction: {g.axes[0]} × {g.axes[1]}, ε = {self.eps:g}",
            "",
            f"Slice: {g.axes[0]} ∈ [{g.ranges[0][0]:.6g}, {g.ranges[0][1]:.6g}], "
            f"{g.axes[1]} ∈ [{g.ranges[1][0]:.6g}, {g.ranges[1][1]:.6g}], {g.resolution} × {g.resolution} cell "
            f"centres; fixed: " + ", ".join(f"{k} = {v:.6g}" for k, v in g.fixed.items()) + ".",
            "",
            f"Controller {s['controller']['name']}; dop853, rtol {s['rtol']:g}, atol {s['atol']:g}; horizon "
            f"{s['t_final']:g} s with early stop at ‖state‖ < {s['converge_tol']:g}; diverged above "
            f"{s['diverge_bound']:g} (beyond the bound, not necessarily unbounded: the law's transients can pass "
            f"it and converge; raise --diverge-bound to check); settling tolerance {s['settle_tol']:g}.",
            "",
            "| class | cells |",
            "|---|---:|",
        ]
        lines += [f"| {name} | {c[name]} |" for name in ROA_OUTCOMES]
        lines += ["", describe(self), "", f"Simulation time in this run: {self.run_time:.1f} s.", ""]
        lines += [f"![{f}]({f})" for f in figures] + [""]
        return "\n".join(lines)

    def report(self, figures=()):
        """The map's report (``pvtol.analysis.report.Report``; ``.to_markdown()`` renders report.md).

        Parameters
        ----------
        figures : sequence of str
            File names of figures the results show.

        Returns
        -------
        Report
        """
        from .report import METRICS, OUTCOMES, UNITS, Report

        s = self.settings
        settings = [
            f"controller {s['controller']['name']}; plant eps = {self.eps:g}",
            f"dop853, rtol {s['rtol']:g}, atol {s['atol']:g}; horizon t_final = {s['t_final']:g}",
            f"early stop converge_tol {s['converge_tol']:g}; diverge_bound {s['diverge_bound']:g}; settle_tol "
            f"{s['settle_tol']:g}",
            f"resolution {self.grid.resolution} x {self.grid.resolution}",
        ]
        return Report(
            f"Region of attraction: {self.grid.axes[0]} x {self.grid.axes[1]}, eps = {self.eps:g}",
            settings,
            self.to_markdown(figures).split("\n", 1)[1],
            {**REPORT_DEFINITIONS, **OUTCOMES, **METRICS},
            dict(UNITS),
            source="pvtol.analysis.roa.roa_map",
        )

    def summary_text(self) -> str:
        """What the command line prints: `describe`'s sentences, then the simulation time.

        Returns
        -------
        str
        """
        return f"{describe(self)}\nsimulated in {self.run_time:.1f} s"


#: the words of a region-of-attraction report
REPORT_DEFINITIONS = {
    "cell": "one initial state: the two swept states at a cell centre of the R x R grid, the others fixed",
    "outcome_codes": "the codes of roa.npz's outcome array: 0 converged, 1 diverged, 2 left_domain, 3 undecided, "
    "4 outside_domain",
    "converged_fraction": "converged cells / simulated cells",
}


def _job(payload: dict) -> dict[str, np.ndarray]:
    """One chunk of cells (a run_chunks job): the simulator's per-trajectory metrics we keep."""
    m = runner.simulate_metrics(payload)
    return {k: m[k] for k in ("status", "settling_time", "peak_u1", "peak_u2")}


def cell_order(n: int) -> np.ndarray:
    """A fixed permutation of range(n) that spreads neighbouring cells apart.

    k ↦ k·s mod n, with a stride s ≈ 0.618 n coprime to n. Cells are simulated in this order so
    that the expensive ones (which cluster, e.g. near |θ| = π/2) are shared evenly between chunks
    and between the threads of each chunk (numba splits a batch into contiguous blocks). Pure
    arithmetic, so that a resumed run puts its saved chunks back in the same cells.

    Parameters
    ----------
    n : int
        The number of cells.

    Returns
    -------
    numpy.ndarray
        The permutation, int64 (n,).
    """
    return cell_order_part(n, 0, n)


def _stride(n: int) -> int:
    s = max(1, int(n * 0.6180339887498949))
    while math.gcd(s, n) != 1:
        s += 1
    return s


def cell_order_part(n: int, start: int, stop: int) -> np.ndarray:
    """``cell_order(n)[start:stop]``, without making the rest."""
    k = np.arange(start, stop, dtype=np.int64)
    if n <= 2:
        return k
    return (k * _stride(n)) % n


class RoaJobs(Sequence):
    """The jobs of a map, made when asked for: job i simulates positions i·chunk_size … of the
    inside cells in `cell_order`, its initial states made then (the grid is never held
    whole). ``cells(i)``: the grid cell of each of job i's rows."""

    def __init__(self, grid: RoaGrid, inside, n_inside: int, chunk_size: int, sim: dict):
        self.grid, self.inside, self.n_inside, self.chunk_size, self.sim = grid, inside, n_inside, chunk_size, sim

    def __len__(self) -> int:
        return -(-self.n_inside // self.chunk_size)

    def cells(self, i: int) -> np.ndarray:
        if not 0 <= i < len(self):
            raise IndexError(i)
        pos = cell_order_part(self.n_inside, i * self.chunk_size, min(self.n_inside, (i + 1) * self.chunk_size))
        return pos if self.inside is None else self.inside[pos]

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        return {"x0": self.grid.initial_states(self.cells(i)), **self.sim}


@dataclass(frozen=True, eq=False)
class RoaPlan:
    """A validated map, ready to run (`plan_map`).

    Its grid, the cells outside the controller's domain, the jobs for the runner and the settings
    that fingerprint the run.

    Parameters
    ----------
    grid : RoaGrid
        The slice.
    eps : float
        The true plant's ε.
    outside : numpy.ndarray
        (R²,) bool: the cells outside the controller's domain.
    jobs : Sequence
        The inside cells in `cell_order`, chunked (`RoaJobs`).
    settings : dict
        The settings that fingerprint the run.
    """

    grid: RoaGrid
    eps: float
    outside: np.ndarray  # (R²,) bool
    jobs: Sequence  # the inside cells in cell_order, chunked (RoaJobs)
    settings: dict


#: the simulation settings a map always records (defaults: eps 0 and DEFAULTS)
SIM_KEYS = ("eps", "converge_tol", "settle_tol", "rtol", "atol", "diverge_bound", "max_steps")
#: what a map sets itself: one output time, the horizon
FIXED = {"t_eval": "[t_final]"}


def plan_map(
    axes: Sequence[str],
    ranges,
    resolution: int,
    *,
    fixed: Mapping[str, float] | None = None,
    controller="paper",
    t_final: float = DEFAULTS["t_final"],
    chunk_size: int = DEFAULTS["chunk_size"],
    plant=None,
    integration=None,
    sampling=None,
    limits=None,
    outcomes=None,
    **options,
) -> RoaPlan:
    """Validate every argument of `roa_map` (nothing is simulated or written) and plan it.

    Parameters
    ----------
    axes, ranges, resolution, fixed
        The slice (`make_grid`).
    controller : str or Controller
        A name or a Controller object (its nominal model).
    t_final : float
        The horizon.
    chunk_size : int
        Trajectories per saved chunk.
    plant, integration, sampling, limits, outcomes
        The simulation's option groups, as in ``pvtol.simulate`` (eps: the true plant's ε, a
        number); fields not given take the map's defaults (eps 0 and `DEFAULTS`).
    **options
        The groups' fields as flat keywords (``eps=0.3``, ``rtol=1e-9``).

    Returns
    -------
    RoaPlan
        The validated plan.

    Raises
    ------
    PvtolInputError
        For an invalid argument or option, converge_tol not below settle_tol, or a slice with no
        cell in the controller's domain.
    """
    grid = make_grid(axes, ranges, resolution, fixed)
    _, given = analysis_options(
        "plan_map",
        {"plant": plant, "integration": integration, "sampling": sampling, "limits": limits, "outcomes": outcomes},
        options,
        defaults={"eps": 0.0, **{k: DEFAULTS[k] for k in SIM_KEYS if k != "eps"}},
        keys=SIM_KEYS,
        fixed=FIXED,
    )
    eps, converge_tol, settle_tol = given["eps"], given["converge_tol"], given["settle_tol"]
    eps = finite_float("eps", eps)
    ctrl = _controllers.make(controller)
    t_final = finite_float("t_final", t_final, positive=True)
    converge_tol = finite_float("converge_tol", converge_tol, positive=True)
    settle_tol = finite_float("settle_tol", settle_tol, positive=True)
    if not converge_tol < settle_tol:
        ct, st = label("converge_tol"), label("settle_tol")
        raise PvtolInputError(
            f"{ct} = {converge_tol:g} must be below {st} = {settle_tol:g}: a trajectory stops at "
            f"{ct}, before it could settle; lower {ct}"
        )
    chunk_size = whole_number("chunk_size", chunk_size, least=1)

    n_cells = grid.resolution**2
    out = np.concatenate([outside_domain(ctrl, grid.initial_states(b)) for b in _stream.blocks(n_cells)])
    if out.all():
        raise PvtolInputError(
            f"{label('ranges')}/{label('fixed')}: no cell of the slice lies in the {ctrl.name} "
            "law's domain "
            f"({ctrl.domain_error(grid.initial_states(slice(0, 1)))}); change the ranges or the "
            "fixed values"
        )
    sim = dict(
        t_final=t_final,
        eps=eps,
        controller=controller if isinstance(controller, str) else ctrl,
        converge_tol=converge_tol,
        settle_tol=settle_tol,
        rtol=given["rtol"],
        atol=given["atol"],
        diverge_bound=given["diverge_bound"],
        max_steps=given["max_steps"],
        **{k: v for k, v in given.items() if k not in SIM_KEYS},
    )
    inside = np.flatnonzero(~out) if out.any() else None  # None: every cell
    jobs = RoaJobs(grid, inside, int(np.sum(~out)), int(chunk_size), sim)
    # the simulator validates the rest (rtol, atol, diverge_bound, max_steps) when it is made, with
    # nothing run and no compiled code loaded
    Simulator(**sim)
    settings = {
        **grid.to_dict(),
        "cell_order": "golden stride",
        "eps": eps,
        "controller": ctrl.to_dict(),
        "method": "dop853",
        **{k: v for k, v in sim.items() if k not in ("eps", "controller")},
        "chunk_size": int(chunk_size),
    }
    return RoaPlan(grid, eps, out, jobs, settings)


def run_map(
    plan: RoaPlan, *, folder=None, resume: bool = False, progress: bool = False, scheduler: str | None = None
) -> RoaMap:
    """Simulate a planned map (``runner.run_chunks``: chunks saved in folder, resumable).

    Parameters
    ----------
    plan : RoaPlan
        The map, from `plan_map`.
    folder : path-like, optional
        The results folder: it keeps each finished chunk, so an interrupted map resumes where it
        stopped.
    resume : bool
        Resume the run saved in ``folder``.
    progress : bool
        Show a progress bar.
    scheduler : str, optional
        A Dask scheduler's address to run the jobs on.

    Returns
    -------
    RoaMap
        The map.
    """
    r = plan.grid.resolution
    # each chunk's cells are written into the grids as it arrives: no array of all results besides them
    outcome = np.full(r * r, OUTSIDE_DOMAIN, dtype=np.int64)
    settling = np.full(r * r, np.nan)
    peaks = [np.full(r * r, np.nan) for _ in range(2)]

    def sink(i, res):
        cells = plan.jobs.cells(i)
        code = runner.classify(res["status"])
        outcome[cells] = code
        settling[cells] = np.where(code == CONVERGED, res["settling_time"], np.nan)
        for a, key in zip(peaks, ("peak_u1", "peak_u2")):
            a[cells] = res[key]

    start = time.perf_counter()
    runner.run_chunks(
        _job,
        plan.jobs,
        folder=folder,
        settings={"kind": "roa", **plan.settings},
        resume=resume,
        progress=progress,
        scheduler=scheduler,
        desc="roa",
        rows=runner.x0_rows,
        sink=sink,
    )
    run_time = time.perf_counter() - start
    return RoaMap(
        plan.grid,
        plan.eps,
        outcome.reshape(r, r),
        settling.reshape(r, r),
        *(a.reshape(r, r) for a in peaks),
        settings=dict(plan.settings),
        run_time=run_time,
    )


def roa_map(
    axes: Sequence[str],
    ranges,
    resolution: int,
    *,
    folder=None,
    resume: bool = False,
    progress: bool = False,
    scheduler: str | None = None,
    **options,
) -> RoaMap:
    """The region-of-attraction map of a 2-D slice (see the module doc).

    Parameters
    ----------
    axes, ranges, resolution
        The slice (`make_grid`).
    folder : path-like, optional
        The results folder: it keeps each finished chunk, so an interrupted map resumes where it
        stopped (as in ``runner.run_chunks``).
    resume : bool
        Resume the run saved in ``folder``.
    progress : bool
        Show a progress bar.
    scheduler : str, optional
        A Dask scheduler's address to run the jobs on.
    **options
        The other arguments of `plan_map`: fixed (the slice's fixed states), controller (a name or a
        Controller object, its nominal model), t_final, chunk_size, and the option groups (plant,
        integration, sampling, limits, outcomes) or their fields as flat keywords (eps: the true
        plant's ε, rtol, converge_tol, ...).

    Returns
    -------
    RoaMap
        The map.

    Raises
    ------
    PvtolInputError
        For an unknown or invalid argument or option (see `plan_map`).
    """
    import inspect

    valid = (set(inspect.signature(plan_map).parameters) - {"axes", "ranges", "resolution", "options"}) | set(FLAT)
    unknown = set(options) - valid
    if unknown:
        raise PvtolInputError(
            f"roa_map() got unknown argument(s) {', '.join(sorted(unknown))}; valid: "
            f"{', '.join(sorted(valid | {'folder', 'resume', 'progress', 'scheduler'}))}"
        )
    return run_map(
        plan_map(axes, ranges, resolution, **options),
        folder=folder,
        resume=resume,
        progress=progress,
        scheduler=scheduler,
    )


def describe(m: RoaMap) -> str:
    """A few sentences: counts, converged fraction, and the box the non-converged cells fill.

    Parameters
    ----------
    m : RoaMap
        The map.

    Returns
    -------
    str
        The description.
    """
    c = m.counts()
    a0, a1 = m.grid.axes
    parts = [
        f"{m.outcome.size} cells ({m.grid.resolution} × {m.grid.resolution}), {m.n_simulated} simulated; "
        f"converged fraction {m.converged_fraction:.4f} (" + ", ".join(f"{k} {v}" for k, v in c.items() if v) + ")."
    ]
    bad = (m.outcome != CONVERGED) & (m.outcome != OUTSIDE_DOMAIN)
    if bad.any():
        v0, v1 = m.grid.values
        i, j = np.flatnonzero(bad.any(axis=1)), np.flatnonzero(bad.any(axis=0))  # rows and columns holding one
        parts.append(
            f"Cells that did not converge lie within {a0} ∈ [{v0[i.min()]:.4g}, {v0[i.max()]:.4g}], "
            f"{a1} ∈ [{v1[j.min()]:.4g}, {v1[j.max()]:.4g}] (cell centres)."
        )
    else:
        parts.append("Every simulated cell converged.")
    conv = m.outcome == CONVERGED
    if conv.any():
        st = m.settling_time[conv]
        parts.append(
            f"Settling time (‖state‖ < {m.settings.get('settle_tol', DEFAULTS['settle_tol']):g} for good) "
            f"of converged cells: median {np.median(st):.3g} s, max {np.max(st):.3g} s."
        )
    return " ".join(parts)


__all__ = [
    "ROA_OUTCOMES",
    "RoaGrid",
    "RoaMap",
    "RoaPlan",
    "cell_order",
    "make_grid",
    "outside_domain",
    "plan_map",
    "run_map",
    "roa_map",
    "describe",
    "DEFAULTS",
    "MAX_RESOLUTION",
]
