"""simulate(): batches, symmetry, output grids, statuses, sample-and-hold, actuator bounds, the
Python-controller path and accuracy against an independent scipy reference."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import MIRROR, PAPER_X0, scipy_reference
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import pvtol
from pvtol import PaperController, PythonController, Status
from pvtol.controllers.paper import paper_terms

ARRAYS = ("states_all", "inputs_all", "metrics", "counts", "status_codes", "end_times")


def _row_equal(batch, i, one):
    """Row i of a batch result is bit-for-bit the single-trajectory result."""
    for name in ARRAYS:
        a, b = getattr(batch, name)[i], getattr(one, name)[0]
        assert np.array_equal(a, b, equal_nan=True), name


def _coord(lo, hi):
    """Floats in [lo, hi], subnormal-producing magnitudes included on purpose."""
    return st.floats(lo, hi)


# up to 12 rows: simulate() runs batches of 8 or more on the parallel kernel, smaller ones serially
states_s = st.integers(1, 12).flatmap(
    lambda n: st.tuples(
        arrays(np.float64, (n, 6), elements=_coord(-3, 3)),
        arrays(np.float64, n, elements=_coord(-1.4, 1.4)),
        arrays(np.float64, n, elements=st.floats(0.0, 0.3)),
    )
)


@given(states_s)
def test_batch_equals_loop(data):
    X, theta, eps = data
    X[:, 2] = theta
    batch = pvtol.simulate(X, 5.0, eps=eps, t_eval=np.linspace(0, 5, 11))
    assert batch.states.shape == (len(X), 11, 6)
    for i in range(len(X)):
        _row_equal(batch, i, pvtol.simulate(X[i : i + 1], 5.0, eps=eps[i], t_eval=np.linspace(0, 5, 11)))


def test_large_batch_equals_loop(rng):
    """A batch big enough for the parallel kernel, with some trajectories failing."""
    n = 24
    X = rng.uniform(-3, 3, (n, 6))
    X[:, 2] = rng.uniform(-1.4, 1.4, n)
    eps = rng.uniform(0, 0.3, n)
    eps[::6] = 4.0  # these diverge
    t = np.linspace(0, 8, 17)
    batch = pvtol.simulate(X, 8.0, eps=eps, t_eval=t)
    assert np.sum(batch.status_codes == Status.DIVERGED) >= 2
    for i in range(n):
        _row_equal(batch, i, pvtol.simulate(X[i : i + 1], 8.0, eps=eps[i], t_eval=t))


@pytest.mark.parametrize("threads", [1, 2])
def test_sampled_batch_threads_take_trajectories_in_turn(threads):
    """Sampled feedback runs on the scalar kernel's parallel batch, whose threads take the next
    trajectory from a shared counter: with the long trajectories all in the first half (prange's
    own split would give them to one thread), every member is still itself alone, in its row."""
    import numba

    n = 48
    X = np.random.default_rng(3).uniform(-2, 2, (n, 6))
    X[:, 2] = np.linspace(-1.0, 1.0, n)
    X[n // 2 :] *= 1e-4  # these start converged
    kw = dict(t_eval=np.linspace(0, 6, 7), hold=0.02, converge_tol=1e-3)
    before = numba.get_num_threads()
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    try:
        batch = pvtol.simulate(X, 6.0, **kw)
    finally:
        numba.set_num_threads(before)
    assert np.sum(batch.status_codes == Status.CONVERGED) >= n // 2
    np.testing.assert_array_equal(batch.states_all[:, 0, :6], X)
    for i in range(n):
        _row_equal(batch, i, pvtol.simulate(X[i : i + 1], 6.0, **kw))


def test_batch_equals_loop_python_controller():
    """The serial kernel (laws that call back into Python) also gives each row what it gives alone."""
    p = PaperController().params_array()
    ctrl = PythonController(fn=lambda t, s: paper_terms.py_func(*s[:6], *p)[:2])
    X = np.array([PAPER_X0, [1.0, -1.0, 0.3, 0.0, 0.5, -0.2]])
    batch = pvtol.simulate(X, 3.0, controller=ctrl, eps=[0.0, 0.2])
    for i in range(2):
        _row_equal(batch, i, pvtol.simulate(X[i : i + 1], 3.0, controller=ctrl, eps=[0.0, 0.2][i]))


def test_per_trajectory_eps_and_gravity_equal_separate_calls():
    eps = [0.0, 0.1, 0.3]
    grav = [1.0, 2.0, 9.81]
    batch = pvtol.simulate(
        PAPER_X0, 10.0, eps=eps, gravity=grav, controller=PaperController()
    )  # the law's nominal g stays 1: a mismatch test
    assert len(batch) == 3 and not batch.single
    np.testing.assert_array_equal(batch.eps, eps)
    for i in range(3):
        one = pvtol.simulate(PAPER_X0[None], 10.0, eps=eps[i], gravity=grav[i])
        _row_equal(batch, i, one)
    # and they differ from each other: eps and gravity do reach the plant
    assert not np.allclose(batch.states[0], batch.states[1])
    assert not np.allclose(batch.states[1], batch.states[2])


def test_single_and_batch_shapes():
    one = pvtol.simulate(PAPER_X0, 2.0, t_eval=[0, 1, 2])
    assert one.single and one.states.shape == (3, 6) and one.inputs.shape == (3, 2)
    assert isinstance(one.status_names, str) and np.ndim(one.status) == 0 and np.ndim(one.n_steps) == 0
    batch = pvtol.simulate(PAPER_X0[None], 2.0, t_eval=[0, 1, 2])
    assert not batch.single and batch.states.shape == (1, 3, 6) and batch.status_names == [one.status_names]
    np.testing.assert_array_equal(batch.states[0], one.states)


# ------------------------------------------------------------------ symmetry


@given(
    st.tuples(_coord(-3, 3), _coord(-3, 3), _coord(-1.4, 1.4), _coord(-3, 3), _coord(-3, 3), _coord(-3, 3)),
    st.floats(0.0, 0.3),
)
def test_mirror_symmetry(x0, eps):
    """(x, y, θ, ẋ, ẏ, θ̇) → (−x, y, −θ, −ẋ, ẏ, −θ̇) maps closed-loop trajectories to
    trajectories, with (u1, u2) → (u1, −u2), also for ε ≠ 0: the plant and the law are both
    equivariant (u1 even, u2 odd in the mirrored state)."""
    x0 = np.array(x0)
    t = np.linspace(0, 5, 21)
    a = pvtol.simulate(x0, 5.0, eps=eps, t_eval=t)
    b = pvtol.simulate(MIRROR * x0, 5.0, eps=eps, t_eval=t)
    assert a.status == b.status
    scale = 1e-12 * (1 + np.nanmax(np.abs(a.states)))
    np.testing.assert_allclose(b.states, MIRROR * a.states, rtol=1e-12, atol=scale)
    uscale = 1e-12 * (1 + np.nanmax(np.abs(a.inputs)))
    np.testing.assert_allclose(b.inputs, [1.0, -1.0] * a.inputs, rtol=1e-12, atol=uscale)


def test_mirror_is_not_trivial():
    """Guard for the test above: a mirrored start is a different trajectory."""
    a = pvtol.simulate(PAPER_X0, 5.0, eps=0.3)
    b = pvtol.simulate(MIRROR * PAPER_X0, 5.0, eps=0.3)
    assert np.max(np.abs(a.states - b.states)) > 1.0


# ------------------------------------------------------------------ output grids


@pytest.mark.parametrize("method", ["dop853", "dopri5", "rk4"])
def test_t_eval_does_not_change_the_trajectory(method, rng):
    T = 12.0
    grids = [
        np.array([T]),
        None,
        np.linspace(0, T, 2001),
        np.sort(np.r_[rng.uniform(0, T, 37), 6.0, T]),
        np.array([6.0, T]),
    ]
    runs = [pvtol.simulate(PAPER_X0, T, eps=0.3, method=method, t_eval=g) for g in grids]
    for r in runs[1:]:
        assert np.array_equal(r.states[-1], runs[0].states[-1])
        assert r.n_steps == runs[0].n_steps and r.n_rejected == runs[0].n_rejected
        assert np.array_equal(r.inputs[-1], runs[0].inputs[-1])
    # the same intermediate time in two grids gives the same state (t = 6 in grids 3 and 4)
    i3 = int(np.flatnonzero(grids[3] == 6.0)[0])
    np.testing.assert_array_equal(runs[3].states[i3], runs[4].states[0])
    # and the dense grid is the trajectory: it matches the reference in between steps
    ref = scipy_reference(PAPER_X0, grids[2], eps=0.3)
    np.testing.assert_allclose(runs[2].states, ref, rtol=0, atol=1e-6)


# ------------------------------------------------------------------ statuses


def test_status_converged():
    res = pvtol.simulate(PAPER_X0, 100.0, converge_tol=1e-3, t_eval=np.linspace(0, 100, 1001))
    assert res.status == Status.CONVERGED and res.status_names == "converged"
    t_end = res.t_end
    assert 0 < t_end < 100 and res.final_norm < 1e-3
    after = res.t > t_end
    assert np.all(np.isnan(res.states[after])) and np.all(np.isfinite(res.states[~after]))
    assert np.all(np.isnan(res.inputs[after]))
    # without the early stop the trajectory goes on (and stays near the target)
    full = pvtol.simulate(PAPER_X0, 100.0)
    assert full.status == Status.FINISHED and full.final_norm < 1e-3


def test_status_diverged_small_bound():
    res = pvtol.simulate(PAPER_X0, 20.0, diverge_bound=8.0)  # ‖x0‖ ≈ 5.7, then ẋ0 = 3 carries it out
    assert res.status == Status.DIVERGED
    assert 0 < res.t_end < 20 and res.final_norm > 8.0


def test_status_diverged_python_controller_blows_up():
    """ÿ = ẏ² (u1 = g + ẏ², θ = 0) escapes in finite time at t = 1/ẏ0 = 1."""
    ctrl = PythonController(fn=lambda t, s: (1.0 + s[4] ** 2, 0.0))
    res = pvtol.simulate([0, 0, 0, 0, 1, 0], 3.0, controller=ctrl)
    assert res.status == Status.DIVERGED
    assert 0.99 < res.t_end < 1.0


def test_status_diverged_paper_law_with_large_eps():
    """The law ignores ε; with ε = 4 (far beyond the paper's ε <= 0.3) it drives θ towards π/2
    while the state runs away: the trajectory diverges (rather than crossing π/2)."""
    res = pvtol.simulate(PAPER_X0, 30.0, eps=[0.3, 4.0])
    assert list(res.status_codes) == [Status.FINISHED, Status.DIVERGED]
    assert np.pi / 2 - res.max_abs_theta[1] < 1e-4 and res.max_abs_theta[1] < np.pi / 2
    assert res.final_norm[1] > 1e6


@pytest.mark.parametrize("method", ["dop853", "dopri5", "rk4"])
def test_status_left_domain_python_controller_nan(method):
    ctrl = PythonController(fn=lambda t, s: (1.0, 0.0) if t < 1.0 else (np.nan, 0.0))
    res = pvtol.simulate(np.zeros(6), 3.0, controller=ctrl, method=method, t_eval=np.linspace(0, 3, 31))
    assert res.status == Status.LEFT_DOMAIN
    assert 1.0 - 2e-3 < res.t_end <= 1.0  # rk4 stops one step (dt = 1e-3) short
    assert np.all(np.isfinite(res.states[res.t < 0.99])) and np.all(np.isnan(res.states[res.t > 1.0]))


def test_status_left_domain_sample_and_hold():
    """A long hold: the input sampled at t = 0 keeps rolling the aircraft (θ̈ = u2 held), so θ
    passes π/2 before the next sample at t = 0.5, where the law is undefined."""
    hold = 0.5
    res = pvtol.simulate(PAPER_X0, 5.0, hold=hold)
    assert res.status == Status.LEFT_DOMAIN and res.t_end == hold
    u2 = PaperController()(PAPER_X0)[1]
    theta_next = PAPER_X0[2] + PAPER_X0[5] * hold + 0.5 * u2 * hold**2  # exact: θ̈ = u2 is constant
    assert theta_next > np.pi / 2
    assert pvtol.simulate(PAPER_X0, 5.0, hold=0.05).status == Status.FINISHED


@pytest.mark.parametrize(
    "method",
    [
        "rk4",
        "dop853",
        "dopri5",
    ],
)
def test_status_left_domain_when_saturation_rolls_past_half_pi(method):
    """|u2| <= 0.1 cannot stop the initial roll rate θ̇0 = 1: θ ≈ π/3 + t − 0.05 t² reaches
    π/2 at t ≈ 0.52, where the law is undefined."""
    res = pvtol.simulate(PAPER_X0, 5.0, method=method, u_min=(-np.inf, -0.1), u_max=(np.inf, 0.1))
    assert res.status == Status.LEFT_DOMAIN
    assert 0.5 < res.t_end < 0.53


def test_status_step_limit():
    res = pvtol.simulate(PAPER_X0, 20.0, max_steps=5)
    assert res.status == Status.STEP_LIMIT
    assert res.n_steps + res.n_rejected == 5 and res.t_end < 20
    rk = pvtol.simulate(PAPER_X0, 20.0, method="rk4", dt=0.01, max_steps=50)
    assert rk.status == Status.STEP_LIMIT and rk.n_steps == 50
    np.testing.assert_allclose(rk.t_end, 0.5, rtol=1e-12)


def test_failing_trajectory_does_not_change_the_others():
    X = np.array([PAPER_X0, PAPER_X0, [1.0, -1.0, 0.3, 0.0, 0.5, -0.2]])
    eps = np.array([0.3, 4.0, 0.1])
    batch = pvtol.simulate(X, 30.0, eps=eps)
    assert list(batch.status_codes) == [Status.FINISHED, Status.DIVERGED, Status.FINISHED]
    for i in (0, 2):
        _row_equal(batch, i, pvtol.simulate(X[i : i + 1], 30.0, eps=eps[i]))
    # the same with a domain failure under sample-and-hold
    X2 = np.array([PAPER_X0, [1.0, -1.0, 0.3, 0.0, 0.5, -0.2]])
    held = pvtol.simulate(X2, 10.0, hold=0.5)
    assert list(held.status_codes) == [Status.LEFT_DOMAIN, Status.FINISHED]
    _row_equal(held, 1, pvtol.simulate(X2[1:], 10.0, hold=0.5))


# ------------------------------------------------------------------ sample-and-hold


def test_sample_and_hold_inputs_are_piecewise_constant():
    hold, T = 0.1, 3.0
    t = np.linspace(0, T, 301)  # 10 outputs per hold interval
    res = pvtol.simulate(PAPER_X0, T, eps=0.3, hold=hold, t_eval=t)
    assert res.status == Status.FINISHED
    k = np.floor(t / hold + 1e-9).astype(int)
    for kk in np.unique(k):
        u = res.inputs[k == kk]
        assert np.all(u == u[0]), kk
    # a new value at each sampling instant, read from the state there; the first at t = 0
    ctrl = PaperController()
    at_samples = np.flatnonzero(np.isclose(t / hold, np.round(t / hold), atol=1e-9))
    np.testing.assert_allclose(res.inputs[at_samples], ctrl(res.states[at_samples]), rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(res.inputs[0], ctrl(PAPER_X0))
    assert np.all(np.any(np.diff(res.inputs[at_samples], axis=0) != 0, axis=1))
    # holding does change the trajectory
    cont = pvtol.simulate(PAPER_X0, T, eps=0.3, t_eval=t)
    assert np.max(np.abs(cont.states - res.states)) > 1e-2


@pytest.mark.parametrize(
    "x0, close", [([1.0, -1.0, 0.3, 0.0, 0.5, -0.2], 1e-4), (PAPER_X0, 0.1)], ids=["gentle", "paper"]
)
def test_tiny_hold_approaches_continuous_feedback(x0, close):
    """The zero-order hold's error is first order in the period (the paper's start is
    aggressive, |u2| ≈ 9, so its error constant is large)."""
    T = 5.0
    t = np.linspace(0, T, 51)
    cont = pvtol.simulate(x0, T, eps=0.3, t_eval=t).states
    errs = [np.max(np.abs(pvtol.simulate(x0, T, eps=0.3, hold=h, t_eval=t).states - cont)) for h in (2e-3, 1e-3)]
    assert errs[1] < close
    assert 1.8 < errs[0] / errs[1] < 2.2, errs


# ------------------------------------------------------------------ actuator bounds


def test_actuator_bounds_respected():
    lo, hi = np.array([-5.0, -5.0]), np.array([5.0, 5.0])
    t = np.linspace(0, 20, 401)
    res = pvtol.simulate(PAPER_X0, 20.0, u_min=lo, u_max=hi, t_eval=t)
    free = pvtol.simulate(PAPER_X0, 20.0, t_eval=t)
    assert res.status == Status.FINISHED
    assert np.all(res.inputs >= lo) and np.all(res.inputs <= hi)
    assert res.min_u1 >= lo[0] and res.peak_u1 <= hi[0] and res.peak_u2 <= hi[1]
    # the bounds are active (the free law asks for u1 = −10 and u2 ≈ 8.9 at t = 0) ...
    assert np.any(res.inputs == lo) or np.any(res.inputs == hi)
    assert free.min_u1 < lo[0] and free.peak_u2 > hi[1]
    # ... the applied input is the clipped law of the recorded state, and it changes the flight
    np.testing.assert_allclose(res.inputs, np.clip(PaperController()(res.states), lo, hi), rtol=1e-12, atol=1e-12)
    assert np.max(np.abs(res.states - free.states)) > 1e-2


def test_one_sided_bound():
    res = pvtol.simulate(PAPER_X0, 10.0, u_min=(0.0, -np.inf))  # thrust may not reverse
    assert res.min_u1 >= 0.0 and np.all(res.inputs[:, 0] >= 0)
    assert res.inputs[0, 0] == 0.0  # the law asks for −10 at t = 0


# ------------------------------------------------------------------ the Python-controller path


def test_python_controller_agrees_with_compiled_law():
    """The same law through the slow path, evaluated by NumPy (not the compiled code)."""
    p = PaperController().params_array()
    py = PythonController(fn=lambda t, s: paper_terms.py_func(*s[:6], *p)[:2], label="paper-numpy")
    t = np.linspace(0, 10, 51)
    a = pvtol.simulate(PAPER_X0, 10.0, eps=0.3, controller=py, t_eval=t)
    b = pvtol.simulate(PAPER_X0, 10.0, eps=0.3, t_eval=t)
    np.testing.assert_allclose(a.states, b.states, rtol=0, atol=1e-10)
    np.testing.assert_allclose(a.inputs, b.inputs, rtol=0, atol=1e-9)
    assert a.meta["controller"]["function"] == "paper-numpy"


def test_plain_function_as_controller():
    res = pvtol.simulate([0, 1, 0, 0, 0, 0], 2.0, controller=lambda t, s: (1.0, 0.0), t_eval=[0, 2])
    assert res.status == Status.FINISHED
    np.testing.assert_allclose(res.states[-1], [0, 1, 0, 0, 0, 0], atol=1e-14)


def test_python_controller_exception_propagates():
    def fn(t, s):
        if t > 0.5:
            raise RuntimeError("boom at t > 0.5")
        return (1.0, 0.0)

    with pytest.raises(RuntimeError, match="boom"):
        pvtol.simulate(np.zeros(6), 2.0, controller=PythonController(fn=fn))
    # nothing is left behind: the next run of the same function, short of t = 0.5, works
    ok = pvtol.simulate(np.zeros(6), 0.4, controller=PythonController(fn=fn))
    assert ok.status == Status.FINISHED


def test_python_controller_wrong_arity():
    with pytest.raises(pvtol.PvtolInputError, match="returned 3 values"):
        pvtol.simulate(np.zeros(6), 1.0, controller=PythonController(fn=lambda t, s: (1.0, 0.0, 0.0)))
    for bad in ("1.0,0.0", "12", {"u1": 1.0, "u2": 0.0}, None, [[1.0], [0.0, 1.0]], ("1", "0"), 1j):
        with pytest.raises(pvtol.PvtolInputError, match=r"returned .*; it must return 2 numbers \(u1, u2\)"):
            pvtol.simulate(np.zeros(6), 1.0, controller=PythonController(fn=lambda t, s, bad=bad: bad))


# ------------------------------------------------------------------ per-trajectory metrics


@pytest.mark.parametrize("eps", [0.0, 0.3])
def test_metrics_against_a_dense_output(eps):
    """Peaks cover at least the recorded outputs; effort is ∫‖u − (g, 0)‖² dt; the settling time
    is when ‖state‖ falls below settle_tol for good; final_norm is ‖state(t_end)‖."""
    T = 30.0
    t = np.linspace(0, T, 30001)
    res = pvtol.simulate(PAPER_X0, T, eps=eps, t_eval=t)
    u, x = res.inputs, res.states
    assert res.peak_u1 >= np.max(np.abs(u[:, 0])) and res.min_u1 <= np.min(u[:, 0])
    assert res.peak_u2 >= np.max(np.abs(u[:, 1])) and res.max_abs_theta >= np.max(np.abs(x[:, 2]))
    # the dense grid samples the peaks closely: the metrics are not far above what it records
    np.testing.assert_allclose(
        [res.peak_u1, res.peak_u2, res.max_abs_theta],
        [np.max(np.abs(u[:, 0])), np.max(np.abs(u[:, 1])), np.max(np.abs(x[:, 2]))],
        rtol=1e-3,
    )
    effort = np.trapezoid(np.sum((u - [1.0, 0.0]) ** 2, axis=1), t)
    np.testing.assert_allclose(res.effort, effort, rtol=1e-2)
    norm = np.linalg.norm(x, axis=1)
    ts = res.settling_time
    assert np.all(norm[t > ts + 1e-3] < 1e-2) and np.any(norm[(t > ts - 0.05) & (t < ts)] >= 1e-2)
    np.testing.assert_allclose(res.final_norm, norm[-1], rtol=1e-12)
    # a looser settle_tol settles earlier; a short run that never settles reports NaN
    assert pvtol.simulate(PAPER_X0, T, eps=eps, settle_tol=0.5).settling_time < ts
    assert np.isnan(pvtol.simulate(PAPER_X0, 5.0, eps=eps).settling_time)


def test_coarse_output_peaks_are_still_peaks():
    """Peaks are taken at the integration steps too, not only at the requested outputs."""
    res = pvtol.simulate(PAPER_X0, 30.0, t_eval=[0.0, 30.0])
    dense = pvtol.simulate(PAPER_X0, 30.0, t_eval=np.linspace(0, 30, 3001))
    assert res.peak_u1 > max(abs(res.inputs[:, 0])) and res.peak_u1 >= 0.99 * dense.peak_u1
    assert res.max_abs_theta > 1.5  # θ climbs from π/3 to about 1.52 before it comes down


# ------------------------------------------------------------------ accuracy


@pytest.mark.parametrize("eps", [0.0, 0.3])
@pytest.mark.parametrize("method, kw", [("dop853", {}), ("dopri5", {}), ("rk4", {"dt": 1e-3})])
def test_default_tolerances_are_accurate(eps, method, kw):
    """The paper's example at the defaults (rtol 1e-8, atol 1e-10; rk4 at dt = 1e-3) is within
    1e-6 of scipy's DOP853 at 1e-12 in every state, at every output time."""
    t = np.linspace(0, 20, 201)
    ref = scipy_reference(PAPER_X0, t, eps=eps)
    res = pvtol.simulate(PAPER_X0, 20.0, eps=eps, method=method, t_eval=t, **kw)
    assert res.status == Status.FINISHED
    np.testing.assert_allclose(res.states, ref, rtol=0, atol=1e-6)


