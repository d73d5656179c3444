"""Tier 1 (pure numerics): seed 001's sampled-data H∞ analysis by lifting (issue 18).

Every number asserted here is computed twice by independent means (exact lifting against
operator quadrature, closed forms, fast sampling, continuous-time norms, frequency sweeps);
the values pinned at the end are this module's own results, not the paper's.
"""

from __future__ import annotations

import cmath
import itertools
import math

import control
import numpy as np
import pytest
from scipy.linalg import expm

from twodof.studies.arm.preview_analysis import spectral_radius
from twodof.studies.arm.preview_design import (
    ALPHA_BOX,
    ALPHA_NOMINAL,
    BETA_BOX,
    BETA_NOMINAL,
    K2_PRINTED,
    TAU,
    K2Realization,
)
from twodof.studies.arm.sampled_data import (
    FAST_SAMPLING_N,
    SampledDataError,
    SampledDataPlant,
    arm_uncertainty,
    close_loop,
    continuous_hinf_norm,
    discrete_hinf_norm,
    equivalent_plant,
    fast_sampling_plant,
    generalized_plant,
    hinf_discretization,
    intersample_norm,
    lifted_norm,
    lifted_open_loop_norm,
    sampled_data_norm,
    scaled_small_gain,
    select_channels,
)


def _plant(A, B1, C1, tau, B2=None, D12=None) -> SampledDataPlant:
    A, B1, C1 = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (A, B1, C1))
    n = A.shape[0]
    B2 = np.zeros((n, 0)) if B2 is None else np.atleast_2d(B2)
    D12 = np.zeros((C1.shape[0], B2.shape[1])) if D12 is None else np.atleast_2d(D12)
    return SampledDataPlant(A=A, B1=B1, B2=B2, C1=C1, D12=D12, C2=np.zeros((0, n)),
                            A_R=np.zeros((0, 0)), B_R=np.zeros((0, 0)), C_R=np.zeros((0, 0)),
                            tau=tau)


@pytest.fixture(scope="module")
def norms():
    return sampled_data_norm(K2_PRINTED, Ns=FAST_SAMPLING_N)


# ------------------------------------------------------------------ eq. (1), (6)


def test_uncertainty_structure_reproduces_eq36_over_the_box() -> None:
    unc = arm_uncertainty()
    d_a, d_b = (ALPHA_BOX[1] - ALPHA_BOX[0]) / 2, (BETA_BOX[1] - BETA_BOX[0]) / 2
    for alpha, beta in itertools.product(ALPHA_BOX, BETA_BOX):
        G = np.diag([(beta - BETA_NOMINAL) / d_b, (alpha - ALPHA_NOMINAL) / d_a])
        np.testing.assert_allclose(unc.A_P + unc.Phi @ G @ unc.Psi_A,
                                   [[0, 1], [-beta, -alpha]], atol=1e-12)
        np.testing.assert_allclose(unc.B_P + unc.Phi @ G @ unc.Psi_B, [[0], [beta]],
                                   atol=1e-12)
    # β̄ = 52.1 is 0.05 above the midpoint: the heaviest corner needs |Γ_β| slightly > 1
    assert (BETA_BOX[0] - BETA_NOMINAL) / d_b == pytest.approx(-1.0029, abs=1e-4)
    mid = arm_uncertainty(nominal=None)
    assert mid.A_P[1, 0] == -(BETA_BOX[0] + BETA_BOX[1]) / 2


def test_generalized_plant_of_eq6() -> None:
    full, robust = generalized_plant("full"), generalized_plant("robust")
    assert (full.n, full.m, full.L) == (2, 1, 4)
    # v_a = [v (2); v_u (1); v_P (2)] continuous, v_R (4) discrete; condition (4): v alone
    assert full.C1.shape == (5, 2) and full.C_R.shape == (4, 4)
    assert robust.C1.shape == (2, 2) and robust.C_R.shape == (0, 4)
    np.testing.assert_array_equal(full.C1[:2], robust.C1)
    np.testing.assert_array_equal(full.D12[2], [1.0])          # Q_u^½
    np.testing.assert_array_equal(full.C1[3:], np.diag([1.0, 0.0]))  # Q_P^½
    np.testing.assert_array_equal(full.C_R, np.eye(4))         # Q_R^½
    # x_R⁺ = A_R x_R − B_R y: the companion matrix of φ_R (eq. 3) with e_R = r − y, r = 0
    P_e = equivalent_plant(robust)
    np.testing.assert_array_equal(P_e.A[:4, 4:], -robust.B_R @ robust.C2)


