"""Shared fixtures: the FMUs are built once per session, each scenario file is run once."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import pytest

from twodof.fmu.builder import build_all
from twodof.runner import ScenarioResult, run_scenario
from twodof.scenario import load_scenario
from twodof.thirdparty import fetch_thirdparty, thirdparty_dir

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Directory holding every FMU that `twodof build` writes."""
    directory = tmp_path_factory.mktemp("fmus")
    build_all(directory)
    return directory


@pytest.fixture(scope="session")
def thirdparty(fmu_dir: Path) -> Path:
    """``thirdparty/`` of the session's FMU directory, holding the pinned third-party FMUs.

    They are fetched once into the repository's ``fmus/thirdparty`` (pinned version and
    sha256, never committed: ``*.fmu`` is ignored by git) and copied next to the built
    FMUs, where scenarios naming ``thirdparty:NAME`` find them.
    """
    cached = thirdparty_dir(ROOT / "fmus")
    fetch_thirdparty(cached)
    directory = thirdparty_dir(fmu_dir)
    shutil.copytree(cached, directory, dirs_exist_ok=True)
    return directory


@pytest.fixture(scope="session")
def scenario_run(fmu_dir: Path, thirdparty: Path, tmp_path_factory: pytest.TempPathFactory
                 ) -> Callable[[str], tuple[ScenarioResult, Path]]:
    """Run ``scenarios/<name>.toml`` (all cases) once per session; return result and dir.

    Several test files check the same paper scenario; running each file once keeps the
    suite fast. Tests must not modify the returned result or files.
    """
    cache: dict[str, tuple[ScenarioResult, Path]] = {}

    def run(name: str) -> tuple[ScenarioResult, Path]:
        if name not in cache:
            directory = tmp_path_factory.mktemp(f"run_{name}")
            cache[name] = (run_scenario(load_scenario(SCENARIOS / f"{name}.toml", fmu_dir),
                                        directory), directory)
        return cache[name]

    return run
