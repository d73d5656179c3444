"""Result files that are never torn, mixed or half-read.

- :func:`append_block` appends a block of text whole or not at all: on a failed write
  (disk full, I/O error) the file is cut back to where the block began, and the error is
  one :class:`~twodof.errors.ResultWriteError` line naming the file.
- :func:`write_text` writes a whole file through a temporary file and a rename.
- :class:`DirectoryLock` makes a result directory the property of one run at a time: a
  second ``twodof run`` or ``sweep`` into it is refused at once, in one line naming the
  holder. The lock is an advisory ``flock`` on a file beside the directory, so the kernel
  releases it when the holder exits in any way (also ``kill -9``): no stale locks; the
  file is removed when the run ends normally.
- :func:`make_directory` creates a directory (and its parents) or says in one line which
  part of the path is in the way (a file, a symbolic link loop, a link to nothing).
- :func:`read_jsonl` reads a log of JSON lines, dropping a torn last line (the one a
  killed process was writing) and refusing damage anywhere else.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import signal
import stat
from collections.abc import Iterator
from pathlib import Path
from types import TracebackType
from typing import Any

from twodof.errors import ConfigError, ResultWriteError

try:  # POSIX
    import fcntl
except ImportError:  # pragma: no cover - Windows: msvcrt's byte-range lock instead
    fcntl = None  # type: ignore[assignment]

__all__ = ["DirectoryLock", "append_block", "directory_problem", "make_directory",
           "read_jsonl", "write_text"]


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc)


def directory_problem(path: Path | str) -> str | None:
    """Say what keeps ``path`` from being (or becoming) a directory, or None.

    The path is walked from its root: the first part that is a file, a symbolic link loop
    or a link to nothing is named. A part that does not exist yet ends the walk (it can
    be created).

    Parameters
    ----------
    path : Path or str
        A directory to be used or created.

    Returns
    -------
    str or None
        ``"/a/b is a file, not a directory"`` and the like; None if nothing is in the way.
    """
    path = Path(path).absolute()
    for part in [*reversed(path.parents), path]:
        try:
            mode = part.stat().st_mode
        except OSError as exc:
            if exc.errno == errno.ELOOP:
                return f"{part} is a symbolic link loop"
            if exc.errno == errno.ENOENT and part.is_symlink():
                return f"{part} is a symbolic link to nothing"
            if exc.errno == errno.ENOTDIR:
                continue  # reported at the part that is a file
            return None if exc.errno == errno.ENOENT else f"{part}: {_reason(exc)}"
        if not stat.S_ISDIR(mode):
            return f"{part} is a file, not a directory"
    return None


def make_directory(path: Path | str, key: str | None = None,
                   what: str = "the output directory") -> Path:
    """Create the directory ``path`` (and its parents); one line if it cannot be.

    Parameters
    ----------
    path : Path or str
        The directory.
    key : str, optional
        The option or key that named it (``--out``, ``--dest``), for the message.
    what : str
        What the directory is, for the message.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ConfigError
        ``cannot create the output directory: /a/b is a file, not a directory`` (the part
        in the way), or the system's reason (permission, read-only file system, full disk).
    """
    path = Path(path)
    problem = directory_problem(path)
    if problem is None:
        try:
            path.mkdir(parents=True, exist_ok=True)
            return path
        except OSError as exc:
            problem = directory_problem(path) or _reason(exc)
    raise ConfigError(f"cannot create {what}: {problem}", key=key,
                      value=str(path) if key else None,
                      file=None if key else str(path))


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back while a block is written (delivered right after).

    A Ctrl-C then never leaves half a line: Python runs its handler once the write is
    complete. (POSIX; elsewhere the block is cut back if an exception interrupts it.)
    """
    mask = getattr(signal, "pthread_sigmask", None)
    if mask is None:
        yield
        return
    held = {signal.SIGINT, signal.SIGTERM}
    previous = mask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        mask(signal.SIG_SETMASK, previous)


