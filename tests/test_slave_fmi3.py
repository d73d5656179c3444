"""The FMI 3.0 pythonfmu3 FMUs: valid, runnable, bit-equal to their FMI 2.0 twins, honest.

Every built-in component's FMI 3.0 FMU (``twodof.fmu.slave3`` on pythonfmu3) runs the same
slave code as its FMI 2.0 FMU (pythonfmu). Through fmpy (FMU3Slave against FMU2Slave) both
take the same short input and must give the same bits; the FMI 3.0 layout (arrays of
parameters) must hold the FMI 2.0 values; the state round trip must restore every bit; a
NaN input must be refused with fmi3Error and change nothing.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from twodof.fmu.builder import BUILTIN_FMUS, fmi3_script, fmu_file, is_current
from twodof.models.components import interface
from twodof.models.interface import fmi3_time_variable, fmi3_variables

pytestmark = pytest.mark.fmu

NAMES = list(BUILTIN_FMUS)
#: steps per comparison: enough to pass through clipping and quantization, little CPU
STEPS = 12


@pytest.fixture(scope="session")
def fmi_dir(fmu_dir: Path) -> Path:
    """Both pythonfmu FMUs of every built-in component (FMI 2.0 and 3.0): the session's."""
    return fmu_dir


def _instance(path: Path, tmp: Path, tag: str, log: list[str] | None = None) -> Any:
    md = fmpy.read_model_description(str(path))
    unzip = fmpy.extract(str(path), str(tmp / f"{tag}_{md.modelName}"))
    if md.fmiVersion.startswith("3"):
        fmu: Any = FMU3Slave(guid=md.guid, unzipDirectory=unzip, instanceName=tag,
                             modelIdentifier=md.coSimulation.modelIdentifier)

        def message(env: object, status: int, category: bytes, text: bytes) -> None:
            if log is not None:
                log.append(f"{status}:{text.decode()}")

        fmu.instantiate(loggingOn=True, logMessage=message)
        fmu.enterInitializationMode(startTime=0.0)
    else:
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, instanceName=tag,
                        modelIdentifier=md.coSimulation.modelIdentifier)
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return fmu


def _input(kind: str, k: int, i: int) -> float | int | bool:
    """Input ``i`` at step ``k``: beyond ±1 now and then, so clipping and holds are exercised."""
    if kind == "Integer":
        return (k + i) % 2
    if kind == "Boolean":
        return (k + i) % 3 == 0
    return 3.0 * math.sin(0.9 * k + i)


def _step_both(name: str, fmi_dir: Path, tmp: Path) -> Iterator[tuple[list[Any], list[Any]]]:
    """Step the two FMUs of ``name`` on one input; yield (FMI 2.0, FMI 3.0) signal values."""
    table = interface(name)
    variables = table.variables()
    inputs = [v for v in variables if v.causality == "input"]
    signals = [v for v in variables if v.causality in ("output", "local")]
    h = table.default_step or 1e-3
    two = _instance(fmu_file(name, fmi_dir, "python"), tmp, "fmi2")
    three = _instance(fmu_file(name, fmi_dir, "python", fmi=3), tmp, "fmi3")
    get2 = {"Real": two.getReal, "Integer": two.getInteger, "Boolean": two.getBoolean}
    set2 = {"Real": two.setReal, "Integer": two.setInteger, "Boolean": two.setBoolean}
    get3 = {"Real": three.getFloat64, "Integer": three.getInt32, "Boolean": three.getBoolean}
    set3 = {"Real": three.setFloat64, "Integer": three.setInt32, "Boolean": three.setBoolean}

    def read() -> tuple[list[Any], list[Any]]:
        return ([get2[v.type]([v.vr])[0] for v in signals],
                [get3[v.type]([v.vr])[0] for v in signals])

    try:
        yield read()
        for k in range(STEPS):
            for i, v in enumerate(inputs):
                set2[v.type]([v.vr], [_input(v.type, k, i)])
                set3[v.type]([v.vr], [_input(v.type, k, i)])
            two.doStep(k * h, h)
            three.doStep(k * h, h)
            yield read()
    finally:
        for fmu in (two, three):
            fmu.terminate()
            fmu.freeInstance()


