"""SSP archives into twodof: ours back again, and archives of other tools' making.

* Round trip: a case of a shipped scenario exported by :func:`twodof.ssp.export.export_ssp` and
  imported again is the same case (twodof's annotation: its name, metrics, figure, sources)
  and runs as the original case does in ``order = "jacobi"`` (SSP tools step in parallel).
  Same FMU binaries, same inputs (the reference is the master's source again), same master:
  the same metrics.json, bit for bit. Without the annotation (an SSP as another tool may
  write it) the base case with the sources as FMUs: equal to 1e-12 (bit-equal in practice;
  the margin allows for a last-digit difference in a printed start value). A broken
  annotation: one line naming the attribute.
* SSPs we did not write, in other structures than ours: an OSP-style archive (external SSV,
  ``osp:StepSizeHint`` multi-rate, a ``LinearTransformation``) against libcosim running the
  same archive, and a nested one (sub-system, OMSimulator step annotation, an external SSV
  with an SSM mapping and a prefix) against ecos. Neither libcosimpy 0.0.6 nor ecospy 0.7.2
  has an SSP writer (both only read), so both archives are written by hand here; neither
  reads nested systems or parameter mappings (ecos: "No element named"; libcosim reads
  one flat ``ssd:Elements``), so the nested archive is compared with its flat twin (the
  values its mapping and bindings give, written out) run by ecos. Tolerance 1e-9 as in
  ``tests/test_other_tools.py``: the same FMU binaries get the same inputs; the hosts pass
  communication times differently (libcosim integer nanoseconds, ecos ``t += h``).
* Every refusal: one line, naming the file and the element by its path in the SSD.
"""

from __future__ import annotations

import json
import tomllib
import zipfile
from pathlib import Path
from typing import Any
from xml.etree import ElementTree as ET

import numpy as np
import pandas as pd
import pytest

from libcosim_host import run_observed
from log_capture import twodof_warnings
from twodof.app.cli import main
from twodof.cosim.master import Master
from twodof.errors import ConfigError
from twodof.fmu.builder import fmu_file
from twodof.locations import shipped_scenarios_dir
from twodof.scenario.loading import load_scenario
from twodof.scenario.resolve import resolve_scenario
from twodof.scenario.runner import run_scenario
from twodof.ssp.annotation import CASE_ANNOTATION
from twodof.ssp.export import NAMESPACES, SSD_NAME, export_ssp
from twodof.ssp.importer import import_ssp, load_ssp, read_ssp

pytestmark = pytest.mark.fmu

STEP, STOP = 0.002, 0.2
N = round(STOP / STEP)
ROUND_TRIP_TOL = 1e-12  # see the module docstring
TOOL_TOL = 1e-9  # see the module docstring
#: The first row compared of a signal (default 0). Row 0 of the servo's applied voltage is
#: the FMU's value after initialization: libcosim and ecos have already passed it the
#: regulator's initial output through the connection (0.8 · 0 + 0.3 V), the master passes
#: inputs before the first step (its row 0 holds the FMU's start value, 0 V). From row 1 on
#: both have stepped with the same input.
FIRST_ROW = {"Servo.v_applied": 1, "servo.v_applied": 1}

NS = ('xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
      'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
      'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
      'xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructureParameterMapping" '
      'xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations" '
      'xmlns:oms="https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/'
      'oms.xsd"')


def _set(name: str, values: dict[str, str]) -> str:
    """Write an ``ssv:ParameterSet`` of ``name → '<ssv:Real value="1"/>'``."""
    rows = "".join(f'<ssv:Parameter name="{k}">{v}</ssv:Parameter>' for k, v in values.items())
    return f'<ssv:ParameterSet version="1.0" name="{name}"><ssv:Parameters>{rows}' \
           f'</ssv:Parameters></ssv:ParameterSet>'


def _real(value: float) -> str:
    return f'<ssv:Real value="{value!r}"/>'


def _inline(values: dict[str, str]) -> str:
    return (f"<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>"
            f"{_set('initial', values)}</ssd:ParameterValues></ssd:ParameterBinding>"
            f"</ssd:ParameterBindings>")


def _connectors(**kinds: str) -> str:
    units = {"y": "rad", "r": "rad", "u": "V", "v_m": "V", "theta": "rad"}
    rows = "".join(f'<ssd:Connector name="{n}" kind="{k}"><ssc:Real unit="{units[n]}"/>'
                   f"</ssd:Connector>" for n, k in kinds.items())
    return f"<ssd:Connectors>{rows}</ssd:Connectors>"


_OSP_STEP = ('<ssd:Annotations><ssc:Annotation type="com.opensimulationplatform">'
             '<osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="0.002"/></osp:Algorithm>'
             '</ssc:Annotation></ssd:Annotations>')

#: OSP style, flat: the regulator's gains in an external SSV, its period 4 ms by
#: StepSizeHint, a LinearTransformation on the voltage, an Integer parameter
OSP_SSD = f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription {NS} version="1.0" name="osp_loop" generationTool="by hand">
 <ssd:System name="Loop" description="PD and QUBE, OSP style">
  <ssd:Elements>
   <ssd:Component name="Regulator" type="application/x-fmu-sharedlibrary"
                  source="resources/PDController.fmu">
    {_connectors(y="input", u="output")}
    <ssd:ParameterBindings><ssd:ParameterBinding source="resources/regulator.ssv"/>
    </ssd:ParameterBindings>
    <ssd:Annotations><ssc:Annotation type="com.opensimulationplatform">
     <osp:StepSizeHint value="0.004"/></ssc:Annotation></ssd:Annotations>
   </ssd:Component>
   <ssd:Component name="Servo" source="resources/QubeServo2.fmu">
    {_connectors(v_m="input", theta="output")}
    {_inline({"v_max": _real(10.0), "v_min": _real(-10.0),
              "encoder_counts": '<ssv:Integer value="4096"/>'})}
   </ssd:Component>
  </ssd:Elements>
  <ssd:Connections>
   <ssd:Connection startElement="Servo" startConnector="theta" endElement="Regulator"
                   endConnector="y"/>
   <ssd:Connection startElement="Regulator" startConnector="u" endElement="Servo"
                   endConnector="v_m"><ssc:LinearTransformation factor="0.8" offset="0.3"/>
   </ssd:Connection>
  </ssd:Connections>
 </ssd:System>
 <ssd:DefaultExperiment startTime="0" stopTime="0.2">{_OSP_STEP}</ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""
