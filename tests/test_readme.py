"""The README's Python examples run as written, and say what they do."""

import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parents[1] / "README.md"


def _python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)


def test_readme_python_example_runs(tmp_path, monkeypatch):
    blocks = _python_blocks()
    assert blocks, "the README has a Python example"
    monkeypatch.chdir(tmp_path)  # it writes run.npz and run.csv
    namespace: dict = {}
    exec(compile(blocks[0], "README.md", "exec"), namespace)
    batch, sweep, res = namespace["batch"], namespace["sweep"], namespace["res"]
    assert batch.status_counts()["finished"] == len(batch) == 10_000
    assert len(sweep) == 51 and np.allclose(sweep.eps, np.linspace(0, 0.5, 51))
    # the limited, sampled run respects its actuator limits and hovers at its target
    assert np.all(res.inputs[:, 0] >= 0) and np.all(res.inputs[:, 0] <= 4)
    assert np.all(np.abs(res.inputs[:, 1]) <= 10)
    assert np.allclose(res.states[-1, :2], (1.0, 2.0), atol=1e-2)
    assert (tmp_path / "run.npz").exists() and (tmp_path / "run.csv").exists()


def test_readme_analysis_example_runs_and_its_comments_hold(tmp_path, monkeypatch):
    blocks = _python_blocks()
    assert len(blocks) >= 2, "the README has an example of the analyses"
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(blocks[0], "README.md", "exec"), namespace)  # the second block uses the first's imports
    exec(compile(blocks[1], "README.md", "exec"), namespace)
    assert namespace["th"].summary["counts"]["converged"] == 4096
    m = namespace["m"]
    assert m.eps_min is None and abs(m.eps_max - 0.8) < 1e-3
    assert sum(namespace["slice_"].counts().values()) == 40 * 40
    assert namespace["table"].table["converged_fraction"].shape == (2, 2)
