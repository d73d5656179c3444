"""Cost of ``--isolate``: a case run in a child process against the same case in-process.

Runs one case of a scenario ``--repeat`` times each way through :func:`twodof.run` (FMUs
already built) and prints the median wall-clock time per run and the difference, which is
the price of the child: a fresh interpreter (``spawn``), its imports, loading the FMUs
there, and the rows sent back over a pipe in blocks of
:data:`twodof.cosim.isolated.BLOCK_ROWS`. Also checks that both give the same rows.

    python benchmarks/bench_isolate.py [--scenario qube_pd_step] [--case pd] [--repeat 5]

It prints figures; it asserts nothing (tests/test_hardening.py checks the behaviour).
"""

from __future__ import annotations

import argparse
import statistics
import time

import twodof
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


if __name__ == "__main__":
    main()
