"""Sphinx configuration of the twodof documentation.

Build from the repository root (warnings are errors, as in ``tests/test_docs.py``)::

    python3 -m sphinx -W -b html components/docs build/docs

The narrative pages are Markdown (MyST); the API pages, the FMU reference and the
scenario-file reference are generated from the code when the build starts, into
``components/docs/_generated/`` (the extension ``_ext/twodof_docs.py``).
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
try:  # the package as installed (pip install -e .), else from this source tree
    import twodof
except ImportError:
    sys.path.insert(0, str(HERE.parent))
    import twodof

project = "twodof"
author = "twodof developers"
copyright = "twodof developers"  # the year changes nothing here
release = version = twodof.__version__

extensions = [
    "sphinx.ext.autodoc",
    "numpydoc",
    "myst_parser",
    "twodof_docs",
]

root_doc = "index"
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build"]
html_theme = "alabaster"
html_theme_options = {"description": "FMI 2.0 co-simulation for 2DOF servo control",
                      "fixed_sidebar": True, "page_width": "1180px"}
html_sidebars = {"**": ["about.html", "navigation.html", "searchbox.html"]}
# straight quotes stay straight: the pages quote TOML, shell commands and messages
smartquotes = False

# Markdown: `#` headings get anchors for links like [x](scenarios.md#designs)
myst_heading_anchors = 3

# API pages: members in source order; numpydoc renders the docstrings' sections, and the
# class pages list their members through autodoc (no separate member tables)
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False

# The generated API pages walk `api_package` with pkgutil; private modules (a name part
# starting with "_", e.g. twodof.__main__, the `python -m twodof` entry point) are left
# out by rule. Every module imports in the docs build, the FMU slave scripts included
# (pythonfmu is a dependency). A module whose docstring is not valid reST can be left out
# here with the reason (module name → reason; a name naming no module is only noted);
# today none is.
api_left_out: dict[str, str] = {}
