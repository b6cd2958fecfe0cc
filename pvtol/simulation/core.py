"""`simulate`: the closed loop of a controller and the PVTOL plant, one trajectory or a batch."""

from __future__ import annotations

import functools
import math

import numpy as np

from .. import controllers as _controllers
from .._interrupt import held
from .._nbtypes import FIELD_SIG, LAW_SIG, by_address
from .._validate import (PvtolInputError, check_memory, choice, finite_array, finite_float, float_array, label,
                         whole_number)
from ..integrators import METHODS, kernel as K
from ..model import ANGLE_STATE, N_INPUTS, N_STATES, field
from .result import SimulationResult

DEFAULTS = dict(method="dop853", rtol=1e-8, atol=1e-10, rk4_dt=1e-3, n_eval=201, diverge_bound=1e6,
                settle_tol=1e-2, max_steps=200_000)
PARALLEL_MIN_BATCH = 8


def _per_trajectory(name: str, value) -> np.ndarray:
    """A number or a 1-D array of numbers, as a 1-D array."""
    arr = np.atleast_1d(finite_array(name, value, ndim=(0, 1)))
    if arr.size == 0:
        raise PvtolInputError(f"{name} is empty; give a number, or one per trajectory")
    return arr


def _c(a) -> np.ndarray:
    """A fresh, writable, C-ordered float64 copy, as the kernel's signature requires."""
    return np.array(a, dtype=np.float64, order="C")


#: largest output grid output_grid builds (memory guard: 6 states + 2 inputs per point)
MAX_OUTPUT_POINTS = 10_000_000
#: largest max_steps (more is no limit at all: a trajectory would run for days)
MAX_STEPS = 10 ** 15


def output_grid(t_final: float, dt_out: float, *, name: str = "dt_out") -> np.ndarray:
    """Output times 0, dt_out, 2 dt_out, …, ending exactly at t_final."""
    t_final = finite_float("t_final", t_final, positive=True)
    dt_out = finite_float(name, dt_out, positive=True)
    name, tf = label(name), label("t_final")
    if dt_out > t_final:
        raise PvtolInputError(f"{name} = {dt_out} is longer than {tf} = {t_final}; use {name} <= {tf}")
    ratio = t_final / dt_out * (1 - 1e-12)  # may be inf: dt_out = 1e-300
    if not ratio + 1 <= MAX_OUTPUT_POINTS:
        raise PvtolInputError(f"{name} = {dt_out} over {tf} = {t_final} gives {ratio + 1:.4g} output times; "
                              f"at most {MAX_OUTPUT_POINTS}: use {name} >= {t_final / (MAX_OUTPUT_POINTS - 1):.3g}")
    n = math.ceil(ratio)
    grid = np.arange(n + 1) * dt_out
    grid[-1] = t_final
    return grid


def _time_grid(t_eval, t_final: float) -> np.ndarray:
    if t_eval is None:
        return np.linspace(0.0, t_final, DEFAULTS["n_eval"])
    grid = finite_array("t_eval", t_eval, ndim=(1,))
    if grid.size == 0:
        raise PvtolInputError("t_eval is empty; give at least one output time in [0, t_final]")
    if grid[0] < 0 or grid[-1] > t_final * (1 + 1e-12):
        raise PvtolInputError(f"t_eval must lie in [0, t_final] = [0, {t_final}], got [{grid[0]}, {grid[-1]}]")
    if np.any(np.diff(grid) <= 0):
        raise PvtolInputError("t_eval must be strictly increasing")
    return np.minimum(grid, t_final)


_NO_BOUNDS = (np.full(N_INPUTS, -np.inf), np.full(N_INPUTS, np.inf))


@functools.cache
def _tableau_arrays(tab) -> tuple[np.ndarray, ...]:
    """A, b, c, e, e3 of a method as the kernel takes them (e, e3 zero where the method has none).

    Cached per tableau object (hashed by identity), not per name: METHODS is a public dict, and
    a tableau registered under a name used before must not get the old one's coefficients."""
    zeros = np.zeros(tab.stages + 1)
    return tuple(_c(a) for a in (tab.A, tab.b, tab.c, zeros if tab.e is None else tab.e,
                                 zeros if tab.e3 is None else tab.e3))


def _bounds(u_min, u_max) -> tuple[np.ndarray, np.ndarray]:
    if u_min is None and u_max is None:
        return _NO_BOUNDS
    lo = np.full(N_INPUTS, -np.inf) if u_min is None else float_array("u_min", u_min).reshape(-1)
    hi = np.full(N_INPUTS, np.inf) if u_max is None else float_array("u_max", u_max).reshape(-1)
    for name, b in (("u_min", lo), ("u_max", hi)):
        if b.shape != (N_INPUTS,) or np.any(np.isnan(b)):
            raise PvtolInputError(f"{name} must be (u1, u2) bounds (use ±inf for none), got {b}")
    if np.any(lo >= hi):
        raise PvtolInputError(f"u_min {lo} must be below u_max {hi} in every input")
    return lo, hi


