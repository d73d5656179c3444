"""Export a scenario case as an SSP 1.0 archive (System Structure and Parameterization).

The archive holds ``SystemStructure.ssd`` and every FMU of the loop under ``resources/``:

* one ``ssd:Component`` per FMU instance, ``source="resources/<FMU file name>"`` (an FMU
  used by several instances is stored once);
* its connectors: every input and output of type Real, Integer, Boolean or String, with
  its unit (the units are defined in ``ssd:Units`` from the FMUs' unit definitions); a
  source's output, which its FMU declares without a unit, gets the unit of the inputs it
  drives unchanged (the reference ``r`` of the QUBE loops: ``rad``), as a run reports it.
  Enumeration variables get no connector (libcosim aborts on Enumeration connectors, and
  the master only connects Real signals);
* its parameter values as an inline SSV parameter set
  (``ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterValues/ssv:ParameterSet``,
  named after the case) — the form that fmpy's SSP reader, libcosim and ecos all read;
  the names are the FMU's own variable names (ports resolved), unprefixed;
* one ``ssd:Connection`` per FMU-to-FMU connection, with an ``ssc:LinearTransformation``
  when the connection has a ``scale`` other than 1 or an ``offset`` other than 0 (SSP's
  ``factor · source + offset`` is the master's ``scale · source + offset``);
* ``ssd:DefaultExperiment`` with the start and stop time, and the base step as the OSP
  annotation ``osp:FixedStepAlgorithm baseStepSize`` (what libcosim reads; SSP 1.0 itself
  has no step size). A component whose period is a multiple n > 1 of the base step gets
  the OSP annotation ``osp:StepSizeHint``;
* the system's OpenModelica annotation ``oms:FixedStepMaster stepSize`` (OMSimulator
  imports a system as a fixed-step co-simulation system only with it).

Sources (our time signals) have no SSP counterpart: each becomes a component of its own
(also one that drives nothing, such as the arm's unshifted reference its metrics read),
the ``SignalSource`` FMU (:mod:`twodof.models.signal_source`, the same shapes as the
master's sources), named like the source, with the source's fields as its parameter set
and its output ``y`` connected to every input the source drives (through the connection's
transformation). An input that nothing drives gets a constant ``SignalSource`` of the value
it runs with, so every input of the archive is connected (fmpy's ``simulate_ssp`` needs
it). The sources run at the base step; up to :data:`~twodof.models.signal_source.MAX_SINES`
sines and :data:`~twodof.models.signal_source.MAX_POINTS` breakpoints fit.

What SSP 1.0 has no place for, twodof says in its own annotation of the SSD
(``ssd:Annotations`` at the end of the document, which other tools ignore as the standard
says; :mod:`twodof.ssp.annotation` writes it and lists its elements): the case's name
and description, the scenario's title, description and ``[plot]``, the case's ``[metrics]``,
``[analysis]``, ``paper``, ``record`` and ``simulation.limits``, each component's ``role``
and ``ports``, and which SignalSource components are the scenario's sources and which hold
an input nothing drives. The importer (:mod:`twodof.ssp.importer`) makes the same case of it
again.

What an SSP cannot say: the master's ``order``. SSP tools step every FMU from the outputs
of the previous exchange (Jacobi: libcosim, ecos and OMSimulator's ``oms-ma``), so an
exported loop runs there exactly as the same loop with ``order = "jacobi"`` runs in the
master, whatever the scenario's order -- a source FMU's output at t_k is then r(t_k), the
master's source value (``tests/test_ssp_export.py``: every shipped case). Multi-rate loops
too: both libcosim and the master make a slow FMU's outputs visible when its step ends (in
Gauss-Seidel order the master publishes a sampled controller's output at once instead, as
its timing contract says, so there an exported multi-rate loop differs from the scenario).

Tools: fmpy 0.3.32 reads and validates the archive (``fmpy.ssp.ssd.read_ssd``), and its
``simulate_ssp`` runs it with its own conventions: it ignores the SSD's parameter bindings
(pass them as its ``parameter_set``), every input is 0 at the first step, and its row
labelled t_k holds the outputs at t_k+1. libcosim (``CosimExecution.from_ssp_file``) and
ecos (``EcosSimulation(ssp_path=…)``, ``init(parameter_set=<case name>)``; it reads no
step-size hint and refuses a negative start time) run it as the master does.
"""

from __future__ import annotations

