"""The Python examples of the README and of the docs pages run as written, each on its own, and say
what they do. A docs page's ```python blocks are run here; its ```python exec="on" blocks are run by
the docs build (tests/test_docs.py), so they are not collected here."""

import re
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
#: the README and every docs page (the README's sections moved to docs/ as one page each)
SOURCES = [README, *sorted((ROOT / "docs").rglob("*.md"))]
BLOCKS = [
    (f"{path.relative_to(ROOT)}, python block {k}", block)
    for path in SOURCES
    for k, block in enumerate(re.findall(r"```python\n(.*?)```", path.read_text(encoding="utf-8"), flags=re.S))
]


@pytest.fixture(scope="module")
def ran(tmp_path_factory):
    """Each block executed once, in a namespace of its own, in an empty folder (they write files)."""
    import os

    here = os.getcwd()
    out = []
    for k, (where, block) in enumerate(BLOCKS):
        os.chdir(tmp_path_factory.mktemp(f"block{k}"))
        try:
            namespace: dict = {}
            exec(compile(block, where, "exec"), namespace)
            out.append((block, namespace, Path.cwd()))
        finally:
            os.chdir(here)
    return out


def _block(ran, marker: str):
    """The namespace and folder of the one block whose text contains marker."""
    found = [(ns, cwd) for block, ns, cwd in ran if marker in block]
    assert len(found) == 1, f"one block of the README or the docs should contain {marker!r}"
    return found[0]


def test_every_block_runs_on_its_own(ran):
    assert len(ran) == len(BLOCKS) >= 3  # the fixture raised if any block failed on its own


def test_the_reproduce_block_computes_what_the_text_says(ran):
    ns, _ = _block(ran, "rep = pvtol.reproduce()")
    assert round(float(ns["u1_start"]), 6) == -10.0
    assert 0.3 < ns["y_apart"] < 0.35 and round(float(ns["theta_apart"]), 2) == 0.87
    assert [round(float(v), 1) for v in ns["x_peaks"]] == [13.9, 10.8]


def test_the_library_example_runs_and_its_comments_hold(ran):
    ns, cwd = _block(ran, "X0 = np.random.default_rng(0)")
    batch, sweep, res = ns["batch"], ns["sweep"], ns["res"]
    assert batch.status_counts()["finished"] == len(batch) == 10_000
    assert len(sweep) == 51 and np.allclose(sweep.eps, np.linspace(0, 0.5, 51))
    # the limited, sampled run respects its actuator limits and hovers at its target
    assert np.all(res.inputs[:, 0] >= 0) and np.all(res.inputs[:, 0] <= 4)
    assert np.all(np.abs(res.inputs[:, 1]) <= 10)
    assert np.allclose(res.states[-1, :2], (1.0, 2.0), atol=1e-2)
    assert (cwd / "run.npz").exists() and (cwd / "run.csv").exists()


def test_the_analysis_example_runs_and_its_comments_hold(ran):
    ns, _ = _block(ran, "theorem.run_theorem(4096")
    assert ns["th"].summary["counts"]["converged"] == 4096
    m = ns["m"]
    assert m.eps_min is None and abs(m.eps_max - 0.8) < 1e-3
    assert sum(ns["slice_"].counts().values()) == 40 * 40
    assert ns["table"].table["converged_fraction"].shape == (2, 2)


def test_the_python_control_example_runs_and_its_comments_hold(ran):
    import pvtol

    ns, _ = _block(ran, "closed_loop_system(")
    assert np.abs(ns["lin"].A - ns["A"]).max() < 1e-6 and np.abs(ns["lin"].B - ns["B"]).max() < 1e-6
    assert np.allclose(ns["K"], pvtol.controllers.LQRController(model=pvtol.Params(eps=0.3)).gain, rtol=1e-9)
    assert np.array_equal(ns["lqr"].gain, ns["K"])
    assert ns["gap"] < 1e-12  # "5e-14": scipy's DOP853 and pvtol's take the same steps and interpolate alike
    assert ns["tr"].outputs.shape == (6, 201) and ns["df"].shape == (201, 8)


def test_the_aircraft_example_computes_what_the_text_says(ran):
    ns, cwd = _block(ran, 'fan = pvtol.Aircraft.preset("ducted-fan")')
    fan = ns["fan"]
    assert (round(fan.eps, 4), round(fan.time_unit, 4), round(fan.drag, 5)) == (0.0475, 0.3194, 0.00399)
    assert round(float(ns["settle"]), 2) == 3.53 and round(float(ns["settle_limited"]), 2) == 3.43
    assert [round(float(v), 1) for v in ns["thrust"]] == [-41.0, 49.8]
    assert ns["lim"].status_names == "finished" and np.all(ns["lim"].inputs[:, 0] >= 0)
    assert (cwd / "fan.csv").read_text().startswith("t [s],x [m],y [m]")
    assert {a.get_ylabel() for a in ns["fig"].axes} >= {"$x$ [m]", "$u_1$ [N]", "$u_2$ [N m]"}  # "in s, m, ..., N m"


def test_the_figures_block_draws_into_your_axes_and_its_comments_hold(ran):
    ns, cwd = _block(ran, "plot_states_and_inputs(res, axes=axes.ravel())")
    assert ns["names"] == (r"$\dot{\theta}$ [rad/T]", r"$u_1$ [N]")
    assert (cwd / "fig3.png").stat().st_size > 1000
    assert all(ax.has_data() for ax in ns["axes"].ravel())  # the eight panels drawn into the given Axes


def test_the_animation_block_writes_what_it_says(ran):
    from PIL import Image

    ns, _ = _block(ran, "res.animate(fps=5, speed=4")
    assert ns["anim"].n_frames == 26 and ns["anim"].speed == 4
    with Image.open(ns["gif"]) as im:
        assert im.n_frames == 26
    assert (ns["folder"] / "path.png").stat().st_size > 0
    assert len(ns["side"].axes) == 2 and ns["side"].n_frames == 50


def test_the_gymnasium_block_runs_the_paper_law_to_the_horizon(ran):
    ns, _ = _block(ran, 'gymnasium.make("pvtol/Hover-v0"')
    assert ns["S1"].shape == (4096, 6) and ns["batch"].shape == (4096, 6) and ns["rewards"].shape == (4096,)
    assert ns["truncated"] is True and ns["terminated"] is False  # the loop ended at the horizon
    assert ns["env"].unwrapped.steps == 1000 and -20 < ns["episode_return"] < 0


def test_the_dask_guide_runs_on_a_cluster_and_gets_the_local_result(ran):
    ns, _ = _block(ran, "distributed.LocalCluster(")
    assert ns["same"] is True
    assert ns["chunks"] == [f"chunk_{i:06d}.npz" for i in range(4)]


def test_the_getting_started_command_lines_run(tmp_path, monkeypatch, capsys):
    """The `pvtol ...` lines of the getting-started page, as typed (through the CLI's own main)."""
    import shlex

    from pvtol.cli.main import main

    page = (ROOT / "docs" / "getting-started.md").read_text(encoding="utf-8")
    lines = [
        line.split("#")[0].strip()
        for block in re.findall(r"```bash\n(.*?)```", page, flags=re.S)
        for line in block.splitlines()
        if line.startswith("pvtol ")
    ]
    assert len(lines) == 2
    monkeypatch.chdir(tmp_path)
    for line in lines:
        assert main(shlex.split(line)[1:]) == 0, line
    assert (tmp_path / "run.csv").read_text().startswith("t,x,y,theta") and (tmp_path / "run.png").stat().st_size > 0
    assert (tmp_path / "margin" / "summary.json").is_file()
