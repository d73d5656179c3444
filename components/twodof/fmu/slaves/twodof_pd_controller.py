"""FMU: discrete set-point-weighted PD controller (seed 002, eqs. 33-34)."""

from __future__ import annotations

from collections.abc import Mapping

from twodof.fmu.slave import TwodofSlave
from twodof.models.pd import INTERFACE, DiscretePD, PDGains


class PDController(TwodofSlave):
    """``u = Kp (b r - y) + Kd D(s)[c r - y]``, Tustin-discretized at the step size."""

    table = INTERFACE

    def create_model(self, p: Mapping[str, float]) -> DiscretePD:
        """Build the discrete law from the gains."""
        return DiscretePD(PDGains(**{n: float(p[n]) for n in ("Kp", "Kd", "omega_f", "b", "c")}))

    def advance(self, t: float, h: float, u: Mapping[str, float]) -> dict[str, float]:
        """Sample ``r`` and ``y`` at ``t`` and hold ``u_k`` over ``[t, t + h)``."""
        value = self.model.update(u["r"], u["y"], h)
        return {"u": value, "ydot_f": self.model.derivative}
