"""``twodof export``: python-control systems and PID laws as FMUs, on both backends.

Each exported FMU is driven through fmpy one period at a time (the input set, ``doStep``,
the output read: ``y_k``, held over ``[t_k, t_k + T)``) and compared with

* ``ct.forced_response`` of the discrete system it runs, to 1e-12 in the linear range (the
  FMU sums each product in index order, numpy's ``@`` in the BLAS's order: the two differ by
  rounding, a few ulps of the signals' size ~1 over at most 200 steps of stable or
  integrating dynamics, far below 1e-12);
* hand computations of saturation, dead zone, quantization and both anti-windups, to 1e-12
  (the decimal inputs such as 0.6 are not exact in binary: the formulas in exact arithmetic
  differ from the doubles by rounding only);
* each other: the pythonfmu and the native FMU give the same bits.
"""

from __future__ import annotations

import math
import re
import zipfile
from pathlib import Path

import control as ct
import fmpy
import numpy as np
import pytest
from fmpy.fmi3 import FMU3Slave

from native_harness import Slave, fmi_status
from twodof.app.cli import main
from twodof.app.export import Signal
from twodof.app.export import export_fmu as export_one_version
from twodof.errors import ConfigError

pytestmark = pytest.mark.fmu

ROOT = Path(__file__).resolve().parent.parent
PAGE = ROOT / "components" / "docs" / "export.md"
BACKENDS = ("python", "native")
#: Agreement with ct.forced_response (module notes).
TOL = 1e-12


def export_fmu(*args, **kwargs):
    """Export as a user asking for every FMU would: both backends, FMI 2.0 and 3.0."""
    return export_one_version(*args, **{"fmi": "all", **kwargs})


def drive(path: Path, tmp: Path, inputs: dict[str, np.ndarray], outputs: list[str],
          period: float, **parameters: float) -> np.ndarray:
    """Step the FMU one period per sample; return the outputs after each step, (N, len)."""
    if fmpy.read_model_description(str(path)).fmiVersion.startswith("3"):
        return drive3(path, tmp, inputs, outputs, period, **parameters)
    slave = Slave(path, tmp, **parameters)
    count = len(next(iter(inputs.values())))
    rows = []
    for k in range(count):
        slave.set(**{name: float(values[k]) for name, values in inputs.items()})
        slave.fmu.doStep(k * period, period)
        rows.append(slave.get(*outputs))
    slave.close()
    return np.array(rows)


def drive3(path: Path, tmp: Path, inputs: dict[str, np.ndarray], outputs: list[str],
           period: float, **parameters: float) -> np.ndarray:
    """:func:`drive` through fmpy's FMU3Slave (scalar parameters set by their value reference)."""
    md = fmpy.read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = fmpy.extract(str(path), str(tmp / f"fmi3_{path.parent.name}_{path.stem}"))
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzip,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="driven")
    fmu.instantiate()
    fmu.enterInitializationMode(startTime=0.0)
    for key, value in parameters.items():
        fmu.setFloat64([vr[key]], [float(value)])
    fmu.exitInitializationMode()
    rows = []
    for k in range(len(next(iter(inputs.values())))):
        fmu.setFloat64([vr[n] for n in inputs], [float(v[k]) for v in inputs.values()])
        fmu.doStep(k * period, period)
        rows.append(fmu.getFloat64([vr[n] for n in outputs]))
    fmu.terminate()
    fmu.freeInstance()
    return np.array(rows)


def both(out, tmp: Path, inputs: dict[str, np.ndarray], outputs: list[str]) -> np.ndarray:
    """Drive every FMU of the export; assert they agree bit for bit; return the outputs.

    Every FMU: two backends, FMI 2.0 and 3.0.
    """
    period = out.config["period"]
    assert sorted(out.fmus) == sorted((b, v) for b in BACKENDS for v in (2, 3))
    results = {key: drive(path, tmp, inputs, outputs, period) for key, path in out.fmus.items()}
    for key, result in results.items():
        assert np.array_equal(result, results["python", 2]), f"{key} differs from python FMI 2.0"
    return results["python", 2]


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return tmp_path_factory.mktemp("exported")