def test_invalid_arguments_raise_one_line_value_errors() -> None:
    with pytest.raises(SampledDataError, match="channel"):
        generalized_plant("both")
    with pytest.raises(SampledDataError, match="N must"):
        fast_sampling_plant(generalized_plant("robust"), 0)
    with pytest.raises(SampledDataError, match="positive semi-definite"):
        generalized_plant("full", Q_P=np.diag([1.0, -1.0]))
    plant = generalized_plant("robust")
    with pytest.raises(ValueError, match="intersample norm"):
        hinf_discretization(plant, 0.5 * intersample_norm(plant))


# ------------------------------------------------------------------ exact lifting


@pytest.mark.parametrize("gamma_factor", [1.2, 4.0])
def test_first_order_lifting_matches_the_closed_form(gamma_factor: float) -> None:
    # ẋ = −a x + b w, z = c x: H = [[−a, b²/γ²], [−c², a]] has H² = μ² I, μ² = a² − b²c²/γ²,
    # so e^{Hτ} = cosh(μτ) I + sinh(μτ)/μ H (real also for imaginary μ, i.e. γ < ‖G‖∞ = bc/a)
    a, b, c, tau = 2.0, 1.5, 0.8, 0.3
    plant = _plant([[-a]], [[b]], [[c]], tau)
    gamma = gamma_factor * intersample_norm(plant)
    d = hinf_discretization(plant, gamma)
    mu = cmath.sqrt(a * a - (b * c / gamma) ** 2)
    ch, sh = cmath.cosh(mu * tau).real, (cmath.sinh(mu * tau) / mu).real
    s22 = ch + a * sh
    # A_d = 1/Σ22, B_d² = γ²Σ12/Σ22 = b² sh/Σ22, C_d² = −Σ21/Σ22 = c² sh/Σ22
    # (expm of a 2×2 matrix of norm ≤ 1 is accurate to a few ulp)
    assert d.A[0, 0] == pytest.approx(1 / s22, rel=1e-12)
    assert d.B1[0, 0] ** 2 == pytest.approx(b * b * sh / s22, rel=1e-12)
    assert d.C1[0, 0] ** 2 == pytest.approx(c * c * sh / s22, rel=1e-12)
    assert (gamma < b * c / a) == (gamma_factor == 1.2)  # μ imaginary, then real


def test_first_order_intersample_norm_matches_the_closed_form() -> None:
    # Σ22(τ) = cos(ντ) + a sin(ντ)/ν = 0 at μ = iν: the largest singular value of D̂11 is
    # bc/√(a² + ν²) for the smallest root ν of tan(ντ) = −ν/a, ν ∈ (π/2τ, π/τ)
    from scipy.optimize import brentq

    a, b, c, tau = 2.0, 1.5, 0.8, 0.3
    nu = brentq(lambda v: math.cos(v * tau) + a * math.sin(v * tau) / v,
                math.pi / (2 * tau), math.pi / tau, xtol=1e-14)
    expected = b * c / math.hypot(a, nu)
    assert intersample_norm(_plant([[-a]], [[b]], [[c]], tau), rtol=1e-10) == pytest.approx(
        expected, rel=1e-9)


def _quadrature(plant: SampledDataPlant, gamma: float, N: int):
    """Discretize the lifted operators on an N-point midpoint grid, then loop-shift them.

    Kernel ``C_a e^{A_a(t−s)} B_a`` for ``s < t`` (its jump at ``t = s`` gets half weight on
    the diagonal): midpoint-rule accuracy O(h²).
    """
    A_a, B_a, C_a = plant.continuous_triplet(with_hold=True)
    h = plant.tau / N
    E, half = expm(A_a * h), expm(A_a * h / 2)
    powers = [np.eye(A_a.shape[0])]
    for _ in range(N):
        powers.append(E @ powers[-1])
    nz, nw = C_a.shape[0], B_a.shape[1]
    sq = math.sqrt(h)
    Bh = np.hstack([half @ powers[N - 1 - j] @ B_a for j in range(N)]) * sq
    Ch = np.vstack([C_a @ half @ powers[i] for i in range(N)]) * sq
    Dh = np.zeros((N * nz, N * nw))
    blocks = [C_a @ powers[k] @ B_a * h for k in range(N)]
    for i in range(N):
        Dh[i * nz:(i + 1) * nz, i * nw:(i + 1) * nw] = 0.5 * blocks[0]
        for j in range(i):
            Dh[i * nz:(i + 1) * nz, j * nw:(j + 1) * nw] = blocks[i - j]
    g2 = gamma**2
    Rz = np.linalg.inv(g2 * np.eye(N * nz) - Dh @ Dh.T)
    Rw = np.linalg.inv(g2 * np.eye(N * nw) - Dh.T @ Dh)
    Ad = powers[N] + Bh @ Dh.T @ Rz @ Ch
    return Ad, g2 * Bh @ Rw @ Bh.T, g2 * Ch.T @ Rz @ Ch, np.linalg.norm(Dh, 2)


