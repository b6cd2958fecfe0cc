"""Sweeps of one parameter: the mapping to simulate, the metrics, the edges, resume, `pvtol sweep`."""

from __future__ import annotations

import inspect
import json
import math
import re
import shlex
from pathlib import Path

import numpy as np
import pytest

import pvtol
from pvtol.analysis import sweep as S
from pvtol.analysis.runner import OUTCOMES, classify
from pvtol.cli.main import main

HAS_NOISE_DELAY = {"noise", "noise_seed", "delay"} <= set(inspect.signature(pvtol.simulate).parameters)
needs_noise_delay = pytest.mark.skipif(not HAS_NOISE_DELAY, reason="simulate(noise=, delay=) not in yet (the lead's)")


def test_grid_values_and_unknown_parameters():
    np.testing.assert_allclose(S.grid_values(0, 0.3, 0.1), [0, 0.1, 0.2, 0.3])
    assert S.grid_values(0, 0.25, 0.1)[-1] == pytest.approx(0.2)
    with pytest.raises(pvtol.PvtolInputError, match="valid: eps, gravity, g_nominal, hold"):
        S.sweep("mass", [1.0])
    with pytest.raises(pvtol.PvtolInputError, match="--to"):
        S.grid_values(1, 0, 0.1)
    with pytest.raises(pvtol.PvtolInputError, match="gravity must be > 0"):
        S.check_values("gravity", [0.0, 1.0], S.Setup())
    with pytest.raises(pvtol.PvtolInputError, match="u1_min < u1_max"):
        S.check_values("u1_max", [-1.0, 1.0], S.Setup(u1_min=0.0))


def test_each_parameter_acts_on_its_own_block():
    base = S.Setup()
    kw = lambda p, v: base.with_value(p, v).simulate_kwargs("paper", converge_tol=1e-3, settle_tol=1e-2)  # noqa: E731
    assert kw("eps", 0.3)["eps"] == 0.3
    g = kw("gravity", 1.2)
    assert g["gravity"] == 1.2 and g["controller"].model.gravity == 1.0
    gn = kw("g_nominal", 1.2)
    assert gn["gravity"] == 1.0 and gn["controller"].model.gravity == 1.2
    assert kw("hold", 0.05)["hold"] == 0.05 and "u_min" not in kw("hold", 0.05)
    assert kw("u1_min", 0.0)["u_min"] == (0.0, -math.inf)
    assert kw("u1_max", 3.0)["u_max"] == (3.0, math.inf)
    u2 = kw("u2_max", 2.0)
    assert u2["u_min"] == (-math.inf, -2.0) and u2["u_max"] == (math.inf, 2.0)
    n = kw("noise", 0.01)
    assert n["noise"] == 0.01 and n["hold"] == S.DEFAULT_SAMPLED_HOLD and n["converge_tol"] == S.NOISE_BALL * 0.01
    assert kw("delay", 0.02)["delay"] == 0.02 and kw("delay", 0.02)["hold"] == S.DEFAULT_SAMPLED_HOLD


def test_sobol_states_fill_the_box():
    X = S.sobol_states(64)
    lo, hi = np.array(S.DEFAULT_BOX).T
    assert X.shape == (64, 6) and np.all(lo <= X) and np.all(hi >= X)
    np.testing.assert_array_equal(X, S.sobol_states(64))  # seeded
    assert np.all(np.abs(X.mean(axis=0) - (lo + hi) / 2) < 0.1 * (hi - lo))


@pytest.fixture(scope="module")
def eps_sweep():
    return S.sweep("eps", [0.0, 0.3, 0.7, 0.9], n_sample=8, progress=False)


def test_sweep_metrics_match_direct_simulations(eps_sweep):
    r = eps_sweep
    for i, e in enumerate(r.values):
        res = pvtol.simulate(
            pvtol.PAPER_X0, S.DEFAULT_T_FINAL, eps=e, converge_tol=S.DEFAULT_CONVERGE_TOL, t_eval=[S.DEFAULT_T_FINAL]
        )
        assert r.example["outcome"][i] == classify(np.atleast_1d(res.status))[0]
        assert r.example["peak_u1"][i] == res.peak_u1 and r.example["min_u1"][i] == res.min_u1
        np.testing.assert_equal(r.example["settling_time"][i], res.settling_time)
    X = S.sobol_states(8)
    res = pvtol.simulate(X, S.DEFAULT_T_FINAL, eps=0.3, converge_tol=S.DEFAULT_CONVERGE_TOL, t_eval=[40.0])
    conv = res.status == pvtol.Status.CONVERGED
    assert r.sample["converged_fraction"][1] == pytest.approx(conv.mean())
    assert r.sample["settling_median"][1] == pytest.approx(np.median(res.settling_time[conv]))
    assert r.sample["peak_u2_max"][1] == pytest.approx(res.peak_u2.max())
    assert list(OUTCOMES[c] for c in r.example["outcome"]) == ["converged", "converged", "converged", "undecided"]


