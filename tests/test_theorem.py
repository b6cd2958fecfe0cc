"""Theorem 1 at scale: the box, the Sobol sample, classification and re-check, the peak-growth
fit, the independent LTV check, and `pvtol theorem` end to end (files, resume, bad input)."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys

import numpy as np
import pytest
from conftest import scipy_reference

import pvtol
from pvtol.analysis import theorem as T
from pvtol.cli.main import main

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


# -- the box and the sample


def test_parse_box_replaces_only_the_named_ranges():
    box = T.parse_box("x=-1:2, theta=-1.5:1.5")
    assert box["x"] == (-1.0, 2.0) and box["theta"] == (-1.5, 1.5)
    assert box["y"] == T.DEFAULT_BOX["y"] and box["theta_dot"] == T.DEFAULT_BOX["theta_dot"]
    assert list(box) == list(pvtol.STATE_NAMES)


@pytest.mark.parametrize(
    "text, match",
    [
        ("theta=-1.6:1", "strictly inside"),
        ("z=0:1", "NAME=LOW:HIGH"),
        ("x=1:1", "empty"),
        ("x=0", "LOW:HIGH"),
        ("x=a:1", "numbers"),
        ("", "empty"),
    ],
)
def test_bad_boxes_are_refused_with_the_fix(text, match):
    with pytest.raises(pvtol.PvtolInputError, match=match) as info:
        T.parse_box(text)
    assert "--box" in str(info.value)


def test_default_box_keeps_a_margin_from_the_singularity():
    lo, hi = T.DEFAULT_BOX["theta"]
    assert hi == pytest.approx(math.pi / 2 - T.THETA_MARGIN) and lo == -hi and T.THETA_MARGIN > 0


def test_sobol_sample_is_seeded_inside_the_box_and_spread():
    box = T.parse_box("x=0:1,theta=-0.5:0.5")
    a = T.sobol_states(512, box, seed=3)
    assert a.shape == (512, 6)
    np.testing.assert_array_equal(a, T.sobol_states(512, box, seed=3))
    assert not np.allclose(a, T.sobol_states(512, box, seed=4))
    for k, name in enumerate(pvtol.STATE_NAMES):
        lo, hi = box[name]
        assert np.all((a[:, k] >= lo) & (a[:, k] <= hi))
        # a balanced Sobol set: each half of every range holds exactly half the points
        assert np.sum(a[:, k] < 0.5 * (lo + hi)) == 256


@pytest.mark.filterwarnings("ignore:.*balance properties:UserWarning")
@pytest.mark.parametrize("seed", [0, 1, 7, 2**40 + 3])
def test_sobol_points_are_scipys_engine_bit_for_bit(seed):
    """pvtol's own scrambled Sobol (no scipy.stats import) gives the very numbers of scipy's
    engine: fast-forwarded blocks, a prefix of any length, the sequence's last points, and every
    dimension it supports."""
    from scipy.stats import qmc

    from pvtol.analysis import _sobol

    for start, count in [(0, 1), (0, 1000), (5, 77), (20_000, 20_000), (2**20 - 3, 9), (2**30 - 4, 4)]:
        engine = qmc.Sobol(6, scramble=True, seed=seed)
        if start:
            engine.fast_forward(start)
        np.testing.assert_array_equal(_sobol.scrambled_sobol(6, seed, start, count), engine.random(count))
    for d in range(1, _sobol.MAX_DIM + 1):
        np.testing.assert_array_equal(
            _sobol.scrambled_sobol(d, seed, 0, 64), qmc.Sobol(d, scramble=True, seed=seed).random_base2(6)
        )
    np.testing.assert_array_equal(_sobol.direction_numbers(6), qmc.Sobol(6, scramble=False)._sv)


def test_sampling_imports_no_scipy_stats_and_stops_at_2_to_the_30():
    code = (
        "import sys, pvtol.analysis.theorem as T, pvtol.analysis.sweep as S, pvtol.analysis.compare as C\n"
        "T.sobol_states(100); S.sobol_states(10); C.sample_states(10)\n"
        "print('scipy.stats' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
    with pytest.raises(pvtol.PvtolInputError, match="n must be at most 1073741824"):
        T.sobol_states(2**30 + 1)
    with pytest.raises(pvtol.PvtolInputError, match="at most 2\\*\\*30"):
        T.sobol_block(2**30 - 5, 10, T.check_box(T.DEFAULT_BOX), 0)


# -- statistics


def test_peak_growth_recovers_a_known_power_law():
    rng = np.random.default_rng(0)
    delta = 10 ** rng.uniform(-3, math.log10(math.pi / 2), 20_000)
    delta[:3] = math.pi / 2  # θ0 = 0 belongs to the last bin
    theta0 = (math.pi / 2 - delta) * rng.choice([-1, 1], delta.size)
    g = T.peak_growth(theta0, 5.0 * delta**-2.0, 3.0 * delta**-1.0)
    assert g["slopes"]["u1"]["all_points"] == pytest.approx(-2.0, abs=1e-9)
    assert g["slopes"]["u2"]["all_points"] == pytest.approx(-1.0, abs=1e-9)
    assert g["slopes"]["u1"]["median"] == pytest.approx(-2.0, abs=0.05)
    assert sum(r["count"] for r in g["bins"]) == delta.size
    edges = [r["delta_lo"] for r in g["bins"]]
    assert edges[0] == pytest.approx(1e-3) and g["bins"][-1]["delta_hi"] == pytest.approx(math.pi / 2)


def test_percentiles_ignore_nan_and_end_at_the_max():
    q = T.percentiles([1.0, 2.0, np.nan, 3.0, 4.0])
    assert q["p50"] == 2.5 and q["max"] == 4.0 and q["p50"] <= q["p90"] <= q["p99"] <= q["p99.9"] <= q["max"]


# -- the independent check


def test_ltv_reference_agrees_with_an_independent_scipy_run_of_the_full_loop():
    times = np.array([0.5, 2.0, 5.0, 10.0])
    ref = T.ltv_reference(pvtol.PAPER_X0, times)
    full = scipy_reference(pvtol.PAPER_X0, times)
    np.testing.assert_allclose(ref["x"][0], full[:, 0], rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(ref["x_dot"][0], full[:, 3], rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(ref["y"][0], full[:, 1], atol=1e-10)
    np.testing.assert_allclose(ref["theta"][0], full[:, 2], atol=1e-8)


def test_ltv_check_passes_on_the_simulator_and_flags_a_wrong_one(monkeypatch):
    X = T.sobol_states(24, seed=5)
    good = T.ltv_check(X, rtol=1e-10, atol=1e-12)
    assert good["n_disagree"] == 0 and max(good["max_rel"].values()) < 1e-6
    # the same check against a simulator that flies another x loop must see it
    import pvtol.analysis.ltv as mod

    real = mod.simulate
    wrong = pvtol.PaperController(gains=pvtol.PaperGains(x=(2.0, 1.1)))
    monkeypatch.setattr(mod, "simulate", lambda *a, **k: real(*a, controller=wrong, **k))
    bad = T.ltv_check(X, rtol=1e-10, atol=1e-12)
    assert bad["n_disagree"] == len(X) and bad["max_rel"]["x"] > 1e-3


def test_check_subsample_takes_the_prefix_and_the_edge():
    X = T.sobol_states(300)
    idx = T.check_subsample(X, 50, 5)
    delta = math.pi / 2 - np.abs(X[:, 2])
    assert set(range(50)) <= set(idx) and set(np.argsort(delta)[:5]) <= set(idx) and len(idx) <= 55


# -- the run


@pytest.fixture(scope="module")
def small_run():
    return T.run_theorem(256, chunk_size=128, n_check=16, n_check_edge=4, progress=False)


def test_every_state_of_a_small_run_converges(small_run):
    s = small_run.summary
    assert s["counts"] == {"converged": 256, "diverged": 0, "left_domain": 0, "undecided": 0}
    assert s["counterexamples"] == 0 and len(small_run.counterexamples) == 0
    assert s["independent_check"]["n_disagree"] == 0
    pc = s["percentiles"]["peak_u1"]
    assert pc["p50"] <= pc["p90"] <= pc["max"] == s["worst"]["peak_u1"]["value"]
    # a trajectory converged means |state| < converge_tol at its end, before the horizon
    assert np.all(small_run.data["final_norm"] < T.DEFAULTS["converge_tol"])
    assert np.all(small_run.data["t_end"] < T.DEFAULTS["t_final"])


def test_non_converged_trajectories_are_rechecked_and_listed():
    # a tiny diverge_bound makes "divergence" a setting: every state starts above it; the re-check
    # (bound x 1e3) clears the ones whose transient stays below 1e3 and confirms the others
    res = T.run_theorem(64, diverge_bound=1.0, chunk_size=64, n_check=0, progress=False)
    s = res.summary
    assert s["counts"]["diverged"] == 64
    assert 0 < s["counterexamples"] < 64 and s["recheck"]["after"]["converged"] == 64 - s["counterexamples"]
    assert (
        s["recheck"]["n_candidates"] == s["counts"]["diverged"] + s["counts"]["left_domain"] + s["counts"]["undecided"]
    )
    assert s["counterexamples"] == len(res.counterexamples) > 0
    direct = pvtol.simulate(
        res.candidates,
        240.0,
        t_eval=[240.0],
        rtol=1e-12,
        atol=1e-14,
        converge_tol=1e-3,
        diverge_bound=1e3,
        max_steps=2_000_000,
    )
    confirmed = np.atleast_1d(direct.status) == pvtol.Status.DIVERGED
    np.testing.assert_array_equal(res.candidates[confirmed], res.counterexamples)


def test_bad_arguments_name_themselves():
    with pytest.raises(pvtol.PvtolInputError, match="n must"):
        T.run_theorem(0)
    with pytest.raises(pvtol.PvtolInputError, match="rtol"):
        T.run_theorem(4, rtol=-1.0, progress=False)
    with pytest.raises(pvtol.PvtolInputError, match="seed"):
        T.sobol_states(4, seed=-1)


# -- the command line

SMALL = ["--n", "96", "--chunk-size", "32", "--n-check", "8", "--no-progress"]


def _read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.reader(fh))


def test_cli_end_to_end(tmp_path, capsys):
    out = tmp_path / "th"
    code, stdout, err = run(capsys, "theorem", *SMALL, "--out", out)
    assert code == 0 and err == ""
    assert "converged 96" in stdout and "counterexamples 0" in stdout
    names = {p.name for p in out.iterdir()}
    assert {
        "summary.json",
        "theorem.npz",
        "counterexamples.csv",
        "candidates.csv",
        "peak_growth.png",
        "report.md",
        "chunks",
    } <= names
    assert not any(n.startswith(".") for n in names)
    s = json.loads((out / "summary.json").read_text())
    assert s["n"] == 96 and sum(s["counts"].values()) == 96
    assert _read_csv(out / "counterexamples.csv") == [list(T.CSV_COLUMNS)]
    assert (out / "peak_growth.png").read_bytes()[:8] == PNG_SIGNATURE
    with np.load(out / "theorem.npz") as data:
        np.testing.assert_array_equal(data["x0"], T.sobol_states(96))
        assert data["peak_u1"].shape == (96,)
    assert "counterexamples to Theorem 1 after the re-check: 0" in (out / "report.md").read_text()


def test_cli_writes_counterexamples_with_full_states(tmp_path, capsys):
    out = tmp_path / "cx"
    code, stdout, err = run(capsys, "theorem", *SMALL, "--diverge-bound", "1", "--out", out)
    assert code == 0
    rows = _read_csv(out / "counterexamples.csv")
    assert rows[0] == list(T.CSV_COLUMNS) and len(rows) > 1
    states = np.array([[float(v) for v in r[:6]] for r in rows[1:]])
    X = T.sobol_states(96)
    # each row is one of the sampled states, written in full precision
    assert all(np.any(np.all(s == X, axis=1)) for s in states)
    assert {r[6] for r in rows[1:]} <= {"diverged", "left_domain"}


def test_cli_resume_after_an_interruption_redoes_only_the_missing_chunks(tmp_path, capsys, monkeypatch):
    import pvtol.analysis.theorem as mod

    real = mod.theorem_chunk
    calls = []

    def interrupted(payload):
        calls.append(payload["x0"][0, 0])
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(payload)

    out = tmp_path / "res"
    monkeypatch.setattr(mod, "theorem_chunk", interrupted)
    code, _, err = run(capsys, "theorem", *SMALL, "--out", out)
    assert code == 130 and "--resume" in err
    assert len(list((out / "chunks").glob("chunk_*.npz"))) == 1

    def counting(payload):
        calls.append(payload["x0"][0, 0])
        return real(payload)

    calls.clear()
    monkeypatch.setattr(mod, "theorem_chunk", counting)
    code, _, err = run(capsys, "theorem", *SMALL, "--out", out)
    assert code == 2 and "--resume" in err  # a fresh run in a used folder is refused
    code, _, _ = run(capsys, "theorem", *SMALL, "--out", out, "--resume")
    assert code == 0 and len(calls) == 2  # chunks 2 and 3 only
    fresh = tmp_path / "fresh"
    assert run(capsys, "theorem", *SMALL, "--out", fresh)[0] == 0
    with np.load(out / "theorem.npz") as a, np.load(fresh / "theorem.npz") as b:
        for k in ("x0", "status", "peak_u1", "settling_time"):
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)


@pytest.mark.parametrize(
    "argv, option",
    [
        (["--box", "theta=-2:2"], "--box"),
        (["--n", "0"], "--n"),
        (["--box", "w=1:2"], "--box"),
        (["--t-final", "-1"], "--t-final"),
        (["--seed", "x"], "--seed"),
    ],
)
def test_cli_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, option):
    code, out, err = run(capsys, "theorem", *argv, "--out", tmp_path / "bad", "--no-progress")
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and option in err and "Traceback" not in err
    assert not (tmp_path / "bad").exists()  # nothing was started
