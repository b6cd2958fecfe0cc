"""Global stabilization with bounded inputs: a saturated cascade through a bounded attitude reference.

A. Zavala-Río, I. Fantoni, R. Lozano, "Global stabilization of a PVTOL aircraft model with
bounded inputs", International Journal of Control 76(18):1833–1844, 2003 (its robustness for
small ε ≠ 0: "Global stabilisation of the PVTOL aircraft with lateral force coupling and bounded
inputs", IJC 83(7):1427–1441, 2010).

RECONSTRUCTION. The exact law of the 2003 paper was not available to this project; this is the
standard form of that paper's approach, reconstructed from its published description (thrust
and rolling moment bounded by construction, thrust positive, saturation functions throughout,
altitude by a saturated PD, attitude driven to a bounded reference built from the lateral
errors). The specific saturation function (L·tanh(s/L)), the feed-forward of the reference's
rate, the thrust cap c_min and the default numbers are this module's choices.

Designed on the ε = 0 model; errors ex = x − x*, ey = y − y*; σ_L(s) = L tanh(s/L) (smooth,
slope 1 at 0, |σ_L| < L).

    r2 = −σ_Ly(k_yd ẏ + k_yp ey)              desired ÿ, |r2| < L_y < g       (saturated PD)
    r1 = −σ_Lx(k_xd ẋ + k_xp ex)              desired ẍ, |r1| < L_x           (saturated PD)
    θ_ref = arctan(−r1 / (g + r2))            ⇒ |θ_ref| < θ_max = arctan(L_x / (g − L_y)) < π/2
    u1 = (g + r2) / max(cos θ, c_min)         ⇒ at θ = θ_ref: ÿ = r2, ẍ = r1
    u2 = −σ_M2(k_θd (θ̇ − θ̇_ref) + σ_M1(k_θp (θ − θ_ref)))      M1 < M2/2

θ̇_ref is the derivative of θ_ref along the nominal model under u1 (ẍ = −sin θ u1,
ÿ = cos θ u1 − g), so u2 is a static state feedback; it sits inside the outer saturation, so
the bound holds whatever it is. Bounds, for every state: g − L_y < u1 < (g + L_y)/c_min and
|u2| < M2; c_min ≤ cos θ_max is required, so the thrust law is exact (undivided by the cap)
wherever θ is within the reference's range. Defined for every state (θ unrestricted).

Near hover (ε = 0) the closed loop linearizes to (s² + k_yd s + k_yp) times a quartic in the
x–θ block (not a product: θ̇_ref's derivative couples e = θ − θ_ref back into x); for the
defaults the eigenvalues are −1 (double, altitude), −1.571 ± 1.625i and −0.429 ± 0.107i
(characteristic polynomial s⁶ + 6s⁵ + 17s⁴ + 25s³ + 19s² + 7s + 1). Defaults:
k_y = (k_yp, k_yd) = (1, 2), L_y = 0.5; k_x = (0.25, 1), L_x = 0.5; k_θ = (4, 4), M1 = 1,
M2 = 4; c_min = 0.5; so for g = 1 θ_max = π/4, u1 ∈ (0.5, 3) and |u2| < 4. (M2 = 2 left 9 of 64
random states with |θ̇0| ≳ 1.5 rolling past π/2 and taking 600–2000 s to return.)

Measured (dop853, rtol 1e-8): from the paper's x0 = (2, 4, π/3, 3, 1, 1) it converges
(‖state‖ < 1e-3) in 27.3 s at ε = 0 and for plant ε in [−5, 0.66] (linear margin ε < 0.6611;
at ε = −10 not within 2000 s); the thrust stays in (0.5, 3), so a [0, 4] actuator changes
nothing. Inverted starts (θ0 = ±3, 6) converge but slowly (150–1900 s): while cos θ < c_min the
capped thrust pushes the aircraft away, and the saturated PD in x then overshoots widely.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import _trig as trig
from .._jit import jit, numpy_version
from .._nbtypes import LAW_SIG
from .._validate import PvtolInputError, finite_float, items
from ..model import Params
from .base import Controller


@jit(error_model="numpy")
def bounded_terms(x, y, th, xd, yd, thd, kyp, kyd, ly, kxp, kxd, lx, ktp, ktd, m1, m2, cmin, g, xs, ys):
    """(u1, u2, r1, r2, θ_ref, θ̇_ref) of the law; scalars (compiled) or arrays (``pvtol._jit.numpy_version``)."""
    c = trig.cos(th)
    sy = kyd * yd + kyp * (y - ys)
    ty = np.tanh(sy / ly)
    r2 = -ly * ty
    sx = kxd * xd + kxp * (x - xs)
    tx = np.tanh(sx / lx)
    r1 = -lx * tx
    d = g + r2
    u1 = d / np.maximum(c, cmin)
    xdd = -trig.sin(th) * u1  # nominal model (ε = 0) under u1
    ydd = c * u1 - g
    r1d = -(1.0 - tx * tx) * (kxd * xdd + kxp * xd)
    r2d = -(1.0 - ty * ty) * (kyd * ydd + kyp * yd)
    th_ref = np.arctan(-r1 / d)
    thd_ref = (-r1d * d + r1 * r2d) / (r1 * r1 + d * d)
    inner = m1 * np.tanh(ktp * (th - th_ref) / m1)
    u2 = -m2 * np.tanh((ktd * (thd - thd_ref) + inner) / m2)
    return u1, u2, r1, r2, th_ref, thd_ref


@jit(LAW_SIG, error_model="numpy", _nrt=False)
def bounded_law(t, s, p, u, ds):
    """p = [k_yp, k_yd, L_y, k_xp, k_xd, L_x, k_θp, k_θd, M1, M2, c_min, g, x*, y*]."""
    r = bounded_terms(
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


def _positive_pair(name, pair) -> tuple[float, float]:
    a, b = items(name, pair, 2, "a pair (k_p, k_d)")
    return finite_float(f"{name} k_p", a, positive=True), finite_float(f"{name} k_d", b, positive=True)


@dataclass(frozen=True)
class BoundedController(Controller):
    """Bounded-input cascade of Zavala-Río, Fantoni & Lozano (reconstruction, see the module docstring).

    Parameters
    ----------
    ky : tuple of float
        The PD gains (k_p, k_d) of the altitude loop.
    y_level : float
        L_y < g, the bound of the desired vertical acceleration r2.
    kx : tuple of float
        The PD gains (k_p, k_d) of the lateral loop.
    x_level : float
        L_x, the bound of the desired lateral acceleration r1.
    ktheta : tuple of float
        The PD gains (k_p, k_d) of the attitude loop.
    theta_levels : tuple of float
        (M1, M2) with M1 < M2/2: the inner and outer saturation of the rolling moment, |u2| < M2.
    cos_min : float
        c_min <= cos θ_max, the thrust cap: u1 ∈ (g − L_y, (g + L_y)/c_min).
    model : Params
        The nominal model (its ε is ignored).
    target : tuple of float
        The hover point (x*, y*).

    Raises
    ------
    PvtolInputError
        For gains or levels that are not finite and positive, inconsistent levels, an invalid model
        or target.
    """

    ky: tuple[float, float] = (1.0, 2.0)
    y_level: float = 0.5
    kx: tuple[float, float] = (0.25, 1.0)
    x_level: float = 0.5
    ktheta: tuple[float, float] = (4.0, 4.0)
    theta_levels: tuple[float, float] = (1.0, 4.0)
    cos_min: float = 0.5
    model: Params = field(default_factory=Params)
    target: tuple[float, float] = (0.0, 0.0)

    name = "bounded"
    law = staticmethod(bounded_law)

    def __post_init__(self):
        self._check_model_and_target()
        for name in ("ky", "kx", "ktheta"):
            object.__setattr__(self, name, _positive_pair(name, getattr(self, name)))
        g = self.model.gravity
        ly = finite_float("y_level", self.y_level, positive=True)
        if not ly < g:
            raise PvtolInputError(
                f"y_level = {ly:g} must be < g = {g:g} so that the thrust stays positive "
                "and the attitude reference bounded; lower it"
            )
        object.__setattr__(self, "y_level", ly)
        object.__setattr__(self, "x_level", finite_float("x_level", self.x_level, positive=True))
        m1, m2 = items("theta_levels", self.theta_levels, 2, "a pair (M1, M2)")
        m1 = finite_float("theta_levels M1", m1, positive=True)
        m2 = finite_float("theta_levels M2", m2, positive=True)
        if not m1 < m2 / 2:
            raise PvtolInputError(
                f"theta_levels = ({m1:g}, {m2:g}): the inner level M1 must be less than half "
                f"the outer M2 (nesting condition); lower M1 below {m2 / 2:g} or raise M2"
            )
        object.__setattr__(self, "theta_levels", (m1, m2))
        c = finite_float("cos_min", self.cos_min, positive=True)
        cmax = float(np.cos(self.theta_max))
        if not c <= cmax:
            raise PvtolInputError(
                f"cos_min = {c:g} must be <= cos(theta_max) = {cmax:.6g} (theta_max = arctan(x_level / "
                f"(g - y_level)) = {self.theta_max:.6g}), so the thrust law is exact over the reference's range; "
                "lower cos_min or x_level"
            )
        object.__setattr__(self, "cos_min", c)

    @property
    def theta_max(self) -> float:
        """|θ_ref| < this (< π/2)."""
        return float(np.arctan(self.x_level / (self.model.gravity - self.y_level)))

    @property
    def u2_bound(self) -> float:
        """|u2| < this for every state."""
        return self.theta_levels[1]

    @property
    def u1_range(self) -> tuple[float, float]:
        """u1 lies strictly inside this interval for every state."""
        g = self.model.gravity
        return g - self.y_level, (g + self.y_level) / self.cos_min

    def params_array(self) -> np.ndarray:
        return np.array(
            [
                *self.ky,
                self.y_level,
                *self.kx,
                self.x_level,
                *self.ktheta,
                *self.theta_levels,
                self.cos_min,
                self.model.gravity,
                *self.target,
            ]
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
            u1, u2, r1, r2, theta_ref, theta_ref_dot, each of the states' leading shape.
        """
        s = np.asarray(state, dtype=float)
        vals = numpy_version(bounded_terms)(*np.moveaxis(s, -1, 0), *self.params_array())
        return dict(zip(("u1", "u2", "r1", "r2", "theta_ref", "theta_ref_dot"), vals))

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "gains": {
                "ky": list(self.ky),
                "y_level": self.y_level,
                "kx": list(self.kx),
                "x_level": self.x_level,
                "ktheta": list(self.ktheta),
                "theta_levels": list(self.theta_levels),
                "cos_min": self.cos_min,
            },
            "bounds": {"u1": list(self.u1_range), "u2": self.u2_bound},
            "model": self.model.to_dict(),
            "target": list(self.target),
        }
