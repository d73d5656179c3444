"""FMU: arm robot with position minor loop (seed 001, eq. 36), voltage in, encoder angle out."""

from __future__ import annotations

from collections.abc import Mapping

from twodof.fmu.slave import Input, Local, Output, Parameter, TwodofSlave
from twodof.models.arm import ArmParameters, ArmRobot, encoder_resolution
from twodof.models.saturation import quantize


class ArmRobotPlant(TwodofSlave):
    """Arm robot: ``u`` [V] saturated to ±5 V (optional dead zone), encoder angle ``y``."""

    description = ("Arm robot with proportional position minor loop (She, Xin & Ohyama, "
                   "eq. 36): saturated voltage command with optional dead zone in, arm angle "
                   "from a 16-cycle encoder behind a 64.8:1 gear out")
    default_step = 0.01
    parameters = (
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
    )
    inputs = (
        Input("u", "V", "voltage command", 0.0, limits=("u_min", "u_max"),
              applied="u_applied", applied_description="voltage command after saturation"),
    )
    outputs = (Output("y", "rad", "arm angle measured by the encoder", 0.0),)
    local_variables = (
        Local("y_exact", "rad", "arm angle before quantization", 0.0),
        Local("speed", "rad/s", "arm speed", 0.0),
        Local("u_effective", "V", "voltage acting on the plant after the dead zone", 0.0),
    )

    def create_model(self, p: Mapping[str, float]) -> ArmRobot:
        """Build the plant; fix the encoder resolution."""
        self._resolution = encoder_resolution(float(p["encoder_cycles"]),
                                              float(p["gear_ratio"]), int(p["decoding"]))
        return ArmRobot(ArmParameters(float(p["alpha"]), float(p["beta"]),
                                      float(p["dead_zone"])))

    def initial_values(self) -> dict[str, float]:
        """At rest."""
        return self._outputs()

    def _outputs(self) -> dict[str, float]:
        m = self.model
        return {"y": quantize(m.y, self._resolution), "y_exact": m.y, "speed": m.speed,
                "u_effective": m.u_effective}

    def advance(self, t: float, h: float, u: Mapping[str, float]) -> dict[str, float]:
        """Integrate ``[t, t + h)`` exactly with the saturated command held."""
        self.model.step(u["u"], h)
        return self._outputs()
