"""twodof's SSP annotation: what an exported case keeps beyond its loop, written and read back.

SSP 1.0 has no place for a scenario's case, metrics or figure, so the export
(:mod:`twodof.ssp`) writes them into twodof's own annotation of the SSD, and the import
(:mod:`twodof.ssp_import`) makes the same case of it again. The annotation is the
``ssd:Annotations/ssc:Annotation`` of type :data:`CASE_ANNOTATION` at the end of the
document, as SSP 1.0 places a tool's own data (other tools ignore it), and holds one
``twodof:Scenario`` element (namespace :data:`NAMESPACE`, ``version``
:data:`CASE_ANNOTATION_VERSION`):

* ``twodof:Scenario title description``: the scenario's title and description, and
  ``twodof:Plot``: the ``[plot]`` keys as attributes, ``twodof:Signal name`` for each of
  its ``components`` and ``twodof:Unit signal unit`` for each of its ``units``;
* ``twodof:Case name description``: the case, with each component's role and ports
  (``twodof:Component name role``, ``twodof:Port name variable``), the SignalSource
  components that are the scenario's sources (``twodof:Source name``) and those that hold
  an input nothing drives (``twodof:Held name``), ``twodof:Record signal``,
  ``twodof:Limit signal bound`` (``simulation.limits``), ``twodof:Metrics`` (the
  ``[metrics]`` keys as attributes, ``frequencies`` a list of numbers),
  ``twodof:Analysis kind`` and ``twodof:Paper metric value``.

Every element and attribute name is defined once here, in the schema that the writer
(:func:`write_annotation`) follows.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any
from xml.etree import ElementTree as ET

from twodof import scenario_keys
from twodof.scenario_keys import Section
from twodof.ssp_xml import real_text

__all__ = ["CASE_ANNOTATION", "CASE_ANNOTATION_VERSION", "NAMESPACE", "PREFIX",
           "write_annotation"]

#: ``type`` of twodof's own ``ssc:Annotation`` of the SSD: what the case says beyond the
#: loop (its name, metrics, figure, roles, ports, sources), which SSP 1.0 has no place for
CASE_ANNOTATION = "org.twodof.scenario"
#: ``version`` of its ``twodof:Scenario`` element (a reader refuses a version it does not know)
CASE_ANNOTATION_VERSION = "1"
#: the namespace of the annotation's elements, and the prefix they are written with
NAMESPACE = "urn:twodof:ssp:scenario"
PREFIX = "twodof"

# -- the schema: every name of the annotation, written and read by these -------------------

#: the TOML types of scenario keys (twodof.scenario_keys) that an attribute can hold
_ATTRIBUTE_TYPES = ("string", "float", "boolean", "array of floats")


class _Attr:
    """The names of the annotation's attributes (which have no namespace)."""

    VERSION = "version"
    TITLE = "title"
    DESCRIPTION = "description"
    NAME = "name"
    ROLE = "role"
    VARIABLE = "variable"
    SIGNAL = "signal"
    BOUND = "bound"
    KIND = "kind"
    METRIC = "metric"
    VALUE = "value"
    UNIT = "unit"


@dataclass(frozen=True)
class _Element:
    """One element of the annotation: its name and its attributes, in the order written."""

    name: str  # in NAMESPACE
    attributes: tuple[str, ...] = ()
    counted: bool = False  # without a name attribute: messages count it (twodof:Limit[2])

    @property
    def tag(self) -> str:
        """The element as the reader and its messages name it (``twodof:Case``)."""
        return f"{PREFIX}:{self.name}"

    @property
    def qualified(self) -> str:
        """The element's ElementTree tag (``{urn:twodof:ssp:scenario}Case``)."""
        return f"{{{NAMESPACE}}}{self.name}"


def _table_keys(section: Section, first: Sequence[str]) -> tuple[str, ...]:
    """Return the keys of a scenario table that its element holds as attributes.

    Every key of ``section`` of a type an attribute holds (the others are child elements),
    in the order written: ``first`` (the order of version 1's writer), then the others in
    the section's order.
    """
    names = [k.name for k in section.keys if k.type in _ATTRIBUTE_TYPES]
    if not set(first) <= set(names):
        raise AssertionError(f"{section.title} has no key {sorted(set(first) - set(names))}")
    return (*first, *(name for name in names if name not in first))


