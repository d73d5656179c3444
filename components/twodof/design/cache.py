"""A disk cache of designs and analyses: each is computed once per machine for its inputs.

A named design (:mod:`twodof.design.named_designs`, or a study's) is a pure function of its
options, but
some take seconds (the arm's synthesized K2: about 8 s of CPU), and every process that
loads a scenario used to compute them again. Here each result is kept as one JSON file in
``<user cache>/<version>/designs/`` (:func:`twodof.locations.user_cache_dir`), keyed by

* the design's name and its options (as canonical JSON), and
* a digest of the code that computes it: every module of ``twodof/design`` and
  ``twodof/models``, ``twodof/results/metrics.py``, every module of the folder that defines the
  design (a study's folder), and the versions of numpy, scipy, python-control and slycot,

so an edited design, a changed model or another library version never reads an old
result. Writes are atomic (a temporary file, then a rename), so processes that compute the
same design at once (sweep workers, test workers) leave one whole file.

A study's loop analysis (``[analysis] kind``, :class:`twodof.studies.plugin.AnalysisKind`)
is kept the same way (:func:`load_object`, :func:`store_object`), keyed by the case's
components, their parameter values and periods (the inputs it reads) and the code of the
study's folder, as a pickle of its result: its figures hold complex arrays that JSON cannot
spell. Only twodof writes these files, and a file is read only under the name its inputs
and the current code give, so an older result is never unpickled. The cache only
saves time: an unreadable, damaged or foreign file is ignored and the design computed, and
a directory that cannot be written is skipped in silence. ``twodof cache info`` and
``twodof cache clear`` show and empty it; ``$TWODOF_DESIGN_CACHE`` names another directory
for it, or turns it off with ``off``.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import pickle
import tempfile
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

from twodof import __version__
from twodof.locations import user_cache_dir

__all__ = ["CACHE_ENV", "CacheInfo", "cache_dir", "clear", "code_digest", "info", "load",
           "load_object", "store", "store_object"]

#: ``$TWODOF_DESIGN_CACHE``: a directory for the cache, or ``off`` (compute every design
#: afresh and keep nothing).
CACHE_ENV = "TWODOF_DESIGN_CACHE"
_OFF = ("off", "0", "no", "false")
#: The layout of a cache file; a change makes every older file foreign.
_FORMAT = 2  # 2: values as [name, value] pairs, in the design's order
_PACKAGE = Path(__file__).resolve().parent.parent
#: Libraries whose numerics a design's result depends on.
_LIBRARIES = ("numpy", "scipy", "control", "slycot")


def enabled() -> bool:
    """Whether designs are cached on disk (not ``$TWODOF_DESIGN_CACHE=off``)."""
    return os.environ.get(CACHE_ENV, "").strip().lower() not in _OFF


def cache_dir() -> Path:
    """Return the directory of the cached designs (created on first store).

    ``$TWODOF_DESIGN_CACHE`` if it names a directory, else ``<user cache>/<version>/designs``.
    """
    configured = os.environ.get(CACHE_ENV, "").strip()
    if configured and configured.lower() not in _OFF:
        return Path(configured)
    return user_cache_dir() / __version__ / "designs"


@functools.cache
def code_digest(source: Path | None = None) -> str:
    """Digest of everything a design's result depends on besides its options.

    Parameters
    ----------
    source : Path, optional
        The folder of the module that defines the design; its ``*.py`` files (and those
        of its subfolders) count too.

    Returns
    -------
    str
        SHA-256 (hex) over the cache format, the twodof version, the source of every
        module of ``twodof/design`` and ``twodof/models``, of ``twodof/results/metrics.py`` and of
        ``source``, and the installed versions of numpy, scipy, python-control and slycot.
    """
    digest = hashlib.sha256(f"{_FORMAT}\0{__version__}".encode())
    files = [*(_PACKAGE / "design").glob("*.py"), *(_PACKAGE / "models").glob("*.py"),
             _PACKAGE / "results" / "metrics.py"]
    if source is not None:
        files += source.rglob("*.py")
    for path in sorted(set(files)):
        # named relative to twodof (or to the design's folder), so that every install of
        # one version shares the cache
        root = _PACKAGE if path.is_relative_to(_PACKAGE) else (source or path.parent)
        digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes())
    for library in _LIBRARIES:
        try:
            version = metadata.version(library)
        except metadata.PackageNotFoundError:
            version = "-"
        digest.update(f"{library}={version}\0".encode())
    return digest.hexdigest()


def _file(name: str, options_json: str, source: Path | None, suffix: str = ".json") -> Path:
    key = hashlib.sha256(f"{name}\0{options_json}\0{code_digest(source)}".encode()
                         ).hexdigest()
    return cache_dir() / f"{name}-{key[:32]}{suffix}"


def _write_atomically(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        Path(tmp).replace(path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load(name: str, options_json: str, source: Path | None = None) -> dict[str, Any] | None:
    """Return the cached result of design ``name`` with these options, or None.

    Parameters
    ----------
    name : str
        The design's name.
    options_json : str
        Its options as canonical JSON (sorted keys), as the registry keys them.
    source : Path, optional
        The folder of the module that defines it (:func:`code_digest`).

    Returns
    -------
    dict or None
        The parameter values, as the design returned them (JSON keeps ints and floats
        apart, and a float's digits exactly); None when missing, off, or unreadable.
    """
    if not enabled():
        return None
    try:
        record = json.loads(_file(name, options_json, source).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not (isinstance(record, dict) and record.get("design") == name
            and record.get("options") == options_json and record.get("code") == code_digest(source)
            and isinstance(record.get("values"), list)):
        return None
    try:  # in the order the design gave them (an SSD lists parameters in that order)
        return {str(name): value for name, value in record["values"]}
    except (TypeError, ValueError):
        return None


def store(name: str, options_json: str, values: dict[str, Any],
          source: Path | None = None) -> None:
    """Keep a design's result (atomically); say nothing when it cannot be kept.

    Parameters
    ----------
    name, options_json : str
        As for :func:`load`.
    source : Path, optional
        As for :func:`load`.
    values : dict
        The parameter values; kept only if JSON spells each exactly (numbers, strings,
        booleans and lists of them), so a load gives back what the design gave.
    """
    if not enabled():
        return
    record = {"design": name, "options": options_json, "code": code_digest(source),
              "source": None if source is None else str(source),
              "values": [[name, value] for name, value in values.items()]}
    try:
        text = json.dumps(record, sort_keys=True, allow_nan=True)
        kept = {name: value for name, value in json.loads(text)["values"]}
        if kept != values or list(kept) != list(values):  # a value JSON cannot spell exactly
            return
        _write_atomically(_file(name, options_json, source), text.encode("utf-8"))
    except (OSError, TypeError, ValueError):
        return


def load_object(name: str, key_json: str, source: Path | None = None) -> Any | None:
    """Return a kept analysis result, or None (missing, off, unreadable, or other code).

    Parameters
    ----------
    name : str
        What computed it (``analysis.<kind>``).
    key_json : str
        Its inputs as canonical JSON.
    source : Path, optional
        The folder of the code that computed it (:func:`code_digest`).
    """
    if not enabled():
        return None
    try:
        header, value = pickle.loads(_file(name, key_json, source, ".pickle").read_bytes())
    except Exception:  # missing, torn, or of classes that no longer load: compute again
        return None
    if header != {"name": name, "key": key_json, "code": code_digest(source),
                  "source": None if source is None else str(source)}:
        return None
    return value


def store_object(name: str, key_json: str, value: Any, source: Path | None = None) -> None:
    """Keep an analysis result (atomically, pickled); say nothing when it cannot be kept."""
    if not enabled():
        return
    header = {"name": name, "key": key_json, "code": code_digest(source),
              "source": None if source is None else str(source)}
    try:
        data = pickle.dumps((header, value), protocol=pickle.HIGHEST_PROTOCOL)
        _write_atomically(_file(name, key_json, source, ".pickle"), data)
    except (OSError, pickle.PicklingError, TypeError, AttributeError):
        return


@dataclass(frozen=True)
class CacheInfo:
    """What the design cache holds: its directory, and its files' count and bytes."""

    directory: Path
    files: int
    size: int
    current: int


def _entries() -> list[Path]:
    directory = cache_dir()
    if not directory.is_dir():
        return []
    return sorted([*directory.glob("*.json"), *directory.glob("*.pickle")])


def _header(path: Path) -> dict[str, Any]:
    if path.suffix == ".pickle":
        header, _ = pickle.loads(path.read_bytes())
        return dict(header)
    return dict(json.loads(path.read_text(encoding="utf-8")))


def info() -> CacheInfo:
    """Return the design cache's directory, file count, size [bytes] and current files."""
    files = _entries()
    current = 0
    for path in files:
        try:
            record = _header(path)
            source = record.get("source")
            folder = Path(source) if isinstance(source, str) and Path(source).is_dir() else None
            current += record.get("code") == code_digest(folder)
        except Exception:  # unreadable: not current
            continue
    return CacheInfo(cache_dir(), len(files), sum(p.stat().st_size for p in files), current)


def clear() -> int:
    """Remove every cached design; return how many files were removed."""
    removed = 0
    for path in _entries():
        try:
            path.unlink()
            removed += 1
        except FileNotFoundError:
            continue
    return removed
