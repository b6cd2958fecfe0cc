"""One lane-kernel driver per built-in controller: the lane stepper
(`pvtol.integrators.lanes.solve_lanes`) specialized for the plant's field and the
controller's law, so that numba calls them directly, inlined into the lane loops, and caches the
result under the driver's name (pvtol.integrators.lanes.specialized). Each driver is compiled,
or loaded from the cache, on its first use only: a command compiles the controllers it runs.

To add a built-in controller, add its law to DRIVERS.
"""

from __future__ import annotations

import concurrent.futures

import numba
import numpy as np

from .._jit import jit, num_threads, with_callees
from ..controllers import bounded, flatness, hauser, lqr, olfati_saber, paper, paper_eps, teel
from ..integrators.lanes import CHUNK, LANES, lane_workspace, specialized
from ..model import dynamics
from ..model.params import ANGLE_STATE

#: the inlined copies made so far, by id of the compiled function
_INLINED: dict = {}


def inlined(disp):
    """A copy of the compiled function `disp` that numba inlines into its caller (inline="always"),
    with every compiled function it calls (a global of its module) inlined in turn: the same
    Python function (same code, same source file), so the equations stay written once.

    Why: LLVM does not inline a law into the lane loop by itself (with its array arguments it is
    above LLVM's inlining threshold), and a call in the loop keeps it from being vectorized."""
    key = id(disp)
    if key not in _INLINED:
        _INLINED[key] = jit(inline="always", error_model="numpy")(with_callees(disp, inlined))
    return _INLINED[key]


field = inlined(dynamics.field)


def _given(func):
    """A plain function that compiled code inlines (pvtol._jit.inline_source) as a dispatcher
    numba inlines: the lane kernel takes its field and law as dispatcher arguments."""
    return jit(inline="always", error_model="numpy")(func)


#: The laws whose driver computes sin θ and cos θ once per evaluation, for the law and the field
#: (pvtol.integrators.lanes._eval_lanes_given), where each would compute its own (88 flops apiece
#: of the paper's 232 per evaluation; the same bits). By the law's identity: (the field's variant
#: and the law's that take them, the state they are of). To add a law, write its compiled law as
#: the sine and cosine of θ handed to a plain variant taking them (pvtol.controllers.paper).
TRIG_GIVEN = {id(paper.paper_law): (_given(dynamics.field_given), _given(paper.paper_law_given), ANGLE_STATE)}


def _driver(name: str, law):
    return specialized(field, inlined(law), f"{name}_driver", TRIG_GIVEN.get(id(law)))


#: the lane driver of each built-in law, by the law's identity (a subclass with its own law is
#: not here): the lane kernel specialized for it, compiled (or loaded from the cache) on first use
DRIVERS = {
    id(law): _driver(name, law)
    for name, law in [
        ("paper", paper.paper_law),
        ("paper_eps", paper_eps.paper_eps_law),
        ("lqr", lqr.lqr_law),
        ("olfati_saber", olfati_saber.olfati_saber_law),
        ("hauser", hauser.hauser_law),
        ("flatness", flatness.flatness_law),
        ("teel", teel.teel_law),
        ("bounded", bounded.bounded_law),
    ]
}
paper_driver = DRIVERS[id(paper.paper_law)]


def driver_for(law):
    """The lane driver of a compiled law, or None (then the scalar kernel runs it)."""
    return DRIVERS.get(id(law))


_POOL: list = []


def run(driver, args: tuple, n: int) -> None:
    """Run a lane driver over a batch of n trajectories: in this thread when one set of lanes
    holds them, else in chunks (of up to CHUNK trajectories, at least four per thread) that
    numba's number of threads take as they need them (a shared counter; the drivers release
    the GIL). ``args``: the driver's arguments up to T_END; each thread gets its own scratch
    (lane_workspace)."""
    from ..integrators.kernel import entry_point

    call = entry_point(driver)
    _, _, A, b, _, _, _, W, _, _, Y0, _, PP, CP, lo = args[:15]  # as the drivers name them (LANES_SIG)
    size_work = lane_workspace(Y0.shape[1], A.shape[0], lo.size, PP.shape[1], CP.shape[1], W.shape[0], b.size)

    def scratch():
        return np.empty(size_work)

    threads = min(num_threads(), (n + LANES - 1) // LANES)
    taken = np.zeros(1, dtype=np.int64)  # the chunks the threads have taken (solve_lanes' NEXT)
    if threads <= 1:
        call(*args, scratch(), max(n, 1), taken)
        return
    size = min(CHUNK, max(LANES, -(-n // (4 * threads))))
    if not _POOL:
        _POOL.append(
            concurrent.futures.ThreadPoolExecutor(numba.config.NUMBA_NUM_THREADS, thread_name_prefix="pvtol-lanes")
        )
    from .._interrupt import held

    with held():  # a Ctrl-C waits until every thread has returned
        futures = [_POOL[0].submit(call, *args, scratch(), size, taken) for _ in range(1, threads)]
        call(*args, scratch(), size, taken)
        for f in futures:
            f.result()
