"""The saturation-based controllers (teel, bounded): local stability at hover, input bounds by
construction (random states and simulated trajectories), convergence from a documented set of
initial states, any hover point, a thrust-only actuator, validation, and the command line."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import PAPER_X0
from hypothesis import given, settings
from hypothesis import strategies as st

import pvtol
from pvtol import PvtolInputError
from pvtol.analysis.margin import finite_difference_gain
from pvtol.controllers import BoundedController, TeelController, make
from pvtol.model import Params, linearize

CONTROLLERS = [TeelController, BoundedController]
IDS = ["teel", "bounded"]
TOL = 1e-12  # rounding allowance on the bounds


def closed_loop_eigenvalues(ctrl, eps=0.0):
    A, B = linearize(Params(eps=eps, gravity=ctrl.model.gravity), state=ctrl.reference_state)
    return np.linalg.eigvals(A + B @ finite_difference_gain(ctrl))


@pytest.mark.parametrize("cls", CONTROLLERS, ids=IDS)
def test_linearization_at_hover_is_hurwitz(cls):
    for ctrl in (cls(), cls(target=(3.0, -2.0)), cls(model=Params(gravity=9.81), cos_min=0.3)):
        lam = closed_loop_eigenvalues(ctrl)
        assert np.max(lam.real) < -0.3, (ctrl, lam)


def test_teel_linearization_is_s_plus_lambda_to_the_fourth():
    """Near hover Teel's law is (s² + 2μs + μ²)(s + λ)⁴; with λ = μ = 1 that is (s + 1)⁶."""
    ctrl = TeelController()
    A, B = linearize(Params())
    coeffs = np.poly(A + B @ finite_difference_gain(ctrl))
    np.testing.assert_allclose(coeffs, [1, 6, 15, 20, 15, 6, 1], atol=1e-6)
    ctrl = TeelController(rate=0.5, levels=(0.1, 0.25, 0.6, 4.0), altitude_rate=0.8)
    coeffs = np.poly(A + B @ finite_difference_gain(ctrl))
    np.testing.assert_allclose(coeffs, np.polymul(np.poly([-0.8] * 2), np.poly([-0.5] * 4)), atol=1e-6)


@pytest.mark.parametrize("cls", CONTROLLERS, ids=IDS)
def test_hover_is_an_equilibrium(cls):
    ctrl = cls(target=(1.5, -3.0))
    np.testing.assert_allclose(ctrl(ctrl.reference_state), [1.0, 0.0], atol=1e-15)


STATE = st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=6, max_size=6)


@pytest.mark.parametrize("cls", CONTROLLERS, ids=IDS)
@given(states=st.lists(STATE, min_size=1, max_size=20))
def test_bounds_hold_at_random_states(cls, states):
    """Every state (θ unrestricted, ±1000 in every coordinate) gives u inside the bounds."""
    ctrl = cls()
    u = ctrl(np.array(states))
    lo, hi = ctrl.u1_range
    assert np.all(np.isfinite(u))
    assert np.all(u[:, 0] >= lo - TOL) and np.all(u[:, 0] <= hi + TOL)
    assert np.all(np.abs(u[:, 1]) <= ctrl.u2_bound + TOL)
    assert lo > 0


@pytest.mark.parametrize("cls", CONTROLLERS, ids=IDS)
@settings(max_examples=10)
@given(x0=st.lists(st.floats(-20, 20, allow_nan=False), min_size=6, max_size=6), eps=st.floats(-0.5, 0.5))
def test_bounds_hold_along_simulated_trajectories(cls, x0, eps):
    """Peaks over every integrator step and the output grid, and the stored inputs, stay in bounds."""
    ctrl = cls()
    res = pvtol.simulate(x0, 30.0, eps=eps, controller=ctrl, t_eval=np.linspace(0, 30, 301), diverge_bound=1e9)
    lo, hi = ctrl.u1_range
    assert res.peak_u2 <= ctrl.u2_bound + TOL and lo - TOL <= res.min_u1 and res.peak_u1 <= hi + TOL
    u = res.inputs[np.isfinite(res.inputs[:, 0])]
    assert np.all(np.abs(u[:, 1]) <= ctrl.u2_bound + TOL) and np.all((lo - TOL <= u[:, 0]) & (u[:, 0] <= hi + TOL))


def test_default_bounds():
    assert TeelController().u2_bound == pytest.approx(3.0)
    assert TeelController().u1_range == pytest.approx((0.3, 3.4))
    assert BoundedController().u2_bound == pytest.approx(4.0)
    assert BoundedController().u1_range == pytest.approx((0.5, 3.0))
    assert BoundedController().theta_max == pytest.approx(np.pi / 4)


