"""`simulate`: the closed loop of a controller and the PVTOL plant, one trajectory or a batch."""

from __future__ import annotations

import functools
import inspect
import math
import threading

import numpy as np

from .. import controllers as _controllers
from .._interrupt import held
from .._jit import num_threads
from .._nbtypes import FIELD_SIG, LAW_SIG, address_of
from .._validate import (PvtolInputError, check_memory, choice, finite_array, finite_float, float_array, label,
                         whole_number)
from ..integrators import METHODS, kernel as K
from ..model import ANGLE_STATE, N_INPUTS, N_STATES, field
from .result import SimulationResult, plain_copy, result_meta

DEFAULTS = dict(method="dop853", rtol=1e-8, atol=1e-10, rk4_dt=1e-3, n_eval=201, diverge_bound=1e6,
                settle_tol=1e-2, max_steps=200_000)
PARALLEL_MIN_BATCH = 8
#: batches of at least this many trajectories run on the lane kernel (pvtol.integrators.lanes);
#: smaller ones on the scalar kernel. Both give the same bits (tests/test_lanes.py). Why not fewer:
#: the lane kernel is two to three times as fast on a batch, but its driver for a controller
#: compiles on first use in 20–30 s (once per user and version, then cached), against 15–35 s for
#: the scalar kernel; below ~1000 trajectories a batch takes well under 0.1 s on the scalar
#: kernel, so the lanes would save less than their compile costs. theorem and roa run chunks of
#: 20,000.
LANE_MIN_BATCH = 1024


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
    """Output times 0, dt_out, 2 dt_out, …, ending exactly at t_final.

    t_final, dt_out: positive numbers, dt_out <= t_final; name: how dt_out is called in error
    messages (e.g. a CLI flag). Returns the times as a float array. Raises PvtolInputError for a
    non-positive or non-finite value, dt_out > t_final, or more than MAX_OUTPUT_POINTS times.
    """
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
    """A, b, c, e, e3, W of a method as the kernel takes them: A and c extended by f_new and the
    continuous extension's extra stages (ButcherTableau.extended), e and e3 zero where the method
    has none, W the extension's weights (no rows without one).

    Cached per tableau object (hashed by identity), not per name: METHODS is a public dict, and
    a tableau registered under a name used before must not get the old one's coefficients."""
    zeros = np.zeros(tab.stages + 1)
    A, c = tab.extended
    W = np.zeros((0, A.shape[0])) if tab.dense is None else tab.dense
    return tuple(_c(a) for a in (A, tab.b, c, zeros if tab.e is None else tab.e,
                                 zeros if tab.e3 is None else tab.e3, W))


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


#: requests below this many bytes are not checked against the machine's memory (reading it costs
#: more than a short simulation)
SMALL_REQUEST = 2 ** 26


def _request(n: int, n_out: int, n_all: int, n_params: int, n_queue: int, n_rows: int) -> tuple[int, int, int]:
    """The elements a batch asks for: (outputs, per-trajectory rows, one thread's kernel scratch)."""
    outputs = n * n_out * (n_all + N_INPUTS)  # states and inputs at every output time
    rows = n * (n_all + n_params + 3 * N_STATES + 4 * N_INPUTS + K.n_metrics(N_INPUTS, N_STATES) + 6)
    work = (n_rows + 10) * n_all + 6 * N_INPUTS + 3 + n_params + n_queue * (1 + N_INPUTS)  # kernel.workspace_size
    return outputs, rows, work


def _small_request(n: int, n_out: int, n_all: int, n_params: int, n_queue: int, n_rows: int) -> bool:
    """Whether a batch asks for less than SMALL_REQUEST bytes (then no memory check is done):
    this depends on the sizes alone, so a Simulator decides it once per batch size."""
    outputs, rows, work = _request(n, n_out, n_all, n_params, n_queue, n_rows)
    return 8.0 * (2 * outputs + rows + 64 * work) < SMALL_REQUEST


def _check_memory(n: int, n_out: int, n_all: int, n_params: int, n_queue: int, n_rows: int) -> None:
    """Refuse a batch whose arrays would not fit in memory, before allocating any of them: the
    outputs (counted twice: results are copied on their way out), the per-trajectory rows, and
    the kernel's scratch of each thread (n_rows: its rows of stages and dense-output coefficients)."""
    if _small_request(n, n_out, n_all, n_params, n_queue, n_rows):
        return
    outputs, rows, work = _request(n, n_out, n_all, n_params, n_queue, n_rows)
    work *= max(1, num_threads())
    check_memory(f"a batch of {n} trajectories (x0) x {n_out} output times (t_eval)", 8.0 * (2 * outputs + rows + work),
                 "give fewer output times (t_eval=[t_final] keeps only the final state), simulate the batch in "
                 "parts, or lower max_steps when delay/hold is large")


