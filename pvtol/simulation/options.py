"""The simulator's options as values: five small frozen groups that validate themselves.

    plant = pvtol.Plant(eps=0.3)                        # the true aircraft
    integration = pvtol.Integration(method="dopri5", rtol=1e-9)
    res = pvtol.simulate(x0, 20.0, plant=plant, integration=integration)
    res = pvtol.simulate(x0, 20.0, eps=0.3, method="dopri5", rtol=1e-9)   # the same run, flat

Each group is a frozen dataclass whose ``__post_init__`` checks its fields (a `PvtolInputError`
naming the argument and the fix) and whose ``to_dict()`` is what a result's ``meta`` records.
The flat keywords of `simulate`, `Simulator` and the analyses are the groups' field names, routed
to their group by `FLAT` (made from the dataclass fields): a field added to a group is a keyword
of every entry point, and a flag of every command that takes the group (each field's metadata
gives its flag, help text and value type, see `pvtol.cli._common`).
"""

from __future__ import annotations

import functools
from dataclasses import MISSING, dataclass, field, fields

import numpy as np

from .._validate import PvtolInputError, choice, finite_array, finite_float, float_array, label, whole_number
from ..model import N_INPUTS, N_STATES

DEFAULTS = dict(
    method="dop853",
    rtol=1e-8,
    atol=1e-10,
    rk4_dt=1e-3,
    n_eval=201,
    diverge_bound=1e6,
    settle_tol=1e-2,
    max_steps=200_000,
)
#: largest max_steps (more is no limit at all: a trajectory would run for days)
MAX_STEPS = 10**15

_NO_BOUNDS = (np.full(N_INPUTS, -np.inf), np.full(N_INPUTS, np.inf))


def option(default, *, help: str, type: str | None = None, flag: str | None = None, metavar: str | None = None):
    """A group's field with what the command line needs to offer it as a flag.

    Parameters
    ----------
    default
        The field's default.
    help : str
        The flag's help text (argparse's ``%(default)s`` may be used).
    type : str, optional
        The kind of value, a name of ``pvtol.cli._common.FIELD_TYPES`` ("positive", "nonnegative",
        "finite", "bounds", "noise", "seed", "positive_int", "method", "exact" for the inverted
        switch of ``interpolate``); None: the field is not a flag (its commands give it their own way).
    flag : str, optional
        The flag (default: ``--`` and the name with ``-`` for ``_``).
    metavar : str, optional
        The flag's value name in the help.

    Returns
    -------
    dataclasses.Field
        The field, its metadata holding the above.

    Does not raise: the metadata is read by the command line.
    """
    return field(default=default, metadata={"help": help, "type": type, "flag": flag, "metavar": metavar})


def _per_trajectory(name: str, value) -> np.ndarray:
    """A number or a 1-D array of numbers, as a 1-D array."""
    arr = np.atleast_1d(finite_array(name, value, ndim=(0, 1)))
    if arr.size == 0:
        raise PvtolInputError(f"{name} is empty; give a number, or one per trajectory")
    return arr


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


_PLAIN = (float, int, bool, str, type(None))


def plain_key(value):
    """value as a hashable key that tells apart everything validation tells apart (the type with
    the value: 1, 1.0 and True are three keys), or None where it cannot (arrays, objects)."""
    if type(value) in _PLAIN:
        return type(value), value
    if type(value) in (list, tuple) and len(value) <= 8 and all(type(v) in _PLAIN for v in value):
        return type(value), tuple((type(v), v) for v in value)
    if type(value) is np.ndarray and value.dtype.kind in "fi" and value.size <= 1024:  # e.g. a t_eval grid
        return np.ndarray, value.dtype.str, value.shape, value.tobytes()
    return None


def _scalar_or_list(a: np.ndarray):
    return a.tolist() if a.size > 1 else float(a[0])


