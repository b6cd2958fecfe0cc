"""Physical parameters of the PVTOL model."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import PvtolInputError, finite_float

STATE_NAMES = ("x", "y", "theta", "x_dot", "y_dot", "theta_dot")
INPUT_NAMES = ("u1", "u2")
N_STATES = len(STATE_NAMES)
N_INPUTS = len(INPUT_NAMES)
#: the state that is an angle: distances to a target take it modulo 2π
ANGLE_STATE = STATE_NAMES.index("theta")


@dataclass(frozen=True)
class Params:
    """The parameters of eq. (1): a frozen, validated value.

    Parameters
    ----------
    eps : float
        The coupling of the rolling moment into the lateral acceleration (the paper's ε).
    gravity : float
        The gravitational acceleration (> 0); the paper normalizes it to 1.
    drag : float
        The linear drag coefficient per unit mass (>= 0): ẍ gets −drag·ẋ and ÿ gets −drag·ẏ, as in
        python-control's ducted-fan model (c/m there, here in normalized time); 0, the default, is
        the paper's model. `pvtol.Aircraft` computes it from c [N s/m].

    Raises
    ------
    PvtolInputError
        For a value that is not finite, a gravity that is not positive or a negative drag.
    """

    eps: float = 0.0
    gravity: float = 1.0
    drag: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "eps", finite_float("eps", self.eps))
        object.__setattr__(self, "gravity", finite_float("gravity", self.gravity, positive=True))
        object.__setattr__(self, "drag", finite_float("drag", self.drag, nonnegative=True))

    @staticmethod
    def check(params, name: str = "params") -> Params:
        """params itself, if it is a Params.

        Parameters
        ----------
        params : object
            The value to check.
        name : str
            Its name in the message.

        Returns
        -------
        Params
            params.

        Raises
        ------
        PvtolInputError
            If params is not a Params (a PvtolInputError is also a TypeError).
        """
        if not isinstance(params, Params):
            raise PvtolInputError(f"{name} must be pvtol.Params, got {type(params).__name__}")
        return params

    @property
    def hover_input(self) -> np.ndarray:
        """The input (u1, u2) that holds the aircraft at rest with θ = 0."""
        return np.array([self.gravity, 0.0])

    def as_array(self) -> np.ndarray:
        """The parameter vector the compiled field reads: [eps, gravity, drag]."""
        return np.array([self.eps, self.gravity, self.drag])

    def to_dict(self) -> dict:
        """eps and gravity, and drag when it is not 0 (so that the records of drag-free runs, and
        the fingerprints of their results folders, have no drag entry)."""
        out = {"eps": self.eps, "gravity": self.gravity}
        if self.drag:
            out["drag"] = self.drag
        return out
