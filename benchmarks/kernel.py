"""The batch kernel and the single-run path, new code against the landed code, in one run.

    python benchmarks/kernel.py [--baseline main] [--batch 100000] [--rk4-batch 20000] [--rk4-t 1]
                                [--repeats 3] [--json FILE]

Two worker processes, one importing this checkout's `pvtol`, one importing the `pvtol` of git
revision --baseline (extracted with `git archive` into a temporary folder; --baseline none skips
it), run the same workloads in turns (landed, new, landed, new, ...), so that both see the same
load on a shared machine; each figure is the median of --repeats timed runs after a warm-up.

Workloads (those of benchmarks/run.py's target table that the kernels touch):

- batch: --batch initial states drawn uniformly (seed 0) from the README's box (x, y in [-5, 5],
  theta in [-pi/3, pi/3], x_dot, y_dot in [-3, 3], theta_dot in [-1, 1]), the paper's law at
  eps = 0, 20 s, dop853 rtol 1e-8 atol 1e-10, output at t = 0 and 20 only ("final"), and on the
  default 201 output times ("201": the new code by its continuous extension, and by exact steps,
  interpolate=False, which is what the landed code does);
- rk4: --rk4-batch states of the same box, method "rk4", dt = 1e-3, over --rk4-t seconds, final
  state only: trajectory-steps per second;
- one trajectory: the paper's example (x0 = (2, 4, pi/3, 3, 1, 1), 20 s, rtol 1e-8), final state
  and 201 outputs, through `pvtol.simulate` and (new code) `pvtol.Simulator(...).run`.

Accuracy of the outputs: the paper's example on 201 times, continuous extension and exact steps,
against scipy DOP853 at 1e-13 (the new code only).

The arithmetic limit (benchmarks/limits.py's): a measured peak loop of packed fused
multiply-adds on every core gives the machine's flop rate; the flops of one RK4 step of the
paper's closed loop are counted by running the package's own law, field and trig on a counting
number type, plus the Runge-Kutta combinations. fraction = (trajectory-steps/s x flops per step)
/ peak flops/s.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

import numpy as np
from timing import median_time

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
T_FINAL = 20.0
RTOL, ATOL = 1e-8, 1e-10
BOX_LO = np.array([-5, -5, -np.pi / 3, -3, -3, -1.0])
BOX_HI = -BOX_LO


# ----------------------------------------------------------------------------- worker side


def _box(n: int) -> np.ndarray:
    rng = np.random.default_rng(0)
    return BOX_LO + (BOX_HI - BOX_LO) * rng.random((n, 6))


def _workloads(args) -> dict:
    """name -> (callable, unit count): what one call does, and how many trajectories (or steps)."""
    import pvtol

    new = hasattr(pvtol, "Simulator")
    X = _box(args.batch)
    Xr = _box(args.rk4_batch)
    x0 = np.array(pvtol.PAPER_X0)
    final = [0.0, T_FINAL]
    kw = dict(rtol=RTOL, atol=ATOL)
    w = {
        "batch_final": (lambda: pvtol.simulate(X, T_FINAL, t_eval=final, **kw), args.batch),
        "batch_201_exact": (
            lambda: pvtol.simulate(X, T_FINAL, **kw, **({"interpolate": False} if new else {})),
            args.batch,
        ),
        "rk4": (
            lambda: pvtol.simulate(Xr, args.rk4_t, method="rk4", dt=1e-3, t_eval=[0.0, args.rk4_t]),
            args.rk4_batch * round(args.rk4_t / 1e-3),
        ),
        "single_simulate_final": (lambda: pvtol.simulate(x0, T_FINAL, t_eval=final, **kw), 1),
        "single_simulate_201": (lambda: pvtol.simulate(x0, T_FINAL, **kw), 1),
    }
    if new:
        w["batch_201"] = (lambda: pvtol.simulate(X, T_FINAL, **kw), args.batch)
        sim_f = pvtol.Simulator(t_final=T_FINAL, t_eval=final, **kw)
        sim_g = pvtol.Simulator(t_final=T_FINAL, **kw)
        w["single_run_final"] = (lambda: sim_f.run(x0), 1)
        w["single_run_201"] = (lambda: sim_g.run(x0), 1)
        w["single_simulate_201_exact"] = (lambda: pvtol.simulate(x0, T_FINAL, interpolate=False, **kw), 1)
    else:
        w["batch_201"] = w["batch_201_exact"]
    return w


def accuracy() -> dict:
    """The paper's example on 201 outputs: largest error of the continuous extension and of exact
    steps against scipy DOP853 at rtol = atol = 1e-13 (NumPy rhs), and between the two, relative
    to each state's largest value, per method and rtol (atol = rtol / 100)."""
    from scipy.integrate import solve_ivp

    import pvtol
    from pvtol.controllers.paper import paper_terms
    from pvtol.model.dynamics import accelerations

    def f(t, s):
        r = paper_terms.py_func(*s, 2.0, 1.0, 2.0, 1.0, 2.0, 1.0, 1.0, 0.0, 0.0)
        return [s[3], s[4], s[5], *accelerations.py_func(s[2], r[0], r[1], 0.0, 1.0)]

    x0, grid = np.array(pvtol.PAPER_X0), np.linspace(0, T_FINAL, 201)
    ref = solve_ivp(f, (0, T_FINAL), x0, method="DOP853", rtol=1e-13, atol=1e-13, t_eval=grid).y.T
    scale = np.max(np.abs(ref), axis=0)
    out = {}
    for method in ("dop853", "dopri5"):
        for rtol in (1e-8, 1e-10):
            d = pvtol.simulate(x0, T_FINAL, method=method, rtol=rtol, atol=rtol / 100).states
            e = pvtol.simulate(x0, T_FINAL, method=method, rtol=rtol, atol=rtol / 100, interpolate=False).states
            out[f"{method} rtol {rtol:g}"] = {
                "dense_vs_reference": float(np.max(np.abs(d - ref))),
                "exact_vs_reference": float(np.max(np.abs(e - ref))),
                "dense_vs_exact_relative": float(np.max(np.abs(d - e) / scale)),
            }
    return out


