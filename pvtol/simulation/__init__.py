"""The simulator: owns time, feedback (continuous or sample-and-hold) and actuator limits."""

from ..integrators import Status
from .core import DEFAULTS, Simulator, output_grid, simulate
from .openloop import step
from .options import Integration, Limits, Outcomes, Plant, Sampling
from .result import CSV_HEADER, SimulationResult, atomic_write
from .si import SIResult

__all__ = [
    "simulate",
    "Simulator",
    "Plant",
    "Integration",
    "Sampling",
    "Limits",
    "Outcomes",
    "step",
    "output_grid",
    "SimulationResult",
    "SIResult",
    "Status",
    "CSV_HEADER",
    "DEFAULTS",
    "atomic_write",
]
