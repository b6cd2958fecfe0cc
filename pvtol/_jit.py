"""Compiled code: numba's ``njit`` with pvtol's own on-disk cache, compiled only when needed.

Two rules, and why:

- **Nothing compiles at import.** `jit` never compiles eagerly, even when given a
  signature: the signature is applied on first use (`compiled`, or numba's own call-time
  compilation). ``pvtol --version``, ``pvtol --help`` and ``import pvtol`` compile nothing.
- **The cache lives outside the installed package**, in a per-user folder
  (`cache_root`; the environment variable ``PVTOL_CACHE_DIR`` overrides it). numba's
  default writes ``__pycache__/*.nbi|*.nbc`` next to the sources; pip does not know those files,
  so an uninstall left ``site-packages/pvtol/`` behind as a namespace package that shadowed a
  later editable install. Inside the root, one folder per (Python, numba, pvtol source) —
  the source counted as a hash of every ``.py`` file of the package, so editing any module
  invalidates every compiled function (numba's own cache misses changes in a callee's file),
  and a regular and an editable install of the same source share one cache.

When no cache can be written (the folder cannot be created, is not writable, or the disk is
full) pvtol says so once on stderr and compiles in memory. A damaged cache file (truncated,
emptied, another file's contents, or not a regular file: a FIFO, a device, a symbolic link) is a
miss: the function compiles again, one line on stderr says so once per process, and the new file
replaces the damaged one (a symbolic link is replaced, never followed). No special file is opened
for reading, so none can block a process; every file is written to a temporary name in the same
folder and renamed into place, so no process reads another's half-written file.
This module relies on numba's caching classes (``numba.core.caching``), which are internal:
if they move, caching is off (and said once) rather than anything failing.
"""

from __future__ import annotations

import functools
import hashlib
import os
import pickle
import stat
import sys
import types
from pathlib import Path

import numba
from numba.core import caching as _caching
from numba.core.registry import CPUDispatcher

from ._interrupt import watched

#: environment variable naming the cache root
ENV = "PVTOL_CACHE_DIR"
PACKAGE_DIR = Path(__file__).resolve().parent

#: every dispatcher made by `jit`, in creation order (see `n_compiled`)
DISPATCHERS: list = []
_said: set[str] = set()


def default_cache_root() -> Path:
    """The per-user cache folder of the platform, ``pvtol`` inside it."""
    if sys.platform == "win32":
        base = Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
    elif sys.platform == "darwin":
        base = Path.home() / "Library" / "Caches"
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "pvtol"


def cache_root() -> Path:
    """``$PVTOL_CACHE_DIR`` if set (and not empty), else `default_cache_root`."""
    value = os.environ.get(ENV, "")
    return Path(value).expanduser() if value else default_cache_root()


@functools.cache
def source_hash() -> str:
    """A hash of the package's Python sources (relative path and bytes of every ``.py``)."""
    h = hashlib.sha256()
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        h.update(path.relative_to(PACKAGE_DIR).as_posix().encode() + b"\0")
        h.update(path.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def cache_dir() -> Path:
    """Where this interpreter, numba and pvtol source keep their compiled code."""
    tag = f"py{sys.version_info[0]}{sys.version_info[1]}-numba{numba.__version__}-{source_hash()}"
    return cache_root() / tag


def say_once(key: str, message: str) -> None:
    """One line on stderr, at most once per process for each key."""
    if key not in _said:
        _said.add(key)
        print(f"pvtol: {message}", file=sys.stderr, flush=True)


def _no_cache(reason) -> None:
    say_once(
        "cache",
        f"cannot use the compiled-code cache in {cache_dir()} ({reason}); compiling in memory, so "
        f"every new process compiles again (about 30 s). Set {ENV} to a writable folder to keep it.",
    )


def _damaged(path, reason) -> None:
    say_once(
        "damaged",
        f"a compiled-code cache file is damaged ({path}: {reason}); compiling again and replacing it "
        f"(`pvtol cache --clear` empties the cache)",
    )


class _Damaged(Exception):
    """A cache file that exists but is not what pvtol wrote there."""


_READ_FLAGS = os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0)


