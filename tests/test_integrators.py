"""Butcher tableaux (order conditions from rooted trees) and the compiled stepper (measured
convergence order, agreement with scipy's DOP853, step counts)."""

from __future__ import annotations

import itertools
import math
from functools import cache

import numpy as np
import pytest
from conftest import PAPER_X0, scipy_dop853_steps, scipy_reference

import pvtol
from pvtol.integrators import DOP853, DOPRI5, METHODS, RK4, ButcherTableau

# ------------------------------------------------------------------ rooted trees
# A rooted tree is the sorted tuple of its subtrees; the single node is ().
# Order |t| = 1 + Σ|children|; density γ(t) = |t| Π γ(children); the elementary weight of a
# method is Φ(t) = bᵀ g(t) with stage vector g(t) = Π_children (A g(child)) (elementwise,
# g(()) = 1). The method has order p iff bᵀ g(t) = 1/γ(t) for every tree with |t| <= p
# (Butcher; Hairer, Nørsett & Wanner, Solving ODEs I, Thm. II.2.13).


@cache
def trees(n: int) -> tuple:
    """All rooted trees with n nodes."""
    if n == 1:
        return ((),)
    out = set()
    for kids in _forests(n - 1, n - 1):
        out.add(tuple(sorted(kids)))
    return tuple(sorted(out))


@cache
def _forests(n: int, max_part: int) -> tuple:
    """Multisets of trees with n nodes in all, each tree with <= max_part nodes (as tuples)."""
    if n == 0:
        return ((),)
    out = []
    for k in range(min(n, max_part), 0, -1):
        for t in trees(k):
            for rest in _forests(n - k, k):
                # keep the multiset canonical: trees of size k in non-decreasing order
                if rest and _size(rest[0]) == k and rest[0] < t:
                    continue
                out.append((t,) + rest)
    return tuple(out)


def _size(t) -> int:
    return 1 + sum(_size(c) for c in t)


def _gamma(t) -> int:
    return _size(t) * math.prod(_gamma(c) for c in t)


def _stage_vector(t, A):
    g = np.ones(A.shape[0])
    for c in t:
        g = g * (A @ _stage_vector(c, A))
    return g


def order_residuals(A, b, order):
    """max |bᵀ g(t) − 1/γ(t)| over trees of each order 1..order: {order: residual}."""
    return {n: max(abs(b @ _stage_vector(t, A) - 1.0 / _gamma(t)) for t in trees(n)) for n in range(1, order + 1)}


def test_tree_counts():
    # OEIS A000081: the number of rooted trees with n nodes
    assert [len(trees(n)) for n in range(1, 10)] == [1, 1, 2, 4, 9, 20, 48, 115, 286]


def _symmetry(t) -> int:
    """σ(t): the order of the tree's automorphism group."""
    out = math.prod(_symmetry(c) for c in t)
    for c in set(t):
        out *= math.factorial(t.count(c))
    return out


