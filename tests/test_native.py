"""The native (C99) FMUs: valid, equal to the pythonfmu FMUs, strict, leak-free, portable.

Both native FMUs are built once per module (zig cc for linux64, win64 and darwin64). The
pythonfmu FMUs come from the session's ``fmu_dir``. Equality is the proof that the C code is
right: every recorded signal of the paper loop agrees to 1e-12 of its range, and the encoder
angle count for count.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import shutil
import subprocess
import sys
import zipfile
from collections.abc import Callable, Iterator, Mapping
from ctypes import c_char_p, c_int, c_void_p
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

import fmpy
import numpy as np
import pandas as pd
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.validation import validate_fmu

from slave_helpers import start_slave
from twodof.cosim.master import Loop, Master
from twodof.fmu import native_builder
from twodof.fmu.native_builder import (
    FMI2_CS_FUNCTIONS,
    MACOS_MINIMUM,
    NATIVE_COMPONENTS,
    NATIVE_DIR,
    TARGETS,
    NativeBuildError,
    build_native_fmu,
)
from twodof.scenario.loading import load_scenario
from twodof.scenario.resolve import resolve_scenario

pytestmark = pytest.mark.fmu

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "qube_pd_step.toml"
HOST = Path(__file__).resolve().parent / "native_host" / "host.c"
NAMES = tuple(NATIVE_COMPONENTS)
PAIR = ("QubeServo2", "PDController")  # the loop of scenarios/qube_pd_step.toml
EXTRA_RECORD = ("plant.theta_exact", "plant.omega", "controller.ydot_f")
ENCODER_STEP = 2 * math.pi / 2048


class NativeFMUs:
    """The session's native FMUs (all three platforms), by model identifier."""

    def __init__(self, directory: Path):
        self.directory = directory

    def __call__(self, name: str) -> Path:
        return self.directory / f"{name}.fmu"


@pytest.fixture(scope="module")
def native(fmu_dir: Path) -> NativeFMUs:
    """Give the native FMUs the session built once (``conftest.fmu_dir``), by identifier."""
    return NativeFMUs(fmu_dir / "native")


# -- a small fmpy harness with a logger -------------------------------------------------------


class Slave:
    """One instance of an FMU through fmpy's low-level ``FMU2Slave``, logging into a list."""

    def __init__(self, path: Path, tmp: Path, name: str = "inst", guid: str | None = None,
                 logging_on: bool = True, initialize: bool = True, **parameters: float):
        self.md = fmpy.read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        unzip = tmp / f"{path.stem}_{name}"
        if not unzip.exists():
            fmpy.extract(str(path), str(unzip))
        self.messages: list[tuple[int, str, str]] = []
        self.fmu = FMU2Slave(guid=guid or self.md.guid, unzipDirectory=str(unzip),
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=logging_on)
        if initialize:
            self.initialize(**parameters)

    def _log(self, env: Any, instance: bytes, status: int, category: bytes,
             message: bytes) -> None:
        self.messages.append((status, (category or b"").decode(), message.decode()))

    def initialize(self, **parameters: float) -> None:
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(**parameters)
        self.fmu.exitInitializationMode()

    def set(self, **values: float) -> None:
        for key, value in values.items():
            if self.types[key] == "Integer":
                self.fmu.setInteger([self.vr[key]], [int(value)])
            else:
                self.fmu.setReal([self.vr[key]], [float(value)])

    def get(self, *names: str) -> list[float]:
        return self.fmu.getReal([self.vr[n] for n in names])

    def close(self) -> None:
        self.fmu.freeInstance()


def _status(call: Any) -> int:
    """Return the FMI status of a call through fmpy (which raises on error)."""
    try:
        call()
    except FMICallException as exc:
        return exc.status
    return 0


def _error_text(slave: Slave) -> str:
    """Return the one error message an error must leave in the log."""
    errors = [m for m in slave.messages if m[0] == 3]
    assert len(errors) == 1, slave.messages
    assert errors[0][1] == "logStatusError"
    return errors[0][2]


def _python_messages(name: str, inputs: Mapping[str, float] | None = None,
                     step: float = 0.002, **parameters: float) -> str:
    """Return the message the Python slave logs for the same failure (in-process)."""
    slave = start_slave(name, **parameters)
    try:
        slave.exit_initialization_mode()
        for key, value in (inputs or {}).items():
            slave.set_real([slave._by_name[key].vr], [value])
        slave.do_step(0.004, step)
    except Exception:
        pass
    (message,) = [m.msg for m in slave.log_queue]
    return message


