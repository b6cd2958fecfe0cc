"""One lane-kernel driver per built-in controller: the generic lane stepper
(:func:`pvtol.integrators.lanes.solve_lanes`) with the plant's field and the controller's law
named as module globals, so that numba specializes it with direct calls, inlined into the lane
loops, and caches the result (see pvtol.integrators.lanes). Each driver is compiled, or loaded
from the cache, on its first use only: a command compiles the controllers it runs.

To add a built-in controller, add a driver below (the same three lines) and an entry in DRIVERS.
"""

from __future__ import annotations

import concurrent.futures

import numba

from .._jit import jit
from ..controllers.bounded import bounded_law
from ..controllers.flatness import flatness_law
from ..controllers.hauser import hauser_law
from ..controllers.lqr import lqr_law
from ..controllers.olfati_saber import olfati_saber_law
from ..controllers.paper import paper_law
from ..controllers.paper_eps import paper_eps_law
from ..controllers.teel import teel_law
from ..integrators.lanes import CHUNK, LANES, LANES_SIG, solve_chunks
from ..model.dynamics import field


@jit(LANES_SIG, error_model="numpy", nogil=True)
def paper(fa, la, A, b, c, e, e3, W, fo, io, Y0, t, PP, CP, lo, hi, XR, UR, Y, U, M, C, S, T, size, k0, step):
    solve_chunks(field, paper_law, fa, la, A, b, c, e, e3, W, fo, io, Y0, t, PP, CP, lo, hi, XR, UR, Y, U, M, C, S, T,
                 size, k0, step)


@jit(LANES_SIG, error_model="numpy", nogil=True)
def paper_eps(fa, la, A, b, c, e, e3, W, fo, io, Y0, t, PP, CP, lo, hi, XR, UR, Y, U, M, C, S, T, size, k0, step):
    solve_chunks(field, paper_eps_law, fa, la, A, b, c, e, e3, W, fo, io, Y0, t, PP, CP, lo, hi, XR, UR, Y, U, M, C, S, T,
                 size, k0, step)


@jit(LANES_SIG, error_model="numpy", nogil=True)
def lqr(fa, la, A, b, c, e, e3, W, fo, io, Y0, t, PP, CP, lo, hi, XR, UR, Y, U, M, C, S, T, size, k0, step):
    solve_chunks(field, lqr_law, fa, la, A, b, c, e, e3, W, fo, io, Y0, t, PP, CP, lo, hi, XR, UR, Y, U, M, C, S, T,
                 size, k0, step)


@jit(LANES_SIG, error_model="numpy", nogil=True)
def olfati_saber(fa, la, A, b, c, e, e3, W, fo, io, Y0, t, PP, CP, lo, hi, XR, UR, Y, U, M, C, S, T, size, k0, step):
    solve_chunks(field, olfati_saber_law, fa, la, A, b, c, e, e3, W, fo, io, Y0, t, PP, CP, lo, hi, XR, UR, Y, U, M, C, S, T,
                 size, k0, step)


@jit(LANES_SIG, error_model="numpy", nogil=True)
def hauser(fa, la, A, b, c, e, e3, W, fo, io, Y0, t, PP, CP, lo, hi, XR, UR, Y, U, M, C, S, T, size, k0, step):
    solve_chunks(field, hauser_law, fa, la, A, b, c, e, e3, W, fo, io, Y0, t, PP, CP, lo, hi, XR, UR, Y, U, M, C, S, T,
                 size, k0, step)


@jit(LANES_SIG, error_model="numpy", nogil=True)
def flatness(fa, la, A, b, c, e, e3, W, fo, io, Y0, t, PP, CP, lo, hi, XR, UR, Y, U, M, C, S, T, size, k0, step):
    solve_chunks(field, flatness_law, fa, la, A, b, c, e, e3, W, fo, io, Y0, t, PP, CP, lo, hi, XR, UR, Y, U, M, C, S, T,
                 size, k0, step)


@jit(LANES_SIG, error_model="numpy", nogil=True)
def teel(fa, la, A, b, c, e, e3, W, fo, io, Y0, t, PP, CP, lo, hi, XR, UR, Y, U, M, C, S, T, size, k0, step):
    solve_chunks(field, teel_law, fa, la, A, b, c, e, e3, W, fo, io, Y0, t, PP, CP, lo, hi, XR, UR, Y, U, M, C, S, T,
                 size, k0, step)


@jit(LANES_SIG, error_model="numpy", nogil=True)
def bounded(fa, la, A, b, c, e, e3, W, fo, io, Y0, t, PP, CP, lo, hi, XR, UR, Y, U, M, C, S, T, size, k0, step):
    solve_chunks(field, bounded_law, fa, la, A, b, c, e, e3, W, fo, io, Y0, t, PP, CP, lo, hi, XR, UR, Y, U, M, C, S, T,
                 size, k0, step)


#: the lane driver of each built-in law (by identity: a subclass with its own law is not here)
DRIVERS = {id(paper_law): paper, id(paper_eps_law): paper_eps, id(lqr_law): lqr, id(olfati_saber_law): olfati_saber,
           id(hauser_law): hauser, id(flatness_law): flatness, id(teel_law): teel, id(bounded_law): bounded}


def driver_for(law):
    """The lane driver of a compiled law, or None (then the scalar kernel runs it)."""
    return DRIVERS.get(id(law))


_POOL: list = []


def run(driver, args: tuple, n: int) -> None:
    """Run a lane driver over a batch of n trajectories: in this thread when one set of lanes
    holds them, else in chunks (of up to CHUNK trajectories, at least four per thread) dealt out
    in turn to numba's number of threads (the drivers release the GIL)."""
    from ..integrators.kernel import entry_point

    call = entry_point(driver)
    n_threads = numba.config.NUMBA_NUM_THREADS  # as numba's own parallel code (NUMBA_NUM_THREADS)
    threads = min(n_threads, (n + LANES - 1) // LANES)
    if threads <= 1:
        call(*args, max(n, 1), 0, 1)
        return
    size = min(CHUNK, max(LANES, -(-n // (4 * threads))))
    if not _POOL:
        _POOL.append(concurrent.futures.ThreadPoolExecutor(n_threads, thread_name_prefix="pvtol-lanes"))
    from .._interrupt import held

    with held():  # a Ctrl-C waits until every thread has returned
        futures = [_POOL[0].submit(call, *args, size, k, threads) for k in range(1, threads)]
        call(*args, size, 0, threads)
        for f in futures:
            f.result()
