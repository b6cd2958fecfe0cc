"""Theorem 1 of the paper at scale: every state with |θ(0)| < π/2 converges (ε = 0).

Fantoni, Lozano & Castillo (2002), Theorem 1: with ε = 0, the law (8), (17) drives the PVTOL to
the origin from every initial state with |θ(0)| < π/2. :func:`run_theorem` tests this on N
initial states drawn by a scrambled, seeded Sobol sequence in a box (:data:`DEFAULT_BOX`):

- each trajectory is simulated with ε = 0 and classified (:func:`pvtol.analysis.runner.classify`):
  *converged* (‖state‖ < converge_tol: simulate's early stop), *diverged* (‖state‖ above
  diverge_bound or not finite), *left_domain* (|θ| reached π/2, where the law is undefined),
  *undecided* (neither by the horizon or the step limit);
- every trajectory that is not converged is run again at a much tighter tolerance, a longer
  horizon and a higher divergence bound (:data:`RECHECK`); a diverged / left-domain outcome that survives the re-check is a
  counterexample to Theorem 1;
- peaks of |u1|, |u2| and the settling time, their percentiles, and how the peaks grow as θ0
  approaches the edge π/2 (:func:`peak_growth`: a table over log-spaced bins of δ = π/2 − |θ0|
  and fitted log-log slopes);
- an independent check (:func:`ltv_check`, section 4 of the paper): with ε = 0, y and ν1 are in
  closed form, and x obeys the linear time-varying equation
  ẍ = r1 (1 + r2/g) − ν1 (g + r2), r1 = −a_x ẋ − b_x (x − x*), r2(t) = −a_y ẏ − b_y (y − y*);
  that 2-state system is integrated by scipy (DOP853, rtol = atol = 1e-12) and compared with the
  full simulation in x, ẋ, y and θ (tan θ = ν1 − r1/g) at a few times.

**The default box** (:data:`DEFAULT_BOX`): x, y ∈ [−10, 10], ẋ, ẏ, θ̇ ∈ [−5, 5], and
|θ| ≤ π/2 − 1e-3. The margin: the law is singular at |θ| = π/2 (u1 = (g + r2)/cos θ), and the
transients grow like δ^−2 (u1, x) and δ^−4 (u2) (see :func:`peak_growth`): in the default run,
for δ in [1e-3, 3.2e-3) the median peak |u1| is ~3e5 and the worst 2e11, |x| reaches 6e10 and
|u2| 4e20, so a smaller margin only measures the blow-up further, at rising cost and falling
accuracy of double precision (cos θ near π/2 carries the rounding of θ), while 1e-3 leaves three
decades of δ for the growth table. Any box may be given (``box=``, CLI ``--box``), with |θ| < π/2 strictly.

**The default run** (:data:`DEFAULTS`): 1,000,000 states, 60 s horizon, converge_tol 1e-3 (the
origin is locally exponentially stable, so a trajectory inside that ball stays converged),
dop853 at the package's rtol 1e-8, atol 1e-10 (the independent check measures the accuracy
this buys: at 1e-7 the worst state of the check disagreed by 1e-4 relative in θ, at 1e-8 by
6e-6, at 1e-10 by 1e-7), diverge_bound 1e12 (legitimate transients from near the edge reach
~1e11 in x and ẋ, far above simulate's default 1e6; a larger box edge may need a larger bound), chunks of 20,000 trajectories (50 chunks, a few
seconds each, so an interrupted run loses little).

**Runs larger than memory** (:mod:`pvtol.analysis._stream`): the Sobol sample is drawn chunk by
chunk when each job is made (:class:`SobolJobs`; the same numbers as :func:`sobol_states`, so
the results do not depend on the chunk size), and each chunk's results go, as they arrive, into
per-state columns: memory maps in a scratch folder of the results folder when there is one
(removed when the run ends; :class:`TheoremResult`'s arrays are then those maps), arrays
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

from .._validate import PvtolInputError, check_memory, finite_float, items, label, number_text, whole_number
from ..controllers import PaperController
from ..integrators import kernel as K
from ..model import N_INPUTS, N_STATES, STATE_NAMES
from ..simulation import Simulator, simulate
from ..simulation.options import analysis_options
from . import _stream
from . import closed_form as _cf
from ._sobol import MAX_POINTS, scrambled_sobol
from .runner import OUTCOMES, classify, run_chunks, x0_rows
from .store import owned_folder

HALF_PI = math.pi / 2
#: distance of the default box's θ range from the law's singularity at ±π/2
THETA_MARGIN = 1e-3
#: the default box of initial states, per state name: (low, high)
DEFAULT_BOX = {"x": (-10.0, 10.0), "y": (-10.0, 10.0), "theta": (-(HALF_PI - THETA_MARGIN), HALF_PI - THETA_MARGIN),
               "x_dot": (-5.0, 5.0), "y_dot": (-5.0, 5.0), "theta_dot": (-5.0, 5.0)}
#: settings of the default run
DEFAULTS = dict(n=1_000_000, seed=0, t_final=60.0, rtol=1e-8, atol=1e-10, converge_tol=1e-3, diverge_bound=1e12,
                settle_tol=1e-2, max_steps=200_000, chunk_size=20_000, n_check=1000, n_check_edge=100)
#: the re-check of every trajectory that did not converge: tighter tolerance, a longer horizon
#: and a higher diverge_bound (a large transient is not a divergence); at most max_count of them
RECHECK = dict(rtol=1e-12, atol=1e-14, horizon_factor=4.0, bound_factor=1e3, max_steps=2_000_000, max_count=10_000)
#: percentiles reported for the peaks and the settling time
PERCENTILES = (50.0, 90.0, 99.0, 99.9, 100.0)
#: times of the independent check; relative disagreement above CHECK_TOL is flagged
CHECK_TIMES = (0.5, 1.0, 2.0, 5.0, 10.0, 20.0)
CHECK_TOL = 1e-5
#: peak-growth fit: bins whose upper edge is at most this δ and that hold at least FIT_MIN_COUNT
FIT_DELTA_MAX = 0.1
FIT_MIN_COUNT = 10

CSV_COLUMNS = STATE_NAMES + ("outcome",)


# ------------------------------------------------------------------ the box and the sample

def parse_box(text: str, *, option: str = "--box") -> dict[str, tuple[float, float]]:
    """``"x=-10:10,theta=-1.5:1.5"`` -> the default box with those ranges replaced."""
    box = dict(DEFAULT_BOX)
    if not isinstance(text, str) or not text.strip():
        raise PvtolInputError(f"{option}: empty; give NAME=LOW:HIGH pairs, e.g. x=-10:10,theta=-1.5:1.5")
    for part in text.split(","):
        name, sep, rng = part.strip().partition("=")
        name = name.strip()
        if not sep or name not in STATE_NAMES:
            raise PvtolInputError(f"{option}: {part.strip()!r} is not NAME=LOW:HIGH with NAME one of "
                                  f"{', '.join(STATE_NAMES)}")
        lo, sep, hi = rng.partition(":")
        if not sep:
            raise PvtolInputError(f"{option}: {part.strip()!r}: give the range as LOW:HIGH, e.g. {name}=-1:1")
        try:
            box[name] = (number_text(lo), number_text(hi))
        except ValueError:
            raise PvtolInputError(f"{option}: {part.strip()!r}: LOW and HIGH must be finite numbers or multiples "
                                  "of pi (e.g. -pi/3)") from None
    return check_box(box, option=option)


def check_box(box, *, option: str = "box") -> dict[str, tuple[float, float]]:
    """A validated box: every state named once, finite low < high, |θ| < π/2 strictly."""
    if not isinstance(box, dict):
        raise PvtolInputError(f"{option} must be a dict state name -> (low, high); got {type(box).__name__}")
    unknown = sorted(set(box) - set(STATE_NAMES))
    if unknown:
        raise PvtolInputError(f"{option}: unknown state(s) {', '.join(map(str, unknown))}; valid: "
                              f"{', '.join(STATE_NAMES)}")
    out = {}
    for name in STATE_NAMES:
        lo, hi = items(f"{option} {name}", box.get(name, DEFAULT_BOX[name]), 2, "a (low, high) pair")
        lo = finite_float(f"{option} {name} low", lo)
        hi = finite_float(f"{option} {name} high", hi)
        if not lo < hi:
            raise PvtolInputError(f"{option}: {name} range {lo}:{hi} is empty; give LOW < HIGH")
        out[name] = (lo, hi)
    lo, hi = out["theta"]
    if not (-HALF_PI < lo and hi < HALF_PI):
        raise PvtolInputError(f"{option}: theta range {lo}:{hi} must lie strictly inside (-pi/2, pi/2) = "
                              f"(-{HALF_PI:.6f}, {HALF_PI:.6f}), the domain of Theorem 1 and of the law")
    return out


def box_text(box) -> str:
    return ",".join(f"{k}={lo:.10g}:{hi:.10g}" for k, (lo, hi) in box.items())


def sobol_states(n: int, box=None, seed: int = 0) -> np.ndarray:
    """n initial states (n, 6): the first n points of a scrambled Sobol sequence (the numbers of
    scipy.stats.qmc.Sobol with this seed: :mod:`pvtol.analysis._sobol`), scaled to the box. A
    prefix of a Sobol sequence is itself well spread; powers of 2 keep its balance properties
    exactly. Rows a…b of it are :func:`sobol_block` (a, b − a): the same numbers, so a run that
    draws its sample chunk by chunk sees the same states. n: 1 … 2**30."""
    n = _sample_count(n)
    return sobol_block(0, n, check_box(DEFAULT_BOX if box is None else box), _seed(seed))


def _scale(u: np.ndarray, box) -> np.ndarray:
    lo = np.array([box[k][0] for k in STATE_NAMES])
    hi = np.array([box[k][1] for k in STATE_NAMES])
    X = lo + u * (hi - lo)
    X[:, 2] = np.clip(X[:, 2], lo[2], hi[2])
    return X


def sobol_block(start: int, count: int, box, seed: int) -> np.ndarray:
    """Rows start … start + count − 1 of :func:`sobol_states` (box and seed already validated)."""
    return _scale(scrambled_sobol(N_STATES, seed, start, count), box)


class SobolJobs(Sequence):
    """The jobs of a theorem run, made when asked for: job i simulates rows i·chunk_size … of the
    Sobol sample, drawn then, so the sample is never held whole. The last job made is kept
    (run_chunks asks for a job more than once)."""

    def __init__(self, n: int, chunk_size: int, box, seed: int, sim: dict):
        self.n, self.chunk_size, self.box, self.seed, self.sim = n, chunk_size, box, seed, sim
        self._last = (None, None)

    def __len__(self) -> int:
        return -(-self.n // self.chunk_size)

    def offset(self, i: int) -> int:
        return i * self.chunk_size

    def x0(self, i: int) -> np.ndarray:
        if not 0 <= i < len(self):
            raise IndexError(i)
        if self._last[0] == i:
            return self._last[1]
        start = self.offset(i)
        X = sobol_block(start, min(self.chunk_size, self.n - start), self.box, self.seed)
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
    """Refuse, before sampling, n states whose arrays (floats_per_state each) would not fit in memory."""
    check_memory(f"{label('n')} = {n} initial states", 8.0 * n * floats_per_state, f"use a smaller {label('n')}")


def _scaled(name: str, value: float, factor: float, why: str) -> float:
    """value, checked to stay finite when multiplied by factor (why: where that happens)."""
    if not abs(value) * factor < math.inf:
        name = label(name)
        raise PvtolInputError(f"{name} = {value:g} is too large: {why} uses {factor:g} times it; "
                              f"use {name} <= {1.7e308 / factor:.3g}")
    return value


# ------------------------------------------------------------------ simulation in chunks

#: what each chunk returns per trajectory
CHUNK_KEYS = ("status", "t_end", "settling_time", "peak_u1", "min_u1", "peak_u2", "max_abs_theta", "max_abs_x",
              "max_abs_x_dot", "final_norm", "n_steps")


def theorem_chunk(payload: dict) -> dict[str, np.ndarray]:
    """A job of run_chunks: simulate one chunk of initial states with ε = 0, keep the outcome."""
    kwargs = dict(payload)
    x0, t_final = kwargs.pop("x0"), kwargs.pop("t_final")
    res = simulate(x0, t_final, t_eval=[t_final], eps=0.0, **kwargs)
    one = np.atleast_1d
    absmax = res.metrics[:, K.metric_layout(N_INPUTS, N_STATES)["state_absmax"]]
    return {"status": one(res.status).astype(np.int64), "t_end": one(res.t_end),
            "settling_time": one(res.settling_time), "peak_u1": one(res.peak_u1), "min_u1": one(res.min_u1),
            "peak_u2": one(res.peak_u2), "max_abs_theta": one(res.max_abs_theta),
            "max_abs_x": absmax[:, 0], "max_abs_x_dot": absmax[:, 3],
            "final_norm": one(res.final_norm), "n_steps": one(res.n_steps).astype(np.int64)}


# ------------------------------------------------------------------ statistics

def percentiles(values) -> dict[str, float]:
    """p50, p90, p99, p99.9 and max of the finite values (NaN when there are none)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    names = ("p50", "p90", "p99", "p99.9", "max")
    if v.size == 0:
        return {k: math.nan for k in names}
    return dict(zip(names, (float(q) for q in np.percentile(v, PERCENTILES))))