import dataclasses
import io
import os
import tempfile
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any
from xml.etree import ElementTree as ET

from twodof import __version__
from twodof.cosim.master import Component, Master
from twodof.errors import ConfigError
from twodof.fmu.archive import NEW_FILE_MODE
from twodof.results.safe_files import make_directory
from twodof.scenario.resolve import resolve_scenario
from twodof.ssp.annotation import CASE_ANNOTATION, NAMESPACE, PREFIX, write_annotation
from twodof.ssp.xml_names import real_text

if TYPE_CHECKING:
    from twodof.cosim.fmu import FMUDescription

__all__ = ["NAMESPACES", "SOURCE_FMU", "SSD_NAME", "SspExport", "build_ssd", "export_ssp",
           "source_parameters", "source_spec"]

#: Namespaces of the SSD, by the prefixes the tools expect literally: libcosim parses the
#: SSD with boost property_tree, which matches ``ssd:``, ``ssc:``, ``ssv:`` and ``osp:`` as
#: written, not by namespace URI.
NAMESPACES = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd",
    PREFIX: NAMESPACE,
}
SSD_NAME = "SystemStructure.ssd"
_OSP_ANNOTATION = "com.opensimulationplatform"
_OMS_ANNOTATION = "org.openmodelica"
#: The FMU every source of a scenario becomes (twodof.models.signal_source).
SOURCE_FMU = "SignalSource"
_CONNECTOR_TYPES = ("Real", "Integer", "Boolean", "String")
_BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
_FIXED_DATE = (2020, 1, 1, 0, 0, 0)


@dataclass
class SspExport:
    """What :func:`export_ssp` wrote: the archive and a summary for the command line."""

    path: Path
    case: str
    components: list[str] = field(default_factory=list)
    connections: int = 0
    sources: list[str] = field(default_factory=list)  # SignalSource components
    held_inputs: dict[str, float] = field(default_factory=dict)  # undriven input -> value
    step: float = 0.0
    start_time: float = 0.0
    stop_time: float = 0.0
    order: str | Sequence[str] = "gauss-seidel"
    multirate: bool = False


def _q(prefix: str, tag: str) -> str:
    return f"{{{NAMESPACES[prefix]}}}{tag}"


def _sub(parent: ET.Element, prefix: str, tag: str, **attrib: str) -> ET.Element:
    return ET.SubElement(parent, _q(prefix, tag), attrib)


def _value_element(parent: ET.Element, var_type: str, value: Any) -> None:
    """Write one SSV value (``ssv:Real`` etc.) of an FMU variable of type ``var_type``."""
    if var_type == "Real":
        _sub(parent, "ssv", "Real", value=real_text(value))
    elif var_type in ("Integer", "Enumeration"):  # FMI 2.0 sets enumerations as integers
        _sub(parent, "ssv", "Integer", value=str(int(value)))
    elif var_type == "Boolean":
        _sub(parent, "ssv", "Boolean", value="true" if value else "false")
    else:
        _sub(parent, "ssv", "String", value=str(value))


def _pick_case(scenario: Any, case_name: str | None) -> Any:
    names = [c.name for c in scenario.cases]
    if case_name is None:
        if len(scenario.cases) == 1:
            return scenario.cases[0]
        raise ConfigError(f"the scenario has {len(names)} cases ({', '.join(names)}); "
                          f"choose one (--case NAME)", file=str(scenario.path))
    for case in scenario.cases:
        if case.name == case_name:
            return case
    raise ConfigError(f"no such case (cases: {', '.join(names)})", key="cases",
                      value=case_name, file=str(scenario.path))


def _ports(comp: Component) -> Mapping[str, str]:
    return dict(getattr(comp, "ports", None) or {})


def _split(ref: str) -> tuple[str, str]:
    comp, _, var = ref.partition(".")
    return comp, var


def _transform(conn: Any) -> tuple[float, float]:
    """``(factor, offset)`` of a connection (1, 0 for a master without scale/offset)."""
    scale = getattr(conn, "scale", None)
    offset = getattr(conn, "offset", 0.0)
    return (1.0 if scale is None else float(scale)), float(offset or 0.0)


def _vector_values(source: str, name: str, values: Sequence[float], size: int,
                   shown: str, where: str) -> dict[str, float]:
    if len(values) > size:
        raise ConfigError(f"{len(values)} {name}; the {SOURCE_FMU} FMU an SSP carries holds at "
                          f"most {size}", key=f"{where}sources.{source}.{name}", file=shown)
    return {f"{name}[{i + 1}]": float(v) for i, v in enumerate(values)}


