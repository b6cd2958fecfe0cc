"""Three static state feedbacks: the paper's law in Olfati-Saber's coordinates (paper-eps), LQR at
hover (lqr) and the reconstruction of Olfati-Saber's global law (olfati-saber).

For each: its linearization at hover (complex step on its NumPy source, and the margin analysis's
differences of the compiled law) has the poles its design says; it converges from a documented
set of states for ε = 0 and for the ε it claims to handle; it stabilizes a hover point other
than the origin; `pvtol simulate` and `pvtol margin` run with it; bad options are refused.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import PAPER_X0
from scipy.linalg import solve_continuous_are

import pvtol
from pvtol import Params, PvtolInputError
from pvtol.analysis.closed_form import second_order_free_response
from pvtol.analysis.margin import closed_loop_jacobian, gain_matrix, stability_interval
from pvtol.cli.main import main
from pvtol.controllers import (
    LQRController,
    OlfatiSaberController,
    OlfatiSaberGains,
    PaperController,
    PaperEpsController,
    available,
    make,
)
from pvtol.controllers.lqr import lqr_input
from pvtol.controllers.olfati_saber import olfati_saber_terms
from pvtol.controllers.paper_eps import paper_eps_terms
from pvtol.model import linearize, to_olfati_saber

NAMES = ("paper-eps", "lqr", "olfati-saber")

#: documented initial states. LQR is local: a neighbourhood of hover. The paper-eps law: the
#: paper's example and states up to |θ| = 1.4 (its domain is |θ| < π/2). Olfati-Saber: global,
#: so states upside down and far away too.
NEAR_HOVER = np.array(
    [
        [1.0, -1.0, 0.3, 0.5, 0.2, -0.1],
        [-2.0, 1.5, -0.4, 0.0, -0.5, 0.3],
        [0.5, 0.5, 0.0, -1.0, 1.0, 0.0],
        [0.0, 0.0, 0.5, 0.0, 0.0, -0.5],
    ]
)
WIDE = np.array(
    [
        PAPER_X0,
        [-5.0, 3.0, -1.4, 2.0, -2.0, 3.0],
        [8.0, -6.0, 1.4, -3.0, 4.0, -2.0],
        [0.0, 0.0, 1.0, 0.0, 0.0, 5.0],
    ]
)
GLOBAL = np.vstack(
    [
        WIDE,
        [
            [3.0, -4.0, 3.1, 2.0, 1.0, -1.0],  # upside down
            [-15.0, 10.0, -2.5, 5.0, -5.0, 4.0],
            [10.0, 20.0, 6.0, -8.0, 3.0, 0.0],  # θ0 = 6 rad: turns back to 0, not to 2π
        ],
    ]
)


def complex_step_gain(terms_fn, ref, params, h=1e-30):
    """∂(u1, u2)/∂state of a law's NumPy source at ref, exact to rounding (no subtraction)."""
    K = np.zeros((2, 6))
    for j in range(6):
        s = ref.astype(complex)
        s[j] += 1j * h
        u = terms_fn(*s, *params)[:2]
        K[:, j] = [np.imag(v) / h for v in u]
    return K


def source_gain(ctrl):
    ref = ctrl.reference_state
    if isinstance(ctrl, LQRController):
        return complex_step_gain(lambda *a: lqr_input.py_func(*a[:9], np.asarray(a[9:])), ref, ctrl.params_array())
    fn = {PaperEpsController: paper_eps_terms, OlfatiSaberController: olfati_saber_terms}[type(ctrl)]
    return complex_step_gain(fn.py_func, ref, ctrl.params_array())


def designed_char_poly(ctrl):
    """The characteristic polynomial the design puts at hover, for the plant with the nominal ε."""
    if isinstance(ctrl, LQRController):
        return np.poly(ctrl.closed_loop_matrix())
    if isinstance(ctrl, PaperEpsController):
        g = ctrl.gains
        pairs = (g.y, g.x, g.nu)  # in (z, w) the paper's structure: y loop × (x, ν1) cascade
        poly = np.array([1.0])
        for a, b in pairs:
            poly = np.polymul(poly, [1.0, a, b])
        return poly
    g = ctrl.gains
    poly = np.array([1.0])
    for a, b in (g.z, g.w, g.theta):
        poly = np.polymul(poly, [1.0, a, b])
    return poly


CONTROLLERS = {
    "paper-eps": [
        PaperEpsController(),
        PaperEpsController(model=Params(eps=0.3)),
        PaperEpsController(gains={"y": (3, 2), "x": (2, 1.5), "nu": (5, 6)}, model=Params(eps=-0.2)),
    ],
    "lqr": [
        LQRController(),
        LQRController(model=Params(eps=0.1)),
        LQRController(Q=(10, 10, 1, 1, 1, 1), R=(1, 4), model=Params(eps=0.2, gravity=9.81)),
    ],
    "olfati-saber": [
        OlfatiSaberController(),
        OlfatiSaberController(model=Params(eps=1.0)),
        OlfatiSaberController(
            gains={"z": (3, 2), "w": (1.5, 1), "theta": (6, 9)},
            limits=(1, 0.8),
            speeds=(1, 3),
            model=Params(eps=0.3, gravity=2.0),
        ),
    ],
}


