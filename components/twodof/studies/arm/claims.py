"""Claims about seed 001: She, Xin & Ohyama, DC-motor arm robot, optimal preview tracking.

Every result the seed-001 page states, computed: the injection of the feedforward and what
it costs, the printed K2 against condition (4) and eq. (5) (exact lifting, fast sampling),
the stability over the α/β box, the internal model, Theorem 2's J and K1 against the
printed ones, the synthesis of K2 (full order, first order, the weight on ``x_R``, the
scaled small-gain test, the whole design chain for both K2), the co-simulated scenarios
``arm_fig5``, ``arm_fadein``, ``arm_no_preview`` and ``arm_k2``, and the errata.

The design figures come from :mod:`twodof.studies.arm.preview_design`,
:mod:`~twodof.studies.arm.preview_analysis`, :mod:`~twodof.studies.arm.sampled_data`,
:mod:`~twodof.studies.arm.k2_synthesis` and :mod:`~twodof.studies.arm.k2_comparison` directly (no
FMU). The expensive computations are cached in this module and shared by the claims that
read them: the printed K2's sampled-data norms with fast sampling (N = 10 … 80), the whole
chain of :func:`~twodof.studies.arm.k2_comparison.compare_k2` (which synthesizes the first-order
K2 once, :func:`~twodof.studies.arm.k2_synthesis.synthesized_k2`), the regularized full-order
levels and the α/β grids.

Two findings of the synthesis are left to ``tests/test_k2_synthesis.py`` and not claimed
here, because one evaluation of them costs more than all of seed 001 together: the
first-order search along the weights ``Q_R = q·I`` (warm-started from the previous
weight; non-convex, its result depends on the BLAS threading), and the multistart. The
weight trade-off below is the full-order level at each weight.

The scenarios' metrics are read as ``<case>.<metric>``; ``max_abs_error`` is the error at
the sampling points after 2 s, ``overall_*`` is over the whole run.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from twodof.claims.record import Claim, Runs, Values, relative_difference
from twodof.models.arm import encoder_resolution
from twodof.studies.arm import preview_analysis as pa
from twodof.studies.arm import preview_design as pv

if TYPE_CHECKING:
    from twodof.results.run_result import Result
    from twodof.studies.arm.k2_comparison import K2Figures
    from twodof.studies.arm.k2_synthesis import FullOrderLevel
    from twodof.studies.arm.sampled_data import SampledDataNorms

__all__ = ["CLAIMS"]

_P = np.polynomial.polynomial

#: One arm-angle count of the 16-cycle encoder with x4 decoding behind the 64.8:1 gear [rad].
_COUNT_X4 = encoder_resolution(16, 64.8, 4)
#: The ±5 V amplifier of Section 5 [V].
_U_MAX = 5.0
#: Internal-model weights ``Q_R = q·I`` of the trade-off (q = 1 is the paper's).
_WEIGHTS = (0.1, 0.01, 1e-3, 1e-4)
#: Grid points per axis of the α/β box (corners included).
_GRID = 21


# --------------------------------------------------------------------------- shared, cached


@functools.cache
def _design(p: int, q: int, source: str = "plant", beta: float = pv.BETA_NOMINAL
            ) -> pv.PreviewDesign:
    """Theorem 2 from eq. (36) (``"plant"``) or from the printed G (``"printed_G"``)."""
    if source == "printed_G":
        return pv.design_from_printed_G(p, q)
    return pv.design_from_plant(p, q, beta=beta)


@functools.cache
def _local_loops() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``(N_G, D_G)`` of eq. (36) with ``1 −`` and ``1 +``, and the printed G (normalized)."""
    N_P, D_P = pv.zoh_plant()
    return {"minus": pv.local_loop(pv.K2P_PRINTED, N_P, D_P, sign=+1),
            "plus": pv.local_loop(pv.K2P_PRINTED, N_P, D_P, sign=-1),
            "printed": pv.printed_local_loop()}


@functools.cache
def _box(u_sign: int = 1, e_sign: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Spectral radius of the printed K2's loop on the α/β grid, one sign convention."""
    return pa.spectral_radius_grid(_GRID, u_sign=u_sign, e_sign=e_sign)


@functools.cache
def _norms() -> SampledDataNorms:
    """Return the printed K2's condition (4) and eq. (5) (exact lifting, fast sampling)."""
    from twodof.studies.arm.sampled_data import sampled_data_norm

    return sampled_data_norm(pv.K2_PRINTED)


@functools.cache
def _comparison() -> dict[str, K2Figures]:
    """Return the whole seed-001 chain for the printed and the synthesized K2."""
    from twodof.studies.arm.k2_comparison import compare_k2

    return compare_k2()


@functools.cache
def _full_order() -> tuple[FullOrderLevel, ...]:
    """Regularized full-order levels for ε = 1e-3 … 1e-6 (the paper's weights)."""
    from twodof.studies.arm.k2_synthesis import full_order_levels

    return tuple(full_order_levels())


@functools.cache
def _weight_level(q: float) -> float:
    """Full-order level (ε = 1e-6) with the internal-model weight ``Q_R = q·I``."""
    from twodof.studies.arm.k2_synthesis import full_order_level
    from twodof.studies.arm.sampled_data import generalized_plant

    L = len(pv.internal_model(pv.OMEGAS, pv.TAU)) - 1
    return full_order_level(generalized_plant("full", Q_R=q * np.eye(L)), 1e-6).gamma


def _design_with_gain(k: float, p: int, q: int) -> pv.PreviewDesign:
    """Theorem 2 for the plant of eq. (36) with its gain multiplied by ``k``."""
    phi = pv.internal_model(pv.OMEGAS, pv.TAU)
    N_P, D_P = pv.zoh_plant()
    N2K, D2K = pv.controller_polynomials(pv.K2_PRINTED)
    N_G, D_G = pv.local_loop((N2K, D2K), k * N_P, D_P, sign=+1)
    r_bar = pv.initial_function(pv.reference_samples(len(phi)), phi)
    return pv.design_preview(N_G, D_G, D2K, phi, r_bar, p, q)


def _metric(result: Result, key: str) -> float:
    return float(result.metric_values[key])


def _diverged(result: Result, case: str) -> float:
    return float(result.metric_values[f"{case}.status"] == "diverged")


def _frame_max(result: Result, case: str, signal: str, after: float = -math.inf) -> float:
    frame: Any = result.frames[case]
    late = frame["time"] >= after
    if signal == "error":
        return float((frame["r"] - frame["plant.y"])[late].abs().max())
    return float(frame[signal][late].abs().max())


def _max_rel(a: np.ndarray, b: np.ndarray) -> float:
    """``max |a − b| / max |b|``."""
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(b)))


# --------------------------------------------------------------------------- design


def _injection(runs: Runs) -> dict[str, float]:
    d = _design(4, 4)
    r = pv.reference_samples(1004)
    out: dict[str, float] = {}
    for start, tag in ((0, "cold"), (-d.q, "preview")):
        for structure, name in (("DG_K1", "dg"), ("K1", "k1")):
            loop = pa.simulate_linear_loop(pv.ALPHA_NOMINAL, pv.BETA_NOMINAL, r,
                                           pv.feedforward_filter(d, structure), start=start)
            out[f"{name}_{tag}"] = float(np.max(np.abs(loop.e[loop.t < 1.0])))
            out[f"{name}_{tag}_late"] = float(np.max(np.abs(loop.e[loop.t > 5.0])))
    out["ratio_cold"] = out["k1_cold"] / out["dg_cold"]
    out["ratio_preview"] = out["k1_preview"] / out["dg_preview"]
    return out


def _cancellation(runs: Runs) -> dict[str, float]:
    fig5 = runs("arm_fig5")
    return {"u_fb": _frame_max(fig5, "nominal", "controller.u_fb"),
            "u_ff": _frame_max(fig5, "nominal", "controller.u_ff"),
            "u_late": _metric(fig5, "nominal.peak_effort"),
            "k2p": float(pv.K2P_PRINTED.D[0])}


