"""Runge–Kutta methods as data.

A `ButcherTableau` holds an explicit method's coefficients and is checked when built;
the one generic stepper in `pvtol.integrators.kernel` runs any of them.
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

    Embedded pairs add an error estimate of order ``error_order`` with weights ``e``, applied to
    the s stages and to f(t + h, y_new); DOP853 adds a second (3rd-order) estimator ``e3`` that is
    combined with ``e`` as in Hairer's code.

    Continuous extension (dense output), for adaptive methods: the stages are K[0..s-1], then
    K[s] = f(t + h, y_new) (the last stage itself when ``fsal``), then ``extra_c.size`` extra
    stages K[s+1+i] = f(t + extra_c[i] h, y + h Σ_j extra_A[i, j] K[j]) (j < s+1+i). Within a
    step, y(t + θh) = y + θ(F0 + (1−θ)(F1 + θ(F2 + (1−θ)(F3 + …)))) with F_r = h Σ_j W[r, j] K[j]
    and W = `dense`: Hairer's form (contd5, contd8), whose first three rows follow from b
    (y(1) = y_new, y'(0) = f(t, y), y'(1) = f(t + h, y_new); the kernel computes those three
    from y, y_new and the two f directly) and whose others are ``dense_d``.

    Parameters
    ----------
    name : str
        The method's name, as ``method=`` takes it.
    A : ndarray
        (s, s), strictly lower triangular.
    b : ndarray
        (s,), the weights of the propagating solution.
    c : ndarray
        (s,), the nodes.
    order : int
        The order of the propagating solution.
    error_order : int, optional
        The order of the embedded error estimate (None: a fixed-step method).
    e : ndarray, optional
        The error weights, length s + 1.
    e3 : ndarray, optional
        DOP853's second (3rd-order) error weights, length s + 1.
    fsal : bool
        Whether the last stage is f(t + h, y_new).
    dense_d : ndarray, optional
        The rows of W after the first three (the continuous extension's own coefficients).
    extra_A, extra_c : ndarray, optional
        The continuous extension's extra stages.
    dense_order : int, optional
        The order of the continuous extension (None: no extension).
    description : str
        One line for humans.

    Raises
    ------
    ValueError
        When the arrays do not make an explicit consistent method (shapes, A strictly lower
        triangular, rows of A summing to c, b summing to 1; checked on construction).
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
    dense_d: np.ndarray | None = None
    extra_A: np.ndarray | None = None
    extra_c: np.ndarray | None = None
    dense_order: int | None = None
    description: str = field(default="", compare=False)

    def __post_init__(self):
        for name in ("A", "b", "c", "e", "e3", "dense_d", "extra_A", "extra_c"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _frozen(getattr(self, name)))
        s = len(self.b)
        if self.A.shape != (s, s) or self.c.shape != (s,):
            raise ValueError(
                f"tableau {self.name}: A must be ({s}, {s}) and c ({s},), got {self.A.shape}, {self.c.shape}"
            )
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

        if self.dense_d is not None:
            self._check_dense()

    def _check_dense(self):
        s = self.stages
        n_x = 0 if self.extra_c is None else self.extra_c.size
        total = s + 1 + n_x
        if self.e is None or self.dense_order is None:
            raise ValueError(f"tableau {self.name}: dense output needs an adaptive method (e) and dense_order")
        if self.dense_d.ndim != 2 or self.dense_d.shape[1] != total:
            raise ValueError(f"tableau {self.name}: dense_d must have {total} columns (stages, f_new, extra stages)")
        if n_x:
            if self.extra_A is None or self.extra_A.shape != (n_x, total):
                raise ValueError(f"tableau {self.name}: extra_A must be ({n_x}, {total})")
            for i in range(n_x):
                if np.any(self.extra_A[i, s + 1 + i :] != 0):
                    raise ValueError(f"tableau {self.name}: extra stage {i} may use only the stages before it")
                if abs(self.extra_A[i].sum() - self.extra_c[i]) > 1e-13:
                    raise ValueError(f"tableau {self.name}: rows of extra_A must sum to extra_c")
        elif self.extra_A is not None:
            raise ValueError(f"tableau {self.name}: extra_A needs extra_c")

    @property
    def n_extra(self) -> int:
        """Extra stages of the continuous extension (0 without one)."""
        return 0 if self.extra_c is None else self.extra_c.size

    @property
    def has_dense(self) -> bool:
        return self.dense_d is not None

    @property
    def f_new_stage(self) -> int:
        """The row of K that holds f(t + h, y_new)."""
        return self.stages - 1 if self.fsal else self.stages

    @property
    def dense(self) -> np.ndarray | None:
        """W of the continuous extension (see the class docstring), or None."""
        if self.dense_d is None:
            return None
        s, total = self.stages, self.stages + 1 + self.n_extra
        b = np.zeros(total)
        b[:s] = self.b
        first, last = np.zeros(total), np.zeros(total)
        first[0] = 1.0
        last[self.f_new_stage] = 1.0
        return _frozen(np.vstack([b, first - b, 2 * b - first - last, self.dense_d]))

    @property
    def extended(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, c) over every row of K: the stages, f_new (row s; b and 1 unless fsal), the extra
        stages; square, (s + 1 + n_extra)."""
        s, total = self.stages, self.stages + 1 + self.n_extra
        A, c = np.zeros((total, total)), np.zeros(total)
        A[:s, :s], c[:s] = self.A, self.c
        if not self.fsal:
            A[s, :s], c[s] = self.b, 1.0
        if self.n_extra:
            A[s + 1 :], c[s + 1 :] = self.extra_A, self.extra_c
        return A, c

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
    A=[
        [0, 0, 0, 0, 0, 0, 0],
        [1 / 5, 0, 0, 0, 0, 0, 0],
        [3 / 40, 9 / 40, 0, 0, 0, 0, 0],
        [44 / 45, -56 / 15, 32 / 9, 0, 0, 0, 0],
        [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0, 0, 0],
        [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0, 0],
        [35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0],
    ],
    b=[35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0],
    c=[0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1, 1],
    order=5,
    error_order=4,
    # b − b̂ (Dormand & Prince 1980), over the 7 stages and f_new (which FSAL makes stage 7)
    e=[71 / 57600, 0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40, 0],
    fsal=True,
    # Hairer's dopri5 contd5: the 4th-order continuous extension, no extra stage
    dense_d=[
        [
            -12715105075 / 11282082432,
            0,
            87487479700 / 32700410799,
            -10690763975 / 1880347072,
            701980252875 / 199316789632,
            -1453857185 / 822651844,
            69997945 / 29380423,
            0,
        ]
    ],
    dense_order=4,
    description="Dormand–Prince 5(4), adaptive, first same as last",
)


