"""Native (C99) BeltServoPlant and Switching2DOFController: valid, equal to pythonfmu, strict.

Both native FMUs are built once per module (zig cc, all targets); the pythonfmu FMUs come from
the session's ``fmu_dir``. Equality runs our master on the shipped belt scenarios (Figs. 11,
12, 14, 15, every case, shortened) and on variants covering the belt codes, the encoder, the
current limits and the order of K: every recorded signal agrees to 1e-12 of its range (at
least 1) and the encoder angle count for count.

The plants' ZOH (numerics.c) and the Python model's (models/linear.py) run the same
index-order loops, so even the two-mass belts, whose rigid-body mode integrates any
difference of Phi into the angle, agree to the bit.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import fmpy
import numpy as np
import pandas as pd
import pytest
from fmpy.validation import validate_fmu

from native_harness import Slave, fmi_status
from slave_helpers import make_slave, start_slave
from twodof.cosim.master import Loop, Master
from twodof.scenario.loading import load_scenario
from twodof.scenario.resolve import resolve_scenario

pytestmark = pytest.mark.fmu

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
NAMES = ("BeltServoPlant", "Switching2DOFController")
EXTRA_RECORD = ("controller.u_ref", "controller.y_ref", "controller.u_fb", "controller.e",
                "plant.theta_exact", "plant.omega_exact", "plant.omega_load")
SHORT = 0.3        # [s] stop time of the shortened runs
LOAD_TIME = 0.2    # [s] the 1.6 N.m load step of Figs. 14/15 (5 s there), inside SHORT
DEFAULT_COUNTS = 1048576
RTOL = 1e-12


@pytest.fixture(scope="module")
def native_dir(fmu_dir: Path) -> Path:
    """Give the session's native BeltServoPlant and Switching2DOFController (three platforms).

    The session builds every native FMU once (``conftest.fmu_dir``); these tests read them.
    """
    return fmu_dir / "native"


# -- loops ------------------------------------------------------------------------------------


def _set(loop: Loop, component: str, **values: Any) -> Loop:
    comps = [dataclasses.replace(c, parameters={**c.parameters, **values})
             if c.name == component else c for c in loop.components]
    return dataclasses.replace(loop, components=comps)


def _shortened(loop: Loop, stop: float = SHORT, move_load: bool = True) -> Loop:
    """``loop`` stopped at ``stop`` with the locals recorded (the load step moved inside)."""
    sources = dict(loop.sources)
    if move_load and "d" in sources:
        sources["d"] = dataclasses.replace(sources["d"], time=LOAD_TIME)
    record = tuple(dict.fromkeys((*loop.record, *EXTRA_RECORD)))
    return dataclasses.replace(loop, stop_time=stop, sources=sources, record=record)


def _scenario(name: str, fmu_dir: Path) -> dict[str, Loop]:
    """Load the cases of ``scenarios/<name>.toml``, on the pythonfmu FMUs of ``fmu_dir``."""
    return {case.name: _pythonfmu(case.loop, fmu_dir)
            for case in resolve_scenario(load_scenario(SCENARIOS / f"{name}.toml",
                                                       fmu_dir)).cases}


def _pythonfmu(loop: Loop, fmu_dir: Path) -> Loop:
    """Put ``loop`` on the pythonfmu reference FMUs, whichever backend the loader chose."""
    comps = []
    for c in loop.components:
        if Path(c.fmu).stem in NAMES:
            path = fmu_dir / Path(c.fmu).name
            assert "pythonfmu" in fmpy.read_model_description(str(path)).generationTool
            c = dataclasses.replace(c, fmu=path)
        comps.append(c)
    return dataclasses.replace(loop, components=comps)


# K(s) of lower order through the zero-padded parameter vectors (stripped as
# filters.proper_coefficients does): a PI, a PI with one low-pass and with two, all stable
# with the nominal belt.
_PI = np.array([0.5, 10.0])
_LOW_PASS = np.array([1.0, 2000.0])
K_ORDERS = {
    "K_order_1": (_PI, np.array([1.0, 0.0])),
    "K_order_2": (np.polymul(_PI, [2000.0]), np.polymul([1.0, 0.0], _LOW_PASS)),
    "K_order_3": (np.polymul(_PI, [4.0e6]), np.polymul(np.polymul([1.0, 0.0], _LOW_PASS),
                                                        _LOW_PASS)),
}


def _with_k(loop: Loop, num: np.ndarray, den: np.ndarray) -> Loop:
    def padded(c: np.ndarray) -> list[float]:
        return [0.0] * (5 - len(c)) + [float(v) for v in c]

    values = {f"K.num[{i + 1}]": v for i, v in enumerate(padded(num))}
    values.update({f"K.den[{i + 1}]": v for i, v in enumerate(padded(den))})
    return _set(loop, "controller", **values)


def _cases(fmu_dir: Path) -> dict[str, tuple[Loop, bool]]:
    """Every case: name -> (loop, two-mass belt)."""
    loops: dict[str, Loop] = {}
    for figure in ("fig11", "fig12", "fig14", "fig15"):
        for case, loop in _scenario(f"belt_{figure}", fmu_dir).items():
            loops[f"{figure}-{case}"] = _shortened(loop)
    fig14 = _scenario("belt_fig14", fmu_dir)["dynamic_switching"]
    fig12 = _scenario("belt_fig12", fmu_dir)
    loops.update({
        # the paper's window: 1000 rpm, the load step at t = 5 s
        "fig14-dynamic_switching-to-5.05s": _shortened(fig14, 5.05, move_load=False),
        "nominal_belt-encoder-load": _set(_shortened(fig14), "plant", belt=0),
        "loose_belt-encoder-load": _set(_shortened(fig14), "plant", belt=2),
        "loose_belt-2048_counts": _set(_shortened(fig12["dynamic_switching"]), "plant",
                                       belt=2, encoder_counts=2048),
        "custom_belt-load": _set(_shortened(fig14), "plant", belt=3, k_belt=1000.0,
                                 c_belt=0.5, B_l=0.001, J_l=0.003, K_t=0.6),
        "saturating-0.5A": _set(_shortened(fig12["sdof"]), "plant", belt=0, i_min=-0.5,
                                i_max=0.5),
    })
    for name, (num, den) in K_ORDERS.items():
        base = _set(_shortened(fig12["dynamic_switching"]), "plant", belt=0)
        loops[f"{name}-sdof"] = _with_k(_set(base, "controller", structure=0), num, den)
        loops[f"{name}-dynamic_switching"] = _with_k(base, num, den)
    return {name: (loop, _plant_parameter(loop, "belt", 0) != 0)
            for name, loop in loops.items()}


def _plant_parameter(loop: Loop, name: str, default: Any) -> Any:
    (plant,) = [c for c in loop.components if c.name == "plant"]
    return plant.parameters.get(name, default)


def _native(loop: Loop, native_dir: Path) -> Loop:
    comps = [dataclasses.replace(c, fmu=native_dir / Path(c.fmu).name)
             if Path(c.fmu).stem in NAMES else c for c in loop.components]
    return dataclasses.replace(loop, components=comps)


def _relative_differences(python: pd.DataFrame, native: pd.DataFrame) -> Iterator[
        tuple[str, float]]:
    """(column, max |difference| / max(1, range of the pythonfmu signal)) of every column."""
    assert list(python.columns) == list(native.columns) and len(python) == len(native)
    for col in python.columns:
        ref = python[col].to_numpy()
        delta = float(np.max(np.abs(ref - native[col].to_numpy())))
        yield col, delta / max(1.0, float(np.ptp(ref)))


# The case list is static (it only names scenario cases), so it can parametrize; the loops
# themselves need fmu_dir and are built in the test.
CASE_NAMES = (
    [f"fig11-{c}" for c in ("sdof", "double_loop", "reference_feedforward", "dynamic_switching",
                             "dynamic_switching_tight", "dynamic_switching_loose",
                             "printed_dynamic_switching")]
    + [f"fig12-{c}" for c in ("sdof", "double_loop", "reference_feedforward",
                               "dynamic_switching", "dynamic_switching_5khz",
                               "dynamic_switching_1khz")]
    + [f"fig14-{c}" for c in ("sdof", "double_loop", "reference_feedforward",
                               "dynamic_switching")]
    + [f"fig15-psi_{w}" for w in (10, 32, 100, 300)]
    + ["fig14-dynamic_switching-to-5.05s", "nominal_belt-encoder-load",
       "loose_belt-encoder-load", "loose_belt-2048_counts", "custom_belt-load", "saturating-0.5A"]
    + [f"{k}-{s}" for k in K_ORDERS for s in ("sdof", "dynamic_switching")]
)

@pytest.fixture(scope="module")
def cases(fmu_dir: Path) -> dict[str, tuple[Loop, bool]]:
    """Return the loops of every case (the scenario files are loaded once)."""
    return _cases(fmu_dir)


@pytest.mark.parametrize("case", CASE_NAMES)
def test_native_loop_equals_the_pythonfmu_loop(cases: dict[str, tuple[Loop, bool]],
                                               native_dir: Path, case: str) -> None:
    loop, _ = cases[case]
    python = Master(loop).run()
    native = Master(_native(loop, native_dir)).run()
    assert set(EXTRA_RECORD) <= set(python.columns)
    worst = {col: rel for col, rel in _relative_differences(python, native) if rel > RTOL}
    counts = _plant_parameter(loop, "encoder_counts", DEFAULT_COUNTS)
    if counts:  # the encoder angle, count for count (and on the grid)
        step = 2.0 * math.pi / counts
        expected = python["plant.theta"].to_numpy() / step
        assert np.allclose(expected, np.round(expected), rtol=0, atol=1e-6)
        changed = int(np.sum(np.round(expected)
                             != np.round(native["plant.theta"].to_numpy() / step)))
        assert changed == 0, f"{case}: {changed} encoder readings differ"
    assert not worst, f"{case}: relative differences above {RTOL}: {worst}"
    if case == "saturating-0.5A":  # the case really saturates
        assert native["controller.u"].abs().max() > 1.0
        assert native["plant.i_applied"].abs().max() == 0.5


def test_case_list_covers_every_scenario_case(cases: dict[str, tuple[Loop, bool]]) -> None:
    assert set(cases) == set(CASE_NAMES)
    assert any(flexible for _, flexible in cases.values())  # two-mass belts are covered


# -- validity ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_fmpy_validate_reports_no_problems(native_dir: Path, name: str) -> None:
    assert validate_fmu(str(native_dir / f"{name}.fmu")) == []


# -- a small fmpy harness with a logger -------------------------------------------------------


def _python_message(name: str, step: float | None = None, **parameters: float) -> str:
    """Return the message the pythonfmu slave logs for the same failure (in-process)."""
    slave = start_slave(name, **parameters)
    try:
        slave.exit_initialization_mode()
        if step is not None:
            slave.do_step(0.0, step)
    except Exception:
        pass
    (message,) = [m.msg for m in slave.log_queue]
    return str(message)


# -- failures ---------------------------------------------------------------------------------


def test_out_of_range_parameter_fails_initialization_with_its_range(native_dir: Path,
                                                                    tmp_path: Path) -> None:
    plant = Slave(native_dir / "BeltServoPlant.fmu", tmp_path, initialize=False, belt=4)
    assert fmi_status(plant.fmu.exitInitializationMode) == 3  # fmi2Error
    assert plant.error() == ("inst: initialization failed: parameter belt = 4 is outside its "
                             "range [0, 3]")
    assert plant.error() == _python_message("BeltServoPlant", belt=4)
    plant.close()


# K = 1 / (s - 2048): I - A T/2 is exactly singular at T = 2^-10 (Tustin maps s = 2 / T to
# z = infinity), so numpy.linalg.inv raises at the first step.
SINGULAR_K = {"K.num[5]": 1.0, "K.num[1]": 0.0, "K.num[2]": 0.0, "K.num[3]": 0.0,
              "K.num[4]": 0.0, "K.den[1]": 0.0, "K.den[2]": 0.0, "K.den[3]": 0.0,
              "K.den[4]": 1.0, "K.den[5]": -2048.0}
CONTROLLER_FAILURES = [
    ("Kt_n=0", {"Kt_n": 0.0}, None,
     "inst: initialization failed: nominal model needs J_n > 0, Kt_n != 0 and B_n >= 0"),
    ("K_den_zero", {f"K.den[{i}]": 0.0 for i in range(1, 6)}, None,
     "inst: initialization failed: K: the denominator is zero"),
    ("K_improper", {**{f"K.den[{i}]": 0.0 for i in range(1, 5)}, "K.den[5]": 1.0}, None,
     "inst: initialization failed: K: improper transfer function (numerator degree 4 > "
     "denominator degree 0)"),
    ("singular_step", SINGULAR_K, 2.0 ** -10,
     "inst: doStep at t = 0.0 s failed: Singular matrix"),
]


@pytest.mark.parametrize(("parameters", "step", "message"),
                         [pytest.param(p, s, m, id=i) for i, p, s, m in CONTROLLER_FAILURES])
def test_controller_failures_are_errors_with_the_python_text(
        native_dir: Path, tmp_path: Path, parameters: dict[str, float], step: float | None,
        message: str) -> None:
    ctrl = Slave(native_dir / "Switching2DOFController.fmu", tmp_path, initialize=False,
                 **parameters)
    if step is None:
        assert fmi_status(ctrl.fmu.exitInitializationMode) == 3
    else:
        ctrl.fmu.exitInitializationMode()
        ctrl.set(r=1.0, y=0.0)
        assert fmi_status(lambda: ctrl.fmu.doStep(0.0, step)) == 3
    assert ctrl.error() == message
    assert message == _python_message("Switching2DOFController", step, **parameters)
    ctrl.close()


def test_singular_design_runs_at_another_step(native_dir: Path, tmp_path: Path) -> None:
    ctrl = Slave(native_dir / "Switching2DOFController.fmu", tmp_path, initialize=False,
                 **SINGULAR_K)
    ctrl.fmu.exitInitializationMode()
    ctrl.set(r=1.0, y=0.0)
    ctrl.fmu.doStep(0.0, 1e-4)
    assert all(math.isfinite(v) for v in ctrl.get("u", "u_ref", "y_ref", "u_fb", "e"))
    ctrl.close()


# -- the controller alone, to the bit ---------------------------------------------------------


def _random_k(order: int, seed: int) -> tuple[list[float], list[float]]:
    """Draw a stable K(s) of ``order``, as zero-padded 5-coefficient vectors."""
    rng = np.random.default_rng(seed)
    den = np.poly(-rng.uniform(1.0, 3000.0, order)) if order else np.array([1.0])
    den = den * rng.uniform(0.5, 2.0)
    num = rng.normal(size=order + 1) * np.abs(den).max() * 1e-3
    return ([0.0] * (4 - order) + [float(v) for v in num],
            [0.0] * (4 - order) + [float(v) for v in den])


@pytest.mark.parametrize("order", [0, 1, 2, 3, 4])
@pytest.mark.parametrize("structure", [0, 1, 2, 3])
def test_controller_equals_the_python_model_to_the_bit(native_dir: Path, tmp_path: Path,
                                                       order: int, structure: int) -> None:
    """Random K of every order, every structure, at 10, 5 and 1 kHz: the same bits.

    Only P_n's phi and gamma may differ (by an ulp or two at 5 kHz, see
    switching2dof_controller.c), so y_ref and what depends on it get 1e-12 there.
    """
    from twodof.fmu.slaves.twodof_switching2dof_controller import Switching2DOFController

    num, den = _random_k(order, 10 * order + structure)
    parameters: dict[str, float] = {"structure": structure, "omega_psi": 50.0 + order}
    parameters.update({f"K.num[{i + 1}]": v for i, v in enumerate(num)})
    parameters.update({f"K.den[{i + 1}]": v for i, v in enumerate(den)})
    names = ("u", "u_ref", "y_ref", "u_fb", "e")
    rng = np.random.default_rng(order + 7 * structure)
    for h in (1e-4, 2e-4, 1e-3):
        native = Slave(native_dir / "Switching2DOFController.fmu", tmp_path, f"c{h}",
                       **parameters)
        python = make_slave(Switching2DOFController, **parameters)
        vrs = [python._by_name[n].vr for n in names]
        got, expected = [], []
        for k, (r, y) in enumerate(rng.normal(size=(200, 2)) * 10.0):
            native.set(r=r, y=y)
            native.fmu.doStep(k * h, h)
            got.append(native.get(*names))
            python.set_real([python._by_name["r"].vr, python._by_name["y"].vr], [r, y])
            python.do_step(k * h, h)
            expected.append(python.get_real(vrs))
        native.close()
        a, b = np.array(got), np.array(expected)
        if structure == 0 or h != 2e-4:
            assert np.array_equal(a, b), f"h = {h}: {np.max(np.abs(a - b), axis=0)}"
        else:
            span = np.maximum(1.0, np.ptp(b, axis=0))
            assert np.all(np.max(np.abs(a - b), axis=0) <= RTOL * span), h


# -- FMU state --------------------------------------------------------------------------------


def _loop_slaves(native_dir: Path, tmp: Path) -> tuple[Slave, Slave]:
    plant = Slave(native_dir / "BeltServoPlant.fmu", tmp, "plant", initialize=False, belt=1)
    ctrl = Slave(native_dir / "Switching2DOFController.fmu", tmp, "ctrl", initialize=False,
                 structure=3)
    plant.fmu.exitInitializationMode()
    ctrl.fmu.exitInitializationMode()
    return plant, ctrl


def _steps(plant: Slave, ctrl: Slave, k0: int, n: int, h: float = 1e-4) -> list[list[float]]:
    """Closed-loop steps k0 .. k0 + n - 1: a 50 rad/s ramp, then a load torque from step 80."""
    rows = []
    for k in range(k0, k0 + n):
        ctrl.set(r=min(50.0, 5000.0 * k * h), y=plant.get("omega")[0])
        ctrl.fmu.doStep(k * h, h)
        plant.set(i=ctrl.get("u")[0], tau_load=1.6 if k >= 80 else 0.0)
        plant.fmu.doStep(k * h, h)
        rows.append([*ctrl.get("u", "u_ref", "y_ref", "u_fb", "e"),
                     *plant.get("theta", "theta_exact", "omega", "omega_exact", "omega_load",
                                "i_applied")])
    return rows


def test_set_state_replays_the_continuation_exactly(native_dir: Path, tmp_path: Path) -> None:
    plant, ctrl = _loop_slaves(native_dir, tmp_path)
    _steps(plant, ctrl, 0, 60)
    saved = plant.fmu.getFMUstate(), ctrl.fmu.getFMUstate()
    first = _steps(plant, ctrl, 60, 100)
    assert len({row[6] for row in first}) > 50  # the angle moves: a real continuation
    plant.fmu.setFMUstate(saved[0])
    ctrl.fmu.setFMUstate(saved[1])
    assert _steps(plant, ctrl, 60, 100) == first
    plant.fmu.freeFMUstate(saved[0])
    ctrl.fmu.freeFMUstate(saved[1])
    plant.close()
    ctrl.close()


def test_serialized_state_continues_in_a_fresh_instance(native_dir: Path,
                                                        tmp_path: Path) -> None:
    plant, ctrl = _loop_slaves(native_dir, tmp_path)
    _steps(plant, ctrl, 0, 60)
    blobs = []
    for slave in (plant, ctrl):
        state = slave.fmu.getFMUstate()
        blobs.append(slave.fmu.serializeFMUstate(state))
        slave.fmu.freeFMUstate(state)
    first = _steps(plant, ctrl, 60, 40)
    plant.close()
    ctrl.close()
    fresh = _loop_slaves(native_dir, tmp_path / "fresh")
    for slave, blob in zip(fresh, blobs, strict=True):
        state = slave.fmu.deSerializeFMUstate(blob)
        slave.fmu.setFMUstate(state)
        slave.fmu.freeFMUstate(state)
    assert _steps(*fresh, 60, 40) == first
    for slave in fresh:
        slave.close()
