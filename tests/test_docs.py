"""The documentation site builds with warnings as errors, and its generated pages are whole.

One build (``python3 -m sphinx -W --keep-going -b html components/docs OUT``, as a reader
would run it) for the module; then the generated FMU reference names every variable of every
built-in FMU in its row, the scenario reference every key of every section of
:mod:`twodof.scenario.keys` with its type, default and meaning, and the API index every
module of the package that is not left out, and each study page a claims table row per claim
(computed in the build: the FMUs come from the session's ``fmu_dir``). README's relative
links all lead to files.
"""

from __future__ import annotations

import html
import importlib.util
import os
import re
import runpy
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import once
from twodof.claims import all_claims
from twodof.fmu.builder import BUILTIN_FMUS
from twodof.models.components import interface
from twodof.scenario.keys import SECTIONS, SOURCE_KIND, source_sections

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "components" / "docs"
sys.path.insert(0, str(DOCS / "_ext"))

from docgen_api import plan_modules  # noqa: E402  (the generator, from the docs' _ext)
from docgen_claims import COLUMNS as CLAIM_COLUMNS  # noqa: E402
from docgen_claims import row_id as claims_row_id  # noqa: E402
from docgen_claims import table_id as claims_table_id  # noqa: E402
from docgen_fmus import table_id as fmu_table_id  # noqa: E402
from docgen_scenario import table_id as keys_table_id  # noqa: E402

BUILD_TIMEOUT = 600  # [s] a build takes about 90 s on 2 cores; this only stops a hang


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory, fmu_dir: Path) -> Path:
    """Build the site once into a fresh directory; fail with Sphinx's own messages."""
    if importlib.util.find_spec("sphinx") is None:  # installed by the [test] extra
        pytest.fail(f"sphinx is not installed for {sys.executable} (pip install -e '.[docs]')")
    def build(directory: Path) -> None:
        out = directory / "html"
        proc = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b",
                               "html", str(DOCS), str(out)], cwd=ROOT, capture_output=True,
                              text=True, timeout=BUILD_TIMEOUT, check=False,
                              env={**os.environ, "TWODOF_FMU_DIR": str(fmu_dir)})
        assert proc.returncode == 0, proc.stderr[-8000:] or proc.stdout[-4000:]

    return once(tmp_path_factory, "site", build) / "html"


def _table(page: Path, table_id: str) -> list[list[str]]:
    """Return the rows (cell texts, markup removed) of the table ``table_id`` on ``page``."""
    text = page.read_text(encoding="utf-8")
    match = re.search(rf'<table[^>]*\bid="{re.escape(table_id)}"[^>]*>(.*?)</table>', text,
                      re.DOTALL)
    assert match, f"no table {table_id!r} on {page.name}"
    rows = []
    for row in re.findall(r"<tr[^>]*>(.*?)</tr>", match.group(1), re.DOTALL):
        cells = re.findall(r"<t[dh][^>]*>(.*?)</t[dh]>", row, re.DOTALL)
        rows.append([" ".join(html.unescape(re.sub(r"<[^>]+>", "", c)).split())
                     for c in cells])
    return rows


def _tooltips(page: Path, table_id: str) -> dict[str, list[str]]:
    """Return the ``abbr`` titles (tooltips) of each row with an id of table ``table_id``."""
    text = page.read_text(encoding="utf-8")
    match = re.search(rf'<table[^>]*\bid="{re.escape(table_id)}"[^>]*>(.*?)</table>', text,
                      re.DOTALL)
    assert match, f"no table {table_id!r} on {page.name}"
    return {row: [html.unescape(t) for t in re.findall(r'<abbr title="([^"]*)"', cells)]
            for row, cells in re.findall(r'<tr[^>]*\bid="([^"]+)"[^>]*>(.*?)</tr>',
                                         match.group(1), re.DOTALL)}


def _plain(rst: str) -> str:
    """Return the text a reST cell of the generators renders as (literals, escapes)."""
    return " ".join(re.sub(r"\\(.)", r"\1", rst.replace("``", "")).split())


def test_every_variable_of_every_builtin_fmu_has_its_row(site: Path) -> None:
    index = (site / "_generated" / "fmus" / "index.html").read_text(encoding="utf-8")
    for fmu in BUILTIN_FMUS:
        assert f"{fmu}.html" in index, fmu
        rows = _table(site / "_generated" / "fmus" / f"{fmu}.html", fmu_table_id(fmu))
        assert rows[0][:3] == ["variable", "vr", "causality"]
        variables = interface(fmu).variables()
        assert [r[0] for r in rows[1:]] == [v.name for v in variables], fmu
        for row, var in zip(rows[1:], variables, strict=True):
            assert row[1:4] == [str(var.vr), var.causality, var.type], (fmu, var.name)
            assert row[7].startswith(var.spec.description), (fmu, var.name)


