"""The independent check of Theorem 1 runs: section 4 of the paper without the 6-state simulator.

With ε = 0, y and ν1 are in closed form (``pvtol.analysis.closed_form``) and x obeys the linear
time-varying equation

    ẍ = r1 (1 + r2/g) − ν1 (g + r2),   r1 = −a_x ẋ − b_x (x − x*),   r2(t) = −a_y ẏ − b_y (y − y*)

`ltv_reference` integrates that 2-state system with scipy (DOP853, rtol = atol = 1e-12) and
`ltv_check` compares it with the full simulation in x, ẋ, y and θ (tan θ = ν1 − r1/g) at a few
times. `check_subsample` picks the states a theorem run checks: a prefix of its Sobol sample
and the states closest to the law's singularity.
"""

from __future__ import annotations

import math

import numpy as np

from ..controllers import PaperController
from ..model import N_STATES
from ..simulation import simulate
from . import _stream
from . import closed_form as _cf

HALF_PI = math.pi / 2
#: times of the independent check; relative disagreement above CHECK_TOL is flagged
CHECK_TIMES = (0.5, 1.0, 2.0, 5.0, 10.0, 20.0)
CHECK_TOL = 1e-5
#: the simulation settings `ltv_check` uses unless told: those of a default theorem run
#: (pvtol.analysis.theorem.DEFAULTS)
SIMULATION = dict(rtol=1e-8, atol=1e-10, max_steps=200_000, diverge_bound=1e12)


def _free(a, b, q0, qd0, t):
    """Free response of q̈ + a q̇ + b q = 0 at one time t for arrays of initial values."""
    ec, es = _cf._kernels(a, b, np.asarray(float(t)))
    m = 0.5 * a
    return q0 * ec + (qd0 + m * q0) * es, qd0 * ec - (m * qd0 + b * q0) * es


def ltv_reference(
    X0, times, controller: PaperController | None = None, *, rtol: float = 1e-12, atol: float = 1e-12
) -> dict[str, np.ndarray]:
    """x, ẋ, y, θ at ``times`` for ε = 0 without the 6-state simulator (section 4 of the paper).

    y and ν1 are the closed-form free responses (``pvtol.analysis.closed_form``); x obeys the
    2-state linear time-varying system ẍ = r1 (1 + r2/g) − ν1 (g + r2), r1 = −a_x ẋ − b_x (x − x*),
    integrated by scipy's DOP853 (all states of X0 at once, each component with its own error
    weight). θ = arctan(ν1 − r1/g).

    Parameters
    ----------
    X0 : array_like, shape (N, 6) or (6,)
        Initial states (x, y, θ, ẋ, ẏ, θ̇).
    times : array_like
        Increasing times at which to report, the last one the end of the integration.
    controller : PaperController, optional
        The law whose gains, model and target define the closed loop (default: the paper's).
    rtol, atol : float
        Tolerances of scipy's DOP853.

    Returns
    -------
    dict
        "x", "x_dot", "y", "theta": arrays (N, len(times)).

    Raises
    ------
    RuntimeError
        If scipy's integration fails (not expected for this linear system).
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


def ltv_check(
    X0,
    times=CHECK_TIMES,
    *,
    rtol: float = SIMULATION["rtol"],
    atol: float = SIMULATION["atol"],
    tol: float = CHECK_TOL,
    max_steps: int = SIMULATION["max_steps"],
    diverge_bound: float = SIMULATION["diverge_bound"],
) -> dict:
    """Compare the full simulation (ε = 0, at the given tolerances) with `ltv_reference`.

    Disagreement of a quantity q of one state: |q_sim − q_ref| / (1 + max_t |q_ref|) over the
    check times (relative to the size of that state's excursion, absolute near zero). States
    whose disagreement exceeds ``tol`` in any quantity are listed.

    Parameters
    ----------
    X0 : array_like, shape (N, 6) or (6,)
        Initial states.
    times : sequence of float
        Increasing check times (default CHECK_TIMES).
    rtol, atol : float
        Tolerances of the simulation checked (``pvtol.simulate``'s).
    tol : float
        Relative disagreement above which a state is listed.
    max_steps, diverge_bound
        Settings of the simulation checked (``pvtol.simulate``'s).

    Returns
    -------
    dict
        "n", "times", "tol", "rtol", "atol"; "max_rel" and "max_abs" per quantity (x, y, theta,
        x_dot); "worst_abs_at" (state, time, simulated and reference value of the largest
        absolute disagreement per quantity); "n_disagree", "disagree_states", "disagree_rel";
        "worst_rel" (N,): each state's largest relative disagreement.

    Raises
    ------
    PvtolInputError
        If the simulation settings are invalid (from ``pvtol.simulate``).
    """
    X = np.atleast_2d(np.asarray(X0, dtype=float))
    times = np.asarray(times, dtype=float)
    ref = ltv_reference(X, times)
    res = simulate(
        X, float(times[-1]), t_eval=times, rtol=rtol, atol=atol, max_steps=max_steps, diverge_bound=diverge_bound
    )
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
        where[name] = {
            "state": X[i].tolist(),
            "t": float(times[j]),
            "sim": float(sim[i, j, k]),
            "ref": float(ref[name][i, j]),
        }
    worst = np.max(np.stack([per[k] for k in cols]), axis=0)
    bad = np.flatnonzero(worst > tol)
    return {
        "n": len(X),
        "times": times.tolist(),
        "tol": tol,
        "rtol": rtol,
        "atol": atol,
        "max_rel": {k: float(np.max(v)) for k, v in per.items()},
        "max_abs": absmax,
        "worst_abs_at": where,
        "n_disagree": int(bad.size),
        "disagree_states": X[bad].tolist(),
        "disagree_rel": worst[bad].tolist(),
        "worst_rel": worst,
    }


def check_subsample(X: np.ndarray, n_check: int, n_edge: int) -> np.ndarray:
    """Indices of the independent check: the first n_check states (a Sobol prefix, well spread)
    and the n_edge states with θ0 closest to ±π/2 (the hardest corner).

    Parameters
    ----------
    X : ndarray, shape (N, 6)
        The run's initial states.
    n_check : int
        How many of the first states to take.
    n_edge : int
        How many of the states with the smallest π/2 − |θ0| to add (ties: the lower index).

    Returns
    -------
    ndarray of int
        Sorted distinct row indices into X. Raises nothing for valid arrays.
    """
    first = np.arange(min(n_check, len(X)))
    delta = HALF_PI - np.abs(X[:, 2])
    edge = np.argsort(delta, kind="stable")[:n_edge]
    return np.unique(np.concatenate([first, edge]))


def check_subsample_streamed(X, n_check: int, n_edge: int, block: int = _stream.BLOCK) -> np.ndarray:
    """`check_subsample` in blocks of rows (the same indices: ties broken by index, as a stable sort).

    Parameters
    ----------
    X : ndarray or memmap, shape (N, 6)
        The run's initial states (a memory map of a streamed run).
    n_check, n_edge : int
        As `check_subsample`.
    block : int
        Rows read at a time.

    Returns
    -------
    ndarray of int
        The indices `check_subsample` gives. Raises nothing for valid arrays.
    """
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


__all__ = [
    "CHECK_TIMES",
    "CHECK_TOL",
    "SIMULATION",
    "check_subsample",
    "check_subsample_streamed",
    "ltv_check",
    "ltv_reference",
]