def delta_bins(delta) -> np.ndarray:
    """Log-spaced bin edges of δ = π/2 − |θ0|: two per decade (…, 1e-3, 3.16e-3, 1e-2, …), from
    below the smallest δ up to π/2."""
    d = np.asarray(delta, dtype=float)
    d = d[np.isfinite(d) & (d > 0)]
    if d.size == 0:
        raise PvtolInputError("delta: no positive values to bin")
    k0 = math.floor(2 * math.log10(d.min()))
    k1 = math.ceil(2 * math.log10(HALF_PI))
    edges = 10.0 ** (np.arange(k0, k1 + 1) / 2)
    edges = edges[edges < HALF_PI]
    return np.append(edges, HALF_PI)


def _fit_slope(x, y) -> float:
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    if ok.sum() < 2:
        return math.nan
    return float(np.polyfit(np.log10(x[ok]), np.log10(y[ok]), 1)[0])


def peak_growth(theta0, peak_u1, peak_u2) -> dict:
    """How peak |u1| and |u2| grow as θ0 approaches ±π/2.

    Rows: log-spaced bins of δ = π/2 − |θ0| (:func:`delta_bins`) with the count and the median,
    99th percentile and maximum of each peak. Slopes: least-squares lines of log10(peak) against
    log10(δ) — through the bin medians and through the bin maxima (at each bin's geometric
    centre), over the near-edge bins (upper edge ≤ FIT_DELTA_MAX, count ≥ FIT_MIN_COUNT), and
    through every trajectory with δ ≤ FIT_DELTA_MAX. A slope −p says peak ∝ δ^−p.

    What to expect, from the closed forms: ν̇1(0) = sec²θ0 θ̇0 + ṙ1(0)/g ~ θ̇0/δ², so ν1, x and
    tan θ = ν1 − r1/g reach ~δ^−2, hence u1 = (g + r2)/cos θ ~ δ^−2; where tan θ then swings
    through 0 at a rate Ṫ ~ δ^−2, u2 = θ̈ = T̈/(1+T²) − 2TṪ²/(1+T²)² reaches ~δ^−4.
    """
    delta = HALF_PI - np.abs(np.asarray(theta0, dtype=float))
    p1 = np.asarray(peak_u1, dtype=float)
    p2 = np.asarray(peak_u2, dtype=float)
    edges = delta_bins(delta)
    rows = []
    which = np.minimum(np.digitize(delta, edges) - 1, len(edges) - 2)  # θ0 = 0 (δ = π/2) in the last bin
    for i in range(len(edges) - 1):
        sel = which == i
        row = {"delta_lo": float(edges[i]), "delta_hi": float(edges[i + 1]), "count": int(sel.sum())}
        for name, v in (("u1", p1[sel]), ("u2", p2[sel])):
            v = v[np.isfinite(v)]
            row[f"median_{name}"], row[f"p99_{name}"], row[f"max_{name}"] = (
                (float(np.median(v)), float(np.percentile(v, 99)), float(v.max())) if v.size else (math.nan,) * 3)
        rows.append(row)
    centre = np.array([math.sqrt(r["delta_lo"] * r["delta_hi"]) for r in rows])
    use = np.array([r["delta_hi"] <= FIT_DELTA_MAX * (1 + 1e-12) and r["count"] >= FIT_MIN_COUNT for r in rows])
    near = delta <= FIT_DELTA_MAX
    slopes = {}
    for name, v in (("u1", p1), ("u2", p2)):
        med = np.array([r[f"median_{name}"] for r in rows])
        mx = np.array([r[f"max_{name}"] for r in rows])
        slopes[name] = {"median": _fit_slope(centre[use], med[use]), "max": _fit_slope(centre[use], mx[use]),
                        "all_points": _fit_slope(delta[near], v[near])}
    return {"bins": rows, "slopes": slopes, "fit_delta_max": FIT_DELTA_MAX, "fit_min_count": FIT_MIN_COUNT,
            "fit_bins": int(use.sum())}


