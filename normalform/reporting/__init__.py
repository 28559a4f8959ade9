"""Reporting (pure): report documents (plain mappings) in, Markdown, LaTeX and JSON text out.

Imports nothing mathematical; :func:`normalform.build_report` assembles the documents.
"""

from ._render import (TEX_COLUMNS, TEX_PREAMBLE, Typeset, check_failures, render, render_markdown_hopf,
                      render_normal_form_markdown, render_snf_markdown, render_snf_tex, tex_code, tex_expr)
from ._results import render_result_latex, render_result_markdown

# The contract: a report document in, text out.  The section renderers (render_markdown_hopf,
# render_normal_form_markdown, render_snf_markdown, render_snf_tex), the TeX helpers (tex_code, tex_expr,
# TEX_PREAMBLE, TEX_COLUMNS) and the Typeset alias stay importable from ._render; the results' displays
# (render_result_markdown, render_result_latex) from ._results.
__all__ = ["render", "check_failures"]
