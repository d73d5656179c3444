"""Run an execution of libcosim (libcosimpy 0.0.6) and read its samples, for the tests.

libcosimpy trims the lists a read returns by counting zero step numbers, so a read that
includes step 0 loses its last sample: two overlapping reads keyed by step number give
every sample. A slave with a step-size hint is sampled at its own steps only (0, 2, 4 ...
for a period of two base steps); the samples are keyed by step number so both cases read
alike.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any


def observe(execution: Any, signals: Iterable[str]) -> tuple[Any, dict[str, tuple[int, int]]]:
    """Start a time series of each ``component.variable`` (Real); return the observer.

    Returns
    -------
    observer, dict of str to (int, int)
        The time-series observer, and each signal's slave index and value reference.
    """
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimObserver import CosimObserver

    observer = CosimObserver.create_time_series()
    execution.add_observer(observer)
    observed = {}
    for signal in signals:
        comp, _, var = signal.partition(".")
        slave = execution.slave_index_from_instance_name(comp)
        refs = {v.name.decode(): v.reference for v in execution.slave_variables(slave)}
        assert observer.start_time_series(slave, refs[var], CosimVariableType.REAL)
        observed[signal] = (slave, refs[var])
    return observer, observed


def samples(observer: Any, slave: int, vr: int, n: int) -> dict[int, tuple[int, float]]:
    """Return ``step number → (time [ns], value)`` of steps 0..n of one observed variable."""
    found: dict[int, tuple[int, float]] = {}
    for first, count in ((0, n + 2), (1, n + 1)):
        times, steps, values = observer.time_series_real_samples(slave, vr, first, count)
        for t, k, v in zip(times, steps, values, strict=True):
            if int(k) <= n:
                found[int(k)] = (int(t), float(v))
    return found


def run_observed(execution: Any, signals: Iterable[str], stop: float, n: int
                 ) -> dict[str, dict[int, tuple[int, float]]]:
    """Observe ``signals``, simulate until ``stop`` [s] and return each one's samples."""
    observer, observed = observe(execution, signals)
    assert execution.simulate_until(round(stop * 1e9))
    return {s: samples(observer, slave, vr, n) for s, (slave, vr) in observed.items()}
