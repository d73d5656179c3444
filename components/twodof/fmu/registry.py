"""Which components there are: twodof's own, and those registered from outside the package.

Every component is one :class:`Component`: its name (the FMU's model identifier), its model
file (the model class and its interface table ``INTERFACE``), its C file (the equations of
the native FMU) and, for a built-in one, its hand-written pythonfmu slave script. They come,
in this order, from

* the built-in table :data:`twodof.models.components.COMPONENTS`;
* entry points of the group ``twodof.components`` (:data:`ENTRY_POINT_GROUP`): the name is
  the component's, the value the package whose folder is a component folder::

      [project.entry-points."twodof.components"]
      FirstOrderLag = "mypackage.first_order_lag"

* entries of ``$TWODOF_COMPONENT_PATH`` (:data:`COMPONENT_PATH_VARIABLE`, separated by
  :data:`os.pathsep`), each a component folder or a model file (below);
* model files named to :func:`model_file_component` by the caller (``twodof build
  path/to/model.py``), for this process.

A component folder holds one registration, ``component.toml`` (:data:`REGISTRATION_FILE`)::

    name = "FirstOrderLag"          # the model identifier, the model class's name
    model = "first_order_lag.py"    # default: <snake name>.py
    native = "first_order_lag.c"    # default: <snake name>.c

A **model file** alone is a component too, without a registration: ``lag.py`` holding the
model class and ``INTERFACE = Interface(name="FirstOrderLag", ...)`` (the name written as a
string), and optionally its C file beside it, ``lag.c`` (same stem; without one the component
has only its pythonfmu FMU). Its name is read from the file's text, not by running it.

Discovery reads the registrations and checks that their files are there; it imports no
code of theirs (:mod:`twodof.fmu.component_model` imports a model file when its interface is
first needed). A registration that cannot be used is a :class:`ComponentError`: one line
naming the folder or file and what to do.
"""

from __future__ import annotations

import ast
import functools
import importlib.util
import os
import tomllib
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from twodof.errors import ConfigError, did_you_mean
from twodof.models.components import COMPONENTS, native_source, slave_script, snake_name

__all__ = ["COMPONENT_PATH_VARIABLE", "ENTRY_POINT_GROUP", "REGISTRATION_FILE", "SHARED_C_FILES",
           "Component", "ComponentError", "component", "component_names", "components",
           "model_file_component", "registered_components"]

#: Folders of components outside any installed package, separated by ``os.pathsep``.
COMPONENT_PATH_VARIABLE = "TWODOF_COMPONENT_PATH"
#: The entry-point group an installed package registers its components in.
ENTRY_POINT_GROUP = "twodof.components"
#: The registration file of a component folder.
REGISTRATION_FILE = "component.toml"
#: File names of the shared C layer of every native FMU: a component's C file must differ.
SHARED_C_FILES = frozenset({"numerics.c", "filters.c", "twodof_instance.c", "twodof_format.c",
                            "twodof_model.c", "twodof_fmi2.c", "twodof_fmi3.c"})

_PACKAGE_DIR = Path(__file__).resolve().parent.parent
_KEYS = ("name", "model", "native")


class ComponentError(ConfigError):
    """A component that cannot be registered or used: one line naming where and the fix.

    A :class:`~twodof.errors.ConfigError` (bad input: ``twodof`` exits with status 2) whose
    reason names the folder or file itself.
    """