# ------------------------------------------------------------------ independent check (section 4)

def _free(a, b, q0, qd0, t):
    """Free response of q̈ + a q̇ + b q = 0 at one time t for arrays of initial values."""
    ec, es = _cf._kernels(a, b, np.asarray(float(t)))
    m = 0.5 * a
    return q0 * ec + (qd0 + m * q0) * es, qd0 * ec - (m * qd0 + b * q0) * es


def ltv_reference(X0, times, controller: PaperController | None = None, *, rtol: float = 1e-12,
                  atol: float = 1e-12) -> dict[str, np.ndarray]:
    """x, ẋ, y, θ at ``times`` for ε = 0 without the 6-state simulator (section 4 of the paper).

    y and ν1 are the closed-form free responses (:mod:`pvtol.analysis.closed_form`); x obeys the
    2-state linear time-varying system ẍ = r1 (1 + r2/g) − ν1 (g + r2), r1 = −a_x ẋ − b_x (x − x*),
    integrated by scipy's DOP853 (all states of X0 at once, each component with its own error
    weight). θ = arctan(ν1 − r1/g). Returns arrays (N, len(times)).
    """
    from scipy.integrate import solve_ivp

    ctrl = controller or PaperController()
    X = np.atleast_2d(np.asarray(X0, dtype=float))
    times = np.asarray(times, dtype=float)
    terms = ctrl.terms(X)
    (ay, by), (ax, bx), (an, bn) = ctrl.gains.y, ctrl.gains.x, ctrl.gains.nu
    g = ctrl.model.gravity
    xs, ys = ctrl.target
    ey0, eyd0 = X[:, 1] - ys, X[:, 4]
    nu0, nud0 = terms["nu1"], terms["nu1_dot"]
    n = len(X)

    def signals(t):
        ey, eyd = _free(ay, by, ey0, eyd0, t)
        nu, _ = _free(an, bn, nu0, nud0, t)
        return ey, eyd, -ay * eyd - by * ey, nu

    def rhs(t, s):
        ex, xd = s[:n], s[n:]
        _, _, r2, nu = signals(t)
        r1 = -ax * xd - bx * ex
        return np.concatenate([xd, r1 * (1.0 + r2 / g) - nu * (g + r2)])

    s0 = np.concatenate([X[:, 0] - xs, X[:, 3]])
    sol = solve_ivp(rhs, (0.0, float(times[-1])), s0, method="DOP853", t_eval=times, rtol=rtol, atol=atol)
    if not sol.success:  # pragma: no cover - a linear system with smooth coefficients
        raise RuntimeError(f"ltv_reference: solve_ivp failed: {sol.message}")
    ex, xd = sol.y[:n], sol.y[n:]
    y = np.empty_like(ex)
    nu = np.empty_like(ex)
    for j, t in enumerate(times):
        ey, _, _, nu[:, j] = signals(t)
        y[:, j] = ey + ys
    r1 = -ax * xd - bx * ex
    return {"x": ex + xs, "x_dot": xd, "y": y, "theta": np.arctan(nu - r1 / g)}


