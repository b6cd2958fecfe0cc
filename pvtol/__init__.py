"""pvtol: the PVTOL aircraft, the Fantoni–Lozano–Castillo stabilizing law, and a compiled simulator.

    >>> import pvtol
    >>> res = pvtol.simulate([2, 4, 1.0471975511965976, 3, 1, 1], 20.0, eps=0.3)
    >>> res.status_names
    'finished'
"""

from ._validate import PvtolInputError
from ._version import __version__
from .controllers import PaperController, PaperGains, PythonController
from .model import Params, STATE_NAMES, INPUT_NAMES
from .simulate import SimulationResult, Status, simulate

#: the paper's section-5 initial state (x, y, θ, ẋ, ẏ, θ̇)
PAPER_X0 = (2.0, 4.0, 1.0471975511965976, 3.0, 1.0, 1.0)

__all__ = ["simulate", "SimulationResult", "Status", "Params", "PaperController", "PaperGains",
           "PythonController", "PvtolInputError", "STATE_NAMES", "INPUT_NAMES", "PAPER_X0", "__version__"]
