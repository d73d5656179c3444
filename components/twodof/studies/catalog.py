"""What the studies add, merged with twodof's own: the designs and analysis kinds by name.

A name is defined once: a study that adds a design twodof or another study adds too is a
:class:`~twodof.studies.plugin.StudyError` naming both.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from twodof.studies.discovery import studies
from twodof.studies.plugin import AnalysisKind, Study, StudyError

__all__ = ["analysis_kinds", "apply_design", "design_functions", "design_names"]


def _merged(kind: str, pick: Callable[[Study], Mapping[str, Any]],
            base: Mapping[str, Any]) -> dict[str, Any]:
    merged = dict(base)
    owner = dict.fromkeys(base, "twodof")
    for study in studies().values():
        for name, value in pick(study).items():
            if name in merged:
                raise StudyError(f"study {study.name!r} adds the {kind} {name!r}, which "
                                 f"{owner[name]} adds too")
            merged[name], owner[name] = value, f"study {study.name!r}"
    return merged


def design_functions() -> dict[str, Callable[..., Mapping[str, float]]]:
    """Return the designs a scenario may name, by name.

    twodof's own (:mod:`twodof.design.named_designs`) and every study's.
    """
    from twodof.design.named_designs import DESIGNS

    return _merged("design", lambda s: s.designs, DESIGNS)


def design_names() -> tuple[str, ...]:
    """Return the names a scenario's ``design = { name = ... }`` may give."""
    return tuple(design_functions())


def apply_design(name: str, options: Mapping[str, Any]) -> dict[str, float]:
    """Compute the named design (:func:`twodof.design.named_designs.compute_design`, cached).

    Raises
    ------
    KeyError
        No design of that name.
    TypeError, ValueError
        Options the design refuses.
    """
    from twodof.design.named_designs import compute_design

    functions = design_functions()
    if name not in functions:
        raise KeyError(name)
    return compute_design(name, functions[name], options)


def analysis_kinds() -> dict[str, AnalysisKind]:
    """Return every ``[analysis] kind`` a study adds, by name."""
    return _merged("analysis kind", lambda s: s.analyses, {})
