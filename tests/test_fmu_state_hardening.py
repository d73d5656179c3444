"""Crafted FMU states, rejected steps and bad value references, on both backends via fmpy.

A state that is not one of the FMU (bytes cut short or padded, another FMU, another format
version, GUID or interface, a NaN gain, a parameter outside its range, a NaN in the model's
own state, a model state that does not fit its parameters) is refused with a log line that
names the function and the problem, and the instance goes on exactly as before.

What the two backends can return differs, and the tests say so: the native FMUs refuse with
fmi2Error. pythonfmu 0.7 turns every Python exception into fmi2Fatal (and then releases the
Python instance), and its only other statuses are fmi2OK and -- for a ``do_step`` that
returns False -- fmi2Discard; so a pythonfmu FMU refuses a state or a bad value reference
with fmi2OK and an fmi2Error log line, changing nothing, and rejects a step (a NaN input among
them) with fmi2Discard. Neither backend ever returns fmi2Fatal here.
"""

from __future__ import annotations

import ctypes
import json
import math
import struct
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from native_harness import Slave, fmi_status
from twodof.fmu.builder import fmu_file

pytestmark = pytest.mark.fmu

BACKENDS = ("native", "python")
ALL = ("QubeServo2", "PDController", "CNFController", "BeltServoPlant",
       "Switching2DOFController", "ArmRobotPlant", "PreviewController", "FaultInjector")
FOUR = ("QubeServo2", "PDController", "CNFController", "PreviewController")
ERROR, DISCARD, OK = 3, 2, 0

#: Per component: a gain to set NaN, a parameter outside its range (value, range text), and
#: a value the model state holds -- (variable, its field in the native state, its index in
#: the Python model state).
GAINS = {"QubeServo2": "R_m", "PDController": "Kp", "CNFController": "K[1]",
         "PreviewController": "K2.A"}
OUT_OF_RANGE = {"QubeServo2": ("R_m", -1.0, "[1e-300, inf]"),
                "PDController": ("omega_f", 0.0, "[1e-12, inf]"),
                "CNFController": ("beta", -0.5, "[0.0, inf]"),
                "PreviewController": ("q", 24, "[0, 23]")}
HELD = {"QubeServo2": ("omega", "plant.x[1]", 1), "PDController": ("ydot_f", "v_prev", 1),
        "CNFController": ("alpha0", "alpha0", 7), "PreviewController": ("r", "r_hist[0]", 0)}
#: An Integer parameter, where the component has one.
INTEGERS = {"QubeServo2": "encoder_counts", "PreviewController": "q"}

#: pythonfmu instances that said fmi2Fatal: no call is allowed after it, and pythonfmu 0.7 may
#: crash in fmi2FreeInstance then; they are kept alive and never freed
_FATAL: list[Slave] = []

# the native snapshot header (common/twodof_instance.h, TwodofSnapshot)
HEADER = struct.Struct("<IIQ48sQQQIId")
VERSION_AT, GUID_AT = 4, 16