def test_every_scenario_key_has_its_row_with_type_default_and_meaning(site: Path) -> None:
    page = site / "_generated" / "scenario_keys.html"
    tables = [(keys_table_id(s), s.keys) for s in SECTIONS]
    tables.append(("sources-kind", (SOURCE_KIND,)))
    tables += [(keys_table_id(s, sources=True), s.keys) for s in source_sections()]
    for table_id, keys in tables:
        rows = _table(page, table_id)
        assert rows[0] == ["key", "type", "default", "meaning"]
        assert [r[0] for r in rows[1:]] == [k.name for k in keys], table_id
        for row, key in zip(rows[1:], keys, strict=True):
            default = "required" if key.required and not key.shown else key.shown_default
            assert row[1:] == [key.type, _plain(default), _plain(key.meaning)], \
                (table_id, key.name)


def test_every_module_not_left_out_has_an_api_page(site: Path) -> None:
    left_out = runpy.run_path(str(DOCS / "conf.py"))["api_left_out"]
    plan = plan_modules("twodof", left_out)
    assert plan.problems == ()
    assert "twodof.scenario.loading" in plan.documented and "twodof.__main__" in plan.left_out
    listed = [r[0] for r in _table(site / "_generated" / "api" / "index.html", "api-modules")]
    assert listed[1:] == list(plan.documented)
    for name in plan.documented:
        page = (site / "_generated" / "api" / f"{name}.html").read_text(encoding="utf-8")
        assert f'id="module-{name}"' in page, name


def test_the_narrative_pages_are_in_the_site(site: Path) -> None:
    for name in ("timing", "tools", "scenarios", "install", "studies/qube", "studies/belt",
                 "studies/arm", "add_study"):
        assert (site / f"{name}.html").is_file(), name


@pytest.mark.parametrize("study", ["arm", "belt", "qube"])
def test_every_claim_has_its_row_on_its_study_page(site: Path, study: str) -> None:
    page = site / "studies" / f"{study}.html"
    claims = [c for c in all_claims() if c.study == study]
    header = [name for name, _ in CLAIM_COLUMNS]
    assert min(CLAIM_COLUMNS, key=lambda c: c[1])[0] == "check"  # the narrowest column
    rows, tooltips = {}, {}
    for topic in dict.fromkeys(c.topic for c in claims):
        table_id = claims_table_id(study, topic)
        table = _table(page, table_id)
        assert table[0] == header
        assert all(len(row) == len(header) and all(row) for row in table[1:]), table_id
        tooltips.update(_tooltips(page, table_id))
        rows.update(zip(_tooltips(page, table_id), table[1:], strict=True))
    assert len(rows) == len(claims)
    for claim in claims:
        row = dict(zip(header, rows[claims_row_id(claim.key)], strict=True))
        assert row["verdict"] == claim.verdict and row["check"] == "holds"
        # the test that asserts the claim is the check's tooltip, not a column of text
        assert tooltips[claims_row_id(claim.key)] == [f"asserted by {claim.test}"]
        assert not any(claim.test in cell for cell in row.values())
        # every template was formatted: no "{name}" or "{name:.3f}" is left
        texts = row["the paper"] + row["twodof"] + row["criterion"]
        assert not re.search(r"\{[A-Za-z_]\w*(:[^{}]*)?\}", texts), row


def test_readme_links_lead_to_files() -> None:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    links = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text)
    assert links
    for link in links:
        assert not re.match(r"[a-z]+:", link), f"README links outside the repository: {link}"
        assert (ROOT / link).exists(), f"README links to a missing file: {link}"


def _readme_commands() -> list[str]:
    """Return the README's two commands: the command lines of its first bash block."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = re.search(r"## Two commands.*?```bash\n(.*?)```", text, re.S)
    assert block, "README has no 'Two commands' block"
    return [line for line in block.group(1).splitlines()
            if line.strip() and not line.startswith("#")]


def test_ci_runs_the_readme_test_command_in_a_virtual_environment() -> None:
    setup, tests = _readme_commands()
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert tests in ci.splitlines()  # verbatim
    for command in (setup, tests):
        assert command.startswith("python3 -m venv .venv && ")  # no system-wide install
    assert "-n auto" in tests  # every core (pytest-xdist, in the test extra)
