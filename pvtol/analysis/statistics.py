"""The summary statistics of a theorem run, in memory or streamed in blocks of rows.

Percentiles of the per-trajectory quantities, the worst trajectory of each, and how the peak
inputs grow as θ0 approaches the law's singularity at ±π/2 (`peak_growth`: a table over
log-spaced bins of δ = π/2 − |θ0| and fitted log-log slopes). `summary_statistics` computes them
in memory up to ``pvtol.analysis._stream.IN_MEMORY_ROWS`` states and above that in blocks with
the same results (``pvtol.analysis._stream``: exact order statistics), so that the memory of a
run does not grow with its size.
"""

from __future__ import annotations

import math

import numpy as np

from .._validate import PvtolInputError
from . import _stream

HALF_PI = math.pi / 2
#: percentiles reported for the peaks and the settling time
PERCENTILES = (50.0, 90.0, 99.0, 99.9, 100.0)
#: peak-growth fit: bins whose upper edge is at most this δ and that hold at least FIT_MIN_COUNT
FIT_DELTA_MAX = 0.1
FIT_MIN_COUNT = 10


def percentiles(values) -> dict[str, float]:
    """p50, p90, p99, p99.9 and max of the finite values (NaN when there are none).

    Parameters
    ----------
    values : array_like
        Numbers; NaN and infinite ones are left out.

    Returns
    -------
    dict
        {"p50", "p90", "p99", "p99.9", "max"} -> float (np.percentile, linear interpolation).
        Raises nothing.
    """
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    names = ("p50", "p90", "p99", "p99.9", "max")
    if v.size == 0:
        return {k: math.nan for k in names}
    return dict(zip(names, (float(q) for q in np.percentile(v, PERCENTILES))))


def delta_bins(delta) -> np.ndarray:
    """Log-spaced bin edges of δ = π/2 − |θ0|: two per decade (…, 1e-3, 3.16e-3, 1e-2, …), from
    below the smallest δ up to π/2.

    Parameters
    ----------
    delta : array_like
        Distances π/2 − |θ0|; those not finite and positive are left out.

    Returns
    -------
    ndarray
        Increasing edges, the last one π/2.

    Raises
    ------
    PvtolInputError
        If no value is finite and positive.
    """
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

    Rows: log-spaced bins of δ = π/2 − |θ0| (`delta_bins`) with the count and the median,
    99th percentile and maximum of each peak. Slopes: least-squares lines of log10(peak) against
    log10(δ) — through the bin medians and through the bin maxima (at each bin's geometric
    centre), over the near-edge bins (upper edge ≤ FIT_DELTA_MAX, count ≥ FIT_MIN_COUNT), and
    through every trajectory with δ ≤ FIT_DELTA_MAX. A slope −p says peak ∝ δ^−p.

    What to expect, from the closed forms: ν̇1(0) = sec²θ0 θ̇0 + ṙ1(0)/g ~ θ̇0/δ², so ν1, x and
    tan θ = ν1 − r1/g reach ~δ^−2, hence u1 = (g + r2)/cos θ ~ δ^−2; where tan θ then swings
    through 0 at a rate Ṫ ~ δ^−2, u2 = θ̈ = T̈/(1+T²) − 2TṪ²/(1+T²)² reaches ~δ^−4.

    Parameters
    ----------
    theta0 : array_like
        Initial angles θ0 (N,).
    peak_u1, peak_u2 : array_like
        Peaks of |u1| and |u2| of the same trajectories (N,); non-finite ones are left out of
        the statistics.

    Returns
    -------
    dict
        "bins": one dict per bin (delta_lo, delta_hi, count, median_u1, p99_u1, max_u1, and the
        same for u2); "slopes": {"u1", "u2"} -> {"median", "max", "all_points"};
        "fit_delta_max", "fit_min_count", "fit_bins".

    Raises
    ------
    PvtolInputError
        If no θ0 has |θ0| < π/2 (no δ to bin).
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
                (float(np.median(v)), float(np.percentile(v, 99)), float(v.max())) if v.size else (math.nan,) * 3
            )
        rows.append(row)
    centre = np.array([math.sqrt(r["delta_lo"] * r["delta_hi"]) for r in rows])
    use = np.array([r["delta_hi"] <= FIT_DELTA_MAX * (1 + 1e-12) and r["count"] >= FIT_MIN_COUNT for r in rows])
    near = delta <= FIT_DELTA_MAX
    slopes = {}
    for name, v in (("u1", p1), ("u2", p2)):
        med = np.array([r[f"median_{name}"] for r in rows])
        mx = np.array([r[f"max_{name}"] for r in rows])
        slopes[name] = {
            "median": _fit_slope(centre[use], med[use]),
            "max": _fit_slope(centre[use], mx[use]),
            "all_points": _fit_slope(delta[near], v[near]),
        }
    return {
        "bins": rows,
        "slopes": slopes,
        "fit_delta_max": FIT_DELTA_MAX,
        "fit_min_count": FIT_MIN_COUNT,
        "fit_bins": int(use.sum()),
    }


#: the per-trajectory quantities whose percentiles the summary reports
PERCENTILE_KEYS = (
    "peak_u1",
    "peak_u2",
    "settling_time",
    "converge_time",
    "max_abs_theta",
    "max_abs_x",
    "max_abs_x_dot",
    "n_steps",
)
WORST_KEYS = ("peak_u1", "peak_u2", "settling_time", "max_abs_theta", "max_abs_x", "max_abs_x_dot")


