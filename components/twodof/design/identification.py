"""Low-order models of a plant fitted to one sampled test response, with structure selection.

Four structures, each with an optional dead time ``L`` on the input (``u_L(t) = u(t − L)``):

==================  ==============================================  =====================
structure           model                                           datum ``y_eq``
==================  ==============================================  =====================
``integrator``      ``y' = b u_L``                                  initial output
``first_order``     ``y' = a0 (y − y_eq) + b u_L``                  fitted (rest output)
``integrator_lag``  ``y'' = a1 y' + b u_L``                         initial output
``second_order``    ``y'' = a1 y' + a0 (y − y_eq) + b u_L``         fitted (rest output)
==================  ==============================================  =====================

An integrating plant has no rest output: its datum is where the test starts (a sensor
offset shows up there), and ``a0 ≡ 0``. The fit is *output error*: the model, discretized
exactly for the input held over each sample (ZOH), is simulated from the test's initial
output and its parameters (and the initial speed of a second-order model) are adjusted by
nonlinear least squares, starting from an equation-error estimate with central differences.
Quality is the normalized fit ``100 (1 − ‖y − ŷ‖ / ‖y − mean y‖)`` [%] (MATLAB's ``compare``).
:func:`identify_structure` fits every structure and keeps the simplest whose error is
within a factor of the best one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import expm
from scipy.optimize import least_squares
from scipy.signal import lfilter

from twodof.choices import STRUCTURES

__all__ = ["STRUCTURES", "IdentificationError", "PlantModel", "fit_structure",
           "identify_structure", "simulate_model"]

_ORDER = {"integrator": 1, "first_order": 1, "integrator_lag": 2, "second_order": 2}
_INTEGRATING = {"integrator", "integrator_lag"}
#: a simpler structure is kept if its output error is at most this factor of the best one's
_SIMPLER_FACTOR = 1.5
#: ... plus this fraction of the response's spread (numerical noise of exact fits)
_SIMPLER_FLOOR = 1e-6


class Unit(Protocol):
    """A unit as an FMU defines it (:class:`twodof.cosim.unit_conversion.UnitDefinition`)."""

    @property
    def name(self) -> str:
        """As the model description spells it."""
        ...

    @property
    def exponents(self) -> tuple[int, ...]:
        """Exponents of the eight SI base units."""
        ...

    @property
    def factor(self) -> float:
        """``value_SI = factor · value + offset``."""
        ...

    @property
    def offset(self) -> float:
        """See :attr:`factor`."""
        ...

    @property
    def dimension(self) -> str:
        """The base units as text."""
        ...


class IdentificationError(ValueError):
    """The test response does not give a usable model (one line saying why)."""


@dataclass(frozen=True)
class PlantModel:
    """A fitted low-order plant model (see the module docstring for the structures).

    Attributes
    ----------
    structure : str
        One of :data:`~twodof.choices.STRUCTURES`.
    a0 : float
        [1/s] (first order) or [1/s²] (second order); 0 for an integrating structure.
    a1 : float
        [1/s]; 0 for a first-order structure.
    b : float
        Input gain [unit of y / (unit of u · s^order)].
    y_eq : float
        Datum [unit of y]: rest output with zero input, or the initial output of an
        integrating plant.
    delay : float
        Input dead time ``L`` [s].
    v0 : float
        Initial ``y'`` of the test [unit of y / s] (second order; 0 otherwise).
    fit : float
        Normalized fit of the simulated response [%] (100 is exact).
    rms_error : float
        RMS of ``y − ŷ`` [unit of y].
    y_unit, u_unit : str or None
        Units the coefficients are in.
    """

    structure: str
    a0: float
    a1: float
    b: float
    y_eq: float
    delay: float = 0.0
    v0: float = 0.0
    fit: float = math.nan
    rms_error: float = math.nan
    y_unit: str | None = None
    u_unit: str | None = None

    @property
    def order(self) -> int:
        """Number of states (1 or 2)."""
        return _ORDER[self.structure]

    @property
    def integrating(self) -> bool:
        """Whether the plant integrates its input (no rest output, ``a0 = 0``)."""
        return self.structure in _INTEGRATING

    def state_space(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``A`` (n, n), ``B`` (n, 1), ``C`` (1, n) for ``x = [y − y_eq(, y')]``."""
        if self.order == 1:
            return np.array([[self.a0]]), np.array([[self.b]]), np.array([[1.0]])
        return (np.array([[0.0, 1.0], [self.a0, self.a1]]), np.array([[0.0], [self.b]]),
                np.array([[1.0, 0.0]]))

    @property
    def poles(self) -> np.ndarray:
        """Eigenvalues of ``A`` [1/s]."""
        return np.linalg.eigvals(self.state_space()[0])

    @property
    def natural_frequency(self) -> float:
        """``sqrt(−a0)`` [rad/s] of a stable second-order model, else nan."""
        return math.sqrt(-self.a0) if self.order == 2 and self.a0 < 0 else math.nan

    @property
    def damping_ratio(self) -> float:
        """``−a1 / (2 sqrt(−a0))`` of a stable second-order model, else nan."""
        w = self.natural_frequency
        return -self.a1 / (2.0 * w) if math.isfinite(w) else math.nan

    @property
    def static_gain(self) -> float:
        """``(y − y_eq)/u`` at rest, ``−b/a0``, for a stable type-0 model, else nan."""
        return -self.b / self.a0 if not self.integrating and self.a0 < 0 else math.nan

    @property
    def time_constant(self) -> float:
        """[s] Slowest stable real pole's ``1/|p|`` (the lag of an integrator-lag), or nan."""
        if self.structure == "first_order":
            return -1.0 / self.a0 if self.a0 < 0 else math.nan
        if self.structure == "integrator_lag":
            return -1.0 / self.a1 if self.a1 < 0 else math.nan
        return math.nan

    def to_si(self, y_unit: Unit | None, u_unit: Unit | None) -> PlantModel:
        """Return the same model with ``y`` and ``u`` in the SI units of their dimensions.

        ``y_SI = f_y y + o_y`` and ``u_SI = f_u u + o_u``: the poles do not change, ``b``
        becomes ``b f_y / f_u``, the datum ``f_y y_eq + o_y`` and the initial speed
        ``f_y v0``. An input unit with an offset would add a bias; it is refused. A unit
        left undefined (``None``) is kept as it is.
        """
        fy = y_unit.factor if y_unit else 1.0
        oy = y_unit.offset if y_unit else 0.0
        fu = u_unit.factor if u_unit else 1.0
        if u_unit and u_unit.offset != 0.0:
            raise IdentificationError(f"input unit {u_unit.name!r} has an offset; a model "
                                      f"in SI would need an input bias")
        return replace(self, b=self.b * fy / fu, y_eq=fy * self.y_eq + oy, v0=fy * self.v0,
                       rms_error=fy * self.rms_error,
                       y_unit=_si_name(y_unit) if y_unit else self.y_unit,
                       u_unit=_si_name(u_unit) if u_unit else self.u_unit)


