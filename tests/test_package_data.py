"""What the built package holds besides its modules: the PEP 561 marker ``pvtol/py.typed`` (type checkers
read pvtol's annotations only from a package that has it) and the JSON schemas of the results folders.
setuptools' own build step runs on a copy of the sources, as a wheel or an install builds them."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _build_lib(tmp_path: Path, pyproject: str) -> Path:
    src = tmp_path / "src"
    shutil.copytree(
        ROOT / "pvtol", src / "pvtol", ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc")
    )
    shutil.copy(ROOT / "README.md", src / "README.md")
    (src / "pyproject.toml").write_text(pyproject, encoding="utf-8")
    out = tmp_path / "lib"
    proc = subprocess.run(
        [sys.executable, "-c", "from setuptools import setup; setup()", "-q", "build_py", "--build-lib", str(out)],
        cwd=src,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out / "pvtol"


def test_the_built_package_has_the_type_marker_and_the_schemas(tmp_path):
    assert (ROOT / "pvtol" / "py.typed").is_file()
    pyproject = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    built = _build_lib(tmp_path / "as-is", pyproject)
    assert (built / "py.typed").is_file()
    assert list((built / "analysis" / "schemas").glob("*.json"))
    # without its package-data line the marker is not shipped: the line above is what ships it
    line = '"pvtol" = ["py.typed"]'
    assert line in pyproject
    assert not (_build_lib(tmp_path / "without", pyproject.replace(line, "")) / "py.typed").exists()
