"""Sphinx configuration of the reissner documentation site.

Build it with ``sphinx-build -W -b html docs docs/_build/html`` after ``pip install ".[docs]"``. The pages are
the Markdown files of this folder (myst-parser); the API reference is generated from the docstrings
(autodoc/autosummary, their numpydoc sections rendered by the numpydoc extension); the gallery runs
``examples/gallery/plot_*.py`` (sphinx-gallery; ``-D sphinx_gallery_conf.plot_gallery=0`` builds it without
running them).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
# Document the source tree next to this file, installed or not.
sys.path.insert(0, str(ROOT / "src"))
os.environ.setdefault("MPLBACKEND", "Agg")

import reissner  # noqa: E402

project = "reissner"
author = "The reissner developers"
copyright = "The reissner developers"  # noqa: A001
release = version = reissner.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "numpydoc",
    "sphinx.ext.mathjax",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "figures/*.md", "Thumbs.db", ".DS_Store"]

# Markdown: ::: fences, definition lists, heading anchors for [text](page.md#anchor) links.
myst_enable_extensions = ["colon_fence", "deflist"]
myst_heading_anchors = 4

# The API reference: one page per public object, numpydoc sections rendered by numpydoc.
autosummary_generate = True
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
# The types are in the docstrings' Parameters and Returns sections; the signature keeps the hints.
autodoc_typehints = "signature"
autodoc_mock_imports: list[str] = []
# autodoc lists the members; numpydoc's own member tables would list them twice.
numpydoc_show_class_members = False

sphinx_gallery_conf = {
    "examples_dirs": [str(ROOT / "examples" / "gallery")],
    "gallery_dirs": ["gallery"],
    "filename_pattern": r"/plot_",
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
}

html_theme = "pydata_sphinx_theme"
html_title = f"reissner {release}"
html_theme_options = {"navigation_with_keys": False, "show_toc_level": 2}
