"""Runs larger than memory (issue 9, item 5): the streamed pieces give the in-memory answers, and
a theorem run's memory does not grow with the number of states."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from pvtol.analysis import _stream as S
from pvtol.analysis import theorem as T
from pvtol.integrators import Status


def test_percentiles_of_are_numpys_exactly():
    rng = np.random.default_rng(1)
    qs = (0.0, 33.3, 50.0, 90.0, 99.0, 99.9, 100.0)
    for trial in range(25):
        n = int(rng.integers(1, 2000))
        v = rng.standard_normal(n) * 10.0 ** rng.integers(-8, 20, n)
        v[rng.random(n) < 0.1] = 0.0
        v[rng.random(n) < 0.05] = -0.0
        v[rng.random(n) < 0.2] = 3.25  # ties
        g = rng.integers(-1, 4, n)  # -1: not counted
        got = S.percentiles_of(lambda b, v=v, g=g: (v[b], g[b]), n, 5, qs, size=int(rng.integers(1, 300)))
        for k in range(5):
            sel = v[g == k]
            want = [np.percentile(sel, q) for q in qs] if sel.size else [np.nan] * len(qs)
            np.testing.assert_array_equal(got[k], want, err_msg=f"trial {trial}, group {k}")


def test_float_keys_order_and_round_trip():
    v = np.array([-np.inf, -1e300, -1.0, -5e-324, -0.0, 0.0, 5e-324, 1.0, 1e300, np.inf])
    k = S.float_keys(v)
    assert np.all(np.diff(k.astype(object)) >= 0) and np.all(np.diff(k.astype(object))[[*range(4), *range(5, 9)]] > 0)
    np.testing.assert_array_equal(S.key_values(k).view(np.uint64), v.view(np.uint64))


@pytest.mark.parametrize("chunk", [1, 7, 100, 1000])
def test_sobol_jobs_draw_the_same_sample_whatever_the_chunk_size(chunk):
    box = T.check_box(T.DEFAULT_BOX)
    whole = T.sobol_states(1000, box, seed=4)
    jobs = T.SobolJobs(1000, chunk, box, 4, {"t_final": 1.0})
    assert len(jobs) == -(-1000 // chunk)
    np.testing.assert_array_equal(np.concatenate([jobs[i]["x0"] for i in range(len(jobs))]), whole)
    last = len(jobs) - 1  # asked for out of order: fast-forwarded
    np.testing.assert_array_equal(jobs.x0(last), whole[jobs.offset(last) :])
    np.testing.assert_array_equal(jobs.x0(0), whole[:chunk])


def _fake_data(X):
    """Per-state arrays shaped like theorem_chunk's, with NaN, inf and ties, from the states."""
    n = len(X)
    delta = np.pi / 2 - np.abs(X[:, 2])
    rng = np.random.default_rng(0)
    d = {
        "status": np.where(rng.random(n) < 0.97, int(Status.CONVERGED), int(Status.DIVERGED)).astype(np.int64),
        "t_end": 1 + rng.random(n) * 30,
        "settling_time": np.where(rng.random(n) < 0.01, np.nan, rng.random(n) * 20),
        "peak_u1": 3.0 * delta**-2.0 * (1 + 0.1 * rng.random(n)),
        "min_u1": -rng.random(n),
        "peak_u2": np.where(rng.random(n) < 0.01, np.inf, delta**-4.0),
        "max_abs_theta": np.abs(X[:, 2]),
        "max_abs_x": np.round(np.abs(X[:, 0]), 1),
        "max_abs_x_dot": np.abs(X[:, 3]),
        "final_norm": rng.random(n) * 1e-3,
        "n_steps": rng.integers(10, 500, n).astype(np.int64),
    }
    return d, T.classify(d["status"])


def test_streamed_summary_is_the_in_memory_one():
    box = dict(T.DEFAULT_BOX, theta=(-(np.pi / 2 - 1e-4), np.pi / 2 - 1e-4))
    X = T.sobol_states(5000, box, seed=2)
    data, outcome = _fake_data(X)
    mem = T.summary_statistics(X, data, outcome)
    streamed = T.summary_statistics(X, data, outcome, in_memory_rows=0, block=333)
    assert streamed["percentiles"] == mem["percentiles"]
    assert streamed["worst"] == mem["worst"] and streamed["not_settled"] == mem["not_settled"] > 0
    assert streamed["peak_growth"]["bins"] == mem["peak_growth"]["bins"]
    for name in ("u1", "u2"):
        a, b = streamed["peak_growth"]["slopes"][name], mem["peak_growth"]["slopes"][name]
        assert a["median"] == b["median"] and a["max"] == b["max"]
        assert a["all_points"] == pytest.approx(b["all_points"], rel=1e-9)
    assert mem["peak_growth"]["slopes"]["u1"]["all_points"] == pytest.approx(-2.0, abs=0.05)


