"""Our FMUs and SSP export in other tools: fmu-manipulation-toolbox, libcosim, ecos, fmpy.

The loop of every run here: ``QubeServo2`` (plant; v_min/v_max = ±15 V, 2048 counts/rev)
and ``PDController`` (Kp = 6.10, Kd = 0.25, ω_f = 100), 2 rad constant reference, 0.002 s,
0.5 s. Built by hand in libcosim and ecos, the reference is the start value
``controller.r = 2.0`` there, and a ``Constant(2.0)`` source in our master (the master
pushes 2.0 into ``r`` before every step; the FMU then holds the value it was given, so
both are the same input at every step). In an exported SSP every source is a
``SignalSource`` FMU of its own, connected to the input it drives.

How the time indices line up (both tools, like our master in ``order = "jacobi"``, step
every FMU from the outputs of the previous exchange):

* our row k = every signal at t_k = k·h: outputs as returned by the step that ended at t_k
  (row 0: the outputs after initialization);
* libcosim: the time-series sample with step number k (time point k·h, integer ns) —
  sample 0 is recorded after initialization;
* ecos: row 0 = values read after ``init()``; row k = values read in the post-step
  listener of step k (``info.time`` ≈ k·h; ecos accumulates time in floating point).

Tolerance 1e-9 throughout: same FMU binaries, same inputs, same order of calls; what
differs is only the communication point and step size each host passes to ``fmi2DoStep``
(libcosim converts integer nanoseconds, ecos accumulates ``t += h``), which moves results
by a few ulps (measured: ≤ 1e-14).

Every test here runs twice: on the native FMUs and on the pythonfmu ones. The native FMUs
need nothing from their host. pythonfmu FMUs need a Python interpreter with numpy in the
process. The in-process hosts (fmpy, libcosimpy, ecospy) have it. A non-Python host cannot
load a pythonfmu binary at all: ``binaries/linux64/*.so`` leaves the Python C API
(``_Py_NoneStruct``, …) undefined, so ``dlopen`` fails — and the ecos 0.7.2 command line then
crashes (SIGSEGV in its error path). Preloading the interpreter's ``libpython3.X.so``
(``LD_PRELOAD``) makes it work; the native archive runs with no preload at all
(:func:`test_ecos_command_line_runs_the_ssp`). ecospy's wheel also installs its ``ecos`` and
``proxyfmu`` binaries without execute permission (pip does not keep file modes of package
data), so the test runs a copy.

ecospy's library and ``ecos`` executable link oneTBB (``libtbb.so.12``), which ecospy does not
ship: the ``tbb`` wheel of the test extra does, in a directory the dynamic loader does not
search. The ``tbb`` fixture loads it (:func:`native_libs.preload_tbb`) before ecospy is
imported, and the command-line test puts its directory on ``LD_LIBRARY_PATH`` of the ``ecos``
process.
"""

from __future__ import annotations

import logging
import os
import shutil
import stat
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from libcosim_host import run_observed
from twodof.app.cli import main
from twodof.cosim.master import Component, Connection, Loop, Master
from twodof.cosim.signals import Constant
from twodof.fmu.builder import BACKENDS, BUILTIN_FMUS, fmu_file
from twodof.scenario.loading import load_scenario
from twodof.scenario.resolve import resolve_scenario
from twodof.ssp.export import NAMESPACES, SSD_NAME, export_ssp

pytestmark = pytest.mark.fmu

STEP, STOP, N = 0.002, 0.5, 250
PD = {"Kp": 6.10, "Kd": 0.25, "omega_f": 100.0}
PLANT = {"v_min": -15.0, "v_max": 15.0, "encoder_counts": 2048}
R = 2.0
TOL = 1e-9  # see the module docstring
SIGNALS = ("plant.theta", "controller.u")

