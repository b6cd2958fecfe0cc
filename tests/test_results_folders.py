"""One results-folder format (issue 10): every command that writes a folder, run at a tiny size,
leaves a summary.json that conforms to the package's schema (non-finite numbers as "NaN", "inf",
"-inf", a run record) and a report.md with the same sections; --overwrite replaces only the
command's own results; folders written before the change still resume."""

from __future__ import annotations

import json
import math
import re
import shlex

import pytest

from pvtol.analysis.schemas import schema, validate
from pvtol.analysis.store import decode_json, encode_json, read_json, write_json
from pvtol.cli._folder import REPORT_SECTIONS
from pvtol.cli.main import COMMANDS, main

#: the smallest run of each command that writes a folder
TINY = {
    "reproduce": ["--t-final", "0.5", "--dt-out", "0.25"],
    "theorem": ["--n", "2", "--t-final", "0.5", "--n-check", "1", "--no-progress"],
    "lyapunov": ["--n", "1", "--t-final", "0.5", "--dt-out", "0.1", "--no-progress"],
    "margin": ["--controller", "paper", "--tol", "1e-3", "--eps-far", "10"],
    "sweep": [
        "eps",
        "--from",
        "0",
        "--to",
        "0.2",
        "--step",
        "0.1",
        "--n-sample",
        "1",
        "--t-final",
        "1",
        "--edge-tol",
        "0.05",
        "--no-progress",
    ],
    "roa": [
        "--axes",
        "theta,theta_dot",
        "--ranges=-pi/3:pi/3,-1:1",
        "--resolution",
        "2",
        "--t-final",
        "0.5",
        "--no-progress",
    ],
    "compare": [
        "--controllers",
        "paper",
        "--cases",
        "nominal,thrust[0,4]",
        "--n-sample",
        "1",
        "--roa-resolution",
        "1",
        "--no-progress",
    ],
}


def test_every_folder_command_is_covered():
    """A command that writes a folder has a FILES table and is run here (animate writes one file,
    simulate and cache none)."""
    import importlib

    writers = {c for c in COMMANDS if hasattr(importlib.import_module(f"pvtol.cli.{c}"), "FILES")}
    assert writers == set(TINY)


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    root = tmp_path_factory.mktemp("folders")
    out = {}
    for command, argv in TINY.items():
        full = [command, *argv, "--out", str(root / command)]
        assert main(full) == 0, command
        out[command] = (root / command, full)
    return out


@pytest.mark.parametrize("command", sorted(TINY))
def test_summary_conforms_to_the_schema(folders, command):
    folder, argv = folders[command]
    text = (folder / "summary.json").read_text()

    def bare(constant):
        raise AssertionError(f"summary.json of {command} holds the bare literal {constant}, which is not JSON")

    data = json.loads(text, parse_constant=bare)  # strict JSON: no NaN / Infinity literals
    assert validate(data) == [], validate(data)[:5]
    run = data["run"]
    assert run["command"] == command and run["argv"] == ["pvtol", *argv]
    assert shlex.split(run["command_line"]) == ["pvtol", *argv]
    assert set(run["versions"]) >= {"pvtol", "numpy", "scipy", "numba"}
    # every file the folder holds is described (chunks/ apart), and every file described exists
    import fnmatch

    names = {p.name for p in folder.iterdir() if p.name != "chunks"}
    for name in names:
        assert any(fnmatch.fnmatchcase(name, pattern) for pattern in run["files"]), (command, name)
    for pattern in run["files"]:
        assert any(fnmatch.fnmatchcase(n, pattern) for n in names), (command, pattern)


@pytest.mark.parametrize("command", sorted(TINY))
def test_report_has_every_section(folders, command):
    folder, argv = folders[command]
    report = (folder / "report.md").read_text()
    heads = re.findall(r"^## (.+)$", report, flags=re.M)
    assert [h for h in heads if h in REPORT_SECTIONS] == list(REPORT_SECTIONS), heads
    assert report.startswith("# ")
    assert shlex.join(["pvtol", *argv]) in report  # the exact command
    for lib in ("numpy", "scipy", "numba", "pvtol"):
        assert re.search(rf"{lib} \d", report), lib
    data = read_json(folder / "summary.json")
    for pattern in data["run"]["files"]:
        assert f"`{pattern}`" in report  # every file defined
    definitions = report.split("## Definitions", 1)[1].split("## Units", 1)[0]
    assert definitions.count("\n- **") >= 3


def test_the_schema_catches_what_the_issue_complains_of(folders):
    """null for an unbounded end, a missing run record, another command's part: each refused."""
    data = json.loads((folders["margin"][0] / "summary.json").read_text())
    assert data["eps_min"] == "-inf" and read_json(folders["margin"][0] / "summary.json")["eps_min"] == -math.inf
    for broken in (
        {**data, "eps_min": None},
        {k: v for k, v in data.items() if k != "run"},
        {**data, "run": {**data["run"], "command": "roa"}},
        {**data, "eps_max": "Infinity"},
    ):
        assert validate(broken), broken.get("eps_min")
    assert schema()["$defs"]["number"]["anyOf"][1]["enum"] == ["NaN", "inf", "-inf"]


