"""Tests for twodof.results.metrics against closed forms and python-control."""

import math

import control
import numpy as np
import pytest
from scipy.optimize import brentq

from twodof.results.metrics import StepMetrics, integral_absolute_error, rms, step_metrics

TAU = 0.5  # [s] first-order time constant
DT = 1e-4  # [s] fine grid for the first-order closed forms
ZETA = 0.3
WN = 10.0  # [rad/s]


def first_order(t: np.ndarray, tau: float = TAU) -> np.ndarray:
    """Return the unit step response 1 - exp(-t/tau), zero for t < 0."""
    return np.where(t >= 0.0, 1.0 - np.exp(-np.clip(t, 0.0, None) / tau), 0.0)


def second_order(t: np.ndarray, zeta: float = ZETA, wn: float = WN) -> np.ndarray:
    """Return the step response of wn²/(s² + 2ζwn s + wn²), underdamped, t >= 0."""
    wd = wn * math.sqrt(1.0 - zeta**2)
    phi = math.acos(zeta)
    return 1.0 - np.exp(-zeta * wn * t) / math.sqrt(1.0 - zeta**2) * np.sin(wd * t + phi)


@pytest.fixture
def fo_grid() -> np.ndarray:
    # 40 τ long: exp(-40) ≈ 4e-18, so the finite window is "t → ∞" for IAE.
    return np.arange(0.0, 40.0 * TAU + DT / 2, DT)


# --- first-order closed forms -------------------------------------------------


def test_first_order_settling_rise_overshoot_iae(fo_grid: np.ndarray) -> None:
    t = fo_grid
    y = first_order(t)
    m = step_metrics(t, y, np.ones_like(t), np.zeros_like(t), step_time=0.0)
    # Linear interpolation of exp over DT = 1e-4 s errs by ~dt²/(8τ) / slope ≈ 1e-9 s.
    assert m.settling_time == pytest.approx(TAU * math.log(50.0), abs=1e-7)
    # Same interpolation error bound applies to both rise-time crossings.
    assert m.rise_time == pytest.approx(TAU * math.log(9.0), abs=1e-7)
    # A monotone first-order response never passes its target.
    assert m.overshoot == 0.0
    # Trapezoid error is dt²/12 · ∫|e''| = dt²/(12 τ) ≈ 2e-9; tail beyond 40 τ is 2e-18.
    assert m.iae == pytest.approx(TAU, rel=1e-7)
    # e(0) = 1 is the largest error of a monotone response from 0 to 1.
    assert m.peak_error == pytest.approx(1.0, abs=1e-15)
    # RMS closed form: sqrt(τ/(2T)) for e = exp(-t/τ) on [0, T]; sample RMS adds O(dt/T).
    assert m.rms_error == pytest.approx(math.sqrt(TAU / (2 * t[-1])), rel=1e-3)
    # exp(-40) is far below any tolerance of interest.
    assert m.final_error == pytest.approx(0.0, abs=1e-15)


def test_first_order_default_step_time_with_constant_reference(fo_grid: np.ndarray) -> None:
    t = fo_grid
    y = first_order(t)
    m = step_metrics(t, y, np.ones_like(t), np.zeros_like(t))
    # Constant r puts the step at t[0] = 0 with y0 = y[0] = 0: same as the explicit case.
    assert m.settling_time == pytest.approx(TAU * math.log(50.0), abs=1e-7)
    # Same interpolation bound as above.
    assert m.rise_time == pytest.approx(TAU * math.log(9.0), abs=1e-7)


@pytest.mark.parametrize("band", [0.01, 0.05, 0.1])
def test_first_order_settling_for_other_bands(fo_grid: np.ndarray, band: float) -> None:
    t = fo_grid
    m = step_metrics(t, first_order(t), np.ones_like(t), np.zeros_like(t), band=band)
    # exp(-ts/τ) = band closed form; interpolation error as in the 2 % case.
    assert m.settling_time == pytest.approx(-TAU * math.log(band), abs=1e-7)


# --- second order: closed form and python-control ------------------------------


@pytest.fixture
def so_data() -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(0.0, 5.0 + 5e-4, 1e-3)  # exp(-ζωn·5) ≈ 3e-7: settled at the end
    return t, second_order(t)


