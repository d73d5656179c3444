"""Shared fixtures: the FMUs are built once per session, each scenario file is run once."""

from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from twodof.fmu.builder import BACKENDS, build_all, fmu_file
from twodof.fmu.native_builder import TARGETS
from twodof.scenario.loading import load_scenario
from twodof.scenario.runner import ScenarioResult, run_scenario
from twodof.scenario.thirdparty import fetch_thirdparty, thirdparty_dir

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"


def shared_dir(tmp_path_factory: pytest.TempPathFactory, name: str) -> Path:
    """Return a directory of this test run that every xdist worker sees (their common root)."""
    base = tmp_path_factory.getbasetemp()
    root = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    directory = root / name
    directory.mkdir(exist_ok=True)
    return directory


@contextlib.contextmanager
def exclusive(directory: Path) -> Iterator[None]:
    """Hold an exclusive lock on ``directory`` (its ``.lock`` file) across processes."""
    with (directory / ".lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def once(tmp_path_factory: pytest.TempPathFactory, name: str,
         make: Callable[[Path], object]) -> Path:
    """Make a directory's content once per test run, whichever xdist worker asks first.

    ``make(directory)`` fills the shared directory ``name`` under a lock; the other workers
    wait for it and reuse what it made (a module fixture is otherwise made once per worker
    that runs one of the module's tests). A ``make`` that fails leaves no mark, so the next
    asker tries again and sees the same error.
    """
    directory = shared_dir(tmp_path_factory, name)
    done = directory / ".made"
    with exclusive(directory):
        if not done.exists():
            make(directory)
            done.touch()
    return directory


@pytest.fixture(scope="session", autouse=True)
def design_cache(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """One design cache for the whole test run, shared by the workers and the CLI they start.

    A design (the arm's synthesized K2 takes seconds) is then computed once per test run,
    not once per process, and the user's own cache is neither read nor written.
    """
    from twodof.design.cache import CACHE_ENV

    directory = shared_dir(tmp_path_factory, "designs")
    before = os.environ.get(CACHE_ENV)
    os.environ[CACHE_ENV] = str(directory)
    yield directory
    if before is None:
        os.environ.pop(CACHE_ENV, None)
    else:
        os.environ[CACHE_ENV] = before


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Directory holding every FMU that `twodof build --platforms all --fmi all` writes.

    The FMI 2.0 pythonfmu FMUs are ``<dir>/<name>.fmu``, the native ones
    ``<dir>/native/<name>.fmu``, the FMI 3.0 ones the same under ``<dir>/fmi3/``
    (:func:`twodof.fmu.builder.fmu_file`), with the binaries of linux, windows and macOS, as
    a wheel carries them; scenarios load the FMI 2.0 native ones by default. Built once per
    test run: the first xdist worker builds under a lock, the others find them current.
    """
    directory = shared_dir(tmp_path_factory, "fmus")
    with exclusive(directory):
        build_all(directory, "all", tuple(TARGETS), fmi=(2, 3))
    return directory


@pytest.fixture(params=BACKENDS)
def backend_dir(request: pytest.FixtureRequest, fmu_dir: Path) -> Path:
    """Give the directory of one backend's built-in FMUs: a test using it runs on both."""
    return fmu_file("QubeServo2", fmu_dir, request.param).parent


@pytest.fixture(scope="session")
def thirdparty(fmu_dir: Path) -> Path:
    """``thirdparty/`` of the session's FMU directory, holding the pinned third-party FMUs.

    They are fetched once into the repository's ``fmus/thirdparty`` (pinned version and
    sha256, never committed: ``*.fmu`` is ignored by git) and copied next to the built
    FMUs, where scenarios naming ``thirdparty:NAME`` find them.
    """
    cached = thirdparty_dir(ROOT / "fmus")
    directory = thirdparty_dir(fmu_dir)
    with exclusive(fmu_dir):
        fetch_thirdparty(cached)
        shutil.copytree(cached, directory, dirs_exist_ok=True)
    return directory


@pytest.fixture(scope="session")
def tbb() -> Path:
    """``libtbb.so.12``, loaded into this process; request it before importing ecospy.

    ecospy's library links oneTBB, which the ``tbb`` wheel of the test extra ships in a
    directory the dynamic loader does not search (:func:`native_libs.preload_tbb`).
    """
    from native_libs import preload_tbb

    path = preload_tbb()
    if path is None:
        pytest.skip("ecospy needs libtbb.so.12: pip install 'tbb>=2021.1,<2024' (test extra)")
    return path


@pytest.fixture(scope="session")
def bad_dir(fmu_dir: Path, thirdparty: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Broken FMU files, one per way an FMU file can be unusable (:mod:`bad_fmus`)."""
    from bad_fmus import make_bad_fmus

    return make_bad_fmus(tmp_path_factory.mktemp("bad_fmus"), fmu_dir, thirdparty)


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


# -- process exit ------------------------------------------------------------------------------

_EXIT_STATUS: list[int] = []


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """Remember the session's exit status for :func:`pytest_unconfigure`."""
    _EXIT_STATUS.append(int(exitstatus))


def pytest_unconfigure(config: pytest.Config) -> None:
    """Leave without the interpreter's finalization once pytest has reported everything.

    pythonfmu 0.7's binary finalizes its embedded interpreter state when the process tears
    down, and after a session that loaded hundreds of pythonfmu instances that sometimes
    aborts (``corrupted double-linked list``, the same fault issue 13 saw in a C host) —
    after every test has passed and the summary is printed, but with a non-zero status.
    The results are final at this point; skipping the teardown keeps the status pytest
    computed.
    """
    if _EXIT_STATUS and os.environ.get("TWODOF_TEST_CLEAN_EXIT", "1") == "1":
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_EXIT_STATUS[-1])
