"""The paper's law: its closed-loop identities proved symbolically on the package's own code,
the closed forms they imply checked against simulation, and the law's domain and gains."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from conftest import PAPER_X0, symbolic
from hypothesis import given
from hypothesis import strategies as st

import pvtol
from pvtol import PaperController, PaperGains, PvtolInputError
from pvtol.analysis.closed_form import paper_closed_form, second_order_free_response
from pvtol.controllers.paper import paper_law, paper_terms
from pvtol.model.dynamics import accelerations

STATE = sp.symbols("x y theta xd yd thd", real=True)
T_HALF = sp.Symbol("T", real=True)  # tan(θ/2)


def rational(expr):
    """expr with sin θ, cos θ replaced by their rational forms in T = tan(θ/2), cancelled.

    Every trigonometric function here is of θ alone, so an expression that cancels to 0 is
    identically 0 for every θ with cos(θ/2) ≠ 0, hence (by continuity) on |θ| < π/2."""
    th = STATE[2]
    sub = {sp.sin(th): 2 * T_HALF / (1 + T_HALF**2), sp.cos(th): (1 - T_HALF**2) / (1 + T_HALF**2)}
    return sp.cancel(sp.together(expr.subs(sub)))


def closed_loop(gains, g, target):
    """The law's terms and the ε = 0 closed-loop field, from the package's own functions."""
    ay, by, ax, bx, an, bn = gains
    xs, ys = target
    x, y, th, xd, yd, thd = STATE
    u1, u2, r1, r2, nu, nud = symbolic(paper_terms)(x, y, th, xd, yd, thd, ay, by, ax, bx, an, bn, g, xs, ys)
    xdd, ydd, thdd = symbolic(accelerations)(th, u1, u2, 0, g)
    field = (xd, yd, thd, xdd, ydd, thdd)

    def D(expr):
        """Time derivative along the closed loop."""
        return sum(sp.diff(expr, s) * f for s, f in zip(STATE, field))

    return dict(u1=u1, u2=u2, r1=r1, r2=r2, nu=nu, nud=nud, xdd=xdd, ydd=ydd, thdd=thdd, D=D)


GENERAL = (
    sp.symbols("a_y b_y a_x b_x a_nu b_nu", positive=True),
    sp.Symbol("g", positive=True),
    sp.symbols("x_s y_s", real=True),
)
DEFAULT = ((2, 1, 2, 1, 2, 1), 1, (0, 0))


@pytest.mark.parametrize("case", [GENERAL, DEFAULT], ids=["symbolic-gains", "paper-gains"])
def test_closed_loop_is_linear_in_y_and_nu1(case):
    """For ε = 0: ÿ = −a_y ẏ − b_y (y − y*), ν1's derivative is the law's ν̇1, and
    ν̈1 = −a_ν ν̇1 − b_ν ν1 — identities in the state, for any gains, gravity and target."""
    gains, g, (xs, ys) = case
    ay, by, ax, bx, an, bn = gains
    cl = closed_loop(gains, g, (xs, ys))
    x, y, th, xd, yd, thd = STATE
    D = cl["D"]
    assert rational(cl["ydd"] - (-ay * yd - by * (y - ys))) == 0
    assert rational(cl["ydd"] - cl["r2"]) == 0  # eq. (10): ÿ = r2
    assert rational(D(cl["nu"]) - cl["nud"]) == 0  # the law's ν̇1 is ν1's derivative
    assert rational(D(cl["nud"]) - (-an * cl["nud"] - bn * cl["nu"])) == 0  # eq. (16), corrected
    # eq. (9) corrected: ẍ = −tan θ (g + r2) = r1 (1 + r2/g) − ν1 (g + r2)  (eqs. 11–12)
    assert rational(cl["xdd"] - (-sp.sin(th) / sp.cos(th) * (g + cl["r2"]))) == 0
    assert rational(cl["xdd"] - (cl["r1"] * (1 + cl["r2"] / g) - cl["nu"] * (g + cl["r2"]))) == 0


def test_law_is_eq_17_as_printed():
    """With the paper's gains and g = 1 the package's u2 is eq. (17) as printed, with r1, ṙ1, r̈1
    the derivatives of r1 = −2ẋ − x along the ε = 0 closed loop (none involves u2)."""
    cl = closed_loop(*DEFAULT)
    x, y, th, xd, yd, thd = STATE
    r1 = -2 * xd - x
    assert rational(cl["r1"] - r1) == 0
    # derivatives along the field with θ̈ left free: r̈1 does not involve θ̈, hence not u2
    thdd = sp.Symbol("thdd")
    field = (xd, yd, thd, cl["xdd"], cl["ydd"], thdd)

    def D(expr):
        return sum(sp.diff(expr, s) * f for s, f in zip(STATE, field))

    r1d = D(r1)
    r1dd = D(r1d)
    assert not r1dd.has(thdd)
    tn = sp.sin(th) / sp.cos(th)
    sec2 = 1 + tn**2
    u2 = (-2 * thd**2 * tn * sec2 - r1dd - tn - r1 - 2 * sec2 * thd - 2 * r1d) / sec2
    assert rational(cl["u2"] - u2) == 0
    assert rational(cl["u1"] - (1 + (-2 * yd - y)) / sp.cos(th)) == 0  # eq. (8) corrected


def test_target_is_an_equilibrium_of_the_closed_loop():
    ctrl = PaperController(target=(1.5, -2.0), model=pvtol.Params(gravity=9.81))
    u = ctrl(ctrl.reference_state)
    np.testing.assert_allclose(u, [9.81, 0.0], atol=1e-15)
    res = pvtol.simulate(ctrl.reference_state, 10.0, controller=ctrl, gravity=9.81, eps=0.3)
    np.testing.assert_allclose(res.states, np.broadcast_to(ctrl.reference_state, res.states.shape), atol=1e-14)


# ------------------------------------------------------------------ closed forms vs simulation

CLOSED_FORM_X0 = [
    PAPER_X0,
    np.array([0.0, 0.0, 1.4, 0.0, 0.0, 0.0]),
    np.array([-3.0, 2.0, -0.8, 1.0, -2.0, 2.5]),
    np.array([5.0, -1.0, 0.2, -4.0, 3.0, -1.0]),
]


@pytest.mark.parametrize("x0", CLOSED_FORM_X0, ids=["paper", "steep", "left", "fast"])
@pytest.mark.parametrize(
    "ctrl",
    [
        PaperController(),
        PaperController(
            gains=PaperGains(y=(3, 2), x=(1.5, 0.5), nu=(4, 5)), model=pvtol.Params(gravity=2.0), target=(1.0, -1.0)
        ),
    ],
    ids=["paper-law", "other-gains"],
)
def test_simulation_matches_closed_form(x0, ctrl):
    """y(t) and ν1(t) of a simulated ε = 0 trajectory follow the closed form to 1e-8.

    y matches at the default tolerances (its error is ~1e-10); ν1 = tan θ + r1/g amplifies the
    θ error by sec²θ (≈ 400 near θ = 1.52 on the paper's trajectory), so this test uses rtol =
    1e-11, atol = 1e-12 for both."""
    t = np.linspace(0.0, 15.0, 76)
    g = ctrl.model.gravity
    res = pvtol.simulate(x0, 15.0, controller=ctrl, gravity=g, t_eval=t, rtol=1e-11, atol=1e-12)
    assert res.status == pvtol.Status.FINISHED
    cf = paper_closed_form(x0, t, ctrl)
    terms = ctrl.terms(res.states)
    np.testing.assert_allclose(res.states[:, 1], cf["y"], rtol=0, atol=1e-8)
    np.testing.assert_allclose(res.states[:, 4], cf["y_dot"], rtol=0, atol=1e-8)
    np.testing.assert_allclose(terms["nu1"], cf["nu1"], rtol=0, atol=1e-8)
    np.testing.assert_allclose(terms["nu1_dot"], cf["nu1_dot"], rtol=0, atol=1e-8)
    default = pvtol.simulate(x0, 15.0, controller=ctrl, gravity=g, t_eval=t)
    np.testing.assert_allclose(default.states[:, 1], cf["y"], rtol=0, atol=1e-8)


def test_closed_form_is_not_the_eps_plant():
    """The closed form is for ε = 0: with ε = 0.3 the simulated ν1 departs from it."""
    t = np.linspace(0.0, 10.0, 51)
    res = pvtol.simulate(PAPER_X0, 10.0, eps=0.3, t_eval=t)
    cf = paper_closed_form(PAPER_X0, t)
    assert np.max(np.abs(PaperController().terms(res.states)["nu1"] - cf["nu1"])) > 1e-2


def test_paper_closed_form_shapes_and_batch():
    t = np.linspace(0.0, 5.0, 11)
    X = np.stack(CLOSED_FORM_X0)
    batch = paper_closed_form(X, t)
    for i, x0 in enumerate(X):
        one = paper_closed_form(x0, t)
        for k in ("y", "y_dot", "nu1", "nu1_dot"):
            assert batch[k].shape == (len(X), t.size) and one[k].shape == t.shape
            np.testing.assert_array_equal(batch[k][i], one[k])
    assert batch["y"][0, 0] == PAPER_X0[1] and batch["y_dot"][0, 0] == PAPER_X0[4]


def test_paper_closed_form_validates():
    with pytest.raises(PvtolInputError, match="theta"):
        paper_closed_form([0, 0, np.pi / 2, 0, 0, 0], [0.0, 1.0])
    with pytest.raises(PvtolInputError, match="t must be >= 0"):
        paper_closed_form(PAPER_X0, [-1.0, 1.0])
    with pytest.raises(PvtolInputError, match="x0"):
        paper_closed_form([1.0, 2.0], [0.0])
    with pytest.raises(PvtolInputError, match="controller"):
        paper_closed_form(PAPER_X0, [0.0], controller="paper")


# --- second_order_free_response: against the matrix exponential, in every case


def _expm_response(a, b, q0, qd0, t):
    """exp(M t) (q0, q̇0) with M = [[0, 1], [−b, −a]], in 30-digit arithmetic (mpmath; scipy's
    expm loses ~1e-12 relative on the growing cases)."""
    import mpmath as mp

    with mp.workdps(30):
        M = mp.matrix([[0, 1], [-b, -a]])
        out = [mp.expm(M * mp.mpf(ti)) * mp.matrix([q0, qd0]) for ti in t]
        return np.array([[float(v[0]) for v in out], [float(v[1]) for v in out]])


@pytest.mark.parametrize(
    "a, b",
    [
        (2.0, 1.0),  # repeated root (the paper's gains)
        (3.0, 1.0),  # distinct real roots
        (1.0, 4.0),  # complex roots
        (0.0, 1.0),  # undamped
        (2.0, 1.0 + 1e-9),  # near-repeated, complex side
        (2.0, 1.0 - 1e-9),  # near-repeated, real side
        (-0.5, 2.0),  # unstable, complex
        (1.0, -2.0),  # saddle
        (-3.0, 1.0),  # unstable, distinct real roots
        (-1.0, -2.0),  # saddle, negative damping
        (0.0, -1.0),  # saddle, no damping
        (1.0, 0.0),  # one zero root
        (0.0, 0.0),  # double zero root: q = q0 + qd0 t
        (50.0, 1e-6),  # stiff, one very slow root
    ],
)
def test_second_order_free_response_matches_expm(a, b):
    t = np.linspace(0.0, 6.0, 13)
    q, qd = second_order_free_response(a, b, 1.3, -0.7, t)
    want = _expm_response(a, b, 1.3, -0.7, t)
    scale = 1.0 + np.abs(want)
    assert np.max(np.abs(q - want[0]) / scale[0]) < 1e-13
    assert np.max(np.abs(qd - want[1]) / scale[1]) < 1e-13


@given(st.floats(0.1, 5.0), st.floats(-1e-12, 1e-12), st.floats(-2, 2), st.floats(-2, 2))
def test_second_order_free_response_continuous_at_repeated_root(a, delta, q0, qd0):
    """Across b = a²/4 the solution moves by O(δ t³), never by a cancellation error (the
    textbook distinct-roots formula loses ~1e-16/√|δ| ≈ 1e-10 here)."""
    t = np.linspace(0.0, 8.0, 9)
    b = a * a / 4
    q, qd = second_order_free_response(a, b, q0, qd0, t)
    q2, qd2 = second_order_free_response(a, b + delta, q0, qd0, t)
    bound = abs(delta) * (1 + t**3) * (abs(q0) + abs(qd0) + 1) + 1e-14
    assert np.all(np.abs(q - q2) <= bound) and np.all(np.abs(qd - qd2) <= bound)


def test_second_order_free_response_scalar_time():
    q, qd = second_order_free_response(2.0, 1.0, 1.0, 0.0, 1.0)
    assert np.ndim(q) == 0 and np.ndim(qd) == 0
    np.testing.assert_allclose([q, qd], [2 * np.exp(-1.0), -np.exp(-1.0)], rtol=1e-15)  # (1 + t) e^{-t}, −t e^{-t}
    cf = paper_closed_form(PAPER_X0, 2.0)
    np.testing.assert_allclose(cf["y"], paper_closed_form(PAPER_X0, [0.0, 2.0])["y"][1], rtol=1e-15)


def test_second_order_free_response_large_times_do_not_overflow():
    t = np.array([0.0, 1e3, 1e5])
    q, qd = second_order_free_response(3.0, 1.0, 1.0, 0.0, t)  # overdamped: cosh(ωt) alone overflows
    assert np.all(np.isfinite(q)) and q[-1] == 0.0 and q[0] == 1.0


def test_second_order_free_response_validates():
    with pytest.raises(PvtolInputError, match="a must be finite"):
        second_order_free_response(np.nan, 1.0, 0.0, 0.0, [0.0])
    with pytest.raises(PvtolInputError, match="t"):
        second_order_free_response(1.0, 1.0, 0.0, 0.0, [[0.0, 1.0]])


# ------------------------------------------------------------------ gains and domain


@pytest.mark.parametrize("loop", ["y", "x", "nu"])
@pytest.mark.parametrize("pair", [(0.0, 1.0), (-1.0, 1.0), (2.0, 0.0), (2.0, -1.0), (-1.0, -1.0)])
def test_non_hurwitz_gains_raise(loop, pair):
    with pytest.raises(PvtolInputError, match="Hurwitz") as info:
        PaperGains(**{loop: pair})
    assert f"gains {loop}" in str(info.value)
    with pytest.raises(PvtolInputError, match="Hurwitz"):
        PaperController(gains={loop: pair})
    with pytest.raises(PvtolInputError, match="Hurwitz"):
        pvtol.simulate(PAPER_X0, 1.0, controller=PaperController(gains={loop: pair}))


def test_gains_must_be_pairs_of_numbers():
    with pytest.raises(PvtolInputError, match="pair"):
        PaperGains(y=(1.0, 2.0, 3.0))
    with pytest.raises(PvtolInputError, match="finite"):
        PaperGains(x=(np.inf, 1.0))


def test_gains_enter_the_law():
    """Other (Hurwitz) gains give another input and still stabilize."""
    x0 = np.array([1.0, -1.0, 0.5, 0.0, 0.5, 0.0])
    fast = PaperController(gains=PaperGains(y=(4, 4), x=(3, 2), nu=(6, 9)))
    assert not np.allclose(fast(x0), PaperController()(x0))
    res = pvtol.simulate(x0, 30.0, controller=fast)
    assert res.final_norm < 1e-4


@pytest.mark.parametrize("theta", [np.pi / 2, -np.pi / 2, 2.0, np.nextafter(np.pi / 2, 4)])
def test_law_undefined_outside_half_pi(theta):
    state = np.array([0.0, 0.0, theta, 0.0, 0.0, 0.0])
    with pytest.raises(PvtolInputError, match="theta"):
        PaperController()(state)
    with pytest.raises(PvtolInputError, match="theta"):
        PaperController().terms(state)
    with pytest.raises(PvtolInputError, match="x0"):
        pvtol.simulate(state, 1.0)
    # the compiled law itself reports the domain error
    u, ds = np.zeros(2), np.zeros(6)
    assert paper_law(0.0, state, PaperController().params_array(), u, ds) != 0


def test_law_defined_just_inside_half_pi():
    state = np.array([0.0, 0.0, np.nextafter(np.pi / 2, 0), 0.0, 0.0, 0.0])
    assert np.all(np.isfinite(PaperController()(state)))


def test_law_needs_no_positive_thrust():
    """The paper's example starts with u1 = (1 + r2)/cos θ = (1 − 6)/cos(π/3) = −10 < 0, and the
    law stabilizes it all the same (claim 1 of the paper)."""
    u1, u2 = PaperController()(PAPER_X0)
    np.testing.assert_allclose(u1, -10.0, rtol=1e-14)
    res = pvtol.simulate(PAPER_X0, 40.0)
    assert res.inputs[0, 0] == u1 and res.min_u1 < 0
    assert res.status == pvtol.Status.FINISHED and res.final_norm < 1e-5


def test_converges_from_random_states_with_eps_zero(rng):
    """Theorem 1 on a sample: from states with |θ(0)| < π/2 (others moderate), ε = 0."""
    n = 64
    X = rng.uniform(-3, 3, (n, 6))
    X[:, 2] = rng.uniform(-1.45, 1.45, n)
    res = pvtol.simulate(X, 60.0, converge_tol=1e-6)
    assert np.all(res.status_codes == pvtol.Status.CONVERGED), res.status_counts()
    assert np.all(res.max_abs_theta < np.pi / 2)
