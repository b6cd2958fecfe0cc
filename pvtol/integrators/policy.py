"""The step policy: what each trajectory decides, written once for both kernels.

The scalar kernel (`kernel.solve_one`) and the lane kernel (`lanes.solve_lanes`) call these
functions for each trajectory (each lane) at the same places; numba inlines them
(``inline="always"``), so a lane loop that calls one still sees straight-line arithmetic. The
kernels own the arithmetic of the method (stages, error estimates, the continuous extension);
this module owns the decisions and every constant they use.

**Step size** (Hairer, Nørsett & Wanner, *Solving ODEs I*, II.4). An attempt of length h from
(t, y) to y_new, with the method's error estimate h·est, has the scaled error

    err = |h| · ‖ est / (atol + rtol·max(|y|, |y_new|)) ‖_RMS               (`error_scale`)

(DOP853: err = |h|·a5 / √(n·(a5 + DUAL_WEIGHT·a3)) from the sums of squares a5, a3 of its 5th-
and 3rd-order estimates; `error_from_sums`), and err = ∞ when a stage left the law's domain or
err is not finite (`attempt_error`). The attempt is accepted when err ≤ 1 (`accepted`). With
q the order of the error estimate and p = −1/(q + 1) (`error_exponent`) the next step is

    accepted:  h · min(MAX_FACTOR, SAFETY·err^p)  (MAX_FACTOR if err = 0),
               at most h·MAX_FACTOR_AFTER_REJECT right after a rejection         (`step_factor`)
    rejected:  h · max(MIN_FACTOR, SAFETY·err^p),  or h·FAILED_FACTOR when a stage failed
                                                                  (`reject_factor`, `next_step`)

A step that would end within a relative LAST_STEP_STRETCH of the next stop time ends on it
(`clip_step`). After a rejection the trajectory gives up (`gives_up`) when the step size
underflows, h < MIN_STEP·max(1, |t|) (`step_underflow`), or the attempts reach max_steps; it then
ends with the step limit, or having left the domain when the law's domain ends within an Euler
step of length BOUNDARY_REACH·(1 + |t|) (probed from BOUNDARY_FIRST_PROBE·max(1, |t|), doubling;
`boundary_probes`). The automatic first step is Hairer's (`initial_guess`, `initial_refined`).
An output time is served at a point when it is due (`due`), else inside the step that follows
it when it lies before the step's end (`inside`), both to the time tolerance below.

**Termination**, checked at every accepted point in this order (`termination`):

1. diverged: d = ‖x − x_ref‖ (plant states) not finite, or d > diverge_bound;
2. converged: converge_tol > 0 and d < converge_tol;
3. finished: t ≥ t_final − tiny, with tiny = TIME_TOL·max(1, t_final) (`time_tolerance`);
4. step limit: accepted + rejected attempts ≥ max_steps.

A law or field that cannot be evaluated at a point ends the trajectory as left the domain.

**Metrics** at each accepted point (`input_metrics`, `state_metrics`, `add_effort`): the largest
and smallest input and the largest |state| (also at the output times inside steps), and the
effort ∫‖u − u_ref‖² dt, by the trapezoid rule (continuous feedback) or exactly for an input held
between the points (sampled feedback).

**Settling time**: the time d last fell below settle_tol and stayed below, for a trajectory that
ends below it and has not diverged (`settle_update`, `settled`). When d crosses inside a step
(`settles_in_step`), the crossing is refined on exact steps from the step's start by Anderson
and Björck's regula falsi (`crossing_tau`, `crossing_bracket`) until
|d − settle_tol| ≤ CROSSING_FTOL·settle_tol, the bracket is shorter than
CROSSING_WIDTH·max(1, |t|) (`crossing_found`), or CROSSING_PROBES probes.
"""

from __future__ import annotations

import numpy as np

from .._jit import jit

