"""Tier 1 (pure numerics): twodof.design.frequency against closed-form results.

Every figure is checked against a formula derived by hand (stated next to each test) or
against an independent brute-force computation; each tolerance says where it comes from.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from twodof.design.frequency import (
    HINF_GRID,
    FrequencyError,
    NyquistData,
    bandwidth,
    bandwidth_level,
    continuous_hinf_norm,
    control_response,
    crossing_frequency,
    discrete_hinf_norm,
    discretized_response,
    frequency_response,
    gain_margin,
    hinf_norm,
    hinf_norm_on_grid,
    log_grid,
    max_singular_value,
    max_singular_values,
    min_distance_to_critical_point,
    nyquist_data,
    phase_margin,
    stability_margin,
    state_space_response,
    system_bandwidth,
    unit_circle_grid,
    winding_number,
)

s = control.tf("s")

#: 200 points per decade over 1e-3 … 1e4 rad/s: the grid of most tests here.
W = log_grid(-3, 4, 200)
#: Ratio of neighbouring grid points, 10^(1/200) = 1.0116.
STEP = 10.0 ** (1 / 200)


def _second_order(zeta: float, wn: float) -> control.TransferFunction:
    return control.tf([wn**2], [1.0, 2 * zeta * wn, wn**2])


# ------------------------------------------------------------------------------- grids


def test_log_grid_has_the_asked_points_per_decade_and_both_ends() -> None:
    w = log_grid(-2, 5, 2000)
    assert w.size == 14001
    assert w[0] == pytest.approx(1e-2, rel=1e-15) and w[-1] == pytest.approx(1e5, rel=1e-15)
    # constant ratio: exactly what np.logspace gives (the grids of the analyses are these)
    np.testing.assert_array_equal(w, np.logspace(-2.0, 5.0, 14001))
    assert HINF_GRID.size == 4001 and HINF_GRID[0] == 1e-4
    with pytest.raises(FrequencyError):
        log_grid(3, 1, 10)
    theta = unit_circle_grid(5)
    assert theta[0] == 0.0 and theta[-1] == math.pi


# --------------------------------------------------------------------------- responses


def test_continuous_responses_of_tf_and_ss_agree_with_the_formula() -> None:
    a = 7.0
    G = control.tf([a], [1.0, a])
    expected = a / (1j * W + a)
    # both are a single rational evaluation: agreement to rounding (1e-13 relative)
    np.testing.assert_allclose(frequency_response(G, W), expected, rtol=1e-13)
    np.testing.assert_allclose(frequency_response(control.ss(G), W), expected, rtol=1e-13)
    np.testing.assert_allclose(control_response(G, W), expected, rtol=1e-13)
    assert np.array_equal(frequency_response(expected, W), expected)  # an array passes through
    with pytest.raises(FrequencyError):
        frequency_response(expected[:-1], W)


def test_discrete_responses_are_evaluated_on_the_unit_circle() -> None:
    # G(z) = (1 − a)/(z − a) at z = e^{jωΔt}
    a, dt = 0.6, 0.01
    w = np.linspace(0.0, math.pi / dt, 301)
    expected = (1 - a) / (np.exp(1j * w * dt) - a)
    Gd = control.tf([1 - a], [1.0, -a], dt)
    np.testing.assert_allclose(frequency_response(Gd, w), expected, rtol=1e-13)
    np.testing.assert_allclose(frequency_response(control.ss(Gd), w), expected, rtol=1e-13)
    # the matrix form at the same points, shape (k, p, m)
    A, B, C, D = (np.asarray(x) for x in control.ssdata(control.ss(Gd)))
    r = state_space_response(A, B, C, D, np.exp(1j * w * dt))
    assert r.shape == (w.size, 1, 1)
    np.testing.assert_allclose(r[:, 0, 0], expected, rtol=1e-13)
    with pytest.raises(FrequencyError):
        frequency_response(control.tf([1.0], [1.0, -a], True), w)  # no sampling period


def test_discretized_response_is_the_c2d_system_on_the_unit_circle() -> None:
    # ZOH of a/(s + a) at period T: (1 − e^{−aT})/(z − e^{−aT}), exactly
    a, T = 5.0, 0.02
    w = np.array([0.1, 1.0, 10.0, 100.0])
    p = math.exp(-a * T)
    expected = (1 - p) / (np.exp(1j * w * T) - p)
    got = discretized_response(control.tf([a], [1.0, a]), T, "zoh", w)
    np.testing.assert_allclose(got, expected, rtol=1e-12)  # c2d's matrix exponential: 1e-12


# --------------------------------------------------------------------------- bandwidth


def test_bandwidth_of_a_first_order_low_pass_is_its_corner() -> None:
    # |T| = 1/√(1 + (ω/a)²) equals |T(0)|/√2 at ω = a exactly; the −3 dB level 10^(−3/20)
    # is reached at ω = a·√(10^(3/10) − 1) = 0.99763 a
    a = 10.0
    T = control.tf([1.0], [1 / a, 1.0])
    mag = frequency_response(T, W)
    a_3db = a * math.sqrt(10 ** 0.3 - 1)

    def response(w: np.ndarray) -> np.ndarray:
        return frequency_response(T, w)

    # Brent on log ω (xtol 1e-14 in log10 ω): rounding-level agreement
    assert bandwidth(response, W, dc=1.0, refine="brent") == pytest.approx(a, rel=1e-12)
    assert bandwidth(response, W, dc=1.0, drop_db=3, refine="brent") == pytest.approx(
        a_3db, rel=1e-12)
    # Brent on ω against the DC gain (xtol = rtol = 1e-13)
    assert system_bandwidth(T, W) == pytest.approx(a, rel=1e-12)
    assert system_bandwidth(T, W, drop_db=3) == pytest.approx(a_3db, rel=1e-12)
    # log-log interpolation: log|T| against log ω has curvature −1/4 at the corner, so the
    # chord between points h = ln(10)/200 apart is off by ≤ h²/32 = 4e-6 in log|T|, i.e.
    # 8e-6 in log ω (slope −1/2): 2e-5 relative covers it
    assert bandwidth(mag, W) == pytest.approx(a, rel=2e-5)
    # no refinement: the first grid point below, within one grid step above the corner
    assert a <= bandwidth(mag, W, refine="grid") < a * STEP


def test_bandwidth_level_and_the_missing_value() -> None:
    assert bandwidth_level(2.0) == 2.0 / math.sqrt(2.0)
    assert bandwidth_level(-2.0, drop_db=3) == 2.0 * 10 ** (-0.15)
    flat = np.ones(W.size)
    assert math.isnan(bandwidth(flat, W))
    assert bandwidth(flat, W, missing=math.inf) == math.inf
    assert system_bandwidth(control.tf([1.0], [1.0]), W) == math.inf  # never drops
    assert math.isnan(system_bandwidth(control.tf([1.0], [1.0, 0.0]), W))  # |H(0)| = inf
    with pytest.raises(FrequencyError):
        bandwidth(flat, W, refine="brent")  # Brent needs a function


def test_crossing_frequency_rising_above_a_level() -> None:
    # |s/(s + a)| = 1/2 at ω = a/√3 (ω² = (ω² + a²)/4)
    a = 3.0
    H = control.tf([1.0, 0.0], [1.0, a])
    got = crossing_frequency(lambda w: frequency_response(H, w), W, 0.5, direction="above")
    assert got == pytest.approx(a / math.sqrt(3), rel=1e-12)


# ----------------------------------------------------------------------------- margins


def test_gain_and_phase_margin_of_k_over_s_plus_one_cubed() -> None:
    # L = K/(s + 1)³ crosses the negative real axis at ω = √3 (phase −3·60°), where
    # |L| = K/8: GM = 8/K; |L| = 1 at ω_c = √(K^(2/3) − 1), PM = 180° − 3 atan ω_c
    K = 2.0
    L = K / (s + 1) ** 3
    # Brent to 1e-12 on the crossing; |L| there is stationary in ω to first order
    assert gain_margin(L, W) == pytest.approx(8 / K, rel=1e-10)
    pm, wc = phase_margin(L)
    w_c = math.sqrt(K ** (2 / 3) - 1)
    assert wc == pytest.approx(w_c, rel=1e-9)  # python-control: polynomial roots
    assert pm == pytest.approx(180 - 3 * math.degrees(math.atan(w_c)), abs=1e-7)


def test_gain_margin_is_infinite_without_a_crossing_inside_the_unit_circle() -> None:
    # K/(s(s + 1)): the phase tends to −180° from above and never crosses it
    assert gain_margin(1 / (s * (s + 1)), W) == math.inf
    # 20/(s + 1)³ crosses at −2.5, outside the unit circle: no upper gain margin
    assert gain_margin(20 / (s + 1) ** 3, W) == math.inf


def test_distance_to_minus_one_of_k_over_s_plus_one_squared() -> None:
    # L = K/(s + 1)²: with u = 1 + ω², |1 + L|² = 1 − 2K/u + (K² + 4K)/u², least at
    # u = K + 4: min |1 + L| = 2/√(K + 4) at ω = √(K + 3)
    K = 5.0
    L = K / (s + 1) ** 2
    d, w_min = min_distance_to_critical_point(L, W)
    # bounded minimization to 1e-12 in ln ω on a quadratic minimum: the value to rounding
    assert d == pytest.approx(2 / 3, rel=1e-12)
    # a quadratic minimum fixes its location only to ~√(rounding) = 1e-8: 1e-6 is safe
    assert w_min == pytest.approx(math.sqrt(8.0), rel=1e-6)
    assert stability_margin(L, W) == d


# ------------------------------------------------------------------------------ H∞ norms


@pytest.mark.parametrize("zeta", [0.05, 0.2, 0.5])
def test_hinf_norm_of_a_second_order_system(zeta: float) -> None:
    # |T| peaks at ω_n √(1 − 2ζ²) with 1/(2ζ√(1 − ζ²)) for ζ < 1/√2
    wn = 30.0
    T = _second_order(zeta, wn)
    peak = 1 / (2 * zeta * math.sqrt(1 - zeta**2))
    w_peak = wn * math.sqrt(1 - 2 * zeta**2)
    value, w_at = hinf_norm(lambda w: frequency_response(T, w))
    # grid + bounded refinement on an isolated smooth peak: ~1e-9 (the routine's claim);
    # the peak's location only to ~√1e-9 · (1/curvature), so 1e-4 relative
    assert value == pytest.approx(peak, rel=1e-9)
    assert w_at == pytest.approx(w_peak, rel=1e-4)
    A, B, C, D = (np.asarray(x) for x in control.ssdata(control.ss(T)))
    gain, omega = continuous_hinf_norm(A, B, C, D)  # ab13dd (tol 1e-10), then polished
    assert gain == pytest.approx(peak, rel=1e-9)
    assert omega == pytest.approx(w_peak, rel=1e-4)
    on_grid, w_grid = hinf_norm_on_grid(frequency_response(T, W), W)
    assert on_grid <= value * (1 + 1e-12)  # a grid never exceeds the supremum
    assert w_grid / STEP <= w_at <= w_grid * STEP


def test_hinf_norm_at_dc() -> None:
    # 1/(s + 1) is largest at ω = 0, outside every log grid: checked separately
    assert hinf_norm(lambda w: frequency_response(1 / (s + 1), w)) == (1.0, 0.0)


def test_discrete_hinf_norm_of_a_first_order_system() -> None:
    # b/(z − a) with −1 < a < 0 is largest at z = −1 (θ = π): |b|/(1 + a)
    a, b, dt = -0.5, 0.3, 0.01
    gain, omega = discrete_hinf_norm(np.array([[a]]), np.array([[b]]), np.array([[1.0]]),
                                     np.zeros((1, 1)), dt)
    assert gain == pytest.approx(b / (1 + a), rel=1e-10)
    assert omega == pytest.approx(math.pi / dt, rel=1e-6)


def test_tustin_keeps_the_hinf_norm() -> None:
    # the bilinear map takes the jω axis onto the unit circle: same norm, peak at the
    # warped frequency (2/Δt) atan(ω Δt/2)
    zeta, wn, dt = 0.1, 40.0, 0.01
    T = control.ss(_second_order(zeta, wn))
    Td = control.c2d(T, dt, method="tustin")
    gc, wc = continuous_hinf_norm(*(np.asarray(x) for x in control.ssdata(T)))
    gd, wd = discrete_hinf_norm(*(np.asarray(x) for x in control.ssdata(Td)), dt)
    assert gd == pytest.approx(gc, rel=1e-9)  # both to ab13dd's 1e-10 plus polishing
    assert wd == pytest.approx(2 / dt * math.atan(wc * dt / 2), rel=1e-4)


def _random_stable(seed: int, n: int, m: int, p: int, discrete: bool):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    radius = np.max(np.abs(np.linalg.eigvals(A)))
    A = 0.9 * A / radius if discrete else A - (np.max(np.linalg.eigvals(A).real) + 0.5) * np.eye(n)
    return A, rng.standard_normal((n, m)), rng.standard_normal((p, n)), \
        0.1 * rng.standard_normal((p, m))


@pytest.mark.parametrize("m", [1, 2, 3])
def test_ab13dd_with_grid_against_a_dense_brute_force_grid_discrete(m: int) -> None:
    A, B, C, D = _random_stable(m, 5, m, 3, discrete=True)
    gain, omega = discrete_hinf_norm(A, B, C, D, 1.0)
    theta = unit_circle_grid(400_001)
    brute = max_singular_values(A, B, C, D, theta)
    # a grid value is a gain at a frequency, so never above the supremum (rounding aside);
    # at spacing 8e-6 rad the quadratic peak is missed by < 1e-8 relative for these systems
    assert np.max(brute) <= gain * (1 + 1e-12)
    assert np.max(brute) == pytest.approx(gain, rel=1e-8)
    # the closed forms for one or two inputs are σ_max of the matrices
    G = state_space_response(A, B, C, D, np.exp(1j * theta[::4000]))
    np.testing.assert_allclose(brute[::4000], max_singular_value(G), rtol=1e-12)
    assert 0.0 <= omega <= math.pi


def test_ab13dd_with_grid_against_a_dense_brute_force_grid_continuous() -> None:
    A, B, C, D = _random_stable(7, 4, 2, 2, discrete=False)
    gain, _ = continuous_hinf_norm(A, B, C, D)
    w = np.concatenate([[0.0], np.geomspace(1e-4, 1e4, 400_001)])
    brute = max_singular_value(state_space_response(A, B, C, D, 1j * w))
    # 5e-5 relative spacing: the peak is missed by < 1e-8 relative
    assert np.max(brute) <= gain * (1 + 1e-12)
    assert np.max(brute) == pytest.approx(gain, rel=1e-8)


# ------------------------------------------------------------------------------ Nyquist


def test_nyquist_data_of_a_known_loop() -> None:
    K = 5.0
    L = K / (s + 1) ** 2
    data = nyquist_data(L, W)
    assert isinstance(data, NyquistData)
    assert all(isinstance(x, np.ndarray) for x in (data.frequency, data.response, data.distance))
    assert data.response.shape == data.distance.shape == W.shape
    expected = K / (1j * W + 1) ** 2
    np.testing.assert_allclose(data.response, expected, rtol=1e-13)
    np.testing.assert_allclose(data.distance, np.abs(1 + expected), rtol=1e-13)
    assert data.min_distance == pytest.approx(2 / 3, rel=1e-12)  # as above
    assert data.w_min_distance == pytest.approx(math.sqrt(8.0), rel=1e-6)
    assert data.min_distance == stability_margin(L, W)
    assert abs(1 + data.point_min_distance) == pytest.approx(data.min_distance, rel=1e-12)
    assert data.encirclements == 0  # stable loop, stable closed loop


def _unstable_count(sys) -> int:
    return int(np.sum(np.real(control.poles(sys)) > 0))


@pytest.mark.parametrize(("L", "expected"), [
    (2 / (s + 1) ** 3, 0),            # stable closed loop (GM 4)
    (10 / (s + 1) ** 3, 2),           # K > 8: two closed-loop poles in the RHP
    (2 / (s - 1), -1),                # unstable open loop, stabilized: one anticlockwise
    (0.5 / (s - 1), 0),               # unstable open loop, not stabilized
    (1 / (s * (s + 1)), 0),           # integrator: the small arc indents the origin
    (4 * (s + 0.5) / s**2, 0),        # double integrator with a lead: stable
    (4 / (s**2 * (s + 1)), 2),        # double integrator alone: two unstable poles
])
def test_encirclements_follow_the_nyquist_criterion(L, expected: int) -> None:
    # N (clockwise) = Z − P: unstable closed-loop poles minus unstable open-loop poles
    data = nyquist_data(L, W)
    assert data.encirclements == expected
    assert expected == _unstable_count(control.feedback(L, 1)) - _unstable_count(L)


def test_nyquist_data_rejects_discrete_loops_and_bad_grids() -> None:
    with pytest.raises(FrequencyError):
        nyquist_data(control.tf([1.0], [1.0, -0.5], 0.1), W)
    with pytest.raises(FrequencyError):
        nyquist_data(1 / (s + 1), W[::-1])


def test_winding_number_of_circles() -> None:
    t = np.linspace(0, 2 * math.pi, 400, endpoint=False)
    circle = 2 * np.exp(1j * t)  # anticlockwise around 0 and −1
    assert winding_number(circle, 0.0) == -1
    assert winding_number(circle[::-1], -1.0) == 1
    assert winding_number(circle + 5, -1.0) == 0
    assert winding_number(circle[::50], 0.0) == -1  # 8 points: steps of π/4 are fine …
    with pytest.raises(FrequencyError):
        winding_number(circle[::134], 0.0)  # … 3 points, steps of 2π/3, are too coarse
    with pytest.raises(FrequencyError):
        winding_number(circle, 2.0)  # through the point


def test_the_seed_002_loops_nyquist_data_carries_table_2s_stability_margin() -> None:
    # the data Fig. 4 will plot: the same evaluation and refinement as loop_metrics
    from twodof.design.cnf_design import design_cnf
    from twodof.studies.qube.loop_margins import FREQUENCY_GRID, cnf_loop, loop_metrics, nyquist

    L = cnf_loop(design_cnf(), 0.0)
    data = nyquist(L)
    assert data.frequency is FREQUENCY_GRID
    assert data.min_distance == loop_metrics(L)["stability_margin"]
    assert data.encirclements == 0  # the CNF loop is stable
