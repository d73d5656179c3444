"""``twodof report``: one self-contained HTML file with every shipped scenario (issue 19).

Tier 4: the report runs every file in ``scenarios/``; the test parses the HTML and checks
that it stands on its own: every image is an embedded PNG, every table row has a cell per
column, every link points at an anchor in the file, and every scenario has its section.
"""

from __future__ import annotations

import base64
import html
import re
from html.parser import HTMLParser
from pathlib import Path

import pytest

from conftest import once
from twodof.app.cli import main
from twodof.app.report import (
    CLAIM_COLUMNS,
    _anchor,
    _claims_table,
    _number_text,
    _verdict,
    write_report,
)
from twodof.claims import ClaimResult, all_claims
from twodof.scenario.loading import load_scenario

pytestmark = pytest.mark.fmu

ROOT = Path(__file__).resolve().parent.parent
STUDIES = ("arm", "belt", "qube")
CLAIMS = all_claims()
SCENARIOS = sorted((ROOT / "scenarios").glob("*.toml"))


class _Parsed(HTMLParser):
    """Images, anchors, links and tables of an HTML document."""

    def __init__(self) -> None:
        super().__init__()
        self.images: list[str] = []
        self.ids: set[str] = set()
        self.links: list[str] = []
        self.tables: list[list[int]] = []  # cells per row, per table
        self.classes: list[str] = []  # the class of each table
        self._row = 0

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        if a.get("id"):
            self.ids.add(str(a["id"]))
        if tag == "img":
            self.images.append(str(a.get("src")))
        elif tag == "a":
            self.links.append(str(a.get("href")))
        elif tag == "table":
            self.tables.append([])
            self.classes.append(str(a.get("class")))
        elif tag == "tr":
            self._row = 0
        elif tag in ("td", "th"):
            self._row += 1

    def handle_endtag(self, tag: str) -> None:
        if tag == "tr":
            self.tables[-1].append(self._row)


@pytest.fixture(scope="module")
def report(fmu_dir: Path, thirdparty: Path, tmp_path_factory: pytest.TempPathFactory
           ) -> tuple[str, _Parsed]:
    def make(directory: Path) -> None:
        write_report(directory / "out", fmu_dir=fmu_dir, command="twodof report --out X")

    path = once(tmp_path_factory, "report", make) / "out" / "report.html"
    text = path.read_text(encoding="utf-8")
    parsed = _Parsed()
    parsed.feed(text)
    return text, parsed