# --- status codes of a trajectory (see pvtol.integrators.Status); RUNNING: none yet
FINISHED, CONVERGED, DIVERGED, LEFT_DOMAIN, STEP_LIMIT = 0, 1, 2, 3, 4
RUNNING = -1

# --- step-size control
SAFETY = 0.9  # the step size the error predicts, h·err^p, times this
MIN_FACTOR = 0.2  # a rejected step is retried with at least this fraction of its length
MAX_FACTOR = 10.0  # an accepted step's successor is at most this many times as long
MAX_FACTOR_AFTER_REJECT = 1.0  # ... and at most this many right after a rejection: no growth
FAILED_FACTOR = 0.5  # the retried step after an attempt whose stage left the law's domain
DUAL_WEIGHT = 0.01  # the weight of DOP853's 3rd-order estimate in its error norm
LAST_STEP_STRETCH = 1e-10  # a step ending within this fraction of it from a stop time ends there
MIN_STEP = 1e-12  # the step size underflows below this, times max(1, |t|)
TIME_TOL = 1e-12  # times max(1, t_final): two times this close are one (outputs, stops, t_final)

# --- Hairer's automatic first step
INITIAL_TINY_NORM = 1e-5  # below this, the state's or the slope's norm counts as zero ...
INITIAL_FALLBACK = 1e-6  # ... and the first guess is this
INITIAL_FRACTION = 0.01  # first guess: this fraction of ‖y‖ / ‖f(y)‖; refined: (this / ‖f'‖)^(1/(q+1))
INITIAL_FLAT = 1e-15  # slope and its change both below this: no refinement from them
INITIAL_FLAT_SHRINK = 1e-3  # ... the refined step is then the guess times this (at least INITIAL_FALLBACK)
INITIAL_GROWTH = 100.0  # the refined step is at most this times the guess

# --- the law's domain boundary, probed when the step size underflows
BOUNDARY_FIRST_PROBE = 1e-14  # times max(1, |t|): the first Euler probe's length
BOUNDARY_REACH = 1e-6  # times (1 + |t|): the longest probe

# --- the settling crossing's refinement
CROSSING_PROBES = 60  # at most this many exact probe steps
CROSSING_WIDTH = 1e-13  # the bracket is closed when shorter than this, times max(1, |t|)
CROSSING_FTOL = 1e-9  # a probe within this fraction of settle_tol of it is the crossing
CROSSING_SCALE_FALLBACK = 0.5  # Anderson–Björck's scale where theirs is not positive (Illinois')


# ------------------------------------------------------------------ step size


@jit(error_model="numpy", inline="always")
def time_tolerance(t_final):
    """Times closer than this are one time.

    Parameters
    ----------
    t_final : float
        The horizon.

    Returns
    -------
    float
        TIME_TOL·max(1, t_final).
    """
    return TIME_TOL * max(1.0, t_final)


@jit(error_model="numpy", inline="always")
def error_exponent(err_order, adaptive):
    """The controller's exponent p = −1/(q + 1), for an error estimate of order q.

    Parameters
    ----------
    err_order : int
        q, the order of the method's error estimate.
    adaptive : bool
        Whether the method adapts its step size (else p = 0, unused).

    Returns
    -------
    float
        p.
    """
    return -1.0 / (err_order + 1) if adaptive else 0.0


@jit(error_model="numpy", inline="always")
def given_first_step(h0):
    """The first step size asked for: h0 if positive, else 0 (chosen automatically).

    Parameters
    ----------
    h0 : float
        The option's value (0 or negative: automatic).

    Returns
    -------
    float
        The first step size, or 0.
    """
    return h0 if h0 > 0 else 0.0


