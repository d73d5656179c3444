"""Checking and extracting FMU archives, and removing the extractions on every exit path.

Bounded extraction: an archive whose entries hold more than :func:`extraction_limits`
allows (2 GiB uncompressed and 20 000 entries unless ``TWODOF_MAX_FMU_BYTES`` or
``TWODOF_MAX_FMU_ENTRIES`` say otherwise) is refused before anything is extracted, and the
extraction itself counts the bytes it writes, member by member in chunks, and stops at the
first member that inflates beyond its declared size or takes the total beyond the limit
(the file may also have changed since it was checked).

Where extractions live, and how they go away: each extraction is a directory
``<pid>-<pid namespace>-<random>`` under one per-user root, :func:`extraction_root`
(``$TMPDIR/twodof-extract-<uid>``, mode 0700). It is removed by
:meth:`FMUDescription.cleanup`; whatever a process still holds is removed when it ends:

- normal exit and uncaught exceptions: an :mod:`atexit` hook, and a
  :class:`multiprocessing.util.Finalize` for worker processes, which a ``fork`` start
  method ends with ``os._exit`` after running those finalizers (``spawn`` workers, which
  twodof's process pools use, end through ``sys.exit`` and run the atexit hook);
- SIGTERM: if, when this process first extracts an FMU, its SIGTERM disposition is the
  default one (the process would just die) and this is the main thread, a handler is
  installed that removes the directories, restores the default disposition and sends
  SIGTERM to the process again, so it still dies of SIGTERM and a parent (a process pool,
  a shell, a batch system) sees exactly what it saw before. A handler installed before
  (Dask's, the application's) is never replaced or wrapped: it decides how the process
  ends, and an orderly exit runs the atexit hook. A handler installed later replaces ours.
  Python runs the handler between bytecodes of the main thread, so a process stuck in a
  long native call is cleaned when the call returns, or, if it is killed first, as below;
- SIGKILL, a crash, a power cut: nothing runs in the process. Instead, every new
  extraction first removes the directories in the root whose process no longer exists
  (same pid namespace only: a container sharing /tmp has other pids). Lock-free: a stale
  directory is first renamed to a name carrying the sweeping process's pid — between
  processes sweeping at once exactly one rename succeeds — and then deleted; a sweeper
  killed halfway leaves a directory under its own, now dead, pid for the next sweep.
"""

import atexit
import errno
import os
import re
import secrets
import shutil
import signal
import stat
import tempfile
import threading
import zipfile
import zlib
from contextlib import suppress
from fractions import Fraction
from pathlib import Path
from types import FrameType
from typing import IO

from twodof.errors import FMULoadError

__all__ = ["DEFAULT_MAX_FMU_BYTES", "DEFAULT_MAX_FMU_ENTRIES", "MAX_BYTES_VARIABLE",
           "MAX_ENTRIES_VARIABLE", "OWN_DIRS", "check_declared", "check_entry_name", "check_file",
           "copy_bounded", "escapes_extraction", "extract_archive", "extraction_limits",
           "extraction_root", "new_extraction_dir", "one_line", "remove_path",
           "resolve_fmu_path"]

#: environment variables overriding the extraction limits
MAX_BYTES_VARIABLE = "TWODOF_MAX_FMU_BYTES"
MAX_ENTRIES_VARIABLE = "TWODOF_MAX_FMU_ENTRIES"
#: most uncompressed bytes an FMU archive may hold (all entries together)
DEFAULT_MAX_FMU_BYTES = 2 << 30
#: most entries an FMU archive may have
DEFAULT_MAX_FMU_ENTRIES = 20_000

_UNITS = {"": 1, "b": 1, "kib": 1 << 10, "mib": 1 << 20, "gib": 1 << 30, "tib": 1 << 40}
_AMOUNT_RE = re.compile(r"\s*(\d+(?:\.\d+)?)\s*([A-Za-z]*)\s*")
_CHUNK = 1 << 20


def escapes_extraction(name: str) -> bool:
    """Whether a zip entry would land outside the directory it is extracted into.

    Absolute paths, ``..`` components and drive letters, with either slash.
    """
    parts = Path(name.replace("\\", "/")).parts
    return name.startswith(("/", "\\")) or ".." in parts or name[1:2] == ":"


def one_line(exc: BaseException) -> str:
    """Return an exception as one line of text."""
    return " ".join(str(exc).split()) or type(exc).__name__


# -- limits ----------------------------------------------------------------------------------