def _queue_length(t_final: float, hold: float, delay: float, max_steps: int) -> int:
    """Inputs in flight at once, at most (the kernel's delay queue): those sampled within one
    delay, and never more than the samples of the whole horizon or one per attempted step."""
    if hold == 0:
        return 1
    horizon = (t_final * (1 + 1e-12) + 1e-12) / hold + 1  # may be inf: hold = 1e-300
    return int(math.ceil(min(delay / hold, horizon, max_steps + 1.0))) + 2


def _check_memory(n: int, n_out: int, n_all: int, n_params: int, n_queue: int, n_stages: int) -> None:
    """Refuse a batch whose arrays would not fit in memory, before allocating any of them: the
    outputs (counted twice: results are copied on their way out), the per-trajectory rows, and
    the kernel's scratch of each thread."""
    import numba

    outputs = n * n_out * (n_all + N_INPUTS)  # states and inputs at every output time
    rows = n * (n_all + n_params + 3 * N_STATES + 4 * N_INPUTS + K.n_metrics(N_INPUTS, N_STATES) + 6)
    work = K.workspace_size(n_all, N_INPUTS, n_stages, 2, n_params, n_queue) * max(1, numba.get_num_threads())
    check_memory(f"a batch of {n} trajectories (x0) x {n_out} output times (t_eval)", 8.0 * (2 * outputs + rows + work),
                 "give fewer output times (t_eval=[t_final] keeps only the final state), simulate the batch in "
                 "parts, or lower max_steps when delay/hold is large")


