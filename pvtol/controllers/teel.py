"""Nested saturations (Teel), with a bounded rolling moment and a bounded, positive thrust.

A. R. Teel, "A nonlinear small gain theorem for the analysis of control systems with
saturation", IEEE Trans. Automatic Control 41(9):1256–1270, 1996 (the PVTOL example there),
built on A. R. Teel, "Global stabilization and restricted tracking for multiple integrators
with bounded controls", Systems & Control Letters 18:165–171, 1992.

RECONSTRUCTION. The exact law of the 1996 paper was not available to this project; this is the
standard published form of its construction: altitude by (bounded) feedback linearization,
the lateral–attitude dynamics near hover treated as a chain of four integrators driven by the
rolling moment, stabilized by Teel's nested saturations in his binomial coordinates, the
neglected nonlinearity (tan θ − θ and the altitude coupling) being what the small-gain theorem
absorbs. The coordinates, levels, scaling and the thrust cap below are this module's choices.

Designed on the ε = 0 model; errors ex = x − x*, ey = y − y*; σ_L(s) = min(max(s, −L), L)
(a linear saturation: σ_L(s) = s for |s| ≤ L, |σ_L| ≤ L).

Altitude (nested saturations on the double integrator ÿ = r2, rate μ, levels ℓ1 < ℓ2/2):

    r2 = −μ σ_ℓ2(ẏ + σ_ℓ1(ẏ + μ ey))              |r2| ≤ μ ℓ2 < g
    u1 = (g + r2) / max(cos θ, c_min)             ⇒ ÿ = r2 while cos θ ≥ c_min

so g − μℓ2 ≤ u1 ≤ (g + μℓ2)/c_min: positive and bounded by construction, defined for every θ.
Linearized: s² + 2μ s + μ².

Lateral–attitude chain. With ÿ = r2, ẍ = −tan θ (g + r2) ≈ −g θ near hover, so
ξ = (ex, ẋ, −gθ, −gθ̇) is the chain ξ̇1 = ξ2, ξ̇2 = ξ3, ξ̇3 = ξ4, ξ̇4 = v, v = −g u2. Scale time
by the rate λ (ζi = λ^(4−i) ξi, τ = λt) and take Teel's coordinates z = T ζ,

    z4 = ζ4,  z3 = ζ3 + ζ4,  z2 = ζ2 + 2ζ3 + ζ4,  z1 = ζ1 + 3ζ2 + 3ζ3 + ζ4,

in which dz_i/dτ = z_(i+1) + … + z4 + w (w = v/λ); then w = −σ4(z4 + σ3(z3 + σ2(z2 + σ1(z1))))
stabilizes the chain globally when each level is less than half the next, L1 < L2/2,
L2 < L3/2, L3 < L4/2 (Teel 1992), and is w = −(z1 + z2 + z3 + z4) near 0, i.e. (s + λ)⁴. In
θ-units (z̄ = z/g, levels L̄ = L/g, the parameters of this module):

    z̄4 = −θ̇
    z̄3 = −λ θ − θ̇
    z̄2 = λ² ẋ / g − 2λ θ − θ̇
    z̄1 = λ³ ex / g + 3λ² ẋ / g − 3λ θ − θ̇
    u2 = λ σ_L̄4(z̄4 + σ_L̄3(z̄3 + σ_L̄2(z̄2 + σ_L̄1(z̄1))))        |u2| ≤ λ L̄4

Near hover the closed loop linearizes to (s² + 2μ s + μ²)(s + λ)⁴ (ε = 0). Defaults: λ = 1,
L̄ = (0.3, 0.65, 1.4, 3), so |u2| ≤ 3; μ = 1, ℓ = (0.3, 0.7), c_min = 0.5, so
u1 ∈ [0.3, 3.4] for g = 1. The levels set the "cruise" of a large move: ẋ ≈ g L̄1/λ² (0.3),
|θ| ≈ L̄2/λ (0.65 rad) and ẏ ≈ ℓ1 (0.3) once the outer loops have settled; the default levels
were picked from a small scan (λ, cruise speed) for convergence from the paper's example.

Measured (dop853, rtol 1e-8): from the paper's x0 = (2, 4, π/3, 3, 1, 1) it converges
(‖state‖ < 1e-3) in 38.6 s at ε = 0 and for plant ε in [−20, 0.7975] (the linear margin is
ε < 0.8, the paper law's: pole placement of (s + 1)⁴ on the single-input x–θ chain gives the
same linear gain); thrust never leaves [0.3, 3.4], so a [0, 4] actuator changes nothing.
Large lateral moves are slow by design (cruise speeds above): 16 random states in x, y ∈ [−5, 5],
|θ| ≤ 1.2, velocities ∈ [−2, 2] converge within 400 s.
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
def sat(s, level):
    """The linear saturation σ_L(s) = min(max(s, −L), L); scalars or arrays (``pvtol._jit.numpy_version``)."""
    return np.minimum(np.maximum(s, -level), level)


@jit(error_model="numpy")
def teel_terms(x, y, th, xd, yd, thd, lam, l1, l2, l3, l4, mu, m1, m2, cmin, g, xs, ys):
    """(u1, u2, r2, z̄1, z̄2, z̄3, z̄4) of the law; scalars (compiled) or arrays (``pvtol._jit.numpy_version``)."""
    ey = y - ys
    r2 = -mu * sat(yd + sat(yd + mu * ey, m1), m2)
    u1 = (g + r2) / np.maximum(trig.cos(th), cmin)
    lam2 = lam * lam
    z4 = -thd
    z3 = -lam * th - thd
    z2 = lam2 * xd / g - 2.0 * lam * th - thd
    z1 = lam2 * lam * (x - xs) / g + 3.0 * lam2 * xd / g - 3.0 * lam * th - thd
    u2 = lam * sat(z4 + sat(z3 + sat(z2 + sat(z1, l1), l2), l3), l4)
    return u1, u2, r2, z1, z2, z3, z4


@jit(LAW_SIG, error_model="numpy", _nrt=False)
def teel_law(t, s, p, u, ds):
    """p = [λ, L̄1, L̄2, L̄3, L̄4, μ, ℓ1, ℓ2, c_min, g, x*, y*]; defined for every state."""
    r = teel_terms(
        s[0], s[1], s[2], s[3], s[4], s[5], p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9], p[10], p[11]
    )
    u[0] = r[0]
    u[1] = r[1]
    return 0


def _levels(name: str, value, n: int) -> tuple[float, ...]:
    vals = items(name, value, n, f"{n} numbers (innermost first)")
    vals = tuple(finite_float(f"{name}[{i}]", v, positive=True) for i, v in enumerate(vals))
    for i in range(n - 1):
        if not vals[i] < vals[i + 1] / 2:
            raise PvtolInputError(
                f"{name} = {vals}: level {i + 1} ({vals[i]:g}) must be less than half of level {i + 2} "
                f"({vals[i + 1]:g}), Teel's condition for nested saturations; lower it below {vals[i + 1] / 2:g} "
                f"or raise the next"
            )
    return vals


@dataclass(frozen=True)
class TeelController(Controller):
    """Teel's nested saturations (reconstruction, see the module docstring).

    |u2| <= λ L̄4 and u1 ∈ [g − μ ℓ2, (g + μ ℓ2)/c_min].

    Parameters
    ----------
    rate : float
        λ, the rate of the x–θ chain.
    levels : tuple of float
        (L̄1, L̄2, L̄3, L̄4), the saturation levels of the x–θ chain, innermost first, each less than
        half the next.
    altitude_rate : float
        μ, the rate of the altitude loop.
    altitude_levels : tuple of float
        (ℓ1, ℓ2) with ℓ1 < ℓ2/2 and μ ℓ2 < g, the levels of the altitude loop.
    cos_min : float
        c_min in (0, 1], the thrust cap.
    model : Params
        The nominal model (its ε is ignored).
    target : tuple of float
        The hover point (x*, y*).

    Raises
    ------
    PvtolInputError
        For a rate, levels or floor that are not finite and positive, levels that break Teel's
        condition (each less than half the next), an invalid model or target.
    """

    rate: float = 1.0
    levels: tuple[float, float, float, float] = (0.3, 0.65, 1.4, 3.0)
    altitude_rate: float = 1.0
    altitude_levels: tuple[float, float] = (0.3, 0.7)
    cos_min: float = 0.5
    model: Params = field(default_factory=Params)
    target: tuple[float, float] = (0.0, 0.0)

    name = "teel"
    law = staticmethod(teel_law)

    def __post_init__(self):
        self._check_model_and_target()
        object.__setattr__(self, "rate", finite_float("rate", self.rate, positive=True))
        object.__setattr__(self, "levels", _levels("levels", self.levels, 4))
        object.__setattr__(self, "altitude_rate", finite_float("altitude_rate", self.altitude_rate, positive=True))
        object.__setattr__(self, "altitude_levels", _levels("altitude_levels", self.altitude_levels, 2))
        c = finite_float("cos_min", self.cos_min, positive=True)
        if c > 1:
            raise PvtolInputError(f"cos_min must be in (0, 1], got {c}")
        object.__setattr__(self, "cos_min", c)
        g = self.model.gravity
        if not self.altitude_rate * self.altitude_levels[1] < g:
            raise PvtolInputError(
                f"altitude_rate * altitude_levels[1] = {self.altitude_rate * self.altitude_levels[1]:g} must be "
                f"< g = {g:g} so that the thrust stays positive; lower the rate or the outer altitude level"
            )

    @property
    def u2_bound(self) -> float:
        """|u2| ≤ this for every state."""
        return self.rate * self.levels[3]

    @property
    def u1_range(self) -> tuple[float, float]:
        """u1 lies in this interval for every state."""
        g, r = self.model.gravity, self.altitude_rate * self.altitude_levels[1]
        return g - r, (g + r) / self.cos_min

    def params_array(self) -> np.ndarray:
        return np.array(
            [
                self.rate,
                *self.levels,
                self.altitude_rate,
                *self.altitude_levels,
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
            u1, u2, r2 and z1..z4 (in θ units), each of the states' leading shape.
        """
        s = np.asarray(state, dtype=float)
        vals = numpy_version(teel_terms)(*np.moveaxis(s, -1, 0), *self.params_array())
        return dict(zip(("u1", "u2", "r2", "z1", "z2", "z3", "z4"), vals))

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "gains": {
                "rate": self.rate,
                "levels": list(self.levels),
                "altitude_rate": self.altitude_rate,
                "altitude_levels": list(self.altitude_levels),
                "cos_min": self.cos_min,
            },
            "bounds": {"u1": list(self.u1_range), "u2": self.u2_bound},
            "model": self.model.to_dict(),
            "target": list(self.target),
        }
