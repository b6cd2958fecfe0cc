"""Fuzz the public Python API: every exception is pvtol.PvtolInputError, bad input never passes.

Each entry point has a table: for every argument, values that are valid (small, so that a valid
call takes a second at most) and values that are not (NaN, inf, strings that look like numbers,
booleans, complex numbers, wrong shapes, empty arrays, integers beyond the float range, unknown
names, NaN targets, ...). A case takes valid values, replaces none, one or two by bad ones, and
calls. Rules between arguments (dt only with rk4, noise needs hold, ...) are written once here,
independently of the package's code. Then:

- a call with a bad value must raise PvtolInputError (never return: no silent coercion),
- a call with valid values must return (and its result must be usable),
- any exception must be PvtolInputError: no ValueError from inside a helper, no OverflowError,
  IndexError, AttributeError, LinAlgError, AxisError, ...

SimulationResult.load gets hostile files: empty, truncated, flipped bytes, not a zip, a folder,
a FIFO, a device, wrong keys, non-integral or unknown status codes, NaN states marked finished,
unsorted or duplicate times, metadata inconsistent with the arrays.

Default run: FUZZ_DEFAULT cases per entry point. ``pytest -m fuzz``: FUZZ_CASES in all, counted.
"""

from __future__ import annotations

import io
import json
import math
import os
import warnings
import zipfile
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np
import pytest
from fuzzing import FUZZ_CASES, CaseTimeout, Tally, time_limit
from hypothesis import HealthCheck, Phase, assume, given, settings
from hypothesis import strategies as st

import pvtol
from pvtol import Params, PvtolInputError, SimulationResult
from pvtol import controllers as C
from pvtol.analysis import compare as CMP
from pvtol.analysis import lyapunov as LY
from pvtol.analysis import margin as MG
from pvtol.analysis import roa as ROA
from pvtol.analysis import sweep as SW
from pvtol.analysis import theorem as TH
from pvtol.model import from_olfati_saber, linearize, to_olfati_saber, ubar1, vector_field
from pvtol.simulation import output_grid

#: cases per entry point in the default run
FUZZ_DEFAULT = 20
NAN, INF = math.nan, math.inf
PAPER_X0 = pvtol.PAPER_X0


class Opaque:
    """An object that is nothing the package knows."""

    def __repr__(self):
        return "<opaque>"


# ---------------------------------------------------------------- value pools

#: never a number (a string that looks like one included: it must not be coerced)
NOT_NUMBER = [
    "1.0",
    "abc",
    "",
    b"1",
    True,
    False,
    1 + 1j,
    [1.0],
    np.array([1.0, 2.0]),
    {},
    Opaque(),
    None,
    np.bool_(True),
    "nan",
]
NOT_FINITE = [
    NAN,
    INF,
    -INF,
    np.float32("nan"),
    10**400,
    -(10**400),
    Fraction(10**400, 3),
    np.array(NAN),
    np.longdouble("inf"),
]
BAD_NUMBER = NOT_NUMBER + NOT_FINITE
BAD_POSITIVE = BAD_NUMBER + [0, 0.0, -1, -1e-300, -INF]
BAD_NONNEG = BAD_NUMBER + [-1, -1e-300]
#: for an argument whose default is None (None is valid there)
BAD_POSITIVE_OR_NONE = [v for v in BAD_POSITIVE if v is not None]
BAD_COUNT = [1.5, 2.0, "3", True, None, NAN, [], -1, np.float64(2.0), Opaque()]
BAD_STATE = [
    "abc",
    "1,2,3,4,5,6",
    [1, 2, 3],
    np.zeros((2, 5)),
    np.zeros((1, 1, 6)),
    [[0] * 6, [0] * 5],
    [NAN, 0, 0, 0, 0, 0],
    [0, 0, 0, INF, 0, 0],
    ["1"] * 6,
    [True] * 6,
    np.full(6, 1 + 1j),
    [None] * 6,
    {},
    [10**400] * 6,
    Opaque(),
    None,
    3.0,
    np.zeros(0),
    [1, 2, 3, 4, 5, "6"],
    np.array([0, 0, 0, 0, 0, None], dtype=object),
    (x for x in range(6)),
    [[NAN] * 6],
]
BAD_PAIR = [
    "ab",
    "12",
    (1.0,),
    (1.0, 2.0, 3.0),
    {1.0, 2.0},
    {"a": 1.0, "b": 2.0},
    (NAN, 1.0),
    (1.0, INF),
    ("1", "2"),
    (True, 1.0),
    None,
    3.0,
    (1 + 1j, 1.0),
    (10**400, 1.0),
    np.zeros((2, 1)),
]
BAD_NAME = ["pid", "", "Paper", 42, None, ["paper"], Opaque(), "paper ", "x" * 5000]
CONTROLLERS = C.available()
STATIC = [c for c in CONTROLLERS if C.REGISTRY[c].n_states == 0]
HALF_PLANE = ("paper", "paper-eps")


def _theta_ok(x0, controller) -> bool:
    name = controller if isinstance(controller, str) else getattr(controller, "name", "")
    return name not in HALF_PLANE or bool(np.all(np.abs(np.atleast_2d(np.asarray(x0, float))[:, 2]) < np.pi / 2))


def _len(v) -> int:
    return np.atleast_1d(np.asarray(v, float)).size


# ---------------------------------------------------------------- entry points


@dataclass
class Entry:
    """fn(*positional, **keywords) with a table of values per argument."""

    fn: object
    valid: dict  # argument -> valid values (a callable value is a factory)
    invalid: dict  # argument -> bad values
    positional: tuple = ()  # arguments passed by position, in order
    fixed: dict = field(default_factory=dict)  # always passed
    invalid_when: object = None  # rule between valid values -> True if the call is invalid
    use: object = None  # what to do with a valid call's result (it must work)
    omit: bool = True  # arguments may be left out (their default)


def _simulate_invalid(a: dict) -> bool:
    method = a.get("method", "dop853")
    method = method.lower() if isinstance(method, str) else method  # "RK4" is rk4 (any case)
    t_final = a["t_final"]
    n_rows = np.atleast_2d(np.asarray(a["x0"], float)).shape[0]
    sizes = {n_rows, _len(a.get("eps", 0.0)), _len(a.get("gravity", 1.0)), _len(a.get("drag", 0.0))} - {1}
    t_eval = a.get("t_eval")
    hold = a.get("hold", 0.0)
    u_min, u_max = a.get("u_min"), a.get("u_max")
    lo = np.full(2, -INF) if u_min is None else np.asarray(u_min, float)
    hi = np.full(2, INF) if u_max is None else np.asarray(u_max, float)
    return (
        len(sizes) > 1
        or (a.get("dt") is not None and (method != "rk4" or a["dt"] > t_final))
        or (method == "rk4" and a.get("dt") is None and t_final < 1e-3)
        or (t_eval is not None and np.max(t_eval) > t_final)
        or (hold == 0 and (a.get("delay", 0.0) > 0 or np.any(np.asarray(a.get("noise", 0.0)) > 0)))
        or bool(np.any(lo >= hi))
        or not _theta_ok(a["x0"], a.get("controller", "paper"))
    )


def _py_law(t, s):
    return 1.0 - 0.1 * s[4] - 0.1 * s[1], -s[2] - s[5]