def extraction_limits() -> tuple[int, int]:
    """Return the most uncompressed bytes and the most entries an FMU archive may have.

    ``TWODOF_MAX_FMU_BYTES`` (bytes, or with a binary unit: ``512MiB``, ``4GiB``) and
    ``TWODOF_MAX_FMU_ENTRIES`` override the defaults, :data:`DEFAULT_MAX_FMU_BYTES` and
    :data:`DEFAULT_MAX_FMU_ENTRIES`; they are read at every check.

    Returns
    -------
    tuple of int
        The limits in bytes and in entries.

    Raises
    ------
    FMULoadError
        If a variable is set to anything but a positive amount.
    """
    return (_limit(MAX_BYTES_VARIABLE, DEFAULT_MAX_FMU_BYTES, sizes=True),
            _limit(MAX_ENTRIES_VARIABLE, DEFAULT_MAX_FMU_ENTRIES, sizes=False))


def _limit(variable: str, default: int, *, sizes: bool) -> int:
    raw = os.environ.get(variable, "")
    if not raw.strip():
        return default
    value = 0
    match = _AMOUNT_RE.fullmatch(raw)
    if match is not None:
        number, unit = match.groups()
        scale = _UNITS.get(unit.lower()) if sizes else (1 if not unit else None)
        if scale is not None and (scale > 1 or "." not in number):
            value = int(Fraction(number) * scale)
    if value <= 0:
        what = ("a positive number of bytes (e.g. 2147483648 or 2GiB)" if sizes
                else "a positive whole number of archive entries (e.g. 20000)")
        raise FMULoadError(f"environment variable {variable} = {raw!r} is not {what}")
    return value


def _human(n: int) -> str:
    for unit in ("TiB", "GiB", "MiB", "KiB"):
        scale = _UNITS[unit.lower()]
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{n} B"


def _amounts(n: int, limit: int) -> tuple[str, str]:
    """Format both amounts readably, exactly when rounding would make them look equal."""
    a, b = _human(n), _human(limit)
    return (a, b) if a != b else (f"{n} bytes", f"{limit} bytes")


def check_declared(path: Path, infos: list[zipfile.ZipInfo], max_bytes: int,
                    max_entries: int) -> None:
    """Refuse an archive whose central directory declares too many entries or bytes."""
    if len(infos) > max_entries:
        raise FMULoadError(f"{path}: the archive has {len(infos)} entries, more than the "
                           f"{max_entries} allowed ({MAX_ENTRIES_VARIABLE}); refusing to "
                           f"extract it")
    total = sum(info.file_size for info in infos)
    if total > max_bytes:
        have, allowed = _amounts(total, max_bytes)
        raise FMULoadError(f"{path}: the archive holds {have} uncompressed in {len(infos)} "
                           f"entries, more than the {allowed} allowed ({MAX_BYTES_VARIABLE}); "
                           f"refusing to extract it")


def check_entry_name(path: Path, name: str) -> None:
    """Refuse an archive entry that would land outside the extraction directory."""
    if escapes_extraction(name):
        raise FMULoadError(f"{path}: archive entry {name!r} would escape the extraction "
                           f"directory; refusing the FMU")
    if "\\" in name or ":" in name or "\0" in name:
        raise FMULoadError(f"{path}: archive entry {name!r} is not a portable path (FMU "
                           f"archives use '/' and no ':'); refusing the FMU")


def copy_bounded(source: IO[bytes], sink: IO[bytes], path: Path, name: str, declared: int,
                  budget: int) -> int:
    """Copy one archive member in chunks and return the number of bytes written.

    Parameters
    ----------
    source, sink : file
        The member, opened for reading, and the file it is extracted to.
    path : Path
        The FMU (for the messages).
    name : str
        The member's name in the archive.
    declared : int
        The member's uncompressed size according to the archive [bytes].
    budget : int
        Bytes the whole extraction may still write.

    Returns
    -------
    int
        Bytes written.

    Raises
    ------
    FMULoadError
        At the first chunk that takes the member beyond ``declared`` or the extraction
        beyond ``budget``; nothing of that chunk is written.
    """
    written = 0
    while chunk := source.read(_CHUNK):
        written += len(chunk)
        if written > declared:
            raise FMULoadError(f"{path}: archive entry {name!r} inflates beyond the "
                               f"{declared} bytes its header declares; refusing the FMU")
        if written > budget:
            raise FMULoadError(f"{path}: extracting archive entry {name!r} passed the "
                               f"{MAX_BYTES_VARIABLE} limit; refusing the FMU")
        sink.write(chunk)
    return written