@dataclass(frozen=True)
class Component:
    """One component, built in or registered.

    Attributes
    ----------
    name : str
        Model identifier of its FMUs; the name of its model class and of ``INTERFACE``.
    model : Path
        The Python file of the model class and its interface table.
    native : Path or None
        The C file of its equations (the native FMU's ``<component>.c``); None for a model
        file without one (it has only its pythonfmu FMU).
    slave : Path or None
        Its hand-written pythonfmu slave script; None for a registered component, whose
        FMU runs the generic wrapper :class:`twodof.fmu.model_slave.ModelSlave`.
    origin : str
        Where it was registered, for messages: ``built in``, a folder or an entry point.
    """

    name: str
    model: Path
    native: Path | None
    slave: Path | None
    origin: str

    @property
    def builtin(self) -> bool:
        """Whether twodof ships it (its slave script is hand-written)."""
        return self.slave is not None

    def stamp(self) -> tuple[tuple[str, int, int], ...]:
        """Identify the current version of its files: ``(path, mtime [ns], size)`` each.

        Caches of what is computed from a registered component's files are keyed by it, so
        an edited file is read again; a built-in component's files do not change in a run.
        """
        if self.builtin:
            return ()
        stamps = []
        for path in (self.model, self.native or self.model):
            try:
                stat = path.stat()
            except OSError:
                stamps.append((str(path), -1, -1))
            else:
                stamps.append((str(path), stat.st_mtime_ns, stat.st_size))
        return tuple(stamps)


def _builtin(name: str) -> Component:
    return Component(name, _PACKAGE_DIR / "models" / f"{COMPONENTS[name]}.py",
                     _PACKAGE_DIR / "native" / native_source(name),
                     _PACKAGE_DIR / "fmu" / "slaves" / slave_script(name), "built in")


def _read_registration(folder: Path, where: str) -> dict[str, object]:
    """Read ``component.toml`` of ``folder`` (``where`` names the folder in messages)."""
    if not folder.is_dir():
        raise ComponentError(f"{where}: no such folder (create it, or take it off "
                             f"${COMPONENT_PATH_VARIABLE})")
    path = folder / REGISTRATION_FILE
    try:
        with path.open("rb") as stream:
            data = tomllib.load(stream)
    except FileNotFoundError:
        raise ComponentError(f"{where}: has no {REGISTRATION_FILE} (write one there: "
                             f'name = "MyPlant", the component\'s model identifier)') from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ComponentError(f"{path}: cannot be read as TOML: {exc}") from None
    unknown = [key for key in data if key not in _KEYS]
    if unknown:
        hint = did_you_mean(unknown[0], _KEYS)
        raise ComponentError(f"{path}: unknown key {unknown[0]!r} (keys: "
                             f"{', '.join(_KEYS)}){hint}")
    return data


def _file(data: dict[str, object], key: str, default: str, suffix: str, folder: Path,
          registration: Path) -> Path:
    """Return the file ``key`` of a registration names, checked to exist in its folder."""
    value = data.get(key, default)
    what = "the model class and INTERFACE" if key == "model" else "the model equations in C"
    if not isinstance(value, str) or Path(value).name != value or not value.endswith(suffix):
        raise ComponentError(f"{registration}: {key} = {value!r} must be the name of a "
                             f"{suffix} file in {folder} ({what})")
    if key == "native" and value in SHARED_C_FILES:
        raise ComponentError(f"{registration}: native = {value!r} is the name of a file of "
                             f"twodof's shared C layer: rename the C file")
    path = folder / value
    if not path.is_file():
        raise ComponentError(f"{registration}: {key} = {value!r}: no such file in {folder} "
                             f"(write {what} there, or name the file that holds it)")
    return path


def _from_folder(folder: Path, where: str) -> Component:
    """Read and check the component folder ``folder``."""
    data = _read_registration(folder, where)
    registration = folder / REGISTRATION_FILE
    name = data.get("name")
    if not isinstance(name, str) or not name.isidentifier() or not name.isascii():
        raise ComponentError(f"{registration}: name = {name!r} must be the component's model "
                             f'identifier, an ASCII identifier such as "FirstOrderLag"')
    if name in COMPONENTS:
        raise ComponentError(f"{registration}: name = {name!r} is a built-in component of "
                             f"twodof: give yours another name")
    snake = snake_name(name)
    model = _file(data, "model", f"{snake}.py", ".py", folder, registration)
    native = _file(data, "native", f"{snake}.c", ".c", folder, registration)
    return Component(name, model, native, None, where)


