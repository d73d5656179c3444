"""Seed 002 reproduced: the Fig. 3, Fig. 5 and Table II scenarios and what they must show."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from twodof.scenario.runner import ScenarioResult

pytestmark = pytest.mark.fmu

ROOT = Path(__file__).resolve().parent.parent
Q = 2 * np.pi / 2048
SEED002 = ("qube_pd_step", "qube_fig3", "qube_fig5", "qube_table2", "qube_fig6_7")


@pytest.fixture(scope="module")
def results(scenario_run) -> dict[str, tuple]:
    return {name: scenario_run(name) for name in SEED002}


def _result(results: dict, name: str) -> ScenarioResult:
    return results[name][0]


@pytest.mark.parametrize("name", SEED002)
def test_outputs_are_whole_encoder_counts_and_voltage_stays_within_15_v(results, name) -> None:
    for frame in _result(results, name).frames.values():
        counts = frame["plant.theta"].to_numpy() / Q
        np.testing.assert_allclose(counts, np.round(counts), rtol=0, atol=1e-9)
        assert np.max(np.abs(frame["plant.v_applied"])) <= 15.0


def test_fig3_cnf_settles_faster_than_both_pds(results) -> None:
    m = _result(results, "qube_fig3").metric_values
    for rate in ("", "_1khz"):
        assert m[f"cnf{rate}.settling_time"] < m[f"pd{rate}.settling_time"]
        assert m[f"cnf{rate}.settling_time"] < m[f"pd_retuned{rate}.settling_time"]
        # the lightly damped linear law overshoots and settles far later (Sec. III.C)
        assert m[f"linear{rate}.overshoot"] > 0.2
        assert m[f"linear{rate}.settling_time"] > 3 * m[f"cnf{rate}.settling_time"]


def test_fig3_cnf_and_linear_coincide_until_the_error_gets_small(results) -> None:
    frames = _result(results, "qube_fig3").frames
    cnf, linear = frames["cnf"], frames["linear"]
    error = np.abs(cnf["r"] - cnf["plant.theta"]).to_numpy()
    gap = np.abs(cnf["plant.theta"] - linear["plant.theta"]).to_numpy()
    first_half = error > 1.0  # more than half of the 2 rad step still to go
    # rho = -beta exp(-alpha |e| / |step|) is below beta e^-4 there: at most one count apart
    assert gap[first_half].max() <= Q * (1 + 1e-9)
    # near the target the nonlinear part acts: the responses separate by many counts
    assert gap.max() > 100 * Q
    u_n = cnf["controller.u_n"].to_numpy()
    # [V]: a few percent of the 15 V range while |e| > 1 rad (measured 0.55 V at most)
    assert np.max(np.abs(u_n[1:][first_half[:-1]])) < 1.0
    assert np.max(np.abs(u_n)) > 3.0  # the notch of Fig. 3


def test_fig5_heavier_disc_favours_the_pd(results) -> None:
    m = _result(results, "qube_fig5").metric_values
    # paper: "the system using PD-controller seems to be better when the load increases"
    assert m["pd_heavy.settling_time"] < m["cnf_heavy.settling_time"]
    assert m["cnf_nominal.settling_time"] < m["pd_nominal.settling_time"]


def test_figs6_7_beta_023_needs_the_alpha0_1_reading_and_the_pd_is_not_20_percent_slower(
        results) -> None:
    m = _result(results, "qube_fig6_7").metric_values
    ts = {case: m[f"{case}.settling_time"] for case in
          ("cnf_beta023", "cnf_beta023_alpha0_1", "pd", "pd_retuned")}
    # beta = 0.23 with eq. (11)'s alpha0 = 1/|r − y| creeps in: 149.7 ms, far from the
    # printed 56.8 ms; read as alpha0 = 1 rad⁻¹ it settles in 53.2 ms (6 % below 56.8),
    # with 1.5 % overshoot — the "small overshoot" Sec. III.D reselects beta against
    assert ts["cnf_beta023"] > 0.14
    assert ts["cnf_beta023_alpha0_1"] == pytest.approx(0.0568, rel=0.10)
    assert 0.0 < m["cnf_beta023_alpha0_1.overshoot"] < 0.02
    # "the settling time is still about 20 % slower": not reproduced — the retuned PD
    # takes 107.7 ms, twice the CNF's 53.2 ms (the printed 71.1/56.8 is 1.25)
    assert ts["pd_retuned"] / ts["cnf_beta023_alpha0_1"] > 1.9
    assert ts["pd_retuned"] < ts["pd"]  # Fig. 7's retuned PD does improve on Fig. 6's


def test_table2_reproduces_the_cnf_margins_and_reports_the_paper_beside(results) -> None:
    result, directory = results["qube_table2"]
    m = json.loads((directory / "metrics.json").read_text())
    units = m.pop("units")
    assert m == pytest.approx(json.loads(json.dumps(result.metric_values)))
    assert units["metrics"]["cnf.phase_margin_deg_initial"] == "deg"
    # printed precision of Table II: PM to 0.1 deg, Sm to 0.01, BW to 0.1 rad/s
    for suffix in ("initial", "final"):
        assert m[f"cnf.gain_margin_{suffix}"] == "inf" == m[f"cnf.gain_margin_{suffix}.paper"]
        assert round(m[f"cnf.phase_margin_deg_{suffix}"], 1) == \
            m[f"cnf.phase_margin_deg_{suffix}.paper"]
        assert round(m[f"cnf.stability_margin_{suffix}"], 2) == \
            m[f"cnf.stability_margin_{suffix}.paper"]
        assert round(m[f"cnf.bandwidth_filtered_{suffix}"], 1) == \
            m[f"cnf.bandwidth_filtered_{suffix}.paper"]
    assert round(m["pd.bandwidth_r_to_y"], 1) == m["pd.bandwidth_r_to_y.paper"]
    # not reproduced (README): PD phase and stability margins, the retuned PD bandwidth,
    # and the PD settling times; the CNF settling time is within 6 % of the printed 56.8 ms
    assert abs(m["pd.phase_margin_deg"] - 66.5) > 10
    assert abs(m["cnf.settling_time"] / 0.0568 - 1) < 0.06
    table = (directory / "table.md").read_text()
    assert "| cnf | phase_margin_deg_initial | 38.9698 | 39 |" in table
    assert table.count("\n| ") == 1 + 10 + 6 + 6  # header, then one row per figure


# -- the errata of docs/studies/qube.md, checked on the monolithic loop (same models/ code) --
# The loops are the claims' own computations (twodof.studies.qube.claims), asserted here as well
# with the bounds this file always had.

def test_a_zoh_observer_more_than_doubles_the_settling_time_at_500_hz() -> None:
    from twodof.studies.qube.claims import _held_theta

    v = _held_theta(_no_runs)
    assert v["held"] > 2 * v["ramp"]  # measured 145.7 ms vs 59.9 ms


def test_eq31_as_printed_applies_the_feedforward_twice() -> None:
    from twodof.studies.qube.claims import _eq31_printed

    # printed: -K[(x_hat) - x_d] + Gf Rs r = -K x_hat + (K Rd + Rs) r_f, and K Rd = Rs here
    v = _eq31_printed(_no_runs)
    assert v["k_rd"] == pytest.approx(v["rs"], rel=1e-12)
    assert v["final"] == pytest.approx(2.0, abs=1e-3)  # y -> 2 a_r (slow final mode)


def test_recalibrated_rs_with_x_d_leaves_an_offset() -> None:
    from twodof.studies.qube.claims import _recalibrated_rs

    v = _recalibrated_rs(_no_runs)
    # the simulated y/2 against the final-value formula (1.0316), both as offsets in %
    assert 1 + v["offset"] / 100 == pytest.approx(1 + v["expected"] / 100, rel=1e-3)
    assert v["offset"] / 100 > 0.03  # a 3 % offset instead of the bias it should remove


def _no_runs(name: str) -> ScenarioResult:
    raise AssertionError(f"these errata read no scenario, asked for {name!r}")


def test_fig4_nyquist_curves_stay_outside_the_margin_circle_and_match_table2(results) -> None:
    result, directory = results["qube_table2"]
    m = result.metric_values
    curves = {(case, label): data for case, loops in result.analyses.items()
              for label, data in loops.items()}
    assert set(curves) == {("cnf", "ρ = 0"), ("cnf", "ρ = −β"), ("pd", "PD"),
                           ("pd_retuned", "PD")}
    for (case, label), data in curves.items():
        metric = "stability_margin" + {"ρ = 0": "_initial", "ρ = −β": "_final"}.get(label, "")
        # the curve's distance to −1 is Table II's stability margin (the same loop)
        assert data.min_distance == pytest.approx(m[f"{case}.{metric}"], rel=1e-6)
        # "the maximum sensitivities of all control systems are less than 2"
        assert data.min_distance > 0.5
        assert data.encirclements == 0  # a stable loop: no encirclement of −1
    assert (directory / "qube_table2_nyquist.png").stat().st_size > 10_000
