"""An FMU file written reproducibly: sorted entries, fixed dates, one mode, atomic appearance.

Both builders (:mod:`twodof.fmu.builder` for pythonfmu, :mod:`twodof.fmu.native_builder`
for C) write their archives here, and record what an FMU was built from in
:data:`BUILD_INFO_ENTRY`; neither imports the other for it.
"""

from __future__ import annotations

import io
import os
import tempfile
import zipfile
from pathlib import Path

__all__ = ["BUILD_INFO_ENTRY", "NEW_FILE_MODE", "write_fmu_archive", "write_fmu_archive_bytes"]

#: Where every built FMU records what it was built from (model, version, runtime hash).
BUILD_INFO_ENTRY = "resources/twodof_fmu.json"

_FIXED_DATE = (2020, 1, 1, 0, 0, 0)


def write_fmu_archive(entries: dict[str, bytes], dest: Path) -> None:
    """Write ``entries`` (archive name → content) as the FMU ``dest``, reproducibly.

    Entries are written in sorted order, deflated, with a fixed timestamp and mode 0644, so
    the same entries always give the same bytes. The file appears atomically.

    Parameters
    ----------
    entries : dict of str to bytes
        The archive's files, by path inside the archive.
    dest : Path
        The ``.fmu`` file to write (its directory must exist).
    """
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as zf:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=_FIXED_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, entries[name])
    # a unique temporary name, then an atomic rename: processes building the same FMU at
    # once (sweep workers) write identical bytes and never see a half-written file
    write_fmu_archive_bytes(buffer.getvalue(), dest)


def _file_mode() -> int:
    """Mode of a new file under the user's umask (what ``open`` would give, not 0600)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


#: Read once, at import: reading the umask sets it for an instant, which must not happen
#: while a build's threads start compilers.
_FILE_MODE = _file_mode()
#: The mode a new output file gets: what ``open`` would give under the user's umask.
NEW_FILE_MODE = _FILE_MODE


def write_fmu_archive_bytes(data: bytes, dest: Path) -> None:
    """Write an FMU's bytes to ``dest`` atomically (a unique temporary name, then rename)."""
    fd, tmp = tempfile.mkstemp(prefix=f".{dest.stem}.", suffix=".fmu.tmp", dir=dest.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        Path(tmp).chmod(_FILE_MODE)
        Path(tmp).replace(dest)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
