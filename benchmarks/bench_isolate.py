"""Cost of ``--isolate``: a case run in a child process against the same case in-process.

Runs one case of a scenario ``--repeat`` times each way through :func:`twodof.run` (FMUs
already built) and prints the median wall-clock time per run and the difference, which is
the price of the child: a fresh interpreter (``spawn``), its imports, loading the FMUs
there, and the rows sent back over a pipe in blocks of
:data:`twodof.cosim.isolated.BLOCK_ROWS`. Also checks that both give the same rows.
Then the same for a sweep (``twodof sweep --isolate``) of ``--sweep-runs`` runs in one
worker, where the in-process runs reuse their FMU instances and the isolated ones cannot.

    python benchmarks/bench_isolate.py [--scenario qube_pd_step] [--case pd] [--repeat 5]
                                       [--sweep-runs 8] [--vary controller.Kp=5:7]

It prints figures; it asserts nothing (tests/test_hardening.py checks the behaviour).
"""

from __future__ import annotations

import argparse
import statistics
import time

import twodof
from twodof.app.sweep import parse_vary, run_sweep
from twodof.cosim.isolated import BLOCK_ROWS


def _times(scenario: object, case: str, repeat: int, isolate: bool) -> tuple[list[float], object]:
    times, result = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        result = twodof.run(scenario, cases=[case], progress=False, isolate=isolate)
        times.append(time.perf_counter() - start)
    return times, result


def main() -> None:
    """Print the per-run cost of isolation."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="qube_pd_step")
    parser.add_argument("--case", default="pd")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--sweep-runs", type=int, default=8)
    parser.add_argument("--vary", default="controller.Kp=5:7",
                        help="NAME=LO:HI, gridded over --sweep-runs points")
    args = parser.parse_args()
    scenario = twodof.load(args.scenario)
    twodof.run(scenario, cases=[args.case], progress=False)  # warm: FMUs built, imports
    inside, a = _times(scenario, args.case, args.repeat, isolate=False)
    isolated, b = _times(scenario, args.case, args.repeat, isolate=True)
    rows = len(a.timeseries)  # type: ignore[attr-defined]
    same = a.timeseries.equals(b.timeseries)  # type: ignore[attr-defined]
    m_in, m_iso = statistics.median(inside), statistics.median(isolated)
    print(f"{args.scenario}.{args.case}: {rows} rows, blocks of {BLOCK_ROWS} rows, "
          f"{args.repeat} runs each")
    print(f"  in-process  median {m_in * 1e3:8.1f} ms  (min {min(inside) * 1e3:.1f})")
    print(f"  --isolate   median {m_iso * 1e3:8.1f} ms  (min {min(isolated) * 1e3:.1f})")
    print(f"  cost of isolation: {(m_iso - m_in) * 1e3:.1f} ms per run; same rows: {same}")
    _sweep(scenario.path, args.case, f"{args.vary}:{args.sweep_runs}", args.sweep_runs)


def _sweep(path: object, case: str, vary: str, runs: int) -> None:
    """Print the per-run time of a one-worker sweep, in-process and isolated."""
    per_run, tables = {}, {}
    for isolate in (False, True):
        start = time.perf_counter()
        result = run_sweep(path, [parse_vary(vary)], case=case, workers=1, progress=False,
                           isolate=isolate)  # type: ignore[arg-type]
        per_run[isolate] = (time.perf_counter() - start) / runs
        tables[isolate] = result.table
    same = tables[False].equals(tables[True])
    print(f"sweep of {runs} runs ({vary}), one worker:")
    print(f"  in-process  {per_run[False] * 1e3:8.1f} ms per run (instances reused)")
    print(f"  --isolate   {per_run[True] * 1e3:8.1f} ms per run")
    print(f"  cost of isolation: {(per_run[True] - per_run[False]) * 1e3:.1f} ms per run; "
          f"same table: {same}")


if __name__ == "__main__":
    main()
