"""Local robustness in ε: the gain K, the Routh array, the Hurwitz interval, `pvtol margin`."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import pvtol
from pvtol.analysis import margin as M
from pvtol.cli.main import main

#: the message for an unknown controller lists every registered name
VALID_CONTROLLERS = f"valid: {', '.join(pvtol.controllers.available())}"

# the paper law linearized at hover by hand: u1 = 1 − y − 2ẏ, u2 = x + 4ẋ − 6θ − 4θ̇
K_BY_HAND = np.array([[0, -1, 0, 0, -2, 0], [1, 0, -6, 4, 0, -4]], dtype=float)


def test_gain_by_complex_step_is_the_hand_linearization_and_matches_finite_differences(rng):
    ctrl = pvtol.PaperController()
    np.testing.assert_allclose(M.gain_matrix("paper"), K_BY_HAND, atol=1e-13)
    np.testing.assert_allclose(M.finite_difference_gain(ctrl), K_BY_HAND, atol=1e-8)
    # away from hover too: complex step on the NumPy source against differences of the compiled law
    for _ in range(3):
        s = rng.uniform(-1, 1, 6) * [2, 2, 1, 2, 2, 1]
        np.testing.assert_allclose(
            M._complex_step_paper(ctrl, s), M.finite_difference_gain(ctrl, s), rtol=1e-7, atol=1e-7
        )


def test_a_python_controller_is_linearized_by_differences():
    law = pvtol.PythonController(fn=lambda t, s: (1.0 - s[1] - 2 * s[4], s[0] + 4 * s[3] - 6 * s[2] - 4 * s[5]))
    np.testing.assert_allclose(M.gain_matrix(law), K_BY_HAND, atol=1e-9)
    assert M.stability_interval(law).exact_max == pytest.approx(0.8, abs=1e-9)


def test_routh_array_of_known_polynomials():
    np.testing.assert_allclose(M.routh_array([1, 3, 3, 1])[:, 0], [1, 3, 8 / 3, 1])
    assert M.routh_hurwitz(np.poly([-1, -1, -1]))
    assert not M.routh_hurwitz([1, 1, 1, 2])  # a1 a2 = 1 < a0 a3 = 2
    assert not M.routh_hurwitz([1, 0, 1])  # roots ±i: a zero pivot
    assert not M.routh_hurwitz(np.poly([-1, 2]))


@given(st.lists(st.tuples(st.floats(0.05, 3) | st.floats(-3, -0.05), st.floats(0, 3)), min_size=1, max_size=3))
def test_routh_agrees_with_the_roots(pairs):
    roots = []
    for re, im in pairs:
        roots += [complex(re, im), complex(re, -im)] if im > 1e-3 else [re]
    coeffs = np.real(np.poly(roots))
    assert M.routh_hurwitz(coeffs) == all(r.real < 0 for r in roots)


def test_the_paper_law_is_hurwitz_for_eps_below_0_8_and_unbounded_below():
    r = M.stability_interval("paper")
    assert r.eps_min is None
    assert abs(r.eps_max - 0.8) <= 1e-4
    assert r.exact_min is None and r.exact_max == pytest.approx(0.8, abs=1e-9)
    assert r.routh_agrees and r.checks["routh_at_ends"] == [True, True]
    # closed form: det(sI − J) = (s + 1)² (s⁴ + 4(1 − ε)s³ + (6 − ε)s² + 4s + 1)
    for e in (-3.0, 0.37, 1.5):
        want = np.polymul(np.poly([-1, -1]), [1, 4 * (1 - e), 6 - e, 4, 1])
        np.testing.assert_allclose(np.poly(M.closed_loop_jacobian(e)), want, atol=1e-9)
        got = [np.polynomial.polynomial.polyval(e, c) for c in r.char_poly]
        np.testing.assert_allclose(got, want, atol=1e-9)
    # the pair crossing at ε = 0.8 sits at ±i√5, and for ε → −∞ the decay rate vanishes like 10/ε²
    assert r.crossing["upper"]["eigenvalue"][1] == pytest.approx(math.sqrt(5), abs=1e-3)
    far = {f["eps"]: f["max_real"] for f in r.far_field}
    assert far[-1000.0] == pytest.approx(-10 / 1000**2, rel=0.05)
    assert all(a < b for a, b in zip([far[-10.0], far[-100.0]], [far[-100.0], far[-1000.0]]))
    # the grid the plot shows: Hurwitz exactly inside the interval
    assert np.array_equal(r.hurwitz[np.abs(r.grid - 0.8) > 1e-3], r.grid[np.abs(r.grid - 0.8) > 1e-3] < 0.8)


def test_a_finite_lower_end_and_a_far_end_are_found_not_assumed_unbounded():
    r = M.affine_interval(np.diag([-1.0, -1.0, -2.0]), np.diag([-1.0, 0.5, 0.1]))  # stable for ε ∈ (−1, 2)
    assert abs(r.eps_min + 1) <= 1e-4 and abs(r.eps_max - 2) <= 1e-4
    # an end beyond the scan's reach is still found (the determinants have a root there)
    r = M.affine_interval(np.diag([-1.0, -1.0]), np.diag([0.0, 1e-4]), eps_far=10.0)
    assert abs(r.eps_max - 1e4) <= 1e-4 * 10 and r.eps_min is None


def test_margin_predicts_the_nonlinear_simulation_near_hover():
    x0 = np.array([1e-3, 0, 1e-3, 0, 0, 0])
    inside = pvtol.simulate(x0, 60.0, eps=0.75, t_eval=[0, 60.0])
    outside = pvtol.simulate(x0, 60.0, eps=0.85, t_eval=[0, 60.0])
    assert np.linalg.norm(inside.states[-1]) < 0.5 * np.linalg.norm(x0)
    assert np.linalg.norm(outside.states[-1]) > 2 * np.linalg.norm(x0)


def test_a_controller_that_does_not_stabilize_hover_is_refused():
    bad = pvtol.PythonController(fn=lambda t, s: (1.0, 0.0))
    with pytest.raises(pvtol.PvtolInputError, match="does not stabilize hover"):
        M.stability_interval(bad)


def test_cli_margin_end_to_end(tmp_path, capsys):
    out = tmp_path / "m"
    assert main(["margin", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "(-inf, 0.8000)" in text and "eps_min = -inf," in text  # the printed end says -inf, not None
    data = json.loads((out / "summary.json").read_text())
    assert data["eps_min"] == "-inf" and abs(data["eps_max"] - 0.8) <= 1e-4  # unbounded below: "-inf", not null
    grid = data["grid"]
    assert len(grid["eps"]) == len(grid["eigenvalues_real"]) and len(grid["eigenvalues_real"][0]) == 6
    assert (out / "margin.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "unbounded" in (out / "report.md").read_text()
    with np.load(out / "margin.npz") as z:
        np.testing.assert_allclose(z["K"], K_BY_HAND, atol=1e-12)


@pytest.mark.parametrize(
    "argv, needle",
    [(["--controller", "nope"], VALID_CONTROLLERS), (["--tol", "-1"], "--tol"), (["--eps-far", "x"], "--eps-far")],
)
def test_cli_margin_bad_input(tmp_path, capsys, argv, needle):
    assert main(["margin", "--out", str(tmp_path / "m"), *argv]) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1
