"""twodof's SSP annotation: what an exported case keeps beyond its loop, written and read back.

SSP 1.0 has no place for a scenario's case, metrics or figure, so the export
(:mod:`twodof.ssp.export`) writes them into twodof's own annotation of the SSD, and the import
(:mod:`twodof.ssp.importer`) makes the same case of it again. The annotation is the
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

Every element and attribute name is defined once here, in the schema that both the writer
(:func:`write_annotation`) and the reader (:func:`read_annotations`) follow. The reader
checks the form as it reads (known elements and attributes, numbers, booleans, one value
per key); what the values mean is checked by the scenario loader, which reports the
attribute a value came from (:class:`Note` keeps every value's place).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any
from xml.etree import ElementTree as ET

from twodof.scenario import keys as scenario_keys
from twodof.scenario.keys import Section
from twodof.ssp.xml_names import (
    SSP_VOCABULARY,
    At,
    attributes,
    boolean,
    double,
    real_text,
    required,
)

__all__ = ["CASE_ANNOTATION", "CASE_ANNOTATION_VERSION", "NAMESPACE", "PREFIX", "VOCABULARY",
           "Note", "read_annotations", "write_annotation"]

#: ``type`` of twodof's own ``ssc:Annotation`` of the SSD: what the case says beyond the
#: loop (its name, metrics, figure, roles, ports, sources), which SSP 1.0 has no place for
CASE_ANNOTATION = "org.twodof.scenario"
#: ``version`` of its ``twodof:Scenario`` element (a reader refuses a version it does not know)
CASE_ANNOTATION_VERSION = "1"
#: the namespace of the annotation's elements, and the prefix they are written with
NAMESPACE = "urn:twodof:ssp:scenario"
PREFIX = "twodof"

# -- the schema: every name of the annotation, written and read by these -------------------

#: the TOML types of scenario keys (twodof.scenario.keys) that an attribute can hold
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
    table: Section | None = None  # the scenario table whose keys are its attributes

    @property
    def tag(self) -> str:
        """The element as the reader and its messages name it (``twodof:Case``)."""
        return f"{PREFIX}:{self.name}"

    @property
    def qualified(self) -> str:
        """The element's ElementTree tag (``{urn:twodof:ssp:scenario}Case``)."""
        return f"{{{NAMESPACE}}}{self.name}"


def _table(name: str, section: Section, first: Sequence[str]) -> _Element:
    """Return the element of a scenario table, which holds the table's keys as attributes.

    Every key of ``section`` of a type an attribute holds (the others are child elements),
    in the order written: ``first`` (the order of version 1's writer), then the others in
    the section's order.
    """
    names = [k.name for k in section.keys if k.type in _ATTRIBUTE_TYPES]
    if not set(first) <= set(names):
        raise AssertionError(f"{section.title} has no key {sorted(set(first) - set(names))}")
    return _Element(name, (*first, *(k for k in names if k not in first)), table=section)


_SCENARIO = _Element("Scenario", (_Attr.VERSION, _Attr.TITLE, _Attr.DESCRIPTION))
_PLOT = _table("Plot", scenario_keys.PLOT, ("error",))
_PLOT_SIGNAL = _Element("Signal", (_Attr.NAME,))
_PLOT_UNIT = _Element("Unit", (_Attr.SIGNAL, _Attr.UNIT), counted=True)
_CASE = _Element("Case", (_Attr.NAME, _Attr.DESCRIPTION))
_COMPONENT = _Element("Component", (_Attr.NAME, _Attr.ROLE))
_PORT = _Element("Port", (_Attr.NAME, _Attr.VARIABLE))
_SOURCE = _Element("Source", (_Attr.NAME,))
_HELD = _Element("Held", (_Attr.NAME,))
_RECORD = _Element("Record", (_Attr.SIGNAL,), counted=True)
_LIMIT = _Element("Limit", (_Attr.SIGNAL, _Attr.BOUND), counted=True)
_METRICS = _table("Metrics", scenario_keys.METRICS, ("kind", "reference", "output", "band",
                                                    "start"))
_ANALYSIS = _Element("Analysis", (_Attr.KIND,))
_PAPER = _Element("Paper", (_Attr.METRIC, _Attr.VALUE), counted=True)
_ELEMENTS = (_SCENARIO, _PLOT, _PLOT_SIGNAL, _PLOT_UNIT, _CASE, _COMPONENT, _PORT, _SOURCE,
             _HELD, _RECORD, _LIMIT, _METRICS, _ANALYSIS, _PAPER)

#: How the import names an SSD's elements in its checks and messages: SSP's namespaces and
#: the annotation's (``twodof:Case``, ``twodof:Limit[2]``)
VOCABULARY = SSP_VOCABULARY.with_namespace(NAMESPACE, PREFIX,
                                           tuple(e.tag for e in _ELEMENTS if e.counted))


