"""Seed 000 (Chen & Tsai 2018): H∞ loop-shaping K and PI C for the belt-driven servo.

The design chain of Section V.A, computed rather than typed in, with the printed values kept
as a variant (DESIGN.md §6, "000"):

* nominal plant ``P_n = K_t/(J s + B)`` [rad/s per A], weights ``W_u``, ``W_e``, ``α_e``,
  ``α_u``; eq. (5) evaluated from the printed weights is :func:`shaped_plant_from_weights` —
  it does **not** give the printed ``P_s = 2.55 (s + 200)/(s (s + 0.26))``, which the design
  uses;
* the realization of ``P_s`` that reproduces the printed coprime factors is the controllable
  canonical form with ``C_s = [2.55, 509.95]`` (``= 2.55 (s + 199.98)``; with 510 the entry
  ``(A_s + H C_s)[0, 1]`` would be −502.39 instead of the printed −502.34);
* Glover–McFarlane on that realization (:mod:`twodof.design.loop_shaping`): ``γ_opt`` and the
  central ``K∞`` at ``γ``; the printed ``K∞`` is biproper, so it is not the central one;
* ``K = (P_s/P_n) K∞`` (eq. 8 as printed inverts the weights; this product is what eq. 5–8
  mean) with ``P_s`` from that realization, so K's zero sits at 199.98 (printed 200), and the
  PI ``C = C_P + C_I/s`` by pole placement on ``P_n``.

Parameter sets of :func:`design_belt`:

``"corrected"`` (default)
    printed ``K∞``, ``K = (P_s/P_n) K∞`` (gain ≈ 0.0248), ``C`` from the pole-placement formula
    (``C_P ≈ 0.936``, ``C_I ≈ 34.3``).
``"printed"``
    the printed ``K`` (gain 0.01) and ``C_P = 0.45``, ``C_I = 18.25``.
``"central"``
    the central ``K∞`` at ``γ``, ``K = (P_s/P_n) K∞``, ``C`` from the formula.

Sign convention throughout: negative feedback, ``u = K (r − y)``, loops ``1 + P K``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import cast

import control
import numpy as np

from twodof.design.loop_shaping import (
    CoprimeFactors,
    crossing_frequency,
    frequency_response,
    glover_mcfarlane,
    hinf_norm,
    ncf_cost,
)
from twodof.models.belt import B_NOMINAL, J_NOMINAL, KT_NOMINAL, BeltParameters

__all__ = [
    "ALPHA_E",
    "ALPHA_U",
    "CS_PRINTED",
    "K_INF_PRINTED",
    "K_PRINTED",
    "PI_PRINTED",
    "PS_PRINTED",
    "STRUCTURES",
    "WE",
    "WU",
    "BeltDesign",
    "belt_metrics",
    "design_belt",
    "loop_responses",
    "nominal_plant",
    "pi_pole_placement",
    "plant_tf",
    "shaped_plant_from_weights",
    "shaped_plant_realization",
    "structure_interconnection",
    "structure_responses",
]

_s = control.tf("s")

#: Constant weights [rad/s] and [N·m] (rated speed and torque of Table 1).
ALPHA_E = 100.0 * math.pi
ALPHA_U = 6.18
#: Multiplicative uncertainty bound W_u(s) and error weight W_e(s) as printed.
WU = 2e6 * _s / ((_s + 3.1e5) * (_s + 776.9))
WE = 3823.7 * (_s + 200.0) / ((_s + 3.1e5) * (_s + 776.9))
#: Shaped plant as printed, 2.55 (s + 200)/(s (s + 0.26)).
PS_PRINTED = 2.55 * (_s + 200.0) / (_s * (_s + 0.26))
#: Output row of the printed realization of P_s (controllable canonical form).
CS_PRINTED = (2.55, 509.95)
#: Printed K∞ (γ_o = 2.44) and K (eq. 8), for u = K (r − y).
K_INF_PRINTED = 1.12 * (_s + 9.67) * (_s + 2688.0) / ((_s + 48.0) * (_s + 1347.0))
K_PRINTED = (0.01 * (_s + 9.67) * (_s + 200.0) * (_s + 2688.0)
             / (_s * (_s + 48.0) * (_s + 1347.0)))
#: Printed PI gains C_P [A·s/rad], C_I [A/rad].
PI_PRINTED = (0.45, 18.25)
#: Structure names, as the controller FMU's ``structure`` parameter takes them.
STRUCTURES = ("sdof", "double_loop", "reference_feedforward", "dynamic_switching")

PARAMETER_SETS = ("corrected", "printed", "central")


def nominal_plant(J: float = J_NOMINAL, B: float = B_NOMINAL,
                  Kt: float = KT_NOMINAL) -> control.TransferFunction:
    """``P_n(s) = K_t/(J s + B)``: current [A] → motor speed [rad/s]."""
    return control.tf([Kt], [J, B])


def shaped_plant_from_weights(J: float = J_NOMINAL, B: float = B_NOMINAL,
                              Kt: float = KT_NOMINAL) -> control.TransferFunction:
    """Eq. (5), ``P_s = α_e⁻¹ α_u W_e P_n W_u⁻¹``, evaluated from the printed weights.

    The common poles ``(s + 3.1e5)(s + 776.9)`` of ``W_e`` and ``W_u`` cancel exactly, leaving
    ``g (s + 200)/(s (s + B/J))`` with ``g = α_u · 3823.7 · K_t/(α_e · 2e6 · J) ≈ 0.00433``
    — about 1/588 of the printed 2.55 (the pole ``B/J = 0.26087`` rounds to the printed 0.26).

    Returns
    -------
    control.TransferFunction
        The shaped plant of eq. (5) [-], second order.
    """
    gain = ALPHA_U * 3823.7 * Kt / (ALPHA_E * 2e6 * J)
    return gain * (_s + 200.0) / (_s * (_s + B / J))


def shaped_plant_realization(
        C_s: tuple[float, float] = CS_PRINTED,
        pole: float = 0.26) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return the controllable canonical realization of ``P_s = (c₁ s + c₂)/(s (s + pole))``.

    Parameters
    ----------
    C_s : pair of float
        Output row ``[c₁, c₂]``; the printed ``[2.55, 509.95]`` by default.
    pole : float
        The non-zero pole [rad/s] (printed 0.26).

    Returns
    -------
    A_s : ndarray, shape (2, 2)
        ``[[−pole, 0], [1, 0]]``.
    B_s : ndarray, shape (2, 1)
        ``[1, 0]ᵀ``.
    C_s : ndarray, shape (1, 2)
        The output row.
    """
    A_s = np.array([[-pole, 0.0], [1.0, 0.0]])
    B_s = np.array([[1.0], [0.0]])
    return A_s, B_s, np.array([list(C_s)], dtype=float)


