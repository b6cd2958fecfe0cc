"""Branch-free sin, cos and tan for the compiled kernels, that also run on NumPy arrays.

Why: ``np.sin``/``np.cos`` compile to scalar calls into the C math library; a call inside a loop
stops LLVM from vectorizing that loop. These functions are straight-line arithmetic (multiplies,
adds, ``rint``/``floor``, ``min``/``max``): no data-dependent branch, no table, no call, so a
loop over lanes that evaluates them compiles to packed (``…pd``) instructions. Called from
Python they are NumPy code (arrays, Python floats, complex numbers: the complex-step
derivatives of the controllers' ``*_terms`` go through them) and give bit for bit what the
compiled code gives.

Method (all four share one argument reduction; `sincos` returns both from one):

1. quadrant ``k = rint(x · 2/π)`` (+0.0, so that ``k`` is never −0 and ``sin(−0) = −0``);
2. Cody–Waite reduction ``r + y = x − k·π/2`` with π/2 split into three parts of 28–32
   significant bits and a tail (fdlibm's ``pio2_1``, ``pio2_2``, ``pio2_3``, ``pio2_3t``): every
   product ``k·PIO2_i`` is exact for |k| ≤ 2^21, ``x − k·PIO2_1`` is exact (Sterbenz), the next
   subtraction is a TwoSum, and the result is kept as a double-double ``r + y``;
3. fdlibm's minimax polynomials for sin and cos on [−π/4, π/4] (``__kernel_sin``,
   ``__kernel_cos``, degree 13 and 14, approximation error below 2^−58), with the tail ``y``;
4. the quadrant by arithmetic selects: with ``o = k mod 2`` and ``h = floor((k mod 4)/2)``,
   ``a = (1 − o)(1 − 2h)`` and ``b = 2oh − o`` are in {−1, ±0, 1}, and
   ``sin x = a·S − b·C``, ``cos x = a·C + b·S`` (S, C the polynomials): exact selects, written
   so that the unselected zero term never flips the sign of sin(±0);
5. tan: S/C (or −C/S) with one correction by the exact residual (see `tan`).

No FMA anywhere: numba does not contract ``a*b + c`` (no fastmath), NumPy cannot, so the two
paths agree bit for bit; LLVM still vectorizes (``vmulpd``/``vaddpd`` on ymm/zmm registers).
Callers must not be compiled with ``fastmath``: reassociation and "no signed zeros" would undo
the TwoSum and Dekker error terms and the sign of sin(−0).

In compiled code every function is inlined into its caller's IR (``inline="always"``, through
``numba.extending.overload`` on the same source), so a caller's loop sees straight-line
arithmetic: a call to a compiled function that is not inlined leaves the loop around it scalar
(``out[i] = cos(a[i])`` compiles to packed vector instructions inlined, to scalar ones through a
non-inlined wrapper). The cost is compile time in each caller, paid once per cache. They are
not ``pvtol._jit.jit`` dispatchers because a law's ``.py_func`` on arrays would then compile an
array version of each on first use (see the end of this module).

Not SVML: numba vectorizes libm calls into SVML ones only when the Intel runtime (``icc_rt``,
x86 only) is installed *and* llvmlite was built with Intel's SVML patch; the llvmlite wheel here
is not (``llvmlite.binding.targets.has_svml()`` is False), so installing the runtime changes
nothing. It would also make the kernels' results depend on an optional binary and the platform.
These polynomials are portable and deterministic, and ``benchmarks/investigations/trig.py``
measures them against libm.

Measured error against a correctly rounded reference (``python benchmarks/investigations/trig.py
--accuracy``, and tests/test_trig.py on seeded samples): below
1 ulp for sin, cos and tan (0.78, 0.78 and 0.93 at most on 7·10^6 points) for
|x| ≤ 2^21·π/2 ≈ 3.29e6, which holds every θ a simulation integrates with the default
``diverge_bound`` of 1e6 on the state norm. Beyond that range ``k·PIO2_1`` is no longer exact and
the absolute error grows like |x|·2^−53 (about 1e-7 at |x| = 1e9, 0.1 at 1e15); from about
2^53 on the result is a finite number in [−1, 1] but no longer sin x (doubles are then 2 or more
apart). ±inf and NaN give NaN, as NumPy does.
"""

from __future__ import annotations

import numpy as np

from ._jit import inline_source

