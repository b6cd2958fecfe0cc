"""Long work in chunks: saved as each finishes, resumable, with progress, local or on Dask.

Every sweep, map and theorem run is a list of *jobs* (each a picklable payload) and one
module-level function ``fn(payload) -> dict[str, np.ndarray]`` whose arrays share a first axis
(one row per trajectory). `run_chunks` runs them in order and saves each result as
``<folder>/chunks/chunk_<i>.npz`` the moment it is done, with a manifest describing the run.
An interrupted run (Ctrl-C, a crash, a killed job) keeps every finished chunk; calling again
with ``resume=True`` and the same settings loads those that pass verification and runs only the
rest. The folder is owned by one run at a time. What the folder promises and how it is checked:
`pvtol.analysis.store`. Final files are written with `write_json` /
`write_npz`, atomically.

``scheduler=ADDRESS`` sends the jobs to a Dask distributed scheduler (``dask[distributed]``
must be installed; nothing else needs Dask); results are saved as they arrive.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from .._interrupt import checkpoint
from .._validate import PvtolInputError, label, scheduler_address
from ..integrators import Status
from ..simulation import SimulationResult, simulate
from ._stream import write_npz  # noqa: F401 - the analyses' writers, with write_json
from .store import ChunkStore, folder_label, owned_folder, write_json  # noqa: F401


def run_chunks(
    fn: Callable[[object], dict],
    jobs: Sequence,
    *,
    folder=None,
    settings: dict | None = None,
    resume: bool = False,
    progress: bool = True,
    scheduler: str | None = None,
    desc: str = "chunks",
    rows: Callable[[object], int] | None = None,
    check: Callable[[object, dict], str | None] | None = None,
    sink: Callable[[int, dict], None] | None = None,
) -> dict[str, np.ndarray]:
    """Run fn on every job, saving each result in ``folder`` as it finishes; concatenate them.

    Parameters
    ----------
    fn : callable
        A module-level function ``fn(payload) -> dict[str, np.ndarray]`` whose arrays share a first
        axis (one row per trajectory).
    jobs : Sequence
        The payloads, any sequence (e.g. one that makes job i when asked for it).
    folder : path-like, optional
        The results folder, owned by this run while it lasts. Without a folder nothing is saved (and
        nothing can be resumed).
    settings : dict, optional
        A JSON-able description of the run, stored in the manifest: resuming with other settings is
        refused.
    resume : bool
        Load the chunks of ``folder`` that pass verification and run only the rest.
    progress : bool
        Show a progress bar.
    scheduler : str, optional
        The address of a Dask distributed scheduler to send the jobs to (``dask[distributed]`` must be
        installed); results are saved as they arrive.
    desc : str
        The progress bar's label; its first word names the analysis in the manifest.
    rows : callable, optional
        ``rows(job)``: how many rows the job's arrays have.
    check : callable, optional
        ``check(job, arrays)``: why arrays cannot be that job's result (None if they can). ``rows``
        and ``check`` verify saved chunks before a resume uses them, and fresh results before they are
        saved (see `pvtol.analysis.store`).
    sink : callable, optional
        ``sink(i, arrays)``: given, every chunk's result (resumed ones as they are verified, fresh
        ones as they finish: not in index order with a scheduler) goes to it and is then dropped, and
        nothing is concatenated: memory then holds one chunk at a time, whatever the number of jobs.

    Returns
    -------
    dict of str to numpy.ndarray
        Each key's arrays of all jobs concatenated in job order; ``{}`` with a ``sink`` or no jobs.

    Raises
    ------
    PvtolInputError
        For an invalid scheduler address, a scheduler without Dask installed, or a folder that
        cannot be used (owned by another run, holding another run's chunks).
    """
    from tqdm.auto import tqdm

    scheduler = scheduler_address("scheduler", scheduler)
    n = len(jobs)
    n_rows = (lambda i: None) if rows is None else (lambda i: int(rows(jobs[i])))
    own = (lambda i, a: None) if check is None else (lambda i, a: check(jobs[i], a))
    with contextlib.ExitStack() as stack:
        results: dict[int, dict] = {}
        store = None
        client = None
        if scheduler is not None:  # connected before anything is written: a refused scheduler leaves no trace
            client = stack.enter_context(_connect(scheduler))
        if folder is not None:
            stack.enter_context(owned_folder(folder))
            store = ChunkStore(
                Path(folder), settings or {}, n, resume=resume, what=folder_label(folder), analysis=desc.split()[0]
            )
            stack.callback(lambda: failed and store.discard_if_unused())
            failed = True
            results = store.load_verified(n_rows, own, keep=sink)
        todo = [i for i in range(n) if i not in results]

        def keep(i, out):
            out = {k: np.asarray(v) for k, v in out.items()}
            if store is not None:
                store.save(i, out, rows=n_rows(i), check=lambda a: own(i, a))
            if sink is None:
                results[i] = out
            else:
                sink(i, out)
                results[i] = None
            checkpoint()  # a Ctrl-C a C callback dropped during the chunk stops here, its result saved

        with tqdm(total=n, initial=len(results), desc=desc, unit="chunk", disable=not progress, leave=False) as bar:
            if scheduler is None:
                for i in todo:
                    keep(i, fn(jobs[i]))
                    bar.update(1)
            else:
                from distributed import as_completed

                futures = {client.submit(fn, jobs[i], pure=False): i for i in todo}
                for fut in as_completed(futures):
                    keep(futures[fut], fut.result())
                    bar.update(1)
        failed = False
    if not results or sink is not None:
        return {}
    keys = results[0].keys()
    return {k: np.concatenate([results[i][k] for i in range(n)]) for k in keys}


@contextlib.contextmanager
def _connect(scheduler: str):
    """A Dask client of the scheduler at ``scheduler``; PvtolInputError naming the option if Dask is
    missing or the scheduler cannot be reached."""
    try:
        from distributed import Client
    except ImportError:
        raise PvtolInputError(f"{label('scheduler')} needs Dask: pip install 'pvtol[dask]'") from None
    try:
        client = Client(scheduler)
    except (OSError, ValueError) as exc:  # TimeoutError and refused connections are OSErrors
        raise PvtolInputError(
            f"{label('scheduler')}: cannot reach the scheduler at {scheduler} ({exc}); start it, or give the "
            "address it listens on"
        ) from None
    with client:
        yield client


#: what trajectory_metrics returns per trajectory
METRIC_KEYS = (
    "status",
    "t_end",
    "final_norm",
    "settling_time",
    "peak_u1",
    "min_u1",
    "peak_u2",
    "max_abs_theta",
    "effort",
    "n_steps",
    "final_state",
)


def trajectory_metrics(res: SimulationResult) -> dict[str, np.ndarray]:
    """The per-trajectory outcome of a batch result, as arrays with one row per trajectory.

    Parameters
    ----------
    res : SimulationResult
        A batch result.

    Returns
    -------
    dict of str to numpy.ndarray
        The `METRIC_KEYS` arrays ("final_state": the last output's state, (N, 6)).
    """
    one = np.atleast_1d
    last = res.states_all[:, -1, :6]
    return {
        "status": one(res.status).astype(np.int64),
        "t_end": one(res.t_end),
        "final_norm": one(res.final_norm),
        "settling_time": one(res.settling_time),
        "peak_u1": one(res.peak_u1),
        "min_u1": one(res.min_u1),
        "peak_u2": one(res.peak_u2),
        "max_abs_theta": one(res.max_abs_theta),
        "effort": one(res.effort),
        "n_steps": one(res.n_steps).astype(np.int64),
        "final_state": last,
    }


def simulate_metrics(payload: dict) -> dict[str, np.ndarray]:
    """A job for run_chunks: ``simulate(**payload)`` with output at t_final only, summarized.

    Parameters
    ----------
    payload : dict
        Keyword arguments of `pvtol.simulate` (``x0`` and ``t_final`` among them; ``t_eval``
        defaults to ``[t_final]``).

    Returns
    -------
    dict of str to numpy.ndarray
        The run's `trajectory_metrics`.
    """
    kwargs = dict(payload)
    kwargs.setdefault("t_eval", [kwargs["t_final"]])
    return trajectory_metrics(simulate(**kwargs))


def x0_rows(job: dict) -> int:
    """Rows of a job that simulates ``job["x0"]``: one per initial state (``rows`` of run_chunks).

    Parameters
    ----------
    job : dict
        A payload with the initial states under "x0".

    Returns
    -------
    int
        The number of initial states.
    """
    return len(job["x0"])


def chunked(x: np.ndarray, size: int) -> list[np.ndarray]:
    """x split along its first axis into pieces of at most size rows.

    Parameters
    ----------
    x : numpy.ndarray
        The array to split.
    size : int
        The largest number of rows of a piece, >= 1.

    Returns
    -------
    list of numpy.ndarray
        The pieces (views of x), in order.

    Raises
    ------
    PvtolInputError
        If size < 1.
    """
    if size < 1:
        raise PvtolInputError(f"chunk size must be >= 1, got {size}")
    return [x[i : i + size] for i in range(0, len(x), size)]


def outcome_counts(status: np.ndarray) -> dict[str, int]:
    """How many trajectories end in each simulator status.

    Parameters
    ----------
    status : numpy.ndarray
        Simulator status codes (`pvtol.integrators.Status`).

    Returns
    -------
    dict of str to int
        Status name in lower case → count, for every status.
    """
    return {s.name.lower(): int(np.sum(status == s)) for s in Status}


#: outcome classes shared by every analysis, in this order (codes 0..3)
OUTCOMES = ("converged", "diverged", "left_domain", "undecided")


def classify(status: np.ndarray) -> np.ndarray:
    """Outcome code per trajectory from simulate statuses.

    converged (0) = reached converge_tol (status CONVERGED); diverged (1); left the controller's
    domain (2); undecided (3) = reached t_final or the step limit without either (the horizon was too
    short to tell).

    Parameters
    ----------
    status : array_like
        Simulator status codes.

    Returns
    -------
    numpy.ndarray
        int64 codes shaped like status, indices into `OUTCOMES`.
    """
    status = np.asarray(status)
    out = np.full(status.shape, 3, dtype=np.int64)
    out[status == Status.CONVERGED] = 0
    out[status == Status.DIVERGED] = 1
    out[status == Status.LEFT_DOMAIN] = 2
    return out
