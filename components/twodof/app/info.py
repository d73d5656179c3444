"""What an FMU file holds, and whether it meets twodof's FMU contract: ``twodof info FMU``.

:func:`describe_fmu` reads an FMU without extracting it: the model description (through
:func:`fmpy.read_model_description`), the archive listing (platforms under ``binaries/``,
``sources/``) and, for FMUs that twodof built, the build record
``resources/twodof_fmu.json``. It returns an immutable :class:`FMUReport`, which
:func:`format_report` renders as the text the command prints.

The report also lists *contract findings*: the checks of the FMU contract (docs/fmus.md)
that can be made on the description alone (FMI 2.0 co-simulation, units and descriptions on
every variable, outputs ``initial="exact"`` with a start value and declared ``dependencies``,
``needsExecutionTool="false"``, parameter start values inside their range). A twodof FMU
has none; a third-party FMU may have some, which is information, not an error.
"""

from __future__ import annotations

import json
import math
import textwrap
import zipfile
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

import fmpy

from twodof.cosim.extraction import check_file, escapes_extraction
from twodof.errors import FMULoadError
from twodof.fmu.builder import BUILD_INFO_ENTRY
from twodof.results.ranges import range_text

__all__ = ["Experiment", "FMUReport", "VariableRow", "describe_fmu",
           "format_report"]

#: Co-simulation capability flags reported, in display order (FMI 2.0 attribute names).
_CAPABILITIES = (
    "canHandleVariableCommunicationStepSize",
    "canInterpolateInputs",
    "maxOutputDerivativeOrder",
    "canRunAsynchronuously",
    "canGetAndSetFMUstate",
    "canSerializeFMUstate",
    "providesDirectionalDerivative",
    "canNotUseMemoryManagementFunctions",
    "canBeInstantiatedOnlyOncePerProcess",
    "needsExecutionTool",
)
#: The same for an FMI 3.0 FMU: its own names → the attribute fmpy reads each into.
_CAPABILITIES_3 = {
    "canHandleVariableCommunicationStepSize": "canHandleVariableCommunicationStepSize",
    "maxOutputDerivativeOrder": "maxOutputDerivativeOrder",
    "canGetAndSetFMUState": "canGetAndSetFMUstate",
    "canSerializeFMUState": "canSerializeFMUstate",
    "providesDirectionalDerivatives": "providesDirectionalDerivative",
    "providesAdjointDerivatives": "providesAdjointDerivatives",
    "hasEventMode": "hasEventMode",
    "providesIntermediateUpdate": "providesIntermediateUpdate",
    "mightReturnEarlyFromDoStep": "mightReturnEarlyFromDoStep",
    "canReturnEarlyAfterIntermediateUpdate": "canReturnEarlyAfterIntermediateUpdate",
    "canBeInstantiatedOnlyOncePerProcess": "canBeInstantiatedOnlyOncePerProcess",
    "needsExecutionTool": "needsExecutionTool",
}

def _capabilities(md: Any, cs: Any) -> dict[str, bool | int]:
    """Read the co-simulation flags under the names of the FMU's own FMI version."""
    if cs is None:
        return {}
    if str(md.fmiVersion).startswith("3"):
        return {name: getattr(cs, attribute) for name, attribute in _CAPABILITIES_3.items()}
    return {name: getattr(cs, name) for name in _CAPABILITIES}


#: Order of the causality groups in the variable table; other causalities come last.
_CAUSALITY_ORDER = ("parameter", "calculatedParameter", "input", "output", "local",
                    "independent")

#: Floating-point variable types (FMI 2.0 ``Real``, FMI 3.0 ``Float32``/``Float64``).
_REAL_TYPES = frozenset({"Real", "Float32", "Float64"})

#: Types without an order: no range to show or check.
_UNORDERED = ("Boolean", "String")

#: Exponent attributes of ``<BaseUnit>``, in the order they are written.
_BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

_WIDTH = 110  # target line length of format_report [characters]
_NONE = "—"


