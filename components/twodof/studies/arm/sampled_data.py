r"""Seed 001, Section 3: the sampled-data H∞ analysis of the feedback loop by lifting.

The generalized plant ``P_S`` of eq. (6), its split into a continuous and a discrete part
(Step 1), the **exact lifting** of the continuous part to a finite-dimensional discrete
system (Step 2) and the equivalent discrete generalized plant ``P_e(λ)`` (Step 3); an
independent **fast-sampling** approximation; and the sampled-data H∞ norm of the closed
loop ``P_S ∗ K2`` for a given ``K2`` (the small-gain condition (4) and the full channel of
eq. (5)). Synthesis of ``K2`` is in :mod:`twodof.studies.arm.k2_synthesis`.

The generalized plant of eq. (6)
--------------------------------
Eq. (6) is a hybrid realization with the state ``[x_R; x_P]``, inputs ``[w(t); u_P[i]]`` and
outputs ``[v_a; y[i]; x_R[i]]``, ``v_a = [v(t); v_u(t); v_P(t); v_R[i]]``. Read row by row::

    x_R[i+1] = A_R x_R[i] − B_R y[i]                    (discrete, e_R = r − y with r = 0)
    ẋ_P(t)   = A_P x_P(t) + Φ w(t) + B_P u_P(t)         (continuous, u_P(t) = H_τ u_P[i])
    v(t)     = Ψ_A x_P(t) + Ψ_B u_P(t)                  (uncertainty input, w = Γ v)
    v_u(t)   = Q_u^½ u_P(t),  v_P(t) = Q_P^½ x_P(t),  v_R[i] = Q_R^½ x_R[i]
    y[i]     = C_P x_P(iτ)                              (S_τ: ideal sampler)
    u_P[i]   = +K2(λ) [y[i]; x_R[i]]                    (seed 001 erratum, docs/studies/arm.md)

In code the continuous part is ``ẋ = A x + B1 w + B2 u``, ``z = C1 x + D12 u``,
``y = C2 x`` (:class:`SampledDataPlant`), the discrete part ``x_R⁺ = A_R x_R − B_R y``,
``z_R = C_R x_R``; the measurement is ``[y; x_R]`` and ``u`` is held over each period.

Assumptions and ambiguities of eq. (6), and how they are resolved
-----------------------------------------------------------------
1. **Hybrid rows.** Eq. (6) writes one realization whose first row (``A_R``, ``−B_R S_τ C_P``)
   is a difference equation and whose second row is a differential equation. Read as above:
   ``x_R`` is a discrete state updated from the sampled ``y``, ``x_P`` a continuous state.
2. **Mixed L2/ℓ2 output.** ``v_a`` stacks continuous signals (L2) and the sequence
   ``v_R[i]`` (ℓ2); eq. (5) does not say how their sizes add. Step 1 assigns ``v_R`` to the
   discrete part ``P_D``, so in ``P_e(λ)`` it is a plain discrete output:
   ``‖v_a‖² = ‖v‖²_L2 + ‖v_u‖²_L2 + ‖v_P‖²_L2 + ‖v_R‖²_ℓ2`` (default
   ``discrete_output_scale = 1``). Reading ``v_R`` as the held signal ``H_τ v_R`` instead
   multiplies it by ``√τ`` (``discrete_output_scale = sqrt(TAU)``).
3. **Square roots of the weights.** ``Q^½`` is the symmetric positive semi-definite root;
   ``Q_P = diag{1, 0}`` gives ``v_P = [y(t); 0]`` (the zero row is kept, it changes nothing).
4. **Sign conventions.** ``e_R = r − y`` gives the ``−B_R S_τ C_P`` of eq. (6); the LFT of
   eq. (5), ``P11 + P12 K2 (I − P22 K2)⁻¹ P21``, is positive feedback ``u = +K2·[y; x_R]``,
   the convention under which the printed K2 stabilizes (seed 001 errata, docs/studies/arm.md).
5. **Nominal point and the uncertainty box (Section 5).** The paper uses ``β̄ = 52.1`` but
   ``δ_β = (β_M − β_m)/2 = 17.35`` with midpoint 52.05, so ``|Γ| ≤ 1`` covers
   ``β ∈ [34.75, 69.45]`` rather than ``[34.7, 69.4]`` (0.3 % of δ_β). The printed 52.1 is
   the default (K2 was designed for it); ``nominal=`` takes the midpoint instead.
   ``Φ Γ Ψ_A`` and ``Φ Γ Ψ_B`` reproduce ``A(α, β)``, ``B(β)`` of eq. (36) exactly with
   ``Γ = diag{(β − β̄)/δ_β, (α − ᾱ)/δ_α}`` (checked in the tests).
6. **D11 = 0.** Eq. (6) has no direct path ``w → v_a``; the lifted ``D̂11`` (the response
   inside one period from zero state) is still a non-zero operator.
7. **The internal model.** ``A_R`` is the companion matrix of eq. (3) built from φ_R; the
   default is the full-precision φ_R (docs/studies/arm.md; the 4-decimal eq. (37) has a
   double root at λ = 1), ``phi=PHI_PRINTED`` takes the printed one.
8. **Step 2 is γ-dependent.** For H∞ the "equivalent finite-dimensional discrete-time
   time-invariant system" of Step 2 depends on the level γ (Bamieh & Pearson 1992); the
   paper's test "‖P_e ∗ K2‖∞ < 1" is the equivalent plant at γ = 1, valid when
   ``1 > ‖D̂11‖``. :func:`equivalent_plant` takes γ (default 1).
9. **Condition (4)** is the channel ``w → v`` of the closed loop alone (the first block of
   ``v_a``); the full channel is all of ``v_a``. (4) is the unstructured small-gain test;
   Γ is diagonal, so any constant ``D = diag{d, 1}`` gives the sufficient condition
   ``‖D G_P D⁻¹‖ < 1`` too (:func:`scaled_small_gain`, not in the paper).

Exact lifting (the H∞ discretization)
-------------------------------------
Lifting (Bamieh & Pearson 1992, §III; Chen & Francis, *Optimal Sampled-Data Control
Systems*, 1995, ch. 10) turns the continuous part into a discrete system with
operator-valued matrices: with ``ξ = [x; u]`` (the held input appended to the state,
``A_a = [[A, B2], [0, 0]]``, ``B_a = [B1; 0]``, ``C_a = [C1, D12]``)::

    Â = e^{A_a τ},  (B̂ w) = ∫₀^τ e^{A_a(τ−s)} B_a w(s) ds,  (Ĉ ξ)(t) = C_a e^{A_a t} ξ,
    (D̂11 w)(t) = ∫₀^t C_a e^{A_a(t−s)} B_a w(s) ds,                         t ∈ [0, τ).

For ``γ > ‖D̂11‖`` the loop shift with the unitary (Halmos) dilation of ``D̂11/γ``
(Bamieh & Pearson 1992; Chen & Francis 1995, the H∞ discretization; Hayakawa, Hara &
Yamamoto 1994, norm-equivalent discrete systems) removes ``D̂11`` without changing whether
``‖closed loop‖ < γ`` for any discrete ``K``; what is left has finite rank and is replaced by
matrices with the same Gramians::

    A_d        = Â + B̂ D̂11* (γ² − D̂11 D̂11*)⁻¹ Ĉ
    B_d B_dᵀ   = γ² B̂ (γ² − D̂11* D̂11)⁻¹ B̂*
    C_dᵀ C_d   = γ² Ĉ* (γ² − D̂11 D̂11*)⁻¹ Ĉ .

All three come from one matrix exponential. Derivation (ours): ``(γ² − D̂11 D̂11*)⁻¹ Ĉ ξ₀``
and ``(γ² − D̂11* D̂11)⁻¹ B̂* η`` solve two-point boundary-value problems of the Hamiltonian
flow ``d/dt [x; π] = H [x; π]``, with ``x(0) = ξ₀, π(τ) = 0`` and ``x(0) = 0, π(τ) = η``::

    H = [[A_a, γ⁻² B_a B_aᵀ], [−C_aᵀ C_a, −A_aᵀ]],   e^{Hτ} = [[Σ11, Σ12], [Σ21, Σ22]],
    A_d = Σ11 − Σ12 Σ22⁻¹ Σ21 (= Σ22⁻ᵀ),  B_d B_dᵀ = γ² Σ12 Σ22⁻¹,  C_dᵀ C_d = −Σ22⁻¹ Σ21 .

The first ``n`` rows of ``A_d`` are ``[A_γ, B2_γ]`` (state and held-input matrices), its
last ``m`` rows are ``[0, I]``; ``B_d`` is ``n × n`` (w enters only the plant state) and
``C_d = [C1_γ, D12_γ]`` is ``(n + m) × (n + m)``. As ``γ → ∞`` these tend to the ZOH
discretization and the finite-horizon Gramians. ``σ`` is a singular value of ``D̂11`` exactly
when ``Σ22(τ)`` is singular at ``γ = σ``; ``γ > ‖D̂11‖`` iff ``Σ22(t)`` stays nonsingular on
``[0, τ]`` (no conjugate point; :func:`intersample_norm`).

The sampled-data norm is then ``inf{γ > ‖D̂11‖ : K stabilizes P_e(γ), ‖P_e(γ) ∗ K‖∞ < γ}``,
found by bisection on γ; each test is a discrete H∞ norm computed with slycot's ``ab13dd``
(Bruinsma–Steinbuch two-step algorithm on the symplectic pencil, via
:func:`~twodof.design.frequency.discrete_hinf_norm`, checked on a grid; the state-space
norms :func:`discrete_hinf_norm`, :func:`continuous_hinf_norm` and
:func:`max_singular_values` live in :mod:`twodof.design.frequency` and are re-exported
here). The peak frequency is that of ``P_e(γ*) ∗ K`` in ``[0, π/τ]`` rad/s: the lifted
frequency, defined modulo the sampling frequency ``2π/τ``.

Fast sampling (the independent check)
-------------------------------------
The continuous part is discretized with a ZOH at ``h = τ/N`` (``w`` piecewise constant on
the fine grid, ``z`` sampled on it), ``w`` and ``z`` scaled by ``√h`` so that ℓ2 norms of the
fine samples approximate L2 norms, and ``N`` fine steps are stacked into one step of
length τ: ``N·n_w`` inputs and ``N·n_z`` outputs, the held ``u`` and the sampled ``y`` at the
first fine instant. For the seed-001 loop the norm converges from below and the error
falls as ``N⁻²`` (it quarters when ``N`` doubles; the tests check the ratio), so
``(4 γ_2N − γ_N)/3`` is a much better estimate. ``N = 1`` is the loop seen **at the sampling
instants only** (``w`` held over a period, ``v`` sampled).

Findings for the printed K2 (computed here; the tests pin them)
---------------------------------------------------------------
* Condition (4): ``‖w → v‖ = 1.56531`` with its peak at 212.93 rad/s (exact lifting; fast
  sampling 1.56524 at N = 80), so (4) is **not** met; at the sampling instants alone
  (N = 1) the figure is 1.2108 (171.4 rad/s). Φ has two equal columns, so every figure of
  (4) is √2 times that of the single input ``w_β``; the single channel ``w_β → v_β`` is
  0.8551 at the sampling instants and 1.1062 with the inter-sample behaviour. The best
  diagonal scaling (d ≈ 0.18) lowers (4) to 1.1426, still above 1.
* Full channel of eq. (5): ``‖P_S ∗ K2‖ = 2.1208`` at 28.0 rad/s, dominated by
  ``v_R = x_R`` (without ``v_R`` it is 1.5679 at 212.9 rad/s, i.e. the ``v`` block;
  with ``v_R`` counted as a held signal, ``discrete_output_scale = √τ``, also 1.5679).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple

import numpy as np
from scipy.linalg import expm
from scipy.optimize import minimize_scalar

from twodof.design.frequency import (
    continuous_hinf_norm,
    discrete_hinf_norm,
    max_singular_values,
)
from twodof.studies.arm.preview_design import (
    ALPHA_BOX,
    ALPHA_NOMINAL,
    BETA_BOX,
    BETA_NOMINAL,
    K2_PRINTED,
    OMEGAS,
    TAU,
    K2Realization,
    internal_model,
    internal_model_realization,
)

__all__ = [
    "FAST_SAMPLING_N",
    "ArmUncertainty",
    "ChannelNorms",
    "DiscretePlant",
    "HinfDiscretization",
    "NormResult",
    "SampledDataError",
    "SampledDataNorms",
    "SampledDataPlant",
    "arm_uncertainty",
    "close_loop",
    "continuous_hinf_norm",
    "discrete_hinf_norm",
    "equivalent_plant",
    "fast_sampling_plant",
    "generalized_plant",
    "hinf_discretization",
    "intersample_norm",
    "k2_matrices",
    "lifted_norm",
    "lifted_open_loop_norm",
    "matrix_spectral_radius",
    "max_singular_values",
    "sampled_data_norm",
    "scaled_small_gain",
    "select_channels",
]

#: Sub-steps of the fast-sampling check (issue 18).
FAST_SAMPLING_N = (10, 20, 40, 80)

_CHANNELS = ("robust", "full")


class SampledDataError(ValueError):
    """A sampled-data H∞ computation cannot be carried out (one line: what and why)."""


# --------------------------------------------------------------------------- data


class ArmUncertainty(NamedTuple):
    """Eq. (1) for the arm of Section 5: nominal triplet and the uncertainty structure.

    Attributes
    ----------
    A_P : ndarray, shape (2, 2)
        ``[[0, 1], [−β̄, −ᾱ]]`` [1/s², 1/s].
    B_P : ndarray, shape (2, 1)
        ``[0; β̄]`` [rad/(V·s²)].
    C_P : ndarray, shape (1, 2)
        ``[1, 0]``.
    Phi : ndarray, shape (2, 2)
        Φ ``[[0, 0], [1, 1]]``.
    Psi_A : ndarray, shape (2, 2)
        Ψ_A ``diag{−δ_β, −δ_α}``.
    Psi_B : ndarray, shape (2, 1)
        Ψ_B ``[δ_β; 0]``.
    """

    A_P: np.ndarray
    B_P: np.ndarray
    C_P: np.ndarray
    Phi: np.ndarray
    Psi_A: np.ndarray
    Psi_B: np.ndarray


@dataclass(frozen=True, eq=False)
class SampledDataPlant:
    """Generalized plant split as in Step 1: continuous part and discrete part.

    Continuous part (``u`` held over each period, ``y`` sampled at ``iτ``)::

        ẋ = A x + B1 w + B2 u,   z = C1 x + D12 u,   y = C2 x.

    Discrete part (the internal model driven by ``e_R = −y``, and its weighted output)::

        x_R[i+1] = A_R x_R[i] − B_R y[i],   z_R[i] = C_R x_R[i].

    The controller sees ``[y; x_R]``; the performance output is ``[z; z_R]``.

    Attributes
    ----------
    A : ndarray, shape (n, n)
    B1 : ndarray, shape (n, n_w)
    B2 : ndarray, shape (n, m)
    C1 : ndarray, shape (n_z, n)
    D12 : ndarray, shape (n_z, m)
    C2 : ndarray, shape (p, n)
    A_R : ndarray, shape (L, L)
    B_R : ndarray, shape (L, p)
    C_R : ndarray, shape (n_zR, L)
        ``n_zR = 0`` for condition (4).
    tau : float
        Sampling period [s].
    """

    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C1: np.ndarray
    D12: np.ndarray
    C2: np.ndarray
    A_R: np.ndarray
    B_R: np.ndarray
    C_R: np.ndarray
    tau: float

    @property
    def n(self) -> int:
        """Continuous states."""
        return int(self.A.shape[0])

    @property
    def m(self) -> int:
        """Control inputs."""
        return int(self.B2.shape[1])

    @property
    def L(self) -> int:
        """Discrete states."""
        return int(self.A_R.shape[0])

    def continuous_triplet(self, with_hold: bool = False) -> tuple[np.ndarray, ...]:
        """Return ``(A, B1, C1)`` or, ``with_hold``, the augmented ``(A_a, B_a, C_a)``.

        Parameters
        ----------
        with_hold : bool
            Append the held input to the state: ``A_a = [[A, B2], [0, 0]]``,
            ``B_a = [B1; 0]``, ``C_a = [C1, D12]``.

        Returns
        -------
        tuple of ndarray
        """
        if not with_hold:
            return self.A, self.B1, self.C1
        n, m = self.n, self.m
        A_a = np.zeros((n + m, n + m))
        A_a[:n, :n] = self.A
        A_a[:n, n:] = self.B2
        B_a = np.vstack([self.B1, np.zeros((m, self.B1.shape[1]))])
        return A_a, B_a, np.hstack([self.C1, self.D12])


@dataclass(frozen=True, eq=False)
class DiscretePlant:
    """A discrete generalized plant ``[z; y_m] = P [w; u]`` of sampling period ``dt``.

    ``x⁺ = A x + B [w; u]``, ``[z; y_m] = C x + D [w; u]``.

    Attributes
    ----------
    A : ndarray, shape (n_x, n_x)
    B : ndarray, shape (n_x, n_w + n_u)
    C : ndarray, shape (n_z + n_m, n_x)
    D : ndarray, shape (n_z + n_m, n_w + n_u)
    n_w, n_u, n_m : int
        Disturbance inputs, control inputs, measured outputs (the last ``n_m`` rows).
    dt : float
        Sampling period [s].
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    n_w: int
    n_u: int
    n_m: int
    dt: float
    n_z: int = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "n_z", int(self.C.shape[0]) - self.n_m)

    def to_statespace(self) -> Any:
        """Return the plant as a ``control.StateSpace`` with ``dt`` set.

        Returns
        -------
        control.StateSpace
        """
        import control

        return control.ss(self.A, self.B, self.C, self.D, self.dt)


