"""Seed 002 (QUBE-Servo 2): the continuous-time loop analysis of Table II and Fig. 4.

Module layout for seed 002: the CNF design is :mod:`twodof.design.cnf_design`; this module forms the
loops, computes their figures with :mod:`twodof.design.frequency` (margins, bandwidths,
Nyquist data) and analyses a co-simulated case from the parameters its FMUs run with
(:func:`case_metrics`; :func:`twodof.analysis.qube_loop_metrics` reads them off a master and
calls it).

The loops are broken at the plant input, as for the Nyquist plots of Fig. 4 (``r = 0``):

* :func:`cnf_loop` — the observer-based 2DOF CNF controller with the CNF gain frozen at
  ``ρ`` (``ρ = 0``: initial system, ``ρ = −β``: final system), feedback gain
  ``K_eff = K − ρ K_n``;
* :func:`pd_loop` — the preceded-derivative PD law of eqs. (33)–(34); the set-point
  weights ``b``, ``c`` do not enter the loop.

:func:`loop_metrics` computes gain, phase and stability margins, the crossover frequency
and three −3 dB bandwidths (of ``T = L/(1 + L)``, of ``G_f·T`` and of a given closed-loop
``r → y`` system; the paper's "−3 dB" is the half-power level ``|H(0)|/√2`` here, see
:func:`twodof.design.frequency.system_bandwidth`); :func:`table2` collects them for the four
controllers of Table II; :func:`nyquist` gives the data of the Nyquist plots of Fig. 4.

The observer input matters when the loop is cut
-----------------------------------------------
The reduced-order observer ``x_v' = F x_v + G sat(u) + H y`` is fed with the control
voltage. Cutting the wire at the plant input leaves two readings of "the control voltage":

* ``observer_input="plant"``: the observer sees the injected plant input
  ``u_p``. The estimation error then obeys ``e' = F e`` whatever ``u_p`` is, so the observer
  mode is uncontrollable from ``u_p`` and ``L(s) = K_eff (sI − A)⁻¹ B`` — the state-feedback
  ("target") loop, as if the speed were measured.
* ``observer_input="controller"`` (the default, as the FMU is built): the observer sees
  the controller's own output ``u_c``, as
  in the implemented law (31), where ``sat(v_m)`` is computed inside the controller. Then
  ``L(s) = −C_obs(s) P(s)`` with the first-order output-feedback controller ``C_obs(s)``
  from ``y`` to ``u_c``; a gain or phase error of the actuator is *not* seen by the
  observer, which is what a margin at the plant input is meant to measure.

Both readings give the same closed loop ``1/(1 + L)`` (poles ``eig(A − B K_eff)`` plus the
observer pole ``F``, separation principle), but different margins. Only the
``"controller"`` reading reproduces the CNF entries of Table II (PM 39.0–77.5°, S_m
0.63–0.87, BW 63.1–125.3 rad/s with BW the −3 dB bandwidth of ``G_f·L/(1 + L)``); the
``"plant"`` reading gives PM 42.9–90.5°, S_m 0.71–1.00 and BW 59.9–229.3 rad/s. See
``tests/test_design_qube_analysis.py`` for the full comparison.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Literal

import control
import numpy as np

from twodof.design.cnf_design import CNFDesign, design_cnf
from twodof.design.frequency import (
    NyquistData,
    control_response,
    gain_margin,
    log_grid,
    nyquist_data,
    phase_margin,
    stability_margin,
    system_bandwidth,
)
from twodof.models.cnf import STRUCTURED_NAMES
from twodof.models.qube import QubeParameters

__all__ = [
    "CASE_METRICS",
    "FREQUENCY_GRID",
    "case_loops",
    "case_metrics",
    "cnf_design_from_parameters",
    "cnf_loop",
    "cnf_r_to_y",
    "loop_metrics",
    "nyquist",
    "pd_loop",
    "pd_r_to_y",
    "plant_tf",
    "table2",
]

ObserverInput = Literal["plant", "controller"]

#: Dense logarithmic frequency grid [rad/s] on which margins and bandwidths are searched
#: (2000 points per decade from 1e-2 to 1e5 rad/s), then refined locally.
FREQUENCY_GRID: np.ndarray = log_grid(-2.0, 5.0, 2000)

#: The figures :func:`case_metrics` reports per system.
CASE_METRICS = ("gain_margin", "phase_margin_deg", "stability_margin", "crossover_frequency",
                "bandwidth_T", "bandwidth_filtered", "bandwidth_r_to_y")

def plant_tf(params: QubeParameters | None = None) -> control.StateSpace:
    """Plant from motor voltage ``v_m`` [V] to disc angle ``θ`` [rad] (eqs. 23–24).

    Parameters
    ----------
    params : QubeParameters, optional
        Plant parameters (default Table I).

    Returns
    -------
    control.StateSpace
        ``P(s) = b / (s (s + a))`` in the states ``x = [θ, ω]``.
    """
    A, B, C = (params or QubeParameters()).state_space()
    return control.ss(A, B, C, np.zeros((1, 1)))


def _effective_gain(design: CNFDesign, rho: float) -> np.ndarray:
    """Feedback gain ``K_eff = K − ρ K_n`` of the CNF law with ``ρ`` frozen."""
    if not math.isfinite(rho):
        raise ValueError(f"rho must be finite, got {rho}")
    return np.asarray(design.K, dtype=float) - rho * np.asarray(design.Kn, dtype=float)


def _controller_output_map(design: CNFDesign, rho: float) -> tuple[np.ndarray, float]:
    """Row ``M_x`` and scalar ``M_v`` with ``u_c = −K_eff x̂ = M_x x + M_v x_v``.

    ``x̂ = [y, x_v + L_R y]`` and ``y = C x``.
    """
    k = _effective_gain(design, rho)
    Mx = -(k[0] + k[1] * design.L_R) * np.asarray(design.C, dtype=float)
    return Mx, float(-k[1])


def cnf_loop(design: CNFDesign, rho: float, *,
             observer_input: ObserverInput = "controller") -> control.StateSpace:
    """Loop transfer ``L(s)`` at the plant input of the observer-based CNF controller.

    How the observer-based loop transfer is formed: with ``r = 0`` and ``ρ`` frozen the
    control law (31) is ``u_c = −K_eff x̂``, ``K_eff = K − ρ K_n`` (``ρ = 0`` initial system,
    ``ρ = −β`` final system), with ``x̂ = [y, x_v + L_R y]``. The loop is cut at the plant
    input: a signal ``u_p`` is injected there, the plant ``x' = A x + B u_p``, ``y = C x``
    produces ``y``, the observer ``x_v' = F x_v + G u_obs + H y`` (saturation ignored) runs,
    and the controller output ``u_c`` is read; ``L = −u_c / u_p``. One state-space system
    with the states ``[θ, ω, x_v]`` (plant, then observer) is returned.

    The observer's voltage input ``u_obs`` is, with ``observer_input``:

    * ``"plant"``: the injected ``u_p``. Then::

          A_L = [[A, 0], [H C, F]],  B_L = [B; G],  C_L = −[M_x, M_v],

      where ``u_c = M_x x + M_v x_v``. The observer mode is uncontrollable (estimation error
      ``e' = F e``), so ``L = K_eff (sI − A)⁻¹ B``, the state-feedback loop.
    * ``"controller"``: the controller's own output ``u_c`` (as law (31) is implemented)::

          A_L = [[A, 0], [H C + G M_x, F + G M_v]],  B_L = [B; 0],  C_L = −[M_x, M_v],

      i.e. ``L = −C_obs(s) P(s)`` with the first-order controller ``C_obs`` from ``y`` to
      ``u_c``. This reading reproduces the CNF margins of Table II.

    Parameters
    ----------
    design : CNFDesign
        The CNF design (:func:`twodof.design.cnf_design.design_cnf`).
    rho : float
        Frozen value of the nonlinear gain ``ρ(e)`` [-].
    observer_input : {"plant", "controller"}
        Which voltage drives the observer when the loop is cut (see above).

    Returns
    -------
    control.StateSpace
        ``L(s)`` from ``u_p`` [V] to ``−u_c`` [V], three states, strictly proper.

    Raises
    ------
    ValueError
        If ``rho`` is not finite or ``observer_input`` is unknown.
    """
    A = np.asarray(design.A, dtype=float)
    B = np.asarray(design.B, dtype=float).reshape(2, 1)
    C = np.asarray(design.C, dtype=float).reshape(1, 2)
    Mx, Mv = _controller_output_map(design, rho)
    if observer_input == "plant":
        obs_row = np.hstack([design.H * C, [[design.F]]])
        b_obs = design.G
    elif observer_input == "controller":
        obs_row = np.hstack([design.H * C + design.G * Mx, [[design.F + design.G * Mv]]])
        b_obs = 0.0
    else:
        raise ValueError(f"observer_input must be 'plant' or 'controller', got {observer_input!r}")
    AL = np.vstack([np.hstack([A, np.zeros((2, 1))]), obs_row])
    BL = np.vstack([B, [[b_obs]]])
    CL = -np.hstack([Mx, [[Mv]]])
    return control.ss(AL, BL, CL, np.zeros((1, 1)))


def _derivative_filter(omega_f: float) -> control.TransferFunction:
    """``D(s) = s ω_f / (s + ω_f)``."""
    if not (math.isfinite(omega_f) and omega_f > 0.0):
        raise ValueError(f"omega_f must be finite and > 0, got {omega_f}")
    return control.tf([omega_f, 0.0], [1.0, omega_f])


def _plant_transfer_function(params: QubeParameters | None) -> control.TransferFunction:
    """``P(s) = b / (s² + a s)`` as a transfer function."""
    p = params or QubeParameters()
    return control.tf([p.gain], [1.0, p.pole, 0.0])


def pd_loop(Kp: float, Kd: float, omega_f: float,
            params: QubeParameters | None = None) -> control.TransferFunction:
    """Loop transfer of the PD law at the plant input, ``L = P (K_p + K_d D(s))``.

    Parameters
    ----------
    Kp : float
        Proportional gain [V/rad].
    Kd : float
        Derivative gain [V·s/rad].
    omega_f : float
        Cut-off of the derivative filter ``D(s) = s ω_f / (s + ω_f)`` [rad/s], > 0.
    params : QubeParameters, optional
        Plant parameters (default Table I).

    Returns
    -------
    control.TransferFunction
        ``L(s)``, third order with an integrator. The set-point weights do not enter.
    """
    controller = control.tf([Kp], [1.0]) + Kd * _derivative_filter(omega_f)
    return _plant_transfer_function(params) * controller


def cnf_r_to_y(design: CNFDesign, rho: float) -> control.StateSpace:
    """Build the closed loop from ``r`` to angle ``y`` of the CNF law with ``ρ`` frozen.

    The linearization of (31) with its erratum applied, the feedforward once
    (``qube.eq31_feedforward_twice`` of docs/studies/qube.md)::

        u = −K_eff x̂ + R_s G_f(s) r − ρ K_n x_d,   x_d = R_d G_f(s) r,
        R_d = −(A − B K)⁻¹ B R_s,

    with the observer driven by ``u`` (no saturation). States ``[θ, ω, x_v, x_f]`` with
    ``x_f`` the state of ``G_f``.

    Parameters
    ----------
    design : CNFDesign
        The CNF design.
    rho : float
        Frozen value of ``ρ(e)`` [-].

    Returns
    -------
    control.StateSpace
        ``r`` [rad] to ``y`` [rad]; its DC gain is 1.
    """
    A = np.asarray(design.A, dtype=float)
    B = np.asarray(design.B, dtype=float).reshape(2, 1)
    C = np.asarray(design.C, dtype=float).reshape(1, 2)
    K = np.asarray(design.K, dtype=float)
    Mx, Mv = _controller_output_map(design, rho)
    Rd = -np.linalg.solve(A - B @ K[None, :], B).ravel() * design.Rs
    g = float(design.Rs - rho * (np.asarray(design.Kn, dtype=float) @ Rd))
    filt = control.ss(control.tf(list(design.filter_num), list(design.filter_den)))
    Af, Bf = np.asarray(filt.A), np.asarray(filt.B)
    Cf, Df = np.asarray(filt.C), float(np.asarray(filt.D).item())
    nf = Af.shape[0]
    # u = Mx x + Mv x_v + g (Cf x_f + Df r)
    u_row = np.hstack([Mx, [[Mv]], g * Cf])
    u_r = g * Df
    rows_x = np.hstack([A, np.zeros((2, 1 + nf))]) + B @ u_row
    row_v = np.hstack([design.H * C, [[design.F]], np.zeros((1, nf))]) + design.G * u_row
    rows_f = np.hstack([np.zeros((nf, 3)), Af])
    Acl = np.vstack([rows_x, row_v, rows_f])
    Bcl = np.vstack([B * u_r, [[design.G * u_r]], Bf])
    Ccl = np.hstack([C, np.zeros((1, 1 + nf))])
    return control.ss(Acl, Bcl, Ccl, np.zeros((1, 1)))


def pd_r_to_y(Kp: float, Kd: float, omega_f: float, b: float = 1.0, c: float = 0.0,
              params: QubeParameters | None = None) -> control.TransferFunction:
    """Build the closed loop ``r → y`` of ``u = K_p (b r − y) + K_d D(s)[c r − y]``.

    ``y/r = P (K_p b + K_d c D) / (1 + P (K_p + K_d D))``.

    Parameters
    ----------
    Kp, Kd, omega_f : float
        PD gains [V/rad], [V·s/rad] and filter cut-off [rad/s].
    b, c : float
        Set-point weights of the proportional and derivative channels [-].
    params : QubeParameters, optional
        Plant parameters (default Table I).

    Returns
    -------
    control.TransferFunction
        ``r`` [rad] to ``y`` [rad], common factors cancelled; its DC gain is ``b``.
    """
    D = _derivative_filter(omega_f)
    feedback_part = control.tf([Kp], [1.0]) + Kd * D
    reference_part = control.tf([Kp * b], [1.0]) + (Kd * c) * D
    closed = control.feedback(_plant_transfer_function(params), feedback_part)
    return control.minreal(closed * reference_part, tol=1e-9, verbose=False)


def loop_metrics(L: control.LTI, *, reference_filter: control.LTI | None = None,
                 closed_loop_r_to_y: control.LTI | None = None) -> dict[str, float]:
    """Frequency-domain figures of a SISO loop transfer ``L(s)``.

    Parameters
    ----------
    L : control.LTI
        Loop transfer at the cut (negative feedback, ``S = 1/(1 + L)``).
    reference_filter : control.LTI, optional
        Set-point filter ``G_f(s)``; enables ``bandwidth_filtered``.
    closed_loop_r_to_y : control.LTI, optional
        Closed-loop reference-to-output system; enables ``bandwidth_r_to_y``.

    Returns
    -------
    dict of str to float
        ``gain_margin``
            Upper gain margin [ratio]; ``math.inf`` when the Nyquist curve never crosses the
            negative real axis inside the unit circle on :data:`FREQUENCY_GRID` (checked on the
            grid, not taken from ``control.stability_margins``, which reports spurious finite
            values at ~1e9 rad/s for loops whose phase tends to −180° from above).
        ``phase_margin_deg``
            Phase margin [deg] from ``control.stability_margins`` (NaN if ``|L|`` never
            crosses 1).
        ``stability_margin``
            ``min_ω |1 + L(jω)| = 1/max|S|`` on :data:`FREQUENCY_GRID`, locally refined.
        ``crossover_frequency``
            Gain crossover frequency [rad/s] belonging to the phase margin.
        ``bandwidth_T``
            −3 dB bandwidth [rad/s] of ``T = L/(1 + L)``.
        ``bandwidth_filtered``
            −3 dB bandwidth [rad/s] of ``G_f T``, NaN without ``reference_filter``.
        ``bandwidth_r_to_y``
            −3 dB bandwidth [rad/s] of ``closed_loop_r_to_y``, NaN without it.

        Every −3 dB bandwidth is the first frequency where ``|H(jω)| < |H(0)|/√2``.
    """
    w = FREQUENCY_GRID
    Lw = control_response(L, w)
    pm, wc = phase_margin(L)
    T = control.feedback(L, 1)
    out = {
        "gain_margin": gain_margin(L, w, Lw),
        "phase_margin_deg": pm,
        "stability_margin": stability_margin(L, w, Lw),
        "crossover_frequency": wc,
        "bandwidth_T": system_bandwidth(T, w),
        "bandwidth_filtered": math.nan,
        "bandwidth_r_to_y": math.nan,
    }
    if reference_filter is not None:
        out["bandwidth_filtered"] = system_bandwidth(
            control.series(T, control.ss(reference_filter)), w)
    if closed_loop_r_to_y is not None:
        out["bandwidth_r_to_y"] = system_bandwidth(closed_loop_r_to_y, w)
    return out


def nyquist(L: control.LTI, w: np.ndarray = FREQUENCY_GRID) -> NyquistData:
    """Nyquist data of a loop transfer (Fig. 4): the curve, its distance to −1, encirclements.

    Parameters
    ----------
    L : control.LTI
        Loop transfer at the cut (:func:`cnf_loop`, :func:`pd_loop`).
    w : ndarray, shape (k,)
        Grid [rad/s] (default :data:`FREQUENCY_GRID`).

    Returns
    -------
    NyquistData
        :func:`twodof.design.frequency.nyquist_data`; its ``min_distance`` is the
        ``stability_margin`` of :func:`loop_metrics`.
    """
    return nyquist_data(L, w)


def table2(design: CNFDesign | None = None, beta: float = 0.16,
           pd_gains: tuple[tuple[float, float, float], ...] = ((6.10, 0.25, 100.0),
                                                               (7.5, 0.23, 150.0)),
           *, observer_input: ObserverInput = "controller") -> dict[str, dict[str, float]]:
    """Compute the frequency-domain rows of Table II (GM, PM, S_m, BW).

    Parameters
    ----------
    design : CNFDesign, optional
        The CNF design (default :func:`twodof.design.cnf_design.design_cnf`).
    beta : float
        CNF parameter ``β``; the final system has ``ρ = −β`` (0.16 in simulation).
    pd_gains : pair of (Kp, Kd, omega_f)
        Workbook PD and retuned PD gains.
    observer_input : {"plant", "controller"}
        Cut of the CNF loop, see :func:`cnf_loop`; ``"controller"`` reproduces Table II.

    Returns
    -------
    dict of str to dict
        :func:`loop_metrics` for ``"cnf_initial"`` (``ρ = 0``), ``"cnf_final"`` (``ρ = −β``),
        ``"pd"`` and ``"pd_retuned"``. The CNF entries include ``bandwidth_filtered``
        (``G_f T``, the paper's BW) and ``bandwidth_r_to_y``; the PD entries
        ``bandwidth_r_to_y`` for ``b = 1, c = 0``.
    """
    design = design or design_cnf()
    Gf = control.tf(list(design.filter_num), list(design.filter_den))
    result: dict[str, dict[str, float]] = {}
    for name, rho in (("cnf_initial", 0.0), ("cnf_final", -beta)):
        result[name] = loop_metrics(cnf_loop(design, rho, observer_input=observer_input),
                                    reference_filter=Gf,
                                    closed_loop_r_to_y=cnf_r_to_y(design, rho))
    if len(pd_gains) != 2:
        raise ValueError(f"pd_gains needs two (Kp, Kd, omega_f) triples, got {len(pd_gains)}")
    for name, (Kp, Kd, wf) in zip(("pd", "pd_retuned"), pd_gains, strict=True):
        result[name] = loop_metrics(pd_loop(Kp, Kd, wf),
                                    closed_loop_r_to_y=pd_r_to_y(Kp, Kd, wf))
    return result


def cnf_design_from_parameters(params: Mapping[str, float],
                               plant: QubeParameters) -> CNFDesign:
    """Rebuild a CNF design from a ``CNFController``'s parameters.

    Parameters
    ----------
    params : mapping of str to float
        The FMU's structured parameters by name
        (:data:`twodof.models.cnf.STRUCTURED_NAMES`: gains ``K``, ``Kn``, ``Rs``, observer
        ``L_R``, ``F``, ``G``, ``H`` and filter ``Tz``, ``Tp`` [s]).
    plant : QubeParameters
        The plant the design is for.

    Returns
    -------
    CNFDesign
        With the plant's matrices; ``P`` is NaN (not an FMU parameter) and ``poles`` those of
        ``A − B K``.
    """
    A, B, C = plant.state_space()
    g = {field: float(params[name]) for field, name in STRUCTURED_NAMES.items()}
    K = np.array([g["K1"], g["K2"]])
    return CNFDesign(
        A=A, B=B, C=C, K=K, Rs=g["Rs"], P=np.full((2, 2), np.nan),
        Kn=np.array([g["Kn1"], g["Kn2"]]), L_R=g["L_R"], F=g["F"], G=g["G"], H=g["H"],
        filter_num=(g["Tz"], 1.0), filter_den=(g["Tp"], 1.0),
        poles=np.linalg.eigvals(A - B @ K[None, :]),
    )


def case_loops(controller: str, params: Mapping[str, float],
               plant: QubeParameters) -> dict[str, control.LTI]:
    """Loop transfers at the plant input of a co-simulated case (the curves of Fig. 4).

    Parameters
    ----------
    controller : {"PDController", "CNFController"}
        Model identifier of the case's controller FMU.
    params : mapping of str to float
        Its parameters as the case runs them.
    plant : QubeParameters
        The plant FMU's parameters.

    Returns
    -------
    dict of str to control.LTI
        PD: ``{"PD": L}``; CNF: ``{"ρ = 0": L_initial, "ρ = −β": L_final}``.

    Raises
    ------
    ValueError
        For another controller.
    """
    if controller == "PDController":
        return {"PD": pd_loop(params["Kp"], params["Kd"], params["omega_f"], plant)}
    if controller != "CNFController":
        raise ValueError(f"controller must be 'PDController' or 'CNFController', "
                         f"got {controller!r}")
    design = cnf_design_from_parameters(params, plant)
    return {"ρ = 0": cnf_loop(design, 0.0), "ρ = −β": cnf_loop(design, -float(params["beta"]))}


def case_metrics(controller: str, params: Mapping[str, float],
                 plant: QubeParameters) -> dict[str, float]:
    """Table II figures of a co-simulated case (loop broken at the plant input).

    Parameters
    ----------
    controller : {"PDController", "CNFController"}
        Model identifier of the case's controller FMU.
    params : mapping of str to float
        Its parameters as the case runs them (PD: ``Kp``, ``Kd``, ``omega_f``, ``b``, ``c``;
        CNF: the structured names and ``beta``).
    plant : QubeParameters
        The plant FMU's parameters.

    Returns
    -------
    dict of str to float
        :data:`CASE_METRICS` of :func:`loop_metrics`: ``gain_margin`` [-],
        ``phase_margin_deg`` [deg], ``stability_margin`` [-], ``crossover_frequency``,
        ``bandwidth_T``, ``bandwidth_filtered`` (CNF only), ``bandwidth_r_to_y`` [rad/s]. The
        CNF figures are given for the initial (``ρ = 0``) and the final (``ρ = −β``) system,
        with the suffixes ``_initial`` and ``_final``.

    Raises
    ------
    ValueError
        For another controller.
    """
    p = params
    if controller == "PDController":
        L = pd_loop(p["Kp"], p["Kd"], p["omega_f"], plant)
        ry = pd_r_to_y(p["Kp"], p["Kd"], p["omega_f"], p["b"], p["c"], plant)
        metrics = loop_metrics(L, closed_loop_r_to_y=ry)
        return {k: metrics[k] for k in CASE_METRICS if k != "bandwidth_filtered"}
    if controller != "CNFController":
        raise ValueError(f"controller must be 'PDController' or 'CNFController', "
                         f"got {controller!r}")
    design = cnf_design_from_parameters(p, plant)
    gf = (design.filter_num, design.filter_den)
    results: dict[str, float] = {}
    for suffix, rho in (("initial", 0.0), ("final", -float(p["beta"]))):
        metrics = loop_metrics(cnf_loop(design, rho),
                               reference_filter=control.tf(*gf),
                               closed_loop_r_to_y=cnf_r_to_y(design, rho))
        results.update({f"{k}_{suffix}": metrics[k] for k in CASE_METRICS})
    return results
