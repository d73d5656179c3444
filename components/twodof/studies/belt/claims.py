"""Claims about seed 000: Chen & Tsai (2018), belt-driven servo, H∞ loop shaping.

Every result the documentation states about the paper's Section V, computed. Topics, one
table each on the seed page:

``design``
    The design chain of Section V.A (γ_opt, coprime factors, PI gains) and the models
    twodof adds (the two-mass belts against W_u, the encoder's speed quantum).
``Fig. 11``
    The figures printed beside Fig. 11 (bandwidths, ‖W_u Ω‖∞, ω_R) for the three parameter
    sets of :func:`~twodof.studies.belt.hinf_design.design_belt`, and the co-simulated sine gains of
    ``belt_fig11`` against |T|.
``Fig. 12``, ``Fig. 14``, ``Fig. 15``
    The co-simulated time responses (``belt_fig12``, ``belt_fig14``, ``belt_fig15``) and,
    for Fig. 15, ‖W_u Ω_DS‖∞ against the switching breakpoint ω_ψ.
``errata``
    the errata of docs/studies/belt.md, each erratum's numerical consequence.

The design figures come from :mod:`twodof.studies.belt.hinf_design` and
:mod:`twodof.studies.belt.loop_analysis`
directly (no FMU); the shared computations (the designs, :func:`belt_metrics` per parameter
set) are cached, so all claims share one of each. The printed numbers are the paper's,
written out in the ``paper`` templates; the analysis modules are imported on first use.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from twodof.claims.record import Claim, Runs, Values, relative_difference
from twodof.models.belt import B_NOMINAL, J_NOMINAL, KT_NOMINAL

if TYPE_CHECKING:
    from twodof.results.run_result import Result
    from twodof.studies.belt.hinf_design import BeltDesign

__all__ = ["CLAIMS"]

#: Parameter sets of :func:`~twodof.studies.belt.hinf_design.design_belt`.
_SETS = ("corrected", "printed", "central")
#: The TDOF structures (the co-simulated cases of that name).
_TDOF = ("double_loop", "reference_feedforward", "dynamic_switching")
#: Table 1's inertia [kg·m²] (Section V.A's P_n uses J_NOMINAL, models/belt.py).
_J_TABLE1 = 0.0053
#: [rad/s] The switching breakpoints of ``belt_fig15`` and two limits of the curve.
_OMEGA_PSI = (10.0, 32.0, 100.0, 300.0)
_OMEGA_PSI_LIMITS = (1e-3, 1e5)
#: Figures of :func:`belt_metrics` the reduced K is compared on.
_FIGURES = ("bandwidth_sdof_3db", "bandwidth_tdof_3db", "bandwidth_sdof", "bandwidth_tdof",
            "hinf_Wu_Omega_K", "hinf_Wu_Omega_CK", "hinf_Wu_Omega_DS", "omega_R.tight",
            "omega_R.loose", "omega_bound_eq20")


def _rounds_to(value: float, printed: float, decimals: int) -> bool:
    """``value`` lies within half a unit of ``printed``'s last digit (a hair of slack)."""
    return abs(value - printed) <= 0.5 * 10.0**-decimals * (1 + 1e-9)


def _speed_quantum(period: float, counts: float) -> float:
    """[rad/s] One encoder count per sample: the measured speed's resolution."""
    return 2 * math.pi / counts / period


def _plant_setting(case: Any) -> tuple[float, float]:
    """Return a scenario case's plant ``(period [s], encoder counts per revolution)``."""
    (plant,) = [c for c in case.loop.components if c.name == "plant"]
    return float(plant.period), float(plant.parameters["encoder_counts"])


def _quantum(result: Result, case: str) -> float:
    """[rad/s] The speed quantum of one case of a run, from its own plant's setting."""
    return _speed_quantum(*_plant_setting(result.scenario.case(case)))


def _fig12_setting(runs: Runs) -> dict[str, float]:
    """Return ``belt_fig12``'s setting, as its run (FMUs from the runs' own directory) had it.

    The speed command [rad/s], the plant's period [s] and encoder counts, and the paper's
    tracking tolerance (``plot.error_band``, the fraction drawn on its error panel).
    """
    scenario = runs("belt_fig12").scenario
    case = scenario.case("dynamic_switching")
    period, counts = _plant_setting(case)
    band = scenario.plot.error_band
    if band is None:
        raise ValueError("belt_fig12 states no plot.error_band (the paper's 0.2 %)")
    speed = float(case.loop.sources["r"](case.loop.stop_time))  # the command's end value
    return {"speed": speed, "period": period,
            "counts": counts, "tolerance": band}


# ----------------------------------------------------------------------- shared, cached


@functools.cache
def _design(parameter_set: str) -> BeltDesign:
    from twodof.studies.belt.hinf_design import design_belt

    return design_belt(parameter_set)


@functools.cache
def _plants() -> Mapping[str, Any]:
    """Return the tight and loose belts' transfer functions current → motor speed."""
    from twodof.models.belt import belt_variant
    from twodof.studies.belt.hinf_design import plant_tf

    return {name: plant_tf(belt_variant(name)) for name in ("tight", "loose")}


@functools.cache
def _metrics(parameter_set: str) -> Mapping[str, float]:
    from twodof.studies.belt.loop_analysis import belt_metrics

    return belt_metrics(_design(parameter_set), dict(_plants()))


@functools.cache
def _reduced_metrics() -> Mapping[str, float]:
    """:func:`belt_metrics` of the corrected design with K replaced by ``K_reduced``."""
    import dataclasses

    from twodof.studies.belt.loop_analysis import belt_metrics

    d = _design("corrected")
    return belt_metrics(dataclasses.replace(d, K=d.K_reduced), dict(_plants()))


@functools.cache
def _omega_ds_curve() -> tuple[float, ...]:
    """‖W_u Ω_DS‖∞ at the low limit, ``belt_fig15``'s breakpoints and the high limit."""
    from twodof.studies.belt.loop_analysis import robust_stability_vs_omega_psi

    lo, hi = _OMEGA_PSI_LIMITS
    values = robust_stability_vs_omega_psi(_design("corrected"), (lo, *_OMEGA_PSI, hi))
    return tuple(float(v) for v in values)


def _grid(lo: float, hi: float, points: int) -> Any:
    import numpy as np

    return np.logspace(lo, hi, points)


