"""A results folder: who owns it, what run it holds, and chunks that are verified before use.

Three promises, each kept here and tested in ``tests/test_store.py`` and ``tests/test_faults.py``:

- **One owner.** `owned_folder` holds an exclusive lock on ``<folder>/.pvtol-lock`` (an
  OS file lock: it ends with the process, so a killed run leaves no stale lock; the file is
  removed when the run ends) for the whole run. A second run on the folder, in this process or
  another, is refused with a message naming the owner (process, host, start time, command). A
  run that fails before writing anything removes the folder it created, so bad input leaves no folder behind.
- **No link followed.** The lock, the manifest, the journal and the chunks are opened by `open_own`:
  never through a symbolic link, never a FIFO, socket or device (refused, naming the file).
- **One run per folder.** ``chunks/manifest.json`` fingerprints the settings; resuming with
  other settings, or starting afresh over an earlier run, is refused.
- **No chunk used unverified.** Each chunk is written atomically, carries its own index and the
  run's fingerprint, and is recorded in ``chunks/journal.jsonl`` (one JSON line: index, SHA-256,
  rows, the name, dtype and shape of every array). On resume a chunk is used only if the journal
  records it, its bytes hash to the recorded value, it loads without pickles, it names this
  chunk and this run, its arrays have the recorded keys, dtypes and shapes (the same for every
  chunk, the expected number of rows) and their values lie in their domains (status and outcome
  codes, counts, the job's own row numbers). Anything else is named in a
  `ResultsFolderWarning`, deleted and computed again. Fresh results (from this process
  or from Dask workers) pass the same structural checks before they are saved.
"""

from __future__ import annotations

import contextlib
import datetime
import errno
import hashlib
import io
import json
import math
import os
import shutil
import socket
import stat
import sys
import threading
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .._validate import PvtolInputError
from ..integrators import Status
from ..simulation import atomic_write
from ._stream import npz_bytes

LOCK = ".pvtol-lock"
CHUNKS = "chunks"
MANIFEST = "manifest.json"
JOURNAL = "journal.jsonl"
#: the manifest's format; a folder of another format is refused (its chunks cannot be verified)
FORMAT = 2
#: arrays every chunk file carries about itself
_INDEX, _RUN = "__chunk_index__", "__run__"
#: value domains of the arrays that have one, by name: codes, counts, fractions
_CODES = {"status": {int(s) for s in Status}, "outcome": {0, 1, 2, 3}, "example_outcome": {0, 1, 2, 3}}
_COUNTS = ("n_steps", "value_index", "row")
_FRACTIONS = ("converged_fraction", "roa_converged_fraction")


class ResultsFolderWarning(UserWarning):
    """A chunk of a results folder failed verification: it was discarded and is computed again."""


# ---------------------------------------------------------------- ownership

_held: dict[str, tuple[int, str]] = {}  # folder (resolved) -> (thread that holds it, what names it)
_held_lock = threading.Lock()


def _owner_text(fd: int) -> str:
    """Who holds the lock, from the lock file (re-read for a moment: the owner writes it just
    after taking the lock)."""
    for _ in range(50):
        try:
            os.lseek(fd, 0, os.SEEK_SET)
            info = json.loads(os.read(fd, 4096).decode("utf-8"))
            cmd = info.get("command", "")
            cmd = cmd if len(cmd) <= 80 else cmd[:77] + "..."
            return f"process {info['pid']} on {info['host']}, started {info['started']} ({cmd})"
        except (ValueError, KeyError, TypeError, AttributeError, OSError):
            time.sleep(0.01)
    return "another process"


def _try_lock(fd: int) -> bool:
    if os.name == "nt":  # pragma: no cover - not exercised on this project's machines
        import msvcrt

        os.lseek(fd, 1 << 20, os.SEEK_SET)  # lock a byte past the owner text, which stays readable
        try:
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
            return True
        except OSError:
            return False
    import fcntl

    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return True
    except BlockingIOError:
        return False


#: open flags for pvtol's own files of a results folder: never through a symbolic link, and never
#: waiting on a FIFO (the opened file is then checked to be regular)
_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0)


def _refuse_special(path: Path, what: str, mode: int | None) -> None:
    """PvtolInputError if ``mode`` (None: a symbolic link) is not a regular file's."""
    if mode is None or stat.S_ISLNK(mode):
        raise PvtolInputError(
            f"{what}: {path} is a symbolic link where pvtol writes its own file (it follows no link there); "
            f"remove the link or choose another {what}"
        )
    if not stat.S_ISREG(mode):
        raise PvtolInputError(
            f"{what}: {path} is not a regular file (a folder, FIFO, socket or device) where pvtol writes its "
            f"own file; remove it or choose another {what}"
        )


