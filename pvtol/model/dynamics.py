"""The vector field of eq. (1), with an optional linear drag d (0 in the paper):

    ẍ = −sin θ · u1 + ε cos θ · u2 − d ẋ
    ÿ =  cos θ · u1 + ε sin θ · u2 − g − d ẏ
    θ̈ =  u2

`accelerations_given` is the one place these equations are written (`accelerations` computes
sin θ and cos θ for it). It is compiled for the kernels and, through
``pvtol._jit.numpy_version``, evaluated by NumPy for the Python API.
"""

from __future__ import annotations

import numpy as np

from .. import _trig as trig
from .._jit import inline_source, jit, numpy_version
from .._nbtypes import FIELD_SIG
from .._validate import PvtolInputError, finite_array
from .params import N_INPUTS, N_STATES, Params


@jit(error_model="numpy")
def accelerations(theta, u1, u2, eps, gravity, drag=0.0, x_dot=0.0, y_dot=0.0):
    """(ẍ, ÿ, θ̈) of eq. (1), on scalars (compiled) or arrays (its NumPy version).

    The drag terms are added only when drag != 0, so the paper's model (drag 0) is computed by the
    operations of eq. (1) alone.

    Parameters
    ----------
    theta : float or ndarray
        The attitude θ.
    u1, u2 : float or ndarray
        The thrust and the rolling moment.
    eps, gravity : float
        The plant's coupling ε and gravity g.
    drag : float
        The normalized linear drag d (0: the paper's model).
    x_dot, y_dot : float or ndarray
        The velocities the drag acts on.

    Returns
    -------
    tuple
        (ẍ, ÿ, θ̈). A compiled expression: it does not validate and never raises (NaN in, NaN out).
    """
    s, c = trig.sincos(theta)
    return accelerations_given(theta, s, c, u1, u2, eps, gravity, drag, x_dot, y_dot)


@inline_source
def accelerations_given(theta, s, c, u1, u2, eps, gravity, drag, x_dot, y_dot):
    """`accelerations` with s = sin θ and c = cos θ given (``pvtol._trig.sincos(theta)``):
    the one place eq. (1) is written. Plain Python, inlined into compiled callers
    (``pvtol._jit.inline_source``); the paper's lane driver hands it the sine and cosine its law
    has computed (`field_given`)."""
    xdd = -s * u1 + eps * c * u2
    ydd = c * u1 + eps * s * u2 - gravity
    if drag != 0.0:
        xdd = xdd - drag * x_dot
        ydd = ydd - drag * y_dot
    return xdd, ydd, u2 + 0.0 * theta


@jit(FIELD_SIG, error_model="numpy", _nrt=False)
def field(t, s, u, p, ds):
    """The plant's field as the compiled kernels call it (signature ``FIELD_SIG``).

    Parameters
    ----------
    t : float
        The time (unused: the plant is time invariant).
    s : ndarray
        The state; its first six entries are read.
    u : ndarray
        The input (u1, u2).
    p : ndarray
        The plant's parameters, ``Params.as_array()`` = [eps, gravity, drag].
    ds : ndarray
        Written with d(state)/dt in its first six entries.

    Returns
    -------
    int
        0, the status. For the compiled kernels: it does not validate and never raises.
    """
    sn, cs = trig.sincos(s[2])
    return field_given(t, s, u, p, ds, sn, cs)


@inline_source
def field_given(t, s, u, p, ds, sn, cs):
    """`field` with sn = sin θ and cs = cos θ of the state's θ = s[2] given: the same bits
    (plain Python, inlined into compiled callers, as `accelerations_given`)."""
    xdd, ydd, thdd = accelerations_given(s[2], sn, cs, u[0], u[1], p[0], p[1], p[2], s[3], s[4])
    ds[0] = s[3]
    ds[1] = s[4]
    ds[2] = s[5]
    ds[3] = xdd
    ds[4] = ydd
    ds[5] = thdd
    return 0


def vector_field(state, u, params: Params = Params()) -> np.ndarray:
    """d(state)/dt of eq. (1) for states of shape (6,) or (N, 6) and inputs of shape (2,) or (N, 2).

    Parameters
    ----------
    state : array_like
        The state(s) (x, y, θ, ẋ, ẏ, θ̇).
    u : array_like
        The input(s) (u1, u2).
    params : Params
        The plant (default: the paper's, ε = 0, g = 1).

    Returns
    -------
    ndarray
        The derivatives, of the state's shape.

    Raises
    ------
    PvtolInputError
        For shapes that do not match or values that are not finite.
    """
    s = finite_array("state", state, last=N_STATES)
    u = finite_array("u", u, last=N_INPUTS)
    params = Params.check(params)
    if s.ndim == 2 and u.ndim == 2 and len(s) != len(u):
        raise PvtolInputError(f"state has {len(s)} rows but u has {len(u)}; pass one input per state or one (2,) input")
    xdd, ydd, thdd = numpy_version(accelerations)(
        s[..., 2], u[..., 0], u[..., 1], params.eps, params.gravity, params.drag, s[..., 3], s[..., 4]
    )
    return np.stack(np.broadcast_arrays(s[..., 3], s[..., 4], s[..., 5], xdd, ydd, thdd), axis=-1)
