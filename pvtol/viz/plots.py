"""Time-response figures of the paper's section 5 (Figs. 2 and 3).

One skeleton (`_time_panels`) draws every plot: a grid of panels sharing the time axis,
one line per result, a legend when several results are overlaid, reference lines where the law
changes character (θ = ±π/2, the edge of the paper law's domain; u1 = 0, no thrust). Labels come
from the notation table `pvtol.viz._labels`. Without ``axes=`` the figure is created through
``matplotlib.pyplot`` (so ``plt.show()`` shows it and ``plt.close(fig)`` frees it); matplotlib is
imported only when a function is called.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .._validate import PvtolInputError
from ..model import STATE_NAMES
from ..simulation import SimulationResult, atomic_write
from . import _figure
from ._labels import equals, label, symbol
from ._units import drawable

#: axis symbols of the six states and the two inputs (mathtext), in the package's state order
STATE_LABELS = tuple(symbol(name) for name in STATE_NAMES)
INPUT_LABELS = (symbol("u1"), symbol("u2"))
#: file formats save_figure accepts (by suffix)
FIGURE_FORMATS = (".png", ".pdf", ".svg")
#: the reference lines of Figs. 2-3: quantity -> ((value, legend label or None), ...); each set
#: is labelled once
REFERENCE_LINES = {
    "theta": ((math.pi / 2, r"$\theta = \pm\pi/2$"), (-math.pi / 2, None)),
    "u1": ((0.0, r"$u_1 = 0$"),),
}
#: the style of a reference line
REFERENCE_STYLE = dict(color="0.35", linestyle="--", linewidth=0.8)
#: gid of the marker where a runaway result leaves a panel's scale
BEYOND = "beyond-axis"


def _series(results, labels) -> tuple[list[tuple[str, SimulationResult]], str]:
    """(label, single-trajectory result) pairs from a result, a batch, a sequence or a mapping, and
    the unit system they are drawn in (SI for results converted with ``to_si``)."""
    results, units = drawable(results)
    if isinstance(results, Mapping):
        items = [(str(k), v) for k, v in results.items()]
        if labels is not None:
            raise PvtolInputError("labels: give labels either as the mapping's keys or as labels=, not both")
    else:
        seq = (
            [results]
            if isinstance(results, SimulationResult)
            else list(results)
            if isinstance(results, Sequence)
            else None
        )
        if seq is None:
            raise PvtolInputError(
                f"results must be a SimulationResult, a sequence or a mapping of them; got {type(results).__name__}"
            )
        items = [(None, r) for r in seq]
    flat = []
    for key, r in items:
        if not isinstance(r, SimulationResult):
            raise PvtolInputError(f"results must hold SimulationResult objects; got {type(r).__name__}")
        singles = [r] if r.single else [r.trajectory(i) for i in range(len(r))]
        for s in singles:
            flat.append((key, s))
    if not flat:
        raise PvtolInputError("results is empty; give at least one SimulationResult")
    if labels is not None:
        labels = [str(x) for x in labels]
        if len(labels) != len(flat):
            raise PvtolInputError(f"labels: got {len(labels)} labels for {len(flat)} trajectories")
        return list(zip(labels, (s for _, s in flat))), units
    return [(key if key is not None else equals("eps", float(s.eps)), s) for key, s in flat], units


def _reference_lines(ax, name: str) -> None:
    """The reference lines of quantity ``name`` (REFERENCE_LINES), thin and dashed, with a small
    legend of their own in the panel (each set labelled once)."""
    refs = REFERENCE_LINES.get(name, ())
    lines = [
        ax.axhline(y, label=text if text else "_nolegend_", gid=f"reference:{name}", **REFERENCE_STYLE)
        for y, text in refs
    ]
    labelled = [line for line in lines if not line.get_label().startswith("_")]
    if labelled:
        ax.legend(handles=labelled, fontsize=7, loc="best", framealpha=0.8)


def diverging(res: SimulationResult) -> bool:
    """Whether a single-trajectory result runs away: its status is diverged, left_domain or
    step_limit, or its last finite state is farther from the hover target than its first (θ
    counted modulo 2π, as in every distance of the package)."""
    if res.status_names in ("diverged", "left_domain", "step_limit"):
        return True
    states = np.array(res.states, dtype=float)
    finite = np.all(np.isfinite(states), axis=1)
    if not finite.any():
        return True
    target = np.zeros(states.shape[1])
    target[:2] = res.meta.get("controller", {}).get("target", (0.0, 0.0))
    d = states[finite] - target
    d[:, 2] = (d[:, 2] + math.pi) % (2 * math.pi) - math.pi
    dist = np.linalg.norm(d, axis=1)
    return bool(dist[-1] > dist[0])


def _keep_in_scale(ax, name: str, tame: list, wild: list) -> None:
    """Set the panel's y-limits from the tame series (and the panel's reference lines) when a wild
    one leaves them; each wild series gets a triangle at the edge where it first leaves the view
    (gid BEYOND), in its colour."""
    values = [v[np.isfinite(v)] for _, v in tame] + [np.array([y for y, _ in REFERENCE_LINES.get(name, ())])]
    values = np.concatenate(values)
    if values.size == 0:
        return
    lo, hi = float(values.min()), float(values.max())
    pad = 0.05 * (hi - lo) if hi > lo else max(abs(hi), 1.0) * 0.05
    lo, hi = lo - pad, hi + pad
    out = False
    for line, v in wild:
        t = line.get_xdata()
        leaves = np.flatnonzero(np.isfinite(v) & ((v > hi) | (v < lo)))
        if leaves.size:
            i = leaves[0]
            ax.plot(
                [t[i]],
                [hi if v[i] > hi else lo],
                marker="^" if v[i] > hi else "v",
                color=line.get_color(),
                markersize=6,
                linestyle="none",
                clip_on=False,
                gid=BEYOND,
                zorder=5,
            )
            out = True
    if out:
        ax.set_ylim(lo, hi)


def _time_panels(series, panels, *, nrows: int, title: str | None, figsize, axes, units: str = "normalized"):
    """The one skeleton: panels[k] = (quantity name, function(result) -> values over result.t),
    laid out column by column on an (nrows, 2) grid with a shared time axis, or drawn into the
    caller's ``axes`` (one per panel, in panel order). When some of several results run away
    (`diverging`) and others do not, each panel is scaled to the others and the runaways
    leave it, marked, so that they cannot flatten the rest."""
    what = ", ".join(name for name, _ in panels)
    fig, cells, owned = _figure.panel_axes(
        axes,
        len(panels),
        nrows=nrows,
        ncols=2,
        figsize=figsize,
        what=f"one per panel: {what}",
        column_major=True,
        sharex=True,
    )
    wild = [diverging(res) for _, res in series] if len(series) > 1 else [False]
    if all(wild):
        wild = [False] * len(series)
    for k, (ax, (name, values)) in enumerate(zip(cells, panels)):
        drawn = {True: [], False: []}
        for (text, res), runs_away in zip(series, wild):
            v = np.asarray(values(res), dtype=float)
            (line,) = ax.plot(res.t, v, label=f"{text} (runs away: off scale ▲▼)" if runs_away else text, linewidth=1.2)
            drawn[runs_away].append((line, v))
        _reference_lines(ax, name)
        if drawn[True]:
            _keep_in_scale(ax, name, drawn[False], drawn[True])
        ax.set_ylabel(label(name, units))
        ax.grid(True, alpha=0.3)
        if not owned or k % nrows == nrows - 1 or k == len(panels) - 1:  # the bottom of each column
            ax.set_xlabel(label("t", units))
    if len(series) > 1:
        handles, names = cells[0].get_legend_handles_labels()
        _figure.legend_below(fig, cells[0], handles, names, owned=owned, ncols=min(len(series), 6))
    _figure.title(fig, cells[0], title, owned)
    return fig


def _controller_name(series) -> str | None:
    names = {str(s.meta.get("controller", {}).get("name", "paper")) for _, s in series}
    return names.pop() if len(names) == 1 else None


def _default_title(series, what: str) -> str:
    name = _controller_name(series)
    head = f"PVTOL, {name} law: {what}" if name else f"PVTOL: {what}"
    return f"{head}, {series[0][0]}" if len(series) == 1 else head


def _state_panels():
    return [(name, (lambda r, k=k: r.states[:, k])) for k, name in enumerate(STATE_NAMES)]


def plot_states(results, *, title: str | None = None, labels=None, figsize=(9.0, 7.0), axes=None):
    """Fig. 2 of the paper: x, y, θ (left) and ẋ, ẏ, θ̇ (right) against time, θ = ±π/2 dashed.

    Parameters
    ----------
    results : SimulationResult, sequence or mapping
        A single-trajectory result, a batch (one line per trajectory), a sequence of results, or a
        mapping label → result (overlaid, with a legend); results converted with
        ``res.to_si(aircraft)`` are drawn in SI (s, m, rad, N, N m).
    title : str, optional
        The figure's title (default: from the runs).
    labels : list of str, optional
        Legend labels, one per trajectory (default "ε = …").
    figsize : tuple of float
        The new figure's size in inches.
    axes : sequence of matplotlib.axes.Axes, optional
        Six Axes to draw into, in state order (x, y, θ, ẋ, ẏ, θ̇); default a new pyplot figure.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.

    Raises
    ------
    PvtolInputError
        For results that are not simulation results or axes of the wrong count.
    """
    series, units = _series(results, labels)
    return _time_panels(
        series,
        _state_panels(),
        nrows=3,
        axes=axes,
        units=units,
        title=_default_title(series, "states") if title is None else title,
        figsize=figsize,
    )


def plot_states_and_inputs(results, *, title: str | None = None, labels=None, figsize=(9.0, 9.0), axes=None):
    """Fig. 3 of the paper: the six states and the two inputs u1 (thrust), u2 (rolling moment).

    θ = ±π/2 and u1 = 0 are dashed.

    Parameters
    ----------
    results : SimulationResult, sequence or mapping
        As for `plot_states`: one result, a batch, a list, or a dict label → result.
    title : str, optional
        The figure's title (default: from the runs).
    labels : list of str, optional
        Legend labels, one per trajectory (default "ε = …").
    figsize : tuple of float
        The new figure's size in inches.
    axes : sequence of matplotlib.axes.Axes, optional
        Eight Axes, in the order x, y, θ, u1 (left column), ẋ, ẏ, θ̇, u2 (right column); default a
        new pyplot figure.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.

    Raises
    ------
    PvtolInputError
        For results that are not simulation results or axes of the wrong count.
    """
    series, units = _series(results, labels)
    panels = _state_panels()
    panels = panels[:3] + [("u1", lambda r: r.inputs[:, 0])] + panels[3:] + [("u2", lambda r: r.inputs[:, 1])]
    return _time_panels(
        series,
        panels,
        nrows=4,
        axes=axes,
        units=units,
        title=_default_title(series, "states and inputs") if title is None else title,
        figsize=figsize,
    )


def save_figure(fig, path, *, dpi: int = 120, close: bool = False) -> Path:
    """Write a figure to a file, atomically (the format from the suffix: .png, .pdf or .svg).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or Path
        The file to write.
    dpi : int
        The resolution.
    close : bool
        Close the figure afterwards (pyplot frees it), also when writing failed.

    Returns
    -------
    Path
        The path written.

    Raises
    ------
    PvtolInputError
        For an unknown format or an unwritable path.
    """
    try:
        path = Path(path)
        fmt = path.suffix.lower()
        if fmt not in FIGURE_FORMATS:
            raise PvtolInputError(f"cannot save a figure as {path.name!r}: use one of {', '.join(FIGURE_FORMATS)}")
        return atomic_write(path, lambda tmp: fig.savefig(tmp, format=fmt[1:], dpi=dpi))
    finally:
        if close:
            import matplotlib.pyplot as plt

            plt.close(fig)


__all__ = [
    "plot_states",
    "plot_states_and_inputs",
    "save_figure",
    "STATE_LABELS",
    "INPUT_LABELS",
    "FIGURE_FORMATS",
    "REFERENCE_LINES",
    "diverging",
]