def test_lead_lag_equals_forced_response(fmus, tmp_path):
    lead_lag = ct.tf([0.2, 1.0], [0.02, 1.0]) * ct.tf([1.0, 2.0], [1.0, 0.1])
    out = export_fmu(lead_lag, rate=100.0, method="tustin", prewarp=20.0, name="LeadLag",
                     inputs=[Signal("e", "rad")], outputs=[Signal("u", "V")], dest=fmus)
    t = np.arange(200) * 0.01
    e = np.sin(3.0 * t) + 0.5 * (t > 0.5)
    expected = ct.forced_response(out.system, T=t, U=e).outputs
    got = both(out, tmp_path, {"e": e}, ["u"])[:, 0]
    assert np.abs(got - expected).max() <= TOL
    assert out.system.dt == 0.01
    # the matrices and x0 are parameters A[i,j] ... x0[i], 1-based
    names = {v.name for v in out.interface.variables()}
    assert {"A[1,1]", "A[2,2]", "B[2,1]", "C[1,2]", "D[1,1]", "x0[2]", "T"} <= names


def test_pid_with_anti_windup_equals_forced_response_in_the_linear_range(fmus, tmp_path):
    out = export_fmu(pid=(2.0, 10.0, 0.05), pid_filter=100.0, b=0.8, c=0.5, rate=200.0,
                     method="tustin", outputs=[Signal("u", "V", minimum=-100.0, maximum=100.0)],
                     anti_windup="back-calculation", tracking_time=0.1, name="PidLinear",
                     dest=fmus)
    assert "back-calculation" in out.interface.description
    t = np.arange(200) * 0.005
    r = (t > 0.1).astype(float)
    y = 0.3 * np.sin(5.0 * t)
    expected = ct.forced_response(out.system, T=t, U=np.vstack([r, y])).outputs
    got = both(out, tmp_path, {"r": r, "y": y}, ["u"])[:, 0]
    assert np.abs(got).max() < 100.0  # never saturated: the linear range
    assert np.abs(got - expected).max() <= TOL


def test_mimo_state_space_from_an_npz_file(fmus, tmp_path):
    A = np.array([[-1.0, 2.0, 0.0], [0.0, -3.0, 1.0], [0.5, 0.0, -2.0]])
    B = np.array([[1.0, 0.0], [0.0, 2.0], [1.0, -1.0]])
    C = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
    D = np.array([[0.0, 0.5], [0.1, 0.0]])
    file = tmp_path / "plant.npz"
    np.savez(file, A=A, B=B, C=C, D=D)
    assert main(["export", "--ss", str(file), "--rate", "50", "--name", "Mimo", "--input",
                 "u1:V", "--input", "u2:V", "--output", "y1:rad", "--output", "y2:rad",
                 "--dest", str(fmus)]) == 0
    system = ct.ss(A, B, C, D).sample(0.02, method="zoh")
    t = np.arange(150) * 0.02
    u = np.vstack([np.cos(2.0 * t), (t > 1.0) * 1.0])
    expected = ct.forced_response(system, T=t, U=u).outputs.T
    paths = {"python": fmus / "Mimo.fmu", "native": fmus / "native" / "Mimo.fmu"}
    results = [drive(paths[b], tmp_path, {"u1": u[0], "u2": u[1]}, ["y1", "y2"], 0.02)
               for b in BACKENDS]
    assert np.array_equal(results[0], results[1])
    # the FMU's matrices are python-control's ZOH of the same system (scipy's expm), so
    # the comparison is of the step loops
    assert np.abs(results[0] - expected).max() <= TOL