def documented_states(n=16, seed=0):
    """The convergence set: Sobol-free uniform sample, x, y ∈ [−5, 5], |θ| ≤ 1.2,
    ẋ, ẏ, θ̇ ∈ [−2, 2], plus the paper's example."""
    rng = np.random.default_rng(seed)
    X = np.c_[rng.uniform(-5, 5, (n, 2)), rng.uniform(-1.2, 1.2, n), rng.uniform(-2, 2, (n, 3))]
    return np.vstack([PAPER_X0, X])


@pytest.mark.parametrize("cls", CONTROLLERS, ids=IDS)
def test_converges_from_documented_states_and_keeps_bounds(cls):
    ctrl = cls()
    X = documented_states()
    res = pvtol.simulate(X, 400.0, controller=ctrl, converge_tol=1e-3, t_eval=[0.0, 400.0])
    assert res.status_counts()["converged"] == len(X), res.status_names
    lo, hi = ctrl.u1_range
    assert np.all(res.peak_u2 <= ctrl.u2_bound + TOL)
    assert np.all(res.min_u1 >= lo - TOL) and np.all(res.peak_u1 <= hi + TOL)


@pytest.mark.parametrize("cls", CONTROLLERS, ids=IDS)
@pytest.mark.parametrize("eps", [0.0, 0.1, 0.3])
def test_paper_example_converges_with_eps(cls, eps):
    res = pvtol.simulate(PAPER_X0, 200.0, eps=eps, controller=cls(), converge_tol=1e-3, t_eval=[0.0, 200.0])
    assert res.status == pvtol.Status.CONVERGED


@pytest.mark.parametrize("cls", CONTROLLERS, ids=IDS)
def test_other_hover_point(cls):
    ctrl = cls(target=(3.0, -2.0))
    res = pvtol.simulate([0.0, 0.0, 0.3, 0.0, 0.0, 0.0], 200.0, controller=ctrl, converge_tol=1e-4, t_eval=[0, 200])
    assert res.status == pvtol.Status.CONVERGED
    assert res.final_norm < 1e-4  # ‖state − (3, −2, 0, 0, 0, 0)‖ (samples after an early stop are NaN)


@pytest.mark.parametrize("cls", CONTROLLERS, ids=IDS)
def test_paper_example_with_thrust_in_0_4(cls):
    """The thrust never leaves [0, 4] by construction, so the actuator limit changes nothing."""
    kw = dict(controller=cls(), converge_tol=1e-3, t_eval=[0.0, 200.0])
    free = pvtol.simulate(PAPER_X0, 200.0, **kw)
    lim = pvtol.simulate(PAPER_X0, 200.0, u_min=(0, -np.inf), u_max=(4, np.inf), **kw)
    assert lim.status == pvtol.Status.CONVERGED
    assert free.min_u1 > 0 and free.peak_u1 < 4
    assert lim.t_end == free.t_end and lim.final_norm == free.final_norm


def test_nesting_conditions_are_validated():
    with pytest.raises(PvtolInputError, match="less than half"):
        TeelController(levels=(0.4, 0.65, 1.4, 3.0))
    with pytest.raises(PvtolInputError, match="4 numbers"):
        TeelController(levels=(0.1, 0.3, 1.0))
    with pytest.raises(PvtolInputError, match="thrust stays positive"):
        TeelController(altitude_levels=(0.4, 1.0))
    with pytest.raises(PvtolInputError, match="cos_min"):
        TeelController(cos_min=1.5)
    with pytest.raises(PvtolInputError, match="less than half"):
        BoundedController(theta_levels=(2.0, 3.0))
    with pytest.raises(PvtolInputError, match="y_level"):
        BoundedController(y_level=1.0)
    with pytest.raises(PvtolInputError, match="cos_min"):
        BoundedController(cos_min=0.9)
    with pytest.raises(PvtolInputError, match="k_p must be > 0"):
        BoundedController(kx=(-1.0, 1.0))
    with pytest.raises(PvtolInputError, match="model"):
        TeelController(model={"gravity": 1})


@pytest.mark.parametrize("name", IDS)
def test_registered_and_serializable(name):
    ctrl = make(name)
    assert ctrl.name == name
    d = json.loads(json.dumps(ctrl.to_dict()))
    assert d["name"] == name and d["target"] == [0.0, 0.0] and "bounds" in d
    assert make(name, target=(1.0, 2.0)).target == (1.0, 2.0)


@pytest.mark.parametrize("name", IDS)
def test_result_metadata_round_trip(name, tmp_path):
    res = pvtol.simulate(PAPER_X0, 5.0, controller=name)
    path = res.save(tmp_path / "run.npz")
    back = pvtol.SimulationResult.load(path)
    np.testing.assert_array_equal(back.states, res.states)


@pytest.mark.parametrize("name", IDS)
def test_cli_simulate(name, capsys):
    from pvtol.cli.main import main

    rc = main(["simulate", "--x0", "2,4,1.0471975511965976,3,1,1", "--controller", name, "--t-final", "60"])
    assert rc == 0
    assert capsys.readouterr().out.strip()
