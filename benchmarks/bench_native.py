"""Cost of one closed-loop step with the native (C99) FMUs against the pythonfmu FMUs.

The loop is ``scenarios/qube_pd_step.toml``, case ``pd`` (PD controller + QUBE-Servo 2,
500 Hz, 2 rad step, ±15 V, 2048 counts/rev), as in ``benchmarks/bench_step_loop.py``, whose
measurements this script reuses (imported from the file, not copied):

``master``
    ``Master(loop, engine=E).run()`` timed as a whole and divided by ``N``; and the marginal
    cost per step ``(T(N) − T(N0)) / (N − N0)`` from a second series of short runs, for both
    engines: ``compiled`` (blocks of ticks in ``twodof/native/kernel/tick_loop.c``) and
    ``python`` (the reference loop).
``raw ctypes``
    The hand-written loop of direct ``fmi2SetReal/fmi2DoStep/fmi2GetReal`` calls on
    pre-allocated ctypes arrays (``bench_step_loop.bare_raw``): the floor for a Python master.

each with the native FMUs and with the pythonfmu FMUs, built fresh into a temporary
directory (native: :func:`twodof.fmu.native_builder.build_native_fmu`, linux64 only). A
second table times belt_fig14's ``dynamic_switching`` loop (switching 2DOF controller +
two-mass belt, 10 kHz, 56 000 steps) under our master, both engines, both backends (whole
run / N), and checks the four runs equal.
Repetitions are interleaved and the best and median times reported. Before timing, one run
of each is compared with the master on pythonfmu FMUs; the script exits with status 1 if a
trajectory differs by more than 1e-9 (timings never affect the exit status).

Run from the repository root::

    python benchmarks/bench_native.py --steps 20000

Options: ``--steps N`` (default 20000), ``--repeat R`` (default 5) and ``--overhead-steps N0``
(default 10).
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import shutil
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

from twodof.cosim.master import Loop
from twodof.fmu.builder import build_fmu
from twodof.fmu.native_builder import build_native_fmu
from twodof.scenario.loading import load_scenario
from twodof.scenario.resolve import resolve_scenario

HERE = Path(__file__).resolve().parent
SCENARIO = HERE.parent / "scenarios" / "qube_pd_step.toml"
CASE = "pd"
TARGET_US = 4.0  # the goal for one closed-loop step under our master, native FMUs [µs]
ENGINES = ("compiled", "python")


def _bench_step_loop() -> ModuleType:
    """Import ``benchmarks/bench_step_loop.py`` (a script, not a package) by its path."""
    spec = importlib.util.spec_from_file_location("bench_step_loop", HERE / "bench_step_loop.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up by name
    spec.loader.exec_module(module)
    return module


base = _bench_step_loop()


def build_loops(tmp: Path) -> dict[str, Loop]:
    """Build both backends' FMUs into ``tmp``; return the ``pd`` loop for each backend."""
    python_dir, native_dir = tmp / "pythonfmu", tmp / "native"
    for name in ("PDController", "QubeServo2"):
        build_fmu(name, python_dir)
        build_native_fmu(name, native_dir, targets=["x86_64-linux-gnu.2.17"])
    scenario = resolve_scenario(load_scenario(SCENARIO, fmu_dir=python_dir, backend="python"))
    loop = {case.name: case for case in scenario.cases}[CASE].loop
    native = dataclasses.replace(loop, components=[
        dataclasses.replace(c, fmu=native_dir / Path(c.fmu).name) for c in loop.components])
    return {"native": native, "pythonfmu": loop}


def print_table(rows: list[tuple[str, float, float]], floor: float) -> None:
    """Print ``(method, best, median)`` rows in µs per step, with the ratio to ``floor``."""
    header = f"{'method':<52} {'best µs/step':>12} {'median µs/step':>14} {'× native raw':>12}"
    print(header)
    print("-" * len(header))
    for name, best, median in rows:
        print(f"{name:<52} {best * 1e6:12.2f} {median * 1e6:14.2f} {best / floor:12.2f}")
    print("(ratios use the best times)")


