"""The lane kernel (pvtol.integrators.lanes, drivers in pvtol.simulation.lanes) against the scalar
kernel (pvtol.integrators.kernel.solve_one): the same trajectories, bit for bit, in every mode the
lane kernel serves; and the vectorization of its lane loops, read from the generated assembly."""

from __future__ import annotations

import concurrent.futures
import itertools

import numba
import numpy as np
import pytest
from conftest import numba_cpu_features

import pvtol
from pvtol import Simulator
from pvtol.simulation import core
from pvtol.simulation import lanes as drivers

X0 = np.array(pvtol.PAPER_X0)
FIELDS = ("states_all", "inputs_all", "metrics", "counts", "status_codes", "end_times")
BOX_LO = np.array([-5, -5, -np.pi / 3, -3, -3, -1.0])


@pytest.fixture(autouse=True)
def _lanes_from_8(monkeypatch):
    """The batches here are small (tens of states): let them run on the lane kernel all the same."""
    monkeypatch.setattr(core, "LANE_MIN_BATCH", 8)


def _box(n, seed=0):
    return BOX_LO + (-2 * BOX_LO) * np.random.default_rng(seed).random((n, 6))


def _both(x0, **kw):
    """(lane kernel's result, scalar kernel's result) of the same Simulator options."""
    lane = Simulator(**kw)
    if kw.get("interpolate") is False:  # runs on the scalar kernel; its lane path is checked all the same
        assert lane._lane_driver is None
        lane._lane_driver = drivers.driver_for(lane.controller.law)
    assert lane._lane_driver is not None, "these options should run on the lane kernel"
    scalar = Simulator(**kw)
    scalar._lane_driver = None  # the scalar kernel, as for sampled feedback and user laws
    return lane.run(x0), scalar.run(x0)


def _assert_same(a, b):
    for f in FIELDS:
        assert np.array_equal(getattr(a, f), getattr(b, f), equal_nan=True), f


# every mode the lane kernel serves, each on a batch (several chunks and lanes) of the README's box
MODES = [
    dict(t_final=20.0, t_eval=[0.0, 20.0]),  # the benchmark's final-state workload
    dict(t_final=20.0),  # 201 outputs by the continuous extension
    dict(t_final=10.0, interpolate=False, t_eval=np.linspace(0, 10, 23)),  # exact side steps
    dict(t_final=10.0, method="dopri5", rtol=1e-7),
    dict(t_final=2.0, method="rk4", dt=2e-3),
    dict(t_final=10.0, eps=0.3, u_min=[0.2, -1.5], u_max=[3.0, 1.5], converge_tol=0.05),  # limits, early stop
    dict(t_final=10.0, eps=0.2, u2_per_u1=0.5, settle_tol=0.05),
    dict(t_final=10.0, diverge_bound=7.0),  # some diverge
    dict(t_final=10.0, max_steps=40),  # step limit
]


@pytest.mark.parametrize("kw", MODES, ids=lambda kw: ",".join(f"{k}" for k in kw if k != "t_final") or "default")
def test_lane_kernel_is_the_scalar_kernel_bit_for_bit(kw):
    X = _box(70, seed=len(kw))
    X[3, 2] = 1.5707  # at the edge of the law's domain: leaves it
    a, b = _both(X, **kw)
    _assert_same(a, b)


def test_the_modes_reach_every_status_and_metric():
    """The cases above are not vacuous: between them they stop early, diverge, leave the domain,
    hit the step limit, settle inside a step and saturate."""
    seen = set()
    for kw in MODES:
        X = _box(70, seed=len(kw))
        X[3, 2] = 1.5707
        r = Simulator(**kw).run(X)
        seen |= set(r.status_names)
    assert {"finished", "converged", "diverged", "left_domain", "step_limit"} <= seen
    r = Simulator(**MODES[5]).run(_box(70, seed=len(MODES[5])))
    assert np.any(r.peak_u1 == 3.0)
    r = Simulator(**MODES[6]).run(_box(70, seed=len(MODES[6])))
    assert np.any(np.isfinite(r.settling_time))