@jit(error_model="numpy", inline="always")
def initial_guess(d0, d1, h_max):
    """Hairer's first guess of the starting step from the scaled norms of y and f(t, y).

    Parameters
    ----------
    d0, d1 : float
        RMS norms of y and of f(t, y), each scaled by atol + rtol·|y|.
    h_max : float
        The longest step allowed.

    Returns
    -------
    float
        INITIAL_FALLBACK if either norm is below INITIAL_TINY_NORM, else
        INITIAL_FRACTION·d0/d1; at most h_max.
    """
    h0 = INITIAL_FALLBACK if (d0 < INITIAL_TINY_NORM or d1 < INITIAL_TINY_NORM) else INITIAL_FRACTION * d0 / d1
    return min(h0, h_max)


@jit(error_model="numpy", inline="always")
def initial_refined(h0, d1, d2, order, h_max):
    """Hairer's starting step from the guess h0 and an Euler step of that length.

    Parameters
    ----------
    h0 : float
        The first guess (`initial_guess`).
    d1 : float
        The scaled norm of f(t, y).
    d2 : float
        The scaled norm of (f(t + h0, y + h0·f) − f(t, y)) / h0.
    order : int
        The order of the method's error estimate.
    h_max : float
        The longest step allowed.

    Returns
    -------
    float
        min(INITIAL_GROWTH·h0, (INITIAL_FRACTION / max(d1, d2))^(1/(order + 1)), h_max).
    """
    if d1 <= INITIAL_FLAT and d2 <= INITIAL_FLAT:
        h1 = max(INITIAL_FALLBACK, h0 * INITIAL_FLAT_SHRINK)
    else:
        h1 = (INITIAL_FRACTION / max(d1, d2)) ** (1.0 / (order + 1))
    return min(INITIAL_GROWTH * h0, h1, h_max)


@jit(error_model="numpy", inline="always")
def clip_step(t, h, t_stop):
    """The attempt's length and end time: h, or up to t_stop when h would end within a
    LAST_STEP_STRETCH fraction of it from t_stop (or beyond).

    Parameters
    ----------
    t : float
        The attempt's start.
    h : float
        The step size the controller asks for.
    t_stop : float
        The next time a step must end on (t_final, a sampling or arrival instant).

    Returns
    -------
    hstep : float
        The attempt's length.
    t_new : float
        Its end: exactly t_stop when it ends there.
    """
    hstep = h
    if t + hstep * (1.0 + LAST_STEP_STRETCH) >= t_stop:
        hstep = t_stop - t
    t_new = t_stop if hstep == t_stop - t else t + hstep
    return hstep, t_new


@jit(error_model="numpy", inline="always")
def error_scale(atol, rtol, y, y_new):
    """The scale of one component's error: atol + rtol·max(|y|, |y_new|).

    Parameters
    ----------
    atol, rtol : float
        The tolerances.
    y, y_new : float
        The component at the attempt's start and end.

    Returns
    -------
    float
        The scale.
    """
    return atol + rtol * max(abs(y), abs(y_new))


@jit(error_model="numpy", inline="always")
def error_from_sums(a5, a3, dual, h, n):
    """The scaled error of an attempt from the sums of squares of its scaled estimates.

    Parameters
    ----------
    a5 : float
        Σ_k (est_k / scale_k)² of the method's error estimate (without the factor h).
    a3 : float
        The same of the second (3rd-order) estimate when ``dual``.
    dual : bool
        Whether the method combines two estimates (DOP853, as Hairer's code does).
    h : float
        The attempt's length.
    n : int
        The number of components.

    Returns
    -------
    float
        |h|·√(a5/n); with dual, |h|·a5/√(n·(a5 + DUAL_WEIGHT·a3)) (the denominator 1 where
        both sums underflowed).
    """
    if not dual:
        return abs(h) * np.sqrt(a5 / n)
    deno = a5 + DUAL_WEIGHT * a3
    if deno <= 0.0:  # both estimates underflowed (Hairer's guard)
        deno = 1.0
    return abs(h) * a5 / np.sqrt(deno * n)


