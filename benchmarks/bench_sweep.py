"""Sweep throughput: runs per second against worker count, for a seed 002 sweep.

Runs ``qube_fig5`` case ``cnf_nominal`` (CNF + QUBE, 0.6 s at 500 Hz, 300 steps) over a grid
of disc masses with one process, the spawn process pool at 1 and 2 workers, and a
``dask.distributed`` LocalCluster with 2 single-threaded workers; prints runs/s (pool and
cluster start-up included, and separately the steady rate after the first runs). Also times
one run with fresh FMU instances against a reused (reset) instance in one process.

    python benchmarks/bench_sweep.py --runs 48
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=48)
    parser.add_argument("--fmus", default=str(ROOT / "fmus"))
    args = parser.parse_args()

    from distributed import LocalCluster

    from twodof.app.sweep import parse_vary, run_sweep
    from twodof.cosim.master import Master
    from twodof.cosim.pool import InstancePool
    from twodof.scenario.loading import load_case
    from twodof.scenario.resolve import resolve_case

    scenario = ROOT / "scenarios" / "qube_fig5.toml"
    vary = [parse_vary(f"plant.m_d=0.0265:0.0795:{args.runs}")]
    case = resolve_case(load_case(scenario, "cnf_nominal", {}, args.fmus), scenario)
    n = 20
    t = time.perf_counter()
    for _ in range(n):
        Master(case.loop).run()
    fresh = (time.perf_counter() - t) / n
    pool = InstancePool()
    Master(case.loop, pool).run()
    t = time.perf_counter()
    for _ in range(n):
        Master(case.loop, pool).run()
    reused = (time.perf_counter() - t) / n
    pool.close()
    print(f"one run in this process: fresh instances {fresh * 1e3:.1f} ms, "
          f"reused (fmi2Reset) {reused * 1e3:.1f} ms")
    print(f"{args.runs} runs of {scenario.stem}/cnf_nominal on {os.cpu_count()} cores:")

    def timed(label: str, **kw) -> None:
        stamps: list[float] = []
        t0 = time.perf_counter()
        run_sweep(scenario, vary, case="cnf_nominal", fmu_dir=args.fmus, progress=False,
                  on_row=lambda row: stamps.append(time.perf_counter()), **kw)
        total = time.perf_counter() - t0
        k = len(stamps) // 4  # steady rate: after the first quarter of the runs
        steady = (len(stamps) - 1 - k) / (stamps[-1] - stamps[k])
        print(f"  {label:<28} {args.runs / total:6.1f} runs/s overall, "
              f"{steady:6.1f} runs/s steady")

    timed("single process", workers=1)
    timed("process pool, 1 worker", workers=1, executor="processes")
    timed("process pool, 2 workers", workers=2)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        timed("dask LocalCluster, 2 workers", scheduler=cluster.scheduler_address)


if __name__ == "__main__":
    main()
