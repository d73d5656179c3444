"""Claims about seed 002: the QUBE-Servo 2, 2DOF CNF against PD (Pyrhönen et al.).

The design figures come from :mod:`twodof.design.cnf_design` and
:mod:`twodof.studies.qube.loop_margins`;
the time responses from the co-simulated scenarios (``qube_table2``, ``qube_fig3``,
``qube_fig5``, ``qube_fig6_7``), whose ``[paper]`` tables give the printed values they are
compared with; a few numerical experiments (the sample rate, a held θ in the observer,
eq. (31) as printed) run the monolithic loop of :mod:`twodof.models.monolithic_loop` on the same
model code as the FMUs.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import TYPE_CHECKING, Any

import numpy as np

from twodof.claims.record import Claim, Runs, Values, relative_difference

if TYPE_CHECKING:
    from twodof.design.cnf_design import CNFDesign
    from twodof.models.cnf import CNFController

__all__ = ["CLAIMS"]

#: Encoder quantum of the QUBE-Servo 2 scenarios: 2048 counts per revolution [rad].
QUANTUM = 2 * math.pi / 2048
#: Printed design figures of eqs. (25)–(31) at their printed precision.
PRINTED_DESIGN = {"K1": 6.0606, "K2": 0.0834, "Rs": 6.0606, "Kn1": 1.2375, "Kn2": 4.0288,
                  "F": -160.0485, "G": 239.2509}
PRINTED_OBSERVER_H = -24007.0  # printed to the unit
#: The PD settling times as printed in Table II [s] (also the scenarios' [paper] tables).
PD_GAINS = {"pd": (6.10, 0.25, 100.0), "pd_retuned": (7.5, 0.23, 150.0)}


# -- shared computations ------------------------------------------------------------------

@functools.cache
def _design() -> CNFDesign:
    from twodof.design.cnf_design import design_cnf

    return design_cnf()


@functools.cache
def _table2() -> dict[str, dict[str, float]]:
    from twodof.studies.qube.loop_margins import table2

    return table2()


def _step(law: CNFController, period: float, stop: float = 1.0, amplitude: float = 2.0,
          resolution: float = QUANTUM) -> tuple[Any, Any]:
    """Monolithic loop, 2 rad step, ±15 V: (trace, step metrics)."""
    from twodof.models.monolithic_loop import simulate_loop
    from twodof.models.qube import QubeServo2
    from twodof.results.metrics import step_metrics

    n = round(stop / period)
    trace = simulate_loop(QubeServo2(), law, amplitude * np.ones(n + 1), period,
                          u_min=-15.0, u_max=15.0, resolution=resolution)
    return trace, step_metrics(period * np.arange(n + 1), trace.y, trace.r, trace.applied)


def _metric(runs: Runs, scenario: str, name: str) -> float:
    value = runs(scenario).metric_values[name]
    return float(value)


def _ms(runs: Runs, scenario: str, case: str) -> float:
    """Return a case's 2 % settling time [ms]."""
    return 1e3 * _metric(runs, scenario, f"{case}.settling_time")


# -- computations of the claims -----------------------------------------------------------

def _design_values(_: Runs) -> Values:
    d = _design()
    return {"K1": d.K[0], "K2": d.K[1], "Rs": d.Rs, "Kn1": d.Kn[0], "Kn2": d.Kn[1],
            "F": d.F, "G": d.G, "H": d.H, "wn": d.natural_frequency, "zeta": d.damping}


def _design_holds(v: Values) -> bool:
    return (all(round(v[k], 4) == p for k, p in PRINTED_DESIGN.items())
            and round(v["H"]) == PRINTED_OBSERVER_H)


def _eq25(_: Runs) -> Values:
    d = _design()
    wn, zeta = d.natural_frequency, d.damping
    return {"minus": wn * math.sqrt(1 - zeta**2), "plus": wn * math.sqrt(1 + zeta**2)}


def _eq31_printed(_: Runs) -> Values:
    from twodof.design.cnf_design import cnf_gains
    from twodof.models.cnf import CNFController

    g = cnf_gains()
    k_rd = g.K1 * g.Rd1 + g.K2 * g.Rd2
    law = CNFController(dataclasses.replace(g, Rs=k_rd + g.Rs))
    trace, _ = _step(law, 0.002, stop=3.0, amplitude=1.0, resolution=0.0)
    return {"k_rd": k_rd, "rs": g.Rs, "final": trace.y[-1]}