def _read_regular(path: str) -> bytes:
    """The bytes of the regular file ``path``; FileNotFoundError when there is none, `_Damaged` when
    it is something else (a symbolic link, FIFO, device, socket or folder), which is never opened
    (lstat first; then opened without following a link and without blocking, and checked again)."""
    if not stat.S_ISREG(os.lstat(path).st_mode):
        raise _Damaged("not a regular file")
    try:
        fd = os.open(path, _READ_FLAGS)
    except FileNotFoundError:
        raise
    except OSError as exc:  # e.g. ELOOP: it became a symbolic link meanwhile
        raise _Damaged(exc.strerror or exc) from exc
    with os.fdopen(fd, "rb") as f:
        if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
            raise _Damaged("not a regular file")
        return f.read()


class _CacheFile(_caching.IndexDataCacheFile):
    """numba's index and data files, read as a cache: a damaged file is a miss (said once).

    The index holds (numba version, (source stamp, index file name, {key: data file name})); a data
    file holds (key, compile data), so a file swapped with another function's or signature's is
    found out. A data file is named by a hash of its key, so two processes saving different
    signatures of one function at once never write the same data file."""

    def __init__(self, cache_path, filename_base, source_stamp):
        super().__init__(cache_path, filename_base, source_stamp)
        self._filename_base = filename_base

    def save(self, key, data):
        overloads = self._load_index()
        name = f"{self._filename_base}.{hashlib.sha256(repr(key).encode()).hexdigest()[:16]}.nbc"
        self._save_data(name, (key, data))  # the data first: an index never names a missing file
        if overloads.get(key) != name:
            overloads[key] = name
            self._save_index(overloads)

    def load(self, key):
        name = self._load_index().get(key)
        if not isinstance(name, str) or os.path.basename(name) != name:
            return None
        path = self._data_path(name)
        try:
            stored_key, data = pickle.loads(_read_regular(path))
            if stored_key != key:
                raise _Damaged("it holds another function's or signature's code")
        except FileNotFoundError:  # removed meanwhile (pvtol cache --clear): a plain miss
            return None
        except Exception as exc:  # truncated, emptied, another file's bytes, not a regular file
            _damaged(path, exc.args[0] if isinstance(exc, _Damaged) else f"unreadable, {type(exc).__name__}")
            return None
        return data

    def _load_index(self):
        """The index's {key: data file name}; empty when there is none or it is damaged."""
        try:
            raw = _read_regular(self._index_path)
        except FileNotFoundError:
            return {}
        except (_Damaged, OSError) as exc:
            _damaged(self._index_path, exc.args[0] if isinstance(exc, _Damaged) else exc)
            return {}
        try:
            version, (stamp, name, overloads) = pickle.loads(raw)
            if (version, stamp, name) != (self._version, self._source_stamp, self._index_name):
                raise _Damaged("it belongs to another function or version")
            if not isinstance(overloads, dict):
                raise _Damaged("no table of signatures")
        except Exception as exc:
            _damaged(
                self._index_path, exc.args[0] if isinstance(exc, _Damaged) else f"unreadable, {type(exc).__name__}"
            )
            return {}
        return overloads

    def _save_index(self, overloads):
        data = self._dump((self._version, (self._source_stamp, self._index_name, overloads)))
        with self._open_for_write(self._index_path) as f:
            f.write(data)


class _Locator(_caching._CacheLocator):
    """numba cache locator: pvtol's cache folder, one subfolder per package folder."""

    def __init__(self, py_func, py_file):
        self._lineno = py_func.__code__.co_firstlineno
        folder = Path(py_file).resolve().parent
        try:
            sub = folder.relative_to(PACKAGE_DIR).as_posix() or "."
        except ValueError:  # not a pvtol module: keep its folders apart
            sub = "_other/" + hashlib.sha1(str(folder).encode()).hexdigest()[:16]
        self._path = str(cache_dir() / sub)

    def get_cache_path(self):
        return self._path

    def get_source_stamp(self):
        return source_hash()

    def get_disambiguator(self):
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func, py_file):
        self = cls(py_func, py_file)
        self.ensure_cache_path()  # OSError when the folder cannot be made or written
        return self