T_FINAL = "t_final"  # t_eval placeholder: [t_final]
SIMULATE = Entry(
    pvtol.simulate,
    positional=("x0", "t_final"),
    valid={
        "x0": [
            PAPER_X0,
            np.zeros(6),
            np.zeros((3, 6)),
            [[0, 0, 0.3, 0, 0, 0], [1, 1, 0, 0, 0, 0]],
            [0, 0, 1.6, 0, 0, 0],
            [1e300, 0, 0, 0, 0, 0],
        ],
        "t_final": [0.5, 1.0, 2, np.float64(1.0), 1e300],
        "eps": [0.0, 0.3, [0.0, 0.1], np.float32(0.2)],
        "controller": ["paper", "teel", "hauser", lambda: C.PaperController(target=(0.5, -0.5)), lambda: _py_law],
        "method": ["dop853", "dopri5", "rk4", "RK4"],  # RK4: another spelling (METHODS.resolve)
        "rtol": [1e-6, 1e-8],
        "atol": [0.0, 1e-10],
        "dt": [None, 0.01, 1e-300],
        "t_eval": [None, T_FINAL, np.linspace(0, 0.5, 5)],
        "gravity": [1.0, 2, [1.0, 1.5]],
        "drag": [0.0, 0.05, [0.0, 0.2], np.float32(0.1), 1e300],
        "u2_per_u1": [None, 0.0, 0.5, 1e300],
        "hold": [0.0, 0.01, 1e-300],
        "u_min": [None, (0.0, -1.0), np.array([-INF, -2.0])],
        "u_max": [None, (5.0, 1.0), [INF, 2.0]],
        "converge_tol": [None, 1e-3],
        "diverge_bound": [1e6, 10.0],
        "settle_tol": [1e-2],
        "max_steps": [200_000, 10, np.int64(50)],
        "first_step": [None, 1e-3, 1e-300],
        "noise": [0.0, 0.01, [0.01] * 6],
        "noise_seed": [0, 5, np.int64(3), 10**30],
        "delay": [0.0, 0.02, 1e300],
    },
    invalid={
        "x0": BAD_STATE + [np.zeros((0, 6))],
        "t_final": BAD_POSITIVE,
        "eps": BAD_NUMBER + [[], [[0.1]], [0.1, NAN], ["0.1"]],
        "controller": BAD_NAME,
        "method": ["euler", "", None, 3, "RK 4"],
        "rtol": BAD_POSITIVE,
        "atol": BAD_NONNEG,
        "dt": BAD_POSITIVE_OR_NONE,
        "t_eval": [
            [],
            [0.0, 5.0, 5.0],
            [3.0, 2.0],
            [-1.0, 0.1],
            [[0.0, 0.1]],
            [0.0, NAN],
            "abc",
            ["0", "0.1"],
            [True, False],
            [1e308],
        ],
        "gravity": BAD_POSITIVE + [[], [1.0, -1.0]],
        "drag": BAD_NONNEG + [[], [0.1, -0.1], [[0.1]], ["0.1"]],
        "u2_per_u1": [v for v in BAD_NONNEG if v is not None],
        "hold": BAD_NONNEG,
        "u_min": [(1.0,), "ab", (NAN, 0.0), ("0", "1"), 3.0, (1.0, 2.0, 3.0)],
        "u_max": [(1.0,), "ab", (NAN, 0.0), [True, True]],
        "converge_tol": BAD_POSITIVE_OR_NONE,
        "diverge_bound": BAD_POSITIVE,
        "settle_tol": BAD_POSITIVE,
        "max_steps": BAD_COUNT + [0, 10**30],
        "first_step": BAD_POSITIVE_OR_NONE,
        "noise": BAD_NUMBER + [-1.0, [0.1] * 5, [[0.1] * 6]],
        "noise_seed": BAD_COUNT,
        "delay": BAD_NONNEG,
        "bogus": [1],
        "rtoll": [1e-6],
        "memory": ["x0 (1000, 6) x 1e7 output times"],
    },
    invalid_when=_simulate_invalid,
    use=lambda r: (r.summary(), r.status_names, len(r)),
)

#: a batch that would need terabytes: 1000 trajectories x 10 million output times
HUGE_T_EVAL = np.linspace(0.0, 1.0, 10_000_000)


def _params_use(p):
    return p.as_array(), p.to_dict()


PARAMS = Entry(
    Params,
    valid={"eps": [0.0, 0.3, -2, np.float32(0.1)], "gravity": [1.0, 9.81, 2], "drag": [0.0, 0.05, 1e300]},
    invalid={"eps": BAD_NUMBER, "gravity": BAD_POSITIVE, "drag": BAD_NONNEG},
    use=_params_use,
)


def _aircraft_use(ac):
    """Every conversion of a valid aircraft works and round-trips; its record is JSON."""
    s = np.array([1.0, -2.0, 0.3, 0.5, -0.5, 0.1])
    assert np.allclose(ac.state_from_si(ac.state_to_si(s)), s)
    u = np.array([1.2, -0.3])
    assert np.allclose(ac.inputs_from_si(ac.inputs_to_si(u)), u)
    assert pvtol.Aircraft.from_dict(json.loads(json.dumps(ac.to_dict()))) == ac
    return ac.params(), ac.plant_kwargs(), ac.forces(u), ac.time_to_si(1.0)


AIRCRAFT = Entry(
    pvtol.Aircraft,
    positional=("m", "J", "r"),
    valid={
        "m": [4.0, 0.027, 1, np.float64(2.5)],
        "J": [0.0475, 1.4e-5, 2],
        "r": [0.25, 1, INF, np.float32(0.1)],
        "g": [9.81, 9.8, 1.62],
        "c": [0.0, 0.05, 3],
        "length_unit": [1.0, 0.25, 100.0],
        "name": ["", "mine"],
    },
    invalid={
        "m": BAD_POSITIVE,
        "J": BAD_POSITIVE,
        "r": [v for v in BAD_POSITIVE if not (isinstance(v, (float, np.floating)) and v == INF)],  # r = inf is valid
        "g": BAD_POSITIVE,
        "c": BAD_NONNEG,
        "length_unit": BAD_POSITIVE,
        "name": [3, None, b"x", ["a"]],
    },
    use=_aircraft_use,
)


def _ctrl_use(c):
    json.dumps(c.to_dict())
    assert np.all(np.isfinite(c.params_array()))
    return c([0.1, 0.0, 0.1, 0.0, 0.0, 0.0])


GOOD_TARGET = [(0.0, 0.0), [1.0, -1.0], np.array([0.5, 0.5]), (np.float32(0.1), 2)]
BAD_TARGET = BAD_PAIR + [(NAN, 0.0), (0.0, -INF)]
GOOD_MODEL = [lambda: Params(), lambda: Params(eps=0.1), lambda: Params(gravity=2.0)]
BAD_MODEL = ["moon", {"eps": 0.0}, None, 1.0, Opaque()]
COMMON = {"model": GOOD_MODEL, "target": GOOD_TARGET}
COMMON_BAD = {"model": BAD_MODEL, "target": BAD_TARGET}
PAPER_GAINS = [lambda: C.PaperGains(), {"y": (2, 1)}, {"x": [3.0, 2.0], "nu": np.array([2.0, 1.0])}]
BAD_PAPER_GAINS = [
    3,
    "abc",
    {"z": (1, 1)},
    {"y": "12"},
    {"y": (1,)},
    {"y": (NAN, 1)},
    {"y": (-1, 1)},
    {"y": {1, 2}},
    {"y": {"a": 1, "b": 2}},
    [2, 1, 2, 1, 2, 1],
    None,
    {"y": (True, 1)},
    {1: (1, 1)},
    {"y": ("2", "1")},
]
QUARTIC = [{"x": (4, 6, 4, 1)}, {"y": [5.0, 10.0, 10.0, 5.0]}]
BAD_QUARTIC = [
    {"x": (1, 1, 1, 1)},
    {"x": "4641"},
    {"q": (4, 6, 4, 1)},
    {"x": (4, 6, 4)},
    {"x": (4, 6, 4, NAN)},
    {"x": ("4", "6", "4", "1")},
    7,
    "gains",
    {"x": {4, 6, 1, 2}},
]
BAD_THRUST = [0, 0.0, NAN, "1", True, INF, [1.0], 10**400]

