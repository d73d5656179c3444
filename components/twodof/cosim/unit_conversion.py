"""Unit conversions between two FMUs' ports, from their ``UnitDefinitions``.

FMI 2.0 defines a unit by its SI base-unit exponents (kg, m, s, A, K, mol, cd, rad) and
``value_SI = factor · value + offset``. Two ports whose units have the same exponents
measure the same dimension, and a value ``x`` in the source unit is

    ``(f_s x + o_s − o_t) / f_t``

in the target unit: scale ``f_s / f_t`` and offset ``(o_s − o_t) / f_t`` (deg → rad: scale
π/180; rpm → rad/s: π/30; °C → K: offset 273.15). A unit that an FMU names but does not
define has no known dimension: only its name can be compared.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

__all__ = ["BASE_UNITS", "UnitDefinition", "UnitDimensionError", "convert_units",
           "unit_definitions"]

#: The FMI 2.0 ``BaseUnit`` exponents, in the standard's order.
BASE_UNITS: tuple[str, ...] = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


class UnitDimensionError(ValueError):
    """Two units measure different dimensions (no scale/offset maps one onto the other)."""


@dataclass(frozen=True)
class UnitDefinition:
    """One unit of an FMU: ``value_SI = factor · value + offset`` in base units ``exponents``.

    Attributes
    ----------
    name : str
        As the model description spells it (``deg``).
    exponents : tuple of int, shape (8,)
        Exponents of :data:`BASE_UNITS`.
    factor, offset : float
        Conversion to the SI unit of those exponents.
    """

    name: str
    exponents: tuple[int, ...]
    factor: float = 1.0
    offset: float = 0.0

    @property
    def dimension(self) -> str:
        """The base units as text: ``kg.m2.s-3.A-1`` for volt, ``rad`` for degree, ``1``."""
        terms = [symbol if e == 1 else f"{symbol}{e}"
                 for symbol, e in zip(BASE_UNITS, self.exponents, strict=True) if e]
        return ".".join(terms) or "1"

    def to_si(self, value: float) -> float:
        """``value`` in this unit → the SI unit of its dimension."""
        return self.factor * value + self.offset


def unit_definitions(units: Iterable[Any]) -> dict[str, UnitDefinition]:
    """Read fmpy's ``modelDescription.unitDefinitions`` into :class:`UnitDefinition` objects.

    A unit without a ``BaseUnit`` element has no known dimension and is left out.
    """
    table = {}
    for unit in units:
        base = getattr(unit, "baseUnit", None)
        if base is None:
            continue
        exponents = tuple(int(getattr(base, s) or 0) for s in BASE_UNITS)
        factor = float(base.factor if base.factor is not None else 1.0)
        offset = float(base.offset if base.offset is not None else 0.0)
        table[unit.name] = UnitDefinition(unit.name, exponents, factor, offset)
    return table


def convert_units(source: UnitDefinition | None,
                  target: UnitDefinition | None) -> tuple[float, float] | None:
    """Scale and offset taking a value in ``source``'s unit to ``target``'s.

    Parameters
    ----------
    source, target : UnitDefinition or None
        The two ports' units; ``None`` for a unit the FMU does not define.

    Returns
    -------
    (float, float) or None
        ``(scale, offset)`` with ``target = scale · source + offset``; ``None`` when either
        unit is undefined (the conversion is unknown).

    Raises
    ------
    UnitDimensionError
        Both are defined and measure different dimensions.
    """
    if source is None or target is None:
        return None
    if source.exponents != target.exponents:
        raise UnitDimensionError(f"{source.name!r} is {source.dimension} and {target.name!r} "
                                 f"is {target.dimension}")
    if not (math.isfinite(source.factor) and math.isfinite(target.factor)
            and target.factor != 0.0):
        raise UnitDimensionError(f"{target.name!r} or {source.name!r} has a factor that is "
                                 f"zero or not finite")
    return (source.factor / target.factor, (source.offset - target.offset) / target.factor)