class _Impl(_caching.CompileResultCacheImpl):
    _locator_classes = [_Locator]

    def check_cachable(self, cres):
        """Whether a compile result can be cached; False, silently, for one that cannot (e.g. a
        generic function's copy specialized for dispatcher arguments, which has dynamic globals:
        the cached caller holds that code, see pvtol.integrators.lanes)."""
        return not (cres.library.has_dynamic_globals or any(not x.can_cache for x in cres.lifted))


class _FunctionCache(_caching.FunctionCache):
    _impl_class = _Impl

    def __init__(self, py_func):
        super().__init__(py_func)
        self._cache_file = _CacheFile(self._cache_path, self._impl.filename_base, self._impl.locator.get_source_stamp())


class _LazyCache(_caching._Cache):
    """A function's cache, opened on first use (so import touches no folder), degrading to no
    cache with one line on stderr when it cannot be written, and to a miss when a file is bad."""

    def __init__(self, py_func):
        self._py_func = py_func
        self._cache = None

    def _open(self):
        if self._cache is None:
            try:
                self._cache = _FunctionCache(self._py_func)
            except (OSError, RuntimeError) as exc:  # RuntimeError: numba found no locator
                _no_cache(exc)
                self._cache = _caching.NullCache()
        return self._cache

    @property
    def cache_path(self):
        return self._open().cache_path

    def load_overload(self, sig, target_context):
        try:
            return self._open().load_overload(sig, target_context)
        except Exception as exc:  # a cache file that unpickled but does not rebuild: compile instead
            _damaged(f"in {self.cache_path}", type(exc).__name__)
            return None

    def save_overload(self, sig, data):
        try:
            self._open().save_overload(sig, data)
        except OSError as exc:  # full disk, folder removed meanwhile: the compiled code stays in memory
            _no_cache(exc)

    def enable(self):
        self._open().enable()

    def disable(self):
        self._open().disable()

    def flush(self):
        self._open().flush()


def jit(signature=None, **options):
    """``numba.njit(**options)`` with pvtol's cache; ``signature`` is recorded, not compiled.

    Use ``@jit(SIG, error_model="numpy")`` or ``@jit(inline="always", ...)``; compile a recorded
    signature with `compiled`. ``cache`` is always on and not an option here.
    """
    if "cache" in options:
        raise TypeError("pvtol._jit.jit caches always; drop the cache option")

    def wrap(func):
        disp = numba.njit(**options)(func)
        try:
            disp._cache = _LazyCache(disp.py_func)
        except (AttributeError, TypeError) as exc:  # numba's internals moved: no disk cache
            _no_cache(exc)
        disp.pvtol_signature = signature
        DISPATCHERS.append(disp)
        return disp

    return wrap


def inline_source(func, impl=None):
    """Make the plain Python function ``func`` one that compiled code inlines: called from
    Python it stays plain Python (NumPy arrays, complex numbers, sympy symbols: what its
    arithmetic accepts); called from a compiled function, numba takes ``impl`` (default: func
    itself, the same source) as its implementation and inlines it into the caller's IR
    (``numba.extending.overload(..., inline="always")``), so a caller's lane loop sees straight-line
    arithmetic. func's parameters must have no defaults. Returns func (usable as a decorator).

    Why not a `jit` dispatcher: a compiled function's ``.py_func`` run on arrays would call
    it compiled (and compile an array version on first use), not as NumPy; the analyses,
    tests and benchmarks run the laws' and the field's ``.py_func`` as their NumPy source."""
    from numba.extending import overload

    if func.__defaults__:
        raise TypeError(f"inline_source: {func.__name__} has default values; give every parameter without one")
    names = func.__code__.co_varnames[: func.__code__.co_argcount]
    scope: dict = {"impl": func if impl is None else impl}
    exec(f"def typer({', '.join(names)}):\n    return impl", scope)  # the typer takes func's parameters
    overload(func, inline="always")(scope["typer"])
    return func


