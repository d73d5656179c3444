"""The wheel as a user gets it: built, installed non-editable in a fresh venv, run by name."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

pytestmark = pytest.mark.fmu


def _run(*args: str | Path, cwd: Path, env: dict[str, str] | None = None
         ) -> subprocess.CompletedProcess:
    proc = subprocess.run([str(a) for a in args], capture_output=True, text=True, cwd=cwd,
                          env=env, check=False, timeout=900)
    assert proc.returncode == 0, f"{args}:\n{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}"
    return proc


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Build the wheel of this tree and install it in a fresh venv (no system packages)."""
    base = tmp_path_factory.mktemp("wheel")
    _run(sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "-w", base / "dist",
         ROOT, cwd=base)
    (wheel,) = (base / "dist").glob("twodof-*.whl")
    venv.create(base / "venv", with_pip=True)
    bindir = base / "venv" / ("Scripts" if os.name == "nt" else "bin")
    _run(bindir / "python", "-m", "pip", "install", "--quiet", wheel, cwd=base)
    return bindir


def test_the_wheel_runs_a_shipped_scenario_from_an_empty_directory(installed: Path,
                                                                  tmp_path: Path) -> None:
    work = tmp_path / "empty"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["TWODOF_FMU_DIR"] = str(tmp_path / "fmus")  # not the user's cache
    where = _run(installed / "python", "-c", "import twodof; print(twodof.__file__)",
                 cwd=work, env=env).stdout
    assert str(ROOT) not in where  # the installed copy, not this checkout
    listing = _run(installed / "twodof", "list", cwd=work, env=env).stdout
    for scenario in (ROOT / "scenarios").glob("*.toml"):
        assert scenario.stem in listing
    proc = _run(installed / "twodof", "run", "qube_pd_step", cwd=work, env=env)
    out = work / "runs" / "qube_pd_step"
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["pd.status"] == metrics["pd_retuned.status"] == "completed"
    assert metrics["units"]["metrics"]["pd.settling_time"] == "s"
    assert (out / "qube_pd_step.png").read_bytes().startswith(b"\x89PNG")
    # the native FMUs (the default backend), built with the wheel's own zig
    assert {p.name for p in (tmp_path / "fmus" / "native").glob("*.fmu")} == {
        "PDController.fmu", "QubeServo2.fmu"}
    assert "building" in proc.stderr  # built on demand, and said so
    # the compiled tick loop builds from the wheel's own sources into a fresh cache
    env["XDG_CACHE_HOME"] = str(tmp_path / "cache")
    _run(installed / "twodof", "run", "qube_pd_step", "--engine", "compiled", "--out",
         str(work / "compiled"), "--quiet", cwd=work, env=env)
    assert list((tmp_path / "cache" / "twodof").glob("*/kernel/twodof_tick_*.so"))
    assert (work / "compiled" / "timeseries.csv").read_bytes() == \
        (out / "timeseries.csv").read_bytes()
    # the core install has no cluster or parquet stack, but slycot (seed 001's H-infinity)
    missing = _run(installed / "python", "-c",
                   "import importlib.util as u; print([m for m in ('dask', 'distributed', "
                   "'pyarrow', 'slycot') if u.find_spec(m)])", cwd=work, env=env).stdout
    assert missing.strip() == "['slycot']"
    # so the arm scenarios, whose synthesized-K2 cases need it, load and check there
    checked = _run(installed / "twodof", "check", "arm_fig5", cwd=work, env=env).stdout
    assert "arm_fig5.nominal_synthesized: ok" in checked


def test_a_copied_thirdparty_scenario_finds_its_fmu(installed: Path, thirdparty: Path,
                                                    tmp_path: Path) -> None:
    work = tmp_path / "mine"
    work.mkdir()
    (work / "loop.toml").write_text(
        (ROOT / "scenarios" / "thirdparty_mass_damper.toml").read_text())
    fmus = tmp_path / "fmus"
    (fmus / "thirdparty").mkdir(parents=True)
    for f in thirdparty.glob("*.fmu"):  # as `twodof fetch` leaves them, without a download
        (fmus / "thirdparty" / f.name).write_bytes(f.read_bytes())
    env = {**{k: v for k, v in os.environ.items() if k != "PYTHONPATH"},
           "TWODOF_FMU_DIR": str(fmus)}
    proc = _run(installed / "twodof", "check", "loop.toml", cwd=work, env=env)
    assert proc.stdout.count(": ok (2 FMUs") == 3