def test_second_order_closed_form_matches_control(so_data: tuple[np.ndarray, np.ndarray]) -> None:
    t, y = so_data
    sys = control.tf([WN**2], [1.0, 2 * ZETA * WN, WN**2])
    resp = control.step_response(sys, timepts=t)
    # Guard on the test helper itself: python-control's matrix-exponential step is ~1e-12 exact.
    np.testing.assert_allclose(np.squeeze(resp.outputs), y, atol=1e-9)


def test_second_order_overshoot_closed_form(so_data: tuple[np.ndarray, np.ndarray]) -> None:
    t, y = so_data
    m = step_metrics(t, y, np.ones_like(t), np.zeros_like(t))
    expected = math.exp(-math.pi * ZETA / math.sqrt(1 - ZETA**2))
    # Sampled peak misses the true peak by ≤ dt/2 = 5e-4 s: error ≤ ½·|y''|·(dt/2)² ≈ 2e-5.
    assert m.overshoot == pytest.approx(expected, abs=5e-5)
    # The peak error is the step itself at t = 0 (|1 - 0| > overshoot 0.37).
    assert m.peak_error == pytest.approx(1.0, abs=1e-12)


def test_second_order_against_control_step_info(so_data: tuple[np.ndarray, np.ndarray]) -> None:
    t, y = so_data
    dt = t[1] - t[0]
    sys = control.tf([WN**2], [1.0, 2 * ZETA * WN, WN**2])
    info = control.step_info(sys, timepts=t, SettlingTimeThreshold=0.02)
    m = step_metrics(t, y, np.ones_like(t), np.zeros_like(t), band=0.02)
    # step_info reports the first sample after the last outside one (no interpolation);
    # ours interpolates between those two samples, so it is earlier by less than dt.
    assert info["SettlingTime"] - dt <= m.settling_time <= info["SettlingTime"]
    # step_info rounds both 10 % and 90 % crossings up to a sample; the difference of two
    # such roundings is off by less than one sample period.
    assert m.rise_time == pytest.approx(info["RiseTime"], abs=dt)
    # step_info's overshoot is in percent of the same sampled peak.
    assert 100.0 * m.overshoot == pytest.approx(info["Overshoot"], abs=1e-9)


def test_second_order_negative_step_overshoot() -> None:
    t = np.arange(0.0, 5.0 + 5e-4, 1e-3)
    y0, target = 1.0, -1.0
    y = y0 + (target - y0) * second_order(t)  # mirrored: starts at +1, settles at -1
    r = np.full_like(t, target)
    m = step_metrics(t, y, r, np.zeros_like(t), step_time=0.0)
    expected = math.exp(-math.pi * ZETA / math.sqrt(1 - ZETA**2))
    # Overshoot is measured below the target for a downward step; same sampling bound.
    assert m.overshoot == pytest.approx(expected, abs=5e-5)
    m_up = step_metrics(t, second_order(t), np.ones_like(t), np.zeros_like(t))
    # Scaling by -2 must leave the time metrics unchanged up to rounding.
    assert m.settling_time == pytest.approx(m_up.settling_time, abs=1e-9)
    # Same: level crossings are invariant under affine rescaling of y.
    assert m.rise_time == pytest.approx(m_up.rise_time, abs=1e-9)


# --- step placement and sign ----------------------------------------------------


def test_step_at_nonzero_time_detected_from_reference() -> None:
    k = 10_000  # step index: t_s = 1 s on the DT grid
    t = np.arange(0, k + int(40 * TAU / DT) + 1) * DT
    t_s = t[k]
    y_start, amplitude = 0.5, 2.0
    y = y_start + amplitude * first_order(t - t_s)
    r = np.where(np.arange(t.size) >= k, y_start + amplitude, y_start)
    u = np.zeros_like(t)
    u[: k - 1] = 7.0  # large pre-step effort must be outside the window
    u[k + 5] = -3.0
    m = step_metrics(t, y, r, u)
    # Same first-order closed forms, shifted by t_s; interpolation error ~1e-9 s.
    assert m.settling_time == pytest.approx(TAU * math.log(50.0), abs=1e-7)
    # Rise time is independent of offset and amplitude.
    assert m.rise_time == pytest.approx(TAU * math.log(9.0), abs=1e-7)
    # IAE scales with the amplitude: A·τ; trapezoid error ~A·dt²/(12τ).
    assert m.iae == pytest.approx(amplitude * TAU, rel=1e-7)
    # Pre-step samples are excluded, so only the post-step |u| = 3 counts.
    assert m.peak_effort == 3.0
    # Explicit step_time equal to the detected one gives identical metrics.
    assert step_metrics(t, y, r, u, step_time=float(t_s)) == m