def test_streamed_check_subsample_is_the_stable_sort_one():
    X = T.sobol_states(3000)
    X[::7, 2] = X[0, 2]  # ties in theta0
    for n_check, n_edge in ((50, 5), (0, 40), (10, 0), (4000, 3)):
        np.testing.assert_array_equal(
            T.check_subsample_streamed(X, n_check, n_edge, block=97), T.check_subsample(X, n_check, n_edge)
        )


def test_write_npz_in_blocks_reads_back(tmp_path):
    arrays = {
        "a": np.arange(1001.0).reshape(-1, 1) * np.ones(3),
        "b": np.arange(1001),
        "s": np.array(["x", "yz"]),
        "e": np.array(2.5),
    }
    S.write_npz(tmp_path / "f.npz", arrays, size=64)
    with np.load(tmp_path / "f.npz") as z:
        assert sorted(z.files) == sorted(arrays)
        for k, a in arrays.items():
            np.testing.assert_array_equal(z[k], a)


def test_write_npz_deflates_what_shrinks_and_stores_the_rest(tmp_path):
    """Codes and counts (which deflate shrinks to a few percent) are deflated; random floats
    (whose low bits deflate cannot shrink) are stored; both read back as they were written, and
    a damaged stored member is caught by its CRC."""
    import zipfile

    rng = np.random.default_rng(5)
    arrays = {
        "codes": rng.integers(0, 4, 50_000),
        "floats": rng.random((20_000, 3)),
        "nan_floats": np.full(30_000, np.nan),
        "tiny": rng.random(8),
    }
    S.write_npz(tmp_path / "f.npz", arrays, size=4096)
    with zipfile.ZipFile(tmp_path / "f.npz") as zf:
        kinds = {i.filename[:-4]: i.compress_type for i in zf.infolist()}
    assert kinds == {
        "codes": zipfile.ZIP_DEFLATED,
        "floats": zipfile.ZIP_STORED,
        "nan_floats": zipfile.ZIP_DEFLATED,
        "tiny": zipfile.ZIP_DEFLATED,
    }
    with np.load(tmp_path / "f.npz") as z:
        for k, a in arrays.items():
            np.testing.assert_array_equal(z[k], a)
    data = bytearray((tmp_path / "f.npz").read_bytes())
    with zipfile.ZipFile(tmp_path / "f.npz") as zf:
        info = zf.getinfo("floats.npy")
    data[info.header_offset + 30 + len("floats.npy") + 20 + 1000] ^= 0xFF  # inside the member's data
    (tmp_path / "g.npz").write_bytes(bytes(data))
    with np.load(tmp_path / "g.npz") as z, pytest.raises(zipfile.BadZipFile, match="CRC"):
        z["floats"]


def _peak_bytes(n, folder, monkeypatch):
    """tracemalloc peak of a theorem run of n states in chunks of 500, the simulator replaced by a
    cheap stand-in (the kernel's own work is per chunk and not what is measured here)."""

    def fake_chunk(payload):
        X = payload["x0"]
        d, _ = _fake_data(X)
        return {k: d[k] for k in T.CHUNK_KEYS}

    monkeypatch.setattr(T, "theorem_chunk", fake_chunk)
    monkeypatch.setattr(T, "_recheck", lambda X, t, s: np.full(len(X), 3, dtype=np.int64))
    monkeypatch.setattr(S, "IN_MEMORY_ROWS", 1000)
    monkeypatch.setattr(S, "BLOCK", 1000)
    T.run_theorem(10, chunk_size=10, n_check=0, progress=False)  # warm-up: compile, imports
    tracemalloc.start()
    try:
        res = T.run_theorem(n, chunk_size=500, n_check=0, folder=folder, progress=False)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert res.summary["n"] == n and sum(res.summary["counts"].values()) == n
    assert isinstance(res.x0, np.memmap)  # on disk, not in memory
    return peak, res


def test_theorem_memory_does_not_grow_with_n(tmp_path, monkeypatch):
    small, _ = _peak_bytes(4_000, tmp_path / "a", monkeypatch)
    large, res = _peak_bytes(40_000, tmp_path / "b", monkeypatch)
    # 36,000 more states hold 36,000 x (6 + 12) x 8 bytes = 5.2 MB if anything were per state
    assert large - small < 1_000_000, (small, large)
    np.testing.assert_array_equal(res.x0[:4000], T.sobol_states(4_000))  # the same sample, streamed
    assert not list((tmp_path / "b").glob(".pvtol-columns-*"))  # the scratch folder is gone


def test_roa_figures_draw_a_bounded_subsample_of_a_large_map():
    from pvtol.viz import roa as V

    small = np.arange(12 * 12).reshape(12, 12)
    assert V._drawn(small) is small
    big = np.arange(2500 * 2500).reshape(2500, 2500)
    d = V._drawn(big)
    assert d.shape == (833, 833) and max(d.shape) <= V.MAX_DRAWN  # rows 1, 4, ..., 2497
    assert d[0, 0] == big[1, 1] and d[1, 2] == big[4, 7]  # the middle cell of each 3 x 3 block