# π/2 in four parts (fdlibm / musl __rem_pio2): PIO2_1, PIO2_2 have at most 32 significant bits,
# PIO2_3 28, so k·PIO2_i is exact for |k| ≤ 2^21; PIO2_1 + PIO2_2 + PIO2_3 + PIO2_3T = π/2 to
# about 2^−157.
TWO_OVER_PI = 6.36619772367581382433e-01
PIO2_1 = 1.57079632673412561417e00  # 0x3FF921FB54400000
PIO2_2 = 6.07710050630396597660e-11  # 0x3DD0B4611A600000
PIO2_3 = 2.02226624871116645580e-21  # 0x3BA3198A2E000000
PIO2_3T = 8.47842766036889956997e-32  # 0x397B839A252049C1
#: |k| up to this keeps every k·PIO2_i exact: the range of the documented error bound is
#: |x| ≤ K_EXACT·π/2
K_EXACT = 2.0**21

# Clamps that are no-ops in range (|r| ≤ π/4 + 1e-9, |y| ≤ 2^−53) and keep r, y bounded when the
# reduction has failed (|x| above ~2^52, where x − k·π/2 is no longer small): the result is then
# a finite number in [−1, 1] instead of a huge value, inf or NaN.
R_MAX = 0.7854 + 0.0625
Y_MAX = 2.0**-40
#: Veltkamp's splitting constant 2^27 + 1 (a double into two 26-bit halves)
SPLIT = 134217729.0

# fdlibm __kernel_sin: sin(r) ≈ r + r³(S1 + r²(S2 + … + r²·S6)), |error| < 2^−58 on [−π/4, π/4]
S1 = -1.66666666666666324348e-01
S2 = 8.33333333332248946124e-03
S3 = -1.98412698298579493134e-04
S4 = 2.75573137070700676789e-06
S5 = -2.50507602534068634195e-08
S6 = 1.58969099521155010221e-10
# fdlibm __kernel_cos: cos(r) ≈ 1 − r²/2 + r⁴(C1 + r²(C2 + … + r²·C6)), |error| < 2^−58
C1 = 4.16666666666666019037e-02
C2 = -1.38888888888741095749e-03
C3 = 2.48015872894767294178e-05
C4 = -2.75573143513906633035e-07
C5 = 2.08757232129817482790e-09
C6 = -1.13596475577881948265e-11


def _reduce(x):
    """(r, y, a, b): x = k·π/2 + r + y with |r| ≤ π/4 (+ rounding), and the quadrant weights
    a, b of sin x = a·sin(r + y) − b·cos(r + y), cos x = a·cos(r + y) + b·sin(r + y)."""
    k = np.rint(x.real * TWO_OVER_PI) + 0.0  # + 0.0: −0 → +0, so x − k·PIO2_1 keeps the sign of x = ±0
    a = x - k * PIO2_1  # exact: k·PIO2_1 is exact, and Sterbenz (|x − k·PIO2_1| ≤ |x|/2 for k ≠ 0)
    p = k * PIO2_2  # exact
    # (r, y) = a − p − k·(PIO2_3 + PIO2_3T) as a double-double: TwoSum for a − p (its rounding
    # error is 2^−53 of r, not negligible), minus the small parts, then renormalized (TwoSum
    # again). The tail is carried negated (ny = −y) so that r = hi − ny keeps hi = −0: hi + (+0)
    # would give +0, hi − (+0) gives hi.
    hi = a - p
    t = hi - a
    ny = ((p + t) - (a - (hi - t))) + (k * PIO2_3 + k * PIO2_3T)
    r = hi - ny
    t = r - hi
    y = (hi - (r - t)) - (ny + t)
    r = np.minimum(np.maximum(r, -R_MAX), R_MAX)
    y = np.minimum(np.maximum(y, -Y_MAX), Y_MAX)
    n = k - 4.0 * np.floor(k * 0.25)  # k mod 4 in {0, 1, 2, 3}; exact (k is an integer below 2^1024)
    h = np.floor(n * 0.5)  # 1 for quadrants 2, 3
    o = n - 2.0 * h  # 1 for odd quadrants
    a = (1.0 - o) * (1.0 - 2.0 * h)  # quadrant 0: 1, 2: −1, odd: ±0
    b = 2.0 * o * h - o  # quadrant 1: −1, 3: 1, even: +0 (never −0: see sin)
    return r, y, a, b


def _sin_kernel(x, y):
    """sin(x + y) for |x| ≤ π/4, |y| ≤ ulp(x)/2 (fdlibm __kernel_sin with its tail)."""
    z = x * x
    v = z * x
    r = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))
    return x - ((z * (0.5 * y - v * r) - y) - v * S1)


def _cos_kernel(x, y):
    """cos(x + y) for |x| ≤ π/4, |y| ≤ ulp(x)/2 (fdlibm __kernel_cos, compensated 1 − x²/2)."""
    z = x * x
    w = z * z
    r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6))
    hz = 0.5 * z
    w = 1.0 - hz
    return w + (((1.0 - w) - hz) + (z * r - x * y))


