"""Tier 3: the built FMUs, loaded and stepped through fmpy."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from twodof.fmu.builder import BUILTIN_FMUS, build_all
from twodof.models.qube import QubeParameters, QubeServo2

pytestmark = pytest.mark.fmu


class _Instance:
    """Minimal fmpy harness: one instance, set/get by name."""

    def __init__(self, path: Path, name: str, tmp: Path, **parameters: float):
        self.md = fmpy.read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        unzip = fmpy.extract(str(path), str(tmp / name))
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=unzip,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for key, value in parameters.items():
            setter = self.fmu.setInteger if isinstance(value, int) else self.fmu.setReal
            setter([self.vr[key]], [value])
        self.fmu.exitInitializationMode()

    def set(self, **values: float) -> None:
        self.fmu.setReal([self.vr[k] for k in values], list(values.values()))

    def get(self, *names: str) -> list[float]:
        return self.fmu.getReal([self.vr[n] for n in names])

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


@pytest.mark.parametrize("name", list(BUILTIN_FMUS))
def test_fmpy_validate_reports_no_problems(fmu_dir: Path, name: str) -> None:
    assert validate_fmu(str(fmu_dir / f"{name}.fmu")) == []


def test_cli_fmpy_validate_says_no_problems(fmu_dir: Path) -> None:
    for name in BUILTIN_FMUS:
        out = subprocess.run([sys.executable, "-m", "fmpy", "validate",
                              str(fmu_dir / f"{name}.fmu")], capture_output=True, text=True,
                             check=False)
        assert out.returncode == 0, out.stdout + out.stderr
        assert "No problems found" in out.stdout


def test_builds_are_byte_identical(fmu_dir: Path, tmp_path: Path) -> None:
    # the pythonfmu FMUs (tests/test_native.py rebuilds the native ones)
    for path in build_all(tmp_path, "python"):
        assert path.read_bytes() == (fmu_dir / path.name).read_bytes()


def test_fmu_is_stamped_with_version_and_content_guid(fmu_dir: Path) -> None:
    import twodof

    md = fmpy.read_model_description(str(fmu_dir / "QubeServo2.fmu"))
    assert md.version == twodof.__version__
    assert md.generationTool.startswith(f"twodof {twodof.__version__}")
    with zipfile.ZipFile(fmu_dir / "QubeServo2.fmu") as zf:
        info = json.loads(zf.read("resources/twodof_fmu.json"))
    assert info["twodof_version"] == twodof.__version__
    other = fmpy.read_model_description(str(fmu_dir / "PDController.fmu"))
    assert md.guid != other.guid


def test_plant_fmu_matches_closed_form_zoh_response(fmu_dir: Path, tmp_path: Path) -> None:
    plant = _Instance(fmu_dir / "QubeServo2.fmu", "plant", tmp_path)
    p = QubeParameters()
    a, b, h, u = p.pole, p.gain, 0.002, 3.0
    q = 2 * np.pi / 2048
    plant.set(v_m=u)
    for k in range(1, 201):
        plant.fmu.doStep((k - 1) * h, h)
        theta, exact, omega, applied = plant.get("theta", "theta_exact", "omega", "v_applied")
        t = k * h
        closed = b * u * (t / a - (1 - np.exp(-a * t)) / a**2)
        # exact ZOH: rounding only (the recursion accumulates ~1e-16 per step)
        assert exact == pytest.approx(closed, rel=1e-11, abs=1e-13)
        assert omega == pytest.approx(b * u * (1 - np.exp(-a * t)) / a, rel=1e-11)
        assert theta == q * round(exact / q)
        assert applied == u
    plant.close()


def test_plant_fmu_saturates_at_its_limits(fmu_dir: Path, tmp_path: Path) -> None:
    plant = _Instance(fmu_dir / "QubeServo2.fmu", "plant", tmp_path, v_min=-5.0, v_max=5.0)
    plant.set(v_m=-12.0)
    plant.fmu.doStep(0.0, 0.002)
    assert plant.get("v_applied") == [-5.0]
    plant.close()


def test_get_set_fmu_state_restores_a_trajectory(fmu_dir: Path, tmp_path: Path) -> None:
    ctrl = _Instance(fmu_dir / "PDController.fmu", "ctrl", tmp_path)
    plant = _Instance(fmu_dir / "QubeServo2.fmu", "plant", tmp_path)
    h = 0.002

    def run(k0: int, n: int) -> list[tuple[float, float]]:
        trace = []
        for k in range(k0, k0 + n):
            ctrl.set(r=2.0, y=plant.get("theta")[0])
            ctrl.fmu.doStep(k * h, h)
            plant.set(v_m=ctrl.get("u")[0])
            plant.fmu.doStep(k * h, h)
            trace.append((ctrl.get("u")[0], plant.get("theta_exact")[0]))
        return trace

    run(0, 25)
    states = [ctrl.fmu.getFMUstate(), plant.fmu.getFMUstate()]
    blobs = [i.fmu.serializeFMUstate(s) for i, s in zip((ctrl, plant), states, strict=True)]
    first = run(25, 50)
    ctrl.fmu.setFMUstate(states[0])
    plant.fmu.setFMUstate(states[1])
    assert run(25, 50) == first  # bit-exact
    for inst, blob in zip((ctrl, plant), blobs, strict=True):
        inst.fmu.setFMUstate(inst.fmu.deSerializeFMUstate(blob))
    assert run(25, 50) == first
    for inst, state in zip((ctrl, plant), states, strict=True):
        inst.fmu.freeFMUstate(state)
    ctrl.close()
    plant.close()


def test_two_instances_with_different_parameters_stay_independent(
        fmu_dir: Path, tmp_path: Path) -> None:
    light = _Instance(fmu_dir / "QubeServo2.fmu", "light", tmp_path, m_d=0.053 * 0.7)
    heavy = _Instance(fmu_dir / "QubeServo2.fmu", "heavy", tmp_path, m_d=0.053 * 1.3)
    models = [QubeServo2(QubeParameters(m_d=0.053 * f)) for f in (0.7, 1.3)]
    for k in range(100):
        u = 10.0 * np.sin(0.05 * k)
        for inst, model in zip((light, heavy), models, strict=True):
            inst.set(v_m=u)
            inst.fmu.doStep(k * 0.002, 0.002)
            model.step(u, 0.002)
    assert light.get("theta_exact") == [models[0].theta]
    assert heavy.get("theta_exact") == [models[1].theta]
    assert abs(models[0].theta - models[1].theta) > 0.1
    light.close()
    heavy.close()


def test_fmu_runs_in_a_process_that_never_imports_twodof(fmu_dir: Path, tmp_path: Path) -> None:
    script = textwrap.dedent(f"""
        import sys
        from fmpy import simulate_fmu
        assert "twodof" not in sys.modules
        result = simulate_fmu({str(fmu_dir / "QubeServo2.fmu")!r}, stop_time=0.1,
                              step_size=0.002, output_interval=0.002,
                              start_values={{"v_m": 3.0}}, output=["theta_exact"])
        runtime = [m for m in sys.modules if m.startswith("twodof")]
        files = sorted({{sys.modules[m].__file__ for m in runtime if m.endswith("slave")}})
        print(result["theta_exact"][-1])
        print("twodof" in sys.modules)
        print(files[0])
    """)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = subprocess.run([sys.executable, "-I", "-c", script], capture_output=True, text=True,
                         cwd=tmp_path, env=env, check=False)
    assert out.returncode == 0, out.stderr
    value, imported, slave_file = out.stdout.split()[-3:]
    p = QubeParameters()
    t = 0.1
    closed = p.gain * 3.0 * (t / p.pole - (1 - np.exp(-p.pole * t)) / p.pole**2)
    assert float(value) == pytest.approx(closed, rel=1e-11)
    assert imported == "False"  # the package twodof itself was never imported
    assert "components" not in slave_file  # the slave base came from the FMU's resources
