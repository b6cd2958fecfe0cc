"""Where a figure's axes come from: the caller's (``ax=`` / ``axes=``) or a new pyplot figure.

Every plot function of ``pvtol.viz`` takes ``ax=None`` (one panel) or ``axes=None`` (several, a
sequence of Axes in the order the function documents) and returns the Figure. Without them the
figure is created by ``matplotlib.pyplot.subplots`` with the constrained layout, so pyplot
manages it (``plt.show()`` shows it, ``plt.close(fig)`` frees it); with them the function draws
into those Axes only, and figure-level decorations (the overall title, a legend below the
panels) go to the first of them instead.
"""

from __future__ import annotations

from .._validate import PvtolInputError


def _is_axes(obj) -> bool:
    from matplotlib.axes import Axes

    return isinstance(obj, Axes)


def _root(ax):
    """The top-level Figure an Axes is drawn on (also when it sits in a SubFigure)."""
    try:
        return ax.get_figure(root=True)  # matplotlib >= 3.10
    except TypeError:
        fig = ax.figure
        while getattr(fig, "figure", fig) is not fig:  # SubFigure.figure is the parent's root
            fig = fig.figure
        return fig


def new_axes(nrows: int, ncols: int, *, figsize, **kw):
    """A pyplot-managed figure and its (nrows, ncols) array of Axes."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(nrows, ncols, figsize=figsize, layout="constrained", squeeze=False, **kw)
    return fig, axes


def one_axes(ax, *, figsize, name: str = "ax"):
    """(figure, axes, owned): the caller's Axes, or a new pyplot figure with one Axes."""
    if ax is None:
        fig, axes = new_axes(1, 1, figsize=figsize)
        return fig, axes[0, 0], True
    if not _is_axes(ax):
        raise PvtolInputError(
            f"{name}: need a matplotlib Axes (e.g. from plt.subplots()) or None; got {type(ax).__name__}"
        )
    return _root(ax), ax, False


def panel_axes(
    axes, n: int, *, nrows: int, ncols: int, figsize, what: str, column_major: bool = False, name: str = "axes", **kw
):
    """(figure, the n Axes in panel order, owned).

    Without ``axes``: a new pyplot figure with an (nrows, ncols) grid; panel k sits at row-major
    position k, or column by column with ``column_major``; unused cells are hidden. With ``axes``:
    a sequence (or array) of exactly n Axes of one figure, in panel order (``what`` names them
    for the error message)."""
    if axes is None:
        fig, grid = new_axes(nrows, ncols, figsize=figsize, **kw)
        cells = list(grid.T.ravel() if column_major else grid.ravel())
        for extra in cells[n:]:
            extra.set_visible(False)
        return fig, cells[:n], True
    need = f"a sequence of {n} matplotlib Axes ({what})"
    if _is_axes(axes) or isinstance(axes, (str, bytes)):
        raise PvtolInputError(f"{name}: need {need}; got one {type(axes).__name__}")
    try:
        seq = list(axes.ravel() if hasattr(axes, "ravel") else axes)
    except TypeError:
        raise PvtolInputError(f"{name}: need {need}; got {type(axes).__name__}") from None
    if len(seq) != n:
        raise PvtolInputError(f"{name}: need {need}; got {len(seq)} item(s)")
    bad = [type(a).__name__ for a in seq if not _is_axes(a)]
    if bad:
        raise PvtolInputError(f"{name}: every item must be a matplotlib Axes; got {bad[0]}")
    if len({id(_root(a)) for a in seq}) != 1:
        raise PvtolInputError(f"{name}: the Axes must all belong to one figure")
    return _root(seq[0]), seq, False


def title(fig, first_ax, text, owned: bool) -> None:
    """The overall title: the figure's suptitle when the function made the figure, else the
    title of the first of the caller's Axes (their figure is theirs)."""
    if not text:
        return
    if owned:
        fig.suptitle(text)
    else:
        first_ax.set_title(text, fontsize="medium")


def legend_below(fig, first_ax, handles, labels, *, owned: bool, ncols: int, **kw) -> None:
    """A legend below the panels of a figure the function made, else on the first given Axes."""
    if not handles:
        return
    if owned:
        fig.legend(handles, labels, loc="outside lower center", ncols=ncols, frameon=False, **kw)
    else:
        first_ax.legend(handles, labels, fontsize=7, **kw)


__all__ = ["legend_below", "new_axes", "one_axes", "panel_axes", "title"]
