"""The step policy (pvtol.integrators.policy) is written once: its constants live only there, both
kernels call its functions, and the lane kernel and the scalar kernel, sharing them, give the same
bits on a batch that takes every branch of it (rejects, the step limit, divergence, leaving the
domain, settling inside a step)."""

from __future__ import annotations

import ast
import inspect
import math
from pathlib import Path

import numpy as np
import pytest

from pvtol import Simulator
from pvtol.integrators import kernel, lanes, policy
from pvtol.simulation import core

SRC = Path(policy.__file__).parent
STATUSES = {"FINISHED", "CONVERGED", "DIVERGED", "LEFT_DOMAIN", "STEP_LIMIT", "RUNNING"}
#: the policy's constants (upper-case numbers of the module, the status codes aside)
CONSTANTS = {
    k: v
    for k, v in vars(policy).items()
    if k.isupper() and k not in STATUSES and isinstance(v, (int, float)) and not isinstance(v, bool)
}
#: the float literals the kernels may hold: zeros, ones, and the 2 of 2π in the angle's wrap
ALLOWED = {0.0, 1.0, 2.0}
#: what both kernels decide through the policy
SHARED = {
    "termination",
    "next_step",
    "accepted",
    "attempt_error",
    "gives_up",
    "step_underflow",
    "clip_step",
    "time_tolerance",
    "error_exponent",
    "given_first_step",
    "input_metrics",
    "input_bounds",
    "state_metrics",
    "add_effort",
    "settle_update",
    "settles_in_step",
    "settled",
    "refine_crossing",
    "settling_time",
    "crossing_found",
    "crossing_hit",
    "crossing_tau",
    "crossing_bracket",
    "error_scale",
    "error_from_sums",
    "due",
    "inside",
}


def _numbers(path):
    tree = ast.parse(path.read_text())
    return [
        (n.value, n.lineno)
        for n in ast.walk(tree)
        if isinstance(n, ast.Constant) and isinstance(n.value, (int, float)) and not isinstance(n.value, bool)
    ]


@pytest.mark.parametrize("name", ["kernel.py", "lanes.py"])
def test_the_kernels_hold_no_constant_of_the_policy(name):
    """No float literal but 0, 1 and 2 in either kernel's source, and none of the policy's integer
    constants: a tolerance or a factor changed in policy.py changes both kernels, and cannot be
    changed in one of them alone."""
    numbers = _numbers(SRC / name)
    floats = {(v, line) for v, line in numbers if isinstance(v, float) and v not in ALLOWED}
    assert not floats, f"{name}: float literals (value, line) that belong in policy.py: {sorted(floats)}"
    ints = {v for k, v in CONSTANTS.items() if isinstance(v, int)}
    found = {(v, line) for v, line in numbers if isinstance(v, int) and v in ints}
    assert not found, f"{name}: the policy's integer constants written as literals: {sorted(found)}"


def test_every_constant_of_the_policy_is_used_by_name_once_defined():
    """Each constant is assigned once in policy.py and read by name in its functions (and the
    functions hold no float literal of another constant's value: 0, 0.5 and 1 aside)."""
    tree = ast.parse((SRC / "policy.py").read_text())
    assigned = [
        t.id
        for node in tree.body
        if isinstance(node, ast.Assign)
        for t in ast.walk(node)
        if isinstance(t, ast.Name) and isinstance(t.ctx, ast.Store)
    ]
    for name in CONSTANTS:
        assert assigned.count(name) == 1, name
    loads = {
        n.id
        for f in tree.body
        if isinstance(f, ast.FunctionDef)
        for n in ast.walk(f)
        if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Load)
    }
    assert set(CONSTANTS) <= loads, set(CONSTANTS) - loads
    values = {v for k, v in CONSTANTS.items() if isinstance(v, float)} - {0.5, 1.0}
    in_functions = {
        n.value
        for f in tree.body
        if isinstance(f, ast.FunctionDef)
        for n in ast.walk(f)
        if isinstance(n, ast.Constant) and isinstance(n.value, float)
    }
    assert not (in_functions & values), in_functions & values


