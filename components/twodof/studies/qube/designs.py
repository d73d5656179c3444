"""The qube study's named design: ``design = { name = "qube_cnf", ... }`` of a ``CNFController``."""

from __future__ import annotations

from dataclasses import fields

from twodof.models.cnf import STRUCTURED_NAMES
from twodof.models.qube import QubeParameters

__all__ = ["qube_cnf"]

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
    from twodof.design.cnf_design import cnf_gains, design_cnf

    unknown = sorted(set(plant) - set(_PLANT_FIELDS))
    if unknown:
        raise TypeError(f"unexpected option {unknown[0]!r}")
    gains = cnf_gains(design_cnf(QubeParameters(**plant), L_R=L_R), beta=beta, alpha=alpha,
                      u_limit=u_limit)
    return {STRUCTURED_NAMES[f.name]: float(getattr(gains, f.name)) for f in fields(gains)}