def source_parameters(name: str, source: Any, shown: str = "", where: str = ""
                      ) -> dict[str, Any]:
    """Return the parameters of the ``SignalSource`` FMU that gives the signal of ``source``.

    Parameters
    ----------
    name : str
        The source's name in the scenario (for messages).
    source : twodof.cosim.signals.Source
        A step, s-curve, sines, table or constant source.
    shown, where : str
        The scenario file and case prefix, for messages.

    Raises
    ------
    ConfigError
        More sines or breakpoints than the FMU holds (the limits in the message).
    """
    from twodof.models.signal_source import KINDS, MAX_POINTS, MAX_SINES

    spec = source.to_spec()
    kind = spec.pop("kind")
    values: dict[str, Any] = {"kind": KINDS.index(kind) + 1, "lead": float(spec.pop("lead"))}
    if kind in ("step", "s_curve"):
        values.update({k: float(v) for k, v in spec.items()})
    elif kind == "sines":
        values.update(n_sines=len(spec["amplitudes"]), offset=float(spec["offset"]),
                      time=float(spec["time"]), fade_in=float(spec["fade_in"]))
        for vector in ("amplitudes", "frequencies", "phases"):
            values.update(_vector_values(name, vector, spec[vector], MAX_SINES, shown, where))
    elif kind == "table":
        values.update(n_points=len(spec["times"]), hold=spec["interpolation"] == "hold")
        for vector in ("times", "values"):
            values.update(_vector_values(name, vector, spec[vector], MAX_POINTS, shown, where))
    else:
        values["value"] = float(spec["value"])
    return values


def source_spec(values: Mapping[str, Any]) -> dict[str, Any]:
    """Return the source a ``SignalSource`` FMU's parameter values give, as a spec.

    The inverse of :func:`source_parameters`: the mapping that
    :func:`twodof.cosim.signals.source_from_spec` reads (a scenario's ``[sources.NAME]``).

    Parameters
    ----------
    values : mapping of str to object
        The FMU's parameter values by name (``kind``, ``lead`` [s], ``amplitude``,
        ``amplitudes[1]`` ...): those an SSP binds, over the FMU's start values.

    Returns
    -------
    dict
        ``{"kind": "step", "amplitude": 2.0, ...}``: the fields of the source's kind, the
        first ``n_sines`` sines or ``n_points`` breakpoints.

    Raises
    ------
    KeyError
        A value the kind needs is missing.
    ValueError
        ``kind`` is none of 1 .. 5, or ``n_sines`` / ``n_points`` out of their range.
    """
    from twodof.cosim.signals import SOURCE_KINDS
    from twodof.models.signal_source import KINDS, MAX_POINTS, MAX_SINES

    number = values["kind"]
    if isinstance(number, bool) or number not in range(1, len(KINDS) + 1):
        raise ValueError(f"kind = {number!r} is none of 1 .. {len(KINDS)}")
    kind = KINDS[int(number) - 1]
    spec: dict[str, Any] = {"kind": kind}
    if kind == "sines":
        count = _count(values, "n_sines", MAX_SINES)
        spec.update({vector: [float(values[f"{vector}[{i + 1}]"]) for i in range(count)]
                     for vector in ("amplitudes", "frequencies", "phases")})
    elif kind == "table":
        count = _count(values, "n_points", MAX_POINTS)
        spec.update({vector: [float(values[f"{vector}[{i + 1}]"]) for i in range(count)]
                     for vector in ("times", "values")})
        spec["interpolation"] = "hold" if values["hold"] else "linear"
    fields = [f.name for f in dataclasses.fields(SOURCE_KINDS[kind])]  # type: ignore[arg-type]
    spec.update({name: float(values[name]) for name in fields if name not in spec})
    return spec


def _count(values: Mapping[str, Any], name: str, most: int) -> int:
    """``n_sines`` or ``n_points`` of a SignalSource: an integer in 1 .. ``most``."""
    count = values[name]
    if isinstance(count, bool) or count not in range(1, most + 1):
        raise ValueError(f"{name} = {count!r} is none of 1 .. {most}")
    return int(count)


