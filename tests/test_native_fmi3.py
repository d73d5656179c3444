"""The FMI 3.0 native FMUs: valid, run by fmpy, bit-equal to their FMI 2.0 twins, strict, clean.

Every built-in component's FMI 3.0 native FMU is built once per test run (all three
platforms, as the wheel carries them; ``conftest.once``), its FMI 2.0 twin is the session's
``fmu_dir/native`` one. The two share every line of C but the entry points
(``native/common/``), so stepped the same way they must agree bit for bit, at every step, in
every value (NaNs included): no tolerance.
"""

from __future__ import annotations

import ctypes
import math
import os
import shutil
import subprocess
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from native_harness import Slave
from twodof.fmu.builder import fmu_file
from twodof.fmu.native_builder import (
    FMI3_FUNCTIONS,
    FMI3_TARGETS,
    TARGETS,
    build_native_fmu,
    fmi2_guid,
    native_interface,
    sources_digest,
)
from twodof.models.components import COMPONENTS
from twodof.models.interface import Fmi3Variable, fmi3_time_variable, fmi3_variables

pytestmark = pytest.mark.fmu

NAMES = tuple(COMPONENTS)
HOST3 = Path(__file__).resolve().parent / "native_host" / "host3.c"
STEPS = 200  # per run: enough to drive every actuator into its limits (20 sin(0.05 k + i))
ERROR = 3  # fmi3Error (= fmi2Error)


@pytest.fixture(scope="session")
def fmi3_dir(fmu_dir: Path) -> Path:
    """Every built-in component's FMI 3.0 native FMU (3 platforms): the session's."""
    return fmu_file(NAMES[0], fmu_dir, "native", 3).parent


def _fmi3(fmi3_dir: Path, name: str) -> Path:
    return fmi3_dir / f"{name}.fmu"


def _layout(name: str) -> tuple[Fmi3Variable, ...]:
    return fmi3_variables(native_interface(name))


def _step_size(name: str) -> float:
    step = native_interface(name).default_step
    assert step is not None
    return step


def _inputs(name: str) -> list[int]:
    return [v.vr for v in _layout(name) if v.causality == "input"]


def _signal(k: int, n: int) -> list[float]:
    """Return the inputs at step k: large enough to saturate every actuator, varied."""
    return [20.0 * math.sin(0.05 * k + i) for i in range(n)]


def _bits(values: list[float]) -> bytes:
    """Return the bytes of doubles: equal bytes are equal bits, NaNs included."""
    return np.asarray(values, dtype=np.float64).tobytes()


class Slave3:
    """One instance of an FMI 3.0 FMU through fmpy's ``FMU3Slave``, logging into a list."""

    def __init__(self, path: Path, tmp: Path, name: str = "inst", initialize: bool = True):
        self.md = fmpy.read_model_description(str(path))
        unzip = tmp / f"fmi3_{path.stem}"
        if not unzip.exists():
            fmpy.extract(str(path), str(unzip))
        self.messages: list[tuple[int, str]] = []
        self.fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=str(unzip),
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(loggingOn=True, logMessage=self._log)
        self.layout = _layout(self.md.coSimulation.modelIdentifier)
        if initialize:
            self.fmu.enterInitializationMode(startTime=0.0)
            self.fmu.exitInitializationMode()

    def _log(self, env: Any, status: int, category: bytes, message: bytes) -> None:
        self.messages.append((status, message.decode()))

    def floats(self) -> list[float]:
        """Every Float64 value (arrays flattened), in value-reference order: FMI 2.0's Reals."""
        variables = [v for v in self.layout if v.fmi3_type == "Float64"]
        return self.fmu.getFloat64([v.vr for v in variables], sum(v.size for v in variables))

    def ints(self) -> list[int]:
        variables = [v for v in self.layout if v.fmi3_type == "Int32"]
        return self.fmu.getInt32([v.vr for v in variables], sum(v.size for v in variables))

    def step(self, k: int, h: float, inputs: list[int]) -> tuple[bool, bool, bool, float]:
        self.fmu.setFloat64(inputs, _signal(k, len(inputs)))
        return self.fmu.doStep(k * h, h)

    def error(self) -> str:
        """Return the one error message in the log."""
        errors = [text for status, text in self.messages if status == ERROR]
        assert len(errors) == 1, self.messages
        return errors[0]

    def close(self) -> None:
        self.fmu.freeInstance()