def _attribute_text(kind: str, value: Any) -> str:
    """Write a scenario key's value of TOML type ``kind`` as an attribute's text."""
    if kind == "float":
        return real_text(value)
    if kind == "boolean":
        return "true" if value else "false"
    if kind == "array of floats":
        return " ".join(real_text(v) for v in value)
    return str(value)


def _attribute_value(kind: str, text: str, at: At, name: str) -> Any:
    """Read attribute ``name`` as a scenario key's value of TOML type ``kind``."""
    if kind == "float":
        return double(text, at, name)
    if kind == "boolean":
        return boolean(text, at, name)
    if kind == "array of floats":
        return [double(part, at, name) for part in text.split()]
    return text


# -- writing --------------------------------------------------------------------------------

def _write(parent: ET.Element, element: _Element,
           attributes: Mapping[str, str] | None = None) -> ET.Element:
    """Append ``element`` to ``parent`` with ``attributes``, which its schema must name."""
    attrib = dict(attributes or {})
    if not set(attrib) <= set(element.attributes):
        raise AssertionError(f"{element.tag} has no attribute "
                             f"{sorted(set(attrib) - set(element.attributes))}")
    return ET.SubElement(parent, element.qualified, attrib)


def _table_element(parent: ET.Element, element: _Element, spec: Any) -> ET.Element:
    """Append the element of a scenario table with the table's keys as its attributes.

    A key that is not set (``None``, an empty list) is left out.
    """
    assert element.table is not None
    attrib = {}
    for name in element.attributes:
        value = getattr(spec, name)
        if value is None or (isinstance(value, tuple | list) and not value):
            continue
        attrib[name] = _attribute_text(element.table.key(name).type, value)
    return _write(parent, element, attrib)


def write_annotation(annotation: ET.Element, scenario: Any, case: Any,
                     held: Sequence[str]) -> None:
    """Write what a case says beyond its loop into twodof's annotation of the SSD.

    Parameters
    ----------
    annotation : xml.etree.ElementTree.Element
        The SSD's ``ssc:Annotation`` of type :data:`CASE_ANNOTATION`; it gets the
        ``twodof:Scenario`` element (see the module's description).
    scenario : twodof.scenario.loading.Scenario
        The scenario: its title, description and ``[plot]``.
    case : twodof.scenario.loading.Case
        The exported case: its name, description, components' roles and ports, sources,
        record, limits, metrics, analysis and paper values.
    held : sequence of str
        The SignalSource components that hold an input nothing drives.
    """
    told = {key: getattr(scenario, key) for key in (_Attr.TITLE, _Attr.DESCRIPTION)
            if getattr(scenario, key)}
    top = _write(annotation, _SCENARIO, {_Attr.VERSION: CASE_ANNOTATION_VERSION, **told})
    described = {_Attr.DESCRIPTION: case.description} if case.description else {}
    element = _write(top, _CASE, {_Attr.NAME: case.name, **described})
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
        _table_element(element, _METRICS, case.metrics)
    if case.analysis is not None:
        _write(element, _ANALYSIS, {_Attr.KIND: case.analysis})
    for metric, value in case.paper.items():
        _write(element, _PAPER, {_Attr.METRIC: metric, _Attr.VALUE: real_text(value)})
    plot = _table_element(top, _PLOT, scenario.plot)
    for signal in scenario.plot.components:
        _write(plot, _PLOT_SIGNAL, {_Attr.NAME: signal})
    for signal, unit in scenario.plot.units.items():
        _write(plot, _PLOT_UNIT, {_Attr.SIGNAL: signal, _Attr.UNIT: unit})


# -- reading --------------------------------------------------------------------------------