@dataclass(frozen=True)
class Experiment:
    """The ``<DefaultExperiment>`` of a model description; ``None`` where not given.

    Attributes
    ----------
    start, stop : float or None
        Start and stop time [s].
    step : float or None
        Communication step size [s].
    tolerance : float or None
        Relative tolerance [1].
    """

    start: float | None
    stop: float | None
    step: float | None
    tolerance: float | None


@dataclass(frozen=True)
class VariableRow:
    """One model variable as the model description declares it.

    Numeric attributes are kept as the literal text of the XML (``"1e-300"``, ``"2048"``),
    so the report shows exactly what the FMU says.

    Attributes
    ----------
    name : str
        Variable name.
    value_reference : int
        FMI value reference.
    causality, variability, type : str
        As declared (``type``: ``Real``, ``Integer``, ``Boolean``, ``String``,
        ``Enumeration``, or an FMI 3.0 type such as ``Float64``).
    initial : str or None
        ``exact``, ``approx``, ``calculated`` (fmpy fills in the FMI default).
    unit : str or None
        Unit of the variable, or of its declared type if the variable has none.
    base_unit : str or None
        The unit in SI base units from ``<UnitDefinitions>`` (``kg.m2.s-3.A-1`` for V),
        with its factor and offset where they are not 1 and 0; ``None`` if not defined.
    display_unit : str or None
        The variable's ``displayUnit``.
    declared_type : str or None
        Name of the ``<SimpleType>`` the variable uses.
    start, min, max : str or None
        Start value and range (the variable's, else its declared type's).
    description : str or None
        The variable's description.
    """

    name: str
    value_reference: int
    causality: str
    variability: str
    type: str
    initial: str | None
    unit: str | None
    base_unit: str | None
    display_unit: str | None
    declared_type: str | None
    start: str | None
    min: str | None
    max: str | None
    description: str | None


@dataclass(frozen=True)
class FMUReport:
    """What :func:`describe_fmu` found in an FMU file.

    Attributes
    ----------
    path : Path
        The FMU file.
    fmi_version : str
        ``fmiVersion`` of the model description (``"2.0"`` for twodof).
    model_name : str
        ``modelName``.
    model_identifier : str or None
        Of the co-simulation interface, else of the model-exchange one.
    guid : str or None
        ``guid`` (FMI 2.0) or ``instantiationToken`` (FMI 3.0).
    generation_tool : str or None
        ``generationTool``.
    description : str or None
        The model's description.
    build_info : Mapping or None
        The JSON of ``resources/twodof_fmu.json`` (``model``, ``twodof_version``, ``script``,
        ``runtime_package``) for FMUs that twodof built, else ``None``.
    platforms : tuple of str
        Folders under ``binaries/`` in the archive (``linux64``, ``win64``, ...), sorted.
    has_sources : bool
        Whether the archive has a ``sources/`` folder.
    co_simulation : bool
        Whether the FMU has a co-simulation interface.
    capabilities : Mapping of str to bool or int
        Co-simulation attributes by their FMI 2.0 name (``canGetAndSetFMUstate``, ...;
        ``maxOutputDerivativeOrder`` is an int); empty without co-simulation.
    default_experiment : Experiment or None
        The default experiment, if the description has one.
    variables : tuple of VariableRow
        Every model variable, in the order of the model description.
    findings : tuple of str
        One line per violation of twodof's FMU contract, each naming the variable it
        concerns; empty for a conforming FMU.
    """

    path: Path
    fmi_version: str
    model_name: str
    model_identifier: str | None
    guid: str | None
    generation_tool: str | None
    description: str | None
    build_info: Mapping[str, Any] | None
    platforms: tuple[str, ...]
    has_sources: bool
    co_simulation: bool
    capabilities: Mapping[str, bool | int]
    default_experiment: Experiment | None
    variables: tuple[VariableRow, ...]
    findings: tuple[str, ...]

    @property
    def twodof_version(self) -> str | None:
        """Version of twodof that built the FMU, or ``None`` for a third-party FMU."""
        if self.build_info is None:
            return None
        version = self.build_info.get("twodof_version")
        return None if version is None else str(version)

    @property
    def ok(self) -> bool:
        """Whether the FMU meets the contract (no findings)."""
        return not self.findings

    def variable(self, name: str) -> VariableRow:
        """Return the row of variable ``name``.

        Raises
        ------
        KeyError
            If the FMU has no such variable.
        """
        for row in self.variables:
            if row.name == name:
                return row
        raise KeyError(f"{self.path.name} has no variable {name!r}")


