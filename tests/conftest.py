"""Shared fixtures: the FMUs are built once per test session into a temporary directory."""

from __future__ import annotations

from pathlib import Path

import pytest

from twodof.fmu.builder import build_all

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Directory holding every FMU that `twodof build` writes."""
    directory = tmp_path_factory.mktemp("fmus")
    build_all(directory)
    return directory
