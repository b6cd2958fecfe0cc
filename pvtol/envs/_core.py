"""The hover task without gymnasium: its options, its random draws and one compiled env step.

Both `pvtol.envs.HoverEnv` (one aircraft) and `pvtol.envs.HoverVectorEnv` (N of
them) make one call of the compiled env step here per step, the single env with N = 1, so a vector env and N single envs
stepped alike give the same numbers bit for bit. One call of env_step does, for every lane:
start an episode (if flagged, or, in the vector env, if its last one ended) or [delay queue,
reward, the open-loop step of `pvtol.simulation.openloop`, termination, truncation], then
the observation with its noise.

Randomness is counter-based (splitmix64 of a lane's seed key, its episode number and a draw
index; Box–Muller for the noise), drawn inside the compiled call: lane i's initial states, ε and
noise depend only on its key and its own history, never on threads or on the other lanes, and
the autoreset needs no Python.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numba import prange, types

from .._jit import compiled, jit
from .._validate import (
    PvtolInputError,
    _show,
    choice,
    finite_array,
    finite_float,
    items,
    label,
    no_extra_kwargs,
    whole_number,
)
from ..integrators import METHODS
from ..model import N_INPUTS, N_STATES, Params
from ..simulation import openloop as _step

HALF_PI = math.pi / 2
#: a lane of the vector env runs on its own thread block from this many lanes on
PARALLEL_MIN_LANES = 256
#: the range of the sampling period dt
DT_RANGE = (1e-6, 10.0)
#: the most steps of an episode (horizon)
MAX_HORIZON = 10**9
#: the most delay steps
MAX_DELAY = 100_000
#: the largest magnitude of every other number of the task (ε, g, drag, target, boxes, action
#: bounds, costs, penalty, noise, a given initial state): with it rewards and observations stay finite
MAX_MAGNITUDE = 1e6


def bounded(name: str, value, *, positive: bool = False, nonnegative: bool = False) -> float:
    """A finite float of magnitude at most MAX_MAGNITUDE (optionally > 0 or >= 0)."""
    out = finite_float(name, value, positive=positive, nonnegative=nonnegative)
    if not abs(out) <= MAX_MAGNITUDE:
        low = "0" if (positive or nonnegative) else f"-{MAX_MAGNITUDE:g}"
        raise PvtolInputError(
            f"{label(name)} must be in [{low}, {MAX_MAGNITUDE:g}], got {out:g}; give a value in that range"
        )
    return out


def _magnitudes(name: str, arr: np.ndarray) -> None:
    """Refuse an array with an entry beyond MAX_MAGNITUDE."""
    if np.any(np.abs(arr) > MAX_MAGNITUDE):
        raise PvtolInputError(
            f"{label(name)} must have entries of magnitude at most {MAX_MAGNITUDE:g}, got {_show(arr)}; "
            "give values in that range"
        )


def _pair(name, value, *, ordered=False):
    a, b = items(name, value, 2, "a pair (low, high)" if ordered else "a pair")
    a, b = bounded(f"{name}[0]", a), bounded(f"{name}[1]", b)
    if ordered and a > b:
        raise PvtolInputError(f"{label(name)} must be (low, high) with low <= high, got ({a}, {b})")
    return a, b


def _per_state(name, value, *, nonnegative=True) -> tuple[float, ...]:
    """A number for every state, or one per state (6 numbers), each >= 0."""
    arr = finite_array(name, value, ndim=(0, 1))
    if arr.ndim == 1 and arr.size != N_STATES:
        raise PvtolInputError(f"{label(name)} must be a number or {N_STATES} numbers (one per state), got {arr.size}")
    arr = np.broadcast_to(arr, (N_STATES,))
    if nonnegative and np.any(arr < 0):
        raise PvtolInputError(f"{label(name)} must be >= 0, got {_show(arr)}")
    _magnitudes(name, arr)
    return tuple(float(v) for v in arr)


@dataclass(frozen=True)
class HoverConfig:
    """The options of the hover task, validated (every name is an option of ``gymnasium.make``).

    Parameters
    ----------
    dt : float
        The sampling period (normalized time); the action is held over it (zero-order hold).
    substeps : int
        Runge–Kutta steps per period (h = dt / substeps).
    method : str
        The Runge–Kutta method: "rk4", "dopri5" or "dop853".
    horizon : int
        Steps per episode; the episode is truncated after it.
    eps : float
        The plant's ε.
    eps_range : tuple of float, optional
        (low, high): draw ε uniformly per episode instead of `eps`.
    gravity : float
        The plant's g.
    drag : float
        The plant's normalized linear drag.
    target : tuple of float
        The hover point (x*, y*); observations are state − (x*, y*, 0, 0, 0, 0).
    init_box : float or tuple of float
        The half-widths of the box around the target state that initial states are drawn from
        uniformly (a number or one per state).
    box : float
        The episode terminates when |x − x*| > box or |y − y*| > box (or |θ| >= π/2).
    u1_min, u1_max : float
        The thrust's range of the action box, u1 ∈ [u1_min, u1_max].
    u2_max : float
        The rolling moment's range of the action box, u2 ∈ [−u2_max, u2_max]; actions outside the
        box are clipped (an actuator limit).
    state_cost : float or tuple of float
        The diagonal of Q (6 entries) of the reward.
    input_cost : float or tuple of float
        The diagonal of R (2 entries) of the reward.
    crash_penalty : float
        Subtracted from the reward of the step that terminates.
    noise : float or tuple of float
        σ of the Gaussian noise added to each observation (a number or one per state).
    delay : int
        Whole steps between an action and its application (the hover input before).

    Raises
    ------
    PvtolInputError
        For an option that is not finite or out of its range (dt in DT_RANGE, horizon up to
        MAX_HORIZON, delay up to MAX_DELAY, every other number of magnitude at most MAX_MAGNITUDE,
        and the signs and orders documented above), or an unknown method.
    """

    dt: float = 0.02
    substeps: int = 1
    method: str = "rk4"
    horizon: int = 1000
    eps: float = 0.0
    eps_range: tuple[float, float] | None = None
    gravity: float = 1.0
    drag: float = 0.0
    target: tuple[float, float] = (0.0, 0.0)
    init_box: tuple[float, ...] = (1.0, 1.0, 0.3, 0.5, 0.5, 0.5)
    box: float = 5.0
    u1_min: float = 0.0
    u1_max: float = 4.0
    u2_max: float = 4.0
    state_cost: tuple[float, ...] = (1.0,) * N_STATES
    input_cost: tuple[float, float] = (0.1, 0.1)
    crash_penalty: float = 100.0
    noise: tuple[float, ...] = (0.0,) * N_STATES
    delay: int = 0

    @classmethod
    def from_options(cls, options: dict, func: str = "HoverEnv") -> HoverConfig:
        """The config of the keyword options given to an env.

        Parameters
        ----------
        options : dict
            The options, by field name.
        func : str
            The name of the function they were given to, for the message.

        Returns
        -------
        HoverConfig
            The config.

        Raises
        ------
        PvtolInputError
            For an unknown option (listing the valid ones) or an invalid value.
        """
        no_extra_kwargs(
            func, {k: v for k, v in options.items() if k not in cls.__dataclass_fields__}, cls.__dataclass_fields__
        )
        return cls(**options)

    def __post_init__(self):
        set_ = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731
        set_("dt", finite_float("dt", self.dt, positive=True))
        if not DT_RANGE[0] <= self.dt <= DT_RANGE[1]:
            raise PvtolInputError(
                f"dt must be in [{DT_RANGE[0]:g}, {DT_RANGE[1]:g}], got {self.dt:g}; "
                "give a sampling period in that range"
            )
        set_("substeps", whole_number("substeps", self.substeps, least=1, most=_step.MAX_SUBSTEPS))
        set_("method", choice("method", self.method, METHODS))  # any case; scipy's names as aliases
        set_("horizon", whole_number("horizon", self.horizon, least=1, most=MAX_HORIZON))
        set_("eps", bounded("eps", self.eps))
        if self.eps_range is not None:
            set_("eps_range", _pair("eps_range", self.eps_range, ordered=True))
        set_("gravity", bounded("gravity", self.gravity, positive=True))
        set_("drag", bounded("drag", self.drag, nonnegative=True))
        set_("target", _pair("target", self.target))
        set_("init_box", _per_state("init_box", self.init_box))
        if self.init_box[2] >= HALF_PI:
            raise PvtolInputError(f"init_box: the θ half-width must be < π/2, got {self.init_box[2]}")
        set_("box", bounded("box", self.box, positive=True))
        if max(self.init_box[:2]) >= self.box:
            raise PvtolInputError(
                f"init_box: the x and y half-widths must be < box = {self.box}, got {self.init_box[:2]}"
            )
        set_("u1_min", bounded("u1_min", self.u1_min))
        set_("u1_max", bounded("u1_max", self.u1_max))
        if not self.u1_min < self.u1_max:
            raise PvtolInputError(f"u1_min must be below u1_max, got {self.u1_min} and {self.u1_max}")
        set_("u2_max", bounded("u2_max", self.u2_max, positive=True))
        set_("state_cost", _per_state("state_cost", self.state_cost))
        cost = finite_array("input_cost", self.input_cost, ndim=(0, 1))
        if (cost.ndim == 1 and cost.size != N_INPUTS) or np.any(cost < 0):
            raise PvtolInputError(f"input_cost must be a number or 2 numbers >= 0, got {_show(cost)}")
        _magnitudes("input_cost", cost)
        set_("input_cost", tuple(float(v) for v in np.broadcast_to(cost, (N_INPUTS,))))
        set_("crash_penalty", bounded("crash_penalty", self.crash_penalty, nonnegative=True))
        set_("noise", _per_state("noise", self.noise))
        set_("delay", whole_number("delay", self.delay, least=0, most=MAX_DELAY))

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    # ---- derived arrays
    def params(self, eps: float) -> Params:
        """The plant of an episode with coupling eps.

        Parameters
        ----------
        eps : float
            The episode's ε.

        Returns
        -------
        Params
            The plant, with this config's gravity and drag.
        """
        extra = {"drag": self.drag} if "drag" in Params.__dataclass_fields__ else {}
        return Params(eps=eps, gravity=self.gravity, **extra)

    @property
    def target_state(self) -> np.ndarray:
        t = np.zeros(N_STATES)
        t[:2] = self.target
        return t

    @property
    def action_low(self) -> np.ndarray:
        return np.array([self.u1_min, -self.u2_max])

    @property
    def action_high(self) -> np.ndarray:
        return np.array([self.u1_max, self.u2_max])

    @property
    def hover_input(self) -> np.ndarray:
        return self.params(self.eps).hover_input


def check_state(name: str, value) -> np.ndarray:
    """An initial state given by the caller: 6 finite numbers of magnitude at most MAX_MAGNITUDE
    with |θ| < π/2."""
    s0 = finite_array(name, value, ndim=(1,))
    if s0.shape != (N_STATES,):
        raise PvtolInputError(f"{label(name)} must have shape ({N_STATES},), got {s0.shape}")
    if not abs(s0[2]) < HALF_PI:
        raise PvtolInputError(f"{label(name)}: |θ| must be < π/2, got {s0[2]}")
    _magnitudes(name, s0)
    return s0


def lanes_bytes(cfg: HoverConfig, n: int) -> float:
    """The bytes that `Lanes` (n lanes of cfg) and one call's outputs and actions take."""
    n_params = cfg.params(cfg.eps).as_array().size
    floats = 2 * N_STATES + n_params + 2 * N_INPUTS + 3  # S, RS, P, ACT, the actions given, RE, EPS, rewards
    queue = max(cfg.delay, 1) * N_INPUTS
    per_lane = 8 * (floats + queue + N_LANE) + 4 * (N_STATES + N_INPUTS) + 2  # + float32 obs, actions; flags
    return float(n) * per_lane


