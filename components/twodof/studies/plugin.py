"""What a study adds to twodof: the one small interface every study registers through.

A **study** is a body of work on top of the general engine — the reproduction of a paper,
or a user's own investigation — with one name (``mystudy``) used everywhere: its folder
(``twodof/studies/mystudy/`` for the built-in ones, or a folder of the user's), the prefix
of its scenarios (``mystudy_step.toml``), its report section, the prefix of its claims
(``mystudy.overshoot``) and its documentation page. A study registers one :class:`Study`;
what it adds are plain functions:

* **designs**: ``design = { name = "...", ... }`` of a scenario's FMU table, keyword options
  → FMU parameter values (:mod:`twodof.design.named_designs` computes and caches them);
* **analyses**: ``[analysis] kind = "..."`` of a scenario case, an :class:`AnalysisKind` that
  turns the run's master into metrics and data, and that data into tables and figures;
* **figures**: its design figures, drawn without co-simulation (the report's first part);
* **claims**: what its documentation claims, each with the function that computes it
  (:class:`twodof.claims.record.Claim`);
* **scenarios**: the directory of its scenario files (built-in studies: twodof's own).

Components (plants and controllers) are not a study's: they stay in the component registry
(:mod:`twodof.models.components`), and a study only uses them. Everything a study adds is
looked up by name through :mod:`twodof.studies.discovery`; no engine module names a study.
This module imports nothing heavy: a study's ``Study`` is built at discovery, and its
functions import their numerics when called.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from twodof.errors import ConfigError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from twodof.claims.record import Claim
    from twodof.cosim.master import Master
    from twodof.results.run_result import Result
    from twodof.scenario.loading import Case

__all__ = ["STUDY_NAME", "AnalysisKind", "CaseAnalysis", "Study", "StudyError"]

#: A study's name: lower-case letters and digits, starting with a letter (it is also the
#: prefix of the study's scenario names, before an underscore).
STUDY_NAME = re.compile(r"[a-z][a-z0-9]*")


class StudyError(ConfigError):
    """A study that cannot be registered: a bad name, a clash, a broken folder or package.

    A configuration error (the command line exits with status 2 and prints it in one line).
    """


@dataclass(frozen=True)
class CaseAnalysis:
    """What an analysis computes for one case.

    Attributes
    ----------
    metrics : dict of str to float
        Added to the case's metrics (``<case>.<metric>`` of ``metrics.json``).
    data : object
        Anything the analysis kind's ``tables`` and ``figures`` read again
        (``Result.analyses[case]``).
    """

    metrics: Mapping[str, float]
    data: Any = None


#: ``(file stem suffix, caption, figure)``: written as ``<scenario>_<suffix>.<format>`` by
#: ``twodof run``, embedded with its caption by ``twodof report``.
AnalysisFigure = tuple[str, str, "Figure"]


@dataclass(frozen=True)
class AnalysisKind:
    """An ``[analysis] kind`` of a scenario case.

    Attributes
    ----------
    analyse : callable
        ``analyse(master, case) -> CaseAnalysis`` after the case has run; reads the loop's
        FMUs and the parameter values they ran with (``master.component_of``,
        ``master.parameter_values``). Errors are :class:`twodof.errors.ConfigError`.
    tables : callable, optional
        ``tables(result, data) -> {file name: DataFrame}`` over the data of every case of
        this kind (``data``: case → ``CaseAnalysis.data``), written as CSV.
    figures : callable, optional
        ``figures(result, data) -> [AnalysisFigure, ...]`` over the same data.
    description : str
        One line for the scenario-file reference.
    cache : bool
        Whether ``analyse`` is a function of the case's components (their FMUs' model
        identifiers, the parameter values they run with and their periods), the tick and
        the case's ``[metrics]`` only; then twodof keeps its result on disk, keyed by these
        and by the code of the analysis's folder (:mod:`twodof.design.cache`), and a second
        run of the same case reads it back.
    """

    analyse: Callable[[Master, Case], CaseAnalysis]
    tables: Callable[[Result, Mapping[str, Any]], Mapping[str, Any]] | None = None
    figures: Callable[[Result, Mapping[str, Any]], Sequence[AnalysisFigure]] | None = None
    description: str = ""
    cache: bool = True


@dataclass(frozen=True)
class Study:
    """One study: its name, what it is about, and what it adds (module docstring).

    Attributes
    ----------
    name : str
        :data:`STUDY_NAME`; its scenarios are named ``<name>_*``, its claims ``<name>.*``.
    title : str
        One line: the report's section heading and the documentation page's title.
    reference : str
        The paper (authors, title, venue, year) or other source the study follows.
    designs : mapping of str to callable
        Design name → ``function(**options) -> {FMU parameter: value}``.
    analyses : mapping of str to AnalysisKind
        ``[analysis] kind`` → the analysis.
    figures : callable, optional
        ``figures() -> [(caption, Figure), ...]``: the design figures.
    claims : callable, optional
        ``claims() -> tuple of Claim``: the documentation's claims, keys ``<name>.<key>``.
    scenario_dir : Path, optional
        Directory of the study's scenario files (``<name>_*.toml``); ``None`` for twodof's
        own scenarios (:func:`twodof.locations.shipped_scenarios_dir`).
    """

    name: str
    title: str
    reference: str = ""
    designs: Mapping[str, Callable[..., Mapping[str, float]]] = field(default_factory=dict)
    analyses: Mapping[str, AnalysisKind] = field(default_factory=dict)
    figures: Callable[[], Sequence[tuple[str, Figure]]] | None = None
    claims: Callable[[], Sequence[Claim]] | None = None
    scenario_dir: Path | None = None

    def __post_init__(self) -> None:
        """Refuse a name that cannot prefix scenario names and claim keys."""
        if not isinstance(self.name, str) or not STUDY_NAME.fullmatch(self.name):
            raise StudyError(f"study name {self.name!r} is not lower-case letters and digits "
                             "starting with a letter")

    def owns(self, scenario: str) -> bool:
        """Return whether the scenario named ``scenario`` (a file stem) is this study's."""
        return scenario.startswith(f"{self.name}_")