_SCENARIO = _Element("Scenario", (_Attr.VERSION, _Attr.TITLE, _Attr.DESCRIPTION))
_PLOT = _Element("Plot", _table_keys(scenario_keys.PLOT, ("error",)))
_PLOT_SIGNAL = _Element("Signal", (_Attr.NAME,))
_PLOT_UNIT = _Element("Unit", (_Attr.SIGNAL, _Attr.UNIT), counted=True)
_CASE = _Element("Case", (_Attr.NAME, _Attr.DESCRIPTION))
_COMPONENT = _Element("Component", (_Attr.NAME, _Attr.ROLE))
_PORT = _Element("Port", (_Attr.NAME, _Attr.VARIABLE))
_SOURCE = _Element("Source", (_Attr.NAME,))
_HELD = _Element("Held", (_Attr.NAME,))
_RECORD = _Element("Record", (_Attr.SIGNAL,), counted=True)
_LIMIT = _Element("Limit", (_Attr.SIGNAL, _Attr.BOUND), counted=True)
_METRICS = _Element("Metrics", _table_keys(scenario_keys.METRICS, (
    "kind", "reference", "output", "band", "start")))
_ANALYSIS = _Element("Analysis", (_Attr.KIND,))
_PAPER = _Element("Paper", (_Attr.METRIC, _Attr.VALUE), counted=True)


def _attribute_text(kind: str, value: Any) -> str:
    """Write a scenario key's value of TOML type ``kind`` as an attribute's text."""
    if kind == "float":
        return real_text(value)
    if kind == "boolean":
        return "true" if value else "false"
    if kind == "array of floats":
        return " ".join(real_text(v) for v in value)
    return str(value)


# -- writing --------------------------------------------------------------------------------

def _write(parent: ET.Element, element: _Element,
           attributes: Mapping[str, str] | None = None) -> ET.Element:
    """Append ``element`` to ``parent`` with ``attributes``, which its schema must name."""
    attrib = dict(attributes or {})
    if not set(attrib) <= set(element.attributes):
        raise AssertionError(f"{element.tag} has no attribute "
                             f"{sorted(set(attrib) - set(element.attributes))}")
    return ET.SubElement(parent, element.qualified, attrib)


def _table_element(parent: ET.Element, element: _Element, section: Section,
                   spec: Any) -> ET.Element:
    """Append ``element`` with the keys of a scenario table as its attributes.

    A key that is not set (``None``, an empty list) is left out.
    """
    attrib = {}
    for name in element.attributes:
        value = getattr(spec, name)
        if value is None or (isinstance(value, tuple | list) and not value):
            continue
        attrib[name] = _attribute_text(section.key(name).type, value)
    return _write(parent, element, attrib)


def write_annotation(annotation: ET.Element, scenario: Any, case: Any,
                     held: Sequence[str]) -> None:
    """Write what a case says beyond its loop into twodof's annotation of the SSD.

    Parameters
    ----------
    annotation : xml.etree.ElementTree.Element
        The SSD's ``ssc:Annotation`` of type :data:`CASE_ANNOTATION`; it gets the
        ``twodof:Scenario`` element (see the module's description).
    scenario : twodof.scenario.Scenario
        The scenario: its title, description and ``[plot]``.
    case : twodof.scenario.Case
        The exported case: its name, description, components' roles and ports, sources,
        record, limits, metrics, analysis and paper values.
    held : sequence of str
        The SignalSource components that hold an input nothing drives.
    """
    told = {key: getattr(scenario, key) for key in (_Attr.TITLE, _Attr.DESCRIPTION)
            if getattr(scenario, key)}
    top = _write(annotation, _SCENARIO, {_Attr.VERSION: CASE_ANNOTATION_VERSION, **told})
    told = {_Attr.DESCRIPTION: case.description} if case.description else {}
    element = _write(top, _CASE, {_Attr.NAME: case.name, **told})
    loop = case.loop
    for comp in loop.components:
        item = _write(element, _COMPONENT, {_Attr.NAME: comp.name, _Attr.ROLE: comp.role})
        for port, variable in (comp.ports or {}).items():
            _write(item, _PORT, {_Attr.NAME: port, _Attr.VARIABLE: variable})
    for name in loop.sources:
        _write(element, _SOURCE, {_Attr.NAME: name})
    for name in held:
        _write(element, _HELD, {_Attr.NAME: name})
    for signal in loop.record:
        _write(element, _RECORD, {_Attr.SIGNAL: signal})
    for signal, bound in loop.limits.items():
        _write(element, _LIMIT, {_Attr.SIGNAL: signal, _Attr.BOUND: real_text(bound)})
    if case.metrics is not None:
        _table_element(element, _METRICS, scenario_keys.METRICS, case.metrics)
    if case.analysis is not None:
        _write(element, _ANALYSIS, {_Attr.KIND: case.analysis})
    for metric, value in case.paper.items():
        _write(element, _PAPER, {_Attr.METRIC: metric, _Attr.VALUE: real_text(value)})
    plot = _table_element(top, _PLOT, scenario_keys.PLOT, scenario.plot)
    for signal in scenario.plot.components:
        _write(plot, _PLOT_SIGNAL, {_Attr.NAME: signal})
    for signal, unit in scenario.plot.units.items():
        _write(plot, _PLOT_UNIT, {_Attr.SIGNAL: signal, _Attr.UNIT: unit})