class HinfDiscretization(NamedTuple):
    """Exact lifting of the continuous part at level γ (the H∞ discretization).

    Attributes
    ----------
    A : ndarray, shape (n, n)
        ``A_γ`` (→ ``e^{Aτ}`` as γ → ∞).
    B1 : ndarray, shape (n, n)
        ``B1_γ``, any factor of ``γ² Σ12 Σ22⁻¹`` (per unit ℓ2 of the equivalent input).
    B2 : ndarray, shape (n, m)
        ``B2_γ`` (→ the ZOH input matrix as γ → ∞).
    C1 : ndarray, shape (n + m, n)
    D12 : ndarray, shape (n + m, m)
        ``[C1_γ, D12_γ]``, a factor of ``−Σ22⁻¹ Σ21``.
    gamma : float
        Level γ [-].
    """

    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C1: np.ndarray
    D12: np.ndarray
    gamma: float


class NormResult(NamedTuple):
    """One H∞ norm and where it peaks.

    Attributes
    ----------
    gamma : float
        The norm [-] (``inf`` if the loop is unstable).
    omega : float
        Peak frequency [rad/s]; for discrete (lifted) systems in ``[0, π/τ]``, the lifted
        frequency (defined modulo ``2π/τ``).
    method : str
        ``"exact"`` (lifting), ``"fast"`` (fast sampling), ``"continuous"``.
    N : int or None
        Fast-sampling sub-steps (1: the sampling instants alone).
    """

    gamma: float
    omega: float
    method: str
    N: int | None = None


