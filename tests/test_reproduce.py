"""The paper's section 5 as a library function: pvtol.analysis.reproduce."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest

import pvtol
from pvtol.analysis.reproduce import COLUMNS, PAPER_EPS, reproduce
from pvtol.simulation import output_grid


@pytest.fixture(scope="module")
def rep():
    return reproduce()


def test_defaults_are_the_papers_example(rep):
    assert rep.eps == PAPER_EPS == (0.0, 0.1, 0.2, 0.3)
    assert rep.x0 == pytest.approx((2, 4, math.pi / 3, 3, 1, 1), abs=1e-15)
    assert rep.t_final == 20.0
    assert rep.batch.t[0] == 0.0 and rep.batch.t[-1] == 20.0
    assert np.allclose(np.diff(rep.batch.t), 0.01)
    assert rep.batch.states.shape == (4, 2001, 6)
    assert rep.batch.eps.tolist() == list(PAPER_EPS)
    assert np.all(rep.batch.states[:, 0] == np.array(pvtol.PAPER_X0))


def test_every_eps_up_to_0_3_finishes_and_settles(rep):
    for row in rep.rows:
        assert row["status"] in ("finished", "converged")
        assert 0 < row["settling_time"] < rep.t_final
        assert row["final_norm"] < rep.settle_tol


def test_table_has_the_listed_columns(rep):
    keys = [k for k, _, _ in COLUMNS]
    for needed in (
        "eps",
        "status",
        "settling_time",
        "peak_abs_u1",
        "min_u1",
        "peak_abs_u2",
        "max_abs_theta",
        "final_norm",
        "max_deviation",
        "worst_state",
    ):
        assert needed in keys
    for row in rep.rows:
        assert set(keys) <= set(row)
        assert set(row["deviation"]) == set(pvtol.STATE_NAMES)
    md = rep.to_markdown().splitlines()
    assert len(md) == 2 + len(rep.eps)
    assert all(line.startswith("|") and line.endswith("|") for line in md)
    n_cells = len(COLUMNS)
    for line in md:  # escaped pipes (\|) are not cell separators
        assert line.replace("\\|", "").count("|") == n_cells + 1
    for _, header, _ in COLUMNS:
        assert header in md[0]


def test_json_dict_round_trips(rep):
    d = json.loads(json.dumps(rep.to_dict(), allow_nan=False))
    assert d["eps"] == list(rep.eps)
    assert d["x0"] == list(rep.x0)
    assert d["controller"]["name"] == "paper"
    assert len(d["rows"]) == len(rep.eps)
    assert d["rows"][3]["eps"] == 0.3
    assert d["rows"][3]["max_deviation"] == pytest.approx(rep.row(0.3)["max_deviation"])


def test_reference_deviation_is_exactly_zero(rep):
    row = rep.row(0.0)
    assert row["max_deviation"] == 0.0
    assert row["max_relative_deviation"] == 0.0
    assert all(v == 0.0 for v in row["deviation"].values())
    assert row["worst_state"] is None


def test_deviation_grows_with_eps(rep):
    devs = [rep.row(e)["max_deviation"] for e in rep.eps]
    assert all(a < b for a, b in itertools.pairwise(devs))
    rel = [rep.row(e)["max_relative_deviation"] for e in rep.eps]
    assert all(a < b for a, b in itertools.pairwise(rel))


def test_deviation_matches_the_stored_trajectories(rep):
    s0 = rep.result(0.0).states
    for e in rep.eps[1:]:
        diff = np.abs(rep.result(e).states - s0)
        row = rep.row(e)
        assert row["max_deviation"] == pytest.approx(diff.max(), rel=1e-12)
        k = int(np.argmax(diff.max(axis=0)))
        assert row["worst_state"] == pvtol.STATE_NAMES[k]
        for j, name in enumerate(pvtol.STATE_NAMES):
            assert row["deviation"][name] == pytest.approx(diff[:, j].max(), rel=1e-12)


def test_peaks_bound_the_stored_trajectories(rep):
    for e in rep.eps:
        res, row = rep.result(e), rep.row(e)
        u, s = res.inputs, res.states
        assert row["peak_abs_u1"] >= np.abs(u[:, 0]).max()
        assert row["peak_abs_u2"] >= np.abs(u[:, 1]).max()
        assert row["min_u1"] <= u[:, 0].min()
        assert row["max_abs_theta"] >= np.abs(s[:, 2]).max()
        assert row["max_abs_theta"] < math.pi / 2  # stays in the law's domain
        assert row["peak_abs_u1"] >= res.peak_u1 and row["min_u1"] <= res.min_u1
        assert row["peak_abs_u2"] == pytest.approx(np.abs(u[0, 1]))  # u2 peaks at t = 0 here
        # and they are not wildly above the fine grid (dt_out = 0.01 resolves the inputs)
        assert row["peak_abs_u1"] == pytest.approx(np.abs(u[:, 0]).max(), rel=1e-3)


def test_negative_thrust_is_used(rep):
    # the paper: the law does not need u1 > 0; at its own example u1 starts at (1 + r2)/cos θ = −10
    for e in rep.eps:
        assert rep.row(e)["min_u1"] < 0
    u1_0 = rep.result(0.0).inputs[0, 0]
    assert u1_0 == pytest.approx((1 + (-2 * 1 - 4)) / math.cos(math.pi / 3), rel=1e-12)


def test_settling_time_is_when_the_norm_stays_below_tol(rep):
    for e in rep.eps:
        res, ts = rep.result(e), rep.row(e)["settling_time"]
        norm = np.linalg.norm(res.states, axis=1)
        assert np.all(norm[res.t > ts + 1e-9] < rep.settle_tol)
        before = norm[res.t <= ts]
        assert before[-1] >= rep.settle_tol
        assert ts - res.t[res.t <= ts][-1] <= rep.dt_out


def test_runs_equal_separate_simulations(rep):
    alone = pvtol.simulate(pvtol.PAPER_X0, 20.0, eps=0.3, t_eval=rep.batch.t)
    np.testing.assert_allclose(rep.result(0.3).states, alone.states, rtol=0, atol=1e-9)


def test_short_horizon_reports_not_settled():
    r = reproduce((0.0, 0.3), t_final=3.0, dt_out=0.05)
    assert all(math.isnan(row["settling_time"]) for row in r.rows)
    assert "not settled" in r.to_markdown()
    assert math.isnan(r.to_dict()["rows"][0]["settling_time"])  # kept NaN; the writer spells it "NaN"
    from pvtol.analysis.store import encode_json

    d = json.loads(json.dumps(encode_json(r.to_dict()), allow_nan=False))
    assert d["rows"][0]["settling_time"] == "NaN"


def test_eps_zero_is_added_as_reference():
    r = reproduce([0.3], t_final=2.0, dt_out=0.1)
    assert r.eps == (0.0, 0.3)
    assert r.row(0.0)["max_deviation"] == 0.0 and r.row(0.3)["max_deviation"] > 0


@pytest.mark.parametrize(
    "kwargs, word",
    [
        (dict(eps_values=[]), "eps_values"),
        (dict(eps_values=[0.0, 0.1, 0.1]), "repeated"),
        (dict(eps_values=[0.0, float("nan")]), "eps_values"),
        (dict(dt_out=0.0), "dt_out"),
        (dict(dt_out=30.0), "dt_out"),
        (dict(t_final=-1.0), "t_final"),
        (dict(x0=(0, 0, 2.0, 0, 0, 0)), "theta"),
        (dict(x0=(0, 0, 0)), "x0"),
        (dict(method="euler"), "method"),
    ],
)
def test_bad_input_is_a_clear_error(kwargs, word):
    with pytest.raises(pvtol.PvtolInputError, match=word):
        reproduce(**kwargs)


def test_output_grid_ends_on_t_final():
    g = output_grid(1.0, 0.3)
    assert g[0] == 0.0 and g[-1] == 1.0 and np.all(np.diff(g) > 0)
    assert np.allclose(g[:-1], [0.0, 0.3, 0.6, 0.9])
    assert output_grid(20.0, 0.01).size == 2001


def test_settling_time_is_the_last_crossing_seen_on_a_fine_grid():
    """The simulator finds the crossing by exact steps; a 1 ms grid, interpolated, must agree."""
    t = np.linspace(0, 20, 20001)
    res = pvtol.simulate(pvtol.PAPER_X0, 20.0, t_eval=t)
    norm = np.linalg.norm(res.states, axis=1)
    k = np.flatnonzero(norm >= 1e-2)[-1]
    t_grid = t[k] + (t[k + 1] - t[k]) * (norm[k] - 1e-2) / (norm[k] - norm[k + 1])
    assert abs(res.settling_time - t_grid) < 1e-6
