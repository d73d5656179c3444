"""H∞ loop shaping numerics: normalized coprime factors and Glover–McFarlane.

Plant-agnostic and written for state-space matrices ``(A, B, C, D)`` of shapes
``(n, n)``, ``(n, m)``, ``(p, n)``, ``(p, m)``. python-control 0.10 has no ``ncfsyn``, so the
two-Riccati formulas of Glover and McFarlane (1989), in the form of Skogestad & Postlethwaite
(*Multivariable Feedback Control*, 2nd ed., §9.4), are implemented here with
:func:`scipy.linalg.solve_continuous_are`; the tests cross-check them with slycot's H∞
routines (``sb10fd``/``sb10ad``) and ``control.norm``.

With ``R = I + D Dᵀ`` and ``S = I + Dᵀ D``:

* filter Riccati ``Z``:  ``A_r Z + Z A_rᵀ − Z Cᵀ R⁻¹ C Z + B S⁻¹ Bᵀ = 0``,
* control Riccati ``X``: ``A_rᵀ X + X A_r − X B S⁻¹ Bᵀ X + Cᵀ R⁻¹ C = 0``,
  ``A_r = A − B S⁻¹ Dᵀ C``;
* output injection ``H = −(B Dᵀ + Z Cᵀ) R⁻¹`` (``A + H C`` is stable), and the normalized left
  coprime factors ``P = M̃⁻¹ Ñ`` with
  ``Ñ = [A + HC | B + HD ; R^-½ C | R^-½ D]``, ``M̃ = [A + HC | H ; R^-½ C | R^-½]``;
* ``γ_opt = sqrt(1 + λ_max(X Z))``, the largest achievable stability margin is ``1/γ_opt``.

Sign convention: every controller returned here is for **negative feedback**
``u = K (r − y)`` (closed loop ``1 + P K``), the convention of Chen & Tsai. The textbook
central controller is written for positive feedback ``u = K₊ y``; ``K = −K₊``.

The frequency tools once defined here (:func:`frequency_response`, :func:`hinf_norm`,
:func:`hinf_norm_on_grid`, :func:`bandwidth`, :func:`crossing_frequency`) live in
:mod:`twodof.design.frequency`; they are re-exported under their old names.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from scipy.linalg import solve_continuous_are, sqrtm

from twodof.design.frequency import (
    bandwidth,
    crossing_frequency,
    frequency_response,
    hinf_norm,
    hinf_norm_on_grid,
    max_singular_value,
    state_space_response,
)

__all__ = [
    "CoprimeFactors",
    "GloverMcFarlane",
    "bandwidth",
    "crossing_frequency",
    "frequency_response",
    "glover_mcfarlane",
    "hinf_norm",
    "hinf_norm_on_grid",
    "ncf_cost",
    "ncf_generalized_plant",
    "normalized_left_coprime",
]


def _matrices(A, B, C, D) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    A = np.atleast_2d(np.asarray(A, dtype=float))
    B = np.asarray(B, dtype=float).reshape(A.shape[0], -1)
    C = np.asarray(C, dtype=float).reshape(-1, A.shape[0])
    D = (np.zeros((C.shape[0], B.shape[1])) if D is None
         else np.asarray(D, dtype=float).reshape(C.shape[0], B.shape[1]))
    return A, B, C, D


def _inv_sqrt(R: np.ndarray) -> np.ndarray:
    """``R^-½`` of a symmetric positive definite matrix."""
    return np.real(np.linalg.inv(sqrtm(R)))


@dataclass(frozen=True)
class CoprimeFactors:
    """Normalized left coprime factorization ``P = M̃⁻¹ Ñ``.

    Attributes
    ----------
    A, B, C, D : ndarray, shapes (n, n), (n, m), (p, n), (p, m)
        Realization of the plant ``P`` that was factored.
    Z : ndarray, shape (n, n)
        Stabilizing solution of the filter Riccati equation (symmetric, ``Z ≥ 0``).
    H : ndarray, shape (n, p)
        Output injection ``−(B Dᵀ + Z Cᵀ) R⁻¹``; ``A + H C`` is stable.
    N, M : control.StateSpace
        ``Ñ`` (m inputs, p outputs) and ``M̃`` (p inputs, p outputs); stable, sharing the
        state matrix ``A + H C``.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    Z: np.ndarray
    H: np.ndarray
    N: control.StateSpace
    M: control.StateSpace

    @property
    def A_H(self) -> np.ndarray:
        """``A + H C``, shape (n, n): the common state matrix of the factors."""
        return self.A + self.H @ self.C

    def normalization_error(self, w: np.ndarray) -> float:
        """Largest deviation of ``Ñ Ñ~ + M̃ M̃~`` from ``I`` on the jω axis.

        Parameters
        ----------
        w : ndarray, shape (k,)
            Frequencies [rad/s].

        Returns
        -------
        float
            ``max_ω ‖Ñ(jω) Ñ(jω)ᴴ + M̃(jω) M̃(jω)ᴴ − I‖₂`` (0 for an exact factorization).
        """
        s = 1j * np.asarray(w, dtype=float)
        N = _ss_response(self.N, s)
        M = _ss_response(self.M, s)
        G = N @ np.conj(np.swapaxes(N, 1, 2)) + M @ np.conj(np.swapaxes(M, 1, 2))
        G -= np.eye(G.shape[1])[None]
        return float(np.max(max_singular_value(G)))