def pi_pole_placement(omega_c: float = 2 * math.pi * 10.0, xi_c: float = 0.86,
                      J: float = J_NOMINAL, B: float = B_NOMINAL,
                      Kt: float = KT_NOMINAL) -> tuple[float, float]:
    """PI gains placing the poles of ``P_n C/(1 + P_n C)`` at ``s² + 2 ξ ω s + ω²``.

    Parameters
    ----------
    omega_c : float
        Natural frequency ω_C [rad/s] (10 Hz).
    xi_c : float
        Damping ratio ξ_C [-].
    J, B, Kt : float
        Nominal inertia [kg·m²], friction [N·m·s/rad], torque constant [N·m/A].

    Returns
    -------
    C_P : float
        ``(2 ξ ω J − B)/K_t`` [A·s/rad].
    C_I : float
        ``J ω²/K_t`` [A/rad].
    """
    return (2 * xi_c * omega_c * J - B) / Kt, J * omega_c**2 / Kt


def plant_tf(params: BeltParameters) -> control.TransferFunction:
    """Transfer function current [A] → motor speed ω_m [rad/s] of a belt model.

    The rigid model gives ``K_t/(J s + B)``; the two-mass model, with ``q = c s + k``,
    ``a = J_m s² + (B_m + c) s + k`` and ``b = J_l s² + (B_l + c) s + k``, gives
    ``K_t b / ((a b − q²)/s)`` (the angle integrator cancels exactly).

    Parameters
    ----------
    params : BeltParameters
        Physical parameters (:func:`twodof.models.belt.belt_variant`).

    Returns
    -------
    control.TransferFunction
        Minimal: first order (rigid) or third order (belt).
    """
    if params.rigid:
        return control.tf([params.K_t], [params.J, params.B])
    k, c = params.k_belt, params.c_belt
    a = np.array([params.J_m, params.B_m + c, k])
    b = np.array([params.J_l, params.B_l + c, k])
    q = np.array([c, k])
    den: np.ndarray = np.polysub(np.polymul(a, b), np.polymul(q, q))
    return control.tf(params.K_t * b, den[:-1])  # den[-1] is k² − k² = 0


def _coeffs(sys: control.TransferFunction) -> tuple[np.ndarray, np.ndarray]:
    num, den = control.tfdata(sys)[:2]
    return np.atleast_1d(np.asarray(num, dtype=float).squeeze()), np.atleast_1d(
        np.asarray(den, dtype=float).squeeze())


