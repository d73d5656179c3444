"""Native (C99) CNFController and FaultInjector: valid, equal to the pythonfmu FMUs, same faults.

The native FMUs are built once per module into a temporary directory (never into ``fmu_dir``,
whose FMUs are the pythonfmu ones). Native QubeServo2 and PDController are built too, so that
every case of the paper scenarios also runs as an all-native loop. Equality: every recorded
signal, plus every local of each replaced component, agrees to 1e-12 of its range (at least
1), and the encoder angle count for count. Faults: the behaviours of tests/test_reliability.py
with the native FaultInjector, which fails with fmi2Error where pythonfmu returns fmi2Fatal,
with the same log line.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import subprocess
import sys
import time
import tomllib
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import fmpy
import numpy as np
import pandas as pd
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

import native_harness as harness
from faulty_loop import error_lines, faulty_scenario_file
from faulty_loop import faulty_loop as _faulty_loop
from twodof.cosim.master import Loop, Master
from twodof.cosim.pool import InstancePool
from twodof.errors import FMUCallError, RunTimeoutError
from twodof.fmu.native_builder import native_interface
from twodof.scenario.loading import Scenario, load_scenario
from twodof.scenario.resolve import resolve_scenario

pytestmark = pytest.mark.fmu

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
MINE = ("CNFController", "FaultInjector")
#: built as well, for the all-native loops
COMPANIONS = ("QubeServo2", "PDController")
NATIVE = (*MINE, *COMPANIONS)
TOLERANCE = 1e-12
H = 0.002
CNF_SIGNALS = ("u", "omega_hat", "r_f", "rho", "alpha0", "u_x", "u_ff", "u_n")

#: pythonfmu instances that returned fmi2Fatal: FMI 2.0 allows no further call (pythonfmu 0.7
#: may crash in fmi2FreeInstance then), so they are kept alive, with their callbacks, and
#: never freed
_FATAL: list[Any] = []


@pytest.fixture(scope="module")
def native_dir(fmu_dir: Path) -> Path:
    """Give the directory of the session's native FMUs of :data:`NATIVE` (all three platforms).

    The session builds every native FMU once (``conftest.fmu_dir``); these tests read them.
    """
    return fmu_dir / "native"


# -- a small fmpy harness with a logger -------------------------------------------------------


class Slave(harness.Slave):
    """The shared harness, with FMI statuses per call and the last error as the reason."""

    def status(self, function: str, *args: Any) -> int:
        """Call ``fmu.<function>(*args)``; return its FMI status (fmpy raises on error)."""
        try:
            getattr(self.fmu, function)(*args)
        except FMICallException as exc:
            if exc.status == 4:
                _FATAL.append(self)
            return exc.status
        return 0

    def error(self) -> str:
        """Return the last message logged with status fmi2Error (the FMU's own reason)."""
        errors = [text for status, text in self.messages if status == 3]
        assert errors, self.messages
        return errors[-1]

    def close(self) -> None:
        if self not in _FATAL:
            self.fmu.freeInstance()


# -- 1. validity ----------------------------------------------------------------------------


@pytest.mark.parametrize("name", MINE)
def test_fmpy_validate_reports_no_problems(native_dir: Path, name: str) -> None:
    path = native_dir / f"{name}.fmu"
    assert validate_fmu(str(path)) == []
    out = subprocess.run([sys.executable, "-m", "fmpy", "validate", str(path)],
                         capture_output=True, text=True, check=False)
    assert out.returncode == 0 and "No problems found" in out.stdout, out.stdout + out.stderr


def test_fault_injector_signals_declare_no_unit(native_dir: Path) -> None:
    md = fmpy.read_model_description(str(native_dir / "FaultInjector.fmu"))
    units = {v.name: v.unit or (v.declaredType.unit if v.declaredType else None)
             for v in md.modelVariables}
    assert units["u"] is None and units["y"] is None


# -- 2. equality with the pythonfmu FMUs under the master -------------------------------------

EQUALITY_SCENARIOS = ("qube_fig3", "qube_fig5", "qube_table2", "thirdparty_mass_damper")


def _controller_fmu(data: dict[str, Any], case: str) -> str:
    case_fmus = data["cases"][case].get("fmus", {})
    return str(case_fmus.get("controller", {}).get("fmu", data["fmus"]["controller"]["fmu"]))


def _equality_params() -> Iterator[Any]:
    """Yield (scenario, case, variant) of every case.

    Variant 'cnf' replaces the CNFController only, 'all' every FMU that has a native version
    (a PD case has no 'cnf' variant).
    """
    for scenario in EQUALITY_SCENARIOS:
        data = tomllib.loads((SCENARIOS / f"{scenario}.toml").read_text())
        for case in data["cases"]:
            variants = ("cnf", "all") if _controller_fmu(data, case) == "CNFController" \
                else ("all",)
            for variant in variants:
                yield pytest.param(scenario, case, variant, id=f"{scenario}-{case}-{variant}")


@pytest.fixture(scope="module")
def scenarios() -> dict[str, Scenario]:
    """Scenarios loaded so far in this module (each is loaded once, see :func:`_scenario`)."""
    return {}


def _scenario(scenarios: dict[str, Scenario], name: str, fmu_dir: Path) -> Scenario:
    if name not in scenarios:
        scenarios[name] = resolve_scenario(load_scenario(SCENARIOS / f"{name}.toml", fmu_dir))
    return scenarios[name]


def _locals(name: str) -> list[str]:
    """Name the Real locals of a native component (exact values of quantized outputs too)."""
    return [v.name for v in native_interface(name).variables()
            if v.causality == "local" and v.type == "Real"]


def _native(loop: Loop, native_dir: Path, names: tuple[str, ...]) -> Loop:
    """Return the loop with the FMUs named ``names`` replaced by the native ones."""
    comps = [dataclasses.replace(c, fmu=native_dir / Path(c.fmu).name)
             if Path(c.fmu).stem in names else c for c in loop.components]
    return dataclasses.replace(loop, components=comps)


def _with_locals(loop: Loop, names: tuple[str, ...]) -> Loop:
    """Return the loop recording every local of the components named ``names`` as well."""
    extra = [f"{c.name}.{local}" for c in loop.components if Path(c.fmu).stem in names
             for local in _locals(Path(c.fmu).stem)]
    return dataclasses.replace(loop, record=(*loop.record,
                                             *[e for e in extra if e not in loop.record]))


def _quantized(loop: Loop) -> dict[str, float]:
    """Column → quantization step of every quantized output of a native-capable component."""
    steps = {}
    for comp in loop.components:
        stem = Path(comp.fmu).stem
        if stem not in NATIVE:
            continue
        itf = native_interface(stem)
        for out in itf.outputs:
            if not out.resolution:
                continue
            default = next(p.start for p in itf.parameters if p.name == out.resolution)
            value = float(comp.parameters.get(out.resolution, default))
            step = (2 * math.pi / value if value else 0.0) if out.per_revolution else value
            if step:
                steps[f"{comp.name}.{comp.ports.get(out.name, out.name)}"] = step
    return steps


def relative_differences(python: pd.DataFrame, native: pd.DataFrame) -> dict[str, float]:
    """Column → max |Δ| / max(1, range of the python signal); NaN must sit at the same rows."""
    assert list(python.columns) == list(native.columns) and len(python) == len(native)
    out = {}
    for col in python.columns:
        a, b = python[col].to_numpy(), native[col].to_numpy()
        assert np.array_equal(np.isnan(a), np.isnan(b)), col
        good = ~np.isnan(a)
        if not good.any():
            out[col] = 0.0
            continue
        span = max(1.0, float(np.ptp(a[good])))
        out[col] = float(np.max(np.abs(a[good] - b[good]))) / span
    return out


def assert_equal_runs(python: pd.DataFrame, native: pd.DataFrame, quantized: dict[str, float],
                      label: str) -> None:
    for col, delta in relative_differences(python, native).items():
        assert delta <= TOLERANCE, f"{label}: {col} differs by {delta:.3g} of its range"
    for col, step in quantized.items():
        counts = python[col].to_numpy() / step
        assert np.allclose(counts, np.round(counts), rtol=0, atol=1e-9), col  # on the grid
        assert np.array_equal(np.round(counts), np.round(native[col].to_numpy() / step)), col


@pytest.mark.parametrize(("scenario", "case", "variant"), list(_equality_params()))
def test_native_loop_equals_the_pythonfmu_loop(request: pytest.FixtureRequest, fmu_dir: Path,
                                               native_dir: Path, scenarios: dict[str, Scenario],
                                               scenario: str, case: str, variant: str) -> None:
    if scenario.startswith("thirdparty"):
        request.getfixturevalue("thirdparty")  # the pinned plant FMU next to the built ones
    names = ("CNFController",) if variant == "cnf" else NATIVE
    loop = _with_locals(_scenario(scenarios, scenario, fmu_dir).case(case).loop, names)
    python = Master(loop).run()
    native = Master(_native(loop, native_dir, names)).run()
    assert len(python) == round(loop.stop_time / loop.step) + 1
    assert_equal_runs(python, native, _quantized(loop), f"{scenario}/{case}/{variant}")
    if case.startswith("cnf"):  # the nonlinear part acts
        assert native["controller.rho"].min() < -0.1


# -- 3. equality of the CNF law, sample by sample, off the scenarios' beaten track -----------


def _cnf_script(seed: int, n: int = 600) -> list[tuple[float, float, float]]:
    """Return (r, y, h) per step.

    Step commands (some repeated, one equal to y), a wandering angle, and step sizes that
    change, down to |F h| < 1e-5 (the series branch of gamma1).
    """
    rng = np.random.default_rng(seed)
    steps = (0.002, 0.001, 0.0005, 1e-7, 3e-8, 0.002, 0.004)
    r, y, script = 0.0, 0.0, []
    for k in range(n):
        y += float(rng.normal(0.0, 0.05))
        if k % 40 == 0:
            r = float(rng.choice([r, -1.5, 0.3, 2.0, 6.0]))
        if k == 200:
            r = y  # a new command with zero error: alpha0 falls back to 1
        script.append((r, y, float(steps[int(rng.integers(len(steps)))])))
    return script


def _cnf_trace(path: Path, tmp: Path, name: str, script: list[tuple[float, float, float]],
               **parameters: float) -> np.ndarray:
    slave = Slave(path, tmp, name, **parameters)
    rows, t = [slave.get(*CNF_SIGNALS)], 0.0
    for r, y, h in script:
        slave.set(r=r, y=y)
        slave.fmu.doStep(t, h)
        t += h
        rows.append(slave.get(*CNF_SIGNALS))
    slave.close()
    return np.array(rows)


CNF_VARIANTS = {
    "design": {},
    "linear": {"beta": 0.0},
    "narrow_limits": {"u_min": -1.0, "u_max": 2.0, "alpha": 0.5, "beta": 0.9},
    "no_zero": {"filter.Tz": 0.0, "Rd[2]": 3.0, "observer.F": -1e-12},
}


@pytest.mark.parametrize("variant", list(CNF_VARIANTS))
def test_cnf_law_equals_python_under_changing_steps_and_commands(
        fmu_dir: Path, native_dir: Path, tmp_path: Path, variant: str) -> None:
    script = _cnf_script(seed=len(variant))
    params = CNF_VARIANTS[variant]
    python = _cnf_trace(fmu_dir / "CNFController.fmu", tmp_path, "py", script, **params)
    native = _cnf_trace(native_dir / "CNFController.fmu", tmp_path, "c", script, **params)
    frames = [pd.DataFrame(x, columns=list(CNF_SIGNALS)) for x in (python, native)]
    assert_equal_runs(*frames, {}, variant)
    assert len(set(python[:, 4])) > 3  # alpha0 was renewed at several commands


# -- 4. errors: fmi2Error with the Python text ------------------------------------------------


BAD_PARAMETERS = [
    ("CNFController", {"beta": -0.5}),
    ("CNFController", {"observer.F": 0.0}),
    ("CNFController", {"filter.Tp": 0.0}),
    ("CNFController", {"K[1]": float("nan")}),
    ("CNFController", {"u_max": float("inf")}),
    ("CNFController", {"u_min": 5.0, "u_max": -5.0}),      # the model's own check
    ("CNFController", {"u_min": 2.5e-07, "u_max": 1e-07}),
    ("FaultInjector", {"fail_at_step": -2}),
    ("FaultInjector", {"sleep_seconds": -1.0}),
    ("FaultInjector", {"sleep_seconds": float("inf")}),
]


@pytest.mark.parametrize(("name", "parameters"), BAD_PARAMETERS,
                         ids=[f"{n}-{'-'.join(p)}={list(p.values())}" for n, p in BAD_PARAMETERS])
def test_bad_parameters_fail_initialization_with_the_python_message(
        fmu_dir: Path, native_dir: Path, tmp_path: Path, name: str,
        parameters: dict[str, float]) -> None:
    native = Slave(native_dir / f"{name}.fmu", tmp_path, "inst", initialize=False, **parameters)
    assert native.status("exitInitializationMode") == 3  # fmi2Error, never fatal
    python = Slave(fmu_dir / f"{name}.fmu", tmp_path, "inst", initialize=False, **parameters)
    assert python.status("exitInitializationMode") == 4  # pythonfmu: fmi2Fatal
    assert [s for s, _ in native.messages] == [3]
    assert native.error() == python.error()
    assert native.error().startswith("inst: initialization failed: ")
    native.close()
    python.close()


def test_out_of_range_message_states_the_range(native_dir: Path, tmp_path: Path) -> None:
    slave = Slave(native_dir / "CNFController.fmu", tmp_path, initialize=False, beta=-0.5)
    assert slave.status("exitInitializationMode") == 3
    assert slave.error() == ("inst: initialization failed: parameter beta = -0.5 is outside its "
                             "range [0.0, inf]")
    assert slave.status("doStep", 0.0, H) == 3  # the instance is in the error state
    slave.close()


def test_inverted_actuator_limits_are_the_models_own_error(native_dir: Path,
                                                           tmp_path: Path) -> None:
    slave = Slave(native_dir / "CNFController.fmu", tmp_path, initialize=False, u_min=5.0,
                  u_max=-5.0)
    assert slave.status("exitInitializationMode") == 3
    assert slave.error() == ("inst: initialization failed: limits of u are inverted: "
                             "u_min = 5.0 > u_max = -5.0")
    slave.close()


STEP_FAULTS = [
    {"fail_at_step": 0},
    {"fail_at_step": 3},
    {"sleep_at_step": 2, "sleep_seconds": 1e10},  # time.sleep's OverflowError
    {"sleep_at_step": 2, "sleep_seconds": 1e-3, "fail_at_step": 2},
]


@pytest.mark.parametrize("faults", STEP_FAULTS, ids=lambda f: "-".join(f"{k}={v}" for k, v in
                                                                      f.items()))
def test_a_failing_step_is_an_error_with_the_python_message(
        fmu_dir: Path, native_dir: Path, tmp_path: Path, faults: dict[str, float]) -> None:
    def run(path: Path, name: str, fatal: int) -> Slave:
        slave = Slave(path, tmp_path, "inst", **faults)
        for k in range(10):
            slave.set(u=float(k))
            status = slave.status("doStep", k * H, H)
            if status:
                assert status == fatal
                if status == 3:  # (no call is allowed after fmi2Fatal)
                    assert slave.get("y") == [k - 1.0 if k else 0.0]  # y is kept
                return slave
        raise AssertionError("no step failed")

    native = run(native_dir / "FaultInjector.fmu", "c", 3)
    python = run(fmu_dir / "FaultInjector.fmu", "py", 4)
    assert native.error() == python.error()
    assert [s for s, _ in native.messages] == [3]
    native.close()
    python.close()


# -- 5. fault injection under the master (tests/test_reliability.py, natively) ----------------


def _failure(loop: Loop, **run: Any) -> FMUCallError | RunTimeoutError:
    with pytest.raises((FMUCallError, RunTimeoutError)) as info:
        Master(loop).run(**run)
    return info.value


@pytest.mark.parametrize("n", [0, 1, 37])
def test_failing_at_step_n_leaves_n_plus_one_rows(fmu_dir: Path, native_dir: Path,
                                                  n: int) -> None:
    native = _failure(_faulty_loop(fmu_dir, native_dir / "FaultInjector.fmu", fail_at_step=n))
    python = _failure(_faulty_loop(fmu_dir, fail_at_step=n))
    assert isinstance(native, FMUCallError) and isinstance(python, FMUCallError)
    assert (native.component, native.function, native.status) == ("sensor", "fmi2DoStep",
                                                                  "Error")
    assert native.time == pytest.approx(n * H)
    text = str(native)
    assert f"FMU 'sensor': fmi2DoStep returned Error at t = {n * H:.9g} s" in text
    assert text.endswith(f"failed: injected failure at step {n}")  # the FMU's log line
    assert text == str(python).replace("returned Fatal", "returned Error")
    assert len(native.results) == n + 1
    np.testing.assert_allclose(native.results["time"], H * np.arange(n + 1), rtol=0, atol=1e-12)
    pd.testing.assert_frame_equal(native.results, python.results)


def test_a_nan_output_is_an_error_naming_the_input_that_received_it(fmu_dir: Path,
                                                                    native_dir: Path) -> None:
    sensor = native_dir / "FaultInjector.fmu"
    native = _failure(_faulty_loop(fmu_dir, sensor, nan_at_step=10))
    python = _failure(_faulty_loop(fmu_dir, nan_at_step=10))
    assert isinstance(native, FMUCallError) and isinstance(python, FMUCallError)
    # the pythonfmu controller received the NaN: it discards the step (pythonfmu cannot
    # say fmi2Error), logging why
    assert native.component == "controller" and native.status == "Discard"
    assert "input y = nan" in str(native) and "is not finite" in str(native)
    assert native.time == pytest.approx(11 * H)  # the NaN left the sensor after step 10
    assert str(native) == str(python)
    assert len(native.results) == 12
    assert np.isnan(native.results["sensor.y"].iloc[11])
    pd.testing.assert_frame_equal(native.results, python.results)
    # all native: the native controller refuses it with fmi2Error and the same words
    loop = _native(_faulty_loop(fmu_dir, sensor, nan_at_step=10), native_dir, NATIVE)
    everything = _failure(loop)
    assert isinstance(everything, FMUCallError)
    assert everything.status == "Error"
    # (each logs with the status it returns)
    assert str(everything) == str(python).replace("returned Discard", "returned Error") \
        .replace("[Discard]", "[Error]")
    pd.testing.assert_frame_equal(everything.results, python.results)


def test_nan_lasts_one_step_and_the_pass_through_goes_on(native_dir: Path,
                                                         tmp_path: Path) -> None:
    slave = Slave(native_dir / "FaultInjector.fmu", tmp_path, nan_at_step=4)
    assert slave.get("y") == [0.0]
    out = []
    for k in range(8):
        slave.set(u=10.0 + k)
        slave.fmu.doStep(k * H, H)
        out.append(slave.get("y")[0])
    assert out[:4] == [10.0, 11.0, 12.0, 13.0] and math.isnan(out[4])
    assert out[5:] == [15.0, 16.0, 17.0]
    slave.close()


def test_a_sleeping_step_sleeps_and_changes_nothing_else(fmu_dir: Path,
                                                         native_dir: Path) -> None:
    sensor = native_dir / "FaultInjector.fmu"
    plain = Master(_faulty_loop(fmu_dir, sensor)).run()
    start = time.monotonic()
    slept = Master(_faulty_loop(fmu_dir, sensor, sleep_at_step=3, sleep_seconds=0.25)).run()
    assert time.monotonic() - start >= 0.25
    pd.testing.assert_frame_equal(slept, plain)
    pd.testing.assert_frame_equal(plain, Master(_faulty_loop(fmu_dir)).run())


def test_a_run_that_hangs_is_stopped_at_its_timeout(fmu_dir: Path, native_dir: Path) -> None:
    loop = _faulty_loop(fmu_dir, native_dir / "FaultInjector.fmu", sleep_at_step=5,
                        sleep_seconds=0.3)
    exc = _failure(loop, timeout=0.1)
    assert isinstance(exc, RunTimeoutError)
    assert exc.results is not None and len(exc.results) >= 6


def _cli(*args: str, fmu_dir: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "TWODOF_FMU_DIR": str(fmu_dir)}
    return subprocess.run([sys.executable, "-m", "twodof", *args], capture_output=True,
                          text=True, env=env, check=False)


def _scenario_file(tmp_path: Path, fmu_dir: Path, sensor: Path, faults: str) -> Path:
    return faulty_scenario_file(tmp_path, fmu_dir, faults, sensor=sensor)


def test_cli_reports_the_native_failure_in_one_line(fmu_dir: Path, native_dir: Path,
                                                    tmp_path: Path) -> None:
    path = _scenario_file(tmp_path, fmu_dir, native_dir / "FaultInjector.fmu",
                          "fail_at_step = 37")
    out = tmp_path / "out"
    proc = _cli("run", str(path), "--out", str(out), fmu_dir=fmu_dir)
    assert proc.returncode == 1
    lines = error_lines(proc.stderr)
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    line = lines[0]
    assert f"FMU 'sensor': fmi2DoStep returned Error at t = {37 * H:.9g} s" in line
    assert "injected failure at step 37" in line
    assert len(pd.read_csv(out / "timeseries.csv")) == 38
    assert json.loads((out / "metrics.json").read_text())["base.status"] == "failed"


def test_cli_timeout_stops_a_native_step_that_hangs(fmu_dir: Path, native_dir: Path,
                                                    tmp_path: Path) -> None:
    path = _scenario_file(tmp_path, fmu_dir, native_dir / "FaultInjector.fmu",
                          "sleep_at_step = 20, sleep_seconds = 1.5")
    out = tmp_path / "out"
    proc = _cli("run", str(path), "--out", str(out), "--timeout", "0.5", fmu_dir=fmu_dir)
    assert proc.returncode == 1
    assert "timed out: still running after 0.5 s" in proc.stderr
    assert json.loads((out / "metrics.json").read_text())["base.status"] == "timeout"
    assert 20 <= len(pd.read_csv(out / "timeseries.csv")) < 100


def test_reset_and_a_new_initialization_reproduce_a_fresh_run(fmu_dir: Path,
                                                              native_dir: Path) -> None:
    loop = _native(_faulty_loop(fmu_dir, native_dir / "FaultInjector.fmu"), native_dir, NATIVE)
    fresh = Master(loop).run()
    pool = InstancePool()
    try:
        first = Master(loop, pool).run()
        other = dataclasses.replace(loop, components=[
            *loop.components[:2],
            dataclasses.replace(loop.components[2], parameters={"fail_at_step": 5})])
        with pytest.raises(FMUCallError):  # a failing run in between, on the same pool
            Master(other, pool).run()
        again = Master(loop, pool).run()
        assert pool.reused >= 4  # the plant and controller were reset, not rebuilt
    finally:
        pool.close()
    pd.testing.assert_frame_equal(first, fresh)
    pd.testing.assert_frame_equal(again, fresh)


# -- 6. FMU state -----------------------------------------------------------------------------


@contextmanager
def _closing(slave: Slave) -> Iterator[Slave]:
    try:
        yield slave
    finally:
        slave.close()


def _cnf_steps(slave: Slave, script: list[tuple[float, float, float]], t: float
               ) -> list[list[float]]:
    rows = []
    for r, y, h in script:
        slave.set(r=r, y=y)
        slave.fmu.doStep(t, h)
        t += h
        rows.append(slave.get(*CNF_SIGNALS))
    return rows


def test_cnf_state_mid_run_reproduces_the_continuation(native_dir: Path,
                                                       tmp_path: Path) -> None:
    script = _cnf_script(seed=7, n=300)
    head, tail = script[:120], script[120:]
    t_mid = sum(h for _, _, h in head)
    with _closing(Slave(native_dir / "CNFController.fmu", tmp_path)) as slave:
        _cnf_steps(slave, head, 0.0)
        state = slave.fmu.getFMUstate()
        blob = slave.fmu.serializeFMUstate(state)
        first = _cnf_steps(slave, tail, t_mid)
        slave.fmu.setFMUstate(state)
        assert _cnf_steps(slave, tail, t_mid) == first
        restored = slave.fmu.deSerializeFMUstate(blob)
        slave.fmu.setFMUstate(restored)
        assert _cnf_steps(slave, tail, t_mid) == first
        slave.fmu.freeFMUstate(state)
        slave.fmu.freeFMUstate(restored)
    # and it is the continuation of an uninterrupted run
    with _closing(Slave(native_dir / "CNFController.fmu", tmp_path, "whole")) as whole:
        assert _cnf_steps(whole, script, 0.0)[120:] == first


def test_fault_state_restores_the_plan_and_fails_again(native_dir: Path, tmp_path: Path) -> None:
    with _closing(Slave(native_dir / "FaultInjector.fmu", tmp_path, nan_at_step=5,
                        fail_at_step=8)) as slave:
        def steps(k0: int) -> tuple[list[float], int, str]:
            ys = []
            for k in range(k0, 20):
                slave.set(u=float(k))
                status = slave.status("doStep", k * H, H)
                if status:
                    return ys, status, slave.error()
                ys.append(slave.get("y")[0])
            raise AssertionError("no step failed")

        for k in range(3):
            slave.set(u=float(k))
            slave.fmu.doStep(k * H, H)
        state = slave.fmu.getFMUstate()
        blob = slave.fmu.serializeFMUstate(state)
        ys, status, text = steps(3)
        assert status == 3
        assert text == "inst: doStep at t = 0.016 s failed: injected failure at step 8"
        assert ys[:2] == [3.0, 4.0] and math.isnan(ys[2]) and ys[3:] == [6.0, 7.0]
        slave.fmu.setFMUstate(state)  # allowed in the error state; back to step 3
        again = steps(3)
        assert (again[1], again[2]) == (status, text)
        np.testing.assert_array_equal(again[0], ys)
        slave.fmu.setFMUstate(slave.fmu.deSerializeFMUstate(blob))
        np.testing.assert_array_equal(steps(3)[0], ys)
        slave.fmu.freeFMUstate(state)
