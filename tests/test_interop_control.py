"""python-control interop (pvtol.interop.control) and SimulationResult.to_pandas.

The exported plant linearizes as pvtol.model.linearize; the exported closed loops, integrated by
python-control at tight tolerances, fly the trajectories pvtol.simulate flies; python-control's
lqr on pvtol's linearization gives pvtol's LQR gain; results convert to TimeResponseData and
pandas with the right shapes, names and values; missing extras and bad arguments are clear errors.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from conftest import PAPER_X0

import pvtol
from pvtol import Params, PvtolInputError
from pvtol.controllers import HauserController, LQRController
from pvtol.model import INPUT_NAMES, STATE_NAMES, linearize, vector_field

ct = pytest.importorskip("control")  # a guard only: the test extra installs python-control
from pvtol.interop import control as IC  # noqa: E402

#: python-control's integration at tight tolerances (DOP853, as pvtol's default method)
TIGHT = dict(solve_ivp_method="DOP853", solve_ivp_kwargs=dict(rtol=1e-12, atol=1e-12))
T = np.linspace(0.0, 20.0, 201)
OFF_HOVER = (np.array([0.3, -0.2, 0.7, 0.5, -0.4, 0.9]), np.array([1.3, -0.4]))


# ---------------------------------------------------------------- the plant


def test_plant_has_named_signals_and_the_params_of_Params():
    plant = IC.plant_system(Params(eps=0.3, gravity=2.0))
    assert plant.state_labels == plant.output_labels == list(STATE_NAMES)
    assert plant.input_labels == list(INPUT_NAMES)
    assert plant.params == {"eps": 0.3, "gravity": 2.0, "drag": 0.0}  # every parameter, drag included
    assert plant.name == "pvtol" and IC.plant_system(name="aircraft").name == "aircraft"


def test_plant_dynamics_is_vector_field_and_params_can_be_passed_at_call_time():
    plant = IC.plant_system(Params(eps=0.3, gravity=2.0))
    x, u = OFF_HOVER
    np.testing.assert_array_equal(plant.dynamics(0.0, x, u), vector_field(x, u, Params(eps=0.3, gravity=2.0)))
    np.testing.assert_array_equal(
        plant.dynamics(0.0, x, u, params={"eps": -0.1}), vector_field(x, u, Params(eps=-0.1, gravity=2.0))
    )
    np.testing.assert_array_equal(plant.output(0.0, x, u), x)
    # a key that belongs to another block of an interconnection is not the plant's business
    np.testing.assert_array_equal(plant.dynamics(0.0, x, u, params={"k_other": 5.0}), plant.dynamics(0.0, x, u))


@pytest.mark.parametrize(
    "eps, drag, point",
    [(0.3, 0.0, "hover"), (0.3, 0.0, "off-hover"), (-0.7, 0.0, "off-hover"), (0.3, 0.25, "off-hover")],
)
def test_control_linearize_of_the_plant_equals_pvtol_linearize(eps, drag, point):
    """python-control differentiates numerically (forward differences, step 1e-6): equal to
    the analytic Jacobians up to that error, ~ step x second derivative (here below 1e-6)."""
    params = Params(eps=eps, drag=drag)
    x, u = (np.zeros(6), params.hover_input) if point == "hover" else OFF_HOVER
    lin = ct.linearize(IC.plant_system(params), x, u)
    A, B = linearize(params, x, u)
    np.testing.assert_allclose(lin.A, A, rtol=0, atol=2e-6)
    np.testing.assert_allclose(lin.B, B, rtol=0, atol=2e-6)
    np.testing.assert_allclose(lin.C, np.eye(6), atol=1e-12)
    # the parameters passed at linearization time are the ones used
    lin0 = ct.linearize(IC.plant_system(Params()), x, u, params={"eps": eps, "drag": drag})
    np.testing.assert_allclose(lin0.A, A, rtol=0, atol=2e-6)
    np.testing.assert_allclose(lin0.B, B, rtol=0, atol=2e-6)
    # the check can fail: ε moves the Jacobians by far more than the tolerance
    A0, B0 = linearize(Params(), x, u)
    assert max(np.abs(A - A0).max(), np.abs(B - B0).max()) > 0.2


# ---------------------------------------------------------------- controllers


def test_a_static_law_is_a_stateless_system_whose_output_is_the_law():
    law = IC.controller_system("paper")
    assert law.nstates == 0 and law.name == "paper"
    assert law.input_labels == list(STATE_NAMES) and law.output_labels == list(INPUT_NAMES)
    X = np.array([PAPER_X0, [0.3, -0.2, 0.7, 0.5, -0.4, 0.9], [-1.0, 2.0, -1.2, 0.0, 0.3, -2.0]])
    want = pvtol.PaperController()(X)
    for x, u in zip(X, want):
        np.testing.assert_array_equal(law.output(0.0, [], x), u)
    assert np.allclose(want[0], (-10.0, 8.901923788646684))  # u1(0) = -10 on the paper's example


def test_a_controller_with_own_states_has_them_and_their_derivatives():
    ctrl = HauserController(target=(1.0, -0.5), initial_thrust=1.3)
    law = IC.controller_system(ctrl, name="hauser_block")
    assert law.name == "hauser_block" and law.state_labels == ["xi", "xi_dot"] == list(ctrl.own_state_names)
    x, own = np.array([0.3, -0.2, 0.7, 0.5, -0.4, 0.9]), np.array([1.3, -0.2])
    terms = ctrl.terms(x, own)  # the law's expression through NumPy: an independent path
    np.testing.assert_allclose(law.output(0.0, own, x), [terms["u1"], terms["u2"]], rtol=1e-13)
    np.testing.assert_allclose(law.dynamics(0.0, own, x), [own[1], terms["xi_ddot"]], rtol=1e-13)
    np.testing.assert_array_equal(IC.initial_state(ctrl, x), [*x, 1.3, 0.0])


def test_every_registered_controller_exports_with_its_own_states():
    for name in pvtol.controllers.available():
        law = IC.controller_system(name)
        ctrl = pvtol.controllers.make(name)
        assert law.nstates == ctrl.n_states and law.ninputs == 6 and law.noutputs == 2
        assert IC.initial_state(name, np.zeros(6)).shape == (6 + ctrl.n_states,)


def _compare(controller, x0, eps, **limits):
    """input_output_response of the exported closed loop (the plant's eps passed at simulation
    time) against pvtol.simulate, both at rtol 1e-12: max |difference| of states and inputs."""
    loop = IC.closed_loop_system(controller, Params(), **limits)
    resp = ct.input_output_response(loop, T, 0, IC.initial_state(controller, x0), params={"eps": eps}, **TIGHT)
    ref = pvtol.simulate(x0, T[-1], eps=eps, controller=controller, rtol=1e-12, atol=1e-12, t_eval=T, **limits)
    assert resp.success and ref.status_names == "finished"
    assert loop.ninputs == 0 and loop.output_labels == list(STATE_NAMES + INPUT_NAMES)
    return loop, resp, ref


def test_closed_loop_paper_law_matches_simulate_on_the_paper_example():
    loop, resp, ref = _compare("paper", PAPER_X0, 0.3)
    assert loop.state_labels == list(STATE_NAMES)
    assert np.max(np.abs(resp.states.T - ref.states)) <= 1e-6
    assert np.max(np.abs(resp.outputs[6:].T - ref.inputs)) <= 1e-6
    assert np.max(np.abs(ref.states[:, 0])) > 10  # a real excursion, not a run that stays at hover


def test_closed_loop_with_controller_states_matches_simulate():
    loop, resp, ref = _compare("hauser", PAPER_X0, 0.3)
    assert loop.state_labels == list(STATE_NAMES) + ["xi", "xi_dot"]
    assert np.max(np.abs(resp.states.T - ref.states_all)) <= 1e-6  # plant and controller states
    assert np.max(np.abs(resp.outputs[6:].T - ref.inputs)) <= 1e-6


def test_closed_loop_with_actuator_limits_matches_simulate():
    lim = dict(u_min=(-12.0, -6.0), u_max=(12.0, 6.0))
    loop, resp, ref = _compare("paper", PAPER_X0, 0.0, **lim)
    assert "actuators" in loop.syslist_index
    u = resp.outputs[6:]
    assert np.max(u[0]) == 12.0 and np.min(u[1]) >= -6.0 and np.max(u[1]) == 6.0  # the limits act
    assert np.max(np.abs(resp.states.T - ref.states)) <= 1e-6
    assert np.max(np.abs(u.T - ref.inputs)) <= 1e-6


# ---------------------------------------------------------------- LQR


def test_control_lqr_on_pvtol_linearization_gives_pvtol_lqr_gain():
    """pvtol's LQR solves the Riccati equation of pvtol.model.linearize at hover with its Q, R."""
    Q, R = np.diag([10.0, 10.0, 1.0, 1.0, 1.0, 2.0]), np.diag([1.0, 4.0])
    for model, q, r in ((Params(), np.eye(6), np.eye(2)), (Params(eps=0.2, gravity=9.81), Q, R)):
        A, B = linearize(model)
        K, _, _ = ct.lqr(A, B, q, r)
        mine = LQRController(Q=q, R=r, model=model)
        np.testing.assert_allclose(K, mine.gain, rtol=1e-9, atol=1e-12)