#: a batch size's output arrays are copied from filled templates (kept by the Simulator) when
#: they take at most this many bytes together: a copy costs a third of np.full's time
TEMPLATE_BYTES = 2 ** 18


class _Plan:
    """What a Simulator prepares once per batch size n: the per-trajectory rows, whether the
    memory check can be skipped (it depends on the sizes alone), and, for small outputs, filled
    templates of the output arrays, copied at each run."""

    __slots__ = ("rows", "small", "outputs", "templates")

    def __init__(self, rows: tuple, small: bool, outputs: tuple, templates):
        self.rows, self.small, self.outputs, self.templates = rows, small, outputs, templates

    def fresh_outputs(self) -> tuple:
        """Y_OUT, U_OUT, METRICS, COUNTS, STATUS, T_END for one run, filled as the kernel expects."""
        if self.templates is not None:
            return tuple(a.copy() for a in self.templates)
        return tuple(_filled(shape, value, dtype) for shape, value, dtype in self.outputs)


#: an output array of at least this many bytes is filled by the kernel's threads, each a part
#: (see _filled)
PARALLEL_FILL_BYTES = 2 ** 26


def _filled(shape, value, dtype) -> np.ndarray:
    """np.full(shape, value, dtype), filled in parts along the first axis by num_threads()
    threads when it takes PARALLEL_FILL_BYTES or more (numpy's fill releases the GIL). Filling
    is the first touch of fresh memory, whose page faults are most of the cost of a large
    output: on this project's 2-core machine np.full of the 1.29 GB of a 100,000-state batch's
    201 outputs took 0.08-2.8 s in a fresh process (median 0.61 s), two threads 0.07-0.09 s
    (benchmarks/fill.py)."""
    a = np.empty(shape, dtype=dtype)
    nt = num_threads() if a.nbytes >= PARALLEL_FILL_BYTES else 1  # asked only where it matters
    if nt < 2 or a.shape[0] < nt:
        a.fill(value)
        return a
    n = a.shape[0]
    parts = [a[k * n // nt:(k + 1) * n // nt] for k in range(nt)]
    threads = [threading.Thread(target=part.fill, args=(value,), daemon=True) for part in parts[1:]]
    for t in threads:
        t.start()
    parts[0].fill(value)
    for t in threads:
        t.join()
    return a


def _unknown(func: str, unknown: dict, valid) -> None:
    if unknown:
        raise PvtolInputError(f"{func}() got unknown argument(s) {', '.join(sorted(unknown))}; "
                              f"valid: {', '.join(valid)}")


def _states(x0) -> np.ndarray:
    """x0 as a finite float array (6,) or (N, 6): the quick checks of the common cases (a float
    array, a list of six numbers), else finite_array's full check and its messages."""
    if type(x0) is np.ndarray:
        if x0.dtype == np.float64 and x0.shape == (N_STATES,) and math.isfinite(sum(x0.tolist())):
            return x0  # one state: six Python floats sum faster than numpy reduces them
        X0 = x0 if x0.dtype == np.float64 else None
    elif type(x0) in (list, tuple) and len(x0) == N_STATES and all(type(v) in (float, int) for v in x0):
        X0 = np.array(x0, dtype=np.float64)
    else:
        X0 = None
    if X0 is None or X0.ndim not in (1, 2) or X0.shape[-1] != N_STATES or not math.isfinite(X0.sum()):
        X0 = finite_array("x0", x0, last=N_STATES)
    return X0


class Simulator:
    """The PVTOL closed loop, validated and compiled once, then run from many initial states.

        sim = pvtol.Simulator("paper", t_final=20.0, eps=0.3)
        res = sim.run([2, 4, 1.0, 3, 1, 1])      # one trajectory
        res = sim.run(x0_batch)                   # (N, 6): a batch

    Every option is checked here, once; :meth:`run` checks only the initial states (finite, shape,
    inside the controller's domain) and calls the compiled kernel, which is compiled (or loaded
    from the cache) on the first run. ``pvtol.simulate(x0, t_final, **options)`` is
    ``Simulator(t_final=t_final, **options).run(x0)``, bit for bit.

    Essentials
        t_final:    horizon (> 0).
    Plant (the true aircraft; the controller keeps its own nominal model)
        eps:        ε of eq. (1), a number or one per trajectory (then a single x0 is repeated).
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
        t_eval:     output times in [0, t_final] (default 201 evenly spaced). They never alter
                    the trajectory (no step is shortened to meet them).
        interpolate: True (default): an output time inside a step is served by the method's
                    continuous extension (dop853: 7th order, 3 extra field evaluations per step
                    that holds outputs; dopri5: 4th order, none); False: by an exact Runge–Kutta
                    step from the step's start (one step per output: exact to the method's own
                    error, ~12 evaluations per output with dop853). "rk4" always steps exactly.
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

    A trajectory that fails ends with its own status; it never stops the others. Each result
    owns its arrays and its ``meta`` (a copy of :attr:`meta`, made when it is first read), so
    changing one result changes no other result and not the Simulator; :attr:`meta` itself is a
    new copy at each access. What :meth:`run` needs per batch size (the per-trajectory rows, the
    memory decision, filled output arrays to copy) is made on the first run of that size.

    Raises PvtolInputError (a ValueError and a TypeError) for an unknown or invalid option: the
    message names the argument and the fix.
    """

    def __init__(self, controller="paper", *, t_final: float, eps=0.0, method: str = DEFAULTS["method"],
                 rtol: float = DEFAULTS["rtol"], atol: float = DEFAULTS["atol"], dt: float | None = None,
                 t_eval=None, gravity=1.0, drag=0.0, hold: float = 0.0, u_min=None, u_max=None, u2_per_u1=None,
                 converge_tol: float | None = None, diverge_bound: float = DEFAULTS["diverge_bound"],
                 settle_tol: float = DEFAULTS["settle_tol"], max_steps: int = DEFAULTS["max_steps"],
                 first_step: float | None = None, noise=0.0, noise_seed: int = 0, delay: float = 0.0,
                 interpolate: bool = True, **unknown):
        _unknown("Simulator", unknown, SIMULATOR_OPTIONS)
        t_final = finite_float("t_final", t_final, positive=True)
        eps_arr = _per_trajectory("eps", eps)
        g_arr = _per_trajectory("gravity", gravity)
        if np.any(g_arr <= 0):
            raise PvtolInputError(f"gravity must be > 0, got {g_arr[g_arr <= 0][0]}")
        d_arr = _per_trajectory("drag", drag)
        if np.any(d_arr < 0):
            raise PvtolInputError(f"{label('drag')} must be >= 0 (a damping), got {d_arr[d_arr < 0][0]}")
        sizes = {eps_arr.size, g_arr.size, d_arr.size} - {1}
        if len(sizes) > 1:
            raise PvtolInputError(f"eps has {eps_arr.size} values, gravity {g_arr.size} and drag {d_arr.size}: "
                                  "give each either once or once per trajectory")
        self._n_plant = sizes.pop() if sizes else 1  # trajectories the plant arrays fix (1: any)

        ctrl = _controllers.make(controller)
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
            raise PvtolInputError("noise and delay act on a sampled controller: give hold > 0 (the sampling "
                                  "period), e.g. hold=0.01")
        noise_seed = whole_number("noise_seed", noise_seed)
        if not isinstance(interpolate, (bool, np.bool_)):
            raise PvtolInputError(f"{label('interpolate')} must be True (outputs from the method's continuous "
                                  f"extension) or False (an exact step per output), got {interpolate!r}")
        lo, hi = _bounds(u_min, u_max)
        ratio = -1.0 if u2_per_u1 is None else finite_float("u2_per_u1", u2_per_u1, nonnegative=True)
        conv = 0.0 if converge_tol is None else finite_float("converge_tol", converge_tol, positive=True)
        div = finite_float("diverge_bound", diverge_bound, positive=True)
        settle = finite_float("settle_tol", settle_tol, positive=True)
        max_steps = whole_number("max_steps", max_steps, least=1, most=MAX_STEPS)
        grid = _time_grid(t_eval, t_final)

        self.controller = ctrl
        self.t = grid
        self._tab = tab
        self._arrays = _tableau_arrays(tab)
        A, b, W = self._arrays[0], self._arrays[1], self._arrays[5]
        self._work_rows = A.shape[0] + b.size + 1 + W.shape[0]  # K, the side steps' Ks, F
        self._eps, self._g, self._d, self._sigma = eps_arr, g_arr, d_arr, sigma
        self._noise_seed = int(noise_seed)
        self._n_queue = _queue_length(t_final, hold, delay, max_steps)
        self._params = ctrl.params_array()
        self._lo, self._hi = _c(lo), _c(hi)
        self._grid = _c(grid)
        fopts = np.zeros(K.N_FOPTS)
        fopts[[K.O_T_FINAL, K.O_RTOL, K.O_ATOL, K.O_DT, K.O_HOLD, K.O_CONV_TOL, K.O_DIV_BOUND, K.O_SETTLE_TOL,
               K.O_FIRST_STEP, K.O_DELAY, K.O_U2_PER_U1]] = [t_final, rtol, atol, dt_val, hold, conv, div, settle,
                                                             h0, delay, ratio]
        iopts = np.zeros(K.N_IOPTS, dtype=np.int64)
        iopts[[K.I_ERR_ORDER, K.I_ADAPTIVE, K.I_FSAL, K.I_MAX_STEPS, K.I_N_PLANT, K.I_DUAL_ERR, K.I_QUEUE,
               K.I_ANGLE, K.I_DENSE]] = [tab.error_order or 0, tab.adaptive, tab.fsal, int(max_steps), N_STATES,
                                        tab.e3 is not None, self._n_queue, ANGLE_STATE, bool(interpolate)]
        self._fopts, self._iopts = fopts, iopts
        self._plans: dict[int, _Plan] = {}  # per batch size (small ones): what run prepares once
        self._head = None  # the kernel's first arguments: field and law (compiled on the first run), tableau, options
        # the lane kernel (pvtol.integrators.lanes) for built-in compiled laws under continuous
        # feedback; sampled feedback (hold, noise, delay), a user's compiled law, a Python law and
        # exact steps to the outputs of an adaptive method (interpolate=False: one scalar side step
        # per output and lane, measured 0.6x the scalar kernel) keep the scalar kernel
        self._lane_driver = None
        if hold == 0 and ctrl.parallel_safe and (interpolate or not tab.adaptive):
            from . import lanes

            self._lane_driver = lanes.driver_for(ctrl.law)
        self._meta = {
            "plant": {"eps": eps_arr.tolist() if eps_arr.size > 1 else float(eps_arr[0]),
                      "gravity": g_arr.tolist() if g_arr.size > 1 else float(g_arr[0]),
                      "drag": d_arr.tolist() if d_arr.size > 1 else float(d_arr[0])},
            "controller": ctrl.to_dict(),
            "method": method, "rtol": rtol, "atol": atol, "dt": dt_val or None, "first_step": h0 or None,
            "interpolate": bool(interpolate),
            "hold": hold, "u_min": lo.tolist(), "u_max": hi.tolist(), "u2_per_u1": None if ratio < 0 else ratio,
            "t_final": t_final,
            "noise": sigma.tolist(), "noise_seed": int(noise_seed), "delay": delay,
            "converge_tol": converge_tol, "diverge_bound": div, "settle_tol": settle, "max_steps": int(max_steps),
        }

        # what every result's meta holds (each result copies it when its meta is first read)
        self._result_meta = result_meta(self._meta)

    @property
    def meta(self) -> dict:
        """The description of the runs (plant, controller, method, tolerances, blocks, outcomes)
        as plain data: a new copy at each access, so that changing it changes neither this
        Simulator nor its results (each result's ``meta`` holds it, with the version and the
        state and input names)."""
        return plain_copy(self._meta)

    def _plan(self, n: int) -> _Plan:
        """PP, CP, XREF, UREF, NOISE for n trajectories (read-only for the kernel), the memory
        decision and the output templates: built once per n (kept for small batches only)."""
        ctrl = self.controller
        PP = _c(np.column_stack([np.broadcast_to(self._eps, n), np.broadcast_to(self._g, n),
                                 np.broadcast_to(self._d, n)]))
        CP = _c(np.broadcast_to(self._params, (n, self._params.size)))
        XREF = _c(np.broadcast_to(ctrl.reference_state, (n, N_STATES)))
        UREF = _c(np.stack([PP[:, 1], np.zeros(n)], axis=-1))
        seeds = (np.random.SeedSequence(self._noise_seed).generate_state(n) if np.any(self._sigma > 0)
                 else np.zeros(n))
        NOISE = _c(np.column_stack([seeds.astype(np.float64), np.broadcast_to(self._sigma, (n, N_STATES))]))
        for a in (PP, CP, XREF, UREF, NOISE):
            a.setflags(write=False)
        n_all, M = N_STATES + ctrl.n_states, self._grid.size
        small = _small_request(n, M, n_all, self._params.size, self._n_queue, self._work_rows)
        # (shape, fill, dtype) of Y_OUT, U_OUT, METRICS, COUNTS, STATUS, T_END
        outputs = (((n, M, n_all), np.nan, np.float64), ((n, M, N_INPUTS), np.nan, np.float64),
                   ((n, K.n_metrics(N_INPUTS, N_STATES)), 0, np.float64), ((n, 3), 0, np.int64), ((n,), 0, np.int64),
                   ((n,), 0, np.float64))
        plan = _Plan((PP, CP, XREF, UREF, NOISE), small, outputs, None)
        if sum(8 * math.prod(shape) for shape, _, _ in outputs) <= TEMPLATE_BYTES:
            plan.templates = plan.fresh_outputs()
        if n <= 4096:  # kept for small batches only (a large one is built in a fraction of its run)
            if len(self._plans) > 8:
                self._plans.clear()
            self._plans[n] = plan
        return plan

    def run(self, x0) -> SimulationResult:
        """Simulate from x0: one initial state (6,) or a batch (N, 6).

        Returns a :class:`SimulationResult` (a batch's arrays have a leading trajectory axis).
        Raises PvtolInputError for an x0 that is not finite, of the wrong shape, or outside the
        controller's domain (e.g. |θ| ≥ π/2 for the paper's law); an exception raised by a Python
        controller is raised again. A trajectory that fails numerically is a status, not an error.
        """
        X0 = _states(x0)
        single = X0.ndim == 1
        if single:
            X0 = X0[None, :]
        n_x = X0.shape[0]
        if n_x == 0:
            raise PvtolInputError("x0 has no rows; give at least one initial state")
        n_plant = self._n_plant
        if n_x != 1 and n_plant != 1 and n_x != n_plant:
            raise PvtolInputError(f"x0 has {n_x} rows, eps {self._eps.size} values, gravity {self._g.size} and drag "
                                  f"{self._d.size}: give each either once or once per trajectory")
        n = n_x if n_x >= n_plant else n_plant
        single = single and n == 1
        ctrl = self.controller
        why = ctrl.domain_error(X0)  # before broadcasting: a repeated x0 is checked once
        if why:
            raise PvtolInputError(f"x0: {why}")
        nc = ctrl.n_states
        plan = self._plans.get(n)
        if plan is None or not plan.small:  # checked before any array of the batch is made
            _check_memory(n, self._grid.size, N_STATES + nc, self._params.size, self._n_queue, self._work_rows)
            if plan is None:
                plan = self._plan(n)
        if n_x != n:
            X0 = np.broadcast_to(X0, (n, N_STATES))
        Y0 = _c(np.hstack([X0, ctrl.initial_states(X0)]) if nc else X0)
        PP, CP, XREF, UREF, NOISE = plan.rows
        outs = plan.fresh_outputs()
        Y_OUT, U_OUT, METRICS, COUNTS, STATUS, T_END = outs
        rows = (Y0, self._grid, PP, CP, self._lo, self._hi, XREF, UREF)  # the kernels' arguments after head
        head = self._head
        if head is None:
            head = self._head = (address_of(field, FIELD_SIG), address_of(ctrl.law, LAW_SIG), *self._arrays,
                                 self._fopts, self._iopts)
        if self._lane_driver is not None and n >= LANE_MIN_BATCH:
            # no Python code runs in this call: a Ctrl-C is raised when it returns (see below)
            from . import lanes

            lanes.run(self._lane_driver, (*head, *rows, *outs), n)
        elif ctrl.parallel_safe:
            # threads cost more than they give for a handful of trajectories. No Python code runs in
            # this call (integers and arrays are unboxed in C; see pvtol.integrators.kernel), so a
            # Ctrl-C during it is raised when it returns, as held() would, without held()'s two
            # signal.signal calls.
            self._iopts[K.I_THREADS] = num_threads()  # as the calling thread has it now
            K.entry_point(K.solve_batch_parallel if n >= PARALLEL_MIN_BATCH else K.solve_batch_serial)(
                *head, *rows, NOISE, *outs)
        else:
            run = K.entry_point(K.solve_batch_serial)
            with held():  # a Python law runs Python code in the call: Ctrl-C waits for it
                run(*head, *rows, NOISE, *outs)
            take_error = getattr(ctrl, "take_error", None)
            if take_error is not None and (exc := take_error()) is not None:
                raise exc
        return SimulationResult._of_run(self.t.copy(), Y_OUT, U_OUT, METRICS, COUNTS, STATUS, T_END, PP.copy(), single,
                                        self._result_meta)


SIMULATOR_OPTIONS = [p for p in inspect.signature(Simulator).parameters if p != "unknown"]


def simulate(x0, t_final: float, **options) -> SimulationResult:
    """Simulate the PVTOL closed loop from x0 over [0, t_final]: ``Simulator(t_final=t_final,
    **options).run(x0)`` (see :class:`Simulator` for every option).

        x0:         initial state(s) (x, y, θ, ẋ, ẏ, θ̇), shape (6,) or (N, 6).
        t_final:    horizon (> 0).

        options:    the keyword options of :class:`Simulator`, described there: controller,
                    eps, method, rtol, atol, dt, t_eval, gravity, drag, hold, u_min, u_max,
                    u2_per_u1, converge_tol, diverge_bound, settle_tol, max_steps, first_step,
                    noise, noise_seed, delay, interpolate.

    Returns a :class:`SimulationResult` (for a batch, arrays with a leading trajectory axis).
    Raises PvtolInputError (a ValueError and a TypeError) for an unknown option, an invalid value
    or an initial state outside the controller's domain, naming the argument and the fix; a
    trajectory that fails numerically ends with its own status instead.

    To run many times with the same options, build a :class:`Simulator` once: it validates and
    prepares once, and each run then costs little more than the integration. (simulate keeps
    the last few Simulators built from plain options, numbers, strings, short lists and small
    arrays, and reuses one when the same options come again: the same checks passed, the same
    result.)
    """
    key = _options_key(t_final, options)
    sim = _RECENT.get(key) if key is not None else None
    if sim is None:
        valid = ["x0", "t_final", *SIMULATOR_OPTIONS]
        _unknown("simulate", {k: v for k, v in options.items() if k not in SIMULATOR_OPTIONS}, valid)
        sim = Simulator(t_final=t_final, **options)
        if key is not None:
            if len(_RECENT) >= 16:
                _RECENT.pop(next(iter(_RECENT)))
            _RECENT[key] = sim
    return sim.run(x0)


#: Simulators simulate built, by _options_key (oldest first)
_RECENT: dict = {}
_PLAIN = (float, int, bool, str, type(None))


def _plain(value):
    """value as a hashable key that tells apart everything validation tells apart (the type with
    the value: 1, 1.0 and True are three keys), or None where it cannot (arrays, objects)."""
    if type(value) in _PLAIN:
        return type(value), value
    if type(value) in (list, tuple) and len(value) <= 8 and all(type(v) in _PLAIN for v in value):
        return type(value), tuple((type(v), v) for v in value)
    if type(value) is np.ndarray and value.dtype.kind in "fi" and value.size <= 1024:  # e.g. a t_eval grid
        return np.ndarray, value.dtype.str, value.shape, value.tobytes()
    return None


def _options_key(t_final, options: dict):
    """A key for simulate's reuse of a Simulator, or None (not reusable: an array, a controller
    object or function, a method or controller name the registries do not hold as they did)."""
    k = _plain(t_final)
    if k is None:
        return None
    items = [("t_final", k)]
    for name, value in options.items():
        k = _plain(value)
        if k is None:
            return None
        items.append((name, k))
    ctrl = options.get("controller", "paper")
    method = options.get("method", DEFAULTS["method"])
    # a controller class or tableau registered under a used name must not find the old Simulator
    registered = (id(_controllers.REGISTRY.get(ctrl)) if isinstance(ctrl, str) else 0,
                  id(METHODS.get(method)) if isinstance(method, str) else 0)
    return tuple(sorted(items)), registered


def _simulate_signature() -> inspect.Signature:
    """simulate's documented signature: x0, t_final, then Simulator's options (written once)."""
    params = [inspect.Parameter("x0", inspect.Parameter.POSITIONAL_OR_KEYWORD),
              inspect.Parameter("t_final", inspect.Parameter.POSITIONAL_OR_KEYWORD, annotation=float)]
    params += [p for name, p in inspect.signature(Simulator).parameters.items() if name not in ("t_final", "unknown")]
    return inspect.Signature(params, return_annotation=SimulationResult)


simulate.__signature__ = _simulate_signature()
