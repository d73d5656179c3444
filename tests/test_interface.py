"""Interface tables: one declaration per component, read by slaves, designs and FMUs."""

from __future__ import annotations

import importlib
import inspect
import re
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import fields
from pathlib import Path

import pytest

from twodof.fmu.builder import BUILTIN_FMUS
from twodof.models import belt, components, preview, qube, switching
from twodof.models.interface import Input, Interface, Local, Output, Parameter
from twodof.studies.belt.hinf_design import design_belt
from twodof.studies.catalog import apply_design

ROOT = Path(__file__).resolve().parent.parent
COMPONENTS = ROOT / "components" / "twodof"


def _slave(name: str) -> type:
    module = importlib.import_module(f"twodof.fmu.slaves.{BUILTIN_FMUS[name][:-3]}")
    return getattr(module, name)


MODEL_MODULES = [p.stem for p in (COMPONENTS / "models").glob("*.py")]


@pytest.mark.parametrize("name", list(BUILTIN_FMUS))
def test_every_slave_takes_its_table_from_its_model(name: str) -> None:
    cls = _slave(name)
    table = cls.interface()
    assert table is cls.table and table.name == name
    owners = [m for m in MODEL_MODULES
              if getattr(importlib.import_module(f"twodof.models.{m}"), "INTERFACE", None)
              is table]
    assert len(owners) == 1, owners


@pytest.mark.parametrize("name", list(components.COMPONENTS))
def test_one_name_per_component_model_slave_c_file_and_fmu(name: str) -> None:
    # the model class, the slave class, the table and the FMU share the name; the slave
    # script and the C file are named from it by one rule
    module = importlib.import_module(f"twodof.models.{components.COMPONENTS[name]}")
    model = getattr(module, name)
    assert inspect.isclass(model) and module.INTERFACE.name == name
    assert _slave(name).__name__ == name and _slave(name).table is module.INTERFACE
    assert BUILTIN_FMUS[name] == components.slave_script(name)
    assert (COMPONENTS / "fmu" / "slaves" / components.slave_script(name)).is_file()
    assert (COMPONENTS / "native" / components.native_source(name)).is_file()


@pytest.mark.parametrize("name", list(components.COMPONENTS))
def test_every_model_steps_by_its_inputs_then_h(name: str) -> None:
    # one calling convention for plants and controllers: step(<inputs in table order>, h);
    # a source has no inputs and no state: its output is a function of time, output(t)
    module = importlib.import_module(f"twodof.models.{components.COMPONENTS[name]}")
    if not module.INTERFACE.inputs:
        output = getattr(module, name).output
        assert list(inspect.signature(output).parameters) == ["self", "t"]
        return
    step = getattr(module, name).step
    names = list(inspect.signature(step).parameters)
    assert names == ["self", *(i.name for i in module.INTERFACE.inputs), "h"]
    assert inspect.signature(step).return_annotation in (None, "None")


def test_file_stems_follow_the_naming_rule() -> None:
    assert [components.snake_name(n) for n in components.COMPONENTS] == [
        "qube_servo2", "pd_controller", "cnf_controller", "belt_servo_plant",
        "switching2dof_controller", "arm_robot_plant", "preview_controller", "fault_injector",
        "signal_source"]
    slaves = {p.name for p in (COMPONENTS / "fmu" / "slaves").glob("twodof_*.py")}
    assert slaves == {components.slave_script(n) for n in components.COMPONENTS}


def test_value_references_follow_the_declaration_order() -> None:
    table = Interface("X", parameters=(Parameter("p", start=1.0, minimum=0.0),),
                      outputs=(Output("y", resolution="p"),),
                      local_variables=(Local("z"),))
    assert [(v.vr, v.name, v.causality) for v in table.variables()] == [
        (0, "p", "parameter"), (1, "y", "output"), (2, "y_exact", "local"),
        (3, "z", "local")]
    with pytest.raises(ValueError, match="declared twice"):
        Interface("X", parameters=(Parameter("a"),), local_variables=(Local("a"),)
                  ).variables()


@pytest.mark.fmu
@pytest.mark.parametrize("name", list(BUILTIN_FMUS))
def test_built_fmu_declares_exactly_the_table(name: str, fmu_dir: Path) -> None:
    with zipfile.ZipFile(fmu_dir / f"{name}.fmu") as zf:
        root = ET.fromstring(zf.read("modelDescription.xml"))
    declared = [(int(v.get("valueReference")), v.get("name"), v.get("causality"))
                for v in root.iter("ScalarVariable")]
    table = _slave(name).interface()
    assert declared == [(v.vr, v.name, v.causality) for v in table.variables()]


