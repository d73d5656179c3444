"""Import an SSP 1.0 archive (or a bare SSD) made by any tool as a twodof scenario.

The reverse of :mod:`twodof.ssp.export`: an ``.ssp`` zip with ``SystemStructure.ssd`` at its root
(or a ``.ssd`` file next to its resources) becomes the TOML text that
:func:`twodof.scenario.loading.load_scenario` reads, with the FMUs extracted beside it.

What is read
------------
* ``ssd:System`` with ``ssd:Elements``: ``ssd:Component`` (type
  ``application/x-fmu-sharedlibrary``, a ``source`` path inside the archive) and nested
  ``ssd:System`` elements, which are flattened: a component ``pd`` of the sub-system
  ``Ctrl`` becomes ``Ctrl_pd`` (scenario component names contain no ``.``; any character
  other than letters, digits, ``_`` and ``-`` becomes ``_``, a clash gets a ``_2``).
* ``ssd:Connectors`` (kinds input, output, parameter; types Real, Integer, Boolean,
  String) and ``ssd:Connections``. A connection ends at a component or at a system's
  connector; signal paths through system connectors are followed to the component ends,
  composing their ``ssc:LinearTransformation`` (``target = factor · source + offset``, the
  master's ``scale`` and ``offset``). Unit conversions between the FMUs' units are the
  master's (:mod:`twodof.cosim.unit_conversion`); SSP applies a transformation *in addition* to
  them,
  which the master can say only with ``factor = 1`` (an offset), so a factor between two
  convertible units is refused.
* Parameter values: ``ssd:ParameterBindings/ssd:ParameterBinding`` with an inline
  ``ssd:ParameterValues/ssv:ParameterSet`` or a ``source`` SSV file, its ``prefix``
  (prepended to every name), and an ``ssd:ParameterMapping`` (inline ``ssm:ParameterMapping``
  or a ``source`` SSM file) whose ``ssm:MappingEntry source/target`` rename (with an
  optional ``ssc:LinearTransformation``); names no entry mentions keep their name. As SSP
  1.0 says: names in a system's binding are hierarchical (``Ctrl.pd.Kp``, or a connector
  of the system: its value flows through the system's connections to the FMU variables
  they reach); later bindings win over earlier ones, a system's bindings over those of
  its elements; a name that matches no variable is ignored (one warning line lists them).
  Values: ``ssv:Real``, ``ssv:Integer``, ``ssv:Boolean``, ``ssv:String``, and
  ``ssv:Enumeration`` only when its value is an integer (an FMI 2.0 enumeration is set as
  one).
* ``ssd:DefaultExperiment startTime/stopTime``, and the step sizes SSP 1.0 itself cannot
  state, from the two tools' annotations: OSP's ``osp:Algorithm/osp:FixedStepAlgorithm
  baseStepSize`` (``ssd:DefaultExperiment``) and ``osp:StepSizeHint value`` (a component's
  period), as libcosim reads them (``src/cosim/ssp/ssp_parser.cpp`` of
  open-simulation-platform/libcosim), and OMSimulator's
  ``oms:Annotations/oms:SimulationInformation/oms:FixedStepMaster stepSize`` on a system
  (``type="org.openmodelica"``; element names from OpenModelica/OMSimulator
  ``schema/oms.xsd`` and ``oms::ssp::Version1_0::FixedStepMaster = "oms:FixedStepMaster"``
  in ``src/OMSimulatorLib/ssd/Tags.cpp``, writer ``SystemWC::exportToSSD_SimulationInformation``;
  older OMSimulator files put ``oms:SimulationInformation`` directly in the annotation,
  which is read too). A step given by the caller (``--step``) wins; without any the
  archive is refused.

What the scenario gets by default: ``order = "jacobi"`` (SSP tools such as libcosim and ecos
step every FMU from the outputs of the previous exchange), ``role = "other"`` for every
component, no metrics and the base case only (a comment at the top of the TOML says so).

twodof's own annotation (``ssd:Annotations/ssc:Annotation type="org.twodof.scenario"`` of
the SSD, which :mod:`twodof.ssp.annotation` writes for :mod:`twodof.ssp.export` and reads back)
gives back what the exported case said beyond its loop: the case (``[cases.NAME]`` with its
description), the scenario's title, description and ``[plot]``, the ``[metrics]``,
``[analysis]``, ``paper``, ``record`` and ``simulation.limits``, each component's ``role``
and ``ports``, and the scenario's sources: the SignalSource components it names become
``[sources.NAME]`` again, their shape read from the SSD's parameter values
(:func:`twodof.ssp.export.source_spec`), so the reference is a source in the unit of the input it
drives, as in the original run; an input the export held with a constant SignalSource gets
its value as a parameter again. Its elements and attributes are checked for their form as
they are read (``twodof:Metrics/@band`` must be a number); what they mean is checked by the
scenario loader and reported at the attribute it came from, in one line. The order stays
``jacobi``: the SSP's loop is run as the SSP tools run it.

Anything else in the SSD (signal dictionaries, components of other types, an Enumeration
or Binary connector, a transformation other than linear, a connection to nothing, an
unknown attribute) is refused with one :class:`~twodof.errors.ConfigError` line naming the
file and the element by its path, e.g. ``loop.ssp: SystemStructure.ssd: ssd:System
'root'/ssd:SignalDictionaries: not supported``. Annotations of other tools are ignored, as
SSP says. The archive is checked and extracted with the limits of
:mod:`twodof.cosim.extraction` (entry count, uncompressed size, entries that would escape).
"""

from __future__ import annotations

import errno
import io
import logging
import math
import os
import re
import shutil
import stat
import tomllib
import urllib.parse
import zipfile
import zlib
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any
from xml.etree import ElementTree as ET

from twodof import __version__
from twodof.cosim.extraction import (
    OWN_DIRS,
    check_declared,
    check_entry_name,
    copy_bounded,
    escapes_extraction,
    extraction_limits,
    new_extraction_dir,
    one_line,
    remove_path,
)
from twodof.cosim.fmu import FMUDescription, VariableInfo
from twodof.cosim.unit_conversion import UnitDimensionError, convert_units
from twodof.errors import ConfigError, FMULoadError, TwodofError
from twodof.results.safe_files import make_directory, write_text
from twodof.scenario.toml_text import toml_key, toml_string, toml_value
from twodof.ssp.annotation import CASE_ANNOTATION, VOCABULARY, Note, read_annotations
from twodof.ssp.export import SOURCE_FMU, source_spec
from twodof.ssp.xml_names import At, attributes, boolean, double, required

__all__ = ["SSD_NAME", "SSP_SUFFIXES", "SspImport", "convert_ssp", "import_ssp", "load_ssp",
           "read_ssp"]

_log = logging.getLogger("twodof")

SSD_NAME = "SystemStructure.ssd"
#: file names the importer reads: an archive, or a bare system structure description
SSP_SUFFIXES = (".ssp", ".ssd")
_OSP = "com.opensimulationplatform"
_OMS = "org.openmodelica"
_FMU_TYPE = "application/x-fmu-sharedlibrary"
_BASE = ("id", "description")
_TOP_META = ("author", "fileversion", "copyright", "license", "generationTool",
             "generationDateAndTime")
_VALUE_TYPES = ("Real", "Integer", "Boolean", "String")
_INT_RE = re.compile(r"[+-]?\d+")
_INT32 = (-(2**31), 2**31 - 1)
_NAME_CHAR_RE = re.compile(r"[^A-Za-z0-9_-]")
# the SSD's elements as checks and messages name them: by SSP's and the annotation's prefixes
_tag, _children = VOCABULARY.tag, VOCABULARY.children
_annotations = VOCABULARY.annotations

#: a connector: ("c", component path, name) or ("s", system path, name)
_Node = tuple[str, tuple[str, ...], str]


# -- what an SSD says ----------------------------------------------------------------------

@dataclass
class _Connector:
    name: str
    kind: str
    type: str | None
    unit: str | None
    at: At


@dataclass
class _Value:
    """One parameter value, named as its binding's element sees it (after prefix, mapping)."""

    name: str
    type: str  # Real, Integer, Boolean, String
    value: Any
    unit: str | None
    at: At


@dataclass
class _Component:
    name: str
    path: tuple[str, ...]  # system names from the root, then the component's
    source: str  # archive member
    at: At
    connectors: dict[str, _Connector] = field(default_factory=dict)
    values: list[_Value] = field(default_factory=list)
    hint: tuple[float, At] | None = None
    key: str = ""


@dataclass
class _Link:
    start: _Node
    end: _Node
    factor: float
    offset: float
    transformed: bool
    suppress: bool
    at: At


@dataclass
class _System:
    name: str
    path: tuple[str, ...]
    at: At
    connectors: dict[str, _Connector] = field(default_factory=dict)
    components: dict[str, _Component] = field(default_factory=dict)
    systems: dict[str, _System] = field(default_factory=dict)
    links: list[_Link] = field(default_factory=list)
    values: list[_Value] = field(default_factory=list)
    step: tuple[float, At] | None = None
    description: str = ""
    order: list[str] = field(default_factory=list)  # element names as the SSD lists them


