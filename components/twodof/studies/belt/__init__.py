"""The belt study: a belt-driven servo under H∞ loop-shaping 2DOF control, reproduced.

Double-loop, reference-feedforward and dynamic-switching control (Chen & Tsai).

Its modules: :mod:`~twodof.studies.belt.hinf_design` (the design of K and C),
:mod:`~twodof.studies.belt.loop_analysis` (the loops' frequency responses and robust
stability), :mod:`~twodof.studies.belt.analysis` (``[analysis] kind = "belt_loop"``),
:mod:`~twodof.studies.belt.designs` (``design = "belt_2dof"``),
:mod:`~twodof.studies.belt.design_figures` (the design figures) and
:mod:`~twodof.studies.belt.claims`. Its scenarios are twodof's ``belt_*``.
"""

from __future__ import annotations

from twodof.studies.belt.analysis import BELT_LOOP
from twodof.studies.belt.designs import belt_2dof
from twodof.studies.plugin import Study

__all__ = ["STUDY"]


def _figures() -> list:
    from twodof.studies.belt.design_figures import belt_design_figures

    return belt_design_figures()


def _claims() -> tuple:
    from twodof.studies.belt.claims import CLAIMS

    return CLAIMS


STUDY = Study(
    name="belt",
    title="Chen & Tsai — belt-driven servo: H∞ loop shaping, double-loop, reference "
          "feedforward and dynamic switching",
    reference="Chen & Tsai, Dynamic Switching of Two Degree-of-Freedom Control for "
              "Belt-Driven Servomechanism, IEEE Access, 2018",
    designs={"belt_2dof": belt_2dof},
    analyses={"belt_loop": BELT_LOOP},
    figures=_figures,
    claims=_claims,
)
