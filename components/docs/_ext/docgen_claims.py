"""The ``claims`` directive: a table of a study's claims, computed at build time.

In a Markdown page::

    ```{claims} qube
    :topic: Table II
    ```

renders the claims of study ``qube`` (:func:`twodof.claims.claims_of`) on that topic as a
table — what
the paper says, what twodof computes, the verdict, its criterion and whether it holds —
evaluated in this build by the same code ``tests/test_claims.py`` runs. So the numbers on
the study pages are computed, never typed. The test that asserts a claim is the tooltip of
its check (an ``abbr`` title), and each row's id is the claim's (:func:`row_id`), so the
texts get the width and a claim can still be linked to. A claim whose computation fails or
whose criterion does not hold is a build warning (an error under ``-W``), and so is a claim
that no directive shows.

The co-simulated claims run the shipped scenarios with the built-in FMUs of
``$TWODOF_FMU_DIR`` (default the user cache; built there when missing). All claims are
evaluated once per build process, at the first directive.
"""

from __future__ import annotations

import functools
import re
from typing import Any, ClassVar

from docutils import nodes
from docutils.parsers.rst import directives
from sphinx.application import Sphinx
from sphinx.environment import BuildEnvironment
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective

__all__ = ["COLUMNS", "ClaimsDirective", "row_id", "table_id"]

_log = logging.getLogger(__name__)
#: Columns of a claims table: heading and relative width.
COLUMNS = (("the paper", 25), ("twodof", 33), ("verdict", 10), ("criterion", 26),
           ("check", 6))


def table_id(study: str, topic: str | None) -> str:
    """Return the HTML id of a claims table (``claims-qube-table-ii``)."""
    slug = re.sub(r"[^a-z0-9]+", "-", (topic or "all").lower()).strip("-")
    return f"claims-{study}-{slug}"


@functools.cache
def _evaluated() -> dict[str, Any]:
    """Every claim evaluated once: key → ClaimResult."""
    from twodof.claims import all_claims, evaluate, shipped_runs

    claims = all_claims()
    _log.info("twodof: evaluating %d claims (co-simulating the scenarios they read)",
              len(claims))
    return {r.claim.key: r for r in evaluate(claims, shipped_runs())}


def row_id(key: str) -> str:
    """Return the HTML id of a claim's row (``claim-qube-pd-settling``)."""
    return nodes.make_id(f"claim-{key}")


def _paragraph(text: str) -> nodes.paragraph:
    return nodes.paragraph(text, text)


def _check(result: Any) -> list[nodes.Node]:
    """Return the claim's status, with the test that asserts it as its tooltip."""
    para = nodes.paragraph()
    para += nodes.abbreviation(result.status, result.status,
                               explanation=f"asserted by {result.claim.test}")
    return [para]


def _row(cells: list[list[nodes.Node]], ids: list[str] | None = None) -> nodes.row:
    row = nodes.row(ids=ids or [])
    for content in cells:
        entry = nodes.entry()
        entry.extend(content)
        row += entry
    return row


class ClaimsDirective(SphinxDirective):
    """``claims STUDY`` with ``:topic:`` (optional): the claims table of one study."""

    required_arguments = 1
    optional_arguments = 0
    has_content = False
    option_spec: ClassVar[dict[str, Any]] = {"topic": directives.unchanged_required}

    def run(self) -> list[nodes.Node]:
        """Evaluate (once per build) and return the table."""
        from twodof.claims import claims_of

        study, topic = self.arguments[0], self.options.get("topic")
        try:
            claims = claims_of(study, topic)
        except KeyError as exc:
            _log.warning("claims: %s", exc.args[0], location=self.get_location())
            return []
        results = _evaluated()
        shown = self.env.__dict__.setdefault("twodof_claims_shown", {})
        # the widths as given (Sphinx lays tables out automatically otherwise), page-wide
        table = nodes.table(ids=[table_id(study, topic)], classes=["claims", "colwidths-given"],
                            width="100%")
        group = nodes.tgroup(cols=len(COLUMNS))
        table += group
        for _, width in COLUMNS:
            group += nodes.colspec(colwidth=width)
        head = nodes.thead()
        head += _row([[_paragraph(name)] for name, _ in COLUMNS])
        group += head
        body = nodes.tbody()
        group += body
        for claim in claims:
            result = results[claim.key]
            shown[claim.key] = self.env.docname
            if result.error is not None or not result.holds:
                _log.warning("claim %s (%s): %s — %s", claim.key, claim.verdict,
                             result.status, result.criterion, location=self.get_location())
            lead = f"{claim.topic}: {result.paper}" if topic is None else result.paper
            body += _row([[_paragraph(lead)], [_paragraph(result.finding)],
                          [_paragraph(claim.verdict)], [_paragraph(result.criterion)],
                          _check(result)], ids=[row_id(claim.key)])
        return [table]


def _merge(app: Sphinx, env: BuildEnvironment, docnames: set[str],
           other: BuildEnvironment) -> None:
    env.__dict__.setdefault("twodof_claims_shown", {}).update(
        other.__dict__.get("twodof_claims_shown", {}))


def _purge(app: Sphinx, env: BuildEnvironment, docname: str) -> None:
    shown = env.__dict__.get("twodof_claims_shown", {})
    for key in [k for k, doc in shown.items() if doc == docname]:
        del shown[key]


def _every_claim_shown(app: Sphinx, env: BuildEnvironment) -> None:
    from twodof.claims import all_claims

    shown = env.__dict__.get("twodof_claims_shown", {})
    for claim in all_claims():
        if claim.key not in shown:
            _log.warning("claim %s is shown by no claims directive (topic %r of study %s)",
                         claim.key, claim.topic, claim.study)


def setup_claims(app: Sphinx) -> None:
    """Register the directive and the check that every claim is shown."""
    app.add_directive("claims", ClaimsDirective)
    app.connect("env-merge-info", _merge)
    app.connect("env-purge-doc", _purge)
    app.connect("env-check-consistency", _every_claim_shown)
