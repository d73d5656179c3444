"""Tier 1: tracking-error window and sine-fit frequency response against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from twodof.results.metrics import sine_gains, tracking_metrics


def test_tracking_metrics_use_only_the_window_after_start() -> None:
    t = np.linspace(0.0, 2.0, 2001)
    r = np.ones_like(t)
    y = np.where(t < 1.0, -5.0, 1.0 - 0.5 * np.exp(-(t - 1.0) / 0.1))  # big error before 1 s
    u = np.where(t < 1.0, 9.0, 2.0)
    m = tracking_metrics(t, y, r, u, start=1.0)
    e = 0.5 * np.exp(-(t[t >= 1.0] - 1.0) / 0.1)
    assert m["max_abs_error"] == pytest.approx(0.5, rel=1e-12)
    assert m["peak_error"] == pytest.approx(0.5, rel=1e-12)
    assert m["rms_error"] == pytest.approx(math.sqrt(np.mean(e**2)), rel=1e-12)
    # integral of 0.5 exp(-t/0.1) over [0, 1] = 0.05 (1 - e^-10); trapezoid error ~1e-7
    assert m["iae"] == pytest.approx(0.05 * (1 - math.exp(-10)), rel=1e-5)
    assert m["peak_effort"] == 2.0
    assert m["final_error"] == pytest.approx(0.5 * math.exp(-10), rel=1e-9)


def test_tracking_metrics_signed_peak_and_errors() -> None:
    t = np.arange(5.0)
    m = tracking_metrics(t, np.array([0.0, 0.0, 3.0, 0.0, 0.0]), np.zeros(5), np.zeros(5))
    assert m["peak_error"] == -3.0 and m["max_abs_error"] == 3.0
    with pytest.raises(ValueError, match="start"):
        tracking_metrics(t, t, t, t, start=10.0)
    with pytest.raises(ValueError, match="NaN"):
        tracking_metrics(t, np.array([0, 1, np.nan, 0, 0.0]), t, t)


def test_sine_gains_recover_gain_and_phase_of_each_component() -> None:
    w = np.array([10.0, 30.0, 120.0])
    t = np.arange(0.0, 2 * np.pi / 10.0 * 3, 1e-4)  # three periods of the lowest frequency
    amplitude = np.array([1.0, 0.5, 0.2])
    gain = np.array([0.9, 2.0, 0.3])
    phase = np.array([-0.4, 1.0, -2.5])
    r = 0.7 + (amplitude * np.sin(np.outer(t, w))).sum(axis=1)
    y = -1.0 + (gain * amplitude * np.sin(np.outer(t, w) + phase)).sum(axis=1)
    g, p = sine_gains(t, y, r, w)
    # noise-free sinusoids: least squares recovers them to rounding (offsets included)
    np.testing.assert_allclose(g, gain, rtol=1e-9)
    np.testing.assert_allclose(p, phase, atol=1e-9)


def test_sine_gains_reject_bad_frequencies() -> None:
    t = np.linspace(0, 1, 100)
    with pytest.raises(ValueError, match="> 0"):
        sine_gains(t, t, t, [0.0])
    with pytest.raises(ValueError, match="distinct"):
        sine_gains(t, t, t, [5.0, 5.0])


@pytest.mark.parametrize("block", [2, 5, 777, 1 << 20])
@pytest.mark.parametrize("start", [0.0, 0.3337, 1.999])
def test_tracking_metrics_in_blocks_equal_the_whole_array_version(block: int,
                                                                  start: float) -> None:
    from twodof.results.metrics import tracking_metrics_in_blocks

    t = np.linspace(0.0, 2.0, 2001)
    r = np.sin(3.0 * t)
    y = np.sin(3.0 * t - 0.05) + 0.01 * np.cos(40.0 * t)
    u = 4.0 * (r - y) + np.where(t > 1.0, 0.5, 0.0)
    whole = tracking_metrics(t, y, r, u, start=start)
    blocks = tracking_metrics_in_blocks(t, y, r, u, start=start, block=block)
    assert blocks.keys() == whole.keys()
    for name, value in whole.items():
        if name in ("rms_error", "iae"):  # sums of blocks: rounding only
            assert blocks[name] == pytest.approx(value, rel=1e-13, abs=1e-300), name
        else:
            assert blocks[name] == value, name


def test_tracking_metrics_in_blocks_refuse_a_window_after_the_end() -> None:
    from twodof.results.metrics import tracking_metrics_in_blocks

    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(ValueError, match="not after the last sample"):
        tracking_metrics_in_blocks(t, t, t, t, start=2.0)
    with pytest.raises(ValueError, match="fewer than 2 samples"):
        tracking_metrics_in_blocks(t, t, t, t, start=1.0, block=3)
