"""Build every twodof FMU with pythonfmu, reproducibly.

pythonfmu packs the slave script, a copy of itself and the project files we give it. We give
it the FMU runtime of twodof (the package ``__init__``, :mod:`twodof.models` and the slave
base), so an FMU runs with nothing installed but Python and numpy. The archive is then
re-packed in sorted order with fixed timestamps, and the GUID is a UUID-5 of the whole
content, so two builds of the same sources give byte-identical FMUs.

Every builder function takes the FMI version, ``fmi=2`` (pythonfmu 0.7, the FMI 2.0 binding
:class:`twodof.fmu.slave.TwodofSlave`) or ``fmi=3`` (pythonfmu3, the FMI 3.0 binding
:class:`twodof.fmu.slave3.TwodofSlave3`); :func:`fmu_file` says where each lives. An FMI 3.0
FMU runs the same slave script: its one import of ``TwodofSlave`` is pointed at the FMI 3.0
binding and the class named once more for pythonfmu3 (:func:`fmi3_script`). Its
``modelDescription.xml`` is the shared FMI 3.0 one
(:func:`twodof.fmu.model_description3.fmi3_model_description`), and its
``instantiationToken`` is the GUID of its FMI 2.0 twin (the FMU of the same sources for
FMI 2.0: the one in the FMU directory when current, else one built aside to read it).

A built-in component's script is its hand-written slave (``twodof/fmu/slaves``). A component
registered from outside twodof (:mod:`twodof.fmu.registry`) has none: its script is written
here, a subclass of the generic :class:`twodof.fmu.model_slave.ModelSlave`, and its model
file goes into the FMU's copy of the run time as ``registered/<snake name>.py``, so the FMU
needs nothing of the folder it was registered from.
"""

from __future__ import annotations

import functools
import hashlib
import json
import logging
import os
import re
import shutil
import sys
import tempfile
import threading
import uuid
import zipfile
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any
from xml.etree.ElementTree import tostring

from twodof import __version__
from twodof.choices import BACKENDS
from twodof.locations import prebuilt_dir
from twodof.models.components import COMPONENTS, slave_script, snake_name
from twodof.models.components import interface as component_interface
from twodof.models.interface import Interface

from .archive import BUILD_INFO_ENTRY, write_fmu_archive, write_fmu_archive_bytes
from .component_model import bundled_source, model_module
from .model_description import model_description
from .registry import Component, component, component_names

__all__ = ["BACKENDS", "BUILD_INFO_ENTRY", "BUILTIN_FMUS", "DEFAULT_BACKEND", "FMI_VERSIONS",
           "build_all", "build_fmu", "build_tuned_fmu", "builtin_description", "ensure_fmu",
           "fmi3_script", "fmu_file", "fmu_names", "is_current", "runtime_files",
           "shipped_fmu", "write_fmu_archive", "write_fmu_archive_bytes"]

_log = logging.getLogger("twodof")

PACKAGE_DIR = Path(__file__).resolve().parent.parent
SLAVES_DIR = Path(__file__).resolve().parent / "slaves"

#: Built-in FMUs: model identifier → slave script (named by :mod:`twodof.models.components`).
#: :func:`fmu_names` adds the components registered from outside twodof.
BUILTIN_FMUS: dict[str, str] = {name: slave_script(name) for name in COMPONENTS}

#: The subpackage of an FMU's run-time copy that holds a registered component's model file.
REGISTERED_PACKAGE = "registered"
_REGISTERED_INIT = '"""The model file of the registered component this FMU runs."""\n'

_GUID_RE = re.compile(rb'guid="[^"]*"')
_TOKEN_RE = re.compile(rb'instantiationToken="[^"]*"')

#: The FMI versions twodof builds FMUs for.
FMI_VERSIONS = (2, 3)

#: Of ``twodof/fmu/``, the run-time files of each FMI version's FMUs (beside the package
#: ``__init__``, ``twodof/__init__.py`` and ``twodof/models/*.py``).
_RUNTIME_FMU_FILES = {
    2: ("__init__.py", "model_description.py", "model_hooks.py", "model_slave.py", "slave.py",
        "slave_core.py", "slave_state.py", "unit_definitions.py"),
    3: ("__init__.py", "model_description.py", "model_description3.py", "model_hooks.py",
        "slave3.py", "slave_core.py", "slave_state.py", "unit_definitions.py"),
}


def _check_fmi(fmi: int) -> int:
    if fmi not in FMI_VERSIONS:
        raise ValueError(f"fmi must be 2 or 3 (the FMI version), got {fmi!r}")
    return fmi