@dataclass(frozen=True)
class ChannelNorms:
    """The sampled-data norm of one channel by every method.

    Attributes
    ----------
    channel : str
        ``"robust"`` (condition (4), ``w → v``) or ``"full"`` (``w → v_a``).
    exact : NormResult
        Exact lifting.
    fast : dict of int to NormResult
        Fast sampling per ``N``.
    sample_points : NormResult
        ``N = 1``: ``w`` held over a period and the output seen only at ``iτ``.
    intersample : float
        ``‖D̂11‖``, the norm of the response inside one period from zero state [-].
    """

    channel: str
    exact: NormResult
    fast: dict[int, NormResult]
    sample_points: NormResult
    intersample: float


@dataclass(frozen=True)
class SampledDataNorms:
    """Condition (4) and the full channel of eq. (5) for one K2.

    Attributes
    ----------
    robust : ChannelNorms
        ``‖w → v‖`` (condition (4): robust stability needs < 1).
    full : ChannelNorms
        ``‖P_S ∗ K2‖`` (eq. 5: the paper's design target < 1).
    spectral_radius : float
        Of the sampled closed loop (< 1: ``K2`` stabilizes the nominal loop).
    """

    robust: ChannelNorms
    full: ChannelNorms
    spectral_radius: float


# --------------------------------------------------------------------------- eq. (6)


