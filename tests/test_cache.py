"""The compiled-code cache is a cache: each kind of damage to its files (truncated, emptied, swapped,
a FIFO, a symbolic link) is a miss, compiled again with one line on stderr, and the next process
loads a good cache again; a special file never blocks a process; concurrent processes never see
each other's half-written files. Every process is a fresh interpreter with ``PVTOL_CACHE_DIR`` set
to a temporary folder, bounded by a timeout so that a hang fails the test."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from pvtol import _jit

SOURCE = "from pvtol._jit import jit\n\n\n@jit(error_model='numpy')\ndef add_one(x):\n    return x + 1.0\n"
#: prints the two results, then the cache hits and misses of the two signatures (float, int)
RUN = """
import sys
sys.path.insert(0, sys.argv[1])
import scratch_cached
f = scratch_cached.add_one
calls = [1.0, 2] if sys.argv[2] == "float-first" else [2, 1.0]
results = {type(x).__name__: f(x) for x in calls}
print(results["float"], results["int"], sum(f.stats.cache_hits.values()), len(f.stats.cache_misses))
"""
NOTES = b"my own notes, not pvtol's\n"


def _run(cache: Path, src: Path, order: str = "float-first", **kw):
    env = {**os.environ, _jit.ENV: str(cache)}
    cmd = [sys.executable, "-c", RUN, str(src), order]
    return subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120, **kw)


@pytest.fixture(scope="module")
def good_cache(tmp_path_factory):
    """A cache holding add_one for a float and an int, and the folder of its source."""
    base = tmp_path_factory.mktemp("good")
    src = base / "src"
    src.mkdir()
    (src / "scratch_cached.py").write_text(SOURCE)
    proc = _run(base / "cache", src)
    assert proc.returncode == 0 and proc.stdout.split() == ["2.0", "3.0", "0", "2"], proc.stderr
    assert proc.stderr == ""
    return base / "cache", src


def _files(cache: Path) -> tuple[Path, list[Path]]:
    (index,) = cache.rglob("*.nbi")
    return index, sorted(cache.rglob("*.nbc"))


def _truncate(path: Path, notes: Path) -> None:
    path.write_bytes(path.read_bytes()[: len(path.read_bytes()) // 2])


def _empty(path: Path, notes: Path) -> None:
    path.write_bytes(b"")


def _fifo(path: Path, notes: Path) -> None:
    path.unlink()
    os.mkfifo(path)


def _symlink(path: Path, notes: Path) -> None:
    path.unlink()
    path.symlink_to(notes)


def _swap(a: Path, b: Path) -> None:
    data_a, data_b = a.read_bytes(), b.read_bytes()
    a.write_bytes(data_b)
    b.write_bytes(data_a)


DAMAGE = {
    "truncated index": lambda index, data, notes: _truncate(index, notes),
    "emptied index": lambda index, data, notes: _empty(index, notes),
    "truncated data": lambda index, data, notes: _truncate(data[0], notes),
    "emptied data": lambda index, data, notes: _empty(data[1], notes),
    "index and data swapped": lambda index, data, notes: _swap(index, data[0]),
    "two data files swapped": lambda index, data, notes: _swap(data[0], data[1]),
    "index is a FIFO": lambda index, data, notes: _fifo(index, notes),
    "data is a FIFO": lambda index, data, notes: _fifo(data[0], notes),
    "index is a symlink to a user file": lambda index, data, notes: _symlink(index, notes),
    "data is a symlink to a user file": lambda index, data, notes: _symlink(data[1], notes),
}


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs and symbolic links (POSIX)")
@pytest.mark.parametrize("kind", DAMAGE)
def test_damaged_cache_file_is_a_miss_said_once_and_then_replaced(tmp_path, good_cache, kind):
    good, src = good_cache
    cache = tmp_path / "cache"
    shutil.copytree(good, cache, symlinks=True)
    notes = tmp_path / "notes.txt"
    notes.write_bytes(NOTES)
    index, data = _files(cache)
    assert len(data) == 2
    DAMAGE[kind](index, data, notes)

    damaged = _run(cache, src)
    assert damaged.returncode == 0, damaged.stderr
    out = damaged.stdout.split()
    assert out[:2] == ["2.0", "3.0"] and int(out[3]) >= 1  # the right results, compiled again
    err = damaged.stderr.splitlines()
    assert len(err) == 1 and err[0].startswith(f"pvtol: a compiled-code cache file is damaged ({cache}"), damaged.stderr
    assert "pvtol cache --clear" in err[0]

    again = _run(cache, src)  # the damaged file was replaced: a good cache again
    assert again.returncode == 0 and again.stderr == ""
    assert again.stdout.split() == ["2.0", "3.0", "2", "0"]
    assert notes.read_bytes() == NOTES  # a link's target is never written
    index, data = _files(cache)
    assert all(p.is_file() and not p.is_symlink() for p in [index, *data])


def test_concurrent_processes_share_one_cache_without_damage(tmp_path, good_cache):
    """Two processes filling one empty cache at once, saving the two signatures in opposite orders:
    neither fails or sees the other's files as damaged, and a third process finds good files."""
    _, src = good_cache
    cache = tmp_path / "cache"
    env = {**os.environ, _jit.ENV: str(cache)}
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", RUN, str(src), order], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE
        )
        for order in ("float-first", "int-first")
    ]
    try:
        outs = [p.communicate(timeout=120) for p in procs]
    finally:
        for p in procs:
            p.kill()
    for p, (out, err) in zip(procs, outs):
        assert p.returncode == 0 and err == b"" and out.split()[:2] == [b"2.0", b"3.0"]
    third = _run(cache, src)
    assert third.returncode == 0 and third.stderr == "" and third.stdout.split()[:2] == ["2.0", "3.0"]
    assert not [p for p in cache.rglob("*") if ".tmp." in p.name]  # no temporary file left behind


def test_two_writers_from_one_stale_index_never_share_a_data_file(tmp_path, monkeypatch):
    """Two processes that read the index before either saved (simulated: each save sees an empty
    index) write their signatures to different data files, and a load gives each key its own data
    or a miss, never the other's; nothing is said (a lost index entry is a plain miss)."""
    monkeypatch.setattr(_jit, "_said", set())
    writers = [_jit._CacheFile(str(tmp_path), "f-1.py311", "stamp") for _ in range(2)]
    for w in writers:
        monkeypatch.setattr(w, "_load_index", dict)  # the index as read before the other saved
    writers[0].save(("float64",), "code for a float")
    writers[1].save(("int64",), "code for an int")
    assert len(list(tmp_path.glob("*.nbc"))) == 2
    reader = _jit._CacheFile(str(tmp_path), "f-1.py311", "stamp")
    assert reader.load(("float64",)) is None  # its index entry was lost: a miss
    assert reader.load(("int64",)) == "code for an int"
    writers[0].save(("float64",), "code for a float")  # a later process saves it again
    assert reader.load(("float64",)) == "code for a float" and "damaged" not in _jit._said