def test_compare_report_states_horizon_tolerances_and_columns(folders):
    report = (folders["compare"][0] / "report.md").read_text()
    assert "t_final = 120" in report and "||state|| < 0.001" in report and "rtol 1e-8" in report
    for column in (
        "converged_fraction",
        "settling_median",
        "peak_u1",
        "min_u1",
        "effort_median",
        "roa_converged_fraction",
    ):
        assert f"**{column}" in report or f", {column}" in report, column


def test_reproduce_report_defines_its_columns(folders):
    report = (folders["reproduce"][0] / "report.md").read_text()
    for column in ("t_settle", "max dev. from eps=0", "max rel. dev.", "worst state"):
        assert column in report


def test_non_finite_round_trip(tmp_path):
    obj = {"a": [math.nan, math.inf, -math.inf, 1.5, None, "text"], "b": {"c": float("-inf")}}
    enc = encode_json(obj)
    assert enc == {"a": ["NaN", "inf", "-inf", 1.5, None, "text"], "b": {"c": "-inf"}}
    path = write_json(tmp_path / "x.json", obj)
    back = read_json(path)
    assert math.isnan(back["a"][0]) and back["a"][1:] == [math.inf, -math.inf, 1.5, None, "text"]
    assert back["b"]["c"] == -math.inf and decode_json(["inf"]) == [math.inf]


# -- --overwrite


def _run(capsys, *argv):
    code = main(list(argv))
    return code, capsys.readouterr()


def test_overwrite_replaces_only_the_commands_own_files(tmp_path, capsys):
    out = tmp_path / "m"
    argv = ["margin", "--tol", "1e-3", "--eps-far", "10", "--out", str(out)]
    assert main(argv) == 0
    capsys.readouterr()
    (out / "notes.txt").write_text("mine")
    (out / "sub").mkdir()
    code, io = _run(capsys, *argv)
    assert code == 2 and "--overwrite" in io.err and io.out == ""  # refused by default
    first = read_json(out / "summary.json")["run"]
    code, io = _run(capsys, *argv, "--controller", "teel", "--overwrite")
    assert code == 0, io.err
    data = read_json(out / "summary.json")
    assert data["controller"]["name"] == "teel" and data["run"]["argv"][-1] == "--overwrite" and data["run"] != first
    assert (out / "notes.txt").read_text() == "mine" and (out / "sub").is_dir()  # not its own: kept


def test_overwrite_of_a_chunked_run_and_its_chunks(tmp_path, capsys):
    out = tmp_path / "r"
    argv = [
        "roa",
        "--axes",
        "theta,theta_dot",
        "--ranges=-1:1,-1:1",
        "--resolution",
        "2",
        "--t-final",
        "0.5",
        "--no-progress",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    code, io = _run(capsys, *argv, "--eps", "0.1")
    assert code == 2 and "holds chunks of an earlier run" in io.err and "--overwrite" in io.err
    code, io = _run(capsys, *argv, "--eps", "0.1", "--overwrite")
    assert code == 0, io.err
    assert read_json(out / "summary.json")["eps"] == 0.1
    code, io = _run(capsys, *argv, "--overwrite", "--resume")
    assert code == 2 and "give one" in io.err


def test_overwrite_never_touches_another_commands_folder(tmp_path, capsys):
    out = tmp_path / "m"
    assert main(["margin", "--tol", "1e-3", "--eps-far", "10", "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    code, io = _run(capsys, "reproduce", "--t-final", "0.5", "--dt-out", "0.25", "--out", str(out), "--overwrite")
    assert code == 2 and "holds the results of pvtol margin" in io.err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_overwrite_respects_a_running_writer(tmp_path, capsys):
    from pvtol.analysis.store import owned_folder

    out = tmp_path / "m"
    assert main(["margin", "--tol", "1e-3", "--eps-far", "10", "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    import threading

    held, release = threading.Event(), threading.Event()

    def owner():
        with owned_folder(out, what="--out"):
            held.set()
            release.wait(60)

    t = threading.Thread(target=owner)
    t.start()
    try:
        held.wait(60)
        code, io = _run(capsys, "margin", "--tol", "1e-3", "--eps-far", "10", "--out", str(out), "--overwrite")
    finally:
        release.set()
        t.join()
    assert code == 2 and "in use" in io.err
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.name != ".pvtol-lock"} == before


def test_a_folder_written_before_the_change_still_resumes(tmp_path, capsys):
    """A chunked folder of the earlier format: a manifest without "analysis", a summary.json
    without a run record and with nulls. --resume continues it; the results are rewritten."""
    out = tmp_path / "r"
    argv = [
        "roa",
        "--axes",
        "theta,theta_dot",
        "--ranges=-1:1,-1:1",
        "--resolution",
        "2",
        "--t-final",
        "0.5",
        "--no-progress",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    fresh = read_json(out / "summary.json")
    manifest = out / "chunks" / "manifest.json"
    old = json.loads(manifest.read_text())
    old.pop("analysis")
    manifest.write_text(json.dumps(old))
    legacy = {k: v for k, v in json.loads((out / "summary.json").read_text()).items() if k != "run"}
    (out / "summary.json").write_text(json.dumps({**legacy, "settling_time": None}))
    code, io = _run(capsys, *argv, "--resume")
    assert code == 0, io.err
    again = read_json(out / "summary.json")
    assert again.pop("run")["argv"][-1] == "--resume"
    fresh.pop("run")
    assert {k: v for k, v in again.items() if k != "run_time_s"} == {
        k: v for k, v in fresh.items() if k != "run_time_s"
    }