def _si_name(unit: Unit) -> str:
    """Name the SI unit of a unit's dimension (``rad``, ``rad/s``, ``V``, or exponents)."""
    known: dict[tuple[int, ...], str] = {
             (0, 0, 0, 0, 0, 0, 0, 1): "rad", (0, 0, -1, 0, 0, 0, 0, 1): "rad/s",
             (1, 2, -3, -1, 0, 0, 0, 0): "V", (0, 1, 0, 0, 0, 0, 0, 0): "m",
             (1, 1, -2, 0, 0, 0, 0, 0): "N", (1, 2, -2, 0, 0, 0, 0, 0): "N.m",
             (0, 0, 0, 1, 0, 0, 0, 0): "A", (0, 0, 0, 0, 1, 0, 0, 0): "K",
             (0, 0, 0, 0, 0, 0, 0, 0): "1", (0, 1, -1, 0, 0, 0, 0, 0): "m/s"}
    return known.get(unit.exponents, unit.dimension)


# -- simulation ----------------------------------------------------------------------------------


def _zoh(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n:] = A * h, B * h
    E = expm(M)
    return E[:n, :n], E[:n, n:]


def _delayed(u: np.ndarray, samples: int) -> np.ndarray:
    if samples <= 0:
        return u
    return np.concatenate([np.zeros(samples), u[:-samples]]) if samples < u.size \
        else np.zeros_like(u)


