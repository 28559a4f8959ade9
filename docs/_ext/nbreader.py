"""Read a notebook of ``notebooks/`` (a jupytext percent script) for myst-nb.

The notebooks are written to run from the repository root (they open ``models/...``); myst-nb
executes a notebook in the directory of its source, so a first cell, hidden in the rendered page
(tag ``remove-cell``), changes to the repository root and shows the figures: the notebooks select
the Agg backend (they also run as plain scripts), so the cell registers IPython's PNG formatter and
shows each new figure once at the end of the cell that made it, as Jupyter's inline backend does.
"""

from __future__ import annotations

import os

import jupytext
import nbformat

REPO_ROOT = os.environ.get("NORMALFORM_DOCS_REPO_ROOT", "")


SETUP = """\
import os
os.chdir({root!r})
from IPython.core.pylabtools import select_figure_formats
select_figure_formats(get_ipython(), {{"png"}})


def _docs_show_figures(result, _shown=[]):
    # as the inline backend does: show each new figure once, at the end of the cell that made it
    import sys
    if "matplotlib.pyplot" not in sys.modules:
        return
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure
    from IPython.display import display
    figs = [v for k, v in list(get_ipython().user_ns.items()) if isinstance(v, Figure) and not k.startswith("_")]
    figs += [plt.figure(n) for n in plt.get_fignums()]
    for fig in figs:
        if any(fig is f for f in _shown):
            continue
        _shown.append(fig)
        if result.result is not fig:   # a figure that is the cell's value is shown already
            display(fig)
    plt.close("all")


get_ipython().events.register("post_run_cell", _docs_show_figures)
"""


def reads(text: str):
    nb = jupytext.reads(text, fmt="py:percent")
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    cell = nbformat.v4.new_code_cell(SETUP.format(root=REPO_ROOT))
    cell.metadata["tags"] = ["remove-cell"]
    nb.cells.insert(0, cell)
    return nb