class _Group:
    """What every option group shares: equality and hashing on its fields' plain values, the
    fields as given, and the group's name (``Plant`` -> "plant")."""

    __slots__ = ()
    #: the keyword that takes the group (simulate(..., plant=Plant(...)))
    group: str = ""

    def key(self):
        """A hashable key of the fields as given (type and value), or None when a field holds an
        array or object that has none (then the group is compared by identity)."""
        items = []
        for f in fields(self):
            k = plain_key(getattr(self, f.name))
            if k is None:
                return None
            items.append((f.name, k))
        return type(self), tuple(items)

    def __eq__(self, other):
        if self is other:
            return True
        if type(other) is not type(self):
            return NotImplemented
        a, b = self.key(), other.key()
        return a is not None and a == b

    def __hash__(self):
        k = self.key()
        if k is None:
            raise TypeError(
                f"unhashable {type(self).__name__}: a field holds an array or object (give numbers, "
                "strings or short lists to make it hashable)"
            )
        return hash(k)

    def given(self) -> dict:
        """The fields that differ from their defaults, as given (for an analysis's settings)."""
        out = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.default is MISSING or plain_key(v) != plain_key(f.default):
                out[f.name] = v
        return out

    def _set(self, **values) -> None:
        """Keep the validated values (private attributes, not fields)."""
        for k, v in values.items():
            object.__setattr__(self, k, v)


@dataclass(frozen=True, eq=False)
class Plant(_Group):
    """The true aircraft the controller flies (the controller keeps its own nominal model).

    Parameters
    ----------
    eps : float or array_like
        ε of eq. (1) of the paper, a number or one per trajectory (then a single x0 is repeated).
    gravity : float or array_like
        g > 0, a number or one per trajectory (the paper: 1).
    drag : float or array_like
        Linear drag d >= 0 (ẍ gets −d ẋ, ÿ gets −d ẏ), a number or one per trajectory; 0 (the
        default) is the paper's model. For a real aircraft use `Plant.from_aircraft`.

    Raises
    ------
    PvtolInputError
        For a value that is not finite, gravity <= 0, drag < 0, or per-trajectory values of
        different lengths.
    """

    eps: object = option(0.0, type="finite", metavar="E", help="the plant's eps (default: %(default)s)")
    gravity: object = option(
        1.0,
        type="positive",
        metavar="G",
        help="the plant's gravity g; the controller keeps its nominal g = 1 (default: %(default)s)",
    )
    drag: object = option(
        0.0,
        type="nonnegative",
        metavar="D",
        help="the plant's linear drag d: x'' gets -d x', y'' gets -d y' (default: %(default)s, the paper's model)",
    )
    group = "plant"

    def __post_init__(self):
        eps_arr = _per_trajectory("eps", self.eps)
        g_arr = _per_trajectory("gravity", self.gravity)
        if np.any(g_arr <= 0):
            raise PvtolInputError(f"gravity must be > 0, got {g_arr[g_arr <= 0][0]}")
        d_arr = _per_trajectory("drag", self.drag)
        if np.any(d_arr < 0):
            raise PvtolInputError(f"{label('drag')} must be >= 0 (a damping), got {d_arr[d_arr < 0][0]}")
        sizes = {eps_arr.size, g_arr.size, d_arr.size} - {1}
        if len(sizes) > 1:
            raise PvtolInputError(
                f"eps has {eps_arr.size} values, gravity {g_arr.size} and drag {d_arr.size}: "
                "give each either once or once per trajectory"
            )
        self._set(_eps=eps_arr, _g=g_arr, _d=d_arr, _n=sizes.pop() if sizes else 1)

    @classmethod
    def from_aircraft(cls, aircraft) -> Plant:
        """The plant of a physical aircraft (its ε, gravity and drag in normalized units).

        Parameters
        ----------
        aircraft : pvtol.Aircraft
            The aircraft.

        Returns
        -------
        Plant
            ``Plant(**aircraft.plant_kwargs())``.

        Raises
        ------
        PvtolInputError
            For an object that is not an `Aircraft`.
        """
        from ..model.aircraft import Aircraft

        if not isinstance(aircraft, Aircraft):
            raise PvtolInputError(f"aircraft must be a pvtol.Aircraft, got {type(aircraft).__name__}")
        return cls(**aircraft.plant_kwargs())

    @property
    def n_trajectories(self) -> int:
        """How many trajectories the per-trajectory values fix (1: any number)."""
        return self._n

    def to_dict(self) -> dict:
        """eps, gravity and drag as plain data (a list where given per trajectory), as ``meta["plant"]``."""
        return {
            "eps": _scalar_or_list(self._eps),
            "gravity": _scalar_or_list(self._g),
            "drag": _scalar_or_list(self._d),
        }


