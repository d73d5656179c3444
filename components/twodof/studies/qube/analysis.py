"""The qube study's ``[analysis] kind = "qube_loop"``: the margins of Table II and Fig. 4.

It takes the case's controller (``CNFController`` or ``PDController``) and ``QubeServo2``
plant, rebuilds the continuous-time design from the parameters the case runs with, and
returns the figures of Table II (:func:`twodof.studies.qube.loop_margins.case_metrics`). For
the CNF controller both the initial (``ρ = 0``) and the final (``ρ = −β``) system are
analysed; their metrics carry the suffixes ``_initial`` and ``_final``. The run draws the
Nyquist curves of every case's loops (Fig. 4) as ``<scenario>_nyquist.<format>``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields
from typing import TYPE_CHECKING, Any

from twodof.studies.plugin import AnalysisKind, CaseAnalysis

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from twodof.cosim.master import Master
    from twodof.design.frequency import NyquistData
    from twodof.results.run_result import Result
    from twodof.scenario.loading import Case
    from twodof.studies.plugin import AnalysisFigure

__all__ = ["QUBE_LOOP", "nyquist_result_figure", "qube_loop_analysis"]

_KIND = "qube_loop"


def _qube_case(master: Master) -> tuple[str, dict[str, float], Any]:
    from twodof.models.qube import QubeParameters

    plant_name = master.component_of("plant", ("QubeServo2",), "analysis.kind", _KIND)
    plant_values = master.parameter_values(plant_name)
    plant = QubeParameters(**{f.name: float(plant_values[f.name])
                              for f in fields(QubeParameters)})
    ctrl = master.component_of("controller", ("CNFController", "PDController"),
                               "analysis.kind", _KIND)
    return (master.descriptions[ctrl].model_identifier, master.parameter_values(ctrl), plant)


def qube_loop_analysis(master: Master, case: Case) -> CaseAnalysis:
    """Table II figures and Fig. 4's Nyquist data of the case run by ``master``.

    Parameters
    ----------
    master : Master
        A checked master of a loop with a ``QubeServo2`` (role plant) and a
        ``CNFController`` or ``PDController`` (role controller).
    case : Case
        The case (its name only labels the curves).

    Returns
    -------
    CaseAnalysis
        ``metrics``: ``gain_margin`` [-] (inf when the Nyquist curve never crosses the
        negative real axis), ``phase_margin_deg`` [deg], ``stability_margin`` = min |1 + L|
        [-], ``crossover_frequency``, ``bandwidth_T`` (of L/(1+L)), ``bandwidth_filtered``
        (of G_f·L/(1+L), CNF only) and ``bandwidth_r_to_y`` [rad/s], loop broken at the
        plant input; ``data``: loop label (``"PD"``, or ``"ρ = 0"`` and ``"ρ = −β"``) →
        :class:`~twodof.design.frequency.NyquistData`.
    """
    from twodof.studies.qube.loop_margins import case_loops, case_metrics, nyquist

    identifier, values, plant = _qube_case(master)
    loops = {label: nyquist(L) for label, L in case_loops(identifier, values, plant).items()}
    return CaseAnalysis(case_metrics(identifier, values, plant), loops)


def nyquist_result_figure(result: Result,
                          loops: Mapping[str, Mapping[str, NyquistData]]) -> Figure:
    """Draw Fig. 4 from a result's qube-loop analyses.

    Parameters
    ----------
    result : Result
        The run (for the title).
    loops : mapping
        Case → loop label → Nyquist data (:func:`qube_loop_analysis`'s ``data``).

    Returns
    -------
    matplotlib.figure.Figure
        One curve per loop of every case (``case`` or ``case, ρ = 0`` …).
    """
    from twodof.plotting.figures import nyquist_figure

    curves = {}
    for case, case_loops in loops.items():
        for label, data in case_loops.items():
            curves[case if len(case_loops) == 1 else f"{case}, {label}"] = data
    title = (f"{result.scenario.title or result.scenario.name}: Nyquist plots of the loops "
             "at the plant input, r = 0 (seed 002, Fig. 4)")
    return nyquist_figure(curves, title=title)


def _figures(result: Result, loops: Mapping[str, Any]) -> list[AnalysisFigure]:
    return [("nyquist", "Nyquist plots (Fig. 4)", nyquist_result_figure(result, loops))]


#: The analysis kind the qube study registers.
QUBE_LOOP = AnalysisKind(
    analyse=qube_loop_analysis, figures=_figures,
    description="the QUBE-Servo 2's loop (CNFController or PDController and QubeServo2): "
                "the margins and bandwidths of Table II, and Fig. 4's Nyquist curves")
