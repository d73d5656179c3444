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

ALLOWED = {
    "models": {"twodof.models"},
    # the design cache: where it lives (twodof.locations) and the version it is keyed by
    "design": {"twodof", "twodof.models", "twodof.design", "twodof.metrics", "twodof.locations",
               "twodof.choices"},
    # the wheel's prebuilt FMUs: where they are (twodof.locations imports only the version
    # and the errors)
    "fmu": {"twodof", "twodof.models", "twodof.fmu", "twodof.locations", "twodof.errors",
            "twodof.choices"},
    # the kernel's cache path: the version and the user cache directory (twodof.locations
    # imports nothing but the version); the source shapes (twodof.models.signal_source)
    "cosim": {"twodof.cosim", "twodof.errors", "twodof", "twodof.locations",
              "twodof.models", "twodof.choices"},
}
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


@pytest.mark.parametrize("layer", sorted(ALLOWED))
def test_layer_imports_only_what_it_may(layer: str) -> None:
    files = sorted((PACKAGE / layer).rglob("*.py"))
    if layer == "design" and not files:
        pytest.skip("design/ has no modules yet")
    assert files
    for path in files:
        for name in _imports(path):
            ours = _ours(name)
            if ours is not None:
                assert ours in ALLOWED[layer], f"{path.relative_to(PACKAGE)} imports {name}"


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
    # guard against a checker that silently passes: slave.py imports models relatively
    names = _imports(PACKAGE / "fmu" / "slave.py")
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
