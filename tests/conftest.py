"""Shared helpers of the library tests: hypothesis settings, scipy references, sympy shims."""

from __future__ import annotations

import os
import sys

os.environ.setdefault("MPLBACKEND", "Agg")  # the figures are drawn headless (before matplotlib is imported)

import numpy as np
import pytest
from fuzzing import hostile  # noqa: F401 - the fuzz suites' fixture of hostile file-system objects
from hypothesis import HealthCheck, settings

import pvtol
from pvtol import _jit
from pvtol.controllers.paper import paper_terms
from pvtol.model.dynamics import accelerations

# Examples are few (each may run a simulation) and never timed: the first call of a compiled
# function can take seconds to load from numba's cache.
_QUIET = [HealthCheck.too_slow, HealthCheck.function_scoped_fixture]
settings.register_profile("pvtol", max_examples=25, deadline=None, suppress_health_check=_QUIET)
settings.register_profile("stress", max_examples=500, deadline=None, suppress_health_check=_QUIET)
settings.load_profile(os.environ.get("PVTOL_HYPOTHESIS_PROFILE", "pvtol"))  # "stress": many more examples

PAPER_X0 = np.array(pvtol.PAPER_X0)
MIRROR = np.array([-1.0, 1.0, -1.0, -1.0, 1.0, -1.0])  # (x, y, θ, ẋ, ẏ, θ̇) → (−x, y, −θ, −ẋ, ẏ, −θ̇)


def closed_loop_rhs(eps: float = 0.0, gravity: float = 1.0, controller: pvtol.PaperController | None = None):
    """f(t, s) of plant (1) under the paper's law, for scipy: written from the package's two
    compiled building blocks (the law's terms and the plant's accelerations), not from the
    kernel, so a scipy integration of it is an independent reference for the simulator."""
    ctrl = controller or pvtol.PaperController()
    p = tuple(float(v) for v in ctrl.params_array())

    def rhs(t, s):
        u1, u2 = paper_terms(s[0], s[1], s[2], s[3], s[4], s[5], *p)[:2]
        xdd, ydd, thdd = accelerations(s[2], u1, u2, eps, gravity)
        return np.array([s[3], s[4], s[5], xdd, ydd, thdd])

    return rhs


def scipy_reference(x0, t_eval, *, eps=0.0, gravity=1.0, controller=None, rtol=1e-12, atol=1e-12):
    """States (M, 6) at t_eval by scipy's DOP853 at tight tolerance."""
    from scipy.integrate import solve_ivp

    t_eval = np.asarray(t_eval, dtype=float)
    sol = solve_ivp(
        closed_loop_rhs(eps, gravity, controller),
        (0.0, float(t_eval[-1])),
        np.asarray(x0, float),
        method="DOP853",
        t_eval=t_eval,
        rtol=rtol,
        atol=atol,
    )
    assert sol.success, sol.message
    return sol.y.T


def scipy_dop853_steps(x0, t_final, *, eps=0.0, rtol, atol) -> int:
    """Accepted steps of scipy's DOP853 over [0, t_final] on the closed loop."""
    from scipy.integrate import DOP853

    solver = DOP853(closed_loop_rhs(eps), 0.0, np.asarray(x0, float), t_final, rtol=rtol, atol=atol)
    steps = 0
    while solver.status == "running":
        msg = solver.step()
        assert msg is None, msg
        steps += 1
    return steps


# ---------------------------------------------------------------- sympy


class SympyNumpy:
    """Stands in for ``np`` in the globals of a package function's ``py_func``, so the package's
    own source is evaluated on sympy expressions (a proof about that code, not a re-typed copy)."""

    def __init__(self):
        import sympy

        self.sin, self.cos, self.tan, self.sqrt = sympy.sin, sympy.cos, sympy.tan, sympy.sqrt
        self.pi = sympy.pi

    def sincos(self, x):  # pvtol._trig's
        return self.sin(x), self.cos(x)


def symbolic(func):
    """``func.py_func`` with ``np`` and ``trig`` (pvtol._trig) re-bound to sympy's functions, and
    every compiled helper it calls re-bound the same way (pvtol._jit.with_callees)."""
    return _jit.with_callees(func, symbolic, np=SympyNumpy(), trig=SympyNumpy())


#: one line per large fault-injection test (what it tried and what happened), shown at the end
REPORTED: list[str] = []


