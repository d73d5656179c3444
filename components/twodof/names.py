"""The names of the top-level registries, in a module that imports nothing.

The test signals of :mod:`twodof.identify`, the figure formats of :mod:`twodof.plotting`
and the papers of :mod:`twodof.claims` and :mod:`twodof.report` are defined here; those
modules import numpy, scipy, pandas or matplotlib, and the command line, which offers these
names as the choices of its options, must not (``twodof list`` and ``twodof --help`` start
in the time Python itself takes). The layers keep theirs the same way:
:mod:`twodof.fmu.names`, :mod:`twodof.cosim.names`, :mod:`twodof.design.names`.
"""

from __future__ import annotations

__all__ = ["FIGURE_FORMATS", "PAPERS", "TESTS"]

#: Test signals :func:`twodof.identify.run_test` applies.
TESTS: tuple[str, ...] = ("step", "pulse", "chirp")

#: File formats a figure can be written in (``twodof run --format``).
FIGURE_FORMATS: tuple[str, ...] = ("png", "svg", "pdf")

#: Seed → the paper it reproduces (the claims of :mod:`twodof.claims` are about these; the
#: report's section headings).
PAPERS: dict[str, str] = {
    "000": "Chen & Tsai — belt-driven servo: H∞ loop shaping, double-loop, reference "
           "feedforward and dynamic switching",
    "001": "She, Xin & Ohyama — DC-motor arm robot: optimal preview tracking with a "
           "sampled-data H∞ feedback",
    "002": "Pyrhönen, Koivisto & Vilkko — QUBE-Servo 2: composite nonlinear feedback "
           "against PD",
}
