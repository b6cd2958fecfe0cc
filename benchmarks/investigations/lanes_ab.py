"""The paper's lane driver of this checkout against the one built from another revision's
lanes.py, paired in one process.

    python benchmarks/investigations/lanes_ab.py [--baseline HEAD] [--pairs 7] [--only batch batch_201 rk4]

Separate processes (benchmarks/kernel.py --baseline) see this shared machine's load swing by more
than a change to the lane kernel is worth (1.45x and 1.07x for the same change, two runs in a
row). Here `pvtol/integrators/lanes.py` of --baseline (git show) is loaded as a module of its
own beside this checkout's package, specialized for the paper's law as the package's driver is,
and both drivers run the same workloads on the same `pvtol.Simulator`, alternately (A B, B A,
...): the figure is the median of the paired rate ratios, this checkout / baseline, with the
smallest and largest and a distribution-free 95 % interval of the median (order statistics: at
least 6 pairs; a 2 % change needs some 40 pairs to show on this machine), and whether every
result array has the same bits (it should, unless the change means to change them). Only
lanes.py comes from the baseline: a change to another file (kernel.py's step_factor, the law) is
in both drivers, and this does not measure it. The baseline's file is kept in a folder of the
temporary directory named by its commit, so that its driver compiles once per commit (and per
source of this checkout's package, which its cache entry depends on).

Workloads (benchmarks/kernel.py's): batch, --batch states of the README's box, 20 s, dop853 rtol
1e-8, final state only; batch_201, the same on the default 201 output times; rk4, a fifth as many
states, dt = 1e-3, 1 s.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: kernel.py

from kernel import ATOL, ROOT, RTOL, T_FINAL, _box

ARRAYS = ("states", "inputs", "status", "n_steps", "nfev", "peak_u1", "peak_u2", "settling_time")


def median_interval(values, level: float = 0.95):
    """A distribution-free interval for the median of the values' distribution: their k-th
    smallest and k-th largest, k the largest with P(Binomial(n, 1/2) < k) <= (1 - level) / 2, so
    that it holds the median with probability at least `level` whatever the distribution (the
    pairs are taken as independent). None when there are too few values (fewer than 6 for 95 %)."""
    v = sorted(values)
    n = len(v)
    tail, k = 0.0, 0
    while k < n and tail + math.comb(n, k) / 2**n <= (1 - level) / 2:
        tail += math.comb(n, k) / 2**n
        k += 1
    return None if k == 0 else (v[k - 1], v[n - k])


def _baseline_module(rev: str):
    """lanes.py of revision rev, loaded as pvtol.integrators.lanes_baseline (its relative imports
    are this checkout's package), from a folder of the temporary directory named by the
    revision's commit: the same file for the same commit, so that its compiled driver is found in
    the cache the next time (until this checkout's package changes)."""

    def git(*args):
        return subprocess.run(["git", *args], cwd=ROOT, check=True, capture_output=True, text=True).stdout

    try:
        sha = git("rev-parse", "--verify", f"{rev}^{{commit}}").strip()
        text = git("show", f"{sha}:pvtol/integrators/lanes.py")
    except (OSError, subprocess.CalledProcessError) as exc:
        raise SystemExit(
            f"lanes_ab.py: error: cannot read pvtol/integrators/lanes.py at --baseline {rev}: "
            f"{getattr(exc, 'stderr', '') or exc}".strip()
        ) from None
    folder = Path(tempfile.gettempdir()) / "pvtol-lanes-ab" / sha
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "lanes_baseline.py"
    if not path.exists() or path.read_text() != text:
        path.write_text(text)
    spec = importlib.util.spec_from_file_location("pvtol.integrators.lanes_baseline", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default="HEAD", help="git revision whose lanes.py is compared (default HEAD)")
    ap.add_argument("--pairs", type=int, default=7)
    ap.add_argument("--batch", type=int, default=100_000)
    ap.add_argument("--only", nargs="*", choices=("batch", "batch_201", "rk4"))
    args = ap.parse_args(argv)
    if args.pairs < 1 or args.batch < 1000:
        ap.error("--pairs must be at least 1 and --batch at least 1000 (the lane kernel's smallest batch)")

    import pvtol
    from pvtol.controllers import paper
    from pvtol.simulation import lanes as sl

    base = _baseline_module(args.baseline)
    d_base = base.specialized(
        sl.field, sl.inlined(paper.paper_law), "paper_driver_baseline", sl.TRIG_GIVEN[id(paper.paper_law)]
    )
    d_new = sl.paper_driver
    kw = dict(controller="paper", t_final=T_FINAL, rtol=RTOL, atol=ATOL)
    work = {
        "batch": (pvtol.Simulator(**kw, t_eval=[0.0, T_FINAL]), _box(args.batch)),
        "batch_201": (pvtol.Simulator(**kw), _box(args.batch)),
        "rk4": (
            pvtol.Simulator(controller="paper", t_final=1.0, method="rk4", dt=1e-3, t_eval=[0.0, 1.0]),
            _box(max(1000, args.batch // 5)),
        ),
    }
    print(
        f"lanes.py of this checkout against lanes.py of {args.baseline}, paired in one process "
        f"(rate ratio, this checkout / baseline; above 1: this checkout is faster)",
        flush=True,
    )
    for name in args.only or list(work):
        sim, x = work[name]
        if sim._lane_driver is not d_new:
            raise SystemExit(f"lanes_ab.py: error: {name} does not run the paper's lane driver")
        res = {}
        for tag, d in (("base", d_base), ("new", d_new)):  # also the compile or the cache load
            sim._lane_driver = d
            res[tag] = sim.run(x)
        same = all(
            np.array_equal(np.asarray(getattr(res["base"], a)), np.asarray(getattr(res["new"], a)), equal_nan=True)
            for a in ARRAYS
        )
        ratios = []
        for p in range(args.pairs):
            t = {}
            order = (("base", d_base), ("new", d_new)) if p % 2 == 0 else (("new", d_new), ("base", d_base))
            for tag, d in order:
                sim._lane_driver = d
                t0 = time.perf_counter()
                sim.run(x)
                t[tag] = time.perf_counter() - t0
            ratios.append(t["base"] / t["new"])
        sim._lane_driver = d_new
        ci = median_interval(ratios)
        ci = "" if ci is None else f", 95 % interval of the median {ci[0]:.3f}-{ci[1]:.3f}"
        print(
            f"  {name:10s} {np.median(ratios):.3f} (from {min(ratios):.3f} to {max(ratios):.3f}, "
            f"{args.pairs} pairs{ci}); same bits: {same}",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