def test_both_kernels_call_the_policy():
    """solve_one and the lane kernel reach the policy's functions by name (the lane kernel through
    its per-lane helpers), and neither module defines its own."""

    def names(func):
        return set(func.__code__.co_names)

    scalar = names(kernel.solve_one.py_func) | names(kernel._crossing.py_func) | names(kernel._error_norm.py_func)
    lane = set().union(
        *(
            names(f.py_func if hasattr(f, "py_func") else f)
            for f in (
                lanes.solve_lanes,
                lanes._finish,
                lanes._refine_next,
                lanes._refine_probe,
                lanes._error_lanes,
                lanes._start,
            )
        )
    )
    assert scalar >= SHARED, SHARED - scalar
    assert lane >= SHARED, SHARED - lane
    for module in (kernel, lanes):
        own = {
            n
            for n, f in vars(module).items()
            if inspect.isfunction(getattr(f, "py_func", None)) and f.py_func.__module__ == module.__name__
        }
        assert not (own & SHARED), (module.__name__, own & SHARED)
        for n in SHARED & set(vars(module)):
            assert getattr(module, n) is getattr(policy, n), (module.__name__, n)


def test_the_step_size_rule_is_the_documented_one():
    """The module docstring's equations, on the functions as plain Python."""
    p = -1.0 / 8
    step = policy.next_step.py_func
    assert step(2.0, 0.0, p, False, False) == 2.0 * policy.MAX_FACTOR
    assert step(2.0, 1e-30, p, False, False) == 2.0 * policy.MAX_FACTOR  # the growth is capped
    assert step(2.0, 1e-30, p, True, False) == 2.0 * policy.MAX_FACTOR_AFTER_REJECT
    err = 0.3
    assert step(2.0, err, p, False, False) == 2.0 * min(
        policy.MAX_FACTOR, policy.SAFETY * (1.0 / math.sqrt(math.sqrt(math.sqrt(err))))
    )
    assert step(2.0, 1e30, p, False, False) == 2.0 * policy.MIN_FACTOR  # the shrink is capped
    assert step(2.0, 3.0, p, False, False) == 2.0 * max(policy.MIN_FACTOR, policy.SAFETY * 3.0**p)
    assert step(2.0, np.inf, p, False, True) == policy.FAILED_FACTOR * 2.0
    assert policy.attempt_error.py_func(True, 0.5) == np.inf
    assert policy.attempt_error.py_func(False, np.nan) == np.inf
    assert policy.accepted.py_func(1.0) and not policy.accepted.py_func(np.nextafter(1.0, 2.0))
    assert policy.error_exponent.py_func(7, True) == p and policy.error_exponent.py_func(4, False) == 0.0
    # a step that would end just short of the stop ends on it; a shorter one keeps its size
    assert policy.clip_step.py_func(1.0, 1.0 - 1e-12, 2.0) == (1.0, 2.0)
    assert policy.clip_step.py_func(1.0, 0.5, 2.0) == (0.5, 1.5)
    assert policy.step_underflow.py_func(0.9e-12, 0.5) and not policy.step_underflow.py_func(1.1e-12, 0.5)
    assert policy.step_underflow.py_func(1.9e-12, 2.0) and not policy.step_underflow.py_func(2.1e-12, 2.0)
    assert policy.gives_up.py_func(1.0, 0.0, 10, 10) and not policy.gives_up.py_func(1.0, 0.0, 9, 10)


def test_the_termination_order():
    """Diverged before converged before finished before the step limit."""
    term = policy.termination.py_func
    tiny = policy.time_tolerance.py_func(10.0)
    assert tiny == policy.TIME_TOL * 10.0
    # (norm, t, attempts) with converge_tol 0.1, diverge_bound 5, t_final 10, max_steps 100
    cases = [
        ((np.nan, 10.0, 100), policy.DIVERGED),
        ((6.0, 10.0, 100), policy.DIVERGED),
        ((0.05, 10.0, 100), policy.CONVERGED),
        ((1.0, 10.0 - tiny, 100), policy.FINISHED),
        ((1.0, 5.0, 100), policy.STEP_LIMIT),
        ((1.0, 5.0, 99), policy.RUNNING),
    ]
    for (norm, t, n), status in cases:
        assert term(norm, t, n, 0.1, 5.0, 10.0, tiny, 100) == status, (norm, t, n)
    assert term(0.0, 5.0, 1, 0.0, 5.0, 10.0, tiny, 100) == policy.RUNNING  # converge_tol 0: never


