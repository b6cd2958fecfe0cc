"""Speed and accuracy of pvtol.simulate against python-control and scipy, measured in one run.

    python benchmarks/run.py [--batch 100000] [--repeats 7] [--json FILE]

The problem is the paper's section-5 example: x0 = (2, 4, π/3, 3, 1, 1), ε = 0, 20 s, rtol 1e-8
(atol 1e-10), output on 201 evenly spaced times. The contenders get the same closed-loop
equations (the package's own `paper_terms` and `accelerations`), twice: as NumPy code, the way a
user writes a right-hand side for scipy or python-control, and compiled with numba, their best
case, where what is compared is the integration loop alone. Accuracy is the largest error in y(t) against the closed form
y = (y0 + (ẏ0 + y0) t) e^−t (exact at ε = 0) and the largest error in any state against scipy's
DOP853 at rtol = atol = 1e-13. pvtol serves output times by DOP853's continuous extension, as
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
import time

import numpy as np
from numba import njit
from scipy.integrate import solve_ivp

import pvtol
from pvtol.analysis.closed_form import paper_closed_form
from pvtol.controllers.paper import paper_terms
from pvtol.model.dynamics import accelerations

from startup import startup_times
from timing import median_time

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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--batch", type=int, default=100_000, help="trajectories in the batch (default 100000)")
    ap.add_argument("--repeats", type=int, default=7, help="timed runs per contender (default 7)")
    ap.add_argument("--scipy-sample", type=int, default=200, help="batch members scipy integrates (default 200)")
    ap.add_argument("--json", help="also write the figures to this JSON file")
    ap.add_argument("--skip-compile", action="store_true", help="skip the fresh-process start-up and compile timing")
    ap.add_argument("--startup-repeats", type=int, default=5, help="fresh processes per start-up figure (default 5)")
    args = ap.parse_args(argv)

    import control

    y_exact = paper_closed_form(X0, GRID)["y"]
    ref = solve_ivp(lambda t, s: closed_loop(s, 0.0), (0, T_FINAL), X0, method="DOP853", rtol=1e-13, atol=1e-13,
                    t_eval=GRID).y.T

    def accuracy(states):
        return {"y_err_vs_closed_form": float(np.max(np.abs(states[:, 1] - y_exact))),
                "max_state_err_vs_reference": float(np.max(np.abs(states - ref)))}

    grids = {"final": np.array([0.0, T_FINAL]), "grid": GRID}
    sys_cl = control.nlsys(lambda t, x, u, params: closed_loop(x, 0.0), None, inputs=0, outputs=6, states=6,
                           name="pvtol_closed_loop")

    def pc(kw):
        return lambda T: control.input_output_response(sys_cl, T, 0.0, X0, solve_ivp_kwargs=kw).states.T

    def sp(method):
        return lambda T: solve_ivp(lambda t, s: closed_loop(s, 0.0), (0, T_FINAL), X0, method=method, rtol=RTOL,
                                   atol=ATOL, t_eval=T).y.T

    def numpy_rhs(t, s):
        """The same equations as users write them: NumPy on each call (the package's py_funcs)."""
        r = paper_terms.py_func(*s, 2.0, 1.0, 2.0, 1.0, 2.0, 1.0, 1.0, 0.0, 0.0)
        return np.array([s[3], s[4], s[5], *accelerations.py_func(s[2], r[0], r[1], 0.0, 1.0)])

    sys_np = control.nlsys(lambda t, x, u, params: numpy_rhs(t, x), None, inputs=0, outputs=6, states=6,
                           name="pvtol_closed_loop_numpy")
    simulators = {len(T): pvtol.Simulator(t_final=T_FINAL, rtol=RTOL, atol=ATOL, t_eval=T) for T in grids.values()}
    runners = {
        "python-control, NumPy rhs (defaults: RK45)": lambda T: control.input_output_response(
            sys_np, T, 0.0, X0).states.T,
        "python-control, NumPy rhs (DOP853, rtol 1e-8)": lambda T: control.input_output_response(
            sys_np, T, 0.0, X0, solve_ivp_kwargs=dict(method="DOP853", rtol=RTOL, atol=ATOL)).states.T,
        "scipy solve_ivp, NumPy rhs (DOP853, rtol 1e-8)": lambda T: solve_ivp(
            numpy_rhs, (0, T_FINAL), X0, method="DOP853", rtol=RTOL, atol=ATOL, t_eval=T).y.T,
        "python-control, compiled rhs (defaults: RK45)": pc(None),
        "python-control, compiled rhs (DOP853, rtol 1e-8)": pc(dict(method="DOP853", rtol=RTOL, atol=ATOL)),
        "scipy solve_ivp, compiled rhs (RK45, rtol 1e-8)": sp("RK45"),
        "scipy solve_ivp, compiled rhs (DOP853, rtol 1e-8)": sp("DOP853"),
        "pvtol.simulate (dop853, rtol 1e-8, exact steps to outputs)": lambda T: pvtol.simulate(
            X0, T_FINAL, rtol=RTOL, atol=ATOL, t_eval=T, interpolate=False).states,
        "pvtol.Simulator.run (dop853, rtol 1e-8)": lambda T: simulators[len(T)].run(X0).states,
        "pvtol.simulate (dop853, rtol 1e-8)": lambda T: pvtol.simulate(X0, T_FINAL, rtol=RTOL, atol=ATOL,
                                                                        t_eval=T).states,
    }
    contenders = {}
    for label, run in runners.items():
        contenders[label] = {**{f"time_{g}_s": median_time(lambda: run(T), args.repeats) for g, T in grids.items()},
                             **accuracy(run(GRID))}

    ours = contenders["pvtol.simulate (dop853, rtol 1e-8)"]
    print(f"One trajectory: the paper's example, 20 s; time with output at t = 0 and 20 only, and on {GRID.size} "
          f"times (median of {args.repeats}; ratio = contender time / pvtol time; errors on the {GRID.size}-point grid)\n")
    print("| contender | time, final state | ratio | time, 201 outputs | ratio | max y error vs closed form "
          "| max state error vs reference |")
    print("|---|--:|--:|--:|--:|--:|--:|")
    for label, c in contenders.items():
        for g in grids:
            c[f"ratio_{g}"] = c[f"time_{g}_s"] / ours[f"time_{g}_s"]
        print(f"| {label} | {c['time_final_s'] * 1e3:.3f} ms | {c['ratio_final']:.0f} | {c['time_grid_s'] * 1e3:.3f} ms "
              f"| {c['ratio_grid']:.0f} | {c['y_err_vs_closed_form']:.2e} | {c['max_state_err_vs_reference']:.2e} |")

    def python_law(t, s):
        """The paper's law as a user writes it in Python (the package's own expression, not compiled)."""
        return paper_terms.py_func(*s, 2.0, 1.0, 2.0, 1.0, 2.0, 1.0, 1.0, 0.0, 0.0)[:2]

    def run_python_law():
        return pvtol.simulate(X0, T_FINAL, controller=python_law, rtol=RTOL, atol=ATOL, t_eval=GRID)

    t_py = median_time(run_python_law, args.repeats)
    same = bool(np.array_equal(run_python_law().states, runners["pvtol.simulate (dop853, rtol 1e-8)"](GRID)))
    python_law_fig = {"time_s": t_py, "compiled_time_s": ours["time_grid_s"], "ratio": t_py / ours["time_grid_s"],
                      "bitwise_equal": same}
    print(f"\nThe paper's law written in Python (controller=function), same example and grid: {t_py * 1e3:.2f} ms, "
          f"{python_law_fig['ratio']:.0f}x the compiled law; states bit for bit equal: {same}")

    rng = np.random.default_rng(0)
    X = BOX_LO + (BOX_HI - BOX_LO) * rng.random((args.batch, 6))
    pvtol.simulate(X[:64], T_FINAL, rtol=RTOL, atol=ATOL, t_eval=[0.0, T_FINAL])  # warm-up
    batch_times = []
    for _ in range(max(1, args.repeats // 2)):
        t0 = time.perf_counter()
        bres = pvtol.simulate(X, T_FINAL, rtol=RTOL, atol=ATOL, t_eval=[0.0, T_FINAL])
        batch_times.append(time.perf_counter() - t0)
    t_batch = float(np.median(batch_times))
    sample = X[: args.scipy_sample]
    t0 = time.perf_counter()
    for x in sample:
        solve_ivp(lambda t, s: closed_loop(s, 0.0), (0, T_FINAL), x, method="DOP853", rtol=RTOL, atol=ATOL,
                  t_eval=[0.0, T_FINAL])
    t_scipy = (time.perf_counter() - t0) / len(sample)
    batch = {"n": args.batch, "time_s": t_batch, "trajectories_per_s": args.batch / t_batch,
             "per_trajectory_us": t_batch / args.batch * 1e6, "status_counts": bres.status_counts(),
             "median_steps": float(np.median(bres.n_steps)), "scipy_dop853_per_trajectory_us": t_scipy * 1e6,
             "ratio_scipy_to_pvtol": t_scipy / (t_batch / args.batch), "cores": os.cpu_count()}
    print(f"\nBatch: {args.batch} random initial states (box in the docstring), 20 s, rtol 1e-8, "
          f"{os.cpu_count()} cores (median of {len(batch_times)})")
    print(f"  pvtol.simulate: {t_batch:.2f} s = {batch['trajectories_per_s']:,.0f} trajectories/s "
          f"({batch['per_trajectory_us']:.1f} µs each; median {batch['median_steps']:.0f} steps); "
          f"status {bres.status_counts()}")
    print(f"  scipy solve_ivp DOP853, one by one on {len(sample)} of them: {t_scipy * 1e3:.2f} ms each "
          f"-> pvtol is {batch['ratio_scipy_to_pvtol']:.0f}x faster per trajectory")

    out = {"single": contenders, "python_law": python_law_fig, "batch": batch, "numba_threads": int(os.environ.get("NUMBA_NUM_THREADS", 0)) or None}
    if not args.skip_compile:
        out["startup"] = st = startup_times(args.startup_repeats)
        print("\nStart-up in fresh processes (benchmarks/startup.py; empty compiled-code cache unless said):")
        for label, t in st.items():
            print(f"  {label}: {t:.2f} s")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