def worker(args) -> int:
    """Answer one JSON line per request on stdin: {"name": ..., "repeats": ...} -> {"time_s", "units"}."""
    import pvtol

    w = _workloads(args)
    print(json.dumps({"ready": sorted(w), "pvtol": str(Path(pvtol.__file__).parent)}), flush=True)
    for line in sys.stdin:
        req = json.loads(line)
        name = req["name"]
        if name == "asm":  # packed arithmetic in the paper's lane driver (new code only)
            try:
                from pvtol.integrators.lanes import packed_instructions
                from pvtol.simulation.lanes import paper_driver
            except ImportError:
                print(json.dumps({"name": name, "counts": None}), flush=True)
                continue
            from pvtol._jit import compiled

            compiled(paper_driver)  # loaded or compiled here when no workload asked ran it (--only single_*)
            print(json.dumps({"name": name, "counts": packed_instructions(paper_driver)}), flush=True)
            continue
        if name == "accuracy":
            print(json.dumps({"name": name, "errors": accuracy() if hasattr(pvtol, "Simulator") else None}), flush=True)
            continue
        if name not in w:
            print(json.dumps({"name": name, "missing": True}), flush=True)
            continue
        fn, units = w[name]
        # a single trajectory is timed in loops of many calls (timer resolution), the rest one call each
        inner = 200 if name.startswith("single") else 1
        t = median_time(lambda fn=fn, inner=inner: [fn() for _ in range(inner)], req["repeats"]) / inner
        print(json.dumps({"name": name, "time_s": t, "units": units}), flush=True)
    return 0


# ----------------------------------------------------------------------------- orchestration


class Worker:
    def __init__(self, label: str, path: Path, args):
        cmd = [
            sys.executable,
            str(Path(__file__).resolve()),
            "--worker",
            "--batch",
            str(args.batch),
            "--rk4-batch",
            str(args.rk4_batch),
            "--rk4-t",
            str(args.rk4_t),
        ]
        env = {**os.environ, "PYTHONPATH": str(path)}
        self.label = label
        self.proc = subprocess.Popen(
            cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env, cwd=tempfile.gettempdir()
        )
        hello = json.loads(self.proc.stdout.readline())
        self.names, self.where = set(hello["ready"]), hello["pvtol"]

    def ask(self, name: str, repeats: int) -> dict:
        self.proc.stdin.write(json.dumps({"name": name, "repeats": repeats}) + "\n")
        self.proc.stdin.flush()
        return json.loads(self.proc.stdout.readline())

    def close(self):
        self.proc.stdin.close()
        self.proc.wait()


def landed_tree(rev: str, dest: Path) -> Path:
    """The package of git revision rev, extracted under dest (dest/pvtol)."""
    data = subprocess.run(
        ["git", "-C", str(ROOT), "archive", "--format=tar", rev, "pvtol"], check=True, capture_output=True
    ).stdout
    tar = dest / "landed.tar"
    tar.write_bytes(data)
    with tarfile.open(tar) as tf:
        tf.extractall(dest, filter="data")
    return dest


