"""Figures of the controller comparison: grouped bars per metric."""

from __future__ import annotations

import numpy as np

#: the metrics drawn, with their axis labels
BAR_METRICS = (("converged_fraction", "converged fraction (sample)"),
               ("roa_converged_fraction", "converged fraction (ROA slice)"),
               ("settling_median", "median settling time [s]"),
               ("peak_u1", "worst peak |u1|"),
               ("peak_u2", "worst peak |u2|"),
               ("effort_median", "median effort ∫‖u − u_hover‖² dt"))
_LOG = {"peak_u1", "peak_u2", "effort_median"}


def plot_comparison(comparison, *, figsize=(12.0, 10.0)):
    """Grouped bars: for each metric a panel, cases along x, one bar per controller."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    axes = fig.subplots(3, 2).ravel()
    n_c, n_k = len(comparison.controllers), len(comparison.cases)
    width = 0.8 / n_c
    x = np.arange(n_k)
    for ax, (metric, label) in zip(axes, BAR_METRICS):
        values = comparison.table[metric]
        for i, name in enumerate(comparison.controllers):
            ax.bar(x + (i - (n_c - 1) / 2) * width, np.nan_to_num(values[i], nan=0.0), width, label=name)
        ax.set_xticks(x, comparison.cases, rotation=30, ha="right", fontsize=8)
        ax.set_ylabel(label, fontsize=9)
        if metric in _LOG and np.nanmin(values) > 0:
            ax.set_yscale("log")
        ax.grid(True, axis="y", alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=min(n_c, 8), frameon=False)
    fig.suptitle(f"Controllers on one suite: {comparison.n_sample} sampled states, "
                 f"{comparison.roa_resolution}×{comparison.roa_resolution} ROA slice")
    return fig