def ltv_check(X0, times=CHECK_TIMES, *, rtol: float = DEFAULTS["rtol"], atol: float = DEFAULTS["atol"],
              tol: float = CHECK_TOL, max_steps: int = DEFAULTS["max_steps"],
              diverge_bound: float = DEFAULTS["diverge_bound"]) -> dict:
    """Compare the full simulation (ε = 0, at the given tolerances) with :func:`ltv_reference`.

    Disagreement of a quantity q of one state: |q_sim − q_ref| / (1 + max_t |q_ref|) over the
    check times (relative to the size of that state's excursion, absolute near zero). States
    whose disagreement exceeds ``tol`` in any quantity are listed.
    """
    X = np.atleast_2d(np.asarray(X0, dtype=float))
    times = np.asarray(times, dtype=float)
    ref = ltv_reference(X, times)
    res = simulate(X, float(times[-1]), t_eval=times, rtol=rtol, atol=atol, max_steps=max_steps,
                   diverge_bound=diverge_bound)
    sim = res.states_all[:, :, :N_STATES]
    cols = {"x": 0, "y": 1, "theta": 2, "x_dot": 3}
    per = {}
    absmax = {}
    where = {}
    for name, k in cols.items():
        diff = np.abs(sim[:, :, k] - ref[name])
        scale = 1.0 + np.max(np.abs(ref[name]), axis=1)
        rel = np.max(diff, axis=1) / scale
        per[name] = rel
        diff = np.where(np.isnan(diff), np.inf, diff)  # a trajectory that ended early disagrees
        absmax[name] = float(np.max(diff))
        i, j = np.unravel_index(np.argmax(diff), diff.shape)
        where[name] = {"state": X[i].tolist(), "t": float(times[j]), "sim": float(sim[i, j, k]),
                       "ref": float(ref[name][i, j])}
    worst = np.max(np.stack([per[k] for k in cols]), axis=0)
    bad = np.flatnonzero(worst > tol)
    return {"n": len(X), "times": times.tolist(), "tol": tol, "rtol": rtol, "atol": atol,
            "max_rel": {k: float(np.max(v)) for k, v in per.items()}, "max_abs": absmax, "worst_abs_at": where,
            "n_disagree": int(bad.size), "disagree_states": X[bad].tolist(),
            "disagree_rel": worst[bad].tolist(), "worst_rel": worst}