@dataclass
class _Structure:
    name: str
    description: str
    root: _System
    start: float
    stop: float
    at_experiment: At
    step: tuple[float, At] | None
    note: Note | None = None


# -- the archive or directory ---------------------------------------------------------------

class _Package:
    """The files of an SSP: the members of an archive, or the files beside a bare SSD.

    Parameters
    ----------
    path : Path
        The ``.ssp`` archive or the ``.ssd`` file.
    """

    def __init__(self, path: Path):
        self.path = path
        self.archive: zipfile.ZipFile | None = None
        self.infos: dict[str, zipfile.ZipInfo] = {}
        self.budget = 0
        self.ssd = SSD_NAME
        if path.suffix.lower() == ".ssd":
            self.base = path.parent
            self.ssd = path.name
            self._check_regular(path)
        else:
            self.base = path
            self._open_archive()

    @staticmethod
    def _check_regular(path: Path) -> None:
        """Refuse a path that is no regular file, in one line."""
        try:
            info = path.stat()
        except OSError as exc:
            reason = {errno.ENOENT: "no such file", errno.ENOTDIR: "no such file",
                      errno.ELOOP: "a symbolic link loop"}.get(exc.errno or 0)
            raise ConfigError(reason or f"cannot read it: {exc.strerror or exc}",
                              file=str(path)) from None
        if not stat.S_ISREG(info.st_mode):
            raise ConfigError("is not a regular file (an SSP is a .ssp zip archive or a "
                              ".ssd file)", file=str(path))

    def _open_archive(self) -> None:
        self._check_regular(self.path)
        if not zipfile.is_zipfile(self.path):
            raise ConfigError("not an SSP archive (not a zip file)", file=str(self.path))
        max_bytes, max_entries = extraction_limits()
        try:
            archive = zipfile.ZipFile(self.path)
        except (zipfile.BadZipFile, OSError, EOFError, RuntimeError, ValueError) as exc:
            raise ConfigError(f"cannot read the archive: {one_line(exc)}",
                              file=str(self.path)) from None
        try:  # the limits and names of FMU archives (twodof.cosim.extraction)
            infos = archive.infolist()
            check_declared(self.path, infos, max_bytes, max_entries)
            for info in infos:
                check_entry_name(self.path, info.filename)
            if SSD_NAME not in [_normal(i.filename) for i in infos]:
                raise ConfigError(f"no {SSD_NAME} at the archive's root (not an SSP archive)",
                                  file=str(self.path))
        except FMULoadError as exc:
            archive.close()
            raise ConfigError(one_line(exc)) from None
        except ConfigError:
            archive.close()
            raise
        self.archive = archive
        self.budget = max_bytes
        self.infos = {_normal(info.filename): info for info in infos if not info.is_dir()}

    def close(self) -> None:
        """Close the archive (nothing to do for a directory)."""
        if self.archive is not None:
            self.archive.close()

    def shown(self, member: str) -> str:
        """How a member is named in messages: ``loop.ssp: resources/x.ssv``."""
        if self.archive is None:
            return str(self.base / member)
        return f"{self.path}: {member}"

    def member(self, uri: str, at: At, what: str) -> str:
        """Return the member a relative URI of the SSD names (``resources/PD.fmu``)."""
        text = urllib.parse.unquote(uri.strip())
        scheme = urllib.parse.urlsplit(text).scheme
        place = at.attr(what)
        if (scheme and len(scheme) > 1) or not text or escapes_extraction(text):
            raise place.error("must be a relative path inside the SSP (no scheme, no '..', "
                              "not absolute)", uri)
        name = _normal(text)
        if self.archive is not None and name not in self.infos:
            raise place.error("no such file in the archive", uri)
        if self.archive is None and not (self.base / name).is_file():
            raise place.error(f"no such file beside the SSD ({self.base / name})", uri)
        return name

    def read(self, member: str) -> bytes:
        """Read a member's bytes (bounded like an FMU's extraction)."""
        if self.archive is None:
            try:
                return (self.base / member).read_bytes()
            except OSError as exc:
                raise ConfigError(f"cannot read it: {exc.strerror or exc}",
                                  file=self.shown(member)) from None
        sink = io.BytesIO()
        self._copy(member, sink)
        return sink.getvalue()

    def _copy(self, member: str, sink: Any) -> None:
        assert self.archive is not None
        info = self.infos[member]
        try:
            with self.archive.open(info) as source:
                self.budget -= copy_bounded(source, sink, self.path, member,
                                             info.file_size, self.budget)
        except FMULoadError as exc:
            raise ConfigError(one_line(exc)) from None
        except (zipfile.BadZipFile, zlib.error, EOFError, OSError, RuntimeError,
                NotImplementedError) as exc:
            raise ConfigError(f"cannot extract {member}: {one_line(exc)}",
                              file=str(self.path)) from None

    def place(self, member: str, resources: Path | None) -> Path:
        """Extract (or copy) a member into ``resources``; in place for a bare SSD."""
        if resources is None:
            if self.archive is not None:
                raise AssertionError("an archive's members need a directory")
            return (self.base / member).resolve()
        relative = member.removeprefix("resources/") if member.startswith("resources/") \
            else f"_root/{member}"
        dest = resources.joinpath(*relative.split("/"))
        make_directory(dest.parent, what="the resources directory")
        try:
            if self.archive is None:
                shutil.copyfile(self.base / member, dest)
            else:
                with dest.open("wb") as sink:
                    self._copy(member, sink)
        except ConfigError:
            dest.unlink(missing_ok=True)
            raise
        except OSError as exc:
            dest.unlink(missing_ok=True)
            raise ConfigError(f"cannot write {dest}: {exc.strerror or exc}",
                              file=str(self.path)) from None
        return dest


def _normal(name: str) -> str:
    """Drop the ``./`` parts of an archive path."""
    return "/".join(part for part in name.split("/") if part not in ("", "."))


# -- reading XML ----------------------------------------------------------------------------

def _local(element: ET.Element) -> str:
    tag = element.tag if isinstance(element.tag, str) else ""
    return tag.rpartition("}")[2]


def _parse(data: bytes, shown: str) -> ET.Element:
    try:
        return ET.fromstring(data)
    except ET.ParseError as exc:
        raise ConfigError(f"not well-formed XML: {one_line(exc)}", file=shown) from None
    except (ValueError, RecursionError) as exc:
        raise ConfigError(f"cannot read the XML: {one_line(exc)}", file=shown) from None


def _integer(text: str, at: At, what: str) -> int:
    """Read attribute ``what`` of the element at ``at`` as an ``xs:int``."""
    text = text.strip()
    if not _INT_RE.fullmatch(text) or not _INT32[0] <= int(text) <= _INT32[1]:
        raise at.attr(what).error("must be a 32-bit integer (xs:int)", text)
    return int(text)


def _transformation(element: ET.Element, at: At) -> tuple[float, float]:
    """``(factor, offset)`` of an ``ssc:LinearTransformation``."""
    attrs = attributes(element, at, ("factor", "offset"))
    factor = double(attrs.get("factor", "1.0"), at, "factor")
    offset = double(attrs.get("offset", "0.0"), at, "offset")
    if not (math.isfinite(factor) and math.isfinite(offset)):
        raise at.error("factor and offset must be finite", (factor, offset))
    return factor, offset


# -- reading the SSD ------------------------------------------------------------------------

