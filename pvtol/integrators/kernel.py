"""One compiled Runge–Kutta stepper for controlled ODEs, batched.

The system is  ṡ = field(t, s, u),  u = clip(law(t, s), lo, hi)  (continuous feedback; clip also
bounds |u[1]| by k·max(u[0], 0) when the option O_U2_PER_U1 = k >= 0, see _limit), or
sampled: at t_k = k·hold (first sample at t = 0) the law reads the measured state s(t_k) + σ·ξ_k
(ξ_k standard Gaussian, seeded per trajectory; σ = 0 by default), and its clipped output is
applied from t_k + delay until the next one arrives (zero-order hold; before the first arrives,
the hover input uref is applied). The derivatives of the law's own states are held from t_k:
the delay is on the actuator, not inside the controller. Steps end at every sampling and
arrival instant.
`field` and `law` are first-class compiled functions (signatures in `pvtol._nbtypes`);
nothing here knows what they model. The state is the plant's ``n_plant`` components followed by
the law's own states, whose derivatives the law writes.

Each trajectory of a batch is integrated on its own, with its own step size, by the same code,
so a batch gives bit for bit what each member gives alone. The output grid never changes the
trajectory itself (no shortened steps): an output time inside an accepted step is served by the
method's continuous extension (I_DENSE = 1; DOP853's 7th-order interpolant, with its three extra
stages evaluated once per step that holds an output, or dopri5's 4th-order one, free), or by an
exact Runge–Kutta "side step" from the step's start (I_DENSE = 0, and always for methods without
one, such as rk4). A step whose extra stages cannot be evaluated (the law's domain ends inside
it) serves its outputs by side steps.

The field and the law are handed to the drivers as the addresses of their compiled C wrappers
(integers), not as numba function objects: unboxing a function object runs Python code (numba
unpickles its signature and calls the object), where a Ctrl-C becomes another error; unboxing
integers and arrays runs none, so a Ctrl-C during a call waits until it returns (see
pvtol._interrupt and pvtol.simulation.core).

The step policy (accept or reject, the next step size, the first step, termination, metrics,
the settling record) and all its constants are in pvtol.integrators.policy, shared with the lane
kernel; this module calls it at each point and attempt.
"""

from __future__ import annotations

import functools

import numpy as np
from llvmlite import ir
from numba import carray, prange, types
from numba.core import cgutils
from numba.extending import intrinsic

from .._jit import compiled, jit
from .._nbtypes import FieldType, LawType

# the statuses and the step-size factors stay importable from here (pvtol.integrators.Status reads them)
from .policy import (  # noqa: F401
    CONVERGED,
    DIVERGED,
    FINISHED,
    LEFT_DOMAIN,
    RUNNING,
    STEP_LIMIT,
    accepted,
    add_effort,
    attempt_error,
    boundary_probes,
    clip_step,
    crossing_bracket,
    crossing_found,
    crossing_hit,
    crossing_tau,
    due,
    error_exponent,
    error_from_sums,
    error_power,
    error_scale,
    given_first_step,
    gives_up,
    initial_guess,
    initial_refined,
    input_bounds,
    input_metrics,
    inside,
    next_step,
    refine_crossing,
    reject_factor,
    settle_update,
    settled,
    settles_in_step,
    settling_time,
    state_metrics,
    step_factor,
    step_underflow,
    termination,
    time_tolerance,
)

# --- layout of the float options vector
(O_T_FINAL, O_RTOL, O_ATOL, O_DT, O_HOLD, O_CONV_TOL, O_DIV_BOUND, O_SETTLE_TOL, O_FIRST_STEP, O_DELAY, O_U2_PER_U1) = (
    range(11)
)
N_FOPTS = 11
# --- layout of the integer options vector
# (I_THREADS: the workers of solve_batch_parallel, numba's thread count in the calling thread, set
# by the caller for each run: numba.get_num_threads() called in compiled code is a dynamic global,
# which keeps the function out of the cache, so it would compile again in every process)
I_ERR_ORDER, I_ADAPTIVE, I_FSAL, I_MAX_STEPS, I_N_PLANT, I_DUAL_ERR, I_QUEUE, I_ANGLE, I_DENSE, I_THREADS = range(10)
N_IOPTS = 10
# --- counters per trajectory
C_ACCEPTED, C_REJECTED, C_EVALS = range(3)


def metric_layout(n_inputs: int, n_plant: int) -> dict[str, slice | int]:
    """Where each per-trajectory metric sits in the kernel's metrics row."""
    nu, npl = n_inputs, n_plant
    return {
        "u_max": slice(0, nu),
        "u_min": slice(nu, 2 * nu),
        "state_absmax": slice(2 * nu, 2 * nu + npl),
        "effort": 2 * nu + npl,
        "t_settle": 2 * nu + npl + 1,
        "final_norm": 2 * nu + npl + 2,
    }