SCENARIO = """
title = "QUBE-Servo 2 + PD, constant 2 rad reference (SSP export test)"

[simulation]
step = 0.002
stop_time = 0.5
order = "jacobi"

[fmus.controller]
fmu = "PDController"
role = "controller"
parameters = { Kp = 6.10, Kd = 0.25, omega_f = 100.0 }

[fmus.plant]
fmu = "QubeServo2"
role = "plant"
parameters = { v_min = -15.0, v_max = 15.0, encoder_counts = 2048 }

[sources.r]
kind = "constant"
value = 2.0

[[connections]]
from = "r"
to = "controller.r"

[[connections]]
from = "plant.theta"
to = "controller.y"

[[connections]]
from = "controller.u"
to = "plant.v_m"

[cases.pd]
description = "the workbook PD (every value equals the FMUs' defaults except r)"

[cases.retuned]
description = "values that differ from every default, Real and Integer"
fmus.controller.parameters = { Kp = 7.5, Kd = 0.23, omega_f = 150.0 }
fmus.plant.parameters = { v_min = -10.0, v_max = 10.0, encoder_counts = 4096 }

[cases.scaled]
description = "scale and offset on connections: SSP LinearTransformation"
connections = [
    { from = "r", to = "controller.r", scale = 0.5 },
    { from = "plant.theta", to = "controller.y" },
    { from = "controller.u", to = "plant.v_m", scale = 0.8, offset = 0.3 },
]
sources.r = { value = 4.0 }

[cases.slow_controller]
description = "multi-rate: the controller every 4 ms, the plant every 2 ms"
fmus.controller = { period = 0.004 }

[cases.slow_plant]
description = "multi-rate: the plant every 4 ms, the controller every 2 ms"
fmus.plant = { period = 0.004 }
"""

SOURCES = """
[simulation]
step = 0.002
stop_time = 0.5

[fmus.controller]
fmu = "PDController"
role = "controller"

[fmus.plant]
fmu = "QubeServo2"

[sources.r]
kind = "step"
amplitude = 2.0
time = {time}

[[connections]]
from = "r"
to = "controller.r"

[[connections]]
from = "plant.theta"
to = "controller.y"

[[connections]]
from = "controller.u"
to = "plant.v_m"
"""


def _trajectory(frame: pd.DataFrame) -> np.ndarray:
    return frame[list(SIGNALS)].to_numpy()


def _max_diff(a: np.ndarray, b: np.ndarray) -> float:
    assert a.shape == b.shape, (a.shape, b.shape)
    return float(np.max(np.abs(a - b)))


@pytest.fixture(scope="module", params=BACKENDS)
def loop_fmus(request: pytest.FixtureRequest, fmu_dir: Path) -> dict[str, Path]:
    """Give the loop's two FMUs, native and pythonfmu (each test runs on both)."""
    return {name: fmu_file(name, fmu_dir, request.param)
            for name in ("PDController", "QubeServo2")}


@pytest.fixture(scope="module")
def reference(loop_fmus: dict[str, Path]) -> pd.DataFrame:
    """Our master, Jacobi order, constant reference: rows 0..N."""
    loop = Loop(
        components=[
            Component("controller", loop_fmus["PDController"], "controller", STEP, PD),
            Component("plant", loop_fmus["QubeServo2"], "plant", STEP, PLANT),
        ],
        connections=[Connection("r", "controller.r"),
                     Connection("plant.theta", "controller.y"),
                     Connection("controller.u", "plant.v_m")],
        step=STEP, stop_time=STOP, sources={"r": Constant(R)}, order="jacobi")
    frame = Master(loop).run()
    assert len(frame) == N + 1
    return frame


# -- fmu-manipulation-toolbox -----------------------------------------------------------


