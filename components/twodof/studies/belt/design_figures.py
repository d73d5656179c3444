"""The design figures of the papers, drawn from the designs twodof computes (no co-simulation).

Seed 000 (Chen & Tsai), all from :func:`twodof.studies.belt.hinf_design.design_belt` and
the belt models:

* Fig. 2 — the plant magnitude of the tight and loose belts beside the nominal model P_n;
* Fig. 8 — the inner loop ``P_K`` with the tight and loose belts, our ω_R and the paper's;
* Fig. 9 — the outer loop: ``T̂_CK`` and ``S_C``;
* Fig. 10 — the switching design: ``|1 + P_n C|`` and eq. (20)'s function, with ω_ψ;
* Fig. 15's robustness side: ``‖W_u Ω_DS‖∞`` against ω_ψ, from reference feedforward
  (ω_ψ → 0) to double loop (ω_ψ → ∞), with the breakpoints ``belt_fig15`` runs.

Seed 002's Fig. 4 is drawn from each co-simulated case's own loop (``qube_table2``,
:func:`twodof.results.output_files.nyquist_result_figure`); seed 001 has no design figure in the
paper.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["BELT_OMEGA_PSI", "OMEGA_R_PRINTED", "belt_design_figures", "design_figures"]

#: The paper's ω_R read off Fig. 8 [rad/s] (drawn beside ours, never used to compute).
OMEGA_R_PRINTED = 155.8
#: The paper's lower bound of eq. (20) [rad/s] and its chosen ω_ψ [rad/s].
EQ20_BOUND_PRINTED = 461.8
OMEGA_PSI_CHOSEN = 32.0
#: The breakpoints of ``scenarios/belt_fig15.toml`` [rad/s].
BELT_OMEGA_PSI = (10.0, 32.0, 100.0, 300.0)


def belt_design_figures() -> list[tuple[str, Figure]]:
    """Draw seed 000's design figures (module docstring) for the corrected design.

    Returns
    -------
    list of (str, Figure)
        Caption and figure, in the paper's order.
    """
    from twodof.models.belt import belt_variant
    from twodof.plotting.figures import frequency_response_figure, new_figure
    from twodof.studies.belt.hinf_design import design_belt, plant_tf
    from twodof.studies.belt.loop_analysis import (
        belt_metrics,
        design_curves,
        robust_stability_vs_omega_psi,
    )

    design = design_belt()
    plants = {name: plant_tf(belt_variant(name)) for name in ("tight", "loose")}
    c = design_curves(design, plants)
    metrics = belt_metrics(design, plants)
    w = c.frequency
    figures = [
        ("Fig. 2: plant magnitude, tight and loose belt, and the nominal model",
         frequency_response_figure(w, {"|P| (speed/current, (rad/s)/A)": c.plants},
                                   title="Belt servo: plant current → motor speed, tight and "
                                         "loose belt against P_n (seed 000, Fig. 2)")),
        ("Fig. 8: the inner loop P_K with the tight and loose belts",
         frequency_response_figure(
             w, {"|P_K| ((rad/s)/A)": c.inner_loops},
             title="Belt servo: inner loop P_K = P(1 + K P_n)/(1 + P K) ≈ P_n below ω_R "
                   "(seed 000, Fig. 8)",
             vlines={"|P_K| ((rad/s)/A)": {
                 **{f"ω_R {name} = {v:.1f} rad/s (ours, ε = 0.1)": v
                    for name, v in c.omega_R.items()},
                 f"ω_R = {OMEGA_R_PRINTED} rad/s (paper)": OMEGA_R_PRINTED}})),
        ("Fig. 9: the outer loop, T̂_CK and S_C",
         frequency_response_figure(w, {"|T̂_CK|, |S_C| (-)": c.outer_loop},
                                   title="Belt servo: external loop T̂_CK = P_n C/(1 + P_n C) "
                                         "and S_C = 1/(1 + P_n C) (seed 000, Fig. 9)")),
        ("Fig. 10: the switching design",
         frequency_response_figure(
             w, {"switching bounds (-)": c.switching},
             title="Belt servo: dynamic switching design, |1 + P_n C| and eq. (20)'s "
                   "|1 + P_n C/((1 + P_n C) P_n K)| against 1 (seed 000, Fig. 10)",
             vlines={"switching bounds (-)": {
                 f"ω_ψ = {OMEGA_PSI_CHOSEN:g} rad/s (chosen)": OMEGA_PSI_CHOSEN,
                 f"eq. (20) > 1 from {metrics['omega_bound_eq20']:.1f} rad/s (ours)":
                     metrics["omega_bound_eq20"],
                 f"eq. (20) bound {EQ20_BOUND_PRINTED} rad/s (paper)": EQ20_BOUND_PRINTED}})),
    ]
    omega_psis = np.geomspace(1.0, 1e4, 41)
    values = robust_stability_vs_omega_psi(design, omega_psis)
    marked = robust_stability_vs_omega_psi(design, BELT_OMEGA_PSI)
    fig, ax = new_figure(figsize=(10, 4.5), layout="constrained")
    ax.semilogx(omega_psis, values, "-", lw=1.4, label="‖W_u Ω_DS‖∞ (dynamic switching)")
    ax.semilogx(BELT_OMEGA_PSI, marked, "o", mfc="none", label="belt_fig15's cases")
    for x, y in zip(BELT_OMEGA_PSI, marked, strict=True):
        ax.annotate(f"{y:.3f}", (x, y), textcoords="offset points", xytext=(4, -12),
                    fontsize=7)
    ax.axhline(metrics["hinf_Wu_Omega_K"], color="C2", ls="--", lw=1,
               label=f"reference feedforward ‖W_u Ω_K‖∞ = {metrics['hinf_Wu_Omega_K']:.3f}")
    ax.axhline(metrics["hinf_Wu_Omega_CK"], color="C3", ls="--", lw=1,
               label=f"double loop ‖W_u Ω_CK‖∞ = {metrics['hinf_Wu_Omega_CK']:.3f}")
    ax.axhline(1.0, color="k", lw=1, label="robust stability bound 1")
    ax.set_xlabel("switching breakpoint ω_ψ [rad/s]")
    ax.set_ylabel("‖W_u Ω_DS‖∞ [-]")
    ax.set_ylim(0.0, 1.1)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, borderaxespad=0.0)
    fig.suptitle("Belt servo: robust stability of dynamic switching against its breakpoint "
                 "(seed 000, Fig. 15's degradation in robust stability)", fontsize=10)
    figures.append(("Fig. 15 (robustness): ‖W_u Ω_DS‖∞ against ω_ψ", fig))
    return figures


def design_figures() -> dict[str, list[tuple[str, Figure]]]:
    """Every paper's design figures by seed (``"000"``; the others have none of their own).

    Returns
    -------
    dict of str to list of (str, Figure)
    """
    return {"000": belt_design_figures()}
