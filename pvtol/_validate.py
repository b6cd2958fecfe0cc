"""Input validation shared by every public entry point.

Every check raises `PvtolInputError` whose message names the argument, shows what was
received (shortened by `_show`), and says what is needed. The command line turns these
into one line on stderr and exit status 2.
"""

from __future__ import annotations

import contextlib
import contextvars
import math
import os
import re
import reprlib
from collections.abc import Iterable

import numpy as np


class PvtolInputError(ValueError, TypeError):
    """Bad input to a pvtol function: the message names the argument and the fix.

    It is both a ``ValueError`` and a ``TypeError``. A bad input is a bad value (NaN, a negative
    step) or a value of the wrong kind (a string where a number belongs, a dict where a Params
    belongs), and where the line between the two falls is the package's choice, not something a
    caller should have to know: ``except PvtolInputError`` catches every rejected input, and code
    written against NumPy-style conversions, ``except ValueError`` or ``except TypeError``, keeps
    catching what it caught before the package validated the input itself.
    """


_LABELS: contextvars.ContextVar[dict | None] = contextvars.ContextVar("pvtol_argument_labels", default=None)


def label(name: str) -> str:
    """How the caller spells the argument ``name``: the name itself in Python, the option on the
    command line ("t_final" is "--t-final" there; the CLI sets the spelling with `labels`).
    Messages say ``label(name)`` wherever they name an argument."""
    mapping = _LABELS.get()
    return mapping.get(name, name) if mapping else name


@contextlib.contextmanager
def labels(mapping: dict[str, str]):
    """Within this block, label(name) is mapping[name] where it has one."""
    token = _LABELS.set(dict(mapping))
    try:
        yield
    finally:
        _LABELS.reset(token)


#: longest echo of a received value in a message (longer ones are cut with "...")
MAX_SHOW = 120
_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = MAX_SHOW
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 8


def shorten(text: str, limit: int = MAX_SHOW) -> str:
    """text, cut to at most limit characters ("..." at the end when cut)."""
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _show(value) -> str:
    """A short, one-line picture of a received value, for a message."""
    if isinstance(value, (str, bytes, bytearray)):
        text = repr(value[:MAX_SHOW])
    elif isinstance(value, np.ndarray) and value.dtype.kind in "biufc":
        text = np.array2string(value, threshold=8, precision=6)
    else:
        try:
            text = _REPR.repr(value)
        except Exception:  # a hostile __repr__ must not hide the message
            text = f"<{type(value).__name__}>"
    return shorten(" ".join(text.split()))


def _kind(value) -> str | None:
    """Why value is not a real number (its kind, for the message), or None if it is one."""
    if isinstance(value, (str, bytes, bytearray)):
        return "a string"
    if isinstance(value, (bool, np.bool_)):
        return "a boolean"
    if isinstance(value, (complex, np.complexfloating)):
        return "a complex number"
    if isinstance(value, np.ndarray) and value.ndim:
        return f"an array of shape {value.shape}"
    return None


def _float(name: str, value) -> float:
    name = label(name)
    kind = _kind(value)
    if kind is not None:
        raise PvtolInputError(f"{name} must be a number, got {_show(value)} ({kind})")
    try:
        return float(value)
    except OverflowError:  # e.g. an integer beyond the float range
        raise PvtolInputError(f"{name} must be finite, got a number beyond the float range") from None
    except (TypeError, ValueError):
        raise PvtolInputError(f"{name} must be a number, got {_show(value)}") from None


def real_float(name: str, value) -> float:
    """A Python float that may be ±inf (a bound that is no bound) but not NaN."""
    name = label(name)
    out = _float(name, value)
    if math.isnan(out):
        raise PvtolInputError(f"{name} must be a number (±inf for none), got nan")
    return out


def finite_float(name: str, value, *, positive: bool = False, nonnegative: bool = False) -> float:
    """A finite Python float; optionally > 0 or >= 0. Strings, booleans, complex numbers and
    arrays are refused, not converted: "1e-3" is a typo waiting to happen in numerical code."""
    name = label(name)
    out = _float(name, value)
    if not math.isfinite(out):
        raise PvtolInputError(f"{name} must be finite, got {out}; pass a finite number")
    if positive and out <= 0:
        raise PvtolInputError(f"{name} must be > 0, got {out}")
    if nonnegative and out < 0:
        raise PvtolInputError(f"{name} must be >= 0, got {out}")
    return out


#: a multiple of pi as typed: pi, -pi/2, 3pi/4, 0.5*pi, 2*pi/3 (also with the letter π)
_PI_TEXT = re.compile(r"^([+-]?)(?:(\d+(?:\.\d*)?|\.\d+)\*?)?(?:pi|π)(?:/(\d+(?:\.\d*)?|\.\d+))?$", re.IGNORECASE)


