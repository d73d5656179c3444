"""The qube study: a QUBE-Servo 2, reduced-order 2DOF CNF against PD, reproduced.

A Quanser QUBE-Servo 2 with a reduced-order two-degree-of-freedom composite nonlinear
feedback controller against PD baselines (Pyrhönen, Koivisto & Vilkko).

Its modules: :mod:`~twodof.studies.qube.loop_margins` (Table II's margins and bandwidths,
Fig. 4's loops), :mod:`~twodof.studies.qube.analysis` (``[analysis] kind = "qube_loop"``),
:mod:`~twodof.studies.qube.designs` (``design = "qube_cnf"``) and
:mod:`~twodof.studies.qube.claims`; the CNF design itself is twodof's own
(:mod:`twodof.design.cnf_design`). Its scenarios are twodof's ``qube_*``.
"""

from __future__ import annotations

from twodof.studies.plugin import Study
from twodof.studies.qube.analysis import QUBE_LOOP
from twodof.studies.qube.designs import qube_cnf

__all__ = ["STUDY"]


def _claims() -> tuple:
    from twodof.studies.qube.claims import CLAIMS

    return CLAIMS


STUDY = Study(
    name="qube",
    title="Pyrhönen, Koivisto & Vilkko — QUBE-Servo 2: composite nonlinear feedback "
          "against PD",
    reference="Pyrhönen, Koivisto & Vilkko, A Reduced-Order 2DOF Composite Nonlinear "
              "Feedback Control for a Rotary DC Servo Motor",
    designs={"qube_cnf": qube_cnf},
    analyses={"qube_loop": QUBE_LOOP},
    claims=_claims,
)
