"""A simulation result's file: writing it whole or not at all, reading it back with every check.

`save` writes a result's arrays and its JSON metadata to a compressed .npz archive through
`atomic_write`; `load` reads one back, refusing a file that cannot be a result (a damaged
archive, an array header that promises more than the file holds, arrays of impossible shapes or
values, metadata that contradicts the arrays) with a PvtolInputError that says why.
`SimulationResult.save` and `SimulationResult.load` delegate here.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import tokenize
import warnings
import zipfile
import zlib
from pathlib import Path

import numpy as np

from .._validate import PvtolInputError, _show, check_memory, file_path, regular_file
from ..integrators import Status
from ..integrators import kernel as K
from ..model import INPUT_NAMES, N_INPUTS, N_STATES, STATE_NAMES

#: the arrays of a result's file, each a field of SimulationResult
_ARRAYS = ("t", "states_all", "inputs_all", "metrics", "counts", "status_codes", "end_times", "plant")


def atomic_write(path: str | os.PathLike, write) -> Path:
    """Call write(tmp_path) and move the file into place, so a reader never sees half a file.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write (its folder must exist).
    write : callable
        A function that writes the file whose path it is given (a temporary file next to ``path``).

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    PvtolInputError
        For a path that is not a writable file path or whose folder is missing; an error in write
        leaves no file behind.
    """
    path = file_path("path", path)
    if not path.parent.exists():
        raise PvtolInputError(f"cannot write {path}: folder {path.parent} does not exist")
    regular_file(f"cannot write {path}", path, exists=False)  # a FIFO or device would be replaced
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    try:
        write(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes files private; give them the usual mode
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


#: what reading a damaged archive raises: EOFError (empty file), BadZipFile / zlib.error (corrupt or
#: truncated), NotImplementedError / RuntimeError (a compression or encryption zipfile cannot read),
#: TokenError (a damaged array header), RecursionError (absurdly nested JSON), MemoryError (a shape
#: numpy tried to allocate anyway), ValueError and OSError (the rest)
_UNREADABLE = (
    ValueError,
    OSError,
    EOFError,
    NotImplementedError,
    RuntimeError,
    MemoryError,
    zipfile.BadZipFile,
    zlib.error,
    tokenize.TokenError,
)


def _declared_bytes(path, data) -> int:
    """The bytes the archive's arrays will take, from their headers alone, each checked against
    the size of its member: numpy allocates what a header says before it reads, so a damaged
    header could ask for terabytes."""
    from numpy.lib import format as npy

    total = 0
    names = set(data.zip.namelist())
    for key in (*_ARRAYS, "meta"):
        info = data.zip.getinfo(f"{key}.npy" if f"{key}.npy" in names else key)
        with data.zip.open(info) as fh:
            read_header = {(1, 0): npy.read_array_header_1_0, (2, 0): npy.read_array_header_2_0}.get(npy.read_magic(fh))
            if read_header is None:  # another version: numpy's own checks decide
                continue
            shape, _, dtype = read_header(fh)
        nbytes = math.prod(shape) * dtype.itemsize
        if nbytes > info.file_size:
            raise PvtolInputError(
                f"{path} is not a readable pvtol .npz result: its {key} promises {nbytes} bytes, "
                f"the archive holds {info.file_size}"
            )
        total += nbytes
    return total


def _impossible(arrays: dict, meta) -> str | None:
    """Why arrays and meta (as read from a file) cannot be a simulation's result, or None.
    Converts the arrays in place to the dtypes the simulator writes."""
    if not isinstance(meta, dict):
        return "its metadata is not a JSON object"
    for key in _ARRAYS:
        a = arrays[key]
        if a.dtype.kind not in "iuf":
            return f"{key} holds {a.dtype} values, not numbers"
        whole = key in ("status_codes", "counts")
        if whole and a.dtype.kind == "f" and not np.all(np.isfinite(a) & (a == np.round(a))):
            return f"{key} holds values that are not whole numbers"
        arrays[key] = a.astype(np.int64 if whole else np.float64)
    t, status, states = arrays["t"], arrays["status_codes"], arrays["states_all"]
    if status.ndim != 1 or status.size == 0 or t.ndim != 1 or t.size == 0:
        return "t and status_codes must be non-empty 1-D arrays"
    n, m = status.size, t.size
    if arrays["plant"].shape == (n, 2):  # a plant of eps and gravity only: the paper's model, drag 0
        arrays["plant"] = np.column_stack([arrays["plant"], np.zeros(n)])
    shapes = {
        "states_all": (n, m, max(N_STATES, states.shape[-1]) if states.ndim == 3 else -1),
        "inputs_all": (n, m, N_INPUTS),
        "metrics": (n, K.n_metrics(N_INPUTS, N_STATES)),
        "counts": (n, 3),
        "end_times": (n,),
        "plant": (n, 3),
    }
    for key, shape in shapes.items():
        if arrays[key].shape != shape:
            return f"{key} has shape {arrays[key].shape}, expected {shape} for {n} trajectories and {m} times"
    unknown = ~np.isin(status, [s.value for s in Status])
    if unknown.any():
        valid = ", ".join(f"{s.value} {s.name.lower()}" for s in Status)
        return f"unknown status code {status[unknown][0]} (valid: {valid})"
    if not (np.all(np.isfinite(t)) and t[0] >= 0 and np.all(np.diff(t) > 0)):
        return "its times t are not finite, >= 0 and strictly increasing"
    t_end, plant = arrays["end_times"], arrays["plant"]
    if not (np.all(np.isfinite(t_end)) and np.all(t_end >= 0)):
        return "its end times are not finite and >= 0"
    if not (np.all(np.isfinite(plant)) and np.all(plant[:, 1] > 0) and np.all(plant[:, 2] >= 0)):
        return "its plant parameters (eps, gravity, drag) are not finite with gravity > 0 and drag >= 0"
    if np.any(arrays["counts"] < 0):
        return "its step counts are negative"
    # a finished trajectory is finite at every output time, a converged one before it stopped
    before = np.where((status == Status.FINISHED)[:, None], True, t[None, :] < t_end[:, None] * (1 - 1e-12))
    ok = np.isin(status, (Status.FINISHED, Status.CONVERGED))
    bad = ok & np.any(before & ~np.all(np.isfinite(states), axis=-1), axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        return f"trajectory {i} is marked {Status(status[i]).name.lower()} but has non-finite states before its end"
    return _inconsistent_meta(meta, n, t, t_end, plant, states.shape[-1] - N_STATES)


def _inconsistent_meta(meta: dict, n: int, t, t_end, plant, n_controller_states: int) -> str | None:
    from ..controllers import REGISTRY

    if not isinstance(meta.get("single", False), bool) or (meta.get("single") and n != 1):
        return f"its metadata says single = {_show(meta.get('single'))} for {n} trajectories"
    for key, names in (("state_names", STATE_NAMES), ("input_names", INPUT_NAMES)):
        if key in meta and meta[key] != list(names):
            return f"its {key} are {_show(meta[key])}, not {list(names)}"
    if "t_final" in meta:
        tf = meta["t_final"]
        if isinstance(tf, bool) or not isinstance(tf, (int, float)) or not 0 < tf < float("inf"):
            return f"its t_final {_show(tf)} is not a number > 0"
        if t[-1] > tf * (1 + 1e-12) or np.any(t_end > tf * (1 + 1e-9)):
            return f"its times or end times go beyond its t_final = {tf}"
    recorded = meta.get("plant")
    if isinstance(recorded, dict):
        for j, key in enumerate(("eps", "gravity", "drag")):
            value = recorded.get(key, 0.0) if key == "drag" else recorded.get(key)  # drag: absent means 0
            try:
                same = np.array_equal(np.broadcast_to(np.asarray(value, dtype=float), n), plant[:, j])
            except (TypeError, ValueError):
                same = False
            if not same:
                return f"its metadata's plant {key} {_show(value)} differs from its plant array"
    ctrl = meta.get("controller")
    name = ctrl.get("name") if isinstance(ctrl, dict) else None
    if isinstance(name, str) and name in REGISTRY and REGISTRY[name].n_states != n_controller_states:
        return (
            f"its controller {name!r} has {REGISTRY[name].n_states} own states but the file holds {n_controller_states}"
        )
    return None


def save(result, path) -> Path:
    """Write result (a SimulationResult) to path, a .npz with the arrays and JSON metadata
    (parameters, controller, method, version); returns the Path written. Raises PvtolInputError
    for a path that does not end in .npz or cannot be written."""
    path = file_path("path", path)
    if path.suffix.lower() != ".npz":
        raise PvtolInputError(f"save() writes .npz files; got {path.name!r}")
    arrays = {name: getattr(result, name) for name in _ARRAYS}
    meta = json.dumps({**result.meta, "single": result.single})

    def write(tmp):
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, meta=np.array(meta), **arrays)

    return atomic_write(path, write)


def load(cls, path):
    """Read a result written by save as an instance of cls (SimulationResult), checking that its
    contents are possible. Raises PvtolInputError for a missing, unreadable or impossible file."""
    path = file_path("path", path)
    regular_file("load", path, exists=True)  # reading a FIFO or a device would hang
    try:
        with open(path, "rb") as fh:  # numpy reads anything else as a pickle, and its message suggests allow_pickle
            magic = fh.read(6)
        if not (magic.startswith(b"PK") or magic == b"\x93NUMPY"):
            raise PvtolInputError(
                f"{path} is not a pvtol results file (an .npz archive written by pvtol simulate --out FILE.npz "
                "or SimulationResult.save)"
            )
        with warnings.catch_warnings():  # numpy's note on a header it had to repair: the contents are checked
            warnings.simplefilter("ignore")
            data = np.load(path, allow_pickle=False)
            if not isinstance(data, np.lib.npyio.NpzFile):  # a bare .npy array
                raise PvtolInputError(f"{path} is not a pvtol result: a single array, not an .npz archive")
            with data:
                missing = [k for k in (*_ARRAYS, "meta") if k not in data.files]
                if missing:
                    raise PvtolInputError(f"{path} is not a pvtol result: missing {', '.join(missing)}")
                check_memory(
                    f"loading {path}", 2.0 * _declared_bytes(path, data), "load it on a machine with more memory"
                )
                arrays = {k: data[k] for k in _ARRAYS}
                meta = json.loads(str(data["meta"]))
    except FileNotFoundError:
        raise PvtolInputError(f"no such file: {path}") from None
    except PvtolInputError:
        raise
    except _UNREADABLE as exc:
        raise PvtolInputError(f"{path} is not a readable pvtol .npz result ({_show(str(exc))})") from None
    why = _impossible(arrays, meta)
    if why:
        raise PvtolInputError(f"{path} is not a pvtol result: {why}")
    single = meta.pop("single", False)
    return cls(**arrays, single=single, meta=meta)
