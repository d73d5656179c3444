"""The master runs FMI 3.0 co-simulation FMUs, alone and mixed with FMI 2.0 ones in one loop.

The FMUs are the tiny C models of :mod:`fmi3_fmus`, each built as FMI 2.0 and as FMI 3.0
from one model source: any difference between a mixed loop and the all-FMI-2.0 one is the
master's, so the time series must agree to the bit, on the compiled loop and on the Python
loop.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fmi3_fmus import build_test_fmu
from log_capture import twodof_warnings
from twodof.cosim.fmu import FMUDescription
from twodof.cosim.master import Component, Connection, Loop, Master
from twodof.cosim.pool import InstancePool
from twodof.cosim.signals import Step
from twodof.errors import ConfigError, FMUCallError

H = 0.01
ENGINES = ("compiled", "python")


@pytest.fixture(scope="module")
def fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[str, int], Path]:
    """``(model, version) -> FMU file`` for both models in both versions."""
    where = tmp_path_factory.mktemp("fmi3_fmus")
    return {(m, v): build_test_fmu(m, v, where) for m in ("tplant", "tctrl") for v in (2, 3)}


def _loop(fmus: dict[tuple[str, int], Path], plant: int, controller: int, *,
          plant_parameters: dict | None = None, controller_parameters: dict | None = None,
          order: str = "gauss-seidel", controller_period: float = H,
          stop: float = 1.0) -> Loop:
    return Loop(
        components=[
            Component("controller", fmus["tctrl", controller], "controller",
                      period=controller_period, parameters=controller_parameters or {}),
            Component("plant", fmus["tplant", plant], "plant",
                      parameters=plant_parameters or {"a": 1.5}),
        ],
        connections=[Connection("r", "controller.r"), Connection("plant.y", "controller.y"),
                     Connection("controller.u", "plant.u")],
        step=H, stop_time=stop, sources={"r": Step(1.0, time=0.1)}, order=order)


def _run(loop: Loop, engine: str) -> pd.DataFrame:
    master = Master(loop, engine=engine)
    frame = master.run()
    assert master.engine_used == engine
    return frame


def _same_bits(a: pd.DataFrame, b: pd.DataFrame) -> None:
    """Equal to the bit: the same shape, columns and float64 bytes."""
    assert list(a.columns) == list(b.columns)
    assert a.to_numpy().tobytes() == b.to_numpy().tobytes()


def test_description_reads_an_fmi3_array_as_the_array_and_its_elements(fmus) -> None:
    desc = FMUDescription(fmus["tplant", 3])
    assert desc.fmi_version == 3
    c = desc.variables["c"]
    assert c.shape == (3,) and c.fmi_type == "Float64" and c.start == ("1.0", "0.5", "0.25")
    assert [(desc.variables[f"c[{i}]"].array, desc.variables[f"c[{i}]"].index)
            for i in (1, 2, 3)] == [("c", 0), ("c", 1), ("c", 2)]
    assert desc.variables["y"].type == "Real" and desc.variables["y"].vr == 1


@pytest.mark.parametrize("order", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("engine", ENGINES)
def test_mixed_loops_give_the_all_fmi2_time_series_bit_for_bit(fmus, engine: str,
                                                               order: str) -> None:
    # a sampled controller (stride 2): deferred outputs and due slots in both versions
    reference = _run(_loop(fmus, 2, 2, order=order, controller_period=2 * H), engine)
    assert len(reference) == 101 and np.isfinite(reference.to_numpy()).all()
    assert reference["plant.y"].iloc[-1] > 0.1  # the loop did move
    for plant, controller in ((3, 2), (2, 3), (3, 3)):
        _same_bits(_run(_loop(fmus, plant, controller, order=order,
                              controller_period=2 * H), engine), reference)


def test_the_compiled_and_the_python_loop_agree_on_a_mixed_loop(fmus) -> None:
    _same_bits(_run(_loop(fmus, 3, 2), "compiled"), _run(_loop(fmus, 3, 2), "python"))


@pytest.mark.parametrize("engine", ENGINES)
def test_array_parameter_from_element_names_keeps_the_other_start_values(fmus,
                                                                         engine: str) -> None:
    # csum = c[1] + 10 c[2] + 100 c[3]; start values 1, 0.5, 0.25
    loop = _loop(fmus, 3, 2, plant_parameters={"c[2]": 2.0}, stop=0.05)
    frame = _run(loop, engine)
    assert frame["plant.csum"].iloc[-1] == 1.0 + 10 * 2.0 + 100 * 0.25
    # the same values by element names on the FMI 2.0 twin, and as a whole array on FMI 3.0
    twin = _run(_loop(fmus, 2, 2, plant_parameters={"c[2]": 2.0}, stop=0.05), engine)
    _same_bits(frame, twin)
    whole = _run(_loop(fmus, 3, 2, plant_parameters={"c": [1.0, 2.0, 0.25]}, stop=0.05),
                 engine)
    _same_bits(whole, twin)


def test_array_values_are_checked(fmus) -> None:
    with pytest.raises(ConfigError, match=r"FMI 3.0 array of shape \(3,\): give 3 values"):
        Master(_loop(fmus, 3, 2, plant_parameters={"c": [1.0, 2.0]}))
    with pytest.raises(ConfigError, match=r"set it whole or by its elements"):
        Master(_loop(fmus, 3, 2, plant_parameters={"c": [1.0, 2.0, 3.0], "c[1]": 1.0}))
    with pytest.raises(ConfigError, match=r"is Real; got str"):
        Master(_loop(fmus, 3, 2, plant_parameters={"c[3]": "x"}))
    master = Master(_loop(fmus, 3, 2, plant_parameters={"c[3]": 4.0}))
    assert master.parameter_values("plant")["c[3]"] == 4.0
    assert master.parameter_values("plant")["c[1]"] == 1.0
    assert "c" not in master.parameter_values("plant")


@pytest.mark.parametrize("engine", ENGINES)
def test_failing_fmi3_step_is_one_line_and_keeps_the_rows(fmus, engine: str) -> None:
    loop = _loop(fmus, 3, 2, plant_parameters={"a": 1.5, "fail_at": 0.25})
    with pytest.raises(FMUCallError) as info:
        Master(loop, engine=engine).run()
    message = str(info.value)
    assert "\n" not in message
    assert "fmi3DoStep" in message and "'plant'" in message and "Error" in message
    assert "doStep failed on purpose" in message
    results = info.value.results
    assert results is not None and len(results) == 26  # rows of t = 0 ... 0.25
    _same_bits(results, _run(_loop(fmus, 3, 2), engine).iloc[:26])


@pytest.mark.parametrize("engine", ENGINES)
def test_terminate_simulation_stops_cleanly(fmus, engine: str) -> None:
    loop = _loop(fmus, 2, 3, controller_parameters={"terminate_at": 0.5})
    master = Master(loop, engine=engine)
    with twodof_warnings() as warned:  # caplog misses it once a CLI test stopped propagation
        frame = master.run()
    assert master.terminated is not None
    assert (master.terminated.component, master.terminated.reason) == (
        "controller", "terminateSimulation")
    assert master.terminated.time == pytest.approx(0.5, abs=1e-12)
    assert len(frame) == 51  # t = 0 ... 0.5
    _same_bits(frame, _run(_loop(fmus, 2, 2), engine).iloc[:51])
    lines = [text for text in warned if "terminateSimulation" in text]
    assert len(lines) == 1 and "\n" not in lines[0]


def test_pool_resets_fmi3_instances_for_the_next_run(fmus) -> None:
    pool = InstancePool()
    try:
        first = Master(_loop(fmus, 3, 3), pool=pool).run()
        second = Master(_loop(fmus, 3, 3), pool=pool).run()
        assert pool.reused == 2
        _same_bits(first, second)
    finally:
        pool.close()


# -- the scenario key `fmi` ------------------------------------------------------------------

_SCENARIO = Path(__file__).resolve().parent.parent / "scenarios" / "qube_fig3.toml"


def _with_plant_key(tmp_path: Path, line: str) -> Path:
    text = _SCENARIO.read_text().replace('[fmus.plant]\n', f'[fmus.plant]\n{line}\n', 1)
    path = tmp_path / "fmi_key.toml"
    path.write_text(text)
    return path


def test_fmi_key_is_carried_by_loading_with_a_run_level_default(tmp_path: Path) -> None:
    from twodof.cosim.loop_model import FMUReference
    from twodof.scenario.loading import load_case, load_scenario

    def versions(scenario) -> dict[str, int]:
        return {c.name: c.fmu.fmi for c in scenario.base.loop.components
                if isinstance(c.fmu, FMUReference)}

    path = _with_plant_key(tmp_path, "fmi = 3")
    assert versions(load_scenario(path)) == {"controller": 2, "plant": 3}
    assert versions(load_scenario(path, fmi=3)) == {"controller": 3, "plant": 3}
    assert versions(load_scenario(_SCENARIO, fmi=3)) == {"controller": 3, "plant": 3}
    case = load_case(path, "cnf", fmi=3)
    assert {c.fmu.fmi for c in case.loop.components} == {3}
    with pytest.raises(ConfigError, match=r"fmus\.plant\.fmi = 4: must be 2 or 3"):
        load_scenario(_with_plant_key(tmp_path, "fmi = 4"))
    with pytest.raises(ConfigError, match=r"--fmi = 1: must be 2 or 3"):
        load_scenario(_SCENARIO, fmi=1)


def test_resolve_asks_the_builder_for_the_fmi_version(tmp_path: Path, monkeypatch) -> None:
    from twodof.fmu import builder
    from twodof.scenario.loading import load_scenario
    from twodof.scenario.resolve import resolve_scenario

    asked: list[tuple[str, int]] = []

    def ensure_fmu(name, dest_dir, backend, fmi=2):
        asked.append((name, fmi))
        return tmp_path / f"{name}.fmu"

    monkeypatch.setattr(builder, "ensure_fmu", ensure_fmu)
    resolve_scenario(load_scenario(_with_plant_key(tmp_path, "fmi = 3")))
    assert ("QubeServo2", 3) in asked and ("CNFController", 2) in asked


def test_offline_check_describes_a_builtin_fmu_as_fmi3(tmp_path: Path) -> None:
    from twodof.scenario.loading import load_scenario
    from twodof.scenario.offline_check import check_offline

    checks = check_offline(load_scenario(_with_plant_key(tmp_path, "fmi = 3")))
    checked = checks[0].checked
    assert checked is not None
    assert checked.descriptions["plant"].fmi_version == 3
    assert checked.descriptions["controller"].fmi_version == 2
    bad = _with_plant_key(tmp_path, "fmi = 3")
    bad.write_text(bad.read_text().replace("v_min = -15.0", 'v_min = "low"', 1))
    with pytest.raises(ConfigError, match=r"fmus\.plant\.parameters\.v_min.*is Real"):
        check_offline(load_scenario(bad))
