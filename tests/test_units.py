"""Unit conversions from the FMUs' unitDefinitions: derived, checked, and warned about.

Tier 1 checks :func:`twodof.cosim.unit_conversion.convert_units` against the closed-form factors;
tier 3 builds loops over our QUBE and PD FMUs whose model descriptions are rewritten to
declare degrees and rpm (units are metadata: the binaries are unchanged), so the master's
resolved conversion can be compared with the one the units imply, exactly.
"""

from __future__ import annotations

import math
import re
import zipfile
from pathlib import Path

import pytest

from log_capture import twodof_warnings
from twodof.cosim.master import Component, Connection, Loop, Master
from twodof.cosim.signals import Constant
from twodof.cosim.unit_conversion import UnitDefinition, UnitDimensionError, convert_units
from twodof.errors import ConfigError
from twodof.fmu import unit_definitions as units
from twodof.fmu.unit_definitions import UNITS, unit_definition

DEG = UnitDefinition("deg", (0, 0, 0, 0, 0, 0, 0, 1), math.pi / 180)
RAD = UnitDefinition("rad", (0, 0, 0, 0, 0, 0, 0, 1))
RPM = UnitDefinition("rpm", (0, 0, -1, 0, 0, 0, 0, 1), math.pi / 30)
RAD_S = UnitDefinition("rad/s", (0, 0, -1, 0, 0, 0, 0, 1))
DEG_C = UnitDefinition("degC", (0, 0, 0, 0, 1, 0, 0, 0), 1.0, 273.15)
KELVIN = UnitDefinition("K", (0, 0, 0, 0, 1, 0, 0, 0))
VOLT = UnitDefinition("V", (1, 2, -3, -1, 0, 0, 0, 0))


# -- tier 1: the conversion itself -----------------------------------------------------------

def test_same_dimension_converts_by_the_unit_factors_and_offsets() -> None:
    # closed forms: 1 deg = pi/180 rad, 1 rpm = pi/30 rad/s, T[K] = T[degC] + 273.15
    assert convert_units(DEG, RAD) == (math.pi / 180, 0.0)
    assert convert_units(RAD, DEG) == (180 / math.pi, 0.0)
    assert convert_units(RPM, RAD_S) == (math.pi / 30, 0.0)
    assert convert_units(DEG_C, KELVIN) == (1.0, 273.15)
    scale, offset = convert_units(KELVIN, DEG_C)
    assert (scale, offset) == (1.0, -273.15)
    # deg -> rpm-free round trip: rad -> deg -> rad is the identity to rounding
    s1, _ = convert_units(RAD, DEG)
    s2, _ = convert_units(DEG, RAD)
    assert s1 * s2 == pytest.approx(1.0, rel=1e-15)


def test_different_dimensions_and_unknown_units() -> None:
    with pytest.raises(UnitDimensionError, match=r"'deg' is rad and 'V' is kg.m2.s-3.A-1"):
        convert_units(DEG, VOLT)
    with pytest.raises(UnitDimensionError, match=r"'rpm' is s-1\.rad and 'rad' is rad"):
        convert_units(RPM, RAD)
    assert convert_units(None, RAD) is None
    assert convert_units(DEG, None) is None



