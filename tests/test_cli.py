"""The command line, end to end: in-process through main(argv) and once through a subprocess."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pvtol
from pvtol.cli.main import COMMANDS, main

HEADER = "t,x,y,theta,x_dot,y_dot,theta_dot,u1,u2"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
PAPER_X0 = "2,4,1.0471975511965976,3,1,1"
SHORT = ["--t-final", "2", "--dt-out", "0.1"]  # a small case for simulate


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def assert_png(path: Path):
    data = path.read_bytes()
    assert len(data) > 1000 and data[:8] == PNG_SIGNATURE, path


def read_csv(path: Path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    assert ",".join(rows[0]) == HEADER
    return np.array(rows[1:], dtype=float)


# -- version and help


def test_version(capsys):
    code, out, err = run(capsys, "--version")
    assert code == 0 and out.strip() == f"pvtol {pvtol.__version__}" and err == ""


@pytest.mark.parametrize("argv", [["--help"]] + [[name, "--help"] for name in COMMANDS])
def test_help(capsys, argv):
    code, out, err = run(capsys, *argv)
    assert code == 0 and out.startswith(f"usage: pvtol {argv[0] if len(argv) > 1 else ''}".rstrip()) and err == ""


def test_top_level_help_lists_every_command(capsys):
    code, out, _ = run(capsys, "--help")
    assert code == 0 and all(name in out for name in COMMANDS)


# -- reproduce


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    """`pvtol reproduce` at its defaults (the paper's 20 s): folder, exit code and stdout."""
    out = tmp_path_factory.mktemp("cli") / "repro"  # does not exist yet: reproduce creates it
    buf_out, buf_err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(buf_out), contextlib.redirect_stderr(buf_err):
        code = main(["reproduce", "--out", str(out)])
    return out, code, buf_out.getvalue(), buf_err.getvalue()


def test_reproduce_writes_every_file(reproduced):
    out, code, stdout, stderr = reproduced
    assert code == 0 and stderr == ""
    names = {p.name for p in out.iterdir()}
    figs = {
        "fig2_states_eps0.3.png",
        "fig3_states_inputs_eps0.3.png",
        "fig2_states_eps0.png",
        "fig3_states_inputs_eps0.png",
    }
    csvs = {f"trajectory_eps{e}.csv" for e in ("0", "0.1", "0.2", "0.3")}
    assert figs | csvs | {"summary.md", "summary.json"} <= names
    assert not any(n.startswith(".") for n in names)  # no temporary files left behind
    for name in figs:
        assert_png(out / name)
    for name in sorted(names):  # every path written is printed
        assert str(out / name) in stdout


def test_reproduce_csv(reproduced):
    out = reproduced[0]
    for e in ("0", "0.3"):
        table = read_csv(out / f"trajectory_eps{e}.csv")
        assert table.shape == (2001, 9)
        assert table[0, 0] == 0 and table[-1, 0] == pytest.approx(20.0)
        np.testing.assert_allclose(table[0, 1:7], pvtol.PAPER_X0, rtol=1e-9)
        assert table[0, 7] == pytest.approx(-10.0)  # u1(0) = (1 + r2)/cos θ: negative thrust
        assert np.all(np.isfinite(table))


def test_reproduce_summary(reproduced):
    out, _, stdout, _ = reproduced
    d = json.loads((out / "summary.json").read_text())
    assert {"x0", "eps", "t_final", "dt_out", "controller", "method", "rows", "pvtol_version"} <= set(d)
    assert d["eps"] == [0.0, 0.1, 0.2, 0.3]
    assert [r["status"] for r in d["rows"]] == ["finished"] * 4
    for key in (
        "settling_time",
        "peak_abs_u1",
        "min_u1",
        "peak_abs_u2",
        "max_abs_theta",
        "final_norm",
        "max_deviation",
        "worst_state",
        "deviation",
    ):
        assert all(key in r for r in d["rows"])
    assert d["rows"][0]["max_deviation"] == 0.0
    md = (out / "summary.md").read_text()
    table = [line for line in md.splitlines() if line.startswith("|")]
    assert len(table) == 2 + 4
    assert all(line in stdout for line in table)  # the table is printed


def test_reproduce_keeps_results_when_a_figure_fails(tmp_path, capsys, monkeypatch):
    import pvtol.viz

    def broken(fig, path, **kw):
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(pvtol.viz, "save_figure", broken)
    code, out, err = run(capsys, "reproduce", "--out", str(tmp_path / "r"), "--t-final", "3", "--dt-out", "0.1")
    assert code == 2
    assert err.count("\n") == 1 and "No space left" in err and "Traceback" not in err
    assert (tmp_path / "r" / "summary.json").is_file() and (tmp_path / "r" / "trajectory_eps0.3.csv").is_file()


def test_keyboard_interrupt_exits_130(tmp_path, capsys, monkeypatch):
    import pvtol.analysis.reproduce as R

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(R, "reproduce", interrupted)
    code, out, err = run(capsys, "reproduce", "--out", str(tmp_path / "r"))
    assert code == 130 and err.strip() == "pvtol reproduce: interrupted"


# -- simulate


def test_simulate_csv_and_plot(tmp_path, capsys):
    csv_path, png = tmp_path / "traj.csv", tmp_path / "traj.png"
    code, out, err = run(
        capsys, "simulate", "--x0", PAPER_X0, "--eps", "0.3", *SHORT, "--out", str(csv_path), "--plot", str(png)
    )
    assert code == 0 and err == ""
    lines = out.splitlines()
    assert lines[0].startswith("finished; final |state|") and "peak |u1|" in lines[0]
    assert f"wrote {csv_path}" in lines and f"wrote {png}" in lines
    table = read_csv(csv_path)
    assert table.shape == (21, 9) and table[-1, 0] == pytest.approx(2.0)
    assert_png(png)
    # the CSV is the library's trajectory
    ref = pvtol.simulate(pvtol.PAPER_X0, 2.0, eps=0.3, t_eval=table[:, 0])
    np.testing.assert_allclose(table[:, 1:7], ref.states, rtol=1e-8, atol=1e-9)


def test_simulate_npz(tmp_path, capsys):
    path = tmp_path / "traj.npz"
    code, out, err = run(capsys, "simulate", "--x0", "0.5,-1,0.2,0,0,0", *SHORT, "--out", str(path))
    assert code == 0 and err == ""
    res = pvtol.SimulationResult.load(path)
    assert res.status_names == "finished"
    assert res.t.size == 21
    np.testing.assert_allclose(res.states[0], [0.5, -1, 0.2, 0, 0, 0])


def test_simulate_options(tmp_path, capsys):
    # negative first value of --x0, rk4 with its step, custom gains, loose tolerances
    code, out, err = run(capsys, "simulate", "--x0", "-1,0,0,0,0,0", "--method", "rk4", "--dt", "0.01", *SHORT)
    assert code == 0 and out.startswith("finished; "), err
    code, out, err = run(
        capsys,
        "simulate",
        "--x0",
        "1,1,0,0,0,0",
        "--gains",
        "3,2,3,2,3,2",
        "--method",
        "dopri5",
        "--rtol",
        "1e-6",
        "--atol",
        "1e-9",
        "--eps",
        "-0.1",
        *SHORT,
    )
    assert code == 0 and out.startswith("finished; "), err


def test_entry_point_in_a_subprocess(tmp_path):
    path = tmp_path / "sub.csv"
    proc = subprocess.run(
        [sys.executable, "-m", "pvtol.cli.main", "simulate", "--x0", PAPER_X0, *SHORT, "--out", str(path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    assert proc.stdout.startswith("finished; ")
    assert path.read_text().splitlines()[0] == HEADER
    bad = subprocess.run(
        [sys.executable, "-m", "pvtol.cli.main", "simulate", "--x0", "1,2,3"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert bad.returncode == 2 and bad.stdout == ""
    assert bad.stderr == "pvtol simulate: error: --x0: expected 6 comma-separated numbers, got 3\n"


def test_console_script():
    script = shutil.which("pvtol", path=str(Path(sys.executable).parent))
    if script is None:
        pytest.skip("the pvtol console script is not installed next to this interpreter")
    proc = subprocess.run([script, "--version"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and proc.stdout.strip() == f"pvtol {pvtol.__version__}"


# -- bad input: exit 2, one line on stderr naming the option, no traceback, no work done

X0 = ["--x0", "0,0,0,0,0,0"]
BAD = [
    (["simulate", "--x0", "0,0,2,0,0,0"], "--x0", "theta"),
    (["simulate", "--x0", "0,0,-1.6,0,0,0"], "--x0", "theta"),
    (["simulate", "--x0", "0,0,nan,0,0,0"], "--x0", "finite"),
    (["simulate", "--x0", "inf,0,0,0,0,0"], "--x0", "finite"),
    (["simulate", "--x0", "1,2,3,4,5"], "--x0", "expected 6"),
    (["simulate", "--x0", "1,2,3,4,5,6,7"], "--x0", "expected 6"),
    (["simulate", "--x0", "1,a,0,0,0,0"], "--x0", "not a number"),
    (["simulate", "--x0", "1,٢,0,0,0,0"], "--x0", "digits 0-9"),
    (["simulate", *X0, "--max-steps", "١"], "--max-steps", "whole number"),
    (["simulate"], "--x0", "required"),
    (["simulate", *X0, "--eps", "nan"], "--eps", "finite"),
    (["simulate", *X0, "--eps", "abc"], "--eps", "number"),
    (["simulate", *X0, "--t-final", "0"], "--t-final", "> 0"),
    (["simulate", *X0, "--t-final", "-1"], "--t-final", "> 0"),
    (["simulate", *X0, "--t-final", "inf"], "--t-final", "finite"),
    (["simulate", *X0, "--rtol", "0"], "--rtol", "> 0"),
    (["simulate", *X0, "--rtol", "-1e-6"], "--rtol", "> 0"),
    (["simulate", *X0, "--atol", "-1"], "--atol", ">= 0"),
    (["simulate", *X0, "--dt-out", "0"], "--dt-out", "> 0"),
    (["simulate", *X0, "--dt-out", "-0.01"], "--dt-out", "> 0"),
    (["simulate", *X0, "--dt-out", "50"], "--dt-out", "--t-final"),
    (["simulate", *X0, "--dt", "0.01"], "--dt", "rk4"),
    (["simulate", *X0, "--method", "rk4", "--dt", "0"], "--dt", "> 0"),
    (["simulate", *X0, "--controller", "pid"], "--controller", "unknown controller 'pid'; valid: "),
    (["simulate", *X0, "--method", "euler"], "--method", "valid: rk4, dopri5, dop853"),
    (["simulate", *X0, "--gains", "2,1,2,1,-2,1"], "--gains", "Hurwitz"),
    (["simulate", *X0, "--gains", "2,1,2"], "--gains", "expected 6"),
    (["simulate", *X0, "--out", "{tmp}/missing/traj.csv"], "--out", "does not exist"),
    (["simulate", *X0, "--out", "{tmp}"], "--out", "folder"),
    (["simulate", *X0, "--out", "{tmp}/traj.txt"], "--out", ".csv or .npz"),
    (["simulate", *X0, "--plot", "{tmp}/missing/fig.png"], "--plot", "does not exist"),
    (["simulate", *X0, "--plot", "{tmp}/fig.jpg"], "--plot", ".png"),
    (["simulate", *X0, "--bogus"], "--bogus", "unrecognized"),
    (["reproduce", "--out", "{tmp}/missing/deeper"], "--out", "does not exist"),
    (["reproduce", "--out", "{tmp}/a_file"], "--out", "not a folder"),
    (["reproduce", "--t-final", "0"], "--t-final", "> 0"),
    (["reproduce", "--dt-out", "nan"], "--dt-out", "finite"),
    (["nonsense"], "COMMAND", "invalid choice"),
]


@pytest.mark.parametrize("argv, option, words", BAD, ids=[" ".join(a[0]) for a in BAD])
def test_bad_input(tmp_path, capsys, argv, option, words):
    (tmp_path / "a_file").write_text("x")
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    before = set(os.listdir(tmp_path))
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert err.endswith("\n") and err.count("\n") == 1, err
    assert err.startswith("pvtol"), err
    assert option in err and words in err, err
    assert "Traceback" not in err and "usage:" not in err
    assert out == ""  # checked before any work: nothing computed, nothing printed
    assert set(os.listdir(tmp_path)) == before  # and nothing written


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0, reason="root can write anywhere")
def test_unwritable_folder(tmp_path, capsys):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        code, out, err = run(capsys, "simulate", *X0, "--out", str(locked / "t.csv"))
        assert code == 2 and "--out" in err and "not writable" in err and out == ""
    finally:
        locked.chmod(0o700)
