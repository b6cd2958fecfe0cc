"""The edges of the convergence of the paper's example in one parameter, found by a dense check and bisection.

The example's outcome need not be monotone in the parameter: between two grid values it can
flip several times (hold, ε = 0, checked every 1e-4 s: it fails at 0.1406 s, converges again
from 0.1425 to 0.1432 s), so bisecting a grid bracket can land on any crossing. An edge is
therefore found in three steps, on each side of the anchor (the converging grid value nearest
the nominal): (1) outward along the grid to the first grid value that fails; (2) a dense check
of every value anchor ± k δ between the two (δ = ``dense_step``, by default the grid's spacing /
``pvtol.analysis.sweep.DENSE_PER_STEP``), in which the first failure from the anchor is taken;
(3) bisection (`refine_edge`) to ``tol`` between it and the last dense value that converges.
The claim is then: the example converges at every value checked in [anchor, edge]; it fails at
the first failure. Values beyond it that converge again are listed as windows, from the dense
check and from the grid. A failure narrower than δ can hide between dense values: the
resolution is part of every claim (`side_text` states it).

The closed loop at one value of the parameter is the sweep's (``pvtol.analysis.sweep.Setup``);
`edge_side` is what ``pvtol.analysis.sweep.sweep`` runs on each side, and `example_edge` runs it
for the example alone. These names are importable from ``pvtol.analysis.sweep`` too.
"""

from __future__ import annotations

import math

import numpy as np

from .._validate import PvtolInputError, finite_float, label
from .reproduce import PAPER_X0
from .runner import OUTCOMES, chunked
from .sweep import (
    DEFAULT_CONVERGE_TOL,
    DEFAULT_EDGE_TOL,
    DEFAULT_SETTLE_TOL,
    DEFAULT_T_FINAL,
    DENSE_PER_STEP,
    MAX_DENSE,
    PARAMS,
    Setup,
    _run,
    grid_values,
)

#: parameters pvtol.simulate takes per trajectory: their dense checks run batched
BATCHED = ("eps", "gravity")
#: values per batched simulate call of a dense check (bounds the memory of the sweep's REST_DT grid)
DENSE_BATCH = 512
#: how the edges are found, for reports (format with dense_step and tol)
EDGE_METHOD = (
    "from the converging grid value nearest the nominal outward to the first grid failure; every value "
    "between checked at resolution {dense_step:g}; the first failure from the nominal bisected to {tol:g}"
)


def example_outcome(
    setup: Setup,
    *,
    controller="paper",
    x0=PAPER_X0,
    t_final=DEFAULT_T_FINAL,
    converge_tol=DEFAULT_CONVERGE_TOL,
    settle_tol=DEFAULT_SETTLE_TOL,
) -> int:
    """The outcome code (index into OUTCOMES) of one trajectory under setup.

    Parameters
    ----------
    setup : Setup
        The closed loop (``pvtol.analysis.sweep.Setup``).
    controller : str
        The controller's name.
    x0 : sequence of float
        The initial state (default: the paper's).
    t_final, converge_tol, settle_tol : float
        Horizon and tolerances (widened under measurement noise, see ``Setup.ball``).

    Returns
    -------
    int
        0 converged, 1 diverged, 2 left_domain, 3 undecided.

    Raises
    ------
    PvtolInputError
        If the setup or the controller is invalid.
    """
    kw = setup.simulate_kwargs(controller, converge_tol=converge_tol, settle_tol=settle_tol)
    conv, settle = setup.ball(converge_tol, settle_tol)
    out = _run(np.asarray(x0, dtype=float)[None], t_final, kw, setup.equilibrium(controller), conv, settle)
    return int(out["outcome"][0])