def _recalibrated_rs(_: Runs) -> Values:
    from twodof.design.cnf_design import cnf_gains
    from twodof.models.cnf import CNFController

    d, beta = _design(), 0.16
    closed = d.A - d.B @ d.K[None, :] - beta * d.B @ d.Kn[None, :]
    rs = -1.0 / float((d.C @ np.linalg.solve(closed, d.B))[0, 0])
    trace, _ = _step(CNFController(dataclasses.replace(cnf_gains(), Rs=rs)), 0.002,
                     stop=3.0, resolution=0.0)
    expected = (rs + beta * d.Kn[0]) / (d.K[0] + beta * d.Kn[0])
    return {"rs": rs, "final": trace.y[-1], "offset": 100 * (trace.y[-1] / 2.0 - 1),
            "expected": 100 * (expected - 1)}


def _held_theta(_: Runs) -> Values:
    from twodof.design.cnf_design import cnf_gains
    from twodof.models.cnf import CNFController

    class HeldThetaObserver(CNFController):
        """θ treated as held between samples (plain ZOH on y): no ramp term."""

        def coefficients(self, T: float) -> tuple[float, float, float, float]:
            phi, gamma0, _, a_f = super().coefficients(T)
            return phi, gamma0, 0.0, a_f

    _, ours = _step(CNFController(cnf_gains()), 0.002)
    _, held = _step(HeldThetaObserver(cnf_gains()), 0.002)
    return {"ramp": 1e3 * ours.settling_time, "held": 1e3 * held.settling_time}


def _cnf_settling(runs: Runs) -> Values:
    from twodof.design.cnf_design import cnf_gains
    from twodof.models.cnf import CNFController

    _, fast = _step(CNFController(cnf_gains()), 0.0002)
    return {"ours": _ms(runs, "qube_table2", "cnf"),
            "paper": 1e3 * _metric(runs, "qube_table2", "cnf.settling_time.paper"),
            "khz5": 1e3 * fast.settling_time}


def _cnf_margins(runs: Runs) -> Values:
    out: dict[str, float] = {}
    for metric in ("phase_margin_deg", "stability_margin", "bandwidth_filtered"):
        for suffix in ("initial", "final"):
            name = f"cnf.{metric}_{suffix}"
            out[f"{metric}_{suffix}"] = _metric(runs, "qube_table2", name)
            out[f"{metric}_{suffix}_paper"] = _metric(runs, "qube_table2", f"{name}.paper")
    return out


_PRECISION = {"phase_margin_deg": 1, "stability_margin": 2, "bandwidth_filtered": 1}


def _cnf_margins_hold(v: Values) -> bool:
    return all(round(v[f"{m}_{s}"], digits) == v[f"{m}_{s}_paper"]
               for m, digits in _PRECISION.items() for s in ("initial", "final"))


def _gain_margins(_: Runs) -> Values:
    t = _table2()
    return {"cnf_initial": t["cnf_initial"]["gain_margin"],
            "cnf_final": t["cnf_final"]["gain_margin"],
            "pd": t["pd"]["gain_margin"], "pd_retuned": t["pd_retuned"]["gain_margin"]}


def _bandwidth_definition(_: Runs) -> Values:
    t = _table2()
    return {f"{kind}_{s}": t[f"cnf_{s}"][f"bandwidth_{kind}"]
            for kind in ("filtered", "r_to_y") for s in ("initial", "final")}


def _pd_margins(runs: Runs) -> Values:
    out: dict[str, float] = {}
    for case in PD_GAINS:
        for metric in ("phase_margin_deg", "stability_margin"):
            out[f"{case}_{metric}"] = _metric(runs, "qube_table2", f"{case}.{metric}")
            out[f"{case}_{metric}_paper"] = _metric(runs, "qube_table2",
                                                   f"{case}.{metric}.paper")
    return out


def _pd_unfiltered(_: Runs) -> Values:
    import control

    from twodof.design.frequency import phase_margin
    from twodof.studies.qube.loop_margins import plant_tf

    out: dict[str, float] = {}
    plant = control.ss2tf(plant_tf())
    for case, (kp, kd, _wf) in PD_GAINS.items():
        out[case], _crossover = phase_margin(plant * control.tf([kd, kp], [1.0]))
    return out


def _pd_bandwidth(runs: Runs) -> Values:
    out: dict[str, float] = {}
    for case in PD_GAINS:
        out[case] = _metric(runs, "qube_table2", f"{case}.bandwidth_r_to_y")
        out[f"{case}_paper"] = _metric(runs, "qube_table2", f"{case}.bandwidth_r_to_y.paper")
    return out


