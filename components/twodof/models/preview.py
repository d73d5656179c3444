"""Discrete 2DOF preview tracking controller of seed 001 (She, Xin & Ohyama, Fig. 1).

At each sample ``i`` (period τ) with the measured angle ``y[i]`` and the *previewed*
reference ``r_q[i] = r[i + q]`` (a source with lead time q·τ)::

    e_R[i]    = r[i] − y[i]                                   (r[i] = r_q[i − q])
    x_R[i+1]  = A_R x_R[i] + B_R e_R[i]                       internal model (eq. 3)
    u_fb[i]   = C_K x_K[i] + D_K [y[i]; x_R[i]]               K2 (one state)
    x_K[i+1]  = A_K x_K[i] + B_K [y[i]; x_R[i]]
    v[i]      = Σ_j c_j r_q[i − j] − Σ_k d_k v[i − k]         feedforward F(λ) on r_q
    u[i]      = u_fb[i] + v[i]

``A_R`` is the companion matrix of ``φ_R(λ) = 1 + φ_1 λ + … + φ_L λ^L`` (last row
``−φ_L … −φ_1``), ``B_R = [0 … 0 1]ᵀ``. The sign convention ``u = +K2 [y; x_R]`` is the one
under which the printed K2 stabilizes the α/β box (docs/studies/arm.md). ``F(λ) = λ^{-q} ·
(c_0 + c_1 λ + …)/(1 + d_1 λ + …)`` is the improper preview feedforward: with ``r_q`` as its
input it is causal. Samples of ``r`` before the first call count as zero, so a run that
should see the whole reference starts ``q`` samples before the reference does.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from .interface import Input, Interface, Local, Output, Parameter
from .linear import ordered_dot

__all__ = ["INTERFACE", "PreviewController", "PreviewGains"]


@dataclass(frozen=True)
class PreviewGains:
    """Coefficients of the preview 2DOF law.

    Attributes
    ----------
    phi : tuple of float, length L
        ``φ_1 … φ_L`` of the internal model φ_R(λ).
    K2_A, K2_C : float
        State and output coefficient of the first-order K2.
    K2_B, K2_D : tuple of float, length 1 + L
        Input and feedthrough rows of K2 on ``[y; x_R]`` [V/rad].
    ff_num : tuple of float
        ``c_0, c_1, …``: coefficients of λ^j applied to ``r_q`` [V/rad].
    ff_den : tuple of float
        ``d_1, d_2, …`` of the feedforward denominator ``1 + d_1 λ + …`` (may be empty).
    q : int
        Preview steps (the lead of the reference input), >= 0.
    tau : float or None
        Sample period the coefficients are designed for [s]; ``None``: not checked.
    """

    phi: tuple[float, ...]
    K2_A: float
    K2_B: tuple[float, ...]
    K2_C: float
    K2_D: tuple[float, ...]
    ff_num: tuple[float, ...]
    ff_den: tuple[float, ...] = ()
    q: int = 0
    tau: float | None = None

    def __post_init__(self) -> None:
        values = [*self.phi, self.K2_A, *self.K2_B, self.K2_C, *self.K2_D, *self.ff_num,
                  *self.ff_den]
        if not all(math.isfinite(v) for v in values):
            raise ValueError("preview-controller coefficients must be finite")
        n = 1 + len(self.phi)
        if len(self.K2_B) != n or len(self.K2_D) != n:
            raise ValueError(f"K2_B and K2_D need {n} entries (y and the {n - 1} internal-"
                             f"model states), got {len(self.K2_B)} and {len(self.K2_D)}")
        if not (isinstance(self.q, int) and self.q >= 0):
            raise ValueError(f"q must be an integer >= 0, got {self.q}")
        if self.tau is not None and not (math.isfinite(self.tau) and self.tau > 0):
            raise ValueError(f"tau must be > 0, got {self.tau}")


class PreviewController:
    """Sampled preview 2DOF law; call :meth:`step` once per sample τ, then read :attr:`u`.

    Every sum is a plain loop in index order (no BLAS call), so the floating-point result
    does not depend on the machine's BLAS kernel and the native FMU repeats it to the bit.
    That matters here: ``A_R`` has its poles on the unit circle, so a rounding difference
    in ``x_R`` is never damped out.
    """

    def __init__(self, gains: PreviewGains):
        self.gains = gains
        L = len(gains.phi)
        #: the companion matrix A_R, row by row
        self._AR = [[1.0 if k == j + 1 else 0.0 for k in range(L)] for j in range(L - 1)]
        if L:
            self._AR.append([-c for c in gains.phi[::-1]])
        self._BK = tuple(float(c) for c in gains.K2_B)
        self._DK = tuple(float(c) for c in gains.K2_D)
        self._num = tuple(float(c) for c in gains.ff_num)
        self._den = tuple(float(c) for c in gains.ff_den)
        self._r_hist = [0.0] * max(len(self._num), gains.q + 1)  # r_q[i], r_q[i-1], …
        self._v_hist = [0.0] * len(self._den)  # v[i-1], v[i-2], …
        self.x_R = [0.0] * L
        self.x_K = 0.0
        self.u = self.u_fb = self.v = self.e_R = 0.0

    def step(self, r: float, y: float, h: float) -> None:
        """Compute ``u[i]`` [V] from the previewed ``r = r[i + q]`` and ``y[i]`` [rad].

        Parameters
        ----------
        r, y : float
            Previewed reference ``r(t + qτ)`` and measured angle ``y(t)`` [rad].
        h : float
            Sample period [s]; must be the design's ``tau`` when the gains give one.

        Raises
        ------
        ValueError
            If ``h`` is not the period the coefficients are designed for.

        Notes
        -----
        Afterwards :attr:`u` is the command held over ``[t, t + h)`` and ``u_fb``, ``v``
        (the feedforward part) and ``e_R`` its parts.
        """
        g = self.gains
        if g.tau is not None and not math.isclose(h, g.tau, rel_tol=1e-9):
            raise ValueError(f"designed for tau = {g.tau} s but stepped with {h} s")
        hist = self._r_hist
        hist.insert(0, float(r))
        hist.pop()
        v = ordered_dot(self._num, hist)
        if self._den:
            v -= ordered_dot(self._den, self._v_hist)
            self._v_hist.insert(0, v)
            self._v_hist.pop()
        inputs = [float(y), *self.x_R]
        u_fb = g.K2_C * self.x_K + ordered_dot(self._DK, inputs)
        self.x_K = g.K2_A * self.x_K + ordered_dot(self._BK, inputs)
        self.e_R = hist[g.q] - y
        x_R = [ordered_dot(row, self.x_R) for row in self._AR]
        if x_R:
            x_R[-1] += self.e_R
        self.x_R = x_R
        self.u_fb, self.v = u_fb, v
        self.u = u_fb + v

    def get_state(self) -> list[float]:
        """Return every state and history as plain floats."""
        return [*self._r_hist, *self._v_hist, *self.x_R, self.x_K, self.u, self.u_fb, self.v,
                self.e_R]

    def set_state(self, state: Sequence[float]) -> None:
        """Restore a state from :meth:`get_state`."""
        values = [float(x) for x in state]
        i = len(self._r_hist)
        self._r_hist = values[:i]
        j = i + len(self._v_hist)
        self._v_hist = values[i:j]
        k = j + len(self.x_R)
        self.x_R = values[j:k]
        self.x_K, self.u, self.u_fb, self.v, self.e_R = values[k:k + 5]


# -- interface table of the FMU ----------------------------------------------------------

#: Sizes of the coefficient vectors: internal-model order L, feedforward taps, denominator.
L = 4
N_TAPS = 24
N_DEN = 4

# Start values: twodof.design.named_designs.arm_preview() - K1 from Theorem 2 (p = q = 4, rho = 1)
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


INTERFACE = Interface(
    name="PreviewController",
    description="2DOF optimal preview tracking controller (She, Xin & Ohyama): reduced-"
                "order K2 on [y; x_R] with the internal model of the reference, and the "
                "preview feedforward F fed by r(t + q tau)",
    default_step=0.01,
    parameters=(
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
    ),
    inputs=(
        Input("r", "rad", "previewed reference r(t + q tau)", 0.0),
        Input("y", "rad", "measured arm angle", 0.0),
    ),
    outputs=(Output("u", "V", "voltage command, held until the next sample", 0.0,
                      discrete=True),),
    local_variables=(
        Local("u_fb", "V", "feedback part K2 [y; x_R]", 0.0),
        Local("u_ff", "V", "feedforward part F r", 0.0),
        Local("e_R", "rad", "tracking error r - y driving the internal model", 0.0),
    ),
)
