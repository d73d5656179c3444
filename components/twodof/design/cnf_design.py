"""Reduced-order 2DOF composite nonlinear feedback design (Pyrhönen, Koivisto & Vilkko).

Everything is computed from Table I and the stated requirements of Section III.B — nothing
is typed in from the paper's results; the tests compare with the printed values:

* state feedback ``K`` placing the dominant poles at ``−15 ± 35j`` (eq. 25–26);
* feedforward gain ``R_s = −[C (A − BK)⁻¹ B]⁻¹`` (eq. 4, 27);
* the set-point filter ``G_f(s) = (0.011 s + 1)/(0.0091 s + 1)`` (eq. 28, a design choice);
* ``P`` from ``(A − BK)ᵀP + P(A − BK) + Q = 0`` with ``Q = diag(15, 1)`` (eq. 9, 29) and the
  nonlinear gain ``K_n = BᵀP`` (eq. 30);
* the reduced-order observer of eq. (17) for ``L_R = 150``: ``x_v' = F x_v + G sat(u) + H y``
  with ``F = A22 − L_R A12``, ``G = B21 − L_R B11``, ``H = A21 − L_R A11 + F L_R``, and the
  speed estimate ``ω̂ = x_v + L_R y`` (the coefficients of eq. 31).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import solve_continuous_lyapunov

from twodof.models.cnf import CNFGains
from twodof.models.qube import QubeParameters

__all__ = ["CNFDesign", "cnf_gains", "design_cnf", "design_cnf_model"]


@dataclass(frozen=True)
class CNFDesign:
    """The computed design; units for ``x = [θ, ω]``, ``u`` in V.

    Attributes
    ----------
    A, B, C : ndarray, shapes (2, 2), (2, 1), (1, 2)
        Plant model (eq. 23–24).
    K : ndarray, shape (2,)
        State feedback [V/rad, V·s/rad], ``u_x = −K x``.
    Rs : float
        Feedforward gain [V/rad].
    P : ndarray, shape (2, 2)
        Lyapunov solution.
    Kn : ndarray, shape (2,)
        Nonlinear-part gain ``BᵀP``.
    L_R : float
        Reduced-order observer gain [1/s].
    F, G, H : float
        Observer coefficients: ``x_v' = F x_v + G sat(u) + H y`` ([1/s], [rad/(V·s²)],
        [rad/s²·1/rad]).
    filter_num, filter_den : tuple of float
        ``G_f(s)`` numerator and denominator, highest power first.
    poles : ndarray, shape (2,)
        Placed closed-loop poles [rad/s].
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    K: np.ndarray
    Rs: float
    P: np.ndarray
    Kn: np.ndarray
    L_R: float
    F: float
    G: float
    H: float
    filter_num: tuple[float, float]
    filter_den: tuple[float, float]
    poles: np.ndarray

    @property
    def damping(self) -> float:
        """Damping ratio ζ of the placed pair [-]."""
        p = self.poles[0]
        return float(-p.real / abs(p))

    @property
    def natural_frequency(self) -> float:
        """Natural frequency ω_n of the placed pair [rad/s]."""
        return float(abs(self.poles[0]))


def design_cnf(params: QubeParameters | None = None, **options: Any) -> CNFDesign:
    """Compute the reduced-order 2DOF CNF design of a QUBE-Servo 2 (Pyrhönen et al.).

    Parameters
    ----------
    params : QubeParameters, optional
        Plant parameters (default Table I).
    **options
        ``poles``, ``Q``, ``L_R``, ``filter_zero_tc``, ``filter_pole_tc`` of
        :func:`design_cnf_model` (defaults: the paper's requirements).

    Returns
    -------
    CNFDesign
        The design.
    """
    A, B, C = (params or QubeParameters()).state_space()
    return design_cnf_model(A, B, C, **options)


def place_two_states(A: np.ndarray, B: np.ndarray, poles: tuple[complex, complex]
                     ) -> np.ndarray:
    """State feedback ``K`` that puts the poles of ``A − B K`` at ``poles`` (Ackermann).

    For one input and two states the gain is unique, so this is the gain any pole
    placement returns (python-control's ``place`` agrees to rounding, ~1e-15 relative);
    written out because importing python-control costs a second at start-up.

    Parameters
    ----------
    A : ndarray, shape (2, 2)
        State matrix.
    B : ndarray, shape (2, 1)
        Input matrix.
    poles : pair of complex
        The closed-loop poles, real or a conjugate pair.

    Returns
    -------
    ndarray, shape (2,)
        ``K``.

    Raises
    ------
    ValueError
        If ``(A, B)`` is not controllable or the poles are not a real or conjugate pair.
    """
    p1, p2 = complex(poles[0]), complex(poles[1])
    if abs((p1 + p2).imag) > 1e-12 * max(1.0, abs(p1), abs(p2)):
        raise ValueError(f"poles must be real or a conjugate pair, got {poles}")
    a1, a0 = -(p1 + p2).real, (p1 * p2).real  # s^2 + a1 s + a0
    controllability = np.hstack([B, A @ B])
    if abs(np.linalg.det(controllability)) <= 1e-14 * max(1.0, np.abs(controllability).max()) ** 2:
        raise ValueError("(A, B) is not controllable: the poles cannot be placed")
    phi = A @ A + a1 * A + a0 * np.eye(2)
    return (np.linalg.solve(controllability, phi)[1]).ravel()


