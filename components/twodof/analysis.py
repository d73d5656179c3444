"""Frequency-domain analysis of a scenario case, from the parameters its FMUs run with.

``[analysis] kind = "qube_loop"`` takes the case's controller (``CNFController`` or
``PDController``) and ``QubeServo2`` plant, reads every parameter as the case sets it (the
FMU's start value unless the scenario overrides it), rebuilds the continuous-time design
and returns the figures of seed 002's Table II. For the CNF controller both the initial
(``ρ = 0``) and the final (``ρ = −β``) system are analysed; their metrics carry the suffixes
``_initial`` and ``_final``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields
from typing import Any

import control
import numpy as np

from twodof.cosim.master import Master
from twodof.design.cnf import CNFDesign
from twodof.design.qube_analysis import cnf_loop, cnf_r_to_y, loop_metrics, pd_loop, pd_r_to_y
from twodof.errors import ConfigError
from twodof.models.cnf import STRUCTURED_NAMES
from twodof.models.qube import QubeParameters

__all__ = ["qube_loop_metrics"]

_METRICS = ("gain_margin", "phase_margin_deg", "stability_margin", "crossover_frequency",
            "bandwidth_T", "bandwidth_filtered", "bandwidth_r_to_y")


def _values(master: Master, name: str) -> dict[str, Any]:
    desc = master.descriptions[name]
    values: dict[str, Any] = {}
    for var in desc.variables.values():
        if var.causality == "parameter" and var.start is not None:
            values[var.name] = float(var.start) if var.type == "Real" else var.start
    component = next(c for c in master.loop.components if c.name == name)
    values.update(component.parameters)
    return values


def _component(master: Master, role: str, identifiers: tuple[str, ...]) -> str:
    for comp in master.loop.components:
        if comp.role == role and master.descriptions[comp.name].model_identifier in identifiers:
            return comp.name
    raise ConfigError(f"needs a {role} FMU among {', '.join(identifiers)}",
                      key="analysis.kind", value="qube_loop")


def _cnf_design(p: Mapping[str, float], plant: QubeParameters) -> CNFDesign:
    A, B, C = plant.state_space()
    g = {field: float(p[name]) for field, name in STRUCTURED_NAMES.items()}
    K = np.array([g["K1"], g["K2"]])
    return CNFDesign(
        A=A, B=B, C=C, K=K, Rs=g["Rs"], P=np.full((2, 2), np.nan),
        Kn=np.array([g["Kn1"], g["Kn2"]]), L_R=g["L_R"], F=g["F"], G=g["G"], H=g["H"],
        filter_num=(g["Tz"], 1.0), filter_den=(g["Tp"], 1.0),
        poles=np.linalg.eigvals(A - B @ K[None, :]),
    )


def qube_loop_metrics(master: Master) -> dict[str, float]:
    """Table II figures of the case run by ``master`` (loop broken at the plant input).

    Returns
    -------
    dict
        ``gain_margin`` [-] (inf when the Nyquist curve never crosses the negative real
        axis), ``phase_margin_deg`` [deg], ``stability_margin`` = min |1 + L| [-],
        ``crossover_frequency``, ``bandwidth_T`` (of L/(1+L)), ``bandwidth_filtered``
        (of G_f·L/(1+L), CNF only) and ``bandwidth_r_to_y`` [rad/s]; CNF metrics end in
        ``_initial`` / ``_final``.
    """
    plant_name = _component(master, "plant", ("QubeServo2",))
    plant_values = _values(master, plant_name)
    plant = QubeParameters(**{f.name: float(plant_values[f.name])
                              for f in fields(QubeParameters)})
    ctrl = _component(master, "controller", ("CNFController", "PDController"))
    p = _values(master, ctrl)
    results: dict[str, float] = {}
    if master.descriptions[ctrl].model_identifier == "PDController":
        L = pd_loop(p["Kp"], p["Kd"], p["omega_f"], plant)
        ry = pd_r_to_y(p["Kp"], p["Kd"], p["omega_f"], p["b"], p["c"], plant)
        metrics = loop_metrics(L, closed_loop_r_to_y=ry)
        results.update({k: metrics[k] for k in _METRICS if k != "bandwidth_filtered"})
        return results
    design = _cnf_design(p, plant)
    gf = (design.filter_num, design.filter_den)
    for suffix, rho in (("initial", 0.0), ("final", -float(p["beta"]))):
        metrics = loop_metrics(cnf_loop(design, rho),
                               reference_filter=control.tf(*gf),
                               closed_loop_r_to_y=cnf_r_to_y(design, rho))
        results.update({f"{k}_{suffix}": metrics[k] for k in _METRICS})
    return results
