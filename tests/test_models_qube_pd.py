"""Tier 1, pure numerics: QUBE plant, PD law, saturation and quantization."""

from __future__ import annotations

import math

import numpy as np
import pytest

from model_calls import sample
from twodof.models.pd import PDController, PDGains
from twodof.models.qube import QubeParameters, QubeServo2
from twodof.models.saturation import check_limits, counts_resolution, quantize, saturate


def test_table1_derived_constants() -> None:
    p = QubeParameters()
    # eq. (21)-(22) by hand: J_d = 0.5 * 0.053 * 0.0248^2
    assert p.J_d == pytest.approx(0.5 * 0.053 * 0.0248**2, rel=1e-15)
    assert p.J_eq == pytest.approx(4.0e-6 + 0.6e-6 + 1.629856e-5, rel=1e-6)
    # the observer input gain of eq. (31) is k_t/(J_eq R_m); printed 239.2509 (4 decimals)
    assert p.gain == pytest.approx(239.2509, abs=5e-5)


def _closed_form(a: float, b: float, u: float, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Step response of theta'' = -a theta' + b u from rest."""
    theta = b * u * (t / a - (1.0 - np.exp(-a * t)) / a**2)
    omega = b * u * (1.0 - np.exp(-a * t)) / a
    return theta, omega


def test_qube_plant_matches_closed_form_zoh_response() -> None:
    plant = QubeServo2()
    a, b, h = plant.params.pole, plant.params.gain, 0.002
    t = h * np.arange(1, 251)
    thetas, omegas = [], []
    for _ in t:
        plant.step(3.0, h)
        thetas.append(plant.theta)
        omegas.append(plant.omega)
    theta, omega = _closed_form(a, b, 3.0, t)
    # exact ZOH: only rounding separates the recursion from the closed form over 250 steps
    np.testing.assert_allclose(thetas, theta, rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(omegas, omega, rtol=1e-11, atol=1e-12)


def test_qube_state_round_trip() -> None:
    plant = QubeServo2()
    plant.step(5.0, 0.01)
    saved = plant.get_state()
    plant.step(-5.0, 0.01)
    plant.set_state(saved)
    assert plant.get_state() == saved


def test_qube_rejects_bad_parameters() -> None:
    with pytest.raises(ValueError, match="m_d"):
        QubeParameters(m_d=float("nan"))
    with pytest.raises(ValueError, match="R_m"):
        QubeParameters(R_m=-1.0)


def test_pd_tustin_derivative_filter_closed_form() -> None:
    # e = -m with m a unit step at k = 1: v_k = beta alpha^(k-1) * (-1) for k >= 1
    g = PDGains(Kp=0.0, Kd=1.0, omega_f=100.0)
    pd = PDController(g)
    T = 0.002
    alpha, beta = (2 - 100 * T) / (2 + 100 * T), 2 * 100 / (2 + 100 * T)
    assert sample(pd, 0.0, 0.0, T) == 0.0
    out = [sample(pd, 0.0, 1.0, T) for _ in range(20)]
    expected = [-beta * alpha**k for k in range(20)]
    np.testing.assert_allclose(out, expected, rtol=1e-14)  # same recursion, rounding only


def test_pd_tustin_matches_continuous_filter_at_low_frequency() -> None:
    # a slow ramp m = w t: the filtered derivative settles to w exactly (DC zero of D(s))
    pd = PDController(PDGains(Kp=0.0, Kd=1.0, omega_f=100.0))
    T, w = 0.002, 0.7
    v = [sample(pd, 0.0, w * k * T, T) for k in range(2000)]
    assert -v[-1] == pytest.approx(w, rel=1e-12)  # a ramp is reproduced exactly by Tustin


def test_pd_proportional_part_and_set_point_weights() -> None:
    pd = PDController(PDGains(Kp=6.1, Kd=0.25, omega_f=100.0))
    # first sample after a 2 rad step with c = 0: no derivative kick, u = Kp r
    assert sample(pd, 2.0, 0.0, 0.002) == pytest.approx(12.2, rel=1e-15)
    kick = PDController(PDGains(Kp=6.1, Kd=0.25, omega_f=100.0, c=1.0))
    sample(kick, 0.0, 0.0, 0.002)
    # with c = 1 a step in r does kick: Kd * beta * 2
    beta = 200 / (2 + 0.2)
    assert sample(kick, 2.0, 0.0, 0.002) == pytest.approx(12.2 + 0.25 * beta * 2, rel=1e-14)


def test_pd_rejects_bad_gains() -> None:
    with pytest.raises(ValueError, match="omega_f"):
        PDGains(1.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="Kd"):
        PDGains(1.0, float("inf"), 10.0)


def test_saturation_and_limits() -> None:
    assert saturate(20.0, -15.0, 15.0) == 15.0
    assert saturate(-20.0, -15.0, 15.0) == -15.0
    assert saturate(3.0, -15.0, 15.0) == 3.0
    assert math.isnan(saturate(float("nan"), -1.0, 1.0))
    check_limits(-math.inf, math.inf)
    with pytest.raises(ValueError, match="inverted"):
        check_limits(1.0, -1.0, "v_m")


def test_quantization() -> None:
    q = counts_resolution(2048)
    assert q == 2 * math.pi / 2048
    for x in (0.0, 1e-5, 0.5 * q * 0.999, 2.0, -2.0, 123.456):
        y = quantize(x, q)
        assert abs(y - x) <= q / 2 + 1e-15
        assert y / q == pytest.approx(round(y / q), abs=1e-9)  # an integer count
    assert quantize(1.2345, 0.0) == 1.2345
    assert counts_resolution(0) == 0.0
    with pytest.raises(ValueError):
        counts_resolution(-1)
