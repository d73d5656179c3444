"""The compiled tick loop against the Python loop: same rows to the bit, same failures.

``Master(engine="compiled")`` runs blocks of ticks in ``twodof/native/kernel/tick_loop.c``,
calling each FMU's own FMI functions through pointers; ``engine="python"`` is the reference
loop. Every shipped scenario and case runs both ways on the native FMUs (the default
backend), and on the pythonfmu FMUs for a multi-rate scenario, so "any FMU" is shown for
ours, pythonfmu and the third-party FMU of ``thirdparty_mass_damper``. Equality is exact:
the kernel does the same floating-point operations (``t0 + k h``, ``scale v + offset``) in
the same order, so a difference of any size would be a bug.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from faulty_loop import faulty_loop
from twodof.cosim import kernel
from twodof.cosim.master import Loop, Master
from twodof.errors import ConfigError, FMUCallError, RunTimeoutError
from twodof.fmu.builder import fmu_file
from twodof.scenario.loading import load_scenario
from twodof.scenario.resolve import resolve_scenario

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = sorted((ROOT / "scenarios").glob("*.toml"))
H = 0.002

pytestmark = pytest.mark.fmu


def _both(loop: Loop, **run: Any) -> tuple[pd.DataFrame, pd.DataFrame, Master, Master]:
    python, compiled = Master(loop, engine="python"), Master(loop, engine="compiled")
    a, b = python.run(**run), compiled.run(**run)
    assert (python.engine_used, compiled.engine_used) == ("python", "compiled")
    return a, b, python, compiled


def _assert_identical(a: pd.DataFrame, b: pd.DataFrame, where: str) -> None:
    assert list(a.columns) == list(b.columns) and len(a) == len(b), where
    for column in a.columns:
        assert np.array_equal(a[column].to_numpy(), b[column].to_numpy(), equal_nan=True), \
            f"{where}: {column}"


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_every_shipped_case_is_identical_in_both_loops(path: Path, fmu_dir: Path,
                                                       thirdparty: Path) -> None:
    for case in resolve_scenario(load_scenario(path, fmu_dir)).cases:
        a, b, python, compiled = _both(case.loop)
        _assert_identical(a, b, f"{path.stem}.{case.name}")
        assert python.divergence == compiled.divergence  # a diverging case stops alike


def test_pythonfmu_fmus_multi_rate_and_jacobi_are_identical_in_both_loops(
        fmu_dir: Path) -> None:
    # the belt at 10 kHz with a 1 kHz controller would be long: the QUBE loop at 500 Hz
    # with the controller at a third of the rate, on pythonfmu FMUs, in both orders
    scenario = resolve_scenario(load_scenario(ROOT / "scenarios" / "qube_pd_step.toml",
                                              fmu_dir, backend="python"))
    loop = scenario.cases[0].loop
    slow = [dataclasses.replace(c, period=3 * loop.step) if c.role == "controller" else c
            for c in loop.components]
    for order in ("gauss-seidel", "jacobi"):
        variant = dataclasses.replace(loop, components=slow, order=order, stop_time=0.3)
        a, b, _, _ = _both(variant)
        _assert_identical(a, b, order)
        assert len(a) == 151


def _faulty_loop(fmu_dir: Path, stop: float = 2.0, **faults: float) -> Loop:
    """Return the fault-injection loop on native FMUs, with a scaled link (0.5, +0.1)."""
    native = fmu_file("FaultInjector", fmu_dir, "native").parent
    return faulty_loop(native, stop=stop, scale=0.5, offset=0.1, **faults)


@pytest.mark.parametrize("n", [0, 1, 255, 256, 700])
def test_a_failure_mid_run_is_the_same_error_with_the_same_rows(fmu_dir: Path, n: int) -> None:
    # n at and around a block boundary (256 ticks): the rows up to the failure are kept
    errors = []
    for engine in ("python", "compiled"):
        with pytest.raises(FMUCallError) as info:
            Master(_faulty_loop(fmu_dir, fail_at_step=n), engine=engine).run()
        errors.append(info.value)
    python, compiled = errors
    assert str(compiled) == str(python)
    assert (compiled.component, compiled.function, compiled.time) == ("sensor", "fmi2DoStep",
                                                                      pytest.approx(n * H))
    assert len(compiled.results) == n + 1
    _assert_identical(python.results, compiled.results, f"fail at {n}")


def test_a_sink_gets_the_same_rows_in_blocks(fmu_dir: Path) -> None:
    loop = _faulty_loop(fmu_dir)
    blocks: dict[str, list[np.ndarray]] = {"python": [], "compiled": []}
    for engine, got in blocks.items():
        Master(loop, engine=engine).run(sink=lambda t, rows, got=got: got.append(rows.copy()),
                                        sink_every=300)
    a, b = (np.concatenate(blocks[e]) for e in ("python", "compiled"))
    assert a.shape[0] == 1001 and np.array_equal(a, b)


def test_a_timeout_stops_the_compiled_loop_between_blocks(fmu_dir: Path) -> None:
    loop = _faulty_loop(fmu_dir, sleep_at_step=10, sleep_seconds=0.3)
    start = time.monotonic()
    with pytest.raises(RunTimeoutError) as info:
        Master(loop, engine="compiled").run(timeout=0.1)
    assert time.monotonic() - start < 5.0  # stopped at the next block, not after 2 s of run
    assert 0 < len(info.value.results) <= 257


def test_unknown_engine_is_a_config_error_with_a_suggestion(fmu_dir: Path) -> None:
    with pytest.raises(ConfigError, match=r"unknown engine .*did you mean .compiled."):
        Master(_faulty_loop(fmu_dir), engine="compild")


def test_compiled_engine_says_in_one_line_why_it_is_unavailable(
        fmu_dir: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def unavailable() -> None:
        raise kernel.KernelUnavailableError("no zig target for plan9/mips")

    monkeypatch.setattr(kernel, "load_kernel", unavailable)
    with pytest.raises(ConfigError) as info:
        Master(_faulty_loop(fmu_dir), engine="compiled")
    assert "the compiled loop is unavailable: no zig target for plan9/mips" in str(info.value)
    assert "\n" not in str(info.value)
    # auto falls back to the Python loop, with the same results
    monkeypatch.setattr(kernel, "CompiledTicks", lambda *a: unavailable())
    auto = Master(_faulty_loop(fmu_dir), engine="auto")
    frame = auto.run()
    assert auto.engine_used == "python" and len(frame) == 1001


def test_host_target_names_this_machine() -> None:
    target = kernel.host_target()
    assert target is not None and target[1] in (".so", ".dll", ".dylib")
    assert kernel.load_kernel().twodof_tick_abi() == kernel._ABI


def test_a_scenario_chooses_its_engine_and_a_typo_is_one_line(fmu_dir: Path,
                                                             tmp_path: Path) -> None:
    text = (ROOT / "scenarios" / "qube_pd_step.toml").read_text()
    path = tmp_path / "s.toml"
    path.write_text(text.replace("[simulation]\n", '[simulation]\nengine = "python"\n', 1))
    scenario = resolve_scenario(load_scenario(path, fmu_dir))
    assert {case.loop.engine for case in scenario.cases} == {"python"}
    master = Master(scenario.cases[0].loop)
    master.run()
    assert master.engine_used == "python"
    path.write_text(text.replace("[simulation]\n", '[simulation]\nengine = "compild"\n', 1))
    with pytest.raises(ConfigError) as info:
        load_scenario(path, fmu_dir)
    assert info.value.key == "simulation.engine" and "did you mean 'compiled'" in str(info.value)


def test_cli_runs_give_the_same_files_with_either_engine(fmu_dir: Path, tmp_path: Path) -> None:
    import subprocess
    import sys

    tables = []
    for engine in ("python", "compiled"):
        out = tmp_path / engine
        proc = subprocess.run([sys.executable, "-m", "twodof", "run", "qube_pd_step", "--fmus",
                               str(fmu_dir), "--out", str(out), "--engine", engine, "--quiet"],
                              capture_output=True, text=True, check=False)
        assert proc.returncode == 0, proc.stderr
        tables.append((out / "timeseries.csv").read_bytes())
    assert tables[0] == tables[1]


# -- streaming: one block in memory, the same rows ------------------------------------------

STREAMED = ["qube_pd_step", "arm_fig5", "belt_fig14", "thirdparty_mass_damper"]


@pytest.mark.parametrize("name", STREAMED)
@pytest.mark.parametrize("engine", ["python", "compiled"])
def test_a_streamed_run_gives_the_same_rows_block_by_block(name: str, engine: str,
                                                           fmu_dir: Path,
                                                           thirdparty: Path) -> None:
    # arm_fig5 has diverging cases (the stop row must be the same), belt_fig14 runs 56 001
    # rows (55 blocks of 1024 here), the third-party loop is multi-rate
    for case in resolve_scenario(load_scenario(ROOT / "scenarios" / f"{name}.toml",
                                               fmu_dir)).cases:
        kept = Master(case.loop, engine=engine)
        whole = kept.run()
        got: list[np.ndarray] = []
        times: list[np.ndarray] = []
        streamed = Master(case.loop, engine=engine)
        def sink(t: np.ndarray, r: np.ndarray, times: list = times, got: list = got) -> None:
            times.append(t.copy())
            got.append(r.copy())

        tail = streamed.run(sink=sink, sink_every=1000, keep=False)
        rows = np.concatenate(got)
        assert rows.shape == (len(whole), len(whole.columns) - 1), case.name
        assert np.array_equal(np.concatenate(times), whole["time"].to_numpy())
        assert np.array_equal(rows, whole.to_numpy()[:, 1:], equal_nan=True), case.name
        assert streamed.divergence == kept.divergence
        assert len(tail) <= 1024 and tail.iloc[-1].equals(whole.iloc[-1])


def test_a_streamed_run_that_fails_sent_every_row_before_the_failure(fmu_dir: Path) -> None:
    got: list[np.ndarray] = []
    with pytest.raises(FMUCallError) as info:
        Master(_faulty_loop(fmu_dir, fail_at_step=700), engine="compiled").run(
            sink=lambda t, r: got.append(r.copy()), sink_every=256, keep=False)
    assert sum(len(b) for b in got) == 701  # rows 0 ... 700, the failing step's start
    assert len(info.value.results) == 701 - 512  # the last block's rows


def test_streaming_needs_a_sink(fmu_dir: Path) -> None:
    with pytest.raises(ValueError, match="needs a sink"):
        Master(_faulty_loop(fmu_dir)).run(keep=False)


# -- explicit order -------------------------------------------------------------------------


def test_an_explicit_order_steps_the_components_as_listed(fmu_dir: Path) -> None:
    loop = _faulty_loop(fmu_dir, stop=0.3)
    default = Master(loop).run()
    as_roles = Master(dataclasses.replace(loop, order=("controller", "plant", "sensor"))).run()
    pd.testing.assert_frame_equal(as_roles, default)  # the role order, written out
    # the sensor before the plant: it passes on the angle of the step before, so the
    # controller sees theta one step late (by role order the sensor runs after the plant)
    late = dataclasses.replace(loop, order=("controller", "sensor", "plant"))
    a, b, _, _ = _both(late)
    _assert_identical(a, b, "explicit order")
    assert not a["plant.theta"].equals(default["plant.theta"])


@pytest.mark.parametrize(("order", "message"), [
    (("controller", "plant"), "leaves out sensor"),
    (("controller", "plant", "sensor", "plant"), "names plant twice"),
    (("controller", "plnt", "sensor"), "no component 'plnt'.*did you mean 'plant'"),
    ("gaus-seidel", "unknown order .*did you mean 'gauss-seidel'"),
])
def test_a_wrong_explicit_order_is_one_line(fmu_dir: Path, order: object, message: str
                                            ) -> None:
    with pytest.raises(ConfigError, match=message) as info:
        Master(dataclasses.replace(_faulty_loop(fmu_dir), order=order))
    assert info.value.key == "order" and "\n" not in str(info.value)


def test_a_scenario_lists_its_order_and_a_wrong_one_names_the_key(fmu_dir: Path,
                                                                   tmp_path: Path) -> None:
    from faulty_loop import faulty_scenario_file

    path = faulty_scenario_file(tmp_path, fmu_dir, "")
    text = path.read_text()
    path.write_text(text.replace("[simulation]\n",
                                 '[simulation]\norder = ["controller", "sensor", "plant"]\n'))
    case = resolve_scenario(load_scenario(path, fmu_dir)).cases[0]
    assert case.loop.order == ("controller", "sensor", "plant")
    assert len(Master(case.loop).run()) == 101
    path.write_text(text.replace("[simulation]\n", '[simulation]\norder = ["controller"]\n'))
    with pytest.raises(ConfigError) as info:
        Master(resolve_scenario(load_scenario(path, fmu_dir)).cases[0].loop)
    assert info.value.key == "simulation.order" and "leaves out plant, sensor" in str(info.value)