class _Reader:
    """Reads ``SystemStructure.ssd`` and the parameter files it names into a structure."""

    def __init__(self, package: _Package):
        self.package = package

    def document(self, member: str, root_tag: str) -> tuple[ET.Element, At]:
        shown = self.package.shown(member)
        root = _parse(self.package.read(member), shown)
        at = At(shown, "")
        if _tag(root) != root_tag:
            raise at.error(f"the document is {_tag(root) or 'empty'}, not {root_tag}")
        return root, at

    def structure(self) -> _Structure:
        root, at = self.document(self.package.ssd, "ssd:SystemStructureDescription")
        attrs = attributes(root, at, ("version", "name", *_BASE, *_TOP_META))
        version = required(attrs, "version", at)
        if version.strip() != "1.0":
            raise at.attr("version").error("not supported (twodof reads SSP 1.0)", version)
        system: _System | None = None
        start, stop, step = 0.0, None, None
        at_experiment = at.child("ssd:DefaultExperiment")
        note = None
        for tag, child, place in _children(root, at, (
                "ssd:System", "ssd:DefaultExperiment", "ssd:Units", "ssd:Annotations")):
            if tag == "ssd:System":
                system = self.system(child, place, ())
            elif tag == "ssd:DefaultExperiment":
                start, stop, step = self.experiment(child, place)
                at_experiment = place
            elif tag == "ssd:Annotations":
                note = read_annotations(child, place)
        if system is None:
            raise at.error("no ssd:System")
        if stop is None:
            raise at_experiment.error("no stop time: add ssd:DefaultExperiment with a "
                                      "stopTime attribute")
        return _Structure(attrs.get("name", ""), system.description, system, start, stop,
                          at_experiment, step, note)

    def experiment(self, element: ET.Element, at: At
                   ) -> tuple[float, float | None, tuple[float, At] | None]:
        attrs = attributes(element, at, ("startTime", "stopTime"))
        start = double(attrs.get("startTime", "0"), at, "startTime")
        stop = double(attrs["stopTime"], at, "stopTime") if "stopTime" in attrs else None
        step = None
        for _, child, place in _children(element, at, ("ssd:Annotations",)):
            for kind, note, where in _annotations(child, place):
                if kind == _OSP:
                    step = self.osp_algorithm(note, where)
        return start, stop, step

    def osp_algorithm(self, note: ET.Element, at: At) -> tuple[float, At] | None:
        """``osp:Algorithm/osp:FixedStepAlgorithm baseStepSize``, as libcosim reads it."""
        step = None
        for child in note:
            place = at.child(f"osp:{_local(child)}")
            if _local(child) != "Algorithm":
                raise place.error("not supported (an OSP experiment annotation holds "
                                  "osp:Algorithm)")
            for algorithm in child:
                where = place.child(f"osp:{_local(algorithm)}")
                if _local(algorithm) != "FixedStepAlgorithm":
                    raise where.error("not supported (twodof steps with a fixed step)")
                attrs = attributes(algorithm, where, ("baseStepSize", "numWorkerThreads"))
                value = double(required(attrs, "baseStepSize", where), where, "baseStepSize")
                step = (value, where.attr("baseStepSize"))
        return step

    def system(self, element: ET.Element, at: At, parent: tuple[str, ...]) -> _System:
        attrs = attributes(element, at, ("name", *_BASE))
        system = _System(required(attrs, "name", at), (*parent, attrs["name"]), at,
                         description=" ".join(attrs.get("description", "").split()))
        links: list[tuple[ET.Element, At]] = []
        for tag, child, place in _children(
                element, at, ("ssd:Connectors", "ssd:Elements", "ssd:Connections",
                              "ssd:ParameterBindings", "ssd:Annotations"),
                ignored=("ssd:ElementGeometry", "ssd:SystemGeometry",
                         "ssd:GraphicalElements")):
            if tag == "ssd:Connectors":
                system.connectors = self.connectors(child, place)
            elif tag == "ssd:Elements":
                self.elements(child, place, system)
            elif tag == "ssd:Connections":
                links += [(c, p) for _, c, p in _children(child, place, ("ssd:Connection",))]
            elif tag == "ssd:ParameterBindings":
                system.values = self.bindings(child, place)
            else:
                system.step = self.oms_step(child, place)
        system.links = [self.link(c, p, system) for c, p in links]
        return system

    def oms_step(self, element: ET.Element, at: At) -> tuple[float, At] | None:
        """OMSimulator's fixed step of a system (``oms:FixedStepMaster stepSize``).

        Names from OpenModelica/OMSimulator ``schema/oms.xsd`` and
        ``src/OMSimulatorLib/ssd/Tags.cpp`` (``oms:SimulationInformation``,
        ``oms:FixedStepMaster``, ``oms:Annotations``); a strongly coupled system
        (``oms:VariableStepSolver``, Model Exchange FMUs) is refused.
        """
        step = None
        for kind, note, where in _annotations(element, at):
            if kind != _OMS:
                continue
            holders = [(c, where.child("oms:Annotations")) for c in note
                       if _local(c) == "Annotations"] + [(note, where)]
            for holder, spot_of in holders:
                for info in holder:
                    if _local(info) != "SimulationInformation":
                        continue
                    place = spot_of.child("oms:SimulationInformation")
                    for solver in info:
                        spot = place.child(f"oms:{_local(solver)}")
                        if _local(solver) == "VariableStepSolver":
                            raise spot.error("not supported (a strongly coupled system of "
                                             "Model Exchange FMUs; twodof runs "
                                             "co-simulation FMUs with a fixed step)")
                        if _local(solver) == "FixedStepMaster":
                            text = required(solver.attrib, "stepSize", spot)
                            step = (double(text, spot, "stepSize"), spot.attr("stepSize"))
        return step

    def connectors(self, element: ET.Element, at: At) -> dict[str, _Connector]:
        found: dict[str, _Connector] = {}
        for _, child, place in _children(element, at, ("ssd:Connector",)):
            attrs = attributes(child, place, ("name", "kind", *_BASE))
            name = required(attrs, "name", place)
            kind = required(attrs, "kind", place)
            if kind not in ("input", "output", "parameter"):
                raise place.attr("kind").error("not supported (twodof connects inputs, "
                                               "outputs and parameters)", kind)
            if name in found:
                raise place.error("a second connector of this name")
            found[name] = _Connector(name, kind, *self.connector_type(child, place), place)
        return found

    @staticmethod
    def connector_type(element: ET.Element, at: At) -> tuple[str | None, str | None]:
        kind, unit = None, None
        types = tuple(f"ssc:{t}" for t in _VALUE_TYPES)
        for tag, child, place in _children(element, at, (*types, "ssd:Annotations"),
                                           ignored=("ssd:ConnectorGeometry",)):
            if tag in types:
                attrs = attributes(child, place, ("unit",) if tag == "ssc:Real" else ())
                kind, unit = tag.removeprefix("ssc:"), attrs.get("unit")
        return kind, unit

    def elements(self, element: ET.Element, at: At, system: _System) -> None:
        for tag, child, place in _children(element, at, ("ssd:Component", "ssd:System")):
            name = required(child.attrib, "name", place)
            if name in system.components or name in system.systems:
                raise place.error("a second element of this name in the system")
            if tag == "ssd:System":
                system.systems[name] = self.system(child, place, system.path)
            else:
                system.components[name] = self.component(child, place, system.path)
            system.order.append(name)

    def component(self, element: ET.Element, at: At, parent: tuple[str, ...]) -> _Component:
        attrs = attributes(element, at, ("name", "type", "source", "implementation", *_BASE))
        kind = attrs.get("type", _FMU_TYPE)
        if kind != _FMU_TYPE:
            raise at.attr("type").error(f"not supported (twodof runs {_FMU_TYPE} components)",
                                        kind)
        implementation = attrs.get("implementation", "any")
        if implementation not in ("any", "CoSimulation"):
            raise at.attr("implementation").error("not supported (twodof runs co-simulation "
                                                  "FMUs)", implementation)
        source = self.package.member(required(attrs, "source", at), at, "source")
        component = _Component(attrs["name"], (*parent, attrs["name"]), source, at)
        for tag, child, place in _children(
                element, at, ("ssd:Connectors", "ssd:ParameterBindings", "ssd:Annotations"),
                ignored=("ssd:ElementGeometry",)):
            if tag == "ssd:Connectors":
                component.connectors = self.connectors(child, place)
            elif tag == "ssd:ParameterBindings":
                component.values = self.bindings(child, place)
            else:
                component.hint = self.step_hint(child, place)
        return component

    @staticmethod
    def step_hint(element: ET.Element, at: At) -> tuple[float, At] | None:
        """Read a component's ``osp:StepSizeHint value`` (its period) [s]."""
        hint = None
        for kind, note, where in _annotations(element, at):
            if kind != _OSP:
                continue
            for child in note:
                place = where.child(f"osp:{_local(child)}")
                if _local(child) != "StepSizeHint":
                    raise place.error("not supported (a component's OSP annotation holds "
                                      "osp:StepSizeHint)")
                text = required(attributes(child, place, ("value",)), "value", place)
                hint = (double(text, place, "value"), place.attr("value"))
        return hint

    def link(self, element: ET.Element, at: At, system: _System) -> _Link:
        attrs = attributes(element, at, ("startElement", "startConnector", "endElement",
                                          "endConnector", "suppressUnitConversion", *_BASE))
        start = self.end(system, attrs.get("startElement"),
                         required(attrs, "startConnector", at), at, "start")
        end = self.end(system, attrs.get("endElement"),
                       required(attrs, "endConnector", at), at, "end")
        factor, offset, transformed = 1.0, 0.0, False
        for tag, child, place in _children(element, at, (
                "ssc:LinearTransformation", "ssd:Annotations"),
                ignored=("ssd:ConnectionGeometry",)):
            if tag == "ssc:LinearTransformation":
                factor, offset = _transformation(child, place)
                transformed = True
        suppress = boolean(attrs.get("suppressUnitConversion", "false"), at,
                            "suppressUnitConversion")
        return _Link(start, end, factor, offset, transformed, suppress, at)

    @staticmethod
    def end(system: _System, element: str | None, connector: str, at: At,
            which: str) -> _Node:
        """Resolve one end of a connection to a node; check its kind."""
        if not element:  # the system's own connector
            node: _Node = ("s", system.path, connector)
            known, owner, kinds = system.connectors, f"ssd:System {system.name!r}", (
                ("input", "parameter") if which == "start" else ("output",))
        elif element in system.components:
            comp = system.components[element]
            node = ("c", comp.path, connector)
            known, owner = comp.connectors, f"ssd:Component {element!r}"
            kinds = ("output",) if which == "start" else ("input", "parameter")
        elif element in system.systems:
            sub = system.systems[element]
            node = ("s", sub.path, connector)
            known, owner = sub.connectors, f"ssd:System {element!r}"
            kinds = ("output",) if which == "start" else ("input", "parameter")
        else:
            names = [*system.components, *system.systems]
            raise at.attr(f"{which}Element").error(
                f"names no element of ssd:System {system.name!r} (elements: "
                f"{', '.join(names) or 'none'}): a connection to nothing", element)
        place = at.attr(f"{which}Connector")
        if connector not in known:
            raise place.error(f"names no connector of {owner} (declare it in its "
                              f"ssd:Connectors): a connection to nothing", connector)
        if known[connector].kind not in kinds:
            raise place.error(f"a connector of kind {known[connector].kind} of {owner}; a "
                              f"connection {which}s at {' or '.join(kinds)} there", connector)
        return node

    # -- parameter values ------------------------------------------------------------------

    def bindings(self, element: ET.Element, at: At) -> list[_Value]:
        values: list[_Value] = []
        for _, child, place in _children(element, at, ("ssd:ParameterBinding",)):
            values += self.binding(child, place)
        return values

    def binding(self, element: ET.Element, at: At) -> list[_Value]:
        attrs = attributes(element, at, ("type", "source", "sourceBase", "prefix", *_BASE))
        kind = attrs.get("type", "application/x-ssp-parameter-set")
        if kind != "application/x-ssp-parameter-set":
            raise at.attr("type").error("not supported (twodof reads SSV parameter sets)",
                                        kind)
        if attrs.get("sourceBase", "SSD") != "SSD":
            raise at.attr("sourceBase").error("not supported (twodof resolves sources "
                                              "against the SSD)", attrs["sourceBase"])
        raw: list[_Value] | None = None
        mapping: dict[str, list[tuple[str, float, float, bool, At]]] = {}
        if "source" in attrs:
            member = self.package.member(attrs["source"], at, "source")
            root, place = self.document(member, "ssv:ParameterSet")
            raw = self.parameter_set(root, place)
        for tag, child, place in _children(element, at, (
                "ssd:ParameterValues", "ssd:ParameterMapping", "ssd:Annotations")):
            if tag == "ssd:ParameterValues":
                if raw is not None:
                    raise place.error("a binding with a source has no inline values")
                raw = self.inline_values(child, place)
            elif tag == "ssd:ParameterMapping":
                mapping = self.mapping(child, place)
        if raw is None:
            raise at.error("neither a source nor ssd:ParameterValues")
        prefix = attrs.get("prefix", "")
        return list(self.mapped([replace(v, name=prefix + v.name) for v in raw], mapping))

    @staticmethod
    def mapped(values: list[_Value], mapping: Mapping[str, list[tuple[str, float, float,
                                                                       bool, At]]]
               ) -> Iterator[_Value]:
        """Rename and transform values by the mapping; names it does not mention stay."""
        for value in values:
            entries = mapping.get(value.name)
            if not entries:
                yield value
                continue
            for target, factor, offset, transformed, place in entries:
                if transformed and value.type != "Real":
                    raise place.error(f"a LinearTransformation of a {value.type} value "
                                      f"(it applies to Real parameters)")
                number = factor * value.value + offset if transformed else value.value
                yield replace(value, name=target, value=number)

    def inline_values(self, element: ET.Element, at: At) -> list[_Value]:
        values = None
        for _, child, place in _children(element, at, ("ssv:ParameterSet",)):
            if values is not None:
                raise place.error("a second parameter set in one ssd:ParameterValues")
            values = self.parameter_set(child, place)
        if values is None:
            raise at.error("no ssv:ParameterSet")
        return values

    def parameter_set(self, element: ET.Element, at: At) -> list[_Value]:
        attrs = attributes(element, at, ("version", "name", *_BASE, *_TOP_META))
        version = required(attrs, "version", at)
        if not re.fullmatch(r"1[.][0-9]+(-.*)?", version.strip()):
            raise at.attr("version").error("not supported (twodof reads SSV 1.x)", version)
        values: list[_Value] = []
        for tag, child, place in _children(element, at, ("ssv:Parameters",), ignored=(
                "ssv:Units", "ssv:Enumerations", "ssv:Annotations")):
            if tag == "ssv:Parameters":
                for _, item, spot in _children(child, place, ("ssv:Parameter",)):
                    values.append(self.parameter(item, spot))
        return values

    @staticmethod
    def parameter(element: ET.Element, at: At) -> _Value:
        attrs = attributes(element, at, ("name", *_BASE))
        name = required(attrs, "name", at)
        found: _Value | None = None
        for tag, child, place in _children(element, at, (
                "ssv:Real", "ssv:Integer", "ssv:Boolean", "ssv:String", "ssv:Enumeration"),
                ignored=("ssv:Annotations",)):
            if found is not None:
                raise place.error("a second value for one parameter")
            found = _value(name, tag, child, place)
        if found is None:
            raise at.error("no value (ssv:Real, ssv:Integer, ssv:Boolean or ssv:String)")
        return found

    def mapping(self, element: ET.Element, at: At
                ) -> dict[str, list[tuple[str, float, float, bool, At]]]:
        attrs = attributes(element, at, ("type", "source", "sourceBase", *_BASE))
        kind = attrs.get("type", "application/x-ssp-parameter-mapping")
        if kind != "application/x-ssp-parameter-mapping":
            raise at.attr("type").error("not supported (twodof reads SSM parameter "
                                        "mappings)", kind)
        if attrs.get("sourceBase", "SSD") != "SSD":
            raise at.attr("sourceBase").error("not supported (twodof resolves sources "
                                              "against the SSD)", attrs["sourceBase"])
        if "source" in attrs:
            member = self.package.member(attrs["source"], at, "source")
            root, place = self.document(member, "ssm:ParameterMapping")
            return self.mapping_entries(root, place)
        found = None
        for _, child, place in _children(element, at, ("ssm:ParameterMapping",)):
            found = self.mapping_entries(child, place)
        if found is None:
            raise at.error("neither a source nor an inline ssm:ParameterMapping")
        return found

    @staticmethod
    def mapping_entries(element: ET.Element, at: At
                        ) -> dict[str, list[tuple[str, float, float, bool, At]]]:
        attrs = attributes(element, at, ("version", *_BASE, *_TOP_META))
        version = required(attrs, "version", at)
        if not re.fullmatch(r"1[.][0-9]+(-.*)?", version.strip()):
            raise at.attr("version").error("not supported (twodof reads SSM 1.x)", version)
        entries: dict[str, list[tuple[str, float, float, bool, At]]] = {}
        for _, child, place in _children(element, at, ("ssm:MappingEntry",),
                                         ignored=("ssm:Annotations",)):
            entry = attributes(child, place, ("source", "target", "suppressUnitConversion",
                                               *_BASE))
            source = required(entry, "source", place)
            target = required(entry, "target", place)
            boolean(entry.get("suppressUnitConversion", "false"), place,
                     "suppressUnitConversion")
            factor, offset, transformed = 1.0, 0.0, False
            for _, note, spot in _children(child, place, ("ssc:LinearTransformation",),
                                           ignored=("ssm:Annotations",)):
                factor, offset = _transformation(note, spot)
                transformed = True
            entries.setdefault(source, []).append((target, factor, offset, transformed, place))
        return entries


