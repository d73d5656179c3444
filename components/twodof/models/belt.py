"""Belt-driven servomechanism (seed 000, Chen & Tsai): rigid nominal model and two-mass belts.

The drive is current controlled, so the motor torque is ``K_t i``. The paper's nominal model
(Section V.A) is the rigid one-mass system from current ``i`` [A] to motor speed ``ω`` [rad/s]::

    P_n(s) = K_t / (J s + B) = 0.53 / (0.0046 s + 0.0012).

The paper only *draws* the tight and loose belts (Fig. 2). They are modelled here as two-mass
systems, motor inertia ``J_m`` and load inertia ``J_l`` coupled by a belt of stiffness ``k``
and damping ``c`` (pulley ratio 1, the load referred to the motor side)::

    J_m ω_m' = K_t i − B_m ω_m − k (θ_m − θ_l) − c (ω_m − ω_l)
    J_l ω_l' =        − B_l ω_l + k (θ_m − θ_l) + c (ω_m − ω_l) − d

with ``d`` [N·m] the load torque, acting on the load. The encoder sits on the motor, so the
measured outputs are ``θ_m`` and ``ω_m``. With ``J_m = J_l = 0.0023`` kg·m² the total inertia
is the nominal ``J``; the belt resonance ``sqrt(k J / (J_m J_l))`` is 100 Hz (tight) and 60 Hz
(loose) with the same belt damping, chosen so that ``|P/P_n − 1| < |W_u|`` (eq. 1) on every
frequency a 10 kHz loop can see (tests/test_design_belt.py checks it on a dense grid). The
rigid model is the limit ``k → ∞``: ``J = J_m + J_l``, ``B = B_m + B_l``, ``d`` on the same mass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from .interface import Input, Interface, Local, Output, Parameter
from .linear import ZOHStepper

__all__ = ["BELT_VARIANTS", "B_NOMINAL", "CURRENT_LIMIT", "INTERFACE", "J_NOMINAL", "KT_NOMINAL",
           "TORQUE_LIMIT", "BeltParameters", "BeltServoPlant", "belt_from_code",
           "belt_variant"]

#: Integer codes of the belt variants, as the FMU parameter ``belt`` takes them.
BELT_VARIANTS = {"nominal": 0, "tight": 1, "loose": 2, "custom": 3}

_TIGHT_STIFFNESS = 454.0  # N·m/rad: (2π·100 Hz)² · J_m J_l / (J_m + J_l)
_LOOSE_STIFFNESS = 163.0  # N·m/rad: (2π·60 Hz)² · J_m J_l / (J_m + J_l)
_BELT_DAMPING = 0.22  # N·m·s/rad: damping ratio 0.15 (tight) and 0.25 (loose)

#: The nominal model P_n of seed 000 (Section V): torque constant [N·m/A], inertia [kg·m²]
#: and viscous friction [N·m·s/rad] — the one place these numbers are written; the plant,
#: the controller's nominal model and the design read them from here.
KT_NOMINAL, J_NOMINAL, B_NOMINAL = 0.53, 0.0046, 0.0012
#: Peak motor torque [N·m] (seed 000) and the current limit it sets [A], rounded as printed.
TORQUE_LIMIT = 20.11
CURRENT_LIMIT = 37.94  # 20.11 N·m / 0.53 N·m/A = 37.943 A


@dataclass(frozen=True)
class BeltParameters:
    """Physical parameters of the belt-driven servo (defaults: the nominal rigid model).

    Attributes
    ----------
    K_t : float
        Torque constant [N·m/A].
    J_m, J_l : float
        Motor-side and load-side inertia [kg·m²]; the rigid model uses their sum.
    B_m, B_l : float
        Viscous friction on the motor and on the load [N·m·s/rad].
    k_belt : float
        Belt stiffness [N·m/rad]; ``math.inf`` is the rigid model.
    c_belt : float
        Belt damping [N·m·s/rad] (unused by the rigid model).
    """

    K_t: float = KT_NOMINAL
    J_m: float = J_NOMINAL / 2
    J_l: float = J_NOMINAL / 2
    B_m: float = B_NOMINAL
    B_l: float = 0.0
    k_belt: float = math.inf
    c_belt: float = _BELT_DAMPING

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if math.isnan(value) or value < 0.0 or (math.isinf(value) and f.name != "k_belt"):
                raise ValueError(f"belt parameter {f.name} must be finite and >= 0, got {value}")
        for name in ("K_t", "J_m", "J_l", "k_belt"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"belt parameter {name} must be > 0, got {getattr(self, name)}")

    @property
    def rigid(self) -> bool:
        """True for the one-mass model (infinite belt stiffness)."""
        return math.isinf(self.k_belt)

    @property
    def J(self) -> float:
        """Total inertia ``J_m + J_l`` [kg·m²]."""
        return self.J_m + self.J_l

    @property
    def B(self) -> float:
        """Total viscous friction ``B_m + B_l`` [N·m·s/rad]."""
        return self.B_m + self.B_l

    @property
    def resonance(self) -> float:
        """Belt resonance ``sqrt(k J / (J_m J_l))`` [rad/s] (inf for the rigid model)."""
        return math.sqrt(self.k_belt * self.J / (self.J_m * self.J_l))

    def state_space(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Matrices of the model.

        Returns
        -------
        A : ndarray, shape (n, n)
            State matrix; ``x = [θ, ω]`` (rigid, n = 2) or ``[θ_m, ω_m, θ_l, ω_l]`` (n = 4).
        B : ndarray, shape (n, 2)
            Input matrix for ``[i [A], d [N·m]]``.
        C : ndarray, shape (2, n)
            Output matrix for the motor encoder ``[θ_m [rad], ω_m [rad/s]]``.
        """
        if self.rigid:
            A = np.array([[0.0, 1.0], [0.0, -self.B / self.J]])
            B = np.array([[0.0, 0.0], [self.K_t / self.J, -1.0 / self.J]])
            return A, B, np.eye(2)
        k, c, Jm, Jl = self.k_belt, self.c_belt, self.J_m, self.J_l
        A = np.array([
            [0.0, 1.0, 0.0, 0.0],
            [-k / Jm, -(self.B_m + c) / Jm, k / Jm, c / Jm],
            [0.0, 0.0, 0.0, 1.0],
            [k / Jl, c / Jl, -k / Jl, -(self.B_l + c) / Jl],
        ])
        B = np.array([[0.0, 0.0], [self.K_t / Jm, 0.0], [0.0, 0.0], [0.0, -1.0 / Jl]])
        C = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
        return A, B, C


