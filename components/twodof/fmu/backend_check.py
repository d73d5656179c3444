"""Are two FMUs of one component the same model? Step both alike and compare every value.

``twodof build path/to/model.py`` builds a component's pythonfmu FMU and its native FMU
from two sources (the model file and the C file) and calls :func:`compare_fmus` on them:
the same input sequence, the same step sizes, and every output and local read after every
step must agree to the bit. The inputs are seeded pseudo-random values that cross each
actuating input's limits (:func:`input_ranges`, so the saturation is exercised) and include
the limits themselves;
quantized outputs are compared as they leave the FMU and through their exact values.

Either FMI version works (fmpy's FMU2Slave or FMU3Slave), both FMUs of one version.
"""

from __future__ import annotations

import shutil
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from fmpy import extract, read_model_description

from ..models.interface import Interface

__all__ = ["BackendMismatchError", "Comparison", "compare_fmus", "input_ranges"]


class BackendMismatchError(ValueError):
    """Two FMUs of one component disagree: the message names the variable, step and values."""


@dataclass(frozen=True)
class Comparison:
    """What :func:`compare_fmus` checked.

    Attributes
    ----------
    steps : int
        Communication steps taken by each FMU.
    step_size : float
        Their size [s].
    variables : tuple of str
        The outputs and locals compared after every step (and after initialization).
    """

    steps: int
    step_size: float
    variables: tuple[str, ...]

    def __str__(self) -> str:
        return (f"agree bit for bit over {self.steps} steps of {self.step_size:g} s "
                f"({len(self.variables)} outputs and locals)")


def _bits(value: float) -> bytes:
    return struct.pack("<d", value)


def input_ranges(interface: Interface) -> dict[str, tuple[float, float]]:
    """Return each actuating input's limits as its table declares them (the limits' starts).

    Parameters
    ----------
    interface : Interface
        The component's table.

    Returns
    -------
    dict of str to (float, float)
        Input name → (lower, upper) in its unit, for the inputs with ``limits``.
    """
    return {i.name: (float(interface.start(i.limits[0])), float(interface.start(i.limits[1])))
            for i in interface.inputs if i.limits}


def _inputs(description: Any, ranges: dict[str, tuple[float, float]], steps: int,
            seed: int) -> tuple[list[Any], np.ndarray]:
    """Return the Real inputs and a (steps, n) array of values for them."""
    inputs = [v for v in description.modelVariables
              if v.causality == "input" and v.type in ("Real", "Float64") and not v.dimensions]
    rng = np.random.default_rng(seed)
    columns = []
    for var in inputs:
        lower, upper = ranges.get(var.name, (-1.0, 1.0))
        if not (np.isfinite(lower) and np.isfinite(upper) and upper > lower):
            lower, upper = -1.0, 1.0
        span = upper - lower
        column = rng.uniform(lower - 0.25 * span, upper + 0.25 * span, steps)
        column[: min(steps, 4)] = [lower, upper, 0.0, lower + span / 3][: min(steps, 4)]
        columns.append(column)
    return inputs, (np.column_stack(columns) if columns else np.zeros((steps, 0)))


def _trace(path: Path, steps: int, step_size: float, seed: int,
           ranges: dict[str, tuple[float, float]]) -> tuple[list[str], np.ndarray]:
    """Step the FMU at ``path``; return the names read and a (steps + 1, n) array of values."""
    description = read_model_description(str(path))
    inputs, values = _inputs(description, ranges, steps, seed)
    read = [v for v in description.modelVariables
            if v.causality in ("output", "local") and not v.dimensions
            and v.type in ("Real", "Float64")]
    in_vrs = [v.valueReference for v in inputs]
    out_vrs = [v.valueReference for v in read]
    unzipped = extract(str(path))
    fmi3 = description.fmiVersion.startswith("3")
    try:
        if fmi3:
            from fmpy.fmi3 import FMU3Slave

            slave: Any = FMU3Slave(guid=description.guid, unzipDirectory=unzipped,
                                   modelIdentifier=description.coSimulation.modelIdentifier,
                                   instanceName="compared")
            slave.instantiate()
            slave.enterInitializationMode(startTime=0.0)
            slave.exitInitializationMode()
            get, put = slave.getFloat64, slave.setFloat64
        else:
            from fmpy.fmi2 import FMU2Slave

            slave = FMU2Slave(guid=description.guid, unzipDirectory=unzipped,
                              modelIdentifier=description.coSimulation.modelIdentifier,
                              instanceName="compared")
            slave.instantiate()
            slave.setupExperiment(startTime=0.0)
            slave.enterInitializationMode()
            slave.exitInitializationMode()
            get, put = slave.getReal, slave.setReal
        rows = [get(out_vrs) if out_vrs else []]
        for k in range(steps):
            if in_vrs:
                put(in_vrs, [float(x) for x in values[k]])
            slave.doStep(k * step_size, step_size)
            rows.append(get(out_vrs) if out_vrs else [])
        slave.terminate()
        slave.freeInstance()
    finally:
        shutil.rmtree(unzipped, ignore_errors=True)
    return [v.name for v in read], np.array(rows, dtype=float).reshape(steps + 1, len(read))


def compare_fmus(first: Path | str, second: Path | str, *, steps: int = 500,
                 step_size: float | None = None, seed: int = 29,
                 ranges: dict[str, tuple[float, float]] | None = None) -> Comparison:
    """Step two FMUs of one component alike and check that every value agrees to the bit.

    Parameters
    ----------
    first, second : Path or str
        The two FMUs (e.g. the pythonfmu and the native FMU), of one FMI version.
    steps : int
        Communication steps of each.
    step_size : float, optional
        Their size [s]; default the ``DefaultExperiment`` step of ``first``, else 1 ms.
    seed : int
        Seed of the input sequence.
    ranges : dict of str to (float, float), optional
        Input name → the range its values are drawn around (:func:`input_ranges`: the
        limits, crossed by a quarter of their span on each side); default ``[-1, 1]``.

    Returns
    -------
    Comparison
        What was compared.

    Raises
    ------
    BackendMismatchError
        They declare other outputs and locals, or a value differs: one line naming the
        variable, the step and both values.
    """
    if step_size is None:
        experiment = read_model_description(str(first)).defaultExperiment
        given = None if experiment is None else experiment.stepSize
        step_size = float(given) if given else 1e-3
    names_a, trace_a = _trace(Path(first), steps, step_size, seed, ranges or {})
    names_b, trace_b = _trace(Path(second), steps, step_size, seed, ranges or {})
    if names_a != names_b:
        raise BackendMismatchError(f"{first} and {second} read other variables: "
                                   f"{_differing(names_a, names_b)}")
    differ = trace_a.view(np.int64) != trace_b.view(np.int64)
    if differ.any():
        row, column = (int(i) for i in np.argwhere(differ)[0])
        raise BackendMismatchError(
            f"{names_a[column]} differs after step {row} (t = {row * step_size:g} s): "
            f"{float(trace_a[row, column])!r} in {first}, {float(trace_b[row, column])!r} in "
            f"{second}")
    return Comparison(steps, step_size, tuple(names_a))


def _differing(a: Sequence[str], b: Sequence[str]) -> str:
    only_a, only_b = sorted(set(a) - set(b)), sorted(set(b) - set(a))
    return f"only the first has {only_a or 'none'}, only the second {only_b or 'none'}"