CONTROLLER_ENTRIES = {
    "paper": Entry(
        C.PaperController,
        valid={"gains": PAPER_GAINS, **COMMON},
        invalid={"gains": BAD_PAPER_GAINS, **COMMON_BAD},
        use=_ctrl_use,
    ),
    "paper-eps": Entry(
        C.PaperEpsController,
        valid={"gains": PAPER_GAINS, **COMMON},
        invalid={"gains": BAD_PAPER_GAINS, **COMMON_BAD},
        use=_ctrl_use,
    ),
    "lqr": Entry(
        C.LQRController,
        valid={"Q": [(1.0,) * 6, np.eye(6), [2] * 6], "R": [(1.0, 1.0), np.eye(2) * 2], **COMMON},
        invalid={
            "Q": [
                "abc",
                [1] * 5,
                np.full((6, 6), NAN),
                np.triu(np.ones((6, 6))),
                [-1] * 6,
                [1e300] * 6,
                ["1"] * 6,
                np.zeros(6),
                [True] * 6,
                {},
                np.full(6, 1 + 1j),
            ],
            "R": [(0, 1), (-1, 1), [1], "1", (NAN, 1), [[1, 2], [3, 4]]],
            **COMMON_BAD,
        },
        use=_ctrl_use,
    ),
    "olfati-saber": Entry(
        C.OlfatiSaberController,
        valid={
            "gains": [{"z": (2, 1)}, {"theta": [3, 2]}],
            "limits": [(0.5, 0.5), (0.3, 0.9)],
            "speeds": [(2, 2), (1, 3)],
            **COMMON,
        },
        invalid={
            "gains": [3, "abc", {"q": (1, 1)}, {"z": "21"}, {"z": (-1, 1)}],
            "limits": [(0.5, 1.0), (0, 0.5)] + BAD_PAIR,
            "speeds": [(0, 1), (-1, 1)] + BAD_PAIR,
            **COMMON_BAD,
        },
        use=_ctrl_use,
    ),
    "hauser": Entry(
        C.HauserController,
        valid={"gains": [lambda: C.HauserGains(), *QUARTIC], "initial_thrust": [None, 1.0, -0.5], **COMMON},
        invalid={"gains": BAD_QUARTIC, "initial_thrust": BAD_THRUST, **COMMON_BAD},
        use=_ctrl_use,
    ),
    "flatness": Entry(
        C.FlatnessController,
        valid={
            "gains": [lambda: C.FlatnessGains.from_poles(z=(-1, -2, -3, -4)), {"w": (4, 6, 4, 1)}],
            "initial_thrust": [None, 2.0],
            **COMMON,
        },
        invalid={
            "gains": [{"z": (1, 1, 1, 1)}, {"w": "4641"}, {"x": (4, 6, 4, 1)}, "z"],
            "initial_thrust": BAD_THRUST,
            **COMMON_BAD,
        },
        use=_ctrl_use,
    ),
    "teel": Entry(
        C.TeelController,
        valid={
            "rate": [1.0, 0.5],
            "levels": [(0.3, 0.65, 1.4, 3.0), [0.1, 0.3, 0.7, 2]],
            "altitude_rate": [1.0, 0.5],
            "altitude_levels": [(0.3, 0.7), (0.2, 0.5)],
            "cos_min": [0.5, 1.0],
            **COMMON,
        },
        invalid={
            "rate": BAD_POSITIVE,
            "levels": [(1, 1, 1, 1), (0.3, 0.65, 1.4), "abcd", (0.3, 0.65, 1.4, NAN), ("0.3", "0.65", "1.4", "3")],
            "altitude_rate": BAD_POSITIVE + [5.0],
            "altitude_levels": [(0.3, 0.5), (0.3,)] + BAD_PAIR,
            "cos_min": [0, 1.5, NAN, "0.5"],
            **COMMON_BAD,
        },
        use=_ctrl_use,
    ),
    "bounded": Entry(
        C.BoundedController,
        valid={
            "ky": [(1.0, 2.0), [0.5, 1]],
            "y_level": [0.5, 0.3],
            "kx": [(0.25, 1.0)],
            "x_level": [0.5, 0.3],
            "ktheta": [(4.0, 4.0)],
            "theta_levels": [(1.0, 4.0), (0.5, 3.0)],
            "cos_min": [0.5],
            **COMMON,
        },
        invalid={
            "ky": BAD_PAIR + [(0, 1)],
            "y_level": BAD_POSITIVE + [5.0],
            "kx": [(-1, 1), "ab"],
            "x_level": BAD_POSITIVE,
            "ktheta": [(1,), (NAN, 1)],
            "theta_levels": [(2.0, 4.0), (1,)] + BAD_PAIR,
            "cos_min": [0.99, 0, "0.5", NAN],
            **COMMON_BAD,
        },
        use=_ctrl_use,
    ),
    "python": Entry(
        C.PythonController,
        positional=("fn",),
        valid={"fn": [lambda: _py_law], "label": ["law"], "n_own_states": [0], "target": GOOD_TARGET},
        invalid={
            "fn": [3, None, "f", Opaque()],
            "label": [3, None, b"x"],
            "n_own_states": [-1, 1.5, "1", True, 10**9],
            "target": BAD_TARGET,
        },
        fixed={},
        use=lambda c: c.to_dict(),
    ),
}


def _make_invalid(a):
    return a["name_or_controller"] == "object" and "gains" in a


MAKE = Entry(
    C.make,
    positional=("name_or_controller",),
    valid={
        "name_or_controller": CONTROLLERS + [lambda: C.TeelController(), lambda: _py_law],
    },
    invalid={"name_or_controller": BAD_NAME, "speed": [1], "gains_with_object": [1]},
    omit=False,
    use=lambda c: c.to_dict(),
)

STATE_GOOD = [np.zeros(6), [0.1, 0.2, 0.3, 0.0, 0.0, 0.0], np.zeros((3, 6))]
CALL = Entry(
    lambda controller, state: C.make(controller)(state),
    positional=("controller", "state"),
    valid={"controller": CONTROLLERS, "state": STATE_GOOD + [[0, 0, 1.6, 0, 0, 0]]},
    invalid={"state": BAD_STATE},
    omit=False,
    invalid_when=lambda a: not _theta_ok(a["state"], a["controller"]),
)


def _grid_invalid(a):
    t, d = a["t_final"], a["dt_out"]
    return d > t or t / d * (1 - 1e-12) + 1 > 10_000_000


OUTPUT_GRID = Entry(
    output_grid,
    positional=("t_final", "dt_out"),
    omit=False,
    valid={"t_final": [1.0, 2, 1e-3, 1e300], "dt_out": [0.1, 0.5, 1e-4, 1e296]},
    invalid={"t_final": BAD_POSITIVE, "dt_out": BAD_POSITIVE + [1e-300, 5e-324]},
    invalid_when=_grid_invalid,
    use=lambda g: (g.size >= 2 and g[-1] > 0) or pytest.fail("output_grid gave no grid"),
)


