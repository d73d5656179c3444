"""FMU: arm robot with position minor loop (seed 001, eq. 36), voltage in, encoder angle out."""

from __future__ import annotations

from collections.abc import Mapping

from twodof.fmu.slave import TwodofSlave
from twodof.models import arm
from twodof.models.saturation import quantize


class ArmRobotPlant(TwodofSlave):
    """Arm robot: ``u`` [V] saturated to ±5 V (optional dead zone), encoder angle ``y``."""

    table = arm.INTERFACE

    def create_model(self, p: Mapping[str, float]) -> arm.ArmRobotPlant:
        """Build the plant; fix the encoder resolution."""
        self._resolution = arm.encoder_resolution(float(p["encoder_cycles"]),
                                                  float(p["gear_ratio"]), int(p["decoding"]))
        return arm.ArmRobotPlant(arm.ArmParameters(float(p["alpha"]), float(p["beta"]),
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
