"""Frequency-domain analysis of a scenario case, from the parameters its FMUs run with.

``[analysis] kind = "belt_loop"`` takes the case's ``Switching2DOFController`` and
``BeltServoPlant``, rebuilds K, C, P_n, ψ and the plant of the selected belt from the
parameters the case runs with, and returns the figures of seed 000 (γ_opt, bandwidths,
‖W_u Ω‖∞, ω_R) together with |T|, |S|, |Ω| of the case's structure on a frequency grid, both
continuous and as the sampled-data loop at the controller's period (the latter is what a
co-simulation measures exactly).

``[analysis] kind = "qube_loop"`` takes the case's controller (``CNFController`` or
``PDController``) and ``QubeServo2`` plant, reads every parameter as the case sets it (the
FMU's start value unless the scenario overrides it), rebuilds the continuous-time design
and returns the figures of seed 002's Table II. For the CNF controller both the initial
(``ρ = 0``) and the final (``ρ = −β``) system are analysed; their metrics carry the suffixes
``_initial`` and ``_final``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import fields
from typing import Any

import control
import numpy as np

from twodof.cosim.master import Master
from twodof.design.belt import (
    STRUCTURES,
    WU,
    belt_metrics,
    design_belt,
    loop_responses,
    nominal_plant,
    plant_tf,
)
from twodof.design.cnf import CNFDesign
from twodof.design.loop_shaping import frequency_response
from twodof.design.qube_analysis import cnf_loop, cnf_r_to_y, loop_metrics, pd_loop, pd_r_to_y
from twodof.errors import ConfigError
from twodof.models.belt import belt_from_code
from twodof.models.cnf import STRUCTURED_NAMES
from twodof.models.qube import QubeParameters
from twodof.models.switching import K_LENGTH

__all__ = ["BeltAnalysis", "belt_loop_analysis", "qube_loop_metrics"]

_METRICS = ("gain_margin", "phase_margin_deg", "stability_margin", "crossover_frequency",
            "bandwidth_T", "bandwidth_filtered", "bandwidth_r_to_y")


def _component(master: Master, role: str, identifiers: tuple[str, ...]) -> str:
    for comp in master.loop.components:
        if comp.role == role and master.descriptions[comp.name].model_identifier in identifiers:
            return comp.name
    raise ConfigError(f"needs a {role} FMU among {', '.join(identifiers)}",
                      key="analysis.kind", value="qube_loop")


def _cnf_design(p: Mapping[str, float], plant: QubeParameters) -> CNFDesign:
    A, B, C = plant.state_space()
    g = {field: float(p[name]) for field, name in STRUCTURED_NAMES.items()}
    K = np.array([g["K1"], g["K2"]])
    return CNFDesign(
        A=A, B=B, C=C, K=K, Rs=g["Rs"], P=np.full((2, 2), np.nan),
        Kn=np.array([g["Kn1"], g["Kn2"]]), L_R=g["L_R"], F=g["F"], G=g["G"], H=g["H"],
        filter_num=(g["Tz"], 1.0), filter_den=(g["Tp"], 1.0),
        poles=np.linalg.eigvals(A - B @ K[None, :]),
    )


def qube_loop_metrics(master: Master) -> dict[str, float]:
    """Table II figures of the case run by ``master`` (loop broken at the plant input).

    Returns
    -------
    dict
        ``gain_margin`` [-] (inf when the Nyquist curve never crosses the negative real
        axis), ``phase_margin_deg`` [deg], ``stability_margin`` = min |1 + L| [-],
        ``crossover_frequency``, ``bandwidth_T`` (of L/(1+L)), ``bandwidth_filtered``
        (of G_f·L/(1+L), CNF only) and ``bandwidth_r_to_y`` [rad/s]; CNF metrics end in
        ``_initial`` / ``_final``.
    """
    plant_name = _component(master, "plant", ("QubeServo2",))
    plant_values = master.parameter_values(plant_name)
    plant = QubeParameters(**{f.name: float(plant_values[f.name])
                              for f in fields(QubeParameters)})
    ctrl = _component(master, "controller", ("CNFController", "PDController"))
    p = master.parameter_values(ctrl)
    results: dict[str, float] = {}
    if master.descriptions[ctrl].model_identifier == "PDController":
        L = pd_loop(p["Kp"], p["Kd"], p["omega_f"], plant)
        ry = pd_r_to_y(p["Kp"], p["Kd"], p["omega_f"], p["b"], p["c"], plant)
        metrics = loop_metrics(L, closed_loop_r_to_y=ry)
        results.update({k: metrics[k] for k in _METRICS if k != "bandwidth_filtered"})
        return results
    design = _cnf_design(p, plant)
    gf = (design.filter_num, design.filter_den)
    for suffix, rho in (("initial", 0.0), ("final", -float(p["beta"]))):
        metrics = loop_metrics(cnf_loop(design, rho),
                               reference_filter=control.tf(*gf),
                               closed_loop_r_to_y=cnf_r_to_y(design, rho))
        results.update({f"{k}_{suffix}": metrics[k] for k in _METRICS})
    return results


#: Grid of the belt responses [rad/s]: 0.1 … 1e5, 100 points per decade.
BELT_GRID = np.logspace(-1, 5, 601)


@dataclasses.dataclass(frozen=True)
class BeltAnalysis:
    """Seed 000 figures of one case and its responses on :data:`BELT_GRID`.

    Attributes
    ----------
    metrics : dict of str to float
        Scalar figures (see :func:`belt_loop_analysis`).
    structure : str
        The case's structure.
    frequency : ndarray, shape (F,)
        [rad/s] Grid.
    T, S, Omega : ndarray of complex, shape (F,)
        Continuous-time tracking, sensitivity and robust-stability functions.
    inverse_Wu : ndarray, shape (F,)
        ``1/|W_u|``, the bound |Ω| must stay below.
    """

    metrics: dict[str, float]
    structure: str
    frequency: np.ndarray
    T: np.ndarray
    S: np.ndarray
    Omega: np.ndarray
    inverse_Wu: np.ndarray


def _sampled(sys: control.TransferFunction, T: float, method: str,
             w: np.ndarray) -> np.ndarray:
    """Response of ``sys`` discretized at period ``T`` [s], at ``z = exp(j w T)``."""
    return np.asarray(control.c2d(sys, T, method=method)(np.exp(1j * w * T)), dtype=complex)


def belt_loop_analysis(master: Master, frequencies: Sequence[float] = ()) -> BeltAnalysis:
    """Seed 000 figures of the case run by ``master``.

    Parameters
    ----------
    master : Master
        A checked master of a loop with a ``Switching2DOFController`` (role controller) and
        a ``BeltServoPlant`` (role plant).
    frequencies : sequence of float
        [rad/s] Where to report the case's |T| (those of a frequency-response test).

    Returns
    -------
    BeltAnalysis
        ``metrics`` holds ``gamma_opt`` [-] (of the printed shaped plant; does not depend on
        the FMU parameters); ``bandwidth_sdof``, ``bandwidth_tdof`` (P = P_n, −3 dB, the
        paper's definition) and ``…_half_power`` (|T(0)|/√2) [rad/s]; ``hinf_Wu_Omega_K``,
        ``hinf_Wu_Omega_CK``, ``hinf_Wu_Omega_DS`` [-]; ``omega_R`` [rad/s] of the case's
        plant (first ω with |P_K/P_n − 1| ≥ 0.1; inf when never, as for P = P_n);
        ``bandwidth_T`` [rad/s], ``hinf_Wu_Omega`` [-] and ``max_pole_real`` [1/s] of the
        case's structure and plant; and at each
        frequency ``gain_computed[i]`` (continuous) and ``gain_sampled[i]`` (sampled-data
        loop at the controller period) of |T|.
    """
    plant_name = _component(master, "plant", ("BeltServoPlant",))
    ctrl_name = _component(master, "controller", ("Switching2DOFController",))
    pv = master.parameter_values(plant_name)
    cv = master.parameter_values(ctrl_name)
    plant = belt_from_code(int(pv["belt"]), float(pv["k_belt"]), float(pv["c_belt"]),
                           **{n: float(pv[n]) for n in ("K_t", "J_m", "J_l", "B_m", "B_l")})
    P = plant_tf(plant)
    K = control.tf([float(cv[f"K.num[{i + 1}]"]) for i in range(K_LENGTH)],
                   [float(cv[f"K.den[{i + 1}]"]) for i in range(K_LENGTH)])
    design = dataclasses.replace(
        design_belt("corrected"), K=K, C_P=float(cv["C_P"]), C_I=float(cv["C_I"]),
        Pn=nominal_plant(float(cv["J_n"]), float(cv["B_n"]), float(cv["Kt_n"])))
    omega_psi = float(cv["omega_psi"])
    structure = STRUCTURES[int(cv["structure"])]
    raw = belt_metrics(design, {"plant": P}, omega_psi=omega_psi)
    metrics = {
        "gamma_opt": raw["gamma_opt"],
        "bandwidth_sdof": raw["bandwidth_sdof_3db"],
        "bandwidth_tdof": raw["bandwidth_tdof_3db"],
        "bandwidth_sdof_half_power": raw["bandwidth_sdof"],
        "bandwidth_tdof_half_power": raw["bandwidth_tdof"],
        "hinf_Wu_Omega_K": raw["hinf_Wu_Omega_K"],
        "hinf_Wu_Omega_CK": raw["hinf_Wu_Omega_CK"],
        "hinf_Wu_Omega_DS": raw["hinf_Wu_Omega_DS"],
        # no crossing: P_K stays within epsilon of P_n at every frequency (P = P_n)
        "omega_R": math.inf if math.isnan(raw["omega_R.plant"]) else raw["omega_R.plant"],
        "max_pole_real": raw[f"max_pole_real.{structure}.plant"],
        "hinf_Wu_Omega": raw[{"sdof": "hinf_Wu_Omega_K", "double_loop": "hinf_Wu_Omega_CK",
                              "reference_feedforward": "hinf_Wu_Omega_K",
                              "dynamic_switching": "hinf_Wu_Omega_DS"}[structure]],
    }
    w = BELT_GRID
    p_w, pn_w, k_w, c_w = (frequency_response(x, w) for x in (P, design.Pn, K, design.C))
    responses = loop_responses(p_w, pn_w, k_w, c_w,
                               _psi(w, omega_psi, lambda sys: frequency_response(sys, w)))
    own = responses[structure]
    magnitude = np.abs(own["T"])
    dc = magnitude[0]
    below = np.flatnonzero(magnitude < dc * 10 ** (-3 / 20))
    metrics["bandwidth_T"] = float(w[below[0]]) if below.size else math.nan
    if frequencies:
        wf = np.asarray(frequencies, dtype=float)
        p_f, pn_f, k_f, c_f = (frequency_response(x, wf) for x in (P, design.Pn, K, design.C))
        T_c = loop_responses(p_f, pn_f, k_f, c_f,
                             _psi(wf, omega_psi, lambda sys: frequency_response(sys, wf)))
        h = master.strides[ctrl_name] * master.step
        T_d = loop_responses(
            _sampled(P, h, "zoh", wf), _sampled(design.Pn, h, "zoh", wf),
            _sampled(K, h, "tustin", wf), _sampled(design.C, h, "tustin", wf),
            _psi(wf, omega_psi, lambda sys: _sampled(sys, h, "tustin", wf)))
        for i in range(wf.size):
            metrics[f"gain_computed[{i + 1}]"] = float(abs(T_c[structure]["T"][i]))
            metrics[f"gain_sampled[{i + 1}]"] = float(abs(T_d[structure]["T"][i]))
    return BeltAnalysis(metrics, structure, w, own["T"], own["S"], own["Omega"],
                        1.0 / np.abs(frequency_response(WU, w)))


def _psi(w: np.ndarray, omega_psi: float, response: Any) -> dict[str, np.ndarray]:
    """ψ of the three TDOF structures on ``w``; ``response(sys)`` evaluates a filter."""
    one = np.ones(w.size, dtype=complex)
    return {"double_loop": one, "reference_feedforward": 0 * one,
            "dynamic_switching": response(control.tf([omega_psi], [1.0, omega_psi]))}