def n_metrics(n_inputs: int, n_plant: int) -> int:
    return 2 * n_inputs + n_plant + 3


@intrinsic
def _address_as_pointer(typingctx, addr):
    ptr = types.CPointer(types.float64)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(ptr))

    return ptr(types.uintp), codegen


def _function_from_address(ftype):
    @intrinsic
    def as_function(typingctx, addr):
        """A first-class function value of type ftype calling the C wrapper at address addr."""

        def codegen(context, builder, signature, args):
            sfunc = cgutils.create_struct_proxy(ftype)(context, builder)
            voidptr = context.get_value_type(types.voidptr)
            sfunc.c_addr = builder.inttoptr(args[0], voidptr)
            sfunc.py_addr = ir.Constant(voidptr, None)
            sfunc.jit_addr = ir.Constant(voidptr, None)  # null: calls go through c_addr
            return sfunc._getvalue()

        return ftype(types.uintp), codegen

    return as_function


_as_field = _function_from_address(FieldType)
_as_law = _function_from_address(LawType)


@jit(error_model="numpy", inline="always")
def _carve(work, start, length):
    """work[start:start + length] as an array without a reference count.

    The compiled field and law are called several times per step with these arrays; views
    that carry numba's reference count pay two atomic operations per array and call, these
    none. The caller keeps ``work`` alive for the whole call.
    """
    return carray(_address_as_pointer(work.ctypes.data + 8 * start), length)


@jit(error_model="numpy", inline="always")
def _take(work, start, length):
    """(view of the next `length` floats of work, offset after it): see _carve."""
    return _carve(work, start, length), start + length


@jit(error_model="numpy", inline="always")
def _view(work, start, length):
    """(work[start:start + length], offset after it), for a function compiled without numba's
    reference counting (``_nrt=False``: its array views carry no count): solve_one, and the lane
    kernel's scratch (lanes._carve_lanes)."""
    return work[start : start + length], start + length


@jit(error_model="numpy")
def workspace_size(
    n: int, n_inputs: int, n_stages: int, n_pp: int, n_cp: int, n_queue: int, n_extra: int, n_dense: int
) -> int:
    """Length of the float scratch buffer solve_one needs per trajectory (n_extra: extra stages of
    the continuous extension; n_dense: its coefficient rows F)."""
    return (2 * (n_stages + 1) + n_extra + n_dense) * n + 10 * n + 6 * n_inputs + n_pp + n_cp + n_queue * (1 + n_inputs)


@jit(error_model="numpy", inline="always")
def _limit(u, lo, hi, kr):
    """The actuator limits, in place: each input clipped to [lo, hi]; then, if kr >= 0, input 1
    clipped to |u[1]| <= kr·max(u[0], 0) (a bound proportional to input 0; 0 where u[0] <= 0).
    kr < 0: no such bound (the default)."""
    for i in range(u.size):
        u[i] = min(max(u[i], lo[i]), hi[i])
    if kr >= 0.0 and u.size > 1:
        bound = kr * max(u[0], 0.0)
        u[1] = min(max(u[1], -bound), bound)


@jit(error_model="numpy", inline="always")
def _eval(field, law, t, y, pp, cp, u, ds, held, uh, dch, lo, hi, kr, n_plant):
    """Closed-loop derivative at (t, y) into ds; the applied input into u. Returns a status."""
    if held:
        for i in range(u.size):
            u[i] = uh[i]
        for i in range(n_plant, y.size):
            ds[i] = dch[i - n_plant]
    else:
        st = law(t, y, cp, u, ds)
        if st != 0:
            return st
        _limit(u, lo, hi, kr)
    return field(t, y, u, pp, ds)


@jit(error_model="numpy", inline="always")
def stage_point(A, K, i, y, h, ytmp):
    """ytmp = y + h·Σ_{j<i} A[i, j]·K[j]: the point where stage i of a Runge–Kutta step of length h
    evaluates the field (K holds the stages before it). Shared by every stepper of the package."""
    for k in range(y.size):
        acc = 0.0
        for j in range(i):
            a = A[i, j]
            if a != 0.0:
                acc += a * K[j, k]
        ytmp[k] = y[k] + h * acc


@jit(error_model="numpy", inline="always")
def step_end(b, K, y, h, ynew):
    """ynew = y + h·Σ_j b[j]·K[j]: the step's result from its stages."""
    for k in range(y.size):
        acc = 0.0
        for j in range(b.size):
            bj = b[j]
            if bj != 0.0:
                acc += bj * K[j, k]
        ynew[k] = y[k] + h * acc