def arm_uncertainty(alpha_box: tuple[float, float] = ALPHA_BOX,
                    beta_box: tuple[float, float] = BETA_BOX,
                    nominal: tuple[float, float] | None = (ALPHA_NOMINAL, BETA_NOMINAL)
                    ) -> ArmUncertainty:
    """Return A_P, B_P, C_P, Φ, Ψ_A, Ψ_B of Section 5 (eq. 36 in the form of eq. 1).

    Parameters
    ----------
    alpha_box : (float, float)
        ``[α_m, α_M]`` [1/s].
    beta_box : (float, float)
        ``[β_m, β_M]`` [1/s²].
    nominal : (float, float) or None
        ``(ᾱ, β̄)``; default the printed (6.25, 52.1); ``None`` takes the box midpoints.

    Returns
    -------
    ArmUncertainty
    """
    (a_m, a_M), (b_m, b_M) = alpha_box, beta_box
    if not (0 < a_m <= a_M and 0 < b_m <= b_M):
        raise SampledDataError(f"need 0 < min <= max in the α/β box, got {alpha_box}, "
                               f"{beta_box}")
    a_bar, b_bar = ((a_M + a_m) / 2, (b_M + b_m) / 2) if nominal is None else nominal
    d_a, d_b = (a_M - a_m) / 2, (b_M - b_m) / 2
    return ArmUncertainty(
        A_P=np.array([[0.0, 1.0], [-b_bar, -a_bar]]), B_P=np.array([[0.0], [b_bar]]),
        C_P=np.array([[1.0, 0.0]]), Phi=np.array([[0.0, 0.0], [1.0, 1.0]]),
        Psi_A=np.diag([-d_b, -d_a]), Psi_B=np.array([[d_b], [0.0]]))


def _psd_sqrt(Q: np.ndarray | float, name: str) -> np.ndarray:
    """Symmetric PSD square root of a weight (scalar or matrix)."""
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    if Q.shape[0] != Q.shape[1] or not np.allclose(Q, Q.T, rtol=0, atol=1e-12 * (1 + abs(Q).max())):
        raise SampledDataError(f"{name} must be a symmetric square matrix, got shape {Q.shape}")
    lam, V = np.linalg.eigh(Q)
    if lam.min(initial=0.0) < -1e-12 * max(1.0, lam.max(initial=0.0)):
        raise SampledDataError(f"{name} must be positive semi-definite, min eigenvalue "
                               f"{lam.min():.3g}")
    return (V * np.sqrt(np.clip(lam, 0.0, None))) @ V.T


def generalized_plant(channel: str = "full", *, uncertainty: ArmUncertainty | None = None,
                      tau: float = TAU, phi: np.ndarray | None = None, Q_u: float = 1.0,
                      Q_P: np.ndarray | None = None, Q_R: np.ndarray | None = None,
                      discrete_output_scale: float = 1.0) -> SampledDataPlant:
    """Build ``P_S`` of eq. (6), split as in Step 1.

    Parameters
    ----------
    channel : {"full", "robust"}
        ``"full"``: performance output ``v_a = [v; v_u; v_P; v_R]`` (eq. 5);
        ``"robust"``: ``v`` alone (condition (4)).
    uncertainty : ArmUncertainty, optional
        Plant triplet, Φ, Ψ_A, Ψ_B; default :func:`arm_uncertainty` of Section 5.
    tau : float
        Sampling period [s].
    phi : ndarray, shape (L + 1,), optional
        φ_R, λ-ascending; default the full-precision internal model of the reference.
    Q_u : float
        Weight on ``u_P`` [1/V²].
    Q_P : ndarray, shape (n_P, n_P), optional
        Weight on ``x_P``; default ``diag{1, 0}``.
    Q_R : ndarray, shape (L, L), optional
        Weight on ``x_R``; default ``I_L``.
    discrete_output_scale : float
        Factor on ``v_R`` (assumption 2 of the module docstring): 1 counts ``v_R`` in ℓ2,
        ``√τ`` counts the held signal in L2.

    Returns
    -------
    SampledDataPlant
        ``n = n_P`` continuous states, ``n_w = 2``, ``m = 1``, ``p = 1``, ``L`` discrete
        states; ``n_z = 2`` (robust) or ``2 + 1 + n_P`` (full), ``n_zR = 0`` or ``L``.
    """
    if channel not in _CHANNELS:
        raise SampledDataError(f"channel must be one of {_CHANNELS}, got {channel!r}")
    if not tau > 0:
        raise SampledDataError(f"tau must be > 0, got {tau}")
    unc = arm_uncertainty() if uncertainty is None else uncertainty
    phi = internal_model(OMEGAS, tau) if phi is None else np.asarray(phi, dtype=float)
    try:
        A_R, B_R = internal_model_realization(phi)
    except ValueError as exc:
        raise SampledDataError(str(exc)) from None
    B_R = B_R[:, None]
    n, m, L = unc.A_P.shape[0], unc.B_P.shape[1], A_R.shape[0]
    C1, D12 = unc.Psi_A, unc.Psi_B
    C_R = np.zeros((0, L))
    if channel == "full":
        Ru = _psd_sqrt(Q_u, "Q_u")
        RP = _psd_sqrt(np.diag([1.0] + [0.0] * (n - 1)) if Q_P is None else Q_P, "Q_P")
        RR = _psd_sqrt(np.eye(L) if Q_R is None else Q_R, "Q_R")
        if Ru.shape != (m, m) or RP.shape != (n, n) or RR.shape != (L, L):
            raise SampledDataError(f"weights must be {m}x{m}, {n}x{n}, {L}x{L}")
        C1 = np.vstack([unc.Psi_A, np.zeros((m, n)), RP])
        D12 = np.vstack([unc.Psi_B, Ru, np.zeros((n, m))])
        C_R = float(discrete_output_scale) * RR
    return SampledDataPlant(A=unc.A_P, B1=unc.Phi, B2=unc.B_P, C1=C1, D12=D12, C2=unc.C_P,
                            A_R=A_R, B_R=B_R, C_R=C_R, tau=float(tau))


