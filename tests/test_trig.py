"""pvtol._trig: branch-free sin, cos, tan and sincos for the compiled kernels.

Checked: the documented ulp bound against a correctly rounded reference (80-bit long double, or
mpmath where long double is only a double) on seeded samples across |x| ≤ 2^21·π/2 and dense
near the multiples of π/4 (where the reduction cancels and where the quadrant changes); exact
values and signed zeros; odd/even symmetry bit for bit; NaN and ±inf give NaN; huge arguments
give finite values in [−1, 1]; the NumPy path (a call from Python, real and complex) is bit for
bit the compiled one and compiles nothing; and the compiled loop ``out[i] = cos(a[i])`` is
vectorized (packed instructions, no call) where the same loop with ``np.cos`` is not — so a branch
or a libm call put back fails here.
"""

from __future__ import annotations

import re

import numba
import numpy as np
import pytest
from conftest import numba_cpu_features

import pvtol
from pvtol import _trig as trig
from pvtol import controllers

#: the documented bounds (ulp, against the correctly rounded value) on |x| ≤ RANGE
ULP_SIN_COS = 1.0
ULP_TAN = 1.0
RANGE = trig.K_EXACT * np.pi / 2

LONG_DOUBLE_OK = np.finfo(np.longdouble).nmant >= 63  # x86 80-bit: 11 bits beyond a double


@numba.njit(error_model="numpy")
def _evaluate(x, out):
    """out[0..4] = sin, cos, tan, sincos[0], sincos[1] of x, compiled (one function, one compile)."""
    for i in range(x.size):
        out[0, i] = trig.sin(x[i])
        out[1, i] = trig.cos(x[i])
        out[2, i] = trig.tan(x[i])
        out[3, i], out[4, i] = trig.sincos(x[i])


def compiled(x):
    x = np.ascontiguousarray(x, dtype=float)
    out = np.empty((5, x.size))
    _evaluate(x, out)
    return out


def reference(x):
    """(sin, cos, tan) of the doubles x, to well beyond double precision."""
    if LONG_DOUBLE_OK:
        xl = x.astype(np.longdouble)
        return np.sin(xl), np.cos(xl), np.tan(xl)
    import mpmath

    mpmath.mp.prec = 200
    ref = [[f(mpmath.mpf(float(v))) for v in x] for f in (mpmath.sin, mpmath.cos, mpmath.tan)]
    return tuple(np.array([float(v) for v in r]) for r in ref)  # rounded: the bound then holds + 0.5


def ulp_error(got, ref):
    """|got − ref| in units of the last place of the double nearest ref."""
    spacing = np.spacing(np.abs(ref.astype(float)))
    return np.abs((got.astype(ref.dtype) - ref) / spacing).astype(float)


def sample(rng, n):
    """n points: uniform on [−π, π] and on the whole range, log-uniform magnitudes down to 1e-300,
    and doubles within 40 ulp of k·π/4 (cancellation at even k, quadrant changes at odd k)."""
    m = n // 4
    k = rng.integers(-int(trig.K_EXACT) * 2, int(trig.K_EXACT) * 2 + 1, m)
    near = k * (np.pi / 4)
    near = near + rng.integers(-40, 41, m) * np.spacing(np.abs(near) + 1e-300)
    logs = np.exp(rng.uniform(np.log(1e-300), np.log(RANGE), m)) * rng.choice([-1.0, 1.0], m)
    x = np.concatenate([rng.uniform(-np.pi, np.pi, m), rng.uniform(-RANGE, RANGE, n - 3 * m), logs, near])
    return x[np.abs(x) <= RANGE]


def check_bounds(x):
    got = compiled(x)
    s, c, t = reference(x)
    slack = 0.0 if LONG_DOUBLE_OK else 0.5
    worst = {"sin": ulp_error(got[0], s).max(), "cos": ulp_error(got[1], c).max(), "tan": ulp_error(got[2], t).max()}
    assert worst["sin"] <= ULP_SIN_COS + slack, worst
    assert worst["cos"] <= ULP_SIN_COS + slack, worst
    assert worst["tan"] <= ULP_TAN + slack, worst
    return worst


def test_ulp_bound_on_a_seeded_sample():
    rng = np.random.default_rng(20261216)
    check_bounds(sample(rng, 200_000 if LONG_DOUBLE_OK else 4_000))


@pytest.mark.slow
def test_ulp_bound_on_a_large_sample():
    rng = np.random.default_rng(9)
    for _ in range(4):
        check_bounds(sample(rng, 1_000_000 if LONG_DOUBLE_OK else 50_000))


@pytest.mark.skipif(not LONG_DOUBLE_OK, reason="long double is a double here")
def test_the_long_double_reference_is_itself_right():
    """The reference, spot-checked against mpmath (correctly rounded at 200 bits), including
    near the multiples of π/2 where a naive reference would cancel."""
    import mpmath

    mpmath.mp.prec = 200
    x = np.array([0.3, 1e-5, 2.0, np.pi / 2, np.pi, 1e4 * np.pi / 2, 3.1e6, 2.0**21 * np.pi / 2, -7.5])
    s, c, _ = reference(x)
    for v, sv, cv in zip(x, s, c):
        for got, f in ((sv, mpmath.sin), (cv, mpmath.cos)):
            hi = float(got)
            lo = float(got - np.longdouble(hi))  # exact: a long double is hi + lo
            exact = f(mpmath.mpf(float(v)))
            assert abs(mpmath.mpf(hi) + mpmath.mpf(lo) - exact) <= abs(exact) * 2.0**-60


