"""Loading FMI 2.0 co-simulation FMUs with fmpy, and the raw FMI calls of the hot path.

twodof checks the archive and extracts it itself; fmpy reads the model description, loads
the shared library and instantiates the slave. For stepping, the master calls the library's
``fmi2SetReal``, ``fmi2DoStep`` and ``fmi2GetReal`` directly with pre-allocated ctypes
arrays: fmpy's convenience wrappers (``setReal(list)``, ``doStep``) allocate arrays and
check status in Python on every call: about 1 µs per call, 30 % of a closed-loop step with
pythonfmu FMUs (``benchmarks/bench_step_loop.py``).

Archives are checked and extracted by :mod:`twodof.cosim.extraction`; pythonfmu
slaves are kept apart in the one interpreter by :mod:`twodof.cosim.pythonfmu_modules`.
"""

import ctypes
import hashlib
import io
import math
import re
import sys
import zipfile
import zlib
from collections import deque
from collections.abc import Iterator
from contextlib import contextmanager
from ctypes import POINTER, c_double, c_int, c_size_t, c_uint, c_void_p
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import fmpy
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

from twodof.cosim.extraction import (
    OWN_DIRS,
    check_declared,
    check_entry_name,
    check_file,
    extract_archive,
    extraction_limits,
    new_extraction_dir,
    one_line,
    remove_path,
)
from twodof.cosim.pythonfmu_modules import (
    SLAVE_LOCK,
    SLAVE_MODULE_ENTRY,
    is_inside,
    path_prefixes,
    provided_modules,
    python_slave_imports,
    source_digest,
)
from twodof.cosim.unit_conversion import UnitDefinition, unit_definitions
from twodof.errors import FMUCallError, FMULoadError

__all__ = ["STATUS_NAMES", "FMUDescription", "FMUInstance", "VariableInfo"]


STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
_LOG_LINES = 50
_SETTABLE = ("input", "parameter")
#: a model identifier names the binary file: a plain file name, never a path
_MODEL_IDENTIFIER_RE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+-]*")


# -- descriptions ----------------------------------------------------------------------------

@dataclass(frozen=True)
class VariableInfo:
    """What the master needs to know of one FMU variable."""

    name: str
    vr: int
    type: str  # Real, Integer, Boolean, String, Enumeration
    causality: str
    variability: str
    unit: str | None
    start: Any
    minimum: float = -math.inf  #: the declared ``min`` (-inf: none)
    maximum: float = math.inf  #: the declared ``max`` (inf: none)


def _bound(text: Any, default: float) -> float:
    """Read a declared ``min``/``max`` attribute as a number (``default`` if absent or bad)."""
    try:
        return float(text) if text not in (None, "") else default
    except (TypeError, ValueError):
        return default


