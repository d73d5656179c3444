"""Seed 000 (Chen & Tsai): the scenarios of Figs. 11, 12, 14, 15 show what the paper claims."""

from __future__ import annotations

import math

import numpy as np
import pytest

from twodof.fmu.slaves.twodof_switching2dof_controller import Switching2DOFController
from twodof.studies.belt.hinf_design import design_belt
from twodof.studies.catalog import apply_design

SPEED_QUANTUM = 2 * math.pi / 2**20 / 1e-4  # rad/s: one encoder count per 10 kHz sample
TDOF = ("double_loop", "reference_feedforward", "dynamic_switching")




def test_controller_fmu_defaults_are_the_corrected_design() -> None:
    starts = {p.name: p.start for p in Switching2DOFController.parameters}
    design = apply_design("belt_2dof", {})
    for name, value in design.items():
        assert starts[name] == pytest.approx(value, rel=1e-15, abs=0), name


@pytest.mark.fmu
def test_fig11_cosimulated_gains_agree_with_the_computed_T(scenario_run) -> None:
    result, _ = scenario_run("belt_fig11")
    m = result.metric_values
    for case in result.frames:
        for i in range(1, 6):
            gain = m[f"{case}.gain[{i}]"]
            # the sampled-data loop is what the FMUs run: the least-squares fit over two
            # whole periods recovers it to 2e-4 (the remaining error is the weakly excited
            # closed-loop pole at -B/J = -0.26 rad/s, still decaying after 1 s)
            assert gain == pytest.approx(m[f"{case}.gain_sampled[{i}]"], rel=2e-4), (case, i)
            # continuous time: the 10 kHz loop (Tustin K, C, psi; ZOH plant) lies within
            # 1 % of it up to 300 rad/s (phase lag of half a sample, 0.9 deg at 300 rad/s)
            assert gain == pytest.approx(m[f"{case}.gain_computed[{i}]"], rel=1e-2), (case, i)
    assert {f.name for f in result.files} >= {"frequency_response.csv",
                                              "belt_fig11_frequency.png", "table.md"}


@pytest.mark.fmu
def test_fig11_design_figures_beside_the_paper(scenario_run) -> None:
    m = scenario_run("belt_fig11")[0].metric_values
    ds = "dynamic_switching"
    assert m[f"{ds}.gamma_opt"] <= 2.44
    # reproduced at the printed precision by the corrected design
    assert round(m[f"{ds}.bandwidth_tdof"], 2) == m[f"{ds}.bandwidth_tdof.paper"] == 142.04
    assert round(m[f"{ds}.hinf_Wu_Omega_K"], 2) == m[f"{ds}.hinf_Wu_Omega_K.paper"]
    assert round(m[f"{ds}.hinf_Wu_Omega_CK"], 2) == m[f"{ds}.hinf_Wu_Omega_CK.paper"]
    assert m[f"{ds}.hinf_Wu_Omega_DS"] < 1  # robustly stable, no printed value
    # not reproduced: SDOF bandwidth 34.51 (computed 37.02, README), omega_R 155.8 (our
    # belts are models, the paper's were measured; with epsilon = 0.1 the tight belt gives
    # 187.8 and the loose one 111.1 rad/s)
    assert m["sdof.bandwidth_sdof"] == pytest.approx(37.0225, rel=1e-4)
    assert m["dynamic_switching_tight.omega_R"] == pytest.approx(187.82, rel=1e-3)
    assert m["dynamic_switching_loose.omega_R"] == pytest.approx(111.09, rel=1e-3)
    assert m[f"{ds}.omega_R"] == "inf"  # P = Pn: P_K = Pn at every frequency
    # the printed K and C reproduce none of the figures
    assert m["printed_dynamic_switching.bandwidth_tdof"] == pytest.approx(86.28, rel=1e-3)
    assert m["printed_dynamic_switching.hinf_Wu_Omega_CK"] == pytest.approx(0.5972, rel=1e-3)
    for case in ("sdof", ds, "dynamic_switching_tight", "dynamic_switching_loose"):
        assert m[f"{case}.max_pole_real"] < 0  # every closed loop is stable


@pytest.mark.fmu
def test_fig12_tdof_tracks_the_s_curve_far_better_than_sdof(scenario_run) -> None:
    result, _ = scenario_run("belt_fig12")
    m = result.metric_values
    for case in TDOF:
        # the paper: TDOF tracking error within 0.2 % of 1000 rpm (0.21 rad/s); ours
        # stays within 0.25 rad/s including the encoder's 0.06 rad/s speed quantum
        assert m[f"{case}.peak_error"] < 0.25
        assert m[f"{case}.peak_error"] < m["sdof.peak_error"] / 10
    for frame in result.frames.values():
        # the s-curve never saturates the drive (Section V.C)
        np.testing.assert_array_equal(frame["plant.i_applied"], frame["controller.u"])
        assert abs(frame["plant.omega"].iloc[-1] - 1000 * math.pi / 30) < 3 * SPEED_QUANTUM
    # the 1 kHz variant still tracks, but worse: Tustin at 1 kHz moves K's pole and zero.
    # Compared on the exact speed: the measured one carries the encoder's speed quantum,
    # 2 pi / 2^20 / h, ten times coarser at 10 kHz than at 1 kHz
    def exact_peak(case: str) -> float:
        frame = result.frames[case]
        return float((frame["r"] - frame["plant.omega_exact"]).abs().max())

    assert exact_peak("dynamic_switching_1khz") > 1.1 * exact_peak("dynamic_switching")
    assert exact_peak("dynamic_switching_5khz") < 1.01 * exact_peak("dynamic_switching")


@pytest.mark.fmu
def test_fig14_switching_peak_lies_between_double_loop_and_feedforward(scenario_run) -> None:
    result, _ = scenario_run("belt_fig14")
    peak = {c: result.metric_values[f"{c}.max_abs_error"] for c in result.frames}
    assert peak["double_loop"] < peak["dynamic_switching"] < peak["reference_feedforward"]
    # SDOF and reference feedforward share S = 1/(1 + PK): the same disturbance response.
    # The s-curve transients have died out by t = 5 s, so after it the two runs differ only
    # by encoder quantization, at most one count per sample in speed (the 1e-6 covers the
    # rounding of count differences of angles near 500 rad)
    frames = result.frames
    after = frames["sdof"]["time"] >= 5.0
    diff = (frames["sdof"]["plant.omega"] - frames["reference_feedforward"]["plant.omega"])
    assert np.abs(diff[after]).max() <= SPEED_QUANTUM * (1 + 1e-6)
    assert abs(peak["sdof"] - peak["reference_feedforward"]) <= SPEED_QUANTUM * (1 + 1e-6)


@pytest.mark.fmu
def test_fig15_higher_switching_frequency_rejects_the_load_better(scenario_run) -> None:
    m = scenario_run("belt_fig15")[0].metric_values
    peaks = [m[f"psi_{w}.max_abs_error"] for w in (10, 32, 100, 300)]
    assert peaks == sorted(peaks, reverse=True)
    assert peaks[0] > 2 * peaks[-1]


def test_design_registry_gives_the_printed_k_and_c() -> None:
    values = apply_design("belt_2dof", {"parameter_set": "printed"})
    assert (values["C_P"], values["C_I"]) == (0.45, 18.25)
    printed = design_belt("printed")
    assert values["K.num[2]"] == pytest.approx(printed.K_num[0], rel=1e-15)
    assert values["K.num[1]"] == 0.0  # third order, left-padded to the FMU's five entries
