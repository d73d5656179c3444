"""The native (C99) ArmRobotPlant and PreviewController against their pythonfmu FMUs.

Both native FMUs are built once per module (zig cc, all targets); the pythonfmu FMUs come from
the session's ``fmu_dir``. Equality under our master on every case of the three arm scenarios
is the proof that the C code is right: every recorded signal is equal to the bit, and a
diverging case stops at the same row. The open-loop tests cover what the scenarios do not
(x1/x2 decoding, other encoders, asymmetric limits, changing step sizes, long preview, a
dense denominator).

Bit for bit: the Python models sum in index order without the BLAS
(``twodof.models.linear.ordered_dot``, ``multiply``, ``solve``, the ZOH step) and the C code
does the same sums in the same order without fused multiply-adds (-ffp-contract=off), so
every recorded signal is equal, not merely close. That matters for the controller's internal
model (poles on the unit circle): a rounding difference there would never be damped out.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from fmpy.validation import validate_fmu

from native_harness import Slave, fmi_status
from slave_helpers import start_slave
from twodof.cosim.master import Loop, Master
from twodof.models.arm import encoder_resolution
from twodof.scenario.loading import load_scenario
from twodof.scenario.resolve import resolve_scenario

pytestmark = pytest.mark.fmu

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
NAMES = ("ArmRobotPlant", "PreviewController")

#: Every case of the scenarios that use the two components.
CASES = {
    "arm_fig5": ("nominal", "heaviest", "nominal_5V", "heaviest_5V", "nominal_synthesized",
                 "heaviest_synthesized"),
    "arm_fadein": ("nominal", "heaviest", "nominal_dead_zone", "heaviest_dead_zone",
                   "nominal_synthesized", "heaviest_synthesized"),
    "arm_k2": ("printed", "synthesized", "printed_heaviest", "synthesized_heaviest"),
    "arm_no_preview": ("preview_q4", "no_preview_q0", "preview_q4_heaviest",
                       "no_preview_q0_heaviest"),
}
#: The locals that the scenarios do not record (outputs are recorded anyway).
EXTRA_RECORD = ("plant.y_exact", "plant.speed", "plant.u_effective", "controller.u_fb",
                "controller.u_ff", "controller.e_R")


@pytest.fixture(scope="module")
def native_dir(fmu_dir: Path) -> Path:
    """Give the session's native ArmRobotPlant and PreviewController (all three platforms).

    The session builds every native FMU once (``conftest.fmu_dir``); these tests read them.
    """
    return fmu_dir / "native"


# -- harnesses --------------------------------------------------------------------------------


def _python_error(name: str, step: float | None = None, **parameters: float) -> str:
    """Return what the Python slave logs when it fails to initialize (or in one step)."""
    slave = start_slave(name, **parameters)
    try:
        slave.exit_initialization_mode()
        if step is not None:
            slave.do_step(0.0, step)
    except Exception:
        pass
    (message,) = [m.msg for m in slave.log_queue]
    return str(message)


# -- 1. validity ------------------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_fmpy_validate_reports_no_problems(native_dir: Path, name: str) -> None:
    assert validate_fmu(str(native_dir / f"{name}.fmu")) == []


# -- 2. equality under the master -------------------------------------------------------------


def _native(loop: Loop, native_dir: Path) -> Loop:
    """Return the same loop with the native FMU of every component."""
    comps = [dataclasses.replace(c, fmu=native_dir / Path(c.fmu).name) for c in loop.components]
    assert {Path(c.fmu).stem for c in comps} == set(NAMES)
    return dataclasses.replace(loop, components=comps)


def _differences(a: pd.DataFrame, b: pd.DataFrame) -> Iterator[tuple[str, float, float]]:
    """(column, max |Δ|, range of the reference) of every column."""
    assert list(a.columns) == list(b.columns) and len(a) == len(b)
    for col in a.columns:
        ref = a[col].to_numpy()
        assert np.isfinite(ref).all() and np.isfinite(b[col].to_numpy()).all(), col
        yield col, float(np.max(np.abs(ref - b[col].to_numpy()))), float(np.ptp(ref))


def test_the_scenarios_have_exactly_the_cases_compared_here(fmu_dir: Path) -> None:
    for scenario, cases in CASES.items():
        assert tuple(load_scenario(SCENARIOS / f"{scenario}.toml", fmu_dir).case_names) == cases


@pytest.mark.parametrize(("scenario", "case"),
                         [(s, c) for s, cases in CASES.items() for c in cases],
                         ids=[f"{s}-{c}" for s, cases in CASES.items() for c in cases])
def test_native_loop_equals_the_pythonfmu_loop(fmu_dir: Path, native_dir: Path, scenario: str,
                                               case: str) -> None:
    loaded = resolve_scenario(load_scenario(SCENARIOS / f"{scenario}.toml", fmu_dir)
                              ).case(case).loop
    loop = dataclasses.replace(loaded, record=(*loaded.record, *EXTRA_RECORD))
    reference, native = Master(loop), Master(_native(loop, native_dir))
    python, ours = reference.run(), native.run()

    # a diverging case (the +-5 V cold starts) stops at the same row, on the same signal
    assert len(python) == len(ours)
    if reference.divergence is None:
        assert native.divergence is None and len(python) == reference.n_ticks + 1
    else:
        assert native.divergence is not None and scenario == "arm_fig5" and "5V" in case
        assert (native.divergence.signal, native.divergence.time) == \
            (reference.divergence.signal, reference.divergence.time)
    for col, delta, span in _differences(python, ours):
        assert delta == 0.0, f"{scenario}/{case}: {col} differs by {delta:.3g} (range {span:.3g})"

    plant = reference.parameter_values("plant")
    resolution = encoder_resolution(plant["encoder_cycles"], plant["gear_ratio"],
                                    plant["decoding"])
    if plant["decoding"]:  # the encoder angle: the same counts
        counts = python["plant.y"].to_numpy() / resolution
        assert np.allclose(counts, np.round(counts), rtol=0, atol=1e-6)  # on the grid
        assert np.array_equal(np.round(counts), np.round(ours["plant.y"].to_numpy() / resolution))
        assert np.abs(counts).max() > 1000  # it really counts
    else:
        assert np.array_equal(ours["plant.y"].to_numpy(), ours["plant.y_exact"].to_numpy())
    # the case's parameters reached the native FMUs: saturation, dead zone
    u, applied = ours["controller.u"].to_numpy(), ours["plant.u_applied"].to_numpy()
    limit = plant["u_max"]
    assert (np.abs(applied).max() == limit) == (np.abs(u).max() > limit)
    effective = ours["plant.u_effective"].to_numpy()
    if plant["dead_zone"]:
        assert np.any((applied != 0) & (effective == 0))
    else:
        assert np.array_equal(effective, applied)


# -- 3. open loop: the parameters the scenarios leave at one value ----------------------------


def _open_loop(name: str, native_dir: Path, tmp: Path, parameters: Mapping[str, float],
               inputs: Callable[[int], dict[str, float]], steps: list[float],
               outputs: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Step the Python slave and the native FMU alike; return their outputs per step."""
    python = start_slave(name, **parameters)
    python.exit_initialization_mode()
    native = Slave(native_dir / f"{name}.fmu", tmp, **parameters)
    vr = [python._by_name[o].vr for o in outputs]
    rows_py, rows_c = [python.get_real(vr)], [native.get(*outputs)]
    t = 0.0
    for k, h in enumerate(steps):
        values = inputs(k)
        python.set_real([python._by_name[n].vr for n in values], list(values.values()))
        native.set(**values)
        python.do_step(t, h)
        native.fmu.doStep(t, h)
        rows_py.append(python.get_real(vr))
        rows_c.append(native.get(*outputs))
        t += h
    native.close()
    return np.array(rows_py), np.array(rows_c)