def open_own(path, flags: int, *, what: str = "folder") -> int:
    """A file descriptor of one of pvtol's own files in a results folder, never a link or a special file.

    The file is opened without following a symbolic link and without waiting (a FIFO), then checked
    to be a regular file.

    Parameters
    ----------
    path : path-like
        The file (the lock, the manifest, the journal, a chunk).
    flags : int
        The ``os.open`` flags (``os.O_CREAT`` makes a missing file, mode 0o644 before the umask).
    what : str
        What names the folder in messages (``--out`` on the command line).

    Returns
    -------
    int
        The open file descriptor.

    Raises
    ------
    PvtolInputError
        If the path is a symbolic link or not a regular file, or cannot be opened (naming the file,
        the reason and ``what``).
    FileNotFoundError
        If the file is missing and ``flags`` do not create it.
    """
    path = Path(path)
    try:
        _refuse_special(path, what, os.lstat(path).st_mode)
    except FileNotFoundError:
        if not flags & os.O_CREAT:
            raise
    try:
        fd = os.open(path, flags | _NOFOLLOW, 0o644)
    except FileNotFoundError:
        raise
    except OSError as exc:
        if exc.errno == errno.ELOOP:  # a link made since the check
            _refuse_special(path, what, None)
        if exc.errno == errno.ENXIO:  # a FIFO without reader, opened for writing
            _refuse_special(path, what, stat.S_IFIFO)
        raise PvtolInputError(f"{what}: cannot open {path} ({exc.strerror}); choose a writable {what}") from None
    try:
        _refuse_special(path, what, os.fstat(fd).st_mode)
    except BaseException:
        os.close(fd)
        raise
    return fd


def read_own(path, *, what: str = "folder") -> bytes:
    """The bytes of one of pvtol's own files in a results folder (see `open_own`).

    Parameters
    ----------
    path : path-like
        The file.
    what : str
        What names the folder in messages.

    Returns
    -------
    bytes
        The file's content.

    Raises
    ------
    PvtolInputError
        If the path is a symbolic link or not a regular file.
    FileNotFoundError
        If the file is missing.
    """
    with os.fdopen(open_own(path, os.O_RDONLY, what=what), "rb") as fh:
        return fh.read()


def _make_folder(path: Path, what: str) -> bool:
    """Create the folder if missing (its parent must exist); whether it was created."""
    if path.exists() or path.is_symlink():
        if not path.is_dir():
            raise PvtolInputError(f"{what}: {path} exists and is not a folder; give a folder name")
        return False
    if not path.parent.is_dir():
        raise PvtolInputError(f"{what}: folder {path.parent} does not exist; create it first")
    try:
        path.mkdir()
    except FileExistsError:  # made by a run that started at the same instant
        return False
    return True


def _acquire(path: Path, what: str) -> int:
    """An fd holding the lock of ``path`` (a folder); PvtolInputError naming the owner if taken."""
    lock = path / LOCK
    for _ in range(100):
        try:
            fd = open_own(lock, os.O_RDWR | os.O_CREAT, what=what)
        except FileNotFoundError as exc:
            raise PvtolInputError(
                f"{what}: cannot write in {path} ({exc.strerror}); choose a writable folder"
            ) from None
        if not _try_lock(fd):
            owner = _owner_text(fd)
            os.close(fd)
            raise PvtolInputError(
                f"{what}: {path} is in use by {owner}; wait until it finishes, or choose another {what}"
            )
        try:
            same = os.lstat(lock).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:  # not a lock file its previous owner removed while we opened it
            return fd
        os.close(fd)
    raise PvtolInputError(f"{what}: could not take the lock of {path}; try again")


