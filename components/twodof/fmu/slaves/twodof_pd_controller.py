"""FMU: discrete set-point-weighted PD controller (seed 002, eqs. 33-34)."""

from __future__ import annotations

from collections.abc import Mapping

from twodof.fmu.slave import Input, Local, Output, Parameter, TwodofSlave
from twodof.models.pd import DiscretePD, PDGains


class PDController(TwodofSlave):
    """``u = Kp (b r - y) + Kd D(s)[c r - y]``, Tustin-discretized at the step size."""

    description = ("PD controller with set-point weighting and filtered derivative "
                   "s*omega_f/(s+omega_f), Tustin-discretized at the communication step")
    default_step = 0.002
    parameters = (
        Parameter("Kp", "V/rad", "proportional gain", 6.10),
        Parameter("Kd", "V.s/rad", "derivative gain", 0.25),
        Parameter("omega_f", "rad/s", "derivative filter cut-off", 100.0, minimum=1e-12),
        Parameter("b", "1", "set-point weight of the proportional channel", 1.0),
        Parameter("c", "1", "set-point weight of the derivative channel", 0.0),
    )
    inputs = (
        Input("r", "rad", "reference angle", 0.0),
        Input("y", "rad", "measured angle", 0.0),
    )
    outputs = (Output("u", "V", "control voltage, held until the next sample", 0.0,
                      discrete=True),)
    local_variables = (Local("ydot_f", "rad/s", "filtered derivative of c r - y", 0.0),)

    def create_model(self, p: Mapping[str, float]) -> DiscretePD:
        """Build the discrete law from the gains."""
        return DiscretePD(PDGains(**{n: float(p[n]) for n in ("Kp", "Kd", "omega_f", "b", "c")}))

    def advance(self, t: float, h: float, u: Mapping[str, float]) -> dict[str, float]:
        """Sample ``r`` and ``y`` at ``t`` and hold ``u_k`` over ``[t, t + h)``."""
        value = self.model.update(u["r"], u["y"], h)
        return {"u": value, "ydot_f": self.model.derivative}
