"""Exact linearization on the flat output, by dynamic extension.

P. Martin, S. Devasia, B. Paden, "A different look at output tracking: control of a VTOL
aircraft", Automatica 32(1):101–107, 1996.

The PVTOL with coupling ε is differentially flat with flat output the point

    z = x − ε sin θ,    w = y + ε cos θ

(w differs from Olfati-Saber's w = y + ε (cos θ − 1) of `pvtol.model.coordinates` by the
constant ε). With ū1 = u1 − ε θ̇², the model (1) reads exactly, for every ε,

    z̈ = −sin θ · ū1,    ẅ = cos θ · ū1 − g,    θ̈ = u2,

the form of Hauser et al.'s ε = 0 model in (z, w). Extending ū1 by two integrators, ū1 = ξ,
ξ̈ = ν (controller states ξ, ξ̇),

    z⁽⁴⁾ = −sin θ ν − ξ cos θ u2 − 2 cos θ θ̇ ξ̇ + sin θ θ̇² ξ
    w⁽⁴⁾ =  cos θ ν − ξ sin θ u2 − 2 sin θ θ̇ ξ̇ − cos θ θ̇² ξ

and inverting the decoupling matrix (determinant ξ),

    ξ̈ = −sin θ v1 + cos θ v2 + ξ θ̇²,    u2 = (−cos θ v1 − sin θ v2 − 2 θ̇ ξ̇) / ξ,
    u1 = ξ + ε θ̇²

gives z⁽⁴⁾ = v1, w⁽⁴⁾ = v2 exactly on the plant with the nominal ε = model.eps, with

    v1 = −k3 z⃛ − k2 z̈ − k1 ż − k0 (z − z*),     ż = ẋ − ε cos θ θ̇,  z̈ = −sin θ ξ,  z⃛ = −cos θ θ̇ ξ − sin θ ξ̇
    v2 = −k3 w⃛ − k2 ẅ − k1 ẇ − k0 (w − w*),     ẇ = ẏ − ε sin θ θ̇,  ẅ = cos θ ξ − g,  w⃛ = −sin θ θ̇ ξ + cos θ ξ̇

The target (z*, w*) = (x*, y* + ε) is the flat output of hover at (x*, y*) (θ = 0). Default
gains (4, 6, 4, 1) for both flat outputs: (s + 1)⁴, all eight closed-loop poles at −1 (see
`pvtol.controllers._extension`). The state (x, y, θ, ẋ, ẏ, θ̇, ξ, ξ̇) ↔ (z, w and their first
three derivatives) is a diffeomorphism where ξ ≠ 0, so the closed loop is linear there.

Controller states start at ξ(0) = ū1(0) = g (hover thrust, or ``initial_thrust``), ξ̇(0) = 0,
so u1(0) = g + ε θ̇(0)². The law is undefined where ξ = ū1 = 0 (singular decoupling matrix):
OUT_OF_DOMAIN. No restriction on θ: since ξ² = z̈² + (ẅ + g)², ξ vanishes only where the
commanded acceleration is exactly free fall, which a trajectory generically misses; passing
near it makes θ̇ large (the aircraft may flip and come to rest at θ = 2πk, k ≠ 0).

Reconstruction: the paper itself was not available to this project. The flat output is the one
Martin, Devasia & Paden identify; the controller is the standard dynamic feedback linearization
on it (the same double extension of the thrust as Hauser et al., now of ū1 and exact for the
nominal ε), derived again here and checked symbolically (tests/test_controllers_dynamic.py).
The paper's subject is output *tracking*; the regulation to a hover point, the gains, the
general gravity g and the initial controller states are this project's choices.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from .. import _trig as trig
from .._jit import jit, numpy_version
from .._nbtypes import LAW_SIG, OUT_OF_DOMAIN
from ..model import Params
from ._extension import DEFAULT_QUARTIC, ExtensionMixin, QuarticGains, extension_terms
from .base import Controller


@jit(error_model="numpy")
def flat_output(x, y, th, xd, yd, thd, eps):
    """(z, w, ż, ẇ): the flat output z = x − ε sin θ, w = y + ε cos θ and its velocity."""
    s, c = trig.sincos(th)
    return x - eps * s, y + eps * c, xd - eps * c * thd, yd - eps * s * thd


@jit(error_model="numpy")
def flatness_terms(x, y, th, xd, yd, thd, xi, xid, a3, a2, a1, a0, b3, b2, b1, b0, g, eps, zs, ws):
    """(u1, u2, ξ̈, v1, v2) of the law, (zs, ws) the flat target; scalars (compiled) or
    arrays/sympy (``pvtol._jit.numpy_version``)."""
    z, w, zd, wd = flat_output(x, y, th, xd, yd, thd, eps)
    u2, xidd, v1, v2 = extension_terms(z, w, th, zd, wd, thd, xi, xid, a3, a2, a1, a0, b3, b2, b1, b0, g, zs, ws)
    return xi + eps * thd * thd, u2, xidd, v1, v2


@jit(LAW_SIG, error_model="numpy", _nrt=False)
def flatness_law(t, s, p, u, ds):
    """s = [plant(6), ξ = ū1, ξ̇]; p = [k_z(4), k_w(4), g, ε, z*, w*]."""
    if not abs(s[6]) > 0.0:  # ξ = 0, or NaN
        return OUT_OF_DOMAIN
    r = flatness_terms(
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
        p[11],
    )
    u[0] = r[0]
    u[1] = r[1]
    ds[6] = s[7]
    ds[7] = r[2]
    return 0


@dataclass(frozen=True)
class FlatnessGains(QuarticGains):
    """Coefficients (k3, k2, k1, k0) of s⁴ + k3 s³ + k2 s² + k1 s + k0 for the flat outputs z, w.

    Parameters
    ----------
    z, w : tuple of float
        The four coefficients of each output's quartic (default (4, 6, 4, 1): (s + 1)⁴).

    Raises
    ------
    PvtolInputError
        If a quartic is not Hurwitz or a coefficient is not finite.
    """

    z: tuple[float, float, float, float] = DEFAULT_QUARTIC
    w: tuple[float, float, float, float] = DEFAULT_QUARTIC

    LOOPS: ClassVar[tuple[str, ...]] = ("z", "w")


@dataclass(frozen=True)
class FlatnessController(ExtensionMixin, Controller):
    """Martin–Devasia–Paden flat-output linearization, ū1 doubly extended.

    Parameters
    ----------
    gains : FlatnessGains or dict
        The gains, or a dict of its loops z, w.
    model : Params
        The nominal model (its ε defines the flat output and is compensated exactly: exact for a plant with that ε).
    target : tuple of float
        The hover point (x*, y*).
    initial_thrust : float, optional
        ξ(0) = ū1(0), the extended thrust's initial value (default: g).

    Raises
    ------
    PvtolInputError
        For gains that are not Hurwitz, an invalid model or target.
    """

    gains: FlatnessGains = field(default_factory=FlatnessGains)
    model: Params = field(default_factory=Params)
    target: tuple[float, float] = (0.0, 0.0)
    initial_thrust: float | None = None

    name: ClassVar[str] = "flatness"
    n_states: ClassVar[int] = 2
    _gains_type: ClassVar[type] = FlatnessGains
    law = staticmethod(flatness_law)

    def __post_init__(self):
        self._validate()

    @property
    def flat_target(self) -> tuple[float, float]:
        """(z*, w*) = (x*, y* + ε): the flat output at hover at the target."""
        return self.target[0], self.target[1] + self.model.eps

    def params_array(self) -> np.ndarray:
        return np.array([*self.gains.as_array(), self.model.gravity, self.model.eps, *self.flat_target])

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
        vals = numpy_version(flatness_terms)(*np.moveaxis(s, -1, 0), *np.moveaxis(c, -1, 0), *self.params_array())
        return dict(zip(("u1", "u2", "xi_ddot", "v1", "v2"), vals))