def test_second_order_lifting_with_hold_matches_operator_quadrature() -> None:
    # a lightly damped oscillator with a held input and a feedthrough, γ near ‖D̂11‖ so the
    # γ-dependence is large; τ = 1 s spans most of a period
    plant = _plant([[0, 1], [-4, -0.4]], [[0], [1]], [[1, 0], [0, 0.5]], 1.0,
                   B2=[[0], [2]], D12=[[0], [1]])
    n = plant.n
    d11 = intersample_norm(plant, rtol=1e-9)
    gamma = 1.3 * d11
    d = hinf_discretization(plant, gamma)
    exact = (np.hstack([d.A, d.B2]), d.B1 @ d.B1.T,
             np.hstack([d.C1, d.D12]).T @ np.hstack([d.C1, d.D12]))
    errors = []
    for N in (200, 400):
        Ad, W, M, dnorm = _quadrature(plant, gamma, N)
        approx = (Ad[:n], W[:n, :n], M)
        errors.append([np.abs(x - y).max() / np.abs(y).max() for x, y in zip(approx, exact,
                                                                              strict=True)])
        assert dnorm == pytest.approx(d11, rel=1e-4)
    errors = np.array(errors)
    # midpoint quadrature: relative error ~ (h/τ)² ≈ 1e-5 at N = 200, a quarter at N = 400;
    # if the loop-shift formulas were wrong the error would not shrink
    assert np.all(errors[0] < 3e-5)
    np.testing.assert_allclose(errors[0] / errors[1], 4.0, rtol=0.05)


def test_lifting_tends_to_zoh_and_finite_horizon_gramians_as_gamma_grows() -> None:
    plant = generalized_plant("full")
    tau, n = plant.tau, plant.n
    d = hinf_discretization(plant, 1e7)
    A_a, B_a, C_a = plant.continuous_triplet(with_hold=True)
    k = A_a.shape[0]
    np.testing.assert_allclose(np.hstack([d.A, d.B2]), expm(A_a * tau)[:n], atol=1e-12)
    # Van Loan: expm([[−A, BBᵀ], [0, Aᵀ]] τ) gives the controllability Gramian on [0, τ]
    V = expm(np.block([[-A_a, B_a @ B_a.T], [np.zeros((k, k)), A_a.T]]) * tau)
    Wc = V[k:, k:].T @ V[:k, k:]
    V = expm(np.block([[-A_a.T, C_a.T @ C_a], [np.zeros((k, k)), A_a]]) * tau)
    Wo = V[k:, k:].T @ V[:k, k:]
    np.testing.assert_allclose(d.B1 @ d.B1.T, Wc[:n, :n], rtol=1e-9, atol=1e-18)
    M = np.hstack([d.C1, d.D12])
    np.testing.assert_allclose(M.T @ M, Wo, rtol=1e-9, atol=1e-15)


# ------------------------------------------------------------------ lifted vs continuous


