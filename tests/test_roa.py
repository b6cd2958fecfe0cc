"""Region-of-attraction maps: the grid, the classification against direct simulation, Theorem 1 on a
slice, the command line end to end, resume, and bad input."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import pvtol
from pvtol.analysis import roa, runner
from pvtol.cli.main import main

#: the message for an unknown controller lists every registered name
VALID_CONTROLLERS = f"valid: {', '.join(pvtol.controllers.available())}"

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
HALF_PI = math.pi / 2
# near the edge of the domain at eps = 0.3: converged and diverged cells, and cells outside |theta| < pi/2
EDGE = dict(axes=("theta", "theta_dot"), ranges=((1.3, 1.9), (-3.0, 3.0)), resolution=6)


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def edge_map():
    return roa.roa_map(**EDGE, eps=0.3)


# -- the grid


def test_grid_is_cell_centres_in_ij_order_with_the_paper_state_elsewhere():
    g = roa.make_grid(("x_dot", "y"), ((-1.0, 1.0), (0.0, 4.0)), 4, fixed={"theta": 0.25})
    v0, v1 = g.values
    np.testing.assert_allclose(v0, [-0.75, -0.25, 0.25, 0.75])
    np.testing.assert_allclose(v1, [0.5, 1.5, 2.5, 3.5])
    X = g.initial_states()
    assert X.shape == (16, 6)
    i, j = 2, 3
    np.testing.assert_allclose(X[i * 4 + j], [2.0, v1[j], 0.25, v0[i], 1.0, 1.0])  # x, y_dot, theta_dot from x0
    assert g.fixed == {"x": 2.0, "theta": 0.25, "y_dot": 1.0, "theta_dot": 1.0}


def test_the_open_theta_strip_has_every_cell_centre_inside_the_domain():
    g = roa.make_grid(("theta", "theta_dot"), ((-HALF_PI, HALF_PI), (-1, 1)), 50)
    assert not roa.outside_domain("paper", g.initial_states()).any()


# -- the map agrees with simulating each cell directly


def test_map_classifies_each_cell_as_a_direct_simulation_does(edge_map):
    m = edge_map
    g = roa.make_grid(**EDGE)
    X = g.initial_states()
    inside = np.abs(X[:, 2]) < HALF_PI
    res = pvtol.simulate(
        X[inside],
        roa.DEFAULTS["t_final"],
        eps=0.3,
        converge_tol=roa.DEFAULTS["converge_tol"],
        max_steps=roa.DEFAULTS["max_steps"],
        t_eval=[roa.DEFAULTS["t_final"]],
    )
    codes = np.full(len(X), roa.OUTSIDE_DOMAIN)
    codes[inside] = runner.classify(res.status)
    np.testing.assert_array_equal(m.outcome.ravel(), codes)
    counts = m.counts()
    assert counts["outside_domain"] == 18 and counts["converged"] > 0 and counts["diverged"] > 0
    assert sum(counts.values()) == 36 and m.n_simulated == 18
    assert m.converged_fraction == counts["converged"] / 18
    peak = np.full(len(X), np.nan)
    peak[inside] = res.peak_u1
    np.testing.assert_array_equal(m.peak_u1.ravel(), peak)
    conv = m.outcome == roa.CONVERGED
    assert np.all(np.isnan(m.settling_time[~conv])) and np.all(np.isfinite(m.settling_time[conv]))
    assert np.all(np.isnan(m.peak_u2[m.outcome == roa.OUTSIDE_DOMAIN]))


def test_the_early_stop_does_not_change_the_settling_time():
    kw = dict(axes=("x", "theta"), ranges=((-10, 10), (-1.4, 1.4)), resolution=3, eps=0.3)
    m = roa.roa_map(**kw)
    assert np.all(m.outcome == roa.CONVERGED)
    X = roa.make_grid(kw["axes"], kw["ranges"], 3).initial_states()
    full = pvtol.simulate(X, 80.0, eps=0.3, t_eval=[80.0])  # no early stop, a longer horizon
    np.testing.assert_allclose(m.settling_time.ravel(), full.settling_time, rtol=1e-6)


def test_theorem_1_on_a_slice_every_cell_of_the_theta_strip_converges_at_eps_0():
    m = roa.roa_map(("theta", "theta_dot"), ((-HALF_PI, HALF_PI), (-10, 10)), 10, eps=0.0)
    assert m.counts()["converged"] == 100 and m.converged_fraction == 1.0


def test_a_short_horizon_leaves_cells_undecided():
    m = roa.roa_map(("x", "y"), ((-5, 5), (-5, 5)), 2, t_final=2.0)
    assert np.all(m.outcome == roa.UNDECIDED)


def test_figures(edge_map):
    from pvtol.viz.roa import plot_roa_outcomes, plot_roa_settling

    fig = plot_roa_outcomes(edge_map)
    labels = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    c = edge_map.counts()
    assert f"outside domain ({c['outside_domain']})" in labels and f"converged ({c['converged']})" in labels
    assert not any(label.startswith("undecided") for label in labels)  # empty classes are not listed
    fig = plot_roa_settling(edge_map)
    image = fig.axes[0].images[0].get_array()
    assert np.ma.count_masked(image) == 36 - c["converged"]
    np.testing.assert_array_equal(image.T.filled(-1) >= 0, edge_map.outcome == roa.CONVERGED)


# -- library input errors


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(axes=("theta", "phi")), r"unknown state 'phi'; valid: x, y, theta, x_dot, y_dot, theta_dot"),
        (dict(axes=("theta", "theta")), "given twice"),
        (dict(axes=("theta",)), "exactly two"),
        (dict(ranges=((1, 0), (0, 1))), "low < high"),
        (dict(ranges=((0, 1),)), "one \\(low, high\\) pair per axis"),
        (dict(resolution=1), "resolution must be in 2"),
        (dict(resolution=2.5), "whole number"),
        (dict(fixed={"theta": 0.1}), "theta is also a swept axis"),
        (dict(fixed={"z": 0.1}), "unknown state 'z'"),
        (dict(axes=("x", "y"), fixed={"theta": 2.0}), "no cell of the slice lies in the paper law's domain"),
        (dict(converge_tol=0.1), "converge_tol = 0.1 must be below settle_tol"),
        (dict(controller="nope"), f"unknown controller 'nope'; {VALID_CONTROLLERS}"),
        (dict(rtol=0.0), "rtol"),
    ],
)
def test_bad_input_is_refused_with_the_fix(kw, match, tmp_path):
    args = dict(axes=("theta", "theta_dot"), ranges=((-1, 1), (-1, 1)), resolution=3, folder=tmp_path / "out")
    args.update(kw)
    with pytest.raises(pvtol.PvtolInputError, match=match):
        roa.roa_map(**args)
    assert not (tmp_path / "out").exists()  # refused before any chunk was written


# -- the command line


def test_cli_end_to_end(tmp_path, capsys):
    out = tmp_path / "map"
    code, stdout, err = run(
        capsys,
        "roa",
        "--axes",
        "theta,theta_dot",
        "--ranges",
        "-2:2,-3:3",
        "--resolution",
        "5",
        "--eps",
        "0.3",
        "--fixed",
        "x=-1,y_dot=0",
        "--chunk-size",
        "7",
        "--no-progress",
        "--out",
        str(out),
    )
    assert code == 0 and err == ""
    names = {p.name for p in out.iterdir()}
    assert {"summary.json", "roa.npz", "roa_outcomes.png", "roa_settling.png", "report.md", "chunks"} <= names
    assert not any(n.startswith(".") for n in names)
    for name in ("roa_outcomes.png", "roa_settling.png"):
        data = (out / name).read_bytes()
        assert data[:8] == PNG_SIGNATURE and len(data) > 1000
        assert f"wrote {out / name}" in stdout
    s = json.loads((out / "summary.json").read_text())
    assert s["axes"] == ["theta", "theta_dot"] and s["resolution"] == 5 and s["eps"] == 0.3
    assert s["fixed"] == {"x": -1.0, "y": 4.0, "x_dot": 3.0, "y_dot": 0.0}
    assert s["settings"]["t_final"] == 60.0 and s["settings"]["converge_tol"] == 1e-3
    with np.load(out / "roa.npz") as z:
        outcome = z["outcome"]
        assert outcome.shape == z["settling_time"].shape == z["peak_u1"].shape == z["peak_u2"].shape == (5, 5)
        assert list(z["outcome_names"]) == list(roa.ROA_OUTCOMES)
        np.testing.assert_allclose(z["values0"], [-1.6, -0.8, 0.0, 0.8, 1.6])
    # theta = ±1.6 is outside |theta| < pi/2: its own class, not simulated
    assert np.all(outcome[[0, 4]] == roa.OUTSIDE_DOMAIN) and not np.any(outcome[1:4] == roa.OUTSIDE_DOMAIN)
    assert s["counts"] == {n: int(np.sum(outcome == k)) for k, n in enumerate(roa.ROA_OUTCOMES)}
    assert s["n_simulated"] == 15 and s["converged_fraction"] == s["counts"]["converged"] / 15
    # the library gives the same map
    m = roa.roa_map(("theta", "theta_dot"), ((-2, 2), (-3, 3)), 5, eps=0.3, fixed={"x": -1, "y_dot": 0})
    np.testing.assert_array_equal(m.outcome, outcome)
    report = (out / "report.md").read_text()
    assert f"converged fraction {s['converged_fraction']:.4f}" in report and "| outside_domain | 10 |" in report


def test_cli_resume_runs_only_the_missing_chunks(tmp_path, capsys, monkeypatch):
    argv = [
        "roa",
        "--axes",
        "x,y",
        "--ranges",
        "-3:3,-3:3",
        "--resolution",
        "4",
        "--chunk-size",
        "4",
        "--no-progress",
        "--t-final",
        "30",
    ]
    real, calls = roa._job, []

    def interrupted(payload):
        calls.append(payload["x0"][0].copy())
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(payload)

    monkeypatch.setattr(roa, "_job", interrupted)
    out = tmp_path / "r"
    code, stdout, err = run(capsys, *argv, "--out", str(out))
    assert code == 130 and "run again with --resume" in err
    assert len(list((out / "chunks").glob("chunk_*.npz"))) == 2 and not (out / "summary.json").exists()
    code, stdout, err = run(capsys, *argv, "--out", str(out))  # without --resume: refused
    assert code == 2 and "--resume" in err
    monkeypatch.setattr(roa, "_job", lambda p: (calls.append(p["x0"][0].copy()), real(p))[1])
    calls.clear()
    code, stdout, err = run(capsys, *argv, "--out", str(out), "--resume")
    assert code == 0, err
    assert len(calls) == 2  # chunks 2 and 3 only
    np.testing.assert_array_equal(np.array(calls)[:, :2], [[0.75, -2.25], [2.25, -2.25]])
    fresh = tmp_path / "fresh"
    monkeypatch.setattr(roa, "_job", real)
    assert run(capsys, *argv, "--out", str(fresh))[0] == 0
    with np.load(out / "roa.npz") as a, np.load(fresh / "roa.npz") as b:
        for k in ("outcome", "settling_time", "peak_u1", "peak_u2"):
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    code, stdout, err = run(capsys, *argv, "--eps", "0.1", "--out", str(out), "--resume")
    assert code == 2 and "other settings" in err


BASE = ["roa", "--axes", "theta,theta_dot", "--ranges", "-1:1,-1:1", "--resolution", "3", "--no-progress"]


def _with(option, value):
    argv = list(BASE)
    if option in argv:
        argv[argv.index(option) + 1] = value
    else:
        argv += [option, value]
    return argv


@pytest.mark.parametrize(
    "argv, needle",
    [
        (_with("--axes", "theta,phi"), "--axes: unknown state 'phi'; valid: x, y, theta, x_dot, y_dot, theta_dot"),
        (_with("--axes", "theta,theta"), "--axes: 'theta' is given twice"),
        (_with("--axes", "theta"), "--axes: expected two comma-separated state names"),
        (_with("--ranges", "-1-1,0:1"), "--ranges: range '-1-1' is malformed: write LOW:HIGH"),
        (_with("--ranges", "0:1"), "--ranges: expected two ranges A:B,C:D"),
        (_with("--ranges", "1:0,0:1"), "--ranges: the range of theta must have low < high"),
        (_with("--ranges", "a:1,0:1"), "--ranges: 'a' is not a number"),
        (_with("--resolution", "1"), "--resolution must be in 2"),
        (_with("--fixed", "theta=0.1"), "--fixed: theta is also a swept axis; drop theta=0.1"),
        (_with("--fixed", "q=1"), "--fixed: unknown state 'q'; valid: x, y"),
        (_with("--fixed", "x"), "--fixed: 'x' is malformed: write NAME=VALUE"),
        (
            ["roa", "--axes", "x,y", "--ranges", "-1:1,-1:1", "--fixed", "theta=pi/2"],
            "--ranges/--fixed: no cell of the slice lies in the paper law's domain",
        ),
        (_with("--converge-tol", "0.5"), "--converge-tol = 0.5 must be below --settle-tol"),
        (_with("--controller", "nope"), f"--controller: unknown controller 'nope'; {VALID_CONTROLLERS}"),
    ],
)
def test_cli_bad_input_exit_2_one_line(tmp_path, capsys, argv, needle):
    out = tmp_path / "never"
    code, stdout, err = run(capsys, *argv, "--out", str(out))
    assert code == 2 and stdout == ""
    assert err.count("\n") == 1 and err.startswith("pvtol roa: error: ") and "Traceback" not in err
    assert needle in err, err
    assert not out.exists()


def test_values_may_be_multiples_of_pi():
    from pvtol.cli.roa import ranges_list, value

    assert value("pi") == math.pi and value("-pi/2") == -HALF_PI and value("3pi/4") == 0.75 * math.pi
    assert value("0.5*pi") == HALF_PI and value("-1e-3") == -1e-3
    assert ranges_list("-pi/2:pi/2,-5:5") == ((-HALF_PI, HALF_PI), (-5.0, 5.0))


def test_readme_slice_eps_0_converges_everywhere_and_eps_03_fails_only_near_the_edge():
    kw = dict(axes=("theta", "theta_dot"), ranges=((-HALF_PI, HALF_PI), (-5, 5)), resolution=60)
    m0 = roa.roa_map(**kw, eps=0.0)
    assert m0.converged_fraction == 1.0
    m3 = roa.roa_map(**kw, eps=0.3)
    bad = m3.outcome != roa.CONVERGED
    assert bad.any()
    theta = m3.grid.values[0]
    assert np.all(np.abs(theta[np.nonzero(bad)[0]]) > 1.4)


def test_help(capsys):
    code, out, err = run(capsys, "roa", "--help")
    assert code == 0 and out.startswith("usage: pvtol roa") and "--axes" in out and "--resume" in out


@pytest.mark.parametrize("n", [1, 2, 3, 10, 16, 18, 1000, 160_000])
def test_cell_order_is_a_permutation_that_spreads_neighbours(n):
    order = roa.cell_order(n)
    np.testing.assert_array_equal(np.sort(order), np.arange(n))
    if n >= 1000:  # the first chunk of 10 % of the cells samples the whole range, not its start
        first = order[: n // 10]
        assert first.max() > 0.9 * n and first.min() < 0.1 * n


def test_diverged_means_beyond_the_bound_theorem_1_transients_exceed_1e6_and_still_converge():
    kw = dict(axes=("x", "y"), ranges=((1.5, 2.5), (24.5, 25.5)), resolution=2, eps=0.0)  # y0 ≈ 25
    assert np.all(roa.roa_map(**kw).outcome == roa.DIVERGED)
    big = roa.roa_map(**kw, diverge_bound=1e100)
    assert np.all(big.outcome == roa.CONVERGED) and np.all(big.peak_u1 > 1e6)
