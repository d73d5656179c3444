"""Third-party plants: identification, designs, the mass-damper scenario and mapping errors."""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import numpy as np
import pytest

from slave_helpers import write_model_exchange_only
from twodof.app.identify import identify_plant
from twodof.cosim.master import Component, Connection, Loop, Master
from twodof.cosim.signals import Constant
from twodof.design.second_order import SecondOrderModel, fit_second_order, pd_pole_placement
from twodof.errors import ConfigError

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "thirdparty_mass_damper.toml"


# -- tier 1: numerics --------------------------------------------------------------------

def test_fit_recovers_an_exact_second_order_model() -> None:
    from twodof.models.linear import ZOHStepper

    true = SecondOrderModel(a0=-400.0, a1=-6.0, b=2.0, y_eq=0.3)
    A, B, C = true.state_space()
    stepper = ZOHStepper(A, B, C, x0=np.array([-0.3, 0.0]))  # starts at y = 0
    h, n = 1e-4, 20000
    u = np.where(np.arange(n + 1) * h >= 0.5, 5.0, 0.0)
    y = np.empty(n + 1)
    applied = np.zeros(n + 1)
    for k in range(n + 1):
        y[k] = stepper.state[0] + true.y_eq
        if k < n:
            stepper.step(u[k], h)
            applied[k + 1] = u[k]
    fit = fit_second_order(h * np.arange(n + 1), applied, y)
    # central differences err by O((omega h)^2) = 4e-6 relative at 20 rad/s, 10 kHz; the
    # step's half-sample smearing adds about as much: 1e-4 covers both with margin
    assert fit.a0 == pytest.approx(true.a0, rel=1e-4)
    assert fit.a1 == pytest.approx(true.a1, rel=1e-3)
    assert fit.b == pytest.approx(true.b, rel=1e-4)
    assert fit.y_eq == pytest.approx(true.y_eq, abs=1e-6)


def test_fit_needs_excitation_and_finite_data() -> None:
    t = np.arange(100) * 1e-3
    with pytest.raises(ValueError, match="does not determine"):
        fit_second_order(t, np.zeros(100), np.zeros(100))
    with pytest.raises(ValueError, match="non-finite"):
        fit_second_order(t, np.zeros(100), np.full(100, np.nan))


def test_pd_pole_placement_places_the_pair_and_removes_the_static_error() -> None:
    model = SecondOrderModel(a0=-10000.0, a1=-10.0, b=1.0)
    g = pd_pole_placement(model, omega_n=150.0, zeta=0.7, omega_f=1e9)
    # closed loop s^2 - (a1 - b Kd) s - (a0 - b Kp) = s^2 + 2 zeta w s + w^2
    assert -(model.a1 - model.b * g["Kd"]) == pytest.approx(2 * 0.7 * 150.0, rel=1e-12)
    assert -(model.a0 - model.b * g["Kp"]) == pytest.approx(150.0**2, rel=1e-12)
    # static gain from r to y: b Kp b_w / w^2 = 1
    assert model.b * g["Kp"] * g["b"] / 150.0**2 == pytest.approx(1.0, rel=1e-12)
    with pytest.raises(ValueError, match="below the plant"):
        pd_pole_placement(model, omega_n=50.0, zeta=0.7, omega_f=1000.0)


# -- the OpenModelica mass-damper --------------------------------------------------------

def _design_numbers() -> dict[str, float]:
    data = tomllib.loads(SCENARIO.read_text())
    return {k: data["fmus"]["controller"]["design"][k] for k in ("a0", "a1", "b")}


