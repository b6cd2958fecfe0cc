"""Start-up of the command line and of the compiled simulator, each in fresh processes.

    python benchmarks/startup.py [--repeats 5]

- ``pvtol --version``, ``pvtol --help`` and ``python -c "import pvtol"`` with an empty
  compiled-code cache (PVTOL_CACHE_DIR set to a new empty folder for every run): these must not
  compile anything (the tests check that they do not; this measures how long they take);
- the first simulation in a fresh process (import + one single and one batched simulate call),
  with an empty cache (the compile, paid once per installation) and then with the cache that run
  left behind.

Wall-clock medians; the machine may be shared, so compare the figures of one run.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

from timing import child_env

SIMULATE = (
    "import time; t = time.perf_counter(); import pvtol; "
    "pvtol.simulate(pvtol.PAPER_X0, 1.0); pvtol.simulate([pvtol.PAPER_X0] * 16, 1.0); "
    "print(time.perf_counter() - t)"
)


def _pvtol_command() -> list[str]:
    exe = shutil.which("pvtol", path=os.path.dirname(sys.executable)) or shutil.which("pvtol")
    return [exe] if exe else [sys.executable, "-m", "pvtol"]


def _wall(cmd: list[str], cache: str) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, env=child_env({"PVTOL_CACHE_DIR": cache}), check=True, capture_output=True)
    return time.perf_counter() - t0


def startup_times(repeats: int = 5) -> dict:
    """Median wall times (s) of the cheap commands with an empty cache, and of the first simulation."""
    commands = {
        "pvtol --version": _pvtol_command() + ["--version"],
        "pvtol --help": _pvtol_command() + ["--help"],
        "import pvtol": [sys.executable, "-c", "import pvtol"],
    }
    out = {}
    for label, cmd in commands.items():
        times = []
        for _ in range(repeats):
            with tempfile.TemporaryDirectory() as cache:
                times.append(_wall(cmd, cache))
                if os.listdir(cache):
                    raise RuntimeError(f"{label} wrote to the compiled-code cache: it compiled something")
        out[label] = statistics.median(times)
    with tempfile.TemporaryDirectory() as cache:
        env = child_env({"PVTOL_CACHE_DIR": cache})

        def first() -> float:
            run = subprocess.run([sys.executable, "-c", SIMULATE], env=env, check=True, capture_output=True, text=True)
            return float(run.stdout.strip())

        out["first simulation, empty cache"] = first()
        out["first simulation, warm cache"] = statistics.median(first() for _ in range(repeats))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=5, help="fresh processes per figure (default 5)")
    args = ap.parse_args(argv)
    times = startup_times(args.repeats)
    print(f"Start-up in fresh processes (median of {args.repeats}; the empty-cache simulation once):\n")
    print("| what | wall time |\n|---|--:|")
    for label, t in times.items():
        print(f"| {label} | {t:.2f} s |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
