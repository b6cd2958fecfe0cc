"""Time-response figures of the paper's section 5 (Figs. 2 and 3).

One skeleton (:func:`_time_panels`) draws every plot: a grid of panels sharing the time axis,
one line per result, a legend when several results are overlaid. Figures are created with
``matplotlib.figure.Figure`` (no pyplot, no global state, no GUI backend), so they work headless
and never pop up; matplotlib is imported only when a function is called.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path


from .._validate import PvtolInputError
from ..model import N_STATES
from ..simulation import SimulationResult, atomic_write

#: axis names of the six states and the two inputs (mathtext), in the package's state order
STATE_LABELS = (r"$x$", r"$y$", r"$\theta$", r"$\dot{x}$", r"$\dot{y}$", r"$\dot{\theta}$")
INPUT_LABELS = (r"$u_1$", r"$u_2$")
#: file formats save_figure accepts (by suffix)
FIGURE_FORMATS = (".png", ".pdf", ".svg")


def _series(results, labels) -> list[tuple[str, SimulationResult]]:
    """(label, single-trajectory result) pairs from a result, a batch, a sequence or a mapping."""
    if isinstance(results, Mapping):
        items = [(str(k), v) for k, v in results.items()]
        if labels is not None:
            raise PvtolInputError("labels: give labels either as the mapping's keys or as labels=, not both")
    else:
        seq = [results] if isinstance(results, SimulationResult) else list(results) \
            if isinstance(results, Sequence) else None
        if seq is None:
            raise PvtolInputError(f"results must be a SimulationResult, a sequence or a mapping of them; "
                                  f"got {type(results).__name__}")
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
        return list(zip(labels, (s for _, s in flat)))
    return [(key if key is not None else f"ε = {float(s.eps):g}", s) for key, s in flat]


def _time_panels(series, panels, *, ncols: int, title: str | None, figsize):
    """The one skeleton: panels[k] = (y-axis label, function(result) -> values over result.t),
    laid out column by column on a grid with ``ncols`` columns and a shared time axis."""
    from matplotlib.figure import Figure

    nrows = -(-len(panels) // ncols)
    fig = Figure(figsize=figsize, layout="constrained")
    axes = fig.subplots(nrows, ncols, sharex=True, squeeze=False)
    for k, (ylabel, values) in enumerate(panels):
        ax = axes[k % nrows, k // nrows]
        for label, res in series:
            ax.plot(res.t, values(res), label=label, linewidth=1.2)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel(r"$t$")
    for k in range(len(panels), nrows * ncols):  # unused cells
        axes[k % nrows, k // nrows].set_visible(False)
    if len(series) > 1:
        handles, names = axes[0, 0].get_legend_handles_labels()
        fig.legend(handles, names, loc="outside lower center", ncols=min(len(series), 6), frameon=False)
    if title:
        fig.suptitle(title)
    return fig


def _default_title(series, what: str) -> str:
    if len(series) == 1:
        return f"PVTOL, paper law: {what}, {series[0][0]}"
    return f"PVTOL, paper law: {what}"


def _state_panels():
    return [(STATE_LABELS[k], (lambda r, k=k: r.states[:, k])) for k in range(N_STATES)]


def plot_states(results, *, title: str | None = None, labels=None, figsize=(9.0, 7.0)):
    """Fig. 2 of the paper: x, y, θ (left) and ẋ, ẏ, θ̇ (right) against time.

    results: a single-trajectory SimulationResult, a batch (one line per trajectory), a sequence
             of results, or a mapping label -> result (overlaid, with a legend).
    labels:  legend labels, one per trajectory (default "ε = …").
    Returns the matplotlib Figure.
    """
    series = _series(results, labels)
    return _time_panels(series, _state_panels(), ncols=2,
                        title=_default_title(series, "states") if title is None else title, figsize=figsize)


def plot_states_and_inputs(results, *, title: str | None = None, labels=None, figsize=(9.0, 9.0)):
    """Fig. 3 of the paper: the six states and the two inputs u1 (thrust), u2 (rolling moment).

    Same arguments as :func:`plot_states`. Returns the matplotlib Figure.
    """
    series = _series(results, labels)
    panels = _state_panels()
    panels = panels[:3] + [(INPUT_LABELS[0], lambda r: r.inputs[:, 0])] + panels[3:] + \
        [(INPUT_LABELS[1], lambda r: r.inputs[:, 1])]
    return _time_panels(series, panels, ncols=2,
                        title=_default_title(series, "states and inputs") if title is None else title,
                        figsize=figsize)


def save_figure(fig, path, *, dpi: int = 120) -> Path:
    """Write fig to path (format from the suffix: .png, .pdf or .svg), atomically."""
    path = Path(path)
    fmt = path.suffix.lower()
    if fmt not in FIGURE_FORMATS:
        raise PvtolInputError(f"cannot save a figure as {path.name!r}: use one of {', '.join(FIGURE_FORMATS)}")
    return atomic_write(path, lambda tmp: fig.savefig(tmp, format=fmt[1:], dpi=dpi))


__all__ = ["plot_states", "plot_states_and_inputs", "save_figure", "STATE_LABELS", "INPUT_LABELS",
           "FIGURE_FORMATS"]