def check_subsample(X: np.ndarray, n_check: int, n_edge: int) -> np.ndarray:
    """Indices of the independent check: the first n_check states (a Sobol prefix, well spread)
    and the n_edge states with θ0 closest to ±π/2 (the hardest corner)."""
    first = np.arange(min(n_check, len(X)))
    delta = HALF_PI - np.abs(X[:, 2])
    edge = np.argsort(delta, kind="stable")[:n_edge]
    return np.unique(np.concatenate([first, edge]))


# ------------------------------------------------------------------ the whole run

@dataclass
class TheoremResult:
    """Everything :func:`run_theorem` found: per-trajectory arrays and the summary."""

    x0: np.ndarray
    data: dict
    outcome: np.ndarray
    summary: dict
    counterexamples: np.ndarray          # (k, 6) confirmed after the re-check
    counterexample_outcomes: np.ndarray  # (k,) outcome codes
    candidates: np.ndarray               # (m, 6) not converged in the first pass
    candidate_outcomes: np.ndarray       # (m,) first pass
    recheck_outcomes: np.ndarray         # (m,) after the re-check (-1: not re-checked, over max_count)
    check: dict = field(default_factory=dict)


def _worst(values, X) -> dict:
    v = np.where(np.isfinite(values), values, -np.inf)
    if not np.isfinite(v).any():
        return {"value": math.nan, "state": None}
    i = int(np.argmax(v))
    return {"value": float(v[i]), "state": X[i].tolist()}


def _recheck(X, t_final, settings) -> np.ndarray:
    if len(X) == 0:
        return np.zeros(0, dtype=np.int64)
    res = simulate(X, t_final * RECHECK["horizon_factor"], eps=0.0, t_eval=[t_final * RECHECK["horizon_factor"]],
                   rtol=RECHECK["rtol"], atol=RECHECK["atol"], max_steps=RECHECK["max_steps"],
                   converge_tol=settings["converge_tol"],
                   diverge_bound=settings["diverge_bound"] * RECHECK["bound_factor"],
                   settle_tol=settings["settle_tol"],
                   **{k: v for k, v in settings.items() if k not in ("t_final", *SIM_KEYS)})  # the other options
    return classify(np.atleast_1d(res.status))


#: the per-trajectory quantities whose percentiles the summary reports
PERCENTILE_KEYS = ("peak_u1", "peak_u2", "settling_time", "converge_time", "max_abs_theta", "max_abs_x",
                   "max_abs_x_dot", "n_steps")
WORST_KEYS = ("peak_u1", "peak_u2", "settling_time", "max_abs_theta", "max_abs_x", "max_abs_x_dot")


