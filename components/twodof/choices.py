"""The names a user chooses between, in one module that imports nothing.

Every registry of choices lives here, one source per fact: the FMU backends
(:mod:`twodof.fmu.builder`), the tick-loop engines (:mod:`twodof.cosim.kernel`), the model
structures of identification (:mod:`twodof.design.identification`), the controller kinds
of tuning (:mod:`twodof.design.tuning`), the test signals (:mod:`twodof.app.identify`) and the
figure formats (:mod:`twodof.plotting.figures`). (The studies and what they add are found at run
time: :mod:`twodof.studies.discovery`.) Those modules import numpy, scipy, pandas or matplotlib; the
command line offers these names as the choices of its options and must not (``twodof list``
and ``twodof --help`` start in the time Python itself takes). Every layer may import this
module (``tests/test_import_rules.py``): it imports nothing.
"""

from __future__ import annotations

__all__ = ["BACKENDS", "CONTROLLERS", "ENGINES", "FIGURE_FORMATS", "FMI_VERSIONS", "STRUCTURES",
           "TESTS"]

#: The two implementations of every built-in FMU: native C99 (what non-Python hosts use)
#: and pythonfmu (the readable reference). They share one interface table.
BACKENDS: tuple[str, ...] = ("native", "python")


#: How the master steps its ticks: ``auto`` (compiled where available, else Python),
#: ``compiled`` (fail in one line if unavailable) or ``python`` (the reference loop).
ENGINES: tuple[str, ...] = ("auto", "compiled", "python")


#: The FMI versions the master runs and a scenario's ``fmi`` key (``run --fmi``) chooses.
FMI_VERSIONS: tuple[int, ...] = (2, 3)


#: Model structures of the identification, from the simplest (fewest parameters) to the
#: most general.
STRUCTURES: tuple[str, ...] = ("integrator", "first_order", "integrator_lag", "second_order")

#: controller kind → FMU it is baked into
CONTROLLERS: dict[str, str] = {"pd": "PDController", "linear": "CNFController",
                               "cnf": "CNFController"}


#: Test signals :func:`twodof.app.identify.run_test` applies.
TESTS: tuple[str, ...] = ("step", "pulse", "chirp")

#: File formats a figure can be written in (``twodof run --format``).
FIGURE_FORMATS: tuple[str, ...] = ("png", "svg", "pdf")