def select_channels(plant: SampledDataPlant, w: Sequence[int] | None = None,
                    z: Sequence[int] | None = None) -> SampledDataPlant:
    """Keep some disturbance inputs and continuous performance outputs of a plant.

    For example ``select_channels(generalized_plant("robust"), w=[0], z=[0])`` is the single
    β channel ``w_β → v_β`` of condition (4).

    Parameters
    ----------
    plant : SampledDataPlant
    w : sequence of int, optional
        Columns of ``B1`` kept (default all).
    z : sequence of int, optional
        Rows of ``C1``/``D12`` kept (default all); the discrete output ``z_R`` is kept.

    Returns
    -------
    SampledDataPlant
    """
    cols = list(range(plant.B1.shape[1])) if w is None else list(w)
    rows = list(range(plant.C1.shape[0])) if z is None else list(z)
    if not cols or not rows:
        raise SampledDataError("select at least one input and one output")
    if max(cols) >= plant.B1.shape[1] or max(rows) >= plant.C1.shape[0] or min(cols + rows) < 0:
        raise SampledDataError(f"channel index out of range: w={cols}, z={rows}")
    return replace(plant, B1=plant.B1[:, cols], C1=plant.C1[rows], D12=plant.D12[rows])


# --------------------------------------------------------------------------- exact lifting


def _hamiltonian(A: np.ndarray, B: np.ndarray, C: np.ndarray, gamma: float) -> np.ndarray:
    """``H = [[A, γ⁻² B Bᵀ], [−Cᵀ C, −Aᵀ]]``, shape (2n, 2n)."""
    return np.block([[A, (B @ B.T) / gamma**2], [-(C.T @ C), -A.T]])


def _factor_psd(M: np.ndarray, what: str) -> np.ndarray:
    """``F`` with ``Fᵀ F = M`` for a symmetric PSD ``M`` (eigendecomposition), shape of M."""
    M = (M + M.T) / 2
    lam, V = np.linalg.eigh(M)
    scale = max(float(np.max(np.abs(lam), initial=0.0)), np.finfo(float).tiny)
    if lam.min(initial=0.0) < -1e-8 * scale:
        raise SampledDataError(f"{what} is not positive semi-definite (min eigenvalue "
                               f"{lam.min():.3g}): gamma is at or below the intersample norm")
    return np.sqrt(np.clip(lam, 0.0, None))[:, None] * V.T


def hinf_discretization(plant: SampledDataPlant, gamma: float) -> HinfDiscretization:
    """Lift the continuous part exactly over one period: the H∞ discretization at level γ.

    ``e^{Hτ}`` of the Hamiltonian ``H = [[A_a, γ⁻² B_a B_aᵀ], [−C_aᵀ C_a, −A_aᵀ]]`` on the
    input-augmented state (module docstring; Bamieh & Pearson 1992, Chen & Francis 1995
    §10.5) gives ``A_d = Σ11 − Σ12 Σ22⁻¹ Σ21``, ``B_d B_dᵀ = γ² Σ12 Σ22⁻¹`` and
    ``C_dᵀ C_d = −Σ22⁻¹ Σ21``.

    Parameters
    ----------
    plant : SampledDataPlant
        Only its continuous part is used.
    gamma : float
        Level γ [-], must exceed ``‖D̂11‖`` (:func:`intersample_norm`).

    Returns
    -------
    HinfDiscretization
    """
    if not gamma > 0 or not math.isfinite(gamma):
        raise SampledDataError(f"gamma must be finite and > 0, got {gamma}")
    n, m = plant.n, plant.m
    A_a, B_a, C_a = plant.continuous_triplet(with_hold=True)
    k = n + m
    S = expm(_hamiltonian(A_a, B_a, C_a, gamma) * plant.tau)
    S11, S12, S21, S22 = S[:k, :k], S[:k, k:], S[k:, :k], S[k:, k:]
    if np.linalg.cond(S22) > 1e12:
        raise SampledDataError(f"Σ22 is singular at gamma = {gamma:.6g}: a conjugate point, "
                               "gamma is at or below the intersample norm")
    Ad = S11 - S12 @ np.linalg.solve(S22, S21)
    W = gamma**2 * np.linalg.solve(S22.T, S12.T).T  # γ² Σ12 Σ22⁻¹
    M = -np.linalg.solve(S22, S21)
    B1 = _factor_psd(W[:n, :n], "γ² Σ12 Σ22⁻¹").T  # B1 B1ᵀ = W
    Cd = _factor_psd(M, "−Σ22⁻¹ Σ21")
    return HinfDiscretization(A=Ad[:n, :n], B1=B1, B2=Ad[:n, n:], C1=Cd[:, :n],
                              D12=Cd[:, n:], gamma=float(gamma))


def _no_conjugate_point(A: np.ndarray, B: np.ndarray, C: np.ndarray, tau: float,
                        gamma: float, grid: int) -> bool:
    """Check that ``Σ22(t)`` is nonsingular and ``Σ12 Σ22⁻¹ ⪰ 0`` at ``t = kτ/grid``."""
    step = expm(_hamiltonian(A, B, C, gamma) * (tau / grid))
    n = A.shape[0]
    S = np.eye(2 * n)
    for _ in range(grid):
        S = S @ step
        S12, S22 = S[:n, n:], S[n:, n:]
        if np.linalg.det(S22) <= 0 or np.linalg.cond(S22) > 1e12:
            return False
        X = np.linalg.solve(S22.T, S12.T).T
        if np.linalg.eigvalsh((X + X.T) / 2).min() < -1e-10 * max(1.0, np.abs(X).max()):
            return False
    return True