# ------------------------------------------------------------------------------ design


def _gamma_opt(runs: Runs) -> Values:
    return {"gamma_opt": _design("corrected").gamma_opt}


def _coprime_factors(runs: Runs) -> Values:
    import control
    import numpy as np

    d = _design("corrected")
    den = np.ravel(control.tfdata(d.Wd)[1])
    return {"a11": d.A_H[0, 0], "a12": d.A_H[0, 1], "a21": d.A_H[1, 0], "a22": d.A_H[1, 1],
            "h1": d.H[0, 0], "h2": d.H[1, 0], "wd1": den[1] / den[0], "wd0": den[2] / den[0]}


def _coprime_holds(v: Values) -> bool:
    printed = {"a11": -2.77, "a12": -502.34, "a21": 0.85, "a22": -29.27, "h1": -0.99,
               "h2": -0.06, "wd1": 32.04}
    return (all(_rounds_to(v[k], p, 2) for k, p in printed.items())
            and _rounds_to(v["wd0"], 509.9, 1))


def _pi_gains(runs: Runs) -> Values:
    from twodof.studies.belt.hinf_design import pi_pole_placement

    cp46, ci46 = pi_pole_placement(J=J_NOMINAL)
    cp53, ci53 = pi_pole_placement(J=_J_TABLE1)
    return {"cp46": cp46, "ci46": ci46, "cp53": cp53, "ci53": ci53, "J": J_NOMINAL,
            "J53": _J_TABLE1}


def _belts(runs: Runs) -> Values:
    import numpy as np

    from twodof.design.frequency import crossing_frequency, frequency_response
    from twodof.models.belt import belt_variant
    from twodof.studies.belt.hinf_design import WU, nominal_plant

    out: dict[str, float] = {"nyquist": math.pi / _fig12_setting(runs)["period"]}
    w = _grid(-2, 6, 8001)  # 1000 points per decade
    crossings = []
    for name, P in _plants().items():
        def ratio(wv: Any, P: Any = P) -> Any:
            dev = frequency_response(P, wv) / frequency_response(nominal_plant(), wv) - 1
            return np.abs(dev) / np.abs(frequency_response(WU, wv))

        out[f"ratio_{name}"] = float(np.max(ratio(w)))
        crossings.append(crossing_frequency(ratio, _grid(-2, 9, 1101), 1.0,
                                            direction="above"))
        b = belt_variant(name)
        out[f"res_{name}"] = math.sqrt(b.k_belt * (b.J_m + b.J_l) / (b.J_m * b.J_l)) / (
            2 * math.pi)
    out["cross_e6"] = min(crossings) / 1e6
    return out


def _encoder(runs: Runs) -> Values:
    setting = _fig12_setting(runs)
    q = _speed_quantum(setting["period"], setting["counts"])
    return {"q": q, "q_rpm": q * 30 / math.pi,
            "q_2500": _speed_quantum(setting["period"], 10_000),
            "limit": setting["tolerance"] * setting["speed"]}


# ----------------------------------------------------------------------------- Fig. 11


def _per_set(metric: str) -> Values:
    return {name: _metrics(name)[metric] for name in _SETS}


def _sdof_bandwidth(runs: Runs) -> Values:
    v = dict(_per_set("bandwidth_sdof_3db"))
    m = _metrics("corrected")
    v["rel"] = relative_difference(v["corrected"], 34.51)
    v["def_gap"] = abs(m["bandwidth_sdof"] / m["bandwidth_sdof_3db"] - 1)
    return v


def _omega_r(runs: Runs) -> Values:
    return {f"{name}_{belt}": _metrics(name)[f"omega_R.{belt}"]
            for name in _SETS for belt in ("tight", "loose")}


def _omega_r_holds(v: Values) -> bool:
    tight, loose = v["corrected_tight"], v["corrected_loose"]
    return (loose < 155.8 < tight and abs(relative_difference(tight, 155.8)) > 0.1
            and abs(relative_difference(loose, 155.8)) > 0.1)


def _sine_gains(runs: Runs) -> Values:
    result = runs("belt_fig11")
    m = result.metric_values
    sampled, continuous = [], []
    for case in result.frames:
        for i in range(1, 6):
            gain = float(m[f"{case}.gain[{i}]"])
            sampled.append(abs(gain / float(m[f"{case}.gain_sampled[{i}]"]) - 1))
            continuous.append(abs(gain / float(m[f"{case}.gain_computed[{i}]"]) - 1))
    return {"sampled": max(sampled), "continuous": max(continuous), "n": len(sampled),
            "cases": len(result.frames)}


# ----------------------------------------------------------------------------- Fig. 12


def _exact_peak(frame: Any) -> float:
    return float((frame["r"] - frame["plant.omega_exact"]).abs().max())


def _fig12_tracking(runs: Runs) -> Values:
    result = runs("belt_fig12")
    m = result.metric_values
    band = result.scenario.plot.error_band or math.nan  # the paper's 0.2 %, drawn there
    speed = float(result.frames["sdof"]["r"].iloc[-1])
    out: dict[str, float] = {"limit": band * speed, "q": _quantum(result, "sdof")}
    for case in ("sdof", *_TDOF):
        out[case] = float(m[f"{case}.peak_error"])
        out[f"{case}_exact"] = _exact_peak(result.frames[case])
    return out


def _fig12_tracking_holds(v: Values) -> bool:
    return all(v[f"{c}_exact"] <= v["limit"] and v[c] <= v["limit"] + v["q"]
               and v[c] < v["sdof"] / 10 for c in _TDOF)


def _fig12_rates(runs: Runs) -> Values:
    result = runs("belt_fig12")
    m = result.metric_values
    out: dict[str, float] = {}
    for label, case in (("10k", "dynamic_switching"), ("5k", "dynamic_switching_5khz"),
                        ("1k", "dynamic_switching_1khz")):
        frame = result.frames[case]
        out[f"peak_{label}"] = float(m[f"{case}.peak_error"])
        out[f"exact_{label}"] = _exact_peak(frame)
        out[f"q_{label}"] = _quantum(result, case)
    return out


# ----------------------------------------------------------------------------- Fig. 14


def _fig14_peaks(runs: Runs) -> Values:
    result = runs("belt_fig14")
    out = {case: float(result.metric_values[f"{case}.max_abs_error"])
           for case in ("sdof", *_TDOF)}
    out["q"] = _quantum(result, "sdof")
    return out


