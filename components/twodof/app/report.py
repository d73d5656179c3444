"""``twodof report``: run every shipped scenario and write one self-contained HTML report.

Per study (:mod:`twodof.studies`; a scenario ``NAME_*`` is study ``NAME``'s): the study's
design figures, then each scenario's description, its figures inline (PNG as ``data:``
URIs), and a table of its figures with the paper's printed value beside ours where the
scenario states one (``[paper]`` tables) and the relative difference; then the study's
claims and errata (:mod:`twodof.claims`), each evaluated on this run's results with its
verdict, whether its criterion holds, and the test that asserts it. A last section
gives the versions, the platform, the command and the wall time that produced it. Nothing
is fetched: the file opens offline.
"""

from __future__ import annotations

import base64
import html
import io
import math
import platform
import re
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

from twodof import __version__
from twodof.errors import ConfigError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from twodof.claims import ClaimResult
    from twodof.results.run_result import Result
    from twodof.studies.plugin import Study

__all__ = ["REPORT_FILE", "ReportSection", "scenario_overrides", "write_report"]

#: The report's file name inside ``--out``.
REPORT_FILE = "report.html"

OTHER = "other"  # scenarios of no study (third-party plants)

#: Metrics listed for every case, by metric kind (those a paper prints are added).
HEADLINE = {
    "step": ("settling_time", "overshoot", "peak_effort"),
    "tracking": ("max_abs_error", "overall_max_abs_error", "overall_peak_effort"),
    "frequency_response": (),
}
#: Relative difference up to which a computed figure is called "agrees" with the paper.
AGREES = 0.05

#: Columns of a paper's claims table: heading and share of the width [%]. The test that
#: asserts a claim is the ``title`` (tooltip) of its check cell, not a column of its own.
CLAIM_COLUMNS = (("topic", 7), ("the paper", 25), ("twodof", 31), ("verdict", 10),
                 ("criterion", 22), ("check", 5))

_STYLE = """
body { font-family: sans-serif; max-width: 70em; margin: 2em auto; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; font-size: 0.9em; }
th, td { border: 1px solid #bbb; padding: 0.2em 0.6em; text-align: left; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
table.claims { table-layout: fixed; width: 100%; }
table.claims td { vertical-align: top; overflow-wrap: break-word; }
table.claims td.check { cursor: help; }
img { max-width: 100%; border: 1px solid #ddd; }
.desc { white-space: pre-wrap; color: #444; }
"""


@dataclass(frozen=True)
class ReportSection:
    """One scenario in the report.

    Attributes
    ----------
    study : str
        The study's name or :data:`OTHER`.
    name : str
        Scenario name (file stem).
    title, description : str
        From the scenario file.
    figures : tuple of (str, bytes)
        Caption and PNG bytes of each figure.
    rows : tuple of tuple of str
        Table rows: case, metric, twodof, paper, unit, verdict.
    seconds : float
        Wall time of the run and its figures [s].
    """

    study: str
    name: str
    title: str
    description: str
    figures: tuple[tuple[str, bytes], ...]
    rows: tuple[tuple[str, str, str, str, str, str], ...]
    seconds: float


def _png(fig: Figure) -> bytes:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    buffer = io.BytesIO()
    FigureCanvasAgg(fig)
    fig.savefig(buffer, format="png", dpi=90)
    return buffer.getvalue()


def _study_of(scenario: str) -> str:
    from twodof.studies.discovery import study_of

    study = study_of(scenario)
    return OTHER if study is None else study.name


def _number_text(value: object) -> str:
    if isinstance(value, float):
        return "∞" if math.isinf(value) else f"{value:.6g}"
    return "—" if value is None else str(value)


def _as_float(value: object) -> float | None:
    """Return a metric or printed value as a number (``"inf"`` as metrics.json stores it)."""
    if isinstance(value, bool):
        return None
    if isinstance(value, int | float):
        return float(value)
    if isinstance(value, str) and value in ("inf", "-inf"):
        return float(value)
    return None