def _vf_invalid(a):
    s, u = np.asarray(a["state"], float), np.asarray(a["u"], float)
    return s.ndim == 2 and u.ndim == 2 and len(s) != len(u)


VECTOR_FIELD = Entry(
    vector_field,
    positional=("state", "u"),
    valid={"state": STATE_GOOD, "u": [np.array([1.0, 0.0]), np.ones((3, 2)), (1, 0)], "params": GOOD_MODEL},
    invalid={"state": BAD_STATE, "u": ["ab", [1.0], [NAN, 0], ["1", "0"], np.ones((2, 2, 2))], "params": BAD_MODEL},
    invalid_when=_vf_invalid,
)
LINEARIZE = Entry(
    linearize,
    valid={"params": GOOD_MODEL, "state": [None, np.zeros(6), [0, 0, 0.5, 0, 0, 0]], "u": [None, (1.0, 0.0)]},
    invalid={
        "params": BAD_MODEL,
        "state": BAD_STATE[:12] + [np.zeros((2, 6))],
        "u": [(1.0,), "ab", (NAN, 0), ("1", "0")],
    },
)
TO_OS = Entry(
    to_olfati_saber,
    positional=("state", "eps"),
    omit=False,
    valid={"state": STATE_GOOD, "eps": [0.0, 0.3]},
    invalid={"state": BAD_STATE, "eps": BAD_NUMBER},
)
FROM_OS = Entry(
    from_olfati_saber,
    positional=("zw", "eps"),
    omit=False,
    valid={"zw": STATE_GOOD, "eps": [0.0, 0.3]},
    invalid={"zw": BAD_STATE, "eps": BAD_NUMBER},
)


def _ubar_invalid(a):
    try:
        np.broadcast_shapes(np.shape(a["u1"]), np.shape(a["theta_dot"]))
    except ValueError:
        return True
    return False


UBAR1 = Entry(
    ubar1,
    positional=("u1", "theta_dot", "eps"),
    omit=False,
    valid={"u1": [1.0, np.ones(3), [1.0, 2.0]], "theta_dot": [0.5, np.ones(3), np.zeros((2, 1))], "eps": [0.0, 0.3]},
    invalid={
        "u1": ["1", NAN, [INF], ["1", "2"], None, Opaque()],
        "theta_dot": ["0", [NAN], {}, True],
        "eps": BAD_NUMBER,
    },
    invalid_when=_ubar_invalid,
)


# ---------------------------------------------------------------- analyses (small sizes)


def _rtol_invalid(a):
    return a.get("rtol", 1e-8) < 1e-13


BOX_GOOD = [None, {"x": (-1, 1)}, {"theta": [-1.0, 1.0], "y": (0, 1)}]
BOX_BAD = [
    "x=-1:1",
    {"q": (0, 1)},
    {"x": (1, 0)},
    {"theta": (-2, 2)},
    {"x": "ab"},
    {"x": ("0", "1")},
    {"x": (NAN, 1)},
    {"x": (0, 1, 2)},
    [("x", (0, 1))],
    3,
]
THEOREM = Entry(
    TH.run_theorem,
    positional=("n",),
    fixed={"progress": False},
    valid={
        "n": [1, 2, np.int64(3)],
        "box": BOX_GOOD,
        "seed": [0, 7, 2**70],
        "t_final": [0.5, 1.0],
        "rtol": [1e-6, 1e-8],
        "atol": [1e-10, 1e-8],
        "converge_tol": [1e-3, 0.1],
        "diverge_bound": [1e6, 1e12],
        "settle_tol": [1e-2],
        "max_steps": [1000, 200_000],
        "chunk_size": [1, 2, 10**6],
        "n_check": [0, 1],
        "n_check_edge": [0, 1],
    },
    invalid={
        "n": BAD_COUNT + [0, 10**15],
        "box": BOX_BAD,
        "seed": BAD_COUNT,
        "t_final": BAD_POSITIVE + [1e308],
        "rtol": BAD_POSITIVE + [1e-14],
        "atol": BAD_NONNEG,
        "converge_tol": BAD_POSITIVE,
        "diverge_bound": BAD_POSITIVE + [1e306],
        "settle_tol": BAD_POSITIVE,
        "max_steps": BAD_COUNT + [0, 10**30],
        "chunk_size": BAD_COUNT + [0],
        "n_check": BAD_COUNT,
        "n_check_edge": BAD_COUNT,
        "scheduler": ["", "tcp://", "tcp://h:0", "nope://h:1", 8786, "a b"],
    },
    invalid_when=_rtol_invalid,
    use=lambda r: r.summary["counts"],
)


def _lyap_invalid(a):
    t, d = a.get("t_final", 30.0), a.get("dt_out", 0.02)
    return d > t or _rtol_invalid(a)


LYAPUNOV = Entry(
    LY.run_lyapunov,
    positional=("n",),
    fixed={"progress": False},
    valid={
        "n": [1, 2],
        "box": BOX_GOOD,
        "seed": [0, 3],
        "t_final": [0.5, 1.0],
        "dt_out": [0.1, 0.5],
        "rtol": [1e-8, 1e-10],
        "atol": [1e-12, 1e-10],
        "chunk_size": [1, 5],
    },
    invalid={
        "n": BAD_COUNT + [0, 10**15],
        "box": BOX_BAD,
        "seed": BAD_COUNT,
        "t_final": BAD_POSITIVE,
        "dt_out": BAD_POSITIVE + [1e-300],
        "rtol": BAD_POSITIVE + [1e-14],
        "atol": BAD_NONNEG,
        "chunk_size": BAD_COUNT + [0],
        "scheduler": ["tcp://", 3],
    },
    invalid_when=_lyap_invalid,
    use=lambda r: r["summary"]["violations"],
)
MARGIN = Entry(
    MG.stability_interval,
    positional=("controller",),
    valid={
        "controller": STATIC + [lambda: C.LQRController(Q=[2] * 6)],
        "tol": [1e-3, 1e-4],
        "eps_far": [10.0, 1000],
        "grid": [None, [0.0, 0.5], np.linspace(-1, 1, 5)],
    },
    invalid={
        "controller": BAD_NAME + ["hauser", "flatness"],
        "tol": BAD_POSITIVE + [1.0, 1e-13],
        "eps_far": BAD_POSITIVE + [1e6],
        "grid": [[], [NAN], "abc", [[0.0]], [1e6], ["0"], [True]],
    },
    use=lambda r: (r.interval_text(), r.to_dict()),
)


def _roa_invalid(a):
    axes, fixed = a.get("axes"), a.get("fixed") or {}
    ctrl = a.get("controller", "paper")
    ranges = [tuple(map(float, r)) for r in a["ranges"]]
    base = dict(zip(pvtol.STATE_NAMES, PAPER_X0), **fixed)
    inside = (ranges[list(axes).index("theta")][0] < np.pi / 2) if "theta" in axes else abs(base["theta"]) < np.pi / 2
    return (
        bool(set(fixed) & set(axes))
        or a.get("converge_tol", 1e-3) >= a.get("settle_tol", 1e-2)
        or (ctrl in HALF_PLANE and not inside)
        or _rtol_invalid(a)
    )


