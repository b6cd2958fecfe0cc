"""pvtol.Simulator (validate and prepare once, run many times) and the kernel's continuous
extension (outputs inside a step served by the method's interpolant, interpolate=True)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import pvtol
from pvtol import PvtolInputError, Simulator, simulate
from pvtol.controllers.paper import paper_terms
from pvtol.integrators import DOP853, DOPRI5, RK4, kernel
from pvtol.model.dynamics import accelerations

X0 = np.array(pvtol.PAPER_X0)
DATA = Path(__file__).parent / "data"
FIELDS = ("states_all", "inputs_all", "metrics", "counts", "status_codes", "end_times", "plant")


def _same(a, b) -> bool:
    """Bit for bit: every array of the two results equal (NaN where NaN)."""
    return all(np.array_equal(getattr(a, f), getattr(b, f), equal_nan=True) for f in FIELDS) and np.array_equal(
        a.t, b.t
    )


def _closed_loop(eps):
    def f(t, s):
        r = paper_terms.py_func(*s, 2.0, 1.0, 2.0, 1.0, 2.0, 1.0, 1.0, 0.0, 0.0)
        return [s[3], s[4], s[5], *accelerations.py_func(s[2], r[0], r[1], eps, 1.0)]

    return f


# ----------------------------------------------------------------------------- Simulator

CASES = [
    dict(controller="paper", t_final=20.0, eps=0.3),
    dict(controller="paper", t_final=8.0, eps=[0.0, 0.2, 0.4], gravity=[1.0, 1.1, 0.9]),
    dict(controller="hauser", t_final=6.0, eps=0.1),  # own states
    dict(controller="paper", t_final=5.0, hold=0.05, noise=0.01, noise_seed=3, delay=0.02, u_min=[0, -3], u_max=[4, 3]),
    dict(controller="paper", t_final=3.0, method="rk4", dt=2e-3, converge_tol=1e-3),
    dict(controller="lqr", t_final=10.0, method="dopri5", interpolate=False, t_eval=np.linspace(0, 10, 37)),
]


@pytest.mark.parametrize("kw", CASES, ids=lambda kw: f"{kw['controller']}-{kw.get('method', 'dop853')}")
def test_simulate_is_simulator_run_bit_for_bit(kw):
    x = X0 if not isinstance(kw.get("eps"), list) else np.array([X0, X0 * 0.5, X0 * -0.3])
    opts = {k: v for k, v in kw.items() if k != "t_final"}
    a = simulate(x, kw["t_final"], **opts)
    sim = Simulator(**kw)
    b = sim.run(x)
    assert _same(a, b)
    assert b.meta == a.meta and b.single == a.single


def test_a_simulator_runs_again_and_again_the_same():
    sim = Simulator(t_final=10.0, eps=0.2)
    a = sim.run(X0)
    other = sim.run(np.array([X0 * 0.5, -X0 * 0.2]))  # another batch size in between
    b = sim.run(X0)
    assert _same(a, b)
    assert not np.array_equal(other.states_all[0], a.states_all[0])
    assert _same(other.trajectory(1), sim.run(-X0 * 0.2))
    b.plant[:] = 9.0  # a result's arrays are its own: the next run is unaffected
    assert _same(a, sim.run(X0))
    assert sim.run(list(pvtol.PAPER_X0)).states_all.tolist() == a.states_all.tolist()


def test_simulator_checks_options_at_construction_and_states_at_run():
    with pytest.raises(PvtolInputError, match="rtol"):
        Simulator(t_final=1.0, rtol=-1.0)
    with pytest.raises(PvtolInputError, match=r"unknown argument.*bogus.*valid:.*interpolate"):
        Simulator(t_final=1.0, bogus=1)
    with pytest.raises(PvtolInputError, match=r"unknown argument.*bogus.*valid: x0, t_final"):
        simulate(X0, 1.0, bogus=1)
    with pytest.raises(PvtolInputError, match="interpolate"):
        Simulator(t_final=1.0, interpolate="yes")
    with pytest.raises(PvtolInputError, match="eps has 2 values, gravity 3"):
        Simulator(t_final=1.0, eps=[0, 1], gravity=[1, 1, 1])
    sim = Simulator(t_final=1.0, eps=[0.0, 0.1])
    for bad, pattern in [
        ([np.nan, 0, 0, 0, 0, 0], "x0"),
        ([0, 0, 0], "x0"),
        (np.zeros((3, 6)), "3 rows, eps 2 values"),
        ([0, 0, 2.0, 0, 0, 0], "domain"),
        (np.zeros((0, 6)), "no rows"),
        ("abc", "x0"),
    ]:
        with pytest.raises(PvtolInputError, match=pattern):
            sim.run(bad)
    assert len(sim.run(X0)) == 2  # one x0, two plants: repeated


def test_results_own_their_arrays_and_meta():
    """What a Simulator prepares once (per-batch-size rows and output templates, the description
    each result's meta is copied from on first read) never leaks from one result into another."""
    import pickle
    from dataclasses import replace

    sim = Simulator(t_final=5.0, eps=0.1, u_min=[0.0, -2.0])
    a, ref = sim.run(X0), sim.run(X0)
    assert list(a.meta)[:3] == ["pvtol_version", "state_names", "input_names"]
    assert {k: v for k, v in a.meta.items() if k not in ("pvtol_version", "state_names", "input_names")} == sim.meta
    meta = sim.meta
    a.meta["plant"]["eps"] = 9.0  # nested values too
    a.meta["controller"]["name"] = "other"
    a.meta["u_min"][0] = -7.0
    for f in ("t", *FIELDS):
        getattr(a, f)[...] = 7
    sim.meta["method"] = "rk4"  # a copy: changes nothing
    b = sim.run(X0)
    assert _same(b, ref) and b.meta == ref.meta == {
        **a.meta,
        "plant": ref.meta["plant"],
        "controller": ref.meta["controller"],
        "u_min": [0.0, -2.0],
    }
    assert sim.meta == meta and b.meta["method"] == "dop853" and b.meta["plant"]["eps"] == 0.1
    c = sim.run(X0)  # meta not read before: pickled, replaced and copied like any result
    assert pickle.loads(pickle.dumps(c)).meta == ref.meta and replace(c, single=True).meta == ref.meta
    assert _same(pickle.loads(pickle.dumps(c)), ref)
    with pytest.raises(AttributeError, match="no attribute 'bogus'"):
        c.bogus  # noqa: B018


def test_memory_is_checked_at_every_run_of_a_large_request(monkeypatch):
    """The per-batch-size cache skips the memory check only where it is skipped anyway (a small
    request, a matter of sizes alone); a large one is checked at every run, as memory changes."""
    from pvtol.simulation import batch

    calls = []
    monkeypatch.setattr(batch, "SMALL_REQUEST", 1)  # every request counts as large
    monkeypatch.setattr(batch, "check_memory", lambda what, nbytes, fix: calls.append(nbytes))
    sim = Simulator(t_final=1.0)
    sim.run(X0)
    sim.run(X0)
    assert len(calls) == 2
    monkeypatch.setattr(batch, "check_memory", lambda *a: (_ for _ in ()).throw(PvtolInputError("memory")))
    with pytest.raises(PvtolInputError, match="memory"):
        sim.run(X0)


def test_large_outputs_are_filled_whole_by_several_threads(monkeypatch):
    """_filled gives np.full's array, by parts along the first axis in several threads above
    PARALLEL_FILL_BYTES (an odd first axis: no row left out at a part's edge), in one below it."""
    import threading
    import types

    from pvtol.simulation import batch as core  # batch preparation lives in simulation/batch.py

    seen = []

    def counting(*args, **kw):
        seen.append(1)
        return threading.Thread(*args, **kw)

    monkeypatch.setattr(core, "threading", types.SimpleNamespace(Thread=counting))  # core's name only
    monkeypatch.setattr(core, "num_threads", lambda: 3)
    shape = (core.PARALLEL_FILL_BYTES // 64 + 7, 8)  # 8 floats a row: just above the threshold
    a = core._filled(shape, np.nan, np.float64)
    assert a.shape == shape and a.dtype == np.float64 and np.isnan(a).all() and len(seen) == 2
    b = core._filled((5, 3), 7, np.int64)
    assert b.dtype == np.int64 and np.array_equal(b, np.full((5, 3), 7)) and len(seen) == 2


def test_quick_checks_of_one_state_decide_as_the_full_ones():
    """x0 of shape (6,) and the paper law's domain test on one row take short paths: the same
    decisions and messages as the general ones, and nothing of an earlier x0 is kept."""
    from pvtol.controllers.paper import HALF_PI

    ctrl = pvtol.controllers.make("paper")
    for theta in (0.0, HALF_PI, -HALF_PI, np.nextafter(HALF_PI, 0), -np.nextafter(HALF_PI, 0), 3.0, np.nan, np.inf):
        one = np.array([[0, 0, theta, 0, 0, 0]])
        two = np.array([[0, 0, 0.0, 0, 0, 0], one[0]])  # two rows: the general path
        slow = ctrl.domain_error(two)
        assert (ctrl.domain_error(one) is None) == (slow is None)
        if slow is not None:
            assert ctrl.domain_error(one) == slow.replace("(row 1)", "(row 0)")
    sim = Simulator(t_final=2.0)
    x = X0.copy()
    ref = sim.run(x)
    x[2] = 2.0  # the caller's array changed: checked again
    with pytest.raises(PvtolInputError, match="domain"):
        sim.run(x)
    x[2] = np.nan
    with pytest.raises(PvtolInputError, match="x0"):
        sim.run(x)
    x[:] = X0
    assert _same(sim.run(x), ref)
    with np.errstate(over="ignore"):  # finite states whose sum overflows are finite: not refused
        assert sim.run(np.array([1e308, 1e308, 0, 0, 0, 0])).status == pvtol.Status.DIVERGED


def test_simulate_signature_lists_the_simulator_options():
    import inspect

    params = inspect.signature(simulate).parameters
    assert list(params)[:2] == ["x0", "t_final"]
    assert {"noise", "delay", "interpolate", "controller", "rtol"} <= set(params)
    assert params["rtol"].default == inspect.signature(Simulator).parameters["rtol"].default == pvtol.Integration().rtol


def test_ctrl_c_during_runs_is_a_keyboard_interrupt(tmp_path):
    """SIGINT at many moments of a loop of Simulator.run (compiled law, no held() around the
    compiled call): always KeyboardInterrupt, never another error, and runs after it still work."""
    script = textwrap.dedent("""
        import os, random, signal, threading, time
        import numpy as np, pvtol
        sim = pvtol.Simulator(t_final=20.0)
        batch = pvtol.Simulator(t_final=20.0, t_eval=[20.0])
        x0 = np.array(pvtol.PAPER_X0)
        X = np.tile(x0, (64, 1))
        ref = sim.run(x0).states
        sim.run(x0); batch.run(X)
        rng = random.Random(5)
        kinds = {}
        for i in range(40):
            delay = rng.uniform(0.0, 0.004)
            try:
                threading.Timer(delay, os.kill, (os.getpid(), signal.SIGINT)).start()
                t0 = time.perf_counter()
                while time.perf_counter() - t0 < 30.0:  # the timer thread waits for the GIL
                    (sim if i % 2 else batch).run(X if i % 2 == 0 else x0)
                kinds["none"] = kinds.get("none", 0) + 1
            except KeyboardInterrupt:
                kinds["KeyboardInterrupt"] = kinds.get("KeyboardInterrupt", 0) + 1
            except BaseException as exc:
                kinds[type(exc).__name__] = kinds.get(type(exc).__name__, 0) + 1
        assert np.array_equal(sim.run(x0).states, ref)
        print(kinds)
    """)
    out = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        timeout=600,
        env={**os.environ, "PYTHONPATH": str(Path(__file__).parent.parent)},
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "{'KeyboardInterrupt': 40}", out.stdout + out.stderr


# ----------------------------------------------------------------------------- continuous extension


def test_tableau_continuous_extensions_have_their_order():
    """One step of each method's interpolant on a smooth ODE: the error at θ = 0.37 shrinks as
    h^(dense_order + 1); W's first rows give y(1) = y_new and y'(0) = f(t, y)."""

    def f(t, y):
        return np.array([y[1], -y[0] + np.cos(2 * t)])

    def exact(t):
        return solve_ivp(f, (0, t), [1.0, 0.5], method="DOP853", rtol=1e-13, atol=1e-15).y[:, -1]

    for tab in (DOPRI5, DOP853):
        A, c = tab.extended
        W = tab.dense
        assert np.allclose(W[0, : tab.stages], tab.b) and W[1, 0] + W[0, 0] == 1.0
        errs = []
        for h in (0.4, 0.2, 0.1):
            K = np.zeros((A.shape[0], 2))
            for i in range(A.shape[0]):
                if not (i == tab.stages and tab.fsal):
                    K[i] = f(c[i] * h, np.array([1.0, 0.5]) + h * A[i] @ K)
            F = h * W @ K
            acc = np.zeros(2)
            for r in range(len(F) - 1, -1, -1):
                acc = (F[r] + acc) * (0.37 if r % 2 == 0 else 0.63)
            errs.append(np.max(np.abs(np.array([1.0, 0.5]) + acc - exact(0.37 * h))))
        orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
        assert np.all(np.abs(orders - (tab.dense_order + 1)) < 0.3), (tab.name, orders)
    assert not RK4.has_dense


@pytest.mark.parametrize("eps", [0.0, 0.3])
def test_dense_output_is_scipys_dop853_dense_output(eps):
    """The same method, step-size control and interpolant as scipy's DOP853: at the same
    tolerances the 201 outputs agree to rounding (exact steps would differ from scipy by the
    interpolant's error, ~1e-8 here)."""
    t = np.linspace(0, 20, 201)
    ref = solve_ivp(_closed_loop(eps), (0, 20), X0, method="DOP853", rtol=1e-10, atol=1e-10, t_eval=t).y.T
    dense = simulate(X0, 20.0, eps=eps, rtol=1e-10, atol=1e-10, t_eval=t)
    exact = simulate(X0, 20.0, eps=eps, rtol=1e-10, atol=1e-10, t_eval=t, interpolate=False)
    assert np.max(np.abs(dense.states - ref)) < 1e-12
    assert np.max(np.abs(exact.states - ref)) > 1e-10


@pytest.mark.parametrize("method", ["dop853", "dopri5"])
def test_outputs_never_change_the_trajectory(method):
    """Interpolated or exact, the steps are the same: final state, end time, accepted and
    rejected steps and settling time bit for bit; the outputs differ by the interpolant's error;
    the interpolant costs at most its extra stages once per step."""
    t = np.linspace(0, 20, 401)
    d = simulate(X0, 20.0, method=method, t_eval=t)
    e = simulate(X0, 20.0, method=method, t_eval=t, interpolate=False)
    assert np.array_equal(d.states[-1], e.states[-1]) and np.array_equal(d.states[0], e.states[0])
    assert np.array_equal(d.counts[..., :2], e.counts[..., :2]) and d.t_end == e.t_end
    assert d.settling_time == e.settling_time
    scale = np.max(np.abs(e.states), axis=0)
    assert np.max(np.abs(d.states - e.states) / scale) < (2e-6 if method == "dop853" else 2e-7)
    assert np.max(np.abs(d.inputs - e.inputs)) < 1e-4
    extra = {"dop853": 3, "dopri5": 0}[method]
    plain = simulate(X0, 20.0, method=method, t_eval=[20.0])
    assert d.counts[0, 2] <= plain.counts[0, 2] + extra * d.counts[0, 0]
    assert e.counts[0, 2] > (3 if method == "dop853" else 1) * d.counts[0, 2]


def test_against_the_landed_kernel_at_rtol_1e_10():
    """tests/data/landed_reference.npz (python tests/data/landed_reference.py): the landed
    kernel's states and inputs. Exact steps: the same steps (accepted and rejected counts bit for
    bit; fewer side steps of the settling time's refinement, which now reuses the crossing
    step's end and takes Anderson–Björck's probes, and the same settling time to 1e-9 s) and the
    same numbers to rounding: the landed kernel took sin and cos from libm and the step-size power
    from pow, the current one from pvtol._trig (at most 1 ulp from libm) and kernel.error_power
    (under 3 ulp from the exact power) (measured 2.7e-14 of a component's
    largest value after 84 steps); the continuous extension: within its own error (measured
    1.7e-8 at eps = 0, the README's figure), on the same steps."""
    ref = np.load(DATA / "landed_reference.npz")
    for name, kw in [("paper_rtol1e-10", dict(eps=0.0)), ("paper_eps0.3_rtol1e-10", dict(eps=0.3))]:
        for interpolate, bound in [(False, 1e-9), (True, 3e-8)]:
            r = simulate(X0, 20.0, rtol=1e-10, atol=1e-10, interpolate=interpolate, **kw)
            for key, new in (("states", r.states), ("inputs", r.inputs)):
                old = ref[f"{name}/{key}"]
                rel = np.max(np.abs(new - old) / np.max(np.abs(old), axis=0))
                assert rel <= bound, (name, interpolate, key, rel)
            assert np.array_equal(r.counts[..., :2], ref[f"{name}/counts"][..., :2]), name
            if not interpolate:
                old = ref[f"{name}/states"]
                assert np.max(np.abs(r.states - old) / np.max(np.abs(old), axis=0)) <= 1e-12, name
                # evaluations: the landed kernel's, less whole side steps of the settling time's
                # refinement (its first probe repeated the crossing step, whose end is now reused;
                # Anderson-Bjorck's regula falsi takes fewer probes than the landed Illinois)
                fewer = ref[f"{name}/counts"][0, 2] - r.counts[0, 2]
                assert fewer >= DOP853.b.size - 1 and fewer % (DOP853.b.size - 1) == 0, (name, fewer)
                t_settle = kernel.metric_layout(2, 6)["t_settle"]
                assert abs(r.settling_time - ref[f"{name}/metrics"][0, t_settle]) <= 1e-9, name


def test_dense_output_with_hold_delay_early_stop_and_domain():
    """Sampled inputs are held between step boundaries, so an output inside a step gets the held
    input exactly; early stop leaves the outputs after t_end NaN; a trajectory leaving the law's
    domain ends alike in both modes; a batch member is bit for bit itself alone."""
    t = np.linspace(0, 10, 301)
    kw = dict(t_eval=t, hold=0.05, delay=0.02, converge_tol=0.2)
    X = np.array([X0, X0 * 0.3, [0, 0, 1.5, 0, 0, 4.0]])  # the last rolls past pi/2
    d = simulate(X, 10.0, **kw)
    e = simulate(X, 10.0, interpolate=False, **kw)
    assert list(d.status_names) == list(e.status_names) == ["finished", "converged", "left_domain"]
    assert np.array_equal(d.end_times, e.end_times)
    assert np.array_equal(d.inputs_all, e.inputs_all, equal_nan=True)  # held inputs: the same samples
    after = t[None, :] > d.end_times[:, None] * (1 + 1e-12)
    assert np.all(np.isnan(d.states_all[..., 0][after])) and np.all(np.isfinite(d.states_all[..., 0][~after]))
    fin = np.isfinite(e.states_all)
    assert np.max(np.abs(d.states_all[fin] - e.states_all[fin])) < 1e-6
    for i in range(len(X)):
        assert _same(d.trajectory(i), simulate(X[i], 10.0, **kw))
    # peaks are taken over steps and outputs: alike to the interpolant's error
    assert np.allclose(d.metrics, e.metrics, rtol=1e-5, atol=1e-7, equal_nan=True)


def test_simulate_reuses_a_simulator_only_for_the_same_options(monkeypatch):
    from pvtol.integrators import METHODS, ButcherTableau
    from pvtol.simulation import core

    a = simulate(X0, 2.0, rtol=1e-9)
    b = simulate(X0, 2.0, rtol=1e-9)
    assert _same(a, b) and a.states_all is not b.states_all and a.meta is not b.meta
    assert _same(
        simulate(X0, 2.0, rtol=1e-9, t_eval=[0.0, 1.0, 2.0]),
        Simulator(t_final=2.0, rtol=1e-9, t_eval=[0.0, 1.0, 2.0]).run(X0),
    )
    simulate(X0, 2.0, max_steps=100)
    with pytest.raises(PvtolInputError, match="max_steps"):
        simulate(X0, 2.0, max_steps=100.5)  # not the Simulator of max_steps=100
    with pytest.raises(PvtolInputError, match="interpolate"):
        simulate(X0, 2.0, interpolate=1)  # 1 is not True here
    # a method registered anew under a used name is used at once (the key holds the tableau)
    simulate(X0, 2.0, method="rk4")
    tab = METHODS["rk4"]
    half = ButcherTableau(name="rk4", A=tab.A, b=tab.b, c=tab.c, order=4)
    monkeypatch.setitem(METHODS, "rk4", half)
    assert core._options_key(2.0, {"method": "rk4"}) != (
        core._options_key(2.0, {"method": "rk4"})[0],
        (id(core._controllers.REGISTRY["paper"]), id(tab)),
    )
    assert core._options_key(2.0, {"eps": np.zeros(3)}) != core._options_key(2.0, {"eps": [0.0, 0.0, 0.0]})
    assert core._options_key(2.0, {"eps": np.zeros(3)}) != core._options_key(2.0, {"eps": np.zeros(3, dtype=int)})
    assert core._options_key(2.0, {"eps": np.zeros(5000)}) is None  # a large array: not kept
    grid = np.linspace(0, 2, 5)
    a = simulate(X0, 2.0, t_eval=grid)
    grid[1] = 0.1  # the caller's array changed: another key, and the result follows it
    assert simulate(X0, 2.0, t_eval=grid).t[1] == 0.1 and a.t[1] == 0.5
