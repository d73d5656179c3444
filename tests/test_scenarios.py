"""Tier 5: every scenario file runs; the CLI writes results and fails in one line."""

from __future__ import annotations

import contextlib
import json
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from log_capture import twodof_warnings
from twodof.cosim.loop_model import FMUReference
from twodof.scenario.loading import Case, load_scenario
from twodof.scenario.runner import run_scenario

pytestmark = pytest.mark.fmu

ROOT = Path(__file__).resolve().parent.parent
SCENARIO_FILES = sorted((ROOT / "scenarios").glob("*.toml"))
METRICS = {
    "step": ("settling_time", "rise_time", "overshoot", "peak_error", "rms_error", "iae",
             "peak_effort"),
    "tracking": ("max_abs_error", "peak_error", "rms_error", "iae", "peak_effort",
                 "final_error"),
    "frequency_response": ("frequency[1]", "gain[1]", "phase_deg[1]"),
}


def _cli(*args: str, cwd: Path, fmu_dir: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "TWODOF_FMU_DIR": str(fmu_dir)}
    return subprocess.run([sys.executable, "-m", "twodof.app.cli", *args], capture_output=True,
                          text=True, cwd=cwd, env=env, check=False)


def test_there_are_scenarios() -> None:
    assert SCENARIO_FILES


@pytest.mark.parametrize("path", SCENARIO_FILES, ids=lambda p: p.stem)
def test_every_scenario_runs(path: Path, fmu_dir: Path, scenario_run) -> None:
    scenario = load_scenario(path, fmu_dir)
    result, _ = scenario_run(path.stem)
    assert {f.name for f in result.files} >= {"timeseries.csv", "metrics.json"}
    for case in scenario.cases:
        frame = result.frames[case.name]
        assert np.isfinite(frame.drop(columns="time").to_numpy()).all()
        status = result.metric_values[f"{case.name}.status"]
        assert status in ("completed", "diverged")
        if status == "diverged":  # stopped at its bound: only whole-run figures
            assert result.metric_values[f"{case.name}.diverged_at"] == frame["time"].iloc[-1]
        elif case.metrics is not None:
            for metric in METRICS[case.metrics.kind]:
                assert f"{case.name}.{metric}" in result.metric_values


@pytest.mark.parametrize("path", SCENARIO_FILES, ids=lambda p: p.stem)
def test_every_scenario_gives_the_same_bits_on_fmi3_fmus(path: Path, fmu_dir: Path,
                                                         scenario_run, tmp_path: Path) -> None:
    """Every built-in FMU as FMI 3.0 (``--fmi 3``): every sample and every metric as FMI 2.0.

    Both versions are one C layer (native FMUs) or one slave core (pythonfmu) over the same
    equations, and the master steps them alike, so the comparison is exact: no tolerance.
    """
    two, _ = scenario_run(path.stem)
    scenario = load_scenario(path, fmu_dir, fmi=3)
    three = run_scenario(scenario, tmp_path)
    refs = [ref for case in scenario.cases for ref in _builtin_refs(case)]
    assert refs and all(ref.fmi == 3 for ref in refs)
    assert sorted(three.frames) == sorted(two.frames)
    for case, frame in two.frames.items():
        pd.testing.assert_frame_equal(three.frames[case], frame, check_exact=True)
    assert json.dumps(three.metric_values, sort_keys=True, default=str) == json.dumps(
        two.metric_values, sort_keys=True, default=str)


def _builtin_refs(case: Case) -> list[FMUReference]:
    """Return a case's built-in FMU references (third-party ones keep their own FMI version)."""
    return [c.fmu for c in case.loop.components if isinstance(c.fmu, FMUReference)
            and not c.fmu.name.startswith("thirdparty:")]


#: Where a paper prints a value: a table, a figure, a section or an equation.
_SOURCE = re.compile(r"#.*\b(Table [IVX\d]+|Figs?\. \d+|Sec\. [IVX]+|eq\. \(\d+\))")
_PAPER_TABLE = re.compile(r"\[(cases\.[^\]]+\.)?paper\]")


