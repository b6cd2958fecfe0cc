"""The simulator: owns time, feedback (continuous or sample-and-hold) and actuator limits."""

from ..integrators import Status
from .core import DEFAULTS, simulate
from .result import CSV_HEADER, SimulationResult, atomic_write

__all__ = ["simulate", "SimulationResult", "Status", "CSV_HEADER", "DEFAULTS", "atomic_write"]
