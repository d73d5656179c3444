"""Loading FMI 2.0 co-simulation FMUs with fmpy, and the raw FMI calls of the hot path.

fmpy reads the model description, extracts the archive, loads the shared library and
instantiates the slave. For stepping, the master calls the library's ``fmi2SetReal``,
``fmi2DoStep`` and ``fmi2GetReal`` directly with pre-allocated ctypes arrays: fmpy's
convenience wrappers (``setReal(list)``, ``doStep``) allocate arrays and check status in
Python on every call: about 1 µs per call, 30 % of a closed-loop step with pythonfmu FMUs
(``benchmarks/bench_step_loop.py``).
"""

from __future__ import annotations

import ctypes
import shutil
import sys
import tempfile
import zipfile
from collections import deque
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

from twodof.cosim.units import UnitDefinition, unit_definitions
from twodof.errors import FMUCallError, FMULoadError

__all__ = ["STATUS_NAMES", "FMUDescription", "FMUInstance", "VariableInfo",
           "escapes_extraction"]

STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
_LOG_LINES = 50


def escapes_extraction(name: str) -> bool:
    """Whether a zip entry would land outside the directory it is extracted into.

    Absolute paths, ``..`` components and drive letters, with either slash.
    """
    parts = Path(name.replace("\\", "/")).parts
    return name.startswith(("/", "\\")) or ".." in parts or name[1:2] == ":"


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


class FMUDescription:
    """A checked FMI 2.0 co-simulation FMU on disk, with its variables by name.

    Parameters
    ----------
    path : Path
        The ``.fmu`` file.

    Raises
    ------
    FMULoadError
        If the file is missing, not a zip archive, has no ``modelDescription.xml``, is not
        FMI 2.0, or does not support co-simulation.
    """

    def __init__(self, path: Path):
        self.path = Path(path)
        if not self.path.is_file():
            raise FMULoadError(f"no such FMU file: {self.path}")
        if not zipfile.is_zipfile(self.path):
            raise FMULoadError(f"{self.path} is not an FMU (not a zip archive)")
        with zipfile.ZipFile(self.path) as archive:
            for name in archive.namelist():
                if escapes_extraction(name):
                    raise FMULoadError(f"{self.path}: archive entry {name!r} would escape the "
                                       f"extraction directory; refusing the FMU")
            if "modelDescription.xml" not in archive.namelist():
                raise FMULoadError(f"{self.path} is not an FMU (no modelDescription.xml in "
                                   f"the archive)")
        try:
            md = fmpy.read_model_description(str(self.path), validate=False)
        except Exception as exc:  # fmpy raises bare Exceptions with useful text
            raise FMULoadError(f"{self.path}: cannot read modelDescription.xml: {exc}") from exc
        if md.fmiVersion != "2.0":
            raise FMULoadError(f"{self.path} is an FMI {md.fmiVersion} FMU; twodof runs FMI 2.0")
        if md.coSimulation is None:
            raise FMULoadError(f"{self.path} does not support co-simulation "
                               f"(Model Exchange only)")
        self.model_description = md
        self.model_identifier: str = md.coSimulation.modelIdentifier
        self.guid: str = md.guid
        self.variables: dict[str, VariableInfo] = {
            v.name: VariableInfo(v.name, v.valueReference, v.type, v.causality, v.variability,
                                 v.unit or (v.declaredType.unit if v.declaredType else None),
                                 v.start)
            for v in md.modelVariables
        }
        #: the units the FMU defines, by name (deg, rpm, ...)
        self.units: dict[str, UnitDefinition] = unit_definitions(md.unitDefinitions)
        self._unzipdir: Path | None = None
        #: set when an instance returned fmi2Fatal: FMI 2.0 then forbids any further call
        #: to any instance of this FMU
        self.fatal = False

    def extract(self) -> Path:
        """Extract the FMU once into a temporary directory and return it."""
        if self._unzipdir is None:
            target = Path(tempfile.mkdtemp(prefix=f"twodof_{self.model_identifier}_"))
            try:
                fmpy.extract(str(self.path), str(target))
            except Exception as exc:
                shutil.rmtree(target, ignore_errors=True)
                raise FMULoadError(f"{self.path}: cannot extract: {exc}") from exc
            self._unzipdir = target
        return self._unzipdir

    def cleanup(self) -> None:
        """Remove the extraction directory, and the ``sys.path`` entries inside it.

        The one place an extraction is undone: pythonfmu puts each instance's resources
        directory on ``sys.path``, which must not outlive the files.
        """
        if self._unzipdir is not None:
            prefix = str(self._unzipdir)
            sys.path[:] = [p for p in sys.path if not p.startswith(prefix)]
            shutil.rmtree(self._unzipdir, ignore_errors=True)
            self._unzipdir = None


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
