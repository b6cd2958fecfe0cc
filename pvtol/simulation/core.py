"""`simulate`: the closed loop of a controller and the PVTOL plant, one trajectory or a batch."""

from __future__ import annotations

import inspect
import math

import numpy as np

from .. import controllers as _controllers
from .._interrupt import held
from .._jit import num_threads
from .._nbtypes import FIELD_SIG, LAW_SIG, address_of
from .._validate import PvtolInputError, choice, finite_array, finite_float, label
from ..integrators import METHODS
from ..integrators import kernel as K
from ..model import ANGLE_STATE, N_STATES, field
from . import options as O
from .batch import (  # noqa: F401
    PARALLEL_FILL_BYTES,
    SMALL_REQUEST,
    TEMPLATE_BYTES,
    _c,
    _check_memory,
    _filled,
    _Plan,
    _queue_length,
    _request,
    _small_request,
    _tableau_arrays,
    make_plan,
)
from .options import DEFAULTS, MAX_STEPS, _bounds, _per_trajectory  # noqa: F401
from .options import plain_key as _plain
from .result import SimulationResult, plain_copy, result_meta

PARALLEL_MIN_BATCH = 8
#: batches of at least this many trajectories run on the lane kernel (pvtol.integrators.lanes);
#: smaller ones on the scalar kernel. Both give the same bits (tests/test_lanes.py). Why not fewer:
#: the lane kernel is faster on a batch, but its driver for a controller compiles on first use
#: (once per user and version, then cached), a compile of the same order as the scalar kernel's;
#: a batch of fewer trajectories is short on the scalar kernel, so the lanes would save less than
#: their compile costs (``python benchmarks/kernel.py`` measures the batch rates,
#: ``python benchmarks/startup.py`` the first-use compile). theorem and roa run chunks of 20,000.
LANE_MIN_BATCH = 1024


#: largest output grid output_grid builds (memory guard: 6 states + 2 inputs per point)
MAX_OUTPUT_POINTS = 10_000_000


def output_grid(t_final: float, dt_out: float, *, name: str = "dt_out") -> np.ndarray:
    """Output times 0, dt_out, 2 dt_out, …, ending exactly at t_final.

    Parameters
    ----------
    t_final : float
        The last time, > 0.
    dt_out : float
        The spacing, > 0 and <= t_final.
    name : str
        How dt_out is called in error messages (e.g. a CLI flag).

    Returns
    -------
    numpy.ndarray
        The times, a float array.

    Raises
    ------
    PvtolInputError
        For a non-positive or non-finite value, dt_out > t_final, or more than MAX_OUTPUT_POINTS
        times.
    """
    t_final = finite_float("t_final", t_final, positive=True)
    dt_out = finite_float(name, dt_out, positive=True)
    name, tf = label(name), label("t_final")
    if dt_out > t_final:
        raise PvtolInputError(f"{name} = {dt_out} is longer than {tf} = {t_final}; use {name} <= {tf}")
    ratio = t_final / dt_out * (1 - 1e-12)  # may be inf: dt_out = 1e-300
    if not ratio + 1 <= MAX_OUTPUT_POINTS:
        raise PvtolInputError(
            f"{name} = {dt_out} over {tf} = {t_final} gives {ratio + 1:.4g} output times; "
            f"at most {MAX_OUTPUT_POINTS}: use {name} >= {t_final / (MAX_OUTPUT_POINTS - 1):.3g}"
        )
    n = math.ceil(ratio)
    grid = np.arange(n + 1) * dt_out
    grid[-1] = t_final
    return grid


