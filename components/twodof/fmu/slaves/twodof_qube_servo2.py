"""FMU: Quanser QUBE-Servo 2 with disc (seed 002), voltage in, encoder angle out."""

from __future__ import annotations

from collections.abc import Mapping

from twodof.fmu.slave import TwodofSlave
from twodof.models import qube


class QubeServo2(TwodofSlave):
    """QUBE-Servo 2: ``v_m`` [V] saturated to ±15 V, ``theta`` [rad] from a 2048-count encoder."""

    table = qube.INTERFACE

    def create_model(self, p: Mapping[str, float]) -> qube.QubeServo2:
        """Build the linear plant from the physical parameters."""
        names = ("R_m", "k_t", "k_m", "J_m", "J_h", "m_d", "r_d")
        return qube.QubeServo2(qube.QubeParameters(**{n: float(p[n]) for n in names}))

    def initial_values(self) -> dict[str, float]:
        """Angle and speed at rest."""
        return {"theta": self.model.theta, "omega": self.model.omega}

    def advance(self, t: float, h: float, u: Mapping[str, float]) -> dict[str, float]:
        """Integrate ``[t, t + h)`` exactly with the applied voltage held."""
        self.model.step(u["v_m"], h)
        return {"theta": self.model.theta, "omega": self.model.omega}