@jit(error_model="numpy", inline="always")
def attempt_error(failed, err):
    """The error the controller sees: ∞ for an attempt whose stage failed or whose error is not
    finite, else err.

    Parameters
    ----------
    failed : bool
        Whether an evaluation of the attempt left the law's domain.
    err : float
        The scaled error (ignored when failed).

    Returns
    -------
    float
        err, or inf.
    """
    if failed or not np.isfinite(err):
        return np.inf
    return err


@jit(error_model="numpy", inline="always")
def accepted(err):
    """Whether an attempt of scaled error err is accepted: err ≤ 1.

    Parameters
    ----------
    err : float
        The attempt's error (`attempt_error`).

    Returns
    -------
    bool
        err ≤ 1.
    """
    return err <= 1.0


@jit(error_model="numpy", inline="always")
def error_power(err, expo):
    """err^expo for the step-size controller (err > 0, or inf: 0).

    For dop853's expo = −1/8 as 1/√√√err: three correctly rounded square roots and a division,
    within 2.75·2^−53 of the exact power, relative (each root halves the relative error before it
    and each operation adds at most 2^−53: under 3 ulp; tests/test_integrators.py checks it),
    where libm's pow is a slow scalar call; other exponents by pow.

    Parameters
    ----------
    err : float
        The scaled error, > 0.
    expo : float
        The exponent (`error_exponent`).

    Returns
    -------
    float
        err^expo.
    """
    if expo == -0.125:
        return 1.0 / np.sqrt(np.sqrt(np.sqrt(err)))
    return err**expo


@jit(error_model="numpy", inline="always")
def step_factor(err, expo, rejected):
    """The next step's size over this one's after an accepted attempt.

    Parameters
    ----------
    err : float
        The accepted attempt's scaled error, ≤ 1.
    expo : float
        The exponent p (`error_exponent`).
    rejected : bool
        Whether the attempt before it was rejected.

    Returns
    -------
    float
        MAX_FACTOR if err = 0, else min(MAX_FACTOR, SAFETY·err^p); at most
        MAX_FACTOR_AFTER_REJECT after a rejection.
    """
    factor = MAX_FACTOR if err == 0.0 else min(MAX_FACTOR, SAFETY * error_power(err, expo))
    return min(MAX_FACTOR_AFTER_REJECT, factor) if rejected else factor


@jit(error_model="numpy", inline="always")
def reject_factor(err, expo):
    """The retried attempt's size over the rejected one's.

    Parameters
    ----------
    err : float
        The rejected attempt's scaled error, > 1 (inf included).
    expo : float
        The exponent p (`error_exponent`).

    Returns
    -------
    float
        max(MIN_FACTOR, SAFETY·err^p).
    """
    return max(MIN_FACTOR, SAFETY * error_power(err, expo))


@jit(error_model="numpy", inline="always")
def next_step(hstep, err, expo, rejected, failed):
    """The step size after an attempt of length hstep.

    Parameters
    ----------
    hstep : float
        The attempt's length.
    err : float
        Its scaled error (`attempt_error`).
    expo : float
        The exponent p (`error_exponent`).
    rejected : bool
        Whether the attempt before it (of the same step) was rejected.
    failed : bool
        Whether a stage of the attempt left the law's domain.

    Returns
    -------
    float
        hstep·`step_factor` if accepted; else FAILED_FACTOR·hstep if failed, else
        hstep·`reject_factor`.
    """
    if err <= 1.0:
        return hstep * step_factor(err, expo, rejected)
    if failed:
        return FAILED_FACTOR * hstep
    return hstep * reject_factor(err, expo)


@jit(error_model="numpy", inline="always")
def step_underflow(h, t):
    """Whether the step size h has underflowed at time t: h < MIN_STEP·max(1, |t|).

    Parameters
    ----------
    h : float
        The step size.
    t : float
        The time.

    Returns
    -------
    bool
        Whether it has.
    """
    return h < MIN_STEP * max(1.0, abs(t))


