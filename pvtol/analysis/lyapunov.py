"""Section 4 of the paper, numerically: the Lyapunov function of the (x, ẋ) loop.

Fantoni, Lozano & Castillo (2002), section 4 (with the corrections of the paper's README). With
ε = 0 the law gives ẍ = −tan θ (g + r2), tan θ = ν1 − r1/g, so with z = (x − x*, ẋ),
r1 = −a_x ẋ − b_x (x − x*) and r3 ≜ ν1 (g + r2) (the paper: g = 1, r3 = ν1 (1 + r2)):

    ż = A z + B u,   A = [[0, 1], [−b_x, −a_x]],  B = (0, 1),  u = r1 r2 / g − r3
    V = zᵀ P z + 2 ∫ₜ^∞ r3² ds,   AᵀP + PA = −2I   (paper's gains: P = [[3, 1], [1, 1]])
    V̇ = 2 zᵀ P ż − 2 r3²

The paper bounds V̇ by (23)–(26) and concludes V̇ < 0 once |r2| < 1/10. `lyapunov_along`
evaluates V and V̇ along simulated trajectories from the law's own terms (V̇ from the state and
the plant's ẍ, not by differencing V) and checks V̇ ≤ 0 on every output time t ≥ T, where T is
the time after which |r2| < 1/10 for good.

The tail integral: ∫ₜ^{t_f} r3² by the trapezoid rule on the output grid, plus the part beyond
the horizon t_f, estimated from the closed forms of ν1 and r2 (exact for ε = 0,
`pvtol.analysis.closed_form`) by the trapezoid rule on [t_f, t_f + TAIL_SPAN] (what lies
beyond that is below e^{-TAIL_SPAN}-small relative to it for the Hurwitz gains used); both
parts are reported. V̇ does not depend on the tail.

`guaranteed_r2_bound` gives the sharp version of the paper's argument: maximising V̇ over
r3 gives V̇ ≤ zᵀ[−2I + ½ p pᵀ + (r2/g)(p dᵀ + d pᵀ)] z with p = PB and r1 = dᵀz, negative definite
for |r2| < k*; for the paper's gains k* > 1/10, so V̇ < 0 after T is a theorem, not only an
observation.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import numpy_version
from .._validate import PvtolInputError, check_memory, finite_array, finite_float, float_array, label
from ..controllers import PaperController
from ..model import N_STATES
from ..simulation import output_grid, simulate
from ..simulation.options import analysis_options
from . import closed_form as _cf
from .runner import chunked, run_chunks, x0_rows
from .theorem import DEFAULT_BOX, _count, _sample_count, _seed, check_box, check_sample_size, sobol_states

#: |r2| threshold of the paper
R2_THRESHOLD = 0.1
#: closed-form tail beyond the horizon: integrated over [t_f, t_f + TAIL_SPAN]
TAIL_SPAN = 60.0
DEFAULTS = dict(
    n=10_000,
    seed=0,
    t_final=30.0,
    dt_out=0.02,
    rtol=1e-10,
    atol=1e-12,
    diverge_bound=1e12,
    chunk_size=200,
    max_steps=500_000,
)

#: what each chunk returns per trajectory
CHUNK_KEYS = (
    "status",
    "T",
    "vdot_max_after",
    "t_vdot_max_after",
    "vdot_rel_max_after",
    "vdot_max_before",
    "frac_positive_before",
    "V0",
    "tail_grid",
    "tail_beyond",
)


def lyapunov_matrix(a_x: float = 2.0, b_x: float = 1.0, q: float = 2.0) -> np.ndarray:
    """P with AᵀP + PA = −q I for A = [[0, 1], [−b_x, −a_x]] (scipy.linalg.solve_continuous_lyapunov).

    Parameters
    ----------
    a_x, b_x : float
        The x gains of the law, both > 0 (A Hurwitz).
    q : float
        The scale of the right-hand side, > 0.

    Returns
    -------
    numpy.ndarray
        The symmetric 2 × 2 matrix P.

    Raises
    ------
    PvtolInputError
        If a gain or q is not finite or not > 0.
    """
    from scipy.linalg import solve_continuous_lyapunov

    a_x = finite_float("a_x", a_x)
    b_x = finite_float("b_x", b_x)
    q = finite_float("q", q, positive=True)
    if a_x <= 0 or b_x <= 0:
        raise PvtolInputError(f"(a_x, b_x) = ({a_x}, {b_x}): A is not Hurwitz, so no P > 0 exists; both must be > 0")
    A = np.array([[0.0, 1.0], [-b_x, -a_x]])
    P = solve_continuous_lyapunov(A.T, -q * np.eye(2))
    return 0.5 * (P + P.T)


def guaranteed_r2_bound(controller: PaperController | None = None) -> float:
    """The largest k such that V̇ < 0 for every z ≠ 0, every r3 and every |r2| < k (see module docstring).

    Found by bisection on the largest eigenvalue of the bounding quadratic form.

    Parameters
    ----------
    controller : PaperController, optional
        The law whose x gains and nominal gravity are used (default: the paper's).

    Returns
    -------
    float
        The bound (0.0 if no k > 0 works, inf if every k up to 1e6 does).
    """
    ctrl = controller or PaperController()
    ax, bx = ctrl.gains.x
    g = ctrl.model.gravity
    P = lyapunov_matrix(ax, bx)
    p = P[:, 1]
    d = np.array([-bx, -ax])
    base = -2.0 * np.eye(2) + 0.5 * np.outer(p, p)
    cross = (np.outer(p, d) + np.outer(d, p)) / g

    def ok(k):
        return all(np.linalg.eigvalsh(base + s * k * cross).max() < 0 for s in (1.0, -1.0))

    if not ok(0.0):
        return 0.0
    lo, hi = 0.0, 1.0
    while ok(hi):
        lo, hi = hi, 2 * hi
        if hi > 1e6:
            return math.inf
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def _r2_entry_time(t: np.ndarray, r2: np.ndarray, thr: float) -> float:
    """T: after it |r2| < thr on every output time (linear interpolation in the last crossing);
    0 if always below, NaN if still above at the end."""
    above = np.abs(r2) >= thr
    if not above.any():
        return 0.0
    k = int(np.flatnonzero(above)[-1])
    if k == len(t) - 1:
        return math.nan
    a0, a1 = abs(r2[k]), abs(r2[k + 1])
    frac = (a0 - thr) / (a0 - a1) if a0 != a1 else 0.0
    return float(t[k] + frac * (t[k + 1] - t[k]))


def signals(states: np.ndarray, controller: PaperController | None = None) -> dict[str, np.ndarray]:
    """z, ż, r2, r3, V̇ − 2∫-part at states (…, 6) (ε = 0 plant, the law's own terms).

    Parameters
    ----------
    states : numpy.ndarray
        States, shape (…, 6).
    controller : PaperController, optional
        The law (default: the paper's).

    Returns
    -------
    dict of str to numpy.ndarray
        x_err, x_dot, x_ddot, r1, r2, r3, zPz (zᵀPz) and vdot (2 zᵀPż − 2 r3²), each shaped like the
        states without their last axis.

    Raises
    ------
    PvtolInputError
        If states is not an array of numbers with a last axis of 6.
    """
    from ..model.dynamics import accelerations

    ctrl = controller or PaperController()
    s = states if isinstance(states, np.ndarray) and states.dtype == np.float64 else float_array("states", states)
    if s.ndim == 0 or s.shape[-1] != N_STATES:
        raise PvtolInputError(f"{label('states')} must have a last axis of length {N_STATES}, got shape {s.shape}")
    terms = ctrl.terms(s)
    g = ctrl.model.gravity
    P = lyapunov_matrix(*ctrl.gains.x)
    ex = s[..., 0] - ctrl.target[0]
    xd = s[..., 3]
    xdd = numpy_version(accelerations)(s[..., 2], terms["u1"], terms["u2"], 0.0, g)[0]
    r2 = terms["r2"]
    r3 = terms["nu1"] * (g + r2)
    zPz = P[0, 0] * ex * ex + 2 * P[0, 1] * ex * xd + P[1, 1] * xd * xd
    zPzd = (P[0, 0] * ex + P[0, 1] * xd) * xd + (P[0, 1] * ex + P[1, 1] * xd) * xdd
    return {
        "x_err": ex,
        "x_dot": xd,
        "x_ddot": xdd,
        "r1": terms["r1"],
        "r2": r2,
        "r3": r3,
        "zPz": zPz,
        "vdot": 2.0 * zPzd - 2.0 * r3 * r3,
    }


def closed_form_tail(
    x0: np.ndarray, t_from: float, controller: PaperController | None = None, span: float = TAIL_SPAN, n: int = 6001
) -> np.ndarray:
    """∫_{t_from}^{t_from + span} r3² dt from the closed forms of ν1 and r2 (ε = 0), per state.

    Parameters
    ----------
    x0 : numpy.ndarray
        The initial state(s), (6,) or (N, 6).
    t_from : float
        The start of the integral.
    controller : PaperController, optional
        The law (default: the paper's).
    span : float
        The length of the integral.
    n : int
        The number of points of the trapezoid rule.

    Returns
    -------
    numpy.ndarray
        The integral per state, (N,).

    Raises
    ------
    PvtolInputError
        If x0 is not (6,) or (N, 6) finite numbers.
    """
    ctrl = controller or PaperController()
    X = np.atleast_2d(finite_array("x0", x0, last=N_STATES))
    tt = np.linspace(t_from, t_from + span, n)
    cf = _cf.paper_closed_form(X, tt, ctrl)
    ay, by = ctrl.gains.y
    r2 = -ay * cf["y_dot"] - by * (cf["y"] - ctrl.target[1])
    r3 = cf["nu1"] * (ctrl.model.gravity + r2)
    return np.trapezoid(r3 * r3, tt, axis=-1)


def lyapunov_along(
    X0,
    *,
    t_final: float = DEFAULTS["t_final"],
    dt_out: float = DEFAULTS["dt_out"],
    rtol: float = DEFAULTS["rtol"],
    atol: float = DEFAULTS["atol"],
    diverge_bound: float = DEFAULTS["diverge_bound"],
    max_steps: int = DEFAULTS["max_steps"],
    controller: PaperController | None = None,
    keep_series: bool = False,
    **options,
) -> dict:
    """V, V̇ and T along the ε = 0 trajectories from X0 (N, 6); per-trajectory results (CHUNK_KEYS).

    Parameters
    ----------
    X0 : array_like
        The initial states, (N, 6) (or one, (6,)).
    t_final : float
        The horizon.
    dt_out : float
        The spacing of the output grid V and V̇ are evaluated on.
    rtol, atol : float
        The integration tolerances.
    diverge_bound : float
        The norm beyond which a trajectory counts as diverged.
    max_steps : int
        The step limit per trajectory.
    controller : PaperController, optional
        The law (default: the paper's).
    keep_series : bool
        Also return the series t (M,), V, vdot, r2 (N, M).
    **options
        Other simulation options (flat keywords of ``pvtol.simulate``), passed on.

    Returns
    -------
    dict of str to numpy.ndarray
        The `CHUNK_KEYS` arrays, one row per trajectory (and the series with keep_series).

    Raises
    ------
    PvtolInputError
        If X0 is not (6,) or (N, 6) finite numbers, or for a bad simulation option.
    """
    from scipy.integrate import cumulative_trapezoid

    ctrl = controller or PaperController()
    X = np.atleast_2d(finite_array("X0", X0, last=N_STATES))
    t = output_grid(t_final, dt_out)
    res = simulate(
        X,
        t_final,
        t_eval=t,
        rtol=rtol,
        atol=atol,
        diverge_bound=diverge_bound,
        max_steps=max_steps,
        controller=ctrl,
        **options,
    )
    S = res.states_all[:, :, :N_STATES]
    valid = np.all(np.isfinite(S), axis=-1)
    S_safe = np.where(valid[..., None], S, 0.0)
    sig = signals(S_safe, ctrl)
    r3sq = np.where(valid, sig["r3"] ** 2, np.nan)
    cum = cumulative_trapezoid(r3sq, t, axis=1, initial=0.0)
    tail_grid = cum[:, -1:] - cum  # ∫_t^{t_f}
    finished = np.atleast_1d(res.status) == 0
    tail_beyond = np.full(len(X), np.nan)
    if finished.any():
        tail_beyond[finished] = closed_form_tail(X[finished], t_final, ctrl)
    V = sig["zPz"] + 2.0 * (tail_grid + tail_beyond[:, None])
    vdot = np.where(valid, sig["vdot"], np.nan)
    scale = sig["x_err"] ** 2 + sig["x_dot"] ** 2 + sig["r3"] ** 2
    out = {k: np.full(len(X), np.nan) for k in CHUNK_KEYS}
    out["status"] = np.atleast_1d(res.status).astype(np.int64)
    for i in range(len(X)):
        T = _r2_entry_time(t, np.where(valid[i], sig["r2"][i], np.inf), R2_THRESHOLD)
        out["T"][i] = T
        out["V0"][i] = V[i, 0]
        out["tail_grid"][i] = tail_grid[i, 0]
        out["tail_beyond"][i] = tail_beyond[i]
        if not np.isfinite(T):
            continue
        after = t >= T
        va = vdot[i, after]
        k = int(np.nanargmax(va))
        out["vdot_max_after"][i] = va[k]
        out["t_vdot_max_after"][i] = t[after][k]
        with np.errstate(invalid="ignore", divide="ignore"):
            out["vdot_rel_max_after"][i] = np.nanmax(va / scale[i, after])
        before = vdot[i, ~after]
        if before.size:
            out["vdot_max_before"][i] = np.nanmax(before)
            out["frac_positive_before"][i] = float(np.mean(before > 0))
    if keep_series:
        out.update(t=t, V=V, vdot=vdot, r2=sig["r2"])
    return out


#: the words of a Lyapunov report
REPORT_DEFINITIONS = {
    "z, r2, r3": "the section-4 coordinates of the paper's law; r2 = -a_y y_dot - b_y y",
    "P": "the solution of A'P + PA = -2I",
    "V": "z'Pz + 2 int_t^inf r3^2 dt (the tail beyond the horizon from the closed form)",
    "V-dot": "2 z'P z-dot - 2 r3^2",
    "T": "the time after which |r2| < 1/10 for good (undetermined: not by the horizon)",
    "violation": "V-dot > 0 at some t >= T on the output grid",
    "guaranteed_r2_bound": "the sharp |r2| below which V-dot < 0 for every r3 (the paper needs 1/10)",
}


class LyapunovResult(dict):
    """What `run_lyapunov` found: a dict {"x0", "data" (per trajectory), "summary", "example" (series
    for the plot)} that renders its own report (`to_markdown`, `report`, `summary_text`).

    ``self["summary"]["wall_time_s"]``, when the caller sets it (the command line does), is in `summary_text`.

    Parameters
    ----------
    x0, data, summary, example
        The items above.

    Raises
    ------
    PvtolInputError
        Never: it holds what the run made.
    """

    def __init__(self, *, x0, data, summary, example):
        super().__init__(x0=x0, data=data, summary=summary, example=example)

    def to_markdown(self) -> str:
        """The results in markdown under a title line.

        Returns
        -------
        str
        """
        from .report import g4 as _g

        s = self["summary"]
        T = s["T"]
        va = s["vdot_max_after_T"]
        ex = s["example"]
        P = s["P"]
        lines = [
            f"# Section 4 numerically: {s['n']:,} trajectories, eps = 0",
            "",
            f"P from A'P + PA = -2I: [[{P[0][0]:.6g}, {P[0][1]:.6g}], [{P[1][0]:.6g}, {P[1][1]:.6g}]]. "
            f"Sharp bound: V-dot < 0 for every r3 whenever |r2| < {s['guaranteed_r2_bound']:.6g} "
            f"(the paper needs 1/10).",
            "",
            f"T (|r2| < 1/10 after): p50 {_g(T['p50'])}, p90 {_g(T['p90'])}, p99 {_g(T['p99'])}, "
            f"p99.9 {_g(T['p99.9'])}, max {_g(T['max'])}, min {_g(T['min'])}; undetermined {T['undetermined']}.",
            "",
            f"max over t >= T of V-dot: largest over all trajectories {_g(va['max'])}; of V-dot / (|z|^2 + r3^2): "
            f"{_g(va['max_relative'])}. **Violations (V-dot > 0 at some t >= T): {s['violations']}.**",
            "",
            f"Before T, V-dot > 0 somewhere on {s['positive_vdot_before_T']['trajectories']:,} trajectories "
            f"(max {_g(s['positive_vdot_before_T']['max'])}): V is not decreasing before T on those, so the "
            f"paper's waiting time T is not vacuous.",
            "",
            f"Paper's example: T = {ex['T']:.4f}, V(0) = {ex['V0']:.6g}, max V-dot after T "
            f"{_g(ex['vdot_max_after'])}, max V-dot before T {_g(ex['vdot_max_before'])}; V-dot formula vs "
            f"gradient of V: relative {_g(ex['vdot_formula_vs_gradient_of_V_rel'])}.",
            "",
            f"Tail of the integral beyond the horizon (closed form): at most "
            f"{_g(s['tail']['beyond_horizon_max'])}. {s['grid_note']}.",
        ]
        for v in s["violation_list"][:20]:
            lines.append(f"- violation: x0 = {v['state']}, t = {v['t']:.4g}, V-dot = {v['vdot']:.4g}, T = {v['T']:.4g}")
        return "\n".join(lines) + "\n"

    def report(self):
        """The run's report (``pvtol.analysis.report.Report``; ``.to_markdown()`` renders report.md).

        Returns
        -------
        Report
        """
        from .report import STATUSES, UNITS, Report, simulation_settings

        s = self["summary"]
        settings = [
            f"{s['n']:,} scrambled-Sobol initial states, seed {s['seed']}, eps = 0, the paper's law",
            "box: " + ", ".join(f"{k} in [{lo:.6g}, {hi:.6g}]" for k, (lo, hi) in s["box"].items()),
            *simulation_settings(s["simulation"]),
        ]
        return Report(
            f"Section 4 numerically: {s['n']:,} trajectories, eps = 0",
            settings,
            self.to_markdown().split("\n", 1)[1],
            {**REPORT_DEFINITIONS, **{f"status {k}": v for k, v in STATUSES.items()}},
            dict(UNITS),
            source="pvtol.analysis.lyapunov.run_lyapunov",
        )

    def summary_text(self) -> str:
        """The run in one line: T's median and maximum, the violations (and the wall time when set).

        Returns
        -------
        str
        """
        s = self["summary"]
        T = s["T"]
        wall = s.get("wall_time_s")
        return (
            f"lyapunov: {s['n']:,} trajectories; T median {T['p50']:.3g}, max {T['max']:.3g}; violations of "
            f"V-dot <= 0 after T: {s['violations']}" + (f"; {wall:.1f} s" if wall is not None else "")
        )


def lyapunov_chunk(payload: dict) -> dict[str, np.ndarray]:
    """A job of run_chunks: `lyapunov_along` on one chunk (controller: the paper's).

    Parameters
    ----------
    payload : dict
        The chunk's initial states under "x0" and keyword arguments of `lyapunov_along`.

    Returns
    -------
    dict of str to numpy.ndarray
        The chunk's per-trajectory results.
    """
    kw = dict(payload)
    return lyapunov_along(kw.pop("x0"), **kw)


#: the simulation settings a Lyapunov run always records (defaults in DEFAULTS)
SIM_KEYS = ("rtol", "atol")
#: what the check sets itself: the paper's plant (eps = 0) and the output grid (dt_out)
FIXED = {"eps": 0.0, "t_eval": "the grid of dt_out"}


def run_lyapunov(
    n: int = DEFAULTS["n"],
    *,
    box=None,
    seed: int = DEFAULTS["seed"],
    t_final: float = DEFAULTS["t_final"],
    dt_out: float = DEFAULTS["dt_out"],
    chunk_size: int = DEFAULTS["chunk_size"],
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
) -> LyapunovResult:
    """Section 4 on n Sobol states (the theorem's box by default) and on the paper's example.

    Parameters
    ----------
    n, box, seed : int, dict, int
        The sample, as in ``theorem.run_theorem``.
    t_final, dt_out : float
        The horizon and the spacing of the output times where V and V̇ are evaluated.
    chunk_size : int
        States per saved chunk.
    folder, resume, progress, scheduler
        As in ``runner.run_chunks``.
    plant, integration, sampling, limits, outcomes
        The simulation's option groups, as in ``pvtol.simulate``; fields not given take the
        check's defaults (rtol, atol in `DEFAULTS`). The check sets eps = 0 and the output times.
    **options
        The groups' fields as flat keywords (``rtol=1e-9``).

    Returns
    -------
    dict
        {"x0", "data" (per trajectory), "summary", "example" (series for the plot)}.

    Raises
    ------
    PvtolInputError
        For an invalid argument or option, or eps/t_eval given.
    """
    from .reproduce import PAPER_X0

    n = _sample_count(n)
    box = check_box(DEFAULT_BOX if box is None else box)
    seed = _seed(seed)
    t_final = finite_float("t_final", t_final, positive=True)
    dt_out = finite_float("dt_out", dt_out, positive=True)
    chunk_size = _count("chunk_size", chunk_size)
    _, given = analysis_options(
        "run_lyapunov",
        {"plant": plant, "integration": integration, "sampling": sampling, "limits": limits, "outcomes": outcomes},
        options,
        defaults={k: DEFAULTS[k] for k in (*SIM_KEYS, "diverge_bound", "max_steps")},
        keys=SIM_KEYS,
        fixed=FIXED,
    )
    sim = {"t_final": t_final, "dt_out": dt_out, **given}
    rows, m = min(n, chunk_size), output_grid(t_final, dt_out).size
    # each chunk keeps some 30 series (states, inputs, V, V-dot and the law's signals) per trajectory
    check_memory(
        f"chunks of {rows} trajectories x {m} output times",
        8.0 * 30 * rows * m,
        f"use a larger {label('dt_out')}, a shorter {label('t_final')} or a smaller {label('chunk_size')}",
    )
    check_sample_size(n, 2 * N_STATES + 2 * len(CHUNK_KEYS))
    X = sobol_states(n, box, seed)
    lyapunov_along(X[:1], **{**sim, "t_final": min(t_final, 10 * dt_out)})  # validate settings before any chunk
    jobs = [{"x0": c, **sim} for c in chunked(X, chunk_size)]
    settings = {"analysis": "lyapunov", "n": n, "box": box, "seed": seed, "chunk_size": chunk_size, **sim}
    data = run_chunks(
        lyapunov_chunk,
        jobs,
        folder=folder,
        settings=settings,
        resume=resume,
        progress=progress,
        scheduler=scheduler,
        desc="lyapunov",
        rows=x0_rows,
    )
    ex = lyapunov_along(np.array([PAPER_X0]), **sim, keep_series=True)
    P = lyapunov_matrix()
    T = data["T"]
    decided = np.isfinite(T)
    viol = np.flatnonzero(decided & (data["vdot_max_after"] > 0))
    from .theorem import percentiles

    example_vdot_fd = np.gradient(ex["V"][0], ex["t"])
    fd_err = math.nan  # the check needs interior output times: at least three
    if ex["t"].size >= 3:
        fd_err = np.nanmax(np.abs(example_vdot_fd[1:-1] - ex["vdot"][0, 1:-1])) / np.nanmax(np.abs(ex["vdot"][0]))
    summary = {
        "claim": "section 4: V = z'Pz + 2 int_t^inf r3^2, A'P + PA = -2I, and dV/dt < 0 once |r2| < 1/10",
        "P": P.tolist(),
        "guaranteed_r2_bound": guaranteed_r2_bound(),
        "r2_threshold": R2_THRESHOLD,
        "n": n,
        "box": box,
        "seed": seed,
        "simulation": {**sim, "eps": 0.0, "method": sim.get("method", "dop853")},
        "statuses": {str(k): int(np.sum(data["status"] == k)) for k in np.unique(data["status"])},
        "T": {
            **percentiles(T),
            "min": float(np.nanmin(T)) if decided.any() else math.nan,
            "undetermined": int((~decided).sum()),
            "zero": int(np.sum(T == 0)),
        },
        "vdot_max_after_T": {
            "max": float(np.nanmax(data["vdot_max_after"])) if decided.any() else math.nan,
            "percentiles": percentiles(data["vdot_max_after"]),
            "max_relative": float(np.nanmax(data["vdot_rel_max_after"])) if decided.any() else math.nan,
        },
        "violations": int(viol.size),
        "violation_list": [
            {
                "state": X[i].tolist(),
                "t": float(data["t_vdot_max_after"][i]),
                "vdot": float(data["vdot_max_after"][i]),
                "T": float(T[i]),
            }
            for i in viol[:100]
        ],
        "positive_vdot_before_T": {
            "trajectories": int(np.sum(data["vdot_max_before"] > 0)),
            "max": float(np.nanmax(data["vdot_max_before"]))
            if np.isfinite(data["vdot_max_before"]).any()
            else math.nan,
        },
        "tail": {
            "grid_part_max": float(np.nanmax(data["tail_grid"])),
            "beyond_horizon_max": float(np.nanmax(data["tail_beyond"])),
            "beyond_horizon_note": f"closed-form estimate of int r3^2 over [t_f, t_f + {TAIL_SPAN:g}]",
        },
        "example": {
            "x0": list(PAPER_X0),
            "T": float(ex["T"][0]),
            "vdot_max_after": float(ex["vdot_max_after"][0]),
            "t_vdot_max_after": float(ex["t_vdot_max_after"][0]),
            "V0": float(ex["V0"][0]),
            "vdot_max_before": float(ex["vdot_max_before"][0]),
            "vdot_formula_vs_gradient_of_V_rel": float(fd_err),
        },
        "grid_note": f"V-dot is checked at the output times (every {dt_out:g} s), not between them",
    }
    return LyapunovResult(x0=X, data=data, summary=summary, example=ex)
