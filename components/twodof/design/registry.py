"""Named designs a scenario can apply to an FMU: ``design = { name = "qube_cnf", ... }``.

Each design is a function of keyword options that returns FMU parameter values by name; the
scenario's explicit ``parameters`` then override single values. The synthesis modules (and
with them python-control and scipy) are imported by the design that needs them, so a
scenario without designs starts without them.
"""

from __future__ import annotations

import functools
import json
import logging
import math
from collections.abc import Callable
from dataclasses import fields
from typing import Any, cast

from twodof.design import cache as design_cache
from twodof.design.second_order import SecondOrderModel, pd_pole_placement
from twodof.models.belt import B_NOMINAL, J_NOMINAL, KT_NOMINAL
from twodof.models.cnf import STRUCTURED_NAMES
from twodof.models.preview import N_DEN, N_TAPS
from twodof.models.qube import QubeParameters
from twodof.models.switching import K_LENGTH, Switching2DOFController

_progress = logging.getLogger("twodof.progress")

__all__ = ["DESIGNS", "apply_design", "design_names"]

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
    from twodof.design.cnf import cnf_gains, design_cnf

    unknown = sorted(set(plant) - set(_PLANT_FIELDS))
    if unknown:
        raise TypeError(f"unexpected option {unknown[0]!r}")
    gains = cnf_gains(design_cnf(QubeParameters(**plant), L_R=L_R), beta=beta, alpha=alpha,
                      u_limit=u_limit)
    return {STRUCTURED_NAMES[f.name]: float(getattr(gains, f.name)) for f in fields(gains)}


def belt_2dof(parameter_set: str = "corrected", gamma: float = 2.44,
              omega_c: float = 2 * math.pi * 10.0, xi_c: float = 0.86,
              J: float = J_NOMINAL, B: float = B_NOMINAL, Kt: float = KT_NOMINAL
              ) -> dict[str, float]:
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
    from twodof.design.belt import design_belt

    d = design_belt(parameter_set, gamma=gamma, omega_c=omega_c, xi_c=xi_c, J=J, B=B, Kt=Kt)
    values = {"C_P": d.C_P, "C_I": d.C_I, "Kt_n": Kt, "J_n": J, "B_n": B}
    for kind, coefficients in (("num", d.K_num), ("den", d.K_den)):
        padded = Switching2DOFController.pad(coefficients, K_LENGTH)
        values.update({f"K.{kind}[{i + 1}]": v for i, v in enumerate(padded)})
    return values




def arm_preview(p: int = 4, q: int = 4, rho: float = 1.0, alpha: float = 6.25,
                beta: float = 52.1, injection: str = "DG_K1",
                parameter_set: str = "computed", K2: str = "printed") -> dict[str, float]:
    """Seed 001 K2, internal model and preview feedforward for the ``PreviewController`` FMU.

    Parameters
    ----------
    p, q : int
        Settling-time parameter and preview steps of Theorem 2.
    rho : float
        Weight of the control input in J (eq. 26).
    alpha, beta : float
        Plant (eq. 36) the feedforward is designed for [1/s], [1/s²].
    injection : {"DG_K1", "K1"}
        Feedforward added to the plant input: ``D_G K1 r`` (so that y = N_G K1 r, eq. 8) or
        ``K1 r``.
    parameter_set : {"computed", "printed"}
        ``computed``: K1 from Theorem 2 for this plant; ``printed``: the paper's K1 (p = q =
        4 only) with the printed G's ``D_G``.
    K2 : {"printed", "synthesized"}
        Feedback controller: the paper's, or the first-order K2 that
        :func:`twodof.design.k2_synthesis.synthesized_k2` computes for the sampled-data H∞
        problem of eq. (5) (about 2 s on first use). The computed K1 is designed with the
        local loop of this K2; the printed K1 belongs to the printed K2 only.

    Returns
    -------
    dict
        FMU parameter name → value.
    """
    from twodof.design import preview as pv

    if K2 == "printed":
        feedback = pv.K2_PRINTED
    elif K2 == "synthesized":
        from twodof.design.k2_synthesis import synthesized_k2

        feedback = synthesized_k2()
    else:
        raise ValueError(f"K2 must be 'printed' or 'synthesized', got {K2!r}")
    if parameter_set == "computed":
        design = pv.design_from_plant(p=p, q=q, rho=rho, alpha=alpha, beta=beta, K2=feedback)
        ff = pv.feedforward_filter(design, injection)
        phi = design.phi
    elif parameter_set == "printed":
        if (p, q) != (4, 4):
            raise ValueError("the printed K1 is for p = q = 4 only")
        if K2 != "printed":
            raise ValueError("the printed K1 belongs to the printed K2; use parameter_set = "
                             "'computed' with K2 = 'synthesized'")
        ff = pv.printed_feedforward_filter(injection)
        phi = pv.internal_model(pv.OMEGAS, pv.TAU)
    else:
        raise ValueError(f"parameter_set must be 'computed' or 'printed', got {parameter_set!r}")
    if len(ff.taps) > N_TAPS or len(ff.den) - 1 > N_DEN:
        raise ValueError(f"the feedforward needs {len(ff.taps)} taps and {len(ff.den) - 1} "
                         f"denominator coefficients; the FMU holds {N_TAPS} and "
                         f"{N_DEN}")
    values: dict[str, float] = {"tau": pv.TAU, "q": int(ff.q), "K2.A": float(feedback.A),
                                "K2.C": float(feedback.C)}
    for name, vector, size in (("phi", phi[1:], 4), ("K2.B", feedback.B, 5),
                               ("K2.D", feedback.D, 5),
                               ("ff.num", ff.taps, N_TAPS),
                               ("ff.den", ff.den[1:], N_DEN)):
        padded = [*map(float, vector), *[0.0] * (size - len(vector))]
        values.update({f"{name}[{i + 1}]": v for i, v in enumerate(padded)})
    return values


