"""The timing rules of the benchmarks: a warm-up call (it compiles), then the median of repeats;
and fresh processes in a user's environment (child_env)."""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np


def median_time(fn, repeats: int) -> float:
    """Median wall time of ``fn()`` over ``repeats`` calls, after one untimed warm-up call."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def child_env(extra: dict | None = None) -> dict:
    """The environment of a timed child process: this one's, with Python's bytecode cache on, as
    Python has it by default on a user's machine: with PYTHONDONTWRITEBYTECODE=1 in the
    environment, every fresh `pvtol` process would compile the package's source again, a cost no
    user pays after the first run.
    The bytecode goes to a folder of the temporary directory (PYTHONPYCACHEPREFIX), kept between
    runs, so that the checkout stays as it is."""
    env = {**os.environ, **(extra or {})}
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env.setdefault("PYTHONPYCACHEPREFIX", str(Path(tempfile.gettempdir()) / "pvtol-bench-pycache"))
    return env