def _units_differ(master: Master, source: str, output: str, target: str,
                  input_: str) -> str | None:
    """How a connection's two units differ: ``"dimension"``, ``"unit"`` or None (same/none)."""
    from twodof.cosim.unit_conversion import UnitDimensionError, convert_units

    out_desc, in_desc = master.descriptions[source], master.descriptions[target]
    out_unit, in_unit = out_desc.variables[output].unit, in_desc.variables[input_].unit
    if not out_unit or not in_unit or out_unit == in_unit:
        return None
    try:
        known = convert_units(out_desc.units.get(out_unit), in_desc.units.get(in_unit))
    except UnitDimensionError:
        return "dimension"
    return "unit" if known is not None else "dimension"  # undefined units: stated too


def _free_name(name: str, taken: set[str]) -> str:
    """``name``, or ``name_2``, ``name_3`` ... if a component is already called so."""
    candidate, n = name, 1
    while candidate in taken:
        n += 1
        candidate = f"{name}_{n}"
    return candidate


def _source_fmu(scenario: Any) -> Path:
    """Return the SignalSource FMU of the scenario's backend (built when missing)."""
    from twodof.fmu.builder import DEFAULT_BACKEND, ensure_fmu
    from twodof.locations import default_fmu_dir

    fmu_dir = getattr(scenario, "fmu_dir", None) or default_fmu_dir()
    backend = getattr(scenario, "backend", None) or DEFAULT_BACKEND
    try:
        return ensure_fmu(SOURCE_FMU, fmu_dir, backend)
    except OSError as exc:
        raise ConfigError(f"cannot build {SOURCE_FMU}.fmu into {fmu_dir}: "
                          f"{exc.strerror or exc}", file=str(scenario.path)) from None


def _source_units(master: Master, links: Sequence[tuple[str, str, str, str, float, float]],
                  sources: Mapping[str, Any]) -> dict[str, tuple[str, Any]]:
    """Give each SignalSource component the unit of the inputs it drives unchanged.

    The rule of a run's own report (:func:`twodof.quantities.signal_quantities`): a source
    is in the unit of the inputs it drives when every connection from it passes the value
    unchanged and they agree; else (or driving nothing) it has none.

    Returns
    -------
    dict of str to (str, unit definition or None)
        Source component → its unit and the driven FMU's definition of it.
    """
    found: dict[str, set[tuple[str | None, Any]]] = {}
    for src_comp, _, dst_comp, dst_var, factor, offset in links:
        if src_comp not in sources:
            continue
        desc = master.descriptions[dst_comp]
        unit = desc.variables[dst_var].unit if (factor, offset) == (1.0, 0.0) else None
        definitions = {u.name: u for u in desc.model_description.unitDefinitions}
        found.setdefault(src_comp, set()).add((unit, definitions.get(unit or "")))
    units = {}
    for name, candidates in found.items():
        if len({unit for unit, _ in candidates}) == 1:
            unit, definition = next(iter(candidates))
            if unit:
                units[name] = (unit, definition)
    return units


#: One connection of the SSD: source component and connector, target component and
#: connector, and the linear transformation's factor and offset.
_Link = tuple[str, str, str, str, float, float]


@dataclass
class _Wiring:
    """What connects the components of an SSD, the SignalSource components included.

    Attributes
    ----------
    ports : dict of str to mapping of str to str
        Each FMU component's ports: scenario name → the FMU's own variable name.
    sources : dict of str to dict
        SignalSource component → its parameter values (:func:`source_parameters`).
    links : list of _Link
        Every ``ssd:Connection``, in the master's connection order, then the held inputs.
    stated : set of int
        Indices in ``links`` of connections between units of different dimensions.
    converted : set of int
        Indices in ``links`` of connections between different units of one dimension.
    held : list of str
        The SignalSource components that hold an input nothing drives.
    held_inputs : dict of str to float
        That input (``component.variable``) → its value.
    """

    ports: dict[str, Mapping[str, str]]
    sources: dict[str, dict[str, Any]] = field(default_factory=dict)
    links: list[_Link] = field(default_factory=list)
    stated: set[int] = field(default_factory=set)
    converted: set[int] = field(default_factory=set)
    held: list[str] = field(default_factory=list)
    held_inputs: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class _Element:
    """One ``ssd:Component`` to write: an FMU instance of the loop or a SignalSource."""

    name: str
    fmu: Path
    description: FMUDescription
    parameters: Mapping[str, Any]
    stride: int  # period in base steps


