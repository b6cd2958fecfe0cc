"""Sweeps of one parameter of the plant, the controller's model, the sampler or the actuators.

For each value of the swept parameter, the closed loop (the controller by name, designed on its
nominal model) is simulated from the paper's initial state (section 5) and from a Sobol sample of
initial states in a box, with an early stop once ‖state‖ < converge_tol. Per value: the outcome
of the example, its settling time and input peaks; over the sample the fraction that converged
(`pvtol.analysis.runner.classify`), the median and 95th percentile of the settling time (of
the converged ones), and the peaks of |u1|, u1's minimum and |u2|'s peak. Then the **edges** of
the paper's example, one on each side of the nominal (``pvtol.analysis.edges``).

Parameters (`PARAMS`), each acting on one block, the rest at `Setup`'s values:

    eps        the plant's ε (the controller keeps its ε = 0 design)        nominal 0
    gravity    the plant's g; the controller's model keeps g = 1             nominal 1
    g_nominal  the controller's model g (PaperController(model=Params(gravity=…))); plant g = 1
    hold       sample-and-hold period h (zero-order hold, first sample at t = 0)   nominal 0
    u1_min     lower bound on the thrust u1                                  nominal −inf
    u1_max     upper bound on the thrust u1                                  nominal +inf
    u2_max     symmetric bound |u2| ≤ u2_max                                 nominal +inf
    noise      σ of Gaussian measurement noise on all six states, sampled; hold default 0.01
    delay      input delay τ (the input of sample t_k acts from t_k + τ); hold default 0.01

Outcomes: converged = reached ‖state‖ < converge_tol within t_final (with measurement noise the
state never settles to 0: the ball is max(converge_tol, NOISE_BALL σ), the settling tolerance
max(settle_tol, NOISE_BALL σ)); diverged; left the law's domain (|θ| reached π/2); undecided.
Edges (``pvtol.analysis.edges``): on each side of the nominal, from the converging grid value
nearest it outward to the first grid failure, a dense check of every value between at resolution
``dense_step`` (default: the grid's spacing / DENSE_PER_STEP), and bisection to ``edge_tol``
between the first dense failure and the value before it. The claim is then: the example
converges at every value checked in [anchor, edge]; values beyond it that converge again are
listed as windows. A failure narrower than the resolution can hide between dense values: the
resolution is part of every claim, and every output states it.

Sobol sample: scrambled (seed ``seed``) in `DEFAULT_BOX`, x, y ∈ [−5, 5], θ ∈ [−π/3, π/3],
ẋ, ẏ ∈ [−3, 3], θ̇ ∈ [−1, 1] (the benchmark's box, ``pvtol.analysis.sampling.BENCHMARK_BOX``),
the same states for every value.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from .._validate import PvtolInputError, check_memory, finite_array, finite_float, label, real_float, whole_number
from ..controllers import make as _make_controller
from ..integrators import Status
from ..model import N_STATES, Params
from ..simulation import DEFAULTS as SIM_DEFAULTS
from ..simulation import simulate
from ..simulation.options import analysis_options
from . import sampling as _sampling
from ._sobol import MAX_POINTS
from .reproduce import PAPER_X0
from .runner import OUTCOMES, chunked, classify, run_chunks, trajectory_metrics, x0_rows
from .sampling import BENCHMARK_BOX

#: defaults of a sweep
DEFAULT_T_FINAL = 40.0
DEFAULT_CONVERGE_TOL = 1e-3
DEFAULT_SETTLE_TOL = 1e-2
DEFAULT_N_SAMPLE = 64
DEFAULT_SEED = 0
DEFAULT_EDGE_TOL = 1e-4
#: the dense check's default resolution: the grid's mean spacing / DENSE_PER_STEP (step 0.005: 1e-4)
DENSE_PER_STEP = 50
#: the sampling period used for noise and delay sweeps unless one is given
DEFAULT_SAMPLED_HOLD = 0.01
#: with noise σ, "converged" means ‖state‖ < max(converge_tol, NOISE_BALL σ)
NOISE_BALL = 3.0
#: the Sobol box of initial states, per state (x, y, θ, ẋ, ẏ, θ̇)
DEFAULT_BOX = BENCHMARK_BOX
#: most values a sweep grid may have
MAX_VALUES = 10_001
#: most values the dense checks of one sweep may simulate (the default resolution never exceeds it)
MAX_DENSE = DENSE_PER_STEP * (MAX_VALUES - 1)


@dataclass(frozen=True)
class ParamSpec:
    name: str
    nominal: float
    meaning: str
    lower: float = -math.inf  # valid values: > lower (or >= when closed)
    closed: bool = True
    needs_hold: bool = False


PARAMS: dict[str, ParamSpec] = {
    p.name: p
    for p in (
        ParamSpec("eps", 0.0, "plant ε (controller designed on ε = 0)"),
        ParamSpec("gravity", 1.0, "plant gravity g (controller's model g = 1)", lower=0.0, closed=False),
        ParamSpec("g_nominal", 1.0, "controller's model gravity (plant g = 1)", lower=0.0, closed=False),
        ParamSpec("hold", 0.0, "sample-and-hold period h (s)", lower=0.0),
        ParamSpec("u1_min", -math.inf, "lower bound on the thrust u1"),
        ParamSpec("u1_max", math.inf, "upper bound on the thrust u1"),
        ParamSpec("u2_max", math.inf, "bound on |u2|", lower=0.0, closed=False),
        ParamSpec("noise", 0.0, "measurement noise σ on every state", lower=0.0, needs_hold=True),
        ParamSpec("delay", 0.0, "input delay τ (s)", lower=0.0, needs_hold=True),
    )
}


def _param(name: str) -> ParamSpec:
    if not isinstance(name, str) or name not in PARAMS:
        raise PvtolInputError(f"unknown sweep parameter {name!r}; valid: {', '.join(PARAMS)}")
    return PARAMS[name]


@dataclass(frozen=True)
class Setup:
    """Everything but the swept parameter: the plant, the controller's model, the sampler, the actuators.

    Parameters
    ----------
    eps : float
        The plant's ε (the controller is designed on ε = 0).
    gravity : float
        The plant's gravity g, > 0.
    g_nominal : float
        The controller's model gravity, > 0.
    hold : float, optional
        The sample-and-hold period; None means 0, or `DEFAULT_SAMPLED_HOLD` when noise or delay is on.
    u1_min, u1_max : float
        The bounds on the thrust u1, u1_min < u1_max.
    u2_max : float
        The bound on |u2|, > 0.
    noise : float
        The measurement noise σ on every state, >= 0.
    delay : float
        The input delay τ, >= 0.
    noise_seed : int
        The seed of the noise.
    options : tuple
        The other simulation options, (flat keyword, value) pairs passed to every simulate of the
        sweep (``sweep(..., integration=pvtol.Integration(rtol=1e-10))`` puts rtol here).
    """

    eps: float = 0.0
    gravity: float = 1.0
    g_nominal: float = 1.0
    hold: float | None = None
    u1_min: float = -math.inf
    u1_max: float = math.inf
    u2_max: float = math.inf
    noise: float = 0.0
    delay: float = 0.0
    noise_seed: int = 0
    #: the other simulation options, (flat keyword, value) pairs passed to every simulate of the
    #: sweep (``sweep(..., integration=pvtol.Integration(rtol=1e-10))`` puts rtol here)
    options: tuple = ()

    def with_value(self, param: str, value: float) -> Setup:
        """This setup with one field set to a value.

        Parameters
        ----------
        param : str
            The field (a name of `PARAMS`).
        value : float
            Its value.

        Returns
        -------
        Setup
            The new setup (not checked).
        """
        return replace(self, **{param: float(value)})

    def effective_hold(self) -> float:
        if self.hold is not None:
            return float(self.hold)
        return DEFAULT_SAMPLED_HOLD if (self.noise > 0 or self.delay > 0) else 0.0

    def check(self, where: str = "setup") -> Setup:
        """This setup, each field checked.

        Parameters
        ----------
        where : str
            What names the setup in messages.

        Returns
        -------
        Setup
            This setup.

        Raises
        ------
        PvtolInputError
            For a field that is not finite (the bounds may be infinite) or out of range, noise or delay
            without a sampled controller, or u1_min not below u1_max.
        """
        for name in ("eps", "gravity", "g_nominal", "noise", "delay"):
            finite_float(f"{where} {name}", getattr(self, name))
        for name in ("u1_min", "u1_max", "u2_max"):
            real_float(f"{where} {name}", getattr(self, name))
        if self.hold is not None:
            finite_float(f"{where} hold", self.hold)
        whole_number(f"{where} noise_seed", self.noise_seed)
        if self.gravity <= 0 or self.g_nominal <= 0:
            raise PvtolInputError(f"{where}: gravity and g_nominal must be > 0, got {self.gravity}, {self.g_nominal}")
        if self.noise < 0 or self.delay < 0:
            raise PvtolInputError(f"{where}: noise and delay must be >= 0, got {self.noise}, {self.delay}")
        hold, lo, hi, u2 = (label(k) for k in ("hold", "u1_min", "u1_max", "u2_max"))
        if self.hold is not None and self.hold < 0:
            raise PvtolInputError(f"{where}: {hold} must be >= 0, got {self.hold}")
        if (self.noise > 0 or self.delay > 0) and self.effective_hold() == 0:
            raise PvtolInputError(
                f"{where}: noise and delay need a sampled controller: give {hold} > 0 (e.g. {DEFAULT_SAMPLED_HOLD})"
            )
        if not self.u1_min < self.u1_max:
            raise PvtolInputError(f"{where}: need {lo} < {hi}, got {lo} = {self.u1_min}, {hi} = {self.u1_max}")
        if not self.u2_max > 0:
            raise PvtolInputError(f"{where}: {u2} must be > 0, got {self.u2_max}")
        return self

    def ball(self, converge_tol: float, settle_tol: float) -> tuple[float, float]:
        """(converge_tol, settle_tol) widened to NOISE_BALL σ under measurement noise.

        Parameters
        ----------
        converge_tol, settle_tol : float
            The tolerances without noise.

        Returns
        -------
        tuple of float
            The widened (converge_tol, settle_tol).
        """
        return max(converge_tol, NOISE_BALL * self.noise), max(settle_tol, NOISE_BALL * self.noise)

    def equilibrium(self, controller) -> np.ndarray | None:
        """The closed loop's rest state when plant and model gravity differ (None when they agree).

        The paper's law has no integral action: with plant g and model g_n, ÿ = r2 − (g − g_n), so
        the aircraft comes to rest at y = y* − (g − g_n)/b_y (x = x*, θ = 0): a steady altitude
        error. Convergence is then judged against that state.

        Parameters
        ----------
        controller : str or Controller
            The controller (a registered name or an instance).

        Returns
        -------
        numpy.ndarray or None
            The rest state, (6,), or None.

        Raises
        ------
        PvtolInputError
            Under a gravity mismatch, for a controller other than the paper's law.
        """
        if self.gravity == self.g_nominal:
            return None
        from ..controllers import PaperController

        ctrl = controller_for(controller, self.g_nominal)
        if not isinstance(ctrl, PaperController):
            raise PvtolInputError(
                f"gravity mismatch: the rest state of controller {ctrl.name!r} is not known here; "
                "only the paper law's is"
            )
        eq = ctrl.reference_state.copy()
        eq[1] -= (self.gravity - self.g_nominal) / ctrl.gains.y[1]
        return eq

    def simulate_kwargs(self, controller: str, *, converge_tol: float, settle_tol: float) -> dict:
        """Keyword arguments of `pvtol.simulate` for this setup (x0 and t_final apart).

        Under gravity mismatch there is no early stop (the simulator measures the distance to the
        controller's target, not to the offset rest state): see `sweep_job`.

        Parameters
        ----------
        controller : str
            The controller's name.
        converge_tol, settle_tol : float
            The tolerances without noise (widened by `Setup.ball`).

        Returns
        -------
        dict
            The keyword arguments.
        """
        ctrl = controller_for(controller, self.g_nominal)
        conv, settle = self.ball(converge_tol, settle_tol)
        kw = {
            "eps": self.eps,
            "gravity": self.gravity,
            "controller": ctrl,
            "hold": self.effective_hold(),
            "converge_tol": None if self.gravity != self.g_nominal else conv,
            "settle_tol": settle,
        }
        if self.u1_min > -math.inf or self.u1_max < math.inf or self.u2_max < math.inf:
            kw["u_min"] = (self.u1_min, -self.u2_max)
            kw["u_max"] = (self.u1_max, self.u2_max)
        if self.noise > 0:
            kw.update(noise=self.noise, noise_seed=int(self.noise_seed))
        if self.delay > 0:
            kw["delay"] = self.delay
        kw.update(self.options)
        return kw

    def to_dict(self) -> dict:
        d = asdict(self)
        d["hold"] = self.effective_hold()
        options = d.pop("options")
        if options:  # recorded only when given: the settings of a sweep without them stay as they are
            d["options"] = {k: list(v) if isinstance(v, tuple) else v for k, v in options}
        return d


#: the simulation options a sweep sets itself (from its Setup and its own arguments), refused as options
SETUP_FIXED = {
    "eps": "setup.eps",
    "gravity": "setup.gravity",
    "hold": "setup.hold",
    "noise": "setup.noise",
    "delay": "setup.delay",
    "noise_seed": "setup.noise_seed",
    "u_min": "setup.u1_min, setup.u2_max",
    "u_max": "setup.u1_max, setup.u2_max",
    "converge_tol": "converge_tol=",
    "settle_tol": "settle_tol=",
    "t_eval": "the final time",
}


def with_options(setup: Setup, func: str, groups: dict, flat: dict) -> Setup:
    """setup with the simulation options of groups and flat (``pvtol.simulation.options``) in
    its ``options``, each checked by its group. Raises PvtolInputError for an invalid option or
    one the sweep sets itself."""
    _, extra = analysis_options(func, groups, flat, defaults={}, fixed=SETUP_FIXED)
    if not extra:
        return setup
    merged = {**dict(setup.options), **{k: tuple(v) if isinstance(v, list) else v for k, v in extra.items()}}
    return replace(setup, options=tuple(sorted(merged.items())))


def controller_for(name, g_nominal: float = 1.0):
    """The controller by name, with its nominal model's gravity set to g_nominal (if not 1).

    Parameters
    ----------
    name : str or Controller
        The controller (a registered name or an instance).
    g_nominal : float
        The gravity of its nominal model.

    Returns
    -------
    Controller
        The controller.

    Raises
    ------
    PvtolInputError
        If g_nominal is not 1 and the controller takes no nominal model.
    """
    if g_nominal == 1.0:
        return _make_controller(name)
    try:
        return _make_controller(name, model=Params(gravity=g_nominal))
    except PvtolInputError as exc:
        raise PvtolInputError(f"g_nominal: controller {name!r} does not take a nominal model ({exc})") from None


def grid_values(start: float, stop: float, step: float) -> np.ndarray:
    """start, start + step, …, up to stop (included when it falls on the grid, to rounding).

    Parameters
    ----------
    start, stop : float
        The grid's ends, start <= stop.
    step : float
        The spacing, > 0.

    Returns
    -------
    numpy.ndarray
        The values, at most `MAX_VALUES`.

    Raises
    ------
    PvtolInputError
        For a value that is not finite, stop below start, a step that is not > 0, or too many values.
    """
    start = finite_float("--from", start)
    stop = finite_float("--to", stop)
    step = finite_float("--step", step, positive=True)
    if stop < start:
        raise PvtolInputError(f"--to = {stop} is below --from = {start}; give --from <= --to")
    count = (stop - start) / step * (1 + 1e-12) + 1e-9  # may be inf: a span of 2e308, a step of 1e-300
    if not count < MAX_VALUES:
        raise PvtolInputError(
            f"--from {start} --to {stop} --step {step} gives {count + 1:.4g} values; at most "
            f"{MAX_VALUES}: use a larger --step"
        )
    n = math.floor(count) + 1
    v = start + step * np.arange(n)
    if abs(v[-1] - stop) <= 1e-9 * max(1.0, abs(stop)):
        v[-1] = stop
    return v


def check_values(param: str, values, setup: Setup) -> np.ndarray:
    """Validate the sweep grid against the parameter's range and the fixed setup.

    Parameters
    ----------
    param : str
        The swept parameter (a name of `PARAMS`).
    values : array_like
        The grid, 1-D, strictly increasing, at most `MAX_VALUES`.
    setup : Setup
        The rest of the closed loop.

    Returns
    -------
    numpy.ndarray
        The values.

    Raises
    ------
    PvtolInputError
        For an unknown parameter, an empty, unordered or too long grid, or a value out of the
        parameter's range or invalid with the setup.
    """
    spec = _param(param)
    v = finite_array("values", values, ndim=(1,))
    if v.size == 0:
        raise PvtolInputError("values: the sweep grid is empty")
    if v.size > MAX_VALUES:
        raise PvtolInputError(f"values: {v.size} values; at most {MAX_VALUES}: use a coarser grid")
    if np.any(np.diff(v) <= 0):
        raise PvtolInputError(f"values must be strictly increasing (distinct, in order), got {v.tolist()[:8]}")
    bad = v < spec.lower if spec.closed else v <= spec.lower
    if np.any(bad):
        op = ">=" if spec.closed else ">"
        raise PvtolInputError(f"{param} must be {op} {spec.lower:g}, got {v[bad][0]:g}: move --from")
    for x in (v[0], v[-1]):
        try:
            setup.with_value(param, x).check(where=f"{param} = {x:g}")
        except PvtolInputError as exc:
            raise PvtolInputError(f"{exc}; change --from/--to or the fixed options") from None
    return v


def sobol_states(n: int, box=DEFAULT_BOX, seed: int = DEFAULT_SEED) -> np.ndarray:
    """n scrambled-Sobol initial states of a sweep: ``pvtol.analysis.sampling.sobol_states`` (the
    first n points of scipy.stats.qmc.Sobol with this seed, scaled to the box).

    Parameters
    ----------
    n : int
        Number of states, 0 … 2**30 (a prefix: n need not be a power of 2).
    box : array_like (6, 2), dict or Box
        The box, one (lo, hi) pair per state, lo <= hi (default DEFAULT_BOX).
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
    n = whole_number("n_sample", n, most=MAX_POINTS)
    seed = whole_number("seed", seed)
    return _sampling.sobol_states(n, _sampling.as_box(box, option="box"), seed)


# ---------------------------------------------------------------- one job


#: output spacing used to judge convergence to an offset rest state (gravity mismatch)
REST_DT = 0.05


def _run(x0, t_final, kw, equilibrium=None, converge_tol=DEFAULT_CONVERGE_TOL, settle_tol=DEFAULT_SETTLE_TOL):
    """simulate + per-trajectory metrics + outcome code. With an offset rest state (shape (6,), or
    (N, 6): one per trajectory): outcome and settling time from the distance to it on a REST_DT
    output grid (converged = finished within converge_tol of it at t_final). A sampled run takes
    a step per sample at least: max_steps leaves room for t_final / hold of them, so that the step
    limit, not the closed loop, never decides a small hold's outcome."""
    if kw.get("hold", 0) > 0:
        kw = {**kw, "max_steps": SIM_DEFAULTS["max_steps"] + math.ceil(t_final / kw["hold"])}
    if equilibrium is None:
        res = simulate(x0, t_final, t_eval=[t_final], **kw)
        out = trajectory_metrics(res)
        out["outcome"] = classify(out["status"])
        return out
    grid = np.linspace(0.0, t_final, max(2, round(t_final / REST_DT) + 1))
    res = simulate(x0, t_final, t_eval=grid, **kw)
    out = trajectory_metrics(res)
    eq = np.asarray(equilibrium, dtype=float)
    eq = eq[:, None, :] if eq.ndim == 2 else eq
    d = np.linalg.norm(np.atleast_3d(res.states_all)[..., :N_STATES] - eq, axis=-1)  # (N, M)
    out["final_norm"] = d[:, -1]
    codes = classify(out["status"])
    codes[(out["status"] == Status.FINISHED) & (d[:, -1] < converge_tol)] = 0
    out["outcome"] = codes
    settle = np.full(len(d), np.nan)
    for i, row in enumerate(d):
        if np.isfinite(row[-1]) and row[-1] < settle_tol:
            above = np.flatnonzero(~(row < settle_tol))
            settle[i] = grid[above[-1] + 1] if above.size else 0.0
    out["settling_time"] = settle
    return out


def sweep_job(payload: dict) -> dict[str, np.ndarray]:
    """One chunk: simulate rows of one parameter value; metrics, outcome, the value's index, rows.

    Parameters
    ----------
    payload : dict
        "x0", "t_final", "kwargs" (of simulate), "value_index", "first_row", and optionally
        "equilibrium", "converge_tol" and "settle_tol".

    Returns
    -------
    dict of str to numpy.ndarray
        The trajectory metrics, "outcome", "value_index" and "row", one row per trajectory.
    """
    out = _run(
        payload["x0"],
        payload["t_final"],
        payload["kwargs"],
        payload.get("equilibrium"),
        payload.get("converge_tol", DEFAULT_CONVERGE_TOL),
        payload.get("settle_tol", DEFAULT_SETTLE_TOL),
    )
    n = len(out["status"])
    out["value_index"] = np.full(n, payload["value_index"], dtype=np.int64)
    out["row"] = np.arange(payload["first_row"], payload["first_row"] + n, dtype=np.int64)
    return out


def _job_identity(payload: dict, arrays: dict) -> str | None:
    """Why arrays are not sweep_job(payload)'s result, by its identity columns (run_chunks' check)."""
    n = len(payload["x0"])
    if not np.array_equal(arrays.get("value_index"), np.full(n, payload["value_index"])):
        return f"its value_index is not {payload['value_index']} on every row"
    if not np.array_equal(arrays.get("row"), np.arange(payload["first_row"], payload["first_row"] + n)):
        return f"its rows are not {payload['first_row']}..{payload['first_row'] + n - 1}"
    return None


# ---------------------------------------------------------------- the sweep


@dataclass(frozen=True)
class SweepResult:
    """What `sweep` found: per value the example's and the sample's results, and the edges.

    Parameters
    ----------
    param : str
        The swept parameter.
    values : numpy.ndarray
        The grid.
    settings : dict
        The settings that fingerprint the run.
    example : dict
        Per value: the example's outcome code, settling time, peaks (arrays).
    sample : dict
        Per value: the sample's outcome fractions, percentiles, peaks (arrays).
    edges : dict
        The example's edges (`pvtol.analysis.edges.find_edges`).
    trajectories : dict
        Per trajectory: the raw chunks, concatenated.
    """

    param: str
    values: np.ndarray
    settings: dict
    example: dict  # per value: outcome code, settling time, peaks (arrays)
    sample: dict  # per value: fractions, percentiles, peaks (arrays)
    edges: dict
    trajectories: dict = field(default_factory=dict)  # per trajectory (the raw chunks, concatenated)

    def arrays(self) -> dict[str, np.ndarray]:
        out = {"values": self.values}
        out.update({f"example_{k}": v for k, v in self.example.items()})
        out.update({f"sample_{k}": v for k, v in self.sample.items()})
        out.update({f"trajectory_{k}": v for k, v in self.trajectories.items()})
        return out

    def to_dict(self) -> dict:
        rows = []
        for i, v in enumerate(self.values):
            row = {"value": float(v), "example_outcome": OUTCOMES[int(self.example["outcome"][i])]}
            row.update({f"example_{k}": float(a[i]) for k, a in self.example.items() if k != "outcome"})
            row.update({k: float(a[i]) for k, a in self.sample.items()})
            rows.append(row)
        return {
            "param": self.param,
            "meaning": PARAMS[self.param].meaning,
            "nominal": PARAMS[self.param].nominal,
            "settings": self.settings,
            "edges": self.edges,
            "values": rows,
        }

    def edge_text(self, max_windows: int | None = 3) -> str:
        """Both edges in one line (see `pvtol.analysis.edges.side_text`).

        Parameters
        ----------
        max_windows : int or None
            Most re-converging windows listed of each kind (None: every one).

        Returns
        -------
        str
        """
        from .edges import side_text

        parts = [side_text(side, self.edges[side], max_windows) for side in ("lower", "upper") if self.edges.get(side)]
        return "; ".join(parts) if parts else "the example converges at no grid value"

    def edges_markdown(self) -> str:
        """The edges as a markdown list, every re-converging window listed.

        Returns
        -------
        str
        """
        from .edges import side_text

        lines = [f"- {side_text(side, self.edges[side], None)}" for side in ("lower", "upper") if self.edges.get(side)]
        return "\n".join(lines) if lines else "- the example converges at no grid value"

    def report(self, *, step: float | None = None, controller: str | None = None, figures=("sweep.png",)):
        """The sweep's report (``pvtol.analysis.report.Report``; ``.to_markdown()`` renders report.md):
        the edges, the table, the figures.

        Parameters
        ----------
        step : float, optional
            The grid's step as given (default: the spacing of the first two values).
        controller : str, optional
            The controller's name as given (default: the name in the settings).
        figures : sequence of str
            File names of figures the results show.

        Returns
        -------
        Report
        """
        from .. import __version__
        from .edges import EDGE_METHOD
        from .report import METRICS, UNITS, Report
        from .report import OUTCOMES as OUTCOME_WORDS

        st, values = self.settings, self.values
        if step is None:
            step = float(values[1] - values[0]) if len(values) > 1 else 0.0
        controller = st["controller"].get("name") if controller is None else controller
        meaning = PARAMS[self.param].meaning
        dense_step, tol = self.edges["dense_step"], self.edges["tol"]
        settings = [
            f"swept: {self.param} ({meaning}), {len(values)} values from {values[0]:g} to "
            f"{values[-1]:g}, step {step:g}",
            f"fixed: {st['setup']}",
            f"controller {controller}; example x0 = {tuple(st['x0'])}; {st['n_sample']} Sobol initial states "
            f"per value (seed {st['seed']})",
            f"horizon t_final = {st['t_final']:g}; converged = ||state|| < "
            f"{st['converge_tol']:g}; dense step {dense_step:g}, edge tolerance {tol:g}",
        ]
        results = (
            f"Paper's example, edges ({EDGE_METHOD.format(dense_step=dense_step, tol=tol)}):\n\n"
            f"{self.edges_markdown()}\n\n{self.to_markdown()}"
            + "".join(f"\n\n![{f.rsplit('.', 1)[0]}]({f})" for f in figures)
        )
        return Report(
            f"Sweep of {self.param} (pvtol {__version__})",
            settings,
            results,
            {**REPORT_DEFINITIONS, **OUTCOME_WORDS, **METRICS},
            {**UNITS, "value": meaning},
            source="pvtol.analysis.sweep.sweep",
        )

    def summary_text(self) -> str:
        """What the command line prints: the grid and sample sizes, then both edges in one line.

        Returns
        -------
        str
        """
        return (
            f"sweep {self.param} over {len(self.values)} values, example + {self.settings['n_sample']} Sobol "
            f"states each\nexample's edges: {self.edge_text()}"
        )

    def to_markdown(self) -> str:
        """The per-value table: the example's outcome and metrics, the sample's statistics.

        Returns
        -------
        str
        """
        head = (
            "| " + self.param + " | example | t_settle | peak \\|u1\\| | min u1 | peak \\|u2\\| | converged | "
            "median t_settle | p95 t_settle | max peak \\|u1\\| | min u1 | max peak \\|u2\\| |"
        )
        lines = [head, "|" + "---:|" * 12]
        e, s = self.example, self.sample
        for i, v in enumerate(self.values):
            lines.append(
                f"| {v:g} | {OUTCOMES[int(e['outcome'][i])]} | {e['settling_time'][i]:.3f} | "
                f"{e['peak_u1'][i]:.4g} | {e['min_u1'][i]:.4g} | {e['peak_u2'][i]:.4g} | "
                f"{s['converged_fraction'][i]:.3f} | {s['settling_median'][i]:.3f} | "
                f"{s['settling_p95'][i]:.3f} | {s['peak_u1_max'][i]:.4g} | {s['min_u1_min'][i]:.4g} | "
                f"{s['peak_u2_max'][i]:.4g} |"
            )
        return "\n".join(lines)


#: the words of a sweep report
REPORT_DEFINITIONS = {
    "value": "the swept parameter's value of the row",
    "example_outcome, example_*": "the paper's example (or --x0) at that value: its outcome and metrics",
    "converged_fraction": "the share of the Sobol sample that converged",
    "settling_median, settling_p95": "median / 95th percentile settling time of the converged sample states",
    "edge": "the first value, going outward from the nominal, where the example fails: grid failure, dense check "
    "of every value between at --dense-step, bisection to --edge-tol",
    "windows": "values beyond the edge where the example converges again",
}

#: per-trajectory arrays a SweepResult keeps (and sweep.npz holds, prefixed "trajectory_")
TRAJECTORY_KEYS = (
    "value_index",
    "row",
    "status",
    "outcome",
    "settling_time",
    "peak_u1",
    "min_u1",
    "peak_u2",
    "max_abs_theta",
    "final_norm",
)


def _nan_stat(fn, a):
    a = a[np.isfinite(a)]
    return float(fn(a)) if a.size else math.nan


def sweep(
    param: str,
    values,
    *,
    setup: Setup = Setup(),
    controller="paper",
    x0=PAPER_X0,
    n_sample: int = DEFAULT_N_SAMPLE,
    box=DEFAULT_BOX,
    seed: int = DEFAULT_SEED,
    t_final: float = DEFAULT_T_FINAL,
    converge_tol: float = DEFAULT_CONVERGE_TOL,
    settle_tol: float = DEFAULT_SETTLE_TOL,
    edge_tol: float = DEFAULT_EDGE_TOL,
    dense_step: float | None = None,
    chunk_size: int = 512,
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
) -> SweepResult:
    """Sweep ``param`` over ``values``, the rest of the closed loop at ``setup``.

    The run is a list of chunks (at most chunk_size trajectories, one parameter value each), saved
    in ``folder`` as they finish and resumable. Then the edges (module docstring): a dense check at
    resolution dense_step and bisection to edge_tol; neither is part of the chunks.

    Parameters
    ----------
    param : str
        The swept parameter (a name of `PARAMS`).
    values : array_like
        The grid, strictly increasing.
    setup : Setup
        The rest of the closed loop.
    controller : str or Controller
        The controller (a registered name or an instance).
    x0 : array_like
        The example's initial state (default: the paper's).
    n_sample : int
        Sobol initial states in ``box`` per value (0: the example only).
    box : array_like (6, 2), dict or Box
        The box of the Sobol states.
    seed : int
        The seed of the Sobol scrambling.
    t_final : float
        The horizon.
    converge_tol, settle_tol : float
        The convergence and settling tolerances (widened under noise, see `Setup.ball`).
    edge_tol : float
        The bisection tolerance of the edges.
    dense_step : float, optional
        The resolution of the edges' dense check (default: the grid's mean spacing /
        `DENSE_PER_STEP`).
    chunk_size : int
        Most trajectories per chunk.
    folder : path-like, optional
        The results folder the chunks are saved in.
    resume : bool
        Resume the run saved in ``folder``.
    progress : bool
        Show a progress bar.
    scheduler : str, optional
        A Dask scheduler's address to run the jobs on.
    plant, integration, sampling, limits, outcomes : optional
        The simulation's option groups, as in ``pvtol.simulate``: every simulation of the sweep uses
        them (``Setup.options``). The fields the sweep sets itself (those of `Setup`, converge_tol
        and settle_tol, the output times) are refused there.
    **options
        The groups' fields as flat keywords (``rtol=1e-10``, ``drag=0.1``), with the same exceptions.

    Returns
    -------
    SweepResult
        The sweep.

    Raises
    ------
    PvtolInputError
        For an invalid argument or option.
    """
    spec = _param(param)
    if not isinstance(setup, Setup):
        raise PvtolInputError(f"setup must be a pvtol.analysis.sweep.Setup, got {type(setup).__name__}")
    setup = with_options(
        setup,
        "sweep",
        {"plant": plant, "integration": integration, "sampling": sampling, "limits": limits, "outcomes": outcomes},
        options,
    )
    if spec.needs_hold and setup.hold is None:  # one sampling period for every value, 0 included
        setup = replace(setup, hold=DEFAULT_SAMPLED_HOLD)
    setup = setup.check()
    values = check_values(param, values, setup)
    n_sample = whole_number("n_sample", n_sample)
    chunk_size = whole_number("chunk_size", chunk_size, least=1)
    # per trajectory and value: the job's states and the TRAJECTORY_KEYS, kept and concatenated
    check_memory(
        f"{len(values)} values x {n_sample + 1} initial states",
        8.0 * 4 * len(values) * (n_sample + 1) * (N_STATES + len(TRAJECTORY_KEYS) + 8),
        f"use fewer values or a smaller {label('n_sample')}",
    )
    x0 = finite_array("x0", x0, last=N_STATES, ndim=(1,))
    t_final = finite_float("t_final", t_final, positive=True)
    converge_tol = finite_float("converge_tol", converge_tol, positive=True)
    settle_tol = finite_float("settle_tol", settle_tol, positive=True)
    edge_tol = finite_float("edge_tol", edge_tol, positive=True)
    from .edges import dense_step_for, find_edges

    dense_step = dense_step_for(values, dense_step)
    ctrl = _make_controller(controller)
    why = ctrl.domain_error(x0[None])
    if why:
        raise PvtolInputError(f"x0: {why}")
    X = np.vstack([x0[None], sobol_states(int(n_sample), box, seed)])
    jobs = []
    for i, v in enumerate(values):
        sv = setup.with_value(param, v)
        kw = sv.simulate_kwargs(controller, converge_tol=converge_tol, settle_tol=settle_tol)
        conv, settle = sv.ball(converge_tol, settle_tol)
        eq = sv.equilibrium(controller)
        for k, part in enumerate(chunked(X, chunk_size)):
            jobs.append(
                {
                    "value_index": i,
                    "first_row": k * chunk_size,
                    "x0": part,
                    "t_final": t_final,
                    "kwargs": kw,
                    "equilibrium": eq,
                    "converge_tol": conv,
                    "settle_tol": settle,
                }
            )
    settings = {
        "param": param,
        "values": values.tolist(),
        "setup": setup.to_dict(),
        "controller": ctrl.to_dict(),
        "x0": x0.tolist(),
        "n_sample": int(n_sample),
        "box": np.asarray(box, float).tolist(),
        "seed": int(seed),
        "t_final": t_final,
        "converge_tol": converge_tol,
        "settle_tol": settle_tol,
        "chunk_size": int(chunk_size),
        "noise_ball": NOISE_BALL,
    }
    raw = run_chunks(
        sweep_job,
        jobs,
        folder=folder,
        settings=settings,
        resume=resume,
        progress=progress,
        scheduler=scheduler,
        desc=f"sweep {param}",
        rows=x0_rows,
        check=_job_identity,
    )
    codes = raw["outcome"]
    nv = len(values)
    ex_rows = raw["row"] == 0
    ex = {k: np.full(nv, np.nan) for k in ("settling_time", "peak_u1", "min_u1", "peak_u2", "max_abs_theta", "t_end")}
    ex["outcome"] = np.full(nv, 3, dtype=np.int64)
    for j in np.flatnonzero(ex_rows):
        i = raw["value_index"][j]
        ex["outcome"][i] = codes[j]
        for k in ("settling_time", "peak_u1", "min_u1", "peak_u2", "max_abs_theta", "t_end"):
            ex[k][i] = raw[k][j]
    smp = {
        k: np.full(nv, np.nan)
        for k in (
            "converged_fraction",
            "diverged_fraction",
            "left_domain_fraction",
            "undecided_fraction",
            "settling_median",
            "settling_p95",
            "peak_u1_median",
            "peak_u1_max",
            "min_u1_min",
            "peak_u2_median",
            "peak_u2_max",
        )
    }
    for i in range(nv):
        m = (raw["value_index"] == i) & ~ex_rows
        if not np.any(m):
            continue
        c = codes[m]
        for k, name_ in enumerate(OUTCOMES):
            smp[f"{name_}_fraction"][i] = float(np.mean(c == k))
        st = raw["settling_time"][m][c == 0]
        smp["settling_median"][i] = _nan_stat(np.median, st)
        smp["settling_p95"][i] = _nan_stat(lambda a: np.percentile(a, 95), st)
        smp["peak_u1_median"][i] = _nan_stat(np.median, raw["peak_u1"][m])
        smp["peak_u1_max"][i] = _nan_stat(np.max, raw["peak_u1"][m])
        smp["min_u1_min"][i] = _nan_stat(np.min, raw["min_u1"][m])
        smp["peak_u2_median"][i] = _nan_stat(np.median, raw["peak_u2"][m])
        smp["peak_u2_max"][i] = _nan_stat(np.max, raw["peak_u2"][m])
    example_kw = dict(
        controller=controller, x0=tuple(x0), t_final=t_final, converge_tol=converge_tol, settle_tol=settle_tol
    )
    edges = find_edges(param, values, ex["outcome"], setup, edge_tol, dense_step, example_kw, progress)
    return SweepResult(
        param=param,
        values=values,
        settings=settings,
        example=ex,
        sample=smp,
        edges=edges,
        trajectories={k: raw[k] for k in TRAJECTORY_KEYS},
    )


# ---------------------------------------------------------------- what a real aircraft adds


def thrust_floor(*, setup: Setup = Setup(), x0=PAPER_X0, t_final: float = DEFAULT_T_FINAL, controller="paper") -> dict:
    """The paper's example with thrust u1 >= 0 (u_min = (0, −inf)) against the unbounded one.

    Parameters
    ----------
    setup : Setup
        The rest of the closed loop.
    x0 : array_like
        The initial state.
    t_final : float
        The horizon.
    controller : str or Controller
        The controller.

    Returns
    -------
    dict
        "unbounded" and "u1>=0": each the outcome, t_end, settling time, thrust and torque peaks,
        max |θ| and its margin to π/2, min y and peak |x|.
    """
    out = {}
    for case, s in (("unbounded", setup), ("u1>=0", replace(setup, u1_min=0.0))):
        kw = s.simulate_kwargs(controller, converge_tol=DEFAULT_CONVERGE_TOL, settle_tol=DEFAULT_SETTLE_TOL)
        res = simulate(x0, t_final, t_eval=np.linspace(0, t_final, 401), **kw)
        y = res.states[:, 1]
        out[case] = {
            "outcome": OUTCOMES[int(classify(np.atleast_1d(res.status))[0])],
            "t_end": float(res.t_end),
            "settling_time": float(res.settling_time),
            "min_u1": float(res.min_u1),
            "peak_u1": float(res.peak_u1),
            "peak_u2": float(res.peak_u2),
            "max_abs_theta": float(res.max_abs_theta),
            "theta_margin_to_pi_over_2": float(math.pi / 2 - res.max_abs_theta),
            "min_y": float(np.nanmin(y)),
            "peak_abs_x": float(np.nanmax(np.abs(res.states[:, 0]))),
        }
    return out


def limits_map(
    u1_max_values,
    u2_max_values,
    *,
    u1_min: float = 0.0,
    setup: Setup = Setup(),
    x0=PAPER_X0,
    t_final: float = DEFAULT_T_FINAL,
    controller="paper",
) -> dict:
    """Outcome of the paper's example for thrust in [u1_min, u1_max] and |u2| <= u2_max, on a grid.

    Parameters
    ----------
    u1_max_values : array_like
        The thrust's upper bounds, 1-D.
    u2_max_values : array_like
        The bounds on |u2|, 1-D.
    u1_min : float
        The thrust's lower bound.
    setup : Setup
        The rest of the closed loop.
    x0 : array_like
        The initial state.
    t_final : float
        The horizon.
    controller : str or Controller
        The controller.

    Returns
    -------
    dict
        "u1_min", "u1_max", "u2_max" (the grid), "outcome" (codes, (len(u2), len(u1))) and
        "outcomes" (the codes' names).

    Raises
    ------
    PvtolInputError
        For values that are not finite or a setup they make invalid.
    """
    a = finite_array("u1_max_values", u1_max_values, ndim=(1,))
    b = finite_array("u2_max_values", u2_max_values, ndim=(1,))
    codes = np.zeros((b.size, a.size), dtype=np.int64)
    for j, u2 in enumerate(b):
        kws = [
            replace(setup, u1_min=u1_min, u1_max=float(u1), u2_max=float(u2))
            .check()
            .simulate_kwargs(controller, converge_tol=DEFAULT_CONVERGE_TOL, settle_tol=DEFAULT_SETTLE_TOL)
            for u1 in a
        ]
        for i, kw in enumerate(kws):
            res = simulate(x0, t_final, t_eval=[t_final], **kw)
            codes[j, i] = classify(np.atleast_1d(res.status))[0]
    return {"u1_min": u1_min, "u1_max": a, "u2_max": b, "outcome": codes, "outcomes": OUTCOMES}


#: the edge finding lives in pvtol.analysis.edges (which imports this module); its names are
#: importable from here as well
_EDGE_NAMES = frozenset(
    {
        "BATCHED",
        "DENSE_BATCH",
        "EDGE_METHOD",
        "dense_step_for",
        "edge_side",
        "example_edge",
        "example_outcome",
        "example_outcomes",
        "find_edges",
        "largest_hold",
        "refine_edge",
        "side_text",
    }
)


def __getattr__(name: str):
    if name in _EDGE_NAMES:
        from . import edges

        return getattr(edges, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "PARAMS",
    "Setup",
    "SweepResult",
    "sweep",
    "sweep_job",
    "grid_values",
    "check_values",
    "sobol_states",
    "thrust_floor",
    "limits_map",
    "controller_for",
    "DEFAULT_BOX",
    "DEFAULT_SAMPLED_HOLD",
    "NOISE_BALL",
]