@pytest.fixture(scope="module")
def unzip(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Where the FMUs are extracted, once for the module."""
    return tmp_path_factory.mktemp("state_hardening")


@pytest.fixture
def opened(fmu_dir: Path, unzip: Path) -> Iterator[Callable[..., Slave]]:
    """Open instances of built FMUs (``fmu_dir``: both backends); close them afterwards."""
    slaves: list[Slave] = []

    def open_slave(name: str, backend: str, initialize: bool = True, **parameters: Any) -> Slave:
        slave = Slave(fmu_file(name, fmu_dir, backend), unzip, initialize=initialize,
                      **parameters)
        slaves.append(slave)
        return slave

    yield open_slave
    for slave in slaves:
        if any(status == 4 for status, _ in slave.messages):
            _FATAL.append(slave)
        else:
            slave.close()


def _step_size(slave: Slave) -> float:
    return float(slave.md.defaultExperiment.stepSize)


def _inputs(slave: Slave) -> list[str]:
    return [v.name for v in slave.md.modelVariables
            if v.causality == "input" and v.type == "Real"]


def _recorded(slave: Slave) -> list[str]:
    return [v.name for v in slave.md.modelVariables
            if v.causality in ("output", "local") and v.type == "Real"]


def _run(slave: Slave, k0: int, n: int) -> bytes:
    """Run steps k0 .. k0 + n - 1 (inputs depending on k); return every output as bytes."""
    h = _step_size(slave)
    rows = []
    for k in range(k0, k0 + n):
        slave.set(**{name: 0.5 * math.sin(0.3 * k + i) + 0.2 * i
                     for i, name in enumerate(_inputs(slave))})
        slave.fmu.doStep(k * h, h)
        rows.append(slave.get(*_recorded(slave)))
    return np.asarray(rows, dtype=float).tobytes()  # compared to the bit, NaN included


def _errors(slave: Slave) -> list[str]:
    return [text for status, text in slave.messages if status == ERROR]


def _saved(slave: Slave) -> tuple[Any, bytes, bytes]:
    """Run 10 steps, save the state; return it, its bytes and the next 10 steps from it."""
    _run(slave, 0, 10)
    state = slave.fmu.getFMUstate()
    blob = slave.fmu.serializeFMUstate(state)
    continuation = _run(slave, 10, 10)
    slave.fmu.setFMUstate(state)
    return state, blob, continuation


# -- a valid state still restores to the bit --------------------------------------------------


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name", ALL)
def test_a_valid_state_restores_bit_identically(opened: Callable[..., Slave], backend: str,
                                                name: str) -> None:
    slave = opened(name, backend)
    state, blob, continuation = _saved(slave)
    assert _run(slave, 10, 10) == continuation
    restored = slave.fmu.deSerializeFMUstate(blob)
    assert slave.fmu.serializeFMUstate(restored) == blob
    slave.fmu.setFMUstate(restored)
    assert _run(slave, 10, 10) == continuation
    assert _errors(slave) == []
    slave.fmu.freeFMUstate(state)
    slave.fmu.freeFMUstate(restored)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_state_holding_the_fault_injectors_nan_restores(opened: Callable[..., Slave],
                                                          backend: str) -> None:
    slave = opened("FaultInjector", backend, nan_at_step=3)
    _run(slave, 0, 4)
    assert math.isnan(slave.get("y")[0])  # the NaN is in the saved model state
    blob = slave.fmu.serializeFMUstate(slave.fmu.getFMUstate())
    continuation = _run(slave, 4, 5)
    slave.fmu.setFMUstate(slave.fmu.deSerializeFMUstate(blob))
    assert _run(slave, 4, 5) == continuation
    assert _errors(slave) == []


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_state_of_initialization_mode_restores_and_a_changed_output_is_refused(
        opened: Callable[..., Slave], backend: str) -> None:
    slave = opened("QubeServo2", backend, initialize=False, R_m=4.2)
    blob = slave.fmu.serializeFMUstate(slave.fmu.getFMUstate())
    slave.set(R_m=7.0)
    slave.fmu.setFMUstate(slave.fmu.deSerializeFMUstate(blob))
    assert slave.get("R_m") == [4.2]
    crafted = _with_value(backend, slave, blob, "theta", 0.5)
    _assert_refused(slave, backend, crafted, "output theta = 0.5 before initialization, "
                                             "where it has its start value 0.0")
    slave.fmu.exitInitializationMode()  # the instance is where it was: R_m = 4.2
    assert _run(slave, 0, 10) == _run(opened("QubeServo2", backend, R_m=4.2), 0, 10)


# -- crafted states ---------------------------------------------------------------------------


def _native_layout(blob: bytes) -> tuple[int, int]:
    """Offsets of the values and of the model state in a native snapshot."""
    n_values, n_quantizers = HEADER.unpack_from(blob)[4:6]
    model = HEADER.size + 8 * (n_values + n_quantizers)
    return HEADER.size, (model + 15) // 16 * 16


def _with_value(backend: str, slave: Slave, blob: bytes, name: str, value: float) -> bytes:
    """Return the state ``blob`` with variable ``name`` changed to ``value``."""
    vr = slave.vr[name]
    if backend == "native":
        values, _ = _native_layout(blob)
        at = values + 8 * vr
        return blob[:at] + struct.pack("<d", value) + blob[at + 8:]
    state = json.loads(blob)
    state["values"][vr] = value
    return json.dumps(state).encode()


def _with_nan_in_model(backend: str, slave: Slave, blob: bytes, name: str) -> bytes:
    """Return ``blob`` with NaN in its model state where it holds a value (HELD)."""
    variable, _, index = HELD[name]
    if backend == "native":
        _, model = _native_layout(blob)
        held = struct.pack("<d", slave.get(variable)[0])
        at = blob.index(held, model)
        return blob[:at] + struct.pack("<d", math.nan) + blob[at + 8:]
    state = json.loads(blob)
    assert state["model"][index] == slave.get(variable)[0]
    state["model"][index] = math.nan
    return json.dumps(state).encode()


def _with_header(backend: str, blob: bytes, **entries: Any) -> bytes:
    """Return the state ``blob`` with header entries replaced (native: bits flipped)."""
    if backend == "native":
        out = bytearray(blob)
        for at, value in entries.items():
            out[int(at[1:])] ^= value  # "_4": flip bits of byte 4
        return bytes(out)
    state = json.loads(blob)
    state.update(entries)
    return json.dumps(state).encode()


def _edited(backend: str, slave: Slave, blob: bytes, edit: Callable[[dict[str, Any]], None]
            ) -> bytes:
    assert backend == "python"
    state = json.loads(blob)
    edit(state)
    return json.dumps(state).encode()


Craft = Callable[[str, str, Slave, bytes, bytes], tuple[bytes, str]]


def _other(name: str) -> str:
    return "PDController" if name != "PDController" else "QubeServo2"


#: kind → (backends, craft(backend, name, slave, blob, other FMU's blob) → (bytes, words of
#: the message)), the words with {name} and {size} filled in.
CRAFTS: dict[str, tuple[tuple[str, ...], Craft]] = {
    "truncated": (BACKENDS, lambda b, n, s, blob, other: (
        blob[:40], "40 bytes, a state of {name} has {size}" if b == "native"
        else "40 bytes are not a serialized state of {name}: not UTF-8 JSON")),
    "padded": (BACKENDS, lambda b, n, s, blob, other: (
        blob + bytes(16), "bytes (header: {size}), a state of {name} has {size}" if b == "native"
        else "not UTF-8 JSON (Extra data")),
    "other_fmu": (BACKENDS, lambda b, n, s, blob, other: (
        other, "a state of another FMU or build (GUID" if b == "native"
        else f"a state of '{_other(n)}'; this FMU is {{name}}")),
    "format_tag": (BACKENDS, lambda b, n, s, blob, other: (
        _with_header(b, blob, **({"_0": 0x20} if b == "native" else {"format": "x"})),
        "without the twodof state tag" if b == "native" else "no twodof FMU state")),
    "format_version": (BACKENDS, lambda b, n, s, blob, other: (
        _with_header(b, blob, **({f"_{VERSION_AT}": 0x02} if b == "native" else {"version": 1})),
        "state format version 3; this {name} reads version 1" if b == "native"
        else "state format version 1; this {name} reads version 2")),
    "other_build": (BACKENDS, lambda b, n, s, blob, other: (
        _with_header(b, blob, **({f"_{GUID_AT + 3}": 0x01} if b == "native"
                                 else {"interface": "0123456789abcdef"})),
        "a state of another FMU or build (GUID" if b == "native"
        else "a state of another interface of {name}")),
    "other_twodof": (("python",), lambda b, n, s, blob, other: (
        _with_header(b, blob, twodof="0.0.1"), "a state of twodof '0.0.1'; this {name} is")),
    "value_count": (("python",), lambda b, n, s, blob, other: (
        _edited(b, s, blob, lambda st: st.update(values=st["values"][:-1])),
        f"{len(s.vr) - 1} values, a state of {{name}} has {len(s.vr)}")),
    "model_state_length": (("python",), lambda b, n, s, blob, other: (
        _edited(b, s, blob, lambda st: st["model"].append(0.0)),
        "numbers, {name} has")),
    "nan_gain": (BACKENDS, lambda b, n, s, blob, other: (
        _with_value(b, s, blob, GAINS[n], math.nan), f"parameter {GAINS[n]} = nan is not finite")),
    "parameter_out_of_range": (BACKENDS, lambda b, n, s, blob, other: (
        _with_value(b, s, blob, OUT_OF_RANGE[n][0], OUT_OF_RANGE[n][1]),
        "parameter {} = {} is outside its range {}".format(*OUT_OF_RANGE[n]))),
    "nan_in_model_state": (BACKENDS, lambda b, n, s, blob, other: (
        _with_nan_in_model(b, s, blob, n),
        f"model state {HELD[n][1]} = nan is not finite" if b == "native"
        else f"model state[{HELD[n][2]}] = nan is not finite")),
}
#: kinds for some components only
SPECIAL: dict[tuple[str, str], tuple[tuple[str, ...], Craft]] = {
    **{(name, "not_an_integer"): (BACKENDS, lambda b, n, s, blob, other: (
        _with_value(b, s, blob, INTEGERS[n], 2.5),
        f"variable {INTEGERS[n]} = 2.5 is not an Integer value")) for name in INTEGERS},
    ("QubeServo2", "calculated_parameter"): (BACKENDS, lambda b, n, s, blob, other: (
        _with_value(b, s, blob, "J_eq", 1.0),
        "calculated parameter J_eq = 1.0, the parameters give ")),
    # a native state keeps the design it was built with: another R_m does not fit the plant
    # (the Python slave builds its model from the parameters of the state, so there it is
    # simply a state with another R_m)
    ("QubeServo2", "design_mismatch"): (("native",), lambda b, n, s, blob, other: (
        _with_value(b, s, blob, "R_m", 4.2), "model state plant.A[3] = ")),
}


def _cases() -> list[Any]:
    cases = []
    for name in FOUR:
        kinds = [(kind, spec) for kind, spec in CRAFTS.items()]
        kinds += [(kind, spec) for (who, kind), spec in SPECIAL.items() if who == name]
        for kind, (backends, _) in kinds:
            cases += [pytest.param(backend, name, kind, id=f"{backend}-{name}-{kind}")
                      for backend in backends]
    return cases


def _craft(name: str, kind: str) -> Craft:
    return SPECIAL[(name, kind)][1] if (name, kind) in SPECIAL else CRAFTS[kind][1]


def _assert_refused(slave: Slave, backend: str, crafted: bytes, words: str) -> None:
    """``crafted`` is refused with one error naming the function and ``words``."""
    slave.messages.clear()
    if backend == "native":
        assert fmi_status(lambda: slave.fmu.deSerializeFMUstate(crafted)) == ERROR
        (error,) = _errors(slave)
        assert error.startswith("inst: fmi2DeSerializeFMUstate: not a serialized state of this "
                                "FMU: "), error
        assert words in error and "\n" not in error, error
        # the same bytes written into a state block are refused by fmi2SetFMUstate
        state = slave.fmu.getFMUstate()
        size = len(slave.fmu.serializeFMUstate(state))
        if len(crafted) == size:
            ctypes.memmove(state.value, crafted, size)
            slave.messages.clear()
            assert fmi_status(lambda: slave.fmu.setFMUstate(state)) == ERROR
            (error,) = _errors(slave)
            assert error.startswith("inst: fmi2SetFMUstate: state refused: "), error
            if not words.startswith(("40 bytes", "bytes (header")):
                assert words in error, error
        slave.fmu.freeFMUstate(state)
    else:
        # pythonfmu 0.7 can only return fmi2OK here (an exception would be fmi2Fatal): the
        # bytes become a refused state, and fmi2SetFMUstate refuses it, logging why
        state = slave.fmu.deSerializeFMUstate(crafted)
        assert fmi_status(lambda: slave.fmu.setFMUstate(state)) == OK
        (error,) = _errors(slave)
        assert error.startswith("inst: fmi2SetFMUstate: state refused: "), error
        assert words in error and "\n" not in error, error
        slave.fmu.freeFMUstate(state)
    assert all(status != 4 for status, _ in slave.messages)


@pytest.mark.parametrize(("backend", "name", "kind"), _cases())
def test_a_crafted_state_is_refused_and_the_instance_goes_on(
        opened: Callable[..., Slave], backend: str, name: str, kind: str) -> None:
    slave = opened(name, backend)
    other = opened(_other(name), backend)
    other_blob = other.fmu.serializeFMUstate(other.fmu.getFMUstate())
    state, blob, continuation = _saved(slave)
    crafted, words = _craft(name, kind)(backend, name, slave, blob, other_blob)
    words = words.format(name=name, size=len(blob))
    assert crafted != blob
    _assert_refused(slave, backend, crafted, words)
    assert _run(slave, 10, 10) == continuation  # unchanged, and it steps on
    slave.fmu.freeFMUstate(state)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("index", [-1.0, 2.5])
def test_the_fault_injectors_step_count_must_be_a_count(opened: Callable[..., Slave],
                                                       backend: str, index: float) -> None:
    """Its model's own rule: the step index is a whole number >= 0 (y may be NaN)."""
    slave = opened("FaultInjector", backend)
    state, blob, continuation = _saved(slave)  # saved after 10 steps: step_index = 10
    if backend == "native":
        _, model = _native_layout(blob)
        at = blob.index(struct.pack("<d", 10.0), model)
        crafted = blob[:at] + struct.pack("<d", index) + blob[at + 8:]
    else:
        crafted = _edited(backend, slave, blob, lambda st: st["model"].__setitem__(0, index))
    _assert_refused(slave, backend, crafted,
                    f"model state step_index = {index!r} is not a number of steps")
    assert _run(slave, 10, 10) == continuation
    slave.fmu.freeFMUstate(state)


# -- rejected steps ---------------------------------------------------------------------------


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(("tau", "h"), [(0.01, 0.002), (0.01, 0.02)])
def test_a_step_other_than_tau_is_rejected_not_fatal(opened: Callable[..., Slave], backend: str,
                                                     tau: float, h: float) -> None:
    slave = opened("PreviewController", backend, tau=tau)
    twin = opened("PreviewController", backend, tau=tau)
    for s in (slave, twin):
        s.set(r=1.0, y=0.25)
    status = fmi_status(lambda: slave.fmu.doStep(0.0, h))
    assert status == (ERROR if backend == "native" else DISCARD)
    (text,) = [t for s, t in slave.messages if s == status]
    assert text == f"inst: doStep at t = 0.0 s failed: designed for tau = {tau} s but stepped " \
                   f"with {h} s"
    if backend == "native":
        return  # fmi2Error: the native instance is in the error state (tests/test_native*)
    # fmi2Discard changed nothing: the next step is the first step of an untouched twin
    slave.fmu.doStep(0.0, tau)
    twin.fmu.doStep(0.0, tau)
    assert slave.get("u", "u_fb", "u_ff", "e_R") == twin.get("u", "u_fb", "u_ff", "e_R")


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("h", [0.0, -0.002, math.nan, math.inf])
def test_a_bad_step_size_is_rejected_not_fatal(opened: Callable[..., Slave], backend: str,
                                               h: float) -> None:
    slave = opened("QubeServo2", backend)
    slave.set(v_m=3.0)
    status = fmi_status(lambda: slave.fmu.doStep(0.0, h))
    assert status == (ERROR if backend == "native" else DISCARD)
    assert any(f"communication step size {h} must be > 0 and finite" in t
               for _, t in slave.messages)
    if backend == "python":
        slave.fmu.doStep(0.0, 0.002)
        assert slave.get("v_applied") == [3.0]


def test_a_pythonfmu_step_before_initialization_is_discarded(opened: Callable[..., Slave]
                                                             ) -> None:
    slave = opened("QubeServo2", "python", initialize=False)
    assert fmi_status(lambda: slave.fmu.doStep(0.0, 0.002)) == DISCARD
    slave.fmu.exitInitializationMode()
    slave.fmu.doStep(0.0, 0.002)


NATIVE_BAD_INPUT = [
    ("QubeServo2", "nan_input", {}), ("PDController", "nan_input", {}),
    ("CNFController", "nan_input", {}), ("PreviewController", "nan_input", {}),
    ("QubeServo2", "nan_parameter", {"R_m": math.nan}),
    ("PDController", "nan_parameter", {"Kp": math.nan}),
    ("CNFController", "nan_parameter", {"K[1]": math.nan}),
    ("PreviewController", "nan_parameter", {"K2.A": math.nan}),
    ("PreviewController", "nan_parameter", {"tau": math.nan}),
]


@pytest.mark.parametrize(("name", "kind", "parameters"), NATIVE_BAD_INPUT,
                         ids=[f"{n}-{k}-{'-'.join(p)}" for n, k, p in NATIVE_BAD_INPUT])
def test_native_bad_input_is_an_error_never_fatal(opened: Callable[..., Slave], name: str,
                                                  kind: str, parameters: dict[str, float]
                                                  ) -> None:
    slave = opened(name, "native", initialize=not parameters, **parameters)
    if parameters:
        assert fmi_status(slave.fmu.exitInitializationMode) == ERROR
        assert "is not finite" in slave.error()
        return
    slave.set(**{_inputs(slave)[-1]: math.nan})
    assert fmi_status(lambda: slave.fmu.doStep(0.0, _step_size(slave))) == ERROR
    assert "= nan at t = 0.0 s is not finite" in slave.error()


@pytest.mark.parametrize("name", FOUR)
def test_a_pythonfmu_nan_input_discards_the_step_and_changes_nothing(
        opened: Callable[..., Slave], name: str) -> None:
    """Under pythonfmu a step cannot be fmi2Error: it is fmi2Discard, the reason logged."""
    slave, twin = opened(name, "python"), opened(name, "python")
    _run(slave, 0, 5)
    _run(twin, 0, 5)
    bad = _inputs(slave)[-1]
    slave.set(**{bad: math.nan})
    slave.messages.clear()
    assert fmi_status(lambda: slave.fmu.doStep(5 * _step_size(slave), _step_size(slave))) \
        == DISCARD
    (error,) = [text for status, text in slave.messages if status == DISCARD]
    assert f"input {bad} = nan at t = " in error and "is not finite" in error
    assert all(status != 4 for status, _ in slave.messages)
    # nothing changed: with a good input again it goes on as its twin
    assert _run(slave, 5, 5) == _run(twin, 5, 5)


# -- bad value references ---------------------------------------------------------------------

REFERENCE_CALLS = [
    ("getReal", lambda s: s.fmu.getReal([9999]),
     "inst: fmi2GetReal: no variable with value reference 9999 (valid value references: 0 to "
     "15)"),
    ("getReal_unsigned", lambda s: s.fmu.getReal([2**32 - 1]),
     "inst: fmi2GetReal: no variable with value reference 4294967295 (valid value references: "
     "0 to 15)"),
    ("setReal", lambda s: s.fmu.setReal([9999], [1.0]),
     "inst: fmi2SetReal: no variable with value reference 9999 (valid value references: 0 to "
     "15)"),
    ("getInteger", lambda s: s.fmu.getInteger([16]),
     "inst: fmi2GetInteger: no variable with value reference 16 (valid value references: 0 to "
     "15)"),
    ("getBoolean", lambda s: s.fmu.getBoolean([100]),
     "inst: fmi2GetBoolean: no variable with value reference 100 (valid value references: 0 "
     "to 15)"),
    ("wrong_type", lambda s: s.fmu.getReal([9]),
     "inst: fmi2GetReal: variable encoder_counts (value reference 9) is Integer, not Real"),
    ("output", lambda s: s.fmu.setReal([12], [1.0]),
     "inst: fmi2SetReal: variable theta is output and cannot be set"),
    ("fixed", lambda s: s.fmu.setReal([0], [1.0]),
     "inst: fmi2SetReal: parameter R_m is fixed after initialization"),
]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(("call", "message"), [pytest.param(c, m, id=i)
                                               for i, c, m in REFERENCE_CALLS])
def test_a_bad_value_reference_is_an_error_with_its_range(
        opened: Callable[..., Slave], backend: str, call: Callable[[Slave], Any],
        message: str) -> None:
    slave = opened("QubeServo2", backend)
    theta = slave.get("theta_exact")
    # the native FMU says fmi2Error; pythonfmu 0.7 cannot (an exception is fmi2Fatal): it
    # logs the same error, changes nothing and says fmi2OK
    assert fmi_status(lambda: call(slave)) == (ERROR if backend == "native" else OK)
    assert _errors(slave) == [message]
    assert all(status != 4 for status, _ in slave.messages)
    assert slave.get("R_m", "theta_exact") == [8.4, *theta]  # nothing was set
    if backend == "python":  # and the pythonfmu instance goes on
        assert slave.fmu.getReal([9999, slave.vr["R_m"]])[1] == 8.4
        slave.fmu.doStep(0.0, 0.002)


def test_a_pythonfmu_getter_reads_nan_for_a_bad_reference(opened: Callable[..., Slave]) -> None:
    slave = opened("QubeServo2", "python")
    value = slave.fmu.getReal([slave.vr["R_m"], 9999])
    assert value[0] == 8.4 and math.isnan(value[1])
