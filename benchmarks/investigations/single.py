"""The Python side of one trajectory: Simulator.run and simulate against the compiled call alone.

    python benchmarks/investigations/single.py [--baseline main] [--repeats 21] [--inner 200] [--json FILE]

The paper's example (x0 = pvtol.PAPER_X0, 20 s, dop853 rtol 1e-8, atol 1e-10), final state only
(t_eval = [0, 20]) and 201 outputs (t_eval = 201 evenly spaced times, as benchmarks/run.py
passes them), timed as:

- run: ``pvtol.Simulator(...).run(x0)`` (one Simulator per output grid, made once);
- simulate: ``pvtol.simulate(x0, 20.0, rtol=..., atol=..., t_eval=...)``;
- kernel: the compiled call alone, ``pvtol.integrators.kernel.entry_point(solve_batch_serial)``
  called with the arguments a run built (captured from one run, then reused);
- run, no kernel / simulate, no kernel: the same calls with the compiled call replaced by one
  that does nothing: the Python side alone.

Python side = run - kernel (medians of the same round robin), and the no-kernel time beside it.
Two worker processes, this checkout and git revision --baseline (extracted with `git archive`;
'none' skips it), answer one round at a time in turns, so both see the same load on a shared
machine; a round times every workload for --inner calls, interleaved in ten slices (so that
a change of load meets them all); figures are medians over --repeats rounds, after a warm-up
round.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]  # the checkout: benchmarks/investigations/ is two levels down
T_FINAL = 20.0
RTOL, ATOL = 1e-8, 1e-10
NAMES = ["run", "kernel", "simulate", "run, no kernel", "simulate, no kernel"]
GRIDS = ("final", "201")


def _workloads() -> dict:
    """(grid, name) -> (callable, whether the compiled call is replaced by a no-op)."""
    import pvtol
    from pvtol.integrators import kernel as K

    x0 = np.array(pvtol.PAPER_X0)
    grids = {"final": np.array([0.0, T_FINAL]), "201": np.linspace(0.0, T_FINAL, 201)}
    real = K.entry_point
    w = {}
    for g, T in grids.items():
        sim = pvtol.Simulator(t_final=T_FINAL, rtol=RTOL, atol=ATOL, t_eval=T)
        box = {}

        def capture(driver, box=box):
            fn = real(driver)

            def record(*call):
                box["fn"], box["args"] = fn, call
                return fn(*call)

            return record

        K.entry_point = capture
        try:
            sim.run(x0)
        finally:
            K.entry_point = real
        fn, args = box["fn"], box["args"]
        w[g, "run"] = (lambda sim=sim: sim.run(x0), False)
        w[g, "kernel"] = (lambda fn=fn, args=args: fn(*args), False)
        w[g, "simulate"] = (lambda T=T: pvtol.simulate(x0, T_FINAL, rtol=RTOL, atol=ATOL, t_eval=T), False)
        w[g, "run, no kernel"] = (w[g, "run"][0], True)
        w[g, "simulate, no kernel"] = (w[g, "simulate"][0], True)
    return w


def worker(args) -> int:
    """One JSON line per request on stdin ("round"): the time of one call of every workload."""
    from pvtol.integrators import kernel as K

    w = _workloads()
    real = K.entry_point
    null = lambda driver: lambda *a: None  # noqa: E731
    print(json.dumps({"ready": True}), flush=True)
    slices = 10  # a round interleaves the workloads in slices of inner/10 calls: they see the same load
    for _ in sys.stdin:
        out = dict.fromkeys((f"{g}/{name}" for g, name in w), 0.0)
        for _ in range(slices):
            for (g, name), (fn, no_kernel) in w.items():
                K.entry_point = null if no_kernel else real
                try:
                    fn()
                    t0 = time.perf_counter()
                    for _ in range(args.inner // slices):
                        fn()
                    out[f"{g}/{name}"] += (time.perf_counter() - t0) / (args.inner // slices * slices)
                finally:
                    K.entry_point = real
        print(json.dumps(out), flush=True)
    return 0


class Worker:
    def __init__(self, label: str, path: Path, args):
        cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", "--inner", str(args.inner)]
        self.label = label
        self.proc = subprocess.Popen(
            cmd,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env={**os.environ, "PYTHONPATH": str(path)},
            cwd=tempfile.gettempdir(),
        )
        json.loads(self.proc.stdout.readline())

    def round(self) -> dict:
        self.proc.stdin.write("round\n")
        self.proc.stdin.flush()
        return json.loads(self.proc.stdout.readline())

    def close(self):
        self.proc.stdin.close()
        self.proc.wait()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--baseline", default="main", help="git revision to compare with ('none': skip it)")
    ap.add_argument("--repeats", type=int, default=21, help="timed rounds (default 21)")
    ap.add_argument("--inner", type=int, default=200, help="calls per workload and round (default 200)")
    ap.add_argument("--json", help="also write the figures to this JSON file")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        return worker(args)
    sys.path.insert(0, str(HERE.parent))  # benchmarks/: kernel.py
    from kernel import landed_tree

    with tempfile.TemporaryDirectory() as tmp:
        workers = [Worker("now", ROOT, args)]
        if args.baseline != "none":
            workers.insert(0, Worker(args.baseline, landed_tree(args.baseline, Path(tmp)), args))
        rounds = {w.label: [] for w in workers}
        for r in range(args.repeats + 1):
            for w in workers:
                times = w.round()
                if r:  # the first round warms up
                    rounds[w.label].append(times)
        for w in workers:
            w.close()
    med = {label: {k: float(np.median([t[k] for t in rs])) for k in rs[0]} for label, rs in rounds.items()}
    labels = list(med)
    print(
        f"One trajectory of the paper's example, µs per call (median of {args.repeats} rounds of {args.inner} "
        f"calls; load average {os.getloadavg()[0]:.1f} at the end)\n"
    )
    head = " | ".join(labels)
    print(f"| workload | {head} |" + (" now / before |" if len(labels) == 2 else ""))
    print("|---|" + "--:|" * len(labels) + ("--:|" if len(labels) == 2 else ""))
    for g in GRIDS:
        rows = [(n, [m[f"{g}/{n}"] for m in med.values()]) for n in NAMES]
        rows.insert(2, ("Python side of run (run - kernel)", [m[f"{g}/run"] - m[f"{g}/kernel"] for m in med.values()]))
        rows.insert(4, ("simulate - run", [m[f"{g}/simulate"] - m[f"{g}/run"] for m in med.values()]))
        for name, vals in rows:
            cells = " | ".join(f"{v * 1e6:.1f}" for v in vals)
            ratio = (
                f" {vals[1] / vals[0]:.2f} |" if len(vals) == 2 and vals[0] > 0 else (" |" if len(vals) == 2 else "")
            )
            what = "final state" if g == "final" else "201 outputs"
            print(f"| {what}: {name} | {cells} |{ratio}")
    if args.json:
        Path(args.json).write_text(
            json.dumps({"medians_s": med, "repeats": args.repeats, "inner": args.inner}, indent=1)
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
