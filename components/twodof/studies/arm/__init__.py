"""The arm study: a DC-motor arm robot under optimal preview tracking, reproduced.

Optimal preview feedforward with a sampled-data H∞ feedback (She, Xin & Ohyama).

Its modules: :mod:`~twodof.studies.arm.preview_design` (the preview feedforward K1 and the
internal model), :mod:`~twodof.studies.arm.k2_synthesis` (the sampled-data H∞ K2),
:mod:`~twodof.studies.arm.sampled_data` (its analysis by lifting),
:mod:`~twodof.studies.arm.preview_analysis` (the loop over the α/β box),
:mod:`~twodof.studies.arm.k2_comparison`, :mod:`~twodof.studies.arm.designs`
(``design = "arm_preview"``) and :mod:`~twodof.studies.arm.claims`. It adds no
``[analysis]`` kind and no design figure (the paper has none). Its scenarios are twodof's
``arm_*``.
"""

from __future__ import annotations

from twodof.studies.arm.designs import arm_preview
from twodof.studies.plugin import Study

__all__ = ["STUDY"]


def _claims() -> tuple:
    from twodof.studies.arm.claims import CLAIMS

    return CLAIMS


STUDY = Study(
    name="arm",
    title="She, Xin & Ohyama — DC-motor arm robot: optimal preview tracking with a "
          "sampled-data H∞ feedback",
    reference="She, Xin & Ohyama, Two-Degree-of-Freedom Optimal Preview Tracking Control — "
              "A Mechatronic Design Example",
    designs={"arm_preview": arm_preview},
    claims=_claims,
)
