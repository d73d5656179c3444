"""Memory of long runs: each paper scenario at 10x its stop time, run three times.

For the first case of each paper scenario, the stop time is multiplied by 10 and the run
repeated three times in one process (fresh master each time, results dropped between runs).
Printed: the resident set size (RSS) after each run and the size of one run's results. Flat
memory means the RSS does not grow from run to run beyond noise: nothing is kept per step or
per run except the results the caller holds.

    python benchmarks/bench_memory.py
"""

from __future__ import annotations

import gc
import os
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ("qube_fig3", "qube_fig5", "belt_fig12", "belt_fig14", "arm_fig5", "arm_fadein")


def rss_mib() -> float:
    """Resident set size of this process [MiB] (Linux /proc)."""
    with Path("/proc/self/statm").open() as fh:
        pages = int(fh.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def main() -> None:
    from twodof.cosim.master import Master
    from twodof.scenario.loading import load_case
    from twodof.scenario.resolve import resolve_case

    fmus = str(ROOT / "fmus")
    print(f"{'scenario/case':<28} {'steps':>8} {'results MiB':>11}  RSS after runs 1-3 [MiB]")
    for name in SCENARIOS:
        path = ROOT / "scenarios" / f"{name}.toml"
        data = tomllib.loads(path.read_text())
        case = next(iter(data.get("cases", {})), None)
        stop = float(data["simulation"]["stop_time"]) * 10
        loaded = resolve_case(load_case(path, case, {"simulation.stop_time": stop}, fmus),
                              path)
        sizes, rss = [], []
        for _ in range(3):
            master = Master(loaded.loop)
            frame = master.run()
            sizes.append(frame.memory_usage(index=True).sum() / 2**20)
            steps = master.n_ticks
            del frame, master
            gc.collect()
            rss.append(rss_mib())
        print(f"{name + '/' + str(case):<28} {steps:>8} {sizes[0]:>11.1f}  "
              + ", ".join(f"{r:.1f}" for r in rss)
              + f"   (run 3 - run 2: {rss[2] - rss[1]:+.1f})")


if __name__ == "__main__":
    main()