def _from_entry_point(name: str, value: str) -> Component:
    where = f"entry point {ENTRY_POINT_GROUP}:{name} = {value}"
    try:
        spec = importlib.util.find_spec(value)
    except (ImportError, ValueError) as exc:
        raise ComponentError(f"{where}: cannot find the package: {exc}") from None
    locations = None if spec is None else spec.submodule_search_locations
    if not locations:
        raise ComponentError(f"{where}: names no package (the value is the package whose "
                             f"folder holds {REGISTRATION_FILE})")
    found = _from_folder(Path(next(iter(locations))), where)
    if found.name != name:
        raise ComponentError(f"{where}: its {REGISTRATION_FILE} names {found.name!r}: make "
                             f"the entry point's name the component's")
    return found


@functools.cache
def _entry_points() -> tuple[tuple[str, str], ...]:
    """Return the group's entry points as ``(name, package)``, read once (the installed ones)."""
    return tuple(sorted((e.name, e.module) for e in metadata.entry_points(
        group=ENTRY_POINT_GROUP)))


def _folders(path_value: str) -> list[Path]:
    return [Path(folder) for folder in path_value.split(os.pathsep) if folder]


def _interface_name(model: Path, where: str) -> str:
    """Read the component's name from ``INTERFACE = Interface(name="...")`` in ``model``'s text."""
    try:
        tree = ast.parse(model.read_bytes(), filename=str(model))
    except (OSError, SyntaxError, ValueError) as exc:
        raise ComponentError(f"{where}: cannot be read as Python: {exc}") from None
    for node in tree.body:
        call: ast.expr | None
        if isinstance(node, ast.Assign):
            targets, call = node.targets, node.value
        elif isinstance(node, ast.AnnAssign):
            targets, call = [node.target], node.value
        else:
            continue
        if not any(isinstance(t, ast.Name) and t.id == "INTERFACE" for t in targets):
            continue
        if isinstance(call, ast.Call):
            given = [k.value for k in call.keywords if k.arg == "name"] + call.args[:1]
            if given and isinstance(given[0], ast.Constant) and isinstance(given[0].value, str):
                return given[0].value
        raise ComponentError(f"{where}: INTERFACE must be written Interface(name=\"MyPlant\", "
                             f"...) with the name as a string, so it can be read without "
                             f"running the file")
    raise ComponentError(f"{where}: defines no INTERFACE (a model file holds the model class "
                         f"and its interface table INTERFACE = Interface(name=...))")


def model_file_component(model: Path | str, native: Path | str | None = None) -> Component:
    """Register a model file for this process and return its component.

    From then on :func:`component` and :func:`components` know it by name, as a component
    registered on ``$TWODOF_COMPONENT_PATH`` (``twodof build path/to/model.py`` calls this).

    Parameters
    ----------
    model : Path or str
        A Python file with the model class and ``INTERFACE`` (see the module notes).
    native : Path or str, optional
        Its C file; default the ``.c`` file of the same stem beside it, if there is one.

    Returns
    -------
    Component
        Named as ``INTERFACE`` says; ``native`` None when there is no C file.

    Raises
    ------
    ComponentError
        No such file, no readable ``INTERFACE`` name, a built-in name, a C file of the shared
        layer's name (one line naming the file).
    """
    found = _read_model_file(Path(model).absolute(), native, f"model file {Path(model).absolute()}")
    _named_files[found.name] = found
    return found