_DESIGN = (
    Claim(
        key="arm.injection_dg_k1", topic="design",
        paper="Eq. (8): y = N_G·K1·r, G = N_G/D_G the local loop of K2P and the plant; the "
              "paper does not say where K1's output enters the loop",
        verdict="beyond the paper", compute=_injection,
        finding="With u = K2P·y + v, injecting F = D_G·K1 gives y = N_G·K1·r; injecting K1 "
                "itself tracks {ratio_cold:.1f}× worse (max |e| in the first second "
                "{k1_cold:.4f} against {dg_cold:.4f} rad, nominal, cold start at t = 0, "
                "linear loop), {ratio_preview:.1f}× with the preview acting from t = −qτ",
        criterion="K1 injected alone has at least 5× the first-second error of D_G·K1 from "
                  "both starts, and both leave < 1e-9 rad after 5 s (the internal model "
                  "removes the error either way: only the transient differs)",
        holds=lambda v: (min(v["ratio_cold"], v["ratio_preview"]) > 5.0
                         and max(v["dg_cold_late"], v["k1_cold_late"], v["dg_preview_late"],
                                 v["k1_preview_late"]) < 1e-9),
    ),
    Claim(
        key="arm.feedforward_cancellation", topic="design",
        paper="K2P = {k2p:.1f} V/rad on y (the printed K2); the feedforward is v = F·r",
        verdict="beyond the paper", compute=_cancellation, scenarios=("arm_fig5",),
        finding="F = D_G·K1 carries the cancellation of K2P's gain on y: in arm_fig5 "
                "(nominal) u_fb and u_ff swing ±{u_fb:.0f} V and ±{u_ff:.0f} V and cancel to "
                "the {u_late:.2f} V (peak after 2 s) that drives the plant",
        criterion="both components' peaks exceed 100× the applied voltage's peak after the "
                  "2 s transient (a cancellation, not a small correction)",
        holds=lambda v: min(v["u_fb"], v["u_ff"]) > 100 * v["u_late"],
    ),
)


# --------------------------------------------------------------------------- condition (4)


def _condition4(runs: Runs) -> dict[str, float]:
    robust = _norms().robust
    return {"gamma": robust.exact.gamma, "omega": robust.exact.omega,
            "fast80": robust.fast[80].gamma,
            "fast_rel": abs(relative_difference(robust.fast[80].gamma, robust.exact.gamma))}


def _at_samples(runs: Runs) -> dict[str, float]:
    robust = _norms().robust
    return {"samples": robust.sample_points.gamma, "exact": robust.exact.gamma}


def _eq5_printed(runs: Runs) -> dict[str, float]:
    full = _norms().full
    return {"gamma": full.exact.gamma, "omega": full.exact.omega,
            "fast_rel": abs(relative_difference(full.fast[80].gamma, full.exact.gamma))}


def _fast_sampling(runs: Runs) -> dict[str, float]:
    norms = _norms()
    out: dict[str, float] = {}
    for channel in ("robust", "full"):
        result = getattr(norms, channel)
        Ns = sorted(result.fast)
        errors = np.array([result.exact.gamma - result.fast[N].gamma for N in Ns])
        ratios = errors[:-1] / errors[1:]
        out[f"{channel}_err80"] = float(result.exact.gamma - result.fast[80].gamma)
        out[f"{channel}_min_error"] = float(np.min(errors))
        out[f"{channel}_decreasing"] = float(np.all(np.diff(errors) < 0))
        out[f"{channel}_ratio_min"] = float(np.min(ratios))
        out[f"{channel}_ratio_max"] = float(np.max(ratios))
    out["n_min"], out["n_max"] = float(min(norms.robust.fast)), float(max(norms.robust.fast))
    return out


def _box_stability(runs: Runs) -> dict[str, float]:
    alphas, betas, radius = _box()
    i, j = np.unravel_index(int(np.argmax(radius)), radius.shape)
    return {"max": float(radius[i, j]), "alpha": float(alphas[i]), "beta": float(betas[j]),
            "nominal": pa.spectral_radius(pv.ALPHA_NOMINAL, pv.BETA_NOMINAL),
            "n": float(_GRID), "condition4": _norms().robust.exact.gamma}


_CONDITION4 = (
    Claim(
        key="arm.condition4_printed_k2", topic="condition (4)",
        paper="The printed K2 satisfies the small-gain condition (4), ‖w → v‖ < 1, which "
              "proves robust stability over the α/β box",
        verdict="not reproduced", compute=_condition4,
        finding="‖w → v‖ of the sampled-data loop (exact lifting) is {gamma:.3f}, peak at "
                "{omega:.1f} rad/s; fast sampling with N = 80 gives {fast80:.4f}",
        criterion="the exact norm exceeds 1 by more than 10 %, far beyond the bisection's "
                  "1e-9 and the fast-sampling check, which agrees within 1e-4 relative "
                  "({fast_rel:.1e})",
        holds=lambda v: v["gamma"] > 1.1 and v["fast_rel"] < 1e-4,
    ),
    Claim(
        key="arm.condition4_at_samples", topic="condition (4)",
        paper="Condition (4) on the sampled-data loop (the paper gives no discrete-time "
              "figure)",
        verdict="beyond the paper", compute=_at_samples,
        finding="At the sampling instants alone (w held over a period, v read at iτ) "
                "‖w → v‖ is {samples:.2f}: above 1 too; the inter-sample behaviour raises "
                "it to {exact:.3f}",
        criterion="the sampling-instant norm exceeds 1 by more than 10 % and lies below the "
                  "exact lifted norm (a restriction of the inputs and the outputs)",
        holds=lambda v: 1.1 < v["samples"] < v["exact"],
    ),
    Claim(
        key="arm.eq5_printed_k2", topic="condition (4)",
        paper="K2 solves the sampled-data H∞ problem of eq. (5): ‖P_S ∗ K2‖∞ < 1",
        verdict="not reproduced", compute=_eq5_printed,
        finding="‖P_S ∗ K2‖ (the full channel w → v_a, exact lifting) is {gamma:.3f}, peak "
                "at {omega:.0f} rad/s",
        criterion="the exact norm exceeds 1 by more than 10 %, and fast sampling (N = 80) "
                  "agrees within 1e-4 relative ({fast_rel:.1e})",
        holds=lambda v: v["gamma"] > 1.1 and v["fast_rel"] < 1e-4,
    ),
    Claim(
        key="arm.fast_sampling_convergence", topic="condition (4)",
        paper="Steps 1–3 (lifting to the equivalent discrete plant P_e); no check of it",
        verdict="beyond the paper", compute=_fast_sampling,
        finding="Fast sampling (N = {n_min:.0f} … {n_max:.0f}) converges to the exact lifted "
                "norms from below at second order: doubling N divides the error by "
                "{robust_ratio_min:.2f}–{robust_ratio_max:.2f} (condition 4) and "
                "{full_ratio_min:.2f}–{full_ratio_max:.2f} (full channel); error at N = 80 "
                "{robust_err80:.1e} and {full_err80:.1e}",
        criterion="for both channels every fast-sampled norm is below the exact one, the "
                  "error falls monotonically and each doubling of N divides it by 4 ± 15 % "
                  "(second order)",
        holds=lambda v: all(v[f"{c}_min_error"] > 0 and v[f"{c}_decreasing"] == 1.0
                            and v[f"{c}_ratio_min"] >= 3.4 and v[f"{c}_ratio_max"] <= 4.6
                            for c in ("robust", "full")),
    ),
    Claim(
        key="arm.box_stability", topic="condition (4)",
        paper="The printed K2 stabilizes the arm for every α ∈ [4.17, 8.33], "
              "β ∈ [34.7, 69.4]",
        verdict="reproduced", compute=_box_stability,
        finding="Spectral radius of the sampled loop < 1 on the whole {n:.0f} × {n:.0f} grid "
                "(corners included): max {max:.4f} at ({alpha:.2f}, {beta:.1f}), nominal "
                "{nominal:.4f}. So the loop is stable although condition (4) is "
                "{condition4:.3f}: (4) is sufficient, not necessary",
        criterion="the largest spectral radius on the grid is below 1 (every frozen plant of "
                  "the box is stable)",
        holds=lambda v: v["max"] < 1.0,
    ),
)


