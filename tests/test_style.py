"""The code style CI holds (pyproject.toml [tool.ruff]): ruff's lint at the fixed line length,
over the package, the tests, the benchmarks and the experiments."""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def ruff_command() -> list[str]:
    exe = shutil.which("ruff")
    if exe:
        return [exe]
    try:
        import ruff  # noqa: F401  (the wheel ships the binary; `python -m ruff` runs it)
    except ImportError:
        pytest.skip("ruff is not installed (pip install '.[test]' installs it)")
    return [sys.executable, "-m", "ruff"]


def test_ruff_is_clean():
    p = subprocess.run([*ruff_command(), "check", "--no-cache", "warpdfc", "tests", "benchmarks", "experiments"],
                       cwd=ROOT, capture_output=True, text=True)
    assert p.returncode == 0, p.stdout + p.stderr
