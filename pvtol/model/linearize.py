"""Analytic linearization of eq. (1) (with its optional linear drag)."""

from __future__ import annotations

import numpy as np

from .._validate import finite_array
from .params import N_INPUTS, N_STATES, Params


def linearize(params: Params = Params(), state=None, u=None) -> tuple[np.ndarray, np.ndarray]:
    """The Jacobians (A, B) = (∂f/∂state, ∂f/∂u) of eq. (1) at (state, u).

    Hover at any (x*, y*) has the same Jacobians: the field does not depend on x or y.

    Parameters
    ----------
    params : Params
        The plant (default: the paper's).
    state : array_like, optional
        The state of shape (6,); default hover at the origin.
    u : array_like, optional
        The input (u1, u2); default the hover input (g, 0).

    Returns
    -------
    A : ndarray
        ∂f/∂state, of shape (6, 6).
    B : ndarray
        ∂f/∂u, of shape (6, 2).

    Raises
    ------
    PvtolInputError
        For a state or input of the wrong shape or not finite.
    """
    params = Params.check(params)
    s = np.zeros(N_STATES) if state is None else finite_array("state", state, last=N_STATES, ndim=(1,))
    u = params.hover_input if u is None else finite_array("u", u, last=N_INPUTS, ndim=(1,))
    th, u1, u2, eps = s[2], u[0], u[1], params.eps
    sn, cs = np.sin(th), np.cos(th)
    A = np.zeros((N_STATES, N_STATES))
    A[0, 3] = A[1, 4] = A[2, 5] = 1.0
    A[3, 2] = -cs * u1 - eps * sn * u2
    A[4, 2] = -sn * u1 + eps * cs * u2
    if params.drag:  # only then: the drag-free Jacobian keeps its exact zeros
        A[3, 3] = A[4, 4] = -params.drag
    B = np.zeros((N_STATES, N_INPUTS))
    B[3] = (-sn, eps * cs)
    B[4] = (cs, eps * sn)
    B[5] = (0.0, 1.0)
    return A, B