@jit(error_model="numpy", inline="always")
def gives_up(h, t, n_steps, max_steps):
    """Whether a trajectory stops trying after a rejection: the new step size h underflows at t
    (`step_underflow`), or the attempts so far reach max_steps.

    Parameters
    ----------
    h : float
        The step size after the rejection.
    t : float
        The time.
    n_steps : int
        Accepted plus rejected attempts so far.
    max_steps : int
        The most allowed.

    Returns
    -------
    bool
        Whether it gives up.
    """
    return step_underflow(h, t) or n_steps >= max_steps


@jit(error_model="numpy", inline="always")
def termination(norm, t, n_steps, conv_tol, div_bound, t_final, tiny, max_steps):
    """How a trajectory at an accepted point ends, if it does: the module's termination order.

    Parameters
    ----------
    norm : float
        ‖x − x_ref‖ over the plant's states.
    t : float
        The time.
    n_steps : int
        Accepted plus rejected attempts so far.
    conv_tol : float
        Converged below this (0: never).
    div_bound : float
        Diverged above this.
    t_final : float
        The horizon.
    tiny : float
        `time_tolerance` of t_final.
    max_steps : int
        The most attempts allowed.

    Returns
    -------
    int
        DIVERGED, CONVERGED, FINISHED or STEP_LIMIT, the first that holds; RUNNING if none.
    """
    if not np.isfinite(norm) or norm > div_bound:
        return DIVERGED
    if conv_tol > 0.0 and norm < conv_tol:
        return CONVERGED
    if t >= t_final - tiny:
        return FINISHED
    if n_steps >= max_steps:
        return STEP_LIMIT
    return RUNNING


@jit(error_model="numpy", inline="always")
def boundary_probes(t):
    """The lengths of the Euler probes for the law's domain boundary at time t, asked when the
    step size underflows: from the first, doubling, up to the longest.

    Parameters
    ----------
    t : float
        The time.

    Returns
    -------
    first : float
        BOUNDARY_FIRST_PROBE·max(1, |t|).
    reach : float
        BOUNDARY_REACH·(1 + |t|).
    """
    return BOUNDARY_FIRST_PROBE * max(1.0, abs(t)), BOUNDARY_REACH * (1.0 + abs(t))


@jit(error_model="numpy", inline="always")
def due(t_event, t, tiny):
    """Whether an output time or an input's arrival at t_event is served at the point t:
    t_event ≤ t + tiny.

    Parameters
    ----------
    t_event : float
        The output or arrival time.
    t : float
        The point's time.
    tiny : float
        `time_tolerance` of t_final.

    Returns
    -------
    bool
        Whether it is.
    """
    return t_event <= t + tiny


@jit(error_model="numpy", inline="always")
def inside(t_event, t_new, tiny):
    """Whether an output time t_event (not served at the step's start) lies inside the step that
    ends at t_new: t_event < t_new − tiny (else the step's end serves it).

    Parameters
    ----------
    t_event : float
        The output time.
    t_new : float
        The step's end.
    tiny : float
        `time_tolerance` of t_final.

    Returns
    -------
    bool
        Whether it does.
    """
    return t_event < t_new - tiny


# ------------------------------------------------------------------ metrics


@jit(error_model="numpy", inline="always")
def input_bounds(u, metrics, nu):
    """The largest and smallest input so far, in place, with the input u.

    Parameters
    ----------
    u : array
        The input (nu entries; a lane view in the lane kernel).
    metrics : array
        The trajectory's metrics row (`kernel.metric_layout`): u_max in [0, nu), u_min in [nu, 2 nu).
    nu : int
        The number of inputs.
    """
    for i in range(nu):
        metrics[i] = max(metrics[i], u[i])
        metrics[nu + i] = min(metrics[nu + i], u[i])