def test_lqr_controller_from_a_given_gain_is_the_lqr_law():
    model = Params(eps=0.2)
    A, B = linearize(model)
    K, _, _ = ct.lqr(A, B, np.eye(6), np.eye(2))
    given = IC.lqr_controller(K, model=model, target=(1.0, 2.0))
    assert given.to_dict()["Q"] is None and np.array_equal(given.gain, K)
    x0 = [1.5, 1.7, 0.2, 0.1, 0.0, 0.0]
    a = pvtol.simulate(x0, 10.0, controller=given, eps=0.2)
    b = pvtol.simulate(x0, 10.0, controller=LQRController(model=model, target=(1.0, 2.0)), eps=0.2)
    assert np.max(np.abs(a.states - b.states)) < 1e-12
    s = np.array([0.3, -0.2, 0.7, 0.5, -0.4, 0.9])
    want = model.hover_input - K @ (s - [1.0, 2.0, 0, 0, 0, 0])
    np.testing.assert_allclose(IC.controller_system(given).output(0.0, [], s), want, rtol=1e-13)


@pytest.mark.parametrize(
    "K, match",
    [(np.zeros((2, 6)), "does not stabilize"), (np.ones((6, 2)), "2x6"), ([[np.nan] * 6] * 2, "finite"), ("K", "K")],
)
def test_lqr_controller_refuses_a_bad_gain(K, match):
    with pytest.raises(PvtolInputError, match=match):
        IC.lqr_controller(K)