@pytest.mark.fmu
def test_identification_reproduces_the_numbers_in_the_scenario(thirdparty: Path) -> None:
    model = identify_plant(thirdparty / "Mass_Damper.fmu", "f", "y", amplitude=100.0,
                           step_time=1.0, duration=2.0, period=1e-4)
    written = _design_numbers()
    # the scenario holds them to 6 digits
    for name, value in written.items():
        assert getattr(model, name) == pytest.approx(value, rel=1e-5), name
    assert model.y_eq == pytest.approx(-0.5, abs=1e-6)
    # the Modelica model is m = 1 kg, d = 10 N s/m, c = 1e4 N/m; the FMU integrates with
    # explicit Euler at the 1e-4 s step, which adds omega^2 h = 1 1/s of negative damping:
    # the identified a1 is -9.0, what the FMU really does, not the -10 of its equations
    assert model.a0 == pytest.approx(-1e4, rel=1e-3)
    assert model.a1 == pytest.approx(-10.0 + 1e4 * 1e-4, rel=1e-2)
    assert model.b == pytest.approx(1.0, rel=1e-3)


@pytest.mark.fmu
def test_mass_damper_loops_settle_on_the_commanded_position(scenario_run) -> None:
    result, _ = scenario_run("thirdparty_mass_damper")
    m = result.metric_values
    for case, frame in result.frames.items():
        # the mass starts at y = 0, 0.5 m from its rest position; the command is -0.4 m
        assert frame["plant.position"].iloc[0] == 0.0
        assert m[f"{case}.settling_time"] < 0.1, case  # 2 % band of the 0.4 m move
        assert abs(m[f"{case}.final_error"]) < 1e-9, case
        assert m[f"{case}.overshoot"] < 0.05, case


def _loop(fmu: Path, fmu_dir: Path, **conn) -> Loop:
    return Loop(
        components=[
            Component("controller", fmu_dir / "PDController.fmu", "controller", 1e-3,
                      {"Kp": 100.0}),
            Component("plant", fmu, "plant", 1e-4, ports=conn.pop("ports", {})),
        ],
        connections=[Connection("r", "controller.r"),
                     Connection(conn.pop("output", "plant.y"), "controller.y"),
                     Connection("controller.u", conn.pop("input", "plant.f"),
                                scale=conn.pop("scale", 1.0))],
        step=1e-4, stop_time=0.01, sources={"r": Constant(0.0)},
    )


@pytest.mark.fmu
def test_mapping_errors_are_one_line_config_errors(thirdparty: Path, fmu_dir: Path,
                                                   tmp_path: Path) -> None:
    md = thirdparty / "Mass_Damper.fmu"
    cases = [
        (dict(input="plant.force"), r"has no variable 'force'"),
        (dict(output="plant.spring.c"), r"'plant.spring.c' is parameter; a connection must "
                                        r"start at an output"),
        (dict(input="plant.y"), r"'plant.y' is output; a connection must end at an input"),
        (dict(scale=None), r"unit mismatch: 'controller.u' is in 'V' and 'plant.f' in 'N'"),
        (dict(ports={"force": "nope"}), r"has no variable 'nope'"),
    ]
    for changes, message in cases:
        with pytest.raises(ConfigError, match=message) as info:
            Master(_loop(md, fmu_dir, **changes))
        assert "\n" not in str(info.value)
    # the mapped loop itself is accepted: ports, scale
    Master(_loop(md, fmu_dir, ports={"force": "f", "position": "y"}, input="plant.force",
                 output="plant.position"))
    # a Model-Exchange-only FMU (the same FMU without its CoSimulation element)
    me_only = write_model_exchange_only(md, tmp_path / "Mass_Damper_ME.fmu")
    with pytest.raises(ConfigError, match=r"does not support co-simulation \(Model Exchange "
                                          r"only\)"):
        Master(_loop(me_only, fmu_dir))
    # an FMI 3.0 FMU is read (twodof runs FMI 3.0), and its names are checked as any FMU's
    with pytest.raises(ConfigError, match=r"\(FMU3Model.fmu\) has no variable"):
        Master(_loop(thirdparty / "FMU3Model.fmu", fmu_dir))