class FMUDescription:
    """A checked FMI 2.0 co-simulation FMU on disk, with its variables by name.

    Parameters
    ----------
    path : Path
        The ``.fmu`` file.

    Raises
    ------
    FMULoadError
        If the path is missing, a symbolic link loop, a directory or not a regular file; if
        the file is not a zip archive, has entries that would escape the extraction
        directory, more entries or uncompressed bytes than :func:`extraction_limits`
        allows, or no ``modelDescription.xml``; if the FMU is not FMI 2.0 or does not
        support co-simulation; if its model identifier is not a plain file name, it has no
        binary for this platform, two variables share a name, or two inputs or parameters
        share a value reference (an alias: setting both would silently keep one value);
        or if it is a pythonfmu FMU whose ``resources/slavemodule.txt`` does not name a
        module of its resources.
    """

    def __init__(self, path: Path):
        self.path = Path(path)
        check_file(self.path)
        if not zipfile.is_zipfile(self.path):
            raise FMULoadError(f"{self.path} is not an FMU (not a zip archive)")
        max_bytes, max_entries = extraction_limits()
        try:
            with zipfile.ZipFile(self.path) as archive:
                infos = archive.infolist()
                check_declared(self.path, infos, max_bytes, max_entries)
                names = [info.filename for info in infos]
                for name in names:
                    check_entry_name(self.path, name)
                if "modelDescription.xml" not in names:
                    raise FMULoadError(f"{self.path} is not an FMU (no modelDescription.xml "
                                       f"in the archive)")
                description_xml = archive.read("modelDescription.xml")
                slave_module = (archive.read(SLAVE_MODULE_ENTRY)
                                if SLAVE_MODULE_ENTRY in names else None)
        except FMULoadError:
            raise
        except (zipfile.BadZipFile, OSError, EOFError, RuntimeError, NotImplementedError,
                ValueError, zlib.error) as exc:
            raise FMULoadError(f"{self.path}: cannot read the archive: {one_line(exc)}"
                               ) from exc
        self._digest = hashlib.sha256(description_xml).digest()
        self._describe(str(self.path), names)
        #: the module pythonfmu imports for the slave (None: not a pythonfmu FMU)
        self.python_module: str | None = (None if slave_module is None
                                          else self._check_slave_module(slave_module, names))
        #: False for a description of an FMU not built yet (:meth:`unbuilt`)
        self.built = True
        self._unzipdir: Path | None = None
        self._provided: set[str] | None = None
        self._digests: dict[str, bytes] = {}
        #: set when an instance returned fmi2Fatal: FMI 2.0 then forbids any further call
        #: to any instance of this FMU
        self.fatal = False

    @classmethod
    def unbuilt(cls, path: Path, description_xml: bytes) -> "FMUDescription":
        """Describe an FMU that is not built yet, from its ``modelDescription.xml``.

        For the checks of a loop without its FMUs (``twodof check`` offline) only: it has
        no archive, so it can be neither extracted nor instantiated, and its binaries are
        not checked.

        Parameters
        ----------
        path : Path
            Where the FMU will be, named in messages.
        description_xml : bytes
            Its model description.

        Returns
        -------
        FMUDescription
            Variables, units and model structure, checked as a file's are.
        """
        self = cls.__new__(cls)
        self.path = Path(path)
        self._digest = hashlib.sha256(description_xml).digest()
        archive = io.BytesIO()  # fmpy reads a model description from an archive
        with zipfile.ZipFile(archive, "w") as zf:
            zf.writestr("modelDescription.xml", description_xml)
        self._describe(archive, None)
        self.python_module = None
        self.built = False
        self._unzipdir = None
        self._provided = None
        self._digests = {}
        self.fatal = False
        return self

    def _describe(self, source: Any, names: list[str] | None) -> None:
        """Read and check the model description: FMI 2.0 co-simulation, names, variables.

        ``names`` are the archive's entries, for the check of the binary (None: not built).
        """
        try:
            md = fmpy.read_model_description(source, validate=False)
        except Exception as exc:  # fmpy raises bare Exceptions with useful text
            raise FMULoadError(f"{self.path}: cannot read modelDescription.xml: {exc}") from exc
        if md.fmiVersion != "2.0":
            raise FMULoadError(f"{self.path} is an FMI {md.fmiVersion} FMU; twodof runs FMI 2.0")
        if md.coSimulation is None:
            raise FMULoadError(f"{self.path} does not support co-simulation "
                               f"(Model Exchange only)")
        self.model_description = md
        self.model_identifier: str = md.coSimulation.modelIdentifier
        if names is not None:
            self._check_model_identifier(names)
        self.guid: str = md.guid
        self._check_variables(md.modelVariables)
        self.variables: dict[str, VariableInfo] = {
            v.name: VariableInfo(v.name, v.valueReference, v.type, v.causality, v.variability,
                                 v.unit or (v.declaredType.unit if v.declaredType else None),
                                 v.start, _bound(v.min, -math.inf), _bound(v.max, math.inf))
            for v in md.modelVariables
        }
        #: the units the FMU defines, by name (deg, rpm, ...)
        self.units: dict[str, UnitDefinition] = unit_definitions(md.unitDefinitions)

    def _check_model_identifier(self, names: list[str]) -> None:
        """Refuse an identifier that is not a plain file name, or has no binary here."""
        identifier = self.model_identifier
        if (not isinstance(identifier, str) or ".." in identifier
                or not _MODEL_IDENTIFIER_RE.fullmatch(identifier)):
            raise FMULoadError(f"{self.path}: modelIdentifier {identifier!r} is not a plain "
                               f"file name (FMI 2.0: a C identifier such as 'A_B_C'); it names "
                               f"the FMU's binary, so refusing the FMU")
        folder = f"binaries/{fmpy.platform}/"
        binary = f"{folder}{identifier}{fmpy.sharedLibraryExtension}"
        if binary in names:
            return
        found = sorted(n for n in names if n.startswith("binaries/") and not n.endswith("/"))
        here = [n.removeprefix(folder) for n in found if n.startswith(folder)]
        if here:
            shown = ", ".join(here[:5]) + (", ..." if len(here) > 5 else "")
            detail = f"{folder} holds {shown}"
        elif found:
            platforms = sorted({n.split("/")[1] for n in found if n.count("/") >= 2})
            detail = f"the archive has binaries for {', '.join(platforms)} only"
        else:
            detail = "the archive has no binaries (a source-only FMU cannot run here)"
        raise FMULoadError(f"{self.path}: no {binary} in the archive, the binary this "
                           f"platform ({fmpy.platform}) needs; {detail}")

    def _check_variables(self, variables: list[Any]) -> None:
        """Refuse a name declared twice, and two settable variables on one reference."""
        seen: set[str] = set()
        settable: dict[tuple[str, int], Any] = {}
        for v in variables:
            if v.name in seen:
                raise FMULoadError(f"{self.path}: variable {v.name!r} is declared twice in "
                                   f"modelDescription.xml")
            seen.add(v.name)
            if v.causality not in _SETTABLE:
                continue
            kind = "Integer" if v.type == "Enumeration" else v.type  # both fmi2SetInteger
            other = settable.setdefault((kind, v.valueReference), v)
            if other is not v:
                raise FMULoadError(
                    f"{self.path}: variables {other.name!r} ({other.causality}) and "
                    f"{v.name!r} ({v.causality}) share valueReference {v.valueReference} "
                    f"({kind}): they are one value, and setting both would silently keep "
                    f"only one; refusing the FMU")

    def _check_slave_module(self, text: bytes, names: list[str]) -> str:
        """Return the module ``resources/slavemodule.txt`` names, checked."""
        module = text.decode("utf-8", "replace").split("\n", 1)[0].strip()
        if not module.isidentifier() or module in sys.stdlib_module_names:
            raise FMULoadError(f"{self.path}: {SLAVE_MODULE_ENTRY} names {module!r}, not a "
                               f"module name of its own (an identifier that is no standard "
                               f"library module); refusing the FMU")
        if f"resources/{module}.py" not in names:
            raise FMULoadError(f"{self.path}: {SLAVE_MODULE_ENTRY} names module "
                               f"{module!r} but the archive has no resources/{module}.py")
        return module

    def extract(self) -> Path:
        """Extract the FMU once into a directory of its own and return that directory.

        The archive is checked again as it is extracted (names, sizes, the bytes actually
        written, and that its model description is the one checked).

        Returns
        -------
        Path
            The extraction directory, under :func:`extraction_root`.

        Raises
        ------
        FMULoadError
            If the archive is refused or cannot be extracted; nothing of it is left.
        """
        if not self.built:
            raise FMULoadError(f"{self.path} is not built yet (described from its interface "
                               f"table only): resolve the scenario first")
        if self._unzipdir is None:
            target = new_extraction_dir()
            try:
                description_xml = extract_archive(self.path, target)
                if hashlib.sha256(description_xml).digest() != self._digest:
                    raise FMULoadError(f"{self.path} changed since it was checked (another "
                                       f"modelDescription.xml); load it again")
            except BaseException:
                remove_path(target)
                OWN_DIRS.discard(target)
                raise
            self._unzipdir = target
        return self._unzipdir

    def provided_modules(self) -> set[str]:
        """Return the top-level Python modules the extracted ``resources`` provide."""
        if self._provided is None:
            assert self._unzipdir is not None
            self._provided = provided_modules(self._unzipdir / "resources")
        return self._provided

    def source_digest(self, top: str) -> bytes:
        """Return the digest of the extracted source tree of Python module ``top``."""
        if top not in self._digests:
            assert self._unzipdir is not None
            self._digests[top] = source_digest(self._unzipdir / "resources", top)
        return self._digests[top]

    @contextmanager
    def instantiating(self) -> Iterator[None]:
        """Wrap the instantiation of a slave of this FMU: isolate a pythonfmu FMU's code.

        For a pythonfmu FMU (:attr:`python_module` set), see :func:`python_slave_imports`;
        it holds a process-wide lock, as ``sys.modules`` is one for all threads.
        """
        if self.python_module is None or self._unzipdir is None:
            yield
            return
        with SLAVE_LOCK, python_slave_imports(self, self._unzipdir / "resources",
                                                self.python_module):
            yield

    def cleanup(self) -> None:
        """Remove the extraction directory, and the ``sys.path`` entries inside it.

        The one place an extraction is undone: pythonfmu puts each instance's resources
        directory on ``sys.path``, which must not outlive the files. The modules it loaded
        stay in ``sys.modules`` (instances may outlive this, and the next extraction of the
        same FMU uses them again: :func:`python_slave_imports`).
        """
        if self._unzipdir is not None:
            directory = self._unzipdir
            prefixes = path_prefixes(directory)
            sys.path[:] = [p for p in sys.path
                           if p not in prefixes and not is_inside(p, prefixes)]
            for entry in [p for p in sys.path_importer_cache if is_inside(p, prefixes)]:
                sys.path_importer_cache.pop(entry, None)
            remove_path(directory)
            OWN_DIRS.discard(directory)
            self._unzipdir = None
            self._provided = None
            self._digests.clear()