@contextlib.contextmanager
def owned_folder(folder, *, what: str = "folder"):
    """Own ``folder`` (created if missing) for the body: see the module's docstring.

    Nesting in the same thread is allowed (the command line owns the folder its analysis writes
    chunks into).

    Parameters
    ----------
    folder : path-like
        The folder; its parent must exist.
    what : str
        What names the folder in messages (``--out`` on the command line).

    Yields
    ------
    pathlib.Path
        The folder.

    Raises
    ------
    PvtolInputError
        If the name is empty, the folder cannot be made, or another run (in this process or another)
        owns it.
    """
    if str(folder) == "":
        raise PvtolInputError(f"{what}: empty folder name; give a folder")
    path = Path(folder)
    key = str(path.resolve())
    with _held_lock:
        holder = _held.get(key, (None,))[0]
    if holder == threading.get_ident():
        yield path
        return
    if holder is not None:
        raise PvtolInputError(f"{what}: {path} is in use by another run in this process; choose another {what}")
    created = _make_folder(path, what)
    fd = _acquire(path, what)
    finished = False
    try:
        info = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "started": datetime.datetime.now().isoformat(timespec="seconds"),
            "command": " ".join(sys.argv),
        }
        text = json.dumps(info).encode("utf-8")
        os.lseek(fd, 0, os.SEEK_SET)
        os.write(fd, text)
        os.ftruncate(fd, len(text))
        with _held_lock:
            _held[key] = (threading.get_ident(), what)
        yield path
        finished = True
    finally:
        with _held_lock:
            _held.pop(key, None)
        with contextlib.suppress(OSError):
            (path / LOCK).unlink()  # while still holding it: see _acquire
        os.close(fd)  # releases the lock
        if not finished and created:
            with contextlib.suppress(OSError):
                path.rmdir()  # only if the run wrote nothing into it


def folder_label(folder, default: str = "folder") -> str:
    """What names ``folder`` in messages: as its owner in this thread named it (``--out``), else ``default``.

    Parameters
    ----------
    folder : path-like
        The folder.
    default : str
        The name if no run of this thread owns the folder.

    Returns
    -------
    str
        The name.
    """
    with _held_lock:
        holder, what = _held.get(str(Path(folder).resolve()), (None, default))
    return what if holder == threading.get_ident() else default


# ---------------------------------------------------------------- the run's chunks


def fingerprint(settings: dict) -> str:
    """A short hash of a run's settings: runs with equal settings have equal fingerprints.

    Parameters
    ----------
    settings : dict
        The run's settings, as JSON with sorted keys (a value JSON cannot hold: its ``str``).

    Returns
    -------
    str
        16 hexadecimal digits of the settings' SHA-256.
    """
    return hashlib.sha256(json.dumps(settings, sort_keys=True, default=str).encode()).hexdigest()[:16]


def chunk_path(folder: Path, i: int) -> Path:
    """The file of chunk i in a results folder.

    Parameters
    ----------
    folder : pathlib.Path
        The results folder.
    i : int
        The chunk's index.

    Returns
    -------
    pathlib.Path
        ``<folder>/chunks/chunk_<i, six digits>.npz``.
    """
    return folder / CHUNKS / f"chunk_{i:06d}.npz"


def _layout(arrays: dict) -> dict[str, list]:
    return {k: [str(a.dtype), list(a.shape)] for k, a in arrays.items()}


def check_arrays(
    arrays: dict, *, rows: int | None, schema: dict | None, check: Callable[[dict], str | None] | None = None
) -> str | None:
    """Why ``arrays`` cannot be a chunk of this run (None if it can).

    Parameters
    ----------
    arrays : dict
        The chunk's arrays by name.
    rows : int or None
        The expected length of every array's first axis (None: only equal among them).
    schema : dict or None
        {key: [dtype, shape tail]} every chunk of the run shares (None: not known yet).
    check : callable, optional
        The analysis' own test of the job's identity columns: ``check(arrays)``, the reason or None.

    Returns
    -------
    str or None
        The first reason found, or None.
    """
    if not arrays:
        return "it holds no arrays"
    lengths = set()
    for k, a in arrays.items():
        if not isinstance(a, np.ndarray) or a.ndim == 0:
            return f"array {k!r} is not an array with a row axis"
        if a.dtype.kind not in "biuf":
            return f"array {k!r} has dtype {a.dtype}, not numbers"
        lengths.add(a.shape[0])
    if len(lengths) != 1:
        return f"its arrays have different numbers of rows ({sorted(lengths)})"
    n = lengths.pop()
    if rows is not None and n != rows:
        return f"it has {n} rows where its job has {rows}"
    if schema is not None:
        if set(arrays) != set(schema):
            missing, extra = sorted(set(schema) - set(arrays)), sorted(set(arrays) - set(schema))
            return f"its arrays differ from the run's (missing {missing or 'none'}, unexpected {extra or 'none'})"
        for k, (dtype, tail) in schema.items():
            a = arrays[k]
            if str(a.dtype) != dtype or list(a.shape[1:]) != list(tail):
                return f"array {k!r} is {a.dtype} {list(a.shape[1:])} per row where the run has {dtype} {tail}"
    for k, codes in _CODES.items():
        if k in arrays and arrays[k].size:
            a = arrays[k]
            if a.dtype.kind == "f" and not np.all(np.isfinite(a) & (a == np.round(a))):
                return f"array {k!r} holds values that are not whole codes"
            bad = np.setdiff1d(np.unique(a.astype(np.int64)), sorted(codes))
            if bad.size:
                return f"array {k!r} holds unknown codes {bad[:5].tolist()} (valid: {sorted(codes)})"
    for k in _COUNTS:
        if k in arrays and arrays[k].size and (arrays[k].dtype.kind not in "iu" or arrays[k].min() < 0):
            return f"array {k!r} must hold whole numbers >= 0"
    for k in _FRACTIONS:
        if k in arrays and np.any((arrays[k] < 0) | (arrays[k] > 1)):  # NaN (nothing to count) passes
            return f"array {k!r} holds values outside [0, 1]"
    return check(arrays) if check is not None else None


