"""API pages: one per module of the package, found by walking it with :mod:`pkgutil`.

Nothing lists the modules by hand: a module added or renamed is found at the next build.
Each page is an ``automodule`` directive (autodoc renders the numpydoc docstrings of the
members the module defines); the index is an ``autosummary`` table of every module with
the first line of its docstring.

Left out are private modules (a dotted part starting with ``_``, which includes
``__main__``) and the modules named in the configuration value ``api_left_out`` (module →
reason, shown on the index). A module that cannot be imported is a build warning, which
``-W`` makes an error: fix it, or leave it out with the reason.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from docgen_docstrings import escape_magnitudes
from docgen_rst import heading, list_table, literal, text

__all__ = ["ApiPlan", "api_pages", "plan_modules"]


@dataclass(frozen=True)
class ApiPlan:
    """Which modules of a package get an API page.

    Attributes
    ----------
    documented : tuple of str
        Module names with a page, in walking order (the package first).
    left_out : dict of str to str
        Module → why it has no page (private, or named in the configuration).
    problems : tuple of str
        One line per module that could not be imported.
    stale : tuple of str
        Modules to leave out that the package does not have (any more).
    """

    documented: tuple[str, ...]
    left_out: dict[str, str]
    problems: tuple[str, ...]
    stale: tuple[str, ...] = ()


def _private(name: str) -> bool:
    return any(part.startswith("_") for part in name.split("."))


def plan_modules(package: str, left_out: Mapping[str, str]) -> ApiPlan:
    """Walk ``package`` and decide, for each module, whether it gets a page.

    Parameters
    ----------
    package : str
        The import name of the package (``twodof``).
    left_out : mapping of str to str
        Modules to leave out, with the reason.

    Returns
    -------
    ApiPlan
        The modules, with the problems found (import errors, stale entries).
    """
    problems: list[str] = []

    def failed(name: str) -> None:
        problems.append(f"cannot import {name} while walking {package}")

    root = importlib.import_module(package)
    names = [package] + [info.name for info in
                         pkgutil.walk_packages(root.__path__, f"{package}.", onerror=failed)]
    documented = []
    skipped: dict[str, str] = {}
    for name in names:
        if name in left_out:
            skipped[name] = left_out[name]
            continue
        if _private(name):
            skipped[name] = "private (its name starts with an underscore)"
            continue
        try:
            importlib.import_module(name)
        except Exception as exc:  # any import failure is reported, not raised
            problems.append(f"cannot import {name}: {type(exc).__name__}: {exc} (fix it, or "
                            f"name it in api_left_out in conf.py with the reason)")
            continue
        documented.append(name)
    stale = tuple(sorted(set(left_out) - set(names)))
    return ApiPlan(tuple(documented), skipped, tuple(problems), stale)


def _module_page(name: str) -> str:
    return (heading(name, 0)
            + f".. automodule:: {name}\n"
              "   :members:\n"
              "   :show-inheritance:\n"
              "   :ignore-module-all:\n"
              "   :member-order: bysource\n")


def _summary(name: str) -> str:
    """Return the first paragraph of a module's docstring, on one line (reST)."""
    doc = inspect.cleandoc(importlib.import_module(name).__doc__ or "")
    first = doc.split("\n\n")[0].splitlines()
    return " ".join(line.strip() for line in escape_magnitudes(first))


def _index_page(package: str, plan: ApiPlan) -> str:
    page = heading("API reference", 0)
    page += (f"Every module of the ``{package}`` package, found by walking it when the "
             "documentation is built; each page renders the numpydoc docstrings of what the "
             "module defines (names it imports from elsewhere are documented where they are "
             "defined).\n\n")
    rows = [(f":doc:`{name}`", _summary(name)) for name in plan.documented]
    page += list_table(("module", "summary"), rows, "api-modules", widths=(30, 70))
    if plan.left_out:
        page += heading("Modules without a page", 1)
        for name, reason in plan.left_out.items():
            page += f"* {literal(name)}: {text(reason)}\n"
        page += "\n"
    page += ".. toctree::\n   :hidden:\n\n" + "".join(f"   {name}\n" for name in plan.documented)
    return page


def api_pages(package: str, left_out: Mapping[str, str], warn: Callable[[str], None],
              note: Callable[[str], None]) -> dict[str, str]:
    """Return the API pages of ``package``: file name → reST (``index.rst`` among them).

    Parameters
    ----------
    package : str
        The import name of the package.
    left_out : mapping of str to str
        Modules to leave out, with the reason.
    warn : callable
        Called with one line per problem (a Sphinx warning: ``-W`` fails the build).
    note : callable
        Called with one line per stale ``left_out`` entry (information only: a module
        renamed or removed elsewhere does not fail the build).
    """
    plan = plan_modules(package, left_out)
    for problem in plan.problems:
        warn(problem)
    for name in plan.stale:
        note(f"api_left_out names {name}, which is not a module of {package}: drop the line")
    pages = {f"{name}.rst": _module_page(name) for name in plan.documented}
    pages["index.rst"] = _index_page(package, plan)
    return pages
