"""Step-response and tracking-error metrics for sampled closed-loop signals.

The functions here take the signals that a co-simulation of a servo loop
records on its time grid (reference ``r``, output ``y``, actuator command
``u``) and reduce them to scalar figures of merit: settling time, rise time,
overshoot and several norms of the tracking error ``r - y``.

All signals are 1-D arrays of shape ``(N,)`` sampled at the same strictly
increasing instants ``t`` [s]. Between samples a signal is taken to vary
linearly, so every time-valued metric has an interpolation error that is small
compared with the sample period, and every event (a band exit, a level
crossing) is only located to within one sample period.

The module depends on numpy and the standard library only.
"""

import math
from dataclasses import dataclass, fields
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "SampleColumn",
    "StepMetrics",
    "integral_absolute_error",
    "rms",
    "sine_gains",
    "step_metrics",
    "step_metrics_in_blocks",
    "tracking_metrics",
    "tracking_metrics_in_blocks",
]

#: Smallest positive normal double; the band scale used when both the step
#: size and the target are zero.
_TINY: float = float(np.finfo(float).tiny)

#: Rise-time levels as fractions of the step size.
_RISE_LOW: float = 0.1
_RISE_HIGH: float = 0.9


@dataclass(frozen=True)
class StepMetrics:
    """Figures of merit of one step response.

    Attributes
    ----------
    settling_time : float
        [s] Time from the step instant until ``|y - target|`` stays within
        ``band * |step|`` up to the end of the window. NaN if the last sample
        is outside the band.
    rise_time : float
        [s] Time between the first crossings of 10 % and 90 % of the step,
        linearly interpolated between samples. NaN if the 90 % level is never
        reached or the step size is zero.
    overshoot : float
        [-] Largest excursion beyond the target, in the direction of the
        step, as a fraction of the step size (0.05 means 5 %); 0 if the
        response never passes the target. NaN if the step size is zero.
    peak_error : float
        [unit of y] Largest ``|r - y|`` over the window.
    rms_error : float
        [unit of y] Root mean square of the samples of ``r - y`` over the
        window.
    iae : float
        [unit of y · s] Integral of ``|r - y|`` over the window (trapezoid
        rule).
    peak_effort : float
        [unit of u] Largest ``|u|`` over the window.
    final_error : float
        [unit of y] ``r - y`` at the last sample.
    """

    settling_time: float
    rise_time: float
    overshoot: float
    peak_error: float
    rms_error: float
    iae: float
    peak_effort: float
    final_error: float

    def as_dict(self) -> dict[str, float]:
        """Return the metrics as a plain dictionary.

        Returns
        -------
        dict[str, float]
            Field name to value, in declaration order; units as documented on
            the class.
        """
        return {f.name: float(getattr(self, f.name)) for f in fields(self)}


def _as_1d(name: str, x: ArrayLike) -> NDArray[np.float64]:
    """Convert ``x`` to a 1-D float array or raise ``ValueError`` naming it."""
    if np.iscomplexobj(x):
        raise ValueError(f"{name} must be real-valued, got a complex array")
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array: {exc}") from exc
    if arr.ndim != 1:
        raise ValueError(f"{name} must be 1-D, got shape {arr.shape}")
    return arr


def _check_finite(name: str, arr: NDArray[np.float64]) -> None:
    """Raise ``ValueError`` at the first NaN or infinite sample of ``arr``."""
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        i = int(bad[0])
        value = arr[i]
        kind = "NaN" if np.isnan(value) else ("inf" if value > 0 else "-inf")
        raise ValueError(f"{name} contains {kind} at index {i}")


def _check_increasing(t: NDArray[np.float64]) -> None:
    """Raise ``ValueError`` at the first sample where ``t`` does not increase."""
    bad = np.flatnonzero(np.diff(t) <= 0.0)
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"t must be strictly increasing, but t[{i + 1}] = {t[i + 1]!r} <= t[{i}] = {t[i]!r}"
        )


