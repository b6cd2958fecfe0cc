"""The notebooks in examples/ run from top to bottom, as a reader runs them.

Each notebook's code cells are executed in order in one namespace (what a Jupyter kernel does,
without needing one); a cell's last expression is displayed as Jupyter displays it, through its
``_repr_html_`` when it has one (an animation renders all its frames). A cell that raises fails
the test, and the notebooks' own asserts check their figures against the package.
"""

from __future__ import annotations

import ast
import json
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
NOTEBOOKS = sorted(EXAMPLES.glob("*.ipynb"))


def code_cells(path: Path) -> list[str]:
    nb = json.loads(path.read_text())
    assert nb["nbformat"] == 4, f"{path.name}: not an nbformat 4 notebook"
    cells = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert all(not c.get("outputs") for c in cells), f"{path.name}: stored with outputs; clear them"
    return ["".join(c["source"]) for c in cells]


def _run_cell(source: str, name: str, namespace: dict) -> None:
    """Run a cell; display its last expression as Jupyter would (HTML when the object has it)."""
    tree = ast.parse(source, name)
    last = tree.body.pop() if tree.body and isinstance(tree.body[-1], ast.Expr) else None
    exec(compile(tree, name, "exec"), namespace)
    if last is not None:
        value = eval(compile(ast.Expression(last.value), name, "eval"), namespace)
        shown = getattr(value, "_repr_html_", None)
        if callable(shown):
            html = shown()
            assert isinstance(html, str) and html, f"{name}: _repr_html_ returned {html!r}"


def test_there_are_notebooks():
    names = [p.name for p in NOTEBOOKS]
    assert "01_the_paper.ipynb" in names and "02_your_own_controller.ipynb" in names


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs(path, tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    monkeypatch.chdir(tmp_path)  # anything a notebook writes lands here
    namespace = {"__name__": "__main__"}
    try:
        for i, source in enumerate(code_cells(path)):
            try:
                _run_cell(source, f"{path.name}[cell {i}]", namespace)
            except Exception as exc:
                raise AssertionError(f"{path.name}: code cell {i} failed: {exc!r}\n{source}") from exc
    finally:
        plt.close("all")