def _read_model_file(model: Path, native: Path | str | None, where: str) -> Component:
    """Check a model file (and its C file) and return its component, registering nothing."""
    if model.suffix != ".py" or not model.is_file():
        raise ComponentError(f"{where}: no such Python file (a model file is a .py file "
                             f"holding the model class and INTERFACE)")
    name = _interface_name(model, where)
    if not name.isidentifier() or not name.isascii():
        raise ComponentError(f"{where}: INTERFACE's name {name!r} must be an ASCII identifier "
                             f'such as "FirstOrderLag" (the FMU\'s model identifier)')
    if name in COMPONENTS:
        raise ComponentError(f"{where}: {name!r} is a built-in component of twodof: give "
                             f"yours another name")
    if native is None:
        beside = model.with_suffix(".c")
        c_file = beside if beside.is_file() else None
    else:
        c_file = Path(native).absolute()
        if c_file.suffix != ".c" or not c_file.is_file():
            raise ComponentError(f"C file {c_file}: no such .c file (the model equations in C)")
    if c_file is not None and c_file.name in SHARED_C_FILES:
        raise ComponentError(f"C file {c_file}: {c_file.name!r} is the name of a file of "
                             f"twodof's shared C layer: rename the C file")
    return Component(name, model, c_file, None, where)


#: Model files named to :func:`model_file_component` in this process, by component name.
_named_files: dict[str, Component] = {}


def _from_path_entry(entry: Path) -> Component:
    """Read one ``$TWODOF_COMPONENT_PATH`` entry: a component folder, or a model file."""
    if entry.suffix == ".py":
        return _read_model_file(entry.absolute(), None,
                                f"${COMPONENT_PATH_VARIABLE} model file {entry}")
    return _from_folder(entry, f"${COMPONENT_PATH_VARIABLE} folder {entry}")


@functools.lru_cache(maxsize=16)
def _discover(entries: tuple[tuple[str, str], ...], path_value: str,
              stamps: tuple[int, ...]) -> dict[str, Component]:
    """Find the registered components (``stamps``: the registrations' versions, a cache key)."""
    found: dict[str, Component] = {}
    candidates = [functools.partial(_from_entry_point, name, value) for name, value in entries]
    candidates += [functools.partial(_from_path_entry, entry) for entry in _folders(path_value)]
    for load in candidates:
        new = load()
        if new.name in found:
            raise ComponentError(f"two components are named {new.name!r}: "
                                 f"{found[new.name].origin} and {new.origin} (rename one, "
                                 f"or register it once)")
        found[new.name] = new
    return found


def _stamp(entry: Path) -> int:
    try:
        return (entry if entry.suffix == ".py" else entry / REGISTRATION_FILE).stat().st_mtime_ns
    except OSError:
        return -1


def registered_components() -> dict[str, Component]:
    """Every component registered from outside twodof, by name, in discovery order.

    Entry points first (by name), then the folders of ``$TWODOF_COMPONENT_PATH`` in order.
    Read again when the variable or a registration file changes; entry points are those
    installed when first asked.

    Raises
    ------
    ComponentError
        A registration that cannot be used, or two components of one name (one line).
    """
    path_value = os.environ.get(COMPONENT_PATH_VARIABLE, "")
    stamps = tuple(_stamp(entry) for entry in _folders(path_value))
    found = dict(_discover(_entry_points(), path_value, stamps))
    for name, named in _named_files.items():
        if name in found and found[name].model != named.model:
            raise ComponentError(f"two components are named {name!r}: {found[name].origin} "
                                 f"and {named.origin} (rename one)")
        found[name] = named
    return found


def components() -> dict[str, Component]:
    """Every component by name: the built-in ones (catalog order), then the registered ones.

    Raises
    ------
    ComponentError
        A registration that cannot be used (:func:`registered_components`).
    """
    return {**{name: _builtin(name) for name in COMPONENTS}, **registered_components()}


def component_names() -> list[str]:
    """Return the names of every component, built-in ones first (what ``twodof build`` builds)."""
    return list(components())


def component(name: str) -> Component:
    """Return the component ``name``, built in or registered.

    Raises
    ------
    KeyError
        No component has that name (the message lists them, with the closest name).
    ComponentError
        A registration that cannot be used.
    """
    if name in COMPONENTS:  # no registration is read for a built-in one
        return _builtin(name)
    found = registered_components()
    if name not in found:
        known = [*COMPONENTS, *found]
        raise KeyError(f"no component {name!r} (components: {', '.join(known)})"
                       f"{did_you_mean(name, known)}")
    return found[name]
