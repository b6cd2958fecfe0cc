"""The hover task as gymnasium environments: one aircraft (`HoverEnv`) and N of them
stepped by one compiled call (`HoverVectorEnv`).

The task (every number an option; see `pvtol.envs.HoverConfig`):

- **plant**: eq. (1) with ε (fixed, or drawn uniformly from ``eps_range`` per episode), g and
  drag, advanced over one sampling period ``dt`` = 0.02 under the action held constant (zero-order
  hold) by `pvtol.step` (rk4, ``substeps`` = 1; local error below 1e-8 per period);
- **observation**: the state relative to the target, s − (x*, y*, 0, 0, 0, 0), as float32 (6,),
  plus Gaussian noise of σ ``noise`` (0 by default) drawn afresh at every observation; the
  true state is ``env.unwrapped.state`` (float64). The space is unbounded;
- **action**: (u1, u2) in Box([u1_min, −u2_max], [u1_max, u2_max]) = ([0, −4], [4, 4]), float32;
  an action outside is clipped (an actuator limit). With ``delay`` = k the action of step t is
  applied during step t + k, the hover input (g, 0) during the first k steps;
- **reward** of a step from s (the true state at its start) under the applied input u:
  −(eᵀ Q e + (u − u_h)ᵀ R (u − u_h))·dt with e = s − target, u_h = (g, 0), Q = diag(state_cost)
  = I₆, R = diag(input_cost) = 0.1·I₂, minus ``crash_penalty`` = 100 on the step that terminates;
- **termination**: |θ| ≥ π/2, |x − x*| > box or |y − y*| > box (box = 5), or a non-finite state;
  **truncation**: after ``horizon`` = 1000 steps (20 time units), counted by the env itself;
- **reset**: initial state uniform in target ± init_box = ±(1, 1, 0.3, 0.5, 0.5, 0.5);
  ``reset(options={"state": s0, "eps": e})`` sets either for that episode.

Both environments run the same compiled code (`pvtol.envs._core`), so a
``HoverVectorEnv(N)`` and ``gymnasium.vector.SyncVectorEnv`` of N ``HoverEnv`` give the same
observations, rewards and flags for the same seeds and actions (next-step autoreset).
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .._validate import PvtolInputError, _show, check_memory, finite_array, whole_number
from ..model import N_INPUTS, N_STATES
from ._core import L_STEPS, HoverConfig, Lanes, _magnitudes, bounded, check_actions, check_state, lanes_bytes

RESET_OPTIONS = ("state", "eps")
#: most aircraft one vector env holds (memory guard; each needs a few hundred bytes)
MAX_ENVS = 10_000_000


def _spaces(cfg: HoverConfig):
    obs = spaces.Box(-np.inf, np.inf, shape=(N_STATES,), dtype=np.float32)
    act = spaces.Box(cfg.action_low.astype(np.float32), cfg.action_high.astype(np.float32), dtype=np.float32)
    return obs, act


def _reset_options(options) -> dict:
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise PvtolInputError(f"options must be a dict, got {_show(options)}")
    unknown = sorted(set(options) - set(RESET_OPTIONS))
    if unknown:
        raise PvtolInputError(
            f"reset(): unknown option(s) {', '.join(map(str, unknown))}; valid: {', '.join(RESET_OPTIONS)}"
        )
    return options


class _Renderer:
    """The aircraft on a matplotlib Axes (pvtol.viz.aircraft), as an RGB array or in a window."""

    def __init__(self, cfg: HoverConfig, mode: str, size_px: int = 400):
        if mode == "human":
            import matplotlib.pyplot as plt

            self.fig = plt.figure(figsize=(size_px / 100, size_px / 100), dpi=100)
            self._plt = plt
        else:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            self.fig = Figure(figsize=(size_px / 100, size_px / 100), dpi=100)
            FigureCanvasAgg(self.fig)
            self._plt = None
        from ..viz.aircraft import AircraftDrawing

        ax = self.fig.add_axes((0.12, 0.1, 0.84, 0.82))
        (x0, y0), b = cfg.target, cfg.box
        ax.set_xlim(x0 - b, x0 + b)
        ax.set_ylim(y0 - b, y0 + b)
        ax.set_aspect("equal")
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.plot([x0], [y0], marker="+", markersize=12, color="0.4", linestyle="none")
        self.drawing = AircraftDrawing(ax, size=0.1 * b, color="C0")  # hover thrust: an arrow of one half-span
        self.title = ax.set_title("")
        self.mode = mode

    def draw(self, state, u, t: float, fps: float):
        self.drawing.update(state[0], state[1], state[2], *(u if u is not None else (None, None)))
        self.title.set_text(f"t = {t:.2f}")
        if self.mode == "human":
            self.fig.canvas.draw_idle()
            self._plt.pause(1.0 / fps)
            return None
        self.fig.canvas.draw()
        return np.asarray(self.fig.canvas.buffer_rgba())[..., :3].copy()

    def close(self):
        if self._plt is not None:
            self._plt.close(self.fig)


def _given(opts: dict):
    """The initial state and ε that reset's options fix for an episode (None: drawn)."""
    state = None if opts.get("state") is None else check_state("options['state']", opts["state"])
    eps = None if opts.get("eps") is None else bounded("options['eps']", opts["eps"])
    return state, eps