def runtime_files(fmi: int = 2) -> list[Path]:
    """Files of twodof that an FMU needs at run time, relative to the package parent.

    Parameters
    ----------
    fmi : {2, 3}
        The FMI version of the FMU.

    Returns
    -------
    list of Path
        ``twodof/__init__.py``, ``twodof/models/*.py`` (the interface tables among them)
        and of ``twodof/fmu/`` the package ``__init__``, ``model_description.py``,
        ``slave_core.py`` (the version-neutral slave), ``model_hooks.py`` (the hooks of a
        registered component), ``slave_state.py`` and ``unit_definitions.py``; for FMI 2.0
        ``slave.py`` and ``model_slave.py`` (the pythonfmu binding), for FMI 3.0
        ``slave3.py`` and ``model_description3.py`` (the pythonfmu3 binding).
    """
    root = PACKAGE_DIR.parent
    files = [PACKAGE_DIR / "__init__.py", *sorted((PACKAGE_DIR / "models").glob("*.py"))]
    files += [PACKAGE_DIR / "fmu" / name for name in _RUNTIME_FMU_FILES[_check_fmi(fmi)]]
    return [f.relative_to(root) for f in files]


@functools.cache
def _runtime_bytes(fmi: int = 2) -> bytes:
    """Return the run-time files as the source hash reads them (cached: fixed in a run)."""
    root = PACKAGE_DIR.parent
    return b"".join(rel.as_posix().encode() + b"\0" + (root / rel).read_bytes()
                    for rel in runtime_files(fmi))



def _bundled_files(item: Component | None) -> dict[str, bytes]:
    """Return a registered component's files in the run-time copy, as the user wrote them."""
    if item is None:
        return {}
    return {f"{REGISTERED_PACKAGE}/__init__.py": _REGISTERED_INIT.encode(),
            f"{REGISTERED_PACKAGE}/{snake_name(item.name)}.py": item.model.read_bytes()}


def _source_tag(script_name: str, script: str, item: Component | None = None,
                twin_tag: str | None = None) -> str:
    """Return the hash of the run-time code, the script and a registered model file.

    ``twin_tag`` (FMI 3.0 only) is the hash of the FMI 2.0 twin, whose GUID is the FMU's
    instantiation token; the run-time code is then FMI 3.0's.
    """
    digest = hashlib.sha256(_runtime_bytes(2 if twin_tag is None else 3))
    if twin_tag is not None:
        digest.update(b"fmi3\0" + twin_tag.encode())
    digest.update(script_name.encode() + b"\0" + script.encode())
    for rel, data in _bundled_files(item).items():
        digest.update(rel.encode() + b"\0" + data)
    return digest.hexdigest()[:10]


def _generated_script(item: Component, fmi: int = 2) -> str:
    """Write the pythonfmu script of a registered component: the generic slave, named for it.

    For FMI 3.0 the class is the generic hooks on the FMI 3.0 binding (pythonfmu3 imports
    the script once: nothing to keep).

    pythonfmu 0.7 runs the script's text again in the module's namespace for every instance
    (``findClass`` in its C wrapper) and then releases a reference to that namespace it does
    not own. The functions each run defines hold one (a hand-written slave's methods, which
    the wrapper leaks with the class); a class without methods holds none, so the script
    keeps one per run itself, else the second instance in a process frees the namespace.
    """
    if fmi == 3:
        return (f'"""FMI 3.0 pythonfmu3 FMU of the registered component {item.name} (written '
                f'by twodof.fmu.builder)."""\n\n'
                "from __future__ import annotations\n\n"
                "from twodof.fmu.model_hooks import ModelHooks\n"
                "from twodof.fmu.slave3 import Fmi3Slave, TwodofSlave3\n"
                f"from twodof.{REGISTERED_PACKAGE} import {snake_name(item.name)} as model\n\n\n"
                f"class {item.name}(ModelHooks, TwodofSlave3, Fmi3Slave):\n"
                f'    """{item.name} through the generic wrapper of its model class."""\n\n'
                "    table = model.INTERFACE\n"
                f"    model_class = model.{item.name}\n")
    return (f'"""pythonfmu FMU of the registered component {item.name} (written by '
            f'twodof.fmu.builder)."""\n\n'
            "from __future__ import annotations\n\n"
            "from twodof.fmu.model_slave import ModelSlave\n"
            f"from twodof.{REGISTERED_PACKAGE} import {snake_name(item.name)} as model\n\n"
            "# pythonfmu 0.7 runs this file again for each instance, then drops a reference to\n"
            "# its namespace that it does not own: one is kept here for each run\n"
            'globals().setdefault("_runs", []).append(globals())\n\n\n'
            f"class {item.name}(ModelSlave):\n"
            f'    """{item.name} through the generic wrapper of its model class."""\n\n'
            "    table = model.INTERFACE\n"
            f"    model_class = model.{item.name}\n")


