"""The x–y path of one or more runs, with the aircraft drawn at a few instants along it."""

from __future__ import annotations

import math

import numpy as np

from .._validate import PvtolInputError, _show, finite_float
from ._labels import label as axis_label
from ._runs import common_title, default_size, extent, input_scales, interpolate, runs
from .aircraft import AircraftDrawing

#: aircraft drawn along each path when every is not given (start and end included)
DEFAULT_AIRCRAFT = 5


def _limits(name: str, value):
    if value is None:
        return None
    try:
        lo, hi = (finite_float(name, v) for v in value)
    except (TypeError, ValueError):
        raise PvtolInputError(f"{name} must be a pair (low, high) of finite numbers, got {_show(value)}") from None
    if not lo < hi:
        raise PvtolInputError(f"{name} must be (low, high) with low < high, got {_show(value)}")
    return lo, hi


def plot_path(
    results,
    *,
    ax=None,
    labels=None,
    every: float | None = None,
    size: float | None = None,
    inputs: bool = True,
    title: str | None = None,
    xlim=None,
    ylim=None,
    legend: bool = True,
):
    """The path (x(t), y(t)) of each run, the aircraft drawn along it, start and end marked.

    Parameters
    ----------
    results
        a `pvtol.SimulationResult` (single or batch: every trajectory is a run), a sequence of
        them, or a mapping {label: result}.
    ax
        the Axes to draw on; default a new pyplot figure.
    labels
        one legend label per trajectory; default what tells the runs apart (ε, controller).
    every
        time between two drawings of the aircraft along a path (> 0); default: five drawings
        evenly spaced along each path (by distance travelled), its start and its last known
        state included.
    size
        the aircraft's half-span in data units; default 5 % of the paths' extent.
    inputs
        draw the thrust vector and the rolling moment at each instant (see
        `pvtol.viz.aircraft.AircraftDrawing`; the largest |u1| of the runs draws 2.5
        half-spans).
    title
        the Axes' title; default the controller and ε that the runs share.
    xlim, ylim
        (low, high) of the axes; default the paths' extent with room for the aircraft.
    legend
        a legend when there is more than one run.

    Returns
    -------
    matplotlib.figure.Figure
        The figure. The path is the first line drawn for each run (``ax.lines``) and holds the
        result's x and y samples as they are (NaN after a trajectory ended). Start: a circle; last
        known state: a square; the controller's hover target: a grey plus. Equal aspect: a metre is
        a metre.

    Raises
    ------
    PvtolInputError
        For results that are not simulation results, or a non-positive every or size.
    """
    from matplotlib.axes import Axes

    rs = runs(results, labels)
    if ax is not None and not isinstance(ax, Axes):
        raise PvtolInputError(f"ax must be a matplotlib Axes or None, got {_show(ax)}")
    if every is not None:
        every = finite_float("every", every, positive=True)
    size = default_size(rs) if size is None else finite_float("size", size, positive=True)
    xlim, ylim = _limits("xlim", xlim), _limits("ylim", ylim)
    if not isinstance(inputs, bool) or not isinstance(legend, bool):
        raise PvtolInputError(f"inputs and legend must be True or False, got {_show(inputs)}, {_show(legend)}")
    if ax is None:
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6.4, 4.8), layout="constrained")
    fig = ax.figure
    thrust_scale, moment_scale = input_scales(rs, size)
    for i, run in enumerate(rs):
        color = f"C{i % 10}"
        xy = run.result.states[:, :2]
        ax.plot(xy[:, 0], xy[:, 1], color=color, linewidth=1.2, label=run.label, zorder=2)
        t0 = float(run.t[0])
        if every is None:  # evenly along the path, so that the drawings do not pile up where it hovers
            dist = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(run.states[:, :2], axis=0).T))])
            if dist[-1] > 0:
                keep = np.concatenate([[True], np.diff(dist) > 0])  # np.interp needs increasing distances
                instants = np.interp(np.linspace(0, dist[-1], DEFAULT_AIRCRAFT), dist[keep], run.t[keep])
            else:
                instants = np.array([t0])
        else:
            instants = t0 + every * np.arange(math.floor((run.t_last - t0) / every * (1 + 1e-12)) + 1)
        states, u, _ = interpolate(run, instants)
        for s, uk in zip(states, u):
            drawing = AircraftDrawing(
                ax, size=size, color=color, thrust_scale=thrust_scale, moment_scale=moment_scale, zorder=3
            )
            drawing.update(s[0], s[1], s[2], *(uk if inputs else (None, None)))
        ax.plot(*run.states[0, :2], "o", color=color, markersize=6, zorder=4)
        ax.plot(*run.states[-1, :2], "s", color=color, markersize=6, zorder=4, markerfacecolor="white")
    for target in {r.target for r in rs if r.target is not None}:
        ax.plot(*target, "+", color="0.4", markersize=12, markeredgewidth=1.5, zorder=1)
    ax.set_aspect("equal", adjustable="box")
    if xlim is not None:
        ax.set_xlim(*xlim)
    if ylim is not None:
        ax.set_ylim(*ylim)
    if xlim is None or ylim is None:
        pad = 2.6 * size  # room for the wing, the fans and the arrows around a path's ends
        x0, x1, y0, y1 = extent(rs)
        if xlim is None:
            ax.set_xlim(x0 - pad, x1 + pad)
        if ylim is None:
            ax.set_ylim(y0 - pad, y1 + pad)
    ax.set_xlabel(axis_label("x", rs[0].units))
    ax.set_ylabel(axis_label("y", rs[0].units))
    ax.grid(True, alpha=0.3)
    ax.set_title(common_title(rs) if title is None else str(title))
    if legend and len(rs) > 1:
        ax.legend(loc="best", fontsize="small")
    return fig