def belt_table(tmp: Path, repeat: int) -> None:
    """Time belt_fig14's dynamic_switching loop: both engines, both backends."""
    from twodof.cosim.master import Master

    python_dir, native_dir = tmp / "pythonfmu", tmp / "native"
    for name in ("Switching2DOFController", "BeltServoPlant"):
        build_fmu(name, python_dir)
        build_native_fmu(name, native_dir, targets=["x86_64-linux-gnu.2.17"])
    scenario = resolve_scenario(load_scenario(HERE.parent / "scenarios" / "belt_fig14.toml",
                                              fmu_dir=python_dir, backend="python"))
    loop = {case.name: case for case in scenario.cases}["dynamic_switching"].loop
    loops = {"native": dataclasses.replace(loop, components=[
        dataclasses.replace(c, fmu=native_dir / Path(c.fmu).name) for c in loop.components]),
        "pythonfmu": loop}
    steps = Master(loop).n_ticks
    print(f"\nbelt_fig14 case dynamic_switching, h = {loop.step:g} s, N = {steps} steps, "
          f"best of {repeat} (whole run / N):")
    frames = {}
    for backend, lp in loops.items():
        for engine in ENGINES:
            times = []
            for _ in range(repeat):
                start = time.perf_counter()
                frames[(backend, engine)] = Master(lp, engine=engine).run()
                times.append(time.perf_counter() - start)
            label = f"master, {engine} loop ({backend})"
            print(f"  {label:<40} {min(times) / steps * 1e6:8.2f} µs/step")
    first = next(iter(frames.values()))
    same = all(f.equals(first) for f in frames.values())
    print(f"  all four runs equal: {same}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000, help="closed-loop steps N")
    parser.add_argument("--repeat", type=int, default=5, help="repetitions per measurement")
    parser.add_argument("--overhead-steps", type=int, default=10,
                        help="steps N0 of the short master runs that measure the fixed cost")
    args = parser.parse_args(argv)
    n, n0 = args.steps, args.overhead_steps
    if n < 1 or args.repeat < 1 or not 0 < n0 < n:
        parser.error("need --steps >= 1, --repeat >= 1 and 0 < --overhead-steps < --steps")

    base.print_environment()
    tmp = Path(tempfile.mkdtemp(prefix="bench_native_"))
    try:
        loops = build_loops(tmp)
        print(f"Loop: {SCENARIO.name}, case {CASE!r}, h = {loops['native'].step:g} s, "
              f"N = {n} steps, {args.repeat} repetitions\n")
        bare = {backend: base.BareLoop(loop, tmp / f"bare_{backend}")
                for backend, loop in loops.items()}
        measures: dict[str, Callable[[], tuple[float, object]]] = {}
        for backend, loop in loops.items():
            for engine in ENGINES:
                measures[f"master {engine}, {backend}"] = \
                    lambda lp=loop, e=engine: base.run_master(lp, n, e)
            measures[f"raw ctypes, {backend}"] = lambda b=bare[backend]: b.run(n, base.bare_raw)
        trajectories = {name: measure()[1] for name, measure in measures.items()}
        reference = trajectories.pop("master python, pythonfmu")
        ok = base.check({"master": reference, **trajectories},
                        "every method against the master on pythonfmu FMUs")
        print()

        for backend, loop in loops.items():
            for engine in ENGINES:
                measures[f"master {engine} N0, {backend}"] = \
                    lambda lp=loop, e=engine: base.run_master(lp, n0, e)
        seconds: dict[str, list[float]] = {name: [] for name in measures}
        for _ in range(args.repeat):  # round robin: a drift of the machine hits all alike
            for name, measure in measures.items():
                seconds[name].append(measure()[0])
        timing = {name: base.Timing(values) for name, values in seconds.items()}
        rows: list[tuple[str, float, float]] = []
        marginals: dict[str, float] = {}
        for backend in loops:
            for engine in ENGINES:
                whole = timing[f"master {engine}, {backend}"]
                short = timing[f"master {engine} N0, {backend}"]
                rows.append((f"master, {engine} loop ({backend}): whole run / N",
                             whole.best / n, whole.median / n))
                marginals[f"{engine}, {backend}"] = (whole.best - short.best) / (n - n0)
                rows.append((f"master, {engine} loop ({backend}): marginal",
                             marginals[f"{engine}, {backend}"],
                             (whole.median - short.median) / (n - n0)))
            raw = timing[f"raw ctypes, {backend}"]
            rows.append((f"raw ctypes loop ({backend})", raw.best / n, raw.median / n))
        print_table(rows, floor=timing["raw ctypes, native"].best / n)
        marginal = marginals["compiled, native"] * 1e6
        belt_table(tmp, args.repeat)
        verdict = "meets" if marginal <= TARGET_US else "misses"
        print(f"native under the master (compiled loop): {marginal:.2f} µs per step marginal, "
              f"{verdict} the target of {TARGET_US:g} µs")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if not ok:
        print("FAILED: trajectories differ by more than 1e-9", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    start = time.perf_counter()
    status = main()
    print(f"({time.perf_counter() - start:.1f} s)")
    sys.exit(status)
