"""Olfati-Saber's change of coordinates, eqs. (3)–(5) of the paper:

    z = x − ε sin θ,    w = y + ε (cos θ − 1),    ū1 = u1 − ε θ̇²

In (z, w, θ) the model with ε takes the ε = 0 form  z̈ = −sin θ ū1,  ẅ = cos θ ū1 − g,  θ̈ = u2.
"""

from __future__ import annotations

import numpy as np

from .. import _trig as trig
from .._jit import jit, numpy_version
from .._validate import PvtolInputError, finite_array, finite_float
from .params import N_STATES


@jit(error_model="numpy")
def os_coordinates(x, y, th, xd, yd, thd, eps):
    """(x, y, θ, ẋ, ẏ, θ̇) → (z, w, θ, ż, ẇ, θ̇)."""
    s, c = trig.sincos(th)
    return x - eps * s, y + eps * (c - 1.0), th, xd - eps * c * thd, yd - eps * s * thd, thd


@jit(error_model="numpy")
def os_coordinates_inverse(z, w, th, zd, wd, thd, eps):
    """(z, w, θ, ż, ẇ, θ̇) → (x, y, θ, ẋ, ẏ, θ̇)."""
    s, c = trig.sincos(th)
    return z + eps * s, w - eps * (c - 1.0), th, zd + eps * c * thd, wd + eps * s * thd, thd


def _apply(fn, name, state, eps):
    s = finite_array(name, state, last=N_STATES)
    eps = finite_float("eps", eps)
    return np.stack(np.broadcast_arrays(*numpy_version(fn)(*np.moveaxis(s, -1, 0), eps)), axis=-1)


def to_olfati_saber(state, eps: float) -> np.ndarray:
    """States in (x, y, θ, ẋ, ẏ, θ̇) to Olfati-Saber's coordinates (z, w, θ, ż, ẇ, θ̇), eqs. (3)–(4).

    Parameters
    ----------
    state : array_like
        States of shape (…, 6).
    eps : float
        The coupling ε.

    Returns
    -------
    ndarray
        The states in (z, w, θ, ż, ẇ, θ̇), of the same shape.

    Raises
    ------
    PvtolInputError
        For an array of the wrong shape or not finite, or an eps that is not finite.
    """
    return _apply(os_coordinates, "state", state, eps)


def from_olfati_saber(zw, eps: float) -> np.ndarray:
    """The inverse of `to_olfati_saber`: (z, w, θ, ż, ẇ, θ̇) to (x, y, θ, ẋ, ẏ, θ̇).

    Parameters
    ----------
    zw : array_like
        States of shape (…, 6) in (z, w, θ, ż, ẇ, θ̇).
    eps : float
        The coupling ε.

    Returns
    -------
    ndarray
        The states in (x, y, θ, ẋ, ẏ, θ̇), of the same shape.

    Raises
    ------
    PvtolInputError
        For an array of the wrong shape or not finite, or an eps that is not finite.
    """
    return _apply(os_coordinates_inverse, "zw", zw, eps)


def ubar1(u1, theta_dot, eps: float):
    """The input of the transformed model (5): ū1 = u1 − ε θ̇².

    Parameters
    ----------
    u1 : float or array_like
        The thrust.
    theta_dot : float or array_like
        The angular velocity θ̇.
    eps : float or array_like
        The coupling ε.

    Returns
    -------
    float or ndarray
        ū1.

    Raises
    ------
    PvtolInputError
        For values that are not finite.
    """
    u1 = finite_array("u1", u1, ndim=None)
    theta_dot = finite_array("theta_dot", theta_dot, ndim=None)
    eps = finite_float("eps", eps)
    try:
        np.broadcast_shapes(u1.shape, theta_dot.shape)
    except ValueError:
        raise PvtolInputError(
            f"u1 (shape {u1.shape}) and theta_dot (shape {theta_dot.shape}) must have one "
            "shape, or shapes that broadcast"
        ) from None
    return u1 - eps * theta_dot**2