@jit(error_model="numpy", inline="always")
def _stages(field, law, A, b, c, t, y, h, K, ytmp, dy, ynew, pp, cp, u, held, uh, dch, lo, hi, kr, n_plant):
    """Stages 2..s of one step (K[0] = f(t, y) given) and y_new. Returns a status.

    Each stage is evaluated into the scratch vector dy and copied into row i of K: handing the
    compiled functions a fresh row view of K per stage costs more than the copy."""
    for i in range(1, b.size):
        stage_point(A, K, i, y, h, ytmp)
        st = _eval(field, law, t + c[i] * h, ytmp, pp, cp, u, dy, held, uh, dch, lo, hi, kr, n_plant)
        if st != 0:
            return st
        for k in range(y.size):
            K[i, k] = dy[k]
    step_end(b, K, y, h, ynew)
    return 0


@jit(error_model="numpy", inline="always")
def _rms(v, scale):
    acc = 0.0
    for k in range(v.size):
        q = v[k] / scale[k]
        acc += q * q
    return np.sqrt(acc / v.size)


@jit(error_model="numpy", inline="always")
def _error_norm(K, e, e3, dual, h, y, ynew, rtol, atol):
    n = y.size
    m = e.size
    a5 = 0.0
    a3 = 0.0
    for k in range(n):
        e5k = 0.0
        e3k = 0.0
        for j in range(m):
            e5k += e[j] * K[j, k]
            if dual:
                e3k += e3[j] * K[j, k]
        sc = error_scale(atol, rtol, y[k], ynew[k])
        a5 += (e5k / sc) ** 2
        a3 += (e3k / sc) ** 2
    return error_from_sums(a5, a3, dual, h, n)


@jit(error_model="numpy", inline="always")
def dense_point(F, n_dense, th, y, out):
    """The continuous extension at θ = (t − t_step)/h, into out: Hairer's nested form
    y + θ(F0 + (1−θ)(F1 + θ(F2 + (1−θ)(F3 + …)))) over rows F[0:n_dense] (both kernels).

    Parameters
    ----------
    F : array (rows, n)
        The step's coefficients (rows 0–2 from its ends and slopes, the others from the stages).
    n_dense : int
        The rows of F in use.
    th : float
        θ in [0, 1].
    y : array (n,)
        The state at the step's start (a lane view in the lane kernel).
    out : array (n,)
        Written: the state at θ.

    Notes
    -----
    Each state's nesting is a chain of 2·n_dense dependent operations; the states are taken four
    at a time, each in its own local, so that their chains run side by side (the rest one by
    one; `python benchmarks/dense_point.py` times this against one state at a time, called as the
    lane kernel calls it). The same operations in the same order for every state: the same bits.
    Keep the rest one by one: with numba 0.68, a block of two for them gives the lane kernel's
    outputs other lanes' values in those two states."""
    n = y.size
    tm = 1.0 - th
    n4 = n - n % 4
    for k in range(0, n4, 4):
        a0 = a1 = a2 = a3 = 0.0
        for r in range(n_dense - 1, -1, -1):
            f = th if r % 2 == 0 else tm
            a0 = (F[r, k] + a0) * f
            a1 = (F[r, k + 1] + a1) * f
            a2 = (F[r, k + 2] + a2) * f
            a3 = (F[r, k + 3] + a3) * f
        out[k] = y[k] + a0
        out[k + 1] = y[k + 1] + a1
        out[k + 2] = y[k + 2] + a2
        out[k + 3] = y[k + 3] + a3
    for k in range(n4, n):
        acc = 0.0
        for r in range(n_dense - 1, -1, -1):
            acc = (F[r, k] + acc) * (th if r % 2 == 0 else tm)
        out[k] = y[k] + acc


@jit(error_model="numpy")
def _initial_step(
    field, law, t, y, f0, pp, cp, u, ds, held, uh, dch, lo, hi, kr, n_plant, order, rtol, atol, h_max, scale, y1
):
    """Hairer, Nørsett & Wanner's starting step; scale, y1: scratch of y's size."""
    n = y.size
    for k in range(n):
        scale[k] = atol + rtol * abs(y[k])
    d0 = _rms(y, scale)
    d1 = _rms(f0, scale)
    h0 = initial_guess(d0, d1, h_max)
    for k in range(n):
        y1[k] = y[k] + h0 * f0[k]
    if _eval(field, law, t + h0, y1, pp, cp, u, ds, held, uh, dch, lo, hi, kr, n_plant) != 0:
        return h0
    for k in range(n):
        y1[k] = ds[k] - f0[k]
    d2 = _rms(y1, scale) / h0
    return initial_refined(h0, d1, d2, order, h_max)