def number_text(text: str) -> float:
    """A number as typed on the command line or in a spec: a decimal number (``-1.5``, ``1e-3``)
    or a multiple of pi (``pi``, ``-pi/2``, ``3pi/4``, ``0.5*pi``). The one parser every command
    uses; raises ValueError (the caller names the argument) for anything else, for a division
    by zero and for a value that is not finite."""
    t = str(text).strip()
    if not t.replace("π", "").isascii():  # float() reads other scripts' digits ("١" is 1)
        raise ValueError(f"{_show(text)} is not a number: write it with the digits 0-9 (ASCII)")
    m = _PI_TEXT.match(t)
    if m:
        sign, k, d = m.groups()
        if d is not None and float(d) == 0:
            raise ValueError(f"{_show(text)} divides by zero")
        v = (float(k) if k else 1.0) * math.pi / (float(d) if d else 1.0)
        v = -v if sign == "-" else v
    else:
        try:
            v = float(t)
        except ValueError:
            raise ValueError(
                f"{_show(text)} is not a number (a decimal number or a multiple of pi such as -pi/2)"
            ) from None
    if not math.isfinite(v):
        raise ValueError(f"{_show(text)} is not finite; give a finite number")
    return v


def whole_number(name: str, value, *, least: int = 0, most: int | None = None) -> int:
    """A Python int in [least, most]; floats (even 3.0), strings and booleans are refused."""
    name = label(name)
    want = "a positive whole number" if least == 1 else f"a whole number >= {least}"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise PvtolInputError(f"{name} must be {want}, got {_show(value)}")
    out = int(value)
    if out < least:
        raise PvtolInputError(f"{name} must be {want}, got {out}")
    if most is not None and out > most:
        raise PvtolInputError(f"{name} must be at most {most}, got {out}")
    return out


def float_array(name: str, value) -> np.ndarray:
    """A float64 array (a copy) of the numbers in value, ±inf and NaN included; strings,
    booleans and complex numbers are refused, not converted."""
    name = label(name)
    kind = "a string" if isinstance(value, (str, bytes, bytearray)) else None
    if kind is None:
        try:
            arr = np.asarray(value)
        except (TypeError, ValueError, OverflowError):  # ragged nesting, hostile objects
            arr = None
        if arr is None:
            kind = "not a rectangular array of numbers"
        elif arr.dtype.kind in "iuf":
            return np.array(arr, dtype=np.float64)
        elif (
            arr.dtype.kind == "O"
            and arr.size
            and all(_kind(v) is None and isinstance(v, (int, float, np.number)) for v in arr.flat)
        ):
            try:  # e.g. Python ints too large for int64
                return np.array(arr, dtype=np.float64)
            except OverflowError:
                raise PvtolInputError(f"{name} must be finite, got an integer beyond the float range") from None
        else:
            kind = {"b": "booleans", "c": "complex numbers", "U": "strings", "S": "strings"}.get(
                arr.dtype.kind, f"values of type {arr.dtype}"
            )
    raise PvtolInputError(f"{name} must be an array of numbers, got {_show(value)} ({kind})")


def finite_array(name: str, value, *, last: int | None = None, ndim: Iterable[int] | None = (1, 2)) -> np.ndarray:
    """A float64 array (a copy) of finite numbers whose last axis has length ``last``, with a
    number of dimensions in ``ndim`` (None: any)."""
    name = label(name)
    arr = float_array(name, value)
    if ndim is not None:
        ndim = tuple(ndim)
    if (ndim is not None and arr.ndim not in ndim) or (last is not None and (arr.ndim == 0 or arr.shape[-1] != last)):
        if last and ndim is None:
            want = f"have a last axis of length {last}"
        elif last:
            want = "have shape " + " or ".join(f"({int(last)},)" if d == 1 else f"(N, {int(last)})" for d in ndim)
        else:  # e.g. "be a number or a 1-dimensional array"
            want = "be " + " or ".join("a number" if d == 0 else f"a {d}-dimensional array" for d in ndim)
        raise PvtolInputError(f"{name} must {want}, got shape {arr.shape}")
    if arr.size and not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise PvtolInputError(f"{name} must be finite, got {arr[tuple(bad)]} at index {tuple(int(i) for i in bad)}")
    return arr


def items(name: str, value, count: int, form: str) -> tuple:
    """The ``count`` entries of a list, tuple or 1-D array (not a string, dict or set: their
    entries would be characters, keys, or in no order). ``form`` describes what is wanted,
    e.g. "a pair (a, b)"."""
    name = label(name)
    ok = isinstance(value, (list, tuple)) or (isinstance(value, np.ndarray) and value.ndim == 1)
    if not ok or len(value) != count:
        got = f"{len(value)} entries" if ok else _show(value)
        raise PvtolInputError(f"{name} must be {form}, got {got}")
    return tuple(value)


