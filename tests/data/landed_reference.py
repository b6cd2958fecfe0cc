"""Write landed_reference.npz: the paper's example as the landed kernel (exact steps to every
output time) computes it, for tests/test_simulator.py to compare the current kernel against.

    python tests/data/landed_reference.py [--rev ee4419a]

The package of git revision --rev (default: the last commit before the continuous extension and
the Simulator) is extracted with `git archive` into a temporary folder and run there, in a
subprocess, so nothing of the current code takes part.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: the cases: (name, keyword arguments of pvtol.simulate); x0 the paper's, 20 s, 201 outputs
CASES = {
    "paper_rtol1e-10": dict(eps=0.0, rtol=1e-10, atol=1e-10),
    "paper_eps0.3_rtol1e-10": dict(eps=0.3, rtol=1e-10, atol=1e-10),
}
RUN = """
import sys, numpy as np, pvtol
cases = {cases!r}
out = {{}}
for name, kw in cases.items():
    r = pvtol.simulate(pvtol.PAPER_X0, 20.0, **kw)
    out[name + "/t"], out[name + "/states"], out[name + "/inputs"] = r.t, r.states, r.inputs
    out[name + "/metrics"], out[name + "/counts"] = r.metrics, r.counts
np.savez(sys.argv[1], **out)
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rev", default="ee4419a")
    args = ap.parse_args(argv)
    root = HERE.parent.parent
    with tempfile.TemporaryDirectory() as tmp:
        data = subprocess.run(
            ["git", "-C", str(root), "archive", "--format=tar", args.rev, "pvtol"], check=True, capture_output=True
        ).stdout
        (Path(tmp) / "p.tar").write_bytes(data)
        with tarfile.open(Path(tmp) / "p.tar") as tf:
            tf.extractall(tmp, filter="data")
        target = HERE / "landed_reference.npz"
        subprocess.run(
            [sys.executable, "-c", RUN.format(cases=CASES), str(target)],
            check=True,
            cwd=tmp,
            env={"PYTHONPATH": tmp, "PATH": "/usr/bin:/bin"} | _keep(),
        )
    print(f"wrote {target} from revision {args.rev}")
    return 0


def _keep() -> dict:
    import os

    return {k: v for k, v in os.environ.items() if k in ("HOME", "PVTOL_CACHE_DIR", "XDG_CACHE_HOME")}


if __name__ == "__main__":
    sys.exit(main())
