"""FMU: discrete set-point-weighted PD controller (seed 002, eqs. 33-34)."""

from __future__ import annotations

from collections.abc import Mapping

from twodof.fmu.slave import TwodofSlave
from twodof.models import pd


class PDController(TwodofSlave):
    """``u = Kp (b r - y) + Kd D(s)[c r - y]``, Tustin-discretized at the step size."""

    table = pd.INTERFACE

    def create_model(self, p: Mapping[str, float]) -> pd.PDController:
        """Build the discrete law from the gains."""
        names = ("Kp", "Kd", "omega_f", "b", "c")
        return pd.PDController(pd.PDGains(**{n: float(p[n]) for n in names}))

    def advance(self, t: float, h: float, u: Mapping[str, float]) -> dict[str, float]:
        """Sample ``r`` and ``y`` at ``t`` and hold ``u_k`` over ``[t, t + h)``."""
        m = self.model
        m.step(u["r"], u["y"], h)
        return {"u": m.u, "ydot_f": m.derivative}
