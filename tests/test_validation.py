"""Every bad input raises PvtolInputError (a ValueError) whose message names the argument."""

from __future__ import annotations

import re

import numpy as np
import pytest
from conftest import PAPER_X0

import pvtol
from pvtol import PaperController, Params, PvtolInputError, PythonController
from pvtol.analysis.closed_form import paper_closed_form, second_order_free_response
from pvtol.analysis.lyapunov import closed_form_tail, lyapunov_along, signals
from pvtol.analysis.margin import is_hurwitz, routh_array, routh_hurwitz, spectral_abscissa
from pvtol.controllers import make
from pvtol.model import from_olfati_saber, linearize, to_olfati_saber, vector_field

#: the message for an unknown controller lists every registered name
VALID_CONTROLLERS = f"valid: {', '.join(pvtol.controllers.available())}"


def test_error_type_is_a_value_error():
    assert issubclass(PvtolInputError, ValueError)


SIMULATE_CASES = [
    # (keyword overrides, regexes the message must match)
    ({"x0": [np.nan, 0, 0, 0, 0, 0]}, ["x0", "finite"]),
    ({"x0": [0, 0, 0, np.inf, 0, 0]}, ["x0", "finite", r"index \(3,\)"]),
    ({"x0": [[0, 0, 0, 0, 0, 0], [0, 0, 0, 0, np.nan, 0]]}, ["x0", "finite", r"\(1, 4\)"]),
    ({"x0": [1, 2, 3]}, ["x0", r"\(6,\) or \(N, 6\)", r"\(3,\)"]),
    ({"x0": np.zeros((2, 5))}, ["x0", r"\(N, 6\)"]),
    ({"x0": np.zeros((1, 1, 6))}, ["x0", "shape"]),
    ({"x0": np.zeros((0, 6))}, ["x0", "no rows"]),
    ({"x0": "abc"}, ["x0", "numbers"]),
    ({"x0": [0, 0, np.pi / 2, 0, 0, 0]}, ["x0", "theta", "pi/2"]),
    ({"x0": [0, 0, -2.0, 0, 0, 0]}, ["x0", "theta"]),
    ({"x0": [[0, 0, 0, 0, 0, 0], [0, 0, 1.6, 0, 0, 0]]}, ["x0", "theta", "row 1"]),
    ({"controller": "pid"}, ["unknown controller", "'pid'", re.escape(VALID_CONTROLLERS)]),
    ({"controller": 42}, ["unknown controller", re.escape(VALID_CONTROLLERS)]),
    ({"method": "euler"}, ["unknown method", "'euler'", "rk4", "dopri5", "dop853"]),
    ({"method": "rk4", "dt": 0.0}, ["dt", "> 0"]),
    ({"method": "rk4", "dt": -1e-3}, ["dt", "> 0"]),
    ({"method": "rk4", "dt": 20.0}, ["dt", "t_final"]),
    ({"dt": 1e-3}, ["dt", "adaptive", "rtol"]),
    ({"method": "dopri5", "dt": 1e-3}, ["dt", "dopri5"]),
    ({"rtol": 0.0}, ["rtol", "> 0"]),
    ({"rtol": -1e-6}, ["rtol", "> 0"]),
    ({"rtol": 1e-16}, ["rtol", "1e-13"]),
    ({"method": "rk4", "rtol": 1e-14}, ["rtol", "1e-13"]),
    ({"rtol": np.nan}, ["rtol", "finite"]),
    ({"atol": -1.0}, ["atol", ">= 0"]),
    ({"t_final": 0.0}, ["t_final", "> 0"]),
    ({"t_final": -5.0}, ["t_final", "> 0"]),
    ({"t_final": np.inf}, ["t_final", "finite"]),
    ({"t_final": "ten"}, ["t_final", "number"]),
    ({"t_eval": [0.0, 5.0, 11.0]}, ["t_eval", r"\[0, t_final\]"]),
    ({"t_eval": [-1.0, 5.0]}, ["t_eval", r"\[0, t_final\]"]),
    ({"t_eval": [0.0, 5.0, 5.0]}, ["t_eval", "increasing"]),
    ({"t_eval": [3.0, 2.0]}, ["t_eval", "increasing"]),
    ({"t_eval": []}, ["t_eval", "empty"]),
    ({"t_eval": [[0.0, 1.0]]}, ["t_eval", "1-dimensional"]),
    ({"t_eval": [0.0, np.nan]}, ["t_eval", "finite"]),
    ({"bogus": 1}, ["unknown argument", "bogus", "valid:", "t_eval", "rtol", "controller"]),
    ({"rtoll": 1e-6, "tfinal": 3}, ["rtoll", "tfinal", "valid:"]),
    ({"u_min": (1.0, 0.0), "u_max": (0.5, 1.0)}, ["u_min", "u_max", "below"]),
    ({"u_min": (1.0, 1.0), "u_max": (1.0, 2.0)}, ["u_min", "u_max"]),
    ({"u_min": (1.0,)}, ["u_min", r"\(u1, u2\)"]),
    ({"u_max": (np.nan, 1.0)}, ["u_max"]),
    ({"x0": np.zeros((3, 6)), "eps": [0.0, 0.1]}, ["x0", "3 rows", "eps", "2 values"]),
    ({"eps": [0.0, 0.1], "gravity": [1.0, 2.0, 3.0]}, ["eps", "gravity"]),
    ({"eps": np.nan}, ["eps", "finite"]),
    ({"eps": [[0.1]]}, ["eps", "1-dimensional"]),
    ({"gravity": 0.0}, ["gravity", "> 0"]),
    ({"gravity": [1.0, -1.0]}, ["gravity", "> 0"]),
    ({"hold": -0.1}, ["hold", ">= 0"]),
    ({"converge_tol": 0.0}, ["converge_tol", "> 0"]),
    ({"diverge_bound": -1.0}, ["diverge_bound", "> 0"]),
    ({"settle_tol": 0.0}, ["settle_tol", "> 0"]),
    ({"max_steps": 0}, ["max_steps", "positive"]),
    ({"max_steps": 10.5}, ["max_steps", "whole"]),
    ({"first_step": 0.0}, ["first_step", "> 0"]),
]