def _pd_settling(runs: Runs) -> Values:
    out: dict[str, float] = {}
    for case in PD_GAINS:
        out[case] = _ms(runs, "qube_table2", case)
        out[f"{case}_paper"] = 1e3 * _metric(runs, "qube_table2",
                                             f"{case}.settling_time.paper")
        out[f"{case}_1khz"] = _ms(runs, "qube_fig3", f"{case}_1khz")
    return out


def _pd_settling_holds(v: Values) -> bool:
    return all(relative_difference(v[f"{case}{rate}"], v[f"{case}_paper"]) > 0.2
               for case in PD_GAINS for rate in ("", "_1khz"))


def _fig3(runs: Runs) -> Values:
    result = runs("qube_fig3")
    cnf, linear = result.frames["cnf"], result.frames["linear"]
    error = np.abs(cnf["r"] - cnf["plant.theta"]).to_numpy()
    gap = np.abs(cnf["plant.theta"] - linear["plant.theta"]).to_numpy()
    out = {"gap_counts": float(gap[error > 1.0].max() / QUANTUM),
           "u_n_min": float(cnf["controller.u_n"].min()),
           "linear_overshoot": 100 * _metric(runs, "qube_fig3", "linear.overshoot")}
    for case in ("cnf", "linear", "pd", "pd_retuned"):
        for rate in ("", "_1khz"):
            out[f"{case}{rate}"] = _ms(runs, "qube_fig3", f"{case}{rate}")
    return out


def _fig3_holds(v: Values) -> bool:
    faster = all(v[f"cnf{r}"] < min(v[f"pd{r}"], v[f"pd_retuned{r}"]) for r in ("", "_1khz"))
    return (faster and v["gap_counts"] <= 1 + 1e-9 and v["u_n_min"] < -3.0
            and v["linear_overshoot"] > 20 and v["linear"] > 3 * v["cnf"])


def _fig5(runs: Runs) -> Values:
    result = runs("qube_fig5")
    out = {f"{c}_{load}": _ms(runs, "qube_fig5", f"{c}_{load}")
           for c in ("cnf", "pd") for load in ("light", "nominal", "heavy")}
    out["cnf_heavy_overshoot"] = 100 * _metric(runs, "qube_fig5", "cnf_heavy.overshoot")
    frame = result.frames["cnf_light"]
    at_50ms = frame.loc[frame["time"] <= 0.05 + 1e-12, "plant.theta"]
    out["cnf_light_at_50ms"] = float(at_50ms.iloc[-1])
    out["zero"] = -_design().Kn[0] / _design().Kn[1]
    return out


def _fig4(runs: Runs) -> Values:
    result = runs("qube_table2")
    m = result.metric_values
    out: dict[str, float] = {"encirclements": 0.0, "worst_gap": 0.0}
    for case, loops in result.analyses.items():
        for label, data in loops.items():
            suffix = {"ρ = 0": "_initial", "ρ = −β": "_final"}.get(label, "")
            name = f"{case}{suffix}"
            out[name] = data.min_distance
            gap = abs(data.min_distance - float(m[f"{case}.stability_margin{suffix}"]))
            out["worst_gap"] = max(out["worst_gap"], gap)
            out["encirclements"] += abs(data.encirclements)
    return out


def _fig4_holds(v: Values) -> bool:
    distances = [v[k] for k in ("cnf_initial", "cnf_final", "pd", "pd_retuned")]
    return min(distances) > 0.5 and v["encirclements"] == 0 and v["worst_gap"] < 1e-6


def _fig6_7(runs: Runs) -> Values:
    out = {c: _ms(runs, "qube_fig6_7", c)
           for c in ("cnf_beta023", "cnf_beta023_alpha0_1", "pd", "pd_retuned")}
    out["overshoot"] = 100 * _metric(runs, "qube_fig6_7", "cnf_beta023_alpha0_1.overshoot")
    out["ratio"] = out["pd_retuned"] / out["cnf_beta023_alpha0_1"]
    return out


def _claim(key: str, topic: str, paper: str, verdict: Any, compute: Any, finding: str,
           criterion: str, holds: Any, scenarios: tuple[str, ...] = ()) -> Claim:
    return Claim(f"qube.{key}", topic, paper, verdict, compute, finding, criterion, holds,
                 scenarios)



