"""`step`: advance N states by dt under inputs held constant over the step (open loop, batched).

This is the zero-order hold of one sampling period without a controller: for each row i,

    s_i(t + dt) = Φ_dt(s_i(t); u_i),    ṡ = field(s, u, p_i)  with u_i constant on [t, t + dt],

computed by ``substeps`` equal steps h = dt / substeps of a Runge–Kutta method of
`pvtol.integrators` (its tableau's propagating solution; a fixed step, no error control).
The plant is the compiled field `pvtol.model.dynamics.field` reading p = ``Params.as_array()``
(so drag, or any later parameter of the field, is picked up): no second copy of the equations.

Accuracy of the default (rk4, one step per call), measured against scipy's DOP853 at rtol 1e-13
(``tests/test_step.py``): for dt = 0.02 on states with |θ| ≤ 1.2, velocities up to 2 and inputs
|u| ≤ 4, the largest error of one step is below 1e-8 in every state (local error O(h⁵): halving
h divides it by 32); ``method="dop853"`` reaches rounding (below 1e-13) at the same dt.

Two ways in:

- `step`: the public call, validated (shapes, finite values, dt > 0, names); cheap enough
  to use at N = 4096 every sampling period (the finite check runs inside the compiled loop).
- `step_unchecked`: the same compiled code with no checks, for callers that hold arrays
  of the exact kind (C-ordered float64, shapes (N, 6), (N, 2), (1 or N, n_p)); the vector
  environment uses it.
"""

from __future__ import annotations

import functools

import numpy as np
from numba import prange, types

from .._jit import compiled, jit
from .._validate import PvtolInputError, choice, finite_float, label, whole_number
from ..integrators import METHODS
from ..integrators import kernel as K
from ..model import N_INPUTS, N_STATES, Params, field

#: rows per block of the compiled loop (one scratch buffer per block)
BLOCK = 64
#: from this many rows on, the blocks are spread over the cores (fewer: one thread is faster)
PARALLEL_MIN_ROWS = 256
#: most substeps one call may ask for (more is a typo: use a finer dt or method="dop853")
MAX_SUBSTEPS = 1_000_000


@jit(error_model="numpy", inline="always")
def _rk_step(A, b, y, h, u, p, Kst, ytmp, dy, ynew):
    """ynew = one explicit Runge–Kutta step of length h from y under the held input u: the
    tableau's stages of the compiled plant field (autonomous, so the nodes c are not needed),
    combined by the simulator's own ``kernel.stage_point`` / ``kernel.step_end``; the closed loop's
    extras of ``kernel._stages`` (the law, clipping, controller states) are not needed here."""
    n = y.size
    field(0.0, y, u, p, dy)
    for k in range(n):
        Kst[0, k] = dy[k]
    for i in range(1, b.size):
        K.stage_point(A, Kst, i, y, h, ytmp)
        field(0.0, ytmp, u, p, dy)
        for k in range(n):
            Kst[i, k] = dy[k]
    K.step_end(b, Kst, y, h, ynew)


@jit(error_model="numpy", inline="always")
def _block(A, b, c, S, U, P, h, substeps, OUT, start, stop, work, mask):
    """Rows [start, stop): OUT[i] = S[i] advanced by substeps steps h under U[i]; only the rows
    with mask[i - start] when mask is not empty. Returns how many of these rows had a non-finite
    state, input or parameter (their OUT is still written)."""
    n = N_STATES
    s = b.size
    n_p = P.shape[1]
    shared_p = P.shape[0] == 1
    # every array handed to the compiled field is carved from work, without a reference count
    # (see pvtol.integrators.kernel._carve)
    Kst, off = K._take(work, 0, s * n)
    Kst = Kst.reshape((s, n))
    y, off = K._take(work, off, n)
    ytmp, off = K._take(work, off, n)
    ynew, off = K._take(work, off, n)
    dy, off = K._take(work, off, n)
    u, off = K._take(work, off, N_INPUTS)
    p, off = K._take(work, off, n_p)
    bad = 0
    masked = mask.size > 0
    for i in range(start, stop):
        if masked and not mask[i - start]:
            continue
        ok = True
        for k in range(n):
            y[k] = S[i, k]
            ok = ok and np.isfinite(y[k])
        for k in range(N_INPUTS):
            u[k] = U[i, k]
            ok = ok and np.isfinite(u[k])
        row = 0 if shared_p else i
        for k in range(n_p):
            p[k] = P[row, k]
            ok = ok and np.isfinite(p[k])
        if not ok:
            bad += 1
        for _ in range(substeps):
            _rk_step(A, b, y, h, u, p, Kst, ytmp, dy, ynew)
            for k in range(n):
                y[k] = ynew[k]
        for k in range(n):
            OUT[i, k] = y[k]
    return bad


@jit(error_model="numpy", inline="always")
def work_size(n_stages, n_p):
    """Length of the scratch buffer _block needs."""
    return n_stages * N_STATES + 4 * N_STATES + N_INPUTS + n_p


