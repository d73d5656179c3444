"""A seed 002 Monte Carlo at scale: the same table from the process pool and from Dask.

``qube_fig5`` case ``cnf_nominal`` (2DOF CNF + QUBE-Servo 2, 0.6 s at 500 Hz, 300 steps),
disc mass ``m_d`` and radius ``r_d`` each drawn uniformly within ±30 % of their nominal
values (Table I, read from the QUBE's interface table), ``--runs`` draws (default 10 000).
Runs the sweep with the spawn process pool (``--workers``, default 2) and with a
``dask.distributed`` LocalCluster of as many single-threaded worker processes, each timed
from the call to the finished table (pool or cluster start-up included; the LocalCluster
is started before its timer, as a cluster would already run), checks that both tables are
equal, and prints runs/s and the Dask/pool ratio. Timings never change the exit status;
unequal tables exit with 1.

    python benchmarks/bench_monte_carlo.py --runs 10000
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10_000, help="Monte Carlo draws")
    parser.add_argument("--workers", type=int, default=2, help="worker processes")
    parser.add_argument("--fmus", default=None, help="FMU directory (default: the cache)")
    args = parser.parse_args(argv)

    from distributed import LocalCluster

    from twodof.app.sweep import parse_vary, run_sweep
    from twodof.locations import default_fmu_dir
    from twodof.models.qube import INTERFACE

    fmus = args.fmus or str(default_fmu_dir())
    nominal = {p.name: float(p.start) for p in INTERFACE.parameters}
    vary = [parse_vary(f"plant.{name}=uniform({0.7 * nominal[name]!r},{1.3 * nominal[name]!r})")
            for name in ("m_d", "r_d")]
    scenario = ROOT / "scenarios" / "qube_fig5.toml"
    print(f"{args.runs} runs of {scenario.stem}/cnf_nominal, m_d and r_d uniform ±30 %, "
          f"{args.workers} workers, {os.cpu_count()} cores")

    def sweep(**kw: object) -> tuple[float, pd.DataFrame]:
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            result = run_sweep(scenario, vary, case="cnf_nominal", samples=args.runs, seed=1,
                               fmu_dir=fmus, progress=False, out_dir=out, **kw)
            return time.perf_counter() - start, result.table

    run_sweep(scenario, vary, case="cnf_nominal", samples=2, fmu_dir=fmus, progress=False,
              workers=1)  # builds any missing FMU and the compiled loop before timing
    pool_time, pool = sweep(workers=args.workers)
    with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        dask_time, dask = sweep(scheduler=cluster.scheduler_address)
    same = pool.equals(dask)
    completed = int((pool["status"] == "completed").sum())
    print(f"  process pool  {pool_time:7.2f} s  {args.runs / pool_time:8.1f} runs/s")
    print(f"  dask cluster  {dask_time:7.2f} s  {args.runs / dask_time:8.1f} runs/s  "
          f"({pool_time / dask_time:.2f}x the pool's throughput)")
    print(f"  {completed} of {args.runs} completed; tables equal: {same}")
    settle = pool["settling_time"]
    print(f"  settling time: median {settle.median() * 1e3:.1f} ms, "
          f"5-95 % {settle.quantile(0.05) * 1e3:.1f}-{settle.quantile(0.95) * 1e3:.1f} ms")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
