"""Sphinx configuration of ocnet's documentation site (``python -m sphinx -W -b html docs docs/_build/html``).

Pages that must not drift from the code are generated here before the build: one how-to page per
command from the CLI's own parsers, and the model's parameter tables from the scenario's own field
definitions (defaults, ranges, units).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

import _generate  # noqa: E402  (docs/_generate.py: the pages made from the code)
from _gallery import FigureFiles, ResetArgv  # noqa: E402  (importable, so Sphinx can pickle the config)

_generate.write_all(HERE / "generated")

project = "ocnet"
author = "the ocnet developers"
copyright = "2026, the ocnet developers"
release = __import__("ocnet").__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "sphinx.ext.intersphinx",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "generated/README.md", "gallery/*.ipynb", "gallery/*.py", "gallery/*.zip"]
html_theme = "furo"
html_title = "ocnet"
# No typographic conversion: "--" stays two hyphens and quotes stay straight, so every command pastes.
smartquotes = False
html_static_path: list[str] = []
templates_path: list[str] = []

autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "undoc-members": True, "show-inheritance": False, "ignore-module-all": True}
autodoc_typehints = "description"
autodoc_member_order = "bysource"
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
myst_heading_anchors = 3
suppress_warnings = ["myst.xref_missing", "myst.header"]
intersphinx_mapping = {"python": ("https://docs.python.org/3", None)} if os.environ.get("OCNET_DOCS_ONLINE") else {}
nitpicky = False


sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "gallery",
    "filename_pattern": r"/\d\d_",
    "ignore_pattern": r"__init__\.py|/output/",
    "reset_argv": ResetArgv(),
    "image_scrapers": (FigureFiles(),),
    "download_all_examples": False,
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "within_subsection_order": "FileNameSortKey",
    # a tutorial unchanged since the last build is not run again, unless its outputs go elsewhere (the suite)
    "run_stale_examples": bool(os.environ.get("OCNET_DOCS_TUTORIAL_OUT")),

    "remove_config_comments": True,
    "show_memory": False,
    "line_numbers": False,
    "capture_repr": ("_repr_html_",),
}
autodoc_inherit_docstrings = False