def _eps_index() -> int:
    """Where ε sits in Params.as_array() (found, not assumed)."""
    diff = Params(eps=1.0).as_array() - Params(eps=0.0).as_array()
    (where,) = np.flatnonzero(diff)
    return int(where)


# ---------------------------------------------------------------- the compiled step

_M1 = np.uint64(0x9E3779B97F4A7C15)
_M2 = np.uint64(0xBF58476D1CE4E5B9)
_M3 = np.uint64(0x94D049BB133111EB)
#: index of the first noise draw of an episode (0 ... 6 are its initial state and ε)
NOISE_BASE = 16


@jit(error_model="numpy", inline="always")
def _mix(z):
    """splitmix64's finalizer (a bijection of 64-bit words)."""
    z = (z ^ (z >> np.uint64(30))) * _M2
    z = (z ^ (z >> np.uint64(27))) * _M3
    return z ^ (z >> np.uint64(31))


@jit(error_model="numpy", inline="always")
def episode_key(key, episode):
    """The key of episode number ``episode`` of a lane whose seed key is ``key``."""
    return _mix(np.uint64(key) + (np.uint64(episode) + np.uint64(1)) * _M1)


@jit(error_model="numpy", inline="always")
def uniform(ekey, index):
    """Draw number ``index`` of an episode, uniform in (0, 1): splitmix64 of (episode key, index)."""
    z = _mix(ekey + (np.uint64(index) + np.uint64(1)) * _M1)
    return (np.float64(z >> np.uint64(11)) + 0.5) * (1.0 / 9007199254740992.0)


