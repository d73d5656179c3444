"""Reference sources that the co-simulation master feeds into FMU inputs.

A source is a pure function of time. Before a run the master evaluates it once,
vectorized, on the whole tick grid ``t_k = t0 + k*h`` and then indexes the result
per tick, so every source maps an array of times of shape ``(N,)`` [s] to an
array of values of shape ``(N,)``. Values carry the units of the FMU input the
source is connected to.

Every source has a ``lead`` [s]: it outputs ``r(t + lead)`` instead of ``r(t)``,
which is how a preview (feedforward) path receives the reference ahead of the
feedback path. A negative lead delays the signal.

Sources are frozen dataclasses whose fields are validated on construction
(every number must be finite; sequences are stored as tuples of floats), so
they are hashable, comparable and safe to share between runs. A source can be
written to and read from a plain mapping with :meth:`Source.to_spec` and
:func:`source_from_spec`, e.g. from a scenario file::

    {"kind": "step", "amplitude": 2.0, "time": 0.1}

Discontinuities (:class:`Step`, the ``"hold"`` mode of :class:`Table` and the
start of :class:`Sines`) are compared against the switching time with a
relative tolerance of ``1e-9 * max(1, |time|)``, so that a switch at 0.1 s on
the floating grid ``k * 0.002`` happens at ``k = 50`` exactly, even though
``50 * 0.002`` need not round to the same double as ``0.1``.
"""

from __future__ import annotations

import abc
import dataclasses
import difflib
import math
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any, ClassVar, Literal

import numpy as np
import numpy.typing as npt

from twodof.errors import did_you_mean
from twodof.models import signal_source as shapes

__all__ = [
    "SOURCE_KINDS",
    "SWITCH_RTOL",
    "Constant",
    "SCurve",
    "Sines",
    "Source",
    "Step",
    "Table",
    "source_from_spec",
]

SWITCH_RTOL: float = shapes.SWITCH_RTOL
"""Relative tolerance for switching times: ``t`` counts as at or after a switch
time ``T`` when ``t >= T - SWITCH_RTOL * max(1, |T|)`` (the shapes themselves are
:mod:`twodof.models.signal_source`, shared with the ``SignalSource`` FMU)."""


# --------------------------------------------------------------------------- validation