def _status(call: Any) -> int:
    """Return the FMI status of a call through fmpy (which raises on error)."""
    try:
        call()
    except FMICallException as exc:
        return int(exc.status)
    return 0


def _raw_do_step(slave: Slave3) -> Any:
    """fmi3DoStep of the slave's library as a ctypes function of its own (status, no raise)."""
    proto = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double,
                             ctypes.c_bool, *[ctypes.POINTER(ctypes.c_bool)] * 3,
                             ctypes.POINTER(ctypes.c_double))
    return proto(("fmi3DoStep", slave.fmu.dll))


@pytest.fixture
def slave3(fmi3_dir: Path, tmp_path: Path) -> Iterator[Any]:
    """Make FMI 3.0 instances of a component, freed at the end of the test."""
    made: list[Slave3] = []

    def make(name: str, initialize: bool = True) -> Slave3:
        made.append(Slave3(_fmi3(fmi3_dir, name), tmp_path, f"inst{len(made)}", initialize))
        return made[-1]

    yield make
    for slave in made:
        slave.close()


# -- 1. the FMU files -------------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_fmi3_fmu_validates_and_declares_the_shared_layout(fmi3_dir: Path, name: str) -> None:
    path = _fmi3(fmi3_dir, name)
    assert validate_fmu(str(path)) == []
    md = fmpy.read_model_description(str(path))
    assert md.fmiVersion == "3.0"
    assert md.guid == fmi2_guid(name)  # the instantiationToken is the FMI 2.0 GUID
    declared = {v.name: (v.valueReference, v.type, [int(d.start) for d in v.dimensions])
                for v in md.modelVariables}
    expected = {v.name: (v.vr, v.fmi3_type, list(v.dimensions)) for v in _layout(name)}
    time_name, time_vr = fmi3_time_variable(native_interface(name))
    expected[time_name] = (time_vr, "Float64", [])
    assert declared == expected
    with zipfile.ZipFile(path) as zf:
        names = set(zf.namelist())
        record = zf.read("resources/twodof_fmu.json").decode()
    for folder, suffix in FMI3_TARGETS.values():
        assert f"binaries/{folder}/{name}{suffix}" in names
    assert "sources/buildDescription.xml" in names
    assert '"fmi_version": 3' in record and sources_digest(name, fmi_version=3) in record


@pytest.mark.parametrize("name", NAMES)
def test_fmi3_library_exports_every_fmi3_function(fmi3_dir: Path, tmp_path: Path,
                                                  name: str) -> None:
    with zipfile.ZipFile(_fmi3(fmi3_dir, name)) as zf:
        (tmp_path / f"{name}.so").write_bytes(zf.read(f"binaries/x86_64-linux/{name}.so"))
        dll = zf.read(f"binaries/x86_64-windows/{name}.dll")
    library = ctypes.CDLL(str(tmp_path / f"{name}.so"))
    assert [f for f in FMI3_FUNCTIONS if not hasattr(library, f)] == []
    pefile = pytest.importorskip("pefile")
    exports = {s.name.decode() for s in pefile.PE(data=dll).DIRECTORY_ENTRY_EXPORT.symbols
               if s.name}
    assert exports == set(FMI3_FUNCTIONS)


def test_fmi3_build_is_byte_identical(fmi3_dir: Path, tmp_path: Path) -> None:
    first = _fmi3(fmi3_dir, "PDController").read_bytes()
    again = build_native_fmu("PDController", tmp_path, tuple(TARGETS), fmi_version=3)
    assert again.read_bytes() == first


