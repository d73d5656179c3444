"""The belt study's ``[analysis] kind = "belt_loop"``: the case's loop in the frequency domain.

It takes the case's ``Switching2DOFController`` and ``BeltServoPlant``, rebuilds K, C, P_n,
ψ and the plant of the selected belt from the parameters the case runs with, and returns
the figures of the paper (γ_opt, bandwidths, ‖W_u Ω‖∞, ω_R) with |T|, |S|, |Ω| of the
case's structure on a frequency grid, both continuous and as the sampled-data loop at the
controller's period (the latter is what a co-simulation measures exactly):
:func:`twodof.studies.belt.loop_analysis.case_analysis` computes them. The run writes them
as ``frequency_response.csv`` (long format) and a Fig. 11-like figure.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from twodof.studies.plugin import AnalysisKind, CaseAnalysis

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

    from twodof.cosim.master import Master
    from twodof.results.run_result import Result
    from twodof.scenario.loading import Case
    from twodof.studies.belt.loop_analysis import BeltAnalysis
    from twodof.studies.plugin import AnalysisFigure

__all__ = ["BELT_LOOP", "belt_loop_analysis", "frequency_figure"]

_KIND = "belt_loop"


def belt_loop_analysis(master: Master, case: Case) -> CaseAnalysis:
    """Compute the paper's figures of the case run by ``master``.

    Parameters
    ----------
    master : Master
        A checked master of a loop with a ``Switching2DOFController`` (role controller) and
        a ``BeltServoPlant`` (role plant).
    case : Case
        The case; |T| is also reported at the frequencies of its frequency-response
        metrics [rad/s].

    Returns
    -------
    CaseAnalysis
        ``metrics`` of :class:`~twodof.studies.belt.loop_analysis.BeltAnalysis`, and the
        analysis itself as ``data``.
    """
    from twodof.models.belt import belt_from_code
    from twodof.studies.belt.loop_analysis import case_analysis

    plant_name = master.component_of("plant", ("BeltServoPlant",), "analysis.kind", _KIND)
    ctrl_name = master.component_of("controller", ("Switching2DOFController",),
                                    "analysis.kind", _KIND)
    pv = master.parameter_values(plant_name)
    plant = belt_from_code(int(pv["belt"]), float(pv["k_belt"]), float(pv["c_belt"]),
                           **{n: float(pv[n]) for n in ("K_t", "J_m", "J_l", "B_m", "B_l")})
    frequencies = case.metrics.frequencies if case.metrics is not None else ()
    analysis = case_analysis(plant, master.parameter_values(ctrl_name),
                             master.strides[ctrl_name] * master.step, frequencies)
    return CaseAnalysis(analysis.metrics, analysis)


def frequency_figure(result: Result, analyses: Mapping[str, BeltAnalysis]) -> Figure:
    """Draw the Fig. 11-like magnitude plots of a result's belt-loop analyses.

    Parameters
    ----------
    result : Result
        The run (its frequency-response metrics are drawn as markers).
    analyses : mapping of str to BeltAnalysis
        Case → its analysis (not empty).

    Returns
    -------
    matplotlib.figure.Figure
        |T|, |S| and |Ω| per structure, with the co-simulated gains as markers.
    """
    from twodof.plotting.figures import frequency_response_figure

    metrics = result.metric_values
    first = next(iter(analyses.values()))
    markers = {}
    for case in analyses:
        w = [metrics.get(f"{case}.frequency[{i}]") for i in range(1, 64)]
        gains = [metrics.get(f"{case}.gain[{i}]") for i in range(1, 64)]
        points = [(f, g) for f, g in zip(w, gains, strict=True) if f is not None]
        if points:
            markers[f"{case} (co-simulated)"] = (np.array([p[0] for p in points]),
                                                 np.array([p[1] for p in points]))
    return frequency_response_figure(
        first.frequency,
        {"tracking |T|": {c: a.T for c, a in analyses.items()},
         "disturbance |S|": {c: a.S for c, a in analyses.items()},
         "robust stability |Omega|": {c: a.Omega for c, a in analyses.items()}},
        title=result.scenario.title or result.scenario.name,
        bounds={"robust stability |Omega|": ("1/|Wu|", first.inverse_Wu)},
        markers={"tracking |T|": markers})


def _tables(result: Result, analyses: Mapping[str, Any]) -> dict[str, pd.DataFrame]:
    """``frequency_response.csv``: |T|, |S|, |Ω| and 1/|W_u| of every case, long format."""
    import pandas as pd

    rows = [pd.DataFrame({"case": case, "structure": a.structure, "frequency": a.frequency,
                          "abs_T": np.abs(a.T), "abs_S": np.abs(a.S),
                          "abs_Omega": np.abs(a.Omega), "inverse_abs_Wu": a.inverse_Wu})
            for case, a in analyses.items()]
    return {"frequency_response.csv": pd.concat(rows, ignore_index=True)}


def _figures(result: Result, analyses: Mapping[str, Any]) -> list[AnalysisFigure]:
    return [("frequency", "frequency responses of the designs",
             frequency_figure(result, analyses))]


#: The analysis kind the belt study registers.
BELT_LOOP = AnalysisKind(
    analyse=belt_loop_analysis, tables=_tables, figures=_figures,
    description="the belt servo's loop (Switching2DOFController and BeltServoPlant): "
                "gamma_opt, bandwidths, robust stability, |T|, |S|, |Omega| on a grid")
