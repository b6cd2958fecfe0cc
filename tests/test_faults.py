"""Fault injection on every chunked command: damaged chunks, kills and interrupts at random
moments, two writers at the same instant, a read-only or full output location.

Each fault is followed by ``--resume`` (or a second run) and the result is compared with an
uninterrupted run of the same command: 0 tracebacks, 0 silently wrong results. The default run
tries a few faults per command; ``pytest -m faults`` tries them all, many times over, and prints
the counts."""

from __future__ import annotations

import errno
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import CHUNK_DAMAGE, damage_chunk, report

from pvtol.analysis import store
from pvtol.cli.main import main

#: each chunked command, small: (arguments, the result file compared with the reference run)
COMMANDS = {
    "roa": (
        [
            "roa",
            "--axes",
            "theta,theta_dot",
            "--ranges=-1.4:1.4,-3:3",
            "--resolution",
            "6",
            "--chunk-size",
            "6",
            "--t-final",
            "20",
        ],
        "roa.npz",
    ),
    "theorem": (["theorem", "--n", "48", "--chunk-size", "8", "--t-final", "30", "--n-check", "0"], "theorem.npz"),
    "lyapunov": (["lyapunov", "--n", "24", "--chunk-size", "4", "--t-final", "12"], "lyapunov.npz"),
    "sweep": (
        [
            "sweep",
            "eps",
            "--from",
            "0",
            "--to",
            "0.5",
            "--step",
            "0.1",
            "--n-sample",
            "4",
            "--chunk-size",
            "5",
            "--t-final",
            "40",
        ],
        "sweep.npz",
    ),
    "compare": (
        [
            "compare",
            "--controllers",
            "paper,lqr",
            "--cases",
            "nominal,eps=0.3,thrust[0,4]",
            "--n-sample",
            "4",
            "--roa-resolution",
            "2",
        ],
        "compare.csv",
    ),
}
DAMAGE = CHUNK_DAMAGE


def _argv(name: str, out: Path, *extra: str) -> list[str]:
    return [*COMMANDS[name][0], "--no-progress", "--out", str(out), *extra]


def _result(name: str, out: Path):
    path = out / COMMANDS[name][1]
    if path.suffix == ".csv":
        return path.read_text()
    with np.load(path) as f:
        return {k: f[k] for k in f.files}


def _same(a, b) -> bool:
    if isinstance(a, str):
        return a == b
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f") for k in a)


@pytest.fixture(scope="module")
def references(tmp_path_factory):
    """Each command run once, uninterrupted."""
    base = tmp_path_factory.mktemp("reference")
    out = {}
    for name in COMMANDS:
        assert main(_argv(name, base / name)) == 0
        out[name] = _result(name, base / name)
    return out


def _damage_then_resume(name, kind, tmp_path, references, capsys, rng) -> None:
    out = tmp_path / f"{name}-{kind.replace(' ', '_')}"
    assert main(_argv(name, out)) == 0
    capsys.readouterr()
    chunks = out / "chunks"
    n = len(list(chunks.glob("chunk_*.npz")))
    victim = rng.randrange(n)
    damage_chunk(kind, chunks / f"chunk_{victim:06d}.npz", chunks / f"chunk_{(victim + 1) % n:06d}.npz")
    code = main(_argv(name, out, "--resume"))
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 0, err
    assert len(err) == 1 and err[0].startswith(f"pvtol {name}: warning: chunk {victim} ("), err
    assert "discarded, computing it again" in err[0]
    assert _same(_result(name, out), references[name]), f"{name}: {kind} gave a different result"


@pytest.mark.parametrize("name", COMMANDS)
def test_a_damaged_chunk_is_recomputed_and_the_result_is_unchanged(name, tmp_path, references, capsys):
    rng = random.Random(name)
    _damage_then_resume(name, rng.choice(DAMAGE), tmp_path, references, capsys, rng)


@pytest.mark.faults
@pytest.mark.parametrize("name", COMMANDS)
@pytest.mark.parametrize("kind", DAMAGE)
def test_every_damage_on_every_command(name, kind, tmp_path, references, capsys):
    _damage_then_resume(name, kind, tmp_path, references, capsys, random.Random(f"{name}{kind}"))


# ---------------------------------------------------------------- processes killed or interrupted


def _pvtol() -> list[str]:
    exe = shutil.which("pvtol", path=os.path.dirname(sys.executable)) or shutil.which("pvtol")
    return [exe] if exe else [sys.executable, "-m", "pvtol"]