def test_saturation_dead_zone_limits_and_quantization_by_hand(fmus, tmp_path):
    # x+ = 0.5 x + w, v = x + 2 w, w = dead_zone(clip(e, -1, 1), 0.1),
    # u_exact = clip(v, -0.5, 2), u = 0.25 round(u_exact / 0.25)
    system = ct.ss([[0.5]], [[1.0]], [[1.0]], [[2.0]], 0.1)
    out = export_fmu(system, name="Shaped", dest=fmus,
                     inputs=[Signal("e", "1", minimum=-1.0, maximum=1.0, dead_zone=0.1)],
                     outputs=[Signal("u", "1", minimum=-0.5, maximum=2.0, resolution=0.25)])
    e = np.array([0.05, 0.6, 5.0, -2.0, 5.0])
    got = both(out, tmp_path, {"e": e}, ["u", "u_exact", "x[1]"])
    expected = np.array([
        # e = 0.05: inside the dead zone, w = 0: v = 0, x+ = 0
        [0.0, 0.0, 0.0],
        # e = 0.6: w = 0.5: v = 0 + 1.0 = 1.0; x+ = 0.5
        [1.0, 1.0, 0.5],
        # e = 5 clipped to 1: w = 0.9: v = 0.5 + 1.8 = 2.3, limited to 2.0; x+ = 0.25 + 0.9
        [2.0, 2.0, 1.15],
        # e = -2 clipped to -1: w = -0.9: v = 1.15 - 1.8 = -0.65, limited to -0.5;
        # x+ = 0.575 - 0.9 = -0.325
        [-0.5, -0.5, -0.325],
        # w = 0.9: v = -0.325 + 1.8 = 1.475, quantized to 1.5; x+ = -0.1625 + 0.9 = 0.7375
        [1.5, 1.475, 0.7375],
    ])
    assert np.abs(got - expected).max() <= TOL


@pytest.mark.parametrize("scheme", ["back-calculation", "conditional", "none"])
def test_pi_anti_windup_by_hand(fmus, tmp_path, scheme):
    # PI, ZOH at T = 0.01 s: x+ = x + T (r - y) [+ L (u - v)], v = Ki x + Kp (r - y),
    # u = clip(v, -1, 1); Kp = 2, Ki = 10; back-calculation L = T / (Tt Ki) = 0.01 (Tt = 0.1);
    # r = 1, y = 0.65: v_k = 0.7 + 10 x_k with x_k = 0.0035 k until v exceeds 1 at k = 9
    name = {"back-calculation": "PiBack", "conditional": "PiCond", "none": "PiFree"}[scheme]
    out = export_fmu(pid=(2.0, 10.0, 0.0), rate=100.0,
                     outputs=[Signal("u", "V", minimum=-1.0, maximum=1.0)],
                     anti_windup=scheme, tracking_time=0.1 if scheme != "none" else None,
                     name=name, dest=fmus)
    n = 12
    got = both(out, tmp_path, {"r": np.ones(n), "y": np.full(n, 0.65)}, ["u", "x[1]"])
    linear = [[0.7 + 0.035 * k, 0.0035 * (k + 1)] for k in range(9)]
    assert np.abs(got[:9] - np.array(linear)).max() <= TOL
    if scheme == "back-calculation":
        # k = 9: x = 0.0315, v = 1.015, u = 1: x+ = 0.0315 + 0.0035 + 0.01 (1 - 1.015)
        # k = 10: v = 0.7 + 0.3485 = 1.0485: x+ = 0.03485 + 0.0035 - 0.000485
        tail = [[1.0, 0.03485], [1.0, 0.037865]]
    elif scheme == "conditional":
        # saturated from k = 9 on: the integrator holds x = 0.0315
        tail = [[1.0, 0.0315], [1.0, 0.0315]]
    else:  # winds up: x grows by 0.0035 per step
        tail = [[1.0, 0.035], [1.0, 0.0385]]
    assert np.abs(got[9:11] - np.array(tail)).max() <= TOL
    assert scheme in out.interface.description or scheme == "none"


def test_steady_state_start(fmus, tmp_path):
    plant = ct.tf([3.0], [0.5, 1.0])  # DC gain 3
    out = export_fmu(plant, rate=20.0, steady_state=2.0, name="Steady", dest=fmus,
                     inputs=["v"], outputs=["w"])
    assert out.interface.start("v") == 2.0
    got = both(out, tmp_path, {"v": np.full(10, 2.0)}, ["w"])[:, 0]
    # at rest from the first sample on: w = 3 * 2 (the discrete DC gain is the continuous one)
    assert np.abs(got - 6.0).max() <= 1e-12 * 6.0 * 10
    slave = Slave(out.fmus["native", 2], tmp_path)
    assert slave.get("w") == pytest.approx([6.0], abs=1e-12)  # the output at initialization
    slave.close()