def _value(name: str, tag: str, element: ET.Element, at: At) -> _Value:
    """One ``ssv:Real`` (etc.) value as a Python value."""
    kind = tag.removeprefix("ssv:")
    attrs = attributes(element, at, ("value", "unit") if kind == "Real" else
                        ("value", "name") if kind == "Enumeration" else ("value",))
    if "value" not in attrs:
        raise at.error("attribute 'value' is required")
    text = attrs["value"]
    if kind == "Real":
        return _Value(name, kind, double(text, at, "value"), attrs.get("unit"), at)
    if kind == "Integer":
        return _Value(name, kind, _integer(text, at, "value"), None, at)
    if kind == "Boolean":
        return _Value(name, kind, boolean(text, at, "value"), None, at)
    if kind == "String":
        return _Value(name, kind, text, None, at)
    if _INT_RE.fullmatch(text.strip()):  # an enumeration value that is plainly an integer
        return _Value(name, "Integer", _integer(text, at, "value"), None, at)
    raise at.attr("value").error("an Enumeration value by name is not supported (give the "
                                 "item's integer value as ssv:Integer)", text)


# -- flattening into a loop -----------------------------------------------------------------

@dataclass
class SspImport:
    """What :func:`read_ssp` made of an SSP: the scenario text and a summary.

    Attributes
    ----------
    text : str
        The scenario (TOML), FMU paths relative to the ``base`` directory it was made for.
    source : Path
        The archive or SSD it came from.
    components : dict of str to str
        Scenario component name → the element's path in the SSD (``Ctrl.pd``).
    connections : int
        FMU-to-FMU connections.
    step, start_time, stop_time : float
        Base step and experiment [s].
    step_from : str
        Where the step came from (an annotation's path, or ``--step``).
    fmus : dict of str to Path
        Archive member → the FMU file the scenario names.
    ignored : list of str
        Parameter values that name no variable (ignored, as SSP 1.0 says).
    origins : dict of str to (str, str)
        Scenario key (``fmus.plant.parameters.Kp``, ``connections[1]``) → (file, element
        path) where the SSP says it: to report a later check's error at its source.
    case : str or None
        The case twodof's annotation names (None: an SSP without it, imported as the base
        case without metrics).
    sources : list of str
        SignalSource components made scenario sources again, as the annotation says.
    """

    text: str
    source: Path
    components: dict[str, str] = field(default_factory=dict)
    connections: int = 0
    step: float = 0.0
    start_time: float = 0.0
    stop_time: float = 0.0
    step_from: str = ""
    fmus: dict[str, Path] = field(default_factory=dict)
    ignored: list[str] = field(default_factory=list)
    origins: dict[str, tuple[str, str]] = field(default_factory=dict)
    case: str | None = None
    sources: list[str] = field(default_factory=list)


