"""Reporting (pure): report documents (plain mappings) in, Markdown, LaTeX and JSON text out.

Imports nothing mathematical; :func:`normalform.build_report` assembles the documents.
"""

from ._render import (TEX_COLUMNS, TEX_PREAMBLE, Typeset, check_failures, render, render_markdown_hopf,
                      render_normal_form_markdown, render_snf_markdown, render_snf_tex, tex_code, tex_expr)
from ._results import render_result_latex, render_result_markdown

__all__ = ["render", "render_markdown_hopf", "render_normal_form_markdown", "render_snf_markdown", "render_snf_tex",
           "tex_code", "tex_expr", "TEX_PREAMBLE", "TEX_COLUMNS", "check_failures", "Typeset",
           "render_result_markdown", "render_result_latex"]
