"""The model file of a registered component: imported, checked against the convention, bundled.

A registered component's model file (:mod:`twodof.fmu.registry`) is plain model code that
knows nothing of FMI. It defines

* ``INTERFACE``, the component's interface table (:class:`twodof.models.interface.Interface`)
  named as the component;
* the model class, named as the component too, which follows the calling convention of every
  twodof model (:mod:`twodof.models.components`) and has four more things the generic FMU
  wrapper (:class:`twodof.fmu.model_slave.ModelSlave`) calls:

  ``from_parameters(p)``
      a class method that builds the model from the parameter values ``p`` (name → value,
      each checked against its declared range; Integer ones as int);
  ``step(<inputs in table order>, h)``
      advances it over ``[t, t + h)`` with the inputs held (actuating ones already clipped);
  one attribute per output, local and calculated parameter of the table
      the exact (unquantized) values, read after ``from_parameters`` and after each step;
  ``get_state()`` / ``set_state(state)``
      the model's own state as a list of floats, and its restoration.

It imports nothing but the standard library, numpy and ``from twodof.models... import ...``:
an FMU carries those (its copy of ``twodof.models`` under another package name, to which
:func:`bundled_source` points the imports).
"""

from __future__ import annotations

import ast
import functools
import importlib.util
import re
import sys
from pathlib import Path
from types import ModuleType

from twodof.models.components import interface as builtin_interface
from twodof.models.components import snake_name
from twodof.models.interface import Interface

from .registry import REGISTRATION_FILE, Component, ComponentError, component
from .unit_definitions import unit_definition

__all__ = ["MODEL_METHODS", "bundled_source", "component_interface", "interface",
           "model_class", "model_module"]

#: What the generic wrapper calls on a registered component's model class.
MODEL_METHODS = ("from_parameters", "step", "get_state", "set_state")

#: Top-level modules a model file may import besides the standard library and twodof.models.
_ALLOWED = frozenset({"numpy", "__future__"})

_FROM_TWODOF = re.compile(r"from\s+twodof\b")


def _twodof_imports(path: Path, text: str) -> list[ast.ImportFrom]:
    """Check what the model file imports; return its ``from twodof.models...`` statements."""
    try:
        tree = ast.parse(text, str(path))
    except SyntaxError as exc:
        raise ComponentError(f"{path}: line {exc.lineno}: {exc.msg}") from None
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            modules = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                raise ComponentError(f"{path}: line {node.lineno}: a relative import; a model "
                                     f"file imports from twodof.models, numpy or the "
                                     f"standard library")
            modules = [node.module or ""]
        else:
            continue
        for module in modules:
            top = module.split(".")[0]
            if top == "twodof":
                if not (isinstance(node, ast.ImportFrom)
                        and (module == "twodof.models" or module.startswith("twodof.models."))):
                    raise ComponentError(
                        f"{path}: line {node.lineno}: imports {module}; a model file imports "
                        f"of twodof only twodof.models, as from twodof.models.X import Y "
                        f"(what an FMU carries)")
                found.append(node)
            elif top not in _ALLOWED and top not in sys.stdlib_module_names:
                raise ComponentError(f"{path}: line {node.lineno}: imports {module}; an FMU "
                                     f"runs with Python and numpy only: use numpy, the "
                                     f"standard library or twodof.models")
    return found


