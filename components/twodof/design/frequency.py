"""Frequency responses of LTI systems and the figures read off them: the one home of each.

Every frequency-domain figure of the three papers is computed here; the per-paper analysis
modules (those of :mod:`twodof.studies`) form their loops and
call these functions. Frequencies are angular, in rad/s, throughout.

Layout
------
Grids
    :func:`log_grid` (so many points per decade), :func:`unit_circle_grid` (``θ`` in
    ``[0, π]`` rad/sample for discrete systems), :func:`pole_grid` (log-spaced around the
    poles of a state matrix).
Responses
    :func:`frequency_response` — SISO python-control systems (continuous at ``s = jω``,
    discrete at ``z = e^{jωΔt}``) or a complex array passed through;
    :func:`state_space_response` — MIMO ``C (xI − A)⁻¹ B + D`` from matrices at given complex
    points, shape (k, p, m); :func:`control_response` — python-control's own evaluation
    ``sys(jω)`` (what the margin and bandwidth refinements of Pyrhönen et al. use);
    :func:`discretized_response` — a continuous system discretized by ``control.c2d`` and
    evaluated at ``z = e^{jωT}``.
Bandwidth
    :func:`bandwidth_level`, :func:`bandwidth` (one definition with its options spelt out, see
    below), :func:`system_bandwidth` (a python-control system, referenced to its DC gain),
    :func:`crossing_frequency` (first crossing of any level, Brent-refined).
Margins
    :func:`gain_margin`, :func:`phase_margin`, :func:`stability_margin`,
    :func:`min_distance_to_critical_point`.
H∞ norms
    :func:`max_singular_value` (σ_max of sampled responses), :func:`hinf_norm_on_grid`,
    :func:`hinf_norm` (dense grid then bounded refinement, no slycot),
    :func:`max_singular_values` (discrete σ_max on a θ grid, fast for one or two inputs),
    :func:`state_space_hinf_norm`, :func:`discrete_hinf_norm`, :func:`continuous_hinf_norm`
    (slycot's ``ab13dd`` checked on a grid and polished; slycot is imported only there).
Nyquist data
    :func:`nyquist_data` → :class:`NyquistData`: ``L(jω)`` on a grid, ``|1 + L|``, its
    minimum and where it occurs, and the number of encirclements of −1.

The bandwidth definition
------------------------
The bandwidth of a closed loop ``T`` is the **first** frequency of an increasing grid at which
``|T(jω)|`` drops below the level ``|T(0)|/√2`` (half power, ``drop_db=None``, the default) or
``|T(0)|·10^(−drop_db/20)`` (``drop_db=3`` gives MATLAB's ``bandwidth``: factor 0.70795
against 0.70711). The callers differ in three details, each an option of :func:`bandwidth`:

* the reference ``|T(0)|``: the first sample (default), a given value (Chen & Tsai's design
  figures take ``|T|`` three decades below the grid), or the DC gain of the system
  (:func:`system_bandwidth`, Pyrhönen et al.);
* the refinement between the bracketing samples: ``"interpolate"`` (linear in
  ``log|T|`` against ``log ω``), ``"brent"`` (root of ``|T| − level`` in ``log ω``, Chen & Tsai),
  ``"brent_linear"`` (root in ``ω``, bracket ``[0, w[0]]`` when the first sample is already
  below; Pyrhönen et al.) or ``"grid"`` (the first sample below, no refinement; the Chen & Tsai case
  analysis);
* the value when ``|T|`` never drops that low: ``nan`` (default) or ``inf`` (Pyrhönen et al.).

Gain margin and spurious crossings
----------------------------------
:func:`gain_margin` looks for the crossings of the negative real axis on the grid itself
(sign changes of ``Im L``, refined by Brent) and keeps those inside the unit circle;
``math.inf`` when there is none. ``control.stability_margins`` is not used for it: it reports
spurious finite gain margins near 1e9 rad/s for loops whose phase tends to −180° from above.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, Literal, NamedTuple

import control
import numpy as np
from scipy.optimize import brentq, minimize_scalar

__all__ = [
    "HINF_GRID",
    "FrequencyError",
    "NyquistData",
    "bandwidth",
    "bandwidth_level",
    "continuous_hinf_norm",
    "control_response",
    "crossing_frequency",
    "dc_gain",
    "discrete_hinf_norm",
    "discretized_response",
    "evaluate",
    "frequency_response",
    "gain_margin",
    "hinf_norm",
    "hinf_norm_on_grid",
    "log_grid",
    "max_singular_value",
    "max_singular_values",
    "min_distance_to_critical_point",
    "nyquist_data",
    "phase_margin",
    "pole_grid",
    "stability_margin",
    "state_space_hinf_norm",
    "state_space_response",
    "system_bandwidth",
    "unit_circle_grid",
    "winding_number",
]

Refinement = Literal["interpolate", "brent", "brent_linear", "grid"]

#: Default search grid of :func:`hinf_norm` [rad/s]: 4001 log-spaced points, 1e-4 … 1e8.
HINF_GRID: np.ndarray = np.logspace(-4, 8, 4001)


class FrequencyError(ValueError):
    """A system or a grid that a frequency-domain computation cannot take."""


# --------------------------------------------------------------------------------- grids


def log_grid(decade_lo: float, decade_hi: float, per_decade: int) -> np.ndarray:
    """Log-spaced frequencies from ``10^decade_lo`` to ``10^decade_hi``, ends included.

    Parameters
    ----------
    decade_lo, decade_hi : float
        ``log10`` of the first and last frequency [log10(rad/s)], ``decade_lo < decade_hi``.
    per_decade : int
        Points per decade (> 0).

    Returns
    -------
    ndarray, shape (round((decade_hi − decade_lo)·per_decade) + 1,)
        Increasing frequencies [rad/s] (``np.logspace``).

    Raises
    ------
    FrequencyError
        If the range is empty or ``per_decade < 1``.
    """
    if not (decade_hi > decade_lo and per_decade >= 1):
        raise FrequencyError(f"need decade_lo < decade_hi and per_decade >= 1, got "
                             f"{decade_lo}, {decade_hi}, {per_decade}")
    points = round((decade_hi - decade_lo) * per_decade) + 1
    return np.logspace(decade_lo, decade_hi, points)


def unit_circle_grid(points: int) -> np.ndarray:
    """Uniform grid of ``θ = ωΔt`` over ``[0, π]`` [rad/sample], ends included.

    Parameters
    ----------
    points : int
        Number of points (≥ 2).

    Returns
    -------
    ndarray, shape (points,)
        ``θ`` [rad/sample].
    """
    return np.linspace(0.0, math.pi, points)


def pole_grid(A: np.ndarray, points: int) -> np.ndarray:
    """Log-spaced frequencies from 1/100 of the slowest to 100× the fastest pole of ``A``.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        Continuous state matrix (n ≥ 1).
    points : int
        Number of points.

    Returns
    -------
    ndarray, shape (points,)
        [rad/s]; the lower end at least 1e-8 rad/s, the upper at least 100 rad/s.
    """
    poles = np.abs(np.linalg.eigvals(A))
    w_lo = max(float(poles.min(initial=1.0)), 1e-6) / 100
    w_hi = max(float(poles.max(initial=1.0)), 1.0) * 100
    return np.geomspace(w_lo, w_hi, points)


# ----------------------------------------------------------------------------- responses


def state_space_response(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray,
                         points: np.ndarray) -> np.ndarray:
    """``C (xI − A)⁻¹ B + D`` at complex points ``x`` (``s = jω`` or ``z = e^{jθ}``).

    Batched LU solves: as accurate as one solve per point (no eigenvector conditioning).

    Parameters
    ----------
    A, B, C, D : ndarray
        Shapes ``(n, n)``, ``(n, m)``, ``(p, n)``, ``(p, m)``.
    points : ndarray of complex, shape (k,)
        Evaluation points.

    Returns
    -------
    ndarray of complex, shape (k, p, m)
    """
    A, B, C, D = (np.asarray(x, dtype=float) for x in (A, B, C, D))
    n = A.shape[0]
    s = np.atleast_1d(points)
    if n == 0:
        return np.broadcast_to(D, (s.size, *D.shape)).astype(complex)
    M = s[:, None, None] * np.eye(n)[None] - A[None]
    return C[None] @ np.linalg.solve(M, np.broadcast_to(B, (s.size, *B.shape))) + D[None]


def _points(sys: Any, w: np.ndarray) -> np.ndarray:
    """``jω`` for a continuous system, ``e^{jωΔt}`` for a discrete one."""
    dt = getattr(sys, "dt", None)
    if dt is None or dt is False or dt == 0:
        return 1j * w
    if dt is True:
        raise FrequencyError("a discrete system without a sampling period (dt=True) has no "
                             "response at a frequency in rad/s")
    return np.exp(1j * w * float(dt))


def frequency_response(sys: Any, w: np.ndarray) -> np.ndarray:
    """Complex frequency response of a SISO LTI system, or pass a complex array through.

    Parameters
    ----------
    sys : control.TransferFunction, control.StateSpace or array_like of complex
        The system (continuous: at ``s = jω``; discrete with period ``dt`` [s]: at
        ``z = e^{jω dt}``); an array must already have shape (k,).
    w : ndarray, shape (k,)
        Frequencies [rad/s].

    Returns
    -------
    ndarray of complex, shape (k,)
        ``sys(jω)`` or ``sys(e^{jω dt})``.

    Raises
    ------
    FrequencyError
        If an array's shape is not that of ``w`` (a ``ValueError``), or a discrete system has
        no sampling period.
    """
    w = np.asarray(w, dtype=float)
    if isinstance(sys, control.TransferFunction):
        num, den = (np.asarray(x, dtype=float) for x in control.tfdata(sys)[:2])
        num, den = num.ravel(), den.ravel()
        s = _points(sys, w)
        return np.polyval(num, s) / np.polyval(den, s)
    if isinstance(sys, control.StateSpace):
        return state_space_response(sys.A, sys.B, sys.C, sys.D, _points(sys, w))[:, 0, 0]
    arr = np.asarray(sys, dtype=complex)
    if arr.shape != w.shape:
        raise FrequencyError(f"response has shape {arr.shape}, frequencies {w.shape}")
    return arr


def control_response(sys: Any, w: np.ndarray | float) -> np.ndarray:
    """python-control's own evaluation of a continuous SISO system at ``s = jω``.

    Parameters
    ----------
    sys : control.LTI
        Continuous SISO system.
    w : float or ndarray
        Frequencies [rad/s].

    Returns
    -------
    ndarray of complex, shape (k,)
        ``sys(jω)`` flattened (``k = 1`` for a scalar ``w``).
    """
    return evaluate(sys, 1j * np.asarray(w, dtype=float))


def evaluate(sys: Any, points: np.ndarray | complex) -> np.ndarray:
    """python-control's evaluation of a SISO system at arbitrary complex points.

    Parameters
    ----------
    sys : control.LTI
        SISO system.
    points : complex or ndarray of complex
        ``s`` (continuous) or ``z`` (discrete).

    Returns
    -------
    ndarray of complex, shape (k,)
        ``sys(points)`` flattened.
    """
    return np.asarray(sys(points), dtype=complex).reshape(-1)


def discretized_response(sys: Any, period: float, method: str,
                         w: np.ndarray) -> np.ndarray:
    """Response of ``sys`` discretized at ``period`` [s], at ``z = e^{jω period}``.

    Parameters
    ----------
    sys : control.LTI
        Continuous SISO system.
    period : float
        Sampling period [s].
    method : str
        Discretization of ``control.c2d`` (``"zoh"``, ``"tustin"``, …).
    w : ndarray, shape (k,)
        Frequencies [rad/s].

    Returns
    -------
    ndarray of complex, shape (k,)
        Evaluated by python-control.
    """
    return np.asarray(control.c2d(sys, period, method=method)(np.exp(1j * w * period)),
                      dtype=complex)


# ----------------------------------------------------------------------------- bandwidth


def bandwidth_level(dc: float, drop_db: float | None = None) -> float:
    """Return the level a bandwidth is measured at.

    Parameters
    ----------
    dc : float
        Reference ``|T(0)|`` [-].
    drop_db : float, optional
        Drop in dB; ``None`` is half power.

    Returns
    -------
    float
        ``|dc|/√2`` (``drop_db=None``) or ``|dc|·10^(−drop_db/20)``.
    """
    ref = abs(dc)
    return ref / math.sqrt(2.0) if drop_db is None else ref * 10.0 ** (-drop_db / 20.0)


def bandwidth(response: np.ndarray | Callable[[np.ndarray], np.ndarray], w: np.ndarray,
              dc: float | None = None, drop_db: float | None = None, *,
              refine: Refinement = "interpolate", missing: float = math.nan) -> float:
    """First frequency where ``|T|`` drops below ``|T(0)|/√2`` (or ``drop_db`` below).

    See the module docstring for the definition and its options.

    Parameters
    ----------
    response : ndarray, shape (k,), or callable
        ``T(jω)`` sampled on ``w`` (complex values are accepted and their modulus taken), or
        ``T(w)`` as a function of an array of frequencies (needed by the Brent refinements).
    w : ndarray, shape (k,)
        Increasing frequencies [rad/s]; ``w[0]`` should be well below the bandwidth.
    dc : float, optional
        ``|T(0)|``; default the magnitude at ``w[0]``.
    drop_db : float, optional
        Use the level ``|T(0)| · 10^(−drop_db/20)`` instead of ``|T(0)|/√2``.
    refine : {"interpolate", "brent", "brent_linear", "grid"}
        Between the bracketing samples: linear interpolation of ``log|T|`` against ``log ω``;
        Brent's root of ``|T| − level`` in ``log ω`` (1e-14 relative;
        :func:`crossing_frequency`, whose bracket ends at the first sample *at or* below the
        level, the others at the first one strictly below); Brent in ``ω`` (1e-13, bracket
        ``[0, w[0]]`` when ``w[0]`` is already below); or the first sample below the level.
    missing : float
        Returned when ``|T|`` never drops below the level on the grid.

    Returns
    -------
    float
        Bandwidth [rad/s]; ``w[0]`` if ``|T(w[0])|`` is already below the level (except
        with ``"brent_linear"``).

    Raises
    ------
    FrequencyError
        If a Brent refinement is asked for sampled data.
    """
    w = np.asarray(w, dtype=float)
    func = response if callable(response) else None
    if func is None and refine in ("brent", "brent_linear"):
        raise FrequencyError(f"refine={refine!r} needs the response as a function")
    if refine == "brent" and func is not None:
        ref = abs(func(w[:1])[0]) if dc is None else dc
        value = crossing_frequency(func, w, bandwidth_level(ref, drop_db))
        return missing if math.isnan(value) else value
    mag = np.abs(np.asarray(func(w) if func is not None else response))
    level = bandwidth_level(mag[0] if dc is None else dc, drop_db)
    idx = np.flatnonzero(mag < level)
    if idx.size == 0:
        return missing
    k = int(idx[0])
    if refine == "brent_linear" and func is not None:
        w_lo = w[k - 1] if k > 0 else 0.0
        return float(brentq(lambda x: abs(func(np.array([x]))[0]) - level, w_lo, w[k],
                            xtol=1e-13, rtol=1e-13))
    if k == 0 or refine == "grid":
        return float(w[k])
    x0, x1 = np.log(w[k - 1]), np.log(w[k])
    y0, y1 = np.log(mag[k - 1]), np.log(mag[k])
    x = x0 + (np.log(level) - y0) * (x1 - x0) / (y1 - y0)
    return float(np.exp(x))


def dc_gain(sys: Any) -> float:
    """``|H(0)|`` of a SISO python-control system (inf with an integrator)."""
    return abs(complex(np.asarray(control.dcgain(sys)).item()))


def system_bandwidth(H: Any, w: np.ndarray, drop_db: float | None = None) -> float:
    """Bandwidth of a python-control system, referenced to its DC gain (Pyrhönen et al.).

    Parameters
    ----------
    H : control.LTI
        Continuous SISO system.
    w : ndarray, shape (k,)
        Increasing search grid [rad/s].
    drop_db : float, optional
        As :func:`bandwidth` (default half power).

    Returns
    -------
    float
        [rad/s], Brent-refined in ``ω`` (:func:`bandwidth` with ``refine="brent_linear"``);
        NaN if ``|H(0)|`` is zero or infinite, ``math.inf`` if ``|H|`` never falls below the
        level on ``w``.
    """
    h0 = dc_gain(H)
    if not (math.isfinite(h0) and h0 > 0.0):
        return math.nan
    return bandwidth(lambda x: control_response(H, x), w, h0, drop_db,
                     refine="brent_linear", missing=math.inf)


def crossing_frequency(func: Callable[[np.ndarray], np.ndarray], w: np.ndarray,
                       level: float, direction: str = "below") -> float:
    """First frequency of a grid where ``|func(ω)|`` crosses ``level``, refined by Brent.

    Parameters
    ----------
    func : callable
        ``func(w)`` → complex or real array of shape (k,).
    w : ndarray, shape (k,)
        Increasing frequencies [rad/s].
    level : float
        Threshold on the magnitude.
    direction : {"below", "above"}
        Find where ``|func|`` first drops below (or rises above) ``level``.

    Returns
    -------
    float
        The crossing [rad/s] (Brent on ``log ω`` to 1e-12 relative); ``nan`` if none on the
        grid, ``w[0]`` if the condition already holds there.
    """
    w = np.asarray(w, dtype=float)
    sign = 1.0 if direction == "below" else -1.0
    g = sign * (np.abs(func(w)) - level)  # > 0 before the crossing, ≤ 0 after
    idx = np.flatnonzero(g <= 0.0)
    if idx.size == 0:
        return float("nan")
    k = int(idx[0])
    if k == 0:
        return float(w[0])

    def h(x: float) -> float:
        return float(sign * (np.abs(func(np.array([10.0**x])))[0] - level))

    x = brentq(h, np.log10(w[k - 1]), np.log10(w[k]), xtol=1e-14, rtol=1e-14)
    return float(10.0**x)


# ------------------------------------------------------------------------------- margins


def gain_margin(L: Any, w: np.ndarray, Lw: np.ndarray | None = None) -> float:
    """Upper gain margin from the negative-real-axis crossings of ``L(jω)`` on ``w``.

    A crossing is a sign change (or zero) of ``Im L`` between neighbouring grid points with
    ``Re L < 0``, refined by ``brentq``. The margin is the smallest ``1/|L|`` over the
    crossings with ``|L| < 1``; ``math.inf`` if there is none (the Nyquist curve never crosses
    the negative real axis inside the grid, or only outside the unit circle).

    Parameters
    ----------
    L : control.LTI
        Continuous SISO loop transfer (negative feedback).
    w : ndarray, shape (k,)
        Increasing grid [rad/s].
    Lw : ndarray of complex, shape (k,), optional
        ``L(jω)`` on ``w`` if already computed (:func:`control_response`).

    Returns
    -------
    float
        Gain margin [ratio].
    """
    Lw = control_response(L, w) if Lw is None else Lw
    im = Lw.imag
    idx = np.flatnonzero((np.sign(im[:-1]) != np.sign(im[1:])) | (im[:-1] == 0.0))
    margins = []
    for i in idx:
        if im[i] == 0.0:
            w_pc = w[i]
        else:
            w_pc = brentq(lambda x: float(control_response(L, x)[0].imag), w[i], w[i + 1],
                          xtol=1e-12, rtol=1e-12)
        value = control_response(L, w_pc)[0]
        if value.real < 0.0 and abs(value) < 1.0:
            margins.append(1.0 / abs(value))
    return min(margins) if margins else math.inf


def phase_margin(L: Any) -> tuple[float, float]:
    """Phase margin and gain crossover of a loop transfer (``control.stability_margins``).

    Parameters
    ----------
    L : control.LTI
        SISO loop transfer (negative feedback).

    Returns
    -------
    phase_margin : float
        [deg]; NaN (or inf, as python-control reports it) if ``|L|`` never crosses 1.
    crossover : float
        Gain crossover frequency [rad/s] belonging to it.
    """
    _, pm, _, _, wc, _ = control.stability_margins(L)
    return float(pm), float(wc)


def min_distance_to_critical_point(L: Any, w: np.ndarray,
                                   Lw: np.ndarray | None = None) -> tuple[float, float]:
    """``min_ω |1 + L(jω)|`` and where it occurs, refined in ``log ω``.

    The grid minimum, then a bounded scalar minimization over the two neighbouring grid
    intervals (``xatol`` 1e-12 in ``ln ω``); the better of the two is returned.

    Parameters
    ----------
    L : control.LTI
        Continuous SISO loop transfer.
    w : ndarray, shape (k,)
        Increasing grid [rad/s], ``w[0] > 0``.
    Lw : ndarray of complex, shape (k,), optional
        ``L(jω)`` on ``w`` if already computed (:func:`control_response`).

    Returns
    -------
    distance : float
        ``min |1 + L|`` [-] (``1/max|S|``).
    w_min : float
        Its frequency [rad/s].
    """
    Lw = control_response(L, w) if Lw is None else Lw
    distance = np.abs(1.0 + Lw)
    i = int(np.argmin(distance))
    lo, hi = np.log(w[max(i - 1, 0)]), np.log(w[min(i + 1, w.size - 1)])
    best, w_best = float(distance[i]), float(w[i])
    if hi > lo:
        res = minimize_scalar(lambda t: float(abs(1.0 + control_response(L, math.exp(t))[0])),
                              bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-12})
        if float(res.fun) < best:
            best, w_best = float(res.fun), math.exp(float(res.x))
    return best, w_best


def stability_margin(L: Any, w: np.ndarray, Lw: np.ndarray | None = None) -> float:
    """``min_ω |1 + L(jω)|`` on ``w``, locally refined (:func:`min_distance_to_critical_point`).

    Parameters
    ----------
    L : control.LTI
        Continuous SISO loop transfer.
    w : ndarray, shape (k,)
        Increasing grid [rad/s].
    Lw : ndarray of complex, shape (k,), optional
        ``L(jω)`` on ``w`` if already computed.

    Returns
    -------
    float
        Stability margin [-].
    """
    return min_distance_to_critical_point(L, w, Lw)[0]


# ------------------------------------------------------------------------------ H∞ norms


def max_singular_value(response: np.ndarray) -> np.ndarray:
    """``σ_max`` of each sample of a frequency response.

    Parameters
    ----------
    response : ndarray of complex, shape (k,) or (k, p, m)
        SISO samples or matrices.

    Returns
    -------
    ndarray, shape (k,)
        ``|r|`` (SISO) or the spectral norm of each matrix [-].
    """
    r = np.asarray(response)
    return np.abs(r) if r.ndim == 1 else np.linalg.norm(r, ord=2, axis=(1, 2))


def hinf_norm_on_grid(response: np.ndarray, w: np.ndarray) -> tuple[float, float]:
    """Peak gain of a sampled frequency response.

    Parameters
    ----------
    response : ndarray of complex, shape (k,) or (k, p, m)
        Frequency response samples.
    w : ndarray, shape (k,)
        Their frequencies [rad/s].

    Returns
    -------
    peak : float
        ``max_k σ_max(response[k])``.
    w_peak : float
        Frequency of the peak [rad/s].
    """
    sig = max_singular_value(response)
    k = int(np.argmax(sig))
    return float(sig[k]), float(np.asarray(w)[k])


def hinf_norm(func: Callable[[np.ndarray], np.ndarray], w: np.ndarray | None = None,
              xatol: float = 1e-10) -> tuple[float, float]:
    """H∞ norm of a stable system from its frequency response: dense grid, then refinement.

    Parameters
    ----------
    func : callable
        ``func(w)`` returns the response at frequencies ``w`` [rad/s], shape (k,) or
        (k, p, m).
    w : ndarray, shape (k,), optional
        Search grid [rad/s] (default :data:`HINF_GRID`, 4001 points from 1e-4 to 1e8 rad/s,
        log spaced). The norm is not searched beyond it; ``ω = 0`` is checked separately.
    xatol : float
        Tolerance on ``log10 ω`` of the refined peak.

    Returns
    -------
    norm : float
        ``sup_ω σ_max`` [-] (relative accuracy ~1e-9 for an isolated smooth peak).
    w_peak : float
        Its frequency [rad/s] (0 if the supremum is at DC).
    """
    w = HINF_GRID if w is None else np.asarray(w, dtype=float)

    def sigma(wv: np.ndarray) -> np.ndarray:
        return max_singular_value(func(np.atleast_1d(wv)))

    sig = sigma(w)
    k = int(np.argmax(sig))
    best, w_best = float(sig[k]), float(w[k])
    lw = np.log10(w)
    lo, hi = lw[max(k - 1, 0)], lw[min(k + 1, len(w) - 1)]
    if hi > lo:
        res = minimize_scalar(lambda x: -sigma(np.array([10.0**x]))[0], bounds=(lo, hi),
                              method="bounded", options={"xatol": xatol})
        if -res.fun > best:
            best, w_best = float(-res.fun), float(10.0**res.x)
    with np.errstate(divide="ignore", invalid="ignore"):
        dc = float(sigma(np.array([0.0]))[0])  # inf/nan with an integrator: skipped
    if np.isfinite(dc) and dc > best:
        best, w_best = dc, 0.0
    return best, w_best


def max_singular_values(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray,
                        theta: np.ndarray) -> np.ndarray:
    """Return ``σ_max(C (e^{jθ} − A)⁻¹ B + D)`` of a discrete system on a frequency grid.

    The largest eigenvalue of the small Gram matrix ``GᴴG`` (``n_w × n_w``) in closed form
    for one or two inputs (the hot path of the K2 synthesis), by ``eigvalsh`` otherwise.

    Parameters
    ----------
    A, B, C, D : ndarray
        Shapes ``(n, n)``, ``(n, m)``, ``(p, n)``, ``(p, m)``.
    theta : ndarray, shape (k,)
        Frequencies [rad/sample].

    Returns
    -------
    ndarray, shape (k,)
        Gains [-].
    """
    n = A.shape[0]
    z = np.exp(1j * theta)[:, None, None]
    G = C @ np.linalg.solve(z * np.eye(n) - A, np.broadcast_to(B, (len(theta), *B.shape))) + D
    if G.shape[2] == 1:
        return np.sqrt(np.sum(np.abs(G[:, :, 0]) ** 2, axis=1))
    if G.shape[2] == 2:
        a = np.sum(np.abs(G[:, :, 0]) ** 2, axis=1)
        c = np.sum(np.abs(G[:, :, 1]) ** 2, axis=1)
        b = np.abs(np.sum(np.conj(G[:, :, 0]) * G[:, :, 1], axis=1))
        return np.sqrt((a + c) / 2 + np.sqrt(((a - c) / 2) ** 2 + b**2))
    H = np.conj(np.swapaxes(G, 1, 2))
    gram = G @ H if G.shape[1] < G.shape[2] else H @ G  # the smaller of GGᴴ and GᴴG
    return np.sqrt(np.clip(np.linalg.eigvalsh(gram)[:, -1], 0.0, None))


def state_space_hinf_norm(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray,
                          dt: float | None = None, tol: float = 1e-10) -> tuple[float, float]:
    """H∞ norm of a stable state-space system: slycot's ``ab13dd``, checked on a grid.

    ``ab13dd`` (Bruinsma–Steinbuch two-step algorithm, run with equilibration) alone can stop
    short of the maximum: by ~1e-7 (relative) on flat peaks, and by 4e-4 on the near-flat
    responses that an H∞ optimization leaves (measured on the synthesized K2 of She, Xin &
    Ohyama's arm: 1.25231 at 25.9 rad/s against 1.25275 at 98.3 rad/s). So the gain is also
    evaluated on a grid (:func:`unit_circle_grid` for discrete systems, :func:`pole_grid` for
    continuous ones; 2048 points, or 256 when both the inputs and the outputs number more
    than 4, as in fast sampling, where each point costs an eigenvalue problem), and the best
    of the two
    candidates is polished by a local 1-D maximization of ``σ_max`` over the neighbouring
    grid interval (±0.01 rad/sample or ±1 % around ab13dd's own peak). All candidates are
    gains at a frequency, so the largest is the best estimate.

    Parameters
    ----------
    A, B, C, D : ndarray
        Shapes ``(n, n)``, ``(n, m)``, ``(p, n)``, ``(p, m)``; ``A`` Hurwitz (continuous) or
        Schur stable (discrete).
    dt : float, optional
        Sampling period [s] of a discrete system; ``None`` for a continuous one.
    tol : float
        Relative accuracy of ``ab13dd``.

    Returns
    -------
    gain : float
        ``sup σ_max`` [-] (0 without inputs or outputs).
    omega : float
        Peak frequency [rad/s] (in ``[0, π/dt]`` for a discrete system).

    Raises
    ------
    ImportError
        Without slycot (the test extra brings it).
    """
    import slycot  # type: ignore[import-untyped]  # optional: only these norms need it

    A, B, C, D = (np.asarray(x, dtype=float) for x in (A, B, C, D))
    discrete = dt is not None
    scale = float(dt) if dt is not None else 1.0
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    if m == 0 or p == 0:
        return 0.0, 0.0
    jobd = "D" if np.any(D != 0) else "Z"
    gain, f = slycot.ab13dd("D" if discrete else "C", "I", "S", jobd, n, m, p, A, np.eye(n),
                            B, C, D, tol)
    gain, f = float(gain), float(f)

    def sigma(x: float) -> float:
        s = complex(np.exp(1j * x)) if discrete else 1j * x
        G = C @ np.linalg.solve(s * np.eye(n) - A, B) + D
        return float(np.linalg.svd(G, compute_uv=False)[0])

    if not n:
        return gain, f / scale
    points = 2048 if min(m, p) <= 4 else 256
    if discrete:
        grid = unit_circle_grid(points)
        gains = max_singular_values(A, B, C, D, grid)
    else:
        grid = pole_grid(A, points)
        gains = np.array([sigma(w) for w in grid])
    k = int(np.argmax(gains))
    windows = [(grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)])]
    windows.append((max(f - 0.01, 0.0), min(f + 0.01, math.pi)) if discrete
                   else (0.99 * f, 1.01 * f + 1e-9))
    if gains[k] > gain:
        gain, f = float(gains[k]), float(grid[k])
    for lo, hi in windows:
        if hi > lo:
            best = minimize_scalar(lambda x: -sigma(x), bounds=(lo, hi), method="bounded",
                                   options={"xatol": 1e-12 * max(1.0, hi)})
            if -best.fun > gain:
                gain, f = float(-best.fun), float(best.x)
    return gain, f / scale


def discrete_hinf_norm(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray,
                       dt: float, tol: float = 1e-10) -> tuple[float, float]:
    """Return the H∞ norm of a discrete system and its peak frequency (slycot ``ab13dd``).

    :func:`state_space_hinf_norm` with a sampling period.

    Parameters
    ----------
    A, B, C, D : ndarray
        Shapes ``(n, n)``, ``(n, m)``, ``(p, n)``, ``(p, m)``; ``A`` Schur stable.
    dt : float
        Sampling period [s].
    tol : float
        Relative accuracy of ``ab13dd``.

    Returns
    -------
    gain : float
        ``sup_θ σ_max(C (e^{jθ} − A)⁻¹ B + D)`` [-].
    omega : float
        Peak frequency ``θ/dt`` [rad/s], in ``[0, π/dt]``.
    """
    return state_space_hinf_norm(A, B, C, D, dt, tol)


def continuous_hinf_norm(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray | None = None,
                         tol: float = 1e-10) -> tuple[float, float]:
    """Return the H∞ norm of a continuous system and its peak frequency (slycot ``ab13dd``).

    Parameters
    ----------
    A, B, C : ndarray
        Shapes ``(n, n)``, ``(n, m)``, ``(p, n)``; ``A`` Hurwitz.
    D : ndarray, shape (p, m), optional
        Zero by default.
    tol : float
        Relative accuracy.

    Returns
    -------
    gain : float
        ``sup_ω σ_max(C (jω − A)⁻¹ B + D)`` [-].
    omega : float
        Peak frequency [rad/s].
    """
    D = np.zeros((C.shape[0], B.shape[1])) if D is None else D
    return state_space_hinf_norm(A, B, C, D, None, tol)


# -------------------------------------------------------------------------------- Nyquist


class NyquistData(NamedTuple):
    """The Nyquist curve of a loop transfer on a grid, and the figures read off it.

    Attributes
    ----------
    frequency : ndarray, shape (k,)
        [rad/s] Increasing grid, ``ω > 0``.
    response : ndarray of complex, shape (k,)
        ``L(jω)`` [-]; the curve for ``ω < 0`` is its complex conjugate.
    distance : ndarray, shape (k,)
        ``|1 + L(jω)|`` [-], the distance of the curve to the critical point −1.
    min_distance : float
        ``min_ω |1 + L(jω)|`` [-], refined between grid points: the stability margin
        ``1/max|S|`` (:func:`stability_margin`).
    w_min_distance : float
        [rad/s] Where it occurs.
    point_min_distance : complex
        ``L`` there [-].
    encirclements : int
        Clockwise encirclements of −1 by the closed contour (:func:`nyquist_data`); by the
        Nyquist criterion, the number of unstable closed-loop poles minus that of the
        unstable open-loop poles.
    """

    frequency: np.ndarray
    response: np.ndarray
    distance: np.ndarray
    min_distance: float
    w_min_distance: float
    point_min_distance: complex
    encirclements: int


def winding_number(curve: np.ndarray, point: complex = -1.0) -> int:
    """Clockwise windings of a closed sampled curve around a point.

    Parameters
    ----------
    curve : ndarray of complex, shape (k,)
        Samples of a closed curve (the last sample is joined to the first).
    point : complex
        The point encircled.

    Returns
    -------
    int
        Net clockwise turns (counter-clockwise turns count negative).

    Raises
    ------
    FrequencyError
        If the curve passes through the point or two consecutive samples are more than
        ``π/2`` apart as seen from it (too coarse to tell the turning direction).
    """
    d = np.asarray(curve, dtype=complex) - point
    if np.any(d == 0):
        raise FrequencyError("the curve passes through the point")
    steps = np.angle(np.roll(d, -1) / d)  # in (−π, π]
    if np.max(np.abs(steps)) > math.pi / 2:
        raise FrequencyError("the curve is sampled too coarsely around the point "
                             f"(a step of {np.max(np.abs(steps)):.3g} rad)")
    return -round(float(np.sum(steps)) / (2 * math.pi))


def nyquist_data(L: Any, w: np.ndarray, arc_points: int = 721) -> NyquistData:
    """Nyquist curve, distance to −1 and encirclement count of a continuous loop transfer.

    The closed contour is the boundary of the right half annulus
    ``w[0] < |s| < w[-1]``, ``Re s > 0``, traversed clockwise: ``s = jω`` up the grid, the
    large arc ``s = w[-1] e^{jφ}`` (φ from π/2 to −π/2), ``s = jω`` for ``ω`` from
    ``−w[-1]`` to ``−w[0]``, and the small arc ``s = w[0] e^{jφ}`` (φ from −π/2 to π/2),
    which indents the poles at the origin. Its image under ``1 + L`` winds around 0 as many
    times, clockwise, as ``1 + L`` has zeros minus poles inside: the count of the Nyquist
    criterion, as long as every right-half-plane pole of the loop and of the closed loop lies
    in the annulus and no pole sits on the imaginary axis away from the origin.

    Parameters
    ----------
    L : control.LTI
        Continuous SISO loop transfer (negative feedback, ``S = 1/(1 + L)``).
    w : ndarray, shape (k,)
        Increasing grid [rad/s], ``w[0] > 0``; dense enough that the curve turns by less
        than π/2 around −1 between neighbouring samples.
    arc_points : int
        Samples on each of the two arcs.

    Returns
    -------
    NyquistData
        Plain numpy arrays and floats; ``response`` and ``min_distance`` are computed with
        :func:`control_response`, so ``min_distance`` equals :func:`stability_margin`.

    Raises
    ------
    FrequencyError
        For a discrete loop, a grid not positive and increasing, or a contour too coarse to
        count the encirclements (:func:`winding_number`).
    """
    if getattr(L, "dt", None) not in (None, 0):
        raise FrequencyError("nyquist_data takes continuous-time loops")
    w = np.asarray(w, dtype=float)
    if w.ndim != 1 or w.size < 2 or w[0] <= 0 or np.any(np.diff(w) <= 0):
        raise FrequencyError("the grid must be positive and increasing")
    Lw = control_response(L, w)
    distance, w_min = min_distance_to_critical_point(L, w, Lw)
    phi = np.linspace(math.pi / 2, -math.pi / 2, arc_points)[1:-1]
    large = evaluate(L, w[-1] * np.exp(1j * phi))
    small = evaluate(L, w[0] * np.exp(1j * phi[::-1]))
    contour = np.concatenate([Lw, large, np.conj(Lw[::-1]), small])
    return NyquistData(
        frequency=w, response=Lw, distance=np.abs(1.0 + Lw), min_distance=distance,
        w_min_distance=w_min, point_min_distance=complex(control_response(L, w_min)[0]),
        encirclements=winding_number(contour, -1.0))
