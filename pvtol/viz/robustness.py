"""Figures of the robustness analyses: the ε margin (eigenvalues against ε, root locus),
one-parameter sweeps (each metric against the parameter) and the actuator-limits map. Each draws
on ``ax``/``axes`` (default: a new pyplot figure) and returns the Figure; labels come from
`pvtol.viz._labels`.

The input panels of a sweep (peak |u1|, min u1, peak |u2|) use a linear or a log axis, never
symlog (which hides where its linear part ends): log when every plotted value is > 0 and they
span more than two decades (max/min > 100, `LOG_SPAN`), linear otherwise.
"""

from __future__ import annotations

import math

import numpy as np

from .._validate import PvtolInputError
from . import _figure
from ._labels import label, symbol
from .roa import OUTCOME_COLORS

#: the span (max/min of the plotted values) beyond which a sweep's input panel is logarithmic
LOG_SPAN = 100.0


def plot_margin(result, *, title: str | None = None, figsize=(11.0, 4.8), axes=None):
    """Left: the real parts of the six eigenvalues of J(ε) against ε, the Hurwitz interval shaded.
    Right: the root locus (eigenvalues in the complex plane, coloured by ε). ``axes``: two Axes
    (eigenvalues, root locus). Returns the Figure."""
    eps, ev = np.asarray(result.grid), np.asarray(result.eigenvalues)
    if ev.ndim != 2 or len(eps) != len(ev):
        raise PvtolInputError("result: need a MarginResult with eigenvalues on its grid")
    fig, (ax, loc), owned = _figure.panel_axes(
        axes, 2, nrows=1, ncols=2, figsize=figsize, what="eigenvalues against ε, root locus"
    )
    e = symbol("eps")
    for k in range(ev.shape[1]):
        ax.plot(eps, ev[:, k].real, ".", markersize=2, color="C0")
    ax.plot(eps, ev.real.max(axis=1), "-", color="C3", linewidth=1.2, label=f"max {symbol('re_lambda')}")
    lo = eps.min() if result.eps_min is None else result.eps_min
    hi = eps.max() if result.eps_max is None else result.eps_max
    ax.axvspan(lo, hi, color="C2", alpha=0.12, label=f"Hurwitz: {e} ∈ {result.interval_text()}")
    for b in (result.eps_min, result.eps_max):
        if b is not None:
            ax.axvline(b, color="C2", linestyle="--", linewidth=1)
    ax.axhline(0, color="k", linewidth=0.8)
    ax.set_xlabel(label("eps", prefix="plant "))
    ax.set_ylabel(label("re_lambda"))
    ax.set_ylim(max(ev.real.min(), -6), max(0.5, min(ev.real.max() * 1.1, 3)))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    sc = None
    for k in range(ev.shape[1]):
        sc = loc.scatter(ev[:, k].real, ev[:, k].imag, c=eps, s=4, cmap="viridis")
    loc.axvline(0, color="k", linewidth=0.8)
    loc.set_xlabel(label("re_lambda"))
    loc.set_ylabel(label("im_lambda"))
    loc.set_xlim(max(ev.real.min(), -6), max(0.5, min(ev.real.max() * 1.1, 3)))
    loc.grid(True, alpha=0.3)
    fig.colorbar(sc, ax=loc, label=label("eps", prefix="plant "))
    _figure.title(
        fig,
        ax,
        title
        or f"Hover linearization under the {result.controller.get('name', '')} law: "
        rf"$J(\varepsilon) = A(\varepsilon) + B(\varepsilon)K$",
        owned,
    )
    return fig


#: the panels of a sweep: (quantity, prefix, series(result) -> [(values, legend, style)]); None:
#: the example's outcome (categorical)
_SWEEP_PANELS = (
    ("converged_fraction", "", lambda r: [(r.sample["converged_fraction"], "sample", "-")]),
    (
        "settling_time",
        "",
        lambda r: [
            (r.example["settling_time"], "example", "-"),
            (r.sample["settling_median"], "sample median", "--"),
            (r.sample["settling_p95"], "sample p95", ":"),
        ],
    ),
    (
        "peak_u1",
        "",
        lambda r: [(r.example["peak_u1"], "example", "-"), (r.sample["peak_u1_median"], "sample median", "--")],
    ),
    ("min_u1", "", lambda r: [(r.example["min_u1"], "example", "-")]),
    (
        "peak_u2",
        "",
        lambda r: [(r.example["peak_u2"], "example", "-"), (r.sample["peak_u2_median"], "sample median", "--")],
    ),
    ("outcome", "example ", None),
)
#: the panels whose axis is chosen by input_scale
_INPUT_PANELS = ("peak_u1", "min_u1", "peak_u2")


