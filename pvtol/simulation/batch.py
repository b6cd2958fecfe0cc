"""Batch preparation: what a Simulator makes before the kernel runs a batch.

The tableau's arrays as the kernel takes them, the length of the delay queue, the memory check of
a batch's request, the per-trajectory rows and filled output arrays of a batch size (`_Plan`),
and the parallel filling of large output arrays (`_filled`). `pvtol.simulation.core` (the API)
calls these; nothing here knows about options or controllers beyond the arrays it is given.
"""

from __future__ import annotations

import functools
import math
import threading

import numpy as np

from .._jit import num_threads
from .._validate import check_memory
from ..integrators import kernel as K
from ..model import N_INPUTS, N_STATES


def _c(a) -> np.ndarray:
    """A fresh, writable, C-ordered float64 copy, as the kernel's signature requires."""
    return np.array(a, dtype=np.float64, order="C")


@functools.cache
def _tableau_arrays(tab) -> tuple[np.ndarray, ...]:
    """A, b, c, e, e3, W of a method as the kernel takes them: A and c extended by f_new and the
    continuous extension's extra stages (ButcherTableau.extended), e and e3 zero where the method
    has none, W the extension's weights (no rows without one).

    Cached per tableau object (hashed by identity), not per name: METHODS is a public dict, and
    a tableau registered under a name used before must not get the old one's coefficients."""
    zeros = np.zeros(tab.stages + 1)
    A, c = tab.extended
    W = np.zeros((0, A.shape[0])) if tab.dense is None else tab.dense
    return tuple(
        _c(a) for a in (A, tab.b, c, zeros if tab.e is None else tab.e, zeros if tab.e3 is None else tab.e3, W)
    )


def _queue_length(t_final: float, hold: float, delay: float, max_steps: int) -> int:
    """Inputs in flight at once, at most (the kernel's delay queue): those sampled within one
    delay, and never more than the samples of the whole horizon or one per attempted step."""
    if hold == 0:
        return 1
    horizon = (t_final * (1 + 1e-12) + 1e-12) / hold + 1  # may be inf: hold = 1e-300
    return math.ceil(min(delay / hold, horizon, max_steps + 1.0)) + 2


#: requests below this many bytes are not checked against the machine's memory (reading it costs
#: more than a short simulation)
SMALL_REQUEST = 2**26


def _request(n: int, n_out: int, n_all: int, n_params: int, n_queue: int, n_rows: int) -> tuple[int, int, int]:
    """The elements a batch asks for: (outputs, per-trajectory rows, one thread's kernel scratch)."""
    outputs = n * n_out * (n_all + N_INPUTS)  # states and inputs at every output time
    rows = n * (n_all + n_params + 3 * N_STATES + 4 * N_INPUTS + K.n_metrics(N_INPUTS, N_STATES) + 6)
    work = (n_rows + 10) * n_all + 6 * N_INPUTS + 3 + n_params + n_queue * (1 + N_INPUTS)  # kernel.workspace_size
    return outputs, rows, work


def _small_request(n: int, n_out: int, n_all: int, n_params: int, n_queue: int, n_rows: int) -> bool:
    """Whether a batch asks for less than SMALL_REQUEST bytes (then no memory check is done):
    this depends on the sizes alone, so a Simulator decides it once per batch size."""
    outputs, rows, work = _request(n, n_out, n_all, n_params, n_queue, n_rows)
    return 8.0 * (2 * outputs + rows + 64 * work) < SMALL_REQUEST


def _check_memory(n: int, n_out: int, n_all: int, n_params: int, n_queue: int, n_rows: int) -> None:
    """Refuse a batch whose arrays would not fit in memory, before allocating any of them: the
    outputs (counted twice: results are copied on their way out), the per-trajectory rows, and
    the kernel's scratch of each thread (n_rows: its rows of stages and dense-output coefficients)."""
    if _small_request(n, n_out, n_all, n_params, n_queue, n_rows):
        return
    outputs, rows, work = _request(n, n_out, n_all, n_params, n_queue, n_rows)
    work *= max(1, num_threads())
    check_memory(
        f"a batch of {n} trajectories (x0) x {n_out} output times (t_eval)",
        8.0 * (2 * outputs + rows + work),
        "give fewer output times (t_eval=[t_final] keeps only the final state), simulate the batch in "
        "parts, or lower max_steps when delay/hold is large",
    )