def extract_archive(path: Path, target: Path) -> bytes:
    """Extract ``path`` into ``target`` within the limits; return its model description."""
    max_bytes, max_entries = extraction_limits()
    try:
        with zipfile.ZipFile(path) as archive:
            infos = archive.infolist()
            check_declared(path, infos, max_bytes, max_entries)
            total = 0
            for info in infos:
                name = info.filename
                check_entry_name(path, name)
                parts = [part for part in name.split("/") if part not in ("", ".")]
                if not parts:
                    continue
                dest = target.joinpath(*parts)
                if info.is_dir():
                    dest.mkdir(parents=True, exist_ok=True)
                    continue
                dest.parent.mkdir(parents=True, exist_ok=True)
                try:
                    with archive.open(info) as source, dest.open("wb") as sink:
                        total += copy_bounded(source, sink, path, name, info.file_size,
                                               max_bytes - total)
                except (zipfile.BadZipFile, zlib.error, EOFError) as exc:
                    raise FMULoadError(f"{path}: archive entry {name!r} does not match its "
                                       f"header ({one_line(exc)}); refusing the FMU"
                                       ) from exc
            return (target / "modelDescription.xml").read_bytes()
    except FMULoadError:
        raise
    except (zipfile.BadZipFile, OSError, EOFError, RuntimeError, NotImplementedError,
            ValueError) as exc:
        raise FMULoadError(f"{path}: cannot extract: {one_line(exc)}") from exc


# -- where extractions live --------------------------------------------------------------

def _user_tag() -> str:
    getuid = getattr(os, "getuid", None)
    if getuid is not None:
        return str(getuid())
    import getpass

    try:
        name = getpass.getuser()
    except Exception:  # no user name at all (getpass raises OSError, KeyError, ...)
        name = "user"
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name) or "user"


def extraction_root() -> Path:
    """Return the per-user directory FMUs are extracted under.

    ``<temporary directory>/twodof-extract-<uid>`` (:func:`tempfile.gettempdir`, which
    follows ``TMPDIR``). Each extraction is a directory ``<pid>-<pid namespace>-<random>``
    in it.
    """
    return Path(tempfile.gettempdir()) / f"twodof-extract-{_user_tag()}"


def _namespace() -> str:
    """Return the identity of this process's pid namespace (``0`` where unknown)."""
    try:
        link = str(Path("/proc/self/ns/pid").readlink())  # e.g. "pid:[4026531836]"
    except OSError:
        return "0"
    digits = re.sub(r"\D", "", link)
    return digits or "0"


_NAMESPACE = _namespace()
_ENTRY_RE = re.compile(r"(\d+)-(\d+)-")


def _own_prefix() -> str:
    return f"{os.getpid()}-{_NAMESPACE}-"


def _own_root() -> Path:
    """Create (or check) :func:`extraction_root`: a directory of this user, mode 0700."""
    root = extraction_root()
    getuid = getattr(os, "getuid", None)
    try:
        root.mkdir(mode=0o700, exist_ok=True)
        info = root.lstat()
        mine = stat.S_ISDIR(info.st_mode) and (getuid is None or info.st_uid == getuid())
        if mine and getuid is not None and info.st_mode & 0o077:
            root.chmod(0o700)
    except OSError as exc:
        raise FMULoadError(f"cannot create {root}, where FMUs are extracted: "
                           f"{exc.strerror or one_line(exc)}") from exc
    if not mine:
        raise FMULoadError(f"{root}, where FMUs are extracted, is not a directory of yours; "
                           f"remove it or point TMPDIR elsewhere")
    return root


def _pid_alive(pid: int) -> bool:
    """Tell whether process ``pid`` exists (True when that cannot be known)."""
    if os.name != "posix":
        return True  # os.kill would terminate it on Windows: never sweep there
    if pid <= 0:
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (OverflowError, ValueError):
        return False  # no such pid can exist
    except OSError:
        return True  # EPERM: it exists, as someone else
    return True


def remove_path(path: Path) -> None:
    """Remove a directory tree, a file or a link; never raises."""
    try:
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink()
    except OSError:
        pass


