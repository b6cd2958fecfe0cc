"""Runge–Kutta integration of controlled ODEs, compiled and batched. Knows nothing of aircraft.

`kernel` is the scalar stepper (one trajectory at a time), `lanes` the SIMD one (trajectories in
lockstep lanes), `tableau` the methods as data; `policy` is what both steppers decide per
trajectory (accept or reject, the next step size, termination, metrics, the settling time) and
every constant of it.
"""

from enum import IntEnum

from . import kernel, policy
from .tableau import DOP853, DOPRI5, METHODS, RK4, ButcherTableau


class Status(IntEnum):
    """How a trajectory ended."""

    FINISHED = kernel.FINISHED  #: reached t_final
    CONVERGED = kernel.CONVERGED  #: ‖state − target‖ fell below converge_tol (early stop)
    DIVERGED = kernel.DIVERGED  #: non-finite state, or ‖state − target‖ above diverge_bound
    LEFT_DOMAIN = kernel.LEFT_DOMAIN  #: the controller could not be evaluated (e.g. |θ| ≥ π/2)
    STEP_LIMIT = kernel.STEP_LIMIT  #: max_steps reached, or the step size underflowed


__all__ = ["ButcherTableau", "METHODS", "RK4", "DOPRI5", "DOP853", "Status", "kernel", "policy"]
