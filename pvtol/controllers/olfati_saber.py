"""Global configuration stabilization for a known, possibly strong, coupling ε (a reconstruction).

After R. Olfati-Saber, "Global configuration stabilization for the VTOL aircraft with strong
input coupling", IEEE Trans. Automatic Control 47(11), 2002, and his thesis
"Nonlinear control of underactuated mechanical systems with application to robotics and
aerospace vehicles", MIT, 2001 (chapter on the VTOL aircraft).

**This is a reconstruction, not the published law.** The paper's exact feedback was not
available to this project. What is implemented is its standard form, as the paper's abstract
and the literature describe it: (i) the change of coordinates that removes ε for any known ε,
however large; (ii) a *smooth static state feedback* with *bounded (saturated)* position loops
that keeps the commanded attitude inside (−π/2, π/2) and stabilizes the configuration
(x, y, θ) → (x*, y*, 0) globally. The particular construction below (a bounded desired thrust
vector, its exact direction as desired attitude, exact attitude tracking) is this project's;
its saturation levels, gains and proof sketch are ours, not Olfati-Saber's.

Coordinates (Olfati-Saber's; eqs. (3)–(5) of Fantoni, Lozano & Castillo 2002), ε = ``model.eps``:

    z = x − ε sin θ,  w = y + ε (cos θ − 1),   ū1 = u1 − ε θ̇²
    ⇒  z̈ = −sin θ ū1,  ẅ = cos θ ū1 − g,  θ̈ = u2           (exact, for every ε)

Bounded position loops, each a nested saturation in Teel's form (q = z − x* or w − y*;
σ_L(s) = L tanh(s / L), slope 1 at 0, |σ_L| < L; c = b / a):

    v_z = −σ_{L_z}(a_z (ż + σ_{V_z}(c_z (z − x*))))        |v_z| < L_z
    v_w = −σ_{L_w}(a_w (ẇ + σ_{V_w}(c_w (w − y*))))        |v_w| < L_w < g

Near the target v = −a q̇ − b q; far from it the inner saturation asks for the cruise speed
q̇ → −V sign q, the outer one bounds the acceleration by L.

Desired thrust vector, attitude and thrust:

    F = (v_z, g + v_w)                  (F_w > g − L_w > 0: never horizontal, never down)
    θ_d = arctan(−F_z / F_w) ∈ (−π/2, π/2)
    ū1 = (−sin θ, cos θ) · F = −sin θ F_z + cos θ F_w      (F projected on the thrust axis)

Attitude loop, with θ̇_d, θ̈_d the exact derivatives of θ_d along the nominal model (they need
z̈, ẅ and z⃛, w⃛, which involve θ, θ̇, ū1 and ū̇1 but never u2, so the feedback is static):

    u2 = θ̈_d − a_θ (θ̇ − θ̇_d) − b_θ (θ − θ_d),      u1 = ū1 + ε θ̇²

Why it is global (a sketch, not a proof; checked by simulation over large boxes in the tests):
e = θ − θ_d obeys ë = −a_θ ė − b_θ e exactly, so e → 0 exponentially from every state (θ ∈ ℝ,
not wrapped: θ0 = 2π turns back to 0). The position errors obey q̈ = v(q, q̇) + d, with the
perturbation d = (b bᵀ − I) F, |d| ≤ |F| |sin e| (b the thrust axis) bounded and exponentially
decaying, so ∫|d| dt < ∞. With m = q̇ + σ_V(c q): ṁ = −σ_L(a m) + d + (d/dt) σ_V(c q), and the last
term integrates to less than 2V over any interval, so |m| falls in finite time to where
σ_L(a m) balances c sech² · σ_V, |m| ≲ 0.385 c V / (a − c) (needs c < a and 0.385 c V < L); there
q̇ = −σ_V(c q) + m drives q into the region where the loop is linear and Hurwitz. The law is
defined for every state (no domain), uses thrust of either sign when |θ − θ_d| > π/2, and is
exact only for the plant with the nominal ε.

Defaults: (a, b) = (2, 1) for the z, w and θ loops, so the linearization at hover has all six
poles at −1, like the paper's law (the linearized loops decouple into s² + a s + b each).
Limits (l_z, l_w) = (0.5, 0.5), i.e. L_z = L_w = 0.5 g: commanded tilt |θ_d| < arctan(0.5/0.5) =
45°, desired thrust F_w ∈ (0.5 g, 1.5 g). Cruise speeds (V_z, V_w) = (2, 2): 0.385 c V = 0.385 < L
= 0.5. On a box of 1000 states (x, y ∈ ±20, |θ| ≤ 3.1, velocities ±10) every run converges within
300 s for ε = 0, 0.3 and 1 (median about 65 s to ‖state‖ < 1e-6: bounded accelerations are slow from far).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import _trig as trig
from .._jit import jit, numpy_version
from .._nbtypes import LAW_SIG
from .._validate import PvtolInputError, finite_float, items
from ..model import Params
from ..model.coordinates import os_coordinates
from .base import Controller
from .paper import _hurwitz_pair


@jit(error_model="numpy")
def _sat(s, lim):
    """σ_L(s) = L tanh(s / L) (slope 1 at 0, |σ| < L) and its first two derivatives."""
    t = np.tanh(s / lim)
    d1 = 1.0 - t * t
    return lim * t, d1, -2.0 * t * d1 / lim


@jit(error_model="numpy")
def _loop(q, qd, qdd, qddd, a, b, lim, speed):
    """v = −σ_L(a m), m = q̇ + σ_V(c q), c = b / a, and v̇, v̈ from the derivatives of q."""
    c = b / a
    sv, sv1, sv2 = _sat(c * q, speed)
    m = qd + sv
    md = qdd + sv1 * c * qd
    mdd = qddd + sv2 * c * c * qd * qd + sv1 * c * qdd
    sl, sl1, sl2 = _sat(a * m, lim)
    return -sl, -sl1 * a * md, -sl2 * a * a * md * md - sl1 * a * mdd


@jit(error_model="numpy")
def olfati_saber_terms(x, y, th, xd, yd, thd, az, bz, aw, bw, at, bt, lz, lw, vz, vw, g, xs, ys, eps):
    """(u1, u2, θ_d, θ̇_d, F_z, F_w) of the law; scalars (compiled) or arrays (``pvtol._jit.numpy_version``)."""
    z, w, th, zd, wd, thd = os_coordinates(x, y, th, xd, yd, thd, eps)
    sn, cs = trig.sincos(th)
    # the bounded loops, first without their derivatives: F = (v_z, g + v_w), ū1 = b(θ)·F
    fz = _loop(z - xs, zd, 0.0, 0.0, az, bz, lz, vz)[0]
    fw = g + _loop(w - ys, wd, 0.0, 0.0, aw, bw, lw, vw)[0]
    ub = -sn * fz + cs * fw
    # derivatives along the nominal model (5): z̈, ẅ from ū1; z⃛, w⃛ from ū̇1; none involves u2
    zdd = -sn * ub
    wdd = cs * ub - g
    _, fzd, _ = _loop(z - xs, zd, zdd, 0.0, az, bz, lz, vz)
    _, fwd, _ = _loop(w - ys, wd, wdd, 0.0, aw, bw, lw, vw)
    ubd = -cs * thd * fz - sn * fzd - sn * thd * fw + cs * fwd
    zddd = -cs * thd * ub - sn * ubd
    wddd = -sn * thd * ub + cs * ubd
    _, _, fzdd = _loop(z - xs, zd, zdd, zddd, az, bz, lz, vz)
    _, _, fwdd = _loop(w - ys, wd, wdd, wddd, aw, bw, lw, vw)
    # desired attitude θ_d = arctan(N / D), N = −F_z, D = F_w > 0, and its derivatives
    n, nd, ndd = -fz, -fzd, -fzdd
    s2 = n * n + fw * fw
    num = fw * nd - n * fwd
    thd_d = num / s2
    thdd_d = ((fw * ndd - n * fwdd) * s2 - num * 2.0 * (n * nd + fw * fwd)) / (s2 * s2)
    th_d = np.arctan(n / fw)
    u2 = thdd_d - at * (thd - thd_d) - bt * (th - th_d)
    return ub + eps * thd * thd, u2, th_d, thd_d, fz, fw


@jit(LAW_SIG, error_model="numpy", _nrt=False)
def olfati_saber_law(t, s, p, u, ds):
    """p = [a_z, b_z, a_w, b_w, a_th, b_th, L_z, L_w, V_z, V_w, g, x*, y*, eps]."""
    r = olfati_saber_terms(
        s[0],
        s[1],
        s[2],
        s[3],
        s[4],
        s[5],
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
        p[12],
        p[13],
    )
    u[0] = r[0]
    u[1] = r[1]
    return 0


@dataclass(frozen=True)
class OlfatiSaberGains:
    """Coefficients (a, b) of s² + a s + b of the z and w position loops (velocity and position gains at
    hover) and of the attitude-tracking loop.

    Parameters
    ----------
    z, w, theta : tuple of float
        The (a, b) of s² + a s + b for the z, w and θ loops.

    Raises
    ------
    PvtolInputError
        If a polynomial is not Hurwitz or a value is not finite.
    """

    z: tuple[float, float] = (2.0, 1.0)
    w: tuple[float, float] = (2.0, 1.0)
    theta: tuple[float, float] = (2.0, 1.0)

    def __post_init__(self):
        for name in ("z", "w", "theta"):
            object.__setattr__(self, name, _hurwitz_pair(name, getattr(self, name)))

    def as_array(self) -> np.ndarray:
        return np.array([*self.z, *self.w, *self.theta])

    def to_dict(self) -> dict:
        return {"z": list(self.z), "w": list(self.w), "theta": list(self.theta)}


@dataclass(frozen=True)
class OlfatiSaberController(Controller):
    """The reconstruction of Olfati-Saber's global law (see the module docstring).

    Parameters
    ----------
    gains : OlfatiSaberGains or dict
        The gains, or a dict with keys z, w, theta.
    limits : tuple of float
        (l_z, l_w), the bounds of the commanded horizontal and vertical accelerations as fractions
        of the nominal g: |v_z| < l_z g, |v_w| < l_w g; l_z > 0, 0 < l_w < 1 (so the desired thrust
        always points up). Default (0.5, 0.5).
    speeds : tuple of float
        (V_z, V_w), the cruise speeds the inner saturations ask for far from the target (> 0;
        default (2, 2)).
    model : Params
        The nominal model; its ε is removed by the coordinates (any size), its g is used.
    target : tuple of float
        The hover point (x*, y*).

    Raises
    ------
    PvtolInputError
        For gains or bounds that are not finite and positive, an invalid model or target.
    """

    gains: OlfatiSaberGains = field(default_factory=OlfatiSaberGains)
    limits: tuple[float, float] = (0.5, 0.5)
    speeds: tuple[float, float] = (2.0, 2.0)
    model: Params = field(default_factory=Params)
    target: tuple[float, float] = (0.0, 0.0)

    name = "olfati-saber"
    law = staticmethod(olfati_saber_law)

    def __post_init__(self):
        self._coerce_gains(OlfatiSaberGains, ("z", "w", "theta"))
        self._check_model_and_target()
        lz, lw = items("limits", self.limits, 2, "a pair (l_z, l_w) of fractions of g")
        lz = finite_float("limits l_z", lz, positive=True)
        lw = finite_float("limits l_w", lw, positive=True)
        if not lw < 1.0:
            raise PvtolInputError(
                f"limits l_w = {lw} must be < 1: the vertical command g (1 + l_w sat) must stay "
                "above 0 so the desired thrust points up; e.g. l_w = 0.5"
            )
        object.__setattr__(self, "limits", (lz, lw))
        vz, vw = items("speeds", self.speeds, 2, "a pair (V_z, V_w) of cruise speeds")
        object.__setattr__(
            self,
            "speeds",
            (finite_float("speeds V_z", vz, positive=True), finite_float("speeds V_w", vw, positive=True)),
        )

    @property
    def saturation_levels(self) -> tuple[float, float, float, float]:
        """(L_z, L_w, V_z, V_w): acceleration bounds (units of acceleration) and cruise speeds."""
        g = self.model.gravity
        return (self.limits[0] * g, self.limits[1] * g, *self.speeds)

    def params_array(self) -> np.ndarray:
        return np.array(
            [*self.gains.as_array(), *self.saturation_levels, self.model.gravity, *self.target, self.model.eps]
        )

    def terms(self, state) -> dict[str, np.ndarray]:
        """The law's signals at plant states, evaluated by NumPy.

        Parameters
        ----------
        state : array_like
            Plant states of shape (…, 6).

        Returns
        -------
        dict of str to ndarray
            u1, u2, theta_d, theta_d_dot, F_z, F_w, each of the states' leading shape.
        """
        s = np.asarray(state, dtype=float)
        vals = numpy_version(olfati_saber_terms)(*np.moveaxis(s, -1, 0), *self.params_array())
        return dict(zip(("u1", "u2", "theta_d", "theta_d_dot", "F_z", "F_w"), vals))

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "reconstruction": True,
            "gains": self.gains.to_dict(),
            "limits": list(self.limits),
            "speeds": list(self.speeds),
            "model": self.model.to_dict(),
            "target": list(self.target),
        }