ARM_OUTPUTS = ("y", "u_applied", "y_exact", "speed", "u_effective")
ARM_VARIANTS = [
    {"decoding": 1},
    {"decoding": 2, "dead_zone": 0.5},
    {"decoding": 4, "encoder_cycles": 500.0, "gear_ratio": 1.0, "u_min": -2.0, "u_max": 7.0},
    {"decoding": 0, "alpha": 8.33, "beta": 69.4, "dead_zone": 1.0},
    {"decoding": 4, "alpha": 0.5, "beta": 1000.0, "encoder_cycles": 1.0, "gear_ratio": 1.0},
]


@pytest.mark.parametrize("parameters", ARM_VARIANTS, ids=[str(p) for p in ARM_VARIANTS])
def test_arm_open_loop_equals_the_python_slave(native_dir: Path, tmp_path: Path,
                                               parameters: dict[str, float]) -> None:
    # three step sizes in turn: more than the native ZOH cache holds (2), so it recomputes
    steps = [(0.01, 0.005, 0.02)[k % 3] for k in range(600)]
    python, native = _open_loop(
        "ArmRobotPlant", native_dir, tmp_path, parameters,
        lambda k: {"u": 8.0 * math.sin(0.02 * k) + (1.5 if k % 50 < 20 else -0.7)},
        steps, ARM_OUTPUTS)
    for i, name in enumerate(ARM_OUTPUTS):
        span = float(np.ptp(python[:, i]))
        assert span > 0 and np.array_equal(python[:, i], native[:, i]), name
    decoding = int(parameters["decoding"])
    if decoding:
        step = encoder_resolution(parameters.get("encoder_cycles", 16.0),
                                  parameters.get("gear_ratio", 64.8), decoding)
        assert np.array_equal(np.round(python[:, 0] / step), np.round(native[:, 0] / step))
        assert np.array_equal(python[:, 0], native[:, 0])


