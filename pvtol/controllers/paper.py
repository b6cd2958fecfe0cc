"""The paper's stabilizing law.

Fantoni, Lozano & Castillo, "A simple stabilization algorithm for the PVTOL aircraft",
15th IFAC World Congress, 2002 — eqs. (6)–(17) with the corrections in the paper's README.
Designed on the ε = 0 model (2); normalized gravity g = 1 in the paper, general g here.

With errors ex = x − x*, ey = y − y* to the hover point (x*, y*), and three Hurwitz polynomials
s² + a s + b (paper: a = 2, b = 1 for all three):

    r2 = −a_y ẏ − b_y ey                 (7)   desired ÿ
    u1 = (g + r2) / cos θ                 (8)   ⇒ ÿ = r2,  ẍ = −tan θ (g + r2)
    r1 = −a_x ẋ − b_x ex                 (6)   desired ẍ
    ν1 = tan θ + r1 / g                   (13)  ⇒ ẍ = r1 (1 + r2/g) − ν1 (g + r2)
    ν̈1 = sec²θ (u2 + 2 tan θ θ̇²) + r̈1/g   (15)
    u2 = (−a_ν ν̇1 − b_ν ν1 − r̈1/g) / sec²θ − 2 tan θ θ̇²     (17) ⇒ ν̈1 = −a_ν ν̇1 − b_ν ν1

ṙ1 and r̈1 are evaluated on the nominal model under (8), so u2 is a static state feedback:
ÿ = r2, ṙ2 = −a_y r2 − b_y ẏ, ẍ = −tan θ (g + r2), x⃛ = −sec²θ θ̇ (g + r2) − tan θ ṙ2.
The law is defined for |θ| < π/2 and needs neither u1 > 0 nor u1 ≠ 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import _trig as trig
from .._jit import inline_source, jit, numpy_version
from .._nbtypes import LAW_SIG, OUT_OF_DOMAIN
from .._validate import PvtolInputError, finite_float, items
from ..model import Params
from .base import Controller

HALF_PI = np.pi / 2


@jit(error_model="numpy")
def paper_terms(x, y, th, xd, yd, thd, ay, by, ax, bx, an, bn, g, xs, ys):
    """(u1, u2, r1, r2, ν1, ν̇1) of the law; scalars (compiled) or arrays (``pvtol._jit.numpy_version``)."""
    sn, c = trig.sincos(th)
    return paper_terms_given(x, y, sn, c, xd, yd, thd, ay, by, ax, bx, an, bn, g, xs, ys)


@inline_source
def paper_terms_given(x, y, sn, c, xd, yd, thd, ay, by, ax, bx, an, bn, g, xs, ys):
    """`paper_terms` with sn = sin θ and c = cos θ given (``pvtol._trig.sincos(th)``): the one
    place the law is written. Plain Python (NumPy arrays, complex steps and sympy symbols go
    through it), inlined into compiled callers (``pvtol._jit.inline_source``)."""
    tn = sn / c
    sec2 = 1.0 + tn * tn
    ig = 1.0 / g
    r2 = -ay * yd - by * (y - ys)
    u1 = (g + r2) / c
    r2d = -ay * r2 - by * yd
    xdd = -tn * (g + r2)
    xddd = -sec2 * thd * (g + r2) - tn * r2d
    r1 = -ax * xd - bx * (x - xs)
    r1d = -ax * xdd - bx * xd
    r1dd = -ax * xddd - bx * xdd
    nu = tn + r1 * ig
    nud = sec2 * thd + r1d * ig
    u2 = (-an * nud - bn * nu - r1dd * ig) * (c * c) - 2.0 * tn * thd * thd  # 1/sec²θ = cos²θ
    return u1, u2, r1, r2, nu, nud


@jit(LAW_SIG, error_model="numpy", _nrt=False)
def paper_law(t, s, p, u, ds):
    """p = [a_y, b_y, a_x, b_x, a_nu, b_nu, g, x*, y*]."""
    sn, cs = trig.sincos(s[2])
    return paper_law_given(t, s, p, u, ds, sn, cs)


@inline_source
def paper_law_given(t, s, p, u, ds, sn, cs):
    """`paper_law` with sn = sin θ and cs = cos θ of the state's θ = s[2] given (the same
    bits): the lane kernel's driver of this law computes them once per evaluation, for the law
    and the plant's field (pvtol.simulation.lanes.TRIG_GIVEN)."""
    if not abs(s[2]) < HALF_PI:
        return OUT_OF_DOMAIN
    r = paper_terms_given(s[0], s[1], sn, cs, s[3], s[4], s[5], p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8])
    u[0] = r[0]
    u[1] = r[1]
    return 0


