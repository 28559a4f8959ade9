"""Sphinx configuration of the normalform documentation.

Build: ``sphinx-build -W --keep-going -b html docs docs/_build/html`` (needs the ``docs`` extra).
The API reference is generated at build time from ``__all__`` (``_ext/apigen.py``); the notebooks
of ``notebooks/`` are copied into ``docs/notebooks/`` and executed by myst-nb.
"""

import os
import shutil
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(DOCS / "_ext"))
os.environ.setdefault("MPLBACKEND", "Agg")
os.environ["NORMALFORM_DOCS_REPO_ROOT"] = str(ROOT)  # read by the hidden first cell of each notebook
# Set for every kernel the build starts: a notebook may read it to choose a smaller setting for the
# rendered site (and must say so in its output): notebooks/paper001_identification.py skips its profile
# likelihood and structure comparison (CONTRIBUTING.md).
os.environ["NORMALFORM_DOCS_BUILD"] = "1"

import apigen  # noqa: E402

import normalform  # noqa: E402

project = "normalform"
author = "the normalform developers"
copyright = "the normalform developers (MIT licence)"
release = version = normalform.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_nb",
]

# -- API reference: generated from __all__ on every build (follows the code, never private paths)
API_NAMESPACES = apigen.generate(DOCS / "api" / "generated")
autosummary_generate = False          # the pages are written by apigen, not by autosummary
autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "none"            # numpydoc's Parameters sections carry the types
numpydoc_show_class_members = False   # members are documented by autodoc's :members:, not as stub tables
numpydoc_class_members_toctree = False
numpydoc_attributes_as_param_list = True
numpydoc_xref_param_type = False

# -- notebooks: jupytext percent scripts, copied here and executed at build time
NOTEBOOK_DIR = DOCS / "notebooks"
if NOTEBOOK_DIR.exists():
    shutil.rmtree(NOTEBOOK_DIR)
NOTEBOOK_DIR.mkdir()
for src in sorted((ROOT / "notebooks").glob("*.py")):
    shutil.copy2(src, NOTEBOOK_DIR / src.name)

nb_custom_formats = {".py": "nbreader.reads"}
# Every build runs every code cell, so the outputs shown are those of the code being documented
# (CI always builds this way).  For local iterations, NORMALFORM_DOCS_NOTEBOOKS=cache reuses
# executions of unchanged notebooks/pages (jupyter-cache in docs/_build/.jupyter_cache; it keys on
# the cells' code, not on the package, so outputs can be stale after a library change), and
# NORMALFORM_DOCS_NOTEBOOKS=skip renders the notebooks of notebooks/ without running them.
_NB_MODE = os.environ.get("NORMALFORM_DOCS_NOTEBOOKS", "execute")
if _NB_MODE not in ("execute", "cache", "skip"):
    raise ValueError(f"NORMALFORM_DOCS_NOTEBOOKS must be execute, cache or skip, not {_NB_MODE!r}")
nb_execution_mode = "cache" if _NB_MODE == "cache" else "force"
nb_execution_cache_path = str(DOCS / "_build" / ".jupyter_cache")
nb_execution_excludepatterns = ["notebooks/*"] if _NB_MODE == "skip" else []
nb_execution_timeout = 900
nb_execution_raise_on_error = True    # a failing cell fails the build
nb_execution_show_tb = True
nb_merge_streams = True
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".py": "myst-nb"}
exclude_patterns = ["_build", "_ext", "conf.py", "**/.ipynb_checkpoints", "models/*"]
suppress_warnings = []

# pydata-sphinx-theme: the theme of numpy, scipy and sympy's neighbours, so users coming from them
# find the same navigation (section tabs, per-page outline, API pages in the sidebar).
html_theme = "pydata_sphinx_theme"
html_title = "normalform"
html_theme_options = {"navigation_with_keys": False, "show_toc_level": 2}
html_static_path = []
