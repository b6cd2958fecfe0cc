"""The interface every controller implements.

A controller is a frozen object holding its gains and its *nominal* model (never the true
plant). The simulator reads four things from it:

- ``law``: a compiled function with signature `LAW_SIG` (``pvtol.controllers.LAW_SIG``),
  ``law(t, s, p, u, ds) -> status``, writing the input u = (u1, u2) and, for controllers with
  their own states, their derivatives into ds[6:]; it returns ``OUT_OF_DOMAIN`` where it is
  undefined. It must not read anything but its arguments.
- ``params_array()``: the float vector p the law reads.
- ``n_states`` and ``initial_states(x0)``: the controller's own states (0 for static feedback).
- ``target``: the hover point (x*, y*) it stabilizes.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numba import types

from .. import _nbtypes
from .._interrupt import held
from .._jit import compiled, jit
from .._nbtypes import LawType, by_address
from .._validate import PvtolInputError, _show, finite_array, finite_float, items
from ..model import N_INPUTS, N_STATES, Params

LAW_SIG = _nbtypes.LAW_SIG
"""The compiled signature of a controller's law: ``law(t, s, p, u, ds) -> status``.

``@numba.njit(LAW_SIG)`` compiles a law that the simulator's kernels call: t the time, s the state
(the plant's six entries, then the controller's own), p the float vector of the controller's
``params_array()``; the law writes the input (u1, u2) into u and the derivatives of its own states
into ds[6:], and returns 0, or `OUT_OF_DOMAIN` where it is undefined.
"""

OUT_OF_DOMAIN = _nbtypes.OUT_OF_DOMAIN
"""The status a law returns at a state outside its domain (the trajectory stops there, with the
status `Status.LEFT_DOMAIN`)."""


@jit(
    types.int64[::1](LawType, types.float64[:, ::1], types.float64[:, ::1], types.float64[:, ::1]), error_model="numpy"
)
def _evaluate_law(law, S, P, U):
    """law at each row of S; returns the status of each row."""
    n = S.shape[0]
    status = np.zeros(n, dtype=np.int64)
    ds = np.zeros(S.shape[1])
    for i in range(n):
        status[i] = law(0.0, S[i], P[i], U[i], ds)
    return status


class Controller:
    """Base class; subclasses are frozen dataclasses with a class attribute ``law``."""

    name: ClassVar[str] = ""
    n_states: ClassVar[int] = 0
    parallel_safe: ClassVar[bool] = True  # False for laws that call back into Python
    law = None
    target: tuple[float, float] = (0.0, 0.0)

    def _coerce_gains(self, gains_type: type, loops, what: str = "loop") -> None:
        """Accept ``gains`` as a gains_type or as a dict of its loops; anything else is an error."""
        if isinstance(self.gains, gains_type):
            return
        if not isinstance(self.gains, dict):
            raise PvtolInputError(
                f"gains must be {gains_type.__name__} or a dict with keys {', '.join(loops)}; got {_show(self.gains)}"
            )
        unknown = sorted(set(self.gains) - set(loops))
        if unknown:
            raise PvtolInputError(f"gains: unknown {what}(s) {', '.join(map(str, unknown))}; valid: {', '.join(loops)}")
        object.__setattr__(self, "gains", gains_type(**self.gains))

    def _check_model_and_target(self) -> None:
        """Validate ``model`` (a Params) and ``target`` (a pair of finite numbers) of a frozen
        dataclass controller, in place: the checks every controller's __post_init__ shares."""
        Params.check(self.model, "model")
        self._check_target()

    def _check_target(self) -> None:
        """Validate ``target``, the hover point (x*, y*): a pair of finite numbers."""
        xs, ys = items("target", self.target, 2, "a pair (x*, y*)")
        object.__setattr__(self, "target", (finite_float("target x*", xs), finite_float("target y*", ys)))

    def params_array(self) -> np.ndarray:
        raise NotImplementedError

    def to_dict(self) -> dict:
        raise NotImplementedError

    @property
    def own_state_names(self) -> tuple[str, ...]:
        """Names of the controller's own states (they follow the plant's six): c0, c1, … unless
        a controller names them."""
        return tuple(f"c{i}" for i in range(self.n_states))

    def initial_states(self, x0: np.ndarray) -> np.ndarray:
        """The controller's initial own states for plant states x0.

        Parameters
        ----------
        x0 : ndarray
            Plant states of shape (N, 6).

        Returns
        -------
        ndarray
            The initial own states, of shape (N, n_states) (N × 0 for a static law).
        """
        return np.zeros((x0.shape[0], self.n_states))

    def domain_error(self, x0: np.ndarray) -> str | None:
        """Why the law cannot be evaluated at some row of x0, or None.

        Parameters
        ----------
        x0 : ndarray
            Plant states of shape (N, 6).

        Returns
        -------
        str or None
            The reason, naming the first row outside the law's domain; None when every row is inside.
        """
        return None

    @property
    def reference_state(self) -> np.ndarray:
        """The hover state this controller stabilizes."""
        ref = np.zeros(N_STATES)
        ref[:2] = self.target
        return ref

    def __call__(self, state, t: float = 0.0) -> np.ndarray:
        """The input (u1, u2) for plant states, by the compiled law.

        Parameters
        ----------
        state : array_like
            A plant state of shape (6,) or states of shape (N, 6).
        t : float
            The time the law is evaluated at.

        Returns
        -------
        ndarray
            (u1, u2), of shape (2,) or (N, 2).

        Raises
        ------
        PvtolInputError
            For states that are not finite, of the wrong shape, or outside the law's domain.
        """
        s = finite_array("state", state, last=N_STATES)
        batch = np.atleast_2d(s)
        why = self.domain_error(batch)
        if why:
            raise PvtolInputError(why)
        full = np.array(np.hstack([batch, self.initial_states(batch)]), order="C")
        p = self.params_array()
        P = np.array(np.broadcast_to(p, (len(full), p.size)), order="C")
        U = np.zeros((len(full), N_INPUTS))
        evaluate, law = compiled(_evaluate_law).entry_point, by_address(self.law, LAW_SIG)
        with held():
            status = evaluate(law, full, P, U)
        if np.any(status != 0):
            raise PvtolInputError(f"controller {self.name!r} is undefined at state row {int(np.argmax(status != 0))}")
        return U if s.ndim == 2 else U[0]
