"""Find the studies, and look up by name what they add: designs, analyses, scenarios, claims.

Studies register in one of two ways, and the built-in ones use the first:

* an **entry point** of the group ``twodof.studies`` (:data:`ENTRY_POINT_GROUP`) whose name
  is the study's and whose object is its :class:`~twodof.studies.plugin.Study`; a package
  declares it in its ``pyproject.toml``::

      [project.entry-points."twodof.studies"]
      mystudy = "mypackage.mystudy:STUDY"

* a **folder** on ``$TWODOF_STUDY_PATH`` (:data:`STUDY_PATH_VARIABLE`, folders separated by
  :data:`os.pathsep`): a folder with an ``__init__.py`` that defines ``STUDY``, imported as
  the package ``twodof_study_<folder name>`` (so its modules import each other relatively).

A study that cannot be loaded, two studies of one name, or two that add one design or
analysis kind are a :class:`~twodof.studies.plugin.StudyError` in one line that names where.
Discovery imports the studies' ``__init__`` modules only; their numerics load when used.
What they add is merged with twodof's own in :mod:`twodof.studies.catalog`.
"""

from __future__ import annotations

import functools
import importlib.util
import os
import sys
from collections.abc import Callable
from importlib import metadata
from pathlib import Path

from twodof.studies.plugin import Study, StudyError

__all__ = ["ENTRY_POINT_GROUP", "STUDY_PATH_VARIABLE", "find_study", "studies", "study_names",
           "study_of"]

#: The entry-point group a study registers in.
ENTRY_POINT_GROUP = "twodof.studies"
#: Folders of studies outside any installed package, separated by ``os.pathsep``.
STUDY_PATH_VARIABLE = "TWODOF_STUDY_PATH"
#: The package of the studies twodof ships.
_BUILT_IN = "twodof.studies"


def _one_line(exc: BaseException) -> str:
    return " ".join(f"{type(exc).__name__}: {exc}".split())


def _from_entry_point(entry: metadata.EntryPoint) -> Study:
    where = f"entry point {ENTRY_POINT_GROUP}:{entry.name} = {entry.value}"
    try:
        study = entry.load()
    except Exception as exc:  # a broken plug-in is named, in one line
        raise StudyError(f"{where}: cannot load it: {_one_line(exc)}") from None
    if not isinstance(study, Study):
        raise StudyError(f"{where}: is a {type(study).__name__}, not a twodof Study")
    if study.name != entry.name:
        raise StudyError(f"{where}: the study is named {study.name!r}, the entry point "
                         f"{entry.name!r}")
    return study


def _from_folder(folder: Path) -> Study:
    where = f"${STUDY_PATH_VARIABLE} folder {folder}"
    init = folder / "__init__.py"
    if not init.is_file():
        raise StudyError(f"{where}: has no __init__.py (a study folder defines STUDY there)")
    module_name = f"twodof_study_{folder.name}"
    spec = importlib.util.spec_from_file_location(module_name, init,
                                                  submodule_search_locations=[str(folder)])
    if spec is None or spec.loader is None:
        raise StudyError(f"{where}: cannot be imported")
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as exc:
        del sys.modules[module_name]
        raise StudyError(f"{where}: cannot load it: {_one_line(exc)}") from None
    study = getattr(module, "STUDY", None)
    if not isinstance(study, Study):
        raise StudyError(f"{where}: its __init__.py defines no STUDY = Study(...)")
    return study


def _folders(study_path: str) -> list[Path]:
    """Return the study folders a ``$TWODOF_STUDY_PATH`` value names, in its order."""
    return [Path(folder) for folder in study_path.split(os.pathsep) if folder]


@functools.lru_cache(maxsize=8)
def _discover(study_path: str) -> dict[str, Study]:
    found: dict[str, tuple[Study, str]] = {}
    candidates: list[tuple[Callable[[], Study], str]] = [
        (functools.partial(_from_entry_point, entry), f"entry point {entry.value}")
        for entry in sorted(metadata.entry_points(group=ENTRY_POINT_GROUP),
                            key=lambda e: e.name)]
    candidates += [(functools.partial(_from_folder, folder), f"folder {folder}")
                   for folder in _folders(study_path)]
    for load, where in candidates:
        study = load()
        if study.name in found:
            raise StudyError(f"two studies are named {study.name!r}: {found[study.name][1]} "
                             f"and {where}")
        found[study.name] = (study, where)
    return {name: study for name, (study, _) in found.items()}


def studies() -> dict[str, Study]:
    """Every registered study by name: entry points first, then ``$TWODOF_STUDY_PATH``.

    Read again when ``$TWODOF_STUDY_PATH`` changes; entry points are those of the
    installed distributions when first asked.
    """
    return dict(_discover(os.environ.get(STUDY_PATH_VARIABLE, "")))


def study_names(*, built_in: bool = True) -> list[str]:
    """Return the names of the registered studies, without loading them (``twodof list``).

    An entry point's name, a study folder's name: what :func:`studies` checks they are.
    ``built_in=False`` leaves out the studies twodof ships.
    """
    entries = metadata.entry_points(group=ENTRY_POINT_GROUP)
    names = sorted(e.name for e in entries
                   if built_in or not e.value.startswith(f"{_BUILT_IN}."))
    return names + [folder.name for folder in _folders(os.environ.get(STUDY_PATH_VARIABLE, ""))]


def find_study(name: str) -> Study:
    """Return the study ``name``; KeyError naming the studies there are."""
    known = studies()
    if name not in known:
        raise KeyError(f"no study {name!r} (studies: {', '.join(known) or 'none'})")
    return known[name]


def study_of(scenario: str) -> Study | None:
    """Return the study whose scenarios ``scenario`` (a file stem) is one of, if any.

    The longest matching name wins, so ``arm`` and ``armx`` may both be studies.
    """
    owners = [s for s in studies().values() if s.owns(scenario)]
    return max(owners, key=lambda s: len(s.name)) if owners else None
