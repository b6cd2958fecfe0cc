"""The code passes `ruff check` and `ruff format --check` with the project's settings ([tool.ruff] in
pyproject.toml): the package, the tests, the benchmarks and the docs build's scripts; a finding fails the
test and prints where it is (`ruff check --fix` and `ruff format` mend most)."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CHECKED = ("pvtol", "tests", "benchmarks", "docs/_scripts")

pytest.importorskip("ruff")


def _ruff(*args: str, cwd: Path = ROOT, command: str = "check") -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "ruff", command, "--no-cache", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_ruff_check_finds_nothing():
    proc = _ruff("--output-format", "concise", *CHECKED)
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-2000:]


def test_ruff_format_changes_nothing():
    proc = _ruff("--check", *CHECKED, command="format")
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-2000:]


def test_the_format_check_sees_a_badly_formatted_file(tmp_path):
    """The format check above would fail on code ruff formats otherwise (with the project's settings)."""
    bad = tmp_path / "bad.py"
    bad.write_text("x = [1,2 ,3]\n")
    proc = _ruff("--config", str(ROOT / "pyproject.toml"), "--check", str(bad), cwd=tmp_path, command="format")
    assert proc.returncode == 1 and "bad.py" in proc.stdout + proc.stderr


def test_the_project_settings_catch_an_unused_import_an_undefined_name_and_a_mutable_default(tmp_path):
    """The settings that the check above runs with do select the rules (a config that selects nothing
    would pass any code)."""
    bad = tmp_path / "bad.py"
    bad.write_text("import os\n\n\ndef f(a=[]):\n    return a + missing\n")
    proc = _ruff("--config", str(ROOT / "pyproject.toml"), "--output-format", "concise", str(bad), cwd=tmp_path)
    assert proc.returncode == 1
    for code in ("F401", "F821", "B006"):
        assert code in proc.stdout, (code, proc.stdout)


def test_the_settings_select_the_rule_families_and_ignore_no_file():
    """Every file is held to the same rules: no per-file exceptions."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    lint = config["tool"]["ruff"]["lint"]
    assert {"E", "F", "W", "I", "B", "UP", "SIM", "NPY", "RUF"} <= set(lint["select"])
    assert not lint.get("per-file-ignores"), lint.get("per-file-ignores")
