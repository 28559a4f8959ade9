"""Read a notebook of ``notebooks/`` (a jupytext percent script) for myst-nb.

The notebooks are written to run from the repository root (they open ``models/...``); myst-nb
executes a notebook in the directory of its source, so a first cell, hidden in the rendered page
(tag ``remove-cell``), changes to the repository root and registers IPython's PNG formatter for
matplotlib figures, so that a Figure a cell ends with is shown although the notebooks select Agg.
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
    cell = nbformat.v4.new_code_cell(
        f"import os\nos.chdir({REPO_ROOT!r})\n"
        # the notebooks select the Agg backend; a Figure left as a cell's value is still shown
        "from IPython.core.pylabtools import select_figure_formats\n"
        "select_figure_formats(get_ipython(), {'png'})")
    cell.metadata["tags"] = ["remove-cell"]
    nb.cells.insert(0, cell)
    return nb
