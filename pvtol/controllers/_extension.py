"""What the two dynamic-extension laws share (``hauser`` and ``flatness``).

Both act on a model of the form

    p̈1 = −sin θ · ξ,    p̈2 = cos θ · ξ − g,    θ̈ = u2                         (E)

with a thrust-like input ξ: Hauser, Sastry & Meyer's approximate model (p = (x, y), ξ = u1,
ε neglected), and the PVTOL with any ε in the flat coordinates of Martin, Devasia & Paden
(p = (x − ε sin θ, y + ε cos θ), ξ = ū1 = u1 − ε θ̇²). Outputs p1, p2 have relative degree 2
in (E) with a decoupling matrix of rank 1, so ξ is delayed by two integrators (the dynamic
extension): ξ and ξ̇ become controller states and ξ̈ = ν the new input. Differentiating (E):

    p1⁽³⁾ = −cos θ θ̇ ξ − sin θ ξ̇,             p2⁽³⁾ = −sin θ θ̇ ξ + cos θ ξ̇
    [p1⁽⁴⁾]   [−sin θ   −ξ cos θ] [ν ]   [−2 cos θ θ̇ ξ̇ + sin θ θ̇² ξ]
    [p2⁽⁴⁾] = [ cos θ   −ξ sin θ] [u2] + [−2 sin θ θ̇ ξ̇ − cos θ θ̇² ξ]

The decoupling matrix has determinant ξ: invertible while ξ ≠ 0. For (p1⁽⁴⁾, p2⁽⁴⁾) = (v1, v2):

    ν  = ξ̈ = −sin θ v1 + cos θ v2 + ξ θ̇²
    u2 = (−cos θ v1 − sin θ v2 − 2 θ̇ ξ̇) / ξ

and v is a linear feedback on the output errors e_i = p_i − p_i*, with the derivatives of p
evaluated on (E) (so the law is a static feedback of the plant state and (ξ, ξ̇)):

    v_i = −k3 p_i⁽³⁾ − k2 p̈_i − k1 ṗ_i − k0 e_i     ⇒   e_i⁽⁴⁾ + k3 e_i⁽³⁾ + k2 ë_i + k1 ė_i + k0 e_i = 0

Default k = (4, 6, 4, 1), i.e. s⁴ + 4s³ + 6s² + 4s + 1 = (s + 1)⁴ for both outputs: all eight
closed-loop poles at −1, the time scale of the paper's law (whose hover Jacobian has all six
eigenvalues at −1 with its default (s + 1)² loops), so the laws compare like for like; repeated
real poles also give a step response without overshoot.
"""

from __future__ import annotations

import numpy as np

from .. import _trig as trig
from .._jit import jit
from .._validate import PvtolInputError, _kind, _show, finite_float, items

#: default coefficients (k3, k2, k1, k0) of s⁴ + k3 s³ + k2 s² + k1 s + k0 = (s + 1)⁴
DEFAULT_QUARTIC = (4.0, 6.0, 4.0, 1.0)


@jit(error_model="numpy")
def extension_terms(p1, p2, th, p1d, p2d, thd, xi, xid, a3, a2, a1, a0, b3, b2, b1, b0, g, p1s, p2s):
    """(u2, ξ̈, v1, v2) of the decoupling law on model (E); scalars (compiled) or arrays/sympy
    (``.py_func``). Gains (a3..a0) for p1, (b3..b0) for p2; (p1s, p2s) the output target."""
    s, c = trig.sincos(th)
    p1dd = -s * xi
    p2dd = c * xi - g
    p1ddd = -c * thd * xi - s * xid
    p2ddd = -s * thd * xi + c * xid
    v1 = -a3 * p1ddd - a2 * p1dd - a1 * p1d - a0 * (p1 - p1s)
    v2 = -b3 * p2ddd - b2 * p2dd - b1 * p2d - b0 * (p2 - p2s)
    xidd = -s * v1 + c * v2 + xi * thd * thd
    u2 = (-c * v1 - s * v2 - 2.0 * thd * xid) / xi
    return u2, xidd, v1, v2


def hurwitz_quartic(name: str, coeffs) -> tuple[float, float, float, float]:
    """(k3, k2, k1, k0) validated: s⁴ + k3 s³ + k2 s² + k1 s + k0 must be Hurwitz (Routh)."""
    k3, k2, k1, k0 = items(
        f"gains {name}", coeffs, 4, "four numbers (k3, k2, k1, k0) of s^4 + k3 s^3 + k2 s^2 + k1 s + k0"
    )
    k3, k2, k1, k0 = (
        finite_float(f"gains {name} {lab}", v) for lab, v in zip(("k3", "k2", "k1", "k0"), (k3, k2, k1, k0))
    )
    poly = f"s^4 + {k3:g} s^3 + {k2:g} s^2 + {k1:g} s + {k0:g}"
    if min(k3, k2, k1, k0) <= 0:
        raise PvtolInputError(
            f"gains {name} = ({k3:g}, {k2:g}, {k1:g}, {k0:g}): {poly} is not Hurwitz; all four coefficients must be > 0"
        )
    if not (k3 * k2 - k1 > 0 and (k3 * k2 - k1) * k1 - k3 * k3 * k0 > 0):
        raise PvtolInputError(
            f"gains {name} = ({k3:g}, {k2:g}, {k1:g}, {k0:g}): {poly} is not Hurwitz (Routh: need "
            "k3 k2 > k1 and (k3 k2 - k1) k1 > k3^2 k0); e.g. (4, 6, 4, 1) puts all poles at -1"
        )
    return k3, k2, k1, k0


