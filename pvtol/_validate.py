"""Input validation shared by every public entry point.

Every check raises :class:`PvtolInputError` (a ``ValueError``) whose message names the
argument, shows what was received, and says what is needed. The command line turns these into
one line on stderr and exit status 2.
"""

from __future__ import annotations

import math
from typing import Iterable

import numpy as np


class PvtolInputError(ValueError):
    """Bad input to a pvtol function: the message names the argument and the fix."""


def _show(value) -> str:
    text = np.array2string(np.asarray(value), threshold=8, precision=6) if not isinstance(value, str) else repr(value)
    return text if len(text) < 120 else text[:117] + "..."


def finite_float(name: str, value, *, positive: bool = False, nonnegative: bool = False) -> float:
    """A finite Python float; optionally > 0 or >= 0."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise PvtolInputError(f"{name} must be a number, got {_show(value)}") from None
    if not math.isfinite(out):
        raise PvtolInputError(f"{name} must be finite, got {out}; pass a finite number")
    if positive and out <= 0:
        raise PvtolInputError(f"{name} must be > 0, got {out}")
    if nonnegative and out < 0:
        raise PvtolInputError(f"{name} must be >= 0, got {out}")
    return out


def finite_array(name: str, value, *, last: int | None = None, ndim: Iterable[int] = (1, 2)) -> np.ndarray:
    """A float64 array of finite numbers whose last axis has length ``last``."""
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise PvtolInputError(f"{name} must be an array of numbers, got {_show(value)}") from None
    ndim = tuple(ndim)
    if arr.ndim not in ndim or (last is not None and arr.shape[-1] != last):
        if last:
            want = "have shape " + " or ".join(("(%d,)" % last) if d == 1 else ("(N, %d)" % last) for d in ndim)
        else:  # e.g. "be a number or a 1-dimensional array"
            want = "be " + " or ".join("a number" if d == 0 else f"a {d}-dimensional array" for d in ndim)
        raise PvtolInputError(f"{name} must {want}, got shape {arr.shape}")
    if arr.size and not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise PvtolInputError(f"{name} must be finite, got {arr[tuple(bad)]} at index {tuple(int(i) for i in bad)}")
    return arr


def choice(name: str, value, valid: Iterable[str]) -> str:
    valid = list(valid)
    if not isinstance(value, str) or value not in valid:
        raise PvtolInputError(f"unknown {name} {value!r}; valid: {', '.join(valid)}")
    return value


def no_extra_kwargs(func: str, kwargs: dict, valid: Iterable[str]) -> None:
    if kwargs:
        raise PvtolInputError(
            f"{func}() got unknown argument(s) {', '.join(sorted(kwargs))}; valid: {', '.join(sorted(valid))}")