def test_edges_bracket_the_change_of_outcome(eps_sweep):
    up = eps_sweep.edges["upper"]
    assert up["grid"] == [0.7, 0.9] and 0 < up["first_failure"] - up["value"] <= 1e-4
    ok = lambda e: S.example_outcome(S.Setup(eps=e)) == 0  # noqa: E731
    assert ok(up["value"]) and not ok(up["first_failure"])
    low = eps_sweep.edges["lower"]
    assert low["value"] is None and low["converges_to_grid_end"] == 0.0


def converges(t_final=S.DEFAULT_T_FINAL, **kw):
    """The paper's example straight from pvtol.simulate (not through the sweep module): converged?"""
    res = pvtol.simulate(pvtol.PAPER_X0, t_final, converge_tol=S.DEFAULT_CONVERGE_TOL, t_eval=[t_final], **kw)
    return res.status == pvtol.Status.CONVERGED


def lattice(start, stop, step):
    """start, start + step, … up to stop (both ways), rounded like a decimal grid."""
    n = math.floor(abs(stop - start) / step + 1e-9)
    return np.round(start + math.copysign(step, stop - start) * np.arange(n + 1), 12)


def runs_of(values, ok):
    """[first, last] of each run of consecutive values where ok."""
    runs, start = [], None
    for i, o in enumerate(list(ok) + [False]):
        if o and start is None:
            start = i
        elif not o and start is not None:
            runs.append([values[start], values[i - 1]])
            start = None
    return runs


def assert_every_value_converges(values, **kw):
    failing = [v for v in values if not converges(hold=v, **kw)]
    assert not failing, f"the claim covers {failing[:5]}, which do not converge"


def test_largest_hold_and_the_thrust_floor():
    # grid 0.05, 0.1, …: 0.15 is the first grid failure; the dense check (default step 0.05/50 = 0.001)
    # finds one at 0.141, before it, and the windows where it converges again between 0.141 and 0.15
    h = S.largest_hold(0.0, step=0.05, stop=0.3, tol=1e-3)
    assert h["dense_step"] == pytest.approx(0.001) and h["grid"] == pytest.approx([0.1, 0.15])
    assert 0.14 <= h["value"] < h["first_failure"] <= 0.141 and h["first_failure"] - h["value"] <= 1e-3
    assert_every_value_converges(list(lattice(0.05, 0.14, 0.001)) + [h["value"]])
    assert not converges(hold=h["first_failure"])
    again = [v for v in lattice(0.141, 0.149, 0.001) if converges(hold=v)]
    assert again and h["reconverging"]["dense"] == [[v, v] for v in again]  # isolated values on this lattice
    tf = S.thrust_floor()
    assert tf["unbounded"]["min_u1"] < -10 and tf["u1>=0"]["min_u1"] >= 0.0