def _unknown(func: str, unknown: dict, valid) -> None:
    if unknown:
        raise PvtolInputError(
            f"{func}() got unknown argument(s) {', '.join(sorted(unknown))}; valid: {', '.join(valid)}"
        )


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

        sim = pvtol.Simulator("paper", t_final=20.0, plant=pvtol.Plant(eps=0.3))
        sim = pvtol.Simulator("paper", t_final=20.0, eps=0.3)      # the same, flat
        res = sim.run([2, 4, 1.0, 3, 1, 1])      # one trajectory
        res = sim.run(x0_batch)                   # (N, 6): a batch

    The options come in five groups, each a frozen object that validates itself (see each
    class for its fields): [`Plant`][pvtol.simulation.Plant] (the true aircraft),
    [`Integration`][pvtol.simulation.Integration] (method, tolerances, steps, dense output),
    [`Sampling`][pvtol.simulation.Sampling] (hold, delay, noise), [`Limits`][pvtol.simulation.Limits]
    (actuator bounds) and [`Outcomes`][pvtol.simulation.Outcomes] (output times,
    convergence, settling, divergence). Every field is also a flat keyword (``eps=0.3`` for
    ``plant=Plant(eps=0.3)``), routed to its group; a group object and one of its own flat
    keywords in the same call are refused. Every option is checked here, once; `run` checks only
    the initial states and calls the compiled kernel, which is compiled (or loaded from the
    cache) on the first run. ``pvtol.simulate(x0, t_final, **options)`` is
    ``Simulator(t_final=t_final, **options).run(x0)``, bit for bit.

    A trajectory that fails ends with its own status; it never stops the others. Each result
    owns its arrays and its ``meta`` (a copy of `meta`, made when it is first read), so changing
    one result changes no other result and not the Simulator; `meta` itself is a new copy at each
    access. What `run` needs per batch size (the per-trajectory rows, the memory decision, filled
    output arrays to copy) is made on the first run of that size.

    Parameters
    ----------
    controller : str, Controller or callable
        A name (see ``pvtol.controllers.available()``), a Controller object, or a Python
        function fn(t, state) -> (u1, u2) (slow path).
    t_final : float
        The horizon (> 0).
    plant : Plant, optional
        The true aircraft: eps, gravity, drag (default ``Plant()``: the paper's, ε = 0).
    integration : Integration, optional
        method, rtol, atol, dt, first_step, max_steps, interpolate (default ``Integration()``).
    sampling : Sampling, optional
        hold, delay, noise, noise_seed (default ``Sampling()``: continuous feedback).
    limits : Limits, optional
        u_min, u_max, u2_per_u1 (default ``Limits()``: none).
    outcomes : Outcomes, optional
        t_eval, converge_tol, settle_tol, diverge_bound (default ``Outcomes()``).
    **flat
        The groups' fields as flat keywords (``eps=0.3`` for ``plant=Plant(eps=0.3)``), each
        described in its group; listed under Other Parameters.

    Other Parameters
    ----------------
    eps, gravity, drag
        A field of [`Plant`][pvtol.simulation.Plant], as a flat keyword (described there).
    method, rtol, atol, dt, first_step, max_steps, interpolate
        A field of [`Integration`][pvtol.simulation.Integration], as a flat keyword (described there).
    hold, delay, noise, noise_seed
        A field of [`Sampling`][pvtol.simulation.Sampling], as a flat keyword (described there).
    u_min, u_max, u2_per_u1
        A field of [`Limits`][pvtol.simulation.Limits], as a flat keyword (described there).
    t_eval, converge_tol, settle_tol, diverge_bound
        A field of [`Outcomes`][pvtol.simulation.Outcomes], as a flat keyword (described there).

    Attributes
    ----------
    options : dict
        The five group objects of the runs, by group keyword (``sim.options["integration"].rtol``).
    t : numpy.ndarray
        The output times.

    Raises
    ------
    PvtolInputError
        For an unknown or invalid option, or a group object given with one of its flat
        keywords (a ValueError and a TypeError): the message names the argument and the fix.
    """

    def __init__(
        self,
        controller="paper",
        *,
        t_final: float,
        plant: O.Plant | None = None,
        integration: O.Integration | None = None,
        sampling: O.Sampling | None = None,
        limits: O.Limits | None = None,
        outcomes: O.Outcomes | None = None,
        **flat,
    ):
        t_final = finite_float("t_final", t_final, positive=True)
        groups = O.gather(
            "Simulator",
            {"plant": plant, "integration": integration, "sampling": sampling, "limits": limits, "outcomes": outcomes},
            flat,
            valid=_option_names(),
        )
        P, G, S, L, T = (groups[k] for k in ("plant", "integration", "sampling", "limits", "outcomes"))
        self._n_plant = P.n_trajectories  # trajectories the plant arrays fix (1: any)
        ctrl = _controllers.make(controller)
        method = G._method
        tab = METHODS.get(method)
        if tab is None:  # METHODS is a public dict: a name may have gone since the Integration was made
            tab = METHODS[choice("method", method, METHODS)]
        dt_val = G._dt
        if not tab.adaptive and dt_val > t_final:
            raise PvtolInputError(f"{label('dt')} = {dt_val} is longer than {label('t_final')} = {t_final}")
        grid = T.times(t_final)

        self.controller = ctrl
        self.t = grid
        self._tab = tab
        self._arrays = _tableau_arrays(tab)
        A, b, W = self._arrays[0], self._arrays[1], self._arrays[5]
        self._work_rows = A.shape[0] + b.size + 1 + W.shape[0]  # K, the side steps' Ks, F
        self._eps, self._g, self._d, self._sigma = P._eps, P._g, P._d, S._sigma
        self._noise_seed = S._seed
        self._n_queue = _queue_length(t_final, S._hold, S._delay, G._max_steps)
        self._params = ctrl.params_array()
        self._lo, self._hi = _c(L._lo), _c(L._hi)
        self._grid = _c(grid)
        fopts = np.zeros(K.N_FOPTS)
        fopts[
            [
                K.O_T_FINAL,
                K.O_RTOL,
                K.O_ATOL,
                K.O_DT,
                K.O_HOLD,
                K.O_CONV_TOL,
                K.O_DIV_BOUND,
                K.O_SETTLE_TOL,
                K.O_FIRST_STEP,
                K.O_DELAY,
                K.O_U2_PER_U1,
            ]
        ] = [t_final, G._rtol, G._atol, dt_val, S._hold, T._conv, T._div, T._settle, G._h0, S._delay, L._ratio]
        iopts = np.zeros(K.N_IOPTS, dtype=np.int64)
        iopts[
            [
                K.I_ERR_ORDER,
                K.I_ADAPTIVE,
                K.I_FSAL,
                K.I_MAX_STEPS,
                K.I_N_PLANT,
                K.I_DUAL_ERR,
                K.I_QUEUE,
                K.I_ANGLE,
                K.I_DENSE,
            ]
        ] = [
            tab.error_order or 0,
            tab.adaptive,
            tab.fsal,
            G._max_steps,
            N_STATES,
            tab.e3 is not None,
            self._n_queue,
            ANGLE_STATE,
            bool(G.interpolate),
        ]
        self._fopts, self._iopts = fopts, iopts
        self._plans: dict[int, _Plan] = {}  # per batch size (small ones): what run prepares once
        self._head = None  # the kernel's first arguments: field and law (compiled on the first run), tableau, options
        # the lane kernel (pvtol.integrators.lanes) for built-in compiled laws under continuous
        # feedback; sampled feedback (hold, noise, delay), a user's compiled law, a Python law and
        # exact steps to the outputs of an adaptive method (interpolate=False: one scalar side step
        # per output and lane) keep the scalar kernel
        self._lane_driver = None
        if S._hold == 0 and ctrl.parallel_safe and (G.interpolate or not tab.adaptive):
            from . import lanes

            self._lane_driver = lanes.driver_for(ctrl.law)
        self.options = groups
        described = {**G.to_dict(), **S.to_dict(), **L.to_dict(), "t_final": t_final, **T.to_dict()}
        self._meta = {
            "plant": P.to_dict(),
            "controller": ctrl.to_dict(),
            **{k: described.pop(k) for k in _META_ORDER},
            **described,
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
        """The rows, memory decision and output templates of n trajectories (batch.make_plan)."""
        return make_plan(self, n)

    def run(self, x0) -> SimulationResult:
        """Simulate from x0: one initial state (6,) or a batch (N, 6).

        Parameters
        ----------
        x0 : array_like
            Initial state(s) (x, y, θ, ẋ, ẏ, θ̇), shape (6,) or (N, 6).

        Returns
        -------
        SimulationResult
            A batch's arrays have a leading trajectory axis.

        Raises
        ------
        PvtolInputError
            For an x0 that is not finite, of the wrong shape, or outside the controller's domain
            (e.g. |θ| ≥ π/2 for the paper's law); an exception raised by a Python controller is
            raised again. A trajectory that fails numerically is a status, not an error.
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
            raise PvtolInputError(
                f"x0 has {n_x} rows, eps {self._eps.size} values, gravity {self._g.size} and drag "
                f"{self._d.size}: give each either once or once per trajectory"
            )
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
            head = self._head = (
                address_of(field, FIELD_SIG),
                address_of(ctrl.law, LAW_SIG),
                *self._arrays,
                self._fopts,
                self._iopts,
            )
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
                *head, *rows, NOISE, *outs
            )
        else:
            run = K.entry_point(K.solve_batch_serial)
            with held():  # a Python law runs Python code in the call: Ctrl-C waits for it
                run(*head, *rows, NOISE, *outs)
            take_error = getattr(ctrl, "take_error", None)
            if take_error is not None and (exc := take_error()) is not None:
                raise exc
        return SimulationResult._of_run(
            self.t.copy(), Y_OUT, U_OUT, METRICS, COUNTS, STATUS, T_END, PP.copy(), single, self._result_meta
        )


def _option_names() -> list[str]:
    """Simulator's keywords: controller, t_final, the group keywords, then every flat keyword
    (each a field of its group, pvtol.simulation.options.FLAT, read at each call)."""
    return ["controller", "t_final", *O.GROUPS, *O.FLAT]


SIMULATOR_OPTIONS = _option_names()
#: the keys of a Simulator's meta after plant and controller, in their order (a field added to a
#: group follows them)
_META_ORDER = (
    "method",
    "rtol",
    "atol",
    "dt",
    "first_step",
    "interpolate",
    "hold",
    "u_min",
    "u_max",
    "u2_per_u1",
    "t_final",
    "noise",
    "noise_seed",
    "delay",
    "converge_tol",
    "diverge_bound",
    "settle_tol",
    "max_steps",
)


def simulate(x0, t_final: float, **options) -> SimulationResult:
    """Simulate the PVTOL closed loop from x0 over [0, t_final]: ``Simulator(t_final=t_final,
    **options).run(x0)``.

        pvtol.simulate(x0, 20.0, plant=pvtol.Plant(eps=0.3), integration=pvtol.Integration(rtol=1e-9))
        pvtol.simulate(x0, 20.0, eps=0.3, rtol=1e-9)      # the same run, flat keywords

    To run many times with the same options, build a [`Simulator`][pvtol.simulation.Simulator] once: it
    validates and prepares once, and each run then costs little more than the integration.
    (simulate keeps the last few Simulators built from plain options, numbers, strings, short
    lists, small arrays and option groups holding those, and reuses one when the same options
    come again: the same checks passed, the same result.)

    Parameters
    ----------
    x0 : array_like
        Initial state(s) (x, y, θ, ẋ, ẏ, θ̇), shape (6,) or (N, 6).
    t_final : float
        The horizon (> 0).
    **options
        The keywords of [`Simulator`][pvtol.simulation.Simulator] other than t_final: the
        controller, the option groups and the groups' fields as flat keywords (``eps=0.3`` for
        ``plant=Plant(eps=0.3)``); listed under Other Parameters.

    Other Parameters
    ----------------
    controller : str, Controller or callable
        As in `Simulator` (default "paper").
    plant, integration, sampling, limits, outcomes
        The option group of that name (`Plant`, `Integration`, `Sampling`, `Limits`, `Outcomes`), as in
        `Simulator`.
    eps, gravity, drag
        A field of [`Plant`][pvtol.simulation.Plant], as a flat keyword (described there).
    method, rtol, atol, dt, first_step, max_steps, interpolate
        A field of [`Integration`][pvtol.simulation.Integration], as a flat keyword (described there).
    hold, delay, noise, noise_seed
        A field of [`Sampling`][pvtol.simulation.Sampling], as a flat keyword (described there).
    u_min, u_max, u2_per_u1
        A field of [`Limits`][pvtol.simulation.Limits], as a flat keyword (described there).
    t_eval, converge_tol, settle_tol, diverge_bound
        A field of [`Outcomes`][pvtol.simulation.Outcomes], as a flat keyword (described there).

    Returns
    -------
    SimulationResult
        For a batch, arrays with a leading trajectory axis.

    Raises
    ------
    PvtolInputError
        For an unknown option, an invalid value, a group object given with one of its flat
        keywords, or an initial state outside the controller's domain, naming the argument and
        the fix (a ValueError and a TypeError); a trajectory that fails numerically ends with its
        own status instead.
    """
    key = _options_key(t_final, options)
    sim = _RECENT.get(key) if key is not None else None
    if sim is None:
        names = _option_names()
        valid = ["x0", "t_final", *(o for o in names if o != "t_final")]
        _unknown("simulate", {k: v for k, v in options.items() if k not in names}, valid)
        sim = Simulator(t_final=t_final, **options)
        if key is not None:
            if len(_RECENT) >= 16:
                _RECENT.pop(next(iter(_RECENT)))
            _RECENT[key] = sim
    return sim.run(x0)


#: Simulators simulate built, by _options_key (oldest first)
_RECENT: dict = {}


def _options_key(t_final, options: dict):
    """A key for simulate's reuse of a Simulator, or None (not reusable: an array, a controller
    object or function, a group holding one, a method or controller name the registries do not
    hold as they did)."""
    k = _plain(t_final)
    if k is None:
        return None
    items = [("t_final", k)]
    method = options.get("method", DEFAULTS["method"])
    for name, value in options.items():
        k = _plain(value)
        if k is None:
            if not isinstance(value, O._Group) or (k := value.key()) is None:
                return None
            if name == "integration" and isinstance(value, O.Integration):
                method = value.method
        items.append((name, k))
    ctrl = options.get("controller", "paper")
    # a controller class or tableau registered under a used name must not find the old Simulator
    registered = (
        id(_controllers.REGISTRY.get(ctrl)) if isinstance(ctrl, str) else 0,
        id(METHODS.get(method)) if isinstance(method, str) else 0,
    )
    return tuple(sorted(items)), registered  # the names differ: sorted never compares the keys


def _signature(first) -> inspect.Signature:
    """A signature of first's parameters, the group keywords, then every flat keyword with its
    group field's default (written once, in the groups)."""
    kw = inspect.Parameter.KEYWORD_ONLY
    params = list(first)
    params += [inspect.Parameter(name, kw, default=None, annotation=cls) for name, cls in O.GROUPS.items()]
    params += [inspect.Parameter(name, kw, default=default) for name, default in O.flat_defaults().items()]
    return inspect.Signature(params)


_P = inspect.Parameter
Simulator.__signature__ = _signature(
    [_P("controller", _P.POSITIONAL_OR_KEYWORD, default="paper"), _P("t_final", _P.KEYWORD_ONLY, annotation=float)]
)
simulate.__signature__ = _signature(
    [
        _P("x0", _P.POSITIONAL_OR_KEYWORD),
        _P("t_final", _P.POSITIONAL_OR_KEYWORD, annotation=float),
        _P("controller", _P.KEYWORD_ONLY, default="paper"),
    ]
).replace(return_annotation=SimulationResult)
