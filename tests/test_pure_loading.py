"""Loading a scenario is pure; one explicit step resolves it (issue 28, item 2).

Loading reads and checks only: no FMU is built or fetched, no design computed, and the
FMU directory is not even read. :func:`twodof.scenario.resolve.resolve_scenario` then gives the
cases a run takes, and ``twodof check`` checks a scenario offline unless ``--resolve``.
"""

from __future__ import annotations

import dataclasses
import socket
import subprocess
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import pytest

import twodof
from log_capture import twodof_warnings
from twodof.app.cli import main
from twodof.cosim import kernel
from twodof.cosim.fmu import FMUDescription
from twodof.cosim.loop_model import Component, DesignSpec, FMUReference
from twodof.cosim.master import Master
from twodof.design import cache as design_cache
from twodof.design import named_designs as registry
from twodof.errors import ConfigError
from twodof.fmu import builder, native_builder
from twodof.fmu.builder import BACKENDS, BUILTIN_FMUS, builtin_description, fmu_file
from twodof.scenario import thirdparty
from twodof.scenario.loading import load_case, load_scenario
from twodof.scenario.resolve import resolve_case, resolve_scenario
from twodof.scenario.runner import check_scenario
from twodof.studies import catalog

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = sorted((ROOT / "scenarios").glob("*.toml"))
PD_STEP = ROOT / "scenarios" / "qube_pd_step.toml"


class Forbidden(BaseException):
    """Raised by anything that builds, designs or fetches (BaseException: never caught)."""


def _refuse(what: str):
    def refuse(*args, **kwargs):
        raise Forbidden(f"{what} was called")
    return refuse


