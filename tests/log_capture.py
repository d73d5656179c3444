"""Collect the warnings twodof logs (the CLI may have stopped the logger's propagation)."""

from __future__ import annotations

import logging
from collections.abc import Iterator
from contextlib import contextmanager


class _Collect(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


@contextmanager
def twodof_warnings() -> Iterator[list[str]]:
    """Yield the list that receives every warning of the ``twodof`` logger meanwhile."""
    log = logging.getLogger("twodof")
    collect = _Collect()
    log.addHandler(collect)
    try:
        yield collect.messages
    finally:
        log.removeHandler(collect)
