"""The scenario key table (twodof.scenario.keys) is what the loader accepts, and says.

The loader takes its accepted keys and defaults from the table; these tests pin the
one-line messages for unknown keys to what they were before the table existed (a few
sections, with and without a close match), check that an absent key gets the table's
default, and that the source sections are the source classes' own fields, in the order
``source_from_spec`` lists them.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from twodof.cosim.signals import SOURCE_KINDS, source_from_spec
from twodof.errors import ConfigError
from twodof.scenario import keys
from twodof.scenario.loading import load_scenario

# A complete scenario whose FMUs are paths that need not exist: loading checks every key
# before anything opens an FMU. {SECTION} marks where a test adds one bad key.
SCENARIO = """{top}
[simulation]
step = 0.002
stop_time = 0.01
{simulation}
[fmus.controller]
fmu = "c/PD.fmu"
role = "controller"
{fmus}
[fmus.plant]
fmu = "p/Q.fmu"

[sources.r]
kind = "step"
amplitude = 1.0
{sources}
[[connections]]
from = "r"
to = "controller.r"
{connections}
[metrics]
reference = "r"
output = "plant.theta"
effort = "plant.v_applied"
{metrics}
[analysis]
kind = "qube_loop"
{analysis}
[plot]
time_max = 1.0
{plot}
[cases.a]
description = "x"
{cases}
"""
SECTIONS = ("top", "simulation", "fmus", "sources", "connections", "metrics", "analysis",
            "plot", "cases")

# The messages as the loader gave them before its keys came from the table (verbatim).
MESSAGES = [
    ("top", "zzz = 1", "s.toml: zzz: unknown key (allowed: title, description, simulation, "
     "fmus, sources, connections, record, metrics, analysis, paper, plot, cases)"),
    ("top", "metrix = 1", "s.toml: metrix: unknown key; did you mean 'metrics'?"),
    ("simulation", "zzz = 1", "s.toml: simulation.zzz: unknown key (allowed: step, "
     "stop_time, start_time, order, limits, backend, engine)"),
    ("simulation", "stpe = 1", "s.toml: simulation.stpe: unknown key; did you mean 'step'?"),
    ("fmus", "zzz = 1", "s.toml: fmus.controller.zzz: unknown key (allowed: fmu, role, "
     "period, design, parameters, ports, fmi)"),
    ("fmus", "perod = 1", "s.toml: fmus.controller.perod: unknown key; did you mean "
     "'period'?"),
    ("sources", "zzz = 1", "s.toml: sources.r: unknown key 'zzz' for a step source "
     "(allowed: amplitude, time, initial, lead)"),
    ("sources", "amplitud = 1", "s.toml: sources.r: unknown key 'amplitud' for a step source "
     "(allowed: amplitude, time, initial, lead); did you mean 'amplitude'?"),
    ("connections", "zzz = 1", "s.toml: connections[0].zzz: unknown key (allowed: from, to, "
     "scale, offset)"),
    ("connections", "form = 'r'", "s.toml: connections[0].form: unknown key; did you mean "
     "'from'?"),
    ("metrics", "zzz = 1", "s.toml: metrics.zzz: unknown key (allowed: kind, reference, "
     "output, effort, band, start, frequencies)"),
    ("metrics", "refrence = 'r'", "s.toml: metrics.refrence: unknown key; did you mean "
     "'reference'?"),
    ("analysis", "zzz = 1", "s.toml: analysis.zzz: unknown key (allowed: kind)"),
    ("analysis", "knd = 1", "s.toml: analysis.knd: unknown key; did you mean 'kind'?"),
    ("plot", "zzz = 1", "s.toml: plot.zzz: unknown key (allowed: time_min, time_max, "
     "components, error, error_band, units)"),
    ("plot", "time_mx = 1", "s.toml: plot.time_mx: unknown key; did you mean 'time_max'?"),
    ("cases", "zzz = 1", "s.toml: (case a) cases.a.zzz: unknown key (allowed: title, "
     "description, simulation, fmus, sources, connections, record, metrics, analysis, "
     "paper)"),
    ("cases", "recrd = []", "s.toml: (case a) cases.a.recrd: unknown key; did you mean "
     "'record'?"),
]


def _scenario(tmp_path: Path, section: str = "", line: str = "") -> Path:
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO.format(**{s: line if s == section else "" for s in SECTIONS}),
                    encoding="utf-8")
    return path


@pytest.mark.parametrize(("section", "line", "message"), MESSAGES,
                         ids=[f"{s}-{line.split()[0]}" for s, line, _ in MESSAGES])
def test_an_unknown_key_gets_the_same_one_line_message(tmp_path: Path, monkeypatch,
                                                       section: str, line: str,
                                                       message: str) -> None:
    monkeypatch.chdir(tmp_path)  # the message names the file as given
    with pytest.raises(ConfigError) as caught:
        load_scenario(Path(_scenario(tmp_path, section, line).name), tmp_path / "fmus")
    assert str(caught.value) == message
    assert "\n" not in str(caught.value)


def test_absent_keys_take_the_table_defaults(tmp_path: Path) -> None:
    scenario = load_scenario(_scenario(tmp_path), tmp_path / "fmus")
    case = scenario.case("a")
    loop = case.loop
    assert loop.start_time == keys.SIMULATION.default("start_time")
    assert loop.order == keys.SIMULATION.default("order")
    assert loop.engine == keys.SIMULATION.default("engine")
    assert loop.record == tuple(keys.TOP.default("record"))
    plant = next(c for c in loop.components if c.name == "plant")
    assert plant.role == keys.FMUS.default("role")
    assert plant.period is keys.FMUS.default("period") is None
    assert all(c.offset == keys.CONNECTIONS.default("offset") for c in loop.connections)
    assert case.metrics is not None
    assert case.metrics.kind == keys.METRICS.default("kind")
    assert case.metrics.band == keys.METRICS.default("band")
    assert case.metrics.start == keys.METRICS.default("start")
    assert scenario.plot.error is keys.PLOT.default("error")
    assert scenario.plot.time_min is keys.PLOT.default("time_min") is None


def test_cases_accept_the_top_keys_but_cases_and_plot() -> None:
    assert keys.CASES.names == tuple(n for n in keys.TOP.names if n not in ("cases", "plot"))


def test_every_section_names_each_key_once_with_a_type_and_a_meaning() -> None:
    for section in (*keys.SECTIONS, *keys.source_sections()):
        assert len(set(section.names)) == len(section.names), section.title
        for key in section.keys:
            assert key.type and key.meaning.endswith("."), (section.title, key.name)
            assert key.shown_default


def test_the_source_sections_are_the_source_classes_fields() -> None:
    sections = keys.source_sections()
    assert [s.title for s in sections] == [f'kind = "{k}"' for k in SOURCE_KINDS]
    for section, kind in zip(sections, SOURCE_KINDS, strict=True):
        with pytest.raises(ValueError, match="allowed: ") as caught:
            source_from_spec({"kind": kind, "no_such_key": 1.0})
        allowed = re.search(r"allowed: ([^)]*)\)", str(caught.value))
        assert allowed is not None
        assert section.names == tuple(allowed.group(1).split(", ")), kind
        required = [k.name for k in section.keys if k.required]
        spec = {"kind": kind}
        if required:  # a spec without the required keys names exactly those
            with pytest.raises(ValueError, match="required: ") as missing:
                source_from_spec(spec)
            assert f"required: {', '.join(required)};" in str(missing.value)


def test_a_source_field_without_a_meaning_is_refused(monkeypatch) -> None:
    meanings = dict(keys._SOURCE_MEANINGS)
    del meanings[("step", "lead")]
    monkeypatch.setattr(keys, "_SOURCE_MEANINGS", meanings)
    keys.source_sections.cache_clear()
    try:
        with pytest.raises(LookupError, match="'lead' has no meaning"):
            keys.source_sections()
    finally:
        monkeypatch.undo()
        keys.source_sections.cache_clear()