def test_exact_values_and_signed_zeros():
    x = np.array([0.0, -0.0])
    for out in (compiled(x), np.array([f(x) for f in (trig.sin, trig.cos, trig.tan)])):
        assert out[0, 0] == 0 and not np.signbit(out[0, 0])
        assert out[0, 1] == 0 and np.signbit(out[0, 1])  # sin(−0) = −0
        assert out[1, 0] == 1.0 and out[1, 1] == 1.0
        assert out[2, 0] == 0 and not np.signbit(out[2, 0]) and np.signbit(out[2, 1])
    assert trig.sin(-0.0) == 0 and np.signbit(trig.sin(-0.0)) and trig.cos(-0.0) == 1.0
    tiny = np.array([5e-324, -1e-300, 1e-20])
    np.testing.assert_array_equal(compiled(tiny)[0], tiny)  # sin x = x exactly for |x| < 2^-26
    np.testing.assert_array_equal(compiled(tiny)[1], 1.0)


def test_odd_and_even_bit_for_bit():
    x = sample(np.random.default_rng(3), 40_000)
    pos, neg = compiled(x), compiled(-x)
    np.testing.assert_array_equal(neg[0], -pos[0])
    np.testing.assert_array_equal(neg[1], pos[1])
    np.testing.assert_array_equal(neg[2], -pos[2])


def test_nan_and_inf_give_nan_and_huge_arguments_stay_in_range():
    bad = np.array([np.nan, np.inf, -np.inf])
    with np.errstate(invalid="ignore"):  # NumPy warns, as np.sin(inf) does
        numpy_path = np.array([f(bad) for f in (trig.sin, trig.cos, trig.tan)])
    for out in (compiled(bad), numpy_path):
        assert np.isnan(out).all()
    huge = np.array([2.0**60, -1e100, 1e300, np.finfo(float).max, -np.finfo(float).max])
    out = compiled(huge)
    assert np.isfinite(out[:2]).all() and (np.abs(out[:2]) <= 1.0).all()
    np.testing.assert_allclose(out[0] ** 2 + out[1] ** 2, 1.0, atol=1e-15)  # a point on the circle, still


def test_sincos_is_sin_and_cos_and_the_numpy_path_is_the_compiled_one_bit_for_bit():
    x = np.concatenate([sample(np.random.default_rng(5), 40_000), [0.0, -0.0, np.nan, np.inf, 1e300]])
    got = compiled(x)
    np.testing.assert_array_equal(got[3], got[0])
    np.testing.assert_array_equal(got[4], got[1])
    with np.errstate(invalid="ignore"):
        py = [trig.sin(x), trig.cos(x), trig.tan(x), *trig.sincos(x)]
    for a, b in zip(got, py):
        np.testing.assert_array_equal(a, b)
        assert (np.signbit(a) == np.signbit(b))[~np.isnan(a)].all()
    block = x[:40_000].reshape(200, 200)  # the NumPy path in blocks (trig.BLOCK): shape and bits kept
    np.testing.assert_array_equal(trig.cos(block), got[1][:40_000].reshape(200, 200))
    np.testing.assert_array_equal(trig.sincos(block.T)[0], got[0][:40_000].reshape(200, 200).T)
    one = compiled([0.7, -2.5])
    assert (trig.sin(0.7), trig.cos(-2.5)) == (one[0, 0], one[1, 1])  # Python floats too


def test_complex_step_derivatives_through_the_numpy_path():
    """The controllers' complex-step gains differentiate their NumPy source: the functions
    must be analytic there, sin(x + ih) = sin x + ih cos x to rounding."""
    x = np.linspace(-10.0, 10.0, 2001)
    h = 1e-30
    z = x + 1j * h
    np.testing.assert_allclose(trig.sin(z).imag / h, np.cos(x), rtol=0, atol=1e-15)
    np.testing.assert_allclose(trig.cos(z).imag / h, -np.sin(x), rtol=0, atol=1e-15)
    np.testing.assert_allclose(trig.tan(z).imag / h, 1.0 / np.cos(x) ** 2, rtol=1e-14)
    np.testing.assert_array_equal(trig.sin(z).real, trig.sin(x))


# ---------------------------------------------------------------- vectorization


@numba.njit(error_model="numpy")
def _loop_trig(a, out):
    for i in range(a.size):
        out[i] = trig.cos(a[i])


@numba.njit(error_model="numpy")
def _loop_libm(a, out):
    for i in range(a.size):
        out[i] = np.cos(a[i])


PACKED = re.compile(r"\bv(?:mul|add|sub|fmadd\w*|fnmadd\w*|fmsub\w*)pd\s+[^\n]*%([xyz])mm")