@dataclass
class Note:
    """What twodof's annotation of an SSD says beyond the loop (:func:`read_annotations`).

    Every value is kept with its place, so that a check of the scenario made from it
    reports the annotation's attribute.

    Attributes
    ----------
    at : twodof.ssp.xml_names.At
        The ``twodof:Scenario`` element.
    case : str
        The case's name.
    description : (str, At) or None
        The case's own description.
    components : dict of str to At
        Component → the place of its name (a ``twodof:Component``'s ``name``).
    roles : dict of str to (str, At)
        Component → its role.
    ports : dict of str to dict of str to (str, At)
        Component → port → the FMU variable it names.
    sources : dict of str to At
        SignalSource component that is a source of the scenario → the place of its name.
    held : dict of str to At
        SignalSource component that holds an input nothing drives → the place of its name.
    record : list of (str, At)
        The recorded signals.
    limits : dict of str to (float, At)
        Signal → its divergence bound (``simulation.limits``).
    tables : dict of str to dict of str to (object, At)
        The scenario tables it gives, by their key (``metrics``, ``analysis``, ``paper``,
        ``plot``, ``plot.units``; the top-level ``title`` and ``description`` under ``""``)
        → key → value.
    places : dict of str to At
        Table (and ``cases``) → its element.
    """

    at: At
    case: str = "base"
    description: tuple[str, At] | None = None
    components: dict[str, At] = field(default_factory=dict)
    roles: dict[str, tuple[str, At]] = field(default_factory=dict)
    ports: dict[str, dict[str, tuple[str, At]]] = field(default_factory=dict)
    sources: dict[str, At] = field(default_factory=dict)
    held: dict[str, At] = field(default_factory=dict)
    record: list[tuple[str, At]] = field(default_factory=list)
    limits: dict[str, tuple[float, At]] = field(default_factory=dict)
    tables: dict[str, dict[str, tuple[Any, At]]] = field(default_factory=dict)
    places: dict[str, At] = field(default_factory=dict)

    def put(self, table: str, key: str, value: Any, at: At) -> None:
        """Set ``key`` of scenario table ``table``; refuse a second value for it."""
        if key in self.tables.setdefault(table, {}):
            raise at.error(f"a second value for {f'{table}.' if table else ''}{key}")
        self.tables[table][key] = (value, at)


def read_annotations(element: ET.Element, at: At) -> Note | None:
    """Read twodof's annotation among those of an SSD, checking its form.

    Parameters
    ----------
    element : xml.etree.ElementTree.Element
        The SSD's ``ssd:Annotations``.
    at : twodof.ssp.xml_names.At
        Its place.

    Returns
    -------
    Note or None
        What the ``ssc:Annotation`` of type :data:`CASE_ANNOTATION` says; None when there
        is none (the annotations of other tools are ignored, as SSP 1.0 says).

    Raises
    ------
    ConfigError
        In one line at its place: a second such annotation, an unknown element or
        attribute, a missing one, a number or boolean that is none, a version other than
        :data:`CASE_ANNOTATION_VERSION`, a second value of one key.
    """
    return _Reader().annotations(element, at)