def test_the_issue_hold_edge_is_the_first_failure_from_the_nominal(tmp_path, capsys):
    # issue 7: the old edge bisected the grid bracket [0.14, 0.145] and landed on its last crossing, 0.1432,
    # though 0.141 does not converge
    assert converges(hold=0.14) and not converges(hold=0.145) and not converges(hold=0.141)
    out = tmp_path / "h"
    assert (
        main(
            [
                "sweep",
                "hold",
                "--from",
                "0",
                "--to",
                "0.2",
                "--step",
                "0.005",
                "--n-sample",
                "0",
                "--out",
                str(out),
                "--no-progress",
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    data = json.loads((out / "summary.json").read_text())
    up = data["edges"]["upper"]
    assert data["edges"]["dense_step"] == up["dense_step"] == pytest.approx(1e-4)  # 0.005 / 50
    assert up["grid"] == pytest.approx([0.14, 0.145]) and up["value"] < 0.141
    # the claim: every value 0, 1e-4, …, up to the edge converges, checked here one simulate at a time
    dense = lattice(0.0, 0.145, 1e-4)
    ok = np.array([converges(hold=v) for v in dense])
    k = int(np.argmin(ok))  # the first dense failure from h = 0
    assert not ok[k] and np.all(ok[:k])
    assert dense[k - 1] <= up["value"] < up["first_failure"] <= dense[k] + 1e-12
    assert converges(hold=up["value"]) and not converges(hold=up["first_failure"])
    # beyond it the example converges again (the old edge, 0.1432, is in such a window): every dense value
    # that converges beyond the first failure lies in a listed window, and every listed window converges
    windows = up["reconverging"]["dense"]
    assert windows and any(lo <= 0.1432 <= hi for lo, hi in windows)
    np.testing.assert_allclose(windows, runs_of(dense[k + 1 :], ok[k + 1 :]), rtol=0, atol=1e-12)
    # the resolution and the windows are stated in every output
    report = (out / "report.md").read_text()
    for where in (text, report):
        assert f"every value in [0, {up['value']:.6g}] converges at resolution 0.0001" in where
        assert f"[{windows[0][0]:.6g}, {windows[0][1]:.6g}]" in where


def test_reconverging_windows_on_the_dense_check_and_on_the_grid():
    # hold: 0.13 and 0.14 converge, 0.145 does not, 0.1472 converges again, 0.15 does not
    grid = [0.13, 0.14, 0.145, 0.1472, 0.15]
    assert [converges(hold=h) for h in grid] == [True, True, False, True, False]
    r = S.sweep("hold", grid, n_sample=0, dense_step=1e-4, progress=False)
    up = r.edges["upper"]
    assert up["anchor"] == 0.13 and up["dense_checked"] == 149 and up["grid"] == [0.14, 0.145]
    assert up["reconverging"]["grid"] == [[0.1472, 0.1472]]
    dense = lattice(0.13, 0.145, 1e-4)[1:-1]
    ok = np.array([converges(hold=v) for v in dense])
    k = int(np.argmin(ok))
    assert np.all(ok[:k]) and dense[k - 1] <= up["value"] < up["first_failure"] <= dense[k] + 1e-12
    np.testing.assert_allclose(up["reconverging"]["dense"], runs_of(dense[k + 1 :], ok[k + 1 :]), rtol=0, atol=1e-12)
    assert "on the dense check" in r.edge_text() and "0.1472 on the grid" in r.edge_text()


def test_converging_at_every_grid_value_is_not_a_claim_between_them():
    # both grid values converge, but 0.1406 between them does not: the edge is there, not "the grid's end"
    r = S.sweep("hold", [0.13, 0.1425], n_sample=0, dense_step=1e-4, progress=False)
    up = r.edges["upper"]
    assert up["grid"] is None and up["value"] is not None and not converges(hold=up["first_failure"])
    assert_every_value_converges(lattice(0.13, up["value"], 1e-4))
    assert up["reconverging"]["dense"][-1][1] == 0.1425  # the grid's end converges again
    tidy = S.sweep("hold", [0.13, 0.14], n_sample=0, dense_step=1e-3, progress=False).edges["upper"]
    assert tidy["value"] is None and tidy["converges_to_grid_end"] == 0.14 and tidy["dense_checked"] == 9
    assert_every_value_converges(lattice(0.13, 0.14, 1e-3))


def test_the_lower_edge_walks_down_from_the_nominal():
    r = S.sweep("eps", [-2.0, -1.0, 0.0], n_sample=0, t_final=200.0, progress=False)
    low, up = r.edges["lower"], r.edges["upper"]
    assert up["value"] is None and low["dense_step"] == pytest.approx(0.02) and low["grid"] == [-1.0, -2.0]
    dense = lattice(0.0, -2.0, 0.02)
    ok = converges(t_final=200.0, eps=dense)  # one batched simulate, eps per trajectory
    k = int(np.argmin(ok))
    assert np.all(ok[:k]) and dense[k] - 1e-12 <= low["first_failure"] < low["value"] <= dense[k - 1]
    assert converges(t_final=200.0, eps=low["value"]) and not converges(t_final=200.0, eps=low["first_failure"])
    assert r.edge_text().startswith(f"lower: {low['value']:.6g} (first failure")


def test_a_small_hold_is_decided_by_the_loop_not_by_the_step_limit():
    # a step per sample: at h = 1e-4 the default 200,000 steps end the run at t = 20 s, before ε = 0.3 converges
    cut = pvtol.simulate(pvtol.PAPER_X0, 40.0, eps=0.3, hold=1e-4, converge_tol=1e-3, t_eval=[40.0])
    assert cut.status == pvtol.Status.STEP_LIMIT and converges(eps=0.3, hold=1e-4, max_steps=10**6)
    assert S.example_outcome(S.Setup(eps=0.3, hold=1e-4)) == 0


def test_batched_dense_checks_equal_one_value_at_a_time():
    for param, values in (("eps", np.linspace(0.7, 0.85, 13)), ("gravity", [0.12, 0.15, 1.0, 2.0, 4.5])):
        batched = S.example_outcomes(param, values, S.Setup(), t_final=60.0)
        one = [S.example_outcome(S.Setup().with_value(param, v), t_final=60.0) for v in values]
        assert batched.tolist() == one and len(set(one)) > 1, param


@needs_noise_delay
def test_noise_and_delay_sweeps_run_sampled():
    r = S.sweep("delay", [0.0, 0.01, 0.3], n_sample=0, progress=False)
    assert r.settings["setup"]["hold"] == S.DEFAULT_SAMPLED_HOLD
    assert [OUTCOMES[c] for c in r.example["outcome"]][:2] == ["converged", "converged"]
    assert OUTCOMES[r.example["outcome"][2]] != "converged"
    n = S.sweep("noise", [0.0, 1e-3], n_sample=0, progress=False)
    assert [OUTCOMES[c] for c in n.example["outcome"]] == ["converged", "converged"]


def test_an_interrupted_sweep_resumes_without_redoing(tmp_path, monkeypatch):
    calls = []
    real = S.sweep_job

    def flaky(payload):
        calls.append(payload["value_index"])
        if payload["value_index"] == 1 and not flaky.fixed:
            raise RuntimeError("killed")
        return real(payload)

    flaky.fixed = False
    monkeypatch.setattr(S, "sweep_job", flaky)
    args = dict(n_sample=4, chunk_size=3, progress=False, folder=tmp_path)
    with pytest.raises(RuntimeError, match="killed"):
        S.sweep("hold", [0.0, 0.05, 0.1], **args)
    assert calls == [0, 0, 1]  # two chunks of value 0 saved, the first of value 1 failed
    flaky.fixed, calls[:] = True, []
    r = S.sweep("hold", [0.0, 0.05, 0.1], resume=True, **args)
    assert calls == [1, 1, 2, 2]
    fresh = S.sweep("hold", [0.0, 0.05, 0.1], n_sample=4, chunk_size=3, progress=False)
    for k, v in fresh.arrays().items():
        np.testing.assert_array_equal(r.arrays()[k], v, err_msg=k)


def test_cli_sweep_end_to_end_and_resume(tmp_path, capsys):
    out = tmp_path / "s"
    argv = [
        "sweep",
        "hold",
        "--from",
        "0.05",
        "--to",
        "0.25",
        "--step",
        "0.1",
        "--n-sample",
        "4",
        "--out",
        str(out),
        "--no-progress",
        "--edge-tol",
        "1e-3",
    ]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "example's edges" in text
    data = json.loads((out / "summary.json").read_text())
    assert [row["value"] for row in data["values"]] == pytest.approx([0.05, 0.15, 0.25])
    assert 0.05 <= data["edges"]["upper"]["value"] < 0.15
    assert data["edges"]["upper"]["grid"] == pytest.approx([0.05, 0.15])
    assert data["edges"]["dense_step"] == pytest.approx(0.002) and data["edges"]["tol"] == 1e-3  # 0.1 / 50
    assert "resolution 0.002" in text and "resolution 0.002" in (out / "report.md").read_text()
    assert (out / "sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with np.load(out / "sweep.npz") as z:
        assert z["trajectory_status"].shape == (15,)
    assert main(argv) == 2 and "--resume" in capsys.readouterr().err  # a used folder needs --resume
    assert main(argv + ["--resume"]) == 0
    capsys.readouterr()
    again = json.loads((out / "summary.json").read_text())
    assert again.pop("run")["argv"][-1] == "--resume" and again == {k: v for k, v in data.items() if k != "run"}


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["sweep", "mass", "--from", "0", "--to", "1", "--step", "1"], "valid: eps, gravity"),
        (["sweep", "eps", "--from", "1", "--to", "0", "--step", "0.1"], "--to"),
        (["sweep", "gravity", "--from", "0", "--to", "1", "--step", "0.5"], "gravity must be > 0"),
        (["sweep", "eps", "--from", "0", "--to", "1", "--step", "-1"], "--step"),
        (["sweep", "eps", "--from", "0", "--to", "1", "--step", "1", "--x0", "0,0,2,0,0,0"], "--x0"),
        (["sweep", "eps", "--from", "0", "--to", "1", "--step", "0.5", "--dense-step", "1e-9"], "--dense-step"),
        (["sweep", "eps", "--from", "0", "--to", "1", "--step", "0.5", "--dense-step", "0"], "--dense-step"),
    ],
)
def test_cli_sweep_bad_input(tmp_path, capsys, argv, needle):
    assert main(argv + ["--out", str(tmp_path / "s"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1


def test_gravity_mismatch_converges_to_the_offset_rest_state():
    # no integral action: plant g = 1.2 under a g = 1 model rests at y = −(1.2 − 1)/b_y = −0.2
    eq = S.Setup(gravity=1.2).equilibrium("paper")
    np.testing.assert_allclose(eq, [0, -0.2, 0, 0, 0, 0], atol=1e-15)
    res = pvtol.simulate(pvtol.PAPER_X0, 40.0, gravity=1.2, t_eval=[40.0])
    np.testing.assert_allclose(res.states[-1], eq, atol=1e-3)
    assert S.Setup(gravity=1.0, g_nominal=1.0).equilibrium("paper") is None
    r = S.sweep("g_nominal", [0.8, 1.0, 1.25], n_sample=4, progress=False)
    assert [OUTCOMES[c] for c in r.example["outcome"]] == ["converged"] * 3
    assert np.all(r.example["settling_time"] > 5) and np.all(r.example["settling_time"] < 40)
    assert r.edges["lower"]["value"] is None and r.edges["upper"]["value"] is None


def test_limits_map_and_its_plot():
    lm = S.limits_map([1.5, 50.0], [2.0, 10.0], t_final=60.0)
    # |u2| <= 2 never recovers the example; with |u2| <= 10 a thrust cap of 1.5 does, one of 50 does not
    assert [[OUTCOMES[c] for c in row] for row in lm["outcome"]] == [
        ["left_domain", "left_domain"],
        ["converged", "left_domain"],
    ]
    from pvtol.viz.robustness import plot_limits_map

    fig = plot_limits_map(lm)
    assert fig.axes and fig.axes[0].get_xlabel() == r"$u_{1,\max}$ [L/T²]"


#: the sweep table (the README's "What the paper's claims look like at scale", now a docs page)
README = Path(__file__).resolve().parents[1] / "docs" / "paper" / "claims-at-scale.md"


@pytest.mark.slow
@pytest.mark.parametrize(
    "question",
    [
        "largest ε > 0 that converges",
        "largest sampling period, ε = 0.3",
        "largest sampling period (zero-order hold, first sample at 0), ε = 0",
    ],
)
def test_the_readme_sweep_edges_are_true_of_every_value_they_cover(tmp_path, capsys, question):
    row = next(line for line in README.read_text(encoding="utf-8").splitlines() if line.startswith(f"| {question} |"))
    figure = float(re.search(r"\*\*(−?[0-9.]+)", row).group(1).replace("−", "-"))
    argv = shlex.split(re.search(r"`(pvtol sweep [^`]*)`", row).group(1))[1:]
    assert main(argv + ["--out", str(tmp_path / "s"), "--no-progress"]) == 0
    up = json.loads((tmp_path / "s" / "summary.json").read_text())["edges"]["upper"]
    stated = float(re.search(r"\] at ([0-9.e-]+)", row).group(1))  # "every … in [0, b] at δ"
    assert up["value"] - 1e-4 < figure <= up["value"] and stated == pytest.approx(up["dense_step"])
    opt = lambda name, default: float(argv[argv.index(name) + 1]) if name in argv else default  # noqa: E731
    t_final, eps = opt("--t-final", S.DEFAULT_T_FINAL), opt("--eps", 0.0)
    dense = list(lattice(0.0, figure, up["dense_step"])) + [figure]
    if argv[1] == "eps":
        assert np.all(converges(t_final=t_final, eps=np.array(dense)))
    else:  # a step per sample: room for all of them
        assert_every_value_converges(dense, t_final=t_final, eps=eps, max_steps=10**6)
    assert not converges(t_final=t_final, max_steps=10**6, **{"eps": eps, argv[1]: up["first_failure"]})