def append_block(path: Path, text: str) -> None:
    """Append ``text`` to ``path`` entirely, or leave the file as it was.

    Raises
    ------
    ResultWriteError
        The write failed; the file is truncated back to its previous length.
    """
    data = text.encode("utf-8")
    try:
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    except OSError as exc:
        raise ResultWriteError(path, _reason(exc)) from None
    try:
        start = os.lseek(fd, 0, os.SEEK_END)
        view = memoryview(data)
        try:
            with _signals_held():
                while view:
                    written = os.write(fd, view)
                    view = view[written:]
        except OSError as exc:
            with contextlib.suppress(OSError):
                os.ftruncate(fd, start)  # frees what the failed block took
            raise ResultWriteError(path, f"{_reason(exc)} (the file ends with the last "
                                         f"complete block)") from None
    finally:
        os.close(fd)


def write_text(path: Path, text: str) -> None:
    """Write ``path`` whole: a temporary file beside it, then an atomic rename.

    Raises
    ------
    ResultWriteError
        The file could not be written (the previous one, if any, is untouched).
    """
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise ResultWriteError(path, _reason(exc)) from None


class DirectoryLock:
    """Hold a result directory for one run: ``with DirectoryLock(out, "--out"): ...``.

    Parameters
    ----------
    directory : Path
        The result directory (it need not exist yet; its parent is created).
    key : str
        The option that named it, for the message (``--out``).

    Raises
    ------
    ConfigError
        Another process holds the directory (one line with its pid), or the lock file
        cannot be created.
    """

    def __init__(self, directory: Path, key: str = "--out"):
        self.directory = Path(directory)
        self.key = key
        self.path = self.directory.parent / f".{self.directory.name}.lock"
        self._fd: int | None = None

    def acquire(self) -> None:
        """Take the lock, or raise :class:`ConfigError` at once."""
        for _ in range(100):  # retried only if a holder removed the file under us
            fd = self._open()
            if fcntl is None:
                break
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                holder = os.read(fd, 64).decode("ascii", "replace").strip() or "?"
                os.close(fd)
                raise ConfigError(f"another twodof run (pid {holder}) is writing into this "
                                  f"directory; wait for it to finish or choose another",
                                  key=self.key, value=str(self.directory)) from None
            try:  # the file we locked must still be the one at the path
                same = self.path.stat().st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode("ascii"))
                break
            os.close(fd)
        self._fd = fd

    def _open(self) -> int:
        problem = directory_problem(self.path.parent)
        if problem is not None:
            raise ConfigError(f"cannot use this directory: {problem}", key=self.key,
                              value=str(self.directory))
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            return os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise ConfigError(f"cannot use this directory: {_reason(exc)}", key=self.key,
                              value=str(self.directory)) from None

    def release(self) -> None:
        """Let the directory go and remove the lock file.

        The file is removed while still locked; a process that opened it just before
        finds, after locking, that the path no longer names its file and starts over.
        """
        if self._fd is not None:
            with contextlib.suppress(OSError):
                self.path.unlink()
            if fcntl is not None:
                fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> DirectoryLock:
        self.acquire()
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.release()


def read_jsonl(path: Path) -> tuple[list[dict[str, Any]], bool]:
    """Read a JSON-lines log: its rows, and whether a torn last line was dropped.

    The last line of a log that a killed process was appending may be cut short (no line
    end, or not valid JSON): it is dropped and the file cut back to the complete lines,
    so appending continues cleanly. Damage before the last line is refused.

    Raises
    ------
    ConfigError
        A line before the last is not a JSON object (one line: file, line number).
    """
    if not path.is_file():
        return [], False
    data = path.read_bytes()
    rows: list[dict[str, Any]] = []
    offset = 0  # where the line being read starts
    lines = data.split(b"\n")
    for number, line in enumerate(lines, 1):
        last = number == len(lines) or (number == len(lines) - 1 and not lines[-1])
        ended = number < len(lines)  # a line end follows it
        if line.strip():
            try:
                row = json.loads(line)
                if not isinstance(row, dict):
                    raise ValueError("not a JSON object")
                if not ended:
                    raise ValueError("no line end")
            except ValueError as exc:
                if not last:
                    raise ConfigError(f"line {number} is damaged ({exc}); only a torn last "
                                      f"line can be dropped", file=str(path)) from None
                try:
                    os.truncate(path, offset)  # appending continues after the good lines
                except OSError as err:
                    raise ResultWriteError(path, _reason(err)) from None
                return rows, True
            rows.append(row)
        offset += len(line) + 1
    return rows, False
