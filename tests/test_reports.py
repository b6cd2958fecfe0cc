"""Each analysis renders its own report: ``result.report()`` (a pvtol.analysis.report.Report), the
results markdown and the printed summary; the command line writes what the result renders."""

from __future__ import annotations

import pytest

import pvtol
from pvtol.analysis import compare, lyapunov, margin, reproduce, roa, sweep, theorem
from pvtol.analysis.report import SECTIONS, Report
from pvtol.cli.main import main


@pytest.fixture(scope="module")
def results():
    return {
        "theorem": theorem.run_theorem(64, chunk_size=64, n_check=4, n_check_edge=2, progress=False),
        "lyapunov": lyapunov.run_lyapunov(8, t_final=5.0, dt_out=0.05, chunk_size=8, progress=False),
        "roa": roa.roa_map(("theta", "theta_dot"), ((-1.5, 1.5), (-2.0, 2.0)), 3, t_final=10.0, progress=False),
        "sweep": sweep.sweep("eps", [0.0, 0.4], n_sample=2, t_final=10.0, progress=False),
        "compare": compare.compare(["paper"], cases=["nominal"], n_sample=2, roa_resolution=2, progress=False),
        "margin": margin.stability_interval("paper"),
        "reproduce": reproduce.reproduce(t_final=2.0, dt_out=0.5),
    }


def _sections(md: str) -> list[str]:
    return [line[3:] for line in md.splitlines() if line.startswith("## ")]


@pytest.mark.parametrize("name", ["theorem", "lyapunov", "roa", "sweep", "compare", "margin", "reproduce"])
def test_every_result_renders_a_report_with_every_section(results, name):
    res = results[name]
    rep = res.report()
    assert isinstance(rep, Report) and rep.title and rep.settings and rep.results.strip() and rep.definitions
    md = rep.to_markdown()
    assert md.startswith(f"# {rep.title}\n") and _sections(md) == list(SECTIONS)
    assert f"From Python: `{rep.source}`" in md and rep.source.startswith("pvtol.analysis.")  # no command line
    assert rep.results.strip() in md
    framed = rep.to_markdown(
        command_line="pvtol x --y 1", started="2026-01-01T00:00:00+00:00", files={"report.md": "this report"}
    )
    assert "```\npvtol x --y 1\n```" in framed and "started 2026-01-01T00:00:00+00:00" in framed
    assert "- `report.md`: this report" in framed
    assert res.summary_text().strip()


def test_the_results_are_the_analysis_numbers(results):
    t = results["theorem"]
    assert t.to_markdown().startswith("# Theorem 1 at scale: 64 initial states, eps = 0")
    assert f"counterexamples to Theorem 1 after the re-check: {t.summary['counterexamples']}" in t.report().results
    assert "Wall time" not in t.to_markdown()  # not measured by the library call
    t.summary["wall_time_s"] = 1.25
    assert "Wall time 1.2 s." in t.to_markdown() and t.summary_text().endswith("; 1.2 s")
    del t.summary["wall_time_s"]
    ly = results["lyapunov"]
    assert (
        ly["summary"]["n"] == 8
        and f"Violations (V-dot > 0 at some t >= T): {ly['summary']['violations']}" in ly.to_markdown()
    )
    r = results["roa"]
    assert roa.describe(r) in r.to_markdown() and r.summary_text().splitlines()[0] == roa.describe(r)
    assert "![a.png](a.png)" in r.to_markdown(["a.png"])
    s = results["sweep"]
    assert s.to_markdown() in s.report().results and s.edges_markdown() in s.report().results
    assert "step 0.4" in s.report().settings[0] and "step 0.2" in s.report(step=0.2).settings[0]
    assert s.summary_text().splitlines()[1] == f"example's edges: {s.edge_text()}"
    c = results["compare"]
    assert c.summary_text() == c.to_markdown("converged_fraction")
    assert all(f"### {m}" in c.tables_markdown() for m in compare.METRICS) and c.to_dict()["rows"] == c.rows()
    m = results["margin"]
    assert m.to_markdown() in m.report().results and m.summary_text().startswith("paper: J(eps) Hurwitz for eps in")
    assert set(m.arrays()) == {"eps", "eigenvalues", "hurwitz", "routh_hurwitz", "K", "char_poly_in_eps"}
    p = results["reproduce"]
    assert p.report().results == p.to_markdown() and p.summary_text().endswith(p.to_markdown())


def test_the_command_writes_the_report_its_result_renders(tmp_path, capsys):
    out = tmp_path / "margin"
    assert main(["margin", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    res = margin.stability_interval("paper")
    assert res.summary_text("paper") in printed
    written = (out / "report.md").read_text(encoding="utf-8")
    from pvtol.cli import margin as M

    expected = res.report(controller="paper").to_markdown(
        command_line=f"pvtol margin --out {out}", started=written.split("started ")[1].split(".\n")[0], files=M.FILES
    )
    assert written == expected
    assert pvtol.__version__ in written