REGULATOR_SSV = f"""<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    version="1.0" name="initial"><ssv:Parameters>
  <ssv:Parameter name="Kp">{_real(7.5)}</ssv:Parameter>
  <ssv:Parameter name="Kd">{_real(0.23)}</ssv:Parameter>
  <ssv:Parameter name="omega_f">{_real(150.0)}</ssv:Parameter>
  <ssv:Parameter name="r">{_real(1.5)}</ssv:Parameter>
</ssv:Parameters></ssv:ParameterSet>
"""

#: OMSimulator style, nested: the controller inside a sub-system whose connectors carry the
#: signals; the root's parameter binding an external SSV renamed (and scaled) by an SSM;
#: the sub-system's binding bare names with a prefix; the reference a value bound to a
#: system connector, reaching the FMU through a transformed connection
NESTED_SSD = f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription {NS} version="1.0" name="nested_loop">
 <ssd:System name="Rig">
  <ssd:ParameterBindings>
   <ssd:ParameterBinding source="resources/rig.ssv">
    <ssd:ParameterMapping source="resources/rig.ssm"/>
   </ssd:ParameterBinding>
  </ssd:ParameterBindings>
  <ssd:Elements>
   <ssd:System name="Ctrl">
    <ssd:Connectors>
     <ssd:Connector name="ref" kind="input"><ssc:Real unit="rad"/></ssd:Connector>
     <ssd:Connector name="meas" kind="input"><ssc:Real unit="rad"/></ssd:Connector>
     <ssd:Connector name="volt" kind="output"><ssc:Real unit="V"/></ssd:Connector>
    </ssd:Connectors>
    <ssd:ParameterBindings>
     <ssd:ParameterBinding prefix="pd."><ssd:ParameterValues>
      {_set("ctrl", {"omega_f": _real(150.0), "Kp": _real(1.0)})}
     </ssd:ParameterValues></ssd:ParameterBinding>
    </ssd:ParameterBindings>
    <ssd:Elements>
     <ssd:Component name="pd" source="resources/PDController.fmu">
      {_connectors(r="input", y="input", u="output")}
      {_inline({"Kd": _real(0.1)})}
     </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
     <ssd:Connection startConnector="ref" endElement="pd" endConnector="r">
      <ssc:LinearTransformation offset="0.5"/></ssd:Connection>
     <ssd:Connection startConnector="meas" endElement="pd" endConnector="y"/>
     <ssd:Connection startElement="pd" startConnector="u" endConnector="volt"/>
    </ssd:Connections>
   </ssd:System>
   <ssd:Component name="servo" source="resources/QubeServo2.fmu">
    {_connectors(v_m="input", theta="output")}
    {_inline({"encoder_counts": '<ssv:Integer value="4096"/>'})}
   </ssd:Component>
  </ssd:Elements>
  <ssd:Connections>
   <ssd:Connection startElement="servo" startConnector="theta" endElement="Ctrl"
                   endConnector="meas"/>
   <ssd:Connection startElement="Ctrl" startConnector="volt" endElement="servo"
                   endConnector="v_m"><ssc:LinearTransformation factor="0.8" offset="0.3"/>
   </ssd:Connection>
  </ssd:Connections>
  <ssd:Annotations><ssc:Annotation type="org.openmodelica"><oms:Annotations>
   <oms:SimulationInformation><oms:FixedStepMaster description="oms-ma" stepSize="0.002000"
     relativeTolerance="0.000100"/></oms:SimulationInformation>
  </oms:Annotations></ssc:Annotation></ssd:Annotations>
 </ssd:System>
 <ssd:DefaultExperiment startTime="0.000000" stopTime="0.200000"/>
</ssd:SystemStructureDescription>
"""
RIG_SSV = f"""<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    version="1.0" name="rig"><ssv:Parameters>
  <ssv:Parameter name="P">{_real(7.5)}</ssv:Parameter>
  <ssv:Parameter name="D">{_real(230.0)}</ssv:Parameter>
  <ssv:Parameter name="limit">{_real(12.0)}</ssv:Parameter>
  <ssv:Parameter name="setpoint">{_real(1.0)}</ssv:Parameter>
  <ssv:Parameter name="unused">{_real(3.0)}</ssv:Parameter>
</ssv:Parameters></ssv:ParameterSet>
"""
RIG_SSM = """<?xml version="1.0" encoding="UTF-8"?>
<ssm:ParameterMapping xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="1.0">
  <ssm:MappingEntry source="P" target="Ctrl.pd.Kp"/>
  <ssm:MappingEntry source="D" target="Ctrl.pd.Kd">
    <ssc:LinearTransformation factor="0.001"/></ssm:MappingEntry>
  <ssm:MappingEntry source="limit" target="servo.v_max"/>
  <ssm:MappingEntry source="limit" target="servo.v_min">
    <ssc:LinearTransformation factor="-1.0"/></ssm:MappingEntry>
  <ssm:MappingEntry source="setpoint" target="Ctrl.ref"/>