def _numerator(Ad: np.ndarray, b: np.ndarray, c: np.ndarray,
               den: Sequence[float]) -> list[float]:
    """Numerator of ``c (zI − Ad)⁻¹ b`` over ``den`` (order 1 or 2), from Markov parameters."""
    h1 = float(c @ b)
    if len(den) == 2:
        return [0.0, h1]
    h2 = float(c @ Ad @ b)
    return [0.0, h1, h2 + den[1] * h1]


def simulate_model(model: PlantModel, u: ArrayLike, h: float, y0: float) -> np.ndarray:
    """Output of ``model`` at ``t_k = k h`` for the input ``u[k]`` held over ``[t_k, t_k+1)``.

    Parameters
    ----------
    model : PlantModel
        The model; its delay is rounded to whole samples of ``h``.
    u : array_like, shape (N,)
        Input, zero before ``t_0``.
    h : float
        [s] Sample period.
    y0 : float
        Output at ``t_0`` [unit of y]; the initial speed is ``model.v0``.

    Returns
    -------
    ndarray, shape (N,)
        ``ŷ[k]``.
    """
    u = np.asarray(u, dtype=float).ravel()
    A, B, C = model.state_space()
    x0 = np.array([y0 - model.y_eq] + ([model.v0] if model.order == 2 else []))
    Ad, Bd = _zoh(A, B, h)
    den = [1.0, -Ad[0, 0]] if model.order == 1 else [1.0, -np.trace(Ad), np.linalg.det(Ad)]
    forced = lfilter(_numerator(Ad, Bd[:, 0], C[0], den), den,
                     _delayed(u, round(model.delay / h)))
    impulse = np.zeros(u.size + 1)
    impulse[0] = 1.0
    free = lfilter(_numerator(Ad, x0, C[0], den), den, impulse)[1:]
    return model.y_eq + forced + free


# -- fitting -------------------------------------------------------------------------------------


def _equation_error(structure: str, h: float, u: np.ndarray, y: np.ndarray,
                    d: int) -> tuple[np.ndarray, float]:
    """Linear least-squares coefficients from central differences, and their residual."""
    ud = _delayed(u, d)
    ydot = (y[2:] - y[:-2]) / (2 * h)
    # the centred difference at t_k spans [t_k-1, t_k+1): the inputs held over both halves
    u_mid = 0.5 * (ud[:-2] + ud[1:-1])
    ym = y[1:-1]
    if _ORDER[structure] == 1:
        target = ydot
        columns = {"integrator": [u_mid], "first_order": [ym, u_mid, np.ones_like(ym)]}
    else:
        target = (y[2:] - 2 * ym + y[:-2]) / h**2
        columns = {"integrator_lag": [ydot, u_mid],
                   "second_order": [ydot, ym, u_mid, np.ones_like(ym)]}
    X = np.column_stack(columns[structure])
    coef, *_ = np.linalg.lstsq(X, target, rcond=None)
    return coef, float(np.sum((X @ coef - target) ** 2))