def _trim(p: np.ndarray) -> np.ndarray:
    nz = np.flatnonzero(np.abs(p) > 0.0)
    return p[nz[0]:] if nz.size else np.zeros(1)


@dataclass(frozen=True)
class BeltDesign:
    """A computed seed-000 design (negative feedback ``u = K (r − y)``).

    Attributes
    ----------
    parameter_set : str
        ``"corrected"``, ``"printed"`` or ``"central"``.
    J, B, Kt : float
        Nominal inertia [kg·m²], friction [N·m·s/rad], torque constant [N·m/A].
    Pn : control.TransferFunction
        Nominal plant [rad/(s·A)].
    A_s, B_s, C_s : ndarray, shapes (2, 2), (2, 1), (1, 2)
        Realization of the shaped plant used for the synthesis.
    Ps : control.TransferFunction
        ``C_s (sI − A_s)⁻¹ B_s`` [-].
    Z, X : ndarray, shape (2, 2)
        Filter and control Riccati solutions.
    H : ndarray, shape (2, 1)
        Output injection of the normalized left coprime factorization.
    A_H : ndarray, shape (2, 2)
        ``A_s + H C_s``.
    factors : CoprimeFactors
        ``Ñ_s``, ``M̃_s`` as state-space systems (and ``Z``, ``H`` again).
    Wd : control.TransferFunction
        ``W_d = M̃_s = det(sI − A_s)/det(sI − A_s − H C_s)`` [-].
    gamma_opt, gamma : float
        Optimal cost and the cost ``γ`` of the central controller [-].
    K_inf_central : control.TransferFunction
        Central Glover–McFarlane controller at ``gamma``.
    K_inf : control.TransferFunction
        The ``K∞`` of this parameter set (printed or central).
    cost_K_inf : float
        ``‖[I; K∞](I + P_s K∞)⁻¹ M̃_s⁻¹‖∞`` of ``K_inf`` [-].
    K : control.TransferFunction
        Internal controller [A·s/rad]: ``(P_s/P_n) K∞`` kept as the exact product (order 4,
        the dipole ``(s + B/J)/(s + 0.26)`` not cancelled), or the printed K.
    K_reduced : control.TransferFunction
        ``K`` with the dipole cancelled, ``(J s + B)/(s + 0.26)`` replaced by ``J``:
        ``(c₁ s + c₂) J/(K_t s) · K∞`` (order 3, the printed K's structure; same
        high-frequency gain, DC-side gain 0.26/0.26087 = 0.9967 of ``K``).
    C_P, C_I : float
        PI gains [A·s/rad], [A/rad].
    """

    parameter_set: str
    J: float
    B: float
    Kt: float
    Pn: control.TransferFunction
    A_s: np.ndarray
    B_s: np.ndarray
    C_s: np.ndarray
    Ps: control.TransferFunction
    Z: np.ndarray
    X: np.ndarray
    H: np.ndarray
    A_H: np.ndarray
    factors: CoprimeFactors
    Wd: control.TransferFunction
    gamma_opt: float
    gamma: float
    K_inf_central: control.TransferFunction
    K_inf: control.TransferFunction
    cost_K_inf: float
    K: control.TransferFunction
    K_reduced: control.TransferFunction
    C_P: float
    C_I: float

    @property
    def C(self) -> control.TransferFunction:
        """External PI controller ``C_P + C_I/s`` [A·s/rad]."""
        return control.tf([self.C_P, self.C_I], [1.0, 0.0])

    @property
    def K_num(self) -> tuple[float, ...]:
        """Numerator of ``K``, descending powers, for a monic denominator (FMU parameters)."""
        num, den = _coeffs(self.K)
        return tuple(float(x) for x in _trim(num) / _trim(den)[0])

    @property
    def K_den(self) -> tuple[float, ...]:
        """Monic denominator of ``K``, descending powers (order ≤ 4)."""
        den = _trim(_coeffs(self.K)[1])
        return tuple(float(x) for x in den / den[0])

    @property
    def K_gain(self) -> float:
        """Zero-pole-gain gain ``g`` of ``K = g Π(s + z)/Π(s + p)`` (leading coefficients)."""
        num, den = (_trim(x) for x in _coeffs(self.K))
        return float(num[0] / den[0])