_f2 = types.float64[:, ::1]
_v = types.float64[::1]
STEP_SIG = types.int64(_f2, _v, _v, _f2, _f2, _f2, types.float64, types.int64, _f2)


@jit(STEP_SIG, error_model="numpy")
def _step_serial(A, b, c, S, U, P, h, substeps, OUT):
    work = np.empty(work_size(b.size, P.shape[1]))
    return _block(A, b, c, S, U, P, h, substeps, OUT, 0, S.shape[0], work, np.zeros(0, dtype=np.bool_))


@jit(STEP_SIG, parallel=True, error_model="numpy")
def _step_parallel(A, b, c, S, U, P, h, substeps, OUT):
    n = S.shape[0]
    n_blocks = (n + BLOCK - 1) // BLOCK
    size = work_size(b.size, P.shape[1])
    bad = 0
    for j in prange(n_blocks):
        work = np.empty(size)
        bad += _block(
            A, b, c, S, U, P, h, substeps, OUT, j * BLOCK, min(n, (j + 1) * BLOCK), work, np.zeros(0, dtype=np.bool_)
        )
    return bad


@functools.cache
def _entry(parallel: bool):
    """The compiled code itself (no per-call type resolution), compiled on first use."""
    return compiled(_step_parallel if parallel else _step_serial).entry_point


