"""Sweeps: planning, identical tables on every executor, resume, failures, the CLI."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from twodof.app.sweep import parse_vary, plan_runs, run_sweep
from twodof.errors import ConfigError

ROOT = Path(__file__).resolve().parent.parent
PD_STEP = ROOT / "scenarios" / "qube_pd_step.toml"


# -- planning ----------------------------------------------------------------------------

def test_grids_and_lists_form_a_cartesian_product() -> None:
    runs = plan_runs([parse_vary("plant.m_d=0.04:0.06:3"),
                      parse_vary("plant.encoder_counts=1024,2048")])
    assert runs == [{"plant.m_d": m, "plant.encoder_counts": c}
                    for m in (0.04, 0.05, 0.06) for c in (1024, 2048)]
    assert isinstance(runs[0]["plant.encoder_counts"], int)  # Integer parameters stay int


def test_monte_carlo_draws_are_reproducible_and_respect_bounds() -> None:
    vary = [parse_vary("plant.m_d=uniform(0.04, 0.06)"),
            parse_vary("plant.r_d=normal(0.0248, 0.005, 0.02, 0.03)")]
    a, b = plan_runs(vary, samples=200, seed=7), plan_runs(vary, samples=200, seed=7)
    assert a == b and a != plan_runs(vary, samples=200, seed=8)
    m = np.array([r["plant.m_d"] for r in a])
    r = np.array([r["plant.r_d"] for r in a])
    assert ((m >= 0.04) & (m <= 0.06)).all() and ((r >= 0.02) & (r <= 0.03)).all()
    # 200 uniform draws: the mean is within 4 standard errors (0.02/sqrt(12*200)) of 0.05
    assert abs(m.mean() - 0.05) < 4 * 0.02 / math.sqrt(12 * 200)


@pytest.mark.parametrize("text, message", [
    ("plant.m_d", "NAME=SPEC"),
    ("plant.m_d=0.06:0.04:3", "lo < hi"),
    ("plant.m_d=uniform(1)", "uniform"),
    ("plant.m_d=normal(1, 0)", "std > 0"),
    ("plant.m_d=1,x", "not a number"),
])
def test_bad_specs_are_refused_in_one_line(text: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message) as info:
        parse_vary(text)
    assert "\n" not in str(info.value)


def test_mixing_grids_and_distributions_or_missing_samples_is_refused() -> None:
    with pytest.raises(ConfigError, match="mix of grids"):
        plan_runs([parse_vary("a.b=1,2"), parse_vary("a.c=uniform(0,1)")], samples=3)
    with pytest.raises(ConfigError, match="--samples"):
        plan_runs([parse_vary("a.c=uniform(0,1)")])


# -- execution ---------------------------------------------------------------------------

def test_batches_keep_order_and_size_for_the_workers() -> None:
    from twodof.app.sweep import MAX_BATCH, batches

    tasks = [{"run": i} for i in range(10_000)]
    split = batches(tasks, workers=2)
    assert [t for b in split for t in b] == tasks  # every run once, in order
    assert max(len(b) for b in split) == MAX_BATCH and len(split) >= 16
    small = batches(tasks[:10], workers=2)
    assert [len(b) for b in small] == [1] * 10  # few runs: one each, for the balance
    assert batches([], workers=2) == []


VARY = [parse_vary("plant.m_d=0.04:0.07:4")]


def _sweep(out: Path, fmu_dir: Path, **kw) -> pd.DataFrame:
    return run_sweep(PD_STEP, kw.pop("vary", VARY), case="pd", out_dir=out, fmu_dir=fmu_dir,
                     progress=False, **kw)


@pytest.mark.fmu
def test_single_process_pool_and_dask_give_identical_tables(fmu_dir: Path,
                                                            tmp_path: Path) -> None:
    from distributed import LocalCluster

    single = _sweep(tmp_path / "single", fmu_dir, workers=1)
    pool = _sweep(tmp_path / "pool", fmu_dir, workers=2)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        dask = _sweep(tmp_path / "dask", fmu_dir, scheduler=cluster.scheduler_address)
    assert (single.table["status"] == "completed").all()
    # every run is deterministic and planned in the client: the tables are equal exactly
    pd.testing.assert_frame_equal(single.table, pool.table)
    pd.testing.assert_frame_equal(single.table, dask.table)
    # the override reached the plant: every disc mass settles differently
    assert single.table["settling_time"].nunique() == len(single.table)
    on_disk = pd.read_parquet(tmp_path / "pool" / "sweep.parquet")
    pd.testing.assert_frame_equal(on_disk, pool.table)
    csv = pd.read_csv(tmp_path / "pool" / "sweep.csv")
    csv["error"] = csv["error"].astype(object).fillna("")  # CSV: empty string reads as NaN
    pd.testing.assert_frame_equal(csv, pool.table, check_dtype=False)


@pytest.mark.fmu
def test_a_sweep_on_fmi3_fmus_gives_the_fmi2_table(fmu_dir: Path, tmp_path: Path) -> None:
    """``fmi=3`` (``sweep --fmi 3``) runs every task on the FMI 3.0 FMUs: the same numbers."""
    two = _sweep(tmp_path / "two", fmu_dir, workers=2)
    three = _sweep(tmp_path / "three", fmu_dir, workers=2, fmi=3)
    pd.testing.assert_frame_equal(three.table, two.table, check_exact=True)
    assert (two.table["status"] == "completed").all()


@pytest.mark.fmu
def test_sweep_tables_carry_units_and_need_no_pyarrow(fmu_dir: Path, tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    pq = pytest.importorskip("pyarrow.parquet")
    with_parquet = _sweep(tmp_path / "parquet", fmu_dir, workers=1,
                          vary=[parse_vary("plant.m_d=0.04,0.06")])
    units = json.loads((tmp_path / "parquet" / "units.json").read_text())
    assert units["plant.m_d"] == "kg" and units["settling_time"] == "s"
    assert units["iae"] == "rad.s" and units["peak_effort"] == "V" and units["run"] is None
    schema = pq.read_schema(tmp_path / "parquet" / "sweep.parquet")
    assert schema.field("plant.m_d").metadata[b"unit"] == b"kg"
    # without the parquet extra: CSV and units only, no traceback
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    without = _sweep(tmp_path / "csv", fmu_dir, workers=1,
                     vary=[parse_vary("plant.m_d=0.04,0.06")])
    assert {p.name for p in without.files} == {"sweep.csv", "units.json"}
    assert not (tmp_path / "csv" / "sweep.parquet").exists()
    pd.testing.assert_frame_equal(without.table, with_parquet.table)


@pytest.mark.fmu
def test_a_scheduler_without_dask_says_which_extra_to_install(fmu_dir: Path, tmp_path: Path,
                                                              monkeypatch: pytest.MonkeyPatch
                                                              ) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "distributed" else real(name, *a))
    with pytest.raises(ConfigError, match=r"pip install 'twodof\[cluster\]'"):
        _sweep(tmp_path / "dask", fmu_dir, scheduler="tcp://127.0.0.1:1")


@pytest.mark.fmu
def test_an_interrupted_sweep_resumes_without_repeating_runs(fmu_dir: Path,
                                                             tmp_path: Path) -> None:
    seen: list[int] = []

    def stop_after_two(row: dict) -> None:
        seen.append(row["run"])
        if len(seen) == 2:
            raise KeyboardInterrupt

    out = tmp_path / "sweep"
    with pytest.raises(KeyboardInterrupt):
        _sweep(out, fmu_dir, workers=1, on_row=stop_after_two)
    # what finished is on disk: the log and the table
    assert len((out / "runs.jsonl").read_text().splitlines()) == 2
    assert len(pd.read_csv(out / "sweep.csv")) == 2
    later: list[int] = []
    resumed = _sweep(out, fmu_dir, workers=1, resume=True,
                     on_row=lambda row: later.append(row["run"]))
    assert resumed.skipped == 2 and sorted(later) == [2, 3]  # only the missing runs ran
    fresh = _sweep(tmp_path / "fresh", fmu_dir, workers=1)
    pd.testing.assert_frame_equal(resumed.table, fresh.table)
    # resuming with another plan is refused
    with pytest.raises(ConfigError, match="planned differently"):
        _sweep(out, fmu_dir, workers=1, resume=True, vary=[parse_vary("plant.m_d=0.1,0.2")])


@pytest.mark.fmu
def test_a_failing_run_is_recorded_and_the_rest_complete(fmu_dir: Path,
                                                         tmp_path: Path) -> None:
    from faulty_loop import faulty_scenario_file

    # run 1's fault injector fails its doStep 5 (an FMU failure no check can foresee)
    scenario = faulty_scenario_file(tmp_path, fmu_dir, "", metrics=True)
    result = run_sweep(scenario, [parse_vary("sensor.fail_at_step=-1,5,-1")],
                       out_dir=tmp_path / "out", fmu_dir=fmu_dir, progress=False, workers=1)
    assert list(result.table["status"]) == ["completed", "failed", "completed"]
    error = result.table.loc[1, "error"]
    assert "fmi2DoStep returned Fatal" in error and "injected failure at step 5" in error
    assert "\n" not in error
    assert result.failed == 1
    rows = [json.loads(line)
            for line in (tmp_path / "out" / "runs.jsonl").read_text().splitlines()]
    assert [r["status"] for r in rows] == ["completed", "failed", "completed"]


def test_a_varied_value_out_of_range_is_refused_before_any_run(fmu_dir: Path,
                                                               tmp_path: Path) -> None:
    """Every planned value is checked, not only the first run's: no failing rows to read."""
    with pytest.raises(ConfigError, match=r"--vary plant.encoder_counts = -1: parameter "
                       r"encoder_counts = -1 is outside its range \[0, inf\]"):
        _sweep(tmp_path, fmu_dir, workers=1,
               vary=[parse_vary("plant.encoder_counts=2048,-1,1024")])
    with pytest.raises(ConfigError, match=r"is a 32-bit fmi2Integer"):
        _sweep(tmp_path, fmu_dir, workers=1,
               vary=[parse_vary("plant.encoder_counts=2048,4294969344")])
    assert not (tmp_path / "runs.jsonl").exists()


