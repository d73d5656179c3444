"""The third-party-style plant FMU ``dc_motor_deg`` (tests/plants), run through fmpy.

The FMU is a DC motor position servo written directly against the FMI 2.0 headers, with
outputs in degrees and rpm. Its fmi2DoStep is exact for an input held over the step, so
its samples match the closed-form step response to rounding, for any step sizes.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import calloc, free
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Discard,
    fmi2Error,
    fmi2LastSuccessfulTime,
)
from fmpy.model_description import ModelDescription

from plant_fmus import PLANTS, build_dc_motor_deg_fmu

K, TAU, V_MAX, OFFSET = 15.0, 0.05, 10.0, 12.5  # the FMU's start values


def closed_form(t: np.ndarray, v: float, theta0_deg: float = 0.0,
                k: float = K, tau: float = TAU, v_max: float = V_MAX,
                offset: float = OFFSET) -> tuple[np.ndarray, np.ndarray]:
    """Angle [deg] and speed [rpm] at times ``t`` from rest, for the voltage ``v`` held."""
    omega_ss = k * min(max(v, -v_max), v_max)
    em1 = np.expm1(-t / tau)  # exp(-t/tau) - 1
    theta = math.radians(theta0_deg) + omega_ss * (t + tau * em1)
    omega = -omega_ss * em1
    return np.degrees(theta) + offset, omega * 30.0 / math.pi


# -- fixtures ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def fmu_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_dc_motor_deg_fmu(tmp_path_factory.mktemp("plant_fmus"))


@pytest.fixture(scope="module")
def unzipped(fmu_path: Path) -> str:
    return fmpy.extract(str(fmu_path), unzipdir=str(fmu_path.parent / "dc_motor_deg"))


@pytest.fixture(scope="module")
def model(fmu_path: Path) -> ModelDescription:
    return fmpy.read_model_description(str(fmu_path), validate=True)


class Motor:
    """One instance of the FMU through fmpy's FMU2Slave, with its log messages recorded."""

    def __init__(self, unzipped: str, model: ModelDescription, guid: str | None = None
                 ) -> None:
        self.vr = {v.name: v.valueReference for v in model.modelVariables}
        # (status, category, message) of every logger call. The FMU formats its messages
        # itself and passes no variadic arguments, so a plain ctypes logger sees them whole
        # (fmpy's addLoggerProxy would replace a process-wide logger: not used here).
        self.messages: list[tuple[int, str, str]] = []
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.slave = FMU2Slave(guid=guid or model.guid, unzipDirectory=unzipped,
                               modelIdentifier="dc_motor_deg", instanceName="motor")
        self.time = 0.0

    def _log(self, env: object, name: bytes, status: int, category: bytes, message: bytes
             ) -> None:
        self.messages.append((status, category.decode(), message.decode()))

    def start(self, **parameters: float) -> Motor:
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        self.set(**parameters)
        self.slave.exitInitializationMode()
        self.time = 0.0
        return self

    def set(self, **values: float) -> None:
        if values:
            self.slave.setReal([self.vr[n] for n in values], list(values.values()))

    def get(self, *names: str) -> list[float]:
        return self.slave.getReal([self.vr[n] for n in names])

    def step(self, h: float) -> None:
        self.slave.doStep(self.time, h)
        self.time += h

    def run(self, v: float, h: float, n: int) -> np.ndarray:
        """Hold V = v for n steps of h; angle and speed at the n + 1 communication points."""
        self.set(V=v)
        out = [self.get("angle", "speed")]
        for _ in range(n):
            self.step(h)
            out.append(self.get("angle", "speed"))
        return np.array(out)

    def errors(self) -> list[str]:
        return [m for s, c, m in self.messages if s == fmi2Error and c == "logStatusError"]


@pytest.fixture
def motor(unzipped: str, model: ModelDescription) -> Iterator[Motor]:
    m = Motor(unzipped, model)
    m.slave.instantiate(callbacks=m.callbacks)
    yield m
    m.slave.freeInstance()


def assert_error(m: Motor, call: Callable[[], object], match: str) -> None:
    """``call()`` fails with fmi2Error (not fmi2Fatal) and logs a message matching ``match``."""
    before = len(m.errors())
    with pytest.raises(FMICallException) as info:
        call()
    assert info.value.status == fmi2Error
    new = m.errors()[before:]
    assert len(new) == 1, m.messages
    assert match in new[0]


# -- (1) the response is exact -------------------------------------------------------------

def test_constant_input_matches_the_closed_form(motor: Motor) -> None:
    h, n = 1e-3, 1000
    out = motor.start().run(3.0, h, n)
    angle, speed = closed_form(h * np.arange(n + 1), 3.0)
    np.testing.assert_allclose(out[:, 0], angle, rtol=1e-12, atol=0)
    np.testing.assert_allclose(out[:, 1], speed, rtol=1e-12, atol=0)
    assert out[-1, 1] == pytest.approx(45.0 * 30 / math.pi, rel=1e-8)  # K V = 45 rad/s