def test_step_time_between_samples_uses_interpolated_initial_value() -> None:
    t = np.arange(0.0, 20.0 + DT / 2, DT)
    t_s = 1.00005  # halfway between two samples
    y = first_order(t - t_s)
    m = step_metrics(t, y, np.ones_like(t), np.zeros_like(t), step_time=t_s)
    # y0 is interpolated across the kink at t_s (≈ 5e-5, not 0), which shrinks the step.
    y0 = float(np.interp(t_s, t, y))
    assert 0.0 < y0 < 1e-4
    # Closed form with step 1 - y0: exp(-ts/τ) = 0.02·(1 - y0); interpolation error ~1e-9 s.
    assert m.settling_time == pytest.approx(-TAU * math.log(0.02 * (1.0 - y0)), abs=1e-7)
    # Levels y0 + 0.1/0.9·(1 - y0) give exp ratios 0.9/0.1 whatever y0: τ ln 9.
    assert m.rise_time == pytest.approx(TAU * math.log(9.0), abs=1e-7)


def test_negative_first_order_step(fo_grid: np.ndarray) -> None:
    t = fo_grid
    y = 3.0 - 2.0 * first_order(t)  # from 3 down to 1
    r = np.ones_like(t)
    m = step_metrics(t, y, r, np.zeros_like(t), step_time=0.0)
    # Band is 2 % of |step| = 0.04: exp(-ts/τ)·2 = 0.04 gives τ ln 50 again.
    assert m.settling_time == pytest.approx(TAU * math.log(50.0), abs=1e-7)
    # Downward crossings of 2.8 and 1.2.
    assert m.rise_time == pytest.approx(TAU * math.log(9.0), abs=1e-7)
    # Monotone decrease never goes below the target.
    assert m.overshoot == 0.0
    # IAE = |step|·τ with the trapezoid bound as above.
    assert m.iae == pytest.approx(2.0 * TAU, rel=1e-7)


# --- settling edge cases ----------------------------------------------------------


def test_never_settles_sustained_oscillation() -> None:
    t = np.linspace(0.0, 4.0, 4001)  # ends at cos(2π·4) = 1: last sample outside the band
    y = 1.0 - np.cos(2.0 * np.pi * t)
    m = step_metrics(t, y, np.ones_like(t), np.zeros_like(t))
    # The last sample is outside the band by definition of the signal.
    assert math.isnan(m.settling_time)
    # Peak 2 at t = 0.5 is on the grid: overshoot is exactly 100 % up to rounding.
    assert m.overshoot == pytest.approx(1.0, abs=1e-12)


def test_never_reaches_target_gives_nan_settling_and_rise() -> None:
    t = np.linspace(0.0, 10.0, 1001)
    y = 0.5 * (1.0 - np.exp(-t))  # creeps towards 0.5, target 1
    m = step_metrics(t, y, np.ones_like(t), np.zeros_like(t))
    # Last sample is 0.5 away from the target: outside any band < 1.
    assert math.isnan(m.settling_time)
    # 90 % of the step (0.9) is never reached.
    assert math.isnan(m.rise_time)
    # Final error is r - y at the last sample, closed form.
    assert m.final_error == pytest.approx(0.5 * (1.0 + math.exp(-10.0)), abs=1e-12)


def test_leaves_band_at_last_sample_gives_nan() -> None:
    t = np.linspace(0.0, 20.0, 20001)
    y = first_order(t)
    y[-1] = 1.5  # a late disturbance at the very last sample
    m = step_metrics(t, y, np.ones_like(t), np.zeros_like(t))
    # The definition: NaN if the last sample is outside the band.
    assert math.isnan(m.settling_time)


