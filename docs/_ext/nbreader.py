"""Read a notebook of ``notebooks/`` (a jupytext percent script) for myst-nb.

The notebooks are written to run from the repository root (they open ``models/...``); myst-nb
executes a notebook in the directory of its source, so a first cell, hidden in the rendered page
(tag ``remove-cell``), changes to the repository root.
"""

from __future__ import annotations

import os

import jupytext
import nbformat

REPO_ROOT = os.environ.get("NORMALFORM_DOCS_REPO_ROOT", "")


def reads(text: str):
    nb = jupytext.reads(text, fmt="py:percent")
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.metadata.setdefault("jupytext", {})
    cell = nbformat.v4.new_code_cell(f"import os\nos.chdir({REPO_ROOT!r})")
    cell.metadata["tags"] = ["remove-cell"]
    nb.cells.insert(0, cell)
    return nb
