"""Every case of every shipped scenario leaves twodof whole, as an SSP, and runs the same.

Each case is exported (its sources become ``SignalSource`` FMUs, an input nothing drives a
constant one) and run in libcosim and in ecos, and compared with our master running the
same case in ``order = "jacobi"``, the order both tools step in; imported back
(:mod:`twodof.ssp.importer`) and run by our master again; and run by fmpy's
``simulate_ssp``. The runs are cut to 0.2 s of simulated time (every switch of the papers'
references before it is inside: steps at 0, s-curves starting at 0, sines from the start)
to keep the test short.

Tolerance 1e-9 as in tests/test_other_tools.py: the same FMU binaries get the same inputs;
the hosts pass slightly different communication times (libcosim integer nanoseconds,
ecos ``t += h``), and the sources are evaluated at those times. ecos reads no step-size
hint, so it runs the single-rate cases only; libcosim runs all.
"""

from __future__ import annotations

import os
import stat
import tomllib
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from libcosim_host import run_observed
from twodof.cosim.master import Master
from twodof.locations import shipped_scenarios
from twodof.scenario.loading import Scenario, load_scenario
from twodof.scenario.resolve import resolve_scenario
from twodof.ssp.export import export_ssp

pytestmark = pytest.mark.fmu

STOP = 0.2  # [s] a whole number of steps of every shipped case
TOL = 1e-9

CASES = [(path.stem, name) for path in shipped_scenarios()
         for name in tomllib.loads(path.read_text())["cases"]]


@pytest.fixture(scope="module")
def exported(fmu_dir: Path, thirdparty: Path, tmp_path_factory: pytest.TempPathFactory
             ) -> dict[tuple[str, str], tuple[Path, pd.DataFrame, float, bool]]:
    """Give each case's archive, Jacobi run, base step and whether it is multi-rate.

    The run's columns are named by the FMUs' own variable names (ports resolved).
    """
    directory = tmp_path_factory.mktemp("shipped_ssp")
    done = {}
    for path in shipped_scenarios():
        scenario = _exported_scenario(path, fmu_dir)
        for case in scenario.cases:
            summary = export_ssp(scenario, case.name,
                                 directory / f"{path.stem}.{case.name}.ssp")
            master = Master(case.loop)
            frame = master.run()
            frame.columns = [_real_name(master, c) for c in frame.columns]
            done[(path.stem, case.name)] = (summary.path, frame, master.step,
                                            summary.multirate)
    return done


def _exported_scenario(path: Path, fmu_dir: Path) -> Scenario:
    """Load a shipped scenario as it is exported here: Jacobi order, cut to ``STOP``."""
    return resolve_scenario(load_scenario(path, fmu_dir).with_overrides(
        {"simulation.order": "jacobi", "simulation.stop_time": STOP}))


def _real_name(master: Master, column: str) -> str:
    """``plant.position`` → ``plant.y`` where the scenario names a port of the FMU."""
    comp, dot, var = column.partition(".")
    return f"{comp}.{master.real_name(comp, var)}" if dot else column


def _outputs(frame: pd.DataFrame, components: set[str]) -> list[str]:
    """Return the recorded FMU variables (``comp.var``, not the sources) of ``components``."""
    return [c for c in frame.columns if "." in c and c.partition(".")[0] in components]


def test_every_shipped_case_exports(exported: dict) -> None:
    assert set(exported) == set(CASES)
    assert len(CASES) >= 40
    # an archive gets the mode any new file of the user's gets (umask), not mkstemp's 0600
    mask = os.umask(0o022)
    os.umask(mask)
    modes = {stat.S_IMODE(path.stat().st_mode) for path, *_ in exported.values()}
    assert modes == {0o666 & ~mask}


@pytest.mark.parametrize(("scenario", "case"), CASES, ids=[f"{s}.{c}" for s, c in CASES])
def test_libcosim_runs_the_case_as_our_jacobi_run(exported: dict, scenario: str,
                                                 case: str) -> None:
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    archive, ours, _, _ = exported[(scenario, case)]
    n = len(ours) - 1
    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_ssp_file(str(archive))
    names = {info.name.decode() for info in execution.slave_infos()}
    columns = _outputs(ours, names)
    assert columns
    series = run_observed(execution, columns, float(ours["time"].iloc[-1]), n)
    worst = 0.0
    for column, found in series.items():  # a slow slave: its own steps only
        steps = sorted(found)
        theirs = np.array([found[k][1] for k in steps])
        worst = max(worst, float(np.max(np.abs(theirs - ours[column].to_numpy()[steps]))))
    del execution
    assert worst <= TOL


