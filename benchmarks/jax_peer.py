"""diffrax (JAX) on the benchmark's problem: the peer a user would reach for next.

    python benchmarks/jax_peer.py [--batch 20000] [--repeats 3]

Needs the optional extra ``pip install "pvtol[bench-jax]"`` (jax, diffrax); without it
:func:`diffrax_figures` returns None and :func:`missing` says why in one line.

The problem is benchmarks/run.py's: the paper's law (8), (17) with the default gains and eq. (1)
at ε = 0, g = 1, written in jax.numpy; diffrax's Dopri8 (8th order, like DOP853) with a
PIDController at rtol 1e-8, atol 1e-10, from t = 0 to 20 s, final state only; in float64
(``jax_enable_x64``). The batch is the README's box (benchmarks/run.py's, seed 0) through
``jax.vmap`` of one solve, ``jax.jit``-compiled ahead of time: the compile is timed separately
and excluded from the run times (medians of --repeats after a warm-up). One trajectory: the
paper's example x0 = (2, 4, π/3, 3, 1, 1). The final states are compared with
``pvtol.simulate``'s at the same tolerances.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from timing import median_time

T_FINAL = 20.0
RTOL, ATOL = 1e-8, 1e-10


def missing() -> str | None:
    """None if jax and diffrax import, else a one-line reason."""
    try:
        import diffrax  # noqa: F401
        import jax  # noqa: F401
    except ImportError as exc:
        return f'diffrax: skipped ({exc.name or exc} is not installed; pip install "pvtol[bench-jax]")'
    return None


def _solvers():
    import jax

    jax.config.update("jax_enable_x64", True)
    import diffrax
    import jax.numpy as jnp

    ay, by, ax, bx, an, bn, g = 2.0, 1.0, 2.0, 1.0, 2.0, 1.0, 1.0

    def field(t, s, args):
        x, y, th, xd, yd, thd = s[0], s[1], s[2], s[3], s[4], s[5]
        # the paper's law (pvtol.controllers.paper.paper_terms), target (0, 0)
        c = jnp.cos(th)
        sn = jnp.sin(th)
        tn = sn / c
        sec2 = 1.0 + tn * tn
        r2 = -ay * yd - by * y
        u1 = (g + r2) / c
        r2d = -ay * r2 - by * yd
        xdd_m = -tn * (g + r2)
        xddd = -sec2 * thd * (g + r2) - tn * r2d
        r1 = -ax * xd - bx * x
        r1d = -ax * xdd_m - bx * xd
        r1dd = -ax * xddd - bx * xdd_m
        nu = tn + r1 / g
        nud = sec2 * thd + r1d / g
        u2 = (-an * nud - bn * nu - r1dd / g) * (c * c) - 2.0 * tn * thd * thd
        # eq. (1) at eps = 0
        return jnp.stack([xd, yd, thd, -sn * u1, c * u1 - g, u2])

    term = diffrax.ODETerm(field)
    solver = diffrax.Dopri8()
    controller = diffrax.PIDController(rtol=RTOL, atol=ATOL)

    def solve(y0):
        sol = diffrax.diffeqsolve(
            term,
            solver,
            t0=0.0,
            t1=T_FINAL,
            dt0=None,
            y0=y0,
            saveat=diffrax.SaveAt(t1=True),
            stepsize_controller=controller,
            max_steps=200_000,
        )
        return sol.ys[-1], sol.stats["num_accepted_steps"]

    return jax, solve


def diffrax_figures(X: np.ndarray, x0: np.ndarray, repeats: int = 3) -> dict | None:
    """Times, compile times and agreement with pvtol.simulate, or None without jax/diffrax."""
    if missing():
        return None
    import pvtol

    jax, solve = _solvers()
    out = {"jax": jax.__version__, "n": len(X)}
    for name, fn, arg in (("single", solve, x0), ("batch", jax.vmap(solve), X)):
        arg = jax.numpy.asarray(arg)
        t0 = time.perf_counter()
        compiled = jax.jit(fn).lower(arg).compile()
        out[f"{name}_compile_s"] = time.perf_counter() - t0

        def run(compiled=compiled, arg=arg):
            ys, steps = compiled(arg)
            return jax.block_until_ready(ys), steps

        out[f"{name}_time_s"] = median_time(run, repeats)
        ys, steps = run()
        ys = np.asarray(ys).reshape(-1, 6)
        ref = pvtol.simulate(np.asarray(arg).reshape(-1, 6), T_FINAL, rtol=RTOL, atol=ATOL, t_eval=[0.0, T_FINAL])
        mine = np.atleast_2d(ref.states[..., -1, :6]).reshape(-1, 6)
        ok = np.isfinite(ys).all(axis=1) & np.isfinite(mine).all(axis=1)
        diff = np.abs(ys[ok] - mine[ok])
        out[f"{name}_max_abs_diff_vs_pvtol"] = float(diff.max()) if diff.size else float("nan")
        out[f"{name}_max_rel_diff_vs_pvtol"] = (
            float(np.max(diff / (1.0 + np.abs(mine[ok])))) if diff.size else float("nan")
        )
        out[f"{name}_compared"] = int(ok.sum())
        out[f"{name}_median_steps"] = float(np.median(np.asarray(steps)))
    out["batch_trajectories_per_s"] = len(X) / out["batch_time_s"]
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--batch", type=int, default=20_000, help="trajectories in the vmapped batch (default 20000)")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    why = missing()
    if why:
        print(why)
        return 0
    from run import BOX_HI, BOX_LO, X0

    X = BOX_LO + (BOX_HI - BOX_LO) * np.random.default_rng(0).random((args.batch, 6))
    f = diffrax_figures(X, X0, args.repeats)
    for k, v in f.items():
        print(f"{k}: {v:.6g}" if isinstance(v, float) else f"{k}: {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
