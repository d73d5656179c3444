"""The names of the cosim layer's registries, in a module that imports nothing.

:mod:`twodof.cosim.kernel` builds and loads the compiled tick loop; the command line offers
the engines as the choices of ``--engine`` and so reads them from here, where they cost no
import of the kernel's loader (ctypes, subprocess, hashlib).
"""

from __future__ import annotations

__all__ = ["ENGINES"]

#: How the master steps its ticks: ``auto`` (compiled where available, else Python),
#: ``compiled`` (fail in one line if unavailable) or ``python`` (the reference loop).
ENGINES: tuple[str, ...] = ("auto", "compiled", "python")
