"""Cost of one closed-loop step: the twodof master against bare fmpy loops and no FMI at all.

One closed-loop step is one controller step plus one plant step with their exchanges, in the
loop of ``scenarios/qube_pd_step.toml``, case ``pd`` (PD controller + QUBE-Servo 2, 500 Hz,
2 rad step, ±15 V, 2048 counts/rev). The same loop is run four ways:

``master``
    ``Master(loop).run()`` on the scenario's loop with the stop time raised to ``N`` steps.
    The whole call is timed (checks, instantiation, initialization, stepping, recording,
    teardown and the DataFrame) and divided by ``N``. A second series of runs with ``N0``
    steps gives the fixed cost and the marginal cost per step,
    ``(T(N) − T(N0)) / (N − N0)``.
``bare fmpy, wrappers``
    A hand-written loop over the same two FMUs with fmpy's ``FMU2Slave`` convenience
    methods: controller ``setReal([r, y])``, ``doStep``, ``getReal([u])``; plant
    ``setReal([v_m])``, ``doStep``, ``getReal([theta, v_applied])``.
``bare fmpy, raw ctypes``
    The same FMI calls made directly on ``fmu.dll.fmi2SetReal/fmi2DoStep/fmi2GetReal``
    with pre-allocated ctypes arrays (argument types bound as in ``twodof.cosim.fmu``).
``monolithic``
    :func:`twodof.models.monolithic_loop.simulate_loop` with :class:`~twodof.models.qube.QubeServo2`
    and :class:`~twodof.models.pd.PDController`: the same models, no FMI.

Only the stepping loop is timed for the bare loops (instances are created and initialized
before the timer starts and freed after it stops), and only the ``simulate_loop`` call for
the monolithic loop. Repetitions are interleaved (every method once per round), so a slow
drift of the machine's speed affects all methods alike; ratios are formed from the best
times. Before timing, one run of each is compared sample by sample: row ``k``
holds ``theta`` and ``u`` as they stand at ``t_k = k·h`` in every run (the master's recording
convention, which :class:`~twodof.models.monolithic_loop.LoopTrace` shares), and the largest
differences are printed. The script exits with status 1 if any trajectory differs by more
than 1e-9 from the master's; timings never affect the exit status.

Run from the repository root, after ``twodof build`` has written ``fmus/*.fmu``::

    python benchmarks/bench_step_loop.py --steps 20000

Options: ``--steps N`` (default 20000), ``--repeat R`` (default 5, best and median are
reported), ``--overhead-steps N0`` (default 10) and ``--profile`` (print a cProfile of one
master run, sorted by own time).
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import os
import platform
import pstats
import shutil
import statistics
import sys
import tempfile
import time
from collections.abc import Callable, Mapping
from ctypes import POINTER, c_double, c_int, c_size_t, c_uint, c_void_p
from pathlib import Path
from typing import Any

import fmpy
import numpy as np
from fmpy.fmi2 import FMU2Slave

from twodof.cosim.master import Component, Loop, Master
from twodof.errors import ConfigError
from twodof.models.monolithic_loop import simulate_loop
from twodof.models.pd import PDController, PDGains
from twodof.models.qube import QubeParameters, QubeServo2
from twodof.models.saturation import counts_resolution
from twodof.scenario.loading import load_scenario
from twodof.scenario.resolve import resolve_scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "qube_pd_step.toml"
CASE = "pd"
TOLERANCE = 1e-9


@dataclasses.dataclass(frozen=True)
class Trajectory:
    """Angle and control voltage at ``t_0 … t_N`` (row ``k`` as it stands at ``t_k``)."""

    theta: np.ndarray
    u: np.ndarray


@dataclasses.dataclass(frozen=True)
class Timing:
    """Seconds of each repetition of one measurement."""

    seconds: list[float]

    @property
    def best(self) -> float:
        """Shortest repetition [s]."""
        return min(self.seconds)

    @property
    def median(self) -> float:
        """Median repetition [s]."""
        return statistics.median(self.seconds)


# -- the loop under test --------------------------------------------------------------------


def load_loop(backend: str = "python") -> Loop:
    """Return the ``pd`` case of the step scenario, FMUs from ``$TWODOF_FMU_DIR`` or ``fmus/``.

    ``backend`` picks the pythonfmu FMUs (the default here: this script's figures are of
    them; ``benchmarks/bench_native.py`` compares the native ones) or the native ones.
    """
    fmu_dir = Path(os.environ.get("TWODOF_FMU_DIR", ROOT / "fmus"))
    scenario = resolve_scenario(load_scenario(SCENARIO, fmu_dir=fmu_dir, backend=backend))
    cases = {case.name: case for case in scenario.cases}
    return cases[CASE].loop


def with_steps(loop: Loop, n: int) -> Loop:
    """Return ``loop`` with its stop time moved to ``n`` base steps after its start."""
    return dataclasses.replace(loop, stop_time=loop.start_time + n * loop.step)


def component(loop: Loop, role: str) -> Component:
    """Return the one component of ``loop`` with ``role``."""
    (found,) = [c for c in loop.components if c.role == role]
    return found


def reference(loop: Loop, n: int) -> np.ndarray:
    """Evaluate the reference ``r`` at ``t_0 … t_n`` on integer ticks, as the master does."""
    times = loop.start_time + loop.step * np.arange(n + 1)
    return np.asarray(loop.sources["r"](times), dtype=float)


# -- 1. the master ----------------------------------------------------------------------------


def run_master(loop: Loop, n: int, engine: str = "auto") -> tuple[float, Trajectory]:
    """Time ``Master(loop, engine=engine).run()`` over ``n`` steps; return seconds, trajectory."""
    loop_n = with_steps(loop, n)
    start = time.perf_counter()
    frame = Master(loop_n, engine=engine).run()
    elapsed = time.perf_counter() - start
    return elapsed, Trajectory(frame["plant.theta"].to_numpy(), frame["controller.u"].to_numpy())


# -- 2. bare fmpy loops -----------------------------------------------------------------------


class BareFMU:
    """One FMU extracted once, from which fresh initialized ``FMU2Slave`` instances are made.

    Parameters
    ----------
    comp : Component
        The scenario component: FMU file, instance name and parameters.
    tmp : Path
        Directory to extract the FMU into.
    """

    def __init__(self, comp: Component, tmp: Path):
        self.comp = comp
        self.md = fmpy.read_model_description(str(comp.fmu))
        self.unzipdir = tmp / comp.name
        fmpy.extract(str(comp.fmu), str(self.unzipdir))
        self.variables = {v.name: v for v in self.md.modelVariables}

    def vr(self, *names: str) -> list[int]:
        """Value references of ``names``."""
        return [self.variables[name].valueReference for name in names]

    def open(self, start_time: float) -> FMU2Slave:
        """Load, instantiate and initialize one slave with the component's parameters."""
        fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=str(self.unzipdir),
                        modelIdentifier=self.md.coSimulation.modelIdentifier,
                        instanceName=self.comp.name)
        fmu.instantiate()
        fmu.setupExperiment(startTime=start_time)
        fmu.enterInitializationMode()
        for name, value in self.comp.parameters.items():
            var = self.variables[name]
            if var.type == "Real":
                fmu.setReal([var.valueReference], [float(value)])
            elif var.type == "Boolean":
                fmu.setBoolean([var.valueReference], [bool(value)])
            else:
                fmu.setInteger([var.valueReference], [int(value)])
        fmu.exitInitializationMode()
        return fmu

    def start_values(self) -> dict[str, float]:
        """Numeric start values of the model description, overridden by the parameters."""
        values = {v.name: float(v.start) for v in self.md.modelVariables
                  if v.start is not None and v.type in ("Real", "Integer")}
        values.update({k: float(v) for k, v in self.comp.parameters.items()})
        return values

    @staticmethod
    def close(fmu: FMU2Slave) -> None:
        """Terminate and free a slave (this also unloads its library)."""
        fmu.terminate()
        fmu.freeInstance()


