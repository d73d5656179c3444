"""The names of the design layer's registries, in a module that imports nothing.

:mod:`twodof.design.identification` fits the model structures and
:mod:`twodof.design.tuning` tunes the controllers; both import numpy and scipy. The command
line offers the structures and the controllers as the choices of ``--structure`` and
``--controller`` and so reads them from here, where they cost no import of the numerical
stack.
"""

from __future__ import annotations

__all__ = ["CONTROLLERS", "STRUCTURES"]

#: Model structures of the identification, from the simplest (fewest parameters) to the
#: most general.
STRUCTURES: tuple[str, ...] = ("integrator", "first_order", "integrator_lag", "second_order")

#: controller kind → FMU it is baked into
CONTROLLERS: dict[str, str] = {"pd": "PDController", "linear": "CNFController",
                               "cnf": "CNFController"}
