"""pvtol.step: the batched open-loop step (zero-order hold over dt)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import pvtol
from pvtol import Params, PvtolInputError
from pvtol.model import vector_field
from pvtol.simulation.openloop import plant_rows, step_unchecked


def _sample(n, seed=0):
    rng = np.random.default_rng(seed)
    S = rng.uniform(-1, 1, (n, 6)) * np.array([3, 3, 1.2, 2, 2, 2])
    U = rng.uniform(-4, 4, (n, 2))
    return S, U


def _reference(S, U, dt, params):
    return np.array(
        [
            solve_ivp(
                lambda t, s, u=u: vector_field(s, u, params), (0, dt), s, method="DOP853", rtol=1e-13, atol=1e-14
            ).y[:, -1]
            for s, u in zip(S, U)
        ]
    )


def test_the_default_rk4_step_is_within_its_documented_error_and_dop853_reaches_rounding():
    S, U = _sample(60)
    ref = _reference(S, U, 0.02, Params(eps=0.3))
    err1 = np.abs(pvtol.step(S, U, 0.02, eps=0.3) - ref).max()
    err2 = np.abs(pvtol.step(S, U, 0.02, eps=0.3, substeps=2) - ref).max()
    assert 1e-12 < err1 < 1e-8  # the figure in the module's docstring
    assert 10 < err1 / err2 < 22  # local error O(h^5): two half steps give 1/16
    assert np.abs(pvtol.step(S, U, 0.02, eps=0.3, method="dop853") - ref).max() < 1e-13


def test_closed_forms_hover_is_an_equilibrium_and_free_fall_is_a_parabola():
    hover = np.array([1.0, -2.0, 0.0, 0.0, 0.0, 0.0])
    assert np.array_equal(pvtol.step(hover, [1.0, 0.0], 0.5), hover)
    assert np.array_equal(pvtol.step(hover, [2.5, 0.0], 0.5, gravity=2.5), hover)
    # u = 0: y(t) = y0 + ẏ0 t − g t²/2, x linear, θ linear; RK4 is exact on quadratics
    s0 = np.array([0.5, 1.0, 0.3, 0.2, -0.4, 0.7])
    dt = 0.3
    s = pvtol.step(s0, [0.0, 0.0], dt)
    expect = [0.5 + 0.2 * dt, 1.0 - 0.4 * dt - dt**2 / 2, 0.3 + 0.7 * dt, 0.2, -0.4 - dt, 0.7]
    assert np.allclose(s, expect, rtol=0, atol=1e-15)
    # θ̈ = u2 constant: θ(t) = θ0 + θ̇0 t + u2 t²/2 whatever u1 and ε do to x, y
    s = pvtol.step(s0, [1.3, -2.0], dt, eps=0.4)
    assert np.isclose(s[2], 0.3 + 0.7 * dt - dt**2, rtol=0, atol=1e-15) and np.isclose(s[5], 0.7 - 2 * dt)


def test_a_batch_equals_its_rows_one_by_one_on_one_thread_or_many():
    S, U = _sample(700, seed=1)
    eps = np.linspace(-0.5, 0.5, 700)
    P = np.array([Params(eps=e).as_array() for e in eps])
    batch = pvtol.step(S, U, 0.05, params=P)
    assert np.array_equal(batch, pvtol.step(S, U, 0.05, params=P, parallel=False))
    assert np.array_equal(batch, pvtol.step(S, U, 0.05, params=[Params(eps=e) for e in eps]))
    for i in (0, 123, 699):
        assert np.array_equal(batch[i], pvtol.step(S[i], U[i], 0.05, eps=eps[i]))
    # one input for every state
    assert np.array_equal(pvtol.step(S, U[0], 0.05), pvtol.step(S, np.tile(U[0], (700, 1)), 0.05))


def test_out_receives_the_result_and_may_be_the_states_themselves():
    S, U = _sample(10)
    expect = pvtol.step(S, U, 0.02)
    out = np.empty_like(S)
    assert pvtol.step(S, U, 0.02, out=out) is out and np.array_equal(out, expect)
    S2 = S.copy()
    pvtol.step(S2, U, 0.02, out=S2)
    assert np.array_equal(S2, expect)
    # the unchecked call the vector env uses gives the same numbers
    out2 = np.empty_like(S)
    assert step_unchecked(S, U, plant_rows(None, 10), 0.02, 1, out2) == 0
    assert np.array_equal(out2, expect)


def test_substeps_are_equal_steps():
    S, U = _sample(5)
    once = pvtol.step(S, U, 0.04, substeps=4)
    manual = S
    for _ in range(4):
        manual = pvtol.step(manual, U, 0.01)
    assert np.array_equal(once, manual)


def test_drag_is_read_from_params():
    S, U = _sample(20)
    p = Params(eps=0.2, drag=0.7)
    assert np.abs(pvtol.step(S, U, 0.02, params=p, method="dop853") - _reference(S, U, 0.02, p)).max() < 1e-12
    assert np.array_equal(pvtol.step(S, U, 0.02, params=p), pvtol.step(S, U, 0.02, eps=0.2, drag=0.7))


def test_a_state_that_blows_up_is_a_result_not_an_error():
    s = pvtol.step([0, 0, 0, 1e308, 0, 0], [1, 0], 10.0)
    assert not np.all(np.isfinite(s))


@pytest.mark.parametrize(
    "kwargs, words",
    [
        (dict(states=[0, 0, np.nan, 0, 0, 0]), ["states", "finite", "row 0"]),
        (dict(states=np.zeros((3, 5))), ["states", "shape"]),
        (dict(states="x"), ["states"]),
        (dict(inputs=[1.0, np.inf]), ["inputs", "finite"]),
        (dict(inputs=np.zeros((2, 2))), ["inputs", "rows"]),
        (dict(dt=-0.1), ["dt", "> 0"]),
        (dict(dt=0.0), ["dt", "> 0"]),
        (dict(dt=np.nan), ["dt", "finite"]),
        (dict(method="euler"), ["method", "rk4"]),
        (dict(substeps=0), ["substeps"]),
        (dict(substeps=2.0), ["substeps"]),
        (dict(params=Params(), eps=0.1), ["params", "eps"]),
        (dict(params=np.array([[0.0, -1.0, 0.0][: Params().as_array().size]])), ["gravity"]),
        (dict(params=np.zeros((5, Params().as_array().size)) + 1), ["rows"]),
        (dict(params="paper"), ["params"]),
        (dict(eps=np.nan), ["eps"]),
        (dict(out=np.zeros((3, 6), dtype=np.float32)), ["out", "float64"]),
        (dict(out=np.zeros((6, 3)).T), ["out", "C-ordered"]),
        (dict(parallel="yes"), ["parallel"]),
    ],
)
def test_bad_input_names_the_argument(kwargs, words):
    args = dict(states=np.zeros((3, 6)), inputs=[1.0, 0.0], dt=0.02)
    args.update(kwargs)
    with pytest.raises(PvtolInputError) as info:
        pvtol.step(args.pop("states"), args.pop("inputs"), args.pop("dt"), **args)
    for w in words:
        assert w in str(info.value)
