"""twodof's own named designs, and the cache every named design is computed through.

A scenario applies a design to an FMU with ``design = { name = "pd_model", ... }``. Each
design is a function of keyword options that returns FMU parameter values by name; the
scenario's explicit ``parameters`` then override single values. The designs here work for
any plant of the model they name; a study adds its own
(:attr:`twodof.studies.plugin.Study.designs`), and :func:`twodof.studies.discovery.apply_design`
looks a name up among all of them. The synthesis modules (and with them python-control and
scipy) are imported by the design that needs them, so a scenario without designs starts
without them.
"""

from __future__ import annotations

import functools
import inspect
import json
import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import fields
from pathlib import Path
from typing import Any, cast

from twodof.design import cache as design_cache
from twodof.design.second_order import SecondOrderModel, pd_pole_placement
from twodof.models.cnf import STRUCTURED_NAMES

_progress = logging.getLogger("twodof.progress")

__all__ = ["DESIGNS", "DesignFunction", "compute_design"]

#: A named design: keyword options → FMU parameter name → value.
DesignFunction = Callable[..., Mapping[str, float]]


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
    from twodof.design.cnf_design import cnf_gains, design_cnf_model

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


#: twodof's own designs, for any plant of their model.
DESIGNS: dict[str, DesignFunction] = {"cnf_model": cnf_model, "pd_model": pd_model}


def compute_design(name: str, function: DesignFunction, options: Mapping[str, Any]
                   ) -> dict[str, float]:
    """Compute a named design, once per process and, through the disk cache, once per machine.

    Parameters
    ----------
    name : str
        The design's name (part of the cache key).
    function : callable
        The design itself; the source of its folder is part of the cache key
        (:func:`twodof.design.cache.code_digest`).
    options : mapping
        Its keyword options.

    Returns
    -------
    dict
        FMU parameter name → value.

    Raises
    ------
    TypeError, ValueError
        From the design, for options it refuses.
    """
    try:
        key = json.dumps(dict(options), sort_keys=True, allow_nan=True)
    except TypeError:  # an option JSON cannot spell: compute, do not cache
        return dict(function(**options))
    return dict(_cached_design(name, function, key))


def _source_folder(function: DesignFunction) -> Path | None:
    try:
        return Path(inspect.getfile(function)).resolve().parent
    except (TypeError, OSError):  # a builtin or a function without a file
        return None


@functools.lru_cache(maxsize=128)
def _cached_design(name: str, function: DesignFunction, options_json: str
                   ) -> dict[str, float]:
    # once per process from here, once per machine from the disk cache (design.cache)
    source = _source_folder(function)
    kept = design_cache.load(name, options_json, source)
    if kept is not None:
        return kept
    # a line on a terminal (the CLI shows twodof.progress there): some designs take seconds
    _progress.info("computing design %s %s", name, options_json)
    values = dict(function(**json.loads(options_json)))
    design_cache.store(name, options_json, values, source)
    return values
