"""Start-up and the compiled-code cache: nothing compiles until a simulation needs it, the cache
lives outside the package, a cache that cannot be written is said once, a damaged one is a miss,
and Ctrl-C at any moment of a command gives one line and exit status 130."""

from __future__ import annotations

import importlib.util
import json
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import report

import pvtol
from pvtol import _jit
from pvtol.cli.main import main

ROOT = Path(__file__).resolve().parents[1]


def _python(code: str, cache: Path, **kw) -> subprocess.CompletedProcess:
    env = {**os.environ, _jit.ENV: str(cache)}
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], env=env, capture_output=True, text=True, timeout=300, **kw
    )


def test_import_help_and_version_compile_nothing_and_touch_no_cache(tmp_path):
    cache = tmp_path / "cache"
    proc = _python(
        """
        import contextlib, io, json, sys
        import pvtol
        heavy = sorted(m for m in ("numba", "scipy", "matplotlib") if m in sys.modules)
        from pvtol.cli.main import COMMANDS, main
        with contextlib.redirect_stdout(io.StringIO()):
            codes = [main(["--version"]), main(["--help"])] + [main([c, "--help"]) for c in COMMANDS]
        from pvtol import _jit
        print(json.dumps({"heavy": heavy, "codes": codes, "functions": len(_jit.DISPATCHERS),
                          "compiled": _jit.n_compiled()}))
        """,
        cache,
    )
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout)
    assert got["heavy"] == []  # import pvtol alone loads neither numba nor scipy nor matplotlib
    assert set(got["codes"]) == {0}
    assert got["functions"] > 20 and got["compiled"] == 0  # every compiled function defined, none compiled
    assert not cache.exists() and proc.stderr == ""


