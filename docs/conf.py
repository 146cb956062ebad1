"""Sphinx configuration of the uavisac documentation site (``make docs``).

The site is built with warnings as errors (``sphinx-build -W --keep-going``). See
``docs/README.md`` for the layout and for how to add a tutorial.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
sys.path.insert(0, str(DOCS / "_ext"))

import uavisac  # noqa: E402  (installed into the venv by ``make docs``)

# Tutorials draw with matplotlib on the non-interactive backend.
os.environ.setdefault("MPLBACKEND", "Agg")

project = "uavisac"
author = "uavisac contributors"
copyright = "uavisac contributors, MIT licence"  # noqa: A001
version = release = uavisac.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
    "uavisac_cli",  # docs/_ext: the CLI reference from ``uavisac CMD --help``
    "uavisac_refs",  # docs/_ext: references to re-exported names resolve to their definition
    "uavisac_docstrings",  # docs/_ext: plain-text |x| in docstrings is not RST substitution
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = [
    "_build",
    "README.md",  # instructions for editors of this site, not a page of it
    "tutorials/README.rst",  # the gallery header, included by sphinx-gallery
    "auto_tutorials/*.ipynb",
    "auto_tutorials/*.py",
    "auto_tutorials/*.zip",
    "auto_tutorials/*.json",
    "auto_tutorials/*.codeobj.json",
]
templates_path = ["_templates"]

# -- API reference ---------------------------------------------------------------------------
# ``api.rst`` runs autosummary recursively over the package: every module (new ones too) gets
# a page from ``_templates/autosummary/module.rst``, documenting every public function, class
# and attribute defined in it. Objects are documented where they are defined, not where a
# package re-exports them.
autosummary_generate = True
autosummary_imported_members = False
autosummary_ignore_module_all = True
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_preserve_defaults = False
autodoc_default_options = {"show-inheritance": True}

napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
napoleon_use_ivar = True
# "Attributes" rendered like "Parameters": entries naming several attributes at once
# ("uav_pos_m, uav_vel_mps : float") stay readable and create no duplicate object entries
# beside the dataclass fields that autodoc lists.
napoleon_custom_sections = [("Attributes", "params_style")]

# Every cross-reference to a uavisac object must resolve (a typo in the model page or in a
# docstring fails the build); references to other libraries' names are not checked (no
# network for intersphinx).
nitpicky = True
nitpick_ignore_regex = [
    (r"py:.*", r"(?!uavisac\.).*"),
    (r"py:.*", r"uavisac(\..*)?\._.*"),  # private modules and helpers (not documented)
]

# -- Tutorials (sphinx-gallery) --------------------------------------------------------------
# Every ``docs/tutorials/*.py`` (not starting with ``_``) is executed during the build and
# rendered in file-name order; see docs/README.md for how to add one.
sphinx_gallery_conf = {
    "examples_dirs": "tutorials",
    "gallery_dirs": "auto_tutorials",
    "filename_pattern": r".*\.py$",  # execute every tutorial, not only plot_*.py
    "ignore_pattern": r"(/|\\)_",
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "remove_config_comments": True,
    "show_memory": False,
    "capture_repr": (),
    "matplotlib_animations": False,
    "reference_url": {},
    "default_thumb_file": str(DOCS / "img" / "fig2a.png"),
}

# -- Markdown pages (README-style errata and architecture) -----------------------------------
myst_heading_anchors = 3

# -- HTML ------------------------------------------------------------------------------------
html_theme = "furo"
html_title = f"uavisac {release}"
html_static_path: list[str] = []
html_show_sourcelink = False
