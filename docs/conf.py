"""Sphinx configuration of the brachiation site.

Build (what ``.ci/run`` does; the gallery scripts run during the build)::

    pip install -e ".[docs]"      # or the wheel with the docs extra
    python -m sphinx -b html -n -W --keep-going docs docs/_build/html
    python docs/check_links.py docs/_build/html

Why Sphinx + sphinx-gallery rather than MkDocs-Material + mkdocstrings: see ``about.rst``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import brachiation

DOCS = Path(__file__).resolve().parent
sys.path.insert(0, str(DOCS / "_ext"))

project = "brachiation"
author = "the brachiation authors"
copyright = "the brachiation authors, MIT licence"
release = brachiation.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx_gallery.gen_gallery",
    "brachiation_docs",
]

root_doc = "index"
exclude_patterns = ["_build"]
templates_path: list[str] = []
html_static_path: list[str] = []
html_theme = "furo"
html_title = f"brachiation {release}"
html_copy_source = False
html_show_sourcelink = False
# Everything the pages load is in _build/html: furo ships its CSS/JS, no web fonts; no page
# uses math (MathJax would come from a CDN), so formulas are written in Unicode.
html_theme_options = {"navigation_with_keys": True}
html_extra_path = ["example_run.html"]

# -- API reference ---------------------------------------------------------------------------
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_class_signature = "mixed"
autodoc_default_options = {"exclude-members": "__init__, __new__"}
add_module_names = False
python_use_unqualified_type_names = True

# Nitpicky mode (-n) checks every cross-reference. Names of other libraries cannot be resolved
# without their inventories (that needs the network), so those are the only ones let through.
nitpick_ignore_regex = [
    ("py:.*", r"(numpy|np|numpy\.typing|scipy|casadi|matplotlib|mujoco|pinocchio)(\..*)?"),
    ("py:.*", r"(collections\.abc|typing|pathlib|os)\..*"),
    ("py:class", r"(Path|ArrayLike|NDArray|Sequence|Iterable|Iterator|Mapping|Callable)"),
    ("py:class", r"(Figure|Axes)"),
    # Helpers that docstrings mention but that are not public (documented in their modules'
    # source): shown as code, not linked. Public names resolve, whatever module they live in.
    ("py:.*", r"brachiation\.(_core|control|planning|closedloop|replan|runs|traversal)(\.\w+)*"),
    ("py:.*", r"brachiation\.(io|player|export|config|experiments|validate)(\.\w+)*"),
    ("py:.*", r"brachiation\.(logs|identification)(\.\w+)*"),
    ("py:.*", r"_\w+|traverse|replans|Controller|[A-Z][A-Z_0-9]+"),
]

# -- gallery ---------------------------------------------------------------------------------
sphinx_gallery_conf = {
    "examples_dirs": "gallery",
    "gallery_dirs": "auto_gallery",
    "filename_pattern": r"/plot_",
    "ignore_pattern": r"__init__\.py",
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "image_scrapers": ("matplotlib",),
    "reset_modules": ("matplotlib",),
    "within_subsection_order": "brachiation_docs.GalleryOrder",
    "download_all_examples": False,
    "show_signature": False,
    "remove_config_comments": True,
    "min_reported_time": 1,
    # the computation-times pages load jQuery and DataTables from CDNs: not written
    "write_computation_times": False,
}