@jit(error_model="numpy", inline="always")
def _plant_norm(y, ref, n_plant, angle):
    """‖y − ref‖ over the plant's states; component `angle` (if >= 0) is taken modulo 2π."""
    acc = 0.0
    for k in range(n_plant):
        d = y[k] - ref[k]
        if k == angle and (d > np.pi or d < -np.pi):  # only then: keeps ordinary angles exact
            d = (d + np.pi) % (2.0 * np.pi) - np.pi
        acc += d * d
    return np.sqrt(acc)


@jit(error_model="numpy")
def _boundary_within_reach(law, t, y, f, cp, u, ds, ytmp):
    """Whether the law's domain ends within a tiny Euler step y + τ f, τ ≤ 1e-6 (1 + |t|).

    Asked when the step size has underflowed: a law that blows up at its domain boundary
    (the paper's u1 = (g + r2)/cos θ at |θ| = π/2) makes the error test fail ever closer to the
    boundary, without any stage crossing it."""
    tau, reach = boundary_probes(t)
    while tau <= reach:
        for k in range(y.size):
            ytmp[k] = y[k] + tau * f[k]
        if law(t + tau, ytmp, cp, u, ds) != 0:
            return True
        tau *= 2.0
    return False


@jit(error_model="numpy")
def _crossing(
    field,
    law,
    A,
    b,
    c,
    t,
    y,
    k0,
    h,
    f_end,
    Ks,
    ytmp,
    dy,
    yside,
    pp,
    cp,
    u,
    held,
    uh,
    dch,
    lo,
    hi,
    kr,
    n_plant,
    ref,
    tol,
    angle,
):
    """(τ, side steps taken): τ in (0, h] where ‖state(t + τ) − ref‖ = tol, by regula falsi
    (Anderson–Björck: crossing_bracket) on exact steps. ‖·‖ − tol is > 0 at τ = 0 and is
    f_end < 0 at τ = h (known from the step itself, which a side step of length h would repeat
    bit for bit). Falls back to the bracket's end if a side step fails. The lane kernel runs the
    same iteration on its lanes (pvtol.integrators.lanes: crossing_tau, the same arithmetic)."""
    n = y.size
    lo_t = 0.0
    hi_t = h
    f_lo = _plant_norm(y, ref, n_plant, angle) - tol
    f_hi = f_end
    side = 0
    steps = 0
    while not crossing_found(lo_t, hi_t, t, steps):
        tau = crossing_tau(lo_t, hi_t, f_lo, f_hi)
        for k in range(n):
            Ks[0, k] = k0[k]
        steps += 1
        if (
            _stages(field, law, A, b, c, t, y, tau, Ks, ytmp, dy, yside, pp, cp, u, held, uh, dch, lo, hi, kr, n_plant)
            != 0
        ):
            return hi_t, steps
        f = _plant_norm(yside, ref, n_plant, angle) - tol
        if crossing_hit(f, tol):
            return tau, steps
        lo_t, hi_t, f_lo, f_hi, side = crossing_bracket(tau, f, lo_t, hi_t, f_lo, f_hi, side)
    return hi_t, steps


