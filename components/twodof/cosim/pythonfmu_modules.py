"""Two pythonfmu FMUs whose scripts share a module name each run their own code.

pythonfmu FMUs share one interpreter: pythonfmu 0.7's binary (``PySlaveInstance.cpp``)
inserts the FMU's ``resources`` directory at ``sys.path[0]``, reads the module name from
``resources/slavemodule.txt``, calls ``PyImport_ImportModule(name)`` — which returns the
module already in ``sys.modules`` under that name, whichever FMU it came from — and takes
the slave class from that module. Two FMUs whose scripts share a module name would both run
the first one's code. Around the instantiation of a pythonfmu slave,
:func:`python_slave_imports` therefore takes out of ``sys.modules`` every module that the
FMU's resources provide by name but another FMU's resources loaded with other code (the
same FMU extracted again keeps using its modules), so that the import loads this FMU's own
files; a host module of the slave's name is set aside for the import and put back. Modules
taken out are kept alive for the life of the process, as ``sys.modules`` kept them:
instances of the other FMU hold their classes, and pythonfmu 0.7 drops one reference too
many to the module's namespace per instantiation (``Py_DECREF`` of the borrowed
``PyModule_GetDict``), which only the module itself makes up for.
"""

import hashlib
import os
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path
from types import ModuleType
from typing import Any

from twodof.cosim.extraction import extraction_root

__all__ = ["SLAVE_LOCK", "SLAVE_MODULE_ENTRY", "is_inside", "path_prefixes",
           "provided_modules", "python_slave_imports", "source_digest"]

#: where pythonfmu's builder writes the name of the slave's module
SLAVE_MODULE_ENTRY = "resources/slavemodule.txt"
#: serializes the isolation and instantiation of pythonfmu slaves between threads
SLAVE_LOCK = threading.RLock()
#: modules taken out of sys.modules, kept alive for the life of the process
_RETIRED_MODULES: list[ModuleType] = []
#: attribute set on a top-level module an FMU's resources loaded: digest of its source tree
_SOURCE_TAG = "__twodof_fmu_source__"


def path_prefixes(directory: Path) -> tuple[str, ...]:
    """Return the spellings of a directory that paths inside it start with."""
    text = str(directory)
    real = os.path.realpath(text)
    return (text,) if real == text else (text, real)


def is_inside(file: str, prefixes: tuple[str, ...]) -> bool:
    """Whether ``file`` lies under one of ``prefixes``."""
    return any(file.startswith(prefix + os.sep) for prefix in prefixes)


def _module_files(module: ModuleType) -> list[str]:
    """Return the file of a module, or the directories of a namespace package."""
    file = getattr(module, "__file__", None)
    if isinstance(file, str):
        return [file]
    try:
        return [str(p) for p in getattr(module, "__path__", None) or []]
    except TypeError:
        return []


def _search_dir(name: str, file: str) -> Path:
    """Return the ``sys.path`` directory module ``name`` was found in, from its ``file``."""
    parents = Path(file).parents
    depth = name.count(".") + (1 if Path(file).name.startswith("__init__.") else 0)
    return parents[min(depth, len(parents) - 1)]


def _from_an_fmu(name: str, module: ModuleType, files: list[str]) -> bool:
    """Tell whether a module was loaded from an FMU's ``resources`` (any extraction)."""
    family = sys.modules.get(name.partition(".")[0], module)
    if getattr(family, _SOURCE_TAG, None) is not None:
        return True
    root = path_prefixes(extraction_root())
    return any(is_inside(file, root) or (_search_dir(name, file) / "slavemodule.txt").is_file()
               for file in files)


def provided_modules(resources: Path) -> set[str]:
    """Return the top-level module names that an FMU's ``resources`` directory provides."""
    try:
        entries = list(resources.iterdir())
    except OSError:
        return set()
    names = {entry.stem for entry in entries if entry.suffix == ".py" and entry.is_file()}
    names |= {entry.name for entry in entries if entry.is_dir()}
    return {name for name in names if name.isidentifier()}


def source_digest(resources: Path, top: str) -> bytes:
    """Return the digest of the files of module or package ``top`` in ``resources``."""
    files = [resources / f"{top}.py"] if (resources / f"{top}.py").is_file() else []
    package = resources / top
    if package.is_dir():
        files += sorted(f for f in package.rglob("*")
                        if f.is_file() and "__pycache__" not in f.parts)
    digest = hashlib.sha256()
    for file in files:
        digest.update(file.relative_to(resources).as_posix().encode() + b"\0"
                      + hashlib.sha256(file.read_bytes()).digest())
    return digest.digest()


def _retire(name: str) -> ModuleType | None:
    module = sys.modules.pop(name, None)
    if module is not None:
        _RETIRED_MODULES.append(module)
    return module


@contextmanager
def python_slave_imports(description: Any, resources: Path,
                          module: str) -> Iterator[None]:
    """Make pythonfmu's import of ``module``, inside the block, load this FMU's own code.

    For every top-level name ``resources`` provides: modules of that name that another
    FMU's resources loaded stay in ``sys.modules`` when their source tree is byte for byte
    this FMU's (the same FMU extracted again: nothing to load twice), and are retired (out
    of ``sys.modules``, kept alive) when it differs. A module of the slave's name that the
    host loaded from elsewhere is set aside during the block and put back after it (the
    FMU's module is retired then), so the host keeps its own. Other host modules (the
    installed ``pythonfmu``) are shared, as pythonfmu intends.
    """
    own = path_prefixes(resources)
    provided = description.provided_modules() | {module}
    keep: dict[str, bool] = {}
    host = None
    for name, loaded in list(sys.modules.items()):
        top = name.partition(".")[0]
        if top not in provided:
            continue
        files = _module_files(loaded)
        if any(is_inside(file, own) for file in files):
            continue
        if _from_an_fmu(name, loaded, files):
            if top not in keep:
                family = sys.modules.get(top)
                tag = getattr(family, _SOURCE_TAG, None)
                keep[top] = tag is not None and tag == description.source_digest(top)
            if not keep[top]:
                _retire(name)
        elif name == module:
            host = sys.modules.pop(name, None)
    try:
        yield
    finally:
        for top in provided:  # tag what this FMU loaded, for the next extractions
            fresh = sys.modules.get(top)
            if (fresh is not None and getattr(fresh, _SOURCE_TAG, None) is None
                    and any(is_inside(file, own) for file in _module_files(fresh))):
                # not taggable: the next FMU of that name loads its own code again
                with suppress(AttributeError, TypeError, OSError):
                    setattr(fresh, _SOURCE_TAG, description.source_digest(top))
        if host is not None:
            if sys.modules.get(module) is not host:
                _retire(module)
            sys.modules[module] = host