def build_ssd(scenario: Any, case_name: str | None = None
              ) -> tuple[bytes, dict[str, Path], SspExport]:
    """Build ``SystemStructure.ssd`` for one case of a scenario.

    The case's loop is checked as a run checks it, its connections and sources wired
    (:func:`_wiring`), and the document written: the components with their connectors,
    parameter sets and step-size hints, the connections, the system's OMSimulator
    annotation, the units, the default experiment and twodof's own annotation.

    Parameters
    ----------
    scenario : twodof.scenario.loading.Scenario
        A loaded scenario, resolved here first (:func:`twodof.scenario.resolve.resolve_scenario`:
        the SSD's FMU files are the ones a run uses).
    case_name : str, optional
        The case; may be omitted when the scenario has one case only.

    Returns
    -------
    ssd : bytes
        The SSD document (UTF-8 XML).
    resources : dict of str to Path
        Archive member (``resources/<name>.fmu``) → FMU file to store there.
    summary : SspExport
        What the SSD contains (``path`` not yet set).

    Raises
    ------
    ConfigError
        For an unknown case, a loop the master rejects, or a source with more sines or
        breakpoints than the SignalSource FMU holds.
    """
    case = _pick_case(scenario, case_name)
    scenario = resolve_scenario(scenario)  # a no-op for one already resolved
    case = _pick_case(scenario, case.name)
    loop = case.loop
    where = "" if case is scenario.base else f"(case {case.name}) "  # as load_scenario says
    master = _checked_master(loop, str(scenario.path), where)
    h, t0 = master.step, float(loop.start_time)
    t1 = t0 + master.n_ticks * h
    wiring = _wiring(master, loop, str(scenario.path), where)
    summary = SspExport(Path(), case.name, [c.name for c in loop.components],
                        connections=len(wiring.links), sources=sorted(wiring.sources),
                        held_inputs=wiring.held_inputs, step=h, start_time=t0,
                        stop_time=t1, order=loop.order,
                        multirate=any(master.strides[c.name] != 1 for c in loop.components))
    source_fmu = _source_fmu(scenario) if wiring.sources else None
    source_units = _source_units(master, wiring.links, wiring.sources)

    root, system = _ssd_root(scenario, case)
    elements = _elements(master, loop, wiring, source_fmu)
    members, resources = _archive_members(elements)
    units: dict[str, Any] = {}
    box = _sub(system, "ssd", "Elements")
    for element, member in zip(elements, members, strict=True):
        _write_component(box, element, member, wiring.ports.get(element.name, {}),
                         source_units.get(element.name, (None, None)), case.name, h, units)
    _write_connections(system, wiring)
    _write_oms_annotation(system, h)
    _write_units(root, units)
    _write_default_experiment(root, t0, t1, h)
    # what SSP 1.0 has no place for: twodof's own annotation, where SSP puts a tool's data
    note = _sub(_sub(root, "ssd", "Annotations"), "ssc", "Annotation", type=CASE_ANNOTATION)
    write_annotation(note, scenario, case, wiring.held)
    return _document(root), resources, summary


def _checked_master(loop: Any, shown: str, where: str) -> Master:
    """Return the loop's master, after every check of a run, without instantiating anything.

    Raises
    ------
    ConfigError
        The loop's error, naming the scenario file ``shown`` and the case prefix ``where``.
    """
    try:
        return Master(loop)
    except ConfigError as exc:
        raise exc.in_file(shown, where) from None


def _wiring(master: Master, loop: Any, shown: str, where: str) -> _Wiring:
    """Wire the case's loop as the SSD connects it.

    Every source becomes a SignalSource component of the same name, stepped at the base
    step: in the tools' parallel (Jacobi) exchange its output at t_k is r(t_k), what the
    master's source gives there. A source that drives nothing is kept too (a metric's
    reference: the arm's unshifted r), and an input nothing drives gets a constant source
    of the value it runs with, so that every input of the SSP is connected (fmpy's
    ``simulate_ssp`` needs it).

    Parameters
    ----------
    master : Master
        The checked master of ``loop`` (its connections carry the unit conversions).
    loop : twodof.cosim.master.Loop
        The case's loop.
    shown, where : str
        The scenario file and case prefix, for messages.

    Raises
    ------
    ConfigError
        A source with more sines or breakpoints than the SignalSource FMU holds.
    """
    wiring = _Wiring({c.name: _ports(c) for c in loop.components})
    driven = _link_connections(master, loop, wiring, shown, where)
    for name, source in loop.sources.items():
        if name not in wiring.sources:
            wiring.sources[name] = source_parameters(name, source, shown, where)
    _hold_undriven_inputs(master, loop, wiring, driven)
    return wiring