def test_tree_densities():
    bushy = tuple(() for _ in range(4))
    tall = ((((),),),)
    assert _gamma(bushy) == 5 and _gamma(tall) == 24
    # α(t) = n!/(γ(t) σ(t)) counts the increasing labellings of t; over all trees with n nodes
    # they add up to the (n − 1)! increasing trees on n labelled nodes
    for n in range(1, 10):
        assert sum(math.factorial(n) // (_gamma(t) * _symmetry(t)) for t in trees(n)) == math.factorial(n - 1)


# (tableau, order of b, [(name, weights of the embedded solution, its order)])
EMBEDDED = {
    "rk4": [],
    "dopri5": [("b - e", DOPRI5.b - DOPRI5.e[:-1], 4)],
    # DOP853: b − e5 is Hairer's 5th-order solution, b − e3 his 3rd-order one (bhh)
    "dop853": [("b - e5", DOP853.b - DOP853.e[:-1], 5), ("b - e3", DOP853.b - DOP853.e3[:-1], 3)],
}


@pytest.mark.parametrize("name", sorted(METHODS))
def test_tableau_invariants(name):
    tab = METHODS[name]
    np.testing.assert_allclose(tab.A.sum(axis=1), tab.c, atol=1e-15)
    assert abs(tab.b.sum() - 1.0) < 1e-15
    assert np.all(np.triu(tab.A) == 0)
    assert tab.adaptive == (name != "rk4")
    if tab.fsal:
        np.testing.assert_array_equal(tab.A[-1], tab.b)
        assert tab.e[-1] == 0.0  # f(t + h, y_new) is the last stage already
    for w in (tab.e, tab.e3):
        if w is not None:
            assert abs(w.sum()) < 1e-14


@pytest.mark.parametrize("name", sorted(METHODS))
def test_tableau_order_conditions(name):
    """b satisfies every order condition up to the method's order, and fails one of the next."""
    tab = METHODS[name]
    res = order_residuals(tab.A, tab.b, tab.order + 1)
    for n in range(1, tab.order + 1):
        # the published coefficients are rounded to double: residuals of products of up to 8
        # coefficients (as large as 43) stay below ~1e-13
        assert res[n] < 1e-12, (name, n, res[n])
    assert res[tab.order + 1] > 1e-6, "the method is of higher order than declared"


@pytest.mark.parametrize("name", ["dopri5", "dop853"])
def test_embedded_solutions_order_conditions(name):
    tab = METHODS[name]
    for label, bhat, p in EMBEDDED[name]:
        res = order_residuals(tab.A, bhat, p + 1)
        for n in range(1, p + 1):
            assert res[n] < 1e-12, (name, label, n, res[n])
        assert res[p + 1] > 1e-6, (name, label)
    # the error estimate is of the order the step-size control assumes (Hairer's DOP853 uses
    # the exponent 1/8, hence error_order 7 there)
    assert tab.error_order == {"dopri5": 4, "dop853": 7}[name]


def _good(**changes):
    base = dict(name="t", A=DOPRI5.A, b=DOPRI5.b, c=DOPRI5.c, order=5, error_order=4, e=DOPRI5.e, fsal=True)
    base.update(changes)
    return base


@pytest.mark.parametrize(
    "changes, match",
    [
        (dict(A=np.ones((7, 7))), "lower triangular"),
        (dict(A=DOPRI5.A[:6, :6]), "must be"),
        (dict(c=DOPRI5.c + 0.01), "sum to c"),
        (dict(b=DOPRI5.b * 1.01, fsal=False), "b must sum to 1"),
        (dict(order=0), "order"),
        (dict(e=None), "error_order and e"),
        (dict(e=DOPRI5.e[:-1]), "length"),
        (dict(e=DOPRI5.e + 1e-3), "sum to 0"),
        (dict(e=None, error_order=None, e3=DOPRI5.e), "e3 needs e"),
    ],
)
def test_bad_tableau_raises(changes, match):
    with pytest.raises(ValueError, match=match):
        ButcherTableau(**_good(**changes))


def test_fsal_needs_last_row_equal_to_b():
    with pytest.raises(ValueError, match="fsal"):
        ButcherTableau(name="rk4-fsal", A=RK4.A, b=RK4.b, c=RK4.c, order=4, fsal=True)


def test_good_tableau_builds_and_is_frozen():
    tab = ButcherTableau(**_good(e3=DOPRI5.e))
    assert tab.stages == 7 and tab.adaptive
    with pytest.raises(ValueError):
        tab.A[1, 0] = 3.0  # read-only arrays


# ------------------------------------------------------------------ measured convergence order


def _fixed_step(tab: ButcherTableau, b=None, order=None, name=None) -> ButcherTableau:
    """The method's propagating (or embedded) solution as a fixed-step method."""
    return ButcherTableau(
        name=name or f"{tab.name}-fixed", A=tab.A, b=tab.b if b is None else b, c=tab.c, order=order or tab.order
    )


X0_A = np.array([-1.0, 1.0, -0.3, 2.0, -1.0, 1.5])
# (The problems and steps are chosen so that every method is in its asymptotic range, with
# errors far above rounding: DOPRI5's small principal error constants make it look like order
# 6 at larger steps, and DOP853 reaches rounding level quickly on gentle trajectories.)
ORDER_CASES = [
    (RK4, 4, X0_A, (0.025, 0.0125, 0.00625)),
    (_fixed_step(DOPRI5), 5, X0_A, (0.025, 0.0125, 0.00625)),
    (_fixed_step(DOPRI5, DOPRI5.b - DOPRI5.e[:-1], 4, "dopri5-embedded"), 4, X0_A, (0.025, 0.0125, 0.00625)),
    (_fixed_step(DOP853), 8, PAPER_X0, (0.1, 0.075, 0.05, 0.0375, 0.025)),
]


@pytest.mark.parametrize("tab, order, x0, dts", ORDER_CASES, ids=["rk4", "dopri5", "dopri5-embedded", "dop853"])
def test_measured_order_fixed_step(monkeypatch, tab, order, x0, dts):
    """Run each tableau (and DOPRI5's embedded 4th-order solution) through the compiled kernel
    with a fixed step, shrink the step, and measure the order as the slope of log(error)
    against log(dt), the error being the largest over 31 output times and all states.
    Adaptive tableaux run fixed-step by registering a copy without error weights under a new
    method name. Reference: the fixed-step DOP853 at dt = 0.002 (error < 1e-18 by its order),
    itself checked against scipy."""
    T, eps = 3.0, 0.1
    t = np.linspace(0.0, T, 31)
    ref_tab = _fixed_step(DOP853, name="dop853-reference")
    monkeypatch.setitem(METHODS, ref_tab.name, ref_tab)
    monkeypatch.setitem(METHODS, tab.name, tab)
    ref = pvtol.simulate(x0, T, eps=eps, method=ref_tab.name, dt=0.002, t_eval=t).states
    np.testing.assert_allclose(ref, scipy_reference(x0, t, eps=eps), rtol=0, atol=1e-9)
    errs = []
    for dt in dts:
        res = pvtol.simulate(x0, T, eps=eps, method=tab.name, dt=dt, t_eval=t)
        assert res.status == pvtol.Status.FINISHED
        assert res.n_steps == round(T / dt) and res.n_rejected == 0
        errs.append(np.max(np.abs(res.states - ref)))
    assert min(errs) > 2e-13, "errors must stay far above rounding (~1e-14 here)"
    slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert abs(slope - order) < 0.5, (errs, slope)


def test_registered_tableau_is_used(monkeypatch):
    """simulate() runs the tableau registered under a name now, even if another one was
    registered (and run) under that name before."""
    x0, T = X0_A, 1.0
    first = _fixed_step(DOPRI5, name="custom")
    second = _fixed_step(DOPRI5, DOPRI5.b - DOPRI5.e[:-1], 4, name="custom")
    monkeypatch.setitem(METHODS, "custom", first)
    a = pvtol.simulate(x0, T, method="custom", dt=0.1, t_eval=[T]).states[-1]
    monkeypatch.setitem(METHODS, "custom", second)
    b = pvtol.simulate(x0, T, method="custom", dt=0.1, t_eval=[T]).states[-1]
    monkeypatch.setitem(METHODS, "custom-2", second)
    c = pvtol.simulate(x0, T, method="custom-2", dt=0.1, t_eval=[T]).states[-1]
    assert not np.array_equal(a, b)
    np.testing.assert_array_equal(b, c)


@pytest.mark.parametrize("method", ["dopri5", "dop853"])
def test_adaptive_error_follows_tolerance(method):
    """The global error of the adaptive methods falls with the tolerance and stays within a
    modest multiple of it; more steps buy accuracy at (about) the method's order."""
    T = 10.0
    ref = scipy_reference(PAPER_X0, [T], eps=0.3, rtol=1e-13, atol=1e-13)[-1]
    tols = [1e-4, 1e-6, 1e-8, 1e-10]
    errs, steps = [], []
    for tol in tols:
        res = pvtol.simulate(PAPER_X0, T, eps=0.3, method=method, rtol=tol, atol=tol, t_eval=[T])
        errs.append(np.max(np.abs(res.states[-1] - ref)))
        steps.append(res.n_steps)
    assert all(e1 > e2 for e1, e2 in itertools.pairwise(errs)), errs
    assert all(s1 < s2 for s1, s2 in itertools.pairwise(steps)), steps
    assert all(e < 1e3 * tol for e, tol in zip(errs, tols)), errs
    # slope of log(error) against log(steps): about −order (a loose bound: step-size control
    # aims at the local error, with the error estimator's order)
    slope = np.polyfit(np.log(steps), np.log(errs), 1)[0]
    p = METHODS[method].order
    assert -p - 2.5 < slope < -p + 2.5, slope


# ------------------------------------------------------------------ against scipy


@pytest.mark.parametrize("eps", [0.0, 0.3])
def test_agrees_with_scipy_dop853_at_tight_tolerance(eps):
    t = np.linspace(0.0, 20.0, 41)
    ref = scipy_reference(PAPER_X0, t, eps=eps, rtol=1e-12, atol=1e-12)
    res = pvtol.simulate(PAPER_X0, 20.0, eps=eps, rtol=1e-12, atol=1e-12, t_eval=t)
    assert res.status == pvtol.Status.FINISHED
    # both solutions carry a global error ~1e-11 (state magnitudes ~10, a few hundred steps)
    np.testing.assert_allclose(res.states, ref, rtol=0, atol=1e-9)


@pytest.mark.parametrize("eps", [0.0, 0.3])
@pytest.mark.parametrize("tol", [1e-6, 1e-9, 1e-12])
def test_dop853_step_count_close_to_scipy(eps, tol):
    """Same published algorithm (Hairer's DOP853: coefficients, error norm combining the 5th-
    and 3rd-order estimates, safety 0.9, factors in [0.2, 10], no growth right after a
    rejection, Hairer's initial step), so the accepted-step counts should nearly coincide. Not
    exactly: an initial-step variant, or the last step's truncation to t_final, may shift
    a few steps; 5 % (and at least 2 steps) separates "same controller" from "different"
    (a different safety factor or exponent moves the count by 10 %–30 %)."""
    ours = pvtol.simulate(PAPER_X0, 20.0, eps=eps, rtol=tol, atol=tol, t_eval=[20.0]).n_steps
    theirs = scipy_dop853_steps(PAPER_X0, 20.0, eps=eps, rtol=tol, atol=tol)
    assert abs(ours - theirs) <= max(2, 0.05 * theirs), (ours, theirs)


def test_rk4_uses_fixed_step():
    res = pvtol.simulate(PAPER_X0, 1.0, method="rk4", dt=0.01)
    assert res.n_steps == 100 and res.n_rejected == 0


# ------------------------------------------------------------------ arithmetic edge cases

TINY_THETAS = np.logspace(-170, -145, 60)  # error-norm terms of these underflow to subnormals


def test_dop853_survives_subnormal_error_estimates():
    """States a hair's breadth from hover (θ ≈ 1e-160) are ordinary inputs: DOP853's combined
    error norm divides by a5 + 0.01·a3, which underflows to 0 here without Hairer's guard."""
    X = np.zeros((TINY_THETAS.size, 6))
    X[:, 2] = TINY_THETAS
    for x0 in X:  # one at a time: the serial kernel
        assert pvtol.simulate(x0, 5.0, t_eval=[5.0]).status == pvtol.Status.FINISHED
    batch = pvtol.simulate(X, 5.0, t_eval=[5.0])  # the parallel kernel
    assert np.all(batch.status_codes == pvtol.Status.FINISHED)


@pytest.mark.parametrize("method", ["dopri5", "rk4"])
def test_other_methods_survive_subnormal_error_estimates(method):
    X = np.zeros((TINY_THETAS.size, 6))
    X[:, 2] = TINY_THETAS
    batch = pvtol.simulate(X, 5.0, method=method, t_eval=[5.0])
    assert np.all(batch.status_codes == pvtol.Status.FINISHED)
    assert np.all(np.abs(batch.states[:, -1, 2]) < 1e-140)


def test_the_step_size_power_is_within_its_bound():
    """kernel.error_power: dop853's err^(-1/8) as 1/sqrt(sqrt(sqrt(err))) is within 2.75·2^-53 of
    the exact power, relative (50-digit reference), from 1e-300 to 1e300 and at subnormals; 0 at
    inf; any other exponent is pow's bits. The bound is the docstring's: each root halves the
    relative error before it, each of the four operations adds at most 2^-53."""
    from decimal import Decimal, getcontext

    from numba import njit

    from pvtol.integrators.kernel import error_power

    @njit
    def powers(x, expo, out):
        for i in range(x.size):
            out[i] = error_power(x[i], expo)

    getcontext().prec = 50
    x = np.concatenate([10.0 ** np.random.default_rng(3).uniform(-300, 300, 4000), [1.0, 2.0, 0.5, 5e-324, 1e-310]])
    out = np.empty_like(x)
    powers(x, -0.125, out)
    bound = Decimal("2.75") * Decimal(2) ** -53
    worst = max(abs(Decimal(float(o)) / (-Decimal(float(v)).ln() / 8).exp() - 1) for o, v in zip(out, x))
    assert worst <= bound, worst
    libm = np.array([math.pow(v, -0.125) for v in x])  # libm's pow, as compiled code calls it
    assert 0 < np.count_nonzero(out != libm) < x.size  # not pow's bits everywhere, nor nowhere
    powers(np.array([np.inf]), -0.125, out[:1])
    assert out[0] == 0.0
    powers(x, -0.2, out)
    np.testing.assert_array_equal(out, [math.pow(v, -0.2) for v in x])
