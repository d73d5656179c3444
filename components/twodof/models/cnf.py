"""Discrete reduced-order 2DOF composite nonlinear feedback law (seed 002, eqs. 10–17, 31).

The law, with the feedforward applied once (eq. 31 as printed applies it twice: the erratum
``qube.eq31_feedforward_twice`` of docs/studies/qube.md)::

    x̂   = [y, x_v + L_R y]                          estimate of [θ, ω]
    r_f = G_f(s) r,   G_f(s) = (T_z s + 1)/(T_p s + 1)   filtered reference
    x_d = R_d r_f,    R_d = −(A − BK)⁻¹ B R_s             desired state (eq. 6)
    ρ   = −β exp(−α α_0 |r − y|),  α_0 = 1/|r − y| at each new step command (eq. 10–11)
    u   = −K x̂ + R_s r_f + ρ K_n (x̂ − x_d) = u_x + u_FF + u_N
    x_v' = F x_v + G sat(u) + H y                          reduced-order observer (eq. 17)

Discretization (sample period T = the communication step):

* Observer: exact for the inputs it really sees. ``sat(u)`` is held over the period by the
  DAC, so it enters through the zero-order-hold integral; ``y = θ`` is smooth and ramps
  between samples, so it enters as a first-order (linear) interpolation between ``y_k`` and
  ``y_{k+1}`` — the update from ``t_k`` to ``t_{k+1}`` is done when ``y_{k+1}`` arrives, so it
  stays causal. Treating ``θ`` as held (plain ZOH) lags it by ``T/2`` and biases the speed
  estimate during the move (at 500 Hz a held θ more than doubles the settling time: the
  claim ``qube.observer_ramp`` of docs/studies/qube.md);
  the linear interpolation has an error of order ``T² θ''``.
* Set-point filter: zero-order hold, which is exact for the sampled-and-held reference a
  digital controller receives.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from .interface import Input, Interface, Local, Output, Parameter
from .saturation import check_limits, saturate

__all__ = ["INTERFACE", "STRUCTURED_NAMES", "CNFController", "CNFGains"]

#: Structured (vector-index) name of each :class:`CNFGains` field, as parameter sets and the
#: controller FMU spell them.
STRUCTURED_NAMES: dict[str, str] = {
    "K1": "K[1]", "K2": "K[2]", "Rs": "Rs", "Kn1": "Kn[1]", "Kn2": "Kn[2]", "Rd1": "Rd[1]",
    "Rd2": "Rd[2]", "beta": "beta", "alpha": "alpha", "L_R": "L_R", "F": "observer.F",
    "G": "observer.G", "H": "observer.H", "Tz": "filter.Tz", "Tp": "filter.Tp",
    "u_min": "u_min", "u_max": "u_max",
}


@dataclass(frozen=True)
class CNFGains:
    """Coefficients of the CNF law (units for ``x = [θ, ω]`` in rad, rad/s; ``u`` in V).

    Attributes
    ----------
    K1, K2 : float
        State feedback [V/rad], [V·s/rad].
    Rs : float
        Feedforward gain [V/rad].
    Kn1, Kn2 : float
        Nonlinear-part gain ``BᵀP`` [V/rad], [V·s/rad].
    Rd1, Rd2 : float
        Desired-state gain ``−(A − BK)⁻¹ B R_s`` [-], [1/s].
    beta : float
        Nonlinear gain magnitude, ρ → −β as the error vanishes [-]; 0 gives the linear law.
    alpha : float
        Decay rate of ρ in the normalized error [-].
    L_R : float
        Observer gain [1/s].
    F, G, H : float
        Observer coefficients ``x_v' = F x_v + G sat(u) + H y``; ``F < 0``.
    Tz, Tp : float
        Set-point filter zero and pole time constants [s].
    u_min, u_max : float
        Actuator limits the observer assumes [V].
    """

    K1: float
    K2: float
    Rs: float
    Kn1: float
    Kn2: float
    Rd1: float
    Rd2: float
    beta: float
    alpha: float
    L_R: float
    F: float
    G: float
    H: float
    Tz: float
    Tp: float
    u_min: float = -15.0
    u_max: float = 15.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if math.isnan(value) or (math.isinf(value) and f.name not in ("u_min", "u_max")):
                raise ValueError(f"CNF coefficient {f.name} must be finite, got {value}")
        if not self.F < 0:
            raise ValueError(f"observer coefficient F = {self.F} must be < 0 (stable observer)")
        if not self.Tp > 0 or self.Tz < 0:
            raise ValueError(f"set-point filter needs Tp > 0 and Tz >= 0, got Tz = {self.Tz}, "
                             f"Tp = {self.Tp}")
        if self.beta < 0 or self.alpha < 0:
            raise ValueError(f"beta and alpha must be >= 0, got {self.beta}, {self.alpha}")
        check_limits(self.u_min, self.u_max, "u")


class CNFController:
    """Sampled CNF law; call :meth:`step` once per sample, then read :attr:`u`.

    The plant is at rest at the first sample, wherever it is: the observer starts from
    zero speed (``x_v = −L_R y_0``, so ``ω̂_0 = 0``), the set-point filter from 0 and the
    previous input from 0. (For a plant starting at y = 0 this is ``x_v = 0``.)
    """

    def __init__(self, gains: CNFGains):
        self.gains = gains
        self._coefficients: dict[float, tuple[float, float, float, float]] = {}
        self.x_v = 0.0
        self.x_f = 0.0
        self._u_applied = 0.0
        self._y_prev = 0.0
        self._r_prev = 0.0
        self._T_prev = 0.0
        self._started = False
        self.alpha0 = 1.0
        self.r_f = 0.0
        self.rho = 0.0
        self.omega_hat = 0.0
        self.u_x = self.u_ff = self.u_n = 0.0
        self.u = 0.0

    def coefficients(self, T: float) -> tuple[float, float, float, float]:
        """``(φ, γ0, γ1, a_f)`` for period ``T`` [s]: observer ZOH/FOH terms, filter pole."""
        cached = self._coefficients.get(T)
        if cached is None:
            F = self.gains.F
            ft = F * T
            phi = math.exp(ft)
            gamma0 = math.expm1(ft) / F
            if abs(ft) < 1e-5:  # series of (e^x − 1 − x)/F², avoids cancellation
                gamma1 = T * T * (0.5 + ft / 6.0)
            else:
                gamma1 = (math.expm1(ft) - ft) / (F * F)
            cached = (phi, gamma0, gamma1, math.exp(-T / self.gains.Tp))
            self._coefficients[T] = cached
        return cached

    def step(self, r: float, y: float, h: float) -> None:
        """Compute ``u_k`` [V] from ``r_k``, ``y_k`` [rad]; it is held for ``h`` [s].

        Afterwards :attr:`u` is the unsaturated control voltage (the observer assumes
        ``sat(u_k)`` is applied) and ``omega_hat``, ``r_f``, ``rho``, ``alpha0``, ``u_x``,
        ``u_ff``, ``u_n`` its parts.
        """
        g, T = self.gains, h
        if self._started:
            phi, gamma0, gamma1, a_f = self.coefficients(self._T_prev)
            slope = (y - self._y_prev) / self._T_prev
            self.x_v = (phi * self.x_v + gamma0 * (g.G * self._u_applied + g.H * self._y_prev)
                        + gamma1 * g.H * slope)
            self.x_f = a_f * self.x_f + (1.0 - a_f) * self._r_prev
        else:  # at rest, wherever it is: zero speed estimate
            self.x_v = -g.L_R * y
        if not self._started or r != self._r_prev:
            error = abs(r - y)
            self.alpha0 = 1.0 / error if error > 0.0 else 1.0
        ratio = g.Tz / g.Tp
        self.r_f = ratio * r + (1.0 - ratio) * self.x_f
        self.omega_hat = self.x_v + g.L_R * y
        self.rho = -g.beta * math.exp(-g.alpha * self.alpha0 * abs(r - y))
        dx1 = y - g.Rd1 * self.r_f
        dx2 = self.omega_hat - g.Rd2 * self.r_f
        self.u_x = -(g.K1 * y + g.K2 * self.omega_hat)
        self.u_ff = g.Rs * self.r_f
        self.u_n = self.rho * (g.Kn1 * dx1 + g.Kn2 * dx2)
        u = self.u_x + self.u_ff + self.u_n
        self._u_applied = saturate(u, g.u_min, g.u_max)
        self._y_prev, self._r_prev, self._T_prev = y, r, T
        self._started = True
        self.u = u

    def get_state(self) -> list[float]:
        """All internal state as plain floats."""
        return [self.x_v, self.x_f, self._u_applied, self._y_prev, self._r_prev, self._T_prev,
                float(self._started), self.alpha0, self.r_f, self.rho, self.omega_hat,
                self.u_x, self.u_ff, self.u_n]

    def set_state(self, state: list[float]) -> None:
        """Restore a state from :meth:`get_state`."""
        (self.x_v, self.x_f, self._u_applied, self._y_prev, self._r_prev, self._T_prev,
         started, self.alpha0, self.r_f, self.rho, self.omega_hat, self.u_x, self.u_ff,
         self.u_n) = (float(v) for v in state)
        self._started = bool(started)


# -- interface table of the FMU ----------------------------------------------------------

# Start values are the design that twodof.design.cnf_design.cnf_gains() computes from Table I;
# a test keeps them equal.


INTERFACE = Interface(
    name="CNFController",
    description="Reduced-order 2DOF composite nonlinear feedback controller (Pyrhonen et "
                "al., eq. 17 and 31 with the feedforward applied once); beta = 0 is linear",
    default_step=0.002,
    parameters=(
        Parameter("K[1]", "V/rad", "state feedback gain on the angle", 6.0605824),
        Parameter("K[2]", "V.s/rad", "state feedback gain on the speed", 0.08339135999999996),
        Parameter("Rs", "V/rad", "reference feedforward gain", 6.0605824),
        Parameter("Kn[1]", "V/rad", "nonlinear-part gain B'P, angle", 1.2375048312188726),
        Parameter("Kn[2]", "V.s/rad", "nonlinear-part gain B'P, speed", 4.028765728301404),
        Parameter("Rd[1]", "1", "desired-state gain, angle", 1.0),
        Parameter("Rd[2]", "1/s", "desired-state gain, speed", 0.0),
        Parameter("beta", "1", "rho -> -beta as the error vanishes (0: linear law)", 0.16,
                  minimum=0.0),
        Parameter("alpha", "1", "decay of rho in the normalized error", 8.0, minimum=0.0),
        Parameter("L_R", "1/s", "reduced-order observer gain", 150.0),
        Parameter("observer.F", "1/s", "observer pole A22 - L_R A12", -160.04853922949715,
                  maximum=-1e-12),
        Parameter("observer.G", "rad/(V.s2)", "observer input gain B21 - L_R B11",
                  239.2509340356465),
        Parameter("observer.H", "1/s2", "observer output gain A21 - L_R A11 + F L_R",
                  -24007.280884424574),
        Parameter("filter.Tz", "s", "set-point filter zero time constant", 0.011, minimum=0.0),
        Parameter("filter.Tp", "s", "set-point filter pole time constant", 0.0091,
                  minimum=1e-12),
        Parameter("u_min", "V", "lower actuator limit assumed by the observer", -15.0),
        Parameter("u_max", "V", "upper actuator limit assumed by the observer", 15.0),
    ),
    inputs=(
        Input("r", "rad", "step reference", 0.0),
        Input("y", "rad", "measured angle", 0.0),
    ),
    outputs=(Output("u", "V", "control voltage, held until the next sample", 0.0,
                      discrete=True),),
    local_variables=(
        Local("omega_hat", "rad/s", "observer estimate of the speed", 0.0),
        Local("r_f", "rad", "reference through the set-point filter", 0.0),
        Local("rho", "1", "nonlinear gain rho(e)", 0.0),
        Local("alpha0", "1/rad", "normalization 1/|r - y| at the last new command", 1.0),
        Local("u_x", "V", "state feedback part -K x_hat", 0.0),
        Local("u_ff", "V", "feedforward part Rs r_f", 0.0),
        Local("u_n", "V", "nonlinear part rho Kn (x_hat - x_d)", 0.0),
    ),
)