@dataclass(frozen=True, eq=False)
class Integration(_Group):
    """How the closed loop is integrated: the method, its tolerances and steps, dense output.

    Parameters
    ----------
    method : str
        "dop853" (default), "dopri5" (adaptive) or "rk4" (fixed step ``dt``), or another name of
        ``pvtol.integrators.METHODS`` (any case; scipy's "RK45" and "DOP853" are aliases).
    rtol, atol : float
        Error tolerances of the adaptive methods, per trajectory and step (rtol >= 1e-13).
    dt : float, optional
        The step of "rk4" (default 1e-3); refused for an adaptive method.
    first_step : float, optional
        Initial step of the adaptive methods (default: chosen automatically).
    max_steps : int
        Attempted steps per trajectory before status STEP_LIMIT.
    interpolate : bool
        True (default): an output time inside a step is served by the method's continuous
        extension (dop853: 7th order, 3 extra field evaluations per step that holds outputs;
        dopri5: 4th order, none); False: by an exact Runge–Kutta step from the step's start (one
        step per output: exact to the method's own error). "rk4" always steps exactly.

    Raises
    ------
    PvtolInputError
        For an unknown method, a tolerance or step that is not a positive number, dt with an
        adaptive method, or an interpolate that is not a bool.
    """

    method: str = option(
        DEFAULTS["method"],
        type="method",
        metavar="NAME",
        help="integrator: {methods}, in any case; scipy's RK45 (= dopri5) and DOP853 are accepted "
        "(default: %(default)s)",
    )
    rtol: float = option(
        DEFAULTS["rtol"],
        type="positive",
        metavar="R",
        help="relative tolerance, adaptive methods (default: %(default)s)",
    )
    atol: float = option(
        DEFAULTS["atol"],
        type="nonnegative",
        metavar="A",
        help="absolute tolerance, adaptive methods (default: %(default)s)",
    )
    dt: float | None = option(
        None, type="positive", metavar="H", help=f"fixed step of rk4 (default: {DEFAULTS['rk4_dt']})"
    )
    first_step: float | None = option(
        None, type="positive", metavar="H", help="initial step of the adaptive methods (default: chosen automatically)"
    )
    max_steps: int = option(
        DEFAULTS["max_steps"],
        type="positive_int",
        metavar="N",
        help="attempted steps before the run stops with status step_limit (default: %(default)s)",
    )
    interpolate: bool = option(
        True,
        type="exact",
        flag="--exact-outputs",
        help="reach each output time by an exact step instead of the method's continuous "
        "extension (slower; the outputs then carry only the step's error)",
    )
    group = "integration"

    def __post_init__(self):
        from ..integrators import METHODS

        method = choice("method", self.method, METHODS)
        tab = METHODS[method]
        rtol = finite_float("rtol", self.rtol, positive=True)
        atol = finite_float("atol", self.atol, nonnegative=True)
        if rtol < 1e-13:  # checked for 'rk4' too (which ignores it): a value that can never work is refused
            raise PvtolInputError(
                f"{label('rtol')} = {rtol} is below what double precision can deliver; use {label('rtol')} >= 1e-13"
            )
        if tab.adaptive:
            if self.dt is not None:
                raise PvtolInputError(
                    f"dt is the fixed step of method 'rk4'; method {method!r} is adaptive: "
                    "set rtol/atol (or first_step) instead"
                )
            dt = 0.0
        else:
            dt = finite_float("dt", DEFAULTS["rk4_dt"] if self.dt is None else self.dt, positive=True)
        h0 = 0.0 if self.first_step is None else finite_float("first_step", self.first_step, positive=True)
        if not isinstance(self.interpolate, (bool, np.bool_)):
            raise PvtolInputError(
                f"{label('interpolate')} must be True (outputs from the method's continuous "
                f"extension) or False (an exact step per output), got {self.interpolate!r}"
            )
        max_steps = whole_number("max_steps", self.max_steps, least=1, most=MAX_STEPS)
        self._set(_method=method, _rtol=rtol, _atol=atol, _dt=dt, _h0=h0, _max_steps=int(max_steps))

    def to_dict(self) -> dict:
        """The method's resolved name, tolerances, steps and interpolate, as a result's ``meta`` has them."""
        return {
            "method": self._method,
            "rtol": self._rtol,
            "atol": self._atol,
            "dt": self._dt or None,
            "first_step": self._h0 or None,
            "interpolate": bool(self.interpolate),
            "max_steps": self._max_steps,
        }


