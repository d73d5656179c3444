"""Ranges as a person writes them (:mod:`twodof.results.ranges`), in the FMU reference and ``info``.

The interface tables write "strictly positive" as a tiny inclusive minimum (``1e-300``,
``1e-12``); the documentation's FMU pages and ``twodof info`` print ``> 0`` for it, and
every other range the way it would be written by hand.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

from twodof.fmu.builder import BUILTIN_FMUS
from twodof.models.components import interface
from twodof.results.ranges import number_text, range_text

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "components" / "docs" / "_ext"))

from docgen_fmus import HEADER, variable_rows  # the generator, from the docs' _ext


@pytest.mark.parametrize(("minimum", "maximum", "written"), [
    (None, None, "any"),
    (-math.inf, math.inf, "any"),
    (1e-300, None, "> 0"),
    (1e-12, None, "> 0"),
    (0.0, None, "≥ 0"),
    (0, None, "≥ 0"),
    (-1, None, "≥ −1"),
    (2.5, None, "≥ 2.5"),
    (None, 10, "≤ 10"),
    (None, -1e-12, "< 0"),
    (None, 0.0, "≤ 0"),
    (-15.0, 15.0, "[−15, 15]"),
    (0, 3, "[0, 3]"),
    (1e-300, 0.5, "(0, 0.5]"),
    (-2.0, -1e-300, "[−2, 0)"),
    (1e-300, math.inf, "> 0"),
    (4.0, 4.0, "= 4"),
])
def test_range_text(minimum: float | None, maximum: float | None, written: str) -> None:
    assert range_text(minimum, maximum) == written


@pytest.mark.parametrize(("value", "written"), [
    (15.0, "15"), (-15.0, "−15"), (0.0091, "0.0091"), (64.8, "64.8"), (2.5e6, "2.5e6"),
    (1e6, "1e6"), (1e-12, "1e−12"), (-0.0, "0"), (math.inf, "∞"), (-math.inf, "−∞"),
    (1.0 / 3.0, "0.333333"),
])
def test_number_text(value: float, written: str) -> None:
    assert number_text(value) == written


def test_the_fmu_reference_writes_each_parameter_range_with_range_text() -> None:
    column = HEADER.index("range")
    printed = set()
    for fmu in BUILTIN_FMUS:
        table = interface(fmu)
        params = {p.name: p for p in table.parameters}
        clipped = {i.name for i in table.inputs if i.limits}
        for var, row in zip(table.variables(), variable_rows(fmu), strict=True):
            cell = row[column].replace("\\", "")  # reST escapes removed
            if var.name in params and var.type != "Boolean":
                spec = params[var.name]
                assert cell == range_text(spec.minimum, spec.maximum), (fmu, var.name)
                printed.add(cell)
            elif var.name in clipped:
                assert cell.startswith("clipped to "), (fmu, var.name)
            else:
                assert cell == "", (fmu, var.name)
    assert {"> 0", "< 0", "≥ 0", "any", "[0, 3]"} <= printed
    assert not any("e-" in cell or "300" in cell for cell in printed)  # no 1e-300 left