# --------------------------------------------------------------------------- J and K1


def _internal_model(runs: Runs) -> dict[str, float]:
    phi = pv.internal_model(pv.OMEGAS, pv.TAU)
    out = {f"phi{j}": float(phi[j]) for j in range(1, 5)}
    out["minus1"], out["minus3"] = -out["phi1"], -out["phi3"]  # printed with "−"
    return out


def _residual(runs: Runs) -> dict[str, float]:
    r = pv.reference_samples(2000)  # 20 s
    full = pv.annihilation_residual(pv.internal_model(pv.OMEGAS, pv.TAU), r)
    printed = pv.annihilation_residual(pv.PHI_PRINTED, r)
    return {"full": float(np.max(np.abs(full))), "printed": float(np.max(np.abs(printed))),
            "r_max": float(np.max(np.abs(r))), "seconds": 2000 * pv.TAU}


def _minimizer(runs: Runs) -> dict[str, float]:
    out: dict[str, float] = {}
    for p, q in ((4, 0), (4, 4)):
        d = _design(p, q)
        A = np.vstack([d.Theta, d.rho * d.Xi])
        b = np.concatenate([d.E_star, -d.rho * d.dU_star])
        k_ls = np.linalg.lstsq(A, b, rcond=None)[0]
        e, du = pv.transient_sequences(d, pv.reference_samples(300))
        out[f"ls_{p}{q}"] = _max_rel(d.k_tilde, k_ls)
        out[f"seq_{p}{q}"] = abs(relative_difference(float(e @ e + d.rho**2 * du @ du),
                                                     d.J_min))
    out["ls"] = max(out["ls_40"], out["ls_44"])
    out["seq"] = max(out["seq_40"], out["seq_44"])
    return out


def _j_value(which: str) -> Callable[[Runs], dict[str, float]]:
    """compute() for J_M (``"J_M"``), J_min (4, 0) (``"40"``) or J_min (4, 4) (``"44"``)."""
    def get(d: pv.PreviewDesign) -> float:
        return float(d.J_M if which == "J_M" else d.J_min)

    pq = (4, 0) if which == "40" else (4, 4)
    printed = pv.J_M_PRINTED if which == "J_M" else pv.J_MIN_PRINTED[pq]

    def compute(runs: Runs) -> dict[str, float]:
        plant, from_G = get(_design(*pq)), get(_design(*pq, source="printed_G"))
        beta_effect = abs(relative_difference(get(_design(*pq, beta=52.05)), plant))
        return {"plant": plant, "printed_G": from_G, "paper": printed,
                "d_plant": relative_difference(plant, printed),
                "d_G": relative_difference(from_G, printed),
                "beta_effect": beta_effect, "margin": max(0.01, 2 * beta_effect)}

    return compute


_J_CRITERION = ("both differ from the printed value by more than {margin:.1%}: at least 1 % "
                "and twice the largest model ambiguity (β̄ = 52.05, the box's midpoint, "
                "instead of 52.1 moves the eq.-(36) value by {beta_effect:.2%})")


def _j_holds(v: Values) -> bool:
    return min(abs(v["d_plant"]), abs(v["d_G"])) > v["margin"]


def _k1_coefficients(runs: Runs) -> dict[str, float]:
    out: dict[str, float] = {}
    for source, tag in (("plant", "p"), ("printed_G", "g")):
        taps = _design(4, 4, source=source).K1.taps
        rel = (taps[:4] - pv.K1_PRINTED.taps[:4]) / np.abs(pv.K1_PRINTED.taps[:4])
        for j in range(4):
            out[f"{tag}{j}"] = float(taps[j])
        out[f"{tag}_worst"] = float(np.max(np.abs(rel)))
    return out


def _k1_denominator(runs: Runs) -> dict[str, float]:
    d = _design(4, 4)
    return {"den1": float(d.K1.den[1]), "d2k1": float(d.D_2K[1]),
            "den_len": float(len(d.K1.den)),
            "dev": float(np.max(np.abs(d.K1.den - pv.K1_PRINTED.den)))}


def _printed_g(runs: Runs) -> dict[str, float]:
    from scipy.optimize import minimize_scalar

    loops = _local_loops()
    N_Gp, D_Gp = loops["printed"]
    N_G = loops["minus"][0]
    k = pv.equivalent_plant_gain(N_Gp, D_Gp)
    N_P, D_P = pv.zoh_plant()

    def misfit(N: np.ndarray, D: np.ndarray) -> float:
        N, D = N / D[0], D / D[0]
        return max(float(np.linalg.norm(N - N_Gp) / np.linalg.norm(N_Gp)),
                   float(np.linalg.norm(D - D_Gp) / np.linalg.norm(D_Gp)))

    def beta_cost(beta: float) -> float:
        return misfit(*pv.local_loop(pv.K2P_PRINTED, *pv.zoh_plant(pv.ALPHA_NOMINAL, beta)))

    beta_fit = float(minimize_scalar(beta_cost, bounds=(40.0, 60.0), method="bounded",
                                     options={"xatol": 1e-6}).x)
    ratios = N_Gp[1:] / N_G[1:]
    return {"k": k, "k_beta": k * pv.BETA_NOMINAL, "beta_fit": beta_fit,
            "ratio_min": float(np.min(ratios)), "ratio_max": float(np.max(ratios)),
            "misfit_k": misfit(*pv.local_loop(pv.K2P_PRINTED, k * N_P, D_P)),
            "misfit_1": misfit(*loops["minus"])}


def _reference_gain(runs: Runs) -> dict[str, float]:
    loops = _local_loops()
    plant = np.abs(pv.reference_gain(loops["minus"][0], pv.K1_PRINTED))
    printed = np.abs(pv.reference_gain(loops["printed"][0], pv.K1_PRINTED))
    ours = np.abs(pv.reference_gain(loops["minus"][0], _design(4, 4).K1) - 1)
    return {"plant_min": float(np.min(plant)), "plant_max": float(np.max(plant)),
            "printed_min": float(np.min(printed)), "printed_max": float(np.max(printed)),
            "ours": float(np.max(ours))}


def _monotone(runs: Runs) -> dict[str, float]:
    J = np.array([[_design(p, q).J_min for q in range(7)] for p in range(7)])
    return {"in_p": float(np.all(np.diff(J, axis=0) <= 1e-9 * J[1:])),
            "in_q": float(np.all(np.diff(J, axis=1) <= 1e-9 * J[:, 1:])),
            "q_gain": float(J[4, 0] / J[4, 4]), "p_gain": float(J[0, 4] / J[4, 4]),
            "j04": float(J[0, 4]), "j40": float(J[4, 0]), "j44": float(J[4, 4])}