def compiled(disp, signature=None):
    """The compile result of ``disp`` for ``signature`` (default: the one given to `jit`),
    compiling it (or loading it from the cache) on first use."""
    sig = signature if signature is not None else disp.pvtol_signature
    if sig is None:
        raise TypeError(f"{disp.py_func.__name__} has no recorded signature; pass one")
    if tuple(sig.args) in disp.overloads:
        return disp.overloads[tuple(sig.args)]
    with watched():
        return disp.get_compile_result(sig)


def with_callees(disp, replace, **bind):
    """A copy of the Python function the compiled function ``disp`` was made from (the same code,
    with a copy of its module's globals) in which each compiled function it calls by a global name
    (other than itself) is ``replace(that function)``, and each name in ``bind`` is bound to its
    value (e.g. ``np`` to a stand-in); the module itself is left as it is."""
    f = disp.py_func
    glob = {**f.__globals__, **bind}
    for name in f.__code__.co_names:
        value = glob.get(name)
        if isinstance(value, CPUDispatcher) and value is not disp:
            glob[name] = replace(value)
    copy = types.FunctionType(f.__code__, glob, f.__name__, f.__defaults__, f.__closure__)
    copy.__qualname__, copy.__module__, copy.__doc__ = f.__qualname__, f.__module__, f.__doc__
    return copy


def numpy_version(disp, _memo={}):  # noqa: B006 - the memo is shared by the calls on purpose
    """The compiled function ``disp`` as plain Python: its source function with every compiled
    function it calls replaced by that function's own numpy_version, so that it runs on NumPy
    arrays (or complex numbers for a complex-step derivative) and compiles nothing.

    ``disp.py_func`` alone would still call the compiled helpers, and numba would then compile an
    array version of each on first use (tens of seconds with an empty cache for the controllers'
    ``terms`` on a grid of states); this version compiles nothing."""
    key = id(disp)
    if key not in _memo:
        _memo[key] = with_callees(disp, numpy_version)
    return _memo[key]


def num_threads() -> int:
    """The threads a batch runs on: numba's number of threads for parallel code in the calling
    thread, what ``numba.get_num_threads()`` gives there and the scalar kernel's ``prange`` uses
    (``numba.set_num_threads`` lowers it; ``NUMBA_NUM_THREADS``, default the cores, is the most).
    Until numba's threading layer has started (set_num_threads starts it), that is
    NUMBA_NUM_THREADS, read without starting the layer: starting it takes a noticeable time, and the
    lane batch and the memory check do not need it. (Whether it has started is numba's private
    flag ``parallel._is_initialized``; without it, get_num_threads is called.)"""
    from numba.np.ufunc import parallel

    if getattr(parallel, "_is_initialized", True):
        return numba.get_num_threads()
    return numba.config.NUMBA_NUM_THREADS


def n_compiled() -> int:
    """How many compiled versions pvtol's functions have in this process (0 right after import)."""
    return sum(len(d.overloads) for d in DISPATCHERS)


def _is_cache_folder(path: Path) -> bool:
    """A folder `cache_dir` made: py<XY>-numba<version>-<16 hex digits>."""
    name = path.name
    head, _, digest = name.rpartition("-")
    return (
        path.is_dir()
        and not path.is_symlink()
        and name.startswith("py")
        and "-numba" in head
        and len(digest) == 16
        and all(c in "0123456789abcdef" for c in digest)
    )


def cache_info() -> dict:
    """Where the cache is and what it holds: {"root", "current", "folders", "files", "bytes"}."""
    root = cache_root()
    folders = sorted(p for p in root.iterdir() if _is_cache_folder(p)) if root.is_dir() else []
    files = [f for p in folders for f in p.rglob("*") if f.is_file()]
    return {
        "root": str(root),
        "current": str(cache_dir()),
        "folders": [p.name for p in folders],
        "files": len(files),
        "bytes": sum(f.stat().st_size for f in files),
    }


def clear_cache() -> int:
    """Delete every folder of compiled code under `cache_root` (nothing else there is
    touched, so a PVTOL_CACHE_DIR shared with other files is safe); returns how many."""
    import shutil

    root = cache_root()
    folders = [p for p in root.iterdir() if _is_cache_folder(p)] if root.is_dir() else []
    for p in folders:
        shutil.rmtree(p)
    return len(folders)
