"""The FMI 3.0 model description: schema-valid for every component, the FMI 2.0 layout kept."""

from __future__ import annotations

import zipfile
from pathlib import Path
from xml.dom.minidom import parseString
from xml.etree.ElementTree import tostring

import pytest
from fmpy.model_description import read_model_description
from fmpy.validation import validate_fmu

from twodof.fmu.component_model import component_interface
from twodof.fmu.model_description3 import fmi3_build_description, fmi3_model_description
from twodof.models.components import COMPONENTS
from twodof.models.interface import Derived, Input, Interface, Output, Parameter, fmi3_variables

MATRIX_TABLE = Interface(
    name="Matrices",
    parameters=tuple(Parameter(f"A[{i},{j}]", "1/s", "state matrix", float(10 * i + j))
                     for i in (1, 2) for j in (1, 2, 3)),
    derived=(Derived("gain", "1", "from A", depends_on=("A[1,1]", "A[2,3]")),),
    inputs=(Input("u", "V", "command"),),
    outputs=(Output("y", "rad", "measured", discrete=True),),
)


def _written(table: Interface, folder: Path) -> Path:
    """Write an FMU holding only the description: enough for fmpy's schema and rule checks."""
    root = fmi3_model_description(table, generation_tool="test", instantiation_token="{token}")
    path = folder / f"{table.name}.fmu"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("modelDescription.xml",
                         parseString(tostring(root, "UTF-8")).toprettyxml(encoding="UTF-8"))
    return path


@pytest.mark.parametrize("name", sorted(COMPONENTS))
def test_every_component_has_a_valid_fmi3_description(name: str, tmp_path: Path) -> None:
    """The schema and rules hold (fmpy); names and value references are FMI 2.0's."""
    table = component_interface(name)
    path = _written(table, tmp_path)
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path), validate=True)
    assert md.fmiVersion == "3.0" and md.instantiationToken == "{token}"
    declared = {v.name: (v.valueReference, tuple(int(d.start) for d in v.dimensions))
                for v in md.modelVariables if v.causality != "independent"}
    layout = fmi3_variables(table)
    assert declared == {v.name: (v.vr, v.dimensions) for v in layout}
    elements = sorted((e.name, e.vr) for v in layout for e in v.elements)
    assert elements == sorted((v.name, v.vr) for v in table.variables())  # every FMI 2.0 one
    (independent,) = [v for v in md.modelVariables if v.causality == "independent"]
    assert independent.valueReference == len(table.variables())


def test_a_uniform_matrix_is_one_array_with_row_major_starts(tmp_path: Path) -> None:
    """``A[i,j]`` is one Float64 array of dimensions 2×3, starts row-major, its vr A[1,1]'s."""
    path = _written(MATRIX_TABLE, tmp_path)
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path), validate=True)
    (matrix,) = [v for v in md.modelVariables if v.name == "A"]
    assert matrix.valueReference == 0
    assert [int(d.start) for d in matrix.dimensions] == [2, 3]
    assert matrix.start.split() == ["11.0", "12.0", "13.0", "21.0", "22.0", "23.0"]
    (unknown,) = md.initialUnknowns
    assert unknown.variable.name == "gain" and [d.name for d in unknown.dependencies] == ["A"]


def test_the_build_description_lists_the_sources() -> None:
    """sources/buildDescription.xml names every C file for the model identifier."""
    root = fmi3_build_description(MATRIX_TABLE, ["a.c", "b.c"])
    (config,) = root.iter("BuildConfiguration")
    assert config.get("modelIdentifier") == "Matrices"
    assert [f.get("name") for f in root.iter("SourceFile")] == ["a.c", "b.c"]
