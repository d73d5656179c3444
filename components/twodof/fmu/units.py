"""SI unit definitions written into every FMU's ``UnitDefinitions``.

Each unit maps to the exponents of the FMI 2.0 ``BaseUnit`` (kg, m, s, A, K, mol, cd, rad)
and to optional display units ``(name, factor)`` with ``display = factor · value``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

__all__ = ["UNITS", "UnitDef"]


class UnitDef(NamedTuple):
    """One FMI unit: base-unit exponents and display units."""

    base: dict[str, int]
    display: tuple[tuple[str, float], ...] = ()


_VOLT = {"kg": 1, "m": 2, "s": -3, "A": -1}

UNITS: dict[str, UnitDef] = {
    "1": UnitDef({}),
    "s": UnitDef({"s": 1}, (("ms", 1e3),)),
    "1/s": UnitDef({"s": -1}),
    "Hz": UnitDef({"s": -1}),
    "1/s2": UnitDef({"s": -2}),
    "1/rad": UnitDef({"rad": -1}),
    "rad": UnitDef({"rad": 1}, (("deg", 180.0 / math.pi),)),
    "rad/s": UnitDef({"rad": 1, "s": -1}, (("rpm", 30.0 / math.pi),)),
    "rad/s2": UnitDef({"rad": 1, "s": -2}),
    "V": UnitDef(_VOLT),
    "A": UnitDef({"A": 1}),
    "Ohm": UnitDef({"kg": 1, "m": 2, "s": -3, "A": -2}),
    "kg": UnitDef({"kg": 1}),
    "m": UnitDef({"m": 1}),
    "kg.m2": UnitDef({"kg": 1, "m": 2}),
    "N.m": UnitDef({"kg": 1, "m": 2, "s": -2}),
    "N.m/A": UnitDef({"kg": 1, "m": 2, "s": -2, "A": -1}),
    "V.s/rad": UnitDef({"kg": 1, "m": 2, "s": -2, "A": -1, "rad": -1}),
    "V/rad": UnitDef({"kg": 1, "m": 2, "s": -3, "A": -1, "rad": -1}),
    "rad/(V.s2)": UnitDef({"kg": -1, "m": -2, "s": 1, "A": 1, "rad": 1}),
    "N.m/rad": UnitDef({"kg": 1, "m": 2, "s": -2, "rad": -1}),
    "N.m.s/rad": UnitDef({"kg": 1, "m": 2, "s": -1, "rad": -1}),
    "A.s/rad": UnitDef({"A": 1, "s": 1, "rad": -1}),
    "A/rad": UnitDef({"A": 1, "rad": -1}),
}