PREVIEW_OUTPUTS = ("u", "u_fb", "u_ff", "e_R")
_DESIGN = {"q": 23, "ff.den[1]": 0.5, "ff.den[2]": -0.2, "ff.den[3]": 0.1, "ff.den[4]": 0.05,
           "ff.num[24]": 0.3, "K2.A": 0.2}
PREVIEW_VARIANTS = [{"q": 0}, {"q": 4, "tau": 0.005}, _DESIGN]


@pytest.mark.parametrize("parameters", PREVIEW_VARIANTS, ids=["q0", "q4_5ms", "q23_dense"])
def test_preview_open_loop_equals_the_python_slave(native_dir: Path, tmp_path: Path,
                                                   parameters: dict[str, float]) -> None:
    h = float(parameters.get("tau", 0.01))
    python, native = _open_loop(
        "PreviewController", native_dir, tmp_path, parameters,
        lambda k: {"r": math.sin(0.05 * k) + 0.5 * math.sin(0.11 * k),
                   "y": 0.9 * math.sin(0.05 * (k - 3)) + 1e-3 * ((k * 7919) % 13 - 6)},
        [h] * 800, PREVIEW_OUTPUTS)
    for i, name in enumerate(PREVIEW_OUTPUTS):
        span = float(np.ptp(python[:, i]))
        assert span > 0 and np.array_equal(python[:, i], native[:, i]), name


# -- 4. errors --------------------------------------------------------------------------------


@pytest.mark.parametrize(("name", "parameters", "expected"), [
    ("ArmRobotPlant", {"alpha": 0.0}, "parameter alpha = 0.0 is outside its range [1e-300, inf]"),
    ("PreviewController", {"q": 24}, "parameter q = 24 is outside its range [0, 23]"),
])
def test_parameter_outside_its_range_fails_initialization_with_the_range(
        native_dir: Path, tmp_path: Path, name: str, parameters: dict[str, float],
        expected: str) -> None:
    slave = Slave(native_dir / f"{name}.fmu", tmp_path, initialize=False, **parameters)
    assert fmi_status(slave.fmu.exitInitializationMode) == 3  # fmi2Error, never fatal
    assert slave.error() == f"inst: initialization failed: {expected}"
    assert slave.error() == _python_error(name, **parameters)
    slave.close()


ARM_FAILURES = [
    ({"decoding": 3}, "decoding must be 0 (exact), 1, 2 or 4, got 3"),
    ({"encoder_cycles": 1e200, "gear_ratio": 1e200},
     "cycles and gear_ratio must be > 0, got 1e+200, 1e+200"),
    ({"encoder_cycles": 1e200, "gear_ratio": 1e200, "decoding": 0},
     "cycles and gear_ratio must be > 0, got 1e+200, 1e+200"),
    ({"encoder_cycles": 1e-200, "gear_ratio": 1e-200, "decoding": 1}, "float division by zero"),
]


@pytest.mark.parametrize(("parameters", "expected"), ARM_FAILURES,
                         ids=["decoding3", "overflow", "overflow_exact", "underflow"])
def test_arm_encoder_failures_are_the_python_errors(native_dir: Path, tmp_path: Path,
                                                    parameters: dict[str, float],
                                                    expected: str) -> None:
    slave = Slave(native_dir / "ArmRobotPlant.fmu", tmp_path, initialize=False, **parameters)
    assert fmi_status(slave.fmu.exitInitializationMode) == 3
    assert slave.error() == f"inst: initialization failed: {expected}"
    assert slave.error() == _python_error("ArmRobotPlant", **parameters)
    slave.close()


@pytest.mark.parametrize(("tau", "h"), [(0.01, 0.02), (0.01, 0.01 * (1 + 2e-9)), (0.02, 0.01),
                                        (1e-05, 0.001)])