def _python_sources(name: str) -> tuple[str, str, Component | None]:
    """Return the script of FMU ``name`` (its name in the hash, its text), and its component.

    The component is None for a built-in FMU, whose script is its hand-written slave.

    Raises
    ------
    KeyError
        No component has that name.
    """
    item = component(name)
    if item.slave is not None:
        return (item.slave.relative_to(PACKAGE_DIR.parent).as_posix(),
                item.slave.read_text(encoding="utf-8"), None)
    return slave_script(name), _generated_script(item), item


def fmi3_script(script: str, class_name: str) -> str:
    """Return the FMI 3.0 script of a slave script: the same code on the FMI 3.0 binding.

    The script's one line ``from twodof.fmu.slave import TwodofSlave`` (the FMI 2.0
    binding) imports :class:`twodof.fmu.slave3.TwodofSlave3` under that name instead, and a
    last class of the same name derives from the script's with ``Fmi3Slave`` among its
    bases: pythonfmu3 instantiates the first class whose bases name ``Fmi3Slave``.

    Parameters
    ----------
    script : str
        A slave script (a built-in one, or one with a tuned subclass appended).
    class_name : str
        Its FMU class: the model identifier (the last class of the script).

    Returns
    -------
    str
        The FMI 3.0 script.

    Raises
    ------
    ValueError
        The script does not import ``TwodofSlave`` on one line of its own.
    """
    line = "from twodof.fmu.slave import TwodofSlave"
    lines = script.splitlines()
    if lines.count(line) != 1:
        raise ValueError(f"slave script of {class_name}: no line {line!r} of its own to point "
                         f"at the FMI 3.0 binding")
    lines[lines.index(line)] = ("from twodof.fmu.slave3 import Fmi3Slave  # FMI 3.0 binding\n"
                                "from twodof.fmu.slave3 import TwodofSlave3 as TwodofSlave")
    return "\n".join(lines) + (
        "\n\n\n# written by twodof.fmu.builder: the FMU's class, named for pythonfmu3\n"
        f"class {class_name}({class_name}, Fmi3Slave):\n"
        f'    """{class_name} on the FMI 3.0 binding (twodof.fmu.slave3)."""\n')


def _stage(script_name: str, script: str, staging: Path,
           item: Component | None = None, twin_tag: str | None = None) -> tuple[Path, Path]:
    """Copy the runtime as package ``twodof_rt_<hash>`` and the script as ``<stem>_<hash>.py``.

    The runtime uses relative imports only, so it works under any package name; the
    script's ``from twodof.`` imports are pointed at the embedded copy, and so are those of
    a registered component's model file, copied into it as ``registered/<snake name>.py``.
    A name unique to the content keeps FMUs of different builds apart when several run in
    one process (Python caches modules by name; pythonfmu imports every FMU into one
    interpreter).
    """
    tag = _source_tag(script_name, script, item, twin_tag)
    package = f"twodof_rt_{tag}"
    root = PACKAGE_DIR.parent
    for rel in runtime_files(2 if twin_tag is None else 3):
        target = staging / package / rel.relative_to("twodof")
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(root / rel, target)
    if item is not None:  # its imports of twodof pointed at the copy, as the script's
        folder = staging / package / REGISTERED_PACKAGE
        folder.mkdir()
        (folder / "__init__.py").write_text(_REGISTERED_INIT)
        (folder / f"{snake_name(item.name)}.py").write_text(bundled_source(item, package),
                                                             encoding="utf-8")
    text = re.sub(r"^from twodof\.", f"from {package}.", script, flags=re.MULTILINE)
    staged_script = staging / f"{Path(script_name).stem}_{tag}.py"
    staged_script.write_text(text, encoding="utf-8")
    return staged_script, staging / package