_J_AND_K1 = (
    Claim(
        key="arm.internal_model", topic="J and K1",
        paper="Eq. (37): φ_R = 1 − 3.9966λ + 5.9932λ² − 3.9966λ³ + λ⁴",
        verdict="reproduced", compute=_internal_model,
        finding="φ_R from the two reference frequencies at full precision: 1 − "
                "{minus1:.8f}λ + {phi2:.8f}λ² − {minus3:.8f}λ³ + {phi4:.0f}λ⁴",
        criterion="rounded to the printed 4 decimals, every coefficient equals eq. (37)'s",
        holds=lambda v: (v["minus1"] > 0 and v["minus3"] > 0 and v["phi2"] > 0
                         and all(round(v[f"phi{j}"], 4) == c for j, c in
                                 ((1, -3.9966), (2, 5.9932), (3, -3.9966), (4, 1.0)))),
    ),
    Claim(
        key="arm.internal_model_residual", topic="J and K1",
        paper="1/φ_R generates the reference: φ_R·r = 0 on the samples (eq. 2)",
        verdict="beyond the paper", compute=_residual,
        finding="Full-precision φ_R leaves a residual of {full:.1e} rad on the sampled "
                "reference over {seconds:.0f} s (the printed eq. (37): {printed:.2e} rad)",
        criterion="the full-precision residual is below 1e-12 of the reference's amplitude "
                  "(rounding of the samples, ~ulp × Σ|φ_j|) and over 1e6 times below the "
                  "printed φ_R's",
        holds=lambda v: v["full"] < 1e-12 * v["r_max"] and v["printed"] > 1e6 * v["full"],
    ),
    Claim(
        key="arm.theorem2_minimizer", topic="J and K1",
        paper="Theorem 2: k̃ = F1⁻¹F2 minimizes J of eq. (26); J_min by eq. (35)",
        verdict="reproduced", compute=_minimizer,
        finding="With eq. (30)'s sign corrected, the minimizer equals a least-squares solve "
                "of eq. (26) to {ls:.1e} (relative) and J recomputed from the time-domain e "
                "and Δu_W sequences equals J_min to {seq:.1e}, for (p, q) = (4, 0) and (4, 4)",
        criterion="the minimizers agree to 1e-12 and J to 1e-10 relative (rounding of the "
                  "normal equations and of the convolutions)",
        holds=lambda v: v["ls"] < 1e-12 and v["seq"] < 1e-10,
    ),
    Claim(
        key="arm.j_m", topic="J and K1",
        paper="J_M = {paper:.0f} (ρ = 1)",
        verdict="not reproduced", compute=_j_value("J_M"),
        finding="From eq. (36) at full precision {plant:.2f} ({d_plant:+.1%}); from the "
                "printed G {printed_G:.2f} ({d_G:+.1%})",
        criterion=_J_CRITERION, holds=_j_holds,
    ),
    Claim(
        key="arm.j_min_4_0", topic="J and K1",
        paper="J_min = {paper:.1f} for p = 4, q = 0",
        verdict="not reproduced", compute=_j_value("40"),
        finding="From eq. (36) {plant:.2f} ({d_plant:+.1%}); from the printed G "
                "{printed_G:.2f} ({d_G:+.1%})",
        criterion=_J_CRITERION, holds=_j_holds,
    ),
    Claim(
        key="arm.j_min_4_4", topic="J and K1",
        paper="J_min = {paper:.3f} for p = 4, q = 4",
        verdict="not reproduced", compute=_j_value("44"),
        finding="From eq. (36) {plant:.4f} ({d_plant:+.1%}); from the printed G "
                "{printed_G:.4f} ({d_G:+.1%})",
        criterion=_J_CRITERION, holds=_j_holds,
    ),
    Claim(
        key="arm.k1_coefficients", topic="J and K1",
        paper="K1 numerator (p = q = 4), z⁴ … z¹: 12.82, −15.57, −4.591, 301.0",
        verdict="not reproduced", compute=_k1_coefficients,
        finding="From eq. (36): {p0:.2f}, {p1:.2f}, {p2:.3f}, {p3:.2f}; from the printed G: "
                "{g0:.2f}, {g1:.2f}, {g2:.3f}, {g3:.2f} (largest relative difference "
                "{p_worst:.0%} and {g_worst:.0%})",
        criterion="from both sources some of the four leading coefficients differs from the "
                  "printed one by more than 10 % (the design's own rounding is ~1e-12)",
        holds=lambda v: min(v["p_worst"], v["g_worst"]) > 0.10,
    ),
    Claim(
        key="arm.k1_denominator", topic="J and K1",
        paper="K1 = N_K1/(1 + 0.7548λ)",
        verdict="reproduced", compute=_k1_denominator,
        finding="Denominator 1 + {den1:.4f}λ, equal to D_2K = 1 + {d2k1:.4f}λ (the common "
                "factor M of Theorem 2), from eq. (36) and from the printed G alike",
        criterion="the computed denominator is first order and equals the printed "
                  "1 + 0.7548λ to 1e-12",
        holds=lambda v: v["den_len"] == 2 and v["dev"] < 1e-12 and v["den1"] > 0,
    ),
    Claim(
        key="arm.printed_g_gain", topic="J and K1",
        paper="G(λ) = 0.01λ(2.009λ² + 4.713λ + 2.717)/(λ³ + 2.730λ² + 2.806λ + 11.74), the "
              "local loop of eq. (36) with the printed K2P",
        verdict="not reproduced", compute=_printed_g,
        finding="The printed G is the \"1 −\" local loop with the plant gain × {k:.3f} "
                "(k·β̄ = {k_beta:.1f}; a fit of β alone at α = 6.25 gives {beta_fit:.2f}): "
                "its numerator is {ratio_min:.4f}–{ratio_max:.4f} × ours; with that gain the "
                "coefficients match to {misfit_k:.1e}, with eq. (36) itself they differ by "
                "{misfit_1:.0%}",
        criterion="eq. (36)'s loop misses the printed coefficients by more than 5 % while the "
                  "gain-scaled loop matches them within 2e-3 (4 printed digits, up to 5e-4 "
                  "each, plus the printed G's own rounding of its D_2K factor)",
        holds=lambda v: v["misfit_1"] > 0.05 and v["misfit_k"] < 2e-3,
    ),
    Claim(
        key="arm.printed_k1_reference_gain", topic="J and K1",
        paper="K1 makes y = N_G·K1·r track r: N_G·K1 = 1 at the reference frequencies "
              "(eq. 8, deadbeat)",
        verdict="not reproduced", compute=_reference_gain,
        finding="The printed K1 gives |N_G·K1| = {plant_min:.3f} at the reference "
                "frequencies with eq. (36) and {printed_min:.3f} with the printed G; the "
                "computed K1 gives 1 to {ours:.0e}",
        criterion="the printed K1 misses 1 by more than 1 % at both frequencies with both "
                  "loops, while the computed K1 meets it to 1e-12",
        holds=lambda v: (min(abs(v["plant_min"] - 1), abs(v["plant_max"] - 1),
                             abs(v["printed_min"] - 1), abs(v["printed_max"] - 1)) > 0.01
                         and v["ours"] < 1e-12),
    ),
    Claim(
        key="arm.j_min_monotone", topic="J and K1",
        paper="J_min decreases as p and q increase; increasing q is much more efficient than "
              "increasing p",
        verdict="reproduced", compute=_monotone,
        finding="On p, q = 0 … 6 J_min never grows with p or q; J_min(4, 0)/J_min(4, 4) = "
                "{q_gain:.0f}, J_min(0, 4)/J_min(4, 4) = {p_gain:.2f}",
        criterion="J_min is non-increasing in p and in q on the grid (to 1e-9 relative) and "
                  "four preview steps gain over 100× while four more p gain under 10 %",
        holds=lambda v: (v["in_p"] == 1.0 and v["in_q"] == 1.0 and v["q_gain"] > 100
                         and v["p_gain"] < 1.1),
    ),
)


# --------------------------------------------------------------------------- K2 synthesis


def _levels(runs: Runs) -> dict[str, float]:
    levels = _full_order()
    out = {f"g{j}": level.gamma for j, level in enumerate(levels)}
    out["decreasing"] = float(all(a.gamma > b.gamma for a, b in itertools.pairwise(levels)))
    out["last_step"] = abs(relative_difference(levels[-2].gamma, levels[-1].gamma))
    out["checked"] = float(all(level.achieved < level.gamma for level in levels))
    return out


def _first_order(runs: Runs) -> dict[str, float]:
    synthesized = _comparison()["synthesized"]
    full = _full_order()[-1].gamma
    return {"first": synthesized.full.gamma, "full": full,
            "rel": abs(relative_difference(synthesized.full.gamma, full)),
            "start": _comparison()["printed"].full.gamma}


def _unreachable(runs: Runs) -> dict[str, float]:
    levels = _full_order()
    first = _comparison()["synthesized"].full.gamma
    return {"first": first, "full": levels[-1].gamma, "above": levels[-1].gamma - 1.0,
            "last_step": abs(relative_difference(levels[-2].gamma, levels[-1].gamma))}