def test_fmi_version_other_than_2_or_3_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="fmi_version = 4: a native FMU is FMI 2 or 3"):
        build_native_fmu("PDController", tmp_path, fmi_version=4)
    assert list(tmp_path.iterdir()) == []


# -- 2. fmpy runs it, and it computes what its FMI 2.0 twin computes ------------------------


@pytest.mark.parametrize("name", NAMES)
def test_simulate_fmu_runs_it_as_its_fmi2_twin(fmi3_dir: Path, fmu_dir: Path, name: str) -> None:
    h = _step_size(name)
    names = [v.name for v in _layout(name) if v.causality == "input"]
    times = np.arange(21) * h
    signal = np.zeros(len(times), dtype=[("time", np.float64)]
                      + [(n, np.float64) for n in names])
    signal["time"] = times
    for i, n in enumerate(names):
        signal[n] = 20.0 * np.sin(50.0 * times + i)
    runs = [fmpy.simulate_fmu(str(path), stop_time=20 * h, output_interval=h,
                              input=signal if names else None)
            for path in (_fmi3(fmi3_dir, name), fmu_file(name, fmu_dir, "native"))]
    fmi3, fmi2 = runs
    assert fmi3.dtype.names == fmi2.dtype.names and len(fmi3) == len(fmi2) == 21
    assert fmi3.tobytes() == fmi2.tobytes()


@pytest.mark.parametrize("name", NAMES)
def test_every_value_equals_the_fmi2_twin_at_every_step(fmu_dir: Path, slave3: Any,
                                                        tmp_path: Path, name: str) -> None:
    h = _step_size(name)
    inputs = _inputs(name)
    fmi3 = slave3(name)
    fmi2 = Slave(fmu_file(name, fmu_dir, "native"), tmp_path, "twin")
    reals = [v.valueReference for v in fmi2.md.modelVariables if v.type == "Real"]
    ints = [v.valueReference for v in fmi2.md.modelVariables if v.type == "Integer"]
    time_vr = fmi3_time_variable(native_interface(name))[1]
    try:
        for k in range(STEPS + 1):
            assert _bits(fmi3.floats()) == _bits(fmi2.fmu.getReal(reals)), (name, k)
            assert fmi3.ints() == fmi2.fmu.getInteger(ints), (name, k)
            # the time: the start, then the end of the last step, t + h as the FMU adds them
            assert fmi3.fmu.getFloat64([time_vr]) == [(k - 1) * h + h if k else 0.0]
            if k == STEPS:
                break
            assert fmi3.step(k, h, inputs) == (False, False, False, k * h + h)
            fmi2.fmu.setReal(inputs, _signal(k, len(inputs)))
            fmi2.fmu.doStep(k * h, h)
    finally:
        fmi2.close()


def test_an_array_parameter_is_set_and_read_in_one_call(fmu_dir: Path, slave3: Any,
                                                        tmp_path: Path) -> None:
    """SignalSource's ``amplitudes`` (16 values) and its FMI 2.0 elements hold the same values."""
    fmi3 = slave3("SignalSource", initialize=False)
    fmi3.fmu.enterInitializationMode(startTime=0.0)
    layout = {v.name: v for v in fmi3.layout}
    amplitudes, kind, n_sines = layout["amplitudes"], layout["kind"], layout["n_sines"]
    values = [0.5 * (i + 1) for i in range(amplitudes.size)]
    fmi3.fmu.setFloat64([amplitudes.vr], values)
    assert fmi3.fmu.getFloat64([amplitudes.vr], amplitudes.size) == values
    fmi3.fmu.exitInitializationMode()
    fmi2 = Slave(fmu_file("SignalSource", fmu_dir, "native"), tmp_path, "twin",
                 **{f"amplitudes[{i + 1}]": v for i, v in enumerate(values)})
    try:
        elements = [e.vr for e in amplitudes.elements]
        assert fmi2.fmu.getReal(elements) == values
        assert fmi3.fmu.getInt32([kind.vr, n_sines.vr]) == fmi2.fmu.getInteger([kind.vr,
                                                                                n_sines.vr])
        for k in range(20):
            fmi3.step(k, 0.002, [])
            fmi2.fmu.doStep(k * 0.002, 0.002)
            assert _bits(fmi3.floats()) == _bits(fmi2.fmu.getReal(
                [v.valueReference for v in fmi2.md.modelVariables if v.type == "Real"]))
    finally:
        fmi2.close()


