"""Reliability: the bad-input corpus, fault injection, timeouts, reset, incremental results."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from faulty_loop import error_lines
from faulty_loop import faulty_loop as _faulty_loop
from faulty_loop import faulty_scenario_file as _scenario_file
from twodof.cosim.master import Component, Loop, Master
from twodof.cosim.pool import InstancePool
from twodof.errors import FMUCallError, RunTimeoutError

pytestmark = pytest.mark.fmu

#: the scenario files of the corpus (commands.toml, the command-line cases, is not one)
CORPUS = sorted(p for p in (Path(__file__).parent / "corpus").glob("*.toml")
                if p.name != "commands.toml")
H = 0.002


def _cli(*args: str, fmu_dir: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "TWODOF_FMU_DIR": str(fmu_dir)}
    return subprocess.run([sys.executable, "-m", "twodof", *args], capture_output=True,
                          text=True, env=env, check=False)


def _expectation(path: Path) -> tuple[int, str]:
    lines = path.read_text().splitlines()
    code = int(lines[0].removeprefix("# expect-exit:").strip())
    return code, lines[1].removeprefix("# expect-message:").strip()


def test_the_corpus_covers_every_kind_of_bad_input() -> None:
    names = {p.stem for p in CORPUS}
    assert names >= {
        "malformed_toml", "unknown_key", "unknown_top_key", "missing_fmu", "not_a_zip",
        "no_model_description", "zip_slip", "fmi1", "fmi3", "model_exchange_only",
        "unknown_variable", "wrong_causality", "type_mismatch", "period_not_multiple",
        "zero_step", "negative_step", "nan_step", "infinite_stop_time", "negative_stop_time",
        "nan_limit", "infinite_limit", "inverted_limits", "negative_resolution", "nan_gain",
        "infinite_gain", "int32_overflow", "huge_integer", "overflowing_stop_time",
        "subnormal_step", "role_number", "start_after_stop", "deep_nesting",
        "case_unknown_component", "algebraic_loop", "symlink_loop", "directory_as_fmu"}


@pytest.mark.parametrize("path", CORPUS, ids=lambda p: p.stem)
def test_corpus_case_gives_its_one_line_message(path: Path, fmu_dir: Path, bad_dir: Path,
                                               tmp_path: Path) -> None:
    code, message = _expectation(path)
    scenario = tmp_path / path.name
    scenario.write_text(path.read_text().replace("{FMUS}", str(fmu_dir))
                        .replace("{BAD}", str(bad_dir)))
    proc = _cli("run", str(scenario), "--out", str(tmp_path / "out"), fmu_dir=fmu_dir)
    assert proc.returncode == code, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert lines[0].startswith("twodof: error: ")
    assert re.search(message, lines[0]), lines[0]
    # the zip-slip FMU was refused before anything was extracted
    assert not (tmp_path / "escaped.txt").exists()


INPUT_ERRORS = [p for p in CORPUS if _expectation(p)[0] == 2]


#: what each command needs beside the scenario (a sweep varies a key every scenario has;
#: the base case is read and checked before any varied one)
_EXTRA = {"check": [], "export-ssp": ["-o", "{TMP}/x.ssp"],
          "sweep": ["--vary", "simulation.stop_time=0.1,0.2", "--workers", "1", "--out",
                    "{TMP}/sweep", "--quiet"]}


@pytest.mark.parametrize("command", list(_EXTRA))
@pytest.mark.parametrize("path", INPUT_ERRORS, ids=lambda p: p.stem)
def test_other_commands_give_the_same_line_for_bad_input(
        path: Path, command: str, fmu_dir: Path, bad_dir: Path, tmp_path: Path,
        capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    """``check``, ``export-ssp`` and ``sweep`` read a scenario as ``run`` does: one line."""
    from twodof.app.cli import main

    _, message = _expectation(path)
    scenario = tmp_path / path.name
    scenario.write_text(path.read_text().replace("{FMUS}", str(fmu_dir))
                        .replace("{BAD}", str(bad_dir)))
    monkeypatch.setenv("TWODOF_FMU_DIR", str(fmu_dir))
    extra = [a.replace("{TMP}", str(tmp_path)) for a in _EXTRA[command]]
    assert main([command, str(scenario), *extra]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("twodof: error: "), lines
    assert re.search(message, lines[0]), lines[0]
    assert not (tmp_path / "x.ssp").exists()
    assert not (tmp_path / "sweep" / "runs.jsonl").exists()  # nothing ran


def test_debug_shows_the_traceback(fmu_dir: Path, bad_dir: Path, tmp_path: Path) -> None:
    path = next(p for p in CORPUS if p.stem == "unknown_variable")
    scenario = tmp_path / path.name
    scenario.write_text(path.read_text().replace("{FMUS}", str(fmu_dir)))
    proc = _cli("--debug", "check", str(scenario), fmu_dir=fmu_dir)
    assert proc.returncode != 0 and "Traceback" in proc.stderr


# -- fault injection ---------------------------------------------------------------------

@pytest.mark.parametrize("n", [0, 1, 37])
def test_an_fmu_failing_at_step_n_leaves_exactly_the_steps_before_it(
        n: int, fmu_dir: Path, tmp_path: Path) -> None:
    path = _scenario_file(tmp_path, fmu_dir, f"fail_at_step = {n}")
    out = tmp_path / "out"
    proc = _cli("run", str(path), "--out", str(out), fmu_dir=fmu_dir)
    assert proc.returncode == 1
    lines = error_lines(proc.stderr)
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    line = lines[0]
    assert f"FMU 'sensor': fmi2DoStep returned Fatal at t = {n * H:.9g} s" in line
    assert f"injected failure at step {n}" in line  # the FMU's own last log line
    frame = pd.read_csv(out / "timeseries.csv")
    # rows t_0 … t_n: the initial point and the n steps before the failing one
    assert len(frame) == n + 1
    np.testing.assert_allclose(frame["time"], H * np.arange(n + 1), rtol=0, atol=1e-12)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["base.status"] == "failed"


def test_a_nan_output_is_an_error_naming_the_input_that_received_it(fmu_dir: Path) -> None:
    with pytest.raises(FMUCallError) as info:
        Master(_faulty_loop(fmu_dir, nan_at_step=10)).run()
    exc = info.value
    # pythonfmu 0.7 cannot return fmi2Error: the slave refuses the step with fmi2Discard,
    # changing nothing, and logs the reason, which the message quotes
    assert exc.component == "controller" and exc.status == "Discard"
    assert "input y = nan" in str(exc) and "is not finite" in str(exc)
    assert exc.time == pytest.approx(11 * H)  # the NaN left the sensor after step 10
    assert len(exc.results) == 12


def test_a_run_that_hangs_is_stopped_at_its_timeout(fmu_dir: Path, tmp_path: Path) -> None:
    # the clock starts before the FMUs are instantiated: 2 s leave that and the 20 steps
    # before the hang ample time on a loaded machine, and the 4 s hang is over it whatever
    path = _scenario_file(tmp_path, fmu_dir, "sleep_at_step = 20, sleep_seconds = 4.0")
    out = tmp_path / "out"
    proc = _cli("run", str(path), "--out", str(out), "--timeout", "2", fmu_dir=fmu_dir)
    assert proc.returncode == 1
    assert "timed out: still running after 2 s" in proc.stderr
    assert len(error_lines(proc.stderr)) == 1
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["base.status"] == "timeout"
    frame = pd.read_csv(out / "timeseries.csv")
    assert 20 <= len(frame) < 100  # the rows before the hang are kept
    # and in-process: the same stop, with the results attached to the error
    # the clock starts before the FMUs are instantiated: the timeout (3 s) leaves that and
    # the five steps before the hang (5 s) ample time even on a loaded machine
    with pytest.raises(RunTimeoutError) as info:
        Master(_faulty_loop(fmu_dir, sleep_at_step=5, sleep_seconds=5.0)).run(timeout=3.0)
    assert info.value.results is not None and len(info.value.results) >= 6


def test_a_sweep_records_a_timeout_and_goes_on(fmu_dir: Path, tmp_path: Path) -> None:
    from twodof.app.sweep import parse_vary, run_sweep

    # 2 s: ample for a whole run on a loaded machine, well below the 4 s hang of the second
    path = _scenario_file(tmp_path, fmu_dir, "sleep_seconds = 4.0")
    result = run_sweep(path, [parse_vary("sensor.sleep_at_step=-1,3")], workers=1,
                       out_dir=tmp_path / "sweep", fmu_dir=fmu_dir, progress=False,
                       timeout=2.0)
    assert result.table["status"].tolist() == ["completed", "timeout"]
    assert "timed out" in result.table["error"].iloc[1]


def test_reset_and_a_new_initialization_reproduce_a_fresh_run(fmu_dir: Path) -> None:
    loop = _faulty_loop(fmu_dir)
    fresh = Master(loop).run()
    pool = InstancePool()
    try:
        first = Master(loop, pool).run()
        other = Loop(**{**loop.__dict__, "components": [
            *loop.components[:2],
            Component("sensor", fmu_dir / "FaultInjector.fmu", "other", H,
                      {"nan_at_step": 5})]})
        with pytest.raises(FMUCallError):  # a failing run in between, on the same pool
            Master(other, pool).run()
        again = Master(loop, pool).run()
        assert pool.reused >= 4  # the plant and controller were reset, not rebuilt
    finally:
        pool.close()
    pd.testing.assert_frame_equal(first, fresh)
    pd.testing.assert_frame_equal(again, fresh)


def test_results_are_written_while_the_run_goes(fmu_dir: Path) -> None:
    blocks: list[int] = []
    frame = Master(_faulty_loop(fmu_dir)).run(sink=lambda t, rows: blocks.append(len(t)),
                                             sink_every=25)
    assert sum(blocks) == len(frame) and blocks[:-1] == [25] * (len(blocks) - 1)
    blocks.clear()
    with pytest.raises(FMUCallError) as info:
        Master(_faulty_loop(fmu_dir, fail_at_step=60)).run(
            sink=lambda t, rows: blocks.append(len(t)), sink_every=25)
    assert sum(blocks) == len(info.value.results) == 61  # every good row reached the sink