def test_preview_step_other_than_tau_is_the_python_error(native_dir: Path, tmp_path: Path,
                                                         tau: float, h: float) -> None:
    slave = Slave(native_dir / "PreviewController.fmu", tmp_path, tau=tau)
    assert fmi_status(lambda: slave.fmu.doStep(0.0, h)) == 3
    expected = (f"inst: doStep at t = 0.0 s failed: designed for tau = {tau} s but stepped "
                f"with {h} s")
    assert slave.error() == expected
    assert slave.error() == _python_error("PreviewController", step=h, tau=tau)
    slave.close()


@pytest.mark.parametrize("h", [0.01, 0.01 * (1 + 5e-10), 0.01 * (1 - 9e-10)])
def test_preview_step_within_1e_9_of_tau_is_accepted(native_dir: Path, tmp_path: Path,
                                                     h: float) -> None:
    assert math.isclose(h, 0.01, rel_tol=1e-9)
    slave = Slave(native_dir / "PreviewController.fmu", tmp_path)
    slave.set(r=1.0, y=0.25)
    assert fmi_status(lambda: slave.fmu.doStep(0.0, h)) == 0
    python = start_slave("PreviewController")
    python.exit_initialization_mode()
    python.set_real([python._by_name["r"].vr, python._by_name["y"].vr], [1.0, 0.25])
    python.do_step(0.0, h)
    assert slave.get(*PREVIEW_OUTPUTS) == python.get_real(
        [python._by_name[o].vr for o in PREVIEW_OUTPUTS])
    slave.close()


# -- 5. FMU state -------------------------------------------------------------------------------


def _loop_steps(plant: Slave, ctrl: Slave, k0: int, n: int, h: float = 0.01) -> list[list[float]]:
    """Closed-loop steps k0 .. k0 + n - 1 (previewed reference: two sines, lead 4 tau)."""
    rows = []
    for k in range(k0, k0 + n):
        t = k * h
        r = math.sin(2 * math.pi * (t + 0.04) / 2.41) + math.sin(4 * math.pi * (t + 0.04) / 2.41)
        ctrl.set(r=0.3 * r, y=plant.get("y")[0])
        ctrl.fmu.doStep(t, h)
        plant.set(u=ctrl.get("u")[0])
        plant.fmu.doStep(t, h)
        rows.append([*ctrl.get(*PREVIEW_OUTPUTS), *plant.get(*ARM_OUTPUTS)])
    return rows


def _pair(native_dir: Path, tmp: Path) -> tuple[Slave, Slave]:
    plant = Slave(native_dir / "ArmRobotPlant.fmu", tmp, decoding=4, dead_zone=0.3)
    return plant, Slave(native_dir / "PreviewController.fmu", tmp)


def test_set_state_mid_run_reproduces_the_continuation_exactly(native_dir: Path,
                                                               tmp_path: Path) -> None:
    plant, ctrl = _pair(native_dir, tmp_path)
    _loop_steps(plant, ctrl, 0, 57)
    saved = plant.fmu.getFMUstate(), ctrl.fmu.getFMUstate()
    first = _loop_steps(plant, ctrl, 57, 150)
    assert len({row[4] for row in first}) > 20  # the encoder angle moves
    plant.fmu.setFMUstate(saved[0])
    ctrl.fmu.setFMUstate(saved[1])
    assert _loop_steps(plant, ctrl, 57, 150) == first
    plant.fmu.freeFMUstate(saved[0])
    ctrl.fmu.freeFMUstate(saved[1])
    plant.close()
    ctrl.close()


def test_serialized_state_reproduces_the_continuation_in_a_new_instance(
        native_dir: Path, tmp_path: Path) -> None:
    plant, ctrl = _pair(native_dir, tmp_path)
    _loop_steps(plant, ctrl, 0, 80)
    blobs = []
    for slave in (plant, ctrl):
        state = slave.fmu.getFMUstate()
        blobs.append(slave.fmu.serializeFMUstate(state))
        slave.fmu.freeFMUstate(state)
    first = _loop_steps(plant, ctrl, 80, 120)
    plant.close()
    ctrl.close()
    again = Slave(native_dir / "ArmRobotPlant.fmu", tmp_path, name="again"), \
        Slave(native_dir / "PreviewController.fmu", tmp_path, name="again")
    for slave, blob in zip(again, blobs, strict=True):
        state = slave.fmu.deSerializeFMUstate(blob)
        slave.fmu.setFMUstate(state)
        slave.fmu.freeFMUstate(state)
    assert _loop_steps(*again, 80, 120) == first
    for slave in again:
        slave.close()
