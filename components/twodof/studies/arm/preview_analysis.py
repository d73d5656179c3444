"""Seed 001 (She, Xin & Ohyama): analysis of the arm robot's loop with the preview design.

The design chain is :mod:`twodof.studies.arm.preview_design` (conventions, polynomials in
``λ = z⁻¹``,
the sign erratum ``u = +K2·[y; x_R] + v``); this module analyses the loop it gives:

* :func:`closed_loop_matrix` / :func:`spectral_radius` — the sampled closed loop of the state
  ``[x_P, x_K, x_R]`` for a plant ``(α, β)`` (stable at the samples iff the radius is < 1);
* :func:`spectral_radius_grid` — the radius over a grid of the α/β box of Section 5;
* :func:`simulate_linear_loop` → :class:`LoopResponse` — the linear sampled-data loop with
  the preview feedforward (pure numpy, exact ZOH plant, no saturation).

The sampled-data H∞ analysis of the same loop (lifting, fast sampling) is
:mod:`twodof.studies.arm.sampled_data`, with the norms of :mod:`twodof.design.frequency`. These
names were defined in :mod:`twodof.studies.arm.preview_design` before and are still
importable from there.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from twodof.models.linear import zoh_discretize
from twodof.studies.arm.preview_design import (
    ALPHA_BOX,
    BETA_BOX,
    K2_PRINTED,
    OMEGAS,
    TAU,
    Feedforward,
    K2Realization,
    internal_model,
    internal_model_realization,
    plant_matrices,
)

__all__ = [
    "LoopResponse",
    "closed_loop_matrix",
    "simulate_linear_loop",
    "spectral_radius",
    "spectral_radius_grid",
]


def closed_loop_matrix(alpha: float, beta: float, K2: K2Realization = K2_PRINTED,
                       phi: np.ndarray | None = None, tau: float = TAU, u_sign: int = +1,
                       e_sign: int = +1) -> np.ndarray:
    """Return the sampled closed-loop matrix for the state ``[x_P, x_K, x_R]`` (r = v = 0).

    ``u = u_sign·K2 [y; x_R]``, ``x_R⁺ = A_R x_R + B_R e_R``, ``e_R = e_sign·(r − y)``; the
    plant is the exact ZOH of eq. (36).

    Parameters
    ----------
    alpha, beta : float
        Plant [1/s], [1/s²].
    K2 : K2Realization
        One-state controller on ``[y; x_R]``.
    phi : ndarray, optional
        Internal model; default full precision.
    tau : float
        Sampling period [s].
    u_sign, e_sign : {+1, −1}
        Sign conventions (docs/studies/arm.md: +1, +1).

    Returns
    -------
    ndarray, shape (3 + L, 3 + L)
    """
    phi = internal_model(OMEGAS, tau) if phi is None else np.asarray(phi, dtype=float)
    L = len(phi) - 1
    A, B, C = plant_matrices(alpha, beta)
    Ad, Bd = zoh_discretize(A, B, tau)
    A_R, B_R = internal_model_realization(phi)
    By, BR = float(K2.B[0]), np.asarray(K2.B[1:], dtype=float)
    Dy, DR = float(K2.D[0]), np.asarray(K2.D[1:], dtype=float)
    c = C.ravel()
    # u = u_sign (C_K x_K + Dy y + DR x_R)
    Ku = u_sign * np.concatenate([Dy * c, [K2.C], DR])
    n = 3 + L
    Acl = np.zeros((n, n))
    Acl[:2, :] = Bd @ Ku[None, :]
    Acl[:2, :2] += Ad
    Acl[2, :2] = By * c
    Acl[2, 2] = K2.A
    Acl[2, 3:] = BR
    Acl[3:, :2] = -e_sign * np.outer(B_R, c)
    Acl[3:, 3:] = A_R
    return Acl


def spectral_radius(alpha: float, beta: float, K2: K2Realization = K2_PRINTED,
                    phi: np.ndarray | None = None, tau: float = TAU, u_sign: int = +1,
                    e_sign: int = +1) -> float:
    """Return the spectral radius of :func:`closed_loop_matrix` (< 1: stable at the samples).

    Parameters
    ----------
    alpha, beta : float
        Plant [1/s], [1/s²].
    K2 : K2Realization
        Controller.
    phi : ndarray, optional
        Internal model; default full precision.
    tau : float
        Sampling period [s].
    u_sign, e_sign : {+1, −1}
        Sign conventions.

    Returns
    -------
    float
    """
    A = closed_loop_matrix(alpha, beta, K2, phi, tau, u_sign, e_sign)
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def spectral_radius_grid(n: int = 21, K2: K2Realization = K2_PRINTED,
                         phi: np.ndarray | None = None, tau: float = TAU, u_sign: int = +1,
                         e_sign: int = +1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Spectral radius on an n×n grid of the α/β box (corners included).

    Parameters
    ----------
    n : int
        Grid points per axis.
    K2, phi, tau, u_sign, e_sign
        As :func:`spectral_radius`.

    Returns
    -------
    alphas : ndarray, shape (n,)
    betas : ndarray, shape (n,)
    radius : ndarray, shape (n, n)
        ``radius[i, j]`` at ``(alphas[i], betas[j])``.
    """
    alphas = np.linspace(*ALPHA_BOX, n)
    betas = np.linspace(*BETA_BOX, n)
    radius = np.array([[spectral_radius(a, b, K2, phi, tau, u_sign, e_sign) for b in betas]
                       for a in alphas])
    return alphas, betas, radius