def _balance(runs: Runs) -> dict[str, float]:
    from twodof.studies.arm.k2_synthesis import channel_breakdown, synthesized_k2

    parts = channel_breakdown(synthesized_k2())
    return {"v": parts["v"], "v_R": parts["v_R"], "v_u": parts["v_u"], "v_P": parts["v_P"],
            "full": parts["full"]}


def _tradeoff(runs: Runs) -> dict[str, float]:
    out = {f"q{j}": _weight_level(q) for j, q in enumerate(_WEIGHTS)}
    out["q_paper"] = _full_order()[-1].gamma
    return out


def _scaled(runs: Runs) -> dict[str, float]:
    figures = _comparison()
    return {"s_gamma": figures["synthesized"].scaled.gamma,
            "s_d": figures["synthesized"].scaling,
            "s_robust": figures["synthesized"].robust.gamma,
            "p_gamma": figures["printed"].scaled.gamma, "p_d": figures["printed"].scaling}


def _norms_compared(runs: Runs) -> dict[str, float]:
    p, s = _comparison()["printed"], _comparison()["synthesized"]
    return {"p_full": p.full.gamma, "p_full_w": p.full.omega, "s_full": s.full.gamma,
            "s_full_w": s.full.omega, "p_rob": p.robust.gamma, "s_rob": s.robust.gamma,
            "reduction": 1 - s.full.gamma / p.full.gamma}


def _radius_compared(runs: Runs) -> dict[str, float]:
    out: dict[str, float] = {}
    for name, tag in (("printed", "p"), ("synthesized", "s")):
        f = _comparison()[name]
        out.update({f"{tag}_nom": f.radius_nominal, f"{tag}_box": f.radius_box,
                    f"{tag}_a": f.worst_plant[0], f"{tag}_b": f.worst_plant[1]})
    return out


def _synthesized(runs: Runs) -> dict[str, float]:
    s = _comparison()["synthesized"]
    return {"a": float(s.K2.A), "c": float(s.K2.C), "by": float(s.K2.B[0]),
            "dy": float(s.K2.D[0]),
            "den_dev": float(np.max(np.abs(s.K1.den - np.array([1.0, -s.K2.A]))))}


def _tracking_design(runs: Runs) -> dict[str, float]:
    p, s = _comparison()["printed"], _comparison()["synthesized"]
    out = {"s_jm": s.J_M, "s_j40": s.J_min[4, 0], "s_j44": s.J_min[4, 4], "p_jm": p.J_M,
           "p_j40": p.J_min[4, 0], "p_j44": p.J_min[4, 4],
           "ratio": s.J_min[4, 4] / p.J_min[4, 4]}
    out.update({f"k{j}": float(s.K1.taps[j]) for j in range(4)})
    return out


_LOOP_CASES = (("printed", "nominal", "printed"), ("printed", "heaviest", "printed_heaviest"),
               ("synthesized", "nominal", "synthesized"),
               ("synthesized", "heaviest", "synthesized_heaviest"))


def _k2_loop(runs: Runs) -> dict[str, float]:
    k2 = runs("arm_k2")
    figures = _comparison()
    out: dict[str, float] = {}
    worst_rel = worst_residual = 0.0
    for name, plant, case in _LOOP_CASES:  # residual: within 1e-6 relative or 1e-11 rad
        loop = figures[name].loops[plant]
        e = _metric(k2, f"{case}.overall_max_abs_error")
        u = _metric(k2, f"{case}.overall_peak_effort")
        late = _metric(k2, f"{case}.max_abs_error")
        out.update({f"{case}_e": e, f"{case}_u": u, f"{case}_late": late})
        worst_rel = max(worst_rel, abs(relative_difference(e, loop.transient_error)),
                        abs(relative_difference(u, loop.peak_voltage)))
        worst_residual = max(worst_residual, abs(late - loop.residual_error)
                             / max(1e-6 * abs(loop.residual_error), 1e-11))
    out["worst_rel"], out["worst_residual"] = worst_rel, worst_residual
    return out


def _k2_fadein(runs: Runs) -> dict[str, float]:
    fade = runs("arm_fadein")
    out = {case: _metric(fade, f"{case}.max_abs_error") * 1e3
           for case in ("nominal", "heaviest", "nominal_synthesized", "heaviest_synthesized")}
    out["count"] = _COUNT_X4 * 1e3
    return out


