"""The paper's lane driver with sin θ and cos θ computed once per evaluation, against the same
kernel with the law and the field each computing their own, in one process.

    python benchmarks/investigations/trig_shared.py [--pairs 9] [--batch 40000]

The paper's lane driver (pvtol.simulation.lanes.TRIG_GIVEN) computes the sine and cosine of θ
once per lane and evaluation, for the law and the field. The other kernel here is the same lane
kernel without that (pvtol.integrators.lanes.specialized with the paper's law and the field, no
variants given: compiled on first use, then cached). Both run the same workloads in one process,
alternately (A B, B A, ...), so that they see the same load on a shared machine. The figure is
the median of the paired time ratios, without / with (above 1: sharing is faster), with its
quartiles, and whether the two gave the same bits (they should):

- batch: --batch states of the README's box (benchmarks/kernel.py's), 20 s, dop853 rtol 1e-8,
  final state only;
- rk4: half as many states, dt = 1e-3, 1 s;
- theorem chunk: the first 20,000 states of `pvtol theorem`'s Sobol sample with its settings
  (60 s, converge_tol 1e-3).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: kernel.py

from kernel import ATOL, RTOL, T_FINAL, _box


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=9)
    ap.add_argument("--batch", type=int, default=40_000)
    args = ap.parse_args()

    import pvtol
    from pvtol.analysis.theorem import DEFAULTS, sobol_states
    from pvtol.controllers import paper
    from pvtol.integrators.lanes import specialized
    from pvtol.simulation import lanes
    from pvtol.simulation.core import LANE_MIN_BATCH

    drivers = {
        "own": specialized(lanes.field, lanes.inlined(paper.paper_law), "paper_own_trig_driver"),
        "shared": lanes.paper_driver,
    }
    X = _box(args.batch)
    workloads = {
        "batch, final state": (dict(t_final=T_FINAL, rtol=RTOL, atol=ATOL, t_eval=[0.0, T_FINAL]), X),
        "rk4, dt 1e-3, 1 s": (dict(t_final=1.0, method="rk4", dt=1e-3, t_eval=[0.0, 1.0]), X[: args.batch // 2]),
        "theorem chunk": (
            dict(
                t_final=DEFAULTS["t_final"],
                t_eval=[DEFAULTS["t_final"]],
                converge_tol=DEFAULTS["converge_tol"],
                diverge_bound=DEFAULTS["diverge_bound"],
            ),
            sobol_states(20_000),
        ),
    }
    print(f"{args.pairs} pairs each; ratio = time with its own sin and cos / time shared (median of the pairs)")
    for name, (options, states) in workloads.items():
        sims = {}
        for label, driver in drivers.items():
            sims[label] = pvtol.Simulator(**options)
            sims[label]._lane_driver = driver
            sims[label].run(states[: max(LANE_MIN_BATCH, 256)])  # compiled or loaded before timing
        times = {label: [] for label in drivers}
        outs = {}
        for p in range(args.pairs):
            for label in ("own", "shared") if p % 2 == 0 else ("shared", "own"):
                t0 = time.perf_counter()
                outs[label] = sims[label].run(states).states_all
                times[label].append(time.perf_counter() - t0)
        ratio = np.array(times["own"]) / np.array(times["shared"])
        same = np.array_equal(outs["own"], outs["shared"], equal_nan=True)
        print(
            f"  {name}: own {np.median(times['own']):.3f} s, shared {np.median(times['shared']):.3f} s; "
            f"ratio {np.median(ratio):.3f} "
            f"(quartiles {np.percentile(ratio, 25):.3f}-{np.percentile(ratio, 75):.3f}); "
            f"same bits: {same}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
