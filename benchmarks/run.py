"""Speed and accuracy of pvtol.simulate against python-control and scipy, measured in one run.

    python benchmarks/run.py [--quick] [--only WORKLOAD ...] [--batch 100000] [--repeats 7] [--json FILE]

It ends with one table: every workload against its target, now / target / ratio (ratio
>= 1 meets the target). Workloads (--only; default all): single (one trajectory: pvtol.simulate,
pvtol.Simulator.run, python-control nlsys and scipy solve_ivp, NumPy and compiled right-hand
sides), python_law, batch (final state and 201 outputs), rk4 (trajectory-steps/s and the
fraction of the arithmetic limit: benchmarks/limits.py's measured peak FMA loop and flop count
per step), limits (benchmarks/limits.py: the law and the field's own evaluation rate, measured,
and the bound it puts on the batch, rk4, one-trajectory, theorem and roa rows; and the method's
arithmetic alone, whole steps without the bookkeeping, and its bound on the batch and rk4),
theorem (`pvtol theorem` at 1,000,000 states: wall and peak memory), roa (`pvtol roa` 400 x
400: wall and peak memory), reproduce (`pvtol reproduce` in a fresh process with an empty
PVTOL_CACHE_DIR, the compile included, then warm; every `pvtol` command in a fresh process with
Python's bytecode cache on, timing.child_env), diffrax (benchmarks/jax_peer.py; one line
saying it is skipped when jax or diffrax is missing: pip install "pvtol[bench-jax]") and startup
(benchmarks/startup.py). --quick shrinks every size (batch 20,000, rk4 5,000 states over 0.2 s,
theorem 100,000 states, roa 100 x 100, diffrax 2,000, 3 repeats) so the whole run takes minutes;
its theorem and roa figures are then not comparable with the targets (no ratio is shown).
Peak memory of larger runs, 10^5 ... 10^7 states: benchmarks/memory.py.

The problem is the paper's section-5 example: x0 = (2, 4, π/3, 3, 1, 1), ε = 0, 20 s, rtol 1e-8
(atol 1e-10), output on 201 evenly spaced times. The contenders get the same closed-loop
equations (the package's own `paper_terms` and `accelerations`), twice: as NumPy code, the way a
user writes a right-hand side for scipy or python-control, and compiled with numba, their best
case, where what is compared is the integration loop alone. Accuracy is the largest error in y(t)
against the closed form y = (y0 + (ẏ0 + y0) t) e^−t (exact at ε = 0) and the largest error in any
state against scipy's DOP853 at rtol = atol = 1e-13. pvtol serves output times by DOP853's continuous extension, as
scipy does (3 extra evaluations per step that holds outputs), or, with interpolate=False, by an
exact step to each (about one step per output, no interpolation error); both are timed, and
`pvtol.Simulator.run` (validated and prepared once) beside `pvtol.simulate`.

The batch: N initial states drawn uniformly (seed 0) from the box x, y ∈ [−5, 5], θ ∈ [−π/3, π/3],
ẋ, ẏ ∈ [−3, 3], θ̇ ∈ [−1, 1], output at t = 0 and 20 only. scipy's rate on the batch is measured on
a sample of it, trajectory by trajectory.

Times are medians over --repeats runs; the machine is shared, so read ratios, not absolutes.
Start-up (benchmarks/startup.py) is measured in fresh processes: `pvtol --version`, `pvtol --help`
and `import pvtol` with an empty compiled-code cache, and the first simulation with an empty cache
(the compile) and with the cache that run left behind.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time

import numpy as np
from numba import njit
from scipy.integrate import solve_ivp
from startup import startup_times
from timing import median_time

import pvtol
from pvtol.analysis.closed_form import paper_closed_form
from pvtol.controllers.paper import paper_terms
from pvtol.model.dynamics import accelerations
from pvtol.simulation.core import LANE_MIN_BATCH, _filled

T_FINAL = 20.0
RTOL, ATOL = 1e-8, 1e-10
X0 = np.array(pvtol.PAPER_X0)
GRID = np.linspace(0.0, T_FINAL, 201)
BOX_LO = np.array([-5, -5, -np.pi / 3, -3, -3, -1.0])
BOX_HI = -BOX_LO


@njit(cache=True)
def closed_loop(s, eps):
    """The paper's closed loop with default gains, for the scipy and python-control contenders."""
    r = paper_terms(s[0], s[1], s[2], s[3], s[4], s[5], 2.0, 1.0, 2.0, 1.0, 2.0, 1.0, 1.0, 0.0, 0.0)
    xdd, ydd, thdd = accelerations(s[2], r[0], r[1], eps, 1.0)
    return np.array([s[3], s[4], s[5], xdd, ydd, thdd])


