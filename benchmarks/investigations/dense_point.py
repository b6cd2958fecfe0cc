"""kernel.dense_point (the continuous extension at one output time) against the form it replaced.

    python benchmarks/investigations/dense_point.py [--repeats 7] [--json FILE]

Both kernels call ``pvtol.integrators.kernel.dense_point`` for every output time the continuous
extension serves (the default 201 outputs). It now takes the states four at a time, each in its
own local; the form it replaced took each state's nested form y + θ(F0 + (1−θ)(F1 + …)) in turn,
one state after the other (kept here as ``one_by_one``). Both are called as the lane kernel calls
them: on one lane's coefficients (a strided view of the lanes' (n_dense, n, 32) array) into one
slot of a (n, 32) array, for 32 outputs of lanes in a scrambled order, 100,000 times. Each figure
is the median of --repeats timed runs after a warm-up, in ns per output, for DOP853's 7 rows with
6 states (the paper's law) and 8 states (a controller with two states of its own) and for
dopri5's 5 rows with 6 states. The two forms' outputs are compared bit for bit.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np
from numba import njit

from pvtol.integrators.kernel import dense_point
from pvtol.integrators.lanes import LANES, _lane_view

REPS = 100_000
CASES = (("dop853, 6 states", 7, 6), ("dop853, 8 states", 7, 8), ("dopri5, 6 states", 5, 6))


@njit(error_model="numpy", inline="always")
def one_by_one(F, n_dense, th, y, out):
    for k in range(y.size):
        acc = 0.0
        for r in range(n_dense - 1, -1, -1):
            acc = (F[r, k] + acc) * (th if r % 2 == 0 else 1.0 - th)
        out[k] = y[k] + acc


def _caller(point):
    @njit(error_model="numpy")
    def outputs(FL, Y, YT, TH, OC, reps):
        for _ in range(reps):
            for q in range(OC.size):
                oc = OC[q]
                point(FL[:, :, oc], FL.shape[0], TH[q], _lane_view(Y, oc), _lane_view(YT, q))
        return YT[0, 0]

    return outputs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--json", help="also write the figures to this JSON file")
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error("--repeats must be at least 1")
    forms = {"one_by_one": _caller(one_by_one), "kernel": _caller(dense_point)}
    rng = np.random.default_rng(0)
    out = {}
    for name, n_dense, n in CASES:
        FL = rng.random((n_dense, n, LANES))
        Y = rng.random((n, LANES))
        TH = rng.random(LANES)
        OC = (np.arange(LANES) * 7) % LANES  # lanes in a scrambled order, as the slots take them
        results = {k: np.zeros((n, LANES)) for k in forms}
        for k, f in forms.items():
            f(FL, Y, results[k], TH, OC, 1)  # compile
        times = {k: [] for k in forms}
        for _ in range(args.repeats):
            for k, f in forms.items():  # in turns: both see the same load
                t0 = time.perf_counter()
                f(FL, Y, results[k], TH, OC, REPS)
                times[k].append(time.perf_counter() - t0)
        row = {k: float(np.median(v)) / (REPS * LANES) * 1e9 for k, v in times.items()}
        row["same_bits"] = bool(np.array_equal(results["one_by_one"], results["kernel"]))
        out[name] = row
        print(
            f"{name}: one state at a time {row['one_by_one']:.1f} ns per output, kernel.dense_point "
            f"{row['kernel']:.1f} ns ({row['one_by_one'] / row['kernel']:.2f}x); same bits: {row['same_bits']}"
        )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
    return 0 if all(r["same_bits"] for r in out.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
