"""Every claim the studies' documentation makes, computed and checked.

>>> from twodof.claims import all_claims, evaluate, shipped_runs
>>> results = evaluate(all_claims(), shipped_runs())            # doctest: +SKIP
>>> [r.claim.key for r in results if not r.holds]               # doctest: +SKIP
[]

Each study brings its claims (:attr:`twodof.studies.plugin.Study.claims`, keys
``<study>.<name>``); :mod:`twodof.claims.record` defines the record and its evaluation.
``tests/test_claims.py`` asserts each; the documentation's study pages (the ``claims``
directive) and ``twodof report`` show the same evaluation.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from twodof.claims.record import VERDICTS, Claim, ClaimResult, Runs, evaluate

if TYPE_CHECKING:
    from twodof.results.run_result import Result

__all__ = ["VERDICTS", "Claim", "ClaimResult", "Runs", "all_claims", "claims_of", "evaluate",
           "shipped_runs"]


def all_claims() -> tuple[Claim, ...]:
    """Every claim of every study, study by study in discovery order.

    Raises
    ------
    ValueError
        A key defined twice, or a claim whose key names another study than the one that
        brings it.
    """
    from twodof.studies.discovery import studies

    claims: list[Claim] = []
    seen: set[str] = set()
    for study in studies().values():
        for claim in study.claims() if study.claims is not None else ():
            if claim.study != study.name:
                raise ValueError(f"study {study.name!r} brings the claim {claim.key!r}, "
                                 f"whose key names study {claim.study!r}")
            if claim.key in seen:
                raise ValueError(f"claim key {claim.key!r} is defined twice")
            seen.add(claim.key)
            claims.append(claim)
    return tuple(claims)


def claims_of(study: str, topic: str | None = None) -> tuple[Claim, ...]:
    """Return the claims of one study, optionally of one topic (``"Table II"``).

    Raises
    ------
    KeyError
        No claim matches (a misspelt study or topic must not give an empty table).
    """
    every = all_claims()
    found = tuple(c for c in every if c.study == study and (topic is None or c.topic == topic))
    if not found:
        topics = sorted({c.topic for c in every if c.study == study})
        raise KeyError(f"no claims of study {study!r}" + (f" on {topic!r}" if topic else "")
                       + (f"; its topics: {', '.join(topics)}" if topics else ""))
    return found


def shipped_runs(fmu_dir: Path | None = None,
                 progress: Callable[[str], None] | None = None) -> Runs:
    """Scenario name → result of the scenario (all cases), each run once.

    Parameters
    ----------
    fmu_dir : Path, optional
        Directory of built-in FMUs (the resolution order of
        :func:`twodof.fmu.builder.ensure_fmu`; default :func:`twodof.locations.default_fmu_dir`).
    progress : callable, optional
        Called with a line as each scenario starts (``running NAME``).
    """
    from twodof.locations import find_scenario
    from twodof.scenario.loading import load_scenario
    from twodof.scenario.runner import run_scenario

    @functools.cache
    def run(name: str) -> Result:
        if progress is not None:
            progress(f"running {name}")
        return run_scenario(load_scenario(find_scenario(name), fmu_dir), progress=False)

    return run
