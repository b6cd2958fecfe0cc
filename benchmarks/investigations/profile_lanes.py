"""Where the paper's lane driver spends its time, by source line: a perf profile of the batch.

    python benchmarks/investigations/profile_lanes.py [--seconds 20] [--batch 100000] [--top 40] [--cache DIR]
                                                      [--rk4 | --outputs]

Needs Linux `perf` and binutils' `objdump` and `nm` on PATH; without them it says so in one line
and exits 0. A child process builds the paper's lane driver with
line tables (NUMBA_DEBUGINFO=1 with numba's `dbg_directives_only` flag: line tables only; numba's
full debug info marks every function noinline, which turned each min and max into a call and
moved 14 % of the samples there), in a compiled-code cache of its own (--cache; default a folder
in the temporary directory, kept, so that only the first run compiles, about 1.5 minutes), takes
the driver's object code as numba loads it, then runs the batch (--batch states of the README's
box, 20 s, dop853 rtol 1e-8, final state only; with --outputs, on the default 201 output times;
with --rk4, method "rk4", dt = 1e-3, over 1 s, as benchmarks/kernel.py's rk4 workload) for
--seconds, with `perf record -e cpu-clock -p` attached (the compile and the imports are not
sampled). The samples inside the driver are mapped
to source lines by the object's line table.

numba gives the lines of functions it inlines from other modules (the law, the field, the sine
and cosine, kernel.py's helpers) the caller's file name: a line of lanes.py that is code of one
of its functions is reported as lanes.py (grouped by function, and within solve_lanes by its
"# ----" sections), any other as the modules where that line is code (e.g. "_trig.py:128 |
paper.py:128"). Samples outside the driver are grouped by library and symbol (libm's pow is the
step-size factor, err ** expo).
"""

from __future__ import annotations

import argparse
import ast
import collections
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from bisect import bisect_right
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]  # the checkout: benchmarks/investigations/ is two levels down
PKG = ROOT / "pvtol"
#: the modules whose functions numba inlines into the paper's driver, besides lanes.py
INLINED = ("integrators/kernel.py", "_trig.py", "controllers/paper.py", "model/dynamics.py")


# ----------------------------------------------------------------------------- child (under perf)


def _child(out: Path, seconds: float, batch: int, rk4: bool, outputs: bool) -> int:
    from numba.core import codegen
    from numba.core.compiler import Flags

    Flags.options["dbg_directives_only"]._default = True  # line tables, and inlining as usual
    objects = []
    compiled_hook = codegen.CPUCodeLibrary._object_compiled_hook
    unserialize = codegen.CPUCodeLibrary._unserialize.__func__

    def on_compiled(ll_module, buf):
        objects.append(bytes(buf))
        return compiled_hook(ll_module, buf)

    def on_load(cls, cg, state):
        if state[1] == "object":
            objects.append(bytes(state[2][0]))
        return unserialize(cls, cg, state)

    codegen.CPUCodeLibrary._object_compiled_hook = staticmethod(on_compiled)
    codegen.CPUCodeLibrary._unserialize = classmethod(on_load)

    import numpy as np

    import pvtol
    from pvtol.simulation import lanes

    lo = np.array([-5, -5, -np.pi / 3, -3, -3, -1.0])
    X = lo + (-2 * lo) * np.random.default_rng(0).random((batch, 6))
    if rk4:
        sim = pvtol.Simulator(controller="paper", t_final=1.0, method="rk4", dt=1e-3, t_eval=[0.0, 1.0])
    else:
        sim = pvtol.Simulator(
            controller="paper", t_final=20.0, rtol=1e-8, atol=1e-10, t_eval=None if outputs else [0.0, 20.0]
        )
    t0 = time.perf_counter()
    sim.run(X[:2048])  # compiles the driver, or loads it
    driver = lanes.paper_driver
    overload = driver.overloads[driver.signatures[0]]
    name = overload.fndesc.llvm_func_name
    elf = [o for o in objects if o[:4] == b"\x7fELF" and name.encode() in o]
    if not elf:
        print("profile_lanes.py: error: the driver's object code was not seen", file=sys.stderr)
        return 1
    (out / "driver.o").write_bytes(elf[-1])
    addr = overload.library.get_pointer_to_function(name)
    (out / "driver.json").write_text(json.dumps({"name": name, "addr": addr}))
    print(
        f"driver ready in {time.perf_counter() - t0:.0f} s; running batches of {batch:,} for {seconds:g} s",
        file=sys.stderr,
        flush=True,
    )
    print("ready", flush=True)
    sys.stdin.readline()  # the parent's go, once perf is attached
    t0 = time.perf_counter()
    times = []
    while time.perf_counter() - t0 < seconds:
        t1 = time.perf_counter()
        sim.run(X)
        times.append(time.perf_counter() - t1)
    print(f"{len(times)} batches, median {np.median(times):.2f} s", file=sys.stderr, flush=True)
    return 0