def summary_statistics(X, data: dict, outcome, *, in_memory_rows: int | None = None, block: int | None = None) -> dict:
    """The summary's percentiles, not_settled, worst and peak_growth from the per-state arrays.

    Up to ``in_memory_rows`` states they are computed in memory by `percentiles` and
    `peak_growth`; above, in blocks of ``block`` rows with the same results (exact order
    statistics; the all-points slopes from running sums, equal to np.polyfit's to rounding), so
    that memory does not grow with n.

    Parameters
    ----------
    X : ndarray or memmap, shape (N, 6)
        The initial states.
    data : dict
        Per-state columns (N,) of the theorem's chunks (pvtol.analysis.theorem.CHUNK_KEYS):
        arrays or memory maps.
    outcome : ndarray or memmap, shape (N,)
        Outcome codes (0: converged).
    in_memory_rows : int, optional
        Most states reduced in memory (default ``pvtol.analysis._stream.IN_MEMORY_ROWS``).
    block : int, optional
        Rows per block of a streamed reduction (default ``pvtol.analysis._stream.BLOCK``).

    Returns
    -------
    dict
        "percentiles" (per PERCENTILE_KEYS), "not_settled", "worst" (per WORST_KEYS: value and
        state), "peak_growth" (`peak_growth`'s dict).

    Raises
    ------
    PvtolInputError
        If no θ0 has |θ0| < π/2 (from `peak_growth`).
    """
    n = len(outcome)
    in_memory_rows = _stream.IN_MEMORY_ROWS if in_memory_rows is None else in_memory_rows
    block = _stream.BLOCK if block is None else block
    if n <= in_memory_rows:  # a column or three at a time (copies; memory maps released after each)

        def col(k):
            if k == "converge_time":
                return np.where(
                    _stream.read(outcome, slice(None)) == 0, _stream.read(data["t_end"], slice(None)), np.nan
                )
            return _stream.read(data[k], slice(None))

        pct = {k: percentiles(col(k)) for k in PERCENTILE_KEYS}
        not_settled = int(np.sum(~np.isfinite(col("settling_time"))))
        worst = {}
        for key in WORST_KEYS:
            v = np.where(np.isfinite(col(key)), col(key), -np.inf)
            worst[key] = (
                {"value": math.nan, "state": None}
                if not np.isfinite(v).any()
                else {"value": float(v[np.argmax(v)]), "state": _stream.read(X, int(np.argmax(v))).tolist()}
            )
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
        worst[key] = (
            {"value": math.nan, "state": None}
            if at is None
            else {"value": float(best), "state": _stream.read(X, at).tolist()}
        )
    not_settled = sum(
        int(np.sum(~np.isfinite(_stream.read(data["settling_time"], b)))) for b in _stream.blocks(n, block)
    )
    return {
        "percentiles": {k: dict(zip(names, row)) for k, row in zip(PERCENTILE_KEYS, table)},
        "not_settled": not_settled,
        "worst": worst,
        "peak_growth": peak_growth_streamed(
            lambda b: _stream.read(X, (b, 2)), data["peak_u1"], data["peak_u2"], n, block
        ),
    }


def _median(stats, g, count):
    """np.median of a group from its order statistics (the mean of the middle two when even)."""
    hi = count // 2
    if count % 2:
        return stats[(g, hi)]
    return float((np.float64(stats[(g, hi - 1)]) + np.float64(stats[(g, hi)])) / 2)


def peak_growth_streamed(theta0, peak_u1, peak_u2, n: int, block: int = _stream.BLOCK) -> dict:
    """`peak_growth` in blocks of rows: the same table (exact medians, 99th percentiles and
    maxima per bin); the all-points slopes from centred running sums instead of np.polyfit.

    Parameters
    ----------
    theta0 : callable
        ``theta0(block_slice)`` gives θ0 of those rows.
    peak_u1, peak_u2 : ndarray or memmap
        The peaks, (n,).
    n : int
        Number of rows.
    block : int
        Rows per block.

    Returns
    -------
    dict
        As `peak_growth`.

    Raises
    ------
    PvtolInputError
        If no θ0 has |θ0| < π/2.
    """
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
        return (
            np.concatenate([p1, p2]),
            np.concatenate([np.where(np.isfinite(p1), which, -1), np.where(np.isfinite(p2), which + nb, -1)]),
        )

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
        slopes[name] = {
            "median": _fit_slope(centre[use], med[use]),
            "max": _fit_slope(centre[use], mx[use]),
            "all_points": all_points,
        }
    return {
        "bins": rows,
        "slopes": slopes,
        "fit_delta_max": FIT_DELTA_MAX,
        "fit_min_count": FIT_MIN_COUNT,
        "fit_bins": int(use.sum()),
    }


__all__ = [
    "FIT_DELTA_MAX",
    "FIT_MIN_COUNT",
    "PERCENTILES",
    "PERCENTILE_KEYS",
    "WORST_KEYS",
    "delta_bins",
    "peak_growth",
    "peak_growth_streamed",
    "percentiles",
    "summary_statistics",
]