def _check_time_and_signal(
    t: ArrayLike, x: ArrayLike, x_name: str
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Validate a time vector and one signal sampled on it."""
    t_arr = _as_1d("t", t)
    x_arr = _as_1d(x_name, x)
    if t_arr.size != x_arr.size:
        raise ValueError(
            f"t and {x_name} must have equal lengths, got t: {t_arr.size}, {x_name}: {x_arr.size}"
        )
    if t_arr.size == 0:
        raise ValueError(f"t and {x_name} must not be empty")
    _check_finite("t", t_arr)
    _check_finite(x_name, x_arr)
    _check_increasing(t_arr)
    return t_arr, x_arr


def integral_absolute_error(t: ArrayLike, e: ArrayLike) -> float:
    """Integrate the absolute error over time with the trapezoid rule.

    Parameters
    ----------
    t : array_like, shape (N,)
        [s] Sample instants, strictly increasing, finite.
    e : array_like, shape (N,)
        [unit of e] Error samples, finite.

    Returns
    -------
    float
        [unit of e · s] ``∫|e| dt`` from ``t[0]`` to ``t[-1]``; 0 for a single
        sample. The rule is applied to the samples of ``|e|``, so where ``e``
        changes sign between two samples the integral is slightly
        overestimated (by at most half a sample period times the local
        ``|e|``).

    Raises
    ------
    ValueError
        If the arrays are not 1-D, differ in length, are empty, contain NaN
        or infinity, or if ``t`` is not strictly increasing.
    """
    t_arr, e_arr = _check_time_and_signal(t, e, "e")
    abs_e = np.abs(e_arr)
    return float(np.sum(0.5 * (abs_e[1:] + abs_e[:-1]) * np.diff(t_arr)))


def rms(x: ArrayLike) -> float:
    """Compute the root mean square of a sequence of samples.

    Parameters
    ----------
    x : array_like, shape (N,)
        [unit of x] Samples, finite, at least one.

    Returns
    -------
    float
        [unit of x] ``sqrt(mean(x**2))``. Every sample has the same weight,
        which equals the time-weighted RMS only on a uniform time grid.

    Raises
    ------
    ValueError
        If ``x`` is not 1-D, is empty, or contains NaN or infinity.
    """
    arr = _as_1d("x", x)
    if arr.size == 0:
        raise ValueError("x must not be empty")
    _check_finite("x", arr)
    return float(np.sqrt(np.mean(arr * arr)))


def _first_crossing(
    t: NDArray[np.float64], y: NDArray[np.float64], level: float, direction: float
) -> float:
    """Time at which ``y`` first reaches ``level`` moving in ``direction``.

    ``direction`` is +1 for an upward and -1 for a downward crossing. The
    instant is linearly interpolated between the last sample short of the level
    and the first sample at or beyond it; if the first sample already is at or
    beyond the level, its time is returned. NaN if the level is never reached.
    """
    s = direction * (y - level)
    reached = np.flatnonzero(s >= 0.0)
    if reached.size == 0:
        return math.nan
    i = int(reached[0])
    if i == 0:
        return float(t[0])
    frac = -s[i - 1] / (s[i] - s[i - 1])
    return float(t[i - 1] + frac * (t[i] - t[i - 1]))


def _settling_time(
    t: NDArray[np.float64],
    y: NDArray[np.float64],
    target: float,
    tolerance: float,
    t_step: float,
) -> float:
    """Settling time relative to ``t_step``; see :func:`step_metrics`."""
    deviation = y - target
    outside = np.flatnonzero(np.abs(deviation) > tolerance)
    if outside.size == 0:
        return 0.0
    k = int(outside[-1])
    if k == deviation.size - 1:
        return math.nan
    d0 = deviation[k]
    d1 = deviation[k + 1]  # |d1| <= tolerance < |d0|
    edge = math.copysign(tolerance, d0)
    frac = (d0 - edge) / (d0 - d1)
    return float(t[k] + frac * (t[k + 1] - t[k]) - t_step)


def step_metrics(
    t: ArrayLike,
    y: ArrayLike,
    r: ArrayLike,
    u: ArrayLike,
    *,
    step_time: float | None = None,
    band: float = 0.02,
) -> StepMetrics:
    """Compute step-response and tracking metrics of one sampled loop run.

    Parameters
    ----------
    t : array_like, shape (N,)
        [s] Sample instants, strictly increasing, finite, ``N >= 2``.
    y : array_like, shape (N,)
        [unit of y] Controlled output.
    r : array_like, shape (N,)
        [unit of y] Reference as fed to the loop (a step, or any other
        shape). The target value of the response is ``r[-1]``.
    u : array_like, shape (N,)
        [unit of u] Actuator command.
    step_time : float, optional
        [s] Instant of the step, within ``[t[0], t[-1]]``. By default the
        first sample time at which ``r`` differs (exactly) from ``r[0]``, or
        ``t[0]`` if ``r`` is constant.
    band : float, optional
        [-] Settling band as a fraction of the step size, in the open
        interval (0, 1). Default 0.02 (2 %).

    Returns
    -------
    StepMetrics
        The metrics; see :class:`StepMetrics` for the units.

    Raises
    ------
    ValueError
        If an array is not 1-D, the lengths differ, there are fewer than two
        samples, a value is NaN or infinite (the message names the argument
        and the first offending index), ``t`` is not strictly increasing,
        ``band`` is not in (0, 1), or ``step_time`` is outside the time span.

    Notes
    -----
    The *window* is the set of samples with ``t >= step_time``; samples
    before the step are ignored by every metric except ``final_error``, which
    is ``r[-1] - y[-1]``.

    The initial value ``y0`` is ``y`` at the step instant (linearly
    interpolated if ``step_time`` falls between samples), the target is
    ``r[-1]`` and the step size is ``target - y0``. If ``r`` is constant and
    ``step_time`` is not given, the step is taken at ``t[0]``, so a response
    that starts away from the constant reference is treated as a step at
    ``t[0]``.

    **Zero step size.** If ``target - y0`` is exactly zero (for instance a
    regulation run that starts on target), the settling band is
    ``band * max(|target|, tiny)`` with ``tiny`` the smallest positive normal
    double, i.e. relative to the target instead of the step. ``rise_time``
    and ``overshoot`` are undefined then and are NaN.

    **Settling time.** A sample is outside the band if
    ``|y - target| > band * scale``. The settling time is 0 if no sample in
    the window is outside the band and NaN if the last sample is outside.
    Otherwise, with ``k`` the last sample outside the band, the band edge
    crossing between samples ``k`` and ``k + 1`` is found by linear
    interpolation and ``step_time`` is subtracted. Excursions between
    samples are not seen, so the settling time is resolved to one sample
    period; within that period the result is as exact as a linear
    interpolation of ``y``.

    **Rise time.** The first crossings of ``y0 + 0.1 * step`` and
    ``y0 + 0.9 * step`` in the window are linearly interpolated between
    samples; the rise time is their difference, NaN if either level is never
    reached.

    **Error norms.** ``peak_error``, ``rms_error`` (plain sample RMS, exact
    for a uniform grid) and ``iae`` (trapezoid rule, see
    :func:`integral_absolute_error`) are taken over ``r - y`` in the window;
    ``peak_effort`` is the largest ``|u|`` in the window.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 10.0, 100_001)
    >>> y = 1.0 - np.exp(-t)
    >>> m = step_metrics(t, y, np.ones_like(t), np.zeros_like(t))
    >>> round(m.settling_time, 6), round(float(np.log(50.0)), 6)
    (3.912023, 3.912023)
    """
    t_arr = _as_1d("t", t)
    y_arr = _as_1d("y", y)
    r_arr = _as_1d("r", r)
    u_arr = _as_1d("u", u)
    lengths = {"t": t_arr.size, "y": y_arr.size, "r": r_arr.size, "u": u_arr.size}
    if len(set(lengths.values())) != 1:
        listed = ", ".join(f"{k}: {v}" for k, v in lengths.items())
        raise ValueError(f"t, y, r and u must have equal lengths, got {listed}")
    if t_arr.size < 2:
        raise ValueError(f"at least 2 samples are required, got {t_arr.size}")
    for name, arr in (("t", t_arr), ("y", y_arr), ("r", r_arr), ("u", u_arr)):
        _check_finite(name, arr)
    _check_increasing(t_arr)

    band_value = float(band)
    if not 0.0 < band_value < 1.0:  # also rejects NaN
        raise ValueError(f"band must be in the open interval (0, 1), got {band!r}")

    if step_time is None:
        moved = np.flatnonzero(r_arr != r_arr[0])
        t_step = float(t_arr[moved[0]]) if moved.size else float(t_arr[0])
    else:
        t_step = float(step_time)
        if not t_arr[0] <= t_step <= t_arr[-1]:  # also rejects NaN
            raise ValueError(
                f"step_time must lie within [t[0], t[-1]] = "
                f"[{t_arr[0]!r}, {t_arr[-1]!r}], got {step_time!r}"
            )

    start = int(np.searchsorted(t_arr, t_step, side="left"))
    tw = t_arr[start:]
    yw = y_arr[start:]
    ew = r_arr[start:] - yw
    uw = u_arr[start:]

    y0 = float(np.interp(t_step, t_arr, y_arr))
    target = float(r_arr[-1])
    step = target - y0
    scale = abs(step) if step != 0.0 else max(abs(target), _TINY)

    settling = _settling_time(tw, yw, target, band_value * scale, t_step)
    if step != 0.0:
        direction = math.copysign(1.0, step)
        t_low = _first_crossing(tw, yw, y0 + _RISE_LOW * step, direction)
        t_high = _first_crossing(tw, yw, y0 + _RISE_HIGH * step, direction)
        rise = t_high - t_low  # NaN propagates
        excursion = float(np.max(direction * (yw - target)))
        overshoot = max(excursion, 0.0) / abs(step)
    else:
        rise = math.nan
        overshoot = math.nan

    return StepMetrics(
        settling_time=float(settling),
        rise_time=float(rise),
        overshoot=float(overshoot),
        peak_error=float(np.max(np.abs(ew))),
        rms_error=rms(ew),
        iae=integral_absolute_error(tw, ew),
        peak_effort=float(np.max(np.abs(uw))),
        final_error=float(r_arr[-1] - y_arr[-1]),
    )


class SampleColumn(Protocol):
    """A 1-D sequence of samples read by index and slice: an array, or a file column."""

    def __len__(self) -> int:
        """Return the number of samples."""

    def __getitem__(self, index: Any) -> Any:
        """Return one sample (an int index) or an array of them (a slice)."""


def _checked_block(lo: int, hi: int, t: SampleColumn, y: SampleColumn, r: SampleColumn,
                   u: SampleColumn, previous_t: float
                   ) -> tuple[dict[str, NDArray[np.float64]], float]:
    """Return samples ``[lo, hi)`` of t, y, r, u as arrays, checked (finite, t increasing).

    Returns the arrays by name and the block's last time (``previous_t`` of the next block).
    """
    arrays = {name: np.asarray(column[lo:hi], dtype=float)
              for name, column in (("t", t), ("y", y), ("r", r), ("u", u))}
    for name, arr in arrays.items():
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise ValueError(f"{name} must be finite; first bad value at index "
                             f"{lo + int(bad[0])}")
    tb = arrays["t"]
    if not (tb[0] > previous_t and np.all(np.diff(tb) > 0)):
        raise ValueError("t must be strictly increasing")
    return arrays, float(tb[-1])


def step_metrics_in_blocks(t: SampleColumn, y: SampleColumn, r: SampleColumn,
                           u: SampleColumn, *, band: float = 0.02,
                           block: int = 1 << 20) -> StepMetrics:
    """:func:`step_metrics` over arrays too long for memory (e.g. ``numpy.memmap``).

    The same definitions, evaluated ``block`` samples at a time, so the temporaries stay
    ``O(block)`` whatever the length: a first pass finds the step (the first sample where
    ``r`` differs from ``r[0]``) and checks the samples, a second one gathers the maxima,
    the last sample outside the band, the first crossings and the sums. Every metric but two
    is computed exactly as :func:`step_metrics` computes it (the same samples, the same
    interpolation); ``rms_error`` and ``iae`` add the blocks' sums, which rounds
    differently from one pairwise sum over the whole window (relative differences of the
    order of 1e-15).

    Parameters
    ----------
    t, y, r, u : array_like, shape (N,)
        As for :func:`step_metrics` (``step_time`` is always the first change of ``r``).
    band : float
        [-] Settling band, in (0, 1).
    block : int
        Samples per block (>= 2).

    Returns
    -------
    StepMetrics
        The metrics.

    Raises
    ------
    ValueError
        As :func:`step_metrics` does, for the same faults.
    """
    n = len(t)
    if not (len(y) == len(r) == len(u) == n):
        raise ValueError(f"t, y, r and u must have equal lengths, got {n}, {len(y)}, "
                         f"{len(r)}, {len(u)}")
    if n < 2:
        raise ValueError(f"at least 2 samples are required, got {n}")
    band_value = float(band)
    if not 0.0 < band_value < 1.0:
        raise ValueError(f"band must be in the open interval (0, 1), got {band!r}")
    block = max(2, int(block))
    r0 = float(r[0])
    start = None
    previous_t = -math.inf
    for lo in range(0, n, block):
        hi = min(n, lo + block)
        _, previous_t = _checked_block(lo, hi, t, y, r, u, previous_t)
        if start is None:
            moved = np.flatnonzero(np.asarray(r[lo:hi]) != r0)
            if moved.size:
                start = lo + int(moved[0])
    start = 0 if start is None else start
    t_step = float(t[start])
    y0 = float(y[start])  # np.interp at a sample instant is that sample
    target = float(r[n - 1])
    step = target - y0
    scale = abs(step) if step != 0.0 else max(abs(target), _TINY)
    tolerance = band_value * scale
    direction = math.copysign(1.0, step) if step != 0.0 else 1.0
    levels = (y0 + _RISE_LOW * step, y0 + _RISE_HIGH * step)
    crossing: list[int | None] = [None, None]
    last_outside = -1
    excursion = -math.inf
    peak_error = peak_effort = 0.0
    squares = iae = 0.0
    for lo in range(start, n, block):
        hi = min(n, lo + block)
        tb, yb = np.asarray(t[lo:hi], dtype=float), np.asarray(y[lo:hi], dtype=float)
        eb = np.asarray(r[lo:hi], dtype=float) - yb
        outside = np.flatnonzero(np.abs(yb - target) > tolerance)
        if outside.size:
            last_outside = lo + int(outside[-1])
        for j, level in enumerate(levels):
            if crossing[j] is None and step != 0.0:
                reached = np.flatnonzero(direction * (yb - level) >= 0.0)
                if reached.size:
                    crossing[j] = lo + int(reached[0])
        excursion = max(excursion, float(np.max(direction * (yb - target))))
        abs_e = np.abs(eb)
        peak_error = max(peak_error, float(np.max(abs_e)))
        peak_effort = max(peak_effort, float(np.max(np.abs(np.asarray(u[lo:hi], dtype=float)))))
        squares += float(np.sum(eb * eb))
        if hi < n:  # the trapezoid across the block boundary joins the next sample
            tb = np.append(tb, float(t[hi]))
            abs_e = np.append(abs_e, abs(float(r[hi]) - float(y[hi])))
        iae += float(np.sum(0.5 * (abs_e[1:] + abs_e[:-1]) * np.diff(tb)))

    if last_outside < 0:
        settling = 0.0
    elif last_outside == n - 1:
        settling = math.nan
    else:
        k = last_outside
        d0, d1 = float(y[k]) - target, float(y[k + 1]) - target
        edge = math.copysign(tolerance, d0)
        frac = (d0 - edge) / (d0 - d1)
        settling = float(t[k]) + frac * (float(t[k + 1]) - float(t[k])) - t_step

    def crossed(j: int) -> float:
        i = crossing[j]
        if i is None:
            return math.nan
        if i == start:
            return float(t[start])
        s0 = direction * (float(y[i - 1]) - levels[j])
        s1 = direction * (float(y[i]) - levels[j])
        frac = -s0 / (s1 - s0)
        return float(t[i - 1]) + frac * (float(t[i]) - float(t[i - 1]))

    if step != 0.0:
        rise = crossed(1) - crossed(0)
        overshoot = max(excursion, 0.0) / abs(step)
    else:
        rise = overshoot = math.nan
    return StepMetrics(
        settling_time=float(settling), rise_time=float(rise), overshoot=float(overshoot),
        peak_error=peak_error, rms_error=math.sqrt(squares / (n - start)), iae=iae,
        peak_effort=peak_effort, final_error=float(r[n - 1]) - float(y[n - 1]))


def _window(t: ArrayLike, signals: dict[str, ArrayLike], start: float
            ) -> tuple[NDArray[np.float64], dict[str, NDArray[np.float64]]]:
    """Validate equal-length finite signals and return the samples with ``t >= start``."""
    t_arr = _as_1d("t", t)
    arrays = {name: _as_1d(name, x) for name, x in signals.items()}
    for name, arr in arrays.items():
        if arr.size != t_arr.size:
            raise ValueError(f"t and {name} must have equal lengths, got t: {t_arr.size}, "
                             f"{name}: {arr.size}")
    _check_finite("t", t_arr)
    for name, arr in arrays.items():
        _check_finite(name, arr)
    _check_increasing(t_arr)
    if not (math.isfinite(start) and t_arr.size and start <= t_arr[-1]):
        raise ValueError(f"start = {start!r} s must be finite and not after the last sample")
    keep = t_arr >= start - 1e-9 * max(1.0, abs(start))
    if keep.sum() < 2:
        raise ValueError(f"fewer than 2 samples at or after start = {start!r} s")
    return t_arr[keep], {name: arr[keep] for name, arr in arrays.items()}


def tracking_metrics(t: ArrayLike, y: ArrayLike, r: ArrayLike, u: ArrayLike, *,
                     start: float = 0.0) -> dict[str, float]:
    """Tracking-error figures of the samples at or after ``start``.

    Parameters
    ----------
    t : array_like, shape (N,)
        [s] Sample instants, strictly increasing.
    y, r : array_like, shape (N,)
        [unit of y] Output and reference; the error is ``e = r - y``.
    u : array_like, shape (N,)
        [unit of u] Actuator command.
    start : float
        [s] First instant of the window (for example the instant a disturbance acts, or
        the end of a transient).

    Returns
    -------
    dict
        ``max_abs_error`` (largest ``|e|``), ``peak_error`` (the signed ``e`` of largest
        magnitude), ``rms_error``, ``iae`` [unit of y · s], ``peak_effort`` (largest
        ``|u|``) and ``final_error`` (``e`` at the last sample), all over the window; and
        ``overall_max_abs_error``, ``overall_peak_effort`` over the whole run.
    """
    tw, w = _window(t, {"y": y, "r": r, "u": u}, float(start))
    e = w["r"] - w["y"]
    i = int(np.argmax(np.abs(e)))
    return {
        "max_abs_error": float(abs(e[i])),
        "peak_error": float(e[i]),
        "rms_error": rms(e),
        "iae": integral_absolute_error(tw, e),
        "peak_effort": float(np.max(np.abs(w["u"]))),
        "final_error": float(e[-1]),
        "overall_max_abs_error": float(np.max(np.abs(np.asarray(r) - np.asarray(y)))),
        "overall_peak_effort": float(np.max(np.abs(np.asarray(u)))),
    }


def tracking_metrics_in_blocks(t: SampleColumn, y: SampleColumn, r: SampleColumn,
                               u: SampleColumn, *, start: float = 0.0,
                               block: int = 1 << 20) -> dict[str, float]:
    """:func:`tracking_metrics` over arrays too long for memory, ``block`` samples at a time.

    The maxima, the signed peak (the first sample of largest ``|e|``) and the final error
    are those of :func:`tracking_metrics` exactly; ``rms_error`` and ``iae`` add the
    blocks' sums (rounding differs, of the order of 1e-15 relative).

    Parameters
    ----------
    t, y, r, u : SampleColumn, shape (N,)
        As for :func:`tracking_metrics`.
    start : float
        [s] First instant of the window.
    block : int
        Samples per block (>= 2).

    Returns
    -------
    dict
        The keys of :func:`tracking_metrics`.

    Raises
    ------
    ValueError
        For unequal lengths, non-finite samples, a time that does not increase, or fewer
        than two samples in the window.
    """
    n = len(t)
    if not (len(y) == len(r) == len(u) == n):
        raise ValueError(f"t, y, r and u must have equal lengths, got {n}, {len(y)}, "
                         f"{len(r)}, {len(u)}")
    start = float(start)
    if not (math.isfinite(start) and n and start <= float(t[n - 1])):
        raise ValueError(f"start = {start!r} s must be finite and not after the last sample")
    threshold = start - 1e-9 * max(1.0, abs(start))
    block = max(2, int(block))
    peak = (-1.0, 0.0)  # (|e|, e) of the first largest |e| in the window
    overall_error = overall_effort = effort = 0.0
    squares = iae = 0.0
    count = 0
    previous_t = -math.inf
    last: tuple[float, float] | None = None  # (t, |e|) of the window's previous sample
    final = 0.0
    for lo in range(0, n, block):
        hi = min(n, lo + block)
        blocks, previous_t = _checked_block(lo, hi, t, y, r, u, previous_t)
        tb = blocks["t"]
        e_all = blocks["r"] - blocks["y"]
        overall_error = max(overall_error, float(np.max(np.abs(e_all))))
        overall_effort = max(overall_effort, float(np.max(np.abs(blocks["u"]))))
        keep = tb >= threshold
        if not keep.any():
            continue
        tw, ew, uw = tb[keep], e_all[keep], blocks["u"][keep]
        abs_e = np.abs(ew)
        i = int(np.argmax(abs_e))
        if abs_e[i] > peak[0]:
            peak = (float(abs_e[i]), float(ew[i]))
        effort = max(effort, float(np.max(np.abs(uw))))
        squares += float(np.sum(ew * ew))
        if last is not None:  # the trapezoid across the block boundary
            tw = np.concatenate(([last[0]], tw))
            abs_e = np.concatenate(([last[1]], abs_e))
        iae += float(np.sum(0.5 * (abs_e[1:] + abs_e[:-1]) * np.diff(tw)))
        last = (float(tw[-1]), float(abs_e[-1]))
        count += int(keep.sum())
        final = float(ew[-1])
    if count < 2:
        raise ValueError(f"fewer than 2 samples at or after start = {start!r} s")
    return {
        "max_abs_error": peak[0],
        "peak_error": peak[1],
        "rms_error": math.sqrt(squares / count),
        "iae": iae,
        "peak_effort": effort,
        "final_error": final,
        "overall_max_abs_error": overall_error,
        "overall_peak_effort": overall_effort,
    }


def sine_gains(t: ArrayLike, y: ArrayLike, r: ArrayLike, frequencies: ArrayLike, *,
               start: float = 0.0) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Gain and phase from ``r`` to ``y`` at each frequency of a sum-of-sines test signal.

    Both signals are fitted by linear least squares to
    ``c + sum_i (a_i sin(w_i t) + b_i cos(w_i t))`` over the samples at or after ``start``;
    the gain at ``w_i`` is ``|Y_i| / |R_i|`` and the phase ``arg(Y_i / R_i)``, with
    ``X_i = a_i + j b_i``. For a linear time-invariant loop in steady state the fit is
    exact up to rounding when the window spans whole periods of every ``w_i``; otherwise
    the residual transient and the window leakage set the error.

    Parameters
    ----------
    t : array_like, shape (N,)
        [s] Sample instants.
    y, r : array_like, shape (N,)
        Output and input of the tested transfer.
    frequencies : array_like, shape (F,)
        [rad/s] Angular frequencies of the sines in ``r``, distinct and > 0.
    start : float
        [s] Start of the fit window (after the transient).

    Returns
    -------
    gain : ndarray, shape (F,)
        [-] ``|Y_i / R_i|``.
    phase : ndarray, shape (F,)
        [rad] ``arg(Y_i / R_i)`` in (-π, π].
    """
    w = np.asarray(frequencies, dtype=float).ravel()
    if w.size == 0 or not (np.isfinite(w).all() and (w > 0).all()):
        raise ValueError(f"frequencies must be finite and > 0, got {w.tolist()}")
    if np.unique(w).size != w.size:
        raise ValueError(f"frequencies must be distinct, got {w.tolist()}")
    tw, s = _window(t, {"y": y, "r": r}, float(start))
    if tw.size < 2 * w.size + 2:
        raise ValueError(f"{tw.size} samples cannot resolve {w.size} frequencies")
    phase_arg = np.outer(tw - tw[0], w)
    basis = np.column_stack([np.ones_like(tw), np.sin(phase_arg), np.cos(phase_arg)])
    coef, *_ = np.linalg.lstsq(basis, np.column_stack([s["y"], s["r"]]), rcond=None)
    n = w.size
    Y = coef[1:n + 1, 0] + 1j * coef[n + 1:, 0]
    R = coef[1:n + 1, 1] + 1j * coef[n + 1:, 1]
    if np.any(np.abs(R) == 0.0):
        raise ValueError("the input has no component at one of the frequencies")
    ratio = Y / R
    return np.abs(ratio), np.angle(ratio)