ROA_VALID = {
    "axes": [("theta", "theta_dot"), ["x", "y"]],
    "ranges": [((-1, 1), (-1, 1)), [[-0.5, 0.5], [0, 1]], ((1.6, 3.0), (-1, 1))],
    "resolution": [2, 3],
    "eps": [0.0, 0.3],
    "fixed": [None, {}, {"x_dot": 0.5}, {"theta": 1.6}],
    "controller": ["paper", "teel"],
    "t_final": [0.5, 1.0],
    "converge_tol": [1e-3, 0.05],
    "settle_tol": [1e-2, 0.1],
    "rtol": [1e-6, 1e-8],
    "atol": [1e-10],
    "diverge_bound": [1e6, 10.0],
    "max_steps": [1000, 50_000],
    "chunk_size": [1, 3, 20_000],
}
ROA_INVALID = {
    "axes": ["theta", ("theta",), ("theta", "theta"), ("theta", "phi"), [1, 2], None, ("x", "y", "theta")],
    "ranges": [
        ((1, 0), (0, 1)),
        ((0, 1),),
        "abcd",
        ((0, "1"), (0, 1)),
        ((NAN, 1), (0, 1)),
        ("12", (0, 1)),
        None,
        ((0, 1), (0, 1), (0, 1)),
        ((0, 1), (0, INF)),
    ],
    "resolution": [1, 4001, 2.0, "3", True, None, -3],
    "eps": BAD_NUMBER,
    "fixed": ["x=0", {"x": "1"}, {"q": 1}, [("x", 1.0)], {"x": NAN}, 3, {"theta": "0"}],
    "controller": BAD_NAME,
    "t_final": BAD_POSITIVE,
    "converge_tol": BAD_POSITIVE,
    "settle_tol": BAD_POSITIVE,
    "rtol": BAD_POSITIVE + [1e-14],
    "atol": BAD_NONNEG,
    "diverge_bound": BAD_POSITIVE,
    "max_steps": BAD_COUNT + [0],
    "chunk_size": BAD_COUNT + [0],
}
PLAN_MAP = Entry(
    ROA.plan_map,
    positional=("axes", "ranges", "resolution"),
    valid=ROA_VALID,
    invalid=ROA_INVALID,
    invalid_when=_roa_invalid,
    use=lambda p: p.settings,
)
ROA_MAP = Entry(
    ROA.roa_map,
    positional=("axes", "ranges", "resolution"),
    valid=ROA_VALID,
    invalid={**ROA_INVALID, "bogus": [1], "scheduler": ["tcp://", "tcp://[::1"]},
    invalid_when=_roa_invalid,
    use=lambda m: (m.counts(), m.to_dict(), ROA.describe(m)),
)

SWEEP_GRIDS = [
    ("eps", [0.0, 0.2]),
    ("eps", np.array([-0.1, 0.0, 0.1])),
    ("gravity", [0.8, 1.2]),
    ("g_nominal", (0.9, 1.1)),
    ("hold", [0.0, 0.02]),
    ("u1_max", [3.0, 5.0]),
    ("u2_max", [1.0, 3.0]),
    ("noise", [0.0, 0.01]),
    ("delay", [0.0, 0.02]),
]


def _sweep_invalid(a):
    param, setup = a["param"], a.get("setup") or SW.Setup()
    values = np.asarray(a["values"], float)
    ctrl = a.get("controller", "paper")
    for x in (values[0], values[-1]):
        s = setup.with_value(param, x)
        if not s.u1_min < s.u1_max:
            return True
    return (
        (param in ("gravity", "g_nominal") or setup.gravity != setup.g_nominal) and ctrl not in HALF_PLANE
    ) or not _theta_ok(a.get("x0", PAPER_X0), ctrl)


SWEEP = Entry(
    SW.sweep,
    positional=("param", "values"),
    fixed={"progress": False, "n_sample": 0, "t_final": 1.0, "edge_tol": 0.05},
    valid={
        "setup": [lambda: SW.Setup(), lambda: SW.Setup(eps=0.1), lambda: SW.Setup(hold=0.01, u1_min=-10.0)],
        "controller": ["paper", "teel"],
        "x0": [PAPER_X0, (0.5, 0.5, 0.2, 0, 0, 0)],
        "n_sample": [0, 1, 2],
        "seed": [0, 3],
        "box": [SW.DEFAULT_BOX],
        "t_final": [1.0, 0.5],
        "converge_tol": [1e-3, 0.1],
        "settle_tol": [1e-2, 0.2],
        "edge_tol": [0.05, 0.1],
        "chunk_size": [1, 512],
    },
    invalid={
        "param": ["mass", "", 3, None, "EPS"],
        "values": [
            [],
            [NAN],
            "abc",
            [[0.1]],
            [0.2, 0.1],
            [0.1, 0.1],
            ["0.1"],
            [True, False],
            np.zeros(SW.MAX_VALUES + 1),
        ],
        "setup": [
            "x",
            lambda: SW.Setup(eps="0.1"),
            lambda: SW.Setup(hold=-1.0),
            lambda: SW.Setup(u1_min=5.0, u1_max=1.0),
            lambda: SW.Setup(noise_seed=-1),
            lambda: SW.Setup(eps=NAN),
            lambda: SW.Setup(hold="0.1"),
            lambda: SW.Setup(u2_max="1"),
            lambda: SW.Setup(u1_min=NAN),
            {},
        ],
        "controller": BAD_NAME,
        "x0": BAD_STATE[:14] + [(0, 0, 2.0, 0, 0, 0)],
        "n_sample": BAD_COUNT + [10**15],
        "seed": BAD_COUNT,
        "box": ["abc", [(0, 1)] * 5, [(NAN, 1)] * 6, [(1, 0)] * 6, np.zeros((6, 3))],
        "t_final": BAD_POSITIVE,
        "converge_tol": BAD_POSITIVE,
        "settle_tol": BAD_POSITIVE,
        "edge_tol": BAD_POSITIVE,
        "chunk_size": BAD_COUNT + [0],
        "scheduler": ["tcp://"],
    },
    invalid_when=_sweep_invalid,
    use=lambda r: (r.to_dict(), r.edge_text(), r.to_markdown()),
)
COMPARE = Entry(
    CMP.compare,
    fixed={"progress": False, "controllers": ["paper"], "cases": ["nominal"], "n_sample": 1, "roa_resolution": 1},
    valid={
        "controllers": [["paper"], ("teel", "lqr")],
        "cases": [["nominal"], ("hold=50ms",)],
        "n_sample": [1, 2],
        "roa_resolution": [1, 2],
    },
    invalid={
        "controllers": ["paper", ["nope"], [], ["paper", "paper"], [["paper"]], 3, [None]],
        "cases": ["nominal", ["sideways"], [], ["nominal", "nominal"], 3],
        "n_sample": BAD_COUNT + [0, 10**13],
        "roa_resolution": BAD_COUNT + [0, 10**6],
        "scheduler": ["tcp://", "x y"],
    },
    use=lambda c: (c.rows(), c.to_markdown()),
)


def _repro_invalid(a):
    t, d = a.get("t_final", 20.0), a.get("dt_out", 0.01)
    return d > t or not _theta_ok(a.get("x0", PAPER_X0), a.get("controller", "paper")) or _rtol_invalid(a)