def _stopped_then_resumed(name, sig, delay, out, references, capsys) -> str:
    proc = subprocess.Popen(_pvtol() + _argv(name, out), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    time.sleep(delay)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=300)
    assert "Traceback" not in err, err
    resume = ["--resume"] if (out / "chunks" / store.MANIFEST).exists() else []
    assert main(_argv(name, out, *resume)) == 0, capsys.readouterr().err
    capsys.readouterr()
    assert _same(_result(name, out), references[name]), f"{name}: stopped by {sig!r} at {delay:.2f} s"
    return "finished" if proc.returncode == 0 else "stopped"


def test_killed_and_interrupted_runs_resume_to_the_same_result(tmp_path, references, capsys):
    rng = random.Random(3)
    for k, sig in enumerate((signal.SIGKILL, signal.SIGINT)):
        _stopped_then_resumed("roa", sig, rng.uniform(0.5, 2.5), tmp_path / f"run{k}", references, capsys)


@pytest.mark.faults
def test_many_kills_and_interrupts(tmp_path, references, capsys):
    rng = random.Random(5)
    counts = {}
    for k in range(40):
        name = rng.choice(list(COMMANDS))
        sig = signal.SIGKILL if k % 2 else signal.SIGINT
        kind = _stopped_then_resumed(name, sig, rng.uniform(0.2, 4.0), tmp_path / f"run{k}", references, capsys)
        counts[(sig.name, kind)] = counts.get((sig.name, kind), 0) + 1
    report(f"kills and interrupts, then --resume, all equal to the uninterrupted run: {counts}")


# ---------------------------------------------------------------- two writers at the same instant


def _two_writers(name, out, references) -> tuple[int, int]:
    procs = [
        subprocess.Popen(_pvtol() + _argv(name, out), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        for _ in range(2)
    ]
    results = [(p.wait(timeout=300), p.stderr.read()) for p in procs]
    for p in procs:
        p.stderr.close()
    codes = sorted(code for code, _ in results)
    assert codes == [0, 2], results
    refused = next(err for code, err in results if code == 2).strip().splitlines()
    assert len(refused) == 1 and (
        "is in use by process" in refused[0] or "holds chunks of an earlier run" in refused[0]
    ), refused
    assert _same(_result(name, out), references[name])  # never a mix of the two
    return codes[0], "in use" in refused[0]


def test_two_writers_at_the_same_instant(tmp_path, references):
    for k in range(2):
        _two_writers("roa", tmp_path / f"run{k}", references)


@pytest.mark.faults
def test_a_hundred_pairs_of_writers(tmp_path, references):
    in_use = sum(_two_writers("roa", tmp_path / f"run{k}", references)[1] for k in range(100))
    report(
        f"100 pairs of same-instant writers: 100 with one refused and one result equal to the reference "
        f"({in_use} refused while the other ran, {100 - in_use} after it had finished)"
    )


# ---------------------------------------------------------------- a full or read-only output location


@pytest.mark.parametrize(
    "fault, at",
    [
        (errno.ENOSPC, "a chunk"),
        (errno.EROFS, "a final file"),
        pytest.param(errno.EROFS, "a chunk", marks=pytest.mark.faults),
        pytest.param(errno.ENOSPC, "a final file", marks=pytest.mark.faults),
    ],
)
def test_a_full_or_read_only_location_is_a_clean_error_and_loses_nothing(
    fault, at, tmp_path, references, capsys, monkeypatch
):
    name = "roa"
    out = tmp_path / "run"
    real = store.atomic_write
    chunk_writes = {"n": 0}

    def failing(path, write):
        is_chunk = Path(path).name.startswith("chunk_")
        chunk_writes["n"] += is_chunk
        if (at == "a chunk" and chunk_writes["n"] == 3) or (at == "a final file" and Path(path).parent == out):

            def half(tmp):  # part of the file reaches the disk, then the device refuses
                write(tmp)
                with open(tmp, "r+b") as fh:
                    fh.truncate(max(0, os.path.getsize(tmp) // 2))
                raise OSError(fault, os.strerror(fault), str(path))

            return real(path, half)
        return real(path, write)

    monkeypatch.setattr(store, "atomic_write", failing)
    assert main(_argv(name, out)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"pvtol {name}: error: cannot write ") and os.strerror(fault) in err[0]
    saved = sorted(p.name for p in (out / "chunks").glob("chunk_*.npz"))
    assert len(saved) == (2 if at == "a chunk" else 6)  # what was finished is still there ...
    assert not [p for p in out.rglob(".*") if p.name != store.LOCK]  # ... and no half-written file
    monkeypatch.setattr(store, "atomic_write", real)  # space freed / write access back
    assert main(_argv(name, out, "--resume")) == 0
    assert capsys.readouterr().err == ""  # every saved chunk verified and used
    assert _same(_result(name, out), references[name])