def test_an_integer_grid_gives_integers() -> None:
    assert parse_vary("n=0:10:6").values == (0, 2, 4, 6, 8, 10)
    assert all(type(v) is int for v in parse_vary("n=0:10:6").values)
    assert parse_vary("n=1:4:3").values == (1.0, 2.5, 4.0)  # not integer spacing
    assert parse_vary("n=1.0:3:3").values == (1.0, 2.0, 3.0)  # written as a real


@pytest.mark.fmu
def test_cli_sweep_writes_table_and_plot_and_fails_in_one_line(fmu_dir: Path,
                                                               tmp_path: Path) -> None:
    env = {**os.environ, "TWODOF_FMU_DIR": str(fmu_dir)}
    base = [sys.executable, "-m", "twodof", "sweep", str(PD_STEP), "--case", "pd",
            "--quiet", "--workers", "1", "--out", str(tmp_path)]
    proc = subprocess.run([*base, "--vary", "plant.m_d=uniform(0.04,0.06)", "--samples", "3"],
                          capture_output=True, text=True, env=env, check=False)
    assert proc.returncode == 0, proc.stderr
    assert {p.name for p in tmp_path.iterdir()} >= {"sweep.csv", "sweep.parquet",
                                                    "runs.jsonl", "sweep_qube_pd_step.png"}
    assert "3 runs (0 resumed), 0 failed or diverged" in proc.stdout
    proc = subprocess.run([*base, "--vary", "plnt.m_d=1,2"], capture_output=True, text=True,
                          env=env, check=False)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1
    assert "did you mean 'plant'" in proc.stderr


def test_sweep_plots_for_one_parameter_two_parameters_and_monte_carlo(tmp_path: Path) -> None:
    from twodof.plotting.sweep_figures import plot_sweep

    grid = pd.DataFrame({"run": range(6), "a.x": [1.0, 1.0, 1.0, 2.0, 2.0, 2.0],
                         "a.y": [1.0, 2.0, 3.0] * 2,
                         "status": ["completed"] * 5 + ["failed"],
                         "error": [""] * 5 + ["boom"],
                         "metric": [0.1, 0.2, np.nan, 0.4, 0.5, np.nan]})
    paths = [
        plot_sweep(grid, ["a.x", "a.y"], "metric", tmp_path / "map.png", monte_carlo=False,
                   nominal={"a.x": 1.5}, pass_below=0.3),
        plot_sweep(grid.iloc[:3], ["a.y"], "metric", tmp_path / "line.png",
                   monte_carlo=False, nominal={"a.y": 2.0}),
        plot_sweep(grid, ["a.x"], "metric", tmp_path / "hist.png", monte_carlo=True),
    ]
    for path in paths:
        assert path.stat().st_size > 10_000  # a real PNG, not an empty figure
