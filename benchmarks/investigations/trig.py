"""pvtol._trig (branch-free sin, cos, tan) against NumPy's libm calls: speed, and with --accuracy the error.

    python benchmarks/investigations/trig.py [--n 1000000] [--repeats 7] [--accuracy] [--json FILE]

Speed, each figure the median of --repeats timed runs after a warm-up (ns per element):

- "compiled loop": a numba loop ``for i in range(n): out[i] = f(a[i])`` (the shape of a lane loop),
  f = ``np.sin`` (a libm call per element, the loop stays scalar) or ``pvtol._trig.sin`` (inlined,
  the loop vectorizes); also sincos (np.sin and np.cos, against one ``_trig.sincos``) and tan;
- "dependent chain": x ← f(x) + c in a compiled loop, one element at a time (nothing to vectorize:
  the latency of one call);
- "NumPy array": ``np.sin(a)`` against ``_trig.sin(a)`` called from Python on the whole array
  (NumPy code: the Python API's path, the controllers' ``terms`` and ``vector_field``).

Arguments a: n doubles uniform in [-4, 4] (seed 0), the range of θ in practice.

--accuracy: the maximum error in ulp against the 80-bit long double reference (x86), on 10^6
points of each of: [-pi/4, pi/4], [-2 pi, 2 pi], [-1e3, 1e3], [-R, R] with R = 2^21 pi/2, doubles
within 40 ulp of k pi/2 (|k| <= 2^21 and |k| <= 100), log-uniform magnitudes 1e-300..R; and the
absolute error beyond the range, on [R, 1e9] and [1e9, 1e15] (10^5 points each).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from functools import partial
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the checkout's pvtol
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: timing.py

from timing import median_time


def _loops():
    import numba

    from pvtol import _trig as trig

    def loop(f):
        @numba.njit(error_model="numpy")
        def run(a, out):
            for i in range(a.size):
                out[i] = f(a[i])

        return run

    def loop2(f, g):
        @numba.njit(error_model="numpy")
        def run(a, out):
            for i in range(a.size):
                out[i] = f(a[i]) + g(a[i])

        return run

    @numba.njit(error_model="numpy")
    def sincos_ours(a, out):
        for i in range(a.size):
            s, c = trig.sincos(a[i])
            out[i] = s + c

    def chain(f):
        @numba.njit(error_model="numpy")
        def run(a, out):
            x = a[0]
            for _ in range(a.size):
                x = f(x) + 0.5
            out[0] = x

        return run

    return {
        "sin": (loop(np.sin), loop(trig.sin)),
        "cos": (loop(np.cos), loop(trig.cos)),
        "sin+cos": (loop2(np.sin, np.cos), sincos_ours),
        "tan": (loop(np.tan), loop(trig.tan)),
        "sin chain": (chain(np.sin), chain(trig.sin)),
    }


def speed(n: int, repeats: int) -> dict:
    from pvtol import _trig as trig

    a = np.random.default_rng(0).uniform(-4.0, 4.0, n)
    out = np.empty_like(a)
    rows = {}
    for name, (libm, ours) in _loops().items():
        t_libm = median_time(partial(libm, a, out), repeats) / n * 1e9
        t_ours = median_time(partial(ours, a, out), repeats) / n * 1e9
        rows[f"compiled loop: {name}" if "chain" not in name else "dependent chain: sin"] = (t_libm, t_ours)
    for name, f, g in (("sin", np.sin, trig.sin), ("cos", np.cos, trig.cos), ("tan", np.tan, trig.tan)):
        rows[f"NumPy array: {name}"] = (
            median_time(partial(f, a), repeats) / n * 1e9,
            median_time(partial(g, a), repeats) / n * 1e9,
        )
    return rows


def accuracy(seed: int = 1) -> dict:
    import numba

    from pvtol import _trig as trig

    if np.finfo(np.longdouble).nmant < 63:
        raise SystemExit("--accuracy needs an 80-bit long double (x86)")

    @numba.njit(error_model="numpy")
    def evaluate(x, s, c, t):
        for i in range(x.size):
            s[i], c[i] = trig.sincos(x[i])
            t[i] = trig.tan(x[i])

    def ulps(got, ref):
        return float(np.max(np.abs((got.astype(np.longdouble) - ref) / np.spacing(np.abs(ref.astype(float))))))

    rng = np.random.default_rng(seed)
    R = trig.K_EXACT * np.pi / 2

    def near(kmax, m):
        x = rng.integers(-kmax, kmax + 1, m) * (np.pi / 2)
        return x + rng.integers(-40, 41, m) * np.spacing(np.abs(x) + 1e-300)

    m = 10**6
    sets = {
        "[-pi/4, pi/4]": rng.uniform(-np.pi / 4, np.pi / 4, m),
        "[-2pi, 2pi]": rng.uniform(-2 * np.pi, 2 * np.pi, m),
        "[-1e3, 1e3]": rng.uniform(-1e3, 1e3, m),
        "[-R, R], R = 2^21 pi/2": rng.uniform(-R, R, m),
        "within 40 ulp of k pi/2, |k| <= 2^21": near(2**21, m),
        "within 40 ulp of k pi/2, |k| <= 100": near(100, m),
        "log-uniform |x| in [1e-300, R]": np.exp(rng.uniform(np.log(1e-300), np.log(R), m)) * rng.choice([-1, 1], m),
        "beyond: [R, 1e9]": rng.uniform(R, 1e9, m // 10),
        "beyond: [1e9, 1e15] log-uniform": np.exp(rng.uniform(np.log(1e9), np.log(1e15), m // 10)),
    }
    rows = {}
    for name, x in sets.items():
        s, c, t = np.empty_like(x), np.empty_like(x), np.empty_like(x)
        evaluate(x, s, c, t)
        xl = x.astype(np.longdouble)
        rs, rc, rt = np.sin(xl), np.cos(xl), np.tan(xl)
        rows[name] = {
            "points": x.size,
            "sin": ulps(s, rs),
            "cos": ulps(c, rc),
            "tan": ulps(t, rt),
            "libm sin": ulps(np.sin(x), rs),
            "libm cos": ulps(np.cos(x), rc),
            "abs sin/cos": float(max(np.max(np.abs(s - rs)), np.max(np.abs(c - rc)))),
        }
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000, help="elements per timed call")
    ap.add_argument("--repeats", type=int, default=7, help="timed runs per figure (median)")
    ap.add_argument("--accuracy", action="store_true", help="also measure the ulp error (about 30 s)")
    ap.add_argument("--json", help="write the figures to this file")
    args = ap.parse_args(argv)
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    result = {"load_before": load0}
    print(f"load average before: {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f} ({os.cpu_count()} cores)")
    rows = speed(args.n, args.repeats)
    print(f"\n{f'ns per element (median of {args.repeats})':44s} {'libm':>9s} {'pvtol._trig':>12s} {'speed-up':>9s}")
    for name, (libm, ours) in rows.items():
        print(f"{name:44s} {libm:9.2f} {ours:12.2f} {libm / ours:8.2f}x")
    result["speed_ns_per_element"] = {k: {"libm": v[0], "trig": v[1], "ratio": v[0] / v[1]} for k, v in rows.items()}
    if args.accuracy:
        acc = accuracy()
        print(
            f"\n{'max error (ulp) against long double':44s} {'sin':>7s} {'cos':>7s} {'tan':>7s}   libm sin/cos   "
            f"abs err"
        )
        for name, r in acc.items():
            print(
                f"{name:44s} {r['sin']:7.3g} {r['cos']:7.3g} {r['tan']:7.3g}   "
                f"{r['libm sin']:.3f}/{r['libm cos']:.3f}    {r['abs sin/cos']:.2e}"
            )
        result["accuracy"] = acc
    load1 = os.getloadavg()
    result["load_after"] = load1
    print(f"\nload average after: {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}; {time.perf_counter() - t0:.0f} s")
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
