"""The code passes `ruff check` with the project's settings ([tool.ruff] in pyproject.toml): the package, the
tests, the benchmarks and the docs build's scripts; a finding fails the test and prints where it is."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CHECKED = ("pvtol", "tests", "benchmarks", "docs/_scripts")

pytest.importorskip("ruff")


def _ruff(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def test_ruff_check_finds_nothing():
    proc = _ruff("--output-format", "concise", *CHECKED)
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-2000:]


def test_the_project_settings_catch_an_unused_import_an_undefined_name_and_a_mutable_default(tmp_path):
    """The settings that the check above runs with do select the rules (a config that selects nothing
    would pass any code)."""
    bad = tmp_path / "bad.py"
    bad.write_text("import os\n\n\ndef f(a=[]):\n    return a + missing\n")
    proc = _ruff("--config", str(ROOT / "pyproject.toml"), "--output-format", "concise", str(bad), cwd=tmp_path)
    assert proc.returncode == 1
    for code in ("F401", "F821", "B006"):
        assert code in proc.stdout, (code, proc.stdout)


def test_the_per_file_ignores_name_files_that_exist():
    """The temporary per-file list shrinks as files are fixed; an entry for a file that is gone would hide
    findings in a file that later takes its name."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    lint = config["tool"]["ruff"]["lint"]
    assert {"E", "F", "W", "I", "B", "UP", "SIM", "NPY", "RUF"} <= set(lint["select"])
    for path in lint.get("per-file-ignores", {}):
        assert (ROOT / path).is_file(), path