def single(args) -> dict:
    """One trajectory: every contender's time, final state and 201 outputs, and its accuracy."""
    import control

    y_exact = paper_closed_form(X0, GRID)["y"]
    ref = solve_ivp(
        lambda t, s: closed_loop(s, 0.0), (0, T_FINAL), X0, method="DOP853", rtol=1e-13, atol=1e-13, t_eval=GRID
    ).y.T

    def accuracy(states):
        return {
            "y_err_vs_closed_form": float(np.max(np.abs(states[:, 1] - y_exact))),
            "max_state_err_vs_reference": float(np.max(np.abs(states - ref))),
        }

    grids = {"final": np.array([0.0, T_FINAL]), "grid": GRID}
    sys_cl = control.nlsys(
        lambda t, x, u, params: closed_loop(x, 0.0), None, inputs=0, outputs=6, states=6, name="pvtol_closed_loop"
    )

    def pc(kw):
        return lambda T: control.input_output_response(sys_cl, T, 0.0, X0, solve_ivp_kwargs=kw).states.T

    def sp(method):
        return lambda T: (
            solve_ivp(
                lambda t, s: closed_loop(s, 0.0), (0, T_FINAL), X0, method=method, rtol=RTOL, atol=ATOL, t_eval=T
            ).y.T
        )

    def numpy_rhs(t, s):
        """The same equations as users write them: NumPy on each call (the package's py_funcs)."""
        r = paper_terms.py_func(*s, 2.0, 1.0, 2.0, 1.0, 2.0, 1.0, 1.0, 0.0, 0.0)
        return np.array([s[3], s[4], s[5], *accelerations.py_func(s[2], r[0], r[1], 0.0, 1.0)])

    sys_np = control.nlsys(
        lambda t, x, u, params: numpy_rhs(t, x), None, inputs=0, outputs=6, states=6, name="pvtol_closed_loop_numpy"
    )
    simulators = {len(T): pvtol.Simulator(t_final=T_FINAL, rtol=RTOL, atol=ATOL, t_eval=T) for T in grids.values()}
    runners = {
        "python-control, NumPy rhs (defaults: RK45)": lambda T: (
            control.input_output_response(sys_np, T, 0.0, X0).states.T
        ),
        "python-control, NumPy rhs (DOP853, rtol 1e-8)": lambda T: (
            control.input_output_response(
                sys_np, T, 0.0, X0, solve_ivp_kwargs=dict(method="DOP853", rtol=RTOL, atol=ATOL)
            ).states.T
        ),
        "scipy solve_ivp, NumPy rhs (DOP853, rtol 1e-8)": lambda T: (
            solve_ivp(numpy_rhs, (0, T_FINAL), X0, method="DOP853", rtol=RTOL, atol=ATOL, t_eval=T).y.T
        ),
        "python-control, compiled rhs (defaults: RK45)": pc(None),
        "python-control, compiled rhs (DOP853, rtol 1e-8)": pc(dict(method="DOP853", rtol=RTOL, atol=ATOL)),
        "scipy solve_ivp, compiled rhs (RK45, rtol 1e-8)": sp("RK45"),
        "scipy solve_ivp, compiled rhs (DOP853, rtol 1e-8)": sp("DOP853"),
        "pvtol.simulate (dop853, rtol 1e-8, exact steps to outputs)": lambda T: (
            pvtol.simulate(X0, T_FINAL, rtol=RTOL, atol=ATOL, t_eval=T, interpolate=False).states
        ),
        "pvtol.Simulator.run (dop853, rtol 1e-8)": lambda T: simulators[len(T)].run(X0).states,
        "pvtol.simulate (dop853, rtol 1e-8)": lambda T: (
            pvtol.simulate(X0, T_FINAL, rtol=RTOL, atol=ATOL, t_eval=T).states
        ),
    }
    contenders = {}
    for label, run in runners.items():
        inner = 100 if label.startswith("pvtol") else 1  # tens of µs: timed over loops of calls
        times = {
            f"time_{g}_s": median_time(lambda run=run, T=T, inner=inner: [run(T) for _ in range(inner)], args.repeats)
            / inner
            for g, T in grids.items()
        }
        contenders[label] = {**times, **accuracy(run(GRID))}

    ours = contenders["pvtol.simulate (dop853, rtol 1e-8)"]
    print(
        f"One trajectory: the paper's example, 20 s; time with output at t = 0 and 20 only, and on {GRID.size} "
        f"times (median of {args.repeats}; ratio = contender time / pvtol time; "
        f"errors on the {GRID.size}-point grid)\n"
    )
    print(
        "| contender | time, final state | ratio | time, 201 outputs | ratio | max y error vs closed form "
        "| max state error vs reference |"
    )
    print("|---|--:|--:|--:|--:|--:|--:|")
    for label, c in contenders.items():
        for g in grids:
            c[f"ratio_{g}"] = c[f"time_{g}_s"] / ours[f"time_{g}_s"]
        print(
            f"| {label} | {c['time_final_s'] * 1e3:.3f} ms | {c['ratio_final']:.0f} "
            f"| {c['time_grid_s'] * 1e3:.3f} ms "
            f"| {c['ratio_grid']:.0f} | {c['y_err_vs_closed_form']:.2e} | {c['max_state_err_vs_reference']:.2e} |"
        )

    return contenders