@jit(error_model="numpy", inline="always")
def _normals(ekey, counter, out):
    """out[0:6]: six standard normals (Box–Muller), observation number ``counter`` of the episode."""
    base = NOISE_BASE + 6 * counter
    for j in range(3):
        u1 = uniform(ekey, base + 2 * j)
        u2 = uniform(ekey, base + 2 * j + 1)
        r = np.sqrt(-2.0 * np.log(u1))
        out[2 * j] = r * np.cos(2.0 * np.pi * u2)
        out[2 * j + 1] = r * np.sin(2.0 * np.pi * u2)


@jit(error_model="numpy")
def standard_normals(key, episode, counter):
    """The six noise draws of observation ``counter`` of an episode (a test hook)."""
    out = np.empty(6)
    _normals(episode_key(key, episode), counter, out)
    return out


# integer lane columns (LANE[i, ·]) and flags
L_STEPS, L_EPISODE, L_COUNT, L_QHEAD, L_KEY, L_MODE, L_ENDED = range(7)
N_LANE = 7
#: L_MODE: 0 step; 1 start an episode with drawn state and ε; | 2: with the state RS[i]; | 4: with ε RE[i]
MODE_STEP, MODE_RESET, MODE_GIVEN_STATE, MODE_GIVEN_EPS = 0, 1, 2, 4
# float options (fopt) and integer options (iopt)
F_H, F_DT, F_BOX, F_PENALTY, F_EPS, F_EPS_LO, F_EPS_HI = range(7)
I_SUBSTEPS, I_HORIZON, I_DELAY, I_NOISY, I_AUTORESET, I_EPS_RANDOM, I_EPS_INDEX = range(7)