def summary_statistics(X, data: dict, outcome, *, in_memory_rows: int | None = None, block: int | None = None) -> dict:
    """The summary's percentiles, not_settled, worst and peak_growth from the per-state arrays
    (memory maps of a streamed run, or arrays). Up to ``in_memory_rows`` states
    (:data:`pvtol.analysis._stream.IN_MEMORY_ROWS`) they are computed in memory by
    :func:`percentiles`, :func:`_worst` and :func:`peak_growth`; above, in blocks of ``block``
    rows with the same results (exact order statistics; the all-points slopes from running
    sums, equal to np.polyfit's to rounding), so that memory does not grow with n."""
    n = len(outcome)
    in_memory_rows = _stream.IN_MEMORY_ROWS if in_memory_rows is None else in_memory_rows
    block = _stream.BLOCK if block is None else block
    if n <= in_memory_rows:  # a column or three at a time (copies; memory maps released after each)
        def col(k):
            if k == "converge_time":
                return np.where(_stream.read(outcome, slice(None)) == 0, _stream.read(data["t_end"], slice(None)),
                                np.nan)
            return _stream.read(data[k], slice(None))

        pct = {k: percentiles(col(k)) for k in PERCENTILE_KEYS}
        not_settled = int(np.sum(~np.isfinite(col("settling_time"))))
        worst = {}
        for key in WORST_KEYS:
            v = np.where(np.isfinite(col(key)), col(key), -np.inf)
            worst[key] = ({"value": math.nan, "state": None} if not np.isfinite(v).any() else
                          {"value": float(v[np.argmax(v)]), "state": _stream.read(X, int(np.argmax(v))).tolist()})
        growth = peak_growth(_stream.read(X, (slice(None), 2)), col("peak_u1"), col("peak_u2"))
        return {"percentiles": pct, "not_settled": not_settled, "worst": worst, "peak_growth": growth}

    def column(k, b):
        if k == "converge_time":
            return np.where(_stream.read(outcome, b) == 0, _stream.read(data["t_end"], b), np.nan)
        return _stream.read(data[k], b).astype(float)

    def source(b):
        vals = [column(k, b) for k in PERCENTILE_KEYS]
        groups = [np.where(np.isfinite(v), g, -1) for g, v in enumerate(vals)]
        return np.concatenate(vals), np.concatenate(groups)

    names = ("p50", "p90", "p99", "p99.9", "max")
    table = _stream.percentiles_of(source, n, len(PERCENTILE_KEYS), PERCENTILES, block)
    worst = {}
    for key in WORST_KEYS:
        best, at = -np.inf, None
        for b in _stream.blocks(n, block):
            v = _stream.read(data[key], b).astype(float)
            v = np.where(np.isfinite(v), v, -np.inf)
            i = int(np.argmax(v))
            if v[i] > best:  # strictly: the first maximum, as np.argmax over the whole column
                best, at = v[i], b.start + i
        worst[key] = {"value": math.nan, "state": None} if at is None else {"value": float(best),
                                                                          "state": _stream.read(X, at).tolist()}
    not_settled = sum(int(np.sum(~np.isfinite(_stream.read(data["settling_time"], b))))
                      for b in _stream.blocks(n, block))
    return {"percentiles": {k: dict(zip(names, row)) for k, row in zip(PERCENTILE_KEYS, table)},
            "not_settled": not_settled, "worst": worst,
            "peak_growth": peak_growth_streamed(lambda b: _stream.read(X, (b, 2)), data["peak_u1"], data["peak_u2"], n,
                                                block)}


def _median(stats, g, count):
    """np.median of a group from its order statistics (the mean of the middle two when even)."""
    hi = count // 2
    if count % 2:
        return stats[(g, hi)]
    return float((np.float64(stats[(g, hi - 1)]) + np.float64(stats[(g, hi)])) / 2)