def test_per_trajectory_plant_and_every_lane_alone():
    """Per-trajectory eps and gravity; each member of a batch (on the lane kernel, in one of its
    lanes) is bit for bit itself alone (on the scalar kernel) and itself in the last of 8 lanes."""
    n = 37
    X = _box(n, seed=5)
    eps = np.linspace(0.0, 0.4, n)
    g = np.linspace(0.9, 1.1, n)
    sim = Simulator(t_final=8.0, eps=eps, gravity=g)
    batch = sim.run(X)
    for i in (0, 1, 15, 16, 17, 36):
        alone = Simulator(t_final=8.0, eps=eps[i], gravity=g[i]).run(X[i])
        in_lanes = Simulator(t_final=8.0, eps=eps[i], gravity=g[i]).run(np.repeat(X[i : i + 1], 8, axis=0))
        for f in FIELDS:
            assert np.array_equal(getattr(batch.trajectory(i), f), getattr(alone, f), equal_nan=True), (i, f)
            assert np.array_equal(getattr(in_lanes.trajectory(7), f), getattr(alone, f), equal_nan=True), (i, f)


@pytest.mark.parametrize("threads", [2, 3])
def test_threads_taking_chunks_run_every_trajectory_once(monkeypatch, threads):
    """Threads take the batch's chunks as they need them (a shared counter): with very unequal
    trajectories (half start inside the converged ball and end at once) and more chunks than
    threads, every member is still the scalar kernel's, bit for bit, and in its own row."""
    monkeypatch.setattr(drivers, "num_threads", lambda: threads)
    n = 11 * drivers.LANES + 5
    X = _box(n, seed=threads)
    X[::2] *= 1e-5
    with concurrent.futures.ThreadPoolExecutor(threads) as pool:
        monkeypatch.setattr(drivers, "_POOL", [pool])
        a, b = _both(X, t_final=10.0, t_eval=[0.0, 10.0], converge_tol=1e-3)
    names = np.asarray(a.status_names)
    assert np.sum(names == "converged") >= n // 2 and np.any(names == "finished")
    assert -(-n // drivers.LANES) > threads  # the threads took several chunks each
    _assert_same(a, b)
    assert np.array_equal(a.states_all[:, 0, :6], X)  # each row is its own state's trajectory


def test_a_lane_batch_runs_on_numbas_number_of_threads(monkeypatch):
    """numba.set_num_threads lowers the threads of a lane batch, as it does for numba's parallel
    code (the scalar kernel's batch): at one, the batch gives the pool no task; back at the
    default, every other thread takes part; the same results either way."""
    submitted = []

    class Pool:  # runs each task at once, in this thread, and counts it
        def submit(self, fn, *args):
            submitted.append(fn)
            done = concurrent.futures.Future()
            done.set_result(fn(*args))
            return done

    monkeypatch.setattr(drivers, "_POOL", [Pool()])
    X = _box(8 * drivers.LANES, seed=4)
    default = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        one = pvtol.simulate(X, 2.0, t_eval=[0.0, 2.0])
    finally:
        numba.set_num_threads(default)
    assert submitted == []
    if default > 1:
        every = pvtol.simulate(X, 2.0, t_eval=[0.0, 2.0])
        assert len(submitted) == min(default, 8) - 1
        _assert_same(one, every)


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(n, marks=() if n == "paper" else pytest.mark.slow)
        for n in sorted(set(pvtol.controllers.available()))
    ],
)
def test_every_registered_controller_runs_on_lanes(name):
    """(The paper's in the default run; the others, each a lane driver to compile on a fresh cache,
    about a minute apiece, under `pytest -m slow`.)"""
    ctrl = pvtol.controllers.make(name)
    assert drivers.driver_for(ctrl.law) is not None
    X = _box(20, seed=1) * 0.3
    a, b = _both(X, controller=name, t_final=5.0, eps=0.1)
    _assert_same(a, b)


def test_the_papers_driver_takes_sin_and_cos_once_for_the_law_and_the_field():
    """The paper's lane driver evaluates the variants of its law and of the field that take sin θ
    and cos θ, computed once per lane and evaluation for both (pvtol.simulation.lanes.TRIG_GIVEN);
    the other drivers their own law and field. The batches above check that the variants give
    the scalar kernel's bits."""
    from pvtol.controllers import paper
    from pvtol.model import dynamics

    given = drivers.driver_for(paper.paper_law).py_func.__globals__
    assert given["TRIG_ROW"] == pvtol.STATE_NAMES.index("theta")
    assert given["LAW_GIVEN"].py_func is paper.paper_law_given
    assert given["FIELD_GIVEN"].py_func is dynamics.field_given
    for name in ("lqr", "bounded"):
        assert drivers.driver_for(pvtol.controllers.make(name).law).py_func.__globals__["TRIG_ROW"] < 0, name