@jit(error_model="numpy", inline="always")
def _start(i, S, P, UH, TGT, INIT, QUEUE, LANE, RS, RE, EPS, fopt, iopt, mode):
    """Lane i starts its next episode: initial state and ε drawn (or given), queue at hover."""
    LANE[i, L_EPISODE] += 1
    ekey = episode_key(LANE[i, L_KEY], LANE[i, L_EPISODE])
    for k in range(S.shape[1]):
        if mode & MODE_GIVEN_STATE:
            S[i, k] = RS[i, k]
        else:
            S[i, k] = TGT[k] + INIT[k] * (2.0 * uniform(ekey, k) - 1.0)
    if mode & MODE_GIVEN_EPS:
        e = RE[i]
    elif iopt[I_EPS_RANDOM] != 0:
        e = fopt[F_EPS_LO] + (fopt[F_EPS_HI] - fopt[F_EPS_LO]) * uniform(ekey, 6)
    else:
        e = fopt[F_EPS]
    P[i, iopt[I_EPS_INDEX]] = e
    EPS[i] = e
    for d in range(QUEUE.shape[1]):
        QUEUE[i, d, 0] = UH[0]
        QUEUE[i, d, 1] = UH[1]
    LANE[i, L_QHEAD] = 0
    LANE[i, L_STEPS] = 0
    LANE[i, L_COUNT] = 0
    LANE[i, L_ENDED] = 0