class _Records(logging.Handler):
    def __init__(self) -> None:
        super().__init__(level=logging.WARNING)
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name", sorted(BUILTIN_FMUS))
def test_fmutool_check_api_finds_no_error(fmu_dir: Path, name: str, backend: str) -> None:
    """Its checkers: the FMI 2.0 XSD and the semantic rules the XSD cannot express.

    They report through the ``fmu_manipulation_toolbox`` logger; pass = no record at
    warning level or above, the schema checker found the FMU compliant with FMI 2.0 and
    the semantic checker collected no error.
    """
    from fmu_manipulation_toolbox.checker import get_checkers
    from fmu_manipulation_toolbox.operations import FMU

    logger = logging.getLogger("fmu_manipulation_toolbox")
    handler = _Records()
    logger.addHandler(handler)
    checkers = [checker() for checker in get_checkers()]
    try:
        with FMU(str(fmu_file(name, fmu_dir, backend))) as fmu:
            for checker in checkers:
                fmu.apply_operation(checker)
    finally:
        logger.removeHandler(handler)
    assert [r.getMessage() for r in handler.records] == []
    by_name = {type(c).__name__: c for c in checkers}
    assert by_name["OperationGenericCheck"].compliant_with_version == "2.0"
    assert by_name["OperationSemanticCheck"].errors == []


def test_fmutool_check_command_passes_every_fmu(fmu_dir: Path) -> None:
    """``fmutool -input X.fmu -check``: exit status 0 and both checkers' verdicts printed.

    It logs to stdout, one ``LEVEL | message`` line each; any ERROR line makes it exit
    non-zero (``-check: N error(s) found``).
    """
    for name, backend in [(n, b) for n in sorted(BUILTIN_FMUS) for b in BACKENDS]:
        done = subprocess.run(
            [sys.executable, "-m", "fmu_manipulation_toolbox", "-input",
             str(fmu_file(name, fmu_dir, backend)), "-check"],
            capture_output=True, text=True, timeout=120, check=False)
        out = done.stdout + done.stderr
        assert done.returncode == 0, out
        assert "This FMU seems to be compliant with FMI-2.0." in out, out
        assert "No semantic error against the FMI-2 standard." in out, out
        assert "ERROR" not in out and "WARNING" not in out, out


# -- libcosim ---------------------------------------------------------------------------


def _run_libcosim(execution, stop: float) -> np.ndarray:
    """Run libcosim to ``stop`` [s]; return the SIGNALS of steps 0..N as our rows."""
    series = run_observed(execution, SIGNALS, stop, N)
    columns = []
    for signal in SIGNALS:
        assert sorted(series[signal]) == list(range(N + 1))
        # sample k is at k·h exactly (integer ns): our row k
        assert [series[signal][k][0] for k in range(N + 1)] == [
            k * round(STEP * 1e9) for k in range(N + 1)]
        columns.append([series[signal][k][1] for k in range(N + 1)])
    return np.column_stack(columns)


def test_libcosim_loop_equals_our_jacobi_run(loop_fmus: dict[str, Path],
                                            reference: pd.DataFrame) -> None:
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_step_size(round(STEP * 1e9))
    plant = execution.add_local_slave(CosimLocalSlave(
        fmu_path=str(loop_fmus["QubeServo2"]), instance_name="plant"))
    controller = execution.add_local_slave(CosimLocalSlave(
        fmu_path=str(loop_fmus["PDController"]), instance_name="controller"))
    pv = {v.name.decode(): v.reference for v in execution.slave_variables(plant)}
    cv = {v.name.decode(): v.reference for v in execution.slave_variables(controller)}
    # connect_* return libcosim's raw status (0 = success); the *_initial_value calls a bool
    assert execution.connect_real_variables(plant, pv["theta"], controller, cv["y"]) == 0
    assert execution.connect_real_variables(controller, cv["u"], plant, pv["v_m"]) == 0
    for name, value in {**PD, "r": R}.items():
        assert execution.real_initial_value(controller, cv[name], value)
    assert execution.real_initial_value(plant, pv["v_min"], PLANT["v_min"])
    assert execution.real_initial_value(plant, pv["v_max"], PLANT["v_max"])
    assert execution.integer_initial_value(plant, pv["encoder_counts"],
                                           PLANT["encoder_counts"])
    theirs = _run_libcosim(execution, STOP)
    del execution
    assert _max_diff(theirs, _trajectory(reference)) <= TOL


