"""Figures of the controller comparison: grouped bars per metric.

A diverging controller must not flatten the others. The scale of each panel is therefore set by
the values that can be compared:

- fractions: a fixed linear axis [0, 1];
- settling times (bounded by the horizon): linear, from 0 to the largest finite value;
- peak inputs and effort (unbounded): set by the *converging* pairs, the (controller, case)
  pairs whose whole sample converged (``converged_fraction == 1``; all finite values when there
  is none). Log when those are all > 0, from the decade below their minimum to one to two decades
  above their maximum; linear otherwise.

A value beyond the axis (a diverging pair's 1e16, or inf) is drawn to the edge, hatched, with a
triangle at the edge and its value written in the bar; a NaN (no value: e.g. no converged state
to time) is a cross on the axis with "NaN" written. Nothing is dropped silently.
"""

from __future__ import annotations

import math

import numpy as np

from . import _figure
from ._labels import label, symbol
from .roa import OKABE_ITO

#: the metrics drawn: (table key, axis label, scale kind: "fraction", "time" or "unbounded")
BAR_METRICS = (
    ("converged_fraction", label("converged_fraction", suffix=" (sample)"), "fraction"),
    ("roa_converged_fraction", label("converged_fraction", suffix=" (ROA slice)"), "fraction"),
    ("settling_median", label("settling_time", prefix="median "), "time"),
    ("peak_u1", label("peak_u1", prefix="worst "), "unbounded"),
    ("peak_u2", label("peak_u2", prefix="worst "), "unbounded"),
    ("effort_median", label("effort", prefix="median "), "unbounded"),
)
#: bar colours, one per controller (Okabe–Ito, colour-blind safe), repeated beyond eight
BAR_COLORS = tuple(
    OKABE_ITO[c]
    for c in ("blue", "orange", "bluish green", "vermillion", "reddish purple", "sky blue", "yellow", "black")
)
#: the box behind a written value (readable on a hatched bar)
_BOX = dict(boxstyle="round,pad=0.15", facecolor="white", edgecolor="none", alpha=0.85)
#: gid of the markers of values beyond the axis, and of NaN values
BEYOND, NO_VALUE = "beyond-axis", "no-value"


def _text(v: float) -> str:
    if math.isnan(v):
        return "NaN"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return f"{v:.3g}"


def case_label(case: str) -> str:
    """A case's tick label: its name, with ε written as everywhere ("eps=0.5" -> "ε = 0.5")."""
    if case.startswith("eps="):
        return f"{symbol('eps')} = {case[4:]}"
    return case


def axis_limits(values, kind: str, reference=None) -> tuple[str, float, float]:
    """(scale, lower, upper) of a panel of ``kind`` for ``values`` (any shape), the scale set by
    the values where ``reference`` (a boolean mask of the same shape) is true (see the module's
    docstring)."""
    v = np.asarray(values, dtype=float)
    if kind == "fraction":
        return "linear", 0.0, 1.05
    ok = np.isfinite(v)
    if kind == "unbounded" and reference is not None and np.any(ok & reference):
        ok &= reference
    ref = v[ok]
    if ref.size == 0:
        return "linear", 0.0, 1.0
    if kind == "unbounded" and np.all(ref > 0):
        lo = 10.0 ** math.floor(math.log10(ref.min() / 1.5))
        hi = 10.0 ** (math.ceil(math.log10(ref.max())) + 1)
        return "log", lo, hi
    lo = min(0.0, float(ref.min()) * 1.15)
    hi = float(ref.max()) * 1.15 if ref.max() > 0 else 1.0
    return "linear", lo, hi


