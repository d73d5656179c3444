"""``twodof design`` on plants we did not write: one command → controller FMU, scenario, loop.

Three plants of different structure, none of them ours:

- OpenModelica's ``Mass_Damper`` (gemseo-fmu): stiff, lightly damped, force in N, position
  without a unit, starting 0.5 m from rest (identified: second order);
- OpenModelica's ``MassSpringSubSystem1`` (gemseo-fmu): undamped, the *input is a
  displacement* (the far end of a spring), no units at all, moving at the start;
- ``dc_motor_deg`` (C, written for these tests against the bare FMI headers): volts in,
  degrees and rpm out, a 12.5° sensor offset and an integrator (identified: integrator +
  lag; the degrees reach the controller in radians through the unit definitions alone).

For each, one ``twodof design`` command must write a controller FMU whose start values are
the tuned ones and a scenario that closes the loop, and the loop run on the plant FMU
itself must meet the requested settling time and overshoot *without tolerance*: the tuning
keeps a margin of 20 % on both (``SETTLING_MARGIN``, ``OVERSHOOT_MARGIN``) for the model's
error, which the command measures here (the identified fits are 99.9–100 %).
Re-running the written scenario with ``twodof run`` must give the same figures.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import fmpy
import pandas as pd
import pytest

from plant_fmus import build_dc_motor_deg_fmu

pytestmark = pytest.mark.fmu


@pytest.fixture(scope="module")
def motor(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Return the C plant in degrees and rpm with a sensor offset and an integrator."""
    return build_dc_motor_deg_fmu(tmp_path_factory.mktemp("motor"))


def _twodof(*args: str, fmu_dir: Path | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, **({"TWODOF_FMU_DIR": str(fmu_dir)} if fmu_dir else {})}
    return subprocess.run([sys.executable, "-m", "twodof", *args], capture_output=True,
                          text=True, env=env, check=False)


def _starts(fmu: Path) -> dict[str, float]:
    md = fmpy.read_model_description(str(fmu))
    return {v.name: float(v.start) for v in md.modelVariables
            if v.causality == "parameter" and v.type in ("Real", "Float64")}


def _check_design(proc: subprocess.CompletedProcess, out: Path, name: str, settling: float,
                  overshoot: float, limit: float) -> dict[str, float]:
    """Check the command's files and return its figures, read back from the written run."""
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "on the plant FMU: specs met" in proc.stdout
    assert "Traceback" not in proc.stderr
    fmu, scenario = out / f"{name}.fmu", out / f"{name}.toml"
    assert fmu.is_file() and scenario.is_file()
    md = fmpy.read_model_description(str(fmu), validate=True)
    assert md.coSimulation.modelIdentifier == name
    # the run the command made, read back: every figure within the request
    metrics = json.loads((out / name / "metrics.json").read_text())
    figures = {k.partition(".")[2]: v for k, v in metrics.items()}
    assert figures["settling_time"] <= settling
    assert 100 * figures["overshoot"] <= overshoot
    assert figures["peak_effort"] <= limit
    # the command prints the same figures it measured
    printed = re.search(r"settling time\s+(\S+) s", proc.stdout)
    assert printed and float(printed[1]) == pytest.approx(figures["settling_time"], rel=1e-3)
    return figures