def _link_connections(master: Master, loop: Any, wiring: _Wiring, shown: str, where: str
                      ) -> set[tuple[str, str]]:
    """Add a link per connection of the master (unit conversions applied) to ``wiring``.

    Returns
    -------
    set of (str, str)
        The inputs the connections drive: (component, the FMU's variable name).
    """
    driven: set[tuple[str, str]] = set()
    for conn in master.connections:
        comp, port = _split(conn.target)
        var = wiring.ports[comp].get(port, port)
        driven.add((comp, var))
        factor, offset = _transform(conn)
        if conn.source in loop.sources:
            if conn.source not in wiring.sources:
                wiring.sources[conn.source] = source_parameters(
                    conn.source, loop.sources[conn.source], shown, where)
            wiring.links.append((conn.source, "y", comp, var, factor, offset))
        else:
            src_comp, src_port = _split(conn.source)
            src_var = wiring.ports[src_comp].get(src_port, src_port)
            differ = _units_differ(master, src_comp, src_var, comp, var)
            if differ is not None:
                (wiring.stated if differ == "dimension" else wiring.converted).add(
                    len(wiring.links))
            wiring.links.append((src_comp, src_var, comp, var, factor, offset))
    return driven


def _hold_undriven_inputs(master: Master, loop: Any, wiring: _Wiring,
                          driven: set[tuple[str, str]]) -> None:
    """Give each Real input nothing drives a constant SignalSource of the value it runs with.

    The source is named ``<component>_<input>`` (numbered if that name is taken).
    """
    for comp in loop.components:
        runs_with = master.parameter_values(comp.name)
        for info in master.descriptions[comp.name].variables.values():
            if info.causality != "input" or info.type != "Real" or \
                    (comp.name, info.name) in driven:
                continue
            name = _free_name(f"{comp.name}_{info.name}", {*wiring.sources, *wiring.ports})
            value = float(runs_with.get(info.name, info.start or 0.0))
            wiring.sources[name] = {"kind": 5, "value": value}
            wiring.links.append((name, "y", comp.name, info.name, 1.0, 0.0))
            wiring.held_inputs[f"{comp.name}.{info.name}"] = value
            wiring.held.append(name)


def _ssd_root(scenario: Any, case: Any) -> tuple[ET.Element, ET.Element]:
    """Start the document: the ``ssd:SystemStructureDescription`` and its ``ssd:System``.

    The system is named after the case and described by the case's description, else
    the scenario's title (whitespace collapsed to single spaces).
    """
    for prefix, uri in NAMESPACES.items():
        ET.register_namespace(prefix, uri)
    root = ET.Element(_q("ssd", "SystemStructureDescription"), {
        "version": "1.0", "name": scenario.name,
        "generationTool": f"twodof {__version__}"})
    title = case.description.strip() or scenario.title
    system = _sub(root, "ssd", "System", name=case.name)
    if title:
        system.set("description", " ".join(title.split()))
    return root, system


def _elements(master: Master, loop: Any, wiring: _Wiring, source_fmu: Path | None
              ) -> list[_Element]:
    """Return the components to write: the loop's FMU instances, then the SignalSources."""
    from twodof.cosim.fmu import FMUDescription

    elements = [_Element(c.name, c.file, master.descriptions[c.name], c.parameters,
                         master.strides[c.name]) for c in loop.components]
    if source_fmu is not None:
        source_desc = FMUDescription(source_fmu)
        elements += [_Element(name, source_fmu, source_desc, values, 1)
                     for name, values in wiring.sources.items()]
    return elements


def _archive_members(elements: Sequence[_Element]) -> tuple[list[str], dict[str, Path]]:
    """Name each component's FMU in the archive: ``resources/<FMU file name>``.

    An FMU file used by several components is stored once; another FMU file of the same
    name is stored as ``resources/<stem>_<component>.fmu``.

    Returns
    -------
    members : list of str
        The archive member of each element's FMU, in the order of ``elements``.
    resources : dict of str to Path
        Archive member → the FMU file stored there.
    """
    members: dict[Path, str] = {}
    resources: dict[str, Path] = {}
    for element in elements:
        fmu = element.fmu.resolve()
        if fmu not in members:
            member = f"resources/{fmu.name}"
            if member in resources:
                member = f"resources/{fmu.stem}_{element.name}.fmu"
            members[fmu] = member
            resources[member] = fmu
    return [members[element.fmu.resolve()] for element in elements], resources


