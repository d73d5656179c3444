"""The code base is ruff-clean with the configuration in pyproject.toml."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_ruff_reports_no_problems() -> None:
    if importlib.util.find_spec("ruff") is None:  # installed by the [test] extra
        pytest.fail(f"ruff is not installed for {sys.executable} (pip install -e '.[test]')")
    # through the interpreter, not PATH: a fresh pyenv may not have rehashed its shims
    proc = subprocess.run([sys.executable, "-m", "ruff", "check", "components", "tests",
                           "benchmarks"], cwd=ROOT,
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
