"""Tier 1: continuous-time frequency-domain figures of Table II of seed 002.

Loops are cut at the plant input (``twodof.studies.qube.loop_margins``). What reproduces, each
compared at the printed precision:

* GM = ∞ for all four controllers (the printed PD/retuned-PD "8" is the erratum for ∞).
* CNF, with the observer fed by the controller's own output (``observer_input="controller"``):
  PM 39.0–77.5°, S_m 0.63–0.87 and BW 63.1–125.3 rad/s with BW the −3 dB bandwidth of
  ``G_f·L/(1 + L)`` — all six printed values reproduce (computed 38.97/77.47°,
  0.634/0.869, 63.07/125.31 rad/s).
* PD (workbook gains): BW 25.7 rad/s reproduces as the −3 dB bandwidth of the closed loop
  r → y with b = 1, c = 0 (computed 25.71 rad/s).

What does not reproduce (computed vs printed):

* CNF with the observer fed by the injected plant input (``observer_input="plant"``, the
  module default; then L = K_eff (sI − A)⁻¹ B): PM 42.9 vs 39.0° (+3.9°) and 90.5 vs 77.5°
  (+13.0°); S_m 0.71 vs 0.63 (+0.08) and 1.00 vs 0.87 (+0.13); BW (G_f·T) 59.9 vs 63.1 rad/s
  (−3.2) and 229.3 vs 125.3 rad/s (+104.0).
* CNF r → y bandwidth (ρ frozen, either cut): 53.5 vs 63.1 rad/s and 8.5 vs 125.3 rad/s,
  confirming the erratum ``qube.cnf_bandwidth_definition`` (docs/studies/qube.md): the
  paper's BW is not the r → y bandwidth.
* PD (6.10, 0.25, 100): PM 49.1 vs 66.5° (−17.4°); S_m 0.68 vs 0.77 (−0.09). The bandwidth of
  T = L/(1 + L) is 106.2 rad/s (not 25.7).
* Retuned PD (7.5, 0.23, 150): PM 52.9 vs 78.3° (−25.4°); S_m 0.74 vs 0.83 (−0.09); BW r → y
  (b = 1, c = 0) 39.2 vs 44.4 rad/s (−5.2 rad/s, −11.7 %); the bandwidth of T (equal to
  r → y with b = c = 1) is 107.2 rad/s, so no definition tried gives 44.4.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from twodof.design.cnf_design import design_cnf
from twodof.models.qube import QubeParameters
from twodof.studies.qube.loop_margins import (
    FREQUENCY_GRID,
    cnf_loop,
    cnf_r_to_y,
    loop_metrics,
    pd_loop,
    pd_r_to_y,
    plant_tf,
    table2,
)

BETA = 0.16
PD_GAINS = ((6.10, 0.25, 100.0), (7.5, 0.23, 150.0))
CUTS = ("plant", "controller")

PRINTED = {  # Table II as printed (GM "8" is the erratum for ∞)
    "cnf_initial": {"gain_margin": math.inf, "phase_margin_deg": 39.0,
                    "stability_margin": 0.63, "bandwidth": 63.1},
    "cnf_final": {"gain_margin": math.inf, "phase_margin_deg": 77.5,
                  "stability_margin": 0.87, "bandwidth": 125.3},
    "pd": {"gain_margin": math.inf, "phase_margin_deg": 66.5, "stability_margin": 0.77,
           "bandwidth": 25.7},
    "pd_retuned": {"gain_margin": math.inf, "phase_margin_deg": 78.3,
                   "stability_margin": 0.83, "bandwidth": 44.4},
}


@pytest.fixture(scope="module")
def design():
    return design_cnf()


@pytest.fixture(scope="module")
def tables():
    return {cut: table2(observer_input=cut) for cut in CUTS}


def _closed_loop_poles(L: control.LTI) -> np.ndarray:
    return np.sort_complex(control.poles(control.feedback(L, 1)))


def test_plant_tf_is_b_over_s_s_plus_a() -> None:
    p = QubeParameters()
    P = plant_tf()
    for w in (0.5, 10.0, 300.0):
        s = 1j * w
        # exact rational function of a 2-state model: only rounding differs
        assert complex(P(s)) == pytest.approx(p.gain / (s * (s + p.pole)), rel=1e-12)


@pytest.mark.parametrize("cut", CUTS)
def test_cnf_initial_closed_loop_has_placed_pair_and_observer_pole(design, cut) -> None:
    poles = _closed_loop_poles(cnf_loop(design, 0.0, observer_input=cut))
    expected = np.sort_complex(np.array([-15 - 35j, -15 + 35j, design.F]))
    # 3x3 eigenproblem with entries up to ~2.4e4: rounding is ~1e-11 absolute; 1e-6 is ample
    np.testing.assert_allclose(poles, expected, atol=1e-6)


@pytest.mark.parametrize("cut", CUTS)
def test_cnf_final_closed_loop_matches_independent_matrix(design, cut) -> None:
    p = QubeParameters()
    a, b = p.pole, p.gain
    k0, k1 = design.K - (-BETA) * design.Kn
    LR, F, G, H = design.L_R, design.F, design.G, design.H
    # states [theta, omega, x_v], u = -k0*theta - k1*(x_v + LR*theta)
    u_row = np.array([-(k0 + k1 * LR), 0.0, -k1])
    Acl = np.array([[0.0, 1.0, 0.0],
                    [0.0, -a, 0.0],
                    [H, 0.0, F]]) + np.outer([0.0, b, G], u_row)
    expected = np.sort_complex(np.linalg.eigvals(Acl))
    poles = _closed_loop_poles(cnf_loop(design, -BETA, observer_input=cut))
    # same 3x3 eigenproblem computed two ways; rounding-level agreement, 1e-6 is ample
    np.testing.assert_allclose(poles, expected, atol=1e-6)
    # separation principle: eig(A - B K_eff) plus the observer pole F
    sf = np.linalg.eigvals(design.A - design.B @ (design.K + BETA * design.Kn)[None, :])
    np.testing.assert_allclose(poles, np.sort_complex(np.append(sf, F)), atol=1e-6)


@pytest.mark.parametrize("rho", [0.0, -BETA])
def test_cnf_loop_cuts_against_hand_written_transfer_functions(design, rho) -> None:
    p = QubeParameters()
    k0, k1 = design.K - rho * design.Kn
    LR, F, G, H = design.L_R, design.F, design.G, design.H
    for w in (0.2, 5.0, 40.0, 150.0, 3000.0):
        s = 1j * w
        P = p.gain / (s * (s + p.pole))
        # observer fed by the plant input: the state-feedback loop K_eff (sI - A)^-1 B
        L_plant = (k0 + k1 * s) * P
        # observer fed by the controller output: u_c = C_obs(s) y, L = -C_obs P
        C_obs = -((k0 + k1 * LR) * (s - F) + k1 * H) / (s - F + k1 * G)
        L_ctrl = -C_obs * P
        # closed-form rational functions of low order: agreement to rounding, 1e-9 relative
        assert complex(cnf_loop(design, rho, observer_input="plant")(s)) == pytest.approx(
            L_plant, rel=1e-9)
        assert complex(cnf_loop(design, rho, observer_input="controller")(s)) == pytest.approx(
            L_ctrl, rel=1e-9)


def test_pd_loop_against_hand_written_transfer_function() -> None:
    p = QubeParameters()
    for Kp, Kd, wf in PD_GAINS:
        L = pd_loop(Kp, Kd, wf)
        for w in (0.3, 7.0, 50.0, 400.0, 1e4):
            s = 1j * w
            expected = p.gain / (s * (s + p.pole)) * (Kp + Kd * s * wf / (s + wf))
            # polynomial evaluation of a third-order TF: rounding only, 1e-12 relative
            assert complex(L(s)) == pytest.approx(expected, rel=1e-12)


def _all_loops(design):
    loops = {f"cnf_{cut}_{rho}": cnf_loop(design, rho, observer_input=cut)
             for cut in CUTS for rho in (0.0, -BETA)}
    loops.update({f"pd_{Kp}": pd_loop(Kp, Kd, wf) for Kp, Kd, wf in PD_GAINS})
    return loops


def test_gain_margin_is_infinite_nyquist_never_crosses_negative_real_axis(design) -> None:
    for name, L in _all_loops(design).items():
        Lw = np.asarray(L(1j * FREQUENCY_GRID)).ravel()
        # Im L < 0 at every grid point: the curve stays in the lower half plane and never
        # reaches the real axis, so in particular never the negative real axis
        assert np.all(Lw.imag < 0.0), name
        assert loop_metrics(L)["gain_margin"] == math.inf, name


def test_gain_margin_of_a_finite_case_matches_theory_and_python_control() -> None:
    s = control.tf("s")
    L = 2.0 / (s + 1) ** 3  # phase crossover at sqrt(3) rad/s where |L| = 2/8, GM = 4
    gm = loop_metrics(L)["gain_margin"]
    assert gm == pytest.approx(4.0, rel=1e-9)  # brentq-refined crossing, tight tolerance
    assert gm == pytest.approx(control.stability_margins(L)[0], rel=1e-9)


def test_stability_margin_is_inverse_max_sensitivity(design) -> None:
    w = np.logspace(-2, 5, 50_001)  # an independent, differently spaced grid
    for name, L in _all_loops(design).items():
        S = 1.0 / (1.0 + np.asarray(L(1j * w)).ravel())
        sm = loop_metrics(L)["stability_margin"]
        # 50k points over 7 decades resolve the smooth peak of |S| to far better than 1e-3
        assert sm == pytest.approx(1.0 / np.max(np.abs(S)), abs=1e-3), name
        assert sm <= 1.0 / np.max(np.abs(S)) + 1e-12, name  # refined min cannot exceed grid min


def test_phase_margin_and_crossover_are_consistent(design) -> None:
    for name, L in _all_loops(design).items():
        m = loop_metrics(L)
        Lc = complex(L(1j * m["crossover_frequency"]))
        # |L| = 1 at the crossover (root of a polynomial: ~1e-9 is rounding level)
        assert abs(Lc) == pytest.approx(1.0, abs=1e-8), name
        assert 180.0 + math.degrees(np.angle(Lc)) == pytest.approx(m["phase_margin_deg"],
                                                                   abs=1e-6), name


@pytest.mark.parametrize("omega", [0.5, 63.1, 2000.0])
def test_bandwidth_of_first_order_system(omega) -> None:
    first_order = control.tf([1.0], [1.0 / omega, 1.0])
    loop = control.tf([omega], [1.0, 0.0])  # T = omega/(s + omega)
    m = loop_metrics(loop, closed_loop_r_to_y=first_order, reference_filter=control.tf(1, 1))
    # brentq with xtol/rtol 1e-13 on a smooth magnitude: 1e-6 relative is the brief's bound
    assert m["bandwidth_r_to_y"] == pytest.approx(omega, rel=1e-6)
    assert m["bandwidth_T"] == pytest.approx(omega, rel=1e-6)
    assert m["bandwidth_filtered"] == pytest.approx(omega, rel=1e-6)
    assert math.isnan(loop_metrics(loop)["bandwidth_filtered"])
    assert math.isnan(loop_metrics(loop)["bandwidth_r_to_y"])


def test_dc_gain_of_reference_to_output_is_one(design) -> None:
    # type-1 plant with the feedforward R_s (CNF) or b = 1 (PD): exact tracking of steps;
    # 1e-9 allows for the rounding of a 4-state solve
    for rho in (0.0, -BETA, -0.23):
        assert float(control.dcgain(cnf_r_to_y(design, rho))) == pytest.approx(1.0, abs=1e-9)
    for Kp, Kd, wf in PD_GAINS:
        for c in (0.0, 1.0):
            H = pd_r_to_y(Kp, Kd, wf, b=1.0, c=c)
            assert float(control.dcgain(H)) == pytest.approx(1.0, abs=1e-9)


def test_pd_r_to_y_against_hand_written_closed_loop() -> None:
    p = QubeParameters()
    Kp, Kd, wf = PD_GAINS[0]
    b, c = 0.8, 0.3
    H = pd_r_to_y(Kp, Kd, wf, b=b, c=c)
    for w in (1.0, 30.0, 500.0):
        s = 1j * w
        P = p.gain / (s * (s + p.pole))
        D = s * wf / (s + wf)
        expected = P * (Kp * b + Kd * c * D) / (1 + P * (Kp + Kd * D))
        # low-order rational function after minreal: rounding level, 1e-9 relative
        assert complex(H(s)) == pytest.approx(expected, rel=1e-9)


def test_invalid_arguments_are_rejected(design) -> None:
    with pytest.raises(ValueError, match="observer_input"):
        cnf_loop(design, 0.0, observer_input="sensor")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="rho"):
        cnf_loop(design, math.nan)
    with pytest.raises(ValueError, match="omega_f"):
        pd_loop(6.1, 0.25, 0.0)


def test_table2_computed_beside_printed(tables, record_property) -> None:
    lines = [f"{'row':<12}{'cut':<11}{'GM':>6}{'PM':>8}{'(pr.)':>7}{'Sm':>7}{'(pr.)':>7}"
             f"{'BW GfT':>8}{'BW T':>8}{'BW r>y':>8}{'(pr.)':>7}"]
    for cut, table in tables.items():
        for row, m in table.items():
            pr = PRINTED[row]
            lines.append(
                f"{row:<12}{cut:<11}{m['gain_margin']:>6.3g}{m['phase_margin_deg']:>8.2f}"
                f"{pr['phase_margin_deg']:>7.1f}{m['stability_margin']:>7.3f}"
                f"{pr['stability_margin']:>7.2f}{m['bandwidth_filtered']:>8.2f}"
                f"{m['bandwidth_T']:>8.2f}{m['bandwidth_r_to_y']:>8.2f}{pr['bandwidth']:>7.1f}")
            for key, value in m.items():
                record_property(f"{cut}.{row}.{key}", value)
    print("\nTable II, computed vs printed (pr.)\n" + "\n".join(lines))

    ctrl, plant = tables["controller"], tables["plant"]
    # reproduces: GM = inf everywhere
    for cut in CUTS:
        assert all(m["gain_margin"] == math.inf for m in tables[cut].values())
    # reproduces: CNF PM, Sm and BW (G_f T) with the observer fed by the controller output
    for row in ("cnf_initial", "cnf_final"):
        assert round(ctrl[row]["phase_margin_deg"], 1) == PRINTED[row]["phase_margin_deg"]
        assert round(ctrl[row]["stability_margin"], 2) == PRINTED[row]["stability_margin"]
        assert round(ctrl[row]["bandwidth_filtered"], 1) == PRINTED[row]["bandwidth"]
    # reproduces: workbook-PD bandwidth as the r -> y bandwidth (b = 1, c = 0)
    assert round(ctrl["pd"]["bandwidth_r_to_y"], 1) == PRINTED["pd"]["bandwidth"]

    # does not reproduce: the values quoted in the module docstring, kept true here
    def rounded(table, row, key, digits):
        return round(table[row][key], digits)

    assert [rounded(plant, r, "phase_margin_deg", 1) for r in ("cnf_initial", "cnf_final")] \
        == [42.9, 90.5]
    assert [rounded(plant, r, "stability_margin", 2) for r in ("cnf_initial", "cnf_final")] \
        == [0.71, 1.0]
    assert [rounded(plant, r, "bandwidth_filtered", 1) for r in ("cnf_initial", "cnf_final")] \
        == [59.9, 229.3]
    assert [rounded(ctrl, r, "bandwidth_r_to_y", 1) for r in ("cnf_initial", "cnf_final")] \
        == [53.5, 8.5]
    assert [rounded(ctrl, r, "phase_margin_deg", 1) for r in ("pd", "pd_retuned")] \
        == [49.1, 52.9]
    assert [rounded(ctrl, r, "stability_margin", 2) for r in ("pd", "pd_retuned")] \
        == [0.68, 0.74]
    assert [rounded(ctrl, r, "bandwidth_T", 1) for r in ("pd", "pd_retuned")] == [106.2, 107.2]
    assert rounded(ctrl, "pd_retuned", "bandwidth_r_to_y", 1) == 39.2
    # with b = c = 1 the r -> y system is T itself, so it cannot give 44.4 either
    retuned_c1 = loop_metrics(pd_loop(*PD_GAINS[1]), closed_loop_r_to_y=pd_r_to_y(*PD_GAINS[1],
                                                                                  c=1.0))
    assert round(retuned_c1["bandwidth_r_to_y"], 1) == 107.2
