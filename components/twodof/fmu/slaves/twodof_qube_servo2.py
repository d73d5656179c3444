"""FMU: Quanser QUBE-Servo 2 with disc (seed 002), voltage in, encoder angle out."""

from __future__ import annotations

from collections.abc import Mapping

from twodof.fmu.slave import Derived, Input, Local, Output, Parameter, TwodofSlave
from twodof.models.qube import QubeParameters
from twodof.models.qube import QubeServo2 as QubeModel

_POSITIVE = 1e-300  # physical parameters must be > 0


class QubeServo2(TwodofSlave):
    """QUBE-Servo 2: ``v_m`` [V] saturated to ±15 V, ``theta`` [rad] from a 2048-count encoder."""

    description = ("Quanser QUBE-Servo 2 with disc (Pyrhonen et al., Table I, eqs. 18-24): "
                   "saturated motor voltage in, encoder-quantized disc angle out")
    default_step = 0.002
    parameters = (
        Parameter("R_m", "Ohm", "terminal resistance", 8.4, minimum=_POSITIVE),
        Parameter("k_t", "N.m/A", "torque constant", 0.042, minimum=_POSITIVE),
        Parameter("k_m", "V.s/rad", "back-emf constant", 0.042, minimum=_POSITIVE),
        Parameter("J_m", "kg.m2", "rotor inertia", 4.0e-6, minimum=_POSITIVE),
        Parameter("J_h", "kg.m2", "hub inertia", 0.6e-6, minimum=_POSITIVE),
        Parameter("m_d", "kg", "disc mass", 0.053, minimum=_POSITIVE),
        Parameter("r_d", "m", "disc radius", 0.0248, minimum=_POSITIVE),
        Parameter("v_min", "V", "lower voltage limit of the amplifier", -15.0),
        Parameter("v_max", "V", "upper voltage limit of the amplifier", 15.0),
        Parameter("encoder_counts", "1", "encoder counts per revolution (0: exact angle)",
                  2048, minimum=0),
    )
    derived = (
        Derived("J_eq", "kg.m2", "total inertia J_m + J_h + m_d r_d^2 / 2",
                depends_on=("J_m", "J_h", "m_d", "r_d")),
    )
    inputs = (
        Input("v_m", "V", "motor voltage command", 0.0, limits=("v_min", "v_max"),
              applied="v_applied", applied_description="motor voltage applied after saturation"),
    )
    outputs = (
        Output("theta", "rad", "disc angle measured by the encoder", 0.0,
               resolution="encoder_counts", per_revolution=True),
    )
    local_variables = (Local("omega", "rad/s", "disc speed", 0.0),)

    def create_model(self, p: Mapping[str, float]) -> QubeModel:
        """Build the linear plant from the physical parameters."""
        names = ("R_m", "k_t", "k_m", "J_m", "J_h", "m_d", "r_d")
        return QubeModel(QubeParameters(**{n: float(p[n]) for n in names}))

    def initial_values(self) -> dict[str, float]:
        """Angle and speed at rest."""
        return {"theta": self.model.theta, "omega": self.model.omega}

    def advance(self, t: float, h: float, u: Mapping[str, float]) -> dict[str, float]:
        """Integrate ``[t, t + h)`` exactly with the applied voltage held."""
        self.model.step(u["v_m"], h)
        return {"theta": self.model.theta, "omega": self.model.omega}