# ---------------------------------------------------------------- registry


def test_registered_by_name():
    for name in NAMES:
        assert name in available()
        ctrl = make(name)
        assert ctrl.name == name and ctrl.n_states == 0
        np.testing.assert_allclose(ctrl(ctrl.reference_state), [1.0, 0.0], atol=1e-15)  # hover input
        assert json.loads(json.dumps(ctrl.to_dict()))["name"] == name


# ---------------------------------------------------------------- linearization at hover


@pytest.mark.parametrize("name", NAMES)
def test_linearization_at_hover_is_the_design_and_hurwitz(name):
    """For the plant with the nominal ε: J = A + B K, K by complex step on the law's NumPy source,
    has the designed characteristic polynomial; the margin analysis's K (differences of the
    compiled law, O(h⁴)) agrees."""
    for ctrl in CONTROLLERS[name]:
        K = source_gain(ctrl)
        np.testing.assert_allclose(gain_matrix(ctrl), K, atol=1e-7)
        A, B = linearize(ctrl.model)
        J = A + B @ K
        np.testing.assert_allclose(np.poly(J), designed_char_poly(ctrl), rtol=1e-9, atol=1e-9)
        assert np.max(np.linalg.eigvals(J).real) < 0
        if ctrl.model.gravity == 1.0:
            J_margin = closed_loop_jacobian(ctrl.model.eps, ctrl)
            assert np.max(np.linalg.eigvals(J_margin).real) < 0


def test_default_poles():
    """Defaults: paper-eps and olfati-saber have all six poles at −1, like the paper's law; LQR with
    Q = I, R = I has Butterworth poles of radius 1 (2nd order for y, 4th order for x–θ)."""
    for name in ("paper-eps", "olfati-saber"):
        ctrl = make(name)
        J = closed_loop_jacobian(0.0, ctrl, K=source_gain(ctrl))
        np.testing.assert_allclose(np.poly(J), np.poly(-np.ones(6)), atol=1e-12)
    ev = np.linalg.eigvals(make("lqr").closed_loop_matrix())
    np.testing.assert_allclose(np.abs(ev), 1.0, atol=1e-9)
    angles = np.sort(np.round(np.degrees(np.abs(np.angle(-ev))), 6))  # from the negative real axis
    np.testing.assert_allclose(angles, [18, 18, 30, 30, 54, 54], atol=1e-6)


def test_lqr_gain_is_the_riccati_solution():
    ctrl = LQRController(
        Q=np.diag([2.0, 3.0, 1.0, 1.0, 0.5, 0.5]), R=(1.0, 2.0), model=Params(eps=0.1), target=(1.0, -2.0)
    )
    A, B = linearize(Params(eps=0.1))
    P = solve_continuous_are(A, B, np.diag([2.0, 3.0, 1.0, 1.0, 0.5, 0.5]), np.diag([1.0, 2.0]))
    K = np.linalg.solve(np.diag([1.0, 2.0]), B.T @ P)
    np.testing.assert_allclose(ctrl.gain, K, rtol=1e-12, atol=1e-12)
    s = np.random.default_rng(3).normal(size=(5, 6))
    want = np.array([1.0, 0.0]) - (s - ctrl.reference_state) @ K.T  # u = u_hover − K (s − s*)
    np.testing.assert_allclose(ctrl(s), want, rtol=1e-13, atol=1e-13)


# ---------------------------------------------------------------- paper-eps: exactness


def test_paper_eps_with_eps_zero_is_the_paper_law_to_the_bit(rng):
    X = np.column_stack([rng.uniform(-10, 10, (200, 2)), rng.uniform(-1.5, 1.5, 200), rng.uniform(-5, 5, (200, 3))])
    for kw in ({}, {"gains": {"y": (3, 2), "x": (1, 0.5), "nu": (4, 4)}, "target": (1.0, -2.0)}):
        assert np.array_equal(PaperEpsController(**kw)(X), PaperController(**kw)(X))
    a = pvtol.simulate(PAPER_X0, 20.0, eps=0.3, controller="paper-eps")
    b = pvtol.simulate(PAPER_X0, 20.0, eps=0.3, controller="paper")
    assert np.array_equal(a.states, b.states) and np.array_equal(a.inputs, b.inputs)


