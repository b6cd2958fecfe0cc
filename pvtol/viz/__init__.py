"""Figures (matplotlib, imported lazily inside each function). Every function returns a
``matplotlib.figure.Figure`` built without pyplot; nothing is shown. Save with
:func:`save_figure` or ``fig.savefig``.
"""

from .plots import FIGURE_FORMATS, plot_states, plot_states_and_inputs, save_figure
from .aircraft import AircraftDrawing
from .animate import ANIMATION_FORMATS, Animation, animate
from .path import plot_path

__all__ = ["plot_states", "plot_states_and_inputs", "save_figure", "FIGURE_FORMATS"]
__all__ += ["AircraftDrawing", "Animation", "animate", "plot_path", "ANIMATION_FORMATS"]