class BareLoop:
    """The controller/plant pair of the loop, for hand-written fmpy stepping loops."""

    def __init__(self, loop: Loop, tmp: Path):
        self.loop = loop
        self.controller = BareFMU(component(loop, "controller"), tmp)
        self.plant = BareFMU(component(loop, "plant"), tmp)
        self.tmp = tmp

    def run(self, n: int, body: Callable[..., None]) -> tuple[float, Trajectory]:
        """Open both slaves, time ``body`` over ``n`` steps, close them; seconds, trajectory."""
        loop = self.loop
        r = reference(loop, n).tolist()
        theta = [0.0] * (n + 1)
        u = [0.0] * (n + 1)
        ctl = self.controller.open(loop.start_time)
        plant = self.plant.open(loop.start_time)
        try:
            # Row 0: outputs right after initialization, as the master records them.
            (u[0],) = ctl.getReal(self.controller.vr("u"))
            theta[0], _ = plant.getReal(self.plant.vr("theta", "v_applied"))
            start = time.perf_counter()
            body(self, ctl, plant, r, theta, u, n)
            elapsed = time.perf_counter() - start
        finally:
            BareFMU.close(ctl)
            BareFMU.close(plant)
            # pythonfmu puts each instance's resources directory on sys.path.
            sys.path[:] = [p for p in sys.path if not p.startswith(str(self.tmp))]
        return elapsed, Trajectory(np.array(theta), np.array(u))


