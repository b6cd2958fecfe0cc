"""The chunked runner: saves as it goes, resumes without redoing, refuses mismatched resumes."""

import numpy as np
import pytest

import pvtol
from pvtol.analysis import runner

CALLS = []


def _square(payload):
    CALLS.append(int(payload[0]))
    if payload[0] == 99:
        raise RuntimeError("job 99 fails")
    return {"x": payload**2, "first": np.full(len(payload), payload[0])}  # arrays share the row axis


def test_runs_in_order_and_concatenates(tmp_path):
    jobs = runner.chunked(np.arange(10.0), 3)
    assert [len(j) for j in jobs] == [3, 3, 3, 1]
    out = runner.run_chunks(_square, jobs, folder=tmp_path, settings={"a": 1}, progress=False)
    np.testing.assert_array_equal(out["x"], np.arange(10.0) ** 2)
    np.testing.assert_array_equal(out["first"], [0, 0, 0, 3, 3, 3, 6, 6, 6, 9])
    assert len(list((tmp_path / "chunks").glob("chunk_*.npz"))) == 4


def test_interrupted_run_resumes_without_redoing(tmp_path):
    jobs = [np.array([0.0, 1.0]), np.array([2.0]), np.array([99.0]), np.array([4.0])]
    CALLS.clear()
    with pytest.raises(RuntimeError, match="job 99"):
        runner.run_chunks(_square, jobs, folder=tmp_path, settings={"s": 1}, progress=False)
    assert CALLS == [0, 2, 99]  # the two finished chunks are on disk
    assert sorted(p.name for p in (tmp_path / "chunks").glob("chunk_*.npz")) == ["chunk_000000.npz", "chunk_000001.npz"]
    jobs[2] = np.array([3.0])  # "fix the failure" without changing the settings
    CALLS.clear()
    out = runner.run_chunks(_square, jobs, folder=tmp_path, settings={"s": 1}, resume=True, progress=False)
    assert CALLS == [3, 4]  # only the missing chunks ran
    np.testing.assert_array_equal(out["x"], [0, 1, 4, 9, 16])


def test_a_fresh_run_in_a_used_folder_and_a_mismatched_resume_are_refused(tmp_path):
    jobs = [np.array([1.0])]
    runner.run_chunks(_square, jobs, folder=tmp_path, settings={"s": 1}, progress=False)
    with pytest.raises(pvtol.PvtolInputError, match="resume"):
        runner.run_chunks(_square, jobs, folder=tmp_path, settings={"s": 1}, progress=False)
    with pytest.raises(pvtol.PvtolInputError, match="other settings"):
        runner.run_chunks(_square, jobs, folder=tmp_path, settings={"s": 2}, resume=True, progress=False)


def test_simulate_metrics_matches_a_direct_simulation():
    X = np.array([pvtol.PAPER_X0, [0.5, -0.5, 0.2, 0.0, 0.0, 0.0]])
    m = runner.simulate_metrics({"x0": X, "t_final": 10.0, "eps": 0.1})
    res = pvtol.simulate(X, 10.0, eps=0.1, t_eval=[10.0])
    np.testing.assert_array_equal(m["final_norm"], res.final_norm)
    np.testing.assert_array_equal(m["final_state"], res.states[:, -1])
    assert set(m) == set(runner.METRIC_KEYS)


def test_dask_scheduler_gives_the_local_result(tmp_path):
    distributed = pytest.importorskip("distributed")
    X = np.random.default_rng(1).uniform(-1, 1, (12, 6))
    jobs = [{"x0": c, "t_final": 5.0} for c in runner.chunked(X, 4)]
    local = runner.run_chunks(runner.simulate_metrics, jobs, progress=False)
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, protocol="tcp", host="127.0.0.1", dashboard_address=None
    ) as cluster:
        remote = runner.run_chunks(
            runner.simulate_metrics, jobs, folder=tmp_path, progress=False, scheduler=cluster.scheduler_address
        )
    for k in local:
        np.testing.assert_array_equal(local[k], remote[k], err_msg=k)
    assert len(list((tmp_path / "chunks").glob("chunk_*.npz"))) == 3


def test_a_command_runs_its_chunks_on_a_dask_cluster(tmp_path, capsys):
    """`--scheduler` end to end: pvtol roa on a LocalCluster (loopback) equals the local run."""
    distributed = pytest.importorskip("distributed")
    from pvtol.cli.main import main

    args = [
        "roa",
        "--axes",
        "theta,theta_dot",
        "--ranges=-1:1,-1:1",
        "--resolution",
        "4",
        "--chunk-size",
        "5",
        "--t-final",
        "20",
        "--no-progress",
    ]
    assert main([*args, "--out", str(tmp_path / "local")]) == 0
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, protocol="tcp", host="127.0.0.1", dashboard_address=None
    ) as cluster:
        assert main([*args, "--out", str(tmp_path / "dask"), "--scheduler", cluster.scheduler_address]) == 0
    local, remote = (np.load(tmp_path / d / "roa.npz") for d in ("local", "dask"))
    assert set(local.files) == set(remote.files)
    for k in local.files:
        np.testing.assert_array_equal(local[k], remote[k], err_msg=k)
    assert len(list((tmp_path / "dask" / "chunks").glob("chunk_*.npz"))) == 4  # 16 cells in chunks of 5