@pytest.mark.parametrize(("scenario", "case"), CASES, ids=[f"{s}.{c}" for s, c in CASES])
def test_ecos_runs_the_case_as_our_jacobi_run(exported: dict, scenario: str, case: str,
                                             tbb: Path) -> None:
    from ecospy import EcosLib, EcosSimulation
    from ecospy.EcosSimulation import SimulationListener

    archive, ours, h, multirate = exported[(scenario, case)]
    if multirate:
        pytest.skip("ecos reads no step-size hint: a multi-rate case runs single-rate there")
    n = len(ours) - 1
    EcosLib.set_log_level("warn")
    sim = EcosSimulation(step_size=h, ssp_path=str(archive))
    start = float(ours["time"].iloc[0])
    if start < 0.0:  # the arm's runs start at -0.04 s, the lead of its preview
        assert not sim.init(start_time=start, parameter_set=case)
        sim.free()
        pytest.skip("ecos 0.7.2 refuses a negative start time (init returns false)")
    assert sim.init(start_time=start, parameter_set=case)
    components = {c.partition(".")[0] for c in ours.columns if "." in c}
    columns = _outputs(ours, components)
    rows: list[list[float]] = []

    def row() -> list[float]:
        return [sim.get_real(c.replace(".", "::", 1)) for c in columns]

    class Recorder(SimulationListener):
        def post(self, info) -> None:  # after step k: our row k
            rows.append(row())

    rows.append(row())  # after init(): our row 0
    sim.add_listener("twodof", Recorder())
    sim.step(n)
    sim.terminate()
    sim.free()
    assert np.max(np.abs(np.array(rows) - ours[columns].to_numpy())) <= TOL