@jit(error_model="numpy", _nrt=False)
def solve_one(
    field,
    law,
    A,
    b,
    c,
    e,
    e3,
    W,
    fopts,
    iopts,
    y0,
    t_out,
    pp_in,
    cp_in,
    lo,
    hi,
    xref,
    uref,
    noise,
    y_out,
    u_out,
    metrics,
    counts,
    work,
):
    """Integrate one trajectory: the scalar kernel. Its decisions are pvtol.integrators.policy's.

    Parameters
    ----------
    field, law : first-class compiled functions
        The plant's vector field and the control law (signatures in pvtol._nbtypes).
    A, b, c : arrays
        The method's extended tableau (ButcherTableau.extended: its stages, f_new, the extra
        stages of its continuous extension), its weights and nodes.
    e, e3 : arrays
        The weights of the error estimate and, for DOP853, of its second estimate.
    W : array (rows, s + 1 + extra)
        The continuous extension's weights (ButcherTableau.dense; no rows: none).
    fopts, iopts : arrays
        The float and integer options (this module's O_* and I_* layouts).
    y0 : array (n,)
        The initial state: the plant's states, then the law's.
    t_out : array (M,)
        The output times, increasing.
    pp_in, cp_in : arrays
        The plant's and the law's parameters.
    lo, hi : arrays (nu,)
        The input box.
    xref, uref : arrays
        The reference state (for the norms) and input (for the effort; the held input before
        the first sample arrives).
    noise : array
        [seed, σ_0, …], one σ per plant state (all 0: no noise).
    y_out, u_out : arrays (M, n), (M, nu)
        Written: the state and the input at the output times; rows after t_end are left as they
        were (NaN-filled by the caller).
    metrics, counts : arrays
        Written: the trajectory's metrics (metric_layout) and counters (C_*).
    work : array
        Scratch of length workspace_size(...), kept alive by the caller.

    Returns
    -------
    status : int
        How the trajectory ended (pvtol.integrators.Status).
    t_end : float
        Its last time.
    """
    t_final = fopts[O_T_FINAL]
    rtol = fopts[O_RTOL]
    atol = fopts[O_ATOL]
    dt = fopts[O_DT]
    hold = fopts[O_HOLD]
    conv_tol = fopts[O_CONV_TOL]
    div_bound = fopts[O_DIV_BOUND]
    settle_tol = fopts[O_SETTLE_TOL]
    err_order = iopts[I_ERR_ORDER]
    adaptive = iopts[I_ADAPTIVE] != 0
    fsal = iopts[I_FSAL] != 0
    max_steps = iopts[I_MAX_STEPS]
    n_plant = iopts[I_N_PLANT]
    dual = iopts[I_DUAL_ERR] != 0
    n_queue = iopts[I_QUEUE]
    angle = iopts[I_ANGLE]  # a plant state that is an angle (its distance to ref is taken mod 2π), or -1
    delay = fopts[O_DELAY]
    kr = fopts[O_U2_PER_U1]  # |u[1]| <= kr·max(u[0], 0) after the box limits; < 0: off
    n_rows = A.shape[0]  # rows of K: s stages, f_new, the extra stages of the continuous extension
    n_dense = W.shape[0]
    dense = iopts[I_DENSE] != 0 and n_dense > 0 and adaptive

    n = y0.size
    nu = lo.size
    s = b.size
    M = t_out.size
    held = hold > 0.0
    tiny = time_tolerance(t_final)
    expo = error_exponent(err_order, adaptive)

    # every scratch array is a view of `work` (no reference count: solve_one is compiled with
    # _nrt=False, see _view); sizes as in workspace_size
    K, off = _view(work, 0, n_rows * n)
    K = K.reshape((n_rows, n))
    F, off = _view(work, off, n_dense * n)  # the continuous extension of the current step
    F = F.reshape((n_dense, n))
    Ks, off = _view(work, off, (s + 1) * n)  # side steps to output times
    Ks = Ks.reshape((s + 1, n))
    y, off = _view(work, off, n)
    ytmp, off = _view(work, off, n)
    ynew, off = _view(work, off, n)
    yside, off = _view(work, off, n)
    dtmp, off = _view(work, off, n)
    dch, off = _view(work, off, n)  # held derivatives of the law's states: entries [0, n - n_plant)
    u, off = _view(work, off, nu)
    u_cur, off = _view(work, off, nu)
    u_side, off = _view(work, off, nu)
    uh, off = _view(work, off, nu)
    # the step in which ‖state − ref‖ last fell below settle_tol: start, first stage, held input
    y_x, off = _view(work, off, n)
    k0_x, off = _view(work, off, n)
    dch_x, off = _view(work, off, n)
    uh_x, off = _view(work, off, nu)
    pp, off = _view(work, off, pp_in.size)
    cp, off = _view(work, off, cp_in.size)
    ymeas, off = _view(work, off, n)  # the state the law reads at a sampling instant
    unew, off = _view(work, off, nu)
    # inputs computed but not applied yet (delay): a ring of n_queue (arrival time, u)
    q_time, off = _view(work, off, n_queue)
    q_u, off = _view(work, off, n_queue * nu)
    for k in range(work.size):
        work[k] = 0.0
    for k in range(n):
        y[k] = y0[k]
    for k in range(pp.size):
        pp[k] = pp_in[k]
    for k in range(cp.size):
        cp[k] = cp_in[k]
    for i in range(nu):
        uh[i] = uref[i]  # held input before the first sample arrives
    noisy = False
    for k in range(n_plant):
        if noise[1 + k] != 0.0:
            noisy = True
    if noisy:
        np.random.seed(np.uint32(noise[0]))  # noqa: NPY002 - numba has only the legacy generator
    q_head = 0
    q_count = 0

    lay_umax, lay_umin, lay_sabs = 0, nu, 2 * nu
    lay_eff = 2 * nu + n_plant
    for i in range(nu):
        metrics[lay_umax + i] = -np.inf
        metrics[lay_umin + i] = np.inf
    for k in range(n_plant):
        metrics[lay_sabs + k] = 0.0
    effort = 0.0
    q_prev = 0.0
    t_prev = 0.0
    below = False
    t_enter = np.nan
    t_x = np.nan  # start, length and end of the step of the last downward crossing
    h_x = 0.0
    t_x_end = np.nan
    f_x = 0.0  # ‖state − ref‖ − settle_tol at its end

    t = 0.0
    j = 0
    k_sample = 0
    t_sample = 0.0
    k1_valid = False
    first = True
    h = given_first_step(fopts[O_FIRST_STEP])
    n_acc = 0
    n_rej = 0
    n_eval = 0
    status = FINISHED
    norm = np.inf

    while True:
        # --- sampling instant: the law reads the measured state; its output joins the queue
        if held and t >= t_sample - tiny:
            for k in range(n):
                ymeas[k] = y[k]
            if noisy:
                for k in range(n_plant):
                    ymeas[k] += noise[1 + k] * np.random.standard_normal()  # noqa: NPY002 - numba's generator
            st = law(t, ymeas, cp, unew, dtmp)
            n_eval += 1
            if st != 0:
                status = LEFT_DOMAIN
                break
            slot = (q_head + q_count) % n_queue
            q_time[slot] = t + delay
            _limit(unew, lo, hi, kr)
            for i in range(nu):
                q_u[slot * nu + i] = unew[i]
            for k in range(n_plant, n):  # the law's own states integrate from the sample on
                dch[k - n_plant] = dtmp[k]
            q_count += 1
            k1_valid = False
            k_sample += 1
            t_sample = k_sample * hold
        # --- arrivals: an input applied from now on (held until the next arrival)
        while q_count > 0 and due(q_time[q_head], t, tiny):
            for i in range(nu):
                uh[i] = q_u[q_head * nu + i]
            q_head = (q_head + 1) % n_queue
            q_count -= 1
            k1_valid = False
        if not k1_valid:
            st = _eval(field, law, t, y, pp, cp, u, dtmp, held, uh, dch, lo, hi, kr, n_plant)
            for k in range(n):
                K[0, k] = dtmp[k]
            n_eval += 1
            if st != 0:
                status = LEFT_DOMAIN
                break
            for i in range(nu):
                u_cur[i] = u[i]
        # --- outputs at exactly this time
        while j < M and due(t_out[j], t, tiny):
            for k in range(n):
                y_out[j, k] = y[k]
            for i in range(nu):
                u_out[j, i] = u_cur[i]
            j += 1
        # --- metrics at this accepted point
        norm = _plant_norm(y, xref, n_plant, angle)
        q = input_metrics(u_cur, uref, metrics, nu)
        state_metrics(y, metrics, lay_sabs, n_plant)
        effort = add_effort(effort, q_prev, q, t_prev, t, held)
        below, t_enter = settle_update(norm, settle_tol, below, t_enter, t)  # t_enter refined at the end
        q_prev = q
        t_prev = t
        # --- termination
        stop = termination(norm, t, n_acc + n_rej, conv_tol, div_bound, t_final, tiny, max_steps)
        if stop != RUNNING:
            status = stop
            break
        # --- one step
        t_stop = t_final
        if held:
            t_stop = min(t_stop, t_sample)
            if q_count > 0:
                t_stop = min(t_stop, q_time[q_head])
        if adaptive:
            if first:
                if h <= 0.0:
                    h = _initial_step(
                        field,
                        law,
                        t,
                        y,
                        K[0],
                        pp,
                        cp,
                        u,
                        dtmp,
                        held,
                        uh,
                        dch,
                        lo,
                        hi,
                        kr,
                        n_plant,
                        err_order,
                        rtol,
                        atol,
                        t_stop - t,
                        ytmp,
                        ynew,
                    )
                    n_eval += 1
                first = False
        else:
            h = dt
        rejected = False
        err = 0.0
        st = 0
        while True:
            hstep, t_new = clip_step(t, h, t_stop)
            st = _stages(
                field, law, A, b, c, t, y, hstep, K, ytmp, dtmp, ynew, pp, cp, u, held, uh, dch, lo, hi, kr, n_plant
            )
            n_eval += s - 1
            if st == 0 and adaptive and not fsal:
                st = _eval(field, law, t_new, ynew, pp, cp, u, dtmp, held, uh, dch, lo, hi, kr, n_plant)
                for k in range(n):
                    K[s, k] = dtmp[k]
                n_eval += 1
            if not adaptive:
                break
            err = np.inf
            if st == 0:
                err = _error_norm(K, e, e3, dual, hstep, y, ynew, rtol, atol)
            err = attempt_error(st != 0, err)
            h = next_step(hstep, err, expo, rejected, st != 0)
            if accepted(err):
                break
            n_rej += 1
            rejected = True
            if gives_up(h, t, n_acc + n_rej, max_steps):
                break
        if st != 0 and not adaptive:
            status = LEFT_DOMAIN
            break
        if adaptive and not accepted(err):
            # no acceptable step: the step size underflowed or max_steps ran out
            status = STEP_LIMIT
            if step_underflow(h, t) and _boundary_within_reach(law, t, y, K[0], cp, u_side, dtmp, ytmp):
                status = LEFT_DOMAIN
            break
        # --- accepted: the new point's input, before side steps reuse the work arrays
        if adaptive:
            for i in range(nu):
                u_cur[i] = u[i]
        # --- outputs strictly inside (t, t_new): continuous extension, or side steps
        interp = False
        if dense and j < M and inside(t_out[j], t_new, tiny):
            interp = True
            for i in range(s + 1, n_rows):  # the extension's extra stages, once for the step
                stage_point(A, K, i, y, hstep, ytmp)
                n_eval += 1
                if (
                    _eval(field, law, t + c[i] * hstep, ytmp, pp, cp, u_side, dtmp, held, uh, dch, lo, hi, kr, n_plant)
                    != 0
                ):
                    interp = False
                    break
                for k in range(n):
                    K[i, k] = dtmp[k]
            if interp:
                # rows 0-2 of W are y(1) = y_new, y'(0) = f(t, y), y'(1) = f(t + h, y_new) (see
                # ButcherTableau.dense): computed from those directly, as Hairer does; the others by W
                fl = s - 1 if fsal else s
                for k in range(n):
                    d0 = ynew[k] - y[k]
                    F[0, k] = d0
                    F[1, k] = hstep * K[0, k] - d0
                    F[2, k] = d0 - hstep * K[fl, k] - F[1, k]
                for r in range(3, n_dense):
                    for k in range(n):
                        acc = 0.0
                        for jj in range(n_rows):
                            w = W[r, jj]
                            if w != 0.0:
                                acc += w * K[jj, k]
                        F[r, k] = hstep * acc
        while j < M and inside(t_out[j], t_new, tiny):
            ok = True
            if interp:
                dense_point(F, n_dense, (t_out[j] - t) / hstep, y, yside)
            else:
                for k in range(n):
                    Ks[0, k] = K[0, k]
                hs = t_out[j] - t
                n_eval += s - 1
                ok = (
                    _stages(
                        field,
                        law,
                        A,
                        b,
                        c,
                        t,
                        y,
                        hs,
                        Ks,
                        ytmp,
                        dtmp,
                        yside,
                        pp,
                        cp,
                        u_side,
                        held,
                        uh,
                        dch,
                        lo,
                        hi,
                        kr,
                        n_plant,
                    )
                    == 0
                )
            if ok:
                for k in range(n):
                    y_out[j, k] = yside[k]
                state_metrics(yside, metrics, lay_sabs, n_plant)
                ok = True
                if held:
                    for i in range(nu):
                        u_side[i] = uh[i]
                elif law(t_out[j], yside, cp, u_side, dtmp) == 0:
                    _limit(u_side, lo, hi, kr)
                else:
                    ok = False
                if ok:
                    for i in range(nu):
                        u_out[j, i] = u_side[i]
                    input_bounds(u_side, metrics, nu)
            j += 1
        # --- remember the step if ‖state − ref‖ falls below settle_tol inside it
        norm_new = _plant_norm(ynew, xref, n_plant, angle) if norm >= settle_tol else np.inf
        if settles_in_step(norm, norm_new, settle_tol):
            f_x = norm_new - settle_tol
            t_x = t
            h_x = hstep
            t_x_end = t_new
            for k in range(n):
                y_x[k] = y[k]
                k0_x[k] = K[0, k]
                dch_x[k] = dch[k]
            for i in range(nu):
                uh_x[i] = uh[i]
        for k in range(n):
            y[k] = ynew[k]
        t = t_new
        n_acc += 1
        if adaptive:
            last = s - 1 if fsal else s
            for k in range(n):
                K[0, k] = K[last, k]
            k1_valid = True
        else:
            k1_valid = False

    is_settled = settled(below, status)
    if refine_crossing(is_settled, t_x_end, t_enter):
        # the crossing happened inside the step [t_x, t_x + h_x]: find it by exact side steps
        tau, sides = _crossing(
            field,
            law,
            A,
            b,
            c,
            t_x,
            y_x,
            k0_x,
            h_x,
            f_x,
            Ks,
            ytmp,
            dtmp,
            yside,
            pp,
            cp,
            u_side,
            held,
            uh_x,
            dch_x,
            lo,
            hi,
            kr,
            n_plant,
            xref,
            settle_tol,
            angle,
        )
        t_enter = t_x + tau
        n_eval += sides * (s - 1)
    metrics[lay_eff] = effort
    metrics[lay_eff + 1] = settling_time(is_settled, t_enter)
    metrics[lay_eff + 2] = norm
    counts[C_ACCEPTED] = n_acc
    counts[C_REJECTED] = n_rej
    counts[C_EVALS] = n_eval
    return status, t