def _pair(omega_n: float, zeta: float) -> tuple[complex, complex]:
    if not (omega_n > 0 and 0 < zeta < 1):
        raise ValueError(f"need omega_n > 0 and 0 < zeta < 1, got {omega_n}, {zeta}")
    re, im = -zeta * omega_n, omega_n * math.sqrt(1 - zeta**2)
    return complex(re, im), complex(re, -im)


def cnf_model(a0: float, a1: float, b: float, omega_n: float, zeta: float, L_R: float,
              filter_zero_tc: float = 0.001, filter_pole_tc: float = 0.001,
              Q: tuple[float, float] = (15.0, 1.0), beta: float = 0.16, alpha: float = 8.0,
              u_limit: float = 15.0) -> dict[str, float]:
    """CNF / linear 2DOF design for the ``CNFController`` FMU from a second-order model.

    Parameters
    ----------
    a0, a1, b : float
        The model ``y'' = a1 y' + a0 y + b u`` (deviation coordinates; see
        :mod:`twodof.design.second_order`, ``twodof identify``).
    omega_n, zeta : float
        Placed closed-loop pair [rad/s], [-].
    L_R : float
        Reduced-order observer gain [1/s] (observer pole ``a1 − L_R``).
    filter_zero_tc, filter_pole_tc : float
        Set-point filter time constants [s] (equal: no filtering).
    Q : pair of float
        Lyapunov weight of the nonlinear part.
    beta, alpha : float
        ρ(e) of the CNF law; ``beta = 0`` is the linear 2DOF controller.
    u_limit : float
        Actuator limit the observer assumes, in the input's unit.

    Returns
    -------
    dict
        FMU parameter name → value.
    """
    from twodof.design.cnf import cnf_gains, design_cnf_model

    A, B, C = SecondOrderModel(a0, a1, b).state_space()
    design = design_cnf_model(A, B, C, poles=_pair(omega_n, zeta),
                              Q=cast(tuple[float, float], tuple(Q)), L_R=L_R,
                              filter_zero_tc=filter_zero_tc, filter_pole_tc=filter_pole_tc)
    gains = cnf_gains(design, beta=beta, alpha=alpha, u_limit=u_limit)
    return {STRUCTURED_NAMES[f.name]: float(getattr(gains, f.name)) for f in fields(gains)}


def pd_model(a0: float, a1: float, b: float, omega_n: float, zeta: float,
             omega_f: float) -> dict[str, float]:
    """PD with set-point weight for the ``PDController`` FMU from a second-order model.

    See :func:`twodof.design.second_order.pd_pole_placement`.
    """
    return pd_pole_placement(SecondOrderModel(a0, a1, b), omega_n, zeta, omega_f)


DESIGNS: dict[str, Callable[..., dict[str, float]]] = {"qube_cnf": qube_cnf,
                                                        "belt_2dof": belt_2dof,
                                                        "arm_preview": arm_preview,
                                                        "cnf_model": cnf_model,
                                                        "pd_model": pd_model}


def design_names() -> tuple[str, ...]:
    """Return the names a scenario's ``design = { name = ... }`` may give, in registration order."""
    return tuple(DESIGNS)


def apply_design(name: str, options: dict[str, Any]) -> dict[str, float]:
    """Compute the named design; raises KeyError/TypeError/ValueError with a clear text.

    Designs are pure functions of their options, so each (name, options) is computed once
    per process (a sweep that varies the plant reuses its controller's design) and, through
    :mod:`twodof.design.cache`, once per machine.
    """
    if name not in DESIGNS:
        raise KeyError(name)
    try:
        key = json.dumps(options, sort_keys=True, allow_nan=True)
    except TypeError:  # an option JSON cannot spell: compute, do not cache
        return DESIGNS[name](**options)
    return dict(_cached_design(name, key))


@functools.lru_cache(maxsize=128)
def _cached_design(name: str, options_json: str) -> dict[str, float]:
    # once per process from here, once per machine from the disk cache (design.cache)
    kept = design_cache.load(name, options_json)
    if kept is not None:
        return kept
    # a line on a terminal (the CLI shows twodof.progress there): some designs take seconds
    _progress.info("computing design %s %s", name, options_json)
    values = DESIGNS[name](**json.loads(options_json))
    design_cache.store(name, options_json, dict(values))
    return values