def test_paper_eps_has_the_paper_closed_forms_in_z_w_for_its_eps():
    """Plant ε = model ε = 0.3 (and a hover target off the origin): w(t) follows the paper's y loop
    and ν1(t) (of z, ż, θ, θ̇) its ν1 loop, in closed form — what the paper law has only for ε = 0."""
    for ctrl, x0 in (
        (PaperEpsController(model=Params(eps=0.3)), PAPER_X0),
        (
            PaperEpsController(
                model=Params(eps=0.3), gains={"y": (3, 2), "x": (2, 1), "nu": (2, 2)}, target=(1.0, -2.0)
            ),
            np.array([-3.0, 2.0, -1.2, 1.0, -2.0, 2.0]),
        ),
    ):
        t = np.linspace(0.0, 20.0, 201)
        res = pvtol.simulate(x0, 20.0, eps=0.3, controller=ctrl, t_eval=t, rtol=1e-11, atol=1e-12)
        zw, zw0 = to_olfati_saber(res.states, 0.3), to_olfati_saber(x0, 0.3)
        ay, by = ctrl.gains.y
        w, wd = second_order_free_response(ay, by, zw0[1] - ctrl.target[1], zw0[4], t)
        np.testing.assert_allclose(zw[:, 1] - ctrl.target[1], w, atol=1e-9)
        np.testing.assert_allclose(zw[:, 4], wd, atol=1e-9)
        T, T0 = ctrl.terms(res.states), ctrl.terms(x0)
        an, bn = ctrl.gains.nu
        nu, nud = second_order_free_response(an, bn, T0["nu1"], T0["nu1_dot"], t)
        np.testing.assert_allclose(T["nu1"], nu, atol=1e-8)
        np.testing.assert_allclose(T["nu1_dot"], nud, atol=1e-8)
    # the paper's own law on that plant does not have them: y is off its closed form
    res = pvtol.simulate(PAPER_X0, 20.0, eps=0.3, controller="paper", t_eval=t)
    y, _ = second_order_free_response(2, 1, PAPER_X0[1], PAPER_X0[4], t)
    assert np.abs(res.states[:, 1] - y).max() > 1e-2


# ---------------------------------------------------------------- olfati-saber: structure


def test_olfati_saber_attitude_error_is_linear_and_commands_are_bounded():
    """Plant ε = model ε = 1 (strong coupling): e = θ − θ_d follows ë = −a_θ ė − b_θ e in closed
    form from a state upside down; θ_d stays within arctan(l_z / (1 − l_w)) and the desired
    thrust F_w within g (1 ± l_w)."""
    ctrl = OlfatiSaberController(model=Params(eps=1.0))
    x0 = np.array([3.0, -4.0, 3.1, 2.0, 1.0, -1.0])
    t = np.linspace(0.0, 30.0, 301)
    res = pvtol.simulate(x0, 30.0, eps=1.0, controller=ctrl, t_eval=t, rtol=1e-11, atol=1e-12)
    T, T0 = ctrl.terms(res.states), ctrl.terms(x0)
    a, b = ctrl.gains.theta
    e, ed = second_order_free_response(a, b, x0[2] - T0["theta_d"], x0[5] - T0["theta_d_dot"], t)
    np.testing.assert_allclose(res.states[:, 2] - T["theta_d"], e, atol=1e-8)
    np.testing.assert_allclose(res.states[:, 5] - T["theta_d_dot"], ed, atol=1e-8)
    lz, lw = ctrl.limits
    assert np.all(np.abs(T["theta_d"]) < np.arctan(lz / (1 - lw)))
    assert np.all((T["F_w"] > 1 - lw) & (T["F_w"] < 1 + lw)) and np.all(np.abs(T["F_z"]) < lz)


# ---------------------------------------------------------------- convergence


@pytest.mark.parametrize(
    "name, states, cases, t_final",
    [
        ("paper-eps", WIDE, [(0.0, 0.0), (0.3, 0.3)], 60.0),
        ("lqr", NEAR_HOVER, [(0.0, 0.0), (0.1, 0.0), (0.1, 0.1), (-0.1, 0.0)], 60.0),
        ("olfati-saber", GLOBAL, [(0.0, 0.0), (0.3, 0.3), (1.0, 1.0)], 300.0),
    ],
)
def test_converges_from_the_documented_states(name, states, cases, t_final):
    """(plant ε, model ε) pairs: each controller for ε = 0 and for the ε it claims to handle
    (paper-eps: the known ε = 0.3; LQR: small ε, known or not; olfati-saber: known ε up to 1)."""
    cls = type(make(name))
    for eps, eps_model in cases:
        ctrl = cls(model=Params(eps=eps_model))
        res = pvtol.simulate(states, t_final, eps=eps, controller=ctrl, converge_tol=1e-6, t_eval=[t_final])
        assert np.all(res.status == pvtol.Status.CONVERGED), (eps, eps_model, res.status_names)