class ChunkStore:
    """The chunks of one run in ``<folder>/chunks`` (see the module's docstring).

    Parameters
    ----------
    folder : pathlib.Path
        The results folder.
    settings : dict
        The run's JSON-able settings, fingerprinted in the manifest.
    n_jobs : int
        The number of chunks of the run.
    resume : bool
        Continue the run the folder holds (with the same settings).
    what : str
        What names the folder in messages.
    analysis : str, optional
        Which analysis writes the chunks (recorded in the manifest, not part of the fingerprint).

    Raises
    ------
    PvtolInputError
        If the folder's manifest is unreadable, or the folder holds a run and ``resume`` is false,
        or that run was written in another format or with other settings.
    """

    def __init__(
        self,
        folder: Path,
        settings: dict,
        n_jobs: int,
        *,
        resume: bool,
        what: str = "folder",
        analysis: str | None = None,
    ):
        self.folder = Path(folder)
        self.dir = self.folder / CHUNKS
        self.run = fingerprint(settings)
        self.n_jobs = n_jobs
        self.schema: dict | None = None
        manifest = self.dir / MANIFEST
        # "analysis": which analysis wrote the chunks (read by --overwrite; not part of the fingerprint,
        # so a manifest without it still resumes)
        want = {"format": FORMAT, "fingerprint": self.run, "n_jobs": n_jobs, "analysis": analysis, "settings": settings}
        self.what = what
        self.saved = 0
        self._made: list[Path] = []  # what this run made (removed again if it fails before saving a chunk)
        if self.dir.is_symlink() or (self.dir.exists() and not self.dir.is_dir()):
            raise PvtolInputError(
                f"{what}: {self.dir} is {'a symbolic link' if self.dir.is_symlink() else 'not a folder'} where "
                f"pvtol keeps its chunks (it follows no link there); remove it or choose another {what}"
            )
        if manifest.exists() or manifest.is_symlink():
            try:
                have = json.loads(read_own(manifest, what=what).decode("utf-8"))
                if not isinstance(have, dict):
                    raise ValueError("not a JSON object")
            except PvtolInputError:
                raise
            except (OSError, ValueError) as exc:
                raise PvtolInputError(
                    f"{what}: {manifest} is unreadable ({exc}): this folder's run cannot be "
                    f"continued; delete {self.folder} or choose another {what}"
                ) from None
            if not resume:
                raise PvtolInputError(
                    f"{what}: {self.folder} holds chunks of an earlier run: pass --resume "
                    f"(resume=True) to continue it, --overwrite to replace it, or choose another "
                    f"{what}"
                )
            if have.get("format") != FORMAT:
                raise PvtolInputError(
                    f"{what}: {self.folder} was written by another version of pvtol (format "
                    f"{have.get('format', 1)}, this one writes {FORMAT}); its chunks cannot be "
                    f"verified: delete the folder or choose another {what}"
                )
            if have.get("fingerprint") != self.run or have.get("n_jobs") != n_jobs:
                raise PvtolInputError(
                    f"{what}: {self.folder} holds chunks of a run with other settings; resume "
                    f"only with the same settings, or choose another {what}"
                )
        else:
            if not self.dir.exists():
                self.dir.mkdir()
                self._made.append(self.dir)
            try:
                write_json(manifest, want)
            except BaseException:
                self.discard_if_unused()  # the chunks folder made just now
                raise
            self._made.insert(0, manifest)

    def discard_if_unused(self) -> None:
        """Remove what this run made (the manifest, the chunks folder) if it saved no chunk.

        A run that fails or is refused before its first chunk so leaves the folder as it found it.
        """
        if self.saved:
            return
        for path in self._made:
            with contextlib.suppress(OSError):
                if path.is_dir() and not path.is_symlink():
                    path.rmdir()  # only if empty
                else:
                    path.unlink()
        self._made = []

    def _journal(self) -> dict[int, dict]:
        """The journal's last valid record per chunk index (unreadable lines are ignored: their
        chunks count as unrecorded)."""
        out: dict[int, dict] = {}
        try:
            text = read_own(self.dir / JOURNAL, what=self.what).decode("utf-8", errors="replace")
        except FileNotFoundError:
            return out
        for line in text.splitlines():
            try:
                rec = json.loads(line)
                i = rec["index"]
                if (
                    isinstance(i, int)
                    and 0 <= i < self.n_jobs
                    and isinstance(rec["sha256"], str)
                    and isinstance(rec["arrays"], dict)
                ):
                    out[i] = rec
            except (ValueError, KeyError, TypeError):
                continue
        return out

    def load_verified(
        self,
        rows: Callable[[int], int | None],
        check: Callable[[int, dict], str | None],
        keep: Callable[[int, dict], None] | None = None,
    ):
        """{index: arrays} of every saved chunk that passes verification.

        Bad ones are named in a `ResultsFolderWarning` and deleted.

        Parameters
        ----------
        rows : callable
            ``rows(i)``: the expected number of rows of chunk i (None: not known).
        check : callable
            ``check(i, arrays)``: why arrays cannot be chunk i (None if they can).
        keep : callable, optional
            ``keep(i, arrays)``: given, each good chunk goes to it instead and the dict maps its index to
            None (one chunk in memory at a time).

        Returns
        -------
        dict
            Chunk index → arrays (or None with ``keep``), for the good chunks.
        """
        journal = self._journal()
        on_disk = {int(p.name[6:12]) for p in self.dir.glob("chunk_??????.npz") if p.name[6:12].isdigit()}
        good: dict[int, dict] = {}
        for i in sorted((on_disk | set(journal)) - {j for j in on_disk if j >= self.n_jobs}):
            arrays, why = self._read(i, journal.get(i), rows(i), lambda a, i=i: check(i, a))
            if why is None:
                self.schema = self.schema or _layout_tail(arrays)
                if keep is None:
                    good[i] = arrays
                else:
                    keep(i, arrays)
                    good[i] = None
                continue
            path = chunk_path(self.folder, i)
            warnings.warn(
                ResultsFolderWarning(f"chunk {i} ({path}) {why}: discarded, computing it again"), stacklevel=3
            )
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path)
            elif path.exists() or path.is_symlink():
                path.unlink()
        return good

    def _read(self, i: int, rec: dict | None, rows: int | None, check) -> tuple[dict | None, str | None]:
        path = chunk_path(self.folder, i)
        if rec is None:
            return None, "is not recorded in the journal (the run stopped while saving it)"
        if not path.is_file() or path.is_symlink():
            return None, "is missing or not a regular file"
        try:
            data = read_own(path, what=self.what)
        except PvtolInputError:
            return None, "is missing or not a regular file"
        except OSError as exc:
            return None, f"cannot be read ({exc.strerror})"
        if hashlib.sha256(data).hexdigest() != rec["sha256"]:
            return None, "does not match its checksum in the journal (damaged or replaced)"
        try:
            with np.load(io.BytesIO(data), allow_pickle=False) as npz:
                arrays = {k: npz[k] for k in npz.files}
        except Exception as exc:  # any failure to parse is a damaged chunk
            return None, f"is not a readable .npz archive ({type(exc).__name__})"
        index, run = arrays.pop(_INDEX, None), arrays.pop(_RUN, None)
        if index is None or index.shape != () or int(index) != i:
            return None, f"is not chunk {i} (it says {None if index is None else index.tolist()})"
        if run is None or str(run) != self.run:
            return None, "belongs to another run"
        if _layout(arrays) != rec["arrays"]:
            return None, "holds other arrays than the journal records"
        why = check_arrays(arrays, rows=rows, schema=self.schema, check=check)
        return (arrays, None) if why is None else (None, why)

    def save(self, i: int, arrays: dict, *, rows: int | None, check: Callable[[dict], str | None] | None) -> None:
        """Verify fresh results for chunk i and save them (the file, then its journal record).

        Parameters
        ----------
        i : int
            The chunk's index.
        arrays : dict
            The chunk's arrays by name.
        rows : int or None
            The expected number of rows (None: not known).
        check : callable or None
            ``check(arrays)``: why arrays cannot be this chunk (None if they can).

        Raises
        ------
        RuntimeError
            If the results fail verification (a worker that runs another pvtol version, say).
        """
        why = check_arrays(arrays, rows=rows, schema=self.schema, check=check)
        if why is not None:
            raise RuntimeError(
                f"chunk {i}: the job returned results that cannot be saved: {why} (do the workers "
                f"run the same pvtol version?)"
            )
        self.schema = self.schema or _layout_tail(arrays)
        data = npz_bytes({**arrays, _INDEX: np.array(i), _RUN: np.array(self.run)})
        atomic_write(chunk_path(self.folder, i), lambda tmp: Path(tmp).write_bytes(data))
        record = {
            "index": i,
            "sha256": hashlib.sha256(data).hexdigest(),
            "rows": int(next(iter(arrays.values())).shape[0]),
            "arrays": _layout(arrays),
        }
        journal = self.dir / JOURNAL
        made = not journal.exists()
        with os.fdopen(open_own(journal, os.O_RDWR | os.O_CREAT | os.O_APPEND, what=self.what), "a+b") as fh:
            fh.seek(0, os.SEEK_END)
            torn = fh.tell() > 0 and (fh.seek(fh.tell() - 1), fh.read(1))[1] != b"\n"  # a run killed mid-line
            fh.write((b"\n" if torn else b"") + json.dumps(record).encode("utf-8") + b"\n")
        if made:
            self._made.insert(0, journal)
        self.saved += 1