@dataclass(frozen=True, eq=False)
class Sampling(_Group):
    """Sampled-data feedback: sample-and-hold, input delay and measurement noise.

    Parameters
    ----------
    hold : float
        Sample-and-hold period (0: continuous feedback); the first sample is taken at t = 0.
    delay : float
        Input delay: the input computed at sample t_k is applied from t_k + delay; before the
        first arrives, the hover input (g, 0) is applied. Needs hold > 0.
    noise : float or array_like
        Standard deviation of Gaussian measurement noise on the state the controller reads at
        each sample: a number (all six states) or one per state. Needs hold > 0.
    noise_seed : int
        Seed of the noise; trajectory i of a batch uses stream i of it.

    Raises
    ------
    PvtolInputError
        For a negative or non-finite value, noise of the wrong length, or delay or noise
        without hold.
    """

    hold: float = option(
        0.0,
        type="nonnegative",
        metavar="H",
        help="sample-and-hold period (zero-order hold, first sample at t = 0); 0: continuous "
        "feedback (default: %(default)s)",
    )
    delay: float = option(
        0.0,
        type="nonnegative",
        metavar="TAU",
        help="input delay: the input computed at sample t_k is applied from t_k + TAU, the hover "
        "input before the first arrives; needs --hold (default: %(default)s)",
    )
    noise: object = option(
        0.0,
        type="noise",
        metavar="SIGMA[,...]",
        help="standard deviation of Gaussian noise on the state the controller reads at each "
        "sample: one number for all six states or six; needs --hold (default: 0)",
    )
    noise_seed: int = option(0, type="seed", metavar="N", help="seed of the noise (default: %(default)s)")
    group = "sampling"

    def __post_init__(self):
        hold = finite_float("hold", self.hold, nonnegative=True)
        sigma = finite_array("noise", self.noise, ndim=(0, 1))
        if sigma.ndim == 1 and sigma.shape != (N_STATES,):
            raise PvtolInputError(
                f"noise must be a number or one standard deviation per state ({N_STATES}), got {sigma.size} values"
            )
        sigma = np.broadcast_to(sigma, (N_STATES,))
        if np.any(sigma < 0):
            raise PvtolInputError(f"noise must be >= 0 (standard deviations), got {sigma}")
        delay = finite_float("delay", self.delay, nonnegative=True)
        if hold == 0 and (delay > 0 or np.any(sigma > 0)):
            raise PvtolInputError(
                "noise and delay act on a sampled controller: give hold > 0 (the sampling period), e.g. hold=0.01"
            )
        seed = whole_number("noise_seed", self.noise_seed)
        self._set(_hold=hold, _sigma=sigma, _delay=delay, _seed=int(seed))

    def to_dict(self) -> dict:
        """hold, delay, noise (six standard deviations) and noise_seed, as a result's ``meta`` has them."""
        return {"hold": self._hold, "noise": self._sigma.tolist(), "noise_seed": self._seed, "delay": self._delay}