def _write_component(elements: ET.Element, element: _Element, member: str,
                     ports: Mapping[str, str], source_unit: tuple[str | None, Any],
                     case_name: str, h: float, units: dict[str, Any]) -> None:
    """Write one ``ssd:Component``: its connectors, parameter set and step-size hint.

    Parameters
    ----------
    elements : Element
        The system's ``ssd:Elements``.
    element : _Element
        The component.
    member : str
        The archive member of its FMU.
    ports : mapping of str to str
        Its ports: scenario name → the FMU's variable name.
    source_unit : (str or None, unit definition or None)
        The unit of a SignalSource's output (:func:`_source_units`), else ``(None, None)``.
    case_name : str
        The name of its parameter set.
    h : float
        [s] The base step.
    units : dict of str to unit definition
        The units the connectors use, completed here for ``ssd:Units``.
    """
    component = _sub(elements, "ssd", "Component", name=element.name, source=member,
                     type="application/x-fmu-sharedlibrary", implementation="CoSimulation")
    _write_connectors(component, element.description, source_unit, units)
    values = {ports.get(name, name): value for name, value in element.parameters.items()}
    if values:
        _write_parameter_set(component, element.description, values, case_name)
    if element.stride != 1:
        note = _sub(_sub(component, "ssd", "Annotations"), "ssc", "Annotation",
                    type=_OSP_ANNOTATION)
        _sub(note, "osp", "StepSizeHint", value=real_text(element.stride * h))


def _write_connectors(component: ET.Element, desc: FMUDescription,
                      source_unit: tuple[str | None, Any], units: dict[str, Any]) -> None:
    """Write a component's ``ssd:Connectors``: its inputs and outputs, with their units.

    SSP states a connector's unit where the FMU declares none: a source's output is in the
    unit of what it drives (``source_unit``; rad for the reference r). Each unit used is
    added to ``units`` with the FMU's definition of it.
    """
    md_units = {u.name: u for u in desc.model_description.unitDefinitions}
    connectors = [v for v in desc.variables.values()
                  if v.causality in ("input", "output") and v.type in _CONNECTOR_TYPES]
    if not connectors:
        return
    box = _sub(component, "ssd", "Connectors")
    for info in connectors:
        connector = _sub(box, "ssd", "Connector", name=info.name, kind=info.causality)
        typed = _sub(connector, "ssc", info.type)
        declared, definition = (info.unit, md_units.get(info.unit or "")) \
            if info.unit else source_unit
        if info.type == "Real" and declared:
            typed.set("unit", declared)
            if definition is not None:
                units.setdefault(declared, definition)


def _write_parameter_set(component: ET.Element, desc: FMUDescription,
                         values: Mapping[str, Any], case_name: str) -> None:
    """Write a component's parameter values as an inline SSV set named after the case."""
    binding = _sub(_sub(component, "ssd", "ParameterBindings"), "ssd", "ParameterBinding")
    pset = _sub(_sub(binding, "ssd", "ParameterValues"), "ssv", "ParameterSet",
                version="1.0", name=case_name)
    listed = _sub(pset, "ssv", "Parameters")
    for name, value in values.items():
        _value_element(_sub(listed, "ssv", "Parameter", name=name),
                       desc.variables[name].type, value)


def _write_connections(system: ET.Element, wiring: _Wiring) -> None:
    """Write ``ssd:Connections``, each with its ``ssc:LinearTransformation`` if it has one.

    A conversion between different dimensions (V -> N) is stated even as factor 1: without
    it the two units do not connect. Between units of one dimension (deg -> rad) the
    transformation is the master's whole conversion, so the tool's own is suppressed:
    right for the tools that convert units and for those that do not (libcosim, ecos).
    """
    if not wiring.links:
        return
    box = _sub(system, "ssd", "Connections")
    for i, (src_comp, src_var, dst_comp, dst_var, factor, offset) in enumerate(wiring.links):
        link = _sub(box, "ssd", "Connection", startElement=src_comp,
                    startConnector=src_var, endElement=dst_comp, endConnector=dst_var)
        if i in wiring.converted:
            link.set("suppressUnitConversion", "true")
        if factor != 1.0 or offset != 0.0 or i in wiring.stated or i in wiring.converted:
            _sub(link, "ssc", "LinearTransformation", factor=real_text(factor),
                 offset=real_text(offset))