def test_exactly_on_target_response() -> None:
    t = np.linspace(0.0, 1.0, 101)
    r = np.where(t >= 0.3, 2.0, 0.0)
    y = r.copy()  # perfect tracking: y(step) already equals the target
    m = step_metrics(t, y, r, np.zeros_like(t))
    # Zero step size: band is 2 % of |target| and y never leaves it.
    assert m.settling_time == 0.0
    # Rise time and overshoot are undefined for a zero step.
    assert math.isnan(m.rise_time)
    assert math.isnan(m.overshoot)
    # r - y is identically zero.
    assert m.peak_error == 0.0
    assert m.rms_error == 0.0
    assert m.iae == 0.0
    assert m.final_error == 0.0


def test_constant_zero_reference_and_output() -> None:
    t = np.linspace(0.0, 1.0, 11)
    z = np.zeros_like(t)
    m = step_metrics(t, z, z, z)
    # Target 0 and step 0: band is 2 % of `tiny`, and y = 0 is inside it.
    assert m.settling_time == 0.0


def test_zero_step_band_relative_to_target() -> None:
    t = np.linspace(0.0, 10.0, 100_001)
    target, tau = 5.0, 0.5
    bump = (t / tau) * np.exp(1.0 - t / tau)  # 0 at t = 0, peak 1 at t = τ, decays
    y = target + bump
    m = step_metrics(t, y, np.full_like(t, target), np.zeros_like(t))
    # Band = 0.02·|target| = 0.1; the decaying flank crosses 0.1 once after the peak.
    expected = brentq(lambda s: (s / tau) * math.exp(1.0 - s / tau) - 0.1, tau, 10.0)
    # Linear interpolation on a 1e-4 s grid: error ≪ 1e-7 s.
    assert m.settling_time == pytest.approx(expected, abs=1e-7)


# --- effort, helpers, dict --------------------------------------------------------


def test_peak_effort_known_u() -> None:
    t = np.linspace(0.0, 1.0, 1001)
    u = 3.0 * np.sin(2.0 * np.pi * t)
    u[400] = -4.25
    m = step_metrics(t, first_order(t, 0.05), np.ones_like(t), u)
    # The injected sample dominates the sine amplitude 3: exact value.
    assert m.peak_effort == 4.25


def test_rms_and_iae_helpers() -> None:
    t = np.linspace(0.0, 2.0, 2001)[:-1]  # whole periods, endpoint excluded
    x = 3.0 * np.sin(2.0 * np.pi * t)
    # Sample RMS of a sine over whole periods is exactly A/√2 (discrete orthogonality).
    assert rms(x) == pytest.approx(3.0 / math.sqrt(2.0), rel=1e-12)
    # Trapezoid is exact for a piecewise-linear |e| with kinks on samples.
    assert integral_absolute_error([0.0, 1.0, 3.0], [2.0, -2.0, 0.0]) == pytest.approx(4.0)
    # A single sample spans no time.
    assert integral_absolute_error([1.0], [5.0]) == 0.0


def test_as_dict(fo_grid: np.ndarray) -> None:
    t = fo_grid
    m = step_metrics(t, first_order(t), np.ones_like(t), np.zeros_like(t))
    d = m.as_dict()
    # Field order and types are part of the API (CSV/JSON export).
    assert list(d) == [
        "settling_time",
        "rise_time",
        "overshoot",
        "peak_error",
        "rms_error",
        "iae",
        "peak_effort",
        "final_error",
    ]
    assert all(type(v) is float for v in d.values())
    assert StepMetrics(**d) == m


# --- validation ---------------------------------------------------------------------


def _ok(n: int = 30) -> dict[str, np.ndarray]:
    t = np.linspace(0.0, 1.0, n)
    return {"t": t, "y": first_order(t, 0.1), "r": np.ones(n), "u": np.zeros(n)}


@pytest.mark.parametrize("name", ["t", "y", "r", "u"])
def test_nan_reported_with_name_and_index(name: str) -> None:
    args = _ok()
    args[name] = args[name].copy()
    args[name][17] = np.nan
    with pytest.raises(ValueError, match=rf"^{name} contains NaN at index 17$"):
        step_metrics(**args)


def test_inf_reported() -> None:
    args = _ok()
    args["u"][3] = -np.inf
    with pytest.raises(ValueError, match=r"^u contains -inf at index 3$"):
        step_metrics(**args)


def test_unequal_lengths() -> None:
    args = _ok()
    args["r"] = args["r"][:-1]
    with pytest.raises(ValueError, match=r"equal lengths, got t: 30, y: 30, r: 29, u: 30"):
        step_metrics(**args)