def _layout_tail(arrays: dict) -> dict[str, list]:
    return {k: [str(a.dtype), list(a.shape[1:])] for k, a in arrays.items()}


#: how every results JSON writes the numbers JSON has no literal for (``json.dumps`` would write
#: NaN / Infinity, which is not JSON; ``null`` would make them indistinguishable)
NON_FINITE = {"NaN": math.nan, "inf": math.inf, "-inf": -math.inf}
NON_FINITE_TEXT = (
    'numbers that are not finite are the strings "NaN" (undefined, e.g. a settling time that never '
    'came), "inf" and "-inf" (unbounded, e.g. no lower end); null means "no value" (not applicable)'
)


def _name_of(v: float) -> str:
    return "NaN" if math.isnan(v) else ("inf" if v > 0 else "-inf")


def encode_json(v):
    """``v`` as JSON-able values.

    Arrays as lists, NumPy scalars as Python ones, NaN and ±inf as the strings "NaN", "inf", "-inf"
    (see `NON_FINITE_TEXT`); dicts and lists recursively.

    Parameters
    ----------
    v : object
        The value.

    Returns
    -------
    object
        The JSON-able value.
    """
    if isinstance(v, dict):
        return {str(k): encode_json(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [encode_json(x) for x in v]
    if isinstance(v, np.ndarray):
        return encode_json(v.tolist())
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else _name_of(float(v))
    return v


def decode_json(v):
    """The inverse of `encode_json` on parsed JSON: "NaN", "inf", "-inf" back to floats.

    Parameters
    ----------
    v : object
        A parsed JSON value.

    Returns
    -------
    object
        The value, those strings as floats (recursively in dicts and lists).
    """
    if isinstance(v, dict):
        return {k: decode_json(x) for k, x in v.items()}
    if isinstance(v, list):
        return [decode_json(x) for x in v]
    if isinstance(v, str) and v in NON_FINITE:
        return NON_FINITE[v]
    return v


def write_json(path, obj) -> Path:
    """JSON (non-finite numbers as "NaN", "inf", "-inf": `encode_json`), written atomically.

    Parameters
    ----------
    path : path-like
        The file.
    obj : object
        The value to write.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    text = json.dumps(encode_json(obj), indent=2, allow_nan=False) + "\n"
    return atomic_write(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))


def read_json(path):
    """A results JSON of any command, with "NaN", "inf", "-inf" read back as floats.

    A file with non-finite numbers written as null reads as it is (null as None).

    Parameters
    ----------
    path : path-like
        The file.

    Returns
    -------
    object
        The parsed value.
    """
    return decode_json(json.loads(Path(path).read_text(encoding="utf-8")))
