"""Discrete 2DOF speed controller of seed 000: SDOF, double loop, reference feedforward, switching.

With ``K`` the internal (robust) controller, ``C`` the external PI controller, ``P_n`` the
nominal plant model inside the controller and ``ψ(s) = ω_ψ/(s + ω_ψ)`` (Figs. 5–7)::

    sdof                    u = K (r − y)
    double_loop             u_ref = C (r − y)
    reference_feedforward   u_ref = C (r − y_ref)
    dynamic_switching       u_ref = C (r − ψ y − (1 − ψ) y_ref) = C (r − y_ref − ψ (y − y_ref))
    (all three TDOF)        y_ref = P_n u_ref,   u = u_ref + K (y_ref − y)

Sampled-data realization at period ``T`` (one call of :meth:`Switching2DOFController.update`
per sample, inputs sampled at ``t_k``, ``u_k`` held over ``[t_k, t_k + T)``):

- ``K``, ``C`` and ``ψ`` are discretized by Tustin (:class:`twodof.models.filters.TustinFilter`);
  their direct feedthrough is legitimate because every input they need is known at ``t_k``.
- ``P_n`` is discretized exactly for its held input (zero-order hold): ``y_ref`` at ``t_k`` is
  the nominal response to ``u_ref`` held up to ``t_k``, the exact counterpart of the measured
  ``y(t_k)``, and no algebraic loop arises between ``C`` and ``P_n``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np

from .belt import B_NOMINAL, J_NOMINAL, KT_NOMINAL
from .filters import TustinFilter
from .interface import Input, Interface, Local, Output, Parameter

__all__ = ["INTERFACE", "STRUCTURES", "Switching2DOFController", "SwitchingGains"]

#: Integer codes of the structures, as the FMU parameter ``structure`` takes them.
STRUCTURES = {"sdof": 0, "double_loop": 1, "reference_feedforward": 2, "dynamic_switching": 3}


@dataclass(frozen=True)
class SwitchingGains:
    """Coefficients of the switching 2DOF law.

    Attributes
    ----------
    K_num, K_den : tuple of float
        Internal controller ``K(s)`` [A/(rad/s)], descending powers of ``s``, proper.
    C_P : float
        Proportional gain of the external PI controller [A/(rad/s)].
    C_I : float
        Integral gain of the external PI controller [A/rad].
    Kt_n, J_n, B_n : float
        Nominal model ``P_n = Kt_n / (J_n s + B_n)`` [N·m/A, kg·m², N·m·s/rad].
    omega_psi : float
        Break frequency of the switching filter ψ [rad/s], > 0.
    structure : int
        One of :data:`STRUCTURES`.
    """

    K_num: tuple[float, ...]
    K_den: tuple[float, ...]
    C_P: float
    C_I: float
    Kt_n: float = KT_NOMINAL
    J_n: float = J_NOMINAL
    B_n: float = B_NOMINAL
    omega_psi: float = 32.0
    structure: int = STRUCTURES["dynamic_switching"]

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            values = value if isinstance(value, tuple) else (value,)
            if not all(math.isfinite(v) for v in values):
                raise ValueError(f"switching-controller {f.name} must be finite, got {value}")
        if self.J_n <= 0.0 or self.Kt_n == 0.0 or self.B_n < 0.0:
            raise ValueError("nominal model needs J_n > 0, Kt_n != 0 and B_n >= 0")
        if self.omega_psi <= 0.0:
            raise ValueError(f"omega_psi must be > 0, got {self.omega_psi}")
        if self.structure not in STRUCTURES.values():
            raise ValueError(f"structure must be one of {STRUCTURES}, got {self.structure}")


class _NominalModel:
    """``P_n = Kt/(J s + B)`` advanced exactly over held inputs (scalar ZOH)."""

    def __init__(self, Kt: float, J: float, B: float):
        self.Kt, self.J, self.B = Kt, J, B
        self._cache: dict[float, tuple[float, float]] = {}
        self.y = 0.0

    def _coefficients(self, T: float) -> tuple[float, float]:
        pair = self._cache.get(T)
        if pair is None:
            a = -self.B / self.J
            phi = math.exp(a * T)
            gamma = (math.expm1(a * T) / a if a != 0.0 else T) * self.Kt / self.J
            pair = self._cache[T] = (phi, gamma)
        return pair

    def step(self, u: float, T: float) -> None:
        phi, gamma = self._coefficients(T)
        self.y = phi * self.y + gamma * u


class Switching2DOFController:
    """Sampled switching 2DOF law; call :meth:`step` once per sample, then read :attr:`u`.

    Parameters
    ----------
    gains : SwitchingGains
        Coefficients and structure.
    """

    def __init__(self, gains: SwitchingGains):
        self.gains = gains
        self.structure = gains.structure
        self._K = TustinFilter(gains.K_num, gains.K_den, "K")
        self._C = TustinFilter((gains.C_P, gains.C_I), (1.0, 0.0), "C")
        self._psi = TustinFilter((gains.omega_psi,), (1.0, gains.omega_psi), "psi")
        self._Pn = _NominalModel(gains.Kt_n, gains.J_n, gains.B_n)
        self.u = 0.0
        self.u_ref = 0.0
        self.y_ref = 0.0
        self.u_fb = 0.0
        self.e = 0.0

    def step(self, r: float, y: float, h: float) -> None:
        """Compute ``u_k`` [A] from the speed command ``r`` and measured speed ``y`` [rad/s].

        Parameters
        ----------
        r, y : float
            Command and measured speed at this sample [rad/s].
        h : float
            Sample period [s] (the interval over which ``u_k`` is held).

        Notes
        -----
        Afterwards :attr:`u` is the unsaturated current command ``u_k`` [A], and ``u_ref``,
        ``y_ref``, ``u_fb``, ``e`` its parts.
        """
        s, T = self.structure, h
        if s == 0:
            self.e = r - y
            self.u_fb = self._K.update(self.e, T)
            self.u = self.u_fb
            return
        y_ref = self._Pn.y
        if s == 1:
            e = r - y
        elif s == 2:
            e = r - y_ref
        else:
            e = r - y_ref - self._psi.update(y - y_ref, T)
        u_ref = self._C.update(e, T)
        self.u_fb = self._K.update(y_ref - y, T)
        self._Pn.step(u_ref, T)
        self.e, self.u_ref, self.y_ref = e, u_ref, y_ref
        self.u = u_ref + self.u_fb

    def get_state(self) -> list[float]:
        """Return every filter state and the last values as plain floats."""
        parts: list[float] = [self._Pn.y, self.u, self.u_ref, self.y_ref, self.u_fb, self.e]
        for f in (self._K, self._C, self._psi):
            parts += f.get_state()
        return parts

    def set_state(self, state: Sequence[float]) -> None:
        """Restore a state from :meth:`get_state`."""
        values = [float(v) for v in state]
        (self._Pn.y, self.u, self.u_ref, self.y_ref, self.u_fb, self.e) = values[:6]
        i = 6
        for f in (self._K, self._C, self._psi):
            n = f.order + 1
            f.set_state(values[i:i + n])
            i += n

    @staticmethod
    def pad(coefficients: Sequence[float], length: int) -> tuple[float, ...]:
        """Left-pad ``coefficients`` with zeros to ``length`` entries (FMU parameter vectors)."""
        c = np.asarray(coefficients, dtype=float).ravel()
        if c.size > length:
            raise ValueError(f"{c.size} coefficients do not fit in {length}")
        return tuple(float(v) for v in np.concatenate([np.zeros(length - c.size), c]))


# -- interface table of the FMU ----------------------------------------------------------

#: Order of K that the parameter vectors hold (5 coefficients each, descending powers).
K_LENGTH = 5

# Start values: the "corrected" design K = (Ps/Pn) K_inf, C by pole placement, computed by
# twodof.studies.belt.hinf_design.design_belt(); a test keeps them equal.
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


INTERFACE = Interface(
    name="Switching2DOFController",
    description="Switching 2DOF speed controller (Chen & Tsai 2018): internal K(s), "
                "external PI C(s), nominal model Pn and psi(s) = w/(s + w); structure "
                "0 sdof, 1 double loop, 2 reference feedforward, 3 dynamic switching",
    default_step=1e-4,
    parameters=(
        Parameter("structure", "1", "0 sdof, 1 double_loop, 2 reference_feedforward, "
                  "3 dynamic_switching", STRUCTURES["dynamic_switching"], minimum=0, maximum=3),
        Parameter("omega_psi", "rad/s", "break frequency of psi(s)", 32.0, minimum=1e-300),
        *_k_parameters("num", _K_NUM),
        *_k_parameters("den", _K_DEN),
        Parameter("C_P", "A.s/rad", "proportional gain of the external PI controller",
                  0.9357087198189601),
        Parameter("C_I", "A/rad", "integral gain of the external PI controller",
                  34.26428697736683),
        Parameter("Kt_n", "N.m/A", "nominal model: torque constant", KT_NOMINAL,
                  equation="seed 000, P_n"),
        Parameter("J_n", "kg.m2", "nominal model: inertia", J_NOMINAL, minimum=1e-300,
                  equation="seed 000, P_n"),
        Parameter("B_n", "N.m.s/rad", "nominal model: viscous friction", B_NOMINAL,
                  minimum=0.0, equation="seed 000, P_n"),
    ),
    inputs=(
        Input("r", "rad/s", "speed command", 0.0),
        Input("y", "rad/s", "measured motor speed", 0.0),
    ),
    outputs=(Output("u", "A", "current command, held until the next sample", 0.0,
                      discrete=True),),
    local_variables=(
        Local("u_ref", "A", "feedforward reference input u_ref", 0.0),
        Local("y_ref", "rad/s", "feedforward reference output y_ref = Pn u_ref", 0.0),
        Local("u_fb", "A", "internal-loop feedback K (y_ref - y)", 0.0),
        Local("e", "rad/s", "error seen by the external controller C", 0.0),
    ),
)