@pytest.fixture
def offline(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Iterator[Path]:
    """Block compiling, design synthesis and the network; give an empty FMU directory."""
    for module, names in ((native_builder, ("build_native_fmu", "_compile", "zig_version")),
                          (kernel, ("load_kernel", "_compile")),
                          (builder, ("ensure_fmu", "build_fmu", "build_all", "_build",
                                     "_build_script", "shipped_fmu")),
                          (registry, ("compute_design", "_cached_design")),
                          (catalog, ("apply_design",)),
                          (design_cache, ("load", "store")),
                          (thirdparty, ("thirdparty_fmu", "fetch_thirdparty")),
                          (urllib.request, ("urlopen",)),
                          (socket, ("create_connection", "getaddrinfo")),
                          (subprocess, ("run",))):
        for name in names:
            monkeypatch.setattr(module, name, _refuse(f"{module.__name__}.{name}"))
    monkeypatch.setattr(socket.socket, "connect", _refuse("socket.connect"))
    designs = {name: _refuse(f"design {name}") for name in catalog.design_functions()}
    monkeypatch.setattr(catalog, "design_functions", lambda: designs)  # studies' designs too
    empty = tmp_path / "fmus"
    empty.mkdir()
    monkeypatch.setenv("TWODOF_FMU_DIR", str(empty))
    yield empty
    assert not any(empty.iterdir()), "loading wrote into the FMU directory"


# -- (a) loading builds, designs and fetches nothing -----------------------------------------


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_every_shipped_scenario_and_case_loads_offline(path: Path, offline: Path) -> None:
    scenario = load_scenario(path, offline)
    assert not scenario.resolved  # every shipped scenario names a built-in or pinned FMU
    for name in scenario.case_names:
        case = load_case(path, name, {}, offline)
        assert case == scenario.case(name)
        for comp in case.loop.components:
            assert isinstance(comp.fmu, FMUReference) and comp.fmu.fmu_dir == offline
            assert comp.fmu.backend in BACKENDS
    assert twodof.load(path.stem, fmus=offline).cases == scenario.cases
    again = scenario.with_overrides({"simulation.stop_time": 0.1})
    assert {c.loop.stop_time for c in again.cases} == {0.1}


def test_a_loaded_component_carries_its_reference_design_and_explicit_parameters(
        offline: Path) -> None:
    scenario = load_scenario(ROOT / "scenarios" / "qube_fig3.toml", offline)
    controller = _component(scenario.case("cnf"), "controller")
    assert controller.fmu == FMUReference("CNFController", "native", offline)
    assert isinstance(controller.design, DesignSpec)
    assert controller.design.name == "qube_cnf" and controller.design.key == \
        "fmus.controller.design"
    plant = _component(scenario.case("cnf"), "plant")
    assert plant.design is None and plant.parameters  # the file's explicit values only
    python = load_scenario(PD_STEP, offline, backend="python")
    assert _component(python.cases[0], "plant").fmu.backend == "python"
    mass_damper = load_scenario(ROOT / "scenarios" / "thirdparty_mass_damper.toml", offline)
    assert _component(mass_damper.cases[0], "plant").fmu.name == "thirdparty:Mass_Damper"


@pytest.mark.parametrize(("old", "new", "message"), [
    ('fmu = "QubeServo2"', 'fmu = "QubeServo"', "fmus.plant.fmu = 'QubeServo': unknown "
     "built-in FMU (built-in: "),
    ('fmu = "QubeServo2"', 'fmu = "QubeServo"', "; did you mean 'QubeServo2'?"),
    ('fmu = "QubeServo2"', 'fmu = "thirdparty:Mass_Dampr"', "fmus.plant.fmu = "
     "'thirdparty:Mass_Dampr': no pinned third-party FMU 'Mass_Dampr' (pinned: Mass_Damper"),
    ('fmu = "PDController"', 'fmu = "PDController"\ndesign = "pd_modl"',
     "fmus.controller.design = 'pd_modl': unknown design (designs: cnf_model, pd_model, "),
])
def test_what_needs_no_fmu_is_still_checked_at_load(old: str, new: str, message: str,
                                                    offline: Path, tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(PD_STEP.read_text().replace(old, new, 1))
    with pytest.raises(ConfigError) as caught:
        load_scenario(path, offline)
    assert message in str(caught.value) and "\n" not in str(caught.value)
    assert str(caught.value).startswith(f"{path}: ")


def test_a_master_is_never_built_from_an_unresolved_case(offline: Path) -> None:
    scenario = load_scenario(PD_STEP, offline)
    with pytest.raises(ConfigError) as caught:
        Master(scenario.cases[0].loop)
    assert str(caught.value) == ("fmus.controller: not resolved (FMU 'PDController' not "
                                 "located): resolve the scenario before running it "
                                 "(twodof.scenario.resolve.resolve_scenario)")
    with pytest.raises(ConfigError, match=r"qube_pd_step.toml: fmus.controller: not resolved"):
        check_scenario(scenario)
    with pytest.raises(ConfigError, match="is not located yet: resolve the scenario first"):
        _component(scenario.cases[0], "plant").file  # noqa: B018


# -- (b) resolving gives the cases a run takes ---------------------------------------------


def _component(case, name: str) -> Component:
    return next(c for c in case.loop.components if c.name == name)


def _expected(comp: Component) -> tuple[Path, dict]:
    """Find a loaded component's FMU file and parameters the way a run finds them."""
    fmu = comp.fmu
    if isinstance(fmu, FMUReference):
        if fmu.name.startswith(thirdparty.THIRDPARTY_PREFIX):
            fmu = thirdparty.thirdparty_fmu(fmu.name.removeprefix("thirdparty:"), fmu.fmu_dir)
        else:
            fmu = builder.ensure_fmu(fmu.name, fmu.fmu_dir, fmu.backend)
    designed = {} if comp.design is None else catalog.apply_design(
        comp.design.name, dict(comp.design.options))
    return fmu, {**designed, **comp.parameters}


@pytest.mark.fmu
@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_resolving_gives_the_fmu_files_and_parameters_a_run_takes(
        path: Path, fmu_dir: Path, thirdparty: Path) -> None:
    loaded = load_scenario(path, fmu_dir)
    resolved = resolve_scenario(loaded)
    assert resolved.resolved and resolve_scenario(resolved) is resolved  # a no-op once done
    assert resolved.case_names == loaded.case_names
    for before, after in zip((loaded.base, *loaded.cases), (resolved.base, *resolved.cases),
                             strict=True):
        assert after.resolved
        for comp, done in zip(before.loop.components, after.loop.components, strict=True):
            fmu, parameters = _expected(comp)
            assert done.fmu == fmu and done.file.is_file()
            assert dict(done.parameters) == parameters and done.design is None
            assert dataclasses.replace(done, fmu=comp.fmu, parameters=comp.parameters,
                                       design=comp.design) == comp  # nothing else changes
        assert dataclasses.replace(after.loop, components=before.loop.components) == \
            before.loop
        assert dataclasses.replace(after, loop=before.loop) == before
    for name in loaded.case_names:  # one case at a time (a sweep's way): the same case
        assert resolve_case(load_case(path, name, {}, fmu_dir), path) == resolved.case(name)
    check_scenario(resolved)  # and every check of a run passes


def _cnf_only(tmp_path: Path) -> Path:
    """qube_fig3 with its CNF cases only (every case designs its controller)."""
    path = tmp_path / "cnf.toml"
    path.write_text((ROOT / "scenarios" / "qube_fig3.toml").read_text().split("[cases.pd]")[0])
    return path


@pytest.mark.fmu
def test_overrides_before_or_after_loading_resolve_to_the_same_cases(fmu_dir: Path,
                                                                     tmp_path: Path) -> None:
    path = _cnf_only(tmp_path)
    overrides = {"controller.design.beta": 0.2, "plant.m_d": 0.06,
                 "simulation.stop_time": 0.3}
    loaded = load_scenario(path, fmu_dir)
    later = resolve_scenario(resolve_scenario(loaded).with_overrides(overrides))
    at_once = resolve_scenario(load_scenario(path, fmu_dir, overrides))
    assert later == at_once
    cnf = _component(later.case("cnf"), "controller")
    spec = _component(loaded.case("cnf"), "controller").design
    assert spec is not None
    options = {**spec.options, "beta": 0.2}
    assert dict(cnf.parameters) == {**catalog.apply_design("qube_cnf", options),
                                    **_component(loaded.case("cnf"), "controller").parameters}
    assert _component(later.case("cnf"), "plant").parameters["m_d"] == 0.06


@pytest.mark.fmu
def test_parameters_over_a_design_warn_at_resolve_once(fmu_dir: Path, tmp_path: Path) -> None:
    path = _cnf_only(tmp_path)
    with twodof_warnings() as messages:
        loaded = load_scenario(path, fmu_dir, {"controller.beta": 0.5})
        assert not messages  # loading computes no design, so it cannot compare
        resolved = resolve_scenario(loaded)
        again = len(messages)
        resolve_scenario(load_scenario(path, fmu_dir, {"controller.beta": 0.5}))
        assert len(messages) == again  # once per process
    assert {_component(c, "controller").parameters["beta"] for c in resolved.cases} == {0.5}
    warned = sorted(m for m in messages if "parameters override what design" in m)
    assert warned == [  # the base and case cnf share one line; case linear designs beta = 0
        "fmus.controller: parameters override what design 'qube_cnf' computes: beta = 0.5 "
        "(design: 0.0); the parameters win (drop them to run the design's values)",
        "fmus.controller: parameters override what design 'qube_cnf' computes: beta = 0.5 "
        "(design: 0.16); the parameters win (drop them to run the design's values)"]


# -- (c) twodof check, offline by default --------------------------------------------------


@pytest.mark.parametrize("name", ["qube_pd_step", "qube_fig3", "belt_fig12", "arm_fig5"])
def test_check_is_offline_and_fast_on_an_empty_fmu_directory(
        name: str, offline: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", name, "--fmus", str(offline)]) == 0
    out = capsys.readouterr().out.splitlines()
    cases = load_scenario(ROOT / "scenarios" / f"{name}.toml", offline).case_names
    assert [line.split(":")[0] for line in out] == [f"{name}.{c}" for c in cases]
    assert all(": ok (2 FMUs, " in line for line in out)


def test_check_offline_builds_no_compiled_loop_either(
        offline: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", "qube_pd_step", "--fmus", str(offline), "--engine", "compiled"]) == 0
    assert capsys.readouterr().out.count(": ok (2 FMUs, 300 steps of 0.002 s") == 2
    assert main(["check", "qube_pd_step", "--fmus", str(offline), "--set",
                 "simulation.engine=compild"]) == 2
    assert "simulation.engine = 'compild': must be one of" in capsys.readouterr().err


def test_check_says_which_third_party_fmu_it_could_not_read_offline(
        offline: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", "thirdparty_mass_damper", "--fmus", str(offline)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out and all("read, not checked against its FMUs (plant: thirdparty:Mass_Damper: "
                       "not fetched; twodof check --resolve fetches and checks it)" in line
                       for line in out)


@pytest.mark.parametrize(("old", "new", "message"), [
    ('to = "plant.v_m"', 'to = "plant.v_mm"', r"connections\[2\]\.to = 'plant\.v_mm': FMU "
     r"'plant' \(QubeServo2\.fmu\) has no variable 'v_mm'; did you mean 'v_m'\?$"),
    ("encoder_counts = 2048", "encoder_count = 2048", r"fmus\.plant\.parameters\."
     r"encoder_count = 2048: FMU 'plant' \(QubeServo2\.fmu\) has no variable "
     r"'encoder_count'; did you mean 'encoder_counts'\?$"),
    ('output = "plant.theta"', 'output = "plant.angle"', r"metrics\.output = "
     r"'plant\.angle': not a recorded signal"),
    ("encoder_counts = 2048", "encoder_counts = 2048.5", r"encoder_counts = 2048\.5: "
     r"'encoder_counts' of FMU 'plant' is Integer; got float$"),
])
def test_check_offline_reports_a_wrong_name_in_one_line(
        old: str, new: str, message: str, offline: Path, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    import re

    path = tmp_path / "typo.toml"
    text = PD_STEP.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))
    assert main(["check", str(path), "--fmus", str(offline)]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert captured.out == "" and len(lines) == 1, captured
    assert lines[0].startswith(f"twodof: error: {path}: "), lines[0]
    assert re.search(message, lines[0]), lines[0]


@pytest.mark.fmu
@pytest.mark.parametrize("name", BUILTIN_FMUS)
def test_an_unbuilt_description_declares_what_the_built_fmus_do(name: str,
                                                                 fmu_dir: Path) -> None:
    unbuilt = FMUDescription.unbuilt(Path(f"{name}.fmu"), builtin_description(name))
    assert not unbuilt.built
    for backend in BACKENDS:
        built = FMUDescription(fmu_file(name, fmu_dir, backend))
        assert built.variables == unbuilt.variables, backend
        assert built.units == unbuilt.units and built.model_identifier == name
        assert [(u.variable.name, [d.name for d in u.dependencies or ()])
                for u in built.model_description.outputs] == \
            [(u.variable.name, [d.name for d in u.dependencies or ()])
             for u in unbuilt.model_description.outputs]


@pytest.mark.fmu
@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_check_offline_says_what_check_resolve_says(
        path: Path, fmu_dir: Path, thirdparty: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", str(path), "--fmus", str(fmu_dir), "--resolve"]) == 0
    resolved = capsys.readouterr().out
    assert main(["check", str(path), "--fmus", str(fmu_dir)]) == 0  # fetched: read offline
    assert capsys.readouterr().out == resolved


# -- (d) a design's own errors come at resolve, named by file and key ----------------------


@pytest.mark.fmu
@pytest.mark.parametrize(("design", "message"), [
    ('{ name = "qube_cnf", bogus = 1.0 }',
     "{'bogus': 1.0}: design 'qube_cnf': unexpected option 'bogus'"),
    ('{ name = "cnf_model", a0 = 0.0, a1 = -10.0, b = 20.0, omega_n = 30.0, zeta = 1.5, '
     'L_R = 50.0 }', ": design 'cnf_model': need omega_n > 0 and 0 < zeta < 1, got 30.0, 1.5"),
])
def test_a_design_error_appears_at_resolve_with_file_and_key(
        design: str, message: str, fmu_dir: Path, tmp_path: Path) -> None:
    path = tmp_path / "designed.toml"
    path.write_text(PD_STEP.read_text() + f"\n[cases.designed.fmus.controller]\ndesign = "
                                           f"{design}\n")
    scenario = load_scenario(path, fmu_dir)  # the options are the design's to judge
    with pytest.raises(ConfigError) as caught:
        resolve_scenario(scenario)
    text = str(caught.value)
    assert text.startswith(f"{path}: (case designed) fmus.controller.design = "), text
    assert text.endswith(message) and "\n" not in text, text
    with pytest.raises(ConfigError) as one:  # one case at a time (a sweep): the same line
        resolve_case(load_case(path, "designed", {}, fmu_dir), path)
    assert str(one.value) == text


def test_run_resolves_and_a_design_error_stops_it_before_anything_runs(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "designed.toml"
    path.write_text(PD_STEP.read_text() + '\n[fmus.controller.design]\nname = "arm_preview"\n'
                                          'K2 = "nope"\n')
    assert main(["check", str(path), "--fmus", str(tmp_path / "fmus")]) == 0  # not computed
    capsys.readouterr()
    assert main(["run", str(path), "--fmus", str(tmp_path / "fmus"), "--out",
                 str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"twodof: error: {path}: fmus.controller.design = {{'K2': 'nope'}}: "
                   f"design 'arm_preview': K2 must be 'printed' or 'synthesized', got 'nope'"]
    assert not (tmp_path / "out").exists() and not (tmp_path / "fmus").exists()
