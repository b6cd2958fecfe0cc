"""Figures (matplotlib, imported lazily inside each function). Every function returns a
``matplotlib.figure.Figure`` built without pyplot; nothing is shown. Save with
:func:`save_figure` or ``fig.savefig``.
"""

from .plots import FIGURE_FORMATS, plot_states, plot_states_and_inputs, save_figure

__all__ = ["plot_states", "plot_states_and_inputs", "save_figure", "FIGURE_FORMATS"]