def _hurwitz_pair(name, pair) -> tuple[float, float]:
    a, b = items(f"gains {name}", pair, 2, "a pair (a, b) of s² + a s + b")
    a = finite_float(f"gains {name} a", a)
    b = finite_float(f"gains {name} b", b)
    if a <= 0 or b <= 0:
        raise PvtolInputError(
            f"gains {name} = ({a}, {b}): s² + {a} s + {b} is not Hurwitz; both coefficients must be > 0"
        )
    return a, b


@dataclass(frozen=True)
class PaperGains:
    """Coefficients (a, b) of s² + a s + b for the y loop (r2), the x loop (r1) and ν1.

    Parameters
    ----------
    y, x, nu : tuple of float
        The (a, b) of s² + a s + b for the y, x and ν1 loops (default (2, 1): s² + 2s + 1).

    Raises
    ------
    PvtolInputError
        If a polynomial is not Hurwitz (a, b > 0) or a value is not finite.
    """

    y: tuple[float, float] = (2.0, 1.0)
    x: tuple[float, float] = (2.0, 1.0)
    nu: tuple[float, float] = (2.0, 1.0)

    def __post_init__(self):
        for name in ("y", "x", "nu"):
            object.__setattr__(self, name, _hurwitz_pair(name, getattr(self, name)))

    def as_array(self) -> np.ndarray:
        return np.array([*self.y, *self.x, *self.nu])

    def to_dict(self) -> dict:
        return {"y": list(self.y), "x": list(self.x), "nu": list(self.nu)}


@dataclass(frozen=True)
class PaperController(Controller):
    """The paper's law (8), (17), designed on the ε = 0 model.

    Parameters
    ----------
    gains : PaperGains or dict
        The gains, or a dict of its loops y, x, nu (default s² + 2s + 1 each).
    model : Params
        The nominal model (its ε is ignored: the law is designed on ε = 0).
    target : tuple of float
        The hover point (x*, y*).

    Raises
    ------
    PvtolInputError
        For gains that are not Hurwitz, an invalid model or a target that is not two finite numbers.
    """

    gains: PaperGains = field(default_factory=PaperGains)
    model: Params = field(default_factory=Params)
    target: tuple[float, float] = (0.0, 0.0)

    name = "paper"
    law = staticmethod(paper_law)
    terms_fn = staticmethod(paper_terms)  # (u1, u2, r1, r2, ν1, ν̇1) from (state…, params_array()…)

    def __post_init__(self):
        self._coerce_gains(PaperGains, ("y", "x", "nu"))
        self._check_model_and_target()

    def params_array(self) -> np.ndarray:
        return np.array([*self.gains.as_array(), self.model.gravity, *self.target])

    def domain_error(self, x0):
        """Why the law cannot be evaluated at some row of x0 (|θ| >= π/2 there), or None.

        Parameters
        ----------
        x0 : ndarray
            Plant states of shape (N, 6).

        Returns
        -------
        str or None
            The reason, naming the first row with |θ| >= π/2 and how to fix it; None when every row is
            inside the domain.
        """
        if x0.shape[0] == 1 and abs(x0[0, 2]) < HALF_PI:  # one state inside: the same test, no temporaries
            return None
        bad = ~(np.abs(x0[:, 2]) < HALF_PI)
        if np.any(bad):
            i = int(np.argmax(bad))
            return (
                f"theta = {x0[i, 2]:.6g} (row {i}) is outside the {self.name} law's domain |theta| < pi/2 "
                f"= {HALF_PI:.6f}; start from an attitude with |theta| < pi/2"
            )
        return None

    def terms(self, state) -> dict[str, np.ndarray]:
        """The law's signals at plant states, evaluated by NumPy.

        Parameters
        ----------
        state : array_like
            Plant states of shape (…, 6).

        Returns
        -------
        dict of str to ndarray
            u1, u2, r1, r2, nu1, nu1_dot, each of the states' leading shape.
        """
        s = np.asarray(state, dtype=float)
        why = self.domain_error(s.reshape(-1, s.shape[-1]))  # rows of any (…, 6) array
        if why:
            raise PvtolInputError(why)
        vals = numpy_version(self.terms_fn)(*np.moveaxis(s, -1, 0), *self.params_array())
        return dict(zip(("u1", "u2", "r1", "r2", "nu1", "nu1_dot"), vals))

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "gains": self.gains.to_dict(),
            "model": self.model.to_dict(),
            "target": list(self.target),
        }