REPRODUCE = Entry(
    pvtol.reproduce,
    fixed={"t_final": 0.5, "dt_out": 0.25},
    valid={
        "eps_values": [(0, 0.1), [0.3], 0.2, np.array([0.0, 0.3])],
        "t_final": [0.5, 1.0],
        "dt_out": [0.25, 0.5],
        "x0": [PAPER_X0, (0, 0, 0.2, 0, 0, 0), (0, 0, 1.6, 0, 0, 0)],
        "controller": ["paper", "lqr"],
        "method": ["dop853", "rk4"],
        "rtol": [1e-8, 1e-6],
        "atol": [1e-10],
        "settle_tol": [1e-2],
    },
    invalid={
        "eps_values": [[], [0.1, 0.1], [NAN], "0.1", [[0.1]], [True], None],
        "t_final": BAD_POSITIVE,
        "dt_out": BAD_POSITIVE + [1e-300],
        "x0": BAD_STATE[:14],
        "controller": BAD_NAME,
        "method": ["euler", None],
        "rtol": BAD_POSITIVE + [1e-14],
        "atol": BAD_NONNEG,
        "settle_tol": BAD_POSITIVE,
    },
    invalid_when=_repro_invalid,
    use=lambda r: (r.to_markdown(), r.to_dict()),
)

ENTRIES = {
    "simulate": SIMULATE,
    "Params": PARAMS,
    "Aircraft": AIRCRAFT,
    "make": MAKE,
    "controller call": CALL,
    "output_grid": OUTPUT_GRID,
    "vector_field": VECTOR_FIELD,
    "linearize": LINEARIZE,
    "to_olfati_saber": TO_OS,
    "from_olfati_saber": FROM_OS,
    "ubar1": UBAR1,
    "run_theorem": THEOREM,
    "run_lyapunov": LYAPUNOV,
    "stability_interval": MARGIN,
    "plan_map": PLAN_MAP,
    "roa_map": ROA_MAP,
    "sweep": SWEEP,
    "compare": COMPARE,
    "reproduce": REPRODUCE,
    **{f"{name} controller": e for name, e in CONTROLLER_ENTRIES.items()},
}
#: the expensive entry points get a smaller share of the large run
WEIGHT = {"run_theorem": 0.5, "run_lyapunov": 0.5, "roa_map": 0.5, "sweep": 0.4, "compare": 0.25, "reproduce": 0.5}


# ---------------------------------------------------------------- drawing and running a case


def _fresh(v):
    return v() if callable(v) and getattr(v, "__name__", "") == "<lambda>" else v


@st.composite
def calls(draw, name: str):
    entry = ENTRIES[name]
    args = {}
    if name == "sweep":
        args["param"], args["values"] = draw(st.sampled_from(SWEEP_GRIDS))
    for arg, values in entry.valid.items():
        if arg in entry.positional or not entry.omit or draw(st.booleans()):
            args[arg] = draw(st.sampled_from(values))
    for arg, value in entry.fixed.items():
        args.setdefault(arg, value)
    n_bad = draw(st.sampled_from([0, 0, 1, 1, 1, 2]))
    bad = []
    for _ in range(n_bad):
        arg = draw(st.sampled_from(sorted(entry.invalid)))
        args[arg] = draw(st.sampled_from(entry.invalid[arg]))
        bad.append(arg)
    return args, bad


def _prepare(name: str, args: dict) -> dict:
    """The drawn arguments as they are passed: factories called, placeholders filled."""
    args = {k: _fresh(v) for k, v in args.items()}
    if "memory" in args:  # a batch far beyond memory
        args.pop("memory")
        args["x0"], args["t_eval"], args["t_final"] = np.zeros((1000, 6)), HUGE_T_EVAL, 1.0
    if isinstance(args.get("t_eval"), str) and args["t_eval"] == T_FINAL:
        args["t_eval"] = [args["t_final"]]
    if name == "make" and args.pop("gains_with_object", None) is not None:
        args["name_or_controller"], args["gains"] = C.PaperController(), {"y": (2, 1)}
    return args


def _show(value) -> str:
    """A short picture of a value (the harness's own, so that it never fails on what it shows)."""
    import reprlib

    r = reprlib.Repr()
    r.maxstring = r.maxother = 60
    try:
        text = r.repr(value)
    except Exception:
        text = f"<{type(value).__name__}>"
    return " ".join(text.split())[:120]


def _describe(name, positional, kwargs, bad) -> str:
    parts = [_show(v) for v in positional] + [f"{k}={_show(v)}" for k, v in kwargs.items()]
    return f"{name}({', '.join(parts)})   [{'bad ' + ', '.join(bad) if bad else 'valid'}]"


def run_call(name: str, args: dict, bad: list, tally: Tally) -> None:
    entry = ENTRIES[name]
    args = _prepare(name, args)
    invalid = bool(bad) or bool(entry.invalid_when is not None and entry.invalid_when(args))
    positional = tuple(args.pop(k) for k in entry.positional if k in args)
    case = _describe(name, positional, args, bad or (["cross-argument rule"] if invalid else []))
    tally.case("invalid" if invalid else "valid")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        outcome = _call(entry, positional, args, invalid)
    ours = [w for w in caught if "/pvtol/" in str(w.filename).replace("\\", "/")]
    if ours:
        tally.fail(
            "warning", case, f"{ours[0].category.__name__}: {ours[0].message} ({ours[0].filename}:{ours[0].lineno})"
        )
    if outcome is not None:
        tally.fail(outcome[0], case, outcome[1], *outcome[2:])


def _call(entry: Entry, positional, kwargs, invalid: bool):
    """None if the call behaved, else (failure category, detail)."""
    try:
        with time_limit():
            result = entry.fn(*positional, **kwargs)
            if not invalid and entry.use is not None:
                entry.use(result)
    except PvtolInputError as exc:
        msg = str(exc)
        if not invalid:
            return "error_on_valid", f"PvtolInputError: {msg}"
        if "\n" in msg or len(msg) > 1000:
            return "bad_message", f"a message of {len(msg)} characters or several lines: {msg[:300]!r}"
        return None
    except CaseTimeout as exc:
        return "hang", str(exc)
    except Exception as exc:
        return "foreign_exception", f"{type(exc).__module__}.{type(exc).__name__}: {exc}"[:1500], type(exc).__name__
    if invalid:
        return "accepted_invalid", f"returned {type(result).__name__}"
    return None


_QUIET = [
    HealthCheck.too_slow,
    HealthCheck.function_scoped_fixture,
    HealthCheck.data_too_large,
    HealthCheck.filter_too_much,
]


def _fuzz(name: str, n: int, strict: bool) -> Tally:
    tally = Tally("api", strict=strict)
    extra = {} if strict else {"database": None, "phases": [Phase.explicit, Phase.generate]}

    @settings(max_examples=n, deadline=None, suppress_health_check=_QUIET, **extra)
    @given(calls(name))
    def one(case):
        args, bad = case
        run_call(name, args, bad, tally)

    one()
    return tally


@pytest.mark.parametrize("name", list(ENTRIES))
def test_api_fuzz(name):
    tally = _fuzz(name, FUZZ_DEFAULT, strict=True)
    assert tally.counts["cases"] >= FUZZ_DEFAULT


def _quotas() -> dict[str, int]:
    total = sum(WEIGHT.get(n, 1.0) for n in ENTRIES)
    return {n: math.ceil(FUZZ_CASES * WEIGHT.get(n, 1.0) / total) + 1 for n in ENTRIES}