@jit(error_model="numpy", inline="always")
def input_metrics(u, uref, metrics, nu):
    """`input_bounds` at an accepted point, and the point's ‖u − u_ref‖².

    Parameters
    ----------
    u : array
        The input applied at the point.
    uref : array
        The reference (hover) input.
    metrics : array
        The trajectory's metrics row.
    nu : int
        The number of inputs.

    Returns
    -------
    float
        Σ_i (u_i − uref_i)², summed in the order i = 0, 1, ….
    """
    q = 0.0
    for i in range(nu):
        d = u[i] - uref[i]
        q += d * d
        metrics[i] = max(metrics[i], u[i])
        metrics[nu + i] = min(metrics[nu + i], u[i])
    return q


@jit(error_model="numpy", inline="always")
def state_metrics(y, metrics, first, n_plant):
    """The largest |state| so far, in place, with the state y.

    Parameters
    ----------
    y : array
        The state (its first n_plant entries are the plant's).
    metrics : array
        The row holding the largest |state| from entry ``first`` on.
    first : int
        Where in ``metrics`` they start.
    n_plant : int
        The plant's states.
    """
    for k in range(n_plant):
        metrics[first + k] = max(metrics[first + k], abs(y[k]))


@jit(error_model="numpy", inline="always")
def add_effort(effort, q_prev, q, t_prev, t, held):
    """The effort ∫‖u − u_ref‖² dt after the interval from the last point (t_prev) to t.

    Parameters
    ----------
    effort : float
        The effort up to t_prev.
    q_prev, q : float
        ‖u − u_ref‖² at t_prev and at t (`input_metrics`).
    t_prev, t : float
        The last point's time and this one's (t = 0: the first point, nothing added).
    held : bool
        Whether the input is held between the points (sampled feedback): then q_prev·(t − t_prev)
        exactly, else the trapezoid ½(q_prev + q)·(t − t_prev).

    Returns
    -------
    float
        The effort up to t.
    """
    if t > 0.0:
        return effort + (q_prev if held else 0.5 * (q_prev + q)) * (t - t_prev)
    return effort


# ------------------------------------------------------------------ settling time


@jit(error_model="numpy", inline="always")
def settle_update(norm, settle_tol, below, t_enter, t):
    """The settling record at an accepted point of plant norm ``norm`` at time t.

    Parameters
    ----------
    norm : float
        ‖x − x_ref‖ at the point.
    settle_tol : float
        The settling tolerance.
    below : bool
        Whether the norm was below settle_tol at the last point.
    t_enter : float
        When it last fell below (NaN: never).
    t : float
        The point's time.

    Returns
    -------
    below : bool
        Whether it is below now.
    t_enter : float
        t if it has just fallen below, else as given.
    """
    if norm >= settle_tol:
        return False, t_enter
    if not below:
        return True, t
    return below, t_enter


@jit(error_model="numpy", inline="always")
def settles_in_step(norm, norm_new, settle_tol):
    """Whether the norm falls below settle_tol inside an accepted step: ≥ at its start, < at
    its end (the step to refine the crossing in, if it is the last such step).

    Parameters
    ----------
    norm, norm_new : float
        ‖x − x_ref‖ at the step's start and end (a caller may pass inf for norm_new when
        norm < settle_tol, not computing it).
    settle_tol : float
        The settling tolerance.

    Returns
    -------
    bool
        norm ≥ settle_tol > norm_new.
    """
    return norm >= settle_tol and norm_new < settle_tol


@jit(error_model="numpy", inline="always")
def settled(below, status):
    """Whether a trajectory that ended with status has a settling time: below settle_tol at its
    end, and not diverged.

    Parameters
    ----------
    below : bool
        Whether the norm was below settle_tol at the last point.
    status : int
        How the trajectory ended.

    Returns
    -------
    bool
        Whether it settled.
    """
    return below and status != DIVERGED