def _fig14_peaks_holds(v: Values) -> bool:
    margin = 10 * v["q"]
    return (v["double_loop"] + margin < v["dynamic_switching"]
            < v["reference_feedforward"] - margin)


def _fig14_sdof_rff(runs: Runs) -> Values:
    result = runs("belt_fig14")
    sdof, rff = result.frames["sdof"], result.frames["reference_feedforward"]
    after = sdof["time"] >= 5.0
    diff = float((sdof["plant.omega"] - rff["plant.omega"])[after].abs().max())
    q = _quantum(result, "sdof")
    m = result.metric_values
    peak_sdof = float(m["sdof.max_abs_error"])
    peak_rff = float(m["reference_feedforward.max_abs_error"])
    return {"diff": diff, "q": q, "counts": diff / q, "sdof": peak_sdof, "rff": peak_rff,
            "peak_counts": abs(peak_sdof - peak_rff) / q}


def _recovery(frame: Any, q: float) -> tuple[float, float]:
    """Relative undershoot of the error's recovery after the load step, and its reversals.

    Returns ``(−min e / max e after the peak, sign changes of e)``; the sign changes count
    only excursions beyond three speed quanta, so quantization chatter of a count or two
    around zero is not an oscillation.
    """
    after = (frame["time"] >= 5.0).to_numpy()
    e = (frame["r"] - frame["plant.omega"]).to_numpy()[after]
    peak = int(e.argmax())
    tail = e[peak:]
    signs = [1 if x > 0 else -1 for x in tail if abs(x) > 3 * q]
    reversals = sum(a != b for a, b in itertools.pairwise(signs))
    return float(-tail.min() / e[peak]), float(reversals)


def _oscillation(runs: Runs) -> Values:
    out: dict[str, float] = {}
    for scenario, cases in (("belt_fig14", ("sdof", *_TDOF)),
                            ("belt_fig15", tuple(f"psi_{w:.0f}" for w in _OMEGA_PSI))):
        result = runs(scenario)
        for case in cases:
            frame = result.frames[case]
            q = _quantum(result, case)
            out[f"{case}_under"], out[f"{case}_reversals"] = _recovery(frame, q)
    out.update({f"{k}_pct": 100 * v for k, v in list(out.items()) if k.endswith("_under")})
    return out


def _fig14_oscillation_holds(v: Values) -> bool:
    others = ("sdof", "reference_feedforward", "dynamic_switching")
    return (all(v["double_loop_under"] > v[f"{c}_under"] for c in others)
            and all(v["double_loop_reversals"] > v[f"{c}_reversals"] for c in others))


# ----------------------------------------------------------------------------- Fig. 15


def _fig15_peaks(runs: Runs) -> Values:
    result = runs("belt_fig15")
    out = {f"p{w:.0f}": float(result.metric_values[f"psi_{w:.0f}.max_abs_error"])
           for w in _OMEGA_PSI}
    out["q"] = _quantum(result, "psi_32")
    return out


def _fig15_peaks_holds(v: Values) -> bool:
    peaks = [v[f"p{w:.0f}"] for w in _OMEGA_PSI]
    return all(a - b > 10 * v["q"] for a, b in itertools.pairwise(peaks))


def _fig15_between(runs: Runs) -> Values:
    fig14, fig15 = runs("belt_fig14").metric_values, runs("belt_fig15").metric_values
    peaks = [float(fig15[f"psi_{w:.0f}.max_abs_error"]) for w in _OMEGA_PSI]
    return {"dl": float(fig14["double_loop.max_abs_error"]),
            "rff": float(fig14["reference_feedforward.max_abs_error"]),
            "lowest": min(peaks), "highest": max(peaks),
            "same_32": abs(float(fig15["psi_32.max_abs_error"])
                           - float(fig14["dynamic_switching.max_abs_error"]))}


def _fig15_robustness(runs: Runs) -> Values:
    curve = _omega_ds_curve()
    m = _metrics("corrected")
    out = {"lo": curve[0], "hi": curve[-1], "omega_k": m["hinf_Wu_Omega_K"],
           "omega_ck": m["hinf_Wu_Omega_CK"]}
    out |= {f"at{w:.0f}": value for w, value in zip(_OMEGA_PSI, curve[1:-1], strict=True)}
    return out


def _fig15_robustness_holds(v: Values) -> bool:
    curve = [v["lo"], *(v[f"at{w:.0f}"] for w in _OMEGA_PSI), v["hi"]]
    return (all(a < b for a, b in itertools.pairwise(curve)) and curve[-1] < 1
            and abs(relative_difference(v["lo"], v["omega_k"])) <= 1e-3
            and abs(relative_difference(v["hi"], v["omega_ck"])) <= 5e-3)


# ------------------------------------------------------------------------------ errata


def _pn_inertia(runs: Runs) -> Values:
    return {"pole46": B_NOMINAL / J_NOMINAL, "pole53": B_NOMINAL / _J_TABLE1, "J": J_NOMINAL,
            "J53": _J_TABLE1, "Kt": KT_NOMINAL, "B": B_NOMINAL}


def _shaped_plant(runs: Runs) -> Values:
    import control

    from twodof.studies.belt.hinf_design import shaped_plant_from_weights

    ps5 = shaped_plant_from_weights()
    gain = float(control.tfdata(ps5)[0][0][0][0])
    poles = sorted(float(-p.real) for p in ps5.poles())
    return {"gain": gain, "ratio": 2.55 / gain, "zero": float(-ps5.zeros().real[0]),
            "pole0": poles[0], "pole": poles[1]}


def _shaped_plant_holds(v: Values) -> bool:
    return (_rounds_to(v["gain"], 0.00433, 5) and v["ratio"] > 100
            and v["zero"] == 200.0 and v["pole0"] == 0.0 and _rounds_to(v["pole"], 0.26, 2))


def _k_gain(runs: Runs) -> Values:
    import numpy as np

    from twodof.design.frequency import frequency_response
    from twodof.studies.belt.hinf_design import K_INF_PRINTED

    d = _design("corrected")
    w = _grid(-2, 5, 1401)
    product = frequency_response(d.Pn * d.K, w) / frequency_response(d.Ps * K_INF_PRINTED, w)
    return {"gain": d.K_gain, "formula": 2.55 * J_NOMINAL / KT_NOMINAL * 1.12,
            "product_error": float(np.max(np.abs(product - 1)))}


