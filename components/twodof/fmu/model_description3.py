"""FMI 3.0 ``modelDescription.xml`` of a component, written from its interface table.

The FMI 3.0 twin of :mod:`twodof.fmu.model_description`, for both backends (the pythonfmu3
FMU and the native FMU). It declares the layout of
:func:`twodof.models.interface.fmi3_variables`: the FMI 2.0 variables under the same names
and value references, typed ``Float64``/``Int32``/``Boolean``, with complete uniform groups of
parameters as arrays (``<Dimension start="n"/>``, start values row-major, space separated).
FMI 3.0's independent variable (``time``) comes first, under the value reference after all
others (:func:`~twodof.models.interface.fmi3_time_variable`). Everything the FMI 2.0
description says holds here too: units on every Float64, declared
ranges, ``initial="exact"`` outputs with start values, outputs depending on nothing (they change
only in ``fmi3DoStep``) and the calculated parameters as initial unknowns.

FMI 3.0 lists source files in ``sources/buildDescription.xml``, not in the model
description: :func:`fmi3_build_description` writes it for the native FMUs.

No clocks: every twodof FMU is a plain Co-Simulation FMU without event mode (see
``docs/native.md`` for why the sampled controllers declare none).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from xml.etree.ElementTree import Element, SubElement

from .. import __version__ as twodof_version
from ..models.interface import (
    Fmi3Variable,
    Interface,
    InterfaceVariable,
    Local,
    fmi3_time_variable,
    fmi3_variables,
    xml_number,
)
from .model_description import LOG_CATEGORIES as FMI2_LOG_CATEGORIES
from .model_description import variable_attributes, write_categories_and_experiment, write_units

__all__ = ["LOG_CATEGORIES", "fmi3_build_description", "fmi3_model_description"]

#: Log categories of every FMI 3.0 twodof FMU: FMI 2.0's names, the statuses FMI 3.0's.
LOG_CATEGORIES: dict[str, str] = {name: text.replace("fmi2", "fmi3")
                                  for name, text in FMI2_LOG_CATEGORIES.items()}


def fmi3_model_description(interface: Interface, *, generation_tool: str,
                           instantiation_token: str,
                           source_files: Sequence[str] = (),
                           log_categories: Mapping[str, str] | None = None) -> Element:
    """Write the complete FMI 3.0 ``modelDescription.xml`` tree of a component.

    Parameters
    ----------
    interface : Interface
        The component's table.
    generation_tool : str
        The ``generationTool`` attribute (names the backend).
    instantiation_token : str
        The ``instantiationToken``: the GUID of the component's FMI 2.0 FMU.
    source_files : sequence of str
        Ignored here (FMI 3.0 lists them in ``buildDescription.xml``:
        :func:`fmi3_build_description`); accepted so both versions' writers take one call.
    log_categories : mapping, optional
        Category name → description (default :data:`LOG_CATEGORIES`: the names of FMI 2.0's,
        so one C layer and one slave log both).

    Returns
    -------
    xml.etree.ElementTree.Element
        The root. No generation date is written, so the same sources give the same file.
    """
    del source_files  # FMI 3.0: sources/buildDescription.xml
    root = Element("fmiModelDescription", {
        "fmiVersion": "3.0",
        "modelName": interface.name,
        "instantiationToken": instantiation_token,
        "description": interface.description,
        "author": "twodof developers",
        "version": twodof_version,
        "license": "MIT",
        "generationTool": generation_tool,
        "variableNamingConvention": "structured",
    })
    SubElement(root, "CoSimulation", {
        "modelIdentifier": interface.name,
        "needsExecutionTool": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canGetAndSetFMUState": "true",
        "canSerializeFMUState": "true",
        "canHandleVariableCommunicationStepSize": xml_number(interface.variable_step),
        "canReturnEarlyAfterIntermediateUpdate": "false",
        "hasEventMode": "false",
        "providesIntermediateUpdate": "false",
    })
    variables = fmi3_variables(interface)
    time_name, time_vr = fmi3_time_variable(interface)
    time = InterfaceVariable(time_vr, Local(time_name, "s"), "local", None)
    write_units(root, [time, *(e for v in variables for e in v.elements)])
    write_categories_and_experiment(root, interface,
                                    LOG_CATEGORIES if log_categories is None else log_categories)
    node = SubElement(root, "ModelVariables")
    SubElement(node, "Float64", {"name": time.name, "valueReference": str(time.vr),
                                 "description": "simulation time", "causality": "independent",
                                 "variability": "continuous", "unit": "s"})
    for var in variables:
        node.append(_variable_xml(var))
    _write_structure(root, variables)
    return root


def fmi3_build_description(interface: Interface, source_files: Sequence[str]) -> Element:
    """Write ``sources/buildDescription.xml``: how to compile the native FMU's sources.

    Parameters
    ----------
    interface : Interface
        The component's table (its name is the model identifier).
    source_files : sequence of str
        The C files under ``sources/`` (every include resolves in that one folder).

    Returns
    -------
    xml.etree.ElementTree.Element
        The root ``fmiBuildDescription``.
    """
    root = Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    config = SubElement(root, "BuildConfiguration", {"modelIdentifier": interface.name})
    files = SubElement(config, "SourceFileSet", {"language": "C99"})
    for name in source_files:
        SubElement(files, "SourceFile", {"name": name})
    SubElement(files, "IncludeDirectory", {"name": "."})  # in the set: fmi3BuildDescription.xsd
    return root


def _start_text(var: Fmi3Variable) -> str:
    return " ".join(xml_number(e.spec.start) for e in var.elements)


def _variable_xml(var: Fmi3Variable) -> Element:
    attrs, type_attrs = variable_attributes(var.first, var.name, _start_text(var))
    attrs.update(type_attrs)
    node = Element(var.fmi3_type, attrs)
    for extent in var.dimensions:
        SubElement(node, "Dimension", {"start": str(extent)})
    return node


def _write_structure(root: Element, variables: Sequence[Fmi3Variable]) -> None:
    structure = SubElement(root, "ModelStructure")
    for var in variables:
        if var.causality == "output":
            SubElement(structure, "Output", {"valueReference": str(var.vr), "dependencies": ""})
    owner = {e.name: v.vr for v in variables for e in v.elements}
    for var in variables:
        if var.first.initial == "calculated":
            deps = sorted({owner[name] for e in var.elements for name in e.depends})
            SubElement(structure, "InitialUnknown",
                       {"valueReference": str(var.vr),
                        "dependencies": " ".join(str(vr) for vr in deps)})
