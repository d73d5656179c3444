"""Arm robot with a proportional position minor loop (seed 001, She, Xin & Ohyama, eq. 36).

From the voltage command ``u`` [V] to the arm angle ``y`` [rad]::

    x' = [[0, 1], [−β, −α]] x + [0, β]ᵀ u_eff,   y = x₁,   x = [y, y'],

a second-order system with unit static gain; ``α`` [1/s] and ``β`` [1/s²] depend on the
inertial load (α ∈ [4.17, 8.33], β ∈ [34.7, 69.4], nominal 6.25 and 52.1). ``u_eff`` is
the command after the amplifier's saturation and an optional dead zone; both act on the
held command, so the linear part is still integrated exactly (zero-order hold). The
encoder has 16 cycles per motor turn behind a 64.8:1 gear: 1036.8 counts per arm turn
with x1 decoding, 4147.2 with x4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .interface import Input, Interface, Local, Output, Parameter
from .linear import ZOHStepper
from .saturation import dead_zone

__all__ = ["INTERFACE", "ArmParameters", "ArmRobotPlant", "encoder_resolution"]


@dataclass(frozen=True)
class ArmParameters:
    """Load-dependent parameters of eq. (36) (defaults: the paper's nominal plant).

    Attributes
    ----------
    alpha : float
        Damping coefficient α [1/s], > 0.
    beta : float
        Stiffness/gain coefficient β [1/s²], > 0.
    dead_zone : float
        Half-width of the input dead zone [V], >= 0 (0: none).
    """

    alpha: float = 6.25
    beta: float = 52.1
    dead_zone: float = 0.0

    def __post_init__(self) -> None:
        for name in ("alpha", "beta"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"arm parameter {name} must be finite and > 0, got {value}")
        if not (math.isfinite(self.dead_zone) and self.dead_zone >= 0.0):
            raise ValueError(f"dead_zone must be finite and >= 0, got {self.dead_zone}")

    def state_space(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Matrices ``A`` (2, 2), ``B`` (2, 1), ``C`` (1, 2) of eq. (36)."""
        A = np.array([[0.0, 1.0], [-self.beta, -self.alpha]])
        B = np.array([[0.0], [self.beta]])
        return A, B, np.array([[1.0, 0.0]])


def encoder_resolution(cycles: float, gear_ratio: float, decoding: int) -> float:
    """Arm-angle quantum [rad] of an incremental encoder on the motor shaft.

    Parameters
    ----------
    cycles : float
        Encoder cycles (lines) per motor turn (16 in the paper).
    gear_ratio : float
        Motor turns per arm turn (64.8).
    decoding : int
        Counts per cycle: 1 or 4 (x1 / x4 quadrature decoding); 0 for an exact angle.

    Returns
    -------
    float
        ``2π / (cycles · decoding · gear_ratio)``, or 0 when ``decoding == 0``.
    """
    if decoding not in (0, 1, 2, 4):
        raise ValueError(f"decoding must be 0 (exact), 1, 2 or 4, got {decoding}")
    if not (cycles > 0 and gear_ratio > 0 and math.isfinite(cycles * gear_ratio)):
        raise ValueError(f"cycles and gear_ratio must be > 0, got {cycles}, {gear_ratio}")
    return 0.0 if decoding == 0 else 2.0 * math.pi / (cycles * decoding * gear_ratio)


class ArmRobotPlant:
    """Eq. (36) integrated exactly over held inputs, dead zone on the held command."""

    def __init__(self, params: ArmParameters | None = None):
        self.params = params or ArmParameters()
        A, B, C = self.params.state_space()
        self._stepper = ZOHStepper(A, B, C)
        self.u_effective = 0.0

    @property
    def y(self) -> float:
        """Arm angle [rad]."""
        return float(self._stepper._x[0])

    @property
    def speed(self) -> float:
        """Arm speed [rad/s]."""
        return float(self._stepper._x[1])

    def step(self, u: float, h: float) -> None:
        """Advance over ``[t, t + h)`` with the (saturated) command ``u`` [V] held."""
        self.u_effective = dead_zone(u, self.params.dead_zone)
        self._stepper.step(self.u_effective, h)

    def get_state(self) -> list[float]:
        """Return ``[y, y', u_effective]`` as plain floats."""
        return [*(float(v) for v in self._stepper.state), self.u_effective]

    def set_state(self, state: list[float]) -> None:
        """Restore a state from :meth:`get_state`."""
        self._stepper.set_state(np.asarray(state[:2], dtype=float))
        self.u_effective = float(state[2])


# -- interface table of the FMU ----------------------------------------------------------

INTERFACE = Interface(
    name="ArmRobotPlant",
    description="Arm robot with proportional position minor loop (She, Xin & Ohyama, "
                "eq. 36): saturated voltage command with optional dead zone in, arm angle "
                "from a 16-cycle encoder behind a 64.8:1 gear out",
    default_step=0.01,
    parameters=(
        Parameter("alpha", "1/s", "damping coefficient (4.17 heaviest load ... 8.33 none)",
                  6.25, minimum=1e-300),
        Parameter("beta", "1/s2", "gain coefficient (34.7 heaviest load ... 69.4 none)", 52.1,
                  minimum=1e-300),
        Parameter("dead_zone", "V", "half-width of the input dead zone (0: none)", 0.0,
                  minimum=0.0),
        Parameter("u_min", "V", "lower limit of the voltage command", -5.0),
        Parameter("u_max", "V", "upper limit of the voltage command", 5.0),
        Parameter("encoder_cycles", "1", "encoder cycles per motor turn", 16.0,
                  minimum=1e-300),
        Parameter("gear_ratio", "1", "motor turns per arm turn", 64.8, minimum=1e-300),
        Parameter("decoding", "1", "counts per encoder cycle: 1 (x1), 2, 4 (x4); 0 = exact "
                  "angle", 4, minimum=0, maximum=4),
    ),
    inputs=(
        Input("u", "V", "voltage command", 0.0, limits=("u_min", "u_max"),
              applied="u_applied", applied_description="voltage command after saturation"),
    ),
    outputs=(Output("y", "rad", "arm angle measured by the encoder", 0.0),),
    local_variables=(
        Local("y_exact", "rad", "arm angle before quantization", 0.0),
        Local("speed", "rad/s", "arm speed", 0.0),
        Local("u_effective", "V", "voltage acting on the plant after the dead zone", 0.0),
    ),
)