def quartic_from_poles(name: str, poles) -> tuple[float, float, float, float]:
    """(k3, k2, k1, k0) of ∏(s − p) for four poles (complex ones in conjugate pairs)."""
    vals = items(f"poles {name}", poles, 4, "four numbers")
    if any(_kind(v) not in (None, "a complex number") for v in vals):
        raise PvtolInputError(f"poles {name} must be four numbers, got {_show(poles)}")
    try:
        roots = np.asarray(vals, dtype=complex)
    except (TypeError, ValueError, OverflowError):
        raise PvtolInputError(f"poles {name} must be four numbers, got {_show(poles)}") from None
    if not np.all(np.isfinite(roots)):
        raise PvtolInputError(f"poles {name} must be four finite numbers, got {_show(poles)}")
    coeffs = np.poly(roots)
    if np.max(np.abs(coeffs.imag)) > 1e-9 * max(1.0, np.max(np.abs(coeffs.real))):
        raise PvtolInputError(f"poles {name} = {_show(poles)}: complex poles must come in conjugate pairs")
    if np.any(roots.real >= 0):
        raise PvtolInputError(f"poles {name} = {_show(poles)}: every pole needs a negative real part")
    return hurwitz_quartic(name, tuple(float(v) for v in coeffs.real[1:]))


def quartic_poles(coeffs) -> np.ndarray:
    """Roots of s⁴ + k3 s³ + k2 s² + k1 s + k0."""
    return np.roots([1.0, *coeffs])


class QuarticGains:
    """Base of the gains of the two outputs, each (k3, k2, k1, k0) of s⁴ + k3 s³ + k2 s² + k1 s + k0;
    a subclass declares the two fields, named as in ``LOOPS``."""

    LOOPS: tuple[str, ...] = ()

    def __post_init__(self):
        for name in self.LOOPS:
            object.__setattr__(self, name, hurwitz_quartic(name, getattr(self, name)))

    @classmethod
    def from_poles(cls, **poles):
        """Gains placing the four poles of each output's error dynamics (default: all at −1)."""
        unknown = sorted(set(poles) - set(cls.LOOPS))
        if unknown:
            raise PvtolInputError(f"from_poles: unknown output(s) {', '.join(unknown)}; valid: {', '.join(cls.LOOPS)}")
        return cls(**{name: quartic_from_poles(name, poles.get(name, (-1.0,) * 4)) for name in cls.LOOPS})

    def poles(self) -> dict[str, np.ndarray]:
        return {name: quartic_poles(getattr(self, name)) for name in self.LOOPS}

    def as_array(self) -> np.ndarray:
        return np.array([c for name in self.LOOPS for c in getattr(self, name)])

    def to_dict(self) -> dict:
        return {name: list(getattr(self, name)) for name in self.LOOPS}


class ExtensionMixin:
    """Validation and bookkeeping shared by the two dataclasses (fields gains, model, target,
    initial_thrust). Controller states: (ξ, ξ̇), starting at (initial_thrust or g, 0)."""

    n_states = 2
    own_state_names = ("xi", "xi_dot")
    _gains_type: type = None

    def _validate(self):
        self._coerce_gains(self._gains_type, self._gains_type.LOOPS, what="output")
        self._check_model_and_target()
        if self.initial_thrust is not None:
            xi0 = finite_float("initial_thrust", self.initial_thrust)
            if xi0 == 0:
                raise PvtolInputError(
                    "initial_thrust must be nonzero: the decoupling matrix is singular at "
                    "xi = 0; use e.g. the hover thrust g (the default)"
                )
            object.__setattr__(self, "initial_thrust", xi0)

    @property
    def thrust0(self) -> float:
        """ξ(0): ``initial_thrust``, or the nominal hover thrust g."""
        return self.model.gravity if self.initial_thrust is None else self.initial_thrust

    def initial_states(self, x0: np.ndarray) -> np.ndarray:
        out = np.zeros((x0.shape[0], 2))
        out[:, 0] = self.thrust0
        return out

    def domain_error(self, x0):
        # Every plant state is in the domain: the law is singular only at ξ = 0, and ξ(0) is the
        # validated nonzero thrust0, whatever x0 is.
        return None

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "gains": self.gains.to_dict(),
            "model": self.model.to_dict(),
            "target": list(self.target),
            "initial_thrust": self.thrust0,
        }
