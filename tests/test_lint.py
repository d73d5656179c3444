"""The code base is ruff-clean with the configuration in pyproject.toml."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_ruff_reports_no_problems() -> None:
    ruff = shutil.which("ruff")
    if ruff is None:  # installed by the [test] extra; be explicit if it is missing
        pytest.fail(f"ruff is not installed for {sys.executable} (pip install -e '.[test]')")
    proc = subprocess.run([ruff, "check", "components", "tests", "benchmarks"], cwd=ROOT,
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
