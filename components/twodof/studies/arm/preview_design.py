r"""Seed 001 (She, Xin & Ohyama): optimal preview feedforward for the arm robot, eqs. (2)–(37).

Everything is computed from the paper's specification; the printed numbers are module
constants (``*_PRINTED``) that the tests compare with (the errata of seed 001:
docs/studies/arm.md).

Conventions
-----------
* ``λ = z⁻¹``. **Every polynomial is an array of coefficients in ascending powers of λ**:
  ``p[k]`` multiplies ``λ^k`` (the order of :mod:`numpy.polynomial.polynomial`). A proper
  transfer function in ``z`` written with descending powers of ``z`` and padded to equal
  length has the same coefficient arrays.
* A two-sided (preview) polynomial ``Σ_{j=-q}^{k} c_j λ^j`` is stored as **taps**
  ``[c_{-q}, …, c_0, …, c_k]``, i.e. the coefficients of ``z^q, z^{q-1}, …, 1, λ, …, λ^k``;
  equivalently the λ-ascending coefficients of ``z^{-q}``·(the polynomial). Applied to a
  sequence: ``v[i] = Σ_j taps[j] r[i + q − j]``.
* Feedback sign (an erratum of seed 001, docs/studies/arm.md): ``u = +K2·[y; x_R] + v`` with
  ``x_R[i+1] = A_R x_R[i] + B_R e_R[i]``, ``e_R = r − y``. The printed ``K2`` stabilizes
  the whole α/β box only with this convention, so the local loop is
  ``G = P0/(1 − K2P P0)``, not the printed ``1 +``. ``N_G = N_P D_2K`` and
  ``D_G = D_P D_2K − N_2K N_P``, with ``D_P[0] = D_2K[0] = 1`` so ``D_G[0] = 1``.
* ``W_u = D_G/D_P`` (Section 5), so ``G_{u_W r} = D_G D_2K K1``: ``N_u = 1``,
  ``D_u = D_G D_2K``, ``M = D_2K`` (its root ``−1/0.7548`` is outside the unit circle and
  common to ``N_G`` and ``D_u``), ``N = N_P = λ b``, ``D = D_G``.
* Eq. (30) as printed gives the wrong sign: with ``ē = ē* − Θk`` and
  ``Δū = Δū* + Ξk`` (eqs. 22–27) the minimizer of eq. (26) is ``F1⁻¹F2`` with
  ``F2 = [Θᵀ −ρΞᵀ][E*; +ρΔU*]``. :func:`design_preview` uses this and is checked against a
  direct least-squares solve and against time-domain sequences.
* Terms of ``e`` at times ``0 … m − q − 1`` (only when ``q < m``) do not depend on
  ``K̃1`` and are left out of ``J`` exactly as eq. (22) does; for the paper's reference they
  are ``r[0] = 0``.

Findings (reproduced here, the tests pin them)
----------------------------------------------
* The printed 4-decimal φ_R of eq. (37) has a pair of roots at λ ≈ 1 ± 9·10⁻⁷ (a double root
  at DC) and a pair at angle 0.0583 rad, instead of the pairs at ω₁τ = 0.0261 and
  ω₂τ = 0.0521 rad: it does not annihilate the reference (residual up to 3.3·10⁻⁶ rad against
  ≈ 2·10⁻¹³ at full precision).
  :func:`internal_model` builds it at full precision.
* The printed G is the ``1 −`` loop of eq. (36) with the plant gain multiplied by ≈ 0.907
  (or β ≈ 47.2 at α = 6.25); the printed K1 interpolates ``N_G K1 = 1`` at the reference
  frequencies for a plant ≈ 0.925 × eq. (36), i.e. ``N_G K1 = 0.981`` with the printed G and
  1.081 with eq. (36). The printed J values are reproduced by neither.
* The reference starts both sines at t = 0; the preview step of K1 (301·r[1]) asks for
  ≈ 23 V at the first sample.

Module layout for seed 001
--------------------------
This module is the design chain (internal model, local loop, Theorem 2, the feedforward
filters). The analysis of the resulting loop is :mod:`twodof.studies.arm.preview_analysis`
(closed-loop matrix and spectral radius over the α/β box, the linear sampled-data loop
simulation), the sampled-data H∞ analysis
:mod:`twodof.studies.arm.sampled_data` and the synthesis of K2
:mod:`twodof.studies.arm.k2_synthesis`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from twodof.models.linear import zoh_discretize

__all__ = [
    "ALPHA_BOX",
    "ALPHA_NOMINAL",
    "BETA_BOX",
    "BETA_NOMINAL",
    "G_PRINTED",
    "HEAVIEST",
    "J_MIN_PRINTED",
    "J_M_PRINTED",
    "K1_PRINTED",
    "K2P_PRINTED",
    "K2_PRINTED",
    "OMEGAS",
    "PHI_PRINTED",
    "REFERENCE_PERIOD",
    "TAU",
    "Feedforward",
    "K2Realization",
    "PreviewDesign",
    "annihilation_residual",
    "compose_feedforward",
    "controller_polynomials",
    "deadbeat_controller",
    "design_from_plant",
    "design_from_printed_G",
    "design_preview",
    "equivalent_plant_gain",
    "feedforward_filter",
    "initial_function",
    "internal_model",
    "internal_model_realization",
    "local_loop",
    "performance_index",
    "plant_matrices",
    "printed_feedforward_filter",
    "printed_local_loop",
    "reference",
    "reference_gain",
    "reference_samples",
    "transient_sequences",
    "zoh_plant",
]

_P = np.polynomial.polynomial

#: Sampling period τ [s] (Section 5).
TAU = 0.01
#: Nominal plant of Section 5 as printed: α [1/s], β [1/s²]. The midpoint of the box is
#: (6.25, 52.05); the paper rounds β̄ to 52.1 and K2 was designed for its nominal plant, so
#: 52.1 is used (β̄ = 52.05 instead changes J_M by 0.3 % and J_min(4, 4) by 1.1 %, far
#: below the paper's inconsistencies; the J claims of twodof.studies.arm.claims allow for it).
ALPHA_NOMINAL, BETA_NOMINAL = 6.25, 52.1
#: Parameter box [α_m, α_M] [1/s] and [β_m, β_M] [1/s²].
ALPHA_BOX = (4.17, 8.33)
BETA_BOX = (34.7, 69.4)
#: Heaviest inertial load (α_m, β_m).
HEAVIEST = (4.17, 34.7)
#: Period [s] of the fundamental of r(t) = sin(2πt/2.41) + sin(4πt/2.41).
REFERENCE_PERIOD = 2.41
#: Angular frequencies [rad/s] of the two sines of the reference.
OMEGAS = (2 * math.pi / REFERENCE_PERIOD, 4 * math.pi / REFERENCE_PERIOD)
#: Eq. (37), λ-ascending.
PHI_PRINTED = np.array([1.0, -3.9966, 5.9932, -3.9966, 1.0])


@dataclass(frozen=True, eq=False)
class K2Realization:
    """A one-state discrete controller ``x⁺ = A x + B w``, ``u = C x + D w``.

    Attributes
    ----------
    A, C : float
        State and output coefficients.
    B, D : ndarray, shape (n_w,)
        Input rows; for the full ``K2`` the input is ``w = [y; x_R]`` (``n_w = 1 + L``,
        ``y`` in rad, ``u`` in V), for ``K2P`` it is ``w = y``.
    """

    A: float
    B: np.ndarray
    C: float
    D: np.ndarray


#: The printed K2 of Section 5 acting on [y; x_R].
K2_PRINTED = K2Realization(A=-0.7548, B=np.array([9.065, 0.3251, -1.064, 1.171, -0.4335]),
                           C=81.48, D=np.array([-613.5, -84.33, 275.7, -302.8, 112.0]))
#: The printed K2P (the y-column of K2).
K2P_PRINTED = K2Realization(A=-0.7548, B=np.array([9.065]), C=81.48, D=np.array([-613.5]))
#: Printed G(λ) = 0.01λ(2.009λ² + 4.713λ + 2.717)/(λ³ + 2.730λ² + 2.806λ + 11.74),
#: (numerator, denominator) λ-ascending exactly as printed (not normalized).
G_PRINTED = (0.01 * np.array([0.0, 2.717, 4.713, 2.009]), np.array([11.74, 2.806, 2.730, 1.0]))
#: Printed minimum-settling-time index J_M (ρ = 1).
J_M_PRINTED = 3929.0
#: Printed J_min per (p, q).
J_MIN_PRINTED = {(4, 0): 949.5, (4, 4): 7.201}


class Feedforward(NamedTuple):
    """A preview filter ``F = (Σ taps λ^{j−q})/den``.

    Attributes
    ----------
    taps : ndarray, shape (q + k + 1,)
        Coefficients of ``z^q, …, 1, λ, …, λ^k`` [V/rad for the FMU injection].
    den : ndarray, shape (n_den + 1,)
        Denominator, λ-ascending, monic: ``den[0] = 1``.
    q : int
        Preview steps.
    """

    taps: np.ndarray
    den: np.ndarray
    q: int


#: Printed K1 = N_K1/(1 + 0.7548λ), p = q = 4: taps z⁴ … λ⁸.
K1_PRINTED = Feedforward(
    taps=np.array([12.82, -15.57, -4.591, 301.0, -27.68, -64.54, -4.726, 18.18, 1.468,
                   -6.142, -1.791, 12.03, -6.343]),
    den=np.array([1.0, 0.7548]), q=4)


# --------------------------------------------------------------------------- reference


def reference(t: np.ndarray | float) -> np.ndarray:
    """Evaluate the reference of Section 5, ``r(t) = sin(2πt/2.41) + sin(4πt/2.41)``.

    Parameters
    ----------
    t : array_like
        Time [s].

    Returns
    -------
    ndarray
        ``r(t)`` [rad], same shape as ``t``.
    """
    t = np.asarray(t, dtype=float)
    return np.sin(OMEGAS[0] * t) + np.sin(OMEGAS[1] * t)


def reference_samples(n: int, tau: float = TAU) -> np.ndarray:
    """Sample the reference at ``t = iτ``, ``i = 0 … n−1``.

    Parameters
    ----------
    n : int
        Number of samples.
    tau : float
        Sampling period [s].

    Returns
    -------
    ndarray, shape (n,)
        ``r[i]`` [rad]; ``r[0] = 0`` (both sines start at t = 0).
    """
    return reference(tau * np.arange(n))


def internal_model(omegas: tuple[float, ...] | list[float] | np.ndarray,
                   tau: float = TAU) -> np.ndarray:
    """Return φ_R(λ) whose roots are ``e^{±jωτ}`` for each ω, at full precision (eq. 2).

    Parameters
    ----------
    omegas : sequence of float
        Angular frequencies [rad/s], each ``0 ≤ ωτ ≤ π``. ``ω = 0`` contributes ``1 − λ`` and
        ``ωτ = π`` contributes ``1 + λ``; any other ω the pair ``1 − 2cos(ωτ)λ + λ²``.
    tau : float
        Sampling period [s].

    Returns
    -------
    ndarray, shape (L + 1,)
        ``[1, φ1, …, φL]``, λ-ascending.
    """
    phi = np.array([1.0])
    for w in omegas:
        wt = float(w) * tau
        if not 0.0 <= wt <= math.pi:
            raise ValueError(f"need 0 <= omega*tau <= pi, got {wt}")
        if wt == 0.0:
            factor = np.array([1.0, -1.0])
        elif wt == math.pi:
            factor = np.array([1.0, 1.0])
        else:
            factor = np.array([1.0, -2.0 * math.cos(wt), 1.0])
        phi = _P.polymul(phi, factor)
    return phi


def internal_model_realization(phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return ``A_R`` and ``B_R`` of eq. (3), the internal model in companion form.

    Parameters
    ----------
    phi : ndarray, shape (L + 1,)
        ``[1, φ1, …, φL]``, λ-ascending (:func:`internal_model`), ``L ≥ 1``.

    Returns
    -------
    A_R : ndarray, shape (L, L)
        Shift rows above, ``[−φ_L, …, −φ_1]`` in the last row.
    B_R : ndarray, shape (L,)
        ``[0, …, 0, 1]``.

    Raises
    ------
    ValueError
        ``phi`` is not ``[1, φ1, …, φL]`` with ``L ≥ 1``.
    """
    phi = np.asarray(phi, dtype=float)
    if phi.ndim != 1 or len(phi) < 2 or phi[0] != 1.0:
        raise ValueError("phi must be [1, φ1, …, φL] with L >= 1")
    L = len(phi) - 1
    A_R = np.zeros((L, L))
    A_R[:-1, 1:] = np.eye(L - 1)
    A_R[-1, :] = -phi[:0:-1]
    B_R = np.zeros(L)
    B_R[-1] = 1.0
    return A_R, B_R