def example_outcomes(
    param: str,
    values,
    setup: Setup,
    *,
    controller="paper",
    x0=PAPER_X0,
    t_final=DEFAULT_T_FINAL,
    converge_tol=DEFAULT_CONVERGE_TOL,
    settle_tol=DEFAULT_SETTLE_TOL,
    progress: bool = False,
) -> np.ndarray:
    """The example's outcome code at each of ``values`` of ``param`` (the rest at setup), the same
    as `example_outcome` value by value. eps and gravity (which pvtol.simulate takes per
    trajectory) run batched, DENSE_BATCH values a call; the other parameters one call a value.

    Parameters
    ----------
    param : str
        The parameter (a name of ``pvtol.analysis.sweep.PARAMS``).
    values : array_like
        Its values.
    setup : Setup
        The rest of the closed loop.
    controller, x0, t_final, converge_tol, settle_tol
        As `example_outcome`.
    progress : bool
        Show a progress bar over the values.

    Returns
    -------
    ndarray of int
        One outcome code per value.

    Raises
    ------
    PvtolInputError
        If a value gives an invalid setup.
    """
    from tqdm.auto import tqdm

    values = np.asarray(values, dtype=float).ravel()
    example = dict(controller=controller, x0=x0, t_final=t_final, converge_tol=converge_tol, settle_tol=settle_tol)
    batched = np.full(values.size, param in BATCHED)
    if param == "gravity":  # at g = g_nominal a run stops early at converge_tol; a mismatched one does not
        batched &= values != setup.g_nominal
    codes = np.empty(values.size, dtype=np.int64)
    bar = tqdm(total=values.size, desc=f"dense check of {param}", unit="value", disable=not progress, leave=False)
    for i in np.flatnonzero(~batched):
        codes[i] = example_outcome(setup.with_value(param, values[i]), **example)
        bar.update(1)
    X0 = np.asarray(x0, dtype=float)[None]
    for part in chunked(np.flatnonzero(batched), DENSE_BATCH):
        first = setup.with_value(param, values[part[0]])
        kw = first.simulate_kwargs(controller, converge_tol=converge_tol, settle_tol=settle_tol)
        kw[param] = values[part]
        if param == "gravity":
            eq = np.array([setup.with_value(param, v).equilibrium(controller) for v in values[part]])
        else:
            eq = first.equilibrium(controller)
        codes[part] = _run(X0, t_final, kw, eq, *first.ball(converge_tol, settle_tol))["outcome"]
        bar.update(len(part))
    bar.close()
    return codes


def refine_edge(
    param: str, good: float, bad: float, setup: Setup, *, tol: float = DEFAULT_EDGE_TOL, **example
) -> tuple[float, float, int]:
    """Bisect between a value where the example converges (good) and one where it does not (bad)
    to |bad − good| <= tol. Returns (good, bad, outcome code at bad): every value it checked up to
    good converged, bad is the first it checked that did not. Between good and bad the outcome
    may flip any number of times: bisection finds *a* crossing, so `edge_side` first
    narrows the bracket to one dense step next to the first failure from the nominal.

    Parameters
    ----------
    param : str
        The parameter.
    good, bad : float
        Values where the example converges and where it does not.
    setup : Setup
        The rest of the closed loop.
    tol : float
        The bracket's width at which bisection stops.
    **example
        Keyword arguments of `example_outcome` (controller, x0, t_final, converge_tol, settle_tol).

    Returns
    -------
    (float, float, int)
        The last converging value, the first failing one, the outcome code there.

    Raises
    ------
    PvtolInputError
        If the example does not converge at good or converges at bad.
    """
    bad_code = example_outcome(setup.with_value(param, bad), **example)
    if bad_code == 0 or example_outcome(setup.with_value(param, good), **example) != 0:
        raise PvtolInputError(f"refine_edge: need convergence at {param} = {good:g} and none at {bad:g}")
    while abs(bad - good) > tol:
        mid = 0.5 * (good + bad)
        if mid in (good, bad):
            break
        code = example_outcome(setup.with_value(param, mid), **example)
        if code == 0:
            good = mid
        else:
            bad, bad_code = mid, code
    return good, bad, bad_code


def dense_step_for(values, dense_step: float | None = None) -> float:
    """The dense check's resolution: dense_step, or the grid's mean spacing / DENSE_PER_STEP
    (DEFAULT_EDGE_TOL for a one-value grid, which has nothing to check between).

    Parameters
    ----------
    values : array_like
        The sweep grid.
    dense_step : float, optional
        The resolution asked for (None: the default).

    Returns
    -------
    float

    Raises
    ------
    PvtolInputError
        If dense_step is not a positive finite number or would put more than MAX_DENSE values in
        the grid's span.
    """
    v = np.asarray(values, dtype=float)
    span = float(v.max() - v.min()) if v.size else 0.0
    if dense_step is None:
        return span / (v.size - 1) / DENSE_PER_STEP if span > 0 else DEFAULT_EDGE_TOL
    step = finite_float("dense_step", dense_step, positive=True)
    if span / step > MAX_DENSE:
        raise PvtolInputError(
            f"{label('dense_step')} = {step:g} puts {span / step:.0f} values in the grid's span "
            f"{span:g}; at most {MAX_DENSE}: use a larger --dense-step"
        )
    return step


def _windows(values: np.ndarray, ok: np.ndarray) -> list[list[float]]:
    """The runs of consecutive ok values, as [low, high], in the order of values."""
    flips = np.flatnonzero(np.diff(np.concatenate([[0], np.asarray(ok, dtype=int), [0]])))
    return [sorted([float(values[a]), float(values[b - 1])]) for a, b in zip(flips[::2], flips[1::2])]