def _repack(raw_fmu: Path, dest: Path, build_info: dict[str, str],
            token: str | None = None) -> str:
    """Re-pack ``raw_fmu`` into ``dest`` deterministically; return the content GUID.

    An FMI 3.0 FMU (``token``: its twin's GUID) takes ``token`` as its instantiation token.
    """
    with zipfile.ZipFile(raw_fmu) as zf:
        entries = {
            name: zf.read(name)
            for name in zf.namelist()
            if not name.endswith("/") and "__pycache__" not in name
        }
    entries[BUILD_INFO_ENTRY] = (json.dumps(build_info, indent=2) + "\n").encode()
    if token is not None:
        entries["modelDescription.xml"] = _TOKEN_RE.sub(
            f'instantiationToken="{token}"'.encode(), entries["modelDescription.xml"], count=1)
        write_fmu_archive(entries, dest)
        return token
    description = _GUID_RE.sub(b'guid=""', entries["modelDescription.xml"], count=1)
    digest = hashlib.sha256()
    for name in sorted(entries):
        content = description if name == "modelDescription.xml" else entries[name]
        digest.update(name.encode() + b"\0" + hashlib.sha256(content).digest())
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "twodof:" + digest.hexdigest())) + "}"
    entries["modelDescription.xml"] = description.replace(
        b'guid=""', f'guid="{guid}"'.encode(), 1)
    write_fmu_archive(entries, dest)
    return guid


def fmu_names() -> list[str]:
    """Return the name of every FMU twodof builds: the built-in ones, then the registered ones.

    Computed when asked (:func:`twodof.fmu.registry.component_names`): a component folder
    added to ``$TWODOF_COMPONENT_PATH`` is seen by the next call.

    Raises
    ------
    twodof.fmu.registry.ComponentError
        A registration that cannot be used (one line naming it).
    """
    return component_names()


def build_fmu(name: str, dest_dir: Path | str, fmi: int = 2) -> Path:
    """Build the pythonfmu FMU of the component ``name`` into ``dest_dir``.

    Parameters
    ----------
    name : str
        A key of :data:`BUILTIN_FMUS` or a registered component (:func:`fmu_names`).
    dest_dir : Path or str
        Output directory, created if needed. The FMU is written as ``<name>.fmu``.
    fmi : {2, 3}
        The FMI version: 2 (pythonfmu) or 3 (pythonfmu3; its FMI 2.0 twin is built aside
        to read the GUID that is its instantiation token).

    Returns
    -------
    Path
        Path of the written FMU.

    Raises
    ------
    KeyError
        If no component has that name.
    ValueError
        ``fmi`` is neither 2 nor 3.
    twodof.fmu.registry.ComponentError
        A registered component whose files cannot be used (one line naming the file).
    """
    script_name, script, item = _python_sources(name)
    return _build_script(script_name, script, name, Path(dest_dir), item, _check_fmi(fmi))


def build_tuned_fmu(component: str, table: Interface, dest_dir: Path | str,
                    fmi: int = 2) -> Path:
    """Build the pythonfmu FMU of ``component`` under ``table`` (a tuned controller).

    The FMU's script is the component's slave script with one subclass appended, named
    as the table and declaring it (:meth:`Interface.with_starts`): the same code, the
    tuned values as start values.

    Parameters
    ----------
    component : str
        A key of :data:`BUILTIN_FMUS` whose code the FMU runs.
    table : Interface
        Its interface under the new model identifier, with the tuned start values.
    dest_dir : Path or str
        Output directory; the FMU is ``<table.name>.fmu``.
    fmi : {2, 3}
        The FMI version (as for :func:`build_fmu`).

    Returns
    -------
    Path
        The written FMU.
    """
    if component not in BUILTIN_FMUS:
        raise KeyError(f"unknown built-in FMU {component!r} (known: {', '.join(BUILTIN_FMUS)})")
    base = SLAVES_DIR / BUILTIN_FMUS[component]
    values = {p.name: p.start for p in table.parameters}
    text = base.read_text() + (
        f"\n\nclass {table.name}({component}):\n"
        f'    """{component} with tuned start values (written by twodof design)."""\n\n'
        f"    table = {component}.table.with_starts(\n"
        f"        {table.name!r}, {values!r},\n        {table.description!r})\n")
    return _build_script(f"twodof_{snake_name(table.name)}.py", text, table.name,
                         Path(dest_dir), fmi=_check_fmi(fmi))


def _build_script(script_name: str, script: str, name: str, dest_dir: Path,
                  item: Component | None = None, fmi: int = 2,
                  twin: Path | None = None) -> Path:
    """Build the pythonfmu FMU of a slave script as ``dest_dir/<name>.fmu``.

    ``script_name`` names the script in the source hash (a built-in slave's path in the
    package, else a file name); ``item`` is the registered component whose model file the
    FMU bundles. For ``fmi=3`` the script is still the FMI 2.0 one; ``twin`` is where its
    FMI 2.0 twin may be current (its GUID is read there, else from one built aside).
    """
    if fmi == 3:
        return _build_fmi3(script_name, script, name, dest_dir, item, twin)
    from pythonfmu.builder import FmuBuilder  # only building needs pythonfmu's builder

    return _pack(FmuBuilder, script_name, script, name, dest_dir, item)


