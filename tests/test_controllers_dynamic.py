"""The dynamic-extension controllers: ``hauser`` (Hauser, Sastry & Meyer 1992) and ``flatness``
(Martin, Devasia & Paden 1996). Both carry the controller states (ξ, ξ̇) of a doubly extended
thrust; the simulator integrates them after the plant's six states."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import symbolic

import pvtol
from pvtol import PvtolInputError
from pvtol.controllers import FlatnessController, FlatnessGains, HauserController, HauserGains, make
from pvtol.controllers.flatness import flatness_terms
from pvtol.controllers.hauser import hauser_terms
from pvtol.model.dynamics import accelerations

DEFAULT_POLY8 = np.poly([-1.0] * 8)  # (s + 1)⁸: both outputs' (s + 1)⁴


# ---------------------------------------------------------------- symbolic: the closed-loop identities


def _lie_chain(terms, extra, eps_plant, outputs):
    """For the closed loop (plant with eps_plant, the law's own u and ξ̈): per output, its
    Lie derivatives [h, ḣ, ḧ, h⃛, h⁽⁴⁾] along the closed-loop field, and the law's (v1, v2)."""
    import sympy as sp

    S = sp.symbols("x y theta x_dot y_dot theta_dot xi xi_dot", real=True)
    K = sp.symbols("a3 a2 a1 a0 b3 b2 b1 b0", positive=True)
    u1, u2, xidd, v1, v2 = symbolic(terms)(*S, *K, *extra)
    acc = symbolic(accelerations)(S[2], u1, u2, eps_plant, extra[0])
    F = [S[3], S[4], S[5], *acc, S[7], xidd]

    def lie(h):
        return sum(sp.diff(h, s) * f for s, f in zip(S, F))

    chains = []
    for out in outputs(*S):
        d = [out]
        for _ in range(4):
            d.append(lie(d[-1]))
        chains.append(d)
    return chains, (v1, v2), (K[:4], K[4:])


def _assert_linear(chains, v, k, targets):
    import sympy as sp

    for d, vi, ki, tgt in zip(chains, v, k, targets):
        assert sp.simplify(d[4] - vi) == 0  # h⁽⁴⁾ = v
        # and v is the linear law on the true derivatives: e⁽⁴⁾ + k3 e⁽³⁾ + k2 ë + k1 ė + k0 e = 0
        assert sp.simplify(d[4] + ki[0] * d[3] + ki[1] * d[2] + ki[2] * d[1] + ki[3] * (d[0] - tgt)) == 0


def test_hauser_linearizes_x_y_on_the_eps0_model():
    import sympy as sp

    g, xs, ys = sp.symbols("g x_s y_s", real=True)
    chains, v, k = _lie_chain(hauser_terms, (g, xs, ys), 0, lambda x, y, *rest: (x, y))
    _assert_linear(chains, v, k, (xs, ys))


def test_hauser_is_only_approximate_for_eps_nonzero():
    import sympy as sp

    g, xs, ys, eps = sp.symbols("g x_s y_s epsilon", real=True)
    chains, v, _ = _lie_chain(hauser_terms, (g, xs, ys), eps, lambda x, y, *rest: (x, y))
    err = chains[0][4] - v[0]  # x⁽⁴⁾ − v1 on the plant with ε
    assert sp.simplify(err.subs(eps, 0)) == 0
    point = dict(zip(sorted(err.free_symbols - {eps}, key=str), [sp.Rational(k, 7) for k in range(1, 30)]))
    assert abs(float(err.subs(point).subs(eps, sp.Rational(1, 10)))) > 1e-6  # O(ε): "slightly non-minimum phase"


def test_flatness_linearizes_the_flat_output_for_any_eps():
    import sympy as sp

    g, eps, zs, ws = sp.symbols("g epsilon z_s w_s", real=True)
    chains, v, k = _lie_chain(
        flatness_terms, (g, eps, zs, ws), eps, lambda x, y, th, *rest: (x - eps * sp.sin(th), y + eps * sp.cos(th))
    )
    _assert_linear(chains, v, k, (zs, ws))


# ---------------------------------------------------------------- hover: equilibrium and linearization


def _closed_loop(ctrl, eps, gravity=1.0):
    """The closed-loop field (plant + controller states) through the law's own source."""
    p = ctrl.params_array()

    def rhs(y):
        u = np.zeros(2)
        ds = np.zeros(8)
        assert ctrl.law.py_func(0.0, y, p, u, ds) == 0
        a = accelerations.py_func(y[2], u[0], u[1], eps, gravity)
        return np.array([*y[3:6], *a, *ds[6:]])

    return rhs


def _hover(ctrl):
    return np.array([*ctrl.reference_state, ctrl.model.gravity, 0.0])


def _jacobian(rhs, y0, h=1e-5):
    return np.column_stack([(rhs(y0 + h * e) - rhs(y0 - h * e)) / (2 * h) for e in np.eye(y0.size)])


CASES = [  # (controller, plant eps): each as it claims to work
    (HauserController(), 0.0),
    (HauserController(), 0.1),
    (HauserController(target=(1.0, 2.0)), 0.1),
    (FlatnessController(), 0.0),
    (FlatnessController(model=pvtol.Params(eps=0.3)), 0.3),
    (FlatnessController(model=pvtol.Params(eps=0.3, gravity=2.0), target=(-1.0, 3.0)), 0.3),
]


@pytest.mark.parametrize("ctrl, eps", CASES, ids=lambda c: getattr(c, "name", str(c)))
def test_hover_is_an_equilibrium_with_hurwitz_linearization(ctrl, eps):
    rhs = _closed_loop(ctrl, eps, ctrl.model.gravity)
    y0 = _hover(ctrl)
    assert np.array_equal(rhs(y0), np.zeros(8))
    J = _jacobian(rhs, y0)
    assert np.max(np.linalg.eigvals(J).real) < -0.1
    if ctrl.name == "flatness" or eps == 0:  # exactly linear in (z, w): all eight poles at −1
        np.testing.assert_allclose(np.poly(J), DEFAULT_POLY8, atol=1e-7)


def test_hauser_hover_linearization_is_the_paper_laws_on_the_x_theta_loop():
    # Pole placement on the single-input (x, ẋ, θ, θ̇) subsystem is unique, so at hover Hauser's
    # law with (s + 1)⁴ and the paper's with (s + 1)² loops agree there: polynomial
    # (s + 1)⁴ (s⁴ + 4(1 − ε) s³ + (6 − ε) s² + 4 s + 1), Hurwitz for ε < 0.8 as `pvtol margin` finds.
    ctrl = HauserController()
    for eps in (0.1, 0.3, 0.79, 0.81):
        J = _jacobian(_closed_loop(ctrl, eps), _hover(ctrl))
        np.testing.assert_allclose(
            np.poly(J), np.polymul(np.poly([-1.0] * 4), [1, 4 * (1 - eps), 6 - eps, 4, 1]), atol=1e-7
        )
        assert (np.max(np.linalg.eigvals(J).real) < 0) == (eps < 0.8)


# ---------------------------------------------------------------- simulation


def _box(n, seed=1):
    """The documented set: the paper's x0 and n uniform states in x, y ∈ [−3, 3], θ ∈ [−1, 1],
    ẋ, ẏ, θ̇ ∈ [−1, 1]."""
    hi = np.array([3.0, 3.0, 1.0, 1.0, 1.0, 1.0])
    return np.vstack([pvtol.PAPER_X0, np.random.default_rng(seed).uniform(-hi, hi, (n, 6))])


@pytest.mark.parametrize("ctrl, eps", CASES, ids=lambda c: getattr(c, "name", str(c)))
def test_converges_from_the_documented_set(ctrl, eps):
    X0 = _box(40) + np.r_[ctrl.target, 0, 0, 0, 0]
    res = pvtol.simulate(
        X0, 40.0, eps=eps, gravity=ctrl.model.gravity, controller=ctrl, converge_tol=1e-6, t_eval=[0.0, 40.0]
    )
    assert res.status_counts()["converged"] == len(X0), res.status_counts()
    assert np.all(res.final_norm < 1e-6)
    np.testing.assert_array_equal(res.controller_states[:, 0], [[ctrl.model.gravity, 0.0]] * len(X0))


def test_converges_to_a_hover_point_other_than_the_origin():
    for ctrl, eps in [
        (HauserController(target=(1.0, 2.0)), 0.1),
        (FlatnessController(model=pvtol.Params(eps=0.3), target=(1.0, 2.0)), 0.3),
    ]:
        res = pvtol.simulate([0.0, 0.0, 0.2, 0.0, 0.0, 0.0], 40.0, eps=eps, controller=ctrl, t_eval=[40.0])
        np.testing.assert_allclose(res.states[-1], [1.0, 2.0, 0, 0, 0, 0], atol=1e-5)
        np.testing.assert_allclose(res.controller_states[-1], [1.0, 0.0], atol=1e-5)  # ξ → g, ξ̇ → 0


def test_flatness_is_exact_only_for_its_nominal_eps():
    # designed for ε = 0.3: on the plant with ε = 0.3 the flat output obeys z⁽⁴⁾ = −(s+1)⁴-law, so z(t)
    # matches the closed form of the linear ODE; the ε = 0 design on the same plant does not.
    from scipy.linalg import expm

    x0 = np.array([1.0, -1.0, 0.3, 0.2, 0.1, -0.2])
    ctrl = FlatnessController(model=pvtol.Params(eps=0.3))
    res = pvtol.simulate(x0, 5.0, eps=0.3, controller=ctrl, t_eval=[0.0, 5.0], rtol=1e-11, atol=1e-12)
    th, thd, xi, xid = x0[2], x0[5], 1.0, 0.0
    e0 = np.array(
        [
            x0[0] - 0.3 * np.sin(th),
            x0[3] - 0.3 * np.cos(th) * thd,
            -np.sin(th) * xi,
            -np.cos(th) * thd * xi - np.sin(th) * xid,
        ]
    )
    A = np.array([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [-1, -4, -6, -4.0]])
    z5 = (expm(5.0 * A) @ e0)[0]
    x5, th5 = res.states[-1, 0], res.states[-1, 2]
    assert abs((x5 - 0.3 * np.sin(th5)) - z5) < 1e-8
    off = pvtol.simulate(x0, 5.0, eps=0.3, controller=FlatnessController(), t_eval=[0.0, 5.0], rtol=1e-11, atol=1e-12)
    assert abs((off.states[-1, 0] - 0.3 * np.sin(off.states[-1, 2])) - z5) > 1e-4


@pytest.mark.parametrize("hold", [0.0, 0.05])
def test_batch_equals_single_bit_for_bit_with_controller_states(hold):
    X0 = _box(9, seed=3)  # 10 ≥ the parallel threshold
    for ctrl, eps in [(HauserController(), 0.1), (FlatnessController(model=pvtol.Params(eps=0.3)), 0.3)]:
        batch = pvtol.simulate(X0, 8.0, eps=eps, controller=ctrl, hold=hold, t_eval=np.linspace(0, 8, 9))
        assert batch.controller_states.shape == (10, 9, 2)
        for i in range(len(X0)):
            one = pvtol.simulate(X0[i], 8.0, eps=eps, controller=ctrl, hold=hold, t_eval=np.linspace(0, 8, 9))
            assert np.array_equal(batch.states_all[i], one.states_all[0], equal_nan=True)
            assert np.array_equal(batch.inputs[i], one.inputs, equal_nan=True)


def test_u1_is_the_extended_thrust_state():
    X0 = _box(3, seed=4)
    for ctrl, eps in [(HauserController(), 0.0), (FlatnessController(model=pvtol.Params(eps=0.3)), 0.3)]:
        res = pvtol.simulate(X0, 3.0, eps=eps, controller=ctrl, t_eval=np.linspace(0, 3, 7))
        thd = res.states[..., 5]
        np.testing.assert_array_equal(res.inputs[..., 0], res.controller_states[..., 0] + ctrl.model.eps * thd * thd)


def test_singular_decoupling_matrix_is_out_of_domain():
    for ctrl in (HauserController(), FlatnessController(model=pvtol.Params(eps=0.3))):
        s = np.array([0.1, 0.2, 0.3, 0.0, 0.0, 0.1, 0.0, 0.5])
        assert ctrl.law(0.0, s, ctrl.params_array(), np.zeros(2), np.zeros(8)) == 1
        s[6] = np.nan
        assert ctrl.law(0.0, s, ctrl.params_array(), np.zeros(2), np.zeros(8)) == 1
        s[6] = 1e-3
        assert ctrl.law(0.0, s, ctrl.params_array(), np.zeros(2), np.zeros(8)) == 0


# ---------------------------------------------------------------- construction and the CLI


def test_gains_validation_and_poles():
    assert HauserGains().poles()["x"] == pytest.approx([-1.0] * 4, abs=1e-3)
    g = HauserGains.from_poles(x=[-1, -2, -1 + 1j, -1 - 1j])
    assert g.x == pytest.approx((5.0, 10.0, 10.0, 4.0))
    assert FlatnessGains.from_poles().z == (4.0, 6.0, 4.0, 1.0)
    with pytest.raises(PvtolInputError, match="Routh"):
        HauserGains(x=(1, 1, 1, 1))
    with pytest.raises(PvtolInputError, match="> 0"):
        FlatnessGains(w=(4, 6, -4, 1))
    with pytest.raises(PvtolInputError, match="four numbers"):
        HauserGains(y=(2, 1))
    with pytest.raises(PvtolInputError, match="conjugate"):
        HauserGains.from_poles(x=[-1, -2, -1 + 1j, -1 - 2j])
    with pytest.raises(PvtolInputError, match="negative real part"):
        FlatnessGains.from_poles(z=[-1, -1, -1, 0.5])
    with pytest.raises(PvtolInputError, match="unknown output"):
        HauserController(gains={"z": (4, 6, 4, 1)})
    with pytest.raises(PvtolInputError, match="initial_thrust"):
        FlatnessController(initial_thrust=0.0)
    with pytest.raises(PvtolInputError, match="model"):
        HauserController(model={"eps": 0.1})
    ctrl = make("flatness", gains={"z": (5, 10, 10, 4)}, model=pvtol.Params(eps=0.2), target=(1, 2))
    assert ctrl.gains.z == (5.0, 10.0, 10.0, 4.0) and ctrl.flat_target == (1.0, 2.2)


def test_initial_states_to_dict_and_saved_metadata(tmp_path):
    ctrl = HauserController(initial_thrust=1.5, target=(0.5, 0.0))
    np.testing.assert_array_equal(ctrl.initial_states(np.zeros((2, 6))), [[1.5, 0.0], [1.5, 0.0]])
    assert ctrl.domain_error(np.array([[0, 0, 3.0, 0, 0, 0]])) is None  # no restriction on θ
    d = ctrl.to_dict()
    assert d == {
        "name": "hauser",
        "gains": {"x": [4, 6, 4, 1], "y": [4, 6, 4, 1]},
        "model": {"eps": 0.0, "gravity": 1.0},
        "target": [0.5, 0.0],
        "initial_thrust": 1.5,
    }
    res = pvtol.simulate([0, 0, 0, 0, 0, 0], 1.0, controller=ctrl, t_eval=[0.0, 1.0])
    assert res.controller_states[0].tolist() == [1.5, 0.0]
    back = pvtol.SimulationResult.load(res.save(tmp_path / "run.npz"))
    np.testing.assert_array_equal(back.controller_states, res.controller_states)


@pytest.mark.parametrize("name", ["hauser", "flatness"])
def test_cli_simulate(name, capsys, tmp_path):
    from pvtol.cli.main import main

    assert (
        main(
            [
                "simulate",
                "--controller",
                name,
                "--x0",
                "2,4,1.0471975511965976,3,1,1",
                "--eps",
                "0.1",
                "--t-final",
                "30",
                "--out",
                str(tmp_path / "run.csv"),
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "finished" in out and (tmp_path / "run.csv").exists()
