"""Sphinx extension: the pages generated from the code, written when the build starts.

At ``builder-inited`` (before Sphinx looks for its source files) it writes into
``<srcdir>/_generated/`` (ignored by git):

* ``api/``: a page per module of the package (:mod:`docgen_api`);
* ``fmus/``: a page per built-in FMU from its interface table (:mod:`docgen_fmus`);
* ``scenario_keys.rst``: the scenario-file reference from :mod:`twodof.scenario.keys`
  (:mod:`docgen_scenario`).

The ``claims`` directive (:mod:`docgen_claims`) renders each paper's claims, computed in
the build. It also reads the docstrings' plain-text magnitudes ``|x|`` as text
(:mod:`docgen_docstrings`). Configuration values: ``api_package`` (the package to walk,
``twodof``) and ``api_left_out`` (module → the reason it has no API page).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from docgen_api import api_pages
from docgen_claims import setup_claims
from docgen_docstrings import process_docstring
from docgen_fmus import fmu_pages
from docgen_rst import sync_pages
from docgen_scenario import scenario_page
from sphinx.application import Sphinx
from sphinx.util import logging

__all__ = ["GENERATED", "generate", "setup"]

#: The directory of the generated pages, relative to the source directory.
GENERATED = "_generated"

_log = logging.getLogger(__name__)


def _autodoc_signatures(app: Sphinx) -> None:
    """Let autodoc alone give signatures: drop numpydoc's ``autodoc-process-signature``.

    numpydoc's handler takes a signature from a docstring's first line (for C functions
    that cannot be introspected) and parses the whole docstring for it; twodof's
    docstrings carry no signature line, and autodoc introspects the real one. The handler
    also gives a module constant that happens to be callable (a python-control transfer
    function, ``twodof.studies.belt.hinf_design.WU``) a call signature, which Sphinx 9.0
    cannot store for data ("error while formatting signature"), and it costs about a fifth
    of the build.
    """
    from numpydoc.numpydoc import mangle_signature

    for listener in list(app.events.listeners.get("autodoc-process-signature", [])):
        if listener.handler is mangle_signature:
            app.disconnect(listener.id)


def generate(app: Sphinx) -> None:
    """Write the generated pages into ``<srcdir>/_generated`` (unchanged ones are kept)."""
    root = Path(app.srcdir) / GENERATED
    sync_pages(root / "api", api_pages(app.config.api_package, app.config.api_left_out,
                                       _log.warning, _log.info))
    sync_pages(root / "fmus", fmu_pages())
    sync_pages(root, {"scenario_keys.rst": scenario_page()})


def setup(app: Sphinx) -> dict[str, Any]:
    """Register the configuration values and the generation step."""
    app.add_config_value("api_package", "twodof", "env", types=[str])
    app.add_config_value("api_left_out", {}, "env", types=[dict])
    app.connect("builder-inited", _autodoc_signatures)
    app.connect("builder-inited", generate)
    app.connect("autodoc-process-docstring", process_docstring)
    setup_claims(app)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
