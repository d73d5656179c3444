"""FMU reference: a page per built-in FMU, generated from its interface table.

The variables are those of :meth:`twodof.models.interface.Interface.variables`, the list
both backends write into ``modelDescription.xml`` (value references in that order): the
declared parameters, calculated parameters, inputs, outputs and locals, plus the applied
value of each actuating input and the exact value of each quantized output. So the page
lists what a host sees, without building an FMU.
"""

from __future__ import annotations

from docgen_rst import heading, list_table, literal, text

from twodof.fmu.builder import BUILTIN_FMUS
from twodof.models.components import COMPONENTS, interface, native_source, slave_script
from twodof.models.interface import InterfaceVariable, Parameter, xml_number
from twodof.results.ranges import range_text

__all__ = ["fmu_pages", "table_id", "variable_rows"]

HEADER = ("variable", "vr", "causality", "type", "unit", "start", "range", "description")


def table_id(fmu: str) -> str:
    """Return the HTML id of the variable table of FMU ``fmu`` on its page."""
    return f"variables-{fmu.lower()}"


def _range(var: InterfaceVariable, limits: dict[str, tuple[str, str]]) -> str:
    """Return a parameter's declared range or an input's clipping limits, as reST.

    ``> 0``, ``[0, 3]``, ``any`` (:func:`twodof.results.ranges.range_text`); empty for a Boolean
    and for the variables that are neither.
    """
    spec = var.spec
    if isinstance(spec, Parameter) and var.type != "Boolean":
        return text(range_text(spec.minimum, spec.maximum))
    if var.name in limits:
        low_name, high_name = limits[var.name]
        return f"clipped to {literal(low_name)} … {literal(high_name)}"
    return ""


def variable_rows(fmu: str) -> list[tuple[str, ...]]:
    """Return one table row per variable of FMU ``fmu``, as reST cells (see ``HEADER``)."""
    table = interface(fmu)
    limits = {i.name: i.limits for i in table.inputs if i.limits}
    rows = []
    for var in table.variables():
        spec = var.spec
        unit = (literal(spec.unit) if spec.unit else "none") if var.type == "Real" else ""
        start = "calculated" if var.initial == "calculated" else literal(xml_number(spec.start))
        description = text(spec.description)
        if spec.equation:
            description += f" ({text(spec.equation)})"
        rows.append((literal(var.name), str(var.vr), var.causality, var.type, unit, start,
                     _range(var, limits), description))
    return rows


def _fmu_page(fmu: str) -> str:
    table = interface(fmu)
    module = f"twodof.models.{COMPONENTS[fmu]}"
    page = heading(fmu, 0)
    page += text(table.description) + "\n\n"
    step = "none" if table.default_step is None else f"{table.default_step!r} s"
    page += (f"* model: :mod:`{module}` (the interface table ``INTERFACE`` and the model "
             "class)\n"
             f"* files: ``{fmu}.fmu`` (pythonfmu, slave script "
             f"``twodof/fmu/slaves/{slave_script(fmu)}``) and ``native/{fmu}.fmu`` (C99, "
             f"``twodof/native/{native_source(fmu)}``)\n"
             f"* default communication step: {step}\n"
             f"* variables: {len(table.variables())}\n\n")
    page += list_table(HEADER, variable_rows(fmu), table_id(fmu),
                       widths=(14, 4, 10, 7, 8, 9, 12, 36))
    return page


def _index_page() -> str:
    page = heading("FMU reference", 0)
    page += ("Every built-in FMU with every variable it declares: causality, type, unit, "
             "start value, range and description, generated from the interface tables of "
             ":mod:`twodof.models` when the documentation is built. Both implementations of "
             "a component (pythonfmu and native C99) declare exactly these variables, with "
             "these value references (vr). ``twodof info FMU`` prints the same for any FMU "
             "file. Ranges read as written: ``> 0`` is strictly positive (the model "
             "description's ``min`` is then a tiny positive number, FMI's bounds being "
             "inclusive), ``any`` has no bound.\n\n")
    rows = []
    for fmu in BUILTIN_FMUS:
        table = interface(fmu)
        step = "" if table.default_step is None else f"{table.default_step!r}"
        rows.append((f":doc:`{fmu}`", text(table.description), step,
                     str(len(table.variables()))))
    page += list_table(("FMU", "description", "default step [s]", "variables"), rows,
                       "builtin-fmus", widths=(20, 60, 10, 10))
    page += ".. toctree::\n   :hidden:\n\n" + "".join(f"   {fmu}\n" for fmu in BUILTIN_FMUS)
    return page


def fmu_pages() -> dict[str, str]:
    """Return the FMU reference: file name → reST (``index.rst`` and one page per FMU)."""
    pages = {f"{fmu}.rst": _fmu_page(fmu) for fmu in BUILTIN_FMUS}
    pages["index.rst"] = _index_page()
    return pages
