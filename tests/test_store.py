"""A results folder's promises (pvtol.analysis.store): one owner, one run, no chunk used unverified."""

from __future__ import annotations

import hashlib
import json
import signal
import subprocess
import sys
import textwrap
import threading
import warnings

import numpy as np
import pytest
from conftest import CHUNK_DAMAGE, damage_chunk, npz_arrays, npz_bytes

import pvtol
from pvtol.analysis import runner, store
from pvtol.cli.main import main

CALLS: list[int] = []


def _job(payload):
    """A deterministic job whose arrays look like an analysis' (status codes, counts, floats)."""
    CALLS.append(int(payload["i"]))
    n = payload["n"]
    rng = np.random.default_rng(payload["i"])
    return {
        "status": rng.integers(0, 5, n).astype(np.int64),
        "value": rng.normal(size=n),
        "n_steps": rng.integers(0, 100, n).astype(np.int64),
        "state": rng.normal(size=(n, 6)),
    }


JOBS = [{"i": i, "n": 3 + i % 2} for i in range(6)]


def _run(folder, **kw):
    return runner.run_chunks(
        _job, JOBS, folder=folder, settings={"kind": "test"}, progress=False, rows=lambda job: job["n"], **kw
    )


def _equal(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


@pytest.fixture
def reference(tmp_path):
    return _run(tmp_path / "reference")


# ---------------------------------------------------------------- damage, then resume


def _record(index: int, data: bytes, arrays: dict) -> dict:
    """A journal record that agrees with these bytes (a consistent forgery)."""
    layout = {k: [str(a.dtype), list(a.shape)] for k, a in arrays.items() if not k.startswith("__")}
    return {"index": index, "sha256": hashlib.sha256(data).hexdigest(), "rows": len(arrays["value"]), "arrays": layout}


def _damage(kind: str, folder, i: int) -> None:
    """The disk's, a copy's or a hand edit's damage, with the journal forged to match it (so that
    the checks behind the checksum must catch it), and two kinds of the folder's own."""
    path = store.chunk_path(folder, i)
    journal = folder / "chunks" / store.JOURNAL
    if kind == "not a file":
        path.unlink()
        path.mkdir()
    elif kind == "missing from the journal":
        lines = [line for line in journal.read_text().splitlines() if json.loads(line)["index"] != i]
        journal.write_text("".join(line + "\n" for line in lines) + '{"index": 0, "sha2')  # and a torn last line
    else:
        arrays = damage_chunk(kind, path, store.chunk_path(folder, (i + 2) % len(JOBS)))  # same rows, other index
        if arrays is not None:
            with open(journal, "a") as fh:
                fh.write(json.dumps(_record(i, path.read_bytes(), arrays)) + "\n")


DAMAGE = (*CHUNK_DAMAGE, "not a file", "missing from the journal")


@pytest.mark.parametrize("kind", DAMAGE)
def test_a_damaged_chunk_is_named_discarded_and_recomputed(tmp_path, reference, kind):
    folder = tmp_path / "run"
    _run(folder)
    victim = 3
    _damage(kind, folder, victim)
    CALLS.clear()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = _run(folder, resume=True)
    assert _equal(out, reference)  # never a silently wrong result
    assert [victim] == CALLS  # only the damaged chunk was computed again
    named = [str(w.message) for w in caught if issubclass(w.category, store.ResultsFolderWarning)]
    assert len(named) == 1 and named[0].startswith(f"chunk {victim} (") and "computing it again" in named[0]
    CALLS.clear()
    assert _equal(_run(folder, resume=True), reference) and CALLS == []  # and now it is whole


def test_each_layer_of_verification_alone(tmp_path):
    """The checks behind the checksum, with a journal forged to match: index, run, layout, codes."""
    folder = tmp_path / "run"
    _run(folder)
    cs = store.ChunkStore(folder, {"kind": "test"}, len(JOBS), resume=True)
    good = npz_arrays(store.chunk_path(folder, 1))

    def verdict(arrays):
        data = npz_bytes(arrays)
        store.chunk_path(folder, 1).write_bytes(data)
        forged = _record(1, data, arrays)
        cs.schema = {k: [str(a.dtype), list(a.shape[1:])] for k, a in good.items() if not k.startswith("__")}
        return cs._read(1, forged, 4, None)[1]

    assert verdict(good) is None
    assert "is not chunk 1" in verdict({**good, "__chunk_index__": np.array(2)})
    assert "another run" in verdict({**good, "__run__": np.array("0123456789abcdef")})
    assert "unknown codes [9]" in verdict({**good, "status": np.full(4, 9, dtype=np.int64)})
    assert "whole numbers >= 0" in verdict({**good, "n_steps": np.full(4, -1, dtype=np.int64)})
    assert "has 3 rows where its job has 4" in verdict({k: v[:3] if v.ndim else v for k, v in good.items()})
    assert "float32" in verdict({**good, "value": good["value"].astype(np.float32)})


def test_fresh_results_that_do_not_fit_the_run_are_not_saved(tmp_path):
    def odd(payload):
        out = _job(payload)
        if payload["i"] == 2:  # e.g. a Dask worker with another version
            out["status"] = out["status"].astype(np.float64)
        return out

    with pytest.raises(RuntimeError, match="chunk 2: the job returned results that cannot be saved"):
        runner.run_chunks(odd, JOBS, folder=tmp_path / "run", settings={}, progress=False, rows=lambda j: j["n"])
    assert sorted(p.name for p in (tmp_path / "run" / "chunks").glob("chunk_*")) == [
        "chunk_000000.npz",
        "chunk_000001.npz",
    ]


def test_manifest_damage_and_other_formats_are_refused_with_the_fix(tmp_path):
    folder = tmp_path / "run"
    _run(folder)
    manifest = folder / "chunks" / store.MANIFEST
    text = manifest.read_text()
    manifest.write_text(text[:30])
    with pytest.raises(pvtol.PvtolInputError, match=r"unreadable.*delete"):
        _run(folder, resume=True)
    old = json.loads(text)
    del old["format"]
    manifest.write_text(json.dumps(old))
    with pytest.raises(pvtol.PvtolInputError, match=r"another version of pvtol.*format 1"):
        _run(folder, resume=True)


# ---------------------------------------------------------------- ownership

HOLD = textwrap.dedent("""
    import sys, time
    from pvtol.analysis.store import owned_folder
    with owned_folder(sys.argv[1]):
        print("held", flush=True)
        time.sleep(60)
""")


def test_a_second_run_is_refused_naming_the_owner_and_a_killed_owner_leaves_no_lock(tmp_path):
    folder = tmp_path / "busy"
    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(folder)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(pvtol.PvtolInputError, match=rf"in use by process {holder.pid} on .*, started "):
            _run(folder)
        assert (
            main(
                [
                    "roa",
                    "--axes",
                    "theta,theta_dot",
                    "--ranges=-1:1,-1:1",
                    "--resolution",
                    "2",
                    "--no-progress",
                    "--out",
                    str(folder),
                ]
            )
            == 2
        )
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    assert (folder / store.LOCK).exists()  # the killed owner could not clean up ...
    _run(folder)  # ... but its lock died with it
    assert not (folder / store.LOCK).exists()


def test_ownership_within_a_process(tmp_path):
    folder = tmp_path / "f"
    with store.owned_folder(folder):
        with store.owned_folder(folder):  # nested in the same thread: allowed
            pass
        errors = []

        def other():
            try:
                with store.owned_folder(folder):
                    pass
            except pvtol.PvtolInputError as exc:
                errors.append(str(exc))

        t = threading.Thread(target=other)
        t.start()
        t.join()
        assert len(errors) == 1 and "in use by another run in this process" in errors[0]
    with store.owned_folder(folder):  # released
        pass


def test_a_run_that_fails_before_writing_leaves_no_folder_but_keeps_one_it_found(tmp_path):
    new, existing = tmp_path / "new", tmp_path / "existing"
    existing.mkdir()
    for folder in (new, existing):
        with pytest.raises(pvtol.PvtolInputError, match="bad"), store.owned_folder(folder):
            raise pvtol.PvtolInputError("bad input")
    assert not new.exists() and existing.is_dir() and list(existing.iterdir()) == []
    with pytest.raises(pvtol.PvtolInputError, match="empty folder name"), store.owned_folder(""):
        pass


@pytest.mark.parametrize(
    "argv",
    [
        ["theorem", "--n", "8", "--box", "theta=-2:2", "--no-progress"],
        ["lyapunov", "--n", "8", "--box", "y=3:1", "--no-progress"],
        ["roa", "--axes", "theta,theta_dot", "--ranges=-1:1,-1:1", "--fixed", "nope=1", "--no-progress"],
        ["sweep", "hold", "--from", "-1", "--to", "1", "--step", "0.5", "--no-progress"],
        ["compare", "--controllers", "nope", "--no-progress"],
        ["reproduce", "--t-final", "1", "--dt-out", "5"],
    ],
)
def test_a_command_rejected_for_bad_input_leaves_no_folder(tmp_path, capsys, argv):
    out = tmp_path / "results"
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error:" in err[0]
    assert not out.exists()


def test_an_unwritable_parent_and_a_file_in_the_way_are_clean_errors(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    for out in (blocker, blocker / "sub", tmp_path / "missing" / "sub"):
        assert (
            main(
                [
                    "roa",
                    "--axes",
                    "theta,theta_dot",
                    "--ranges=-1:1,-1:1",
                    "--resolution",
                    "2",
                    "--no-progress",
                    "--out",
                    str(out),
                ]
            )
            == 2
        )
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("pvtol roa: error: --out:")
    assert blocker.read_text() == "x"