@dataclass(frozen=True, eq=False)
class Limits(_Group):
    """Actuator limits, applied by the simulator to the controller's output.

    Parameters
    ----------
    u_min, u_max : array_like, optional
        Bounds on (u1, u2) (±inf: none on that input); default: none.
    u2_per_u1 : float, optional
        k >= 0: |u2| <= k·u1, applied after u_min/u_max (the rolling moment comes from a lateral
        force that is a fraction of the thrust; python-control's ducted fan clips |F1| <= 0.1 F2,
        which is k = 0.1/ε). Where u1 <= 0, u2 = 0. None (default): no such limit;
        ``Aircraft.u2_per_u1(ratio)`` converts a force ratio.

    Raises
    ------
    PvtolInputError
        For bounds that are not two numbers each, u_min not below u_max, or a negative u2_per_u1.
    """

    u_min: object = option(
        None,
        type="bounds",
        metavar="U1,U2",
        help="lower bounds on (u1, u2), applied to the controller's output, e.g. 0,-inf for "
        "thrust >= 0 (default: none)",
    )
    u_max: object = option(
        None, type="bounds", metavar="U1,U2", help="upper bounds on (u1, u2), e.g. 4,inf (default: none)"
    )
    u2_per_u1: float | None = option(
        None,
        type="nonnegative",
        metavar="K",
        help="limit the rolling moment by the thrust: |u2| <= K u1, applied after the "
        "controller (u2 = 0 where u1 <= 0) (default: no limit)",
    )
    group = "limits"

    def __post_init__(self):
        lo, hi = _bounds(self.u_min, self.u_max)
        ratio = -1.0 if self.u2_per_u1 is None else finite_float("u2_per_u1", self.u2_per_u1, nonnegative=True)
        self._set(_lo=lo, _hi=hi, _ratio=ratio)

    def to_dict(self) -> dict:
        """u_min, u_max (±inf where none) and u2_per_u1 (None: none), as a result's ``meta`` has them."""
        return {
            "u_min": self._lo.tolist(),
            "u_max": self._hi.tolist(),
            "u2_per_u1": None if self._ratio < 0 else self._ratio,
        }


@dataclass(frozen=True, eq=False)
class Outcomes(_Group):
    """What is recorded and when a trajectory ends: output times, convergence, settling, divergence.

    Parameters
    ----------
    t_eval : array_like, optional
        Output times, strictly increasing, in [0, t_final] (default: 201 evenly spaced). They
        never alter the trajectory (no step is shortened to meet them).
    converge_tol : float, optional
        Stop a trajectory as CONVERGED once ‖state − target‖ < converge_tol (θ counts modulo 2π
        in every such distance: a roll-over ends at the same hover); None (default): no early stop.
    settle_tol : float
        Settling time = when ‖state − target‖ falls below this for good.
    diverge_bound : float
        DIVERGED once ‖state − target‖ exceeds it (or on a non-finite state).

    Raises
    ------
    PvtolInputError
        For output times that are empty, not finite or not increasing, or a tolerance or bound
        that is not a positive number.
    """

    t_eval: object = option(None, help="output times")  # no flag: the commands give an output spacing (--dt-out)
    converge_tol: float | None = option(
        None,
        type="positive",
        metavar="TOL",
        help="stop early with status converged once |state - target| < TOL, normalized units (default: no early stop)",
    )
    settle_tol: float = option(
        DEFAULTS["settle_tol"],
        type="positive",
        metavar="TOL",
        help="settling time: when |state - target| fell below TOL for good, normalized units (default: %(default)s)",
    )
    diverge_bound: float = option(
        DEFAULTS["diverge_bound"],
        type="positive",
        metavar="B",
        help="status diverged once |state - target| > B, normalized units (default: %(default)g)",
    )
    group = "outcomes"

    def __post_init__(self):
        grid = None
        if self.t_eval is not None:
            grid = finite_array("t_eval", self.t_eval, ndim=(1,))
            if grid.size == 0:
                raise PvtolInputError("t_eval is empty; give at least one output time in [0, t_final]")
            if grid[0] < 0:
                raise PvtolInputError(
                    f"t_eval must lie in [0, t_final], got [{grid[0]}, {grid[-1]}]: output times "
                    "start at t = 0 or later"
                )
            if np.any(np.diff(grid) <= 0):
                raise PvtolInputError("t_eval must be strictly increasing")
        conv = 0.0 if self.converge_tol is None else finite_float("converge_tol", self.converge_tol, positive=True)
        div = finite_float("diverge_bound", self.diverge_bound, positive=True)
        settle = finite_float("settle_tol", self.settle_tol, positive=True)
        self._set(_grid=grid, _conv=conv, _div=div, _settle=settle)

    def times(self, t_final: float) -> np.ndarray:
        """The output times for horizon t_final (a new array).

        Parameters
        ----------
        t_final : float
            The horizon (already validated, > 0).

        Returns
        -------
        numpy.ndarray
            t_eval, or 201 evenly spaced times in [0, t_final] without it.

        Raises
        ------
        PvtolInputError
            For output times beyond t_final.
        """
        grid = self._grid
        if grid is None:
            return np.linspace(0.0, t_final, DEFAULTS["n_eval"])
        if grid[-1] > t_final * (1 + 1e-12):
            raise PvtolInputError(f"t_eval must lie in [0, t_final] = [0, {t_final}], got [{grid[0]}, {grid[-1]}]")
        return np.minimum(grid, t_final)

    def to_dict(self) -> dict:
        """converge_tol (as given), diverge_bound and settle_tol, as a result's ``meta`` has them (the
        output times are the result's ``t``)."""
        return {"converge_tol": self.converge_tol, "diverge_bound": self._div, "settle_tol": self._settle}