def design_belt(parameter_set: str = "corrected", gamma: float = 2.44,
                omega_c: float = 2 * math.pi * 10.0, xi_c: float = 0.86,
                J: float = J_NOMINAL, B: float = B_NOMINAL, Kt: float = KT_NOMINAL,
                C_s: tuple[float, float] = CS_PRINTED) -> BeltDesign:
    """Compute the seed-000 design chain.

    Parameters
    ----------
    parameter_set : {"corrected", "printed", "central"}
        Which ``K∞``/``K``/``C`` to use (module docstring).
    gamma : float
        Cost γ of the central ``K∞`` [-] (paper γ_o = 2.44); must exceed ``γ_opt``.
    omega_c : float
        PI natural frequency [rad/s] (ignored by ``"printed"``).
    xi_c : float
        PI damping ratio [-] (ignored by ``"printed"``).
    J, B, Kt : float
        Nominal model [kg·m²], [N·m·s/rad], [N·m/A].
    C_s : pair of float
        Output row of the shaped plant's realization (default the printed one).

    Returns
    -------
    BeltDesign
        The design.

    Raises
    ------
    ValueError
        For an unknown parameter set or ``gamma ≤ γ_opt``.
    """
    if parameter_set not in PARAMETER_SETS:
        raise ValueError(f"unknown parameter set {parameter_set!r} "
                         f"(sets: {', '.join(PARAMETER_SETS)})")
    Pn = nominal_plant(J, B, Kt)
    A_s, B_s, C_sm = shaped_plant_realization(C_s)
    pole = -A_s[0, 0]
    gm = glover_mcfarlane(A_s, B_s, C_sm, gamma=gamma)
    f = gm.factors
    Ps = control.tf([C_sm[0, 0], C_sm[0, 1]], [1.0, pole, 0.0])
    Wd = control.tf(np.poly(A_s), np.poly(f.A_H))  # SISO, D = 0: M̃ zeros = poles of P_s
    K_inf_central = control.tf(*_ss_to_poly(gm.K))
    K_inf = K_INF_PRINTED if parameter_set in ("corrected", "printed") else K_inf_central
    cost = ncf_cost(A_s, B_s, C_sm, None, control.ss(K_inf))
    # P_s/P_n = (c₁ s + c₂)(J s + B) / (K_t s (s + pole))
    kn, kd = _coeffs(K_inf)
    num = np.polymul(np.polymul(C_sm[0], [J, B]), kn)
    den = np.polymul([Kt, Kt * pole, 0.0], kd)
    if parameter_set == "printed":
        K = K_reduced = K_PRINTED
        C_P, C_I = PI_PRINTED
    else:
        K = control.tf(num / den[0], den / den[0])
        # dipole cancelled: (J s + B)/(s + pole) → J
        num_r = J * np.polymul(C_sm[0], kn)
        den_r = np.polymul([Kt, 0.0], kd)
        K_reduced = control.tf(num_r / den_r[0], den_r / den_r[0])
        C_P, C_I = pi_pole_placement(omega_c, xi_c, J, B, Kt)
    return BeltDesign(
        parameter_set=parameter_set, J=J, B=B, Kt=Kt, Pn=Pn, A_s=A_s, B_s=B_s, C_s=C_sm,
        Ps=Ps, Z=f.Z, X=gm.X, H=f.H, A_H=f.A_H, factors=f, Wd=Wd, gamma_opt=gm.gamma_opt,
        gamma=gm.gamma, K_inf_central=K_inf_central, K_inf=K_inf, cost_K_inf=cost, K=K,
        K_reduced=K_reduced, C_P=float(C_P), C_I=float(C_I),
    )


def _ss_to_poly(sys: control.StateSpace) -> tuple[np.ndarray, np.ndarray]:
    tf = control.ss2tf(sys)
    return _coeffs(tf)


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

    ======================  =============================  =================  ==============
    structure               T = y/r                        S = y/d            Ω
    ======================  =============================  =================  ==============
    sdof                    P K / D                        1/D                Ω_K
    double_loop             P(1+KP_n)C / (D + P C(1+KP_n)) 1/(D + PC(1+KP_n)) Ω_CK (eq. 19)
    reference_feedforward   P(1+KP_n)C / ((1+P_nC) D)      1/D                Ω_K
    dynamic_switching       P(1+KP_n)C / Σ (eq. 21)        (1+(1−ψ)P_nC)/Σ    Ω_DS (eq. 23)
    ======================  =============================  =================  ==============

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
    w = np.logspace(-3, 7, 2001) if w is None else np.asarray(w, dtype=float)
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
        out[f"bandwidth_{label}"] = crossing_frequency(T, w, dc / math.sqrt(2.0))
        out[f"bandwidth_{label}_3db"] = crossing_frequency(T, w, dc * 10.0 ** (-3.0 / 20.0))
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
