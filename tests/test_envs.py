"""pvtol.envs: the hover task as gymnasium environments (single and vector)."""

import math
import subprocess
import sys
import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import pvtol  # noqa: E402
import pvtol.envs as E  # noqa: E402
from pvtol import Params, PvtolInputError  # noqa: E402
from pvtol.envs._core import standard_normals  # noqa: E402

HOVER = np.array([1.0, 0.0], dtype=np.float32)


def _check_env(env):
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # anything check_env warns about fails the test, except
        # its two advisories that are choices of the task: an unbounded observation space, and an
        # action box in the plant's units rather than [-1, 1]
        warnings.filterwarnings("ignore", message=".*(infinity|symmetric and normalized).*")
        check_env(env)


@pytest.mark.parametrize("options", [{}, dict(noise=0.02, delay=2, eps_range=(0.0, 0.3), substeps=2)])
def test_check_env_passes(options):
    env = gym.make("pvtol/Hover-v0", render_mode="rgb_array", **options).unwrapped  # made: check_env tries
    _check_env(env)  # the other render modes too
    env.close()


def test_make_and_make_vec_find_the_registered_env():
    env = gym.make("pvtol/Hover-v0", eps=0.3)
    assert isinstance(env.unwrapped, E.HoverEnv) and env.unwrapped.config.eps == 0.3
    venv = gym.make_vec("pvtol/Hover-v0", num_envs=3, horizon=10)
    assert isinstance(venv, E.HoverVectorEnv) and venv.num_envs == 3 and venv.config.horizon == 10
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (3, 6)