#: the groups by the keyword that takes them
GROUPS = {cls.group: cls for cls in (Plant, Integration, Sampling, Limits, Outcomes)}
#: each flat keyword (a group's field) -> the keyword of its group
FLAT = {f.name: name for name, cls in GROUPS.items() for f in fields(cls)}


def flat_defaults() -> dict:
    """Every flat keyword with its default (for signatures)."""
    return {f.name: f.default for cls in GROUPS.values() for f in fields(cls)}


def unknown_error(func: str, unknown, valid) -> None:
    """Raise the PvtolInputError of unknown keyword arguments (listing the valid ones), if any."""
    if unknown:
        raise PvtolInputError(
            f"{func}() got unknown argument(s) {', '.join(sorted(unknown))}; valid: {', '.join(valid)}"
        )


def gather(func: str, groups: dict, flat: dict, *, defaults: dict | None = None, valid=None) -> dict:
    """The five groups of one call: each group object given, or one made from its flat keywords.

    Parameters
    ----------
    func : str
        The entry point's name, for messages.
    groups : dict
        Group keyword -> a group object or None (``{"plant": Plant(eps=0.3), "integration": None}``).
    flat : dict
        Flat keywords (group fields) -> values.
    defaults : dict, optional
        The entry point's own defaults of flat keywords (e.g. an analysis's tolerances): used
        where a group is made from flat keywords and the keyword is not given.
    valid : sequence of str, optional
        The entry point's valid keywords, listed when one is unknown (default: the group
        keywords and the flat keywords).

    Returns
    -------
    dict
        Group keyword -> group object, for every group.

    Raises
    ------
    PvtolInputError
        For an unknown keyword, a group object of the wrong type, a group object given with one
        of its flat keywords, or an invalid value.
    """
    unknown = [k for k in flat if k not in FLAT]
    if unknown:
        unknown_error(func, unknown, valid if valid is not None else [*GROUPS, *FLAT])
    defaults = defaults or {}
    out = {}
    for name, cls in GROUPS.items():
        obj = groups.get(name)
        names = _field_names(cls)
        mine = {k: flat[k] for k in names if k in flat} if flat else {}
        if obj is not None:
            if not isinstance(obj, cls):
                raise PvtolInputError(
                    f"{label(name)} must be a pvtol.{cls.__name__}, got {type(obj).__name__}; "
                    f"e.g. {name}=pvtol.{cls.__name__}(...)"
                )
            if mine:
                both = ", ".join(sorted(mine))
                what = "a field" if len(mine) == 1 else "fields"
                raise PvtolInputError(
                    f"{func}() got {name}= and also {both}, {what} of {cls.__name__}: give {both} "
                    f"inside {name}=pvtol.{cls.__name__}(...), or as a keyword without {name}="
                )
        else:
            kw = {k: defaults[k] for k in names if k in defaults} if defaults else {}
            kw.update(mine)
            obj = cls(**kw) if kw else _default(cls)
        out[name] = obj
    return out


