"""Our compiled loop against the C++ masters libcosim and ecos, over the same native FMUs.

The loop is the PD controller + QUBE-Servo 2 (500 Hz, ±15 V, 2048 counts/rev) with a
constant reference r = 2 rad as the controller's start value, because libcosim and ecos have
no time sources; every host steps it in Jacobi order (theirs), ours with
``order = "jacobi"``. Timed: stepping ``--steps`` steps, instantiation excluded — for our
master the marginal cost ``(T(N) − T(N0)) / (N − N0)``, for libcosim
``simulate_until`` and for ecos ``step(n)`` with no observer or listener. Also our master's
Python loop, for scale. Best of ``--repeat``.

Needs the test extra (libcosimpy, ecospy, tbb). Run from the repository root::

    python benchmarks/bench_hosts.py --steps 200000
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))  # native_libs: oneTBB for ecospy

PD = {"Kp": 6.10, "Kd": 0.25, "omega_f": 100.0}
PLANT = {"v_min": -15.0, "v_max": 15.0}
STEP, R = 0.002, 2.0


def ours(fmus: dict[str, Path], n: int, engine: str) -> float:
    from twodof.cosim.master import Component, Connection, Loop, Master

    def run(steps: int) -> float:
        loop = Loop(components=[
            Component("controller", fmus["PDController"], "controller", STEP, {**PD, "r": R}),
            Component("plant", fmus["QubeServo2"], "plant", STEP, PLANT)],
            connections=[Connection("plant.theta", "controller.y"),
                         Connection("controller.u", "plant.v_m")],
            step=STEP, stop_time=steps * STEP, order="jacobi", engine=engine)
        start = time.perf_counter()
        Master(loop).run()
        return time.perf_counter() - start

    n0 = max(1, n // 100)
    return (run(n) - run(n0)) / (n - n0)


def libcosim(fmus: dict[str, Path], n: int) -> float:
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_step_size(round(STEP * 1e9))
    plant = execution.add_local_slave(CosimLocalSlave(fmu_path=str(fmus["QubeServo2"]),
                                                      instance_name="plant"))
    ctl = execution.add_local_slave(CosimLocalSlave(fmu_path=str(fmus["PDController"]),
                                                    instance_name="controller"))
    pv = {v.name.decode(): v.reference for v in execution.slave_variables(plant)}
    cv = {v.name.decode(): v.reference for v in execution.slave_variables(ctl)}
    execution.connect_real_variables(plant, pv["theta"], ctl, cv["y"])
    execution.connect_real_variables(ctl, cv["u"], plant, pv["v_m"])
    for name, value in {**PD, "r": R}.items():
        execution.real_initial_value(ctl, cv[name], value)
    for name, value in PLANT.items():
        execution.real_initial_value(plant, pv[name], value)
    execution.simulate_until(round(STEP * 1e9))  # initialized, one step
    start = time.perf_counter()
    assert execution.simulate_until(round((n + 1) * STEP * 1e9))
    elapsed = time.perf_counter() - start
    del execution
    return elapsed / n


def ecos(fmus: dict[str, Path], n: int) -> float:
    from native_libs import preload_tbb

    if preload_tbb() is None:
        raise RuntimeError("ecospy needs libtbb.so.12 (pip install 'tbb>=2021.1,<2024')")
    from ecospy import EcosLib, EcosSimulation, EcosSimulationStructure

    EcosLib.set_log_level("warn")
    structure = EcosSimulationStructure()
    structure.add_model("plant", str(fmus["QubeServo2"]))
    structure.add_model("controller", str(fmus["PDController"]))
    structure.make_real_connection("plant::theta", "controller::y")
    structure.make_real_connection("controller::u", "plant::v_m")
    values = {**{f"controller::{k}": v for k, v in PD.items()}, "controller::r": R,
              **{f"plant::{k}": v for k, v in PLANT.items()}}
    structure.add_parameter_set("initial", values)
    sim = EcosSimulation(structure=structure, step_size=STEP)
    sim.init(parameter_set="initial")
    sim.step(1)
    start = time.perf_counter()
    sim.step(n)
    elapsed = time.perf_counter() - start
    sim.terminate()
    sim.free()
    structure.free()
    return elapsed / n


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200_000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    from twodof.fmu.native_builder import build_native_fmu

    with tempfile.TemporaryDirectory(prefix="bench_hosts_") as tmp:
        fmus = {name: build_native_fmu(name, Path(tmp), targets=["x86_64-linux-gnu.2.17"])
                for name in ("PDController", "QubeServo2")}
        hosts = {"twodof master, compiled loop": lambda: ours(fmus, args.steps, "compiled"),
                 "libcosim (libcosimpy)": lambda: libcosim(fmus, args.steps),
                 "ecos (ecospy)": lambda: ecos(fmus, args.steps),
                 "twodof master, Python loop": lambda: ours(fmus, args.steps // 10, "python")}
        best = {name: min(f() for _ in range(args.repeat)) for name, f in hosts.items()}
    print(f"PD + QUBE, native FMUs, Jacobi, {args.steps} steps, best of {args.repeat}:")
    for name, seconds in best.items():
        print(f"  {name:<32} {seconds * 1e6:8.3f} µs per closed-loop step")
    return 0


if __name__ == "__main__":
    sys.exit(main())