def normalized_left_coprime(A, B, C, D=None) -> CoprimeFactors:
    """Compute the normalized left coprime factors of ``P = C (sI − A)⁻¹ B + D``.

    Parameters
    ----------
    A, B, C : array_like, shapes (n, n), (n, m), (p, n)
        Realization; ``(A, B)`` stabilizable and ``(C, A)`` detectable.
    D : array_like, shape (p, m), optional
        Feedthrough (default zero).

    Returns
    -------
    CoprimeFactors
        ``Z``, ``H`` and the factors ``Ñ``, ``M̃`` as state-space systems.
    """
    A, B, C, D = _matrices(A, B, C, D)
    p = D.shape[0]
    R = np.eye(p) + D @ D.T
    # scipy solves the control form aᵀX + X a − (X b + s) r⁻¹ (bᵀX + sᵀ) + q = 0; the filter
    # equation is its dual: a = Aᵀ, b = Cᵀ, q = B Bᵀ, r = R, s = B Dᵀ.
    Z = solve_continuous_are(A.T, C.T, B @ B.T, R, s=B @ D.T)
    Z = 0.5 * (Z + Z.T)
    H = -(B @ D.T + Z @ C.T) @ np.linalg.inv(R)
    Ri = _inv_sqrt(R)
    AH = A + H @ C
    N = control.ss(AH, B + H @ D, Ri @ C, Ri @ D)
    M = control.ss(AH, H, Ri @ C, Ri)
    return CoprimeFactors(A=A, B=B, C=C, D=D, Z=Z, H=H, N=N, M=M)


@dataclass(frozen=True)
class GloverMcFarlane:
    """Result of the Glover–McFarlane normalized-coprime-factor robust stabilization.

    Attributes
    ----------
    factors : CoprimeFactors
        Normalized left coprime factors of the plant (``Z``, ``H``, ``Ñ``, ``M̃``).
    X : ndarray, shape (n, n)
        Stabilizing solution of the control Riccati equation.
    gamma_opt : float
        ``sqrt(1 + λ_max(X Z))`` [-]: the least achievable cost; ``1/γ_opt`` is the largest
        stability margin.
    gamma : float
        The cost the central controller was built for (``≥ gamma_opt``).
    K : control.StateSpace
        Central controller, n states, for negative feedback ``u = K (r − y)``.
    cost : float
        Achieved ``‖[I; K] (I + P K)⁻¹ M̃⁻¹‖∞`` [-] (``≤ gamma``).
    """

    factors: CoprimeFactors
    X: np.ndarray
    gamma_opt: float
    gamma: float
    K: control.StateSpace
    cost: float

    @property
    def margin(self) -> float:
        """Achieved stability margin ``ε = 1/cost`` [-]."""
        return 1.0 / self.cost


