"""Figures of the robustness analyses: the ε margin (eigenvalues against ε, root locus) and
one-parameter sweeps (each metric against the parameter). matplotlib.figure.Figure, no pyplot."""

from __future__ import annotations

import math

import numpy as np

from .._validate import PvtolInputError


def plot_margin(result, *, title: str | None = None, figsize=(11.0, 4.8)):
    """Left: the real parts of the six eigenvalues of J(ε) against ε, the Hurwitz interval shaded.
    Right: the root locus (eigenvalues in the complex plane, coloured by ε). Returns the Figure."""
    from matplotlib.figure import Figure

    eps, ev = np.asarray(result.grid), np.asarray(result.eigenvalues)
    if ev.ndim != 2 or len(eps) != len(ev):
        raise PvtolInputError("result: need a MarginResult with eigenvalues on its grid")
    fig = Figure(figsize=figsize, layout="constrained")
    ax, loc = fig.subplots(1, 2)
    for k in range(ev.shape[1]):
        ax.plot(eps, ev[:, k].real, ".", markersize=2, color="C0")
    ax.plot(eps, ev.real.max(axis=1), "-", color="C3", linewidth=1.2, label=r"max Re $\lambda$")
    lo = eps.min() if result.eps_min is None else result.eps_min
    hi = eps.max() if result.eps_max is None else result.eps_max
    ax.axvspan(lo, hi, color="C2", alpha=0.12, label=f"Hurwitz: ε ∈ {result.interval_text()}")
    for e in (result.eps_min, result.eps_max):
        if e is not None:
            ax.axvline(e, color="C2", linestyle="--", linewidth=1)
    ax.axhline(0, color="k", linewidth=0.8)
    ax.set_xlabel(r"plant $\varepsilon$")
    ax.set_ylabel(r"Re $\lambda(J(\varepsilon))$")
    ax.set_ylim(max(ev.real.min(), -6), max(0.5, min(ev.real.max() * 1.1, 3)))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    sc = None
    for k in range(ev.shape[1]):
        sc = loc.scatter(ev[:, k].real, ev[:, k].imag, c=eps, s=4, cmap="viridis")
    loc.axvline(0, color="k", linewidth=0.8)
    loc.set_xlabel(r"Re $\lambda$")
    loc.set_ylabel(r"Im $\lambda$")
    loc.set_xlim(max(ev.real.min(), -6), max(0.5, min(ev.real.max() * 1.1, 3)))
    loc.grid(True, alpha=0.3)
    fig.colorbar(sc, ax=loc, label=r"$\varepsilon$")
    fig.suptitle(title or f"Hover linearization under the {result.controller.get('name', '')} law: "
                          r"$J(\varepsilon) = A(\varepsilon) + B(\varepsilon)K$")
    return fig


_SWEEP_PANELS = (
    ("converged fraction", lambda r: [(r.sample["converged_fraction"], "sample", "-")]),
    ("settling time (s)", lambda r: [(r.example["settling_time"], "example", "-"),
                                     (r.sample["settling_median"], "sample median", "--"),
                                     (r.sample["settling_p95"], "sample p95", ":")]),
    (r"peak $|u_1|$", lambda r: [(r.example["peak_u1"], "example", "-"),
                                 (r.sample["peak_u1_median"], "sample median", "--")]),
    (r"min $u_1$", lambda r: [(r.example["min_u1"], "example", "-")]),
    (r"peak $|u_2|$", lambda r: [(r.example["peak_u2"], "example", "-"),
                                 (r.sample["peak_u2_median"], "sample median", "--")]),
    ("example outcome", None),
)


def _mark_edges(ax, edges: dict, legend: bool) -> None:
    """The example's edges dashed; with legend, also the windows beyond them where it converges
    again shaded, and a legend stating the dense check's resolution."""
    again = []
    for side in ("lower", "upper"):
        e = edges.get(side)
        if e and e.get("value") is not None:
            ax.axvline(e["value"], color="C3", linestyle="--", linewidth=0.9,
                       label=f"{side} edge {e['value']:.6g}" if legend else None)
            again += e["reconverging"]["dense"] + e["reconverging"]["grid"]
    if not legend:
        return
    for k, (lo, hi) in enumerate(again):
        ax.axvspan(lo, hi, color="C2", alpha=0.3, linewidth=0, label=None if k else "converges again")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, title=f"dense check at {edges.get('dense_step', math.nan):g}", title_fontsize=7)


def plot_sweep(result, *, title: str | None = None, figsize=(10.0, 8.0)):
    """Each metric of a SweepResult against the swept parameter (six panels), with the example's
    edges marked (their dense check's resolution in the title and the outcome panel's legend).
    Returns the Figure."""
    from matplotlib.figure import Figure

    from ..analysis.runner import OUTCOMES

    v = np.asarray(result.values)
    fig = Figure(figsize=figsize, layout="constrained")
    axes = fig.subplots(3, 2, sharex=True).ravel()
    for ax, (label, series) in zip(axes, _SWEEP_PANELS):
        if series is None:
            ax.plot(v, result.example["outcome"], "o-", markersize=3)
            ax.set_yticks(range(len(OUTCOMES)), OUTCOMES)
        else:
            for y, name, style in series(result):
                y = np.asarray(y, dtype=float)
                if np.any(np.isfinite(y)):
                    ax.plot(v, y, style, marker=".", markersize=3, label=name)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=7)
        _mark_edges(ax, result.edges, legend=series is None)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    for ax in axes[-2:]:
        ax.set_xlabel(result.param)
    if any(label.startswith("peak") for label, _ in _SWEEP_PANELS):
        for ax in axes[2:5]:
            lim = ax.get_ylim()
            if lim[1] > 1e4:
                ax.set_yscale("symlog")
    fig.suptitle(title or f"Sweep of {result.param}: paper example and {result.settings.get('n_sample')} Sobol "
                          "initial states\nthe example's edges dashed: its first failure from the nominal, "
                          f"every value between checked at {result.edges.get('dense_step', math.nan):g}")
    return fig


def plot_limits_map(limits, *, title: str | None = None, figsize=(7.0, 5.0)):
    """Outcome of the example over (u1_max, u2_max) from :func:`pvtol.analysis.sweep.limits_map`."""
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure

    a, b, codes = np.asarray(limits["u1_max"]), np.asarray(limits["u2_max"]), np.asarray(limits["outcome"])
    fig = Figure(figsize=figsize, layout="constrained")
    ax = fig.subplots()
    cmap = ListedColormap(["tab:green", "tab:red", "tab:orange", "tab:gray"])
    m = ax.pcolormesh(a, b, codes, cmap=cmap, vmin=-0.5, vmax=3.5, shading="nearest")
    cb = fig.colorbar(m, ax=ax, ticks=range(4))
    cb.ax.set_yticklabels(limits.get("outcomes", ("converged", "diverged", "left_domain", "undecided")))
    ax.set_xlabel(r"$u_{1,\max}$")
    ax.set_ylabel(r"$u_{2,\max}$")
    lo = limits.get("u1_min", 0.0)
    ax.set_title(title or f"Paper example, thrust in [{lo:g}, u1_max], |u2| ≤ u2_max" if math.isfinite(lo) else "")
    return fig


__all__ = ["plot_margin", "plot_sweep", "plot_limits_map"]