@pytest.mark.parametrize("case", ["arm", "resonance"])
def test_lifted_open_loop_norm_equals_the_continuous_norm(case: str) -> None:
    if case == "arm":  # the continuous part of P_S with u = 0: w → [v; v_u; v_P]
        plant = generalized_plant("full")
        A, B, C, tau = plant.A, plant.B1, plant.C1, plant.tau
    else:  # a resonance above the Nyquist frequency π/τ: the lifted peak is aliased
        A, B, C, tau = np.array([[0, 1], [-900, -3]]), np.array([[0], [30]]), \
            np.array([[1, 0]]), 0.2
    lifted = lifted_open_loop_norm(A, B, C, tau)
    gain, omega = continuous_hinf_norm(A, B, C)
    # lifting is an isometry of L2, so the norms are equal; both are computed to ~1e-10
    # (bisection rtol 1e-10, ab13dd tol 1e-10): 1e-8 is that with margin
    assert lifted.gamma == pytest.approx(gain, rel=1e-8)
    # and a frequency sweep of C (jω − A)⁻¹ B, refined at its maximum, agrees
    swept, _ = _sweep_peak(lambda w: C @ np.linalg.solve(1j * w * np.eye(len(A)) - A, B),
                           np.linspace(0, 4 * max(omega, 1.0), 4001))
    assert swept == pytest.approx(gain, rel=1e-9)
    # the lifted frequency is the continuous one folded into [0, π/τ]
    folded = abs((omega + math.pi / tau) % (2 * math.pi / tau) - math.pi / tau)
    assert lifted.omega == pytest.approx(folded, abs=1e-3 * math.pi / tau)
    if case == "resonance":
        assert omega > math.pi / tau


def test_discrete_hinf_norm_against_a_sweep_and_python_control() -> None:
    plant = generalized_plant("robust")
    A, B, C, D = close_loop(fast_sampling_plant(plant, 4), K2_PRINTED)
    gain, omega = discrete_hinf_norm(A, B, C, D, TAU)
    sys = control.ss(A, B, C, D, TAU)
    # python-control's bisection on the Hamiltonian of the bilinear transform (no slycot;
    # its imaginary-axis test np.isclose(·, 0) limits it to ~1e-7)
    assert control.norm(sys, p="inf", method="scipy", tol=1e-9) == pytest.approx(gain,
                                                                                  rel=1e-6)
    eye = np.eye(A.shape[0])
    swept, at = _sweep_peak(
        lambda w: C @ np.linalg.solve(np.exp(1j * w * TAU) * eye - A, B) + D,
        np.linspace(0, math.pi / TAU, 4001))
    # the refined sweep is a gain at a frequency, so a lower bound; a smooth maximum is
    # found to ~1e-12 by the 1-D refinement
    assert swept <= gain * (1 + 1e-12)
    assert swept == pytest.approx(gain, rel=1e-10)
    assert at == pytest.approx(omega, abs=1e-2)


def _sweep_peak(G, grid: np.ndarray) -> tuple[float, float]:
    """Max of σ_max(G(ω)) on a grid, refined by a bounded 1-D search around the best point."""
    from scipy.optimize import minimize_scalar

    def sigma(w: float) -> float:
        return float(np.linalg.norm(G(w), 2))

    values = np.array([sigma(w) for w in grid])
    k = int(np.argmax(values))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    best = minimize_scalar(lambda w: -sigma(w), bounds=(lo, hi), method="bounded",
                           options={"xatol": 1e-10})
    return max(-best.fun, values[k]), float(best.x)


def test_intersample_norm_is_the_fast_sampled_d11(norms) -> None:
    plant = generalized_plant("robust")
    _, _, _, dnorm = _quadrature(plant, 1.0, 200)
    # midpoint quadrature of the within-period operator, O((h/τ)²) = 2.5e-5 relative; the
    # grid bisection is run to rtol 1e-6
    assert norms.robust.intersample == pytest.approx(dnorm, rel=1e-4)


# ------------------------------------------------------------------ the printed K2


@pytest.mark.parametrize("channel", ["robust", "full"])
def test_fast_sampling_converges_to_the_exact_lifting_as_n_squared(norms, channel) -> None:
    result = getattr(norms, channel)
    exact = result.exact.gamma
    Ns = sorted(result.fast)
    errors = np.array([exact - result.fast[N].gamma for N in Ns])
    # from below and monotonically: the fast-sampled loop is the exact one with w restricted
    # to piecewise constants and z read at N points (not a bound in general: checked here)
    assert np.all(errors > 0) and np.all(np.diff(errors) < 0)
    # second order: doubling N quarters the error (measured ratios 3.96–4.34 for N = 10…80)
    np.testing.assert_allclose(errors[:-1] / errors[1:], 4.0, rtol=0.15)
    # the Richardson estimate (4γ_2N − γ_N)/3 from N = 40, 80 is ≥ 5x closer than γ_80
    g40, g80 = result.fast[40].gamma, result.fast[80].gamma
    assert abs((4 * g80 - g40) / 3 - exact) < 0.2 * (exact - g80)
    # |exact − γ_80| within its convergence error estimate (γ_80 − γ_40)/3 (+ 50 %)
    assert exact - g80 <= 0.5 * (g80 - g40)
    for N in (40, 80):
        assert result.fast[N].omega == pytest.approx(result.exact.omega, abs=0.5)