def numba_cpu_features() -> list[str]:
    """The CPU features numba compiles for ("+avx2", "-avx512f", ...): the host's, unless
    NUMBA_CPU_FEATURES names others (NUMBA_CPU_NAME=generic: none). The tests that read the
    generated x86 assembly skip without "+avx" (another CPU, or numba told to target one)."""
    import llvmlite.binding as ll
    from numba import config

    features = config.CPU_FEATURES if config.CPU_FEATURES is not None else ll.get_host_cpu_features().flatten()
    return features.split(",")


def report(line: str) -> None:
    """Record a test's counts for the run's closing summary (and print them, for ``-s``)."""
    REPORTED.append(line)
    print(line)


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    """The counts of the large fault runs (-m faults) and fuzz run (-m fuzz); the fuzz counts are
    also kept in the pytest cache (pvtol/fuzz)."""
    import fuzzing

    if REPORTED:
        terminalreporter.section("fault counts")
        for line in REPORTED:
            terminalreporter.write_line(line)
    if not fuzzing.large_run(config) or not fuzzing.REPORT:
        return
    tr = terminalreporter
    tr.section("fuzz counts")
    for suite, counts in fuzzing.REPORT.items():
        shown = ("cases", "valid", "invalid", "edge", *fuzzing.CATEGORIES.get(suite, ()))
        extra = sorted(set(counts) - set(shown))  # a category a suite does not list: shown too
        tr.write_line(f"{suite}: " + ", ".join(f"{k} {counts.get(k, 0)}" for k in (*shown, *extra)))
        kinds = fuzzing.KINDS.get(suite)
        if kinds:
            tr.write_line("  by type: " + ", ".join(f"{k} {v}" for k, v in kinds.most_common()))
        for category, examples in fuzzing.EXAMPLES.get(suite, {}).items():
            for text in examples:
                tr.write_line(f"  {category}: {text}")
    if getattr(config, "cache", None) is not None:  # not with -p no:cacheprovider
        config.cache.set("pvtol/fuzz", {s: dict(c) for s, c in fuzzing.REPORT.items()})


@pytest.fixture(autouse=True)
def _close_figures():
    """Every pyplot figure a test opened is closed after it (the plot functions return pyplot-managed
    figures); a test that checks for open figures does so before this runs."""
    yield
    plt = sys.modules.get("matplotlib.pyplot")
    if plt is not None:
        plt.close("all")


@pytest.fixture
def rng():
    return np.random.default_rng(20020721)


# ---------------------------------------------------------------- damaged results-folder chunks

#: the ways a chunk file gets damaged on disk, by a copy or by a hand edit
CHUNK_DAMAGE = (
    "truncated",
    "empty",
    "flipped bytes",
    "wrong keys",
    "wrong shape",
    "another chunk's file",
    "code out of range",
)


def npz_arrays(source) -> dict:
    """Every array of an .npz file (a path or bytes)."""
    import io

    with np.load(io.BytesIO(source) if isinstance(source, bytes) else source) as f:
        return {k: f[k] for k in f.files}


def npz_bytes(arrays: dict) -> bytes:
    import io

    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def damage_chunk(kind: str, path, other) -> dict | None:
    """Damage the chunk file at ``path`` (kind from CHUNK_DAMAGE; ``other``: another chunk's file
    with as many rows). Returns the arrays the file now holds when it is still an archive."""
    raw = path.read_bytes()
    if kind == "truncated":
        path.write_bytes(raw[: len(raw) // 3])
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "flipped bytes":
        b = bytearray(raw)
        for k in range(40, len(b), max(1, len(b) // 7)):
            b[k] ^= 0x55
        path.write_bytes(bytes(b))
    else:
        arrays = npz_arrays(other if kind == "another chunk's file" else path)
        key = next(k for k in ("status", "example_outcome") if k in arrays)  # an array with a domain
        if kind == "wrong keys":
            arrays["other"] = arrays.pop(key)
        elif kind == "wrong shape":
            arrays[key] = arrays[key][:-1] if len(arrays[key]) > 1 else np.concatenate([arrays[key]] * 2)
        elif kind == "code out of range":
            arrays[key] = arrays[key] + 7
        elif kind != "another chunk's file":
            raise ValueError(kind)
        path.write_bytes(npz_bytes(arrays))
        return arrays
    return None