_f2 = types.float64[:, ::1]
_f3 = types.float64[:, :, ::1]
_v = types.float64[::1]
_BATCH_SIG = types.void(
    types.uintp,
    types.uintp,
    _f2,
    _v,
    _v,
    _v,
    _v,
    _f2,
    _v,
    types.int64[::1],
    _f2,
    _v,
    _f2,
    _f2,
    _v,
    _v,
    _f2,
    _f2,
    _f2,
    _f3,
    _f3,
    _f2,
    types.int64[:, ::1],
    types.int64[::1],
    _v,
)


@jit(error_model="numpy")
def _work_length(Y0, lo, b, A, W, PP, CP, iopts):
    return workspace_size(
        Y0.shape[1], lo.size, b.size, PP.shape[1], CP.shape[1], iopts[I_QUEUE], A.shape[0] - b.size - 1, W.shape[0]
    )


@intrinsic
def _fetch_add(typingctx, counter):
    """counter[0] += 1, atomically (an int64 array shared by the threads of a batch): the value
    before, so that each caller gets its own (solve_batch_parallel's trajectories, the lane
    batch's chunks)."""

    def codegen(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        return builder.atomic_rmw("add", ary.data, context.get_constant(types.int64, 1), "monotonic")

    return types.int64(counter), codegen


@jit(_BATCH_SIG, parallel=True, error_model="numpy")
def solve_batch_parallel(
    field_addr,
    law_addr,
    A,
    b,
    c,
    e,
    e3,
    W,
    fopts,
    iopts,
    Y0,
    t_out,
    PP,
    CP,
    lo,
    hi,
    XREF,
    UREF,
    NOISE,
    Y_OUT,
    U_OUT,
    METRICS,
    COUNTS,
    STATUS,
    T_END,
):
    """Every trajectory of the batch, spread over the cores (compiled laws only). field_addr and
    law_addr: addresses of the compiled C wrappers of the field and the law (see the module's
    docstring); A, c extended and W as solve_one takes them; iopts[I_THREADS]: the threads to use.
    One worker per thread, each taking
    the batch's next trajectory when it has finished its last (a shared counter): prange's own
    split gives each thread a fixed half, and a batch whose long trajectories sit together (the
    rows of a grid) kept one core busy and the other idle."""
    field = _as_field(field_addr)
    law = _as_law(law_addr)
    size = _work_length(Y0, lo, b, A, W, PP, CP, iopts)
    N = Y0.shape[0]
    taken = np.zeros(1, dtype=np.int64)
    for _ in prange(min(max(iopts[I_THREADS], 1), N)):
        work = np.empty(size)
        i = _fetch_add(taken)
        while i < N:
            st, te = solve_one(
                field,
                law,
                A,
                b,
                c,
                e,
                e3,
                W,
                fopts,
                iopts,
                Y0[i],
                t_out,
                PP[i],
                CP[i],
                lo,
                hi,
                XREF[i],
                UREF[i],
                NOISE[i],
                Y_OUT[i],
                U_OUT[i],
                METRICS[i],
                COUNTS[i],
                work,
            )
            STATUS[i] = st
            T_END[i] = te
            i = _fetch_add(taken)


@jit(_BATCH_SIG, error_model="numpy")
def solve_batch_serial(
    field_addr,
    law_addr,
    A,
    b,
    c,
    e,
    e3,
    W,
    fopts,
    iopts,
    Y0,
    t_out,
    PP,
    CP,
    lo,
    hi,
    XREF,
    UREF,
    NOISE,
    Y_OUT,
    U_OUT,
    METRICS,
    COUNTS,
    STATUS,
    T_END,
):
    """Every trajectory in turn: for laws that call back into Python, and small batches."""
    field = _as_field(field_addr)
    law = _as_law(law_addr)
    work = np.empty(_work_length(Y0, lo, b, A, W, PP, CP, iopts))
    for i in range(Y0.shape[0]):
        st, te = solve_one(
            field,
            law,
            A,
            b,
            c,
            e,
            e3,
            W,
            fopts,
            iopts,
            Y0[i],
            t_out,
            PP[i],
            CP[i],
            lo,
            hi,
            XREF[i],
            UREF[i],
            NOISE[i],
            Y_OUT[i],
            U_OUT[i],
            METRICS[i],
            COUNTS[i],
            work,
        )
        STATUS[i] = st
        T_END[i] = te


@functools.cache
def entry_point(driver):
    """The compiled code of a batch driver, called without numba's per-call type resolution.

    The drivers have one fixed signature; resolving the types of their 25 arguments costs more
    than integrating a short trajectory. Every argument
    must already be exactly of the declared type: fresh C-ordered float64/int64 arrays.
    Compiled (or loaded from the cache) on first use, not at import.
    """
    return compiled(driver).entry_point
