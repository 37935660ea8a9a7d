"""Sphinx configuration of the taichi-pend documentation.

Build (warnings are errors)::

    python -m sphinx -W --keep-going -b html docs docs/_build/html

after ``pip install -e ".[docs]"``.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
os.environ.setdefault("TI_LOG_LEVEL", "error")
os.environ.setdefault("MPLBACKEND", "Agg")

import taichi_pend  # noqa: E402  (after the environment above)

project = "taichi-pend"
author = "the taichi-pend developers"
copyright = "2026, the taichi-pend developers"
release = taichi_pend.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "mathml",
    "sphinx.ext.intersphinx",
    "numpydoc",
    "cli_reference",
    "figure_provenance",
    "executed_examples",
    "benchmarks_md",
    "script_gallery",
]

# Pages whose examples the build runs, in docs/_generated/PAGE/, before it reads any page (their
# figures are drawn then); an output that differs from the page stops the build.
executed_examples = ["getting-started", "tutorial", "beyond"]
# The figure scripts the gallery page runs (quick size) and shows beside their figures.
script_gallery = ["fig1", "fig2", "fig3", "fig4", "fig5a", "fig5b", "fig6", "table1"]

exclude_patterns = ["_build", "_generated", "README.md", "figures/report.rst", "figures/beyond/report.rst"]
templates_path = ["_templates"]
default_role = "code"

# API reference: one page per public name, from its numpydoc docstring.
autosummary_generate = True
autosummary_imported_members = True
autodoc_default_options = {"members": False}
autodoc_typehints = "none"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_validation_checks: set[str] = set()

intersphinx_mapping = {
    "python": ("https://docs.python.org/3", None),
    "numpy": ("https://numpy.org/doc/stable", None),
    "xarray": ("https://docs.xarray.dev/en/stable", None),
    "matplotlib": ("https://matplotlib.org/stable", None),
}
# The documentation builds offline (CI has no network): intersphinx only where the inventories are
# reachable is not reproducible, so it stays off unless asked for.
if not os.environ.get("TAICHI_PEND_DOCS_INTERSPHINX"):
    intersphinx_mapping = {}

# Equations as MathML at build time: the site needs no network to show them (docs/_ext/mathml.py).
html_math_renderer = "mathml"

html_theme = "pydata_sphinx_theme"
html_title = f"taichi-pend {release}"
html_static_path = ["_static"]
html_css_files = ["custom.css"]
html_theme_options = {
    "navbar_align": "left",
    "header_links_before_dropdown": 8,  # all seven pages in the top bar, none under "More"
    "navbar_persistent": ["search-button"],  # the search as an icon, so that the bar fits one line
    "show_toc_level": 2,
    "navigation_with_keys": False,
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
    "secondary_sidebar_items": ["page-toc"],
}
html_sidebars = {"**": []}  # one level of pages: the top bar is the navigation
html_show_sourcelink = False
html_last_updated_fmt = None