def intersample_norm(plant: SampledDataPlant, grid: int = 64, rtol: float = 1e-6) -> float:
    """Return ``‖D̂11‖``, the L2-induced norm of ``w → z`` on ``[0, τ)`` from zero state.

    ``γ > ‖D̂11‖`` iff the Hamiltonian flow has no conjugate point in ``(0, τ]``: ``Σ22(t)``
    nonsingular and the Riccati solution ``X(t) = Σ12(t) Σ22(t)⁻¹`` positive semi-definite
    for all t. The test runs on a uniform grid of ``t`` (after a conjugate point one
    eigenvalue of ``X`` stays negative for a fraction of the period, which the grid sees);
    bisection on γ.

    Parameters
    ----------
    plant : SampledDataPlant
        Its continuous part ``(A, B1, C1)``.
    grid : int
        Time points on ``(0, τ]``.
    rtol : float
        Relative accuracy of the bisection.

    Returns
    -------
    float
        ``‖D̂11‖`` [-] (0 if ``B1`` or ``C1`` is zero).
    """
    A, B, C = plant.continuous_triplet()
    tau = plant.tau
    nb, nc = float(np.linalg.norm(B, 2)), float(np.linalg.norm(C, 2))
    if nb == 0.0 or nc == 0.0:
        return 0.0
    # ‖D̂11‖ ≤ ∫₀^τ ‖C e^{At} B‖ dt ≤ τ ‖C‖ ‖B‖ e^{‖A‖τ}
    hi = 1.01 * tau * nb * nc * math.exp(float(np.linalg.norm(A, 2)) * tau)
    lo = 0.0
    while hi - lo > rtol * hi:
        mid = (lo + hi) / 2
        if _no_conjugate_point(A, B, C, tau, mid, grid):
            hi = mid
        else:
            lo = mid
    return hi


def _assemble(plant: SampledDataPlant, Ad: np.ndarray, Bw: np.ndarray, Bu: np.ndarray,
              Cz: np.ndarray, Dzw: np.ndarray, Dzu: np.ndarray) -> DiscretePlant:
    """Step 3: close the lifted continuous part with the discrete part ``P_D``.

    State ``[x_R; x]`` (the order of eq. 6), inputs ``[w_d; u]``, outputs
    ``[z_d; z_R; y; x_R]``.
    """
    n, L, m = plant.n, plant.L, plant.m
    p = plant.C2.shape[0]
    nw, nz, nzR = Bw.shape[1], Cz.shape[0], plant.C_R.shape[0]
    A = np.block([[plant.A_R, -plant.B_R @ plant.C2], [np.zeros((n, L)), Ad]])
    B = np.block([[np.zeros((L, nw)), np.zeros((L, m))], [Bw, Bu]])
    C = np.block([[np.zeros((nz, L)), Cz], [plant.C_R, np.zeros((nzR, n))],
                  [np.zeros((p, L)), plant.C2], [np.eye(L), np.zeros((L, n))]])
    D = np.zeros((nz + nzR + p + L, nw + m))
    D[:nz, :nw] = Dzw
    D[:nz, nw:] = Dzu
    return DiscretePlant(A=A, B=B, C=C, D=D, n_w=nw, n_u=m, n_m=p + L, dt=plant.tau)


def equivalent_plant(plant: SampledDataPlant, gamma: float = 1.0) -> DiscretePlant:
    """Return ``P_e(λ) = P̌_C(λ) ∗ P_D(λ)`` (Steps 2–3) at level γ.

    For ``γ > ‖D̂11‖``: a discrete ``K`` stabilizes ``P_S`` with ``‖P_S ∗ K‖ < γ`` iff it
    stabilizes ``P_e`` with ``‖P_e ∗ K‖∞ < γ``. The paper's test is γ = 1.

    Parameters
    ----------
    plant : SampledDataPlant
    gamma : float
        Level γ [-].

    Returns
    -------
    DiscretePlant
        State ``[x_R (L); x_P (n)]``; inputs ``[w_d (n); u (m)]``; outputs
        ``[z_d (n + m); z_R (n_zR); y (p); x_R (L)]``; ``dt = τ``.
    """
    d = hinf_discretization(plant, gamma)
    return _assemble(plant, d.A, d.B1, d.B2, d.C1, np.zeros((d.C1.shape[0], d.B1.shape[1])),
                     d.D12)


# --------------------------------------------------------------------------- fast sampling


def fast_sampling_plant(plant: SampledDataPlant, N: int) -> DiscretePlant:
    """Approximate the lifted continuous part by N ZOH sub-steps of ``h = τ/N``, stacked.

    Fine step ``j = 0 … N−1``: ``x_{j+1} = A_h x_j + B1_h w_j + B2_h u``,
    ``z_j = C1 x_j + D12 u``; inputs ``√h w_j`` and outputs ``√h z_j`` (ℓ2 of the fine
    samples ≈ L2 of the signals).

    Parameters
    ----------
    plant : SampledDataPlant
    N : int
        Sub-steps per period, ≥ 1 (1: the sampling instants alone).

    Returns
    -------
    DiscretePlant
        State ``[x_R; x_P]``; inputs ``[w_0 … w_{N−1} (N·n_w); u]``; outputs
        ``[z_0 … z_{N−1} (N·n_z); z_R; y; x_R]``; ``dt = τ``.
    """
    if int(N) != N or N < 1:
        raise SampledDataError(f"N must be an integer >= 1, got {N}")
    N = int(N)
    n, m = plant.n, plant.m
    nw, nz = plant.B1.shape[1], plant.C1.shape[0]
    h = plant.tau / N
    E = np.zeros((n + nw + m, n + nw + m))
    E[:n, :n], E[:n, n:n + nw], E[:n, n + nw:] = plant.A, plant.B1, plant.B2
    Eh = expm(E * h)
    Ah, B1h, B2h = Eh[:n, :n], Eh[:n, n:n + nw], Eh[:n, n + nw:]
    powers = [np.eye(n)]
    for _ in range(N):
        powers.append(Ah @ powers[-1])
    sq = math.sqrt(h)
    Bw = np.hstack([powers[N - 1 - j] @ B1h for j in range(N)]) / sq
    Bu = sum((powers[N - 1 - j] @ B2h for j in range(N)), np.zeros((n, m)))
    Cz = sq * np.vstack([plant.C1 @ powers[j] for j in range(N)])
    Dzw = np.zeros((N * nz, N * nw))
    Dzu = np.zeros((N * nz, m))
    held = np.zeros((n, m))  # Σ_{i<j} A_h^{j−1−i} B2_h: the state the held u builds up
    for j in range(N):
        rows = slice(j * nz, (j + 1) * nz)
        for i in range(j):
            Dzw[rows, i * nw:(i + 1) * nw] = plant.C1 @ powers[j - 1 - i] @ B1h
        Dzu[rows] = sq * (plant.C1 @ held + plant.D12)
        held = Ah @ held + B2h
    return _assemble(plant, powers[N], Bw, Bu, Cz, Dzw, Dzu)


# --------------------------------------------------------------------------- norms


