"""RSS of a very long run written with --out: flat, whatever the number of steps.

Writes a copy of ``scenarios/qube_pd_step.toml`` (PD + QUBE, 500 Hz, case ``pd`` only) with
the stop time set for ``--steps`` steps (default 10^8), runs ``python -m twodof run ... --out``
on it in a child process, and samples the child's resident set size (``VmRSS`` from /proc)
every ``--every`` seconds. Printed: RSS over time, its peak, the wall time, and the sizes of
the files written. Such a case is streamed (its record exceeds
``twodof.results.streaming.STREAM_BYTES``): rows go to ``timeseries.csv`` block by block, the step
metrics are computed from disk in blocks, and the parquet file is converted from the CSV in
blocks, so the RSS should stay flat.

    python benchmarks/bench_streaming.py --steps 100000000
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def rss_mib(pid: int) -> float | None:
    """Resident set size of process ``pid`` [MiB], or None once it has exited."""
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return None
    match = re.search(r"^VmRSS:\s+(\d+) kB", text, re.MULTILINE)
    return int(match.group(1)) / 1024 if match else None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100_000_000)
    parser.add_argument("--every", type=float, default=1.0, help="sampling period [s]")
    parser.add_argument("--fmus", default=None, help="FMU directory (default: the cache)")
    args = parser.parse_args(argv)

    text = (ROOT / "scenarios" / "qube_pd_step.toml").read_text()
    step = float(re.search(r"^step = ([0-9.e-]+)", text, re.MULTILINE).group(1))
    stop = args.steps * step
    text = re.sub(r"^stop_time = .*$", f"stop_time = {stop!r}", text, count=1, flags=re.MULTILINE)
    text = text.split("[cases.pd_retuned]")[0]  # one case
    with tempfile.TemporaryDirectory(prefix="bench_streaming_") as tmp:
        scenario = Path(tmp) / "long_pd.toml"
        scenario.write_text(text)
        out = Path(tmp) / "out"
        command = [sys.executable, "-m", "twodof", "run", str(scenario), "--out", str(out),
                   "--quiet", *(["--fmus", args.fmus] if args.fmus else [])]
        print(f"{args.steps} steps of {step:g} s (stop_time = {stop:g} s): {' '.join(command)}")
        start = time.monotonic()
        child = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                 text=True)
        samples: list[tuple[float, float]] = []
        while child.poll() is None:
            rss = rss_mib(child.pid)
            if rss is not None:
                samples.append((time.monotonic() - start, rss))
            time.sleep(args.every)
        _, err = child.communicate()
        elapsed = time.monotonic() - start
        if child.returncode != 0:
            print(f"FAILED ({child.returncode}): {err.strip()[-2000:]}", file=sys.stderr)
            return 1
        print(f"wall time {elapsed:.1f} s ({elapsed / args.steps * 1e6:.2f} µs per step, "
              f"files included)")
        shown = samples[:: max(1, len(samples) // 20)]
        print("t [s]   RSS [MiB]")
        for t, rss in shown:
            print(f"{t:7.1f} {rss:9.1f}")
        late = [r for t, r in samples if t > 5.0] or [r for _, r in samples]
        print(f"RSS peak {max(r for _, r in samples):.1f} MiB; after 5 s: "
              f"{min(late):.1f} ... {max(late):.1f} MiB")
        for path in sorted(out.iterdir()):
            print(f"  {path.name:<24} {path.stat().st_size / 2**20:10.1f} MiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