def test_design_a_cnf_for_a_motor_in_degrees_with_offset_and_integrator(
        motor: Path, tmp_path: Path, fmu_dir: Path) -> None:
    out = tmp_path / "tuned"
    proc = _twodof("design", str(motor), "--input", "V", "--output", "angle",
                   "--controller", "cnf", "--settling", "0.3", "--overshoot", "2",
                   "--limit", "10", "--reference", "30", "--out", str(out), fmu_dir=fmu_dir)
    figures = _check_design(proc, out, "Cnf_for_dc_motor_deg", 0.3, 2.0, 10.0)
    assert "identified: integrator_lag model" in proc.stdout
    assert "in SI: y'' = -20 y' + 300 u (y in rad, u in V), y_eq = 0.218166" in proc.stdout
    assert "integrating: no rest output; the datum y_eq = 12.5 is the initial output" \
        in proc.stdout
    assert "natural frequency" not in proc.stdout  # meaningless for an integrator
    # the scenario leaves deg -> rad to the unit definitions and takes off the offset
    text = (out / "Cnf_for_dc_motor_deg.toml").read_text()
    loop = tomllib.loads(text)
    feedback = next(c for c in loop["connections"] if c["from"] == "plant.angle")
    assert "scale" not in feedback
    assert feedback["offset"] == pytest.approx(-12.5 * 3.141592653589793 / 180, rel=1e-12)
    assert loop["sources"]["r"]["value"] == pytest.approx(42.5)  # 30 deg from 12.5
    # the CNF's beta and alpha were chosen for this plant and baked in as start values
    starts = _starts(out / "Cnf_for_dc_motor_deg.fmu")
    assert starts["beta"] > 0 and starts["beta"] != 0.16  # not the QUBE's
    assert starts["u_max"] == 10.0
    # the written scenario runs again with the same figures (a user's next step)
    rerun = tmp_path / "rerun"
    proc = _twodof("run", str(out / "Cnf_for_dc_motor_deg.toml"), "--out", str(rerun),
                   fmu_dir=fmu_dir)
    assert proc.returncode == 0, proc.stderr
    again = json.loads((rerun / "metrics.json").read_text())
    assert {k.partition(".")[2]: v for k, v in again.items()} == figures


def test_design_a_pd_for_openmodelicas_mass_damper(thirdparty: Path, tmp_path: Path,
                                                   fmu_dir: Path) -> None:
    out = tmp_path / "md"
    proc = _twodof("design", "thirdparty:Mass_Damper", "--input", "f", "--output", "y",
                   "--controller", "pd", "--settling", "0.1", "--overshoot", "5",
                   "--limit", "5000", "--reference", "-0.4", "--period", "1e-4",
                   "--out", str(out), fmu_dir=fmu_dir)
    _check_design(proc, out, "PD_for_Mass_Damper", 0.1, 5.0, 5000.0)
    assert "identified: second_order model" in proc.stdout
    # its position declares no unit: one warning line naming it, before the results
    assert proc.stderr.strip() == ("twodof: connected ports without a unit (no unit check "
                                   "or conversion): plant.y")
    loop = tomllib.loads((out / "PD_for_Mass_Damper.toml").read_text())
    assert loop["fmus"]["plant"]["fmu"] == "thirdparty:Mass_Damper"
    force = next(c for c in loop["connections"] if c["to"] == "plant.f")
    assert force["scale"] == 1.0  # V -> N: different dimensions, stated


def test_design_a_linear_2dof_for_an_undamped_spring_driven_by_a_displacement(
        thirdparty: Path, tmp_path: Path, fmu_dir: Path) -> None:
    out = tmp_path / "ms"
    proc = _twodof("design", "thirdparty:MassSpringSubSystem1", "--input", "x2",
                   "--output", "x1", "--controller", "linear", "--settling", "4",
                   "--overshoot", "5", "--limit", "5", "--reference", "0.5", "--rate", "100",
                   "--out", str(out), fmu_dir=fmu_dir)
    _check_design(proc, out, "Linear_for_MassSpringSubSystem1", 4.0, 5.0, 5.0)
    # undamped: the identified damping ratio is about zero (OpenModelica's explicit Euler
    # adds a little negative damping, as for the mass-damper)
    damping = re.search(r"damping ratio (\S+),", proc.stdout)
    assert damping and abs(float(damping[1])) < 0.02


