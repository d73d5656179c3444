"""Frequency-domain analysis of a scenario case, from the parameters its FMUs run with.

This module only reads a :class:`~twodof.cosim.master.Master`: it finds the case's plant and
controller FMUs and the parameter values they run with (the FMU's start value unless the
scenario overrides it) and hands them to the per-paper analysis of the design layer, where
the numbers are computed:

* seed 000 — :mod:`twodof.design.belt_analysis` (:func:`belt_loop_analysis`);
* seed 002 — :mod:`twodof.design.qube_analysis` (:func:`qube_loop_metrics`);
* seed 001 has no ``[analysis]`` kind: its loop analysis (spectral radius over the α/β box,
  linear-loop simulation) is :mod:`twodof.design.preview_analysis`, its sampled-data H∞
  analysis :mod:`twodof.design.sampled_data`.

``[analysis] kind = "belt_loop"`` takes the case's ``Switching2DOFController`` and
``BeltServoPlant``, rebuilds K, C, P_n, ψ and the plant of the selected belt from the
parameters the case runs with, and returns the figures of seed 000 (γ_opt, bandwidths,
‖W_u Ω‖∞, ω_R) together with |T|, |S|, |Ω| of the case's structure on a frequency grid, both
continuous and as the sampled-data loop at the controller's period (the latter is what a
co-simulation measures exactly).

``[analysis] kind = "qube_loop"`` takes the case's controller (``CNFController`` or
``PDController``) and ``QubeServo2`` plant, rebuilds the continuous-time design and returns
the figures of seed 002's Table II. For the CNF controller both the initial (``ρ = 0``) and
the final (``ρ = −β``) system are analysed; their metrics carry the suffixes ``_initial`` and
``_final``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import fields

from twodof.cosim.master import Master
from twodof.design.belt_analysis import BELT_GRID, BeltAnalysis, case_analysis
from twodof.design.frequency import NyquistData
from twodof.design.qube_analysis import case_loops, case_metrics, nyquist
from twodof.errors import ConfigError
from twodof.models.belt import belt_from_code
from twodof.models.qube import QubeParameters

__all__ = ["BELT_GRID", "BeltAnalysis", "belt_loop_analysis", "qube_loop_metrics",
           "qube_loop_nyquist"]


def _component(master: Master, role: str, identifiers: tuple[str, ...]) -> str:
    for comp in master.loop.components:
        if comp.role == role and master.descriptions[comp.name].model_identifier in identifiers:
            return comp.name
    raise ConfigError(f"needs a {role} FMU among {', '.join(identifiers)}",
                      key="analysis.kind", value="qube_loop")


def _qube_case(master: Master) -> tuple[str, dict[str, float], QubeParameters]:
    plant_name = _component(master, "plant", ("QubeServo2",))
    plant_values = master.parameter_values(plant_name)
    plant = QubeParameters(**{f.name: float(plant_values[f.name])
                              for f in fields(QubeParameters)})
    ctrl = _component(master, "controller", ("CNFController", "PDController"))
    return (master.descriptions[ctrl].model_identifier, master.parameter_values(ctrl), plant)


def qube_loop_nyquist(master: Master) -> dict[str, NyquistData]:
    """Nyquist data of the loops of the case run by ``master`` (seed 002, Fig. 4).

    Parameters
    ----------
    master : Master
        As :func:`qube_loop_metrics`.

    Returns
    -------
    dict of str to NyquistData
        ``"PD"``, or ``"ρ = 0"`` and ``"ρ = −β"`` for the CNF
        (:func:`twodof.design.qube_analysis.case_loops`).
    """
    return {label: nyquist(L) for label, L in case_loops(*_qube_case(master)).items()}


def qube_loop_metrics(master: Master) -> dict[str, float]:
    """Table II figures of the case run by ``master`` (loop broken at the plant input).

    Parameters
    ----------
    master : Master
        A checked master of a loop with a ``QubeServo2`` (role plant) and a ``CNFController``
        or ``PDController`` (role controller).

    Returns
    -------
    dict
        ``gain_margin`` [-] (inf when the Nyquist curve never crosses the negative real
        axis), ``phase_margin_deg`` [deg], ``stability_margin`` = min |1 + L| [-],
        ``crossover_frequency``, ``bandwidth_T`` (of L/(1+L)), ``bandwidth_filtered``
        (of G_f·L/(1+L), CNF only) and ``bandwidth_r_to_y`` [rad/s]; CNF metrics end in
        ``_initial`` / ``_final`` (:func:`twodof.design.qube_analysis.case_metrics`).
    """
    return case_metrics(*_qube_case(master))


def belt_loop_analysis(master: Master, frequencies: Sequence[float] = ()) -> BeltAnalysis:
    """Seed 000 figures of the case run by ``master``.

    Parameters
    ----------
    master : Master
        A checked master of a loop with a ``Switching2DOFController`` (role controller) and
        a ``BeltServoPlant`` (role plant).
    frequencies : sequence of float
        [rad/s] Where to report the case's |T| (those of a frequency-response test).

    Returns
    -------
    BeltAnalysis
        :func:`twodof.design.belt_analysis.case_analysis` of the plant of the selected belt
        and the controller's parameters, the sampled-data loop at the controller's period.
    """
    plant_name = _component(master, "plant", ("BeltServoPlant",))
    ctrl_name = _component(master, "controller", ("Switching2DOFController",))
    pv = master.parameter_values(plant_name)
    plant = belt_from_code(int(pv["belt"]), float(pv["k_belt"]), float(pv["c_belt"]),
                           **{n: float(pv[n]) for n in ("K_t", "J_m", "J_l", "B_m", "B_l")})
    return case_analysis(plant, master.parameter_values(ctrl_name),
                         master.strides[ctrl_name] * master.step, frequencies)