@pytest.mark.slow
def test_norms_with_the_angle_wrapped_are_the_scalar_kernels():
    """States whose angle is more than pi from the reference's: the lane loops' norms leave the
    wrap to _lane_norm, lane by lane (lqr's law is defined at every angle; a lane driver to
    compile, so under `pytest -m slow`)."""
    X = _box(40, seed=9) * 0.3
    X[:, 2] = np.linspace(-7.0, 7.0, len(X))
    a, b = _both(X, controller="lqr", t_final=3.0, diverge_bound=50.0)
    _assert_same(a, b)
    assert np.any(np.abs(X[:, 2]) > np.pi) and np.all(np.isfinite(a.final_norm))


def test_lane_norms_flag_the_lanes_whose_angle_wraps():
    """_lane_norms gives _lane_norm's bits wherever it does not flag a lane, and flags exactly the
    lanes whose angle lies more than pi from the reference's."""
    from numba import njit

    from pvtol.integrators import lanes

    @njit(error_model="numpy")
    def probe(X, LF, XREF, NRM, WR, ONE):
        lanes._lane_norms(X, LF, 6, 2, NRM, WR, NRM.size)
        for l in range(NRM.size):
            ONE[l] = lanes._lane_norm(X, l, XREF, l, 6, 2)

    nl, n = 24, 6
    rng = np.random.default_rng(11)
    X = rng.normal(0.0, 2.0, (n, nl))
    X[2] = np.linspace(-8.0, 8.0, nl)
    XREF = rng.normal(0.0, 0.5, (nl, n))
    LF = np.zeros((lanes.N_LF + 2 * n, nl))
    LF[lanes.N_LF : lanes.N_LF + n] = XREF.T
    NRM, ONE, WR = np.zeros(nl), np.zeros(nl), np.zeros(nl, dtype=np.int64)
    probe(X, LF, XREF, NRM, WR, ONE)
    wraps = np.abs(X[2] - XREF[:, 2]) > np.pi
    assert 0 < wraps.sum() < nl
    np.testing.assert_array_equal(WR != 0, wraps)
    assert np.array_equal(NRM[~wraps], ONE[~wraps])


def test_sampled_feedback_and_user_laws_keep_the_scalar_kernel():
    from numba import njit

    from pvtol.controllers import LAW_SIG

    assert Simulator(t_final=1.0, hold=0.01)._lane_driver is None
    assert Simulator(t_final=1.0, interpolate=False)._lane_driver is None
    assert Simulator(t_final=1.0, method="rk4", interpolate=False)._lane_driver is not None
    assert Simulator(controller=lambda t, s: (1.0, 0.0), t_final=1.0)._lane_driver is None

    @njit(LAW_SIG)
    def hover(t, s, p, u, ds):
        u[0] = 1.0
        u[1] = 0.0
        return 0

    class Hover(pvtol.controllers.PaperController):
        law = staticmethod(hover)

    sim = Simulator(controller=Hover(), t_final=1.0)
    assert sim._lane_driver is None
    r = sim.run(np.zeros(6))
    assert np.allclose(r.states[-1], 0.0)


