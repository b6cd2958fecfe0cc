"""A results folder's own files are never reached through a link or a special file, and a refused
or failed run leaves the folder as it found it (pvtol.analysis.store, pvtol.analysis.runner)."""

from __future__ import annotations

import os
import subprocess
import sys
import threading

import numpy as np
import pytest

import pvtol
from pvtol.analysis import runner, store
from pvtol.cli.main import main

pytestmark = pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs symbolic links and FIFOs (POSIX)")

ROA = ["roa", "--axes", "theta,theta_dot", "--ranges=-1:1,-1:1", "--resolution", "2", "--no-progress"]
USER_TEXT = "the user's own notes\n"


def _job(payload):
    n = payload["n"]
    if payload.get("fail"):
        raise RuntimeError("the job failed")
    return {"status": np.zeros(n, dtype=np.int64), "value": np.arange(n, dtype=float) + payload["i"]}


JOBS = [{"i": i, "n": 2} for i in range(3)]


def _run(folder, jobs=JOBS, **kw):
    return runner.run_chunks(_job, jobs, folder=folder, settings={"kind": "links"}, progress=False, **kw)


def _user_file(tmp_path):
    user = tmp_path / "notes.txt"
    user.write_text(USER_TEXT)
    return user


def _one_error(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def test_a_symlinked_lock_is_refused_and_its_target_kept(tmp_path, capsys):
    user = _user_file(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    (out / store.LOCK).symlink_to(user)
    assert main([*ROA, "--out", str(out)]) == 2
    err = _one_error(capsys)
    assert "--out" in err and store.LOCK in err and "symbolic link" in err
    assert user.read_text() == USER_TEXT
    assert (out / store.LOCK).is_symlink()  # left as found
    with (
        pytest.raises(pvtol.PvtolInputError, match=r"folder: .*\.pvtol-lock is a symbolic link"),
        store.owned_folder(out),
    ):
        pass
    assert user.read_text() == USER_TEXT


def test_a_dangling_lock_link_creates_nothing_at_its_target(tmp_path):
    out, target = tmp_path / "out", tmp_path / "elsewhere"
    out.mkdir()
    (out / store.LOCK).symlink_to(target)
    with pytest.raises(pvtol.PvtolInputError, match="symbolic link"), store.owned_folder(out):
        pass
    assert not target.exists()


def test_a_symlinked_manifest_or_journal_is_refused_and_its_target_kept(tmp_path, capsys):
    user = _user_file(tmp_path)
    out = tmp_path / "out"
    (out / store.CHUNKS).mkdir(parents=True)
    (out / store.CHUNKS / store.MANIFEST).symlink_to(user)
    assert main([*ROA, "--out", str(out)]) == 2
    err = _one_error(capsys)
    assert "--out" in err and store.MANIFEST in err and "symbolic link" in err
    assert user.read_text() == USER_TEXT

    folder = tmp_path / "py"
    _run(folder)
    journal = folder / store.CHUNKS / store.JOURNAL
    journal.unlink()
    journal.symlink_to(user)
    with pytest.raises(pvtol.PvtolInputError, match=r"folder: .*journal\.jsonl is a symbolic link"):
        _run(folder, resume=True)
    assert user.read_text() == USER_TEXT


def test_a_symlinked_chunks_folder_is_refused(tmp_path):
    other = tmp_path / "users_folder"
    other.mkdir()
    folder = tmp_path / "out"
    folder.mkdir()
    (folder / store.CHUNKS).symlink_to(other)
    with pytest.raises(pvtol.PvtolInputError, match=r"folder: .*chunks is a symbolic link"):
        _run(folder)
    assert list(other.iterdir()) == []


def test_a_fifo_lock_is_refused_at_once(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    os.mkfifo(out / store.LOCK)
    proc = subprocess.run(
        [sys.executable, "-m", "pvtol", *ROA, "--out", str(out)], capture_output=True, text=True, timeout=120
    )
    err = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(err) == 1, proc.stderr
    assert "--out" in err[0] and store.LOCK in err[0] and "not a regular file" in err[0]
    assert "Illegal seek" not in err[0]


def test_a_fifo_where_a_command_writes_its_summary_is_refused_before_the_run(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    os.mkfifo(out / "summary.json")
    assert main([*ROA, "--out", str(out)]) == 2
    err = _one_error(capsys)
    assert "--out" in err and "summary.json is not a regular file" in err
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]


def test_a_fifo_manifest_is_refused_at_once(tmp_path):
    folder = tmp_path / "out"
    (folder / store.CHUNKS).mkdir(parents=True)
    os.mkfifo(folder / store.CHUNKS / store.MANIFEST)
    errors: list[str] = []

    def run():
        try:
            _run(folder)
        except pvtol.PvtolInputError as exc:
            errors.append(str(exc))

    t = threading.Thread(target=run, daemon=True)
    t.start()
    t.join(60)
    assert not t.is_alive(), "reading a FIFO manifest hangs"
    assert len(errors) == 1 and "manifest.json is not a regular file" in errors[0] and errors[0].startswith("folder:")


@pytest.fixture
def fast_connect():
    dask = pytest.importorskip("dask")
    pytest.importorskip("distributed")
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        yield


def test_an_unreachable_scheduler_leaves_the_folder_as_it_was(tmp_path, capsys, fast_connect):
    new, existing = tmp_path / "new", tmp_path / "existing"
    existing.mkdir()
    for out in (new, existing):
        assert main([*ROA, "--scheduler", "tcp://127.0.0.1:1", "--out", str(out)]) == 2
        err = _one_error(capsys)
        assert "--scheduler" in err and "cannot reach" in err
    assert not new.exists() and list(existing.iterdir()) == []
    assert main([*ROA, "--out", str(existing)]) == 0  # the corrected command runs
    capsys.readouterr()

    folder = tmp_path / "py"
    folder.mkdir()
    with pytest.raises(pvtol.PvtolInputError, match="scheduler: cannot reach"):
        _run(folder, scheduler="tcp://127.0.0.1:1")
    assert list(folder.iterdir()) == []
    assert _run(folder)["value"].size == 6


def test_a_scheduler_without_dask_leaves_the_folder_as_it_was(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed: ImportError
    folder = tmp_path / "out"
    folder.mkdir()
    with pytest.raises(pvtol.PvtolInputError, match="needs Dask"):
        _run(folder, scheduler="tcp://127.0.0.1:8786")
    assert list(folder.iterdir()) == []


def test_a_run_that_fails_before_its_first_chunk_leaves_no_chunks_behind(tmp_path):
    folder = tmp_path / "out"
    folder.mkdir()
    with pytest.raises(RuntimeError, match="the job failed"):
        _run(folder, jobs=[{"i": 0, "n": 2, "fail": True}, *JOBS[1:]])
    assert list(folder.iterdir()) == []
    assert _run(folder)["value"].size == 6  # the corrected run is not refused as an earlier run's folder

    # a failure after a saved chunk keeps the chunks: --resume continues from them
    later = tmp_path / "later"
    with pytest.raises(RuntimeError, match="the job failed"):
        _run(later, jobs=[*JOBS[:2], {"i": 2, "n": 2, "fail": True}])
    assert store.chunk_path(later, 0).is_file()
    assert _run(later, resume=True)["value"].size == 6


def test_a_manifest_that_cannot_be_written_leaves_no_chunks_folder(tmp_path, monkeypatch):
    def full(path, write):
        raise pvtol.PvtolInputError(f"cannot write {path}: no space left on device")

    monkeypatch.setattr(store, "atomic_write", full)
    folder = tmp_path / "out"
    folder.mkdir()
    with pytest.raises(pvtol.PvtolInputError, match="no space"):
        _run(folder)
    assert list(folder.iterdir()) == []
