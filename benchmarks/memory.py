"""Peak memory of `pvtol theorem` and `pvtol roa` against the number of states.

    python benchmarks/memory.py [--n 1e5 1e6 1e7] [--only theorem roa] [--chunk-size 20000]
                                [--cheap] [--json FILE]

Each run is the command line in a child process of its own (``python -m pvtol ...``, output to a
fresh temporary folder), started by a launcher process that has no other child: the command's peak
resident memory is the launcher's ``getrusage(RUSAGE_CHILDREN).ru_maxrss``; the wall time is
measured around it. The theorem runs
the default settings at --n states; the ROA map is the README's slice (θ × θ̇ over
(−π/2, π/2) × (−5, 5), ε = 0.3) at R = round(√n) cells per axis (n = 10⁷: 3163 × 3163).
--cheap makes every trajectory cheaper (:data:`CHEAP`: a smaller box, looser tolerances, an
earlier stop), which changes the time and not what is held in memory.
A "floor" row is the same command at n = 1,000 (import, compiled code, NumPy, matplotlib):
what no run can go below. Memory that does not grow with n shows as the same peak for every n,
except what a run must hold by design: a ROA map's R × R result grids and domain mask (33 bytes
per cell, 330 MB at 10⁷ cells, plus the figures drawn from them). The machine is shared: the wall
times are for orientation only.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from timing import child_env

ROOT = Path(__file__).resolve().parent.parent
ROA_SLICE = ["--axes", "theta,theta_dot", "--ranges=-pi/2:pi/2,-5:5", "--eps", "0.3"]


#: --cheap: settings that make each trajectory cheaper (a smaller box, looser tolerances, an
#: earlier stop) without changing what is held in memory: for a 10^7 run on a loaded machine
CHEAP = {
    "theorem": [
        "--box",
        "theta=-1:1,x=-2:2,y=-2:2,x_dot=-1:1,y_dot=-1:1,theta_dot=-1:1",
        "--rtol",
        "1e-6",
        "--atol",
        "1e-8",
        "--t-final",
        "30",
        "--converge-tol",
        "1e-2",
        "--n-check",
        "10",
    ],
    "roa": ["--rtol", "1e-6", "--t-final", "30", "--converge-tol", "1e-3"],
}


def command(kind: str, n: int, out: Path, chunk_size: int | None = None, cheap: bool = False) -> list[str]:
    cmd = [sys.executable, "-m", "pvtol", kind, *(CHEAP[kind] if cheap else [])]
    if kind == "theorem":
        cmd += ["--n", str(n)]
    else:
        cmd += [*ROA_SLICE, "--resolution", str(max(2, round(math.sqrt(n))))]
    if chunk_size:
        cmd += ["--chunk-size", str(chunk_size)]
    return cmd + ["--out", str(out), "--no-progress"]


#: a launcher process whose only child is the command: its RUSAGE_CHILDREN peak is the command's
LAUNCHER = (
    "import resource, subprocess, sys; r = subprocess.run(sys.argv[2:]); "
    "open(sys.argv[1], 'w').write(str(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)); "
    "sys.exit(r.returncode)"
)


def measure(cmd: list[str], env: dict | None = None) -> dict:
    """Wall time and peak resident memory (bytes) of one child process running cmd."""
    env = child_env(env)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH", "")) if p)
    with tempfile.TemporaryDirectory() as tmp:
        peak = Path(tmp) / "maxrss"
        t0 = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-c", LAUNCHER, str(peak), *cmd], env=env, capture_output=True, text=True
        )
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} exited {proc.returncode}: {proc.stderr[-2000:]}")
        rss = int(peak.read_text()) * (1 if sys.platform == "darwin" else 1024)  # Linux: KiB
    return {"wall_s": wall, "peak_rss_bytes": rss, "stdout": proc.stdout.strip().splitlines()[-1:]}


def run(kind: str, n: int, chunk_size: int | None = None, cheap: bool = False) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        r = measure(command(kind, n, Path(tmp) / "out", chunk_size, cheap))
    cells = max(2, round(math.sqrt(n))) ** 2 if kind == "roa" else n
    return {"kind": kind, "n": cells, "cheap": cheap, **r}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", nargs="+", type=float, default=[1e5, 1e6, 1e7], help="numbers of states")
    ap.add_argument("--only", nargs="+", choices=["theorem", "roa"], default=["theorem", "roa"])
    ap.add_argument("--chunk-size", type=int, help="--chunk-size of the commands (default: theirs, 20000)")
    ap.add_argument("--cheap", action="store_true", help="cheaper trajectories, same memory layout (CHEAP)")
    ap.add_argument("--no-floor", action="store_true", help="skip the n = 1,000 floor row")
    ap.add_argument("--json", help="also write the figures to this JSON file")
    args = ap.parse_args(argv)
    rows = []
    print("| command | states | wall | peak resident memory |\n|---|--:|--:|--:|", flush=True)
    for kind in args.only:
        for n in ([1000] if not args.no_floor else []) + [int(v) for v in args.n]:
            r = run(kind, n, args.chunk_size, args.cheap)
            rows.append(r)
            print(
                f"| pvtol {kind} | {r['n']:,} | {r['wall_s']:.1f} s | {r['peak_rss_bytes'] / 2**20:,.0f} MiB |",
                flush=True,
            )
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
