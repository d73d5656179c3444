"""Command-line settings: ``--set NAME=VALUE`` on run, check, export-ssp and report.

Also the design command on a built-in FMU name, with the limits its table declares, and the
parser itself: its choices are the registries', and building it (as every command does,
``twodof list`` and ``--help`` too) loads none of the modules that define them.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from twodof.app.cli import main, parse_settings
from twodof.app.report import scenario_overrides
from twodof.errors import ConfigError

pytestmark = pytest.mark.fmu


def _cli(*args: str | Path, cwd: Path, fmu_dir: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "TWODOF_FMU_DIR": str(fmu_dir)}
    return subprocess.run([sys.executable, "-m", "twodof", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, env=env, check=False)


@pytest.mark.parametrize(("text", "value"), [
    ("controller.Kp=7.5", 7.5), ("plant.encoder_counts=4096", 4096),
    ("simulation.engine=python", "python"), ("simulation.engine='python'", "python"),
    ("a.b=true", True), ("a.b=[1, 2]", [1, 2]), ("a.b = 2e-3", 0.002)])
def test_a_setting_is_read_as_a_toml_value_else_as_text(text: str, value: object) -> None:
    ((name, parsed),) = parse_settings([text]).items()
    assert name == text.partition("=")[0].strip()
    assert parsed == value and type(parsed) is type(value)


@pytest.mark.parametrize("text", ["controller.Kp", "=3", "controller.Kp=", " = "])
def test_a_setting_without_name_or_value_is_refused_in_one_line(text: str) -> None:
    with pytest.raises(ConfigError, match="must be NAME=VALUE") as caught:
        parse_settings([text])
    assert "\n" not in str(caught.value)


def test_report_settings_apply_to_every_scenario_or_to_the_one_named() -> None:
    settings = {"simulation.engine": "python", "belt_fig12:plant.encoder_counts": 4096}
    assert scenario_overrides(settings, "belt_fig12") == {
        "simulation.engine": "python", "plant.encoder_counts": 4096}
    assert scenario_overrides(settings, "qube_pd_step") == {"simulation.engine": "python"}


def test_check_and_run_take_settings_checked_like_the_file(fmu_dir: Path, tmp_path: Path,
                                                           capsys: pytest.CaptureFixture
                                                           ) -> None:
    assert main(["check", "qube_pd_step", "--fmus", str(fmu_dir),
                 "--set", "simulation.stop_time=0.25"]) == 0
    assert "125 steps of 0.002 s" in capsys.readouterr().out
    # a misspelt component, a NaN parameter, an unknown parameter: one line each, status 2
    for setting, words in (("controler.Kp=1", "did you mean 'controller'"),
                           ("controller.Kp=nan", "Kp"),
                           ("controller.Kpp=1", "Kpp")):
        assert main(["check", "qube_pd_step", "--fmus", str(fmu_dir), "--set", setting]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and words in err, err
    out = tmp_path / "run"
    assert main(["run", "qube_pd_step", "--case", "pd", "--fmus", str(fmu_dir), "--quiet",
                 "--out", str(out), "--set", "controller.Kp=3.0",
                 "--set", "simulation.stop_time=0.5"]) == 0
    rows = (out / "timeseries.csv").read_text().splitlines()
    assert len(rows) == 1 + 251  # 0 .. 0.5 s at 2 ms, the header first
    capsys.readouterr()


def test_export_ssp_carries_a_set_parameter(fmu_dir: Path, tmp_path: Path) -> None:
    archive = tmp_path / "loop.ssp"
    proc = _cli("export-ssp", "qube_pd_step", "--case", "pd", "--set", "controller.Kp=3.25",
                "-o", archive, cwd=tmp_path, fmu_dir=fmu_dir)
    assert proc.returncode == 0, proc.stderr
    with zipfile.ZipFile(archive) as zf:
        texts = [zf.read(n).decode() for n in zf.namelist() if n.endswith((".ssd", ".ssv"))]
    assert any('name="controller.Kp"' in t and "3.25" in t for t in texts) or \
        any("Kp" in t and 'value="3.25"' in t for t in texts)


def test_design_takes_a_builtin_plant_by_name_and_its_declared_limit(
        fmu_dir: Path, tmp_path: Path) -> None:
    from twodof.app.autodesign import _declared_limit, plant_fmu
    from twodof.cosim.fmu import FMUDescription

    path = plant_fmu("QubeServo2", fmu_dir)
    assert path == fmu_dir / "native" / "QubeServo2.fmu"
    # v_m has no declared min/max: its saturation is the v_min/v_max parameters (±15 V)
    assert _declared_limit(FMUDescription(path), "v_m") == 15.0
    assert math.isinf(_declared_limit(FMUDescription(fmu_dir / "native" / "PDController.fmu"),
                                      "e"))
    proc = _cli("design", "QubeServo2", "--input", "v_m", "--output", "theta", "--settling",
                "0.3", "--reference", "1", "--rate", "500", "--backend", "python", "--out",
                tmp_path / "d", cwd=tmp_path, fmu_dir=fmu_dir)
    assert proc.returncode in (0, 1), proc.stderr
    scenario = next((tmp_path / "d").glob("*.toml")).read_text()
    assert 'fmu = "QubeServo2"' in scenario  # the built-in by name, not a cache path
    metrics = json.loads(next((tmp_path / "d").glob("*/metrics.json")).read_text())
    efforts = [v for k, v in metrics.items() if k.endswith("peak_effort")]
    assert efforts and max(efforts) <= 15.0 + 1e-9  # the declared ±15 V held


def _option(parser: argparse.ArgumentParser, command: str, dest: str) -> argparse.Action:
    (commands,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return next(a for a in commands.choices[command]._actions if a.dest == dest)


def test_the_parser_offers_the_registries_names() -> None:
    from twodof.app.cli import _parser
    from twodof.app.identify import TESTS
    from twodof.cosim.kernel import ENGINES
    from twodof.design.identification import STRUCTURES
    from twodof.design.tuning import CONTROLLERS
    from twodof.fmu.builder import BACKENDS
    from twodof.plotting.figures import FIGURE_FORMATS

    parser = _parser()
    expected = {
        ("build", "backend"): ("all", *BACKENDS), ("run", "backend"): BACKENDS,
        ("sweep", "backend"): BACKENDS, ("info", "backend"): BACKENDS,
        ("design", "backend"): BACKENDS, ("run", "engine"): ENGINES,
        ("check", "engine"): ENGINES, ("sweep", "engine"): ENGINES,
        ("identify", "structure"): STRUCTURES, ("design", "structure"): STRUCTURES,
        ("identify", "test"): TESTS, ("design", "controller"): tuple(CONTROLLERS),
        ("run", "format"): FIGURE_FORMATS,
    }
    for (command, dest), names in expected.items():
        assert tuple(_option(parser, command, dest).choices or ()) == names, (command, dest)


def test_building_the_parser_and_listing_load_no_numerical_stack() -> None:
    heavy = ("numpy", "scipy", "pandas", "matplotlib", "twodof.fmu.builder",
             "twodof.cosim.kernel", "twodof.claims", "twodof.app.report", "twodof.plotting.figures")
    code = ("import contextlib, io, sys\n"
            "from twodof.app.cli import _parser, main\n"
            "_parser()\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    status = main(['list'])\n"
            f"print(status, sorted(m for m in {heavy!r} if m in sys.modules))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["0", "[]"], proc.stdout