@pytest.mark.fuzz
@pytest.mark.parametrize("name", list(ENTRIES))
def test_api_fuzz_large(name):
    quota = _quotas()[name]
    tally = _fuzz(name, quota, strict=False)
    assert tally.counts["cases"] >= quota
    assert not tally.failures(), tally.failures()


# ---------------------------------------------------------------- SimulationResult.load on hostile files


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """A single and a batch result, saved; and their arrays, to tamper with."""
    root = tmp_path_factory.mktemp("results")
    single = pvtol.simulate(PAPER_X0, 1.0, t_eval=np.linspace(0, 1, 6), controller="hauser")
    batch = pvtol.simulate([PAPER_X0, [0, 0, 0.1, 0, 0, 0]], 1.0, eps=[0.0, 0.2], converge_tol=0.5)
    out = {}
    for tag, res in (("single", single), ("batch", batch)):
        path = res.save(root / f"{tag}.npz")
        with np.load(path) as data:
            out[tag] = (path, {k: data[k] for k in data.files})
    return out


def _meta(arrays) -> dict:
    return json.loads(str(arrays["meta"]))


def _with_meta(arrays, **changes):
    return {**arrays, "meta": np.array(json.dumps({**_meta(arrays), **changes}))}


#: tampered contents: name -> (change(arrays) -> arrays, still a possible result?)
TAMPER = {
    "as saved": (lambda a: a, True),
    "integral float status": (lambda a: {**a, "status_codes": a["status_codes"].astype(float)}, True),
    "extra member": (lambda a: {**a, "notes": np.zeros(3)}, True),
    "float status": (lambda a: {**a, "status_codes": a["status_codes"] + 0.5}, False),
    "unknown status": (lambda a: {**a, "status_codes": np.full_like(a["status_codes"], 7)}, False),
    "negative status": (lambda a: {**a, "status_codes": np.full_like(a["status_codes"], -1)}, False),
    "string status": (lambda a: {**a, "status_codes": np.array(["finished"] * len(a["status_codes"]))}, False),
    "NaN states, finished": (
        lambda a: {
            **a,
            "states_all": np.full_like(a["states_all"], NAN),
            "status_codes": np.zeros_like(a["status_codes"]),
        },
        False,
    ),
    "unsorted times": (lambda a: {**a, "t": a["t"][::-1].copy()}, False),
    "duplicate times": (lambda a: {**a, "t": np.concatenate([a["t"][:1], a["t"][:-1]])}, False),
    "NaN time": (lambda a: {**a, "t": np.where(np.arange(a["t"].size) == 1, NAN, a["t"])}, False),
    "negative time": (lambda a: {**a, "t": a["t"] - 1.0}, False),
    "no times": (
        lambda a: {**a, "t": np.zeros(0), "states_all": a["states_all"][:, :0], "inputs_all": a["inputs_all"][:, :0]},
        False,
    ),
    "complex states": (lambda a: {**a, "states_all": a["states_all"].astype(complex)}, False),
    "boolean inputs": (lambda a: {**a, "inputs_all": np.ones(a["inputs_all"].shape, bool)}, False),
    "negative counts": (lambda a: {**a, "counts": -np.ones_like(a["counts"])}, False),
    "NaN end time": (lambda a: {**a, "end_times": np.full_like(a["end_times"], NAN)}, False),
    "zero gravity": (lambda a: {**a, "plant": a["plant"] * [1.0, 0.0, 1.0]}, False),
    "negative drag": (lambda a: {**a, "plant": a["plant"] - [0.0, 0.0, 1.0]}, False),
    "drag differs from its metadata": (lambda a: {**a, "plant": a["plant"] + [0.0, 0.0, 1.0]}, False),
    "no drag column (written before drag)": (
        lambda a: _with_meta(
            {**a, "plant": a["plant"][:, :2]}, plant={k: v for k, v in _meta(a)["plant"].items() if k != "drag"}
        ),
        True,
    ),
    "metrics width": (lambda a: {**a, "metrics": a["metrics"][:, :-1]}, False),
    "states width": (lambda a: {**a, "states_all": a["states_all"][..., :5]}, False),
    "missing member": (lambda a: {k: v for k, v in a.items() if k != "plant"}, False),
    "0-d times": (lambda a: {**a, "t": np.array(1.0)}, False),
    "single: not a boolean, or for a batch": (
        lambda a: _with_meta(a, single=True if len(a["status_codes"]) > 1 else "yes"),
        False,
    ),
    "wrong state names": (lambda a: _with_meta(a, state_names=["a", "b"]), False),
    "t_final before the times": (lambda a: _with_meta(a, t_final=float(a["t"][-1]) / 2), False),
    "t_final NaN": (lambda a: _with_meta(a, t_final=NAN), False),
    "t_final a string": (lambda a: _with_meta(a, t_final="1"), False),
    "plant eps differs": (lambda a: _with_meta(a, plant={"eps": 0.7, "gravity": 1.0}), False),
    "controller states differ": (
        lambda a: (
            _with_meta(a, controller={"name": "teel"})
            if a["states_all"].shape[-1] > 6
            else _with_meta(a, controller={"name": "hauser"})
        ),
        False,
    ),
    "meta not JSON": (lambda a: {**a, "meta": np.array("{not json")}, False),
    "meta a list": (lambda a: {**a, "meta": np.array("[1, 2]")}, False),
    "meta deeply nested": (lambda a: {**a, "meta": np.array("[" * 100_000 + "]" * 100_000)}, False),
    "meta a number array": (lambda a: {**a, "meta": np.arange(3)}, False),
}


