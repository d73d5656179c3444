"""The belt study's named design ``belt_2dof``, for a ``Switching2DOFController``."""

from __future__ import annotations

import math

from twodof.models.belt import B_NOMINAL, J_NOMINAL, KT_NOMINAL
from twodof.models.switching import K_LENGTH, Switching2DOFController

__all__ = ["belt_2dof"]


def belt_2dof(parameter_set: str = "corrected", gamma: float = 2.44,
              omega_c: float = 2 * math.pi * 10.0, xi_c: float = 0.86,
              J: float = J_NOMINAL, B: float = B_NOMINAL, Kt: float = KT_NOMINAL
              ) -> dict[str, float]:
    """Seed 000 K and C for the ``Switching2DOFController`` FMU.

    Parameters
    ----------
    parameter_set : {"corrected", "printed", "central"}
        See :func:`twodof.studies.belt.hinf_design.design_belt`.
    gamma : float
        Cost of the central K∞ [-] (``central`` only).
    omega_c, xi_c : float
        PI pole placement [rad/s], [-].
    J, B, Kt : float
        Nominal model [kg·m²], [N·m·s/rad], [N·m/A], also written to the FMU's Pn.

    Returns
    -------
    dict
        FMU parameter name → value.
    """
    from twodof.studies.belt.hinf_design import design_belt

    d = design_belt(parameter_set, gamma=gamma, omega_c=omega_c, xi_c=xi_c, J=J, B=B, Kt=Kt)
    values = {"C_P": d.C_P, "C_I": d.C_I, "Kt_n": Kt, "J_n": J, "B_n": B}
    for kind, coefficients in (("num", d.K_num), ("den", d.K_den)):
        padded = Switching2DOFController.pad(coefficients, K_LENGTH)
        values.update({f"K.{kind}[{i + 1}]": v for i, v in enumerate(padded)})
    return values
