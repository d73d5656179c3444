"""FMU: 2DOF optimal preview tracking controller (seed 001): K2 with internal model, K1."""

from __future__ import annotations

import math
from collections.abc import Mapping

from twodof.fmu.slave import Input, Local, Output, Parameter, TwodofSlave
from twodof.models.preview import DiscretePreview2DOF, PreviewGains

#: Sizes of the coefficient vectors: internal-model order L, feedforward taps, denominator.
L = 4
N_TAPS = 24
N_DEN = 4

# Start values: twodof.design.registry.arm_preview() - K1 from Theorem 2 (p = q = 4, rho = 1)
# for the nominal plant of eq. (36), injected as D_G K1, the printed K2 and phi_R at full
# precision; a test keeps them equal.
_PHI = (-3.9966020888675486, 5.993206025251462, -3.9966020888675486, 1.0)
_K2_B = (9.065, 0.3251, -1.064, 1.171, -0.4335)
_K2_D = (-613.5, -84.33, 275.7, -302.8, 112.0)
_FF_NUM = (10.114877806364623, -11.097209104018015, 0.006928899427908419, 296.6627240419181,
           42.95075129480918, 0.04347292556639104, -0.11079653948358725, -0.006680410026637773,
           0.41042027422467875, -0.4126324192454458, -0.9773072502132876, 2.5594903387006016,
           -0.025871032346961753, -0.02077075459178353, -0.36254216796415123,
           -0.02629606923274682, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
_FF_DEN = (0.7548000000000007, 0.0, 0.0, 0.0)
_Q = 4
_K2_A, _K2_C = -0.7548, 81.48


def _vector(name: str, unit: str, what: str, values: tuple[float, ...]) -> tuple:
    return tuple(Parameter(f"{name}[{i + 1}]", unit, f"{what} {i + 1}", v)
                 for i, v in enumerate(values))


class PreviewController(TwodofSlave):
    """``u = K2 [y; x_R] + F(λ) r(t + qτ)``, internal model driven by ``r − y``."""

    description = ("2DOF optimal preview tracking controller (She, Xin & Ohyama): reduced-"
                   "order K2 on [y; x_R] with the internal model of the reference, and the "
                   "preview feedforward F fed by r(t + q tau)")
    default_step = 0.01
    parameters = (
        Parameter("tau", "s", "sample period the coefficients are designed for", 0.01,
                  minimum=1e-300),
        Parameter("q", "1", "preview steps: the input r must be r(t + q tau)", _Q, minimum=0,
                  maximum=N_TAPS - 1),
        *_vector("phi", "1", "internal model phi_R coefficient of lambda^", _PHI),
        Parameter("K2.A", "1", "K2 state coefficient", _K2_A),
        *_vector("K2.B", "1/rad", "K2 input row, on [y, x_R] entry", _K2_B),
        Parameter("K2.C", "V", "K2 output coefficient", _K2_C),
        *_vector("K2.D", "V/rad", "K2 feedthrough, on [y, x_R] entry", _K2_D),
        *_vector("ff.num", "V/rad", "feedforward numerator on r(t + q tau), lambda^(i-1), i =",
                 _FF_NUM),
        *_vector("ff.den", "1", "feedforward denominator 1 + d1 lambda + ..., d", _FF_DEN),
    )
    inputs = (
        Input("r", "rad", "previewed reference r(t + q tau)", 0.0),
        Input("y", "rad", "measured arm angle", 0.0),
    )
    outputs = (Output("u", "V", "voltage command, held until the next sample", 0.0,
                      discrete=True),)
    local_variables = (
        Local("u_fb", "V", "feedback part K2 [y; x_R]", 0.0),
        Local("u_ff", "V", "feedforward part F r", 0.0),
        Local("e_R", "rad", "tracking error r - y driving the internal model", 0.0),
    )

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
