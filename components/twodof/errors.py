"""Domain exceptions. Each renders as one line that says what, where and why."""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from typing import Any

__all__ = ["ConfigError", "FMUCallError", "FMULoadError", "ResultWriteError", "RunTimeoutError",
           "TwodofError", "did_you_mean"]

_UNSET: Any = object()


def did_you_mean(word: str, choices: Iterable[str]) -> str:
    """Return ``"; did you mean 'x'?"`` for the choice closest to ``word``, or ``""``."""
    close = difflib.get_close_matches(str(word), list(choices), n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


class TwodofError(Exception):
    """Base of every error twodof raises on purpose (the CLI prints these in one line)."""


class ConfigError(TwodofError, ValueError):
    """A scenario or loop description is wrong: names the file, the key and the value.

    Parameters
    ----------
    reason : str
        Why the value is wrong.
    key : str, optional
        Dotted key path of the offending entry, e.g. ``connections[1].to``.
    value : object, optional
        The offending value.
    file : str, optional
        The file the entry came from; :meth:`in_file` adds it later.
    """

    def __init__(self, reason: str, *, key: str | None = None, value: Any = _UNSET,
                 file: str | None = None):
        self.reason = reason
        self.key = key
        self.value = value
        self.file = file
        super().__init__(str(self))

    def in_file(self, file: str, prefix: str = "") -> ConfigError:
        """Return a copy located in ``file``, with ``prefix`` added before the key."""
        key = f"{prefix}{self.key}" if self.key else (prefix.rstrip(".") or None)
        return ConfigError(self.reason, key=key, value=self.value, file=file)

    def __str__(self) -> str:
        where = []
        if self.file:
            where.append(self.file)
        if self.key is not None:
            where.append(self.key if self.value is _UNSET else f"{self.key} = {self.value!r}")
        return ": ".join([*where, self.reason])


class FMULoadError(TwodofError, OSError):
    """An FMU file is missing, unreadable, or not an FMI 2.0 co-simulation FMU."""


class FMUCallError(TwodofError, RuntimeError):
    """An FMU returned error or fatal from an FMI call.

    Attributes
    ----------
    component : str
        Name of the FMU instance in the loop.
    function : str
        FMI function that failed, e.g. ``fmi2DoStep``.
    status : str
        FMI status name (``Error``, ``Fatal``, ``Discard``).
    time : float or None
        Simulation time [s] of the call.
    log : list of str
        The FMU's last log lines.
    results : object
        Results recorded up to the last good communication point (set by the master).
    """

    def __init__(self, component: str, function: str, status: str, time: float | None,
                 log: list[str]):
        self.component = component
        self.function = function
        self.status = status
        self.time = time
        self.log = log
        self.results: Any = None
        at = "" if time is None else f" at t = {time:.9g} s"
        # the FMU's own error message says why; wrappers often add a generic fatal line
        errors = [line for line in log if line.startswith("[Error]")]
        lines = (errors or log)[-1:] if log else []
        last = ": " + " ".join(lines[0].split()) if lines else ""
        super().__init__(f"FMU {component!r}: {function} returned {status}{at}{last}")


class RunTimeoutError(TwodofError, TimeoutError):
    """A run took longer than its wall-clock limit and was stopped.

    Attributes
    ----------
    limit : float
        The limit [s of wall-clock time].
    time : float
        Simulation time [s] of the last completed communication point.
    results : object
        Results recorded up to that point (set by the master).
    """

    def __init__(self, limit: float, time: float):
        self.limit = limit
        self.time = time
        self.results: Any = None
        super().__init__(f"timed out: still running after {limit:g} s of wall-clock time, "
                         f"at t = {time:.9g} s")


class ResultWriteError(TwodofError, OSError):
    """Results could not be written (disk full, read-only, a path in the way).

    The file holds every complete block written before (a failed block is cut off), so
    what was computed so far is readable; the message names the file and the reason.

    Attributes
    ----------
    path : str
        The file or directory that could not be written.
    """

    def __init__(self, path: object, reason: str):
        self.path = str(path)
        super().__init__(f"cannot write the results to {self.path}: {reason}")