# -- ecos -------------------------------------------------------------------------------


def _run_ecos(sim, n: int) -> pd.DataFrame:
    from ecospy.EcosSimulation import SimulationListener

    rows: list[tuple[float, ...]] = []

    def row(time: float) -> tuple[float, ...]:
        return (time, *(sim.get_real(s.replace(".", "::", 1)) for s in SIGNALS))

    class Recorder(SimulationListener):
        def post(self, info) -> None:  # after step k: our row k
            rows.append(row(info.time))

    rows.append(row(sim.get_time()))  # after init(): our row 0
    sim.add_listener("twodof", Recorder())
    sim.step(n)
    sim.terminate()
    sim.free()
    return pd.DataFrame(rows, columns=["time", *SIGNALS])


def test_ecos_loop_equals_our_jacobi_run(loop_fmus: dict[str, Path], reference: pd.DataFrame,
                                         tbb: Path) -> None:
    from ecospy import EcosLib, EcosSimulation, EcosSimulationStructure

    EcosLib.set_log_level("warn")
    structure = EcosSimulationStructure()
    structure.add_model("plant", str(loop_fmus["QubeServo2"]))
    structure.add_model("controller", str(loop_fmus["PDController"]))
    structure.make_real_connection("plant::theta", "controller::y")
    structure.make_real_connection("controller::u", "plant::v_m")
    values = {**{f"controller::{k}": float(v) for k, v in PD.items()},
              "controller::r": R, "plant::v_min": PLANT["v_min"],
              "plant::v_max": PLANT["v_max"],
              "plant::encoder_counts": int(PLANT["encoder_counts"])}  # an Integer
    assert structure.add_parameter_set("initial", values)
    sim = EcosSimulation(structure=structure, step_size=STEP)
    assert sim.init(parameter_set="initial")
    theirs = _run_ecos(sim, N)
    structure.free()
    assert np.allclose(theirs["time"], reference["time"], rtol=0, atol=1e-12)
    assert _max_diff(_trajectory(theirs), _trajectory(reference)) <= TOL


# -- SSP export -------------------------------------------------------------------------


@pytest.fixture(scope="module", params=BACKENDS)
def scenario(request: pytest.FixtureRequest, fmu_dir: Path,
             tmp_path_factory: pytest.TempPathFactory):
    """Load the SSP test loop on the native FMUs and on the pythonfmu ones."""
    path = tmp_path_factory.mktemp("ssp_scenario") / "qube_pd_const.toml"
    path.write_text(SCENARIO, encoding="utf-8")
    return resolve_scenario(load_scenario(path, fmu_dir, backend=request.param))


