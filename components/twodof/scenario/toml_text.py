"""Write TOML values, strings and keys: the one writer of the scenario files twodof makes.

``twodof design`` (:mod:`twodof.app.autodesign`) and ``twodof import-ssp``
(:mod:`twodof.ssp.importer`) write scenario files; both quote through these functions, so a
name with a quote, a backslash or a control character reads back as written.
"""

from __future__ import annotations

import json
import re
from typing import Any

__all__ = ["toml_key", "toml_string", "toml_value"]

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def toml_string(text: str) -> str:
    """Quote a TOML basic string (JSON's escapes are TOML's; DEL must be escaped too)."""
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007f")


def toml_key(key: str) -> str:
    """Return ``key`` bare if TOML allows it, else quoted."""
    return key if _BARE_KEY.fullmatch(key) else toml_string(key)


def toml_value(value: Any) -> str:
    """Write a bool, int, float (``inf``, ``-inf``, ``nan`` as TOML has them) or string."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(float(value))  # (numpy floats too) repr's inf, nan, 1e-05 are TOML's
    return toml_string(str(value))
