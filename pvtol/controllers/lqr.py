"""LQR at hover: the linear-optimal baseline.

Stands in for the optimal-control design of F. Lin, W. Zhang & R. D. Brandt, "Robust hovering
control of a PVTOL aircraft", IEEE Trans. Control Systems Technology 7(3), 1999, which
the paper compares itself with. Lin et al. turn a robust-control problem (uncertainty in ε and
other parameters) into an LQ optimal-control problem whose cost carries the uncertainty bound;
their exact weights and bounds are not reproduced here. This is the plain LQR on the nominal
linearization, the design their method reduces to (as we read it) when the uncertainty bound
is zero: a **reconstruction** of the class of law, not of their numbers.

The plant linearized at hover (θ = 0, u = (g, 0)) with the nominal ε (`pvtol.model.linearize`):

    δẍ = −g δθ + ε δu2,   δÿ = δu1,   δθ̈ = δu2,     i.e.  δṡ = A δs + B δu

K minimizes ∫ (δsᵀ Q δs + δuᵀ R δu) dt: with P the stabilizing solution of the continuous
algebraic Riccati equation AᵀP + PA − P B R⁻¹ Bᵀ P + Q = 0 (``scipy.linalg.solve_continuous_are``),

    K = R⁻¹ Bᵀ P,      u = u_hover − K (s − s*),   u_hover = (g, 0),  s* = (x*, y*, 0, 0, 0, 0)

computed once, in Python, at construction, and handed to the compiled law through
``params_array``. The law is linear and defined everywhere (no domain); its region of attraction
on the nonlinear plant is not global (it has no notion of |θ| < π/2).

Default weights Q = I₆, R = I₂. The model is normalized (g = 1, unit mass and inertia), so unit
weights weigh a unit error in every state and a unit input deviation alike; and for ε = 0 they
give Butterworth closed-loop poles of radius 1 (y loop: the 2nd-order pattern, −0.866 ± 0.5i;
x–θ chain: the 4th-order one, −0.951 ± 0.309i, −0.588 ± 0.809i) — the same 1 rad/s bandwidth as
the paper's law, whose six poles all sit at −1, so the two are compared at like speed.

A gain designed elsewhere (e.g. ``control.lqr`` of python-control, or a pole placement) is used as
it is with ``LQRController.from_gain(K)``: the same law, K given instead of Q and R; it must
stabilize the nominal linearization (the model it was designed on: pass it as ``model``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._jit import jit
from .._nbtypes import LAW_SIG
from .._validate import PvtolInputError, finite_array
from ..model import N_INPUTS, N_STATES, Params, linearize
from .base import Controller

#: largest weight entry: beyond it the Riccati solution and K overflow
_MAX_WEIGHT = 1e100
#: offset of K (row-major, 2 × 6) in the law's parameter vector p = [g, x*, y*, K...]
_K0 = 3


@jit(error_model="numpy")
def lqr_input(x, y, th, xd, yd, thd, g, xs, ys, k):
    """(u1, u2) = (g, 0) − K (s − s*), K row-major in k (12,); scalars (compiled) or arrays (``.py_func``)."""
    e0 = x - xs
    e1 = y - ys
    u1 = g - (k[0] * e0 + k[1] * e1 + k[2] * th + k[3] * xd + k[4] * yd + k[5] * thd)
    u2 = -(k[6] * e0 + k[7] * e1 + k[8] * th + k[9] * xd + k[10] * yd + k[11] * thd)
    return u1, u2


@jit(LAW_SIG, error_model="numpy", _nrt=False)
def lqr_law(t, s, p, u, ds):
    """p = [g, x*, y*, K00 … K05, K10 … K15]."""
    r = lqr_input(s[0], s[1], s[2], s[3], s[4], s[5], p[0], p[1], p[2], p[_K0:])
    u[0] = r[0]
    u[1] = r[1]
    return 0


def _weight(name: str, value, n: int, *, definite: bool) -> tuple[tuple[float, ...], ...]:
    """A symmetric n × n weight from n diagonal entries or a full matrix; checked (semi)definite."""
    arr = finite_array(name, value)
    if arr.shape == (n,):
        arr = np.diag(arr)
    if arr.shape != (n, n):
        raise PvtolInputError(f"{name} must be {n} diagonal weights or an {n}x{n} matrix, got shape {arr.shape}")
    if not np.allclose(arr, arr.T, rtol=1e-12, atol=0.0):
        raise PvtolInputError(f"{name} must be symmetric, got {arr.tolist()}")
    with np.errstate(all="ignore"):
        lo = float(np.linalg.eigvalsh(arr).min()) if np.abs(arr).max() < _MAX_WEIGHT else math.nan
    if not math.isfinite(lo):
        raise PvtolInputError(
            f"{name}: entries up to {np.abs(arr).max():.3g} are too large to work with; "
            f"keep them below {_MAX_WEIGHT:g} (rescale Q and R together)"
        )
    if definite and not lo > 0:
        raise PvtolInputError(
            f"{name} must be positive definite (smallest eigenvalue {lo:.3g}); e.g. {name} = {[1.0] * n}"
        )
    if not definite and lo < -1e-12 * max(1.0, float(np.abs(arr).max())):
        raise PvtolInputError(f"{name} must be positive semidefinite (smallest eigenvalue {lo:.3g})")
    return tuple(tuple(float(v) for v in row) for row in arr)


@dataclass(frozen=True)
class LQRController(Controller):
    """LQR at hover on the nominal linearization (see the module docstring).

    The gain ``K`` (2 × 6) is computed at construction, or given as ``fixed_gain`` (see `from_gain`;
    then Q and R stay None).

    Parameters
    ----------
    Q : array_like, optional
        The state weight: 6 diagonal entries or a 6 × 6 symmetric positive semidefinite matrix
        (default None: identity).
    R : array_like, optional
        The input weight: 2 entries or a 2 × 2 positive definite matrix (default None: identity).
    model : Params
        The nominal model (the ε and g of the linearization).
    target : tuple of float
        The hover point (x*, y*).
    fixed_gain : array_like, optional
        A given gain K (2 × 6) instead of the one Q and R make; use `from_gain`.

    Raises
    ------
    PvtolInputError
        For Q or R that are not finite symmetric (semi)definite matrices of the right shape, a gain
        that does not stabilize the nominal linearization, an invalid model or target.
    """

    Q: tuple | None = None
    R: tuple | None = None
    model: Params = field(default_factory=Params)
    target: tuple[float, float] = (0.0, 0.0)
    fixed_gain: tuple | None = field(default=None, repr=False)
    K: tuple = field(init=False, repr=False)

    name = "lqr"
    law = staticmethod(lqr_law)

    @classmethod
    def from_gain(cls, K, *, model: Params = Params(), target=(0.0, 0.0)) -> LQRController:
        """The law u = u_hover − K (s − s*) with a given gain K (Q and R unused).

        Parameters
        ----------
        K : array_like
            The gain, 2 × 6; it must make the nominal linearization of `model` at hover stable.
        model : Params
            The nominal model.
        target : tuple of float
            The hover point (x*, y*).

        Returns
        -------
        LQRController
            The controller.

        Raises
        ------
        PvtolInputError
            For a K that is not a finite 2 × 6 matrix or does not stabilize the nominal linearization,
            an invalid model or target.
        """
        return cls(fixed_gain=K, model=model, target=target)

    def __post_init__(self):
        self._check_model_and_target()
        if self.fixed_gain is not None:
            if self.Q is not None or self.R is not None:
                raise PvtolInputError("give the LQR weights Q and R, or a gain K (fixed_gain, from_gain), not both")
            K = finite_array("K", self.fixed_gain, ndim=(2,))
            if K.shape != (N_INPUTS, N_STATES):
                raise PvtolInputError(
                    f"K must be a {N_INPUTS}x{N_STATES} gain (u = u_hover - K (state - target)), got shape {K.shape}"
                )
            self._check_stabilizes(K, "K")
            object.__setattr__(self, "fixed_gain", tuple(tuple(float(v) for v in row) for row in K))
            object.__setattr__(self, "K", self.fixed_gain)
            return
        from scipy.linalg import solve_continuous_are

        Q = _weight("Q", (1.0,) * N_STATES if self.Q is None else self.Q, N_STATES, definite=False)
        R = _weight("R", (1.0,) * N_INPUTS if self.R is None else self.R, N_INPUTS, definite=True)
        object.__setattr__(self, "Q", Q)
        object.__setattr__(self, "R", R)
        A, B = linearize(self.model)
        Qm, Rm = np.array(Q), np.array(R)
        try:
            P = solve_continuous_are(A, B, Qm, Rm)
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise PvtolInputError(
                f"Q, R: the Riccati equation has no stabilizing solution ({exc}); every mode of "
                "the hover linearization must be seen by Q (e.g. Q positive definite)"
            ) from None
        with np.errstate(all="ignore"):
            K = np.linalg.solve(Rm, B.T @ P)
        self._check_stabilizes(K, "Q, R")
        object.__setattr__(self, "K", tuple(tuple(float(v) for v in row) for row in K))

    def _check_stabilizes(self, K: np.ndarray, what: str) -> None:
        """Refuse a gain under which the nominal hover linearization is not exponentially stable."""
        A, B = linearize(self.model)
        with np.errstate(all="ignore"):
            ev = np.linalg.eigvals(A - B @ K) if np.all(np.isfinite(K)) else np.array([math.nan])
        top = float(np.max(ev.real))
        # strictly inside: a mode Q does not see stays at 0 up to rounding (e.g. -3e-16)
        if not (np.all(np.isfinite(K)) and top < -1e-9 * max(1.0, float(np.abs(ev).max()))):
            if what == "K":
                raise PvtolInputError(
                    f"K does not stabilize hover of the nominal model {self.model} (max Re lambda "
                    f"of A - B K = {top:.3g}); pass the model K was designed on as model="
                )
            raise PvtolInputError(
                f"Q, R: the LQR gain does not stabilize hover (max Re lambda = {top:.3g}); "
                "Q must see every mode that does not decay by itself (e.g. Q positive definite)"
            )

    @property
    def gain(self) -> np.ndarray:
        """K, (2, 6): u = u_hover − K (state − reference_state)."""
        return np.array(self.K)

    def closed_loop_matrix(self) -> np.ndarray:
        """A − B K of the nominal linearization at hover."""
        A, B = linearize(self.model)
        return A - B @ self.gain

    def params_array(self) -> np.ndarray:
        return np.array([self.model.gravity, *self.target, *self.gain.ravel()])

    def to_dict(self) -> dict:
        # a given gain has no weights: Q and R are recorded as None
        weights = (
            {"Q": None, "R": None}
            if self.fixed_gain is not None
            else {"Q": [list(r) for r in self.Q], "R": [list(r) for r in self.R]}
        )
        return {
            "name": self.name,
            **weights,
            "K": [list(r) for r in self.K],
            "model": self.model.to_dict(),
            "target": list(self.target),
        }
