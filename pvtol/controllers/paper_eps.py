"""The paper's law in Olfati-Saber's coordinates: exact for a known coupling ε.

Fantoni, Lozano & Castillo, "A simple stabilization algorithm for the PVTOL aircraft",
15th IFAC World Congress, 2002, eqs. (3)–(5), applied to the law (6)–(17) of
`pvtol.controllers.paper`; the change of coordinates is R. Olfati-Saber's (Nonlinear control
of underactuated mechanical systems, PhD thesis, MIT, 2001; IEEE TAC 47(11), 2002).

The paper designs its law on ε = 0 and only *mentions* the coordinates (3)–(5) that remove ε.
This controller uses them, for the nominal coupling ε = ``model.eps``, which it assumes known:

    z = x − ε sin θ,   w = y + ε (cos θ − 1)                         (3)–(4)
    ż = ẋ − ε cos θ θ̇,  ẇ = ẏ − ε sin θ θ̇
    z̈ = −sin θ ū1,  ẅ = cos θ ū1 − g,  θ̈ = u2,   ū1 = u1 − ε θ̇²        (5)

so in (z, w, θ) the plant with that ε has exactly the ε = 0 form the paper's law is designed on.
The law is the paper's (8), (17) evaluated at (z, w, θ, ż, ẇ, θ̇) in place of (x, y, θ, ẋ, ẏ, θ̇):

    (ū1, u2) = paper law (z, w, θ, ż, ẇ, θ̇; gains, g, x*, y*)
    u1 = ū1 + ε θ̇²

At hover θ = 0 the coordinates coincide with (x, y), so the target (x*, y*) is (z*, w*). For the
plant with the nominal ε the closed loop has the paper's closed forms in (z, w):
ẅ = −a_y ẇ − b_y (w − y*) and ν̈1 = −a_ν ν̇1 − b_ν ν1 with ν1 = tan θ + r1(z, ż)/g; Theorem 1
(convergence from every state with |θ| < π/2) carries over unchanged. With ε = 0 it *is* the
paper's law, to the last bit. Defined for |θ| < π/2, like the paper's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._jit import jit
from .._nbtypes import LAW_SIG, OUT_OF_DOMAIN
from ..model.coordinates import os_coordinates
from .paper import HALF_PI, PaperController, paper_terms


@jit(error_model="numpy")
def paper_eps_terms(x, y, th, xd, yd, thd, ay, by, ax, bx, an, bn, g, xs, ys, eps):
    """(u1, u2, r1, r2, ν1, ν̇1): the paper's terms at the Olfati-Saber state, u1 = ū1 + ε θ̇²;
    scalars (compiled) or arrays (``.py_func``)."""
    z, w, th_, zd, wd, thd_ = os_coordinates(x, y, th, xd, yd, thd, eps)
    ub1, u2, r1, r2, nu, nud = paper_terms(z, w, th_, zd, wd, thd_, ay, by, ax, bx, an, bn, g, xs, ys)
    return ub1 + eps * thd * thd, u2, r1, r2, nu, nud


@jit(LAW_SIG, error_model="numpy", _nrt=False)
def paper_eps_law(t, s, p, u, ds):
    """p = [a_y, b_y, a_x, b_x, a_nu, b_nu, g, x*, y*, eps]."""
    if not abs(s[2]) < HALF_PI:
        return OUT_OF_DOMAIN
    r = paper_eps_terms(s[0], s[1], s[2], s[3], s[4], s[5], p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9])
    u[0] = r[0]
    u[1] = r[1]
    return 0


@dataclass(frozen=True)
class PaperEpsController(PaperController):
    """The paper's law (8), (17) in the coordinates (3)–(5) for the known ε = ``model.eps``.

    Validation, domain and ``terms`` (the paper's signals evaluated in (z, w, θ, ż, ẇ, θ̇)) are the
    paper law's.

    Parameters
    ----------
    gains : PaperGains or dict
        The gains (or a dict with keys y, x, nu), as for the paper's law.
    model : Params
        The nominal model; its ε is the coupling the coordinates remove (default 0: then this is
        exactly the paper's law).
    target : tuple of float
        The hover point (x*, y*).

    Raises
    ------
    PvtolInputError
        For the values `PaperController` rejects.
    """

    name = "paper-eps"
    law = staticmethod(paper_eps_law)
    terms_fn = staticmethod(paper_eps_terms)

    def params_array(self) -> np.ndarray:
        return np.append(super().params_array(), self.model.eps)