def test_lqr_weights_and_a_gain_together_are_refused():
    with pytest.raises(PvtolInputError, match="not both"):
        LQRController(Q=[1] * 6, fixed_gain=LQRController().gain)


# ---------------------------------------------------------------- results


@pytest.fixture(scope="module")
def single():
    return pvtol.simulate(PAPER_X0, 5.0, controller="hauser", t_eval=np.linspace(0, 5, 11))


@pytest.fixture(scope="module")
def batch():
    """Two trajectories, the second converged early: NaN after its end."""
    X = np.array([PAPER_X0, [0.001, 0.0, 0.0, 0.0, 0.0, 0.0]])
    res = pvtol.simulate(X, 5.0, eps=[0.3, 0.1], converge_tol=1e-2, t_eval=np.linspace(0, 5, 11))
    assert res.status_names == ["finished", "converged"]
    return res


def test_to_timeresponse_single(single):
    tr = IC.to_timeresponse(single)
    assert isinstance(tr, ct.TimeResponseData) and tr.ntraces == 0
    assert tr.output_labels == list(STATE_NAMES) and tr.input_labels == list(INPUT_NAMES)
    assert tr.state_labels == list(STATE_NAMES) + ["xi", "xi_dot"]
    assert tr.outputs.shape == (6, 11) and tr.states.shape == (8, 11) and tr.inputs.shape == (2, 11)
    np.testing.assert_array_equal(tr.time, single.t)
    np.testing.assert_array_equal(tr.outputs, single.states.T)  # (state, time): the transpose
    np.testing.assert_array_equal(tr.states, single.states_all[0].T)
    np.testing.assert_array_equal(tr.inputs, single.inputs.T)
    np.testing.assert_array_equal(tr.outputs["theta"], single.states[:, 2])  # signals by name
    np.testing.assert_array_equal(tr.states["xi"], single.controller_states[:, 0])
    assert tr.success and tr.message == "finished 1" and tr.params == {"eps": 0.0, "gravity": 1.0, "drag": 0.0}
    t, y = tr
    assert t is tr.time and y.shape == (6, 11)


