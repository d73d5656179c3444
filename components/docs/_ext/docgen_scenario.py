"""Scenario-file reference, generated from :mod:`twodof.scenario.keys`.

The loader accepts exactly the keys of those sections and takes its defaults from them, so
this page says what the loader does. The designs a component's ``design`` may name and the
``[analysis]`` kinds are listed from :mod:`twodof.studies.catalog` (twodof's own and every
study's), with their options.
"""

from __future__ import annotations

import inspect

from docgen_rst import heading, list_table, literal, text

from twodof.scenario.keys import SECTIONS, SOURCE_KIND, Key, Section, source_sections
from twodof.studies.catalog import analysis_kinds, design_functions
from twodof.studies.discovery import studies

__all__ = ["HEADER", "key_row", "scenario_page", "table_id"]

HEADER = ("key", "type", "default", "meaning")


def table_id(section: Section, sources: bool = False) -> str:
    """Return the HTML id of a section's key table (``keys-simulation``, ``sources-s-curve``)."""
    if sources:
        slug = section.title.split("=")[-1].strip().strip('"')
        return f"sources-{slug}".replace("_", "-")  # as docutils writes ids
    slug = section.title.strip("[]").split(".")[0].replace(" ", "-").lower()
    return f"keys-{slug}"


def key_row(key: Key) -> tuple[str, str, str, str]:
    """Return the table row of ``key`` as reST cells (see ``HEADER``)."""
    if key.shown:
        default = key.shown
    elif key.required:
        default = "required"
    else:
        default = literal(key.shown_default)
    return (literal(key.name), text(key.type), default, key.meaning)


def _table(section: Section, name: str) -> str:
    return list_table(HEADER, [key_row(k) for k in section.keys], name,
                      widths=(14, 14, 16, 56))


def _owners(pick: str) -> dict[str, str]:
    """Name → the study that adds it (``designs`` or ``analyses`` of each study)."""
    return {name: study.name for study in studies().values()
            for name in getattr(study, pick)}


def _designs() -> str:
    rows = []
    owners = _owners("designs")
    for name, function in design_functions().items():
        options = []
        for parameter in inspect.signature(function).parameters.values():
            if parameter.kind is parameter.VAR_KEYWORD:
                options.append(f"**{parameter.name}")
            elif parameter.default is parameter.empty:
                options.append(parameter.name)
            else:
                options.append(f"{parameter.name} = {parameter.default!r}")
        summary = (inspect.getdoc(function) or "").split("\n")[0]
        rows.append((literal(name), text(owners.get(name, "twodof")),
                     ", ".join(literal(o) for o in options) or "none", text(summary)))
    return list_table(("design", "from", "options (default)", "what it computes"), rows,
                      "designs", widths=(14, 8, 42, 36))


def _analyses() -> str:
    owners = _owners("analyses")
    rows = [(literal(name), text(owners[name]), text(kind.description))
            for name, kind in analysis_kinds().items()]
    return list_table(("kind", "from", "what it computes"), rows, "analysis-kinds",
                      widths=(14, 8, 78))


def scenario_page() -> str:
    """Return the scenario-file reference page (reST)."""
    page = heading("Scenario file reference", 0)
    page += ("Every key of every table of a scenario file, with its TOML type, its default "
             "and its meaning. Generated from :mod:`twodof.scenario.keys`, the table the "
             "loader (:mod:`twodof.scenario.loading`) takes its accepted keys and defaults from: a "
             "key not listed here is refused in one line naming the closest one. Units are "
             "in brackets; see the :doc:`scenario guide </scenarios>` for how the pieces fit.\n\n")
    for section in SECTIONS:
        page += heading(section.title, 1)
        page += section.meaning + "\n\n"
        page += _table(section, table_id(section))
    page += heading("[sources.NAME]", 1)
    page += ("A time signal fed into FMU inputs, evaluated on the tick grid; its values "
             "carry the units of the inputs it drives. ``kind`` chooses the shape; the other "
             "keys are those of that shape.\n\n")
    kind = Section("[sources.NAME]", "", (SOURCE_KIND,))
    page += _table(kind, "sources-kind")
    for section in source_sections():
        page += heading(section.title, 2)
        page += section.meaning + "\n\n"  # the source class's summary line, reST
        page += _table(section, table_id(section, sources=True))
    page += heading("Designs", 1)
    page += ("What ``design = { name = \"NAME\", OPTION = value }`` in ``[fmus.NAME]`` may "
             "name; the design computes parameter values, and the component's ``parameters`` "
             "are applied over them.\n\n")
    page += _designs()
    page += heading("Analysis kinds", 1)
    page += ("What ``[analysis] kind = \"KIND\"`` may name: each is a study's "
             "(:attr:`twodof.studies.plugin.Study.analyses`).\n\n")
    page += _analyses()
    return page