@jit(error_model="numpy", inline="always")
def _lanes(
    A,
    b,
    c,
    S,
    P,
    ACT,
    LO,
    HI,
    QC,
    RC,
    UH,
    TGT,
    INIT,
    SIGMA,
    QUEUE,
    LANE,
    RS,
    RE,
    EPS,
    fopt,
    iopt,
    OBS,
    REW,
    TERM,
    TRUNC,
    start,
    stop,
    work,
):
    """Lanes [start, stop), in three passes: start episodes or apply inputs and price them; the
    open-loop step of the stepping lanes in one go; termination and observations."""
    h = fopt[F_H]
    dt = fopt[F_DT]
    box = fopt[F_BOX]
    penalty = fopt[F_PENALTY]
    substeps = iopt[I_SUBSTEPS]
    horizon = iopt[I_HORIZON]
    delay = iopt[I_DELAY]
    noisy = iopt[I_NOISY] != 0
    n = S.shape[1]
    xi = np.zeros(n)
    stepping = np.zeros(stop - start, dtype=np.bool_)
    for i in range(start, stop):
        mode = LANE[i, L_MODE]
        if mode == MODE_STEP and iopt[I_AUTORESET] != 0 and LANE[i, L_ENDED] != 0:
            mode = MODE_RESET
        if mode != MODE_STEP:
            _start(i, S, P, UH, TGT, INIT, QUEUE, LANE, RS, RE, EPS, fopt, iopt, mode)
            LANE[i, L_MODE] = MODE_STEP
            REW[i] = 0.0
            TERM[i] = False
            TRUNC[i] = False
            continue
        stepping[i - start] = True
        a0 = min(max(ACT[i, 0], LO[0]), HI[0])
        a1 = min(max(ACT[i, 1], LO[1]), HI[1])
        if delay > 0:
            hd = LANE[i, L_QHEAD]
            u0 = QUEUE[i, hd, 0]
            u1 = QUEUE[i, hd, 1]
            QUEUE[i, hd, 0] = a0
            QUEUE[i, hd, 1] = a1
            LANE[i, L_QHEAD] = (hd + 1) % delay
        else:
            u0 = a0
            u1 = a1
        cost = 0.0
        for k in range(n):
            e = S[i, k] - TGT[k]
            cost += QC[k] * e * e
        d0 = u0 - UH[0]
        d1 = u1 - UH[1]
        cost += RC[0] * d0 * d0 + RC[1] * d1 * d1
        REW[i] = -cost * dt
        ACT[i, 0] = u0  # the applied input, read by the step and by the caller
        ACT[i, 1] = u1
    _step._block(A, b, c, S, ACT, P, h, substeps, S, start, stop, work, stepping)
    for i in range(start, stop):
        if stepping[i - start]:
            LANE[i, L_STEPS] += 1
            crashed = not (abs(S[i, 2]) < HALF_PI and abs(S[i, 0] - TGT[0]) <= box and abs(S[i, 1] - TGT[1]) <= box)
            for k in range(n):
                if not np.isfinite(S[i, k]):
                    crashed = True
            if crashed:
                REW[i] -= penalty
            TERM[i] = crashed
            TRUNC[i] = (not crashed) and LANE[i, L_STEPS] >= horizon
            LANE[i, L_ENDED] = 1 if (TERM[i] or TRUNC[i]) else 0
        if noisy:
            _normals(episode_key(LANE[i, L_KEY], LANE[i, L_EPISODE]), LANE[i, L_COUNT], xi)
        LANE[i, L_COUNT] += 1
        for k in range(n):
            OBS[i, k] = np.float32(S[i, k] - TGT[k] + SIGMA[k] * xi[k])