def _from_coefficients(structure: str, coef: np.ndarray, y0: float, v0: float) -> PlantModel:
    if structure == "integrator":
        return PlantModel(structure, 0.0, 0.0, float(coef[0]), y0)
    if structure == "first_order":
        a0, b, c = (float(v) for v in coef)
        return PlantModel(structure, a0, 0.0, b, -c / a0 if a0 != 0 else y0)
    if structure == "integrator_lag":
        a1, b = (float(v) for v in coef)
        return PlantModel(structure, 0.0, a1, b, y0, v0=v0)
    a1, a0, b, c = (float(v) for v in coef)
    return PlantModel(structure, a0, a1, b, -c / a0 if a0 != 0 else y0, v0=v0)


#: the coefficients the output-error fit adjusts, per structure
_FREE = {"integrator": ("b",), "first_order": ("a0", "b", "y_eq"),
         "integrator_lag": ("a1", "b", "v0"), "second_order": ("a0", "a1", "b", "y_eq", "v0")}


def _free_parameters(model: PlantModel) -> list[float]:
    return [getattr(model, n) for n in _FREE[model.structure]]


def _with_parameters(model: PlantModel, p: Sequence[float] | np.ndarray) -> PlantModel:
    values: dict[str, Any] = {n: float(v)
                              for n, v in zip(_FREE[model.structure], p, strict=True)}
    return replace(model, **values)


def _checked(t: ArrayLike, u: ArrayLike, y: ArrayLike) -> tuple[float, np.ndarray, np.ndarray]:
    t, u, y = (np.asarray(x, dtype=float).ravel() for x in (t, u, y))
    if not (t.size == u.size == y.size) or t.size < 8:
        raise IdentificationError("t, u and y need the same length, at least 8 samples")
    if not (np.isfinite(t).all() and np.isfinite(u).all() and np.isfinite(y).all()):
        raise IdentificationError("the response contains non-finite values")
    h = float((t[-1] - t[0]) / (t.size - 1))
    if not np.allclose(np.diff(t), h, rtol=1e-6, atol=0):
        raise IdentificationError("the samples must be uniform in time")
    if np.ptp(u) == 0.0:
        raise IdentificationError("the input never changes: the test did not excite the plant")
    if np.ptp(y) == 0.0:
        raise IdentificationError("the output never changes: check the input and output "
                                  "names and the test amplitude")
    return h, u, y


def fit_structure(structure: str, t: ArrayLike, u: ArrayLike, y: ArrayLike, *,
                  delay_samples: int = 0) -> PlantModel:
    """Fit one structure to a test response by output error.

    Parameters
    ----------
    structure : str
        One of :data:`~twodof.choices.STRUCTURES`.
    t : array_like, shape (N,)
        [s] Uniform sample times.
    u : array_like, shape (N,)
        Input held over ``[t_k, t_{k+1})`` (zero before ``t_0``).
    y : array_like, shape (N,)
        Output at ``t_k``.
    delay_samples : int
        Dead time in samples of the test.

    Returns
    -------
    PlantModel
        The fitted model with its fit [%] and RMS error.

    Raises
    ------
    IdentificationError
        For data that cannot determine the model.
    """
    if structure not in STRUCTURES:
        raise IdentificationError(f"unknown structure {structure!r} (known: "
                                  f"{', '.join(STRUCTURES)})")
    h, u, y = _checked(t, u, y)
    coef, _ = _equation_error(structure, h, u, y, delay_samples)
    v0 = (y[1] - y[0]) / h
    start = replace(_from_coefficients(structure, coef, float(y[0]), v0),
                    delay=delay_samples * h)
    spread = float(np.linalg.norm(y - y.mean()))

    def residual(p: np.ndarray) -> np.ndarray:
        if not np.isfinite(p).all():
            return np.full(y.size, 1e6)
        with np.errstate(all="ignore"):
            try:
                simulated = simulate_model(_with_parameters(start, p), u, h, float(y[0]))
            except (np.linalg.LinAlgError, ValueError):  # expm of a diverging trial
                return np.full(y.size, 1e6)
            out = (simulated - y) / spread
        return np.where(np.isfinite(out), np.clip(out, -1e6, 1e6), 1e6)

    p0 = np.array(_free_parameters(start))
    if not np.isfinite(p0).all():
        raise IdentificationError(f"{structure}: the response does not determine the model")
    solution = least_squares(residual, p0, x_scale="jac", method="lm", xtol=1e-12,
                             ftol=1e-12, gtol=1e-12, max_nfev=40 * (p0.size + 1))
    model = _with_parameters(start, solution.x)
    error = simulate_model(model, u, h, float(y[0])) - y
    if not np.isfinite(error).all():
        raise IdentificationError(f"{structure}: the fitted model diverges")
    norm = float(np.linalg.norm(error))
    return replace(model, fit=100.0 * (1.0 - norm / spread),
                   rms_error=float(np.sqrt(np.mean(error**2))))


