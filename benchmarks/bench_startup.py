"""Start-up cost of the command line: from process start to the first FMU step.

Spawns ``python -m twodof run SCENARIO`` (FMUs already built) several times and prints,
per run, the wall-clock time from just before the process was spawned to the first call
of the master's tick loop (every FMU instantiated and initialized, nothing stepped yet),
and to the end of the process. Also prints the modules the command imports that a plain
run should not need.

    python benchmarks/bench_startup.py [--scenario qube_pd_step] [--repeat 5]

It prints figures; it asserts nothing (see tests/test_api.py for the import checks).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

_CHILD = r"""
import json, os, sys, time
import twodof.cosim.master as master_module
marks = {}
original = master_module.Master._run_ticks
def first_tick(self, *args, **kwargs):
    marks.setdefault("first_step", time.time())
    return original(self, *args, **kwargs)
master_module.Master._run_ticks = first_tick
sys.argv = ["twodof", *json.loads(os.environ["BENCH_ARGS"])]
import runpy
try:
    runpy.run_module("twodof", run_name="__main__")
except SystemExit:
    pass
heavy = [m for m in ("control", "scipy.signal", "matplotlib.pyplot", "dask", "distributed")
         if m in sys.modules]
print("BENCH " + json.dumps({"first_step": marks.get("first_step"), "heavy": heavy}))
"""


def _one(scenario: str, fmu_dir: Path, out: Path) -> dict[str, float | list[str]]:
    env = {**os.environ, "TWODOF_FMU_DIR": str(fmu_dir),
           "BENCH_ARGS": json.dumps(["run", scenario, "--quiet", "--out", str(out)])}
    start = time.time()
    proc = subprocess.run([sys.executable, "-c", _CHILD], capture_output=True, text=True,
                          env=env, check=True)
    end = time.time()
    line = next(x for x in proc.stdout.splitlines() if x.startswith("BENCH "))
    data = json.loads(line.removeprefix("BENCH "))
    return {"to_first_step": data["first_step"] - start, "total": end - start,
            "heavy": data["heavy"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="qube_pd_step")
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        fmu_dir = Path(tmp) / "fmus"
        _one(args.scenario, fmu_dir, Path(tmp) / "warmup")  # builds the FMUs once
        runs = [_one(args.scenario, fmu_dir, Path(tmp) / f"run{i}") for i in range(args.repeat)]
    first = [float(r["to_first_step"]) for r in runs]  # type: ignore[arg-type]
    total = [float(r["total"]) for r in runs]  # type: ignore[arg-type]
    print(f"python -m twodof run {args.scenario} (FMUs built, {args.repeat} runs, "
          f"Python {sys.version.split()[0]})")
    print(f"  process start -> first FMU step: median {statistics.median(first):.3f} s, "
          f"min {min(first):.3f} s, max {max(first):.3f} s")
    print(f"  whole command:                   median {statistics.median(total):.3f} s, "
          f"min {min(total):.3f} s")
    print(f"  heavy modules imported: {runs[-1]['heavy'] or 'none'}")


if __name__ == "__main__":
    main()