def test_variable_step_sizes_give_the_same_response(motor: Motor) -> None:
    rng = np.random.default_rng(0)
    motor.start(theta0=-30.0)
    motor.set(V=-2.0)
    times, samples = [0.0], [motor.get("angle", "speed")]
    for h in rng.uniform(1e-5, 2e-2, size=200):
        motor.step(float(h))
        times.append(motor.time)
        samples.append(motor.get("angle", "speed"))
    angle, speed = closed_form(np.array(times), -2.0, theta0_deg=-30.0)
    np.testing.assert_allclose(np.array(samples), np.column_stack([angle, speed]),
                               rtol=1e-12, atol=0)
    assert motor.slave.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(motor.time)


def test_fmpy_simulate_fmu_runs_the_plant(fmu_path: Path) -> None:
    signal = np.array([(0.0, 3.0), (1.0, 3.0)], dtype=[("time", np.float64), ("V", np.float64)])
    result = fmpy.simulate_fmu(str(fmu_path), stop_time=1.0, output_interval=1e-3,
                               input=signal, output=["angle", "speed"])
    angle, speed = closed_form(result["time"], 3.0)
    np.testing.assert_allclose(result["angle"], angle, rtol=1e-12, atol=0)
    np.testing.assert_allclose(result["speed"], speed, rtol=1e-12, atol=0)


# -- (2) initial outputs -------------------------------------------------------------------

def test_initial_outputs_are_the_sensor_offset_and_zero_speed(motor: Motor) -> None:
    motor.slave.setupExperiment(startTime=0.0)
    motor.slave.enterInitializationMode()
    assert motor.get("angle", "speed") == [OFFSET, 0.0]
    motor.slave.exitInitializationMode()
    assert motor.get("angle", "speed") == [OFFSET, 0.0]
    assert motor.get("K", "tau", "V_max", "offset", "theta0", "V") == [
        K, TAU, V_MAX, OFFSET, 0.0, 0.0]


def test_initial_angle_follows_theta0_and_offset(motor: Motor) -> None:
    motor.start(theta0=30.0, offset=-5.0)
    angle, speed = motor.get("angle", "speed")
    assert angle == pytest.approx(25.0, rel=1e-15)
    assert speed == 0.0


# -- (3) errors are fmi2Error with a message, never fmi2Fatal ------------------------------

@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_a_non_finite_input_is_an_error_and_changes_nothing(motor: Motor, value: float) -> None:
    motor.start()
    motor.set(V=2.0)
    assert_error(motor, lambda: motor.set(V=value), "not finite")
    assert motor.get("V") == [2.0]
    motor.step(1e-3)  # the slave goes on with the last good input
    assert motor.get("speed")[0] == pytest.approx(closed_form(np.array(1e-3), 2.0)[1],
                                                  rel=1e-12)


def test_unknown_value_references_are_errors(motor: Motor) -> None:
    motor.start()
    assert_error(motor, lambda: motor.slave.getReal([99]), "unknown value reference 99")
    assert_error(motor, lambda: motor.slave.setReal([99], [1.0]), "unknown value reference")
    assert_error(motor, lambda: motor.slave.getInteger([0]), "unknown value reference 0")
    assert_error(motor, lambda: motor.slave.setBoolean([0], [True]), "unknown value reference")
    assert_error(motor, lambda: motor.set(angle=1.0), "an output cannot be set")


@pytest.mark.parametrize(("name", "value", "match"), [
    ("tau", -0.05, "tau must be positive"), ("tau", 0.0, "tau must be positive"),
    ("V_max", 0.0, "V_max must be positive"), ("V_max", -1.0, "V_max must be positive"),
    ("K", math.nan, "not finite"), ("offset", math.inf, "not finite"),
])
def test_invalid_parameters_are_errors(motor: Motor, name: str, value: float, match: str
                                       ) -> None:
    assert_error(motor, lambda: motor.set(**{name: value}), match)
    assert motor.get(name) == [dict(K=K, tau=TAU, V_max=V_MAX, offset=OFFSET)[name]]


def test_a_rejected_call_sets_none_of_its_values(motor: Motor) -> None:
    assert_error(motor, lambda: motor.set(K=2.0, tau=-1.0), "tau must be positive")
    assert motor.get("K", "tau") == [K, TAU]


def test_parameters_are_fixed_after_initialization(motor: Motor) -> None:
    motor.start(K=20.0)  # settable in initialization mode
    assert motor.get("K") == [20.0]
    assert_error(motor, lambda: motor.set(K=1.0), "cannot be set after initialization")
    assert motor.get("K") == [20.0]