def test_printed_k2_condition_4_and_full_channel(norms) -> None:
    r, f = norms.robust, norms.full
    # our own results, pinned (exact lifting, bisection rtol 1e-9): condition (4) is
    # violated by inter-sample behaviour; the full channel of eq. (5) is above 1 too
    assert r.exact.gamma == pytest.approx(1.5653079, rel=1e-6)
    assert r.exact.omega == pytest.approx(213.0, abs=0.1)
    assert f.exact.gamma == pytest.approx(2.1208225, rel=1e-6)
    assert f.exact.omega == pytest.approx(28.0, abs=0.1)
    assert r.sample_points.gamma == pytest.approx(1.2107848, rel=1e-6)
    assert norms.spectral_radius < 1.0
    # the nominal loop is the one preview.py analyses
    assert norms.spectral_radius == pytest.approx(spectral_radius(ALPHA_NOMINAL, BETA_NOMINAL),
                                                  rel=1e-12)
    # the robust channel is a block of the full one; both exceed the within-period norm
    assert r.exact.gamma <= f.exact.gamma
    assert r.intersample < r.exact.gamma and f.intersample < f.exact.gamma


def test_condition_4_has_the_factor_sqrt2_of_the_equal_columns_of_phi(norms) -> None:
    # Φ = [[0, 0], [1, 1]]: w enters as w_β + w_α, so ‖w → v‖ = √2 ‖w_β → v‖ exactly
    robust = generalized_plant("robust")
    beta_in = select_channels(robust, w=[0])
    assert math.sqrt(2) * lifted_norm(beta_in).gamma == pytest.approx(norms.robust.exact.gamma,
                                                                      rel=1e-8)
    assert math.sqrt(2) * lifted_norm(beta_in, method="fast", N=1).gamma == pytest.approx(
        norms.robust.sample_points.gamma, rel=1e-9)
    # the single β channel w_β → v_β: below 1 at the sampling instants, above 1 in between
    siso = select_channels(robust, w=[0], z=[0])
    at_samples = lifted_norm(siso, method="fast", N=1)
    exact = lifted_norm(siso)
    assert at_samples.gamma == pytest.approx(0.8550853, rel=1e-6)
    assert exact.gamma == pytest.approx(1.1062482, rel=1e-6)
    fast80 = lifted_norm(siso, method="fast", N=80)
    assert 0 < exact.gamma - fast80.gamma < 1e-4


def test_equivalent_plant_at_gamma_1_decides_the_paper_test() -> None:
    # the paper's test ‖P_e ∗ K2‖∞ < 1 at γ = 1: fails for the printed K2, for both channels,
    # consistently with the bisection (γ* > 1); at γ = 2.5 > γ* it passes
    for channel, passes_at in (("robust", 1.6), ("full", 2.2)):
        plant = generalized_plant(channel)
        for gamma, expected in ((1.0, False), (passes_at, True)):
            A, B, C, D = close_loop(equivalent_plant(plant, gamma), K2_PRINTED)
            assert max(abs(np.linalg.eigvals(A))) < 1
            assert (discrete_hinf_norm(A, B, C, D, TAU)[0] < gamma) is expected


def test_unstabilizing_k2_gives_an_infinite_norm() -> None:
    flipped = K2Realization(A=K2_PRINTED.A, B=K2_PRINTED.B, C=-K2_PRINTED.C, D=-K2_PRINTED.D)
    plant = generalized_plant("robust")
    assert lifted_norm(plant, flipped).gamma == math.inf
    assert lifted_norm(plant, flipped, method="fast", N=10).gamma == math.inf


def test_scaled_small_gain_is_below_condition_4_but_still_above_one(norms) -> None:
    result, d = scaled_small_gain(K2_PRINTED, rtol=1e-7)
    # d = 1 is condition (4) itself, so the minimum over d is at most that
    assert result.gamma <= norms.robust.exact.gamma
    assert result.gamma == pytest.approx(1.14257, rel=1e-4)
    assert d == pytest.approx(0.182, rel=0.05)
    assert result.gamma > 1.0
