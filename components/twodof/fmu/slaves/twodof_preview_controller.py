"""FMU: 2DOF optimal preview tracking controller (seed 001): K2 with internal model, K1."""

from __future__ import annotations

import math
from collections.abc import Mapping

from twodof.fmu.slave import TwodofSlave
from twodof.models.preview import INTERFACE, N_DEN, N_TAPS, DiscretePreview2DOF, L, PreviewGains


class PreviewController(TwodofSlave):
    """``u = K2 [y; x_R] + F(λ) r(t + qτ)``, internal model driven by ``r − y``."""

    table = INTERFACE

    def create_model(self, p: Mapping[str, float]) -> DiscretePreview2DOF:
        """Build the discrete law from the coefficients."""
        def vec(name: str, n: int) -> tuple[float, ...]:
            return tuple(float(p[f"{name}[{i + 1}]"]) for i in range(n))

        self._tau = float(p["tau"])
        return DiscretePreview2DOF(PreviewGains(
            phi=vec("phi", L), K2_A=float(p["K2.A"]), K2_B=vec("K2.B", L + 1),
            K2_C=float(p["K2.C"]), K2_D=vec("K2.D", L + 1), ff_num=vec("ff.num", N_TAPS),
            ff_den=vec("ff.den", N_DEN), q=int(p["q"])))

    def advance(self, t: float, h: float, u: Mapping[str, float]) -> dict[str, float]:
        """Sample ``r`` and ``y`` at ``t`` and hold ``u[i]`` over ``[t, t + h)``."""
        if not math.isclose(h, self._tau, rel_tol=1e-9):
            raise ValueError(f"designed for tau = {self._tau} s but stepped with {h} s")
        m = self.model
        value = m.update(u["r"], u["y"])
        return {"u": value, "u_fb": m.u_fb, "u_ff": m.v, "e_R": m.e_R}
