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
    Python has it by default on a user's machine. A PYTHONDONTWRITEBYTECODE=1 (this project's
    machine sets it) made every fresh `pvtol` process compile the package's source again: 0.1-0.2
    s of each command's wall time, 0.3 s of `pvtol roa`'s, that no user pays after the first run.
    The bytecode goes to a folder of the temporary directory (PYTHONPYCACHEPREFIX), kept between
    runs, so that the checkout stays as it is."""
    env = {**os.environ, **(extra or {})}
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env.setdefault("PYTHONPYCACHEPREFIX", str(Path(tempfile.gettempdir()) / "pvtol-bench-pycache"))
    return env
