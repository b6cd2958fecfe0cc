"""The first fill of a large batch's output arrays: numpy's np.full against pvtol's fill by
parts in several threads (pvtol.simulation.batch._filled), each in a fresh process.

    python benchmarks/investigations/fill.py [--rounds 8] [--batch 100000] [--outputs 201]

The arrays are those of --batch trajectories at --outputs output times (states and inputs: 8
floats a time). Filling is the first touch of fresh memory, so each fill runs in a process of
its own (as a user's script that runs one large batch), the two kinds alternately: the figures
are the medians, with the smallest and largest, and the median of the paired ratios.
"""

from __future__ import annotations

import argparse
import subprocess
import sys

import numpy as np

CHILD = """
import sys, time, numpy as np
from pvtol.simulation import batch
shape = (int(sys.argv[2]), int(sys.argv[3]), 8)
t0 = time.perf_counter()
a = np.full(shape, np.nan) if sys.argv[1] == "numpy" else batch._filled(shape, np.nan, np.float64)
print(time.perf_counter() - t0)
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=8)
    ap.add_argument("--batch", type=int, default=100_000)
    ap.add_argument("--outputs", type=int, default=201)
    args = ap.parse_args(argv)
    if args.rounds < 1 or args.batch < 1 or args.outputs < 1:
        ap.error("--rounds, --batch and --outputs must be at least 1")
    times = {"numpy": [], "pvtol": []}
    for r in range(args.rounds):
        for kind in ("numpy", "pvtol") if r % 2 == 0 else ("pvtol", "numpy"):
            out = subprocess.run(
                [sys.executable, "-c", CHILD, kind, str(args.batch), str(args.outputs)],
                check=True,
                capture_output=True,
                text=True,
            ).stdout
            times[kind].append(float(out))
    gb = args.batch * args.outputs * 8 * 8 / 1e9
    print(
        f"first fill of {gb:.2f} GB ({args.batch} trajectories x {args.outputs} outputs x 8 floats), "
        f"one fresh process each, {args.rounds} rounds:"
    )
    for kind, label in (("numpy", "np.full, one thread"), ("pvtol", "pvtol's fill, by parts in threads")):
        t = times[kind]
        print(f"  {label:34s} median {np.median(t):.2f} s (from {min(t):.2f} to {max(t):.2f})")
    ratios = [a / b for a, b in zip(times["numpy"], times["pvtol"])]
    print(f"  ratio np.full / pvtol's, median of the rounds: {np.median(ratios):.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