@pytest.mark.parametrize("name", NAMES)
def test_fmi3_fmu_is_valid_and_current(fmi_dir: Path, name: str) -> None:
    path = fmu_file(name, fmi_dir, "python", fmi=3)
    assert path == fmi_dir / "fmi3" / f"{name}.fmu"
    assert validate_fmu(str(path)) == []
    assert is_current(path, name, "python", fmi=3)
    assert not is_current(path, name, "python")  # an FMI 3.0 FMU is no FMI 2.0 one


@pytest.mark.parametrize("name", NAMES)
def test_fmi3_token_is_the_fmi2_guid(fmi_dir: Path, name: str) -> None:
    md2 = fmpy.read_model_description(str(fmu_file(name, fmi_dir, "python")))
    md3 = fmpy.read_model_description(str(fmu_file(name, fmi_dir, "python", fmi=3)))
    assert md3.fmiVersion == "3.0" and md2.fmiVersion == "2.0"
    assert md3.instantiationToken == md2.guid


@pytest.mark.parametrize("name", NAMES)
def test_fmi3_steps_bit_equal_to_fmi2(fmi_dir: Path, name: str, tmp_path: Path) -> None:
    rows = list(_step_both(name, fmi_dir, tmp_path))
    assert len(rows) == STEPS + 1
    two = np.array([r[0] for r in rows], dtype=float)
    three = np.array([r[1] for r in rows], dtype=float)
    # the same code on the same inputs: bit-equal, no tolerance (NaN only where both are)
    assert np.array_equal(two, three, equal_nan=True), name
    assert np.isfinite(two).all(), name  # a real comparison, not of two NaN tables


@pytest.mark.parametrize("name", NAMES)
def test_fmi3_arrays_hold_the_fmi2_values(fmi_dir: Path, name: str, tmp_path: Path) -> None:
    two = _instance(fmu_file(name, fmi_dir, "python"), tmp_path, "fmi2")
    three = _instance(fmu_file(name, fmi_dir, "python", fmi=3), tmp_path, "fmi3")
    try:
        for var in fmi3_variables(interface(name)):
            kind = var.first.type
            get2 = {"Real": two.getReal, "Integer": two.getInteger,
                    "Boolean": two.getBoolean}[kind]
            get3 = {"Real": three.getFloat64, "Integer": three.getInt32,
                    "Boolean": three.getBoolean}[kind]
            expected = get2([e.vr for e in var.elements])
            got = get3([var.vr], nValues=var.size) if kind != "Boolean" else get3([var.vr])
            if kind == "Boolean":
                expected = expected[:1]
            assert np.array_equal(np.array(got, dtype=float), np.array(expected, dtype=float),
                                  equal_nan=True), var.name
        time_name, time_vr = fmi3_time_variable(interface(name))
        assert three.getFloat64([time_vr]) == [0.0], time_name
    finally:
        for fmu in (two, three):
            fmu.terminate()
            fmu.freeInstance()


@pytest.mark.parametrize("name", NAMES)
def test_fmi3_simulates_as_fmi2(fmi_dir: Path, name: str) -> None:
    table = interface(name)
    h = table.default_step or 1e-3
    kwargs = {"stop_time": 10 * h, "step_size": h, "output_interval": h}
    two = fmpy.simulate_fmu(str(fmu_file(name, fmi_dir, "python")), **kwargs)
    three = fmpy.simulate_fmu(str(fmu_file(name, fmi_dir, "python", fmi=3)), **kwargs)
    assert len(three) == len(two) >= 10
    for column in two.dtype.names:
        assert np.array_equal(three[column], two[column], equal_nan=True), column