def belt_variant(name: str, **overrides: float) -> BeltParameters:
    """Parameters of a named belt: ``nominal`` (rigid, P = P_n), ``tight`` or ``loose``.

    Parameters
    ----------
    name : str
        One of ``nominal``, ``tight``, ``loose``.
    **overrides : float
        Fields of :class:`BeltParameters` to change (inertias, friction, ``K_t``).

    Returns
    -------
    BeltParameters
        The variant.
    """
    stiffness = {"nominal": math.inf, "tight": _TIGHT_STIFFNESS, "loose": _LOOSE_STIFFNESS}
    if name not in stiffness:
        raise ValueError(f"unknown belt variant {name!r} (variants: {', '.join(stiffness)})")
    return replace(BeltParameters(k_belt=stiffness[name]), **overrides)


def belt_from_code(code: int, k_belt: float, c_belt: float, **physical: float
                   ) -> BeltParameters:
    """Parameters for the FMU parameter ``belt`` (:data:`BELT_VARIANTS`).

    Parameters
    ----------
    code : int
        0 nominal, 1 tight, 2 loose, 3 custom.
    k_belt, c_belt : float
        Belt stiffness [N·m/rad] and damping [N·m·s/rad], used by ``custom`` only.
    **physical : float
        ``K_t``, ``J_m``, ``J_l``, ``B_m``, ``B_l``.

    Returns
    -------
    BeltParameters
        The selected model.
    """
    names = {c: n for n, c in BELT_VARIANTS.items()}
    if code not in names:
        raise ValueError(f"belt must be one of {BELT_VARIANTS}, got {code}")
    if names[code] == "custom":
        return BeltParameters(k_belt=k_belt, c_belt=c_belt, **physical)
    return belt_variant(names[code], **physical)


