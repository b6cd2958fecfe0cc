"""What the two fuzz suites (test_fuzz_cli.py, test_fuzz_api.py) share: the tally of outcomes,
a per-case time limit, and hostile file-system objects.

The default run draws a bounded number of cases and stops at the first failure (hypothesis then
shrinks it). ``pytest -m fuzz`` draws at least FUZZ_CASES cases per suite, counts every failure
by category without stopping, reports the counts at the end of the session (conftest.py) and
fails if any is not zero.
"""

from __future__ import annotations

import contextlib
import os
import signal
from collections import Counter
from pathlib import Path

import pytest

#: cases of the large run, per suite (CLI, API); PVTOL_FUZZ_CASES changes it (e.g. a quick look)
FUZZ_CASES = int(os.environ.get("PVTOL_FUZZ_CASES", 10_000))
#: the failure categories each suite reports (zeros included)
CATEGORIES = {
    "cli": ("traceback", "exit0_on_invalid", "wrong_exit", "error_on_valid", "bad_message", "warning", "hang"),
    "api": ("foreign_exception", "accepted_invalid", "error_on_valid", "bad_message", "warning", "hang"),
}
#: what the large run found, per suite: category -> count (printed by conftest.py)
REPORT: dict[str, Counter] = {}
#: a few failing cases per suite and category, for the report
EXAMPLES: dict[str, dict[str, list[str]]] = {}
#: failures per suite by what failed (the exception type of a traceback or a foreign exception)
KINDS: dict[str, Counter] = {}
#: longest time one case may take (a hang, e.g. reading a FIFO, fails the case instead of the run)
CASE_SECONDS = 120


def large_run(config) -> bool:
    """Whether this session runs the large fuzz (-m fuzz)."""
    expr = config.getoption("-m") or ""
    return "fuzz" in expr and "not fuzz" not in expr


class Tally:
    """Outcome of the cases of one test. strict: the first failure raises (default run)."""

    def __init__(self, suite: str, strict: bool):
        self.suite, self.strict = suite, strict
        self.counts: Counter = Counter()
        REPORT.setdefault(suite, Counter())
        EXAMPLES.setdefault(suite, {})
        KINDS.setdefault(suite, Counter())

    def case(self, kind: str) -> None:
        """One more case; kind: "valid", "invalid" or "edge" (either outcome is right)."""
        self.counts["cases"] += 1
        self.counts[kind] += 1
        REPORT[self.suite]["cases"] += 1
        REPORT[self.suite][kind] += 1

    def fail(self, category: str, case: str, detail: str, kind: str | None = None) -> None:
        self.counts[category] += 1
        REPORT[self.suite][category] += 1
        if kind:
            KINDS[self.suite][f"{category}: {kind}"] += 1
        examples = EXAMPLES[self.suite].setdefault(category, [])
        if len(examples) < 5:
            examples.append(f"{case[:600]}\n    -> {detail[:600]}")
        if self.strict:
            raise AssertionError(f"{category}: {case}\n{detail}")

    def failures(self) -> dict[str, int]:
        return {k: v for k, v in self.counts.items() if k not in ("cases", "valid", "invalid", "edge")}


class CaseTimeout(Exception):
    """A case ran longer than CASE_SECONDS."""


@contextlib.contextmanager
def time_limit(seconds: float = CASE_SECONDS):
    """Raise CaseTimeout in the block after `seconds` (SIGALRM: the main thread, POSIX)."""

    def expire(signum, frame):
        raise CaseTimeout(f"no answer within {seconds} s")

    old = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


class Hostile:
    """File-system objects no command should accept as its output or input: a folder (also one
    named like a file), a regular file where a folder is wanted, FIFOs (reading or writing one
    blocks), a device, a path below a missing folder."""

    def __init__(self, root: Path):
        self.root = root
        self.dir = root / "a_folder"
        self.dir.mkdir()
        (root / "folder.csv").mkdir()
        (root / "folder.npz").mkdir()
        (root / "folder.png").mkdir()
        self.file = root / "a_file"
        self.file.write_text("not a folder")
        for name in ("fifo", "fifo.csv", "fifo.npz", "fifo.png"):
            os.mkfifo(root / name)
        self._fresh = 0
        self._made: list[Path] = []

    def fresh(self) -> Path:
        """A path that does not exist yet, in an existing folder (removed by cleanup())."""
        self._fresh += 1
        path = self.root / f"new{self._fresh}"
        self._made.append(path)
        return path

    @contextlib.contextmanager
    def workdir(self):
        """Run a case in a new empty folder (the commands' default --out is relative to it)."""
        here, folder = os.getcwd(), self.fresh()
        folder.mkdir()
        os.chdir(folder)
        try:
            yield folder
        finally:
            os.chdir(here)

    def cleanup(self) -> None:
        """Remove what the cases wrote at their fresh paths (a large run writes thousands)."""
        import shutil

        for base in self._made:
            for p in base.parent.glob(base.name + "*"):
                shutil.rmtree(p) if p.is_dir() else p.unlink()
        self._made.clear()

    def expand(self, text: str) -> str:
        """Fill the placeholders of a value template."""
        if "{fresh}" in text:
            text = text.replace("{fresh}", str(self.fresh()))
        return (
            text.replace("{root}", str(self.root))
            .replace("{dir}", str(self.dir))
            .replace("{file}", str(self.file))
            .replace("{missing}", str(self.root / "missing" / "deeper"))
        )


@pytest.fixture(scope="module")
def hostile(tmp_path_factory) -> Hostile:
    return Hostile(tmp_path_factory.mktemp("hostile"))