def test_the_metrics_and_the_settling_record():
    effort = policy.add_effort.py_func
    assert effort(1.0, 2.0, 4.0, 1.0, 0.0, False) == 1.0  # the first point adds nothing
    assert effort(1.0, 2.0, 4.0, 1.0, 1.5, False) == 1.0 + 0.5 * 6.0 * 0.5  # trapezoid
    assert effort(1.0, 2.0, 4.0, 1.0, 1.5, True) == 1.0 + 2.0 * 0.5  # held input
    m = np.array([0.0, 0.0, 1.0, 1.0, 0.0, 0.0])
    q = policy.input_metrics.py_func(np.array([2.0, -1.0]), np.array([1.0, 0.0]), m, 2)
    assert q == 2.0 and list(m[:4]) == [2.0, 0.0, 1.0, -1.0]
    policy.state_metrics.py_func(np.array([-3.0, 0.5]), m, 4, 2)
    assert list(m[4:]) == [3.0, 0.5]
    upd = policy.settle_update.py_func
    assert upd(0.2, 0.1, True, 3.0, 4.0) == (False, 3.0)  # above: not below any more
    assert upd(0.05, 0.1, False, 3.0, 4.0) == (True, 4.0)  # falls below: a new entry time
    assert upd(0.05, 0.1, True, 3.0, 4.0) == (True, 3.0)  # stays below
    assert policy.settles_in_step.py_func(0.1, 0.05, 0.1) and not policy.settles_in_step.py_func(0.09, 0.05, 0.1)
    assert not policy.settled.py_func(True, policy.DIVERGED) and policy.settled.py_func(True, policy.STEP_LIMIT)
    assert np.isnan(policy.settling_time.py_func(False, 2.0)) and policy.settling_time.py_func(True, 2.0) == 2.0
    assert policy.crossing_found.py_func(0.0, 1.0, 0.0, policy.CROSSING_PROBES)
    assert policy.crossing_found.py_func(0.0, 1e-14, 0.0, 0) and not policy.crossing_found.py_func(0.0, 1e-12, 0.0, 0)
    assert policy.crossing_hit.py_func(1e-10, 0.1) and not policy.crossing_hit.py_func(1e-9, 0.1)


# a batch that takes every branch of the policy at once: rejects (loose tolerance), divergence,
# the domain's edge, the step limit, settling inside a step, early stop
EVERY_BRANCH = {
    "t_final": 12.0,
    "rtol": 1e-4,
    "atol": 1e-6,
    "diverge_bound": 8.0,
    "settle_tol": 0.3,
    "converge_tol": 0.02,
    "max_steps": 60,
    "eps": 0.3,
    "u_max": [3.0, 2.0],
    "u_min": [0.1, -2.0],
}


def test_the_lane_kernel_is_the_scalar_kernel_on_every_branch_of_the_policy(monkeypatch):
    monkeypatch.setattr(core, "LANE_MIN_BATCH", 8)
    lo = np.array([-5, -5, -np.pi / 3, -3, -3, -1.0])
    X = lo + (-2 * lo) * np.random.default_rng(11).random((48, 6))
    X[3, 2] = 1.5707  # at the edge of the law's domain
    X[4, 2], X[4, 5] = 1.56, 2.0  # near it, turning towards it
    X[5] = 0.01 * X[5]  # near the target: converges early
    lane = Simulator(**EVERY_BRANCH)
    assert lane._lane_driver is not None
    scalar = Simulator(**EVERY_BRANCH)
    scalar._lane_driver = None
    a, b = lane.run(X), scalar.run(X)
    for f in ("states_all", "inputs_all", "metrics", "counts", "status_codes", "end_times"):
        assert np.array_equal(getattr(a, f), getattr(b, f), equal_nan=True), f
    assert {"finished", "converged", "diverged", "left_domain", "step_limit"} <= set(a.status_names)
    assert a.counts[:, kernel.C_REJECTED].sum() > 0
    t_settle = a.settling_time
    assert np.any(np.isfinite(t_settle) & ~np.isin(t_settle, a.t))  # refined inside a step