def _bars(ax, xs, values, width, *, color, name, scale, lo, hi) -> None:
    """One controller's bars; values outside [lo, hi] clipped to the edge and marked, NaN marked."""
    bottom = lo if scale == "log" else 0.0
    values = np.asarray(values, dtype=float)
    clipped = np.clip(np.nan_to_num(values, nan=bottom, posinf=hi, neginf=lo), lo, hi)
    beyond = np.isfinite(values) & ((values > hi) | (values < lo)) | np.isinf(values)
    bars = ax.bar(xs, clipped - bottom, width, bottom=bottom, color=color, label=name, edgecolor="0.25", linewidth=0.3)
    for bar, x, v, out in zip(bars, xs, values, beyond):
        if math.isnan(v):
            ax.plot([x], [lo], marker="x", color="k", markersize=5, linestyle="none", clip_on=False, gid=NO_VALUE)
            ax.annotate(
                "NaN",
                (x, lo),
                xytext=(0, 5),
                textcoords="offset points",
                rotation=90,
                ha="center",
                va="bottom",
                fontsize=6,
                bbox=_BOX,
            )
        elif out:
            bar.set_hatch("///")
            edge = hi if v > hi else lo
            ax.plot(
                [x],
                [edge],
                marker="^" if v > hi else "v",
                color="k",
                markersize=5,
                linestyle="none",
                clip_on=False,
                gid=BEYOND,
            )
            ax.annotate(
                _text(v),
                (x, edge),
                xytext=(0, -6 if v > hi else 6),
                textcoords="offset points",
                rotation=90,
                ha="center",
                va="top" if v > hi else "bottom",
                fontsize=6,
                bbox=_BOX,
            )


def plot_comparison(comparison, *, figsize=(12.0, 10.0), axes=None):
    """Grouped bars: for each metric a panel, cases along x, one bar per controller. ``axes``:
    six Axes in BAR_METRICS order. Scales as the module's docstring says. Returns the Figure."""
    from matplotlib.lines import Line2D

    fig, cells, owned = _figure.panel_axes(
        axes, len(BAR_METRICS), nrows=3, ncols=2, figsize=figsize, what=", ".join(m for m, _, _ in BAR_METRICS)
    )
    n_c, n_k = len(comparison.controllers), len(comparison.cases)
    width = 0.8 / n_c
    x = np.arange(n_k)
    conv = np.asarray(comparison.table.get("converged_fraction", np.ones((n_c, n_k))), dtype=float)
    reference = conv == 1.0
    marked = set()
    for ax, (metric, ylabel, kind) in zip(cells, BAR_METRICS):
        values = np.asarray(comparison.table[metric], dtype=float)
        scale, lo, hi = axis_limits(values, kind, reference)
        ax.set_yscale(scale)
        for i, name in enumerate(comparison.controllers):
            _bars(
                ax,
                x + (i - (n_c - 1) / 2) * width,
                values[i],
                width,
                color=BAR_COLORS[i % len(BAR_COLORS)],
                name=name,
                scale=scale,
                lo=lo,
                hi=hi,
            )
        ax.set_ylim(lo, hi)
        marked |= {line.get_gid() for line in ax.lines}
        ax.set_xticks(x, [case_label(c) for c in comparison.cases], rotation=30, ha="right", fontsize=8)
        ax.set_ylabel(ylabel, fontsize=9)
        ax.set_xlabel(label("case"), fontsize=8)  # every panel has its own case ticks
        ax.grid(True, axis="y", alpha=0.3)
    handles, labels = cells[0].get_legend_handles_labels()
    style = dict(color="k", linestyle="none", markersize=5)
    if BEYOND in marked:
        handles.append(Line2D([], [], marker="^", label="beyond the axis (value written)", **style))
    if NO_VALUE in marked:
        handles.append(Line2D([], [], marker="x", label="NaN (no value)", **style))
    labels = [h.get_label() for h in handles]
    _figure.legend_below(fig, cells[0], handles, labels, owned=owned, ncols=min(len(handles), 5))
    _figure.title(
        fig,
        cells[0],
        f"Controllers on one suite: {comparison.n_sample} sampled states, "
        f"{comparison.roa_resolution}×{comparison.roa_resolution} ROA slice",
        owned,
    )
    return fig


__all__ = ["plot_comparison", "axis_limits", "case_label", "BAR_METRICS", "BAR_COLORS", "BEYOND", "NO_VALUE"]