# -- reading ------------------------------------------------------------------------------

def describe_fmu(path: Path | str) -> FMUReport:
    """Describe an FMU file and check it against twodof's FMU contract.

    The archive is read in place, never extracted. Any FMI version that fmpy reads is
    described; a version other than 2.0 or a missing co-simulation interface is a finding,
    not an error.

    Parameters
    ----------
    path : Path or str
        The ``.fmu`` file.

    Returns
    -------
    FMUReport
        The description and the contract findings.

    Raises
    ------
    FMULoadError
        The file is missing, is not a zip archive, has no ``modelDescription.xml``, or its
        model description cannot be parsed. The message is one line naming the file.
    """
    path = Path(path)
    names, build_json = _read_archive(path)
    md = _read_model_description(path)
    build_info, build_problem = _parse_build_info(build_json)
    units = _unit_table(md)
    variables = tuple(_variable_row(v, units) for v in md.modelVariables)
    cs = md.coSimulation
    findings = [*_archive_findings(names)]
    if build_problem:
        findings.append(build_problem)
    findings += _contract_findings(md, variables)
    return FMUReport(
        path=path,
        fmi_version=str(md.fmiVersion),
        model_name=md.modelName or "",
        model_identifier=_model_identifier(md),
        guid=md.guid,
        generation_tool=md.generationTool,
        description=md.description or None,
        build_info=build_info,
        platforms=_platforms(names),
        has_sources=any(name.startswith("sources/") for name in names),
        co_simulation=cs is not None,
        capabilities=MappingProxyType(_capabilities(md, cs)),
        default_experiment=_experiment(md.defaultExperiment),
        variables=variables,
        findings=tuple(findings),
    )


def _read_archive(path: Path) -> tuple[list[str], bytes | None]:
    """Check that ``path`` is a zip with a model description; list it, read the build JSON.

    The checks and messages are those of :class:`twodof.cosim.fmu.FMUDescription`, which
    cannot be used here: it also rejects FMUs that are not FMI 2.0 co-simulation, and
    ``info`` describes those too.
    """
    check_file(path)  # missing, a link loop or to nothing, a directory, a device
    if not zipfile.is_zipfile(path):
        raise FMULoadError(f"{path} is not an FMU (not a zip archive)")
    try:
        with zipfile.ZipFile(path) as archive:
            names = archive.namelist()
            if "modelDescription.xml" not in names:
                raise FMULoadError(f"{path} is not an FMU (no modelDescription.xml in the "
                                   f"archive)")
            build_json = archive.read(BUILD_INFO_ENTRY) if BUILD_INFO_ENTRY in names else None
    except FMULoadError:
        raise
    except (zipfile.BadZipFile, OSError, EOFError) as exc:  # a damaged archive
        raise FMULoadError(f"{path}: cannot read the archive: {_one_line(exc)}") from exc
    return names, build_json


def _read_model_description(path: Path) -> Any:
    """``fmpy.read_model_description`` with its errors as one-line :class:`FMULoadError`."""
    try:
        md = fmpy.read_model_description(str(path), validate=False)
    except Exception as exc:  # fmpy and lxml raise assorted exceptions with useful text
        raise FMULoadError(f"{path}: cannot read modelDescription.xml: "
                           f"{_one_line(exc)}") from exc
    if not md.fmiVersion:
        raise FMULoadError(f"{path}: cannot read modelDescription.xml: no fmiVersion "
                           f"(not an fmiModelDescription)")
    return md


def _one_line(exc: BaseException) -> str:
    """Return the message of ``exc`` on one line (lxml and fmpy messages may span lines)."""
    return " ".join(str(exc).split()) or type(exc).__name__


def _parse_build_info(data: bytes | None) -> tuple[Mapping[str, Any] | None, str | None]:
    """Parse the build JSON; return it (or ``None``) and a finding if it is malformed."""
    if data is None:
        return None, None
    try:
        info = json.loads(data)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        return None, f"{BUILD_INFO_ENTRY}: not valid JSON ({_one_line(exc)})"
    if not isinstance(info, dict):
        return None, f"{BUILD_INFO_ENTRY}: not a JSON object"
    return MappingProxyType(info), None