def design_cnf_model(
    A: np.ndarray,
    B: np.ndarray,
    C: np.ndarray,
    poles: tuple[complex, complex] = (-15 + 35j, -15 - 35j),
    Q: tuple[float, float] = (15.0, 1.0),
    L_R: float = 150.0,
    filter_zero_tc: float = 0.011,
    filter_pole_tc: float = 0.0091,
) -> CNFDesign:
    """Reduced-order 2DOF CNF design for any second-order plant with ``y = x₁``.

    The same chain as :func:`design_cnf`, for a model given by its matrices, for example
    one identified from another tool's FMU (:mod:`twodof.design.second_order`).

    Parameters
    ----------
    A : ndarray, shape (2, 2)
        State matrix for ``x = [y, y']``.
    B : ndarray, shape (2, 1)
        Input matrix.
    C : ndarray, shape (1, 2)
        Output matrix, ``[1, 0]``.
    poles : pair of complex
        Desired closed-loop poles [rad/s] of ``A − BK`` (Pyrhönen et al.: −15 ± 35j).
    Q : pair of float
        Diagonal of the Lyapunov weight ``Q``.
    L_R : float
        Reduced-order observer gain [1/s]; the observer pole is ``A22 − L_R A12``.
    filter_zero_tc, filter_pole_tc : float
        Time constants [s] of ``G_f(s) = (T_z s + 1)/(T_p s + 1)``.

    Returns
    -------
    CNFDesign
        The design.

    Raises
    ------
    ValueError
        If the observer pole ``A22 − L_R A12`` is not stable, a filter time constant is
        not positive, or the model is not second order with ``y = x₁``.
    """
    A = np.asarray(A, dtype=float).reshape(2, 2)
    B = np.asarray(B, dtype=float).reshape(2, 1)
    C = np.asarray(C, dtype=float).reshape(1, 2)
    if not np.array_equal(C, np.array([[1.0, 0.0]])):
        raise ValueError(f"the reduced-order observer needs y = x1 (C = [1, 0]), got {C}")
    observer_pole = A[1, 1] - L_R * A[0, 1]
    if not observer_pole < 0:
        raise ValueError(f"observer gain L_R = {L_R} gives an unstable observer "
                         f"(pole {observer_pole:.4g} rad/s)")
    if not (filter_zero_tc > 0 and filter_pole_tc > 0):
        raise ValueError("set-point filter time constants must be > 0")
    K = place_two_states(A, B, poles)
    Acl = A - B @ K[None, :]
    Rs = float(-1.0 / (C @ np.linalg.solve(Acl, B))[0, 0])
    P = solve_continuous_lyapunov(Acl.T, -np.diag(Q))
    Kn = (B.T @ P).ravel()
    A11, A12, A21, A22 = A[0, 0], A[0, 1], A[1, 0], A[1, 1]
    B11, B21 = B[0, 0], B[1, 0]
    F = A22 - L_R * A12
    G = B21 - L_R * B11
    H = A21 - L_R * A11 + F * L_R
    return CNFDesign(A=A, B=B, C=C, K=K, Rs=Rs, P=P, Kn=Kn, L_R=float(L_R), F=float(F),
                     G=float(G), H=float(H), filter_num=(filter_zero_tc, 1.0),
                     filter_den=(filter_pole_tc, 1.0),
                     poles=np.linalg.eigvals(Acl))


def cnf_gains(design: CNFDesign | None = None, beta: float = 0.16, alpha: float = 8.0,
              u_limit: float = 15.0) -> CNFGains:
    """Coefficients of :class:`twodof.models.cnf.CNFController` for a design.

    Parameters
    ----------
    design : CNFDesign, optional
        Default :func:`design_cnf` ().
    beta, alpha : float
        Nonlinear function ρ(e) = −β exp(−α α0 |e|); ``beta = 0`` is the linear 2DOF law.
    u_limit : float
        Symmetric actuator limit [V] assumed by the observer.
    """
    d = design or design_cnf()
    Acl = d.A - d.B @ d.K[None, :]
    Rd = (-np.linalg.solve(Acl, d.B) * d.Rs).ravel()
    return CNFGains(
        K1=float(d.K[0]), K2=float(d.K[1]), Rs=d.Rs, Kn1=float(d.Kn[0]), Kn2=float(d.Kn[1]),
        Rd1=float(Rd[0]), Rd2=float(Rd[1]), beta=float(beta), alpha=float(alpha), L_R=d.L_R,
        F=d.F, G=d.G, H=d.H, Tz=d.filter_num[0], Tp=d.filter_den[0], u_min=-u_limit,
        u_max=u_limit,
    )
