"""Runge–Kutta methods as data.

A :class:`ButcherTableau` holds an explicit method's coefficients and is checked when built;
the one generic stepper in :mod:`pvtol.integrators.kernel` runs any of them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import _dop853_data as _d


def _frozen(a) -> np.ndarray:
    arr = np.array(a, dtype=np.float64)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class ButcherTableau:
    """An explicit Runge–Kutta method.

    A (s, s) strictly lower triangular, b (s,), c (s,); ``order`` of the propagating solution.
    Embedded pairs add ``error_order`` and error weights ``e`` of length s + 1 applied to the
    s stages and to f(t + h, y_new); DOP853 adds a second (3rd-order) estimator ``e3`` that is
    combined with ``e`` as in Hairer's code. ``fsal``: the last stage is f(t + h, y_new).
    """

    name: str
    A: np.ndarray
    b: np.ndarray
    c: np.ndarray
    order: int
    error_order: int | None = None
    e: np.ndarray | None = None
    e3: np.ndarray | None = None
    fsal: bool = False
    description: str = field(default="", compare=False)

    def __post_init__(self):
        for name in ("A", "b", "c", "e", "e3"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _frozen(getattr(self, name)))
        s = len(self.b)
        if self.A.shape != (s, s) or self.c.shape != (s,):
            raise ValueError(f"tableau {self.name}: A must be ({s}, {s}) and c ({s},), got {self.A.shape}, {self.c.shape}")
        if np.any(np.triu(self.A) != 0):
            raise ValueError(f"tableau {self.name}: A must be strictly lower triangular (explicit method)")
        if not np.allclose(self.A.sum(axis=1), self.c, atol=1e-14, rtol=0):
            raise ValueError(f"tableau {self.name}: rows of A must sum to c")
        if abs(self.b.sum() - 1.0) > 1e-14:
            raise ValueError(f"tableau {self.name}: b must sum to 1, sums to {self.b.sum()!r}")
        if self.order < 1:
            raise ValueError(f"tableau {self.name}: order must be >= 1")
        if (self.e is None) != (self.error_order is None):
            raise ValueError(f"tableau {self.name}: give both error_order and e, or neither")
        for name in ("e", "e3"):
            w = getattr(self, name)
            if w is not None:
                if w.shape != (s + 1,):
                    raise ValueError(f"tableau {self.name}: {name} must have length s + 1 = {s + 1}")
                if abs(w.sum()) > 1e-13:
                    raise ValueError(f"tableau {self.name}: error weights {name} must sum to 0")
        if self.e3 is not None and self.e is None:
            raise ValueError(f"tableau {self.name}: e3 needs e")
        if self.fsal and not (np.array_equal(self.A[-1], self.b) and self.c[-1] == 1.0):
            raise ValueError(f"tableau {self.name}: fsal needs the last row of A equal to b and c[-1] = 1")

    @property
    def stages(self) -> int:
        return len(self.b)

    @property
    def adaptive(self) -> bool:
        return self.e is not None


RK4 = ButcherTableau(
    name="rk4",
    A=[[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1, 0]],
    b=[1 / 6, 1 / 3, 1 / 3, 1 / 6],
    c=[0, 0.5, 0.5, 1],
    order=4,
    description="classical Runge–Kutta, fixed step",
)

DOPRI5 = ButcherTableau(
    name="dopri5",
    A=[[0, 0, 0, 0, 0, 0, 0],
       [1 / 5, 0, 0, 0, 0, 0, 0],
       [3 / 40, 9 / 40, 0, 0, 0, 0, 0],
       [44 / 45, -56 / 15, 32 / 9, 0, 0, 0, 0],
       [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0, 0, 0],
       [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0, 0],
       [35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0]],
    b=[35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0],
    c=[0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1, 1],
    order=5,
    error_order=4,
    # b − b̂ (Dormand & Prince 1980), over the 7 stages and f_new (which FSAL makes stage 7)
    e=[71 / 57600, 0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40, 0],
    fsal=True,
    description="Dormand–Prince 5(4), adaptive, first same as last",
)


def _dop853() -> ButcherTableau:
    A = np.zeros((12, 12))
    for i, j, v in _d.A_ENTRIES:
        A[i, j] = v
    return ButcherTableau(name="dop853", A=A, b=_d.B, c=_d.C, order=8, error_order=7,
                          e=_d.E5, e3=_d.E3,
                          description="Dormand–Prince 8(5,3) as in Hairer's DOP853, adaptive")


DOP853 = _dop853()

class MethodTable(dict):
    """name -> tableau, whose names are matched without regard to case and which takes scipy's
    names where the method is the same: ``RK45`` (scipy's Dormand–Prince 5(4)) is dopri5,
    ``DOP853`` is dop853. Lookups by the validators go through :meth:`resolve`; the dict itself
    (iteration, ``[]``) holds the canonical names only."""

    #: other names of the same methods (lower case): scipy.integrate.solve_ivp's
    ALIASES = {"rk45": "dopri5"}
    #: scipy's methods that are not these (named in the refusal)
    OTHERS = ("RK23", "Radau", "BDF", "LSODA")

    def resolve(self, value) -> str | None:
        """The canonical name of ``value`` ("RK45" -> "dopri5", "DOP853" -> "dop853"), or None."""
        if not isinstance(value, str):
            return None
        if value in self:
            return value
        key = value.lower()
        lower = {name.lower(): name for name in self}
        key = self.ALIASES.get(key, key)
        return lower.get(key)

    def valid_text(self) -> str:
        """The valid names for a message: the names, the aliases, what is not available."""
        aliases = ", ".join(f"{a.upper()} = {c}" for a, c in self.ALIASES.items() if c in self)
        return (f"{', '.join(self)} (any case; scipy's {aliases}, DOP853 = dop853; scipy's "
                f"{', '.join(self.OTHERS)} are not available)")


METHODS: MethodTable = MethodTable({t.name: t for t in (RK4, DOPRI5, DOP853)})