def _platforms(names: Iterable[str]) -> tuple[str, ...]:
    """Folders directly under ``binaries/`` that hold something (or are listed as folders)."""
    found = set()
    for name in names:
        parts = name.replace("\\", "/").split("/")
        if len(parts) >= 3 and parts[0] == "binaries" and parts[1]:
            found.add(parts[1])
    return tuple(sorted(found))


def _model_identifier(md: Any) -> str | None:
    for interface in (md.coSimulation, md.modelExchange,
                      getattr(md, "scheduledExecution", None)):
        if interface is not None and interface.modelIdentifier:
            return str(interface.modelIdentifier)
    return None


def _float_or_none(text: Any) -> float | None:
    if text is None:
        return None
    try:
        return float(text)
    except (TypeError, ValueError):
        return None


def _experiment(de: Any) -> Experiment | None:
    if de is None:
        return None
    return Experiment(start=_float_or_none(de.startTime), stop=_float_or_none(de.stopTime),
                      step=_float_or_none(de.stepSize),
                      tolerance=_float_or_none(de.tolerance))


def _unit_table(md: Any) -> dict[str, str]:
    """Map each unit of ``<UnitDefinitions>`` to its expression in SI base units."""
    table = {}
    for unit in md.unitDefinitions:
        if unit.name and unit.baseUnit is not None:
            table[unit.name] = _base_unit_text(unit.baseUnit)
    return table


def _base_unit_text(base: Any) -> str:
    """``kg.m2.s-3.A-1`` for volt; ``0.0174533 rad`` for degree; ``1`` if dimensionless."""
    terms = []
    for symbol in _BASE_UNITS:
        exponent = int(getattr(base, symbol) or 0)
        if exponent:
            terms.append(symbol if exponent == 1 else f"{symbol}{exponent}")
    text = ".".join(terms) or "1"
    factor = float(base.factor if base.factor is not None else 1.0)
    offset = float(base.offset if base.offset is not None else 0.0)
    if factor != 1.0:
        text = f"{factor:.6g} {text}"
    if offset != 0.0:
        text = f"{text} {'+' if offset > 0 else '-'} {abs(offset):.6g}"
    return text


def _text_or_none(value: Any) -> str | None:
    return None if value is None else str(value)


def _variable_row(v: Any, units: Mapping[str, str]) -> VariableRow:
    declared = v.declaredType
    unit = v.unit or (declared.unit if declared is not None else None)

    def attribute(name: str) -> str | None:
        value = getattr(v, name)
        if value is None and declared is not None:
            value = getattr(declared, name, None)
        return _text_or_none(value)

    return VariableRow(
        name=v.name, value_reference=int(v.valueReference), causality=str(v.causality),
        variability=str(v.variability), type=str(v.type), initial=_text_or_none(v.initial),
        unit=unit, base_unit=units.get(unit) if unit else None,
        display_unit=v.displayUnit or (declared.displayUnit if declared is not None else None),
        declared_type=declared.name if declared is not None else None,
        start=_text_or_none(v.start), min=attribute("min"), max=attribute("max"),
        description=v.description or None)


# -- contract checks ------------------------------------------------------------------------

def _archive_findings(names: Iterable[str]) -> list[str]:
    """Entries that would escape the extraction directory (``twodof run`` refuses them)."""
    return [f"archive entry {name!r} would escape the extraction directory"
            for name in names if escapes_extraction(name)]


def _contract_findings(md: Any, variables: tuple[VariableRow, ...]) -> list[str]:
    """Run the FMU contract's checks (docs/fmus.md) the model description allows; a line each."""
    findings = []
    if md.fmiVersion not in ("2.0", "3.0"):
        findings.append(f"FMI version is {md.fmiVersion}, neither 2.0 nor 3.0")
    if md.coSimulation is None:
        findings.append("no co-simulation interface (Model Exchange only)")
    elif md.coSimulation.needsExecutionTool:
        findings.append('needsExecutionTool="true" (PyFMI refuses such FMUs)')
    outputs = {id(u.variable): u for u in md.outputs}
    for v, row in zip(md.modelVariables, variables, strict=True):
        findings += _variable_findings(row)
        if row.causality == "output":
            findings += _dependency_findings(row, outputs.get(id(v)))
    return findings


