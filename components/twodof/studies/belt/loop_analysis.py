"""Seed 000 (Chen & Tsai 2018): loop analysis of the belt servo's four control structures.

The design chain (K∞, K, C) is :mod:`twodof.studies.belt.hinf_design`; this module
analyses loops built from
a design and a plant, with the frequency tools of :mod:`twodof.design.frequency`:

* :func:`structure_responses` / :func:`loop_responses` — ``T``, ``S`` and ``Ω`` of the four
  structures (sdof, double loop, reference feedforward, dynamic switching), continuous or
  from sampled-data block responses; :func:`structure_interconnection` — the block diagram as
  a state-space system (closed-loop poles);
* :func:`belt_metrics` — the figures of Section V (bandwidths, ‖W_u Ω‖∞, ω_R, eq. 20's bound,
  closed-loop stability per plant);
* :func:`case_analysis` — the figures and responses of one co-simulated case, from the
  parameters its FMUs run with (:func:`twodof.analysis.belt_loop_analysis` reads them off a
  master and calls it), as a :class:`BeltAnalysis` on :data:`BELT_GRID`.

* :func:`design_curves` — the magnitude curves of the design figures (Figs. 2, 8, 9, 10);
* :func:`robust_stability_vs_omega_psi` — ``‖W_u Ω_DS‖∞`` against the switching breakpoint
  ω_ψ (Fig. 15's "degradation in robust stability").

Sign convention throughout: negative feedback, ``u = K (r − y)``, loops ``1 + P K``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any, cast

import control
import numpy as np

from twodof.design.frequency import (
    bandwidth,
    crossing_frequency,
    discretized_response,
    frequency_response,
    hinf_norm,
    log_grid,
)
from twodof.models.belt import BeltParameters
from twodof.models.switching import K_LENGTH
from twodof.studies.belt.hinf_design import (
    STRUCTURES,
    WU,
    BeltDesign,
    design_belt,
    nominal_plant,
    plant_tf,
)

__all__ = [
    "BELT_GRID",
    "BeltAnalysis",
    "DesignCurves",
    "belt_metrics",
    "case_analysis",
    "design_curves",
    "loop_responses",
    "robust_stability_vs_omega_psi",
    "structure_interconnection",
    "structure_responses",
]

#: Grid of the case responses [rad/s]: 0.1 … 1e5, 100 points per decade.
BELT_GRID = log_grid(-1, 5, 100)


# ---------------------------------------------------------------------------- structures


def _psi_tf(structure: str, omega_psi: float) -> control.TransferFunction:
    if structure == "double_loop":
        return control.tf([1.0], [1.0])
    if structure == "reference_feedforward":
        return control.tf([0.0], [1.0])
    if structure == "dynamic_switching":
        return control.tf([omega_psi], [1.0, omega_psi])
    raise ValueError(f"unknown structure {structure!r} (structures: {', '.join(STRUCTURES)})")


def structure_responses(design: BeltDesign, P, w: np.ndarray,
                        omega_psi: float = 32.0) -> dict[str, dict[str, np.ndarray]]:
    """Closed-loop frequency responses of the four structures.

    Signals: ``y = P u + d``; sdof ``u = K (r − y)``; the TDOF structures
    ``u_ref = C (r − ψ y − (1 − ψ) y_ref)``, ``y_ref = P_n u_ref``,
    ``u = u_ref + K (y_ref − y)`` with ``ψ = 1`` (double loop), ``0`` (reference feedforward)
    and ``ω_ψ/(s + ω_ψ)`` (dynamic switching). With ``D = 1 + P K``:

    =====================  ==============================  ==================  =============
    structure              T = y/r                         S = y/d             Ω
    =====================  ==============================  ==================  =============
    sdof                   P K / D                         1/D                 Ω_K
    double_loop            P(1+KP_n)C / (D + P C(1+KP_n))  1/(D + PC(1+KP_n))  Ω_CK (eq. 19)
    reference_feedforward  P(1+KP_n)C / ((1+P_nC) D)       1/D                 Ω_K
    dynamic_switching      P(1+KP_n)C / Σ (eq. 21)         (1+(1−ψ)P_nC)/Σ     Ω_DS (eq. 23)
    =====================  ==============================  ==================  =============

    ``Σ = (1 + P_n C) D + ψ (P − P_n) C`` (eq. 22). ``Ω`` is the robust stability function seen
    by a multiplicative input perturbation ``P = P_n (1 + W_u Δ)``, i.e. minus the transfer
    function from a signal added at the plant input to ``u`` with ``P = P_n``; it does not
    depend on ``P``: ``Ω_K = P_n K/(1 + P_n K)``,
    ``Ω_DS = Ω_K + ψ P_n C/((1 + P_n K)(1 + P_n C))`` (``ψ = 1`` gives Ω_CK).

    Parameters
    ----------
    design : BeltDesign
        Supplies ``K``, ``C`` and ``P_n``.
    P : control LTI (SISO) or ndarray of complex, shape (k,)
        True plant current [A] → speed [rad/s], or its response on ``w``.
    w : ndarray, shape (k,)
        Frequencies [rad/s].
    omega_psi : float
        Switching breakpoint ω_ψ [rad/s].

    Returns
    -------
    dict
        ``{structure: {"T": ..., "S": ..., "Omega": ...}}``, complex arrays of shape (k,).
    """
    w = np.asarray(w, dtype=float)
    psi = {name: frequency_response(_psi_tf(name, omega_psi), w) for name in STRUCTURES[1:]}
    return loop_responses(frequency_response(P, w), frequency_response(design.Pn, w),
                          frequency_response(design.K, w), frequency_response(design.C, w),
                          psi)


def loop_responses(p: np.ndarray, pn: np.ndarray, k: np.ndarray, c: np.ndarray,
                   psi: dict[str, np.ndarray]) -> dict[str, dict[str, np.ndarray]]:
    """Closed-loop responses of the four structures from the blocks' responses.

    The formulas of :func:`structure_responses`, evaluated on given complex responses, so that
    they serve continuous (``s = jω``) and sampled-data (``z = e^{jωT}``) loops alike.

    Parameters
    ----------
    p, pn, k, c : ndarray of complex, shape (F,)
        Plant, nominal model, internal controller and external controller on one grid.
    psi : dict of str to ndarray of complex, shape (F,)
        ψ of ``double_loop`` (1), ``reference_feedforward`` (0) and ``dynamic_switching``.

    Returns
    -------
    dict
        ``{structure: {"T": ..., "S": ..., "Omega": ...}}``, complex arrays of shape (F,).
    """
    omega_k = pn * k / (1 + pn * k)
    d = 1 + p * k
    out = {"sdof": {"T": p * k / d, "S": 1 / d, "Omega": omega_k}}
    for name in STRUCTURES[1:]:
        sigma = (1 + pn * c) * d + psi[name] * (p - pn) * c
        out[name] = {
            "T": p * (1 + k * pn) * c / sigma,
            "S": (1 + (1 - psi[name]) * pn * c) / sigma,
            "Omega": omega_k + psi[name] * pn * c / ((1 + pn * k) * (1 + pn * c)),
        }
    return out


def structure_interconnection(design: BeltDesign, P, structure: str,
                              omega_psi: float = 32.0) -> control.StateSpace:
    """Block diagram of one structure as a state-space system (``control.interconnect``).

    Inputs ``[r, d, v]``: speed command [rad/s], output disturbance [rad/s] and a signal
    [A] added to the plant input (``y = P (u + v) + d``); outputs ``[y, u]``. So ``T = y/r``,
    ``S = y/d`` and, for ``P = P_n``, ``Ω = −u/v``.

    Parameters
    ----------
    design : BeltDesign
        Supplies ``K``, ``C``, ``P_n``.
    P : control LTI
        True plant current → speed.
    structure : str
        One of :data:`STRUCTURES`.
    omega_psi : float
        ω_ψ [rad/s] for ``dynamic_switching``.

    Returns
    -------
    control.StateSpace
        The closed loop (its poles tell internal stability).
    """
    plant = control.ss(P, inputs="up", outputs="yp", name="P")
    K = control.ss(design.K, inputs="ek", outputs="uk", name="K")
    sum_up = control.summing_junction(["u", "v"], "up", name="sum_up")
    sum_y = control.summing_junction(["yp", "d"], "y", name="sum_y")
    if structure == "sdof":
        sum_ek = control.summing_junction(["r", "-y"], "ek", name="sum_ek")
        gain_u = control.summing_junction(["uk"], "u", name="sum_u")
        systems = [plant, K, sum_up, sum_y, sum_ek, gain_u]
    else:
        psi = control.ss(_psi_tf(structure, omega_psi), inputs="dy", outputs="ypsi",
                         name="psi")
        Pn = control.ss(design.Pn, inputs="uref", outputs="yref", name="Pn")
        C = control.ss(design.C, inputs="e", outputs="uref", name="C")
        systems = [
            plant, K, Pn, C, psi, sum_up, sum_y,
            control.summing_junction(["yref", "-y"], "ek", name="sum_ek"),
            control.summing_junction(["y", "-yref"], "dy", name="sum_dy"),
            control.summing_junction(["r", "-yref", "-ypsi"], "e", name="sum_e"),
            control.summing_junction(["uref", "uk"], "u", name="sum_u"),
        ]
    return control.interconnect(systems, inplist=["r", "d", "v"], outlist=["y", "u"])


# ------------------------------------------------------------------------------- metrics


def belt_metrics(design: BeltDesign, plants: dict[str, object] | None = None,
                 omega_psi: float = 32.0, epsilon: float = 0.1,
                 w: np.ndarray | None = None) -> dict[str, float]:
    """Compute the numbers Section V quotes for a design.

    Parameters
    ----------
    design : BeltDesign
        The design.
    plants : dict of str to control LTI, optional
        True plants current → speed by name (e.g. ``{"tight": plant_tf(...)}``) for ``ω_R``
        and closed-loop stability.
    omega_psi : float
        ω_ψ [rad/s].
    epsilon : float
        Tolerance ε of eq. (13), taken *relative*: ``ω_R`` is the first frequency where
        ``|P_K/P_n − 1| ≥ ε``, ``P_K = P (1 + K P_n)/(1 + P K)``. The paper gives no ε (it reads
        ω_R ≈ 155.8 rad/s off Fig. 8).
    w : ndarray, optional
        Search grid [rad/s] (default 1e-3 … 1e7, 200 points per decade); H∞ peaks are
        refined off the grid (bounded Brent on log ω), crossings by Brent root finding.

    Returns
    -------
    dict of str to float
        * ``gamma_opt``, ``gamma``, ``cost_K_inf`` [-], ``K_gain``, ``C_P``, ``C_I``;
        * ``bandwidth_sdof``, ``bandwidth_tdof`` [rad/s]: ``P = P_n``, first drop below
          ``|T(0)|/√2`` (the three TDOF structures share ``T = P_n C/(1 + P_n C)`` then);
          ``bandwidth_sdof_3db``, ``bandwidth_tdof_3db``: the same at −3 dB (MATLAB's
          ``bandwidth``, level 0.70795);
        * ``hinf_Wu_Omega_K``, ``hinf_Wu_Omega_CK``, ``hinf_Wu_Omega_DS`` [-] and their peak
          frequencies ``w_peak_Wu_Omega_*`` [rad/s];
        * ``omega_bound_eq20`` [rad/s]: ``|1 + P_n C/((1 + P_n C) P_n K)| > 1`` for every
          ω at or above it (the paper's "if ω ≥ 461.8 rad/s"); ``omega_psi_max`` [rad/s]:
          first ω where ``|1 + P_n C| ≤ 1`` (``nan``: never, ``|S_C| < 1`` everywhere);
        * per plant ``omega_R.<name>`` [rad/s], ``epsilon_at_155.8.<name>`` [-]
          (``|P_K/P_n − 1|`` at the paper's ω_R) and ``max_pole_real.<structure>.<name>``
          [1/s] (largest real part of the closed-loop poles; < 0 is stable).
    """
    w = log_grid(-3, 7, 200) if w is None else np.asarray(w, dtype=float)
    Pn, K, C = design.Pn, design.K, design.C

    def resp(sys):
        return lambda wv: frequency_response(sys, wv)

    def nominal(structure: str, key: str):
        return lambda wv: structure_responses(design, Pn, wv, omega_psi)[structure][key]

    out: dict[str, float] = {
        "gamma_opt": design.gamma_opt, "gamma": design.gamma,
        "cost_K_inf": design.cost_K_inf, "K_gain": design.K_gain,
        "C_P": design.C_P, "C_I": design.C_I,
    }
    for label, structure in (("sdof", "sdof"), ("tdof", "reference_feedforward")):
        T = nominal(structure, "T")
        dc = abs(T(np.array([w[0] * 1e-3]))[0])
        out[f"bandwidth_{label}"] = bandwidth(T, w, dc, refine="brent")
        out[f"bandwidth_{label}_3db"] = bandwidth(T, w, dc, drop_db=3.0, refine="brent")
    wu = resp(WU)
    for label, structure in (("K", "sdof"), ("CK", "double_loop"),
                             ("DS", "dynamic_switching")):
        omega = nominal(structure, "Omega")
        # the default argument binds this loop's omega; mypy cannot infer such a lambda
        value, w_peak = hinf_norm(cast(Callable[[np.ndarray], np.ndarray],
                                       lambda wv, om=omega: wu(wv) * om(wv)), w)
        out[f"hinf_Wu_Omega_{label}"] = value
        out[f"w_peak_Wu_Omega_{label}"] = w_peak

    def bound(wv):
        pn, k, c = resp(Pn)(wv), resp(K)(wv), resp(C)(wv)
        return 1 + pn * c / ((1 + pn * c) * pn * k)

    out["omega_bound_eq20"] = _from_on(bound, w, 1.0)
    out["omega_psi_max"] = crossing_frequency(lambda wv: 1 + resp(Pn)(wv) * resp(C)(wv), w,
                                              1.0, direction="below")
    for name, P in (plants or {}).items():
        def dev(wv, P=P):
            p, pn, k = resp(P)(wv), resp(Pn)(wv), resp(K)(wv)
            return (p - pn) / (pn * (1 + p * k))

        out[f"omega_R.{name}"] = crossing_frequency(dev, w, epsilon, direction="above")
        out[f"epsilon_at_155.8.{name}"] = float(np.abs(dev(np.array([155.8])))[0])
        for structure in STRUCTURES:
            cl = structure_interconnection(design, P, structure, omega_psi)
            out[f"max_pole_real.{structure}.{name}"] = float(np.max(cl.poles().real))
    return out


def _from_on(func, w: np.ndarray, level: float) -> float:
    """Least ω with ``|func| > level`` on all of ``[ω, w[-1]]`` (Brent-refined).

    ``nan`` if it fails at ``w[-1]``, ``w[0]`` if it holds on the whole grid.
    """
    ok = np.abs(func(w)) > level
    if not ok[-1]:
        return float("nan")
    bad = np.flatnonzero(~ok)
    if bad.size == 0:
        return float(w[0])
    k = int(bad[-1])  # the crossing lies in (w[k], w[k + 1]]
    return crossing_frequency(func, w[k:], level, direction="above")


# --------------------------------------------------------------------------- one case


@dataclasses.dataclass(frozen=True)
class BeltAnalysis:
    """Seed 000 figures of one case and its responses on :data:`BELT_GRID`.

    Attributes
    ----------
    metrics : dict of str to float
        Scalar figures (see :func:`case_analysis`).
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


def case_analysis(plant: BeltParameters, controller: Mapping[str, float], period: float,
                  frequencies: Sequence[float] = ()) -> BeltAnalysis:
    """Seed 000 figures of a case from the parameters its FMUs run with.

    Parameters
    ----------
    plant : BeltParameters
        The ``BeltServoPlant``'s physical parameters (:func:`twodof.models.belt.belt_from_code`).
    controller : mapping of str to float
        The ``Switching2DOFController``'s parameters by FMU name: ``K.num[i]``, ``K.den[i]``
        (``i = 1 … K_LENGTH``), ``C_P`` [A·s/rad], ``C_I`` [A/rad], ``J_n`` [kg·m²], ``B_n``
        [N·m·s/rad], ``Kt_n`` [N·m/A], ``omega_psi`` [rad/s] and ``structure`` (an index of
        :data:`~twodof.studies.belt.hinf_design.STRUCTURES`).
    period : float
        [s] The controller's sampling period (for the sampled-data gains).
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
        ``bandwidth_T`` [rad/s] (first grid point 3 dB below |T(0.1 rad/s)|, unrefined),
        ``hinf_Wu_Omega`` [-] and ``max_pole_real`` [1/s] of the case's structure and plant;
        and at each frequency ``gain_computed[i]`` (continuous) and ``gain_sampled[i]``
        (sampled-data loop at ``period``: ZOH plant and model, Tustin controllers) of |T|.
    """
    cv = controller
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
    metrics["bandwidth_T"] = bandwidth(own["T"], w, drop_db=3, refine="grid")
    if frequencies:
        wf = np.asarray(frequencies, dtype=float)
        p_f, pn_f, k_f, c_f = (frequency_response(x, wf) for x in (P, design.Pn, K, design.C))
        T_c = loop_responses(p_f, pn_f, k_f, c_f,
                             _psi(wf, omega_psi, lambda sys: frequency_response(sys, wf)))
        h = period
        T_d = loop_responses(
            discretized_response(P, h, "zoh", wf), discretized_response(design.Pn, h, "zoh", wf),
            discretized_response(K, h, "tustin", wf),
            discretized_response(design.C, h, "tustin", wf),
            _psi(wf, omega_psi, lambda sys: discretized_response(sys, h, "tustin", wf)))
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


@dataclasses.dataclass(frozen=True)
class DesignCurves:
    """Magnitudes of the seed-000 design figures on one grid.

    Attributes
    ----------
    frequency : ndarray, shape (F,)
        [rad/s] Grid.
    plants : dict of str to ndarray
        Fig. 2: ``|P(jω)|`` [(rad/s)/A] of each named belt and ``|P_n|``.
    inner_loops : dict of str to ndarray
        Fig. 8: ``|P_K| = |P (1 + K P_n)/(1 + P K)|`` [(rad/s)/A] per belt, and ``|P_n|``.
    outer_loop : dict of str to ndarray
        Fig. 9: ``|T̂_CK| = |P_n C/(1 + P_n C)|`` and ``|S_C| = |1/(1 + P_n C)|`` [-].
    switching : dict of str to ndarray
        Fig. 10: ``|1 + P_n C|`` (disturbance rejection: > 1 below the upper bound of ω_ψ)
        and ``|1 + P_n C/((1 + P_n C) P_n K)|`` (eq. 20: > 1 above the lower bound) [-].
    omega_R : dict of str to float
        [rad/s] ω_R per belt (:func:`belt_metrics`, ε = 0.1).
    """

    frequency: np.ndarray
    plants: dict[str, np.ndarray]
    inner_loops: dict[str, np.ndarray]
    outer_loop: dict[str, np.ndarray]
    switching: dict[str, np.ndarray]
    omega_R: dict[str, float]


def design_curves(design: BeltDesign, plants: Mapping[str, Any],
                  w: np.ndarray | None = None) -> DesignCurves:
    """Compute the curves of Figs. 2, 8, 9 and 10 for a design and some belts.

    Parameters
    ----------
    design : BeltDesign
        Supplies ``P_n``, ``K`` and ``C``.
    plants : mapping of str to control LTI
        True plants current [A] → speed [rad/s] by name (``tight``, ``loose``).
    w : ndarray, optional
        [rad/s] Grid (default 1e-1 … 1e5, 100 points per decade).

    Returns
    -------
    DesignCurves
    """
    w = log_grid(-1, 5, 100) if w is None else np.asarray(w, dtype=float)
    pn, k, c = (frequency_response(sys, w) for sys in (design.Pn, design.K, design.C))
    responses = {name: frequency_response(P, w) for name, P in plants.items()}
    metrics = belt_metrics(design, dict(plants))
    return DesignCurves(
        frequency=w,
        plants={**{f"P {name}": np.abs(p) for name, p in responses.items()},
                "P_n": np.abs(pn)},
        inner_loops={**{f"P_K {name}": np.abs(p * (1 + k * pn) / (1 + p * k))
                        for name, p in responses.items()}, "P_n": np.abs(pn)},
        outer_loop={"T̂_CK": np.abs(pn * c / (1 + pn * c)), "S_C": np.abs(1 / (1 + pn * c))},
        switching={"|1 + P_n C|": np.abs(1 + pn * c),
                   "|1 + P_n C/((1 + P_n C) P_n K)|": np.abs(1 + pn * c / ((1 + pn * c)
                                                                           * pn * k))},
        omega_R={name: float(metrics[f"omega_R.{name}"]) for name in plants})


def robust_stability_vs_omega_psi(design: BeltDesign, omega_psis: Sequence[float] | np.ndarray,
                                  w: np.ndarray | None = None) -> np.ndarray:
    """``‖W_u Ω_DS‖∞`` of the dynamic-switching structure for each breakpoint ω_ψ.

    ``Ω_DS = Ω_K + ψ P_n C/((1 + P_n K)(1 + P_n C))`` with ``ψ = ω_ψ/(s + ω_ψ)`` (eq. 23):
    robust stability against ``P = P_n (1 + W_u Δ)``, ``‖Δ‖∞ ≤ 1``, needs a value < 1. It
    grows from ``‖W_u Ω_K‖∞`` (ω_ψ → 0, reference feedforward) towards ``‖W_u Ω_CK‖∞``
    (ω_ψ → ∞, double loop).

    Parameters
    ----------
    design : BeltDesign
        The design.
    omega_psis : sequence of float
        [rad/s] Breakpoints.
    w : ndarray, optional
        [rad/s] Grid of the H∞ search (default as :func:`belt_metrics`).

    Returns
    -------
    ndarray, shape (len(omega_psis),)
        ``‖W_u Ω_DS‖∞`` [-], refined off the grid as :func:`belt_metrics` does.
    """
    w = log_grid(-3, 7, 200) if w is None else np.asarray(w, dtype=float)
    Pn, K, C = design.Pn, design.K, design.C
    out = []
    for omega_psi in omega_psis:
        def weighted(wv: np.ndarray, omega_psi: float = float(omega_psi)) -> np.ndarray:
            pn, k, c = (frequency_response(sys, wv) for sys in (Pn, K, C))
            psi = frequency_response(_psi_tf("dynamic_switching", omega_psi), wv)
            omega = pn * k / (1 + pn * k) + psi * pn * c / ((1 + pn * k) * (1 + pn * c))
            return frequency_response(WU, wv) * omega

        out.append(hinf_norm(weighted, w)[0])
    return np.array(out)
