"""Approximate input–output linearization with outputs (x, y).

J. Hauser, S. Sastry, G. Meyer, "Nonlinear control design for slightly non-minimum phase
systems: application to V/STOL aircraft", Automatica 28(4):665–679, 1992.

With ε ≠ 0 the outputs (x, y) have relative degree 2 and exact linearization leaves unstable
zero dynamics (the aircraft is non-minimum phase). Hauser et al. design on the approximate
model with the coupling neglected (ε = 0):

    ẍ = −sin θ · u1,    ÿ = cos θ · u1 − g,    θ̈ = u2

and extend the thrust by two integrators, u1 = ξ, ξ̈ = ν (controller states ξ, ξ̇). Then

    x⁽⁴⁾ = −sin θ ν − ξ cos θ u2 − 2 cos θ θ̇ ξ̇ + sin θ θ̇² ξ
    y⁽⁴⁾ =  cos θ ν − ξ sin θ u2 − 2 sin θ θ̇ ξ̇ − cos θ θ̇² ξ

with decoupling matrix [[−sin θ, −ξ cos θ], [cos θ, −ξ sin θ]] of determinant ξ. Inverting it,

    ν  = ξ̈ = −sin θ v1 + cos θ v2 + ξ θ̇²,      u2 = (−cos θ v1 − sin θ v2 − 2 θ̇ ξ̇) / ξ,

gives x⁽⁴⁾ = v1, y⁽⁴⁾ = v2 exactly on the ε = 0 model, with

    v1 = −k3 x⃛ − k2 ẍ − k1 ẋ − k0 (x − x*),     ẍ = −sin θ ξ,  x⃛ = −cos θ θ̇ ξ − sin θ ξ̇
    v2 = −k3 y⃛ − k2 ÿ − k1 ẏ − k0 (y − y*),     ÿ = cos θ ξ − g,  y⃛ = −sin θ θ̇ ξ + cos θ ξ̇

(x⁽ᵏ⁾, y⁽ᵏ⁾ evaluated on the ε = 0 model: a static feedback of (plant state, ξ, ξ̇)). Default
gains (4, 6, 4, 1) for both outputs: characteristic polynomial (s + 1)⁴, all poles at −1 (see
`pvtol.controllers._extension` for why). On the true plant with ε the neglected terms
enter x⁽⁴⁾, y⁽⁴⁾ at O(ε): "slightly non-minimum phase". At hover the closed loop's Jacobian has
characteristic polynomial (s + 1)⁴ (s⁴ + 4(1 − ε) s³ + (6 − ε) s² + 4 s + 1), the paper law's
(x, θ) factor (pole placement on that single-input subsystem is unique): locally exponentially
stable for ε < 0.8, as the paper's law (a test checks it).

Controller states start at ξ(0) = g (hover thrust, or ``initial_thrust``), ξ̇(0) = 0, whatever
the plant state. The law is undefined where ξ = 0 (singular decoupling matrix): OUT_OF_DOMAIN.
No restriction on θ.

Reconstruction: the paper itself was not available to this project. This is the standard
published form of Hauser et al.'s approximate linearization of the PVTOL (outputs (x, y), the
ε-coupling neglected in the design, the thrust extended by two integrators), derived again here
and checked symbolically (tests/test_controllers_dynamic.py); the gains, the regulation (rather
than tracking) form, the general gravity g and the initial controller states are this
project's choices. Only this ε-neglecting design is implemented, no refinement of it that the
paper may go on to propose.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from .._jit import jit, numpy_version
from .._nbtypes import LAW_SIG, OUT_OF_DOMAIN
from ..model import Params
from ._extension import DEFAULT_QUARTIC, ExtensionMixin, QuarticGains, extension_terms
from .base import Controller


@jit(error_model="numpy")
def hauser_terms(x, y, th, xd, yd, thd, xi, xid, a3, a2, a1, a0, b3, b2, b1, b0, g, xs, ys):
    """(u1, u2, ξ̈, v1, v2) of the law; scalars (compiled) or arrays/sympy (``pvtol._jit.numpy_version``)."""
    u2, xidd, v1, v2 = extension_terms(x, y, th, xd, yd, thd, xi, xid, a3, a2, a1, a0, b3, b2, b1, b0, g, xs, ys)
    return xi + 0.0 * th, u2, xidd, v1, v2


@jit(LAW_SIG, error_model="numpy", _nrt=False)
def hauser_law(t, s, p, u, ds):
    """s = [plant(6), ξ, ξ̇]; p = [k_x(4), k_y(4), g, x*, y*]."""
    if not abs(s[6]) > 0.0:  # ξ = 0, or NaN
        return OUT_OF_DOMAIN
    r = hauser_terms(
        s[0],
        s[1],
        s[2],
        s[3],
        s[4],
        s[5],
        s[6],
        s[7],
        p[0],
        p[1],
        p[2],
        p[3],
        p[4],
        p[5],
        p[6],
        p[7],
        p[8],
        p[9],
        p[10],
    )
    u[0] = r[0]
    u[1] = r[1]
    ds[6] = s[7]
    ds[7] = r[2]
    return 0


@dataclass(frozen=True)
class HauserGains(QuarticGains):
    """Coefficients (k3, k2, k1, k0) of s⁴ + k3 s³ + k2 s² + k1 s + k0 for the x and y errors.

    Parameters
    ----------
    x, y : tuple of float
        The four coefficients of each error's quartic (default (4, 6, 4, 1): (s + 1)⁴).

    Raises
    ------
    PvtolInputError
        If a quartic is not Hurwitz or a coefficient is not finite.
    """

    x: tuple[float, float, float, float] = DEFAULT_QUARTIC
    y: tuple[float, float, float, float] = DEFAULT_QUARTIC

    LOOPS: ClassVar[tuple[str, ...]] = ("x", "y")


@dataclass(frozen=True)
class HauserController(ExtensionMixin, Controller):
    """Hauser–Sastry–Meyer approximate linearization, outputs (x, y), thrust doubly extended.

    Parameters
    ----------
    gains : HauserGains or dict
        The gains, or a dict of its loops x, y.
    model : Params
        The nominal model (its ε is neglected by design; its g is used).
    target : tuple of float
        The hover point (x*, y*).
    initial_thrust : float, optional
        ξ(0), the extended thrust's initial value (default: g).

    Raises
    ------
    PvtolInputError
        For gains that are not Hurwitz, an invalid model or target.
    """

    gains: HauserGains = field(default_factory=HauserGains)
    model: Params = field(default_factory=Params)
    target: tuple[float, float] = (0.0, 0.0)
    initial_thrust: float | None = None

    name: ClassVar[str] = "hauser"
    n_states: ClassVar[int] = 2
    _gains_type: ClassVar[type] = HauserGains
    law = staticmethod(hauser_law)

    def __post_init__(self):
        self._validate()

    def params_array(self) -> np.ndarray:
        return np.array([*self.gains.as_array(), self.model.gravity, *self.target])

    def terms(self, state, controller_states) -> dict[str, np.ndarray]:
        """The law's signals at plant and controller states, evaluated by NumPy.

        Parameters
        ----------
        state : array_like
            Plant states of shape (…, 6).
        controller_states : array_like
            The controller's own states (ξ, ξ̇), of shape (…, 2).

        Returns
        -------
        dict of str to ndarray
            u1, u2, xi_ddot, v1, v2, each of the states' leading shape.
        """
        s = np.asarray(state, dtype=float)
        c = np.asarray(controller_states, dtype=float)
        vals = numpy_version(hauser_terms)(*np.moveaxis(s, -1, 0), *np.moveaxis(c, -1, 0), *self.params_array())
        return dict(zip(("u1", "u2", "xi_ddot", "v1", "v2"), vals))