@dataclass
class _Loop:
    """The flattened loop, ready to be written as TOML."""

    components: list[_Component]
    parameters: dict[str, dict[str, tuple[Any, At]]]
    connections: list[tuple[str, str, float | None, float, At]]
    periods: dict[str, tuple[float, At]]
    ignored: list[str]


def _all_systems(system: _System) -> Iterator[_System]:
    yield system
    for sub in system.systems.values():
        yield from _all_systems(sub)


def _all_components(system: _System) -> Iterator[_Component]:
    """Yield the components of a system tree, depth first in the SSD's order."""
    for name in system.order:
        if name in system.components:
            yield system.components[name]
        else:
            yield from _all_components(system.systems[name])


def _assign_keys(root: _System) -> list[_Component]:
    """Give every component its scenario name; return them in SSD order."""
    taken: set[str] = set()
    ordered = []
    for comp in _all_components(root):
        parts = [_NAME_CHAR_RE.sub("_", p) for p in comp.path[1:]]
        base = "_".join(parts) or "component"
        key, n = base, 1
        while key in taken:
            n += 1
            key = f"{base}_{n}"
        taken.add(key)
        comp.key = key
        ordered.append(comp)
    return ordered


class _Flattener:
    """Resolves values and connections of the system tree onto the components' FMUs."""

    def __init__(self, structure: _Structure, descriptions: Mapping[str, FMUDescription]):
        self.root = structure.root
        self.components = _assign_keys(self.root)
        self.by_path = {c.path: c for c in self.components}
        self.systems = {s.path: s for s in _all_systems(self.root)}
        self.desc = {c.key: descriptions[c.source] for c in self.components}
        # (component key, variable) → value, and (system path, connector) → value
        self.values: dict[tuple[str, str], _Value] = {}
        self.system_values: dict[tuple[tuple[str, ...], str], _Value] = {}
        self.ignored: list[str] = []
        self.incoming: dict[_Node, list[_Link]] = {}
        for system in self.systems.values():
            for link in system.links:
                self.incoming.setdefault(link.end, []).append(link)

    def flatten(self, base_step: float) -> _Loop:
        self.collect(self.root)
        connections = self.connections()
        parameters: dict[str, dict[str, tuple[Any, At]]] = {c.key: {} for c in self.components}
        for (key, var), value in self.values.items():
            checked = self.parameter(key, var, value)
            if checked is not None:
                parameters[key][var] = (checked, value.at)
        for system in self.systems.values():
            if system.step is not None and system is not self.root and not math.isclose(
                    system.step[0], base_step, rel_tol=1e-9):
                raise system.step[1].error(f"a sub-system's own step is not supported "
                                           f"(the base step is {base_step:g} s)",
                                           system.step[0])
        periods = {c.key: c.hint for c in self.components if c.hint is not None
                   and not math.isclose(c.hint[0], base_step, rel_tol=1e-12)}
        return _Loop(self.components, parameters, connections, periods, self.ignored)

    # -- values ------------------------------------------------------------------------

    def collect(self, system: _System) -> None:
        """Gather the values, lowest level first, so that higher levels overwrite them."""
        for sub in system.systems.values():
            self.collect(sub)
        for comp in system.components.values():
            for value in comp.values:
                self.values[(comp.key, value.name)] = value
        for value in system.values:
            self.assign(system, value.name, value)

    def assign(self, system: _System, name: str, value: _Value) -> None:
        """Resolve a hierarchical name inside ``system`` and store the value there."""
        if name in system.connectors:
            self.system_values[(system.path, name)] = value
            return
        elements = [e for e in (*system.components, *system.systems)
                    if name.startswith(f"{e}.")]
        if not elements:
            self.ignored.append(f"{value.name} ({value.at.file}: {value.at.where})")
            return
        element = max(elements, key=len)
        rest = name[len(element) + 1:]
        if element in system.components:
            self.values[(system.components[element].key, rest)] = value
        else:
            self.assign(system.systems[element], rest, value)

    def parameter(self, key: str, var: str, value: _Value) -> Any:
        """Check a value against the FMU variable; return it (None: no such variable)."""
        info = self.desc[key].variables.get(var)
        if info is None:
            self.ignored.append(f"{key}.{var} ({value.at.file}: {value.at.where})")
            return None
        if info.causality not in ("parameter", "input"):
            raise value.at.error(f"sets {var!r} of FMU {key!r}, which is {info.causality}; "
                                 f"twodof sets parameters and inputs")
        return _typed(value, info, key)

    # -- connections -------------------------------------------------------------------

    def connections(self) -> list[tuple[str, str, float | None, float, At]]:
        """Return the FMU-to-FMU connections; give system connectors' values on."""
        for system in self.systems.values():  # also ends that lead nowhere must exist
            for link in system.links:
                if link.start[0] == "c":
                    self.variable(self.by_path[link.start[1]], link.start[2], link.at,
                                  "startConnector")
        found = []
        for end in self.incoming:
            if end[0] != "c":
                continue
            origin, factor, offset, transformed, suppress, last = self.trace(end)
            target = self.by_path[end[1]]
            info = self.variable(target, end[2], last.at, "endConnector")
            if origin[0] == "c":
                found.append(self.signal(origin, target, info, factor, offset, transformed,
                                         suppress, last.at))
            else:
                self.bound(origin, target, info, factor, offset, transformed, last.at)
        return found

    def trace(self, end: _Node) -> tuple[_Node, float, float, bool, bool, _Link]:
        """Follow a component end back to what drives it, composing the transformations."""
        node, factor, offset, transformed, suppress = end, 1.0, 0.0, False, False
        seen: set[_Node] = set()
        last: _Link | None = None
        while True:
            links = self.incoming.get(node, [])
            if len(links) > 1:
                raise links[1].at.error(f"connector {node[2]!r} is driven twice (also by "
                                        f"{links[0].at.where})")
            if not links:
                break
            link = links[0]
            last = last or link
            if node in seen:
                raise link.at.error("the connections through system connectors form a cycle")
            seen.add(node)
            factor, offset = factor * link.factor, factor * link.offset + offset
            transformed = transformed or link.transformed
            suppress = suppress or link.suppress
            node = link.start
            if node[0] == "c":
                break
        assert last is not None
        return node, factor, offset, transformed, suppress, last

    def variable(self, comp: _Component, name: str, at: At, what: str) -> VariableInfo:
        info = self.desc[comp.key].variables.get(name)
        if info is None:
            raise at.attr(what).error(f"FMU {comp.key!r} ({Path(comp.source).name}) has no "
                                      f"such variable", name)
        return info

    def signal(self, origin: _Node, target: _Component, info: VariableInfo, factor: float,
               offset: float, transformed: bool, suppress: bool, at: At
               ) -> tuple[str, str, float | None, float, At]:
        source = self.by_path[origin[1]]
        out = self.variable(source, origin[2], at, "startConnector")
        for end, what, causality in ((out, "start", "output"), (info, "end", "input")):
            if end.causality != causality:
                raise at.error(f"{what}s at {end.name!r}, which the FMU declares "
                               f"{end.causality}; a signal runs from an output to an input")
            if end.type != "Real":
                raise at.error(f"connects {end.type} variable {end.name!r}: twodof connects "
                               f"Real signals only")
        scale, shift = _conversion(self.desc[source.key], out, self.desc[target.key], info,
                                   factor, offset, transformed, suppress, at)
        return f"{source.key}.{out.name}", f"{target.key}.{info.name}", scale, shift, at

    def bound(self, origin: _Node, target: _Component, info: VariableInfo, factor: float,
              offset: float, transformed: bool, at: At) -> None:
        """Give a component end driven by a system connector that connector's value."""
        value = self.system_values.get((origin[1], origin[2]))
        owner = self.systems[origin[1]]
        if value is None:
            if info.causality == "parameter":
                return  # an unset parameter connector: the FMU keeps its own value
            raise at.error(f"{target.key}.{info.name} is driven by connector {origin[2]!r} "
                           f"of ssd:System {owner.name!r}, which nothing drives and no "
                           f"parameter binding sets: a connection to nothing")
        if transformed:
            if value.type not in ("Real", "Integer"):
                raise at.error(f"a LinearTransformation of a {value.type} value")
            value = replace(value, type="Real", value=factor * value.value + offset)
        self.values[(target.key, info.name)] = value