def test_to_timeresponse_batch_is_multi_trace(batch):
    tr = IC.to_timeresponse(batch)
    assert tr.ntraces == 2 and tr.trace_labels == ["trajectory 0", "trajectory 1"]
    assert tr.outputs.shape == (6, 2, 11) and tr.states.shape == (6, 2, 11) and tr.inputs.shape == (2, 2, 11)
    np.testing.assert_array_equal(tr.outputs, np.moveaxis(batch.states, -1, 0))
    np.testing.assert_array_equal(tr.inputs, np.moveaxis(batch.inputs, -1, 0))
    ended = batch.t > batch.t_end[1]
    assert ended.any() and np.all(np.isnan(tr.outputs[:, 1, ended])) and np.all(np.isfinite(tr.outputs[:, 0]))
    np.testing.assert_array_equal(tr.params["eps"], [0.3, 0.1])
    assert tr.success and tr.message == "finished 1, converged 1"


def test_to_timeresponse_reports_failure_and_checks_its_arguments(batch):
    failed = pvtol.simulate([0, 0, 1.5, 0, 0, 30], 2.0, t_eval=[0, 1, 2], diverge_bound=10.0)
    tr = IC.to_timeresponse(failed)
    assert not tr.success and tr.message == "diverged 1"
    with pytest.raises(PvtolInputError, match="SimulationResult"):
        IC.to_timeresponse(np.zeros((3, 6)))
    with pytest.raises(PvtolInputError, match="controller_state_names must be 0 strings"):
        IC.to_timeresponse(batch, controller_state_names=["xi"])
    hauser = pvtol.simulate(PAPER_X0, 1.0, controller="hauser", t_eval=[0.0, 1.0])
    assert IC.to_timeresponse(hauser, controller_state_names=("a", "b")).state_labels[-2:] == ["a", "b"]
    with pytest.raises(PvtolInputError, match="controller_state_names must be 2 strings"):
        IC.to_timeresponse(hauser, controller_state_names="ab")  # a string is not a list of names


def test_to_pandas_single(single):
    pd = pytest.importorskip("pandas")
    df = single.to_pandas()
    assert isinstance(df, pd.DataFrame) and df.shape == (11, 8)
    assert list(df.columns) == list(STATE_NAMES + INPUT_NAMES) and df.index.name == "t"
    np.testing.assert_array_equal(df.index.to_numpy(), single.t)
    np.testing.assert_array_equal(df[list(STATE_NAMES)].to_numpy(), single.states)
    np.testing.assert_array_equal(df[["u1", "u2"]].to_numpy(), single.inputs)