def _check(module: ModuleType, item: Component) -> None:
    """Check the module against the convention of the module notes (one-line errors)."""
    where = str(item.model)
    table = getattr(module, "INTERFACE", None)
    if not isinstance(table, Interface):
        raise ComponentError(f"{where}: defines no INTERFACE = Interface(...) (the "
                             f"component's interface table, twodof.models.interface)")
    if table.name != item.name:
        raise ComponentError(f"{where}: INTERFACE is named {table.name!r}, its "
                             f"{REGISTRATION_FILE} {item.name!r}: give both the one model "
                             f"identifier")
    try:
        variables = table.variables()
    except ValueError as exc:
        raise ComponentError(f"{where}: INTERFACE: {exc}") from None
    for var in variables:
        if var.spec.unit:
            try:
                unit_definition(var.spec.unit)
            except ValueError as exc:
                raise ComponentError(f"{where}: INTERFACE: {var.name}: {exc}") from None
    read = [o.name for o in table.outputs] + [loc.name for loc in table.local_variables]
    read += [d.attribute or d.name for d in table.derived]
    for name in read:
        if not name.isidentifier():
            raise ComponentError(f"{where}: INTERFACE: {name!r} is no attribute name; the "
                                 f"FMU reads outputs, locals and calculated parameters as "
                                 f"attributes of the model")
    cls = getattr(module, item.name, None)
    if not isinstance(cls, type):
        raise ComponentError(f"{where}: defines no class {item.name} (the model class is "
                             f"named as the component)")
    missing = [m for m in MODEL_METHODS if not callable(getattr(cls, m, None))]
    if missing:
        raise ComponentError(f"{where}: class {item.name} has no {', '.join(missing)} (the "
                             f"FMU calls {', '.join(MODEL_METHODS)}: docs, how to add a "
                             f"component)")


@functools.lru_cache(maxsize=32)
def _load(item: Component, stamp: tuple[tuple[str, int, int], ...]) -> ModuleType:
    """Import the model file of ``item`` (``stamp``: its version, a cache key)."""
    try:
        text = item.model.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ComponentError(f"{item.model}: cannot be read: {exc}") from None
    _twodof_imports(item.model, text)
    module_name = f"twodof_component_{snake_name(item.name)}"
    spec = importlib.util.spec_from_file_location(module_name, item.model)
    if spec is None or spec.loader is None:
        raise ComponentError(f"{item.model}: cannot be imported")
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module  # dataclasses look their module up while it runs
    try:
        spec.loader.exec_module(module)
    except Exception as exc:  # the user's code: its failure is named, in one line
        del sys.modules[module_name]
        text = " ".join(f"{type(exc).__name__}: {exc}".split())
        raise ComponentError(f"{item.model}: cannot import it: {text}") from None
    _check(module, item)
    return module


def model_module(item: Component) -> ModuleType:
    """Return the imported, checked model file of the registered component ``item``.

    Raises
    ------
    ComponentError
        The file imports what an FMU does not carry, fails to import, or breaks the
        convention of the module notes (one line naming the file).
    """
    if item.builtin:
        raise ValueError(f"{item.name} is built in: its model is twodof.models'")
    return _load(item, item.stamp())


def model_class(item: Component) -> type:
    """Return the model class of the registered component ``item`` (checked)."""
    return getattr(model_module(item), item.name)


def interface(item: Component) -> Interface:
    """Return the interface table of ``item``, built in or registered (checked)."""
    if item.builtin:
        return builtin_interface(item.name)
    return model_module(item).INTERFACE


def component_interface(name: str) -> Interface:
    """Return the interface table of the component ``name``, built in or registered.

    Raises
    ------
    KeyError
        No component has that name.
    ComponentError
        Its registration or model file cannot be used.
    """
    return interface(component(name))


def bundled_source(item: Component, package: str) -> str:
    """Return the model file as an FMU carries it: its twodof imports from ``package``.

    Parameters
    ----------
    item : Component
        A registered component.
    package : str
        The name of the FMU's copy of the twodof run time (``twodof_rt_<hash>``).

    Returns
    -------
    str
        The file's text, each ``from twodof.models...`` import reading ``from <package>.models...``.
    """
    model_module(item)  # checked first
    text = item.model.read_text(encoding="utf-8")
    lines = text.splitlines(keepends=True)
    nodes = sorted(_twodof_imports(item.model, text), key=lambda n: (n.lineno, n.col_offset))
    for node in reversed(nodes):  # from the end: a rewrite moves what follows on its line
        line = lines[node.lineno - 1]
        match = _FROM_TWODOF.match(line, node.col_offset)
        if match is None:
            raise ComponentError(f"{item.model}: line {node.lineno}: write the import as "
                                 f"from twodof.models.X import Y on one line")
        lines[node.lineno - 1] = f"{line[:match.start()]}from {package}{line[match.end():]}"
    return "".join(lines)
