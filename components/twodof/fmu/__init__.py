"""FMI layer: the slave base class, one thin script per FMU, and the builder.

Only :mod:`twodof.fmu.slave` and :mod:`twodof.fmu.unit_definitions` are embedded in the FMUs; they
import :mod:`twodof.models`, numpy, pythonfmu and the standard library, nothing else.
"""