@pytest.mark.parametrize(("scenario", "case"), CASES, ids=[f"{s}.{c}" for s, c in CASES])
def test_the_round_trip_runs_the_case_again(exported: dict, scenario: str, case: str) -> None:
    """Export, import (twodof.ssp.importer) and run: the case in Jacobi order, to 1e-12.

    The imported loop has the sources as SignalSource FMUs, evaluated at the host's times
    t_k + h rather than the master's t0 + (k + 1) h (equal but for the last bits).
    """
    from twodof.ssp.importer import load_ssp

    archive, ours, _, _ = exported[(scenario, case)]
    imported = load_ssp(archive)
    (loop,) = [c.loop for c in imported.cases]
    master = Master(loop)
    theirs = master.run()
    theirs.columns = [_real_name(master, c) for c in theirs.columns]
    columns = [c for c in _outputs(ours, {c.name for c in loop.components})
               if c in theirs.columns]
    assert columns
    # a case that diverges stops at its divergence limits, which an SSP cannot carry: the
    # import runs on, and the rows up to the stop are compared
    theirs = theirs.iloc[:len(ours)]
    np.testing.assert_allclose(theirs["time"], ours["time"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(theirs[columns], ours[columns], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(("scenario", "case"), CASES, ids=[f"{s}.{c}" for s, c in CASES])
def test_the_round_trip_keeps_what_the_case_says_beyond_its_loop(
        exported: dict, fmu_dir: Path, scenario: str, case: str) -> None:
    """The annotation gives back the case's name, metrics, figure, sources and the rest.

    Everything the scenario says of the case but its stepping order (an SSP runs in Jacobi
    order, as exported here): the scenario's title and ``[plot]``, the case's name,
    description, ``[metrics]``, ``[analysis]``, ``paper``, ``record``, ``limits``, roles,
    ports and sources, and the values of the inputs nothing drives.
    """
    from twodof.ssp.importer import load_ssp

    path = next(p for p in shipped_scenarios() if p.stem == scenario)
    written = _exported_scenario(path, fmu_dir)
    original = written.case(case)
    imported = load_ssp(exported[(scenario, case)][0])
    (back,) = imported.cases
    assert (imported.case_names, imported.title, imported.description, imported.plot) == (
        [case], written.title, written.description, written.plot)
    assert (back.description, back.metrics, back.analysis, dict(back.paper)) == (
        original.description, original.metrics, original.analysis, dict(original.paper))
    ours, theirs = original.loop, back.loop
    assert dict(theirs.sources) == dict(ours.sources)
    assert (theirs.record, dict(theirs.limits)) == (ours.record, dict(ours.limits))
    assert [(c.name, c.role, dict(c.ports)) for c in theirs.components] == [
        (c.name, c.role, dict(c.ports)) for c in ours.components]
    assert len(theirs.connections) == len(ours.connections)
    written_master, back_master = Master(ours), Master(theirs)
    for comp in ours.components:  # every value an FMU runs with, held inputs too (which
        # the import may state where the scenario left the FMU's start value)
        values = back_master.parameter_values(comp.name)
        assert written_master.parameter_values(comp.name).items() <= values.items()


def test_a_source_and_its_signalsource_parameters_say_the_same() -> None:
    """``source_spec`` reads back what ``source_parameters`` writes, for every shape.

    Over the FMU's start values, as an SSP binds only what the source has.
    """
    from twodof.cosim.signals import source_from_spec
    from twodof.models.signal_source import INTERFACE
    from twodof.ssp.export import source_parameters, source_spec

    starts = {p.name: p.start for p in INTERFACE.parameters}
    specs = [{"kind": "step", "amplitude": 2.0, "time": 0.1, "initial": -1.0, "lead": 0.01},
             {"kind": "s_curve", "amplitude": 104.72, "duration": 1.0, "time": 0.5},
             {"kind": "sines", "amplitudes": [1.0, 0.5], "frequencies": [0.41, 0.83],
              "phases": [0.0, 0.3], "offset": 0.1, "time": 0.2, "fade_in": 0.5,
              "lead": 0.04},
             {"kind": "table", "times": [0.0, 1.0, 2.0], "values": [0.0, 1.0, 0.5],
              "interpolation": "hold"},
             {"kind": "table", "times": [0.0, 1.0], "values": [0.0, 1.0]},
             {"kind": "constant", "value": -0.4}]
    for spec in specs:
        source = source_from_spec(spec)
        back = source_spec({**starts, **source_parameters("r", source)})
        assert source_from_spec(back) == source, spec
    with pytest.raises(ValueError, match=r"kind = 9 is none of 1 \.\. 5"):
        source_spec({**starts, "kind": 9})
    with pytest.raises(ValueError, match=r"n_sines = 17 is none of 1 \.\. 16"):
        source_spec({**starts, "kind": 3, "n_sines": 17})


@pytest.mark.parametrize(("scenario", "case"), CASES, ids=[f"{s}.{c}" for s, c in CASES])
def test_fmpys_simulate_ssp_runs_the_case(exported: dict, scenario: str, case: str) -> None:
    """The runner of fmpy 0.3.32 accepts every exported case (every input is connected).

    Its results follow its own conventions (tests/test_other_tools.py compares them on a
    loop where they coincide with ours); here: 20 steps run, every output finite.
    """
    from fmpy.ssp.simulation import simulate_ssp

    archive, ours, h, _ = exported[(scenario, case)]
    t0 = float(ours["time"].iloc[0])
    result = simulate_ssp(str(archive), start_time=t0, stop_time=t0 + 20 * h, step_size=h)
    assert len(result) == 20
    for name in result.dtype.names:
        assert np.all(np.isfinite(result[name].astype(float))), name


def test_a_conversion_between_units_is_the_whole_transformation(
        fmu_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> None:
    """A plant in degrees under a controller in radians: deg -> rad is the master's.

    The SSD carries the master's conversion as the LinearTransformation with
    ``suppressUnitConversion="true"``: a tool that converts units does not convert again,
    one that does not (libcosim) gets the factor; the import reads it back.
    """
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from lxml import etree

    from plant_fmus import build_dc_motor_deg_fmu
    from twodof.ssp.export import NAMESPACES, SSD_NAME
    from twodof.ssp.importer import load_ssp

    directory = tmp_path_factory.mktemp("deg")
    motor = build_dc_motor_deg_fmu(directory)
    path = directory / "deg.toml"
    path.write_text(f"""
[simulation]
step = 0.002
stop_time = 0.2
order = "jacobi"

[fmus.controller]
fmu = "PDController"
role = "controller"
parameters = {{ Kp = 2.0, Kd = 0.05 }}

[fmus.plant]
fmu = "{motor}"
role = "plant"

[sources.r]
kind = "step"
amplitude = 1.0
time = 0.02

[[connections]]
from = "r"
to = "controller.r"

[[connections]]
from = "plant.angle"
to = "controller.y"

[[connections]]
from = "controller.u"
to = "plant.V"
""", encoding="utf-8")
    scenario = resolve_scenario(load_scenario(path, fmu_dir))
    archive = export_ssp(scenario, None, directory / "deg.ssp").path
    with zipfile.ZipFile(archive) as zf:
        root = etree.fromstring(zf.read(SSD_NAME))
    (link,) = root.findall(".//ssd:Connection[@startConnector='angle']", namespaces=NAMESPACES)
    assert link.get("suppressUnitConversion") == "true"
    (transform,) = link.findall("ssc:LinearTransformation", namespaces=NAMESPACES)
    assert float(transform.get("factor")) == pytest.approx(np.pi / 180, rel=1e-15)
    ours = Master(scenario.cases[0].loop).run()
    assert np.max(np.abs(ours["controller.u"])) > 0.1  # the loop moves

    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_ssp_file(str(archive))
    n = len(ours) - 1
    found = run_observed(execution, ["controller.u"], 0.2, n)["controller.u"]
    del execution
    theirs = np.array([found[k][1] for k in range(n + 1)])
    assert np.max(np.abs(theirs - ours["controller.u"].to_numpy())) <= TOL

    (loop,) = [c.loop for c in load_ssp(archive).cases]
    back = Master(loop).run()
    np.testing.assert_allclose(back["controller.u"], ours["controller.u"], rtol=1e-12,
                               atol=1e-12)
