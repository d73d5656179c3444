"""Every claim of the documentation about the papers, computed and asserted.

``test_claim[<key>]`` evaluates the claim of :mod:`twodof.claims` with that key — the same
evaluation the documentation's claim tables and ``twodof report`` show — and asserts its
criterion. A claim that reads a co-simulated scenario gets the session's run of it
(``scenario_run``, shared with the other seed tests) and may read no other.
"""

from __future__ import annotations

import string

import pytest

from twodof.claims import VERDICTS, Claim, all_claims, claims_of, evaluate
from twodof.locations import shipped_scenarios
from twodof.results.run_result import Result


def _marks(claim: Claim) -> list[pytest.MarkDecorator]:
    return [pytest.mark.fmu] if claim.scenarios else []


@pytest.mark.parametrize("claim", [pytest.param(c, id=c.key, marks=_marks(c))
                                   for c in all_claims()])
def test_claim(claim: Claim, request: pytest.FixtureRequest) -> None:
    def runs(name: str) -> Result:
        assert name in claim.scenarios, f"{claim.key} reads {name!r}, not in its scenarios"
        return request.getfixturevalue("scenario_run")(name)[0]

    (result,) = evaluate([claim], runs)
    assert result.error is None, f"{claim.key}: {result.error}"
    assert result.holds, (f"{claim.key} ({claim.verdict}): {result.criterion} does not hold; "
                          f"twodof: {result.finding}; values {result.values}")


def test_every_claim_reads_only_shipped_scenarios_and_formats_only_its_values() -> None:
    shipped = {p.stem for p in shipped_scenarios()}
    for claim in all_claims():
        assert set(claim.scenarios) <= shipped, claim.key
        for template in (claim.paper, claim.finding, claim.criterion):
            fields = [f for _, f, _, _ in string.Formatter().parse(template) if f]
            assert all(f.isidentifier() for f in fields), (claim.key, template)


def test_every_paper_has_claims_of_every_verdict_it_needs() -> None:
    for study in ("arm", "belt", "qube"):
        verdicts = {c.verdict for c in claims_of(study)}
        assert {"reproduced", "erratum"} <= verdicts, study
    assert {c.verdict for c in all_claims()} <= set(VERDICTS)


def test_an_unknown_topic_is_refused_with_the_topics_there_are() -> None:
    with pytest.raises(KeyError, match="its topics"):
        claims_of("qube", "Table IX")
