"""The Python API (twodof.load / twodof.run / Result), units, output directories, CLI habits."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import twodof
from twodof.errors import ConfigError
from twodof.locations import find_scenario, shipped_scenarios

ROOT = Path(__file__).resolve().parent.parent

pytestmark = pytest.mark.fmu


def _cli(*args: str, cwd: Path, fmu_dir: Path, **env: str) -> subprocess.CompletedProcess:
    environment = {**os.environ, "TWODOF_FMU_DIR": str(fmu_dir), **env}
    return subprocess.run([sys.executable, "-m", "twodof", *args], capture_output=True,
                          text=True, cwd=cwd, env=environment, check=False)


def test_shipped_scenarios_are_the_repository_scenarios_and_resolve_by_name() -> None:
    assert [p.name for p in shipped_scenarios()] == sorted(
        p.name for p in (ROOT / "scenarios").glob("*.toml"))
    assert find_scenario("qube_pd_step") == ROOT / "scenarios" / "qube_pd_step.toml"
    with pytest.raises(ConfigError, match="did you mean 'qube_pd_step'"):
        find_scenario("qube_pd_stepp")
    with pytest.raises(ConfigError, match="is an SSP archive, not a scenario file"):
        find_scenario("loop.ssp")
    with pytest.raises(ConfigError, match="is an FMU, not a scenario file"):
        find_scenario("QubeServo2.fmu")


def test_load_and_run_with_overrides_give_metrics_with_units(fmu_dir: Path) -> None:
    scenario = twodof.load("qube_pd_step", fmus=fmu_dir)
    assert scenario.case_names == ["pd", "pd_retuned"]
    kp = {c.name: c.loop.components[0].parameters["Kp"] for c in scenario.cases}
    assert kp == {"pd": 6.10, "pd_retuned": 7.5}
    result = twodof.run(scenario, cases=["pd"], overrides={"controller.Kp": 7.5},
                        progress=False)
    assert list(result.frames) == ["pd"]
    # Kp of the retuned PD with the pd case's Kd: saturates at +-15 V like pd_retuned
    assert result.metric("pd", "peak_effort") == 15.0
    table = result.metrics
    assert list(table.columns) == ["case", "metric", "value", "unit", "paper"]
    units = dict(zip(table["metric"], table["unit"], strict=True))
    assert units == {"settling_time": "s", "rise_time": "s", "overshoot": "1",
                     "peak_error": "rad", "rms_error": "rad", "iae": "rad.s",
                     "peak_effort": "V", "final_error": "rad"}
    # the paper prints the PD's settling time (Table II) and nothing else of this case
    printed = table.dropna(subset=["paper"])
    assert printed["metric"].tolist() == ["settling_time"]
    assert printed["paper"].tolist() == [scenario.case("pd").paper["settling_time"]]
    series = result.timeseries
    assert list(series.columns[:2]) == ["case", "time"]
    assert series.attrs["units"]["plant.theta"] == "rad"
    assert result.status == {"pd": "completed"}
    with pytest.raises(KeyError, match="has: "):
        result.metric("pd", "no_such_metric")


def test_paper_values_stand_beside_the_computed_ones(scenario_run) -> None:
    result, _ = scenario_run("qube_table2")
    table = result.metrics.set_index(["case", "metric"])
    row = table.loc[("cnf", "phase_margin_deg_initial")]
    assert row["unit"] == "deg"
    assert row["paper"] == pytest.approx(39.0)
    assert row["value"] == pytest.approx(row["paper"], abs=0.05)
    assert np.isinf(table.loc[("cnf", "gain_margin_initial"), "value"])


def test_plot_labels_axes_with_quantity_and_unit(fmu_dir: Path) -> None:
    result = twodof.run("qube_pd_step", fmus=fmu_dir, cases=["pd"], progress=False)
    fig = result.plot()
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert labels[0].endswith("θ [rad]") and "angle" in labels[0]
    assert labels[1].endswith("v_applied [V]") and "voltage" in labels[1]
    assert fig.axes[-1].get_xlabel() == "time [s]"


def test_import_forces_no_backend_and_loads_no_heavy_module() -> None:
    # (pyarrow is not in the list: pandas itself imports it where it is installed)
    code = ("import sys, twodof, twodof.scenario.runner, twodof.plotting.figures, "
            "twodof.scenario.loading, twodof.app.cli\n"
            "heavy = [m for m in ('control', 'scipy.signal', 'matplotlib', 'dask', "
            "'distributed', 'slycot') if m in sys.modules]\n"
            "print(heavy)\n")
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env, check=True)
    assert proc.stdout.strip() == "[]"


def test_belt_design_needs_no_slycot() -> None:
    # the runtime designs use our own H-infinity norm: block slycot and compare with it
    code = ("import sys; sys.modules['slycot'] = None\n"
            "from twodof.studies.catalog import apply_design\n"
            "v = apply_design('belt_2dof', {})\n"
            "from twodof.studies.belt.hinf_design import design_belt\n"
            "d = design_belt('corrected')\n"
            "print(repr(d.cost_K_inf), repr(v['C_P']))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=False)
    assert proc.returncode == 0, proc.stderr
    cost, c_p = map(float, proc.stdout.split())
    from twodof.design.loop_shaping import ncf_cost
    from twodof.studies.belt.hinf_design import design_belt

    pytest.importorskip("slycot")
    import control

    d = design_belt("corrected")
    by_slycot = ncf_cost(d.A_s, d.B_s, d.C_s, None, control.ss(d.K_inf), method="slycot")
    assert cost == pytest.approx(by_slycot, rel=1e-6)  # grid vs ab13dd, as in test_design_belt
    assert c_p == d.C_P


def test_run_into_a_directory_replaces_a_previous_run_whole(fmu_dir: Path,
                                                            tmp_path: Path) -> None:
    out = tmp_path / "out"
    first = twodof.run("qube_pd_step", fmus=fmu_dir, out=out, progress=False)
    assert {p.name for p in first.files} >= {"timeseries.csv", "metrics.json",
                                            "qube_pd_step.png"}
    (out / "stale.txt").write_text("from an older run")
    second = twodof.run("qube_pd_step", fmus=fmu_dir, cases=["pd"], out=out,
                        formats=["svg", "pdf"], progress=False)
    names = {p.name for p in out.iterdir()}
    assert "stale.txt" not in names and "qube_pd_step.png" not in names
    assert {"qube_pd_step.svg", "qube_pd_step.pdf"} <= names
    assert set(pd.read_csv(out / "timeseries.csv")["case"]) == {"pd"}
    assert all(p.exists() for p in second.files)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out.")]  # no leftovers


def test_a_directory_of_other_files_is_refused_and_left_alone(fmu_dir: Path,
                                                              tmp_path: Path) -> None:
    (tmp_path / "notes.txt").write_text("mine")
    proc = _cli("run", "qube_pd_step", "--out", str(tmp_path), cwd=tmp_path, fmu_dir=fmu_dir)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1
    assert "is not empty and holds no twodof results" in proc.stderr
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]


def test_result_save_writes_units_and_parquet_metadata(fmu_dir: Path, tmp_path: Path) -> None:
    pq = pytest.importorskip("pyarrow.parquet")
    result = twodof.run("qube_pd_step", fmus=fmu_dir, cases=["pd"], progress=False)
    files = result.save(tmp_path / "saved")
    metrics = json.loads((tmp_path / "saved" / "metrics.json").read_text())
    assert metrics["units"]["metrics"]["pd.settling_time"] == "s"
    assert metrics["pd.settling_time"] == pytest.approx(result.metric("pd", "settling_time"))
    schema = pq.read_schema(tmp_path / "saved" / "timeseries.parquet")
    assert schema.field("plant.theta").metadata[b"unit"] == b"rad"
    assert schema.field("plant.v_applied").metadata[b"unit"] == b"V"
    assert tmp_path / "saved" / "timeseries.parquet" in files


def test_cli_debug_is_accepted_after_the_subcommand(fmu_dir: Path, tmp_path: Path) -> None:
    proc = _cli("check", "no_such_scenario", "--debug", cwd=tmp_path, fmu_dir=fmu_dir)
    assert proc.returncode == 1 and "Traceback" in proc.stderr  # --debug: the traceback
    proc = _cli("check", "no_such_scenario", cwd=tmp_path, fmu_dir=fmu_dir)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.startswith("twodof: error: no_such_scenario: no such scenario")


@pytest.mark.parametrize(("argument", "message"), [
    ("loop.ssp", "loop.ssp: not an SSP archive (not a zip file)"),  # run reads SSP archives
    ("QubeServo2.fmu", "is an FMU, not a scenario file"),
])
def test_cli_says_what_it_was_given_instead_of_a_scenario(argument: str, message: str,
                                                           fmu_dir: Path,
                                                           tmp_path: Path) -> None:
    (tmp_path / argument).write_bytes(b"PK")
    proc = _cli("run", argument, cwd=tmp_path, fmu_dir=fmu_dir)
    assert proc.returncode == 2
    assert message in proc.stderr and proc.stderr.count("\n") == 1


def test_cli_run_by_name_from_an_empty_directory(fmu_dir: Path, tmp_path: Path) -> None:
    proc = _cli("run", "qube_pd_step", "--case", "pd", cwd=tmp_path, fmu_dir=fmu_dir)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "runs" / "qube_pd_step" / "metrics.json").is_file()
    assert "pd.settling_time" in proc.stdout and " s\n" in proc.stdout
    assert "\r" not in proc.stderr  # stderr is no terminal here: no progress bar


def test_cli_list_shows_shipped_and_directory_scenarios(fmu_dir: Path, tmp_path: Path) -> None:
    (tmp_path / "mine.toml").write_text('title = "my loop"\n')
    proc = _cli("list", str(tmp_path), cwd=tmp_path, fmu_dir=fmu_dir)
    assert proc.returncode == 0, proc.stderr
    assert "qube_pd_step" in proc.stdout and "mine" in proc.stdout and "my loop" in proc.stdout


def test_cli_info_describes_a_built_in_fmu_by_name(fmu_dir: Path, tmp_path: Path) -> None:
    proc = _cli("info", "QubeServo2", cwd=tmp_path, fmu_dir=fmu_dir)
    assert proc.returncode == 0, proc.stderr
    assert "contract: ok" in proc.stdout
    assert "v_m" in proc.stdout and "encoder_counts" in proc.stdout


def test_cli_help_shows_examples(fmu_dir: Path, tmp_path: Path) -> None:
    proc = _cli("--help", cwd=tmp_path, fmu_dir=fmu_dir)
    assert "examples:" in proc.stdout and "twodof run NAME --case CASE" in proc.stdout
    proc = _cli("run", "--help", cwd=tmp_path, fmu_dir=fmu_dir)
    assert "example:" in proc.stdout and "--format" in proc.stdout


def test_builtin_fmus_are_built_on_demand_and_rebuilt_when_stale(tmp_path: Path) -> None:
    from twodof.fmu.builder import ensure_fmu, is_current

    directory = tmp_path / "fmus"
    path = ensure_fmu("PDController", directory)
    assert is_current(path, "PDController")
    stamp = path.stat().st_mtime_ns
    assert ensure_fmu("PDController", directory).stat().st_mtime_ns == stamp  # kept
    path.write_bytes(b"not an FMU from these sources")
    assert not is_current(path, "PDController")
    assert is_current(ensure_fmu("PDController", directory), "PDController")  # rebuilt