@pytest.mark.parametrize("path", SCENARIO_FILES, ids=lambda p: p.stem)
def test_every_printed_value_names_where_the_paper_prints_it(path: Path) -> None:
    """Each ``[paper]`` value has a comment, on its line or its table's, naming its source."""
    text = path.read_text(encoding="utf-8")
    assert not re.search(r"^\s*paper\s*[=.]", text, re.MULTILINE), "use a [paper] table"
    cited = in_paper = False
    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith("["):
            in_paper = _PAPER_TABLE.match(stripped) is not None
            cited = bool(_SOURCE.search(line))
        elif in_paper and "=" in stripped and not stripped.startswith("#"):
            assert cited or _SOURCE.search(line), f"{path.name}: {line!r} cites no source"


def _printed(name: str, metric: str) -> dict[str, float]:
    """Case → the ``[paper]`` value of ``metric`` in ``scenarios/<name>.toml``."""
    data = tomllib.loads((ROOT / "scenarios" / f"{name}.toml").read_text(encoding="utf-8"))
    return {case: table["paper"][metric] for case, table in data.get("cases", {}).items()
            if metric in table.get("paper", {})}


def test_table2_settling_times_stand_alike_in_every_qube_scenario() -> None:
    """Table II's T_s is typed into each scenario of its loop: none may differ from it."""
    table2 = _printed("qube_table2", "settling_time")
    assert sorted(table2) == ["cnf", "pd", "pd_retuned"]
    for path in SCENARIO_FILES:
        if path.stem.startswith("qube_"):
            printed = _printed(path.stem, "settling_time")
            assert printed, f"{path.stem}: Table II prints the settling time of its loops"
            assert set(printed.values()) <= set(table2.values()), (path.stem, printed)


def test_qube_pd_step_meets_the_issue_settings(fmu_dir: Path, tmp_path: Path) -> None:
    scenario = load_scenario(ROOT / "scenarios/qube_pd_step.toml", fmu_dir)
    result = run_scenario(scenario, tmp_path)
    assert [c.name for c in scenario.cases] == ["pd", "pd_retuned"]
    q = 2 * np.pi / 2048
    m = result.metric_values
    for name, frame in result.frames.items():
        assert frame["r"].iloc[-1] == 2.0
        assert (frame["plant.v_applied"].abs() <= 15.0).all()
        counts = frame["plant.theta"] / q
        np.testing.assert_allclose(counts, np.round(counts), atol=1e-9)  # whole counts
        # both PDs settle on the 2 rad target within the 0.6 s window
        assert m[f"{name}.settling_time"] < 0.5
        assert abs(m[f"{name}.final_error"]) <= q
    # the retuned PD (higher Kp) is faster and uses the full +-15 V
    assert m["pd_retuned.settling_time"] < m["pd.settling_time"]
    assert m["pd_retuned.peak_effort"] == 15.0
    assert m["pd.peak_effort"] == pytest.approx(12.2)  # Kp * 2 rad, unsaturated


