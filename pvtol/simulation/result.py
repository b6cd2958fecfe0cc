"""The one result type of a simulation."""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
import zlib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .._validate import PvtolInputError
from .._version import __version__
from ..integrators import Status
from ..integrators import kernel as K
from ..model import INPUT_NAMES, N_INPUTS, N_STATES, STATE_NAMES

CSV_HEADER = ("t",) + STATE_NAMES + INPUT_NAMES
_ARRAYS = ("t", "states_all", "inputs_all", "metrics", "counts", "status_codes", "end_times", "plant")


def atomic_write(path: str | os.PathLike, write) -> Path:
    """Call write(tmp_path) and move the file into place, so a reader never sees half a file."""
    path = Path(path)
    if not path.parent.exists():
        raise PvtolInputError(f"cannot write {path}: folder {path.parent} does not exist")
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


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Times, states, inputs and outcome of every trajectory of a simulation.

    Shapes follow x0: for a single x0 of shape (6,), ``states`` is (M, 6) and per-trajectory
    values are scalars; for a batch, ``states`` is (N, M, 6) and per-trajectory values (N,).
    Samples after a trajectory ended (``t_end``) are NaN. Peaks, minima and the control effort
    are taken over the accepted integration steps and output times.
    """

    t: np.ndarray
    states_all: np.ndarray   # (N, M, 6 + controller states)
    inputs_all: np.ndarray   # (N, M, 2): applied (after actuator limits / hold)
    metrics: np.ndarray      # (N, k): see pvtol.integrators.kernel.metric_layout
    counts: np.ndarray       # (N, 3): accepted steps, rejected steps, field evaluations
    status_codes: np.ndarray  # (N,)
    end_times: np.ndarray    # (N,): when each trajectory ended (see t_end)
    plant: np.ndarray        # (N, 2): true eps and gravity of each trajectory
    single: bool = False
    meta: dict = field(default_factory=dict)

    @classmethod
    def from_kernel(cls, t, Y, U, metrics, counts, status, end_times, plant, single, meta):
        meta = {"pvtol_version": __version__, "state_names": list(STATE_NAMES),
                "input_names": list(INPUT_NAMES), **meta}
        return cls(t, Y, U, metrics, counts, status, end_times, plant, single, meta)

    # -- shape helpers
    def _one(self, arr):
        return arr[0] if self.single else arr

    def __len__(self) -> int:
        return self.states_all.shape[0]

    def trajectory(self, i: int) -> "SimulationResult":
        """Trajectory i of a batch as a single-trajectory result."""
        n = len(self)
        if not -n <= i < n:
            raise PvtolInputError(f"trajectory index {i} out of range for a batch of {n}")
        i %= n
        sl = slice(i, i + 1)
        meta = {**self.meta, "plant": {"eps": float(self.plant[i, 0]), "gravity": float(self.plant[i, 1])}}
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
    def n_evals(self):
        return self._one(self.counts[:, K.C_EVALS])

    @property
    def eps(self):
        return self._one(self.plant[:, 0])

    def summary(self) -> str:
        """One line: status, final ‖state‖, peak inputs (worst over the batch)."""
        counts = ", ".join(f"{k} {v}" for k, v in self.status_counts().items() if v)
        return (f"{counts}; final |state| {np.nanmax(np.atleast_1d(self.final_norm)):.3g}; "
                f"peak |u1| {np.nanmax(np.atleast_1d(self.peak_u1)):.4g}, "
                f"min u1 {np.nanmin(np.atleast_1d(self.min_u1)):.4g}, "
                f"peak |u2| {np.nanmax(np.atleast_1d(self.peak_u2)):.4g}")

    # -- files
    def save(self, path) -> Path:
        """Write a .npz with the arrays and JSON metadata (parameters, controller, method, version)."""
        path = Path(path)
        if path.suffix != ".npz":
            raise PvtolInputError(f"save() writes .npz files; got {path.name!r}")
        arrays = {name: getattr(self, name) for name in _ARRAYS}
        meta = json.dumps({**self.meta, "single": self.single})

        def write(tmp):
            with open(tmp, "wb") as fh:
                np.savez_compressed(fh, meta=np.array(meta), **arrays)

        return atomic_write(path, write)

    @classmethod
    def load(cls, path) -> "SimulationResult":
        path = Path(path)
        try:
            data = np.load(path, allow_pickle=False)
            if not isinstance(data, np.lib.npyio.NpzFile):  # a bare .npy array
                raise PvtolInputError(f"{path} is not a pvtol result: a single array, not an .npz archive")
            with data:
                missing = [k for k in (*_ARRAYS, "meta") if k not in data.files]
                if missing:
                    raise PvtolInputError(f"{path} is not a pvtol result: missing {', '.join(missing)}")
                arrays = {k: data[k] for k in _ARRAYS}
                meta = json.loads(str(data["meta"]))
        except FileNotFoundError:
            raise PvtolInputError(f"no such file: {path}") from None
        except PvtolInputError:
            raise
        # EOFError: empty file; BadZipFile / zlib.error: corrupt or truncated archive
        except (ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
            raise PvtolInputError(f"{path} is not a readable pvtol .npz result ({exc})") from None
        n = arrays["status_codes"].shape[0] if arrays["status_codes"].ndim == 1 else -1
        m = arrays["t"].shape[0] if arrays["t"].ndim == 1 else -1
        shapes_ok = (isinstance(meta, dict) and n >= 0 and m >= 0
                     and arrays["states_all"].shape[:2] == (n, m) and arrays["states_all"].ndim == 3
                     and arrays["states_all"].shape[2] >= N_STATES and arrays["inputs_all"].shape == (n, m, N_INPUTS)
                     and arrays["metrics"].shape == (n, K.n_metrics(N_INPUTS, N_STATES))
                     and arrays["counts"].shape == (n, 3) and arrays["end_times"].shape == (n,)
                     and arrays["plant"].shape == (n, 2))
        if not shapes_ok:
            raise PvtolInputError(f"{path} is not a pvtol result: its arrays or metadata are malformed")
        single = bool(meta.pop("single", False))
        return cls(**arrays, single=single, meta=meta)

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