def test_too_few_samples() -> None:
    with pytest.raises(ValueError, match=r"at least 2 samples are required, got 1"):
        step_metrics([0.0], [0.0], [1.0], [0.0])


def test_not_one_dimensional() -> None:
    args = _ok()
    args["y"] = args["y"].reshape(1, -1)
    with pytest.raises(ValueError, match=r"^y must be 1-D, got shape \(1, 30\)$"):
        step_metrics(**args)


def test_time_not_strictly_increasing() -> None:
    args = _ok()
    args["t"][5] = args["t"][4]
    with pytest.raises(ValueError, match=r"t must be strictly increasing, but t\[5\]"):
        step_metrics(**args)


@pytest.mark.parametrize("band", [0.0, 1.0, -0.1, 1.5, float("nan")])
def test_band_out_of_range(band: float) -> None:
    with pytest.raises(ValueError, match=r"band must be in the open interval \(0, 1\)"):
        step_metrics(**_ok(), band=band)


@pytest.mark.parametrize("step_time", [-0.5, 1.5, float("nan")])
def test_step_time_outside_span(step_time: float) -> None:
    with pytest.raises(ValueError, match=r"step_time must lie within \[t\[0\], t\[-1\]\]"):
        step_metrics(**_ok(), step_time=step_time)


def test_helper_validation() -> None:
    with pytest.raises(ValueError, match=r"^e contains NaN at index 1$"):
        integral_absolute_error([0.0, 1.0], [0.0, np.nan])
    with pytest.raises(ValueError, match=r"t and e must have equal lengths"):
        integral_absolute_error([0.0, 1.0], [0.0])
    with pytest.raises(ValueError, match=r"^x must not be empty$"):
        rms([])


# -- step metrics over arrays too long for memory ------------------------------------------


@pytest.mark.parametrize("block", [2, 3, 1000, 1 << 20])
@pytest.mark.parametrize("kind", ["underdamped", "overdamped", "late_step", "zero_step",
                                  "never_settles"])
def test_step_metrics_in_blocks_equal_the_whole_array_version(block: int, kind: str) -> None:
    from twodof.results.metrics import step_metrics_in_blocks

    t = np.linspace(0.0, 2.0, 4001)
    r = np.where(t >= (0.5 if kind == "late_step" else 0.0), 1.0, 0.0)
    if kind == "zero_step":
        r = np.zeros_like(t)
    w, z = 12.0, (0.2 if kind != "overdamped" else 1.5)
    s = np.clip(t - (0.5 if kind == "late_step" else 0.0), 0.0, None)
    y = 1.0 - np.exp(-z * w * s) * np.cos(w * np.sqrt(abs(1 - z * z)) * s)
    if kind == "zero_step":
        y = 1e-3 * np.sin(20 * t) * np.exp(-t)
    if kind == "never_settles":
        y = y + 0.2 * np.sin(40 * t)
    u = 3.0 * (r - y)
    whole = step_metrics(t, y, r, u).as_dict()
    blocks = step_metrics_in_blocks(t, y, r, u, block=block).as_dict()
    for name, value in whole.items():
        if name in ("rms_error", "iae"):  # sums of blocks: rounding only
            assert blocks[name] == pytest.approx(value, rel=1e-13, abs=0), name
        else:  # the same samples and interpolations: equal exactly (NaN where NaN)
            assert (math.isnan(value) and math.isnan(blocks[name])) or blocks[name] == value, \
                name


def test_step_metrics_in_blocks_refuse_what_step_metrics_refuses() -> None:
    from twodof.results.metrics import step_metrics_in_blocks

    t = np.linspace(0.0, 1.0, 11)
    ones = np.ones_like(t)
    with pytest.raises(ValueError, match="finite; first bad value at index 7"):
        y = ones.copy()
        y[7] = np.nan
        step_metrics_in_blocks(t, y, ones, ones, block=4)
    with pytest.raises(ValueError, match="strictly increasing"):
        step_metrics_in_blocks(t[::-1].copy(), ones, ones, ones, block=4)
    with pytest.raises(ValueError, match="band"):
        step_metrics_in_blocks(t, ones, ones, ones, band=1.5)