ORDER = [
    "single_simulate_final",
    "single_simulate_201",
    "single_simulate_201_exact",
    "single_run_final",
    "single_run_201",
    "batch_final",
    "batch_201",
    "batch_201_exact",
    "rk4",
]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--baseline", default="main", help="git revision of the landed code ('none': skip it)")
    ap.add_argument("--batch", type=int, default=100_000)
    ap.add_argument("--rk4-batch", type=int, default=20_000)
    ap.add_argument("--rk4-t", type=float, default=1.0, help="horizon of the rk4 workload, s (default 1)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--only", nargs="*", help="workloads to run (default: all)")
    ap.add_argument("--json", help="also write the figures to this JSON file")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        return worker(args)
    sys.path.insert(0, str(ROOT))  # the flop count reads this checkout's law and field

    from limits import peak_fma, rk4_step_flops

    flops = rk4_step_flops()
    peak = peak_fma()
    print(
        f"peak packed FMA loop: {peak['flops_per_s']:.3g} flop/s on {peak['threads']} threads "
        f"(packed FMA in its assembly: {peak['packed_fma_in_asm']}); one RK4 step of the paper's closed loop: "
        f"{flops['per_step']} flops (4 x {flops['per_evaluation']} per evaluation of the law and the field, "
        f"{flops['combinations']} in the RK combinations)"
    )
    limit = peak["flops_per_s"] / flops["per_step"]
    print(f"arithmetic limit: {limit:.3g} RK4 trajectory-steps/s\n")

    with tempfile.TemporaryDirectory() as tmp:
        workers = [Worker("new", ROOT, args)]
        if args.baseline != "none":
            workers.insert(0, Worker(f"landed ({args.baseline})", landed_tree(args.baseline, Path(tmp)), args))
        results: dict[str, dict[str, dict]] = {}
        for name in [n for n in ORDER if not args.only or n in args.only]:
            for w in workers:
                if name in w.names:
                    r = w.ask(name, args.repeats)
                    results.setdefault(name, {})[w.label] = r
                    rate = r["units"] / r["time_s"]
                    what = "µs" if name.startswith("single") else ("steps/s" if name == "rk4" else "traj/s")
                    fig = f"{r['time_s'] * 1e6:.1f} µs" if what == "µs" else f"{rate:,.0f} {what}"
                    print(f"  {name:28s} {w.label:18s} {fig}", flush=True)
        errors = workers[-1].ask("accuracy", 1)["errors"]
        asm = workers[-1].ask("asm", 1)["counts"]
        for w in workers:
            w.close()

    print("\n| workload | landed | new | new / landed (rate) |\n|---|--:|--:|--:|")
    out = {
        "flops": flops,
        "peak": peak,
        "arithmetic_limit_steps_per_s": limit,
        "workloads": results,
        "accuracy": errors,
        "lane_driver_asm": asm,
    }
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    if load:
        out["load_average"] = load
        print(f"\nload average at the end (1, 5, 15 min): {load[0]:.2f}, {load[1]:.2f}, {load[2]:.2f}")
    if asm is not None and not any(asm.values()):
        print(
            "the paper's lane driver was loaded from the compiled-code cache, whose assembly numba does not "
            "keep: set PVTOL_CACHE_DIR to an empty folder to count its packed instructions"
        )
    elif asm:
        print(
            f"packed double-precision instructions in the paper's lane driver: {asm['vmulpd']} vmulpd, "
            f"{asm['vaddpd']} vaddpd, {asm['vdivpd']} vdivpd, {asm['vfmadd']} vfmadd…pd; lines naming ymm "
            f"{asm['ymm']}, zmm {asm['zmm']}"
        )
        if not (asm["vmulpd"] and asm["vdivpd"] and asm["ymm"] + asm["zmm"]):
            print("WARNING: the lane loops did not vectorize (no packed multiply/divide on ymm/zmm)")
    for name, by in results.items():
        new = by.get("new")
        old = next((v for k, v in by.items() if k != "new"), None)
        single = name.startswith("single")

        def show(r, single=single):
            if r is None:
                return "–"
            return f"{r['time_s'] * 1e6:.1f} µs" if single else f"{r['units'] / r['time_s']:,.0f}/s"

        ratio = f"{old['time_s'] / new['time_s']:.2f}×" if new and old else "–"
        print(f"| {name} | {show(old)} | {show(new)} | {ratio} |")
        if name == "rk4" and new:
            frac = new["units"] / new["time_s"] / limit
            out["rk4_fraction_of_limit"] = frac
            print(f"|   rk4, fraction of the arithmetic limit | | {frac:.1%} | |")
    if errors:
        print("\nOutputs of the paper's example (201 times) against scipy DOP853 at 1e-13; atol = rtol / 100:\n")
        print("| method, rtol | continuous extension | exact steps | extension vs exact, relative |\n|---|--:|--:|--:|")
        for k, v in errors.items():
            print(
                f"| {k} | {v['dense_vs_reference']:.2e} | {v['exact_vs_reference']:.2e} | "
                f"{v['dense_vs_exact_relative']:.2e} |"
            )
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