@pytest.mark.fmu
def test_cli_reports_mapping_errors_in_one_line(thirdparty: Path, fmu_dir: Path,
                                                tmp_path: Path) -> None:
    text = SCENARIO.read_text().replace('fmu = "thirdparty:Mass_Damper"',
                                        f'fmu = "{thirdparty / "FMU3Model.fmu"}"')
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    env = {**os.environ, "TWODOF_FMU_DIR": str(fmu_dir)}
    proc = subprocess.run([sys.executable, "-m", "twodof", "check", str(bad)],
                          capture_output=True, text=True, env=env, check=False)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert "fmus.plant" in lines[0] and "FMU3Model.fmu) has no variable" in lines[0]


def test_scenario_design_numbers_are_consistent() -> None:
    # the cases repeat the identified model: keep them equal to the base design's
    data = tomllib.loads(SCENARIO.read_text())
    base = {k: data["fmus"]["controller"]["design"][k] for k in ("a0", "a1", "b")}
    for case in data["cases"].values():
        design = case.get("fmus", {}).get("controller", {}).get("design")
        if design:
            assert {k: design[k] for k in base} == base
    assert math.isclose(data["connections"][0]["offset"], 0.5)


def test_fetch_is_pinned(tmp_path: Path) -> None:
    from twodof.scenario.thirdparty import THIRDPARTY, fetch_thirdparty

    paths = fetch_thirdparty(tmp_path)
    assert [p.name for p in paths] == [f.name for f in THIRDPARTY]
    # a tampered file is replaced by the checked one
    paths[0].write_bytes(b"not an fmu")
    fetch_thirdparty(tmp_path)
    assert zipfile.is_zipfile(paths[0])
    shutil.rmtree(tmp_path)


@pytest.mark.fmu
def test_cli_identify_prints_the_model_and_rejects_a_wrong_input(thirdparty: Path) -> None:
    md = str(thirdparty / "Mass_Damper.fmu")
    args = [sys.executable, "-m", "twodof", "identify", md, "--output", "y",
            "--amplitude", "100", "--period", "1e-4"]
    proc = subprocess.run([*args, "--input", "f"], capture_output=True, text=True,
                          check=False)
    assert proc.returncode == 0, proc.stderr
    assert "second_order model, fit 99.99" in proc.stdout
    # the explicit-Euler FMU's model (see the scenario): a0 = -10004.5, a1 = -9.004, y_eq
    # = -0.5 m; output error at a 1e-4 s step recovers them to 1e-4 relative
    found = re.search(r"in the plant's units: y'' = (\S+) y' - (\S+) \(y - y_eq\) \+ (\S+) u "
                      r"\(y in no unit, u in N\), y_eq = (\S+)", proc.stdout)
    assert found, proc.stdout
    a1, a0, b, y_eq = (float(v) for v in found.groups())
    assert (a1, -a0, b, y_eq) == pytest.approx((-9.004, -10004.5, 1.0004, -0.5), rel=2e-4)
    assert "natural frequency 100.02" in proc.stdout
    proc = subprocess.run([*args, "--input", "force"], capture_output=True, text=True,
                          check=False)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1
    assert "has no variable 'force'" in proc.stderr
    # a typo in --output: one line with the outputs and a suggestion, no traceback
    proc = subprocess.run([*args[:6], "yy", *args[7:], "--input", "f"], capture_output=True,
                          text=True, check=False)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert "--output = 'yy': FMU Mass_Damper.fmu has no output 'yy'" in proc.stderr
    assert "did you mean 'y'?" in proc.stderr and "Traceback" not in proc.stderr


def test_derived_figures_of_a_model_without_stable_equilibrium_are_not_defined() -> None:
    import math

    from twodof.design.second_order import SecondOrderModel

    stable = SecondOrderModel(a0=-100.0, a1=-10.0, b=5.0, y_eq=0.0, residual=0.0)
    assert stable.natural_frequency == 10.0 and stable.damping_ratio == 0.5
    assert stable.static_gain == 0.05
    for a0 in (0.0, 3.0):  # integrating, unstable: -b/a0 is no steady state
        model = SecondOrderModel(a0=a0, a1=-10.0, b=5.0, y_eq=0.0, residual=0.0)
        assert math.isnan(model.static_gain) and math.isnan(model.natural_frequency)
