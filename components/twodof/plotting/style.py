"""Plot conventions shared by every twodof figure: styles by case family, display units, overlaps.

Pure functions on names and arrays (no matplotlib), so the rules are tested on their own:

* **Case families.** A case name ends in a *variant* token when that last ``_``-token ends
  at least two case names and removing it leaves another case's name (``cnf_1khz`` and
  ``pd_1khz`` beside ``cnf`` and ``pd``; ``heaviest_5V`` beside ``heaviest``). A case takes
  its colour from its family (the name without the variant) and its line style from the
  variant, so one controller keeps one colour across sample rates or loads.
* **Display units.** A signal is drawn in its own unit unless a scenario asks for the
  paper's (``rpm`` for a speed in ``rad/s``); :data:`CONVERSIONS` lists what converts.
* **Coinciding curves.** Cases whose curves differ by less than a fraction of the panel's
  range hide one another; :func:`coinciding` finds the groups for a caption line.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

__all__ = ["COINCIDE_FRACTION", "CONVERSIONS", "LINE_STYLES", "coinciding", "convert", "families"]

#: Line styles by variant: the base case solid, then these in the order variants appear.
LINE_STYLES = ("-", "--", ":", "-.")

#: Display unit → (unit it converts from, factor): value_display = factor · value.
CONVERSIONS: dict[str, tuple[str, float]] = {
    "rpm": ("rad/s", 60.0 / (2.0 * math.pi)),
    "deg": ("rad", 180.0 / math.pi),
    "deg/s": ("rad/s", 180.0 / math.pi),
    "mrad": ("rad", 1e3),
    "ms": ("s", 1e3),
    "mA": ("A", 1e3),
    "mV": ("V", 1e3),
}


def families(cases: Sequence[str]) -> dict[str, tuple[str, str | None]]:
    """Split each case name into its family and its variant token.

    Parameters
    ----------
    cases : sequence of str
        Case names in drawing order.

    Returns
    -------
    dict
        Case → ``(family, variant)``; ``variant`` is None for a family's base case and
        for cases that form no family.
    """
    names = set(cases)
    endings: dict[str, int] = {}
    for case in cases:
        head, sep, tail = case.rpartition("_")
        if sep and head in names:
            endings[tail] = endings.get(tail, 0) + 1
    out: dict[str, tuple[str, str | None]] = {}
    for case in cases:
        head, sep, tail = case.rpartition("_")
        if sep and head in names and endings.get(tail, 0) >= 2:
            out[case] = (head, tail)
        else:
            out[case] = (case, None)
    return out


def convert(unit: str | None, display: str | None) -> tuple[str | None, float]:
    """Return the unit to label and the factor to apply for a requested display unit.

    Parameters
    ----------
    unit : str or None
        The signal's own unit.
    display : str or None
        The unit asked for (None: keep the signal's own).

    Returns
    -------
    unit : str or None
        ``display`` when it converts from ``unit``, or when ``unit`` is None (the signal's
        FMU declares none: ``display`` then names the unit it is in), else ``unit``.
    factor : float
        Multiplier of the values (1 when nothing converts).

    Raises
    ------
    ValueError
        If ``display`` is not in :data:`CONVERSIONS` or does not convert from ``unit``.
    """
    if display is None or display == unit:
        return unit, 1.0
    if unit is None:
        return display, 1.0
    if display not in CONVERSIONS:
        raise ValueError(f"unknown display unit {display!r} (known: "
                         f"{', '.join(CONVERSIONS)})")
    source, factor = CONVERSIONS[display]
    if unit != source:
        raise ValueError(f"display unit {display!r} converts from {source!r}, the signal "
                         f"is in {unit!r}")
    return display, factor


#: Curves closer than this fraction of a panel's range are called coinciding: 0.5 %, three
#: pixels of a 600-pixel panel, so a curve hidden under another's line is always named
#: (one encoder count of a quantized speed, 0.57 rpm on a 150 rpm panel, included).
COINCIDE_FRACTION = 5e-3


def coinciding(curves: Mapping[str, np.ndarray],
               fraction: float = COINCIDE_FRACTION) -> list[list[str]]:
    """Group cases whose curves differ nowhere by more than ``fraction`` of the common range.

    Curves of different lengths (a diverged run stops early) never coincide.

    Parameters
    ----------
    curves : mapping of str to ndarray
        Case → samples on the shared time grid.
    fraction : float
        Tolerance as a fraction of the range of all curves together (default
        :data:`COINCIDE_FRACTION`).

    Returns
    -------
    list of list of str
        Groups of two or more cases, in drawing order.
    """
    finite = [np.asarray(c, dtype=float) for c in curves.values()]
    values = np.concatenate([c[np.isfinite(c)] for c in finite]) if finite else np.array([])
    if values.size == 0:
        return []
    span = float(np.ptp(values)) or max(abs(float(values.max())), 1.0)
    tol = fraction * span
    names = list(curves)
    groups: list[list[str]] = []
    placed: set[str] = set()
    for i, a in enumerate(names):
        if a in placed:
            continue
        group = [a]
        for b in names[i + 1:]:
            if b in placed:
                continue
            x, y = np.asarray(curves[a], float), np.asarray(curves[b], float)
            if len(x) and len(x) == len(y) and np.nanmax(np.abs(x - y)) <= tol:
                group.append(b)
        if len(group) > 1:
            groups.append(group)
            placed.update(group)
    return groups
