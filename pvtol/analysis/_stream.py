"""Runs larger than memory: per-trajectory columns on disk and exact order statistics in blocks.

A theorem or ROA run of 10⁷ states fits in a bounded amount of memory. Three pieces make that
so; each holds at most one chunk or one `BLOCK` of rows at a time:

- `Columns`: the per-trajectory results, one array per name, filled chunk by chunk at the
  chunk's row offset (in any order: resumed chunks first, Dask results as they arrive). In a
  results folder they are ``.npy`` memory maps in a scratch folder that is removed when the run
  ends (the maps stay readable until they are dropped); without a folder, ordinary arrays.
- `order_statistics`: exact k-th smallest values of many (column, group) sets at once by
  a radix selection over the bits of the floats (8 bits per pass, 9 passes over the data in
  blocks), so that percentiles are the very numbers ``np.percentile`` gives
  (`percentiles_of`), without sorting or copying a column.
- `blocks`: the row ranges a reduction walks through.

Reductions of at most `IN_MEMORY_ROWS` rows are done in memory, on whole arrays; larger ones
stream. The selection is exact but not fast: nine passes of NumPy over the columns, against one
pass of the simulator that made them (`python benchmarks/memory.py` prints a run's wall time
and peak memory against its number of states).
"""

from __future__ import annotations

import contextlib
import io
import math
import mmap
import shutil
import tempfile
import zipfile
import zlib
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import numpy as np

#: rows per block of a streamed reduction (1 MiB per float64 column; a selection pass over the
#: theorem's eight percentile columns holds about ten such arrays of eight columns: ~80 MB)
BLOCK = 1 << 17
#: runs of at most this many states reduce their summaries in memory, on whole arrays
IN_MEMORY_ROWS = 1 << 21

_SIGN = np.uint64(1 << 63)
_BITS = 8  # bits per radix pass
_PASSES = 64 // _BITS


def blocks(n: int, size: int = BLOCK) -> Iterator[slice]:
    """Row ranges of at most ``size`` rows covering range(n)."""
    for start in range(0, n, size):
        yield slice(start, min(n, start + size))


class Columns:
    """Per-trajectory arrays of a run, on disk (``folder`` given) or in memory.

    ``add(offset, arrays)`` writes a chunk's rows at ``offset``; the first call fixes each
    array's dtype and row shape. ``arrays`` is the dict of columns (memory maps on disk).
    """

    def __init__(self, n: int, folder=None):
        self.n = int(n)
        self.arrays: dict[str, np.ndarray] = {}
        self._dir = None
        if folder is not None:
            self._dir = Path(tempfile.mkdtemp(prefix=".pvtol-columns-", dir=folder))

    def _new(self, name: str, dtype, tail) -> np.ndarray:
        shape = (self.n, *tail)
        if self._dir is None:
            return np.empty(shape, dtype=dtype)
        return np.lib.format.open_memmap(self._dir / f"{name}.npy", mode="w+", dtype=dtype, shape=shape)

    def add(self, offset: int, arrays: dict) -> None:
        for name, a in arrays.items():
            a = np.asarray(a)
            col = self.arrays.get(name)
            if col is None:
                col = self.arrays[name] = self._new(name, a.dtype, a.shape[1:])
            col[offset : offset + len(a)] = a
            release(col)

    def close(self) -> None:
        """Remove the scratch folder (memory maps already handed out stay readable on POSIX)."""
        for a in self.arrays.values():
            if isinstance(a, np.memmap):
                a.flush()
        if self._dir is not None:
            shutil.rmtree(self._dir, ignore_errors=True)
            self._dir = None


def release(*arrays) -> None:
    """Drop the resident pages of memory-mapped arrays from this process: a map's pages count in
    its resident memory until released, so a streamed pass releases each map after each block it
    touched. The maps are shared file maps, so written pages stay in the file (the kernel keeps
    them dirty and writes them back; `Columns.close` flushes). Where madvise is missing
    (not Linux or macOS) this does nothing and the maps' pages stay resident until reclaimed.
    Arrays that are not maps are left alone."""
    for a in arrays:
        m = getattr(a, "_mmap", None)
        if isinstance(a, np.memmap) and m is not None and hasattr(m, "madvise") and hasattr(mmap, "MADV_DONTNEED"):
            m.madvise(mmap.MADV_DONTNEED)