_K2_SYNTHESIS = (
    Claim(
        key="arm.full_order_levels", topic="K2 synthesis",
        paper="Section 3: K2 from the discrete H∞ problem for P_e (no full-order figure "
              "printed)",
        verdict="beyond the paper", compute=_levels,
        finding="γ-iteration on slycot's sb10dd, the singular problem regularized by ε: "
                "levels {g0:.3f}, {g1:.3f}, {g2:.4f}, {g3:.4f} for ε = 1e-3 … 1e-6, "
                "converging from above",
        criterion="every level's controller passed the check on P_e(γ), the levels fall "
                  "strictly as ε falls (each regularization only adds to the norm) and the "
                  "last two agree within 1e-3 relative ({last_step:.1e}: converged)",
        holds=lambda v: (v["checked"] == 1.0 and v["decreasing"] == 1.0
                         and v["last_step"] < 1e-3),
    ),
    Claim(
        key="arm.first_order_optimum", topic="K2 synthesis",
        paper="Theorem 1: a K2 of order n_P − 1 = 1 suffices (the printed K2 has one state)",
        verdict="reproduced", compute=_first_order,
        finding="The first-order search from the printed K2 ({start:.4f}) ends at "
                "γ = {first:.4f}, the full-order level at ε = 1e-6 is {full:.4f}: first "
                "order is as good as any order",
        criterion="the first-order γ equals the full-order level within 1e-4 relative "
                  "({rel:.1e}); it may sit slightly below it, the level being an upper bound",
        holds=lambda v: v["rel"] < 1e-4,
    ),
    Claim(
        key="arm.eq5_target_unreachable", topic="K2 synthesis",
        paper="‖P_S ∗ K2‖∞ < 1 is achieved with Q_u = 1, Q_P = diag{{1, 0}}, Q_R = I",
        verdict="not reproduced", compute=_unreachable,
        finding="With the paper's weights no controller reaches 1: the full-order optimum is "
                "{full:.4f} (first order {first:.4f}), {above:.0%} above it",
        criterion="the converged full-order levels (last step {last_step:.1e} < 1e-3) and "
                  "the first-order optimum both exceed 1 by more than 20 %",
        holds=lambda v: v["last_step"] < 1e-3 and min(v["full"], v["first"]) > 1.2,
    ),
    Claim(
        key="arm.block_balance", topic="K2 synthesis",
        paper="Eq. (5) stacks v (condition 4), v_u, v_P and v_R = Q_R^½ x_R in one norm",
        verdict="beyond the paper", compute=_balance,
        finding="At the optimum the condition-(4) block ({v:.3f}) and the internal-model "
                "block x_R ({v_R:.3f}) balance near the full {full:.4f}; v_u {v_u:.3f}, "
                "v_P {v_P:.4f}",
        criterion="both blocks lie within 5 % of the full norm (neither can fall without the "
                  "other rising) and the other two are below a tenth of it",
        holds=lambda v: (min(v["v"], v["v_R"]) > 0.95 * v["full"]
                         and max(v["v_u"], v["v_P"]) < 0.1 * v["full"]),
    ),
    Claim(
        key="arm.weight_tradeoff", topic="K2 synthesis",
        paper="Q_R = I on the internal-model state x_R",
        verdict="beyond the paper", compute=_tradeoff,
        finding="The weight on x_R is what keeps γ above 1: with Q_R = q·I the full-order "
                "optimum (ε = 1e-6) is {q0:.3f} (q = 0.1), {q1:.3f} (0.01), {q2:.3f} (1e-3), "
                "{q3:.3f} (1e-4), against {q_paper:.4f} at q = 1",
        criterion="the level falls strictly as q falls and is below 1 from q = 0.01 on "
                  "(the paper's target becomes reachable)",
        holds=lambda v: (v["q_paper"] > v["q0"] > v["q1"] > v["q2"] > v["q3"]
                         and v["q0"] > 1.0 > v["q1"]),
    ),
    Claim(
        key="arm.scaled_small_gain", topic="K2 synthesis",
        paper="Robust stability by condition (4), the unscaled small-gain test",
        verdict="beyond the paper", compute=_scaled,
        finding="Γ is diagonal, so ‖D (w → v) D⁻¹‖ < 1 with D = diag{{d, 1}} proves "
                "robust stability for time-varying α, β too: the synthesized K2 gives "
                "{s_gamma:.4f} at d = {s_d:.2f} (unscaled {s_robust:.4f}), the printed K2 "
                "at best {p_gamma:.4f} at d = {p_d:.2f}",
        criterion="the synthesized K2's scaled norm is below 1 and the printed K2's best "
                  "is above 1, each by more than 5 % (the d-search's bisection is to 1e-6)",
        holds=lambda v: v["s_gamma"] < 0.95 and v["p_gamma"] > 1.05,
    ),
    Claim(
        key="arm.k2_norms_compared", topic="K2 synthesis",
        paper="‖P_S ∗ K2‖ < 1 (eq. 5) and ‖w → v‖ < 1 (condition 4)",
        verdict="beyond the paper", compute=_norms_compared,
        finding="‖P_S ∗ K2‖: printed {p_full:.4f} ({p_full_w:.0f} rad/s), synthesized "
                "{s_full:.4f} ({s_full_w:.0f} rad/s), {reduction:.0%} smaller; condition "
                "(4): {p_rob:.4f} and {s_rob:.4f}",
        criterion="the synthesized full norm is below 0.6 × the printed one, its condition "
                  "(4) below the printed one's but still above 1",
        holds=lambda v: (v["s_full"] < 0.6 * v["p_full"]
                         and 1.0 < v["s_rob"] < v["p_rob"]),
    ),
    Claim(
        key="arm.k2_spectral_radius", topic="K2 synthesis",
        paper="K2 stabilizes the whole α/β box",
        verdict="beyond the paper", compute=_radius_compared,
        finding="Spectral radius nominal / worst on the 21 × 21 box: printed {p_nom:.4f} / "
                "{p_box:.4f} at ({p_a:.2f}, {p_b:.1f}); synthesized {s_nom:.4f} / "
                "{s_box:.4f} at ({s_a:.2f}, {s_b:.1f})",
        criterion="both K2 keep every grid plant's radius below 1; the synthesized one's "
                  "worst plant is the corner (α_M, β_m)",
        holds=lambda v: (max(v["p_box"], v["s_box"]) < 1.0
                         and (v["s_a"], v["s_b"]) == (pv.ALPHA_BOX[1], pv.BETA_BOX[0])),
    ),
    Claim(
        key="arm.k2_synthesized", topic="K2 synthesis",
        paper="Printed K2: A, C, B[y], D[y] = −0.7548, 81.48, 9.065, −613.5",
        verdict="beyond the paper", compute=_synthesized,
        finding="Synthesized first-order K2: A, C, B[y], D[y] = {a:.4f}, {c:.2f}, {by:.3f}, "
                "{dy:.1f}",
        criterion="its pole is stable and near the printed one (−1 < A < −0.5, so M = D_2K "
                  "keeps its root outside the unit circle for Theorem 2), C is normalized "
                  "to the printed 81.48, and Theorem 2's K1 has the denominator 1 − Aλ "
                  "(to 1e-12)",
        holds=lambda v: -1.0 < v["a"] < -0.5 and v["c"] == 81.48 and v["den_dev"] < 1e-12,
    ),
    Claim(
        key="arm.k2_tracking_design", topic="K2 synthesis",
        paper="J_M; J_min (4, 0); J_min (4, 4) = 3929; 949.5; 7.201 and K1 numerator "
              "12.82, −15.57, −4.591, 301.0 (printed K2)",
        verdict="beyond the paper", compute=_tracking_design,
        finding="Theorem 2 for the synthesized K2: J_M; J_min (4, 0); J_min (4, 4) = "
                "{s_jm:.1f}; {s_j40:.1f}; {s_j44:.3f} (printed K2: {p_jm:.1f}; {p_j40:.1f}; "
                "{p_j44:.3f}, so J_min (4, 4) is {ratio:.1f}× larger); K1 numerator z⁴ … "
                "z¹ {k0:.2f}, {k1:.2f}, {k2:.3f}, {k3:.2f}",
        criterion="the synthesized K2's J_min (4, 4) is more than twice the printed K2's "
                  "and its J_min (4, 0) smaller (robustness paid for in preview tracking)",
        holds=lambda v: v["s_j44"] > 2 * v["p_j44"] and v["s_j40"] < v["p_j40"],
    ),
    Claim(
        key="arm.k2_linear_loop", topic="K2 synthesis",
        paper="Fig. 5 is simulated with the printed K2 only",
        verdict="beyond the paper", compute=_k2_loop, scenarios=("arm_k2",),
        finding="arm_k2 (linear loop), max |e| in 2 s; |e| after 2 s; peak u — nominal: "
                "printed {printed_e:.4f} rad; {printed_late:.1e} rad; {printed_u:.1f} V, "
                "synthesized {synthesized_e:.4f} rad; {synthesized_late:.1e} rad; "
                "{synthesized_u:.1f} V; heaviest: printed {printed_heaviest_e:.4f} rad; "
                "{printed_heaviest_late:.1e} rad; {printed_heaviest_u:.1f} V, synthesized "
                "{synthesized_heaviest_e:.4f} rad; {synthesized_heaviest_late:.1e} rad; "
                "{synthesized_heaviest_u:.1f} V. The co-simulation equals the numpy loop of "
                "design/k2_comparison.py to {worst_rel:.0e}",
        criterion="co-simulation and numpy loop agree to 1e-9 relative (transient error, "
                  "peak voltage) and the residual to 1e-6 relative or 1e-11 rad; the "
                  "synthesized K2 has the larger transient error and the lower peak voltage "
                  "at both plants",
        holds=lambda v: (v["worst_rel"] < 1e-9 and v["worst_residual"] <= 1.0
                         and all(v[f"synthesized{s}_e"] > v[f"printed{s}_e"]
                                 and v[f"synthesized{s}_u"] < v[f"printed{s}_u"]
                                 for s in ("", "_heaviest"))),
    ),
    Claim(
        key="arm.k2_fadein", topic="K2 synthesis",
        paper="The experiment uses ±5 V and the 16-cycle encoder (no synthesized K2)",
        verdict="beyond the paper", compute=_k2_fadein, scenarios=("arm_fadein",),
        finding="arm_fadein (±5 V, x4 encoder), |e| after 2 s nominal / heaviest: printed "
                "{nominal:.1f} / {heaviest:.1f} mrad, synthesized {nominal_synthesized:.1f} "
                "/ {heaviest_synthesized:.1f} mrad",
        criterion="all four stay within three x4 counts ({count:.3f} mrad each): the "
                  "quantized loop hunts by a count or two around the reference",
        holds=lambda v: max(v["nominal"], v["heaviest"], v["nominal_synthesized"],
                            v["heaviest_synthesized"]) < 3 * v["count"],
    ),
)


# --------------------------------------------------------------------------- co-simulation


def _fig5(runs: Runs) -> dict[str, float]:
    fig5 = runs("arm_fig5")
    out: dict[str, float] = {}
    for case in ("nominal", "heaviest"):
        out[f"{case}_e"] = _metric(fig5, f"{case}.overall_max_abs_error")
        out[f"{case}_late"] = _metric(fig5, f"{case}.max_abs_error")
        out[f"{case}_late5"] = _frame_max(fig5, case, "error", after=5.0)
        out[f"{case}_completed"] = float(fig5.metric_values[f"{case}.status"] == "completed")
    out["late"] = max(out["nominal_late"], out["heaviest_late"])
    out["late5"] = max(out["nominal_late5"], out["heaviest_late5"])
    out["u"] = _metric(fig5, "nominal.overall_peak_effort")
    return out


