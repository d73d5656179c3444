"""FMU: belt-driven servomechanism (seed 000), current and load torque in, encoder out."""

from __future__ import annotations

from collections.abc import Mapping

from twodof.fmu.slave import Input, Local, Output, Parameter, TwodofSlave
from twodof.models.belt import BeltServo, belt_from_code
from twodof.models.saturation import quantize


class BeltServoPlant(TwodofSlave):
    """Belt servo: ``i`` [A] saturated to ±37.94 A, motor encoder with 2^20 counts/rev."""

    description = ("Belt-driven servomechanism (Chen & Tsai 2018): saturated motor current "
                   "and load torque in; motor angle and speed from a quantized encoder out; "
                   "belt 0 = nominal rigid model Pn, 1 = tight, 2 = loose, 3 = custom")
    default_step = 1e-4
    parameters = (
        Parameter("belt", "1", "0 nominal (rigid, P = Pn), 1 tight (100 Hz), 2 loose (60 Hz), "
                  "3 custom (k_belt, c_belt)", 0, minimum=0, maximum=3),
        Parameter("K_t", "N.m/A", "torque constant", 0.53, minimum=1e-300),
        Parameter("J_m", "kg.m2", "motor-side inertia", 0.0023, minimum=1e-300),
        Parameter("J_l", "kg.m2", "load-side inertia", 0.0023, minimum=1e-300),
        Parameter("B_m", "N.m.s/rad", "viscous friction on the motor", 0.0012, minimum=0.0),
        Parameter("B_l", "N.m.s/rad", "viscous friction on the load", 0.0, minimum=0.0),
        Parameter("k_belt", "N.m/rad", "belt stiffness (belt = 3 only)", 454.0,
                  minimum=1e-300),
        Parameter("c_belt", "N.m.s/rad", "belt damping (belt = 3 only)", 0.22, minimum=0.0),
        Parameter("i_min", "A", "lower current limit (-20.11 N.m / K_t)", -37.94),
        Parameter("i_max", "A", "upper current limit (20.11 N.m / K_t)", 37.94),
        Parameter("encoder_counts", "1", "encoder counts per revolution (0: exact angle "
                  "and speed)", 1048576, minimum=0),
    )
    inputs = (
        Input("i", "A", "motor current command", 0.0, limits=("i_min", "i_max"),
              applied="i_applied", applied_description="motor current applied after "
              "saturation"),
        Input("tau_load", "N.m", "load torque on the load side (opposes positive motion)", 0.0),
    )
    outputs = (
        Output("omega", "rad/s", "motor speed: encoder angle difference over the step "
               "(exact speed when encoder_counts = 0)", 0.0),
        Output("theta", "rad", "motor angle measured by the encoder", 0.0,
               resolution="encoder_counts", per_revolution=True),
    )
    local_variables = (
        Local("omega_exact", "rad/s", "motor speed at the end of the step", 0.0),
        Local("omega_load", "rad/s", "load speed at the end of the step", 0.0),
    )

    def create_model(self, p: Mapping[str, float]) -> BeltServo:
        """Build the plant of the selected belt variant."""
        physical = {n: float(p[n]) for n in ("K_t", "J_m", "J_l", "B_m", "B_l")}
        return BeltServo(belt_from_code(int(p["belt"]), float(p["k_belt"]),
                                        float(p["c_belt"]), **physical))

    def initial_values(self) -> dict[str, float]:
        """At rest."""
        m = self.model
        return {"theta": m.theta, "omega": m.omega, "omega_exact": m.omega,
                "omega_load": m.omega_load}

    def advance(self, t: float, h: float, u: Mapping[str, float]) -> dict[str, float]:
        """Integrate ``[t, t + h)`` exactly; the speed is the encoder difference over ``h``."""
        m = self.model
        resolution = self._resolutions["theta"]
        before = m.theta
        m.step(u["i"], u["tau_load"], h)
        after = m.theta
        if resolution:
            speed = (quantize(after, resolution) - quantize(before, resolution)) / h
        else:
            speed = m.omega
        return {"theta": after, "omega": speed, "omega_exact": m.omega,
                "omega_load": m.omega_load}