def _pack(builder: Any, script_name: str, script: str, name: str, dest_dir: Path,
          item: Component | None, twin_tag: str | None = None,
          token: str | None = None) -> Path:
    """Stage a script and its run time, build it with ``builder``, re-pack it into place."""
    dest_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="twodof_build_") as tmp:
        tmp_path = Path(tmp)
        staged_script, runtime = _stage(script_name, script, tmp_path / "stage", item,
                                        twin_tag)
        try:
            raw = builder.build_FMU(staged_script, dest=tmp_path / "raw",
                                    project_files=[runtime])
        finally:
            # pythonfmu imports the staged script to describe it: forget it and its
            # runtime so that nothing in this process refers to the deleted staging area
            for module in [m for m in sys.modules
                           if m.split(".")[0] in (staged_script.stem, runtime.name)]:
                del sys.modules[module]
            while str(staged_script.parent) in sys.path:
                sys.path.remove(str(staged_script.parent))
        dest = dest_dir / f"{name}.fmu"
        info = {"model": name, "twodof_version": __version__, "script": staged_script.name,
                "runtime_package": runtime.name}
        if token is not None:
            info["fmi_version"] = "3"
        _repack(Path(raw), dest, info, token)
    return dest


def _fmi3_text(script: str, name: str, item: Component | None) -> str:
    """Return the FMI 3.0 script of an FMI 2.0 one (a registered component's anew)."""
    return _generated_script(item, 3) if item is not None else fmi3_script(script, name)


def _build_fmi3(script_name: str, script: str, name: str, dest_dir: Path,
                item: Component | None, twin: Path | None) -> Path:
    from pythonfmu3.builder import FmuBuilder  # only building needs pythonfmu3's builder

    twin_tag = _source_tag(script_name, script, item)
    token = _twin_guid(script_name, script, name, item, twin, twin_tag)
    return _pack(FmuBuilder, script_name, _fmi3_text(script, name, item), name, dest_dir,
                 item, twin_tag, token)


_twin_guids: dict[tuple[str, str], str] = {}


def _twin_guid(script_name: str, script: str, name: str, item: Component | None,
               twin: Path | None, twin_tag: str) -> str:
    """Return the GUID of the FMI 2.0 FMU of these sources (the FMI 3.0 twin's token).

    Read from ``twin`` if that file is the FMU of these sources, else from one built into
    a temporary directory (a build is reproducible: same sources, same GUID; remembered
    for the process).
    """
    key = (name, twin_tag)
    if key not in _twin_guids:
        info = None if twin is None else _build_info(twin)
        if not (info and info.get("model") == name
                and info.get("twodof_version") == __version__
                and "fmi_version" not in info
                and info.get("runtime_package") == f"twodof_rt_{twin_tag}"):
            with tempfile.TemporaryDirectory(prefix="twodof_twin_") as tmp:
                _twin_guids[key] = _guid_of(_build_script(script_name, script, name,
                                                          Path(tmp), item))
        else:
            assert twin is not None
            _twin_guids[key] = _guid_of(twin)
    return _twin_guids[key]


def _guid_of(path: Path) -> str:
    """Read the ``guid`` of an FMI 2.0 FMU's model description."""
    with zipfile.ZipFile(path) as zf:
        found = _GUID_RE.search(zf.read("modelDescription.xml"))
    if found is None:
        raise ValueError(f"{path}: no guid in its modelDescription.xml")
    return found.group(0)[len(b'guid="'):-1].decode()


