"""The README's two commands, in that order, in one fresh virtual environment: a regular install
that runs the paper's simulation (and so compiles), then the editable install with the test
extras. The compiled code must not land inside the installed package: pip would not remove it,
and the left-over folder would shadow the editable install."""

from __future__ import annotations

import os
import subprocess
import venv
from pathlib import Path

import pytest

import pvtol

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.install


def _run(cmd, cwd, **kw) -> subprocess.CompletedProcess:
    proc = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True, timeout=1200, **kw)
    assert proc.returncode == 0, f"{' '.join(map(str, cmd))} failed:\n{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}"
    return proc


def _copy_sources(dest: Path) -> Path:
    """The tracked files of the checkout (what a clean clone holds), without its build leftovers."""
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    for name in filter(None, files.decode().split("\0")):
        src = ROOT / name
        if src.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            (dest / name).write_bytes(src.read_bytes())
    return dest


def test_readme_install_sequence_regular_then_editable(tmp_path):
    if not (ROOT / ".git").exists():
        pytest.skip("needs a git checkout (it installs the tracked files)")
    clone = _copy_sources(tmp_path / "clone")
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    bindir = env_dir / ("Scripts" if os.name == "nt" else "bin")
    python = bindir / "python"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}

    # the README's first command: install, run the main job
    _run([python, "-m", "pip", "install", "--quiet", "."], clone, env=env)
    work = tmp_path / "work"
    work.mkdir()
    repro = _run([bindir / "pvtol", "reproduce", "--out", "repro"], work, env=env)
    assert "| 0.3 | finished |" in repro.stdout and (work / "repro" / "summary.json").exists()

    site = Path(
        _run([python, "-c", "import pvtol, os; print(os.path.dirname(pvtol.__file__))"], work, env=env).stdout.strip()
    )
    assert site.name == "pvtol" and site.parent != clone
    assert (site / "py.typed").is_file(), "the PEP 561 marker is not installed"
    installed = {p.relative_to(site.parent).as_posix() for p in site.rglob("*") if p.is_file()}
    record = next(site.parent.glob("pvtol-*.dist-info")) / "RECORD"
    known = {line.split(",")[0] for line in record.read_text().splitlines()}
    unknown = sorted(f for f in installed - known if not f.endswith(".pyc"))
    assert unknown == [], f"files pip does not know were written into the installed package: {unknown[:5]}"

    # the README's second command, in the same environment
    _run([python, "-m", "pip", "install", "--quiet", "-e", ".[test]"], clone, env=env)
    assert not site.exists(), "the regular install left its folder behind"
    version = _run([bindir / "pvtol", "--version"], work, env=env)
    assert version.stdout.strip() == f"pvtol {pvtol.__version__}"
    where = _run([python, "-c", "import pvtol, pvtol.simulation; print(pvtol.simulation.__file__)"], work, env=env)
    assert Path(where.stdout.strip()).resolve().is_relative_to(clone.resolve())
    tests_run = _run([python, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/test_model.py"], clone, env=env)
    assert " passed" in tests_run.stdout
