"""Seed 001 (She, Xin & Ohyama): the arm scenarios show what the issue and the paper claim."""

from __future__ import annotations

import pytest

from twodof.design.registry import arm_preview
from twodof.fmu.slaves.twodof_preview_controller import PreviewController
from twodof.models.arm import encoder_resolution

COUNT_X4 = encoder_resolution(16, 64.8, 4)  # 1.515 mrad


def test_controller_fmu_defaults_are_the_computed_design() -> None:
    starts = {p.name: p.start for p in PreviewController.parameters}
    for name, value in arm_preview().items():
        assert starts[name] == pytest.approx(value, rel=1e-15, abs=0), name


@pytest.mark.fmu
def test_fig5_linear_loop_tracks_and_the_5v_cold_start_diverges(scenario_run) -> None:
    result, _ = scenario_run("arm_fig5")
    m = result.metric_values
    for case in ("nominal", "heaviest"):
        frame = result.frames[case]
        late = frame["time"] >= 5.0
        error = (frame["r"] - frame["plant.y"])[late].abs().max()
        # the internal model removes the error at the sampling points: what is left after
        # 5 s is the decaying transient of the slowest closed-loop pole (radius 0.92-0.95),
        # far below 1e-9 rad
        assert error < 1e-9, (case, error)
        assert m[f"{case}.status"] == "completed"
        # both sines start at t = 0: the preview feedforward asks for about 23 V
        assert 20.0 < m[f"{case}.overall_peak_effort"] < 26.0
    for case in ("nominal_5V", "heaviest_5V"):
        # under +-5 V the same start winds the loop up; reported as diverged, not a crash
        assert m[f"{case}.status"] == "diverged"
        assert m[f"{case}.diverged_at"] < 1.0
        assert "exceeds 1000" in m[f"{case}.divergence"]


@pytest.mark.fmu
def test_fadein_stays_inside_5v_and_tracks_with_the_x4_encoder(scenario_run) -> None:
    result, _ = scenario_run("arm_fadein")
    m = result.metric_values
    for case, frame in result.frames.items():
        assert m[f"{case}.status"] == "completed"
        assert frame["controller.u"].abs().max() <= 5.0  # the amplifier never saturates
        assert (frame["plant.u_applied"] == frame["controller.u"]).all()
    for case in ("nominal", "heaviest"):
        # after 2 s the error at the sampling points is within 3 encoder counts: the x4
        # count (1.5 mrad) times K2's gain on y (613 V/rad) is a 0.93 V step in u, so the
        # loop hunts by a count or two around the reference
        assert m[f"{case}.max_abs_error"] < 3 * COUNT_X4
    # the dead zone costs accuracy but the loop still tracks
    for case in ("nominal", "heaviest"):
        assert m[f"{case}_dead_zone.max_abs_error"] > m[f"{case}.max_abs_error"]
        assert m[f"{case}_dead_zone.max_abs_error"] < 0.05


@pytest.mark.fmu
def test_preview_buys_a_smaller_transient_error_and_voltage(scenario_run) -> None:
    m = scenario_run("arm_no_preview")[0].metric_values
    for suffix in ("", "_heaviest"):
        q4, q0 = f"preview_q4{suffix}", f"no_preview_q0{suffix}"
        assert m[f"{q4}.overall_max_abs_error"] < m[f"{q0}.overall_max_abs_error"] / 2.5
        assert m[f"{q4}.overall_peak_effort"] < m[f"{q0}.overall_peak_effort"] / 2
        assert m[f"{q4}.max_abs_error"] < 1e-8 and m[f"{q0}.max_abs_error"] < 1e-7
