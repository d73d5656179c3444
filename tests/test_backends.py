"""Every shipped scenario gives the same time series on the native and on the pythonfmu FMUs.

The native FMUs are C translations of the Python models: the same algorithms with the same
operations in the same order. The Python models never hand a sum to the BLAS (whose order
and fused multiply-adds depend on the CPU): matrix exponential, solve, products and dot
products are index-order loops (``twodof.models.linear``), which the C code repeats without
fused multiply-adds (``-ffp-contract=off``). So the runs are equal to the bit, NaNs in the
same places; that is stricter than the issue's bound of 1e-12 of each signal's range, and a
difference of any size here is a bug.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from twodof.cosim.master import Master
from twodof.scenario.loading import load_scenario
from twodof.scenario.resolve import resolve_scenario

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = sorted((ROOT / "scenarios").glob("*.toml"))

pytestmark = pytest.mark.fmu


def _run(path: Path, fmu_dir: Path, backend: str) -> dict[str, pd.DataFrame]:
    scenario = resolve_scenario(load_scenario(path, fmu_dir, backend=backend))
    frames = {}
    for case in scenario.cases:
        master = Master(case.loop)
        frames[case.name] = master.run()
    return frames


def _differing(native: pd.DataFrame, python: pd.DataFrame) -> list[str]:
    """Columns that are not equal to the bit (NaN equal to NaN), each with its largest gap."""
    assert list(native.columns) == list(python.columns)
    assert len(native) == len(python)  # same length: a diverging case stops at the same row
    differing = []
    for column in native.columns:
        a, b = native[column].to_numpy(), python[column].to_numpy()
        if not np.array_equal(a, b, equal_nan=True):
            finite = np.isfinite(a) & np.isfinite(b)
            gap = float(np.max(np.abs(a[finite] - b[finite]))) if finite.any() else np.nan
            differing.append(f"{column} (by up to {gap:.3g})")
    return differing


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_native_and_pythonfmu_runs_are_equal(path: Path, fmu_dir: Path, thirdparty: Path
                                             ) -> None:
    native = _run(path, fmu_dir, "native")
    python = _run(path, fmu_dir, "python")
    assert list(native) == list(python)
    for case in native:
        assert not _differing(native[case], python[case]), f"{path.stem}.{case}"
