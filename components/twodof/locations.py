r"""Where twodof finds and keeps things: shipped scenarios, built FMUs, third-party FMUs.

* **Shipped scenarios** are package data (``twodof/scenarios/*.toml`` in a wheel; the
  repository's ``scenarios/`` in a source checkout or an editable install). A scenario
  can be named by its stem: ``twodof run NAME``.
* **Built-in FMUs** come from one resolution order, the same for every command: the FMU
  directory (``--fmus DIR`` if given, else ``$TWODOF_FMU_DIR``, else the user cache
  directory ``$XDG_CACHE_HOME/twodof/<version>/fmus``, by default ``~/.cache/...`` on
  Linux, ``~/Library/Caches/...`` on macOS, ``%LOCALAPPDATA%\twodof\...`` on Windows)
  if it holds a current one, else the one the wheel carries (:func:`prebuilt_dir`), else
  one built into the FMU directory for this machine (:func:`twodof.fmu.builder.ensure_fmu`).
* **Third-party FMUs** (pinned, see :mod:`twodof.scenario.thirdparty`) are fetched into
  ``<FMU directory>/thirdparty``; a scenario names them ``thirdparty:Mass_Damper``.
"""

from __future__ import annotations

import difflib
import errno
import os
import sys
from pathlib import Path

from twodof import __version__
from twodof.errors import ConfigError

__all__ = ["PREBUILT_NAME", "SCENARIO_SUFFIX", "SSP_INPUTS", "default_fmu_dir", "find_scenario",
           "known_scenarios", "prebuilt_dir", "shipped_scenarios", "shipped_scenarios_dir",
           "study_scenarios", "user_cache_dir"]

SCENARIO_SUFFIX = ".toml"
#: What ``twodof run`` and ``check`` also read in place of a scenario (twodof.ssp.importer).
SSP_INPUTS = (".ssp", ".ssd")
_PACKAGE_DIR = Path(__file__).resolve().parent

#: File types users give by mistake where a scenario is expected, and what they are.
_NOT_SCENARIOS = {".ssp": "an SSP archive", ".fmu": "an FMU", ".ssd": "an SSP system file",
                  ".csv": "a results table", ".json": "a JSON file"}


def user_cache_dir() -> Path:
    """Return the user's cache directory for twodof (callers create it on first use).

    Returns
    -------
    Path
        ``$XDG_CACHE_HOME/twodof`` (Linux default ``~/.cache/twodof``),
        ``~/Library/Caches/twodof`` (macOS) or ``%LOCALAPPDATA%/twodof`` (Windows).
    """
    if sys.platform == "win32":
        base = os.environ.get("LOCALAPPDATA") or str(Path.home() / "AppData" / "Local")
    elif sys.platform == "darwin":
        base = str(Path.home() / "Library" / "Caches")
    else:
        base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "twodof"


def default_fmu_dir() -> Path:
    """Directory of built-in FMUs: ``$TWODOF_FMU_DIR``, else the versioned user cache.

    The version in the path keeps two installed versions of twodof from rebuilding each
    other's FMUs; within a version, a stale FMU (built from other sources) is rebuilt.
    """
    configured = os.environ.get("TWODOF_FMU_DIR")
    if configured:
        return Path(configured)
    return user_cache_dir() / __version__ / "fmus"


#: The package folder in which a wheel carries its prebuilt FMUs and tick loops.
PREBUILT_NAME = "prebuilt"


def prebuilt_dir() -> Path | None:
    """Return the FMU directory a wheel carries, or None (a source checkout has none).

    ``twodof/prebuilt/`` is laid out as an FMU directory
    (:func:`twodof.fmu.builder.fmu_file`): the FMI 2.0 pythonfmu FMUs at its top, the native
    ones (linux64, win64 and darwin64 binaries) in ``native/``, the FMI 3.0 ones the same in
    ``fmi3/``, and the master's compiled tick loop in ``kernel/<zig target>/``. The build
    backend (:mod:`twodof.build_backend`) makes them from the same sources as an on-demand
    build; every use checks them against the
    hash of the sources installed now, so a stale one is never taken.
    """
    directory = _PACKAGE_DIR / PREBUILT_NAME
    return directory if directory.is_dir() else None


def shipped_scenarios_dir() -> Path:
    """Directory of the scenarios shipped with twodof.

    Returns
    -------
    Path
        ``twodof/scenarios`` of an installed wheel, or ``scenarios/`` of the source
        checkout this package is imported from (editable install, tests).
    """
    installed = _PACKAGE_DIR / "scenarios"
    if installed.is_dir():
        return installed
    return _PACKAGE_DIR.parent.parent / "scenarios"