def _bytes_cases(ok: bytes):
    """Damaged files: (name, bytes, still loadable?) — None: either outcome (a flip may miss)."""
    return {
        "empty": (b"", False),
        "half": (ok[: len(ok) // 2], False),
        "one byte short": (ok[:-1], False),
        "text": (b"t,x\n0,1\n", False),
        "zip magic only": (b"PK\x03\x04" + b"\0" * 64, False),
        "random": (bytes(range(256)) * 8, False),
        "npy": (None, False),
    }


@pytest.mark.parametrize("tag", ["single", "batch"])
@pytest.mark.parametrize("change", list(TAMPER))
def test_load_tampered_contents(saved, tag, change, tmp_path):
    path, arrays = saved[tag]
    edit, possible = TAMPER[change]
    bad = tmp_path / "tampered.npz"
    np.savez(bad, **edit(dict(arrays)))
    tally = Tally("api-load", strict=True)
    _check_load(bad, possible, f"{tag}: {change}", tally)


def _check_load(path, possible, case, tally: Tally):
    tally.case("valid" if possible else ("edge" if possible is None else "invalid"))
    try:
        with time_limit(60):
            res = SimulationResult.load(path)
            res.status_names, res.summary(), res.trajectory(0).status_names, res.status_counts()
            res.to_csv(path.parent / "back.csv")
    except PvtolInputError as exc:
        if possible:
            tally.fail("error_on_valid", case, str(exc))
        elif str(path.name) not in str(exc) and str(path) not in str(exc):
            tally.fail("bad_message", case, f"the message does not name the file: {exc}")
        return
    except CaseTimeout as exc:
        return tally.fail("hang", case, str(exc))
    except Exception as exc:
        return tally.fail("foreign_exception", case, f"{type(exc).__name__}: {exc}"[:1500], type(exc).__name__)
    if possible is False:
        tally.fail("accepted_invalid", case, "loaded")


def _huge_header(path, arrays):
    """An archive whose t.npy header promises 10^12 values (8 TB) over 8 bytes of data."""
    from numpy.lib import format as npy

    with zipfile.ZipFile(path, "w") as z:
        for key, value in arrays.items():
            buf = io.BytesIO()
            if key == "t":
                npy.write_array_header_1_0(buf, {"descr": "<f8", "fortran_order": False, "shape": (10**12,)})
                buf.write(b"\0" * 8)
            else:
                np.save(buf, value)
            z.writestr(f"{key}.npy", buf.getvalue())
    return path


@pytest.mark.parametrize(
    "damage",
    [
        "empty",
        "half",
        "one byte short",
        "text",
        "zip magic only",
        "random",
        "npy",
        "folder",
        "fifo",
        "device",
        "missing",
        "not a path",
        "huge header",
    ],
)
def test_load_hostile_files(saved, hostile, damage, tmp_path):
    path, _ = saved["batch"]
    ok = path.read_bytes()
    cases = _bytes_cases(ok)
    target = tmp_path / "damaged.npz"
    if damage == "npy":
        np.save(tmp_path / "array.npy", np.zeros(3))
        target = tmp_path / "array.npy"
    elif damage in cases:
        target.write_bytes(cases[damage][0])
    elif damage == "folder":
        target = hostile.root / "folder.npz"
    elif damage == "fifo":
        target = hostile.root / "fifo.npz"
    elif damage == "device":
        target = type(path)("/dev/zero")
    elif damage == "missing":
        target = hostile.root / "missing" / "x.npz"
    elif damage == "huge header":
        target = _huge_header(tmp_path / "huge.npz", saved["batch"][1])
    tally = Tally("api-load", strict=True)
    if damage == "not a path":
        with pytest.raises(PvtolInputError):
            SimulationResult.load(3.5)
        return
    _check_load(target, False, damage, tally)


@st.composite
def flips(draw, size: int):
    return draw(st.lists(st.tuples(st.integers(0, size - 1), st.integers(1, 255)), min_size=1, max_size=4))


def test_load_flipped_bytes(saved, tmp_path):
    """A few bytes changed anywhere: an error of the package or, where the change is harmless
    (zip padding), a result that works; never another exception."""
    path, _ = saved["single"]
    ok = bytearray(path.read_bytes())
    tally = Tally("api-load", strict=True)

    @settings(max_examples=40, deadline=None, suppress_health_check=_QUIET)
    @given(flips(len(ok)))
    def one(changes):
        data = bytearray(ok)
        for i, x in changes:
            data[i] ^= x
        target = tmp_path / "flipped.npz"
        target.write_bytes(bytes(data))
        _check_load(target, None, f"flips {changes}", tally)

    one()


@st.composite
def tamperings(draw):
    """A saved result changed by one or two of TAMPER, saved compressed or not, and maybe a few bytes flipped."""
    flips = st.lists(st.tuples(st.integers(0, 10**6), st.integers(1, 255)), min_size=1, max_size=3)
    return (
        draw(st.sampled_from(["single", "batch"])),
        draw(st.lists(st.sampled_from(sorted(TAMPER)), min_size=1, max_size=2, unique=True)),
        [] if draw(st.booleans()) else draw(flips),
        draw(st.booleans()),
    )


def _load_fuzz(saved, folder, n: int, strict: bool) -> Tally:
    tally = Tally("api", strict=strict)
    extra = {} if strict else {"database": None, "phases": [Phase.explicit, Phase.generate]}

    @settings(max_examples=n, deadline=None, suppress_health_check=_QUIET, **extra)
    @given(tamperings())
    def one(case):
        tag, changes, flips, compressed = case
        arrays = dict(saved[tag][1])
        try:
            for change in changes:
                arrays = TAMPER[change][0](arrays)
        except (KeyError, IndexError, ValueError, TypeError, RecursionError):  # the second needs what the first removed
            assume(False)
        path = folder / "fuzzed.npz"
        (np.savez_compressed if compressed else np.savez)(path, **arrays)
        if flips:
            data = bytearray(path.read_bytes())
            for i, x in flips:
                data[i % len(data)] ^= x
            path.write_bytes(bytes(data))
        possible = None if flips else all(TAMPER[c][1] for c in changes)  # a flip may hit nothing that matters
        _check_load(path, possible, f"load {tag}: {' + '.join(changes)}; flips {flips}", tally)

    one()
    return tally


def test_load_fuzz(saved, tmp_path):
    """Tampered contents, combined, and flipped bytes: a PvtolInputError naming the file, or a usable result."""
    assert _load_fuzz(saved, tmp_path, FUZZ_DEFAULT, strict=True).counts["cases"] >= 1


@pytest.mark.fuzz
def test_load_fuzz_large(saved, tmp_path):
    tally = _load_fuzz(saved, tmp_path, 1000, strict=False)
    assert tally.counts["cases"] >= 900  # a few drawn pairs of changes do not combine (assume)
    assert not tally.failures(), tally.failures()


def test_load_truncated_anywhere(saved, tmp_path):
    path, _ = saved["batch"]
    ok = path.read_bytes()
    tally = Tally("api-load", strict=True)

    @settings(max_examples=30, deadline=None, suppress_health_check=_QUIET)
    @given(st.integers(0, len(ok) - 1))
    def one(cut):
        target = tmp_path / "cut.npz"
        target.write_bytes(ok[:cut])
        _check_load(target, False, f"cut at {cut} of {len(ok)}", tally)

    one()


# ---------------------------------------------------------------- trajectory(i)


@pytest.mark.parametrize(
    "i, ok",
    [
        (0, True),
        (-2, True),
        (1, True),
        (np.int64(1), True),
        (2, False),
        (-3, False),
        (1.0, False),
        ("0", False),
        (True, False),
        (None, False),
        ([0], False),
        (np.float64(0), False),
        (10**30, False),
    ],
)
def test_trajectory_index(saved, i, ok):
    res = SimulationResult.load(saved["batch"][0])
    if ok:
        assert res.trajectory(i).single
    else:
        with pytest.raises(PvtolInputError, match="trajectory index"):
            res.trajectory(i)


def test_error_type_is_both_value_and_type_error():
    """Wrong-type input is the package's own error, and `except TypeError` still catches it."""
    assert issubclass(PvtolInputError, ValueError) and issubclass(PvtolInputError, TypeError)
    with pytest.raises(TypeError):
        Params(eps="0.1")
    with pytest.raises(ValueError):
        Params(eps=math.nan)


@pytest.mark.parametrize("method", ["save", "to_csv"])
@pytest.mark.parametrize(
    "where", ["a folder", "a folder named .npz", "a FIFO", "a device", "a missing folder", "a NUL byte", "a number"]
)
def test_write_to_hostile_paths(saved, hostile, method, where):
    """Writing a result never replaces a folder, FIFO or device, and a bad path is the package's error."""
    res = SimulationResult.load(saved["single"][0])
    path = {
        "a folder": hostile.dir,
        "a folder named .npz": hostile.root / "folder.npz",
        "a FIFO": hostile.root / "fifo.npz",
        "a device": "/dev/null",
        "a missing folder": hostile.root / "missing" / "x.npz",
        "a NUL byte": str(hostile.root / "a\0.npz"),
        "a number": 3,
    }[where]
    before = sorted(p.name for p in hostile.root.iterdir())
    with pytest.raises(PvtolInputError):
        getattr(res, method)(path)
    assert sorted(p.name for p in hostile.root.iterdir()) == before
    assert os.path.exists("/dev/null") and not os.path.isfile("/dev/null")
