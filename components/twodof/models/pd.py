"""Discrete PD controller with set-point weighting (seed 002, eqs. 33–34).

The continuous law, for the measured angle ``m`` (the input ``y``), is ::

    u = K_p (b·r − m) + K_d · D(s)[c·r − m],    D(s) = s ω_f / (s + ω_f),

with ``b = 1`` and ``c = 0`` for Quanser's workbook controller: the derivative acts on the
measured angle only (a "preceded-derivative" PD, no derivative kick on a step).

Discretization: the filtered derivative is discretized with the bilinear (Tustin) rule
``s ← (2/T)(z − 1)/(z + 1)``, which gives ::

    v_k = α v_{k−1} + β (e_k − e_{k−1}),  α = (2 − ω_f T)/(2 + ω_f T),  β = 2 ω_f/(2 + ω_f T),

for ``e = c·r − m``. Tustin maps the stable filter pole to a stable discrete pole at any
sample period, keeps the zero of the derivative at DC, and matches the frequency response
of D(s) to within ``(ω T / 2)²`` at low frequency; it is the same rule used for the CNF
observer, so PD and CNF are compared on equal terms. The coefficients depend on the
sample period, which is the communication step of the FMU; they are cached per period.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from .interface import Input, Interface, Local, Output, Parameter

__all__ = ["INTERFACE", "PDController", "PDGains"]


@dataclass(frozen=True)
class PDGains:
    """Gains of the set-point-weighted PD law.

    Attributes
    ----------
    Kp : float
        Proportional gain [V/rad].
    Kd : float
        Derivative gain [V·s/rad].
    omega_f : float
        Cut-off of the derivative filter [rad/s], > 0.
    b : float
        Set-point weight of the proportional channel [-] (1: error feedback).
    c : float
        Set-point weight of the derivative channel [-] (0: derivative of ``m`` only).
    """

    Kp: float
    Kd: float
    omega_f: float
    b: float = 1.0
    c: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            if not math.isfinite(getattr(self, f.name)):
                raise ValueError(f"PD gain {f.name} must be finite, got {getattr(self, f.name)}")
        if self.omega_f <= 0.0:
            raise ValueError(f"PD filter cut-off omega_f must be > 0, got {self.omega_f}")


class PDController:
    """Sampled PD law; call :meth:`step` once per sample, then read :attr:`u`.

    The loop is assumed at rest before the first sample: the first call initializes the
    previous derivative-channel error to the current one, so it produces no kick.
    """

    def __init__(self, gains: PDGains):
        self.gains = gains
        self._coefficients: dict[float, tuple[float, float]] = {}
        self._e_prev = 0.0
        self._v_prev = 0.0
        self._started = False
        self.u = 0.0

    def coefficients(self, T: float) -> tuple[float, float]:
        """Tustin coefficients ``(α, β)`` of the derivative filter for sample period ``T`` [s]."""
        cached = self._coefficients.get(T)
        if cached is None:
            w = self.gains.omega_f
            cached = ((2.0 - w * T) / (2.0 + w * T), 2.0 * w / (2.0 + w * T))
            self._coefficients[T] = cached
        return cached

    def step(self, r: float, y: float, h: float) -> None:
        """Compute ``u_k`` [V] from reference ``r`` and measurement ``y`` [rad] sampled now.

        Parameters
        ----------
        r, y : float
            Reference and measured angle at this sample [rad].
        h : float
            Sample period [s] (the interval over which ``u_k`` is held).

        Notes
        -----
        Afterwards :attr:`u` is the unsaturated control voltage ``u_k`` [V] and
        :attr:`derivative` the filtered derivative.
        """
        g = self.gains
        m, T = y, h
        e = g.c * r - m
        if not self._started:
            self._e_prev = e
            self._started = True
        alpha, beta = self.coefficients(T)
        v = alpha * self._v_prev + beta * (e - self._e_prev)
        self._e_prev = e
        self._v_prev = v
        self.u = g.Kp * (g.b * r - m) + g.Kd * v

    @property
    def derivative(self) -> float:
        """Last filtered derivative of the derivative-channel error [rad/s]."""
        return self._v_prev

    def get_state(self) -> list[float]:
        """Return ``[e_prev, v_prev, started]`` as plain floats."""
        return [self._e_prev, self._v_prev, float(self._started)]

    def set_state(self, state: list[float]) -> None:
        """Restore a state from :meth:`get_state`."""
        self._e_prev, self._v_prev = float(state[0]), float(state[1])
        self._started = bool(state[2])


# -- interface table of the FMU ----------------------------------------------------------

INTERFACE = Interface(
    name="PDController",
    description="PD controller with set-point weighting and filtered derivative "
                "s*omega_f/(s+omega_f), Tustin-discretized at the communication step",
    default_step=0.002,
    parameters=(
        Parameter("Kp", "V/rad", "proportional gain", 6.10),
        Parameter("Kd", "V.s/rad", "derivative gain", 0.25),
        Parameter("omega_f", "rad/s", "derivative filter cut-off", 100.0, minimum=1e-12),
        Parameter("b", "1", "set-point weight of the proportional channel", 1.0),
        Parameter("c", "1", "set-point weight of the derivative channel", 0.0),
    ),
    inputs=(
        Input("r", "rad", "reference angle", 0.0),
        Input("y", "rad", "measured angle", 0.0),
    ),
    outputs=(Output("u", "V", "control voltage, held until the next sample", 0.0,
                      discrete=True),),
    local_variables=(Local("ydot_f", "rad/s", "filtered derivative of c r - y", 0.0),),
)