_f2 = types.float64[:, ::1]
_f3 = types.float64[:, :, ::1]
_v = types.float64[::1]
_i1 = types.int64[::1]
_b1 = types.boolean[::1]
ENV_SIG = types.void(
    _f2,
    _v,
    _v,
    _f2,
    _f2,
    _f2,
    _v,
    _v,
    _v,
    _v,
    _v,
    _v,
    _v,
    _v,
    _f3,
    types.int64[:, ::1],
    _f2,
    _v,
    _v,
    _v,
    _i1,
    types.float32[:, ::1],
    _v,
    _b1,
    _b1,
)


@jit(ENV_SIG, error_model="numpy")
def env_step_serial(
    A,
    b,
    c,
    S,
    P,
    ACT,
    LO,
    HI,
    QC,
    RC,
    UH,
    TGT,
    INIT,
    SIGMA,
    QUEUE,
    LANE,
    RS,
    RE,
    EPS,
    fopt,
    iopt,
    OBS,
    REW,
    TERM,
    TRUNC,
):
    work = np.empty(_step.work_size(b.size, P.shape[1]))
    _lanes(
        A,
        b,
        c,
        S,
        P,
        ACT,
        LO,
        HI,
        QC,
        RC,
        UH,
        TGT,
        INIT,
        SIGMA,
        QUEUE,
        LANE,
        RS,
        RE,
        EPS,
        fopt,
        iopt,
        OBS,
        REW,
        TERM,
        TRUNC,
        0,
        S.shape[0],
        work,
    )


