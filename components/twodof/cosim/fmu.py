"""Loading FMI 2.0 and 3.0 co-simulation FMUs with fmpy, and the raw FMI calls of the hot path.

twodof checks the archive and extracts it itself; fmpy reads the model description, loads
the shared library and instantiates the slave (``FMU2Slave`` or ``FMU3Slave``, as the
model description's ``fmiVersion`` says). For stepping, the master calls the library's
``fmi2SetReal``, ``fmi2DoStep`` and ``fmi2GetReal`` (FMI 3.0: ``fmi3SetFloat64``,
``fmi3DoStep``, ``fmi3GetFloat64``) directly with pre-allocated ctypes arrays: fmpy's
convenience wrappers (``setReal(list)``, ``doStep``) allocate arrays and check status in
Python on every call: about 1 µs per call, 30 % of a closed-loop step with pythonfmu FMUs
(``benchmarks/bench_step_loop.py``).

An FMI 3.0 array variable ``P`` (shape ``(2, 3)``) is described as the array itself and
as its elements by the names its FMI 2.0 twin gives them, ``P[1,1]`` … ``P[2,3]``
(1-based, row-major): values given for elements are merged into one array call, the
elements not given keeping the model description's start values.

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
from ctypes import POINTER, c_bool, c_double, c_int, c_size_t, c_uint, c_void_p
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
from fmpy.fmi3 import FMU3Slave

from twodof.choices import FMI_VERSIONS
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

__all__ = ["FMI_VERSIONS", "STATUS_NAMES", "FMUDescription", "FMUInstance", "VariableInfo"]


STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
_LOG_LINES = 50
_SETTABLE = ("input", "parameter")
#: FMI 3.0 types by the FMI 2.0 type name the checks use; other FMI 3.0 types keep theirs
_FMI3_TYPES = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean",
               "String": "String", "Enumeration": "Enumeration"}
#: a model identifier names the binary file: a plain file name, never a path
_MODEL_IDENTIFIER_RE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+-]*")


# -- descriptions ----------------------------------------------------------------------------

@dataclass(frozen=True)
class VariableInfo:
    """What the master needs to know of one FMU variable."""

    name: str
    vr: int
    type: str  # Real, Integer, Boolean, String, Enumeration (FMI 3.0: Float64 is Real ...)
    causality: str
    variability: str
    unit: str | None
    start: Any  #: as the model description writes it (an array: a tuple of the elements')
    minimum: float = -math.inf  #: the declared ``min`` (-inf: none)
    maximum: float = math.inf  #: the declared ``max`` (inf: none)
    fmi_type: str = ""  #: the FMU's own type name (FMI 3.0: ``Float64``, ``Int32`` ...)
    shape: tuple[int, ...] = ()  #: an FMI 3.0 array variable's shape (``()``: a scalar)
    array: str | None = None  #: an array element: the FMI 3.0 array variable it belongs to
    index: int = 0  #: an array element: its row-major position in that array

    @property
    def size(self) -> int:
        """How many values the variable holds (1 for a scalar or an element)."""
        return math.prod(self.shape)


def _bound(text: Any, default: float) -> float:
    """Read a declared ``min``/``max`` attribute as a number (``default`` if absent or bad)."""
    try:
        return float(text) if text not in (None, "") else default
    except (TypeError, ValueError):
        return default


def _indices(shape: tuple[int, ...]) -> list[tuple[int, ...]]:
    """Every 1-based index tuple of an array of ``shape``, in row-major order."""
    indices: list[tuple[int, ...]] = [()]
    for extent in shape:
        indices = [(*prefix, i) for prefix in indices for i in range(1, extent + 1)]
    return indices


class FMUDescription:
    """A checked FMI 2.0 or 3.0 co-simulation FMU on disk, with its variables by name.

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
        allows, or no ``modelDescription.xml``; if the FMU is neither FMI 2.0 nor 3.0 or
        does not support co-simulation; if its model identifier is not a plain file name, it has no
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
        """Read and check the model description: FMI 2.0/3.0 co-simulation, names, variables.

        ``names`` are the archive's entries, for the check of the binary (None: not built).
        """
        try:
            md = fmpy.read_model_description(source, validate=False)
        except Exception as exc:  # fmpy raises bare Exceptions with useful text
            raise FMULoadError(f"{self.path}: cannot read modelDescription.xml: {exc}") from exc
        version = str(md.fmiVersion)
        if version != "2.0" and not version.startswith("3."):
            raise FMULoadError(f"{self.path} is an FMI {md.fmiVersion} FMU; twodof runs FMI "
                               f"2.0 and 3.0")
        if md.coSimulation is None:
            raise FMULoadError(f"{self.path} does not support co-simulation "
                               f"(Model Exchange only)")
        self.model_description = md
        #: 2 or 3, as the model description's ``fmiVersion`` says
        self.fmi_version: int = 2 if version == "2.0" else 3
        self.model_identifier: str = md.coSimulation.modelIdentifier
        if names is not None:
            self._check_model_identifier(names)
        #: the FMI 2.0 guid, or the FMI 3.0 instantiationToken
        self.guid: str = md.guid
        self._check_variables(md.modelVariables)
        self.variables: dict[str, VariableInfo] = {}
        for v in md.modelVariables:
            for info in self._infos(v):
                if info.name in self.variables:
                    raise FMULoadError(f"{self.path}: variable {info.name!r} is declared "
                                       f"twice in modelDescription.xml (an FMI 3.0 array "
                                       f"element's name is a scalar's too)")
                self.variables[info.name] = info
        #: the units the FMU defines, by name (deg, rpm, ...)
        self.units: dict[str, UnitDefinition] = unit_definitions(md.unitDefinitions)

    def _infos(self, v: Any) -> list[VariableInfo]:
        """Describe one model variable: a scalar, or an FMI 3.0 array and its elements."""
        unit = v.unit or (v.declaredType.unit if v.declaredType else None)
        lo, hi = _bound(v.min, -math.inf), _bound(v.max, math.inf)
        if self.fmi_version == 2:
            return [VariableInfo(v.name, v.valueReference, v.type, v.causality, v.variability,
                                 unit, v.start, lo, hi, v.type)]
        kind = _FMI3_TYPES.get(v.type, v.type)
        shape = tuple(int(n) for n in getattr(v, "shape", ()) or ())
        if not shape:
            return [VariableInfo(v.name, v.valueReference, kind, v.causality, v.variability,
                                 unit, v.start, lo, hi, v.type)]
        size = math.prod(shape)
        starts: tuple[Any, ...] = ()
        if v.start is not None:
            words = str(v.start).split()
            if len(words) not in (1, size):
                raise FMULoadError(f"{self.path}: array {v.name!r} of shape {shape} has "
                                   f"{len(words)} start values; it needs {size}")
            starts = tuple(words * size if len(words) == 1 else words)
        infos = [VariableInfo(v.name, v.valueReference, kind, v.causality, v.variability,
                              unit, starts or None, lo, hi, v.type, shape)]
        for flat, index in enumerate(_indices(shape)):
            name = f"{v.name}[{','.join(str(i) for i in index)}]"
            infos.append(VariableInfo(name, v.valueReference, kind, v.causality,
                                      v.variability, unit, starts[flat] if starts else None,
                                      lo, hi, v.type, (), v.name, flat))
        return infos

    def _check_model_identifier(self, names: list[str]) -> None:
        """Refuse an identifier that is not a plain file name, or has no binary here."""
        identifier = self.model_identifier
        if (not isinstance(identifier, str) or ".." in identifier
                or not _MODEL_IDENTIFIER_RE.fullmatch(identifier)):
            raise FMULoadError(f"{self.path}: modelIdentifier {identifier!r} is not a plain "
                               f"file name (a C identifier such as 'A_B_C'); it names "
                               f"the FMU's binary, so refusing the FMU")
        platform = fmpy.platform if self.fmi_version == 2 else fmpy.platform_tuple
        folder = f"binaries/{platform}/"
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
                           f"platform ({platform}) needs; {detail}")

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
            kind = {"Enumeration": "Integer"}.get(v.type, v.type)  # both fmi2SetInteger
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

    An FMI 2.0 FMU runs on fmpy's ``FMU2Slave``, an FMI 3.0 one on its ``FMU3Slave``
    (:attr:`fmi_version`). The raw calls of the hot loop are :attr:`set_real`,
    :attr:`do_step` and :attr:`get_real`: ``fmi2SetReal``/``fmi2DoStep``/``fmi2GetReal``,
    or ``fmi3SetFloat64``/``fmi3DoStep``/``fmi3GetFloat64`` with their FMI 3.0 signatures
    (value counts after the values; ``fmi3DoStep``'s four out arguments).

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
        self._fmu: Any = None
        self.component: int | None = None
        self.failed = False
        self.initialized = False
        #: 2 or 3: which FMI the instance speaks (its FMU's model description says)
        self.fmi_version: int = description.fmi_version
        self._prefix = f"fmi{self.fmi_version}"
        unzipdir = description.extract()
        slave = FMU2Slave if self.fmi_version == 2 else FMU3Slave
        try:
            self._fmu = slave(guid=description.guid, unzipDirectory=str(unzipdir),
                              modelIdentifier=description.model_identifier,
                              instanceName=name)
        except Exception as exc:
            raise FMULoadError(f"FMU {name!r} ({description.path.name}): cannot load its "
                               f"binary: {exc}") from exc
        dll = self._fmu.dll
        values = [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double)]
        if self.fmi_version == 2:
            self.do_step = self._bind(dll, "fmi2DoStep", [c_void_p, c_double, c_double, c_int])
            self.set_real = self._bind(dll, "fmi2SetReal", values)
            self.get_real = self._bind(dll, "fmi2GetReal", values)
            self._callbacks: Any = fmi2CallbackFunctions()
            self._callbacks.logger = fmi2CallbackLoggerTYPE(self._on_log)
            self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
            self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
        else:
            self.do_step = self._bind(dll, "fmi3DoStep", [
                c_void_p, c_double, c_double, c_bool, POINTER(c_bool), POINTER(c_bool),
                POINTER(c_bool), POINTER(c_double)])
            self.set_real = self._bind(dll, "fmi3SetFloat64", [*values, c_size_t])
            self.get_real = self._bind(dll, "fmi3GetFloat64", [*values, c_size_t])
            self._callbacks = None  # FMU3Slave keeps its logMessage callback alive

    @staticmethod
    def _bind(dll: ctypes.CDLL, name: str, argtypes: list[Any]) -> Any:
        function = getattr(dll, name)
        function.argtypes = argtypes
        function.restype = c_int
        return function

    def function(self, what: str) -> str:
        """Name the FMI function ``what`` of this instance's version.

        Parameters
        ----------
        what : {"SetReal", "DoStep", "GetReal"}
            The hot loop's call, by its FMI 2.0 name.

        Returns
        -------
        str
            ``fmi2SetReal`` ..., or for FMI 3.0 ``fmi3SetFloat64``, ``fmi3DoStep``,
            ``fmi3GetFloat64``.
        """
        if self.fmi_version == 3:
            what = {"SetReal": "SetFloat64", "GetReal": "GetFloat64"}.get(what, what)
        return f"{self._prefix}{what}"

    def _on_log(self, env: Any, instance: bytes, status: int, category: bytes,
                message: bytes) -> None:
        text = message.decode("utf-8", "replace") if message else ""
        label = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)
        self.log.append(f"[{label}] {text.strip()}")

    def _on_log3(self, env: Any, status: int, category: bytes, message: bytes) -> None:
        self._on_log(env, b"", status, category, message)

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
            if self.fmi_version == 2:
                self._call("fmi2Instantiate", lambda: fmu.instantiate(
                    callbacks=self._callbacks, loggingOn=True))
            else:
                self._call("fmi3InstantiateCoSimulation", lambda: fmu.instantiate(
                    loggingOn=True, logMessage=self._on_log3))
        self.component = fmu.component
        self._setup(start_time, values)

    def reinitialize(self, start_time: float, values: dict[str, Any]) -> None:
        """Reset a used instance (``fmi2Reset``/``fmi3Reset``) and initialize it again.

        A new run on the same instance then starts exactly as on a fresh one, without
        loading the library or the slave again (the FMU's state, parameters included, goes
        back to its start values).
        """
        fmu = self._fmu
        if fmu is None or self.component is None or self.failed:
            raise RuntimeError(f"instance {self.name!r} cannot be reused")
        self.log.clear()
        self._call(f"{self._prefix}Reset", fmu.reset, start_time)
        self.initialized = False
        self._setup(start_time, values)

    def _setup(self, start_time: float, values: dict[str, Any]) -> None:
        """Set up the experiment, apply ``values`` in initialization mode, and leave it.

        FMI 3.0 has no ``fmi2SetupExperiment``: the start time goes to
        ``fmi3EnterInitializationMode``.
        """
        fmu = self._fmu
        assert fmu is not None
        p = self._prefix
        if self.fmi_version == 2:
            self._call("fmi2SetupExperiment",
                       lambda: fmu.setupExperiment(startTime=start_time), start_time)
            self._call("fmi2EnterInitializationMode", fmu.enterInitializationMode, start_time)
        else:
            self._call("fmi3EnterInitializationMode",
                       lambda: fmu.enterInitializationMode(startTime=start_time), start_time)
        for name, var, value in self._calls(values):
            kind = var.fmi_type or var.type
            if self.fmi_version == 2:
                kind = {"Enumeration": "Integer"}.get(kind, kind)
                setter = getattr(fmu, f"set{kind}")
                args = ([var.vr], [value])
            else:
                kind = {"Enumeration": "Int64"}.get(kind, kind)
                setter = getattr(fmu, f"set{kind}", None)
                if setter is None:
                    raise FMUCallError(self.name, f"fmi3Set{kind} ({name})", "Error",
                                       start_time, [f"twodof sets no FMI 3.0 {kind} values"])
                args = ([var.vr], list(value) if var.shape else [value])
            self._call(f"{p}Set{kind} ({name})", lambda s=setter, a=args: s(*a), start_time)
        self._call(f"{p}ExitInitializationMode", fmu.exitInitializationMode, start_time)
        self.initialized = True

    def _calls(self, values: dict[str, Any]) -> list[tuple[str, VariableInfo, Any]]:
        """Return the set calls for ``values``, FMI 3.0 array elements merged into one call.

        A whole array's value (a sequence, row-major or nested) comes first, then the
        elements given by name over it; the elements given neither way keep their start
        values from the model description.
        """
        variables = self.description.variables
        calls: list[tuple[str, VariableInfo, Any]] = []
        arrays: dict[str, list[Any]] = {}
        for name, value in values.items():
            var = variables[name]
            head = var.name if var.shape else var.array
            if head is None:
                calls.append((name, var, value))
                continue
            if head not in arrays:
                whole = variables[head]
                arrays[head] = [_typed(whole, s) for s in (whole.start or (None,) * whole.size)]
                calls.append((head, whole, arrays[head]))
            if var.shape:
                arrays[head][:] = list(flat_values(value))
        for name, value in values.items():
            var = variables[name]
            if var.array is not None:
                arrays[var.array][var.index] = value
        return calls

    def close(self) -> None:
        """Terminate (when still healthy) and free the instance; never raises.

        After ``fmi2Fatal`` (``fmi3Fatal``) the standard allows no further call to any
        instance of the FMU, so the instance is left allocated (pythonfmu 0.7 also crashes
        the process in ``fmi2FreeInstance`` after a fatal Python exception).
        """
        fmu = self._fmu
        if fmu is None:
            return
        self._fmu = None
        p = self._prefix
        if self.description.fatal:
            self._leaked.append(fmu)  # keep the callbacks alive with the instance
            self._leaked.append(self._callbacks)
            return
        try:
            if self.initialized and not self.failed:
                fmu.terminate()
        except Exception:
            self.log.append(f"[Error] {p}Terminate failed")
        try:
            if self.component is not None:
                fmu.freeInstance()
            else:
                fmu.freeLibrary()
        except Exception:
            self.log.append(f"[Error] {p}FreeInstance failed")


def flat_values(value: Any) -> list[Any]:
    """Flatten an array value (a sequence, possibly nested) in row-major order."""
    if isinstance(value, list | tuple):
        return [item for part in value for item in flat_values(part)]
    return [value]


def _typed(var: VariableInfo, text: Any) -> Any:
    """Return a start value as the model description writes it as a value of its type."""
    if text is None:
        return False if var.type == "Boolean" else "" if var.type == "String" else 0
    if not isinstance(text, str):
        return text
    if var.type == "Boolean":
        return text.strip().lower() in ("true", "1")
    if var.type == "String":
        return text
    if var.fmi_type.startswith("Float"):
        return float(text)
    return int(text)
