"""The layering of the package (docs/development.md), checked on the source: who may import what.

models imports nothing of ours; design may import models (and the pure-numerics step
metrics, which judge a tuned design's simulated response); fmu imports models only (and
the package root for its version); cosim imports fmpy and never fmu (and of models only
the reference shapes the SignalSource FMU shares with the master's sources). An FMU's run-time
files never import python-control, scipy, fmpy, pandas or matplotlib.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from twodof.fmu.builder import runtime_files

PACKAGE = Path(__file__).resolve().parent.parent / "components" / "twodof"

#: What each subpackage may import of ours when it runs (imports for the type checker
#: aside), from the bottom up: the root modules (errors, choices, quantities, locations),
#: the components (models), the FMUs and the master, plotting, results, the design methods,
#: the study interface, the scenario model, claims, SSP, the studies, the application.
ROOT = {"twodof", "twodof.errors", "twodof.choices", "twodof.quantities", "twodof.locations"}
ALLOWED = {
    "models": {"twodof.models"},
    # the wheel's prebuilt FMUs: where they are (twodof.locations imports only the version
    # and the errors)
    "fmu": {*ROOT, "twodof.models", "twodof.fmu"},
    # the kernel's cache path: the version and the user cache directory; the source shapes
    # (twodof.models.signal_source)
    "cosim": {*ROOT, "twodof.cosim", "twodof.models"},
    "plotting": {*ROOT, "twodof.plotting"},
    # a result draws its figures (plotting) and its output directory checks its FMUs' units
    "results": {*ROOT, "twodof.results", "twodof.plotting", "twodof.cosim"},
    # the step metrics judge a tuned design's simulated response; the design cache lives in
    # the user cache (twodof.locations) and is keyed by the version
    "design": {*ROOT, "twodof.models", "twodof.design", "twodof.results.metrics"},
    # the study interface: its discovery and records import nothing heavier than the errors;
    # the catalog merges the studies' designs with twodof's own
    "studies": {*ROOT, "twodof.studies", "twodof.design"},
    "scenario": {*ROOT, "twodof.scenario", "twodof.models", "twodof.fmu", "twodof.cosim",
                 "twodof.plotting", "twodof.results", "twodof.design", "twodof.studies"},
    "claims": {*ROOT, "twodof.claims", "twodof.scenario", "twodof.studies", "twodof.results"},
    "ssp": {*ROOT, "twodof.ssp", "twodof.models", "twodof.fmu", "twodof.cosim",
            "twodof.results", "twodof.scenario"},
}
#: What a study (``twodof/studies/<name>/``) may import: anything but the application, and
#: no other study.
STUDY_ALLOWED = {*ROOT, "twodof.models", "twodof.fmu", "twodof.cosim", "twodof.plotting",
                 "twodof.results", "twodof.design", "twodof.studies", "twodof.scenario",
                 "twodof.claims"}
FORBIDDEN_AT_FMU_RUN_TIME = {"control", "scipy", "fmpy", "pandas", "matplotlib", "slycot"}


def _imports(path: Path) -> set[str]:
    """Absolute names imported by a module (relative imports resolved)."""
    tree = ast.parse(path.read_text())
    package = ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts[:-1])
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                module = ".".join([*base, node.module] if node.module else base)
            else:
                module = node.module or ""
            names.add(module)
    return names


def _ours(name: str) -> str | None:
    if name != "twodof" and not name.startswith("twodof."):
        return None
    parts = name.split(".")
    return ".".join(parts[:2]) if len(parts) > 1 else "twodof"


def _allowed(name: str, allowed: set[str]) -> bool:
    """Whether ``name`` (a module of ours) is ``allowed`` or inside an allowed package."""
    return any(name == a or name.startswith(f"{a}.") for a in allowed)


def _layer_files(layer: str) -> list[Path]:
    files = sorted((PACKAGE / layer).rglob("*.py"))
    if layer == "studies":  # the interface only; the studies themselves: below
        files = [p for p in files if p.parent == PACKAGE / "studies"]
    return files


@pytest.mark.parametrize("layer", sorted(ALLOWED))
def test_layer_imports_only_what_it_may(layer: str) -> None:
    files = _layer_files(layer)
    assert files
    modules = {_module_name(p) for p in PACKAGE.rglob("*.py")}
    for path in files:
        for name in _runtime_imports(path, modules):
            assert _allowed(name, ALLOWED[layer]), f"{path.relative_to(PACKAGE)} imports {name}"


def test_a_study_imports_neither_the_application_nor_another_study() -> None:
    modules = {_module_name(p) for p in PACKAGE.rglob("*.py")}
    for folder in sorted(p for p in (PACKAGE / "studies").iterdir() if p.is_dir()):
        own = f"twodof.studies.{folder.name}"
        others = {f"twodof.studies.{p.name}" for p in (PACKAGE / "studies").iterdir()
                  if p.is_dir() and p != folder}
        for path in folder.rglob("*.py"):
            for name in _runtime_imports(path, modules):
                assert _allowed(name, STUDY_ALLOWED | {own}), f"{path} imports {name}"
                assert not _allowed(name, others), f"{path} imports {name}"


def test_the_root_modules_import_only_each_other() -> None:
    # locations finds a study's scenarios by name: twodof.studies.discovery, which imports
    # only the study record and the errors (its studies load through entry points)
    modules = {_module_name(p) for p in PACKAGE.rglob("*.py")}
    exceptions = {"twodof.locations": {"twodof.studies.discovery"},
                  "twodof.__main__": {"twodof.app.cli"},
                  "twodof.build_backend": {"twodof.fmu", "twodof.cosim"}}
    for path in sorted(PACKAGE.glob("*.py")):
        name = _module_name(path)
        for imported in _runtime_imports(path, modules):
            assert _allowed(imported, ROOT | exceptions.get(name, set())), \
                f"{path.name} imports {imported}"


def test_models_import_only_numpy_and_the_standard_library() -> None:
    for path in sorted((PACKAGE / "models").glob("*.py")):
        for name in _imports(path):
            top = name.split(".")[0]
            # numpy and light standard-library modules (time: the fault injector's sleep;
            # importlib and re: the component registry's lookup and naming rule)
            assert top in {"numpy", "twodof", "__future__", "math", "dataclasses",
                           "collections", "typing", "abc", "time", "importlib", "re"}, \
                f"{path.name} imports {name}"


def test_fmu_run_time_files_need_no_heavy_packages() -> None:
    root = PACKAGE.parent
    for rel in runtime_files():
        for name in _imports(root / rel):
            assert name.split(".")[0] not in FORBIDDEN_AT_FMU_RUN_TIME, f"{rel} imports {name}"


def test_cosim_never_imports_fmu() -> None:
    for path in sorted((PACKAGE / "cosim").glob("*.py")):
        assert not any(n.startswith("twodof.fmu") for n in _imports(path)), path.name


def test_the_checker_sees_relative_imports() -> None:
    # guard against a checker that silently passes: slave_core.py imports models relatively
    names = _imports(PACKAGE / "fmu" / "slave_core.py")
    assert "twodof.models.saturation" in names
    assert "twodof" in names


# -- no import cycle, not even through imports inside functions --------------------------------


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _runtime_imports(path: Path, modules: set[str]) -> set[str]:
    """Modules of ours that ``path`` imports when it runs: at the top and inside functions.

    Imports under ``if TYPE_CHECKING:`` are for the type checker only and never run; an
    import of the package root (``from twodof import __version__``) is left out, since
    every module imports the root before itself and the root imports the API only lazily
    (PEP 562). ``from A import B`` counts as importing ``A.B`` where that is a module.
    """
    tree = ast.parse(path.read_text())
    package = _module_name(path) if path.name == "__init__.py" else \
        _module_name(path).rpartition(".")[0]
    typing_only = {id(n) for node in ast.walk(tree) if isinstance(node, ast.If)
                   and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING"
                   for n in ast.walk(node)}
    found = set()
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join([*base, node.module] if node.module else base)
            else:
                module = node.module or ""
            targets = [f"{module}.{a.name}" if f"{module}.{a.name}" in modules else module
                       for a in node.names]
        else:
            continue
        found.update(t for t in targets if t in modules and t != "twodof")
    return found


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for other in sorted(graph[node]):
            if other not in index:
                visit(other)
                low[node] = min(low[node], low[other])
            elif other in on_stack:
                low[node] = min(low[node], index[other])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def test_no_import_cycle_even_through_imports_inside_functions() -> None:
    files = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    graph = {name: _runtime_imports(path, set(files)) - {name} for name, path in files.items()}
    assert sum(len(edges) for edges in graph.values()) > 100  # the graph was read
    assert _cycles(graph) == []


def test_the_cycle_finder_finds_a_cycle() -> None:
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert _cycles(graph) == [["a", "b", "c"]]
