"""FMU: 2DOF optimal preview tracking controller (seed 001): K2 with internal model, K1."""

from __future__ import annotations

from collections.abc import Mapping

from twodof.fmu.slave import TwodofSlave
from twodof.models import preview


class PreviewController(TwodofSlave):
    """``u = K2 [y; x_R] + F(λ) r(t + qτ)``, internal model driven by ``r − y``."""

    table = preview.INTERFACE

    def create_model(self, p: Mapping[str, float]) -> preview.PreviewController:
        """Build the discrete law from the coefficients."""
        def vec(name: str, n: int) -> tuple[float, ...]:
            return tuple(float(p[f"{name}[{i + 1}]"]) for i in range(n))

        n = preview.L
        return preview.PreviewController(preview.PreviewGains(
            phi=vec("phi", n), K2_A=float(p["K2.A"]), K2_B=vec("K2.B", n + 1),
            K2_C=float(p["K2.C"]), K2_D=vec("K2.D", n + 1),
            ff_num=vec("ff.num", preview.N_TAPS), ff_den=vec("ff.den", preview.N_DEN),
            q=int(p["q"]), tau=float(p["tau"])))

    def advance(self, t: float, h: float, u: Mapping[str, float]) -> dict[str, float]:
        """Sample ``r`` and ``y`` at ``t`` and hold ``u[i]`` over ``[t, t + h)``."""
        m = self.model
        m.step(u["r"], u["y"], h)
        return {"u": m.u, "u_fb": m.u_fb, "u_ff": m.v, "e_R": m.e_R}
