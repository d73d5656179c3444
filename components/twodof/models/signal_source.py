"""Reference signals as functions of time: the one definition the master and the FMU share.

The five shapes of :mod:`twodof.cosim.signals` (``step``, ``s_curve``, ``sines``, ``table``,
``constant``) are written here once, vectorized over the times, and evaluated both by the
master's precomputed sources and by the ``SignalSource`` FMU, which puts a reference into
a loop of any co-simulation tool (an exported SSP). Every shape is a right-continuous
function of ``t``: a switch at ``time`` counts from ``time - SWITCH_RTOL * max(1, |time|)``
on, so that a step at 0.1 s on the grid ``k * 0.002`` s switches at ``k = 50`` whatever
the rounding of ``k * h``.

The FMU evaluates ``r(t + lead)`` at the end of each step, so a tool reading its output at
``t_k`` gets ``r(t_k + lead)``, what the master's source gives there.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .interface import Interface, Output, Parameter

__all__ = ["INTERFACE", "KINDS", "MAX_POINTS", "MAX_SINES", "SWITCH_RTOL", "SignalSource",
           "at_or_after", "constant_shape", "s_curve_shape", "sines_shape", "step_shape",
           "switch_tolerance", "table_shape"]

#: Relative switching tolerance of steps, s-curve ends, sine starts and held breakpoints.
SWITCH_RTOL = 1e-9

#: The shapes, in the order of the FMU's ``kind`` parameter (1 = step ... 5 = constant).
KINDS: tuple[str, ...] = ("step", "s_curve", "sines", "table", "constant")

#: Most sines and breakpoints the FMU holds (its parameter vectors have these lengths).
MAX_SINES, MAX_POINTS = 16, 64


def switch_tolerance(time: float | np.ndarray) -> float | np.ndarray:
    """Absolute switching tolerance [s] for a switch at ``time`` [s]."""
    return SWITCH_RTOL * np.maximum(1.0, np.abs(time))


def at_or_after(t: np.ndarray, time: float) -> np.ndarray:
    """Boolean mask of the times ``t`` [s] at or after ``time`` [s] (with the tolerance)."""
    return t >= time - float(switch_tolerance(time))


def step_shape(t: np.ndarray, amplitude: float, time: float, initial: float) -> np.ndarray:
    """Return ``initial + amplitude * [t >= time]``; ``t`` [s], shape (N,)."""
    return np.where(at_or_after(t, time), initial + amplitude, initial)


def s_curve_shape(t: np.ndarray, amplitude: float, duration: float, time: float,
                  initial: float) -> np.ndarray:
    """Minimum-jerk move ``initial + amplitude * (10 s^3 - 15 s^4 + 6 s^5)``.

    ``s = clip((t - time) / duration, 0, 1)``, exactly 1 from ``time + duration`` on;
    ``t`` [s], shape (N,); ``duration`` [s] > 0.
    """
    tau = np.clip((t - time) / duration, 0.0, 1.0)
    # snapped to the end so that a move ending on a tick reaches its final value exactly;
    # the snapped error is negligible there because s'(1) = s''(1) = 0
    tau = np.where(at_or_after(t, time + duration), 1.0, tau)
    s = tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau))
    return initial + amplitude * s


def sines_shape(t: np.ndarray, amplitudes: Sequence[float], frequencies: Sequence[float],
                phases: Sequence[float], offset: float, time: float,
                fade_in: float) -> np.ndarray:
    """``offset + w(t) * sum_i a_i sin(2 pi f_i (t - time) + phi_i)`` from ``time`` on.

    ``w`` is the raised cosine ``(1 - cos(pi tau)) / 2`` over ``fade_in`` [s] (1 without);
    before ``time`` the output is ``offset``. ``t`` [s], shape (N,); ``f_i`` [Hz],
    ``phi_i`` [rad].
    """
    elapsed = t - time
    total = np.zeros_like(t)
    for amplitude, frequency, phase in zip(amplitudes, frequencies, phases, strict=True):
        total += amplitude * np.sin(2.0 * np.pi * frequency * elapsed + phase)
    if fade_in > 0.0:
        tau = np.clip(elapsed / fade_in, 0.0, 1.0)
        total *= 0.5 * (1.0 - np.cos(np.pi * tau))
    return offset + np.where(at_or_after(t, time), total, 0.0)


def table_shape(t: np.ndarray, times: Sequence[float], values: Sequence[float],
                hold: bool) -> np.ndarray:
    """Tabulated signal: straight lines, or held from each breakpoint (``hold``).

    Before the first breakpoint the first value, after the last the last value; held
    values switch at their breakpoint with the tolerance. ``t``, ``times`` [s].
    """
    at, of = np.asarray(times, dtype=np.float64), np.asarray(values, dtype=np.float64)
    if not hold:
        return np.interp(t, at, of)
    # t counts as at or after times[i] when t >= times[i] - tol(times[i]); the shifted
    # breakpoints stay strictly increasing because tol grows by at most 1e-9 per second
    switch = at - switch_tolerance(at)
    index = np.searchsorted(switch, t, side="right") - 1
    return of[np.maximum(index, 0)]


def constant_shape(t: np.ndarray, value: float) -> np.ndarray:
    """``value`` at every time ``t``, shape (N,)."""
    return np.full_like(t, value)


class SignalSource:
    """One reference signal of the FMU: ``y = r(t + lead)`` for the chosen shape.

    A source has no input and no state: its output is a function of the communication
    time alone (the slave evaluates it at the end of each step, and at the start time).

    Parameters
    ----------
    kind : int
        1 step, 2 s-curve, 3 sines, 4 table, 5 constant (:data:`KINDS`).
    lead : float
        [s] Preview: the output is ``r(t + lead)``.
    initial, amplitude, time, duration : float
        Step and s-curve (``time``: also when the sines start) [units, units, s, s].
    offset, fade_in : float
        Sines: constant offset [units] and fade-in time [s].
    amplitudes, frequencies, phases : sequence of float
        Sines: the first ``len(amplitudes)`` sines [units, Hz, rad].
    times, values : sequence of float
        Table: breakpoints [s], strictly increasing, and their values [units].
    hold : bool
        Table: hold each value up to the next breakpoint (else interpolate linearly).
    value : float
        Constant [units].

    Raises
    ------
    ValueError
        A kind outside 1..5, a non-finite number, a duration <= 0, a negative fade-in or
        frequency, sequences of different lengths, or breakpoints not strictly increasing.
    """

    def __init__(self, kind: int, lead: float = 0.0, *, initial: float = 0.0,
                 amplitude: float = 0.0, time: float = 0.0, duration: float = 1.0,
                 offset: float = 0.0, fade_in: float = 0.0,
                 amplitudes: Sequence[float] = (), frequencies: Sequence[float] = (),
                 phases: Sequence[float] = (), times: Sequence[float] = (0.0,),
                 values: Sequence[float] = (0.0,), hold: bool = False, value: float = 0.0):
        if not 1 <= int(kind) <= len(KINDS):
            raise ValueError(f"kind = {kind} is none of 1 .. {len(KINDS)} "
                             f"({', '.join(f'{i + 1} {k}' for i, k in enumerate(KINDS))})")
        self.kind = KINDS[int(kind) - 1]
        numbers = {"lead": lead, "initial": initial, "amplitude": amplitude, "time": time,
                   "duration": duration, "offset": offset, "fade_in": fade_in, "value": value}
        for name, number in numbers.items():
            if not math.isfinite(number):
                raise ValueError(f"{name} = {number} is not finite")
        self.lead = float(lead)
        self.initial, self.amplitude, self.time = float(initial), float(amplitude), float(time)
        self.duration, self.offset, self.fade_in = float(duration), float(offset), float(fade_in)
        self.value = float(value)
        if self.kind == "s_curve" and not self.duration > 0.0:
            raise ValueError(f"duration = {duration} must be > 0")
        if self.fade_in < 0.0:
            raise ValueError(f"fade_in = {fade_in} must be >= 0")
        self.amplitudes = tuple(float(a) for a in amplitudes)
        self.frequencies = tuple(float(f) for f in frequencies)
        self.phases = tuple(float(p) for p in phases)
        if self.kind == "sines":
            _same_lengths("amplitudes", self.amplitudes, frequencies=self.frequencies,
                          phases=self.phases)
            if not self.amplitudes:
                raise ValueError("a sum of sines needs at least one sine")
            for i, f in enumerate(self.frequencies):
                if not f >= 0.0:
                    raise ValueError(f"frequencies[{i + 1}] = {f} must be >= 0")
        self.times = tuple(float(x) for x in times)
        self.values = tuple(float(x) for x in values)
        self.hold = bool(hold)
        if self.kind == "table":
            _same_lengths("times", self.times, values=self.values)
            if not self.times:
                raise ValueError("a table needs at least one breakpoint")
            for i in range(1, len(self.times)):
                if not self.times[i] > self.times[i - 1]:
                    raise ValueError(f"times must be strictly increasing: times[{i + 1}] = "
                                     f"{self.times[i]} <= times[{i}] = {self.times[i - 1]}")
        for name in ("amplitudes", "frequencies", "phases", "times", "values"):
            if not all(math.isfinite(x) for x in getattr(self, name)):
                raise ValueError(f"{name} are not all finite")

    def shape(self, t: np.ndarray) -> np.ndarray:
        """Evaluate the raw shape (no lead) at the times ``t`` [s], shape (N,)."""
        if self.kind == "step":
            return step_shape(t, self.amplitude, self.time, self.initial)
        if self.kind == "s_curve":
            return s_curve_shape(t, self.amplitude, self.duration, self.time, self.initial)
        if self.kind == "sines":
            return sines_shape(t, self.amplitudes, self.frequencies, self.phases, self.offset,
                               self.time, self.fade_in)
        if self.kind == "table":
            return table_shape(t, self.times, self.values, self.hold)
        return constant_shape(t, self.value)

    def output(self, t: float) -> float:
        """Return ``r(t + lead)`` [units] at the time ``t`` [s]."""
        return float(self.shape(np.array([t + self.lead]))[0])

    def get_state(self) -> list[float]:
        """Return the model state: empty (a source is a function of time)."""
        return []

    def set_state(self, state: Sequence[float]) -> None:
        """Restore a state from :meth:`get_state` (nothing to restore)."""
        if len(state) != 0:
            raise ValueError(f"a signal source has no state, got {len(state)} numbers")


def _same_lengths(first: str, reference: tuple[float, ...], **others: tuple[float, ...]
                  ) -> None:
    for name, seq in others.items():
        if len(seq) != len(reference):
            raise ValueError(f"{name} must have as many entries as {first} "
                             f"({len(reference)}), got {len(seq)}")


def _vector(name: str, unit: str, what: str, size: int,
            minimum: float | None = None) -> tuple[Parameter, ...]:
    return tuple(Parameter(f"{name}[{i + 1}]", unit, f"{what} {i + 1}", 0.0, minimum=minimum)
                 for i in range(size))


# -- interface table of the FMU ----------------------------------------------------------

INTERFACE = Interface(
    name="SignalSource",
    description="Reference signal y = r(t + lead): 1 step, 2 s-curve, 3 sum of sines with "
                "fade-in, 4 table (linear or held), 5 constant; the shapes of "
                "twodof.cosim.signals, evaluated at each communication point",
    default_step=0.002,
    parameters=(
        Parameter("kind", "1", "1 step, 2 s-curve, 3 sines, 4 table, 5 constant", 1,
                  minimum=1, maximum=len(KINDS)),
        Parameter("lead", "s", "preview: y = r(t + lead)", 0.0),
        Parameter("initial", "", "step, s-curve: value before the move", 0.0),
        Parameter("amplitude", "", "step, s-curve: size of the move", 0.0),
        Parameter("time", "s", "step, s-curve, sines: when it starts", 0.0),
        Parameter("duration", "s", "s-curve: duration of the move", 1.0, minimum=1e-300),
        Parameter("offset", "", "sines: constant added", 0.0),
        Parameter("fade_in", "s", "sines: raised-cosine fade-in time (0: none)", 0.0,
                  minimum=0.0),
        Parameter("n_sines", "1", f"sines: how many (1 .. {MAX_SINES})", 1, minimum=1,
                  maximum=MAX_SINES),
        *_vector("amplitudes", "", "sines: amplitude", MAX_SINES),
        *_vector("frequencies", "Hz", "sines: frequency", MAX_SINES, minimum=0.0),
        *_vector("phases", "rad", "sines: phase at the start", MAX_SINES),
        Parameter("n_points", "1", f"table: how many breakpoints (1 .. {MAX_POINTS})", 1,
                  minimum=1, maximum=MAX_POINTS),
        *_vector("times", "s", "table: breakpoint time", MAX_POINTS),
        *_vector("values", "", "table: value at breakpoint", MAX_POINTS),
        Parameter("hold", "1", "table: hold each value (false: interpolate linearly)", False),
        Parameter("value", "", "constant: the value", 0.0),
    ),
    outputs=(Output("y", "", "the reference r(t + lead), in the unit of the input it drives",
                    0.0),),
)
