"""``twodof info``: describing an FMU file and checking it against the FMU contract."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import fmpy
import pytest

from twodof import __version__
from twodof.app.info import FMUReport, describe_fmu, format_report
from twodof.errors import FMULoadError
from twodof.fmu.builder import BUILTIN_FMUS

CAUSALITY_ORDER = ["parameter", "calculatedParameter", "input", "output", "local",
                   "independent"]

def _unitless(name: str) -> tuple[str, ...]:
    """Return the findings of the Real variables a table declares with unit "" (any unit)."""
    from twodof.models.components import interface

    return tuple(f"{v.name} ({v.causality}): Real variable without a unit"
                 for v in interface(name).variables() if v.type == "Real" and not v.spec.unit)


#: Known contract findings of built-in FMUs: the signals of any unit. The test-only
#: FaultInjector passes a signal through, and the SignalSource gives one in the unit of the
#: input it drives: their tables declare unit "" (twodof.fmu.slave allows that for such
#: blocks), so the model description has no unit on them. Every other FMU has none.
KNOWN_FINDINGS = {name: _unitless(name) for name in ("FaultInjector", "SignalSource")}

# -- synthetic model descriptions (no FMU needed) -------------------------------------------

_FLAWED = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Flawed" guid="{flawed}">
  <CoSimulation modelIdentifier="Flawed" needsExecutionTool="true"/>
  <UnitDefinitions>
    <Unit name="km"><BaseUnit m="1" factor="1000"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.01"/>
  <ModelVariables>
    <ScalarVariable name="gain" valueReference="0" description="a gain" causality="parameter"
        variability="fixed" initial="exact"><Real unit="1" min="0" max="1" start="5"/>
    </ScalarVariable>
    <ScalarVariable name="count" valueReference="1" description="in range" causality="parameter"
        variability="fixed" initial="exact"><Integer min="0" max="10" start="3"/>
    </ScalarVariable>
    <ScalarVariable name="y_calc" valueReference="2" description="calculated output"
        causality="output" variability="continuous"><Real unit="km"/>
    </ScalarVariable>
    <ScalarVariable name="y_nodeps" valueReference="3" description="no dependencies attribute"
        causality="output" variability="continuous" initial="exact"><Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="y_unlisted" valueReference="4" description="not in ModelStructure"
        causality="output" variability="continuous" initial="exact"><Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="bare" valueReference="5" causality="local"
        variability="continuous" initial="exact"><Real start="0"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4"/>
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
"""

_ME_ONLY = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="MEOnly" guid="{me}">
  <ModelExchange modelIdentifier="MEOnly"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" description="a state" causality="local"
        variability="continuous" initial="exact"><Real unit="m" start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure/>
