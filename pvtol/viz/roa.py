"""Region-of-attraction maps: the outcome class of every cell, and the settling time.

Both take a :class:`pvtol.analysis.roa.RoaMap` and return a ``matplotlib.figure.Figure`` (no
pyplot). The first axis of the slice is horizontal, the second vertical; each cell is drawn over
its own extent, so the picture covers the ranges exactly.
"""

from __future__ import annotations

import numpy as np

from ..analysis.roa import CONVERGED, ROA_OUTCOMES, RoaMap
from ..model import STATE_NAMES
from .plots import STATE_LABELS

#: one colour per outcome class, in ROA_OUTCOMES order
OUTCOME_COLORS = ("#2e7d32", "#c62828", "#6a1b9a", "#f9a825", "#9e9e9e")


def _axes_setup(ax, m: RoaMap):
    (a0, b0), (a1, b1) = m.grid.ranges
    ax.set_xlabel(STATE_LABELS[STATE_NAMES.index(m.grid.axes[0])])
    ax.set_ylabel(STATE_LABELS[STATE_NAMES.index(m.grid.axes[1])])
    ax.set_xlim(a0, b0)
    ax.set_ylim(a1, b1)
    return [a0, b0, a1, b1]


def _fixed_text(m: RoaMap) -> str:
    return ", ".join(f"{k} = {v:.4g}" for k, v in m.grid.fixed.items())


def _title(m: RoaMap, what: str, title):
    if title is not None:
        return title
    return f"PVTOL, {m.settings.get('controller', {}).get('name', 'paper')} law, ε = {m.eps:g}: {what}\n" \
           f"{_fixed_text(m)}"


def plot_roa_outcomes(m: RoaMap, *, title: str | None = None, figsize=(7.5, 6.5)):
    """Each cell coloured by its outcome class, with a legend giving each class's count."""
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    fig = Figure(figsize=figsize, layout="constrained")
    ax = fig.subplots()
    extent = _axes_setup(ax, m)
    n = len(ROA_OUTCOMES)
    cmap = ListedColormap(OUTCOME_COLORS[:n])
    ax.imshow(m.outcome.T, origin="lower", extent=extent, aspect="auto", cmap=cmap,
              norm=BoundaryNorm(np.arange(n + 1) - 0.5, n), interpolation="nearest")
    counts = m.counts()
    handles = [Patch(color=OUTCOME_COLORS[k], label=f"{name.replace('_', ' ')} ({counts[name]})")
               for k, name in enumerate(ROA_OUTCOMES) if counts[name]]
    fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 3), frameon=False)
    fig.suptitle(_title(m, f"outcomes, converged fraction {m.converged_fraction:.3f}", title))
    return fig


def plot_roa_settling(m: RoaMap, *, title: str | None = None, figsize=(7.5, 6.5)):
    """Settling time of converged cells as a colour map; other cells masked (light grey)."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    fig = Figure(figsize=figsize, layout="constrained")
    ax = fig.subplots()
    extent = _axes_setup(ax, m)
    ax.set_facecolor("#e0e0e0")
    data = np.ma.masked_where(m.outcome != CONVERGED, m.settling_time)
    im = ax.imshow(data.T, origin="lower", extent=extent, aspect="auto", cmap="viridis", interpolation="nearest")
    fig.colorbar(im, ax=ax, label=f"settling time [s] (‖state‖ < {m.settings.get('settle_tol', 1e-2):g} for good)")
    if np.ma.count_masked(data):
        fig.legend(handles=[Patch(color="#e0e0e0", label=f"not converged / outside the domain "
                                                         f"({int(np.ma.count_masked(data))})")],
                   loc="outside lower center", frameon=False)
    fig.suptitle(_title(m, "settling time", title))
    return fig


__all__ = ["plot_roa_outcomes", "plot_roa_settling", "OUTCOME_COLORS"]