def _typed(value: _Value, info: VariableInfo, key: str) -> Any:
    """Check an SSV value's type and unit against the FMU variable; return the value."""
    accepted = {"Real": ("Real", "Integer"), "Integer": ("Integer",),
                "Enumeration": ("Integer",), "Boolean": ("Boolean",), "String": ("String",)}
    if value.type not in accepted.get(info.type, ()):
        raise value.at.error(f"a {value.type} value for {info.type} variable {info.name!r} "
                             f"of FMU {key!r}")
    if value.unit and info.unit and value.unit != info.unit:
        raise value.at.error(f"unit {value.unit!r} differs from the variable's "
                             f"{info.unit!r}; unit conversion of parameter values is not "
                             f"supported")
    return float(value.value) if info.type == "Real" else value.value


def _conversion(source_desc: FMUDescription, source: VariableInfo,
                target_desc: FMUDescription, target: VariableInfo, factor: float,
                offset: float, transformed: bool, suppress: bool, at: At
                ) -> tuple[float | None, float]:
    """Return the master's ``(scale, offset)`` for an SSP connection's transformation.

    SSP converts between the two ends' units first and then applies the transformation;
    the master converts units itself and reads a stated scale between convertible units
    as that conversion, so there only ``factor = 1`` (an offset on top) can be said --
    unless the connection suppresses the unit conversion: then its transformation is the
    whole conversion, which the master checks against the units.
    """
    if not source.unit or not target.unit or source.unit == target.unit:
        scale = factor if factor != 1.0 else None
        return scale, offset
    try:
        derived = convert_units(source_desc.units.get(source.unit),
                                target_desc.units.get(target.unit))
    except UnitDimensionError:
        derived = None
    if derived is None:  # different dimensions or undefined units: no conversion known
        if transformed or suppress:
            return factor, offset  # stated: the master accepts it as the conversion
        return None, 0.0  # the master refuses the unit mismatch (reported at `at`)
    if suppress:  # the transformation is the whole conversion (what twodof exports)
        return factor, offset
    if factor != 1.0:
        raise at.error(f"a LinearTransformation factor between {source.unit!r} and "
                       f"{target.unit!r} is not supported: the master converts these units "
                       f"itself and takes a stated scale as that conversion")
    total = derived[1] + offset
    if total == 0.0 and derived[1] != 0.0:
        raise at.error(f"an offset that cancels the units' own offset ({source.unit!r} to "
                       f"{target.unit!r}) is not supported")
    return None, total


# -- what twodof's annotation gives back ----------------------------------------------------

def _start_value(info: VariableInfo) -> Any:
    """Return a parameter's start value as the FMU declares it, typed (None: no start)."""
    if info.start is None:
        return None
    if info.type == "Real":
        return float(info.start)
    if info.type in ("Integer", "Enumeration"):
        return int(info.start)
    if info.type == "Boolean":
        return str(info.start).strip().lower() in ("true", "1")
    return info.start


def _signal_source(loop: _Loop, name: str, at: At,
                   descriptions: Mapping[str, FMUDescription]) -> tuple[_Component,
                                                                         dict[str, Any]]:
    """Return the SignalSource component the annotation names (at ``at``), and its source."""
    by_key = {c.key: c for c in loop.components}
    comp = by_key.get(name)
    if comp is None:
        raise at.error(f"names no component of the SSD (components: {', '.join(by_key)})",
                       name)
    desc = descriptions[comp.source]
    if desc.model_identifier != SOURCE_FMU:
        raise at.error(f"component {name!r} is no {SOURCE_FMU} FMU "
                       f"({Path(comp.source).name})", name)
    values = {v.name: _start_value(v) for v in desc.variables.values()
              if v.causality == "parameter"}
    values.update({var: value for var, (value, _) in loop.parameters[name].items()})
    try:
        return comp, source_spec(values)
    except (KeyError, ValueError) as exc:
        raise comp.at.error(f"the {SOURCE_FMU} parameters give no source: "
                            f"{one_line(exc)}") from None


def _restore_sources(loop: _Loop, note: Note, descriptions: Mapping[str, FMUDescription]
                     ) -> dict[str, tuple[dict[str, Any], At]]:
    """Turn the SignalSource components the annotation names back into scenario sources.

    Each becomes ``[sources.NAME]`` with the shape its parameter values give (the SSD's,
    over the FMU's start values), and the connections from its output ``y`` start at the
    source; the component leaves the loop.

    Returns
    -------
    dict of str to (spec, place)
        Source name → its ``[sources.NAME]`` spec and the component it was.
    """
    found: dict[str, tuple[dict[str, Any], At]] = {}
    for name, at in note.sources.items():
        comp, spec = _signal_source(loop, name, at, descriptions)
        found[name] = (spec, comp.at)
    loop.components = [c for c in loop.components if c.key not in found]
    loop.connections = [(_source_end(start, found), end, scale, offset, at)
                        for start, end, scale, offset, at in loop.connections]
    return found


def _restore_held(loop: _Loop, note: Note, descriptions: Mapping[str, FMUDescription]
                  ) -> None:
    """Give the inputs the annotation's constant SignalSources hold their values again.

    The export connects an input nothing drives to a constant source of the value it runs
    with; here the input gets that value (through the connection's transformation) as a
    parameter, and the constant source and its connections leave the loop.
    """
    for name, at in note.held.items():
        comp, spec = _signal_source(loop, name, at, descriptions)
        if spec["kind"] != "constant":
            raise at.error(f"holds an input, but its {SOURCE_FMU} is a {spec['kind']}, "
                           f"not a constant", name)
        _, place = loop.parameters[name].get("value", (None, comp.at))
        kept = []
        for start, end, scale, offset, link in loop.connections:
            if start != f"{name}.y":
                kept.append((start, end, scale, offset, link))
                continue
            target, _, var = end.partition(".")
            value = (1.0 if scale is None else scale) * spec["value"] + offset
            loop.parameters[target][var] = (value, place)
        loop.connections = kept
        loop.components = [c for c in loop.components if c.key != name]


def _source_end(start: str, sources: Mapping[str, Any]) -> str:
    """``r`` for ``r.y``, the output of a SignalSource that is source ``r`` again."""
    name = start.removesuffix(".y")
    return name if name in sources else start


def _apply_note_components(loop: _Loop, note: Note) -> None:
    """Check the annotation's components; name the connections' ends by their ports.

    A port's signal is the port (its column, the name the metrics and the figure use), so
    a connection at a variable that a port names is written at the port.
    """
    keys = [c.key for c in loop.components]
    for name, at in note.components.items():
        if name not in keys:
            raise at.error(f"names no component of the SSD (components: {', '.join(keys)})",
                           name)
    port_of = {f"{comp}.{var}": f"{comp}.{port}" for comp, ports in note.ports.items()
               for port, (var, _) in ports.items()}
    loop.connections = [(port_of.get(start, start), port_of.get(end, end), scale, offset, at)
                        for start, end, scale, offset, at in loop.connections]


# -- the scenario text ----------------------------------------------------------------------

def _comment(text: str) -> str:
    """Make text safe in a TOML comment: one line, no control characters."""
    return "".join(c if c.isprintable() else "?" for c in " ".join(text.split()))


def _fmu_text(path: Path, base: Path | None) -> str:
    if base is not None:
        try:
            return Path(os.path.relpath(path, base)).as_posix()
        except ValueError:  # another drive
            pass
    return path.resolve().as_posix()


def _scenario_text(structure: _Structure, loop: _Loop, fmus: Mapping[str, Path],
                   base: Path | None, step: float, step_from: str, source: Path,
                   origins: dict[str, tuple[str, str]],
                   sources: Mapping[str, tuple[dict[str, Any], At]]) -> str:
    """Write the flattened loop (and twodof's annotation) as a scenario file; fill ``origins``."""
    note = structure.note
    lines = [*_header_lines(structure, source, origins),
             *_simulation_lines(structure, step, step_from, origins),
             *_component_lines(loop, fmus, base, note, origins)]
    for name, (spec, at) in sources.items():
        origins[f"sources.{name}"] = (at.file, at.where)
        lines += ["", f"[sources.{toml_key(name)}]  # ssd:Component {name!r} ({SOURCE_FMU})",
                  *(f"{toml_key(k)} = {_toml_any(v)}" for k, v in spec.items())]
    for i, (start, end, scale, offset, at) in enumerate(loop.connections):
        origins[f"connections[{i}]"] = (at.file, at.where)
        lines += ["", "[[connections]]", f"from = {toml_string(start)}",
                  f"to = {toml_string(end)}"]
        if scale is not None:
            lines.append(f"scale = {toml_value(scale)}")
        if offset != 0.0:
            lines.append(f"offset = {toml_value(offset)}")
    if note is not None:
        lines += _note_lines(note, structure, origins)
    text = "\n".join(lines) + "\n"
    tomllib.loads(text)  # what we write must read back
    return text


