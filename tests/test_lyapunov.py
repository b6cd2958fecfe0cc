"""Section 4 numerically: P, the sharp |r2| bound, V and V̇ along trajectories, T, and
`pvtol lyapunov` end to end (files, resume, bad input)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import pvtol
from pvtol.analysis import closed_form as cf
from pvtol.analysis import lyapunov as L
from pvtol.cli.main import main

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_P_of_the_paper_and_of_other_gains():
    np.testing.assert_allclose(L.lyapunov_matrix(), [[3.0, 1.0], [1.0, 1.0]], atol=1e-12)
    for ax, bx in [(4.0, 1.0), (0.5, 3.0), (3.0, 0.2)]:
        P = L.lyapunov_matrix(ax, bx)
        A = np.array([[0.0, 1.0], [-bx, -ax]])
        np.testing.assert_allclose(A.T @ P + P @ A, -2 * np.eye(2), atol=1e-10)
        assert np.all(np.linalg.eigvalsh(P) > 0)
    with pytest.raises(pvtol.PvtolInputError, match="Hurwitz"):
        L.lyapunov_matrix(-1.0, 1.0)


def _vdot(z, r2, r3, ax=2.0, bx=1.0, g=1.0):
    """V̇ from its definition: 2 zᵀP(Az + Bu) − 2 r3², u = r1 r2/g − r3."""
    P = L.lyapunov_matrix(ax, bx)
    A = np.array([[0.0, 1.0], [-bx, -ax]])
    r1 = -ax * z[..., 1] - bx * z[..., 0]
    u = r1 * r2 / g - r3
    zdot = z @ A.T + np.stack([np.zeros_like(u), u], axis=-1)
    return 2 * np.einsum("...i,ij,...j->...", z, P, zdot) - 2 * r3**2


def test_the_sharp_r2_bound_is_above_the_papers_tenth_and_is_sharp():
    k = L.guaranteed_r2_bound()
    assert 0.1 < k < 0.2
    rng = np.random.default_rng(1)
    z = rng.normal(size=(200_000, 2))
    r3 = rng.normal(size=200_000) * 3
    r2 = rng.uniform(-k, k, 200_000) * 0.999
    assert np.all(_vdot(z, r2, r3) < 0)
    # just above k* some z, r3 give V̇ > 0: the worst r3 = −(zᵀPB)/2 on the top eigenvector
    P = L.lyapunov_matrix()
    p, d = P[:, 1], np.array([-1.0, -2.0])
    found = False
    for s in (1.0, -1.0):
        kk = s * k * 1.01
        M = -2 * np.eye(2) + 0.5 * np.outer(p, p) + kk * (np.outer(p, d) + np.outer(d, p))
        w, v = np.linalg.eigh(M)
        zz = v[:, -1]
        found |= _vdot(zz, kk, -(zz @ p) / 2) > 0
    assert found


def test_signals_give_the_derivative_of_zPz_and_the_law_r3():
    t = np.linspace(0.0, 3.0, 3001)
    res = pvtol.simulate(pvtol.PAPER_X0, 3.0, t_eval=t, rtol=1e-12, atol=1e-12)
    sig = L.signals(res.states)
    fd = np.gradient(sig["zPz"], t)
    zPz_dot = sig["vdot"] + 2 * sig["r3"] ** 2  # = 2 zᵀPż
    np.testing.assert_allclose(fd[2:-2], zPz_dot[2:-2], rtol=1e-4, atol=1e-4 * np.abs(zPz_dot).max())
    # r3 = ν1 (1 + r2) with ν1 from the closed form
    c = cf.paper_closed_form(pvtol.PAPER_X0, t)
    r2 = -2 * c["y_dot"] - c["y"]
    np.testing.assert_allclose(sig["r3"], c["nu1"] * (1 + r2), atol=1e-8)


def test_T_and_the_tail_on_the_papers_example_match_the_closed_forms():
    from scipy.integrate import quad
    from scipy.optimize import brentq

    o = L.lyapunov_along(np.array([pvtol.PAPER_X0]), t_final=30.0, dt_out=0.01, keep_series=True)

    def r2(t):
        c = cf.paper_closed_form(pvtol.PAPER_X0, np.array([t]))
        return float(-2 * c["y_dot"][0] - c["y"][0])

    # the last time |r2| = 1/10: bracket on a grid, then refine
    grid = np.linspace(0, 30, 3001)
    vals = np.abs([r2(t) for t in grid]) - 0.1
    k = np.flatnonzero(vals >= 0)[-1]
    T_exact = brentq(lambda t: abs(r2(t)) - 0.1, grid[k], grid[k + 1], xtol=1e-12)
    assert o["T"][0] == pytest.approx(T_exact, abs=1e-4)

    # 2 ∫_0^∞ r3² from the closed forms, against V(0) − z0ᵀPz0 of the grid + tail estimate
    def r3sq(t):
        c = cf.paper_closed_form(pvtol.PAPER_X0, np.array([t]))
        return float((c["nu1"][0] * (1 - 2 * c["y_dot"][0] - c["y"][0])) ** 2)

    full = quad(r3sq, 0, 60, limit=400, epsabs=1e-12, epsrel=1e-12)[0] + quad(r3sq, 60, np.inf)[0]
    z0 = np.array([pvtol.PAPER_X0[0], pvtol.PAPER_X0[3]])
    assert o["V0"][0] - z0 @ L.lyapunov_matrix() @ z0 == pytest.approx(2 * full, rel=1e-4)
    assert o["vdot_max_after"][0] < 0 and o["vdot_max_before"][0] > 0


def test_entry_time_edge_cases():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    assert L._r2_entry_time(t, np.array([0.0, 0.05, 0.0, 0.0]), 0.1) == 0.0
    assert math.isnan(L._r2_entry_time(t, np.array([0.0, 0.0, 0.0, 0.5]), 0.1))
    assert L._r2_entry_time(t, np.array([0.3, -0.2, 0.0, 0.0]), 0.1) == pytest.approx(1.5)


def test_no_violation_for_the_papers_gains_and_violations_for_a_weak_x_loop():
    X = pvtol.analysis.theorem.sobol_states(64, seed=1)
    good = L.lyapunov_along(X, t_final=30.0)
    assert np.all(np.isfinite(good["T"])) and np.all(good["vdot_max_after"] < 0)
    # x gains (0.5, 1): the sharp bound is 0, and the check must find V̇ > 0 after T
    weak = pvtol.PaperController(gains=pvtol.PaperGains(x=(0.5, 1.0)))
    assert L.guaranteed_r2_bound(weak) == 0.0
    bad = L.lyapunov_along(X, t_final=60.0, controller=weak)
    assert np.sum(bad["vdot_max_after"] > 0) >= 1


# -- the command line

SMALL = ["--n", "24", "--chunk-size", "8", "--t-final", "20", "--no-progress"]


def test_cli_end_to_end(tmp_path, capsys):
    out = tmp_path / "ly"
    code, stdout, err = run(capsys, "lyapunov", *SMALL, "--out", out)
    assert code == 0 and err == "" and "violations of V-dot <= 0 after T: 0" in stdout
    names = {p.name for p in out.iterdir()}
    assert {"summary.json", "lyapunov.npz", "lyapunov_example.png", "report.md", "chunks"} <= names
    s = json.loads((out / "summary.json").read_text())
    assert s["n"] == 24 and s["violations"] == 0 and s["T"]["undetermined"] == 0
    np.testing.assert_allclose(s["P"], [[3, 1], [1, 1]], atol=1e-12)
    assert 5.0 < s["example"]["T"] < 5.6
    assert (out / "lyapunov_example.png").read_bytes()[:8] == PNG_SIGNATURE
    with np.load(out / "lyapunov.npz") as d:
        assert d["T"].shape == (24,) and d["example_V"].shape == d["example_t"].shape
        assert np.all(np.diff(d["example_V"][d["example_t"] >= s["example"]["T"]]) < 0)  # V decreases after T


def test_cli_resume(tmp_path, capsys, monkeypatch):
    import pvtol.analysis.lyapunov as mod

    real = mod.lyapunov_chunk
    calls = []

    def interrupted(payload):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(payload)

    out = tmp_path / "res"
    monkeypatch.setattr(mod, "lyapunov_chunk", interrupted)
    assert run(capsys, "lyapunov", *SMALL, "--out", out)[0] == 130
    calls.clear()
    monkeypatch.setattr(mod, "lyapunov_chunk", lambda p: calls.append(1) or real(p))
    code, _, _ = run(capsys, "lyapunov", *SMALL, "--out", out, "--resume")
    assert code == 0 and len(calls) == 2
    s = json.loads((out / "summary.json").read_text())
    assert s["n"] == 24 and s["violations"] == 0


@pytest.mark.parametrize(
    "argv, option", [(["--box", "theta=0:1.58"], "--box"), (["--dt-out", "0"], "--dt-out"), (["--n", "-3"], "--n")]
)
def test_cli_bad_input(tmp_path, capsys, argv, option):
    code, out, err = run(capsys, "lyapunov", *argv, "--out", tmp_path / "bad", "--no-progress")
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and option in err
    assert "Traceback" not in err
