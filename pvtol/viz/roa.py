"""Region-of-attraction maps: the outcome class of every cell, and the settling time.

Both take a `pvtol.analysis.roa.RoaMap`, draw on ``ax`` (default: a new pyplot figure)
and return the Figure. The first axis of the slice is horizontal, the second vertical; each cell
is drawn over its own extent, so the picture covers the ranges exactly.

Colours are colour-blind safe: the outcome classes use the Okabe–Ito palette (Okabe & Ito, "Color
Universal Design", 2008), chosen so that the classes also differ in lightness (CIE L* 46, 71, 89,
61, 0: distinguishable in greyscale); the settling map uses viridis (perceptually uniform) and
shows the cells that did not converge hatched on light grey.
"""

from __future__ import annotations

import numpy as np

from ..analysis.roa import CONVERGED, ROA_OUTCOMES, RoaMap
from . import _figure
from ._labels import equals, label

#: the Okabe–Ito palette (name -> hex)
OKABE_ITO = {
    "black": "#000000",
    "orange": "#E69F00",
    "sky blue": "#56B4E9",
    "bluish green": "#009E73",
    "yellow": "#F0E442",
    "blue": "#0072B2",
    "vermillion": "#D55E00",
    "reddish purple": "#CC79A7",
}
#: one colour per outcome class, in ROA_OUTCOMES order (converged, diverged, left_domain,
#: undecided, outside_domain): blue, orange, yellow, reddish purple, black
OUTCOME_COLORS = tuple(OKABE_ITO[c] for c in ("blue", "orange", "yellow", "reddish purple", "black"))
#: the colour map of the settling time (perceptually uniform, colour-blind safe)
SETTLING_CMAP = "viridis"
#: how cells without a settling time are shown
MASKED_FACE, MASKED_HATCH = "#e0e0e0", "////"


def _axes_setup(ax, m: RoaMap):
    (a0, b0), (a1, b1) = m.grid.ranges
    ax.set_xlabel(label(m.grid.axes[0]))
    ax.set_ylabel(label(m.grid.axes[1]))
    ax.set_xlim(a0, b0)
    ax.set_ylim(a1, b1)
    return [a0, b0, a1, b1]


def _fixed_text(m: RoaMap) -> str:
    return ", ".join(equals(k, v, ".4g") for k, v in m.grid.fixed.items())


def _title(m: RoaMap, what: str, title):
    if title is not None:
        return title
    return (
        f"PVTOL, {m.settings.get('controller', {}).get('name', 'paper')} law, {equals('eps', m.eps)}: {what}\n"
        f"{_fixed_text(m)}"
    )


#: cells per axis drawn at most: a larger map is drawn from every k-th cell, k = ceil(R / MAX_DRAWN)
#: (the figures are about this many pixels wide, so nothing visible is lost; imshow's copies of a
#: 3163 x 3163 grid would need a gigabyte). Counts in the legends are of every cell.
MAX_DRAWN = 1000


def _drawn(a: np.ndarray) -> np.ndarray:
    """The (R, R) grid a, or for R > MAX_DRAWN the middle cell of every k × k block."""
    k = -(-a.shape[0] // MAX_DRAWN)
    return a if k == 1 else a[k // 2 :: k, k // 2 :: k]


def plot_roa_outcomes(m: RoaMap, *, title: str | None = None, figsize=(7.5, 6.5), ax=None):
    """Each cell coloured by its outcome class (OUTCOME_COLORS), with a legend giving each
    class's count. Returns the Figure."""
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    fig, ax, owned = _figure.one_axes(ax, figsize=figsize)
    extent = _axes_setup(ax, m)
    n = len(ROA_OUTCOMES)
    cmap = ListedColormap(OUTCOME_COLORS[:n])
    ax.imshow(
        _drawn(m.outcome).T,
        origin="lower",
        extent=extent,
        aspect="auto",
        cmap=cmap,
        norm=BoundaryNorm(np.arange(n + 1) - 0.5, n),
        interpolation="nearest",
    )
    counts = m.counts()
    handles = [
        Patch(
            facecolor=OUTCOME_COLORS[k],
            edgecolor="0.3",
            linewidth=0.5,
            label=f"{name.replace('_', ' ')} ({counts[name]})",
        )
        for k, name in enumerate(ROA_OUTCOMES)
        if counts[name]
    ]
    _figure.legend_below(fig, ax, handles, [h.get_label() for h in handles], owned=owned, ncols=min(len(handles), 3))
    _figure.title(fig, ax, _title(m, f"outcomes, converged fraction {m.converged_fraction:.3f}", title), owned)
    return fig


def plot_roa_settling(m: RoaMap, *, title: str | None = None, figsize=(7.5, 6.5), ax=None):
    """Settling time of converged cells as a colour map (SETTLING_CMAP) with a labelled colour
    bar; the other cells hatched on light grey. Returns the Figure."""
    from matplotlib.patches import Patch, Rectangle

    fig, ax, owned = _figure.one_axes(ax, figsize=figsize)
    extent = _axes_setup(ax, m)
    a0, b0, a1, b1 = extent
    ax.add_patch(
        Rectangle(
            (a0, a1),
            b0 - a0,
            b1 - a1,
            facecolor=MASKED_FACE,
            edgecolor="0.55",
            hatch=MASKED_HATCH,
            linewidth=0,
            zorder=0,
            gid="not-converged",
        )
    )
    outcome = _drawn(m.outcome)
    data = np.ma.masked_where(outcome != CONVERGED, _drawn(m.settling_time))
    im = ax.imshow(
        data.T, origin="lower", extent=extent, aspect="auto", cmap=SETTLING_CMAP, interpolation="nearest", zorder=1
    )
    tol = m.settings.get("settle_tol", 1e-2)
    fig.colorbar(im, ax=ax, label=label("settling_time", suffix=f" (‖state‖ < {tol:g} for good)"))
    masked = int(np.sum(m.outcome != CONVERGED))  # of every cell, drawn or not
    if masked:
        handle = Patch(
            facecolor=MASKED_FACE,
            edgecolor="0.55",
            hatch=MASKED_HATCH,
            label=f"not converged / outside the domain ({masked})",
        )
        _figure.legend_below(fig, ax, [handle], [handle.get_label()], owned=owned, ncols=1)
    _figure.title(fig, ax, _title(m, "settling time", title), owned)
    return fig


__all__ = ["plot_roa_outcomes", "plot_roa_settling", "OUTCOME_COLORS", "OKABE_ITO", "SETTLING_CMAP"]
