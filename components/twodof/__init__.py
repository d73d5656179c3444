"""twodof: FMI co-simulation components for two-degree-of-freedom servo control.

``twodof.load(scenario)``, ``twodof.run(scenario, ...)``,
``twodof.design_controller(plant_fmu, ...)`` and ``twodof.export_fmu(system, ...)`` are the
Python API (see :mod:`twodof.app.api`);
they are imported on first use.

This module is embedded in every FMU that twodof builds, so it must stay free of
imports: an FMU at run time needs only numpy and the Python standard library.
"""

__version__ = "0.1.0"

__all__ = ["__version__", "design_controller", "export_fmu", "load", "run"]

_API = ("design_controller", "export_fmu", "load", "run")

TYPE_CHECKING = False  # typing is not imported here; type checkers take it as true
if TYPE_CHECKING:
    from .app.api import design_controller, export_fmu, load, run


def __getattr__(name: str) -> object:
    """Import the API on first use (PEP 562), so FMUs and the CLI do not pay for it."""
    if name in _API:
        from .app import api

        return getattr(api, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