def read(a, index) -> np.ndarray:
    """``a[index]`` as an array of its own, the map's pages released (see `release`)."""
    out = np.array(a[index])
    release(a)
    return out


#: the deflate level of pvtol's .npz files: 1, the fastest (numpy's savez_compressed uses 6). A
#: run's arrays deflate little at any level (see DEFLATE_RATIO), so a higher level costs time for a
#: file only slightly smaller.
NPZ_LEVEL = 1
#: an array is deflated when a trial deflate of its first TRIAL_BYTES shrinks them to at most
#: DEFLATE_RATIO of their size, else stored: the results of a run's continuous quantities (times,
#: peaks, norms) are floats whose low bits are noise to deflate, which shrinks them by a few
#: percent only, and slowly, while codes and counts shrink to a few percent of their size. A small
#: trial keeps its own cost small: it runs once per array of each chunk.
TRIAL_BYTES = 1 << 13
DEFLATE_RATIO = 0.5


def _compression(a: np.ndarray) -> int:
    """ZIP_DEFLATED or ZIP_STORED for array `a` (see DEFLATE_RATIO)."""
    if a.nbytes <= TRIAL_BYTES:
        return zipfile.ZIP_DEFLATED  # small: deflate costs nothing
    rows = max(1, TRIAL_BYTES // max(1, a[:1].nbytes))
    raw = np.ascontiguousarray(a[:rows]).tobytes()
    z = zlib.compressobj(NPZ_LEVEL, zlib.DEFLATED, -15)
    packed = len(z.compress(raw)) + len(z.flush())
    return zipfile.ZIP_DEFLATED if packed <= DEFLATE_RATIO * len(raw) else zipfile.ZIP_STORED


def _write_zip(target, arrays: dict, size: int) -> None:
    """An .npz of `arrays` into `target` (a path or a binary file), a block of rows at a time; each
    array deflated or stored (`_compression`), as ``np.load`` reads either."""
    with zipfile.ZipFile(
        target, mode="w", compression=zipfile.ZIP_DEFLATED, compresslevel=NPZ_LEVEL, allowZip64=True
    ) as zf:
        for name, a in arrays.items():
            a = a if isinstance(a, np.ndarray) else np.asarray(a)
            zf.compression = _compression(a)  # the method of the members opened from now on
            with zf.open(name + ".npy", mode="w", force_zip64=True) as fh:
                np.lib.format.write_array_header_1_0(fh, np.lib.format.header_data_from_array_1_0(a))
                if a.ndim == 0:
                    fh.write(a.tobytes())
                    continue
                for b in blocks(len(a), max(1, size)):
                    fh.write(np.ascontiguousarray(a[b]).tobytes())
                    release(a)


def write_npz(path, arrays: dict, size: int = BLOCK) -> Path:
    """An .npz file that ``np.load`` reads (each array deflated at level `NPZ_LEVEL` where
    that pays, else stored: `_compression`), written atomically a block of rows at a time
    (memory maps released after each block), so that arrays larger than memory can be saved."""
    from ..simulation import atomic_write

    return atomic_write(path, lambda tmp: _write_zip(tmp, arrays, size))


def npz_bytes(arrays: dict) -> bytes:
    """The bytes `write_npz` would write."""
    buf = io.BytesIO()
    _write_zip(buf, arrays, BLOCK)
    return buf.getvalue()


@contextlib.contextmanager
def columns(n: int, folder=None):
    cols = Columns(n, folder)
    try:
        yield cols
    finally:
        cols.close()


# ---------------------------------------------------------------- exact order statistics


def float_keys(v: np.ndarray) -> np.ndarray:
    """uint64 keys with the order of the float64 values (finite or infinite, not NaN)."""
    b = np.ascontiguousarray(v, dtype=np.float64).view(np.uint64)
    return np.where(b >= _SIGN, ~b, b | _SIGN)


def key_values(k: np.ndarray) -> np.ndarray:
    """The inverse of `float_keys`."""
    k = np.asarray(k, dtype=np.uint64)
    return np.where(k >= _SIGN, k & ~_SIGN, ~k).view(np.float64)


#: source(block) -> (values, group): float64 values of the block's rows and an int group per row
#: (-1: not counted); the same rows may be given several times under different groups by
#: concatenating them
Source = Callable[[slice], tuple[np.ndarray, np.ndarray]]


def group_counts(source: Source, n: int, n_groups: int, size: int = BLOCK) -> np.ndarray:
    counts = np.zeros(n_groups, dtype=np.int64)
    for b in blocks(n, size):
        _, g = source(b)
        counts += np.bincount(g[g >= 0], minlength=n_groups)[:n_groups]
    return counts


def order_statistics(source: Source, n: int, wanted: Sequence[tuple[int, int]], size: int = BLOCK) -> dict:
    """{(group, k): the k-th smallest value (0-based) of the group}: a radix selection over the
    float keys, _BITS bits per pass over the blocks of range(n); memory O(block + groups)."""
    wanted = sorted(set((int(g), int(k)) for g, k in wanted))
    if not wanted:
        return {}
    if max(g for g, _ in wanted) >= 1 << (64 - _BITS * (_PASSES - 1)):
        raise ValueError("order_statistics: too many groups")
    grp = np.array([g for g, _ in wanted], dtype=np.uint64)
    rank = np.array([k for _, k in wanted], dtype=np.int64)
    prefix = np.zeros(len(wanted), dtype=np.uint64)
    width = 1 << _BITS
    for level in range(_PASSES):
        known = _BITS * level  # bits of the key already fixed
        shift = np.uint64(64 - known - _BITS)  # position of this pass's digit
        combo = (grp << np.uint64(known)) | prefix if known else grp
        uniq, slot = np.unique(combo, return_inverse=True)
        hist = np.zeros(len(uniq) * width, dtype=np.int64)
        for b in blocks(n, size):
            v, g = source(b)
            sel = g >= 0
            key = float_keys(v[sel])
            g = g[sel].astype(np.uint64)
            c = (g << np.uint64(known)) | (key >> np.uint64(64 - known)) if known else g
            pos = np.minimum(np.searchsorted(uniq, c), len(uniq) - 1)
            hit = uniq[pos] == c
            digit = ((key >> shift) & np.uint64(width - 1)).astype(np.int64)
            hist += np.bincount(pos[hit] * width + digit[hit], minlength=hist.size)
        for t in range(len(wanted)):
            cum = np.cumsum(hist[slot[t] * width : (slot[t] + 1) * width])
            d = int(np.searchsorted(cum, rank[t], side="right"))
            if d >= width:
                raise ValueError(f"order_statistics: rank {wanted[t][1]} is beyond group {wanted[t][0]}'s count")
            rank[t] -= int(cum[d - 1]) if d else 0
            prefix[t] = (prefix[t] << np.uint64(_BITS)) | np.uint64(d)
    vals = key_values(prefix)
    return {w: float(v) for w, v in zip(wanted, vals)}


def _lerp(a: float, b: float, t: float) -> float:
    """np.percentile's linear interpolation, in its arithmetic order."""
    d = np.float64(b) - np.float64(a)
    if t >= 0.5:
        return float(np.float64(b) - d * (1 - np.float64(t)))
    return float(np.float64(a) + d * np.float64(t))


def percentile_ranks(count: int, q: float) -> tuple[int, int, float]:
    """The two order statistics and the weight of np.percentile(values, q) ('linear')."""
    h = (count - 1) * (np.float64(q) / 100)
    lo = math.floor(h)
    return lo, min(lo + 1, count - 1), float(h - lo)


def percentiles_of(source: Source, n: int, n_groups: int, qs: Sequence[float], size: int = BLOCK) -> list[list[float]]:
    """[group][j]: np.percentile of each group's values at qs[j] (NaN for an empty group),
    exactly, in bounded memory."""
    counts = group_counts(source, n, n_groups, size)
    want = []
    for g in range(n_groups):
        if counts[g]:
            for q in qs:
                lo, hi, _ = percentile_ranks(int(counts[g]), q)
                want += [(g, lo), (g, hi)]
    stats = order_statistics(source, n, want, size)
    out = []
    for g in range(n_groups):
        row = []
        for q in qs:
            if not counts[g]:
                row.append(math.nan)
                continue
            lo, hi, t = percentile_ranks(int(counts[g]), q)
            row.append(_lerp(stats[(g, lo)], stats[(g, hi)], t))
        out.append(row)
    return out


__all__ = [
    "BLOCK",
    "IN_MEMORY_ROWS",
    "Columns",
    "blocks",
    "columns",
    "float_keys",
    "group_counts",
    "key_values",
    "npz_bytes",
    "order_statistics",
    "percentiles_of",
    "read",
    "release",
    "write_npz",
]