def k2_matrices(K2: K2Realization | Sequence[np.ndarray]
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Return ``(A_K, B_K, C_K, D_K)`` of a controller on ``[y; x_R]``.

    Parameters
    ----------
    K2 : K2Realization or (A_K, B_K, C_K, D_K)
        ``x_K⁺ = A x_K + B [y; x_R]``, ``u = C x_K + D [y; x_R]``: the one-state K2 of the
        paper, or matrices of any order (for example a full-order H∞ controller).

    Returns
    -------
    A_K : ndarray, shape (n_K, n_K)
    B_K : ndarray, shape (n_K, 1 + L)
    C_K : ndarray, shape (1, n_K)
    D_K : ndarray, shape (1, 1 + L)
        [V/rad] on ``y``, [V] per unit of ``x_R``.
    """
    if not isinstance(K2, K2Realization):
        A, B, C, D = (np.atleast_2d(np.asarray(x, dtype=float)) for x in K2)
        nk = A.shape[0]
        if A.shape != (nk, nk) or B.shape[0] != nk or C.shape[1] != nk or \
                D.shape != (C.shape[0], B.shape[1]):
            raise SampledDataError(f"controller matrices do not fit: A {A.shape}, B {B.shape}, "
                                   f"C {C.shape}, D {D.shape}")
        return A, B, C, D
    B = np.atleast_2d(np.asarray(K2.B, dtype=float))
    D = np.atleast_2d(np.asarray(K2.D, dtype=float))
    return np.array([[float(K2.A)]]), B, np.array([[float(K2.C)]]), D


def close_loop(P: DiscretePlant, K2: K2Realization | Sequence[np.ndarray]
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Close ``u = +K2·y_m`` around a discrete generalized plant: the map ``w → z``.

    Parameters
    ----------
    P : DiscretePlant
        With ``D[y_m, u] = 0`` (strictly proper in ``u``, as ``P_e`` is).
    K2 : K2Realization or (A_K, B_K, C_K, D_K)
        Controller on the ``n_m`` measured outputs (:func:`k2_matrices`).

    Returns
    -------
    A, B, C, D : ndarray
        Closed loop, state ``[x_plant; x_K]``: shapes ``(n_x + n_K, n_x + n_K)``,
        ``(n_x + n_K, n_w)``, ``(n_z, n_x + n_K)``, ``(n_z, n_w)``.
    """
    Ak, Bk, Ck, Dk = k2_matrices(K2)
    nw, nz = P.n_w, P.n_z
    if Bk.shape[1] != P.n_m:
        raise SampledDataError(f"K2 has {Bk.shape[1]} inputs, the plant measures {P.n_m}")
    Bw, Bu = P.B[:, :nw], P.B[:, nw:]
    Cz, Cm = P.C[:nz], P.C[nz:]
    Dzw, Dzu, Dmw, Dmu = P.D[:nz, :nw], P.D[:nz, nw:], P.D[nz:, :nw], P.D[nz:, nw:]
    if np.any(Dmu != 0):
        raise SampledDataError("the measured outputs must not depend on u directly")
    A = np.block([[P.A + Bu @ Dk @ Cm, Bu @ Ck], [Bk @ Cm, Ak]])
    B = np.vstack([Bw + Bu @ Dk @ Dmw, Bk @ Dmw])
    C = np.hstack([Cz + Dzu @ Dk @ Cm, Dzu @ Ck])
    D = Dzw + Dzu @ Dk @ Dmw
    return A, B, C, D


def matrix_spectral_radius(A: np.ndarray) -> float:
    """Return ``max |eig(A)|`` (0 for an empty matrix): < 1 is a Schur-stable ``A``.

    Parameters
    ----------
    A : ndarray, shape (n, n)

    Returns
    -------
    float
    """
    return float(np.max(np.abs(np.linalg.eigvals(A)), initial=0.0))


def _below(plant: SampledDataPlant, K2: K2Realization | Sequence[np.ndarray],
           gamma: float) -> tuple[bool, float]:
    """Whether the sampled-data norm is < γ, and the peak frequency of ``P_e(γ) ∗ K2``."""
    try:
        A, B, C, D = close_loop(equivalent_plant(plant, gamma), K2)
    except SampledDataError:
        return False, math.nan
    if matrix_spectral_radius(A) >= 1.0:
        return False, math.nan
    gain, omega = discrete_hinf_norm(A, B, C, D, plant.tau)
    return gain < gamma, omega


def _bisect(test: Callable[[float], tuple[bool, float]], lo: float, hi: float,
            rtol: float) -> tuple[float, float]:
    """Smallest level with ``test`` true in ``[lo, hi]`` (test(hi) true), and its payload."""
    ok, payload = test(hi)
    while hi - lo > rtol * hi:
        mid = (lo + hi) / 2
        ok, value = test(mid)
        if ok:
            hi, payload = mid, value
        else:
            lo = mid
    return hi, payload


def lifted_norm(plant: SampledDataPlant,
                K2: K2Realization | Sequence[np.ndarray] = K2_PRINTED,
                method: str = "exact", N: int | None = None, rtol: float = 1e-9,
                intersample: float | None = None) -> NormResult:
    """Sampled-data H∞ norm of ``P_S ∗ K2`` (``u = +K2·[y; x_R]``) by one method.

    Parameters
    ----------
    plant : SampledDataPlant
        Generalized plant (the channel is in its outputs).
    K2 : K2Realization or (A_K, B_K, C_K, D_K)
        Discrete controller on ``[y; x_R]`` [V/rad, V] (:func:`k2_matrices`).
    method : {"exact", "fast"}
        Exact lifting with bisection on γ, or fast sampling with ``N`` sub-steps.
    N : int, optional
        Sub-steps for ``"fast"``.
    rtol : float
        Relative accuracy of the γ bisection (``"exact"``).
    intersample : float, optional
        ``‖D̂11‖`` if already known (lower end of the bisection).

    Returns
    -------
    NormResult
        ``gamma = inf`` if the sampled loop is unstable.
    """
    if method == "fast":
        if N is None:
            raise SampledDataError("method 'fast' needs N")
        A, B, C, D = close_loop(fast_sampling_plant(plant, N), K2)
        if matrix_spectral_radius(A) >= 1.0:
            return NormResult(math.inf, math.nan, "fast", N)
        gain, omega = discrete_hinf_norm(A, B, C, D, plant.tau)
        return NormResult(gain, omega, "fast", N)
    if method != "exact":
        raise SampledDataError(f"method must be 'exact' or 'fast', got {method!r}")
    if matrix_spectral_radius(close_loop(fast_sampling_plant(plant, 1), K2)[0]) >= 1.0:
        return NormResult(math.inf, math.nan, "exact")
    lo = intersample_norm(plant) if intersample is None else intersample
    lo = max(lo, 1e-12)
    hi = max(2.0 * lo, 1.0)
    while not _below(plant, K2, hi)[0]:
        lo, hi = hi, 2.0 * hi
        if hi > 1e12:
            raise SampledDataError("no finite gamma found below 1e12")
    gamma, omega = _bisect(lambda g: _below(plant, K2, g), lo, hi, rtol)
    return NormResult(gamma, omega, "exact")


def lifted_open_loop_norm(A: np.ndarray, B: np.ndarray, C: np.ndarray, tau: float,
                          rtol: float = 1e-10) -> NormResult:
    """Norm of the lifted LTI system ``ẋ = Ax + Bw, z = Cx`` (no sampler, no hold).

    Lifting is an isometry of L2, so this equals the continuous H∞ norm
    (:func:`continuous_hinf_norm`); computed as ``inf{γ : ‖G_d(γ)‖∞ < γ}`` with the H∞
    discretization, i.e. by the same code as :func:`lifted_norm` without a controller.

    Parameters
    ----------
    A, B, C : ndarray
        Shapes ``(n, n)`` Hurwitz, ``(n, n_w)``, ``(n_z, n)``.
    tau : float
        Lifting period [s].
    rtol : float
        Relative accuracy of the bisection.

    Returns
    -------
    NormResult
        ``omega`` is the lifted peak frequency in ``[0, π/τ]`` [rad/s].
    """
    A, B, C = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (A, B, C))
    n = A.shape[0]
    if np.max(np.linalg.eigvals(A).real) >= 0:
        raise SampledDataError("A must be Hurwitz for a finite open-loop norm")
    plant = SampledDataPlant(A=A, B1=B, B2=np.zeros((n, 0)), C1=C, D12=np.zeros((C.shape[0], 0)),
                             C2=np.zeros((0, n)), A_R=np.zeros((0, 0)), B_R=np.zeros((0, 0)),
                             C_R=np.zeros((0, 0)), tau=float(tau))

    def test(gamma: float) -> tuple[bool, float]:
        try:
            d = hinf_discretization(plant, gamma)
        except SampledDataError:
            return False, math.nan
        if matrix_spectral_radius(d.A) >= 1.0:
            return False, math.nan
        gain, omega = discrete_hinf_norm(d.A, d.B1, d.C1, np.zeros((d.C1.shape[0], n)), tau)
        return gain < gamma, omega

    lo = max(intersample_norm(plant), 1e-12)
    hi = 2.0 * lo
    while not test(hi)[0]:
        lo, hi = hi, 2.0 * hi
        if hi > 1e12:
            raise SampledDataError("no finite gamma found below 1e12")
    gamma, omega = _bisect(test, lo, hi, rtol)
    return NormResult(gamma, omega, "exact")


