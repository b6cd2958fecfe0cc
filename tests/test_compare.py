"""pvtol compare: the suite's numbers are the simulator's, limits show, resume skips done pairs."""

import csv
import json

import numpy as np
import pytest

import pvtol
from pvtol.analysis import compare as C
from pvtol.cli.main import main


def test_the_suite_measures_what_it_says():
    comp = C.compare(
        ["paper"], cases=["nominal", "thrust[0,4]", "hold=50ms"], n_sample=8, roa_resolution=4, progress=False
    )
    rows = {r["case"]: r for r in comp.rows()}
    assert set(rows) == {"nominal", "thrust[0,4]", "hold=50ms"} and comp.n_sample == 8
    assert rows["nominal"]["converged_fraction"] == 1.0 and rows["nominal"]["example_outcome"] == "converged"
    assert rows["nominal"]["min_u1"] < 0  # the paper's law uses negative thrust on the sample
    assert rows["thrust[0,4]"]["min_u1"] >= 0 and rows["thrust[0,4]"]["peak_u1"] <= 4  # the limit is applied
    # the example's settling time is the simulator's for the same case
    direct = pvtol.simulate(pvtol.PAPER_X0, C.T_FINAL, converge_tol=C.CONVERGE_TOL, t_eval=[C.T_FINAL])
    assert rows["nominal"]["example_settling"] == pytest.approx(direct.settling_time, rel=0, abs=1e-12)
    # the sample's converged fraction counts exactly the converged trajectories
    sample = C.sample_states(8)
    res = pvtol.simulate(sample, C.T_FINAL, hold=0.05, converge_tol=C.CONVERGE_TOL, t_eval=[C.T_FINAL])
    assert rows["hold=50ms"]["converged_fraction"] == np.mean(res.status_codes == pvtol.Status.CONVERGED)


def test_the_roa_slice_covers_the_strip_at_the_paper_state():
    g = C.roa_slice(4)
    assert g.shape == (16, 6)
    assert np.all(np.abs(g[:, 2]) < np.pi / 2) and np.allclose(sorted(set(g[:, 5])), [-3.75, -1.25, 1.25, 3.75])
    np.testing.assert_array_equal(g[:, [0, 1, 3, 4]], np.tile(np.array(pvtol.PAPER_X0)[[0, 1, 3, 4]], (16, 1)))


@pytest.mark.parametrize(
    "kwargs, word",
    [
        (dict(controllers=["nope"]), "unknown controller"),
        (dict(controllers=["paper"], cases=["sideways"]), "unknown case"),
        (dict(controllers=["paper"], n_sample=0), "n_sample"),
        # past the Sobol sequence's 2**30 points, named before any work
        (dict(controllers=["paper"], n_sample=2**30 + 1), "n_sample must be at most 1073741824"),
    ],
)
def test_bad_names_are_refused(kwargs, word):
    with pytest.raises(pvtol.PvtolInputError, match=word):
        C.compare(progress=False, **kwargs)


def test_cli_writes_the_table_and_resumes(tmp_path, monkeypatch, capsys):
    out = tmp_path / "cmp"
    args = [
        "compare",
        "--controllers",
        "paper",
        "--cases",
        "nominal,eps=0.3,noise",
        "--n-sample",
        "4",
        "--roa-resolution",
        "3",
        "--out",
        str(out),
        "--no-progress",
    ]
    real, calls = C.run_pair, []

    def flaky(payload):
        calls.append(payload["case"])
        if payload["case"] == "noise" and len(calls) == 3:
            raise KeyboardInterrupt
        return real(payload)

    monkeypatch.setattr(C, "run_pair", flaky)
    assert main(args) == 130 and "--resume" in capsys.readouterr().err
    calls.clear()
    assert main([*args, "--resume"]) == 0
    assert calls == ["noise"]  # the two finished pairs were kept, not redone
    with open(out / "compare.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["case"] for r in rows] == ["nominal", "eps=0.3", "noise"]
    assert set(C.METRICS) <= set(rows[0])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["controllers"] == ["paper"] and len(summary["rows"]) == 3
    for png in ("compare.png", "example.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_bad_input_is_one_line(capsys, tmp_path):
    assert main(["compare", "--controllers", "paper,nope", "--out", str(tmp_path / "x"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nope" in err[0] and "Traceback" not in err[0]


@pytest.mark.parametrize("name", pvtol.controllers.available())
def test_every_controller_flies_the_paper_example_from_the_command_line(name, tmp_path, capsys):
    out = tmp_path / f"{name}.npz"
    assert (
        main(
            [
                "simulate",
                "--x0",
                "2,4,1.0471975511965976,3,1,1",
                "--controller",
                name,
                "--t-final",
                "5",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    res = pvtol.SimulationResult.load(out)
    assert res.meta["controller"]["name"] == name and np.all(np.isfinite(res.states))


def test_model_eps_reaches_the_controller(tmp_path):
    out = tmp_path / "r.npz"
    assert (
        main(
            [
                "simulate",
                "--x0",
                "2,4,1,3,1,1",
                "--controller",
                "paper-eps",
                "--eps",
                "0.3",
                "--model-eps",
                "0.3",
                "--t-final",
                "30",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    res = pvtol.SimulationResult.load(out)
    assert res.meta["controller"]["model"]["eps"] == 0.3
    direct = pvtol.simulate(
        [2, 4, 1, 3, 1, 1],
        30.0,
        eps=0.3,
        controller=pvtol.controllers.make("paper-eps", model=pvtol.Params(eps=0.3)),
        t_eval=res.t,
    )
    np.testing.assert_array_equal(res.states, direct.states)