def bare_wrappers(bare: BareLoop, ctl: FMU2Slave, plant: FMU2Slave, r: list[float],
                  theta: list[float], u: list[float], n: int) -> None:
    """Step with fmpy's ``setReal`` / ``doStep`` / ``getReal`` (lists in, lists out)."""
    t0, h = float(bare.loop.start_time), bare.loop.step
    c_in, c_out = bare.controller.vr("r", "y"), bare.controller.vr("u")
    p_in, p_out = bare.plant.vr("v_m"), bare.plant.vr("theta", "v_applied")
    y = theta[0]
    for k in range(n):
        t = t0 + k * h
        ctl.setReal(c_in, [r[k], y])
        ctl.doStep(t, h)
        (u_k,) = ctl.getReal(c_out)
        plant.setReal(p_in, [u_k])
        plant.doStep(t, h)
        y, _ = plant.getReal(p_out)
        theta[k + 1] = y
        u[k + 1] = u_k


def bind(dll: Any) -> tuple[Any, Any, Any]:
    """Return ``fmi2SetReal``, ``fmi2DoStep`` and ``fmi2GetReal`` of ``dll`` with argtypes."""
    array_call = [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double)]
    functions = []
    for name, argtypes in (("fmi2SetReal", array_call),
                           ("fmi2DoStep", [c_void_p, c_double, c_double, c_int]),
                           ("fmi2GetReal", array_call)):
        function = getattr(dll, name)
        function.argtypes = argtypes
        function.restype = c_int
        functions.append(function)
    return functions[0], functions[1], functions[2]


def bare_raw(bare: BareLoop, ctl: FMU2Slave, plant: FMU2Slave, r: list[float],
             theta: list[float], u: list[float], n: int) -> None:
    """Step with raw ctypes calls on pre-allocated arrays, checking every status."""
    t0, h = float(bare.loop.start_time), bare.loop.step
    set_c, step_c, get_c = bind(ctl.dll)
    set_p, step_p, get_p = bind(plant.dll)
    cc, pc = ctl.component, plant.component
    c_in_vr = (c_uint * 2)(*bare.controller.vr("r", "y"))
    c_out_vr = (c_uint * 1)(*bare.controller.vr("u"))
    p_in_vr = (c_uint * 1)(*bare.plant.vr("v_m"))
    p_out_vr = (c_uint * 2)(*bare.plant.vr("theta", "v_applied"))
    c_in, c_out = (c_double * 2)(), (c_double * 1)()
    p_in, p_out = (c_double * 1)(), (c_double * 2)()
    p_out[0] = theta[0]
    for k in range(n):
        t = t0 + k * h
        c_in[0] = r[k]
        c_in[1] = p_out[0]
        if set_c(cc, c_in_vr, 2, c_in) > 1 or step_c(cc, t, h, 1) > 1 \
                or get_c(cc, c_out_vr, 1, c_out) > 1:
            raise RuntimeError(f"controller FMI call failed at t = {t}")
        p_in[0] = c_out[0]
        if set_p(pc, p_in_vr, 1, p_in) > 1 or step_p(pc, t, h, 1) > 1 \
                or get_p(pc, p_out_vr, 2, p_out) > 1:
            raise RuntimeError(f"plant FMI call failed at t = {t}")
        theta[k + 1] = p_out[0]
        u[k + 1] = c_out[0]