def _channel_norms(plant: SampledDataPlant, channel: str, K2: K2Realization,
                   Ns: tuple[int, ...]) -> ChannelNorms:
    d11 = intersample_norm(plant)
    exact = lifted_norm(plant, K2, "exact", intersample=d11)
    fast = {N: lifted_norm(plant, K2, "fast", N) for N in Ns}
    return ChannelNorms(channel=channel, exact=exact, fast=fast,
                        sample_points=lifted_norm(plant, K2, "fast", 1), intersample=d11)


def sampled_data_norm(K2: K2Realization = K2_PRINTED, Ns: tuple[int, ...] = FAST_SAMPLING_N,
                      **plant_options: object) -> SampledDataNorms:
    """Condition (4) and the full ``‖P_S ∗ K2‖∞`` by exact lifting and fast sampling.

    Parameters
    ----------
    K2 : K2Realization
        Feedback controller on ``[y; x_R]``, ``u = +K2·[y; x_R]``; default the printed one.
    Ns : tuple of int
        Fast-sampling sub-steps.
    **plant_options
        Passed to :func:`generalized_plant` (``uncertainty``, ``tau``, ``phi``, ``Q_u``,
        ``Q_P``, ``Q_R``, ``discrete_output_scale``).

    Returns
    -------
    SampledDataNorms
    """
    plants = {c: generalized_plant(c, **plant_options) for c in _CHANNELS}  # type: ignore[arg-type]
    rho = matrix_spectral_radius(close_loop(fast_sampling_plant(plants["robust"], 1), K2)[0])
    robust, full = (_channel_norms(plants[c], c, K2, tuple(Ns)) for c in _CHANNELS)
    return SampledDataNorms(robust=robust, full=full, spectral_radius=rho)


def _scaled(plant: SampledDataPlant, d: float) -> SampledDataPlant:
    """Scale ``w₁ → w₁/d`` and ``v₁ → d·v₁`` (the β channel of Γ = diag{γ_β, γ_α})."""
    S = np.diag([d] + [1.0] * (plant.B1.shape[1] - 1))
    return replace(plant, B1=plant.B1 @ np.linalg.inv(S), C1=S @ plant.C1, D12=S @ plant.D12)


def scaled_small_gain(K2: K2Realization = K2_PRINTED, log10_d_range: tuple[float, float] = (-3, 3),
                      rtol: float = 1e-6, **plant_options: object) -> tuple[NormResult, float]:
    """Minimize ``‖D (w → v) D⁻¹‖`` over ``D = diag{d, 1}`` (exact lifting).

    Γ of Section 5 is diagonal, so ``D Γ D⁻¹ = Γ`` and a value < 1 for any ``d > 0`` proves
    robust stability against time-varying ``|γ_β(t)|, |γ_α(t)| ≤ 1`` just as (4) does
    (``d = 1`` is condition (4) itself). Not in the paper.

    Parameters
    ----------
    K2 : K2Realization
        Controller.
    log10_d_range : (float, float)
        Search interval of ``log10 d``.
    rtol : float
        Accuracy of each norm (bisection).
    **plant_options
        Passed to :func:`generalized_plant`.

    Returns
    -------
    result : NormResult
        The scaled norm at the best ``d`` (exact lifting).
    d : float
        The best scaling [-].
    """
    base = generalized_plant("robust", **plant_options)  # type: ignore[arg-type]

    def cost(log_d: float) -> float:
        return lifted_norm(_scaled(base, 10.0**log_d), K2, "exact", rtol=rtol).gamma

    best = minimize_scalar(cost, bounds=log10_d_range, method="bounded",
                           options={"xatol": 1e-3})
    d = 10.0 ** float(best.x)
    return lifted_norm(_scaled(base, d), K2, "exact", rtol=rtol), d