def _remove_stale(root: Path) -> None:
    """Remove the extraction directories in ``root`` whose process is gone (lock-free).

    A directory is stale when its name's pid does not exist in this pid namespace. It is
    renamed to a name of this process first — of several processes sweeping at once, one
    rename succeeds and the others find nothing — then removed. The listing is read before
    any pid is checked, so a directory created by a live process is never taken for stale.
    """
    try:
        entries = list(root.iterdir())
    except OSError:
        return
    me = os.getpid()
    for entry in entries:
        match = _ENTRY_RE.match(entry.name)
        if match is None or match.group(2) != _NAMESPACE:
            continue
        pid = int(match.group(1))
        if pid == me or _pid_alive(pid):
            continue
        doomed = root / f"{_own_prefix()}stale-{secrets.token_hex(8)}"
        try:
            entry.rename(doomed)
        except OSError:
            continue  # another process took it first, or it is gone
        remove_path(doomed)


#: extraction directories this process created and has not removed yet
OWN_DIRS: set[Path] = set()
#: the extraction roots this process used (the temporary directory may change)
_OWN_ROOTS: set[Path] = set()
_HOOKED_PID = 0


def _remove_own_dirs() -> None:
    """Remove every extraction directory of this process (the exit paths run this)."""
    prefix = _own_prefix()
    for path in list(OWN_DIRS):
        if path.name.startswith(prefix):  # a forked child leaves its parent's alone
            remove_path(path)
            OWN_DIRS.discard(path)
    for root in list(_OWN_ROOTS):
        try:
            entries = list(root.iterdir())
        except OSError:
            continue
        for entry in entries:  # a sweep's renamed directories, an extraction cut short
            if entry.name.startswith(prefix):
                remove_path(entry)


def _on_sigterm(signum: int, frame: FrameType | None) -> None:
    """Remove this process's extraction directories, then die of the signal as before."""
    with suppress(Exception):  # whatever happens, the process dies of the signal below
        _remove_own_dirs()
    signal.signal(signum, signal.SIG_DFL)
    os.kill(os.getpid(), signum)


def _hook_exits() -> None:
    """Have this process remove its extractions however it ends (once per process)."""
    global _HOOKED_PID
    if os.getpid() == _HOOKED_PID:
        return
    _HOOKED_PID = os.getpid()
    atexit.register(_remove_own_dirs)
    import multiprocessing.util

    multiprocessing.util.Finalize(None, _remove_own_dirs, exitpriority=0)
    if os.name != "posix" or threading.current_thread() is not threading.main_thread():
        return
    try:
        if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
            signal.signal(signal.SIGTERM, _on_sigterm)
    except (ValueError, OSError):  # not the main interpreter, or no signals here
        pass


def new_extraction_dir() -> Path:
    """Create this process's next extraction directory (after sweeping stale ones)."""
    root = _own_root()
    _OWN_ROOTS.add(root)
    _remove_stale(root)
    _hook_exits()
    target = Path(tempfile.mkdtemp(prefix=_own_prefix(), dir=root))
    OWN_DIRS.add(target)
    return target


def resolve_fmu_path(path: Path | str) -> Path:
    """Return ``path`` made absolute with its symbolic links resolved.

    Raises
    ------
    FMULoadError
        If the links form a loop, or the path cannot be resolved.
    """
    try:
        return Path(path).resolve()
    except RuntimeError as exc:  # Python 3.11 raises RuntimeError on a loop
        raise FMULoadError(f"{path}: the FMU path is a symbolic link loop") from exc
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise FMULoadError(f"{path}: the FMU path is a symbolic link loop") from exc
        raise FMULoadError(f"{path}: cannot resolve the FMU path: "
                           f"{exc.strerror or one_line(exc)}") from exc


def check_file(path: Path) -> None:
    """Refuse a path that is not a regular file: missing, a loop, a directory, a device."""
    try:
        info = path.stat()
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise FMULoadError(f"{path}: the FMU path is a symbolic link loop") from None
        if exc.errno in (errno.ENOENT, errno.ENOTDIR):
            dangling = " (a dangling symbolic link)" if path.is_symlink() else ""
            raise FMULoadError(f"no such FMU file: {path}{dangling}") from None
        raise FMULoadError(f"{path}: cannot read the FMU file: "
                           f"{exc.strerror or one_line(exc)}") from None
    if stat.S_ISDIR(info.st_mode):
        raise FMULoadError(f"{path} is a directory, not an FMU file (an FMU is a .fmu zip "
                           f"archive)")
    if not stat.S_ISREG(info.st_mode):
        raise FMULoadError(f"{path} is not a regular file (an FMU is a .fmu zip archive)")