def _toml_any(value: Any) -> str:
    """Write a TOML value, or an array of them."""
    if isinstance(value, list | tuple):
        return f"[{', '.join(toml_value(v) for v in value)}]"
    return toml_value(value)


def _origin(origins: dict[str, tuple[str, str]], key: str, at: At) -> None:
    origins[key] = (at.file, at.where)


def _header_lines(structure: _Structure, source: Path,
                  origins: dict[str, tuple[str, str]]) -> list[str]:
    """Write the comment, ``title``, ``description`` and ``record`` at the top."""
    ssd = SSD_NAME if source.suffix.lower() == ".ssp" else source.name
    note = structure.note
    lines = [_comment(f"# Imported by twodof {__version__} from the SSP {source.name} ({ssd}: "
                      f"system {structure.root.name!r}).")]
    if note is None:
        lines += ["# SSP 1.0 says nothing of metrics or cases: add [metrics] and [cases.NAME] "
                  "tables",
                  "# here (see the shipped scenarios). Roles are unknown: every component is "
                  "'other'."]
        top = {"title": structure.name or source.stem, "description": structure.description}
    else:
        lines += [f"# The case, its metrics, figure, roles and sources: twodof's annotation "
                  f"({CASE_ANNOTATION}).",
                  "# The loop: the SSD (run in the SSP tools' parallel order)."]
        given = note.tables.get("", {})
        top = {key: given[key][0] for key in ("title", "description") if key in given}
        top.setdefault("title", structure.name or source.stem)
        for key, (_, at) in given.items():
            _origin(origins, key, at)
    lines.append("")
    lines += [f"{key} = {toml_string(value)}" for key, value in top.items() if value]
    if note is not None and note.record:
        lines.append(f"record = {_toml_any([signal for signal, _ in note.record])}")
        for i, (_, at) in enumerate(note.record):
            _origin(origins, f"record[{i}]", at)
    return lines


def _simulation_lines(structure: _Structure, step: float, step_from: str,
                      origins: dict[str, tuple[str, str]]) -> list[str]:
    """Write ``[simulation]``: the SSD's experiment and step, the annotation's limits."""
    lines = ["", "[simulation]", f"step = {toml_value(step)}  # {_comment(step_from)}",
             f"stop_time = {toml_value(structure.stop)}"]
    if structure.start != 0.0:
        lines.append(f"start_time = {toml_value(structure.start)}")
    lines.append('order = "jacobi"  # SSP tools step every FMU from the previous exchange')
    experiment = structure.at_experiment
    origins.update({"simulation.stop_time": (experiment.file,
                                             experiment.attr("stopTime").where),
                    "simulation.start_time": (experiment.file,
                                              experiment.attr("startTime").where),
                    "simulation.connections": (structure.root.at.file,
                                               f"{structure.root.at.where}/ssd:Connections")})
    limits = structure.note.limits if structure.note is not None else {}
    if limits:
        lines.append("limits = { " + ", ".join(f"{toml_string(signal)} = {toml_value(bound)}"
                                               for signal, (bound, _) in limits.items()) + " }")
        for signal, (_, at) in limits.items():
            _origin(origins, f"simulation.limits.{signal}", at)
    return lines


def _component_lines(loop: _Loop, fmus: Mapping[str, Path], base: Path | None,
                     note: Note | None, origins: dict[str, tuple[str, str]]) -> list[str]:
    """Write one ``[fmus.NAME]`` table per component: FMU, role, ports, period, values."""
    lines: list[str] = []
    for comp in loop.components:
        key = f"fmus.{comp.key}"
        origins[key] = (comp.at.file, comp.at.where)
        lines += ["", f"[{key}]"]
        if len(comp.path) > 2 or comp.key != comp.path[-1]:
            lines.insert(len(lines) - 1,
                         _comment(f"# ssd:Component {'.'.join(comp.path[1:])!r}"))
        role, role_at = note.roles.get(comp.key, ("other", None)) if note else ("other", None)
        lines += [f"fmu = {toml_string(_fmu_text(fmus[comp.source], base))}",
                  f"role = {toml_string(role)}"]
        if role_at is not None:
            _origin(origins, f"{key}.role", role_at)
        ports = note.ports.get(comp.key, {}) if note else {}
        if ports:
            lines.append("ports = { " + ", ".join(f"{toml_key(port)} = {toml_string(var)}"
                                                  for port, (var, _) in ports.items()) + " }")
            for port, (_, at) in ports.items():
                _origin(origins, f"{key}.ports.{port}", at)
        if comp.key in loop.periods:
            period, at = loop.periods[comp.key]
            lines.append(f"period = {toml_value(period)}  # osp:StepSizeHint")
            origins[f"{key}.period"] = (at.file, at.where)
        values = loop.parameters[comp.key]
        if values:
            lines.append(f"[{key}.parameters]")
            for name, (value, at) in values.items():
                lines.append(f"{toml_key(name)} = {toml_value(value)}")
                origins[f"{key}.parameters.{name}"] = (at.file, at.attr("value").where)
    return lines


def _note_lines(note: Note, structure: _Structure,
                origins: dict[str, tuple[str, str]]) -> list[str]:
    """Write the annotation's tables (``[metrics]``, ``[plot]`` ...), ``[cases.NAME]``."""
    lines: list[str] = []
    for table in ("metrics", "analysis", "paper", "plot", "plot.units"):
        if table not in note.tables:
            continue
        if table in note.places:
            _origin(origins, table, note.places[table])
        lines += ["", f"[{table}]"]
        for key, (value, at) in note.tables[table].items():
            lines.append(f"{toml_key(key)} = {_toml_any(value)}")
            _origin(origins, f"{table}.{key}", at)
    name = toml_key(note.case)
    _origin(origins, f"cases.{note.case}", note.places.get("cases", note.at))
    description = note.description[0] if note.description else structure.description
    lines += ["", f"[cases.{name}]"]
    if description:
        lines.append(f"description = {toml_string(description)}")
    return lines


# -- public API -----------------------------------------------------------------------------

def _base_step(structure: _Structure, step: float | None) -> tuple[float, str, At | None]:
    """Return the base step [s] and where it came from: the caller, OSP or OMSimulator."""
    if step is not None:
        return float(step), "--step", None
    osp, oms = structure.step, structure.root.step
    if osp is not None and oms is not None and not math.isclose(osp[0], oms[0],
                                                                 rel_tol=1e-9):
        raise osp[1].error(f"contradicts the OMSimulator step {oms[0]:g} s at "
                           f"{oms[1].where}", osp[0])
    chosen = osp or oms
    if chosen is None:
        raise ConfigError(
            "no step size: SSP 1.0 has none; add the OSP annotation (ssd:DefaultExperiment/"
            "ssd:Annotations/ssc:Annotation type=\"com.opensimulationplatform\" with "
            "osp:Algorithm/osp:FixedStepAlgorithm baseStepSize) or the OMSimulator one "
            "(oms:FixedStepMaster stepSize), or give --step",
            file=structure.root.at.file)
    return chosen[0], chosen[1].where, chosen[1]


def _describe(members: Sequence[str], fmus: dict[str, Path],
              structure: _Structure) -> dict[str, FMUDescription]:
    descriptions = {}
    for member in members:
        try:
            descriptions[member] = FMUDescription(fmus[member])
        except FMULoadError as exc:
            comp = next(c for s in _all_systems(structure.root)
                        for c in s.components.values() if c.source == member)
            raise comp.at.error(f"{member}: {one_line(exc)}") from None
    return descriptions