@functools.cache
def _default(cls) -> _Group:
    """The group with every field at its default, made once and shared (groups are frozen; the
    arrays of this one are made read-only, so that no Simulator can change them for the others)."""
    obj = cls()
    for value in vars(obj).values():
        if isinstance(value, np.ndarray):
            value.setflags(write=False)
    return obj


@functools.cache
def _field_names(cls) -> tuple[str, ...]:
    return tuple(f.name for f in fields(cls))


def given_fields(groups: dict) -> dict:
    """The fields of every group that differ from the group's defaults, as flat keywords."""
    out = {}
    for obj in groups.values():
        out.update(obj.given())
    return out


def described(groups: dict) -> dict:
    """Every field of the groups as plain data, by flat keyword: the groups' ``to_dict()`` values
    (validated: the resolved method, floats, lists), and the field as given where a group's
    ``to_dict()`` leaves it out (``t_eval``)."""
    out = {}
    for obj in groups.values():
        d = obj.to_dict()
        out.update({f.name: d[f.name] if f.name in d else getattr(obj, f.name) for f in fields(obj)})
    return out


def analysis_options(
    func: str, groups: dict, flat: dict, *, defaults: dict, keys=(), fixed: dict | None = None, valid=None
) -> tuple[dict, dict]:
    """An analysis's simulation options: its groups, and the flat keywords it passes to `simulate`.

    Every analysis takes the five groups and their fields as flat keywords; `defaults` are the
    analysis's own values of fields not given (e.g. tighter tolerances), `keys` the fields it
    always records in its settings (with their values, given or default), `fixed` the fields it
    sets itself (e.g. the theorem's ``eps = 0``), which a caller may not give. A field outside
    `keys` is passed on (and recorded) only when it differs from the analysis's default (or,
    without one, its group's default), so that a field added to a group reaches every analysis
    without changing the settings of a run that does not use it.

    Parameters
    ----------
    func : str
        The analysis's name, for messages.
    groups : dict
        Group keyword -> a group object or None.
    flat : dict
        Flat keywords -> values.
    defaults : dict
        The analysis's defaults of flat keywords.
    keys : sequence of str
        The flat keywords always passed on and recorded, in their order.
    fixed : dict, optional
        Flat keyword -> what the analysis sets it to (the message says so).
    valid : sequence of str, optional
        The analysis's valid keywords, listed when one is unknown.

    Returns
    -------
    tuple of dict
        (group keyword -> group object, flat keyword -> plain value to pass to `simulate`).

    Raises
    ------
    PvtolInputError
        As `gather` does, and for a field the analysis sets itself.
    """
    fixed = fixed or {}
    for name, value in fixed.items():
        group = groups.get(FLAT.get(name))
        if name in flat or (group is not None and name in group.given()):
            raise PvtolInputError(f"{func}() sets {label(name)} itself ({value}); do not give it")
    made = gather(func, groups, flat, defaults=defaults, valid=valid)
    plain = described(made)
    keywords = {k: plain[k] for k in keys}
    for obj in made.values():
        for f in fields(obj):
            baseline = defaults.get(f.name, f.default)
            if (
                f.name not in keywords
                and f.name not in fixed
                and plain_key(getattr(obj, f.name)) != plain_key(baseline)
            ):
                keywords[f.name] = plain[f.name]
    return made, keywords


__all__ = ["Plant", "Integration", "Sampling", "Limits", "Outcomes", "GROUPS", "FLAT", "DEFAULTS", "gather"]