def _write_oms_annotation(system: ET.Element, h: float) -> None:
    """Write the system's ``oms:FixedStepMaster`` annotation with the base step ``h`` [s].

    OMSimulator imports a system as a fixed-step co-simulation system only with its own
    annotation (else: "[NewSystem] internal error"); it steps in parallel, like libcosim.
    """
    note = _sub(_sub(system, "ssd", "Annotations"), "ssc", "Annotation", type=_OMS_ANNOTATION)
    _sub(_sub(_sub(note, "oms", "Annotations"), "oms", "SimulationInformation"), "oms",
         "FixedStepMaster", description="oms-ma", stepSize=real_text(h))


def _write_units(root: ET.Element, units: Mapping[str, Any]) -> None:
    """Write ``ssd:Units``: each unit by name, with its SI base-unit exponents, factor, offset."""
    if not units:
        return
    box = _sub(root, "ssd", "Units")
    for name in sorted(units):
        base = units[name].baseUnit
        unit = _sub(box, "ssc", "Unit", name=name)
        attrib = {k: str(int(getattr(base, k))) for k in _BASE_UNITS if getattr(base, k)}
        if base.factor != 1.0:
            attrib["factor"] = real_text(base.factor)
        if base.offset != 0.0:
            attrib["offset"] = real_text(base.offset)
        _sub(unit, "ssc", "BaseUnit", **attrib)


def _write_default_experiment(root: ET.Element, t0: float, t1: float, h: float) -> None:
    """Write ``ssd:DefaultExperiment``: ``t0`` to ``t1`` [s], OSP's base step ``h`` [s]."""
    experiment = _sub(root, "ssd", "DefaultExperiment", startTime=real_text(t0),
                      stopTime=real_text(t1))
    note = _sub(_sub(experiment, "ssd", "Annotations"), "ssc", "Annotation",
                type=_OSP_ANNOTATION)
    _sub(_sub(note, "osp", "Algorithm"), "osp", "FixedStepAlgorithm",
         baseStepSize=real_text(h))


def _document(root: ET.Element) -> bytes:
    """Return the document as indented UTF-8 XML with its declaration and a final newline."""
    ET.indent(root)
    buffer = io.BytesIO()
    ET.ElementTree(root).write(buffer, encoding="UTF-8", xml_declaration=True)
    return buffer.getvalue() + b"\n"


def export_ssp(scenario: Any, case_name: str | None, path: Path | str) -> SspExport:
    """Write one case of a scenario as an SSP 1.0 archive.

    Parameters
    ----------
    scenario : twodof.scenario.loading.Scenario
        A loaded scenario (resolved by :func:`build_ssd`).
    case_name : str or None
        The case to export; ``None`` when the scenario has a single case.
    path : Path or str
        The archive to write; must end in ``.ssp`` (libcosim and ecos tell an archive from
        an SSP directory by that suffix). Written atomically, reproducibly (sorted members,
        fixed timestamps).

    Returns
    -------
    SspExport
        The archive's path and a summary of its content.

    Raises
    ------
    ConfigError
        One line naming the file, key and value: an unknown case, a loop the master
        rejects, a source too long for the SignalSource FMU, a bad or unwritable path.
    """
    path = Path(path)
    if path.suffix != ".ssp":
        raise ConfigError("an SSP archive must end in .ssp", file=str(path))
    if path.is_dir():
        raise ConfigError("is a directory; give the archive's file name (NAME.ssp)",
                          file=str(path))
    ssd, resources, summary = build_ssd(scenario, case_name)
    summary.path = path
    make_directory(path.parent, what="the archive's directory")
    try:
        handle, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
        os.close(handle)
        try:
            with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as archive:
                entries = [(SSD_NAME, ssd)] + [(m, resources[m].read_bytes())
                                               for m in sorted(resources)]
                for member, data in entries:
                    info = zipfile.ZipInfo(member, _FIXED_DATE)
                    info.compress_type = zipfile.ZIP_DEFLATED
                    info.external_attr = 0o644 << 16
                    archive.writestr(info, data)
            Path(tmp).chmod(NEW_FILE_MODE)  # mkstemp's 0600 is not what the user's umask gives
            Path(tmp).replace(path)
        finally:
            Path(tmp).unlink(missing_ok=True)
    except OSError as exc:
        raise ConfigError(f"cannot write: {exc.strerror or exc}", file=str(path)) from None
    return summary
