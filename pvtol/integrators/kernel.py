"""One compiled Runge–Kutta stepper for controlled ODEs, batched.

The system is  ṡ = field(t, s, u),  u = clip(law(t, s), lo, hi)  (continuous feedback) or
u held between sampling instants t_k = k·hold (zero-order hold, first sample at t = 0).
`field` and `law` are first-class compiled functions (signatures in :mod:`pvtol._nbtypes`);
nothing here knows what they model. The state is the plant's ``n_plant`` components followed by
the law's own states, whose derivatives the law writes.

Each trajectory of a batch is integrated on its own, with its own step size, by the same code,
so a batch gives bit for bit what each member gives alone. Output at the requested times is
computed by an exact Runge–Kutta "side step" from the last accepted step, so the output grid
never changes the trajectory itself (no interpolation error, no shortened steps).

Step-size control follows Hairer, Nørsett & Wanner (Solving ODEs I, II.4): RMS norm of the
error scaled by atol + rtol·max(|y|, |y_new|), safety 0.9, factors in [0.2, 10], no increase
right after a rejection; the initial step from their algorithm. DOP853's error combines its 5th-
and 3rd-order estimators as in their code.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange, types

from .._nbtypes import FieldType, LawType

# --- status codes of a trajectory (see pvtol.integrators.Status)
FINISHED, CONVERGED, DIVERGED, LEFT_DOMAIN, STEP_LIMIT = 0, 1, 2, 3, 4

# --- layout of the float options vector
O_T_FINAL, O_RTOL, O_ATOL, O_DT, O_HOLD, O_CONV_TOL, O_DIV_BOUND, O_SETTLE_TOL, O_FIRST_STEP = range(9)
N_FOPTS = 9
# --- layout of the integer options vector
I_ERR_ORDER, I_ADAPTIVE, I_FSAL, I_MAX_STEPS, I_N_PLANT, I_DUAL_ERR = range(6)
N_IOPTS = 6
# --- counters per trajectory
C_ACCEPTED, C_REJECTED, C_EVALS = range(3)


def metric_layout(n_inputs: int, n_plant: int) -> dict[str, slice | int]:
    """Where each per-trajectory metric sits in the kernel's metrics row."""
    nu, npl = n_inputs, n_plant
    return {"u_max": slice(0, nu), "u_min": slice(nu, 2 * nu), "state_absmax": slice(2 * nu, 2 * nu + npl),
            "effort": 2 * nu + npl, "t_settle": 2 * nu + npl + 1, "final_norm": 2 * nu + npl + 2}


def n_metrics(n_inputs: int, n_plant: int) -> int:
    return 2 * n_inputs + n_plant + 3


@njit(cache=True)
def _eval(field, law, t, y, pp, cp, u, ds, held, uh, dch, lo, hi, n_plant):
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
        for i in range(u.size):
            u[i] = min(max(u[i], lo[i]), hi[i])
    return field(t, y, u, pp, ds)


@njit(cache=True)
def _stages(field, law, A, b, c, t, y, h, K, ytmp, ynew, pp, cp, u, held, uh, dch, lo, hi, n_plant):
    """Stages 2..s of one step (K[0] = f(t, y) given) and y_new. Returns a status."""
    n = y.size
    s = b.size
    for i in range(1, s):
        for k in range(n):
            ytmp[k] = 0.0
        for j in range(i):
            a = A[i, j]
            if a != 0.0:
                for k in range(n):
                    ytmp[k] += a * K[j, k]
        for k in range(n):
            ytmp[k] = y[k] + h * ytmp[k]
        st = _eval(field, law, t + c[i] * h, ytmp, pp, cp, u, K[i], held, uh, dch, lo, hi, n_plant)
        if st != 0:
            return st
    for k in range(n):
        ynew[k] = 0.0
    for j in range(s):
        bj = b[j]
        if bj != 0.0:
            for k in range(n):
                ynew[k] += bj * K[j, k]
    for k in range(n):
        ynew[k] = y[k] + h * ynew[k]
    return 0


@njit(cache=True)
def _rms(v, scale):
    acc = 0.0
    for k in range(v.size):
        q = v[k] / scale[k]
        acc += q * q
    return np.sqrt(acc / v.size)


@njit(cache=True)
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
        sc = atol + rtol * max(abs(y[k]), abs(ynew[k]))
        a5 += (e5k / sc) ** 2
        a3 += (e3k / sc) ** 2
    if not dual:
        return abs(h) * np.sqrt(a5 / n)
    if a5 == 0.0 and a3 == 0.0:
        return 0.0
    return abs(h) * a5 / np.sqrt((a5 + 0.01 * a3) * n)