def test_bad_steps_and_unsupported_calls_are_errors(motor: Motor) -> None:
    assert_error(motor, lambda: motor.slave.doStep(0.0, 1e-3), "not initialized")
    motor.start()
    assert_error(motor, lambda: motor.slave.doStep(0.0, 0.0), "not positive")
    assert_error(motor, lambda: motor.slave.doStep(0.0, -1e-3), "not positive")
    assert_error(motor, lambda: motor.slave.doStep(0.0, math.nan), "not positive")
    assert_error(motor, lambda: motor.slave.doStep(0.5, 1e-3), "is not the slave's time")
    assert_error(motor, motor.slave.getFMUstate, "canGetAndSetFMUstate=false")
    assert_error(motor, motor.slave.cancelStep, "not supported")
    assert_error(motor, lambda: motor.slave.setRealInputDerivatives([0], [1], [1.0]),
                 "canInterpolateInputs=false")
    with pytest.raises(FMICallException) as info:  # nothing is asynchronous: no status
        motor.slave.getStatus(0)
    assert info.value.status == fmi2Discard
    motor.step(1e-3)  # none of the above disturbed the slave
    motor.slave.terminate()
    assert_error(motor, lambda: motor.slave.doStep(1e-3, 1e-3), "terminated")


def test_a_wrong_guid_is_refused_with_a_message(unzipped: str, model: ModelDescription
                                                ) -> None:
    m = Motor(unzipped, model, guid="{00000000-0000-0000-0000-000000000000}")
    with pytest.raises(Exception, match="Failed to instantiate"):
        m.slave.instantiate(callbacks=m.callbacks)
    assert any("does not match" in e for e in m.errors())
    m.slave.freeLibrary()


# -- (4) the model description -------------------------------------------------------------

def test_model_description_validates_and_declares_the_interface(model: ModelDescription
                                                                ) -> None:
    cs = model.coSimulation
    assert cs.modelIdentifier == "dc_motor_deg"
    assert cs.canHandleVariableCommunicationStepSize and not cs.canGetAndSetFMUstate
    assert model.modelExchange is None
    variables = {v.name: v for v in model.modelVariables}
    assert {n: v.unit for n, v in variables.items()} == {
        "V": "V", "angle": "deg", "speed": "rpm", "K": "rad/(s.V)", "tau": "s",
        "V_max": "V", "offset": "deg", "theta0": "deg"}
    assert all(u.dependencies == [] for u in model.outputs)  # no direct feedthrough
    units = {u.name: u.baseUnit for u in model.unitDefinitions}
    assert units["deg"].factor == math.pi / 180
    assert units["rpm"].factor == math.pi / 30
    assert (units["rad/(s.V)"].kg, units["rad/(s.V)"].m, units["rad/(s.V)"].s,
            units["rad/(s.V)"].A, units["rad/(s.V)"].rad) == (-1, -2, 2, 1, 1)
    # the binary checks the same GUID in fmi2Instantiate
    assert model.guid in (PLANTS / "dc_motor_deg" / "dc_motor_deg.c").read_text()


# -- (5) reset -----------------------------------------------------------------------------

def test_reset_restores_the_state_after_instantiation(motor: Motor) -> None:
    first = motor.start(offset=20.0, theta0=5.0).run(4.0, 1e-3, 100)
    motor.slave.reset()
    assert motor.get("V", "K", "tau", "V_max", "offset", "theta0") == [
        0.0, K, TAU, V_MAX, OFFSET, 0.0]
    assert motor.get("angle", "speed") == [OFFSET, 0.0]
    again = motor.start(offset=20.0, theta0=5.0).run(4.0, 1e-3, 100)
    np.testing.assert_array_equal(again, first)


# -- (6) input saturation ------------------------------------------------------------------

@pytest.mark.parametrize(("v", "v_max", "limit"), [(25.0, V_MAX, 10.0), (-25.0, V_MAX, -10.0),
                                                   (5.0, 4.0, 4.0)])
def test_the_input_saturates_at_v_max(unzipped: str, model: ModelDescription, v: float,
                                      v_max: float, limit: float) -> None:
    runs = []
    for value in (v, limit):
        m = Motor(unzipped, model)
        m.slave.instantiate(callbacks=m.callbacks)
        runs.append(m.start(V_max=v_max).run(value, 1e-3, 200))
        assert m.get("V") == [value]  # the input keeps its value; the model uses sat(V)
        m.slave.freeInstance()
    np.testing.assert_array_equal(runs[0], runs[1])
    angle, speed = closed_form(1e-3 * np.arange(201), v, v_max=v_max)
    np.testing.assert_allclose(runs[0][:, 1], speed, rtol=1e-12, atol=0)
    np.testing.assert_allclose(runs[0][:, 0], angle, rtol=1e-12, atol=0)
