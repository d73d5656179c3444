"""Native libraries that third-party tools of the tests link but do not ship themselves."""

from __future__ import annotations

import ctypes
import importlib.metadata
from pathlib import Path

TBB_SONAME = "libtbb.so.12"


def preload_tbb() -> Path | None:
    """Load oneTBB's ``libtbb.so.12`` from the ``tbb`` wheel, globally, into this process.

    ecospy's ``libecosc.so`` (and its ``ecos`` executable) need ``libtbb.so.12``, which the
    ecospy wheel does not ship. The PyPI package ``tbb`` (oneTBB 2021.1 and later) does, as
    wheel data under ``<prefix>/lib``, a directory the dynamic loader does not search. Once
    the library is loaded with ``RTLD_GLOBAL``, the loader resolves ecospy's dependency on
    that soname to it, so this must run before ``ecospy`` is imported. Loading it again is
    harmless (the loader counts references).

    Returns
    -------
    pathlib.Path or None
        The file that was loaded, for a subprocess to preload as well; ``None`` when the
        ``tbb`` distribution is not installed or does not ship ``libtbb.so.12`` (pre-2021
        wheels ship the older TBB, ``libtbb.so.2``).

    Raises
    ------
    OSError
        The file is there but the loader cannot load it (e.g. a wheel for another
        architecture).
    """
    try:
        distribution = importlib.metadata.distribution("tbb")
    except importlib.metadata.PackageNotFoundError:
        return None
    # the installed-files record names it relative to site-packages, e.g. ../../libtbb.so.12
    for file in distribution.files or []:
        if file.name == TBB_SONAME:
            path = Path(distribution.locate_file(file)).resolve()
            if path.is_file():
                ctypes.CDLL(str(path), mode=ctypes.RTLD_GLOBAL)
                return path
    return None