def test_every_image_is_an_embedded_png(report) -> None:
    text, parsed = report
    # every scenario draws at least one figure, and seed 000 has five design figures
    assert len(parsed.images) >= len(SCENARIOS) + 5
    for src in parsed.images:
        assert src.startswith("data:image/png;base64,"), src[:40]
        assert base64.b64decode(src.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    # nothing is fetched from elsewhere: no external URL anywhere in the file
    assert not re.search(r"""(src|href)=["'](https?:|//)""", text)


def test_every_table_is_complete_and_every_link_resolves(report) -> None:
    _, parsed = report
    for cells in parsed.tables:
        assert cells and len(set(cells[1:] or cells)) == 1, cells
    metric_tables = [t for t, c in zip(parsed.tables, parsed.classes, strict=True)
                     if c == "metrics"]
    assert len(metric_tables) == len(SCENARIOS)
    assert all(t[0] == 6 for t in metric_tables)
    for href in parsed.links:
        assert href.startswith("#") and href[1:] in parsed.ids, href


def test_every_scenario_and_paper_has_its_section(report) -> None:
    text, parsed = report
    for path in SCENARIOS:
        assert re.sub(r"[^a-z0-9]+", "-", path.stem.lower()) in parsed.ids
    for study in STUDIES:
        assert f"study-{study}" in parsed.ids
    assert "design-belt" in parsed.ids
    for figure in ("Fig. 2", "Fig. 8", "Fig. 9", "Fig. 10", "Fig. 15 (robustness)",
                   "Nyquist plots (Fig. 4)"):
        assert figure in text
    # the paper's value beside ours, and a verdict computed from the two
    assert "<td>settling_time</td>" in text and "differs (+" in text and "agrees (" in text
    assert "twodof report --out X" in text  # the provenance names the command


def _metric_rows(text: str, scenario: str) -> list[list[str]]:
    """Return the cell texts of the body rows of ``scenario``'s metrics table."""
    start = text.index(f'<h3 id="{_anchor(scenario)}">')
    found = re.search(r'<table class="metrics">(.*?)</table>', text[start:], re.DOTALL)
    assert found, scenario
    rows = [[html.unescape(re.sub(r"<[^>]+>", "", cell))
             for cell in re.findall(r"<td[^>]*>(.*?)</td>", row, re.DOTALL)]
            for row in re.findall(r"<tr>(.*?)</tr>", found.group(1), re.DOTALL)]
    return [row for row in rows if row]  # the header row has <th> cells only


def test_the_paper_column_holds_every_printed_value_and_only_those(report, fmu_dir) -> None:
    text, _ = report
    for path in SCENARIOS:
        cases = load_scenario(path, fmu_dir).cases
        printed = {(c.name, metric): value for c in cases for metric, value in c.paper.items()}
        rows = _metric_rows(text, path.stem)
        for case, metric, _, paper, _, verdict in rows:
            value = printed.get((case, metric))
            # "—" exactly where the scenario's [paper] table gives no value
            assert paper == ("—" if value is None else _number_text(value)), \
                (path.stem, case, metric)
            assert (verdict == "—") == (value is None), (path.stem, case, metric, verdict)
        assert set(printed) <= {(r[0], r[1]) for r in rows}, path.stem  # each has its row


def test_every_claim_is_in_the_report_with_its_test_and_holds(report) -> None:
    text, parsed = report
    for study in STUDIES:
        assert f"claims-{study}" in parsed.ids  # each study's claims and errata
    claim_tables = [t for t, c in zip(parsed.tables, parsed.classes, strict=True)
                    if c == "claims"]
    assert sum(len(t) - 1 for t in claim_tables) == len(CLAIMS)
    assert all(set(t) == {len(CLAIM_COLUMNS)} for t in claim_tables)
    for claim in CLAIMS:  # the test that asserts it is the tooltip of its check
        assert f'<td class="check" title="asserted by {claim.test}">holds</td>' in text
    assert text.count(">holds</td>") == len(CLAIMS)  # none fails, none errs


class _Cells(HTMLParser):
    """The ``<col>`` widths, and per row the (text, title) of each cell, of one table."""

    def __init__(self) -> None:
        super().__init__()
        self.widths: list[str] = []
        self.rows: list[list[tuple[str, str | None]]] = []
        self._title: str | None = None
        self._text: list[str] | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        if tag == "col":
            self.widths.append(str(a.get("style")))
        elif tag == "tr":
            self.rows.append([])
        elif tag in ("td", "th"):
            self._text, self._title = [], a.get("title")

    def handle_data(self, data: str) -> None:
        if self._text is not None:
            self._text.append(data)

    def handle_endtag(self, tag: str) -> None:
        if tag in ("td", "th") and self._text is not None:
            self.rows[-1].append(("".join(self._text), self._title))
            self._text = None


@pytest.mark.parametrize("status", ["holds", "does not hold"])
def test_a_claims_table_gives_the_test_a_tooltip_and_the_texts_fixed_widths(
        status: str) -> None:
    claim = CLAIMS[0]
    result = ClaimResult(claim, {}, status == "holds", None, "what the paper prints",
                         "what twodof computes", "the criterion")
    parsed = _Cells()
    parsed.feed("".join(_claims_table([result, result])))
    # a fixed share of the width per column (the layout is fixed), summing to the page
    assert [w.removeprefix("width: ").removesuffix("%") for w in parsed.widths] == \
        [str(w) for _, w in CLAIM_COLUMNS]
    assert sum(w for _, w in CLAIM_COLUMNS) == 100
    head, *rows = parsed.rows
    assert [text for text, _ in head] == [name for name, _ in CLAIM_COLUMNS]
    for row in rows:
        texts = [text for text, _ in row]
        assert texts == [claim.topic, "what the paper prints", "what twodof computes",
                         claim.verdict, "the criterion", status]
        # the test's name is no column of its own: only the check's tooltip names it
        assert row[-1][1] == f"asserted by {claim.test}"
        assert not any(claim.test in text for text in texts)
        assert all(title is None for _, title in row[:-1])
    narrow = min(w for _, w in CLAIM_COLUMNS)
    assert dict(CLAIM_COLUMNS)["check"] == narrow  # the check column is the narrowest


def test_verdicts_compare_with_the_tolerance() -> None:
    assert _verdict(0.0599443, 0.0568) == "differs (+5.5 %)"
    assert _verdict(38.9698, 39.0) == "agrees (-0.1 %)"
    assert _verdict("inf", float("inf")) == "agrees"
    assert _verdict(1.0, None) == "—"


def test_the_command_refuses_an_output_path_that_is_a_file(tmp_path: Path, capsys) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["report", "--out", str(blocker / "sub"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("twodof: error:") and "--out" in err[0]
