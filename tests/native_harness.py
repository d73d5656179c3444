"""A small fmpy harness for one FMU instance, shared by the native-FMU test files."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import fmpy
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

__all__ = ["Slave", "fmi_status"]


class Slave:
    """One instance of an FMU through fmpy's ``FMU2Slave``, logging into a list.

    It is instantiated, in initialization mode with ``parameters`` set, and initialized
    unless ``initialize`` is False (then the caller sets more and exits the mode).
    """

    def __init__(self, path: Path, tmp: Path, name: str = "inst", initialize: bool = True,
                 start_time: float = 0.0, **parameters: float):
        self.md = fmpy.read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        unzip = tmp / f"{path.parent.name}_{path.stem}_{name}"  # native and python apart
        if not unzip.exists():
            fmpy.extract(str(path), str(unzip))
        self.messages: list[tuple[int, str]] = []
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=str(unzip),
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=True)
        self.fmu.setupExperiment(startTime=start_time)
        self.fmu.enterInitializationMode()
        self.set(**parameters)
        if initialize:
            self.fmu.exitInitializationMode()

    def _log(self, env: Any, instance: bytes, status: int, category: bytes,
             message: bytes) -> None:
        self.messages.append((status, message.decode()))

    def set(self, **values: float) -> None:
        for key, value in values.items():
            if self.types[key] == "Integer":
                self.fmu.setInteger([self.vr[key]], [int(value)])
            elif self.types[key] == "Boolean":
                self.fmu.setBoolean([self.vr[key]], [bool(value)])
            else:
                self.fmu.setReal([self.vr[key]], [float(value)])

    def get(self, *names: str) -> list[float]:
        return self.fmu.getReal([self.vr[n] for n in names])

    def error(self) -> str:
        """Return the one error message in the log."""
        errors = [text for status, text in self.messages if status == 3]
        assert len(errors) == 1, self.messages
        return errors[0]

    def close(self) -> None:
        self.fmu.freeInstance()


def fmi_status(call: Callable[[], Any]) -> int:
    """Return the FMI status of a call through fmpy (which raises on error)."""
    try:
        call()
    except FMICallException as exc:
        return int(exc.status)
    return 0