def python_law(args) -> dict:
    """The paper's law written in Python (controller=function) against the compiled law."""
    ours = lambda: pvtol.simulate(X0, T_FINAL, rtol=RTOL, atol=ATOL, t_eval=GRID)  # noqa: E731
    t_ours = median_time(ours, args.repeats)

    def law(t, s):
        """The paper's law as a user writes it in Python (the package's own expression, not compiled)."""
        return paper_terms.py_func(*s, 2.0, 1.0, 2.0, 1.0, 2.0, 1.0, 1.0, 0.0, 0.0)[:2]

    def run_python_law():
        return pvtol.simulate(X0, T_FINAL, controller=law, rtol=RTOL, atol=ATOL, t_eval=GRID)

    t_py = median_time(run_python_law, args.repeats)
    same = bool(np.array_equal(run_python_law().states, ours().states))
    fig = {"time_s": t_py, "compiled_time_s": t_ours, "ratio": t_py / t_ours, "bitwise_equal": same}
    print(
        f"\nThe paper's law written in Python (controller=function), same example and grid: {t_py * 1e3:.2f} ms, "
        f"{fig['ratio']:.0f}x the compiled law; states bit for bit equal: {same}"
    )
    return fig


def _box(n: int) -> np.ndarray:
    return BOX_LO + (BOX_HI - BOX_LO) * np.random.default_rng(0).random((n, 6))


