"""The one result type of a simulation."""

from __future__ import annotations

import json
import math
import os
import tempfile
import tokenize
import warnings
import zipfile
import zlib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .._validate import PvtolInputError, _show, check_memory, file_path, regular_file
from .._version import __version__
from ..integrators import Status
from ..integrators import kernel as K
from ..model import INPUT_NAMES, N_INPUTS, N_STATES, STATE_NAMES

CSV_HEADER = ("t",) + STATE_NAMES + INPUT_NAMES
_ARRAYS = ("t", "states_all", "inputs_all", "metrics", "counts", "status_codes", "end_times", "plant")


def plain_copy(value):
    """A deep copy of plain data (dicts, lists, tuples of numbers, strings, None), fast for
    those; anything else is copied by copy.deepcopy."""
    kind = type(value)
    if kind in (float, int, str, bool, type(None)):
        return value
    if kind is dict:
        return {k: plain_copy(v) for k, v in value.items()}
    if kind is list:
        return [plain_copy(v) for v in value]
    if kind is tuple:
        return tuple(plain_copy(v) for v in value)
    import copy

    return copy.deepcopy(value)


def result_meta(description: dict) -> dict:
    """What a simulation result's meta holds: the pvtol version, the state and input names, then
    the run's description (a Simulator's meta)."""
    return {"pvtol_version": __version__, "state_names": list(STATE_NAMES), "input_names": list(INPUT_NAMES),
            **description}