# -- 3. the monolithic loop -------------------------------------------------------------------


def run_monolithic(loop: Loop, plant_values: Mapping[str, float],
                   controller_values: Mapping[str, float], n: int) -> tuple[float, Trajectory]:
    """Time :func:`simulate_loop` over ``n`` steps with the FMUs' parameter values."""
    r = reference(loop, n)
    physical = {f.name: plant_values[f.name] for f in dataclasses.fields(QubeParameters)}
    gains = {f.name: controller_values[f.name] for f in dataclasses.fields(PDGains)}
    plant = QubeServo2(QubeParameters(**physical))
    controller = PDController(PDGains(**gains))
    start = time.perf_counter()
    trace = simulate_loop(plant, controller, r, loop.step,
                          u_min=plant_values["v_min"], u_max=plant_values["v_max"],
                          resolution=counts_resolution(plant_values["encoder_counts"]))
    elapsed = time.perf_counter() - start
    return elapsed, Trajectory(trace.y, trace.u)


# -- reporting --------------------------------------------------------------------------------


def cpu_model() -> str:
    """CPU model name from ``/proc/cpuinfo`` (or what :mod:`platform` knows)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.partition(":")[2].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def print_environment() -> None:
    import pythonfmu

    import twodof

    print(f"Python {platform.python_version()} ({platform.python_implementation()}), "
          f"numpy {np.__version__}, fmpy {fmpy.__version__}, pythonfmu {pythonfmu.__version__}, "
          f"twodof {twodof.__version__}")
    print(f"CPU: {cpu_model()} ({os.cpu_count()} logical CPUs), {platform.platform()}")


def max_abs(a: np.ndarray, b: np.ndarray) -> float:
    """Largest absolute difference of two equal-length arrays (inf on a length mismatch)."""
    return float(np.max(np.abs(a - b))) if a.shape == b.shape else float("inf")


def check(trajectories: Mapping[str, Trajectory], note: str) -> bool:
    """Print the largest differences from the master's trajectory; True if all agree."""
    reference_run = trajectories["master"]
    ok = True
    print(f"Trajectory check over {len(reference_run.theta) - 1} steps "
          f"(against the master; tolerance {TOLERANCE:g}):")
    for name, run in trajectories.items():
        if name == "master":
            continue
        d_theta = max_abs(run.theta, reference_run.theta)
        d_u = max_abs(run.u, reference_run.u)
        agree = d_theta <= TOLERANCE and d_u <= TOLERANCE
        ok &= agree
        print(f"  {name:<24} max |Δθ| = {d_theta:.3e} rad   max |Δu| = {d_u:.3e} V   "
              f"{'ok' if agree else 'DISAGREE'}")
    print(f"  final θ(t_N) = {reference_run.theta[-1]:.6f} rad ({note})")
    return ok


def print_table(rows: list[tuple[str, float, float]], raw: float, mono: float) -> None:
    """Print ``(method, best, median)`` rows in seconds per step, with ratios of the best."""
    header = (f"{'method':<44} {'best µs/step':>12} {'median µs/step':>14} "
              f"{'× raw bare':>10} {'× monolithic':>12}")
    print(header)
    print("-" * len(header))
    for name, best, median in rows:
        print(f"{name:<44} {best * 1e6:12.2f} {median * 1e6:14.2f} {best / raw:10.2f} "
              f"{best / mono:12.2f}")
    print("(ratios use the best times)")