def _sincos(x):
    """(sin x, cos x) from one argument reduction."""
    r, y, a, b = _reduce(x)
    s = _sin_kernel(r, y)
    c = _cos_kernel(r, y)
    # b·c is +0 (never −0) where unselected, and a·s − (+0) = a·s keeps sin(±0) = ±0
    return a * s - b * c, a * c + b * s


def _sin(x):
    return _sincos(x)[0]


def _cos(x):
    return _sincos(x)[1]


def _tan(x):
    """tan x: N/D with N = sin x, D = cos x (odd quadrants: −cos r / sin r) carried with their rounding
    errors (N + Nl, D + Dl), and one correction of the quotient with the exact residual
    N − t·D (Dekker's product, Veltkamp's split: no FMA, so NumPy gives the same bits): the plain
    N/D is off by up to 2.9 ulp, this by at most 1 (see the module docstring)."""
    r, y, a, b = _reduce(x)
    z = r * r
    v = z * r
    q = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))
    q = (z * (0.5 * y - v * q) - y) - v * S1
    s = r - q  # = _sin_kernel(r, y)
    sl = (r - s) - q  # its rounding error (Fast2Sum: |q| < |r|)
    w = z * z
    q = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6))
    hz = 0.5 * z
    w = 1.0 - hz
    e = ((1.0 - w) - hz) + (z * q - r * y)
    c = w + e  # = _cos_kernel(r, y)
    cl = e - (c - w)
    n = a * s - b * c
    d = a * c + b * s
    nl = a * sl - b * cl
    dl = a * cl + b * sl
    t = n / d
    u = SPLIT * t
    th = u - (u - t)
    tl = t - th
    u = SPLIT * d
    dh = u - (u - d)
    dd = d - dh
    p = t * d
    err = ((th * dh - p) + th * dd + tl * dh) + tl * dd  # t·d = p + err exactly
    # t − (t·(d + dl) − (n + nl)) / d, with the residual negated so that tan(−0) stays −0
    return t - (((p - n) + err) - (nl - t * dl)) / d


# ---------------------------------------------------------------- the public functions


def _blockwise(func, x):
    """func(x), on a large array in blocks that stay in cache (the ~90 temporaries of the
    arithmetic on a whole 10^6-element array would make it memory-bound); same bits."""
    if not isinstance(x, np.ndarray) or x.size <= BLOCK:
        return func(x)
    flat = x.reshape(-1)
    parts = [func(flat[i : i + BLOCK]) for i in range(0, flat.size, BLOCK)]
    if isinstance(parts[0], tuple):
        return tuple(np.concatenate([p[j] for p in parts]).reshape(x.shape) for j in range(len(parts[0])))
    return np.concatenate(parts).reshape(x.shape)


#: elements per block of the NumPy path
BLOCK = 4096


def sincos(x):
    """(sin x, cos x) from one argument reduction; scalars (compiled) or arrays (NumPy)."""
    return _blockwise(_sincos, x)


def sin(x):
    """sin x, branch-free; scalars (compiled) or arrays (NumPy). See the module docstring."""
    return _blockwise(_sin, x)


def cos(x):
    """cos x, branch-free; scalars (compiled) or arrays (NumPy). See the module docstring."""
    return _blockwise(_cos, x)


def tan(x):
    """tan x, branch-free; scalars (compiled) or arrays (NumPy). See `_tan`."""
    return _blockwise(_tan, x)


# ---------------------------------------------------------------- compiled: inlined into every caller
#
# From Python these are plain NumPy functions: a law's ``.py_func`` evaluated on arrays (or on a
# Python float, or complex numbers for a complex-step derivative) runs them as NumPy code and
# compiles nothing. Inside compiled code numba takes the arithmetic (the same source) as the
# implementation and inlines it into the caller's IR (``inline="always"``), so a caller's loop
# over lanes sees straight-line arithmetic it can vectorize. (As ``pvtol._jit.jit`` dispatchers,
# a ``.py_func`` called on arrays would compile an array version of each, once per array shape,
# seconds each; and a non-inlined call to a compiled function leaves a loop around it scalar.) There is nothing
# to cache here: the code is compiled as part of each caller, and cached with it.


for _f in (_reduce, _sin_kernel, _cos_kernel, _sincos, _sin, _cos, _tan):
    inline_source(_f)
for _f, _impl in ((sincos, _sincos), (sin, _sin), (cos, _cos), (tan, _tan)):
    inline_source(_f, _impl)
del _f, _impl
