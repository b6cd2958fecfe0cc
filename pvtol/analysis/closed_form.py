"""Closed-form solutions of the paper's closed loop for ε = 0.

With ε = 0 the law (8), (17) makes two signals of the closed loop exactly linear
(Fantoni, Lozano & Castillo 2002, eqs. (10) and (16), general gains and gravity):

    ÿ  = −a_y ẏ  − b_y (y − y*)           (altitude error e_y = y − y*)
    ν̈1 = −a_ν ν̇1 − b_ν ν1                 ν1 = tan θ + r1/g,  ν̇1 = sec²θ θ̇ + ṙ1/g

where r1 = −a_x ẋ − b_x (x − x*) and ṙ1 = −a_x ẍ − b_x ẋ with ẍ = −tan θ (g + r2) (the law's
own evaluation on the nominal model, see `pvtol.controllers.paper`). Both are free
responses of q̈ + a q̇ + b q = 0, solved by `second_order_free_response`.

These hold for the plant with ε = 0 and the same gravity as the controller's nominal model;
for ε ≠ 0 they are only the design target.
"""

from __future__ import annotations

import numpy as np

from .._validate import PvtolInputError, finite_array, finite_float
from ..controllers import PaperController
from ..model import N_STATES


def _times(t) -> np.ndarray:
    arr = finite_array("t", t, ndim=(0, 1))
    if np.any(arr < 0):
        raise PvtolInputError(f"t must be >= 0 (times since the initial state), got min {arr.min()}")
    return arr


def _kernels(a: float, b: float, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """E_C(t) = e^{−m t} C(t) and E_S(t) = e^{−m t} S(t) of `second_order_free_response`.

    With m = a/2 and κ = b − m² (C, S are entire functions of κ t²):
        κ > 0:  C = cos(ωt),  S = sin(ωt)/ω,   ω = √κ
        κ < 0:  C = cosh(ωt), S = sinh(ωt)/ω,  ω = √(−κ)
        κ = 0:  C = 1,        S = t
    The overdamped case is written with the roots λ1 = −m + ω, λ2 = −m − ω (computed without
    cancellation) and expm1, so nothing overflows for large t and nothing cancels as ω → 0.
    """
    m = 0.5 * a
    # κ = b − m² without cancellation when b ≈ m² > 0
    kappa = (np.sqrt(b) - abs(m)) * (np.sqrt(b) + abs(m)) if b > 0 else b - m * m
    if kappa > 0:
        w = np.sqrt(kappa)
        decay = np.exp(-m * t)
        return decay * np.cos(w * t), decay * t * np.sinc(w * t / np.pi)
    if kappa == 0:
        decay = np.exp(-m * t)
        return decay, decay * t
    w = np.sqrt(-kappa)
    # the two real roots, each computed in the form free of cancellation
    if m >= 0:
        lam2 = -(m + w)  # < 0, since w > 0
        lam1 = b / lam2  # λ1 λ2 = b
    else:
        lam1 = w - m
        lam2 = b / lam1
    x = 2.0 * w * t
    with np.errstate(invalid="ignore", divide="ignore"):
        g = np.where(x > 0, -np.expm1(-x) / np.where(x > 0, x, 1.0), 1.0)  # (1 − e^{−x})/x, → 1 as x → 0
    e1 = np.exp(lam1 * t)
    return 0.5 * (e1 + np.exp(lam2 * t)), e1 * t * g


def second_order_free_response(a, b, q0, qd0, t) -> tuple[np.ndarray, np.ndarray]:
    """Solution (q(t), q̇(t)) of q̈ + a q̇ + b q = 0 with q(0) = q0, q̇(0) = qd0.

    With m = a/2, κ = b − m², and C, S as in the cases below,

        q(t)  = e^{−m t} [ q0 C(t) + (qd0 + m q0) S(t) ]
        q̇(t)  = e^{−m t} [ qd0 C(t) − (m qd0 + b q0) S(t) ]

        complex roots  (κ > 0, ω = √κ):   C = cos ωt,  S = sin(ωt)/ω
        real roots     (κ < 0, ω = √−κ):  C = cosh ωt, S = sinh(ωt)/ω
        repeated root  (κ = 0):           C = 1,       S = t

    C and S depend continuously (analytically) on κ, and are evaluated without cancellation,
    so the result is accurate near the repeated case.

    Parameters
    ----------
    a, b : float
        The coefficients, any finite reals (also unstable ones).
    q0, qd0 : float
        The initial value and rate.
    t : float or array_like
        A time or a 1-D array of times >= 0.

    Returns
    -------
    tuple of numpy.ndarray
        (q(t), q̇(t)), each shaped like t.

    Raises
    ------
    PvtolInputError
        If a coefficient or initial value is not finite, or a time is negative or not finite.
    """
    a = finite_float("a", a)
    b = finite_float("b", b)
    q0 = finite_float("q0", q0)
    qd0 = finite_float("qd0", qd0)
    t = _times(t)
    ec, es = _kernels(a, b, t)
    m = 0.5 * a
    q = q0 * ec + (qd0 + m * q0) * es
    qd = qd0 * ec - (m * qd0 + b * q0) * es
    return q, qd


def paper_closed_form(x0, t, controller: PaperController | None = None) -> dict[str, np.ndarray]:
    """y, ẏ, ν1, ν̇1 at times t of the paper's closed loop with ε = 0, in closed form.

        y(t) − y* : free response of  s² + a_y s + b_y  from (y0 − y*, ẏ0)
        ν1(t)     : free response of  s² + a_ν s + b_ν  from (ν1(0), ν̇1(0))

    where ν1(0) = tan θ0 + r1(0)/g and ν̇1(0) = sec²θ0 θ̇0 + ṙ1(0)/g are the controller's own
    signals at x0 (`PaperController.terms`); gains, gravity g and target (x*, y*) come
    from ``controller`` (default: the paper's). Valid for the plant with ε = 0 and gravity equal
    to the controller's nominal gravity.

    Parameters
    ----------
    x0 : array_like
        The initial state(s), (6,) or (N, 6), with |θ| < π/2.
    t : float or array_like
        Times >= 0, shape (M,) (or a scalar).
    controller : PaperController, optional
        The law (default: the paper's).

    Returns
    -------
    dict of str to numpy.ndarray
        Keys "y", "y_dot", "nu1", "nu1_dot", each (M,) for x0 (6,) or (N, M).

    Raises
    ------
    PvtolInputError
        If controller is not a `PaperController`, x0 is not finite or leaves |θ| < π/2, or a
        time is negative.
    """
    if controller is None:
        controller = PaperController()
    if not isinstance(controller, PaperController):
        raise PvtolInputError(f"controller must be a pvtol.PaperController, got {type(controller).__name__}")
    s = finite_array("x0", x0, last=N_STATES)
    t = _times(t)
    batch = np.atleast_2d(s)
    terms = controller.terms(batch)  # raises PvtolInputError outside |θ| < π/2
    (ay, by), (an, bn) = controller.gains.y, controller.gains.nu
    ys = controller.target[1]
    out = {k: np.empty((len(batch),) + t.shape) for k in ("y", "y_dot", "nu1", "nu1_dot")}
    for i, row in enumerate(batch):
        ey, eyd = second_order_free_response(ay, by, row[1] - ys, row[4], t)
        nu, nud = second_order_free_response(an, bn, terms["nu1"][i], terms["nu1_dot"][i], t)
        out["y"][i], out["y_dot"][i], out["nu1"][i], out["nu1_dot"][i] = ey + ys, eyd, nu, nud
    return {k: (v[0] if s.ndim == 1 else v) for k, v in out.items()}
