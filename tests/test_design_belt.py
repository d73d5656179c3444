"""Tier 1: the seed 000 design chain (Chen & Tsai 2018, Section V.A) against the printed values.

Printed numbers carry 2–4 significant digits, so each is compared at its printed precision: a
computed value reproduces a printed ``x.yz`` if it lies within half a unit of the last printed
digit (``printed_ok``). Where the paper's number is *not* reproduced, the test pins the computed
value tightly (rel 1e-6) and states the paper's number and the difference.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import slycot

from twodof.design.loop_shaping import (
    bandwidth,
    crossing_frequency,
    frequency_response,
    glover_mcfarlane,
    hinf_norm,
    hinf_norm_on_grid,
    ncf_cost,
    ncf_generalized_plant,
    normalized_left_coprime,
)
from twodof.models.belt import belt_variant
from twodof.studies.belt.hinf_design import (
    CS_PRINTED,
    K_INF_PRINTED,
    K_PRINTED,
    PS_PRINTED,
    STRUCTURES,
    WU,
    design_belt,
    nominal_plant,
    plant_tf,
    shaped_plant_from_weights,
    shaped_plant_realization,
)
from twodof.studies.belt.loop_analysis import (
    belt_metrics,
    structure_interconnection,
    structure_responses,
)

W = np.logspace(-2, 5, 1401)  # 200 points per decade


def printed_ok(value: float, printed: float, decimals: int) -> bool:
    """``value`` rounds to ``printed`` (half a unit of the last digit, a hair of slack)."""
    return abs(value - printed) <= 0.5 * 10.0**-decimals * (1 + 1e-9) + 1e-12


@pytest.fixture(scope="module")
def designs():
    return {name: design_belt(name) for name in ("corrected", "printed", "central")}


@pytest.fixture(scope="module")
def plants():
    return {name: plant_tf(belt_variant(name)) for name in ("nominal", "tight", "loose")}


@pytest.fixture(scope="module")
def metrics(designs, plants):
    belts = {k: v for k, v in plants.items() if k != "nominal"}
    return {name: belt_metrics(d, belts) for name, d in designs.items()}


# ------------------------------------------------------------------ shaped plant and factors


def test_eq5_from_the_printed_weights_does_not_give_the_printed_shaped_plant() -> None:
    ps5 = shaped_plant_from_weights()
    # same zero (200) and poles (0, B/J = 0.26087 ≈ 0.26) but gain 0.00433 instead of 2.55
    np.testing.assert_allclose(np.sort(ps5.zeros().real), [-200.0])
    np.testing.assert_allclose(np.sort(ps5.poles().real), [-0.0012 / 0.0046, 0.0], atol=1e-12)
    gain5 = control.tfdata(ps5)[0][0][0][0]
    assert gain5 == pytest.approx(6.18 * 3823.7 * 0.53 / (100 * math.pi * 2e6 * 0.0046))
    assert round(gain5, 5) == 0.00433
    assert 2.55 / gain5 == pytest.approx(588.4, abs=0.1)  # the printed P_s is 588× larger


def test_coprime_factors_match_the_printed_realization(designs) -> None:
    d = designs["corrected"]
    # printed to 2 decimals: A_s + H C_s, H, C_s
    assert np.round(d.A_H, 2).tolist() == [[-2.77, -502.34], [0.85, -29.27]]
    assert np.round(d.H.ravel(), 2).tolist() == [-0.99, -0.06]
    assert d.C_s.ravel().tolist() == [2.55, 509.95]
    np.testing.assert_array_equal(d.A_s, [[-0.26, 0.0], [1.0, 0.0]])
    np.testing.assert_array_equal(d.B_s, [[1.0], [0.0]])
    # the transfer function as printed (c2 = 2.55·200 = 510) misses the printed -502.34
    A, B, C = shaped_plant_realization((2.55, 510.0))
    f510 = normalized_left_coprime(A, B, C)
    assert round(f510.A_H[0, 1], 2) == -502.39


def test_Wd_is_the_printed_M_tilde(designs) -> None:
    d = designs["corrected"]
    num, den = (np.ravel(x) for x in control.tfdata(d.Wd)[:2])
    np.testing.assert_allclose(num, [1.0, 0.26, 0.0], atol=1e-12)  # s (s + 0.26)
    assert den[0] == 1.0
    assert printed_ok(den[1], 32.04, 2)
    # printed 509.9: the exact value is det(A_s + H C_s) = 509.95 (c2), half a unit away
    assert den[2] == pytest.approx(509.95, rel=1e-9)
    assert printed_ok(den[2], 509.9, 1)
    # and W_d equals the state-space M̃ of the factorization
    np.testing.assert_allclose(frequency_response(d.Wd, W),
                               frequency_response(d.factors.M, W), rtol=1e-9)


def test_normalization_identity_on_the_jw_axis(designs) -> None:
    f = designs["corrected"].factors
    assert f.normalization_error(np.logspace(-4, 7, 2000)) < 1e-12
    # and Ñ/M̃ is the plant
    P = frequency_response(f.N, W) / frequency_response(f.M, W)
    np.testing.assert_allclose(P, frequency_response(designs["corrected"].Ps, W), rtol=1e-9)
    assert np.all(np.linalg.eigvals(f.A_H).real < 0)


# ------------------------------------------------------------------ Glover–McFarlane


def test_gamma_opt_is_below_the_papers_gamma(designs) -> None:
    d = designs["corrected"]
    assert round(d.gamma_opt, 4) == 2.4321  # paper: "γ_opt ≤ 2.44", γ_o = 2.44 used
    assert d.gamma_opt <= 2.44
    assert d.cost_K_inf == pytest.approx(2.4530580, rel=1e-6)  # printed K∞ costs 2.4531


def test_central_controller_achieves_the_cost_and_is_not_the_printed_one(designs) -> None:
    d = designs["central"]
    assert d.cost_K_inf <= d.gamma
    assert d.cost_K_inf == pytest.approx(2.4399746, rel=1e-6)
    K = d.K_inf_central  # strictly proper, order 2; the printed K∞ is biproper
    num, den = (np.ravel(x) for x in control.tfdata(K)[:2])
    assert len(num) == 2 and len(den) == 3
    # its zero and slow pole are the printed 9.67 and 48; the fast pole 4334 is not 1347/2688
    assert K.zeros().real.tolist() == pytest.approx([-9.6724761], rel=1e-6)
    assert sorted(K.poles().real) == pytest.approx([-4333.8357, -47.840408], rel=1e-6)
    assert np.ravel(control.tfdata(K_INF_PRINTED)[0])[0] == pytest.approx(1.12)
    # the printed K∞ satisfies (7) only for γ ≥ 2.4531 > 2.44
    assert designs["printed"].cost_K_inf > 2.44


def test_cost_by_slycot_equals_cost_on_a_refined_grid(designs) -> None:
    d = designs["central"]
    K = control.ss(d.K_inf)
    a = ncf_cost(d.A_s, d.B_s, d.C_s, None, K, method="slycot")
    b = ncf_cost(d.A_s, d.B_s, d.C_s, None, K, method="grid")
    assert b == pytest.approx(a, rel=1e-6)


def test_slycot_hinfsyn_finds_the_same_gamma_opt(designs) -> None:
    d = designs["corrected"]
    Pg = ncf_generalized_plant(d.A_s, d.B_s, d.C_s)
    _, _, gam, _ = control.hinfsyn(Pg, 1, 1)
    assert gam == pytest.approx(d.gamma_opt, rel=1e-6)


def test_slycot_sb10fd_central_controller_matches_ours(designs) -> None:
    d = designs["central"]
    Pg = ncf_generalized_plant(d.A_s, d.B_s, d.C_s)
    n = Pg.nstates
    Ak, Bk, Ck, Dk, _ = slycot.sb10fd(n, 2, 3, 1, 1, 2.44, Pg.A, Pg.B, Pg.C, Pg.D)
    K_slycot = -control.ss(Ak, Bk, Ck, Dk)  # slycot: u = K y; ours: u = -K y
    np.testing.assert_allclose(frequency_response(K_slycot, W),
                               frequency_response(d.K_inf_central, W), rtol=1e-6)


def test_below_gamma_opt_there_is_no_controller(designs) -> None:
    d = designs["corrected"]
    with pytest.raises(ValueError, match="gamma_opt"):
        glover_mcfarlane(d.A_s, d.B_s, d.C_s, gamma=2.40)
    with pytest.raises(ValueError, match="gamma_opt"):
        design_belt("central", gamma=2.43)
    # slycot's sb10fd either refuses or returns a controller that does not stabilize
    Pg = ncf_generalized_plant(d.A_s, d.B_s, d.C_s)
    for gam in (2.43, 2.3, 0.5):
        try:
            Ak, Bk, Ck, Dk, _ = slycot.sb10fd(2, 2, 3, 1, 1, gam, Pg.A, Pg.B, Pg.C, Pg.D)
        except slycot.exceptions.SlycotArithmeticError:
            continue
        assert ncf_cost(d.A_s, d.B_s, d.C_s, None, -control.ss(Ak, Bk, Ck, Dk)) == math.inf


def test_glover_mcfarlane_with_feedthrough_against_slycot() -> None:
    rng = np.random.default_rng(0)
    A, B = rng.normal(size=(3, 3)), rng.normal(size=(3, 2))
    C, D = rng.normal(size=(2, 3)), 0.5 * rng.normal(size=(2, 2))
    g = glover_mcfarlane(A, B, C, D)  # default gamma = 1.1 gamma_opt
    assert g.gamma == pytest.approx(1.1 * g.gamma_opt)
    assert g.cost <= g.gamma
    assert g.factors.normalization_error(np.logspace(-3, 4, 500)) < 1e-12
    _, _, gam, _ = control.hinfsyn(ncf_generalized_plant(A, B, C, D), 2, 2)
    assert gam == pytest.approx(g.gamma_opt, rel=1e-6)


# ------------------------------------------------------------------ K and C


def test_pi_by_pole_placement_vs_printed(designs) -> None:
    d = designs["corrected"]
    assert round(d.C_P, 3) == 0.936 and round(d.C_I, 1) == 34.3  # paper prints 0.45 / 18.25
    assert (designs["printed"].C_P, designs["printed"].C_I) == (0.45, 18.25)
    # the placed polynomial is s² + 2 ξ ω s + ω², ω = 2π·10, ξ = 0.86
    den = np.ravel(control.tfdata(control.feedback(d.Pn * d.C, 1))[1])
    wc = 2 * math.pi * 10
    np.testing.assert_allclose(den / den[0], [1.0, 2 * 0.86 * wc, wc**2], rtol=1e-12)


def test_K_gain_printed_vs_corrected(designs) -> None:
    assert designs["printed"].K_gain == 0.01
    g = designs["corrected"].K_gain
    assert g == pytest.approx(2.55 * 0.0046 / 0.53 * 1.12, rel=1e-12)
    assert round(g, 4) == 0.0248
    # the corrected K is (P_s/P_n) K∞: P_n K = P_s K∞ at every frequency
    d = designs["corrected"]
    np.testing.assert_allclose(frequency_response(d.Pn * d.K, W),
                               frequency_response(d.Ps * K_INF_PRINTED, W), rtol=1e-9)
    # printed K's zeros/poles are those of the reduced corrected K (zero 200 vs 199.98)
    assert sorted(d.K_reduced.zeros().real) == pytest.approx([-2688, -199.98039, -9.67])
    assert sorted(K_PRINTED.poles().real) == pytest.approx(sorted(d.K_reduced.poles().real))


def test_exact_K_has_the_dipole_and_reduced_K_drops_it(designs) -> None:
    d = designs["corrected"]
    assert len(d.K_den) == 5 and d.K_den[0] == 1.0 and d.K_den[-1] == 0.0  # order 4, s = 0
    assert len(d.K_num) == 5
    assert sorted(d.K.poles().real)[-2] == pytest.approx(-0.26)
    assert sorted(d.K.zeros().real)[-1] == pytest.approx(-0.0012 / 0.0046)
    # coefficients reproduce K; the reduced K differs by (s + 0.26087)/(s + 0.26) only
    Kc = frequency_response(control.tf(list(d.K_num), list(d.K_den)), W)
    np.testing.assert_allclose(Kc, frequency_response(d.K, W), rtol=1e-12)
    ratio = Kc / frequency_response(d.K_reduced, W)
    np.testing.assert_allclose(ratio, (1j * W + 0.0012 / 0.0046) / (1j * W + 0.26), rtol=1e-9)


def test_unknown_parameter_set_is_refused() -> None:
    with pytest.raises(ValueError, match="parameter set"):
        design_belt("optimal")


# ------------------------------------------------------------------ printed performance numbers


def test_corrected_set_reproduces_tdof_bandwidth_and_robustness_norms(metrics) -> None:
    m = metrics["corrected"]
    # 142.04 rad/s is the -3 dB bandwidth (MATLAB `bandwidth`); at |T(0)|/√2 it is 142.24
    assert round(m["bandwidth_tdof_3db"], 2) == 142.04
    assert m["bandwidth_tdof"] == pytest.approx(142.241544, rel=1e-6)
    assert round(m["hinf_Wu_Omega_K"], 2) == 0.24
    assert round(m["hinf_Wu_Omega_CK"], 2) == 0.89
    assert m["hinf_Wu_Omega_K"] == pytest.approx(0.240052026, rel=1e-6)
    assert m["hinf_Wu_Omega_CK"] == pytest.approx(0.894617689, rel=1e-6)
    assert m["hinf_Wu_Omega_DS"] == pytest.approx(0.459117115, rel=1e-6)  # not printed
    assert m["hinf_Wu_Omega_DS"] < 1


def test_sdof_bandwidth_is_not_reproduced(metrics) -> None:
    # paper: 34.51 rad/s. The corrected K gives 37.05 (37.02 at -3 dB), +7 %; the printed K
    # (gain 0.01) 18.96. A K gain of about 0.0225 would give 34.51.
    assert metrics["corrected"]["bandwidth_sdof"] == pytest.approx(37.0511803, rel=1e-6)
    assert metrics["corrected"]["bandwidth_sdof_3db"] == pytest.approx(37.0224769, rel=1e-6)
    assert metrics["printed"]["bandwidth_sdof"] == pytest.approx(18.9633122, rel=1e-6)
    assert metrics["central"]["bandwidth_sdof"] == pytest.approx(36.9012014, rel=1e-6)


def test_printed_set_reproduces_none_of_the_performance_numbers(metrics) -> None:
    m = metrics["printed"]
    assert m["bandwidth_tdof_3db"] == pytest.approx(86.2835606, rel=1e-6)  # paper 142.04
    assert m["hinf_Wu_Omega_K"] == pytest.approx(0.140518838, rel=1e-6)  # paper 0.24
    assert m["hinf_Wu_Omega_CK"] == pytest.approx(0.59722702, rel=1e-6)  # paper 0.89
    # its PI has a sensitivity peak: |1 + P_n C| < 1 from 54.47 rad/s on
    assert m["omega_psi_max"] == pytest.approx(54.4704006, rel=1e-6)


def test_central_set_matches_0_24_but_rounds_to_0_90(metrics) -> None:
    m = metrics["central"]
    assert round(m["hinf_Wu_Omega_K"], 2) == 0.24
    assert m["hinf_Wu_Omega_CK"] == pytest.approx(0.895237131, rel=1e-6)  # paper 0.89
    assert round(m["bandwidth_tdof_3db"], 2) == 142.04  # C only


def test_hinf_norm_refinement_matches_control_norm(designs) -> None:
    d = designs["corrected"]
    Keq = d.C * (1 + d.K * d.Pn) + d.K  # double loop as one feedback controller
    sys = control.minreal(WU * control.feedback(d.Pn * Keq, 1), verbose=False)
    ours, _ = hinf_norm(lambda w: frequency_response(sys, w))
    assert ours == pytest.approx(float(control.norm(sys, p="inf")), rel=1e-6)
    grid, _ = hinf_norm_on_grid(frequency_response(sys, W), W)
    assert grid <= ours * (1 + 1e-12)


def test_eq20_bound_and_omega_R(metrics) -> None:
    m = metrics["corrected"]
    # |1 + P_n C/((1 + P_n C) P_n K)| > 1 holds for all ω ≥ 24.63 rad/s, so the paper's
    # "if ω ≥ 461.8 rad/s" is true but not tight; no reading we tried gives 461.8
    assert m["omega_bound_eq20"] == pytest.approx(24.6345785, rel=1e-6)
    assert math.isnan(m["omega_psi_max"])  # |S_C| < 1 at every ω (ξ = 0.86 > 1/√2)
    # ω_R with ε = 0.1 (relative); the paper gives no ε and reads 155.8 off Fig. 8
    assert m["omega_R.tight"] == pytest.approx(187.821578, rel=1e-6)
    assert m["omega_R.loose"] == pytest.approx(111.094548, rel=1e-6)
    assert 111.0 < 155.8 < 188.0


# ------------------------------------------------------------------ structures


def _block_diagram(design, p: np.ndarray, w: np.ndarray, structure: str,
                   omega_psi: float = 32.0) -> dict[str, np.ndarray]:
    """Solve the loop equations of Figs. 3, 5, 6, 7b at each frequency.

    Unknowns ``x = [u_ref, y_ref, u, y]``, inputs ``[r, d, v]`` (v added to the plant input):
    ``y = P (u + v) + d``, ``y_ref = P_n u_ref``,
    ``u_ref = C (r − ψ y − (1 − ψ) y_ref)``, ``u = u_ref + K (y_ref − y)``; sdof:
    ``u_ref = y_ref = 0``, ``u = K (r − y)``.
    """
    pn = frequency_response(design.Pn, w)
    k = frequency_response(design.K, w)
    c = frequency_response(design.C, w)
    psi = {"double_loop": np.ones_like(w), "reference_feedforward": np.zeros_like(w),
           "dynamic_switching": omega_psi / (1j * w + omega_psi)}.get(structure)
    T, S, V = (np.empty(w.size, dtype=complex) for _ in range(3))
    for i in range(w.size):
        if structure == "sdof":
            M = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, k[i]], [0, 0, -p[i], 1]])
            rhs = np.array([[0, 0, 0], [0, 0, 0], [k[i], 0, 0], [0, 1, p[i]]])
        else:
            M = np.array([
                [1, c[i] * (1 - psi[i]), 0, c[i] * psi[i]],
                [-pn[i], 1, 0, 0],
                [-1, -k[i], 1, k[i]],
                [0, 0, -p[i], 1],
            ])
            rhs = np.array([[c[i], 0, 0], [0, 0, 0], [0, 0, 0], [0, 1, p[i]]])
        x = np.linalg.solve(M.astype(complex), rhs.astype(complex))
        T[i], S[i], V[i] = x[3, 0], x[3, 1], -x[2, 2]
    return {"T": T, "S": S, "V": V}


@pytest.mark.parametrize("belt", ["nominal", "tight"])
def test_structure_formulas_equal_the_block_diagram(designs, plants, belt) -> None:
    d = designs["corrected"]
    w = np.logspace(-2, 5, 141)
    p = frequency_response(plants[belt], w)
    pn = frequency_response(d.Pn, w)
    resp = structure_responses(d, plants[belt], w)
    for structure in STRUCTURES:
        bd = _block_diagram(d, p, w, structure)
        np.testing.assert_allclose(resp[structure]["T"], bd["T"], rtol=1e-9, err_msg=structure)
        np.testing.assert_allclose(resp[structure]["S"], bd["S"], rtol=1e-9, err_msg=structure)
        # Ω is the nominal function: −u/v of the block diagram with P = P_n
        omega = _block_diagram(d, pn, w, structure)["V"]
        np.testing.assert_allclose(resp[structure]["Omega"], omega, rtol=1e-9,
                                   err_msg=structure)


def test_structure_interconnection_agrees_and_is_stable(designs, plants) -> None:
    d = designs["corrected"]
    w = np.logspace(-1, 4, 51)
    resp = structure_responses(d, plants["tight"], w)
    for structure in STRUCTURES:
        cl = structure_interconnection(d, plants["tight"], structure)
        assert np.max(cl.poles().real) < 0, structure
        fr = cl(1j * w)  # shape (outputs, inputs, k)
        np.testing.assert_allclose(fr[0, 0], resp[structure]["T"], rtol=1e-6)
        np.testing.assert_allclose(fr[0, 1], resp[structure]["S"], rtol=1e-6)


def test_paper_formulas_eq_14_19_21_22_23(designs, plants) -> None:
    d = designs["corrected"]
    w = np.logspace(-1, 4, 101)
    p, pn = frequency_response(plants["loose"], w), frequency_response(d.Pn, w)
    k, c = frequency_response(d.K, w), frequency_response(d.C, w)
    psi = 32.0 / (1j * w + 32.0)
    r = structure_responses(d, plants["loose"], w)
    np.testing.assert_allclose(r["double_loop"]["T"],
                               (p * c + pn * k * p * c) / (1 + p * c + p * k + pn * k * p * c))
    np.testing.assert_allclose(r["double_loop"]["Omega"],
                               (pn * c + pn * k * (1 + pn * c)) / ((1 + pn * c) * (1 + pn * k)))
    np.testing.assert_allclose(r["dynamic_switching"]["T"], p * (1 + k * pn) * c / (
        1 + (1 - psi) * pn * c + p * k + psi * p * c + p * k * pn * c))
    np.testing.assert_allclose(r["dynamic_switching"]["S"], (1 + (1 - psi) * pn * c) / (
        (1 + pn * c) * (1 + p * k) + psi * (p - pn) * c))


def test_tdof_tracking_is_identical_for_the_nominal_plant(designs, plants) -> None:
    d = designs["corrected"]
    r = structure_responses(d, d.Pn, W)
    tc = frequency_response(control.feedback(d.Pn * d.C, 1), W)
    for structure in STRUCTURES[1:]:
        np.testing.assert_allclose(r[structure]["T"], tc, rtol=1e-9)


@pytest.mark.parametrize("belt", ["nominal", "tight", "loose"])
def test_sdof_and_reference_feedforward_share_S(designs, plants, belt) -> None:
    r = structure_responses(designs["corrected"], plants[belt], W)
    np.testing.assert_allclose(r["sdof"]["S"], r["reference_feedforward"]["S"], rtol=1e-12)
    np.testing.assert_allclose(r["sdof"]["Omega"], r["reference_feedforward"]["Omega"])


# ------------------------------------------------------------------ belts


def test_plant_tf_is_the_state_space_model(plants) -> None:
    for name in ("nominal", "tight", "loose"):
        A, B, C = belt_variant(name).state_space()
        ss = control.ss(A, B[:, [0]], C[[1], :], 0)
        # 1e-7: the state-space route loses ~7 digits at 0.01 rad/s to the zero eigenvalue of
        # the angle states (jωI − A nearly singular); the transfer function is the exact one
        np.testing.assert_allclose(frequency_response(plants[name], W),
                                   frequency_response(ss, W), rtol=1e-7)
    np.testing.assert_allclose(frequency_response(plants["nominal"], W),
                               frequency_response(nominal_plant(), W), rtol=1e-12)


@pytest.mark.parametrize("belt", ["tight", "loose"])
def test_belts_are_inside_the_uncertainty_bound(plants, belt) -> None:
    # eq. (1): |P/P_n − 1| < |W_u|. Above ~2e6 rad/s no two-mass model can satisfy it: P/P_n
    # tends to J/J_m = 2, so |P/P_n − 1| → 1, while the printed W_u rolls off as 2e6/ω.
    w = np.logspace(-2, 6, 8001)
    dev = np.abs(frequency_response(plants[belt], w) / frequency_response(nominal_plant(), w)
                 - 1)
    assert np.all(dev < np.abs(frequency_response(WU, w)))


# ------------------------------------------------------------------ helpers


def test_bandwidth_and_crossing_of_a_first_order_lag() -> None:
    w = np.logspace(-2, 2, 401)
    mag = np.abs(1 / (1j * w + 1))
    assert bandwidth(mag, w) == pytest.approx(1.0, rel=1e-4)
    assert bandwidth(mag, w, drop_db=3.0) == pytest.approx(math.sqrt(10**0.3 - 1), rel=1e-4)
    exact = crossing_frequency(lambda x: 1 / (1j * x + 1), w, 1 / math.sqrt(2))
    assert exact == pytest.approx(1.0, rel=1e-12)
    assert math.isnan(bandwidth(np.ones(5), np.arange(1.0, 6.0)))


def test_printed_constants() -> None:
    assert sorted(PS_PRINTED.zeros().real) == [-200.0]
    assert CS_PRINTED == (2.55, 509.95)
    np.testing.assert_allclose(np.ravel(control.tfdata(K_PRINTED)[0])[0], 0.01)