# -- 1. validity ----------------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_fmpy_validate_reports_no_problems(native: NativeFMUs, name: str) -> None:
    assert validate_fmu(str(native(name))) == []
    out = subprocess.run([sys.executable, "-m", "fmpy", "validate", str(native(name))],
                         capture_output=True, text=True, check=False)
    assert out.returncode == 0 and "No problems found" in out.stdout, out.stdout + out.stderr


def _description(path: Path) -> ElementTree.Element:
    with zipfile.ZipFile(path) as zf:
        return ElementTree.fromstring(zf.read("modelDescription.xml"))


@pytest.mark.parametrize("name", NAMES)
def test_native_fmu_declares_what_the_pythonfmu_one_declares(native: NativeFMUs, fmu_dir: Path,
                                                            name: str) -> None:
    path = native(name)
    ours, python = _description(path), _description(fmu_dir / f"{name}.fmu")
    assert ours.get("generationTool", "").endswith("(native C99)")
    files = [f.get("name") for f in ours.findall("CoSimulation/SourceFiles/File")]
    assert files == sorted(n for n in _sources(path) if n.endswith(".c"))
    for root in (ours, python):
        for attr in ("guid", "generationTool"):
            root.attrib.pop(attr)
        cosim = root.find("CoSimulation")
        assert cosim is not None
        for node in cosim.findall("SourceFiles"):
            cosim.remove(node)
        for node in root.iter():  # the layout, not the content
            node.text = node.tail = None
    assert ElementTree.tostring(ours) == ElementTree.tostring(python)