def edge_side(
    param: str,
    outward,
    codes,
    setup: Setup,
    *,
    dense_step: float,
    tol: float = DEFAULT_EDGE_TOL,
    progress: bool = False,
    **example,
) -> dict:
    """The edge on one side. outward: grid values from the anchor (where the example converges)
    outward, codes: the example's outcome at each. Walks to the first grid failure, checks every
    value anchor ± k dense_step before it (to the grid's end if none fails), takes the first
    dense failure and bisects between it and the dense value before it to tol.

    Parameters
    ----------
    param : str
        The parameter.
    outward : array_like
        Grid values from the anchor outward (the example converges at the first).
    codes : array_like
        The example's outcome code at each.
    setup : Setup
        The rest of the closed loop.
    dense_step : float
        The dense check's resolution.
    tol : float
        The bisection's tolerance.
    progress : bool
        Show a progress bar over the dense check.
    **example
        Keyword arguments of `example_outcome`.

    Returns
    -------
    dict
        {"anchor", "dense_step", "dense_checked": how many dense values were simulated, "value":
        the edge (None: every value checked to the grid's end converges), "converges_to_grid_end"
        (that end, when value is None), "first_failure", "beyond": the outcome there, "grid":
        [last converging, first failing grid value] (None: none fails), "reconverging": {"dense":
        [[low, high], ...], "grid": [...]}: the windows beyond the first failure where the example
        converges again, outward, on the dense check and on the grid}.

    Raises
    ------
    PvtolInputError
        If a value gives an invalid setup.
    """
    outward = np.asarray(outward, dtype=float)
    codes = np.asarray(codes)
    anchor = float(outward[0])
    fails = np.flatnonzero(codes != 0)
    j = int(fails[0]) if fails.size else len(outward) - 1
    end = float(outward[j])
    n = max(0, math.ceil(abs(end - anchor) / dense_step - 1e-9) - 1)
    lattice = anchor + math.copysign(dense_step, end - anchor) * np.arange(1, n + 1)
    lattice = np.array([float(f"{x:.15g}") for x in lattice])  # 0.1425, not 0.14250000000000002
    dense = np.concatenate([[anchor], lattice, [end]])
    dense_codes = np.concatenate(
        [[0], example_outcomes(param, lattice, setup, progress=progress, **example), [codes[j]]]
    )
    out = {
        "anchor": anchor,
        "dense_step": dense_step,
        "dense_checked": int(n),
        "value": None,
        "converges_to_grid_end": None,
        "first_failure": None,
        "beyond": None,
        "grid": [float(outward[j - 1]), end] if fails.size else None,
    }
    f = np.flatnonzero(dense_codes != 0)
    if f.size == 0:
        return {**out, "converges_to_grid_end": end, "reconverging": {"dense": [], "grid": []}}
    f = int(f[0])
    good, bad, code = refine_edge(param, float(dense[f - 1]), float(dense[f]), setup, tol=tol, **example)
    return {
        **out,
        "value": good,
        "first_failure": bad,
        "beyond": OUTCOMES[code],
        "reconverging": {
            "dense": _windows(dense[f + 1 :], dense_codes[f + 1 :] == 0),
            "grid": _windows(outward[j + 1 :], codes[j + 1 :] == 0),
        },
    }


def find_edges(
    param: str,
    values: np.ndarray,
    codes: np.ndarray,
    setup: Setup,
    tol: float,
    dense_step: float,
    example: dict,
    progress: bool = False,
) -> dict:
    """Both edges of a sweep: from the anchor, the converging grid value nearest the nominal (the
    largest or smallest converging one for a nominal ±inf), `edge_side` downward and upward.

    Parameters
    ----------
    param : str
        The swept parameter.
    values : ndarray
        The grid.
    codes : ndarray
        The example's outcome code at each grid value.
    setup : Setup
        The rest of the closed loop.
    tol : float
        The bisection's tolerance.
    dense_step : float
        The dense check's resolution.
    example : dict
        Keyword arguments of `example_outcome`.
    progress : bool
        Show progress bars over the dense checks.

    Returns
    -------
    dict
        {"anchor" (None: the example converges at no grid value), "lower", "upper" (`edge_side`'s
        dicts), "tol", "dense_step", "method" (EDGE_METHOD in words)}.

    Raises
    ------
    PvtolInputError
        If a value gives an invalid setup.
    """
    spec = PARAMS[param]
    out = {
        "anchor": None,
        "lower": None,
        "upper": None,
        "tol": tol,
        "dense_step": dense_step,
        "method": EDGE_METHOD.format(dense_step=dense_step, tol=tol),
    }
    order = np.argsort(values, kind="stable")
    values, codes = values[order], codes[order]
    conv = np.flatnonzero(codes == 0)
    if conv.size == 0:
        return out
    if math.isinf(spec.nominal):
        anchor = int(conv[-1] if spec.nominal > 0 else conv[0])
    else:
        anchor = int(conv[np.argmin(np.abs(values[conv] - spec.nominal))])
    out["anchor"] = float(values[anchor])
    for side, part in (("lower", slice(anchor, None, -1)), ("upper", slice(anchor, None))):
        out[side] = edge_side(
            param, values[part], codes[part], setup, dense_step=dense_step, tol=tol, progress=progress, **example
        )
    return out


