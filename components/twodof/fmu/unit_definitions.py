"""SI unit definitions written into every FMU's ``UnitDefinitions``.

Each unit maps to the exponents of the FMI 2.0 ``BaseUnit`` (kg, m, s, A, K, mol, cd, rad)
and to optional display units ``(name, factor)`` with ``display = factor · value``. The
units of :data:`UNITS` carry display units; any other name composed of SI units the way
theirs are (``rad/V``, ``kg.m2/s``, ``rad/(V.s2)``) is read by :func:`unit_definition`, so
a component registered from outside twodof needs no entry here.
"""

from __future__ import annotations

import math
import re
from typing import NamedTuple

__all__ = ["UNITS", "UnitDef", "unit_definition"]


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


#: The FMI 2.0 base units, in the order ``<BaseUnit>`` writes them.
_BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

#: The units a composed name may be built of: the base units and a few derived SI units.
_SYMBOLS: dict[str, dict[str, int]] = {
    **{base: {base: 1} for base in _BASE},
    "V": _VOLT,
    "N": {"kg": 1, "m": 1, "s": -2},
    "J": {"kg": 1, "m": 2, "s": -2},
    "W": {"kg": 1, "m": 2, "s": -3},
    "Ohm": {"kg": 1, "m": 2, "s": -3, "A": -2},
    "Hz": {"s": -1},
}

_FACTOR = re.compile(r"([A-Za-z]+)(-?[0-9]+)?")


def _product(text: str, sign: int, exponents: dict[str, int]) -> bool:
    """Add ``sign`` times the exponents of ``a.b2.c`` to ``exponents``; False if unreadable."""
    for factor in text.split("."):
        match = _FACTOR.fullmatch(factor)
        if match is None or match.group(1) not in _SYMBOLS:
            return False
        power = sign * int(match.group(2) or 1)
        for base, e in _SYMBOLS[match.group(1)].items():
            exponents[base] = exponents.get(base, 0) + power * e
    return True


def unit_definition(name: str) -> UnitDef:
    """Return the definition of the unit ``name``: from :data:`UNITS`, else composed.

    Parameters
    ----------
    name : str
        A key of :data:`UNITS`, or a product of SI units with integer powers, optionally
        divided by one unit or a parenthesized product: ``rad/V``, ``N.m.s2``,
        ``rad/(V.s2)``, ``1/s``. The units are the base units (kg, m, s, A, K, mol, cd,
        rad) and V, N, J, W, Ohm, Hz.

    Returns
    -------
    UnitDef
        Base-unit exponents (zeros left out, in ``<BaseUnit>`` order) and the display
        units (none for a composed name).

    Raises
    ------
    ValueError
        One line naming the unit, if it is neither in the table nor composed of SI units.
    """
    if name in UNITS:
        return UNITS[name]
    numerator, slash, denominator = name.partition("/")
    if denominator.startswith("(") and denominator.endswith(")"):
        denominator = denominator[1:-1]
    exponents: dict[str, int] = {}
    readable = (numerator == "1" or _product(numerator, 1, exponents)) and (
        not slash or _product(denominator, -1, exponents))
    if not readable or not name:
        raise ValueError(f"unit {name!r} is not a product of SI units (kg, m, s, A, K, mol, "
                         f"cd, rad, V, N, J, W, Ohm, Hz) such as 'rad/V' or 'rad/(V.s2)'")
    return UnitDef({base: exponents[base] for base in _BASE if exponents.get(base)})