def _asm(loop):
    a = np.linspace(-5.0, 5.0, 64)
    loop(a, np.empty_like(a))
    return loop.inspect_asm(loop.signatures[0])


def test_a_cos_loop_compiles_to_packed_instructions_and_the_libm_one_does_not():
    if "+avx" not in numba_cpu_features():
        pytest.skip("reads x86 AVX assembly; numba does not compile for AVX here")
    ours, libm = _asm(_loop_trig), _asm(_loop_libm)
    wide = [r for r in PACKED.findall(ours) if r in "yz"]
    assert len(wide) >= 20, "the cos loop is not vectorized on ymm/zmm (a branch or a call crept in?)"
    assert not re.search(r"\$(cos|sin|tan)\b", ours), "the cos loop calls the math library"
    # the control: np.cos is a call into libm and leaves the loop scalar
    assert re.search(r"\$cos\b", libm)
    assert not [r for r in PACKED.findall(libm) if r in "yz"]


def test_the_python_api_on_arrays_compiles_nothing():
    """A law's terms and the vector field on arrays of any shape run the trig functions as NumPy
    code (as dispatchers they compiled an array version per shape: 12 s, 63 s for 3-D, once)."""
    from pvtol import _jit
    from pvtol.controllers import PaperController
    from pvtol.model import to_olfati_saber, vector_field

    before = _jit.n_compiled()
    states = np.random.default_rng(0).uniform(-1.0, 1.0, (3, 4, 6))
    terms = PaperController().terms(states)
    assert terms["u1"].shape == (3, 4)
    np.testing.assert_allclose(
        terms["u1"], (1.0 - 2 * states[..., 4] - states[..., 1]) / np.cos(states[..., 2]), rtol=1e-15
    )
    assert vector_field(states[0], np.ones(2)).shape == (4, 6) and to_olfati_saber(states[1], 0.1).shape == (4, 6)
    assert _jit.n_compiled() == before


def test_the_laws_and_fields_python_source_is_numpy_all_the_way_down():
    """``paper_terms.py_func`` and ``accelerations.py_func`` (the NumPy right-hand side the
    benchmarks hand the peers, and the source of the complex-step gain) call the parts that take
    sin θ and cos θ (``paper_terms_given``, ``accelerations_given``) as plain Python
    (pvtol._jit.inline_source), not as compiled functions: on arrays they compile nothing and
    give NumPy's numbers."""
    from pvtol import _jit
    from pvtol.controllers.paper import paper_terms
    from pvtol.model.dynamics import accelerations

    X = np.random.default_rng(9).uniform(-1.0, 1.0, (50, 6))
    before = _jit.n_compiled()
    r = paper_terms.py_func(*X.T, 2.0, 1.0, 2.0, 1.0, 2.0, 1.0, 1.0, 0.0, 0.0)
    xdd, ydd, thdd = accelerations.py_func(X[:, 2], r[0], r[1], 0.3, 1.0)
    assert _jit.n_compiled() == before
    th = X[:, 2]
    np.testing.assert_allclose(r[0], (1.0 - 2 * X[:, 4] - X[:, 1]) / np.cos(th), rtol=1e-14)  # (g + r2) / cos θ
    np.testing.assert_allclose(xdd, -np.sin(th) * r[0] + 0.3 * np.cos(th) * r[1], rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(ydd, np.cos(th) * r[0] + 0.3 * np.sin(th) * r[1] - 1.0, rtol=1e-13, atol=1e-15)
    assert np.array_equal(thdd, r[1])


@pytest.mark.parametrize("name", [n for n in controllers.available() if hasattr(controllers.make(n), "terms")])
def test_every_controllers_terms_on_arrays_compile_nothing_and_are_the_compiled_laws_inputs(name):
    """terms() runs the law's source as NumPy code all the way down (pvtol._jit.numpy_version):
    with the compiled helpers it calls left compiled (``.py_func`` alone), numba compiled an array
    version of each on first use (paper-eps 63.6 s, olfati-saber 22.6 s, flatness 11.3 s, hauser
    5.8 s with an empty cache). Its (u1, u2) are the compiled law's inputs at the same states."""
    from pvtol import _jit

    ctrl = controllers.make(name)
    states = np.random.default_rng(4).uniform(-1.0, 1.0, (2, 5, 6))
    flat = states.reshape(-1, 6)
    cstates = ctrl.initial_states(flat)
    args = (states, cstates.reshape(2, 5, -1)) if ctrl.n_states else (states,)
    before = _jit.n_compiled()
    terms = ctrl.terms(*args)
    assert _jit.n_compiled() == before, "terms() compiled an array version of a helper"
    assert terms["u1"].shape == (2, 5)
    res = pvtol.simulate(flat, 1e-3, controller=ctrl, t_eval=[0.0])
    np.testing.assert_allclose(
        np.stack([terms["u1"], terms["u2"]], axis=-1).reshape(-1, 2), res.inputs[:, 0], rtol=1e-13, atol=1e-13
    )