def _verdict(value: object, printed: object) -> str:
    """``agrees (+1.2 %)`` within :data:`AGREES`, ``differs (…)`` beyond, ``—`` without."""
    ours, paper = _as_float(value), _as_float(printed)
    if ours is None or paper is None:
        return "—"
    if ours == paper:
        return "agrees"
    if paper == 0 or not (math.isfinite(ours) and math.isfinite(paper)):
        return "differs"
    diff = (ours - paper) / abs(paper)
    return f"{'agrees' if abs(diff) <= AGREES else 'differs'} ({100 * diff:+.1f} %)"


def _rows(result: Result) -> list[tuple[str, str, str, str, str, str]]:
    metrics = result.metric_values
    rows = []
    for case in result.cases:
        if f"{case.name}.status" not in metrics:
            continue
        status = metrics[f"{case.name}.status"]
        kind = case.metrics.kind if case.metrics is not None else None
        names = [*HEADLINE.get(kind or "", ()), *[k for k in case.paper
                                                 if k not in HEADLINE.get(kind or "", ())]]
        if status != "completed":
            rows.append((case.name, "status", str(status), "—", "", "—"))
            names = [n for n in names if n.startswith("overall_")]
        for name in names:
            value = metrics.get(f"{case.name}.{name}")
            if value is None:
                continue
            printed = metrics.get(f"{case.name}.{name}.paper")
            rows.append((case.name, name, _number_text(_as_float(value) or value),
                         _number_text(_as_float(printed) if printed is not None else None),
                         result.metric_units.get(f"{case.name}.{name}") or "",
                         _verdict(value, printed)))
    return rows


def scenario_overrides(overrides: Mapping[str, Any], scenario: str) -> dict[str, Any]:
    """Pick one scenario's ``--set`` overrides: unprefixed ones and ``SCENARIO:NAME`` ones.

    Parameters
    ----------
    overrides : mapping
        Name → value; a name ``SCENARIO:plant.encoder_counts`` applies to that scenario
        only, a name without a prefix (``simulation.engine``) to every scenario.
    scenario : str
        The scenario's name (its file's stem).
    """
    chosen = {}
    for name, value in overrides.items():
        target, sep, key = name.rpartition(":")
        if not sep or target == scenario:
            chosen[key] = value
    return chosen


def _section(path: Path, fmu_dir: Path | None, overrides: Mapping[str, Any]
             ) -> tuple[ReportSection, Result]:
    from twodof.results.output_files import analysis_figures
    from twodof.scenario.loading import load_scenario
    from twodof.scenario.runner import run_scenario

    start = time.perf_counter()
    result = run_scenario(load_scenario(path, fmu_dir, scenario_overrides(overrides,
                                                                         path.stem)))
    title = result.scenario.title or path.stem
    figures = []
    if any(c.metrics is not None for c in result.cases):
        figures.append((f"{title}: time responses", _png(result.plot())))
    figures += [(f"{title}: {caption}", _png(fig)) for _, caption, fig in
                analysis_figures(result)]
    return ReportSection(study=_study_of(path.stem), name=path.stem, title=title,
                         description=result.scenario.description.strip(),
                         figures=tuple(figures), rows=tuple(_rows(result)),
                         seconds=time.perf_counter() - start), result


def _versions() -> list[tuple[str, str]]:
    out = [("twodof", __version__), ("Python", sys.version.split()[0]),
           ("platform", platform.platform())]
    for package in ("numpy", "scipy", "pandas", "control", "slycot", "fmpy", "pythonfmu",
                    "matplotlib"):
        try:
            out.append((package, metadata.version(package)))
        except metadata.PackageNotFoundError:
            out.append((package, "not installed"))
    return out