</ssm:ParameterMapping>
"""
#: what the nested archive's bindings and mapping give (the root's binding wins)
NESTED_VALUES = {
    "Ctrl_pd": {"Kp": 7.5, "Kd": 0.001 * 230.0, "omega_f": 150.0, "r": 1.0 + 0.5},
    "servo": {"encoder_counts": 4096, "v_max": 12.0, "v_min": -1.0 * 12.0},
}
_pd, _servo = NESTED_VALUES["Ctrl_pd"], NESTED_VALUES["servo"]
#: the nested archive flattened by hand, OSP style: what ecos runs
TWIN_SSD = f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription {NS} version="1.0" name="twin">
 <ssd:System name="Rig">
  <ssd:Elements>
   <ssd:Component name="Ctrl_pd" source="resources/PDController.fmu">
    {_connectors(r="input", y="input", u="output")}
    {_inline({k: _real(v) for k, v in _pd.items()})}
   </ssd:Component>
   <ssd:Component name="servo" source="resources/QubeServo2.fmu">
    {_connectors(v_m="input", theta="output")}
    {_inline({"encoder_counts": '<ssv:Integer value="4096"/>',
              "v_max": _real(_servo["v_max"]), "v_min": _real(_servo["v_min"])})}
   </ssd:Component>
  </ssd:Elements>
  <ssd:Connections>
   <ssd:Connection startElement="servo" startConnector="theta" endElement="Ctrl_pd"
                   endConnector="y"/>
   <ssd:Connection startElement="Ctrl_pd" startConnector="u" endElement="servo"
                   endConnector="v_m"><ssc:LinearTransformation factor="0.8" offset="0.3"/>
   </ssd:Connection>
  </ssd:Connections>
 </ssd:System>
 <ssd:DefaultExperiment startTime="0" stopTime="0.2">{_OSP_STEP}</ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""


def _write_ssp(path: Path, ssd: str, files: dict[str, bytes | str | Path]) -> Path:
    """Write an archive: ``SystemStructure.ssd`` and ``files`` (member → content or file)."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("SystemStructure.ssd", ssd)
        for member, content in files.items():
            if isinstance(content, Path):
                archive.write(content, member)
            else:
                archive.writestr(member, content)
    return path


@pytest.fixture(scope="module")
def fmus(fmu_dir: Path) -> dict[str, Path]:
    """Give the loop's two native FMUs, by archive member."""
    return {f"resources/{name}.fmu": fmu_file(name, fmu_dir, "native")
            for name in ("PDController", "QubeServo2")}