@njit(cache=True)
def _initial_step(field, law, t, y, f0, pp, cp, u, ds, held, uh, dch, lo, hi, n_plant, order, rtol, atol, h_max):
    n = y.size
    scale = np.empty(n)
    for k in range(n):
        scale[k] = atol + rtol * abs(y[k])
    d0 = _rms(y, scale)
    d1 = _rms(f0, scale)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, h_max)
    y1 = np.empty(n)
    for k in range(n):
        y1[k] = y[k] + h0 * f0[k]
    if _eval(field, law, t + h0, y1, pp, cp, u, ds, held, uh, dch, lo, hi, n_plant) != 0:
        return h0
    for k in range(n):
        y1[k] = ds[k] - f0[k]
    d2 = _rms(y1, scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / (order + 1))
    return min(100 * h0, h1, h_max)


@njit(cache=True)
def _plant_norm(y, ref, n_plant):
    acc = 0.0
    for k in range(n_plant):
        d = y[k] - ref[k]
        acc += d * d
    return np.sqrt(acc)


@njit(cache=True)
def solve_one(field, law, A, b, c, e, e3, fopts, iopts, y0, t_out, pp, cp, lo, hi, xref, uref,
              y_out, u_out, metrics, counts):
    """Integrate one trajectory. Writes y_out (M, n), u_out (M, nu), metrics, counts.

    Returns (status, t_end). Output rows after t_end are left as they were (NaN-filled by the
    caller).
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

    n = y0.size
    nu = lo.size
    s = b.size
    M = t_out.size
    held = hold > 0.0
    tiny = 1e-12 * max(1.0, t_final)
    expo = -1.0 / (err_order + 1) if adaptive else 0.0

    K = np.zeros((s + 1, n))
    Ks = np.zeros((s + 1, n))  # side steps to output times
    y = y0.copy()
    ytmp = np.empty(n)
    ynew = np.empty(n)
    yside = np.empty(n)
    u = np.zeros(nu)
    u_cur = np.zeros(nu)
    u_side = np.zeros(nu)
    uh = np.zeros(nu)
    dch = np.zeros(max(n - n_plant, 0))
    dtmp = np.zeros(n)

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
    norm_prev = np.inf
    below = False
    t_enter = np.nan

    t = 0.0
    j = 0
    k_sample = 0
    t_sample = 0.0
    k1_valid = False
    first = True
    h = fopts[O_FIRST_STEP] if fopts[O_FIRST_STEP] > 0 else 0.0
    n_acc = 0
    n_rej = 0
    n_eval = 0
    status = FINISHED
    norm = np.inf

    while True:
        # --- sampling instant: the law is read and its output held until the next one
        if held and t >= t_sample - tiny:
            st = law(t, y, cp, uh, dtmp)
            n_eval += 1
            if st != 0:
                status = LEFT_DOMAIN
                break
            for i in range(nu):
                uh[i] = min(max(uh[i], lo[i]), hi[i])
            for i in range(n_plant, n):
                dch[i - n_plant] = dtmp[i]
            k_sample += 1
            t_sample = k_sample * hold
            k1_valid = False
        if not k1_valid:
            st = _eval(field, law, t, y, pp, cp, u, K[0], held, uh, dch, lo, hi, n_plant)
            n_eval += 1
            if st != 0:
                status = LEFT_DOMAIN
                break
            for i in range(nu):
                u_cur[i] = u[i]
        # --- outputs at exactly this time
        while j < M and t_out[j] <= t + tiny:
            for k in range(n):
                y_out[j, k] = y[k]
            for i in range(nu):
                u_out[j, i] = u_cur[i]
            j += 1
        # --- metrics at this accepted point
        norm = _plant_norm(y, xref, n_plant)
        q = 0.0
        for i in range(nu):
            d = u_cur[i] - uref[i]
            q += d * d
            metrics[lay_umax + i] = max(metrics[lay_umax + i], u_cur[i])
            metrics[lay_umin + i] = min(metrics[lay_umin + i], u_cur[i])
        for k in range(n_plant):
            metrics[lay_sabs + k] = max(metrics[lay_sabs + k], abs(y[k]))
        if t > 0.0:
            # held input: constant on [t_prev, t); continuous: trapezoid
            effort += (q_prev if held else 0.5 * (q_prev + q)) * (t - t_prev)
        if norm >= settle_tol:
            below = False
        elif not below:
            below = True
            if np.isfinite(norm_prev) and norm_prev > settle_tol:
                t_enter = t_prev + (t - t_prev) * (norm_prev - settle_tol) / (norm_prev - norm)
            else:
                t_enter = t
        q_prev = q
        t_prev = t
        norm_prev = norm
        # --- termination
        if not np.isfinite(norm) or norm > div_bound:
            status = DIVERGED
            break
        if conv_tol > 0.0 and norm < conv_tol:
            status = CONVERGED
            break
        if t >= t_final - tiny:
            status = FINISHED
            break
        if n_acc + n_rej >= max_steps:
            status = STEP_LIMIT
            break
        # --- one step
        t_stop = t_final
        if held:
            t_stop = min(t_stop, t_sample)
        if adaptive:
            if first:
                if h <= 0.0:
                    h = _initial_step(field, law, t, y, K[0], pp, cp, u, dtmp, held, uh, dch, lo, hi,
                                      n_plant, err_order, rtol, atol, t_stop - t)
                    n_eval += 1
                first = False
        else:
            h = dt
        rejected = False
        err = 0.0
        st = 0
        while True:
            hstep = h
            if t + hstep * (1.0 + 1e-10) >= t_stop:
                hstep = t_stop - t
            t_new = t_stop if hstep == t_stop - t else t + hstep
            st = _stages(field, law, A, b, c, t, y, hstep, K, ytmp, ynew, pp, cp, u, held, uh, dch, lo, hi, n_plant)
            n_eval += s - 1
            if st == 0 and adaptive and not fsal:
                st = _eval(field, law, t_new, ynew, pp, cp, u, K[s], held, uh, dch, lo, hi, n_plant)
                n_eval += 1
            if not adaptive:
                break
            if st != 0:
                err = np.inf
            else:
                err = _error_norm(K, e, e3, dual, hstep, y, ynew, rtol, atol)
                if not np.isfinite(err):
                    err = np.inf
            if err <= 1.0:
                if err == 0.0:
                    factor = 10.0
                else:
                    factor = min(10.0, 0.9 * err ** expo)
                if rejected:
                    factor = min(1.0, factor)
                h = hstep * factor
                break
            n_rej += 1
            rejected = True
            if st != 0:
                h = 0.5 * hstep
            else:
                h = hstep * max(0.2, 0.9 * err ** expo)
            if h < 1e-12 * max(1.0, abs(t)) or n_acc + n_rej >= max_steps:
                break
        if st != 0 and (not adaptive or h < 1e-12 * max(1.0, abs(t))):
            status = LEFT_DOMAIN
            break
        if adaptive and err > 1.0:
            status = STEP_LIMIT
            break
        # --- accepted: the new point's input, before side steps reuse the work arrays
        if adaptive:
            for i in range(nu):
                u_cur[i] = u[i]
        # --- side steps to output times strictly inside (t, t_new)
        while j < M and t_out[j] < t_new - tiny:
            for k in range(n):
                Ks[0, k] = K[0, k]
            hs = t_out[j] - t
            if _stages(field, law, A, b, c, t, y, hs, Ks, ytmp, yside, pp, cp, u_side, held, uh, dch, lo, hi,
                       n_plant) == 0:
                for k in range(n):
                    y_out[j, k] = yside[k]
                if held:
                    for i in range(nu):
                        u_out[j, i] = uh[i]
                elif law(t_out[j], yside, cp, u_side, dtmp) == 0:
                    for i in range(nu):
                        u_out[j, i] = min(max(u_side[i], lo[i]), hi[i])
            j += 1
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

    metrics[lay_eff] = effort
    metrics[lay_eff + 1] = t_enter if (below and status != DIVERGED) else np.nan
    metrics[lay_eff + 2] = norm
    counts[C_ACCEPTED] = n_acc
    counts[C_REJECTED] = n_rej
    counts[C_EVALS] = n_eval
    return status, t


_f2 = types.float64[:, ::1]
_f3 = types.float64[:, :, ::1]
_v = types.float64[::1]
_BATCH_SIG = types.void(FieldType, LawType, _f2, _v, _v, _v, _v, _v, types.int64[::1],
                        _f2, _v, _f2, _f2, _v, _v, _f2, _f2,
                        _f3, _f3, _f2, types.int64[:, ::1], types.int64[::1], _v)


@njit(_BATCH_SIG, cache=True, parallel=True)
def solve_batch_parallel(field, law, A, b, c, e, e3, fopts, iopts, Y0, t_out, PP, CP, lo, hi, XREF, UREF,
                         Y_OUT, U_OUT, METRICS, COUNTS, STATUS, T_END):
    """Every trajectory of the batch, spread over the cores (compiled laws only)."""
    for i in prange(Y0.shape[0]):
        st, te = solve_one(field, law, A, b, c, e, e3, fopts, iopts, Y0[i], t_out, PP[i], CP[i], lo, hi,
                           XREF[i], UREF[i], Y_OUT[i], U_OUT[i], METRICS[i], COUNTS[i])
        STATUS[i] = st
        T_END[i] = te


@njit(_BATCH_SIG, cache=True)
def solve_batch_serial(field, law, A, b, c, e, e3, fopts, iopts, Y0, t_out, PP, CP, lo, hi, XREF, UREF,
                       Y_OUT, U_OUT, METRICS, COUNTS, STATUS, T_END):
    """Every trajectory in turn: for laws that call back into Python."""
    for i in range(Y0.shape[0]):
        st, te = solve_one(field, law, A, b, c, e, e3, fopts, iopts, Y0[i], t_out, PP[i], CP[i], lo, hi,
                           XREF[i], UREF[i], Y_OUT[i], U_OUT[i], METRICS[i], COUNTS[i])
        STATUS[i] = st
        T_END[i] = te
