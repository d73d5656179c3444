"""FMU: belt-driven servomechanism (seed 000), current and load torque in, encoder out."""

from __future__ import annotations

from collections.abc import Mapping

from twodof.fmu.slave import TwodofSlave
from twodof.models import belt
from twodof.models.saturation import quantize


class BeltServoPlant(TwodofSlave):
    """Belt servo: ``i`` [A] saturated to ±37.94 A, motor encoder with 2^20 counts/rev."""

    table = belt.INTERFACE

    def create_model(self, p: Mapping[str, float]) -> belt.BeltServoPlant:
        """Build the plant of the selected belt variant."""
        physical = {n: float(p[n]) for n in ("K_t", "J_m", "J_l", "B_m", "B_l")}
        return belt.BeltServoPlant(belt.belt_from_code(int(p["belt"]), float(p["k_belt"]),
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
