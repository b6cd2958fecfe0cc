"""Speed of the hover environments and of the open-loop step, with contenders measured in the same run.

    python benchmarks/gym.py [--repeats 7] [--sizes 1,64,4096] [--json FILE]

Needs the `gym` extra (gymnasium). Measured, each as the median over --repeats timed runs of
enough steps to last about --seconds:

- HoverVectorEnv(N).step (one compiled call for N aircraft: dynamics, reward, termination,
  autoreset), on one thread (its default) and, from N = 256 on, on all cores, in env-steps/s
  (N × vector steps per second), actions fixed at the hover input
  plus a small perturbation, so that episodes end and autoreset is exercised (horizon 200);
- gymnasium's SyncVectorEnv of N HoverEnv: the usual way to vectorize a Python env (capped at
  --sync-max envs, it is slow);
- pvtol.step (validated; one thread, and its default: threads from 256 rows on) and
  step_unchecked (one thread, the env's call) on N states, in steps/s;
- a NumPy-vectorized RK4 of the same ODE (eq. (1), one step of 0.02) on N states: what a user
  without pvtol would write.

The machine is shared; read the ratios, which are measured in the same run.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from functools import partial

import numpy as np


def median_rate(fn, items_per_call: int, repeats: int, seconds: float) -> float:
    """items/s: the median over repeats of (calls × items) / time, calls chosen to last ~seconds."""
    fn()
    t0 = time.perf_counter()
    fn()
    one = max(time.perf_counter() - t0, 1e-7)
    calls = max(1, int(seconds / one))
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        rates.append(calls * items_per_call / (time.perf_counter() - t0))
    return float(np.median(rates))


def numpy_rk4(S, U, dt, eps=0.0, g=1.0):
    """One RK4 step of eq. (1) in NumPy, vectorized over the rows."""

    def f(s):
        th = s[:, 2]
        sn, cs = np.sin(th), np.cos(th)
        u1, u2 = U[:, 0], U[:, 1]
        return np.column_stack([s[:, 3], s[:, 4], s[:, 5], -sn * u1 + eps * cs * u2, cs * u1 + eps * sn * u2 - g, u2])

    k1 = f(S)
    k2 = f(S + 0.5 * dt * k1)
    k3 = f(S + 0.5 * dt * k2)
    k4 = f(S + dt * k3)
    return S + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=7, help="timed runs per figure (default 7)")
    ap.add_argument("--sizes", default="1,64,4096", help="numbers of aircraft N (default 1,64,4096)")
    ap.add_argument("--seconds", type=float, default=0.3, help="length of one timed run (default 0.3 s)")
    ap.add_argument("--sync-max", type=int, default=4096, help="largest N for SyncVectorEnv (default 4096)")
    ap.add_argument("--json", help="also write the figures to this JSON file")
    args = ap.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")]

    import gymnasium
    import numba

    import pvtol
    from pvtol.envs import HoverEnv, HoverVectorEnv
    from pvtol.simulation.openloop import plant_rows, step_unchecked

    opts = dict(horizon=200)
    rng = np.random.default_rng(0)
    rows = []
    print(f"numba threads: {numba.get_num_threads()}, repeats {args.repeats}; rates are medians")
    print(
        "HoverVectorEnv.step in env-steps/s (1 thread, its default; all cores); SyncVectorEnv of HoverEnv; "
        "pvtol.step in steps/s (1 thread; default threads; step_unchecked, 1 thread); NumPy RK4 in steps/s; "
        "ratios: the better pvtol figure over its contender"
    )
    print(
        f"{'N':>6} | {'vector env':>12} | {'all cores':>12} | {'SyncVectorEnv':>13} | {'ratio':>6} | "
        f"{'pvtol.step':>12} | {'default':>12} | {'unchecked':>12} | {'NumPy RK4':>12} | {'ratio':>6}"
    )
    for n in sizes:
        venv = HoverVectorEnv(n, **opts)
        venv.reset(seed=0)
        act = np.tile(np.array([1.0, 0.0], dtype=np.float32), (n, 1))
        act += rng.normal(0, 0.3, act.shape).astype(np.float32)
        # one thread first: after a parallel call OpenMP's workers spin for a while, taking the
        # core from whatever runs next on a 2-core machine
        vec1 = median_rate(partial(venv.step, act), n, args.repeats, args.seconds)
        vec = vec1
        if n >= 256:
            venvp = HoverVectorEnv(n, parallel=True, **opts)
            venvp.reset(seed=0)
            vec = median_rate(partial(venvp.step, act), n, args.repeats, args.seconds)
        sync = None
        if n <= args.sync_max:
            senv = gymnasium.vector.SyncVectorEnv([lambda: HoverEnv(**opts) for _ in range(n)])
            senv.reset(seed=0)
            sync = median_rate(partial(senv.step, act), n, max(3, args.repeats // 2), args.seconds)
        S = rng.uniform(-1, 1, (n, 6))
        U = np.ascontiguousarray(np.tile([1.0, 0.0], (n, 1)))
        out = np.empty_like(S)
        P = plant_rows(None, n)
        npy = median_rate(partial(numpy_rk4, S, U, 0.02), n, args.repeats, args.seconds)
        st1 = median_rate(partial(pvtol.step, S, U, 0.02, out=out, parallel=False), n, args.repeats, args.seconds)
        unc = median_rate(partial(step_unchecked, S, U, P, 0.02, 1, out, parallel=False), n, args.repeats, args.seconds)
        st = median_rate(partial(pvtol.step, S, U, 0.02, out=out), n, args.repeats, args.seconds)
        assert np.allclose(numpy_rk4(S, U, 0.02), pvtol.step(S, U, 0.02), rtol=0, atol=1e-13)
        row = dict(
            n=n,
            vector_env=vec,
            vector_env_1thread=vec1,
            sync_vector_env=sync,
            step=st,
            step_1thread=st1,
            step_unchecked=unc,
            numpy_rk4=npy,
        )
        rows.append(row)
        best, best_step = max(vec, vec1), max(st, st1)
        ratio = f"{best / sync:6.0f}" if sync else f"{'':>6}"
        print(
            f"{n:>6} | {vec1:12.4g} | {vec:12.4g} | {sync if sync else float('nan'):13.4g} | {ratio} | "
            f"{st1:12.4g} | {st:12.4g} | {unc:12.4g} | {npy:12.4g} | {best_step / npy:6.1f}"
        )
    big = max(rows, key=lambda r: r["n"])
    for key in ("vector_env_1thread", "vector_env"):
        print(
            f"target >= 1e6 env-steps/s at N = {big['n']} ({key}): {big[key]:.3g} "
            f"({'met' if big[key] >= 1e6 else 'NOT met'})"
        )
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"rows": rows, "threads": numba.get_num_threads()}, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