def test_a_command_raises_the_collectors_threshold_and_the_library_does_not(tmp_path):
    """The command's own process collects cyclic garbage less often (loading the compiled code
    makes hundreds of thousands of objects); importing the library and calling it leaves a
    user's collector settings as they were."""
    from pvtol.cli import script

    proc = _python(
        """
        import gc, sys
        before = gc.get_threshold()
        import pvtol, pvtol.analysis, pvtol.viz
        pvtol.PaperController().terms(pvtol.PAPER_X0)
        assert gc.get_threshold() == before, (gc.get_threshold(), before)
        sys.argv = ["pvtol", "--version"]
        from pvtol.cli.script import main
        main()
        print(gc.get_threshold())
        """,
        tmp_path / "cache",
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == str((script.GC_THRESHOLD, 10, 10))
    assert script.GC_THRESHOLD > 700


def test_cache_is_written_outside_the_package_under_the_chosen_folder(tmp_path):
    """A fresh process with PVTOL_CACHE_DIR set writes there, in one folder per package folder,
    and nothing into the package. It compiles a small function of each of the three folders
    (not the kernel: the next test checks the kernel's own entry, in the test process)."""
    cache = tmp_path / "cache"
    proc = _python(
        """
        from pvtol import _jit
        from pvtol._nbtypes import FIELD_SIG, LAW_SIG, address_of
        from pvtol.controllers.lqr import lqr_law
        from pvtol.integrators.kernel import workspace_size
        from pvtol.model.dynamics import field
        assert workspace_size(6, 2, 12, 3, 9, 1, 3, 7) > 0
        address_of(field, FIELD_SIG)
        address_of(lqr_law, LAW_SIG)
        print(_jit.n_compiled(), _jit.cache_dir())
        """,
        cache,
    )
    assert proc.returncode == 0, proc.stderr
    n_compiled, folder = proc.stdout.split()
    assert int(n_compiled) >= 3
    assert Path(folder).parent == cache and Path(folder).name.startswith(f"py{sys.version_info[0]}")
    written = {p.suffix for p in cache.rglob("*") if p.is_file()}
    assert written == {".nbi", ".nbc"}
    assert {p.relative_to(Path(folder)).parts[0] for p in Path(folder).rglob("*.nbi")} >= {
        "integrators",
        "model",
        "controllers",
    }
    package = Path(pvtol.__file__).parent
    assert not [p for p in package.rglob("*") if p.suffix in (".nbi", ".nbc")]


def test_the_drivers_a_run_uses_are_cached():
    """numba leaves out of the cache, silently, a function whose code holds dynamic globals
    (pvtol._jit._Impl.check_cachable): a kernel driver that came to hold one would compile again
    in every process (about 20-30 s; numba.get_num_threads() called in the scalar kernel's
    parallel batch did that). The scalar kernel (one trajectory), its parallel batch (a small
    batch) and the paper's lane driver (a large one), after the runs that use them, have their
    index in this process's cache folder; and no compiled function of pvtol that these runs, a
    sampled-feedback batch and the open-loop step used is one the cache refuses."""
    if "cache" in _jit._said:
        pytest.skip("no writable compiled-code cache in this environment")
    from pvtol.simulation import openloop
    from pvtol.simulation.core import LANE_MIN_BATCH, PARALLEL_MIN_BATCH

    pvtol.simulate(pvtol.PAPER_X0, 0.5, t_eval=[0.5])
    pvtol.simulate([pvtol.PAPER_X0] * PARALLEL_MIN_BATCH, 0.5, t_eval=[0.5])
    pvtol.simulate([pvtol.PAPER_X0] * PARALLEL_MIN_BATCH, 0.5, t_eval=[0.5], hold=0.05)
    pvtol.simulate([pvtol.PAPER_X0] * LANE_MIN_BATCH, 0.5, t_eval=[0.5])
    S, U, P = np.zeros((4, 6)), np.ones((4, 2)), np.array([[0.0, 1.0, 0.0]])
    for parallel in (False, True):
        openloop.step_unchecked(S, U, P, 0.01, 2, np.zeros((4, 6)), parallel=parallel)
    folder = _jit.cache_dir() / "integrators"
    for name in ("kernel.solve_batch_serial", "kernel.solve_batch_parallel", "lanes.paper_driver"):
        assert list(folder.glob(f"{name}-*.nbi")), f"{name} is not in the cache {folder}"
    # and none of pvtol's compiled functions that these runs used is one the cache refuses (it
    # would be compiled again in every process)
    refused = [
        d.py_func.__qualname__
        for d in _jit.DISPATCHERS
        for cres in d.overloads.values()
        if not _jit._Impl.check_cachable(None, cres)
    ]
    assert refused == [], f"the compiled-code cache refuses {refused}"


def test_source_hash_tracks_every_module():
    """Editing any module (a callee in another file included) moves the cache to a new folder."""
    files = sorted(_jit.PACKAGE_DIR.rglob("*.py"))
    assert len(files) > 30 and _jit.PACKAGE_DIR / "model" / "dynamics.py" in files
    assert _jit.cache_dir().name.endswith(_jit.source_hash()) and len(_jit.source_hash()) == 16


def _fresh_module(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture
def scratch_module(tmp_path, monkeypatch):
    """A module with one pvtol-cached function, outside the package, and a fresh 'said once'."""
    monkeypatch.setattr(_jit, "_said", set())
    src = tmp_path / "src" / "scratch_mod.py"
    src.parent.mkdir()
    src.write_text("from pvtol._jit import jit\n\n\n@jit(error_model='numpy')\ndef add_one(x):\n    return x + 1.0\n")
    return src


def test_cache_round_trip_and_a_damaged_file_is_a_miss(tmp_path, monkeypatch, scratch_module, capfd):
    cache = tmp_path / "cache"
    monkeypatch.setenv(_jit.ENV, str(cache))
    first = _fresh_module(scratch_module, "scratch_a").add_one
    assert first(1.0) == 2.0 and first.stats.cache_misses
    data = list(cache.rglob("*.nbc"))
    assert len(data) == 1 and not list(scratch_module.parent.rglob("*.nb*"))  # not next to the source
    second = _fresh_module(scratch_module, "scratch_b").add_one
    assert second(1.0) == 2.0 and sum(second.stats.cache_hits.values()) == 1  # loaded, not compiled
    data[0].write_bytes(data[0].read_bytes()[:40])  # truncate the machine code
    third = _fresh_module(scratch_module, "scratch_c").add_one
    assert third(1.0) == 2.0 and sum(third.stats.cache_hits.values()) == 0
    err = capfd.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"pvtol: a compiled-code cache file is damaged ({data[0]}: ")


def test_unwritable_cache_is_said_once_and_everything_still_runs(tmp_path, monkeypatch, scratch_module, capfd):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    monkeypatch.setenv(_jit.ENV, str(blocker / "cache"))  # cannot be created, even by root
    for name in ("scratch_d", "scratch_e"):
        assert _fresh_module(scratch_module, name).add_one(2.0) == 3.0
    err = capfd.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("pvtol: cannot use the compiled-code cache")
    assert _jit.ENV in err[0] and str(blocker) in err[0]


def test_cache_command_reports_and_clears_only_its_own_folders(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv(_jit.ENV, str(tmp_path))
    ours = tmp_path / _jit.cache_dir().name
    (ours / "model").mkdir(parents=True)
    (ours / "model" / "f.nbc").write_bytes(b"x" * 1000)
    theirs = tmp_path / "my_notes"
    theirs.mkdir()
    (tmp_path / "py311-numba-not-a-hash").mkdir()
    assert main(["cache"]) == 0
    out = capsys.readouterr().out
    assert str(tmp_path) in out and "1 folder(s), 1 file(s)" in out
    assert main(["cache", "--clear"]) == 0
    assert "removed 1 folder " in capsys.readouterr().out
    assert not ours.exists() and theirs.exists() and (tmp_path / "py311-numba-not-a-hash").exists()


def _interrupt_runs(tmp_path, delays) -> list[tuple[float, int, str, bool]]:
    """`pvtol roa` (a chunked run) interrupted by SIGINT after each delay: (delay, status, stderr,
    whether the run wrote its last file)."""
    exe = shutil.which("pvtol", path=os.path.dirname(sys.executable)) or shutil.which("pvtol")
    runs = []
    for k, delay in enumerate(delays):
        proc = subprocess.Popen(
            [
                exe,
                "roa",
                "--axes",
                "theta,theta_dot",
                "--ranges=-1:1,-1:1",
                "--resolution",
                "12",
                "--chunk-size",
                "16",
                "--no-progress",
                "--out",
                str(tmp_path / f"run{k}"),
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        time.sleep(delay)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=300)
        runs.append((delay, proc.returncode, err, (tmp_path / f"run{k}" / "report.md").exists()))
    return runs


def _check_interrupts(runs) -> dict[str, int]:
    """Every interrupted run: one line and 130, or finished (0). The interpreter's own start and
    end, outside pvtol's code, are counted apart: a SIGINT before Python installs its handler or
    after it removes it at exit ends the process by the signal itself, silently (status -2, which
    a shell reports as 130); one while Python imports `site`, or while it is still loading the
    installer's script and the first modules of the package (no line of pvtol's running), is
    Python's own traceback. Those first modules are the ones Python imports before the console
    script's module (`pvtol.cli.script`) can install its handler: `pvtol/__init__.py` with
    `pvtol/_version.py`, and `pvtol/cli/__init__.py` (constants only); a frame in any other module
    of the package is pvtol's code running."""
    kinds = {"interrupted": 0, "finished": 0, "interpreter_start": 0, "interpreter_exit": 0}
    first_modules = {"__init__.py", "_version.py", "cli/__init__.py"}

    def pvtol_running(err: str) -> bool:
        """Whether a frame of the traceback is in a module of the package other than the first ones."""
        for file in re.findall(r'File "([^"]+\.py)"', err):
            inside = re.match(r".*[/\\]pvtol[/\\](.*)$", file)  # the path after the last pvtol folder
            if inside and inside.group(1).replace("\\", "/") not in first_modules:
                return True
        return False

    for delay, code, err, complete in runs:
        before_pvtol = "Traceback" in err and err.rstrip().endswith("KeyboardInterrupt") and not pvtol_running(err)
        if before_pvtol or (code == -signal.SIGINT and err == "" and not complete):
            kinds["interpreter_start"] += 1
            continue
        if code == -signal.SIGINT and err == "" and complete:
            kinds["interpreter_exit"] += 1
            continue
        lines = [line for line in err.splitlines() if line.strip()]
        assert "Traceback" not in err, (delay, err)
        if code == 0:
            kinds["finished"] += 1
            assert lines == [], (delay, err)
        else:
            # before the arguments are parsed the line names the program, after them the command
            assert code == 130 and len(lines) == 1 and re.match(r"pvtol( roa)?: interrupted", lines[0]), (
                delay,
                code,
                err,
            )
            kinds["interrupted"] += 1
    return kinds


def test_ctrl_c_at_any_moment_gives_one_line_and_130(tmp_path):
    rng = random.Random(7)
    # start-up (imports, parsing), compiled-code loading, the chunks themselves
    runs = _interrupt_runs(tmp_path, [0.03, 0.1, 0.25] + [rng.uniform(0.0, 1.5) for _ in range(3)])
    kinds = _check_interrupts(runs)
    assert kinds["interrupted"] >= 3


def test_an_interrupt_while_python_loads_the_first_modules_is_the_interpreter_start():
    """The classification above, on tracebacks as Python prints them: one that ends in the package's
    first modules (before the console script's handler can exist) counts as the interpreter's start;
    one with a frame of pvtol's running code fails the check."""
    head = 'Traceback (most recent call last):\n  File "/v/bin/pvtol", line 5, in <module>\n'
    first = head + '  File "/tmp/c/pvtol/pvtol/__init__.py", line 16, in <module>\nKeyboardInterrupt\n'
    later = head + '  File "/tmp/c/pvtol/pvtol/cli/main.py", line 40, in main\nKeyboardInterrupt\n'
    assert _check_interrupts([(0.03, 1, first, False)])["interpreter_start"] == 1
    with pytest.raises(AssertionError):
        _check_interrupts([(0.03, 1, later, False)])


@pytest.mark.faults
def test_ctrl_c_at_many_random_moments(tmp_path):
    rng = random.Random(11)
    kinds = _check_interrupts(_interrupt_runs(tmp_path, [rng.uniform(0.0, 2.0) for _ in range(100)]))
    report(f"SIGINT at 100 random moments: {kinds}")
    assert kinds["interrupted"] >= 50


def test_a_closed_output_pipe_ends_quietly(tmp_path):
    """`pvtol ... | head -1`: the reader leaves early; no traceback, the status of SIGPIPE."""
    exe = shutil.which("pvtol", path=os.path.dirname(sys.executable)) or shutil.which("pvtol")
    proc = subprocess.Popen(
        [exe, "reproduce", "--t-final", "2", "--out", str(tmp_path / "r")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    proc.stdout.close()  # before pvtol writes its first line
    err = proc.stderr.read()
    proc.stderr.close()
    assert proc.wait(timeout=300) == 141 and err == ""