def simulate(x0, t_final: float, *, eps=0.0, controller="paper", method: str = DEFAULTS["method"],
             rtol: float = DEFAULTS["rtol"], atol: float = DEFAULTS["atol"], dt: float | None = None,
             t_eval=None, gravity=1.0, drag=0.0, hold: float = 0.0, u_min=None, u_max=None, u2_per_u1=None,
             converge_tol: float | None = None, diverge_bound: float = DEFAULTS["diverge_bound"],
             settle_tol: float = DEFAULTS["settle_tol"], max_steps: int = DEFAULTS["max_steps"],
             first_step: float | None = None, noise=0.0, noise_seed: int = 0, delay: float = 0.0,
             **unknown) -> SimulationResult:
    """Simulate the PVTOL closed loop from x0 over [0, t_final].

    Essentials
        x0:         initial state(s) (x, y, θ, ẋ, ẏ, θ̇), shape (6,) or (N, 6).
        t_final:    horizon (> 0).
    Plant (the true aircraft; the controller keeps its own nominal model)
        eps:        ε of eq. (1), a number or one per trajectory (then x0 (6,) is repeated).
        gravity:    g, a number or one per trajectory (paper: 1).
        drag:       linear drag d >= 0 (ẍ gets −d ẋ, ÿ gets −d ẏ), a number or one per
                    trajectory; 0 (the default) is the paper's model. For a real aircraft use
                    ``**aircraft.plant_kwargs()`` (see pvtol.Aircraft), which sets eps, gravity, drag.
    Controller
        controller: a name (see ``pvtol.controllers.available()``), a Controller object, or a
                    Python function fn(t, state) -> (u1, u2) (slow path).
    Integration
        method:     "dop853" (default), "dopri5" (adaptive), or "rk4" (fixed step ``dt``).
        rtol, atol: error tolerances of the adaptive methods, per trajectory and step.
        dt:         the step of "rk4" (default 1e-3).
        first_step: initial step of the adaptive methods (default: chosen automatically).
        max_steps:  attempted steps per trajectory before status STEP_LIMIT.
        t_eval:     output times in [0, t_final] (default 201 evenly spaced); each is reached by
                    an exact step from the last accepted one, so it does not alter the trajectory.
    Blocks applied by the simulator
        hold:       sample-and-hold period (0: continuous feedback); first sample at t = 0.
        u_min, u_max: actuator bounds on (u1, u2), applied to the controller's output.
        u2_per_u1:  k >= 0: |u2| <= k·u1, applied after u_min/u_max (the rolling moment comes
                    from a lateral force that is a fraction of the thrust; python-control's
                    ducted fan clips |F1| <= 0.1 F2, which is k = 0.1/ε). Where u1 <= 0, u2 = 0.
                    None (default): no such limit. ``Aircraft.u2_per_u1(ratio)`` converts.
        noise:      standard deviation of Gaussian measurement noise on the state the controller
                    reads at each sample: a number (all six states) or one per state; needs hold.
        noise_seed: seed of the noise; trajectory i of a batch uses stream i of it.
        delay:      input delay: the input computed at sample t_k is applied from t_k + delay;
                    before the first arrives, the hover input (g, 0) is applied; needs hold.
    Outcomes
        converge_tol: stop a trajectory as CONVERGED once ‖state − target‖ < converge_tol
                    (in every such distance θ counts modulo 2π: a roll-over ends at the same hover).
        diverge_bound: DIVERGED once ‖state − target‖ exceeds it (or on a non-finite state).
        settle_tol:  settling time = when ‖state − target‖ falls below this for good.

    A trajectory that fails ends with its own status; it never stops the others.
    """
    if unknown:
        import inspect

        valid = [p for p in inspect.signature(simulate).parameters if p != "unknown"]
        raise PvtolInputError(f"simulate() got unknown argument(s) {', '.join(sorted(unknown))}; "
                              f"valid: {', '.join(valid)}")
    x0 = finite_array("x0", x0, last=N_STATES)
    single = x0.ndim == 1
    X0 = np.atleast_2d(x0)
    if X0.shape[0] == 0:
        raise PvtolInputError("x0 has no rows; give at least one initial state")
    t_final = finite_float("t_final", t_final, positive=True)
    eps_arr = _per_trajectory("eps", eps)
    g_arr = _per_trajectory("gravity", gravity)
    if np.any(g_arr <= 0):
        raise PvtolInputError(f"gravity must be > 0, got {g_arr[g_arr <= 0][0]}")
    d_arr = _per_trajectory("drag", drag)
    if np.any(d_arr < 0):
        raise PvtolInputError(f"{label('drag')} must be >= 0 (a damping), got {d_arr[d_arr < 0][0]}")
    sizes = {X0.shape[0], eps_arr.size, g_arr.size, d_arr.size} - {1}
    if len(sizes) > 1:
        raise PvtolInputError(f"x0 has {X0.shape[0]} rows, eps {eps_arr.size} values, gravity {g_arr.size} and "
                              f"drag {d_arr.size}: give each either once or once per trajectory")
    n = sizes.pop() if sizes else 1
    single = single and n == 1

    ctrl = _controllers.make(controller)
    why = ctrl.domain_error(X0)  # before broadcasting: a repeated x0 is checked once
    if why:
        raise PvtolInputError(f"x0: {why}")

    method = choice("method", method, METHODS)
    tab = METHODS[method]
    rtol = finite_float("rtol", rtol, positive=True)
    atol = finite_float("atol", atol, nonnegative=True)
    if rtol < 1e-13:  # checked for 'rk4' too (which ignores it): a value that can never work is refused
        raise PvtolInputError(f"{label('rtol')} = {rtol} is below what double precision can deliver; use "
                              f"{label('rtol')} >= 1e-13")
    if tab.adaptive:
        if dt is not None:
            raise PvtolInputError(f"dt is the fixed step of method 'rk4'; method {method!r} is adaptive: "
                                  "set rtol/atol (or first_step) instead")
        dt_val = 0.0
    else:
        dt_val = finite_float("dt", DEFAULTS["rk4_dt"] if dt is None else dt, positive=True)
        if dt_val > t_final:
            raise PvtolInputError(f"{label('dt')} = {dt_val} is longer than {label('t_final')} = {t_final}")
    h0 = 0.0 if first_step is None else finite_float("first_step", first_step, positive=True)
    hold = finite_float("hold", hold, nonnegative=True)
    sigma = finite_array("noise", noise, ndim=(0, 1))
    if sigma.ndim == 1 and sigma.shape != (N_STATES,):
        raise PvtolInputError(f"noise must be a number or one standard deviation per state ({N_STATES}), "
                              f"got {sigma.size} values")
    sigma = np.broadcast_to(sigma, (N_STATES,))
    if np.any(sigma < 0):
        raise PvtolInputError(f"noise must be >= 0 (standard deviations), got {sigma}")
    delay = finite_float("delay", delay, nonnegative=True)
    if hold == 0 and (delay > 0 or np.any(sigma > 0)):
        raise PvtolInputError("noise and delay act on a sampled controller: give hold > 0 (the sampling period), "
                              "e.g. hold=0.01")
    noise_seed = whole_number("noise_seed", noise_seed)
    lo, hi = _bounds(u_min, u_max)
    ratio = -1.0 if u2_per_u1 is None else finite_float("u2_per_u1", u2_per_u1, nonnegative=True)
    conv = 0.0 if converge_tol is None else finite_float("converge_tol", converge_tol, positive=True)
    div = finite_float("diverge_bound", diverge_bound, positive=True)
    settle = finite_float("settle_tol", settle_tol, positive=True)
    max_steps = whole_number("max_steps", max_steps, least=1, most=MAX_STEPS)
    grid = _time_grid(t_eval, t_final)

    nc = ctrl.n_states
    p = ctrl.params_array()
    n_queue = _queue_length(t_final, hold, delay, max_steps)
    _check_memory(n, grid.size, N_STATES + nc, p.size, n_queue, tab.stages)
    X0 = _c(np.broadcast_to(X0, (n, N_STATES)))
    PP = _c(np.column_stack([np.broadcast_to(eps_arr, n), np.broadcast_to(g_arr, n), np.broadcast_to(d_arr, n)]))
    Y0 = _c(np.hstack([X0, ctrl.initial_states(X0)]))
    CP = _c(np.broadcast_to(p, (n, p.size)))
    XREF = _c(np.broadcast_to(ctrl.reference_state, (n, N_STATES)))
    UREF = _c(np.stack([PP[:, 1], np.zeros(n)], axis=-1))
    seeds = np.random.SeedSequence(int(noise_seed)).generate_state(n) if np.any(sigma > 0) else np.zeros(n)
    NOISE = _c(np.column_stack([seeds.astype(np.float64), np.broadcast_to(sigma, (n, N_STATES))]))

    fopts = np.zeros(K.N_FOPTS)
    fopts[[K.O_T_FINAL, K.O_RTOL, K.O_ATOL, K.O_DT, K.O_HOLD, K.O_CONV_TOL, K.O_DIV_BOUND, K.O_SETTLE_TOL,
           K.O_FIRST_STEP, K.O_DELAY, K.O_U2_PER_U1]] = [t_final, rtol, atol, dt_val, hold, conv, div, settle, h0,
                                                         delay, ratio]
    iopts = np.zeros(K.N_IOPTS, dtype=np.int64)
    iopts[[K.I_ERR_ORDER, K.I_ADAPTIVE, K.I_FSAL, K.I_MAX_STEPS, K.I_N_PLANT, K.I_DUAL_ERR, K.I_QUEUE,
           K.I_ANGLE]] = [tab.error_order or 0, tab.adaptive, tab.fsal, int(max_steps), N_STATES, tab.e3 is not None,
                          n_queue, ANGLE_STATE]

    Y_OUT = np.full((n, grid.size, N_STATES + nc), np.nan)
    U_OUT = np.full((n, grid.size, N_INPUTS), np.nan)
    METRICS = np.zeros((n, K.n_metrics(N_INPUTS, N_STATES)))
    COUNTS = np.zeros((n, 3), dtype=np.int64)
    STATUS = np.zeros(n, dtype=np.int64)
    T_END = np.zeros(n)
    # threads cost more than they give for a handful of trajectories
    parallel = ctrl.parallel_safe and n >= PARALLEL_MIN_BATCH
    run = K.entry_point(K.solve_batch_parallel if parallel else K.solve_batch_serial)
    plant_field, law = by_address(field, FIELD_SIG), by_address(ctrl.law, LAW_SIG)
    with held():  # Ctrl-C waits for the compiled call (see pvtol._interrupt)
        run(plant_field, law, *_tableau_arrays(tab), fopts, iopts, Y0, _c(grid), PP, CP, _c(lo), _c(hi), XREF, UREF,
            NOISE, Y_OUT, U_OUT, METRICS, COUNTS, STATUS, T_END)
    take_error = getattr(ctrl, "take_error", None)
    if take_error is not None and (exc := take_error()) is not None:
        raise exc

    meta = {
        "plant": {"eps": eps_arr.tolist() if eps_arr.size > 1 else float(eps_arr[0]),
                  "gravity": g_arr.tolist() if g_arr.size > 1 else float(g_arr[0]),
                  "drag": d_arr.tolist() if d_arr.size > 1 else float(d_arr[0])},
        "controller": ctrl.to_dict(),
        "method": method, "rtol": rtol, "atol": atol, "dt": dt_val or None, "first_step": h0 or None,
        "hold": hold, "u_min": lo.tolist(), "u_max": hi.tolist(), "u2_per_u1": None if ratio < 0 else ratio,
        "t_final": t_final,
        "noise": sigma.tolist(), "noise_seed": int(noise_seed), "delay": delay,
        "converge_tol": converge_tol, "diverge_bound": div, "settle_tol": settle, "max_steps": int(max_steps),
    }
    return SimulationResult.from_kernel(grid, Y_OUT, U_OUT, METRICS, COUNTS, STATUS, T_END, PP, single, meta)

