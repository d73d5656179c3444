"""Seed 000 (Chen & Tsai 2018): H∞ loop-shaping K and PI C for the belt-driven servo.

The design chain of Section V.A, computed rather than typed in, with the printed values kept
as a variant (the errata of seed 000, docs/studies/belt.md):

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

Module layout for seed 000: this module is the design; the loop analysis of the four
structures (:func:`~twodof.studies.belt.loop_analysis.structure_responses`,
:func:`~twodof.studies.belt.loop_analysis.loop_responses`,
:func:`~twodof.studies.belt.loop_analysis.structure_interconnection`,
:func:`~twodof.studies.belt.loop_analysis.belt_metrics` and the per-case analysis) is
:mod:`twodof.studies.belt.loop_analysis`; the frequency tools are :mod:`twodof.design.frequency`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from twodof.design.loop_shaping import CoprimeFactors, glover_mcfarlane, ncf_cost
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
    "design_belt",
    "nominal_plant",
    "pi_pole_placement",
    "plant_tf",
    "shaped_plant_from_weights",
    "shaped_plant_realization",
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