def shipped_scenarios() -> list[Path]:
    """List the shipped scenario files, sorted by name."""
    return sorted(shipped_scenarios_dir().glob(f"*{SCENARIO_SUFFIX}"))


def study_scenarios() -> list[Path]:
    """List the scenario files of the studies that bring their own, sorted by name.

    Studies outside twodof keep their scenarios in their own folder
    (:attr:`twodof.studies.plugin.Study.scenario_dir`); only a study's own (``<name>_*``)
    count. Loads the studies only when one is registered from outside twodof.
    """
    from twodof.studies.discovery import studies, study_names

    if not study_names(built_in=False):
        return []
    return sorted((path for study in studies().values() if study.scenario_dir is not None
                   for path in study.scenario_dir.glob(f"*{SCENARIO_SUFFIX}")
                   if study.owns(path.stem)), key=lambda p: p.stem)


def known_scenarios() -> list[Path]:
    """List the shipped scenarios and the studies' own (:func:`study_scenarios`), by name."""
    return sorted([*shipped_scenarios(), *study_scenarios()], key=lambda p: p.stem)


def find_scenario(name: str | Path, *, ssp: bool = False) -> Path:
    """Resolve a scenario argument: an existing file, else a known scenario's name.

    Parameters
    ----------
    name : str or Path
        A path to a ``.toml`` file, or the stem of a shipped scenario (``twodof list``) or
        of a study's own (:func:`study_scenarios`).
    ssp : bool
        Also accept an existing SSP archive (``.ssp``) or system structure file (``.ssd``),
        which :mod:`twodof.ssp.importer` reads (``twodof run`` and ``check`` do).

    Returns
    -------
    Path
        The scenario (or SSP) file.

    Raises
    ------
    ConfigError
        One line: the argument is an SSP (unless ``ssp``), FMU or other non-scenario file,
        or neither a file nor a shipped scenario (with the closest shipped names).
    """
    path = Path(name)
    if ssp and path.suffix.lower() in SSP_INPUTS:
        return _ssp_file(path)
    kind = _NOT_SCENARIOS.get(path.suffix.lower())
    if kind is not None:
        hint = {".ssp": "; `twodof run` and `twodof check` read SSP archives, and "
                        "`twodof import-ssp` turns one into a scenario",
                ".fmu": "; name it in a scenario's [fmus.NAME] table, or inspect it with "
                        "`twodof info`"}.get(path.suffix.lower(), "")
        raise ConfigError(f"is {kind}, not a scenario file (.toml){hint}", file=str(path))
    if path.is_file():
        return path
    if path.suffix == "" and path.parent == Path():
        shipped = shipped_scenarios_dir() / f"{path.name}{SCENARIO_SUFFIX}"
        if shipped.is_file():
            return shipped
        for own in study_scenarios():
            if own.stem == path.name:
                return own
    if path.exists():
        raise ConfigError("is not a file (a scenario is a .toml file)", file=str(path))
    _check_link(path)
    names = [p.stem for p in known_scenarios()]
    close = difflib.get_close_matches(path.stem, names, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else \
        f" (shipped: {', '.join(names)})"
    raise ConfigError(f"no such scenario file or shipped scenario{hint}", file=str(path))


def _check_link(path: Path) -> None:
    """Refuse a symbolic link to nothing or to itself, in one line."""
    if not path.is_symlink():
        return
    try:
        path.resolve(strict=True)
    except RuntimeError:  # Python < 3.13 reports a loop so
        raise ConfigError("a symbolic link loop", file=str(path)) from None
    except OSError as exc:
        reason = "a symbolic link loop" if exc.errno == errno.ELOOP else \
            "a symbolic link to nothing"
        raise ConfigError(reason, file=str(path)) from None


def _ssp_file(path: Path) -> Path:
    """Return an existing ``.ssp`` or ``.ssd`` file, or say in one line what it is."""
    if path.is_file():
        return path
    what = "an SSP archive (.ssp)" if path.suffix.lower() == ".ssp" else \
        "a system structure description (.ssd)"
    if path.exists():
        raise ConfigError(f"is not a file ({what} is one)", file=str(path))
    _check_link(path)
    raise ConfigError(f"no such file (expected {what})", file=str(path))