def _fadein(runs: Runs) -> dict[str, float]:
    fade = runs("arm_fadein")
    cases = ("nominal", "heaviest")
    applied = max(_frame_max(fade, c, "controller.u") for c in fade.frames)
    same = all(bool((f["plant.u_applied"] == f["controller.u"]).all())
               for f in fade.frames.values())
    return {"u": max(_metric(fade, f"{c}.overall_peak_effort") for c in cases),
            "u_all": applied, "unsaturated": float(same),
            "nominal": _metric(fade, "nominal.max_abs_error") * 1e3,
            "heaviest": _metric(fade, "heaviest.max_abs_error") * 1e3,
            "count": _COUNT_X4 * 1e3}


def _dead_zone(runs: Runs) -> dict[str, float]:
    fade = runs("arm_fadein")
    out = {"u": max(_metric(fade, f"{c}_dead_zone.overall_peak_effort")
                    for c in ("nominal", "heaviest"))}
    for case in ("nominal", "heaviest"):
        out[case] = _metric(fade, f"{case}_dead_zone.max_abs_error") * 1e3
        out[f"{case}_clean"] = _metric(fade, f"{case}.max_abs_error") * 1e3
    return out


def _preview(runs: Runs) -> dict[str, float]:
    m = runs("arm_no_preview")
    out: dict[str, float] = {}
    for suffix, tag in (("", ""), ("_heaviest", "h")):
        for case, q in ((f"preview_q4{suffix}", "q4"), (f"no_preview_q0{suffix}", "q0")):
            out[f"{q}{tag}_e"] = _metric(m, f"{case}.overall_max_abs_error")
            out[f"{q}{tag}_u"] = _metric(m, f"{case}.overall_peak_effort")
            out[f"{q}{tag}_late"] = _metric(m, f"{case}.max_abs_error")
    return out


_COSIM = (
    Claim(
        key="arm.fig5_linear_loop", topic="co-simulation",
        paper="Fig. 5 (a simulation): the arm tracks r(t) = sin(2πt/2.41) + sin(4πt/2.41) at "
              "the nominal plant and the heaviest load; the internal model removes the error "
              "at the sampling points",
        verdict="reproduced", compute=_fig5, scenarios=("arm_fig5",),
        finding="arm_fig5, amplifier unlimited, reference from t = 0: max |e| at the "
                "sampling points {nominal_e:.4f} rad (nominal) and {heaviest_e:.4f} rad "
                "(heaviest) in the transient, at most {late:.1e} rad after 2 s and "
                "{late5:.0e} rad after 5 s; the first samples ask for {u:.1f} V (nominal)",
        criterion="both runs complete and the error at the sampling points is below 1e-8 rad "
                  "after 2 s and 1e-9 rad after 5 s (what is left decays with the slowest "
                  "closed-loop pole)",
        holds=lambda v: (v["nominal_completed"] == v["heaviest_completed"] == 1.0
                         and v["late"] < 1e-8 and v["late5"] < 1e-9),
    ),
    Claim(
        key="arm.fadein", topic="co-simulation",
        paper="The amplifier gives ±5 V; the encoder has 16 cycles per motor turn behind the "
              "64.8:1 gear",
        verdict="beyond the paper", compute=_fadein, scenarios=("arm_fadein",),
        finding="Reference faded in over 0.5 s, ±5 V, x4 encoder: peak |u| {u:.1f} V (both "
                "plants), error after 2 s {nominal:.1f} mrad (nominal) and {heaviest:.1f} "
                "mrad (heaviest)",
        criterion="the amplifier never saturates in any case (|u| ≤ 5 V, u applied = u "
                  "commanded) and both errors are under two x4 counts ({count:.3f} mrad "
                  "each)",
        holds=lambda v: (v["u_all"] <= _U_MAX and v["unsaturated"] == 1.0
                         and max(v["nominal"], v["heaviest"]) < 2 * v["count"]),
    ),
    Claim(
        key="arm.dead_zone", topic="co-simulation",
        paper="The experiment shows a marked dead zone of the amplifier (its width is not "
              "given)",
        verdict="beyond the paper", compute=_dead_zone, scenarios=("arm_fadein",),
        finding="With a 0.3 V dead zone (faded-in reference, ±5 V, x4 encoder): peak |u| "
                "{u:.2f} V, error after 2 s {nominal:.1f} mrad (nominal) and "
                "{heaviest:.1f} mrad (heaviest), against {nominal_clean:.1f} and "
                "{heaviest_clean:.1f} without",
        criterion="the dead zone costs accuracy (larger errors than without, at both plants) "
                  "but the loop still tracks (< 50 mrad) inside ±5 V",
        holds=lambda v: (v["u"] <= _U_MAX and v["nominal"] > v["nominal_clean"]
                         and v["heaviest"] > v["heaviest_clean"]
                         and max(v["nominal"], v["heaviest"]) < 50.0),
    ),
    Claim(
        key="arm.preview_benefit", topic="co-simulation",
        paper="Preview improves the tracking transient: J_min falls from 949.5 (q = 0) to "
              "7.201 (q = 4), p = 4",
        verdict="reproduced", compute=_preview, scenarios=("arm_no_preview",),
        finding="arm_no_preview, q = 4 against q = 0 (p = 4): transient error {q4_e:.4f} "
                "against {q0_e:.3f} rad, peak voltage {q4_u:.1f} against {q0_u:.1f} V "
                "(nominal); heaviest {q4h_e:.3f} against {q0h_e:.3f} rad",
        criterion="at both plants preview cuts the transient error by more than 2.5× and "
                  "the peak voltage by more than 2×; both designs leave < 1e-7 rad after 2 s "
                  "(the same internal model)",
        holds=lambda v: all(v[f"q4{t}_e"] < v[f"q0{t}_e"] / 2.5
                            and v[f"q4{t}_u"] < v[f"q0{t}_u"] / 2
                            and max(v[f"q4{t}_late"], v[f"q0{t}_late"]) < 1e-7
                            for t in ("", "h")),
    ),
)


# --------------------------------------------------------------------------- errata


def _signs(runs: Runs) -> dict[str, float]:
    others = [float(np.min(_box(u, e)[2])) for u, e in ((1, -1), (-1, 1), (-1, -1))]
    return {"least": min(others), "ours": float(np.max(_box()[2])), "n": float(_GRID)}


def _local_loop_sign(runs: Runs) -> dict[str, float]:
    loops = _local_loops()
    minus, plus, printed = (float(np.min(np.abs(_P.polyroots(loops[k][1]))))
                            for k in ("minus", "plus", "printed"))
    return {"minus": minus, "plus": plus, "z_pole": 1 / plus, "printed": printed}


def _eq30(runs: Runs) -> dict[str, float]:
    out: dict[str, float] = {}
    for p, q in ((4, 0), (4, 4)):
        d = _design(p, q)
        F2 = d.Theta.T @ d.E_star + d.rho**2 * d.Xi.T @ d.dU_star  # [E*; −ρΔU*] as printed
        out[f"printed_{p}{q}"] = pv.performance_index(d, np.linalg.solve(d.F1, F2))
        out[f"jmin_{p}{q}"] = d.J_min
    out["j_m"] = _design(4, 4).J_M
    return out


def _eq37(runs: Runs) -> dict[str, float]:
    roots = _P.polyroots(pv.PHI_PRINTED)
    real = np.sort(roots[np.abs(roots.imag) < 1e-12].real)
    pair = roots[np.abs(roots.imag) > 1e-12]
    residual = _residual(runs)
    return {"n_real": float(len(real)), "split": float(np.max(np.abs(real - 1))),
            "angle": float(np.max(np.abs(np.angle(pair)))), "w1": pv.OMEGAS[0] * pv.TAU,
            "w2": pv.OMEGAS[1] * pv.TAU, "printed": residual["printed"],
            "full": residual["full"]}