def test_steps_only_at_its_period(fmus, tmp_path):
    out = export_fmu(ct.tf([1.0], [1.0, 1.0]), rate=10.0, name="Periodic", dest=fmus)
    for backend in BACKENDS:
        with zipfile.ZipFile(out.fmus[backend, 2]) as zf:
            xml = zf.read("modelDescription.xml").decode()
        assert re.search(r'canHandleVariableCommunicationStepSize="false"', xml)
        slave = Slave(out.fmus[backend, 2], tmp_path, name=f"period_{backend}")
        status = fmi_status(lambda s=slave: s.fmu.doStep(0.0, 0.2))
        # native: fmi2Error; pythonfmu: the slave's refusal, fmi2Discard (twodof.fmu.slave)
        assert status == (3 if backend == "native" else 2)
        assert "steps only at its period T = 0.1 s, not by 0.2 s" in slave.messages[-1][1]
        if backend == "python":  # a discarded step leaves the instance usable
            assert fmi_status(lambda s=slave: s.fmu.doStep(0.0, 0.1)) == 0
        slave.close()
        # FMI 3.0: both backends say fmi3Error (pythonfmu3's slave can), nothing changed
        path = out.fmus[backend, 3]
        with zipfile.ZipFile(path) as zf:
            xml = zf.read("modelDescription.xml").decode()
        assert re.search(r'canHandleVariableCommunicationStepSize="false"', xml)
        md = fmpy.read_model_description(str(path))
        fmu = FMU3Slave(guid=md.guid, unzipDirectory=fmpy.extract(
                        str(path), str(tmp_path / f"period3_{backend}")),
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName="p3")
        fmu.instantiate()
        fmu.enterInitializationMode(startTime=0.0)
        fmu.exitInitializationMode()
        assert fmi_status(lambda f=fmu: f.doStep(0.0, 0.2)) == 3
        fmu.freeInstance()


@pytest.mark.parametrize(("call", "message"), [
    (lambda: export_fmu(ct.tf([1.0, 2.0, 3.0], [1.0, 10.0]), rate=100.0),
     "improper (numerator degree 2 > denominator degree 1)"),
    (lambda: export_fmu(ct.ss([[math.nan]], [[1.0]], [[1.0]], [[0.0]]), rate=10.0),
     "A has a NaN or infinite entry"),
    (lambda: export_fmu(ct.tf([1.0], [1.0, 1.0]), rate=10.0, method="euler"),
     "unknown discretization"),
    (lambda: export_fmu(ct.tf([1.0], [1.0, 1.0])), "needs a sample rate"),
    (lambda: export_fmu(ct.tf([1.0], [1.0, 0.5], 0.1), rate=100.0),
     "contradicts the discrete system's own dt = 0.1 s"),
    (lambda: export_fmu(ct.tf([1.0], [1.0, 0.5], 0.1), method="zoh"), "discrete already"),
    (lambda: export_fmu(ct.tf([1.0], [1.0, -1.0]), rate=10.0, steady_state=1.0),
     "a steady-state start needs a stable system"),
    (lambda: export_fmu(ct.tf([1.0], [1.0, 1.0]), rate=10.0, prewarp=3.0),
     "goes with --method tustin only"),
    (lambda: export_fmu(ct.tf([1.0], [1.0, 1.0]), rate=10.0, fmi="both"),
     "the FMI version is 2, 3 or all"),
    (lambda: export_fmu(ct.tf([1.0], [1.0, 1.0]), rate=10.0, anti_windup="conditional",
                        outputs=[Signal("y", minimum=-1.0, maximum=1.0)]),
     "no integrating or unstable mode"),
    (lambda: export_fmu(pid=(1.0, 1.0, 0.0), rate=10.0, anti_windup="conditional"),
     "give output limits"),
    (lambda: export_fmu(pid=(1.0, 1.0, 1.0), rate=10.0), "needs a filter N > 0"),
    (lambda: export_fmu(pid=(1.0, 1.0, 0.0), rate=10.0, method="matched"),
     "a PID has two inputs"),
    (lambda: export_fmu(ct.tf([1.0], [1.0, 1.0]), rate=10.0, name="PDController"),
     "is a built-in component"),
    (lambda: export_fmu(ct.tf([1.0], [1.0, 1.0]), rate=10.0, inputs=["a", "b"]),
     "the system has 1 inputs, 2 are named"),
    (lambda: export_fmu(ct.tf([1.0], [1.0, 1.0]), rate=10.0, inputs=["A"]),
     "input name 'A' is taken"),
    (lambda: export_fmu(ct.tf([1.0], [1.0, 1.0]), rate=10.0, x0=[1.0, 2.0]),
     "the initial state must be 1 finite numbers"),
    (lambda: export_fmu(ct.tf([1.0], [1.0, 1.0]), rate=10.0, inputs=[Signal("e", "furlong")]),
     "e:"),
    (lambda: export_fmu(ct.tf([1.0], [1.0, 1.0]), rate=10.0, anti_windup="sometimes",
                        outputs=[Signal("y", maximum=1.0)]), "unknown anti-windup"),
])
def test_refusals(call, message):
    with pytest.raises(ConfigError) as info:
        call()
    text = str(info.value)
    assert message in text and "\n" not in text