# ----------------------------------------------------------------------------- parent: the report


def _code_lines(path: Path) -> dict[int, str]:
    """line -> innermost function name, for every line of a function's body that is a statement
    (docstrings, comments and blank lines left out)."""
    tree = ast.parse(path.read_text())
    skip = set()  # methods, and @intrinsic functions (their bodies run in Python, at compile time)
    for node in ast.walk(tree):
        if isinstance(node, ast.ClassDef) or (
            isinstance(node, ast.FunctionDef)
            and any(getattr(d, "id", getattr(d, "attr", None)) == "intrinsic" for d in node.decorator_list)
        ):
            skip.update(id(n) for n in ast.walk(node) if isinstance(n, ast.FunctionDef))
    out = {}
    for node in ast.walk(tree):
        if not isinstance(node, ast.FunctionDef) or id(node) in skip:
            continue
        for stmt in ast.walk(node):
            if not isinstance(stmt, ast.stmt) or stmt is node:
                continue
            if isinstance(stmt, ast.Expr) and isinstance(stmt.value, ast.Constant):
                continue  # a docstring
            compound = hasattr(stmt, "body")  # for, while, if, with, try: its header line only
            last = stmt.lineno if compound else (stmt.end_lineno or stmt.lineno)
            for ln in range(stmt.lineno, last + 1):
                # the innermost function wins (it starts after the one around it)
                if ln not in out or out[ln][1] <= node.lineno:
                    out[ln] = (node.name, node.lineno)
    return {k: v[0] for k, v in out.items()}


def _sections(src: list[str], start: int, end: int) -> dict[int, str]:
    """line -> the solve_lanes section it is in (its last '# ----' comment above)."""
    out, cur = {}, "set-up and start of a round"
    for ln in range(start, end + 1):
        m = re.search(r"# -{6,} (.*)", src[ln - 1])
        if m:
            cur = m.group(1).strip()
            cur = cur[:60] + ("…" if len(cur) > 60 else "")
        out[ln] = cur
    return out


def _line_table(obj: Path) -> tuple[list[int], list[int]]:
    """(addresses, lines) of the driver's line table (the object's first compile unit)."""
    text = subprocess.run(
        ["objdump", "--dwarf=decodedline", str(obj)], check=True, capture_output=True, text=True
    ).stdout
    addrs, lines = [], []
    for row in text.splitlines():
        if row.startswith("CU:"):
            break
        m = re.match(r"^(\S+\.py)\s+(\d+)\s+(0x[0-9a-f]+|0)\b", row)
        if m:
            addrs.append(int(m.group(3), 16))
            lines.append(int(m.group(2)) if m.group(1) == "lanes.py" else -1)  # -1: numba's own files
    order = sorted(range(len(addrs)), key=addrs.__getitem__)
    return [addrs[i] for i in order], [lines[i] for i in order]


def _size(obj: Path, name: str) -> int:
    text = subprocess.run(["nm", "-S", "--defined-only", str(obj)], check=True, capture_output=True, text=True).stdout
    for row in text.splitlines():
        parts = row.split()
        if len(parts) == 4 and parts[3] == name:
            return int(parts[1], 16)
    raise SystemExit(f"profile_lanes.py: error: {name} not in the driver's object")