def profile_master(loop: Loop, n: int) -> None:
    profiler = cProfile.Profile()
    profiler.enable()
    run_master(loop, n)
    profiler.disable()
    print(f"\ncProfile of one Master(loop).run() over {n} steps (top 20 by own time):")
    pstats.Stats(profiler, stream=sys.stdout).sort_stats("tottime").print_stats(20)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000, help="closed-loop steps N")
    parser.add_argument("--repeat", type=int, default=5, help="repetitions per measurement")
    parser.add_argument("--overhead-steps", type=int, default=10,
                        help="steps N0 of the short master runs that measure its fixed cost")
    parser.add_argument("--profile", action="store_true",
                        help="print a cProfile of one master run")
    args = parser.parse_args(argv)
    n, n0 = args.steps, args.overhead_steps
    if n < 1 or args.repeat < 1 or not 0 < n0 < n:
        parser.error("need --steps >= 1, --repeat >= 1 and 0 < --overhead-steps < --steps")

    try:
        loop = load_loop()
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print_environment()
    print(f"Loop: {SCENARIO.relative_to(ROOT)}, case {CASE!r}, h = {loop.step:g} s, "
          f"N = {n} steps ({n * loop.step:g} s), {args.repeat} repetitions\n")

    tmp = Path(tempfile.mkdtemp(prefix="bench_step_loop_"))
    try:
        bare = BareLoop(loop, tmp)
        plant_values = bare.plant.start_values()
        controller_values = bare.controller.start_values()
        measures: dict[str, Callable[[], tuple[float, Trajectory]]] = {
            "master": lambda: run_master(loop, n),
            "bare fmpy, wrappers": lambda: bare.run(n, bare_wrappers),
            "bare fmpy, raw ctypes": lambda: bare.run(n, bare_raw),
            "monolithic simulate_loop": lambda: run_monolithic(
                loop, plant_values, controller_values, n),
        }
        note = (f"r(t_N) = {reference(loop, n)[-1]:g} rad, encoder step "
                f"{counts_resolution(plant_values['encoder_counts']):.3e} rad")
        ok = check({name: measure()[1] for name, measure in measures.items()}, note)
        print()

        # Round-robin repetitions: slow drift of the machine's speed hits every method alike.
        measures["master, N0 steps"] = lambda: run_master(loop, n0)
        seconds: dict[str, list[float]] = {name: [] for name in measures}
        for _ in range(args.repeat):
            for name, measure in measures.items():
                seconds[name].append(measure()[0])
        timings = {name: Timing(values) for name, values in seconds.items()}
        master, short = timings["master"], timings["master, N0 steps"]
        marginal = ((master.best - short.best) / (n - n0),
                    (master.median - short.median) / (n - n0))
        rows = [
            ("master: whole Master(loop).run() / N", master.best / n, master.median / n),
            ("master: marginal (T(N) − T(N0)) / (N − N0)", *marginal),
            *[(label, timings[name].best / n, timings[name].median / n) for label, name in (
                ("bare fmpy, convenience wrappers", "bare fmpy, wrappers"),
                ("bare fmpy, raw ctypes", "bare fmpy, raw ctypes"),
                ("monolithic simulate_loop (no FMI)", "monolithic simulate_loop"))],
        ]
        print_table(rows, raw=rows[3][1], mono=rows[4][1])
        fixed = short.best - n0 * marginal[0]
        print(f"master fixed cost (checks, instantiate + init, teardown, DataFrame): "
              f"{fixed * 1e3:.1f} ms (whole run with N0 = {n0} steps: best "
              f"{short.best * 1e3:.1f} ms, median {short.median * 1e3:.1f} ms)")
        if args.profile:
            profile_master(loop, n)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if not ok:
        print(f"FAILED: trajectories differ by more than {TOLERANCE:g}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