@pytest.fixture(scope="module")
def osp_ssp(fmus: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _write_ssp(tmp_path_factory.mktemp("osp") / "osp_loop.ssp", OSP_SSD,
                      {**fmus, "resources/regulator.ssv": REGULATOR_SSV})


@pytest.fixture(scope="module")
def nested_ssp(fmus: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _write_ssp(tmp_path_factory.mktemp("nested") / "nested_loop.ssp", NESTED_SSD,
                      {**fmus, "resources/rig.ssv": RIG_SSV, "resources/rig.ssm": RIG_SSM})


def _run(scenario) -> pd.DataFrame:
    (case,) = scenario.cases
    return Master(case.loop).run()


def _max_diff(a: pd.DataFrame, b: pd.DataFrame, columns: list[str]) -> float:
    assert len(a) == len(b), (len(a), len(b))
    return float(np.max(np.abs(a[columns].to_numpy() - b[columns].to_numpy())))


# -- round trip -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def pd_archive(fmu_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Give qube_pd_step's case ``pd`` exported as it is written (Gauss-Seidel order)."""
    scenario = load_scenario(shipped_scenarios_dir() / "qube_pd_step.toml", fmu_dir)
    return export_ssp(scenario, "pd", tmp_path_factory.mktemp("pd") / "pd.ssp").path


def _with_ssd(archive: Path, out: Path, ssd: bytes) -> Path:
    """Copy an archive with another ``SystemStructure.ssd``."""
    with zipfile.ZipFile(archive) as source, zipfile.ZipFile(out, "w") as target:
        for info in source.infolist():
            target.writestr(info, ssd if info.filename == SSD_NAME else source.read(info))
    return out


def _ssd_text(archive: Path) -> str:
    with zipfile.ZipFile(archive) as zf:
        return zf.read(SSD_NAME).decode()


def _figure_text(result: Any) -> list[Any]:
    """Return what a result's figure says: its title, each panel's labels and curves."""
    fig = result.plot()
    return [fig.get_suptitle(), *[(ax.get_xlabel(), ax.get_ylabel(),
                                   [line.get_label() for line in ax.get_lines()])
                                  for ax in fig.axes]]


def test_the_round_trip_keeps_the_case_its_units_its_metrics_and_its_figure(
        fmu_dir: Path, pd_archive: Path, tmp_path: Path) -> None:
    """Export qube_pd_step's case pd, import it, run it: the same case, units, metrics.

    The SSP's loop runs in Jacobi order, as SSP tools run it, so it is compared with the case
    run in Jacobi order: the same FMU binaries, the same inputs (the reference is the
    master's own source again, the step of twodof's annotation), the same master: the same
    metrics.json, values bit for bit (tolerance 0). The scenario's own Gauss-Seidel run has
    the same keys and units; its values differ (one step less of delay in the loop).
    """
    path = shipped_scenarios_dir() / "qube_pd_step.toml"
    written = load_scenario(path, fmu_dir)
    jacobi = written.with_overrides({"simulation.order": "jacobi"})
    ssd = _ssd_text(pd_archive)
    # the reference's unit where SSP has a place for it: the source's connector, ssd:Units
    assert ('<ssd:Component name="r" source="resources/SignalSource.fmu"' in ssd
            and '<ssd:Connector name="y" kind="output">\n            <ssc:Real unit="rad" />'
            in ssd and '<ssc:Unit name="rad">' in ssd)
    assert ssd.count(f'<ssc:Annotation type="{CASE_ANNOTATION}">') == 1

    toml = import_ssp(pd_archive, tmp_path / "imported" / "loop.toml")
    data = tomllib.loads(toml.read_text())
    assert data["sources"] == {"r": {"kind": "step", "amplitude": 2.0, "time": 0.0,
                                     "initial": 0.0, "lead": 0.0}}
    assert data["simulation"]["order"] == "jacobi"
    imported = load_scenario(toml, fmu_dir)
    (case,) = imported.cases
    original = jacobi.case("pd")
    assert (imported.case_names, imported.title, case.description, case.metrics,
            imported.plot) == (["pd"], written.title, original.description,
                               original.metrics, written.plot)
    assert [(c.name, c.role) for c in case.loop.components] == [
        ("controller", "controller"), ("plant", "plant")]

    runs = {"original": run_scenario(jacobi, tmp_path / "original", cases=["pd"]),
            "imported": run_scenario(imported, tmp_path / "imported_run"),
            "ssp": run_scenario(load_ssp(pd_archive, fmu_dir), tmp_path / "ssp_run")}
    files = {name: json.loads((tmp_path / folder / "metrics.json").read_text())
             for name, folder in (("original", "original"), ("imported", "imported_run"),
                                  ("ssp", "ssp_run"))}
    assert files["imported"] == files["original"] and files["ssp"] == files["original"]
    metrics = files["original"]
    assert {"pd.settling_time", "pd.overshoot", "pd.iae", "pd.peak_effort"} <= set(metrics)
    assert metrics["units"]["signals"]["r"] == "rad"
    assert metrics["units"]["metrics"]["pd.iae"] == "rad.s"
    for name, folder in (("original", "original"), ("imported", "imported_run"),
                         ("ssp", "ssp_run")):
        figure = tmp_path / folder / f"{runs[name].scenario.name}.png"
        assert figure.is_file() and figure.stat().st_size > 10_000, figure
    assert _figure_text(runs["imported"]) == _figure_text(runs["original"])
    assert _figure_text(runs["ssp"]) == _figure_text(runs["original"])

    ordered = run_scenario(written, cases=["pd"])  # the scenario's own order
    assert ordered.metric_units == runs["imported"].metric_units
    assert set(ordered.metric_values) == set(runs["imported"].metric_values)
    assert ordered.metric("pd", "settling_time") != runs["imported"].metric("pd",
                                                                            "settling_time")


#: cases whose round trip carries more: a run stopped at its divergence limit and a source
#: that drives nothing (the arm at +-5 V), a loop analysis and paper values (Table II, Fig.
#: 11: frequency response, an input nothing drives), recorded locals and display units
ROUND_TRIPS = [("arm_fig5", "nominal_5V"), ("qube_table2", "pd"), ("belt_fig11", "sdof"),
               ("belt_fig12", "sdof")]


@pytest.mark.parametrize(("scenario", "case"), ROUND_TRIPS,
                         ids=[f"{s}.{c}" for s, c in ROUND_TRIPS])
def test_the_round_trip_writes_the_same_metrics_and_a_figure(
        fmu_dir: Path, tmp_path: Path, scenario: str, case: str) -> None:
    """``twodof run loop.ssp`` of an exported case: the case's metrics.json, bit for bit.

    Compared with the case run in Jacobi order, for the reason of the test above.
    """
    written = load_scenario(shipped_scenarios_dir() / f"{scenario}.toml", fmu_dir)
    archive = export_ssp(written, case, tmp_path / f"{case}.ssp").path
    original = run_scenario(written.with_overrides({"simulation.order": "jacobi"}),
                            tmp_path / "original", cases=[case])
    again = run_scenario(load_ssp(archive, fmu_dir), tmp_path / "again")
    files = [json.loads((tmp_path / folder / "metrics.json").read_text())
             for folder in ("original", "again")]
    assert files[0] == files[1]
    assert f"{case}.status" in files[0] and len(files[0]) > 3  # status, units and metrics
    assert (tmp_path / "again" / f"{again.scenario.name}.png").is_file()
    assert _figure_text(again) == _figure_text(original)


def test_an_ssp_without_twodofs_annotation_imports_as_before(
        fmu_dir: Path, pd_archive: Path, tmp_path: Path) -> None:
    """The same archive without ``org.twodof.scenario``, as another tool may write it.

    The base case, no metrics, every component ``other``, the reference an FMU: and the
    loop runs like the case in Jacobi order (see the module docstring: 1e-12).
    """
    path = shipped_scenarios_dir() / "qube_pd_step.toml"
    original = resolve_scenario(load_scenario(path, fmu_dir, {"simulation.order": "jacobi"})
                                ).case("pd")
    root = ET.fromstring(_ssd_text(pd_archive))
    note = root.find("ssd:Annotations", NAMESPACES)
    assert note is not None
    root.remove(note)
    archive = _with_ssd(pd_archive, tmp_path / "pd.ssp",
                        ET.tostring(root, encoding="UTF-8", xml_declaration=True))
    assert CASE_ANNOTATION not in _ssd_text(archive)

    toml = import_ssp(archive, tmp_path / "imported" / "pd.toml")
    assert toml == tmp_path / "imported" / "pd.toml"
    text = toml.read_text()
    assert text.startswith("# Imported by twodof") and "metrics" in text.splitlines()[1]
    data = tomllib.loads(text)
    assert data["simulation"]["order"] == "jacobi"
    assert not {"metrics", "cases", "plot", "sources"} & set(data)
    assert {c["role"] for c in data["fmus"].values()} == {"other"}
    assert data["fmus"]["r"]["fmu"] == "pd_resources/SignalSource.fmu"
    assert (tmp_path / "imported" / "pd_resources" / "QubeServo2.fmu").is_file()
    imported = load_scenario(toml, fmu_dir)
    assert imported.case_names == ["base"] and imported.cases[0].metrics is None

    ours, theirs = Master(original.loop).run(), _run(imported)
    common = [c for c in ours.columns if c in theirs.columns]
    assert {"time", "plant.theta", "controller.u", "plant.v_applied"} <= set(common)
    assert _max_diff(ours, theirs, common) <= ROUND_TRIP_TOL
    # straight from the archive (temporary extraction), the same run
    assert _max_diff(ours, _run(load_ssp(archive, fmu_dir)), common) <= ROUND_TRIP_TOL


_NOTE = (f"pd.ssp: SystemStructure.ssd: ssd:Annotations/ssc:Annotation '{CASE_ANNOTATION}'/"
         f"twodof:Scenario")
_METRICS = f"{_NOTE}/twodof:Case 'pd'/twodof:Metrics"

#: id, a replacement in the exported SSD, the whole message
NOTE_REFUSALS = [
    ("band_out_of_range", ('band="0.02"', 'band="2"'),
     f"{_METRICS}/@band = 2.0: must lie in (0, 1)"),
    ("band_not_a_number", ('band="0.02"', 'band="two"'),
     f"{_METRICS}/@band = 'two': must be a number (xs:double)"),
    ("unknown_key", ('band="0.02"', 'bnad="0.02"'),
     f"{_METRICS}: attribute 'bnad' not supported"),
    ("reference_not_recorded", ('reference="r"', 'reference="plant.thet"'),
     f"{_METRICS}/@reference = 'plant.thet': not a recorded signal (recorded: r, "
     f"controller.u, plant.theta, plant.v_applied)"),
    ("unknown_role", ('role="plant"', 'role="actuator"'),
     f"{_NOTE}/twodof:Case 'pd'/twodof:Component 'plant'/@role = 'actuator': unknown role "
     f"(allowed: controller, plant, other)"),
    ("source_of_no_component", ('<twodof:Source name="r" />', '<twodof:Source name="s" />'),
     f"{_NOTE}/twodof:Case 'pd'/twodof:Source 's'/@name = 's': names no component of the "
     f"SSD (components: controller, plant, r)"),
    ("plot_unit", ('<twodof:Plot error="false" />',
                   '<twodof:Plot error="false"><twodof:Unit signal="plant.theta" '
                   'unit="furlong" /></twodof:Plot>'),
     f"{_NOTE}/twodof:Plot/twodof:Unit[1]/@unit = 'furlong': unknown display unit "
     f"'furlong'"),
    ("newer_version", ('<twodof:Scenario version="1"', '<twodof:Scenario version="2"'),
     f"{_NOTE}/@version = '2': not supported (twodof reads version 1)"),
]


@pytest.mark.parametrize(("change", "expected"), [r[1:] for r in NOTE_REFUSALS],
                         ids=[r[0] for r in NOTE_REFUSALS])
def test_a_broken_annotation_is_one_line_naming_the_file_and_the_key(
        change: tuple[str, str], expected: str, pd_archive: Path, tmp_path: Path) -> None:
    ssd = _ssd_text(pd_archive)
    assert ssd.count(change[0]) == 1, change[0]
    archive = _with_ssd(pd_archive, tmp_path / "pd.ssp", ssd.replace(*change).encode())
    for attempt in (lambda: import_ssp(archive, tmp_path / "out" / "loop.toml"),
                    lambda: load_ssp(archive)):
        with pytest.raises(ConfigError) as info:
            attempt()
        message = str(info.value)
        assert "\n" not in message
        assert message.startswith(f"{tmp_path}/{expected}"), message
    assert not (tmp_path / "out" / "loop.toml").exists()
    assert not (tmp_path / "out" / "loop_resources").exists()


# -- SSPs of other tools ----------------------------------------------------------------


def test_an_osp_style_archive_runs_as_in_libcosim(osp_ssp: Path) -> None:
    """External SSV, a 4 ms regulator on a 2 ms base step, a transformed connection.

    libcosim makes a slow slave's outputs visible when its step ends, as the master does
    in Jacobi order, and samples it at its own steps (0, 2, 4, ...).
    """
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    scenario = load_ssp(osp_ssp)
    (comp_r, comp_s) = scenario.cases[0].loop.components
    assert (comp_r.name, comp_r.period, comp_s.name, comp_s.period) == (
        "Regulator", 0.004, "Servo", None)
    assert dict(comp_r.parameters) == {"Kp": 7.5, "Kd": 0.23, "omega_f": 150.0, "r": 1.5}
    ours = _run(scenario)

    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_ssp_file(str(osp_ssp))
    theirs = {signal: {k: v for k, (_, v) in found.items()} for signal, found in
              run_observed(execution, ("Servo.theta", "Servo.v_applied", "Regulator.u"),
                           STOP, N).items()}
    del execution
    assert sorted(theirs["Servo.theta"]) == list(range(N + 1))
    assert sorted(theirs["Regulator.u"]) == list(range(0, N + 1, 2))  # its own steps
    worst = 0.0
    for signal, samples in theirs.items():
        steps = [k for k in sorted(samples) if k >= FIRST_ROW.get(signal, 0)]
        mine = ours[signal].to_numpy()[steps]
        worst = max(worst, float(np.max(np.abs(mine - [samples[k] for k in steps]))))
    assert worst <= TOOL_TOL
    assert float(ours["Servo.theta"].abs().max()) > 0.1  # the loop moved


def _run_ecos(path: Path, signals: list[str]) -> pd.DataFrame:
    """Rows 0..N: after ``init()``, then after each step (post-step listener)."""
    from ecospy import EcosLib, EcosSimulation
    from ecospy.EcosSimulation import SimulationListener

    EcosLib.set_log_level("warn")
    sim = EcosSimulation(step_size=STEP, ssp_path=str(path))
    assert sim.init(parameter_set="initial")
    rows: list[list[float]] = []

    def row(time: float) -> list[float]:
        return [time, *(sim.get_real(s.replace(".", "::", 1)) for s in signals)]

    class Recorder(SimulationListener):
        def post(self, info) -> None:
            rows.append(row(info.time))

    rows.append(row(sim.get_time()))
    sim.add_listener("twodof", Recorder())
    sim.step(N)
    sim.terminate()
    sim.free()
    return pd.DataFrame(rows, columns=["time", *signals])


def test_a_nested_archive_with_mapped_parameters_runs_as_its_flat_twin_in_ecos(
        nested_ssp: Path, fmus: dict[str, Path], tmp_path: Path, tbb: Path) -> None:
    # (not caplog: after an in-process CLI call the twodof logger does not propagate)
    with twodof_warnings() as warned:
        scenario = load_ssp(nested_ssp)
    loop = scenario.cases[0].loop
    assert loop.order == "jacobi" and loop.step == STEP and loop.stop_time == STOP
    assert {c.name: dict(c.parameters) for c in loop.components} == NESTED_VALUES
    assert sorted((c.source, c.target, c.scale or 1.0, c.offset)
                  for c in loop.connections) == [
        ("Ctrl_pd.u", "servo.v_m", 0.8, 0.3), ("servo.theta", "Ctrl_pd.y", 1.0, 0.0)]
    text = " ".join(warned)
    assert "unused" in text and "ignored" in text  # SSP 1.0: ignored
    ours = _run(scenario)

    twin = _write_ssp(tmp_path / "twin.ssp", TWIN_SSD, dict(fmus))
    signals = ["servo.theta", "servo.v_applied", "Ctrl_pd.u"]
    theirs = _run_ecos(twin, signals)
    assert np.allclose(theirs["time"], ours["time"], rtol=0, atol=1e-12)
    assert _max_diff(ours, theirs, signals[::2]) <= TOOL_TOL
    assert _max_diff(ours[1:], theirs[1:], ["servo.v_applied"]) <= TOOL_TOL  # FIRST_ROW
    assert float(ours["servo.theta"].abs().max()) > 0.1

    # the same SSD as a bare file beside its resources: FMUs used in place, same run
    folder = tmp_path / "bare"
    (folder / "resources").mkdir(parents=True)
    (folder / "SystemStructure.ssd").write_text(NESTED_SSD)
    (folder / "resources" / "rig.ssv").write_text(RIG_SSV)
    (folder / "resources" / "rig.ssm").write_text(RIG_SSM)
    for member, source in fmus.items():
        (folder / member).write_bytes(source.read_bytes())
    bare = load_ssp(folder / "SystemStructure.ssd")
    assert bare.name == "bare"
    assert _max_diff(ours, _run(bare), ["time", *signals]) == 0.0


# -- the command line ---------------------------------------------------------------------


def test_import_run_and_check_from_the_command_line(
        osp_ssp: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    toml = tmp_path / "scenario" / "loop.toml"
    assert main(["import-ssp", str(osp_ssp), "-o", str(toml)]) == 0
    out = capsys.readouterr().out
    assert str(toml) in out and "2 FMUs (Regulator, Servo)" in out
    assert (tmp_path / "scenario" / "loop_resources" / "PDController.fmu").is_file()
    assert main(["check", str(osp_ssp)]) == 0
    assert "osp_loop.base: ok (2 FMUs, 100 steps of 0.002 s, jacobi)" in capsys.readouterr().out
    assert main(["run", str(osp_ssp), "--out", str(tmp_path / "a"), "--quiet"]) == 0
    assert main(["run", str(toml), "--out", str(tmp_path / "b"), "--quiet"]) == 0
    capsys.readouterr()
    a, b = (pd.read_csv(tmp_path / d / "timeseries.csv") for d in ("a", "b"))
    assert a.columns.tolist() == b.columns.tolist() and len(a) == N + 1
    numbers = a.columns.tolist()[1:]  # after the case name
    assert _max_diff(a, b, numbers) == 0.0  # one scenario, two ways in

    # a broken archive, a step for a scenario, a scenario for import-ssp: one line each
    (tmp_path / "broken.ssp").write_bytes(b"PK")
    for argv, words in (
            (["check", str(tmp_path / "broken.ssp")], "not an SSP archive (not a zip file)"),
            (["run", str(toml), "--step", "0.001"], "--step = 0.001: only for an SSP"),
            (["import-ssp", str(toml), "-o", str(tmp_path / "x.toml")], "an .ssp archive"),
            (["import-ssp", str(osp_ssp), "-o", str(tmp_path / "x.txt")], "end in .toml"),
            (["check", str(osp_ssp), "--step", "-1"], "--step = -1.0: must be a finite")):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("twodof: error: ") and err.count("\n") == 1, err
        assert words in err, err


# -- what is accepted beyond the plain case --------------------------------------------------


def test_names_values_and_steps_the_importer_adapts(
        fmus: dict[str, Path], tmp_path: Path) -> None:
    """A name that is no scenario key, an enumeration value that is an integer, --step."""
    ssd = (OSP_SSD.replace('"Servo"', '"Servo motor"')
           .replace('<ssv:Integer value="4096"/>', '<ssv:Enumeration value="4096"/>')
           .replace(_OSP_STEP, ""))
    path = _write_ssp(tmp_path / "odd.ssp", ssd, {**fmus, "resources/regulator.ssv":
                                                  REGULATOR_SSV})
    with pytest.raises(ConfigError, match="no step size"):
        read_ssp(path, tmp_path / "res", tmp_path)
    text = import_ssp(path, step=STEP)
    assert isinstance(text, str)
    assert "[fmus.Servo_motor]\n" in text and "# ssd:Component 'Servo motor'" in text
    assert 'from = "Servo_motor.theta"' in text and "step = 0.002  # --step" in text
    assert "encoder_counts = 4096\n" in text
    assert 'fmu = "odd_resources/PDController.fmu"' in text  # relative, as import_ssp says
    assert not (tmp_path / "odd_resources").exists()  # text only: nothing left behind
    text = import_ssp(path, resources_dir=tmp_path / "kept", step=STEP)
    assert f'fmu = "{(tmp_path / "kept" / "PDController.fmu").as_posix()}"' in str(text)
    assert (tmp_path / "kept" / "QubeServo2.fmu").is_file()


# -- refusals -------------------------------------------------------------------------------

_LOOP = "SystemStructure.ssd: ssd:System 'Loop'"
_SERVO = f"{_LOOP}/ssd:Elements/ssd:Component 'Servo'"
_SECOND = f"{_LOOP}/ssd:Connections/ssd:Connection[2]"

_CTRL = "SystemStructure.ssd: ssd:System 'Rig'/ssd:Elements/ssd:System 'Ctrl'"
_OMS = ('<oms:FixedStepMaster description="oms-ma" stepSize="0.002000"\n'
        '     relativeTolerance="0.000100"/>')

#: id, the archive changed (OSP_SSD or NESTED_SSD), replacements in its SSD, extra or
#: changed archive members (None: drop), environment, what the line says
NESTED_REFUSALS = [
    ("system_connector_bound_by_nothing", [],
     {"resources/rig.ssm": RIG_SSM.replace('<ssm:MappingEntry source="setpoint" '
                                           'target="Ctrl.ref"/>', "")}, {},
     f"{_CTRL}/ssd:Connections/ssd:Connection[1]: Ctrl_pd.r is driven by connector 'ref' of "
     f"ssd:System 'Ctrl', which nothing drives and no parameter binding sets: a connection "
     f"to nothing"),
    ("oms_variable_step_system", [(_OMS, '<oms:VariableStepSolver description="cvode" '
                                   'relativeTolerance="1e-4" minimumStepSize="1e-12" '
                                   'maximumStepSize="0.001" initialStepSize="1e-6"/>')], {}, {},
     "ssd:System 'Rig'/ssd:Annotations/ssc:Annotation 'org.openmodelica'/oms:Annotations/"
     "oms:SimulationInformation/oms:VariableStepSolver: not supported (a strongly coupled "
     "system"),
    ("sub_system_step", [("    <ssd:Elements>\n     <ssd:Component name=\"pd\"",
                          '    <ssd:Annotations><ssc:Annotation type="org.openmodelica">'
                          '<oms:SimulationInformation><oms:FixedStepMaster description="x" '
                          'stepSize="0.004"/></oms:SimulationInformation></ssc:Annotation>'
                          "</ssd:Annotations>\n    <ssd:Elements>\n     <ssd:Component "
                          'name="pd"')], {}, {},
     f"{_CTRL}/ssd:Annotations/ssc:Annotation 'org.openmodelica'/oms:SimulationInformation/"
     f"oms:FixedStepMaster/@stepSize = 0.004: a sub-system's own step is not supported"),
    ("integer_mapping_transformation", [],
     {"resources/rig.ssm": RIG_SSM.replace('<ssc:LinearTransformation factor="0.001"/>',
                                           "<ssc:IntegerMappingTransformation/>")}, {},
     "nested_loop.ssp: resources/rig.ssm: ssm:MappingEntry[2]/"
     "ssc:IntegerMappingTransformation: not supported"),
]

#: id, replacements in the SSD, extra or changed archive members (None: drop), environment,
#: what the line says
REFUSALS = [
    ("signal_dictionaries", [("</ssd:Connections>", "</ssd:Connections><ssd:SignalDictionaries>"
                              '<ssd:SignalDictionary name="bus"/></ssd:SignalDictionaries>')],
     {}, {}, f"{_LOOP}/ssd:SignalDictionaries: not supported"),
    ("signal_dictionary_reference",
     [("<ssd:Elements>", '<ssd:Elements><ssd:SignalDictionaryReference name="ref" '
                         'dictionary="bus"/>')], {}, {},
     f"{_LOOP}/ssd:Elements/ssd:SignalDictionaryReference 'ref': not supported"),
    ("component_type", [('<ssd:Component name="Servo"', '<ssd:Component name="Servo" '
                         'type="application/x-ssp-package"')], {}, {},
     f"{_SERVO}/@type = 'application/x-ssp-package': not supported"),
    ("model_exchange", [('<ssd:Component name="Servo"', '<ssd:Component name="Servo" '
                         'implementation="ModelExchange"')], {}, {},
     f"{_SERVO}/@implementation = 'ModelExchange': not supported"),
    ("enumeration_by_name", [('<ssv:Integer value="4096"/>',
                              '<ssv:Enumeration value="fine"/>')], {}, {},
     f"{_SERVO}/ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterValues/"
     f"ssv:ParameterSet 'initial'/ssv:Parameters/ssv:Parameter 'encoder_counts'/"
     f"ssv:Enumeration/@value = 'fine': an Enumeration value by name is not supported"),
    ("enumeration_connector", [('<ssc:Real unit="V"/></ssd:Connector><ssd:Connector '
                                'name="theta"', '<ssc:Enumeration name="Modes"/>'
                                '</ssd:Connector><ssd:Connector name="theta"')], {}, {},
     f"{_SERVO}/ssd:Connectors/ssd:Connector 'v_m'/ssc:Enumeration 'Modes': not supported"),
    ("boolean_mapping", [('<ssc:LinearTransformation factor="0.8" offset="0.3"/>',
                          "<ssc:BooleanMappingTransformation/>")], {}, {},
     f"{_SECOND}/ssc:BooleanMappingTransformation: not supported"),
    ("connection_to_no_element", [('endElement="Servo"', 'endElement="Nobody"')], {}, {},
     f"{_SECOND}/@endElement = 'Nobody': names no element of ssd:System 'Loop' "
     f"(elements: Regulator, Servo): a connection to nothing"),
    ("connection_to_no_connector", [('endConnector="v_m"', 'endConnector="v_x"')], {}, {},
     f"{_SECOND}/@endConnector = 'v_x': names no connector of ssd:Component 'Servo'"),
    ("connection_backwards", [('startElement="Servo" startConnector="theta"',
                               'startElement="Servo" startConnector="v_m"')], {}, {},
     "ssd:Connection[1]/@startConnector = 'v_m': a connector of kind input of "
     "ssd:Component 'Servo'; a connection starts at output there"),
    ("inout_connector", [('name="v_m" kind="input"', 'name="v_m" kind="inout"')], {}, {},
     f"{_SERVO}/ssd:Connectors/ssd:Connector 'v_m'/@kind = 'inout': not supported"),
    ("unknown_attribute", [('endConnector="v_m"', 'endConnector="v_m" color="red"')], {}, {},
     f"{_SECOND}: attribute 'color' not supported"),
    ("driven_twice", [("</ssd:Connections>", '<ssd:Connection startElement="Regulator" '
                       'startConnector="u" endElement="Servo" endConnector="v_m"/>'
                       "</ssd:Connections>")], {}, {},
     "ssd:Connection[3]: connector 'v_m' is driven twice"),
    ("output_parameter", [('name="v_max"', 'name="theta"')], {}, {},
     "ssv:Parameter 'theta'/ssv:Real: sets 'theta' of FMU 'Servo', which is output"),
    ("real_for_integer", [('<ssv:Integer value="4096"/>', '<ssv:Real value="4096.0"/>')],
     {}, {}, "ssv:Parameter 'encoder_counts'/ssv:Real: a Real value for Integer variable"),
    ("version_2", [('version="1.0" name="osp_loop"', 'version="2.0" name="osp_loop"')], {}, {},
     "SystemStructure.ssd: @version = '2.0': not supported (twodof reads SSP 1.0)"),
    ("not_well_formed", [("</ssd:SystemStructureDescription>", "")], {}, {},
     "osp_loop.ssp: SystemStructure.ssd: not well-formed XML: "),
    ("absolute_source", [('source="resources/QubeServo2.fmu"', 'source="file:///x.fmu"')],
     {}, {}, f"{_SERVO}/@source = 'file:///x.fmu': must be a relative path"),
    ("missing_fmu", [('source="resources/QubeServo2.fmu"', 'source="resources/Qube.fmu"')],
     {}, {}, f"{_SERVO}/@source = 'resources/Qube.fmu': no such file in the archive"),
    ("missing_ssv", [], {"resources/regulator.ssv": None}, {},
     "ssd:Component 'Regulator'/ssd:ParameterBindings/ssd:ParameterBinding/@source = "
     "'resources/regulator.ssv': no such file in the archive"),
    ("broken_ssv", [], {"resources/regulator.ssv": "<ssv:ParameterSet"}, {},
     "osp_loop.ssp: resources/regulator.ssv: not well-formed XML"),
    ("no_step", [(_OSP_STEP, "")], {}, {},
     "SystemStructure.ssd: no step size: SSP 1.0 has none; add the OSP annotation"),
    ("outside_declared_range", [],  # found by the master's checks, told at the SSV
     {"resources/regulator.ssv": REGULATOR_SSV.replace(_real(150.0), _real(-1.0))}, {},
     "osp_loop.ssp: resources/regulator.ssv: ssv:Parameters/ssv:Parameter 'omega_f'/"
     "ssv:Real/@value = -1.0: parameter omega_f = -1.0 is outside its range"),
    ("stop_between_steps", [('stopTime="0.2"', 'stopTime="0.2001"')], {}, {},
     "SystemStructure.ssd: ssd:DefaultExperiment/@stopTime = 0.2001: stop time is not a "
     "whole number of base steps"),
    ("no_ssd", [], {"SystemStructure.ssd": None}, {},
     "osp_loop.ssp: no SystemStructure.ssd at the archive's root"),
    ("zip_slip", [], {"../escaped.txt": "x"}, {},
     "archive entry '../escaped.txt' would escape the extraction directory"),
    ("too_many_entries", [], {}, {"TWODOF_MAX_FMU_ENTRIES": "3"},
     "the archive has 4 entries, more than the 3 allowed (TWODOF_MAX_FMU_ENTRIES)"),
]


_CASES = [("osp_loop", *r) for r in REFUSALS] + [("nested_loop", *r) for r in NESTED_REFUSALS]


@pytest.mark.parametrize(("name", "ssd_changes", "member_changes", "env", "expected"),
                         [(r[0], *r[2:]) for r in _CASES], ids=[r[1] for r in _CASES])
def test_what_the_importer_refuses_is_one_line_naming_the_element(
        name: str, ssd_changes: list[tuple[str, str]],
        member_changes: dict[str, str | None], env: dict[str, str], expected: str,
        fmus: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    ssd = OSP_SSD if name == "osp_loop" else NESTED_SSD
    for old, new in ssd_changes:
        assert old in ssd, old
        ssd = ssd.replace(old, new)
    members: dict[str, bytes | str | Path] = {**fmus, **(
        {"resources/regulator.ssv": REGULATOR_SSV} if name == "osp_loop" else
        {"resources/rig.ssv": RIG_SSV, "resources/rig.ssm": RIG_SSM})}
    for member, content in member_changes.items():
        if content is None:
            members.pop(member, None)
        else:
            members[member] = content
    path = tmp_path / f"{name}.ssp"
    with zipfile.ZipFile(path, "w") as archive:
        if "SystemStructure.ssd" in member_changes:
            archive.writestr("readme.txt", "no SSD here")
        else:
            archive.writestr("SystemStructure.ssd", ssd)
        for member, content in members.items():
            if isinstance(content, Path):
                archive.write(content, member)
            elif member != "SystemStructure.ssd":
                archive.writestr(member, content)
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    with pytest.raises(ConfigError) as info:
        import_ssp(path, tmp_path / "out" / "loop.toml")
    message = str(info.value)
    assert "\n" not in message
    assert expected in message, message
    assert not (tmp_path / "out" / "loop.toml").exists()
    assert not (tmp_path / "out" / "loop_resources").exists()  # made, so removed again
    assert not (tmp_path / "escaped.txt").exists()