class FMUInstance:
    """One instantiated co-simulation slave with raw FMI entry points bound.

    Parameters
    ----------
    description : FMUDescription
        The FMU.
    name : str
        Instance name (the component name in the loop).
    """

    _leaked: ClassVar[list[Any]] = []

    def __init__(self, description: FMUDescription, name: str):
        self.description = description
        self.name = name
        self.log: deque[str] = deque(maxlen=_LOG_LINES)
        self._fmu: FMU2Slave | None = None
        self.component: int | None = None
        self.failed = False
        self.initialized = False
        unzipdir = description.extract()
        try:
            self._fmu = FMU2Slave(guid=description.guid, unzipDirectory=str(unzipdir),
                                  modelIdentifier=description.model_identifier,
                                  instanceName=name)
        except Exception as exc:
            raise FMULoadError(f"FMU {name!r} ({description.path.name}): cannot load its "
                               f"binary: {exc}") from exc
        dll = self._fmu.dll
        self.do_step = self._bind(dll, "fmi2DoStep", [c_void_p, c_double, c_double, c_int])
        self.set_real = self._bind(dll, "fmi2SetReal",
                                   [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double)])
        self.get_real = self._bind(dll, "fmi2GetReal",
                                   [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double)])
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._on_log)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)

    @staticmethod
    def _bind(dll: ctypes.CDLL, name: str, argtypes: list[Any]) -> Any:
        function = getattr(dll, name)
        function.argtypes = argtypes
        function.restype = c_int
        return function

    def _on_log(self, env: Any, instance: bytes, status: int, category: bytes,
                message: bytes) -> None:
        text = message.decode("utf-8", "replace") if message else ""
        label = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)
        self.log.append(f"[{label}] {text.strip()}")

    def fail(self, function: str, status: int, time: float | None) -> FMUCallError:
        """Build the error for a failed call and remember that the instance is unusable."""
        if status >= 3:
            self.failed = True
        if status == 4:
            self.description.fatal = True
        name = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)
        return FMUCallError(self.name, function, name, time, list(self.log))

    def _call(self, function: str, call: Any, time: float | None = None) -> None:
        try:
            call()
        except fmpy.fmi1.FMICallException as exc:
            raise self.fail(function, exc.status, time) from None
        except Exception as exc:
            self.failed = True
            raise FMUCallError(self.name, function, "Error", time,
                               [*self.log, str(exc)]) from None

    def initialize(self, start_time: float, values: dict[str, Any]) -> None:
        """Instantiate, set up, apply ``values`` (name → value) and leave initialization."""
        fmu = self._fmu
        assert fmu is not None
        with self.description.instantiating():
            self._call("fmi2Instantiate", lambda: fmu.instantiate(callbacks=self._callbacks,
                                                                   loggingOn=True))
        self.component = fmu.component
        self._setup(start_time, values)

    def reinitialize(self, start_time: float, values: dict[str, Any]) -> None:
        """Reset a used instance (``fmi2Reset``) and initialize it again with ``values``.

        A new run on the same instance then starts exactly as on a fresh one, without
        loading the library or the slave again (the FMU's state, parameters included, goes
        back to its start values).
        """
        fmu = self._fmu
        if fmu is None or self.component is None or self.failed:
            raise RuntimeError(f"instance {self.name!r} cannot be reused")
        self.log.clear()
        self._call("fmi2Reset", fmu.reset, start_time)
        self.initialized = False
        self._setup(start_time, values)

    def _setup(self, start_time: float, values: dict[str, Any]) -> None:
        """Set up the experiment, apply ``values`` in initialization mode, and leave it."""
        fmu = self._fmu
        assert fmu is not None
        self._call("fmi2SetupExperiment", lambda: fmu.setupExperiment(startTime=start_time),
                   start_time)
        self._call("fmi2EnterInitializationMode", fmu.enterInitializationMode, start_time)
        for name, value in values.items():
            var = self.description.variables[name]
            setter = {"Real": fmu.setReal, "Integer": fmu.setInteger,
                      "Boolean": fmu.setBoolean, "String": fmu.setString,
                      "Enumeration": fmu.setInteger}[var.type]
            self._call(f"fmi2Set{var.type} ({name})",
                       lambda s=setter, vr=var.vr, v=value: s([vr], [v]), start_time)
        self._call("fmi2ExitInitializationMode", fmu.exitInitializationMode, start_time)
        self.initialized = True

    def close(self) -> None:
        """Terminate (when still healthy) and free the instance; never raises.

        After ``fmi2Fatal`` the FMI 2.0 standard allows no further call to any instance of
        the FMU, so the instance is left allocated (pythonfmu 0.7 also crashes the process
        in ``fmi2FreeInstance`` after a fatal Python exception).
        """
        fmu = self._fmu
        if fmu is None:
            return
        self._fmu = None
        if self.description.fatal:
            self._leaked.append(fmu)  # keep the callbacks alive with the instance
            self._leaked.append(self._callbacks)
            return
        try:
            if self.initialized and not self.failed:
                fmu.terminate()
        except Exception:
            self.log.append("[Error] fmi2Terminate failed")
        try:
            if self.component is not None:
                fmu.freeInstance()
            else:
                fmu.freeLibrary()
        except Exception:
            self.log.append("[Error] fmi2FreeInstance failed")
