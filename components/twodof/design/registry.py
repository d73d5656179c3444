"""Named designs a scenario can apply to an FMU: ``design = { name = "qube_cnf", ... }``.

Each design is a function of keyword options that returns FMU parameter values by name; the
scenario's explicit ``parameters`` then override single values.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import fields
from typing import Any

from twodof.design.belt import design_belt
from twodof.design.cnf import cnf_gains, design_cnf
from twodof.models.cnf import STRUCTURED_NAMES
from twodof.models.qube import QubeParameters
from twodof.models.switching import DiscreteSwitching2DOF

__all__ = ["DESIGNS", "apply_design"]

#: Coefficients per K vector of the Switching2DOFController FMU (order 4).
K_LENGTH = 5
_PLANT_FIELDS = tuple(f.name for f in fields(QubeParameters))


def qube_cnf(beta: float = 0.16, alpha: float = 8.0, L_R: float = 150.0,
             u_limit: float = 15.0, **plant: float) -> dict[str, float]:
    """Seed 002 CNF design for the ``CNFController`` FMU.

    Parameters
    ----------
    beta, alpha : float
        Nonlinear function ρ(e) = −β exp(−α α0 |e|); ``beta = 0`` gives the linear law.
    L_R : float
        Observer gain [1/s].
    u_limit : float
        Actuator limit [V] the observer assumes.
    **plant : float
        Table I parameters of the model the design is computed for (default nominal).

    Returns
    -------
    dict
        FMU parameter name → value.
    """
    unknown = sorted(set(plant) - set(_PLANT_FIELDS))
    if unknown:
        raise TypeError(f"unexpected option {unknown[0]!r}")
    gains = cnf_gains(design_cnf(QubeParameters(**plant), L_R=L_R), beta=beta, alpha=alpha,
                      u_limit=u_limit)
    return {STRUCTURED_NAMES[f.name]: float(getattr(gains, f.name)) for f in fields(gains)}


def belt_2dof(parameter_set: str = "corrected", gamma: float = 2.44,
              omega_c: float = 2 * math.pi * 10.0, xi_c: float = 0.86, J: float = 0.0046,
              B: float = 0.0012, Kt: float = 0.53) -> dict[str, float]:
    """Seed 000 K and C for the ``Switching2DOFController`` FMU.

    Parameters
    ----------
    parameter_set : {"corrected", "printed", "central"}
        See :func:`twodof.design.belt.design_belt`.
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
    d = design_belt(parameter_set, gamma=gamma, omega_c=omega_c, xi_c=xi_c, J=J, B=B, Kt=Kt)
    values = {"C_P": d.C_P, "C_I": d.C_I, "Kt_n": Kt, "J_n": J, "B_n": B}
    for kind, coefficients in (("num", d.K_num), ("den", d.K_den)):
        padded = DiscreteSwitching2DOF.pad(coefficients, K_LENGTH)
        values.update({f"K.{kind}[{i + 1}]": v for i, v in enumerate(padded)})
    return values


DESIGNS: dict[str, Callable[..., dict[str, float]]] = {"qube_cnf": qube_cnf,
                                                        "belt_2dof": belt_2dof}


def apply_design(name: str, options: dict[str, Any]) -> dict[str, float]:
    """Compute the named design; raises KeyError/TypeError/ValueError with a clear text."""
    if name not in DESIGNS:
        raise KeyError(name)
    return DESIGNS[name](**options)