def atomic_write(path: str | os.PathLike, write) -> Path:
    """Call write(tmp_path) and move the file into place, so a reader never sees half a file.

    path: the file to write (its folder must exist); write: a function that writes the file it is
    given. Returns the Path written. Raises PvtolInputError for a path that is not a writable file
    path or whose folder is missing; an error in write leaves no file behind.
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
_UNREADABLE = (ValueError, OSError, EOFError, NotImplementedError, RuntimeError, MemoryError, zipfile.BadZipFile,
               zlib.error, tokenize.TokenError)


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
            read_header = {(1, 0): npy.read_array_header_1_0, (2, 0): npy.read_array_header_2_0}.get(
                npy.read_magic(fh))
            if read_header is None:  # another version: numpy's own checks decide
                continue
            shape, _, dtype = read_header(fh)
        nbytes = math.prod(shape) * dtype.itemsize
        if nbytes > info.file_size:
            raise PvtolInputError(f"{path} is not a readable pvtol .npz result: its {key} promises {nbytes} bytes, "
                                  f"the archive holds {info.file_size}")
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
        if whole and a.dtype.kind == "f":
            if not np.all(np.isfinite(a) & (a == np.round(a))):
                return f"{key} holds values that are not whole numbers"
        arrays[key] = a.astype(np.int64 if whole else np.float64)
    t, status, states = arrays["t"], arrays["status_codes"], arrays["states_all"]
    if status.ndim != 1 or status.size == 0 or t.ndim != 1 or t.size == 0:
        return "t and status_codes must be non-empty 1-D arrays"
    n, m = status.size, t.size
    if arrays["plant"].shape == (n, 2):  # written before the plant had a drag: the paper's model, drag 0
        arrays["plant"] = np.column_stack([arrays["plant"], np.zeros(n)])
    shapes = {"states_all": (n, m, max(N_STATES, states.shape[-1]) if states.ndim == 3 else -1),
              "inputs_all": (n, m, N_INPUTS), "metrics": (n, K.n_metrics(N_INPUTS, N_STATES)), "counts": (n, 3),
              "end_times": (n,), "plant": (n, 3)}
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
            value = recorded.get(key, 0.0) if key == "drag" else recorded.get(key)  # drag: absent before it existed
            try:
                same = np.array_equal(np.broadcast_to(np.asarray(value, dtype=float), n), plant[:, j])
            except (TypeError, ValueError):
                same = False
            if not same:
                return f"its metadata's plant {key} {_show(value)} differs from its plant array"
    ctrl = meta.get("controller")
    name = ctrl.get("name") if isinstance(ctrl, dict) else None
    if isinstance(name, str) and name in REGISTRY and REGISTRY[name].n_states != n_controller_states:
        return (f"its controller {name!r} has {REGISTRY[name].n_states} own states but the file holds "
                f"{n_controller_states}")
    return None


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Times, states, inputs and outcome of every trajectory of a simulation.

    Shapes follow x0: for a single x0 of shape (6,), ``states`` is (M, 6) and per-trajectory
    values are scalars; for a batch, ``states`` is (N, M, 6) and per-trajectory values (N,).
    Samples after a trajectory ended (``t_end``) are NaN. Peaks, minima and the control effort
    are taken over the accepted integration steps and output times.

    Made by simulate (and load), not by hand: t, states_all, inputs_all, metrics, counts,
    status_codes, end_times, plant and meta are the kernel's output arrays and the run's
    description; each result owns its arrays and its meta (changing them changes no other
    result). Methods raise PvtolInputError for bad arguments (an index out of range, an
    unwritable path, a file that is not a result).
    """

    t: np.ndarray
    states_all: np.ndarray   # (N, M, 6 + controller states)
    inputs_all: np.ndarray   # (N, M, 2): applied (after actuator limits / hold)
    metrics: np.ndarray      # (N, k): see pvtol.integrators.kernel.metric_layout
    counts: np.ndarray       # (N, 3): accepted steps, rejected steps, field evaluations
    status_codes: np.ndarray  # (N,)
    end_times: np.ndarray    # (N,): when each trajectory ended (see t_end)
    plant: np.ndarray        # (N, 3): true eps, gravity and drag of each trajectory
    single: bool = False
    meta: dict = field(default_factory=dict)

    @classmethod
    def _of_run(cls, t, Y, U, metrics, counts, status, end_times, plant, single, meta_source):
        """A Simulator's result, made without the dataclass's __init__ (one object.__setattr__
        per field, a third of a short run's Python time): the arrays are the run's own; ``meta``
        is made on first read, a copy of meta_source (the Simulator's description, never changed)."""
        self = object.__new__(cls)
        self.__dict__.update(t=t, states_all=Y, inputs_all=U, metrics=metrics, counts=counts, status_codes=status,
                             end_times=end_times, plant=plant, single=single, _meta_source=meta_source)
        return self

    def __getattr__(self, name):
        # called only for an attribute not found otherwise: the meta of a result made by _of_run,
        # on its first read (setdefault: two threads reading it at once get one dict)
        d = self.__dict__
        if name == "meta" and "_meta_source" in d:
            return d.setdefault("meta", plain_copy(d["_meta_source"]))
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    # -- shape helpers
    def _one(self, arr):
        return arr[0] if self.single else arr

    def __len__(self) -> int:
        return self.states_all.shape[0]

    def trajectory(self, i: int) -> "SimulationResult":
        """Trajectory i of a batch as a single-trajectory result."""
        n = len(self)
        if isinstance(i, (bool, np.bool_)) or not isinstance(i, (int, np.integer)):
            raise PvtolInputError(f"trajectory index must be a whole number, got {_show(i)}")
        if not -n <= i < n:
            raise PvtolInputError(f"trajectory index {i} out of range for a batch of {n}")
        i %= n
        sl = slice(i, i + 1)
        meta = {**self.meta, "plant": {"eps": float(self.plant[i, 0]), "gravity": float(self.plant[i, 1]),
                                       "drag": float(self.plant[i, 2])}}
        return replace(self, states_all=self.states_all[sl], inputs_all=self.inputs_all[sl], metrics=self.metrics[sl],
                       counts=self.counts[sl], status_codes=self.status_codes[sl], end_times=self.end_times[sl],
                       plant=self.plant[sl], single=True, meta=meta)

    # -- time series
    @property
    def states(self) -> np.ndarray:
        """Plant states (x, y, θ, ẋ, ẏ, θ̇) at ``t``."""
        return self._one(self.states_all[..., :N_STATES])

    @property
    def inputs(self) -> np.ndarray:
        """Applied inputs (u1, u2) at ``t``."""
        return self._one(self.inputs_all)

    @property
    def controller_states(self) -> np.ndarray:
        return self._one(self.states_all[..., N_STATES:])

    # -- outcome
    @property
    def status(self):
        """Status code(s); compare with pvtol.Status."""
        return self._one(self.status_codes)

    @property
    def t_end(self):
        """When each trajectory ended: t_final, or the time of its status."""
        return self._one(self.end_times)

    @property
    def status_names(self) -> list[str] | str:
        names = [Status(int(c)).name.lower() for c in self.status_codes]
        return names[0] if self.single else names

    def status_counts(self) -> dict[str, int]:
        return {s.name.lower(): int(np.sum(self.status_codes == s)) for s in Status}

    def _metric(self, key):
        lay = K.metric_layout(N_INPUTS, N_STATES)[key]
        return self.metrics[:, lay]

    def _peak_abs_input(self, i: int):
        return self._one(np.maximum(np.abs(self._metric("u_max")[:, i]), np.abs(self._metric("u_min")[:, i])))

    @property
    def peak_u1(self):
        """max |u1| of the applied thrust."""
        return self._peak_abs_input(0)

    @property
    def min_u1(self):
        return self._one(self._metric("u_min")[:, 0])

    @property
    def peak_u2(self):
        """max |u2| of the applied rolling moment."""
        return self._peak_abs_input(1)

    @property
    def max_abs_theta(self):
        return self._one(self._metric("state_absmax")[:, 2])

    @property
    def effort(self):
        """∫ ‖u − u_hover‖² dt of the applied input."""
        return self._one(self._metric("effort"))

    @property
    def settling_time(self):
        """When ‖state − target‖ fell below settle_tol for good (NaN if it did not)."""
        return self._one(self._metric("t_settle"))

    @property
    def final_norm(self):
        """‖state − target‖ at t_end."""
        return self._one(self._metric("final_norm"))

    @property
    def n_steps(self):
        return self._one(self.counts[:, K.C_ACCEPTED])

    @property
    def n_rejected(self):
        return self._one(self.counts[:, K.C_REJECTED])

    @property
    def nfev(self):
        """Evaluations of the right-hand side (plant field and law), per trajectory: scipy's name."""
        return self._one(self.counts[:, K.C_EVALS])

    @property
    def n_evals(self):
        """Deprecated alias of :attr:`nfev` (scipy's name), kept so that older code still runs."""
        warnings.warn("SimulationResult.n_evals is deprecated: use nfev (the same counts, scipy's name)",
                      DeprecationWarning, stacklevel=2)
        return self.nfev

    @property
    def eps(self):
        return self._one(self.plant[:, 0])

    @property
    def drag(self):
        """The plant's linear drag (0: the paper's model)."""
        return self._one(self.plant[:, 2])

    def status_text(self) -> str:
        """A single run's status ("finished", "converged at t = 12.3"), a batch's counts
        ("finished 3, diverged 1"): the head of :meth:`summary`."""
        if self.single:
            name = self.status_names
            return name if name == "finished" else f"{name} at t = {float(self.t_end):.4g}"
        return ", ".join(f"{k} {v}" for k, v in self.status_counts().items() if v)

    def summary(self) -> str:
        """One line: the status (a batch: the status counts), final ‖state‖, peak inputs (worst
        over the batch)."""
        counts = self.status_text()

        def worst(reduce, values):  # nan when every value is nan (a state that blew up at once)
            v = np.atleast_1d(values)
            v = v[~np.isnan(v)]
            return reduce(v) if v.size else np.nan

        return (f"{counts}; final |state| {worst(np.max, self.final_norm):.3g}; "
                f"peak |u1| {worst(np.max, self.peak_u1):.4g}, "
                f"min u1 {worst(np.min, self.min_u1):.4g}, "
                f"peak |u2| {worst(np.max, self.peak_u2):.4g}")

    def to_si(self, aircraft=None):
        """This result in SI units for ``aircraft`` (a :class:`pvtol.Aircraft`; default: the one the
        result records, as a file saved by ``pvtol simulate --aircraft`` does): a
        :class:`pvtol.simulation.SIResult` with t [s], states [m, m, rad, m/s, m/s, rad/s], inputs
        (thrust [N], rolling moment [N m]) and the lateral force F1 [N]. The result must have been
        simulated for that aircraft (``**aircraft.plant_kwargs()``); otherwise PvtolInputError."""
        from .si import SIResult

        return SIResult.of(self, aircraft)

    # -- pictures
    def animate(self, **kwargs):
        """An animation of this result's trajectories (a :class:`pvtol.viz.animate.Animation`: save it
        as .gif/.mp4/.html, or show it in a notebook); the keywords are those of
        :func:`pvtol.viz.animate.animate`."""
        from ..viz.animate import animate  # viz sits above simulation: imported only when called

        return animate(self, **kwargs)

    # -- files
    def save(self, path) -> Path:
        """Write a .npz with the arrays and JSON metadata (parameters, controller, method, version)."""
        path = file_path("path", path)
        if path.suffix.lower() != ".npz":
            raise PvtolInputError(f"save() writes .npz files; got {path.name!r}")
        arrays = {name: getattr(self, name) for name in _ARRAYS}
        meta = json.dumps({**self.meta, "single": self.single})

        def write(tmp):
            with open(tmp, "wb") as fh:
                np.savez_compressed(fh, meta=np.array(meta), **arrays)

        return atomic_write(path, write)

    @classmethod
    def load(cls, path) -> "SimulationResult":
        """Read a result written by :meth:`save`, checking that its contents are possible."""
        path = file_path("path", path)
        regular_file("load", path, exists=True)  # reading a FIFO or a device would hang
        try:
            with warnings.catch_warnings():  # numpy's note on a header it had to repair: the contents are checked
                warnings.simplefilter("ignore")
                data = np.load(path, allow_pickle=False)
                if not isinstance(data, np.lib.npyio.NpzFile):  # a bare .npy array
                    raise PvtolInputError(f"{path} is not a pvtol result: a single array, not an .npz archive")
                with data:
                    missing = [k for k in (*_ARRAYS, "meta") if k not in data.files]
                    if missing:
                        raise PvtolInputError(f"{path} is not a pvtol result: missing {', '.join(missing)}")
                    check_memory(f"loading {path}", 2.0 * _declared_bytes(path, data),
                                 "load it on a machine with more memory")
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

    def to_pandas(self):
        """A pandas DataFrame of the time series (needs pandas: ``pip install "pvtol[pandas]"``).

        Columns: the states x, y, theta, x_dot, y_dot, theta_dot and the applied inputs u1, u2
        (the columns of :meth:`to_csv`; a controller's own states stay in ``controller_states``).
        A single trajectory is indexed by ``t``; a batch by a MultiIndex (``trajectory``, ``t``),
        so ``df.loc[i]`` is trajectory i (as ``trajectory(i).to_pandas()``) and
        ``df.reset_index()`` the tidy frame of the CSV. Rows after a trajectory ended are kept,
        NaN (``df.dropna()`` drops them). For python-control's (signal, time) layout see
        :func:`pvtol.interop.control.to_timeresponse`."""
        from .._optional import require

        pd = require("pandas", "pandas", "SimulationResult.to_pandas()")
        n, m = len(self), self.t.size
        table = np.concatenate([self.states_all[..., :N_STATES], self.inputs_all], axis=-1).reshape(n * m, -1)
        columns = list(STATE_NAMES + INPUT_NAMES)
        if self.single:
            index = pd.Index(self.t.copy(), name="t")
        else:
            index = pd.MultiIndex.from_arrays([np.repeat(np.arange(n), m), np.tile(self.t, n)],
                                              names=["trajectory", "t"])
        return pd.DataFrame(table.copy(), index=index, columns=columns)

    def to_csv(self, path) -> Path:
        """CSV with header t,x,y,theta,x_dot,y_dot,theta_dot,u1,u2 (batches: a leading
        `trajectory` column)."""
        n, m = len(self), self.t.size
        table = np.concatenate([np.broadcast_to(self.t[None, :, None], (n, m, 1)),
                                self.states_all[..., :N_STATES], self.inputs_all], axis=-1)
        header = list(CSV_HEADER)
        if not self.single:
            table = np.concatenate([np.broadcast_to(np.arange(n)[:, None, None], (n, m, 1)), table], axis=-1)
            header = ["trajectory"] + header
        table = table.reshape(n * m, -1)
        fmt = (["%d"] if not self.single else []) + ["%.10g"] * len(CSV_HEADER)
        return atomic_write(path, lambda tmp: np.savetxt(tmp, table, delimiter=",", header=",".join(header),
                                                         comments="", fmt=fmt))