def builtin_description(name: str, fmi: int = 2) -> bytes:
    """Return the ``modelDescription.xml`` of the built-in FMU ``name``, without building it.

    Both backends write it from the component's interface table
    (:func:`twodof.fmu.model_description.model_description`), so the variables, value
    references, causalities, units, ranges, start values and model structure are those
    of either backend's file; only ``generationTool``, the GUID and the log categories
    differ, which no check of a loop reads.

    Parameters
    ----------
    name : str
        A built-in FMU, or a registered component (:func:`fmu_names`).
    fmi : {2, 3}
        The FMI version of the description.

    Returns
    -------
    bytes
        The UTF-8 XML (what :meth:`twodof.cosim.fmu.FMUDescription.unbuilt` reads).

    Raises
    ------
    KeyError
        If ``name`` is neither.
    """
    if name in BUILTIN_FMUS:
        table = component_interface(name)
    elif name in fmu_names():  # a registered component: its model file's table
        from .component_model import interface

        table = interface(component(name))
    else:
        raise KeyError(f"unknown FMU {name!r} (known: {', '.join(fmu_names())})")
    tool = f"twodof {__version__} (described, not built)"
    if _check_fmi(fmi) == 3:
        from .model_description3 import fmi3_model_description

        root = fmi3_model_description(table, generation_tool=tool,
                                      instantiation_token="described, not built")
    else:
        root = model_description(table, generation_tool=tool)
    return tostring(root, "UTF-8")


def _build_info(path: Path) -> dict[str, str] | None:
    """Read the build record (:data:`BUILD_INFO_ENTRY`) of an FMU (None if unreadable)."""
    try:
        with zipfile.ZipFile(path) as zf:
            info = json.loads(zf.read(BUILD_INFO_ENTRY))
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return None
    return info if isinstance(info, dict) else None


#: The backend scenarios use unless they say otherwise.
DEFAULT_BACKEND = "native"


