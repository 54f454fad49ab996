"""Sphinx configuration of the kite_exudyn documentation site.

Build it with ``python -m sphinx -W -b html docs docs/_build/html`` from the repository root (``-W``: every warning
is an error, as in ``tests/test_docs.py``). The reference pages are generated at build time from the code
(``docs/_ext/kx_reference.py``), the tutorials are executed at build time (``docs/_ext/kx_tutorials.py``);
``-D kx_tutorials_quick=1`` runs them in their quick mode (short flights), as the test suite does.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(DOCS / "_ext"))
os.environ.setdefault("MPLBACKEND", "Agg")      # the tutorials' figures, drawn without a display

try:                                 # the installed package (the one the tests import), else the checkout's
    import kite_exudyn
except ImportError:
    sys.path.insert(1, str(ROOT))
    import kite_exudyn

project = "kite_exudyn"
author = "the kite_exudyn authors"
copyright = "2026, " + author
release = version = kite_exudyn.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "myst_parser",
    "kx_docstrings",
    "kx_reference",
    "kx_tutorials",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
smartquotes = False     # the texts quote values ('paper', "caverly2018"): keep them as typed
include_patterns = ["**.md", "**.rst", "tutorials/*.py"]     # the .py sources: the tutorials, nothing else
exclude_patterns = ["_build", "_ext", "**/.ipynb_checkpoints"]

# the docstrings are reST, written as plain text with ``literals``, ``Example::`` blocks and :func: roles;
# a signature in the first line (``load_model(path=None) -> Model``) is used as the signature
autodoc_docstring_signature = True
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_default_options = {"members": True}
python_maximum_signature_line_length = 100
autodoc_class_signature = "mixed"
python_use_unqualified_type_names = True
add_module_names = False

kx_module_pages = True      # reference/modules/: one generated page per module (docs/_ext/kx_reference.py)

myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3

html_theme = "pydata_sphinx_theme"
html_title = "kite_exudyn " + release
html_theme_options = {
    "navigation_with_keys": False,
    "collapse_navigation": True,       # the sidebar of every page lists its own section only (much faster builds)
    "navigation_depth": 2,
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": [],
}
html_static_path = ["_static"]
html_css_files = ["kx.css"]
html_show_sourcelink = False
