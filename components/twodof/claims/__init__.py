"""Every claim the documentation makes about the three papers, computed and checked.

>>> from twodof.claims import CLAIMS, evaluate, shipped_runs
>>> results = evaluate(CLAIMS, shipped_runs())                  # doctest: +SKIP
>>> [r.claim.key for r in results if not r.holds]               # doctest: +SKIP
[]

The claims of each paper live in one module (:mod:`twodof.claims.seed000`,
:mod:`~twodof.claims.seed001`, :mod:`~twodof.claims.seed002`); :mod:`twodof.claims.registry`
defines the record. ``tests/test_claims.py`` asserts each; the documentation's seed pages
(the ``claims`` directive) and ``twodof report`` show the same evaluation.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from twodof.choices import PAPERS
from twodof.claims import seed000, seed001, seed002
from twodof.claims.registry import VERDICTS, Claim, ClaimResult, Runs, evaluate

if TYPE_CHECKING:
    from twodof.result import Result

__all__ = ["CLAIMS", "VERDICTS", "Claim", "ClaimResult", "Runs", "claims_of", "evaluate",
           "shipped_runs"]

#: Every claim, by seed.
CLAIMS: tuple[Claim, ...] = (*seed002.CLAIMS, *seed000.CLAIMS, *seed001.CLAIMS)


def _unique(claims: tuple[Claim, ...]) -> None:
    seen: set[str] = set()
    for claim in claims:
        if claim.key in seen:
            raise ValueError(f"claim key {claim.key!r} is defined twice")
        if claim.seed not in PAPERS:
            raise ValueError(f"claim {claim.key!r} is about no paper of twodof.choices.PAPERS")
        seen.add(claim.key)
    if unclaimed := sorted(set(PAPERS) - {claim.seed for claim in claims}):
        raise ValueError(f"no claims about seed {', '.join(unclaimed)} of twodof.choices.PAPERS")


_unique(CLAIMS)


def claims_of(seed: str, topic: str | None = None) -> tuple[Claim, ...]:
    """Return the claims of one paper, optionally of one topic (``"Table II"``).

    Raises
    ------
    KeyError
        No claim matches (a misspelt seed or topic must not give an empty table).
    """
    found = tuple(c for c in CLAIMS if c.seed == seed and (topic is None or c.topic == topic))
    if not found:
        topics = sorted({c.topic for c in CLAIMS if c.seed == seed})
        raise KeyError(f"no claims of seed {seed!r}" + (f" on {topic!r}" if topic else "")
                       + (f"; its topics: {', '.join(topics)}" if topics else ""))
    return found


def shipped_runs(fmu_dir: Path | None = None,
                 progress: Callable[[str], None] | None = None) -> Runs:
    """Scenario name → result of the shipped scenario (all cases), each run once.

    Parameters
    ----------
    fmu_dir : Path, optional
        Directory of built-in FMUs (the resolution order of
        :func:`twodof.fmu.builder.ensure_fmu`; default :func:`twodof.locations.default_fmu_dir`).
    progress : callable, optional
        Called with a line as each scenario starts (``running belt_fig12``).
    """
    from twodof.locations import find_scenario
    from twodof.runner import run_scenario
    from twodof.scenario import load_scenario

    @functools.cache
    def run(name: str) -> Result:
        if progress is not None:
            progress(f"running {name}")
        return run_scenario(load_scenario(find_scenario(name), fmu_dir), progress=False)

    return run
