"""A controller written as a plain Python function: the documented slower path.

``PythonController(fn)`` wraps ``fn(t, state) -> (u1, u2)``, where state is the plant state
(6,) (followed by the controller's own states if ``n_states`` > 0; then fn returns
(u1, u2, *their derivatives)). The compiled kernel calls back into Python once per stage, so
this runs orders of magnitude slower than a compiled law, and on one core. Return a
non-finite value where the law is undefined; an exception in fn stops the simulation and is
raised again by ``simulate``.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numba import objmode

from .. import _interrupt
from .._jit import jit
from .._nbtypes import LAW_SIG, OUT_OF_DOMAIN
from .._validate import PvtolInputError, _show, whole_number
from .base import Controller

#: live Python laws by slot; the compiled bridge finds its function through p[0]
_REGISTRY: dict[int, PythonController] = {}
_ERRORS: dict[int, BaseException] = {}
_SLOTS = itertools.count()
PYTHON_ERROR = 2
#: most states of a Python controller's own (each is integrated with the plant's six)
MAX_OWN_STATES = 1000


def _numbers(raw) -> np.ndarray | None:
    """What a law returned as a flat float array, or None when it is not numbers (a string, a
    dict, a ragged list, None): numpy would read "1.5" as 1.5 and raise its own errors for the rest."""
    if isinstance(raw, (str, bytes, dict)):
        return None
    try:
        arr = np.asarray(raw)
    except (ValueError, TypeError):
        return None
    if arr.dtype.kind not in "biuf":
        return None
    return np.asarray(arr, dtype=float).ravel()


def _call(slot: int, t: float, s: np.ndarray, u: np.ndarray, ds: np.ndarray) -> int:
    ctrl = _REGISTRY[slot]
    try:
        if _interrupt.pending:  # Ctrl-C, held while the kernel runs: stop at this callback
            raise KeyboardInterrupt
        raw = ctrl.fn(t, s.copy())
    except BaseException as exc:  # handed back to simulate(), which raises it
        _ERRORS.setdefault(slot, exc)
        return PYTHON_ERROR
    want = 2 + ctrl.n_states
    out = _numbers(raw)
    if out is None:
        _ERRORS.setdefault(
            slot,
            PvtolInputError(
                f"controller function {ctrl.label!r} returned {_show(raw)}; it must return {want} numbers "
                "(u1, u2" + (", the derivatives of its own states" if ctrl.n_states else "") + ") as a tuple, "
                "list or array"
            ),
        )
        return PYTHON_ERROR
    if out.size != want:
        _ERRORS.setdefault(
            slot,
            PvtolInputError(f"controller function {ctrl.label!r} returned {out.size} values; it must return {want}"),
        )
        return PYTHON_ERROR
    if not np.all(np.isfinite(out)):
        return OUT_OF_DOMAIN
    u[0], u[1] = out[0], out[1]
    ds[6 : 6 + ctrl.n_states] = out[2:]
    return 0


@jit(LAW_SIG, error_model="numpy")
def python_bridge_law(t, s, p, u, ds):
    slot = int(p[0])
    with objmode(status="int64"):
        status = _call(slot, t, s, u, ds)
    return status


@dataclass(frozen=True, eq=False)
class PythonController(Controller):
    """A Python function as a controller (the slow path: the kernel calls back into Python).

    Parameters
    ----------
    fn : callable
        The law ``fn(t, state) -> (u1, u2)``; a value of the wrong size is an error when it is called.
    label : str
        Its name in results.
    n_own_states : int
        The number of its own states (0).
    target : tuple of float
        The hover point (x, y).

    Raises
    ------
    PvtolInputError
        For an `fn` that is not callable, a `label` that is not a string or an invalid `target`.
    """

    fn: Callable = None
    label: str = "python"
    n_own_states: int = 0
    target: tuple[float, float] = (0.0, 0.0)
    slot: int = field(default_factory=lambda: next(_SLOTS), init=False)

    name = "python"
    law = staticmethod(python_bridge_law)
    parallel_safe = False

    def __post_init__(self):
        if not callable(self.fn):
            raise PvtolInputError(f"PythonController needs a callable fn(t, state) -> (u1, u2), got {_show(self.fn)}")
        if not isinstance(self.label, str):
            raise PvtolInputError(f"label must be a string, got {_show(self.label)}")
        object.__setattr__(self, "n_own_states", whole_number("n_own_states", self.n_own_states, most=MAX_OWN_STATES))
        self._check_target()
        _REGISTRY[self.slot] = self

    @property
    def n_states(self) -> int:  # type: ignore[override]
        return self.n_own_states

    def params_array(self) -> np.ndarray:
        return np.array([float(self.slot)])

    def take_error(self) -> BaseException | None:
        return _ERRORS.pop(self.slot, None)

    def to_dict(self) -> dict:
        return {"name": self.name, "function": self.label, "target": list(self.target)}