# -- 3. FMU state ---------------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_state_get_set_serialize_round_trip_replays_bit_for_bit(slave3: Any, name: str) -> None:
    h = _step_size(name)
    inputs = _inputs(name)
    fmi3 = slave3(name)
    for k in range(50):
        fmi3.step(k, h, inputs)
    saved = fmi3.fmu.getFMUState()
    data = fmi3.fmu.serializeFMUState(saved)
    copy = fmi3.fmu.deserializeFMUState(data)
    first = []
    for k in range(50, 100):
        fmi3.step(k, h, inputs)
        first.append(_bits(fmi3.floats()))
    for state in (saved, copy):
        fmi3.fmu.setFMUState(state)
        again = []
        for k in range(50, 100):
            fmi3.step(k, h, inputs)
            again.append(_bits(fmi3.floats()))
        assert again == first
    assert fmi3.fmu.serializeFMUState(copy) == data
    fmi3.fmu.freeFMUState(saved)
    fmi3.fmu.freeFMUState(copy)
    assert [m for m in fmi3.messages if m[0] >= ERROR] == []


def test_a_serialized_fmi3_state_is_a_state_of_the_fmi2_twin(fmu_dir: Path, slave3: Any,
                                                            tmp_path: Path) -> None:
    """One layout and one GUID: the FMI 2.0 FMU resumes where its FMI 3.0 twin left off."""
    inputs = _inputs("QubeServo2")
    fmi3 = slave3("QubeServo2")
    for k in range(30):
        fmi3.step(k, 0.002, inputs)
    data = fmi3.fmu.serializeFMUState(fmi3.fmu.getFMUState())
    fmi2 = Slave(fmu_file("QubeServo2", fmu_dir, "native"), tmp_path, "twin")
    reals = [v.valueReference for v in fmi2.md.modelVariables if v.type == "Real"]
    try:
        fmi2.fmu.setFMUstate(fmi2.fmu.deSerializeFMUstate(data))
        for k in range(30, 60):
            fmi3.step(k, 0.002, inputs)
            fmi2.fmu.setReal(inputs, _signal(k, len(inputs)))
            fmi2.fmu.doStep(k * 0.002, 0.002)
            assert _bits(fmi3.floats()) == _bits(fmi2.fmu.getReal(reals))
    finally:
        fmi2.close()


@pytest.mark.parametrize("name", [n for n in NAMES if _inputs(n)])
def test_a_nan_input_is_fmi3error_and_set_fmu_state_recovers(slave3: Any, name: str) -> None:
    h = _step_size(name)
    inputs = _inputs(name)
    fmi3, clean = slave3(name), slave3(name)
    for k in range(10):
        fmi3.step(k, h, inputs)
        clean.step(k, h, inputs)
    saved = fmi3.fmu.getFMUState()
    fmi3.fmu.setFloat64(inputs, [math.nan] * len(inputs))
    # the raw call (fmpy raises before handing back the out arguments)
    flags = [ctypes.c_bool(True) for _ in range(3)]
    reached = ctypes.c_double(-1.0)
    assert _raw_do_step(fmi3)(fmi3.fmu.component, 10 * h, h, True,
                              *(ctypes.byref(f) for f in flags), ctypes.byref(reached)) == ERROR
    assert reached.value == 9 * h + h  # the end of the last step that succeeded
    name_of = {v.vr: v.name for v in fmi3.layout}
    assert f"input {name_of[inputs[0]]} = nan at t = " in fmi3.error()
    assert "is not finite" in fmi3.error()
    # the error state: stepping on is refused until a state is set
    assert _status(lambda: fmi3.fmu.doStep(10 * h, h)) == ERROR
    fmi3.fmu.setFMUState(saved)
    fmi3.fmu.freeFMUState(saved)
    for k in range(10, 30):
        fmi3.step(k, h, inputs)
        clean.step(k, h, inputs)
        assert _bits(fmi3.floats()) == _bits(clean.floats())