def _variable_findings(row: VariableRow) -> list[str]:
    who = f"{row.name} ({row.causality})"
    findings = []
    if row.type in _REAL_TYPES and not row.unit:
        findings.append(f"{who}: {row.type} variable without a unit")
    if not row.description:
        findings.append(f"{who}: no description")
    if row.causality == "output":
        if row.start is None:
            findings.append(f"{who}: output without a start value")
        if row.initial != "exact":
            findings.append(f'{who}: initial="{row.initial}", not "exact"')
    if row.causality in ("parameter", "structuralParameter"):
        findings += _range_findings(row, who)
    return findings


def _dependency_findings(row: VariableRow, unknown: Any) -> list[str]:
    """Check that an output is listed in ``<ModelStructure><Outputs>`` with ``dependencies``.

    fmpy gives ``dependencies=None`` when the attribute is absent (which means "depends on
    everything") and a list, possibly empty, when it is declared.
    """
    who = f"{row.name} ({row.causality})"
    if unknown is None:
        return [f"{who}: not listed in ModelStructure/Outputs"]
    if unknown.dependencies is None:
        return [f"{who}: dependencies not declared in ModelStructure/Outputs"]
    return []


def _range_findings(row: VariableRow, who: str) -> list[str]:
    if row.type in _UNORDERED:
        return []
    start = _float_or_none(row.start)
    low, high = _float_or_none(row.min), _float_or_none(row.max)
    if start is None or math.isnan(start):
        return []
    if (low is not None and start < low) or (high is not None and start > high):
        return [f"{who}: start {row.start} outside its range {_range_text(row)}"]
    return []


# -- formatting -----------------------------------------------------------------------------

def format_report(report: FMUReport) -> str:
    """Render ``report`` as the text ``twodof info`` prints.

    A header block (file, FMI version, model, identifier, GUID, tool, twodof version,
    platforms, experiment, capabilities as yes/no), the variables grouped by causality
    (parameter, calculatedParameter, input, output, local, independent), the unit
    definitions the variables use, and ``contract: ok`` or one line per finding. Lines are
    kept to about 110 characters by truncating descriptions.

    Parameters
    ----------
    report : FMUReport
        What :func:`describe_fmu` returned.

    Returns
    -------
    str
        The text, one line per row, without a trailing newline.
    """
    lines = _header_lines(report)
    lines += ["", f"variables ({len(report.variables)})", *_table_lines(report.variables)]
    units = _unit_lines(report.variables)
    if units:
        lines += ["", "units", *units]
    lines += ["", *_finding_lines(report.findings)]
    return "\n".join(lines)


def _field(label: str, value: str) -> str:
    return f"{label:<14}{value}"


def _header_lines(report: FMUReport) -> list[str]:
    info = report.build_info
    if info is None:
        built = [f"{_NONE} (not built by twodof)"]
    else:
        extra = "; ".join(f"{k} {v}" for k, v in info.items() if k != "twodof_version")
        built = textwrap.wrap(f"{info.get('twodof_version', '?')}  ({extra})" if extra
                              else str(info.get("twodof_version", "?")), _WIDTH - 14)
    lines = [
        _field("file", str(report.path)),
        _field("FMI version", report.fmi_version),
        _field("model", report.model_name),
    ]
    if report.description:
        wrapped = textwrap.wrap(report.description, _WIDTH - 14) or [""]
        lines += [_field("description", wrapped[0]), *(_field("", w) for w in wrapped[1:])]
    lines += [
        _field("identifier", report.model_identifier or _NONE),
        _field("GUID", report.guid or _NONE),
        _field("tool", report.generation_tool or _NONE),
        _field("twodof", built[0]),
        *(_field("", w) for w in built[1:]),
        _field("platforms", ", ".join(report.platforms) or _NONE),
        _field("sources", _yes_no(report.has_sources)),
        _field("experiment", _experiment_text(report.default_experiment)),
    ]
    if not report.co_simulation:
        lines.append(_field("co-simulation", "no"))
    else:
        width = max(len(name) for name in report.capabilities)
        lines += [_field("co-simulation" if i == 0 else "", f"{name:<{width}}  {_yes_no(value)}")
                  for i, (name, value) in enumerate(report.capabilities.items())]
    return lines