def test_meta_records_the_run():
    ctrl = PaperController(gains={"y": (3, 2), "x": (2, 1), "nu": (2, 1)}, target=(1.0, 2.0))
    res = pvtol.simulate(
        PAPER_X0,
        1.0,
        eps=0.2,
        controller=ctrl,
        method="dopri5",
        rtol=1e-7,
        atol=1e-9,
        hold=0.1,
        u_min=(-9, -9),
        u_max=(9, 9),
    )
    m = res.meta
    assert m["pvtol_version"] == pvtol.__version__
    assert m["controller"]["gains"] == {"y": [3.0, 2.0], "x": [2.0, 1.0], "nu": [2.0, 1.0]}
    assert m["controller"]["target"] == [1.0, 2.0]
    assert (m["method"], m["rtol"], m["atol"], m["hold"]) == ("dopri5", 1e-7, 1e-9, 0.1)
    assert m["plant"] == {"eps": 0.2, "gravity": 1.0, "drag": 0.0} and m["u_min"] == [-9, -9] and m["u_max"] == [9, 9]
    assert m["u2_per_u1"] is None


def test_summary_of_a_trajectory_that_blows_up_at_once_warns_nothing():
    """A plant with ε = 1e300 diverges in its first step: its final norm is NaN (found by the fuzz)."""
    import warnings

    law = pvtol.controllers.make("olfati-saber", model=pvtol.Params(eps=-0.3))
    res = pvtol.simulate([0, 0, 1.6, 0, 0, 0], 5.0, eps=1e300, controller=law, method="rk4", dt=0.01)
    assert res.status == pvtol.Status.DIVERGED and np.isnan(res.final_norm)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        line = res.summary()
    assert line.startswith("diverged at t = 0.01; final |state| nan; peak |u1| ")