@jit(error_model="numpy", inline="always")
def refine_crossing(is_settled, t_cross_end, t_enter):
    """Whether the settling time is to be refined inside the step that ends at t_cross_end:
    the trajectory settled and its last downward crossing happened inside that step (its end is
    the point where the norm was first seen below).

    Parameters
    ----------
    is_settled : bool
        `settled`.
    t_cross_end : float
        The end of the last step in which the norm fell below (`settles_in_step`; NaN: none).
    t_enter : float
        The first point of the last stretch below (`settle_update`).

    Returns
    -------
    bool
        Whether to refine.
    """
    return is_settled and t_cross_end == t_enter


@jit(error_model="numpy", inline="always")
def settling_time(is_settled, t_enter):
    """The settling time written to the metrics: t_enter if settled, else NaN.

    Parameters
    ----------
    is_settled : bool
        `settled`.
    t_enter : float
        The (refined) time the norm last fell below settle_tol.

    Returns
    -------
    float
        The settling time, or NaN.
    """
    return t_enter if is_settled else np.nan


@jit(error_model="numpy", inline="always")
def crossing_found(lo_t, hi_t, t, n_probes):
    """Whether the crossing's bracket (lo_t, hi_t) inside the step from t is closed: shorter than
    CROSSING_WIDTH·max(1, |t|), or CROSSING_PROBES probes taken.

    Parameters
    ----------
    lo_t, hi_t : float
        The bracket, as offsets from t.
    t : float
        The crossing step's start.
    n_probes : int
        The probes taken so far.

    Returns
    -------
    bool
        Whether to stop (the crossing is then at hi_t).
    """
    return n_probes >= CROSSING_PROBES or hi_t - lo_t <= CROSSING_WIDTH * max(1.0, abs(t))


@jit(error_model="numpy", inline="always")
def crossing_hit(f, settle_tol):
    """Whether a probe of value f = ‖x − x_ref‖ − settle_tol is the crossing:
    |f| ≤ CROSSING_FTOL·settle_tol.

    Parameters
    ----------
    f : float
        The probe's value.
    settle_tol : float
        The settling tolerance.

    Returns
    -------
    bool
        Whether it is.
    """
    return abs(f) <= CROSSING_FTOL * settle_tol


@jit(error_model="numpy", inline="always")
def crossing_tau(lo_t, hi_t, f_lo, f_hi):
    """The next probe of the crossing's regula falsi inside the bracket (lo_t, hi_t) of values
    f_lo > 0 > f_hi: the secant's root, or the middle if that is not strictly inside.

    Parameters
    ----------
    lo_t, hi_t : float
        The bracket.
    f_lo, f_hi : float
        The (scaled) values at its ends.

    Returns
    -------
    float
        The probe's τ.
    """
    tau = hi_t - f_hi * (hi_t - lo_t) / (f_hi - f_lo)
    if not (lo_t < tau < hi_t):
        tau = 0.5 * (lo_t + hi_t)
    return tau


@jit(error_model="numpy", inline="always")
def crossing_bracket(tau, f, lo_t, hi_t, f_lo, f_hi, side):
    """The bracket after a probe at tau of value f: Anderson and Björck's regula falsi (BIT 13,
    1973). When the same end moves a second time in a row, the value kept at the other end is
    scaled by 1 − f / (the moving end's last value), or by CROSSING_SCALE_FALLBACK where that is
    not positive (Illinois' factor).

    Parameters
    ----------
    tau, f : float
        The probe and its value.
    lo_t, hi_t, f_lo, f_hi : float
        The bracket and its (scaled) values, f_lo > 0 > f_hi.
    side : int
        Which end moved last: -1 low, 1 high, 0 none yet.

    Returns
    -------
    tuple
        (lo_t, hi_t, f_lo, f_hi, side) after the probe.
    """
    if f > 0.0:
        if side == -1:
            m = 1.0 - f / f_lo
            f_hi *= m if m > 0.0 else CROSSING_SCALE_FALLBACK
        return tau, hi_t, f, f_hi, -1
    if side == 1:
        m = 1.0 - f / f_hi
        f_lo *= m if m > 0.0 else CROSSING_SCALE_FALLBACK
    return lo_t, tau, f_lo, f, 1
