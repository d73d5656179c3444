"""Tier 1: the seed 001 preview design (She, Xin & Ohyama) against the printed numbers.

Where a printed number is reproduced the test checks it at its printed precision; where it
is not, the computed value is pinned tightly (rel 1e-6) and the paper's value and the
difference are stated (docs/studies/arm.md: the printed G, J and K1 are mutually
inconsistent with eq. (36)).
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from twodof.studies.arm.preview_analysis import (
    simulate_linear_loop,
    spectral_radius,
    spectral_radius_grid,
)
from twodof.studies.arm.preview_design import (
    ALPHA_BOX,
    ALPHA_NOMINAL,
    BETA_BOX,
    BETA_NOMINAL,
    G_PRINTED,
    HEAVIEST,
    J_M_PRINTED,
    J_MIN_PRINTED,
    K1_PRINTED,
    K2_PRINTED,
    K2P_PRINTED,
    OMEGAS,
    PHI_PRINTED,
    TAU,
    K2Realization,
    annihilation_residual,
    compose_feedforward,
    controller_polynomials,
    deadbeat_controller,
    design_from_plant,
    design_from_printed_G,
    equivalent_plant_gain,
    feedforward_filter,
    initial_function,
    internal_model,
    internal_model_realization,
    local_loop,
    performance_index,
    printed_feedforward_filter,
    printed_local_loop,
    reference_gain,
    reference_samples,
    transient_sequences,
    zoh_plant,
)

P = np.polynomial.polynomial
PLANTS = {"nominal": (ALPHA_NOMINAL, BETA_NOMINAL), "heaviest": HEAVIEST}


@pytest.fixture(scope="module")
def phi() -> np.ndarray:
    return internal_model(OMEGAS, TAU)


@pytest.fixture(scope="module")
def designs() -> dict[tuple[str, int, int], object]:
    out = {}
    for p, q in ((4, 0), (4, 4)):
        out["plant", p, q] = design_from_plant(p, q)
        out["printed_G", p, q] = design_from_printed_G(p, q)
    return out


@pytest.fixture(scope="module")
def loop() -> tuple[np.ndarray, np.ndarray]:
    N_P, D_P = zoh_plant()
    return local_loop(K2P_PRINTED, N_P, D_P)


# ------------------------------------------------------------------ internal model, eq. (2)


def test_full_precision_internal_model_annihilates_the_reference(phi) -> None:
    r = reference_samples(1000)  # 10 s
    # Each r[i] = sin(ω₁iτ) + sin(ω₂iτ) carries ~ulp(ω₂·10 s = 52 rad) ≈ 7e-15 of rounding,
    # which φ_R multiplies by Σ|φ_j| = 16: ~1e-13. 1e-12 of the amplitude (≤ 2 rad) is that
    # level with margin, and 1e6 below what the printed polynomial leaves.
    residual = annihilation_residual(phi, r)
    assert np.max(np.abs(residual)) < 1e-12 * np.max(np.abs(r))
    roots = P.polyroots(phi)
    np.testing.assert_allclose(np.abs(roots), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.sort(np.abs(np.angle(roots))),
                               np.repeat(np.array(OMEGAS) * TAU, 2), rtol=1e-9)
    assert phi[0] == 1.0 and round(phi[1], 4) == -3.9966 and round(phi[2], 4) == 5.9932


def test_printed_internal_model_has_a_double_root_at_one_and_misses_the_reference() -> None:
    r = reference_samples(1000)
    residual = np.max(np.abs(annihilation_residual(PHI_PRINTED, r)))
    # eq. (37) rounds φ1 = −3.99660209, φ2 = 5.99320603 to 4 decimals: residual 3.26e-6 rad,
    # 2e7 times the full-precision one
    assert residual == pytest.approx(3.2584769786847545e-06, rel=1e-6)
    roots = P.polyroots(PHI_PRINTED)
    real = np.sort(roots[np.abs(roots.imag) < 1e-12].real)
    # the pair at ω₁τ = 0.0261 rad collapses to λ = 1 ∓ 9.3e-7 (a reciprocal real pair) ...
    np.testing.assert_allclose(real, [1 - 9.3e-7, 1 + 9.3e-7], atol=1e-8)
    # ... and the other pair sits at 0.0583 rad instead of ω₂τ = 0.0521 rad
    pair = roots[np.abs(roots.imag) > 1e-12]
    np.testing.assert_allclose(np.abs(np.angle(pair)), 0.058318, atol=1e-6)
    np.testing.assert_allclose(np.abs(pair), 1.0, atol=1e-12)


def test_initial_function_generates_the_reference(phi) -> None:
    r = reference_samples(200)
    r_bar = initial_function(r, phi)
    assert r_bar[0] == r[0] == 0.0
    np.testing.assert_allclose(r_bar, [r[0], r[1] + phi[1] * r[0],
                                       r[2] + phi[1] * r[1] + phi[2] * r[0],
                                       r[3] + phi[1] * r[2] + phi[2] * r[1] + phi[3] * r[0]])
    impulse = np.zeros(200)
    impulse[0] = 1.0
    from scipy.signal import lfilter

    # 1/φ_R is marginally stable with clustered roots: rounding of φ grows slowly over 2 s
    np.testing.assert_allclose(lfilter(r_bar, phi, impulse), r, atol=1e-9)


# ------------------------------------------------------------------ plant and local loop


def test_zoh_plant_matches_python_control() -> None:
    N_P, D_P = zoh_plant(ALPHA_NOMINAL, BETA_NOMINAL, TAU)
    sys = control.ss([[0, 1], [-BETA_NOMINAL, -ALPHA_NOMINAL]], [[0], [BETA_NOMINAL]],
                     [[1, 0]], [[0]])
    tf = control.ss2tf(control.c2d(sys, TAU, "zoh"))
    num, den = np.ravel(tf.num[0][0]), np.ravel(tf.den[0][0])
    np.testing.assert_allclose(N_P, np.r_[np.zeros(3 - len(num)), num] / den[0], atol=1e-14)
    np.testing.assert_allclose(D_P, den / den[0], rtol=1e-12)
    assert N_P[0] == 0.0 and P.polyval(1.0, N_P) / P.polyval(1.0, D_P) == pytest.approx(1.0)


def test_local_loop_sign_and_the_printed_G(loop) -> None:
    N_P, D_P = zoh_plant()
    N2K, D2K = controller_polynomials(K2P_PRINTED)
    np.testing.assert_allclose(D2K, [1.0, 0.7548])
    np.testing.assert_allclose(N2K, [-613.5, 81.48 * 9.065 - 613.5 * 0.7548])
    N_G, D_G = loop
    assert D_G[0] == pytest.approx(1.0)
    # u = +K2P y: G = P0/(1 − K2P P0) is stable (λ-roots of D_G outside the unit circle) ...
    assert np.min(np.abs(P.polyroots(D_G))) == pytest.approx(1.8688, abs=1e-4)
    # ... the printed "1 +" is not: a λ-root at 0.329, i.e. a z-pole at 3.04
    _, D_plus = local_loop(K2P_PRINTED, N_P, D_P, sign=-1)
    assert np.min(np.abs(P.polyroots(D_plus))) == pytest.approx(0.32923, abs=1e-5)
    # the printed G has the same structure, with the plant gain scaled by 0.907
    N_Gp, D_Gp = printed_local_loop()
    assert np.all(np.abs(P.polyroots(D_Gp)) > 1)
    assert equivalent_plant_gain(N_Gp, D_Gp) == pytest.approx(0.9068535539745407, rel=1e-6)
    np.testing.assert_allclose(N_Gp[1:] / N_G[1:], [0.9074, 0.9076, 0.9076], atol=1e-4)
    # normalizing divides the printed numerator and denominator by 11.74
    np.testing.assert_allclose(G_PRINTED[1] / 11.74, D_Gp)


# ------------------------------------------------------------------ feedforward design


def test_structure_of_the_design(designs, loop) -> None:
    d = designs["plant", 4, 4]
    D_G = loop[1]
    np.testing.assert_allclose(d.M, [1.0, 0.7548])  # M = D_2K
    assert (d.m, d.deg_b, d.n, d.L) == (1, 1, 3, 4)
    np.testing.assert_allclose(d.N, zoh_plant()[0], rtol=1e-12)  # N = N_P
    np.testing.assert_allclose(d.D, D_G, rtol=1e-12)  # D = D_G
    assert d.N_remainder < 1e-14
    # the printed G carries its rounding: its D_2K-like root is −1.3264, not −1.3249
    assert designs["printed_G", 4, 4].N_remainder == pytest.approx(1.6197e-4, rel=1e-3)
    assert len(d.K1.taps) == 13 and d.K1.q == 4  # z⁴ … λ⁸ as printed


def test_J_values_against_the_paper(designs) -> None:
    # (a) from eq. (36) at full precision and (b) from the printed G; the paper prints
    # J_M = 3929, J_min = 949.5 (4, 0) and 7.201 (4, 4): neither reproduces them.
    expected = {
        ("plant", 4, 0): (2834.2656129360576, 978.3814181309699),
        ("plant", 4, 4): (2834.2656129360576, 2.397474013347619),
        ("printed_G", 4, 0): (4062.1071485900256, 1086.2201053291283),
        ("printed_G", 4, 4): (4062.1071485900256, 6.258496094179463),
    }
    for key, (jm, jmin) in expected.items():
        computed_jm, computed_jmin = designs[key].J_M, designs[key].J_min
        assert computed_jm == pytest.approx(jm, rel=1e-6), key
        assert computed_jmin == pytest.approx(jmin, rel=1e-6), key
    # relative differences from the printed values (stated, not reproduced):
    # eq. (36): J_M −27.9 %, J_min(4,0) +3.0 %, J_min(4,4) −66.7 %
    # printed G: J_M +3.4 %, J_min(4,0) +14.4 %, J_min(4,4) −13.1 %
    for source, diffs in (("plant", (-0.2786, 0.0304, -0.6671)),
                          ("printed_G", (0.0339, 0.1440, -0.1309))):
        got = (designs[source, 4, 0].J_M / J_M_PRINTED - 1,
               designs[source, 4, 0].J_min / J_MIN_PRINTED[4, 0] - 1,
               designs[source, 4, 4].J_min / J_MIN_PRINTED[4, 4] - 1)
        np.testing.assert_allclose(got, diffs, atol=1e-4, err_msg=source)
    # J_M is the same for every (p, q): it is the index of K̄1* alone
    assert designs["plant", 4, 0].J_M == designs["plant", 4, 4].J_M


def test_the_4_decimal_internal_model_changes_J_by_little() -> None:
    d = design_from_plant(4, 4, phi=PHI_PRINTED)
    jm, jmin = d.J_M, d.J_min
    assert jm == pytest.approx(2834.26, abs=0.01)
    assert jmin == pytest.approx(2.39748, abs=1e-5)


def test_K1_against_the_printed_coefficients(designs, loop) -> None:
    K1 = designs["plant", 4, 4].K1
    K1_G = designs["printed_G", 4, 4].K1
    np.testing.assert_allclose(K1.den, K1_PRINTED.den)  # 1 + 0.7548λ as printed
    # per-coefficient relative differences, z⁴ … λ⁸
    rel = (K1.taps - K1_PRINTED.taps) / np.abs(K1_PRINTED.taps)
    rel_G = (K1_G.taps - K1_PRINTED.taps) / np.abs(K1_PRINTED.taps)
    np.testing.assert_allclose(rel, [-0.211, 0.037, 1.578, -0.003, -1.642, -0.001, 9.701,
                                     -0.690, -9.940, 1.333, 2.213, -0.887, 0.801], atol=1e-3)
    np.testing.assert_allclose(rel_G, [0.268, -0.394, 1.310, 0.002, -0.062, 0.019, 0.215,
                                       0.010, 0.238, 0.167, 0.185, -0.504, 0.590], atol=1e-3)
    np.testing.assert_allclose(K1.taps[3], 300.0629, atol=1e-4)  # printed 301.0
    # the computed K1 interpolates the deadbeat condition N_G K1 = 1 at both frequencies;
    # the printed K1 gives 1.081 with eq. (36) and 0.981 with the printed G (it was designed
    # for a plant ≈ 0.925 × eq. 36)
    N_G, _ = loop
    np.testing.assert_allclose(reference_gain(N_G, K1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.abs(reference_gain(N_G, K1_PRINTED)), 1.0809, atol=1e-4)
    np.testing.assert_allclose(np.abs(reference_gain(printed_local_loop()[0], K1_PRINTED)),
                               0.9810, atol=1e-4)


def test_minimizer_is_the_least_squares_solution_of_J(designs) -> None:
    rng = np.random.default_rng(1)
    for key in (("plant", 4, 0), ("plant", 4, 4), ("printed_G", 4, 4)):
        d = designs[key]
        # J = ‖E* − Θk‖² + ρ²‖ΔU* + Ξk‖² (eq. 26 with eqs. 22, 25, 27)
        A = np.vstack([d.Theta, d.rho * d.Xi])
        b = np.concatenate([d.E_star, -d.rho * d.dU_star])
        k_ls = np.linalg.lstsq(A, b, rcond=None)[0]
        np.testing.assert_allclose(d.k_tilde, k_ls, rtol=1e-9, atol=1e-12 * np.max(np.abs(k_ls)))
        assert performance_index(d) == pytest.approx(d.J_min, rel=1e-9)
        assert performance_index(d, np.zeros_like(d.k_tilde)) == pytest.approx(d.J_M, rel=1e-12)
        for _ in range(20):
            k = d.k_tilde + 1e-3 * np.max(np.abs(d.k_tilde)) * rng.standard_normal(len(d.k_tilde))
            assert performance_index(d, k) >= d.J_min
        # eq. (30) as printed ([E*; −ρΔU*]) is not the minimizer
        F2_printed = d.Theta.T @ d.E_star + d.rho ** 2 * d.Xi.T @ d.dU_star
        k_printed = np.linalg.solve(d.F1, F2_printed)
        assert performance_index(d, k_printed) > 2 * d.J_min + 1.0


def test_J_from_the_time_domain_sequences(designs) -> None:
    r = reference_samples(300)
    for key in (("plant", 4, 0), ("plant", 4, 4)):
        d = designs[key]
        e, du = transient_sequences(d, r)
        assert float(e @ e + d.rho ** 2 * du @ du) == pytest.approx(d.J_min, rel=1e-10)
        # the sequences are the ē and Δū of eqs. (22), (25): ē_i = e[i + m − q]
        ebar = d.E_star - d.Theta @ d.k_tilde
        start = d.m  # index of time m − q in e (index j ↔ time j − q)
        np.testing.assert_allclose(e[start:start + len(ebar)], ebar, atol=1e-12)
        dubar = d.dU_star + d.Xi @ d.k_tilde
        np.testing.assert_allclose(du[:len(dubar)], dubar, atol=1e-9)
        # both are finite sequences (deadbeat, low ripple)
        assert np.max(np.abs(e[start + len(ebar):])) < 1e-12
        assert np.max(np.abs(du[len(dubar):])) < 1e-9


def test_J_min_decreases_with_p_and_q() -> None:
    J = np.array([[design_from_plant(p, q).J_min for q in range(7)] for p in range(7)])
    assert np.all(np.diff(J, axis=0) <= 1e-9 * J[1:])
    assert np.all(np.diff(J, axis=1) <= 1e-9 * J[:, 1:])
    # "increasing q is much more efficient than increasing p"
    assert J[4, 0] / J[4, 4] > 100 and J[0, 4] / J[4, 4] < 1.1


def test_deadbeat_controller(designs, phi) -> None:
    d = designs["plant", 4, 4]
    # 1 − N K̄1* = φ_R f*: divisible by φ_R
    one_minus = P.polysub([1.0], P.polymul(d.N, d.K1bar_star))
    quo, rem = P.polydiv(one_minus, phi)
    np.testing.assert_allclose(quo, d.f_star, atol=1e-12)
    assert np.max(np.abs(rem)) < 1e-12
    assert d.f_star[0] == 1.0  # eq. (17) with m = 1
    # eqs. (17)–(19) equal the Sylvester solution of φ_R f + N K̄ = 1
    L, mn = len(phi) - 1, len(d.N) - 1
    S = np.zeros((L + mn, L + mn))
    for j in range(mn):
        S[j:j + L + 1, j] = phi
    for j in range(L):
        S[j:j + mn + 1, mn + j] = d.N
    sol = np.linalg.solve(S, np.eye(L + mn)[0])
    np.testing.assert_allclose(sol[:mn], d.f_star, rtol=1e-10)
    np.testing.assert_allclose(sol[mn:], d.K1bar_star, rtol=1e-10)
    with pytest.raises(ValueError, match="repeated root"):
        deadbeat_controller(P.polymul([0, 1], P.polymul([1, 0.5], [1, 0.5])), phi)


def test_design_loop_error_is_finite(designs) -> None:
    # G_yr = N_G K1 without the internal model: simulate the loop with K2R = 0, started at
    # t = −qτ so the preview acts as eq. (22) assumes; the error is the design's e sequence
    d = designs["plant", 4, 4]
    K2P_only = K2Realization(A=K2_PRINTED.A, B=np.r_[K2_PRINTED.B[0], np.zeros(4)],
                             C=K2_PRINTED.C, D=np.r_[K2_PRINTED.D[0], np.zeros(4)])
    r = reference_samples(204)
    res = simulate_linear_loop(ALPHA_NOMINAL, BETA_NOMINAL, r, feedforward_filter(d),
                               K2=K2P_only, start=-d.q)
    e, _ = transient_sequences(d, r)
    np.testing.assert_allclose(res.e, e[:len(res.e)], atol=1e-12)
    nonzero = res.t[np.abs(res.e) > 1e-12]
    assert nonzero[0] == pytest.approx(-0.02) and nonzero[-1] == pytest.approx(0.09)


# ------------------------------------------------------------------ robust stability of K2


def test_printed_K2_stabilizes_the_box_with_plus_K2() -> None:
    corners = [spectral_radius(a, b) for a in ALPHA_BOX for b in BETA_BOX]
    np.testing.assert_allclose(corners, [0.917526, 0.945394, 0.908004, 0.946572], atol=1e-6)
    alphas, betas, radius = spectral_radius_grid(21)
    assert radius.shape == (21, 21) and np.max(radius) < 1
    i, j = np.unravel_index(np.argmax(radius), radius.shape)
    assert (alphas[i], betas[j]) == (8.33, 69.4)
    assert np.max(radius) == pytest.approx(0.946572, abs=1e-6)
    # with the printed 4-decimal φ_R in the controller it stays stable
    assert np.max(spectral_radius_grid(5, phi=PHI_PRINTED)[2]) < 0.947


@pytest.mark.parametrize(("u_sign", "e_sign", "least"), [(1, -1, 1.4956), (-1, 1, 2.6545),
                                                         (-1, -1, 1.8981)])
def test_other_sign_conventions_are_unstable_everywhere(u_sign, e_sign, least) -> None:
    radius = spectral_radius_grid(11, u_sign=u_sign, e_sign=e_sign)[2]
    assert np.min(radius) > 1
    assert np.min(radius) == pytest.approx(least, abs=1e-4)


# ------------------------------------------------------------------ linear loop, FMU injection


@pytest.mark.parametrize("plant", sorted(PLANTS))
def test_linear_loop_tracks_with_the_recommended_injection(plant, designs) -> None:
    r = reference_samples(1004)
    res = simulate_linear_loop(*PLANTS[plant], r, feedforward_filter(designs["plant", 4, 4]))
    assert len(res.t) == 1000 and res.t[0] == 0.0
    assert np.max(np.abs(res.e[res.t > 5])) < 1e-9
    early = np.max(np.abs(res.e[res.t < 2]))
    assert early == pytest.approx({"nominal": 0.017620, "heaviest": 0.052254}[plant], abs=1e-5)
    # injecting K1 itself is 8 (nominal) / 3 (heaviest) times worse
    res_K1 = simulate_linear_loop(*PLANTS[plant], r,
                                  feedforward_filter(designs["plant", 4, 4], "K1"))
    assert np.max(np.abs(res_K1.e[res_K1.t < 2])) > 2.5 * early
    assert np.max(np.abs(res_K1.e[res_K1.t > 5])) < 1e-9


def test_printed_K1_in_the_loop_and_the_first_sample_voltage(loop) -> None:
    r = reference_samples(1004)
    res = simulate_linear_loop(ALPHA_NOMINAL, BETA_NOMINAL, r, printed_feedforward_filter("K1"))
    # both sines start at t = 0: u[0] = Σ taps r[4 − j] ≈ 301·r[1] ≈ 23 V (±5 V available)
    assert res.u[0] == pytest.approx(K1_PRINTED.taps[:5] @ r[4::-1])
    assert res.u[0] == pytest.approx(23.164, abs=1e-3)
    assert np.argmax(np.abs(res.u)) == 0
    assert np.max(np.abs(res.e[res.t < 1])) == pytest.approx(0.12967, abs=1e-5)
    assert np.max(np.abs(res.e[res.t > 5])) < 1e-9
    # D_G K1 with the printed G's D_G (the pair the paper designed together) …
    res = simulate_linear_loop(ALPHA_NOMINAL, BETA_NOMINAL, r, printed_feedforward_filter())
    assert np.max(np.abs(res.e[res.t < 2])) == pytest.approx(0.018298, abs=1e-5)
    # … and with the computed D_G
    res = simulate_linear_loop(ALPHA_NOMINAL, BETA_NOMINAL, r,
                               compose_feedforward(K1_PRINTED, loop[1]))
    assert np.max(np.abs(res.e[res.t < 2])) == pytest.approx(0.036165, abs=1e-5)


def test_feedforward_filter_layout(designs) -> None:
    d = designs["plant", 4, 4]
    F = feedforward_filter(d)
    assert F.q == 4 and F.den[0] == 1.0 and len(F.taps) == 13 + 3
    np.testing.assert_allclose(F.taps, P.polymul(d.K1.taps, d.D_G))
    np.testing.assert_allclose(F.den, d.M)
    taps, den, q = feedforward_filter(d, "K1")
    np.testing.assert_allclose(taps, d.K1.taps)
    np.testing.assert_allclose(den, d.K1.den)
    assert q == d.q
    with pytest.raises(ValueError, match="structure"):
        feedforward_filter(d, "D_P")


def test_internal_model_realization_generates_one_over_phi_and_refuses_a_bad_phi() -> None:
    phi = internal_model(OMEGAS, TAU)
    A_R, B_R = internal_model_realization(phi)
    L = len(phi) - 1
    assert A_R.shape == (L, L) and B_R.shape == (L,)
    # x[i+1] = A_R x[i] + B_R e[i]: the last state's impulse response is the power series
    # of 1/φ_R(λ), h[k] = −Σ φ_j h[k−j] (closed form of the recursion, 1e-12 of rounding)
    x, seq = B_R.copy(), []
    for _ in range(12):
        seq.append(x[-1])
        x = A_R @ x
    h = [1.0]
    for k in range(1, 12):
        h.append(-sum(phi[j] * h[k - j] for j in range(1, min(k, L) + 1)))
    assert seq == pytest.approx(h, rel=1e-12, abs=1e-12)
    for bad in ([1.0], [2.0, 1.0], [[1.0, 1.0]]):
        with pytest.raises(ValueError, match=r"phi must be \[1"):
            internal_model_realization(np.array(bad))