# -- 4. bad calls: fmi3Error, one message naming what is wrong --------------------------------


def _one_error(slave: Slave3, call: Any) -> str:
    """Run a call that must fail with fmi3Error; return its one message, reset the instance."""
    slave.messages.clear()
    assert _status(call) == ERROR
    text = slave.error()
    assert "\n" not in text and text.startswith(f"{slave.fmu.instanceName}: ")
    slave.fmu.reset()
    slave.fmu.enterInitializationMode(startTime=0.0)
    slave.fmu.exitInitializationMode()
    return text


def test_bad_value_references_and_nvalues_are_fmi3error(slave3: Any) -> None:
    plant, preview = slave3("QubeServo2"), slave3("PreviewController")
    phi = next(v for v in preview.layout if v.name == "phi")
    theta = next(v for v in plant.layout if v.name == "theta")
    counts = next(v for v in plant.layout if v.name == "encoder_counts")
    v_m = next(v for v in plant.layout if v.name == "v_m")
    time_name, time_vr = fmi3_time_variable(native_interface("QubeServo2"))
    cases = [
        (plant, lambda: plant.fmu.getFloat64([999]),
         "fmi3GetFloat64: no variable with value reference 999 (valid value references: 0 to "
         f"{time_vr})"),
        (preview, lambda: preview.fmu.getFloat64([phi.vr + 1]),
         f"fmi3GetFloat64: no variable with value reference {phi.vr + 1}: it is element 2 of the "
         f"array phi (value reference {phi.vr})"),
        (preview, lambda: preview.fmu.getFloat64([phi.vr], 1),
         f"fmi3GetFloat64: nValues = 1, but the value references give {phi.size}"),
        (plant, lambda: plant.fmu.setFloat64([v_m.vr], [1.0, 2.0]),
         "fmi3SetFloat64: nValues = 2, but the value references give 1"),
        (plant, lambda: plant.fmu.getInt32([theta.vr]),
         f"fmi3GetInt32: variable theta (value reference {theta.vr}) is Float64, not Int32"),
        (plant, lambda: plant.fmu.getFloat64([counts.vr]),
         f"fmi3GetFloat64: variable encoder_counts (value reference {counts.vr}) is Int32, "
         "not Float64"),
        (plant, lambda: plant.fmu.setFloat64([time_vr], [1.0]),
         f"fmi3SetFloat64: variable {time_name} is the independent variable and cannot be set"),
        (plant, lambda: plant.fmu.setFloat64([theta.vr], [1.0]),
         "fmi3SetFloat64: variable theta is output and cannot be set"),
        (plant, lambda: plant.fmu.getFloat32([0]),
         "fmi3GetFloat32: no Float32 variable with value reference 0"),
        (plant, lambda: plant.fmu.doStep(0.0, -0.002), "doStep at t = 0.0 s failed"),
        (plant, lambda: plant.fmu.enterEventMode(),
         "fmi3EnterEventMode is not supported (hasEventMode is false)"),
        (plant, lambda: plant.fmu.enterStepMode(), "fmi3EnterStepMode is not supported"),
        (plant, lambda: plant.fmu.getOutputDerivatives([theta.vr], [1]),
         "fmi3GetOutputDerivatives is not supported (maxOutputDerivativeOrder is 0)"),
    ]
    for slave, call, expected in cases:
        assert expected in _one_error(slave, call)
    # a read of nothing is no error, nor of a type the FMU has none of
    assert plant.fmu.getFloat32([]) == [] and plant.fmu.getFloat64([]) == []