def test_cli_run_writes_csv_json_and_plot(fmu_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    proc = _cli("run", str(ROOT / "scenarios/qube_pd_step.toml"), "--out", str(out),
                cwd=tmp_path, fmu_dir=fmu_dir)
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    units = metrics.pop("units")
    assert set(metrics) >= {f"pd.{m}" for m in METRICS["step"]}
    assert all(isinstance(v, float) for k, v in metrics.items() if not k.endswith(".status"))
    assert metrics["pd.status"] == "completed"
    # every signal and every metric has its unit; metrics in the units of their signals
    assert units["signals"] == {"time": "s", "r": "rad", "controller.u": "V",
                                "plant.theta": "rad", "plant.v_applied": "V"}
    # (a printed value <case>.<metric>.paper is in the unit of its metric)
    printed = {k for k in metrics if k.endswith(".paper")}
    assert printed == {"pd.settling_time.paper", "pd_retuned.settling_time.paper"}
    assert set(units["metrics"]) == {k for k in metrics if not k.endswith(".status")} - printed
    assert [units["metrics"][f"pd.{m}"] for m in ("settling_time", "overshoot", "peak_error",
                                                  "iae", "peak_effort")] == \
        ["s", "1", "rad", "rad.s", "V"]
    series = pd.read_csv(out / "timeseries.csv")
    assert list(series["case"].unique()) == ["pd", "pd_retuned"]
    assert {"time", "r", "plant.theta", "controller.u", "plant.v_applied"} <= set(series)
    png = (out / "qube_pd_step.png").read_bytes()
    assert png.startswith(b"\x89PNG")


def test_cli_list_prints_one_line_per_scenario(fmu_dir: Path) -> None:
    # the shipped scenarios are this directory's: listed once, under a heading
    proc = _cli("list", str(ROOT / "scenarios"), cwd=ROOT, fmu_dir=fmu_dir)
    assert proc.returncode == 0, proc.stderr
    studies, heading, *lines = proc.stdout.strip().splitlines()
    assert studies.startswith("studies: arm, belt, qube ")  # named, not loaded
    assert heading.startswith("shipped (")
    assert len(lines) == len(SCENARIO_FILES)
    assert lines[0].split()[0] == SCENARIO_FILES[0].stem


def test_cli_check_accepts_the_scenario(fmu_dir: Path) -> None:
    proc = _cli("check", str(ROOT / "scenarios/qube_pd_step.toml"), cwd=ROOT, fmu_dir=fmu_dir)
    assert proc.returncode == 0, proc.stderr
    assert "qube_pd_step.pd: ok" in proc.stdout


_BASE = (ROOT / "scenarios/qube_pd_step.toml").read_text()


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        ('to = "plant.v_m"', 'to = "plant.vm"',
         "bad.toml: connections[2].to = 'plant.vm': FMU 'plant' (QubeServo2.fmu) has no "
         "variable 'vm'; did you mean 'v_m'?"),
        ('fmu = "QubeServo2"', 'fmu = "QubeServo3"',
         "bad.toml: fmus.plant.fmu = 'QubeServo3': unknown built-in FMU"),
        ('fmu = "QubeServo2"', 'fmu = "missing/Plant.fmu"',
         "bad.toml: fmus.plant.fmu = 'missing/Plant.fmu': no such FMU file"),
        ("period = 0.002\nparameters = { Kp", "period = 0.003\nparameters = { Kp",
         "bad.toml: fmus.controller.period = 0.003: period is not an integer multiple of "
         "the base step 0.002 s"),
        ("stop_time = 0.6", "stop_tme = 0.6",
         "bad.toml: simulation.stop_tme: unknown key; did you mean 'stop_time'?"),
        ("amplitude = 2.0", "amplitude = nan",
         "bad.toml: sources.r: amplitude must be finite"),
        ("[simulation]", "[simulation", "bad.toml: invalid TOML"),
    ],
)
def test_bad_scenarios_fail_in_one_line_without_traceback(
        fmu_dir: Path, tmp_path: Path, old: str, new: str, expected: str) -> None:
    assert old in _BASE
    (tmp_path / "bad.toml").write_text(_BASE.replace(old, new, 1))
    proc = _cli("run", "bad.toml", "--out", "out", cwd=tmp_path, fmu_dir=fmu_dir)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("twodof: error: ")
    assert expected in lines[0], lines[0]
    assert not (tmp_path / "out").exists()  # nothing ran, nothing half-written


def test_debug_flag_shows_the_traceback(fmu_dir: Path, tmp_path: Path) -> None:
    (tmp_path / "bad.toml").write_text(_BASE.replace('to = "plant.v_m"', 'to = "plant.vm"'))
    proc = _cli("--debug", "run", "bad.toml", cwd=tmp_path, fmu_dir=fmu_dir)
    assert proc.returncode != 0
    assert "Traceback" in proc.stderr


def test_cli_build_writes_every_fmu(fmu_dir: Path, tmp_path: Path) -> None:
    from fmpy.validation import validate_fmu

    from twodof.fmu.builder import BUILTIN_FMUS

    # the pythonfmu FMUs compiled again (no compiler needed): the same bytes as the session's
    proc = _cli("build", "--dest", str(tmp_path / "built"), "--backend", "python",
                cwd=tmp_path, fmu_dir=fmu_dir)
    assert proc.returncode == 0, proc.stderr
    for name in BUILTIN_FMUS:
        path = tmp_path / "built" / f"{name}.fmu"
        assert validate_fmu(str(path)) == []
        assert path.read_bytes() == (fmu_dir / f"{name}.fmu").read_bytes()
    assert proc.stdout.count(", built)") == len(BUILTIN_FMUS)
    assert proc.stderr == ""  # progress lines are for a terminal, not for a pipe
    # a second build keeps what is current
    again = _cli("build", "--dest", str(tmp_path / "built"), "--backend", "python",
                 cwd=tmp_path, fmu_dir=fmu_dir)
    assert again.stdout.count(", kept)") == len(BUILTIN_FMUS)


