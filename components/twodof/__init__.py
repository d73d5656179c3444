"""twodof: FMI co-simulation components for two-degree-of-freedom servo control.

This module is embedded in every FMU that twodof builds, so it must stay free of
imports: an FMU at run time needs only numpy and the Python standard library.
"""

__version__ = "0.1.0"
