"""Actuator saturation and sensor quantization as pure functions.

These are the two nonlinearities every twodof FMU applies at its boundary: an actuating
input is clipped to its limits before it reaches the dynamics, and a measured output is
rounded to the sensor's resolution before it leaves.
"""

from __future__ import annotations

import math

__all__ = ["check_limits", "counts_resolution", "dead_zone", "quantize", "saturate"]


def check_limits(lower: float, upper: float, name: str = "u") -> None:
    """Raise if ``[lower, upper]`` is not a valid saturation interval.

    Parameters
    ----------
    lower, upper : float
        Saturation limits, in the unit of the saturated signal.
    name : str
        Signal name used in the error message.

    Raises
    ------
    ValueError
        If a limit is NaN or ``lower > upper``. Infinite limits are allowed (no clipping
        on that side).
    """
    if math.isnan(lower) or math.isnan(upper):
        raise ValueError(f"limits of {name} must not be NaN, got [{lower}, {upper}]")
    if lower > upper:
        raise ValueError(
            f"limits of {name} are inverted: {name}_min = {lower} > {name}_max = {upper}"
        )


def saturate(u: float, lower: float, upper: float) -> float:
    """Clip ``u`` to ``[lower, upper]``.

    Parameters
    ----------
    u : float
        Signal value, any unit.
    lower, upper : float
        Limits in the unit of ``u``; ``lower <= upper`` (see :func:`check_limits`).

    Returns
    -------
    float
        ``min(max(u, lower), upper)``. A NaN ``u`` stays NaN so that callers can detect it.
    """
    if u < lower:
        return lower
    if u > upper:
        return upper
    return u


def quantize(x: float, resolution: float) -> float:
    """Round ``x`` to the nearest integer multiple of ``resolution`` (mid-tread quantizer).

    Parameters
    ----------
    x : float
        Exact value of the measured signal.
    resolution : float
        Quantization step in the unit of ``x`` (for example 2π/2048 rad for a 2048
        counts/rev encoder). ``0`` switches quantization off.

    Returns
    -------
    float
        ``resolution · round(x / resolution)``; ties round half to even, as Python's
        :func:`round` does. The error is bounded by ``resolution / 2``.

    Notes
    -----
    A mid-tread (rounding) quantizer models an incremental encoder whose zero count lies
    in the middle of a count cell: it is unbiased and symmetric about zero, whereas a
    truncating (floor) model would bias every reading by half a count.
    """
    if resolution == 0.0:
        return x
    return resolution * round(x / resolution)


def counts_resolution(counts_per_unit: float, span: float = 2.0 * math.pi) -> float:
    """Resolution of a sensor that gives ``counts_per_unit`` counts over ``span``.

    Parameters
    ----------
    counts_per_unit : float
        Counts over ``span`` (for an encoder: counts per revolution). ``0`` means an
        ideal sensor and returns resolution ``0``.
    span : float
        Range covered by ``counts_per_unit`` counts, default one revolution 2π [rad].

    Returns
    -------
    float
        ``span / counts_per_unit``, or ``0.0`` when ``counts_per_unit == 0``.

    Raises
    ------
    ValueError
        If ``counts_per_unit`` is negative or not finite.
    """
    if not math.isfinite(counts_per_unit) or counts_per_unit < 0:
        raise ValueError(f"counts must be a finite number >= 0, got {counts_per_unit}")
    if counts_per_unit == 0:
        return 0.0
    return span / counts_per_unit


def dead_zone(x: float, width: float) -> float:
    """Remove a symmetric dead zone of half-width ``width`` from ``x``.

    ``0`` inside ``[-width, width]``, ``x - width·sign(x)`` outside: the input that
    overcomes static friction (a motor that does not move below ``width`` volts). Continuous,
    slope 1 outside the zone; ``width = 0`` returns ``x``.

    Parameters
    ----------
    x : float
        Input, e.g. a voltage [V].
    width : float
        Half-width of the zone, in the unit of ``x``, >= 0.

    Returns
    -------
    float
        The effective input.
    """
    if x > width:
        return x - width
    if x < -width:
        return x + width
    return 0.0