def _central(runs: Runs) -> Values:
    import control
    import numpy as np

    d = _design("central")
    K = d.K_inf_central
    num, den = (np.trim_zeros(np.ravel(x), "f") for x in control.tfdata(K)[:2])
    zeros = sorted(float(-z.real) for z in K.zeros())
    poles = sorted(float(-p.real) for p in K.poles())
    return {"gain": num[0] / den[0], "zero": zeros[0], "pole_slow": poles[0],
            "pole_fast": poles[-1], "num_degree": len(num) - 1, "den_degree": len(den) - 1,
            "cost_central": d.cost_K_inf, "cost_printed": _design("corrected").cost_K_inf}


def _pi_formula(runs: Runs) -> Values:
    formula, printed = _metrics("corrected"), _metrics("printed")
    return {"bw": formula["bandwidth_tdof_3db"], "ck": formula["hinf_Wu_Omega_CK"],
            "bw_printed": printed["bandwidth_tdof_3db"],
            "ck_printed": printed["hinf_Wu_Omega_CK"]}


def _pi_formula_holds(v: Values) -> bool:
    return (_rounds_to(v["bw"], 142.04, 2) and _rounds_to(v["ck"], 0.89, 2)
            and abs(relative_difference(v["bw_printed"], 142.04)) > 0.1
            and abs(relative_difference(v["ck_printed"], 0.89)) > 0.1)


def _bandwidth_definition(runs: Runs) -> Values:
    m = _metrics("corrected")
    return {"db3": m["bandwidth_tdof_3db"], "half": m["bandwidth_tdof"]}


@functools.cache
def _sdof_gain_for(target: float) -> tuple[float, float]:
    """K gains (−3 dB, half power) that put the corrected K's SDOF bandwidth at ``target``."""
    from scipy.optimize import brentq

    from twodof.design.frequency import bandwidth, frequency_response, log_grid

    d = _design("corrected")
    w = log_grid(-3, 7, 200)  # belt_metrics' grid

    def width(scale: float, drop_db: float | None) -> float:
        def T(wv: Any) -> Any:
            loop = scale * frequency_response(d.Pn, wv) * frequency_response(d.K, wv)
            return loop / (1 + loop)

        dc = abs(T(w[:1] * 1e-3)[0])
        return bandwidth(T, w, dc, drop_db=drop_db, refine="brent")

    gains = tuple(d.K_gain * brentq(lambda s, db=db: width(s, db) - target, 0.5, 1.2,
                                    xtol=1e-12) for db in (3.0, None))
    return gains[0], gains[1]


def _sdof_k_gain(runs: Runs) -> Values:
    db3, half = _sdof_gain_for(34.51)
    return {"gain": db3, "gain_half": half, "corrected": _design("corrected").K_gain}


def _sdof_k_gain_holds(v: Values) -> bool:
    return (all(_rounds_to(v[k], 0.0225, 4) for k in ("gain", "gain_half"))
            and v["gain"] > 1.05 * 0.01 and v["gain"] < v["corrected"] / 1.05)


def _eq20(runs: Runs) -> Values:
    import numpy as np

    from twodof.design.frequency import frequency_response

    d = _design("corrected")
    w = np.geomspace(461.8, 1e7, 2001)
    pn, k, c = (frequency_response(sys, w) for sys in (d.Pn, d.K, d.C))
    value = np.abs(1 + pn * c / ((1 + pn * c) * pn * k))
    return {"bound": _metrics("corrected")["omega_bound_eq20"], "min_above": float(value.min())}


def _cs_realization(runs: Runs) -> Values:
    from twodof.design.loop_shaping import normalized_left_coprime
    from twodof.studies.belt.hinf_design import CS_PRINTED, shaped_plant_realization

    out = {"zero": CS_PRINTED[1] / CS_PRINTED[0], "c2": CS_PRINTED[1]}
    for label, c2 in (("used", CS_PRINTED[1]), ("510", 510.0)):
        A, B, C = shaped_plant_realization((CS_PRINTED[0], c2))
        out[f"a12_{label}"] = float(normalized_left_coprime(A, B, C).A_H[0, 1])
    return out


def _reduced_k(runs: Runs) -> Values:
    exact, reduced = _metrics("corrected"), _reduced_metrics()
    change = max(abs(relative_difference(reduced[k], exact[k])) for k in _FIGURES)
    slow_exact = [v for k, v in exact.items() if k.startswith("max_pole_real.")]
    slow_reduced = [v for k, v in reduced.items() if k.startswith("max_pole_real.")]
    return {"change": change, "pole_hi": max(slow_exact), "pole_lo": min(slow_exact),
            "reduced_pole": max(slow_reduced), "b_over_j": B_NOMINAL / J_NOMINAL,
            "loops": len(slow_exact)}


def _reduced_k_holds(v: Values) -> bool:
    return (v["change"] < 4e-5 and v["reduced_pole"] < 0
            and all(abs(v[k] + v["b_over_j"]) <= 1e-9 * v["b_over_j"]
                    for k in ("pole_hi", "pole_lo")))


# ------------------------------------------------------------------------------ claims

