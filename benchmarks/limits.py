"""What bounds the batch kernel on this machine: the closed loop's own arithmetic, measured.

    python benchmarks/limits.py [--batch 100000] [--rk4-batch 20000] [--repeats 5] [--json FILE]

A trajectory on the lane kernel costs its closed loop's evaluations (the law and the plant's
field, in packed lane loops), the method's other arithmetic (stage points, error norm) and the
kernel's bookkeeping around them (step-size control, accept or reject, metrics, termination,
the settling time's refinement, refills). This measures the first on its own, and the first two
together, and turns each into a bound on the workloads of benchmarks/run.py:

1. **The evaluation.** The paper's law and the field at eps = 0, through the lane kernel's own
   ``_eval_lanes_given`` with the paper's lane driver's inlined law and field and its one sine
   and cosine of θ for both (LANES lanes per thread, 512-bit vectors where the CPU has them),
   repeated on states of the README's box: on
   one thread, and on every thread at once (numba's thread count, as the batch uses; each thread
   its own lanes in its own memory). Lane-evaluations per second of wall time.
   And one trajectory's evaluations, one after the other on one state through the C wrappers'
   addresses the scalar kernel calls (a dependent chain, nothing to vectorize): ns each.
2. **The workloads**, in turns with (1), so that both see the same load: the batch of
   benchmarks/run.py (--batch states of the box, 20 s, dop853 rtol 1e-8, final state), its rk4
   workload (--rk4-batch states, dt = 1e-3, 1 s) and one trajectory of the paper's example by
   ``Simulator.run`` (final state). Each one's evaluations per trajectory (or per step) are its
   own counts (``nfev``); those of `pvtol theorem` (10^6 states) and of benchmarks/run.py's
   `pvtol roa` map (400 x 400) are counted on a part of their own sample (the first 16,384 Sobol
   states; the map's first chunk of cells) with their own settings, and their wall times are
   benchmarks/run.py's.
3. **The bound**: evaluations/s on every thread / evaluations per trajectory (per step), or, for
   one trajectory, its evaluations times the chain's ns: what the workload would reach if
   everything but the law and the field were free. Printed with the workload's measured rate,
   its share of the bound, and how far run.py's target is past the bound.
4. **The method's arithmetic**: whole attempted steps of every lane with the bookkeeping left
   out (:func:`_method_loop`: the lane kernel's own _combine, _eval_lanes_given and
   _error_lanes, in the order the kernel calls them), for dop853 and rk4, on every thread, in
   turns with (1) and (2). The batch's bound: lane-steps/s / its attempted steps (accepted and
   rejected) per trajectory; rk4's: lane-steps/s. What the workload would reach if only the
   step-size control, accept or reject, metrics, outputs and refills were free.
5. **The arithmetic limit** of benchmarks/run.py's rk4 row: a measured peak loop of packed
   fused multiply-adds (:func:`peak_fma`, on one thread and on every thread) and the flops of one
   RK4 step (:func:`rk4_step_flops`): every add, multiply, divide, rounding and min/max the
   package's own law, field and trig do (counted by running their Python source on a counting
   number; one sine and cosine of θ per evaluation, as the paper's driver computes them), plus
   the Runge-Kutta combinations. No FMA in them (fastmath is off, so that the
   compiled code gives NumPy's bits); the peak counts an FMA as two flops.

On a machine whose cores are virtual or shared, two threads give anywhere from about 1x to 2x
what one gives, depending on the moment, for the peak loop and the lane evaluations alike; this
file prints both.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import math
import sys
import time
import warnings
from pathlib import Path

import numpy as np
from kernel import ATOL, ROOT, RTOL, T_FINAL, _box  # the README's box, as benchmarks/kernel.py draws it

# ----------------------------------------------------------------------------- the flop count


class _Count:
    """A number that counts the floating-point operations done on it (shared tally in _Count.n):
    adds and subtracts, multiplies, divides, roundings (rint, floor) and min/max (comparisons)."""

    n: dict = {}

    def __init__(self, v):
        self.v = float(v.v if isinstance(v, _Count) else v)

    @classmethod
    def _tally(cls, kind):
        cls.n[kind] = cls.n.get(kind, 0) + 1

    def _op(self, other, f, kind, rev=False):
        _Count._tally(kind)
        o = other.v if isinstance(other, _Count) else float(other)
        return _Count(f(o, self.v) if rev else f(self.v, o))

    __add__ = lambda s, o: s._op(o, float.__add__, "add")  # noqa: E731
    __radd__ = lambda s, o: s._op(o, float.__add__, "add", True)  # noqa: E731
    __sub__ = lambda s, o: s._op(o, float.__sub__, "add")  # noqa: E731
    __rsub__ = lambda s, o: s._op(o, float.__sub__, "add", True)  # noqa: E731
    __mul__ = lambda s, o: s._op(o, float.__mul__, "mul")  # noqa: E731
    __rmul__ = lambda s, o: s._op(o, float.__mul__, "mul", True)  # noqa: E731
    __truediv__ = lambda s, o: s._op(o, float.__truediv__, "div")  # noqa: E731
    __rtruediv__ = lambda s, o: s._op(o, float.__truediv__, "div", True)  # noqa: E731

    def __neg__(self):
        return _Count(-self.v)  # a sign flip folds into the next operation

    def __abs__(self):
        return _Count(abs(self.v))

    @property
    def real(self):
        return self

    def rint(self):  # np.rint on an object calls this
        _Count._tally("round")
        return _Count(np.rint(self.v))

    def __floor__(self):  # np.floor on an object calls math.floor
        _Count._tally("round")
        return _Count(math.floor(self.v))

    def _cmp(self, o, f):  # np.minimum / np.maximum on objects compare
        _Count._tally("minmax")
        return f(self.v, o.v if isinstance(o, _Count) else float(o))

    __lt__ = lambda s, o: s._cmp(o, float.__lt__)  # noqa: E731
    __le__ = lambda s, o: s._cmp(o, float.__le__)  # noqa: E731
    __gt__ = lambda s, o: s._cmp(o, float.__gt__)  # noqa: E731
    __ge__ = lambda s, o: s._cmp(o, float.__ge__)  # noqa: E731
    __ne__ = lambda s, o: s._cmp(o, float.__ne__)  # noqa: E731


def rk4_step_flops() -> dict:
    """Flops of one RK4 step of the paper's closed loop (eps = 0, default gains) as its lane driver
    computes it: four stages of law + field, counted on the package's own expressions
    (pvtol._trig's included: the law's one sine and cosine of θ, which the driver hands the
    field, pvtol.simulation.lanes.TRIG_GIVEN), and the Runge-Kutta combinations of 6 states."""
    from pvtol.controllers.paper import paper_terms
    from pvtol.model.dynamics import accelerations_given

    s = [_Count(v) for v in (2.0, 4.0, 1.0, 3.0, 1.0, 1.0)]
    _Count.n = {}
    r = paper_terms.py_func(*s, 2.0, 1.0, 2.0, 1.0, 2.0, 1.0, 1.0, 0.0, 0.0)
    law = dict(_Count.n)
    _Count.n = {}
    accelerations_given(s[2], _Count(math.sin(1.0)), _Count(math.cos(1.0)), r[0], r[1], 0.0, 1.0, 0.0, 0.0, 0.0)
    field = dict(_Count.n)
    combos = 3 * 6 * 2 + 6 * 4 * 2  # y + a h K for stages 2..4; y + h (b1 K1 + ... + b4 K4)
    stage = sum(law.values()) + sum(field.values())
    return {"law": law, "field": field, "per_evaluation": stage, "combinations": combos, "per_step": 4 * stage + combos}


def peak_fma(threads: int | None = None) -> dict:
    """Measured packed-FMA rate of this machine (flops/s, an FMA counting 2) on `threads`
    threads (default: numba's thread count)."""
    import numba
    from numba import njit, prange

    lanes = 64  # 8 zmm or 16 ymm accumulators: enough independent chains to hide the FMA latency

    @njit(parallel=True, fastmath=True, error_model="numpy")
    def loop(acc, iters):
        for c in prange(acc.shape[0]):
            a = acc[c].copy()
            for _ in range(iters):
                for k in range(lanes):
                    a[k] = a[k] * 0.999999 + 1e-7
            acc[c] = a
        return acc

    before = numba.get_num_threads()
    threads = threads or before
    numba.set_num_threads(threads)
    try:
        acc = np.ones((threads, lanes))
        loop(acc, 10)
        iters = 1_000_000
        while True:
            t0 = time.perf_counter()
            loop(acc, iters)
            if time.perf_counter() - t0 > 0.2:
                break
            iters *= 4
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            loop(acc, iters)
            times.append(time.perf_counter() - t0)
    finally:
        numba.set_num_threads(before)
    asm = "".join(loop.inspect_asm().values())
    packed = "vfmadd" in asm and any(r in asm for r in ("ymm", "zmm"))
    return {
        "flops_per_s": 2 * threads * lanes * iters / float(np.median(times)),
        "threads": threads,
        "packed_fma_in_asm": packed,
    }


# ----------------------------------------------------------------------------- the evaluation alone


def _evaluation_loop():
    """The compiled loop: `rounds` evaluations of every lane by the lane kernel's
    _eval_lanes_given, with the paper's lane driver's law and field (and its one sine and
    cosine of θ for both); θ̇ nudged by 1e-12 of its derivative each round, so that no
    evaluation is the same as the last."""
    import numba

    from pvtol.controllers.paper import paper_law
    from pvtol.integrators.lanes import _eval_lanes_given, _prefer_wide_vectors
    from pvtol.simulation.lanes import TRIG_GIVEN

    field, law, row = TRIG_GIVEN[id(paper_law)]  # the very functions the paper's driver inlines

    @numba.njit(error_model="numpy", nogil=True, _nrt=False)
    def rounds_of(rounds, TS, X, PPL, CPL, U, D, SN, CS, ST, lo, hi):
        _prefer_wide_vectors()
        nl = TS.size
        for i in range(rounds):
            for lane in range(nl):
                TS[lane] = 1e-3 * i
            _eval_lanes_given(field, law, row, nl, TS, X, PPL, CPL, U, D, ST, lo, hi, -1.0, True, SN, CS)
            for lane in range(nl):
                X[5, lane] += 1e-12 * D[5, lane]
        return D[3, 0]

    return rounds_of


class _Rounds:
    """A compiled loop of `rounds` rounds over LANES lanes (self.loop), with one argument set per
    thread (self.sets, each in memory of its own), timed on some of the threads at once."""

    def per_s(self, threads: int) -> float:
        """One timed run on the first `threads` sets: lane-rounds per second of wall time."""
        sets = self.sets[:threads]
        t0 = time.perf_counter()
        list(self.pool.map(lambda a: self.loop(self.rounds, *a), sets))
        return threads * self.rounds * self.lanes / (time.perf_counter() - t0)


class Evaluations(_Rounds):
    """Lane evaluations of the paper's closed loop, per second of wall time, on k threads."""

    def __init__(self, threads: int):
        from pvtol.controllers import PaperController
        from pvtol.integrators.lanes import LANES

        self.lanes = LANES
        self.loop = _evaluation_loop()
        cp = PaperController().params_array()
        X = _box(threads * LANES)
        self.sets = []
        for k in range(threads):  # each thread's arrays in one buffer of its own (no shared cache lines)
            buf = np.zeros(4096)
            views, at = [], 0
            for rows in (1, 6, 3, cp.size, 2, 6, 1, 1):
                views.append(buf[at : at + rows * LANES].reshape(rows, LANES) if rows > 1 else buf[at : at + LANES])
                at += rows * LANES + 8
            ts, x, ppl, cpl, u, d, sn, cs = views
            status = buf[at : at + LANES].view(np.int64)  # written every round: in the same buffer
            x[:] = X[k * LANES : (k + 1) * LANES].T
            ppl[:] = np.array([0.0, 1.0, 0.0])[:, None]  # eps, g, drag
            cpl[:] = cp[:, None]
            self.sets.append((ts, x, ppl, cpl, u, d, sn, cs, status, np.full(2, -np.inf), np.full(2, np.inf)))
        self.pool = concurrent.futures.ThreadPoolExecutor(threads)
        self.loop(2, *self.sets[0])  # compile
        self.rounds = 100_000


def _method_loop():
    """The compiled loop: `rounds` attempted steps of every lane, the method's arithmetic only,
    through the lane kernel's own functions (the paper's driver's law and field, as in
    _evaluation_loop): each stage point by _combine, its evaluation by _eval_lanes_given, the
    new point by _combine with b and its evaluation (the next step's first stage), and for an
    adaptive method the error norm (_error_lanes); rk4 evaluates each step's first stage too (it
    has no f at the new point; an adaptive method evaluates it in the first round only). No
    step-size control, accept or reject, metrics, outputs or refills: what a step would cost if
    the kernel's bookkeeping were free. θ̇ nudged by 1e-12 of its derivative each round, as in
    _evaluation_loop."""
    import numba

    from pvtol.controllers.paper import paper_law
    from pvtol.integrators.lanes import _combine, _error_lanes, _eval_lanes_given, _prefer_wide_vectors
    from pvtol.simulation.lanes import TRIG_GIVEN

    field, law, row = TRIG_GIVEN[id(paper_law)]

    @numba.njit(error_model="numpy", nogil=True, _nrt=False)
    def rounds_of(
        rounds,
        A,
        b,
        c,
        e,
        e3,
        adaptive,
        dual,
        TS,
        Y,
        YT,
        YN,
        K,
        HS,
        HSX,
        ACC,
        ERR,
        A5,
        A3,
        E5,
        E3,
        PPL,
        CPL,
        U,
        SN,
        CS,
        ST,
        lo,
        hi,
    ):
        _prefer_wide_vectors()
        n_rows, n, lanes = K.shape
        nl = TS.size
        s = b.size
        Kf = K.reshape((n_rows, n * lanes))
        Yf = Y.reshape(n * lanes)
        YTf = YT.reshape(n * lanes)
        YNf = YN.reshape(n * lanes)
        for i in range(rounds):
            t = 1e-3 * i
            # row 0, f(t, y): rk4's every step; an adaptive method's first only (then the last
            # step's f at its new point, as in the kernel); one call site: one inlined law
            for r in range(0 if i == 0 or not adaptive else 1, s + 1):
                if r == 0:
                    X = Y
                    for lane in range(nl):
                        TS[lane] = t
                elif r < s:
                    _combine(A[r], r, Kf, Yf, HSX, YTf, ACC)
                    X = YT
                    for lane in range(nl):
                        TS[lane] = t + c[r] * HS[lane]
                else:
                    _combine(b, s, Kf, Yf, HSX, YNf, ACC)
                    if not adaptive:
                        break
                    X = YN
                    for lane in range(nl):
                        TS[lane] = t + HS[lane]
                _eval_lanes_given(field, law, row, nl, TS, X, PPL, CPL, U, K[r], ST, lo, hi, -1.0, True, SN, CS)
            if adaptive:
                _error_lanes(Kf, e, e3, dual, HS, Y, YN, 1e-8, 1e-10, ERR, A5, A3, E5, E3, ACC)
            for lane in range(nl):
                Y[5, lane] += 1e-12 * K[s - 1, 5, lane]
        return Y[5, 0]

    return rounds_of


class MethodSteps(_Rounds):
    """Attempted steps of every lane per second of wall time, the method's arithmetic only
    (_method_loop), for one method, on k threads (each its own lanes and arrays)."""

    def __init__(self, method: str, threads: int):
        from numba.core.errors import NumbaIRAssumptionWarning

        from pvtol.controllers import PaperController
        from pvtol.integrators.lanes import LANES
        from pvtol.integrators.tableau import METHODS
        from pvtol.simulation.core import _tableau_arrays

        tab = METHODS[method]
        A, b, c, e, e3, _ = _tableau_arrays(tab)
        self.lanes = LANES
        self.loop = _method_loop()
        cp = PaperController().params_array()
        X = _box(threads * LANES)
        n = 6
        self.sets = []
        for k in range(threads):
            z = np.zeros
            Y = np.ascontiguousarray(X[k * LANES : (k + 1) * LANES].T)
            HS = np.full(LANES, 1e-2 if tab.adaptive else 1e-3)
            self.sets.append(
                (
                    A,
                    b,
                    c,
                    e,
                    e3,
                    tab.adaptive,
                    tab.e3 is not None,
                    z(LANES),
                    Y,
                    z((n, LANES)),
                    z((n, LANES)),
                    z((A.shape[0], n, LANES)),
                    HS,
                    np.repeat(HS[None], n, 0).reshape(-1),
                    z(n * LANES),
                    z(LANES),
                    z(LANES),
                    z(LANES),
                    z(n * LANES),
                    z(n * LANES),
                    np.repeat(np.array([[0.0], [1.0], [0.0]]), LANES, 1),
                    np.repeat(cp[:, None], LANES, 1),
                    z((2, LANES)),
                    z(LANES),
                    z(LANES),
                    np.zeros(LANES, dtype=np.int64),
                    np.full(2, -np.inf),
                    np.full(2, np.inf),
                )
            )
        self.pool = concurrent.futures.ThreadPoolExecutor(threads)
        with warnings.catch_warnings():  # numba's pedantic SSA notes on the inlined law's names
            warnings.simplefilter("ignore", NumbaIRAssumptionWarning)
            self.loop(2, *self.sets[0])  # compile
        self.rounds = 20_000 if tab.adaptive else 100_000


def _chain_loop():
    """The compiled loop: `rounds` evaluations of the paper's law and the field on one state, one
    after the other, through their C wrappers' addresses as the scalar kernel calls them
    (kernel._as_law, kernel._as_field); each evaluation's θ̇ depends on the last (a dependent
    chain, as the stages of one trajectory are)."""
    import numba

    from pvtol.integrators import kernel as K

    @numba.njit(error_model="numpy", nogil=True)
    def rounds_of(rounds, field_addr, law_addr, s, cp, pp, u, ds):
        law = K._as_law(law_addr)
        field = K._as_field(field_addr)
        for i in range(rounds):
            law(1e-3 * i, s, cp, u, ds)
            field(1e-3 * i, s, u, pp, ds)
            s[5] += 1e-12 * ds[5]
        return s[5]

    return rounds_of


def chain_ns(repeats: int) -> float:
    """Median ns of one law + field evaluation in a dependent chain on one thread (_chain_loop)."""
    import pvtol
    from pvtol._nbtypes import FIELD_SIG, LAW_SIG, address_of
    from pvtol.controllers import PaperController
    from pvtol.controllers.paper import paper_law
    from pvtol.model import dynamics

    loop = _chain_loop()
    args = (
        address_of(dynamics.field, FIELD_SIG),
        address_of(paper_law, LAW_SIG),
        np.array(pvtol.PAPER_X0),
        PaperController().params_array(),
        np.array([0.0, 1.0, 0.0]),
        np.zeros(2),
        np.zeros(6),
    )
    rounds = 200_000
    loop(2, *args)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        loop(rounds, *args)
        times.append((time.perf_counter() - t0) / rounds * 1e9)
    return float(np.median(times))


def theorem_evaluations(n_sample: int = 16_384) -> float:
    """Mean evaluations per trajectory of `pvtol theorem`'s default run, on the first n_sample
    states of its Sobol sample (a prefix of the same sequence), with its settings."""
    import pvtol
    from pvtol.analysis.theorem import DEFAULTS, sobol_states

    kw = {k: DEFAULTS[k] for k in ("rtol", "atol", "converge_tol", "diverge_bound", "settle_tol", "max_steps")}
    res = pvtol.simulate(sobol_states(n_sample), DEFAULTS["t_final"], t_eval=[DEFAULTS["t_final"]], eps=0.0, **kw)
    return float(np.mean(res.nfev))


def roa_evaluations() -> tuple[float, int]:
    """(mean evaluations per simulated cell, simulated cells) of benchmarks/run.py's roa workload
    (θ, θ̇ slice at ε = 0.3, 400 x 400), on its first chunk of cells (the map's own cell order)."""
    import pvtol
    from pvtol.analysis.roa import plan_map

    plan = plan_map(["theta", "theta_dot"], [(-np.pi / 2, np.pi / 2), (-5.0, 5.0)], 400, eps=0.3)
    job = dict(plan.jobs[0])
    x0, t_final = job.pop("x0"), job.pop("t_final")
    res = pvtol.simulate(x0, t_final, t_eval=[t_final], **job)
    return float(np.mean(res.nfev)), int(plan.jobs.n_inside)


def measure(batch: int = 100_000, rk4_batch: int = 20_000, repeats: int = 5) -> dict:
    """The evaluation rates and the workloads, in turns; the bounds (see the module docstring)."""
    import numba

    import pvtol

    threads = numba.get_num_threads()
    ev = Evaluations(threads)
    steps = {m: MethodSteps(m, threads) for m in ("dop853", "rk4")}
    X = _box(batch)
    Xr = _box(rk4_batch)
    sim = pvtol.Simulator(t_final=T_FINAL, rtol=RTOL, atol=ATOL, t_eval=[0.0, T_FINAL])
    rk4 = pvtol.Simulator(t_final=1.0, method="rk4", dt=1e-3, t_eval=[0.0, 1.0])
    one = pvtol.Simulator(t_final=T_FINAL, rtol=RTOL, atol=ATOL, t_eval=[T_FINAL])
    res = sim.run(X)  # also the warm-up
    evals = float(np.mean(res.nfev))
    attempts = float(np.mean(res.n_steps + res.n_rejected))
    rk4_res = rk4.run(Xr)
    rk4_evals = float(np.mean(rk4_res.nfev) / np.mean(rk4_res.n_steps))
    rk4_steps = float(np.sum(rk4_res.n_steps))
    x0 = np.array(pvtol.PAPER_X0)
    one_evals = float(one.run(x0).nfev)
    t: dict[str, list] = {
        "all": [],
        "one": [],
        "dop853_steps": [],
        "rk4_steps": [],
        "batch": [],
        "rk4": [],
        "single_us": [],
    }
    for _ in range(repeats):
        t["all"].append(ev.per_s(threads))
        t["one"].append(ev.per_s(1))
        for m, loop in steps.items():
            t[f"{m}_steps"].append(loop.per_s(threads))
        t0 = time.perf_counter()
        sim.run(X)
        t["batch"].append(batch / (time.perf_counter() - t0))
        t0 = time.perf_counter()
        rk4.run(Xr)
        t["rk4"].append(rk4_steps / (time.perf_counter() - t0))
        t0 = time.perf_counter()
        for _ in range(100):
            one.run(x0)
        t["single_us"].append((time.perf_counter() - t0) / 100 * 1e6)
    med = {k: float(np.median(v)) for k, v in t.items()}
    chain = chain_ns(repeats)
    th_evals = theorem_evaluations()
    roa_evals, roa_cells = roa_evaluations()
    flops = rk4_step_flops()
    peak = {k: peak_fma(k)["flops_per_s"] for k in sorted({1, threads})}
    rate = med["all"]
    out = {
        "threads": threads,
        "lanes": ev.lanes,
        "evaluations_per_s": rate,
        "evaluations_per_s_one_thread": med["one"],
        "chain_ns_per_evaluation": chain,
        "method_steps_per_s": {m: med[f"{m}_steps"] for m in steps},
        "batch": {
            "n": batch,
            "rate": med["batch"],
            "evaluations_per_trajectory": evals,
            "bound": rate / evals,
            "attempts_per_trajectory": attempts,
            "method_bound": med["dop853_steps"] / attempts,
            "target": 200_000,
        },
        "rk4": {
            "n": rk4_batch,
            "rate": med["rk4"],
            "evaluations_per_step": rk4_evals,
            "bound": rate / rk4_evals,
            "method_bound": med["rk4_steps"],
            "target": 6e7,
        },
        "single": {
            "time_us": med["single_us"],
            "evaluations": one_evals,
            "bound_us": one_evals * chain * 1e-3,
            "target_us": 30.0,
        },
        "theorem": {
            "n": 1_000_000,
            "evaluations_per_trajectory": th_evals,
            "bound_s": 1_000_000 * th_evals / rate,
            "target_s": 20.0,
        },
        "roa": {
            "cells": roa_cells,
            "evaluations_per_cell": roa_evals,
            "bound_s": roa_cells * roa_evals / rate,
            "target_s": 4.0,
        },
        "flops": flops,
        "peak_flops_per_s": peak,
        "runs": t,
    }
    out["evaluation_flops_per_s"] = rate * flops["per_evaluation"]
    return out


def report(r: dict) -> None:
    th = r["threads"]
    peak = r["peak_flops_per_s"]
    f = r["flops"]
    print(f"{th} threads, {r['lanes']} lanes each; medians, in turns")
    print(
        f"peak FMA loop: {peak[1]:.3g} flop/s on 1 thread"
        + (f", {peak[th]:.3g} on {th} ({peak[th] / peak[1]:.2f}x)" if th in peak and th != 1 else "")
    )
    print(
        f"one evaluation of the paper's law and the field: {f['per_evaluation']} flops "
        f"(law {sum(f['law'].values())}: {f['law']}; field {sum(f['field'].values())}: {f['field']})"
    )
    print(
        f"lane evaluations: {r['evaluations_per_s_one_thread']:.3g}/s on 1 thread, {r['evaluations_per_s']:.3g}/s "
        f"on {th} ({r['evaluations_per_s'] / r['evaluations_per_s_one_thread']:.2f}x); "
        f"{r['evaluation_flops_per_s']:.3g} flop/s, {r['evaluation_flops_per_s'] / peak[max(peak)]:.0%} of the "
        f"peak FMA loop's; one after the other on one state (scalar, through the kernel's function pointers): "
        f"{r['chain_ns_per_evaluation']:.1f} ns each"
    )
    ms = r["method_steps_per_s"]
    print(
        f"the method's arithmetic alone (stage points, evaluations, error norm; no bookkeeping): "
        f"{ms['dop853']:.3g} dop853 lane-steps/s, {ms['rk4']:.3g} rk4 lane-steps/s on {th} threads"
    )
    b, k, s, t, a = r["batch"], r["rk4"], r["single"], r["theorem"], r["roa"]
    print(
        "\n| workload | evaluations | law and field alone (bound) | measured | share of the bound | target | "
        "past the bound |\n|---|--:|--:|--:|--:|--:|--:|"
    )
    print(
        f"| batch {b['n']:,}, final state (trajectories/s) | {b['evaluations_per_trajectory']:.0f} per trajectory | "
        f"{b['bound']:,.0f}/s | {b['rate']:,.0f}/s | {b['rate'] / b['bound']:.0%} | ≥ {b['target']:,}/s | "
        f"{b['target'] / b['bound']:.2f} |"
    )
    print(
        f"| rk4 dt 1e-3, {k['n']:,} states (trajectory-steps/s) | {k['evaluations_per_step']:.0f} per step | "
        f"{k['bound']:.3g}/s | {k['rate']:.3g}/s | {k['rate'] / k['bound']:.0%} | ≥ {k['target']:.3g}/s | "
        f"{k['target'] / k['bound']:.2f} |"
    )
    print(
        f"| one trajectory, Simulator.run, final state | {s['evaluations']:.0f}, one after the other | "
        f"{s['bound_us']:.0f} µs | {s['time_us']:.0f} µs | {s['bound_us'] / s['time_us']:.0%} | "
        f"≤ {s['target_us']:.0f} µs | {s['bound_us'] / s['target_us']:.2f} |"
    )
    for what, r, per in (
        (f"pvtol theorem, {t['n']:,} states", t, "trajectory"),
        (f"pvtol roa 400 × 400, {a['cells']:,} cells simulated", a, "cell"),
    ):
        print(
            f"| {what} (wall) | {r[f'evaluations_per_{per}']:.0f} per {per} | {r['bound_s']:.1f} s | "
            f"(benchmarks/run.py) | | ≤ {r['target_s']:.0f} s | {r['bound_s'] / r['target_s']:.2f} |"
        )
    print(
        "\n| workload | attempted steps | the method's arithmetic alone (bound) | measured | share of the bound | "
        "target | past the bound |\n|---|--:|--:|--:|--:|--:|--:|"
    )
    print(
        f"| batch {b['n']:,}, final state (trajectories/s) | {b['attempts_per_trajectory']:.0f} per trajectory | "
        f"{b['method_bound']:,.0f}/s | {b['rate']:,.0f}/s | {b['rate'] / b['method_bound']:.0%} | "
        f"≥ {b['target']:,}/s | {b['target'] / b['method_bound']:.2f} |"
    )
    print(
        f"| rk4 dt 1e-3, {k['n']:,} states (trajectory-steps/s) | 1 per step | {k['method_bound']:.3g}/s | "
        f"{k['rate']:.3g}/s | {k['rate'] / k['method_bound']:.0%} | ≥ {k['target']:.3g}/s | "
        f"{k['target'] / k['method_bound']:.2f} |"
    )
    print(
        "\npast the bound: target / bound for rates, bound / target for times; above 1, the target is out of "
        "reach of the bound's own arithmetic (the law and the field; or the method's) on this machine at "
        "this moment's speed, whatever the rest costs "
        "(the bound falls with the machine's load: a verdict holds for the moment it was measured at)"
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--batch", type=int, default=100_000, help="states of the batch workload (default 100000)")
    ap.add_argument("--rk4-batch", type=int, default=20_000, help="states of the rk4 workload (default 20000)")
    ap.add_argument("--repeats", type=int, default=5, help="timed rounds, medians (default 5)")
    ap.add_argument("--json", help="also write the figures to this JSON file")
    args = ap.parse_args(argv)
    for name in ("batch", "rk4_batch", "repeats"):
        if getattr(args, name) < 1:
            ap.error(f"--{name.replace('_', '-')} must be at least 1")
    sys.path.insert(0, str(ROOT))  # this checkout's pvtol
    r = measure(args.batch, args.rk4_batch, args.repeats)
    report(r)
    if args.json:
        Path(args.json).write_text(json.dumps(r, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
