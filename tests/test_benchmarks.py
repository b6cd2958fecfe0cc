"""The benchmarks' helpers whose figures the docs quote: the interval of the median that
investigations/lanes_ab.py prints, and limits.py's bound loop (it must do the kernel's own
arithmetic, not something cheaper). Timings themselves are never tested."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

import pvtol

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
sys.path.insert(0, str(BENCHMARKS))
sys.path.insert(0, str(BENCHMARKS / "investigations"))  # lanes_ab.py

import lanes_ab  # noqa: E402
import limits  # noqa: E402


@pytest.mark.parametrize("n", [6, 7, 15, 41, 100])
def test_median_interval_takes_the_order_statistics_the_binomial_allows(n):
    """The k-th smallest and largest of n values, k the largest with P(Binomial(n, 1/2) < k) <= 2.5 %."""
    values = list(np.random.default_rng(n).permutation(np.arange(n, dtype=float)))  # unsorted on purpose
    lo, hi = lanes_ab.median_interval(values)
    k = int(lo) + 1  # the values are 0 ... n-1: the k-th smallest is k - 1
    assert hi == n - k
    below = sum(math.comb(n, i) for i in range(k)) / 2**n
    assert below <= 0.025 < below + math.comb(n, k) / 2**n


def test_median_interval_needs_six_values_for_95_percent():
    assert lanes_ab.median_interval([1.0, 2.0, 3.0, 4.0, 5.0]) is None
    assert lanes_ab.median_interval([1.0] * 6) == (1.0, 1.0)


@pytest.mark.parametrize("method", ["rk4", "dop853"])
def test_the_bound_loop_takes_the_kernels_own_step(method):
    """One round of limits.py's method loop from a state gives, bit for bit, the end of the step
    the simulator takes from it with the same step size (rk4: y_new; dop853: the same step's
    y_new, checked against a dop853 run whose first step is that size and is accepted)."""
    steps = limits.MethodSteps(method, 1)
    loop, args = steps.loop, list(steps.sets[0])
    Y, YN, HS = args[8], args[10], args[12]  # rounds_of's arguments after `rounds` (limits._method_loop)
    x0 = Y[:, 3].copy()
    h = float(HS[3])
    loop(1, *args)
    if method == "rk4":
        res = pvtol.simulate(x0, h, method="rk4", dt=h, t_eval=[h])
    else:
        res = pvtol.simulate(x0, h, method="dop853", first_step=h, rtol=1e-3, atol=1e-3, t_eval=[h])
        assert res.n_steps == 1 and res.n_rejected == 0
    np.testing.assert_array_equal(YN[:, 3], res.states[-1])