def glover_mcfarlane(A, B, C, D=None, gamma: float | None = None,
                     factor: float = 1.1) -> GloverMcFarlane:
    """Central Glover–McFarlane controller for ``P = C (sI − A)⁻¹ B + D`` (D is handled).

    Parameters
    ----------
    A, B, C : array_like, shapes (n, n), (n, m), (p, n)
        Realization of the (shaped) plant.
    D : array_like, shape (p, m), optional
        Feedthrough (default zero).
    gamma : float, optional
        Cost to design for; default ``factor · gamma_opt``.
    factor : float
        Used when ``gamma`` is None; must be ``> 1``.

    Returns
    -------
    GloverMcFarlane
        ``gamma_opt``, the ``gamma`` used, the central controller for ``u = K (r − y)`` and
        its achieved cost.

    Raises
    ------
    ValueError
        If ``gamma ≤ gamma_opt`` (below it no controller exists, at it the central formula
        is singular) or ``factor ≤ 1``.

    Notes
    -----
    Positive-feedback central controller (Skogestad & Postlethwaite eq. 9.83)::

        F = −S⁻¹ (Dᵀ C + Bᵀ X),   L = (1 − γ²) I + X Z,
        K₊ = [A + B F + γ² L⁻ᵀ Z Cᵀ (C + D F) | γ² L⁻ᵀ Z Cᵀ ; Bᵀ X | −Dᵀ],

    returned as ``K = −K₊``.
    """
    A, B, C, D = _matrices(A, B, C, D)
    factors = normalized_left_coprime(A, B, C, D)
    m = D.shape[1]
    S = np.eye(m) + D.T @ D
    X = solve_continuous_are(A, B, C.T @ C, S, s=C.T @ D)
    X = 0.5 * (X + X.T)
    Z = factors.Z
    gamma_opt = float(np.sqrt(1.0 + np.max(np.linalg.eigvals(X @ Z).real)))
    if gamma is None:
        if not factor > 1.0:
            raise ValueError(f"factor must be > 1, got {factor}")
        gamma = factor * gamma_opt
    gamma = float(gamma)
    if not gamma > gamma_opt * (1.0 + 1e-9):
        # below γ_opt no controller exists; at γ_opt the central formula is singular
        raise ValueError(f"gamma = {gamma:.9g} must exceed gamma_opt = {gamma_opt:.9g}")
    F = -np.linalg.solve(S, D.T @ C + B.T @ X)
    L = (1.0 - gamma**2) * np.eye(A.shape[0]) + X @ Z
    G = gamma**2 * np.linalg.solve(L.T, Z @ C.T)
    Ak = A + B @ F + G @ (C + D @ F)
    K = control.ss(Ak, G, -(B.T @ X), D.T)
    cost = ncf_cost(A, B, C, D, K)
    return GloverMcFarlane(factors, X, gamma_opt, gamma, K, cost)


def ncf_generalized_plant(A, B, C, D=None) -> control.StateSpace:
    """Generalized plant of the normalized-coprime-factor robust stabilization problem.

    Inputs ``[w (p); u (m)]``, outputs ``[z₁ = y (p); z₂ = u (m); y (p)]`` with
    ``y = P u + M̃⁻¹ w`` realized on the plant's own states::

        x' = A x − H R^½ w + B u,   y = C x + R^½ w + D u.

    With ``u = K₊ y`` (positive feedback, slycot's convention) the closed loop ``w → z`` is
    ``[I; K₊] (I − P K₊)⁻¹ M̃⁻¹``, whose least H∞ norm is ``γ_opt``.

    Parameters
    ----------
    A, B, C, D : array_like
        Plant realization as in :func:`normalized_left_coprime`.

    Returns
    -------
    control.StateSpace
        n states, ``p + m`` inputs, ``2p + m`` outputs.
    """
    A, B, C, D = _matrices(A, B, C, D)
    p, m = D.shape
    f = normalized_left_coprime(A, B, C, D)
    Rh = np.real(sqrtm(np.eye(p) + D @ D.T))
    Bg = np.hstack([-f.H @ Rh, B])
    Cg = np.vstack([C, np.zeros((m, A.shape[0])), C])
    Dg = np.block([[Rh, D], [np.zeros((m, p)), np.eye(m)], [Rh, D]])
    return control.ss(A, Bg, Cg, Dg)


