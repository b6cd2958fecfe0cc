"""SimulationResult: .npz round trip, CSV export, bad files, trajectory(i)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import PAPER_X0

import pvtol
from pvtol import PaperController, PvtolInputError, SimulationResult
from pvtol.simulation import CSV_HEADER

FIELDS = ("t", "states_all", "inputs_all", "metrics", "counts", "status_codes", "end_times", "plant")


@pytest.fixture(scope="module")
def batch():
    X = np.array([PAPER_X0, PAPER_X0, [1.0, -1.0, 0.3, 0.0, 0.5, -0.2]])
    ctrl = PaperController(gains={"y": (3, 2), "x": (2, 1), "nu": (2.5, 1.5)}, target=(0.5, -0.5))
    return pvtol.simulate(
        X,
        12.0,
        eps=[0.3, 4.0, 0.1],
        controller=ctrl,
        method="dopri5",
        rtol=1e-7,
        atol=1e-9,
        t_eval=np.linspace(0, 12, 25),
    )


@pytest.fixture(scope="module")
def single():
    return pvtol.simulate(PAPER_X0, 5.0, eps=0.3, t_eval=np.linspace(0, 5, 11))


def _assert_same(a: SimulationResult, b: SimulationResult):
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape, name
        assert np.array_equal(x, y, equal_nan=True), name
    assert a.single == b.single
    assert a.meta == b.meta


@pytest.mark.parametrize("which", ["batch", "single"])
def test_npz_round_trip(which, request, tmp_path):
    res = request.getfixturevalue(which)
    path = res.save(tmp_path / "run.npz")
    assert path == tmp_path / "run.npz" and path.exists()
    back = SimulationResult.load(path)
    _assert_same(res, back)
    m = back.meta
    assert m["pvtol_version"] == pvtol.__version__
    assert m["method"] == res.meta["method"] and m["rtol"] == res.meta["rtol"] and m["atol"] == res.meta["atol"]
    assert m["controller"] == res.meta["controller"]
    # derived properties follow
    np.testing.assert_array_equal(np.asarray(back.status_names), np.asarray(res.status_names))
    np.testing.assert_array_equal(back.states, res.states)


def test_npz_meta_content(batch, tmp_path):
    back = SimulationResult.load(batch.save(tmp_path / "b.npz"))
    m = back.meta
    assert m["controller"]["gains"] == {"y": [3.0, 2.0], "x": [2.0, 1.0], "nu": [2.5, 1.5]}
    assert m["controller"]["target"] == [0.5, -0.5]
    assert (m["method"], m["rtol"], m["atol"]) == ("dopri5", 1e-7, 1e-9)
    assert m["plant"]["eps"] == [0.3, 4.0, 0.1]
    assert back.status_names == ["finished", "diverged", "finished"]


def test_save_overwrites_atomically(single, batch, tmp_path):
    path = tmp_path / "r.npz"
    single.save(path)
    batch.save(path)
    _assert_same(SimulationResult.load(path), batch)
    assert [p.name for p in tmp_path.iterdir()] == ["r.npz"]  # no temporary files left


def test_save_needs_npz_suffix_and_existing_folder(single, tmp_path):
    with pytest.raises(PvtolInputError, match=r"\.npz"):
        single.save(tmp_path / "run.csv")
    with pytest.raises(PvtolInputError, match="does not exist"):
        single.save(tmp_path / "nowhere" / "run.npz")


def test_csv_single(single, tmp_path):
    path = single.to_csv(tmp_path / "run.csv")
    lines = path.read_text().splitlines()
    assert lines[0] == "t,x,y,theta,x_dot,y_dot,theta_dot,u1,u2"
    assert tuple(lines[0].split(",")) == CSV_HEADER
    table = np.loadtxt(path, delimiter=",", skiprows=1)
    assert table.shape == (single.t.size, 9)
    np.testing.assert_allclose(table[:, 0], single.t, rtol=1e-9)
    np.testing.assert_allclose(table[:, 1:7], single.states, rtol=1e-9, atol=1e-300)
    np.testing.assert_allclose(table[:, 7:], single.inputs, rtol=1e-9, atol=1e-300)


def test_csv_batch(batch, tmp_path):
    path = batch.to_csv(tmp_path / "batch.csv")
    lines = path.read_text().splitlines()
    assert lines[0] == "trajectory,t,x,y,theta,x_dot,y_dot,theta_dot,u1,u2"
    table = np.genfromtxt(path, delimiter=",", skip_header=1)
    n, m = len(batch), batch.t.size
    assert table.shape == (n * m, 10)
    np.testing.assert_array_equal(table[:, 0], np.repeat(np.arange(n), m))
    for i in range(n):
        rows = table[table[:, 0] == i]
        np.testing.assert_allclose(rows[:, 2:8], batch.states[i], rtol=1e-9, equal_nan=True)
        np.testing.assert_allclose(rows[:, 8:], batch.inputs[i], rtol=1e-9, equal_nan=True)
    # the diverged trajectory's samples after its end are written as nan
    assert np.isnan(table[table[:, 0] == 1][-1, 2])


def _write_bytes(path, data: bytes):
    path.write_bytes(data)
    return path


@pytest.mark.parametrize(
    "make",
    [
        lambda p, ok: _write_bytes(p / "garbage.npz", b"this is not a zip archive at all"),
        lambda p, ok: _write_bytes(p / "empty.npz", b""),
        lambda p, ok: _write_bytes(p / "zipmagic.npz", b"PK\x03\x04" + b"\x00" * 64),
        lambda p, ok: _write_bytes(p / "truncated.npz", ok.read_bytes()[: len(ok.read_bytes()) // 2]),
        lambda p, ok: (np.save(p / "array.npy", np.zeros(3)), p / "array.npy")[1],
        lambda p, ok: (np.savez(p / "other.npz", a=np.zeros(3)), p / "other.npz")[1],
        lambda p, ok: (p / "text.npz").write_text("t,x\n0,1\n") and p / "text.npz",
        lambda p, ok: p,  # a folder
        lambda p, ok: p / "missing.npz",
    ],
    ids=["garbage", "empty", "zip-magic", "truncated", "npy", "foreign-npz", "text", "folder", "missing"],
)
def test_malformed_files_raise_input_error(make, single, tmp_path):
    ok = single.save(tmp_path / "ok.npz")
    bad = make(tmp_path, ok)
    with pytest.raises(PvtolInputError, match=str(bad.name)) as info:
        SimulationResult.load(bad)
    assert "pickle" not in str(info.value)  # numpy's hint to load the file unsafely is not passed on
    if bad.name in ("garbage.npz", "empty.npz", "text.npz"):
        assert "is not a pvtol results file" in str(info.value)


def _tampered(tmp_path, single, **changes):
    ok = single.save(tmp_path / "ok.npz")
    with np.load(ok) as data:
        arrays = {k: data[k] for k in data.files}
    arrays.update(changes)
    path = tmp_path / "tampered.npz"
    np.savez(path, **arrays)
    return path


@pytest.mark.parametrize(
    "changes",
    [
        {"meta": np.array("{not json")},
        {"meta": np.array("[1, 2, 3]")},
        {"states_all": np.zeros((1, 11))},
        {"inputs_all": np.zeros((1, 11, 3))},
        {"t": np.zeros((2, 11))},
        {"status_codes": np.zeros(2, dtype=np.int64)},
    ],
    ids=["meta-not-json", "meta-not-object", "states-2d", "inputs-width", "t-2d", "status-length"],
)
def test_tampered_npz_raises_input_error(changes, single, tmp_path):
    with pytest.raises(PvtolInputError, match=r"tampered.npz"):
        SimulationResult.load(_tampered(tmp_path, single, **changes))


def test_tampered_meta_is_what_loads(single, tmp_path):
    """Guard for the tests above: an untouched copy does load, with its metadata."""
    meta = json.dumps({**single.meta, "single": True, "note": "edited"})
    back = SimulationResult.load(_tampered(tmp_path, single, meta=np.array(meta)))
    assert back.meta["note"] == "edited" and back.single


def test_trajectory_of_a_batch(batch):
    n = len(batch)
    for i in range(-n, n):
        one = batch.trajectory(i)
        k = i % n
        assert one.single and len(one) == 1
        np.testing.assert_array_equal(one.states, batch.states[k])
        np.testing.assert_array_equal(one.inputs, batch.inputs[k])
        assert one.status == batch.status_codes[k] and one.status_names == batch.status_names[k]
        assert one.n_steps == batch.n_steps[k] and one.eps == batch.eps[k]
        assert one.final_norm == batch.final_norm[k]
    for bad in (n, -n - 1):
        with pytest.raises(PvtolInputError, match="out of range"):
            batch.trajectory(bad)


def test_trajectory_equals_single_run(batch):
    """trajectory(2) is what simulating row 2 alone gives."""
    ctrl = PaperController(gains={"y": (3, 2), "x": (2, 1), "nu": (2.5, 1.5)}, target=(0.5, -0.5))
    alone = pvtol.simulate(
        [1.0, -1.0, 0.3, 0.0, 0.5, -0.2],
        12.0,
        eps=0.1,
        controller=ctrl,
        method="dopri5",
        rtol=1e-7,
        atol=1e-9,
        t_eval=np.linspace(0, 12, 25),
    )
    one = batch.trajectory(2)
    for name in FIELDS:
        assert np.array_equal(getattr(one, name), getattr(alone, name), equal_nan=True), name


def test_trajectory_round_trips(batch, tmp_path):
    one = batch.trajectory(1)
    _assert_same(one, SimulationResult.load(one.save(tmp_path / "one.npz")))
