"""Ranges of values as a person writes them: ``> 0``, ``≥ 0``, ``[−15, 15]``, ``≤ 10``, ``any``.

A range is a declared minimum and maximum (an interface table's :class:`Parameter
<twodof.models.interface.Parameter>`, a model description's ``min``/``max``), either of
which may be missing. FMI's bounds are inclusive, so the interface tables write "strictly
positive" as a tiny minimum (``1e-300``, ``1e-12``) and "strictly negative" as a tiny
negative maximum; :func:`range_text` prints those as ``> 0`` and ``< 0``. The FMU reference
of the documentation and ``twodof info`` both print ranges with it.

>>> range_text(1e-300, None), range_text(0.0, None), range_text(-15.0, 15.0)
('> 0', '≥ 0', '[−15, 15]')
>>> range_text(None, 10), range_text(None, None), range_text(1e-12, 0.5)
('≤ 10', 'any', '(0, 0.5]')
"""

from __future__ import annotations

import math
import re

__all__ = ["STRICT_ZERO", "number_text", "range_text"]

#: [-] A bound that is not 0 but at most this far from it stands for 0 excluded.
STRICT_ZERO = 1e-9

_MINUS = "\u2212"  # the minus sign a person writes, not the hyphen
_EXPONENT = re.compile(r"e([+-])0*(\d)")


def number_text(value: float) -> str:
    """Return a bound as a person writes it.

    Parameters
    ----------
    value : float
        The bound.

    Returns
    -------
    str
        Whole numbers below a million without a decimal point (``15``), others to six
        significant digits with a short exponent (``0.0091``, ``2.5e6``, ``1e−12``), ``∞``
        for infinities; negative numbers with the minus sign ``−``.
    """
    if math.isnan(value):
        return "NaN"
    if math.isinf(value):
        return "∞" if value > 0 else f"{_MINUS}∞"
    if value.is_integer() and abs(value) < 1e6:
        written = str(int(value))
    else:
        written = _EXPONENT.sub(lambda m: "e" + "-" * (m.group(1) == "-") + m.group(2),
                                f"{value:.6g}")
    return written.replace("-", _MINUS)


def _above_zero(bound: float) -> bool:
    """Tell whether a minimum means "strictly positive" (``1e-300``)."""
    return 0.0 < bound <= STRICT_ZERO


def _below_zero(bound: float) -> bool:
    """Tell whether a maximum means "strictly negative" (``-1e-12``)."""
    return -STRICT_ZERO <= bound < 0.0


def range_text(minimum: float | None, maximum: float | None) -> str:
    """Return the range ``[minimum, maximum]`` as a person writes it.

    Parameters
    ----------
    minimum, maximum : float or None
        The inclusive bounds; ``None`` (or an infinity on its own side) for none.

    Returns
    -------
    str
        ``any`` without bounds; ``≥ m`` or ``≤ M`` with one; ``[m, M]`` with both
        (``= m`` when they are equal). A tiny bound next to 0 (:data:`STRICT_ZERO`) is 0
        excluded: ``> 0``, ``< 0``, ``(0, M]``, ``[m, 0)``.
    """
    low = None if minimum is None or minimum == -math.inf else float(minimum)
    high = None if maximum is None or maximum == math.inf else float(maximum)
    if high is None:
        if low is None:
            return "any"
        return "> 0" if _above_zero(low) else f"≥ {number_text(low)}"
    if low is None:
        return "< 0" if _below_zero(high) else f"≤ {number_text(high)}"
    if low == high:
        return f"= {number_text(low)}"
    left = "(0" if _above_zero(low) else f"[{number_text(low)}"
    right = "0)" if _below_zero(high) else f"{number_text(high)}]"
    return f"{left}, {right}"