def test_make_without_importing_pvtol_envs_through_the_module_prefix():
    code = (
        "import gymnasium, sys; env = gymnasium.make('pvtol.envs:pvtol/Hover-v0'); "
        "print(type(env.unwrapped).__name__); "
        "print(gymnasium.spec('pvtol/Hover-v0').entry_point)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["HoverEnv", "pvtol.envs.hover:HoverEnv"]


def test_reset_and_step_shapes_and_dtypes():
    env = E.HoverEnv()
    obs, info = env.reset(seed=0)
    assert obs.shape == (6,) and obs.dtype == np.float32 and info == {}
    assert env.observation_space.contains(obs)
    assert env.action_space.dtype == np.float32
    assert np.array_equal(env.action_space.low, [0, -4]) and np.array_equal(env.action_space.high, [4, 4])
    obs, r, term, trunc, info = env.step(HOVER)
    assert obs.dtype == np.float32 and type(r) is float and type(term) is bool and type(trunc) is bool
    venv = E.HoverVectorEnv(5)
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (5, 6) and obs.dtype == np.float32 and venv.observation_space.contains(obs)
    obs, r, term, trunc, _ = venv.step(np.tile(HOVER, (5, 1)))
    assert r.shape == (5,) and r.dtype == np.float64 and term.dtype == np.bool_ and trunc.dtype == np.bool_
    assert venv.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP


def test_observation_is_the_state_relative_to_the_target():
    env = E.HoverEnv(target=(2.0, -1.0))
    obs, _ = env.reset(seed=4)
    s = env.state
    assert np.array_equal(obs, (s - [2.0, -1.0, 0, 0, 0, 0]).astype(np.float32))
    assert np.all(np.abs(s - [2, -1, 0, 0, 0, 0]) <= env.config.init_box)


def test_seeding_is_reproducible_and_seeds_differ():
    def run(seed):
        env = E.HoverEnv(eps_range=(0, 0.5), noise=0.01)
        out = [env.reset(seed=seed)[0]]
        for _ in range(20):
            out.append(env.step(np.array([1.1, 0.2]))[0])
        out.append(env.reset()[0])  # the next episode of the same stream
        return np.array(out), env.eps

    a, b, c = run(7), run(7), run(8)
    assert np.array_equal(a[0], b[0]) and a[1] == b[1]
    assert not np.array_equal(a[0][0], c[0][0])


def test_termination_at_the_edge_of_the_attitude_domain_and_of_the_box():
    env = E.HoverEnv(box=3.0)
    env.reset(seed=0, options={"state": [0, 0, math.pi / 2 - 1e-3, 0, 0, 1.0]})
    _, r, term, trunc, _ = env.step(HOVER)
    assert term and not trunc and r < -env.config.crash_penalty + 1e-9
    assert abs(env.state[2]) >= math.pi / 2
    # x leaves the box [−3, 3] in the step: terminated; the step before it was not
    env.reset(options={"state": [3.0 - 0.03, 0, 0, 1.0, 0, 0]})
    assert env.step(HOVER)[2] is False
    _, _, term, _, _ = env.step(HOVER)
    assert term and env.state[0] > 3.0
    env.reset(options={"state": [0, -2.99, 0, 0, -1.0, 0]})
    assert env.step(HOVER)[2]


def test_truncation_at_the_horizon():
    env = E.HoverEnv(horizon=5)
    env.reset(seed=0, options={"state": np.zeros(6)})
    flags = [env.step(HOVER)[2:4] for _ in range(5)]
    assert flags == [(False, False)] * 4 + [(False, True)]


def test_reward_is_the_documented_quadratic_cost():
    q, r_ = np.array([1.0, 2.0, 3.0, 0.5, 0.25, 4.0]), np.array([0.3, 0.7])
    env = E.HoverEnv(target=(1.0, 2.0), state_cost=q, input_cost=r_, gravity=1.5, dt=0.05)
    s0 = np.array([1.5, 1.0, 0.2, -0.3, 0.4, 0.1])
    env.reset(seed=0, options={"state": s0})
    _, reward, _, _, _ = env.step(np.array([2.0, -1.0]))
    e = s0 - [1.0, 2.0, 0, 0, 0, 0]
    du = np.array([2.0 - 1.5, -1.0])
    assert reward == pytest.approx(-(q @ e**2 + r_ @ du**2) * 0.05, rel=1e-14)
    # hand computed: e² = (0.25, 1, 0.04, 0.09, 0.16, 0.01) -> q·e² = 0.25 + 2 + 0.12 + 0.045 + 0.04 + 0.04 = 2.495,
    # r·du² = 0.3·0.25 + 0.7·1 = 0.775
    assert reward == pytest.approx(-(2.495 + 0.775) * 0.05, rel=1e-13)


def test_actions_outside_the_box_are_clipped():
    env = E.HoverEnv(u1_max=3.0, u2_max=2.0)
    env.reset(seed=1)
    s = env.state
    a = env.step(np.array([-5.0, 9.0]))
    env.reset(options={"state": s})
    b = env.step(np.array([0.0, 2.0]))
    assert np.array_equal(a[0], b[0]) and a[1] == b[1]


def test_the_env_step_is_pvtol_step_and_matches_a_tight_reference():
    from scipy.integrate import solve_ivp

    from pvtol.model import vector_field

    env = E.HoverEnv(eps=0.3, dt=0.05, substeps=3)
    s0 = np.array([0.3, -0.2, 0.4, 0.5, -0.1, 0.3])
    env.reset(seed=0, options={"state": s0})
    u = np.array([1.4, -0.6])
    env.step(u)
    expect = pvtol.step(s0, u, 0.05, eps=0.3, substeps=3)
    assert np.array_equal(env.state, expect)
    ref = solve_ivp(
        lambda t, s: vector_field(s, u, Params(eps=0.3)), (0, 0.05), s0, method="DOP853", rtol=1e-13, atol=1e-14
    ).y[:, -1]
    assert np.abs(env.state - ref).max() < 1e-9


def test_eps_randomization_stays_in_range_varies_and_is_reproducible():
    env = E.HoverEnv(eps_range=(0.1, 0.4))
    eps = []
    env.reset(seed=11)
    for _ in range(200):
        eps.append(env.eps)
        env.reset()
    eps = np.array(eps)
    assert np.all((eps >= 0.1) & (eps <= 0.4)) and eps.std() > 0.06  # uniform: std 0.087
    again = E.HoverEnv(eps_range=(0.1, 0.4))
    again.reset(seed=11)
    assert again.eps == eps[0]
    # the drawn ε is the plant's: the step equals pvtol.step with that ε
    s = again.state
    again.step(HOVER)
    assert np.array_equal(again.state, pvtol.step(s, HOVER, 0.02, eps=eps[0]))
    # a fixed ε, and one set by reset's options
    assert E.HoverEnv(eps=0.25).eps == 0.25
    env.reset(options={"eps": -0.2})
    assert env.eps == -0.2


def test_noise_is_added_to_the_observation_only():
    sigma = np.array([0.1, 0.2, 0.01, 0.0, 0.05, 0.3])
    noisy, clean = E.HoverEnv(noise=sigma), E.HoverEnv()
    o, _ = noisy.reset(seed=3)
    clean.reset(seed=3)
    assert np.array_equal(noisy.state, clean.state)  # the same initial state: noise is drawn apart
    dev = [o - noisy.state.astype(np.float32)]
    rng = np.random.default_rng(0)
    for _ in range(3000):
        a = np.array([1.0, 0.0]) + rng.normal(0, 0.05, 2)
        o = noisy.step(a)[0]
        clean.step(a)
        dev.append(o - noisy.state)
    assert np.array_equal(noisy.state, clean.state)  # the plant never sees the noise
    dev = np.array(dev)
    assert np.allclose(dev.std(axis=0), sigma, rtol=0.06, atol=1e-6)
    assert np.all(np.abs(dev.mean(axis=0)) <= 4 * sigma / math.sqrt(len(dev)) + 1e-6)


def test_the_noise_generator_is_standard_normal():
    x = np.concatenate([standard_normals(12345, ep, c) for ep in range(20) for c in range(500)])
    assert abs(x.mean()) < 0.02 and abs(x.std() - 1) < 0.02
    assert abs(np.mean(np.abs(x) < 1.959964) - 0.95) < 0.005
    assert np.corrcoef(x[:-1], x[1:])[0, 1] < 0.02


def test_delay_applies_each_action_k_steps_later():
    k = 3
    delayed, direct = E.HoverEnv(delay=k), E.HoverEnv()
    delayed.reset(seed=2)
    direct.reset(seed=2)
    rng = np.random.default_rng(1)
    actions = [np.array([1.0, 0.0]) + rng.normal(0, 0.3, 2) for _ in range(12)]
    hover = np.array([1.0, 0.0])
    for a, applied in zip(actions, [hover] * k + actions):
        delayed.step(a)
        direct.step(applied)
        assert np.array_equal(delayed.state, direct.state)
    # a new episode starts with a queue of hover inputs again
    delayed.reset()
    before = delayed.state
    delayed.step(np.array([3.0, 3.0]))
    assert np.array_equal(delayed.state, pvtol.step(before, hover, 0.02))


@pytest.mark.parametrize("options", [dict(horizon=30), dict(horizon=40, noise=0.01, delay=2, eps_range=(0, 0.3))])
def test_vector_env_equals_n_single_envs_stepped_alike(options):
    n = 6
    venv = E.HoverVectorEnv(n, **options)
    sync = gym.vector.SyncVectorEnv([lambda: E.HoverEnv(**options) for _ in range(n)])
    o1, _ = venv.reset(seed=21)
    o2, _ = sync.reset(seed=21)
    assert np.array_equal(o1, o2)
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(150):
        a = (np.array([1.0, 0.0]) + rng.normal(0, 0.6, (n, 2))).astype(np.float32)
        got, want = venv.step(a), sync.step(a)
        for x, y in zip(got[:4], want[:4]):
            assert np.array_equal(x, y)
        ended += int(np.sum(got[2] | got[3]))
    assert ended >= n  # autoresets happened, crashes or time limits
    assert np.array_equal(venv.eps, [e.unwrapped.eps for e in sync.envs])


def test_vector_env_autoresets_on_the_next_step():
    venv = E.HoverVectorEnv(2, horizon=3)
    venv.reset(seed=0)
    for _ in range(3):
        _, _, _, trunc, _ = venv.step(np.tile(HOVER, (2, 1)))
    assert trunc.all()
    obs, r, term, trunc, _ = venv.step(np.tile(np.array([4.0, 4.0]), (2, 1)))  # ignored: a reset
    assert np.array_equal(r, [0, 0]) and not term.any() and not trunc.any()
    assert np.all(np.abs(obs) <= np.array(venv.config.init_box, dtype=np.float32))


@pytest.mark.slow  # compiling the threaded env step takes about 15 s on a cold cache
def test_the_threaded_vector_env_equals_the_serial_one():
    # seeds as a list, and one parallel env equals the serial one
    a = E.HoverVectorEnv(300, noise=0.01)
    b = E.HoverVectorEnv(300, noise=0.01, parallel=True)
    seeds = list(range(100, 400))
    assert np.array_equal(a.reset(seed=seeds)[0], b.reset(seed=seeds)[0])
    act = np.random.default_rng(0).uniform(0, 2, (300, 2))
    for _ in range(5):
        assert all(np.array_equal(x, y) for x, y in zip(a.step(act)[:4], b.step(act)[:4]))


def test_render_rgb_array_draws_the_aircraft():
    env = E.HoverEnv(render_mode="rgb_array")
    env.reset(seed=0, options={"state": [-2, -2, 0.5, 0, 0, 0]})
    f1 = env.render()
    assert f1.shape == (400, 400, 3) and f1.dtype == np.uint8
    assert len(np.unique(f1.reshape(-1, 3), axis=0)) > 20  # not blank
    env.reset(options={"state": [2, 2, -0.5, 0, 0, 0]})
    env.step(np.array([2.0, 1.0]))
    f2 = env.render()
    changed = np.argwhere(np.any(f1 != f2, axis=2))
    assert changed.size  # the aircraft moved from lower left to upper right of the frame
    assert changed[:, 1].min() < 150 and changed[:, 1].max() > 250
    env.close()


def test_drag_reaches_the_plant():
    env = E.HoverEnv(drag=0.8)
    env.reset(seed=0)
    s = env.state
    env.step(HOVER)
    assert np.array_equal(env.state, pvtol.step(s, HOVER, 0.02, params=Params(drag=0.8)))


def test_method_names_take_any_case_and_scipy_aliases():
    assert E.HoverEnv(method="DOP853").config.method == "dop853"
    assert E.HoverEnv(method="RK45").config.method == "dopri5"


@pytest.mark.parametrize(
    "make, words",
    [
        (lambda: E.HoverEnv(colour="red"), ["colour", "valid"]),
        (lambda: gym.make("pvtol/Hover-v0", dt=-0.02), ["dt", "> 0"]),
        (lambda: E.HoverEnv(horizon=0), ["horizon"]),
        (lambda: E.HoverEnv(eps_range=(0.3, 0.1)), ["eps_range", "low <= high"]),
        (lambda: E.HoverEnv(noise=-1), ["noise", ">= 0"]),
        (lambda: E.HoverEnv(noise=[0.1, 0.2]), ["noise", "6"]),
        (lambda: E.HoverEnv(delay=1.5), ["delay"]),
        (lambda: E.HoverEnv(method="euler"), ["method", "rk4"]),
        (lambda: E.HoverEnv(drag=-0.1), ["drag", ">= 0"]),
        (lambda: E.HoverEnv(u1_min=2, u1_max=1), ["u1_min"]),
        (lambda: E.HoverEnv(init_box=(1, 1, 1.6, 0, 0, 0)), ["init_box", "π/2"]),
        (lambda: E.HoverEnv(render_mode="ascii"), ["render_mode"]),
        (lambda: E.HoverVectorEnv(0), ["num_envs"]),
        (lambda: E.HoverVectorEnv(2, render_mode="rgb_array"), ["render_mode"]),
    ],
)
def test_bad_options_name_the_option(make, words):
    with pytest.raises(PvtolInputError) as info:
        make()
    for w in words:
        assert w in str(info.value)


def test_bad_actions_and_reset_options_name_the_argument():
    env = E.HoverEnv()
    env.reset(seed=0)
    for action, words in (
        ([1.0], ["action", "shape"]),
        ([np.nan, 0.0], ["action", "finite"]),
        ("up", ["action"]),
        (np.zeros((1, 2)), ["action", "shape"]),
    ):
        with pytest.raises(PvtolInputError) as info:
            env.step(action)
        assert all(w in str(info.value) for w in words)
    s = env.state
    assert np.array_equal(env.state, s)  # a refused action changed nothing
    for options, words in (
        ({"start": 1}, ["start", "valid"]),
        ({"state": [0, 0, 2.0, 0, 0, 0]}, ["state", "π/2"]),
        ({"state": [0, 0, 0]}, ["state", "shape"]),
        ({"eps": np.nan}, ["eps", "finite"]),
    ):
        with pytest.raises(PvtolInputError) as info:
            env.reset(options=options)
        assert all(w in str(info.value) for w in words)
    venv = E.HoverVectorEnv(3)
    venv.reset(seed=0)
    for call, words in (
        (lambda: venv.step(np.zeros((2, 2))), ["actions", "(3, 2)"]),
        (lambda: venv.step(np.full((3, 2), np.inf)), ["actions", "finite"]),
        (lambda: venv.reset(seed=[1, 2]), ["seed", "3"]),
        (lambda: venv.reset(options={"eps": [0.1, 0.2]}), ["eps", "shape"]),
    ):
        with pytest.raises(PvtolInputError) as info:
            call()
        assert all(w in str(info.value) for w in words)


def test_paper_policy_is_the_paper_law_and_its_baseline_is_the_readme_figure():
    env = E.HoverEnv()
    obs, _ = env.reset(seed=0)
    law = pvtol.controllers.make("paper")
    assert np.array_equal(E.paper_policy(obs), law(obs.astype(np.float64)))
    returns = E.paper_baseline(100, seed=0)
    assert returns.shape == (100,) and np.all(returns < 0)
    # the README states: mean return -2.63 over 100 episodes (seeds 0..99), none terminated
    assert round(float(returns.mean()), 2) == -2.63
    assert returns.min() > -E.HoverConfig().crash_penalty


def test_the_core_never_imports_gymnasium_and_a_missing_one_names_the_extra():
    code = (
        "import sys, pvtol, pvtol.analysis, pvtol.cli.main, pvtol.viz; "
        "pvtol.step([0, 0, 0, 0, 0, 0], [1, 0], 0.02); print('gymnasium' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False"]
    code = "import sys; sys.modules['gymnasium'] = None; import pvtol.envs"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert run.returncode != 0 and 'pip install "pvtol[gym]"' in run.stderr


@pytest.mark.parametrize(
    "options, words",
    [
        (dict(dt=1e308), ["dt", "[1e-06, 10]"]),
        (dict(dt=5e-324), ["dt", "[1e-06, 10]"]),
        (dict(horizon=2**62), ["horizon", "at most 1000000000"]),
        (dict(horizon=10**30), ["horizon", "at most"]),
        (dict(eps=1e308), ["eps", "1e+06"]),
        (dict(eps_range=(-1e308, 1e308)), ["eps_range[0]", "1e+06"]),
        (dict(noise=1e308), ["noise", "1e+06"]),
        (dict(state_cost=[1, 1, 1, 1, 1, 1e300]), ["state_cost", "1e+06"]),
        (dict(input_cost=1e300), ["input_cost", "1e+06"]),
        (dict(box=1e300), ["box", "1e+06"]),
        (dict(target=(1e300, 0)), ["target[0]", "1e+06"]),
        (dict(u1_max=1e300), ["u1_max", "1e+06"]),
        (dict(crash_penalty=1e300), ["crash_penalty", "1e+06"]),
        (dict(gravity=1e300), ["gravity", "1e+06"]),
        (dict(delay=10**6), ["delay", "at most 100000"]),
    ],
)
def test_extreme_options_are_refused_with_their_range(options, words):
    for make in (lambda: E.HoverEnv(**options), lambda: E.HoverVectorEnv(2, **options)):
        with pytest.raises(PvtolInputError) as info:
            make()
        assert all(w in str(info.value) for w in words), str(info.value)


def test_the_edges_of_the_ranges_are_accepted_and_give_finite_observations():
    for options in (dict(dt=1e-6, horizon=10**9), dict(dt=10.0), dict(noise=1e6, eps_range=(-1e6, 1e6))):
        env = E.HoverEnv(**options)
        obs, _ = env.reset(seed=0)
        assert np.all(np.isfinite(obs)) and np.isfinite(env.eps)


def test_extreme_reset_options_are_refused():
    env, venv = E.HoverEnv(), E.HoverVectorEnv(2)
    for options, words in (
        ({"eps": 1e308}, ["options['eps']", "1e+06"]),
        ({"state": [1e300, 0, 0, 0, 0, 0]}, ["options['state']", "1e+06"]),
    ):
        for e in (env, venv):
            with pytest.raises(PvtolInputError) as info:
                e.reset(seed=0, options=options)
            assert all(w in str(info.value) for w in words), str(info.value)


@pytest.mark.parametrize("made", [False, True])
def test_a_refused_reset_leaves_the_env_as_it_was(made):
    def new():
        return gym.make("pvtol/Hover-v0", noise=0.01) if made else E.HoverEnv(noise=0.01)

    env, fresh = new(), new()
    for bad in ({"eps": "x"}, {"state": [0, 0, 2.0, 0, 0, 0]}, {"start": 1}):  # refused before any reset
        with pytest.raises(PvtolInputError):
            env.reset(seed=3, options=bad)
    runs = []
    for e in (env, fresh):
        obs = [e.reset(seed=0)[0]]
        obs += [e.step(HOVER)[0] for _ in range(3)]
        rng = e.unwrapped.np_random.bit_generator.state
        with pytest.raises(PvtolInputError):
            e.reset(seed=7, options={"eps": np.inf}) if e is env else e.reset(seed=0, options={"eps": np.nan})
        assert e.unwrapped.np_random.bit_generator.state == rng  # not reseeded
        obs += [e.step(HOVER)[0] for _ in range(3)]  # the episode goes on
        obs += [e.reset()[0], e.step(HOVER)[0]]  # and the stream of episodes too
        runs.append(np.array(obs))
    assert np.array_equal(runs[0], runs[1])


def test_a_refused_vector_reset_leaves_the_env_as_it_was():
    venv, fresh = E.HoverVectorEnv(3), E.HoverVectorEnv(3)
    runs = []
    for e in (venv, fresh):
        obs = [e.reset(seed=0)[0], e.step(np.tile(HOVER, (3, 1)))[0]]
        if e is venv:
            for bad in ({"eps": [0.1, 0.2, 1e300]}, {"state": [[0, 0, 0, 0, 0, 0]] * 2 + [[0, 0, 2, 0, 0, 0]]}):
                with pytest.raises(PvtolInputError):
                    e.reset(seed=5, options=bad)
        obs += [e.step(np.tile(HOVER, (3, 1)))[0], e.reset()[0]]
        runs.append(np.array(obs))
    assert np.array_equal(runs[0], runs[1])


def test_an_over_large_vector_env_is_refused_before_allocating(monkeypatch):
    import pvtol._validate as V
    import pvtol.envs.hover as H

    with pytest.raises(PvtolInputError) as info:  # 10^7 x 10^5 x 16 bytes of delay queue: 16 TB
        E.HoverVectorEnv(10_000_000, delay=100_000)
    assert all(w in str(info.value) for w in ("num_envs", "delay", "memory", "TB")), str(info.value)
    made = []
    monkeypatch.setattr(H, "Lanes", lambda *a, **k: made.append(a))
    monkeypatch.setattr(V, "memory_limit", lambda: 10**6)
    with pytest.raises(PvtolInputError) as info:
        E.HoverVectorEnv(1000, delay=100)  # 1.6 MB of queue alone
    assert "num_envs = 1000" in str(info.value) and "1 MB" in str(info.value)
    assert made == []
    E.HoverVectorEnv(100, delay=10)  # small enough
    assert len(made) == 1


def test_a_refused_seed_names_itself_and_changes_nothing():
    env = E.HoverEnv()
    for seed, words in ((-1, ["seed", ">= 0"]), ("x", ["seed", "whole number"]), (1.5, ["seed"])):
        with pytest.raises(PvtolInputError) as info:
            env.reset(seed=seed)
        assert all(w in str(info.value) for w in words), str(info.value)
    venv, fresh = E.HoverVectorEnv(3), E.HoverVectorEnv(3)
    venv.reset(seed=0)
    fresh.reset(seed=0)
    with pytest.raises(PvtolInputError) as info:
        venv.reset(seed=[5, 6, "x"])  # the first two are valid: refused before either is used
    assert "seed[2]" in str(info.value)
    with pytest.raises(PvtolInputError) as info:
        venv.reset(seed=-4)
    assert "seed" in str(info.value) and ">= 0" in str(info.value)
    assert np.array_equal(venv.reset()[0], fresh.reset()[0])
    assert np.array_equal(venv.reset(seed=[np.int64(5), 6, None])[0], fresh.reset(seed=[5, 6, None])[0])