def batch(args) -> dict:
    """The README's box batch: final state only and the default 201 outputs; scipy on a sample."""
    X = _box(args.batch)
    # warm-up: as many states as make simulate take the lane kernel, so its compile (or cache
    # load) is not timed (fewer run on the scalar kernel, see LANE_MIN_BATCH)
    warm = X[: max(64, min(len(X), LANE_MIN_BATCH))]
    pvtol.simulate(warm, T_FINAL, rtol=RTOL, atol=ATOL, t_eval=[0.0, T_FINAL])
    pvtol.simulate(warm, T_FINAL, rtol=RTOL, atol=ATOL)
    out = {"n": args.batch, "cores": os.cpu_count()}
    for name, t_eval in (("final", [0.0, T_FINAL]), ("201", None)):
        times = []
        for _ in range(max(1, args.repeats // 2)):
            bres = None  # one result at a time, as a user's loop holds them (the 201 outputs' take 1.3 GB)
            t0 = time.perf_counter()
            bres = pvtol.simulate(X, T_FINAL, rtol=RTOL, atol=ATOL, **({"t_eval": t_eval} if t_eval else {}))
            times.append(time.perf_counter() - t0)
        t = float(np.median(times))
        out[name] = {
            "time_s": t,
            "trajectories_per_s": args.batch / t,
            "per_trajectory_us": t / args.batch * 1e6,
            "status_counts": bres.status_counts(),
            "median_steps": float(np.median(bres.n_steps)),
            "repeats": len(times),
        }
    # what the machine takes to give the 201 outputs' arrays fresh memory: pvtol's fill (as each run
    # fills its outputs: pvtol.simulation.batch._filled) of arrays of their size (the last result
    # still held, so the memory is new), timed after the runs
    t0 = time.perf_counter()
    fresh = [_filled(a.shape, np.nan, np.float64) for a in (bres.states_all, bres.inputs_all)]
    out["201"]["fresh_memory_s"] = time.perf_counter() - t0
    out["201"]["output_bytes"] = sum(a.nbytes for a in fresh)
    del fresh, bres
    sample = X[: args.scipy_sample]
    t0 = time.perf_counter()
    for x in sample:
        solve_ivp(
            lambda t, s: closed_loop(s, 0.0),
            (0, T_FINAL),
            x,
            method="DOP853",
            rtol=RTOL,
            atol=ATOL,
            t_eval=[0.0, T_FINAL],
        )
    t_scipy = (time.perf_counter() - t0) / len(sample)
    f = out["final"]
    out.update(scipy_dop853_per_trajectory_us=t_scipy * 1e6, ratio_scipy_to_pvtol=t_scipy / (f["time_s"] / args.batch))
    print(
        f"\nBatch: {args.batch} random initial states (box in the docstring), 20 s, rtol 1e-8, "
        f"{os.cpu_count()} cores (median of {f['repeats']})"
    )
    for name in ("final", "201"):
        r = out[name]
        print(
            f"  pvtol.simulate, {name} output(s): {r['time_s']:.2f} s = {r['trajectories_per_s']:,.0f} "
            f"trajectories/s ({r['per_trajectory_us']:.1f} µs each; median {r['median_steps']:.0f} steps); "
            f"status {r['status_counts']}"
        )
    r = out["201"]
    print(
        f"  pvtol filling arrays of the 201 outputs' size ({r['output_bytes'] / 1e9:.2f} GB) in fresh memory: "
        f"{r['fresh_memory_s']:.2f} s (how much of the 201-output time is the machine's first touch of memory)"
    )
    print(
        f"  scipy solve_ivp DOP853, one by one on {len(sample)} of them: {t_scipy * 1e3:.2f} ms each "
        f"-> pvtol is {out['ratio_scipy_to_pvtol']:.0f}x faster per trajectory"
    )
    return out


def rk4(args) -> dict:
    """method="rk4", dt = 1e-3: trajectory-steps/s and the fraction of the arithmetic limit."""
    from limits import peak_fma, rk4_step_flops

    X = _box(args.rk4_batch)
    steps = round(args.rk4_t / 1e-3)
    run = lambda: pvtol.simulate(X, args.rk4_t, method="rk4", dt=1e-3, t_eval=[0.0, args.rk4_t])  # noqa: E731
    t = median_time(run, max(1, args.repeats // 2))
    flops, peak = rk4_step_flops(), peak_fma()
    rate = args.rk4_batch * steps / t
    limit = peak["flops_per_s"] / flops["per_step"]
    out = {
        "n": args.rk4_batch,
        "steps": steps,
        "time_s": t,
        "steps_per_s": rate,
        "flops_per_step": flops["per_step"],
        "peak_flops_per_s": peak["flops_per_s"],
        "packed_fma_in_asm": peak["packed_fma_in_asm"],
        "arithmetic_limit_steps_per_s": limit,
        "fraction_of_limit": rate / limit,
    }
    print(
        f"\nrk4, dt = 1e-3: {args.rk4_batch} states x {steps} steps: {rate:.3g} trajectory-steps/s; peak FMA loop "
        f"{peak['flops_per_s']:.3g} flop/s, {flops['per_step']} flops per step -> limit {limit:.3g} steps/s, "
        f"fraction {rate / limit:.1%}"
    )
    return out


def _cli(args_list: list[str], env: dict | None = None) -> dict:
    """A `pvtol` command in a fresh process: wall time and peak resident memory (benchmarks/memory.py)."""
    from memory import measure

    return measure([sys.executable, "-m", "pvtol", *args_list], env)


def law_and_field(args) -> dict:
    """The bounds the law and the field's own evaluation, and the method's arithmetic, put on the
    workloads (benchmarks/limits.py)."""
    from limits import measure, report

    print(
        "\nWhat bounds the batch kernel: the law and the field alone, the method's arithmetic alone "
        "(benchmarks/limits.py)"
    )
    r = measure(args.batch, args.rk4_batch, max(1, args.repeats // 2))
    report(r)
    return r


def theorem(args) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        r = _cli(["theorem", "--n", str(args.theorem_n), "--out", f"{tmp}/out", "--no-progress"])
    print(
        f"\npvtol theorem --n {args.theorem_n}: {r['wall_s']:.1f} s wall, peak memory "
        f"{r['peak_rss_bytes'] / 2**20:,.0f} MiB; {r['stdout'][0] if r['stdout'] else ''}"
    )
    return {"n": args.theorem_n, **r}


def roa(args) -> dict:
    from memory import ROA_SLICE

    with tempfile.TemporaryDirectory() as tmp:
        r = _cli(["roa", *ROA_SLICE, "--resolution", str(args.roa_resolution), "--out", f"{tmp}/out", "--no-progress"])
    print(
        f"\npvtol roa {args.roa_resolution} x {args.roa_resolution}: {r['wall_s']:.1f} s wall, peak memory "
        f"{r['peak_rss_bytes'] / 2**20:,.0f} MiB"
    )
    return {"resolution": args.roa_resolution, **r}


def reproduce(args) -> dict:
    """`pvtol reproduce` in fresh processes: an empty compiled-code cache (the compile included), then warm."""
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as tmp:
        env = {"PVTOL_CACHE_DIR": cache}
        cold = _cli(["reproduce", "--out", f"{tmp}/cold"], env)["wall_s"]
        warm = [_cli(["reproduce", "--out", f"{tmp}/warm{i}"], env)["wall_s"] for i in range(max(1, args.repeats // 2))]
    out = {"cold_s": cold, "warm_s": float(np.median(warm)), "warm_repeats": len(warm)}
    print(
        f"\npvtol reproduce: {cold:.1f} s with an empty cache (compile included), {out['warm_s']:.2f} s warm "
        f"(median of {len(warm)})"
    )
    return out


def diffrax(args) -> dict | None:
    from jax_peer import diffrax_figures, missing

    why = missing()
    if why:
        print("\n" + why)
        return None
    f = diffrax_figures(_box(args.jax_batch), X0, max(1, args.repeats // 2))
    print(
        f"\ndiffrax {f['jax']} Dopri8, PIDController rtol 1e-8 atol 1e-10, jit (compile excluded): batch of "
        f"{f['n']} via vmap {f['batch_time_s']:.2f} s = {f['batch_trajectories_per_s']:,.0f} trajectories/s "
        f"(compile {f['batch_compile_s']:.1f} s); one trajectory {f['single_time_s'] * 1e6:.0f} µs (compile "
        f"{f['single_compile_s']:.1f} s); final states against pvtol.simulate: largest difference "
        f"{f['batch_max_abs_diff_vs_pvtol']:.1e} (batch), {f['single_max_abs_diff_vs_pvtol']:.1e} (one)"
    )
    return f


def startup(args) -> dict:
    st = startup_times(args.startup_repeats)
    print("\nStart-up in fresh processes (benchmarks/startup.py; empty compiled-code cache unless said):")
    for label, t in st.items():
        print(f"  {label}: {t:.2f} s")
    return st


WORKLOADS = {
    "single": single,
    "python_law": python_law,
    "batch": batch,
    "rk4": rk4,
    "limits": law_and_field,
    "theorem": theorem,
    "roa": roa,
    "reproduce": reproduce,
    "diffrax": diffrax,
    "startup": startup,
}


def _row(rows, what, now, target, unit, *, higher=True, comparable=True):
    """A table row: now and target in unit (a format function), ratio >= 1 when met."""
    ratio = (now / target if higher else target / now) if comparable and now and target else None
    rows.append(
        (
            what,
            unit(now),
            ("≥ " if higher else "≤ ") + unit(target),
            "–" if ratio is None else f"{ratio:.2f} ({'met' if ratio >= 1 else 'not met'})",
        )
    )


def target_table(out: dict, args) -> list[tuple]:
    """The targets against this run's figures."""
    rows: list[tuple] = []
    rate = lambda v: f"{v:,.0f}/s"  # noqa: E731
    us = lambda v: f"{v * 1e6:.0f} µs"  # noqa: E731
    sec = lambda v: f"{v:.1f} s"  # noqa: E731
    mib = lambda v: f"{v / 2**20:,.0f} MiB"  # noqa: E731
    times = lambda v: f"{v:.0f}×"  # noqa: E731
    if "batch" in out:
        b = out["batch"]
        _row(rows, f"batch {b['n']:,}, final state (trajectories/s)", b["final"]["trajectories_per_s"], 200_000, rate)
        _row(rows, f"batch {b['n']:,}, 201 outputs (trajectories/s)", b["201"]["trajectories_per_s"], 150_000, rate)
    if "rk4" in out:
        r = out["rk4"]
        _row(
            rows, f"rk4 dt 1e-3, {r['n']:,} states (trajectory-steps/s)", r["steps_per_s"], 6e7, lambda v: f"{v:.3g}/s"
        )
        _row(rows, "rk4, fraction of the arithmetic limit", r["fraction_of_limit"], 0.6, lambda v: f"{v:.0%}")
    if "limits" in out:  # target / bound > 1: the target is above what the law and the field alone allow
        L = out["limits"]
        for key, what, unit, b, tgt, higher in (
            ("batch", "batch, final state", rate, "bound", "target", True),
            ("rk4", "rk4", lambda v: f"{v:.3g}/s", "bound", "target", True),
            (
                "single",
                "one trajectory, Simulator.run, final state",
                lambda v: f"{v:.0f} µs",
                "bound_us",
                "target_us",
                False,
            ),
            ("theorem", "pvtol theorem, 1,000,000 states", sec, "bound_s", "target_s", False),
            ("roa", "pvtol roa 400 × 400", sec, "bound_s", "target_s", False),
        ):
            r = L[key]
            for bound, which in ((b, "the law and the field alone"), ("method_bound", "the method's arithmetic alone")):
                if bound not in r:
                    continue
                ratio = r[tgt] / r[bound] if higher else r[bound] / r[tgt]
                rows.append(
                    (
                        f"{what}: {which} (measured bound; benchmarks/limits.py)",
                        unit(r[bound]),
                        ("≥ " if higher else "≤ ") + unit(r[tgt]),
                        f"out of reach at this run's speed: {ratio:.2f}× past the bound"
                        if ratio > 1
                        else f"within the bound ({1 / ratio:.2f}× room)",
                    )
                )
    if "single" in out:
        c = out["single"]
        run, sim = c["pvtol.Simulator.run (dop853, rtol 1e-8)"], c["pvtol.simulate (dop853, rtol 1e-8)"]
        _row(rows, "one trajectory, Simulator.run, final state", run["time_final_s"], 30e-6, us, higher=False)
        _row(rows, "one trajectory, Simulator.run, 201 outputs", run["time_grid_s"], 40e-6, us, higher=False)
        _row(rows, "one trajectory, pvtol.simulate, final state", sim["time_final_s"], 80e-6, us, higher=False)
        for label, who, target in (
            ("python-control, compiled rhs (DOP853, rtol 1e-8)", "python-control nlsys", 300),
            ("scipy solve_ivp, compiled rhs (DOP853, rtol 1e-8)", "scipy solve_ivp", 80),
        ):
            for g, name in (("final", "final state"), ("grid", "201 outputs")):
                _row(
                    rows,
                    f"{who} (DOP853, compiled rhs) time / pvtol.simulate's, {name}",
                    c[label][f"ratio_{g}"],
                    target,
                    times,
                )
    if "theorem" in out:
        t = out["theorem"]
        full = t["n"] == 1_000_000
        _row(rows, f"pvtol theorem, {t['n']:,} states (wall)", t["wall_s"], 20.0, sec, higher=False, comparable=full)
        _row(
            rows,
            f"pvtol theorem, {t['n']:,} states (peak memory; 10^7 in benchmarks/memory.py)",
            t["peak_rss_bytes"],
            2 * 2**30,
            mib,
            higher=False,
        )
    if "roa" in out:
        r = out["roa"]
        full = r["resolution"] == 400
        _row(
            rows,
            f"pvtol roa {r['resolution']} × {r['resolution']} (wall)",
            r["wall_s"],
            4.0,
            sec,
            higher=False,
            comparable=full,
        )
        _row(
            rows,
            f"pvtol roa {r['resolution']} × {r['resolution']} (peak memory)",
            r["peak_rss_bytes"],
            2 * 2**30,
            mib,
            higher=False,
        )
    if "reproduce" in out:
        r = out["reproduce"]
        _row(rows, "pvtol reproduce, empty cache (compile included)", r["cold_s"], 30.0, sec, higher=False)
        _row(rows, "pvtol reproduce, warm", r["warm_s"], 1.0, sec, higher=False)
    if out.get("diffrax"):
        d = out["diffrax"]
        if "batch" in out:
            rows.append(
                (
                    f"diffrax Dopri8 vmap batch of {d['n']:,} (trajectories/s)",
                    rate(d["batch_trajectories_per_s"]),
                    "(peer)",
                    f"pvtol {out['batch']['final']['trajectories_per_s'] / d['batch_trajectories_per_s']:.1f}× faster",
                )
            )
        if "single" in out:
            t_sim = out["single"]["pvtol.simulate (dop853, rtol 1e-8)"]["time_final_s"]
            rows.append(
                (
                    "diffrax one trajectory, final state",
                    us(d["single_time_s"]),
                    "(peer)",
                    f"pvtol.simulate {d['single_time_s'] / t_sim:.1f}× faster",
                )
            )
    elif "diffrax" in out:
        rows.append(("diffrax", "skipped (not installed)", "(peer)", "–"))
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", nargs="+", choices=list(WORKLOADS), help="workloads to run (default: all)")
    ap.add_argument("--quick", action="store_true", help="small sizes, 3 repeats: the whole run in minutes")
    ap.add_argument("--batch", type=int, help="trajectories in the batch (default 100000; quick 20000)")
    ap.add_argument("--repeats", type=int, help="timed runs per contender (default 7; quick 3)")
    ap.add_argument("--scipy-sample", type=int, help="batch members scipy integrates (default 200; quick 50)")
    ap.add_argument("--rk4-batch", type=int, help="states of the rk4 workload (default 20000; quick 5000)")
    ap.add_argument("--rk4-t", type=float, help="horizon of the rk4 workload, s (default 1; quick 0.2)")
    ap.add_argument("--theorem-n", type=int, help="states of the theorem run (default 1000000; quick 100000)")
    ap.add_argument("--roa-resolution", type=int, help="cells per axis of the roa run (default 400; quick 100)")
    ap.add_argument("--jax-batch", type=int, help="trajectories of diffrax's vmapped batch (default 10000; quick 2000)")
    ap.add_argument("--startup-repeats", type=int, help="fresh processes per start-up figure (default 5; quick 2)")
    ap.add_argument("--skip-compile", action="store_true", help="skip the start-up and reproduce workloads")
    ap.add_argument("--json", help="also write the figures to this JSON file")
    args = ap.parse_args(argv)
    sizes = {
        "batch": (100_000, 20_000),
        "repeats": (7, 3),
        "scipy_sample": (200, 50),
        "rk4_batch": (20_000, 5_000),
        "rk4_t": (1.0, 0.2),
        "theorem_n": (1_000_000, 100_000),
        "roa_resolution": (400, 100),
        "jax_batch": (10_000, 2_000),
        "startup_repeats": (5, 2),
    }
    for k, (full, quick) in sizes.items():
        if getattr(args, k) is None:
            setattr(args, k, quick if args.quick else full)
    names = args.only or [n for n in WORKLOADS if not (args.skip_compile and n in ("startup", "reproduce"))]
    out = {
        "numba_threads": int(os.environ.get("NUMBA_NUM_THREADS", 0)) or None,
        "cores": os.cpu_count(),
        "quick": args.quick,
    }
    for name in names:
        out[name] = WORKLOADS[name](args)
    rows = target_table(out, args)
    out["targets"] = [dict(zip(("workload", "now", "target", "ratio"), r)) for r in rows]
    try:
        load = os.getloadavg()
        out["load_average"] = load
    except OSError:  # pragma: no cover - not on every platform
        load = None
    print(
        f"\nThe targets, this run ({os.cpu_count()} cores"
        + (f"; load average {load[0]:.1f}, {load[1]:.1f}, {load[2]:.1f} at the end" if load else "")
        + ("; --quick sizes" if args.quick else "")
        + "): ratio >= 1 meets the target\n"
    )
    print("| workload | now | target | ratio |\n|---|--:|--:|--:|")
    for r in rows:
        print("| " + " | ".join(r) + " |")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2, default=str)
    return 0


if __name__ == "__main__":
    sys.exit(main())