@pytest.mark.parametrize("name", ["QubeServo2", "PreviewController", "SignalSource"])
def test_fmi3_state_round_trip(fmi_dir: Path, name: str, tmp_path: Path) -> None:
    table = interface(name)
    h = table.default_step or 1e-3
    signals = [v.vr for v in table.variables()
               if v.causality in ("output", "local") and v.type == "Real"]
    inputs = [v.vr for v in table.variables() if v.causality == "input" and v.type == "Real"]
    fmu = _instance(fmu_file(name, fmi_dir, "python", fmi=3), tmp_path, "fmi3")

    def run(k0: int, n: int) -> list[list[float]]:
        out = []
        for k in range(k0, k0 + n):
            fmu.setFloat64(inputs, [_input("Real", k, i) for i in range(len(inputs))])
            fmu.doStep(k * h, h)
            out.append(fmu.getFloat64(signals))
        return out

    try:
        run(0, 4)
        state = fmu.getFMUState()
        serialized = fmu.serializeFMUState(state)
        first = run(4, 4)
        fmu.setFMUState(state)
        assert run(4, 4) == first  # restored in memory: every bit
        restored = fmu.deserializeFMUState(serialized)
        fmu.setFMUState(restored)
        assert run(4, 4) == first  # restored from bytes: every bit
        fmu.freeFMUState(state)
        fmu.freeFMUState(restored)
    finally:
        fmu.terminate()
        fmu.freeInstance()


def test_fmi3_nan_input_is_fmi3_error_and_changes_nothing(fmi_dir: Path,
                                                          tmp_path: Path) -> None:
    table = interface("QubeServo2")
    vr = {v.name: v.vr for v in table.variables()}
    log: list[str] = []
    fmu = _instance(fmu_file("QubeServo2", fmi_dir, "python", fmi=3), tmp_path, "fmi3", log)
    try:
        fmu.setFloat64([vr["v_m"]], [2.0])
        fmu.doStep(0.0, 1e-3)
        before = fmu.getFloat64([vr["theta"], vr["omega"], vr["v_applied"]])
        fmu.setFloat64([vr["v_m"]], [math.nan])
        with pytest.raises(FMICallException) as caught:
            fmu.doStep(1e-3, 1e-3)
        assert caught.value.status == 3  # fmi3Error, not fmi3Discard or fmi3Fatal
        assert any(line.startswith("3:") and "input v_m = nan" in line for line in log), log
        assert fmu.getFloat64([vr["theta"], vr["omega"], vr["v_applied"]]) == before
        fmu.setFloat64([vr["v_m"]], [2.0])  # the instance goes on
        fmu.doStep(1e-3, 1e-3)
        assert fmu.getFloat64([vr["omega"]]) != before[1:2]
    finally:
        fmu.terminate()
        fmu.freeInstance()


def test_fmi3_bad_value_reference_is_refused_and_logged(fmi_dir: Path,
                                                        tmp_path: Path) -> None:
    table = interface("SignalSource")
    log: list[str] = []
    fmu = _instance(fmu_file("SignalSource", fmi_dir, "python", fmi=3), tmp_path, "fmi3", log)
    element = next(v for v in fmi3_variables(table) if v.size > 1).vr + 1
    try:
        # pythonfmu3 returns fmi3OK for these (an exception would be fmi3Fatal): nothing is
        # set, the bad reference reads NaN and the refusal is logged with fmi3Error
        assert math.isnan(fmu.getFloat64([9999])[0])
        assert math.isnan(fmu.getFloat64([element])[0])
        fmu.setFloat64([9999], [1.0])
        assert [line.split(":")[0] for line in log] == ["3", "3", "3"], log
        assert "not a variable" in log[1] and "no variable with value reference 9999" in log[2]
    finally:
        fmu.terminate()
        fmu.freeInstance()


def test_fmi3_script_points_the_slave_at_the_fmi3_binding() -> None:
    script = "from twodof.fmu.slave import TwodofSlave\n\n\nclass A(TwodofSlave):\n    pass\n"
    text = fmi3_script(script, "A")
    assert "from twodof.fmu.slave3 import TwodofSlave3 as TwodofSlave" in text
    assert text.rstrip().splitlines()[-2] == "class A(A, Fmi3Slave):"
    with pytest.raises(ValueError, match="no line"):
        fmi3_script("class A:\n    pass\n", "A")