@functools.cache
def tableau_arrays(method: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A, b, c of a method of pvtol.integrators.METHODS, as the compiled step takes them."""
    tab = METHODS[method]
    return tuple(np.array(a, dtype=np.float64, order="C") for a in (tab.A, tab.b, tab.c))


def step_unchecked(S, U, P, h: float, substeps: int, out, method: str = "rk4", parallel: bool | None = None) -> int:
    """The compiled step without any check: ``out[i] = S[i]`` advanced by ``substeps`` steps of
    length ``h`` under ``U[i]``, parameters ``P[i]`` (or ``P[0]`` for all when P has one row).

    S, U, P, out: C-ordered float64 arrays of shapes (N, 6), (N, 2), (1 or N, n_p), (N, 6); out
    may be S itself. Returns how many rows had a non-finite state, input or parameter. Wrong
    kinds of arrays are not caught here and can crash the process: use `step` unless the
    arrays are your own. ``parallel``: None chooses threads from PARALLEL_MIN_ROWS rows on.
    """
    A, b, c = tableau_arrays(method)
    # No pvtol._interrupt.held() here: its two signal.signal calls cost more than the call itself
    # for small N, and this code calls no Python, so a Ctrl-C is raised by Python as soon as the
    # compiled call returns anyway.
    if parallel is None:
        parallel = S.shape[0] >= PARALLEL_MIN_ROWS
    return _entry(bool(parallel))(A, b, c, S, U, P, float(h), int(substeps), out)


def _fast_array(name: str, value, last: int) -> np.ndarray:
    """value as a C-ordered float64 array of shape (last,) or (N, last), copied only if needed."""
    if isinstance(value, np.ndarray) and value.dtype == np.float64:
        arr = value
    else:
        from .._validate import float_array

        arr = float_array(name, value)
    if arr.ndim not in (1, 2) or arr.shape[-1] != last:
        raise PvtolInputError(f"{label(name)} must have shape ({last},) or (N, {last}), got shape {arr.shape}")
    return np.ascontiguousarray(arr)


def _params_from(eps, gravity, drag) -> Params:
    given = {k: v for k, v in (("eps", eps), ("gravity", gravity), ("drag", drag)) if v is not None}
    if "drag" in given and "drag" not in Params.__dataclass_fields__:
        raise PvtolInputError("drag: this version of pvtol.Params has no drag; leave drag out")
    return Params(**given)


@functools.cache
def _default_rows() -> np.ndarray:
    return Params().as_array()[None, :]  # read by the compiled code, never written


def plant_rows(params, n: int, *, eps=None, gravity=None, drag=None) -> np.ndarray:
    """The (1 or n, n_p) parameter rows the compiled step reads, from ``params`` (a Params, a
    sequence of n Params, or an array of ``Params.as_array()`` rows) or from eps/gravity/drag."""
    shorthand = [k for k, v in (("eps", eps), ("gravity", gravity), ("drag", drag)) if v is not None]
    if params is None:
        if not shorthand:
            return _default_rows()
        return _params_from(eps, gravity, drag).as_array()[None, :]
    if shorthand:
        raise PvtolInputError(f"give params or {', '.join(shorthand)}, not both")
    if isinstance(params, Params):
        return params.as_array()[None, :]
    if isinstance(params, (list, tuple)) and params and all(isinstance(p, Params) for p in params):
        rows = np.array([p.as_array() for p in params])
    else:
        rows = _fast_array("params", params, _default_rows().shape[1])
        if rows.ndim == 1:
            rows = rows[None, :]
        if not np.all(np.isfinite(rows)):
            raise PvtolInputError("params must be finite; got a non-finite entry")
        # the same rules as Params itself: gravity > 0
        rows = np.ascontiguousarray(rows)
        bad = np.flatnonzero(rows[:, 1] <= 0)
        if bad.size:
            raise PvtolInputError(f"params: gravity (column 1) must be > 0, got {rows[bad[0], 1]} in row {bad[0]}")
    if rows.shape[0] not in (1, n):
        raise PvtolInputError(f"params has {rows.shape[0]} rows but states has {n}; give one row, or one per state")
    return rows


def step(
    states,
    inputs,
    dt,
    *,
    params=None,
    eps=None,
    gravity=None,
    drag=None,
    method: str = "rk4",
    substeps: int = 1,
    out=None,
    parallel: bool | None = None,
) -> np.ndarray:
    """Advance ``states`` by ``dt`` under ``inputs`` held constant over the step (zero-order hold).

    Parameters
    ----------
    states : array_like
        (6,) or (N, 6), the order of ``pvtol.STATE_NAMES`` (x, y, θ, ẋ, ẏ, θ̇).
    inputs : array_like
        (2,) for every state, or (N, 2): (u1, u2), applied as given (no actuator limits).
    dt : float
        The step, > 0 (normalized time).
    params : pvtol.Params, list of Params or array_like, optional
        A `pvtol.Params` for every state, a list of N Params, or an array of
        ``Params.as_array()`` rows ((n_p,) or (N, n_p)), the fast form for per-state parameters.
        Default ``Params()``, the paper's ε = 0, g = 1; or give the shorthand below instead.
    eps : float, optional
        Shorthand for ``params=Params(eps=...)``, not together with ``params``.
    gravity : float, optional
        Shorthand for ``params=Params(gravity=...)``, not together with ``params``.
    drag : float, optional
        Shorthand for ``params=Params(drag=...)`` (where Params has it), not together with ``params``.
    method : str
        A fixed-step use of ``pvtol.integrators.METHODS``: "rk4" (default), "dopri5", "dop853".
    substeps : int
        Equal steps per call (h = dt / substeps).
    out : numpy.ndarray, optional
        An array for the result, C-ordered float64 of the shape of ``states`` (``states`` itself
        is allowed: in place). Without it a new array is returned.
    parallel : bool, optional
        Spread the rows over the cores; default (None): from 256 rows on. On a machine shared
        with other work a thread that is descheduled holds up the call, and one thread can be
        faster (``python benchmarks/gym.py`` measures both).

    Returns
    -------
    numpy.ndarray
        The new states, of the shape of ``states``. A state that blows up comes back non-finite:
        a result, not an error.

    Raises
    ------
    PvtolInputError
        For bad input: a wrong shape, a non-finite value, dt <= 0, an unknown method, params
        given with a shorthand.
    """
    S = _fast_array("states", states, N_STATES)
    single = S.ndim == 1
    S2 = S.reshape(1, N_STATES) if single else S
    n = S2.shape[0]
    U = _fast_array("inputs", inputs, N_INPUTS)
    if U.ndim == 1:
        U = np.ascontiguousarray(np.broadcast_to(U, (n, N_INPUTS)))
    elif U.shape[0] != n:
        raise PvtolInputError(f"inputs has {U.shape[0]} rows but states has {n}; give one (2,) input, or one per state")
    dt = finite_float("dt", dt, positive=True)
    method = choice("method", method, METHODS)
    substeps = whole_number("substeps", substeps, least=1, most=MAX_SUBSTEPS)
    P = plant_rows(params, n, eps=eps, gravity=gravity, drag=drag)
    if out is None:
        OUT = np.empty((n, N_STATES))
    else:
        if not (
            isinstance(out, np.ndarray)
            and out.dtype == np.float64
            and out.flags.c_contiguous
            and out.flags.writeable
            and out.shape == S.shape
        ):
            got = f"shape {out.shape}, dtype {out.dtype}" if isinstance(out, np.ndarray) else type(out).__name__
            raise PvtolInputError(
                f"{label('out')} must be a writable C-ordered float64 array of shape {S.shape} (like states), got {got}"
            )
        OUT = out.reshape(n, N_STATES)
    if parallel is not None and not isinstance(parallel, (bool, np.bool_)):
        raise PvtolInputError(f"parallel must be True, False or None, got {parallel!r}")
    bad = step_unchecked(S2, U, P, dt / substeps, substeps, OUT, method, parallel)
    if bad:
        for name, arr in (("states", S2), ("inputs", U), ("params", P)):
            rows = np.flatnonzero(~np.all(np.isfinite(arr), axis=1))
            if rows.size:
                raise PvtolInputError(f"{label(name)} must be finite, got {arr[rows[0]]} in row {rows[0]}")
    return OUT[0] if single and out is None else (out if out is not None else OUT)