@jit(ENV_SIG, parallel=True, error_model="numpy")
def env_step_parallel(
    A,
    b,
    c,
    S,
    P,
    ACT,
    LO,
    HI,
    QC,
    RC,
    UH,
    TGT,
    INIT,
    SIGMA,
    QUEUE,
    LANE,
    RS,
    RE,
    EPS,
    fopt,
    iopt,
    OBS,
    REW,
    TERM,
    TRUNC,
):
    n = S.shape[0]
    block = _step.BLOCK
    size = _step.work_size(b.size, P.shape[1])
    for j in prange((n + block - 1) // block):
        work = np.empty(size)
        _lanes(
            A,
            b,
            c,
            S,
            P,
            ACT,
            LO,
            HI,
            QC,
            RC,
            UH,
            TGT,
            INIT,
            SIGMA,
            QUEUE,
            LANE,
            RS,
            RE,
            EPS,
            fopt,
            iopt,
            OBS,
            REW,
            TERM,
            TRUNC,
            j * block,
            min(n, (j + 1) * block),
            work,
        )


class Lanes:
    """The state of N aircraft of the hover task and the ONE compiled call that advances them.

    Every array is allocated once in the exact form the compiled code takes. Per lane: a seed
    key (set by `seed`), an episode number, and counters; an episode's initial state, its
    ε and its observation noise are drawn inside the compiled call from (key, episode), so a lane
    gives the same numbers whichever thread runs it and whatever the other lanes do.
    ``autoreset``: a lane whose episode ended starts the next one at the next call (next-step
    autoreset, for the vector env); otherwise only lanes flagged by `start` do.
    """

    def __init__(self, cfg: HoverConfig, n: int, *, autoreset: bool, parallel: bool | None = None):
        self.cfg = cfg
        self.n = n
        p0 = cfg.params(cfg.eps).as_array()
        self.A, self.b, self.c = _step.tableau_arrays(cfg.method)
        self.S = np.zeros((n, N_STATES))
        self.P = np.ascontiguousarray(np.broadcast_to(p0, (n, p0.size)))
        self.ACT = np.zeros((n, N_INPUTS))
        self.LO, self.HI = cfg.action_low, cfg.action_high
        self.QC = np.array(cfg.state_cost)
        self.RC = np.array(cfg.input_cost)
        self.UH = cfg.hover_input
        self.TGT = cfg.target_state
        self.INIT = np.array(cfg.init_box)
        self.SIGMA = np.array(cfg.noise)
        self.QUEUE = np.zeros((n, max(cfg.delay, 1), N_INPUTS))
        self.LANE = np.zeros((n, N_LANE), dtype=np.int64)
        self.LANE[:, L_EPISODE] = -1
        self.RS = np.zeros((n, N_STATES))
        self.RE = np.zeros(n)
        self.EPS = np.full(n, cfg.eps)
        lo, hi = cfg.eps_range if cfg.eps_range is not None else (cfg.eps, cfg.eps)
        self.fopt = np.array([cfg.dt / cfg.substeps, cfg.dt, cfg.box, cfg.crash_penalty, cfg.eps, lo, hi])
        self.iopt = np.array(
            [cfg.substeps, cfg.horizon, cfg.delay, any(cfg.noise), autoreset, cfg.eps_range is not None, _eps_index()],
            dtype=np.int64,
        )
        if parallel is None:
            parallel = n >= PARALLEL_MIN_LANES
        self._run = compiled(env_step_parallel if parallel else env_step_serial).entry_point

    def seed(self, i: int, key: int) -> None:
        """Lane i's seed key (its next episode is number 0)."""
        self.LANE[i, L_KEY] = key
        self.LANE[i, L_EPISODE] = -1

    def start(self, i: int, state=None, eps=None) -> None:
        """Lane i starts its next episode at the next call (drawn, or with the given state / ε)."""
        mode = MODE_RESET
        if state is not None:
            self.RS[i] = state
            mode |= MODE_GIVEN_STATE
        if eps is not None:
            self.RE[i] = eps
            mode |= MODE_GIVEN_EPS
        self.LANE[i, L_MODE] = mode

    def call(self, actions: np.ndarray | None):
        """One compiled call under ``actions`` (N, 2) (None: the last ones; only starting lanes
        read none). Returns new arrays (obs, reward, terminated, truncated); afterwards ACT holds
        the inputs applied by the lanes that stepped."""
        n = self.n
        if actions is not None:
            self.ACT[...] = actions
        obs = np.empty((n, N_STATES), dtype=np.float32)
        rew = np.empty(n)
        term = np.empty(n, dtype=np.bool_)
        trunc = np.empty(n, dtype=np.bool_)
        self._run(
            self.A,
            self.b,
            self.c,
            self.S,
            self.P,
            self.ACT,
            self.LO,
            self.HI,
            self.QC,
            self.RC,
            self.UH,
            self.TGT,
            self.INIT,
            self.SIGMA,
            self.QUEUE,
            self.LANE,
            self.RS,
            self.RE,
            self.EPS,
            self.fopt,
            self.iopt,
            obs,
            rew,
            term,
            trunc,
        )
        return obs, rew, term, trunc


def check_actions(name: str, actions, shape: tuple[int, ...]) -> np.ndarray:
    """actions as a float64 array of the given shape with finite entries (else PvtolInputError)."""
    if isinstance(actions, np.ndarray) and actions.dtype in (np.float64, np.float32):
        arr = actions
    else:
        from .._validate import float_array

        arr = float_array(name, actions)
    if arr.shape != shape:
        raise PvtolInputError(f"{name} must have shape {shape} (u1, u2), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise PvtolInputError(f"{name} must be finite, got {arr[tuple(bad)]} at index {tuple(int(i) for i in bad)}")
    return arr
