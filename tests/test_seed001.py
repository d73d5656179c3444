"""Seed 001 (She, Xin & Ohyama): the arm scenarios show what the issue and the paper claim."""

from __future__ import annotations

import pytest

from twodof.fmu.slaves.twodof_preview_controller import PreviewController
from twodof.models.arm import encoder_resolution
from twodof.studies.arm import k2_comparison
from twodof.studies.arm import preview_design as pv
from twodof.studies.arm.designs import arm_preview
from twodof.studies.arm.k2_synthesis import synthesized_k2

COUNT_X4 = encoder_resolution(16, 64.8, 4)  # 1.515 mrad


def test_controller_fmu_defaults_are_the_computed_design() -> None:
    starts = {p.name: p.start for p in PreviewController.parameters}
    # the start values are the design's digits; recomputing it on another numpy/LAPACK
    # build moves its least-squares solve by rounding, relative to the largest coefficient
    # (4e-14 on ff.num[3] = 0.0069 beside ff.num[4] = 297, OpenBLAS 0.3.31): 1e-13 of the
    # largest tells that from a changed design, which moves the coefficients by 1e-4 or more
    design = arm_preview()
    scale = max(abs(v) for v in design.values())
    for name, value in design.items():
        assert starts[name] == pytest.approx(value, rel=1e-12, abs=1e-13 * scale), name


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
    for case in ("nominal_synthesized", "heaviest_synthesized"):
        # the synthesized K2 also removes the error; at the heaviest load its slowest pole
        # (radius 0.968) leaves 3.6e-5 rad at 2 s, below 1e-8 rad after 5 s
        frame = result.frames[case]
        late = frame["time"] >= 5.0
        assert (frame["r"] - frame["plant.y"])[late].abs().max() < 1e-8, case
        assert m[f"{case}.status"] == "completed"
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
    for case in ("nominal", "heaviest", "nominal_synthesized", "heaviest_synthesized"):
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


def test_the_design_option_puts_the_synthesized_k2_into_the_fmu() -> None:
    values = arm_preview(K2="synthesized")
    K2 = synthesized_k2()
    assert values["K2.A"] == K2.A and values["K2.C"] == K2.C
    assert [values[f"K2.D[{i}]"] for i in range(1, 6)] == list(K2.D)
    assert values["K2.A"] != arm_preview()["K2.A"]
    with pytest.raises(ValueError, match="printed K1 belongs to the printed K2"):
        arm_preview(parameter_set="printed", K2="synthesized")
    with pytest.raises(ValueError, match="K2 must be 'printed' or 'synthesized'"):
        arm_preview(K2="optimal")


@pytest.fixture(scope="module")
def k2_figures() -> dict[str, k2_comparison.K2Figures]:
    return k2_comparison.compare_k2()


@pytest.mark.fmu
def test_arm_k2_co_simulation_equals_the_linear_loop_of_the_design_chain(scenario_run,
                                                                         k2_figures) -> None:
    # the FMU loop (exact encoder, amplifier unlimited) and the pure-numpy loop of
    # design/k2_comparison.py are the same linear system: the transient figures agree to
    # rounding (1e-9 relative), the residual error (~1e-9 rad nominal) to 1e-11 rad
    m = scenario_run("arm_k2")[0].metric_values
    for name in ("printed", "synthesized"):
        for plant, suffix in (("nominal", ""), ("heaviest", "_heaviest")):
            loop, case = k2_figures[name].loops[plant], f"{name}{suffix}"
            assert m[f"{case}.overall_max_abs_error"] == pytest.approx(loop.transient_error,
                                                                       rel=1e-9)
            assert m[f"{case}.overall_peak_effort"] == pytest.approx(loop.peak_voltage,
                                                                     rel=1e-9)
            assert m[f"{case}.max_abs_error"] == pytest.approx(loop.residual_error, rel=1e-6,
                                                               abs=1e-11)


def test_the_synthesized_k2_trades_transient_speed_for_robustness(k2_figures) -> None:
    printed, synthesized = k2_figures["printed"], k2_figures["synthesized"]
    # H∞ figures: eq. (5) 2.121 -> 1.252; condition (4) 1.565 -> 1.250 (still > 1); the
    # scaled small-gain test 1.143 -> 0.936, a proof of robust stability for time-varying
    # α, β that the printed K2 lacks
    assert synthesized.full.gamma < 0.6 * printed.full.gamma
    assert 1.0 < synthesized.robust.gamma < printed.robust.gamma
    assert synthesized.scaled.gamma < 1.0 < printed.scaled.gamma
    # frozen parameters: both stabilize the whole box (worst radius 0.9466 and 0.9679)
    assert printed.radius_box < 1 and synthesized.radius_box < 1
    assert synthesized.worst_plant == (pv.ALPHA_BOX[1], pv.BETA_BOX[0])
    # the price: a larger transient error (nominal 0.0198 -> 0.0261 rad, heaviest
    # 0.0485 -> 0.0788 rad) and a larger J_min (2.397 -> 5.576), with a lower first-sample
    # voltage (23.2 -> 20.9 V)
    for plant in ("nominal", "heaviest"):
        assert synthesized.loops[plant].transient_error > printed.loops[plant].transient_error
        assert synthesized.loops[plant].peak_voltage < printed.loops[plant].peak_voltage
    assert synthesized.J_min[4, 4] > 2 * printed.J_min[4, 4]
    assert synthesized.J_min[4, 0] < printed.J_min[4, 0]
    # Theorem 2 runs unchanged on the new local loop: M = D_2K = 1 − A_K λ
    assert synthesized.K1.den == pytest.approx([1.0, -synthesized.K2.A], rel=1e-12)
    assert synthesized.D_G[0] == 1.0