def _sources(path: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(path) as zf:
        return {n.removeprefix("sources/"): zf.read(n) for n in zf.namelist()
                if n.startswith("sources/")}


def test_generated_headers_are_not_committed() -> None:
    assert not list(NATIVE_DIR.rglob("*_interface.h"))


@pytest.mark.parametrize("name", NAMES)
def test_fmu_carries_a_build_record_and_a_content_guid(native: NativeFMUs, name: str) -> None:
    import json

    import twodof

    path = native(name)
    with zipfile.ZipFile(path) as zf:
        record = json.loads(zf.read("resources/twodof_fmu.json"))
        header = zf.read(f"sources/{Path(NATIVE_COMPONENTS[name]).stem}_interface.h")
    md = fmpy.read_model_description(str(path))
    assert record["model"] == name and record["backend"] == "native"
    assert record["twodof_version"] == twodof.__version__
    assert record["sources_sha256"] == native_builder.sources_digest(name)
    assert record["guid"] == md.guid
    assert f'#define TWODOF_GUID "{md.guid}"'.encode() in header


def test_guids_differ_between_components(native: NativeFMUs) -> None:
    guids = {fmpy.read_model_description(str(native(n))).guid for n in PAIR}
    assert len(guids) == len(PAIR)


# -- 2. equality with the pythonfmu FMUs ------------------------------------------------------


def _cases(fmu_dir: Path) -> dict[str, Loop]:
    scenario = resolve_scenario(load_scenario(SCENARIO, fmu_dir))
    return {case.name: dataclasses.replace(case.loop, record=(*case.loop.record, *EXTRA_RECORD))
            for case in scenario.cases}


def _with_parameters(loop: Loop, component: str, **values: float) -> Loop:
    comps = [dataclasses.replace(c, parameters={**c.parameters, **values})
             if c.name == component else c for c in loop.components]
    return dataclasses.replace(loop, components=comps)


def _at_rate(loop: Loop, step: float) -> Loop:
    comps = [dataclasses.replace(c, period=step) for c in loop.components]
    return dataclasses.replace(loop, step=step, components=comps)


def _variants(fmu_dir: Path) -> dict[str, Loop]:
    cases = _cases(fmu_dir)
    pd_case = cases["pd"]
    return {
        **cases,
        "pd_1kHz": _at_rate(pd_case, 0.001),
        "pd_unquantized": _with_parameters(pd_case, "plant", encoder_counts=0),
        "pd_saturating": _with_parameters(cases["pd_retuned"], "plant", v_min=-4.0, v_max=4.0),
    }


def _native(loop: Loop, native: Callable[[str], Path]) -> Loop:
    """``loop`` with every FMU replaced by the native one of the same name."""
    comps = [dataclasses.replace(c, fmu=native(Path(c.fmu).stem)) for c in loop.components]
    return dataclasses.replace(loop, components=comps)


def _differences(a: pd.DataFrame, b: pd.DataFrame) -> Iterator[tuple[str, float, float]]:
    """(column, max |Δ|, range of the reference) of every column."""
    assert list(a.columns) == list(b.columns) and len(a) == len(b)
    for col in a.columns:
        ref = a[col].to_numpy()
        yield col, float(np.max(np.abs(ref - b[col].to_numpy()))), float(np.ptp(ref))


VARIANTS = ("pd", "pd_retuned", "pd_1kHz", "pd_unquantized", "pd_saturating")


@pytest.mark.parametrize("variant", VARIANTS)
def test_native_loop_equals_the_pythonfmu_loop(fmu_dir: Path, native: NativeFMUs,
                                               variant: str) -> None:
    loop = _variants(fmu_dir)[variant]
    python = Master(loop).run()
    ours = Master(_native(loop, native)).run()
    assert set(EXTRA_RECORD) <= set(python.columns)
    for col, delta, span in _differences(python, ours):
        assert delta <= 1e-12 * span, f"{variant}: {col} differs by {delta:.3g} (range {span:.3g})"
    counts = python["plant.theta"].to_numpy() / ENCODER_STEP
    if variant != "pd_unquantized":
        assert np.allclose(counts, np.round(counts), rtol=0, atol=1e-9)  # on the grid
        assert np.array_equal(np.round(counts),
                              np.round(ours["plant.theta"].to_numpy() / ENCODER_STEP))
    if variant == "pd_saturating":  # the case really saturates
        assert ours["controller.u"].max() > 4.5 and ours["plant.v_applied"].max() == 4.0


# -- 3. errors --------------------------------------------------------------------------------


def test_nan_input_is_an_error_naming_the_input_and_time(native: NativeFMUs,
                                                         tmp_path: Path) -> None:
    plant = Slave(native("QubeServo2"), tmp_path)
    plant.set(v_m=float("nan"))
    assert _status(lambda: plant.fmu.doStep(0.004, 0.002)) == 3  # fmi2Error, never fatal
    text = _error_text(plant)
    assert text == ("inst: doStep at t = 0.004 s failed: input v_m = nan at t = 0.004 s is not "
                    "finite")
    assert text == _python_messages("QubeServo2", {"v_m": float("nan")})
    plant.close()


@pytest.mark.parametrize("value", [float("inf"), float("-inf")])
def test_infinite_controller_input_is_an_error(native: NativeFMUs, tmp_path: Path,
                                               value: float) -> None:
    ctrl = Slave(native("PDController"), tmp_path)
    ctrl.set(y=value)
    assert _status(lambda: ctrl.fmu.doStep(0.004, 0.002)) == 3
    assert _error_text(ctrl) == _python_messages("PDController", {"y": value})
    ctrl.close()


BAD_PARAMETERS = [
    ("QubeServo2", {"R_m": -1.0}),
    ("QubeServo2", {"R_m": -1e-05}),
    ("QubeServo2", {"J_m": -123456.789}),
    ("QubeServo2", {"k_t": -1e300}),
    ("QubeServo2", {"k_m": 0.0}),
    ("QubeServo2", {"r_d": float("nan")}),
    ("QubeServo2", {"m_d": float("inf")}),
    ("QubeServo2", {"v_min": float("-inf")}),
    ("QubeServo2", {"encoder_counts": -3}),
    ("QubeServo2", {"v_min": 5.0, "v_max": -5.0}),
    ("QubeServo2", {"v_min": 2.5e-07, "v_max": 1e-07}),
    ("PDController", {"omega_f": 0.0}),
    ("PDController", {"omega_f": -3.0e16}),
    ("PDController", {"Kp": float("nan")}),
]


@pytest.mark.parametrize(("name", "parameters"), BAD_PARAMETERS,
                         ids=[f"{n}-{'-'.join(p)}={list(p.values())}" for n, p in BAD_PARAMETERS])
def test_bad_parameters_fail_initialization_with_the_python_message(
        native: NativeFMUs, tmp_path: Path, name: str, parameters: dict[str, float]) -> None:
    slave = Slave(native(name), tmp_path, initialize=False)
    slave.fmu.setupExperiment(startTime=0.0)
    slave.fmu.enterInitializationMode()
    slave.set(**parameters)
    assert _status(slave.fmu.exitInitializationMode) == 3
    text = _error_text(slave)
    assert text == _python_messages(name, **parameters)
    assert text.startswith("inst: initialization failed: ")
    slave.close()


def test_out_of_range_message_states_the_range(native: NativeFMUs, tmp_path: Path) -> None:
    slave = Slave(native("QubeServo2"), tmp_path, initialize=False)
    slave.fmu.setupExperiment(startTime=0.0)
    slave.fmu.enterInitializationMode()
    slave.set(R_m=-1.0)
    assert _status(slave.fmu.exitInitializationMode) == 3
    assert _error_text(slave) == ("inst: initialization failed: parameter R_m = -1.0 is outside "
                                  "its range [1e-300, inf]")
    slave.close()


def test_wrong_guid_fails_instantiation_with_a_message(native: NativeFMUs, tmp_path: Path) -> None:
    with pytest.raises(Exception, match="Failed to instantiate"):
        Slave(native("QubeServo2"), tmp_path, guid="{00000000-0000-0000-0000-000000000000}")


def test_wrong_guid_is_logged(native: NativeFMUs, tmp_path: Path) -> None:
    path = native("QubeServo2")
    md = fmpy.read_model_description(str(path))
    unzip = fmpy.extract(str(path), str(tmp_path / "unzip"))
    messages: list[bytes] = []
    fmu = FMU2Slave(guid="{wrong}", unzipDirectory=unzip, modelIdentifier="QubeServo2",
                    instanceName="inst")
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(lambda e, i, s, c, m: messages.append(m))
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
    with pytest.raises(Exception, match="Failed to instantiate"):
        fmu.instantiate(callbacks=callbacks)
    assert messages == [f"inst: fmi2Instantiate: wrong GUID {{wrong}}; this QubeServo2 binary "
                        f"has GUID {md.guid}".encode()]
    fmu.freeLibrary()


def test_wrong_call_order_is_an_error(native: NativeFMUs, tmp_path: Path) -> None:
    slave = Slave(native("PDController"), tmp_path, initialize=False)
    assert _status(lambda: slave.fmu.doStep(0.0, 0.002)) == 3
    assert "fmi2DoStep must not be called in state Instantiated" in _error_text(slave)
    slave.close()
    slave = Slave(native("PDController"), tmp_path)
    assert _status(slave.fmu.exitInitializationMode) == 3
    assert "fmi2ExitInitializationMode must not be called in state StepComplete" in \
        _error_text(slave)
    slave.close()


@pytest.mark.parametrize("step", [0.0, -0.002, float("nan"), float("inf")])
def test_bad_step_size_is_an_error(native: NativeFMUs, tmp_path: Path, step: float) -> None:
    plant = Slave(native("QubeServo2"), tmp_path)
    assert _status(lambda: plant.fmu.doStep(0.004, step)) == 3
    assert _error_text(plant) == _python_messages("QubeServo2", step=step)
    plant.close()


def test_parameters_are_fixed_after_initialization(native: NativeFMUs, tmp_path: Path) -> None:
    plant = Slave(native("QubeServo2"), tmp_path)
    assert _status(lambda: plant.set(R_m=1.0)) == 3
    assert _error_text(plant) == "inst: fmi2SetReal: parameter R_m is fixed after initialization"
    plant.close()


@pytest.mark.parametrize(("variable", "words"), [("theta", "is output and cannot be set"),
                                                 ("J_eq", "is calculatedParameter and cannot"),
                                                 ("omega", "is local and cannot be set")])
def test_only_inputs_and_parameters_can_be_set(native: NativeFMUs, tmp_path: Path, variable: str,
                                               words: str) -> None:
    plant = Slave(native("QubeServo2"), tmp_path)
    assert _status(lambda: plant.set(**{variable: 1.0})) == 3
    assert words in _error_text(plant)
    plant.close()


def test_unknown_value_reference_and_wrong_type_are_errors(native: NativeFMUs,
                                                           tmp_path: Path) -> None:
    plant = Slave(native("QubeServo2"), tmp_path)
    assert _status(lambda: plant.fmu.getReal([999])) == 3
    assert "no variable with value reference 999" in _error_text(plant)
    plant.close()
    plant = Slave(native("QubeServo2"), tmp_path)
    assert _status(lambda: plant.fmu.getReal([plant.vr["encoder_counts"]])) == 3
    assert "encoder_counts (value reference 9) is Integer, not Real" in _error_text(plant)
    plant.close()


def test_an_error_is_recovered_from_a_saved_state(native: NativeFMUs, tmp_path: Path) -> None:
    plant = Slave(native("QubeServo2"), tmp_path)
    plant.set(v_m=3.0)
    state = plant.fmu.getFMUstate()
    plant.set(v_m=float("nan"))
    assert _status(lambda: plant.fmu.doStep(0.0, 0.002)) == 3
    assert _status(lambda: plant.fmu.doStep(0.0, 0.002)) == 3  # error state: no more steps
    plant.fmu.setFMUstate(state)
    plant.fmu.doStep(0.0, 0.002)
    assert plant.get("v_applied") == [3.0]
    plant.fmu.freeFMUstate(state)
    plant.close()


def test_logging_follows_the_categories(native: NativeFMUs, tmp_path: Path) -> None:
    plant = Slave(native("QubeServo2"), tmp_path, logging_on=False)
    plant.fmu.setDebugLogging(False, [])  # everything off, errors included
    assert _status(lambda: plant.fmu.doStep(0.0, 0.0)) == 3
    assert plant.messages == []
    plant.close()
    plant = Slave(native("QubeServo2"), tmp_path, logging_on=False)
    assert _status(lambda: plant.fmu.doStep(0.0, 0.0)) == 3  # errors are always reported
    assert len(plant.messages) == 1
    plant.close()
    plant = Slave(native("QubeServo2"), tmp_path)
    plant.fmu.setDebugLogging(False, ["logStatusError", "logAll"])
    plant.fmu.setDebugLogging(True, ["logStatusWarning", "logStatusDiscard", "logStatusFatal"])
    assert _status(lambda: plant.fmu.doStep(0.0, 0.0)) == 3
    assert plant.messages == []
    plant.close()
    plant = Slave(native("QubeServo2"), tmp_path)
    assert _status(lambda: plant.fmu.setDebugLogging(True, ["logNothing"])) == 3
    assert "unknown log category logNothing" in _error_text(plant)
    plant.close()


def test_status_queries(native: NativeFMUs, tmp_path: Path) -> None:
    from ctypes import byref, c_double

    plant = Slave(native("QubeServo2"), tmp_path)
    plant.fmu.doStep(0.0, 0.002)
    plant.fmu.doStep(0.002, 0.002)
    value = c_double()
    plant.fmu.fmi2GetRealStatus(plant.fmu.component, 2, byref(value))  # fmi2LastSuccessfulTime
    assert value.value == 0.004
    plant.close()


def test_build_errors_are_one_line_naming_the_target(tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    original = native_builder.native_sources

    def broken(name: str, guid: str = "", interface: Any = None, fmi_version: int = 2,
               **kind: Any) -> dict[str, bytes]:
        files = original(name, guid, interface, fmi_version, **kind)
        files["qube_servo2.c"] += b"\nthis is not C;\n"
        return files

    monkeypatch.setattr(native_builder, "native_sources", broken)
    with pytest.raises(NativeBuildError) as info:
        build_native_fmu("QubeServo2", tmp_path, targets=["x86_64-windows-gnu"])
    text = str(info.value)
    assert "\n" not in text
    assert text.startswith("QubeServo2: zig cc for x86_64-windows-gnu failed: ")
    assert "error" in text and "qube_servo2.c" in text
    assert not (tmp_path / "QubeServo2.fmu").exists()


# -- 4. state ---------------------------------------------------------------------------------


def _steps(plant: Slave, ctrl: Slave, k0: int, n: int, h: float = 0.002) -> list[list[float]]:
    """Closed-loop steps k0 .. k0 + n - 1 of the two slaves (reference 1 rad)."""
    rows = []
    for k in range(k0, k0 + n):
        y = plant.get("theta")[0]
        ctrl.set(r=1.0, y=y)
        ctrl.fmu.doStep(k * h, h)
        plant.set(v_m=ctrl.get("u")[0])
        plant.fmu.doStep(k * h, h)
        rows.append([*ctrl.get("u", "ydot_f"), *plant.get("theta", "theta_exact", "omega",
                                                         "v_applied")])
    return rows


def test_set_state_replays_the_trajectory_exactly(native: NativeFMUs, tmp_path: Path) -> None:
    plant = Slave(native("QubeServo2"), tmp_path)
    ctrl = Slave(native("PDController"), tmp_path)
    _steps(plant, ctrl, 0, 50)
    saved = plant.fmu.getFMUstate(), ctrl.fmu.getFMUstate()
    first = _steps(plant, ctrl, 50, 100)
    plant.fmu.setFMUstate(saved[0])
    ctrl.fmu.setFMUstate(saved[1])
    assert _steps(plant, ctrl, 50, 100) == first
    plant.fmu.freeFMUstate(saved[0])
    ctrl.fmu.freeFMUstate(saved[1])
    plant.close()
    ctrl.close()


def test_serialized_state_round_trips(native: NativeFMUs, tmp_path: Path) -> None:
    plant = Slave(native("QubeServo2"), tmp_path)
    ctrl = Slave(native("PDController"), tmp_path)
    _steps(plant, ctrl, 0, 30)
    blobs = []
    for slave in (plant, ctrl):
        state = slave.fmu.getFMUstate()
        blobs.append(slave.fmu.serializeFMUstate(state))
        slave.fmu.freeFMUstate(state)
    first = _steps(plant, ctrl, 30, 60)
    for slave, blob in zip((plant, ctrl), blobs, strict=True):
        state = slave.fmu.deSerializeFMUstate(blob)
        assert slave.fmu.serializeFMUstate(state) == blob
        slave.fmu.setFMUstate(state)
        slave.fmu.freeFMUstate(state)
    assert _steps(plant, ctrl, 30, 60) == first
    plant.close()
    ctrl.close()


def test_foreign_or_damaged_states_are_refused(native: NativeFMUs, tmp_path: Path) -> None:
    plant = Slave(native("QubeServo2"), tmp_path)
    ctrl = Slave(native("PDController"), tmp_path)
    state = ctrl.fmu.getFMUstate()
    blob = ctrl.fmu.serializeFMUstate(state)
    ctrl.fmu.freeFMUstate(state)
    for bad in (blob, blob[:40], b"\0" * 64):
        plant.messages.clear()
        assert _status(lambda b=bad: plant.fmu.deSerializeFMUstate(b)) == 3
        assert "not a serialized state of this FMU" in _error_text(plant)
        plant.fmu.reset()
    plant.close()
    ctrl.close()


def test_two_instances_in_one_process_are_independent(native: NativeFMUs, tmp_path: Path) -> None:
    def solo(u: float) -> list[float]:
        plant = Slave(native("QubeServo2"), tmp_path, name=f"solo{u}")
        out = []
        for k in range(100):
            plant.set(v_m=u)
            plant.fmu.doStep(k * 0.002, 0.002)
            out.append(plant.get("theta_exact")[0])
        plant.close()
        return out

    a = Slave(native("QubeServo2"), tmp_path, name="a")
    b = Slave(native("QubeServo2"), tmp_path, name="b", R_m=4.2)
    trace_a, trace_b = [], []
    for k in range(100):
        a.set(v_m=2.0)
        b.set(v_m=-5.0)
        a.fmu.doStep(k * 0.002, 0.002)
        b.fmu.doStep(k * 0.002, 0.002)
        trace_a.append(a.get("theta_exact")[0])
        trace_b.append(b.get("theta_exact")[0])
    assert trace_a == solo(2.0)
    assert b.get("J_eq") == a.get("J_eq") and trace_b != [-2.5 * x for x in trace_a]
    a.close()
    b.close()


def test_reset_goes_back_to_the_start_values(native: NativeFMUs, tmp_path: Path) -> None:
    plant = Slave(native("QubeServo2"), tmp_path, v_max=3.0, encoder_counts=0)
    plant.set(v_m=10.0)
    plant.fmu.doStep(0.0, 0.002)
    first = plant.get("theta", "v_applied", "omega")
    plant.fmu.reset()
    plant.fmu.setupExperiment(startTime=0.0)
    plant.fmu.enterInitializationMode()
    assert plant.get("v_max", "v_m", "theta", "J_eq") == [15.0, 0.0, 0.0, 0.0]
    assert plant.fmu.getInteger([plant.vr["encoder_counts"]]) == [2048]
    plant.set(v_max=3.0, encoder_counts=0)
    plant.fmu.exitInitializationMode()
    plant.set(v_m=10.0)
    plant.fmu.doStep(0.0, 0.002)
    assert plant.get("theta", "v_applied", "omega") == first
    plant.close()


# -- 5. AddressSanitizer ----------------------------------------------------------------------


def _gcc() -> str:
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("gcc is needed for the AddressSanitizer build")
    return gcc


@pytest.fixture(scope="module")
def asan_host(tmp_path_factory: pytest.TempPathFactory, native: NativeFMUs) -> Path:
    """tests/native_host/host.c built with AddressSanitizer."""
    gcc = _gcc()
    work = tmp_path_factory.mktemp("asan_host")
    with zipfile.ZipFile(native("QubeServo2")) as zf:
        for header in ("fmi2FunctionTypes.h", "fmi2TypesPlatform.h"):
            (work / header).write_bytes(zf.read(f"sources/{header}"))
    host = work / "host"
    subprocess.run([gcc, "-std=c99", "-g", "-fsanitize=address", "-fno-omit-frame-pointer",
                    "-Wall", "-Wextra", "-Werror", "-I", str(work), str(HOST), "-o", str(host),
                    "-ldl", "-lm"], check=True, capture_output=True, text=True)
    return host


@pytest.mark.parametrize("name", NAMES)
def test_address_sanitizer_finds_no_error_and_no_leak(native: NativeFMUs, asan_host: Path,
                                                      tmp_path: Path, name: str) -> None:
    gcc = _gcc()
    path = native(name)
    sources = tmp_path / "sources"
    sources.mkdir()
    for file, data in _sources(path).items():
        (sources / file).write_bytes(data)
    library = tmp_path / f"{name}.so"
    subprocess.run([gcc, "-std=c99", "-O1", "-g", "-fsanitize=address", "-fno-omit-frame-pointer",
                    "-shared", "-fPIC", "-Wall", "-Wextra", "-Werror", "-I", str(sources),
                    *sorted(str(p) for p in sources.glob("*.c")), "-o", str(library)],
                   check=True, capture_output=True, text=True)
    md = fmpy.read_model_description(str(path))
    reals = [v for v in md.modelVariables if v.type == "Real"]
    inputs = [v.name for v in reals if v.causality == "input"]
    outputs = [v.name for v in reals if v.causality in ("output", "local")]
    vr = {v.name: v.valueReference for v in md.modelVariables}
    step = (md.defaultExperiment.stepSize if md.defaultExperiment else None) or "0.002"
    # LeakSanitizer works under this sandbox's ptrace limits: leaks are checked too
    env = {**os.environ, "ASAN_OPTIONS": "detect_leaks=1:halt_on_error=1"}
    proc = subprocess.run([str(asan_host), str(library), md.guid, "1000", "1000", str(step),
                           ",".join(str(vr[i]) for i in inputs),
                           ",".join(str(vr[o]) for o in outputs)],
                          capture_output=True, text=True, env=env, timeout=600, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr[-4000:]
    assert "ERROR: AddressSanitizer" not in proc.stderr
    assert "LeakSanitizer" not in proc.stderr
    assert "1000 cycles of 1000 steps" in proc.stdout


# -- 6. the cross-compiled binaries -----------------------------------------------------------


def _binary(native: NativeFMUs, name: str, folder: str, suffix: str) -> bytes:
    with zipfile.ZipFile(native(name)) as zf:
        return zf.read(f"binaries/{folder}/{name}{suffix}")


_WINDOWS_SYSTEM_DLL = re.compile(r"(kernel32|msvcrt|ucrtbase|api-ms-win-crt-[a-z0-9-]+)\.dll",
                                 re.IGNORECASE)


@pytest.mark.parametrize("name", NAMES)
def test_win64_dll_exports_fmi2_and_imports_only_system_dlls(native: NativeFMUs, name: str) -> None:
    pefile = pytest.importorskip("pefile")
    pe = pefile.PE(data=_binary(native, name, "win64", ".dll"))
    assert pe.FILE_HEADER.Machine == pefile.MACHINE_TYPE["IMAGE_FILE_MACHINE_AMD64"]
    exports = {s.name.decode() for s in pe.DIRECTORY_ENTRY_EXPORT.symbols if s.name}
    assert exports == set(FMI2_CS_FUNCTIONS)
    imports = [entry.dll.decode() for entry in pe.DIRECTORY_ENTRY_IMPORT]
    assert imports and all(_WINDOWS_SYSTEM_DLL.fullmatch(dll) for dll in imports), imports


@pytest.mark.parametrize("name", NAMES)
def test_darwin64_dylib_exports_fmi2_links_only_libsystem_from_macos_10_13(
        native: NativeFMUs, tmp_path: Path, name: str) -> None:
    pytest.importorskip("macholib")
    from macholib.mach_o import (
        CPU_TYPE_NAMES,
        LC_BUILD_VERSION,
        LC_ID_DYLIB,
        LC_LOAD_DYLIB,
        LC_VERSION_MIN_MACOSX,
    )
    from macholib.MachO import MachO
    from macholib.SymbolTable import SymbolTable

    path = tmp_path / f"{name}.dylib"
    path.write_bytes(_binary(native, name, "darwin64", ".dylib"))
    macho = MachO(str(path))
    (header,) = macho.headers
    assert CPU_TYPE_NAMES[header.header.cputype] == "x86_64"
    linked = [data.rstrip(b"\0").decode() for lc, _, data in header.commands
              if lc.cmd == LC_LOAD_DYLIB]
    (own,) = [data.rstrip(b"\0").decode() for lc, _, data in header.commands
              if lc.cmd == LC_ID_DYLIB]
    assert linked == ["/usr/lib/libSystem.B.dylib"]
    assert own == f"@rpath/{name}.dylib"
    # the oldest macOS it loads on, as the loader reads it: version X.Y.Z packed xxxx.yy.zz
    (minimum,) = [cmd.version for lc, cmd, _ in header.commands if lc.cmd == LC_VERSION_MIN_MACOSX]
    assert f"{minimum >> 16}.{(minimum >> 8) & 0xFF}" == MACOS_MINIMUM == "10.13"
    assert not [lc for lc, _, _ in header.commands if lc.cmd == LC_BUILD_VERSION]
    exported = {n.decode().removeprefix("_") for _, n in SymbolTable(macho).extdefsyms}
    assert {e for e in exported if e.startswith("fmi2")} == set(FMI2_CS_FUNCTIONS)
    assert exported - set(FMI2_CS_FUNCTIONS) <= {"_mh_dylib_header", "__dso_handle"}


@pytest.mark.parametrize("name", NAMES)
def test_linux64_so_needs_glibc_2_17_at_most_and_exports_fmi2(native: NativeFMUs,
                                                              name: str) -> None:
    import io

    pytest.importorskip("elftools")
    from elftools.elf.elffile import ELFFile

    elf = ELFFile(io.BytesIO(_binary(native, name, "linux64", ".so")))
    assert elf["e_machine"] == "EM_X86_64"
    dynsym = elf.get_section_by_name(".dynsym")
    exported = {s.name for s in dynsym.iter_symbols()
                if s["st_shndx"] != "SHN_UNDEF" and s["st_info"]["bind"] == "STB_GLOBAL"}
    assert exported == set(FMI2_CS_FUNCTIONS)
    needed = {t.needed for t in elf.get_section_by_name(".dynamic").iter_tags()
              if t.entry.d_tag == "DT_NEEDED"}
    assert needed <= {"libc.so.6", "libm.so.6"}, needed
    versions = [aux.name for _, auxiliaries in elf.get_section_by_name(".gnu.version_r")
                .iter_versions() for aux in auxiliaries]
    assert versions and all(v.startswith("GLIBC_") for v in versions)
    assert max(tuple(int(x) for x in v.removeprefix("GLIBC_").split(".")) for v in versions) \
        <= (2, 17), versions


# -- 7. reproducibility -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def fresh_zig_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Provide an empty zig cache for the rebuilds: libc and all are compiled anew."""
    return tmp_path_factory.mktemp("zig-cache")


def test_builds_are_byte_identical_even_without_the_compiler_cache(
        native: NativeFMUs, fresh_zig_cache: Path, tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Every component rebuilt from an empty zig cache gives the same bytes.

    The first rebuild compiles zig's libc parts for the three targets (one to two minutes of
    one core); the others reuse them from that cache, as every machine's second build does.
    One test for all, so the libc parts are compiled once per run, not once per worker.
    """
    monkeypatch.setenv("ZIG_GLOBAL_CACHE_DIR", str(fresh_zig_cache))
    monkeypatch.setenv("ZIG_LOCAL_CACHE_DIR", str(fresh_zig_cache))
    for name in NAMES:
        first = native(name).read_bytes()
        again = build_native_fmu(name, tmp_path / name, targets=tuple(TARGETS))
        assert again.read_bytes() == first, name


# -- 8. fmpy compile ----------------------------------------------------------------------------


def test_fmpy_compile_rebuilds_the_binary_from_the_sources(fmu_dir: Path, native: NativeFMUs,
                                                           tmp_path: Path) -> None:
    if shutil.which("cmake") is None and not (Path(sys.executable).parent / "cmake").exists():
        pytest.skip("fmpy compile needs cmake")
    _gcc()
    rebuilt = tmp_path / "rebuilt"
    rebuilt.mkdir()
    for name in PAIR:
        with zipfile.ZipFile(native(name)) as src, \
                zipfile.ZipFile(rebuilt / f"{name}.fmu", "w") as dst:
            for item in src.namelist():
                if not item.startswith("binaries/"):
                    dst.writestr(item, src.read(item))
        proc = subprocess.run([sys.executable, "-m", "fmpy", "compile",
                               str(rebuilt / f"{name}.fmu")],
                              capture_output=True, text=True, check=False)
        assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
        with zipfile.ZipFile(rebuilt / f"{name}.fmu") as zf:
            assert f"binaries/linux64/{name}.so" in zf.namelist()
    loop = _variants(fmu_dir)["pd"]
    zig = Master(_native(loop, native)).run()
    gcc = Master(_native(loop, lambda name: rebuilt / f"{name}.fmu")).run()
    for col, delta, span in _differences(zig, gcc):
        assert delta <= 1e-12 * span, f"{col} differs by {delta:.3g}"
    assert np.array_equal(zig["plant.theta"].to_numpy(), gcc["plant.theta"].to_numpy())


# -- the ctypes view of the exported functions ---------------------------------------------------


def test_types_platform_and_version(native: NativeFMUs, tmp_path: Path) -> None:
    slave = Slave(native("PDController"), tmp_path)
    for function, expected in (("fmi2GetTypesPlatform", b"default"), ("fmi2GetVersion", b"2.0")):
        call = getattr(slave.fmu.dll, function)
        call.restype, call.argtypes = c_char_p, []
        assert call() == expected
    unsupported = slave.fmu.dll.fmi2CancelStep
    unsupported.restype, unsupported.argtypes = c_int, [c_void_p]
    assert unsupported(slave.fmu.component) == 3
    slave.close()