def _report(out: Path, top: int) -> None:
    info = json.loads((out / "driver.json").read_text())
    base = info["addr"]
    size = _size(out / "driver.o", info["name"])
    addrs, lines = _line_table(out / "driver.o")
    samples = subprocess.run(
        ["perf", "script", "-i", str(out / "perf.data"), "-F", "ip,sym,dso"], check=True, capture_output=True, text=True
    ).stdout.splitlines()
    lanes_py = PKG / "integrators" / "lanes.py"
    lanes_src = lanes_py.read_text().splitlines()
    lanes_code = _code_lines(lanes_py)
    solve = [ln for ln, f in lanes_code.items() if f == "solve_lanes"]
    sections = _sections(lanes_src, min(solve), max(solve))
    others = {Path(m).name: (_code_lines(PKG / m), (PKG / m).read_text().splitlines()) for m in INLINED}

    by_line, by_group, outside = collections.Counter(), collections.Counter(), collections.Counter()
    total = 0
    for row in samples:
        parts = row.split(None, 1)
        if not parts:
            continue
        try:
            ip = int(parts[0], 16)
        except ValueError:
            continue
        total += 1
        off = ip - base
        if not 0 <= off < size:
            rest = parts[1] if len(parts) > 1 else ""
            dso = re.search(r"\(([^()]*)\)\s*$", rest)
            lib = Path(dso.group(1)).name if dso else "?"
            if lib.startswith("perf-") and lib.endswith(".map"):
                lib = "other compiled code (numba's, pvtol's)"
            sym = rest[: dso.start()].strip() if dso else rest.strip()
            sym = re.sub(r"\+0x[0-9a-f]+$", "", sym)
            outside[f"{lib}: {sym}"] += 1
            continue
        i = bisect_right(addrs, off) - 1
        ln = lines[i] if i >= 0 else 0
        by_line[ln] += 1
        if ln <= 0:
            by_group["numba's own code, or no line (loop set-up, spills)"] += 1
        elif ln in lanes_code:
            fn = lanes_code[ln]
            by_group[f"lanes.py, solve_lanes: {sections[ln]}" if fn == "solve_lanes" else f"lanes.py, {fn}"] += 1
        else:
            by_group["inlined from other modules (law, field, sine and cosine, kernel.py's helpers)"] += 1

    def text_of(ln: int) -> str:
        if ln <= 0:
            return "(no line, or numba's own code)"
        if ln in lanes_code:
            return f"lanes.py:{ln}  {lanes_src[ln - 1].strip()[:80]}"
        where = [f"{m}:{ln}  {src[ln - 1].strip()[:50]}" for m, (code, src) in others.items() if ln in code]
        return " | ".join(where) or f"line {ln} (not code of lanes.py or of {', '.join(others)})"

    inside = sum(by_line.values())
    print(f"\n{total:,} samples; in the lane driver {inside:,} ({inside / total:.1%})\n")
    print("| where | share of all samples |\n|---|--:|")
    for k, v in by_group.most_common():
        print(f"| {k} | {v / total:.1%} |")
    for k, v in outside.most_common(6):
        print(f"| outside the driver: {k} | {v / total:.1%} |")
    print(f"\nthe {top} hottest lines (share of all samples, cumulative):")
    acc = 0
    for ln, v in by_line.most_common(top):
        acc += v
        print(f"  {v / total:6.2%} {acc / total:6.1%}  {text_of(ln)}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--batch", type=int, default=100_000)
    ap.add_argument("--top", type=int, default=40)
    ap.add_argument("--cache", help="compiled-code cache of the profiled build (default: a kept temporary folder)")
    kind = ap.add_mutually_exclusive_group()
    kind.add_argument("--rk4", action="store_true", help='profile method "rk4", dt = 1e-3, 1 s, instead of dop853')
    kind.add_argument("--outputs", action="store_true", help="the batch on the default 201 output times")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        return _child(Path(args.child), args.seconds, args.batch, args.rk4, args.outputs)
    if args.seconds <= 0 or args.batch < 1024 or args.top < 1:
        ap.error("--seconds must be positive, --batch at least 1024 (the lane kernel's smallest), --top at least 1")
    missing = [t for t in ("perf", "objdump", "nm") if shutil.which(t) is None]
    if missing:
        print(f"profile_lanes.py: skipped: {', '.join(missing)} not found (Linux perf and binutils are needed)")
        return 0
    cache = Path(args.cache) if args.cache else Path(tempfile.gettempdir()) / "pvtol-profile-cache"
    env = {**os.environ, "NUMBA_DEBUGINFO": "1", "PVTOL_CACHE_DIR": str(cache)}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        kind = ["--rk4"] if args.rk4 else ["--outputs"] if args.outputs else []
        child = subprocess.Popen(
            [
                sys.executable,
                str(Path(__file__).resolve()),
                "--child",
                str(out),
                "--seconds",
                str(args.seconds),
                "--batch",
                str(args.batch),
                *kind,
            ],
            env=env,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        try:
            if child.stdout.readline().strip() != "ready":
                print("profile_lanes.py: error: the profiled process failed before its batches", file=sys.stderr)
                return 1
            # perf attached to the batches only, not to the compile or the imports before them
            perf = subprocess.Popen(
                [
                    "perf",
                    "record",
                    "-q",
                    "-e",
                    "cpu-clock",
                    "-F",
                    "1999",
                    "-o",
                    str(out / "perf.data"),
                    "-p",
                    str(child.pid),
                ]
            )
            time.sleep(1.0)
            child.stdin.write("go\n")
            child.stdin.flush()
            code = child.wait()
            perf.wait(timeout=60)
        finally:
            if child.poll() is None:
                child.kill()
        if code != 0 or perf.returncode != 0:
            print(
                f"profile_lanes.py: error: the profiled run failed (exit {code}, perf {perf.returncode}); perf "
                "may need /proc/sys/kernel/perf_event_paranoid at 2 or below",
                file=sys.stderr,
            )
            return 1
        _report(out, args.top)
    return 0


if __name__ == "__main__":
    sys.exit(main())