@pytest.mark.parametrize(("argv", "message"), [
    (["--tf", "1,x", "1,1", "--rate", "10"], "coefficients are numbers"),
    (["--tf", "1", "1,1", "--rate", "10", "--input", "e:V:1"], "NAME[:UNIT[:MIN:MAX"),
    (["--tf", "1", "1,1", "--rate", "10", "--describe", "q=what"], "names no --input"),
    (["--ss", "missing.npz", "--rate", "10"], "cannot read it"),
    (["nowhere.py:sys", "--rate", "10"], "no such Python file"),
])
def test_cli_refusals(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["export", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err


def test_npz_with_wrong_shapes_is_one_line(tmp_path, capsys):
    file = tmp_path / "bad.npz"
    np.savez(file, A=np.eye(2), B=np.ones((3, 1)), C=np.ones((1, 2)), D=np.zeros((1, 1)))
    assert main(["export", "--ss", str(file), "--rate", "10", "--dest", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "the shapes do not fit" in err and "\n" not in err


def test_the_docs_example_runs(tmp_path, monkeypatch):
    blocks = re.findall(r"^```python\n(.*?)^```$", PAGE.read_text(encoding="utf-8"),
                        re.MULTILINE | re.DOTALL)
    assert blocks, f"no python block on {PAGE.name}"
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {}
    exec(compile(blocks[0], str(PAGE), "exec"), namespace)  # its own asserts check it
    assert (tmp_path / "fmus" / "native" / "LeadLag.fmu").is_file()
    assert (tmp_path / "fmus" / "LeadLag.fmu").is_file()


def test_fmu_state_restores_the_state_on_both_backends(fmus, tmp_path):
    out = export_fmu(pid=(1.0, 5.0, 0.0), rate=100.0, anti_windup="conditional",
                     outputs=[Signal("u", "V", minimum=-0.5, maximum=0.5)], name="Stateful",
                     dest=fmus)
    for backend in BACKENDS:
        slave = Slave(out.fmus[backend, 2], tmp_path, name=f"state_{backend}")
        slave.set(r=1.0, y=0.0)
        for k in range(3):
            slave.fmu.doStep(k * 0.01, 0.01)
        saved = slave.fmu.getFMUstate()
        later = []
        for _ in range(2):
            for k in range(3, 6):
                slave.fmu.doStep(k * 0.01, 0.01)
            later.append(slave.get("u", "x[1]"))
            slave.fmu.setFMUstate(saved)
        assert later[0] == later[1]
        slave.fmu.freeFMUstate(saved)
        slave.close()


# -- tunable matrices ------------------------------------------------------------------------


class Tuned:
    """One instance of an exported FMU of either FMI version, for sets between steps.

    FMI 2.0 sets a matrix by its elements' value references, FMI 3.0 as one array by its
    first element's; both log into ``messages``.
    """

    def __init__(self, path: Path, tmp: Path, name: str):
        self.md = fmpy.read_model_description(str(path))
        self.fmi3 = self.md.fmiVersion.startswith("3")
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages: list[tuple[int, str]] = []
        if not self.fmi3:
            self.slave = Slave(path, tmp, name=name)
            self.fmu = self.slave.fmu
            self.messages = self.slave.messages
            return
        unzip = fmpy.extract(str(path), str(tmp / f"tuned3_{path.parent.name}_{name}"))
        self.fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=unzip,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(loggingOn=True, logMessage=self._log)
        self.fmu.enterInitializationMode(startTime=0.0)
        self.fmu.exitInitializationMode()

    def _log(self, env, status, category, message) -> None:
        self.messages.append((status, message.decode()))

    def set(self, prefix: str, names: list[str], values: list[float]) -> int:
        """Set the parameter block ``prefix`` (elements ``names``); return the FMI status."""
        if self.fmi3:  # an array by its name; a 1 x 1 block or T is a scalar
            vr = self.vr[prefix] if prefix in self.vr else self.vr[names[0]]
            return fmi_status(lambda: self.fmu.setFloat64([vr], values))
        return fmi_status(lambda: self.fmu.setReal([self.vr[n] for n in names], values))

    def get(self, prefix: str, names: list[str]) -> list[float]:
        if self.fmi3:
            vr = self.vr[prefix] if prefix in self.vr else self.vr[names[0]]
            return list(self.fmu.getFloat64([vr], len(names)))
        return list(self.fmu.getReal([self.vr[n] for n in names]))

    def step(self, k: int, period: float, e: float) -> float:
        """Set the input, take step k, return the output y_k."""
        (self.fmu.setFloat64 if self.fmi3 else self.fmu.setReal)([self.vr["e"]], [e])
        self.fmu.doStep(k * period, period)
        return (self.fmu.getFloat64 if self.fmi3 else self.fmu.getReal)([self.vr["u"]])[0]

    def errors(self) -> list[str]:
        return [text for status, text in self.messages if status == 3]

    def close(self) -> None:
        self.fmu.freeInstance()


def test_matrices_are_tunable_between_steps(fmus, tmp_path):
    """A new A and D set after 20 steps hold from the next step on: the switched system."""
    from twodof.models.lti_controller import matrix_names

    plant = ct.tf([1.0, 2.0], [1.0, 3.0, 2.0])
    out = export_fmu(plant, rate=20.0, name="Retuned", inputs=["e"], outputs=["u"],
                     dest=fmus)
    period = out.config["period"]
    sys1 = out.system
    n = sys1.nstates
    a_names, d_names = matrix_names("A", n, n), matrix_names("D", 1, 1)
    A2 = 0.9 * np.asarray(sys1.A)
    D2 = np.asarray(sys1.D) + 0.25
    sys2 = ct.ss(A2, sys1.B, sys1.C, D2, period)
    switch, count = 20, 40
    t = np.arange(count) * period
    e = np.sin(2.0 * t) + 0.5
    # the switched system: sys1 up to the switch, then sys2 from the state sys1 reached
    first = ct.forced_response(sys1, T=t[:switch + 1], U=e[:switch + 1], return_x=True)
    second = ct.forced_response(sys2, T=t[switch:] - t[switch], U=e[switch:],
                                X0=first.states[:, switch])
    expected = np.concatenate([first.outputs[:switch], second.outputs])
    results = {}
    for key, path in out.fmus.items():
        fmu = Tuned(path, tmp_path, name=f"tuned_{key[0]}_{key[1]}")
        got = [fmu.step(k, period, e[k]) for k in range(switch)]
        assert fmu.set("A", a_names, [float(v) for v in A2.ravel()]) == 0, fmu.messages
        assert fmu.set("D", d_names, [float(D2[0, 0])]) == 0, fmu.messages
        assert fmu.get("A", a_names) == [float(v) for v in A2.ravel()]
        # the FMU state after a retune replays bit for bit (the new matrices are in it)
        saved = fmu.fmu.getFMUState() if fmu.fmi3 else fmu.fmu.getFMUstate()
        rest = [fmu.step(k, period, e[k]) for k in range(switch, count)]
        if fmu.fmi3:
            fmu.fmu.setFMUState(saved)
        else:
            fmu.fmu.setFMUstate(saved)
        again = [fmu.step(k, period, e[k]) for k in range(switch, count)]
        assert np.asarray(rest).tobytes() == np.asarray(again).tobytes(), key
        assert fmu.errors() == [], (key, fmu.messages)
        results[key] = np.asarray(got + rest)
        fmu.close()
    for key, result in results.items():
        assert result.tobytes() == results["python", 2].tobytes(), f"{key} differs"
    assert np.abs(results["python", 2] - expected).max() <= TOL
    # the retune changed the output: it is not the unswitched system
    unswitched = ct.forced_response(sys1, T=t, U=e).outputs
    assert np.abs(results["python", 2][switch:] - unswitched[switch:]).max() > 1e-3


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_a_bad_tunable_value_or_a_fixed_parameter_is_refused(fmus, tmp_path, bad):
    """NaN or inf in A, or a new T, in step mode: refused, nothing changed (every FMU)."""
    from twodof.models.lti_controller import matrix_names

    out = export_fmu(ct.tf([1.0, 2.0], [1.0, 3.0, 2.0]), rate=20.0, name="Refusing",
                     inputs=["e"], outputs=["u"], dest=fmus)
    period = out.config["period"]
    n = out.system.nstates
    a_names = matrix_names("A", n, n)
    reference = None
    for key, path in out.fmus.items():
        native = key[0] == "native"
        for what in ("A", "T"):
            fmu = Tuned(path, tmp_path, name=f"refused_{key[0]}_{key[1]}_{what}_{bad}")
            got = [fmu.step(k, period, 1.0) for k in range(5)]
            saved = fmu.fmu.getFMUState() if fmu.fmi3 else fmu.fmu.getFMUstate()
            before = fmu.get("A", a_names) + fmu.get("T", ["T"])
            if what == "A":
                status = fmu.set("A", a_names, [bad, *before[1:n * n]])
                message = (f"Set{'Float64' if fmu.fmi3 else 'Real'}: nothing is set: "
                           f"parameter A[1,1] = {bad} is not finite")
            else:
                status = fmu.set("T", ["T"], [2.0 * period])
                message = "parameter T is fixed after initialization"
            # native: Error (the error state); pythonfmu: OK with the error logged (it
            # cannot return Error: twodof.fmu.slave); nothing is set either way
            assert status == (3 if native else 0)
            assert len(fmu.errors()) == 1 and message in fmu.errors()[0], fmu.messages
            assert fmu.get("A", a_names) + fmu.get("T", ["T"]) == before
            # back to the state before the refused set (native: out of the error state)
            if fmu.fmi3:
                fmu.fmu.setFMUState(saved)
            else:
                fmu.fmu.setFMUstate(saved)
            got += [fmu.step(k, period, 1.0) for k in range(5, 10)]
            reference = got if reference is None else reference
            assert got == reference, key
            fmu.close()


def test_descriptions_say_the_matrices_are_tunable(fmus):
    from fmpy.validation import validate_fmu

    out = export_fmu(pid=(1.0, 5.0, 0.0), rate=100.0, anti_windup="back-calculation",
                     tracking_time=0.1, outputs=[Signal("u", "V", minimum=-1.0, maximum=1.0)],
                     name="TunedPid",
                     dest=fmus)
    for key, path in out.fmus.items():
        with zipfile.ZipFile(path) as zf:
            xml = zf.read("modelDescription.xml").decode()
        assert validate_fmu(str(path)) == [], key
        md = fmpy.read_model_description(str(path))
        variability = {v.name: v.variability for v in md.modelVariables}
        if key[1] == 2:
            assert {variability[f"{m}[1,1]"] for m in "ABCDL"} == {"tunable"}
            assert variability["x0[1]"] == "fixed"
        else:  # FMI 3.0: one array each
            assert re.search(r'<Float64 name="A"[^>]*variability="tunable"', xml), key
            assert {variability[m] for m in "ABCDL"} == {"tunable"}
            assert variability["x0"] == "fixed"
        assert variability["T"] == "fixed"
        assert variability["u_min"] == "fixed"
