"""The plant: equilibria, free fall, batching, Olfati-Saber's coordinates, linearization."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from conftest import symbolic
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import pvtol
from pvtol.model import Params, accelerations, from_olfati_saber, linearize, to_olfati_saber, ubar1, vector_field
from pvtol.model.coordinates import os_coordinates

finite = st.floats(-10, 10, allow_nan=False, allow_infinity=False)
angle = st.floats(-1.5, 1.5)
eps_s = st.floats(0.0, 0.5)
grav = st.floats(0.1, 20.0)
state_s = st.tuples(finite, finite, angle, finite, finite, finite).map(np.array)
input_s = st.tuples(finite, finite).map(np.array)


# ------------------------------------------------------------------ equations of the paper


@given(state_s, input_s, eps_s, grav)
def test_vector_field_is_eq_1(s, u, eps, g):
    """The field is eq. (1) of the paper (gravity g instead of the normalized 1)."""
    th = s[2]
    want = [
        s[3],
        s[4],
        s[5],
        -np.sin(th) * u[0] + eps * np.cos(th) * u[1],
        np.cos(th) * u[0] + eps * np.sin(th) * u[1] - g,
        u[1],
    ]
    np.testing.assert_allclose(vector_field(s, u, Params(eps, g)), want, rtol=1e-14, atol=1e-14)


@given(finite, finite, eps_s, grav)
def test_hover_is_an_equilibrium(xs, ys, eps, g):
    params = Params(eps=eps, gravity=g)
    f = vector_field([xs, ys, 0, 0, 0, 0], params.hover_input, params)
    assert np.array_equal(params.hover_input, [g, 0.0])
    assert np.all(np.abs(f) <= 1e-15 * g)


def test_hover_stays_put_in_simulation():
    """Open loop with u = (g, 0) from rest at θ = 0: the simulated aircraft does not move."""
    g = 2.5
    hover = pvtol.PythonController(fn=lambda t, s: (g, 0.0))
    x0 = np.array([1.5, -3.0, 0.0, 0.0, 0.0, 0.0])
    res = pvtol.simulate(x0, 5.0, controller=hover, gravity=g, eps=0.2, t_eval=[0, 2.5, 5])
    assert res.status == pvtol.Status.FINISHED
    np.testing.assert_allclose(res.states, np.broadcast_to(x0, (3, 6)), atol=1e-14)


@pytest.mark.parametrize("eps", [0.0, 0.3])
@pytest.mark.parametrize("method", ["dop853", "dopri5", "rk4"])
def test_free_fall_is_a_parabola(method, eps):
    """u = 0: ẍ = 0, ÿ = −g, θ̈ = 0, whatever ε; the exact solution is a polynomial of degree 2,
    which every Runge–Kutta method of order >= 2 integrates exactly (up to rounding)."""
    g = 1.7
    x0 = np.array([0.5, 10.0, 1.2, -2.0, 3.0, 0.7])  # θ passes π/2: no law, so no domain to leave
    t = np.linspace(0.0, 4.0, 17)
    kw = {"dt": 0.01} if method == "rk4" else {}
    res = pvtol.simulate(
        x0,
        4.0,
        controller=pvtol.PythonController(fn=lambda t, s: (0.0, 0.0)),
        eps=eps,
        gravity=g,
        method=method,
        t_eval=t,
        **kw,
    )
    assert res.status == pvtol.Status.FINISHED
    want = np.column_stack(
        [
            x0[0] + x0[3] * t,
            x0[1] + x0[4] * t - 0.5 * g * t**2,
            x0[2] + x0[5] * t,
            np.full_like(t, x0[3]),
            x0[4] - g * t,
            np.full_like(t, x0[5]),
        ]
    )
    np.testing.assert_allclose(res.states, want, rtol=1e-12, atol=1e-12)
    assert np.all(res.inputs == 0.0)


# ------------------------------------------------------------------ batching


@given(
    st.integers(1, 6).flatmap(
        lambda n: st.tuples(
            arrays(np.float64, (n, 6), elements=st.floats(-1.5, 1.5)), arrays(np.float64, (n, 2), elements=finite)
        )
    ),
    eps_s,
    grav,
)
def test_vector_field_batch_equals_rows(su, eps, g):
    S, U = su
    params = Params(eps, g)
    F = vector_field(S, U, params)
    assert F.shape == S.shape
    for i in range(len(S)):
        assert np.array_equal(F[i], vector_field(S[i], U[i], params))
    # one (2,) input for all states
    F1 = vector_field(S, U[0], params)
    for i in range(len(S)):
        assert np.array_equal(F1[i], vector_field(S[i], U[0], params))


def test_vector_field_rejects_mismatched_rows():
    with pytest.raises(pvtol.PvtolInputError, match="rows"):
        vector_field(np.zeros((3, 6)), np.zeros((2, 2)))


# ------------------------------------------------------------------ Olfati-Saber coordinates


@given(st.integers(1, 5).flatmap(lambda n: arrays(np.float64, (n, 6), elements=st.floats(-3, 3))), eps_s)
def test_olfati_saber_round_trip(S, eps):
    zw = to_olfati_saber(S, eps)
    assert zw.shape == S.shape
    np.testing.assert_allclose(from_olfati_saber(zw, eps), S, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(to_olfati_saber(from_olfati_saber(S, eps), eps), S, rtol=1e-13, atol=1e-13)
    # single rows agree with the batch; θ and θ̇ are untouched
    np.testing.assert_array_equal(to_olfati_saber(S[0], eps), zw[0])
    np.testing.assert_array_equal(zw[:, [2, 5]], S[:, [2, 5]])
    if eps == 0:
        np.testing.assert_array_equal(zw, S)


def _symbolic_state():
    x, y, th, xd, yd, thd, u1, u2, eps, g = sp.symbols("x y theta xd yd thd u1 u2 epsilon g", real=True)
    return (x, y, th, xd, yd, thd), (u1, u2), eps, g


def test_olfati_saber_model_symbolically():
    """With the package's own (z, w) map and field: ż, ẇ are the time derivatives of z, w along
    eq. (1), and z̈ = −sin θ ū1, ẅ = cos θ ū1 − g with ū1 = u1 − ε θ̇² (eq. 5, corrected)."""
    s, (u1, u2), eps, g = _symbolic_state()
    x, y, th, xd, yd, thd = s
    acc = symbolic(accelerations)(th, u1, u2, eps, g)
    f = (xd, yd, thd, *acc)

    def D(expr):  # derivative along the closed-loop field
        return sum(sp.diff(expr, si) * fi for si, fi in zip(s, f))

    z, w, th2, zd, wd, thd2 = symbolic(os_coordinates)(x, y, th, xd, yd, thd, eps)
    assert th2 == th and thd2 == thd
    assert sp.simplify(D(z) - zd) == 0
    assert sp.simplify(D(w) - wd) == 0
    ub = u1 - eps * thd**2
    assert sp.simplify(D(zd) - (-sp.sin(th) * ub)) == 0
    assert sp.simplify(D(wd) - (sp.cos(th) * ub - g)) == 0
    assert sp.simplify(D(thd) - u2) == 0


def test_olfati_saber_model_along_a_simulated_trajectory():
    """The same, numerically: finite differences of z, w along a simulated ε = 0.3 trajectory
    (paper's law, tight tolerance) against the ε = 0 form with ū1 = ubar1(u1, θ̇, ε)."""
    eps, g, h = 0.3, 1.0, 1e-3
    t = np.linspace(0.0, 6.0, 6001)
    res = pvtol.simulate(pvtol.PAPER_X0, 6.0, eps=eps, t_eval=t, rtol=1e-12, atol=1e-12)
    zw = to_olfati_saber(res.states, eps)
    d1 = (zw[2:] - zw[:-2]) / (2 * h)  # central differences, error O(h²) ≈ 1e-6 · |q'''|
    np.testing.assert_allclose(d1[:, :3], zw[1:-1, 3:], atol=1e-4)  # (ż, ẇ, θ̇) are derivatives
    dd = d1[:, 3:5]  # (z̈, ẅ)
    th, u = res.states[1:-1, 2], res.inputs[1:-1]
    ub = ubar1(u[:, 0], res.states[1:-1, 5], eps)
    np.testing.assert_allclose(dd[:, 0], -np.sin(th) * ub, atol=1e-4)
    np.testing.assert_allclose(dd[:, 1], np.cos(th) * ub - g, atol=1e-4)
    # and the ε-terms matter: the untransformed (x, y) do *not* follow the ε = 0 form
    xdd = (res.states[2:, 3] - res.states[:-2, 3]) / (2 * h)
    assert np.max(np.abs(xdd - (-np.sin(th) * ub))) > 1e-2


def test_ubar1():
    np.testing.assert_allclose(ubar1([1.0, 2.0], [3.0, -1.0], 0.5), [1 - 4.5, 2 - 0.5])


# ------------------------------------------------------------------ linearization


def _fd_jacobians(params, s, u, h=1e-6):
    A = np.empty((6, 6))
    B = np.empty((6, 2))
    for k in range(6):
        d = np.zeros(6)
        d[k] = h
        A[:, k] = (vector_field(s + d, u, params) - vector_field(s - d, u, params)) / (2 * h)
    for k in range(2):
        d = np.zeros(2)
        d[k] = h
        B[:, k] = (vector_field(s, u + d, params) - vector_field(s, u - d, params)) / (2 * h)
    return A, B


@pytest.mark.parametrize("eps", [0.0, 0.3])
@pytest.mark.parametrize("target", [(0.0, 0.0), (3.0, -2.0)])
def test_linearize_at_hover(eps, target):
    params = Params(eps=eps, gravity=1.3)
    hover = np.array([*target, 0, 0, 0, 0])
    A, B = linearize(params, hover)
    A_fd, B_fd = _fd_jacobians(params, hover, params.hover_input)
    np.testing.assert_allclose(A, A_fd, atol=1e-8)
    np.testing.assert_allclose(B, B_fd, atol=1e-8)
    A0, B0 = linearize(params)  # default point: hover at the origin
    np.testing.assert_array_equal(A0, A)
    np.testing.assert_array_equal(B0, B)
    assert A[3, 2] == -1.3  # the one nontrivial coupling at hover: ẍ ≈ −g θ


@given(state_s, input_s, eps_s, grav)
def test_linearize_matches_finite_differences(s, u, eps, g):
    params = Params(eps, g)
    A, B = linearize(params, s, u)
    A_fd, B_fd = _fd_jacobians(params, s, u)
    # central differences: truncation ~ h² |f'''| ≈ 1e-11, rounding ~ 1e-16 |f| / h ≈ 1e-9
    np.testing.assert_allclose(A, A_fd, rtol=1e-7, atol=1e-7)
    np.testing.assert_allclose(B, B_fd, rtol=1e-7, atol=1e-7)