def test_the_belt_nominal_model_is_one_fact() -> None:
    # the plant's rigid limit, the controller's P_n and the design all use the same numbers
    gains = switching.SwitchingGains.__dataclass_fields__
    assert (gains["Kt_n"].default, gains["J_n"].default, gains["B_n"].default) == \
        (belt.KT_NOMINAL, belt.J_NOMINAL, belt.B_NOMINAL)
    table = switching.INTERFACE
    assert (table.start("Kt_n"), table.start("J_n"), table.start("B_n")) == \
        (belt.KT_NOMINAL, belt.J_NOMINAL, belt.B_NOMINAL)
    plant = belt.INTERFACE
    assert plant.start("J_m") + plant.start("J_l") == belt.J_NOMINAL
    assert plant.start("i_max") == -plant.start("i_min") == belt.CURRENT_LIMIT
    assert pytest.approx(belt.TORQUE_LIMIT / belt.KT_NOMINAL, abs=5e-3) == belt.CURRENT_LIMIT
    assert apply_design("belt_2dof", {})["J_n"] == belt.J_NOMINAL
    assert design_belt().Pn is not None


def test_vector_sizes_come_from_the_tables() -> None:
    assert len(switching.INTERFACE.vector("K.num")) == switching.K_LENGTH
    assert len(switching.INTERFACE.vector("K.den")) == switching.K_LENGTH
    assert len(preview.INTERFACE.vector("ff.num")) == preview.N_TAPS
    assert len(preview.INTERFACE.vector("ff.den")) == preview.N_DEN
    assert len(preview.INTERFACE.vector("phi")) == preview.L


def test_qube_table_i_is_written_once() -> None:
    for f in fields(qube.QubeParameters):
        assert qube.INTERFACE.start(f.name) == f.default


@pytest.mark.parametrize(("pattern", "home"), [
    (r"\b0\.0046\b", "models/belt.py"),   # J of P_n (seed 000)
    (r"\b37\.94\b", "models/belt.py"),    # current limit (seed 000)
    (r"\b0\.0248\b", "models/qube.py"),  # r_d (seed 002, Table I)
    (r"\b8\.4\b", "models/qube.py"),      # R_m (seed 002, Table I)
])
def test_paper_numbers_stand_in_one_source_file(pattern: str, home: str) -> None:
    places = []
    for path in COMPONENTS.rglob("*.py"):
        for line in path.read_text().splitlines():
            code = line.split("#")[0]
            if re.search(pattern, code) and '"""' not in code and "``" not in code:
                places.append(str(path.relative_to(COMPONENTS)))
    assert set(places) <= {home}, places


def test_with_starts_renames_and_checks_the_values() -> None:
    from twodof.models import pd

    tuned = pd.INTERFACE.with_starts("PD_for_plant", {"Kp": 2.5, "omega_f": 400.0}, "tuned")
    assert tuned.name == "PD_for_plant" and tuned.description == "tuned"
    assert tuned.start("Kp") == 2.5 and tuned.start("omega_f") == 400.0
    assert tuned.start("Kd") == pd.INTERFACE.start("Kd")  # the rest unchanged
    assert [v.name for v in tuned.variables()] == [v.name for v in pd.INTERFACE.variables()]
    for name, values, message in [
        ("9lives", {}, "must be an ASCII identifier"),
        ("PD_x", {"Kq": 1.0}, "PDController has no parameter 'Kq'"),
        ("PD_x", {"Kp": float("nan")}, "PDController.Kp = nan is not a finite number"),
        ("PD_x", {"omega_f": 0.0}, r"PDController.omega_f = 0.0 is outside \[1e-12, None\]"),
    ]:
        with pytest.raises(ValueError, match=message):
            pd.INTERFACE.with_starts(name, values)


def test_fmi3_arrays_gather_complete_uniform_parameter_groups() -> None:
    """A complete, uniform matrix of parameters is one FMI 3.0 array; anything else stays scalar.

    The CNF gains ``K[1]`` (V/rad) and ``K[2]`` (V.s/rad) differ in unit, so one array could not
    declare both: they stay scalars, with their FMI 2.0 names and value references.
    """
    from twodof.models.interface import fmi3_variables

    table = Interface(
        name="Matrices",
        parameters=(*(Parameter(f"A[{i},{j}]", "1/s", "", 0.0) for i in (1, 2) for j in (1, 2, 3)),
                    Parameter("b[1]", "1"), Parameter("b[3]", "1"),  # b[2] missing: scalars
                    Parameter("g[1]", "V"), Parameter("g[2]", "A")),  # two units: scalars
        inputs=(Input("u", "V"),),
        local_variables=(Local("x[1]"), Local("x[2]")),  # signals stay scalars
    )
    found = {v.name: (v.vr, v.dimensions, v.size) for v in fmi3_variables(table)}
    assert found == {"A": (0, (2, 3), 6), "b[1]": (6, (), 1), "b[3]": (7, (), 1),
                     "g[1]": (8, (), 1), "g[2]": (9, (), 1), "u": (10, (), 1),
                     "x[1]": (11, (), 1), "x[2]": (12, (), 1)}
    array = next(v for v in fmi3_variables(table) if v.name == "A")
    assert [e.name for e in array.elements] == [f"A[{i},{j}]" for i in (1, 2) for j in (1, 2, 3)]
    assert (array.fmi3_type, array.causality) == ("Float64", "parameter")
    from twodof.models import cnf
    assert ([v.name for v in fmi3_variables(cnf.INTERFACE)]
            == [v.name for v in cnf.INTERFACE.variables()])
