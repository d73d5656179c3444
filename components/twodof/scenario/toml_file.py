"""Reading a scenario file's text: UTF-8 and TOML 1.0, every failure one line.

Kept apart from :mod:`twodof.scenario.loading` (which imports the master and the numerical stack)
so that ``twodof list`` reads the shipped scenarios' titles at the cost of the standard
library alone.
"""

from __future__ import annotations

import errno
import tomllib
from pathlib import Path
from typing import Any

from twodof.errors import ConfigError

__all__ = ["read_toml"]


def read_toml(path: Path) -> dict[str, Any]:
    """Read a scenario file: UTF-8 (a byte-order mark is allowed), TOML 1.0.

    Raises
    ------
    ConfigError
        One line: missing, unreadable, not UTF-8, invalid TOML, or nested too deep.
    """
    shown = str(path)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8-sig"))
    except FileNotFoundError:
        raise ConfigError("no such scenario file", file=shown) from None
    except IsADirectoryError:
        raise ConfigError("is a directory, not a scenario file", file=shown) from None
    except OSError as exc:
        reason = "a symbolic link loop" if exc.errno == errno.ELOOP else \
            f"cannot read: {exc.strerror or exc}"
        raise ConfigError(reason, file=shown) from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"cannot read: not UTF-8 text ({exc.reason} at byte {exc.start})",
                          file=shown) from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"invalid TOML: {exc}", file=shown) from None
    except RecursionError:
        raise ConfigError("invalid TOML: arrays or tables nested too deep to read",
                          file=shown) from None
