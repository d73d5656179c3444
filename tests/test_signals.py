"""Tests for twodof.cosim.signals: reference sources fed into FMU inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from twodof.cosim.signals import (
    Constant,
    SCurve,
    Sines,
    Source,
    Step,
    Table,
    source_from_spec,
)

H = 0.002  # [s] a typical master step size; k*H is not exact in binary floating point
GRID = np.arange(0, 1001) * H  # [s] the tick grid t_k = k*H over 2 s, as the master builds it

# Tolerance for closed-form formulas re-evaluated with a different operation order: a few ulp
# of values of order 1-10 (numpy's sin/cos are accurate to about 1 ulp), far below 1e-12.
RTOL_FORMULA = 1e-12
ATOL_FORMULA = 1e-12


# --------------------------------------------------------------------------- Step


def test_step_switches_at_exact_time_including_equality() -> None:
    t = np.array([-1.0, 0.999999, 1.0, 1.000001, 3.0])
    r = Step(2.0, time=1.0, initial=0.5)(t)
    # Exact equality: the step is a pure select between two representable floats.
    np.testing.assert_array_equal(r, [0.5, 0.5, 2.5, 2.5, 2.5])


def test_step_at_0p1_on_0p002_grid_switches_at_index_50() -> None:
    r = Step(1.0, time=0.1)(GRID)
    # Exact: the first nonzero index must be 50, whatever the rounding of 50*0.002.
    assert int(np.argmax(r > 0.0)) == 50
    assert r[49] == 0.0
    assert r[50] == 1.0


@pytest.mark.parametrize("k_switch", [1, 7, 50, 333, 1000])
def test_step_on_grid_switches_at_its_index(k_switch: int) -> None:
    # The step time is computed exactly as the master computes grid points.
    r = Step(1.0, time=k_switch * H)(GRID)
    assert int(np.argmax(r > 0.0)) == k_switch  # exact index, no tolerance needed


def test_step_at_decimal_time_matches_decimal_index() -> None:
    # 0.1 is not k*0.002 bit-for-bit for some k; the switching tolerance must absorb it.
    for k in range(1, 1001):
        time = round(k * H, 10)  # the "decimal" time a user would write in a scenario
        assert int(np.argmax(Step(1.0, time=time)(GRID) > 0.0)) == k, time


def test_step_lead_shifts_step_earlier_by_exactly_lead() -> None:
    lead = 0.02  # [s] = 10 ticks
    plain = Step(1.0, time=0.1)(GRID)
    led = Step(1.0, time=0.1, lead=lead)(GRID)
    assert int(np.argmax(plain > 0.0)) == 50  # exact index
    assert int(np.argmax(led > 0.0)) == 40  # exact index: 0.1 - 0.02 = 0.08 = 40 ticks
    # Exact: the shifted signal is the plain one shifted by 10 samples.
    np.testing.assert_array_equal(led[:-10], plain[10:])


def test_step_tolerance_is_not_too_wide() -> None:
    # A time just 1e-6 s before a 1 s step must still be "before" (tolerance is 1e-9 s there).
    r = Step(1.0, time=1.0)(np.array([1.0 - 1e-6, 1.0 - 1e-10]))
    np.testing.assert_array_equal(r, [0.0, 1.0])  # exact select


def test_call_returns_new_float_array_of_same_shape() -> None:
    t = np.array([0, 1, 2])  # integer input is accepted and converted
    r = Constant(3.0)(t)
    assert r.dtype == np.float64
    assert r.shape == (3,)
    assert r is not t
    assert Step(1.0)(np.array([])).shape == (0,)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_call_rejects_non_finite_times(bad: float) -> None:
    with pytest.raises(ValueError, match=r"t must be finite, got .* at flat index 1"):
        Step(1.0)(np.array([0.0, bad]))


# --------------------------------------------------------------------------- SCurve


def test_s_curve_endpoints_and_outside() -> None:
    s = SCurve(amplitude=3.0, duration=0.5, time=0.2, initial=-1.0)
    r = s(np.array([-1.0, 0.2, 0.7, 5.0]))
    # Exact: tau clips to exactly 0 or 1, where the polynomial is exactly 0 or 1.
    np.testing.assert_array_equal(r, [-1.0, -1.0, 2.0, 2.0])


def test_s_curve_monotone_and_midpoint() -> None:
    s = SCurve(amplitude=3.0, duration=0.5, time=0.2, initial=-1.0)
    r = s(GRID)
    assert np.all(np.diff(r) >= 0.0)  # exact: the quintic is non-decreasing on [0, 1]
    # tau = 0.5 is exact, so s(0.5) = 0.5 up to the rounding of a few products.
    assert s(np.array([0.45]))[0] == pytest.approx(-1.0 + 1.5, rel=RTOL_FORMULA)


def test_s_curve_negative_amplitude_is_monotone_decreasing() -> None:
    r = SCurve(amplitude=-2.0, duration=1.0)(GRID)
    assert np.all(np.diff(r) <= 0.0)  # exact sign property
    assert r[-1] == -2.0  # exact: tau clipped to 1


def test_s_curve_peak_velocity_from_finite_differences() -> None:
    A, D = 2.0, 0.8
    s = SCurve(amplitude=A, duration=D, time=0.1)
    dt = 1e-4
    t = np.arange(0.0, 1.2, dt)
    v = np.gradient(s(t), dt)
    assert s.peak_velocity == 1.875 * A / D  # exact: same expression
    # Central differences err by <= (dt^2/6)*max|r'''| = 1.7e-9*(60*A/D^3 = 234) ~ 4e-7 absolute,
    # i.e. < 1e-7 relative to the 4.69 peak; rel=1e-5 leaves ample margin.
    assert v.max() == pytest.approx(1.875 * A / D, rel=1e-5)
    # The peak sits at the midpoint; the 0.5*|r'''|*dt^2 ~ 6e-7 drop one sample away dwarfs the
    # ~1e-12 rounding noise of the differences, so argmax is within one sample.
    assert abs(t[np.argmax(v)] - (0.1 + D / 2)) <= dt


def test_s_curve_peak_acceleration_from_finite_differences() -> None:
    A, D = 2.0, 0.8
    s = SCurve(amplitude=A, duration=D)
    dt = 1e-4
    t = np.arange(0.0, D, dt)
    a = np.gradient(np.gradient(s(t), dt), dt)
    # Documented value 10/sqrt(3) ~ 5.7735; the literal is rounded to 4 decimals.
    assert s.peak_acceleration == pytest.approx(5.7735 * A / D**2, rel=1e-5)
    # Nested central differences: O(dt^2) error well below 1e-4 of the peak (away from the ends).
    assert a[5:-5].max() == pytest.approx(s.peak_acceleration, rel=1e-4)


# --------------------------------------------------------------------------- Sines


def test_sines_match_closed_form() -> None:
    a, f, p = (1.0, 0.3), (2.0, 7.5), (0.4, -1.2)
    s = Sines(amplitudes=a, frequencies=f, phases=p, offset=0.5, time=0.25)
    t = GRID
    expected = np.where(
        t >= 0.25,
        0.5
        + a[0] * np.sin(2 * np.pi * f[0] * (t - 0.25) + p[0])
        + a[1] * np.sin(2 * np.pi * f[1] * (t - 0.25) + p[1]),
        0.5,
    )
    np.testing.assert_allclose(s(t), expected, rtol=RTOL_FORMULA, atol=ATOL_FORMULA)


def test_sines_offset_before_start_and_phase_at_start() -> None:
    s = Sines(amplitudes=(2.0,), frequencies=(1.0,), phases=(math.pi / 2,), offset=1.0, time=0.5)
    r = s(np.array([0.0, 0.4999, 0.5]))
    assert r[0] == 1.0  # exact: before start only the offset
    assert r[1] == 1.0  # exact
    # At the start, sin(pi/2) = 1 up to rounding of pi/2.
    assert r[2] == pytest.approx(3.0, rel=RTOL_FORMULA)


def test_sines_default_phases_are_zero() -> None:
    s = Sines(amplitudes=[1.0, 1.0], frequencies=[1.0, 3.0])
    assert s.phases == (0.0, 0.0)  # exact: normalised default
    t = np.array([0.125])
    expected = math.sin(2 * math.pi * 0.125) + math.sin(2 * math.pi * 3 * 0.125)
    assert s(t)[0] == pytest.approx(expected, rel=RTOL_FORMULA)


def test_sines_fade_in_envelope_at_start_half_and_end() -> None:
    fade = 0.4
    # A zero-frequency "sine" with phase pi/2 is the constant 1, so the output is the envelope.
    s = Sines(amplitudes=(1.0,), frequencies=(0.0,), phases=(math.pi / 2,), time=0.2, fade_in=fade)
    r = s(np.array([0.2, 0.2 + fade / 2, 0.2 + fade, 5.0]))
    assert r[0] == 0.0  # exact: cos(0) = 1, so w = 0
    assert r[1] == pytest.approx(0.5, rel=RTOL_FORMULA)  # w(1/2) = 1/2 up to cos(pi/2) ~ 6e-17
    assert r[2] == pytest.approx(1.0, rel=RTOL_FORMULA)  # w(1) = 1 (cos(pi) = -1 exactly)
    assert r[3] == pytest.approx(1.0, rel=RTOL_FORMULA)  # envelope stays 1 after the fade


def test_sines_fade_in_multiplies_closed_form() -> None:
    s = Sines(amplitudes=(1.5,), frequencies=(3.0,), phases=(0.3,), time=0.1, fade_in=0.5)
    t = GRID
    tau = np.clip((t - 0.1) / 0.5, 0.0, 1.0)
    expected = np.where(
        t >= 0.1,
        0.5 * (1 - np.cos(np.pi * tau)) * 1.5 * np.sin(2 * np.pi * 3.0 * (t - 0.1) + 0.3),
        0.0,
    )
    np.testing.assert_allclose(s(t), expected, rtol=RTOL_FORMULA, atol=ATOL_FORMULA)


# --------------------------------------------------------------------------- Table


def test_table_linear_at_between_and_outside_breakpoints() -> None:
    tab = Table(times=(0.0, 1.0, 3.0), values=(1.0, 3.0, -1.0))
    r = tab(np.array([-5.0, 0.0, 0.5, 1.0, 2.0, 3.0, 10.0]))
    # Breakpoints and midpoints are exact in binary; np.interp adds at most one rounding.
    np.testing.assert_allclose(r, [1.0, 1.0, 2.0, 3.0, 1.0, -1.0, -1.0], rtol=0, atol=1e-15)


def test_table_hold_at_between_and_outside_breakpoints() -> None:
    tab = Table(times=(0.0, 1.0, 3.0), values=(1.0, 3.0, -1.0), interpolation="hold")
    r = tab(np.array([-5.0, 0.0, 0.5, 0.999, 1.0, 2.0, 3.0, 10.0]))
    # Exact: a zero-order hold only selects stored values; right-continuous at breakpoints.
    np.testing.assert_array_equal(r, [1.0, 1.0, 1.0, 1.0, 3.0, 3.0, -1.0, -1.0])


def test_table_hold_on_float_grid_switches_at_decimal_breakpoint() -> None:
    tab = Table(times=(0.0, 0.1, 0.3), values=(0.0, 1.0, 2.0), interpolation="hold")
    r = tab(GRID)
    assert int(np.argmax(r >= 1.0)) == 50  # exact index: same tolerance rule as Step
    assert int(np.argmax(r >= 2.0)) == 150  # exact index


def test_table_single_point_and_lead() -> None:
    np.testing.assert_array_equal(Table((1.0,), (4.0,))(np.array([0.0, 2.0])), [4.0, 4.0])
    led = Table((0.0, 1.0), (0.0, 1.0), lead=0.25)
    # 0.25 + 0.25 = 0.5 exactly in binary; linear interpolation at 0.5 is exact.
    assert led(np.array([0.25]))[0] == 0.5


def test_constant() -> None:
    np.testing.assert_array_equal(Constant(2.5, lead=1.0)(GRID[:4]), [2.5] * 4)  # exact fill


# --------------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("factory", "message"),
    [
        (lambda: SCurve(1.0, duration=-1.0), "duration must be > 0, got -1.0"),
        (lambda: SCurve(1.0, duration=0), "duration must be > 0, got 0.0"),
        (lambda: Step(math.nan), "amplitude must be finite, got nan"),
        (lambda: Step(1.0, time=math.inf), "time must be finite, got inf"),
        (lambda: Step(1.0, initial=-math.inf), "initial must be finite, got -inf"),
        (lambda: Step(1.0, lead=math.nan), "lead must be finite, got nan"),
        (lambda: Step("1.0"), "amplitude must be a finite real number, got '1.0'"),
        (lambda: Step(True), "amplitude must be a finite real number, got True"),
        (lambda: Constant(math.nan), "value must be finite, got nan"),
        (lambda: SCurve(1.0, 1.0, time=math.nan), "time must be finite, got nan"),
        (lambda: Sines((1.0,), (1.0,), fade_in=-0.5), "fade_in must be >= 0, got -0.5"),
        (lambda: Sines((1.0,), (-2.0,)), "frequencies[0] must be >= 0, got -2.0"),
        (lambda: Sines((1.0, math.nan), (1.0, 2.0)), "amplitudes[1] must be finite, got nan"),
        (lambda: Sines((1.0,), (1.0,), phases=(math.inf,)), "phases[0] must be finite, got inf"),
        (lambda: Sines((), ()), "amplitudes must not be empty"),
        (lambda: Sines(1.0, (1.0,)), "amplitudes must be a sequence of finite real numbers"),
        (
            lambda: Sines((1.0, 2.0), (1.0,)),
            "frequencies must have the same length as amplitudes (2), got 1",
        ),
        (
            lambda: Sines((1.0,), (1.0,), phases=(0.0, 0.0)),
            "phases must have the same length as amplitudes (1), got 2",
        ),
        (lambda: Sines((1.0,), (1.0,), offset=math.nan), "offset must be finite, got nan"),
        (
            lambda: Table((0.0, 1.0, 1.0), (0.0, 1.0, 2.0)),
            "times must be strictly increasing, got times[2] = 1.0 <= times[1] = 1.0",
        ),
        (
            lambda: Table((0.0, 1.0), (0.0,)),
            "values must have the same length as times (2), got 1",
        ),
        (lambda: Table((0.0, math.inf), (0.0, 1.0)), "times[1] must be finite, got inf"),
        (lambda: Table((0.0,), (math.nan,)), "values[0] must be finite, got nan"),
        (lambda: Table((), ()), "times must not be empty"),
        (
            lambda: Table((0.0,), (1.0,), interpolation="hodl"),
            "interpolation must be one of 'linear', 'hold', got 'hodl'; did you mean 'hold'?",
        ),
    ],
)
def test_validation_messages(factory, message: str) -> None:
    with pytest.raises(ValueError) as excinfo:
        factory()
    assert message in str(excinfo.value)


def test_sources_are_frozen_hashable_and_normalised() -> None:
    s = Sines(amplitudes=[1, 2], frequencies=np.array([1.0, 2.0]))
    assert s.amplitudes == (1.0, 2.0)
    assert type(s.amplitudes[0]) is float
    assert type(s.frequencies[0]) is float
    assert hash(s) == hash(Sines((1.0, 2.0), (1.0, 2.0), (0.0, 0.0)))
    assert isinstance(Step(np.float64(1.0)).amplitude, float)
    with pytest.raises(AttributeError):
        s.offset = 1.0  # type: ignore[misc]


# --------------------------------------------------------------------------- factory

ALL_SOURCES: list[Source] = [
    Step(2.0, time=0.1, initial=-1.0, lead=0.01),
    SCurve(1.5, duration=0.3, time=0.2, initial=0.5, lead=0.02),
    Sines((1.0, 0.5), (2.0, 5.0), (0.0, 1.0), offset=0.1, time=0.05, fade_in=0.2, lead=0.003),
    Table((0.0, 0.5, 1.0), (0.0, 1.0, 0.0), interpolation="hold", lead=0.1),
    Constant(4.2),
]


@pytest.mark.parametrize("source", ALL_SOURCES, ids=lambda s: s.kind)
def test_spec_round_trip(source: Source) -> None:
    spec = source.to_spec()
    assert spec["kind"] == source.kind
    assert all(not isinstance(value, tuple) for value in spec.values())  # lists, serializable
    rebuilt = source_from_spec(spec)
    assert rebuilt == source  # exact: all fields are stored as the same floats
    np.testing.assert_array_equal(rebuilt(GRID), source(GRID))  # exact: same computation


def test_spec_from_dict_with_lists_and_defaults() -> None:
    src = source_from_spec({"kind": "step", "amplitude": 2.0, "time": 0.0})
    assert src == Step(2.0)
    sines = source_from_spec({"kind": "sines", "amplitudes": [1.0], "frequencies": [2]})
    assert sines == Sines((1.0,), (2.0,))
    table = source_from_spec({"kind": "table", "times": [0, 1], "values": [0, 1]})
    assert table == Table((0.0, 1.0), (0.0, 1.0), "linear")
    assert source_from_spec({"kind": "constant", "value": 1}) == Constant(1.0)
    assert source_from_spec({"kind": "s_curve", "amplitude": 1, "duration": 2}) == SCurve(1, 2)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        (
            {"kind": "step", "amplitud": 2.0},
            "unknown key 'amplitud' for a step source "
            "(allowed: amplitude, time, initial, lead); did you mean 'amplitude'?",
        ),
        (
            {"kind": "step", "amplitude": 1.0, "zzz": 1},
            "unknown key 'zzz' for a step source (allowed: amplitude, time, initial, lead)",
        ),
        (
            {"kind": "sines", "amplitude": [1.0], "frequency": [1.0]},
            "unknown keys 'amplitude', 'frequency' for a sines source (allowed: amplitudes, "
            "frequencies, phases, offset, time, fade_in, lead); "
            "did you mean 'amplitudes' for 'amplitude', 'frequencies' for 'frequency'?",
        ),
        (
            {"kind": "stpe", "amplitude": 1.0},
            "unknown source kind 'stpe' (allowed: step, s_curve, sines, table, constant); "
            "did you mean 'step'?",
        ),
        ({"kind": "s-curve"}, "did you mean 's_curve'?"),
        ({"kind": 3}, "unknown source kind 3"),
        ({"amplitude": 1.0}, "a source spec needs the key 'kind'"),
        (
            {"kind": "s_curve", "amplitude": 1.0},
            "missing key 'duration' for a s_curve source (required: amplitude, duration;",
        ),
        ({"kind": "table"}, "missing keys 'times', 'values' for a table source"),
        ({"kind": "s_curve", "amplitude": 1.0, "duration": -1.0}, "duration must be > 0"),
        ([("kind", "step")], "a source spec must be a mapping"),
    ],
)
def test_spec_errors(spec, message: str) -> None:
    with pytest.raises(ValueError) as excinfo:
        source_from_spec(spec)
    assert message in str(excinfo.value)


def test_spec_unknown_key_without_close_match_has_no_suggestion() -> None:
    with pytest.raises(ValueError) as excinfo:
        source_from_spec({"kind": "constant", "value": 1.0, "qqqqqq": 2})
    assert "did you mean" not in str(excinfo.value)