def _figure(caption: str, png: bytes) -> str:
    data = base64.b64encode(png).decode("ascii")
    return (f'<figure><img src="data:image/png;base64,{data}" alt="{html.escape(caption)}">'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")


def _anchor(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")


def _claims_table(results: Sequence[ClaimResult]) -> list[str]:
    """Lay out a paper's claims in the columns of :data:`CLAIM_COLUMNS`.

    The widths are fixed, so the texts share the page instead of wrapping around a long
    test name; each check cell names the test that asserts its claim in its ``title``.
    """
    e = html.escape
    cols = "".join(f'<col style="width: {width}%">' for _, width in CLAIM_COLUMNS)
    head = "".join(f"<th>{e(name)}</th>" for name, _ in CLAIM_COLUMNS)
    out = [f'<table class="claims"><colgroup>{cols}</colgroup>'
           f"<thead><tr>{head}</tr></thead><tbody>"]
    for r in results:
        out.append(f"<tr><td>{e(r.claim.topic)}</td><td>{e(r.paper)}</td>"
                   f"<td>{e(r.finding)}</td><td>{e(r.claim.verdict)}</td>"
                   f"<td>{e(r.criterion)}</td>"
                   f'<td class="check" title="asserted by {e(r.claim.test)}">'
                   f"{e(r.status)}</td></tr>")
    out.append("</tbody></table>")
    return out


def _contents(parts: Sequence[str], headings: Mapping[str, str],
              sections: Sequence[ReportSection], designs: Mapping[str, Sequence[Any]],
              claims: Sequence[ClaimResult]) -> list[str]:
    """Lay out the table of contents: per study its design, scenarios and claims."""
    e = html.escape
    out = ['<nav><h2 id="contents">Contents</h2><ul>']
    for part in parts:
        out.append(f'<li><a href="#study-{part}">{e(headings[part])}</a><ul>')
        if designs.get(part):
            out.append(f'<li><a href="#design-{part}">the design</a></li>')
        for s in sections:
            if s.study == part:
                out.append(f'<li><a href="#{_anchor(s.name)}">{e(s.name)}</a></li>')
        if any(r.claim.study == part for r in claims):
            out.append(f'<li><a href="#claims-{part}">claims and errata</a></li>')
        out.append("</ul></li>")
    out.append('<li><a href="#provenance">Provenance</a></li></ul></nav>')
    return out


def _scenario_section(s: ReportSection) -> list[str]:
    """Lay out one scenario: heading, description, figures and its table of figures."""
    e = html.escape
    out = [f'<h3 id="{_anchor(s.name)}">{e(s.name)}: {e(s.title)}</h3>',
           f'<p class="desc">{e(s.description)}</p>',
           *(_figure(caption, png) for caption, png in s.figures),
           '<table class="metrics"><thead><tr><th>case</th><th>metric</th><th>twodof</th>'
           "<th>paper</th><th>unit</th><th>verdict</th></tr></thead><tbody>"]
    for case, metric, ours, printed, unit, verdict in s.rows:
        out.append(f"<tr><td>{e(case)}</td><td>{e(metric)}</td>"
                   f'<td class="num">{e(ours)}</td><td class="num">{e(printed)}</td>'
                   f"<td>{e(unit)}</td><td>{e(verdict)}</td></tr>")
    out.append(f"</tbody></table><p>run and figures: {s.seconds:.1f} s</p>")
    return out


def _claims_section(part: str, own: Sequence[ClaimResult]) -> list[str]:
    """Lay out a study's claims: how many hold, and their table."""
    from twodof.claims.record import TEST_FILE

    held = sum(r.holds for r in own)
    return [f'<h3 id="claims-{part}">Claims and errata</h3>',
            f"<p>{len(own)} claims of the documentation, evaluated on this run; {held} hold. "
            f"Each is asserted by a test of <code>{html.escape(TEST_FILE)}</code>, named in "
            "the tooltip of its check.</p>", *_claims_table(own)]


def _html(sections: Sequence[ReportSection], command: str, seconds: float,
          designs: dict[str, list[tuple[str, bytes]]] | None = None,
          claims: Sequence[ClaimResult] = (),
          studies: Mapping[str, Study] | None = None) -> str:
    e = html.escape
    designs = designs or {}
    studies = studies or {}
    headings = {name: study.title for name, study in studies.items()} | {
        OTHER: "Other scenarios"}
    parts = [p for p in (*studies, OTHER)
             if any(s.study == p for s in sections) or p in designs]
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
           f"<title>twodof {e(__version__)}: reproduction report</title>",
           f"<style>{_STYLE}</style></head><body>",
           f"<h1>twodof {e(__version__)}: reproduction report</h1>",
           f"<p>{len(sections)} scenarios, {sum(len(s.figures) for s in sections)} figures, "
           f"run in {seconds:.1f} s. Every number below was computed by this run; the "
           "paper's printed values stand beside them where a scenario states one.</p>",
           *_contents(parts, headings, sections, designs, claims)]
    for part in parts:
        out.append(f'<h2 id="study-{part}">{e(headings[part])}</h2>')
        if part in studies and studies[part].reference:
            out.append(f'<p class="desc">{e(studies[part].reference)}</p>')
        if designs.get(part):
            out.append(f'<h3 id="design-{part}">The design</h3>')
            out.extend(_figure(caption, png) for caption, png in designs[part])
        for s in (s for s in sections if s.study == part):
            out.extend(_scenario_section(s))
        own = [r for r in claims if r.claim.study == part]
        if own:
            out.extend(_claims_section(part, own))
    out.append('<h2 id="provenance">Provenance</h2><table><tbody>')
    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M:%S UTC")
    for key, value in [*_versions(), ("command", command), ("date", stamp),
                       ("wall time", f"{seconds:.1f} s")]:
        out.append(f"<tr><th>{e(key)}</th><td>{e(value)}</td></tr>")
    out.append('</tbody></table><p><a href="#contents">back to the contents</a></p>')
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def write_report(out_dir: Path, scenarios: Sequence[Path] | None = None,
                 fmu_dir: Path | None = None, command: str = "twodof report",
                 progress: Callable[[str], None] | None = None,
                 overrides: Mapping[str, Any] | None = None) -> Path:
    """Run the scenarios, evaluate the claims on them, and write ``report.html``.

    Parameters
    ----------
    out_dir : Path
        Directory for the report (created; an existing ``report.html`` is replaced).
    scenarios : sequence of Path, optional
        Scenario files; default every shipped one and every study's own
        (:func:`twodof.locations.known_scenarios`).
    fmu_dir : Path, optional
        Directory of built-in FMUs (the resolution order of
        :func:`twodof.fmu.builder.ensure_fmu`).
    command : str
        The command line recorded in the provenance table.
    progress : callable, optional
        Called with a line as each scenario, and then the claims, start.
    overrides : mapping, optional
        ``--set`` values (:func:`scenario_overrides`): ``NAME`` for every scenario,
        ``SCENARIO:NAME`` for one. A prefix that names no scenario is refused.

    Returns
    -------
    Path
        The report file.
    """
    from twodof.locations import known_scenarios
    from twodof.results.safe_files import make_directory

    paths = known_scenarios() if scenarios is None else [Path(p) for p in scenarios]
    overrides = dict(overrides or {})
    unknown = sorted({n.rpartition(":")[0] for n in overrides if ":" in n}
                     - {p.stem for p in paths})
    if unknown:
        raise ConfigError(f"names no scenario of the report (scenarios: "
                          f"{', '.join(p.stem for p in paths)})", key="--set",
                          value=unknown[0])
    make_directory(out_dir, "--out", what="the report directory")
    start = time.perf_counter()
    sections, results = [], {}
    for number, path in enumerate(paths, 1):
        if progress is not None:
            progress(f"[{number}/{len(paths)}] running {path.stem}")
        section, results[path.stem] = _section(path, fmu_dir, overrides)
        sections.append(section)
    from twodof.claims import all_claims, evaluate
    from twodof.studies.discovery import studies

    known = studies()
    designs = {name: [(caption, _png(fig)) for caption, fig in study.figures()]
               for name, study in known.items() if study.figures is not None}
    if progress is not None:
        progress("evaluating the claims")
    # the claims whose scenarios this report ran (all of them for the shipped set)
    claims = evaluate([c for c in all_claims() if set(c.scenarios) <= set(results)],
                      results.__getitem__)
    text = _html(sections, command, time.perf_counter() - start, designs, claims, known)
    target = out_dir / REPORT_FILE
    partial = target.with_name(f".{REPORT_FILE}.partial")
    partial.write_text(text, encoding="utf-8")
    partial.replace(target)
    return target
