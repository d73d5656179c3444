"""The names of the fmu layer's registries, in a module that imports nothing.

:mod:`twodof.fmu.builder` builds and finds the FMUs of each backend; the command line offers
the backends as the choices of ``--backend`` and so reads them from here, where they cost
no import of the builder (zipfile, threads, the component registry).
"""

from __future__ import annotations

__all__ = ["BACKENDS"]

#: The two implementations of every built-in FMU: native C99 (what non-Python hosts use)
#: and pythonfmu (the readable reference). They share one interface table.
BACKENDS: tuple[str, ...] = ("native", "python")