CLAIMS: tuple[Claim, ...] = (
    # ---------------------------------------------------------------- design
    Claim(
        key="belt.gamma_opt", topic="design", verdict="reproduced",
        paper="γ_opt ≤ 2.44 (the design uses γ_o = 2.44)",
        compute=_gamma_opt,
        finding="γ_opt = {gamma_opt:.4f} (two Riccati equations on the printed P_s)",
        criterion="γ_opt ≤ 2.44, the paper's statement (γ_o = 2.44 is then achievable)",
        holds=lambda v: v["gamma_opt"] <= 2.44),
    Claim(
        key="belt.coprime_factors", topic="design", verdict="reproduced",
        paper="A_s + H C_s = [−2.77, −502.34; 0.85, −29.27], H = [−0.99; −0.06], "
              "W_d = M̃_s = s (s + 0.26)/(s² + 32.04 s + 509.9)",
        compute=_coprime_factors,
        finding="A_s + H C_s = [{a11:.4f}, {a12:.4f}; {a21:.4f}, {a22:.4f}], "
                "H = [{h1:.4f}; {h2:.4f}], W_d = s (s + 0.26)/(s² + {wd1:.4f} s + {wd0:.4f})",
        criterion="every entry within half a unit of its last printed digit (0.005; 0.05 for "
                  "509.9, which the exact {wd0:.2f} meets at exactly half a unit: the paper "
                  "cut the digit off)",
        holds=_coprime_holds),
    Claim(
        key="belt.pi_gains", topic="design", verdict="not reproduced",
        paper="C_P = 0.45, C_I = 18.25 by pole placement (ω_C = 10 Hz, ξ_C = 0.86)",
        compute=_pi_gains,
        finding="C_P = {cp46:.4f}, C_I = {ci46:.3f} with P_n's J = {J:.4f}; "
                "C_P = {cp53:.3f}, C_I = {ci53:.1f} with Table 1's J = {J53:.4f}",
        criterion="with either J both gains exceed the printed ones by more than 50 %: "
                  "no J of the paper gives 0.45 / 18.25",
        holds=lambda v: all(v[f"cp{j}"] > 1.5 * 0.45 and v[f"ci{j}"] > 1.5 * 18.25
                            for j in ("46", "53"))),
    Claim(
        key="belt.belts_inside_wu", topic="design", verdict="beyond the paper",
        paper="Fig. 2 draws the tight and loose belts (measured); eq. (1) bounds them by "
              "|P/P_n − 1| < |W_u|",
        compute=_belts,
        finding="two-mass models, resonance {res_tight:.1f} Hz (tight) and {res_loose:.1f} Hz "
                "(loose); largest |P/P_n − 1|/|W_u| on 0.01–1e6 rad/s {ratio_tight:.2f} "
                "(tight) and {ratio_loose:.2f} (loose); the ratio reaches 1 only from "
                "{cross_e6:.2f}·10⁶ rad/s on, where P/P_n tends to J/J_m while W_u rolls off",
        criterion="both ratios below 1 on 0.01–1e6 rad/s (1000 points per decade), and the "
                  "first crossing of 1 lies more than ten times above the Nyquist frequency "
                  "of the 10 kHz loop ({nyquist:.0f} rad/s): no loop twodof runs sees it",
        holds=lambda v: (v["ratio_tight"] < 1 and v["ratio_loose"] < 1
                         and v["cross_e6"] * 1e6 > 10 * v["nyquist"]),
        scenarios=("belt_fig12",)),
    Claim(
        key="belt.encoder_quantum", topic="design", verdict="beyond the paper",
        paper="— (the TDOF tracking error stays within 0.2 % of 1000 rpm, Fig. 12)",
        compute=_encoder,
        finding="2²⁰ counts/rev at 10 kHz: speed quantum {q:.3f} rad/s ({q_rpm:.2f} rpm); "
                "a 2500-line encoder (10 000 counts) would give {q_2500:.1f} rad/s",
        criterion="the 2²⁰-count quantum lies below 0.2 % of 1000 rpm ({limit:.3f} rad/s) "
                  "and the 2500-line one above it: only the finer encoder can show the "
                  "paper's tracking error",
        holds=lambda v: v["q"] < v["limit"] < v["q_2500"],
        scenarios=("belt_fig12",)),
    # ---------------------------------------------------------------- Fig. 11
    Claim(
        key="belt.tdof_bandwidth", topic="Fig. 11", verdict="reproduced",
        paper="TDOF tracking bandwidth 142.04 rad/s",
        compute=lambda runs: _per_set("bandwidth_tdof_3db"),
        finding="{corrected:.3f} rad/s corrected, {printed:.2f} with the printed K and C, "
                "{central:.3f} with the central K∞ (−3 dB, P = P_n; it depends on C only)",
        criterion="the corrected and central designs within 0.005 rad/s of 142.04, the "
                  "printed precision",
        holds=lambda v: _rounds_to(v["corrected"], 142.04, 2)
        and _rounds_to(v["central"], 142.04, 2)),
    Claim(
        key="belt.sdof_bandwidth", topic="Fig. 11", verdict="not reproduced",
        paper="SDOF tracking bandwidth 34.51 rad/s",
        compute=_sdof_bandwidth,
        finding="{corrected:.2f} rad/s corrected ({rel:+.1%}), {printed:.2f} with the printed "
                "K, {central:.2f} with the central K∞ (−3 dB, P = P_n)",
        criterion="every parameter set misses 34.51 by more than 5 %: far beyond the printed "
                  "precision and the {def_gap:.2%} between the −3 dB and half-power "
                  "definitions",
        holds=lambda v: all(abs(relative_difference(v[k], 34.51)) > 0.05 for k in _SETS)),
    Claim(
        key="belt.hinf_omega_k", topic="Fig. 11", verdict="reproduced",
        paper="‖W_u Ω_K‖∞ = 0.24",
        compute=lambda runs: _per_set("hinf_Wu_Omega_K"),
        finding="{corrected:.4f} corrected, {printed:.4f} with the printed K, {central:.4f} "
                "with the central K∞",
        criterion="the corrected and central designs within 0.005 of 0.24, the printed "
                  "precision",
        holds=lambda v: _rounds_to(v["corrected"], 0.24, 2)
        and _rounds_to(v["central"], 0.24, 2)),
    Claim(
        key="belt.hinf_omega_ck", topic="Fig. 11", verdict="reproduced",
        paper="‖W_u Ω_CK‖∞ = 0.89",
        compute=lambda runs: _per_set("hinf_Wu_Omega_CK"),
        finding="{corrected:.4f} corrected, {printed:.4f} with the printed K and C, "
                "{central:.4f} with the central K∞",
        criterion="the corrected design within 0.005 of 0.89, the printed precision",
        holds=lambda v: _rounds_to(v["corrected"], 0.89, 2)),
    Claim(
        key="belt.hinf_omega_ds", topic="Fig. 11", verdict="beyond the paper",
        paper="— (‖W_u Ω_DS‖∞ of dynamic switching, ω_ψ = 32 rad/s, is not printed)",
        compute=lambda runs: _per_set("hinf_Wu_Omega_DS"),
        finding="{corrected:.4f} corrected, {printed:.4f} with the printed K and C, "
                "{central:.4f} with the central K∞",
        criterion="below 1 for every parameter set: dynamic switching is robustly stable "
                  "against every |P/P_n − 1| < |W_u|",
        holds=lambda v: all(v[k] < 1 for k in _SETS)),
    Claim(
        key="belt.omega_r", topic="Fig. 11", verdict="not reproduced",
        paper="ω_R = 155.8 rad/s (read off Fig. 8 for the measured belts; ε not given)",
        compute=_omega_r,
        finding="ε = 0.1: tight {corrected_tight:.1f}, loose {corrected_loose:.1f} rad/s "
                "corrected; {printed_tight:.1f} / {printed_loose:.1f} with the printed K; "
                "{central_tight:.1f} / {central_loose:.1f} with the central K∞",
        criterion="both belts miss 155.8 by more than 10 % and bracket it (loose < 155.8 < "
                  "tight): our belts are models, the paper's were measured",
        holds=_omega_r_holds),
    Claim(
        key="belt.sine_gains", topic="Fig. 11", verdict="beyond the paper",
        paper="— (Fig. 11 is computed, not measured)",
        compute=_sine_gains,
        finding="{n:.0f} co-simulated gains (five sines, {cases:.0f} cases, 10 kHz) equal |T| "
                "of the sampled-data loop to {sampled:.1e} and the continuous |T| to "
                "{continuous:.2%}",
        criterion="sampled-data |T| within 2e-4 (the fit over two periods still sees the "
                  "weakly excited pole at −B/J decaying) and continuous |T| within 1 % (half "
                  "a sample of phase lag at 300 rad/s)",
        holds=lambda v: v["sampled"] <= 2e-4 and v["continuous"] <= 1e-2,
        scenarios=("belt_fig11",)),
    # ---------------------------------------------------------------- Fig. 12
    Claim(
        key="belt.fig12_tracking", topic="Fig. 12", verdict="reproduced",
        paper="1000 rpm s-curve: the TDOF structures track within 0.2 % (SDOF worse)",
        compute=_fig12_tracking,
        finding="peak tracking error, measured (exact speed): SDOF {sdof:.2f} "
                "({sdof_exact:.2f}) rad/s, double loop {double_loop:.3f} "
                "({double_loop_exact:.3f}), reference feedforward {reference_feedforward:.3f} "
                "({reference_feedforward_exact:.3f}), dynamic switching "
                "{dynamic_switching:.3f} ({dynamic_switching_exact:.3f})",
        criterion="each TDOF structure within 0.2 % of 1000 rpm ({limit:.3f} rad/s) on the "
                  "exact speed and within that plus one speed quantum ({q:.3f} rad/s) on the "
                  "measured one, and below a tenth of SDOF's",
        holds=_fig12_tracking_holds, scenarios=("belt_fig12",)),
    Claim(
        key="belt.fig12_sampling", topic="Fig. 12", verdict="beyond the paper",
        paper="—",
        compute=_fig12_rates,
        finding="dynamic switching, peak error measured (exact speed): 10 kHz {peak_10k:.3f} "
                "({exact_10k:.3f}) rad/s, 5 kHz {peak_5k:.3f} ({exact_5k:.3f}), 1 kHz "
                "{peak_1k:.3f} ({exact_1k:.3f}); the speed quantum is {q_10k:.3f}, "
                "{q_5k:.3f} and {q_1k:.3f} rad/s, so the measured peaks are partly "
                "quantization",
        criterion="on the exact speed 5 kHz within 1 % of 10 kHz (K's pole and zero stay "
                  "where designed) and 1 kHz more than 10 % worse (Tustin moves them)",
        holds=lambda v: (v["exact_5k"] < 1.01 * v["exact_10k"]
                         and v["exact_1k"] > 1.1 * v["exact_10k"]),
        scenarios=("belt_fig12",)),
    # ---------------------------------------------------------------- Fig. 14
    Claim(
        key="belt.fig14_peaks", topic="Fig. 14", verdict="reproduced",
        paper="1.6 N·m load step: the double loop rejects it best, reference feedforward "
              "worst, dynamic switching in between",
        compute=_fig14_peaks,
        finding="peak error after 5 s: SDOF {sdof:.2f} rad/s, double loop {double_loop:.2f}, "
                "reference feedforward {reference_feedforward:.2f}, dynamic switching "
                "(ω_ψ = 32) {dynamic_switching:.2f}",
        criterion="double loop < dynamic switching < reference feedforward, each gap more "
                  "than ten speed quanta ({q:.3f} rad/s each): not quantization",
        holds=_fig14_peaks_holds, scenarios=("belt_fig14",)),
    Claim(
        key="belt.fig14_sdof_equals_rff", topic="Fig. 14", verdict="reproduced",
        paper="SDOF and reference feedforward reject the disturbance alike (both S = "
              "1/(1 + P K))",
        compute=_fig14_sdof_rff,
        finding="after 5 s the measured speeds differ by at most {diff:.4f} rad/s "
                "({counts:.2f} encoder counts per sample); peaks {sdof:.3f} and {rff:.3f} "
                "rad/s",
        criterion="the speeds after 5 s and the peaks differ by at most one speed quantum "
                  "({q:.4f} rad/s; 1e-6 for rounding): the s-curve transients have died out, "
                  "only the quantization of two different angle histories remains",
        holds=lambda v: v["counts"] <= 1 + 1e-6 and v["peak_counts"] <= 1 + 1e-6,
        scenarios=("belt_fig14",)),
    Claim(
        key="belt.fig14_double_loop_oscillation", topic="Fig. 14", verdict="reproduced",
        paper="the oscillation appearing in the double loop's output response indicates the "
              "lower relative stability of the control system",
        compute=_oscillation,
        finding="after the load step the double loop's error recovers through an undershoot "
                "of {double_loop_under_pct:.0f} % of its peak and reverses sign "
                "{double_loop_reversals:.0f} times; dynamic switching "
                "{dynamic_switching_under_pct:.0f} % and {dynamic_switching_reversals:.0f}, "
                "reference feedforward {reference_feedforward_under_pct:.0f} % and "
                "{reference_feedforward_reversals:.0f}",
        criterion="the double loop's relative undershoot and its number of sign reversals "
                  "(excursions beyond three speed quanta, so quantization chatter does not "
                  "count) are the largest of the four structures",
        holds=_fig14_oscillation_holds, scenarios=("belt_fig14", "belt_fig15")),
    Claim(
        key="belt.fig14_switching_oscillation", topic="Fig. 14", verdict="not reproduced",
        paper="dynamic switching: without an obvious oscillation appearing in the output "
              "response",
        compute=_oscillation,
        finding="dynamic switching (ω_ψ = 32) undershoots by {dynamic_switching_under_pct:.0f} "
                "% of its peak, less than the double loop's {double_loop_under_pct:.0f} % and "
                "with fewer reversals, but plainly visible",
        criterion="its relative undershoot above 30 % (a third of the peak, obvious on the "
                  "plot) and below the double loop's",
        holds=lambda v: 0.3 < v["dynamic_switching_under"] < v["double_loop_under"],
        scenarios=("belt_fig14", "belt_fig15")),
    # ---------------------------------------------------------------- Fig. 15
    Claim(
        key="belt.fig15_oscillation", topic="Fig. 15", verdict="not reproduced",
        paper="a higher cut-off frequency of ψ leads to a better disturbance rejection with "
              "degradation in robust stability, where an obvious oscillation exists in the "
              "output response",
        compute=_oscillation,
        finding="the relative undershoot of the recovery does not grow with ω_ψ: "
                "{psi_10_under_pct:.0f} %, {psi_32_under_pct:.0f} %, {psi_100_under_pct:.0f} %, "
                "{psi_300_under_pct:.0f} % at ω_ψ = 10, 32, 100, 300 rad/s (the robustness "
                "measure does: belt.fig15_robustness)",
        criterion="the undershoot at ω_ψ = 300 rad/s within 5 percentage points of that at "
                  "10 rad/s, and all four within 10 points of each other",
        holds=lambda v: abs(v["psi_300_under"] - v["psi_10_under"]) < 0.05
        and max(v[f"psi_{w:.0f}_under"] for w in _OMEGA_PSI)
        - min(v[f"psi_{w:.0f}_under"] for w in _OMEGA_PSI) < 0.1,
        scenarios=("belt_fig14", "belt_fig15")),
    Claim(
        key="belt.fig15_peaks", topic="Fig. 15", verdict="reproduced",
        paper="a higher switching breakpoint ω_ψ rejects the load better",
        compute=_fig15_peaks,
        finding="peak error after the load step: ω_ψ = 10 → {p10:.2f} rad/s, 32 → {p32:.2f}, "
                "100 → {p100:.2f}, 300 → {p300:.2f}",
        criterion="strictly decreasing in ω_ψ, each step by more than ten speed quanta "
                  "({q:.3f} rad/s each)",
        holds=_fig15_peaks_holds, scenarios=("belt_fig15",)),
    Claim(
        key="belt.fig15_between", topic="Fig. 15", verdict="reproduced",
        paper="the dynamic switching structure lies between the double loop and the "
              "reference feedforward",
        compute=_fig15_between,
        finding="every ω_ψ's peak ({lowest:.2f} … {highest:.2f} rad/s) lies between the double "
                "loop's {dl:.2f} and reference feedforward's {rff:.2f} (Fig. 14's runs); "
                "ω_ψ = 32 repeats Fig. 14's dynamic switching (peaks {same_32:.1g} rad/s "
                "apart)",
        criterion="double loop < every ω_ψ's peak < reference feedforward, and the ω_ψ = 32 "
                  "run equals Fig. 14's to 1e-9 rad/s (the same loop, deterministic)",
        holds=lambda v: (v["dl"] < v["lowest"] and v["highest"] < v["rff"]
                         and v["same_32"] <= 1e-9),
        scenarios=("belt_fig14", "belt_fig15")),
    Claim(
        key="belt.fig15_robustness", topic="Fig. 15", verdict="reproduced",
        paper="the better rejection costs robust stability (higher ω_ψ, closer to the "
              "double loop)",
        compute=_fig15_robustness,
        finding="‖W_u Ω_DS‖∞ rises with ω_ψ: {lo:.3f} (ω_ψ → 0, = ‖W_u Ω_K‖∞ "
                "{omega_k:.3f}), {at10:.3f}, {at32:.3f}, {at100:.3f}, {at300:.3f} at ω_ψ = "
                "10, 32, 100, 300 rad/s, {hi:.3f} (ω_ψ → ∞, = ‖W_u Ω_CK‖∞ {omega_ck:.3f})",
        criterion="strictly increasing from ω_ψ = 1e-3 to 1e5 rad/s, below 1 throughout, "
                  "and the limits within 0.1 % of ‖W_u Ω_K‖∞ and 0.5 % of ‖W_u Ω_CK‖∞ "
                  "(ψ's tails at ω_ψ = 1e-3 and 1e5)",
        holds=_fig15_robustness_holds),
    # ---------------------------------------------------------------- errata
    Claim(
        key="belt.pn_inertia", topic="errata", verdict="erratum",
        paper="Table 1: J = {J53:.4f} kg·m²; Section V.A: P_n = {Kt:.2f}/({J:.4f} s + "
              "{B:.4f}) and P_s with the pole 0.26",
        compute=_pn_inertia,
        finding="B/J = {pole46:.5f} rad/s with J = {J:.4f}, {pole53:.5f} with {J53:.4f}; "
                "twodof follows Section V.A (J = {J:.4f} in P_n and in the PI formula)",
        criterion="only J = {J:.4f} gives the printed pole 0.26 (within 0.005, its printed "
                  "precision): Section V.A's J is the one the design used",
        holds=lambda v: _rounds_to(v["pole46"], 0.26, 2) and not _rounds_to(v["pole53"],
                                                                            0.26, 2)),
    Claim(
        key="belt.shaped_plant_weights", topic="errata", verdict="erratum",
        paper="eq. (5): P_s = α_e⁻¹ α_u W_e P_n W_u⁻¹ = 2.55 (s + 200)/(s (s + 0.26))",
        compute=_shaped_plant,
        finding="eq. (5) from the printed W_u, W_e gives {gain:.5f} (s + {zero:.0f})/"
                "(s (s + {pole:.5f})), 1/{ratio:.1f} of the printed gain; the design uses "
                "P_s as printed",
        criterion="zero and poles agree with the printed ones (0.26 to its precision), the "
                  "gain rounds to 0.00433 and is more than 100 times below 2.55: not a "
                  "rounding, the printed weights cannot produce the printed P_s",
        holds=_shaped_plant_holds),
    Claim(
        key="belt.cs_realization", topic="errata", verdict="erratum",
        paper="A_s + H C_s entry (1, 2) = −502.34, for P_s = 2.55 (s + 200)/(s (s + 0.26)), "
              "i.e. C_s = [2.55, 510]",
        compute=_cs_realization,
        finding="C_s = [2.55, {c2:.2f}] (zero {zero:.2f}) gives {a12_used:.4f}; C_s = "
                "[2.55, 510] gives {a12_510:.4f}",
        criterion="only C_s = [2.55, {c2:.2f}] rounds to the printed −502.34 (0.005): the "
                  "printed factors were computed with that realization",
        holds=lambda v: _rounds_to(v["a12_used"], -502.34, 2)
        and not _rounds_to(v["a12_510"], -502.34, 2)),
    Claim(
        key="belt.k_gain", topic="errata", verdict="erratum",
        paper="K = (P_s/P_n) K∞ = 0.01 (s + 9.67)(s + 200)(s + 2688)/(s (s + 48)(s + 1347))",
        compute=_k_gain,
        finding="(P_s/P_n) K∞ has the gain {gain:.6f} (= 2.55 J/K_t · 1.12 = {formula:.6f}); "
                "P_n K equals P_s K∞ to {product_error:.0e}",
        criterion="the gain equals the closed form to 1e-12 and is more than twice the "
                  "printed 0.01, and P_n K = P_s K∞ to 1e-9 on 0.01–1e5 rad/s: the printed "
                  "gain is not (P_s/P_n) K∞",
        holds=lambda v: (v["gain"] > 2 * 0.01 and v["product_error"] <= 1e-9
                         and abs(relative_difference(v["gain"], v["formula"])) <= 1e-12)),
    Claim(
        key="belt.k_inf_not_central", topic="errata", verdict="erratum",
        paper="K∞ = 1.12 (s + 9.67)(s + 2688)/((s + 48)(s + 1347)), satisfying eq. (7) "
              "with γ_o = 2.44",
        compute=_central,
        finding="the central K∞ at γ = 2.44 is {gain:.0f} (s + {zero:.3f})/((s + "
                "{pole_slow:.2f})(s + {pole_fast:.0f})), cost {cost_central:.4f}; the printed "
                "K∞ costs {cost_printed:.4f}",
        criterion="the central K∞ is strictly proper (degrees {num_degree:.0f}/"
                  "{den_degree:.0f}) where the printed one is biproper, so it is not the "
                  "central one; and its cost exceeds 2.44 while the central one's does not: "
                  "the printed K∞ does not meet eq. (7) with γ_o = 2.44",
        holds=lambda v: (v["num_degree"] < v["den_degree"]
                         and v["cost_central"] <= 2.44 < v["cost_printed"])),
    Claim(
        key="belt.pi_formula", topic="errata", verdict="erratum",
        paper="C_P = 0.45, C_I = 18.25, with TDOF bandwidth 142.04 rad/s and ‖W_u Ω_CK‖∞ = "
              "0.89",
        compute=_pi_formula,
        finding="with the formula's C (corrected design): {bw:.2f} rad/s and {ck:.4f}; with "
                "the printed K and C: {bw_printed:.2f} rad/s and {ck_printed:.4f}",
        criterion="the formula's gains reproduce both at the printed precision (0.005) and "
                  "the printed gains miss both by more than 10 %: the printed figures came "
                  "from the formula's C, not from the printed one",
        holds=_pi_formula_holds),
    Claim(
        key="belt.bandwidth_definition", topic="errata", verdict="erratum",
        paper="TDOF bandwidth 142.04 rad/s (no level stated)",
        compute=_bandwidth_definition,
        finding="−3 dB below |T(0)| (MATLAB's bandwidth): {db3:.3f} rad/s; at |T(0)|/√2: "
                "{half:.3f} rad/s",
        criterion="the −3 dB bandwidth within 0.005 of 142.04 and the half-power one not: "
                  "142.04 is the −3 dB bandwidth",
        holds=lambda v: _rounds_to(v["db3"], 142.04, 2) and not _rounds_to(v["half"], 142.04,
                                                                          2)),
    Claim(
        key="belt.sdof_k_gain", topic="errata", verdict="beyond the paper",
        paper="SDOF bandwidth 34.51 rad/s with K's gain 0.01",
        compute=_sdof_k_gain,
        finding="the corrected K scaled to gain {gain:.5f} gives 34.51 rad/s at −3 dB "
                "({gain_half:.5f} at half power); the printed 0.01 and the corrected "
                "{corrected:.4f} do not",
        criterion="both gains round to 0.0225 and lie more than 5 % away from 0.01 and from "
                  "the corrected gain: neither K of the paper explains 34.51",
        holds=_sdof_k_gain_holds),
    Claim(
        key="belt.eq20_bound", topic="errata", verdict="not reproduced",
        paper="eq. (20): |1 + P_n C/((1 + P_n C) P_n K)| > 1 if ω ≥ 461.8 rad/s (Fig. 10)",
        compute=_eq20,
        finding="it exceeds 1 at every ω ≥ {bound:.1f} rad/s (Fig. 10); from 461.8 rad/s on "
                "its least value is {min_above:.1f}",
        criterion="the function exceeds 1 on all of 461.8–1e7 rad/s (the printed bound is "
                  "true) and from a frequency more than ten times lower (it is not tight)",
        holds=lambda v: v["min_above"] > 1 and v["bound"] < 461.8 / 10),
    Claim(
        key="belt.reduced_k", topic="errata", verdict="beyond the paper",
        paper="K third order (the dipole (s + B/J)/(s + 0.26) cancelled)",
        compute=_reduced_k,
        finding="the exact K = (P_s/P_n) K∞ leaves a slow, weakly excited closed-loop pole "
                "at {pole_hi:.5f} rad/s in each of the {loops:.0f} loops (four structures, "
                "two belts; with the reduced K the slowest is {reduced_pole:.1f}); the "
                "reduced K changes every design figure by at most {change:.1e}",
        criterion="every figure (bandwidths, ‖W_u Ω‖∞, ω_R, eq. 20's bound) within 4e-5 "
                  "relative, far below any printed precision; every loop stable, the exact "
                  "K's slowest pole at −B/J to 1e-9",
        holds=_reduced_k_holds),
)