def choice(name: str, value, valid: Iterable[str]) -> str:
    """``value`` if it is one of ``valid``; a table with a ``resolve`` method (the integrators'
    METHODS) also maps its aliases and other spellings to the canonical name."""
    resolve = getattr(valid, "resolve", None)
    if resolve is not None:
        canonical = resolve(value)
        if canonical is None:
            raise PvtolInputError(f"unknown {name} {_show(value)}; valid: {valid.valid_text()}")
        return canonical
    valid = list(valid)
    if not isinstance(value, str) or value not in valid:
        raise PvtolInputError(f"unknown {name} {_show(value)}; valid: {', '.join(valid)}")
    return value


def no_extra_kwargs(func: str, kwargs: dict, valid: Iterable[str]) -> None:
    if kwargs:
        raise PvtolInputError(
            f"{func}() got unknown argument(s) {', '.join(sorted(kwargs))}; valid: {', '.join(sorted(valid))}"
        )


# ---------------------------------------------------------------- memory

#: the largest share of the machine's memory one request may ask for
MEMORY_SHARE = 0.5


def memory_limit() -> int:
    """Bytes one request may allocate: MEMORY_SHARE of the physical memory (or of a smaller
    cgroup limit, as in a container)."""
    total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    try:
        with open("/sys/fs/cgroup/memory.max", encoding="ascii") as fh:
            text = fh.read().strip()
        if text.isdigit():
            total = min(total, int(text))
    except OSError:
        pass
    return int(MEMORY_SHARE * total)


def _bytes(n: float) -> str:
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} bytes"


def check_memory(what: str, nbytes: float, fix: str) -> None:
    """Refuse, before allocating, a request whose arrays would need more than memory_limit()."""
    limit = memory_limit()
    if not nbytes <= limit:
        raise PvtolInputError(
            f"{what} would need {_bytes(nbytes)} of memory, more than {_bytes(limit)} (half of this machine's): {fix}"
        )


# ---------------------------------------------------------------- files and addresses


def file_path(name: str, value):
    """value as a pathlib.Path (a str or os.PathLike; not a number, not None)."""
    from pathlib import Path

    try:
        return Path(value)
    except TypeError:
        raise PvtolInputError(f"{label(name)} must be a file name (a str or a path), got {_show(value)}") from None


def regular_file(name: str, path, *, exists: bool) -> None:
    """path is (exists=True) or may become (exists=False: missing, or a regular file to replace)
    a regular file: not a folder, a FIFO or a device, which reading would hang on or writing
    would replace."""
    name = label(name)
    import stat

    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        if exists:
            raise PvtolInputError(f"{name}: no such file: {path}") from None
        return
    except (OSError, ValueError) as exc:  # ValueError: an embedded NUL byte
        why = getattr(exc, "strerror", None) or exc
        raise PvtolInputError(f"{name}: cannot use {_show(str(path))}: {why}") from None
    if stat.S_ISDIR(mode):
        raise PvtolInputError(f"{name}: {path} is a folder; give a file name")
    if not stat.S_ISREG(mode):
        raise PvtolInputError(f"{name}: {path} is not a regular file (a FIFO, socket or device); give a file name")


#: the protocols of a Dask scheduler address
SCHEDULER_PROTOCOLS = ("tcp", "tls", "inproc", "ucx", "ws", "wss")


def scheduler_address(name: str, value) -> str | None:
    """A Dask scheduler address of the form [PROTOCOL://]HOST:PORT (None: run locally), checked
    before any work is done: Dask itself finds a malformed one only when it connects."""
    name = label(name)
    if value is None:
        return None
    example = "e.g. tcp://127.0.0.1:8786"
    if not isinstance(value, str):
        raise PvtolInputError(f"{name} must be an address such as tcp://127.0.0.1:8786, got {_show(value)}")
    proto, sep, rest = value.partition("://")
    if not sep:
        proto, rest = "tcp", value
    if proto not in SCHEDULER_PROTOCOLS:
        raise PvtolInputError(
            f"{name}: unknown protocol {_show(proto)} in {_show(value)}; valid: "
            f"{', '.join(SCHEDULER_PROTOCOLS)} ({example})"
        )
    if proto == "inproc":
        ok = bool(rest) and rest.isprintable() and " " not in rest
    else:
        if rest.startswith("["):  # [IPv6]:PORT
            host, close, tail = rest[1:].partition("]")
            ok, port = bool(close) and tail.startswith(":"), tail[1:]
        else:
            host, _, port = rest.rpartition(":")
            ok = ":" not in host
        ok = (
            ok
            and 0 < len(host) <= 253
            and host.isascii()
            and all(c.isalnum() or c in "-._:%" for c in host)
            and port.isdigit()
            and port.isascii()
            and 1 <= int(port) <= 65535
        )
    if not ok:
        raise PvtolInputError(
            f"{name}: {_show(value)} is not a scheduler address; write "
            f"[PROTOCOL://]HOST:PORT with a port in 1 ... 65535 ({example})"
        )
    return value
