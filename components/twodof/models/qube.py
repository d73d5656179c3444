"""Quanser QUBE-Servo 2 with the disc attachment (seed 002, Table I, eqs. 18–24).

The armature inductance is neglected, as in the paper, so the motor is the second-order
system (23) from voltage ``v_m`` [V] to disc angle ``θ`` [rad]::

    θ' = ω,   ω' = −(k_m k_t / (J_eq R_m)) ω + (k_t / (J_eq R_m)) v_m,
    J_eq = J_m + J_h + m_d r_d² / 2.

It is linear, so a held input is integrated exactly (zero-order hold through the matrix
exponential, :class:`twodof.models.linear.ZOHStepper`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from .interface import Derived, Input, Interface, Local, Output, Parameter
from .linear import ZOHStepper

__all__ = ["INTERFACE", "QubeParameters", "QubeServo2"]


@dataclass(frozen=True)
class QubeParameters:
    """Physical parameters of the QUBE-Servo 2 with disc (defaults: seed 002, Table I).

    Attributes
    ----------
    R_m : float
        Terminal resistance [Ohm].
    k_t : float
        Torque constant [N·m/A].
    k_m : float
        Back-emf constant [V·s/rad].
    J_m : float
        Rotor inertia [kg·m²].
    J_h : float
        Hub inertia [kg·m²].
    m_d : float
        Disc mass [kg].
    r_d : float
        Disc radius [m].
    """

    R_m: float = 8.4
    k_t: float = 0.042
    k_m: float = 0.042
    J_m: float = 4.0e-6
    J_h: float = 0.6e-6
    m_d: float = 0.053
    r_d: float = 0.0248

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"QUBE parameter {f.name} must be finite and > 0, got {value}")

    @property
    def J_d(self) -> float:
        """Disc inertia ``m_d r_d² / 2`` [kg·m²] (eq. 22)."""
        return 0.5 * self.m_d * self.r_d**2

    @property
    def J_eq(self) -> float:
        """Total inertia on the motor shaft ``J_m + J_h + J_d`` [kg·m²] (eq. 21)."""
        return self.J_m + self.J_h + self.J_d

    @property
    def pole(self) -> float:
        """Mechanical pole magnitude ``a = k_m k_t / (J_eq R_m)`` [1/s]."""
        return self.k_m * self.k_t / (self.J_eq * self.R_m)

    @property
    def gain(self) -> float:
        """Input gain ``b = k_t / (J_eq R_m)`` [rad/(V·s²)]."""
        return self.k_t / (self.J_eq * self.R_m)

    def state_space(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Matrices of eq. (23)–(24).

        Returns
        -------
        A : ndarray, shape (2, 2)
            State matrix for ``x = [θ, ω]``.
        B : ndarray, shape (2, 1)
            Input matrix for ``u = v_m`` [V].
        C : ndarray, shape (1, 2)
            Output matrix for ``y = m = θ`` [rad].
        """
        A = np.array([[0.0, 1.0], [0.0, -self.pole]])
        B = np.array([[0.0], [self.gain]])
        C = np.array([[1.0, 0.0]])
        return A, B, C


class QubeServo2:
    """QUBE-Servo 2 plant with state ``x = [θ, ω]``, integrated exactly over held inputs.

    Parameters
    ----------
    params : QubeParameters
        Physical parameters.
    theta0, omega0 : float
        Initial angle [rad] and speed [rad/s].
    """

    def __init__(self, params: QubeParameters | None = None, theta0: float = 0.0,
                 omega0: float = 0.0):
        self.params = params or QubeParameters()
        A, B, C = self.params.state_space()
        self._stepper = ZOHStepper(A, B, C)
        self._stepper.set_state(np.array([theta0, omega0]))

    @property
    def J_eq(self) -> float:
        """Total inertia [kg·m²]."""
        return self.params.J_eq

    @property
    def theta(self) -> float:
        """Disc angle θ [rad]."""
        return float(self._stepper.state[0])

    @property
    def omega(self) -> float:
        """Disc speed ω [rad/s]."""
        return float(self._stepper.state[1])

    def step(self, v_m: float, h: float) -> None:
        """Advance over ``[t, t + h)`` with voltage ``v_m`` [V] held; ``h`` in [s]."""
        self._stepper.step(v_m, h)

    def get_state(self) -> list[float]:
        """Return the state ``[θ, ω]`` as plain floats."""
        return [float(x) for x in self._stepper.state]

    def set_state(self, state: list[float]) -> None:
        """Restore a state from :meth:`get_state`."""
        self._stepper.set_state(np.asarray(state, dtype=float))


# -- interface table of the FMU ----------------------------------------------------------

_POSITIVE = 1e-300  # physical parameters must be > 0


INTERFACE = Interface(
    name="QubeServo2",
    description="Quanser QUBE-Servo 2 with disc (Pyrhonen et al., Table I, eqs. 18-24): "
                "saturated motor voltage in, encoder-quantized disc angle out",
    default_step=0.002,
    parameters=(  # Table I of seed 002: the defaults of QubeParameters
        Parameter("R_m", "Ohm", "terminal resistance", QubeParameters.R_m, minimum=_POSITIVE),
        Parameter("k_t", "N.m/A", "torque constant", QubeParameters.k_t, minimum=_POSITIVE),
        Parameter("k_m", "V.s/rad", "back-emf constant", QubeParameters.k_m, minimum=_POSITIVE),
        Parameter("J_m", "kg.m2", "rotor inertia", QubeParameters.J_m, minimum=_POSITIVE),
        Parameter("J_h", "kg.m2", "hub inertia", QubeParameters.J_h, minimum=_POSITIVE),
        Parameter("m_d", "kg", "disc mass", QubeParameters.m_d, minimum=_POSITIVE),
        Parameter("r_d", "m", "disc radius", QubeParameters.r_d, minimum=_POSITIVE),
        Parameter("v_min", "V", "lower voltage limit of the amplifier", -15.0),
        Parameter("v_max", "V", "upper voltage limit of the amplifier", 15.0),
        Parameter("encoder_counts", "1", "encoder counts per revolution (0: exact angle)",
                  2048, minimum=0),
    ),
    derived=(
        Derived("J_eq", "kg.m2", "total inertia J_m + J_h + m_d r_d^2 / 2",
                depends_on=("J_m", "J_h", "m_d", "r_d")),
    ),
    inputs=(
        Input("v_m", "V", "motor voltage command", 0.0, limits=("v_min", "v_max"),
              applied="v_applied", applied_description="motor voltage applied after saturation"),
    ),
    outputs=(
        Output("theta", "rad", "disc angle measured by the encoder", 0.0,
               resolution="encoder_counts", per_revolution=True),
    ),
    local_variables=(Local("omega", "rad/s", "disc speed", 0.0),),
)
