r"""SISO transfer functions run as discrete filters (bilinear / Tustin rule).

A proper continuous transfer function

.. math:: G(s) = \frac{b_0 s^n + \dots + b_n}{a_0 s^n + \dots + a_n}

is realized in controllable canonical form (A, B, C, D) and discretized by the bilinear rule
``s ← (2/T)(z − 1)/(z + 1)`` in its state-space form (the generalized bilinear transform with
α = ½)::

    M = I − A T/2,  A_d = M⁻¹ (I + A T/2),  B_d = M⁻¹ B T,  C_d = C M⁻¹,  D_d = D + C M⁻¹ B T/2.

Tustin maps the left half plane onto the unit disc, keeps integrators as integrators, and
matches the frequency response to within ``(ω T / 2)²`` at low frequency; it is the usual
rule for running analogue controller designs digitally. Only numpy is used: this module is
embedded in the FMUs. Sums run in index order (no BLAS), as in the C filters.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .linear import multiply, ordered_dot, solve

__all__ = ["TustinFilter", "proper_coefficients"]


def proper_coefficients(num: Sequence[float], den: Sequence[float],
                        name: str = "G") -> tuple[np.ndarray, np.ndarray]:
    """Strip leading zeros and check that ``num/den`` is a finite, proper transfer function.

    Parameters
    ----------
    num, den : sequence of float
        Coefficients in descending powers of ``s``; leading zeros are allowed (fixed-length
        FMU parameter vectors).
    name : str
        Name used in error messages.

    Returns
    -------
    num, den : ndarray, shape (n + 1,)
        Both of the same length ``n + 1`` (``n`` = order), ``den`` monic.

    Raises
    ------
    ValueError
        Non-finite coefficients, a zero denominator, or an improper transfer function.
    """
    b = np.asarray(num, dtype=float).ravel()
    a = np.asarray(den, dtype=float).ravel()
    if not (np.isfinite(b).all() and np.isfinite(a).all()):
        raise ValueError(f"{name}: coefficients must be finite")
    nz = np.flatnonzero(a)
    if nz.size == 0:
        raise ValueError(f"{name}: the denominator is zero")
    a = a[nz[0]:]
    nzb = np.flatnonzero(b)
    b = b[nzb[0]:] if nzb.size else np.zeros(1)
    if b.size > a.size:
        raise ValueError(f"{name}: improper transfer function (numerator degree {b.size - 1} "
                         f"> denominator degree {a.size - 1})")
    b = np.concatenate([np.zeros(a.size - b.size), b]) / a[0]
    return b, a / a[0]


class TustinFilter:
    """A proper SISO transfer function discretized by Tustin at its sample period.

    The discrete matrices are computed for each new sample period and cached. The filter
    starts at rest (zero state).

    Parameters
    ----------
    num, den : sequence of float
        Continuous-time coefficients in descending powers of ``s`` (see
        :func:`proper_coefficients`).
    name : str
        Name used in error messages.
    """

    def __init__(self, num: Sequence[float], den: Sequence[float], name: str = "G"):
        b, a = proper_coefficients(num, den, name)
        self.name = name
        self.order = a.size - 1
        n = self.order
        self._D = float(b[0])
        # controllable canonical form: x' = A x + B u, y = C x + D u
        self._A = np.zeros((n, n))
        if n:
            self._A[0, :] = -a[1:]
            self._A[1:, :-1] = np.eye(n - 1)
        self._B = np.zeros(n)
        if n:
            self._B[0] = 1.0
        self._C = b[1:] - b[0] * a[1:]
        self._cache: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray, float]] = {}
        self._rows: dict[float, tuple[list[list[float]], list[float], list[float], float]] = {}
        self._x: list[float] = [0.0] * n
        self.output = 0.0

    def discrete(self, T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """Tustin matrices ``(A_d, B_d, C_d, D_d)`` for sample period ``T`` [s] (cached).

        Every product is summed in index order (:func:`~twodof.models.linear.multiply`,
        :func:`~twodof.models.linear.ordered_dot`) and the inverse is
        :func:`~twodof.models.linear.solve` of ``M X = I``: no BLAS, so the result is the
        same on every machine and in the C filters to the bit (a filter with an integrator
        never damps a rounding difference out).
        """
        cached = self._cache.get(T)
        if cached is None:
            if not (math.isfinite(T) and T > 0.0):
                raise ValueError(f"{self.name}: sample period must be > 0, got {T}")
            n = self.order
            if n == 0:
                cached = (np.zeros((0, 0)), np.zeros(0), np.zeros(0), self._D)
            else:
                ident = np.eye(n)
                M = ident - self._A * (T / 2.0)
                Minv = solve(M, ident)
                Ad = multiply(Minv, ident + self._A * (T / 2.0))
                rows, B = Minv.tolist(), self._B.tolist()
                Bd = np.array([ordered_dot(row, B) * T for row in rows])
                C = self._C.tolist()
                Cd = np.array([ordered_dot(C, [row[j] for row in rows]) for j in range(n)])
                Dd = self._D + ordered_dot(Cd.tolist(), B) * T / 2.0
                cached = (Ad, Bd, Cd, Dd)
            self._cache[T] = cached
            self._rows[T] = (cached[0].tolist(), cached[1].tolist(), cached[2].tolist(),
                             cached[3])
        return cached

    def update(self, u: float, T: float) -> float:
        """Output at this sample for input ``u``; then advance the state by one period ``T``."""
        self.discrete(T)
        Ad, Bd, Cd, Dd = self._rows[T]
        x = self._x
        y = ordered_dot(Cd, x) + Dd * u
        self._x = [ordered_dot(row, x) + b * u for row, b in zip(Ad, Bd, strict=True)]
        self.output = y
        return y

    def get_state(self) -> list[float]:
        """Return the state and last output as plain floats."""
        return [*self._x, self.output]

    def set_state(self, state: Sequence[float]) -> None:
        """Restore a state from :meth:`get_state`."""
        self._x = [float(v) for v in state[:-1]]
        self.output = float(state[-1])