@pytest.mark.parametrize("name", NAMES)
def test_stabilizes_a_hover_point_off_the_origin(name):
    cls = type(make(name))
    target = (3.0, -2.0)
    ctrl = cls(target=target) if name != "lqr" else cls(target=target, model=Params(eps=0.1))
    x0 = np.array([2.0, -1.0, 0.3, 0.5, 0.2, -0.1])  # near the target, for the LQR
    res = pvtol.simulate(x0, 200.0, eps=ctrl.model.eps, controller=ctrl, t_eval=[200.0])
    assert res.status == pvtol.Status.FINISHED
    np.testing.assert_allclose(res.states[-1], [*target, 0, 0, 0, 0], atol=1e-6)
    np.testing.assert_allclose(ctrl(ctrl.reference_state), [1.0, 0.0], atol=1e-14)


def test_olfati_saber_handles_what_the_paper_law_cannot():
    """|θ0| ≥ π/2 is outside the domain of the paper's law and of paper-eps (refused), not of the
    olfati-saber law, which brings the aircraft back from θ0 = 2 rad."""
    x0 = np.array([0.0, 0.0, 2.0, 0.0, 0.0, 0.0])
    with pytest.raises(PvtolInputError, match="domain"):
        pvtol.simulate(x0, 10.0, controller="paper")
    with pytest.raises(PvtolInputError, match="domain"):
        pvtol.simulate(x0, 10.0, controller="paper-eps")
    res = pvtol.simulate(x0, 200.0, controller="olfati-saber", converge_tol=1e-6, t_eval=[200.0])
    assert res.status == pvtol.Status.CONVERGED


# ---------------------------------------------------------------- command line


@pytest.mark.parametrize("name", NAMES)
def test_cli_simulate_and_margin(name, tmp_path, capsys):
    out = tmp_path / "run.csv"
    assert (
        main(
            [
                "simulate",
                "--controller",
                name,
                "--x0",
                "1,1,0.3,0,0,0",
                "--t-final",
                "2",
                "--dt-out",
                "0.5",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert "finished" in capsys.readouterr().out
    assert out.read_text().splitlines()[0] == "t,x,y,theta,x_dot,y_dot,theta_dot,u1,u2"
    folder = tmp_path / "margin"
    assert main(["margin", "--controller", name, "--out", str(folder)]) == 0
    text = capsys.readouterr().out
    assert name in text and "agrees" in text
    data = json.loads((folder / "summary.json").read_text())
    assert data["controller"]["name"] == name


def test_margin_of_paper_eps_default_is_the_papers():
    """Default model ε = 0: the same law, so the same interval ε ∈ (−∞, 0.8)."""
    res = stability_interval("paper-eps")
    assert res.eps_min is None and abs(res.eps_max - 0.8) < 2e-4


# ---------------------------------------------------------------- validation


@pytest.mark.parametrize(
    "factory, needle",
    [
        (lambda: PaperEpsController(gains={"y": (2, -1)}), "not Hurwitz"),
        (lambda: PaperEpsController(gains={"q": (2, 1)}), "unknown loop"),
        (lambda: PaperEpsController(model=0.3), "model must be pvtol.Params"),
        (lambda: PaperEpsController(target=(0, np.nan)), "target y"),
        (lambda: LQRController(Q=(1, 1, 1)), "Q must be 6 diagonal weights"),
        (lambda: LQRController(Q=(1, 1, -1, 1, 1, 1)), "positive semidefinite"),
        (lambda: LQRController(R=(1, 0)), "R must be positive definite"),
        (lambda: LQRController(R=[[1, 2], [0, 1]]), "symmetric"),
        (lambda: LQRController(Q=(0, 1, 1, 1, 1, 1)), "Q"),  # x unseen: no stabilizing solution
        (lambda: LQRController(target=(1,)), "target must be a pair"),
        (lambda: OlfatiSaberController(gains={"theta": (0, 1)}), "not Hurwitz"),
        (lambda: OlfatiSaberController(gains=OlfatiSaberGains(z=(1, 2)), limits=(0.5, 1.0)), "l_w = 1.0 must be < 1"),
        (lambda: OlfatiSaberController(limits=(0.0, 0.5)), "l_z must be > 0"),
        (lambda: OlfatiSaberController(speeds=(1.0, -1.0)), "V_w must be > 0"),
        (lambda: OlfatiSaberController(gains=[1, 2]), "gains must be OlfatiSaberGains"),
    ],
)
def test_bad_options_are_refused(factory, needle):
    with pytest.raises(PvtolInputError, match=needle):
        factory()


def test_make_passes_options_and_refuses_unknown_ones():
    assert make("lqr", R=(2, 2)).R == ((2.0, 0.0), (0.0, 2.0))
    with pytest.raises(PvtolInputError, match="lqr"):
        make("lqr", gains=(1, 2))