def annihilation_residual(phi: np.ndarray, r_samples: np.ndarray) -> np.ndarray:
    """Return ``Σ_j φ_j r[i−j]`` for ``i = L … len(r)−1`` (zero if 1/φ_R generates r).

    Parameters
    ----------
    phi : ndarray, shape (L + 1,)
        φ_R, λ-ascending.
    r_samples : ndarray, shape (n,)
        Reference samples ``r[0], r[1], …`` [rad].

    Returns
    -------
    ndarray, shape (n − L,)
        Residual [rad].
    """
    phi = np.asarray(phi, dtype=float)
    r = np.asarray(r_samples, dtype=float)
    return np.convolve(r, phi, mode="valid")  # entry i-L: sum_j phi_j r[i - j]


def initial_function(r_samples: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Return the initial function r̄ = φ_R·r truncated to L terms (eq. 2).

    Parameters
    ----------
    r_samples : ndarray, shape (≥ L,)
        ``r[0], r[1], …`` [rad].
    phi : ndarray, shape (L + 1,)
        φ_R, λ-ascending.

    Returns
    -------
    ndarray, shape (L,)
        ``r̄_0 … r̄_{L−1}`` [rad], λ-ascending.
    """
    phi = np.asarray(phi, dtype=float)
    L = len(phi) - 1
    r = np.asarray(r_samples, dtype=float)
    if len(r) < L:
        raise ValueError(f"need at least L = {L} samples, got {len(r)}")
    return np.convolve(phi, r[:L])[:L]


# --------------------------------------------------------------------------- loop


def plant_matrices(alpha: float, beta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return the continuous model of eq. (36), ``ẋ = A x + B u``, ``y = C x``.

    Parameters
    ----------
    alpha : float
        α [1/s].
    beta : float
        β [1/s²] (``u`` in V, ``y`` in rad).

    Returns
    -------
    A : ndarray, shape (2, 2)
        ``[[0, 1], [−β, −α]]`` for the state ``[θ, θ']``.
    B : ndarray, shape (2, 1)
        ``[0, β]ᵀ``.
    C : ndarray, shape (1, 2)
        ``[1, 0]``.
    """
    A = np.array([[0.0, 1.0], [-beta, -alpha]])
    B = np.array([[0.0], [beta]])
    C = np.array([[1.0, 0.0]])
    return A, B, C


def zoh_plant(alpha: float = ALPHA_NOMINAL, beta: float = BETA_NOMINAL,
              tau: float = TAU) -> tuple[np.ndarray, np.ndarray]:
    """Return ``N_P, D_P`` of the exact ZOH discretization of eq. (36).

    Parameters
    ----------
    alpha : float
        α [1/s].
    beta : float
        β [1/s²] (``u`` in V, ``y`` in rad).
    tau : float
        Sampling period [s].

    Returns
    -------
    N_P : ndarray, shape (3,)
        ``[0, n1, n0]`` [rad/V], λ-ascending (``N_P[0] = 0``: strictly proper).
    D_P : ndarray, shape (3,)
        ``[1, a1, a0]``, λ-ascending, ``D_P[0] = 1``.
    """
    A, B, C = plant_matrices(alpha, beta)
    Ad, Bd = zoh_discretize(A, B, tau)
    # scipy.signal.ss2tf's formula for one input and D = 0, written out (importing
    # scipy.signal costs ~0.6 s at start-up): den = poly(A), num = poly(A - B C) - den
    den = np.poly(Ad)
    num = np.poly(Ad - np.dot(Bd, np.atleast_2d(C))) + (-1.0) * den
    num[0] = 0.0  # D = 0 exactly
    return num / den[0], np.asarray(den, dtype=float) / den[0]


def controller_polynomials(K: K2Realization, column: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Return ``N_2K, D_2K`` of one input column of a one-state controller.

    ``K(z) = C B/(z − A) + D`` → ``N = [D, C B − D A]``, ``D_2K = [1, −A]`` (λ-ascending).

    Parameters
    ----------
    K : K2Realization
        Controller; ``column = 0`` is the y-column (``K2P``).
    column : int
        Input column.

    Returns
    -------
    N_2K : ndarray, shape (2,)
        Numerator [V/rad].
    D_2K : ndarray, shape (2,)
        Denominator, ``D_2K[0] = 1``.
    """
    b = float(K.B[column])
    d = float(K.D[column])
    return np.array([d, K.C * b - d * K.A]), np.array([1.0, -K.A])


def local_loop(K2P: K2Realization | tuple[np.ndarray, np.ndarray], N_P: np.ndarray,
               D_P: np.ndarray, sign: int = +1) -> tuple[np.ndarray, np.ndarray]:
    """Return ``N_G, D_G`` of the plant with the local feedback ``u = sign·K2P y + v``.

    ``G = P0/(1 − sign·K2P P0)``: ``N_G = N_P D_2K``, ``D_G = D_P D_2K − sign·N_2K N_P``.
    ``sign = +1`` is the convention under which the printed K2 is stabilizing
    (docs/studies/arm.md);
    ``sign = −1`` is the printed ``G = P0/(1 + K2P P0)`` (unstable local loop).

    Parameters
    ----------
    K2P : K2Realization or (N_2K, D_2K)
        Local controller (its y-column is used) or its polynomials, λ-ascending.
    N_P, D_P : ndarray
        Plant polynomials, λ-ascending.
    sign : {+1, −1}
        Feedback sign.

    Returns
    -------
    N_G, D_G : ndarray
        λ-ascending; ``D_G[0] = 1`` when ``D_P[0] = D_2K[0] = 1`` and ``N_P[0] = 0``.
    """
    if sign not in (1, -1):
        raise ValueError(f"sign must be +1 or -1, got {sign}")
    N2K, D2K = controller_polynomials(K2P) if isinstance(K2P, K2Realization) else K2P
    N_G = _P.polymul(N_P, D2K)
    D_G = _P.polysub(_P.polymul(D_P, D2K), sign * _P.polymul(N2K, N_P))
    return N_G, D_G


def printed_local_loop() -> tuple[np.ndarray, np.ndarray]:
    """Return the printed G normalized to ``D_G[0] = 1`` (numerator divided by 11.74 too).

    Returns
    -------
    N_G, D_G : ndarray, shape (4,)
        λ-ascending.
    """
    num, den = G_PRINTED
    return num / den[0], den / den[0]


def equivalent_plant_gain(N_G: np.ndarray, D_G: np.ndarray,
                          K2P: K2Realization = K2P_PRINTED, alpha: float = ALPHA_NOMINAL,
                          beta: float = BETA_NOMINAL, tau: float = TAU) -> float:
    """Return the gain k for which ``k·P0`` with the local loop best reproduces a given G.

    Least squares on the coefficients of ``D_G(G_k) N_G − N_G(G_k) D_G`` (linear in k).

    Parameters
    ----------
    N_G, D_G : ndarray
        Target loop, λ-ascending (any normalization).
    K2P : K2Realization
        Local controller (``sign = +1``).
    alpha, beta, tau : float
        Plant of eq. (36) [1/s], [1/s²], [s].

    Returns
    -------
    float
        k [-].
    """
    N_P, D_P = zoh_plant(alpha, beta, tau)
    N2K, D2K = controller_polynomials(K2P)
    # G_k = k N_P D2K / (D_P D2K - k N2K N_P); residual N_Gk D_G - D_Gk N_G = k a - b
    a = _P.polymul(_P.polymul(N_P, D2K), D_G) + _P.polymul(_P.polymul(N2K, N_P), N_G)
    b = _P.polymul(_P.polymul(D_P, D2K), N_G)
    n = max(len(a), len(b))
    a, b = np.pad(a, (0, n - len(a))), np.pad(b, (0, n - len(b)))
    return float(a @ b / (a @ a))


def _eval_taps(taps: np.ndarray, q: int, lam: complex) -> complex:
    return complex(lam ** (-q) * _P.polyval(lam, taps))


def reference_gain(N_G: np.ndarray, K1: Feedforward, omegas: tuple[float, ...] = OMEGAS,
                   tau: float = TAU) -> np.ndarray:
    """Return ``N_G K1`` at ``λ = e^{−jωτ}`` (1 when K1 interpolates the deadbeat condition).

    Parameters
    ----------
    N_G : ndarray
        λ-ascending.
    K1 : Feedforward
        Feedforward controller.
    omegas : sequence of float
        Frequencies [rad/s].
    tau : float
        Sampling period [s].

    Returns
    -------
    ndarray of complex, shape (len(omegas),)
    """
    out = []
    for w in omegas:
        lam = np.exp(-1j * w * tau)
        out.append(_P.polyval(lam, N_G) * _eval_taps(K1.taps, K1.q, lam)
                   / _P.polyval(lam, K1.den))
    return np.array(out)


# --------------------------------------------------------------------------- design


def _conv_matrix(c: np.ndarray, ncols: int) -> np.ndarray:
    """Toeplitz T with ``T @ x = c * x`` (full convolution), shape (len(c) + ncols − 1, ncols)."""
    c = np.asarray(c, dtype=float)
    T = np.zeros((len(c) + ncols - 1, ncols))
    for j in range(ncols):
        T[j:j + len(c), j] = c
    return T


def _pad(c: np.ndarray, n: int) -> np.ndarray:
    c = np.asarray(c, dtype=float)
    if len(c) > n:
        if np.any(np.abs(c[n:]) > 1e-12 * max(1.0, np.max(np.abs(c)))):
            raise ValueError("coefficients beyond the expected degree")
        return c[:n].copy()
    return np.pad(c, (0, n - len(c)))


def _from_roots(roots: list[complex]) -> np.ndarray:
    """Real polynomial ``Π (1 − λ/ρ)`` (``[0] = 1``) for a conjugate-closed list of roots."""
    p = np.array([1.0 + 0j])
    for rt in roots:
        p = _P.polymul(p, np.array([1.0, -1.0 / rt]))
    return np.real_if_close(p, tol=1e6).real


def _common_unstable_part(a: np.ndarray, b: np.ndarray, root_tol: float) -> np.ndarray:
    """``gcd`` of the parts of a and b with roots outside the closed unit circle.

    Roots are matched within ``root_tol·max(1, |root|)``; the matched roots of ``b`` are used.
    Returned monic at λ⁰ (``[0] = 1``).
    """
    ra = [r for r in _P.polyroots(np.trim_zeros(a, "b")) if abs(r) > 1.0]
    rb = [r for r in _P.polyroots(np.trim_zeros(b, "b")) if abs(r) > 1.0]
    common = []
    for r in rb:
        k = next((i for i, s in enumerate(ra) if abs(s - r) <= root_tol * max(1.0, abs(r))),
                 None)
        if k is not None:
            common.append(r)
            ra.pop(k)
    return _from_roots(common)


def _divide(num: np.ndarray, den: np.ndarray) -> tuple[np.ndarray, float]:
    """Quotient of num/den and the relative size of the discarded remainder."""
    quo, rem = _P.polydiv(num, den)
    scale = max(np.max(np.abs(num)), 1e-300)
    return quo, float(np.max(np.abs(rem)) / scale) if len(rem) else 0.0


def deadbeat_controller(N: np.ndarray, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimum settling-time deadbeat ``K̄1* = (1 − φ_R f*)/N`` of eqs. (15)–(19).

    ``N = λ^m b`` with b having simple roots; ``f*`` (degree m + l − 1) is the first m
    coefficients of the power series of 1/φ_R (eqs. 17–18) followed by the Vandermonde
    interpolation of eq. (19) at the roots of b.

    Parameters
    ----------
    N : ndarray
        λ-ascending.
    phi : ndarray, shape (L + 1,)
        φ_R, λ-ascending, ``phi[0] = 1``.

    Returns
    -------
    f_star : ndarray, shape (m + l,)
        λ-ascending.
    K1bar_star : ndarray, shape (L,)
        λ-ascending.

    Raises
    ------
    ValueError
        If b has repeated roots or ``1 − φ_R f*`` is not divisible by N (φ_R and N share a
        root).
    """
    N = np.asarray(N, dtype=float)
    phi = np.asarray(phi, dtype=float)
    L = len(phi) - 1
    tiny = 1e-14 * np.max(np.abs(N))
    m = int(np.argmax(np.abs(N) > tiny))
    b = np.trim_zeros(N[m:], "b")
    deg_b = len(b) - 1
    # eq. (17)/(18): lower-triangular Toeplitz of φ_R (banded when L <= m − 1)
    T = _conv_matrix(phi, m)[:m, :m] if m else np.zeros((0, 0))
    e1 = np.zeros(m)
    if m:
        e1[0] = 1.0
    f_head = np.linalg.solve(T, e1) if m else np.zeros(0)
    f = np.zeros(m + deg_b, dtype=complex)
    f[:m] = f_head
    if deg_b:
        lam = _P.polyroots(b)
        gaps = np.abs(lam[:, None] - lam[None, :]) + np.eye(deg_b) * 1e300
        if np.min(gaps) < 1e-9:
            raise ValueError("b(λ) has a repeated root; eq. (19) assumes simple roots")
        g = 1.0 / (lam ** m * _P.polyval(lam, phi))
        g = g - sum(f_head[i] * lam ** (i - m) for i in range(m))
        V = np.vander(lam, deg_b, increasing=True)
        f[m:] = np.linalg.solve(V, g)
    f = np.real_if_close(f, tol=1e6).real
    one_minus = _P.polysub(np.array([1.0]), _P.polymul(phi, f))
    K1bar, rel = _divide(one_minus, N)
    if rel > 1e-8:
        raise ValueError(f"1 − φ_R f* is not divisible by N (relative remainder {rel:.3g})")
    return f, _pad(K1bar, L)


@dataclass(frozen=True, eq=False)
class PreviewDesign:
    """The feedforward design of Section 4 (all polynomials λ-ascending).

    Attributes
    ----------
    phi : ndarray, shape (L + 1,)
        Internal model φ_R.
    r_bar : ndarray, shape (L,)
        Initial function r̄ [rad].
    N_G, D_G : ndarray
        Local loop ``G = N_G/D_G`` [rad/V].
    D_2K : ndarray, shape (2,)
        Denominator of K2P.
    N_u, D_u : ndarray
        ``G_{u_W r} = (D_u/N_u) K1`` with ``W_u = D_G/D_P``: ``N_u = 1``, ``D_u = D_G D_2K``.
    M : ndarray
        gcd of ``N_G⁻`` and ``D_u⁻`` (roots outside the unit circle), ``M[0] = 1``.
    N, D : ndarray
        Eq. (13): ``N = N_G N_u/M = λ^m b``, ``D = D_u/M``.
    m, deg_b, n : int
        Eq. (14): multiplicity m of the zero at λ = 0, degree l of b, degree n of D.
    b : ndarray, shape (deg_b + 1,)
        Eq. (14).
    N_remainder : float
        Relative remainder discarded in ``N_G N_u/M`` (≈ 0 for the computed loop; the printed
        G carries a 4·10⁻⁴ inconsistency).
    f_star : ndarray, shape (m + l,)
        Eq. (16).
    K1bar_star : ndarray, shape (L,)
        Eq. (15).
    p, q : int
        Settling-time parameter and preview steps (eq. 21).
    rho : float
        Weight ρ of eq. (26).
    k_tilde : ndarray, shape (p + q + 1,)
        ``[k̃_q, …, k̃_0, …, k̃_{−p}]`` (eq. 28) = λ-ascending coefficients of ``K̂1``.
    K1bar : ndarray, shape (p + q + L + 1,)
        Taps (``z^q … λ^k``) of ``K̄1 = K̄1* + φ_R K̃1``.
    K1 : Feedforward
        ``K1 = (N_u/M) K̄1``: taps ``z^q … λ^k``, denominator ``M``.
    Theta, Xi : ndarray, shapes (L_θ, p + q + 1), (L_ξ, p + q + 1)
        Eqs. (31)–(32).
    E_star, dU_star : ndarray, shapes (L_θ,), (L_ξ,)
        Eqs. (33)–(34) [rad], [weighted V].
    F1, F2 : ndarray
        Eqs. (29)–(30), F2 with ``+ρΔU*``.
    J_M, J_min : float
        Eq. (35).
    """

    phi: np.ndarray
    r_bar: np.ndarray
    N_G: np.ndarray
    D_G: np.ndarray
    D_2K: np.ndarray
    N_u: np.ndarray
    D_u: np.ndarray
    M: np.ndarray
    N: np.ndarray
    D: np.ndarray
    m: int
    deg_b: int
    n: int
    b: np.ndarray
    N_remainder: float
    f_star: np.ndarray
    K1bar_star: np.ndarray
    p: int
    q: int
    rho: float
    k_tilde: np.ndarray
    K1bar: np.ndarray
    K1: Feedforward
    Theta: np.ndarray = field(repr=False)
    Xi: np.ndarray = field(repr=False)
    E_star: np.ndarray = field(repr=False)
    dU_star: np.ndarray = field(repr=False)
    F1: np.ndarray = field(repr=False)
    F2: np.ndarray = field(repr=False)
    J_M: float
    J_min: float

    @property
    def L(self) -> int:
        """Order of the internal model."""
        return len(self.phi) - 1


def design_preview(N_G: np.ndarray, D_G: np.ndarray, D_2K: np.ndarray, phi: np.ndarray,
                   r_bar: np.ndarray, p: int, q: int, rho: float = 1.0,
                   root_tol: float = 1e-6) -> PreviewDesign:
    """Compute the optimal preview feedforward K1 of Theorem 2 (eqs. 10–35).

    Parameters
    ----------
    N_G, D_G : ndarray
        Local loop ``G = N_G/D_G`` with ``N_G = N_P D_2K`` (the normalization eq. 9 assumes).
    D_2K : ndarray
        Denominator of K2P.
    phi : ndarray, shape (L + 1,)
        Internal model φ_R.
    r_bar : ndarray, shape (L,)
        Initial function [rad].
    p, q : int
        ``p ≥ 0``, ``q ≥ 0`` (eq. 21).
    rho : float
        Control weight ρ.
    root_tol : float
        Relative tolerance for the common roots that form M (use ≈ 1e-2 for the printed,
        rounded G).

    Returns
    -------
    PreviewDesign
    """
    if p < 0 or q < 0:
        raise ValueError(f"p and q must be >= 0, got {p}, {q}")
    N_G = np.asarray(N_G, dtype=float)
    D_G = np.asarray(D_G, dtype=float)
    D_2K = np.asarray(D_2K, dtype=float)
    phi = np.asarray(phi, dtype=float)
    r_bar = np.asarray(r_bar, dtype=float)
    L = len(phi) - 1
    # eq. (10) with W_u = D_G/D_P: D_u/N_u = D_G D_2K
    N_u = np.array([1.0])
    D_u = _P.polymul(D_G, D_2K)
    M = _common_unstable_part(N_G, D_u, root_tol)
    # eq. (13): N = λ^m b with the λ^m factor kept exact
    m = int(np.argmax(np.abs(N_G) > 1e-14 * np.max(np.abs(N_G))))
    b, rem_N = _divide(_P.polymul(N_G[m:], N_u), M)
    b = np.trim_zeros(b, "b")
    N = np.concatenate([np.zeros(m), b])
    D, _ = _divide(D_u, M)
    D = np.trim_zeros(D, "b")
    deg_b, n = len(b) - 1, len(D) - 1
    f_star, K1bar_star = deadbeat_controller(N, phi)
    nK = p + q
    L_theta, L_xi = L + deg_b + nK, L + n + nK
    # eq. (22), (27): e* = λ^{q−m} f* r̄ (the first m − q terms are dropped when q < m)
    fr = _P.polymul(f_star, r_bar)
    E_star = np.concatenate([np.zeros(q - m), fr]) if q >= m else fr[m - q:]
    E_star = _pad(E_star, L_theta)
    # eq. (24): D r̄ K̄1*/φ_R = β/φ_R + α
    alpha_, _beta = _P.polydiv(_P.polymul(_P.polymul(D, r_bar), K1bar_star), phi)
    dU_star = _pad(np.concatenate([np.zeros(q), alpha_]), L_xi)
    theta = _pad(_P.polymul(b, r_bar), L + deg_b)
    xi = _pad(_P.polymul(D, r_bar), L + n)
    Theta = _conv_matrix(theta, nK + 1)
    Xi = _conv_matrix(xi, nK + 1)
    F1 = Theta.T @ Theta + rho ** 2 * Xi.T @ Xi
    F2 = Theta.T @ E_star - rho ** 2 * Xi.T @ dU_star  # = [Θᵀ −ρΞᵀ][E*; +ρΔU*]
    k_tilde = np.linalg.solve(F1, F2)
    J_M = float(E_star @ E_star + rho ** 2 * dU_star @ dU_star)
    J_min = float(J_M - F2 @ k_tilde)
    # K̄1 = K̄1* + φ_R z^q K̂1: taps z^q … λ^{max(L−1, L+p)}
    K1bar = _P.polyadd(np.concatenate([np.zeros(q), K1bar_star]), _P.polymul(phi, k_tilde))
    K1bar = _pad(K1bar, q + L + p + 1)
    K1 = Feedforward(taps=_P.polymul(N_u, K1bar) / M[0], den=M / M[0], q=q)
    return PreviewDesign(
        phi=phi, r_bar=r_bar, N_G=N_G, D_G=D_G, D_2K=D_2K, N_u=N_u, D_u=D_u, M=M, N=N, D=D,
        m=m, deg_b=deg_b, n=n, b=b, N_remainder=rem_N, f_star=f_star, K1bar_star=K1bar_star, p=p,
        q=q, rho=float(rho), k_tilde=k_tilde, K1bar=K1bar, K1=K1, Theta=Theta, Xi=Xi,
        E_star=E_star, dU_star=dU_star, F1=F1, F2=F2, J_M=J_M, J_min=J_min)


def design_from_plant(p: int = 4, q: int = 4, rho: float = 1.0, alpha: float = ALPHA_NOMINAL,
                      beta: float = BETA_NOMINAL, tau: float = TAU,
                      K2: K2Realization = K2_PRINTED,
                      phi: np.ndarray | None = None) -> PreviewDesign:
    """Run the whole chain from eq. (36): ZOH plant, local loop (``1 −``), Theorem 2.

    Parameters
    ----------
    p, q : int
        Eq. (21).
    rho : float
        ρ of eq. (26).
    alpha, beta, tau : float
        Plant [1/s], [1/s²] and sampling period [s].
    K2 : K2Realization
        Feedback controller; its y-column is K2P.
    phi : ndarray, optional
        Internal model; default :func:`internal_model` (OMEGAS, tau) at full precision.

    Returns
    -------
    PreviewDesign
    """
    phi = internal_model(OMEGAS, tau) if phi is None else np.asarray(phi, dtype=float)
    N_P, D_P = zoh_plant(alpha, beta, tau)
    N2K, D2K = controller_polynomials(K2)
    N_G, D_G = local_loop((N2K, D2K), N_P, D_P, sign=+1)
    r_bar = initial_function(reference_samples(len(phi), tau), phi)
    return design_preview(N_G, D_G, D2K, phi, r_bar, p, q, rho)


def design_from_printed_G(p: int = 4, q: int = 4, rho: float = 1.0,
                          phi: np.ndarray | None = None) -> PreviewDesign:
    """Run Theorem 2 on the printed G (normalized ``D_G[0] = 1``) and the printed K2P.

    The printed numerator's root near ``−1/0.7548`` (−1.3264 against −1.3249) is taken as
    the common factor M = D_2K; ``N_remainder`` reports what the rounding leaves.

    Parameters
    ----------
    p, q : int
        Eq. (21).
    rho : float
        ρ of eq. (26).
    phi : ndarray, optional
        Internal model; default full precision.

    Returns
    -------
    PreviewDesign
    """
    phi = internal_model(OMEGAS, TAU) if phi is None else np.asarray(phi, dtype=float)
    N_G, D_G = printed_local_loop()
    _, D2K = controller_polynomials(K2P_PRINTED)
    r_bar = initial_function(reference_samples(len(phi)), phi)
    return design_preview(N_G, D_G, D2K, phi, r_bar, p, q, rho, root_tol=1e-2)


def performance_index(design: PreviewDesign, k_tilde: np.ndarray | None = None) -> float:
    """Evaluate J of eq. (26) from ``ē = E* − Θk`` and ``Δū = ΔU* + Ξk``.

    Parameters
    ----------
    design : PreviewDesign
    k_tilde : ndarray, shape (p + q + 1,), optional
        ``[k̃_q … k̃_{−p}]``; default the optimum.

    Returns
    -------
    float
        J [rad² + ρ²·(weighted V)²].
    """
    k = design.k_tilde if k_tilde is None else np.asarray(k_tilde, dtype=float)
    e = design.E_star - design.Theta @ k
    du = design.dU_star + design.Xi @ k
    return float(e @ e + design.rho ** 2 * du @ du)


def transient_sequences(design: PreviewDesign, r_samples: np.ndarray,
                        k_tilde: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Time-domain ``e = (1 − N K̄1) r`` and ``Δu_W = D K̄1 r − β/φ_R`` of the design loop.

    Independent of the polynomial bookkeeping of :func:`design_preview`: the sequences are
    convolutions of the samples, so J can be checked by summing squares.

    Parameters
    ----------
    design : PreviewDesign
    r_samples : ndarray, shape (n,)
        ``r[0] …`` [rad] (r = 0 before t = 0); n must exceed the deadbeat horizon + q.
    k_tilde : ndarray, optional
        Free parameter; default the optimum.

    Returns
    -------
    e : ndarray, shape (n,)
        ``e[t]`` for ``t = −q … n−1−q`` [rad] (index j ↔ time j − q).
    du_W : ndarray, shape (n,)
        ``Δu_W[t]`` for the same times [weighted V].
    """
    d = design
    q = d.q
    k = d.k_tilde if k_tilde is None else np.asarray(k_tilde, dtype=float)
    K1bar = _P.polyadd(np.concatenate([np.zeros(q), d.K1bar_star]), _P.polymul(d.phi, k))
    r = np.asarray(r_samples, dtype=float)
    n = len(r)
    # x = z^q Σ c_j λ^j r  →  x[t] = Σ_j c_j r[t + q − j] = convolve(r, c)[t + q]
    y = np.convolve(r, _P.polymul(d.N, K1bar))[:n]
    e = np.concatenate([np.zeros(q), r])[:n] - y
    h = _P.polymul(d.D, K1bar)
    u_W = np.convolve(r, h)[:n]
    # periodic part β/φ_R of eq. (24) (t ≥ 0): the FIR h applied to the reference continued
    # backwards by φ_R r = 0 (a short, well-conditioned recursion, unlike summing β/φ_R)
    n_h = len(h)
    r_back = _extend_backwards(r, d.phi, n_h)  # times −n_h … n−1
    steady = np.convolve(r_back, h)[n_h + q:n_h + n]  # times 0 … n−1−q
    return e, u_W - np.concatenate([np.zeros(q), steady])


def _extend_backwards(r: np.ndarray, phi: np.ndarray, k: int) -> np.ndarray:
    """Prepend k samples to r continuing ``Σ_j φ_j r[i−j] = 0`` to negative times."""
    L = len(phi) - 1
    out = list(np.asarray(r, dtype=float)[::-1])  # reversed: out[-1] is the earliest sample
    for _ in range(k):
        latest = out[-L:][::-1]  # r[i−L+1] … r[i] for the current earliest i − L + 1
        # φ_L r[i−L] = −Σ_{j<L} φ_j r[i−j] with r[i] = latest[-1] … r[i−L+1] = latest[0]
        out.append(-float(np.dot(phi[:L], latest[::-1])) / phi[L])
    return np.array(out[::-1])


# --------------------------------------------------------------------------- feedforward


def compose_feedforward(K1: Feedforward, D_G: np.ndarray | None = None) -> Feedforward:
    """Return the injection filter ``F = K1`` or ``F = D_G K1``, denominator made monic.

    Parameters
    ----------
    K1 : Feedforward
        Feedforward controller.
    D_G : ndarray, optional
        If given, F = D_G K1 (λ-ascending D_G, normalized as in ``N_G = N_P D_2K``).

    Returns
    -------
    Feedforward
    """
    taps = np.asarray(K1.taps, dtype=float)
    if D_G is not None:
        taps = _P.polymul(taps, np.asarray(D_G, dtype=float))
    den = np.asarray(K1.den, dtype=float)
    return Feedforward(taps=taps / den[0], den=den / den[0], q=K1.q)


def feedforward_filter(design: PreviewDesign, structure: str = "DG_K1") -> Feedforward:
    """Return the FMU feedforward ``v = F(λ) r`` for a design.

    With ``u = K2P y + v`` the map v → y is ``G = N_G/D_G``, so ``v = D_G K1 r`` gives
    ``y = N_G K1 r`` (eq. 8, ignoring x_R): ``structure = "DG_K1"`` (recommended).
    ``"K1"`` injects K1 itself (y = G K1 r, not deadbeat).

    Parameters
    ----------
    design : PreviewDesign
    structure : {"DG_K1", "K1"}

    Returns
    -------
    Feedforward
        ``taps`` for ``z^q … λ^k`` [V/rad], ``den`` monic, ``q``:
        ``v[i] = Σ_j taps[j] r[i + q − j] − Σ_{k≥1} den[k] v[i − k]``.
    """
    if structure == "DG_K1":
        return compose_feedforward(design.K1, design.D_G)
    if structure == "K1":
        return compose_feedforward(design.K1)
    raise ValueError(f"structure must be 'DG_K1' or 'K1', got {structure!r}")


def printed_feedforward_filter(structure: str = "DG_K1") -> Feedforward:
    """Return the FMU feedforward built from the printed K1 and the printed G's ``D_G``.

    The printed K1 and G are nearly consistent with each other (``N_G K1 = 0.981`` at the
    reference frequencies) but not with eq. (36); pairing the printed K1 with the printed
    ``D_G`` halves the early tracking error against pairing it with the computed ``D_G``.

    Parameters
    ----------
    structure : {"DG_K1", "K1"}

    Returns
    -------
    Feedforward
    """
    if structure == "DG_K1":
        return compose_feedforward(K1_PRINTED, printed_local_loop()[1])
    if structure == "K1":
        return compose_feedforward(K1_PRINTED)
    raise ValueError(f"structure must be 'DG_K1' or 'K1', got {structure!r}")