def test_to_pandas_batch(batch, tmp_path):
    pd = pytest.importorskip("pandas")
    df = batch.to_pandas()
    assert df.shape == (22, 8) and df.index.names == ["trajectory", "t"]
    for i in range(2):
        part = df.loc[i]
        np.testing.assert_array_equal(part.index.to_numpy(), batch.t)
        np.testing.assert_array_equal(part[list(STATE_NAMES)].to_numpy(), batch.states[i])
        np.testing.assert_array_equal(part[["u1", "u2"]].to_numpy(), batch.inputs[i])
        pd.testing.assert_frame_equal(part, batch.trajectory(i).to_pandas())
    after = df.loc[1].index > batch.t_end[1]
    assert after.any() and df.loc[1][after].isna().all().all() and not df.loc[0].isna().any().any()
    # reset_index() is the tidy frame of the CSV
    batch.to_csv(tmp_path / "b.csv")
    csv = pd.read_csv(tmp_path / "b.csv")
    tidy = df.reset_index()
    assert list(tidy.columns) == list(csv.columns)
    np.testing.assert_allclose(tidy.to_numpy(dtype=float), csv.to_numpy(dtype=float), rtol=1e-9, equal_nan=True)


# ---------------------------------------------------------------- errors


def test_missing_python_control_names_the_extra(monkeypatch, single):
    monkeypatch.setitem(sys.modules, "control", None)  # as if python-control were not installed
    for call in (
        IC.plant_system,
        lambda: IC.controller_system("paper"),
        lambda: IC.closed_loop_system("paper"),
        lambda: IC.to_timeresponse(single),
    ):
        with pytest.raises(ImportError, match=r'pip install "pvtol\[control\]"'):
            call()


def test_missing_pandas_names_the_extra(monkeypatch, single):
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(ImportError, match=r'to_pandas\(\) needs .*pip install "pvtol\[pandas\]"'):
        single.to_pandas()


def test_import_loads_neither_python_control_nor_pandas():
    code = (
        "import sys, pvtol, pvtol.interop.control; print(sorted(m for m in ('control', 'pandas') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_bad_arguments_are_clear_errors():
    with pytest.raises(PvtolInputError, match="unknown controller 'pid'; valid: bounded, flatness"):
        IC.controller_system("pid")
    with pytest.raises(PvtolInputError, match="unknown controller"):
        IC.closed_loop_system("pid")
    with pytest.raises(PvtolInputError, match=r"params must be pvtol.Params"):
        IC.plant_system({"eps": 0.3})
    with pytest.raises(PvtolInputError, match=r"name must be a non-empty string without '.'"):
        IC.plant_system(name="a.b")
    with pytest.raises(PvtolInputError, match="u_min"):
        IC.closed_loop_system("paper", u_min=(1.0,))
    with pytest.raises(PvtolInputError, match=r"theta = 1.6 .* outside the paper law's domain"):
        IC.initial_state("paper", [0, 0, 1.6, 0, 0, 0])
    with pytest.raises(PvtolInputError, match="eps must be finite"):
        IC.plant_system().dynamics(0.0, np.zeros(6), [1.0, 0.0], params={"eps": float("nan")})


def test_a_law_evaluated_outside_its_domain_raises_naming_the_time():
    law = IC.controller_system("paper")
    with pytest.raises(
        PvtolInputError, match=r"at t = 2\.5: the trajectory left the law's domain: theta = 1\.6 is outside "
    ) as exc:
        law.output(2.5, [], [0, 0, 1.6, 0, 0, 0])
    message = str(exc.value)
    assert "start from" not in message and "X0" in message and "time span T" in message and "left_domain" in message
    loop = IC.closed_loop_system("paper")  # from y0 = 40 the attitude reaches pi/2 (the README's edge)
    with pytest.raises(PvtolInputError, match="outside the paper law's domain"):
        ct.input_output_response(
            loop, T, 0, IC.initial_state("paper", [0, 40, 1.0, 0, 0, 0]), solve_ivp_method="DOP853"
        )