class LoopResponse(NamedTuple):
    """Sampled response of :func:`simulate_linear_loop` at ``t = iτ``, ``i = start … n−1``.

    Attributes
    ----------
    t : ndarray
        Time [s].
    r, y, e : ndarray
        Reference, output and tracking error ``r − y`` [rad].
    u : ndarray
        Voltage applied over ``[t, t + τ)`` [V].
    v : ndarray
        Feedforward part of u [V].
    """

    t: np.ndarray
    r: np.ndarray
    y: np.ndarray
    u: np.ndarray
    v: np.ndarray
    e: np.ndarray


def simulate_linear_loop(alpha: float, beta: float, r_samples: np.ndarray,
                         feedforward: Feedforward, K2: K2Realization = K2_PRINTED,
                         phi: np.ndarray | None = None, tau: float = TAU, start: int = 0,
                         u_sign: int = +1, e_sign: int = +1) -> LoopResponse:
    """Simulate the linear sampled-data loop (pure numpy, exact ZOH plant, no saturation).

    ``u[i] = u_sign·K2·[y[i]; x_R[i]] + v[i]``, ``x_R[i+1] = A_R x_R[i] + B_R e_R[i]`` with
    ``e_R = e_sign·(r − y)``, ``v = F(λ) r`` with preview (``v[i]`` uses ``r[i + q]``). All
    states are zero at ``i = start``; ``r[i] = 0`` for ``i < 0``.

    Parameters
    ----------
    alpha, beta : float
        Plant [1/s], [1/s²].
    r_samples : ndarray, shape (n + q,)
        ``r[0] … r[n+q−1]`` [rad]; the response covers ``i < n``.
    feedforward : Feedforward
        Injection filter F.
    K2 : K2Realization
        Feedback controller.
    phi : ndarray, optional
        Internal model of the controller; default full precision.
    tau : float
        Sampling period [s].
    start : int
        First sample simulated, ``−q ≤ start ≤ 0``: 0 is a cold start at t = 0 with the
        preview buffer already holding ``r[0 … q]``; ``−q`` lets the preview act before
        t = 0 as the design (eq. 22) assumes.
    u_sign, e_sign : {+1, −1}
        Sign conventions.

    Returns
    -------
    LoopResponse
    """
    phi = internal_model(OMEGAS, tau) if phi is None else np.asarray(phi, dtype=float)
    F = feedforward
    q = F.q
    r_all = np.asarray(r_samples, dtype=float)
    n = len(r_all) - q
    if n <= 0 or not -q <= start <= 0:
        raise ValueError("need len(r_samples) > q and -q <= start <= 0")
    idx = np.arange(start, n)
    n_taps = len(F.taps)
    t0 = min(start - (n_taps - 1 - q), 0)  # earliest time a tap reaches
    r_ext = np.concatenate([np.zeros(-t0), r_all])  # r_ext[t − t0] = r[t], 0 for t < 0
    # FIR part w[i] = Σ_j taps[j] r[i + q − j], then 1/den
    w = np.array([F.taps @ r_ext[i + q - t0 - np.arange(n_taps)] for i in idx])
    den = np.asarray(F.den, dtype=float)
    v = np.zeros(len(idx))
    for j in range(len(idx)):
        past = v[max(0, j - len(den) + 1):j][::-1]  # v[j−1], v[j−2], …
        v[j] = (w[j] - den[1:1 + len(past)] @ past) / den[0]
    r_t = r_ext[idx - t0]
    A, B, C = plant_matrices(alpha, beta)
    Ad, Bd = zoh_discretize(A, B, tau)
    Bd = Bd.ravel()
    c = C.ravel()
    A_R, B_R = internal_model_realization(phi)
    xP = np.zeros(2)
    xK = 0.0
    xR = np.zeros(len(phi) - 1)
    y = np.zeros(len(idx))
    u = np.zeros(len(idx))
    By, BR = float(K2.B[0]), np.asarray(K2.B[1:], dtype=float)
    Dy, DR = float(K2.D[0]), np.asarray(K2.D[1:], dtype=float)
    for j in range(len(idx)):
        y[j] = c @ xP
        u[j] = u_sign * (K2.C * xK + Dy * y[j] + DR @ xR) + v[j]
        eR = e_sign * (r_t[j] - y[j])
        xK = K2.A * xK + By * y[j] + BR @ xR
        xR = A_R @ xR + B_R * eR
        xP = Ad @ xP + Bd * u[j]
    return LoopResponse(t=tau * idx, r=r_t, y=y, u=u, v=v, e=r_t - y)
