"""Check a scenario without its FMUs: what ``twodof check`` does unless ``--resolve``.

A loaded scenario (:func:`twodof.scenario.loading.load_scenario`, nothing built, fetched or
computed) is checked as a run checks it (:class:`~twodof.cosim.checks.CheckedLoop` and
:func:`twodof.scenario.runner.check_case`), with each FMU described without building or fetching it:

- a built-in FMU by the model description both backends write from its interface table
  (:func:`twodof.fmu.builder.builtin_description`, FMI 2.0 or 3.0 as its ``fmi`` key
  says): its variable names, causalities,
  types, units, ranges and model structure, so that parameters, ports, connections, unit
  conversions, records, limits, metrics and plot units are all checked;
- an FMU given by its path as the file is (reading it builds nothing);
- a pinned third-party FMU from its file where it is already fetched; where it is not,
  its case is reported as not checked against its FMUs (``--resolve`` fetches it).

What needs the FMUs themselves is left to ``twodof check --resolve`` and to a run: the
values a ``design`` computes (the explicit parameters are checked), the binaries for this
platform, whether the compiled tick loop builds (``engine = "compiled"``), and building or
fetching them at all.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from twodof.cosim.checks import CheckedLoop
from twodof.cosim.fmu import FMUDescription
from twodof.cosim.loop_model import FMUReference
from twodof.errors import ConfigError, FMULoadError
from twodof.fmu.builder import builtin_description, fmu_file
from twodof.scenario import thirdparty
from twodof.scenario.loading import Case, Scenario
from twodof.scenario.runner import check_case

__all__ = ["OfflineCheck", "check_offline"]


@dataclass(frozen=True)
class OfflineCheck:
    """One case checked without its FMUs.

    ``checked`` is the checked loop (its ``n_ticks``, ``step``, ``record_columns``), or
    None when an FMU could not be described offline: ``missing`` names those
    (``thirdparty:NAME`` not fetched yet), and only the scenario file was checked.
    """

    case: Case
    checked: CheckedLoop | None
    missing: tuple[str, ...] = ()


def check_offline(scenario: Scenario) -> list[OfflineCheck]:
    """Check the base loop, then each case, without building, fetching or designing.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario, resolved or not.

    Returns
    -------
    list of OfflineCheck
        One per case, in file order.

    Raises
    ------
    ConfigError
        The first problem, in one line naming the file, the case and the key (as
        :func:`twodof.scenario.runner.check_scenario` says it).
    """
    if scenario.base not in scenario.cases:
        _check(scenario, scenario.base)
    return [_check(scenario, case) for case in scenario.cases]


def _check(scenario: Scenario, case: Case) -> OfflineCheck:
    """Check one case (or the base loop) against its FMUs' descriptions."""
    try:
        described, missing = _descriptions(case)
    except ConfigError as exc:
        prefix = "" if case is scenario.base else f"(case {case.name}) "
        raise exc.in_file(str(scenario.path), prefix) from None
    if missing:
        return OfflineCheck(case, None, missing)
    checked = check_case(scenario, case, lambda: CheckedLoop(case.loop, described=described))
    return OfflineCheck(case, checked)


def _descriptions(case: Case) -> tuple[Mapping[str, FMUDescription], tuple[str, ...]]:
    """Describe each component's FMU reference; list the references that cannot be."""
    described: dict[str, FMUDescription] = {}
    missing: list[str] = []
    for comp in case.loop.components:
        if not isinstance(comp.fmu, FMUReference):
            continue  # a file: CheckedLoop reads it
        desc = _described(comp.fmu, f"{comp.key or comp.name}.fmu")
        if desc is None:
            missing.append(f"{comp.name}: {comp.fmu.name}")
        else:
            described[comp.name] = desc
    return described, tuple(missing)


def _described(ref: FMUReference, key: str) -> FMUDescription | None:
    """Describe a reference without building or fetching (None: a third-party one not here)."""
    if not ref.name.startswith(thirdparty.THIRDPARTY_PREFIX):
        return _builtin(ref.name, fmu_file(ref.name, ref.fmu_dir, ref.backend, fmi=ref.fmi),
                        ref.fmi)
    path = thirdparty.fetched_thirdparty(ref.name.removeprefix(thirdparty.THIRDPARTY_PREFIX),
                                         ref.fmu_dir)
    if path is None:
        return None
    try:
        return FMUDescription(path)
    except FMULoadError as exc:
        raise ConfigError(str(exc), key=key, value=ref.name) from None


@functools.lru_cache(maxsize=64)
def _builtin(name: str, path: Path, fmi: int = 2) -> FMUDescription:
    """Describe built-in FMU ``name`` (FMI ``fmi``) as it will be at ``path`` (once)."""
    return FMUDescription.unbuilt(path, builtin_description(name, fmi=fmi))
