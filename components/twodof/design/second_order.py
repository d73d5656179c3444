"""Second-order models of plants we did not write, fitted from a response, and designs for them.

A plant someone else exported (for example OpenModelica's mass–spring–damper) is described
here by the affine second-order model ::

    y'' = a1 y' + a0 (y − y_eq) + b u,

with ``y_eq`` the rest position with no input (a spring's unstretched position, a sensor
datum). :func:`fit_second_order` estimates ``a0, a1, b, y_eq`` by linear least squares from
one sampled response — a free response from an initial offset plus a step of the input is
enough — using central differences for ``y'`` and ``y''`` (their error is of order
``(ω h)²``, about 1e-4 for ω = 100 rad/s sampled at 10 kHz). The designs then work in the
deviation ``y − y_eq``, which a scenario gives the controller through a connection offset.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["SecondOrderModel", "fit_second_order", "pd_pole_placement"]


@dataclass(frozen=True)
class SecondOrderModel:
    """``y'' = a1 y' + a0 (y − y_eq) + b u``.

    Attributes
    ----------
    a0 : float
        Stiffness term [1/s²] (``−k/m`` for a mass on a spring; < 0 is stable).
    a1 : float
        Damping term [1/s] (``−d/m``).
    b : float
        Input gain [unit of y / (unit of u · s²)] (``1/m``).
    y_eq : float
        Rest position with zero input [unit of y].
    residual : float
        RMS of the fit residual in y'' [unit of y / s²] (0 for an exact model).
    """

    a0: float
    a1: float
    b: float
    y_eq: float = 0.0
    residual: float = 0.0

    def state_space(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``A`` (2, 2), ``B`` (2, 1), ``C`` (1, 2) for ``x = [y − y_eq, y']``."""
        A = np.array([[0.0, 1.0], [self.a0, self.a1]])
        return A, np.array([[0.0], [self.b]]), np.array([[1.0, 0.0]])

    @property
    def natural_frequency(self) -> float:
        """Undamped natural frequency ``sqrt(−a0)`` [rad/s] (nan if a0 >= 0)."""
        return math.sqrt(-self.a0) if self.a0 < 0 else math.nan

    @property
    def damping_ratio(self) -> float:
        """Damping ratio ``−a1 / (2 sqrt(−a0))`` [-] (nan if a0 >= 0)."""
        return -self.a1 / (2.0 * self.natural_frequency) if self.a0 < 0 else math.nan

    @property
    def static_gain(self) -> float:
        """Steady-state ``(y − y_eq)/u = −b/a0`` (nan if a0 >= 0: no stable equilibrium)."""
        return -self.b / self.a0 if self.a0 < 0 else math.nan


def fit_second_order(t: np.ndarray, u: ArrayLike, y: np.ndarray) -> SecondOrderModel:
    """Least-squares fit of :class:`SecondOrderModel` to one sampled response.

    Parameters
    ----------
    t : ndarray, shape (N,)
        [s] Uniform sample times.
    u : array_like, shape (N,)
        Input held over ``[t_k, t_{k+1})`` (the value recorded at ``t_k`` is the one applied
        over the step that *ended* there, as the master records it).
    y : ndarray, shape (N,)
        Output at ``t_k``.

    Returns
    -------
    SecondOrderModel
        The fitted model and its residual.

    Raises
    ------
    ValueError
        Too few samples, a non-uniform grid, non-finite data, or data that do not
        determine the four coefficients (no excitation).
    """
    t, u, y = (np.asarray(x, dtype=float).ravel() for x in (t, u, y))
    if not (t.size == u.size == y.size) or t.size < 8:
        raise ValueError("t, u and y need the same length, at least 8 samples")
    if not (np.isfinite(t).all() and np.isfinite(u).all() and np.isfinite(y).all()):
        raise ValueError("the response contains non-finite values")
    h = float(np.mean(np.diff(t)))
    if not np.allclose(np.diff(t), h, rtol=1e-6, atol=0):
        raise ValueError("the samples must be uniform in time")
    ydot = (y[2:] - y[:-2]) / (2 * h)
    yddot = (y[2:] - 2 * y[1:-1] + y[:-2]) / h**2
    # the input acting around t_k: the master's row k holds the input of [t_{k-1}, t_k);
    # the centred difference at t_k spans both neighbouring steps, so use their mean
    u_mid = 0.5 * (u[1:-1] + u[2:])
    X = np.column_stack([ydot, y[1:-1], u_mid, np.ones_like(ydot)])
    coef, *_ = np.linalg.lstsq(X, yddot, rcond=None)
    if np.linalg.matrix_rank(X) < 4:
        raise ValueError("the response does not determine the model: excite the plant with "
                         "an input step and an initial offset")
    a1, a0, b, c = (float(v) for v in coef)
    if a0 == 0.0:
        raise ValueError("fitted a0 = 0: no stiffness, the rest position is undefined")
    residual = float(np.sqrt(np.mean((X @ coef - yddot) ** 2)))
    return SecondOrderModel(a0=a0, a1=a1, b=b, y_eq=-c / a0, residual=residual)


def pd_pole_placement(model: SecondOrderModel, omega_n: float, zeta: float,
                      omega_f: float) -> dict[str, float]:
    """Gains of the ``PDController`` FMU placing the loop's poles and removing the offset.

    With ``u = K_p (b_w r − y) − K_d y'`` on the deviation model the closed loop is
    ``s² − (a1 − b K_d) s − (a0 − b K_p)``; matching ``s² + 2ζω s + ω²`` gives
    ``K_p = (ω² + a0)/b``, ``K_d = (2ζω + a1)/b``, and the set-point weight
    ``b_w = ω² / (b K_p)`` makes the static gain from r to y one (a type-0 plant needs it).

    Parameters
    ----------
    model : SecondOrderModel
        The plant (deviation coordinates).
    omega_n : float
        [rad/s] Desired natural frequency, > 0.
    zeta : float
        [-] Desired damping ratio, > 0.
    omega_f : float
        [rad/s] Cut-off of the FMU's derivative filter (well above ``omega_n``).

    Returns
    -------
    dict
        ``Kp``, ``Kd``, ``omega_f``, ``b`` (proportional set-point weight) and ``c = 0``.
    """
    if not (omega_n > 0 and zeta > 0 and omega_f > 0):
        raise ValueError("omega_n, zeta and omega_f must be > 0")
    Kp = (omega_n**2 + model.a0) / model.b
    Kd = (2 * zeta * omega_n + model.a1) / model.b
    if Kp <= 0:
        raise ValueError(f"omega_n = {omega_n} rad/s is below the plant's own "
                         f"{model.natural_frequency:.4g} rad/s: K_p would be <= 0")
    return {"Kp": float(Kp), "Kd": float(Kd), "omega_f": float(omega_f),
            "b": float(omega_n**2 / (model.b * Kp)), "c": 0.0}
