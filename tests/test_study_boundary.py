"""The engine knows no study by name: the plug-in boundary of twodof.studies, checked.

A study (``twodof/studies/<name>/``, or a folder of a user's) adds designs, analysis
kinds, figures, claims and scenarios through :class:`twodof.studies.plugin.Study`; the
engine — every module outside the study folders, the components (``models``, the FMU
slaves) aside — finds them through :mod:`twodof.studies.discovery` only. These tests read
the source: a generic module that names a study (its name as a word or a prefix, one of its
scenarios, designs or analysis kinds, its package, or the seed numbers the papers had
before they were studies) fails, and so does one that imports a study's package.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from twodof.models.components import COMPONENTS, snake_name
from twodof.studies.discovery import studies

PACKAGE = Path(__file__).resolve().parent.parent / "components" / "twodof"
STUDIES = PACKAGE / "studies"
#: The components (plants and controllers) are no study's: they are the engine's parts, and
#: a study only uses them (their model files may describe their plants as they like).
COMPONENT_FOLDERS = (PACKAGE / "models", PACKAGE / "fmu" / "slaves")


def _engine_files() -> list[Path]:
    study_folders = [p for p in STUDIES.iterdir() if p.is_dir()]
    return sorted(p for p in PACKAGE.rglob("*.py")
                  if not any(p.is_relative_to(f) for f in (*study_folders, *COMPONENT_FOLDERS)))


def _forbidden() -> re.Pattern[str]:
    """Match what names a study in code: its name as a string or package, names it prefixes.

    That is ``"belt"``, ``studies.belt``, ``belt_fig12``, ``belt_2dof``, ``belt_loop``
    (whatever a study adds is named ``<study>_*`` or listed in its ``Study``), and the
    papers' seed numbers (``seed 002``, ``seed002``, ``"002"``). Prose about a plant
    ("the QUBE-Servo 2", "a belt-driven servo") names a component, not a study; so do the
    components' file names (``qube_servo2.c``).
    """
    names, added = set(), set()
    for study in studies().values():
        names.add(study.name)
        added |= {*study.designs, *study.analyses}
    components = "|".join(map(snake_name, COMPONENTS))
    studies_ = "|".join(sorted(names))
    added_ = "|".join(sorted(added))
    return re.compile(
        rf"[\"'](?:{studies_})[\"']|\bstudies\.(?:{studies_})\b"
        rf"|\b(?!(?:{components})(?![a-z0-9]))(?:{studies_})_[a-z0-9_]+\b"
        rf"|\b(?:{added_})\b|\bseed[ -]?\d{{3}}\b|[\"']\d{{3}}[\"']", re.IGNORECASE)


def test_the_engine_has_files_and_the_studies_are_found() -> None:
    assert len(_engine_files()) > 50
    assert {"arm", "belt", "qube"} <= set(studies())


def _is_example(line: str) -> bool:
    """Tell a doctest line (``>>> twodof.run("qube_pd_step")``).

    An example runs a shipped scenario; it is documentation, and no code of the engine
    branches on it.
    """
    return line.lstrip().startswith((">>> ", "... "))


def test_no_engine_module_names_a_study() -> None:
    pattern = _forbidden()
    found = [f"{path.relative_to(PACKAGE)}:{number}: {match.group(0)!r}"
             for path in _engine_files()
             for number, line in enumerate(path.read_text().splitlines(), 1)
             if not _is_example(line)
             for match in pattern.finditer(line)]
    assert found == [], "\n".join(found)


def test_the_name_check_sees_a_study_name() -> None:
    # guard against a check that silently passes: the study's own modules name it
    pattern = _forbidden()
    assert pattern.search((STUDIES / "qube" / "__init__.py").read_text())
    assert pattern.search("run belt_fig12 for seed 000")
    assert pattern.search('claims_of("qube")') and pattern.search("twodof.studies.arm.claims")
    assert not pattern.search("the QUBE-Servo 2, a belt-driven servo, an arm; qube_servo2.c")


def _imported(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
    return names


def test_no_engine_module_imports_a_study() -> None:
    built_in = {p.name for p in STUDIES.iterdir() if (p / "__init__.py").is_file()}
    for path in _engine_files():
        for name in _imported(path):
            parts = name.split(".")
            assert not (parts[:2] == ["twodof", "studies"] and len(parts) > 2
                        and parts[2] in built_in), f"{path.relative_to(PACKAGE)} imports {name}"


@pytest.mark.parametrize("study", ["arm", "belt", "qube"])
def test_a_study_imports_no_other_study(study: str) -> None:
    others = {"arm", "belt", "qube"} - {study}
    for path in (STUDIES / study).rglob("*.py"):
        for name in _imported(path):
            parts = name.split(".")
            assert not (parts[:2] == ["twodof", "studies"] and len(parts) > 2
                        and parts[2] in others), f"{path.relative_to(PACKAGE)} imports {name}"
