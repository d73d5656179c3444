"""reST text for the generated pages: escaped text, headings, list tables; writing them.

The generated pages are written into a directory of their own under the documentation's
source directory (``_generated/``, ignored by git). :func:`sync_pages` makes that directory
hold exactly the pages of this build: a page whose text is unchanged is not rewritten (so
Sphinx does not read it again), and a page of a module or FMU that no longer exists is
removed (so it cannot linger outside every toctree).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

__all__ = ["heading", "list_table", "literal", "sync_pages", "text"]

_SPECIAL = "\\*`|_[]<>"


def text(value: str) -> str:
    """Return ``value`` as reST that renders as exactly that text (markup escaped)."""
    escaped = "".join(f"\\{c}" if c in _SPECIAL else c for c in value)
    if escaped[:1] in ("-", "+", "#", "=", ":") or escaped[:2] in ("..",):
        escaped = "\\" + escaped  # a cell or line that would start a list or a directive
    return escaped


def literal(value: str) -> str:
    """Return ``value`` as an inline literal (``value``), or ``—`` when it is empty."""
    if not value:
        return "—"
    if "``" in value or value != value.strip():
        return text(value)
    return f"``{value}``"


def heading(title: str, level: int) -> str:
    """Return a section title: level 0 is the page title, 1 its sections, 2 below."""
    underline = "=-~"[level] * max(len(title), 3)
    return f"{title}\n{underline}\n\n"


def list_table(header: Sequence[str], rows: Sequence[Sequence[str]], name: str,
               widths: Sequence[int] | None = None) -> str:
    """Return a ``list-table`` directive whose cells are reST already.

    Parameters
    ----------
    header : sequence of str
        Column titles.
    rows : sequence of sequence of str
        Cells, as reST (escape plain text with :func:`text`).
    name : str
        The table's HTML id, so that tests and links can find it.
    widths : sequence of int, optional
        Relative column widths.
    """
    lines = [".. list-table::", "   :header-rows: 1", f"   :name: {name}", "   :width: 100%"]
    if widths:
        lines.append(f"   :widths: {' '.join(str(w) for w in widths)}")
    lines.append("")
    for row in (header, *rows):
        for i, cell in enumerate(row):
            lead = "   * - " if i == 0 else "     - "
            lines.append(f"{lead}{cell}" if cell else lead.rstrip())
    return "\n".join(lines) + "\n\n"


def _write_if_changed(path: Path, content: str) -> None:
    if path.is_file() and path.read_text(encoding="utf-8") == content:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    # whole or not at all: a build running beside this one never reads half a page
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    with os.fdopen(fd, "w", encoding="utf-8") as handle:
        handle.write(content)
    Path(tmp).replace(path)


def sync_pages(directory: Path, pages: Mapping[str, str]) -> None:
    """Make ``directory`` hold exactly ``pages`` (file name → text), as reST files.

    Unchanged pages keep their modification time; ``*.rst`` files not in ``pages`` are
    removed.
    """
    directory.mkdir(parents=True, exist_ok=True)
    for name, content in pages.items():
        _write_if_changed(directory / name, content)
    for stale in directory.glob("*.rst"):
        if stale.name not in pages:
            stale.unlink(missing_ok=True)
