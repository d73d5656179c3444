"""FMU: switching 2DOF speed controller of the belt servo (seed 000, Figs. 5-7)."""

from __future__ import annotations

from collections.abc import Mapping

from twodof.fmu.slave import TwodofSlave
from twodof.models import switching


class Switching2DOFController(TwodofSlave):
    """SDOF / double-loop / reference-feedforward / dynamic-switching speed controller."""

    table = switching.INTERFACE

    def create_model(self, p: Mapping[str, float]) -> switching.Switching2DOFController:
        """Build the discrete law from the coefficients."""
        n = switching.K_LENGTH
        gains = switching.SwitchingGains(
            K_num=tuple(float(p[f"K.num[{i + 1}]"]) for i in range(n)),
            K_den=tuple(float(p[f"K.den[{i + 1}]"]) for i in range(n)),
            C_P=float(p["C_P"]), C_I=float(p["C_I"]), Kt_n=float(p["Kt_n"]),
            J_n=float(p["J_n"]), B_n=float(p["B_n"]), omega_psi=float(p["omega_psi"]),
            structure=int(p["structure"]),
        )
        return switching.Switching2DOFController(gains)

    def advance(self, t: float, h: float, u: Mapping[str, float]) -> dict[str, float]:
        """Sample ``r`` and ``y`` at ``t`` and hold ``u_k`` over ``[t, t + h)``."""
        m = self.model
        m.step(u["r"], u["y"], h)
        return {"u": m.u, "u_ref": m.u_ref, "y_ref": m.y_ref, "u_fb": m.u_fb, "e": m.e}