def peak_growth_streamed(theta0, peak_u1, peak_u2, n: int, block: int = _stream.BLOCK) -> dict:
    """:func:`peak_growth` in blocks of rows: ``theta0(block_slice)`` gives θ0 of those rows; the
    peaks are arrays or memory maps. Same table (exact medians, 99th percentiles and maxima per
    bin); the all-points slopes from centred running sums instead of np.polyfit."""
    blk = list(_stream.blocks(n, block))
    dmin = math.inf
    for b in blk:
        d = HALF_PI - np.abs(np.asarray(theta0(b), dtype=float))
        d = d[np.isfinite(d) & (d > 0)]
        if d.size:
            dmin = min(dmin, float(d.min()))
    if dmin == math.inf:
        raise PvtolInputError("delta: no positive values to bin")
    edges = delta_bins(np.array([dmin]))
    nb = len(edges) - 1

    def parts(b):
        delta = HALF_PI - np.abs(np.asarray(theta0(b), dtype=float))
        which = np.minimum(np.digitize(delta, edges) - 1, nb - 1)
        return delta, which, _stream.read(peak_u1, b).astype(float), _stream.read(peak_u2, b).astype(float)

    def source(b):
        _, which, p1, p2 = parts(b)
        return (np.concatenate([p1, p2]),
                np.concatenate([np.where(np.isfinite(p1), which, -1), np.where(np.isfinite(p2), which + nb, -1)]))

    count = np.zeros(nb, dtype=np.int64)
    for b in blk:
        count += np.bincount(parts(b)[1], minlength=nb)[:nb]
    finite = _stream.group_counts(source, n, 2 * nb, block)
    want = []
    for g in range(2 * nb):
        c = int(finite[g])
        if c:
            want += [(g, (c - 1) // 2), (g, c // 2), (g, c - 1)]
            lo, hi, _ = _stream.percentile_ranks(c, 99.0)
            want += [(g, lo), (g, hi)]
    stats = _stream.order_statistics(source, n, want, block)
    rows = []
    for i in range(nb):
        row = {"delta_lo": float(edges[i]), "delta_hi": float(edges[i + 1]), "count": int(count[i])}
        for name, g in (("u1", i), ("u2", nb + i)):
            c = int(finite[g])
            if not c:
                row[f"median_{name}"] = row[f"p99_{name}"] = row[f"max_{name}"] = math.nan
                continue
            lo, hi, t = _stream.percentile_ranks(c, 99.0)
            row[f"median_{name}"] = _median(stats, g, c)
            row[f"p99_{name}"] = _stream._lerp(stats[(g, lo)], stats[(g, hi)], t)
            row[f"max_{name}"] = stats[(g, c - 1)]
        rows.append(row)
    # all-points slopes: least squares of log10(peak) on log10(delta) over delta <= FIT_DELTA_MAX, two passes
    sums = {name: np.zeros(3) for name in ("u1", "u2")}  # count, sum x, sum y

    def points(b):
        delta, _, p1, p2 = parts(b)
        near = delta <= FIT_DELTA_MAX
        for name, v in (("u1", p1), ("u2", p2)):
            x, y = delta[near], v[near]
            ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
            yield name, np.log10(x[ok]), np.log10(y[ok])

    for b in blk:
        for name, x, y in points(b):
            sums[name] += (x.size, x.sum(), y.sum())
    centred = {name: np.zeros(2) for name in sums}  # sum dx dy, sum dx^2
    for b in blk:
        for name, x, y in points(b):
            c, sx, sy = sums[name]
            if c:
                dx = x - sx / c
                centred[name] += (np.dot(dx, y - sy / c), np.dot(dx, dx))
    centre = np.array([math.sqrt(r["delta_lo"] * r["delta_hi"]) for r in rows])
    use = np.array([r["delta_hi"] <= FIT_DELTA_MAX * (1 + 1e-12) and r["count"] >= FIT_MIN_COUNT for r in rows])
    slopes = {}
    for name in ("u1", "u2"):
        med = np.array([r[f"median_{name}"] for r in rows])
        mx = np.array([r[f"max_{name}"] for r in rows])
        sxy, sxx = centred[name]
        all_points = float(sxy / sxx) if sums[name][0] >= 2 and sxx > 0 else math.nan
        slopes[name] = {"median": _fit_slope(centre[use], med[use]), "max": _fit_slope(centre[use], mx[use]),
                        "all_points": all_points}
    return {"bins": rows, "slopes": slopes, "fit_delta_max": FIT_DELTA_MAX, "fit_min_count": FIT_MIN_COUNT,
            "fit_bins": int(use.sum())}


def _check_subsample_streamed(X, n_check: int, n_edge: int, block: int = _stream.BLOCK) -> np.ndarray:
    """:func:`check_subsample` in blocks (the same indices: ties broken by index, as a stable sort)."""
    n = len(X)
    first = np.arange(min(n_check, n))
    best_d, best_i = np.zeros(0), np.zeros(0, dtype=np.int64)
    if n_edge > 0:
        for b in _stream.blocks(n, block):
            d = np.concatenate([best_d, HALF_PI - np.abs(_stream.read(X, (b, 2)).astype(float))])
            i = np.concatenate([best_i, np.arange(b.start, b.stop, dtype=np.int64)])
            keep = np.lexsort((i, d))[:n_edge]
            best_d, best_i = d[keep], i[keep]
    return np.unique(np.concatenate([first, best_i]))


#: the simulation settings a theorem run always records (its defaults in DEFAULTS)
SIM_KEYS = ("rtol", "atol", "converge_tol", "diverge_bound", "settle_tol", "max_steps")
#: what the theorem sets itself: the paper's plant (eps = 0) and one output time, the horizon
FIXED = {"eps": 0.0, "t_eval": "[t_final]"}


def run_theorem(n: int = DEFAULTS["n"], *, box=None, seed: int = DEFAULTS["seed"],
                t_final: float = DEFAULTS["t_final"], chunk_size: int = DEFAULTS["chunk_size"],
                n_check: int = DEFAULTS["n_check"], n_check_edge: int = DEFAULTS["n_check_edge"], folder=None,
                resume: bool = False, progress: bool = True, scheduler: str | None = None, plant=None,
                integration=None, sampling=None, limits=None, outcomes=None, **options) -> TheoremResult:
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
    t_final = _scaled("t_final", finite_float("t_final", t_final, positive=True), RECHECK["horizon_factor"],
                      "the re-check")
    _, given = analysis_options("run_theorem", {"plant": plant, "integration": integration, "sampling": sampling,
                                                "limits": limits, "outcomes": outcomes}, options,
                                defaults={k: DEFAULTS[k] for k in SIM_KEYS}, keys=SIM_KEYS, fixed=FIXED)
    converge_tol = finite_float("converge_tol", given["converge_tol"], positive=True)
    chunk_size = _count("chunk_size", chunk_size)
    n_check = whole_number("n_check", n_check)
    n_check_edge = whole_number("n_check_edge", n_check_edge)
    diverge_bound = _scaled("diverge_bound", finite_float("diverge_bound", given["diverge_bound"], positive=True),
                            RECHECK["bound_factor"], "the re-check")
    rtol, atol, max_steps = given["rtol"], given["atol"], given["max_steps"]
    sim = {"t_final": t_final, "rtol": rtol, "atol": atol, "converge_tol": converge_tol,
           "diverge_bound": diverge_bound, "settle_tol": given["settle_tol"], "max_steps": max_steps,
           **{k: v for k, v in given.items() if k not in SIM_KEYS}}
    if folder is None:  # the result's arrays live in memory: x0, outcome and CHUNK_KEYS per state
        check_sample_size(n, N_STATES + len(CHUNK_KEYS) + 1)
    jobs = SobolJobs(n, chunk_size, box, seed, sim)
    # the simulator validates the settings once, before any chunk runs, when it is made: nothing is
    # run and no compiled code loaded (a run of one state loaded the scalar kernel: 0.6-1 s)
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

        run_chunks(theorem_chunk, jobs, folder=folder, settings=settings, resume=resume, progress=progress,
                   scheduler=scheduler, desc="theorem", rows=x0_rows, sink=sink)
        arrays = dict(cols.arrays)
    X, outcome = arrays.pop("x0"), arrays.pop("outcome")
    data = {k: arrays[k] for k in CHUNK_KEYS}

    # re-check everything that did not converge
    cand = np.concatenate([np.flatnonzero(_stream.read(outcome, b) != 0) + b.start for b in _stream.blocks(n)])
    checked = cand[:RECHECK["max_count"]]
    re = np.full(cand.size, -1, dtype=np.int64)
    re[:checked.size] = _recheck(_stream.read(X, checked), t_final, sim)
    cand_outcome = _stream.read(outcome, cand)
    first_bad = np.isin(cand_outcome, (1, 2))
    confirmed = cand[np.isin(re, (1, 2))]
    count = sum(np.bincount(_stream.read(outcome, b), minlength=len(OUTCOMES)) for b in _stream.blocks(n))
    counts = {name: int(count[k]) for k, name in enumerate(OUTCOMES)}

    summary = {
        "theorem": "Theorem 1 (Fantoni, Lozano & Castillo 2002): with eps = 0 every state with |theta(0)| < pi/2 "
                   "converges to the origin",
        "n": n, "box": box, "seed": seed, "sampler": "scipy.stats.qmc.Sobol(d=6, scramble=True, seed=seed), first n",
        "simulation": {**sim, "eps": 0.0, "method": sim.get("method", "dop853")},
        "counts": counts,
        "fractions": {k: v / n for k, v in counts.items()},
        "reasons": {
            "converged": f"norm of the state fell below converge_tol = {converge_tol:g} before t = {t_final:g}",
            "diverged": f"norm of the state exceeded diverge_bound = {diverge_bound:g} or became non-finite",
            "left_domain": "|theta| reached pi/2, where the law is undefined",
            "undecided": f"neither by t = {t_final:g} s (or the step limit {max_steps})",
        },
        "recheck": {**RECHECK, "n_candidates": int(cand.size), "n_rechecked": int(checked.size),
                    "first_pass_diverged_or_left": int(first_bad.sum()),
                    "after": {name: int(np.sum(re == k)) for k, name in enumerate(OUTCOMES)}},
        "counterexamples": int(confirmed.size),
        **summary_statistics(X, data, outcome),
    }
    check = {}
    if n_check > 0:
        idx = (check_subsample(_stream.read(X, slice(None)), n_check, n_check_edge) if n <= _stream.IN_MEMORY_ROWS
               else _check_subsample_streamed(X, n_check, n_check_edge))
        check = ltv_check(_stream.read(X, idx), rtol=rtol, atol=atol, max_steps=max_steps, diverge_bound=diverge_bound)
        summary["independent_check"] = {k: v for k, v in check.items() if k != "worst_rel"}
        summary["independent_check"]["subsample"] = (f"the first {min(n_check, n)} states of the Sobol sample and "
                                                     f"the {n_check_edge} with theta0 closest to +-pi/2")
    return TheoremResult(x0=X, data=data, outcome=outcome, summary=summary, counterexamples=_stream.read(X, confirmed),
                         counterexample_outcomes=re[np.isin(re, (1, 2))], candidates=_stream.read(X, cand),
                         candidate_outcomes=cand_outcome, recheck_outcomes=re, check=check)