@pytest.mark.parametrize(
    "overrides, patterns", SIMULATE_CASES, ids=[",".join(sorted(c[0])) + f"-{i}" for i, c in enumerate(SIMULATE_CASES)]
)
def test_simulate_rejects_bad_input(overrides, patterns):
    kw = {"x0": PAPER_X0, "t_final": 10.0, **overrides}
    with pytest.raises(PvtolInputError) as info:
        pvtol.simulate(**kw)
    msg = str(info.value)
    for pat in patterns:
        assert re.search(pat, msg), (pat, msg)
    assert "\n" not in msg  # one line, as the CLI prints it


def test_good_input_passes():
    """Guard: the baseline of the cases above is accepted."""
    res = pvtol.simulate(PAPER_X0, 10.0)
    assert res.status == pvtol.Status.FINISHED


# ------------------------------------------------------------------ other entry points

OTHER_CASES = [
    (lambda: Params(gravity=0.0), ["gravity", "> 0"]),
    (lambda: Params(eps=np.inf), ["eps", "finite"]),
    (lambda: Params(eps="a lot"), ["eps", "number"]),
    (lambda: PaperController(target=(np.nan, 0.0)), ["target x\\*", "finite"]),
    (lambda: PaperController(gains=3), ["gains", "PaperGains"]),
    (lambda: PaperController(gains={"y": (1, 1), "z": (1, 1)}), ["gains", "z", "valid: y, x, nu"]),
    (lambda: PaperController(model="moon"), ["model", "Params"]),
    (lambda: PythonController(fn=3), ["PythonController", "callable"]),
    (lambda: make("paper", speed=1), ["controller 'paper'", "speed"]),
    (lambda: make(PaperController(), gains=None), ["controller options"]),
    (lambda: PaperController()([0.0, 1.0]), ["state", r"\(6,\)"]),
    (lambda: PaperController()([np.nan, 0, 0, 0, 0, 0]), ["state", "finite"]),
    (lambda: vector_field(np.zeros(5), np.zeros(2)), ["state", r"\(6,\)"]),
    (lambda: vector_field(np.zeros(6), np.zeros(3)), ["u", r"\(2,\)"]),
    (lambda: vector_field(np.zeros((3, 6)), np.zeros((2, 2))), ["state", "rows", "u"]),
    (lambda: linearize(state=np.zeros((2, 6))), ["state", r"\(6,\)"]),
    (lambda: linearize(u=[np.inf, 0]), ["u", "finite"]),
    (lambda: to_olfati_saber(np.zeros(6), np.nan), ["eps", "finite"]),
    (lambda: from_olfati_saber(np.zeros(4), 0.1), ["zw", r"\(6,\)"]),
    (lambda: second_order_free_response(1.0, 1.0, 0.0, 0.0, [-1.0]), ["t", ">= 0"]),
    (lambda: second_order_free_response(1.0, "b", 0.0, 0.0, [1.0]), ["b", "number"]),
    (lambda: second_order_free_response(1.0, 1.0, np.inf, 0.0, [1.0]), ["q0", "finite"]),
    (lambda: paper_closed_form(PAPER_X0, [0.0, np.nan]), ["t", "finite"]),
    (lambda: paper_closed_form([0, 0, 1.6, 0, 0, 0], [0.0]), ["theta"]),
    (
        lambda: paper_closed_form(PAPER_X0, [0.0], controller=PythonController(fn=lambda t, s: (0, 0))),
        ["controller", "PaperController"],
    ),
    # analysis entry points: strings, dicts, None and ragged lists are refused, not handed to numpy
    *[(lambda b=b: lyapunov_along(b, t_final=0.1), ["X0"]) for b in ("abc", {"a": 1}, None, [[1.0], [1.0, 2.0]])],
    *[(lambda b=b: signals(b), ["states"]) for b in ("abc", {"a": 1}, None, [[1.0], [1.0, 2.0]], np.zeros((2, 5)))],
    (lambda: closed_form_tail([[1.0], [1.0, 2.0]], 1.0), ["x0"]),
    *[(lambda b=b: spectral_abscissa(b), ["J"]) for b in ("abc", {"a": 1}, None, [[1.0], [1.0, 2.0]], np.zeros(3))],
    (lambda: is_hurwitz("abc"), ["J", "string"]),
    *[(lambda b=b: routh_hurwitz(b), ["coeffs"]) for b in ("abc", {"a": 1}, [[1.0], [1.0, 2.0]], np.eye(2))],
    (lambda: routh_array({"a": 1}), ["coeffs"]),
]


@pytest.mark.parametrize("call, patterns", OTHER_CASES, ids=[f"case{i}" for i in range(len(OTHER_CASES))])
def test_other_entry_points_reject_bad_input(call, patterns):
    with pytest.raises(PvtolInputError) as info:
        call()
    for pat in patterns:
        assert re.search(pat, str(info.value)), (pat, str(info.value))


def test_params_must_be_params():
    with pytest.raises(TypeError, match="Params"):
        vector_field(np.zeros(6), np.zeros(2), params={"eps": 0.1})
