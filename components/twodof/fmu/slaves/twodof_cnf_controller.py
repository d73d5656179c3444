"""FMU: reduced-order 2DOF composite nonlinear feedback controller (seed 002, eq. 17, 31)."""

from __future__ import annotations

from collections.abc import Mapping

from twodof.fmu.slave import Input, Local, Output, Parameter, TwodofSlave
from twodof.models.cnf import STRUCTURED_NAMES, CNFGains, DiscreteCNF

# Start values are the design that twodof.design.cnf.cnf_gains() computes from Table I;
# a test keeps them equal.


class CNFController(TwodofSlave):
    """Observer-based 2DOF CNF law; ``beta = 0`` gives the strictly linear 2DOF controller."""

    description = ("Reduced-order 2DOF composite nonlinear feedback controller (Pyrhonen et "
                   "al., eq. 17 and 31 with the feedforward applied once); beta = 0 is linear")
    default_step = 0.002
    parameters = (
        Parameter("K[1]", "V/rad", "state feedback gain on the angle", 6.0605824),
        Parameter("K[2]", "V.s/rad", "state feedback gain on the speed", 0.08339135999999996),
        Parameter("Rs", "V/rad", "reference feedforward gain", 6.0605824),
        Parameter("Kn[1]", "V/rad", "nonlinear-part gain B'P, angle", 1.2375048312188726),
        Parameter("Kn[2]", "V.s/rad", "nonlinear-part gain B'P, speed", 4.028765728301404),
        Parameter("Rd[1]", "1", "desired-state gain, angle", 1.0),
        Parameter("Rd[2]", "1/s", "desired-state gain, speed", 0.0),
        Parameter("beta", "1", "rho -> -beta as the error vanishes (0: linear law)", 0.16,
                  minimum=0.0),
        Parameter("alpha", "1", "decay of rho in the normalized error", 8.0, minimum=0.0),
        Parameter("L_R", "1/s", "reduced-order observer gain", 150.0),
        Parameter("observer.F", "1/s", "observer pole A22 - L_R A12", -160.04853922949715,
                  maximum=-1e-12),
        Parameter("observer.G", "rad/(V.s2)", "observer input gain B21 - L_R B11",
                  239.2509340356465),
        Parameter("observer.H", "1/s2", "observer output gain A21 - L_R A11 + F L_R",
                  -24007.280884424574),
        Parameter("filter.Tz", "s", "set-point filter zero time constant", 0.011, minimum=0.0),
        Parameter("filter.Tp", "s", "set-point filter pole time constant", 0.0091,
                  minimum=1e-12),
        Parameter("u_min", "V", "lower actuator limit assumed by the observer", -15.0),
        Parameter("u_max", "V", "upper actuator limit assumed by the observer", 15.0),
    )
    inputs = (
        Input("r", "rad", "step reference", 0.0),
        Input("y", "rad", "measured angle", 0.0),
    )
    outputs = (Output("u", "V", "control voltage, held until the next sample", 0.0,
                      discrete=True),)
    local_variables = (
        Local("omega_hat", "rad/s", "observer estimate of the speed", 0.0),
        Local("r_f", "rad", "reference through the set-point filter", 0.0),
        Local("rho", "1", "nonlinear gain rho(e)", 0.0),
        Local("alpha0", "1/rad", "normalization 1/|r - y| at the last new command", 1.0),
        Local("u_x", "V", "state feedback part -K x_hat", 0.0),
        Local("u_ff", "V", "feedforward part Rs r_f", 0.0),
        Local("u_n", "V", "nonlinear part rho Kn (x_hat - x_d)", 0.0),
    )

    def create_model(self, p: Mapping[str, float]) -> DiscreteCNF:
        """Build the discrete law from the coefficients."""
        return DiscreteCNF(CNFGains(**{field: float(p[name])
                                       for field, name in STRUCTURED_NAMES.items()}))

    def advance(self, t: float, h: float, u: Mapping[str, float]) -> dict[str, float]:
        """Sample ``r`` and ``y`` at ``t`` and hold ``u_k`` over ``[t, t + h)``."""
        m = self.model
        value = m.update(u["r"], u["y"], h)
        return {"u": value, "omega_hat": m.omega_hat, "r_f": m.r_f, "rho": m.rho,
                "alpha0": m.alpha0, "u_x": m.u_x, "u_ff": m.u_ff, "u_n": m.u_n}