class _Reader:
    """Reads twodof's annotation (:func:`write_annotation` writes it), checking its form."""

    def annotations(self, element: ET.Element, at: At) -> Note | None:
        found = None
        for kind, note, where in VOCABULARY.annotations(element, at):
            if kind != CASE_ANNOTATION:
                continue  # another tool's: ignored, as SSP says
            if found is not None:
                raise where.error(f"a second {CASE_ANNOTATION} annotation")
            found = self.scenario(note, where)
        return found

    def scenario(self, note: ET.Element, at: At) -> Note:
        tops = list(VOCABULARY.children(note, at, (_SCENARIO.tag,)))
        if len(tops) != 1:
            raise at.error(f"must hold one {_SCENARIO.tag} element")
        _, top, place = tops[0]
        attrs = attributes(top, place, _SCENARIO.attributes)
        version = required(attrs, _Attr.VERSION, place)
        if version.strip() != CASE_ANNOTATION_VERSION:
            raise place.attr(_Attr.VERSION).error(
                f"not supported (twodof reads version {CASE_ANNOTATION_VERSION})", version)
        found = Note(place)
        for key in (_Attr.TITLE, _Attr.DESCRIPTION):
            if key in attrs:
                found.put("", key, attrs[key], place.attr(key))
        cases = 0
        for tag, child, spot in VOCABULARY.children(top, place, (_CASE.tag, _PLOT.tag)):
            if tag == _CASE.tag:
                cases += 1
                if cases > 1:
                    raise spot.error(f"a second {_CASE.tag} (an SSP holds one case)")
                self.case(child, spot, found)
            else:
                self.plot(child, spot, found)
        if not cases:
            raise place.error(f"no {_CASE.tag}")
        return found

    def case(self, element: ET.Element, at: At, found: Note) -> None:
        attrs = attributes(element, at, _CASE.attributes)
        found.case = required(attrs, _Attr.NAME, at)
        found.places["cases"] = at
        if _Attr.DESCRIPTION in attrs:
            found.description = (attrs[_Attr.DESCRIPTION], at.attr(_Attr.DESCRIPTION))
        read = {_COMPONENT.tag: self.component, _SOURCE.tag: self.source,
                _HELD.tag: self.held, _RECORD.tag: self.record, _LIMIT.tag: self.limit,
                _METRICS.tag: self.metrics, _ANALYSIS.tag: self.analysis,
                _PAPER.tag: self.paper}
        for tag, child, place in VOCABULARY.children(element, at, tuple(read)):
            read[tag](child, place, found)

    @staticmethod
    def component(element: ET.Element, at: At, found: Note) -> None:
        attrs = attributes(element, at, _COMPONENT.attributes)
        name = required(attrs, _Attr.NAME, at)
        if name in found.roles:
            raise at.error(f"a second {_COMPONENT.tag} of this name")
        found.roles[name] = (required(attrs, _Attr.ROLE, at), at.attr(_Attr.ROLE))
        found.components[name] = at.attr(_Attr.NAME)
        ports = found.ports.setdefault(name, {})
        for _, child, place in VOCABULARY.children(element, at, (_PORT.tag,)):
            port = attributes(child, place, _PORT.attributes)
            ports[required(port, _Attr.NAME, place)] = (
                required(port, _Attr.VARIABLE, place), place.attr(_Attr.VARIABLE))

    @staticmethod
    def source(element: ET.Element, at: At, found: Note) -> None:
        _Reader._signal_component(element, at, found, found.sources, _SOURCE)

    @staticmethod
    def held(element: ET.Element, at: At, found: Note) -> None:
        _Reader._signal_component(element, at, found, found.held, _HELD)

    @staticmethod
    def _signal_component(element: ET.Element, at: At, found: Note, into: dict[str, Any],
                          spec: Any) -> None:
        """Read a source or held input: a SignalSource component named once among both."""
        name = required(attributes(element, at, spec.attributes), _Attr.NAME, at)
        if name in found.sources or name in found.held:
            raise at.error(f"a second {_SOURCE.tag} or {_HELD.tag} of this name")
        into[name] = at.attr(_Attr.NAME)

    @staticmethod
    def record(element: ET.Element, at: At, found: Note) -> None:
        signal = required(attributes(element, at, _RECORD.attributes), _Attr.SIGNAL, at)
        found.record.append((signal, at.attr(_Attr.SIGNAL)))

    @staticmethod
    def limit(element: ET.Element, at: At, found: Note) -> None:
        attrs = attributes(element, at, _LIMIT.attributes)
        signal = required(attrs, _Attr.SIGNAL, at)
        if signal in found.limits:
            raise at.error(f"a second {_LIMIT.tag} of this signal")
        bound = double(required(attrs, _Attr.BOUND, at), at, _Attr.BOUND)
        found.limits[signal] = (bound, at.attr(_Attr.BOUND))

    def metrics(self, element: ET.Element, at: At, found: Note) -> None:
        if "metrics" in found.tables:
            raise at.error(f"a second {_METRICS.tag}")
        found.tables["metrics"] = self.keys(element, at, _METRICS)
        found.places["metrics"] = at
        _children_none(element, at)

    @staticmethod
    def analysis(element: ET.Element, at: At, found: Note) -> None:
        kind = required(attributes(element, at, _ANALYSIS.attributes), _Attr.KIND, at)
        found.put("analysis", "kind", kind, at.attr(_Attr.KIND))
        found.places["analysis"] = at

    @staticmethod
    def paper(element: ET.Element, at: At, found: Note) -> None:
        attrs = attributes(element, at, _PAPER.attributes)
        metric = required(attrs, _Attr.METRIC, at)
        found.put("paper", metric, double(required(attrs, _Attr.VALUE, at), at, _Attr.VALUE),
                  at.attr(_Attr.VALUE))

    def plot(self, element: ET.Element, at: At, found: Note) -> None:
        if "plot" in found.tables:
            raise at.error(f"a second {_PLOT.tag}")
        found.tables["plot"] = self.keys(element, at, _PLOT)
        found.places["plot"] = at
        signals = []
        for tag, child, place in VOCABULARY.children(element, at, (_PLOT_SIGNAL.tag,
                                                                   _PLOT_UNIT.tag)):
            if tag == _PLOT_SIGNAL.tag:
                signals.append(required(attributes(child, place, _PLOT_SIGNAL.attributes),
                                        _Attr.NAME, place))
            else:
                attrs = attributes(child, place, _PLOT_UNIT.attributes)
                found.put("plot.units", required(attrs, _Attr.SIGNAL, place),
                          required(attrs, _Attr.UNIT, place), place.attr(_Attr.UNIT))
        if signals:
            found.put("plot", "components", signals, at)

    @staticmethod
    def keys(element: ET.Element, at: At, schema: _Element) -> dict[str, tuple[Any, At]]:
        """Read a scenario table's keys written as attributes, typed as the keys are."""
        assert schema.table is not None
        values: dict[str, tuple[Any, At]] = {}
        for name, text in attributes(element, at, schema.attributes).items():
            if name.startswith("{"):
                continue
            values[name] = (_attribute_value(schema.table.key(name).type, text, at, name),
                            at.attr(name))
        return values


def _children_none(element: ET.Element, at: At) -> None:
    """Refuse any child element (the element says everything in its attributes)."""
    for _ in VOCABULARY.children(element, at, ()):
        pass
