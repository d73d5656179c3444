"""The docstrings' plain-text magnitudes ``|x|``, read as text rather than reST.

twodof's docstrings are written to be read in a terminal too, and write a magnitude or a
norm as ``|e|`` or ``|1 + L|``. reST reads ``|word|`` as a substitution reference, and the
documentation defines no substitutions, so each would be an error. :func:`escape_magnitudes`
escapes such bars in running text; it leaves alone inline literals and roles (where a
backslash would show), literal blocks and directive bodies (after a line ending in
``::``, or a directive), and grid-table and line-block lines (starting ``| `` or ``+-``).
"""

from __future__ import annotations

import re
from typing import Any

__all__ = ["escape_magnitudes", "process_docstring"]

# a bar pair as docutils would take it for a substitution reference: the opening bar not
# after a word character or backslash and followed by a non-space, the closing one after a
# non-space and not followed by a word character
_BARS = re.compile(r"(?<![\w\\|])\|(?=\S)([^|`]*?\S)\|(?![\w|])")
# inline literals, and interpreted text with or without a role (``x``, :math:`x`, `x`_)
_PROTECTED = re.compile(r"``.+?``|(?::[\w:.+-]+:)?`[^`]+`_{0,2}")


def _escape_line(line: str) -> str:
    out = []
    last = 0
    for match in _PROTECTED.finditer(line):
        out.append(_BARS.sub(r"\\|\1\\|", line[last:match.start()]))
        out.append(match.group(0))
        last = match.end()
    out.append(_BARS.sub(r"\\|\1\\|", line[last:]))
    return "".join(out)


def escape_magnitudes(lines: list[str]) -> list[str]:
    """Return the reST ``lines`` with plain-text magnitude bars ``|x|`` escaped.

    Parameters
    ----------
    lines : list of str
        A docstring, one line per item, as autodoc hands it over.

    Returns
    -------
    list of str
        The same lines; in running text each bar of ``|x|`` gets a backslash.
    """
    result = []
    block_indent: int | None = None  # indentation of the line that opened a literal block
    for line in lines:
        stripped = line.lstrip()
        indent = len(line) - len(stripped)
        if block_indent is not None:
            if not stripped or indent > block_indent:
                result.append(line)
                continue
            block_indent = None
        if stripped.startswith(("| ", "+-", "+=")) or stripped == "|":
            result.append(line)
        else:
            result.append(_escape_line(line))
        if stripped.endswith("::") or (stripped.startswith(".. ") and "::" in stripped):
            block_indent = indent
    return result


def process_docstring(app: Any, what: str, name: str, obj: Any, options: Any,
                      lines: list[str]) -> None:
    """Handle ``autodoc-process-docstring``: escape the magnitudes of ``lines`` in place."""
    lines[:] = escape_magnitudes(lines)