def test_lane_loops_are_vectorized():
    """The lane loops compile to packed double-precision arithmetic on ymm/zmm registers: the
    stage combinations always, and the evaluation of the field and the law for a law without a
    library call (a branch-free one, as eq. (1)'s field would be with polynomial sin and cos)."""
    from numba import njit

    from pvtol.integrators import lanes

    @njit(inline="always")
    def law(t, s, p, u, ds):
        if not abs(s[2]) < 1.5:
            return 1
        u[0] = (p[0] - s[1] * p[1]) / (1.0 + s[2] * s[2])
        u[1] = -p[2] * s[5] - p[3] * s[2]
        return 0

    @njit(inline="always")
    def field(t, s, u, p, ds):
        ds[0] = s[3]
        ds[1] = s[4]
        ds[2] = s[5]
        ds[3] = -s[2] * u[0] + p[0] * u[1]
        ds[4] = u[0] - p[1]
        ds[5] = u[1]
        return 0

    @njit(error_model="numpy")
    def probe(nl, TS, X, PPL, CPL, U, DS, ST, lo, hi, coef, K, HS, ACC):
        lanes._eval_lanes(field, law, nl, TS, X, PPL, CPL, U, DS, ST, lo, hi, 0.5, True)
        m = X.size  # _combine takes the (states x lanes) arrays flattened; HS, ACC: one per (state, lane)
        lanes._combine(coef, coef.size, K.reshape((K.shape[0], m)), X.reshape(m), HS, DS.reshape(m), ACC)

    nl, cols = lanes.LANES - 5, lanes.LANES  # the lane arrays have LANES columns; the first nl in use
    rng = np.random.default_rng(0)
    args = (
        np.zeros(cols),
        rng.random((6, cols)),
        np.ones((3, cols)),
        np.ones((4, cols)),
        np.zeros((2, cols)),
        np.zeros((6, cols)),
        np.zeros(cols, dtype=np.int64),
        np.full(2, -5.0),
        np.full(2, 5.0),
        np.ones(4),
        rng.random((4, 6, cols)),
        np.ones(6 * cols),
        np.zeros(6 * cols),
    )
    probe(nl, *args)
    if "+avx" in numba_cpu_features():  # the AVX encodings the count looks for (x86 with AVX)
        counts = lanes.packed_instructions(probe, probe.signatures[0])
        assert counts["vdivpd"] > 0 and counts["vmulpd"] > 0 and counts["vaddpd"] > 0, counts
        assert counts["ymm"] + counts["zmm"] > 0, counts
    # and the lanes computed what one lane at a time computes
    TS, X, PPL, CPL, U, DS, ST, lo, hi, coef, K, HS, ACC = args
    assert np.all(U[:, nl:] == 0.0)  # the lanes not in use are left alone
    for l in range(nl):
        s = X[:, l]
        if abs(s[2]) < 1.5:
            u0 = np.clip((1.0 - s[1]) / (1.0 + s[2] * s[2]), -5, 5)
            u1 = np.clip(-s[5] - s[2], -5, 5)
            u1 = np.clip(u1, -0.5 * max(u0, 0), 0.5 * max(u0, 0))
            assert U[0, l] == u0 and U[1, l] == u1


def test_a_fields_status_reaches_its_lane():
    """_eval_lanes or-s the field's status into its lane's (the law's) wherever the field gives
    one: the field's loop leaves the status alone only where it returns 0."""
    from numba import njit

    from pvtol.integrators import lanes

    @njit(inline="always")
    def law(t, s, p, u, ds):
        u[0] = s[0]
        u[1] = s[1]
        return 1 if s[0] > 0.5 else 0

    @njit(inline="always")
    def field(t, s, u, p, ds):
        for k in range(6):
            ds[k] = u[0] + s[k]
        return 2 if s[1] > 0.5 else 0

    @njit(error_model="numpy")
    def probe(nl, TS, X, PPL, CPL, U, DS, ST, lo, hi):
        lanes._eval_lanes(field, law, nl, TS, X, PPL, CPL, U, DS, ST, lo, hi, -1.0, True)

    cols = lanes.LANES
    nl = cols - 3
    X = np.random.default_rng(2).random((6, cols))
    U, DS, ST = np.zeros((2, cols)), np.zeros((6, cols)), np.full(cols, -7, dtype=np.int64)
    probe(nl, np.zeros(cols), X, np.ones((3, cols)), np.ones((4, cols)), U, DS, ST, np.full(2, -9.0), np.full(2, 9.0))
    expected = np.where(X[0, :nl] > 0.5, 1, 0) | np.where(X[1, :nl] > 0.5, 2, 0)
    assert np.count_nonzero(expected == 3) > 0 and np.count_nonzero(expected == 0) > 0
    np.testing.assert_array_equal(ST[:nl], expected)
    np.testing.assert_array_equal(DS[:, :nl], X[0, :nl] + X[:, :nl])
    assert np.all(ST[nl:] == -7) and np.all(DS[:, nl:] == 0.0)