def _yes_no(value: bool | int) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    return str(value)


def _experiment_text(exp: Experiment | None) -> str:
    if exp is None:
        return _NONE

    def seconds(value: float | None) -> str:
        return _NONE if value is None else f"{value:g} s"

    text = f"start {seconds(exp.start)}, stop {seconds(exp.stop)}, step {seconds(exp.step)}"
    if exp.tolerance is not None:
        text += f", tolerance {exp.tolerance:g}"
    return text


def _range_text(row: VariableRow) -> str:
    """Return the declared range as a person writes it (:func:`twodof.results.ranges.range_text`).

    ``—`` for a Boolean or a String; bounds that are not numbers are shown as written.
    """
    if row.type in _UNORDERED:
        return _NONE
    low, high = _float_or_none(row.min), _float_or_none(row.max)
    if (low is None and row.min is not None) or (high is None and row.max is not None):
        return f"[{_short_number(row.min or '−∞')}, {_short_number(row.max or '∞')}]"
    return range_text(low, high)


def _short_number(text: str, width: int = 12) -> str:
    """Shorten a long numeric literal to 6 significant digits; truncate other long text."""
    if len(text) <= width:
        return text
    number = _float_or_none(text)
    return _truncate(text if number is None else f"{number:.6g}", width)


def _truncate(text: str, width: int) -> str:
    return text if len(text) <= width else text[: max(width - 1, 0)] + "…"


def _causality_key(row: VariableRow) -> int:
    try:
        return _CAUSALITY_ORDER.index(row.causality)
    except ValueError:
        return len(_CAUSALITY_ORDER)


def _table_lines(variables: tuple[VariableRow, ...]) -> list[str]:
    """Lay out the variable table: aligned columns, a blank line between causality groups."""
    if not variables:
        return [f"  {_NONE}"]
    rows = sorted(variables, key=_causality_key)  # stable: model-description order inside
    header = ("name", "causality", "type", "unit", "start", "range", "description")
    cells = [(r.name, r.causality, r.type, r.unit or _NONE,
              _NONE if r.start is None else _short_number(r.start),
              _truncate(_range_text(r), 24)) for r in rows]
    caps = (40, 19, 11, 14, 12, 24)
    widths = [min(cap, max(len(header[i]), *(len(c[i]) for c in cells)))
              for i, cap in enumerate(caps)]
    room = max(_WIDTH - sum(widths) - 2 * len(widths), 20)

    def line(values: tuple[str, ...], description: str) -> str:
        left = "  ".join(f"{v:<{w}}" for v, w in zip(values, widths, strict=True))
        return f"{left}  {_truncate(description, room)}".rstrip()

    lines = [line(header[:-1], header[-1])]
    lines.append(line(tuple("-" * w for w in widths), "-" * min(room, 11)))
    for i, (row, values) in enumerate(zip(rows, cells, strict=True)):
        if i and _causality_key(row) != _causality_key(rows[i - 1]):
            lines.append("")
        lines.append(line(values, row.description or _NONE))
    return lines


def _unit_lines(variables: tuple[VariableRow, ...]) -> list[str]:
    """List ``unit = base units`` for each defined unit the variables use, in first use order."""
    seen: dict[str, str] = {}
    for row in variables:
        if row.unit and row.base_unit is not None and row.unit not in seen:
            seen[row.unit] = row.base_unit
    if not seen:
        return []
    width = max(len(unit) for unit in seen)
    return [f"  {unit:<{width}}  = {base}" for unit, base in seen.items()]


def _finding_lines(findings: tuple[str, ...]) -> list[str]:
    if not findings:
        return ["contract: ok"]
    plural = "s" if len(findings) > 1 else ""
    return [f"contract: {len(findings)} finding{plural}", *(f"  - {f}" for f in findings)]
