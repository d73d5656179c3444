"""FMU: reduced-order 2DOF composite nonlinear feedback controller (seed 002, eq. 17, 31)."""

from __future__ import annotations

from collections.abc import Mapping

from twodof.fmu.slave import TwodofSlave
from twodof.models import cnf


class CNFController(TwodofSlave):
    """Observer-based 2DOF CNF law; ``beta = 0`` gives the strictly linear 2DOF controller."""

    table = cnf.INTERFACE

    def create_model(self, p: Mapping[str, float]) -> cnf.CNFController:
        """Build the discrete law from the coefficients."""
        return cnf.CNFController(cnf.CNFGains(**{field: float(p[name])
                                                 for field, name in cnf.STRUCTURED_NAMES.items()}))

    def advance(self, t: float, h: float, u: Mapping[str, float]) -> dict[str, float]:
        """Sample ``r`` and ``y`` at ``t`` and hold ``u_k`` over ``[t, t + h)``."""
        m = self.model
        m.step(u["r"], u["y"], h)
        return {"u": m.u, "omega_hat": m.omega_hat, "r_f": m.r_f, "rho": m.rho,
                "alpha0": m.alpha0, "u_x": m.u_x, "u_ff": m.u_ff, "u_n": m.u_n}
