r"""Exact zero-order-hold simulation of continuous linear time-invariant systems.

The plant models embedded in the FMUs are continuous LTI systems

.. math:: \dot x = A x + B u, \qquad y = C x + D u

driven by inputs that the co-simulation master holds constant over each
communication step. Under that zero-order hold the state update is exact:

.. math:: x(t + h) = \Phi(h) x(t) + \Gamma(h) u(t),

with :math:`\Phi(h) = e^{A h}` and :math:`\Gamma(h) = \int_0^h e^{A \tau} d\tau \, B`.

This module imports only numpy and the standard library, because it runs inside
FMUs whose only third-party dependency is numpy. It therefore carries its own
matrix exponential (:func:`expm`) instead of using :func:`scipy.linalg.expm`.

Its matrix products, the LU solve and the state update are written out as loops in
index order (each sum from the first term on, no fused multiply-add), not left to
numpy's BLAS and LAPACK: those sum in an order that depends on the CPU kernel they
pick. So the results are the same on every machine, and the native FMUs'
``numerics.c``, which runs the same loops, reproduces them bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["ZOHStepper", "expm", "multiply", "ordered_dot", "solve", "zoh_discretize"]

# Padé degrees and the 1-norm bounds θ_m up to which the degree-m approximant
# r_m(M) meets double-precision backward error (Higham 2005, Table 2.3).
_PADE_DEGREES = (3, 5, 7, 9)
_THETA = {
    3: 1.495585217958292e-2,
    5: 2.539398330063230e-1,
    7: 9.504178996162932e-1,
    9: 2.097847961257068e0,
    13: 5.371920351148152e0,
}

_MAX_CACHED_STEPS = 8


def _pade_coefficients(m: int) -> tuple[float, ...]:
    """Return the coefficients b_0..b_m of the [m/m] Padé numerator of exp.

    They are normalised so that b_m = 1, which makes them the integers
    b_j = (2m - j)! / (j! (m - j)!) tabulated by Higham (2005).
    """
    f = math.factorial
    return tuple(float(f(2 * m - j) // (f(j) * f(m - j))) for j in range(m + 1))


_PADE_B = {m: _pade_coefficients(m) for m in (*_PADE_DEGREES, 13)}


def ordered_dot(a: Sequence[float], b: Sequence[float]) -> float:
    """Return ``a · b`` summed in index order, starting from ``a[0] b[0]``.

    Parameters
    ----------
    a, b : sequence of float
        Equal lengths, or ``b`` longer (its extra entries are ignored).

    Returns
    -------
    float
        ``((a[0] b[0] + a[1] b[1]) + …)``, each product rounded, then added; 0.0 if ``a`` is
        empty. The C numerics sum the same way, so both give the same bits on any machine
        (numpy's ``@`` hands sums to the BLAS, whose order depends on the CPU).
    """
    if not a:
        return 0.0
    total = a[0] * b[0]
    for i in range(1, len(a)):
        total += a[i] * b[i]
    return total


def multiply(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Return ``A @ B`` for square matrices, each entry summed over k in increasing order."""
    n = A.shape[0]
    a, b = A.tolist(), B.tolist()
    C = [[0.0] * n for _ in range(n)]
    for i in range(n):
        row = a[i]
        for j in range(n):
            s = row[0] * b[0][j]
            for k in range(1, n):
                s += row[k] * b[k][j]
            C[i][j] = s
    return np.array(C, dtype=np.float64).reshape(n, n)


def solve(P: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Return ``P⁻¹ Q`` for square P and Q by LU with partial pivoting.

    The pivot is the first row of largest ``|P[i, k]|``; multipliers are scaled by the
    reciprocal pivot, and the triangular solves use reciprocal diagonals (the operations
    of LAPACK's getf2 + getrs, in plain index order).

    Raises
    ------
    numpy.linalg.LinAlgError
        ``Singular matrix``, if a pivot is zero.
    """
    n = P.shape[0]
    lu, x = P.tolist(), Q.tolist()
    pivot, inverse = [0] * n, [0.0] * n
    for k in range(n):
        p, best = k, abs(lu[k][k])
        for i in range(k + 1, n):
            if abs(lu[i][k]) > best:
                p, best = i, abs(lu[i][k])
        pivot[k] = p
        if lu[p][k] == 0.0:
            raise np.linalg.LinAlgError("Singular matrix")
        lu[k], lu[p] = lu[p], lu[k]
        inverse[k] = 1.0 / lu[k][k]
        pivot_row = lu[k]
        for i in range(k + 1, n):
            row = lu[i]
            factor = row[k] * inverse[k]
            row[k] = factor
            for j in range(k + 1, n):
                row[j] -= factor * pivot_row[j]
    for k in range(n):  # row interchanges of the right-hand side, in order
        x[k], x[pivot[k]] = x[pivot[k]], x[k]
    for c in range(n):
        for i in range(n):  # L y = b, unit diagonal
            for k in range(i + 1, n):
                x[k][c] -= lu[k][i] * x[i][c]
        for i in range(n - 1, -1, -1):  # U x = y
            x[i][c] *= inverse[i]
            for k in range(i):
                x[k][c] -= lu[k][i] * x[i][c]
    return np.array(x, dtype=np.float64).reshape(n, n)


def _pade_uv(M: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Return the odd part U and even part V of the [m/m] Padé numerator at M.

    The approximant is r_m(M) = (V - U)^{-1} (V + U). Element-wise sums run left to
    right, as the expressions read.
    """
    b = _PADE_B[m]
    ident = np.eye(M.shape[0])
    M2 = multiply(M, M)
    if m == 13:
        M4 = multiply(M2, M2)
        M6 = multiply(M4, M2)
        U = multiply(M, (
            multiply(M6, b[13] * M6 + b[11] * M4 + b[9] * M2)
            + b[7] * M6 + b[5] * M4 + b[3] * M2 + b[1] * ident
        ))
        V = (
            multiply(M6, b[12] * M6 + b[10] * M4 + b[8] * M2)
            + b[6] * M6 + b[4] * M4 + b[2] * M2 + b[0] * ident
        )
        return U, V
    # Low degrees: sum the even powers I, M^2, ..., M^(m-1) directly.
    power = ident
    odd = b[1] * ident
    V = b[0] * ident
    for k in range(1, (m - 1) // 2 + 1):
        power = multiply(power, M2)
        odd = odd + b[2 * k + 1] * power
        V = V + b[2 * k] * power
    return multiply(M, odd), V


def _scaling_power(x: float) -> int:
    """Smallest s ≥ 0 with x ≤ 2^s, exactly (``ceil(log2(x))`` can round near 2^s)."""
    power, s = 1.0, 0
    while power < x:
        power *= 2.0
        s += 1
    return s


def expm(M: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring with Padé approximants.

    Implements Higham's (2005) algorithm: the lowest Padé degree m in
    (3, 5, 7, 9) whose 1-norm bound θ_m admits ``M`` is used directly;
    otherwise ``M`` is scaled by 2^-s with s = max(0, ceil(log2(‖M‖₁ / θ₁₃)))
    (computed exactly), the [13/13] approximant is evaluated and the result
    squared s times. Products and the solve run in index order (module docstring).

    Parameters
    ----------
    M : numpy.ndarray, shape (n, n)
        Square real matrix with finite entries (any array-like is accepted).
        Units are those of its argument, e.g. ``A * T`` is dimensionless.

    Returns
    -------
    numpy.ndarray, shape (n, n)
        ``e^M`` as a new float64 array.

    Raises
    ------
    ValueError
        If ``M`` is not a square 2-D matrix, is complex, or has a NaN or
        infinite entry.

    References
    ----------
    N. J. Higham, "The scaling and squaring method for the matrix exponential
    revisited", SIAM J. Matrix Anal. Appl. 26(4):1179-1193, 2005.
    """
    if np.iscomplexobj(M):
        raise ValueError("expm: only real matrices are supported")
    M = np.asarray(M, dtype=np.float64)
    if M.ndim != 2 or M.shape[0] != M.shape[1]:
        raise ValueError(f"expm: expected a square matrix, got shape {M.shape}")
    if not np.isfinite(M).all():
        raise ValueError("expm: matrix has non-finite entries")
    if M.shape[0] == 0:
        return np.empty((0, 0))

    norm = float(np.abs(M).sum(axis=0).max())  # induced 1-norm (rows summed in order)
    for m in _PADE_DEGREES:
        if norm <= _THETA[m]:
            U, V = _pade_uv(M, m)
            return solve(V - U, V + U)

    s = _scaling_power(norm / _THETA[13])
    U, V = _pade_uv(M * math.ldexp(1.0, -s), 13)
    E = solve(V - U, V + U)
    for _ in range(s):
        E = multiply(E, E)
    return E


def _as_matrix(name: str, X: np.ndarray, rows: int | None = None) -> np.ndarray:
    """Return a finite float64 2-D copy of ``X``, optionally checking its row count."""
    X = np.array(X, dtype=np.float64)
    if X.ndim != 2:
        raise ValueError(f"{name} must be 2-D, got shape {X.shape}")
    if rows is not None and X.shape[0] != rows:
        raise ValueError(f"{name} must have {rows} rows, got shape {X.shape}")
    if not np.isfinite(X).all():
        raise ValueError(f"{name} has non-finite entries")
    return X


def _check_system(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Validate (A, B); a 1-D ``B`` of length n is taken as a single column."""
    A = _as_matrix("A", A)
    n = A.shape[0]
    if A.shape != (n, n):
        raise ValueError(f"A must be square, got shape {A.shape}")
    B = np.asarray(B, dtype=np.float64)
    if B.ndim == 1:
        B = B.reshape(-1, 1)
    return A, _as_matrix("B", B, rows=n)


def _check_step(T: float) -> float:
    """Return ``T`` as a float, raising ValueError unless it is finite and > 0."""
    T = float(T)
    if not (math.isfinite(T) and T > 0.0):
        raise ValueError(f"step size must be finite and > 0, got {T!r}")
    return T


def zoh_discretize(A: np.ndarray, B: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    r"""Exact zero-order-hold discretization of ``dx/dt = A x + B u``.

    Uses the identity

    .. math::
        \exp\left(\begin{bmatrix} A & B \\ 0 & 0 \end{bmatrix} T\right)
        = \begin{bmatrix} \Phi & \Gamma \\ 0 & I \end{bmatrix}.

    Parameters
    ----------
    A : numpy.ndarray, shape (n, n)
        State matrix, in 1/s.
    B : numpy.ndarray, shape (n, m) or (n,)
        Input matrix, in (state units)/(input units)/s. A 1-D ``B`` is one
        input column, shape (n, 1).
    T : float
        Hold interval, in s. Must be finite and > 0.

    Returns
    -------
    Phi : numpy.ndarray, shape (n, n)
        State transition matrix ``e^{A T}`` (dimensionless).
    Gamma : numpy.ndarray, shape (n, m)
        Input matrix ``∫₀ᵀ e^{A τ} dτ · B``, in (state units)/(input units).

    Raises
    ------
    ValueError
        If ``A`` is not square, ``B`` does not have n rows, either has
        non-finite entries, or ``T`` is not finite and positive.
    """
    A, B = _check_system(A, B)
    T = _check_step(T)
    n, m = B.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = A * T
    aug[:n, n:] = B * T
    E = expm(aug)
    return np.ascontiguousarray(E[:n, :n]), np.ascontiguousarray(E[:n, n:])


class ZOHStepper:
    """Continuous LTI system advanced exactly under a zero-order-held input.

    The model is ``dx/dt = A x + B u``, ``y = C x + D u``. Each call of
    :meth:`step` integrates it exactly over one interval of length ``h`` with
    ``u`` constant. The discrete matrices (Φ, Γ) are cached per step size, so
    a fixed-rate loop computes the matrix exponential once; the cache keeps the
    :data:`max_cached_steps` most recently added step sizes.

    Parameters
    ----------
    A : numpy.ndarray, shape (n, n)
        State matrix, in 1/s.
    B : numpy.ndarray, shape (n, m) or (n,)
        Input matrix; a 1-D ``B`` is a single input column.
    C : numpy.ndarray, shape (p, n) or (n,)
        Output matrix; a 1-D ``C`` is a single output row.
    D : numpy.ndarray, shape (p, m), optional
        Feedthrough matrix; a scalar or 1-D ``D`` is a single output row.
        Defaults to zeros.
    x0 : numpy.ndarray, shape (n,), optional
        Initial state, restored by :meth:`reset`. Defaults to zeros.

    Raises
    ------
    ValueError
        If the matrices have inconsistent shapes or non-finite entries.
    """

    max_cached_steps: int = _MAX_CACHED_STEPS

    def __init__(
        self,
        A: np.ndarray,
        B: np.ndarray,
        C: np.ndarray,
        D: np.ndarray | None = None,
        x0: np.ndarray | None = None,
    ) -> None:
        A, B = _check_system(A, B)
        n, m = B.shape
        C = np.asarray(C, dtype=np.float64)
        if C.ndim == 1:
            C = C.reshape(1, -1)
        C = _as_matrix("C", C)
        if C.shape[1] != n:
            raise ValueError(f"C must have {n} columns, got shape {C.shape}")
        p = C.shape[0]
        D = np.zeros((p, m)) if D is None else _as_matrix("D", np.atleast_2d(D))
        if D.shape != (p, m):
            raise ValueError(f"D must have shape {(p, m)}, got {D.shape}")
        for X in (A, B, C, D):
            X.flags.writeable = False  # cached (Φ, Γ) must not go stale
        self._A, self._B, self._C, self._D = A, B, C, D
        self._cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        #: (Φ, Γ) of each cached step as nested lists, for the index-order update
        self._rows: dict[float, tuple[list[list[float]], list[list[float]]]] = {}
        self._x0 = np.zeros(n) if x0 is None else self._check_state(x0)
        self._x = self._x0.copy()

    @property
    def n_states(self) -> int:
        """Number of states n."""
        return self._A.shape[0]

    @property
    def n_inputs(self) -> int:
        """Number of inputs m."""
        return self._B.shape[1]

    @property
    def n_outputs(self) -> int:
        """Number of outputs p."""
        return self._C.shape[0]

    @property
    def state(self) -> np.ndarray:
        """numpy.ndarray, shape (n,): copy of the current state."""
        return self._x.copy()

    @property
    def cached_step_sizes(self) -> tuple[float, ...]:
        """Step sizes, in s, whose (Φ, Γ) are currently cached."""
        return tuple(self._cache)

    def _check_state(self, x: np.ndarray) -> np.ndarray:
        x = np.array(x, dtype=np.float64).reshape(-1)
        if x.shape != (self.n_states,):
            raise ValueError(f"state must have {self.n_states} entries, got {x.size}")
        if not np.isfinite(x).all():
            raise ValueError("state has non-finite entries")
        return x

    def _check_input(self, u: np.ndarray | float) -> np.ndarray:
        u = np.asarray(u, dtype=np.float64)
        if u.shape != (self.n_inputs,):
            if u.ndim == 0 and self.n_inputs == 1:
                return u.reshape(1)
            raise ValueError(f"input must have shape ({self.n_inputs},), got {u.shape}")
        return u

    def _discrete(self, h: float) -> tuple[np.ndarray, np.ndarray]:
        """Return the cached (Φ, Γ) for step ``h``, computing them on a miss."""
        pair = self._cache.get(h)
        if pair is None:
            h = _check_step(h)
            Phi, Gamma = zoh_discretize(self._A, self._B, h)
            Phi.flags.writeable = False
            Gamma.flags.writeable = False
            if len(self._cache) >= self.max_cached_steps:
                oldest = next(iter(self._cache))  # evict the oldest
                del self._cache[oldest], self._rows[oldest]
            pair = self._cache[h] = (Phi, Gamma)
            self._rows[h] = (Phi.tolist(), Gamma.tolist())
        return pair

    def step(self, u: np.ndarray | float, h: float) -> np.ndarray:
        """Advance the state exactly over ``[t, t + h)`` with ``u`` held constant.

        Parameters
        ----------
        u : numpy.ndarray, shape (m,), or float
            Input held over the step, in input units; a scalar is accepted
            when m == 1. Non-finite values are not checked and propagate.
        h : float
            Step length, in s. Must be finite and > 0.

        Returns
        -------
        numpy.ndarray, shape (n,)
            The new state x(t + h), as a copy the caller may modify.

        Raises
        ------
        ValueError
            If ``u`` has the wrong shape or ``h`` is not finite and positive.
        """
        h = float(h)
        self._discrete(h)
        phi, gamma = self._rows[h]
        inputs = self._check_input(u).tolist()
        state = self._x.tolist()
        # x = Φ x + Γ u in index order: each product summed on its own, then added
        new = []
        for phi_row, gamma_row in zip(phi, gamma, strict=True):
            s = phi_row[0] * state[0]
            for j in range(1, len(state)):
                s += phi_row[j] * state[j]
            if inputs:
                g = gamma_row[0] * inputs[0]
                for j in range(1, len(inputs)):
                    g += gamma_row[j] * inputs[j]
                s += g
            new.append(s)
        self._x = np.array(new)
        return self._x.copy()

    def output(self, u: np.ndarray | float | None = None) -> np.ndarray:
        """Return the output ``y = C x + D u`` at the current state.

        Parameters
        ----------
        u : numpy.ndarray, shape (m,), or float, optional
            Current input, in input units. If omitted the feedthrough term is
            dropped, i.e. ``y = C x``.

        Returns
        -------
        numpy.ndarray, shape (p,)
            Output vector, in output units.
        """
        y = self._C @ self._x
        if u is not None:
            y += self._D @ self._check_input(u)
        return y

    def set_state(self, x: np.ndarray) -> None:
        """Overwrite the state with a copy of ``x`` (shape (n,), finite)."""
        self._x = self._check_state(x)

    def reset(self, x0: np.ndarray | None = None) -> None:
        """Reset the state to ``x0``, or to the constructor's ``x0`` if omitted.

        The (Φ, Γ) cache is kept, since the system matrices do not change.
        """
        self._x = self._x0.copy() if x0 is None else self._check_state(x0)