def ncf_cost(A, B, C, D, K, method: str = "grid") -> float:
    """``‖[I; K] (I + P K)⁻¹ M̃⁻¹‖∞`` of a negative-feedback controller ``u = K (r − y)``.

    Parameters
    ----------
    A, B, C, D : array_like
        Plant realization (``D`` may be None).
    K : control LTI
        Controller for ``u = −K y``.
    method : {"grid", "slycot"}
        :func:`hinf_norm` on a refined grid (default: our own numerics, so the designs
        need no slycot at run time), or ``control.norm`` (slycot's ``ab13dd``, which the
        tests use as the independent cross-check; they agree to 1e-6).

    Returns
    -------
    float
        The cost [-]; ``inf`` if the closed loop is unstable.
    """
    A, B, C, D = _matrices(A, B, C, D)
    Pg = ncf_generalized_plant(A, B, C, D)
    cl = _lft_positive(Pg, -control.ss(K), p=C.shape[0], m=B.shape[1])
    if np.max(np.linalg.eigvals(cl.A).real, initial=-np.inf) >= 0.0:
        return float("inf")
    if method == "slycot":
        return float(control.norm(cl, p="inf"))
    value, _ = hinf_norm(lambda w: _ss_response(cl, 1j * w))
    return value


def _lft_positive(Pg: control.StateSpace, Kp: control.StateSpace, p: int,
                  m: int) -> control.StateSpace:
    """Close the loop ``w → z`` of :func:`ncf_generalized_plant` with ``u = Kp y``."""
    n = Pg.nstates
    A, B, C, D = (np.asarray(x, dtype=float) for x in (Pg.A, Pg.B, Pg.C, Pg.D))
    B1, B2 = B[:, :p], B[:, p:]
    C1, C2 = C[: p + m], C[p + m:]
    D11, D12 = D[: p + m, :p], D[: p + m, p:]
    D21, D22 = D[p + m:, :p], D[p + m:, p:]
    Ak, Bk, Ck, Dk = (np.asarray(x, dtype=float) for x in (Kp.A, Kp.B, Kp.C, Kp.D))
    nk = Ak.shape[0]
    E = np.linalg.inv(np.eye(p) - D22 @ Dk)  # y = E (C2 x + D21 w + D22 Ck xk)
    # u = Ck xk + Dk y
    Fy_x, Fy_xk, Fy_w = E @ C2, E @ D22 @ Ck, E @ D21
    Fu_x, Fu_xk, Fu_w = Dk @ Fy_x, Ck + Dk @ Fy_xk, Dk @ Fy_w
    Acl = np.block([[A + B2 @ Fu_x, B2 @ Fu_xk], [Bk @ Fy_x, Ak + Bk @ Fy_xk]])
    Bcl = np.vstack([B1 + B2 @ Fu_w, Bk @ Fy_w])
    Ccl = np.hstack([C1 + D12 @ Fu_x, D12 @ Fu_xk])
    Dcl = D11 + D12 @ Fu_w
    return control.ss(Acl.reshape(n + nk, n + nk), Bcl, Ccl, Dcl)


def _ss_response(sys: control.StateSpace, s: np.ndarray) -> np.ndarray:
    """Frequency response ``C (sI − A)⁻¹ B + D`` of a state-space system, shape (k, p, m)."""
    return state_space_response(sys.A, sys.B, sys.C, sys.D, s)