def test_event_mode_and_a_wrong_token_are_refused_at_instantiation(fmi3_dir: Path,
                                                                  tmp_path: Path) -> None:
    path = _fmi3(fmi3_dir, "PDController")
    unzip = tmp_path / "pd"
    fmpy.extract(str(path), str(unzip))
    md = fmpy.read_model_description(str(path))
    for token, event_mode, expected in (
            (md.guid, True, "eventModeUsed is true, but PDController has no event mode"),
            ("{wrong}", False, "wrong instantiationToken {wrong}")):
        messages: list[str] = []

        def log(env: Any, status: int, category: bytes, message: bytes,
                into: list[str] = messages) -> None:
            into.append(message.decode())

        fmu = FMU3Slave(guid=token, unzipDirectory=str(unzip), modelIdentifier="PDController",
                        instanceName="pd")
        with pytest.raises(Exception, match="Failed to instantiate FMU"):
            fmu.instantiate(eventModeUsed=event_mode, logMessage=log)
        assert len(messages) == 1 and expected in messages[0]
        fmu.freeLibrary()


# -- 5. AddressSanitizer ----------------------------------------------------------------------


def _gcc() -> str:
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("gcc is needed for the AddressSanitizer build")
    return gcc


@pytest.fixture(scope="module")
def asan_host3(tmp_path_factory: pytest.TempPathFactory, fmi3_dir: Path) -> Path:
    """tests/native_host/host3.c built with AddressSanitizer."""
    gcc = _gcc()
    work = tmp_path_factory.mktemp("asan_host3")
    with zipfile.ZipFile(_fmi3(fmi3_dir, "QubeServo2")) as zf:
        for header in ("fmi3FunctionTypes.h", "fmi3PlatformTypes.h"):
            (work / header).write_bytes(zf.read(f"sources/{header}"))
    host = work / "host3"
    subprocess.run([gcc, "-std=c99", "-g", "-fsanitize=address", "-fno-omit-frame-pointer",
                    "-Wall", "-Wextra", "-Werror", "-I", str(work), str(HOST3), "-o", str(host),
                    "-ldl", "-lm"], check=True, capture_output=True, text=True)
    return host


@pytest.mark.parametrize("name", NAMES)
def test_address_sanitizer_finds_no_error_and_no_leak_in_fmi3(fmi3_dir: Path, asan_host3: Path,
                                                              tmp_path: Path, name: str) -> None:
    gcc = _gcc()
    sources = tmp_path / "sources"
    sources.mkdir()
    with zipfile.ZipFile(_fmi3(fmi3_dir, name)) as zf:
        for entry in zf.namelist():
            if entry.startswith("sources/"):
                (sources / Path(entry).name).write_bytes(zf.read(entry))
    library = tmp_path / f"{name}.so"
    subprocess.run([gcc, "-std=c99", "-O1", "-g", "-fsanitize=address", "-fno-omit-frame-pointer",
                    "-shared", "-fPIC", "-Wall", "-Wextra", "-Werror", "-I", str(sources),
                    *sorted(str(p) for p in sources.glob("*.c")), "-o", str(library)],
                   check=True, capture_output=True, text=True)
    layout = _layout(name)
    reads = [f"{v.vr}*{v.size}" if v.dimensions else str(v.vr) for v in layout
             if v.fmi3_type == "Float64"]
    env = {**os.environ, "ASAN_OPTIONS": "detect_leaks=1:halt_on_error=1"}
    proc = subprocess.run([str(asan_host3), str(library), fmi2_guid(name), "200", "200",
                           repr(_step_size(name)), ",".join(map(str, _inputs(name))),
                           ",".join(reads)],
                          capture_output=True, text=True, env=env, timeout=600, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr[-4000:]
    assert "ERROR: AddressSanitizer" not in proc.stderr
    assert "LeakSanitizer" not in proc.stderr
    assert "200 cycles of 200 steps" in proc.stdout

