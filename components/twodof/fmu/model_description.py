"""``modelDescription.xml`` of a component, written from its interface table.

Both backends write it with this one function, so the pythonfmu FMU and the native FMU of
a component declare the same variables with the same value references, units, ranges and
start values: units on every Real, ``initial="exact"`` outputs with start values, empty
output ``dependencies`` (outputs change only in ``fmi2DoStep``; nothing feeds through) and
``InitialUnknowns`` for the calculated parameters.
"""

from __future__ import annotations

import uuid
from collections.abc import Mapping, Sequence
from xml.etree.ElementTree import Element, SubElement, tostring

from .. import __version__ as twodof_version
from ..models.interface import Interface, InterfaceVariable, Parameter, xml_number
from .unit_definitions import unit_definition

__all__ = ["LOG_CATEGORIES", "model_description", "variable_attributes",
           "write_categories_and_experiment", "write_units"]

#: Log categories of every twodof FMU (the names pythonfmu uses, so both backends agree).
LOG_CATEGORIES: dict[str, str] = {
    "logStatusWarning": "Log messages with fmi2Warning status.",
    "logStatusDiscard": "Log messages with fmi2Discard status.",
    "logStatusError": "Log messages with fmi2Error status.",
    "logStatusFatal": "Log messages with fmi2Fatal status.",
    "logAll": "Log all messages.",
}


def model_description(interface: Interface, *, generation_tool: str,
                      log_categories: Mapping[str, str] | None = None,
                      source_files: Sequence[str] = ()) -> Element:
    """Write the complete ``modelDescription.xml`` tree of a component.

    Parameters
    ----------
    interface : Interface
        The component's table.
    generation_tool : str
        The ``generationTool`` attribute (names the backend).
    log_categories : mapping, optional
        Category name → description (default :data:`LOG_CATEGORIES`).
    source_files : sequence of str
        C files under ``sources/`` to list in ``<SourceFiles>`` (native FMUs).

    Returns
    -------
    xml.etree.ElementTree.Element
        The root. Its GUID is a UUID-5 of the description itself; the builder replaces it
        by one over the whole FMU content. No generation date is written, so the same
        sources give the same file.
    """
    root = Element("fmiModelDescription", {
        "fmiVersion": "2.0",
        "modelName": interface.name,
        "guid": "",
        "description": interface.description,
        "author": "twodof developers",
        "version": twodof_version,
        "license": "MIT",
        "generationTool": generation_tool,
        "variableNamingConvention": "structured",
        "numberOfEventIndicators": "0",
    })
    options = {
        "modelIdentifier": interface.name,
        "needsExecutionTool": "false",
        "canHandleVariableCommunicationStepSize": xml_number(interface.variable_step),
        "canInterpolateInputs": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "true",
        "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true",
    }
    cosim = SubElement(root, "CoSimulation", options)
    if source_files:
        files = SubElement(cosim, "SourceFiles")
        for name in source_files:
            SubElement(files, "File", {"name": name})
    variables = interface.variables()
    write_units(root, variables)
    write_categories_and_experiment(root, interface,
                                    LOG_CATEGORIES if log_categories is None else log_categories)
    node = SubElement(root, "ModelVariables")
    for var in variables:
        node.append(_variable_xml(var))
    _write_structure(root, variables)
    root.set("guid", "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, tostring(root, "unicode"))) + "}")
    return root


def write_categories_and_experiment(root: Element, interface: Interface,
                                    categories: Mapping[str, str]) -> None:
    """Write ``<LogCategories>`` and, if the table has a default step, ``<DefaultExperiment>``.

    Both FMI versions write the two the same way, in this order after the units.
    """
    node = SubElement(root, "LogCategories")
    for name, text in categories.items():
        SubElement(node, "Category", {"name": name, "description": text})
    if interface.default_step is not None:
        SubElement(root, "DefaultExperiment",
                   {"startTime": "0.0", "stepSize": repr(interface.default_step)})


def write_units(root: Element, variables: Sequence[InterfaceVariable]) -> None:
    """Write ``<UnitDefinitions>``: every unit a Real (Float64) variable of ``variables`` uses."""
    used = sorted({v.spec.unit for v in variables if v.type == "Real" and v.spec.unit})
    node = SubElement(root, "UnitDefinitions")
    for name in used:
        unit = SubElement(node, "Unit", {"name": name})
        definition = unit_definition(name)
        SubElement(unit, "BaseUnit", {k: str(e) for k, e in definition.base.items()})
        for display, factor in definition.display:
            SubElement(unit, "DisplayUnit", {"name": display, "factor": repr(factor)})


def variable_attributes(var: InterfaceVariable, name: str,
                        start: str) -> tuple[dict[str, str], dict[str, str]]:
    """Return the XML attributes of a variable: those of the variable, those of its type.

    One rule for both FMI versions (FMI 3.0 writes the two sets on one element): name, value
    reference, description, causality, variability and ``initial``; a Real's unit, a
    parameter's declared range, and ``start`` (text given by the caller) unless calculated.
    """
    spec = var.spec
    attrs = {
        "name": name,
        "valueReference": str(var.vr),
        "description": spec.description,
        "causality": var.causality,
        "variability": var.variability,
    }
    if var.initial is not None:
        attrs["initial"] = var.initial
    type_attrs: dict[str, str] = {}
    if var.type == "Real" and spec.unit:
        type_attrs["unit"] = spec.unit
    if isinstance(spec, Parameter):
        if spec.minimum is not None:
            type_attrs["min"] = xml_number(spec.minimum)
        if spec.maximum is not None:
            type_attrs["max"] = xml_number(spec.maximum)
    if var.initial != "calculated":
        type_attrs["start"] = start
    return attrs, type_attrs


def _variable_xml(var: InterfaceVariable) -> Element:
    attrs, type_attrs = variable_attributes(var, var.spec.name, xml_number(var.spec.start))
    node = Element("ScalarVariable", attrs)
    SubElement(node, var.type, type_attrs)
    return node


def _write_structure(root: Element, variables: Sequence[InterfaceVariable]) -> None:
    structure = SubElement(root, "ModelStructure")
    outputs = [v for v in variables if v.causality == "output"]
    if outputs:
        node = SubElement(structure, "Outputs")
        for v in outputs:
            SubElement(node, "Unknown", {"index": str(v.vr + 1), "dependencies": ""})
    initial = [v for v in variables if v.initial == "calculated"]
    # The schema wants at least one Unknown in InitialUnknowns: omit it when empty
    # (all outputs are initial="exact", so only calculated parameters belong here).
    if initial:
        index = {v.name: v.vr + 1 for v in variables}
        node = SubElement(structure, "InitialUnknowns")
        for v in initial:
            deps = " ".join(str(index[d]) for d in v.depends)
            SubElement(node, "Unknown", {"index": str(v.vr + 1), "dependencies": deps})