def fmu_file(name: str, fmu_dir: Path | str, backend: str = DEFAULT_BACKEND,
             fmi: int = 2) -> Path:
    """Where the FMU ``name`` of ``backend`` and FMI version ``fmi`` lives in an FMU directory.

    The FMI 2.0 pythonfmu FMUs are ``<fmu_dir>/<name>.fmu``, the native ones
    ``<fmu_dir>/native/<name>.fmu`` (same model identifier, so they cannot share a folder);
    the FMI 3.0 ones are ``<fmu_dir>/fmi3/<name>.fmu`` and ``<fmu_dir>/fmi3/native/<name>.fmu``.

    Raises
    ------
    ValueError
        An unknown backend, or ``fmi`` neither 2 nor 3.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    base = Path(fmu_dir) / "fmi3" if _check_fmi(fmi) == 3 else Path(fmu_dir)
    return (base / "native" if backend == "native" else base) / f"{name}.fmu"


def is_current(path: Path | str, name: str, backend: str = DEFAULT_BACKEND,
               targets: Sequence[str] | None = None, fmi: int = 2) -> bool:
    """Whether ``path`` is the FMU ``name`` built from the sources installed now.

    Parameters
    ----------
    path : Path or str
        An FMU file (it may be missing).
    name : str
        A key of :data:`BUILTIN_FMUS` or a registered component (:func:`fmu_names`).
    backend : {"python", "native"}
        Which implementation the file must be.
    targets : sequence of str, optional
        Native only: the zig targets whose binaries it must hold (default: this machine's,
        :data:`twodof.fmu.native_builder.DEFAULT_TARGETS`).
    fmi : {2, 3}
        The FMI version it must be.

    Returns
    -------
    bool
        True if the file's build record names this model, this twodof version, this
        backend, this FMI version, and the hash of the code it would be built from today
        (the run-time code and slave script, or the C sources with the generated header;
        a registered component's model and C files among them), and, for a native FMU,
        binaries for ``targets``.

    Raises
    ------
    KeyError
        If no component has that name.
    twodof.fmu.registry.ComponentError
        A registered component whose files cannot be used.
    """
    try:
        stat = Path(path).stat()
    except OSError:
        return False
    if backend == "native" and targets is None:
        from twodof.fmu.native_builder import DEFAULT_TARGETS

        targets = DEFAULT_TARGETS
    # a sweep resolves its FMUs for every run: judge each file version once (and each
    # version of a registered component's files)
    return _is_current(str(path), name, backend, tuple(targets or ()), stat.st_ino,
                       stat.st_size, stat.st_mtime_ns, component(name).stamp(),
                       _check_fmi(fmi))


@functools.lru_cache(maxsize=256)
def _is_current(path: str, name: str, backend: str, targets: tuple[str, ...], inode: int,
                size: int, mtime_ns: int, sources: tuple[tuple[str, int, int], ...],
                fmi: int = 2) -> bool:
    info = _build_info(Path(path))
    if info is None or info.get("model") != name or info.get("twodof_version") != __version__:
        return False
    if str(info.get("fmi_version", "2")) != str(fmi):  # FMI 2.0 records name no version
        return False
    if backend == "native":
        built = info.get("targets")
        digest = _native_digest(name, sources, fmi)
        return (info.get("backend") == "native" and digest is not None
                and info.get("sources_sha256") == digest
                and isinstance(built, dict) and set(targets) <= set(built.values()))
    tag = _python_tag(name, sources, fmi)
    return info.get("backend", "python") == "python" and \
        info.get("runtime_package") == f"twodof_rt_{tag}"


@functools.lru_cache(maxsize=64)
def _python_tag(name: str, sources: tuple[tuple[str, int, int], ...], fmi: int = 2) -> str:
    """Source hash of the pythonfmu FMU ``name`` (``sources``: its files' version, a key)."""
    script_name, script, item = _python_sources(name)
    twin_tag = _source_tag(script_name, script, item)
    if fmi == 2:
        return twin_tag
    return _source_tag(script_name, _fmi3_text(script, name, item), item, twin_tag)


@functools.lru_cache(maxsize=64)
def _native_digest(name: str, sources: tuple[tuple[str, int, int], ...],
                   fmi: int = 2) -> str | None:
    """Source hash of the native FMU of FMI version ``fmi``."""
    from twodof.fmu.native_builder import sources_digest

    return sources_digest(name, fmi_version=fmi)


def shipped_fmu(name: str, backend: str = DEFAULT_BACKEND, fmi: int = 2) -> Path | None:
    """Return the wheel's FMU ``name`` of ``backend`` if it is current, else None.

    Parameters
    ----------
    name : str
        A key of :data:`BUILTIN_FMUS`.
    backend : {"native", "python"}
        Which implementation.
    fmi : {2, 3}
        The FMI version (:func:`fmu_file`).

    Returns
    -------
    Path or None
        The file inside the installed package (:func:`twodof.locations.prebuilt_dir`,
        used in place, never written) when it was built from the sources installed now and
        holds this machine's binaries; None in a source checkout, and for a registered
        component (a wheel carries twodof's own FMUs).
    """
    directory = prebuilt_dir()
    if directory is None or name not in BUILTIN_FMUS:
        return None
    path = fmu_file(name, directory, backend, fmi)
    return path if is_current(path, name, backend, fmi=fmi) else None


def ensure_fmu(name: str, dest_dir: Path | str, backend: str = DEFAULT_BACKEND,
               fmi: int = 2) -> Path:
    """Return the FMU ``name``: the FMU directory's, else the wheel's, else built.

    The one resolution order of every command: a current FMU in ``dest_dir`` (``--fmus``,
    else ``$TWODOF_FMU_DIR``, else the user cache), else the current one the wheel carries
    (:func:`shipped_fmu`, used in place), else one built into
    ``dest_dir`` for this machine's platform (native FMUs need ``twodof[build]``).

    Parameters
    ----------
    name : str
        A key of :data:`BUILTIN_FMUS` or a registered component (:func:`fmu_names`).
    dest_dir : Path or str
        The FMU directory (see :func:`twodof.locations.default_fmu_dir`).
    backend : {"python", "native"}
        Which implementation (see :func:`fmu_file` for where each lives).
    fmi : {2, 3}
        The FMI version.

    Returns
    -------
    Path
        The FMU file, current with the installed sources.

    Raises
    ------
    twodof.errors.ConfigError
        A native FMI 3.0 FMU, while the native builder cannot build one yet.
    OSError
        It must be built and the directory cannot be created or written.
    twodof.fmu.native_builder.NativeBuildError
        It must be built and the compiler is missing (the message names the extra).
    twodof.fmu.registry.ComponentError
        A registered component whose files cannot be used (one line naming the file).
    NotImplementedError
        ``fmi=3`` in this branch (building FMI 3.0 FMUs is the fmi3-python agent's part).
    """
    dest = fmu_file(name, dest_dir, backend, fmi)
    if is_current(dest, name, backend, fmi=fmi):
        return dest
    shipped = shipped_fmu(name, backend, fmi)
    if shipped is not None:
        return shipped
    _log.info("building %s (%s)", dest, "stale" if dest.exists() else "missing")
    return _build(name, dest_dir, backend, fmi=fmi)


def _build(name: str, fmu_dir: Path | str, backend: str,
           targets: Sequence[str] | None = None, fmi: int = 2) -> Path:
    dest_dir = fmu_file(name, fmu_dir, backend, fmi).parent
    if backend == "native":
        from twodof.fmu.native_builder import DEFAULT_TARGETS, build_native_fmu

        chosen = tuple(targets or DEFAULT_TARGETS)
        return build_native_fmu(name, dest_dir, targets=chosen, fmi_version=fmi)
    if fmi == 2:
        return build_fmu(name, dest_dir)
    script_name, script, item = _python_sources(name)
    return _build_script(script_name, script, name, dest_dir, item, 3,
                         twin=fmu_file(name, fmu_dir, "python", 2))


def build_all(dest_dir: Path | str, backend: str = "all", targets: Sequence[str] | None = None,
              *, reuse: Sequence[Path | str] = (), force: bool = False,
              progress: Callable[[str, str], None] | None = None,
              names: Sequence[str] | None = None, fmi: Sequence[int] = (2,)) -> list[Path]:
    """Make ``dest_dir`` hold every FMU, current; return their paths in catalog order.

    An FMU already current there is kept; one current in a ``reuse`` directory or in the
    wheel (:func:`twodof.locations.prebuilt_dir`) is copied; the rest are built
    (``force``: all are).

    Parameters
    ----------
    dest_dir : Path or str
        The FMU directory; native FMUs go to its ``native/`` folder, FMI 3.0 ones to its
        ``fmi3/`` folder (:func:`fmu_file`).
    backend : {"all", "native", "python"}
        Which implementations to build.
    targets : sequence of str, optional
        zig targets of the native FMUs (default: this machine's platform).
    reuse : sequence of Path or str
        FMU directories to copy current FMUs from before building.
    force : bool
        Build every FMU, even where a current one exists.
    progress : callable, optional
        Called as ``progress(path, how)`` as each FMU is done (native ones build side by
        side, so in the order they finish), ``how`` one of ``"kept"``, ``"copied from DIR"``
        or ``"built"``.
    names : sequence of str, optional
        The components (default: :func:`fmu_names`, the built-in and the registered ones).
    fmi : sequence of {2, 3}
        The FMI versions to build (default: FMI 2.0 only). The paths are returned by
        version, then backend, then name.

    Raises
    ------
    twodof.errors.ConfigError
        Native FMI 3.0 FMUs asked for while the native builder cannot build them yet.
    KeyError
        A name no component has.
    twodof.fmu.registry.ComponentError
        A registered component whose files cannot be used, before anything is built.
    """
    chosen = BACKENDS if backend == "all" else (backend,)
    if any(b not in BACKENDS for b in chosen):
        raise ValueError(f"backend must be all, native or python, got {backend!r}")
    versions = tuple(dict.fromkeys(_check_fmi(v) for v in fmi))
    if not versions:
        raise ValueError("fmi must name at least one FMI version (2, 3)")
    if targets is None:
        from twodof.fmu.native_builder import DEFAULT_TARGETS

        targets = DEFAULT_TARGETS
    names = fmu_names() if names is None else list(names)
    for name in names:  # every registration checked (and imported) before any build starts
        item = component(name)
        if not item.builtin:
            model_module(item)
    sources = [Path(d) for d in reuse]
    shipped = prebuilt_dir()
    if shipped is not None:
        sources.append(shipped)

    lock = threading.Lock()

    def make(name: str, b: str, v: int) -> tuple[Path, str]:
        path, how = _make(name, b, v)
        if progress is not None:
            with lock:  # one line at a time, in the order they finish
                progress(str(path), how)
        return path, how

    def _make(name: str, b: str, v: int) -> tuple[Path, str]:
        dest = fmu_file(name, dest_dir, b, v)
        if not force and is_current(dest, name, b, targets, v):
            return dest, "kept"
        for source in [] if force else sources:
            candidate = fmu_file(name, source, b, v)
            if candidate.resolve() != dest.resolve() and is_current(candidate, name, b,
                                                                    targets, v):
                dest.parent.mkdir(parents=True, exist_ok=True)
                write_fmu_archive_bytes(candidate.read_bytes(), dest)
                return dest, f"copied from {source}"
        return _build(name, dest_dir, b, targets, v), "built"

    # FMI 2.0 before 3.0: an FMI 3.0 pythonfmu FMU reads its token from its twin
    jobs = [(name, b, v) for v in sorted(versions) for b in chosen for name in names]
    # native builds are zig processes: run them side by side; pythonfmu builds import the
    # slave scripts into this interpreter, so they stay one at a time
    native = [job for job in jobs if job[1] == "native"]
    with ThreadPoolExecutor(max_workers=max(1, os.cpu_count() or 1)) as pool:
        pending = {job: pool.submit(make, *job) for job in native}
        made = {job: make(*job) for job in jobs if job[1] != "native"}
        made.update({job: future.result() for job, future in pending.items()})
    return [made[job][0] for job in jobs]