class BeltServoPlant:
    """Belt-driven servo integrated exactly over held inputs ``[i, d]``.

    Parameters
    ----------
    params : BeltParameters, optional
        Physical parameters (default: the nominal rigid model).
    """

    def __init__(self, params: BeltParameters | None = None):
        self.params = params or BeltParameters()
        A, B, C = self.params.state_space()
        self._stepper = ZOHStepper(A, B, C)
        self._input = np.zeros(2)

    @property
    def theta(self) -> float:
        """Motor angle θ_m [rad]."""
        return float(self._stepper._x[0])

    @property
    def omega(self) -> float:
        """Motor speed ω_m [rad/s]."""
        return float(self._stepper._x[1])

    @property
    def omega_load(self) -> float:
        """Load speed ω_l [rad/s] (equal to ω_m for the rigid model)."""
        x = self._stepper._x
        return float(x[1] if self.params.rigid else x[3])

    def step(self, i: float, tau_load: float, h: float) -> None:
        """Advance over ``[t, t + h)`` with current ``i`` [A] and load torque ``tau_load`` held."""
        self._input[0] = i
        self._input[1] = tau_load
        self._stepper.step(self._input, h)

    def get_state(self) -> list[float]:
        """Return the state as plain floats."""
        return [float(x) for x in self._stepper.state]

    def set_state(self, state: list[float]) -> None:
        """Restore a state from :meth:`get_state`."""
        self._stepper.set_state(np.asarray(state, dtype=float))


# -- interface table of the FMU ----------------------------------------------------------

INTERFACE = Interface(
    name="BeltServoPlant",
    description="Belt-driven servomechanism (Chen & Tsai 2018): saturated motor current "
                "and load torque in; motor angle and speed from a quantized encoder out; "
                "belt 0 = nominal rigid model Pn, 1 = tight, 2 = loose, 3 = custom",
    default_step=1e-4,
    parameters=(
        Parameter("belt", "1", "0 nominal (rigid, P = Pn), 1 tight (100 Hz), 2 loose (60 Hz), "
                  "3 custom (k_belt, c_belt)", 0, minimum=0, maximum=3),
        Parameter("K_t", "N.m/A", "torque constant", BeltParameters.K_t, minimum=1e-300),
        Parameter("J_m", "kg.m2", "motor-side inertia", BeltParameters.J_m, minimum=1e-300),
        Parameter("J_l", "kg.m2", "load-side inertia", BeltParameters.J_l, minimum=1e-300),
        Parameter("B_m", "N.m.s/rad", "viscous friction on the motor", BeltParameters.B_m,
                  minimum=0.0),
        Parameter("B_l", "N.m.s/rad", "viscous friction on the load", 0.0, minimum=0.0),
        Parameter("k_belt", "N.m/rad", "belt stiffness (belt = 3 only)", 454.0,
                  minimum=1e-300),
        Parameter("c_belt", "N.m.s/rad", "belt damping (belt = 3 only)", 0.22, minimum=0.0),
        Parameter("i_min", "A", f"lower current limit (-{TORQUE_LIMIT} N.m / K_t)",
                  -CURRENT_LIMIT, equation="seed 000, Section V"),
        Parameter("i_max", "A", f"upper current limit ({TORQUE_LIMIT} N.m / K_t)",
                  CURRENT_LIMIT, equation="seed 000, Section V"),
        Parameter("encoder_counts", "1", "encoder counts per revolution (0: exact angle "
                  "and speed)", 1048576, minimum=0),
    ),
    inputs=(
        Input("i", "A", "motor current command", 0.0, limits=("i_min", "i_max"),
              applied="i_applied", applied_description="motor current applied after "
              "saturation"),
        Input("tau_load", "N.m", "load torque on the load side (opposes positive motion)", 0.0),
    ),
    outputs=(
        Output("omega", "rad/s", "motor speed: encoder angle difference over the step "
               "(exact speed when encoder_counts = 0)", 0.0),
        Output("theta", "rad", "motor angle measured by the encoder", 0.0,
               resolution="encoder_counts", per_revolution=True),
    ),
    local_variables=(
        Local("omega_exact", "rad/s", "motor speed at the end of the step", 0.0),
        Local("omega_load", "rad/s", "load speed at the end of the step", 0.0),
    ),
)
