"""The PEP 517 build backend of twodof: setuptools, and every built-in FMU inside the wheel.

``pyproject.toml`` names this module as its backend (``backend-path = ["components"]``).
Source distributions and editable installs are setuptools' own. A wheel is setuptools'
wheel with ``twodof/prebuilt/`` added (:func:`twodof.locations.prebuilt_dir`): both
backends of every built-in FMU, the native ones for linux64, win64 and darwin64, and the
master's compiled tick loop for each platform of
:data:`twodof.cosim.kernel.KERNEL_TARGETS`, built here from the sources being packed. So a
user of the wheel never compiles, and needs no compiler.

Building them takes the FMU toolchain, which :func:`get_requires_for_build_wheel` asks pip
for: numpy, pythonfmu and fmpy (the FMI headers) as the core install pins them, and the
``build`` extra (zig). ``$TWODOF_WHEEL_REUSE`` may name an FMU directory whose current
FMUs (all three platforms) are copied instead of compiled, checked by the hash of their
sources as at run time (the test suite builds its FMUs once and packs those).

This module imports setuptools and nothing of twodof's numerics until a wheel is built.
"""

from __future__ import annotations

import base64
import hashlib
import os
import shutil
import sys
import tempfile
import tomllib
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from setuptools import build_meta as _setuptools

__all__ = ["bake", "build_editable", "build_sdist", "build_wheel",
           "get_requires_for_build_editable", "get_requires_for_build_sdist",
           "get_requires_for_build_wheel", "prepare_metadata_for_build_editable",
           "prepare_metadata_for_build_wheel"]

#: Core dependencies that building the FMUs imports (the rest is not needed for it).
_TOOLCHAIN = ("numpy", "pythonfmu", "pythonfmu3", "fmpy")
#: An FMU directory to copy current FMUs from instead of compiling them.
REUSE_VARIABLE = "TWODOF_WHEEL_REUSE"

build_sdist = _setuptools.build_sdist
build_editable = _setuptools.build_editable
get_requires_for_build_sdist = _setuptools.get_requires_for_build_sdist
get_requires_for_build_editable = _setuptools.get_requires_for_build_editable
prepare_metadata_for_build_wheel = _setuptools.prepare_metadata_for_build_wheel
prepare_metadata_for_build_editable = _setuptools.prepare_metadata_for_build_editable


def _requirement_name(requirement: str) -> str:
    for stop in "<>=!~[; ":
        requirement = requirement.split(stop, 1)[0]
    return requirement.strip().lower()


def toolchain_requirements(pyproject: Path = Path("pyproject.toml")) -> list[str]:
    """Return what building the FMUs needs, as ``pyproject.toml`` pins it.

    Parameters
    ----------
    pyproject : Path
        The project file (pip runs the hooks in the source directory).

    Returns
    -------
    list of str
        The core requirements on numpy, pythonfmu (FMI 2.0), pythonfmu3 (FMI 3.0) and fmpy
        (its FMI headers), then the ``build`` extra.
    """
    project = tomllib.loads(pyproject.read_text(encoding="utf-8"))["project"]
    core = [r for r in project["dependencies"] if _requirement_name(r) in _TOOLCHAIN]
    return [*core, *project["optional-dependencies"]["build"]]


def get_requires_for_build_wheel(config_settings: Mapping[str, Any] | None = None
                                 ) -> list[str]:
    """Return setuptools' requirements and the FMU toolchain (:func:`toolchain_requirements`)."""
    return [*_setuptools.get_requires_for_build_wheel(config_settings),
            *toolchain_requirements()]


def build_wheel(wheel_directory: str, config_settings: Mapping[str, Any] | None = None,
                metadata_directory: str | None = None) -> str:
    """Build setuptools' wheel, then add ``twodof/prebuilt/`` (:func:`bake`) to it.

    setuptools stages the package in ``build/lib/`` of the source tree and never empties it,
    so a file moved or deleted since an earlier build would still be packed: that staging of
    twodof is removed first (only it; ``build/`` is setuptools' scratch space, ignored by git).
    """
    shutil.rmtree(Path("build") / "lib" / "twodof", ignore_errors=True)
    name = _setuptools.build_wheel(wheel_directory, config_settings, metadata_directory)
    reuse = os.environ.get(REUSE_VARIABLE) or None
    with tempfile.TemporaryDirectory(prefix="twodof_prebuilt_") as tmp:
        root = Path(tmp) / "prebuilt"
        bake(root, reuse=Path(reuse) if reuse else None,
             progress=lambda line: print(f"twodof: prebuilt/{line}", file=sys.stderr))
        add_to_wheel(Path(wheel_directory) / name, root, "twodof/prebuilt")
    return name


def bake(dest: Path, *, reuse: Path | None = None,
         progress: Callable[[str], None] | None = None) -> list[Path]:
    """Build everything a wheel carries into ``dest`` (the wheel's ``twodof/prebuilt``).

    Parameters
    ----------
    dest : Path
        The directory to fill (created if needed).
    reuse : Path, optional
        An FMU directory whose current FMUs with all three platforms' binaries are copied
        instead of built.
    progress : callable, optional
        Called with one line per file, relative to ``dest``.

    Returns
    -------
    list of Path
        Every file written.
    """
    from twodof.cosim.kernel import KERNEL_TARGETS, build_kernel
    from twodof.fmu.builder import BUILTIN_FMUS, build_all
    from twodof.fmu.native_builder import TARGETS

    def say(path: str, how: str) -> None:
        if progress is not None:
            progress(f"{Path(path).relative_to(dest).as_posix()}: {how}")

    # twodof's own FMUs only: a component registered where the wheel is built is not ours
    files = build_all(dest, "all", tuple(TARGETS), reuse=[reuse] if reuse else [],
                      progress=say, names=list(BUILTIN_FMUS), fmi=(2, 3))
    for target in KERNEL_TARGETS:
        files.append(build_kernel(target, dest / "kernel" / target))
        say(str(files[-1]), "built")
    return files


def _record_hash(data: bytes) -> str:
    digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=")
    return f"sha256={digest.decode()}"


def add_to_wheel(wheel: Path, root: Path, prefix: str) -> None:
    """Add every file under ``root`` to ``wheel`` as ``prefix/...``, with its RECORD lines.

    Parameters
    ----------
    wheel : Path
        The wheel, rewritten in place (atomically).
    root : Path
        The directory whose files are added.
    prefix : str
        Their folder inside the wheel (``twodof/prebuilt``).
    """
    with zipfile.ZipFile(wheel) as zf:
        old = [(info, zf.read(info)) for info in zf.infolist()]
    record = next(info.filename for info, _ in old if info.filename.endswith(".dist-info/RECORD"))
    added = [(f"{prefix}/{p.relative_to(root).as_posix()}", p.read_bytes())
             for p in sorted(root.rglob("*")) if p.is_file()]
    lines = [line for info, data in old if info.filename == record
             for line in data.decode().splitlines() if line and not line.startswith(record)]
    lines += [f"{name},{_record_hash(data)},{len(data)}" for name, data in added]
    lines.append(f"{record},,")
    tmp = wheel.with_suffix(".whl.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        for info, data in old:
            if info.filename != record:
                zf.writestr(info, data)
        for name, data in [*added, (record, ("\n".join(lines) + "\n").encode())]:
            entry = zipfile.ZipInfo(name, date_time=(2020, 1, 1, 0, 0, 0))
            entry.compress_type = zipfile.ZIP_DEFLATED
            entry.external_attr = 0o644 << 16
            zf.writestr(entry, data)  # RECORD last, as a wheel has it
    tmp.replace(wheel)