def test_cli_build_shows_progress_on_a_terminal(fmu_dir: Path, tmp_path: Path) -> None:
    import pty

    from twodof.fmu.builder import BUILTIN_FMUS

    leader, follower = pty.openpty()  # stderr a terminal, as a person at a shell has it
    env = {**os.environ, "TWODOF_FMU_DIR": str(fmu_dir)}
    with os.fdopen(leader, "rb", buffering=0) as screen:
        proc = subprocess.run([sys.executable, "-m", "twodof", "build", "--dest",
                               str(tmp_path / "b"), "--backend", "python"], stdout=subprocess.PIPE,
                              stderr=follower, env=env, cwd=tmp_path, check=False, timeout=600)
        os.close(follower)
        shown = b""
        with contextlib.suppress(OSError):  # the terminal closes with the last reader
            while chunk := screen.read(65536):
                shown += chunk
    assert proc.returncode == 0
    lines = [line for line in shown.decode().splitlines() if line.startswith("twodof: [")]
    assert len(lines) == len(BUILTIN_FMUS)
    assert lines[-1].startswith(f"twodof: [{len(BUILTIN_FMUS)}/{len(BUILTIN_FMUS)}] ")


def test_cli_build_refuses_an_unknown_platform_in_one_line(fmu_dir: Path,
                                                           tmp_path: Path) -> None:
    proc = _cli("build", "--dest", str(tmp_path), "--platforms", "linux64,amiga",
                cwd=tmp_path, fmu_dir=fmu_dir)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "twodof: error: --platforms = 'linux64,amiga': unknown platform amiga: give host, "
        "all or some of linux64, win64, darwin64"]


def test_parameters_that_override_a_design_are_warned_once_and_win(fmu_dir: Path,
                                                                    tmp_path: Path) -> None:
    # a case that brings its own design but inherits the base table's explicit Kp
    text = (ROOT / "scenarios" / "qube_pd_step.toml").read_text()
    path = tmp_path / "override.toml"
    path.write_text(text + '''
[cases.designed.fmus.controller]
parameters = { Kp = 1.5 }

[cases.designed.fmus.controller.design]
name = "pd_model"
a0 = 0.0
a1 = -10.0
b = 20.0
omega_n = 30.0
zeta = 0.8
omega_f = 300.0
''')

    from twodof.scenario.loading import load_scenario
    from twodof.scenario.resolve import resolve_scenario
    from twodof.studies.catalog import apply_design

    with twodof_warnings() as messages:
        loaded = load_scenario(path, fmu_dir)  # loading computes no design: no warning yet
        assert not [m for m in messages if "override" in m]
        first = resolve_scenario(loaded)
        resolve_scenario(load_scenario(path, fmu_dir))  # again: no second warning
    designed = apply_design("pd_model", {"a0": 0.0, "a1": -10.0, "b": 20.0, "omega_n": 30.0,
                                         "zeta": 0.8, "omega_f": 300.0})
    case = next(c for c in first.cases if c.name == "designed")
    controller = next(c for c in case.loop.components if c.name == "controller")
    assert controller.parameters["Kp"] == 1.5  # the explicit value wins
    assert controller.parameters["Kd"] == 0.25  # inherited from the base table: wins too
    assert controller.parameters["b"] == designed["b"]  # the rest is the design's
    warnings = [m for m in messages if "override" in m]
    assert len(warnings) == 1  # once per process, not per load
    assert warnings[0].startswith("fmus.controller: parameters override what design "
                                  f"'pd_model' computes: Kp = 1.5 (design: {designed['Kp']!r}), "
                                  f"Kd = 0.25 (design: {designed['Kd']!r}), omega_f = 100.0")