def _inconsistent(runs: Runs) -> dict[str, float]:
    from scipy.optimize import brentq

    loops = _local_loops()
    k_G = pv.equivalent_plant_gain(*loops["printed"])
    k_K1 = 1 / float(np.mean(np.abs(pv.reference_gain(loops["minus"][0], pv.K1_PRINTED))))
    k_JM = brentq(lambda k: _design_with_gain(k, 4, 0).J_M - pv.J_M_PRINTED, 0.8, 1.0,
                  xtol=1e-8)
    k_J44 = brentq(lambda k: _design_with_gain(k, 4, 4).J_min - pv.J_MIN_PRINTED[4, 4], 0.8,
                   1.0, xtol=1e-8)
    return {"w_G": 1 - k_G, "w_K1": 1 - k_K1, "w_JM": 1 - float(k_JM),
            "w_J44": 1 - float(k_J44), "j40_1": _design(4, 0).J_min,
            "j40_kG": _design_with_gain(k_G, 4, 0).J_min,
            "printed_k1_g": float(np.min(np.abs(pv.reference_gain(loops["printed"][0],
                                                                   pv.K1_PRINTED))))}


def _cold_start(runs: Runs) -> dict[str, float]:
    fig5 = runs("arm_fig5")
    r = pv.reference_samples(1004)
    printed = pa.simulate_linear_loop(pv.ALPHA_NOMINAL, pv.BETA_NOMINAL, r,
                                      pv.printed_feedforward_filter("K1"))
    return {"u": _metric(fig5, "nominal.overall_peak_effort"),
            "u_printed_k1": float(printed.u[0]),
            "t_nominal": _metric(fig5, "nominal_5V.diverged_at"),
            "t_heaviest": _metric(fig5, "heaviest_5V.diverged_at"),
            "diverged": _diverged(fig5, "nominal_5V") * _diverged(fig5, "heaviest_5V")}


_ERRATA = (
    Claim(
        key="arm.erratum_sign_convention", topic="errata",
        paper="u = K2·[y; x_R] with e_R = r − y; the signs are not stated consistently",
        verdict="erratum", compute=_signs,
        finding="u = +K2·[y; x_R], e_R = r − y stabilizes the whole box (max spectral radius "
                "{ours:.4f}); the three other sign conventions are unstable at every point of "
                "the {n:.0f} × {n:.0f} grid (least radius {least:.3f})",
        criterion="with the printed K2 the radius is < 1 everywhere for the chosen "
                  "convention and > 1 everywhere for each of the three others",
        holds=lambda v: v["ours"] < 1.0 < v["least"],
    ),
    Claim(
        key="arm.erratum_local_loop", topic="errata",
        paper="G = P0/(1 + K2P·P0)",
        verdict="erratum", compute=_local_loop_sign,
        finding="With the stabilizing convention G = P0/(1 − K2P·P0): its λ-roots lie outside "
                "the unit circle (least |λ| {minus:.4f}), like the printed G's "
                "({printed:.4f}); the printed \"1 +\" has a λ-root at {plus:.4f}, a z-pole at "
                "{z_pole:.2f}",
        criterion="the \"1 −\" loop and the printed G are stable (every λ-root |λ| > 1) and "
                  "the \"1 +\" loop is not (a λ-root inside the unit circle)",
        holds=lambda v: min(v["minus"], v["printed"]) > 1.0 > v["plus"],
    ),
    Claim(
        key="arm.erratum_eq30", topic="errata",
        paper="Eq. (30): F2 = [Θᵀ −ρΞᵀ][E*; −ρΔU*]",
        verdict="erratum", compute=_eq30,
        finding="With the printed sign J ends at {printed_40:.0f} (p, q = 4, 0) and "
                "{printed_44:.0f} (4, 4), far above J_min = {jmin_40:.1f} and {jmin_44:.3f} "
                "(even above J_M = {j_m:.0f}); +ρΔU* gives the minimizer",
        criterion="the printed sign's J exceeds 2·J_min + 1 for both designs (it is not the "
                  "minimizer; the corrected one is checked in arm.theorem2_minimizer)",
        holds=lambda v: all(v[f"printed_{k}"] > 2 * v[f"jmin_{k}"] + 1 for k in ("40", "44")),
    ),
    Claim(
        key="arm.erratum_eq37", topic="errata",
        paper="Eq. (37): φ_R = 1 − 3.9966λ + 5.9932λ² − 3.9966λ³ + λ⁴ (4 decimals)",
        verdict="erratum", compute=_eq37,
        finding="The 4-decimal φ_R has a split double root at λ = 1 (1 ∓ {split:.1e}) "
                "instead of the pair at ω₁τ = {w1:.4f} rad, and its second pair at "
                "{angle:.4f} rad instead of ω₂τ = {w2:.4f}: it leaves {printed:.2e} rad on "
                "the reference (full precision {full:.1e})",
        criterion="two real roots within 1e-5 of λ = 1, the complex pair's angle off ω₂τ by "
                  "more than 5 %, and a residual over 1e6 times the full-precision one",
        holds=lambda v: (v["n_real"] == 2 and v["split"] < 1e-5
                         and abs(relative_difference(v["angle"], v["w2"])) > 0.05
                         and v["printed"] > 1e6 * v["full"]),
    ),
    Claim(
        key="arm.erratum_printed_g_j_k1", topic="errata",
        paper="G, J and K1 are printed as computed from eq. (36) (α = 6.25, β = 52.1)",
        verdict="erratum", compute=_inconsistent,
        finding="Each matches a plant weaker than eq. (36) in gain: the printed G by "
                "{w_G:.1%}, K1 (N_G·K1 = 1) by {w_K1:.1%}, J_M by {w_JM:.1%}, J_min (4, 4) by "
                "{w_J44:.1%}; J_min (4, 0) fits none (already {j40_1:.1f} at full gain, "
                "{j40_kG:.1f} at G's). Nor do they agree with each other: the printed K1 "
                "gives N_G·K1 = {printed_k1_g:.3f} with the printed G",
        criterion="G, K1 and J_M each correspond to a gain 7–9 % (rounded) below eq. (36) "
                  "and no gain reproduces J_min (4, 0) (above the printed 949.5 already at "
                  "full gain and rising as the gain falls); the printed K1 misses 1 by > 1 % "
                  "with the printed G",
        holds=lambda v: (all(0.065 <= v[k] < 0.095 for k in ("w_G", "w_K1", "w_JM"))
                         and v["j40_kG"] > v["j40_1"] > pv.J_MIN_PRINTED[4, 0]
                         and abs(v["printed_k1_g"] - 1) > 0.01),
    ),
    Claim(
        key="arm.erratum_cold_start", topic="errata",
        paper="Both sines start at t = 0 and the amplifier gives ±5 V",
        verdict="erratum", compute=_cold_start, scenarios=("arm_fig5",),
        finding="From the cold start the first samples ask for {u:.1f} V (printed K1: "
                "{u_printed_k1:.1f} V) and under ±5 V the loop diverges (|u| > 1000 V) at "
                "{t_nominal:.2f} s (nominal) and {t_heaviest:.2f} s (heaviest): the internal "
                "model winds up while the amplifier is saturated",
        criterion="the linear loop's first-sample voltage exceeds 5 V more than fourfold "
                  "and both ±5 V runs are reported diverged within the first second",
        holds=lambda v: (min(v["u"], v["u_printed_k1"]) > 4 * _U_MAX and v["diverged"] == 1.0
                         and max(v["t_nominal"], v["t_heaviest"]) < 1.0),
    ),
)


#: Every claim about seed 001, by topic.
CLAIMS: tuple[Claim, ...] = (*_DESIGN, *_CONDITION4, *_J_AND_K1, *_K2_SYNTHESIS, *_COSIM,
                             *_ERRATA)