def _dop853() -> ButcherTableau:
    A = np.zeros((12, 12))
    for i, j, v in _d.A_ENTRIES:
        A[i, j] = v
    extra = np.zeros((3, 16))
    for i, j, v in _d.A_EXTRA_ENTRIES:
        extra[i - 13, j] = v
    D = np.zeros((4, 16))
    for i, j, v in _d.D_ENTRIES:
        D[i, j] = v
    return ButcherTableau(
        name="dop853",
        A=A,
        b=_d.B,
        c=_d.C,
        order=8,
        error_order=7,
        e=_d.E5,
        e3=_d.E3,
        dense_d=D,
        extra_A=extra,
        extra_c=_d.C_EXTRA,
        dense_order=7,
        description="Dormand–Prince 8(5,3) as in Hairer's DOP853, adaptive",
    )


DOP853 = _dop853()


class MethodTable(dict):
    """name -> tableau, whose names are matched without regard to case and which takes scipy's
    names where the method is the same: ``RK45`` (scipy's Dormand–Prince 5(4)) is dopri5,
    ``DOP853`` is dop853. Lookups by the validators go through `resolve`; the dict itself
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
        return (
            f"{', '.join(self)} (any case; scipy's {aliases}, DOP853 = dop853; scipy's "
            f"{', '.join(self.OTHERS)} are not available)"
        )


METHODS: MethodTable = MethodTable({t.name: t for t in (RK4, DOPRI5, DOP853)})
