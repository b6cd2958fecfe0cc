"""Scrambled Sobol points without importing scipy.stats (a slow import).

`scrambled_sobol` gives the very numbers of ``scipy.stats.qmc.Sobol(d, scramble=True,
seed=seed)`` (30 bits) fast-forwarded by ``start`` then ``.random(count)``: the same direction
numbers (Joe & Kuo's, "new-joe-kuo-6.21201", for the first `MAX_DIM` dimensions), the same
scrambling drawn from ``numpy.random.default_rng(seed)`` in the same order (a random digital
shift, then Matoušek's linear matrix scrambling: a random lower-triangular binary matrix with a
unit diagonal applied to each direction number), and the same Gray-code order of the points.
tests/test_theorem.py checks it against scipy's engine for several seeds, offsets and counts.
Computed in NumPy on whole blocks: point i is the shift XOR the direction numbers of the bits of
i's Gray code i ^ (i >> 1), a block one running XOR from its first point.
"""

from __future__ import annotations

import functools

import numpy as np

from .._validate import PvtolInputError

#: bits of each coordinate (scipy's default): at most 2**BITS points
BITS = 30
MAX_POINTS = 2**BITS
#: Joe & Kuo's primitive polynomials and initial direction numbers of dimensions 2, 3, …: (degree
#: s, the polynomial's inner coefficients a, m_1 … m_s); dimension 1 is the van der Corput sequence
_JOE_KUO = ((1, 0, (1,)), (2, 1, (1, 3)), (3, 1, (1, 3, 1)), (3, 2, (1, 1, 1)), (4, 1, (1, 1, 3, 3)))
MAX_DIM = 1 + len(_JOE_KUO)


def direction_numbers(d: int) -> np.ndarray:
    """The unscrambled direction numbers (d, BITS), uint64: v[k, j] = m_j · 2^(BITS − 1 − j)."""
    if not 1 <= d <= MAX_DIM:
        raise ValueError(f"d must be in 1 … {MAX_DIM}, got {d}")
    v = np.zeros((d, BITS), dtype=np.uint64)
    v[0] = [1 << (BITS - 1 - j) for j in range(BITS)]
    for k, (s, a, m0) in enumerate(_JOE_KUO[: d - 1], start=1):
        m = list(m0)
        for j in range(s, BITS):  # m_j = 2^s m_{j-s} ^ m_{j-s} ^ (XOR of 2^i a_i m_{j-i}, 0 < i < s)
            new = m[j - s] ^ (m[j - s] << s)
            for i in range(1, s):
                if (a >> (s - 1 - i)) & 1:
                    new ^= m[j - i] << i
            m.append(new)
        v[k] = [m[j] << (BITS - 1 - j) for j in range(BITS)]
    return v


@functools.lru_cache(maxsize=8)
def _engine(d: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(shift (d,), scrambled direction numbers (d, BITS)), both uint64 (read-only: cached)."""
    rng = np.random.default_rng(seed)
    powers = np.uint64(1) << np.arange(BITS, dtype=np.uint64)  # bit j of the shift: 2^j
    shift = rng.integers(0, 2, size=(d, BITS), dtype=np.uint32).astype(np.uint64) @ powers
    ltm = np.tril(rng.integers(0, 2, size=(d, BITS, BITS), dtype=np.uint32)).astype(np.uint64)
    ltm[:, np.arange(BITS), np.arange(BITS)] = 1
    # row p of each matrix as an integer, column q at bit BITS − 1 − q (the most significant first)
    rows = ltm @ powers[::-1]  # (d, BITS)
    v = direction_numbers(d)
    out = np.zeros_like(v)
    for p in range(BITS):  # bit BITS − 1 − p of each scrambled number: parity of row p & v
        both = rows[:, p, None] & v
        parity = np.zeros_like(both)
        for q in range(BITS):
            parity ^= (both >> np.uint64(q)) & np.uint64(1)
        out |= parity << np.uint64(BITS - 1 - p)
    shift.flags.writeable = out.flags.writeable = False
    return shift, out


def scrambled_sobol(d: int, seed: int, start: int, count: int) -> np.ndarray:
    """Points start … start + count − 1 (count, d), float64 in [0, 1), of scipy's scrambled Sobol
    engine with this seed (see the module's docstring). Raises PvtolInputError past 2**30 points."""
    if start + count > MAX_POINTS:
        raise PvtolInputError(
            f"a Sobol sample has at most 2**{BITS} = {MAX_POINTS:,} points; asked for points "
            f"{start:,} … {start + count - 1:,}: use a smaller n"
        )
    shift, v = _engine(d, seed)
    if count <= 0:
        return np.zeros((0, d))
    # consecutive Gray codes differ in one bit, the lowest set bit of i: point i is point i − 1
    # XOR that bit's direction numbers, so the block is one running XOR from its first point
    first = shift.copy()
    gray = start ^ (start >> 1)
    for b in range(BITS):
        if (gray >> b) & 1:
            first ^= v[:, b]
    i = np.arange(start + 1, start + count, dtype=np.int64)
    low = np.log2((i & -i).astype(np.float64)).astype(np.int64)  # exact: powers of two
    q = np.empty((count, d), dtype=np.uint64)
    q[0] = first
    q[1:] = v.T[low]
    np.bitwise_xor.accumulate(q, axis=0, out=q)
    return q * (1.0 / MAX_POINTS)