def _render_mode(mode, valid):
    if mode is not None and mode not in valid:
        raise PvtolInputError(f"unknown render_mode {_show(mode)}; valid: None, {', '.join(valid)}")
    return mode


class HoverEnv(gym.Env):
    """One PVTOL aircraft to hold at a hover point; ``gymnasium.make("pvtol/Hover-v0", **options)``.

    The task is described in `pvtol.envs.hover`.

    Parameters
    ----------
    render_mode : str, optional
        None, "rgb_array" (a 400 × 400 × 3 uint8 frame from matplotlib's Agg canvas) or "human" (a
        matplotlib window, redrawn at every step).
    **options
        The options of the task: the fields of `pvtol.envs.HoverConfig`.

    Raises
    ------
    PvtolInputError
        For an unknown render_mode, or an unknown or invalid option.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 50}

    def __init__(self, render_mode: str | None = None, **options):
        self.config = HoverConfig.from_options(options)
        self.render_mode = _render_mode(render_mode, self.metadata["render_modes"])
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.config.dt)}
        self.observation_space, self.action_space = _spaces(self.config)
        self._lanes = Lanes(self.config, 1, autoreset=False)
        self._seeded = False
        self._renderer = None
        self._u = None  # the input applied in the last step (None before the first)

    @property
    def state(self) -> np.ndarray:
        """The true state (x, y, θ, ẋ, ẏ, θ̇) now (a copy, float64)."""
        return self._lanes.S[0].copy()

    @property
    def eps(self) -> float:
        """The plant's ε in this episode."""
        return float(self._lanes.EPS[0])

    @property
    def steps(self) -> int:
        """Steps taken in this episode."""
        return int(self._lanes.LANE[0, L_STEPS])

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode (gymnasium's ``Env.reset``).

        Parameters
        ----------
        seed : int, optional
            Seeds a new stream of episodes (a whole number >= 0); None continues the current one.
        options : dict, optional
            "state": the initial state (6,) instead of a random one; "eps": the episode's ε.

        Returns
        -------
        observation : ndarray
            The state relative to the target, (6,).
        info : dict
            Empty.

        Raises
        ------
        PvtolInputError
            For a seed that is not a whole number >= 0, or unknown or invalid options; the env is
            then as it was.
        """
        seed = None if seed is None else whole_number("seed", seed)  # all checked before anything changes
        opts = _reset_options(options)
        state, eps = _given(opts)
        super().reset(seed=seed)
        if seed is not None or not self._seeded:  # a new stream of episodes (else: the next episode of it)
            self._lanes.seed(0, int(self.np_random.integers(0, 2**63)))
            self._seeded = True
        self._lanes.start(0, state, eps)
        obs, _, _, _ = self._lanes.call(None)
        self._u = None
        if self.render_mode == "human":
            self.render()
        return obs[0], {}

    def step(self, action):
        """Apply an action over one sampling period (gymnasium's ``Env.step``).

        Parameters
        ----------
        action : array_like
            (u1, u2); clipped to the action box.

        Returns
        -------
        observation : ndarray
            The state relative to the target, (6,).
        reward : float
            −dt (eᵀQe + (u − u_hover)ᵀR(u − u_hover)) at the step's start, e the error to the target
            state, less `crash_penalty` when the step terminates.
        terminated : bool
            The aircraft left the box, reached |θ| >= π/2 or a non-finite state.
        truncated : bool
            The horizon is reached.
        info : dict
            Empty.

        Raises
        ------
        PvtolInputError
            For an action that is not two numbers.
        """
        a = check_actions("action", action, (N_INPUTS,))
        obs, rew, term, trunc = self._lanes.call(a.reshape(1, N_INPUTS))
        self._u = self._lanes.ACT[0].copy()
        if self.render_mode == "human":
            self.render()
        return obs[0], float(rew[0]), bool(term[0]), bool(trunc[0]), {}

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("HoverEnv.render() without a render_mode: give render_mode='rgb_array' or 'human'")
            return None
        if self._renderer is None:
            self._renderer = _Renderer(self.config, self.render_mode)
        return self._renderer.draw(self._lanes.S[0], self._u, self.steps * self.config.dt, self.metadata["render_fps"])

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class HoverVectorEnv(VectorEnv):
    """N aircraft of the hover task stepped by one compiled call per step (next-step autoreset).

    ``gymnasium.make_vec("pvtol/Hover-v0", num_envs=N)`` (its vector entry point) or
    ``HoverVectorEnv(N, **options)``. Sub-env i is seeded with seed + i by ``reset(seed=seed)`` (a
    list gives one seed per env), as gymnasium's SyncVectorEnv does, and then equals
    ``HoverEnv(**options)`` reset with that seed. An env that terminated or was truncated is reset by
    the next ``step``, which ignores its action and returns its first observation with reward 0
    (``AutoresetMode.NEXT_STEP``). ``reset(options=...)`` takes "state" ((6,) or (N, 6)) and "eps" (a
    number or (N,)).

    Parameters
    ----------
    num_envs : int
        N, the number of aircraft.
    render_mode : str, optional
        None (vector envs do not render).
    parallel : bool
        Spread the aircraft over the cores. Off by default: one thread already steps thousands of
        aircraft per compiled call, a training loop's network wants the other cores, and on a
        machine shared with other work a descheduled thread holds up every call
        (``python benchmarks/gym.py`` measures both).
    **options
        The options of the task, as for `HoverEnv`.

    Raises
    ------
    PvtolInputError
        For a num_envs that is not a positive whole number, an invalid task option, or a num_envs and
        delay whose arrays would not fit in memory (checked before allocating).
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, render_mode: str | None = None, *, parallel: bool = False, **options):
        self.num_envs = whole_number("num_envs", num_envs, least=1, most=MAX_ENVS)
        if render_mode is not None:
            raise PvtolInputError(
                f"HoverVectorEnv draws nothing (render_mode must be None, got {_show(render_mode)}); "
                "render a HoverEnv instead"
            )
        self.render_mode = None
        self.config = HoverConfig.from_options(options, "HoverVectorEnv")
        self.single_observation_space, self.single_action_space = _spaces(self.config)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        if not isinstance(parallel, (bool, np.bool_)):
            raise PvtolInputError(f"parallel must be True or False, got {_show(parallel)}")
        check_memory(
            f"HoverVectorEnv of num_envs = {self.num_envs} aircraft with delay = {self.config.delay}",
            lanes_bytes(self.config, self.num_envs),
            "give a smaller num_envs or delay",
        )
        self._lanes = Lanes(self.config, self.num_envs, autoreset=True, parallel=bool(parallel))
        self._seeded = False

    @property
    def states(self) -> np.ndarray:
        """The true states (N, 6) now (a copy)."""
        return self._lanes.S.copy()

    @property
    def eps(self) -> np.ndarray:
        """Each aircraft's ε in its current episode (a copy)."""
        return self._lanes.EPS.copy()

    def _seeds(self, seed) -> list:
        n = self.num_envs
        if seed is None:
            return [None] * n
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            first = whole_number("seed", seed)
            return [first + i for i in range(n)]
        if isinstance(seed, (list, tuple)) and len(seed) == n:
            return [None if s is None else whole_number(f"seed[{i}]", s) for i, s in enumerate(seed)]
        raise PvtolInputError(f"seed must be None, an int, or a list of {n} seeds (one per env), got {_show(seed)}")

    def _per_env(self, name, value, shape):
        """options[name] for each env: None, one value for all, or one per env (validated)."""
        if value is None:
            return [None] * self.num_envs
        arr = finite_array(f"options[{name!r}]", value, ndim=None)
        _magnitudes(f"options[{name!r}]", arr)
        if arr.shape == shape:
            return [arr] * self.num_envs
        if arr.shape == (self.num_envs, *shape):
            return list(arr)
        want = " or ".join(str(s) for s in (shape, (self.num_envs, *shape)))
        raise PvtolInputError(f"options[{name!r}] must have shape {want}, got {arr.shape}")

    def reset(self, *, seed=None, options: dict | None = None):
        """Start an episode in every env (gymnasium's ``VectorEnv.reset``).

        Parameters
        ----------
        seed : int or list of int, optional
            Env i is seeded with seed + i (a list: one seed per env, each a whole number >= 0 or
            None); None continues the streams.
        options : dict, optional
            "state": initial states (6,) or (N, 6); "eps": ε, a number or (N,).

        Returns
        -------
        observations : ndarray
            The states relative to the target, (N, 6).
        infos : dict
            Empty.

        Raises
        ------
        PvtolInputError
            For unknown or invalid options or seeds; the env is then as it was.
        """
        seeds = self._seeds(seed)
        opts = _reset_options(options)
        states = [
            None if s is None else check_state("options['state']", s)
            for s in self._per_env("state", opts.get("state"), (N_STATES,))
        ]
        epss = self._per_env("eps", opts.get("eps"), ())
        for i, s in enumerate(seeds):
            if s is not None or not self._seeded:  # as HoverEnv.reset(seed=s) seeds its np_random
                rng, _ = seeding.np_random(s)
                self._lanes.seed(i, int(rng.integers(0, 2**63)))
            self._lanes.start(i, states[i], None if epss[i] is None else float(epss[i]))
        self._seeded = True
        obs, _, _, _ = self._lanes.call(None)
        return obs, {}

    def step(self, actions):
        """Apply one action per env over one sampling period (next-step autoreset).

        Parameters
        ----------
        actions : array_like
            (N, 2): (u1, u2) per env; clipped to the action box.

        Returns
        -------
        observations : ndarray
            (N, 6).
        rewards : ndarray
            (N,).
        terminations, truncations : ndarray
            (N,) of bool.
        infos : dict
            Empty.

        Raises
        ------
        PvtolInputError
            For actions of the wrong shape or not finite.
        """
        obs, rew, term, trunc = self._lanes.call(check_actions("actions", actions, (self.num_envs, N_INPUTS)))
        return obs, rew, term, trunc, {}


def paper_policy(obs, *, gravity: float = 1.0) -> np.ndarray:
    """The paper's law (``pvtol.controllers.make("paper")``, designed on ε = 0) as a policy.

    θ is clipped to |θ| <= π/2 − 1e-9 first, so that a noisy observation past the law's domain still
    gives an input. Raises nothing for a finite observation; the θ clip keeps the law defined.

    Parameters
    ----------
    obs : array_like
        Observations (6,) or (N, 6) of a hover env (the state relative to the target, which is the
        law's own error coordinates).
    gravity : float
        The nominal gravity of the law (1).

    Returns
    -------
    ndarray
        u = (u1, u2), float64, (2,) or (N, 2); not clipped: the env clips it to its action box
        (u1 >= 0 by default, where the law would at times ask for negative thrust, and |u| <= 4).
    """
    s = np.array(obs, dtype=np.float64)
    lim = math.pi / 2 - 1e-9
    s[..., 2] = np.clip(s[..., 2], -lim, lim)
    return _paper(gravity)(s)


_PAPER: dict = {}


def _paper(gravity: float):
    if gravity not in _PAPER:
        from ..controllers import PaperController
        from ..model import Params

        _PAPER[gravity] = PaperController(model=Params(gravity=gravity))
    return _PAPER[gravity]


def paper_baseline(n_episodes: int = 100, seed: int = 0, **options) -> np.ndarray:
    """The return of each of `n_episodes` episodes of the paper's law (`paper_policy`) on the hover task.

    Episode k is seeded with seed + k; the episodes run side by side in one `HoverVectorEnv`, each
    env's first episode counting.

    Parameters
    ----------
    n_episodes : int
        The number of episodes.
    seed : int
        The seed of the first episode.
    **options
        The options of the task, as for `HoverEnv`.

    Returns
    -------
    ndarray
        The episode returns, of shape (n_episodes,).

    Raises
    ------
    PvtolInputError
        For an n_episodes or seed that is not a whole number, or an invalid task option.
    """
    n = whole_number("n_episodes", n_episodes, least=1, most=MAX_ENVS)
    env = HoverVectorEnv(n, **options)
    obs, _ = env.reset(seed=seed)
    total = np.zeros(n)
    running = np.ones(n, dtype=bool)
    while running.any():
        obs, rew, term, trunc, _ = env.step(paper_policy(obs, gravity=env.config.gravity))
        total[running] += rew[running]
        running &= ~(term | trunc)
    return total