def _real(name: str, value: Any) -> float:
    """Return ``value`` as a finite float or raise a ValueError naming ``name``."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | float | np.number):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    if isinstance(value, complex | np.complexfloating):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"{name} must be finite, got {number!r}")
    return number


def _positive(name: str, value: Any) -> float:
    """Return ``value`` as a finite float > 0 or raise a ValueError."""
    number = _real(name, value)
    if number <= 0.0:
        raise ValueError(f"{name} must be > 0, got {number!r}")
    return number


def _non_negative(name: str, value: Any) -> float:
    """Return ``value`` as a finite float >= 0 or raise a ValueError."""
    number = _real(name, value)
    if number < 0.0:
        raise ValueError(f"{name} must be >= 0, got {number!r}")
    return number


def _real_tuple(name: str, value: Any) -> tuple[float, ...]:
    """Return a non-empty 1-D sequence as a tuple of finite floats or raise a ValueError."""
    if isinstance(value, np.ndarray):
        if value.ndim != 1:
            raise ValueError(f"{name} must be a 1-D sequence, got an array of shape {value.shape}")
        items: Sequence[Any] = list(value)
    elif isinstance(value, Sequence) and not isinstance(value, str | bytes):
        items = value
    else:
        raise ValueError(f"{name} must be a sequence of finite real numbers, got {value!r}")
    if len(items) == 0:
        raise ValueError(f"{name} must not be empty")
    return tuple(_real(f"{name}[{i}]", item) for i, item in enumerate(items))


# --------------------------------------------------------------------------- base class


class Source(abc.ABC):
    """Base class of the reference sources: a vectorized function of time.

    Subclasses are frozen dataclasses that implement :meth:`_shape`, the raw
    signal, and declare a ``lead`` field; calling the source evaluates the raw
    signal at ``t + lead``.

    Attributes
    ----------
    kind : str
        Class attribute: the name of the source in a spec mapping
        (see :func:`source_from_spec`).
    lead : float
        [s] Preview time: the source outputs ``r(t + lead)``. Default 0.0.
    """

    kind: ClassVar[str]
    lead: float

    def __call__(self, t: npt.ArrayLike) -> np.ndarray:
        """Evaluate the source at the times ``t``, applying the lead.

        Parameters
        ----------
        t : array_like of float, shape (N,)
            [s] Times at which to evaluate, typically the tick grid
            ``t0 + k*h``. Must be finite. Any shape is accepted and preserved.

        Returns
        -------
        numpy.ndarray of float64, shape (N,)
            Values ``r(t + lead)`` in the units of the connected input. A new
            array, never a view of ``t``.

        Raises
        ------
        ValueError
            If ``t`` is not numeric or contains NaN or inf.
        """
        try:
            times = np.array(t, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"t must be an array of real times, got {t!r}") from exc
        if not np.all(np.isfinite(times)):
            bad = np.flatnonzero(~np.isfinite(times.ravel()))[0]
            raise ValueError(f"t must be finite, got {times.ravel()[bad]!r} at flat index {bad}")
        if self.lead != 0.0:
            times = times + self.lead
        return np.asarray(self._shape(times), dtype=np.float64)

    @abc.abstractmethod
    def _shape(self, t: np.ndarray) -> np.ndarray:
        """Evaluate the raw signal (without lead).

        Parameters
        ----------
        t : numpy.ndarray of float64, shape (N,)
            [s] Finite times, already shifted by the lead.

        Returns
        -------
        numpy.ndarray of float64, shape (N,)
            Raw signal values.
        """

    def to_spec(self) -> dict[str, Any]:
        """Return the spec mapping that :func:`source_from_spec` turns back into this source.

        Returns
        -------
        dict
            ``{"kind": ..., <field>: <value>, ...}`` with every field; tuples
            become lists of floats, so the mapping is JSON/TOML serializable.
        """
        spec: dict[str, Any] = {"kind": self.kind}
        for field in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, field.name)
            spec[field.name] = list(value) if isinstance(value, tuple) else value
        return spec


# --------------------------------------------------------------------------- sources


@dataclasses.dataclass(frozen=True)
class Step(Source):
    """Step from ``initial`` to ``initial + amplitude`` at ``time``.

    ``r(t) = initial + amplitude * [t >= time]``. The step is right-continuous:
    ``t == time`` already takes the final value. Times within
    ``1e-9 * max(1, |time|)`` below ``time`` also count as after the step, so
    that a step at 0.1 s on the grid ``k * 0.002`` s switches at ``k = 50``.

    Parameters
    ----------
    amplitude : float
        Height of the step, in the units of the connected input.
    time : float, optional
        [s] Switching time. Default 0.0.
    initial : float, optional
        Value before the step, in the units of the connected input. Default 0.0.
    lead : float, optional
        [s] The source outputs ``r(t + lead)``, i.e. the step appears at
        ``time - lead``. Default 0.0.

    Raises
    ------
    ValueError
        If a field is not a finite real number.

    Examples
    --------
    >>> Step(2.0, time=0.1)(np.arange(0, 60) * 0.002)[49:51].tolist()
    [0.0, 2.0]
    """

    kind: ClassVar[str] = "step"

    amplitude: float
    time: float = 0.0
    initial: float = 0.0
    lead: float = 0.0

    def __post_init__(self) -> None:
        for name in ("amplitude", "time", "initial", "lead"):
            object.__setattr__(self, name, _real(name, getattr(self, name)))

    def _shape(self, t: np.ndarray) -> np.ndarray:
        return shapes.step_shape(t, self.amplitude, self.time, self.initial)


@dataclasses.dataclass(frozen=True)
class SCurve(Source):
    """Smooth minimum-jerk move from ``initial`` to ``initial + amplitude``.

    ``r(t) = initial + amplitude * s(tau)`` with the quintic
    ``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5`` and
    ``tau = clip((t - time) / duration, 0, 1)``. Position, velocity and
    acceleration are continuous everywhere (velocity and acceleration are zero
    at both ends); the jerk jumps at the ends. From ``time + duration`` on (with
    the switching tolerance of :class:`Step`) the output is exactly
    ``initial + amplitude``.

    Parameters
    ----------
    amplitude : float
        Size of the move, in the units of the connected input.
    duration : float
        [s] Duration of the move, > 0.
    time : float, optional
        [s] Start of the move. Default 0.0.
    initial : float, optional
        Value before the move, in the units of the connected input. Default 0.0.
    lead : float, optional
        [s] The source outputs ``r(t + lead)``. Default 0.0.

    Raises
    ------
    ValueError
        If a field is not a finite real number or ``duration <= 0``.

    Notes
    -----
    With ``A = amplitude`` and ``D = duration``:

    * the midpoint ``t = time + D/2`` gives ``initial + A/2``;
    * the peak velocity, at the midpoint, is ``s'(1/2) * A/D = 1.875 * A/D``;
    * the peak acceleration, at ``tau = (3 - sqrt(3))/6 ~ 0.2113`` (and its
      negative at ``1 - tau``), is ``10/sqrt(3) * A/D^2 ~ 5.7735 * A/D^2``.

    See :attr:`peak_velocity` and :attr:`peak_acceleration`.
    """

    kind: ClassVar[str] = "s_curve"

    #: ``max s'(tau)``, reached at ``tau = 1/2``.
    PEAK_VELOCITY_FACTOR: ClassVar[float] = 1.875
    #: ``max s''(tau) = 10/sqrt(3)``, reached at ``tau = (3 - sqrt(3))/6``.
    PEAK_ACCELERATION_FACTOR: ClassVar[float] = 10.0 / math.sqrt(3.0)

    amplitude: float
    duration: float
    time: float = 0.0
    initial: float = 0.0
    lead: float = 0.0

    def __post_init__(self) -> None:
        for name in ("amplitude", "time", "initial", "lead"):
            object.__setattr__(self, name, _real(name, getattr(self, name)))
        object.__setattr__(self, "duration", _positive("duration", self.duration))

    @property
    def peak_velocity(self) -> float:
        """Signed peak rate of change ``1.875 * amplitude / duration`` [units/s]."""
        return self.PEAK_VELOCITY_FACTOR * self.amplitude / self.duration

    @property
    def peak_acceleration(self) -> float:
        """Signed peak second derivative ``10/sqrt(3) * amplitude / duration**2`` [units/s^2]."""
        return self.PEAK_ACCELERATION_FACTOR * self.amplitude / self.duration**2

    def _shape(self, t: np.ndarray) -> np.ndarray:
        return shapes.s_curve_shape(t, self.amplitude, self.duration, self.time, self.initial)


@dataclasses.dataclass(frozen=True)
class Sines(Source):
    """Sum of sines starting at ``time``, with an optional smooth fade-in.

    ``r(t) = offset + w(t) * sum_i a_i sin(2 pi f_i (t - time) + phi_i)`` for
    ``t >= time`` and ``r(t) = offset`` before. The envelope is the raised
    cosine ``w = (1 - cos(pi tau)) / 2`` with
    ``tau = clip((t - time) / fade_in, 0, 1)``, or ``w = 1`` when
    ``fade_in == 0``.

    Parameters
    ----------
    amplitudes : sequence of float, shape (M,)
        Amplitudes ``a_i``, in the units of the connected input. Stored as a tuple.
    frequencies : sequence of float, shape (M,)
        [Hz] Frequencies ``f_i``, each >= 0. Stored as a tuple.
    phases : sequence of float, shape (M,), optional
        [rad] Phases ``phi_i`` at ``t = time``. Default None: all zero
        (stored as a tuple of zeros).
    offset : float, optional
        Constant added at all times, in the units of the connected input.
        Default 0.0.
    time : float, optional
        [s] Start of the sines. Default 0.0.
    fade_in : float, optional
        [s] Duration of the fade-in envelope after ``time``, >= 0; 0 means no
        fade-in. Default 0.0.
    lead : float, optional
        [s] The source outputs ``r(t + lead)``. Default 0.0.

    Raises
    ------
    ValueError
        If a field is not finite, a sequence is empty or of a different length
        than ``amplitudes``, a frequency is negative or ``fade_in < 0``.

    Notes
    -----
    Without fade-in the output jumps at ``time`` by ``sum_i a_i sin(phi_i)``
    unless all phases are multiples of pi; a fade-in removes that jump.
    """

    kind: ClassVar[str] = "sines"

    amplitudes: tuple[float, ...]
    frequencies: tuple[float, ...]
    phases: tuple[float, ...] | None = None
    offset: float = 0.0
    time: float = 0.0
    fade_in: float = 0.0
    lead: float = 0.0

    def __post_init__(self) -> None:
        amplitudes = _real_tuple("amplitudes", self.amplitudes)
        frequencies = _real_tuple("frequencies", self.frequencies)
        phases = (
            (0.0,) * len(amplitudes) if self.phases is None else _real_tuple("phases", self.phases)
        )
        for name, seq in (("frequencies", frequencies), ("phases", phases)):
            if len(seq) != len(amplitudes):
                raise ValueError(
                    f"{name} must have the same length as amplitudes ({len(amplitudes)}), "
                    f"got {len(seq)}"
                )
        for i, frequency in enumerate(frequencies):
            if frequency < 0.0:
                raise ValueError(f"frequencies[{i}] must be >= 0, got {frequency!r}")
        object.__setattr__(self, "amplitudes", amplitudes)
        object.__setattr__(self, "frequencies", frequencies)
        object.__setattr__(self, "phases", phases)
        for name in ("offset", "time", "lead"):
            object.__setattr__(self, name, _real(name, getattr(self, name)))
        object.__setattr__(self, "fade_in", _non_negative("fade_in", self.fade_in))

    def _shape(self, t: np.ndarray) -> np.ndarray:
        return shapes.sines_shape(t, self.amplitudes, self.frequencies, self.phases or (),
                                  self.offset, self.time, self.fade_in)


@dataclasses.dataclass(frozen=True)
class Table(Source):
    """Tabulated signal, linearly interpolated or held between breakpoints.

    Before the first breakpoint the output is the first value, after the last
    one the last value. With ``interpolation="hold"`` (zero-order hold) the
    output between breakpoints is the value of the previous breakpoint and is
    right-continuous: at ``t == times[i]`` it is already ``values[i]`` (with the
    same switching tolerance ``1e-9 * max(1, |times[i]|)`` as :class:`Step`).

    Parameters
    ----------
    times : sequence of float, shape (P,)
        [s] Breakpoint times, strictly increasing, P >= 1. Stored as a tuple.
    values : sequence of float, shape (P,)
        Values at the breakpoints, in the units of the connected input.
        Stored as a tuple.
    interpolation : {"linear", "hold"}, optional
        Between breakpoints: straight lines or zero-order hold. Default "linear".
    lead : float, optional
        [s] The source outputs ``r(t + lead)``. Default 0.0.

    Raises
    ------
    ValueError
        If a number is not finite, the sequences are empty or of different
        lengths, ``times`` is not strictly increasing or ``interpolation`` is
        not one of the allowed modes.
    """

    kind: ClassVar[str] = "table"
    INTERPOLATIONS: ClassVar[tuple[str, ...]] = ("linear", "hold")

    times: tuple[float, ...]
    values: tuple[float, ...]
    interpolation: Literal["linear", "hold"] = "linear"
    lead: float = 0.0

    def __post_init__(self) -> None:
        times = _real_tuple("times", self.times)
        values = _real_tuple("values", self.values)
        if len(values) != len(times):
            raise ValueError(
                f"values must have the same length as times ({len(times)}), got {len(values)}"
            )
        for i in range(1, len(times)):
            if times[i] <= times[i - 1]:
                raise ValueError(
                    f"times must be strictly increasing, got times[{i}] = {times[i]!r} "
                    f"<= times[{i - 1}] = {times[i - 1]!r}"
                )
        if self.interpolation not in self.INTERPOLATIONS:
            allowed = ", ".join(repr(mode) for mode in self.INTERPOLATIONS)
            raise ValueError(
                f"interpolation must be one of {allowed}, got {self.interpolation!r}"
                + (
                    did_you_mean(self.interpolation, self.INTERPOLATIONS)
                    if isinstance(self.interpolation, str)
                    else ""
                )
            )
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "lead", _real("lead", self.lead))

    def _shape(self, t: np.ndarray) -> np.ndarray:
        return shapes.table_shape(t, self.times, self.values, self.interpolation == "hold")


@dataclasses.dataclass(frozen=True)
class Constant(Source):
    """Constant signal ``r(t) = value``.

    Parameters
    ----------
    value : float
        The constant, in the units of the connected input.
    lead : float, optional
        [s] Accepted for uniformity; has no effect on a constant. Default 0.0.

    Raises
    ------
    ValueError
        If a field is not a finite real number.
    """

    kind: ClassVar[str] = "constant"

    value: float
    lead: float = 0.0

    def __post_init__(self) -> None:
        for name in ("value", "lead"):
            object.__setattr__(self, name, _real(name, getattr(self, name)))

    def _shape(self, t: np.ndarray) -> np.ndarray:
        return shapes.constant_shape(t, self.value)


# --------------------------------------------------------------------------- factory

_KINDS: dict[str, type[Source]] = {cls.kind: cls for cls in (Step, SCurve, Sines, Table, Constant)}

#: Source classes by the ``kind`` a spec names, in the order messages list them; a spec's
#: other keys are the class's fields (the scenario reference is generated from them).
SOURCE_KINDS: Mapping[str, type[Source]] = MappingProxyType(_KINDS)


def _quoted(names: Sequence[str]) -> str:
    return ", ".join(repr(name) for name in names)


def source_from_spec(spec: Mapping[str, Any]) -> Source:
    """Build a source from a spec mapping, e.g. a table of a scenario file.

    Parameters
    ----------
    spec : Mapping[str, Any]
        ``{"kind": <kind>, <field>: <value>, ...}`` where ``kind`` is one of
        ``"step"``, ``"s_curve"``, ``"sines"``, ``"table"``, ``"constant"`` and
        the other keys are the fields of the corresponding class
        (:class:`Step`, :class:`SCurve`, :class:`Sines`, :class:`Table`,
        :class:`Constant`). Lists are accepted for sequence fields. The
        inverse is :meth:`Source.to_spec`.

    Returns
    -------
    Source
        The validated source.

    Raises
    ------
    ValueError
        If ``spec`` is not a mapping, ``kind`` is missing or unknown, a key is
        unknown or a required key is missing (the message lists the allowed
        keys and suggests the closest one), or a field fails validation.

    Examples
    --------
    >>> source_from_spec({"kind": "step", "amplitude": 2.0, "time": 0.5})
    Step(amplitude=2.0, time=0.5, initial=0.0, lead=0.0)
    """
    if not isinstance(spec, Mapping):
        raise ValueError(f"a source spec must be a mapping, got {spec!r}")
    if "kind" not in spec:
        raise ValueError(
            f"a source spec needs the key 'kind' (one of: {', '.join(_KINDS)}), "
            f"got keys {_quoted([str(key) for key in spec])}"
        )
    kind = spec["kind"]
    if not isinstance(kind, str) or kind not in _KINDS:
        raise ValueError(
            f"unknown source kind {kind!r} (allowed: {', '.join(_KINDS)})"
            + (did_you_mean(kind, list(_KINDS)) if isinstance(kind, str) else "")
        )
    cls = _KINDS[kind]
    fields = dataclasses.fields(cls)  # type: ignore[arg-type]
    allowed = [field.name for field in fields]
    arguments = {key: value for key, value in spec.items() if key != "kind"}

    unknown = [key for key in arguments if key not in allowed]
    if unknown:
        noun = "key" if len(unknown) == 1 else "keys"
        message = (
            f"unknown {noun} {_quoted([str(key) for key in unknown])} for a {kind} source "
            f"(allowed: {', '.join(allowed)})"
        )
        hints = [
            (key, matches[0])
            for key in unknown
            if isinstance(key, str) and (matches := difflib.get_close_matches(key, allowed, n=1))
        ]
        if len(unknown) == 1 and hints:
            message += f"; did you mean {hints[0][1]!r}?"
        elif hints:
            message += "; did you mean " + ", ".join(f"{m!r} for {k!r}" for k, m in hints) + "?"
        raise ValueError(message)

    required = [
        field.name
        for field in fields
        if field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING
    ]
    missing = [name for name in required if name not in arguments]
    if missing:
        noun = "key" if len(missing) == 1 else "keys"
        raise ValueError(
            f"missing {noun} {_quoted(missing)} for a {kind} source "
            f"(required: {', '.join(required)}; allowed: {', '.join(allowed)})"
        )
    return cls(**arguments)
