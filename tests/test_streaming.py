"""Streamed cases: rows to disk block by block, metrics from disk, the same files as kept runs.

``run_scenario(..., stream_bytes=0)`` streams every case (the default streams only cases
whose record exceeds ``twodof.results.streaming.STREAM_BYTES``). The files must be the same as a
kept
run's: ``timeseries.csv`` byte for byte, ``metrics.json`` value for value (the step metrics
are computed in blocks of 2^20 samples, one block here, so equal exactly; tracking and
frequency metrics read their columns back), ``timeseries.parquet`` table for table.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from faulty_loop import faulty_scenario_file
from twodof.errors import FMUCallError
from twodof.results import streaming
from twodof.results.streaming import FileColumn
from twodof.scenario.loading import load_scenario
from twodof.scenario.runner import run_scenario

ROOT = Path(__file__).resolve().parent.parent

pytestmark = pytest.mark.fmu


@pytest.mark.parametrize("name", ["qube_pd_step", "arm_fig5", "belt_fig14"])
def test_a_streamed_scenario_writes_the_same_files(name: str, fmu_dir: Path,
                                                   tmp_path: Path) -> None:
    # qube_pd_step: step metrics in blocks; arm_fig5: tracking metrics and diverging cases
    scenario = load_scenario(ROOT / "scenarios" / f"{name}.toml", fmu_dir)
    kept = run_scenario(scenario, tmp_path / "kept")
    streamed = run_scenario(scenario, tmp_path / "streamed", stream_bytes=0)
    a, b = tmp_path / "kept", tmp_path / "streamed"
    assert (a / "timeseries.csv").read_bytes() == (b / "timeseries.csv").read_bytes()
    assert json.loads((a / "metrics.json").read_text()) == \
        json.loads((b / "metrics.json").read_text())
    pd.testing.assert_frame_equal(pd.read_parquet(a / "timeseries.parquet"),
                                  pd.read_parquet(b / "timeseries.parquet"))
    assert sorted(p.name for p in b.iterdir()) == sorted(p.name for p in a.iterdir())
    assert kept.metric_values == streamed.metric_values
    for case, frame in streamed.frames.items():  # every k-th row of the kept run, and the last
        full = kept.frames[case]
        k = frame.attrs["thinned"]
        assert k == -(-len(full) // streaming.PLOT_ROWS)  # 1 below 20 000 rows
        rows = sorted({*range(0, len(full), k), len(full) - 1})
        assert frame.equals(full.iloc[rows].reset_index(drop=True))


def test_a_streamed_frame_keeps_every_kth_row_and_the_last(fmu_dir: Path, tmp_path: Path,
                                                           monkeypatch: pytest.MonkeyPatch
                                                           ) -> None:
    monkeypatch.setattr(streaming, "PLOT_ROWS", 40)
    scenario = load_scenario(ROOT / "scenarios" / "qube_pd_step.toml", fmu_dir)
    kept = run_scenario(scenario, tmp_path / "kept")
    streamed = run_scenario(scenario, tmp_path / "streamed", stream_bytes=0)
    for case, full in kept.frames.items():
        thin = streamed.frames[case]
        k = thin.attrs["thinned"]
        assert k == 8 and len(full) == 301  # ceil(301 / 40)
        rows = [*range(0, len(full), k), len(full) - 1]
        pd.testing.assert_frame_equal(thin, full.iloc[rows].reset_index(drop=True),
                                      check_like=False)
    assert json.loads((tmp_path / "kept" / "metrics.json").read_text()) == \
        json.loads((tmp_path / "streamed" / "metrics.json").read_text())  # from disk, whole


def test_a_streamed_case_that_fails_keeps_its_rows_and_removes_its_column_files(
        fmu_dir: Path, tmp_path: Path) -> None:
    path = faulty_scenario_file(tmp_path, fmu_dir, "fail_at_step = 600", stop=2.0,
                                metrics=True)
    out = tmp_path / "out"
    with pytest.raises(FMUCallError):
        run_scenario(load_scenario(path, fmu_dir), out, stream_bytes=0)
    frame = pd.read_csv(out / "timeseries.csv")
    assert len(frame) == 601 and frame["time"].iloc[-1] == pytest.approx(1.2)
    assert json.loads((out / "metrics.json").read_text())["base.status"] == "failed"
    assert not list(out.glob(".stream_*"))  # the column files are gone


def test_file_columns_read_slices_and_single_values(tmp_path: Path) -> None:
    values = np.arange(10, dtype=np.float64) * 0.5
    path = tmp_path / "c.f64"
    path.write_bytes(values.tobytes())
    column = FileColumn(path, 10)
    assert len(column) == 10 and column[3] == 1.5 and column[-1] == 4.5
    assert np.array_equal(column[2:7], values[2:7]) and np.array_equal(column[:], values)
    with pytest.raises(IndexError):
        column[10]
    with pytest.raises(IndexError):
        column[::2]
