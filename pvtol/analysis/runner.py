"""Long work in chunks: saved as each finishes, resumable, with progress, local or on Dask.

Every sweep, map and theorem run is a list of *jobs* (each a picklable payload) and one
module-level function ``fn(payload) -> dict[str, np.ndarray]`` whose arrays share a first axis
(one row per trajectory). :func:`run_chunks` runs them in order and saves each result as
``<folder>/chunks/chunk_<i>.npz`` the moment it is done, with a manifest describing the run.
An interrupted run (Ctrl-C, a crash, a killed job) keeps every finished chunk; calling again
with ``resume=True`` and the same settings loads them and runs only the rest. Final files are
written with :func:`write_json` / :func:`write_npz`, atomically.

``scheduler=ADDRESS`` sends the jobs to a Dask distributed scheduler (``dask[distributed]``
must be installed; nothing else needs Dask); results are saved as they arrive.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from .._validate import PvtolInputError
from ..integrators import Status
from ..simulation import SimulationResult, atomic_write, simulate

MANIFEST = "manifest.json"


def _chunk_path(folder: Path, i: int) -> Path:
    return folder / "chunks" / f"chunk_{i:06d}.npz"


def _fingerprint(settings: dict) -> str:
    return hashlib.sha256(json.dumps(settings, sort_keys=True, default=str).encode()).hexdigest()[:16]


def write_json(path, obj) -> Path:
    """JSON (NaN/inf as null), written atomically."""
    def clean(v):
        if isinstance(v, dict):
            return {str(k): clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        if isinstance(v, np.ndarray):
            return clean(v.tolist())
        if isinstance(v, (np.integer,)):
            return int(v)
        if isinstance(v, (float, np.floating)):
            return float(v) if math.isfinite(v) else None
        return v

    text = json.dumps(clean(obj), indent=2, allow_nan=False) + "\n"

    def write(tmp):
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)

    return atomic_write(path, write)


def write_npz(path, arrays: dict) -> Path:
    def write(tmp):
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)

    return atomic_write(path, write)


def _prepare(folder: Path, settings: dict, n_jobs: int, resume: bool) -> set[int]:
    """Check the folder against the run; return the indices of chunks already done."""
    chunks = folder / "chunks"
    manifest = chunks / MANIFEST
    want = {"fingerprint": _fingerprint(settings), "n_jobs": n_jobs, "settings": settings}
    if manifest.exists():
        try:
            have = json.loads(manifest.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise PvtolInputError(f"{manifest} is unreadable ({exc}); remove the folder {folder} or choose another")
        if not resume:
            raise PvtolInputError(f"{folder} holds chunks of an earlier run: pass --resume (resume=True) to "
                                  f"continue it, or choose another output folder")
        if have.get("fingerprint") != want["fingerprint"] or have.get("n_jobs") != n_jobs:
            raise PvtolInputError(f"{folder} holds chunks of a run with other settings; resume only with the "
                                  f"same settings, or choose another output folder")
        return {i for i in range(n_jobs) if _chunk_path(folder, i).exists()}
    chunks.mkdir(parents=True, exist_ok=True)
    write_json(manifest, want)
    return set()


def _load_chunk(path: Path) -> dict[str, np.ndarray]:
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except (OSError, ValueError) as exc:
        raise PvtolInputError(f"chunk {path} is damaged ({exc}); delete it and run again with --resume") from None


def run_chunks(fn: Callable[[object], dict], jobs: Sequence, *, folder=None, settings: dict | None = None,
               resume: bool = False, progress: bool = True, scheduler: str | None = None,
               desc: str = "chunks") -> dict[str, np.ndarray]:
    """Run fn on every job, saving each result in ``folder`` as it finishes; concatenate them.

    settings: a JSON-able description of the run, stored in the manifest: resuming with other
    settings is refused. Without a folder nothing is saved (and nothing can be resumed).
    """
    from tqdm.auto import tqdm

    n = len(jobs)
    folder = Path(folder) if folder is not None else None
    done = _prepare(folder, settings or {}, n, resume) if folder is not None else set()
    results: dict[int, dict] = {i: _load_chunk(_chunk_path(folder, i)) for i in sorted(done)}
    todo = [i for i in range(n) if i not in results]

    def keep(i, out):
        out = {k: np.asarray(v) for k, v in out.items()}
        if folder is not None:
            write_npz(_chunk_path(folder, i), out)
        results[i] = out

    with tqdm(total=n, initial=len(done), desc=desc, unit="chunk", disable=not progress, leave=False) as bar:
        if scheduler is None:
            for i in todo:
                keep(i, fn(jobs[i]))
                bar.update(1)
        else:
            try:
                from distributed import Client, as_completed
            except ImportError:
                raise PvtolInputError("--scheduler needs Dask: pip install 'pvtol[dask]'") from None
            with Client(scheduler) as client:
                futures = {client.submit(fn, jobs[i], pure=False): i for i in todo}
                for fut in as_completed(futures):
                    keep(futures[fut], fut.result())
                    bar.update(1)
    if not results:
        return {}
    keys = results[0].keys()
    return {k: np.concatenate([results[i][k] for i in range(n)]) for k in keys}


#: what trajectory_metrics returns per trajectory
METRIC_KEYS = ("status", "t_end", "final_norm", "settling_time", "peak_u1", "min_u1", "peak_u2", "max_abs_theta",
               "effort", "n_steps", "final_state")


def trajectory_metrics(res: SimulationResult) -> dict[str, np.ndarray]:
    """The per-trajectory outcome of a batch result, as arrays with one row per trajectory."""
    one = np.atleast_1d
    last = res.states_all[:, -1, :6]
    return {"status": one(res.status).astype(np.int64), "t_end": one(res.t_end), "final_norm": one(res.final_norm),
            "settling_time": one(res.settling_time), "peak_u1": one(res.peak_u1), "min_u1": one(res.min_u1),
            "peak_u2": one(res.peak_u2), "max_abs_theta": one(res.max_abs_theta), "effort": one(res.effort),
            "n_steps": one(res.n_steps).astype(np.int64), "final_state": last}


def simulate_metrics(payload: dict) -> dict[str, np.ndarray]:
    """A job for run_chunks: ``simulate(**payload)`` with output at t_final only, summarized."""
    kwargs = dict(payload)
    kwargs.setdefault("t_eval", [kwargs["t_final"]])
    return trajectory_metrics(simulate(**kwargs))


def chunked(x: np.ndarray, size: int) -> list[np.ndarray]:
    """x split along its first axis into pieces of at most size rows."""
    if size < 1:
        raise PvtolInputError(f"chunk size must be >= 1, got {size}")
    return [x[i:i + size] for i in range(0, len(x), size)]


def outcome_counts(status: np.ndarray) -> dict[str, int]:
    return {s.name.lower(): int(np.sum(status == s)) for s in Status}


#: outcome classes shared by every analysis, in this order (codes 0..3)
OUTCOMES = ("converged", "diverged", "left_domain", "undecided")


def classify(status: np.ndarray) -> np.ndarray:
    """Outcome code per trajectory from simulate statuses: converged = reached converge_tol
    (status CONVERGED); diverged; left the controller's domain; undecided = reached t_final or
    the step limit without either (the horizon was too short to tell)."""
    status = np.asarray(status)
    out = np.full(status.shape, 3, dtype=np.int64)
    out[status == Status.CONVERGED] = 0
    out[status == Status.DIVERGED] = 1
    out[status == Status.LEFT_DOMAIN] = 2
    return out