def read_ssp(path: Path | str, resources: Path | None, base: Path | None,
             step: float | None = None) -> SspImport:
    """Read an SSP and turn it into a scenario; extract its FMUs into ``resources``.

    Parameters
    ----------
    path : Path or str
        An ``.ssp`` archive, or a ``.ssd`` file with its resources beside it.
    resources : Path or None
        Directory to extract the FMUs into (``resources/X.fmu`` of the archive becomes
        ``<resources>/X.fmu``); ``None`` for a bare SSD: the FMUs are used where they are.
    base : Path or None
        Directory the scenario file will be in: FMU paths are written relative to it
        (``None``: absolute paths).
    step : float, optional
        Base step [s]; overrides the SSD's annotations, and is required without them.

    Returns
    -------
    SspImport
        The scenario text and what it holds.

    Raises
    ------
    ConfigError
        One line naming the file and the element: a broken archive, XML that is not
        well-formed, a missing resource, anything the importer does not support.
    """
    path = Path(path)
    if path.suffix.lower() not in SSP_SUFFIXES:
        raise ConfigError("an SSP is an .ssp archive or an .ssd file", file=str(path))
    package = _Package(path)
    try:
        structure = _Reader(package).structure()
        h, step_from, _ = _base_step(structure, step)
        if not (math.isfinite(h) and h > 0):
            raise ConfigError("the base step must be a finite number > 0", key=step_from,
                              value=h, file=structure.root.at.file)
        members = sorted({c.source for s in _all_systems(structure.root)
                          for c in s.components.values()})
        if not members:
            raise structure.root.at.error("no ssd:Component to run")
        fmus = {m: package.place(m, resources) for m in members}
    finally:
        package.close()
    descriptions = _describe(members, fmus, structure)
    loop = _Flattener(structure, descriptions).flatten(h)
    note = structure.note
    sources = _restore_sources(loop, note, descriptions) if note is not None else {}
    if note is not None:
        _restore_held(loop, note, descriptions)
        _apply_note_components(loop, note)
    origins: dict[str, tuple[str, str]] = {}
    text = _scenario_text(structure, loop, fmus, base, h, step_from, path, origins, sources)
    if step_from != "--step":
        origins["simulation.step"] = (structure.root.at.file, step_from)
    return SspImport(text, path, {c.key: ".".join(c.path[1:]) for c in loop.components},
                     len(loop.connections), h, structure.start, structure.stop, step_from,
                     fmus, loop.ignored, origins, note.case if note is not None else None,
                     sorted(sources))


def _located(exc: ConfigError, imported: SspImport) -> ConfigError:
    """Report a check's error on the generated scenario where the SSP says it."""
    key = exc.key or ""
    bare = key.split(") ", 1)[1] if key.startswith("(case ") else key
    matches = [k for k in imported.origins
               if bare == k or bare.startswith((f"{k}.", f"{k}["))]
    if not matches:
        return ConfigError(exc.reason, key=exc.key, value=exc.value,
                           file=f"{imported.source} (as imported)")
    file, where = imported.origins[max(matches, key=len)]
    return ConfigError(exc.reason, key=where, value=exc.value, file=file)


def _check(toml: Path, imported: SspImport, fmu_dir: Path | str | None,
           overrides: Mapping[str, Any] | None, backend: str | None) -> Any:
    """Load and resolve the generated scenario and run every check of a run on it."""
    from twodof.scenario.loading import load_scenario
    from twodof.scenario.resolve import resolve_scenario
    from twodof.scenario.runner import check_scenario

    try:
        scenario = resolve_scenario(load_scenario(toml, fmu_dir, overrides, backend=backend))
        check_scenario(scenario)
    except ConfigError as exc:
        raise _located(exc, imported) from None
    return scenario


def _warn_ignored(imported: SspImport) -> None:
    if imported.ignored:
        _log.warning("%s: parameter values that name no variable, ignored as SSP 1.0 says: "
                     "%s", imported.source, "; ".join(imported.ignored))


def _scenario_name(path: Path) -> str:
    """Name the scenario after the SSP (a bare ``SystemStructure.ssd``: its directory)."""
    if path.suffix.lower() == ".ssd" and path.stem == "SystemStructure":
        return path.resolve().parent.name or path.stem
    return path.stem


def convert_ssp(path: Path | str, out_toml: Path | str, resources_dir: Path | str | None = None,
                step: float | None = None) -> SspImport:
    """Write an SSP as a scenario file, its FMUs into a folder beside it, checked.

    Parameters
    ----------
    path : Path or str
        The ``.ssp`` archive or ``.ssd`` file.
    out_toml : Path or str
        The scenario file to write (``.toml``); written only once the scenario passes
        every check of a run.
    resources_dir : Path or str, optional
        Where the FMUs go (default ``<out_toml stem>_resources`` beside it); the scenario
        names them relative to its own directory.
    step : float, optional
        Base step [s] (required when the SSD has no step annotation).

    Returns
    -------
    SspImport
        The scenario text and what it holds.

    Raises
    ------
    ConfigError
        One line: see :func:`read_ssp`; and a bad output path.
    """
    out = Path(out_toml)
    if out.suffix != ".toml":
        raise ConfigError("a scenario file must end in .toml", key="-o", value=str(out))
    if out.is_dir():
        raise ConfigError("is a directory; give the scenario's file name (NAME.toml)",
                          key="-o", value=str(out))
    make_directory(out.parent, "-o", what="the scenario's directory")
    resources = Path(resources_dir) if resources_dir is not None else \
        out.parent / f"{out.stem}_resources"
    fresh = not resources.exists()  # made here: removed again if the import fails
    trial = out.with_name(f".{out.stem}.import-{os.getpid()}.toml")
    try:
        imported = read_ssp(path, resources, out.parent, step)
        write_text(trial, imported.text)
        _check(trial, imported, None, None, None)
        trial.replace(out)
    except BaseException as exc:
        if fresh:
            remove_path(resources)
        if isinstance(exc, OSError) and not isinstance(exc, TwodofError):
            raise ConfigError(f"cannot write: {exc.strerror or exc}", file=str(out)) from None
        raise
    finally:
        trial.unlink(missing_ok=True)
    _warn_ignored(imported)
    return imported


def import_ssp(path: Path | str, out_toml: Path | str | None = None,
               resources_dir: Path | str | None = None, step: float | None = None
               ) -> Path | str:
    """Import an SSP archive as a twodof scenario.

    Parameters
    ----------
    path : Path or str
        The ``.ssp`` archive, or a ``.ssd`` file with its resources beside it.
    out_toml : Path or str, optional
        The scenario file to write; the FMUs go to ``<stem>_resources/`` beside it (or to
        ``resources_dir``), named relative to it. Without it, the scenario's text is
        returned, naming ``<SSP stem>_resources/...`` (or ``resources_dir``, absolute).
    resources_dir : Path or str, optional
        Where to extract the FMUs.
    step : float, optional
        Base step [s]; overrides the SSD's step annotations, required without them.

    Returns
    -------
    Path or str
        The scenario file written, or (no ``out_toml``) the scenario's TOML text.

    Raises
    ------
    ConfigError
        One line naming the file and the SSD element: anything the importer refuses, a
        broken archive or XML, a missing resource, or a loop the master rejects.
    """
    if out_toml is not None:
        convert_ssp(path, out_toml, resources_dir, step)
        return Path(out_toml)
    return _checked_text(Path(path), None if resources_dir is None else Path(resources_dir),
                         step)


def _checked_text(path: Path, resources: Path | None, step: float | None) -> str:
    """Return the scenario text of an SSP, checked in a scratch directory then removed.

    The FMUs go to ``resources`` (named by absolute paths), or to the scratch directory
    (named ``<stem>_resources/...``, relative to where the text will be saved).
    """
    scratch = new_extraction_dir()
    try:
        if resources is None:
            folder, base = scratch / f"{_scenario_name(path)}_resources", scratch
        else:
            folder, base = make_directory(resources, what="the resources directory"), None
        imported = read_ssp(path, folder, base, step)
        toml = scratch / "scenario.toml"
        write_text(toml, imported.text)
        _check(toml, imported, None, None, None)
    finally:
        remove_path(scratch)
        OWN_DIRS.discard(scratch)
    _warn_ignored(imported)
    return imported.text


def load_ssp(path: Path | str, fmu_dir: Path | str | None = None,
             overrides: Mapping[str, Any] | None = None, backend: str | None = None,
             step: float | None = None) -> Any:
    """Load an SSP straight into a scenario (``twodof run x.ssp``).

    The result is a :class:`~twodof.scenario.loading.Scenario`.

    The FMUs and the generated scenario file go to a temporary directory of this process
    (:func:`twodof.cosim.extraction.new_extraction_dir`), removed when it exits; a bare
    SSD's FMUs are used where they are.

    Parameters
    ----------
    path : Path or str
        The ``.ssp`` archive or ``.ssd`` file.
    fmu_dir : Path or str, optional
        Directory of built-in FMUs (only for overrides naming them).
    overrides : mapping, optional
        ``name → value`` as for :func:`twodof.scenario.loading.load_scenario`.
    backend : {"native", "python"}, optional
        As for :func:`twodof.scenario.loading.load_scenario`.
    step : float, optional
        Base step [s]; overrides the SSD's, required when it has none.

    Returns
    -------
    Scenario
        One case, ``base``; ``name`` is the SSP's stem, resolved (its FMUs are the
        extracted files), every check of a run passed.

    Raises
    ------
    ConfigError
        One line naming the file and the SSD element.
    """
    path = Path(path)
    scratch = new_extraction_dir()
    resources = None if path.suffix.lower() == ".ssd" else scratch / "resources"
    imported = read_ssp(path, resources, scratch, step)
    toml = scratch / f"{_scenario_name(path)}.toml"
    write_text(toml, imported.text)
    scenario = _check(toml, imported, fmu_dir, overrides, backend)
    _warn_ignored(imported)
    return scenario