def test_a_composed_unit_name_reads_as_the_table_writes_it(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # every unit of the table, read from its name alone, has the table's exponents: the
    # same rule reads a name no table lists (a registered component's rad/V)
    table = dict(UNITS)
    for name, unit in table.items():
        assert unit_definition(name) is unit
    monkeypatch.setattr(units, "UNITS", {})
    for name, unit in table.items():
        assert unit_definition(name).base == unit.base, name
    assert unit_definition("rad/V").base == {"kg": -1, "m": -2, "s": 3, "A": 1, "rad": 1}
    assert list(unit_definition("rad.m/V").base) == ["kg", "m", "s", "A", "rad"]  # FMI order
    assert unit_definition("W.s/J").base == {}


@pytest.mark.parametrize("name", ["", "furlong", "rad/", "V//s", "m^2", "rad/(V.s2", "1/1"])
def test_a_unit_name_that_is_no_product_of_si_units_is_one_line(name: str) -> None:
    with pytest.raises(ValueError, match=rf"^unit {re.escape(repr(name))} is not a product of "
                                         r"SI units \(kg, .*\) such as 'rad/V'"):
        unit_definition(name)

# -- tier 3: the master applies, refuses and warns ----------------------------------------------

_UNIT_XML = {
    "deg": '<Unit name="deg"><BaseUnit rad="1" factor="0.017453292519943295"/></Unit>',
    "rpm": '<Unit name="rpm"><BaseUnit s="-1" rad="1" factor="0.10471975511965977"/></Unit>',
}


def _with_units(source: Path, target: Path, units: dict[str, str | None],
                define: tuple[str, ...] = ("deg", "rpm")) -> Path:
    """Copy an FMU, giving variables other units (``None``: no unit) and defining ``define``."""
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(target, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                for name, unit in units.items():
                    pattern = (rf'(<ScalarVariable name="{re.escape(name)}"[^>]*>\s*<Real)'
                               rf'([^/]*?) unit="[^"]*"')
                    declared = f' unit="{unit}"' if unit else ""
                    text, n = re.subn(pattern, lambda m, d=declared: m[1] + m[2] + d, text,
                                      count=1)
                    assert n == 1, name
                text = text.replace("<UnitDefinitions>",
                                    "<UnitDefinitions>" + "".join(_UNIT_XML[u] for u in define))
                data = text.encode()
            dst.writestr(item, data)
    return target


@pytest.fixture(scope="module")
def deg_plant(fmu_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Return the native QUBE with its angle declared in degrees and its speed in rpm."""
    out = tmp_path_factory.mktemp("units")
    return _with_units(fmu_dir / "native" / "QubeServo2.fmu", out / "QubeServo2.fmu",
                       {"theta": "deg", "omega": "rpm"})


def _loop(plant: Path, fmu_dir: Path, **conn: object) -> Loop:
    return Loop(
        components=[Component("controller", fmu_dir / "native" / "PDController.fmu",
                              "controller", 1e-3),
                    Component("plant", plant, "plant", 1e-3)],
        connections=[Connection("r", "controller.r"),
                     Connection("plant.theta", "controller.y", key="feedback", **conn),
                     Connection("controller.u", "plant.v_m")],
        step=1e-3, stop_time=0.01, sources={"r": Constant(0.0)})


@pytest.mark.fmu
def test_the_master_applies_the_unit_conversion(deg_plant: Path, fmu_dir: Path) -> None:
    master = Master(_loop(deg_plant, fmu_dir))
    feedback = next(c for c in master.connections if c.key == "feedback")
    assert (feedback.scale, feedback.offset) == (0.017453292519943295, 0.0)  # as declared
    # a stated scale that agrees is accepted; an offset alone keeps the derived scale and
    # shifts the datum in the target's unit
    agreed = Master(_loop(deg_plant, fmu_dir, scale=math.pi / 180))
    assert next(c for c in agreed.connections if c.key == "feedback").scale == pytest.approx(
        math.pi / 180, rel=1e-15)
    shifted = Master(_loop(deg_plant, fmu_dir, offset=-0.2))
    conn = next(c for c in shifted.connections if c.key == "feedback")
    assert (conn.scale, conn.offset) == (0.017453292519943295, -0.2)
    # the run uses it: the controller sees theta in rad (the rewritten units sit over the
    # unchanged binary, whose value the declaration now calls degrees)
    frame = Master(Loop(
        components=[Component("controller", fmu_dir / "native" / "PDController.fmu",
                              "controller", 1e-3, {"Kp": 2.0, "Kd": 0.0, "b": 1.0}),
                    Component("plant", deg_plant, "plant", 1e-3)],
        connections=[Connection("r", "controller.r"),
                     Connection("plant.theta", "controller.y"),
                     Connection("controller.u", "plant.v_m")],
        step=1e-3, stop_time=0.05, sources={"r": Constant(1.0)})).run()
    # u_k = Kp (b r - y_k) with y_k the plant's theta at t_k converted to rad; the record's
    # row k + 1 holds the u computed at t_k (row 0: the output before the first step)
    y_rad = frame["plant.theta"].to_numpy() * math.pi / 180
    u = frame["controller.u"].to_numpy()
    assert abs(y_rad).max() > 1e-3  # the plant moved, so the check sees the scale
    assert u[1:] == pytest.approx(2.0 * (1.0 - y_rad[:-1]), rel=1e-12)


@pytest.mark.fmu
def test_a_contradicting_scale_is_refused_naming_both(deg_plant: Path, fmu_dir: Path) -> None:
    with pytest.raises(ConfigError) as info:
        Master(_loop(deg_plant, fmu_dir, scale=1.0))
    message = str(info.value)
    assert "\n" not in message
    assert re.search(r"feedback.scale = 1.0: scale = 1.0 contradicts the units: "
                     r"'plant.theta' is in 'deg' and 'controller.y' in 'rad', which their "
                     r"unitDefinitions convert with scale 0.01745329252", message), message


@pytest.mark.fmu
def test_different_dimensions_need_an_explicit_conversion(deg_plant: Path,
                                                          fmu_dir: Path) -> None:
    loop = _loop(deg_plant, fmu_dir)
    wrong = Loop(components=loop.components, step=loop.step, stop_time=loop.stop_time,
                 sources=loop.sources,
                 connections=[*loop.connections[:2],
                              Connection("plant.theta", "plant.v_m", key="wrong")])
    with pytest.raises(ConfigError, match=r"unit mismatch: 'plant.theta' is in 'deg' and "
                                          r"'plant.v_m' in 'V', different dimensions \('deg' "
                                          r"is rad and 'V' is kg.m2.s-3.A-1\)"):
        Master(wrong)
    # stated, it is accepted as the conversion (the user's word)
    Master(Loop(components=loop.components, step=loop.step, stop_time=loop.stop_time,
                sources=loop.sources,
                connections=[*loop.connections[:2],
                             Connection("plant.theta", "plant.v_m", key="wrong", scale=2.0)]))


@pytest.mark.fmu
def test_an_undefined_unit_needs_an_explicit_conversion(fmu_dir: Path, tmp_path: Path) -> None:
    plant = _with_units(fmu_dir / "native" / "QubeServo2.fmu", tmp_path / "QubeServo2.fmu",
                        {"theta": "deg"}, define=())
    with pytest.raises(ConfigError, match=r"the FMUs do not define 'deg', so state the "
                                          r"conversion"):
        Master(_loop(plant, fmu_dir))


@pytest.mark.fmu
def test_ports_without_a_unit_get_one_warning_line(fmu_dir: Path, tmp_path: Path) -> None:
    plant = _with_units(fmu_dir / "native" / "QubeServo2.fmu", tmp_path / "QubeServo2.fmu",
                        {"theta": None, "v_m": None}, define=())

    with twodof_warnings() as messages:
        Master(_loop(plant, fmu_dir))
        Master(_loop(plant, fmu_dir))  # again: no second line for the same ports
    lines = [m for m in messages if "without a unit" in m]
    assert lines == ["connected ports without a unit (no unit check or conversion): "
                     "plant.theta, plant.v_m"]