def test_the_stage_sums_start_from_zero_whatever_their_scratch_holds():
    """_sum_rows and _add_terms give the bits of a sum started from 0.0 and taken term by term in
    coefficient order (zero coefficients skipped by _sum_rows), whatever ACC held before (NaN
    here), -0.0 terms included (0.0 + -0.0 is 0.0)."""
    from numba import njit

    from pvtol.integrators import lanes

    @njit(error_model="numpy")
    def probe(coef, i, Kf, ACC, which):
        if which == 0:
            lanes._sum_rows(coef, i, Kf, ACC)
        else:
            lanes._add_terms(coef[:i], Kf, ACC)

    rng = np.random.default_rng(5)
    m = 24
    for i in range(0, 13):
        for zeros in (0.0, 0.3, 0.7):
            coef = rng.standard_normal(12)
            coef[rng.random(12) < zeros] = 0.0
            Kf = rng.standard_normal((12, m))
            Kf[:, :4] = -0.0  # lanes whose every term is -0.0
            for which in (0, 1):
                ACC = np.full(m, np.nan)
                probe(coef, i, Kf, ACC, which)
                want = np.zeros(m)
                for j in range(i):
                    if coef[j] != 0.0 or which == 1:
                        want = want + coef[j] * Kf[j]
                np.testing.assert_array_equal(ACC, want)
                assert not np.signbit(ACC[:4]).any()  # +0.0, as from a zeroed ACC


def test_lane_loops_use_512_bit_registers_where_the_cpu_has_them():
    """_prefer_wide_vectors (called first in solve_lanes) lets LLVM's loop vectorizer use zmm
    registers: LLVM's own default on many AVX-512 CPUs is 256 bits. The same lane loop, with and
    without it, gives the same bits."""
    from numba import njit

    from pvtol.integrators import lanes

    if "+avx512f" not in numba_cpu_features():
        pytest.skip("numba does not compile for AVX-512 here")

    def make(wide):
        @njit(error_model="numpy")
        def probe(coef, K, HS, Y, O, ACC):
            if wide:
                lanes._prefer_wide_vectors()
            lanes._combine(coef, coef.size, K, Y, HS, O, ACC)

        return probe

    rng = np.random.default_rng(3)
    m = 6 * lanes.LANES
    args = (rng.random(7), rng.random((7, m)), rng.random(m), rng.random(m))
    out = []
    for wide in (True, False):
        probe = make(wide)
        O = np.zeros(m)
        probe(*args, O, np.zeros(m))
        out.append(O)
        counts = lanes.packed_instructions(probe, probe.signatures[0])
        if wide:
            assert counts["zmm"] > 0, counts
    assert np.array_equal(out[0], out[1])


@pytest.mark.parametrize("method, n_extra", [("dop853", 0), ("dopri5", 0), ("rk4", 0), ("dop853", 3)])
def test_the_scratch_is_carved_whole_without_overlap(method, n_extra):
    """lane_workspace counts exactly what _carve_lanes takes: every scratch array is a view of the
    one buffer, no two overlap, and together they cover it (a count too small would leave a
    view short, one too large memory unused); the integer arrays are its tail, seen as int64."""
    from pvtol.integrators import lanes
    from pvtol.simulation.core import _tableau_arrays

    A, b, c, e, e3, W = _tableau_arrays(pvtol.integrators.METHODS[method])
    n, nu, n_pp, n_cp = 6 + n_extra, 2, 3, 9
    size = lanes.lane_workspace(n, A.shape[0], nu, n_pp, n_cp, W.shape[0], b.size)
    WF = np.zeros(size)
    views = lanes._carve_lanes.py_func(WF, n, A.shape[0], nu, n_pp, n_cp, W.shape[0], b.size)
    start = WF.__array_interface__["data"][0]
    spans = sorted((v.__array_interface__["data"][0] - start, v.nbytes) for v in views)
    assert all(np.shares_memory(v, WF) for v in views)
    assert spans[0][0] == 0 and sum(nb for _, nb in spans) == WF.nbytes
    assert all(a + na == b for (a, na), (b, _) in itertools.pairwise(spans))  # contiguous, no overlap
    ints = [v for v in views if v.dtype == np.int64]
    assert len(ints) == 7 and max(v.__array_interface__["data"][0] - start + v.nbytes for v in ints) == WF.nbytes
