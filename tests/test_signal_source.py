"""The SignalSource FMU: the master's reference shapes as an FMU, in both backends.

Tiers: the model's checks (pure); both built FMUs through fmpy against the master's own
sources on the tick grid; a loop whose reference is the FMU (Jacobi) against the same loop
with the precomputed source. The FMU evaluates ``r(t + h + lead)`` from the time the host
passes, the master ``r(t0 + (k + 1) h + lead)``: the two times can differ in their last
bit, so the outputs agree to 1e-12 relative, not to the bit.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from native_harness import Slave, fmi_status
from twodof.cosim.master import Component, Connection, Loop, Master
from twodof.cosim.signals import source_from_spec
from twodof.fmu.builder import fmu_file
from twodof.models.signal_source import KINDS, MAX_POINTS, MAX_SINES, SignalSource

BACKENDS = ("native", "python")
H = 0.002
#: relative agreement with the master's source (t_k + h and t0 + (k + 1) h differ by ulps;
#: an s-curve of 100 units amplifies that by its slope)
RTOL = 1e-12

#: each shape: the FMU's parameters and the master's source spec of the same signal
SHAPES: dict[str, tuple[dict[str, Any], dict[str, Any]]] = {
    "step": ({"kind": 1, "amplitude": 2.0, "time": 0.1, "initial": 0.5, "lead": 0.004},
             {"kind": "step", "amplitude": 2.0, "time": 0.1, "initial": 0.5, "lead": 0.004}),
    "s_curve": ({"kind": 2, "amplitude": 104.72, "duration": 0.5, "time": 0.05},
                {"kind": "s_curve", "amplitude": 104.72, "duration": 0.5, "time": 0.05}),
    "sines": ({"kind": 3, "n_sines": 2, "amplitudes[1]": 1.0, "amplitudes[2]": 0.5,
               "frequencies[1]": 0.41, "frequencies[2]": 3.0, "phases[2]": 0.3,
               "fade_in": 0.2, "time": 0.02, "offset": 0.1, "lead": 0.04},
              {"kind": "sines", "amplitudes": [1.0, 0.5], "frequencies": [0.41, 3.0],
               "phases": [0.0, 0.3], "fade_in": 0.2, "time": 0.02, "offset": 0.1,
               "lead": 0.04}),
    "table": ({"kind": 4, "n_points": 3, "times[1]": 0.0, "times[2]": 0.1, "times[3]": 0.3,
               "values[1]": 1.0, "values[2]": -1.0, "values[3]": 2.0, "lead": -0.01},
              {"kind": "table", "times": [0.0, 0.1, 0.3], "values": [1.0, -1.0, 2.0],
               "lead": -0.01}),
    "hold": ({"kind": 4, "n_points": 3, "times[1]": 0.0, "times[2]": 0.1, "times[3]": 0.3,
              "values[1]": 1.0, "values[2]": -1.0, "values[3]": 2.0, "hold": True},
             {"kind": "table", "times": [0.0, 0.1, 0.3], "values": [1.0, -1.0, 2.0],
              "interpolation": "hold"}),
    "constant": ({"kind": 5, "value": 3.5}, {"kind": "constant", "value": 3.5}),
}


# -- the model -----------------------------------------------------------------------------

@pytest.mark.parametrize(("arguments", "message"), [
    ({"kind": 6}, "kind = 6 is none of 1 .. 5 (1 step, 2 s_curve, 3 sines, 4 table, "
                  "5 constant)"),
    ({"kind": 2, "duration": 0.0}, "duration = 0.0 must be > 0"),
    ({"kind": 1, "time": math.nan}, "time = nan is not finite"),
    ({"kind": 3, "amplitudes": [1.0], "frequencies": [-1.0], "phases": [0.0]},
     "frequencies[1] = -1.0 must be >= 0"),
    ({"kind": 3, "amplitudes": [1.0, 2.0], "frequencies": [1.0], "phases": [0.0, 0.0]},
     "frequencies must have as many entries as amplitudes (2), got 1"),
    ({"kind": 4, "times": [0.0, 0.0], "values": [1.0, 2.0]},
     "times must be strictly increasing: times[2] = 0.0 <= times[1] = 0.0"),
])
def test_the_model_refuses_what_no_signal_is(arguments: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError) as info:
        SignalSource(**arguments)
    assert str(info.value) == message


def test_the_kinds_are_the_masters_sources() -> None:
    assert KINDS == ("step", "s_curve", "sines", "table", "constant")
    assert {spec["kind"] for _, spec in SHAPES.values()} == set(KINDS)


# -- the FMUs ------------------------------------------------------------------------------

def _fmu_series(path: Path, tmp: Path, parameters: dict[str, Any], start: float,
                n: int) -> np.ndarray:
    slave = Slave(path, tmp, start_time=start, **parameters)
    try:
        out = slave.get("y")
        t = start + H * np.arange(n)
        for k in range(n):
            slave.fmu.doStep(t[k], H)
            out += slave.get("y")
        assert not [m for s, m in slave.messages if s >= 2], slave.messages
        return np.asarray(out)
    finally:
        slave.close()


@pytest.mark.fmu
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("start", [0.0, 0.25])
@pytest.mark.parametrize("shape", list(SHAPES))
def test_the_fmu_gives_the_masters_source(fmu_dir: Path, tmp_path: Path, backend: str,
                                          start: float, shape: str) -> None:
    parameters, spec = SHAPES[shape]
    n = 300  # 0.6 s: every switch and the whole s-curve and fade-in inside
    out = _fmu_series(fmu_file("SignalSource", fmu_dir, backend), tmp_path, parameters, start,
                      n)
    expected = source_from_spec(spec)(start + H * np.arange(n + 1))
    np.testing.assert_allclose(out, expected, rtol=RTOL, atol=RTOL)
    # the first output is the value at the start time (fmi2SetupExperiment), not at 0
    assert out[0] == pytest.approx(expected[0], rel=RTOL, abs=RTOL)


@pytest.mark.fmu
@pytest.mark.parametrize("shape", list(SHAPES))
def test_both_backends_give_the_same_signal(fmu_dir: Path, tmp_path: Path, shape: str) -> None:
    parameters, _ = SHAPES[shape]
    native, python = (_fmu_series(fmu_file("SignalSource", fmu_dir, b), tmp_path, parameters,
                                  0.0, 300) for b in BACKENDS)
    # the same operations in the same order; libm's sin/cos against numpy's may differ
    # in the last bit
    np.testing.assert_allclose(native, python, rtol=1e-15, atol=1e-15)


@pytest.mark.fmu
@pytest.mark.parametrize("backend", BACKENDS)
def test_the_vectors_hold_the_most_sines_and_breakpoints(fmu_dir: Path, tmp_path: Path,
                                                         backend: str) -> None:
    path = fmu_file("SignalSource", fmu_dir, backend)
    sines = {"kind": 3, "n_sines": MAX_SINES,
             **{f"amplitudes[{i + 1}]": 1.0 / (i + 1) for i in range(MAX_SINES)},
             **{f"frequencies[{i + 1}]": 0.5 * (i + 1) for i in range(MAX_SINES)}}
    expected = source_from_spec({"kind": "sines",
                                 "amplitudes": [1.0 / (i + 1) for i in range(MAX_SINES)],
                                 "frequencies": [0.5 * (i + 1) for i in range(MAX_SINES)]})
    np.testing.assert_allclose(_fmu_series(path, tmp_path, sines, 0.0, 100),
                               expected(H * np.arange(101)), rtol=RTOL, atol=RTOL)
    times = [0.01 * i for i in range(MAX_POINTS)]
    values = [math.cos(i) for i in range(MAX_POINTS)]
    table = {"kind": 4, "n_points": MAX_POINTS, **{f"times[{i + 1}]": x for i, x in
                                                   enumerate(times)},
             **{f"values[{i + 1}]": x for i, x in enumerate(values)}}
    expected = source_from_spec({"kind": "table", "times": times, "values": values})
    np.testing.assert_allclose(_fmu_series(path, tmp_path, table, 0.0, 350),
                               expected(H * np.arange(351)), rtol=RTOL, atol=RTOL)


@pytest.mark.fmu
@pytest.mark.parametrize("backend", BACKENDS)
def test_breakpoints_out_of_order_fail_initialization_with_the_models_words(
        fmu_dir: Path, tmp_path: Path, backend: str) -> None:
    slave = Slave(fmu_file("SignalSource", fmu_dir, backend), tmp_path, initialize=False,
                  kind=4, n_points=2, **{"times[1]": 0.5, "times[2]": 0.5})
    status = fmi_status(slave.fmu.exitInitializationMode)
    # native: fmi2Error; pythonfmu can only say fmi2Fatal at initialization
    assert status == (3 if backend == "native" else 4)
    # (pythonfmu adds its own fatal line after ours)
    text = next(t for s, t in slave.messages if s >= 3)
    assert text.endswith("initialization failed: times must be strictly increasing: "
                         "times[2] = 0.5 <= times[1] = 0.5"), text
    if backend == "native":
        slave.close()  # (pythonfmu 0.7 must not be called after fmi2Fatal)


# -- in a loop -----------------------------------------------------------------------------

@pytest.mark.fmu
@pytest.mark.parametrize("backend", BACKENDS)
def test_a_loop_driven_by_the_fmu_equals_the_loop_driven_by_the_source(
        fmu_dir: Path, backend: str) -> None:
    """What an exported SSP relies on: in Jacobi order the FMU is the master's source."""
    parameters, spec = SHAPES["s_curve"]
    plant = Component("plant", fmu_file("QubeServo2", fmu_dir, backend), "plant", H)

    def loop(sources: dict[str, Any], reference: str, extra: list[Component]) -> Loop:
        return Loop(
            components=[Component("controller", fmu_file("PDController", fmu_dir, backend),
                                  "controller", H), plant, *extra],
            connections=[Connection(reference, "controller.r"),
                         Connection("plant.theta", "controller.y"),
                         Connection("controller.u", "plant.v_m")],
            step=H, stop_time=0.6, sources=sources, order="jacobi")

    direct = Master(loop({"r": source_from_spec({**spec, "amplitude": 2.0})}, "r",
                         [])).run()
    fmu = Component("r", fmu_file("SignalSource", fmu_dir, backend), "other", H,
                    {**parameters, "amplitude": 2.0})
    through = Master(loop({}, "r.y", [fmu])).run()
    for column in ("plant.theta", "controller.u"):
        np.testing.assert_allclose(through[column], direct[column], rtol=RTOL, atol=RTOL)