def input_scale(values) -> str:
    """'log' when every finite value is > 0 and they span more than LOG_SPAN (two decades), else
    'linear' (also when there is no finite value). Never 'symlog'."""
    v = np.asarray(values, dtype=float).ravel()
    v = v[np.isfinite(v)]
    if v.size == 0 or np.any(v <= 0):
        return "linear"
    return "log" if v.max() / v.min() > LOG_SPAN else "linear"


def _mark_edges(ax, edges: dict, legend: bool) -> None:
    """The example's edges dashed; with legend, also the windows beyond them where it converges
    again shaded, and a legend stating the dense check's resolution."""
    again = []
    for side in ("lower", "upper"):
        e = edges.get(side)
        if e and e.get("value") is not None:
            ax.axvline(
                e["value"],
                color="C3",
                linestyle="--",
                linewidth=0.9,
                label=f"{side} edge {e['value']:.6g}" if legend else None,
            )
            again += e["reconverging"]["dense"] + e["reconverging"]["grid"]
    if not legend:
        return
    for k, (lo, hi) in enumerate(again):
        ax.axvspan(lo, hi, color="C2", alpha=0.3, linewidth=0, label=None if k else "converges again")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, title=f"dense check at {edges.get('dense_step', math.nan):g}", title_fontsize=7)


def plot_sweep(result, *, title: str | None = None, figsize=(10.0, 8.0), axes=None):
    """Each metric of a SweepResult against the swept parameter (six panels: converged fraction,
    settling time, peak |u1|, min u1, peak |u2|, the example's outcome; ``axes``: six Axes in
    that order), with the example's edges marked (their dense check's resolution in the title and
    the outcome panel's legend). Input panels: linear or log, see `input_scale`. Returns
    the Figure."""
    from ..analysis.runner import OUTCOMES

    v = np.asarray(result.values)
    fig, cells, owned = _figure.panel_axes(
        axes,
        len(_SWEEP_PANELS),
        nrows=3,
        ncols=2,
        figsize=figsize,
        what=", ".join(q for q, _, _ in _SWEEP_PANELS),
        sharex=True,
    )
    xlabel = label(result.param, prefix="plant " if result.param == "eps" else "")
    for k, (ax, (name, prefix, series)) in enumerate(zip(cells, _SWEEP_PANELS)):
        if series is None:
            ax.plot(v, result.example["outcome"], "o-", markersize=3)
            ax.set_yticks(range(len(OUTCOMES)), OUTCOMES)
        else:
            drawn = []
            for y, legend, style in series(result):
                y = np.asarray(y, dtype=float)
                if np.any(np.isfinite(y)):
                    ax.plot(v, y, style, marker=".", markersize=3, label=legend)
                    drawn.append(y)
            if name in _INPUT_PANELS:
                ax.set_yscale(input_scale(drawn) if drawn else "linear")
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=7)
        _mark_edges(ax, result.edges, legend=series is None)
        ax.set_ylabel(label(name, prefix=prefix))
        ax.grid(True, alpha=0.3)
        if not owned or k >= len(cells) - 2:
            ax.set_xlabel(xlabel)
    _figure.title(
        fig,
        cells[0],
        title
        or f"Sweep of {symbol(result.param)}: paper example and "
        f"{result.settings.get('n_sample')} Sobol initial states\nthe example's edges dashed: its first "
        f"failure from the nominal, every value between checked at "
        f"{result.edges.get('dense_step', math.nan):g}",
        owned,
    )
    return fig


def plot_limits_map(limits, *, title: str | None = None, figsize=(7.0, 5.0), ax=None):
    """Outcome of the example over (u1_max, u2_max) from `pvtol.analysis.sweep.limits_map`,
    in the ROA maps' colour-blind-safe outcome colours. Returns the Figure."""
    from matplotlib.colors import ListedColormap

    a, b, codes = np.asarray(limits["u1_max"]), np.asarray(limits["u2_max"]), np.asarray(limits["outcome"])
    names = tuple(limits.get("outcomes", ("converged", "diverged", "left_domain", "undecided")))
    fig, ax, owned = _figure.one_axes(ax, figsize=figsize)
    cmap = ListedColormap(OUTCOME_COLORS[: len(names)])
    m = ax.pcolormesh(a, b, codes, cmap=cmap, vmin=-0.5, vmax=len(names) - 0.5, shading="nearest")
    cb = fig.colorbar(m, ax=ax, ticks=range(len(names)), label=label("outcome", prefix="example "))
    cb.ax.set_yticklabels(names)
    ax.set_xlabel(label("u1_max"))
    ax.set_ylabel(label("u2_max"))
    lo = limits.get("u1_min", 0.0)
    if title is None:
        title = (
            (f"Paper example, thrust {symbol('u1')} ∈ [{lo:g}, {symbol('u1_max')}], $|u_2| \\leq$ {symbol('u2_max')}")
            if math.isfinite(lo)
            else ""
        )
    ax.set_title(title)
    return fig


__all__ = ["plot_margin", "plot_sweep", "plot_limits_map", "input_scale", "LOG_SPAN"]