CLAIMS: tuple[Claim, ...] = (
    _claim("design", "design",
           "eqs. (25)–(31): K = [6.0606, 0.0834], Rs = 6.0606, Kn = [1.2375, 4.0288], "
           "x_v' = −160.0485 x_v + 239.2509 sat(u) − 24007 θ",
           "reproduced", _design_values,
           "K = [{K1:.4f}, {K2:.4f}], Rs = {Rs:.4f}, Kn = [{Kn1:.4f}, {Kn2:.4f}], "
           "x_v' = {F:.4f} x_v + {G:.4f} sat(u) {H:+.0f} θ, from Table I, poles −15 ± 35j, "
           "Q = diag(15, 1), L_R = 150",
           "every figure equal at its printed precision (4 decimals; H to the unit)",
           _design_holds),
    _claim("eq25_square_root", "errata",
           "eq. (25): the imaginary part of the poles is ω_n√(1 + ζ²) = 35",
           "erratum", _eq25,
           "ω_n√(1 − ζ²) = {minus:.2f} rad/s, ω_n√(1 + ζ²) = {plus:.2f} rad/s: "
           "it must read √(1 − ζ²)",
           "√(1 − ζ²) gives 35 to 0.01 rad/s and √(1 + ζ²) misses it by more than 1 rad/s",
           lambda v: abs(v["minus"] - 35.0) < 0.01 and abs(v["plus"] - 35.0) > 1.0),
    _claim("eq31_feedforward_twice", "errata",
           "eq. (31): u_L = −K[x̂ − x_d] + G_f R_s r",
           "erratum", _eq31_printed,
           "K·R_d = {k_rd:.4f} equals R_s = {rs:.4f}, so the printed law applies the "
           "feedforward twice: a 1 rad step settles at {final:.3f} rad",
           "K·R_d = R_s to 1e-12 and the 1 rad step ends at 2 rad to 1e-3 rad "
           "(the slow final mode has decayed after 3 s)",
           lambda v: abs(v["k_rd"] - v["rs"]) <= 1e-12 * v["rs"] and abs(v["final"] - 2) < 1e-3),
    _claim("recalibrated_rs", "errata",
           "Sec. III.C: R_s recalibrated for the final system removes the steady-state bias",
           "erratum", _recalibrated_rs,
           "combined with x_d, R_s = {rs:.4f} leaves a {offset:+.2f} % offset "
           "({final:.4f} rad for a 2 rad step; the final-value formula gives {expected:+.2f} %)",
           "the simulated offset equals the final-value formula's to 0.1 percentage point "
           "and exceeds 3 %",
           lambda v: abs(v["offset"] - v["expected"]) < 0.1 and v["offset"] > 3.0),
    _claim("observer_ramp", "design",
           "the paper does not say how the observer is discretized",
           "beyond the paper", _held_theta,
           "the observer integrated exactly with θ ramping between samples settles in "
           "{ramp:.1f} ms at 500 Hz; with θ held (plain ZOH) {held:.1f} ms",
           "a held θ more than doubles the settling time",
           lambda v: v["held"] > 2 * v["ramp"]),
    _claim("cnf_settling", "Table II",
           "T_s (2 %) of the 2DOF CNF: {paper:.1f} ms",
           "not reproduced", _cnf_settling,
           "{ours:.1f} ms at 500 Hz, {khz5:.1f} ms with a 5 kHz controller: "
           "the sample rate does not explain the difference",
           "more than 3 % above the printed value at 500 Hz and at 5 kHz (at 500 Hz one "
           "2 ms sample is 3.5 %), and not closer at 5 kHz",
           lambda v: all(relative_difference(v[k], v["paper"]) > 0.03
                         for k in ("ours", "khz5")) and v["khz5"] >= v["ours"],
           ("qube_table2",)),
    _claim("cnf_margins", "Table II",
           "CNF at ρ = 0 – ρ = −β: PM {phase_margin_deg_initial_paper:.1f}° – "
           "{phase_margin_deg_final_paper:.1f}°, S_m {stability_margin_initial_paper:.2f} – "
           "{stability_margin_final_paper:.2f}, BW {bandwidth_filtered_initial_paper:.1f} – "
           "{bandwidth_filtered_final_paper:.1f} rad/s",
           "reproduced", _cnf_margins,
           "PM {phase_margin_deg_initial:.2f}° – {phase_margin_deg_final:.2f}°, "
           "S_m {stability_margin_initial:.3f} – {stability_margin_final:.3f}, "
           "BW {bandwidth_filtered_initial:.2f} – {bandwidth_filtered_final:.2f} rad/s",
           "every figure equal at Table II's printed precision (0.1°, 0.01, 0.1 rad/s)",
           _cnf_margins_hold, ("qube_table2",)),
    _claim("gain_margin_reading", "errata",
           "Table II: GM \"8\" for both PDs and ∞ for the CNF",
           "erratum", _gain_margins,
           "no loop crosses the negative real axis: GM = {cnf_initial} – {cnf_final} (CNF), "
           "{pd} (PD), {pd_retuned} (retuned PD); the printed \"8\" is ∞",
           "all four gain margins infinite on the frequency grid",
           lambda v: all(math.isinf(x) for x in v.values())),
    _claim("cnf_bandwidth_definition", "errata",
           "Table II: CNF bandwidth 63.1 – 125.3 rad/s (the definition is not given)",
           "erratum", _bandwidth_definition,
           "G_f·L/(1 + L) gives {filtered_initial:.2f} – {filtered_final:.2f} rad/s; the "
           "reference-to-angle loop with ρ frozen gives {r_to_y_initial:.1f} – "
           "{r_to_y_final:.1f} rad/s",
           "G_f·L/(1 + L) equal to the printed values at 0.1 rad/s, r → y more than 10 % off",
           lambda v: round(v["filtered_initial"], 1) == 63.1
           and round(v["filtered_final"], 1) == 125.3
           and abs(relative_difference(v["r_to_y_initial"], 63.1)) > 0.1
           and abs(relative_difference(v["r_to_y_final"], 125.3)) > 0.1),
    _claim("pd_margins", "Table II",
           "PD: PM {pd_phase_margin_deg_paper:.1f}°, S_m {pd_stability_margin_paper:.2f}; "
           "retuned PD: PM {pd_retuned_phase_margin_deg_paper:.1f}°, "
           "S_m {pd_retuned_stability_margin_paper:.2f}",
           "not reproduced", _pd_margins,
           "PM {pd_phase_margin_deg:.1f}°, S_m {pd_stability_margin:.3f}; "
           "PM {pd_retuned_phase_margin_deg:.1f}°, S_m {pd_retuned_stability_margin:.3f} "
           "(derivative filter of eq. (34))",
           "every figure more than 10 % below the printed one",
           lambda v: all(relative_difference(v[f"{c}_{m}"], v[f"{c}_{m}_paper"]) < -0.1
                         for c in PD_GAINS for m in ("phase_margin_deg", "stability_margin")),
           ("qube_table2",)),
    _claim("pd_unfiltered_derivative", "Table II",
           "PD phase margins 66.5° and 78.3°",
           "beyond the paper", _pd_unfiltered,
           "an unfiltered derivative gives {pd:.1f}° and {pd_retuned:.1f}°: it does not "
           "reproduce the printed pair either",
           "at least one of the two more than 5° from its printed value",
           lambda v: abs(v["pd"] - 66.5) > 5 or abs(v["pd_retuned"] - 78.3) > 5),
    _claim("pd_bandwidth", "Table II",
           "PD bandwidth {pd_paper:.1f} rad/s",
           "reproduced", _pd_bandwidth,
           "{pd:.2f} rad/s, the reference-to-angle bandwidth with the set-point weight c = 0",
           "equal at the printed precision (0.1 rad/s)",
           lambda v: round(v["pd"], 1) == v["pd_paper"], ("qube_table2",)),
    _claim("pd_retuned_bandwidth", "Table II",
           "retuned PD bandwidth {pd_retuned_paper:.1f} rad/s",
           "not reproduced", _pd_bandwidth,
           "{pd_retuned:.1f} rad/s by the same definition that reproduces the PD's",
           "more than 10 % below the printed value",
           lambda v: relative_difference(v["pd_retuned"], v["pd_retuned_paper"]) < -0.1,
           ("qube_table2",)),
    _claim("pd_settling", "Table II",
           "T_s (2 %): PD {pd_paper:.1f} ms, retuned PD {pd_retuned_paper:.1f} ms",
           "not reproduced", _pd_settling,
           "{pd:.1f} ms and {pd_retuned:.1f} ms at 500 Hz ({pd_1khz:.1f} and "
           "{pd_retuned_1khz:.1f} ms at 1 kHz): the linear model with the workbook gains "
           "is slower than the printed responses",
           "every settling time more than 20 % above the printed one, at both rates",
           _pd_settling_holds, ("qube_table2", "qube_fig3")),
    _claim("fig3", "Fig. 3",
           "the CNF settles faster than both PDs; the strictly linear law follows it while "
           "the error is large, then the nonlinear part brakes (the notch)",
           "reproduced", _fig3,
           "CNF {cnf:.1f} ms, PD {pd:.1f} ms, retuned PD {pd_retuned:.1f} ms (1 kHz: "
           "{cnf_1khz:.1f}, {pd_1khz:.1f}, {pd_retuned_1khz:.1f} ms); the linear law "
           "overshoots {linear_overshoot:.1f} % and settles in {linear:.1f} ms "
           "({linear_1khz:.1f} ms at 1 kHz), at most {gap_counts:.0f} count from the CNF "
           "while more than half of the step is left; u_N reaches {u_n_min:.1f} V",
           "CNF fastest at both rates; linear law within one count while |e| > 1 rad, "
           "overshoot > 20 %, settling > 3× the CNF's; u_N below −3 V",
           _fig3_holds, ("qube_fig3",)),
    _claim("fig5_light_load", "Fig. 5",
           "the CNF is much better with smaller loads",
           "not reproduced", _fig5,
           "with disc mass and radius −30 % the CNF reaches {cnf_light_at_50ms:.2f} rad at "
           "50 ms and then creeps in (the final-system pole near the invariant zero at "
           "{zero:.3f} rad/s): {cnf_light:.1f} ms against {pd_light:.1f} ms for the PD",
           "the PD settles first under the light disc",
           lambda v: v["pd_light"] < v["cnf_light"], ("qube_fig5",)),
    _claim("fig5_heavy_load", "Fig. 5",
           "the PD seems to be better when the load increases",
           "reproduced", _fig5,
           "with +30 % the PD settles in {pd_heavy:.1f} ms, the CNF in {cnf_heavy:.1f} ms "
           "with {cnf_heavy_overshoot:.1f} % overshoot (nominal: CNF {cnf_nominal:.1f} ms, "
           "PD {pd_nominal:.1f} ms)",
           "the PD settles first under the heavy disc, the CNF under the nominal one",
           lambda v: v["pd_heavy"] < v["cnf_heavy"] and v["cnf_nominal"] < v["pd_nominal"],
           ("qube_fig5",)),
    _claim("fig4_nyquist", "Fig. 4",
           "Nyquist plots of the CNF (ρ = 0, ρ = −β) and both PDs; the maximum "
           "sensitivities of all control systems are less than 2",
           "reproduced", _fig4,
           "closest distances to −1: {cnf_initial:.3f}, {cnf_final:.3f}, {pd:.3f}, "
           "{pd_retuned:.3f} (Table II's stability margins), no encirclement of −1",
           "every distance above 0.5 (|S| < 2), none encircles −1, each distance equals "
           "the stability margin of the same loop to 1e-6",
           _fig4_holds, ("qube_table2",)),
    _claim("fig6_7_beta", "Figs. 6–7",
           "experiments with β = 0.23 (\"a small overshoot\" made the authors reselect β), "
           "the CNF settling as in simulation (56.8 ms)",
           "beyond the paper", _fig6_7,
           "with eq. (11)'s α0 = 1/|r − y| the CNF creeps in and settles in "
           "{cnf_beta023:.1f} ms; read as α0 = 1 rad⁻¹ it settles in "
           "{cnf_beta023_alpha0_1:.1f} ms with {overshoot:.1f} % overshoot",
           "the α0 = 1 reading within 10 % of 56.8 ms with 0–2 % overshoot, eq. (11)'s "
           "reading above 140 ms",
           lambda v: abs(relative_difference(v["cnf_beta023_alpha0_1"], 56.8)) < 0.1
           and 0 < v["overshoot"] < 2 and v["cnf_beta023"] > 140, ("qube_fig6_7",)),
    _claim("fig7_twenty_percent", "Figs. 6–7",
           "the retuned PD's settling time is still about 20 % slower than the CNF's",
           "not reproduced", _fig6_7,
           "retuned PD {pd_retuned:.1f} ms, {ratio:.2f}× the CNF's "
           "{cnf_beta023_alpha0_1:.1f} ms; it does improve on the workbook PD ({pd:.1f} ms)",
           "the ratio above 1.5 (the printed 71.1/56.8 is 1.25), the retuned PD faster "
           "than the workbook PD",
           lambda v: v["ratio"] > 1.5 and v["pd_retuned"] < v["pd"], ("qube_fig6_7",)),
)
