"""pvtol: the PVTOL aircraft, the Fantoni–Lozano–Castillo stabilizing law, and a compiled simulator.

    >>> import pvtol
    >>> res = pvtol.simulate([2, 4, 1.0471975511965976, 3, 1, 1], 20.0, eps=0.3)
    >>> res.status_names
    'finished'

The names below are imported on first use (PEP 562), so ``import pvtol`` and the command line's
start-up load neither numba nor scipy until something needs them.
"""

from __future__ import annotations

import importlib

from ._version import __version__

#: public name -> the module that defines it
_NAMES = {
    "simulate": ".simulation",
    "Simulator": ".simulation",
    "step": ".simulation",
    "SimulationResult": ".simulation",
    "Status": ".simulation",
    "Plant": ".simulation",
    "Integration": ".simulation",
    "Sampling": ".simulation",
    "Limits": ".simulation",
    "Outcomes": ".simulation",
    "Params": ".model",
    "STATE_NAMES": ".model",
    "INPUT_NAMES": ".model",
    "Aircraft": ".model.aircraft",
    "aircraft_presets": ".model.aircraft",
    "PaperController": ".controllers",
    "PaperGains": ".controllers",
    "PythonController": ".controllers",
    "PvtolInputError": "._validate",
    "PAPER_X0": ".analysis.reproduce",
    "reproduce": ".analysis.reproduce",
}
#: subpackages reachable as attributes (``pvtol.controllers.make``) after ``import pvtol``
_SUBPACKAGES = ("analysis", "cli", "controllers", "integrators", "interop", "model", "simulation", "viz", "_nbtypes")

__all__ = [*_NAMES, "__version__"]


def __getattr__(name: str):
    if name in _NAMES:
        value = getattr(importlib.import_module(_NAMES[name], __name__), name)
    elif name in _SUBPACKAGES:
        value = importlib.import_module(f".{name}", __name__)
    else:
        raise AttributeError(f"module 'pvtol' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_NAMES, *_SUBPACKAGES})