@pytest.fixture(scope="module")
def exported(scenario, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    directory = tmp_path_factory.mktemp("ssp")
    return {case.name: export_ssp(scenario, case.name, directory / f"{case.name}.ssp").path
            for case in scenario.cases}


@pytest.fixture(scope="module")
def ours(scenario) -> dict[str, pd.DataFrame]:
    return {case.name: Master(case.loop).run() for case in scenario.cases}


def test_ssp_archive_layout(exported: dict[str, Path], scenario) -> None:
    with zipfile.ZipFile(exported["pd"]) as archive:
        assert archive.namelist() == [SSD_NAME, "resources/PDController.fmu",
                                      "resources/QubeServo2.fmu",
                                      "resources/SignalSource.fmu"]
        (plant,) = [c for c in scenario.cases[0].loop.components if c.name == "plant"]
        assert archive.read("resources/QubeServo2.fmu") == plant.fmu.read_bytes()


def test_ssp_is_accepted_by_fmpy(exported: dict[str, Path]) -> None:
    """The SSP reader of fmpy 0.3.32 (``read_ssd``) validates the SSD against SSP 1.0.

    The inline parameter sets are ``xs:any`` content for that schema, so they are
    validated here against the SSV schema fmpy ships. (fmpy's reader looks for a
    connection's LinearTransformation under the ssd namespace, where the SSP 1.0 schema
    does not allow it, so it does not report ours — the ``ssc:`` one libcosim and ecos read.)
    """
    from fmpy.ssp.ssd import read_ssd, validate_tree
    from lxml import etree

    ssd = read_ssd(str(exported["retuned"]), validate=True)
    assert ssd.version == "1.0"
    assert ssd.system.name == "retuned"
    components = {c.name: c for c in ssd.system.elements}
    assert {n: c.source for n, c in components.items()} == {
        "controller": "resources/PDController.fmu", "plant": "resources/QubeServo2.fmu",
        "r": "resources/SignalSource.fmu"}
    assert {(c.name, c.kind) for c in components["plant"].connectors} == {
        ("v_m", "input"), ("theta", "output"), ("v_applied", "output")}
    values = {p.name: (p.type, p.value) for b in components["plant"].parameterBindings
              for s in b.parameterValues for p in s.parameters}
    assert values == {"v_min": ("Real", "-10.0"), "v_max": ("Real", "10.0"),
                      "encoder_counts": ("Integer", "4096")}
    values = {p.name: (p.type, p.value) for b in components["r"].parameterBindings
              for s in b.parameterValues for p in s.parameters}
    assert values == {"kind": ("Integer", "5"), "lead": ("Real", "0.0"),
                      "value": ("Real", "2.0")}  # the constant source, as an FMU
    assert {(c.startElement, c.startConnector, c.endElement, c.endConnector)
            for c in ssd.system.connections} == {
        ("r", "y", "controller", "r"), ("plant", "theta", "controller", "y"),
        ("controller", "u", "plant", "v_m")}
    assert {u.name for u in ssd.units} == {"V", "rad"}

    with zipfile.ZipFile(exported["scaled"]) as archive:
        root = etree.fromstring(archive.read(SSD_NAME))
    sets = root.findall(".//ssv:ParameterSet", namespaces=NAMESPACES)
    assert len(sets) == 3
    for element in sets:
        validate_tree(element, "SystemStructureParameterValues.xsd")
    transforms = root.findall(".//ssd:Connection/ssc:LinearTransformation",
                              namespaces=NAMESPACES)
    assert [(t.get("factor"), t.get("offset")) for t in transforms] == [
        ("0.5", "0.0"), ("0.8", "0.3")]
    r = root.find(".//ssd:Component[@name='r']//ssv:Parameter[@name='value']/ssv:Real",
                  namespaces=NAMESPACES)
    assert r.get("value") == "4.0"  # the source; the connection scales it by 0.5
    # OMSimulator's own annotation: a fixed-step co-simulation system of the base step
    master = root.find("ssd:System/ssd:Annotations/ssc:Annotation[@type='org.openmodelica']"
                       "/oms:Annotations/oms:SimulationInformation/oms:FixedStepMaster",
                       namespaces=NAMESPACES)
    assert master is not None and master.get("stepSize") == "0.002"


@pytest.mark.parametrize("case", ["pd", "retuned", "scaled"])
def test_ssp_runs_in_libcosim_like_our_jacobi_run(exported: dict[str, Path],
                                                  ours: dict[str, pd.DataFrame],
                                                  case: str) -> None:
    """The archive in libcosim: it extracts a ``.ssp`` itself; the step is the OSP annotation."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_ssp_file(str(exported[case]))
    assert execution.num_slaves() == 3  # the plant, the controller and the source r
    theirs = _run_libcosim(execution, STOP)
    del execution
    assert _max_diff(theirs, _trajectory(ours[case])) <= TOL


@pytest.mark.parametrize("case", ["pd", "retuned", "scaled"])
def test_ssp_runs_in_ecos_like_our_jacobi_run(exported: dict[str, Path],
                                              ours: dict[str, pd.DataFrame],
                                              case: str, tbb: Path) -> None:
    """The archive in ecos, which applies a parameter set by its name: the case name."""
    from ecospy import EcosLib, EcosSimulation

    EcosLib.set_log_level("warn")
    sim = EcosSimulation(step_size=STEP, ssp_path=str(exported[case]))
    assert sim.init(parameter_set=case)
    theirs = _run_ecos(sim, N)
    assert _max_diff(_trajectory(theirs), _trajectory(ours[case])) <= TOL


def _libpython() -> Path | None:
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return None
    path = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")
    return path if path.is_file() else None


def test_ecos_command_line_runs_the_ssp(exported: dict[str, Path], scenario,
                                        ours: dict[str, pd.DataFrame], tmp_path: Path,
                                        tbb: Path) -> None:
    """A non-Python host: the ``ecos`` executable of ecospy runs the exported archive.

    The native FMUs need nothing: no ``LD_PRELOAD`` at all. pythonfmu FMUs need the
    interpreter's libpython preloaded (``LD_PRELOAD``), else ``dlopen`` fails. ``ecos``
    itself links ``libtbb.so.12``, found through ``LD_LIBRARY_PATH`` at the ``tbb`` wheel's
    directory (for this process alone).

    Its CSV prints six decimals, hence the tolerance of half a unit of the last one. The
    command line accumulates time in floating point and stops before a step that would pass
    ``--stopTime``: after 249 steps t = 0.498000…03, so 0.5 would give one step less;
    half a step more gives all 250.
    """
    import ecospy

    env = {k: v for k, v in os.environ.items() if k != "LD_PRELOAD"}
    env["LD_LIBRARY_PATH"] = os.pathsep.join(
        [str(tbb.parent), *filter(None, [os.environ.get("LD_LIBRARY_PATH")])])
    if scenario.backend == "python":
        libpython = _libpython()
        if libpython is None:
            pytest.skip("this Python has no shared libpython to preload")
        env["LD_PRELOAD"] = str(libpython)
    ecos = tmp_path / "ecos"
    shutil.copyfile(Path(ecospy.__file__).parent / "binaries" / "ecos", ecos)
    ecos.chmod(ecos.stat().st_mode | stat.S_IXUSR)
    done = subprocess.run(
        [str(ecos), "simulate", "--path", str(exported["retuned"]), "--stepSize", str(STEP),
         "--stopTime", str(STOP + STEP / 2), "--parameterSet", "retuned", "--logLevel", "warn"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    csv = pd.read_csv(tmp_path / "retuned.csv", skipinitialspace=True)
    assert csv["iterations"].tolist() == list(range(N + 1))
    theirs = csv[[f"{s.replace('.', '::', 1)}[REAL]" for s in SIGNALS]].to_numpy()
    assert _max_diff(theirs, _trajectory(ours["retuned"])) <= 5.0001e-7


def test_a_source_that_changes_exports_as_a_signal_source(fmu_dir: Path,
                                                          tmp_path: Path) -> None:
    """A step at 0.1 s (SSP has no time signals): a SignalSource FMU, run by libcosim."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    path = tmp_path / "late_step.toml"
    path.write_text(SOURCES.replace("{time}", "0.1").replace(
        "stop_time = 0.5", 'stop_time = 0.5\norder = "jacobi"'), encoding="utf-8")
    scenario = resolve_scenario(load_scenario(path, fmu_dir))
    done = export_ssp(scenario, None, tmp_path / "x.ssp")
    assert done.sources == ["r"] and done.held_inputs == {}
    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_ssp_file(str(done.path))
    theirs = _run_libcosim(execution, STOP)
    del execution
    ours = Master(scenario.cases[0].loop).run()
    assert ours["controller.u"].iloc[49] == 0.0 and ours["controller.u"].iloc[51] != 0.0
    assert _max_diff(theirs, _trajectory(ours)) <= TOL


def test_fmpy_simulate_ssp_runs_the_export(fmu_dir: Path, tmp_path: Path) -> None:
    """The SSP runner of fmpy 0.3.32 on our archive (every input connected, as it needs).

    Its conventions, stated here because the comparison relies on them: it ignores the
    SSD's parameter bindings (they are passed as its ``parameter_set``, names prefixed by
    the component); every input is 0 at the first step (not the connected initial
    output); and its row labelled t_k holds the outputs after the step that starts at t_k,
    i.e. our row k + 1. A step at 0.1 s keeps every initial output 0, so the runs agree.
    """
    from types import SimpleNamespace

    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssd

    path = tmp_path / "late_step.toml"
    path.write_text(SOURCES.replace("{time}", "0.1").replace(
        "stop_time = 0.5", 'stop_time = 0.5\norder = "jacobi"'), encoding="utf-8")
    scenario = resolve_scenario(load_scenario(path, fmu_dir))
    archive = export_ssp(scenario, None, tmp_path / "x.ssp").path
    ssd = read_ssd(str(archive))
    values = [SimpleNamespace(name=f"{c.name}.{p.name}", value=p.value)
              for c in ssd.system.elements for b in c.parameterBindings
              for pset in b.parameterValues for p in pset.parameters]
    theirs = simulate_ssp(str(archive), stop_time=STOP, step_size=STEP,
                          parameter_set=SimpleNamespace(parameters=values))
    ours = Master(scenario.cases[0].loop).run()
    assert len(theirs) == N
    np.testing.assert_allclose(theirs["time"], STEP * np.arange(N), rtol=0, atol=1e-12)
    for signal in SIGNALS:
        comp, _, var = signal.partition(".")
        column = f"{comp}.{var}"
        assert _max_diff(theirs[column], ours[signal].to_numpy()[1:]) <= TOL, signal


def test_export_ssp_command(scenario, tmp_path: Path, fmu_dir: Path,
                            capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "loop.ssp"
    assert main(["export-ssp", str(scenario.path), "--case", "pd", "--fmus", str(fmu_dir),
                 "-o", str(out)]) == 0
    assert out.is_file()
    printed = capsys.readouterr().out
    assert str(out) in printed and "sources as SignalSource FMUs: r" in printed

    # several cases and none chosen; an unknown case; not an .ssp name: one line, status 2
    for extra, words in (([], "choose one (--case NAME)"), (["--case", "nope"], "no such case"),
                         (["--case", "pd", "-o", str(tmp_path / "loop.zip")], "end in .ssp")):
        argv = ["export-ssp", str(scenario.path), "--fmus", str(fmu_dir), "-o", str(out),
                *extra]
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("twodof: error: ") and err.count("\n") == 1, err
        assert words in err, err


@pytest.mark.parametrize("case", ["slow_controller", "slow_plant"])
def test_multi_rate_ssp_runs_in_libcosim_like_our_jacobi_run(
        exported: dict[str, Path], ours: dict[str, pd.DataFrame], case: str) -> None:
    """A slow FMU's outputs are its values at the end of its step, in libcosim and here.

    libcosim reads the period from the OSP ``StepSizeHint`` and makes the outputs of a step
    visible when that step ends; the master does the same in Jacobi order (and for every
    FMU but a sampled controller in Gauss-Seidel order).
    """
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_ssp_file(str(exported[case]))
    series = run_observed(execution, SIGNALS, STOP, N)
    frame = ours[case]
    compared = 0
    for signal, found in series.items():
        # a slow slave is sampled at its own steps only (step numbers 0, 2, 4, …)
        steps = sorted(found)
        assert len(steps) >= N // 2
        theirs = np.array([found[k][1] for k in steps])
        mine = frame[signal].to_numpy()[steps]
        assert np.max(np.abs(theirs - mine)) <= TOL, signal
        compared += len(steps)
    del execution
    assert compared >= N