def _best_delay(structure: str, h: float, u: np.ndarray, y: np.ndarray,
                max_delay: int) -> int:
    """Dead time [samples] with the smallest equation-error residual."""
    scores = [_equation_error(structure, h, u, y, d)[1] for d in range(max_delay + 1)]
    return int(np.argmin(scores))


def identify_structure(t: ArrayLike, u: ArrayLike, y: ArrayLike, *,
                       structures: Sequence[str] = STRUCTURES, max_delay: float = 0.0,
                       min_fit: float = 95.0) -> tuple[PlantModel, list[PlantModel]]:
    """Fit every structure and choose the simplest that explains the response.

    Parameters
    ----------
    t, u, y : array_like, shape (N,)
        The test response, as for :func:`fit_structure`.
    structures : sequence of str
        Candidates (default all, simplest first).
    max_delay : float
        [s] Largest dead time searched (0: none).
    min_fit : float
        [%] Smallest acceptable fit of the chosen model.

    Returns
    -------
    (PlantModel, list of PlantModel)
        The chosen model and every candidate fitted (in the order of ``structures``).

    Raises
    ------
    IdentificationError
        When no candidate reaches ``min_fit`` (one line with the best fit), or the data
        do not determine a model.
    """
    order = [s for s in STRUCTURES if s in structures]
    unknown = [s for s in structures if s not in STRUCTURES]
    if unknown or not order:
        raise IdentificationError(f"unknown structure {unknown[0] if unknown else ''!r} "
                                  f"(known: {', '.join(STRUCTURES)})")
    h, u_arr, y_arr = _checked(t, u, y)
    delays = max(0, round(max_delay / h))
    fitted = []
    for structure in order:
        best_d = _best_delay(structure, h, u_arr, y_arr, delays) if delays else 0
        candidates = []
        for d in sorted({0, best_d}):
            try:
                candidates.append(fit_structure(structure, t, u_arr, y_arr, delay_samples=d))
            except IdentificationError:  # this structure cannot describe the response
                continue
        if not candidates:
            continue
        # a dead time is kept only if it explains clearly more (it is one more parameter)
        chosen = candidates[0]
        for other in candidates[1:]:
            if other.rms_error * _SIMPLER_FACTOR < chosen.rms_error:
                chosen = other
        fitted.append(chosen)
    if not fitted:
        raise IdentificationError(f"no structure ({', '.join(order)}) describes the response")
    spread = float(np.sqrt(np.mean((y_arr - y_arr.mean()) ** 2)))
    best = min(fitted, key=lambda m: m.rms_error)
    allowed = _SIMPLER_FACTOR * best.rms_error + _SIMPLER_FLOOR * spread
    if not best.fit >= min_fit:
        raise IdentificationError(
            f"poor fit: the best structure ({best.structure}) explains {best.fit:.6g} % of "
            f"the response, {min_fit:.6g} % is needed; the plant may be nonlinear or "
            f"saturated, or the test too short or too small (change --amplitude, --duration, "
            f"--test)")
    # the simplest structure close to the best one that also reaches the required fit
    chosen = next((m for m in fitted if m.rms_error <= allowed and m.fit >= min_fit), best)
    return chosen, fitted