</fmiModelDescription>
"""


def _zip(path: Path, entries: dict[str, str | bytes]) -> Path:
    with zipfile.ZipFile(path, "w") as archive:
        for name, content in entries.items():
            archive.writestr(name, content)
    return path


def test_findings_name_each_broken_rule(tmp_path: Path) -> None:
    fmu = _zip(tmp_path / "Flawed.fmu", {"modelDescription.xml": _FLAWED,
                                         "binaries/linux64/Flawed.so": b"",
                                         "binaries/darwin64/Flawed.dylib": b"",
                                         "binaries/README.txt": "not a platform",
                                         "sources/flawed.c": "int x;"})
    report = describe_fmu(str(fmu))  # a str is accepted too
    assert report.path == fmu
    assert report.findings == (
        'needsExecutionTool="true" (PyFMI refuses such FMUs)',
        "gain (parameter): start 5 outside its range [0, 1]",
        "y_calc (output): output without a start value",
        'y_calc (output): initial="calculated", not "exact"',
        "y_nodeps (output): dependencies not declared in ModelStructure/Outputs",
        "y_unlisted (output): not listed in ModelStructure/Outputs",
        "bare (local): Real variable without a unit",
        "bare (local): no description",
    )
    assert not report.ok
    assert report.platforms == ("darwin64", "linux64")
    assert report.has_sources
    assert report.build_info is None and report.twodof_version is None
    assert report.capabilities["needsExecutionTool"] is True
    exp = report.default_experiment
    assert (exp.start, exp.stop, exp.step, exp.tolerance) == (0.0, 2.0, 0.01, None)
    assert report.variable("y_calc").base_unit == "1000 m"
    assert report.variable("count").type == "Integer"
    text = format_report(report)
    assert "contract: 8 findings" in text
    for finding in report.findings:
        assert f"  - {finding}" in text


def test_model_exchange_only_is_a_finding_not_an_error(tmp_path: Path) -> None:
    report = describe_fmu(_zip(tmp_path / "me.fmu", {"modelDescription.xml": _ME_ONLY}))
    assert report.findings == ("no co-simulation interface (Model Exchange only)",)
    assert not report.co_simulation and dict(report.capabilities) == {}
    assert report.model_identifier == "MEOnly"
    assert report.platforms == () and not report.has_sources
    text = format_report(report)
    assert "co-simulation no" in " ".join(text.split())
    assert "platforms     —" in text


def test_malformed_build_info_is_a_finding(tmp_path: Path) -> None:
    fmu = _zip(tmp_path / "me.fmu", {"modelDescription.xml": _ME_ONLY,
                                     "resources/twodof_fmu.json": "{not json"})
    report = describe_fmu(fmu)
    assert report.build_info is None
    assert report.findings[0].startswith("resources/twodof_fmu.json: not valid JSON")


@pytest.mark.parametrize(("name", "make", "reason"), [
    ("missing.fmu", None, "no such FMU file"),
    ("a_directory.fmu", "dir", "is a directory, not an FMU file"),
    ("text.fmu", b"this is not a zip archive\n", "not a zip archive"),
    ("empty_zip.fmu", {"resources/readme.txt": "hello"}, "no modelDescription.xml"),
    ("broken_xml.fmu", {"modelDescription.xml": "<fmiModelDescription fmiVersion="},
     "cannot read modelDescription.xml"),
    ("not_fmi.fmu", {"modelDescription.xml": "<?xml version='1.0'?><foo/>"},
     "cannot read modelDescription.xml"),
])
def test_unreadable_files_raise_one_line_errors(tmp_path: Path, name: str, make: object,
                                                reason: str) -> None:
    path = tmp_path / name
    if make == "dir":
        path.mkdir()
    elif isinstance(make, bytes):
        path.write_bytes(make)
    elif isinstance(make, dict):
        _zip(path, make)
    with pytest.raises(FMULoadError) as info:
        describe_fmu(path)
    message = str(info.value)
    assert str(path) in message
    assert reason in message
    assert "\n" not in message


# -- the FMUs twodof builds --------------------------------------------------------------------

def _xml_variables(fmu: Path) -> list[ElementTree.Element]:
    """Return the ``ScalarVariable`` elements of an FMU, parsed without fmpy."""
    with zipfile.ZipFile(fmu) as archive:
        root = ElementTree.fromstring(archive.read("modelDescription.xml"))
    return root.findall("ModelVariables/ScalarVariable")


def _table_rows(lines: list[str]) -> list[list[str]]:
    """Return the cells (split at blanks) of the variable table of a formatted report."""
    start = next(i for i, line in enumerate(lines) if line.startswith("variables (")) + 3
    end = next(i for i in range(start, len(lines))
               if lines[i] == "units" or lines[i].startswith("contract:"))
    return [line.split() for line in lines[start:end] if line]


@pytest.fixture(scope="module")
def builtin_reports(fmu_dir: Path) -> dict[str, FMUReport]:
    return {name: describe_fmu(fmu_dir / f"{name}.fmu") for name in BUILTIN_FMUS}


@pytest.mark.fmu
@pytest.mark.parametrize("name", list(BUILTIN_FMUS))
def test_builtin_fmus_meet_the_contract(name: str, fmu_dir: Path,
                                        builtin_reports: dict[str, FMUReport]) -> None:
    fmu = fmu_dir / f"{name}.fmu"
    report = builtin_reports[name]
    assert report.findings == KNOWN_FINDINGS.get(name, ())
    assert report.ok == (name not in KNOWN_FINDINGS)
    assert report.fmi_version == "2.0"
    assert report.model_name == name and report.model_identifier == name
    assert "linux64" in report.platforms
    assert not report.has_sources
    assert report.build_info is not None
    assert report.build_info["model"] == name
    assert report.twodof_version == __version__
    assert report.generation_tool.startswith(f"twodof {__version__}")
    assert report.capabilities["canGetAndSetFMUstate"] is True
    assert report.capabilities["canSerializeFMUstate"] is True
    assert report.capabilities["needsExecutionTool"] is False
    assert report.capabilities["canBeInstantiatedOnlyOncePerProcess"] is False
    assert report.default_experiment is not None and report.default_experiment.step > 0
    # the rows are the XML's variables, in its order, with its attributes
    elements = _xml_variables(fmu)
    assert [(r.name, r.value_reference, r.causality, r.unit) for r in report.variables] == [
        (e.get("name"), int(e.get("valueReference")), e.get("causality", "local"),
         e[0].get("unit")) for e in elements]
    with zipfile.ZipFile(fmu) as archive:
        guid = ElementTree.fromstring(archive.read("modelDescription.xml")).get("guid")
    assert report.guid == guid


@pytest.mark.fmu
def test_qube_servo2_variables(builtin_reports: dict[str, FMUReport]) -> None:
    report = builtin_reports["QubeServo2"]
    v_m = report.variable("v_m")
    assert (v_m.causality, v_m.variability, v_m.type, v_m.unit) == (
        "input", "continuous", "Real", "V")
    assert v_m.base_unit == "kg.m2.s-3.A-1"
    assert (v_m.start, v_m.min, v_m.max) == ("0.0", None, None)  # clipped by v_min/v_max
    assert v_m.description == "motor voltage command"
    assert (report.variable("v_min").start, report.variable("v_max").start) == ("-15.0", "15.0")
    counts = report.variable("encoder_counts")
    assert (counts.type, counts.start, counts.min, counts.unit) == ("Integer", "2048", "0", None)
    assert report.variable("R_m").min == "1e-300"
    j_eq = report.variable("J_eq")
    assert (j_eq.causality, j_eq.initial, j_eq.start) == ("calculatedParameter", "calculated",
                                                          None)
    theta = report.variable("theta")
    assert (theta.causality, theta.initial, theta.unit, theta.start) == (
        "output", "exact", "rad", "0.0")
    assert report.platforms == ("linux64", "win64")
    exp = report.default_experiment
    assert (exp.start, exp.stop, exp.step) == (0.0, None, 0.002)
    with pytest.raises(KeyError, match="no variable"):
        report.variable("nonexistent")


@pytest.mark.fmu
@pytest.mark.parametrize("name", list(BUILTIN_FMUS))
def test_format_report_of_builtin_fmus(name: str,
                                       builtin_reports: dict[str, FMUReport]) -> None:
    report = builtin_reports[name]
    text = format_report(report)
    lines = text.splitlines()
    assert lines[0] == f"file          {report.path}"
    assert "FMI version   2.0" in lines
    assert f"GUID          {report.guid}" in lines
    assert any(line.startswith(f"twodof        {__version__}  (model {name};") for line in lines)
    if name in KNOWN_FINDINGS:
        assert lines[-1 - len(report.findings):] == [
            f"contract: {len(report.findings)} findings",
            *(f"  - {f}" for f in report.findings)]
    else:
        assert lines[-1] == "contract: ok"
    assert max(len(line) for line in lines) <= 110
    # one row per variable, grouped by causality in table order, else in XML order
    expected = sorted(report.variables, key=lambda v: CAUSALITY_ORDER.index(v.causality))
    assert [(r[0], r[1]) for r in _table_rows(lines)] == [(v.name, v.causality)
                                                          for v in expected]


@pytest.mark.fmu
def test_format_report_of_qube_servo2_shows_units_and_ranges(
        builtin_reports: dict[str, FMUReport]) -> None:
    text = format_report(builtin_reports["QubeServo2"])
    row = next(line for line in text.splitlines() if line.startswith("v_m "))
    assert row.split()[:6] == ["v_m", "input", "Real", "V", "0.0", "any"]  # no min, no max
    assert row.endswith("motor voltage command")
    rows = {cells[0]: cells for cells in _table_rows(text.splitlines())}
    assert rows["encoder_counts"][:7] == ["encoder_counts", "parameter", "Integer", "—",
                                          "2048", "≥", "0"]
    assert rows["R_m"][5:7] == [">", "0"]  # min="1e-300": strictly positive, as written
    assert "  V        = kg.m2.s-3.A-1" in text
    assert "              canGetAndSetFMUstate                    yes" in text


@pytest.mark.fmu
def test_describe_never_extracts(fmu_dir: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("describe_fmu must not extract the archive")

    monkeypatch.setattr(fmpy, "extract", refuse)
    monkeypatch.setattr(zipfile.ZipFile, "extractall", refuse)
    monkeypatch.setattr(zipfile.ZipFile, "extract", refuse)
    assert describe_fmu(fmu_dir / "PDController.fmu").ok


# -- third-party FMUs ------------------------------------------------------------------------

@pytest.mark.fmu
def test_mass_damper_findings(thirdparty: Path) -> None:
    report = describe_fmu(thirdparty / "Mass_Damper.fmu")
    assert report.fmi_version == "2.0"
    assert report.generation_tool == "OpenModelica Compiler OpenModelica 1.19.3"
    assert report.build_info is None and report.twodof_version is None
    assert report.platforms == ("linux64",)
    assert report.has_sources
    assert report.capabilities["canGetAndSetFMUstate"] is False
    assert report.capabilities["maxOutputDerivativeOrder"] == 1
    exp = report.default_experiment
    assert (exp.start, exp.stop, exp.step, exp.tolerance) == (0.0, 1.0, None, 1e-6)
    # what the OpenModelica export really lacks: units on y and four derivatives, and
    # descriptions on the top-level input and output; its y has start -0.5, initial exact,
    # and dependencies "1", so the output checks pass
    assert report.findings == (
        "der(der(mass.flange_b.s)) (local): Real variable without a unit",
        "der(mass.flange_b.s) (local): Real variable without a unit",
        "der(mass.s) (local): Real variable without a unit",
        "der(mass.v) (local): Real variable without a unit",
        "f (input): no description",
        "y (output): Real variable without a unit",
        "y (output): no description",
    )
    y = report.variable("y")
    assert (y.causality, y.initial, y.start, y.unit) == ("output", "exact", "-0.5", None)
    damper = report.variable("damper.d")
    assert (damper.unit, damper.base_unit, damper.min, damper.max) == (
        "N.s/m", "kg.s-1", "0.0", None)
    assert report.variable("damper.stateSelect").declared_type == "StateSelect"

    text = format_report(report)
    assert "twodof        — (not built by twodof)" in text
    assert "contract: 7 findings" in text
    for finding in report.findings:
        assert f"  - {finding}" in text
    assert sorted(r[0] for r in _table_rows(text.splitlines())) == sorted(
        v.name for v in report.variables)
    assert max(len(line) for line in text.splitlines()) <= 110


@pytest.mark.fmu
def test_fmi3_fmu_is_described_with_findings(thirdparty: Path) -> None:
    report = describe_fmu(thirdparty / "FMU3Model.fmu")
    assert report.fmi_version == "3.0"
    # FMI 3.0 is no finding of itself (twodof runs and builds it): what the FMU declares is
    assert report.findings[0] == 'needsExecutionTool="true" (PyFMI refuses such FMUs)'
    assert report.capabilities["hasEventMode"] in (True, False)  # FMI 3.0's own flag names
    assert "output (output): dependencies not declared in ModelStructure/Outputs" in (
        report.findings)
    assert "input (input): Float64 variable without a unit" in report.findings
    assert "int32 (input): no description" in report.findings
    assert not any(f.startswith("int32") and "unit" in f for f in report.findings)
    assert report.platforms == ("x86_64-linux", "x86_64-windows")
    assert report.variable("input").type == "Float64"


@pytest.mark.fmu
def test_our_fmi3_fmus_keep_the_contract(fmu_dir: Path) -> None:
    """The FMI 3.0 FMUs twodof builds keep the contract: no finding at all (QubeServo2)."""
    from twodof.fmu.builder import fmu_file

    for backend in ("native", "python"):
        three = describe_fmu(fmu_file("QubeServo2", fmu_dir, backend, 3))
        assert three.fmi_version == "3.0" and three.findings == ()
        assert three.capabilities["canGetAndSetFMUState"] is True
        assert "canInterpolateInputs" not in three.capabilities  # an FMI 2.0 flag only


def test_build_info_is_read_from_the_archive(tmp_path: Path) -> None:
    info = {"model": "MEOnly", "twodof_version": "9.9.9", "script": "s.py"}
    fmu = _zip(tmp_path / "me.fmu", {"modelDescription.xml": _ME_ONLY,
                                     "resources/twodof_fmu.json": json.dumps(info)})
    report = describe_fmu(fmu)
    assert dict(report.build_info) == info
    assert report.twodof_version == "9.9.9"
    assert "twodof        9.9.9  (model MEOnly; script s.py)" in format_report(report)