def _interval(w) -> str:
    return f"{w[0]:.6g}" if w[0] == w[1] else f"[{w[0]:.6g}, {w[1]:.6g}]"


def side_text(side: str, e: dict, max_windows: int | None = 3) -> str:
    """One side of an edge in words (at most max_windows re-converging windows of each kind).

    Parameters
    ----------
    side : str
        "lower" or "upper" (the line's label).
    e : dict
        `edge_side`'s dict.
    max_windows : int or None
        Most windows listed of each kind (None: every one).

    Returns
    -------
    str
        Raises nothing for an `edge_side` dict.
    """
    span = sorted([e["anchor"], e["value"] if e["value"] is not None else e["converges_to_grid_end"]])
    claim = f"every value in [{span[0]:.6g}, {span[1]:.6g}] converges at resolution {e['dense_step']:g}"
    if e["value"] is None:
        return f"{side}: converges to the grid's end {span[side == 'upper']:.6g}" + (
            f" ({claim})" if span[0] < span[1] else ""
        )
    again = []
    for kind in ("dense", "grid"):
        w = e["reconverging"][kind]
        if w:
            shown = ", ".join(_interval(x) for x in w[:max_windows])
            more = f" and {len(w) - max_windows} more" if max_windows is not None and len(w) > max_windows else ""
            again.append(f"{shown}{more} on the {'dense check' if kind == 'dense' else 'grid'}")
    again = ("converges again in " + "; ".join(again)) if again else "no value checked beyond it converges again"
    return f"{side}: {e['value']:.6g} (first failure {e['first_failure']:.6g}: {e['beyond']}; {again}; {claim})"


def example_edge(
    param: str,
    *,
    start: float,
    stop: float,
    step: float,
    setup: Setup = Setup(),
    tol: float = DEFAULT_EDGE_TOL,
    dense_step: float | None = None,
    **example,
) -> dict:
    """The paper's example only: the edge from ``start`` (which must converge) toward ``stop``
    on the grid start, start ± step, …, stop, found as a sweep's (`edge_side`: first grid
    failure, dense check at resolution dense_step, default step / DENSE_PER_STEP, bisection to
    tol).

    Parameters
    ----------
    param : str
        The parameter.
    start, stop, step : float
        The grid.
    setup : Setup
        The rest of the closed loop.
    tol : float
        The bisection's tolerance.
    dense_step : float, optional
        The dense check's resolution (default: step / DENSE_PER_STEP).
    **example
        Keyword arguments of `example_outcome`.

    Returns
    -------
    dict
        `edge_side`'s dict with "param", "setup", "grid": [start, stop, step] and
        "last_converging": the farthest grid value that converges.

    Raises
    ------
    PvtolInputError
        If the grid is invalid or the example does not converge at start.
    """
    values = grid_values(min(start, stop), max(start, stop), step)
    if start > stop:
        values = values[::-1]
    dense_step = dense_step_for(values, dense_step)
    codes = example_outcomes(param, values, setup, **example)
    if codes[0] != 0:
        raise PvtolInputError(f"the example does not converge at the start {param} = {values[0]:g}")
    side = edge_side(param, values, codes, setup, dense_step=dense_step, tol=tol, **example)
    return {
        "param": param,
        "setup": setup.to_dict(),
        "grid": [float(values[0]), float(values[-1]), float(step)],
        "last_converging": float(values[np.flatnonzero(codes == 0)[-1]]),
        **side,
    }


def largest_hold(
    eps: float = 0.0,
    *,
    step: float = 0.001,
    stop: float = 0.5,
    tol: float = DEFAULT_EDGE_TOL,
    dense_step: float | None = None,
    **example,
) -> dict:
    """Largest sample-and-hold period h (zero-order hold, first sample at t = 0) up to which the
    paper's example converges at every h checked, for a plant with ε: `example_edge` from
    h = step toward stop (the outcome flips back and forth beyond it: see "reconverging").

    Parameters
    ----------
    eps : float
        The plant's ε.
    step, stop : float
        The grid of h.
    tol : float
        The bisection's tolerance.
    dense_step : float, optional
        The dense check's resolution.
    **example
        Keyword arguments of `example_outcome`.

    Returns
    -------
    dict
        `example_edge`'s dict.

    Raises
    ------
    PvtolInputError
        If the grid is invalid or the example does not converge at h = step.
    """
    return example_edge(
        "hold", start=step, stop=stop, step=step, setup=Setup(eps=eps), tol=tol, dense_step=dense_step, **example
    )


__all__ = [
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
]
