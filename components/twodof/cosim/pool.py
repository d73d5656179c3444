"""FMUs kept loaded across runs: one extraction per FMU file, instances reused with reset.

A sweep runs the same loop hundreds of times with other parameters. Extracting an FMU and
loading its library and Python slave costs milliseconds each time; an :class:`InstancePool`
keeps the :class:`~twodof.cosim.fmu.FMUDescription` (and its extraction directory) of each
file and the instances of each component, and a new run resets an instance
(``fmi2Reset``) and initializes it with the new values. An instance that failed is closed
and replaced. One pool serves one thread: FMU instances are not shared between threads.
"""

from __future__ import annotations

from pathlib import Path

from twodof.cosim.extraction import resolve_fmu_path
from twodof.cosim.fmu import FMUDescription, FMUInstance

__all__ = ["InstancePool"]


class InstancePool:
    """Descriptions by FMU file and instances by (component name, FMU file)."""

    def __init__(self) -> None:
        self._descriptions: dict[Path, FMUDescription] = {}
        self._idle: dict[tuple[str, Path], FMUInstance] = {}
        self.reused = 0
        self.created = 0

    def description(self, path: Path) -> FMUDescription:
        """Return the checked description of ``path``, read (and later extracted) once.

        Raises
        ------
        FMULoadError
            If the path is a symbolic link loop, or the FMU is refused.
        """
        path = resolve_fmu_path(path)
        if path not in self._descriptions:
            self._descriptions[path] = FMUDescription(path)
        return self._descriptions[path]

    def acquire(self, description: FMUDescription, name: str) -> tuple[FMUInstance, bool]:
        """Return an instance for component ``name`` and whether it was used (reset it)."""
        instance = self._idle.pop((name, description.path.resolve()), None)
        if instance is not None:
            self.reused += 1
            return instance, True
        self.created += 1
        return FMUInstance(description, name), False

    def release(self, instance: FMUInstance) -> None:
        """Take an instance back after a run; a failed one is closed instead."""
        key = (instance.name, instance.description.path.resolve())
        if instance.failed or instance.component is None or key in self._idle:
            instance.close()
            return
        self._idle[key] = instance

    def close(self) -> None:
        """Free every idle instance and remove the extraction directories."""
        for instance in self._idle.values():
            instance.close()
        self._idle.clear()
        for description in self._descriptions.values():
            description.cleanup()
        self._descriptions.clear()
