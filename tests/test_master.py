"""Tier 4: the master against a monolithic simulation, orders, rates and failures."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from twodof.cosim.master import Component, Connection, Loop, Master
from twodof.cosim.signals import Source, Step
from twodof.errors import ConfigError, FMUCallError
from twodof.models.monolithic_loop import simulate_loop
from twodof.models.pd import PDController, PDGains
from twodof.models.qube import QubeParameters, QubeServo2

pytestmark = pytest.mark.fmu

H = 0.002
GAINS = {"pd": (6.10, 0.25, 100.0), "pd_retuned": (7.5, 0.23, 150.0)}


def _loop(fmu_dir: Path, gains: tuple[float, float, float], *, order: str = "gauss-seidel",
          stop: float = 0.4, plant: dict | None = None, ctrl_period: float = H,
          source: Source | None = None) -> Loop:
    kp, kd, wf = gains
    return Loop(
        components=[
            Component("plant", fmu_dir / "QubeServo2.fmu", "plant", H,
                      {"v_min": -15.0, "v_max": 15.0, "encoder_counts": 2048, **(plant or {})}),
            Component("controller", fmu_dir / "PDController.fmu", "controller", ctrl_period,
                      {"Kp": kp, "Kd": kd, "omega_f": wf}),
        ],
        connections=[Connection("r", "controller.r"), Connection("plant.theta", "controller.y"),
                     Connection("controller.u", "plant.v_m")],
        step=H, stop_time=stop, sources={"r": source or Step(2.0)}, order=order,
        record=("plant.theta_exact",),
    )


def _monolithic(gains: tuple[float, float, float], n: int, delay: int = 0,
                params: QubeParameters | None = None):
    pd = PDController(PDGains(*gains))
    r = Step(2.0)(H * np.arange(n + 1))
    return simulate_loop(QubeServo2(params), pd, r, H, u_min=-15.0, u_max=15.0,
                         resolution=2 * np.pi / 2048, delay=delay)


@pytest.mark.parametrize("case", list(GAINS))
def test_cosimulation_equals_monolithic_simulation(backend_dir: Path, case: str) -> None:
    frame = Master(_loop(backend_dir, GAINS[case])).run()
    mono = _monolithic(GAINS[case], len(frame) - 1)
    # the FMUs run the same models/ code in the same order: agreement to 1e-9 is required,
    # and in practice it is exact
    np.testing.assert_allclose(frame["plant.theta_exact"], mono.y_exact, rtol=0, atol=1e-9)
    np.testing.assert_allclose(frame["plant.theta"], mono.y, rtol=0, atol=1e-9)
    np.testing.assert_allclose(frame["controller.u"], mono.u, rtol=0, atol=1e-9)
    np.testing.assert_allclose(frame["plant.v_applied"], mono.applied, rtol=0, atol=1e-9)
    assert frame["time"].iloc[-1] == pytest.approx(0.4, abs=1e-15)
    assert len(frame) == 201


def test_jacobi_adds_exactly_one_sample_of_delay(backend_dir: Path) -> None:
    gs = Master(_loop(backend_dir, GAINS["pd"])).run()
    jacobi = Master(_loop(backend_dir, GAINS["pd"], order="jacobi")).run()
    n = len(gs) - 1
    # Jacobi equals the monolithic loop with one sample of delay on the actuator path ...
    delayed = _monolithic(GAINS["pd"], n, delay=1)
    np.testing.assert_allclose(jacobi["plant.theta_exact"], delayed.y_exact, rtol=0, atol=1e-9)
    # ... and not the undelayed loop
    assert np.max(np.abs(jacobi["plant.theta_exact"] - gs["plant.theta_exact"])) > 1e-3
    # sample by sample: GS applies u_k over [t_k, t_k+1), Jacobi applies u_{k-1}
    u_gs, v_gs = gs["controller.u"].to_numpy(), gs["plant.v_applied"].to_numpy()
    u_j, v_j = jacobi["controller.u"].to_numpy(), jacobi["plant.v_applied"].to_numpy()
    np.testing.assert_array_equal(v_gs[1:], np.clip(u_gs[1:], -15, 15))
    np.testing.assert_array_equal(v_j[2:], np.clip(u_j[1:-1], -15, 15))
    assert v_j[1] == 0.0  # the controller's start value is what the plant sees first


def test_multirate_controller_holds_between_its_samples(fmu_dir: Path) -> None:
    frame = Master(_loop(fmu_dir, GAINS["pd"], ctrl_period=2 * H)).run()
    u = frame["controller.u"].to_numpy()
    np.testing.assert_array_equal(u[1::2], u[2::2])  # changes only at even ticks
    theta = frame["plant.theta_exact"].to_numpy()
    assert np.all(np.diff(theta[1:]) != 0)  # the plant still moves every base step


def test_integer_ticks_do_not_accumulate_time_error(fmu_dir: Path) -> None:
    frame = Master(_loop(fmu_dir, GAINS["pd"], stop=1.0)).run()
    np.testing.assert_array_equal(frame["time"].to_numpy(), H * np.arange(501))


def test_a_plant_with_different_parameters_is_independent(fmu_dir: Path) -> None:
    heavy = {"m_d": 0.053 * 1.3, "r_d": 0.0248 * 1.3}
    frame = Master(_loop(fmu_dir, GAINS["pd"], plant=heavy)).run()
    mono = _monolithic(GAINS["pd"], len(frame) - 1,
                       params=QubeParameters(m_d=0.053 * 1.3, r_d=0.0248 * 1.3))
    np.testing.assert_allclose(frame["plant.theta_exact"], mono.y_exact, rtol=0, atol=1e-9)


@dataclasses.dataclass(frozen=True)
class _NaNAfter(Source):
    """A faulty reference that turns NaN from ``t_bad`` on (only tests build this)."""

    t_bad: float = 0.1
    lead: float = 0.0

    def _shape(self, t: np.ndarray) -> np.ndarray:
        return np.where(t >= self.t_bad - 1e-12, np.nan, 2.0)


def test_fmu_failure_keeps_results_up_to_the_last_good_point(fmu_dir: Path) -> None:
    loop = _loop(fmu_dir, GAINS["pd"], source=_NaNAfter(0.1))
    with pytest.raises(FMUCallError) as info:
        Master(loop).run()
    err = info.value
    assert err.component == "controller" and err.function == "fmi2DoStep"
    assert err.time == pytest.approx(0.1)
    assert "\n" not in str(err) and "input r = nan" in str(err)
    # rows t_0 ... t_50: the tick at which the controller failed is the last recorded one
    assert len(err.results) == 51
    assert not err.results["plant.theta"].isna().any()


@pytest.mark.parametrize(
    ("change", "key", "message"),
    [
        (lambda lp, d: dataclasses.replace(lp, connections=[
            *lp.connections[:2], Connection("controller.u", "plant.vm", "connections[2]")]),
         "connections[2].to = 'plant.vm'", "no variable 'vm'; did you mean 'v_m'?"),
        (lambda lp, d: dataclasses.replace(lp, connections=[
            Connection("plant.v_m", "controller.r", "connections[0]"), *lp.connections[1:]]),
         "connections[0].from = 'plant.v_m'", "is input"),
        (lambda lp, d: dataclasses.replace(lp, components=[
            dataclasses.replace(lp.components[0], fmu=d / "Nope.fmu", key="fmus.plant"),
            lp.components[1]]),
         "fmus.plant.fmu", "no such FMU file"),
        (lambda lp, d: dataclasses.replace(lp, components=[
            lp.components[0],
            dataclasses.replace(lp.components[1], period=0.003, key="fmus.controller")]),
         "fmus.controller.period = 0.003", "not an integer multiple of the base step"),
        (lambda lp, d: dataclasses.replace(lp, components=[
            dataclasses.replace(lp.components[0], parameters={"m_d": math.nan},
                                key="fmus.plant"), lp.components[1]]),
         "fmus.plant.parameters.m_d = nan", "must not be NaN"),
        (lambda lp, d: dataclasses.replace(lp, step=-0.002), "step = -0.002", "> 0"),
        (lambda lp, d: dataclasses.replace(lp, order="jakobi"), "order = 'jakobi'",
         "did you mean 'jacobi'?"),
    ],
)
def test_bad_loops_give_one_line_errors(fmu_dir: Path, change, key: str, message: str) -> None:
    with pytest.raises(ConfigError) as info:
        Master(change(_loop(fmu_dir, GAINS["pd"]), fmu_dir))
    text = str(info.value)
    assert "\n" not in text
    assert key in text and message in text


def test_a_slow_plant_publishes_its_outputs_when_its_step_ends(fmu_dir: Path) -> None:
    loop = _loop(fmu_dir, GAINS["pd"])
    plant = dataclasses.replace(loop.components[0], period=2 * H)
    frame = Master(dataclasses.replace(loop, components=[plant, *loop.components[1:]])).run()
    theta = frame["plant.theta_exact"].to_numpy()
    # the plant steps at even ticks over 2h: its output changes only at even rows, where
    # its step ends, and stays for the odd row in between
    odd, before = theta[1::2], theta[0::2][: len(theta[1::2])]
    np.testing.assert_array_equal(odd, before)
    assert theta[1] == 0.0 and theta[2] != 0.0
    # and equals a model stepped 2h with the controller's first command (the PD sees y = 0)
    model = QubeServo2()
    model.step(float(frame["controller.u"].iloc[1]), 2 * H)
    assert theta[2] == model.theta


@pytest.mark.fmu
def test_a_record_larger_than_memory_is_refused_before_anything_runs(fmu_dir: Path,
                                                                    tmp_path: Path) -> None:
    # 1e9 s at 2 ms: 5e11 rows; the check reads the model descriptions only
    from twodof.cosim.master import available_memory
    from twodof.scenario.loading import load_scenario
    from twodof.scenario.resolve import resolve_scenario
    from twodof.scenario.runner import check_scenario

    text = (Path(__file__).resolve().parent.parent / "scenarios" / "qube_pd_step.toml"
            ).read_text()
    path = tmp_path / "long.toml"
    path.write_text(text.replace("stop_time = 0.6", "stop_time = 1e9", 1))
    assert available_memory() is not None  # Linux: MemAvailable
    with pytest.raises(ConfigError) as info:
        check_scenario(resolve_scenario(load_scenario(path, fmu_dir)))
    text = str(info.value)
    assert info.value.key == "simulation.stop_time" and "\n" not in text
    assert "500000000001 rows x" in text and "TiB of memory" in text and "available" in text
