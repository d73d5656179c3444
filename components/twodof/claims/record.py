"""The claim record, its evaluation and its text: one place for every reproduction claim.

A :class:`Claim` is one statement of a study's documentation — a figure reproduced,
a figure not reproduced, an erratum confirmed, or a finding the paper does not make. It
carries the function that computes its figures, the criterion that makes its verdict true,
and the templates its text is written from. ``tests/test_claims.py`` evaluates every claim
and asserts its criterion (the test is named by the claim's key); the documentation's
claim tables and ``twodof report`` format the same evaluation. So no number of the
documentation's results is typed by hand: the printed values are constants of the claim
modules (or the scenario files' ``[paper]`` tables), ours are computed.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

if TYPE_CHECKING:
    from twodof.results.run_result import Result

__all__ = ["TEST_FILE", "VERDICTS", "Claim", "ClaimResult", "Runs", "Values", "evaluate",
           "relative_difference"]

#: Verdicts, in the order the tables list them.
Verdict = Literal["reproduced", "not reproduced", "erratum", "beyond the paper"]
VERDICTS: tuple[Verdict, ...] = ("reproduced", "not reproduced", "erratum",
                                 "beyond the paper")
#: The test file whose ``test_claim[<key>]`` asserts each claim.
TEST_FILE = "tests/test_claims.py"

#: Figures of one claim: name → number (ours and, where a template needs it, the paper's).
Values = Mapping[str, float]
#: Scenario name → its result (all cases); callers cache, claims only read.
Runs = Callable[[str], "Result"]


@dataclass(frozen=True)
class Claim:
    """One claim about a paper, with what computes it and what makes it true.

    Attributes
    ----------
    key : str
        Unique, ``<study>.<name>`` (``"qube.pd_settling"``); the test's id.
    topic : str
        Where in the paper (``"Table II"``, ``"eq. (31)"``, ``"Fig. 5"``).
    paper : str
        What the paper prints or says, a :meth:`str.format` template over the values
        (printed numbers may be written out: they are the paper's).
    verdict : {"reproduced", "not reproduced", "erratum", "beyond the paper"}
        What the documentation says of it.
    compute : callable
        ``compute(runs) -> Values``; ``runs`` gives the results of the shipped scenarios
        named in ``scenarios`` (and only those).
    finding : str
        What twodof computes, a template over the values.
    criterion : str
        The test's criterion in words with its tolerance and why, a template over the values.
    holds : callable
        ``holds(values) -> bool``: the criterion itself.
    scenarios : tuple of str
        Shipped scenarios ``compute`` reads (co-simulated, so the test needs the FMUs).
    """

    key: str
    topic: str
    paper: str
    verdict: Verdict
    compute: Callable[[Runs], Values]
    finding: str
    criterion: str
    holds: Callable[[Values], bool]
    scenarios: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        """Check the key and the verdict (a typo must not reach a table)."""
        study, _, name = self.key.partition(".")
        if not (study.isalnum() and study[:1].isalpha() and study.islower()
                and name.replace("_", "").isalnum()):
            raise ValueError(f"claim key {self.key!r} is not '<study>.<name>' (a study name, "
                             "a dot, letters, digits and underscores)")
        if self.verdict not in VERDICTS:
            raise ValueError(f"claim {self.key}: verdict {self.verdict!r} is not one of "
                             f"{', '.join(VERDICTS)}")

    @property
    def study(self) -> str:
        """The name of the study the claim is about (the key's prefix)."""
        return self.key.split(".", 1)[0]

    @property
    def test(self) -> str:
        """The pytest node id that asserts this claim."""
        return f"{TEST_FILE}::test_claim[{self.key}]"


@dataclass(frozen=True)
class ClaimResult:
    """A claim evaluated: its figures, whether its criterion holds, and its text.

    Attributes
    ----------
    claim : Claim
    values : dict of str to float
        What ``compute`` returned (empty after an error).
    holds : bool
        The criterion on the values (False after an error).
    error : str or None
        One line, when computing or formatting failed.
    paper, finding, criterion : str
        The claim's templates formatted with the values (the raw template after an error).
    seconds : float
        Time to compute [s].
    """

    claim: Claim
    values: dict[str, float] = field(default_factory=dict)
    holds: bool = False
    error: str | None = None
    paper: str = ""
    finding: str = ""
    criterion: str = ""
    seconds: float = 0.0

    @property
    def status(self) -> str:
        """``"holds"``, ``"does not hold"`` or ``"error: …"``."""
        if self.error is not None:
            return f"error: {self.error}"
        return "holds" if self.holds else "does not hold"


def relative_difference(ours: float, paper: float) -> float:
    """``(ours − paper)/|paper|`` [-]; the comparison every "within x %" criterion uses."""
    if paper == 0 or not math.isfinite(paper):
        raise ValueError(f"no relative difference to a printed {paper}")
    return (ours - paper) / abs(paper)


def _evaluate_one(claim: Claim, runs: Runs) -> ClaimResult:
    start = time.perf_counter()
    try:
        values = {k: float(v) for k, v in claim.compute(runs).items()}
        texts = [t.format(**values) for t in (claim.paper, claim.finding, claim.criterion)]
        holds = bool(claim.holds(values))
    except Exception as exc:  # reported in the result, in one line
        message = " ".join(f"{type(exc).__name__}: {exc}".split())
        return ClaimResult(claim, error=message, paper=claim.paper, finding=claim.finding,
                           criterion=claim.criterion, seconds=time.perf_counter() - start)
    paper, finding, criterion = texts
    return ClaimResult(claim, values, holds, None, paper, finding, criterion,
                       time.perf_counter() - start)


def evaluate(claims: Iterable[Claim], runs: Runs) -> list[ClaimResult]:
    """Evaluate claims; an error in one is reported in its result, the others go on.

    Parameters
    ----------
    claims : iterable of Claim
    runs : callable
        Scenario name → result (cached by the caller: several claims read one scenario).

    Returns
    -------
    list of ClaimResult
        In the order given.
    """
    return [_evaluate_one(claim, runs) for claim in claims]
