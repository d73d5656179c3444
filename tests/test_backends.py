"""Every shipped scenario gives the same time series on the native and on the pythonfmu FMUs.

The native FMUs are C translations of the Python models (same algorithms, same order of
the operations that matter). They are not bit-identical everywhere: numpy's matrix products
sum in another order and fuse multiply-adds where the C code (``-ffp-contract=off``) does
not, so exact values differ by a few ulps per step, which the stable loops damp. The bound
is 1e-12 of each signal's range (at least 1): a quantized output that flipped a count would
differ by a whole count (≥ 1e-6 of any range here), so equal counts are implied.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from twodof.cosim.master import Master
from twodof.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = sorted((ROOT / "scenarios").glob("*.toml"))
RELATIVE = 1e-12  # see the module docstring

pytestmark = pytest.mark.fmu


def _run(path: Path, fmu_dir: Path, backend: str) -> dict[str, pd.DataFrame]:
    scenario = load_scenario(path, fmu_dir, backend=backend)
    frames = {}
    for case in scenario.cases:
        master = Master(case.loop)
        frames[case.name] = master.run()
    return frames


def _worst(native: pd.DataFrame, python: pd.DataFrame) -> tuple[float, str]:
    assert list(native.columns) == list(python.columns)
    assert len(native) == len(python)  # same length: a diverging case stops at the same row
    worst, where = 0.0, ""
    for column in native.columns:
        a, b = native[column].to_numpy(), python[column].to_numpy()
        finite = np.isfinite(b)
        assert (np.isfinite(a) == finite).all(), column
        if not finite.any():
            continue
        span = max(1.0, float(np.ptp(b[finite])))
        diff = float(np.max(np.abs(a[finite] - b[finite]))) / span
        if diff > worst:
            worst, where = diff, column
    return worst, where


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_native_and_pythonfmu_runs_are_equal(path: Path, fmu_dir: Path, thirdparty: Path
                                             ) -> None:
    native = _run(path, fmu_dir, "native")
    python = _run(path, fmu_dir, "python")
    assert list(native) == list(python)
    for case in native:
        worst, where = _worst(native[case], python[case])
        assert worst <= RELATIVE, f"{path.stem}.{case}: {where} differs by {worst:.3g} of its range"
