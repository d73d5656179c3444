"""FMU: switching 2DOF speed controller of the belt servo (seed 000, Figs. 5-7)."""

from __future__ import annotations

from collections.abc import Mapping

from twodof.fmu.slave import Input, Local, Output, Parameter, TwodofSlave
from twodof.models.switching import STRUCTURES, DiscreteSwitching2DOF, SwitchingGains

#: Order of K that the parameter vectors hold (5 coefficients each, descending powers).
K_LENGTH = 5

# Start values: the "corrected" design K = (Ps/Pn) K_inf, C by pole placement, computed by
# twodof.design.belt.design_belt(); a test keeps them equal.
_K_NUM = (0.024787924528301888, 71.83320564528303, 14035.665844015091, 132506.26261621134,
          33612.95806695849)
_K_DEN = (1.0, 1395.26, 65018.7, 16810.56, 0.0)


def _k_parameters(kind: str, values: tuple[float, ...]) -> tuple[Parameter, ...]:
    n = len(values)
    part = "numerator" if kind == "num" else "denominator"
    return tuple(
        Parameter(f"K.{kind}[{i + 1}]", "1", f"K(s) {part} coefficient of s^{n - 1 - i} "
                  "(SI units)", values[i])
        for i in range(n)
    )


class Switching2DOFController(TwodofSlave):
    """SDOF / double-loop / reference-feedforward / dynamic-switching speed controller."""

    description = ("Switching 2DOF speed controller (Chen & Tsai 2018): internal K(s), "
                   "external PI C(s), nominal model Pn and psi(s) = w/(s + w); structure "
                   "0 sdof, 1 double loop, 2 reference feedforward, 3 dynamic switching")
    default_step = 1e-4
    parameters = (
        Parameter("structure", "1", "0 sdof, 1 double_loop, 2 reference_feedforward, "
                  "3 dynamic_switching", STRUCTURES["dynamic_switching"], minimum=0, maximum=3),
        Parameter("omega_psi", "rad/s", "break frequency of psi(s)", 32.0, minimum=1e-300),
        *_k_parameters("num", _K_NUM),
        *_k_parameters("den", _K_DEN),
        Parameter("C_P", "A.s/rad", "proportional gain of the external PI controller",
                  0.9357087198189601),
        Parameter("C_I", "A/rad", "integral gain of the external PI controller",
                  34.26428697736683),
        Parameter("Kt_n", "N.m/A", "nominal model: torque constant", 0.53),
        Parameter("J_n", "kg.m2", "nominal model: inertia", 0.0046, minimum=1e-300),
        Parameter("B_n", "N.m.s/rad", "nominal model: viscous friction", 0.0012, minimum=0.0),
    )
    inputs = (
        Input("r", "rad/s", "speed command", 0.0),
        Input("y", "rad/s", "measured motor speed", 0.0),
    )
    outputs = (Output("u", "A", "current command, held until the next sample", 0.0,
                      discrete=True),)
    local_variables = (
        Local("u_ref", "A", "feedforward reference input u_ref", 0.0),
        Local("y_ref", "rad/s", "feedforward reference output y_ref = Pn u_ref", 0.0),
        Local("u_fb", "A", "internal-loop feedback K (y_ref - y)", 0.0),
        Local("e", "rad/s", "error seen by the external controller C", 0.0),
    )

    def create_model(self, p: Mapping[str, float]) -> DiscreteSwitching2DOF:
        """Build the discrete law from the coefficients."""
        gains = SwitchingGains(
            K_num=tuple(float(p[f"K.num[{i + 1}]"]) for i in range(K_LENGTH)),
            K_den=tuple(float(p[f"K.den[{i + 1}]"]) for i in range(K_LENGTH)),
            C_P=float(p["C_P"]), C_I=float(p["C_I"]), Kt_n=float(p["Kt_n"]),
            J_n=float(p["J_n"]), B_n=float(p["B_n"]), omega_psi=float(p["omega_psi"]),
            structure=int(p["structure"]),
        )
        return DiscreteSwitching2DOF(gains)

    def advance(self, t: float, h: float, u: Mapping[str, float]) -> dict[str, float]:
        """Sample ``r`` and ``y`` at ``t`` and hold ``u_k`` over ``[t, t + h)``."""
        m = self.model
        value = m.update(u["r"], u["y"], h)
        return {"u": value, "u_ref": m.u_ref, "y_ref": m.y_ref, "u_fb": m.u_fb, "e": m.e}
