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
from .simulation import SimulationResult, Status, simulate
from .analysis.reproduce import PAPER_X0, reproduce

__all__ = ["simulate", "SimulationResult", "Status", "Params", "PaperController", "PaperGains",
           "PythonController", "PvtolInputError", "STATE_NAMES", "INPUT_NAMES", "PAPER_X0", "reproduce", "__version__"]
