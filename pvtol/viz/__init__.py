"""Figures (matplotlib, imported lazily inside each function). Every plot function draws on
``ax=``/``axes=`` when given, else on a new figure created through ``matplotlib.pyplot`` (so
``plt.show()`` shows it in a script or notebook and ``plt.close(fig)`` frees it), and returns the
Figure; nothing is shown. Labels and units come from one notation table, `pvtol.viz._labels`.
Save with `save_figure` (``close=True`` frees the figure) or ``fig.savefig``.
"""

from ._labels import UNIT_SYSTEMS, equals, label, symbol, unit
from .aircraft import AircraftDrawing
from .animate import ANIMATION_FORMATS, Animation, animate
from .path import plot_path
from .plots import FIGURE_FORMATS, plot_states, plot_states_and_inputs, save_figure

__all__ = [
    "plot_states",
    "plot_states_and_inputs",
    "save_figure",
    "FIGURE_FORMATS",
    "label",
    "symbol",
    "unit",
    "equals",
    "UNIT_SYSTEMS",
    "AircraftDrawing",
    "Animation",
    "animate",
    "plot_path",
    "ANIMATION_FORMATS",
]