def test_a_tuned_controller_fmu_is_the_same_in_both_backends_and_fmi_versions(
        motor: Path, tmp_path: Path, fmu_dir: Path) -> None:
    from twodof import design_controller, run

    runs = {}
    for backend, fmi in (("native", 2), ("python", 2), ("native", 3), ("python", 3)):
        result = design_controller(
            motor, "V", "angle", "pd", settling=0.3, overshoot=2.0, limit=10.0,
            reference=30.0, out=tmp_path / f"{backend}{fmi}", backend=backend, fmi=fmi,
            fmu_dir=fmu_dir,
            targets=["x86_64-linux-gnu.2.17"] if backend == "native" else None)
        assert result.met, result.measured
        assert fmpy.read_model_description(str(result.controller_fmu)).fmiVersion == f"{fmi}.0"
        starts = _starts(result.controller_fmu)
        assert {k: starts[k] for k in result.tuned.parameters} == result.tuned.parameters
        runs[backend, fmi] = run(result.scenario, progress=False).timeseries
    # the FMUs run the same code with the same start values, in either FMI version (the FMI
    # 3.0 ones in a mixed loop with the FMI 2.0 plant): identical results
    for key, frame in runs.items():
        pd.testing.assert_frame_equal(frame, runs["native", 2], check_exact=True, obj=str(key))


def test_the_api_sorts_its_keyword_arguments_into_the_groups_of_a_design() -> None:
    from twodof.app.api import _design_arguments
    from twodof.app.autodesign import DesignOutput, DesignSpec, IdentificationTest

    spec, test, output, parameters = _design_arguments(
        {"settling": 0.3, "overshoot": 2.0, "limit": 10.0, "reference": 30.0, "rate": 500.0,
         "test": "chirp", "amplitude": 1.5, "duration": 2.0, "period": 1e-3,
         "structures": ["integrator_lag"], "max_delay": 0.01, "min_fit": 90.0,
         "name": "PD_x", "out": "tuned", "backend": "python", "targets": ["t"],
         "fmu_dir": "fmus", "run": False, "parameters": {"J": 1.0}})
    assert spec == DesignSpec(0.3, 2.0, 10.0, 30.0, 500.0)
    assert test == IdentificationTest("chirp", 1.5, 2.0, 1e-3, ["integrator_lag"], 0.01, 90.0)
    assert output == DesignOutput("PD_x", "tuned", "python", ["t"], "fmus", False)
    assert parameters == {"J": 1.0}
    # the defaults are the groups' own
    assert _design_arguments({"settling": 1.0}) == (DesignSpec(1.0), IdentificationTest(),
                                                    DesignOutput(), None)
    with pytest.raises(TypeError, match="unexpected keyword argument 'settle'"):
        _design_arguments({"settle": 1.0})
    with pytest.raises(TypeError, match="missing 1 required keyword-only argument: "
                                        "'settling'"):
        _design_arguments({"overshoot": 1.0})


def test_design_errors_are_one_line(motor: Path, tmp_path: Path, fmu_dir: Path) -> None:
    base = ["design", str(motor), "--input", "V", "--controller", "pd", "--settling", "0.3",
            "--limit", "10", "--reference", "30", "--out", str(tmp_path)]
    cases = [
        (["--output", "angel"], 2, r"--output = 'angel': FMU dc_motor_deg.fmu has no output "
                                   r"'angel' \(outputs: angle, speed\); did you mean 'angle'\?"),
        (["--output", "angle", "--settling", "0.01"], 1,
         r"cannot design for .*: no pd controller meets settling <= 0.01 s, overshoot <= 5 % "
         r"and \|u\| <= 10 for a step of 0.523599 at 1000 Hz \(168 designs tried; the "
         r"closest settles in"),
        (["--output", "angle", "--settling", "0.001"], 1,
         r"the rate 1000 Hz is too slow for a 0.001 s settling time"),
        (["--output", "angle", "--structure", "first_order", "--min-fit", "99.9"], 1,
         r"cannot design for .*: poor fit: the best structure \(first_order\) explains"),
        (["--output", "angle", "--controller", "linear", "--structure", "first_order",
          "--min-fit", "50"], 1,
         r"the linear controller needs a second-order model"),
        (["--output", "angle", "--rate", "nan"], 2, r"--rate = nan: must be a finite number"),
    ]
    for extra, code, message in cases:
        proc = _twodof(*base, *extra, fmu_dir=fmu_dir)
        assert proc.returncode == code, (extra, proc.stderr)
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
        assert re.search(message, lines[0]), lines[0]