#: a batch size's output arrays are copied from filled templates (kept by the Simulator) when
#: they take at most this many bytes together: a copy of small arrays costs less than np.full
TEMPLATE_BYTES = 2**18


class _Plan:
    """What a Simulator prepares once per batch size n: the per-trajectory rows, whether the
    memory check can be skipped (it depends on the sizes alone), and, for small outputs, filled
    templates of the output arrays, copied at each run."""

    __slots__ = ("outputs", "rows", "small", "templates")

    def __init__(self, rows: tuple, small: bool, outputs: tuple, templates):
        self.rows, self.small, self.outputs, self.templates = rows, small, outputs, templates

    def fresh_outputs(self) -> tuple:
        """Y_OUT, U_OUT, METRICS, COUNTS, STATUS, T_END for one run, filled as the kernel expects."""
        if self.templates is not None:
            return tuple(a.copy() for a in self.templates)
        return tuple(_filled(shape, value, dtype) for shape, value, dtype in self.outputs)


#: an output array of at least this many bytes is filled by the kernel's threads, each a part
#: (see _filled)
PARALLEL_FILL_BYTES = 2**26


def _filled(shape, value, dtype) -> np.ndarray:
    """np.full(shape, value, dtype), filled in parts along the first axis by num_threads()
    threads when it takes PARALLEL_FILL_BYTES or more (numpy's fill releases the GIL). Filling
    is the first touch of fresh memory, whose page faults are most of the cost of a large
    output, and threads take them in parallel (``python benchmarks/investigations/fill.py``
    measures np.full against this fill, each in a fresh process)."""
    a = np.empty(shape, dtype=dtype)
    nt = num_threads() if a.nbytes >= PARALLEL_FILL_BYTES else 1  # asked only where it matters
    if nt < 2 or a.shape[0] < nt:
        a.fill(value)
        return a
    n = a.shape[0]
    parts = [a[k * n // nt : (k + 1) * n // nt] for k in range(nt)]
    threads = [threading.Thread(target=part.fill, args=(value,), daemon=True) for part in parts[1:]]
    for t in threads:
        t.start()
    parts[0].fill(value)
    for t in threads:
        t.join()
    return a


def make_plan(sim, n: int) -> _Plan:
    """A Simulator's (sim) PP, CP, XREF, UREF, NOISE for n trajectories (read-only for the kernel), the memory
    decision and the output templates: built once per n (kept for small batches only)."""
    ctrl = sim.controller
    PP = _c(np.column_stack([np.broadcast_to(sim._eps, n), np.broadcast_to(sim._g, n), np.broadcast_to(sim._d, n)]))
    CP = _c(np.broadcast_to(sim._params, (n, sim._params.size)))
    XREF = _c(np.broadcast_to(ctrl.reference_state, (n, N_STATES)))
    UREF = _c(np.stack([PP[:, 1], np.zeros(n)], axis=-1))
    seeds = np.random.SeedSequence(sim._noise_seed).generate_state(n) if np.any(sim._sigma > 0) else np.zeros(n)
    NOISE = _c(np.column_stack([seeds.astype(np.float64), np.broadcast_to(sim._sigma, (n, N_STATES))]))
    for a in (PP, CP, XREF, UREF, NOISE):
        a.setflags(write=False)
    n_all, M = N_STATES + ctrl.n_states, sim._grid.size
    small = _small_request(n, M, n_all, sim._params.size, sim._n_queue, sim._work_rows)
    # (shape, fill, dtype) of Y_OUT, U_OUT, METRICS, COUNTS, STATUS, T_END
    outputs = (
        ((n, M, n_all), np.nan, np.float64),
        ((n, M, N_INPUTS), np.nan, np.float64),
        ((n, K.n_metrics(N_INPUTS, N_STATES)), 0, np.float64),
        ((n, 3), 0, np.int64),
        ((n,), 0, np.int64),
        ((n,), 0, np.float64),
    )
    plan = _Plan((PP, CP, XREF, UREF, NOISE), small, outputs, None)
    if sum(8 * math.prod(shape) for shape, _, _ in outputs) <= TEMPLATE_BYTES:
        plan.templates = plan.fresh_outputs()
    if n <= 4096:  # kept for small batches only (a large one is built in a fraction of its run)
        if len(sim._plans) > 8:
            sim._plans.clear()
        sim._plans[n] = plan
    return plan
