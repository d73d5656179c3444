"""Ctrl-C at safe points: a run stops between communication steps, never inside a write.

Python raises ``KeyboardInterrupt`` wherever the main thread happens to be when SIGINT
arrives: inside a pythonfmu FMU's ``do_step`` (which pythonfmu then reports as fmi2Fatal),
or halfway through appending a block of rows to a results file (which the run's cleanup
then appends again). While :func:`deferred` is active, the first SIGINT only sets a flag;
the master checks it between blocks of ticks (:func:`check`) and stops there with a clean
``KeyboardInterrupt``, keeping the rows up to that point. A second SIGINT outside a
:func:`critical` section (a write) interrupts at once, as usual; inside one it waits for
the section to end. Only the main thread can handle signals: elsewhere (a sweep's worker
thread) these are no-ops and Ctrl-C behaves as Python's default.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

__all__ = ["check", "critical", "deferred", "requested"]


class _State:
    active = 0  # nesting depth of deferred()
    requested = False  # a SIGINT came and has not been acted on
    critical = 0  # nesting depth of critical()
    pending = False  # a second SIGINT came inside a critical section


def requested() -> bool:
    """Whether a Ctrl-C is waiting to stop the run."""
    return _State.requested


def check() -> None:
    """Raise ``KeyboardInterrupt`` here if a Ctrl-C is waiting (a safe point)."""
    if _State.requested:
        _State.requested = False
        raise KeyboardInterrupt


def _handler(signum: int, frame: FrameType | None) -> None:
    if not _State.requested:
        _State.requested = True
        sys.stderr.write("twodof: interrupted: stopping at the next communication point "
                         "(Ctrl-C again to stop at once)\n")
        return
    if _State.critical:
        _State.pending = True  # raised when the write is complete
        return
    raise KeyboardInterrupt


@contextmanager
def deferred() -> Iterator[None]:
    """Defer SIGINT to :func:`check` points for the duration (main thread only)."""
    main = threading.current_thread() is threading.main_thread()
    installed = False
    if main and _State.active == 0 and signal.getsignal(signal.SIGINT) is \
            signal.default_int_handler:
        previous = signal.signal(signal.SIGINT, _handler)
        installed = True
    _State.active += 1
    try:
        yield
    finally:
        _State.active -= 1
        if installed:
            signal.signal(signal.SIGINT, previous)
            waiting = _State.requested or _State.pending
            _State.requested = _State.pending = False
            if waiting and sys.exc_info()[0] is None:
                raise KeyboardInterrupt  # pressed during the final writes: still an interrupt


@contextmanager
def critical() -> Iterator[None]:
    """Mark a section a Ctrl-C must not cut (a block being written to a file)."""
    _State.critical += 1
    try:
        yield
    finally:
        _State.critical -= 1
        if not _State.critical and _State.pending:
            _State.pending = False
            raise KeyboardInterrupt
